//! The lane kernel at each SIMD instruction-set level.
//!
//! The build stays portable (baseline x86-64); the one generic kernel
//! (`rk4::integrate` over [`Pack<N, F>`]) is instantiated inside one
//! `#[target_feature]` function per [`SimdLevel`] (the levels, their
//! detection and `FLAPSCAPE_SIMD` are in [`crate::arith`]), and the level
//! is picked at run time from what the CPU reports. The FMA levels (avx2,
//! avx512) fuse the transcendentals' multiply-adds, the others do not:
//! avx2 and avx512 give the same bits, scalar and sse the same bits, and
//! the two families differ by f32 round-off ([`SimdLevel::fused`], part of
//! the backend's arithmetic).

use crate::lane::Pack;
use crate::params::Numerics;

use super::rk4::{Outcome, Start};

pub use crate::arith::SimdLevel;

use super::rk4::{integrate, Queue, Sims};

/// What a lane kernel runs: the simulations, the queue its lanes take
/// them from (shared by the threads that run it), their starts
/// (empty: from rest) and the numerics.
pub struct LaneWork<'a> {
    pub sims: &'a dyn Sims,
    pub queue: &'a Queue,
    pub init: &'a [Start],
    pub num: &'a Numerics,
}

/// Each finished simulation's index (into the work's `sims`) and outcome.
pub type Emit<'e> = &'e mut dyn FnMut(usize, Outcome);

/// The lane kernel on `work`, `N` at a time with refilling, inlined into
/// its caller so it is compiled with the caller's target features.
#[inline(always)]
fn lanes<const N: usize, const F: bool>(w: &LaneWork, emit: Emit) {
    integrate::<Pack<N, F>, _>(w.sims, w.queue, w.num, w.init, emit, |_| {});
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2,fma")]
fn lanes_avx512(w: &LaneWork, emit: Emit) {
    lanes::<16, true>(w, emit)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn lanes_avx2(w: &LaneWork, emit: Emit) {
    lanes::<8, true>(w, emit)
}

fn lanes_sse(w: &LaneWork, emit: Emit) {
    lanes::<4, false>(w, emit)
}

fn lanes_scalar(w: &LaneWork, emit: Emit) {
    lanes::<1, false>(w, emit)
}

/// Integrate the simulations of `work` (paper coefficients) this kernel
/// takes from its queue, `level.lanes()` at a time side by side at
/// `level`, a finished lane taking the next one, each one's index and
/// outcome to `emit` as it finishes. Threads that share the queue share its
/// simulations.
///
/// Panics when `level` is not [`supported`](SimdLevel::supported)
/// (callers check).
pub fn integrate_lanes(level: SimdLevel, work: &LaneWork, emit: Emit) {
    assert!(
        level.supported(),
        "SIMD level {} not supported",
        level.name()
    );
    match level {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the CPU supports the features (checked above).
        SimdLevel::Avx512 => unsafe { lanes_avx512(work, emit) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        SimdLevel::Avx2 => unsafe { lanes_avx2(work, emit) },
        SimdLevel::Sse => lanes_sse(work, emit),
        SimdLevel::Scalar => lanes_scalar(work, emit),
        #[cfg(not(target_arch = "x86_64"))]
        _ => unreachable!("checked by supported()"),
    }
}
