//! [`SimParams`]: the one per-simulation parameter struct of the kernel.
//!
//! Derived once from [`Params`] and the steps per cycle, in f64
//! (`SimParams<f64>`, the reference's numbers), then rounded once to the
//! lane type: `SimParams<f32>` is the `#[repr(C)]` record the WGSL reads
//! (binding 1, naga-checked in `gpu::layout`), and `SimParams<Pack<N>>` is N
//! of those records gathered lane-wise. Every kernel reads its constants
//! from here and nowhere else; the field list is written once (the macro
//! below), so the struct, the gather and the layout test cannot drift.
//!
//! Integers (n₁, N) and flags (rigid) are stored as exact small f32 values so
//! the record is one lane type throughout: the step loop compares the step
//! index with n₁ in floating point, exactly as the WGSL does.

use std::f64::consts::PI;

use super::drive::first_part_steps;
use super::geometry::BladeElement;
use crate::lane::Lane;
use crate::params::{AeroModel, CopModel, HingeKind, Params, RHO};

macro_rules! sim_params {
    ($( $(#[doc = $doc:literal])* $f:ident ),* $(,)?) => {
        /// Per-simulation constants of the kernel (see the module docs).
        /// Units: ms, rad, µN·m, mg·mm², mm; the ½ρ factors are folded in.
        #[repr(C)]
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct SimParams<T> {
            $( $(#[doc = $doc])* pub $f: T, )*
        }

        impl SimParams<f64> {
            /// The field names in storage order (the WGSL struct's members).
            pub const FIELDS: &'static [&'static str] = &[$(stringify!($f)),*];

            /// Lane i = simulation `sims[i]` rounded to the lane's element
            /// type; a partial vector repeats its last simulation.
            #[inline]
            pub fn gather<L: Lane>(sims: &[SimParams<f64>]) -> SimParams<L> {
                assert!(!sims.is_empty() && sims.len() <= L::LANES);
                let at = |i: usize| &sims[i.min(sims.len() - 1)];
                SimParams { $( $f: L::from_fn(|i| at(i).$f), )* }
            }
        }

        impl<L: Lane> SimParams<L> {
            /// Lane `i` becomes simulation `sim`, rounded as in
            /// [`SimParams::gather`] (a refilled lane; the others keep theirs).
            #[inline(always)]
            pub fn set_lane(&mut self, i: usize, sim: &SimParams<f64>) {
                $( self.$f.set_lane(i, <L::One as Lane>::c(sim.$f)); )*
            }
        }

        impl SimParams<f32> {
            /// (field name, byte offset) in storage order, for the naga test.
            pub fn offsets() -> Vec<(&'static str, usize)> {
                vec![$((stringify!($f), std::mem::offset_of!(SimParams<f32>, $f))),*]
            }
        }
    };
}

sim_params! {
    /// Step sizes h₁ = κT/n₁, h₂ = (1 − κ)T/(N − n₁) (ms).
    h1,
    h2,
    /// Phase advance per step π/n₁, π/(N − n₁) (rad).
    dtheta1,
    dtheta2,
    /// 1/T (1/ms): turns weighted sums into cycle means.
    inv_period,
    /// M_max (µN·m).
    mmax,
    /// k_t (µN·m/rad).
    kt,
    /// I_s, I_p, I_c (mg·mm²).
    inertia_stroke,
    inertia_pitch,
    inertia_cross,
    /// ½ρS₂: lift and drag force per φ̇|φ̇| (mN·ms²).
    c_s2,
    /// ½ρS₃: drag torque about the stroke axis per φ̇|φ̇| (µN·m·ms²).
    c_s3,
    /// ½ρP₂: aerodynamic pitch moment per φ̇|φ̇|.
    c_p2,
    /// ½ρ·C_rd·Q₄: rotational damping moment per ψ̇|ψ̇|.
    c_q4,
    /// Lateral root offset d (mm).
    root_offset,
    /// k₀ (µN·m/rad).
    k0,
    /// (k₂ − k₀)·w (µN·m); 0 for a linear or rigid hinge.
    stop_coef,
    /// ψ₀ (rad).
    psi0,
    /// 1/w (1/rad).
    inv_width,
    /// R (mm): scales yaw in the periodicity measure.
    span,
    /// Steps in the first part n₁ (an exact integer).
    n1,
    /// 1: ψ ≡ 0 (the 1-DOF model), else 0.
    rigid,
    /// Model options (docs/model-options.md). 1: Dickinson 1999 fits, 0: the paper's.
    aero,
    /// 1: Whitney & Wood's moving centre of pressure, 0: fixed at c/4.
    cop_moving,
    /// ½ρ·c·S₂: the pitch-moment factor of the moving centre of pressure,
    /// P₂ = x̂_cp(α)·c·S₂.
    c_cs2,
    /// ρV₂, ρV₁, ρW₁, ρW₀, ρW_p: thin-plate added mass (mg·mm², mg·mm,
    /// mg·mm², mg·mm, mg·mm²); all 0 when added mass is off.
    am_v2,
    am_v1,
    am_w1,
    am_w0,
    am_wp,
    /// RK4 steps per cycle N (an exact integer): the WGSL's step loop
    /// length, so one dispatch holds simulations at different counts.
    steps,
    /// Padding to a multiple of 16 bytes (0).
    _pad1,
}

const _: () = assert!(size_of::<SimParams<f32>>() == 128);

// SAFETY: `SimParams<f32>` is `repr(C)` with only `f32` fields (no padding),
// so every bit pattern is valid and it can be zeroed and cast to bytes.
unsafe impl bytemuck::Zeroable for SimParams<f32> {}
unsafe impl bytemuck::Pod for SimParams<f32> {}

impl SimParams<f64> {
    /// The constants of `p` at `steps` RK4 steps per cycle (p validated).
    pub fn new(p: &Params, steps: u32) -> SimParams<f64> {
        let be = BladeElement::rectangle(p.span, p.area);
        let half_rho = 0.5 * RHO;
        let stop_coef = match p.hinge {
            HingeKind::Stop => (p.stop_ratio - 1.0) * p.k0 * p.stop_width,
            HingeKind::Linear | HingeKind::Rigid => 0.0,
        };
        let flag = |on: bool| if on { 1.0 } else { 0.0 };
        let added = |integral: f64| if p.added_mass { RHO * integral } else { 0.0 };
        let n1 = first_part_steps(p.kappa, steps);
        let n2 = steps - n1;
        let t = p.period();
        SimParams {
            h1: p.kappa * t / n1 as f64,
            h2: (1.0 - p.kappa) * t / n2 as f64,
            dtheta1: PI / n1 as f64,
            dtheta2: PI / n2 as f64,
            inv_period: p.freq,
            mmax: p.mmax,
            kt: p.kt,
            inertia_stroke: p.inertia_stroke,
            inertia_pitch: p.inertia_pitch,
            inertia_cross: p.inertia_cross,
            c_s2: half_rho * be.s2,
            c_s3: half_rho * be.s3,
            c_p2: half_rho * be.p2,
            c_q4: half_rho * p.crd * be.q4,
            root_offset: p.root_offset,
            k0: p.k0,
            stop_coef,
            psi0: p.stop,
            inv_width: 1.0 / p.stop_width,
            span: p.span,
            n1: n1 as f64,
            rigid: if p.hinge == HingeKind::Rigid {
                1.0
            } else {
                0.0
            },
            aero: flag(p.aero == AeroModel::Dickinson1999),
            cop_moving: flag(p.cop == CopModel::Moving),
            c_cs2: half_rho * be.cs2,
            am_v2: added(be.v2),
            am_v1: added(be.v1),
            am_w1: added(be.w1),
            am_w0: added(be.w0),
            am_wp: added(be.wp),
            steps: steps as f64,
            _pad1: 0.0,
        }
    }

    /// The same constants rounded to a scalar lane type (f64 → f32 for the
    /// WGSL record and the scalar twin).
    pub fn cast<L: Lane>(&self) -> SimParams<L> {
        SimParams::gather(std::slice::from_ref(self))
    }
}

impl SimParams<f32> {
    /// The record the WGSL reads for `p` at `steps` steps per cycle.
    pub fn gpu(p: &Params, steps: u32) -> SimParams<f32> {
        SimParams::new(p, steps).cast()
    }
}

impl<L: Lane> SimParams<L> {
    /// Time of the start of step j within the cycle (ms), in lane 0, for traces.
    pub fn step_start_time(&self, j: u32) -> f64 {
        let (h1, h2, n1) = (self.h1.lane(0), self.h2.lane(0), self.n1.lane(0));
        let j = j as f64;
        if j <= n1 {
            j * h1
        } else {
            n1 * h1 + (j - n1) * h2
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lane::Pack;

    #[test]
    fn gather_puts_each_simulation_in_its_lane() {
        let a = SimParams::new(&Params::default(), 256);
        let b = SimParams::new(
            &Params {
                kappa: 0.37,
                hinge: HingeKind::Stop,
                ..Params::default()
            },
            256,
        );
        let g: SimParams<Pack<4>> = SimParams::gather(&[a, b]);
        assert_eq!(g.n1.0, [128.0, 95.0, 95.0, 95.0]);
        assert_eq!(g.h1.0[0], a.h1 as f32);
        assert_eq!(g.stop_coef.0[0], 0.0);
        assert_eq!(g.stop_coef.0[3], b.stop_coef as f32);
        let s: SimParams<f32> = b.cast();
        assert_eq!(s.c_q4, g.c_q4.0[1]);
        assert_eq!(
            SimParams::<f64>::FIELDS.len() * 4,
            size_of::<SimParams<f32>>()
        );
    }
}
