//! `flapscape bench`: throughput in simulation-steps per second (N × cycles ×
//! steps per cycle / seconds) of the GPU, the CPU SIMD lanes (at the level
//! chosen at run time, and at each forced level), the CPU f32 twin one
//! simulation at a time and the CPU f64 reference, at N = 2^a … 2^b side by
//! side, for the linear-hinge and the stop-hinge sweep cases.
//!
//! Each row also gives the rate per CPU-second of the process times the
//! cores (`cpu_rate`): on a machine shared with other work the wall rate
//! falls with the load, the CPU-time rate does not (it is what an idle
//! machine would do, as long as the threads never wait on each other).
//!
//! Beside each SIMD rate at AVX2 or AVX-512 (forced or chosen), on the
//! linear and stop cases, the fraction of this machine's limit measured in
//! the same run ([`super::bench_limit`]: an FMA probe in thread CPU time
//! divided by the kernel's counted work per step), of the CPU-time rate.
//!
//! Only measured numbers are printed. Each backend has a time budget
//! (`--max-seconds`): a size whose predicted time (the previous size's,
//! scaled by N) exceeds it is skipped, with the rest of that backend's sizes,
//! and shown as "-".

use std::time::Instant;

use anyhow::Context;

use super::bench_limit::Peak;
use super::param_flags::{NumericDefaults, NumericFlags};
use crate::arith::{Precision, SimdLevel};
use crate::compare::{random_params, sweep_cases};
use crate::engine::{Backend, EngineError};
use crate::gpu::{GpuBackend, GpuContext, GpuOptions};
use crate::params::{HingeKind, Numerics, Params, Steps, Transient};
use crate::reference::run_batch_at;
use crate::summary::Summary;

/// `bench`'s numerics: fewer cycles than a real run (2 transient, 2
/// averaged) and a fixed 256 steps per cycle (MODEL.md §6), since the
/// rate per step is what is measured.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BenchDefaults;

impl NumericDefaults for BenchDefaults {
    fn numerics() -> Numerics {
        Numerics {
            steps: Steps::Fixed(256),
            transient: Transient::Fixed(2),
            average: 2,
            ..Numerics::default()
        }
    }
}

crate::named::named_enum! {
    /// A backend `bench` times.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum BenchBackend: "backend" {
        /// The WGSL kernel on the GPU adapter.
        Gpu = "gpu",
        /// The CPU's SIMD lanes at the run-time level (the old name cpu_f32x8 is accepted).
        CpuSimd = "cpu_simd" | "cpu_f32x8",
        /// The SIMD lanes forced to AVX-512 (16 lanes).
        CpuSimdAvx512 = "cpu_simd_avx512",
        /// The SIMD lanes forced to AVX2 (8 lanes).
        CpuSimdAvx2 = "cpu_simd_avx2",
        /// The SIMD lanes forced to SSE (4 lanes).
        CpuSimdSse = "cpu_simd_sse",
        /// The SIMD lanes forced to one lane.
        CpuSimdScalar = "cpu_simd_scalar",
        /// The scalar f32 twin, one simulation at a time.
        CpuF32 = "cpu_f32",
        /// The f64 reference.
        CpuF64 = "cpu_f64",
    }
}

impl BenchBackend {
    /// The CPU precision and forced SIMD level (`None`: the run-time
    /// level); `None` for the GPU.
    fn cpu(self) -> Option<(Precision, Option<SimdLevel>)> {
        use BenchBackend::*;
        Some(match self {
            Gpu => return None,
            CpuSimd => (Precision::F32Simd, None),
            CpuSimdAvx512 => (Precision::F32Simd, Some(SimdLevel::Avx512)),
            CpuSimdAvx2 => (Precision::F32Simd, Some(SimdLevel::Avx2)),
            CpuSimdSse => (Precision::F32Simd, Some(SimdLevel::Sse)),
            CpuSimdScalar => (Precision::F32Simd, Some(SimdLevel::Scalar)),
            CpuF32 => (Precision::F32, None),
            CpuF64 => (Precision::F64, None),
        })
    }
}

#[derive(Debug, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// Range of log2 N, e.g. 12..20 (inclusive).
    #[arg(long, default_value = "12..20")]
    pub sizes: String,
    /// Time budget per backend and size (s); larger sizes are skipped once
    /// the predicted time exceeds it.
    #[arg(long, default_value_t = 30.0)]
    pub max_seconds: f64,
    #[command(flatten)]
    pub numerics: NumericFlags<BenchDefaults>,
    /// Kernel workgroup size (default: chosen for the adapter).
    #[arg(long)]
    pub workgroup_size: Option<u32>,
    /// GPU adapter: an index or part of a name or PCI bus id from
    /// `flapscape devices` [default: $FLAPSCAPE_ADAPTER, else the default adapter].
    #[arg(long, value_name = "INDEX|NAME", value_parser = crate::backend::parse_adapter)]
    pub adapter: Option<crate::backend::AdapterSelector>,
    /// RK4 steps per simulation per dispatch.
    #[arg(long)]
    pub steps_per_dispatch: Option<u32>,
    /// Timed runs per backend and size; the fastest is reported.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub repeat: u32,
    /// Backends to run, comma-separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "gpu,cpu_simd,cpu_f32,cpu_f64"
    )]
    pub backends: Vec<BenchBackend>,
    /// Hinge kinds of the sweep-like cases, comma-separated (each a table
    /// of its own).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "linear,stop")]
    pub hinge: Vec<HingeKind>,
    /// Wings from the validation domain (`compare::random_params`: all hinge
    /// kinds mixed) instead of the default sweep-like batches (κ 0.3–0.7 and
    /// f 80–240 Hz varied, as `benches/peers/peers.py` times; `--hinge`).
    #[arg(long)]
    pub random: bool,
    /// Print JSON ({"adapter", "rows": [{n, backend, seconds, sim_steps_per_s}]}).
    #[arg(long)]
    pub json: bool,
}

#[derive(Clone, Debug, serde::Serialize)]
struct Row {
    /// The hinge kind of the sweep cases ("linear", "stop", "rigid"), or
    /// "random" (`--random`).
    case: &'static str,
    n: u64,
    backend: &'static str,
    seconds: f64,
    sim_steps_per_s: f64,
    /// CPU seconds of the whole process during the run (user + system).
    cpu_seconds: f64,
    /// n × steps / cpu_seconds × cores: the idle-machine rate.
    cpu_rate: f64,
    /// This machine's limit for the backend's SIMD level on this case
    /// (simulation-steps/s, [`super::bench_limit`]); null where none.
    limit: Option<f64>,
    /// cpu_rate / limit.
    limit_fraction: Option<f64>,
}

#[derive(serde::Serialize)]
struct Report {
    /// "sweep" (the default cases) or "random" (`--random`).
    domain: &'static str,
    adapter: Option<String>,
    workgroup_size: Option<u32>,
    cpu_threads: usize,
    /// The SIMD level `cpu_simd` ran at.
    simd_level: &'static str,
    /// The FMA probe of this run (lane-FMA/s, CPU time × cores).
    peak: Peak,
    numerics: Numerics,
    max_seconds: f64,
    rows: Vec<Row>,
}

fn parse_sizes(s: &str) -> anyhow::Result<Vec<u32>> {
    let bad = || {
        super::input_error(format!(
            "--sizes {s:?}: expected A..B with 0 <= A <= B <= 26"
        ))
    };
    let (a, b) = match s.split_once("..") {
        Some((a, b)) => (a, b.trim_start_matches('=')),
        None => (s, s),
    };
    let a: u32 = a.trim().parse().map_err(|_| bad())?;
    let b: u32 = b.trim().parse().map_err(|_| bad())?;
    if a > b || b > 26 {
        return Err(bad());
    }
    Ok((a..=b).collect())
}

/// A CPU backend of `bench`: a precision, and for SIMD lanes the level.
struct CpuLanes {
    precision: Precision,
    level: Option<SimdLevel>,
}

impl Backend for CpuLanes {
    fn describe(&self) -> String {
        "cpu".into()
    }
    fn arithmetic(&self) -> &'static str {
        "cpu"
    }
    fn run(
        &mut self,
        params: &[Params],
        num: &Numerics,
        _: &mut dyn FnMut(u64),
    ) -> Result<Vec<Summary>, EngineError> {
        let level = self.level.unwrap_or_else(SimdLevel::configured);
        Ok(run_batch_at(params, num, self.precision, level))
    }
}

/// CPU seconds (user + system) of this process so far.
fn process_cpu_seconds() -> f64 {
    // SAFETY: getrusage writes into the zeroed struct we pass.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) };
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(u.ru_utime) + t(u.ru_stime)
}

impl BenchBackend {
    /// The SIMD level the backend's lanes run at (None: not SIMD lanes).
    fn simd_level(self) -> Option<SimdLevel> {
        match self.cpu()? {
            (Precision::F32Simd, level) => Some(level.unwrap_or_else(SimdLevel::configured)),
            _ => None,
        }
    }
}

/// The backends to time, each once in the table's order; a forced SIMD
/// level this CPU lacks is refused.
fn wanted_backends(args: &Args) -> anyhow::Result<Vec<BenchBackend>> {
    let wanted: Vec<BenchBackend> = BenchBackend::ALL
        .into_iter()
        .filter(|b| args.backends.contains(b))
        .collect();
    for b in &wanted {
        if let Some((_, Some(l))) = b.cpu() {
            if !l.supported() {
                return Err(super::input_error(format!(
                    "--backends {b}: this CPU does not support {} (best: {})",
                    l.name(),
                    SimdLevel::best().name()
                )));
            }
        }
    }
    Ok(wanted)
}

/// The cases: one per hinge kind asked for, or "random".
fn bench_cases(args: &Args) -> Vec<&'static str> {
    if args.random {
        vec!["random"]
    } else {
        HingeKind::ALL
            .into_iter()
            .filter(|h| args.hinge.contains(h))
            .map(HingeKind::name)
            .collect()
    }
}

/// `largest` parameter sets of `case`: the sweep-like batch with its
/// hinge, or the random domain.
fn case_params(case: &str, largest: usize) -> Vec<Params> {
    match case.parse::<HingeKind>() {
        Err(_) => random_params(largest, 1),
        Ok(hinge) => sweep_cases(largest)
            .into_iter()
            .map(|p| Params { hinge, ..p })
            .collect(),
    }
}

/// The GPU backend, opened and allocated for `largest` simulations outside
/// the timings.
fn open_gpu(args: &Args, largest: usize) -> anyhow::Result<GpuBackend> {
    let defaults = GpuOptions::default();
    let opts = GpuOptions {
        adapter: args
            .adapter
            .clone()
            .or_else(crate::backend::AdapterSelector::from_env),
        workgroup_size: args.workgroup_size,
        steps_per_dispatch: args
            .steps_per_dispatch
            .unwrap_or(defaults.steps_per_dispatch),
        ..defaults
    };
    let ctx = GpuContext::open(opts)
        .context("bench needs a GPU adapter (or --backends cpu_f32,cpu_f64)")?;
    let mut g = GpuBackend::new(ctx);
    g.reserve(largest)?;
    Ok(g)
}

/// What every measurement shares.
struct Plan<'a> {
    sizes: &'a [u32],
    repeat: u32,
    num: Numerics,
    max_seconds: f64,
    cores: f64,
    peak: Peak,
}

/// Time every backend on every case; the rows, and whether any size was
/// skipped.
fn measure_all(
    plan: &Plan,
    cases: &[&'static str],
    wanted: &[BenchBackend],
    gpu: &mut Option<GpuBackend>,
) -> anyhow::Result<(Vec<Row>, bool)> {
    let largest = 1usize << plan.sizes.last().copied().unwrap_or(0);
    let mut rows = Vec::new();
    let mut skipped = false;
    for &case in cases {
        let params = case_params(case, largest);
        for &b in wanted {
            let limit = b.simd_level().and_then(|l| plan.peak.limit(l, case));
            let mut cpu;
            let backend: &mut dyn Backend = match b.cpu() {
                None => gpu.as_mut().expect("opened above"),
                Some((precision, level)) => {
                    cpu = CpuLanes { precision, level };
                    &mut cpu
                }
            };
            skipped |= measure(
                backend,
                &params,
                plan,
                &mut |n, seconds, work, cpu_seconds| {
                    let cpu_rate = work / cpu_seconds.max(1e-9) * plan.cores;
                    rows.push(Row {
                        case,
                        n,
                        backend: b.name(),
                        seconds,
                        sim_steps_per_s: work / seconds,
                        cpu_seconds,
                        cpu_rate,
                        limit,
                        limit_fraction: limit.map(|l| cpu_rate / l),
                    })
                },
            )?;
        }
    }
    Ok((rows, skipped))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let sizes = parse_sizes(&args.sizes)?;
    if args.max_seconds.is_nan() || args.max_seconds <= 0.0 {
        return Err(super::input_error("--max-seconds must be > 0"));
    }
    let wanted = wanted_backends(&args)?;
    let cases = bench_cases(&args);
    SimdLevel::from_env().map_err(|e| super::input_error(e.to_string()))?;
    let num = args.numerics.to_numerics()?;
    let largest = 1usize << sizes.last().copied().unwrap_or(0);
    let mut gpu = if wanted.contains(&BenchBackend::Gpu) {
        Some(open_gpu(&args, largest)?)
    } else {
        None
    };
    let adapter = gpu.as_ref().map(|g| g.context().adapter_label());
    let workgroup_size = gpu.as_ref().map(|g| g.context().workgroup_size());
    let plan = Plan {
        sizes: &sizes,
        repeat: args.repeat,
        num,
        max_seconds: args.max_seconds,
        cores: std::thread::available_parallelism().map_or(1, |n| n.get()) as f64,
        peak: if wanted.iter().any(|b| b.simd_level().is_some()) {
            Peak::measure()
        } else {
            Peak::default()
        },
    };
    let (rows, skipped) = measure_all(&plan, &cases, &wanted, &mut gpu)?;
    let report = Report {
        domain: if args.random { "random" } else { "sweep" },
        adapter,
        workgroup_size,
        cpu_threads: rayon::current_num_threads(),
        simd_level: SimdLevel::configured().name(),
        peak: plan.peak,
        numerics: num,
        max_seconds: args.max_seconds,
        rows,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        let shown: Vec<&str> = wanted.iter().map(|b| b.name()).collect();
        print_tables(&report, &cases, &sizes, &shown, plan.cores);
        if skipped {
            println!(
                "-: not run, predicted to take more than --max-seconds {} (not extrapolated)",
                args.max_seconds
            );
        }
    }
    Ok(())
}

/// The text report: one table per case, a row per size, a column per backend.
fn print_tables(r: &Report, cases: &[&str], sizes: &[u32], shown: &[&str], cores: f64) {
    println!(
        "gpu: {}{}; cpu: {} threads",
        r.adapter.as_deref().unwrap_or("not run"),
        r.workgroup_size
            .map_or(String::new(), |w| format!(", workgroup {w}")),
        r.cpu_threads
    );
    let num = &r.numerics;
    println!(
        "{} wings; {} steps/cycle, transient {}, average {} (steps counted from each simulation's cycles); simulation-steps per second; SIMD level {}",
        if r.domain == "random" { "random-domain" } else { "sweep-like (kappa and f varied)" },
        num.steps,
        num.transient,
        num.average,
        r.simd_level
    );
    for &case in cases {
        println!(
            "\n{case} cases: wall rate (wall s) [rate per CPU-second x {cores} cores, its % of this machine's limit]"
        );
        print!("{:>9}", "n");
        for b in shown {
            print!(" {:>42}", b);
        }
        println!();
        for &k in sizes {
            let n = 1u64 << k;
            print!("{n:>9}");
            for b in shown {
                let cell = r
                    .rows
                    .iter()
                    .find(|row| row.case == case && row.n == n && row.backend == *b)
                    .map_or("-".to_string(), |row| {
                        let frac = row
                            .limit_fraction
                            .map_or(String::new(), |f| format!(", {:.0} %", 100.0 * f));
                        format!(
                            "{:.3e} ({:.2} s) [{:.3e}{frac}]",
                            row.sim_steps_per_s, row.seconds, row.cpu_rate
                        )
                    });
                print!(" {cell:>42}");
            }
            println!();
        }
    }
    let g = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{:.3e}", v));
    println!(
        "\nlimit: FMA probe (CPU time x cores) {} lane-FMA/s at avx2, {} at avx512, over {} (linear) / {} (stop) FMA-equivalents per step",
        g(r.peak.avx2_lane_fma_per_s),
        g(r.peak.avx512_lane_fma_per_s),
        super::bench_limit::WORK_LINEAR,
        super::bench_limit::WORK_STOP
    );
}

/// Time `backend` at each size of `plan` (after a warm-up on the smallest),
/// `plan.repeat` times: `row(n, wall seconds, RK4 steps, CPU seconds)` of
/// the fastest run per size. True when a size was skipped, its predicted
/// time (the last one's scaled by N) over `max_seconds`.
fn measure(
    backend: &mut dyn Backend,
    params: &[Params],
    plan: &Plan,
    row: &mut dyn FnMut(u64, f64, f64, f64),
) -> anyhow::Result<bool> {
    let (sizes, num, max_seconds) = (plan.sizes, &plan.num, plan.max_seconds);
    // Warm-up (threads, pipeline caches, page faults) on the smallest size.
    backend.run(&params[..1 << sizes[0]], num, &mut |_| {})?;
    let mut last: Option<(u64, f64)> = None;
    for &k in sizes {
        let n = 1u64 << k;
        if let Some((ln, lt)) = last {
            if lt * n as f64 / ln as f64 > max_seconds {
                return Ok(true);
            }
        }
        let mut best: Option<(f64, f64, f64)> = None;
        for _ in 0..plan.repeat {
            let c0 = process_cpu_seconds();
            let (seconds, work) = time(backend, &params[..n as usize], num)?;
            let cpu = process_cpu_seconds() - c0;
            if best.is_none_or(|(s, _, _)| seconds < s) {
                best = Some((seconds, work, cpu));
            }
        }
        let (seconds, work, cpu) = best.expect("repeat >= 1");
        row(n, seconds, work, cpu);
        last = Some((n, seconds));
    }
    Ok(false)
}

/// Seconds for one run, and the RK4 steps it took (each simulation's
/// `cycles` × steps per cycle).
fn time(b: &mut dyn Backend, params: &[Params], num: &Numerics) -> anyhow::Result<(f64, f64)> {
    let t = Instant::now();
    let out = b.run(params, num, &mut |_| {})?;
    let s = t.elapsed().as_secs_f64();
    anyhow::ensure!(
        out.len() == params.len(),
        "backend returned {} summaries for {}",
        out.len(),
        params.len()
    );
    Ok((s, crate::summary::steps_taken(&out, num)))
}
