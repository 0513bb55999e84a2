//! Auto steps per cycle against `--steps 256` (issue 20, BENCHMARKS.md §8).
//!
//! ```text
//! cargo run --release --example steps -- [--stride 997] [--random 1000] [--step-tol 1e-5] [--time-only]
//! ```
//!
//! On every `stride`-th simulation of `reproduce`'s design map (stop hinges
//! 60–300 Hz × k₀ 0.3–10 × ψ₀ 20–120° × κ {0.45, 0.5, 0.55}, plus the
//! linear hinge) and on `random` wings of `validate`'s domain (all hinge
//! kinds): the default path (CPU f32 SIMD) timed with `steps: auto` and
//! with `--steps 256` in the same process, one after the other (best of
//! three each), the distribution of chosen step counts, and accuracy of
//! f64 auto and f32-SIMD auto against f64 at 4096 steps with the same
//! (auto) settling: ok cells off by more than their own error bar (the
//! reference's bar added). With accuracy (not `--time-only`), also fixed
//! counts 128…1024 timed beside auto, each with its ok cells off by more
//! than `step_tol` of scale beyond the reference's bar (`equal_accuracy`:
//! the fixed count as accurate as auto, BENCHMARKS.md §9). Prints one JSON
//! object.

use std::collections::BTreeMap;
use std::time::Instant;

use flapscape::compare::{error_scale, random_params};
use flapscape::params::{Numerics, Params, Steps};
use flapscape::reference::{run_batch, Precision};
use flapscape::steps::{estimated_fields, DECIDING};
use flapscape::summary::{Status, Summary};
use flapscape::sweep::{grid::Grid, spec};
use serde_json::{json, Value};

fn map_params(stride: usize) -> Vec<Params> {
    let stop = r#"{"freq": {"linspace": [60, 300, 61]}, "k0": {"logspace": [0.3, 10, 72]},
        "stop": {"linspace": [20, 120, 76]}, "kappa": [0.45, 0.5, 0.55], "hinge": "stop"}"#;
    let linear = r#"{"freq": {"linspace": [60, 300, 61]}, "k0": {"logspace": [0.3, 10, 72]},
        "kappa": [0.45, 0.5, 0.55], "hinge": "linear"}"#;
    let mut out = Vec::new();
    for text in [stop, linear] {
        let g = Grid::new(&spec::parse(text).expect("the map's spec parses"));
        out.extend(g.params_range(0, g.len()).into_iter().step_by(stride));
    }
    out
}

fn with_steps(steps: Steps, step_tol: f64) -> Numerics {
    Numerics {
        steps,
        step_tol,
        ..Numerics::default()
    }
}

/// Best of three wall times of the default path.
fn timed(params: &[Params], num: &Numerics) -> (f64, Vec<Summary>) {
    let mut best = f64::INFINITY;
    let mut out = Vec::new();
    for _ in 0..3 {
        let t = Instant::now();
        out = run_batch(params, num, Precision::F32Simd);
        best = best.min(t.elapsed().as_secs_f64());
    }
    (best, out)
}

fn accuracy(params: &[Params], s: &[Summary], r: &[Summary]) -> Value {
    let (mut ok, mut outside, mut worst) = (0, 0, 0.0f64);
    let mut worst_field = "";
    for ((p, a), r) in params.iter().zip(s).zip(r) {
        if a.status != Status::Ok || r.status != Status::Ok || a.period != r.period {
            continue;
        }
        ok += 1;
        let mut out = false;
        for (name, bar) in estimated_fields() {
            let (f, e) = (Summary::field(name).unwrap(), Summary::field(bar).unwrap());
            let off = ((f.get)(a) - (f.get)(r)).abs();
            if off > (e.get)(a) + (e.get)(r) {
                out = true;
            }
            let scaled = off / error_scale(name, r, p.span);
            if scaled > worst {
                worst = scaled;
                worst_field = name;
            }
        }
        outside += out as usize;
    }
    json!({"ok_both": ok, "outside_own_bar": outside, "worst_scaled": worst, "worst_field": worst_field})
}

/// Ok cells (in both) with a deciding field off the reference by more than
/// `step_tol` of its scale beyond the reference's own (settling) bar: the
/// accuracy `step_tol` asks for, judged alike at a fixed count and auto.
fn beyond_tol(params: &[Params], s: &[Summary], r: &[Summary], tol: f64) -> usize {
    params
        .iter()
        .zip(s)
        .zip(r)
        .filter(|((_, a), r)| {
            a.status == Status::Ok && r.status == Status::Ok && a.period == r.period
        })
        .filter(|((p, a), r)| {
            estimated_fields()
                .filter(|(name, _)| DECIDING.contains(name))
                .any(|(name, bar)| {
                    let (f, e) = (Summary::field(name).unwrap(), Summary::field(bar).unwrap());
                    let off = ((f.get)(a) - (f.get)(r)).abs();
                    off > tol * error_scale(name, r, p.span) + (e.get)(r)
                })
        })
        .count()
}

fn distribution(s: &[Summary]) -> BTreeMap<u32, usize> {
    let mut d = BTreeMap::new();
    for x in s {
        *d.entry(x.steps as u32).or_insert(0) += 1;
    }
    d
}

fn counts(s: &[Summary]) -> Value {
    let c = |st: Status| s.iter().filter(|x| x.status == st).count();
    json!({"ok": c(Status::Ok), "not_periodic": c(Status::NotPeriodic), "diverged": c(Status::Diverged)})
}

fn case(name: &str, params: &[Params], tol: f64, accuracy_too: bool) -> Value {
    let (t_auto, auto) = timed(params, &with_steps(Steps::Auto, tol));
    let (t_256, fixed) = timed(params, &with_steps(Steps::Fixed(256), tol));
    if !accuracy_too {
        return json!({
            "case": name, "simulations": params.len(), "step_tol": tol,
            "wall_s": {"auto": t_auto, "fixed_256": t_256, "ratio": t_auto / t_256},
            "chosen_steps_f32_simd": distribution(&auto),
            "status": {"auto": counts(&auto), "fixed_256": counts(&fixed)},
        });
    }
    let reference = run_batch(params, &with_steps(Steps::Fixed(4096), tol), Precision::F64);
    let auto64 = run_batch(params, &with_steps(Steps::Auto, tol), Precision::F64);
    // Fixed counts against auto at the accuracy step_tol asks for: the
    // wall time of each and its cells beyond step_tol of the reference.
    let mut at_fixed = vec![json!({
        "steps": "auto", "wall_s": t_auto, "beyond_step_tol": beyond_tol(params, &auto, &reference, tol),
        "beyond_step_tol_f64": beyond_tol(params, &auto64, &reference, tol),
    })];
    for n in [128, 192, 256, 384, 512, 768, 1024] {
        let (t, s) = if n == 256 {
            (t_256, fixed.clone())
        } else {
            timed(params, &with_steps(Steps::Fixed(n), tol))
        };
        at_fixed.push(json!({
            "steps": n, "wall_s": t, "wall_over_auto": t / t_auto,
            "beyond_step_tol": beyond_tol(params, &s, &reference, tol),
        }));
    }
    json!({
        "case": name, "simulations": params.len(), "step_tol": tol,
        "wall_s": {"auto": t_auto, "fixed_256": t_256, "ratio": t_auto / t_256},
        "chosen_steps_f32_simd": distribution(&auto),
        "chosen_steps_f64": distribution(&auto64),
        "status": {"auto": counts(&auto), "fixed_256": counts(&fixed), "ref_4096_f64": counts(&reference)},
        "equal_accuracy": at_fixed,
        "against_4096_f64": {
            "auto_f64": accuracy(params, &auto64, &reference),
            "auto_f32_simd": accuracy(params, &auto, &reference),
            "fixed_256_f32_simd": accuracy(params, &fixed, &reference),
        },
    })
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |flag: &str, default: f64| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .map_or(default, |v| v.parse().expect("a number"))
    };
    let map = map_params(arg("--stride", 997.0) as usize);
    let random = random_params(arg("--random", 1000.0) as usize, 7);
    let tol = arg("--step-tol", 1e-5);
    let accuracy_too = !args.iter().any(|a| a == "--time-only");
    let out = json!({
        "design_map": case("design map, every stride-th", &map, tol, accuracy_too),
        "random_domain": case("validate's random domain", &random, tol, accuracy_too),
    });
    println!("{}", serde_json::to_string_pretty(&out).expect("json"));
}
