//! `flapscape validate`: random simulations on the GPU, on the CPU's SIMD
//! lanes at the run-time level (the path `--backend auto` takes without a
//! hardware GPU) and on the CPU reference (f32 twin and f64), compared
//! field by field against stated tolerances (`compare::Tolerances`): the
//! GPU and the SIMD lanes each against the f32 twin (twin tolerances) and
//! against f64 (reference tolerances). Without a GPU adapter the GPU rows
//! are left out (and said so). Exits with status 1 when one is exceeded.

use std::time::Instant;

use super::param_flags::{NumericDefaults, NumericFlags};
use crate::arith::SimdLevel;
use crate::compare::{random_params, scale_label, Comparison, Tolerances, BORDERLINE_FACTOR};
use crate::engine::{Backend, CpuBackend};
use crate::gpu::{GpuBackend, GpuContext, GpuOptions};
use crate::params::{Numerics, Params, Steps};
use crate::reference::Precision;
use crate::summary::Summary;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Number of random simulations, in [1, 10000000].
    #[arg(long, default_value_t = 4096)]
    pub n: usize,
    /// Seed of the random parameter sets.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    pub numerics: NumericFlags<ValidateDefaults>,
    /// GPU adapter: an index or part of a name or PCI bus id from
    /// `flapscape devices` [default: $FLAPSCAPE_ADAPTER, else the default
    /// adapter; none found: the GPU rows are left out].
    #[arg(long, value_name = "INDEX|NAME", value_parser = crate::backend::parse_adapter)]
    pub adapter: Option<crate::backend::AdapterSelector>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// `validate`'s numerics: the table's, but a fixed 256 steps per cycle
/// (MODEL.md §6). The backends' kernels are compared at one step count;
/// under `steps: auto` two sides may take different counts where the
/// estimate is near `step_tol`, and every bar carries the integration
/// estimate, which would hide the round-off being checked (`--steps auto`
/// compares the ladders instead).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ValidateDefaults;

impl NumericDefaults for ValidateDefaults {
    fn numerics() -> Numerics {
        Numerics {
            steps: Steps::Fixed(256),
            ..Numerics::default()
        }
    }
}

/// One compared pair: `a` against the reference side `b`.
#[derive(serde::Serialize)]
struct Pair {
    /// "gpu~f32", "simd~f64", …
    label: String,
    /// True: held to the twin tolerances (f32 against f32), else to the
    /// reference ones (f32 against f64).
    twin: bool,
    checked: bool,
    comparison: Comparison,
}

#[derive(serde::Serialize)]
struct Report<'a> {
    /// The GPU adapter, or null when none opened.
    adapter: Option<String>,
    /// The SIMD level the lanes ran at (`FLAPSCAPE_SIMD`, else the best
    /// this CPU has: what `auto` takes).
    simd_level: &'static str,
    simd_lanes: usize,
    n: usize,
    seed: u64,
    numerics: Numerics,
    tolerances: &'a Tolerances,
    pairs: &'a [Pair],
    failures: &'a [String],
    /// Seconds per side: gpu (when run), simd, f32, f64.
    seconds: &'a [(&'static str, f64)],
}

fn timed(
    b: &mut dyn Backend,
    params: &[Params],
    num: &Numerics,
) -> anyhow::Result<(Vec<Summary>, f64)> {
    let t = Instant::now();
    let out = b.run(params, num, &mut |_| {})?;
    Ok((out, t.elapsed().as_secs_f64()))
}

fn cpu(precision: Precision) -> CpuBackend {
    CpuBackend { precision }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if !(1..=10_000_000).contains(&args.n) {
        return Err(super::input_error(format!(
            "invalid n = {}: must be an integer in [1, 10000000] simulations",
            args.n
        )));
    }
    let num = args.numerics.to_numerics()?;
    let level = SimdLevel::from_env().map_err(|e| super::input_error(e.to_string()))?;
    let params = random_params(args.n, args.seed);
    let opts = GpuOptions {
        adapter: args
            .adapter
            .clone()
            .or_else(crate::backend::AdapterSelector::from_env),
        ..GpuOptions::default()
    };
    let gpu = match GpuContext::open(opts) {
        Ok(ctx) => Some(ctx),
        // An adapter asked for by name must open.
        Err(e) if args.adapter.is_some() => {
            return Err(anyhow::Error::new(e).context("validate: the adapter --adapter names"))
        }
        Err(e) => {
            super::note(&format!(
                "validate: no GPU adapter ({e}): the GPU rows are left out"
            ));
            None
        }
    };
    let adapter = gpu.as_ref().map(GpuContext::adapter_label);
    let mut seconds = Vec::new();
    let g = match gpu {
        Some(ctx) => {
            let (g, t) = timed(&mut GpuBackend::new(ctx), &params, &num)?;
            seconds.push(("gpu", t));
            Some(g)
        }
        None => None,
    };
    let mut side = |name, precision| -> anyhow::Result<Vec<Summary>> {
        let (out, t) = timed(&mut cpu(precision), &params, &num)?;
        seconds.push((name, t));
        Ok(out)
    };
    let simd = side("simd", Precision::F32Simd)?;
    let s32 = side("f32", Precision::F32)?;
    let s64 = side("f64", Precision::F64)?;
    let pair = |label: &str, a: &[Summary], b: &[Summary], twin, checked| Pair {
        label: label.to_string(),
        twin,
        checked,
        comparison: Comparison::new(&params, a, b, num.periodic_tol),
    };
    let mut pairs = Vec::new();
    if let Some(g) = &g {
        pairs.push(pair("gpu~f32", g, &s32, true, true));
        pairs.push(pair("gpu~f64", g, &s64, false, true));
    }
    pairs.push(pair("simd~f32", &simd, &s32, true, true));
    pairs.push(pair("simd~f64", &simd, &s64, false, true));
    pairs.push(pair("f32~f64", &s32, &s64, false, false));
    let tol = Tolerances::default();
    let failures: Vec<String> = pairs
        .iter()
        .filter(|p| p.checked)
        .flat_map(|p| tol.check(&p.label, &p.comparison, args.n, p.twin))
        .collect();
    if args.json {
        let r = Report {
            adapter,
            simd_level: level.name(),
            simd_lanes: level.lanes(),
            n: args.n,
            seed: args.seed,
            numerics: num,
            tolerances: &tol,
            pairs: &pairs,
            failures: &failures,
            seconds: &seconds,
        };
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        print_table(
            &args,
            &num,
            level,
            adapter.as_deref(),
            &pairs,
            &tol,
            &seconds,
        );
        if failures.is_empty() {
            println!("ok: every tolerance holds");
        }
    }
    if !failures.is_empty() {
        for f in &failures {
            eprintln!("flapscape: validate: {f}");
        }
        anyhow::bail!("{} tolerance(s) exceeded", failures.len());
    }
    Ok(())
}

/// The table: one row per field, one column per pair, then the tolerances.
fn print_table(
    args: &Args,
    num: &Numerics,
    level: SimdLevel,
    adapter: Option<&str>,
    pairs: &[Pair],
    tol: &Tolerances,
    seconds: &[(&str, f64)],
) {
    println!(
        "adapter: {}",
        adapter.unwrap_or("none (no GPU adapter opened: gpu rows left out)")
    );
    println!(
        "simd: {} ({} lanes{}), the level --backend auto runs on the CPU",
        level.name(),
        level.lanes(),
        if level.fused() {
            ", fused multiply-adds"
        } else {
            ""
        }
    );
    let times: Vec<String> = seconds
        .iter()
        .map(|(n, t)| format!("{n} {t:.2} s"))
        .collect();
    println!(
        "{} random simulations (seed {}), {} steps/cycle, transient {}, average {}; {}",
        args.n,
        args.seed,
        num.steps,
        num.transient,
        num.average,
        times.join(", ")
    );
    let counts = |f: &dyn Fn(&Comparison) -> usize| {
        pairs
            .iter()
            .map(|p| f(&p.comparison).to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    println!(
        "max error over simulations both sides call ok with periodicity <= threshold/{} ({} of them; {} more ok but nearer the threshold):",
        BORDERLINE_FACTOR,
        counts(&|c| c.both_ok),
        counts(&|c| c.near_threshold)
    );
    let mut head = format!("{:<16} {:>14}", "field", "scale");
    for p in pairs {
        head += &format!(" {:>10}", p.label);
    }
    println!("{head} {:>10} {:>10}", "tol~f32", "tol~f64");
    for (i, f) in Summary::FIELDS.iter().enumerate() {
        let mut row = format!("{:<16} {:>14}", f.name, scale_label(f.name));
        for p in pairs {
            row += &format!(" {:>10.2e}", p.comparison.fields[i].max);
        }
        println!(
            "{row} {:>10.1e} {:>10.1e}",
            tol.twin(f.name),
            tol.reference(f.name)
        );
    }
    println!(
        "status mismatches (periodicity within {}x of the threshold: borderline):",
        BORDERLINE_FACTOR
    );
    for p in pairs {
        let c = &p.comparison;
        println!(
            "  {}: {} clear, {} borderline; both ok: {} compared, {} on different orbits, {} with error bars > {:.0e} (not compared){}",
            p.label,
            c.mismatches.len(),
            c.borderline_mismatches,
            c.both_ok,
            c.different_orbit.len(),
            c.loose,
            crate::compare::COMPARABLE_ERROR,
            if p.checked { "" } else { "; shown, not checked" }
        );
    }
}
