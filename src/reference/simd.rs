//! Runtime choice of the SIMD instruction set for the lane kernel.
//!
//! The build stays portable (baseline x86-64); the one generic kernel
//! (`rk4::integrate` over [`Pack<N>`]) is instantiated inside one
//! `#[target_feature]` function per level, and the level is picked at run
//! time from what the CPU reports:
//!
//! | level | lanes | features |
//! |---|---|---|
//! | `avx512` | 16 | AVX-512 F/VL/DQ + AVX2 + FMA |
//! | `avx2` | 8 | AVX2 + FMA |
//! | `sse` | 4 | SSE2 (every x86-64) |
//! | `scalar` | 1 | none (any CPU) |
//!
//! `FLAPSCAPE_SIMD=scalar|sse|avx2|avx512` forces a level (tests cover each
//! level the machine has). The FMA levels (avx2, avx512) fuse the
//! transcendentals' multiply-adds, the others do not: avx2 and avx512 give
//! the same bits, scalar and sse the same bits, and the two families differ
//! by f32 round-off ([`SimdLevel::fused`], part of the backend's arithmetic).

use crate::lane::Pack;
use crate::model::sim_params::SimParams;
use crate::params::{AeroModel, Numerics};
use crate::summary::Summary;

use super::rk4::integrate;

/// The environment variable that forces a level.
pub const ENV: &str = "FLAPSCAPE_SIMD";

/// An instruction-set level of the lane kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum SimdLevel {
    Scalar,
    Sse,
    Avx2,
    Avx512,
}

/// `FLAPSCAPE_SIMD` names a level this build or CPU cannot run.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SimdError {
    #[error("{ENV}={value:?}: unknown level; expected scalar, sse, avx2 or avx512")]
    Unknown { value: String },
    #[error("{ENV}={level}: this CPU does not support it (best here: {best})")]
    Unsupported {
        level: &'static str,
        best: &'static str,
    },
}

impl SimdLevel {
    pub const ALL: [SimdLevel; 4] = [
        SimdLevel::Scalar,
        SimdLevel::Sse,
        SimdLevel::Avx2,
        SimdLevel::Avx512,
    ];

    pub fn name(self) -> &'static str {
        match self {
            SimdLevel::Scalar => "scalar",
            SimdLevel::Sse => "sse",
            SimdLevel::Avx2 => "avx2",
            SimdLevel::Avx512 => "avx512",
        }
    }

    /// Simulations per vector.
    pub fn lanes(self) -> usize {
        match self {
            SimdLevel::Scalar => 1,
            SimdLevel::Sse => 4,
            SimdLevel::Avx2 => 8,
            SimdLevel::Avx512 => 16,
        }
    }

    /// Whether the level fuses multiply-adds (its results differ from the
    /// unfused levels' by round-off, so a resumed sweep must keep it).
    pub fn fused(self) -> bool {
        matches!(self, SimdLevel::Avx2 | SimdLevel::Avx512)
    }

    /// Whether this CPU can run the level.
    pub fn supported(self) -> bool {
        match self {
            SimdLevel::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Sse => true,
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx2 => is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"),
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx512 => {
                SimdLevel::Avx2.supported()
                    && is_x86_feature_detected!("avx512f")
                    && is_x86_feature_detected!("avx512vl")
                    && is_x86_feature_detected!("avx512dq")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The widest level this CPU runs.
    pub fn best() -> SimdLevel {
        SimdLevel::ALL
            .into_iter()
            .rev()
            .find(|l| l.supported())
            .unwrap_or(SimdLevel::Scalar)
    }

    pub fn parse(s: &str) -> Option<SimdLevel> {
        SimdLevel::ALL.into_iter().find(|l| l.name() == s)
    }

    /// The level `FLAPSCAPE_SIMD` forces, checked, or the best one when it
    /// is unset or empty.
    pub fn from_env() -> Result<SimdLevel, SimdError> {
        match std::env::var(ENV) {
            Ok(v) if !v.trim().is_empty() => {
                let l = SimdLevel::parse(v.trim()).ok_or(SimdError::Unknown { value: v })?;
                if l.supported() {
                    Ok(l)
                } else {
                    Err(SimdError::Unsupported {
                        level: l.name(),
                        best: SimdLevel::best().name(),
                    })
                }
            }
            _ => Ok(SimdLevel::best()),
        }
    }

    /// [`SimdLevel::from_env`], or the best level when the variable is
    /// invalid (backends check it first with `from_env` and refuse).
    pub fn configured() -> SimdLevel {
        SimdLevel::from_env().unwrap_or_else(|_| SimdLevel::best())
    }
}

/// The lane kernel on `sims`, `N` at a time with refilling, inlined into
/// its caller so it is compiled with the caller's target features.
#[inline(always)]
fn lanes<const N: usize, const F: bool>(sims: &[SimParams<f64>], num: &Numerics) -> Vec<Summary> {
    let mut out = vec![Summary::diverged(); sims.len()];
    integrate::<Pack<N, F>>(sims, AeroModel::Paper, num, |i, s, _| out[i] = s, |_| {});
    out
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2,fma")]
fn lanes_avx512(sims: &[SimParams<f64>], num: &Numerics) -> Vec<Summary> {
    lanes::<16, true>(sims, num)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn lanes_avx2(sims: &[SimParams<f64>], num: &Numerics) -> Vec<Summary> {
    lanes::<8, true>(sims, num)
}

fn lanes_sse(sims: &[SimParams<f64>], num: &Numerics) -> Vec<Summary> {
    lanes::<4, false>(sims, num)
}

fn lanes_scalar(sims: &[SimParams<f64>], num: &Numerics) -> Vec<Summary> {
    lanes::<1, false>(sims, num)
}

/// Integrate `sims` (paper coefficients) `level.lanes()` at a time side by
/// side at `level`, a finished lane taking the next simulation, and return
/// their summaries in order.
///
/// Panics when `level` is not [`supported`](SimdLevel::supported) or
/// `sims` is empty (callers check both).
pub fn integrate_lanes(level: SimdLevel, sims: &[SimParams<f64>], num: &Numerics) -> Vec<Summary> {
    assert!(
        level.supported(),
        "SIMD level {} not supported",
        level.name()
    );
    assert!(!sims.is_empty());
    match level {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the CPU supports the features (checked above).
        SimdLevel::Avx512 => unsafe { lanes_avx512(sims, num) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        SimdLevel::Avx2 => unsafe { lanes_avx2(sims, num) },
        SimdLevel::Sse => lanes_sse(sims, num),
        SimdLevel::Scalar => lanes_scalar(sims, num),
        #[cfg(not(target_arch = "x86_64"))]
        _ => unreachable!("checked by supported()"),
    }
}
