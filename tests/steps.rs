//! Steps per cycle (issue 20): a fixed count gives today's bits, the
//! integration-error estimate of `steps: "auto"` against a known solution
//! and against 4096-step f64 runs, and refusal of bad `step_tol`.

use flapscape::arith::SimdLevel;
use flapscape::compare::{error_scale, random_params};
use flapscape::params::{CopModel, HingeKind, Numerics, Params, Steps};
use flapscape::reference::{run_batch, run_batch_at, simulate, Precision};
use flapscape::steps::{
    estimated_fields, richardson, richardson_from, FIRST, LADDER, LADDER_TOP, MAX_JUMP, PROBE,
};
use flapscape::summary::{Status, Summary};

/// Bits of every summary field (storage order, `steps` not included) of
/// four runs at `--steps 256`, written by main at 920962a (before issue 20)
/// with `flapscape simulate --json --steps 256 --backend cpu` and the
/// flags named (values converted to bits exactly). The two stop-hinge runs
/// are the two-softplus stop's: since the one-exp form (`model::hinge`)
/// their bits are [`ONE_EXP`], which agree with these to round-off
/// (`one_exp_stop_is_the_two_softplus_stop_to_round_off`).
const TODAY: [(&str, [u64; 20]); 4] = [
    (
        "--precision f64",
        [
            0x3fda51a057ebd262,
            0x3fdeeb77d2c03fff,
            0x3feb3d0276fc9de9,
            0xbe8e5a3c3f13ae14,
            0x3ff3e47c6a178cce,
            0xbe52433ba1c28f5c,
            0x3fef1a1a45b8e6cd,
            0x3fe3ddb4d43b67e6,
            0x3fff34abc27227d8,
            0xbfff34aabbb9023e,
            0x3e73395e496f9edc,
            0x3ec8922d08fe2807,
            0x3ea7b9f2e6b91dd1,
            0x3edea79d7a566c21,
            0x3ed0ec39866abd5e,
            0x3ee8143fbc847357,
            0x3eb968e3e9bd51fc,
            0x3f04787366390000,
            0x3ff0000000000000,
            0x4028000000000000,
        ],
    ),
    (
        "--precision f64 --stop 40 --kappa 0.45",
        [
            0x3fd435d95cf05425,
            0x3fe157c3910b4cc8,
            0x3fe2a53eff756f3d,
            0xbfe0f995672c07c0,
            0x3ff20c1e2191b158,
            0x3f7e2d57722eb3af,
            0x3fe8b519fbb36310,
            0x3fd99de93e38676b,
            0x40006b154201c176,
            0xc0006b150a017bfc,
            0x3d98cc72159f3043,
            0x3e82e1d7f1c4957a,
            0x3e5104bc3b36ebfb,
            0x3e929050c1155620,
            0x3ead128972471be5,
            0x3e89010fbc0f5568,
            0x3e294649c3d9763f,
            0x3ed2f93dd08e9284,
            0x3ff0000000000000,
            0x4022000000000000,
        ],
    ),
    (
        "--precision f32 --kappa 0.45",
        [
            0x3fda2d0a40000000,
            0x3fdf0b14e0000000,
            0x3feafb8ea0000000,
            0xbfc39de280000000,
            0x3ff3eb9740000000,
            0x3f616faa80000000,
            0x3fefb49fc0000000,
            0x3fe3feaaa0000000,
            0x3fff9445c0000000,
            0xbfff9444c0000000,
            0x3ea07e3ba0000000,
            0x3ef74eb540000000,
            0x3ef1e4dea0000000,
            0x3f13ca2120000000,
            0x3f33d4e820000000,
            0x3f1066eea0000000,
            0x3ef7faa020000000,
            0x3f13860000000000,
            0x3ff0000000000000,
            0x4028000000000000,
        ],
    ),
    (
        "--precision f32-simd --stop 40 --kappa 0.45 (avx512 here; avx2 gives the same bits)",
        [
            0x3fd435d940000000,
            0x3fe157c300000000,
            0x3fe2a53f80000000,
            0xbfe0f99440000000,
            0x3ff20c1e00000000,
            0x3f7e2d7340000000,
            0x3fe8b51a00000000,
            0x3fd99de960000000,
            0x40006b1580000000,
            0xc0006b1520000000,
            0x0000000000000000,
            0x3ef17e6d40000000,
            0x3ef1599a60000000,
            0x3f09774900000000,
            0x3f304d17e0000000,
            0x3f0225e4c0000000,
            0x3ee9bde960000000,
            0x3ed2e64f80000000,
            0x3ff0000000000000,
            0x4022000000000000,
        ],
    ),
];

/// TODAY's two stop-hinge runs with the one-exp stop, written 2026-12-20
/// the same way (`flapscape simulate --json --steps 256 --backend cpu`
/// and the flags named) at the commit that introduced the form.
const ONE_EXP: [(&str, [u64; 20]); 2] = [
    (
        "--precision f64 --stop 40 --kappa 0.45",
        [
            0x3fd435d95cf05426,
            0x3fe157c3910b4cc8,
            0x3fe2a53eff756f3e,
            0xbfe0f995672c07c1,
            0x3ff20c1e2191b158,
            0x3f7e2d57722eb3a5,
            0x3fe8b519fbb3630f,
            0x3fd99de93e38676c,
            0x40006b154201c177,
            0xc0006b150a017bfb,
            0x3d98cbfbfecbe758,
            0x3e82e1d7f1ca4e85,
            0x3e5104bc3b297839,
            0x3e929050c119b655,
            0x3ead1289724e1eca,
            0x3e89010fbc188b46,
            0x3e294649cbd97608,
            0x3ed2f93dd095342b,
            0x3ff0000000000000,
            0x4022000000000000,
        ],
    ),
    (
        "--precision f32-simd --stop 40 --kappa 0.45 (avx512 here; avx2 gives the same bits)",
        [
            0x3fd435d940000000,
            0x3fe157c300000000,
            0x3fe2a53f80000000,
            0xbfe0f995c0000000,
            0x3ff20c1e20000000,
            0x3f7e2d7580000000,
            0x3fe8b51a00000000,
            0x3fd99de980000000,
            0x40006b1580000000,
            0xc0006b1500000000,
            0x3e7d85b5a0000000,
            0x3ef17dac00000000,
            0x3ef167c300000000,
            0x3f097e3320000000,
            0x3f304c94c0000000,
            0x3f02256420000000,
            0x3ee9dde980000000,
            0x3ed2916d80000000,
            0x3ff0000000000000,
            0x4022000000000000,
        ],
    ),
];

fn fixed(n: u32) -> Numerics {
    Numerics {
        steps: Steps::Fixed(n),
        ..Numerics::default()
    }
}

fn auto() -> Numerics {
    Numerics {
        steps: Steps::Auto,
        ..Numerics::default()
    }
}

fn stop40(kappa: f64) -> Params {
    Params {
        hinge: HingeKind::Stop,
        stop: 40f64.to_radians(),
        kappa,
        ..Params::default()
    }
}

fn assert_bits(label: &str, s: &Summary, want: &[u64; 20]) {
    assert_eq!(s.status, Status::Ok, "{label}");
    assert_eq!(s.steps, 256.0, "{label}: steps field");
    for (k, f) in Summary::FIELDS.iter().take(20).enumerate() {
        let got = (f.get)(s);
        assert_eq!(
            got.to_bits(),
            want[k],
            "{label}: {} = {got:e} ({:#018x}), today {:e}; all: {:#018x?}",
            f.name,
            got.to_bits(),
            f64::from_bits(want[k]),
            Summary::FIELDS
                .iter()
                .take(20)
                .map(|f| (f.get)(s).to_bits())
                .collect::<Vec<_>>()
        );
    }
}

/// `--steps 256` gives the bits main gave before auto steps existed, on
/// the f64 reference, the f32 twin and the FMA SIMD lanes.
#[test]
fn fixed_256_gives_todays_bits() {
    let num = fixed(256);
    let lin = Params::default();
    let lin45 = Params { kappa: 0.45, ..lin };
    assert_bits(
        TODAY[0].0,
        &simulate::<f64>(&lin, &num).summary,
        &TODAY[0].1,
    );
    assert_bits(
        ONE_EXP[0].0,
        &simulate::<f64>(&stop40(0.45), &num).summary,
        &ONE_EXP[0].1,
    );
    assert_bits(
        TODAY[2].0,
        &simulate::<f32>(&lin45, &num).summary,
        &TODAY[2].1,
    );
    let level = [SimdLevel::Avx512, SimdLevel::Avx2]
        .into_iter()
        .find(|l| l.supported());
    match level {
        Some(level) => {
            let s = run_batch_at(&[stop40(0.45)], &num, Precision::F32Simd, level)[0];
            assert_bits(ONE_EXP[1].0, &s, &ONE_EXP[1].1);
        }
        None => println!("SKIPPED SIMD LEVEL avx2 (this CPU has neither avx2 nor avx512)"),
    }
}

/// The one-exp stop (`model::hinge`) against the two-softplus stop's bits
/// (TODAY[1], TODAY[3]): every mean and extreme within `ulps`·ε of its
/// scale (`compare::error_scale`; ψ fields in rad), the period and the
/// cycle count equal. What the form changes is round-off: measured
/// 2026-12-20, the worst field (power_aero) is 0.98 ε of its scale in
/// both f64 and f32 SIMD; the bound is 8 ε.
#[test]
fn one_exp_stop_is_the_two_softplus_stop_to_round_off() {
    let num = fixed(256);
    let check = |label: &str, s: &Summary, before: &[u64; 20], eps: f64, ulps: f64| {
        assert_eq!(s.status, Status::Ok, "{label}");
        let old = |name: &str| {
            let k = Summary::FIELDS.iter().position(|f| f.name == name).unwrap();
            f64::from_bits(before[k])
        };
        let mut reference = *s;
        for f in Summary::FIELDS.iter().take(20) {
            (f.set)(&mut reference, old(f.name));
        }
        for f in Summary::FIELDS.iter().take(10) {
            let scale = error_scale(f.name, &reference, Params::default().span);
            let off = ((f.get)(s) - old(f.name)).abs() / scale;
            assert!(
                off <= ulps * eps,
                "{label}: {} off by {off:e} of scale ({} ε)",
                f.name,
                off / eps
            );
        }
        assert_eq!(s.period, old("period"), "{label}");
        assert_eq!(s.cycles, old("cycles"), "{label}");
    };
    let f64_run = simulate::<f64>(&stop40(0.45), &num).summary;
    check(TODAY[1].0, &f64_run, &TODAY[1].1, f64::EPSILON, 8.0);
    if let Some(level) = [SimdLevel::Avx512, SimdLevel::Avx2]
        .into_iter()
        .find(|l| l.supported())
    {
        let s = run_batch_at(&[stop40(0.45)], &num, Precision::F32Simd, level)[0];
        check(TODAY[3].0, &s, &TODAY[3].1, f32::EPSILON as f64, 8.0);
    }
}

/// A forced, damped linear oscillator x″ + 2ζω₀x′ + ω₀²x = cos θ(t) with
/// the split-cycle phase θ of MODEL.md §4 (period 1, κ = 0.45): its
/// periodic orbit in closed form, and RK4 on the kernel's step grid with
/// the kernel's periodic trapezoid means.
mod oscillator {
    use std::f64::consts::PI;

    pub const KAPPA: f64 = 0.45;
    const ZETA: f64 = 0.2;
    const W0: f64 = 2.0 * PI * 1.3;
    const C: f64 = 2.0 * ZETA * W0;
    const K: f64 = W0 * W0;

    /// (x, x′) of the orbit at t, for the part whose forcing is
    /// cos(a·t + b), from (x, x′) = y at t0.
    fn flow(y: [f64; 2], t0: f64, t: f64, a: f64, b: f64) -> [f64; 2] {
        let d = (K - a * a).powi(2) + (C * a).powi(2);
        let (pa, pb) = ((K - a * a) / d, C * a / d);
        let part = |t: f64| {
            let (s, c) = (a * t + b).sin_cos();
            [pa * c + pb * s, a * (pb * c - pa * s)]
        };
        let (p0, p1) = (part(t0), part(t));
        let h = [y[0] - p0[0], y[1] - p0[1]];
        let tau = t - t0;
        let wd = W0 * (1.0 - ZETA * ZETA).sqrt();
        let e = (-ZETA * W0 * tau).exp();
        let (s, c) = (wd * tau).sin_cos();
        // exp(Mτ) = e^(−ζω₀τ)[cos ω_d τ·I + sin ω_d τ/ω_d·(M + ζω₀I)], M = [[0, 1], [−K, −C]].
        let zw = ZETA * W0;
        let m = [[zw, 1.0], [-K, -C + zw]];
        let hx = e * (c * h[0] + s / wd * (m[0][0] * h[0] + m[0][1] * h[1]));
        let hv = e * (c * h[1] + s / wd * (m[1][0] * h[0] + m[1][1] * h[1]));
        [hx + p1[0], hv + p1[1]]
    }

    /// Forcing parts: (a, b) with θ = a·t + b.
    fn parts() -> [(f64, f64); 2] {
        let a1 = PI / KAPPA;
        let a2 = PI / (1.0 - KAPPA);
        [(a1, 0.0), (a2, PI - a2 * KAPPA)]
    }

    /// The orbit at t ∈ [0, 1] from its periodic start.
    pub fn exact(t: f64) -> [f64; 2] {
        let y0 = periodic_start();
        let [(a1, b1), (a2, b2)] = parts();
        if t <= KAPPA {
            flow(y0, 0.0, t, a1, b1)
        } else {
            flow(flow(y0, 0.0, KAPPA, a1, b1), KAPPA, t, a2, b2)
        }
    }

    /// The start of the periodic orbit: y(1) = y(0), a 2×2 linear solve
    /// (the one-cycle map is affine).
    fn periodic_start() -> [f64; 2] {
        let [(a1, b1), (a2, b2)] = parts();
        let map = |y: [f64; 2]| flow(flow(y, 0.0, KAPPA, a1, b1), KAPPA, 1.0, a2, b2);
        let f0 = map([0.0, 0.0]);
        let fx = map([1.0, 0.0]);
        let fv = map([0.0, 1.0]);
        // map(y) = A y + f0; solve (I − A) y = f0.
        let a = [
            [fx[0] - f0[0], fv[0] - f0[0]],
            [fx[1] - f0[1], fv[1] - f0[1]],
        ];
        let m = [[1.0 - a[0][0], -a[0][1]], [-a[1][0], 1.0 - a[1][1]]];
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        [
            (m[1][1] * f0[0] - m[0][1] * f0[1]) / det,
            (m[0][0] * f0[1] - m[1][0] * f0[0]) / det,
        ]
    }

    /// The cycle means (x², F·x′) of the exact orbit: composite Simpson
    /// with 2·10⁵ intervals per part (error ≪ 1e-12).
    pub fn exact_means() -> [f64; 2] {
        let [(a1, b1), (a2, b2)] = parts();
        let mut sum = [0.0; 2];
        for (lo, hi, a, b) in [(0.0, KAPPA, a1, b1), (KAPPA, 1.0, a2, b2)] {
            let n = 200_000;
            let h = (hi - lo) / n as f64;
            for i in 0..=n {
                let t = lo + i as f64 * h;
                let w = if i == 0 || i == n {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                let y = exact(t);
                let f = (a * t + b).cos();
                sum[0] += w * h / 3.0 * y[0] * y[0];
                sum[1] += w * h / 3.0 * f * y[1];
            }
        }
        sum
    }

    /// RK4 at `steps` per cycle on the kernel's grid (the kink on a step
    /// boundary, phase from the step index), 40 cycles from the exact
    /// periodic start (ζ = 0.2: the numerical orbit's offset decays by
    /// e^(−1.63) per cycle), then one cycle's means (x², F·x′) by the
    /// kernel's periodic trapezoid on step starts.
    pub fn rk4_means(steps: u32) -> [f64; 2] {
        let n1 = ((KAPPA * steps as f64).round().max(1.0) as u32).min(steps - 1);
        let n2 = steps - n1;
        let (h1, h2) = (KAPPA / n1 as f64, (1.0 - KAPPA) / n2 as f64);
        let (d1, d2) = (PI / n1 as f64, PI / n2 as f64);
        let theta = |j: u32, c: f64| {
            let j = j as f64 + c;
            if j <= n1 as f64 {
                j * d1
            } else {
                PI + (j - n1 as f64) * d2
            }
        };
        let rhs = |y: [f64; 2], th: f64| [y[1], th.cos() - C * y[1] - K * y[0]];
        let mut y = periodic_start();
        let mut means = [0.0; 2];
        for cycle in 0..41 {
            for j in 0..steps {
                let first = j < n1;
                let h = if first { h1 } else { h2 };
                // θ at the stage of the step's own part (the kink is a boundary).
                let th = |c: f64| {
                    if first {
                        (j as f64 + c) * d1
                    } else {
                        theta(j, c)
                    }
                };
                if cycle == 40 {
                    let wt = if j == 0 || j == n1 {
                        0.5 * (h1 + h2)
                    } else {
                        h
                    };
                    means[0] += wt * y[0] * y[0];
                    means[1] += wt * th(0.0).cos() * y[1];
                }
                let k1 = rhs(y, th(0.0));
                let k2 = rhs([y[0] + 0.5 * h * k1[0], y[1] + 0.5 * h * k1[1]], th(0.5));
                let k3 = rhs([y[0] + 0.5 * h * k2[0], y[1] + 0.5 * h * k2[1]], th(0.5));
                let k4 = rhs([y[0] + h * k3[0], y[1] + h * k3[1]], th(1.0));
                for c in 0..2 {
                    y[c] += h / 6.0 * (k1[c] + 2.0 * (k2[c] + k3[c]) + k4[c]);
                }
            }
        }
        means
    }
}

/// Every sequence of rungs `steps::run_auto` can visit: [`FIRST`],
/// [`PROBE`], then any higher rung at most [`MAX_JUMP`] times the last.
fn ladder_paths() -> Vec<Vec<usize>> {
    let mut done = Vec::new();
    let mut open = vec![vec![FIRST, PROBE]];
    while let Some(path) = open.pop() {
        let last = *path.last().unwrap();
        for (r, &n) in LADDER.iter().enumerate().skip(last + 1) {
            if n as f64 <= MAX_JUMP * LADDER[last] as f64 {
                let mut p = path.clone();
                p.push(r);
                open.push(p);
            }
        }
        done.push(path);
    }
    done
}

/// The estimate of `steps::richardson_from` against the true error of the
/// forced oscillator's cycle means at every rung of every sequence of rungs
/// the ladder can visit: it bounds the error everywhere, and its median
/// over-estimate is below 10×. The error here falls at about order 4 but
/// not smoothly in N, as n₁ = round(κN) changes how the two parts' errors
/// cancel (at 128 steps the true error is 100× below the trend): a single
/// pair (128, 192) under-estimates at 192 with the assumed order 3; the
/// largest over every earlier rung does not.
#[test]
fn estimate_bounds_the_true_error_on_a_known_orbit() {
    let exact = oscillator::exact_means();
    // The closed form is periodic: its end equals its start.
    let (y0, y1) = (oscillator::exact(0.0), oscillator::exact(1.0));
    assert!((y0[0] - y1[0]).abs() < 1e-12 && (y0[1] - y1[1]).abs() < 1e-10);
    let runs: Vec<[f64; 2]> = LADDER.iter().map(|&n| oscillator::rk4_means(n)).collect();
    let paths = ladder_paths();
    assert!(paths.len() > 20, "{} paths", paths.len());
    let mut table = String::new();
    let mut below = 0;
    let mut ratios = Vec::new();
    for path in &paths {
        for k in 1..path.len() {
            let r = path[k];
            for q in 0..2 {
                let truth = (runs[r][q] - exact[q]).abs();
                let past = path[..k].iter().map(|&c| (LADDER[c], runs[c][q]));
                let est = richardson_from(runs[r][q], LADDER[r], past);
                if truth > est + 1e-13 * exact[q].abs() {
                    below += 1;
                    table += &format!(
                        "{path:?} at N {} mean {q}: true {truth:.3e} est {est:.3e}\n",
                        LADDER[r]
                    );
                }
                ratios.push(est / truth);
            }
        }
    }
    ratios.sort_by(f64::total_cmp);
    let median = ratios[ratios.len() / 2];
    println!("{} paths, median est/true {median:.2}", paths.len());
    assert_eq!(below, 0, "estimate below the true error:\n{table}");
    assert!(median < 10.0, "median over-estimate {median}");
    // A single pair is not enough: (128, 192) alone under-estimates.
    let (c, f) = (
        LADDER.iter().position(|&n| n == 128).unwrap(),
        LADDER.iter().position(|&n| n == 192).unwrap(),
    );
    let pair = richardson(runs[f][1], runs[c][1], 192, 128);
    assert!(
        pair < (runs[f][1] - exact[1]).abs(),
        "the pair bounds it: {pair:e}"
    );
}

/// Ok cells (both sides ok, same period) of `got` whose field is off the
/// 4096-step reference by more than the two error bars, per field.
fn outside_bars(params: &[Params], got: &[Summary], reference: &[Summary]) -> (usize, String) {
    let mut n = 0;
    let mut report = String::new();
    for ((p, a), r) in params.iter().zip(got).zip(reference) {
        if a.status != Status::Ok || r.status != Status::Ok || a.period != r.period {
            continue;
        }
        for (name, bar) in estimated_fields() {
            let f = Summary::field(name).unwrap();
            let e = Summary::field(bar).unwrap();
            let off = ((f.get)(a) - (f.get)(r)).abs();
            let allowed = (e.get)(a) + (e.get)(r);
            if off > allowed {
                n += 1;
                report += &format!(
                    "{name}: off {:.2e} > bars {:.2e} of scale at {} steps, {:?} κ {:.3} f {:.0} Hz\n",
                    off / error_scale(name, r, p.span),
                    allowed / error_scale(name, r, p.span),
                    a.steps,
                    p.hinge,
                    p.kappa,
                    p.freq * 1e3
                );
            }
        }
    }
    (n, report)
}

/// `steps: "auto"` against f64 runs at 4096 steps with the same settling,
/// on random linear and stop hinges: each chosen count is on the ladder
/// and no ok cell's is the first rung's or the probe's (their windows are
/// not the result's), every ok cell's lift, drag and yaw are within 1e-4 of their scale, and
/// no field of any ok cell is outside the two error bars (auto's hold the
/// integration error, at least the allowance the estimate met; `--steps
/// 256`'s, which hold only the settling, leave many outside).
#[test]
fn auto_agrees_with_4096_steps() {
    let params: Vec<Params> = random_params(96, 20)
        .into_iter()
        .filter(|p| p.hinge != HingeKind::Rigid)
        .collect();
    assert!(params.iter().any(|p| p.hinge == HingeKind::Stop));
    assert!(params.iter().any(|p| p.hinge == HingeKind::Linear));
    let got = run_batch(&params, &auto(), Precision::F64);
    let today = run_batch(&params, &fixed(256), Precision::F64);
    let reference = run_batch(&params, &fixed(4096), Precision::F64);
    let mut ok = 0;
    for ((p, a), r) in params.iter().zip(&got).zip(&reference) {
        assert!(LADDER.contains(&(a.steps as u32)), "steps {}", a.steps);
        if a.status != Status::Ok || r.status != Status::Ok || a.period != r.period {
            continue;
        }
        ok += 1;
        assert!(
            a.steps > LADDER[PROBE] as f64,
            "an ok result at {} steps",
            a.steps
        );
        for name in ["lift", "drag_abs", "yaw"] {
            let f = Summary::field(name).unwrap();
            let off = ((f.get)(a) - (f.get)(r)).abs() / error_scale(name, r, p.span);
            assert!(
                off < 1e-4,
                "{name} off {off:.2e} at {} steps, {p:?}",
                a.steps
            );
        }
    }
    assert!(ok >= params.len() / 2, "only {ok} of {} ok", params.len());
    let (n_auto, auto_report) = outside_bars(&params, &got, &reference);
    let (n_today, today_report) = outside_bars(&params, &today, &reference);
    println!("auto: {n_auto} outside\n{auto_report}\n256: {n_today} outside\n{today_report}");
    assert_eq!(n_auto, 0, "outside their bars:\n{auto_report}");
    assert!(
        n_today > 0,
        "256 steps' bars should miss the integration error"
    );
}

/// Where D crosses zero with a non-zero slope (added mass: without it D =
/// q·C_D·S₂ vanishes only with φ̇, where |D| ∝ φ̇² is smooth), |D| kinks
/// between samples and drag_abs's trapezoid errs by O(N⁻²), by an amount
/// that depends on where the zero falls (no Richardson difference follows
/// it): on `validate`'s random domain, every hinge kind and model option,
/// auto's drag_abs and lift_to_drag are within `step_tol` of their scale of
/// f64 at 4096 steps (beyond that run's own bar), and within both bars,
/// with and without added mass; the sample holds wings whose kink error
/// `drag_kink` at 256 steps alone exceeds `step_tol`, where a Richardson
/// estimate alone fell short by 2–30× (BENCHMARKS.md §9), and `drag_kink`
/// is 0 on every wing without added mass.
#[test]
fn drag_kinks_are_in_the_estimate() {
    let params = random_params(160, 31);
    let num = auto();
    let got = run_batch(&params, &num, Precision::F64);
    let today = run_batch(&params, &fixed(256), Precision::F64);
    let reference = run_batch(&params, &fixed(4096), Precision::F64);
    let kinked = params
        .iter()
        .zip(&today)
        .filter(|(_, s)| s.status == Status::Ok && s.drag_kink > num.step_tol * s.drag_abs)
        .count();
    assert!(
        kinked >= 10,
        "only {kinked} wings with a kink bound above step_tol at 256 steps"
    );
    for (p, s) in params
        .iter()
        .zip(&today)
        .filter(|(_, s)| s.status == Status::Ok)
    {
        assert!(
            p.added_mass || s.drag_kink == 0.0,
            "drag_kink {:.2e} without added mass, {p:?}",
            s.drag_kink
        );
    }
    let plain = params
        .iter()
        .zip(&got)
        .filter(|(p, s)| !p.added_mass && s.status == Status::Ok);
    assert!(
        plain.count() >= params.len() / 2,
        "too few ok wings without added mass"
    );
    let mut ok = 0;
    for ((p, a), r) in params.iter().zip(&got).zip(&reference) {
        if a.status != Status::Ok || r.status != Status::Ok || a.period != r.period {
            continue;
        }
        ok += 1;
        for (name, bar) in [
            ("drag_abs", "drag_abs_err"),
            ("lift_to_drag", "lift_to_drag_err"),
        ] {
            let (f, e) = (Summary::field(name).unwrap(), Summary::field(bar).unwrap());
            let off = ((f.get)(a) - (f.get)(r)).abs();
            let scale = error_scale(name, r, p.span);
            let what = format!(
                "{name} off {:.2e} of scale at {} steps (kink {:.2e}, bars {:.2e} + {:.2e}), {p:?}",
                off / scale,
                a.steps,
                a.drag_kink / a.drag_abs,
                (e.get)(a) / scale,
                (e.get)(r) / scale
            );
            assert!(off <= num.step_tol * scale + (e.get)(r), "{what}");
            assert!(off <= (e.get)(a) + (e.get)(r), "{what}");
        }
    }
    assert!(
        ok >= params.len() * 3 / 4,
        "only {ok} of {} ok",
        params.len()
    );
}

/// A wing that diverges at 32 steps (a light, slow linear hinge with a
/// moving centre of pressure, from `validate`'s random domain) but not at
/// the 256-step fallback climbs on from there: its result is above 256
/// steps, with the integration error in its bars, and every field is
/// within the two bars of f64 at 4096 steps (its phi_pp was not, when the
/// fallback's run was final with settling-only bars).
#[test]
fn a_fallback_climbs_on_from_256_steps() {
    let p = Params {
        freq: 0.0659,
        kappa: 0.56,
        k0: 0.4116,
        crd: 0.8,
        hinge: HingeKind::Linear,
        cop: CopModel::Moving,
        ..Params::default()
    };
    let first = run_batch(&[p], &fixed(LADDER[0]), Precision::F64);
    assert_eq!(first[0].status, Status::Diverged, "{:?}", first[0]);
    let got = run_batch(&[p], &auto(), Precision::F64);
    let reference = run_batch(&[p], &fixed(4096), Precision::F64);
    assert_eq!(got[0].status, Status::Ok, "{:?}", got[0]);
    assert!(got[0].steps > 256.0, "{} steps", got[0].steps);
    let (n, report) = outside_bars(&[p], &got, &reference);
    assert_eq!(n, 0, "{report}");
}

/// A wing whose estimate never meets a tolerance tighter than the ladder's
/// top can reach is not_periodic with `steps` at the top, and the reason
/// is told apart.
#[test]
fn past_the_ladder_top_is_not_periodic() {
    let num = Numerics {
        step_tol: 1e-9,
        ..auto()
    };
    let s = simulate::<f64>(&stop40(0.45), &num).summary;
    assert_eq!(s.status, Status::NotPeriodic);
    assert_eq!(s.steps, LADDER_TOP as f64);
    assert!(flapscape::steps::ladder_exhausted(&s, &num));
    // …while the default tolerance takes fewer steps and is ok.
    let s = simulate::<f64>(&stop40(0.45), &auto()).summary;
    assert_eq!(s.status, Status::Ok);
    assert!(s.steps < LADDER_TOP as f64, "{}", s.steps);
}

fn flapscape(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_flapscape"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// Bad `step_tol` values are refused with exit status 2, naming the field,
/// the value and the range; `--steps auto` runs and says what it chose.
#[test]
fn bad_step_tol_is_refused_and_auto_runs() {
    for bad in ["0", "-1e-5", "1", "nan", "inf", "abc"] {
        let out = flapscape(&["simulate", "--steps", "auto", "--step-tol", bad]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad}: {err}");
        if bad == "abc" {
            assert!(err.contains("--step-tol"), "{bad}: {err}");
        } else {
            assert!(err.contains("invalid step_tol"), "{bad}: {err}");
            assert!(err.contains("[1e-9, 0.1]"), "{bad}: {err}");
        }
    }
    let out = flapscape(&[
        "simulate",
        "--steps",
        "auto",
        "--backend",
        "cpu",
        "--precision",
        "f64",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{text}");
    assert!(text.contains("RK4 steps/cycle (auto"), "{text}");
    assert!(text.contains("integration-error estimate"), "{text}");
}
