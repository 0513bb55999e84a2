//! The hinge design map (what the paper's conclusion leaves open): for
//! every stop hinge over stiffness k₀ × stop angle ψ₀, and for the linear
//! hinge over k₀, the yaw authority ratio at the design's own operating
//! point (the frequency of its largest L/D at κ = 0.5, MODEL.md §7), and
//! the L/D reached there. The stop hinge's map is refined in tiles
//! ([`super::hinge_tiles`]: 161 k₀ × 161 ψ₀ at 1 Hz from 60 to 300 Hz);
//! the uniform sweeps of [`FULL`] (≥ 10⁶ simulations) remain for the
//! symmetry map, which needs every frequency (`--quick`: a few hundred).

use std::path::Path;

use serde_json::json;

use super::hinge_tiles::{self, list, TiledMap, Tiling};
use super::in_memory::run_spec;
use super::symmetry::Hinge;
use super::{csv, ReproduceError, Written};
use crate::dataset::{Dataset, STATUS_INFERRED};
use crate::engine::Backend;
use crate::operating_point::{counts, operating_point, Criterion, STATUS_EDGE};
use crate::plot::heatmap::{render, Heatmap, MapPoint, PlotAxis, Strip};
use crate::reduce::SYMMETRY_BROKEN;
use crate::sweep::spec;

/// Frequencies (Hz), stiffnesses (µN·m/rad) and stop angles (°) scanned:
/// (first, last, count) each.
pub struct Grid {
    pub freq: (f64, f64, usize),
    pub k0: (f64, f64, usize),
    pub stop: (f64, f64, usize),
}

/// The full map: 61 frequencies (4 Hz apart) × 72 stiffnesses × 76 stop
/// angles × κ {0.45, 0.5, 0.55} = 1 001 376 stop-hinge simulations, plus
/// 13 176 for the linear hinge and 183 rigid twins.
pub const FULL: Grid = Grid {
    freq: (60.0, 300.0, 61),
    k0: (0.3, 10.0, 72),
    stop: (20.0, 120.0, 76),
};

/// `--quick`: 9 × 4 × 4 × 3 cells at 64 steps per cycle.
pub const QUICK: Grid = Grid {
    freq: (80.0, 240.0, 9),
    k0: (0.5, 4.0, 4),
    stop: (30.0, 90.0, 4),
};

fn spec_text(g: &Grid, hinge: &str, quick: bool) -> String {
    let stop = if hinge == "stop" {
        format!(
            r#""stop": {{"linspace": [{}, {}, {}]}}, "#,
            g.stop.0, g.stop.1, g.stop.2
        )
    } else {
        String::new()
    };
    let numerics = if quick {
        r#", "steps": 64, "transient": 6, "average": 2"#
    } else {
        ""
    };
    format!(
        r#"{{"freq": {{"linspace": [{}, {}, {}]}}, "k0": {{"logspace": [{}, {}, {}]}}, {stop}"kappa": [0.45, 0.5, 0.55], "hinge": "{hinge}", "authority_ratio": true{numerics}}}"#,
        g.freq.0, g.freq.1, g.freq.2, g.k0.0, g.k0.1, g.k0.2
    )
}

fn values(ds: &Dataset, name: &str) -> Vec<f64> {
    ds.vars[name].data.iter().copied().collect()
}

/// One hinge's operating points as flat columns, one entry per design
/// (the stop hinge's `[k0, stop]` row-major, the linear hinge's `[k0]`).
#[derive(Clone)]
struct Designs {
    freq: Vec<f64>,
    lift_to_drag: Vec<f64>,
    psi_abs_mean: Vec<f64>,
    authority: Vec<f64>,
    ratio: Vec<f64>,
    status: Vec<u8>,
}

impl Designs {
    fn of(op: &Dataset) -> Designs {
        Designs {
            freq: values(op, "freq"),
            lift_to_drag: values(op, "lift_to_drag"),
            psi_abs_mean: values(op, "psi_abs_mean"),
            authority: values(op, "authority"),
            ratio: values(op, "authority_ratio"),
            status: op.status.iter().copied().collect(),
        }
    }

    fn of_tiles(m: &TiledMap) -> Designs {
        Designs {
            freq: m.var("freq").to_vec(),
            lift_to_drag: m.var("lift_to_drag").to_vec(),
            psi_abs_mean: m.var("psi_abs_mean").to_vec(),
            authority: m.var("authority").to_vec(),
            ratio: m.var("authority_ratio").to_vec(),
            status: m.status.clone(),
        }
    }

    /// The CSV row of design `c` (stop angle `stop`, ∞ for the linear hinge).
    fn row(&self, c: usize, k0: f64, stop: f64) -> Vec<f64> {
        vec![
            k0,
            stop,
            self.freq[c],
            self.lift_to_drag[c],
            self.psi_abs_mean[c].to_degrees(),
            self.authority[c],
            self.ratio[c],
            self.status[c] as f64,
        ]
    }
}

/// An ok design's operating point: simulated ok, or inferred (filled
/// from ok corners of a refined cell).
fn is_ok(s: u8) -> bool {
    s == 0 || s == STATUS_INFERRED
}

/// A drawn map: both hinges' operating points over one k₀ (× ψ₀) grid.
struct Map {
    stop: Designs,
    lin: Designs,
    k0s: Vec<f64>,
    stops: Vec<f64>,
    /// Frequencies scanned (first, last).
    freq: (f64, f64),
    /// `operating_point::counts` of each hinge.
    stop_counts: serde_json::Value,
    lin_counts: serde_json::Value,
    /// Simulations: stop hinge, linear hinge, rigid twins.
    sims: (usize, usize, usize),
    compute_s: f64,
    /// Stop designs simulated (refined map; empty: all).
    samples: Vec<bool>,
    grid: serde_json::Value,
    /// Per-tile simulations and the like (refined map), for the summary.
    refine: serde_json::Value,
}

/// Both sweeps, run and reduced to their operating points.
struct Swept {
    stop: Designs,
    lin: Designs,
    /// The stop hinge's operating-point dataset (`[k0, stop]`) and the linear one's.
    op_stop: Dataset,
    op_lin: Dataset,
    /// The sweeps themselves (`[freq, k0, stop, kappa]`, `[freq, k0, kappa]`).
    stop_ds: Dataset,
    lin_ds: Dataset,
    k0s: Vec<f64>,
    stops: Vec<f64>,
    /// Simulations: stop hinge, linear hinge, rigid twins.
    sims: (usize, usize, usize),
    compute_s: f64,
}

fn run_sweeps(
    g: &Grid,
    quick: bool,
    backend: &mut dyn Backend,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Swept, ReproduceError> {
    let stop_spec = spec::parse(&spec_text(g, "stop", quick))?;
    let lin_spec = spec::parse(&spec_text(g, "linear", quick))?;
    let started = std::time::Instant::now();
    let (stop_ds, rigid) = run_spec(&stop_spec, backend, progress)?;
    let (lin_ds, _) = run_spec(&lin_spec, backend, &mut |_, _| {})?;
    let compute_s = started.elapsed().as_secs_f64();
    let rigid = rigid.expect("the spec asks for rigid twins");
    let op_stop = operating_point(&stop_ds, Some(&rigid), Criterion::MaxLiftToDrag)?;
    let op_lin = operating_point(&lin_ds, Some(&rigid), Criterion::MaxLiftToDrag)?;
    // op_stop: [k0, stop]; op_lin: [k0].
    let k0s = op_stop.dims[0].coord.numbers().expect("k0").to_vec();
    let stops = op_stop.dims[1].coord.numbers().expect("stop").to_vec();
    let sims = (stop_ds.len(), lin_ds.len(), rigid.len());
    Ok(Swept {
        stop: Designs::of(&op_stop),
        lin: Designs::of(&op_lin),
        op_stop,
        op_lin,
        stop_ds,
        lin_ds,
        k0s,
        stops,
        sims,
        compute_s,
    })
}

/// The refined map: the stop hinge tiled ([`hinge_tiles`]), the linear
/// hinge uniform over the same k₀ and frequencies.
fn refined_map(
    t: &Tiling,
    backend: &mut dyn Backend,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Map, ReproduceError> {
    let started = std::time::Instant::now();
    let m = hinge_tiles::tiled_map(t, backend, progress)?;
    let text = format!(
        r#"{{"freq": {}, "k0": {}, "kappa": [0.45, 0.5, 0.55], "hinge": "linear", "authority_ratio": true{}}}"#,
        t.freq_json(),
        list(&m.k0s),
        t.numerics()
    );
    let (lin_ds, rigid) = run_spec(&spec::parse(&text)?, backend, &mut |_, _| {})?;
    let compute_s = started.elapsed().as_secs_f64();
    let rigid = rigid.expect("the spec asks for rigid twins");
    let op_lin = operating_point(&lin_ds, Some(&rigid), Criterion::MaxLiftToDrag)?;
    let stop = Designs::of_tiles(&m);
    let edge = m.var("edge");
    let tally = |code: &dyn Fn(usize) -> bool| (0..edge.len()).filter(|&d| code(d)).count();
    let st = &stop.status;
    let at_edge = |d: usize, low: bool| st[d] == STATUS_EDGE && (edge[d] < 0.0) == low;
    // ok counts the inferred designs too (filled from ok corners).
    let stop_counts = json!({
        "designs": st.len(),
        "ok": tally(&|d| is_ok(st[d])),
        "inferred": tally(&|d| st[d] == STATUS_INFERRED),
        "edge_low": tally(&|d| at_edge(d, true)),
        "edge_high": tally(&|d| at_edge(d, false)),
        "symmetry_broken": tally(&|d| st[d] == SYMMETRY_BROKEN),
        "not_ok": tally(&|d| !is_ok(st[d]) && st[d] != STATUS_EDGE && st[d] != SYMMETRY_BROKEN),
    });
    let n_stop = (m.simulations() - m.rigid_simulations) as usize;
    Ok(Map {
        lin: Designs::of(&op_lin),
        stop,
        freq: (t.freq.0, t.freq.1),
        stop_counts,
        lin_counts: json!(counts(&op_lin)),
        sims: (
            n_stop,
            lin_ds.len(),
            m.rigid_simulations as usize + rigid.len(),
        ),
        compute_s,
        samples: m.simulated.clone(),
        grid: json!({
            "freq_hz": [t.freq.0, t.freq.1, t.freq.2],
            "k0_uNm_per_rad_log": [t.k0.0, t.k0.1, m.k0s.len()],
            "stop_deg": [t.stop.0, t.stop.1, m.stops.len()],
            "kappa": [0.45, 0.5, 0.55],
            "tiles": [t.tiles, t.tiles],
            "tile_designs": [t.tile, t.tile],
            "tile_start": t.start,
        }),
        refine: json!({
            "tile_simulations": m.tile_simulations,
            "stop_designs_simulated": m.simulated.iter().filter(|&&x| x).count(),
            "sweep_compute_s": m.compute_s,
        }),
        k0s: m.k0s,
        stops: m.stops,
    })
}

impl Swept {
    /// The uniform map, as drawn before refinement (kept for comparison).
    fn map(&self, g: &Grid) -> Map {
        Map {
            stop: self.stop.clone(),
            lin: self.lin.clone(),
            k0s: self.k0s.clone(),
            stops: self.stops.clone(),
            freq: (g.freq.0, g.freq.1),
            stop_counts: json!(counts(&self.op_stop)),
            lin_counts: json!(counts(&self.op_lin)),
            sims: self.sims,
            compute_s: self.compute_s,
            samples: Vec::new(),
            grid: json!({
                "freq_hz": [g.freq.0, g.freq.1, g.freq.2],
                "k0_uNm_per_rad_log": [g.k0.0, g.k0.1, g.k0.2],
                "stop_deg": [g.stop.0, g.stop.1, g.stop.2],
                "kappa": [0.45, 0.5, 0.55],
            }),
            refine: json!(null),
        }
    }
}

/// Run both sweeps, reduce them to operating points, draw the two maps.
pub fn hinge_map(
    out: &Path,
    quick: bool,
    backend: &mut dyn Backend,
    progress: &mut dyn FnMut(u64, u64),
    w: &mut Written,
) -> Result<serde_json::Value, ReproduceError> {
    let g = if quick { &QUICK } else { &FULL };
    let t = if quick {
        &hinge_tiles::QUICK
    } else {
        &hinge_tiles::FULL
    };
    let map = refined_map(t, backend, progress)?;
    w.push(write_csv(out, &map)?);
    draw_maps(out, quick, &map, w)?;
    let s = run_sweeps(g, quick, backend, progress)?;
    let sym = super::symmetry::symmetry_map(
        out,
        Hinge {
            sweep: &s.stop_ds,
            op: &s.op_stop,
        },
        Hinge {
            sweep: &s.lin_ds,
            op: &s.op_lin,
        },
        w,
    )?;
    let mut summary = summary(&map, backend.describe());
    summary["symmetry"] = sym;
    summary["uniform"] = self::summary(&s.map(g), backend.describe());
    Ok(summary)
}

/// `fig_hinge_map.csv`: one row per design, the linear hinge's last.
fn write_csv(out: &Path, s: &Map) -> Result<std::path::PathBuf, ReproduceError> {
    let ns = s.stops.len();
    let mut rows = Vec::new();
    for (i, &k0) in s.k0s.iter().enumerate() {
        for (j, &stop) in s.stops.iter().enumerate() {
            rows.push(s.stop.row(i * ns + j, k0, stop));
        }
    }
    for (i, &k0) in s.k0s.iter().enumerate() {
        rows.push(s.lin.row(i, k0, f64::INFINITY));
    }
    csv(
        out,
        "fig_hinge_map.csv",
        &[
            "k0_uNm_per_rad",
            "stop_deg_inf_is_linear",
            "freq_hz_max_lift_to_drag",
            "lift_to_drag",
            "psi_abs_mean_deg",
            "authority_uNm",
            "authority_ratio",
            "status_0ok_1notperiodic_2diverged_3edge_4symmetrybroken_5inferred",
        ],
        &rows,
    )
}

/// The two maps: x = k0 (log), y = stop angle; the linear hinge as a strip.
fn draw_maps(out: &Path, quick: bool, s: &Map, w: &mut Written) -> Result<(), ReproduceError> {
    let (nk, ns) = (s.k0s.len(), s.stops.len());
    // Heatmap z is laid out z[iy * nx + ix]: transpose [k0, stop].
    let order = || (0..ns).flat_map(move |j| (0..nk).map(move |i| i * ns + j));
    let transpose = |v: &[f64]| -> Vec<f64> { order().map(|c| v[c]).collect() };
    let st_t: Vec<u8> = order().map(|c| s.stop.status[c]).collect();
    let st_l = &s.lin.status;
    let x = PlotAxis {
        label: "hinge stiffness k0 [µN·m/rad]".into(),
        values: s.k0s.clone(),
        log: true,
    };
    let y = PlotAxis {
        label: "stop angle ψ0 [°] (k2/k0 = 20)".into(),
        values: s.stops.clone(),
        log: false,
    };
    let edge_label = format!(
        "L/D largest at the edge of {}–{} Hz, no operating point",
        s.freq.0, s.freq.1
    );
    let default_pt = vec![MapPoint {
        x: 1.5,
        y: 40.0,
        label: "paper's 40° stop".into(),
    }];
    let lin_pt = vec![MapPoint {
        x: 1.5,
        y: 0.5,
        label: "paper's linear hinge".into(),
    }];
    let strip = |z: Vec<f64>| Strip {
        label: "linear".into(),
        masked: st_l.iter().map(|&s| !is_ok(s)).collect(),
        edge: st_l.iter().map(|&s| s == STATUS_EDGE).collect(),
        z,
        points: lin_pt.clone(),
    };
    let base = Heatmap {
        subtitle: super::stamp(quick),
        x,
        y,
        masked: st_t.iter().map(|&s| !is_ok(s)).collect(),
        edge: st_t.iter().map(|&s| s == STATUS_EDGE).collect(),
        samples: if s.samples.is_empty() {
            Vec::new()
        } else {
            order().map(|c| s.samples[c]).collect()
        },
        edge_label,
        points: default_pt,
        ..Heatmap::default()
    };
    let ratio_map = Heatmap {
        title: "Yaw authority ratio A/A_rigid at each design's max-L/D frequency".into(),
        z: transpose(&s.stop.ratio),
        bar_label: "authority ratio (1 = rigid-like, < 0 = reversed)".into(),
        diverging: true,
        zero_contour: true,
        limit: Some(1.2),
        strip: Some(strip(s.lin.ratio.clone())),
        note: "Black line: ratio = 0 (ticks on the linear strip). ◇: the paper's hinges.".into(),
        hatched: st_t.iter().map(|&s| s == SYMMETRY_BROKEN).collect(),
        hatch_label: "symmetry-broken orbit: yaw under a symmetric drive, no authority".into(),
        ..base.clone()
    };
    w.extend(render(&ratio_map, &out.join("fig_hinge_map_authority"))?);
    let ld_map = Heatmap {
        title: "Lift-to-drag ratio L/D at κ = 0.5 at each design's max-L/D frequency".into(),
        z: transpose(&s.stop.lift_to_drag),
        bar_label: "L/D (dimensionless)".into(),
        diverging: false,
        zero_contour: false,
        limit: None,
        strip: Some(strip(s.lin.lift_to_drag.clone())),
        note: "◇: the paper's hinges (k0 = 1.5 µN·m/rad).".into(),
        ..base
    };
    w.extend(render(&ld_map, &out.join("fig_hinge_map_lift_to_drag"))?);
    Ok(())
}

/// `[min, max]` of `v`, or null when it is empty.
fn range_json(v: &[f64]) -> serde_json::Value {
    if v.is_empty() {
        return json!(null);
    }
    json!([
        v.iter().copied().fold(f64::INFINITY, f64::min),
        v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    ])
}

/// The index of the value of `v` nearest `target` under `dist`.
fn nearest(v: &[f64], dist: impl Fn(f64) -> f64) -> usize {
    (0..v.len())
        .min_by(|&a, &b| dist(v[a]).total_cmp(&dist(v[b])))
        .expect("a non-empty axis")
}

/// Which designs keep authority at their operating point, and the numbers
/// of the run (`summary.json`'s `hinge_map`).
fn summary(s: &Map, backend: String) -> serde_json::Value {
    let (nk, ns) = (s.k0s.len(), s.stops.len());
    let (st_s, r_s) = (&s.stop.status, &s.stop.ratio);
    let ok_ratios: Vec<(f64, f64, f64)> = (0..nk * ns)
        .filter(|&c| is_ok(st_s[c]))
        .map(|c| (s.k0s[c / ns], s.stops[c % ns], r_s[c]))
        .collect();
    let reversed: Vec<&(f64, f64, f64)> = ok_ratios.iter().filter(|r| r.2 < 0.0).collect();
    // The largest ψ0 up to which every ok design keeps positive authority.
    let kept_up_to = (0..ns)
        .take_while(|&j| (0..nk).all(|i| !is_ok(st_s[i * ns + j]) || r_s[i * ns + j] > 0.0))
        .last()
        .map(|j| s.stops[j]);
    let lin_ok: Vec<usize> = (0..nk).filter(|&i| is_ok(s.lin.status[i])).collect();
    let lin_reversed: Vec<f64> = lin_ok
        .iter()
        .filter(|&&i| s.lin.ratio[i] < 0.0)
        .map(|&i| s.k0s[i])
        .collect();
    // Nearest design to k0 = 1.5, stop 40°.
    let i = nearest(&s.k0s, |k| (k.ln() - 1.5f64.ln()).abs());
    let j = nearest(&s.stops, |x| (x - 40.0).abs());
    let (n_stop, n_lin, n_rigid) = s.sims;
    let n_sims = n_stop + n_lin + n_rigid;
    json!({
        "simulations": n_sims,
        "stop_hinge_simulations": n_stop,
        "linear_hinge_simulations": n_lin,
        "rigid_twins": n_rigid,
        "compute_s": s.compute_s,
        "simulations_per_s": n_sims as f64 / s.compute_s.max(1e-9),
        "backend": backend,
        "grid": s.grid,
        "refine": s.refine,
        "criterion": "max_lift_to_drag",
        "stop_designs": s.stop_counts,
        "linear_designs": s.lin_counts,
        "stop_reversed_fraction_of_ok": reversed.len() as f64 / ok_ratios.len().max(1) as f64,
        "stop_reversed_k0_range": range_json(&reversed.iter().map(|r| r.0).collect::<Vec<_>>()),
        "stop_reversed_stop_range_deg": range_json(&reversed.iter().map(|r| r.1).collect::<Vec<_>>()),
        "all_ok_designs_positive_for_stop_up_to_deg": kept_up_to,
        "linear_reversed_k0": range_json(&lin_reversed),
        "linear_ok_k0": lin_ok.len(),
        "nearest_to_paper_stop40": {
            "k0": s.k0s[i],
            "stop_deg": s.stops[j],
            "authority_ratio": r_s[i * ns + j],
            "freq_hz": s.stop.freq[i * ns + j],
        },
    })
}
