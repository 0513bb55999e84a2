//! Hinge restoring torque τ_h(ψ) (MODEL.md §3), in the form the kernel
//! evaluates:
//!
//! τ_h = k₀ψ + stop_coef·[softplus((ψ − ψ₀)/w) − softplus((−ψ − ψ₀)/w)],
//!
//! with stop_coef = (k₂ − k₀)·w ([`SimParams`]); a linear hinge has
//! stop_coef = 0. softplus is [`Lane::softplus`]: libm's in f64/f32, a
//! polynomial in the SIMD lanes (`lane::math::softplus`).

use super::sim_params::SimParams;
use crate::lane::Lane;

/// Restoring torque at ψ (µN·m), odd in ψ. `stop` says whether any lane
/// has a stop hinge (a batch-uniform branch; lanes without one have
/// stop_coef = 0 and add nothing).
#[inline(always)]
pub fn torque<L: Lane>(p: &SimParams<L>, stop: bool, psi: L) -> L {
    let mut tau = p.k0 * psi;
    if stop {
        let a = ((psi - p.psi0) * p.inv_width).softplus();
        let b = ((-psi - p.psi0) * p.inv_width).softplus();
        tau = p.stop_coef.mul_add(a - b, tau);
    }
    tau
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

    #[test]
    fn softplus_is_stable_and_exact() {
        assert_eq!(1000.0f64.softplus(), 1000.0);
        assert!((-1000.0f64).softplus() >= 0.0 && (-1000.0f64).softplus() < 1e-300);
        assert!((0.3f64.softplus() - (1.0 + 0.3f64.exp()).ln()).abs() < 1e-15);
        assert!(500.0f32.softplus().is_finite());
    }

    /// Odd in ψ; slope k₀ well below the stop and k₂ well above it; as w → 0
    /// the two-slope curve of the paper.
    #[test]
    fn two_slope_shape() {
        let (k0, r, psi0) = (1.5, 20.0, 40f64.to_radians());
        let law = stop_law(k0, r, psi0, 1f64.to_radians());
        let t = |p: f64| torque(&law, true, p);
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
        assert!((torque(&sharp, true, psi) - two_slope).abs() < 1e-6);
        let lin = SimParams::new(
            &Params {
                k0,
                ..Params::default()
            },
            256,
        );
        assert_eq!(lin.stop_coef, 0.0);
        assert_eq!(torque(&lin, true, 1.2), k0 * 1.2);
        assert_eq!(torque(&lin, false, 1.2), k0 * 1.2);
    }
}
