//! The operating point of each design (MODEL.md §7): the drive frequency
//! that maximises L/D (or the stroke φ_pp) at κ = 0.5, and the yaw
//! authority there.
//!
//! [`operating_point`] takes a sweep [`Dataset`] with a `freq` dimension and
//! a `kappa` dimension (symmetric about 0.5 and containing 0.5), and
//! optionally the sweep's rigid twins, and returns a dataset shaped like the
//! sweep without `freq` and `kappa`, one cell per design:
//!
//! | variable | unit | what |
//! |---|---|---|
//! | `freq` | Hz | the frequency sample with the largest criterion at κ = 0.5 |
//! | `lift_to_drag` | 1 | L/D at κ = 0.5 there |
//! | `phi_pp` | rad | stroke peak-to-peak at κ = 0.5 there |
//! | `psi_abs_mean` | rad | stroke-averaged \|ψ\| at κ = 0.5 there |
//! | `authority` | uN m | ∂τ_yaw/∂κ at κ = 0.5 there ([`crate::reduce::kappa_rule`]) |
//! | `rigid_authority`, `authority_ratio` | uN m, 1 | with rigid twins |
//! | `authority_err`, `rigid_authority_err`, `authority_ratio_err` | uN m, uN m, 1 | error bars, where the sweep has `yaw_err` (as `reduce`) |
//! | `trim_yaw` | uN m | \|τ_yaw\| at κ = 0.5 there (kept on symmetry-broken designs, status 4) |
//! | `edge` | 1 | −1 / +1: the maximum lies on the lowest / highest usable frequency sample, 0: inside |
//!
//! A design whose maximum lies on the first or last frequency sample (or
//! next to a sample that is not ok, so the peak may lie in the gap) has no
//! operating point inside the scanned range: its status is [`STATUS_EDGE`],
//! every variable but `edge` is NaN, and it is counted in the attributes.
//! Other non-ok designs carry the worst status of the simulations they use
//! (the κ samples with non-zero weight and κ = 0.5 at the chosen frequency,
//! and the rigid twins there), as in `reduce`.

use std::fmt;
use std::str::FromStr;

use ndarray::{ArrayD, ArrayView1, Axis, Zip};
use serde_json::json;

use crate::dataset::{Coord, Dataset, DatasetError, Dim, Variable};
use crate::reduce::{
    align, contract, contract_err, kappa_rule, ratio_err_of, symmetry_broken, worst, KappaRule,
    ReduceError, SYMMETRY_BROKEN,
};
use crate::summary::Status;

/// Status of a design whose criterion peaks on the edge of the scanned
/// frequency range (no operating point inside it).
pub const STATUS_EDGE: u8 = 3;

/// The operating-point group of a store.
pub const GROUP: &str = "reduced/operating_point";

/// Coordinates of two datasets agree to this relative tolerance.
const COORD_TOL: f64 = 1e-9;

/// Which frequency is a design's operating point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Criterion {
    /// Largest lift_to_drag at κ = 0.5 (the paper's: "the robobee is
    /// typically operated near maximum lift-to-drag").
    MaxLiftToDrag,
    /// Largest phi_pp at κ = 0.5 (the paper's bench experiments).
    MaxStroke,
}

impl Criterion {
    pub const ALL: [Criterion; 2] = [Criterion::MaxLiftToDrag, Criterion::MaxStroke];

    /// The command-line spelling, `max-lift-to-drag` / `max-stroke`.
    pub fn name(self) -> &'static str {
        match self {
            Criterion::MaxLiftToDrag => "max-lift-to-drag",
            Criterion::MaxStroke => "max-stroke",
        }
    }

    /// The sweep variable that is maximised.
    pub fn variable(self) -> &'static str {
        match self {
            Criterion::MaxLiftToDrag => "lift_to_drag",
            Criterion::MaxStroke => "phi_pp",
        }
    }
}

impl fmt::Display for Criterion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Criterion {
    type Err = OperatingPointError;
    fn from_str(s: &str) -> Result<Criterion, OperatingPointError> {
        Criterion::ALL
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| OperatingPointError::UnknownCriterion(s.to_string()))
    }
}

/// Why a dataset has no operating-point reduction.
#[derive(Debug, thiserror::Error)]
pub enum OperatingPointError {
    #[error("unknown operating-point criterion `{0}` (allowed: max-lift-to-drag, max-stroke)")]
    UnknownCriterion(String),
    #[error("the sweep has no `{name}` axis (axes: {known}); the operating point needs a `freq` axis (Hz, at least 3 values) and a `kappa` axis symmetric about 0.5 that contains 0.5, e.g. \"kappa\": [0.45, 0.5, 0.55]")]
    MissingAxis { name: &'static str, known: String },
    #[error("axis `{0}` has labels, not numbers")]
    NotNumeric(String),
    #[error("the `freq` axis has {0} value(s); an operating point inside the scanned range needs at least 3")]
    TooFewFrequencies(usize),
    #[error("the `freq` axis is not strictly increasing: {0:?} (Hz)")]
    FreqNotIncreasing(Vec<f64>),
    #[error("the kappa axis {0:?} does not contain 0.5, where the operating point is chosen")]
    NoCenter(Vec<f64>),
    #[error("kappa axis: {0}")]
    Kappa(#[source] ReduceError),
    #[error("the rigid twins' axis `{0}` is not one of the sweep's axes with the same values")]
    RigidAxes(String),
    #[error(transparent)]
    Dataset(#[from] DatasetError),
}

/// Counts of the reduced designs by outcome.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct EdgeCounts {
    pub designs: u64,
    pub ok: u64,
    /// Maximum on the lowest usable frequency sample.
    pub edge_low: u64,
    /// Maximum on the highest usable frequency sample.
    pub edge_high: u64,
    /// Not ok for another reason (a contributing simulation not ok, or no
    /// ok sample at κ = 0.5 at all).
    pub not_ok: u64,
    /// Operating point on a symmetry-broken orbit (status
    /// [`crate::reduce::SYMMETRY_BROKEN`]): no authority there.
    pub symmetry_broken: u64,
}

/// Numbers of a numeric dimension.
fn numbers(ds: &Dataset, k: usize) -> Result<&[f64], OperatingPointError> {
    ds.dims[k]
        .coord
        .numbers()
        .ok_or_else(|| OperatingPointError::NotNumeric(ds.dims[k].name.clone()))
}

fn find_axis(ds: &Dataset, name: &'static str) -> Result<usize, OperatingPointError> {
    ds.dim_index(name)
        .map_err(|_| OperatingPointError::MissingAxis {
            name,
            known: ds.dim_names().join(", "),
        })
}

fn same_coord(a: &Coord, b: &Coord) -> bool {
    match (a, b) {
        (Coord::Number(x), Coord::Number(y)) => {
            x.len() == y.len()
                && x.iter()
                    .zip(y)
                    .all(|(p, q)| (p - q).abs() <= COORD_TOL * p.abs().max(q.abs()).max(1.0))
        }
        (Coord::Label(x), Coord::Label(y)) => x == y,
        _ => false,
    }
}

/// Where a sweep is scanned: its `freq` and `kappa` axes, checked, and the
/// κ rule ([`kappa_rule`], as `reduce`).
struct Scan<'a> {
    /// The sweep's freq and kappa axes.
    freq_axis: usize,
    kappa_axis: usize,
    freqs: &'a [f64],
    rule: KappaRule,
    /// κ = 0.5 on the kappa axis.
    center: usize,
}

impl<'a> Scan<'a> {
    fn of(sweep: &'a Dataset) -> Result<Scan<'a>, OperatingPointError> {
        let freq_axis = find_axis(sweep, "freq")?;
        let kappa_axis = find_axis(sweep, "kappa")?;
        let freqs = numbers(sweep, freq_axis)?;
        if freqs.len() < 3 {
            return Err(OperatingPointError::TooFewFrequencies(freqs.len()));
        }
        if freqs
            .windows(2)
            .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
        {
            return Err(OperatingPointError::FreqNotIncreasing(freqs.to_vec()));
        }
        let kappas = numbers(sweep, kappa_axis)?;
        let rule = kappa_rule(kappas).map_err(OperatingPointError::Kappa)?;
        let center = rule
            .center
            .ok_or_else(|| OperatingPointError::NoCenter(kappas.to_vec()))?;
        Ok(Scan {
            freq_axis,
            kappa_axis,
            freqs,
            rule,
            center,
        })
    }

    /// The freq axis once the kappa axis is contracted away.
    fn freq_axis_per_freq(&self) -> usize {
        self.freq_axis - usize::from(self.freq_axis > self.kappa_axis)
    }

    /// κ positions with a non-zero weight.
    fn used(&self) -> Vec<bool> {
        self.rule.weights.iter().map(|&w| w != 0.0).collect()
    }
}

/// The rigid twins' dimensions, each one of the sweep's (coordinates equal
/// to [`COORD_TOL`]), `freq` and `kappa` among them.
fn check_rigid(sweep: &Dataset, r: &Dataset) -> Result<(), OperatingPointError> {
    for d in &r.dims {
        if !sweep
            .dims
            .iter()
            .any(|s| s.name == d.name && same_coord(&s.coord, &d.coord))
        {
            return Err(OperatingPointError::RigidAxes(d.name.clone()));
        }
    }
    for need in ["freq", "kappa"] {
        if !r.dims.iter().any(|d| d.name == need) {
            return Err(OperatingPointError::RigidAxes(need.to_string()));
        }
    }
    Ok(())
}

/// The sweep on its dimensions without `kappa` (every design at every
/// frequency): the criterion and the variables at κ = 0.5, the authority
/// through the κ rule and the variables derived from it, and the worst
/// status of the simulations each value uses.
struct PerFreq {
    criterion: ArrayD<f64>,
    /// Status at κ = 0.5 (where the criterion is read).
    center_status: ArrayD<u8>,
    /// Worst status over the κ samples with non-zero weight, rigid twins included.
    status: ArrayD<u8>,
    /// Output variables by name ([`COLUMNS`]), those the inputs allow.
    vars: Vec<(&'static str, ArrayD<f64>)>,
}

/// Phase 2: contract the κ axis (`reduce`'s rule and error bars).
fn contract_kappa(
    sweep: &Dataset,
    rigid: Option<&Dataset>,
    criterion: Criterion,
    scan: &Scan,
) -> Result<PerFreq, OperatingPointError> {
    let (k, c) = (scan.kappa_axis, scan.center);
    let at_center = |name: &str| -> Result<ArrayD<f64>, OperatingPointError> {
        Ok(sweep.var(name)?.data.index_axis(Axis(k), c).to_owned())
    };
    let criterion = at_center(criterion.variable())?;
    let mut vars = vec![
        ("lift_to_drag", at_center("lift_to_drag")?),
        ("phi_pp", at_center("phi_pp")?),
        ("psi_abs_mean", at_center("psi_abs_mean")?),
    ];
    let weights = &scan.rule.weights;
    let authority = contract(&sweep.var("yaw")?.data, k, weights);
    let authority_err = sweep
        .vars
        .get("yaw_err")
        .map(|e| contract_err(&e.data, k, weights));
    let mut status = worst(&sweep.status, k, &scan.used());
    let center_status = sweep.status.index_axis(Axis(k), c).to_owned();
    if let Some(e) = sweep.vars.get("yaw_err") {
        // `reduce`'s mirror-branch check, on the κ points' own statuses.
        let broken = symmetry_broken(&sweep.var("yaw")?.data, &e.data, k, &scan.rule);
        let all_ok = worst(&sweep.status, k, &vec![true; scan.rule.values.len()]);
        Zip::from(&mut status)
            .and(&broken)
            .and(&all_ok)
            .for_each(|s, &b, &a| {
                if *s == 0 && a == 0 && b {
                    *s = SYMMETRY_BROKEN
                }
            });
    }
    vars.push(("authority", authority.clone()));
    vars.push(("trim_yaw", at_center("yaw")?.mapv(f64::abs)));

    let dims: Vec<Dim> = without(&sweep.dims, k);
    let mut rigid_err = None;
    if let Some(r) = rigid {
        check_rigid(sweep, r)?;
        let rk = r.dim_index("kappa")?;
        let r_dims = without(&r.dims, rk);
        let r_auth = on_sweep(&r_dims, &contract(&r.var("yaw")?.data, rk, weights), &dims)?;
        let r_status = on_sweep(&r_dims, &worst(&r.status, rk, &scan.used()), &dims)?;
        Zip::from(&mut status)
            .and(&r_status)
            .for_each(|s, &t| *s = (*s).max(t));
        if let Some(e) = r.vars.get("yaw_err") {
            rigid_err = Some(on_sweep(
                &r_dims,
                &contract_err(&e.data, rk, weights),
                &dims,
            )?);
        }
        vars.push(("authority_ratio", &authority / &r_auth));
        vars.push(("rigid_authority", r_auth));
    }
    // Error bars only where every input has them.
    if let (Some(a_err), true) = (&authority_err, rigid.is_none() || rigid_err.is_some()) {
        vars.push(("authority_err", a_err.clone()));
        if let Some(r_err) = &rigid_err {
            let r_auth = &vars
                .iter()
                .find(|v| v.0 == "rigid_authority")
                .expect("pushed")
                .1;
            let ratio_err = ratio_err_of(&authority, a_err, r_auth, r_err);
            vars.push(("rigid_authority_err", r_err.clone()));
            vars.push(("authority_ratio_err", ratio_err));
        }
    }
    Ok(PerFreq {
        criterion,
        center_status,
        status,
        vars,
    })
}

/// An array of the rigid twins over `r_dims` on the sweep's dimensions
/// `dims` (each of `r_dims` one of them, coordinates equal to [`COORD_TOL`]).
fn on_sweep<T: Clone>(
    r_dims: &[Dim],
    x: &ArrayD<T>,
    dims: &[Dim],
) -> Result<ArrayD<T>, OperatingPointError> {
    align(r_dims, x, dims, |a, b| {
        a.name == b.name && same_coord(&a.coord, &b.coord)
    })
    .map_err(OperatingPointError::RigidAxes)
}

/// `dims` without axis `k`.
fn without(dims: &[Dim], k: usize) -> Vec<Dim> {
    dims.iter()
        .enumerate()
        .filter(|(i, _)| *i != k)
        .map(|(_, d)| d.clone())
        .collect()
}

/// What one design's frequency scan gives.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Choice {
    /// No usable sample; the worst status at κ = 0.5 (at least not_periodic).
    Unusable(u8),
    /// The maximum on the lowest (`low`) or highest usable sample, or next
    /// to a sample that is not usable.
    Edge { f: usize, low: bool },
    /// The operating point: frequency sample `f`.
    Inside(usize),
}

/// Phase 1: the frequency sample of largest criterion among the usable
/// ones (ok at κ = 0.5, finite criterion) of one design.
fn pick(criterion: ArrayView1<f64>, status: ArrayView1<u8>) -> Choice {
    let ok = Status::Ok as u8;
    let n = criterion.len();
    let usable = |f: usize| status[f] == ok && criterion[f].is_finite();
    let best = (0..n)
        .filter(|&f| usable(f))
        .max_by(|&a, &b| criterion[a].total_cmp(&criterion[b]));
    match best {
        None => Choice::Unusable(
            status
                .iter()
                .copied()
                .max()
                .unwrap_or(Status::Diverged as u8)
                .max(Status::NotPeriodic as u8),
        ),
        Some(f) => {
            let low = f == 0 || !usable(f - 1);
            let high = f + 1 == n || !usable(f + 1);
            if low || high {
                Choice::Edge { f, low }
            } else {
                Choice::Inside(f)
            }
        }
    }
}

/// How an output variable's unit is found.
enum Unit {
    Fixed(&'static str),
    /// The unit of this sweep variable.
    Of(&'static str),
}

/// The operating point's variables read at the chosen frequency, in output
/// order (`freq` before them, `edge` after).
/// (name, unit, long_name: a few words for a colourbar, description).
const COLUMNS: &[(&str, Unit, &str, &str)] = &[
    ("lift_to_drag", Unit::Fixed("1"), "lift over drag", "Lift over absolute drag at kappa = 0.5 at the operating point."),
    ("phi_pp", Unit::Of("phi_pp"), "peak-to-peak stroke angle", "Peak-to-peak stroke angle at kappa = 0.5 at the operating point."),
    ("psi_abs_mean", Unit::Of("psi_abs_mean"), "mean absolute pitch angle", "Stroke-averaged |pitch| at kappa = 0.5 at the operating point."),
    ("authority", Unit::Of("yaw"), "yaw authority d(yaw)/d(kappa)", "Yaw authority d(yaw)/d(kappa) at kappa = 0.5 at the operating point."),
    ("rigid_authority", Unit::Of("yaw"), "rigid twin's yaw authority", "Yaw authority of the rigid twin (psi held at 0) at the operating frequency."),
    ("authority_ratio", Unit::Fixed("1"), "authority over rigid authority", "Authority over the rigid twin's authority at the operating point: 1 = rigid-like, 0 = none, < 0 = reversed."),
    ("authority_err", Unit::Of("yaw"), "error bar of yaw authority", "Error bar of authority: the yaw error bars through the kappa rule."),
    ("rigid_authority_err", Unit::Of("yaw"), "error bar of rigid authority", "Error bar of rigid_authority: the rigid twins' yaw error bars through the kappa rule."),
    ("authority_ratio_err", Unit::Fixed("1"), "error bar of authority ratio", "Error bar of authority_ratio, to first order from both error bars."),
    ("trim_yaw", Unit::Of("yaw"), "trim yaw |yaw| at kappa = 0.5", "Absolute mean yaw torque at kappa = 0.5 at the operating point, a symmetric command (kept on symmetry_broken designs)."),
];

/// The codes of `edge` and their names (CF flags).
pub const EDGE_FLAGS: [(i8, &str); 3] = [(-1, "low_edge"), (0, "inside"), (1, "high_edge")];

/// Kept on a [`SYMMETRY_BROKEN`] design (its trim point is a real orbit):
/// the frequency and the yaw it makes there.
fn kept_on_broken(name: &str) -> bool {
    name == "trim_yaw"
}

/// The operating point of every design of `sweep` by `criterion`, with the
/// authority ratio when `rigid` (the sweep's rigid twins: a subset of its
/// dimensions with the same coordinates, including `freq` and `kappa`) is
/// given. See the module documentation for the variables and statuses.
///
/// Three phases: check the scan and contract κ ([`contract_kappa`], on
/// every design at every frequency), pick each design's frequency
/// ([`pick`]), write the dataset ([`write`]).
pub fn operating_point(
    sweep: &Dataset,
    rigid: Option<&Dataset>,
    criterion: Criterion,
) -> Result<Dataset, OperatingPointError> {
    let scan = Scan::of(sweep)?;
    let per_freq = contract_kappa(sweep, rigid, criterion, &scan)?;
    let fa = scan.freq_axis_per_freq();
    let choices = Zip::from(per_freq.criterion.lanes(Axis(fa)))
        .and(per_freq.center_status.lanes(Axis(fa)))
        .map_collect(|c, s| pick(c, s));
    write(sweep, criterion, &scan, &per_freq, &choices)
}

/// Phase 3: one cell per design, NaN but `freq` and `edge` on edge designs,
/// NaN but `freq`, `trim_yaw` and `edge` on symmetry-broken ones, NaN but
/// `edge` on other non-ok ones; the counts and the rule in the
/// attributes.
fn write(
    sweep: &Dataset,
    criterion: Criterion,
    scan: &Scan,
    per_freq: &PerFreq,
    choices: &ArrayD<Choice>,
) -> Result<Dataset, OperatingPointError> {
    let fa = scan.freq_axis_per_freq();
    let ok = Status::Ok as u8;
    let status: ArrayD<u8> = Zip::from(choices)
        .and(per_freq.status.lanes(Axis(fa)))
        .map_collect(|c, s| match *c {
            Choice::Unusable(s) => s,
            Choice::Edge { .. } => STATUS_EDGE,
            Choice::Inside(f) => s[f],
        });
    let mut counts = EdgeCounts {
        designs: choices.len() as u64,
        ..EdgeCounts::default()
    };
    Zip::from(choices).and(&status).for_each(|c, &s| match c {
        Choice::Edge { low: true, .. } => counts.edge_low += 1,
        Choice::Edge { low: false, .. } => counts.edge_high += 1,
        Choice::Inside(_) if s == ok => counts.ok += 1,
        Choice::Inside(_) if s == SYMMETRY_BROKEN => counts.symmetry_broken += 1,
        _ => counts.not_ok += 1,
    });
    let freqs = scan.freqs;
    let freq = Zip::from(choices)
        .and(&status)
        .map_collect(|c, &s| match *c {
            Choice::Edge { f, .. } => freqs[f],
            Choice::Inside(f) if s == ok || s == SYMMETRY_BROKEN => freqs[f],
            _ => f64::NAN,
        });
    let edge = choices.mapv(|c| match c {
        Choice::Edge { low: true, .. } => -1.0,
        Choice::Edge { low: false, .. } => 1.0,
        _ => 0.0,
    });
    let by = match criterion {
        Criterion::MaxLiftToDrag => "largest L/D at kappa = 0.5",
        Criterion::MaxStroke => "largest stroke phi_pp at kappa = 0.5",
    };
    let mut out = Dataset::new(without(&without(&sweep.dims, scan.kappa_axis), fa));
    out.insert(
        "freq",
        Variable::new(
            "Hz",
            "operating frequency",
            &format!("Operating frequency: the frequency sample with the {by} (on edge designs: where the scanned maximum lies)."),
            freq,
        ),
    )?;
    for (name, unit, long_name, description) in COLUMNS {
        let Some((_, per)) = per_freq.vars.iter().find(|v| v.0 == *name) else {
            continue;
        };
        let data = Zip::from(choices)
            .and(&status)
            .and(per.lanes(Axis(fa)))
            .map_collect(|c, &s, x| match *c {
                Choice::Inside(f) if s == ok => x[f],
                Choice::Inside(f) if s == SYMMETRY_BROKEN && kept_on_broken(name) => x[f],
                _ => f64::NAN,
            });
        let units = match unit {
            Unit::Fixed(u) => u.to_string(),
            Unit::Of(v) => sweep.var(v)?.units.clone(),
        };
        out.insert(name, Variable::new(&units, long_name, description, data))?;
    }
    let mut edge = Variable::new(
        "1",
        "criterion peak on scan edge",
        "Where the criterion peaks: low_edge (-1) / high_edge (1) on the lowest / highest usable frequency sample (no operating point inside the scan), inside (0).",
        edge,
    );
    edge.flags = EDGE_FLAGS
        .iter()
        .map(|&(c, n)| (c, n.to_string()))
        .collect();
    out.insert("edge", edge)?;
    out.set_status(status)?;
    out.attrs
        .insert("criterion".into(), json!(criterion.name()));
    out.attrs
        .insert("criterion_variable".into(), json!(criterion.variable()));
    out.attrs.insert(
        "freq_range_hz".into(),
        json!([freqs[0], freqs[freqs.len() - 1], freqs.len()]),
    );
    out.attrs.insert(
        "kappa_rule".into(),
        serde_json::to_value(&scan.rule).expect("rule serialises"),
    );
    out.attrs.insert(
        "counts".into(),
        serde_json::to_value(counts).expect("counts serialise"),
    );
    crate::dataset::copy_fixed(&sweep.attrs, &mut out.attrs);
    out.attrs.insert(
        "status_codes".into(),
        json!("0 = ok, 1 = not_periodic, 2 = diverged, 3 = edge (maximum on the edge of the frequency scan), 4 = symmetry_broken (yaw breaks the drive's symmetry at the operating point: mirror orbits, no authority)"),
    );
    Ok(out)
}

/// The counts stored in an operating-point dataset's attributes.
pub fn counts(ds: &Dataset) -> EdgeCounts {
    let get = |k: &str| {
        ds.attrs
            .get("counts")
            .and_then(|c| c.get(k))
            .and_then(serde_json::Value::as_u64)
            .unwrap_or(0)
    };
    EdgeCounts {
        designs: get("designs"),
        ok: get("ok"),
        edge_low: get("edge_low"),
        edge_high: get("edge_high"),
        not_ok: get("not_ok"),
        symmetry_broken: get("symmetry_broken"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::Spacing;
    use ndarray::IxDyn;

    const FREQS: [f64; 11] = [
        100., 110., 120., 130., 140., 150., 160., 170., 180., 190., 200.,
    ];
    const KAPPAS: [f64; 3] = [0.45, 0.5, 0.55];

    /// Peak frequency of L/D for design `d` (a parabola; d = 2 keeps rising,
    /// d = 3 peaks below the scan).
    fn f_peak(d: usize) -> f64 {
        [130.0, 170.0, 400.0, 20.0][d]
    }
    fn ld(d: usize, f: f64) -> f64 {
        1.0 - ((f - f_peak(d)) / 100.0).powi(2)
    }
    /// Stroke peaks at 110 Hz for every design.
    fn pp(f: f64) -> f64 {
        1.0 - ((f - 110.0) / 50.0).powi(2)
    }
    /// Authority of design d at f (known), and of the rigid wing.
    fn auth(d: usize, f: f64) -> f64 {
        (d as f64 + 1.0) * (1.5 - f / 100.0)
    }
    fn rigid_auth(f: f64) -> f64 {
        10.0 + f / 100.0
    }

    fn dim(name: &str, v: &[f64]) -> Dim {
        Dim {
            name: name.into(),
            units: "1".into(),
            long_name: name.into(),
            spacing: Spacing::List,
            coord: Coord::Number(v.to_vec()),
        }
    }

    /// A sweep over `order` (a permutation of "design", "freq", "kappa")
    /// whose cells follow the functions above; `status(d, f, k)` per cell.
    fn sweep(order: &[&str], status: &dyn Fn(usize, usize, usize) -> u8) -> Dataset {
        let designs: Vec<f64> = (0..4).map(|d| d as f64).collect();
        let dims: Vec<Dim> = order
            .iter()
            .map(|&n| match n {
                "design" => dim("design", &designs),
                "freq" => dim("freq", &FREQS),
                _ => dim("kappa", &KAPPAS),
            })
            .collect();
        let mut ds = Dataset::new(dims);
        let shape = ds.shape();
        let fill = |g: &dyn Fn(usize, f64, f64) -> f64| {
            ArrayD::from_shape_fn(IxDyn(&shape), |ix| {
                let pos = |n: &str| ix[order.iter().position(|&o| o == n).unwrap()];
                g(pos("design"), FREQS[pos("freq")], KAPPAS[pos("kappa")])
            })
        };
        let v = |data| Variable::new("1", "", "", data);
        ds.insert(
            "lift_to_drag",
            v(fill(&|d, f, k| ld(d, f) - (k - 0.5).powi(2))),
        )
        .unwrap();
        ds.insert("phi_pp", v(fill(&|_, f, _| pp(f)))).unwrap();
        ds.insert("psi_abs_mean", v(fill(&|d, f, _| d as f64 + f * 1e-3)))
            .unwrap();
        ds.insert("yaw", v(fill(&|d, f, k| auth(d, f) * (k - 0.5))))
            .unwrap();
        // Error bars 1e-3·f (f in Hz): the κ rule adds |±10| of two.
        ds.insert("yaw_err", v(fill(&|_, f, _| 1e-3 * f))).unwrap();
        let st = ArrayD::from_shape_fn(IxDyn(&shape), |ix| {
            let pos = |n: &str| ix[order.iter().position(|&o| o == n).unwrap()];
            status(pos("design"), pos("freq"), pos("kappa"))
        });
        ds.set_status(st).unwrap();
        ds
    }

    fn rigid() -> Dataset {
        let mut ds = Dataset::new(vec![dim("freq", &FREQS), dim("kappa", &KAPPAS)]);
        let yaw = ArrayD::from_shape_fn(IxDyn(&[11, 3]), |ix| {
            rigid_auth(FREQS[ix[0]]) * (KAPPAS[ix[1]] - 0.5)
        });
        let yaw_err = ArrayD::from_elem(IxDyn(&[11, 3]), 0.5);
        for (name, data) in [("yaw", yaw), ("yaw_err", yaw_err)] {
            ds.insert(name, Variable::new("uN m", "", "", data))
                .unwrap();
        }
        ds.set_status(ArrayD::zeros(IxDyn(&[11, 3]))).unwrap();
        ds
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-9 * b.abs().max(1.0)
    }

    #[test]
    fn finds_the_known_argmax_and_flags_edges() {
        for order in [
            ["design", "freq", "kappa"],
            ["kappa", "freq", "design"],
            ["freq", "kappa", "design"],
        ] {
            let ds = sweep(&order, &|_, _, _| 0);
            let r = rigid();
            let op = operating_point(&ds, Some(&r), Criterion::MaxLiftToDrag).unwrap();
            assert_eq!(op.dim_names(), vec!["design"]);
            let v = |n: &str, d: usize| op.var(n).unwrap().data[IxDyn(&[d])];
            for d in 0..2 {
                let f = f_peak(d);
                assert_eq!(op.status[IxDyn(&[d])], 0, "{order:?} design {d}");
                assert_eq!(v("freq", d), f);
                assert!(close(v("lift_to_drag", d), ld(d, f)));
                assert!(close(v("phi_pp", d), pp(f)));
                assert!(close(v("psi_abs_mean", d), d as f64 + f * 1e-3));
                assert!(
                    close(v("authority", d), auth(d, f)),
                    "{} vs {}",
                    v("authority", d),
                    auth(d, f)
                );
                assert!(close(v("rigid_authority", d), rigid_auth(f)));
                assert!(close(v("authority_ratio", d), auth(d, f) / rigid_auth(f)));
                assert_eq!(v("edge", d), 0.0);
                // Bars at the operating frequency: 20·1e-3·f and 20·0.5.
                let (a_err, r_err) = (20.0 * 1e-3 * f, 10.0);
                assert!(close(v("authority_err", d), a_err));
                assert!(close(v("rigid_authority_err", d), r_err));
                let ratio = auth(d, f) / rigid_auth(f);
                let want = (a_err + ratio.abs() * r_err) / rigid_auth(f).abs();
                assert!(close(v("authority_ratio_err", d), want));
            }
            // Design 2 still rises at 200 Hz, design 3 falls from 100 Hz.
            assert_eq!(op.status[IxDyn(&[2])], STATUS_EDGE);
            assert_eq!((v("edge", 2), v("freq", 2)), (1.0, 200.0));
            assert_eq!((v("edge", 3), v("freq", 3)), (-1.0, 100.0));
            assert!(v("authority_ratio", 2).is_nan() && v("lift_to_drag", 3).is_nan());
            let c = counts(&op);
            assert_eq!(
                (c.designs, c.ok, c.edge_low, c.edge_high, c.not_ok),
                (4, 2, 1, 1, 0)
            );
        }
    }

    #[test]
    fn max_stroke_picks_the_stroke_peak() {
        let ds = sweep(&["design", "freq", "kappa"], &|_, _, _| 0);
        let op = operating_point(&ds, None, Criterion::MaxStroke).unwrap();
        assert!(!op.vars.contains_key("authority_ratio"));
        for d in 0..4 {
            assert_eq!(op.var("freq").unwrap().data[IxDyn(&[d])], 110.0);
            assert!(close(
                op.var("authority").unwrap().data[IxDyn(&[d])],
                auth(d, 110.0)
            ));
        }
        assert_eq!(counts(&op).ok, 4);
    }

    #[test]
    fn non_ok_samples_never_become_the_optimum() {
        // Design 0: its true peak (130 Hz, index 3) is not periodic, so the
        // best usable sample (120 or 140 Hz) borders a gap: edge.
        // Design 1: κ = 0.45 at its peak (170 Hz) diverged: not ok.
        // Design 2: nothing usable at κ = 0.5.
        let st = |d: usize, f: usize, k: usize| match (d, f, k) {
            (0, 3, 1) => 1,
            (1, 7, 0) => 2,
            (2, _, 1) => 1,
            _ => 0,
        };
        let ds = sweep(&["design", "freq", "kappa"], &st);
        let op = operating_point(&ds, Some(&rigid()), Criterion::MaxLiftToDrag).unwrap();
        let s = |d: usize| op.status[IxDyn(&[d])];
        assert_eq!(s(0), STATUS_EDGE);
        assert_eq!(s(1), 2);
        assert_eq!(s(2), 1);
        assert!(op.var("authority").unwrap().data[IxDyn(&[1])].is_nan());
        assert!(op.var("freq").unwrap().data[IxDyn(&[2])].is_nan());
        let c = counts(&op);
        assert_eq!((c.ok, c.edge_low + c.edge_high, c.not_ok), (0, 2, 2));
    }

    #[test]
    fn missing_or_unusable_axes_are_named() {
        let ds = sweep(&["design", "freq", "kappa"], &|_, _, _| 0);
        let mut no_freq = ds.clone();
        no_freq.dims[1].name = "k0".into();
        let e = operating_point(&no_freq, None, Criterion::MaxLiftToDrag).unwrap_err();
        assert!(matches!(
            e,
            OperatingPointError::MissingAxis { name: "freq", .. }
        ));
        assert!(e.to_string().contains("design, k0, kappa"), "{e}");
        let mut no_kappa = ds.clone();
        no_kappa.dims[2].name = "stop".into();
        let e = operating_point(&no_kappa, None, Criterion::MaxLiftToDrag).unwrap_err();
        assert!(matches!(
            e,
            OperatingPointError::MissingAxis { name: "kappa", .. }
        ));
        let mut off_centre = ds.clone();
        off_centre.dims[2].coord = Coord::Number(vec![0.4, 0.45, 0.6]);
        assert!(matches!(
            operating_point(&off_centre, None, Criterion::MaxLiftToDrag),
            Err(OperatingPointError::Kappa(_))
        ));
        // Symmetric about 0.5 but without it.
        let k4 = [0.4, 0.45, 0.55, 0.6];
        let mut no_centre = Dataset::new(vec![dim("freq", &FREQS), dim("kappa", &k4)]);
        for n in ["lift_to_drag", "phi_pp", "psi_abs_mean", "yaw"] {
            let data = ArrayD::zeros(IxDyn(&[11, 4]));
            no_centre
                .insert(n, Variable::new("1", n, "", data))
                .unwrap();
        }
        assert!(matches!(
            operating_point(&no_centre, None, Criterion::MaxLiftToDrag),
            Err(OperatingPointError::NoCenter(k)) if k == k4
        ));
        let mut bad_rigid = rigid();
        bad_rigid.dims[0].coord = Coord::Number(FREQS.iter().map(|f| f + 1.0).collect());
        assert!(matches!(
            operating_point(&ds, Some(&bad_rigid), Criterion::MaxLiftToDrag),
            Err(OperatingPointError::RigidAxes(n)) if n == "freq"
        ));
        assert!(matches!(
            "max-l/d".parse::<Criterion>(),
            Err(OperatingPointError::UnknownCriterion(_))
        ));
        assert_eq!(
            "max-stroke".parse::<Criterion>().unwrap(),
            Criterion::MaxStroke
        );
    }
}
