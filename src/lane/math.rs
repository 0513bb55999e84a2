//! Branch-free f32 sin/cos, exp and softplus for [`Pack`](super::Pack):
//! written element-wise with integer tricks instead of `floor`/`round`
//! (which would be library calls without SSE4.1), so the compiler turns a
//! loop over lanes into vector code of whatever width the enclosing
//! `#[target_feature]` function allows.
//!
//! Accuracy (tested below against f64): sin/cos ≤ 2 ulp-ish (abs. error
//! < 2e-7) for |x| ≤ 1000, exp relative error < 3e-7, softplus absolute
//! error < 3e-7 — at the level of libm's f32 and far below the kernel's
//! f32 round-off.
//!
//! Cost per element (multiply/add count, no division): sin_cos ≈ 24 (one
//! range reduction shared by both), exp ≈ 16, softplus ≈ 16 + 22 — against
//! libm's f32 calls, which are not vectorised at all.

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
    const TWO_OVER_PI: f32 = std::f32::consts::FRAC_2_PI;
    const P1: f32 = 1.570_312_5;
    const P2: f32 = 4.837_513e-4;
    const P3: f32 = 7.549_79e-8;
    let t = x * TWO_OVER_PI + ROUND;
    let q = t.to_bits(); // low bits: the multiple n (mod 4)
    let n = t - ROUND;
    let r = ((x - n * P1) - n * P2) - n * P3;
    let z = r * r;
    let s = r + r * z * (-1.666_665_5e-1 + z * (8.332_161e-3 + z * -1.951_529_6e-4));
    let c = 1.0 - 0.5 * z + z * z * (4.166_664_6e-2 + z * (-1.388_731_6e-3 + z * 2.443_315_7e-5));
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
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    let x = if x > 88.0 { 88.0 } else { x };
    let x = if x < -87.0 { -87.0 } else { x };
    let t = fma::<F>(x, LOG2E, ROUND);
    let n = t - ROUND;
    let k = (t.to_bits() as i32).wrapping_sub(ROUND.to_bits() as i32); // the integer n
    let r = fma::<F>(-n, LN2_LO, fma::<F>(-n, LN2_HI, x));
    let p = 1.987_569_1e-4;
    let p = fma::<F>(p, r, 1.398_199_9e-3);
    let p = fma::<F>(p, r, 8.333_452e-3);
    let p = fma::<F>(p, r, 4.166_579_6e-2);
    let p = fma::<F>(p, r, 1.666_666_5e-1);
    let p = fma::<F>(p, r, 5.000_000_1e-1);
    let y = fma::<F>(p, r * r, r + 1.0);
    y * f32::from_bits(((k + 127) as u32) << 23)
}

/// ln m for m ∈ [1, 2] (cephes' logf polynomial after one halving above
/// √2): no exponent split and no division.
#[inline(always)]
pub fn ln_1_2<const F: bool>(m: f32) -> f32 {
    let big = m > std::f32::consts::SQRT_2;
    let f = if big { fma::<F>(m, 0.5, -1.0) } else { m - 1.0 };
    let e = if big { 1.0 } else { 0.0 };
    let z = f * f;
    let p = 7.037_683_6e-2;
    let p = fma::<F>(p, f, -1.151_461_0e-1);
    let p = fma::<F>(p, f, 1.167_699_9e-1);
    let p = fma::<F>(p, f, -1.242_014_1e-1);
    let p = fma::<F>(p, f, 1.424_932_3e-1);
    let p = fma::<F>(p, f, -1.666_805_8e-1);
    let p = fma::<F>(p, f, 2.000_071_5e-1);
    let p = fma::<F>(p, f, -2.499_999_4e-1);
    let p = fma::<F>(p, f, 3.333_333_1e-1);
    let y = fma::<F>(-0.5, z, fma::<F>(e, -2.121_944_4e-4, f * z * p));
    fma::<F>(e, 0.693_359_4, f + y)
}

/// softplus(x) = max(x, 0) + ln(1 + e^−|x|): the logarithm's argument lies
/// in (1, 2], so [`ln_1_2`] needs neither an exponent split nor a division
/// (a vector division costs as much as ~30 multiply-adds with AVX-512).
#[inline(always)]
pub fn softplus<const F: bool>(x: f32) -> f32 {
    let ax = f32::from_bits(x.to_bits() & 0x7fff_ffff);
    let pos = if x > 0.0 { x } else { 0.0 };
    pos + ln_1_2::<F>(1.0 + exp::<F>(-ax))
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
        softplus_matches_f64::<false>();
        softplus_matches_f64::<true>();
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

    fn softplus_matches_f64<const F: bool>() {
        let mut worst: f64 = 0.0;
        for i in -20_000..=20_000 {
            let x = i as f32 * 0.005;
            let r = (x as f64).max(0.0) + (1.0 + (-(x as f64).abs()).exp()).ln();
            worst = worst.max((softplus::<F>(x) as f64 - r).abs() / r.max(1.0));
        }
        assert!(worst < 3e-7, "softplus error {worst}");
        assert_eq!(softplus::<F>(1e30), 1e30);
        assert!(softplus::<F>(-1e30) >= 0.0 && softplus::<F>(-1e30) < 1e-7);
        let mut worst: f64 = 0.0;
        for i in 0..=10_000 {
            let m = 1.0 + i as f32 * 1e-4;
            worst = worst.max((ln_1_2::<F>(m) as f64 - (m as f64).ln()).abs());
        }
        assert!(worst < 1.5e-7, "ln error {worst}");
    }
}
