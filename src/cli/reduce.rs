//! `flapscape reduce DIR`: yaw authority, authority ratio and L/D landscapes
//! of a finished sweep (MODEL.md §7).

use std::path::PathBuf;

use super::input_error;
use crate::backend::{BackendChoice, Precision};
use crate::branches::branches;
use crate::operating_point::{counts, operating_point, Criterion};
use crate::reduce::{reduce_dir, reduce_store, write_reduced, ReduceError, ReduceReport};
use crate::store;

pub use crate::operating_point::GROUP as OPERATING_POINT_GROUP;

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
    /// Also reduce each design to its operating point (MODEL.md §7) and
    /// write group `reduced/operating_point/`: per design (the sweep without
    /// its `freq` and `kappa` axes) the `freq` sample (Hz) with the largest
    /// L/D (`max-lift-to-drag`, the paper's criterion) or φ_pp
    /// (`max-stroke`) at κ = 0.5, and lift_to_drag, phi_pp (rad),
    /// psi_abs_mean (rad), authority (µN·m per unit κ), authority_ratio
    /// (with rigid twins) there. Designs whose maximum lies on the first or
    /// last frequency sample are flagged `edge` (status 3) and masked.
    #[arg(long, value_name = "CRITERION")]
    pub operating_point: Option<String>,
    /// For each symmetry-broken cell (status symmetry_broken: the κ = 0.5
    /// orbit is one of a mirror-image pair), also compute the authority
    /// along each branch: κ = 0.5 again, then every κ point warm-started
    /// from its settled state and from its mirror, batched on --backend.
    /// Adds branch_authority, mirror_authority (µN·m per unit κ, with
    /// `_err`), branch_yaw and mirror_yaw (µN·m) to `reduced/`.
    #[arg(long)]
    pub branches: bool,
    /// Where --branches integrates: the CPU (`auto` too), or the GPU
    /// kernel (f32, warm-started from the uploaded states).
    #[arg(long, value_enum, default_value_t = BackendChoice::Cpu, requires = "branches")]
    pub backend: BackendChoice,
    /// Arithmetic of --branches on the CPU: f64 (the reference), f32,
    /// f32-simd.
    #[arg(long, value_enum, default_value_t = Precision::F64, requires = "branches")]
    pub precision: Precision,
}

/// Map a reduce failure to the CLI's error kinds (bad sweeps exit 2).
pub fn reduce_error(e: ReduceError) -> anyhow::Error {
    match e {
        ReduceError::Io { .. } => anyhow::Error::new(e),
        ReduceError::Store(s) => super::export::store_error(s),
        other => input_error(other.to_string()),
    }
}

/// `reduce --branches`: the reduction, the per-branch authority of its
/// symmetry-broken cells, then group `reduced/` with both.
fn reduce_with_branches(args: &Args) -> anyhow::Result<ReduceReport> {
    // auto: the CPU path in --precision (f64 by default).
    let choice = match args.backend {
        BackendChoice::Gpu => BackendChoice::Gpu,
        BackendChoice::Auto | BackendChoice::Cpu => BackendChoice::Cpu,
    };
    let mut backend = crate::engine::open_backend_noting(choice, args.precision, &mut super::note)
        .map_err(|e| input_error(e.to_string()))?;
    let (sweep, mut reduced) = reduce_store(&args.dir).map_err(reduce_error)?;
    let b = branches(&sweep, &mut reduced, backend.as_mut()).map_err(|e| {
        if e.is_input() {
            input_error(format!("--branches: {:#}", anyhow::Error::new(e)))
        } else {
            anyhow::Error::new(e)
        }
    })?;
    eprintln!(
        "flapscape: branches: {} symmetry-broken cells, both branch authorities for {} ({} simulations on {})",
        b.cells,
        b.both,
        b.simulations,
        backend.describe()
    );
    write_reduced(&args.dir, &reduced, args.csv.as_deref()).map_err(reduce_error)
}

pub fn run(args: Args) -> anyhow::Result<()> {
    // Refuse a bad criterion before any work.
    let criterion = match &args.operating_point {
        Some(c) => Some(
            c.parse::<Criterion>()
                .map_err(|e| input_error(e.to_string()))?,
        ),
        None => None,
    };
    if let Some(csv) = &args.csv {
        crate::fsutil::check_output("--csv", csv, &[args.dir.as_path()])
            .map_err(|e| input_error(e.to_string()))?;
    }
    let r = if args.branches {
        reduce_with_branches(&args)?
    } else {
        reduce_dir(&args.dir, args.csv.as_deref()).map_err(reduce_error)?
    };
    eprintln!(
        "flapscape: reduced {} cells ({} over kappa {}) into group reduced/ of {}: {}{}; ok {}, not_periodic {}, diverged {}, symmetry_broken {}",
        r.counts.total,
        r.kappa.method,
        r.kappa
            .values
            .iter()
            .map(|&k| crate::params::fmt_sig(k, 6))
            .collect::<Vec<_>>()
            .join(", "),
        args.dir.display(),
        r.arrays.join(", "),
        r.csv.as_deref().map(|c| format!(", {}", c.display())).unwrap_or_default(),
        r.counts.ok,
        r.counts.not_periodic,
        r.counts.diverged,
        r.counts.symmetry_broken
    );
    if let Some(criterion) = criterion {
        let (sweep, rigid) =
            crate::reduce::read_sweep(&args.dir).map_err(|e| reduce_error(e.into()))?;
        let mut op = operating_point(&sweep, rigid.as_ref(), criterion)
            .map_err(|e| input_error(e.to_string()))?;
        crate::refine::infer::fill_refined(&mut op, &sweep.attrs)
            .map_err(|e| reduce_error(e.into()))?;
        store::write_group(&args.dir, OPERATING_POINT_GROUP, &op)
            .map_err(|e| reduce_error(e.into()))?;
        let c = counts(&op);
        eprintln!(
            "flapscape: operating point ({criterion}) of {} designs into group {OPERATING_POINT_GROUP}/: {}; ok {}, maximum on the lowest frequency {}, on the highest {}, symmetry_broken {}, not ok {}",
            c.designs,
            op.vars.keys().cloned().collect::<Vec<_>>().join(", "),
            c.ok,
            c.edge_low,
            c.edge_high,
            c.symmetry_broken,
            c.not_ok
        );
    }
    Ok(())
}
