//! Reductions of a finished sweep (MODEL.md §7): yaw authority
//! A = ∂τ_yaw/∂κ at κ = 0.5, the authority ratio A / A_rigid, and L/D at
//! κ = 0.5, each over the sweep's dimensions without κ.
//!
//! * Central difference (τ(0.5 + h) − τ(0.5 − h)) / 2h when the κ axis is
//!   exactly {0.5 − h, 0.5, 0.5 + h} (in any order).
//! * Otherwise the least-squares slope Σ(κ − ½)τ / Σ(κ − ½)² over a κ axis
//!   symmetric about 0.5 (for three points this is the central difference).
//!
//! [`reduce`] maps [`Dataset`]s to a [`Dataset`]; [`reduce_dir`] reads the
//! sweep (and `rigid/`) from a store and writes group `reduced/` into it
//! (arrays `authority`, `lift_to_drag`, `authority_ratio`,
//! `rigid_authority`, each with its error bar `<name>_err` propagated from
//! the simulations' (absolute values through the κ rule; first order for
//! the ratio), `status`; the κ rule in the group's attributes), and,
//! when asked, a CSV table of the reduced cells.
//!
//! A reduced cell is NaN in every reduced array, and its status is the
//! worst status among them, when any simulation that contributes to it (the
//! κ points with non-zero weight, κ = 0.5 when L/D is reduced, and the rigid
//! twins when the ratio is) is not ok.
//!
//! **Mirror branches.** MODEL.md §9's yaw(0.5) = 0 and yaw(κ) = −yaw(1 − κ)
//! hold on the drive's symmetric orbit only; a wing that has lost it
//! settles on one of a pair of mirror-image orbits (issue 24), and a κ rule
//! across them is no derivative. Where the sweep has error bars and every κ
//! point is ok, [`symmetry_broken`] checks, within [`SYMMETRY_SIGMAS`]
//! error bars: yaw(0.5) ≈ 0, yaw(0.5 − h) ≈ −yaw(0.5 + h) for each pair,
//! and (with κ = 0.5 on the axis) that the one-sided slopes agree. A cell
//! that fails has status [`SYMMETRY_BROKEN`] (4, `symmetry_broken`): NaN
//! in every array but `trim_yaw`, |τ_yaw(0.5)| (the yaw the wing makes
//! under a symmetric command; NaN where κ = 0.5 did not settle), which
//! every cell with an ok κ = 0.5 has.

use std::io;
use std::path::{Path, PathBuf};

use ndarray::{ArrayD, Axis, Zip};
use serde::{Deserialize, Serialize};
use serde_json::json;

use crate::dataset::{Dataset, DatasetError, Variable};
use crate::status_counts::Counts;
pub use crate::status_counts::SYMMETRY_BROKEN;
use crate::store::{self, StoreError};

/// Symmetric about 0.5 to this tolerance.
const TOL: f64 = 1e-9;

/// The store group reductions are written to.
pub const REDUCED_GROUP: &str = "reduced";

/// How the κ derivative is taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    CentralDifference,
    LeastSquares,
}

impl Method {
    /// The method in words, for messages.
    pub fn words(self) -> &'static str {
        match self {
            Method::CentralDifference => "central difference",
            Method::LeastSquares => "least squares",
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.words())
    }
}

/// The weights w_j with A = Σ_j w_j τ(κ_j).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KappaRule {
    pub method: Method,
    /// κ values in axis order.
    pub values: Vec<f64>,
    /// One weight per κ value (1/κ units).
    pub weights: Vec<f64>,
    /// Index of κ = 0.5 on the axis, if it is there.
    pub center: Option<usize>,
}

/// Failures of `reduce`.
#[derive(Debug, thiserror::Error)]
pub enum ReduceError {
    #[error("the sweep has no kappa axis: authority needs kappa values symmetric about 0.5, e.g. \"kappa\": [0.45, 0.5, 0.55]")]
    NoKappa,
    #[error("kappa axis {0:?} is not symmetric about 0.5 (needs at least two values, each κ with 1 − κ)")]
    NotSymmetric(Vec<f64>),
    #[error("the rigid twins do not cover the sweep's axes (missing `{0}`)")]
    RigidAxes(String),
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: io::Error },
}

/// The derivative rule for a κ axis.
pub fn kappa_rule(values: &[f64]) -> Result<KappaRule, ReduceError> {
    let not_sym = || ReduceError::NotSymmetric(values.to_vec());
    let symmetric = values
        .iter()
        .all(|&k| values.iter().any(|&m| (k + m - 1.0).abs() <= TOL));
    let spread: f64 = values.iter().map(|k| (k - 0.5).powi(2)).sum();
    if !symmetric || spread <= TOL * TOL {
        return Err(not_sym());
    }
    let center = values.iter().position(|k| (k - 0.5).abs() <= TOL);
    let three = values.len() == 3 && center.is_some();
    let weights: Vec<f64> = if three {
        let h = values.iter().map(|k| (k - 0.5).abs()).fold(0.0, f64::max);
        values
            .iter()
            .map(|&k| {
                if (k - 0.5).abs() <= TOL {
                    0.0
                } else {
                    (k - 0.5).signum() / (2.0 * h)
                }
            })
            .collect()
    } else {
        values.iter().map(|k| (k - 0.5) / spread).collect()
    };
    Ok(KappaRule {
        method: if three {
            Method::CentralDifference
        } else {
            Method::LeastSquares
        },
        values: values.to_vec(),
        weights,
        center,
    })
}

/// Σ_j w_j x[…, j, …] along axis `k` (zero weights skipped, so a NaN there
/// does not leak in).
pub fn contract(x: &ArrayD<f64>, k: usize, weights: &[f64]) -> ArrayD<f64> {
    assert_eq!(weights.len(), x.shape()[k]);
    let mut out = x.index_axis(Axis(k), 0).mapv(|_| 0.0);
    for (j, &w) in weights.iter().enumerate() {
        if w != 0.0 {
            out.scaled_add(w, &x.index_axis(Axis(k), j));
        }
    }
    out
}

/// The worst (largest) status code along axis `k` over the positions where
/// `used` is true.
pub fn worst(status: &ArrayD<u8>, k: usize, used: &[bool]) -> ArrayD<u8> {
    let mut out = status.index_axis(Axis(k), 0).mapv(|_| 0u8);
    for (j, _) in used.iter().enumerate().filter(|(_, &u)| u) {
        Zip::from(&mut out)
            .and(&status.index_axis(Axis(k), j))
            .for_each(|o, &s| *o = (*o).max(s));
    }
    out
}

/// The error bar of Σ_j w_j x_j from the error bars e_j of the x_j along
/// axis `k`: Σ_j |w_j|·|e_j| (worst case, as the κ rule is linear; zero
/// weights skipped).
pub(crate) fn contract_err(e: &ArrayD<f64>, k: usize, weights: &[f64]) -> ArrayD<f64> {
    let abs_weights: Vec<f64> = weights.iter().map(|w| w.abs()).collect();
    contract(&e.mapv(f64::abs), k, &abs_weights)
}

/// The error bar of a ratio a / r from the bars of a and r, to first
/// order: δ(a/r) = (δa + |a/r|·δr)/|r|.
pub(crate) fn ratio_err(a: f64, a_err: f64, r: f64, r_err: f64) -> f64 {
    (a_err + (a / r).abs() * r_err) / r.abs()
}

/// [`ratio_err`] element-wise.
pub(crate) fn ratio_err_of(
    a: &ArrayD<f64>,
    a_err: &ArrayD<f64>,
    r: &ArrayD<f64>,
    r_err: &ArrayD<f64>,
) -> ArrayD<f64> {
    let mut out = a_err.clone();
    Zip::from(&mut out)
        .and(a)
        .and(r)
        .and(r_err)
        .for_each(|e, &a, &r, &er| *e = ratio_err(a, *e, r, er));
    out
}

/// Broadcast `x`, whose dimensions `src` are some of `dst` (with equal
/// coordinates), to the dimensions `dst`.
pub fn broadcast<T: Clone>(
    src: &[crate::dataset::Dim],
    x: &ArrayD<T>,
    dst: &[crate::dataset::Dim],
) -> Result<ArrayD<T>, ReduceError> {
    align(src, x, dst, |a, b| a.name == b.name && a.coord == b.coord)
        .map_err(ReduceError::RigidAxes)
}

/// Broadcast `x` over dimensions `src` to `dst`, each of `src` being the
/// one of `dst` that `same` matches (in any order); the error names a
/// dimension of `src` that matches none (or one already taken).
pub(crate) fn align<T: Clone>(
    src: &[crate::dataset::Dim],
    x: &ArrayD<T>,
    dst: &[crate::dataset::Dim],
    same: impl Fn(&crate::dataset::Dim, &crate::dataset::Dim) -> bool,
) -> Result<ArrayD<T>, String> {
    let mut pos: Vec<usize> = Vec::with_capacity(src.len());
    for d in src {
        match dst.iter().position(|e| same(d, e)) {
            Some(p) if !pos.contains(&p) => pos.push(p),
            _ => return Err(d.name.clone()),
        }
    }
    // Put x's axes in dst's order, then add the axes it lacks.
    let mut order: Vec<usize> = (0..src.len()).collect();
    order.sort_by_key(|&j| pos[j]);
    let placed: Vec<usize> = order.iter().map(|&j| pos[j]).collect();
    let mut v = x.view().permuted_axes(order.as_slice());
    for k in 0..dst.len() {
        if !placed.contains(&k) {
            v.insert_axis_inplace(Axis(k));
        }
    }
    let shape: Vec<usize> = dst.iter().map(|d| d.len()).collect();
    Ok(v.broadcast(shape.as_slice())
        .ok_or_else(|| "(shapes)".to_string())?
        .to_owned())
}

/// Error bars a symmetric orbit's yaw identities may miss by before a cell
/// is [`SYMMETRY_BROKEN`]. The bars are already twice the geometric
/// estimate (`reference::settle`); 3 more keeps a symmetric wing whose bar
/// is still a little optimistic out, and the broken ones (issue 24: |τ_yaw|
/// above ten bars, 4.76 µN·m against bars of 1e-5) in.
pub const SYMMETRY_SIGMAS: f64 = 3.0;

/// Relative round-off floor of the identities: of the largest |yaw| among
/// the cell's κ points (an f64 symmetric orbit's yaw(0.5) is ~1e-12 of it).
const SYMMETRY_FLOOR: f64 = 1e-6;

/// The cells (over the dimensions without axis `k`) whose yaw along the κ
/// axis breaks the drive's symmetry ([module docs](self)): any of yaw(0.5)
/// ≈ 0, yaw(0.5 − h) ≈ −yaw(0.5 + h), equal one-sided slopes fails by more
/// than [`SYMMETRY_SIGMAS`] error bars plus a round-off floor. NaN inputs
/// (a κ point not ok) compare false, so such cells are not flagged here.
pub fn symmetry_broken(
    yaw: &ArrayD<f64>,
    yaw_err: &ArrayD<f64>,
    k: usize,
    rule: &KappaRule,
) -> ArrayD<bool> {
    let kv = &rule.values;
    // Index pairs (0.5 − h, 0.5 + h).
    let pairs: Vec<(usize, usize)> = (0..kv.len())
        .filter(|&i| kv[i] < 0.5 - TOL)
        .filter_map(|i| {
            (0..kv.len())
                .find(|&j| (kv[i] + kv[j] - 1.0).abs() <= TOL)
                .map(|j| (i, j))
        })
        .collect();
    let c = rule.center;
    Zip::from(yaw.lanes(Axis(k)))
        .and(yaw_err.lanes(Axis(k)))
        .map_collect(|y, e| {
            let pts: Vec<(f64, f64)> = y.iter().zip(e).map(|(&y, &e)| (y, e.abs())).collect();
            let floor = SYMMETRY_FLOOR * pts.iter().map(|p| p.0.abs()).fold(0.0, f64::max);
            let off = |x: f64, e: f64| x.abs() > SYMMETRY_SIGMAS * e + floor;
            let mut broken = c.is_some_and(|c| off(pts[c].0, pts[c].1));
            for &(i, j) in &pairs {
                let ((a, ea), (b, eb)) = (pts[i], pts[j]);
                broken |= off(a + b, ea + eb);
                if let Some(c) = c {
                    // ((b − y₀) − (y₀ − a)): the one-sided slopes times h.
                    let (y0, e0) = pts[c];
                    broken |= off(a + b - 2.0 * y0, ea + eb + 2.0 * e0);
                }
            }
            broken
        })
}

/// What a reduction produced.
#[derive(Clone, Debug, PartialEq)]
pub struct Reduced {
    pub kappa: KappaRule,
    pub dataset: Dataset,
    pub counts: Counts,
}

/// The reduced variables, declared once: name, UDUNITS unit, `long_name`
/// (a few words, what a colourbar says), description (the sentence).
pub const REDUCED_VARS: &[(&str, &str, &str, &str)] = &[
    ("authority", "uN m", "yaw authority d(yaw)/d(kappa)",
     "Yaw authority: the slope d(yaw)/d(kappa) of the wing pair's mean yaw torque at kappa = 0.5, by the kappa rule (kappa_rule attribute) over the sweep's kappa values."),
    ("authority_err", "uN m", "error bar of yaw authority",
     "Error bar of authority: the yaw error bars carried through the kappa rule."),
    ("lift_to_drag", "1", "lift over drag at kappa = 0.5",
     "Lift over absolute drag (lift / drag_abs) of the sweep's kappa = 0.5 simulation."),
    ("lift_to_drag_err", "1", "error bar of L/D at kappa = 0.5",
     "Error bar of lift_to_drag at kappa = 0.5 (the sweep's lift_to_drag_err there)."),
    ("authority_ratio_err", "1", "error bar of authority ratio",
     "Error bar of authority_ratio, to first order from the error bars of both authorities."),
    ("rigid_authority_err", "uN m", "error bar of rigid authority",
     "Error bar of rigid_authority: the rigid twins' yaw error bars through the kappa rule."),
    ("authority_ratio", "1", "authority over rigid authority",
     "Yaw authority over the authority of the rigid twin (same parameters, psi held at 0): 1 = rigid-like, 0 = none, < 0 = reversed."),
    ("rigid_authority", "uN m", "rigid twin's yaw authority",
     "Yaw authority d(yaw)/d(kappa) at kappa = 0.5 of the rigid twin (psi held at 0), by the same kappa rule."),
    ("trim_yaw", "uN m", "trim yaw |yaw| at kappa = 0.5",
     "Absolute mean yaw torque at kappa = 0.5, a symmetric command: 0 up to error bars on a symmetric orbit, the trim yaw of a symmetry-broken one (kept on those cells)."),
];

/// Reduced variable `name` of [`REDUCED_VARS`] with `data`.
fn var(name: &str, data: ArrayD<f64>) -> Variable {
    let (_, units, long_name, description) = REDUCED_VARS
        .iter()
        .find(|v| v.0 == name)
        .expect("a variable of REDUCED_VARS");
    Variable::new(units, long_name, description, data)
}

/// Reduced variables in output order, and the worst status each cell uses.
struct Parts {
    vars: Vec<(&'static str, Variable)>,
    status: ArrayD<u8>,
}

impl Parts {
    /// A cell also uses the simulations behind `status`.
    fn uses(&mut self, status: &ArrayD<u8>) {
        Zip::from(&mut self.status)
            .and(status)
            .for_each(|s, &t| *s = (*s).max(t));
    }
}

/// The error bar of a variable through the κ rule along axis `k`, where the
/// dataset has it (a store written before error bars existed has none).
fn err_through(ds: &Dataset, k: usize, name: &str, rule: &KappaRule) -> Option<ArrayD<f64>> {
    ds.vars
        .get(name)
        .map(|v| contract_err(&v.data, k, &rule.weights))
}

/// Reduce a sweep (and its rigid twins) over κ: the authority, L/D at
/// κ = 0.5 when the axis has it, the ratio to the rigid twins when given.
pub fn reduce(sweep: &Dataset, rigid: Option<&Dataset>) -> Result<Reduced, ReduceError> {
    let k = sweep.dim_index("kappa").map_err(|_| ReduceError::NoKappa)?;
    let kvals = sweep.dims[k]
        .coord
        .numbers()
        .ok_or(ReduceError::NoKappa)?
        .to_vec();
    let rule = kappa_rule(&kvals)?;
    let dims: Vec<_> = sweep
        .dims
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != k)
        .map(|(_, d)| d.clone())
        .collect();
    let used: Vec<bool> = rule.weights.iter().map(|&w| w != 0.0).collect();
    let authority = contract(&sweep.var("yaw")?.data, k, &rule.weights);
    let authority_err = err_through(sweep, k, "yaw_err", &rule);
    let mut parts = Parts {
        vars: vec![("authority", var("authority", authority.clone()))],
        status: worst(&sweep.status, k, &used),
    };
    if let Some(e) = &authority_err {
        parts
            .vars
            .push(("authority_err", var("authority_err", e.clone())));
    }
    if let Some(c) = rule.center {
        lift_to_drag_at_center(sweep, k, c, &mut parts)?;
    }
    if let Some(r) = rigid {
        let own = (&authority, authority_err.as_ref());
        rigid_ratio(r, &rule, &used, &dims, own, &mut parts)?;
    }
    if let Some(c) = rule.center {
        mirror_branches(sweep, k, c, &rule, &mut parts)?;
    }
    finish(sweep, dims, rule, parts)
}

/// L/D (and its error bar) at κ = 0.5, which the cell then uses.
fn lift_to_drag_at_center(
    sweep: &Dataset,
    k: usize,
    c: usize,
    parts: &mut Parts,
) -> Result<(), ReduceError> {
    let ld = sweep
        .var("lift_to_drag")?
        .data
        .index_axis(Axis(k), c)
        .to_owned();
    let mut at_c = vec![false; sweep.dims[k].len()];
    at_c[c] = true;
    parts.uses(&worst(&sweep.status, k, &at_c));
    parts.vars.push(("lift_to_drag", var("lift_to_drag", ld)));
    if let Some(v) = sweep.vars.get("lift_to_drag_err") {
        parts.vars.push((
            "lift_to_drag_err",
            var("lift_to_drag_err", v.data.index_axis(Axis(k), c).to_owned()),
        ));
    }
    Ok(())
}

/// The rigid twins' authority through the same κ rule, broadcast to the
/// sweep's dimensions, the ratio and their error bars; the cell then uses
/// the twins. `own` is the sweep's authority and its error bar.
fn rigid_ratio(
    r: &Dataset,
    rule: &KappaRule,
    used: &[bool],
    dims: &[crate::dataset::Dim],
    own: (&ArrayD<f64>, Option<&ArrayD<f64>>),
    parts: &mut Parts,
) -> Result<(), ReduceError> {
    let (authority, authority_err) = own;
    let rk = r.dim_index("kappa").map_err(|_| ReduceError::NoKappa)?;
    let r_dims: Vec<_> = r
        .dims
        .iter()
        .filter(|d| d.name != "kappa")
        .cloned()
        .collect();
    let r_auth = broadcast(
        &r_dims,
        &contract(&r.var("yaw")?.data, rk, &rule.weights),
        dims,
    )?;
    let r_stat = broadcast(&r_dims, &worst(&r.status, rk, used), dims)?;
    let r_err = err_through(r, rk, "yaw_err", rule)
        .map(|e| broadcast(&r_dims, &e, dims))
        .transpose()?;
    if let (Some(a_err), Some(r_err)) = (authority_err, &r_err) {
        parts.vars.push((
            "authority_ratio_err",
            var(
                "authority_ratio_err",
                ratio_err_of(authority, a_err, &r_auth, r_err),
            ),
        ));
        parts.vars.push((
            "rigid_authority_err",
            var("rigid_authority_err", r_err.clone()),
        ));
    }
    parts.vars.push((
        "authority_ratio",
        var("authority_ratio", authority / &r_auth),
    ));
    parts
        .vars
        .push(("rigid_authority", var("rigid_authority", r_auth)));
    parts.uses(&r_stat);
    Ok(())
}

/// Cells whose κ points lie on mirror branches ([`symmetry_broken`])
/// become [`SYMMETRY_BROKEN`] (where the sweep has error bars), and every
/// cell with an ok κ = 0.5 gets `trim_yaw` = |τ_yaw(0.5)|.
fn mirror_branches(
    sweep: &Dataset,
    k: usize,
    c: usize,
    rule: &KappaRule,
    parts: &mut Parts,
) -> Result<(), ReduceError> {
    let yaw = &sweep.var("yaw")?.data;
    let Some(e) = sweep.vars.get("yaw_err") else {
        return Ok(());
    };
    let broken = symmetry_broken(yaw, &e.data, k, rule);
    Zip::from(&mut parts.status).and(&broken).for_each(|s, &b| {
        if *s == 0 && b {
            *s = SYMMETRY_BROKEN
        }
    });
    let mut trim = yaw.index_axis(Axis(k), c).mapv(f64::abs);
    let mut at_c = vec![false; rule.values.len()];
    at_c[c] = true;
    Zip::from(&mut trim)
        .and(&worst(&sweep.status, k, &at_c))
        .for_each(|t, &s| {
            if s != 0 {
                *t = f64::NAN
            }
        });
    parts.vars.push(("trim_yaw", var("trim_yaw", trim)));
    Ok(())
}

/// NaN where a cell is not ok (but `trim_yaw` of a symmetry-broken one),
/// the status, the counts and the rule.
fn finish(
    sweep: &Dataset,
    dims: Vec<crate::dataset::Dim>,
    rule: KappaRule,
    parts: Parts,
) -> Result<Reduced, ReduceError> {
    let Parts { vars, status } = parts;
    let mut out = Dataset::new(dims);
    for (name, mut v) in vars {
        let keep = name == "trim_yaw";
        Zip::from(&mut v.data).and(&status).for_each(|x, &s| {
            if s != 0 && !(keep && s == SYMMETRY_BROKEN) {
                *x = f64::NAN
            }
        });
        out.insert(name, v)?;
    }
    out.set_status(status)?;
    let mut counts = Counts::default();
    counts.add(
        out.status
            .as_standard_layout()
            .as_slice()
            .expect("standard"),
    );
    out.attrs.insert(
        "title".into(),
        json!("flapscape reduction over kappa (MODEL.md §7)"),
    );
    out.attrs.insert(
        "kappa_rule".into(),
        serde_json::to_value(&rule).expect("json"),
    );
    out.attrs.insert(
        "status_counts".into(),
        serde_json::to_value(counts).expect("json"),
    );
    if let Some(id) = sweep.attrs.get("identity") {
        out.attrs.insert("sweep_identity".into(), id.clone());
    }
    crate::dataset::copy_fixed(&sweep.attrs, &mut out.attrs);
    Ok(Reduced {
        kappa: rule,
        dataset: out,
        counts,
    })
}

/// What `reduce_dir` wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct ReduceReport {
    pub kappa: KappaRule,
    /// The reduced dimensions (the sweep's without κ).
    pub dims: Vec<String>,
    pub shape: Vec<usize>,
    /// Variable names of group `reduced`.
    pub arrays: Vec<String>,
    pub counts: Counts,
    /// The CSV table, when one was asked for.
    pub csv: Option<PathBuf>,
}

/// Reduce the finished sweep in `dir` into its group `reduced/`; with
/// `csv`, also write the reduced cells there as a CSV table.
pub fn reduce_dir(dir: &Path, csv: Option<&Path>) -> Result<ReduceReport, ReduceError> {
    let (_, r) = reduce_store(dir)?;
    write_reduced(dir, &r, csv)
}

/// The sweep of the finished store in `dir` and its rigid twins, when it has them.
pub fn read_sweep(dir: &Path) -> Result<(Dataset, Option<Dataset>), StoreError> {
    let sweep = store::read(dir, "")?;
    let rigid = if store::groups(dir)?.iter().any(|g| g == "rigid") {
        Some(store::read(dir, "rigid")?)
    } else {
        None
    };
    Ok((sweep, rigid))
}

/// Read the finished sweep in `dir` (and `rigid/`) and reduce it, writing
/// nothing: the sweep and its reduction.
pub fn reduce_store(dir: &Path) -> Result<(Dataset, Reduced), ReduceError> {
    let (sweep, rigid) = read_sweep(dir)?;
    let mut r = reduce(&sweep, rigid.as_ref())?;
    if crate::refine::infer::fill_refined(&mut r.dataset, &sweep.attrs)?.is_some() {
        r.counts = recount(&mut r.dataset);
    }
    Ok((sweep, r))
}

/// Write `r` as group `reduced/` of `dir` (and, with `csv`, the CSV table).
pub fn write_reduced(
    dir: &Path,
    r: &Reduced,
    csv: Option<&Path>,
) -> Result<ReduceReport, ReduceError> {
    store::write_group(dir, REDUCED_GROUP, &r.dataset)?;
    let ds = &r.dataset;
    if let Some(p) = csv {
        crate::fsutil::write_atomic(p, csv_table(ds).as_bytes()).map_err(|source| {
            ReduceError::Io {
                path: p.to_path_buf(),
                source,
            }
        })?;
    }
    Ok(ReduceReport {
        kappa: r.kappa.clone(),
        dims: ds.dim_names().iter().map(|s| s.to_string()).collect(),
        shape: ds.shape(),
        arrays: ds.vars.keys().cloned().collect(),
        counts: r.counts,
        csv: csv.map(Path::to_path_buf),
    })
}

/// The status counts of `ds`, also stored in its `status_counts`.
pub fn recount(ds: &mut Dataset) -> Counts {
    let mut counts = Counts::default();
    counts.add(&ds.status.iter().copied().collect::<Vec<_>>());
    ds.attrs.insert(
        "status_counts".into(),
        serde_json::to_value(counts).expect("json"),
    );
    counts
}

/// The reduced cells as CSV: one column per dimension, variable, status.
pub fn csv_table(ds: &Dataset) -> String {
    let mut s = String::new();
    let header: Vec<&str> = ds
        .dims
        .iter()
        .map(|d| d.name.as_str())
        .chain(ds.vars.keys().map(String::as_str))
        .chain(["status"])
        .collect();
    s.push_str(&header.join(","));
    s.push('\n');
    for (idx, &st) in ds.status.indexed_iter() {
        let mut row: Vec<String> = ds
            .dims
            .iter()
            .enumerate()
            .map(|(k, d)| d.coord.text(idx[k]))
            .collect();
        row.extend(ds.vars.values().map(|v| format!("{}", v.data[&idx])));
        // The store's names (symmetry_broken and inferred included).
        row.push(
            store::STATUS_FLAGS
                .iter()
                .find(|f| f.0 == st)
                .map_or("not_run", |f| f.1)
                .to_string(),
        );
        s.push_str(&row.join(","));
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::IxDyn;

    #[test]
    fn central_difference_weights() {
        let r = kappa_rule(&[0.55, 0.5, 0.45]).unwrap();
        assert_eq!(r.method, Method::CentralDifference);
        assert_eq!(r.center, Some(1));
        assert!((r.weights[0] - 10.0).abs() < 1e-9 && (r.weights[2] + 10.0).abs() < 1e-9);
    }

    #[test]
    fn least_squares_recovers_a_line() {
        let k = [0.3, 0.4, 0.6, 0.7];
        let r = kappa_rule(&k).unwrap();
        assert_eq!(r.method, Method::LeastSquares);
        let slope: f64 = k
            .iter()
            .zip(&r.weights)
            .map(|(k, w)| w * (2.5 - 1.75 * k))
            .sum();
        assert!((slope + 1.75).abs() < 1e-12);
    }

    #[test]
    fn asymmetric_or_degenerate_axes_are_rejected() {
        assert!(kappa_rule(&[0.4, 0.5]).is_err());
        assert!(kappa_rule(&[0.5]).is_err());
        assert!(kappa_rule(&[0.4, 0.6, 0.7]).is_err());
    }

    #[test]
    fn contract_along_middle_axis() {
        // x[i, j, l] = 100 i + 10 j + l
        let x = ArrayD::from_shape_fn(IxDyn(&[2, 3, 2]), |i| {
            (100 * i[0] + 10 * i[1] + i[2]) as f64
        });
        let t = contract(&x, 1, &[0.0, 0.0, 1.0]);
        assert_eq!(t.as_slice().unwrap(), &[20.0, 21.0, 120.0, 121.0]);
        assert_eq!(
            contract(&x, 1, &[-1.0, 0.0, 1.0]).as_slice().unwrap(),
            &[20.0; 4]
        );
        let mut s = ArrayD::zeros(IxDyn(&[2, 3, 2]));
        s[[1, 2, 0]] = 2u8;
        s[[0, 1, 1]] = 1u8;
        let w = worst(&s, 1, &[true, false, true]);
        assert_eq!(w.as_slice().unwrap(), &[0, 0, 2, 0]);
    }
}
