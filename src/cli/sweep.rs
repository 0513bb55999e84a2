//! `flapscape sweep SPEC --out DIR`: run a sweep spec, streaming chunks to
//! disk with a progress bar on stderr.

use std::path::PathBuf;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};

use super::input_error;
use crate::engine::BackendChoice;
use crate::reference::Precision;
use crate::sweep::{self, spec, SweepError};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Sweep spec (JSON): parameter names in user units (freq Hz, angles
    /// degrees, torques µN·m, stiffness µN·m/rad, lengths mm, area mm²) →
    /// scalar, list, {"linspace": [a, b, n]} or {"logspace": [a, b, n]}
    /// (a, b are endpoint values, not exponents).
    pub spec: PathBuf,
    /// Output directory: manifest.json and one .npy per summary field.
    #[arg(long)]
    pub out: PathBuf,
    /// Where to integrate [default: the spec's `backend`, else auto].
    #[arg(long, value_enum)]
    pub backend: Option<BackendChoice>,
    /// Arithmetic of the CPU backend (the GPU is always f32): f64 is the
    /// reference, f32x8 the fastest CPU path.
    #[arg(long, value_enum, default_value_t = Precision::F64)]
    pub precision: Precision,
    /// Continue an interrupted sweep in --out from its finished chunks.
    #[arg(long)]
    pub resume: bool,
    /// Simulations per chunk file (the unit of crash safety and of a GPU
    /// batch). Ignored with --resume (the first run's size is kept).
    #[arg(long, default_value_t = sweep::DEFAULT_CHUNK)]
    pub chunk: u64,
}

/// Read and check a spec file: bad specs are input errors (exit status 2).
pub fn load_spec(path: &std::path::Path) -> anyhow::Result<spec::Spec> {
    let bytes = std::fs::read(path).map_err(|e| input_error(format!("{}: {e}", path.display())))?;
    let spec =
        spec::parse_bytes(&bytes).map_err(|e| input_error(format!("{}: {e}", path.display())))?;
    sweep::grid::Grid::new(&spec)
        .validate_all()
        .map_err(|e| input_error(format!("{}: {e}", path.display())))?;
    Ok(spec)
}

/// Map a sweep failure to the CLI's error kinds.
pub fn sweep_error(e: SweepError) -> anyhow::Error {
    match e {
        SweepError::Io { .. } | SweepError::Corrupt { .. } | SweepError::Engine(_) => {
            anyhow::Error::new(e)
        }
        other => input_error(other.to_string()),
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

pub fn run(args: Args) -> anyhow::Result<()> {
    let spec = load_spec(&args.spec)?;
    let choice = args.backend.or(spec.backend).unwrap_or(BackendChoice::Auto);
    let mut backend = sweep::backend_for(choice, args.precision, &mut super::note)
        .context("opening the backend")?;
    let bar = progress_bar("sweep");
    let opts = sweep::Options {
        chunk: args.chunk,
        resume: args.resume,
    };
    let m = sweep::run(
        &spec,
        &args.out,
        backend.as_mut(),
        &opts,
        &mut |done, total| {
            bar.set_length(total);
            bar.set_position(done);
        },
    )
    .map_err(sweep_error)?;
    bar.finish_and_clear();
    let c = m.sweep.counts;
    eprintln!(
        "flapscape: sweep of {} simulations ({}) in {}: ok {}, not_periodic {}, diverged {}",
        c.total,
        m.sweep
            .shape
            .iter()
            .map(|n| n.to_string())
            .collect::<Vec<_>>()
            .join("×"),
        args.out.display(),
        c.ok,
        c.not_periodic,
        c.diverged
    );
    if let Some(r) = &m.rigid {
        eprintln!(
            "flapscape: rigid twins: {} simulations: ok {}, not_periodic {}, diverged {}",
            r.counts.total, r.counts.ok, r.counts.not_periodic, r.counts.diverged
        );
    }
    eprintln!(
        "flapscape: {} simulated in this run, {:.1} s, {:.0} simulations/s on {}",
        m.timings.simulated, m.timings.compute_s, m.timings.simulations_per_s, m.backend
    );
    Ok(())
}
