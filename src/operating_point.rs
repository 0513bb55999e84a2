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

use ndarray::{ArrayD, IxDyn};
use serde_json::json;

use crate::dataset::{Coord, Dataset, DatasetError, Dim, Variable};
use crate::reduce::{kappa_rule, KappaRule, ReduceError};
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

/// The flat-index strides of a row-major shape.
fn strides(shape: &[usize]) -> Vec<usize> {
    let mut s = vec![1; shape.len()];
    for k in (0..shape.len().saturating_sub(1)).rev() {
        s[k] = s[k + 1] * shape[k + 1];
    }
    s
}

/// The operating point of every design of `sweep` by `criterion`, with the
/// authority ratio when `rigid` (the sweep's rigid twins: a subset of its
/// dimensions with the same coordinates, including `freq` and `kappa`) is
/// given. See the module documentation for the variables and statuses.
pub fn operating_point(
    sweep: &Dataset,
    rigid: Option<&Dataset>,
    criterion: Criterion,
) -> Result<Dataset, OperatingPointError> {
    let fi = find_axis(sweep, "freq")?;
    let ki = find_axis(sweep, "kappa")?;
    let freqs = numbers(sweep, fi)?;
    if freqs.len() < 3 {
        return Err(OperatingPointError::TooFewFrequencies(freqs.len()));
    }
    if freqs
        .windows(2)
        .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
    {
        return Err(OperatingPointError::FreqNotIncreasing(freqs.to_vec()));
    }
    let kappas = numbers(sweep, ki)?;
    let rule: KappaRule = kappa_rule(kappas).map_err(OperatingPointError::Kappa)?;
    let kc = rule
        .center
        .ok_or_else(|| OperatingPointError::NoCenter(kappas.to_vec()))?;
    let crit = sweep.var(criterion.variable())?;
    let ld = sweep.var("lift_to_drag")?;
    let pp = sweep.var("phi_pp")?;
    let psi = sweep.var("psi_abs_mean")?;
    let yaw = sweep.var("yaw")?;

    // Rigid twins: where each of their axes sits in the sweep.
    let rigid_map = match rigid {
        None => None,
        Some(r) => {
            let pos: Vec<usize> = r
                .dims
                .iter()
                .map(|d| {
                    sweep
                        .dims
                        .iter()
                        .position(|s| s.name == d.name && same_coord(&s.coord, &d.coord))
                        .ok_or_else(|| OperatingPointError::RigidAxes(d.name.clone()))
                })
                .collect::<Result<_, _>>()?;
            for need in ["freq", "kappa"] {
                if !r.dims.iter().any(|d| d.name == need) {
                    return Err(OperatingPointError::RigidAxes(need.to_string()));
                }
            }
            Some((r, pos, r.var("yaw")?, r.vars.get("yaw_err")))
        }
    };

    let shape = sweep.shape();
    let st = strides(&shape);
    let out_dims: Vec<Dim> = sweep
        .dims
        .iter()
        .enumerate()
        .filter(|(k, _)| *k != fi && *k != ki)
        .map(|(_, d)| d.clone())
        .collect();
    // Which sweep axis each output axis is.
    let out_axes: Vec<usize> = (0..shape.len()).filter(|k| *k != fi && *k != ki).collect();
    let mut out = Dataset::new(out_dims);
    let oshape = out.shape();
    let n_out = out.len();
    let nan = || vec![f64::NAN; n_out];
    let (mut v_freq, mut v_ld, mut v_pp, mut v_psi, mut v_auth) =
        (nan(), nan(), nan(), nan(), nan());
    let (mut v_rauth, mut v_ratio) = (nan(), nan());
    // Error bars, where the sweep has them (absolute through the κ rule,
    // first order for the ratio, as `reduce`).
    let yaw_err = sweep
        .vars
        .get("yaw_err")
        .map(|v| v.data.iter().copied().collect::<Vec<f64>>());
    let has_err = yaw_err.is_some() && rigid_map.as_ref().is_none_or(|m| m.3.is_some());
    let (mut v_auth_err, mut v_rauth_err, mut v_ratio_err) = (nan(), nan(), nan());
    let mut v_edge = vec![0.0; n_out];
    let mut status = vec![0u8; n_out];
    let mut counts = EdgeCounts {
        designs: n_out as u64,
        ..EdgeCounts::default()
    };
    let ok = Status::Ok as u8;
    let flat_of = |v: &ArrayD<f64>| -> Vec<f64> { v.iter().copied().collect() };
    let (crit, ld, pp, psi, yaw) = (
        flat_of(&crit.data),
        flat_of(&ld.data),
        flat_of(&pp.data),
        flat_of(&psi.data),
        flat_of(&yaw.data),
    );
    let sdata: Vec<u8> = sweep.status.iter().copied().collect();
    let mut oidx = vec![0usize; oshape.len()];
    let mut full = vec![0usize; shape.len()];
    for cell in 0..n_out {
        for (a, &k) in out_axes.iter().enumerate() {
            full[k] = oidx[a];
        }
        full[fi] = 0;
        full[ki] = 0;
        let base: usize = full.iter().zip(&st).map(|(i, s)| i * s).sum();
        let at = |f: usize, k: usize| base + f * st[fi] + k * st[ki];
        // Usable samples: κ = 0.5 ok with a finite criterion.
        let usable = |f: usize| sdata[at(f, kc)] == ok && crit[at(f, kc)].is_finite();
        let best = (0..freqs.len())
            .filter(|&f| usable(f))
            .max_by(|&a, &b| crit[at(a, kc)].total_cmp(&crit[at(b, kc)]));
        match best {
            None => {
                status[cell] = (0..freqs.len())
                    .map(|f| sdata[at(f, kc)])
                    .max()
                    .unwrap_or(Status::Diverged as u8)
                    .max(Status::NotPeriodic as u8);
                counts.not_ok += 1;
            }
            Some(f) => {
                v_freq[cell] = freqs[f];
                let low = f == 0 || !usable(f - 1);
                let high = f + 1 == freqs.len() || !usable(f + 1);
                if low || high {
                    v_edge[cell] = if low { -1.0 } else { 1.0 };
                    status[cell] = STATUS_EDGE;
                    if low {
                        counts.edge_low += 1;
                    } else {
                        counts.edge_high += 1;
                    }
                } else {
                    let mut s = 0u8;
                    let mut a = 0.0;
                    let mut a_err = 0.0;
                    for (k, &w) in rule.weights.iter().enumerate() {
                        if w != 0.0 {
                            s = s.max(sdata[at(f, k)]);
                            a += w * yaw[at(f, k)];
                            if let Some(e) = &yaw_err {
                                a_err += w.abs() * e[at(f, k)].abs();
                            }
                        }
                    }
                    v_auth_err[cell] = a_err;
                    v_ld[cell] = ld[at(f, kc)];
                    v_pp[cell] = pp[at(f, kc)];
                    v_psi[cell] = psi[at(f, kc)];
                    v_auth[cell] = a;
                    if let Some((r, pos, ryaw, ryaw_err)) = &rigid_map {
                        let mut ra = 0.0;
                        let mut ra_err = 0.0;
                        let rs_data = &r.status;
                        for (k, &w) in rule.weights.iter().enumerate() {
                            if w == 0.0 {
                                continue;
                            }
                            let mut ridx = vec![0usize; pos.len()];
                            for (j, &p) in pos.iter().enumerate() {
                                ridx[j] = if p == fi {
                                    f
                                } else if p == ki {
                                    k
                                } else {
                                    full[p]
                                };
                            }
                            s = s.max(rs_data[IxDyn(&ridx)]);
                            ra += w * ryaw.data[IxDyn(&ridx)];
                            if let Some(e) = ryaw_err {
                                ra_err += w.abs() * e.data[IxDyn(&ridx)].abs();
                            }
                        }
                        v_rauth[cell] = ra;
                        v_ratio[cell] = a / ra;
                        v_rauth_err[cell] = ra_err;
                        v_ratio_err[cell] = (a_err + (a / ra).abs() * ra_err) / ra.abs();
                    }
                    status[cell] = s;
                    if s == ok {
                        counts.ok += 1;
                    } else {
                        counts.not_ok += 1;
                    }
                }
            }
        }
        if status[cell] != ok {
            for v in [
                &mut v_ld,
                &mut v_pp,
                &mut v_psi,
                &mut v_auth,
                &mut v_rauth,
                &mut v_ratio,
                &mut v_auth_err,
                &mut v_rauth_err,
                &mut v_ratio_err,
            ] {
                v[cell] = f64::NAN;
            }
            if status[cell] != STATUS_EDGE {
                v_freq[cell] = f64::NAN;
            }
        }
        for a in (0..oidx.len()).rev() {
            oidx[a] += 1;
            if oidx[a] < oshape[a] {
                break;
            }
            oidx[a] = 0;
        }
    }
    let arr =
        |v: Vec<f64>| ArrayD::from_shape_vec(IxDyn(&oshape), v).expect("shape of the designs");
    let var = |units: &str, long: String, v: Vec<f64>| Variable {
        units: units.to_string(),
        long_name: long,
        data: arr(v),
    };
    let by = match criterion {
        Criterion::MaxLiftToDrag => "largest L/D at kappa = 0.5",
        Criterion::MaxStroke => "largest stroke phi_pp at kappa = 0.5",
    };
    let units_of = |name: &str| sweep.var(name).map(|v| v.units.clone());
    out.insert(
        "freq",
        var(
            "Hz",
            format!("operating frequency: the frequency sample with the {by} (on edge designs: where the scanned maximum lies)"),
            v_freq,
        ),
    )?;
    out.insert(
        "lift_to_drag",
        var(
            "1",
            "lift-to-drag ratio at kappa = 0.5 at the operating point".into(),
            v_ld,
        ),
    )?;
    out.insert(
        "phi_pp",
        var(
            &units_of("phi_pp")?,
            "stroke peak-to-peak at kappa = 0.5 at the operating point".into(),
            v_pp,
        ),
    )?;
    out.insert(
        "psi_abs_mean",
        var(
            &units_of("psi_abs_mean")?,
            "stroke-averaged |pitch| at kappa = 0.5 at the operating point".into(),
            v_psi,
        ),
    )?;
    out.insert(
        "authority",
        var(
            &units_of("yaw")?,
            "yaw authority d(yaw)/d(kappa) at kappa = 0.5 at the operating point".into(),
            v_auth,
        ),
    )?;
    if rigid.is_some() {
        out.insert(
            "rigid_authority",
            var(
                &units_of("yaw")?,
                "yaw authority of the rigid twin at the operating frequency".into(),
                v_rauth,
            ),
        )?;
        out.insert(
            "authority_ratio",
            var(
                "1",
                "authority / rigid twin's authority at the operating point (1 = rigid-like, 0 = none, < 0 = reversed)".into(),
                v_ratio,
            ),
        )?;
    }
    if has_err {
        out.insert(
            "authority_err",
            var(
                &units_of("yaw")?,
                "error bar of authority (the yaw error bars through the kappa rule)".into(),
                v_auth_err,
            ),
        )?;
        if rigid.is_some() {
            out.insert(
                "rigid_authority_err",
                var(
                    &units_of("yaw")?,
                    "error bar of rigid_authority".into(),
                    v_rauth_err,
                ),
            )?;
            out.insert(
                "authority_ratio_err",
                var(
                    "1",
                    "error bar of authority_ratio (first order, from both error bars)".into(),
                    v_ratio_err,
                ),
            )?;
        }
    }
    out.insert(
        "edge",
        var(
            "1",
            "-1 / +1: the criterion peaks on the lowest / highest usable frequency sample (no operating point inside the scan), 0: inside".into(),
            v_edge,
        ),
    )?;
    out.set_status(ArrayD::from_shape_vec(IxDyn(&oshape), status).expect("shape"))?;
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
        serde_json::to_value(&rule).expect("rule serialises"),
    );
    out.attrs.insert(
        "counts".into(),
        serde_json::to_value(counts).expect("counts serialise"),
    );
    out.attrs.insert(
        "status_codes".into(),
        json!("0 = ok, 1 = not_periodic, 2 = diverged, 3 = edge (maximum on the edge of the frequency scan)"),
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
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::Spacing;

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
        let v = |data| Variable {
            units: "1".into(),
            long_name: String::new(),
            data,
        };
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
            ds.insert(
                name,
                Variable {
                    units: "uN m".into(),
                    long_name: String::new(),
                    data,
                },
            )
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
                .insert(
                    n,
                    Variable {
                        units: "1".into(),
                        long_name: n.into(),
                        data,
                    },
                )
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
