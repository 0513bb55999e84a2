//! Hinge restoring torque τ_h(ψ) (MODEL.md §3):
//!
//! τ_h = k₀ψ + stop_coef·[softplus((ψ − ψ₀)/w) − softplus((−ψ − ψ₀)/w)],
//!
//! with stop_coef = (k₂ − k₀)·w ([`SimParams`]); a linear hinge has
//! stop_coef = 0.
//!
//! The kernel evaluates the softplus pair D = softplus(u) − softplus(v)
//! (u = (|ψ| − ψ₀)/w, v = (−|ψ| − ψ₀)/w; D is odd in ψ, so it is computed
//! at |ψ| and signed) with one exp, one division and one logarithm
//! ([`Lane::ln_1p_ratio`], which takes the division). With p = e^−|u| and E² = e^−2ψ₀/w (a per-simulation constant,
//! [`StopPair`]), e^v = p·E² beyond the stop (u ≥ 0) and E²/p inside it, so
//!
//! D = max(u, 0) + ln(1 + r),  r = (p − e^v)/(1 + e^v) ∈ [0, 1],
//!
//! r = p(1 − E²)/(1 + pE²) beyond the stop, (p² − E²)/(p + E²) inside it.
//! Both exps' arguments are floored at −[`exp_floor`] (E's too, so at ψ = 0
//! p = E and p² − E² is exactly 0, whatever ψ₀/w): e^−floor is below a
//! quarter of the element type's ε, so the floor moves D by less than its
//! round-off, and it keeps p·E² a normal number (no subnormal slow path).
//! Twin: wing.wgsl `stop_pair` (`STOP_EXP_FLOOR`).

use super::sim_params::SimParams;
use crate::lane::Lane;

/// The floor of the exps' arguments for an element type of machine
/// epsilon `eps`: 18 for f32 (e^−18 ≈ 1.5·10⁻⁸ < ε/4, e^−54 a normal
/// f32), 38 for f64 (e^−38 ≈ 3.1·10⁻¹⁷ < ε/4).
pub const fn exp_floor(eps: f64) -> f64 {
    if eps > 1e-10 {
        18.0
    } else {
        38.0
    }
}

/// The per-simulation constants of the softplus pair, computed once per
/// batch (`dynamics::Wing`), not per evaluation.
#[derive(Clone, Copy, Debug)]
pub struct StopPair<L> {
    /// −floor (the exps' argument floor, [`exp_floor`]).
    pub floor: L,
    /// E² = e^−2ψ₀/w, ψ₀/w floored as p's exponent.
    pub e2: L,
    /// 1 − E².
    pub one_minus_e2: L,
}

impl<L: Lane> StopPair<L> {
    /// Inlined (with [`Wing::new`](crate::model::dynamics::Wing::new)) into
    /// the SIMD level's `#[target_feature]` function: an outlined copy is
    /// baseline code, whose fused packs call a software `fmaf`.
    #[inline(always)]
    pub fn new(p: &SimParams<L>) -> StopPair<L> {
        let floor = L::c(-exp_floor(L::EPS));
        let e = (-(p.psi0 * p.inv_width)).max(floor).exp();
        let e2 = e * e;
        StopPair {
            floor,
            e2,
            one_minus_e2: L::c(1.0) - e2,
        }
    }
}

/// Restoring torque at ψ (µN·m), odd in ψ. `stop` says whether any lane
/// has a stop hinge (a batch-uniform branch; lanes without one have
/// stop_coef = 0 and add nothing).
#[inline(always)]
pub fn torque<L: Lane>(p: &SimParams<L>, k: &StopPair<L>, stop: bool, psi: L) -> L {
    let tau = p.k0 * psi;
    if !stop {
        return tau;
    }
    let zero = L::c(0.0);
    let u = (psi.abs() - p.psi0) * p.inv_width;
    // In [−floor, 0] (−18 or −38): the clamp-free exp, the same value.
    let e = (-u.abs()).max(k.floor).exp_in_range();
    let beyond = zero.le(u);
    let num = L::select(beyond, e * k.one_minus_e2, e * e - k.e2);
    let den = L::select(beyond, e.mul_add(k.e2, L::c(1.0)), e + k.e2);
    let d = u.max(zero) + num.ln_1p_ratio(den);
    p.stop_coef.mul_add(L::select(psi.lt(zero), -d, d), tau)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{HingeKind, Params};

    fn stop_law(k0: f64, ratio: f64, psi0: f64, w: f64) -> SimParams<f64> {
        SimParams::new(
            &Params {
                hinge: HingeKind::Stop,
                k0,
                stop_ratio: ratio,
                stop: psi0,
                stop_width: w,
                ..Params::default()
            },
            256,
        )
    }

    /// The torque as the stop was written before the one-exp form: two
    /// softplus terms, in f64 with `ln_1p` (the independent truth).
    fn two_softplus(k0: f64, c: f64, psi0: f64, inv_w: f64, psi: f64) -> f64 {
        let sp = |x: f64| x.max(0.0) + (-x.abs()).exp().ln_1p();
        k0 * psi + c * (sp((psi - psi0) * inv_w) - sp((-psi - psi0) * inv_w))
    }

    /// ψ₀/w from 0.06 (a 5° stop 90° wide) through the floors (18, 38)
    /// to 1.2·10⁵, and ψ from 10⁻⁹ to π.
    fn laws() -> Vec<SimParams<f64>> {
        let mut out = Vec::new();
        for &(psi0_deg, w_deg) in &[
            (5.0, 90.0),
            (40.0, 20.0),
            (40.0, 1.0),
            (18.3, 1.0),
            (38.5, 1.0),
            (17.5, 1.0),
            (90.0, 0.1),
            (120.0, 1e-3),
        ] {
            out.push(stop_law(
                1.5,
                20.0,
                f64::to_radians(psi0_deg),
                f64::to_radians(w_deg),
            ));
        }
        out
    }

    fn angles() -> Vec<f64> {
        let mut out: Vec<f64> = (0..=4000)
            .map(|i| i as f64 * std::f64::consts::PI / 4000.0)
            .collect();
        out.extend([1e-9, 1e-6, 1e-3].iter());
        out.extend(out.clone().iter().map(|x| -x));
        out
    }

    /// The worst distance of the one-exp torque from the two-softplus f64
    /// truth (at the element type's rounded ψ, ψ₀, 1/w, k₀, stop_coef), in
    /// units of ε times the problem's own size
    /// k₀|ψ| + stop_coef·(1 + (|ψ| + ψ₀)/w) (the last term: the rounding of
    /// u = (|ψ| − ψ₀)/w, which the two-softplus form in the element type
    /// shares).
    fn agreement<L: Lane>() -> f64 {
        let mut truth: f64 = 0.0;
        for law in laws() {
            let lanes = SimParams::gather::<L>(&[law]);
            let pair = StopPair::new(&lanes);
            let (k0, c) = (lanes.k0.lane(0), lanes.stop_coef.lane(0));
            let (psi0, inv_w) = (lanes.psi0.lane(0), lanes.inv_width.lane(0));
            for &psi in &angles() {
                let x = L::c(psi);
                let got = torque(&lanes, &pair, true, x).lane(0);
                let psi = x.lane(0);
                let scale = (k0 * psi.abs() + c * (1.0 + (psi.abs() + psi0) * inv_w)) * L::EPS;
                let want = two_softplus(k0, c, psi0, inv_w, psi);
                truth = truth.max((got - want).abs() / scale);
                if psi == 0.0 {
                    assert_eq!(got, 0.0, "torque at ψ = 0");
                }
            }
        }
        truth
    }

    /// The one-exp form is the two-softplus torque to the element type's
    /// round-off, in f64, the f32 twin and both pack families.
    #[test]
    fn one_exp_pair_is_the_two_softplus_torque() {
        use crate::lane::Pack;
        for (name, truth) in [
            ("f64", agreement::<f64>()),
            ("f32", agreement::<f32>()),
            ("Pack<4, false>", agreement::<Pack<4, false>>()),
            ("Pack<4, true>", agreement::<Pack<4, true>>()),
        ] {
            assert!(truth < 4.0, "{name}: {truth} ε of scale off the truth");
        }
    }

    /// Odd in ψ; slope k₀ well below the stop and k₂ well above it; as w → 0
    /// the two-slope curve of the paper.
    #[test]
    fn two_slope_shape() {
        let (k0, r, psi0) = (1.5, 20.0, 40f64.to_radians());
        let law = stop_law(k0, r, psi0, 1f64.to_radians());
        let pair = StopPair::new(&law);
        let t = |p: f64| torque(&law, &pair, true, p);
        for &psi in &[0.1, 0.5, 0.9, 1.3] {
            assert!((t(psi) + t(-psi)).abs() < 1e-12);
        }
        let d = 1e-6;
        let slope = |p: f64| (t(p + d) - t(p - d)) / (2.0 * d);
        assert!((slope(0.3) / k0 - 1.0).abs() < 1e-6);
        assert!((slope(1.0) / (r * k0) - 1.0).abs() < 1e-6);
        let sharp = stop_law(k0, r, psi0, 1e-5);
        let psi = 1.0;
        let two_slope = k0 * psi0 + r * k0 * (psi - psi0);
        assert!((torque(&sharp, &StopPair::new(&sharp), true, psi) - two_slope).abs() < 1e-6);
        let lin = SimParams::new(
            &Params {
                k0,
                ..Params::default()
            },
            256,
        );
        assert_eq!(lin.stop_coef, 0.0);
        let pair = StopPair::new(&lin);
        assert_eq!(torque(&lin, &pair, true, 1.2), k0 * 1.2);
        assert_eq!(torque(&lin, &pair, false, 1.2), k0 * 1.2);
    }
}
