//! Choosing where a batch of simulations runs. Everything above this
//! (simulate, sweeps, reproduce) talks to a [`Backend`] and never to wgpu
//! or rayon directly. The trait and the errors live in [`crate::backend`];
//! this module depends on `gpu` and `reference`, and neither depends on it
//! (`tests/layering.rs`).

use crate::arith::{Precision, SimdLevel};
use crate::backend::{check_steps_call, Start};
pub use crate::backend::{
    AdapterSelector, Backend, BackendChoice, BackendOptions, EngineError, GpuError, Outcome,
};
use crate::gpu::{self, GpuBackend, GpuContext, GpuOptions};
use crate::model::dynamics::State;
use crate::params::{Numerics, Params};
use crate::reference::{run_batch_at, run_batch_from, run_steps_from};
use crate::summary::Summary;

/// Open the backend the options ask for.
///
/// * `cpu`: the Rust kernel on all cores in `precision` (SIMD lanes at the
///   run-time level for `f32-simd`).
/// * `gpu`: the kernel on the chosen adapter (`--adapter`,
///   `FLAPSCAPE_ADAPTER`, else the best one; software adapters included).
/// * `auto`: the fastest path. An adapter named by `--adapter` /
///   `FLAPSCAPE_ADAPTER` is taken as asked. Otherwise a hardware adapter
///   (discrete, integrated or virtual GPU) is taken; a software one
///   (device type Cpu, e.g. llvmpipe) is not — the CPU's SIMD lanes
///   (`f32-simd`) are several times faster than a software rasterizer running
///   the same kernel on the same cores — and without a hardware adapter the
///   CPU's SIMD lanes run. Which one it took, and why, goes to `note` (the
///   command line prints it on stderr: a silent choice would hide a factor
///   of ten in run time).
///
/// When `CUDA_VISIBLE_DEVICES` is set and several adapters are visible,
/// `note` gets a warning: Vulkan ignores that variable.
pub fn open(
    opts: &BackendOptions,
    note: &mut dyn FnMut(&str),
) -> Result<Box<dyn Backend>, EngineError> {
    let level = SimdLevel::from_env()?;
    let selector = opts.adapter_or_env();
    let cpu = |precision| Box::new(CpuBackend { precision }) as Box<dyn Backend>;
    if opts.choice == BackendChoice::Cpu {
        return Ok(cpu(opts.precision));
    }
    let adapters = gpu::adapters();
    if std::env::var_os("CUDA_VISIBLE_DEVICES").is_some() && adapters.len() > 1 {
        note(&format!(
            "warning: CUDA_VISIBLE_DEVICES is set, but Vulkan ignores it: {} adapters are visible; pick one with --adapter or {} (see flapscape devices)",
            adapters.len(),
            crate::backend::ADAPTER_ENV
        ));
    }
    let gpu_options = |adapter| GpuOptions {
        adapter,
        ..GpuOptions::default()
    };
    match opts.choice {
        BackendChoice::Cpu => unreachable!("handled above"),
        BackendChoice::Gpu => {
            let ctx = GpuContext::open(gpu_options(selector))?;
            Ok(Box::new(GpuBackend::new(ctx)))
        }
        BackendChoice::Auto => {
            if let Some(sel) = selector {
                let ctx = GpuContext::open(gpu_options(Some(sel)))?;
                note(&format!(
                    "using gpu: {} (the adapter --adapter / {} names)",
                    ctx.adapter_label(),
                    crate::backend::ADAPTER_ENV
                ));
                return Ok(Box::new(GpuBackend::new(ctx)));
            }
            let simd = format!(
                "cpu: {} SIMD, {} lanes x {} threads",
                level.name(),
                level.lanes(),
                rayon::current_num_threads()
            );
            let Some(index) = gpu::best_hardware_adapter(&adapters) else {
                let why = match adapters.first() {
                    None => "no GPU adapter found".to_string(),
                    Some(a) => format!(
                        "the only adapters are software rasterizers ({}, device type Cpu), slower than the native SIMD path",
                        a.get_info().name
                    ),
                };
                note(&format!("using {simd} ({why})"));
                return Ok(cpu(Precision::F32Simd));
            };
            let sel = AdapterSelector::Index(index);
            match GpuContext::open(gpu_options(Some(sel))) {
                Ok(ctx) => {
                    note(&format!(
                        "using gpu: {} ({:?}, the fastest path here)",
                        ctx.adapter_label(),
                        ctx.adapter_info().device_type
                    ));
                    Ok(Box::new(GpuBackend::new(ctx)))
                }
                Err(e) => {
                    note(&format!(
                        "using {simd} (the GPU did not open: {})",
                        chain(&e)
                    ));
                    Ok(cpu(Precision::F32Simd))
                }
            }
        }
    }
}

/// An error and its sources, "a: b: c".
fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut src = e.source();
    while let Some(x) = src {
        s += &format!(": {x}");
        src = x.source();
    }
    s
}

/// [`open`] with a choice and precision (adapter from `FLAPSCAPE_ADAPTER`).
pub fn open_backend_noting(
    choice: BackendChoice,
    precision: Precision,
    note: &mut dyn FnMut(&str),
) -> Result<Box<dyn Backend>, EngineError> {
    open(&BackendOptions::new(choice, precision), note)
}

/// [`open_backend_noting`] without the note.
pub fn open_backend(
    choice: BackendChoice,
    precision: Precision,
) -> Result<Box<dyn Backend>, EngineError> {
    open_backend_noting(choice, precision, &mut |_| {})
}

/// The CPU backend: the Rust kernel on all cores, SIMD lanes (`f32-simd`) at
/// [`SimdLevel::configured`] (the best this CPU has, or `FLAPSCAPE_SIMD`).
pub struct CpuBackend {
    pub precision: Precision,
}

impl CpuBackend {
    fn level(&self) -> SimdLevel {
        SimdLevel::configured()
    }
}

impl Backend for CpuBackend {
    fn arithmetic(&self) -> &'static str {
        crate::arith::arithmetic(self.precision, self.level())
    }

    fn describe(&self) -> String {
        let simd = match self.precision {
            Precision::F32Simd => format!(
                ", {} SIMD ({} lanes)",
                self.level().name(),
                self.level().lanes()
            ),
            _ => String::new(),
        };
        format!(
            "cpu: {} threads, {}{}",
            rayon::current_num_threads(),
            self.precision,
            simd.to_lowercase()
        )
    }

    fn run(
        &mut self,
        params: &[Params],
        num: &Numerics,
        progress: &mut dyn FnMut(u64),
    ) -> Result<Vec<Summary>, EngineError> {
        let level = self.level();
        // Chunks keep progress reports flowing without slowing the threads.
        let mut out = Vec::with_capacity(params.len());
        for chunk in params.chunks(4096) {
            out.extend(run_batch_at(chunk, num, self.precision, level));
            progress(out.len() as u64);
        }
        Ok(out)
    }

    fn run_from(
        &mut self,
        params: &[Params],
        init: &[State<f64>],
        num: &Numerics,
    ) -> Result<Vec<Outcome>, EngineError> {
        if !init.is_empty() && init.len() != params.len() {
            return Err(EngineError::Unsupported {
                what: format!(
                    "{} initial states for {} simulations",
                    init.len(),
                    params.len()
                ),
                backend: "cpu",
            });
        }
        Ok(run_batch_from(
            params,
            init,
            num,
            self.precision,
            self.level(),
        ))
    }

    fn run_steps_from(
        &mut self,
        params: &[Params],
        init: &[Start],
        steps: &[u32],
        num: &Numerics,
    ) -> Result<Vec<Outcome>, EngineError> {
        check_steps_call(params.len(), init.len(), steps, num)?;
        Ok(run_steps_from(
            params,
            init,
            steps,
            num,
            self.precision,
            self.level(),
        ))
    }
}
