//! Many independent simulations on all cores (rayon): the CPU backend.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::rk4::{simulate, vectorisable};
use super::simd::{integrate_lanes, SimdLevel};
use crate::model::sim_params::SimParams;
use crate::params::kernel_class_order;
use crate::params::{Numerics, Params};
use crate::summary::Summary;

/// Floating-point precision of the CPU path.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Precision {
    /// The reference.
    F64,
    /// The twin of the WGSL kernel, one simulation at a time.
    F32,
    /// The same f32 kernel in SIMD lanes (16 per vector with AVX-512, 8 with
    /// AVX2, 4 with SSE, chosen at run time; `FLAPSCAPE_SIMD` forces one):
    /// the fast CPU path. Paper coefficients only (Dickinson falls back to `f32`).
    F32x8,
}

/// Simulations per rayon task of the SIMD path: enough for lanes that
/// finish early to be refilled (up to 64 vectors), few enough that every
/// thread gets several tasks.
pub fn lane_batch(n: usize, lanes: usize) -> usize {
    let per_task = n.div_ceil(4 * rayon::current_num_threads().max(1));
    per_task.div_ceil(lanes).clamp(1, 64) * lanes
}

/// One simulation in the chosen precision.
pub fn run_one(p: &Params, num: &Numerics, precision: Precision) -> Summary {
    match precision {
        Precision::F64 => simulate::<f64>(p, num).summary,
        Precision::F32 | Precision::F32x8 => simulate::<f32>(p, num).summary,
    }
}

/// Every simulation of `params` on all cores, in order (SIMD at
/// [`SimdLevel::configured`]).
pub fn run_batch(params: &[Params], num: &Numerics, precision: Precision) -> Vec<Summary> {
    run_batch_at(params, num, precision, SimdLevel::configured())
}

/// [`run_batch`] with the SIMD level given (`level` must be supported).
pub fn run_batch_at(
    params: &[Params],
    num: &Numerics,
    precision: Precision,
    level: SimdLevel,
) -> Vec<Summary> {
    if precision == Precision::F32x8 && params.iter().all(vectorisable) {
        // Group by class so that few vectors evaluate terms most lanes skip,
        // then put the results back in the caller's order.
        let order = kernel_class_order(params);
        let sorted: Vec<Summary> = order
            .par_chunks(lane_batch(params.len(), level.lanes()))
            .flat_map_iter(|chunk| {
                let sims: Vec<SimParams<f64>> = chunk
                    .iter()
                    .map(|&i| SimParams::new(&params[i], num.steps))
                    .collect();
                integrate_lanes(level, &sims, num)
            })
            .collect();
        let mut out = vec![Summary::diverged(); params.len()];
        for (k, &i) in order.iter().enumerate() {
            out[i] = sorted[k];
        }
        return out;
    }
    params
        .par_iter()
        .map(|p| run_one(p, num, precision))
        .collect()
}
