//! Issue 24: symmetry-broken orbits. The `asymmetry` measure
//! (`settle::asymmetry`) on a forced system with a closed-form pitchfork,
//! on the issue's yawing wing against a long f64 run, and the κ rule's
//! mirror-branch check on a small real sweep.

mod common;

use common::yawing_wing;
use flapscape::branches::{branches, BRANCH_VARS};
use flapscape::engine::CpuBackend;
use flapscape::operating_point::{operating_point, Criterion};
use flapscape::params::{Numerics, Params, Transient};
use flapscape::reduce::{reduce, SYMMETRY_BROKEN};
use flapscape::reference::rk4::simulate;
use flapscape::reference::settle::{asymmetry, SYMMETRY_FACTOR};
use flapscape::reference::Precision;
use flapscape::reproduce::in_memory::run_spec;
use flapscape::summary::Status;
use flapscape::sweep::spec;
use ndarray::IxDyn;

/// A forced pair with the drive's half-period symmetry and a pitchfork of
/// its periodic orbit at a closed-form parameter:
///
///   ẋ = −x + cos t,   ż = (μ − x²)·z − z³,   T = 2π.
///
/// (x, z, t) → (−x, −z, t + π) maps solutions to solutions, like the
/// wing's (y, t) → (−y, t + T/2) at κ = 0.5. x settles on
/// (cos t + sin t)/2, whose square has mean 1/4, so the symmetric orbit
/// z ≡ 0 has the Floquet exponent μ − 1/4 exactly: stable below μ* = 1/4,
/// and above it a pair of mirror orbits z ≷ 0 (z² ≈ μ − 1/4 near μ*).
/// Returns `asymmetry` of the settled cycle-start state, from z(0) = 0.1.
fn forced_pair_asymmetry(mu: f64) -> f64 {
    let f = |t: f64, y: [f64; 2]| [-y[0] + t.cos(), (mu - y[0] * y[0]) * y[1] - y[1].powi(3)];
    let n = 400;
    let h = 2.0 * std::f64::consts::PI / n as f64;
    let mut y = [0.0, 0.1];
    let (mut y0, mut y_half) = (y, y);
    for _cycle in 0..3000 {
        y0 = y;
        for j in 0..n {
            if j == n / 2 {
                y_half = y;
            }
            let t = j as f64 * h;
            let k1 = f(t, y);
            let k2 = f(
                t + h / 2.0,
                [y[0] + h / 2.0 * k1[0], y[1] + h / 2.0 * k1[1]],
            );
            let k3 = f(
                t + h / 2.0,
                [y[0] + h / 2.0 * k2[0], y[1] + h / 2.0 * k2[1]],
            );
            let k4 = f(t + h, [y[0] + h * k3[0], y[1] + h * k3[1]]);
            for c in 0..2 {
                y[c] += h / 6.0 * (k1[c] + 2.0 * (k2[c] + k3[c]) + k4[c]);
            }
        }
    }
    // The same measure the kernels use (rates slot unused: first order).
    asymmetry(
        &[y0[0], y0[1], 0.0, 0.0],
        &[y_half[0], y_half[1], 0.0, 0.0],
        1.0,
    )
}

#[test]
fn forced_pitchfork_switches_asymmetry_on_at_the_closed_form_threshold() {
    // Below μ* the symmetric orbit attracts: asymmetry at round-off (x's
    // own half-period symmetry is exact; z decays like e^{(μ − 1/4)t}).
    for mu in [0.1, 0.24] {
        let a = forced_pair_asymmetry(mu);
        assert!(a < 1e-9, "μ = {mu}: asymmetry {a:e} below μ* = 1/4");
    }
    // Above it the orbit is one of the mirror pair: |z(0) + z(π)| ≈ 2|z|
    // with z² ≈ μ − 1/4, so the asymmetry grows like √(μ − μ*).
    let (a1, a2) = (forced_pair_asymmetry(0.26), forced_pair_asymmetry(0.29));
    assert!(a1 > 0.1 && a2 > a1, "asymmetry {a1} at 0.26, {a2} at 0.29");
    let ratio = a2 / a1;
    assert!(
        (ratio - 2.0).abs() < 0.2,
        "√((0.29 − 1/4)/(0.26 − 1/4)) = 2, got {ratio}"
    );
}

#[test]
fn yawing_design_is_symmetry_broken_and_matches_a_long_run() {
    let num = Numerics::default();
    let s = simulate::<f64>(&yawing_wing(0.5), &num).summary;
    assert_eq!(s.status, Status::Ok);
    // Independent truth: 1500 fixed transient cycles from rest (the same
    // branch: the same start) in f64; and the issue's numpy RK4, +4.7601.
    let long = Numerics {
        transient: Transient::Fixed(1500),
        ..num
    };
    let l = simulate::<f64>(&yawing_wing(0.5), &long).summary;
    assert!(
        (s.yaw - l.yaw).abs() <= s.yaw_err.max(1e-9),
        "auto {} ± {:e} against the long run {}",
        s.yaw,
        s.yaw_err,
        l.yaw
    );
    assert!((l.yaw - 4.7601).abs() < 5e-4, "long-run yaw {}", l.yaw);
    assert!(
        s.asymmetry > SYMMETRY_FACTOR * num.settle_tol && s.asymmetry > 1e-2,
        "asymmetry {}",
        s.asymmetry
    );
    assert!(s.symmetry_broken(0.5, num.settle_tol));
    assert!((s.asymmetry - l.asymmetry).abs() < 1e-3);
    // The f32 twin settles on the same orbit and flags it too.
    let t = simulate::<f32>(&yawing_wing(0.5), &num).summary;
    assert!(
        t.symmetry_broken(0.5, num.settle_tol),
        "f32: {}",
        t.asymmetry
    );
    // A symmetric wing at κ = 0.5: asymmetry within settling, not flagged.
    let d = simulate::<f64>(&Params::default(), &num).summary;
    assert!(d.asymmetry <= 2.0 * num.settle_tol, "{}", d.asymmetry);
    assert!(!d.symmetry_broken(0.5, num.settle_tol));
    // Away from κ = 0.5 the measure is defined and finite, never flagged.
    let k = simulate::<f64>(
        &Params {
            kappa: 0.4,
            ..Params::default()
        },
        &num,
    )
    .summary;
    assert!(k.asymmetry.is_finite() && k.asymmetry > d.asymmetry);
    assert!(!k.symmetry_broken(0.4, num.settle_tol));
}

#[test]
fn reduction_flags_mirror_branches_never_ok() {
    // ψ₀ = 116° at 204 Hz is the issue's yawing design, 40° a symmetric one (60° is broken too: yaw(0.5) = −0.98 µN·m).
    let text = r#"{"hinge": "stop", "stop": [40, 116], "k0": 0.3, "freq": 204,
                   "kappa": [0.45, 0.5, 0.55]}"#;
    let sp = spec::parse(text).unwrap();
    let mut cpu = CpuBackend {
        precision: Precision::F64,
    };
    let (ds, _) = run_spec(&sp, &mut cpu, &mut |_, _| {}).unwrap();
    let r = reduce(&ds, None).unwrap();
    let st = |i: usize| r.dataset.status[IxDyn(&[i])];
    let v = |n: &str, i: usize| r.dataset.vars[n].data[IxDyn(&[i])];
    assert_eq!(st(0), 0, "40° is symmetric");
    assert_eq!(st(1), SYMMETRY_BROKEN, "116° is on a mirror branch");
    assert!(v("authority", 1).is_nan() && v("lift_to_drag", 1).is_nan());
    assert!(
        (v("trim_yaw", 1) - 4.7601).abs() < 1e-3,
        "{}",
        v("trim_yaw", 1)
    );
    assert!(v("trim_yaw", 0) < 1e-4, "within its error bar of 0");
    assert_eq!((r.counts.ok, r.counts.symmetry_broken), (1, 1));
    // The ok cell is unchanged: the plain central difference.
    let yaw = |i: usize, k: usize| ds.vars["yaw"].data[IxDyn(&[i, k])];
    let want = (yaw(0, 2) - yaw(0, 0)) / 0.1;
    let kappa_axis = ds.dim_index("kappa").unwrap();
    assert_eq!(kappa_axis, 1, "axes in file order: stop, kappa");
    assert!(
        (v("authority", 0) - want).abs() <= 1e-12 * want.abs(),
        "{} {want}",
        v("authority", 0)
    );
}

#[test]
fn operating_point_never_reports_authority_on_a_mirror_branch() {
    let text = r#"{"hinge": "stop", "stop": 116, "k0": 0.3, "freq": {"linspace": [150, 250, 11]},
                   "kappa": [0.45, 0.5, 0.55]}"#;
    let sp = spec::parse(text).unwrap();
    let mut cpu = CpuBackend {
        precision: Precision::F64,
    };
    let (ds, _) = run_spec(&sp, &mut cpu, &mut |_, _| {}).unwrap();
    let per_freq = reduce(&ds, None).unwrap().dataset;
    let broken: Vec<bool> = (0..11)
        .map(|f| per_freq.status[IxDyn(&[f])] == SYMMETRY_BROKEN)
        .collect();
    assert!(broken[5], "200 Hz is on the mirror branch too: {broken:?}");
    let op = operating_point(&ds, None, Criterion::MaxLiftToDrag).unwrap();
    let s = op.status[IxDyn(&[])];
    let f = op.vars["freq"].data[IxDyn(&[])];
    let at = (0..11).find(|&i| (150.0 + 10.0 * i as f64 - f).abs() < 1e-9);
    if at.is_some_and(|i| broken[i]) {
        assert_eq!(s, SYMMETRY_BROKEN, "operating point {f} Hz is broken");
        assert!(op.vars["authority"].data[IxDyn(&[])].is_nan());
        assert_eq!(flapscape::operating_point::counts(&op).symmetry_broken, 1);
    }
    assert!(
        s != 0 || at.is_some_and(|i| !broken[i]),
        "status {s} at {f} Hz"
    );
}

#[test]
fn simulate_says_symmetry_broken_orbit() {
    let run = |stop: &str| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_flapscape"))
            .args(["simulate", "--backend", "cpu", "--precision", "f64"])
            .args([
                "--hinge", "stop", "--stop", stop, "--k0", "0.3", "--freq", "204", "--steps", "256",
            ])
            .output()
            .unwrap();
        assert!(out.status.success());
        String::from_utf8(out.stdout).unwrap()
    };
    let broken = run("116");
    assert!(broken.contains("symmetry-broken orbit"), "{broken}");
    assert!(broken.contains("+4.7602"), "{broken}");
    assert!(!run("40").contains("symmetry-broken"));
}

/// The yawing design's sweep over κ (stop 40°: a symmetric wing beside it).
fn yawing_sweep(kappa: &str) -> (flapscape::dataset::Dataset, flapscape::reduce::Reduced) {
    let text = format!(
        r#"{{"hinge": "stop", "stop": [40, 116], "k0": 0.3, "freq": 204, "kappa": {kappa}}}"#
    );
    let sp = spec::parse(&text).unwrap();
    let mut cpu = CpuBackend {
        precision: Precision::F64,
    };
    let (ds, _) = run_spec(&sp, &mut cpu, &mut |_, _| {}).unwrap();
    let r = reduce(&ds, None).unwrap();
    (ds, r)
}

#[test]
fn branch_authorities_are_finite_and_mirror_consistent() {
    let (ds, mut r) = yawing_sweep("[0.45, 0.5, 0.55]");
    let mut cpu = CpuBackend {
        precision: Precision::F64,
    };
    let b = branches(&ds, &mut r, &mut cpu).unwrap();
    assert_eq!((b.cells, b.both, b.simulations), (1, 1, 1 + 6));
    let v = |n: &str, i: usize| r.dataset.vars[n].data[IxDyn(&[i])];
    // The symmetric cell has no branches: NaN there.
    for (name, _, _) in BRANCH_VARS {
        assert!(v(name, 0).is_nan(), "{name} of the symmetric cell");
    }
    let (a, ae) = (v("branch_authority", 1), v("branch_authority_err", 1));
    let (m, me) = (v("mirror_authority", 1), v("mirror_authority_err", 1));
    eprintln!(
        "branch {a} ± {ae}, mirror {m} ± {me}, yaw {} / {}",
        v("branch_yaw", 1),
        v("mirror_yaw", 1)
    );
    assert!(a.is_finite() && m.is_finite() && ae.is_finite() && me.is_finite());
    // Mirror consistency: −M_κ(t + κT) = M₁₋κ(t) maps one branch onto the
    // other with κ → 1 − κ and yaw → −yaw, so the slopes are equal (runs
    // from different states) and the trim yaws opposite.
    assert!(
        (a - m).abs() <= 3.0 * (ae + me) + 1e-6 * a.abs(),
        "{a} vs {m}"
    );
    let (y, ym) = (v("branch_yaw", 1), v("mirror_yaw", 1));
    assert!((y - 4.7601).abs() < 1e-3, "trim yaw {y}");
    assert!((y + ym).abs() < 1e-3, "mirror trim yaw {ym} against {y}");
    // Not the mixed-branch "authority" of the issue (−85 µN·m): the yaw
    // along one branch moves by far less than its trim over ±h.
    let cross = (ds.vars["yaw"].data[IxDyn(&[1, 2])] - ds.vars["yaw"].data[IxDyn(&[1, 0])]) / 0.1;
    assert!(cross < -50.0, "the sweep's cross-branch difference {cross}");
    assert!(a.abs() * 0.05 < 0.5 * y.abs(), "branch slope {a}");
    // A smooth branch: half the step gives the same slope to first order.
    let (ds2, mut r2) = yawing_sweep("[0.475, 0.5, 0.525]");
    assert_eq!(r2.dataset.status[IxDyn(&[1])], SYMMETRY_BROKEN);
    branches(&ds2, &mut r2, &mut cpu).unwrap();
    let a2 = r2.dataset.vars["branch_authority"].data[IxDyn(&[1])];
    assert!(
        (a2 - a).abs() <= 0.1 * a.abs().max(1.0),
        "h = 0.025: {a2}, h = 0.05: {a}"
    );
}

#[test]
fn branches_on_the_simd_lanes_agree_with_f64() {
    let (ds, mut r) = yawing_sweep("[0.45, 0.5, 0.55]");
    let mut f64_cpu = CpuBackend {
        precision: Precision::F64,
    };
    let mut simd = CpuBackend {
        precision: Precision::F32Simd,
    };
    let mut r32 = r.clone();
    branches(&ds, &mut r, &mut f64_cpu).unwrap();
    branches(&ds, &mut r32, &mut simd).unwrap();
    for name in [
        "branch_authority",
        "mirror_authority",
        "branch_yaw",
        "mirror_yaw",
    ] {
        let (x, y) = (
            r.dataset.vars[name].data[IxDyn(&[1])],
            r32.dataset.vars[name].data[IxDyn(&[1])],
        );
        assert!(
            (x - y).abs() <= 1e-2 * x.abs().max(1.0),
            "{name}: f64 {x}, f32-simd {y}"
        );
    }
}

#[test]
fn reduce_branches_writes_them_on_the_cpu_and_the_gpu() {
    let dir = tempfile::tempdir().unwrap();
    let spec_path = dir.path().join("spec.json");
    std::fs::write(
        &spec_path,
        r#"{"hinge": "stop", "stop": [40, 116], "k0": 0.3, "freq": 204, "kappa": [0.45, 0.5, 0.55]}"#,
    )
    .unwrap();
    let out = dir.path().join("sweep");
    let bin = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_flapscape"))
            .args(args)
            .output()
            .unwrap()
    };
    let (s, o) = (spec_path.to_str().unwrap(), out.to_str().unwrap());
    let r = bin(&["sweep", s, "--out", o, "--backend", "cpu"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    // GPU (warm starts uploaded): the same cells, where there is an adapter.
    let g = bin(&["reduce", o, "--branches", "--backend", "gpu"]);
    let err = String::from_utf8_lossy(&g.stderr);
    let adapter = flapscape::gpu::GpuContext::open(Default::default()).is_ok();
    let required = std::env::var("FLAPSCAPE_REQUIRE_GPU").as_deref() == Ok("1");
    if adapter || required {
        assert!(g.status.success(), "{err}");
        assert!(err.contains("both branch authorities for 1"), "{err}");
    } else {
        assert!(!g.status.success() && err.contains("adapter"), "{err}");
    }
    let c = bin(&["reduce", o, "--branches"]);
    let err = String::from_utf8_lossy(&c.stderr);
    assert!(c.status.success(), "{err}");
    assert!(
        err.contains("symmetry_broken 1") && err.contains("both branch authorities for 1"),
        "{err}"
    );
    let red = flapscape::store::read(&out, "reduced").unwrap();
    let a = &red.vars["branch_authority"];
    assert_eq!(a.units, "uN m");
    assert!(a.long_name.contains("branch"));
    assert!(a.data[IxDyn(&[1])].is_finite() && a.data[IxDyn(&[0])].is_nan());
    assert!(red.vars["mirror_authority"].data[IxDyn(&[1])].is_finite());
    assert_eq!(red.status[IxDyn(&[1])], SYMMETRY_BROKEN);
}
