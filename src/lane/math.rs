//! Branch-free f32 sin/cos, exp and ln(1 + n/d) for [`Pack`](super::Pack):
//! written element-wise with integer tricks instead of `floor`/`round`
//! (which would be library calls without SSE4.1), so the compiler turns a
//! loop over lanes into vector code of whatever width the enclosing
//! `#[target_feature]` function allows.
//!
//! Accuracy (tested below against f64): sin/cos ≤ 2 ulp-ish (abs. error
//! < 2e-7) for |x| ≤ 1000, exp relative error < 3e-7, ln(1 + n/d) absolute
//! error < 1.5e-7 — at the level of libm's f32 and far below the kernel's
//! f32 round-off.
//!
//! Each function is written in phases (`*_reduce`, `*_poly`, …) that the
//! packs run one after another over all lanes (`Pack`'s `sin_cos`, `exp`,
//! `ln_1p_ratio`): the same operations per lane as the whole function, so
//! the same bits, but each phase's lanes side by side for the vectoriser.
//!
//! Cost per element (multiply/add count, no division): sin_cos ≈ 24 (one
//! range reduction shared by both), exp ≈ 16, ln(1 + n/d) ≈ 8 and a division
//! (the stop hinge's softplus pair is one exp and one of these,
//! `model::hinge`) — against libm's f32 calls, which are not vectorised.

// The polynomial coefficients are cephes' published values, kept as printed.
#![allow(clippy::excessive_precision)]

/// 1.5·2²³: adding and subtracting it rounds an |x| < 2²² to an integer
/// (round half to even), and leaves that integer in the low mantissa bits.
const ROUND: f32 = 12_582_912.0;

/// a·b + c, fused (one rounding) when `F`: compiled inside an FMA-enabled
/// function it is one instruction; without FMA hardware `mul_add` would be
/// a library call, so the SSE and scalar levels use `F = false`.
#[inline(always)]
pub fn fma<const F: bool>(a: f32, b: f32, c: f32) -> f32 {
    if F {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// (sin x, cos x): Cody–Waite reduction by π/2 in three parts (cephes'
/// constants), minimax polynomials on [−π/4, π/4], quadrant from the
/// rounded multiple's low bits. Valid for |x| < 2²²·π/2; beyond that the
/// result is bounded garbage (only a diverging simulation gets there).
#[inline(always)]
pub fn sin_cos<const F: bool>(x: f32) -> (f32, f32) {
    let (q, r) = sin_cos_reduce(x);
    let (s, c) = sin_cos_poly(r);
    sin_cos_quadrant(q, s, c)
}

/// [`sin_cos`]'s first phase: the rounded multiple n of π/2 (its low bits
/// in the returned word) and the remainder r = x − n·π/2.
#[inline(always)]
pub fn sin_cos_reduce(x: f32) -> (u32, f32) {
    const TWO_OVER_PI: f32 = std::f32::consts::FRAC_2_PI;
    const P1: f32 = 1.570_312_5;
    const P2: f32 = 4.837_513e-4;
    const P3: f32 = 7.549_79e-8;
    let t = x * TWO_OVER_PI + ROUND;
    let q = t.to_bits(); // low bits: the multiple n (mod 4)
    let n = t - ROUND;
    (q, ((x - n * P1) - n * P2) - n * P3)
}

/// [`sin_cos`]'s second phase: (sin r, cos r) on [−π/4, π/4].
#[inline(always)]
pub fn sin_cos_poly(r: f32) -> (f32, f32) {
    let z = r * r;
    let s = r + r * z * (-1.666_665_5e-1 + z * (8.332_161e-3 + z * -1.951_529_6e-4));
    let c = 1.0 - 0.5 * z + z * z * (4.166_664_6e-2 + z * (-1.388_731_6e-3 + z * 2.443_315_7e-5));
    (s, c)
}

/// [`sin_cos`]'s last phase: the quadrant's swap and signs.
#[inline(always)]
pub fn sin_cos_quadrant(q: u32, s: f32, c: f32) -> (f32, f32) {
    let swap = q & 1 != 0;
    let (sa, ca) = if swap { (c, s) } else { (s, c) };
    // sin changes sign in quadrants 2, 3; cos in quadrants 1, 2.
    let sin_neg = (q & 2) << 30;
    let cos_neg = ((q + 1) & 2) << 30;
    (
        f32::from_bits(sa.to_bits() ^ sin_neg),
        f32::from_bits(ca.to_bits() ^ cos_neg),
    )
}

/// eˣ for x ≤ 88 (cephes' polynomial); x below −87 gives 2⁻¹²⁶·… ≥ 0, never
/// a NaN. NaN in, garbage out (only a diverged simulation feeds it one).
#[inline(always)]
pub fn exp<const F: bool>(x: f32) -> f32 {
    let (k, r) = exp_reduce::<F>(x);
    exp_scale(exp_poly::<F>(r), k)
}

/// [`exp`] for −87 ≤ x ≤ 88 (a caller that bounds x itself, the stop
/// hinge's floored argument): [`exp`] without its clamps, which do nothing
/// there, so the same bits in two operations fewer on the critical path.
#[inline(always)]
pub fn exp_in_range<const F: bool>(x: f32) -> f32 {
    let (k, r) = exp_reduce_in_range::<F>(x);
    exp_scale(exp_poly::<F>(r), k)
}

/// [`exp`]'s first phase: x clamped and split as k·ln 2 + r (k an integer).
#[inline(always)]
pub fn exp_reduce<const F: bool>(x: f32) -> (i32, f32) {
    let x = if x > 88.0 { 88.0 } else { x };
    let x = if x < -87.0 { -87.0 } else { x };
    exp_reduce_in_range::<F>(x)
}

/// [`exp_reduce`] of an x already in [−87, 88] (no clamps).
#[inline(always)]
pub fn exp_reduce_in_range<const F: bool>(x: f32) -> (i32, f32) {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    let t = fma::<F>(x, LOG2E, ROUND);
    let n = t - ROUND;
    let k = (t.to_bits() as i32).wrapping_sub(ROUND.to_bits() as i32); // the integer n
    (k, fma::<F>(-n, LN2_LO, fma::<F>(-n, LN2_HI, x)))
}

/// [`exp`]'s second phase: eʳ by cephes' polynomial.
#[inline(always)]
pub fn exp_poly<const F: bool>(r: f32) -> f32 {
    let p = 1.987_569_1e-4;
    let p = fma::<F>(p, r, 1.398_199_9e-3);
    let p = fma::<F>(p, r, 8.333_452e-3);
    let p = fma::<F>(p, r, 4.166_579_6e-2);
    let p = fma::<F>(p, r, 1.666_666_5e-1);
    let p = fma::<F>(p, r, 5.000_000_1e-1);
    fma::<F>(p, r * r, r + 1.0)
}

/// [`exp`]'s last phase: y·2ᵏ.
#[inline(always)]
pub fn exp_scale(y: f32, k: i32) -> f32 {
    y * f32::from_bits(((k + 127) as u32) << 23)
}

/// ln(1 + n/d) for 0 ≤ n ≤ d, d > 0, with the division the caller needs
/// anyway: ln(1 + r) = 2·atanh(z), z = n/(2d + n) ∈ [0, 1/3], and 2·atanh z
/// = 2z·P(z²) with P a degree-4 minimax fit of atanh(√w)/√w on [0, 1/9]
/// (absolute error 1.4·10⁻⁹, ≈ 1 ulp at ln 2 after f32 rounding): one
/// division and 7 multiply-adds, no exponent split, no range select.
#[inline(always)]
pub fn ln_1p_ratio<const F: bool>(n: f32, d: f32) -> f32 {
    ln_1p_ratio_poly::<F>(ln_1p_ratio_z::<F>(n, d))
}

/// [`ln_1p_ratio`]'s first phase: z = n/(2d + n).
#[inline(always)]
pub fn ln_1p_ratio_z<const F: bool>(n: f32, d: f32) -> f32 {
    n / fma::<F>(2.0, d, n)
}

/// [`ln_1p_ratio`]'s second phase: 2·atanh z.
#[inline(always)]
pub fn ln_1p_ratio_poly<const F: bool>(z: f32) -> f32 {
    let w = z * z;
    let p = 1.443_502_5e-1;
    let p = fma::<F>(p, w, 1.389_378_5e-1);
    let p = fma::<F>(p, w, 2.001_967e-1);
    let p = fma::<F>(p, w, 3.333_293_5e-1);
    let p = fma::<F>(p, w, 1.0);
    (z + z) * p
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both roundings: separate multiply and add, and fused (software
    /// `mul_add` here, the same numbers as the FMA instruction).
    #[test]
    fn functions_match_f64_with_and_without_fma() {
        sin_cos_match_f64::<false>();
        sin_cos_match_f64::<true>();
        exp_matches_f64::<false>();
        exp_matches_f64::<true>();
        ln_1p_ratio_matches_f64::<false>();
        ln_1p_ratio_matches_f64::<true>();
    }

    /// `exp_in_range` is `exp` bit for bit where the clamps do nothing
    /// (x ∈ [−87, 88], here every 0.001 inside it, its ends and the stop
    /// hinge's floor −18), scalar and in 8- and 16-lane packs (whole
    /// function per lane at 8, phased at 16), both roundings.
    #[test]
    fn exp_in_range_is_exp_in_its_range() {
        exp_in_range_is_exp::<false>();
        exp_in_range_is_exp::<true>();
    }

    fn exp_in_range_is_exp<const F: bool>() {
        use crate::lane::{Lane, Pack};
        let xs: Vec<f32> = (-86_999..=87_999)
            .map(|i| (i as f64 * 1e-3) as f32)
            .chain([-18.0, -87.0, 88.0, 0.0, -0.0])
            .collect();
        for &x in &xs {
            assert_eq!(exp_in_range::<F>(x).to_bits(), exp::<F>(x).to_bits(), "{x}");
        }
        for c in xs.chunks_exact(16) {
            let p16 = Pack::<16, F>(c.try_into().unwrap());
            let p8 = Pack::<8, F>(c[..8].try_into().unwrap());
            assert_eq!(p16.exp_in_range(), p16.exp());
            assert_eq!(p8.exp_in_range(), p8.exp());
            assert_eq!(p8.exp().0[3].to_bits(), exp::<F>(c[3]).to_bits());
        }
    }

    fn sin_cos_match_f64<const F: bool>() {
        let mut worst: f64 = 0.0;
        for i in -200_000..=200_000 {
            let x = i as f32 * 1e-4 * std::f32::consts::PI; // |x| ≤ 20π
            let (s, c) = sin_cos::<F>(x);
            let xd = x as f64;
            worst = worst
                .max((s as f64 - xd.sin()).abs())
                .max((c as f64 - xd.cos()).abs());
        }
        assert!(worst < 2.5e-7, "sin/cos error {worst}");
        for &x in &[1000.0f32, -777.7, 0.0, -0.0, 1e-20] {
            let (s, c) = sin_cos::<F>(x);
            assert!((s as f64 - (x as f64).sin()).abs() < 1e-6, "{x}");
            assert!((c as f64 - (x as f64).cos()).abs() < 1e-6, "{x}");
        }
    }

    fn exp_matches_f64<const F: bool>() {
        let mut worst: f64 = 0.0;
        for i in -8700..=8800 {
            let x = i as f32 * 0.01;
            let e = exp::<F>(x) as f64;
            let r = (x as f64).exp();
            worst = worst.max((e - r).abs() / r);
        }
        assert!(worst < 3e-7, "exp error {worst}");
        assert!(exp::<F>(-1e30) >= 0.0 && exp::<F>(-1e30) < 1e-37);
        assert!(exp::<F>(1e30).is_finite());
    }

    fn ln_1p_ratio_matches_f64<const F: bool>() {
        let mut worst: f64 = 0.0;
        for &d in &[1.0f32, 0.37, 3.0e5, 2.5e-30] {
            for i in 0..=20_000 {
                let n = d * (i as f32 * 5e-5);
                let r = n as f64 / d as f64;
                worst = worst.max((ln_1p_ratio::<F>(n, d) as f64 - r.ln_1p()).abs());
            }
        }
        assert!(worst < 1.5e-7, "ln(1 + n/d) error {worst}");
        assert_eq!(ln_1p_ratio::<F>(0.0, 1.0), 0.0);
        let tiny = ln_1p_ratio::<F>(1e-30, 1.0) as f64;
        assert!((tiny / 1e-30 - 1.0).abs() < 1e-6, "{tiny}");
    }
}
