//! What every backend shares, and nothing else: the [`Backend`] trait, the
//! user's [`BackendChoice`] and [`BackendOptions`], and the typed errors
//! ([`EngineError`], [`GpuError`]) with their sources.
//!
//! Layering: `gpu/` and `reference/` implement backends and depend on this
//! module, never on `engine`; `engine` chooses among them and depends on
//! both (`tests/layering.rs` checks it). The types this module shares with
//! `reference` ([`Precision`], [`SimdError`]) live below both, in
//! [`crate::arith`].

pub use crate::arith::{Precision, SimdError};
use crate::model::dynamics::State;
use crate::params::{Numerics, ParamError, Params, Steps};
use crate::summary::Summary;

crate::named::named_enum! {
    /// The user's choice of backend (`--backend`, the spec's `"backend"`).
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum BackendChoice: "backend" {
        /// The fastest path here: a hardware GPU adapter when there is one, else
        /// the CPU's SIMD lanes (a software Vulkan adapter such as llvmpipe is
        /// slower than them and is not taken).
        Auto = "auto",
        /// The WGSL kernel through wgpu (any adapter, software ones included);
        /// an error when no adapter is found.
        Gpu = "gpu",
        /// The Rust kernel on all cores, in `--precision`.
        Cpu = "cpu",
    }
}

/// Which GPU adapter to take (`--adapter`, `FLAPSCAPE_ADAPTER`): an index
/// into `flapscape devices`' list, or a case-insensitive part of its name
/// or PCI bus id.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AdapterSelector {
    Index(usize),
    Name(String),
}

/// The environment variable that picks the adapter when `--adapter` is not given.
pub const ADAPTER_ENV: &str = "FLAPSCAPE_ADAPTER";

impl AdapterSelector {
    /// `"1"` → index 1; anything else → a name (or bus id) fragment. Empty → none.
    pub fn parse(s: &str) -> Option<AdapterSelector> {
        let s = s.trim();
        if s.is_empty() {
            None
        } else if let Ok(i) = s.parse::<usize>() {
            Some(AdapterSelector::Index(i))
        } else {
            Some(AdapterSelector::Name(s.to_string()))
        }
    }

    /// `FLAPSCAPE_ADAPTER`, when set and not empty.
    pub fn from_env() -> Option<AdapterSelector> {
        std::env::var(ADAPTER_ENV)
            .ok()
            .and_then(|s| AdapterSelector::parse(&s))
    }
}

impl std::fmt::Display for AdapterSelector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AdapterSelector::Index(i) => write!(f, "{i}"),
            AdapterSelector::Name(n) => write!(f, "{n:?}"),
        }
    }
}

/// Everything that decides which backend runs: what `simulate`, `sweep`,
/// `reproduce` and `slurm` pass on to [`crate::engine::open`].
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct BackendOptions {
    pub choice: BackendChoice,
    /// Arithmetic of `--backend cpu` (the GPU is f32; `auto`'s CPU path is
    /// the SIMD lanes).
    pub precision: Precision,
    /// The adapter (`--adapter`); `None` reads `FLAPSCAPE_ADAPTER`, then
    /// takes the best one.
    pub adapter: Option<AdapterSelector>,
}

impl BackendOptions {
    pub fn new(choice: BackendChoice, precision: Precision) -> BackendOptions {
        BackendOptions {
            choice,
            precision,
            adapter: None,
        }
    }

    /// The same options with `--adapter S` (parsed by [`parse_adapter`]).
    pub fn with_adapter(self, adapter: Option<AdapterSelector>) -> BackendOptions {
        BackendOptions { adapter, ..self }
    }

    /// The adapter given, else `FLAPSCAPE_ADAPTER`.
    pub fn adapter_or_env(&self) -> Option<AdapterSelector> {
        self.adapter.clone().or_else(AdapterSelector::from_env)
    }
}

/// clap `value_parser` for `--adapter INDEX|NAME`.
pub fn parse_adapter(s: &str) -> Result<AdapterSelector, String> {
    AdapterSelector::parse(s).ok_or_else(|| "--adapter: expected an index or a name".to_string())
}

/// Failures of the GPU backend, each with the wgpu error that caused it.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("no GPU adapter found (wgpu saw none); install a Vulkan driver (on Debian: apt-get install mesa-vulkan-drivers) or use --backend cpu")]
    NoAdapter,
    #[error("no adapter matches {selector} (adapters: {available}); see flapscape devices")]
    AdapterNotFound {
        selector: AdapterSelector,
        available: String,
    },
    #[error("requesting a device on {adapter}")]
    RequestDevice {
        adapter: String,
        #[source]
        source: wgpu::RequestDeviceError,
    },
    #[error("adapter {adapter} is too limited for the kernel")]
    TooLimited { adapter: String },
    #[error("compiling wing.wgsl")]
    Compile(#[source] wgpu::Error),
    #[error("allocating buffers for {capacity} simulations")]
    Allocate {
        capacity: u32,
        #[source]
        source: wgpu::Error,
    },
    #[error("running the kernel")]
    Run(#[source] wgpu::Error),
    #[error("waiting for the GPU")]
    Poll(#[source] wgpu::PollError),
    #[error("mapping the summaries")]
    Map(#[source] wgpu::BufferAsyncError),
    #[error("viewing the mapped summaries")]
    MapRange(#[source] wgpu::MapRangeError),
    #[error("the read-back callback never ran")]
    MapLost,
    #[error("the kernel wrote status code {0}")]
    BadStatus(u32),
    #[error("only {finished} of {n} simulations finished after {dispatches} dispatches (every one must within max_cycles): a kernel bug")]
    Unfinished {
        finished: u32,
        n: u32,
        dispatches: u32,
    },
}

/// Failures of a backend.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    #[error("GPU backend")]
    Gpu(#[from] GpuError),
    #[error("{what} is not supported on the {backend} backend; use --backend cpu")]
    Unsupported { what: String, backend: &'static str },
    #[error(transparent)]
    Simd(#[from] SimdError),
    #[error(transparent)]
    Invalid(#[from] ParamError),
    #[error("cancelled after {done} of {total} simulations")]
    Cancelled { done: u64, total: u64 },
}

impl EngineError {
    /// The user's input is at fault (exit status 2): a parameter, an
    /// unsupported option for the backend, a bad `FLAPSCAPE_SIMD`, an
    /// adapter that does not exist.
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            EngineError::Invalid(_)
                | EngineError::Unsupported { .. }
                | EngineError::Simd(_)
                | EngineError::Gpu(GpuError::AdapterNotFound { .. })
        )
    }

    /// The GPU backend found no adapter at all.
    pub fn is_no_adapter(&self) -> bool {
        matches!(self, EngineError::Gpu(GpuError::NoAdapter))
    }
}

/// One simulation's result with its states: what a warm start needs.
#[derive(Clone, Copy, Debug)]
pub struct Outcome {
    pub summary: Summary,
    /// The state at the end of the last cycle (a cycle start).
    pub state: State<f64>,
    /// The state at the last cycle's half phase θ = π (at κ = 0.5, its
    /// negation is the cycle-start state of the mirror-image orbit).
    pub half: State<f64>,
    /// The settling test's contraction per cycle q = D₁(n)/D₁(n − 1) when
    /// the transient ended with period 1 (0 for any other period, a fixed
    /// transient that ended still expanding, or one that ended at the cap
    /// unsettled; a run that diverged in its transient keeps what it
    /// inherited): what a warm start from `state` inherits ([`Start`]).
    pub contraction: f64,
}

impl Outcome {
    /// What a simulation that never ran reports.
    pub fn none() -> Outcome {
        Outcome {
            summary: Summary::diverged(),
            state: [f64::NAN; 4],
            half: [f64::NAN; 4],
            contraction: 0.0,
        }
    }

    /// A warm start from where this outcome ended, inheriting its
    /// contraction where that is at most [`INHERITED_MAX`] (else none).
    pub fn start(&self) -> Start {
        let q = self.contraction;
        Start {
            y: self.state,
            contraction: if q <= INHERITED_MAX { q } else { 0.0 },
        }
    }
}

/// The largest contraction per cycle a warm start inherits
/// (`reference::settle`'s module docs): at q ≤ ½ a window of cycle means
/// m* + c·qⁿ (n ≥ 1) spreads by more than its mean is off (4 cycles:
/// c·q(1 − q³) against c·q(1 − q⁴)/(4(1 − q))), and a slow transient's
/// measured q is the least steady.
pub const INHERITED_MAX: f64 = 0.5;

/// Where a warm-started simulation begins: its cycle-start state and the
/// contraction per cycle of the run it continues (0: none known). The
/// settling test needs two distances for a contraction, so a start from a
/// bare state cannot end its transient before its second cycle; one that
/// inherits a contraction uses it at the first boundary in place of the
/// distance it does not have yet (`settle` module docs), the orbit it
/// settles onto being its previous run's at another step count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Start {
    /// (φ, ψ, φ̇, ψ̇) at the cycle start.
    pub y: State<f64>,
    /// q per cycle, in [0, 1); 0: none.
    pub contraction: f64,
}

impl From<State<f64>> for Start {
    /// A start from a bare state (a user's, a branch's): no contraction.
    fn from(y: State<f64>) -> Start {
        Start {
            y,
            contraction: 0.0,
        }
    }
}

/// A place to run batches of simulations in lockstep.
pub trait Backend {
    /// Human-readable description, e.g. "gpu: llvmpipe (LLVM 15.0.7, 256 bits) [Vulkan]".
    fn describe(&self) -> String;
    /// What decides the numbers a backend produces, without the machine:
    /// `gpu_f32`, or the CPU's [`crate::arith::arithmetic`] (`cpu_f64`,
    /// `cpu_f32`, `cpu_f32x8` or `cpu_f32x8_fma`, the SIMD lanes without and
    /// with fused multiply-adds). A resumed sweep must keep it, or its
    /// arrays would mix arithmetic.
    fn arithmetic(&self) -> &'static str;
    /// Integrate every parameter set (all validated, all sharing `num`) and
    /// return one summary each, in order. `progress` is called with the
    /// count of simulations finished so far (monotone, may be called often).
    fn run(
        &mut self,
        params: &[Params],
        num: &Numerics,
        progress: &mut dyn FnMut(u64),
    ) -> Result<Vec<Summary>, EngineError>;
    /// [`Backend::run`] with warm starts: simulation i from the cycle-start
    /// state `init[i]` (same length as `params`; empty: all from rest),
    /// returning each one's [`Outcome`]; with auto steps `init` is the
    /// first rung's start (`crate::steps::run_auto`). The CPU and the GPU
    /// (which uploads the states, rounded to f32, and reads the end states
    /// back) both take it; a backend that cannot (the default) refuses with
    /// [`EngineError::Unsupported`].
    fn run_from(
        &mut self,
        params: &[Params],
        init: &[State<f64>],
        num: &Numerics,
    ) -> Result<Vec<Outcome>, EngineError> {
        let _ = (params, init, num);
        Err(EngineError::Unsupported {
            what: "a warm start from a given state (reduce --branches)".into(),
            backend: self.arithmetic(),
        })
    }
    /// One call of the runs `steps: "auto"` makes (`crate::steps::run_auto`):
    /// simulation i of `params` at `steps[i]` RK4 steps per cycle (one call
    /// may mix counts) from the [`Start`] `init[i]` (empty: every one from
    /// rest), with `num`'s settling and window (`num.steps` is not read);
    /// each one's [`Outcome`] in `params`' order. A backend that cannot
    /// (the default) refuses with [`EngineError::Unsupported`].
    fn run_steps_from(
        &mut self,
        params: &[Params],
        init: &[Start],
        steps: &[u32],
        num: &Numerics,
    ) -> Result<Vec<Outcome>, EngineError> {
        let _ = (params, init, steps, num);
        Err(EngineError::Unsupported {
            what: "per-simulation step counts from given starts".into(),
            backend: self.arithmetic(),
        })
    }
}

/// `init` (0 or one per simulation) and `steps` (one per simulation) fit
/// `n` simulations.
pub(crate) fn check_lengths(
    n: usize,
    init: usize,
    steps: Option<usize>,
) -> Result<(), EngineError> {
    if init != 0 && init != n {
        return Err(ParamError {
            field: "init",
            value: init.to_string(),
            allowed: format!("0 or one start state per simulation ({n})"),
        }
        .into());
    }
    match steps {
        Some(k) if k != n => Err(ParamError {
            field: "steps",
            value: format!("{k} counts"),
            allowed: format!("one count per simulation ({n})"),
        }
        .into()),
        _ => Ok(()),
    }
}

/// The checks of a [`Backend::run_steps_from`] call: the lengths, and
/// `num` valid at every count of `steps` (the range and the
/// steps-per-simulation bound are monotone in N, so the smallest and the
/// largest decide).
pub(crate) fn check_steps_call(
    n: usize,
    init: usize,
    steps: &[u32],
    num: &Numerics,
) -> Result<(), EngineError> {
    check_lengths(n, init, Some(steps.len()))?;
    let (lo, hi) = (steps.iter().min(), steps.iter().max());
    for &k in lo.into_iter().chain(hi) {
        Numerics {
            steps: Steps::Fixed(k),
            ..*num
        }
        .validate()?;
    }
    Ok(())
}

/// A backend that runs `inner` in slices and asks `stop` before each one:
/// how a caller (the Python package on Ctrl-C) interrupts a long batch
/// within about [`Interruptible::SLICE_SECONDS`]. Slices are sized from the
/// measured rate; results do not depend on them (a simulation never
/// depends on its neighbours), so the numbers are those of `inner` alone.
pub struct Interruptible<'a> {
    pub inner: &'a mut dyn Backend,
    /// Asked before each slice with the simulations done so far; true stops
    /// the run with [`EngineError::Cancelled`].
    pub stop: &'a mut dyn FnMut(u64) -> bool,
}

impl Interruptible<'_> {
    /// The wall-clock time one slice aims at.
    pub const SLICE_SECONDS: f64 = 0.2;
    /// The first slice, before any rate is known.
    const FIRST_SLICE: usize = 256;
}

impl Backend for Interruptible<'_> {
    fn describe(&self) -> String {
        self.inner.describe()
    }

    fn arithmetic(&self) -> &'static str {
        self.inner.arithmetic()
    }

    fn run(
        &mut self,
        params: &[Params],
        num: &Numerics,
        progress: &mut dyn FnMut(u64),
    ) -> Result<Vec<Summary>, EngineError> {
        let mut out = Vec::with_capacity(params.len());
        let mut slice = Self::FIRST_SLICE;
        while out.len() < params.len() {
            let done = out.len() as u64;
            if (self.stop)(done) {
                return Err(EngineError::Cancelled {
                    done,
                    total: params.len() as u64,
                });
            }
            let part = &params[out.len()..(out.len() + slice).min(params.len())];
            let t0 = std::time::Instant::now();
            out.extend(self.inner.run(part, num, &mut |j| progress(done + j))?);
            let per_s = part.len() as f64 / t0.elapsed().as_secs_f64().max(1e-6);
            // Aim at SLICE_SECONDS, growing at most 4× per slice.
            slice = ((per_s * Self::SLICE_SECONDS) as usize).clamp(1, slice.saturating_mul(4));
        }
        Ok(out)
    }
}
