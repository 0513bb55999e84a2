//! A refined sweep (`"refine"` in the spec, [`crate::refine`]): the rigid
//! twins in full (they span only the axes a rigid wing depends on), then
//! one batch per level through the backend (with `operating_point`: the
//! rounds of the frequency search, each one batch over the level's
//! designs), each level's results kept in
//! `DIR/.flapscape/records/refine/level-<l>.bin` (written whole, with its SHA-256:
//! a run killed between levels resumes at the first level without a valid
//! file; the cells a level needs follow from the levels before it, so they
//! are recomputed, not stored), then the sweep's chunk files over the
//! finest grid: simulated cells as computed, the others status 255
//! (not run) and NaN. Finishing is the uniform sweep's.
//!
//! Level file: one JSON header line (`identity`, `level`, `count`,
//! `compute_s`, `backend`, `fields`), then `count` little-endian u64 flat
//! indices of the finest grid (increasing), `count` status bytes, one
//! column of `count` f64 per summary field, and 32 bytes of SHA-256 of all
//! before.

use std::fs;
use std::path::{Path, PathBuf};
use std::time::Instant;

use ndarray::{ArrayD, IxDyn};
use serde_json::{json, Value};

use super::compute::{Run, Tally};
use super::grid::Grid;
use super::{io_at, SweepError};
use crate::dataset::{grid_dims, Dataset, Variable, STATUS_NOT_RUN};
use crate::engine::Backend;
use crate::refine::spec::{FieldKind, Refine};
use crate::refine::{Corner, Planner};
use crate::store::fs as sfs;
use crate::summary::Summary;

/// `DIR/.flapscape/records/refine/`.
pub const REFINE_DIR: &str = "refine";

/// The simulated cells of the finest grid, in flat order, by column.
#[derive(Clone, Debug, Default)]
pub(super) struct Cells {
    flat: Vec<u64>,
    status: Vec<u8>,
    cols: Vec<Vec<f64>>,
}

impl Cells {
    fn empty() -> Cells {
        Cells {
            cols: vec![Vec::new(); Summary::COUNT],
            ..Cells::default()
        }
    }

    fn of(flat: Vec<u64>, out: &[Summary]) -> Cells {
        let mut c = Cells::empty();
        c.flat = flat;
        c.status = out.iter().map(|s| s.status as u8).collect();
        for (k, f) in Summary::FIELDS.iter().enumerate() {
            c.cols[k] = out.iter().map(|s| (f.get)(s)).collect();
        }
        c
    }

    fn len(&self) -> usize {
        self.flat.len()
    }

    /// Add another level's cells (disjoint from these).
    fn merge(&mut self, other: Cells) {
        let mut order: Vec<(u64, bool, usize)> = self
            .flat
            .iter()
            .enumerate()
            .map(|(i, &f)| (f, false, i))
            .chain(other.flat.iter().enumerate().map(|(i, &f)| (f, true, i)))
            .collect();
        order.sort_unstable();
        let pick = |a: &[f64], b: &[f64]| -> Vec<f64> {
            order
                .iter()
                .map(|&(_, o, i)| if o { b[i] } else { a[i] })
                .collect()
        };
        let cols = self
            .cols
            .iter()
            .zip(&other.cols)
            .map(|(a, b)| pick(a, b))
            .collect();
        let status = order
            .iter()
            .map(|&(_, o, i)| if o { other.status[i] } else { self.status[i] })
            .collect();
        *self = Cells {
            flat: order.iter().map(|x| x.0).collect(),
            status,
            cols,
        };
    }

    /// Columns and statuses of flat range `start .. start + count`.
    pub fn range(&self, start: u64, count: u64) -> (Vec<Vec<f64>>, Vec<u8>) {
        let mut cols = vec![vec![f64::NAN; count as usize]; Summary::COUNT];
        let mut status = vec![STATUS_NOT_RUN; count as usize];
        let lo = self.flat.partition_point(|&f| f < start);
        let hi = self.flat.partition_point(|&f| f < start + count);
        for i in lo..hi {
            let j = (self.flat[i] - start) as usize;
            status[j] = self.status[i];
            for (k, c) in cols.iter_mut().enumerate() {
                c[j] = self.cols[k][i];
            }
        }
        (cols, status)
    }

    /// The grid's dataset with these cells (others NaN, not run).
    fn dataset(&self, g: &Grid) -> Result<Dataset, SweepError> {
        let mut ds = Dataset::new(grid_dims(g));
        let shape = ds.shape();
        let n = g.len() as usize;
        for (k, f) in Summary::FIELDS.iter().enumerate() {
            let mut v = vec![f64::NAN; n];
            for (i, &fl) in self.flat.iter().enumerate() {
                v[fl as usize] = self.cols[k][i];
            }
            let data = ArrayD::from_shape_vec(IxDyn(&shape), v).expect("shape");
            ds.insert(f.name, Variable::of_field(f, data))
                .map_err(refine_err)?;
        }
        let mut st = vec![STATUS_NOT_RUN; n];
        for (i, &fl) in self.flat.iter().enumerate() {
            st[fl as usize] = self.status[i];
        }
        ds.set_status(ArrayD::from_shape_vec(IxDyn(&shape), st).expect("shape"))
            .map_err(refine_err)?;
        Ok(ds)
    }
}

fn refine_err(e: impl std::fmt::Display) -> SweepError {
    SweepError::Refine(e.to_string())
}

/// What the refinement did, for the group attribute `refine`.
#[derive(Clone, Debug, Default)]
struct Levels {
    simulations: Vec<u64>,
    compute_s: Vec<f64>,
}

/// Run the refinement and write the sweep's and the rigid twins' chunk
/// files that have no receipt; leaves `run.refined` and `run.refine_attrs`
/// set for finishing.
pub(super) fn compute(
    run: &mut Run,
    r: &Refine,
    backend: &mut dyn Backend,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Tally, SweepError> {
    let done = super::receipt::Done::list(run.dir, &run.plans)?;
    let mut tally = Tally {
        chunks_before: done.count(),
        ..Tally::default()
    };
    let rigid = rigid_twins(run, backend, &done, &mut tally)?;
    let grid = run.plans[0].grid.clone();
    let mut planner = Planner::new(r.lattice.clone(), r.margin);
    let mut cells = Cells::empty();
    let mut levels = Levels::default();
    let total = grid.len();
    loop {
        let l = planner.level();
        let points = planner.points();
        let searched = matches!(r.kind, FieldKind::OperatingPoint(_));
        let flats = (!searched).then(|| expand(&grid, r, &points));
        let (level, secs) = match read_level(run.dir, l, &run.ident.hash, flats.as_deref()) {
            Some(c) => c,
            None => {
                let t0 = Instant::now();
                let base = cells.len() as u64;
                let mut batch = |flats: &[u64]| -> Result<Vec<Summary>, SweepError> {
                    let params: Vec<_> = flats.iter().map(|&f| grid.params(f)).collect();
                    Ok(backend.run(&params, &run.spec.numerics, &mut |j| {
                        progress(base + j, total)
                    })?)
                };
                let c = match (&r.kind, flats) {
                    (FieldKind::OperatingPoint(crit), _) => {
                        search_level(&grid, r, *crit, &points, &mut batch)?
                    }
                    (_, Some(flats)) => {
                        let out = batch(&flats)?;
                        Cells::of(flats, &out)
                    }
                    (_, None) => unreachable!("flats are planned unless searched"),
                };
                let secs = t0.elapsed().as_secs_f64();
                write_level(run.dir, l, &run.ident.hash, &c, secs, &backend.describe())?;
                tally.compute_s += secs;
                tally.simulated += c.len() as u64;
                (c, secs)
            }
        };
        levels.simulations.push(level.len() as u64);
        levels.compute_s.push(secs);
        cells.merge(level);
        progress(cells.len() as u64, total);
        let view = FieldView::of(r, &cells.dataset(&grid)?, rigid.as_ref(), &grid)?;
        if !planner.advance(|p| view.corner(r.lattice.ravel(p), r.level)) {
            break;
        }
    }
    run.refine_attrs = Some(attrs(r, run, &levels, &cells));
    run.refined = Some(cells);
    for c in 0..run.plans[0].layout.count() {
        if !done.has(0, c) {
            run.store_refined_unit(c, 0.0, &backend.describe())?;
            tally.chunks_computed += 1;
        }
    }
    Ok(tally)
}

/// A refined spec run in memory, with no store and no level files (for
/// `reproduce`, whose maps are reduced at once): the finest grid's
/// dataset (cells not simulated not run and NaN; attribute `refine` with
/// the refined axes and start, as [`crate::refine::infer::fill_refined`]
/// reads it), the rigid twins when the spec has them, and the
/// simulations run (rigid twins included).
pub fn run_in_memory(
    spec: &crate::sweep::spec::Spec,
    backend: &mut dyn Backend,
) -> Result<(Dataset, Option<Dataset>, u64), SweepError> {
    let r = spec
        .refine
        .as_ref()
        .ok_or_else(|| refine_err("the spec has no `refine`"))?;
    let grid = Grid::new(spec);
    grid.validate_all()?;
    let rigid = match spec.authority_ratio.then(|| grid.rigid_twin()) {
        Some(g) => {
            let out = backend.run(&g.params_range(0, g.len()), &spec.numerics, &mut |_| {})?;
            Some(Cells::of((0..g.len()).collect(), &out).dataset(&g)?)
        }
        None => None,
    };
    let mut planner = Planner::new(r.lattice.clone(), r.margin);
    let mut cells = Cells::empty();
    loop {
        let points = planner.points();
        let mut batch = |flats: &[u64]| -> Result<Vec<Summary>, SweepError> {
            let params: Vec<_> = flats.iter().map(|&f| grid.params(f)).collect();
            Ok(backend.run(&params, &spec.numerics, &mut |_| {})?)
        };
        let level = match &r.kind {
            FieldKind::OperatingPoint(crit) => search_level(&grid, r, *crit, &points, &mut batch)?,
            _ => {
                let flats = expand(&grid, r, &points);
                let out = batch(&flats)?;
                Cells::of(flats, &out)
            }
        };
        cells.merge(level);
        let view = FieldView::of(r, &cells.dataset(&grid)?, rigid.as_ref(), &grid)?;
        if !planner.advance(|p| view.corner(r.lattice.ravel(p), r.level)) {
            break;
        }
    }
    let mut ds = cells.dataset(&grid)?;
    let axes: Vec<&str> = r.axes.iter().map(|&a| grid.axes[a].key.as_str()).collect();
    ds.attrs
        .insert("refine".into(), json!({"axes": axes, "start": r.start}));
    let n = cells.len() as u64 + rigid.as_ref().map_or(0, |d| d.len() as u64);
    Ok((ds, rigid, n))
}

/// The rigid twins of every cell, simulated in one batch (when the spec
/// has them); their chunk files are written where no receipt exists.
fn rigid_twins(
    run: &Run,
    backend: &mut dyn Backend,
    done: &super::receipt::Done,
    tally: &mut Tally,
) -> Result<Option<Dataset>, SweepError> {
    let Some(st) = run.plans.get(1) else {
        return Ok(None);
    };
    let params = st.grid.params_range(0, st.grid.len());
    let t0 = Instant::now();
    let out = backend.run(&params, &run.spec.numerics, &mut |_| {})?;
    let secs = t0.elapsed().as_secs_f64();
    tally.compute_s += secs;
    tally.simulated += out.len() as u64;
    let all = Cells::of((0..st.grid.len()).collect(), &out);
    for c in 0..st.layout.count() {
        if !done.has(1, c) {
            let (start, count) = st.layout.cells(c);
            let (cols, status) = all.range(start, count);
            run.store_unit(1, c, &cols, &status, secs, &backend.describe())?;
            tally.chunks_computed += 1;
        }
    }
    Ok(Some(all.dataset(&st.grid)?))
}

/// The finest-grid flat indices of design points `points` (refined-axis
/// indices) with every value of the other axes, increasing.
fn expand(g: &Grid, r: &Refine, points: &[Vec<usize>]) -> Vec<u64> {
    let others: Vec<usize> = (0..g.axes.len()).filter(|a| !r.axes.contains(a)).collect();
    let other_shape: Vec<usize> = others.iter().map(|&a| g.axes[a].len()).collect();
    let n_other: usize = other_shape.iter().product();
    let mut out = Vec::with_capacity(points.len() * n_other);
    let mut idx = vec![0usize; g.axes.len()];
    for p in points {
        for (&a, &v) in r.axes.iter().zip(p) {
            idx[a] = v;
        }
        for mut o in 0..n_other {
            for (j, &a) in others.iter().enumerate().rev() {
                idx[a] = o % other_shape[j];
                o /= other_shape[j];
            }
            out.push(g.ravel(&idx));
        }
    }
    out.sort_unstable();
    out
}

/// Simulate cells (finest-grid flat indices) as one backend batch.
type Batch<'a> = dyn FnMut(&[u64]) -> Result<Vec<Summary>, SweepError> + 'a;

/// A level of an operating-point refinement: for every new design (and
/// every value of the axes that are neither refined, `freq` nor κ) the
/// frequency search of [`crate::refine::search`] on κ = 0.5, its rounds
/// batched over all designs, then the other κ values at the frequency
/// found.
fn search_level(
    g: &Grid,
    r: &Refine,
    crit: crate::operating_point::Criterion,
    points: &[Vec<usize>],
    batch: &mut Batch,
) -> Result<Cells, SweepError> {
    use crate::refine::search::Search;
    let pos = |k: &str| {
        g.axes
            .iter()
            .position(|a| a.key == k)
            .expect("checked by refine::spec")
    };
    let (fa, ka) = (pos("freq"), pos("kappa"));
    let kappa = match &g.axes[ka].values {
        crate::sweep::spec::AxisValues::Number(v) => v.clone(),
        crate::sweep::spec::AxisValues::Hinge(_) | crate::sweep::spec::AxisValues::Option(_) => {
            Vec::new()
        }
    };
    let center = kappa
        .iter()
        .position(|k| (k - 0.5).abs() < 1e-9)
        .unwrap_or(0);
    // One template per search: the design's indices, the other axes', κ = 0.5.
    let mut fixed = r.clone();
    fixed.axes.extend([fa, ka]);
    // (expand leaves freq and κ at index 0; `at` sets them.)
    let templates: Vec<Vec<usize>> = expand(g, &fixed, points)
        .into_iter()
        .map(|f| g.unravel(f))
        .collect();
    let crit_field = Summary::field(crit.variable()).expect("a summary field");
    let nf = g.axes[fa].len();
    let mut searches = vec![Search::new(nf); templates.len()];
    let mut cells = Cells::empty();
    let at = |t: &[usize], f: usize, k: usize| {
        let mut i = t.to_vec();
        i[fa] = f;
        i[ka] = k;
        g.ravel(&i)
    };
    loop {
        let mut flats = Vec::new();
        let mut who = Vec::new();
        for (u, s) in searches.iter_mut().enumerate() {
            for f in s.next_round() {
                flats.push(at(&templates[u], f, center));
                who.push((u, f));
            }
        }
        if flats.is_empty() {
            break;
        }
        let out = batch(&flats)?;
        for (&(u, f), s) in who.iter().zip(&out) {
            let ok = s.status == crate::summary::Status::Ok;
            searches[u].tell(f, if ok { (crit_field.get)(s) } else { f64::NAN });
        }
        cells.merge(Cells::of(flats, &out));
    }
    let flats: Vec<u64> = searches
        .iter()
        .zip(&templates)
        .filter_map(|(s, t)| s.best().map(|b| (b, t)))
        .flat_map(|(b, t)| {
            (0..kappa.len())
                .filter(|&k| k != center)
                .map(move |k| at(t, b, k))
                .collect::<Vec<_>>()
        })
        .collect();
    if !flats.is_empty() {
        let out = batch(&flats)?;
        cells.merge(Cells::of(flats, &out));
    }
    Ok(cells)
}

/// The field over the design points: per design (lattice flat index) its
/// components (value, error bar, status).
struct FieldView {
    n_comp: usize,
    rows: Vec<(f64, f64, u8)>,
}

impl FieldView {
    fn of(
        r: &Refine,
        ds: &Dataset,
        rigid: Option<&Dataset>,
        g: &Grid,
    ) -> Result<FieldView, SweepError> {
        let (fds, err_name) = match &r.kind {
            FieldKind::Summary => (
                ds.clone(),
                crate::summary::Summary::field(&r.var)
                    .and_then(|f| f.error)
                    .map(String::from),
            ),
            FieldKind::Reduction => (
                crate::reduce::reduce(ds, rigid)
                    .map_err(refine_err)?
                    .dataset,
                Some(format!("{}_err", r.var)),
            ),
            FieldKind::OperatingPoint(c) => (
                crate::operating_point::operating_point(ds, rigid, *c).map_err(refine_err)?,
                Some(format!("{}_err", r.var)),
            ),
        };
        let names: Vec<&str> = r.axes.iter().map(|&a| g.axes[a].key.as_str()).collect();
        let pos: Vec<usize> = names
            .iter()
            .map(|n| fds.dim_index(n))
            .collect::<Result<_, _>>()
            .map_err(refine_err)?;
        let mut perm = pos.clone();
        perm.extend((0..fds.dims.len()).filter(|k| !pos.contains(k)));
        let flat = |a: &ArrayD<f64>| -> Vec<f64> {
            a.view()
                .permuted_axes(perm.as_slice())
                .iter()
                .copied()
                .collect()
        };
        let v = flat(&fds.var(&r.var).map_err(refine_err)?.data);
        let e = match err_name.as_deref().and_then(|n| fds.vars.get(n)) {
            Some(x) => flat(&x.data),
            None => vec![f64::NAN; v.len()],
        };
        let s: Vec<u8> = fds
            .status
            .view()
            .permuted_axes(perm.as_slice())
            .iter()
            .copied()
            .collect();
        let n_design = r.lattice.len() as usize;
        Ok(FieldView {
            n_comp: v.len() / n_design.max(1),
            rows: (0..v.len()).map(|i| (v[i], e[i], s[i])).collect(),
        })
    }

    fn corner(&self, design: u64, level: f64) -> Corner {
        let i = design as usize * self.n_comp;
        Corner::of(self.rows[i..i + self.n_comp].iter().copied(), level)
    }
}

/// The group attribute `refine`.
fn attrs(r: &Refine, run: &Run, levels: &Levels, cells: &Cells) -> Value {
    let g = &run.plans[0].grid;
    json!({
        "field": r.field,
        "level": r.level,
        "start": r.start,
        "margin": r.margin,
        "levels": r.lattice.levels,
        "axes": r.axes.iter().map(|&a| g.axes[a].key.clone()).collect::<Vec<_>>(),
        "simulations_per_level": levels.simulations,
        "compute_s_per_level": levels.compute_s,
        "simulations": cells.len(),
        "finest_cells": g.len(),
        "rigid_simulations": run.plans.get(1).map_or(0, |s| s.grid.len()),
    })
}

fn level_path(dir: &Path, l: u32) -> PathBuf {
    dir.join(super::META_DIR)
        .join(REFINE_DIR)
        .join(format!("level-{l}.bin"))
}

fn write_level(
    dir: &Path,
    l: u32,
    identity: &str,
    c: &Cells,
    compute_s: f64,
    backend: &str,
) -> Result<(), SweepError> {
    let header = json!({
        "identity": identity, "level": l, "count": c.len(), "compute_s": compute_s,
        "backend": backend, "fields": Summary::COUNT,
    });
    let mut b = serde_json::to_vec(&header).expect("json");
    b.push(b'\n');
    for f in &c.flat {
        b.extend_from_slice(&f.to_le_bytes());
    }
    b.extend_from_slice(&c.status);
    for col in &c.cols {
        for x in col {
            b.extend_from_slice(&x.to_le_bytes());
        }
    }
    let sum = crate::store::FileSum::of(&b).sha256;
    b.extend_from_slice(&hex32(&sum));
    let p = level_path(dir, l);
    let parent = p.parent().expect("has a parent");
    fs::create_dir_all(parent).map_err(io_at(parent))?;
    sfs::write_whole(&p, &b).map_err(io_at(&p))
}

fn hex32(hex: &str) -> Vec<u8> {
    (0..hex.len() / 2)
        .filter_map(|i| u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).ok())
        .collect()
}

/// Level `l`'s cells and compute seconds from its file, when it is whole,
/// of this sweep, and holds exactly `flats`; None otherwise (recompute).
fn read_level(dir: &Path, l: u32, identity: &str, flats: Option<&[u64]>) -> Option<(Cells, f64)> {
    let b = fs::read(level_path(dir, l)).ok()?;
    let (body, sum) = b.split_at(b.len().checked_sub(32)?);
    if hex32(&crate::store::FileSum::of(body).sha256) != sum {
        return None;
    }
    let nl = body.iter().position(|&x| x == b'\n')?;
    let h: Value = serde_json::from_slice(&body[..nl]).ok()?;
    let n = h["count"].as_u64()? as usize;
    if h["identity"] != identity || h["level"] != l || flats.is_some_and(|f| f.len() != n) {
        return None;
    }
    if h["fields"].as_u64()? as usize != Summary::COUNT {
        return None;
    }
    let rest = &body[nl + 1..];
    if rest.len() != n * 8 + n + Summary::COUNT * n * 8 {
        return None;
    }
    let f64s = |s: &[u8]| -> Vec<f64> {
        s.chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8")))
            .collect()
    };
    let flat: Vec<u64> = rest[..n * 8]
        .chunks_exact(8)
        .map(|c| u64::from_le_bytes(c.try_into().expect("8")))
        .collect();
    if flats.is_some_and(|f| f != flat) || flat.windows(2).any(|w| w[1] <= w[0]) {
        return None;
    }
    let status = rest[n * 8..n * 9].to_vec();
    let cols = rest[n * 9..].chunks_exact(n * 8).map(f64s).collect();
    let cells = if n == 0 {
        Cells::empty()
    } else {
        Cells { flat, status, cols }
    };
    Some((cells, h["compute_s"].as_f64().unwrap_or(0.0)))
}
