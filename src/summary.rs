//! The per-simulation summary record (MODEL.md §6): what every backend
//! produces for one simulation, and what sweeps store, one `.npy` array per
//! field.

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

/// Cycle-averaged results of one simulation, in MODEL.md units (mN, µN·m,
/// rad, mW). Field names are MODEL.md §6's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Mean lift L of one wing (mN).
    pub lift: f64,
    /// Mean |D| of one wing (mN).
    pub drag_abs: f64,
    /// lift / drag_abs.
    pub lift_to_drag: f64,
    /// Yaw torque τ_yaw = 2·mean M_z of the wing pair (µN·m).
    pub yaw: f64,
    /// Peak-to-peak stroke φ_max − φ_min (rad).
    pub phi_pp: f64,
    /// Mean stroke angle φ̄ (stroke bias, rad).
    pub phi_mean: f64,
    /// Largest |ψ| (rad).
    pub psi_max: f64,
    /// Mean |ψ|, the paper's stroke-averaged pitch angle (rad).
    pub psi_abs_mean: f64,
    /// Mean actuator power M_act·φ̇ of one wing (mW).
    pub power: f64,
    /// Mean power of the aerodynamic and damping forces of one wing (mW);
    /// in a periodic state `power + power_aero = 0` (MODEL.md §9).
    pub power_aero: f64,
    /// Largest relative change of (lift, drag_abs, yaw, phi_pp) between the
    /// last two periods (dimensionless; see
    /// [`crate::reference::rk4::periodicity`]).
    pub periodicity: f64,
    /// Error bar of `lift` (mN): how far the window mean can be from the
    /// periodic steady state's (see [`crate::reference::settle`]).
    pub lift_err: f64,
    /// Error bar of `drag_abs` (mN).
    pub drag_abs_err: f64,
    /// Error bar of `lift_to_drag` (propagated from lift and drag).
    pub lift_to_drag_err: f64,
    /// Error bar of `yaw` (µN·m).
    pub yaw_err: f64,
    /// Error bar of `phi_pp` (rad).
    pub phi_pp_err: f64,
    /// Error bar of `psi_abs_mean` (rad).
    pub psi_abs_mean_err: f64,
    /// Normalised distance |yₙ − yₙ₋ₖ| of the cycle-start state when the
    /// transient ended (rad; rates × 1/ω); for a not_periodic simulation
    /// the smallest over k = 1…4 at the cap.
    pub settle_distance: f64,
    /// Period of the response in drive cycles (1–4); 0 when none fitted.
    pub period: f64,
    /// Drive cycles integrated, transient and window.
    pub cycles: f64,
    /// ok / not_periodic / diverged.
    pub status: Status,
}

/// One summary field, as stored in sweeps (`<name>.npy`).
#[derive(Clone, Copy, Debug)]
pub struct Field {
    pub name: &'static str,
    pub unit: &'static str,
    pub get: fn(&Summary) -> f64,
}

impl Summary {
    /// The floating-point fields in storage order, with units.
    pub const FIELDS: [Field; 20] = [
        Field {
            name: "lift",
            unit: "mN",
            get: |s| s.lift,
        },
        Field {
            name: "drag_abs",
            unit: "mN",
            get: |s| s.drag_abs,
        },
        Field {
            name: "lift_to_drag",
            unit: "1",
            get: |s| s.lift_to_drag,
        },
        Field {
            name: "yaw",
            unit: "uN*m",
            get: |s| s.yaw,
        },
        Field {
            name: "phi_pp",
            unit: "rad",
            get: |s| s.phi_pp,
        },
        Field {
            name: "phi_mean",
            unit: "rad",
            get: |s| s.phi_mean,
        },
        Field {
            name: "psi_max",
            unit: "rad",
            get: |s| s.psi_max,
        },
        Field {
            name: "psi_abs_mean",
            unit: "rad",
            get: |s| s.psi_abs_mean,
        },
        Field {
            name: "power",
            unit: "mW",
            get: |s| s.power,
        },
        Field {
            name: "power_aero",
            unit: "mW",
            get: |s| s.power_aero,
        },
        Field {
            name: "periodicity",
            unit: "1",
            get: |s| s.periodicity,
        },
        Field {
            name: "lift_err",
            unit: "mN",
            get: |s| s.lift_err,
        },
        Field {
            name: "drag_abs_err",
            unit: "mN",
            get: |s| s.drag_abs_err,
        },
        Field {
            name: "lift_to_drag_err",
            unit: "1",
            get: |s| s.lift_to_drag_err,
        },
        Field {
            name: "yaw_err",
            unit: "uN*m",
            get: |s| s.yaw_err,
        },
        Field {
            name: "phi_pp_err",
            unit: "rad",
            get: |s| s.phi_pp_err,
        },
        Field {
            name: "psi_abs_mean_err",
            unit: "rad",
            get: |s| s.psi_abs_mean_err,
        },
        Field {
            name: "settle_distance",
            unit: "rad",
            get: |s| s.settle_distance,
        },
        Field {
            name: "period",
            unit: "1",
            get: |s| s.period,
        },
        Field {
            name: "cycles",
            unit: "1",
            get: |s| s.cycles,
        },
    ];

    /// The record of a simulation that diverged: NaN everywhere, status says why.
    pub fn diverged() -> Summary {
        Summary::diverged_after(f64::NAN)
    }

    /// [`Summary::diverged`] after `cycles` drive cycles (period 0).
    pub fn diverged_after(cycles: f64) -> Summary {
        let nan = f64::NAN;
        Summary {
            lift: nan,
            drag_abs: nan,
            lift_to_drag: nan,
            yaw: nan,
            phi_pp: nan,
            phi_mean: nan,
            psi_max: nan,
            psi_abs_mean: nan,
            power: nan,
            power_aero: nan,
            periodicity: nan,
            lift_err: nan,
            drag_abs_err: nan,
            lift_to_drag_err: nan,
            yaw_err: nan,
            phi_pp_err: nan,
            psi_abs_mean_err: nan,
            settle_distance: nan,
            period: 0.0,
            cycles,
            status: Status::Diverged,
        }
    }
}

/// RK4 steps a batch took: Σ `cycles` × steps per cycle (a record without
/// a cycle count, e.g. never run, counts the most it could have taken).
pub fn steps_taken(out: &[Summary], num: &crate::params::Numerics) -> f64 {
    let max = num.max_cycles() as f64;
    out.iter()
        .map(|s| if s.cycles.is_finite() { s.cycles } else { max })
        .sum::<f64>()
        * num.steps as f64
}
