//! The GPU backend: `shaders/wing.wgsl` through wgpu.
//!
//! * [`layout`]: host mirrors of the kernel's structs (checked against the
//!   shader by naga in tests).
//! * [`context`]: one long-lived device, queue and compiled kernel, and the
//!   chunk size the adapter's limits allow.
//! * [`runner`]: chunking, dispatch splitting, read-back; [`GpuBackend`].
//!
//! Architecture invariants: the kernel is f32 and a transcription of
//! `reference::rk4::integrate::<f32>`; it reads the one parameter record,
//! `model::sim_params::SimParams<f32>`. This module implements
//! `backend::Backend` and never imports `engine`.

pub mod context;
pub mod layout;
pub mod runner;

pub use context::{
    adapters, best_hardware_adapter, list_adapters, select_adapter, AdapterReport, GpuContext,
    GpuOptions,
};
pub use runner::GpuBackend;
