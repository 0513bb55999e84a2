//! The linear hinge's island of reversed authority with every option on:
//! the authority ratio over drive frequency × hinge stiffness k₀ (the
//! design map's linear panel, on a coarser grid) under MODEL.md's model
//! and with all three options, side by side on one colour scale with the
//! zero contour, and where the island lies in each.

use std::path::Path;

use ndarray::IxDyn;
use serde_json::{json, Value};

use super::{bands, spec_for, Variant, ALL, DEFAULT};
use crate::dataset::Dataset;
use crate::engine::Backend;
use crate::params::Numerics;
use crate::plot::heatmap::{render_row, Heatmap, MapPoint, PlotAxis};
use crate::reduce::reduce;
use crate::reproduce::in_memory::run_spec;
use crate::reproduce::wing3d::H;
use crate::reproduce::{csv, stamp, ReproduceError, Written};

/// A map's frequencies (Hz, linear) and stiffnesses (µN·m/rad, log):
/// (first, last, count) each.
pub struct Grid {
    pub freq: (f64, f64, usize),
    pub k0: (f64, f64, usize),
}

/// 126 frequencies (2 Hz apart) × 121 stiffnesses × 3 κ = 45 738
/// simulations per model, plus 378 rigid twins.
pub const FULL: Grid = Grid {
    freq: (50.0, 300.0, 126),
    k0: (0.3, 10.0, 121),
};

/// `--quick`: 9 × 6 × 3 cells.
pub const QUICK: Grid = Grid {
    freq: (60.0, 300.0, 9),
    k0: (0.3, 10.0, 6),
};

/// The paper's hinge stiffness (µN·m/rad), where the operating point is marked.
const K0: f64 = 1.5;

/// One model's map, reduced over κ (dims `[freq, k0]`), and its simulations.
pub struct Map {
    pub reduced: Dataset,
    pub simulations: usize,
}

/// Run and reduce variant `v`'s map on `g`.
pub fn map(
    g: &Grid,
    num: &Numerics,
    v: &Variant,
    backend: &mut dyn Backend,
) -> Result<Map, ReproduceError> {
    let axes = json!({
        "freq": {"linspace": [g.freq.0, g.freq.1, g.freq.2]},
        "k0": {"logspace": [g.k0.0, g.k0.1, g.k0.2]},
        "kappa": [0.5 - H, 0.5, 0.5 + H],
        "hinge": "linear",
        "authority_ratio": true,
    });
    let sp = spec_for(axes, num, v)?;
    let (ds, rigid) = run_spec(&sp, backend, &mut |_, _| {})?;
    let rigid = rigid.expect("the spec asks for rigid twins");
    Ok(Map {
        reduced: reduce(&ds, Some(&rigid))?.dataset,
        simulations: ds.len() + rigid.len(),
    })
}

/// One cell of a map.
#[derive(Clone, Copy, Debug)]
pub struct Cell {
    pub freq: f64,
    pub k0: f64,
    pub ratio: f64,
    /// The rigid twin's authority (µN·m): where it is < 0 the rigid wing
    /// itself yaws the other way, and the ratio's sign with it.
    pub rigid: f64,
    pub ok: bool,
}

impl Cell {
    /// Anomalous yaw: the hinge yaws against a rigid wing that yaws normally.
    fn anomalous(&self) -> bool {
        self.ok && self.ratio < 0.0 && self.rigid > 0.0
    }
}

/// A map's cells, freq fastest (the heatmap's z[iy * nx + ix] with
/// x = freq, y = k0).
pub fn cells(m: &Map) -> Vec<Cell> {
    let r = &m.reduced;
    let (fx, ky) = (axis(m, "freq"), axis(m, "k0"));
    let fa = r.dim_index("freq").expect("a freq axis");
    let ratio = &r.vars["authority_ratio"].data;
    let rigid = &r.vars["rigid_authority"].data;
    let at = |i: usize, j: usize| if fa == 0 { [i, j] } else { [j, i] };
    ky.iter()
        .enumerate()
        .flat_map(|(j, &k0)| {
            fx.iter().enumerate().map(move |(i, &freq)| {
                let c = IxDyn(&at(i, j));
                Cell {
                    freq,
                    k0,
                    ratio: ratio[&c],
                    rigid: rigid[&c],
                    ok: r.status[&c] == 0,
                }
            })
        })
        .collect()
}

/// The map's axis `name` (freq or k0).
fn axis(m: &Map, name: &str) -> Vec<f64> {
    let d = &m.reduced.dims[m.reduced.dim_index(name).expect("the map's axes")];
    d.coord.numbers().expect("numbers").to_vec()
}

/// `[min, max]` of `v`, or null when empty.
fn range(v: impl Iterator<Item = f64>) -> Value {
    let v: Vec<f64> = v.collect();
    if v.is_empty() {
        return Value::Null;
    }
    json!([
        v.iter().copied().fold(f64::INFINITY, f64::min),
        v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    ])
}

/// Where the island lies (ok cells with ratio < 0 whose rigid twin yaws
/// normally): its share of the ok cells, its frequency and k₀ extent, its
/// frequencies at the k₀ nearest the paper's; and the cells where the
/// rigid wing's own authority is < 0.
fn island_numbers(c: &[Cell]) -> Value {
    let ok: Vec<&Cell> = c.iter().filter(|x| x.ok).collect();
    let rev: Vec<&Cell> = c.iter().filter(|x| x.anomalous()).collect();
    let rigid_rev: Vec<&Cell> = ok.iter().copied().filter(|x| x.rigid <= 0.0).collect();
    let k_near = c
        .iter()
        .map(|x| x.k0)
        .min_by(|a, b| {
            (a.ln() - K0.ln())
                .abs()
                .total_cmp(&(b.ln() - K0.ln()).abs())
        })
        .unwrap_or(f64::NAN);
    let row: Vec<&Cell> = c.iter().filter(|x| x.k0 == k_near).collect();
    json!({
        "cells": c.len(),
        "ok": ok.len(),
        "reversed": rev.len(),
        "reversed_fraction_of_ok": rev.len() as f64 / ok.len().max(1) as f64,
        "reversed_freq_range_hz": range(rev.iter().map(|x| x.freq)),
        "reversed_k0_range_uNm_per_rad": range(rev.iter().map(|x| x.k0)),
        "k0_nearest_paper": k_near,
        "reversed_bands_at_that_k0_hz": bands(&row.iter().map(|x| x.freq).collect::<Vec<_>>(), &row.iter().map(|x| x.anomalous()).collect::<Vec<_>>()),
        "most_negative_authority_uNm": rev.iter().map(|x| x.ratio * x.rigid).reduce(f64::min),
        "rigid_reversed_cells": rigid_rev.len(),
        "rigid_reversed_freq_range_hz": range(rigid_rev.iter().map(|x| x.freq)),
    })
}

fn heatmap(g: &Grid, quick: bool, v: &Variant, tag: &str, m: &Map, op: f64) -> Heatmap {
    let c = cells(m);
    Heatmap {
        title: format!("({tag}) A/A_rigid, linear hinge, {}", v.label),
        subtitle: stamp(quick),
        x: PlotAxis {
            label: "drive frequency [Hz]".into(),
            values: axis(m, "freq"),
            log: false,
        },
        y: PlotAxis {
            label: "hinge stiffness k0 [µN·m/rad]".into(),
            values: axis(m, "k0"),
            log: true,
        },
        z: c.iter().map(|x| x.ratio).collect(),
        masked: c.iter().map(|x| !x.ok).collect(),
        hatched: c.iter().map(|x| x.ok && x.rigid <= 0.0).collect(),
        hatch_label: "the rigid wing's own authority ≤ 0 here: the ratio's sign flips with it".into(),
        bar_label: "authority ratio (1 = rigid-like, < 0 = reversed)".into(),
        diverging: true,
        zero_contour: true,
        limit: Some(1.2),
        points: op
            .is_finite()
            .then(|| MapPoint {
                x: op,
                y: K0,
                label: format!("operating point, {op:.1} Hz"),
            })
            .into_iter()
            .collect(),
        note: format!(
            "{}–{} Hz × k0 {}–{} µN·m/rad; black line: ratio = 0; grey: not ok; ◇: this model's operating point.",
            g.freq.0, g.freq.1, g.k0.0, g.k0.1
        ),
        ..Heatmap::default()
    }
}

/// `fig_robustness_island` (PNG + SVG, two panels), its CSV, and where the
/// island lies under each model; `ops` are the default and all-options
/// operating points (Hz, NaN: none).
pub fn reversed_island(
    out: &Path,
    quick: bool,
    num: &Numerics,
    ops: (f64, f64),
    backend: &mut dyn Backend,
    w: &mut Written,
) -> Result<Value, ReproduceError> {
    let g = if quick { &QUICK } else { &FULL };
    let def = map(g, num, &DEFAULT, backend)?;
    let all = map(g, num, &ALL, backend)?;
    let (cd, ca) = (cells(&def), cells(&all));
    let rows: Vec<Vec<f64>> = cd
        .iter()
        .zip(&ca)
        .map(|(d, a)| {
            let st = |ok: bool| if ok { 0.0 } else { 1.0 };
            vec![
                d.freq,
                d.k0,
                d.ratio,
                d.rigid,
                st(d.ok),
                a.ratio,
                a.rigid,
                st(a.ok),
            ]
        })
        .collect();
    w.push(csv(
        out,
        "fig_robustness_island.csv",
        &[
            "freq_hz",
            "k0_uNm_per_rad",
            "authority_ratio_default",
            "rigid_authority_default_uNm",
            "not_ok_default",
            "authority_ratio_all_options",
            "rigid_authority_all_options_uNm",
            "not_ok_all_options",
        ],
        &rows,
    )?);
    let maps = [
        heatmap(g, quick, &DEFAULT, "a", &def, ops.0),
        heatmap(g, quick, &ALL, "b", &all, ops.1),
    ];
    w.extend(render_row(&maps, &out.join("fig_robustness_island"))?);
    Ok(json!({
        "simulations": def.simulations + all.simulations,
        "grid": {
            "freq_hz": [g.freq.0, g.freq.1, g.freq.2],
            "k0_uNm_per_rad_log": [g.k0.0, g.k0.1, g.k0.2],
            "kappa": [0.5 - H, 0.5, 0.5 + H],
        },
        "default": island_numbers(&cd),
        "all": island_numbers(&ca),
    }))
}
