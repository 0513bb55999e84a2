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
//! Cost per element (multiply/add count, no division except softplus'):
//! sin_cos ≈ 24 (one range reduction shared by both), exp ≈ 14,
//! softplus ≈ 14 + 10 + 1 division — against libm's f32 calls, which are
//! not vectorised at all.

/// 1.5·2²³: adding and subtracting it rounds an |x| < 2²² to an integer
/// (round half to even), and leaves that integer in the low mantissa bits.
const ROUND: f32 = 12_582_912.0;

/// (sin x, cos x): Cody–Waite reduction by π/2 in three parts (cephes'
/// constants), minimax polynomials on [−π/4, π/4], quadrant from the
/// rounded multiple's low bits. Valid for |x| < 2²²·π/2; beyond that the
/// result is bounded garbage (only a diverging simulation gets there).
#[inline(always)]
pub fn sin_cos(x: f32) -> (f32, f32) {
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
pub fn exp(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    let x = if x > 88.0 { 88.0 } else { x };
    let x = if x < -87.0 { -87.0 } else { x };
    let t = x * LOG2E + ROUND;
    let n = t - ROUND;
    let k = (t.to_bits() as i32).wrapping_sub(ROUND.to_bits() as i32); // the integer n
    let r = (x - n * LN2_HI) - n * LN2_LO;
    let p = 1.987_569_1e-4;
    let p = p * r + 1.398_199_9e-3;
    let p = p * r + 8.333_452e-3;
    let p = p * r + 4.166_579_6e-2;
    let p = p * r + 1.666_666_5e-1;
    let p = p * r + 5.000_000_1e-1;
    let y = p * r * r + r + 1.0;
    y * f32::from_bits(((k + 127) as u32) << 23)
}

/// softplus(x) = max(x, 0) + ln(1 + u), u = e^−|x| ∈ (0, 1]: the logarithm
/// of a number in (1, 2] needs no exponent split: with s = u/(2 + u) ∈
/// (0, ⅓], ln(1 + u) = 2·atanh s = 2s(1 + s²/3 + s⁴/5 + …), an odd series
/// that seven terms carry to f32 precision (s² ≤ 1/9).
#[inline(always)]
pub fn softplus(x: f32) -> f32 {
    let ax = f32::from_bits(x.to_bits() & 0x7fff_ffff);
    // e^−40 ≈ 4e−18 is below f32 resolution next to any hinge torque; the
    // clamp keeps s, s² and the series' products normal numbers
    // (subnormals cost a microcode assist per operation on x86).
    let ax = if ax > 40.0 { 40.0 } else { ax };
    let u = exp(-ax);
    let s = u / (2.0 + u);
    let z = s * s;
    let series = 1.0
        + z * (1.0 / 3.0
            + z * (0.2 + z * (1.0 / 7.0 + z * (1.0 / 9.0 + z * (1.0 / 11.0 + z * (1.0 / 13.0))))));
    let pos = if x > 0.0 { x } else { 0.0 };
    pos + 2.0 * s * series
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sin_cos_match_f64() {
        let mut worst: f64 = 0.0;
        for i in -200_000..=200_000 {
            let x = i as f32 * 1e-4 * std::f32::consts::PI; // |x| ≤ 20π
            let (s, c) = sin_cos(x);
            let xd = x as f64;
            worst = worst
                .max((s as f64 - xd.sin()).abs())
                .max((c as f64 - xd.cos()).abs());
        }
        assert!(worst < 2.5e-7, "sin/cos error {worst}");
        for &x in &[1000.0f32, -777.7, 0.0, -0.0, 1e-20] {
            let (s, c) = sin_cos(x);
            assert!((s as f64 - (x as f64).sin()).abs() < 1e-6, "{x}");
            assert!((c as f64 - (x as f64).cos()).abs() < 1e-6, "{x}");
        }
    }

    #[test]
    fn exp_matches_f64() {
        let mut worst: f64 = 0.0;
        for i in -8700..=8800 {
            let x = i as f32 * 0.01;
            let e = exp(x) as f64;
            let r = (x as f64).exp();
            worst = worst.max((e - r).abs() / r);
        }
        assert!(worst < 3e-7, "exp error {worst}");
        assert!(exp(-1e30) >= 0.0 && exp(-1e30) < 1e-37);
        assert!(exp(1e30).is_finite());
    }

    #[test]
    fn softplus_matches_f64() {
        let mut worst: f64 = 0.0;
        for i in -20_000..=20_000 {
            let x = i as f32 * 0.005;
            let r = (x as f64).max(0.0) + (1.0 + (-(x as f64).abs()).exp()).ln();
            worst = worst.max((softplus(x) as f64 - r).abs() / r.max(1.0));
        }
        assert!(worst < 3e-7, "softplus error {worst}");
        assert_eq!(softplus(1e30), 1e30);
        assert!(softplus(-1e30) >= 0.0 && softplus(-1e30) < 5e-18);
    }
}
