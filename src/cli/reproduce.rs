//! `flapscape reproduce`: regenerate the paper's figures from the model.

use std::path::PathBuf;

use anyhow::Context;

use super::sweep::progress_bar;
use crate::engine::BackendChoice;
use crate::reference::Precision;
use crate::reproduce::reproduce;
use crate::sweep::backend_for;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output directory for figures (PNG, SVG), their CSV/JSON data and the
    /// design-map sweep (design_map/, resumable) [default: results/paper,
    /// or results/paper-quick with --quick, so the full figures are kept].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Where to integrate the 2-DOF simulations.
    #[arg(long, value_enum, default_value_t = BackendChoice::Auto)]
    pub backend: BackendChoice,
    /// Arithmetic of the CPU backend (the GPU is always f32): f64 is the
    /// reference, f32-simd (the SIMD lanes; old name f32x8) the fastest CPU path.
    #[arg(long, value_enum, default_value_t = Precision::F64)]
    pub precision: Precision,
    /// Small grids and 64 steps per cycle (seconds, for tests) instead of
    /// the full figures and the design maps (about 2 minutes on 2 CPU
    /// cores with AVX-512).
    #[arg(long)]
    pub quick: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let out = args.out.unwrap_or_else(|| {
        PathBuf::from(if args.quick {
            "results/paper-quick"
        } else {
            "results/paper"
        })
    });
    let mut backend = backend_for(args.backend, args.precision, &mut super::note)
        .context("opening the backend")?;
    let bar = progress_bar("design map");
    let report = reproduce(&out, args.quick, backend.as_mut(), &mut |done, total| {
        bar.set_length(total);
        bar.set_position(done);
    })?;
    bar.finish_and_clear();
    for f in &report.files {
        println!("{}", f.display());
    }
    let dm = &report.summary["design_map"];
    eprintln!(
        "flapscape: design map {} simulations + {} rigid twins; {:.1} s computing ({:.0} simulations/s)",
        dm["simulations"],
        dm["rigid_twins"],
        dm["compute_s"].as_f64().unwrap_or(0.0),
        dm["simulations_per_s"].as_f64().unwrap_or(0.0)
    );
    Ok(())
}
