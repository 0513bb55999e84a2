//! Settling: when a simulation's transient has ended, with which period,
//! and how far its averages can still be from the periodic steady state.
//! Written once, generic over the [`Lane`] type, and called by
//! [`super::rk4::integrate`] at every cycle boundary; `shaders/wing.wgsl`
//! (`settle_check`, `error_gain`) is its transcription.
//!
//! **The cycle map.** Let yₙ be the state (φ, ψ, φ̇, ψ̇) at the start of
//! cycle n. A periodic response of period k is a fixed point of the k-th
//! iterate of the one-cycle map, yₙ = yₙ₋ₖ. States are compared in the
//! normalised distance [`distance`]: angles in rad, rates times 1/ω
//! (ω = 2πf), so both are radians of motion.
//!
//! **When the transient ends.** Near a stable periodic orbit a deviation
//! decays geometrically, yₙ − y* ≈ c·ρⁿ, so with Dₖ(n) = |yₙ − yₙ₋ₖ| the
//! contraction per k cycles is q = Dₖ(n)/Dₖ(n − k) and the distance still
//! to go is about Eₖ = Dₖ·q/(1 − q) (a geometric tail). Fixed-count runs
//! stop on "the last two cycles are close" (Dₖ small), which a slow
//! transient (q near 1) satisfies long before it has settled: Eₖ is what
//! matters. A lane has settled with period k, the smallest k ≤ 4 for which
//! Dₖ ≤ ε_s and Eₖ ≤ ε_s, or Dₖ is at round-off (≤ 64 ulp: the state
//! repeats to the last bits, nothing is left to estimate); a period k > 1
//! also needs its points apart ([`PERIOD_SPLIT`]).
//!
//! **A warm start.** A simulation continued from where another run of it
//! ended (the next rung of `steps: "auto"`, the same orbit at another step
//! count) has no D₁ before its first boundary, so the test above cannot end
//! its transient before boundary 2. Where it inherits the contraction q
//! its previous run measured when that run's transient ended
//! (`backend::Start`), the first boundary's test takes D₁(0) = D₁(1)/q,
//! that is q itself, and may end there; the tail of the cycle means
//! (below) is then taken at the window's first cycle, from its change
//! against the cycle before, as boundary 2 would have. Only a fast
//! contraction is inherited (q ≤ `backend::INHERITED_MAX`): there the window's
//! spread of cycle means bounds what a geometric decay leaves of its mean,
//! and a slow one's measured q is the least steady (measured on the design
//! map every 97th cell, f64 and f32: inheriting every q added 10 cells
//! beyond `step_tol` of a 4096-step run, inheriting q ≤ ½ added 4, all
//! slow settlers within their own bars; the work saved was the same).
//!
//! **Giving up.** Every [`MARK`] cycles a lane still in its transient
//! compares its distance with the one a mark earlier: from cycle
//! [`GIVE_UP_FROM`] on, if even at that
//! contraction per mark it cannot come within ε_s before the cap
//! ([`hopeless`]), it stops there as not_periodic instead of idling to the
//! cap (quasi-periodic and chaotic responses, which never settle).
//!
//! **Error bars.** The average is taken over a window of whole periods
//! split into halves A and B. With the same geometric decay, half means
//! a = m + c and b = m + cQ (Q the contraction over a half, measured from
//! the states at the window's start, middle and end) give the window mean's
//! error c(1 + Q)/2 = |b − a|·(1 + Q)/(2(1 − Q)). The bar is twice that,
//! |b − a|·(1 + Q)/(1 − Q) ([`error_gain`]): the decay is geometric only
//! to leading order (complex Floquet multipliers make it oscillate), and
//! measured against long f64 runs the plain estimate is exceeded by up to
//! 1.7×. Where the period is 1 the bar is at least the spread of the
//! window's cycle means, which covers a transient that oscillates as it
//! decays (two half means can average it out); for every period it is at
//! least what the settling test left of the cycle means' last change over
//! a period (|Δ|·q/(1 − q) when the transient ended). To it is added a round-off floor of 256 ulp of the field's scale,
//! amplified by 1/(1 − Q) as round-off is in a slowly contracting map.

use crate::lane::Lane;
use crate::model::dynamics::State;

/// The longest period detected (cycles).
pub const MAX_PERIOD: usize = 4;

/// A distance no comparison reaches: marks "no history yet".
pub const NO_HISTORY: f64 = 1e30;

/// The floor of every denominator that may be 0 (a distance, a drag): far
/// below any value that matters, far above f32's smallest normal.
pub const TINY: f64 = 1e-30;

/// Where a running maximum (−UNSET) or minimum (+UNSET) starts.
pub const UNSET: f64 = 1e30;

/// Distances at or below this many ulp of the lane's type are round-off.
pub const FLOOR_ULPS: f64 = 64.0;

/// The error bars' round-off floor in ulp of each field's scale.
pub const ERR_ULPS: f64 = 256.0;

/// The largest contraction per half window the error bars trust; above it
/// the window has not settled and the bar is |b − a| × 19 (at Q = 0.9).
pub const Q_MAX: f64 = 0.9;

/// A period k > 1 counts only when the response's points are at least this
/// far apart (normalised, rad) one and two cycles on (D₁, and D₂ for k = 4):
/// a transient that spirals into a period-1 orbit with a rotation near
/// 2π/k per cycle can pass the period-k test first, while its D₁ is
/// already small.
pub const PERIOD_SPLIT: f64 = 1e-3;

/// Cycles between the give-up checks of [`hopeless`].
pub const MARK: f64 = 32.0;

/// The first cycle at which a lane may give up: wings that flip over are
/// chaotic for tens of cycles before they settle (measured: settled at 77
/// cycles after 60 chaotic ones), so the first two marks only record.
pub const GIVE_UP_FROM: f64 = 64.0;

/// Normalised distance between two cycle-start states: the largest of
/// |Δφ|, |Δψ| (rad) and |Δφ̇|/ω, |Δψ̇|/ω (rad), with `inv_omega` = 1/ω (ms).
#[inline(always)]
pub fn distance<L: Lane>(a: &State<L>, b: &State<L>, inv_omega: L) -> L {
    let d0 = (a[0] - b[0]).abs();
    let d1 = (a[1] - b[1]).abs();
    let d2 = (a[2] - b[2]).abs() * inv_omega;
    let d3 = (a[3] - b[3]).abs() * inv_omega;
    d0.max(d1).max(d2.max(d3))
}

/// The distance of a state from the half-period symmetry of a drive with
/// M(t + T/2) = −M(t) (MODEL.md §9 at κ = 0.5): the equations are odd in
/// the state under that shift, so S(y) = −Φ_{T/2}(y) maps orbits to orbits,
/// and a symmetric periodic orbit is a fixed point of S. This is
/// |y₀ − S(y₀)| = [`distance`](y₀, −y_half), with `y_half` the state half a
/// period after `y0`: 0 on a symmetric orbit, and on each of a pair of
/// mirror-image orbits born in a pitchfork, about twice their offset.
/// Written once for every system with that symmetry (the wing's kernels,
/// the forced-oscillator test in `tests/model.rs`).
#[inline(always)]
pub fn asymmetry<L: Lane>(y0: &State<L>, y_half: &State<L>, inv_omega: L) -> L {
    let neg = [-y_half[0], -y_half[1], -y_half[2], -y_half[3]];
    distance(y0, &neg, inv_omega)
}

/// An orbit at κ = 0.5 is symmetry-broken when its [`asymmetry`] is above
/// this many settling tolerances ε_s: a settled symmetric orbit is within
/// about ε_s of itself at both ends of the half period (≤ 2ε_s), so ten
/// is well above what settling leaves, and far below the broken orbits'
/// (measured 3.8 rad on the issue-24 design, 0.15 at ψ₀ = 60°).
pub const SYMMETRY_FACTOR: f64 = 10.0;

/// The settling test at one cycle boundary, per lane.
#[derive(Clone, Copy, Debug)]
pub struct Check<L: Lane> {
    /// Settled with some period k ≤ [`MAX_PERIOD`].
    pub settled: L::Mask,
    /// That k (the smallest), else 0.
    pub period: L,
    /// Dₖ of that k; where not settled, the smallest Dₖ over k (the "last
    /// distance" a not_periodic simulation reports).
    pub distance: L,
    /// q/(1 − q) of that k (0 where not settled or not contracting): a
    /// change over one period times this is what is left of it.
    pub gain: L,
}

/// The test of [`module docs`](self): `d[k−1]` = Dₖ(n) ([`NO_HISTORY`]
/// before cycle k), `back[k−1]` = Dₖ(n − k) (likewise), tolerance `tol`.
#[inline(always)]
pub fn check<L: Lane>(d: [L; MAX_PERIOD], back: [L; MAX_PERIOD], tol: L) -> Check<L> {
    let zero = L::c(0.0);
    let one = L::c(1.0);
    let big = L::c(NO_HISTORY);
    let tiny = L::c(TINY);
    let floor = L::c(FLOOR_ULPS * L::EPS);
    let split = L::c(PERIOD_SPLIT);
    // Which k may be a period: 1 always; 2 and 3 if D₁ is large; 4 if D₁ and D₂ are.
    let apart1 = split.lt(d[0]);
    let apart = [zero.eq(zero), apart1, apart1, apart1 & split.lt(d[1])];
    let mut settled = zero.lt(zero);
    let mut period = zero;
    let mut dist = big;
    let mut least = big;
    let mut gain = zero;
    // From the longest period down, so the smallest k that fits wins.
    for k in (0..MAX_PERIOD).rev() {
        let dk = d[k];
        let q = dk / back[k].max(tiny);
        let contracting = back[k].lt(big) & q.lt(one);
        let g = L::select(contracting, q / (one - q), zero);
        let tail = L::select(contracting, dk * g, big);
        let fits = ((dk.le(tol) & tail.le(tol)) | dk.le(floor)) & apart[k];
        settled = settled | fits;
        period = L::select(fits, L::c((k + 1) as f64), period);
        dist = L::select(fits, dk, dist);
        gain = L::select(fits, g, gain);
        least = least.min(dk);
    }
    Check {
        settled,
        period,
        distance: L::select(settled, dist, least),
        gain,
    }
}

/// Whether a lane in its transient cannot settle before the cap: at a mark
/// with distance `d` (the smallest Dₖ) after `d_mark` a mark earlier
/// ([`NO_HISTORY`] at the first mark), `age` cycles integrated of `cap`,
/// even d·rᵐ with r = d/d_mark per mark over the m marks left stays
/// above `tol`.
#[inline(always)]
pub fn hopeless<L: Lane>(d: L, d_mark: L, age: L, cap: f64, tol: L) -> L::Mask {
    let r = d / d_mark.max(L::c(TINY));
    let marks_left = (L::c(cap) - age) / L::c(MARK);
    let mut reach = d;
    for j in 0..(cap / MARK).ceil() as u32 {
        reach = L::select(L::c(j as f64).lt(marks_left), reach * r, reach);
    }
    d_mark.lt(L::c(NO_HISTORY)) & tol.lt(reach)
}

/// The window's error gain (1 + Q)/(1 − Q) and round-off gain
/// 1/(1 − Q), from the contraction Q = `late`/`early` over a half window
/// (`late` = distance(end, middle), `early` = distance(middle, start)),
/// Q clamped to [0, [`Q_MAX`]].
#[inline(always)]
pub fn error_gain<L: Lane>(late: L, early: L) -> (L, L) {
    let one = L::c(1.0);
    let q = (late / early.max(L::c(TINY))).min(L::c(Q_MAX));
    let inv = one / (one - q);
    ((one + q) * inv, inv)
}

/// The error bar of a mean from its half-window means `a`, `b`, the gains
/// of [`error_gain`], the `spread` (largest minus smallest) of the
/// window's cycle means where the period is 1 (else 0) and the field's
/// `scale` (the unit its round-off is relative to):
/// max(|b − a|·gain, spread) + round-off. The spread covers a transient
/// that oscillates as it decays (the limit then lies between the cycle
/// means), which two half-window means can average out.
#[inline(always)]
pub fn error_bar<L: Lane>(a: L, b: L, gain: (L, L), spread: L, scale: L) -> L {
    ((b - a).abs() * gain.0).max(spread) + L::c(ERR_ULPS * L::EPS) * scale.abs() * gain.1
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Dₖ(n) of a sequence of states, NO_HISTORY before cycle k.
    fn dk(ys: &[State<f64>], n: usize, k: usize, inv_omega: f64) -> f64 {
        if n < k {
            NO_HISTORY
        } else {
            distance(&ys[n], &ys[n - k], inv_omega)
        }
    }

    /// The first boundary n at which `check` settles, and its period.
    fn first_settled(ys: &[State<f64>], tol: f64) -> Option<(usize, u32, f64)> {
        (1..ys.len()).find_map(|n| {
            let d = std::array::from_fn(|k| dk(ys, n, k + 1, 1.0));
            let back = std::array::from_fn(|k| {
                if n > k {
                    dk(ys, n - (k + 1), k + 1, 1.0)
                } else {
                    NO_HISTORY
                }
            });
            let c = check(d, back, tol);
            c.settled.then_some((n, c.period as u32, c.distance))
        })
    }

    /// A damped linear oscillator x'' + 2ζω₀x' + ω₀²x = 0 sampled once per
    /// forcing period T: the cycle map is linear with both eigenvalues of
    /// modulus ρ = e^(−ζω₀T), so Dₖ(n) ∝ ρⁿ (times a bounded oscillation)
    /// and the first n with D₁·ρ/(1 − ρ) ≤ tol is predicted in closed form.
    #[test]
    fn damped_oscillator_stops_when_its_geometric_tail_is_below_tol() {
        // Sampled once per damped period, so the cycle map is yₙ₊₁ = ρ·yₙ.
        for &(zeta, tol) in &[(0.05f64, 1e-4), (0.01, 1e-6), (0.2, 1e-8)] {
            let w0 = 1.0f64;
            let wd = w0 * (1.0 - zeta * zeta).sqrt();
            let t = 2.0 * std::f64::consts::PI / wd; // sample at the damped period
            let rho = (-zeta * w0 * t).exp();
            let ys: Vec<State<f64>> = (0..4000)
                .map(|n| {
                    let tn = n as f64 * t;
                    let e = (-zeta * w0 * tn).exp();
                    let (s, c) = (wd * tn).sin_cos();
                    let x = e * c;
                    let v = e * (-zeta * w0 * c - wd * s);
                    [x, 0.0, v, 0.0]
                })
                .collect();
            // At the damped period the samples are yₙ = ρⁿ·y₀ exactly, so
            // D₁(n) = ρⁿ⁻¹(1 − ρ)·|y₀| and the tail is ρⁿ·|y₀|: settled at
            // the first n with ρⁿ⁻¹(1 − ρ)|y₀| ≤ tol and ρⁿ|y₀| ≤ tol.
            let y0 = distance(&ys[0], &[0.0; 4], 1.0);
            let predicted = (1..)
                .find(|&n| {
                    let d = rho.powi(n - 1) * (1.0 - rho) * y0;
                    let tail = rho.powi(n) * y0;
                    d <= tol && tail <= tol * (1.0 + 1e-9)
                })
                .unwrap() as usize;
            let (n, k, d) = first_settled(&ys, tol).expect("settles");
            assert_eq!(k, 1, "zeta {zeta}");
            assert!(
                n.abs_diff(predicted) <= 1,
                "zeta {zeta}: stopped at {n}, predicted {predicted}"
            );
            // And it really is within tol of the fixed point 0.
            assert!(
                distance(&ys[n], &[0.0; 4], 1.0) <= tol * 1.01,
                "zeta {zeta}"
            );
            assert!(d <= tol);
        }
    }

    /// A slow transient (ρ = 0.98) whose successive cycles differ by less
    /// than tol long before it is within tol: the fixed-count test would
    /// stop there, this one waits for the tail.
    #[test]
    fn slow_transient_is_not_mistaken_for_settled() {
        let rho: f64 = 0.98;
        let ys: Vec<State<f64>> = (0..3000).map(|n| [rho.powi(n), 0.0, 0.0, 0.0]).collect();
        let tol = 1e-4;
        let naive = (1..).find(|&n| dk(&ys, n, 1, 1.0) <= tol).unwrap();
        let (n, k, _) = first_settled(&ys, tol).unwrap();
        assert_eq!(k, 1);
        assert!(rho.powi(n as i32) <= tol * 1.0001, "{n}");
        // ρⁿ = tol at n = ln(tol)/ln(ρ) ≈ 456; the naive test stops at ≈ 262.
        assert!(n > naive + 150, "naive {naive}, settled {n}");
        assert_eq!(n, (tol.ln() / rho.ln()).ceil() as usize);
    }

    /// The logistic map x → r·x(1 − x) at r = 3.2 has a stable period-2
    /// orbit x± = (r + 1 ± √((r − 3)(r + 1)))/(2r): reported as period 2,
    /// never 1, once the transient has decayed.
    #[test]
    fn period_two_orbit_is_detected() {
        let r = 3.2f64;
        let mut x = 0.3;
        let ys: Vec<State<f64>> = (0..400)
            .map(|_| {
                let y = [x, 0.0, 0.0, 0.0];
                x = r * x * (1.0 - x);
                y
            })
            .collect();
        let (n, k, _) = first_settled(&ys, 1e-10).unwrap();
        assert_eq!(k, 2);
        let root = ((r - 3.0) * (r + 1.0)).sqrt();
        let (hi, lo) = ((r + 1.0 + root) / (2.0 * r), (r + 1.0 - root) / (2.0 * r));
        let xn = ys[n][0];
        let err = (xn - hi).abs().min((xn - lo).abs());
        assert!(err < 1e-9, "x = {xn}, orbit {lo} / {hi}");
        // Period 4 also fits the orbit; the smallest period is reported.
        let d: [f64; 4] = std::array::from_fn(|k| dk(&ys, 399, k + 1, 1.0));
        assert!(d[0] > 0.1 && d[1] < 1e-12 && d[3] < 1e-12);
    }

    /// A quasi-periodic sequence (an irrational rotation) never fits k ≤ 4.
    #[test]
    fn quasi_periodic_never_settles() {
        let w = 2.0 * std::f64::consts::PI * (5f64.sqrt() - 1.0) / 2.0;
        let ys: Vec<State<f64>> = (0..2000)
            .map(|n| {
                let (s, c) = (w * n as f64).sin_cos();
                [c, s, 0.0, 0.0]
            })
            .collect();
        assert_eq!(first_settled(&ys, 1e-4), None);
    }

    /// Giving up: a distance that halves per mark from 1e-2 reaches 1e-4 in
    /// 7 marks, so it is hopeless with fewer marks left, not with more.
    #[test]
    fn hopeless_projects_the_contraction_to_the_cap() {
        let (d, d_mark, tol) = (1e-2f64, 2e-2, 1e-4);
        // 2⁻⁷ = 0.0078 ≤ 0.01: seven halvings suffice, six do not.
        assert!(!hopeless(d, d_mark, 100.0, 100.0 + 7.0 * MARK, tol));
        assert!(hopeless(d, d_mark, 100.0, 100.0 + 6.0 * MARK, tol));
        // A part of a mark left counts as a mark.
        assert!(!hopeless(d, d_mark, 100.0, 100.0 + 6.5 * MARK, tol));
        // Not contracting: hopeless unless already within tol.
        assert!(hopeless(d, d, 0.0, 400.0, tol));
        assert!(!hopeless(5e-5f64, 5e-5, 0.0, 400.0, tol));
        // The first mark has nothing to compare with.
        assert!(!hopeless(d, NO_HISTORY, 32.0, 40.0, tol));
    }

    /// The error bar of a geometric sequence's window mean bounds the
    /// distance to the limit, and is tight when the contraction is known.
    #[test]
    fn error_bar_bounds_a_geometric_window_mean() {
        for &rho in &[0.1f64, 0.5, 0.8] {
            let c0 = 1e-3;
            let h = 2; // cycles per half
            let m: Vec<f64> = (0..2 * h).map(|n| 7.0 + c0 * rho.powi(n)).collect();
            let a = (m[0] + m[1]) / 2.0;
            let b = (m[2] + m[3]) / 2.0;
            let mean = (a + b) / 2.0;
            // States decaying at the same rate: start, middle, end of window.
            let q = rho.powi(h);
            let gain = error_gain(q * q, q);
            let bar = error_bar(a, b, gain, 0.0, 0.0);
            let err = (mean - 7.0).abs();
            // Twice the exact geometric estimate.
            assert!(
                (bar - 2.0 * err).abs() <= 1e-12 * 7.0,
                "rho {rho}: {bar} vs {err}"
            );
        }
    }
}
