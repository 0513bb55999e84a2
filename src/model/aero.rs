//! Quasi-steady aerodynamic coefficients (MODEL.md §2).
//!
//! ψ is the hinge angle from the vertical and α = π/2 − s·ψ with s = sign(φ̇).
//! With the paper's fits the sign s drops out except through q = ½ρφ̇|φ̇|:
//! C_D(ψ) = 1.9 + 1.5 cos 2ψ, s·C_L = 1.8 sin 2ψ, C_N = s·C_L sin ψ + C_D cos ψ.
//! The fits' numbers are [`CD_MEAN`], [`CD_AMP`], [`CL_AMP`], here only: the
//! kernels, [`cd_paper`]/[`cl_paper`] and `quasi_steady` read them, and the
//! WGSL's twins are checked against them (`gpu::layout`).

use crate::lane::Lane;
use crate::params::AeroModel;

/// The paper's C_D fit, C_D(ψ) = CD_MEAN + CD_AMP·cos 2ψ: its mean…
pub const CD_MEAN: f64 = 1.9;
/// …and its amplitude.
pub const CD_AMP: f64 = 1.5;
/// The paper's C_L fit, C_L(ψ) = CL_AMP·sin 2ψ.
pub const CL_AMP: f64 = 1.8;
/// C_D of a rigid (vertical, ψ = 0) wing, CD_MEAN + CD_AMP = 3.4: the
/// constant-C_D model's value.
pub const CD_RIGID: f64 = CD_MEAN + CD_AMP;

/// Coefficients at one pitch angle, in the forms the equations of motion use.
#[derive(Clone, Copy, Debug)]
pub struct Coefficients<T> {
    /// s·C_L(α): lift is q·(s·C_L)·S₂ with q = ½ρφ̇|φ̇|.
    pub cl_signed: T,
    /// C_D(α), always > 0.
    pub cd: T,
    /// Normal-force coefficient C_N = C_L cos α + C_D sin α (MODEL.md §2).
    pub cn: T,
}

/// The paper's coefficients from sin ψ and cos ψ, in the kernel's operation
/// order (`shaders/wing.wgsl`, `eval`): no transcendental beyond the
/// caller's sin and cos.
#[inline(always)]
pub fn paper<T: Lane>(sp: T, cp: T) -> Coefficients<T> {
    let cos2 = (-sp).mul_add(sp, cp * cp);
    let cd = T::c(CD_AMP).mul_add(cos2, T::c(CD_MEAN));
    let cl_signed = T::c(2.0 * CL_AMP) * sp * cp;
    let cn = cl_signed.mul_add(sp, cd * cp);
    Coefficients { cl_signed, cd, cn }
}

/// Dickinson et al. (1999) fits: C_L = 0.225 + 1.58 sin(2.13α − 7.2°),
/// C_D = 1.92 − 1.55 cos(2.04α − 9.82°), α in degrees inside the sine.
/// `s` is sign(φ̇) (±1).
#[inline(always)]
pub fn dickinson<T: Lane>(sp: T, cp: T, psi: T, s: T) -> Coefficients<T> {
    let deg = T::c(180.0 / std::f64::consts::PI);
    let rad = T::c(std::f64::consts::PI / 180.0);
    let alpha_deg = (T::c(std::f64::consts::FRAC_PI_2) - s * psi) * deg;
    let cl = T::c(0.225) + T::c(1.58) * ((T::c(2.13) * alpha_deg - T::c(7.2)) * rad).sin();
    let cd = T::c(1.92) - T::c(1.55) * ((T::c(2.04) * alpha_deg - T::c(9.82)) * rad).cos();
    // cos α = s·sin ψ, sin α = cos ψ.
    let cn = cl * s * sp + cd * cp;
    Coefficients {
        cl_signed: s * cl,
        cd,
        cn,
    }
}

/// Coefficients of either model. `dphi` gives the sign s for Dickinson's.
#[inline(always)]
pub fn coefficients<T: Lane>(model: AeroModel, sp: T, cp: T, psi: T, dphi: T) -> Coefficients<T> {
    match model {
        AeroModel::Paper => paper(sp, cp),
        AeroModel::Dickinson1999 => {
            let s = T::select(dphi.lt(T::c(0.0)), T::c(-1.0), T::c(1.0));
            dickinson(sp, cp, psi, s)
        }
    }
}

/// C_D of the paper's fit at pitch ψ (rad).
pub fn cd_paper(psi: f64) -> f64 {
    CD_MEAN + CD_AMP * (2.0 * psi).cos()
}

/// C_L of the paper's fit for a wing pitched by ψ ≥ 0 against the flow.
pub fn cl_paper(psi: f64) -> f64 {
    CL_AMP * (2.0 * psi).sin()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sin/cos forms equal the α forms of equations 3–4 for both stroke signs.
    #[test]
    fn paper_forms_match_alpha_forms() {
        for i in 0..=40 {
            let psi = -1.5 + 3.0 * i as f64 / 40.0;
            for s in [-1.0, 1.0] {
                let alpha: f64 = std::f64::consts::FRAC_PI_2 - s * psi;
                let cl = 1.8 * (2.0 * alpha).sin();
                let cd = 1.9 - 1.5 * (2.0 * alpha).cos();
                let cn = cl * alpha.cos() + cd * alpha.sin();
                let k = paper(psi.sin(), psi.cos());
                assert!((k.cd - cd).abs() < 1e-12);
                assert!((k.cl_signed - s * cl).abs() < 1e-12);
                assert!((k.cn - cn).abs() < 1e-12);
            }
        }
        assert!((cd_paper(0.0) - 3.4).abs() < 1e-15);
        assert_eq!(CD_RIGID, 3.4, "the rigid wing's C_D, bit for bit");
        assert_eq!(2.0 * CL_AMP, 3.6);
        assert!((cd_paper(std::f64::consts::FRAC_PI_2) - 0.4).abs() < 1e-15);
    }

    /// Dickinson's fits are evaluated with α in degrees: at α = 45° C_L ≈ 1.8.
    #[test]
    fn dickinson_uses_degrees() {
        let psi = std::f64::consts::FRAC_PI_4;
        let k = dickinson(psi.sin(), psi.cos(), psi, 1.0);
        let cl = 0.225 + 1.58 * ((2.13f64 * 45.0 - 7.2).to_radians()).sin();
        assert!((k.cl_signed - cl).abs() < 1e-12);
        assert!(k.cl_signed > 1.7 && k.cl_signed < 1.85);
        // Mirror symmetry: the other stroke direction flips lift's sign convention.
        let m = dickinson((-psi).sin(), (-psi).cos(), -psi, -1.0);
        assert!((m.cl_signed + k.cl_signed).abs() < 1e-12);
        assert!((m.cd - k.cd).abs() < 1e-12);
    }
}
