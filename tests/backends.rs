//! One test body per property, instantiated for every backend by
//! `backend_tests!`: the CPU f64 reference, the scalar f32 twin, the SIMD
//! lanes at each forced level (scalar fallback, SSE, AVX2, AVX-512; a level
//! this CPU lacks is skipped with a "SKIPPED SIMD LEVEL <name>" line, one
//! it has always runs, checked against the CPU's own feature flags, and
//! FLAPSCAPE_REQUIRE_SIMD=avx512,… makes a skip fail) and the GPU (skipped
//! without an adapter unless FLAPSCAPE_REQUIRE_GPU=1).
//!
//! * agreement with the f64 reference and the f32 twin on 4096 random
//!   simulations (`compare::Tolerances::default()`, as `flapscape validate`);
//! * the MODEL.md §9 mean identities (yaw = −2 k_t φ̄ at d = 0; power +
//!   power_aero = 0), tolerance 1e-3 of the field's scale;
//! * κ = 0.5 gives no yaw and τ(1 − κ) = −τ(κ), tolerance 1e-4 of drag_abs·R;
//! * blow-ups and overflowing arithmetic are `diverged` with NaN fields,
//!   never `ok` (issue 10), and do not leak into neighbours;
//! * a warm start that inherits its contraction (`Backend::run_steps_from`,
//!   one rung of `steps: "auto"`) ends its transient at the first boundary.

use std::sync::OnceLock;

use flapscape::backend::{Outcome, Start, INHERITED_MAX};
use flapscape::compare::{random_params, Comparison, Tolerances};
use flapscape::engine::{Backend, CpuBackend, EngineError};
use flapscape::gpu::{GpuBackend, GpuContext, GpuOptions};
use flapscape::params::{HingeKind, Numerics, Params, Steps, Transient};
use flapscape::reference::{run_batch, run_batch_at, run_steps_from, Precision, SimdLevel};
use flapscape::summary::{Status, Summary};

/// The SIMD lanes at one forced level.
struct Simd(SimdLevel);

impl Backend for Simd {
    fn describe(&self) -> String {
        format!("cpu simd {}", self.0.name())
    }
    fn arithmetic(&self) -> &'static str {
        flapscape::arith::arithmetic(Precision::F32Simd, self.0)
    }
    fn run(
        &mut self,
        params: &[Params],
        num: &Numerics,
        _: &mut dyn FnMut(u64),
    ) -> Result<Vec<Summary>, EngineError> {
        Ok(run_batch_at(params, num, Precision::F32Simd, self.0))
    }
    fn run_steps_from(
        &mut self,
        params: &[Params],
        init: &[Start],
        steps: &[u32],
        num: &Numerics,
    ) -> Result<Vec<Outcome>, EngineError> {
        Ok(run_steps_from(
            params,
            init,
            steps,
            num,
            Precision::F32Simd,
            self.0,
        ))
    }
}

/// What this CPU reports for a level's features, read here and not through
/// `SimdLevel::supported`, so that a detection bug there cannot turn a level
/// the CPU has into a silent skip.
fn cpu_has(level: SimdLevel) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        let avx2 = is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma");
        match level {
            SimdLevel::Scalar => true,
            SimdLevel::Sse => is_x86_feature_detected!("sse2"),
            SimdLevel::Avx2 => avx2,
            SimdLevel::Avx512 => {
                avx2 && is_x86_feature_detected!("avx512f")
                    && is_x86_feature_detected!("avx512vl")
                    && is_x86_feature_detected!("avx512dq")
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        level == SimdLevel::Scalar
    }
}

/// The SIMD lanes at `level`, or a visible skip naming the level when this
/// CPU lacks it. Every level the CPU has must run: a level the CPU reports
/// but the library calls unsupported fails, and so does a level named in
/// `FLAPSCAPE_REQUIRE_SIMD` (comma-separated) that cannot run here.
fn simd(level: SimdLevel) -> Option<Box<dyn Backend>> {
    let required = std::env::var("FLAPSCAPE_REQUIRE_SIMD").unwrap_or_default();
    let required = required.split(',').any(|l| l.trim() == level.name());
    assert_eq!(
        level.supported(),
        cpu_has(level),
        "SimdLevel::{level:?}.supported() disagrees with the CPU's feature flags"
    );
    if level.supported() {
        Some(Box::new(Simd(level)))
    } else {
        assert!(
            !required,
            "FLAPSCAPE_REQUIRE_SIMD names {} but this CPU lacks it",
            level.name()
        );
        eprintln!(
            "SKIPPED SIMD LEVEL {}: this CPU lacks it (its tests did not run here; FLAPSCAPE_REQUIRE_SIMD={} makes that a failure)",
            level.name(),
            level.name()
        );
        None
    }
}

fn cpu(precision: Precision) -> Option<Box<dyn Backend>> {
    Some(Box::new(CpuBackend { precision }))
}

fn gpu() -> Option<Box<dyn Backend>> {
    match GpuContext::open(GpuOptions::default()) {
        Ok(ctx) => Some(Box::new(GpuBackend::new(ctx))),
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

/// The table's numerics at MODEL.md §6's fixed 256 steps per cycle: the
/// kernels compared at one step count (`steps: auto` is checked against
/// long runs below and in tests/steps.rs).
fn fixed_256() -> Numerics {
    Numerics {
        steps: Steps::Fixed(256),
        ..Numerics::default()
    }
}

fn run(b: &mut dyn Backend, params: &[Params], num: &Numerics) -> Vec<Summary> {
    b.run(params, num, &mut |_| {}).expect("backend run")
}

/// The random set and its f64 reference and f32 twin, computed once.
fn random_set() -> &'static (Vec<Params>, Vec<Summary>, Vec<Summary>) {
    static SET: OnceLock<(Vec<Params>, Vec<Summary>, Vec<Summary>)> = OnceLock::new();
    SET.get_or_init(|| {
        let num = fixed_256();
        let params = random_params(4096, 20);
        let reference = run_batch(&params, &num, Precision::F64);
        let twin = run_batch(&params, &num, Precision::F32);
        (params, reference, twin)
    })
}

fn matches_reference(mut b: Box<dyn Backend>, name: &str) {
    let num = fixed_256();
    let (params, reference, twin) = random_set();
    let out = run(b.as_mut(), params, &num);
    let tol = Tolerances::default();
    let c32 = Comparison::new(params, &out, twin, num.periodic_tol);
    let c64 = Comparison::new(params, &out, reference, num.periodic_tol);
    let mut failures = tol.check(&format!("{name} vs f32"), &c32, params.len(), true);
    failures.extend(tol.check(&format!("{name} vs f64"), &c64, params.len(), false));
    assert!(failures.is_empty(), "{failures:#?}");
    // Most of the domain reaches a periodic state; the comparison is not vacuous.
    assert!(c64.both_ok > params.len() / 2, "{} ok", c64.both_ok);
}

/// MODEL.md §9 over the random set's runs that are periodic well below the
/// threshold (periodicity ≤ 1e-3/3). Both identities hold for the discrete
/// scheme up to the drift left in the averaged cycles (≈ periodicity) plus
/// O(1/N⁴) and round-off; tolerance 1e-3 of the field's scale.
fn mean_identities(mut b: Box<dyn Backend>, name: &str) {
    let num = fixed_256();
    let params = random_params(1024, 21);
    let out = run(b.as_mut(), &params, &num);
    let (mut energy, mut yaw, mut checked) = ((0.0f64, 0), (0.0f64, 0), 0);
    for (i, (p, s)) in params.iter().zip(&out).enumerate() {
        if s.status != Status::Ok || s.periodicity > num.periodic_tol / 3.0 {
            continue;
        }
        let e = (s.power + s.power_aero).abs() / s.power.abs();
        if e > energy.0 {
            energy = (e, i);
        }
        if p.root_offset == 0.0 {
            let e = (s.yaw + 2.0 * p.kt * s.phi_mean).abs() / (s.drag_abs * p.span);
            if e > yaw.0 {
                yaw = (e, i);
            }
        }
        checked += 1;
    }
    eprintln!(
        "{name}: over {checked} runs: energy residual {energy:?}, yaw + 2 kt phi_mean {yaw:?}"
    );
    assert!(checked > 500, "{name}: only {checked} periodic runs");
    assert!(
        energy.0 < 1e-3,
        "{name}: energy balance {energy:?} {:?}",
        params[energy.1]
    );
    assert!(
        yaw.0 < 1e-3,
        "{name}: yaw = -2 kt phi_mean {yaw:?} {:?}",
        params[yaw.1]
    );
}

/// κ = 0.5 gives no yaw, and τ(1 − κ) = −τ(κ) (the right wing is the left
/// one's mirror), relative to drag_abs·R. Round-off over 4096 steps
/// measured ≈ 1e-6 in f32; tolerance 1e-4.
fn yaw_antisymmetric(mut b: Box<dyn Backend>, name: &str) {
    let num = fixed_256();
    let mut params = Vec::new();
    for hinge in HingeKind::ALL {
        for &freq in &[0.08, 0.12, 0.2] {
            // κN is never a half-integer at N = 256, so n₁(1 − κ) = N − n₁(κ).
            for &kappa in &[0.5, 0.3, 0.7, 0.42, 0.58] {
                params.push(Params {
                    hinge,
                    freq,
                    kappa,
                    ..Params::default()
                });
            }
        }
    }
    let out = run(b.as_mut(), &params, &num);
    for (k, s) in params.chunks(5).zip(out.chunks(5)) {
        let scale = |s: &Summary| s.drag_abs * k[0].span;
        for x in s {
            assert_eq!(x.status, Status::Ok, "{name}: {:?}", k[0]);
        }
        let e0 = s[0].yaw.abs() / scale(&s[0]);
        assert!(e0 < 1e-4, "{name}: yaw at kappa 0.5: {e0:.3e} ({:?})", k[0]);
        for (a, c) in [(1, 2), (3, 4)] {
            let e = (s[a].yaw + s[c].yaw).abs() / scale(&s[a]);
            assert!(e < 1e-4, "{name}: yaw(k) + yaw(1-k): {e:.3e} ({:?})", k[a]);
            assert!(
                s[a].yaw.abs() / scale(&s[a]) > 1e-3,
                "yaw is not trivially 0"
            );
        }
    }
}

/// Blow-ups (no damping under a huge torque; a pitch inertia so small that
/// explicit RK4 is unstable at N = 256) and overflowing summaries (no drive:
/// L/D = 0/0; f = 10³⁰⁸ kHz: a zero step and an infinite 1/T) are
/// `diverged` with NaN fields; a 10³⁹ mm root offset (yaw overflows f32
/// while the state is fine) is never `ok` with a non-finite field; a
/// well-behaved neighbour stays ok.
fn reports_divergence(mut b: Box<dyn Backend>, name: &str) {
    let num = fixed_256();
    let d = Params::default();
    let params = [
        Params {
            crd: 0.0,
            mmax: 1e5,
            ..d
        },
        Params {
            inertia_pitch: 1e-6,
            inertia_cross: 0.0,
            ..d
        },
        Params { mmax: 0.0, ..d },
        Params { freq: 1e308, ..d },
        Params {
            root_offset: 1e39,
            ..d
        },
        d,
    ];
    let out = run(b.as_mut(), &params, &num);
    for (i, s) in out.iter().enumerate().take(5) {
        let finite = Summary::FIELDS
            .iter()
            .filter(|f| (f.get)(s).is_finite())
            .count();
        if i < 4 {
            assert_eq!(s.status, Status::Diverged, "{name}, simulation {i}: {s:?}");
        }
        match s.status {
            // 1e39 mm overflows f32 (yaw is ±inf), not f64 (yaw is finite).
            // Every field NaN but the cycle count, period 0 and the
            // step count it ran at.
            Status::Diverged => {
                assert_eq!(finite, 3, "{name}: NaN fields of {i}: {s:?}");
                assert_eq!(s.period, 0.0);
                assert_eq!(s.steps, num.steps.most() as f64, "{s:?}");
                assert!(
                    s.cycles >= 1.0 && s.cycles <= num.max_cycles() as f64,
                    "{s:?}"
                );
            }
            _ => assert_eq!(finite, Summary::FIELDS.len(), "{name}: {i} is {s:?}"),
        }
    }
    assert_eq!(
        out[5].status,
        Status::Ok,
        "{name}: a diverged neighbour leaks"
    );
}

/// A warm start that inherits its previous run's contraction (q ≤
/// `INHERITED_MAX`, `Outcome::start`) may end its transient at the first
/// boundary: continued from the orbit at 128 steps at 192 (a rung of
/// `steps: "auto"`), at least 90 % of such wings average after 1 cycle,
/// where a bare start needs 2 unless its D₁ is at round-off (in f32 most
/// bare starts end at once too: the two orbits are within the 64 ulp the
/// test accepts; in f64 none does), and their results are within both
/// bars of the bare start's, their bars finite (the tail of the means
/// taken at the window's first cycle). A slower q is not inherited.
fn inherited_contraction(mut b: Box<dyn Backend>, name: &str) {
    let num = Numerics::default();
    let params = random_params(96, 5);
    let n = params.len();
    let mut at = |init: &[Start], steps: u32| {
        b.run_steps_from(&params, init, &vec![steps; n], &num)
            .unwrap_or_else(|e| panic!("{name}: {e:#}"))
    };
    let rest = at(&[], 128);
    let inherited: Vec<Start> = rest.iter().map(Outcome::start).collect();
    let bare: Vec<Start> = rest.iter().map(|o| o.state.into()).collect();
    let (warm, cold) = (at(&inherited, 192), at(&bare, 192));
    let once = 1.0 + num.average as f64;
    let (mut eligible, mut at_once, mut bare_at_once) = (0, 0, 0);
    for (i, r) in rest.iter().enumerate() {
        let q = r.contraction;
        assert!((0.0..1.0).contains(&q), "{name} {i}: q {q}");
        let s = &r.summary;
        if s.status != Status::Ok || s.period != 1.0 || q == 0.0 || q > INHERITED_MAX {
            assert_eq!(inherited[i].contraction, 0.0, "{name} {i}: q {q} inherited");
            continue;
        }
        assert_eq!(inherited[i].contraction, q, "{name} {i}");
        eligible += 1;
        let (w, c) = (&warm[i].summary, &cold[i].summary);
        assert_eq!(w.status, Status::Ok, "{name} {i}");
        assert!(
            w.cycles <= c.cycles,
            "{name} {i}: {} > {}",
            w.cycles,
            c.cycles
        );
        at_once += (w.cycles == once) as usize;
        bare_at_once += (c.cycles == once) as usize;
        for (x, ex, y, ey, field) in [
            (w.lift, w.lift_err, c.lift, c.lift_err, "lift"),
            (
                w.drag_abs,
                w.drag_abs_err,
                c.drag_abs,
                c.drag_abs_err,
                "drag_abs",
            ),
            (w.yaw, w.yaw_err, c.yaw, c.yaw_err, "yaw"),
            (w.phi_pp, w.phi_pp_err, c.phi_pp, c.phi_pp_err, "phi_pp"),
        ] {
            assert!(ex.is_finite() && ex > 0.0, "{name} {i}: {field}_err {ex}");
            assert!(
                (x - y).abs() <= ex + ey,
                "{name} {i}: {field} {x} ± {ex} vs bare {y} ± {ey}"
            );
        }
    }
    assert!(eligible >= 40, "{name}: {eligible} eligible of {n}");
    assert!(
        at_once * 10 >= eligible * 9,
        "{name}: {at_once} of {eligible} at once"
    );
    assert!(
        bare_at_once < at_once,
        "{name}: {bare_at_once} bare of {eligible} at once"
    );
    if name == "cpu_f64" {
        assert_eq!(bare_at_once, 0, "{name}: bare starts at once");
    }
}

/// A long fixed-transient f64 run (1000 cycles, then 12 = lcm(1…4)
/// averaged) at 2048 steps per cycle: the independent truth for the
/// settling tests, whose default (auto) steps must land within their
/// bars (settling and integration) of it.
fn long_run(p: &Params) -> Summary {
    let num = Numerics {
        steps: Steps::Fixed(2048),
        transient: Transient::Fixed(1000),
        average: 12,
        ..Numerics::default()
    };
    run_batch(&[*p], &num, Precision::F64)[0]
}

/// A soft linear hinge at 240 Hz drifts for over a hundred cycles: fixed
/// 12 + 4 calls it not_periodic (a grey cell, 4 % of yaw off), the auto
/// transient runs until it has settled and lands within its error bar of
/// the long run, a bar below 1e-3·drag_abs·R.
fn slow_transient(mut b: Box<dyn Backend>, name: &str) {
    let p = Params {
        hinge: HingeKind::Linear,
        freq: 0.240,
        k0: 0.45,
        kappa: 0.45,
        ..Params::default()
    };
    let truth = long_run(&p);
    assert_eq!(truth.status, Status::Ok, "{truth:?}");
    let scale = truth.drag_abs * p.span;
    let s = run(b.as_mut(), &[p], &Numerics::default())[0];
    assert_eq!(s.status, Status::Ok, "{name}: {s:?}");
    assert_eq!(s.period, 1.0, "{name}");
    assert!(s.cycles > 60.0, "{name}: settled after {} cycles", s.cycles);
    let off = (s.yaw - truth.yaw).abs();
    assert!(
        off <= s.yaw_err,
        "{name}: yaw {} ± {} vs {}",
        s.yaw,
        s.yaw_err,
        truth.yaw
    );
    assert!(s.yaw_err < 1e-3 * scale, "{name}: {s:?}");
    assert!((s.lift - truth.lift).abs() <= s.lift_err, "{name}: {s:?}");
    let fixed = Numerics {
        transient: Transient::Fixed(12),
        ..Numerics::default()
    };
    let f = run(b.as_mut(), &[p], &fixed)[0];
    assert_eq!(f.status, Status::NotPeriodic, "{name}: fixed 12 + 4 {f:?}");
    assert!((f.yaw - truth.yaw).abs() > 1e-2 * scale, "{name}: {f:?}");
}

/// A soft stop hinge at 120 Hz (k₀ = 0.3 µN·m/rad, ψ₀ = 81.3°, κ = 0.55,
/// a design-map cell) responds at twice the drive period: checked
/// independently on the f64 state after 1000, 1001 and 1002 cycles (one
/// cycle apart 0.09 rad, two cycles apart round-off). Every backend
/// reports period 2, ok, with the long run's mean within its error bar.
fn period_two(mut b: Box<dyn Backend>, name: &str) {
    let p = Params {
        hinge: HingeKind::Stop,
        freq: 0.120,
        kappa: 0.55,
        k0: 0.3,
        stop: (20.0f64 + 46.0 * 100.0 / 75.0).to_radians(),
        ..Params::default()
    };
    let state = |n: u32| {
        let num = Numerics {
            transient: Transient::Fixed(n),
            average: 2,
            ..Numerics::default()
        };
        flapscape::reference::simulate::<f64>(&p, &num).state
    };
    let inv_omega = 1.0 / (2.0 * std::f64::consts::PI * p.freq);
    let (a, b1, b2) = (state(1000), state(1001), state(1002));
    let d1 = flapscape::reference::settle::distance(&a, &b1, inv_omega);
    let d2 = flapscape::reference::settle::distance(&a, &b2, inv_omega);
    assert!(d1 > 0.05 && d2 < 1e-12, "period 2: d1 {d1:e}, d2 {d2:e}");
    let truth = long_run(&p);
    let s = run(b.as_mut(), &[p], &Numerics::default())[0];
    assert_eq!((s.status, s.period), (Status::Ok, 2.0), "{name}: {s:?}");
    assert!(
        (s.yaw - truth.yaw).abs() <= s.yaw_err,
        "{name}: yaw {} ± {} vs {}",
        s.yaw,
        s.yaw_err,
        truth.yaw
    );
    assert!(s.yaw_err < 1e-3 * truth.drag_abs * p.span, "{name}: {s:?}");
}

macro_rules! backend_tests {
    ($($module:ident => $make:expr;)*) => {$(
        mod $module {
            use super::*;

            fn backend() -> Option<Box<dyn Backend>> {
                $make
            }

            #[test]
            fn matches_reference_on_random_simulations() {
                if let Some(b) = backend() {
                    super::matches_reference(b, stringify!($module));
                }
            }

            #[test]
            fn satisfies_mean_identities() {
                if let Some(b) = backend() {
                    super::mean_identities(b, stringify!($module));
                }
            }

            #[test]
            fn yaw_is_antisymmetric_in_kappa() {
                if let Some(b) = backend() {
                    super::yaw_antisymmetric(b, stringify!($module));
                }
            }

            #[test]
            fn inherited_contraction_ends_a_warm_transient_at_once() {
                if let Some(b) = backend() {
                    super::inherited_contraction(b, stringify!($module));
                }
            }

            #[test]
            fn slow_transient_settles_to_the_long_run() {
                if let Some(b) = backend() {
                    super::slow_transient(b, stringify!($module));
                }
            }

            #[test]
            fn period_two_response_is_reported() {
                if let Some(b) = backend() {
                    super::period_two(b, stringify!($module));
                }
            }

            #[test]
            fn reports_divergence() {
                if let Some(b) = backend() {
                    super::reports_divergence(b, stringify!($module));
                }
            }
        }
    )*};
}

backend_tests! {
    cpu_f64 => cpu(Precision::F64);
    cpu_f32 => cpu(Precision::F32);
    simd_scalar => simd(SimdLevel::Scalar);
    simd_sse => simd(SimdLevel::Sse);
    simd_avx2 => simd(SimdLevel::Avx2);
    simd_avx512 => simd(SimdLevel::Avx512);
    gpu => gpu();
}

/// Levels of one rounding family give the same bits: scalar and SSE (no
/// fused multiply-add), AVX2 and AVX-512 (fused) — lane width changes
/// nothing, and with the auto transient neither does which lane a
/// simulation is refilled into. 203 random simulations, mixed hinge kinds
/// and a partial vector, fixed and auto transients.
#[test]
fn simd_levels_of_one_family_agree_bit_for_bit() {
    let fixed = Numerics {
        steps: flapscape::params::Steps::Fixed(64),
        transient: Transient::Fixed(3),
        average: 2,
        ..Numerics::default()
    };
    let auto = Numerics {
        steps: flapscape::params::Steps::Fixed(64),
        ..Numerics::default()
    };
    for num in [fixed, auto] {
        simd_levels_agree(&num);
    }
}

fn simd_levels_agree(num: &Numerics) {
    let params = random_params(203, 5);
    let at = |l: SimdLevel| run_batch_at(&params, num, Precision::F32Simd, l);
    let same = |a: &[Summary], b: &[Summary], what: &str| {
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert_eq!(x.status, y.status, "{what}: status of {i}");
            for f in Summary::FIELDS {
                let (u, v) = ((f.get)(x), (f.get)(y));
                assert_eq!(u.to_bits(), v.to_bits(), "{what}: {} of {i}", f.name);
            }
        }
    };
    same(&at(SimdLevel::Scalar), &at(SimdLevel::Sse), "scalar vs sse");
    if SimdLevel::Avx512.supported() {
        same(
            &at(SimdLevel::Avx2),
            &at(SimdLevel::Avx512),
            "avx2 vs avx512",
        );
    } else {
        assert!(!cpu_has(SimdLevel::Avx512));
        eprintln!("SKIPPED SIMD LEVEL avx512: avx2 vs avx512 not compared, this CPU lacks avx512");
    }
}
