//! Sweeps: a spec's Cartesian product run chunk by chunk on a [`Backend`],
//! streamed to a directory that survives being killed at any moment.
//!
//! Directory layout while running: `plan.json` (the spec and chunk size),
//! `chunks/sweep-NNNNNNNN.chk` and `chunks/rigid-NNNNNNNN.chk` (one per
//! finished chunk, renamed into place only once complete). When every chunk
//! is done the arrays are assembled (`<field>.npy`, `status.npy`,
//! `rigid_<field>.npy`, …, each renamed into place), then `manifest.json` is
//! written, then the chunks and the plan are removed. A directory with a
//! manifest is a finished sweep.
//!
//! Architecture invariant: results do not depend on the chunk size or on
//! how often the sweep was interrupted; every cell is integrated alone.

pub mod grid;
pub mod identity;
pub mod manifest;
pub mod shard;
pub mod spec;
pub mod store;

use std::fs;
use std::io;
use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use crate::engine::{Backend, BackendChoice, EngineError};
use crate::reference::Precision;
use crate::summary::Summary;
use grid::Grid;
use manifest::{AxisInfo, Counts, FieldInfo, Manifest, Plan, Stage, Timings};
use spec::{Spec, SpecError};
use store::{Chunk, Dtype, NpyWriter};

/// The one place sweeps and `reproduce` pick their backend:
/// [`crate::engine::open_backend`] (`auto` takes a GPU adapter when wgpu
/// finds one; `precision` applies to the CPU path, f64 by default).
pub fn backend_for(
    choice: BackendChoice,
    precision: Precision,
    note: &mut dyn FnMut(&str),
) -> Result<Box<dyn Backend>, EngineError> {
    crate::engine::open_backend_noting(choice, precision, note)
}

/// Default cells per chunk file.
pub const DEFAULT_CHUNK: u64 = 32_768;

/// How to run a sweep.
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// Cells per chunk file (≥ 1). Ignored on resume: the plan's size is kept.
    pub chunk: u64,
    /// Continue an unfinished sweep in the directory instead of refusing it.
    pub resume: bool,
}

/// Failures of a sweep.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error(transparent)]
    Spec(#[from] SpecError),
    #[error("{0} already holds a finished sweep (manifest.json); pick a new directory")]
    Finished(PathBuf),
    #[error(
        "{0} holds an unfinished sweep; pass --resume to continue it, or pick a new directory"
    )]
    Unfinished(PathBuf),
    #[error("{0} is not empty and holds no sweep; pick a new or empty directory")]
    NotEmpty(PathBuf),
    #[error("the spec differs from the one the sweep in {0} was started with; use another directory or remove it")]
    SpecChanged(PathBuf),
    #[error("the sweep in {dir} was started on `{was}` and cannot be resumed on `{now}` (results would mix backends); resume with the same --backend")]
    BackendChanged {
        dir: PathBuf,
        was: String,
        now: String,
    },
    #[error("--chunk must be at least 1")]
    ZeroChunk,
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: io::Error },
    #[error("{path}: {msg}")]
    Corrupt { path: PathBuf, msg: String },
    #[error(transparent)]
    Engine(#[from] EngineError),
}

fn io_at(path: &Path) -> impl FnOnce(io::Error) -> SweepError + '_ {
    move |source| SweepError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// What a sweep directory is right now.
#[derive(Debug, PartialEq, Eq)]
pub enum DirState {
    Missing,
    Empty,
    Unfinished,
    Finished,
    Other,
}

pub fn dir_state(dir: &Path) -> DirState {
    if dir.join("manifest.json").exists() {
        DirState::Finished
    } else if dir.join("plan.json").exists() {
        DirState::Unfinished
    } else {
        match fs::read_dir(dir) {
            Err(_) => DirState::Missing,
            Ok(mut it) => {
                if it.next().is_none() {
                    DirState::Empty
                } else {
                    DirState::Other
                }
            }
        }
    }
}

/// Read a finished sweep's manifest.
pub fn read_manifest(dir: &Path) -> Result<Manifest, SweepError> {
    let path = dir.join("manifest.json");
    let text = fs::read_to_string(&path).map_err(io_at(&path))?;
    serde_json::from_str(&text).map_err(|e| SweepError::Corrupt {
        path,
        msg: e.to_string(),
    })
}

struct StageRun {
    /// File-name prefix: "" for the sweep, "rigid_" for the twins.
    prefix: &'static str,
    /// Chunk-file stem: "sweep" or "rigid".
    stem: &'static str,
    grid: Grid,
}

fn chunk_path(dir: &Path, stem: &str, c: u64) -> PathBuf {
    dir.join("chunks").join(format!("{stem}-{c:08}.chk"))
}

fn now_unix() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// Run `spec` into `dir`. `progress(done, total)` is called with the number
/// of simulations finished (those of earlier runs included) and the total.
///
/// Every cell is validated before the first simulation. On return the
/// directory holds a finished sweep and its manifest.
pub fn run(
    spec: &Spec,
    dir: &Path,
    backend: &mut dyn Backend,
    opts: &Options,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Manifest, SweepError> {
    let started_unix = now_unix();
    let main = Grid::new(spec);
    main.validate_all()?;
    let mut stages = vec![StageRun {
        prefix: "",
        stem: "sweep",
        grid: main.clone(),
    }];
    if spec.authority_ratio {
        let rigid = main.rigid_twin();
        rigid.validate_all()?;
        stages.push(StageRun {
            prefix: "rigid_",
            stem: "rigid",
            grid: rigid,
        });
    }
    let plan_path = dir.join("plan.json");
    let mut plan = Plan {
        version: env!("CARGO_PKG_VERSION").to_string(),
        spec: spec.source.clone(),
        chunk: opts.chunk,
        cells: main.len(),
        rigid_cells: stages.get(1).map_or(0, |s| s.grid.len()),
        backend: backend.describe(),
        arithmetic: backend.arithmetic().to_string(),
    };
    let resumed;
    match dir_state(dir) {
        DirState::Finished if opts.resume => {
            let m = read_manifest(dir)?;
            if m.spec != spec.source {
                return Err(SweepError::SpecChanged(dir.to_path_buf()));
            }
            // A run killed after the manifest was written left these behind.
            let _ = fs::remove_dir_all(dir.join("chunks"));
            let _ = fs::remove_file(&plan_path);
            let n = m.sweep.counts.total + m.rigid.as_ref().map_or(0, |r| r.counts.total);
            progress(n, n);
            return Ok(m);
        }
        DirState::Finished => return Err(SweepError::Finished(dir.to_path_buf())),
        DirState::Other => return Err(SweepError::NotEmpty(dir.to_path_buf())),
        DirState::Unfinished if !opts.resume => {
            return Err(SweepError::Unfinished(dir.to_path_buf()))
        }
        DirState::Unfinished => {
            let text = fs::read_to_string(&plan_path).map_err(io_at(&plan_path))?;
            let old: Plan = serde_json::from_str(&text).map_err(|e| SweepError::Corrupt {
                path: plan_path.clone(),
                msg: e.to_string(),
            })?;
            if old.spec != plan.spec || old.cells != plan.cells {
                return Err(SweepError::SpecChanged(dir.to_path_buf()));
            }
            if !old.arithmetic.is_empty() && old.arithmetic != plan.arithmetic {
                return Err(SweepError::BackendChanged {
                    dir: dir.to_path_buf(),
                    was: format!("{} ({})", old.backend, old.arithmetic),
                    now: format!("{} ({})", plan.backend, plan.arithmetic),
                });
            }
            plan.chunk = old.chunk;
            resumed = true;
        }
        DirState::Missing | DirState::Empty => {
            if opts.chunk == 0 {
                return Err(SweepError::ZeroChunk);
            }
            resumed = false;
        }
    }
    let chunks_dir = dir.join("chunks");
    fs::create_dir_all(&chunks_dir).map_err(io_at(&chunks_dir))?;
    if !resumed {
        let text = serde_json::to_vec_pretty(&plan).expect("plan serialises");
        store::write_atomic(&plan_path, &text).map_err(io_at(&plan_path))?;
    }
    // Temp files are chunks that were being written when a run was killed.
    for entry in fs::read_dir(&chunks_dir).map_err(io_at(&chunks_dir))? {
        let path = entry.map_err(io_at(&chunks_dir))?.path();
        if path.extension().is_some_and(|e| e == "tmp") {
            fs::remove_file(&path).map_err(io_at(&path))?;
        }
    }

    let chunk = plan.chunk;
    let total: u64 = stages.iter().map(|s| s.grid.len()).sum();
    // Count what earlier runs finished.
    let mut done = 0u64;
    let mut todo = Vec::new();
    for s in &stages {
        let n = s.grid.len();
        for c in 0..n.div_ceil(chunk) {
            let count = chunk.min(n - c * chunk);
            if chunk_path(dir, s.stem, c).exists() {
                done += count;
            } else {
                todo.push((s, c, count));
            }
        }
    }
    progress(done, total);

    let t0 = Instant::now();
    let mut simulated = 0u64;
    for (s, c, count) in todo {
        let start = c * chunk;
        let params = s.grid.params_range(start, count);
        let base = done;
        let summaries = backend.run(&params, &spec.numerics, &mut |k| progress(base + k, total))?;
        assert_eq!(
            summaries.len(),
            params.len(),
            "backend returned a wrong count"
        );
        let bytes = Chunk::from_summaries(start, &summaries).encode();
        let path = chunk_path(dir, s.stem, c);
        store::write_atomic(&path, &bytes).map_err(io_at(&path))?;
        done += count;
        simulated += count;
        progress(done, total);
    }
    let compute_s = t0.elapsed().as_secs_f64();

    let mut built = Vec::new();
    for s in &stages {
        built.push(assemble(dir, s, chunk)?);
    }
    let mut built = built.into_iter();
    let manifest = Manifest {
        program: "flapscape".to_string(),
        version: env!("CARGO_PKG_VERSION").to_string(),
        spec: spec.source.clone(),
        order: "C".to_string(),
        numerics: spec.numerics,
        backend: backend.describe(),
        chunk,
        sweep: built.next().expect("main stage"),
        rigid: built.next(),
        timings: Timings {
            started_unix,
            finished_unix: now_unix(),
            compute_s,
            simulated,
            simulations_per_s: if compute_s > 0.0 {
                simulated as f64 / compute_s
            } else {
                0.0
            },
            resumed,
        },
    };
    let mpath = dir.join("manifest.json");
    let text = serde_json::to_vec_pretty(&manifest).expect("manifest serialises");
    store::write_atomic(&mpath, &text).map_err(io_at(&mpath))?;
    fs::remove_dir_all(&chunks_dir).map_err(io_at(&chunks_dir))?;
    fs::remove_file(&plan_path).map_err(io_at(&plan_path))?;
    Ok(manifest)
}

/// Concatenate one stage's chunks into its arrays.
fn assemble(dir: &Path, s: &StageRun, chunk: u64) -> Result<Stage, SweepError> {
    let shape = s.grid.shape();
    let mut fields: Vec<FieldInfo> = Summary::FIELDS
        .iter()
        .map(|f| FieldInfo {
            name: format!("{}{}", s.prefix, f.name),
            unit: f.unit.to_string(),
            file: format!("{}{}.npy", s.prefix, f.name),
            dtype: Dtype::F8.descr().to_string(),
        })
        .collect();
    fields.push(FieldInfo {
        name: format!("{}status", s.prefix),
        unit: "0=ok,1=not_periodic,2=diverged".to_string(),
        file: format!("{}status.npy", s.prefix),
        dtype: Dtype::U1.descr().to_string(),
    });
    let mut writers = Vec::new();
    for (k, f) in fields.iter().enumerate() {
        let path = dir.join(&f.file);
        let dtype = if k < Summary::FIELDS.len() {
            Dtype::F8
        } else {
            Dtype::U1
        };
        writers.push(NpyWriter::create(&path, dtype, &shape).map_err(io_at(&path))?);
    }
    let mut counts = Counts::default();
    let n = s.grid.len();
    for c in 0..n.div_ceil(chunk) {
        let path = chunk_path(dir, s.stem, c);
        let bytes = fs::read(&path).map_err(io_at(&path))?;
        let data = Chunk::decode(&bytes)
            .filter(|d| d.start == c * chunk && d.len() as u64 == chunk.min(n - c * chunk))
            .ok_or_else(|| SweepError::Corrupt {
                path: path.clone(),
                msg: "not a chunk of this sweep".to_string(),
            })?;
        for (w, f) in writers.iter_mut().zip(&data.fields) {
            w.write_f64(f).map_err(io_at(dir))?;
        }
        writers
            .last_mut()
            .expect("status writer")
            .write_u8(&data.status)
            .map_err(io_at(dir))?;
        counts.add(&data.status);
    }
    for w in writers {
        w.finish().map_err(io_at(dir))?;
    }
    Ok(Stage {
        axes: AxisInfo::of_grid(&s.grid),
        shape,
        fields,
        counts,
    })
}
