//! Many independent simulations on all cores (rayon): the CPU backend.

use rayon::prelude::*;

use super::rk4::{fixed_from, simulate_from, Outcome, Queue, Sims, Start};
use super::simd::{integrate_lanes, LaneWork, SimdLevel};
pub use crate::arith::Precision;
use crate::model::dynamics::State;
use crate::model::sim_params::SimParams;
use crate::params::kernel_class_order;
use crate::params::{Numerics, Params, Steps};
use crate::summary::Summary;

/// One simulation, one at a time: the f64 reference for `F64`, the scalar
/// f32 twin otherwise; steps fixed or auto.
pub fn run_scalar(p: &Params, num: &Numerics, precision: Precision) -> Summary {
    run_scalar_from(p, None, num, precision).summary
}

/// [`run_scalar`] from the cycle-start state `init` (None: from rest).
fn run_scalar_from(
    p: &Params,
    init: Option<State<f64>>,
    num: &Numerics,
    precision: Precision,
) -> Outcome {
    match precision {
        Precision::F64 => simulate_from::<f64>(p, num, init),
        Precision::F32 | Precision::F32Simd => simulate_from::<f32>(p, num, init),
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
    run_batch_from(params, &[], num, precision, level)
        .into_iter()
        .map(|o| o.summary)
        .collect()
}

/// One simulation at the fixed count of `num` from `init` (None: from rest).
fn run_scalar_fixed(
    p: &Params,
    init: Option<Start>,
    num: &Numerics,
    precision: Precision,
) -> Outcome {
    let init: Vec<Start> = init.into_iter().collect();
    match precision {
        Precision::F64 => fixed_from::<f64>(p, &init, num),
        Precision::F32 | Precision::F32Simd => fixed_from::<f32>(p, &init, num),
    }
}

/// [`run_batch_at`] with warm starts: simulation i from the cycle-start
/// state `init[i]` (`init` empty: every one from rest), and each one's
/// [`Outcome`] (summary, final and half-phase states); steps fixed or auto
/// ([`crate::steps::run_auto`] over [`run_steps_from`]).
pub fn run_batch_from(
    params: &[Params],
    init: &[State<f64>],
    num: &Numerics,
    precision: Precision,
    level: SimdLevel,
) -> Vec<Outcome> {
    let out = crate::steps::run_auto(params, init, num, |ps, ys, steps, n| {
        Ok::<_, std::convert::Infallible>(run_steps_from(ps, ys, steps, n, precision, level))
    });
    match out {
        Ok(v) => v,
        Err(e) => match e {},
    }
}

/// Simulation i of `params` at `steps[i]` steps per cycle (the other
/// numerics from `num`), from `init[i]` (empty: from rest), on all cores
/// (`CpuBackend::run_steps_from` after its checks; `init` empty or one per
/// simulation, and one count each).
/// The SIMD path packs simulations in [`kernel_class_order`]: a vector's
/// lanes share one step grid and mostly one branch of the kernel.
pub fn run_steps_from(
    params: &[Params],
    init: &[Start],
    steps: &[u32],
    num: &Numerics,
    precision: Precision,
    level: SimdLevel,
) -> Vec<Outcome> {
    assert!(init.is_empty() || init.len() == params.len());
    assert_eq!(steps.len(), params.len());
    let at = |n: u32| Numerics {
        steps: Steps::Fixed(n),
        ..*num
    };
    if precision != Precision::F32Simd {
        return params
            .par_iter()
            .enumerate()
            .map(|(i, p)| run_scalar_fixed(p, init.get(i).copied(), &at(steps[i]), precision))
            .collect();
    }
    // One queue per step count, in packing order. Every thread runs a lane
    // kernel on each queue in turn, taking simulations until it is empty:
    // the threads leave a step count within one simulation's length of
    // each other, and a vector drains (its lanes idle as they retire) once
    // per step count and thread, not once per chunk.
    let order = kernel_class_order(params, steps);
    let runs: Vec<StepRun> = order
        .chunk_by(|&a, &b| steps[a] == steps[b])
        .map(|run| StepRun::new(run, params, init, steps[run[0]]))
        .collect();
    let ran: Vec<Vec<(usize, Outcome)>> = (0..rayon::current_num_threads())
        .into_par_iter()
        .map(|_| {
            let mut got = Vec::new();
            for run in &runs {
                let work = LaneWork {
                    sims: run,
                    queue: &run.queue,
                    init: &run.warm,
                    num: &at(run.n),
                };
                integrate_lanes(level, &work, &mut |j, o| got.push((run.index[j], o)));
            }
            got
        })
        .collect();
    let mut out = vec![Outcome::none(); params.len()];
    for (i, o) in ran.into_iter().flatten() {
        out[i] = o;
    }
    out
}

/// The simulations of one step count, in packing order, and the queue the
/// threads take them from.
struct StepRun<'a> {
    /// Steps per cycle.
    n: u32,
    params: &'a [Params],
    /// Their indices in the batch.
    index: &'a [usize],
    /// Their starts (empty: from rest).
    warm: Vec<Start>,
    queue: Queue,
}

impl<'a> StepRun<'a> {
    fn new(index: &'a [usize], params: &'a [Params], init: &[Start], n: u32) -> StepRun<'a> {
        StepRun {
            n,
            params,
            index,
            warm: index.iter().filter_map(|&i| init.get(i)).copied().collect(),
            queue: Queue::new(index.len()),
        }
    }
}

impl Sims for StepRun<'_> {
    fn count(&self) -> usize {
        self.index.len()
    }
    fn get(&self, i: usize) -> SimParams<f64> {
        SimParams::new(&self.params[self.index[i]], self.n)
    }
}
