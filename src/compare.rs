//! Comparing two backends' summaries field by field (`flapscape validate`,
//! `tests/gpu.rs`), and the random parameter sets they are compared on.
//!
//! Errors are scaled so that one number per field means the same thing for
//! every wing in the domain:
//!
//! * forces (lift, drag_abs) relative to drag_abs: lift of a rigid or stiff
//!   wing is ≈ 0, so its own size is no scale;
//! * yaw relative to drag_abs·R (R the span): yaw is a difference of two
//!   half-strokes' drag torques and is 0 at κ = 0.5;
//! * lift_to_drag absolute (it is already a ratio of forces);
//! * phi_pp and phi_mean relative to phi_pp (phi_mean is ≈ 0 at κ = 0.5);
//! * psi_max and psi_abs_mean absolute in rad (a rigid wing has ψ ≡ 0);
//! * power and power_aero relative to |power|;
//! * periodicity absolute (it is a round-off-limited relative change).
//!
//! * the error bars (`*_err`) as their fields; settle_distance and
//!   asymmetry absolute (rad);
//!   cycles relative to cycles; period absolute.
//!
//! Both sides `ok` with a different period, or with (lift, drag_abs, yaw,
//! phi_pp) apart by more than both error bars plus 1e-4 of the scale, have
//! settled on different attractors (wings near κ = 0.5 have mirror-image
//! orbits, and round-off picks one): counted apart (`different_orbit`),
//! with the clear status mismatches. Only simulations that both sides call
//! `ok` with periodicity at most threshold / [`BORDERLINE_FACTOR`], and
//! whose reference error bars are within [`COMPARABLE_ERROR`] of the
//! scale, enter the field errors. A run whose
//! last two cycles still differ by p has averages uncertain to about p (more
//! when it drifts slowly or is chaotic, as wings that flip over are), and
//! round-off decides where on that drift it stops; such runs are counted
//! apart (`near_threshold`). Status disagreements are counted apart too,
//! and those where either periodicity lies within a factor
//! [`BORDERLINE_FACTOR`] of the threshold, or the `ok` side took more than
//! 40 cycles (a chaotic transient — wings flipping over — that round-off
//! steers into a periodic orbit, a divergence or neither), are borderline:
//! f32 round-off alone can move a run across there.

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::params::{AeroModel, CopModel, HingeKind, Params};
use crate::summary::{Status, Summary};

/// The largest relative error bar (of lift, drag_abs, yaw, phi_pp, as
/// scaled by [`error_scale`]) of a reference simulation whose fields are
/// compared at the 1e-4 tolerances when the two sides integrated different
/// numbers of cycles: a slower-settled one can end a cycle earlier or later
/// on the other side, and differ by its error bar.
pub const COMPARABLE_ERROR: f64 = 1e-4;

/// A status mismatch is borderline when either run's periodicity is within
/// this factor of the threshold (either side of it).
pub const BORDERLINE_FACTOR: f64 = 3.0;

/// `n` distinct well-behaved wings, κ and f spread by golden-ratio
/// sequences, everything else at its default: the cases
/// `benches/peers/peers.py` (`sweep_cases`) times.
pub fn sweep_cases(n: usize) -> Vec<Params> {
    (0..n)
        .map(|i| {
            let i = i as f64;
            Params {
                kappa: 0.3 + 0.4 * (i * 0.6180339887).fract(),
                freq: (80.0 + 160.0 * (i * 0.7548776662).fract()) * 1e-3,
                ..Params::default()
            }
        })
        .collect()
}

/// Mixed into the seed of [`random_params`]'s model-option stream.
const OPTION_STREAM: u64 = 0x6f70_7469_6f6e_7332;

/// `n` random valid parameter sets spanning the documented domain: all hinge
/// kinds, f 50–400 Hz, k₀ 0.3–10 µN·m/rad (log-uniform), stop 20°–120°,
/// κ 0.2–0.8, C_rd 0–4, r_k 1–50 (log-uniform), and a root offset
/// d ∈ [−3, 3] mm for one in eight, and each model option
/// (docs/model-options.md: Dickinson's fits, the moving centre of
/// pressure, added mass) on for one in four, independently. Same `seed`,
/// same sets.
pub fn random_params(n: usize, seed: u64) -> Vec<Params> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    // The options come from a stream of their own, so that a seed's physical
    // parameters are the ones it drew before the options existed.
    let mut options = Pcg64Mcg::seed_from_u64(seed ^ OPTION_STREAM);
    let log_uniform = |rng: &mut Pcg64Mcg, a: f64, b: f64| rng.random_range(a.ln()..b.ln()).exp();
    (0..n)
        .map(|i| {
            let hinge = HingeKind::ALL[i % 3];
            let root_offset = if rng.random_bool(0.125) {
                rng.random_range(-3.0..3.0)
            } else {
                0.0
            };
            Params {
                freq: rng.random_range(0.05..0.4),
                kappa: rng.random_range(0.2..0.8),
                k0: log_uniform(&mut rng, 0.3, 10.0),
                hinge,
                stop: rng.random_range(20f64..120.0).to_radians(),
                stop_ratio: log_uniform(&mut rng, 1.0, 50.0),
                crd: rng.random_range(0.0..4.0),
                root_offset,
                aero: if options.random_bool(0.25) {
                    AeroModel::Dickinson1999
                } else {
                    AeroModel::Paper
                },
                cop: if options.random_bool(0.25) {
                    CopModel::Moving
                } else {
                    CopModel::Fixed
                },
                added_mass: options.random_bool(0.25),
                ..Params::default()
            }
        })
        .collect()
}

/// What a field's error is measured against ([`error_scale`]), resolved
/// once from its name where it is asked for often (the auto ladder judges
/// every simulation at every rung).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    /// |drag_abs| (forces).
    Drag,
    /// |drag_abs|·R (yaw, a torque).
    DragSpan,
    /// |phi_pp|.
    PhiPp,
    /// |power|.
    Power,
    /// max(|cycles|, 1).
    Cycles,
    /// 1 (absolute).
    One,
}

impl Scale {
    /// The scale of field `name` (or its bar, `name_err`).
    pub fn of(name: &str) -> Scale {
        match name.trim_end_matches("_err") {
            "lift" | "drag_abs" | "drag_kink" => Scale::Drag,
            "yaw" => Scale::DragSpan,
            "phi_pp" | "phi_mean" => Scale::PhiPp,
            "power" | "power_aero" => Scale::Power,
            "cycles" => Scale::Cycles,
            _ => Scale::One,
        }
    }

    /// Its value for reference summary `r` and span (mm).
    #[inline]
    pub fn value(self, r: &Summary, span: f64) -> f64 {
        let tiny = 1e-30;
        match self {
            Scale::Drag => r.drag_abs.abs().max(tiny),
            Scale::DragSpan => (r.drag_abs.abs() * span).max(tiny),
            Scale::PhiPp => r.phi_pp.abs().max(tiny),
            Scale::Power => r.power.abs().max(tiny),
            Scale::Cycles => r.cycles.abs().max(1.0),
            Scale::One => 1.0,
        }
    }
}

/// The scale of field `name`'s error for reference summary `r` and span (mm).
pub fn error_scale(name: &str, r: &Summary, span: f64) -> f64 {
    Scale::of(name).value(r, span)
}

/// A short description of each field's scale, for tables.
pub fn scale_label(name: &str) -> &'static str {
    match name {
        "lift" | "drag_abs" | "drag_kink" => "/drag_abs",
        "yaw" => "/(drag_abs*R)",
        "phi_pp" | "phi_mean" => "/phi_pp",
        "power" | "power_aero" => "/|power|",
        "psi_max" | "psi_abs_mean" => "rad",
        "cycles" => "/cycles",
        n if n.ends_with("_err") => scale_label(n.trim_end_matches("_err")),
        _ => "abs",
    }
}

/// The largest scaled error of one field, and where it is.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct FieldError {
    pub name: &'static str,
    /// Largest scaled error over simulations both sides call `ok`.
    pub max: f64,
    /// Index of that simulation (None when no simulation was compared).
    pub at: Option<usize>,
}

/// `a` against `b` over the same parameter sets.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Comparison {
    /// One entry per field of [`Summary::FIELDS`].
    pub fields: Vec<FieldError>,
    /// Simulations both call `ok` well below the threshold (the ones in `fields`).
    pub both_ok: usize,
    /// Simulations both call `ok`, one of them within a factor
    /// [`BORDERLINE_FACTOR`] below the threshold (not in `fields`).
    pub near_threshold: usize,
    /// Status disagreements with either periodicity near the threshold.
    pub borderline_mismatches: usize,
    /// Other status disagreements (indices).
    pub mismatches: Vec<usize>,
    /// Both ok on different attractors (indices; see the module docs).
    pub different_orbit: Vec<usize>,
    /// Both ok, settled, with a reference error bar above [`COMPARABLE_ERROR`].
    pub loose: usize,
}

impl Comparison {
    /// Compare `a` with the reference `b` (same order as `params`).
    pub fn new(params: &[Params], a: &[Summary], b: &[Summary], periodic_tol: f64) -> Comparison {
        assert_eq!(a.len(), b.len(), "summaries of different batches");
        assert_eq!(a.len(), params.len(), "summaries of different batches");
        let mut fields: Vec<FieldError> = Summary::FIELDS
            .iter()
            .map(|f| FieldError {
                name: f.name,
                max: 0.0,
                at: None,
            })
            .collect();
        let mut both_ok = 0;
        let mut near_threshold = 0;
        let mut borderline = 0;
        let mut mismatches = Vec::new();
        let mut different_orbit = Vec::new();
        let mut loose_count = 0;
        let near = |s: &Summary| {
            s.periodicity >= periodic_tol / BORDERLINE_FACTOR
                && s.periodicity <= periodic_tol * BORDERLINE_FACTOR
        };
        for i in 0..a.len() {
            let (x, r) = (&a[i], &b[i]);
            if x.status != r.status {
                // A long transient (more than MARK cycles) that is chaotic
                // before it settles ends where round-off takes it.
                let long = |s: &Summary| {
                    s.status == Status::Ok && s.cycles > crate::reference::settle::MARK + 8.0
                };
                if near(x) || near(r) || long(x) || long(r) {
                    borderline += 1;
                } else {
                    mismatches.push(i);
                }
                continue;
            }
            if x.status != Status::Ok {
                continue;
            }
            let settled = |s: &Summary| s.periodicity <= periodic_tol / BORDERLINE_FACTOR;
            if !(settled(x) && settled(r)) {
                near_threshold += 1;
                continue;
            }
            let span = params[i].span;
            let bars = [
                ("lift", x.lift - r.lift, x.lift_err + r.lift_err),
                (
                    "drag_abs",
                    x.drag_abs - r.drag_abs,
                    x.drag_abs_err + r.drag_abs_err,
                ),
                ("yaw", x.yaw - r.yaw, x.yaw_err + r.yaw_err),
                ("phi_pp", x.phi_pp - r.phi_pp, x.phi_pp_err + r.phi_pp_err),
            ];
            let apart = bars
                .iter()
                .any(|&(n, d, e)| d.abs() > e + 1e-4 * error_scale(n, r, span));
            if x.period != r.period || apart {
                different_orbit.push(i);
                continue;
            }
            let loose = [
                ("lift", r.lift_err),
                ("drag_abs", r.drag_abs_err),
                ("yaw", r.yaw_err),
                ("phi_pp", r.phi_pp_err),
            ]
            .iter()
            .any(|&(n, e)| e > COMPARABLE_ERROR * error_scale(n, r, span));
            // The same cycles on both sides: only round-off differs.
            if loose && x.cycles != r.cycles {
                loose_count += 1;
                continue;
            }
            both_ok += 1;
            // A period-k > 1 orbit's asymmetry is read on its last cycle,
            // whose place in the period depends on where the transient
            // ended: compared only where both sides end in the same phase.
            let phase_differs = r.period > 1.0 && (x.cycles - r.cycles) % r.period != 0.0;
            for (fe, f) in fields.iter_mut().zip(Summary::FIELDS.iter()) {
                if f.name == "asymmetry" && phase_differs {
                    continue;
                }
                let e = ((f.get)(x) - (f.get)(r)).abs() / error_scale(f.name, r, params[i].span);
                // NaN in an `ok` record is an error as large as they come.
                let e = if e.is_nan() { f64::INFINITY } else { e };
                if fe.at.is_none() || e > fe.max {
                    fe.max = e;
                    fe.at = Some(i);
                }
            }
        }
        Comparison {
            fields,
            both_ok,
            near_threshold,
            borderline_mismatches: borderline,
            mismatches,
            different_orbit,
            loose: loose_count,
        }
    }

    /// The largest error of field `name`.
    pub fn max(&self, name: &str) -> f64 {
        self.fields
            .iter()
            .find(|f| f.name == name)
            .map_or(f64::NAN, |f| f.max)
    }
}

/// Largest accepted errors (scaled as in [`error_scale`]) of the GPU against
/// the f32 twin and against the f64 reference, and of clear status
/// mismatches. See README "Validation" for how they were measured.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Tolerances {
    /// GPU vs CPU f32 twin, per field of [`Summary::FIELDS`].
    pub twin: Vec<(&'static str, f64)>,
    /// GPU vs CPU f64 reference, per field.
    pub reference: Vec<(&'static str, f64)>,
    /// Largest accepted fraction of clear (not borderline) status mismatches.
    pub clear_mismatch_fraction: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        let per_field = |f: fn(&str) -> f64| {
            Summary::FIELDS
                .iter()
                .map(|x| (x.name, f(x.name)))
                .collect::<Vec<_>>()
        };
        Tolerances {
            twin: per_field(default_twin_tolerance),
            reference: per_field(default_reference_tolerance),
            clear_mismatch_fraction: CLEAR_MISMATCH_FRACTION,
        }
    }
}

/// asymmetry (rad) between two backends on the same orbit: each side's
/// last cycle is within about ε_s = 1e-4 of the orbit at both of its ends,
/// so the two distances can differ by a few ε_s; 1e-3 (ten ε_s, the
/// symmetry-broken threshold) still separates a symmetric from a broken
/// orbit.
pub const ASYMMETRY_TOLERANCE: f64 = 1e-3;

/// Default largest clear status-mismatch fraction: 0.2 % (8 of 4096).
/// Measured at most 1 in 4096 (a wing that flips over, chaotic, which one
/// precision calls periodic and the other not).
pub const CLEAR_MISMATCH_FRACTION: f64 = 0.002;

/// GPU vs f32 twin: the same f32 operations in the same order, differing
/// only where the device's sin/cos/exp/log and its contraction to fused
/// multiply-adds round differently from Rust's. Measured on lavapipe over
/// 3 × 4096 random runs: at most 8e-6 (periodicity), 3e-6 for the other
/// fields; 1e-4 leaves a margin of 12 for GPUs with coarser built-ins.
fn default_twin_tolerance(name: &str) -> f64 {
    meta_tolerance(name).unwrap_or(1e-4)
}

/// The settling fields, compared where both sides settled on the same
/// orbit: the error bars within 3e-3 of their scale (they measure what is
/// left of a transient, which either side can end a cycle apart, and the
/// f32 side's carry a round-off floor the f64 side's do not: measured on
/// lavapipe at most 7.8e-4 over 3 × 4096 random wings);
/// settle_distance within 1e-4 rad (both are below ε_s = 1e-4 when
/// settled); cycles within a factor 5 (a slow transient's tail estimate is
/// noisy in f32: measured 42 against 77 cycles, both within their error
/// bars of the long-run value); the period exactly (0.5 absolute);
/// asymmetry within [`ASYMMETRY_TOLERANCE`].
fn meta_tolerance(name: &str) -> Option<f64> {
    match name {
        n if n.ends_with("_err") => Some(3e-3),
        "settle_distance" => Some(1e-4),
        "asymmetry" => Some(ASYMMETRY_TOLERANCE),
        "cycles" => Some(4.0),
        "period" => Some(0.5),
        _ => None,
    }
}

/// GPU vs f64 reference: f32 round-off (ε = 6e-8) grown over
/// (n_tr + n_avg)·N = 4096 RK4 steps of a damped system. Measured at most
/// 6e-6 (yaw, periodicity), the same as the CPU f32 twin's own error; 1e-4
/// is a margin of 15 and still ten times below what the periodicity
/// threshold (1e-3) lets the averages wander.
fn default_reference_tolerance(name: &str) -> f64 {
    meta_tolerance(name).unwrap_or(1e-4)
}

impl Tolerances {
    /// Tolerance on GPU vs twin for field `name`.
    pub fn twin(&self, name: &str) -> f64 {
        lookup(&self.twin, name)
    }

    /// Tolerance on GPU vs reference for field `name`.
    pub fn reference(&self, name: &str) -> f64 {
        lookup(&self.reference, name)
    }

    /// Every way `c` (over `n` simulations) breaks these tolerances, in
    /// words; empty when it holds. `twin` picks the twin's column.
    pub fn check(&self, label: &str, c: &Comparison, n: usize, twin: bool) -> Vec<String> {
        let mut out = Vec::new();
        for f in &c.fields {
            let tol = if twin {
                self.twin(f.name)
            } else {
                self.reference(f.name)
            };
            if f.max.is_nan() || f.max > tol {
                out.push(format!(
                    "{label}: {} error {:.3e} > {:.1e} (simulation {})",
                    f.name,
                    f.max,
                    tol,
                    f.at.map_or("-".into(), |i| i.to_string())
                ));
            }
        }
        let allowed = (self.clear_mismatch_fraction * n as f64).floor() as usize;
        let clear = c.mismatches.len() + c.different_orbit.len();
        if clear > allowed {
            let first = c.mismatches.iter().chain(&c.different_orbit).min();
            out.push(format!(
                "{label}: {} clear status mismatches and {} different orbits > {allowed} allowed (first at simulation {})",
                c.mismatches.len(),
                c.different_orbit.len(),
                first.map_or("-".into(), |i| i.to_string())
            ));
        }
        if c.both_ok == 0 && n > 0 {
            out.push(format!("{label}: no simulation is ok on both sides"));
        }
        out
    }
}

fn lookup(t: &[(&'static str, f64)], name: &str) -> f64 {
    t.iter().find(|(n, _)| *n == name).map_or(f64::NAN, |x| x.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_params_are_valid_and_reproducible() {
        let a = random_params(600, 7);
        assert_eq!(a, random_params(600, 7));
        assert_ne!(a, random_params(600, 8));
        for p in &a {
            p.validate().unwrap();
        }
        for h in HingeKind::ALL {
            assert!(a.iter().any(|p| p.hinge == h));
        }
        assert!(a.iter().any(|p| p.root_offset != 0.0));
        assert!(a.iter().any(|p| p.aero == AeroModel::Dickinson1999));
        assert!(a.iter().any(|p| p.cop == CopModel::Moving));
        assert!(a.iter().any(|p| p.added_mass));
        assert!(a
            .iter()
            .any(|p| p.aero == AeroModel::Paper && p.cop == CopModel::Fixed && !p.added_mass));
        assert!(a.iter().all(|p| p.freq >= 0.05 && p.freq <= 0.4));
    }

    #[test]
    fn comparison_scales_and_counts() {
        let p = Params::default();
        let r = Summary {
            lift: 0.5,
            drag_abs: 2.0,
            lift_to_drag: 0.25,
            yaw: 0.0,
            phi_pp: 1.0,
            phi_mean: 0.0,
            psi_max: 0.5,
            psi_abs_mean: 0.3,
            power: 4.0,
            power_aero: -4.0,
            periodicity: 1e-6,
            lift_err: 0.0,
            drag_abs_err: 0.0,
            lift_to_drag_err: 0.0,
            yaw_err: 0.0,
            phi_pp_err: 0.0,
            psi_abs_mean_err: 0.0,
            settle_distance: 0.0,
            asymmetry: 0.0,
            period: 1.0,
            cycles: 16.0,
            steps: 256.0,
            drag_kink: 0.0,
            status: Status::Ok,
        };
        let x = Summary {
            lift: 0.52,
            yaw: 0.3,
            ..r
        };
        let np = Summary {
            periodicity: 2e-3,
            status: Status::NotPeriodic,
            ..r
        };
        let far = Summary {
            periodicity: 1.0,
            status: Status::NotPeriodic,
            ..r
        };
        let near = Summary {
            periodicity: 5e-4,
            lift: 9.0,
            ..r
        };
        // Apart by more than both error bars: another attractor.
        let mirror = Summary { yaw: -0.3, ..x };
        let bars = Summary {
            lift_err: 0.05,
            yaw_err: 0.5,
            ..r
        };
        // Error bars too large to compare at 1e-4, after a different
        // number of cycles: left out; after the same number: compared.
        let later = Summary {
            cycles: 40.0,
            lift: 0.5001,
            ..bars
        };
        let params = [p; 7];
        let c = Comparison::new(
            &params,
            &[x, np, far, near, mirror, later, x],
            &[bars, r, r, r, r, bars, bars],
            1e-3,
        );
        assert_eq!(c.different_orbit, vec![4]);
        assert_eq!(c.loose, 1);
        assert_eq!(c.both_ok, 2);
        assert_eq!(c.near_threshold, 1);
        assert!((c.max("lift") - 0.01).abs() < 1e-12);
        assert!((c.max("yaw") - 0.3 / 30.0).abs() < 1e-12);
        assert_eq!(c.max("drag_abs"), 0.0);
        assert_eq!(c.borderline_mismatches, 1);
        assert_eq!(c.mismatches, vec![2]);
    }
}
