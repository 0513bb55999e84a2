//! `reproduce`: the paper's analysis regenerated from the model, as
//! figures (PNG + SVG) with their data (CSV/JSON) beside them.
//!
//! * Fig. 2–4: the translational quasi-steady model ([`translational`]).
//! * Fig. 5 and a Fig. 7 analogue: the 2-DOF wing ([`wing3d`]).
//! * The design-space map: a ≥ 10⁶-simulation sweep ([`design_map`]).
//! * Where wings yaw under a symmetric drive, over the hinge map
//!   ([`symmetry`], issue 24).
//! * Whether the anomalous yaw survives docs/model-options.md's options
//!   ([`robustness`], issue 23).

pub mod design_map;
pub mod hinge_map;
pub mod hinge_tiles;
pub mod in_memory;
pub mod robustness;
pub mod symmetry;
pub mod translational;
pub mod wing3d;

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use crate::engine::{Backend, EngineError};
use crate::params::Numerics;
use crate::plot::PlotError;
use crate::reduce::ReduceError;
use crate::sweep::spec::SpecError;
use crate::sweep::SweepError;

/// Files written so far.
pub type Written = Vec<PathBuf>;

/// Failures of `reproduce`.
#[derive(Debug, thiserror::Error)]
pub enum ReproduceError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: io::Error },
    #[error(transparent)]
    Plot(#[from] PlotError),
    #[error(transparent)]
    Engine(#[from] EngineError),
    #[error(transparent)]
    Sweep(#[from] SweepError),
    #[error(transparent)]
    Spec(#[from] SpecError),
    #[error(transparent)]
    Reduce(#[from] ReduceError),
    #[error(transparent)]
    Dataset(#[from] crate::dataset::DatasetError),
    #[error(transparent)]
    OperatingPoint(#[from] crate::operating_point::OperatingPointError),
    #[error("the linear hinge's L/D has no maximum inside {range} (status code {status}); the operating point needs one")]
    NoOperatingPoint { range: String, status: u8 },
}

impl ReproduceError {
    pub fn io(path: &Path, source: io::Error) -> ReproduceError {
        ReproduceError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Write a CSV table (numbers with full precision, NaN as "NaN").
pub fn csv(
    out: &Path,
    name: &str,
    header: &[&str],
    rows: &[Vec<f64>],
) -> Result<PathBuf, ReproduceError> {
    let mut s = header.join(",");
    s.push('\n');
    for r in rows {
        s.push_str(
            &r.iter()
                .map(|v| format!("{v}"))
                .collect::<Vec<_>>()
                .join(","),
        );
        s.push('\n');
    }
    let p = out.join(name);
    fs::write(&p, s).map_err(|e| ReproduceError::io(&p, e))?;
    Ok(p)
}

/// What `reproduce` wrote and found.
#[derive(Debug)]
pub struct Report {
    pub files: Vec<PathBuf>,
    /// The numbers behind the figures (also in `summary.json`).
    pub summary: serde_json::Value,
}

/// What every `--quick` figure says on itself (and its sidecar repeats).
pub const QUICK_STAMP: &str =
    "QUICK, LOW RESOLUTION (reproduce --quick): coarse grids, 64 steps per cycle; not the paper's figures";

/// The stamp of a figure: [`QUICK_STAMP`] for `--quick`, else empty.
pub fn stamp(quick: bool) -> String {
    if quick {
        QUICK_STAMP.to_string()
    } else {
        String::new()
    }
}

/// A line figure's caption, with [`QUICK_STAMP`] as its first line for
/// `--quick`.
pub fn stamped(quick: bool, caption: &[String]) -> Vec<String> {
    let mut out: Vec<String> = quick.then(|| QUICK_STAMP.to_string()).into_iter().collect();
    out.extend(caption.iter().cloned());
    out
}

/// The sidecar that marks a directory of `--quick` figures.
pub const QUICK_SIDECAR: &str = "QUICK-LOW-RESOLUTION.txt";

/// For `--quick`, write [`QUICK_SIDECAR`] naming every file written; for a
/// full run, remove a stale one (its figures are being replaced).
fn write_sidecar(out: &Path, quick: bool, w: &mut Written) -> Result<(), ReproduceError> {
    let p = out.join(QUICK_SIDECAR);
    if !quick {
        return match fs::remove_file(&p) {
            Err(e) if e.kind() != io::ErrorKind::NotFound => Err(ReproduceError::io(&p, e)),
            _ => Ok(()),
        };
    }
    let mut text = format!(
        "{QUICK_STAMP}.\nEvery figure here says so on itself. Run `flapscape reproduce` without --quick for the paper's resolution.\nFiles of this quick run:\n"
    );
    for f in w.iter() {
        if let Some(n) = f.file_name() {
            text.push_str(&format!("  {}\n", n.to_string_lossy()));
        }
    }
    fs::write(&p, text).map_err(|e| ReproduceError::io(&p, e))?;
    w.push(p);
    Ok(())
}

/// Numerics of the 2-DOF figures: MODEL.md's defaults, or coarse for `--quick`.
pub fn numerics(quick: bool) -> Numerics {
    if quick {
        Numerics {
            steps: crate::params::Steps::Fixed(64),
            transient: crate::params::Transient::Fixed(6),
            average: 2,
            ..Numerics::default()
        }
    } else {
        Numerics::default()
    }
}

/// Regenerate every figure into `out`. `progress(done, total)` follows the
/// design-map sweep.
pub fn reproduce(
    out: &Path,
    quick: bool,
    backend: &mut dyn Backend,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Report, ReproduceError> {
    fs::create_dir_all(out).map_err(|e| ReproduceError::io(out, e))?;
    let mut w = Written::new();
    let num = numerics(quick);
    let f2 = translational::fig2(out, quick, &mut w)?;
    let f3 = translational::fig3(out, quick, &mut w)?;
    let f4 = translational::fig4(out, quick, &mut w)?;
    let op = wing3d::find_operating_point(out, quick, &num, backend, &mut w)?;
    let f5 = wing3d::fig5(out, quick, &num, &op, backend, &mut w)?;
    let f7 = wing3d::fig7(out, quick, &num, &op, backend, &mut w)?;
    let dm = design_map::design_map(out, quick, op.freq_hz, backend, progress, &mut w)?;
    let hm = hinge_map::hinge_map(out, quick, backend, progress, &mut w)?;
    let rb = robustness::robustness(out, quick, &num, backend, &mut w)?;
    let summary = serde_json::json!({
        "quick": quick,
        "backend": backend.describe(),
        "numerics": num,
        "fig2": f2, "fig3": f3, "fig4": f4, "fig5": f5, "fig7": f7,
        "design_map": dm,
        "hinge_map": hm,
        "robustness": rb,
    });
    let p = out.join("summary.json");
    fs::write(&p, serde_json::to_vec_pretty(&summary).expect("json"))
        .map_err(|e| ReproduceError::io(&p, e))?;
    w.push(p);
    write_sidecar(out, quick, &mut w)?;
    Ok(Report { files: w, summary })
}
