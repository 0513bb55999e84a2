//! Host mirrors of the structs in `shaders/wing.wgsl`, byte for byte.
//!
//! Every struct is `#[repr(C)]` + [`bytemuck::Pod`], has its padding spelled
//! out, and a compile-time size check. A test parses the shader with naga and
//! checks every member offset against these (`tests` below), so a change on
//! one side that is not made on the other fails `cargo test` without a GPU.

use bytemuck::{Pod, Zeroable};

use crate::backend::Outcome;
use crate::params::Numerics;
use crate::reference::rk4::Track;
use crate::summary::{Record, Status, Summary};

/// Batch-wide settings of one dispatch. Mirrors WGSL `Job` (uniform, binding 0).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct Job {
    /// Simulations in this chunk (the kernel's bounds guard).
    pub n: u32,
    /// Unused (0): each simulation's steps per cycle is [`SimParams`]'s
    /// `steps`, so one dispatch may mix counts.
    pub _pad0: u32,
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
    /// to `cycles` cycles (`num.steps` is not read: the steps per cycle
    /// are per simulation).
    pub fn new(num: &Numerics, n: u32, cycles: u32) -> Job {
        let win = |k: u32| num.window(k) as f32;
        let half = |k: u32| (num.window(k) / 2) as f32;
        Job {
            n,
            _pad0: 0,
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

/// Sums over a cycle or over cycles of their means, and extrema: the Rust
/// kernel's record in f32. Mirrors WGSL `Acc`.
pub type Acc = crate::reference::rk4::CycleAcc<f32>;
const _: () = assert!(size_of::<Acc>() == 44);

/// What survives between dispatches: the Rust kernel's per-lane
/// [`Track`] in f32, then the GPU's own run status; the host writes it at
/// chunk start (status 0 = not started, `track.y` the start: zero for
/// rest, else a warm start, with `track.contraction` the one it
/// inherits), then only the GPU reads and writes it. Its size is a multiple
/// of the vec4 alignment without padding. Mirrors WGSL `SimState`
/// (storage, read_write, binding 2).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct SimState {
    pub track: Track<f32>,
    /// 0 not started, 1 running, 2 finished.
    pub status: u32,
}
const _: () = assert!(size_of::<SimState>() == 432);

/// The MODEL.md §6 record as the kernel writes it: the summary table's
/// [`Record<f32>`] (the fields in `Summary::FIELDS` order), then the status
/// code, then the end states of [`Outcome`]. Mirrors WGSL `SimSummary`
/// (storage, read_write, binding 3).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct SimSummary {
    pub fields: Record<f32>,
    /// 0 ok, 1 not_periodic, 2 diverged.
    pub status: u32,
    /// The state at the end of the last cycle (a cycle start).
    pub y_end: [f32; 4],
    /// The state at the last cycle's half phase θ = π.
    pub y_half: [f32; 4],
    /// The settling contraction per cycle ([`Outcome::contraction`]).
    pub contraction: f32,
}
const _: () = assert!(size_of::<SimSummary>() == 4 * Summary::COUNT + 4 + 32 + 4);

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
            return Some(Summary::diverged_after(self.fields.cycles as f64));
        }
        Some(Summary::from_record(self.fields.map(f64::from), status))
    }

    /// The host [`Outcome`] (summary as [`SimSummary::to_summary`], states
    /// widened to f64), or `None` for a status code the kernel never writes.
    pub fn to_outcome(&self) -> Option<Outcome> {
        Some(Outcome {
            summary: self.to_summary()?,
            state: self.y_end.map(f64::from),
            half: self.y_half.map(f64::from),
            contraction: self.contraction.into(),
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

/// Every `const` of `shaders/wing.wgsl` and the Rust value it is (rounded
/// to f32, or the u32 code): the model's and settling's constants are
/// defined in Rust once and the naga test `wgsl_constants_are_the_rust_ones`
/// holds the shader to them, name by name. A new WGSL constant needs a row.
pub const KERNEL_CONSTANTS: [(&str, f64); 31] = {
    use crate::model::aero;
    use crate::reference::settle;
    const EPS: f64 = f32::EPSILON as f64;
    [
        ("PI", std::f64::consts::PI),
        ("STATUS_DIVERGED", Status::Diverged as u32 as f64),
        // `SimState::status` codes (only the GPU reads them).
        ("STARTED", 1.0),
        ("FINISHED", 2.0),
        ("NO_HISTORY", settle::NO_HISTORY),
        ("TINY", settle::TINY),
        ("UNSET", settle::UNSET),
        ("FLOOR", settle::FLOOR_ULPS * EPS),
        ("ERR_FLOOR", settle::ERR_ULPS * EPS),
        ("Q_MAX", settle::Q_MAX),
        ("MARK", settle::MARK),
        ("GIVE_UP_FROM", settle::GIVE_UP_FROM),
        ("PERIOD_SPLIT", settle::PERIOD_SPLIT),
        ("CD_MEAN", aero::CD_MEAN),
        ("CD_AMP", aero::CD_AMP),
        ("CL_AMP2", 2.0 * aero::CL_AMP),
        ("DK_CL0", aero::DK_CL0),
        ("DK_CL_AMP", aero::DK_CL_AMP),
        ("DK_CL_FREQ", aero::DK_CL_FREQ),
        ("DK_CL_PHASE", aero::DK_CL_PHASE),
        ("DK_CD0", aero::DK_CD0),
        ("DK_CD_AMP", aero::DK_CD_AMP),
        ("DK_CD_FREQ", aero::DK_CD_FREQ),
        ("DK_CD_PHASE", aero::DK_CD_PHASE),
        ("DEG", aero::DEG),
        ("RAD", aero::RAD),
        ("COP_SLOPE", aero::COP_SLOPE),
        ("COP_OFFSET", aero::COP_OFFSET),
        ("STOP_EXP_FLOOR", crate::model::hinge::exp_floor(EPS)),
        // Workgroup size default (an `override`, set by the pipeline).
        ("WG", 64.0),
        ("MAX_PERIOD", settle::MAX_PERIOD as f64),
    ]
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;
    use crate::reference::settle;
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
        let wgsl: Vec<(String, usize)> = wgsl
            .iter()
            .map(|m| (m.name.clone().unwrap_or_default(), m.offset as usize))
            .collect();
        let host: Vec<(String, usize)> = members.iter().map(|(n, o)| (n.to_string(), *o)).collect();
        // The first member that differs, named, with the line to write.
        if let Some(k) = (0..wgsl.len().max(host.len())).find(|&k| wgsl.get(k) != host.get(k)) {
            let after = k.checked_sub(1).map_or("at the start".to_string(), |j| {
                format!("after `{}`", host[j].0)
            });
            match (wgsl.get(k), host.get(k)) {
                (_, Some((h, o))) if !wgsl.iter().any(|(w, _)| w == h) => panic!(
                    "wing.wgsl struct {name} lacks member `{h}` (Rust offset {o}): add `{h}: …,` {after}"
                ),
                (Some((w, _)), _) if !host.iter().any(|(n, _)| n == w) => {
                    panic!("wing.wgsl struct {name} has member `{w}` that the Rust record lacks")
                }
                (w, h) => panic!("struct {name}, member {k}: WGSL {w:?}, Rust {h:?} (name, offset)"),
            }
        }
        assert_eq!(*span as usize, size, "size of {name}: WGSL vs Rust");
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
            _pad0,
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
        let mut members = Track::<f32>::offsets();
        members.push(("status", offset_of!(SimState, status)));
        check("SimState", size_of::<SimState>(), &members);
        check("Acc", size_of::<Acc>(), &Acc::offsets());
        layout!(Control { finished });
    }

    #[test]
    fn sim_summary_matches_wgsl() {
        let mut members = Record::<f32>::offsets();
        members.push(("status", offset_of!(SimSummary, status)));
        members.push(("y_end", offset_of!(SimSummary, y_end)));
        members.push(("y_half", offset_of!(SimSummary, y_half)));
        members.push(("contraction", offset_of!(SimSummary, contraction)));
        check("SimSummary", size_of::<SimSummary>(), &members);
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
        let mut k = 0.0;
        let fields = Record::<f32>::zeroed().map(|_| {
            k += 1.0;
            k
        });
        let s = SimSummary {
            fields,
            status: 1,
            y_end: [0.5, -0.25, 2.0, 3.0],
            y_half: [-1.0; 4],
            contraction: 0.25,
        };
        let raw: &[f32] = bytemuck::cast_slice(bytemuck::bytes_of(&s));
        let h = s.to_summary().unwrap();
        for (i, f) in Summary::FIELDS.iter().enumerate() {
            assert_eq!((f.get)(&h), (i + 1) as f64, "{}", f.name);
            assert_eq!(raw[i], (i + 1) as f32, "{} at word {i}", f.name);
        }
        assert_eq!(h.status, Status::NotPeriodic);
        let d = SimSummary { status: 2, ..s }.to_summary().unwrap();
        assert_eq!(d.status, Status::Diverged);
        assert!(d.lift.is_nan() && d.periodicity.is_nan() && d.yaw_err.is_nan());
        // A diverged record keeps `cycles` (its word's number) and period 0.
        let cycles_word = Summary::FIELDS.iter().position(|f| f.name == "cycles");
        assert_eq!(
            (d.cycles, d.period),
            (cycles_word.expect("cycles") as f64 + 1.0, 0.0)
        );
        assert!(SimSummary { status: 7, ..s }.to_summary().is_none());
        // The end states follow the status word, then the contraction.
        let o = s.to_outcome().unwrap();
        assert_eq!((o.state, o.half), ([0.5, -0.25, 2.0, 3.0], [-1.0; 4]));
        assert_eq!(o.contraction, 0.25);
        let n = Summary::COUNT;
        assert_eq!((raw[n + 1], raw[n + 4], raw[n + 5]), (0.5, 3.0, -1.0));
        assert_eq!(raw[n + 9], 0.25);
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
        assert_eq!((s.steps, SimParams::gpu(&p, 96).steps), (256.0, 96.0));
        assert_eq!(SimParams::gpu(&p.rigid_twin(), 256).rigid, 1.0);
        assert_eq!(bytemuck::bytes_of(&s).len(), 128);
        // The model options' switches and integrals (docs/model-options.md).
        assert_eq!((s.aero, s.cop_moving, s.am_v2), (0.0, 0.0, 0.0));
        let o = Params {
            aero: crate::params::AeroModel::Dickinson1999,
            cop: crate::params::CopModel::Moving,
            added_mass: true,
            ..p
        };
        let (s, d) = (
            SimParams::gpu(&o, 256),
            crate::model::sim_params::SimParams::new(&o, 256),
        );
        assert_eq!((s.aero, s.cop_moving), (1.0, 1.0));
        assert_eq!(s.c_cs2, d.c_cs2 as f32);
        assert_eq!(s.am_wp, d.am_wp as f32);
        assert!((d.am_v2 - 13.7413).abs() < 1e-4, "ρV₂ {}", d.am_v2);
    }

    /// The value of a constant expression of the module (a literal).
    fn literal(m: &naga::Module, e: naga::Handle<naga::Expression>) -> f64 {
        match m.global_expressions[e] {
            naga::Expression::Literal(naga::Literal::F32(v)) => v as f64,
            naga::Expression::Literal(naga::Literal::U32(v)) => v as f64,
            naga::Expression::Literal(naga::Literal::I32(v)) => v as f64,
            ref other => panic!("not a literal: {other:?}"),
        }
    }

    /// Every `const` (and the `override`) of the shader is its Rust twin's
    /// value rounded to f32, and every row of [`KERNEL_CONSTANTS`] is in
    /// the shader.
    #[test]
    fn wgsl_constants_are_the_rust_ones() {
        let m = module();
        let mut seen = Vec::new();
        let named = m
            .constants
            .iter()
            .map(|(_, c)| (c.name.clone(), c.init))
            .chain(
                m.overrides
                    .iter()
                    .filter_map(|(_, o)| Some((o.name.clone(), o.init?))),
            );
        for (name, init) in named {
            let name = name.unwrap_or_default();
            let &(_, rust) = KERNEL_CONSTANTS
                .iter()
                .find(|(n, _)| *n == name)
                .unwrap_or_else(|| {
                    panic!(
                        "wing.wgsl const {name} has no Rust twin in gpu::layout::KERNEL_CONSTANTS"
                    )
                });
            let wgsl = literal(&m, init);
            assert_eq!(
                wgsl.to_bits(),
                (rust as f32 as f64).to_bits(),
                "wing.wgsl const {name} = {wgsl}, its Rust twin is {rust} (as f32 {})",
                rust as f32
            );
            seen.push(name);
        }
        for (name, _) in KERNEL_CONSTANTS {
            // MAX_PERIOD is the shader's array length 4 and loop bound.
            if name != "MAX_PERIOD" {
                assert!(
                    seen.iter().any(|s| s == name),
                    "wing.wgsl lacks const {name}"
                );
            }
        }
        assert_eq!(
            settle::MAX_PERIOD,
            4,
            "wing.wgsl's histories are vec4 / array<_, 4>"
        );
    }

    /// The body of WGSL function `name` (its lines up to the closing brace).
    fn wgsl_fn(name: &str) -> &'static str {
        let head = format!("\nfn {name}(");
        let start = SHADER
            .find(&head)
            .unwrap_or_else(|| panic!("wing.wgsl has no fn {name}"));
        let body = &SHADER[start + 1..];
        &body[..body.find("\n}\n").expect("a closing brace")]
    }

    /// Every name in `fields` is assigned as `<var>.<field> =` (or `+=`) in
    /// WGSL function `func`; the message names the missing line.
    fn assert_written(func: &str, var: &str, fields: &[&str], why: &str) {
        let body = wgsl_fn(func);
        for f in fields {
            let at = format!("{var}.{f} ");
            let written = body.match_indices(&at).any(|(i, _)| {
                let rest = &body[i + at.len()..];
                rest.starts_with("= ") || rest.starts_with("+= ")
            });
            assert!(
                written,
                "wing.wgsl fn {func} never writes {var}.{f}: add `{var}.{f} = …;` ({why})"
            );
        }
    }

    /// The shader writes every field of the summary table and checks it is
    /// finite, sets every member of the lane state at a fresh start, and
    /// handles every accumulator in `acc_new`, `acc_add` and the means.
    #[test]
    fn wgsl_writes_every_field() {
        let fields = Record::<f64>::NAMES;
        assert_written("summarize", "out", &fields, "a summary table row");
        let body = wgsl_fn("summarize");
        for f in fields {
            assert!(
                body.contains(&format!("finite(out.{f})")),
                "wing.wgsl fn summarize: `fin` lacks `finite(out.{f})` (a summary table row)"
            );
        }
        let mut state: Vec<&str> = Track::<f32>::NAMES.to_vec();
        state.push("status");
        // hist, dist, sig, hi, lo are set element by element.
        let whole: Vec<&str> = state
            .iter()
            .copied()
            .filter(|f| !matches!(*f, "hist" | "dist" | "sig" | "hi" | "lo"))
            .collect();
        assert_written("fresh_state", "s", &whole, "a lane_state! row in rk4.rs");
        let body = wgsl_fn("fresh_state");
        for f in ["hist", "dist", "sig", "hi", "lo"] {
            assert!(
                body.contains(&format!("s.{f}[k] =")),
                "fresh_state: s.{f}[k]"
            );
        }
        assert_written("acc_new", "a", Acc::NAMES, "a cycle_acc! row in rk4.rs");
        assert_written("acc_add", "o", Acc::NAMES, "a cycle_acc! row in rk4.rs");
        let sums: Vec<&str> = Acc::NAMES
            .iter()
            .copied()
            .filter(|f| !matches!(*f, "phi_max" | "phi_min" | "psi_max"))
            .collect();
        assert_written(
            "boundary",
            "cyc",
            &sums,
            "the cycle means of a `sum` accumulator",
        );
        let main = wgsl_fn("main");
        for f in Acc::NAMES {
            assert!(
                main.contains(&format!("acc.{f} ")),
                "wing.wgsl fn main never accumulates acc.{f}"
            );
        }
    }

    /// The Rust items that "twin:" comments name, in the shader and in the
    /// Rust kernel, exist; the WGSL functions Rust comments name exist.
    #[test]
    fn twin_references_exist() {
        let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        let files = rust_files(&src);
        let mut refs = twin_refs(SHADER);
        for (_, text) in &files {
            refs.extend(twin_refs(text));
        }
        assert!(refs.len() > 20, "found only {} twin references", refs.len());
        for r in &refs {
            match r.strip_prefix("wing.wgsl ") {
                Some(f) => assert!(
                    SHADER.contains(&format!("\nfn {f}(")),
                    "a twin comment names wing.wgsl fn {f}, which does not exist"
                ),
                None => assert!(
                    resolves(r, &files),
                    "a twin comment names {r}, which does not exist in src/"
                ),
            }
        }
    }

    fn rust_files(dir: &std::path::Path) -> Vec<(String, String)> {
        let mut out = Vec::new();
        for e in std::fs::read_dir(dir).expect("src/") {
            let path = e.expect("entry").path();
            if path.is_dir() {
                out.extend(rust_files(&path));
            } else if path.extension().is_some_and(|x| x == "rs") {
                let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
                let stem = match stem.as_str() {
                    // A module's `mod.rs` is named by its directory.
                    "mod" => path
                        .parent()
                        .unwrap()
                        .file_name()
                        .unwrap()
                        .to_string_lossy()
                        .into(),
                    _ => stem,
                };
                out.push((stem, std::fs::read_to_string(&path).expect("read")));
            }
        }
        out
    }

    /// The references after "twin:" or "Twin:": Rust paths
    /// (`rk4::Track::boundary`) or "wing.wgsl NAME".
    fn twin_refs(text: &str) -> Vec<String> {
        let mut out = Vec::new();
        let at = text
            .match_indices("twin: ")
            .chain(text.match_indices("Twin: "));
        for (i, _) in at {
            let rest = &text[i + "twin: ".len()..];
            let line = rest.lines().next().unwrap_or("");
            if let Some(w) = line.strip_prefix("wing.wgsl `") {
                out.push(format!(
                    "wing.wgsl {}",
                    &w[..w.find('`').expect("closing `")]
                ));
                continue;
            }
            for part in line.split(", ") {
                let path: String = part
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
                    .collect();
                let path = path.trim_end_matches(':');
                if !path.contains("::") {
                    break;
                }
                out.push(path.to_string());
            }
        }
        out
    }

    /// Whether `a::b::item` names an item: the last segment is defined
    /// (fn, struct, const, field, …) in a file that is, or defines, every
    /// segment before it.
    fn resolves(path: &str, files: &[(String, String)]) -> bool {
        let segs: Vec<&str> = path.split("::").collect();
        let (item, owners) = segs.split_last().expect("a path");
        let defines = |text: &str, name: &str| {
            [
                "fn ", "struct ", "enum ", "trait ", "type ", "const ", "mod ",
            ]
            .iter()
            .any(|k| {
                text.contains(&format!("{k}{name}("))
                    || text.contains(&format!("{k}{name} "))
                    || text.contains(&format!("{k}{name}<"))
                    || text.contains(&format!("{k}{name}:"))
            }) || text.contains(&format!("    {name}: "))
                || text.contains(&format!("pub {name}: "))
        };
        files.iter().any(|(stem, text)| {
            owners.iter().all(|o| stem == o || defines(text, o)) && defines(text, item)
        })
    }
}
