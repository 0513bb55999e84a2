//! The per-simulation summary record (MODEL.md §6): what every backend
//! produces for one simulation, and what sweeps store, one array per field.
//!
//! The record is declared once, by the table in [`summary_fields!`] below:
//! each row gives a field's name, its UDUNITS unit, a short `long_name`
//! (what a colourbar or an axis says), a description (the doc comment), how
//! it is accumulated ([`How`]) and, for a mean, its error-bar field. From
//! the table come [`Summary`], [`Record`] (the same fields generic over the
//! number type: the kernels' `summarize` builds one by name, and
//! `Record<f32>` is the WGSL `SimSummary`'s body), [`Summary::FIELDS`] (the
//! storage order, units and names that stores, exports, the explorer and
//! plots read), and [`Summary::diverged_after`].
//!
//! Adding a field is one row here, its arithmetic in `rk4::summarize` (the
//! compiler asks for it) and in `shaders/wing.wgsl` (`SimSummary` member,
//! `out.<name> =` and `finite(out.<name>)` in `summarize`; the naga and
//! text tests in `gpu::layout` name the line that is missing).

use serde::{Deserialize, Serialize};

/// How a simulation ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u32)]
pub enum Status {
    /// Periodic steady state reached: (auto) settled with a period k ≤ 4
    /// and periodicity ≤ threshold; (fixed transient) periodicity ≤ threshold.
    Ok = 0,
    /// Finite, but no period k ≤ 4 fitted within the cap (auto), or the last
    /// two periods differ by more than the threshold.
    NotPeriodic = 1,
    /// Non-finite state or |ψ| > π at some step. Every field but `cycles`
    /// and `period` (0) is NaN.
    Diverged = 2,
}

impl Status {
    pub const ALL: [Status; 3] = [Status::Ok, Status::NotPeriodic, Status::Diverged];

    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::NotPeriodic => "not_periodic",
            Status::Diverged => "diverged",
        }
    }

    /// The status with this code (as written by the kernel and in `status.npy`).
    pub fn from_code(code: u32) -> Option<Status> {
        Status::ALL.into_iter().find(|s| *s as u32 == code)
    }
}

/// How a summary field is accumulated over a simulation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum How {
    /// The mean over the averaging window of the cycles' means.
    WindowMean,
    /// An extremum (or the range of one) over the averaging window.
    WindowExtreme,
    /// Formed from other fields or from the last cycles at the window's end.
    Derived,
    /// The error bar of a field (see [`crate::reference::settle`]).
    ErrorBar,
    /// Recorded when the transient ended.
    AtSettling,
    /// The period in cycles (0 when none fitted; 0 for a diverged one).
    Period,
    /// Cycles integrated (kept for a diverged simulation).
    Cycles,
    /// RK4 steps per cycle of the run reported (kept for a diverged one).
    Steps,
}

impl How {
    /// The field's value in a diverged simulation after `cycles` cycles.
    pub fn diverged(self, cycles: f64) -> f64 {
        match self {
            How::Period => 0.0,
            How::Cycles => cycles,
            _ => f64::NAN,
        }
    }
}

/// One summary field, as stored in sweeps (an array `<name>`).
#[derive(Clone, Copy, Debug)]
pub struct Field {
    pub name: &'static str,
    /// UDUNITS spelling (`mN`, `uN m`, `rad`, `mW`, `1`), as stores write
    /// it; [`crate::units::pretty`] gives the one people read.
    pub unit: &'static str,
    /// A few words: a store's `long_name` attribute, a plot's colourbar.
    pub long_name: &'static str,
    /// The doc comment of the table row, line by line.
    pub doc: &'static [&'static str],
    pub how: How,
    /// The field holding this one's error bar, if it has one.
    pub error: Option<&'static str>,
    pub get: fn(&Summary) -> f64,
    pub set: fn(&mut Summary, f64),
}

impl Field {
    /// The description sentence(s) of the row, on one line.
    pub fn description(&self) -> String {
        let words: Vec<&str> = self.doc.iter().map(|l| l.trim()).collect();
        words.join(" ")
    }

    /// "long name [unit]" with the unit as people write it (none when
    /// dimensionless): the label of an axis or colourbar.
    pub fn label(&self) -> String {
        crate::units::label(self.long_name, self.unit)
    }
}

macro_rules! summary_fields {
    ($(
        $(#[doc = $doc:literal])+
        $f:ident: $unit:literal, $long:literal, $how:ident $(, err $e:ident)?;
    )*) => {
        /// Cycle-averaged results of one simulation, in MODEL.md units (mN,
        /// µN·m, rad, mW). Field names are MODEL.md §6's.
        #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
        pub struct Summary {
            $( $(#[doc = $doc])+ pub $f: f64, )*
            /// ok / not_periodic / diverged.
            pub status: Status,
        }

        /// The floating-point fields of a [`Summary`] in storage order,
        /// generic over the number type: a lane type in `rk4::summarize`,
        /// f32 in the GPU's `SimSummary` (`#[repr(C)]`, the WGSL struct's
        /// members in order).
        #[repr(C)]
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Record<T> {
            $( $(#[doc = $doc])+ pub $f: T, )*
        }

        impl<T: Copy> Record<T> {
            /// The field names in storage order.
            pub const NAMES: [&'static str; Summary::COUNT] = [$(stringify!($f)),*];

            /// The values in storage order.
            #[inline(always)]
            pub fn values(&self) -> [T; Summary::COUNT] {
                [$(self.$f),*]
            }

            /// `f` of every field.
            #[inline(always)]
            pub fn map<U>(&self, mut f: impl FnMut(T) -> U) -> Record<U> {
                Record { $($f: f(self.$f)),* }
            }
        }

        impl Record<f32> {
            /// (field name, byte offset) in storage order, for the naga test.
            pub fn offsets() -> Vec<(&'static str, usize)> {
                vec![$((stringify!($f), std::mem::offset_of!(Record<f32>, $f))),*]
            }
        }

        impl Summary {
            /// How many floating-point fields a summary has.
            pub const COUNT: usize = [$(stringify!($f)),*].len();

            /// The floating-point fields in storage order, with units.
            pub const FIELDS: [Field; Summary::COUNT] = [$(
                Field {
                    name: stringify!($f),
                    unit: $unit,
                    long_name: $long,
                    doc: &[$($doc),+],
                    how: How::$how,
                    error: summary_fields!(@err $($e)?),
                    get: |s| s.$f,
                    set: |s, v| s.$f = v,
                }
            ),*];

            /// The record of the floating-point fields.
            pub fn record(&self) -> Record<f64> {
                Record { $($f: self.$f),* }
            }

            /// The summary of `r` with `status`.
            pub fn from_record(r: Record<f64>, status: Status) -> Summary {
                Summary { $($f: r.$f,)* status }
            }

            /// [`Summary::diverged`] after `cycles` drive cycles: every
            /// field NaN but `cycles` (and `period`, 0).
            pub fn diverged_after(cycles: f64) -> Summary {
                Summary {
                    $($f: How::$how.diverged(cycles),)*
                    status: Status::Diverged,
                }
            }
        }
    };
    (@err $e:ident) => { Some(stringify!($e)) };
    (@err) => { None };
}

summary_fields! {
    /// Mean lift L of one wing (mN).
    lift: "mN", "mean lift of one wing", WindowMean, err lift_err;
    /// Mean |D| of one wing (mN).
    drag_abs: "mN", "mean absolute drag of one wing", WindowMean, err drag_abs_err;
    /// lift / drag_abs.
    lift_to_drag: "1", "lift over absolute drag", Derived, err lift_to_drag_err;
    /// Yaw torque τ_yaw = 2·mean M_z of the wing pair (µN·m).
    yaw: "uN m", "mean yaw torque (wing pair)", WindowMean, err yaw_err;
    /// Peak-to-peak stroke φ_max − φ_min (rad).
    phi_pp: "rad", "peak-to-peak stroke angle", WindowExtreme, err phi_pp_err;
    /// Mean stroke angle φ̄ (stroke bias, rad).
    phi_mean: "rad", "mean stroke angle", WindowMean;
    /// Largest |ψ| (rad).
    psi_max: "rad", "largest absolute pitch angle", WindowExtreme;
    /// Mean |ψ|, the paper's stroke-averaged pitch angle (rad).
    psi_abs_mean: "rad", "mean absolute pitch angle", WindowMean, err psi_abs_mean_err;
    /// Mean actuator power M_act·φ̇ of one wing (mW).
    power: "mW", "mean actuator power (one wing)", WindowMean;
    /// Mean power of the aerodynamic and damping forces of one wing (mW);
    /// in a periodic state `power + power_aero = 0` (MODEL.md §9).
    power_aero: "mW", "mean aero and damping power", WindowMean;
    /// Largest relative change of (lift, drag_abs, yaw, phi_pp) between the
    /// last two periods (dimensionless; see
    /// [`crate::reference::rk4::periodicity`]).
    periodicity: "1", "change over the last period", Derived;
    /// Error bar of `lift` (mN): how far the window mean can be from the
    /// periodic steady state's (see [`crate::reference::settle`]).
    lift_err: "mN", "error bar of the mean lift", ErrorBar;
    /// Error bar of `drag_abs` (mN).
    drag_abs_err: "mN", "error bar of the mean drag", ErrorBar;
    /// Error bar of `lift_to_drag` (propagated from lift and drag).
    lift_to_drag_err: "1", "error bar of lift over drag", ErrorBar;
    /// Error bar of `yaw` (µN·m).
    yaw_err: "uN m", "error bar of mean yaw torque", ErrorBar;
    /// Error bar of `phi_pp` (rad).
    phi_pp_err: "rad", "error bar of stroke amplitude", ErrorBar;
    /// Error bar of `psi_abs_mean` (rad).
    psi_abs_mean_err: "rad", "error bar of mean pitch angle", ErrorBar;
    /// Normalised distance |yₙ − yₙ₋ₖ| of the cycle-start state when the
    /// transient ended, a mixed-unit distance stored as a plain number
    /// (unit 1): the largest of |Δφ| and |Δψ| (rad) and of |Δφ̇|/ω and
    /// |Δψ̇|/ω (rates in rad/s over the drive's ω = 2πf); for a
    /// not_periodic simulation the smallest over k = 1…4 at the cap.
    settle_distance: "1", "state distance when settled", AtSettling;
    /// Period of the response in drive cycles (1–4); 0 when none fitted.
    period: "1", "period in drive cycles", Period;
    /// Drive cycles integrated, transient and window (under `steps:
    /// "auto"`, at every rung the simulation ran, from rest and warm).
    cycles: "1", "drive cycles integrated", Cycles;
    /// Distance of the orbit from the drive's half-period symmetry (a
    /// mixed-unit distance, unit 1: angles in rad, rates × 1/ω, as
    /// `settle_distance`): |y(0) + y(κT)| of the last
    /// averaged cycle, the cycle-start state against the negated state at
    /// the drive's half phase θ = π. At κ = 0.5 that is half a period
    /// later, M_act(t + T/2) = −M_act(t), and a symmetric orbit has 0 (up to
    /// settling and round-off); well above ε_s the orbit is symmetry-broken
    /// (see [`crate::reference::settle::asymmetry`]). At κ ≠ 0.5 the drive
    /// itself is asymmetric and so is every orbit: the same distance then
    /// measures the drive's and the orbit's asymmetry together.
    asymmetry: "1", "half-period asymmetry", Derived;
    /// RK4 steps per drive cycle of the run reported: the fixed count, or
    /// the one `steps: "auto"` chose (see [`crate::steps`]).
    steps: "1", "RK4 steps per cycle", Steps;
    /// Kink error of `drag_abs` (mN): the window mean of the trapezoid
    /// rule's leading error on |D| at each zero of D, from where the zero
    /// falls between two samples (`rk4::kink`): drag_abs's integration
    /// error where D crosses zero with a non-zero slope (it falls as N⁻²,
    /// not smoothly), which only added mass makes it do: without it
    /// D = q·C_D·S₂ vanishes with φ̇, where |D| ∝ φ̇² is smooth, and this
    /// is 0. `steps: "auto"` adds it to the integration estimate of
    /// drag_abs and lift_to_drag.
    drag_kink: "mN", "trapezoid kink error of drag", WindowMean;
}

// SAFETY: `Record<f32>` is `repr(C)` with only `f32` fields (no padding), so
// every bit pattern is valid and it can be zeroed and cast to bytes.
unsafe impl bytemuck::Zeroable for Record<f32> {}
unsafe impl bytemuck::Pod for Record<f32> {}

impl Summary {
    /// The record of a simulation that diverged: NaN everywhere, status says why.
    pub fn diverged() -> Summary {
        Summary::diverged_after(f64::NAN)
    }

    /// Settled on a symmetry-broken orbit: a simulation at κ = 0.5 (the
    /// drive half-period symmetric), status ok, whose `asymmetry` is above
    /// [`crate::reference::settle::SYMMETRY_FACTOR`] × `settle_tol`. Its
    /// yaw is a trim yaw under a symmetric command, not noise.
    pub fn symmetry_broken(&self, kappa: f64, settle_tol: f64) -> bool {
        kappa == 0.5
            && self.status == Status::Ok
            && self.asymmetry > crate::reference::settle::SYMMETRY_FACTOR * settle_tol
    }

    /// The field called `name`.
    pub fn field(name: &str) -> Option<&'static Field> {
        Summary::FIELDS.iter().find(|f| f.name == name)
    }
}

/// RK4 steps a batch took: Σ `cycles` × `steps` of the runs reported (a
/// record without a cycle count, e.g. never run, counts the most it could
/// have taken; with auto steps the ladder's other runs are not counted).
pub fn steps_taken(out: &[Summary], num: &crate::params::Numerics) -> f64 {
    let max = num.max_cycles() as f64;
    let most = num.steps.most() as f64;
    out.iter()
        .map(|s| {
            let c = if s.cycles.is_finite() { s.cycles } else { max };
            c * if s.steps.is_finite() { s.steps } else { most }
        })
        .sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The table's columns agree with each other: every error field is
    /// named by exactly one field and has its unit; units are UDUNITS
    /// spellings that [`crate::units::pretty`] knows.
    #[test]
    fn table_is_consistent() {
        for f in &Summary::FIELDS {
            if let Some(e) = f.error {
                let ef = Summary::field(e).unwrap_or_else(|| panic!("{}: no field {e}", f.name));
                assert_eq!(ef.how, How::ErrorBar, "{e}");
                assert_eq!(ef.unit, f.unit, "{e} and {}", f.name);
            }
            if f.how == How::ErrorBar {
                let by: Vec<_> = Summary::FIELDS
                    .iter()
                    .filter(|g| g.error == Some(f.name))
                    .collect();
                assert_eq!(by.len(), 1, "{} is the error bar of one field", f.name);
            }
            assert!(!f.unit.contains(['*', '^', '/']), "{}: {}", f.name, f.unit);
            assert!(
                f.long_name.chars().count() <= 30,
                "{}: long_name too long for a colourbar",
                f.name
            );
            assert!(f.description().ends_with(')') || f.description().ends_with('.'));
        }
        assert_eq!(Summary::FIELDS.len(), Record::<f64>::NAMES.len());
    }

    /// A summary round-trips through its record, fields by name, and a
    /// diverged one is NaN but `period` (0) and `cycles`.
    #[test]
    fn record_and_diverged() {
        let mut s = Summary::diverged_after(12.0);
        assert_eq!(
            (s.period, s.cycles, s.status),
            (0.0, 12.0, Status::Diverged)
        );
        for f in &Summary::FIELDS {
            if !matches!(f.name, "period" | "cycles") {
                assert!((f.get)(&s).is_nan(), "{}", f.name);
            }
        }
        let mut k = 0.0;
        let r = s.record().map(|_| {
            k += 1.0;
            k
        });
        s = Summary::from_record(r, Status::Ok);
        for (i, f) in Summary::FIELDS.iter().enumerate() {
            assert_eq!((f.get)(&s), (i + 1) as f64, "{}", f.name);
            assert_eq!(Record::<f64>::NAMES[i], f.name);
        }
        assert_eq!(s.record(), r);
        assert!(Summary::FIELDS[3].description().contains("wing pair"));
        assert_eq!(
            Summary::field("yaw").unwrap().label(),
            "mean yaw torque (wing pair) [µN·m]"
        );
    }
}
