//! The translational quasi-steady model (MODEL.md §8; the paper's §II-A/B).
//!
//! A flat plate translating at steady speed ẋ on a linear hinge of
//! stiffness k₀ pitches until k₀ψ = F r_cp, F = ½ρAẋ² g(ψ), with
//! g(ψ) = sin ψ · 1.8 sin 2ψ + cos ψ · C_D(ψ). In the dimensionless speed
//! v = βẋ, β = √(ρ A r_cp / k₀), this is v² = 2ψ / g(ψ), which rises
//! monotonically from 0 to ∞ on [0, π/2): ψ(v) is a one-to-one inversion.
//!
//! Everything here is dimensionless unless stated (speeds are v = βẋ).

use crate::model::aero::{cd_paper, cl_paper, CD_AMP, CD_MEAN};
use std::f64::consts::{FRAC_PI_2, PI};

/// C_D of a rigid (vertical, ψ = 0) wing: the constant-C_D model's value.
pub use crate::model::aero::CD_RIGID;

/// ln 99: the logistic fit's offset, C_D_fit(0) = 3·0.99 + 0.4.
pub const LN_99: f64 = 4.59511985013459;

/// Normal-force factor g(ψ) = sin ψ · C_L(ψ) + cos ψ · C_D(ψ) (equation 6).
pub fn normal_force_factor(psi: f64) -> f64 {
    psi.sin() * cl_paper(psi) + psi.cos() * cd_paper(psi)
}

/// Dimensionless speed at which a linear hinge settles at ψ (rad): v = √(2ψ/g(ψ)).
pub fn speed_of_psi(psi: f64) -> f64 {
    (2.0 * psi / normal_force_factor(psi)).sqrt()
}

/// Pitch ψ(v) (rad, in [0, π/2)) at dimensionless speed v ≥ 0, by bisection
/// on the monotone v(ψ) to round-off.
pub fn psi_of_speed(v: f64) -> f64 {
    let v = v.abs();
    if v == 0.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0, FRAC_PI_2);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if speed_of_psi(mid) < v {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// C_D at steady dimensionless speed v (passive linear hinge).
pub fn cd_of_speed(v: f64) -> f64 {
    cd_paper(psi_of_speed(v))
}

/// C_L at steady dimensionless speed v (passive linear hinge).
pub fn cl_of_speed(v: f64) -> f64 {
    cl_paper(psi_of_speed(v))
}

/// Lift-to-drag ratio C_L/C_D at steady dimensionless speed v.
pub fn lift_to_drag_of_speed(v: f64) -> f64 {
    let psi = psi_of_speed(v);
    cl_paper(psi) / cd_paper(psi)
}

/// The pitch ψ* = ½ arccos(−CD_AMP/CD_MEAN) = ½ arccos(−1.5/1.9) that
/// maximises C_L/C_D (rad), the maximum L/D there, and the dimensionless
/// speed v* that reaches it.
pub fn max_lift_to_drag() -> (f64, f64, f64) {
    let psi = 0.5 * (-CD_AMP / CD_MEAN).acos();
    (psi, cl_paper(psi) / cd_paper(psi), speed_of_psi(psi))
}

/// H(V) = ∫₀^π C_D(V sin u) (V sin u)² du for a drag-coefficient law
/// `cd(speed)`, by composite Simpson on 512 intervals (the integrand is
/// smooth and symmetric about π/2).
pub fn drag_integral(v: f64, cd: &dyn Fn(f64) -> f64) -> f64 {
    let n = 512;
    let h = PI / n as f64;
    let f = |u: f64| {
        let w = v * u.sin();
        cd(w) * w * w
    };
    let mut s = f(0.0) + f(PI);
    for i in 1..n {
        let wgt = if i % 2 == 1 { 4.0 } else { 2.0 };
        s += wgt * f(i as f64 * h);
    }
    s * h / 3.0
}

/// Split-cycle mean drag (equations 11–12, up to a positive factor):
/// F̄(κ, U) = 2κ H(U/2κ) − 2(1 − κ) H(U/2(1 − κ)), for stroke velocity
/// amplitude U (dimensionless) and drag law `cd(speed)`.
pub fn mean_drag(kappa: f64, u: f64, cd: &dyn Fn(f64) -> f64) -> f64 {
    2.0 * kappa * drag_integral(u / (2.0 * kappa), cd)
        - 2.0 * (1.0 - kappa) * drag_integral(u / (2.0 * (1.0 - kappa)), cd)
}

/// F̄ with the passive linear hinge's C_D(v).
pub fn mean_drag_passive(kappa: f64, u: f64) -> f64 {
    mean_drag(kappa, u, &cd_of_speed)
}

/// Equation 14: with constant C_D, F̄ = C_D U² (π/4)(1 − 2κ)/(κ(1 − κ)).
pub fn mean_drag_constant_closed_form(kappa: f64, u: f64, cd: f64) -> f64 {
    cd * u * u * (PI / 4.0) * (1.0 - 2.0 * kappa) / (kappa * (1.0 - kappa))
}

/// ∂F̄/∂κ at κ = 0.5 by a central difference (h = 1e-4).
pub fn kappa_slope(u: f64, cd: &dyn Fn(f64) -> f64) -> f64 {
    let h = 1e-4;
    (mean_drag(0.5 + h, u, cd) - mean_drag(0.5 - h, u, cd)) / (2.0 * h)
}

/// The speeds `quasi-steady --speed` accepts (dimensionless v = β·ẋ): the
/// paper's are of order 1; beyond 10³ the hinge is flat (ψ = 90°) to
/// round-off.
pub const SPEED_RANGE: crate::params::Range = crate::params::Range::closed(0.0, 1.0e3);

/// F̄(κ, U)/U² = Ĥ(U/2κ)/2κ − Ĥ(U/2(1 − κ))/2(1 − κ) with
/// Ĥ(V) = H(V)/V² = ∫₀^π C_D(V sin u) sin²u du: the mean drag with U² taken
/// out, so that it neither underflows at small U nor overflows at large U.
fn mean_drag_over_u2(kappa: f64, u: f64, cd: &dyn Fn(f64) -> f64) -> f64 {
    let h_hat = |v: f64| {
        let n = 512;
        let h = PI / n as f64;
        let f = |x: f64| {
            let s = x.sin();
            cd(v * s) * s * s
        };
        let mut acc = f(0.0) + f(PI);
        for i in 1..n {
            let wgt = if i % 2 == 1 { 4.0 } else { 2.0 };
            acc += wgt * f(i as f64 * h);
        }
        acc * h / 3.0
    };
    h_hat(u / (2.0 * kappa)) / (2.0 * kappa)
        - h_hat(u / (2.0 * (1.0 - kappa))) / (2.0 * (1.0 - kappa))
}

/// Authority ratio of the translational model at velocity amplitude U:
/// ∂F̄/∂κ at κ = 0.5 with passive pitch, over the same slope with constant
/// C_D = 3.4 (which is −2π·3.4·U²). 1 = as a rigid wing, < 0 = reversed.
/// Computed with U² divided out analytically, so it is finite for every
/// finite U ≥ 0 (→ 1 as U → 0).
pub fn authority_ratio(u: f64) -> f64 {
    let h = 1e-4;
    let slope = (mean_drag_over_u2(0.5 + h, u, &cd_of_speed)
        - mean_drag_over_u2(0.5 - h, u, &cd_of_speed))
        / (2.0 * h);
    slope / (-2.0 * PI * CD_RIGID)
}

/// β = √(ρ A r_cp / k₀) (ms/mm = s/m) for area A (mm²), centre of pressure
/// r_cp (mm) and hinge stiffness k₀ (µN·m/rad); v = β·ẋ with ẋ in mm/ms.
pub fn beta(area: f64, r_cp: f64, k0: f64) -> f64 {
    (crate::params::RHO * area * r_cp / k0).sqrt()
}

/// The paper's logistic fit C_D(ẋ) = 3[1 − 1/(1 + exp(−ε(ẋ − ln 99/ε)))] + 0.4.
pub fn logistic_cd(xdot: f64, epsilon: f64) -> f64 {
    3.0 * (1.0 - 1.0 / (1.0 + (-(epsilon * xdot - LN_99)).exp())) + 0.4
}

/// Least-squares ε of the logistic fit to the passive C_D(βẋ) over
/// ẋ ∈ [0, xdot_max] (ẋ in mm/ms, 400 points), by golden-section search.
pub fn fit_logistic_epsilon(beta: f64, xdot_max: f64) -> f64 {
    let n = 400;
    let xs: Vec<f64> = (0..=n).map(|i| xdot_max * i as f64 / n as f64).collect();
    let target: Vec<f64> = xs.iter().map(|&x| cd_of_speed(beta * x)).collect();
    let cost = |eps: f64| -> f64 {
        xs.iter()
            .zip(&target)
            .map(|(&x, &t)| (logistic_cd(x, eps) - t).powi(2))
            .sum()
    };
    // ε·ẋ spans the fit's transition when ε ~ β (v ~ 1..10): bracket widely.
    let (mut a, mut b) = (1e-3 * beta.max(1e-12), 1e3 * beta.max(1e-12));
    let (la, lb) = (a.ln(), b.ln());
    let (mut la, mut lb) = (la, lb);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let mut c = lb - g * (lb - la);
    let mut d = la + g * (lb - la);
    for _ in 0..200 {
        if cost(c.exp()) < cost(d.exp()) {
            lb = d;
        } else {
            la = c;
        }
        c = lb - g * (lb - la);
        d = la + g * (lb - la);
    }
    a = la.exp();
    b = lb.exp();
    0.5 * (a + b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inversion_round_trips_and_is_monotone() {
        let mut last = -1.0;
        for i in 1..200 {
            let psi = i as f64 * FRAC_PI_2 / 200.0;
            let v = speed_of_psi(psi);
            assert!(v > last, "v(ψ) must rise monotonically");
            last = v;
            assert!((psi_of_speed(v) - psi).abs() < 1e-12);
        }
        assert_eq!(psi_of_speed(0.0), 0.0);
    }

    #[test]
    fn authority_ratio_is_finite_from_tiny_to_huge_speeds() {
        // The scaled form agrees with the textbook one where both are fine…
        for u in [0.3, 1.0, 2.5, 8.0] {
            let direct = kappa_slope(u, &cd_of_speed) / (-2.0 * PI * CD_RIGID * u * u);
            assert!((authority_ratio(u) - direct).abs() < 1e-9, "{u}");
        }
        // …and stays finite where U² under- or overflows: → 1 at U → 0 (C_D →
        // 3.4), and toward the flat plate's 0.4/3.4 at large U.
        for u in [0.0, 1e-300, 1e-160] {
            assert!((authority_ratio(u) - 1.0).abs() < 1e-6, "{u}");
        }
        for u in [1e3, 1e160, 1e300] {
            let r = authority_ratio(u);
            assert!(r.is_finite() && r.abs() < 1.0, "{u}: {r}");
        }
    }

    #[test]
    fn max_lift_to_drag_facts() {
        let (psi, ld, v) = max_lift_to_drag();
        assert!((psi.to_degrees() - 71.07).abs() < 0.01);
        assert!((ld - 1.5435).abs() < 1e-4);
        assert!((lift_to_drag_of_speed(v) - ld).abs() < 1e-9);
        // It is a maximum over speed.
        for dv in [-0.3, 0.3] {
            assert!(lift_to_drag_of_speed(v + dv) < ld);
        }
    }
}
