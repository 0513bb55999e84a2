//! The GPU backend's plumbing (chunks, dispatches, sizes, refusals) on
//! whatever adapter wgpu finds (Mesa lavapipe in CI). With no adapter every
//! test prints why and passes, unless FLAPSCAPE_REQUIRE_GPU=1, when it fails.
//! The accuracy and §9 tests run on every backend, the GPU included, in
//! `tests/backends.rs`.
//!
//! Tolerances are `compare::Tolerances::default()`, the ones `flapscape
//! validate` enforces; the identities of MODEL.md §9 get their own, stated
//! at each test.

use flapscape::compare::{random_params, Comparison, Tolerances};
use flapscape::engine::{open_backend, Backend, BackendChoice};
use flapscape::gpu::{GpuBackend, GpuContext, GpuOptions};
use flapscape::params::{Numerics, Params, Transient};
use flapscape::reference::{run_batch, Precision};
use flapscape::summary::Summary;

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
