//! The GPU backend's plumbing (chunks, dispatches, sizes, refusals) on
//! whatever adapter wgpu finds (Mesa lavapipe in CI). With no adapter every
//! test prints why and passes, unless FLAPSCAPE_REQUIRE_GPU=1, when it fails.
//! The accuracy and §9 tests run on every backend, the GPU included, in
//! `tests/backends.rs`.
//!
//! Tolerances are `compare::Tolerances::default()`, the ones `flapscape
//! validate` enforces; the identities of MODEL.md §9 get their own, stated
//! at each test.

mod common;

use flapscape::backend::{Outcome, Start};
use flapscape::branches::{branches, BRANCH_VARS};
use flapscape::compare::{random_params, Comparison, Tolerances};
use flapscape::engine::{open_backend, Backend, BackendChoice, CpuBackend};
use flapscape::gpu::{GpuBackend, GpuContext, GpuOptions};
use flapscape::model::dynamics::State;
use flapscape::params::{HingeKind, Numerics, Params, Steps, Transient};
use flapscape::reference::{run_batch, run_batch_from, Precision, SimdLevel};
use flapscape::steps::LADDER;
use flapscape::summary::{Status, Summary};
use ndarray::IxDyn;

/// A GPU backend, or `None` (after saying so) when this machine has no
/// adapter and FLAPSCAPE_REQUIRE_GPU is not 1.
fn gpu(options: GpuOptions) -> Option<GpuBackend> {
    match GpuContext::open(options) {
        Ok(ctx) => Some(GpuBackend::new(ctx)),
        Err(e) if e.is_no_adapter() => {
            if std::env::var("FLAPSCAPE_REQUIRE_GPU").as_deref() == Ok("1") {
                panic!("FLAPSCAPE_REQUIRE_GPU=1 but wgpu found no adapter");
            }
            eprintln!("skipping: no GPU adapter (set FLAPSCAPE_REQUIRE_GPU=1 to make this fail)");
            None
        }
        Err(e) => panic!("opening the GPU: {e:?}"),
    }
}

macro_rules! gpu_or_skip {
    ($opts:expr) => {
        match gpu($opts) {
            Some(g) => g,
            None => return,
        }
    };
    () => {
        gpu_or_skip!(GpuOptions::default())
    };
}

/// Short runs for tests about plumbing, not accuracy. Four cycles are far
/// from periodic, so the threshold is lifted: every finite run is `ok` and
/// enters the field comparison.
fn plumbing() -> Numerics {
    Numerics {
        steps: flapscape::params::Steps::Fixed(32),
        transient: Transient::Fixed(2),
        average: 2,
        periodic_tol: 1e9,
        ..Numerics::default()
    }
}

/// `n` well-behaved wings (default hinge, f 50–350 Hz, κ 0.3–0.7), each
/// different, for plumbing tests: a short transient on these amplifies
/// round-off far less than on the random domain's flipping wings.
fn smooth_params(n: usize) -> Vec<Params> {
    (0..n)
        .map(|i| {
            let t = i as f64 / n.max(2) as f64;
            Params {
                freq: 0.05 + 0.3 * t,
                kappa: 0.3 + 0.4 * ((i * 7919) % 1000) as f64 / 1000.0,
                ..Params::default()
            }
        })
        .collect()
}

fn run(b: &mut dyn Backend, params: &[Params], num: &Numerics) -> Vec<Summary> {
    b.run(params, num, &mut |_| {}).expect("backend run")
}

/// Bitwise equality of two batches (NaN equal to NaN).
fn assert_identical(a: &[Summary], b: &[Summary], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert_eq!(x.status, y.status, "{what}: status of simulation {i}");
        for f in Summary::FIELDS {
            let (u, v) = ((f.get)(x), (f.get)(y));
            assert!(
                u.to_bits() == v.to_bits(),
                "{what}: {} of simulation {i}: {u} vs {v}",
                f.name
            );
        }
    }
}

/// Sizes that are not a multiple of the workgroup size (and the smallest
/// one) are all computed, and match the f32 twin.
#[test]
fn gpu_handles_ragged_sizes() {
    let num = plumbing();
    for wg in [64, 48] {
        let mut g = gpu_or_skip!(GpuOptions {
            workgroup_size: Some(wg),
            ..GpuOptions::default()
        });
        for n in [1, 1000] {
            let params = smooth_params(n);
            let out = run(&mut g, &params, &num);
            let twin = run_batch(&params, &num, Precision::F32);
            let c = Comparison::new(&params, &out, &twin, num.periodic_tol);
            let failures = Tolerances::default().check("gpu vs f32", &c, n, true);
            assert!(failures.is_empty(), "wg {wg}, n {n}: {failures:#?}");
            assert!(
                c.mismatches.is_empty(),
                "wg {wg}, n {n}: {:?}",
                c.mismatches
            );
        }
    }
}

/// A batch larger than the chunk runs as several chunks on the same buffers
/// and gives bit-for-bit what one chunk gives; progress is monotone and ends
/// at the batch size.
#[test]
fn gpu_chunks_give_identical_results() {
    let num = plumbing();
    let params = random_params(1000, 40);
    let mut small = gpu_or_skip!(GpuOptions {
        max_chunk: 256,
        ..GpuOptions::default()
    });
    assert_eq!(small.context().max_chunk(), 256);
    let mut seen = Vec::new();
    let chunked = small
        .run(&params, &num, &mut |k| seen.push(k))
        .expect("chunked run");
    assert!(seen.windows(2).all(|w| w[0] <= w[1]), "{seen:?}");
    assert_eq!(seen.last(), Some(&1000));
    assert!(seen.len() >= 4, "one report per chunk at least: {seen:?}");
    // The same context again (buffers reused), then a one-chunk context.
    let again = run(&mut small, &params, &num);
    assert_identical(&chunked, &again, "rerun on reused buffers");
    let mut big = gpu_or_skip!();
    let whole = run(&mut big, &params, &num);
    assert_identical(&chunked, &whole, "4 chunks vs 1");
}

/// More workgroups than one dispatch dimension holds (65,535 is the usual
/// limit): the kernel's 2-D index covers every simulation exactly once. A
/// workgroup size of 1 gets there with a small batch.
#[test]
fn gpu_two_dimensional_dispatch() {
    let num = Numerics {
        steps: flapscape::params::Steps::Fixed(8),
        transient: Transient::Fixed(0),
        average: 2,
        periodic_tol: 1e9,
        ..Numerics::default()
    };
    let mut narrow = gpu_or_skip!(GpuOptions {
        workgroup_size: Some(1),
        max_chunk: 1 << 20,
        ..GpuOptions::default()
    });
    let per_dim = narrow
        .context()
        .limits()
        .max_compute_workgroups_per_dimension as usize;
    let n = (per_dim + 1000).min(narrow.context().max_chunk() as usize);
    assert!(
        n > per_dim,
        "chunk {n} too small to need a second dimension"
    );
    let params = smooth_params(n);
    let a = run(&mut narrow, &params, &num);
    let mut wide = gpu_or_skip!();
    let b = run(&mut wide, &params, &num);
    assert_identical(&a, &b, "workgroup 1 (2-D dispatch) vs 64");
}

/// The state survives between dispatches: one cycle per dispatch and every
/// cycle in one dispatch give bit-for-bit the same summaries.
#[test]
fn gpu_dispatch_splitting_is_exact() {
    let num = Numerics {
        steps: flapscape::params::Steps::Fixed(32),
        transient: Transient::Fixed(3),
        average: 3,
        ..Numerics::default()
    };
    let params = random_params(300, 50);
    let mut one = gpu_or_skip!(GpuOptions {
        steps_per_dispatch: 1,
        ..GpuOptions::default()
    });
    let mut all = gpu_or_skip!(GpuOptions {
        steps_per_dispatch: 1 << 20,
        ..GpuOptions::default()
    });
    let a = run(&mut one, &params, &num);
    let b = run(&mut all, &params, &num);
    assert_identical(&a, &b, "1 cycle per dispatch vs all in one");
}

/// `--backend gpu` opens this adapter and agrees with `--backend cpu`.
#[test]
fn open_backend_gpu_runs() {
    if gpu(GpuOptions::default()).is_none() {
        return;
    }
    let mut g = open_backend(BackendChoice::Gpu, Precision::F64).expect("gpu backend");
    assert!(g.describe().starts_with("gpu: "), "{}", g.describe());
    let mut c = open_backend(BackendChoice::Cpu, Precision::F32).expect("cpu backend");
    let params = smooth_params(64);
    let num = plumbing();
    let (x, y) = (
        run(g.as_mut(), &params, &num),
        run(c.as_mut(), &params, &num),
    );
    let cmp = Comparison::new(&params, &x, &y, num.periodic_tol);
    assert!(Tolerances::default()
        .check("gpu vs cpu", &cmp, params.len(), true)
        .is_empty());
}

/// FNV-1a over the status and the bits of the summary fields main had
/// when the pins below were taken (by name, so fields added later do not
/// change it).
fn fingerprint(s: &Summary) -> u64 {
    const PINNED_FIELDS: [&str; 14] = [
        "lift",
        "drag_abs",
        "lift_to_drag",
        "yaw",
        "phi_pp",
        "phi_mean",
        "psi_max",
        "psi_abs_mean",
        "power",
        "periodicity",
        "lift_err",
        "yaw_err",
        "cycles",
        "period",
    ];
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: u64| {
        for b in x.to_le_bytes() {
            h = (h ^ b as u64).wrapping_mul(0x100_0000_01b3);
        }
    };
    eat(s.status as u64);
    for name in PINNED_FIELDS {
        let f = Summary::field(name).expect("a summary field");
        eat((f.get)(s).to_bits());
    }
    h
}

/// The pinned batch: 12 random wings of both hinge kinds at `--steps 256`
/// with the default (auto) transient.
fn pinned_batch() -> (Vec<Params>, Numerics) {
    let mut params = random_params(12, 2020);
    for (i, p) in params.iter_mut().enumerate() {
        p.hinge = if i % 2 == 0 {
            flapscape::params::HingeKind::Linear
        } else {
            flapscape::params::HingeKind::Stop
        };
    }
    let num = Numerics {
        steps: flapscape::params::Steps::Fixed(256),
        ..Numerics::default()
    };
    (params, num)
}

/// Fixed step counts give the bits they gave before the per-invocation
/// step count and the warm starts (issue 20 item 4): main's (2e281e3)
/// summaries of [`pinned_batch`] on lavapipe, fingerprinted. Pinned on
/// llvmpipe only (another adapter's built-ins round differently); a
/// deliberate change of the kernel's arithmetic re-pins them (the failure
/// prints the new values).
#[test]
fn gpu_fixed_steps_keep_mains_bits() {
    const PINS: [u64; 12] = [
        10364734755209290875,
        15496039869299494293,
        7827705035702212529,
        10173041369732644714,
        11760201597037659054,
        1266775273412885523,
        6646340329755821367,
        11650056124064238057,
        15143646767127852538,
        15527593899016493593,
        8634131626574028103,
        17783825871317488017,
    ];
    let mut g = gpu_or_skip!();
    let (params, num) = pinned_batch();
    let out = run(&mut g, &params, &num);
    let got: Vec<u64> = out.iter().map(fingerprint).collect();
    if !g.context().adapter_info().name.contains("llvmpipe") {
        eprintln!("not llvmpipe: the pins are not checked");
        return;
    }
    assert_eq!(
        got,
        PINS,
        "fingerprints (statuses {:?})",
        out.iter().map(|s| s.status).collect::<Vec<_>>()
    );
}

/// Random wings of the documented domain with a linear or a stop hinge
/// (alternating), for the warm-start and auto tests.
fn both_hinges(n: usize, seed: u64) -> Vec<Params> {
    let mut params = random_params(n, seed);
    for (i, p) in params.iter_mut().enumerate() {
        p.hinge = if i % 2 == 0 {
            HingeKind::Linear
        } else {
            HingeKind::Stop
        };
    }
    params
}

fn fixed(n: u32) -> Numerics {
    Numerics {
        steps: Steps::Fixed(n),
        ..Numerics::default()
    }
}

/// The f32 twin (scalar, all cores) from `init`, with outcomes.
fn twin_from(params: &[Params], init: &[State<f64>], num: &Numerics) -> Vec<Outcome> {
    run_batch_from(params, init, num, Precision::F32, SimdLevel::Scalar)
}

/// A GPU warm start from given cycle-start states is the f32 twin's warm
/// start: the states of a settled 64-step run, then 96 steps from them on
/// both. Summaries within the GPU-vs-twin tolerances, end states close,
/// and the warm start is taken (it settles in far fewer cycles than the
/// same wings from rest).
#[test]
fn gpu_warm_start_matches_the_f32_twin() {
    let mut g = gpu_or_skip!();
    let all = both_hinges(400, 77);
    let coarse = twin_from(&all, &[], &fixed(64));
    let (params, init): (Vec<Params>, Vec<State<f64>>) = all
        .iter()
        .zip(&coarse)
        .filter(|(_, o)| o.summary.status == Status::Ok)
        .map(|(p, o)| (*p, o.state))
        .unzip();
    assert!(params.len() > 300, "only {} ok at 64 steps", params.len());
    let num = fixed(96);
    let gpu = g.run_from(&params, &init, &num).expect("gpu warm start");
    let twin = twin_from(&params, &init, &num);
    let summaries = |o: &[Outcome]| o.iter().map(|o| o.summary).collect::<Vec<_>>();
    let (gs, ts) = (summaries(&gpu), summaries(&twin));
    let c = Comparison::new(&params, &gs, &ts, num.periodic_tol);
    let failures = Tolerances::default().check("gpu warm vs f32 warm", &c, params.len(), true);
    assert!(failures.is_empty(), "{failures:#?}");
    assert!(c.both_ok > params.len() * 3 / 4, "{} both ok", c.both_ok);
    // End states: those of the same cycle count agree to f32 round-off
    // grown over a few cycles (rad, rad/ms scaled by 1/ω as in settling).
    let mut close = 0;
    let mut same = 0;
    for ((p, a), b) in params.iter().zip(&gpu).zip(&twin) {
        if a.summary.status != Status::Ok || a.summary.cycles != b.summary.cycles {
            continue;
        }
        same += 1;
        let w = 2.0 * std::f64::consts::PI * p.freq;
        let d = (0..4)
            .map(|k| (a.state[k] - b.state[k]).abs() / if k < 2 { 1.0 } else { w })
            .fold(0.0, f64::max);
        close += (d < 1e-3) as usize;
    }
    assert!(
        same > params.len() / 2 && close >= same * 99 / 100,
        "{close} of {same} end states close"
    );
    // The warm start is the one taken: from rest the same wings need their
    // whole transient again.
    let rest = run(&mut g, &params, &num);
    let cycles = |s: &[Summary]| s.iter().map(|s| s.cycles).sum::<f64>();
    assert!(
        cycles(&gs) < 0.6 * cycles(&rest),
        "warm {} cycles, from rest {}",
        cycles(&gs),
        cycles(&rest)
    );
}

/// One dispatch mixing step counts gives every simulation the bits it
/// gets in a dispatch of its count alone (from rest and warm-started), its
/// own `steps`, and the caller's order back.
#[test]
fn gpu_mixed_step_counts_equal_each_count_alone() {
    let mut g = gpu_or_skip!(GpuOptions {
        // Several dispatches per simulation, so the chunk's largest count
        // sets the cycles per dispatch.
        steps_per_dispatch: 300,
        ..GpuOptions::default()
    });
    let num = Numerics {
        transient: Transient::Fixed(3),
        average: 2,
        periodic_tol: 1e9,
        ..Numerics::default()
    };
    let params = both_hinges(240, 5);
    let counts = [48, 128, 64, 96];
    let steps: Vec<u32> = (0..params.len()).map(|i| counts[(i * 7) % 4]).collect();
    let starts = g
        .run_steps_from(&params, &[], &vec![32; params.len()], &num)
        .expect("start states");
    let warm: Vec<Start> = starts
        .iter()
        .map(|o| {
            if o.state.iter().all(|x| x.is_finite()) {
                o.start()
            } else {
                [0.0; 4].into()
            }
        })
        .collect();
    for init in [Vec::new(), warm] {
        let mixed = g
            .run_steps_from(&params, &init, &steps, &num)
            .expect("mixed");
        for &n in &counts {
            let idx: Vec<usize> = (0..params.len()).filter(|&i| steps[i] == n).collect();
            let ps: Vec<Params> = idx.iter().map(|&i| params[i]).collect();
            let ys: Vec<Start> = idx.iter().filter_map(|&i| init.get(i)).copied().collect();
            let alone = g
                .run_steps_from(&ps, &ys, &vec![n; ps.len()], &num)
                .expect("alone");
            let pick = |o: &[Outcome]| o.iter().map(|o| o.summary).collect::<Vec<_>>();
            let of_mixed: Vec<Outcome> = idx.iter().map(|&i| mixed[i]).collect();
            let what = format!("{n} steps, warm {}", !init.is_empty());
            assert_identical(&pick(&of_mixed), &pick(&alone), &what);
            for (a, b) in of_mixed.iter().zip(&alone) {
                if a.summary.status != Status::Diverged {
                    assert_eq!(a.summary.steps, n as f64, "{what}");
                }
                let bits = |s: &[f64; 4]| s.map(f64::to_bits);
                assert_eq!(bits(&a.state), bits(&b.state), "{what}: end state");
                assert_eq!(bits(&a.half), bits(&b.half), "{what}: half state");
            }
        }
    }
    // A count out of range is refused, naming steps.
    let bad = g.run_steps_from(&params[..2], &[], &[64, 4], &num);
    assert!(
        matches!(&bad, Err(e) if e.is_input() && format!("{e:#}").contains("steps")),
        "{bad:?}"
    );
    let bad = g.run_steps_from(&params[..2], &[], &[64], &num);
    assert!(matches!(&bad, Err(e) if e.is_input()), "{bad:?}");
}

/// `steps: "auto"` on the GPU (warm rungs) agrees with the f32 twin's
/// auto on random linear and stop wings: the same statuses but for
/// borderline cells, the same chosen steps on most cells, every field
/// within the GPU-vs-twin tolerances (a rung apart the fields differ by
/// the integration error, within step_tol of their scale).
#[test]
fn gpu_auto_agrees_with_f32_auto() {
    let mut g = gpu_or_skip!();
    let params = both_hinges(256, 404);
    let num = Numerics {
        steps: Steps::Auto,
        ..Numerics::default()
    };
    let gpu = run(&mut g, &params, &num);
    let twin = run_batch(&params, &num, Precision::F32);
    let c = Comparison::new(&params, &gpu, &twin, num.periodic_tol);
    // A cell whose first rung (32 steps from rest) has a long chaotic
    // transient ends it where round-off takes it, and the rungs after
    // start from there: measured 1 of these 256 (a wing flipping to ψ =
    // 2.4 rad, 177 cycles to a period-2 orbit, then not periodic at 64
    // steps from the GPU's end state and period 4 from the twin's; from
    // the same state the two agree, `gpu_warm_start_matches_the_f32_twin`).
    let mut tol = Tolerances {
        clear_mismatch_fraction: 0.01,
        ..Tolerances::default()
    };
    for (name, t) in tol.twin.iter_mut() {
        if *name == "steps" {
            *t = f64::INFINITY; // counted below
        }
    }
    let failures = tol.check("gpu auto vs f32 auto", &c, params.len(), true);
    assert!(failures.is_empty(), "{failures:#?}");
    let both: Vec<(&Summary, &Summary)> = gpu
        .iter()
        .zip(&twin)
        .filter(|(a, b)| a.status == Status::Ok && b.status == Status::Ok)
        .collect();
    let same = both.iter().filter(|(a, b)| a.steps == b.steps).count();
    let rung = |s: &Summary| LADDER.iter().position(|&n| n as f64 == s.steps);
    assert!(
        both.iter().all(|(a, _)| rung(a).is_some()),
        "steps off the ladder"
    );
    // More than a rung apart (the two sides' estimates predicted different
    // jumps, or one diverged at the first rung and reran at 256): rare.
    let far: Vec<(f64, f64)> = both
        .iter()
        .filter(|(a, b)| rung(a).unwrap().abs_diff(rung(b).unwrap()) > 1)
        .map(|(a, b)| (a.steps, b.steps))
        .collect();
    eprintln!(
        "{} both ok, {same} same steps, far apart {far:?}",
        both.len()
    );
    assert!(both.len() > params.len() * 3 / 4, "{} both ok", both.len());
    assert!(
        same >= both.len() * 9 / 10,
        "same steps on {same} of {}",
        both.len()
    );
    assert!(far.len() * 50 <= both.len(), "far apart: {far:?}");
    assert!(
        both.iter().any(|(a, _)| a.steps > 48.0),
        "no simulation climbed"
    );
}

/// `GpuBackend::run_from` on a `reduce --branches` case: the issue's
/// yawing wing (stop 116°, k₀ 0.3, 204 Hz) at κ = 0.5 from rest, then
/// κ = 0.45, 0.5, 0.55 from its settled state and from the mirror of its
/// half-phase state. From the mirror the wing settles on the mirror orbit
/// (yaw −4.7601 µN·m at κ = 0.5, the long f64 run's +4.7601 negated), and
/// the branch authorities agree with the f32 twin's.
#[test]
fn gpu_run_from_follows_both_branches() {
    let g = gpu_or_skip!();
    let mut g: Box<dyn Backend> = Box::new(g);
    let num = Numerics::default();
    let wing = common::yawing_wing;
    let trim = g.run_from(&[wing(0.5)], &[], &num).expect("trim point")[0];
    assert_eq!(trim.summary.status, Status::Ok);
    assert!(
        (trim.summary.yaw - 4.7601).abs() < 1e-3,
        "{}",
        trim.summary.yaw
    );
    let mirror = trim.half.map(|x| -x);
    let kappas = [0.45, 0.5, 0.55];
    let params: Vec<Params> = kappas.iter().chain(&kappas).map(|&k| wing(k)).collect();
    let init: Vec<State<f64>> = [trim.state; 3].into_iter().chain([mirror; 3]).collect();
    let gpu = g.run_from(&params, &init, &num).expect("branches");
    let twin = twin_from(&params, &init, &num);
    for (i, (a, b)) in gpu.iter().zip(&twin).enumerate() {
        let (a, b) = (&a.summary, &b.summary);
        assert_eq!((a.status, b.status), (Status::Ok, Status::Ok), "run {i}");
        let scale = b.drag_abs * params[i].span;
        assert!(
            (a.yaw - b.yaw).abs() < 1e-4 * scale,
            "run {i}: {} vs {}",
            a.yaw,
            b.yaw
        );
    }
    assert!(
        (gpu[1].summary.yaw - 4.7601).abs() < 1e-3,
        "{}",
        gpu[1].summary.yaw
    );
    assert!(
        (gpu[4].summary.yaw + 4.7601).abs() < 1e-3,
        "{}",
        gpu[4].summary.yaw
    );
    // Through `branches` (what `reduce --branches` runs) on a small sweep.
    // At a fixed count: the two sides' `steps: auto` bars carry Richardson
    // differences of f32 runs, which differ more than the 50 % allowed here.
    let text = r#"{"hinge": "stop", "stop": [40, 116], "k0": 0.3, "freq": 204, "kappa": [0.45, 0.5, 0.55], "steps": 256}"#;
    let sp = flapscape::sweep::spec::parse(text).unwrap();
    let mut cpu = CpuBackend {
        precision: Precision::F32,
    };
    let (ds, _) = flapscape::reproduce::in_memory::run_spec(&sp, &mut cpu, &mut |_, _| {}).unwrap();
    let mut on_gpu = flapscape::reduce::reduce(&ds, None).unwrap();
    let mut on_cpu = on_gpu.clone();
    let b = branches(&ds, &mut on_gpu, g.as_mut()).expect("branches on the gpu");
    assert_eq!((b.cells, b.both), (1, 1));
    branches(&ds, &mut on_cpu, &mut cpu).unwrap();
    // The authorities agree to a tenth of their error bars (f32 round-off
    // through the κ rule's 1/h), the bars within 50 %, the trim yaws to
    // the GPU-vs-twin tolerance (1e-4).
    let v = |r: &flapscape::reduce::Reduced, name: &str| r.dataset.vars[name].data[IxDyn(&[1])];
    for (name, _, _) in BRANCH_VARS {
        let (x, y) = (v(&on_gpu, name), v(&on_cpu, name));
        let tol = if name.ends_with("_authority") {
            let bar = format!("{name}_err");
            0.1 * (v(&on_gpu, &bar) + v(&on_cpu, &bar))
        } else if name.ends_with("_err") {
            0.5 * y.abs()
        } else {
            1e-4 * y.abs()
        };
        assert!(
            x.is_finite() && (x - y).abs() <= tol,
            "{name}: gpu {x}, f32 twin {y} (tolerance {tol:e})"
        );
    }
}
