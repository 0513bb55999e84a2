//! Host mirrors of the structs in `shaders/wing.wgsl`, byte for byte.
//!
//! Every struct is `#[repr(C)]` + [`bytemuck::Pod`], has its padding spelled
//! out, and a compile-time size check. A test parses the shader with naga and
//! checks every member offset against these (`tests` below), so a change on
//! one side that is not made on the other fails `cargo test` without a GPU.

use bytemuck::{Pod, Zeroable};

use crate::params::Numerics;
use crate::summary::{Status, Summary};

/// Batch-wide settings of one dispatch. Mirrors WGSL `Job` (uniform, binding 0).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct Job {
    /// Simulations in this chunk (the kernel's bounds guard).
    pub n: u32,
    /// RK4 steps per cycle N.
    pub steps: u32,
    /// Cycles each running simulation advances in this dispatch.
    pub cycles: u32,
    /// 1: auto transient, 0: fixed `transient` cycles.
    pub auto_transient: u32,
    /// Fixed transient cycles n_tr (auto: 0).
    pub transient: u32,
    /// Auto: the most transient cycles n_cap.
    pub max_transient: u32,
    /// Settling tolerance ε_s.
    pub settle_tol: f32,
    /// Periodicity threshold (dimensionless).
    pub periodic_tol: f32,
    /// Window length and first half (cycles) for period k = 1..4.
    pub wins: [f32; 4],
    pub halves: [f32; 4],
}
const _: () = assert!(size_of::<Job>() == 64);

impl Job {
    /// The job of one dispatch advancing a chunk of `n` simulations by up
    /// to `cycles` cycles.
    pub fn new(num: &Numerics, n: u32, cycles: u32) -> Job {
        let win = |k: u32| num.window(k) as f32;
        let half = |k: u32| (num.window(k) / 2) as f32;
        Job {
            n,
            steps: num.steps,
            cycles,
            auto_transient: num.transient.fixed().is_none() as u32,
            transient: num.transient.fixed().unwrap_or(0),
            max_transient: num.max_transient,
            settle_tol: num.settle_tol as f32,
            periodic_tol: num.periodic_tol as f32,
            wins: [win(1), win(2), win(3), win(4)],
            halves: [half(1), half(2), half(3), half(4)],
        }
    }
}

/// Per-simulation constants: the kernel's one parameter record,
/// [`SimParams<f32>`](crate::model::sim_params::SimParams), which the CPU
/// kernels read too. Mirrors WGSL `SimParams` (storage, read, binding 1).
pub type SimParams = crate::model::sim_params::SimParams<f32>;

/// Sums over a cycle or over cycles of their means, and extrema. Mirrors
/// WGSL `Acc` (twin: `rk4::CycleAcc`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct Acc {
    pub lift: f32,
    pub drag_abs: f32,
    pub yaw_moment: f32,
    pub power: f32,
    pub power_aero: f32,
    pub phi: f32,
    pub psi_abs: f32,
    pub phi_max: f32,
    pub phi_min: f32,
    pub psi_max: f32,
}
const _: () = assert!(size_of::<Acc>() == 40);

/// What survives between dispatches; only the GPU reads and writes it (the
/// host clears it at chunk start: status 0 = not started). Mirrors WGSL
/// `SimState` (storage, read_write, binding 2; twin: `rk4::Track`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct SimState {
    /// State (φ, ψ, φ̇, ψ̇).
    pub y: [f32; 4],
    /// Cycle-start states of the last 4 boundaries, newest first.
    pub hist: [[f32; 4]; 4],
    /// `dist[k − 1][j]`: Dₖ at boundary n − 1 − j.
    pub dist: [[f32; 4]; 4],
    /// Signatures of the last cycles, newest first.
    pub sig: [[f32; 4]; 4],
    pub y_start: [f32; 4],
    pub y_mid: [f32; 4],
    /// What settling left of (lift, drag_abs, yaw, phi_pp).
    pub tail: [f32; 4],
    /// Window halves.
    pub a: Acc,
    pub b: Acc,
    /// 0 transient, 1 averaging.
    pub mode: f32,
    pub age: f32,
    pub period: f32,
    pub win: f32,
    pub half: f32,
    pub cnt: f32,
    pub settle_distance: f32,
    /// 0 not started, 1 running, 2 finished.
    pub status: u32,
    /// Give-up mark: the smallest Dₖ there, cycles since.
    pub mark_d: f32,
    pub since_mark: f32,
    /// Spread of the window's cycle means of (lift, drag_abs, yaw, psi_abs, phi_pp).
    pub hi: [f32; 5],
    pub lo: [f32; 5],
}
const _: () = assert!(size_of::<SimState>() == 416);

/// The MODEL.md §6 record as the kernel writes it, in `Summary::FIELDS`
/// order. Mirrors WGSL `SimSummary` (storage, read_write, binding 3).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct SimSummary {
    pub lift: f32,
    pub drag_abs: f32,
    pub lift_to_drag: f32,
    pub yaw: f32,
    pub phi_pp: f32,
    pub phi_mean: f32,
    pub psi_max: f32,
    pub psi_abs_mean: f32,
    pub power: f32,
    pub power_aero: f32,
    pub periodicity: f32,
    pub lift_err: f32,
    pub drag_abs_err: f32,
    pub lift_to_drag_err: f32,
    pub yaw_err: f32,
    pub phi_pp_err: f32,
    pub psi_abs_mean_err: f32,
    pub settle_distance: f32,
    pub period: f32,
    pub cycles: f32,
    /// 0 ok, 1 not_periodic, 2 diverged.
    pub status: u32,
}
const _: () = assert!(size_of::<SimSummary>() == 84);

/// The chunk's count of finished simulations. Mirrors WGSL `Control`
/// (storage, read_write, binding 4; an atomic there).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct Control {
    pub finished: u32,
}

impl SimSummary {
    /// The host record, or `None` for a status code the kernel never writes.
    /// A diverged simulation becomes [`Summary::diverged`] (NaN fields),
    /// whatever the kernel left in the other fields.
    pub fn to_summary(&self) -> Option<Summary> {
        let status = Status::from_code(self.status)?;
        if status == Status::Diverged {
            return Some(Summary::diverged_after(self.cycles as f64));
        }
        let f = |x: f32| x as f64;
        Some(Summary {
            lift: f(self.lift),
            drag_abs: f(self.drag_abs),
            lift_to_drag: f(self.lift_to_drag),
            yaw: f(self.yaw),
            phi_pp: f(self.phi_pp),
            phi_mean: f(self.phi_mean),
            psi_max: f(self.psi_max),
            psi_abs_mean: f(self.psi_abs_mean),
            power: f(self.power),
            power_aero: f(self.power_aero),
            periodicity: f(self.periodicity),
            lift_err: f(self.lift_err),
            drag_abs_err: f(self.drag_abs_err),
            lift_to_drag_err: f(self.lift_to_drag_err),
            yaw_err: f(self.yaw_err),
            phi_pp_err: f(self.phi_pp_err),
            psi_abs_mean_err: f(self.psi_abs_mean_err),
            settle_distance: f(self.settle_distance),
            period: f(self.period),
            cycles: f(self.cycles),
            status,
        })
    }
}

/// The kernel's bind group 0, binding by binding: `Job` (uniform), then
/// `SimParams` (storage, read), `SimState`, `SimSummary` and `Control`
/// (storage, read_write). A naga test checks it against the shader's globals.
pub const BINDINGS: [(u32, &str, BindingKind); 5] = [
    (0, "Job", BindingKind::Uniform),
    (1, "SimParams", BindingKind::Storage { read_only: true }),
    (2, "SimState", BindingKind::Storage { read_only: false }),
    (3, "SimSummary", BindingKind::Storage { read_only: false }),
    (4, "Control", BindingKind::Storage { read_only: false }),
];

/// How a binding is declared.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BindingKind {
    Uniform,
    Storage { read_only: bool },
}

/// The bind group layout entries of [`BINDINGS`] (what the pipeline is built with).
pub fn bind_group_layout_entries() -> Vec<wgpu::BindGroupLayoutEntry> {
    BINDINGS
        .iter()
        .map(|&(binding, _, kind)| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: match kind {
                    BindingKind::Uniform => wgpu::BufferBindingType::Uniform,
                    BindingKind::Storage { read_only } => {
                        wgpu::BufferBindingType::Storage { read_only }
                    }
                },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        })
        .collect()
}

/// The largest of the per-simulation structs' sizes (bytes): what one
/// simulation costs in one storage binding.
pub const MAX_STRIDE: u64 = {
    let a = size_of::<SimParams>();
    let b = size_of::<SimState>();
    let c = size_of::<SimSummary>();
    let ab = if a > b { a } else { b };
    (if ab > c { ab } else { c }) as u64
};

/// Device memory per simulation across the three per-simulation buffers,
/// plus the read-back copy of its summary (bytes).
pub const BYTES_PER_SIM: u64 =
    (size_of::<SimParams>() + size_of::<SimState>() + 2 * size_of::<SimSummary>()) as u64;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;
    use std::mem::offset_of;

    /// The kernel source, as the GPU backend embeds it.
    const SHADER: &str = include_str!("../../shaders/wing.wgsl");

    fn module() -> naga::Module {
        naga::front::wgsl::parse_str(SHADER)
            .unwrap_or_else(|e| panic!("wing.wgsl does not parse:\n{}", e.emit_to_string(SHADER)))
    }

    #[test]
    fn shader_parses_and_validates() {
        let m = module();
        let mut v = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        );
        if let Err(e) = v.validate(&m) {
            panic!("wing.wgsl does not validate:\n{}", e.emit_to_string(SHADER));
        }
        assert!(
            m.entry_points.iter().any(|e| e.name == "main"),
            "no entry point `main`"
        );
        assert!(
            m.overrides
                .iter()
                .any(|(_, o)| o.name.as_deref() == Some("WG")),
            "no override `WG`"
        );
    }

    /// (member name, host offset) for one struct, and its host size.
    fn check(name: &str, size: usize, members: &[(&str, usize)]) {
        let m = module();
        let (_, ty) = m
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("struct {name} not in wing.wgsl"));
        let naga::TypeInner::Struct {
            members: wgsl,
            span,
        } = &ty.inner
        else {
            panic!("{name} is not a struct");
        };
        assert_eq!(*span as usize, size, "size of {name}: WGSL vs Rust");
        let wgsl: Vec<(String, usize)> = wgsl
            .iter()
            .map(|m| (m.name.clone().unwrap_or_default(), m.offset as usize))
            .collect();
        let host: Vec<(String, usize)> = members.iter().map(|(n, o)| (n.to_string(), *o)).collect();
        assert_eq!(wgsl, host, "members of {name} (name, offset): WGSL vs Rust");
    }

    macro_rules! layout {
        ($t:ident { $($f:ident),* $(,)? }) => {
            check(
                stringify!($t),
                size_of::<$t>(),
                &[$((stringify!($f), offset_of!($t, $f))),*],
            )
        };
    }

    #[test]
    fn job_matches_wgsl() {
        layout!(Job {
            n,
            steps,
            cycles,
            auto_transient,
            transient,
            max_transient,
            settle_tol,
            periodic_tol,
            wins,
            halves
        });
    }

    #[test]
    fn sim_params_matches_wgsl() {
        check("SimParams", size_of::<SimParams>(), &SimParams::offsets());
    }

    #[test]
    fn sim_state_matches_wgsl() {
        layout!(SimState {
            y,
            hist,
            dist,
            sig,
            y_start,
            y_mid,
            tail,
            a,
            b,
            mode,
            age,
            period,
            win,
            half,
            cnt,
            settle_distance,
            status,
            mark_d,
            since_mark,
            hi,
            lo
        });
        layout!(Acc {
            lift,
            drag_abs,
            yaw_moment,
            power,
            power_aero,
            phi,
            psi_abs,
            phi_max,
            phi_min,
            psi_max
        });
        layout!(Control { finished });
    }

    #[test]
    fn sim_summary_matches_wgsl() {
        layout!(SimSummary {
            lift,
            drag_abs,
            lift_to_drag,
            yaw,
            phi_pp,
            phi_mean,
            psi_max,
            psi_abs_mean,
            power,
            power_aero,
            periodicity,
            lift_err,
            drag_abs_err,
            lift_to_drag_err,
            yaw_err,
            phi_pp_err,
            psi_abs_mean_err,
            settle_distance,
            period,
            cycles,
            status
        });
    }

    /// Bind group 0 of the shader is [`BINDINGS`]: the same bindings, the
    /// same address spaces and access, the same struct (or array of it).
    #[test]
    fn bind_group_matches_wgsl() {
        let m = module();
        let mut seen = 0;
        for (_, g) in m.global_variables.iter() {
            let Some(rb) = &g.binding else { continue };
            assert_eq!(rb.group, 0, "{:?} in group {}", g.name, rb.group);
            let &(_, ty_name, kind) = BINDINGS
                .iter()
                .find(|b| b.0 == rb.binding)
                .unwrap_or_else(|| panic!("binding {} not on the host", rb.binding));
            let space = match g.space {
                naga::AddressSpace::Uniform => BindingKind::Uniform,
                naga::AddressSpace::Storage { access } => BindingKind::Storage {
                    read_only: !access.contains(naga::StorageAccess::STORE),
                },
                other => panic!("binding {}: address space {other:?}", rb.binding),
            };
            assert_eq!(space, kind, "binding {} ({:?})", rb.binding, g.name);
            let ty = &m.types[g.ty];
            let inner_name = match &ty.inner {
                naga::TypeInner::Array { base, .. } => m.types[*base].name.clone(),
                _ => ty.name.clone(),
            };
            assert_eq!(
                inner_name.as_deref(),
                Some(ty_name),
                "binding {}",
                rb.binding
            );
            seen += 1;
        }
        assert_eq!(seen, BINDINGS.len(), "bindings in the shader");
        let entries = bind_group_layout_entries();
        assert_eq!(entries.len(), 5);
        assert!(matches!(
            entries[1].ty,
            wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: true },
                ..
            }
        ));
    }

    /// The field order of `SimSummary` is the order of `Summary::FIELDS`
    /// (so a reader of either sees the same record).
    #[test]
    fn summary_fields_in_storage_order() {
        let s = SimSummary {
            lift: 1.0,
            drag_abs: 2.0,
            lift_to_drag: 3.0,
            yaw: 4.0,
            phi_pp: 5.0,
            phi_mean: 6.0,
            psi_max: 7.0,
            psi_abs_mean: 8.0,
            power: 9.0,
            power_aero: 10.0,
            periodicity: 11.0,
            lift_err: 12.0,
            drag_abs_err: 13.0,
            lift_to_drag_err: 14.0,
            yaw_err: 15.0,
            phi_pp_err: 16.0,
            psi_abs_mean_err: 17.0,
            settle_distance: 18.0,
            period: 19.0,
            cycles: 20.0,
            status: 1,
        };
        let h = s.to_summary().unwrap();
        for (i, f) in Summary::FIELDS.iter().enumerate() {
            assert_eq!((f.get)(&h), (i + 1) as f64, "{}", f.name);
        }
        assert_eq!(h.status, Status::NotPeriodic);
        let d = SimSummary { status: 2, ..s }.to_summary().unwrap();
        assert_eq!(d.status, Status::Diverged);
        assert!(d.lift.is_nan() && d.periodicity.is_nan() && d.yaw_err.is_nan());
        assert_eq!((d.cycles, d.period), (20.0, 0.0));
        assert!(SimSummary { status: 7, ..s }.to_summary().is_none());
    }

    /// SimParams carries exactly the f32 numbers of the CPU twin.
    #[test]
    fn sim_params_are_the_twins_numbers() {
        let p = Params {
            kappa: 0.37,
            hinge: crate::params::HingeKind::Stop,
            root_offset: 1.5,
            ..Params::default()
        };
        let s = SimParams::gpu(&p, 256);
        let d = crate::model::sim_params::SimParams::new(&p, 256);
        assert_eq!(s.h1, d.h1 as f32);
        assert_eq!(s.dtheta2, d.dtheta2 as f32);
        assert_eq!(s.n1, 95.0);
        assert_eq!(s.c_q4, d.c_q4 as f32);
        assert_ne!(s.stop_coef, 0.0);
        assert_eq!(s.rigid, 0.0);
        assert_eq!(SimParams::gpu(&p.rigid_twin(), 256).rigid, 1.0);
        assert_eq!(bytemuck::bytes_of(&s).len(), 96);
    }
}
