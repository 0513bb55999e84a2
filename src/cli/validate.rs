//! `flapscape validate`: random simulations on the GPU and on the CPU
//! reference (f32 twin and f64), compared field by field against stated
//! tolerances (`compare::Tolerances`). Exits with status 1 when one is
//! exceeded.

use std::time::Instant;

use anyhow::Context;

use super::param_flags::NumericFlags;
use crate::compare::{random_params, scale_label, Comparison, Tolerances, BORDERLINE_FACTOR};
use crate::engine::{Backend, CpuBackend};
use crate::gpu::{GpuBackend, GpuContext, GpuOptions};
use crate::params::Numerics;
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
    pub numerics: NumericFlags,
    /// GPU adapter: an index or part of a name or PCI bus id from
    /// `flapscape devices` [default: $FLAPSCAPE_ADAPTER, else the default adapter].
    #[arg(long, value_name = "INDEX|NAME", value_parser = crate::backend::parse_adapter)]
    pub adapter: Option<crate::backend::AdapterSelector>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(serde::Serialize)]
struct Report<'a> {
    adapter: String,
    n: usize,
    seed: u64,
    numerics: Numerics,
    tolerances: &'a Tolerances,
    gpu_vs_f32: &'a Comparison,
    gpu_vs_f64: &'a Comparison,
    f32_vs_f64: &'a Comparison,
    failures: &'a [String],
    seconds: [f64; 3],
}

fn timed(
    b: &mut dyn Backend,
    params: &[crate::params::Params],
    num: &Numerics,
) -> anyhow::Result<(Vec<Summary>, f64)> {
    let t = Instant::now();
    let out = b.run(params, num, &mut |_| {})?;
    Ok((out, t.elapsed().as_secs_f64()))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if !(1..=10_000_000).contains(&args.n) {
        return Err(super::input_error(format!(
            "invalid n = {}: must be an integer in [1, 10000000] simulations",
            args.n
        )));
    }
    let num = args.numerics.to_numerics()?;
    let params = random_params(args.n, args.seed);
    let opts = GpuOptions {
        adapter: args
            .adapter
            .clone()
            .or_else(crate::backend::AdapterSelector::from_env),
        ..GpuOptions::default()
    };
    let ctx = GpuContext::open(opts).context("validate needs a GPU adapter")?;
    let adapter = ctx.adapter_label();
    let mut gpu = GpuBackend::new(ctx);
    let (g, tg) = timed(&mut gpu, &params, &num)?;
    let (s32, t32) = timed(
        &mut CpuBackend {
            precision: Precision::F32,
        },
        &params,
        &num,
    )?;
    let (s64, t64) = timed(
        &mut CpuBackend {
            precision: Precision::F64,
        },
        &params,
        &num,
    )?;
    let tol = Tolerances::default();
    let gf = Comparison::new(&params, &g, &s32, num.periodic_tol);
    let gd = Comparison::new(&params, &g, &s64, num.periodic_tol);
    let fd = Comparison::new(&params, &s32, &s64, num.periodic_tol);
    let mut failures = tol.check("gpu vs cpu f32", &gf, args.n, true);
    failures.extend(tol.check("gpu vs cpu f64", &gd, args.n, false));

    if args.json {
        let r = Report {
            adapter,
            n: args.n,
            seed: args.seed,
            numerics: num,
            tolerances: &tol,
            gpu_vs_f32: &gf,
            gpu_vs_f64: &gd,
            f32_vs_f64: &fd,
            failures: &failures,
            seconds: [tg, t32, t64],
        };
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!("adapter: {adapter}");
        println!(
            "{} random simulations (seed {}), {} steps/cycle, transient {}, average {}; gpu {:.2} s, cpu f32 {:.2} s, cpu f64 {:.2} s",
            args.n, args.seed, num.steps, num.transient, num.average, tg, t32, t64
        );
        println!(
            "max error over simulations both sides call ok with periodicity <= threshold/{} ({}, {}, {} of them; {}, {}, {} more ok but nearer the threshold):",
            BORDERLINE_FACTOR, gf.both_ok, gd.both_ok, fd.both_ok, gf.near_threshold, gd.near_threshold, fd.near_threshold
        );
        println!(
            "{:<16} {:>14} {:>11} {:>11} {:>11} {:>10} {:>10}",
            "field", "scale", "gpu~f32", "gpu~f64", "f32~f64", "tol~f32", "tol~f64"
        );
        for (i, f) in Summary::FIELDS.iter().enumerate() {
            println!(
                "{:<16} {:>14} {:>11.2e} {:>11.2e} {:>11.2e} {:>10.1e} {:>10.1e}",
                f.name,
                scale_label(f.name),
                gf.fields[i].max,
                gd.fields[i].max,
                fd.fields[i].max,
                tol.twin(f.name),
                tol.reference(f.name),
            );
        }
        println!(
            "status mismatches (periodicity within {}x of the threshold: borderline):",
            BORDERLINE_FACTOR
        );
        for (name, c) in [("gpu~f32", &gf), ("gpu~f64", &gd), ("f32~f64", &fd)] {
            println!(
                "  {name}: {} clear, {} borderline; both ok: {} compared, {} on different orbits, {} with error bars > {:.0e} (not compared)",
                c.mismatches.len(),
                c.borderline_mismatches,
                c.both_ok,
                c.different_orbit.len(),
                c.loose,
                crate::compare::COMPARABLE_ERROR
            );
        }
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
