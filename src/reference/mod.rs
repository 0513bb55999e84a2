//! The CPU side of the one kernel: the generic integrator ([`rk4`]) in f64
//! (the reference), f32 (the twin of the WGSL) and SIMD f32 lanes at a
//! run-time-chosen instruction set ([`simd`]), and a rayon batch runner
//! ([`batch`]) that is the CPU backend.
//!
//! Architecture invariant: nothing here depends on wgpu.

pub mod batch;
pub mod rk4;
pub mod settle;
pub mod simd;

pub use batch::{run_batch, run_batch_at, run_batch_from, run_steps_from, Precision};
pub use rk4::{integrate, simulate, trace, Outcome, Sample, TraceSample};
pub use simd::SimdLevel;
