//! `flapscape reduce DIR`: yaw authority, authority ratio and L/D landscapes
//! of a finished sweep (MODEL.md §7).

use std::path::PathBuf;

use super::input_error;
use crate::reduce::{reduce_dir, ReduceError};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A finished sweep directory (a Zarr v3 store). Writes its group
    /// `reduced/`: authority (µN·m per unit κ), lift_to_drag (at κ = 0.5),
    /// authority_ratio and rigid_authority (when the sweep ran rigid
    /// twins), status, the κ rule in the attributes.
    pub dir: PathBuf,
    /// Also write the reduced cells as a CSV table (one column per axis,
    /// per reduced array, and status) to FILE.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
}

/// Map a reduce failure to the CLI's error kinds (bad sweeps exit 2).
pub fn reduce_error(e: ReduceError) -> anyhow::Error {
    match e {
        ReduceError::Io { .. } => anyhow::Error::new(e),
        other => input_error(other.to_string()),
    }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let r = reduce_dir(&args.dir, args.csv.as_deref()).map_err(reduce_error)?;
    eprintln!(
        "flapscape: reduced {} cells ({:?} over kappa {:?}) into group reduced/ of {}: {}{}; ok {}, not_periodic {}, diverged {}",
        r.counts.total,
        r.kappa.method,
        r.kappa.values,
        args.dir.display(),
        r.arrays.join(", "),
        r.csv.as_deref().map(|c| format!(", {}", c.display())).unwrap_or_default(),
        r.counts.ok,
        r.counts.not_periodic,
        r.counts.diverged
    );
    Ok(())
}
