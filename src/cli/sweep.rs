//! `flapscape sweep SPEC --out DIR`: run a sweep spec into a Zarr v3
//! store, chunk by chunk, with a progress bar on stderr; or one shard of it.

use std::path::PathBuf;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};

use super::input_error;
use crate::engine::BackendChoice;
use crate::reference::Precision;
use crate::sweep::{self, shard, spec, SweepError};

#[derive(Debug, clap::Args)]
#[command(after_long_help = "\
Shards: N processes may fill one DIR at once (a shared file system), each \
computing whole chunks: run `flapscape sweep SPEC --out DIR --shard I/N` for \
I = 0 … N−1 (in any order, at the same time or not), then \
`flapscape sweep SPEC --out DIR --resume`, which computes any chunk no shard \
finished, checks every chunk and finishes the store. The arrays are \
byte-identical to a single-process run.

Without --shard the shard comes from the environment:
  SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_MIN (default 0),
  SLURM_ARRAY_TASK_STEP (default 1), SLURM_ARRAY_TASK_COUNT (or --shards N):
      I = (ID − MIN) / STEP, N = COUNT   (Slurm job arrays)
  JOB_COMPLETION_INDEX with --shards N   (Kubernetes Indexed Jobs)

A second run without --resume or --shard on a directory that holds a sweep \
is refused (exit 2), as is any run whose spec, backend arithmetic or program \
version differs from the store's (the message names the difference).")]
pub struct Args {
    /// Sweep spec (JSON): parameter names in user units (freq Hz, angles
    /// degrees, torques µN·m, stiffness µN·m/rad, lengths mm, area mm²) →
    /// scalar, list, {"linspace": [a, b, n]} or {"logspace": [a, b, n]}
    /// (a, b are endpoint values, not exponents).
    pub spec: PathBuf,
    /// Output directory: a Zarr v3 group, one array per summary field plus
    /// `status`, coordinates per axis, `rigid/` for the rigid twins.
    #[arg(long)]
    pub out: PathBuf,
    /// Where to integrate [default: the spec's `backend`, else auto]. auto:
    /// a hardware GPU adapter (f32) when there is one, else the CPU's f32
    /// SIMD lanes at the run-time level (stored as float32).
    #[arg(long, value_enum)]
    pub backend: Option<BackendChoice>,
    /// Arithmetic of `--backend cpu` (auto does not read it; the GPU is
    /// always f32): f64 is the reference (stored as float64), f32-simd (the
    /// SIMD lanes at this CPU's level; old name f32x8) the fastest CPU path
    /// and what auto runs without a hardware GPU.
    #[arg(long, value_enum, default_value_t = Precision::F64)]
    pub precision: Precision,
    /// Continue an interrupted sweep in --out (or finish a sharded one):
    /// compute the chunks no earlier run or shard finished, verify all. On
    /// a finished store: verify every chunk file against its receipt,
    /// recompute (and name) any missing or damaged one, finish it again.
    #[arg(long)]
    pub resume: bool,
    /// Compute only shard I of N (0-based; chunks I, I+N, I+2N, …) and leave
    /// finishing to a later --resume run. Overrides the environment.
    #[arg(long, value_name = "I/N", value_parser = parse_shard)]
    pub shard: Option<shard::Shard>,
    /// Shard count N for JOB_COMPLETION_INDEX (or instead of
    /// SLURM_ARRAY_TASK_COUNT).
    #[arg(long, value_name = "N")]
    pub shards: Option<u64>,
    /// At most this many simulations per chunk (the unit of crash safety,
    /// of sharding and of a GPU batch; whole rows of the trailing axes).
    /// A store keeps the size it was created with.
    #[arg(long, default_value_t = sweep::DEFAULT_CHUNK)]
    pub chunk: u64,
    /// Print the plan (simulations, chunks, chunks already done, the
    /// estimated time from a short calibration on the chosen backend) and
    /// stop: nothing is written.
    #[arg(long)]
    pub dry_run: bool,
}

fn parse_shard(s: &str) -> Result<shard::Shard, String> {
    shard::parse_shard(s).map_err(|e| e.to_string())
}

/// Read and check a spec file: bad specs are input errors (exit status 2).
pub fn load_spec(path: &std::path::Path) -> anyhow::Result<spec::Spec> {
    let bytes = std::fs::read(path).map_err(|e| input_error(format!("{}: {e}", path.display())))?;
    let spec =
        spec::parse_bytes(&bytes).map_err(|e| input_error(format!("{}: {e}", path.display())))?;
    sweep::grid::Grid::new(&spec)
        .validate_all()
        .map_err(|e| input_error(format!("{}: {e}", path.display())))?;
    spec.check_hinge_uses()
        .map_err(|e| input_error(format!("{}: {e}", path.display())))?;
    for w in spec.plausibility() {
        super::note(&format!("warning: {}: {w}", path.display()));
    }
    Ok(spec)
}

/// Map a sweep failure to the CLI's error kinds.
pub fn sweep_error(e: SweepError) -> anyhow::Error {
    match e {
        SweepError::Io { .. }
        | SweepError::Corrupt { .. }
        | SweepError::Engine(_)
        | SweepError::Store(_) => anyhow::Error::new(e),
        other => input_error(other.to_string()),
    }
}

/// A sweep stopped by its machine (a full disk, a read-only file system,
/// permissions): what `--resume` does once that is fixed.
#[derive(Debug, thiserror::Error)]
#[error("{source} ({cause}: the chunks written so far are kept; once that is fixed, `{resume}` continues where this run stopped)")]
struct Stopped {
    source: SweepError,
    cause: &'static str,
    resume: String,
}

fn with_resume_hint(e: SweepError, args: &Args) -> anyhow::Error {
    let cause = crate::store::fs::storage_io(&e).and_then(crate::fsutil::cause);
    match cause {
        Some(cause) => anyhow::Error::new(Stopped {
            source: e,
            cause,
            resume: format!(
                "flapscape sweep {} --out {} --resume",
                crate::slurm::shell_quote(&args.spec.to_string_lossy()),
                crate::slurm::shell_quote(&args.out.to_string_lossy())
            ),
        }),
        None => sweep_error(e),
    }
}

/// A progress bar for `total` simulations on stderr (simulations/s, ETA).
pub fn progress_bar(label: &str) -> ProgressBar {
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{elapsed_precise}] {wide_bar} {human_pos}/{human_len} sims  {per_sec}  ETA {eta}",
        )
        .expect("valid template"),
    );
    bar.set_prefix(label.to_string());
    bar
}

fn shape_text(shape: &[usize]) -> String {
    shape
        .iter()
        .map(|n| n.to_string())
        .collect::<Vec<_>>()
        .join("×")
}

/// Seconds in words: "42 s", "3.5 min", "2.1 h", "4.0 days", "3.2e3 years".
fn duration_text(s: f64) -> String {
    const YEAR: f64 = 365.25 * 86_400.0;
    match s {
        s if s < 120.0 => format!("{s:.1} s"),
        s if s < 7_200.0 => format!("{:.1} min", s / 60.0),
        s if s < 172_800.0 => format!("{:.1} h", s / 3_600.0),
        s if s < YEAR => format!("{:.1} days", s / 86_400.0),
        s => format!("{:.2e} years", s / YEAR),
    }
}

/// The line printed before any work (and alone by --dry-run).
fn plan_text(p: &sweep::Preview, cal: &sweep::Calibration, backend: &str) -> String {
    let rigid = p
        .rigid_shape
        .as_ref()
        .map(|s| format!(" + rigid twins {}", shape_text(s)))
        .unwrap_or_default();
    format!(
        "plan: {} simulations ({}{rigid}) in {} chunks of at most {} cells; {} chunks done before, {} to compute ({} simulations); estimated {} on {backend} (calibrated: {} simulations spread over the grid took {:.3} s, {:.0} simulations/s)",
        p.simulations,
        shape_text(&p.sweep_shape),
        p.chunks,
        p.chunk_cells,
        p.chunks_done,
        p.chunks_todo,
        p.simulations_todo,
        duration_text(cal.estimate_s(p.simulations_todo)),
        cal.simulations,
        cal.seconds,
        cal.simulations_per_s,
    )
}

fn counts_text(c: &sweep::Counts) -> String {
    format!(
        "ok {}, not_periodic {}, diverged {}",
        c.ok, c.not_periodic, c.diverged
    )
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let spec = load_spec(&args.spec)?;
    crate::fsutil::check_output_dir("--out", &args.out, &[args.spec.as_path()])
        .map_err(|e| input_error(e.to_string()))?;
    let env = |k: &str| std::env::var(k).ok();
    let shard =
        shard::select(args.shard, args.shards, &env).map_err(|e| input_error(e.to_string()))?;
    let choice = args.backend.or(spec.backend).unwrap_or(BackendChoice::Auto);
    let mut backend = sweep::backend_for(choice, args.precision, &mut super::note)
        .context("opening the backend")?;
    let opts = sweep::Options {
        chunk: args.chunk,
        resume: args.resume,
        shard,
    };
    let preview =
        sweep::preview(&spec, &args.out, backend.arithmetic(), &opts).map_err(sweep_error)?;
    let cal =
        sweep::calibrate(&spec, backend.as_mut(), preview.chunk_cells).map_err(sweep_error)?;
    eprintln!(
        "flapscape: {}",
        plan_text(&preview, &cal, &backend.describe())
    );
    if args.dry_run {
        return Ok(());
    }
    let bar = progress_bar(&match shard {
        Some(s) => format!("shard {s}"),
        None => "sweep".to_string(),
    });
    let r = sweep::run(
        &spec,
        &args.out,
        backend.as_mut(),
        &opts,
        &mut |done, total| {
            bar.set_length(total);
            bar.set_position(done);
        },
    )
    .map_err(|e| {
        bar.finish_and_clear();
        with_resume_hint(e, &args)
    })?;
    bar.finish_and_clear();
    let shape = shape_text(&r.sweep.shape);
    if let Some(s) = &r.shard {
        eprintln!(
            "flapscape: shard {s}: computed {} of {} chunks ({} simulations) in {}; {} chunks were done before. Finish with `flapscape sweep SPEC --out {} --resume` once every shard is done",
            r.chunks_computed,
            r.chunks_total,
            r.timings.simulated,
            args.out.display(),
            r.chunks_before,
            args.out.display()
        );
    } else {
        if r.chunks_before > 0 {
            eprintln!(
                "flapscape: resume: {} of {} chunks were finished by earlier runs or shards; computed the other {}",
                r.chunks_before, r.chunks_total, r.chunks_computed
            );
        }
        for why in &r.recomputed {
            eprintln!("flapscape: recomputed a chunk: {why}");
        }
        eprintln!(
            "flapscape: sweep of {} simulations ({shape}) in {}: {}",
            r.sweep.counts.total,
            args.out.display(),
            counts_text(&r.sweep.counts)
        );
        if let Some(rg) = &r.rigid {
            eprintln!(
                "flapscape: rigid twins (group rigid/): {} simulations: {}",
                rg.counts.total,
                counts_text(&rg.counts)
            );
        }
    }
    eprintln!(
        "flapscape: {} simulated in this run, {:.1} s, {:.0} simulations/s on {}",
        r.timings.simulated, r.timings.compute_s, r.timings.simulations_per_s, r.backend
    );
    let c = &r.sweep.counts;
    if r.shard.is_none() && c.total > 0 && c.diverged == c.total {
        return Err(anyhow::anyhow!(
            "every one of the {} simulations diverged (the store is written): {}",
            c.total,
            super::simulate::slip_hint(
                &spec.plausibility(),
                "check the parameters (units: Hz, degrees), or raise `steps`"
            )
        ));
    }
    Ok(())
}
