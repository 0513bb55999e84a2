//! Equations of motion (MODEL.md §5): the 2-DOF stroke–pitch right-hand side
//! and the rigid 1-DOF model, plus the loads reported per sample.
//!
//! State y = (φ, ψ, φ̇, ψ̇). With q = ½ρφ̇|φ̇| and J(ψ) = I_s + I_p sin²ψ:
//!
//! ```text
//! Q_φ = M_act − k_t φ − q C_D S₃
//! Q_ψ = −τ_h(ψ) + q C_N P₂ − ½ρ C_rd ψ̇|ψ̇| Q₄
//!  J φ̈ − I_c cos ψ ψ̈ = Q_φ − 2 I_p sin ψ cos ψ φ̇ ψ̇ − I_c sin ψ ψ̇²
//! −I_c cos ψ φ̈ + I_p ψ̈ = Q_ψ + I_p sin ψ cos ψ φ̇²
//! ```
//!
//! The ½ρ factors are folded into the constants once per simulation
//! ([`SimParams`]); `shaders/wing.wgsl`'s `eval` is this function
//! transcribed, in the same operation order.

use super::aero;
use super::hinge;
use super::sim_params::SimParams;
use crate::lane::{Lane, LaneMask};
use crate::params::AeroModel;

/// One batch's view of its [`SimParams`]: the record plus what is uniform
/// over the batch (the coefficient fits) and the per-lane facts the
/// branches test, derived once instead of at every evaluation.
#[derive(Clone, Copy, Debug)]
pub struct Wing<L: Lane> {
    pub p: SimParams<L>,
    /// Coefficient fits (the GPU and SIMD kernels have the paper's only).
    pub aero: AeroModel,
    /// Some lane has a stop hinge (stop_coef ≠ 0): evaluate the softplus pair.
    pub any_stop: bool,
    /// Some lane has a root offset: evaluate cos φ for the yaw moment.
    pub any_offset: bool,
    /// Lanes with d = 0 (their yaw moment is the drag torque alone).
    pub no_offset: L::Mask,
    /// Lanes with ψ ≡ 0 (the 1-DOF model).
    pub rigid: L::Mask,
    /// Some lane is rigid: evaluate the 1-DOF arm (a division) too.
    pub any_rigid: bool,
}

impl<L: Lane> Wing<L> {
    pub fn new(p: SimParams<L>, aero: AeroModel) -> Wing<L> {
        let zero = L::c(0.0);
        let no_offset = p.root_offset.eq(zero);
        let rigid = !p.rigid.eq(zero);
        Wing {
            p,
            aero,
            any_stop: (!p.stop_coef.eq(zero)).any(),
            any_offset: (!no_offset).any(),
            no_offset,
            rigid,
            any_rigid: rigid.any(),
        }
    }
}

/// State (φ, ψ, φ̇, ψ̇) in rad and rad/ms.
pub type State<T> = [T; 4];

/// Loads of one wing at one instant.
#[derive(Clone, Copy, Debug)]
pub struct Loads<T> {
    /// Lift L (mN).
    pub lift: T,
    /// Drag along the stroke, signed with the motion, D (mN).
    pub drag: T,
    /// Yaw moment about the body's vertical axis M_z (µN·m).
    pub yaw_moment: T,
    /// Actuator power M_act·φ̇ (mW).
    pub power: T,
    /// Power of aerodynamic and damping forces (mW).
    pub power_aero: T,
}

/// One evaluation of the right-hand side: dy/dt and the loads at y.
#[derive(Clone, Copy, Debug)]
pub struct Eval<T> {
    pub dy: State<T>,
    pub loads: Loads<T>,
}

/// The right-hand side at state `y` under actuator torque `m_act` (µN·m):
/// the one definition every backend's Rust kernel instantiates (the WGSL
/// `eval` is its transcription). A rigid lane (ψ ≡ 0) takes the 1-DOF
/// model: φ̈ = Q_φ / I_s, ψ̈ = 0 — a select, both arms computed when any
/// lane is rigid.
#[inline(always)]
pub fn eval<L: Lane>(w: &Wing<L>, y: &State<L>, m_act: L) -> Eval<L> {
    let p = &w.p;
    let [phi, psi, dphi, dpsi] = *y;
    let (sp, cp) = psi.sin_cos();
    let k = aero::coefficients(w.aero, sp, cp, psi, dphi);
    // `a.mul_add(b, c)` is exactly `a * b + c` except in the FMA packs.
    let q = dphi * dphi.abs();
    let drag_torque = q * k.cd * p.c_s3;
    let q_phi = (-p.kt).mul_add(phi, m_act) - drag_torque;
    let pitch_moment = (-(p.c_q4 * dpsi)).mul_add(dpsi.abs(), q * k.cn * p.c_p2);
    let q_psi = -hinge::torque(p, w.any_stop, psi) + pitch_moment;
    let ip_sc = p.inertia_pitch * sp * cp;
    let r1 = (-(p.inertia_cross * sp * dpsi))
        .mul_add(dpsi, (-(L::c(2.0) * ip_sc * dphi)).mul_add(dpsi, q_phi));
    let r2 = (ip_sc * dphi).mul_add(dphi, q_psi);
    let j = (p.inertia_pitch * sp).mul_add(sp, p.inertia_stroke);
    let icc = p.inertia_cross * cp;
    let inv_det = L::c(1.0) / (-icc).mul_add(icc, j * p.inertia_pitch);
    let mut ddphi = icc.mul_add(r2, p.inertia_pitch * r1) * inv_det;
    let mut ddpsi = j.mul_add(r2, icc * r1) * inv_det;
    if w.any_rigid {
        ddphi = L::select(w.rigid, r1 / j, ddphi);
        ddpsi = L::select(w.rigid, L::c(0.0), ddpsi);
    }
    let drag = q * k.cd * p.c_s2;
    let yaw_moment = if w.any_offset {
        let with = (p.root_offset * phi.cos()).mul_add(drag, drag_torque);
        L::select(w.no_offset, drag_torque, with)
    } else {
        drag_torque
    };
    Eval {
        dy: [dphi, dpsi, ddphi, ddpsi],
        loads: Loads {
            lift: q * k.cl_signed * p.c_s2,
            drag,
            yaw_moment,
            power: m_act * dphi,
            power_aero: pitch_moment.mul_add(dpsi, -drag_torque * dphi),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::geometry::BladeElement;
    use crate::params::{HingeKind, Params, RHO};

    /// The explicit 2×2 solve satisfies both Lagrange equations.
    #[test]
    fn accelerations_satisfy_lagrange_equations() {
        let p = Params {
            hinge: HingeKind::Stop,
            ..Params::default()
        };
        let w = Wing::new(SimParams::new(&p, 256), AeroModel::Paper);
        let y = [0.3, 0.8, -2.0, 5.0];
        let m = 7.0;
        let e = eval(&w, &y, m);
        let [phi, psi, dphi, dpsi] = y;
        let (sp, cp) = (psi.sin(), psi.cos());
        let q = dphi * dphi.abs();
        let cd = aero::cd_paper(psi);
        let cn = 1.8 * (2.0 * psi).sin() * sp + cd * cp;
        let be = BladeElement::rectangle(p.span, p.area);
        let qphi = m - p.kt * phi - 0.5 * RHO * q * cd * be.s3;
        let qpsi = -hinge::torque(&w.p, true, psi) + 0.5 * RHO * q * cn * be.p2
            - 0.5 * RHO * p.crd * dpsi * dpsi.abs() * be.q4;
        let j = p.inertia_stroke + p.inertia_pitch * sp * sp;
        let (a, b) = (e.dy[2], e.dy[3]);
        let eq1 = j * a
            - p.inertia_cross * cp * b
            - (qphi
                - 2.0 * p.inertia_pitch * sp * cp * dphi * dpsi
                - p.inertia_cross * sp * dpsi * dpsi);
        let eq2 = -p.inertia_cross * cp * a + p.inertia_pitch * b
            - (qpsi + p.inertia_pitch * sp * cp * dphi * dphi);
        assert!(eq1.abs() < 1e-10 && eq2.abs() < 1e-10, "{eq1} {eq2}");
        assert_eq!(e.dy[0], dphi);
        assert_eq!(e.dy[1], dpsi);
    }

    #[test]
    fn rigid_is_one_dof_with_cd_3_4() {
        let w = Wing::new(
            SimParams::new(&Params::default().rigid_twin(), 256),
            AeroModel::Paper,
        );
        let y = [0.2, 0.0, 3.0, 0.0];
        let e = eval(&w, &y, 5.0);
        let be = BladeElement::rectangle(15.0, 54.0);
        let qphi = 5.0 - 36.0 * 0.2 - 0.5 * RHO * 9.0 * 3.4 * be.s3;
        assert!((e.dy[2] - qphi / 13.73).abs() < 1e-12);
        assert_eq!(e.dy[3], 0.0);
        assert!((e.loads.drag - 0.5 * RHO * 9.0 * 3.4 * be.s2).abs() < 1e-12);
        assert_eq!(e.loads.lift, 0.0);
    }
}
