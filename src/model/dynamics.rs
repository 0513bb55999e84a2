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
use super::hinge::{self, StopPair};
use super::sim_params::SimParams;
use crate::lane::{Lane, LaneMask};

/// One batch's view of its [`SimParams`]: the record plus the per-lane
/// facts the branches test, derived once instead of at every evaluation.
#[derive(Clone, Copy, Debug)]
pub struct Wing<L: Lane> {
    pub p: SimParams<L>,
    /// Some lane has a stop hinge (stop_coef ≠ 0): evaluate the softplus pair.
    pub any_stop: bool,
    /// The softplus pair's per-simulation constants.
    pub stop_pair: StopPair<L>,
    /// Some lane has a root offset: evaluate cos φ for the yaw moment.
    pub any_offset: bool,
    /// Lanes with d = 0 (their yaw moment is the drag torque alone).
    pub no_offset: L::Mask,
    /// Lanes with ψ ≡ 0 (the 1-DOF model).
    pub rigid: L::Mask,
    /// Some lane is rigid: evaluate the 1-DOF arm (a division) too.
    pub any_rigid: bool,
    /// Model options (docs/model-options.md), each a per-lane mask and
    /// whether any lane has it: Dickinson's fits…
    pub dickinson: L::Mask,
    pub any_dickinson: bool,
    /// …the moving centre of pressure…
    pub cop_moving: L::Mask,
    pub any_cop_moving: bool,
    /// …and added mass (ρV₂ ≠ 0).
    pub added_mass: L::Mask,
    pub any_added_mass: bool,
}

impl<L: Lane> Wing<L> {
    /// Inlined into the SIMD level's `#[target_feature]` function (a
    /// refill builds one): outlined, it is baseline code (measured: 1.8 %
    /// of an auto sweep, its fused packs calling a software `fmaf`).
    #[inline(always)]
    pub fn new(p: SimParams<L>) -> Wing<L> {
        let zero = L::c(0.0);
        let no_offset = p.root_offset.eq(zero);
        let rigid = !p.rigid.eq(zero);
        let dickinson = !p.aero.eq(zero);
        let cop_moving = !p.cop_moving.eq(zero);
        let added_mass = !p.am_v2.eq(zero);
        Wing {
            p,
            any_stop: (!p.stop_coef.eq(zero)).any(),
            stop_pair: StopPair::new(&p),
            any_offset: (!no_offset).any(),
            no_offset,
            rigid,
            any_rigid: rigid.any(),
            dickinson,
            any_dickinson: dickinson.any(),
            cop_moving,
            any_cop_moving: cop_moving.any(),
            added_mass,
            any_added_mass: added_mass.any(),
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

/// The optional terms an evaluation computes, each when some lane needs it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Needs {
    /// The stop hinge's softplus pair.
    pub stop: bool,
    /// cos φ for the root offset's yaw moment.
    pub offset: bool,
    /// The rigid lanes' 1-DOF arm.
    pub rigid: bool,
    /// Dickinson's fits.
    pub dickinson: bool,
    /// The moving centre of pressure.
    pub cop_moving: bool,
    /// Added mass.
    pub added_mass: bool,
}

/// Which optional terms [`eval_with`] computes. [`AnyTerms`] asks the
/// batch at run time ([`Wing`]'s `any_*` flags, a branch per term per
/// evaluation); [`Plain`] fixes them at compile time for the default model
/// (paper fits, centre of pressure at c/4, no added mass, no root offset,
/// no rigid lane; the stop hinge's pair or not), so that the lane kernel's
/// step on that path has no branch left (`rk4::cycle` picks it per batch
/// with [`Plain::fits`]). Both compute the same numbers for a batch that
/// fits.
pub trait Terms: Copy {
    fn needs<L: Lane>(self, w: &Wing<L>) -> Needs;
}

/// The terms some lane of the batch needs, read from [`Wing`].
#[derive(Clone, Copy, Debug)]
pub struct AnyTerms;

impl Terms for AnyTerms {
    #[inline(always)]
    fn needs<L: Lane>(self, w: &Wing<L>) -> Needs {
        Needs {
            stop: w.any_stop,
            offset: w.any_offset,
            rigid: w.any_rigid,
            dickinson: w.any_dickinson,
            cop_moving: w.any_cop_moving,
            added_mass: w.any_added_mass,
        }
    }
}

/// The default model's terms, fixed at compile time: the stop hinge's
/// softplus pair when `STOP`, no other optional term.
#[derive(Clone, Copy, Debug)]
pub struct Plain<const STOP: bool>;

impl<const STOP: bool> Plain<STOP> {
    /// Whether the batch `w` needs exactly these terms.
    #[inline(always)]
    pub fn fits<L: Lane>(w: &Wing<L>) -> bool {
        AnyTerms.needs(w) == Plain::<STOP>.needs(w)
    }
}

impl<const STOP: bool> Terms for Plain<STOP> {
    #[inline(always)]
    fn needs<L: Lane>(self, _: &Wing<L>) -> Needs {
        Needs {
            stop: STOP,
            offset: false,
            rigid: false,
            dickinson: false,
            cop_moving: false,
            added_mass: false,
        }
    }
}

/// The right-hand side at state `y` under actuator torque `m_act` (µN·m):
/// the one definition every backend's Rust kernel instantiates (the WGSL
/// `eval` is its transcription). A rigid lane (ψ ≡ 0) takes the 1-DOF
/// model: φ̈ = Q_φ / I_s, ψ̈ = 0 — a select, both arms computed when any
/// lane is rigid.
#[inline(always)]
pub fn eval<L: Lane>(w: &Wing<L>, y: &State<L>, m_act: L) -> Eval<L> {
    eval_with(w, y, m_act, AnyTerms)
}

/// [`eval`] computing the optional terms `terms` says (the batch's own, or
/// fixed at compile time: [`Terms`]).
#[inline(always)]
pub fn eval_with<L: Lane, T: Terms>(w: &Wing<L>, y: &State<L>, m_act: L, terms: T) -> Eval<L> {
    let p = &w.p;
    let Needs {
        stop: any_stop,
        offset: any_offset,
        rigid: any_rigid,
        dickinson: any_dickinson,
        cop_moving: any_cop_moving,
        added_mass: any_added_mass,
    } = terms.needs(w);
    let [phi, psi, dphi, dpsi] = *y;
    let (sp, cp) = psi.sin_cos();
    let options_need_s = any_dickinson || any_cop_moving;
    let s = if options_need_s {
        L::select(dphi.lt(L::c(0.0)), L::c(-1.0), L::c(1.0))
    } else {
        L::c(1.0)
    };
    let k = aero::coefficients(any_dickinson, w.dickinson, sp, cp, psi, s);
    // ½ρP₂: fixed (c/4), or x̂_cp(α)·½ρ·c·S₂ in the moving lanes.
    let c_p2 = if any_cop_moving {
        L::select(w.cop_moving, aero::cop_moving(psi, s) * p.c_cs2, p.c_p2)
    } else {
        p.c_p2
    };
    // `a.mul_add(b, c)` is exactly `a * b + c` except in the FMA packs.
    let q = dphi * dphi.abs();
    let drag_torque = q * k.cd * p.c_s3;
    let q_phi = (-p.kt).mul_add(phi, m_act) - drag_torque;
    let pitch_moment = (-(p.c_q4 * dpsi)).mul_add(dpsi.abs(), q * k.cn * c_p2);
    let q_psi = -hinge::torque(p, &w.stop_pair, any_stop, psi) + pitch_moment;
    let ip_sc = p.inertia_pitch * sp * cp;
    let mut r1 = (-(p.inertia_cross * sp * dpsi))
        .mul_add(dpsi, (-(L::c(2.0) * ip_sc * dphi)).mul_add(dpsi, q_phi));
    let mut r2 = (ip_sc * dphi).mul_add(dphi, q_psi);
    let mut j = (p.inertia_pitch * sp).mul_add(sp, p.inertia_stroke);
    let (mut ic, mut ip) = (p.inertia_cross, p.inertia_pitch);
    if any_added_mass {
        added_mass_matrix(
            w,
            sp,
            cp,
            dphi * dpsi,
            [&mut r1, &mut r2, &mut j, &mut ic, &mut ip],
        );
    }
    let icc = ic * cp;
    let inv_det = L::c(1.0) / (-icc).mul_add(icc, j * ip);
    let mut ddphi = icc.mul_add(r2, ip * r1) * inv_det;
    let mut ddpsi = j.mul_add(r2, icc * r1) * inv_det;
    if any_rigid {
        ddphi = L::select(w.rigid, r1 / j, ddphi);
        ddpsi = L::select(w.rigid, L::c(0.0), ddpsi);
    }
    let mut lift = q * k.cl_signed * p.c_s2;
    let mut drag = q * k.cd * p.c_s2;
    let mut stroke_moment = drag_torque;
    if any_added_mass {
        // The added-mass loads (docs/model-options.md §3.3), from the
        // accelerations just solved for.
        let a_s = ddphi.mul_add(cp, -(dphi * dpsi * sp));
        let force = p.am_v1.mul_add(a_s, -(p.am_w0 * ddpsi));
        let moment = p.am_v2.mul_add(a_s, -(p.am_w1 * ddpsi));
        lift = L::select(w.added_mass, sp.mul_add(force, lift), lift);
        drag = L::select(w.added_mass, cp.mul_add(force, drag), drag);
        stroke_moment = L::select(w.added_mass, cp.mul_add(moment, drag_torque), drag_torque);
    }
    let yaw_moment = if any_offset {
        let with = (p.root_offset * phi.cos()).mul_add(drag, stroke_moment);
        L::select(w.no_offset, stroke_moment, with)
    } else {
        stroke_moment
    };
    Eval {
        dy: [dphi, dpsi, ddphi, ddpsi],
        loads: Loads {
            lift,
            drag,
            yaw_moment,
            power: m_act * dphi,
            power_aero: pitch_moment.mul_add(dpsi, -drag_torque * dphi),
        },
    }
}

/// Thin-plate added mass in the 2×2 system (docs/model-options.md §3.3):
/// J += ρV₂cos²ψ, I_c += ρW₁, I_p += ρW_p, and the normal acceleration's
/// velocity terms r₁ += ρV₂ sin ψ cos ψ φ̇ψ̇, r₂ −= ρW₁ sin ψ φ̇ψ̇, in the
/// lanes that have it (`[r1, r2, j, ic, ip]`).
#[inline(always)]
fn added_mass_matrix<L: Lane>(w: &Wing<L>, sp: L, cp: L, dphi_dpsi: L, m: [&mut L; 5]) {
    let p = &w.p;
    let [r1, r2, j, ic, ip] = m;
    let on = w.added_mass;
    *r1 = L::select(on, (p.am_v2 * sp * cp).mul_add(dphi_dpsi, *r1), *r1);
    *r2 = L::select(on, (-(p.am_w1 * sp)).mul_add(dphi_dpsi, *r2), *r2);
    *j = L::select(on, (p.am_v2 * cp).mul_add(cp, *j), *j);
    *ic = L::select(on, *ic + p.am_w1, *ic);
    *ip = L::select(on, *ip + p.am_wp, *ip);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::geometry::BladeElement;
    use crate::params::{AeroModel, HingeKind, Params, RHO};

    /// The residuals of MODEL.md §5's two Lagrange equations (the wing's
    /// own inertia) at state `y` for the accelerations of `e`, given the
    /// generalised forces Q_φ, Q_ψ.
    fn lagrange_residuals(
        p: &Params,
        y: &State<f64>,
        e: &Eval<f64>,
        qphi: f64,
        qpsi: f64,
    ) -> (f64, f64) {
        let [_, psi, dphi, dpsi] = *y;
        let (sp, cp) = (psi.sin(), psi.cos());
        let (a, b) = (e.dy[2], e.dy[3]);
        let j = p.inertia_stroke + p.inertia_pitch * sp * sp;
        let eq1 = j * a
            - p.inertia_cross * cp * b
            - (qphi
                - 2.0 * p.inertia_pitch * sp * cp * dphi * dpsi
                - p.inertia_cross * sp * dpsi * dpsi);
        let eq2 = -p.inertia_cross * cp * a + p.inertia_pitch * b
            - (qpsi + p.inertia_pitch * sp * cp * dphi * dphi);
        (eq1, eq2)
    }

    /// The explicit 2×2 solve satisfies both Lagrange equations.
    #[test]
    fn accelerations_satisfy_lagrange_equations() {
        let p = Params {
            hinge: HingeKind::Stop,
            ..Params::default()
        };
        let w = Wing::new(SimParams::new(&p, 256));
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
        let qpsi = -hinge::torque(&w.p, &w.stop_pair, true, psi) + 0.5 * RHO * q * cn * be.p2
            - 0.5 * RHO * p.crd * dpsi * dpsi.abs() * be.q4;
        let (eq1, eq2) = lagrange_residuals(&p, &y, &e, qphi, qpsi);
        assert!(eq1.abs() < 1e-10 && eq2.abs() < 1e-10, "{eq1} {eq2}");
        assert_eq!(e.dy[0], dphi);
        assert_eq!(e.dy[1], dpsi);
    }

    /// With added mass, the solve satisfies MODEL.md §5's equations plus
    /// the strip loads of docs/model-options.md §3.2, written here from the
    /// mid-chord acceleration (not from the mass-matrix form), and the
    /// loads include the added-mass force and stroke moment.
    #[test]
    fn added_mass_accelerations_satisfy_the_strip_equations() {
        let p = Params {
            added_mass: true,
            cop: crate::params::CopModel::Moving,
            ..Params::default()
        };
        let w = Wing::new(SimParams::new(&p, 256));
        let y = [0.3, 0.8, -2.0, 5.0];
        let m = 7.0;
        let e = eval(&w, &y, m);
        let [phi, psi, dphi, dpsi] = y;
        let (a, b) = (e.dy[2], e.dy[3]);
        let (sp, cp) = (psi.sin(), psi.cos());
        let be = BladeElement::rectangle(p.span, p.area);
        let c = be.chord;
        // Strip loads by quadrature: F_n = −m_a a_m at the mid-chord.
        let (n, mut qphi_am, mut qpsi_am, mut force) = (4000, 0.0, 0.0, 0.0);
        for i in 0..n {
            let dr = p.span / n as f64;
            let r = (i as f64 + 0.5) * dr;
            let m_a = std::f64::consts::PI * RHO * c * c / 4.0;
            let i_a = std::f64::consts::PI * RHO * c.powi(4) / 128.0;
            let a_m = r * (a * cp - dphi * dpsi * sp) - 0.5 * c * b;
            let f_n = -m_a * a_m;
            qphi_am += f_n * r * cp * dr;
            qpsi_am += (-0.5 * c * f_n - i_a * b) * dr;
            force += f_n * dr;
        }
        let q = dphi * dphi.abs();
        let cd = aero::cd_paper(psi);
        let cn = 1.8 * (2.0 * psi).sin() * sp + cd * cp;
        let alpha = std::f64::consts::FRAC_PI_2 + psi; // s = −1
        let p2 = (0.82 * alpha / std::f64::consts::PI + 0.05) * c * be.s2;
        let qphi = m - p.kt * phi - 0.5 * RHO * q * cd * be.s3 + qphi_am;
        let qpsi = -p.k0 * psi + 0.5 * RHO * q * cn * p2
            - 0.5 * RHO * p.crd * dpsi * dpsi.abs() * be.q4
            + qpsi_am;
        let (eq1, eq2) = lagrange_residuals(&p, &y, &e, qphi, qpsi);
        let scale = (p.inertia_stroke * a.abs()).max(1.0);
        assert!(
            eq1.abs() < 1e-6 * scale && eq2.abs() < 1e-6 * scale,
            "{eq1} {eq2}"
        );
        let drag = 0.5 * RHO * q * cd * be.s2 - cp * force;
        let lift = 0.5 * RHO * q * 1.8 * (2.0 * psi).sin() * be.s2 - sp * force;
        let yaw = 0.5 * RHO * q * cd * be.s3 - qphi_am;
        assert!((e.loads.drag - drag).abs() < 1e-6 * drag.abs().max(1e-3));
        assert!((e.loads.lift - lift).abs() < 1e-6 * lift.abs().max(1e-3));
        assert!((e.loads.yaw_moment - yaw).abs() < 1e-6 * yaw.abs().max(1e-3));
    }

    /// ρ → 0 removes every aerodynamic and added-mass term: with every
    /// option on and every ρ-scaled constant of the record scaled by ε, the
    /// accelerations tend to the wing's in vacuum (actuator, spring, hinge,
    /// its own inertia) and the loads vanish, linearly in ε.
    #[test]
    fn vanishing_air_density_leaves_the_wing_in_vacuum() {
        let p = Params {
            hinge: HingeKind::Stop,
            aero: AeroModel::Dickinson1999,
            cop: crate::params::CopModel::Moving,
            added_mass: true,
            ..Params::default()
        };
        let full = SimParams::new(&p, 256);
        let y = [0.3, 0.8, -2.0, 5.0];
        let m = 7.0;
        let vacuum = {
            let mut v = full;
            for c in [
                &mut v.c_s2,
                &mut v.c_s3,
                &mut v.c_p2,
                &mut v.c_q4,
                &mut v.c_cs2,
            ] {
                *c = 0.0;
            }
            for c in [
                &mut v.am_v2,
                &mut v.am_v1,
                &mut v.am_w1,
                &mut v.am_w0,
                &mut v.am_wp,
            ] {
                *c = 0.0;
            }
            eval(&Wing::new(v), &y, m)
        };
        let loads_of = |e: &Eval<f64>| {
            [
                e.loads.lift,
                e.loads.drag,
                e.loads.yaw_moment,
                e.loads.power_aero,
            ]
            .iter()
            .fold(0.0f64, |a, l| a.max(l.abs()))
        };
        let gap_of = |e: &Eval<f64>| {
            (0..4)
                .map(|i| (e.dy[i] - vacuum.dy[i]).abs())
                .fold(0.0, f64::max)
        };
        let at_full = eval(&Wing::new(full), &y, m);
        let (gap1, loads1) = (gap_of(&at_full).max(1.0), loads_of(&at_full));
        assert!(loads1 > 0.1, "the air does something at full density");
        let mut last = f64::INFINITY;
        for eps in [1e-3, 1e-6, 1e-9] {
            let mut s = full;
            for c in [
                &mut s.c_s2,
                &mut s.c_s3,
                &mut s.c_p2,
                &mut s.c_q4,
                &mut s.c_cs2,
            ] {
                *c *= eps;
            }
            for c in [
                &mut s.am_v2,
                &mut s.am_v1,
                &mut s.am_w1,
                &mut s.am_w0,
                &mut s.am_wp,
            ] {
                *c *= eps;
            }
            let w = Wing::new(s);
            assert!(w.any_added_mass && w.any_cop_moving && w.any_dickinson);
            let e = eval(&w, &y, m);
            let (gap, biggest) = (gap_of(&e), loads_of(&e));
            assert!(
                gap < 10.0 * eps * gap1 && biggest < 10.0 * eps * loads1,
                "ε {eps}: {gap} {biggest}"
            );
            assert!(gap < last);
            last = gap;
        }
        // The vacuum accelerations are the wing's own 2×2 solve.
        let (sp, cp) = (y[1].sin(), y[1].cos());
        let j = p.inertia_stroke + p.inertia_pitch * sp * sp;
        let r1 = m
            - p.kt * y[0]
            - 2.0 * p.inertia_pitch * sp * cp * y[2] * y[3]
            - p.inertia_cross * sp * y[3] * y[3];
        let r2 = -hinge::torque(&full, &StopPair::new(&full), true, y[1])
            + p.inertia_pitch * sp * cp * y[2] * y[2];
        let (a, b) = (vacuum.dy[2], vacuum.dy[3]);
        assert!((j * a - p.inertia_cross * cp * b - r1).abs() < 1e-10);
        assert!((-p.inertia_cross * cp * a + p.inertia_pitch * b - r2).abs() < 1e-10);
    }

    #[test]
    fn rigid_is_one_dof_with_cd_3_4() {
        let w = Wing::new(SimParams::new(&Params::default().rigid_twin(), 256));
        let y = [0.2, 0.0, 3.0, 0.0];
        let e = eval(&w, &y, 5.0);
        let be = BladeElement::rectangle(15.0, 54.0);
        let qphi = 5.0 - 36.0 * 0.2 - 0.5 * RHO * 9.0 * 3.4 * be.s3;
        assert!((e.dy[2] - qphi / 13.73).abs() < 1e-12);
        assert_eq!(e.dy[3], 0.0);
        assert!((e.loads.drag - 0.5 * RHO * 9.0 * 3.4 * be.s2).abs() < 1e-12);
        assert_eq!(e.loads.lift, 0.0);
    }

    /// The compile-time terms fit exactly the batches they were made for,
    /// and compute the same bits as the run-time flags there: stop and
    /// linear default wings in a 16-lane pack (mixed κ, f, some lanes
    /// linear in the stop batch), at states across the stroke.
    #[test]
    fn plain_terms_fit_the_default_model_and_give_the_same_bits() {
        use crate::lane::Pack;
        type P = Pack<16, true>;
        let wing = |f: &dyn Fn(usize) -> Params| {
            let sims: Vec<_> = (0..16).map(|i| SimParams::new(&f(i), 256)).collect();
            Wing::new(SimParams::gather::<P>(&sims))
        };
        let at = |i: usize| Params {
            kappa: 0.3 + 0.025 * i as f64,
            freq: (80.0 + 10.0 * i as f64) * 1e-3,
            ..Params::default()
        };
        let stop = wing(&|i| Params {
            hinge: if i % 3 == 0 {
                HingeKind::Linear
            } else {
                HingeKind::Stop
            },
            ..at(i)
        });
        let linear = wing(&at);
        assert!(Plain::<true>::fits(&stop) && !Plain::<false>::fits(&stop));
        assert!(Plain::<false>::fits(&linear) && !Plain::<true>::fits(&linear));
        let options: [&dyn Fn(usize) -> Params; 5] = [
            &|i| Params {
                hinge: HingeKind::Rigid,
                ..at(i)
            },
            &|i| Params {
                root_offset: if i == 5 { 1.0 } else { 0.0 },
                ..at(i)
            },
            &|i| Params {
                aero: AeroModel::Dickinson1999,
                ..at(i)
            },
            &|i| Params {
                cop: crate::params::CopModel::Moving,
                ..at(i)
            },
            &|i| Params {
                added_mass: i == 15,
                ..at(i)
            },
        ];
        for f in options {
            let w = wing(f);
            assert!(!Plain::<true>::fits(&w) && !Plain::<false>::fits(&w));
        }
        let bits = |e: &Eval<P>| {
            let l = &e.loads;
            let mut v: Vec<u32> = e.dy.iter().flat_map(|x| x.0.map(f32::to_bits)).collect();
            for x in [l.lift, l.drag, l.yaw_moment, l.power, l.power_aero] {
                v.extend(x.0.map(f32::to_bits));
            }
            v
        };
        for k in 0..50 {
            let t = k as f64 * 0.13;
            let y = [
                P::from_fn(|i| 0.9 * (t + i as f64).sin()),
                P::from_fn(|i| 1.2 * (1.7 * t - i as f64).cos()),
                P::from_fn(|i| 3.0 * (2.3 * t + 0.4 * i as f64).cos()),
                P::from_fn(|i| 20.0 * (0.7 * t - 0.3 * i as f64).sin()),
            ];
            let m = P::c(7.0 * t.cos());
            assert_eq!(
                bits(&eval(&stop, &y, m)),
                bits(&eval_with(&stop, &y, m, Plain::<true>))
            );
            assert_eq!(
                bits(&eval(&linear, &y, m)),
                bits(&eval_with(&linear, &y, m, Plain::<false>))
            );
        }
    }
}
