//! The GPU's auto steps (issue 20 item 4, BENCHMARKS.md §9 "GPU: warm
//! rungs and per-invocation steps") on whatever adapter wgpu finds.
//!
//! ```text
//! cargo run --release --example gpu_rungs -- [--sims 4096] [--auto 1024] [--repeat 3]
//! ```
//!
//! 1. The divergence cost of mixed step counts: `sims` stop-hinge wings for
//!    a few fixed cycles all at 96 steps, against the same wings half at 64
//!    and half at 128 (the same total steps) in one dispatch (sorted by
//!    kernel class and steps, as the runner does), and in two dispatches
//!    (one per count). Steps per second of each.
//! 2. `steps: "auto"` on `auto` random wings (linear and stop hinges):
//!    every rung from rest (main's behaviour before the warm starts) against
//!    every rung after the first warm-started from the state the previous
//!    one ended in; wall time, RK4 steps integrated, steps per second, and
//!    how many cells chose the same count.
//!
//! Best of `repeat` for each, one after the other in one process. Prints
//! one JSON object.

use std::time::Instant;

use flapscape::backend::{Backend, Outcome, Start};
use flapscape::compare::random_params;
use flapscape::gpu::{GpuBackend, GpuContext, GpuOptions};
use flapscape::params::{HingeKind, Numerics, Params, Steps, Transient};
use flapscape::summary::Status;
use serde_json::json;

fn arg(name: &str, default: usize) -> usize {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .map_or(default, |v| v.parse().expect("a count"))
}

/// Best wall time (s) of `repeat` runs of `f`, and its last result.
fn best<T>(repeat: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut out = None;
    let mut t = f64::INFINITY;
    for _ in 0..repeat {
        let t0 = Instant::now();
        out = Some(f());
        t = t.min(t0.elapsed().as_secs_f64());
    }
    (t, out.expect("repeat ≥ 1"))
}

/// RK4 steps the outcomes integrated (cycles × the count each ran at; a
/// diverged summary keeps its cycles).
fn steps_of(out: &[Outcome], steps: &[u32]) -> f64 {
    out.iter()
        .zip(steps)
        .map(|(o, &n)| o.summary.cycles * n as f64)
        .sum()
}

fn mixed_rungs(g: &mut GpuBackend, n: usize, repeat: usize) -> serde_json::Value {
    let params: Vec<Params> = random_params(n, 96)
        .into_iter()
        .map(|p| Params {
            hinge: HingeKind::Stop,
            ..p
        })
        .collect();
    let num = Numerics {
        transient: Transient::Fixed(8),
        average: 4,
        periodic_tol: 1e9,
        ..Numerics::default()
    };
    let run = |g: &mut GpuBackend, ps: &[Params], steps: &[u32]| {
        g.run_steps_from(ps, &[], steps, &num).expect("gpu run")
    };
    let all96 = vec![96; n];
    let half: Vec<u32> = (0..n).map(|i| if i % 2 == 0 { 64 } else { 128 }).collect();
    run(g, &params, &all96); // buffers allocated, pipeline warm
    let (t96, o96) = best(repeat, || run(g, &params, &all96));
    let (t_one, o_one) = best(repeat, || run(g, &params, &half));
    let (lo, hi): (Vec<Params>, Vec<Params>) = (
        params.iter().step_by(2).copied().collect(),
        params.iter().skip(1).step_by(2).copied().collect(),
    );
    let (t_two, s_two) = best(repeat, || {
        let a = run(g, &lo, &vec![64; lo.len()]);
        let b = run(g, &hi, &vec![128; hi.len()]);
        steps_of(&a, &vec![64; lo.len()]) + steps_of(&b, &vec![128; hi.len()])
    });
    let row =
        |t: f64, steps: f64| json!({"wall_s": t, "rk4_steps": steps, "steps_per_s": steps / t});
    json!({
        "simulations": n,
        "all_96": row(t96, steps_of(&o96, &all96)),
        "half_64_half_128_one_dispatch": row(t_one, steps_of(&o_one, &half)),
        "half_64_half_128_two_dispatches": row(t_two, s_two),
    })
}

/// Auto steps over `g`, rungs warm-started (`warm`) or each from rest.
fn auto(g: &mut GpuBackend, params: &[Params], num: &Numerics, warm: bool) -> (Vec<Outcome>, f64) {
    let mut steps = 0.0;
    let out = flapscape::steps::run_auto(params, &[], num, |ps, ys: &[Start], counts, n| {
        let init = if warm { ys } else { &[] };
        let o = g.run_steps_from(ps, init, counts, n)?;
        steps += steps_of(&o, counts);
        Ok::<_, flapscape::backend::EngineError>(o)
    })
    .expect("auto");
    (out, steps)
}

fn auto_rungs(g: &mut GpuBackend, n: usize, repeat: usize) -> serde_json::Value {
    let params: Vec<Params> = random_params(n, 2026)
        .into_iter()
        .enumerate()
        .map(|(i, p)| Params {
            hinge: if i % 2 == 0 {
                HingeKind::Linear
            } else {
                HingeKind::Stop
            },
            ..p
        })
        .collect();
    let num = Numerics {
        steps: Steps::Auto,
        ..Numerics::default()
    };
    let (t_rest, (rest, s_rest)) = best(repeat, || auto(g, &params, &num, false));
    let (t_warm, (warm, s_warm)) = best(repeat, || auto(g, &params, &num, true));
    let ok = |o: &[Outcome]| o.iter().filter(|o| o.summary.status == Status::Ok).count();
    let same = rest
        .iter()
        .zip(&warm)
        .filter(|(a, b)| a.summary.steps == b.summary.steps)
        .count();
    let row = |t: f64, steps: f64, o: &[Outcome]| {
        json!({"wall_s": t, "rk4_steps": steps, "steps_per_s": steps / t,
               "simulations_per_s": n as f64 / t, "ok": ok(o)})
    };
    json!({
        "simulations": n,
        "from_rest_rungs": row(t_rest, s_rest, &rest),
        "warm_rungs": row(t_warm, s_warm, &warm),
        "same_chosen_steps": same,
    })
}

fn main() {
    let (sims, n_auto, repeat) = (arg("--sims", 4096), arg("--auto", 1024), arg("--repeat", 3));
    let mut g = GpuBackend::new(GpuContext::open(GpuOptions::default()).expect("a GPU adapter"));
    let adapter = g.context().adapter_label();
    let mixed = mixed_rungs(&mut g, sims, repeat);
    let auto = auto_rungs(&mut g, n_auto, repeat);
    let out = json!({"adapter": adapter, "repeat": repeat, "mixed_steps": mixed, "auto": auto});
    println!("{}", serde_json::to_string_pretty(&out).expect("json"));
}
