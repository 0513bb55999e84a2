//! Sweeps: a spec's Cartesian product run chunk by chunk on a [`Backend`]
//! into a Zarr v3 store ([`crate::store`]) that survives being killed at
//! any moment and that several processes (shards) may fill at once.
//!
//! Directory layout: DIR is a Zarr group holding one array per summary
//! field, `status` and one coordinate array per axis; `rigid/` holds the
//! rigid twins (`authority_ratio: true`). Bookkeeping lives in
//! `DIR/.flapscape/` (an empty Zarr group, so Zarr readers do not warn):
//! `identity.json` (the sweep's [`Identity`], created
//! exclusively: the first writer decides what the store holds) and
//! `done/<stage>-<chunk>.json`, one receipt per finished chunk naming the
//! SHA-256 of each of its chunk files. A run (not a shard) finishes the
//! store: it computes every chunk without a receipt, checks every chunk
//! file against its receipt (recomputing any that differ), counts the
//! statuses, then writes the group attributes with `flapscape_finished:
//! true`, last.
//!
//! Architecture invariant: the arrays do not depend on how many processes
//! computed them, in which order, or how often they were interrupted; every
//! cell is integrated alone and every chunk is encoded the same way.

pub mod grid;
pub mod identity;
pub mod memory;
pub mod shard;
pub mod spec;

use std::fs;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use serde_json::{json, Map, Value};
use zarrs::array::Array;

use crate::dataset::{Coord, Dim, STATUS_NOT_RUN};
use crate::engine::{Backend, BackendChoice, EngineError};
use crate::reference::Precision;
use crate::store::{self, fs as sfs, ChunkLayout, DirStore, Elem, StoreError};
use crate::summary::{Status, Summary};
use grid::Grid;
pub use identity::Identity;
pub use shard::{Shard, ShardError};
use spec::{Axis, AxisValues, Spec, SpecError};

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

/// Default simulations per chunk.
pub const DEFAULT_CHUNK: u64 = 32_768;

/// The bookkeeping directory inside a store.
pub const META_DIR: &str = ".flapscape";
/// `DIR/.flapscape/identity.json`.
pub const IDENTITY_FILE: &str = "identity.json";
/// `DIR/.flapscape/done/`: one receipt per finished chunk.
pub const DONE_DIR: &str = "done";

/// How to run a sweep.
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// At most this many cells per chunk (≥ 1), for a new store; a store
    /// that exists keeps the size it was created with.
    pub chunk: u64,
    /// Continue (or finish) the sweep in the directory instead of refusing it.
    pub resume: bool,
    /// Compute only this shard's chunks and leave finishing to a later
    /// `--resume` run.
    pub shard: Option<Shard>,
}

/// Failures of a sweep.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error(transparent)]
    Spec(#[from] SpecError),
    #[error("{0} already holds a finished sweep; pick a new directory (or pass --resume to check it against this spec)")]
    Finished(PathBuf),
    #[error("{0} holds an unfinished sweep (another run may still be writing it); pass --resume to continue it, --shard I/N to join it, or pick a new directory")]
    Unfinished(PathBuf),
    #[error("{0} is not empty and holds no flapscape sweep; pick a new or empty directory")]
    NotEmpty(PathBuf),
    #[error("{dir} holds a different sweep: {diff}. Use another directory for this spec")]
    IdentityMismatch { dir: PathBuf, diff: String },
    #[error("--chunk must be at least 1")]
    ZeroChunk,
    #[error(transparent)]
    Shard(#[from] ShardError),
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: io::Error },
    #[error("{path}: {msg}")]
    Corrupt { path: PathBuf, msg: String },
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(transparent)]
    Engine(#[from] EngineError),
}

fn io_at(path: &Path) -> impl FnOnce(io::Error) -> SweepError + '_ {
    move |source| SweepError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// How many cells ended in each status.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counts {
    pub total: u64,
    pub ok: u64,
    pub not_periodic: u64,
    pub diverged: u64,
    /// Cells no run has written (0 in a finished store).
    pub not_run: u64,
}

impl Counts {
    pub fn add(&mut self, status: &[u8]) {
        for &s in status {
            self.total += 1;
            match Status::from_code(s as u32) {
                Some(Status::Ok) => self.ok += 1,
                Some(Status::NotPeriodic) => self.not_periodic += 1,
                Some(Status::Diverged) => self.diverged += 1,
                None => self.not_run += 1,
            }
        }
    }
}

/// One stage's shape and statuses.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StageReport {
    /// Zarr group: `""` (the sweep) or `"rigid"`.
    pub group: String,
    pub shape: Vec<usize>,
    /// Zero for a shard run (it does not read the other shards' chunks).
    pub counts: Counts,
}

/// Wall-clock timings of one run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    /// Seconds since the Unix epoch when this run started / finished.
    pub started_unix: f64,
    pub finished_unix: f64,
    /// Seconds spent integrating in this run.
    pub compute_s: f64,
    /// Simulations integrated in this run.
    pub simulated: u64,
    /// simulated / compute_s.
    pub simulations_per_s: f64,
    /// True when earlier runs or shards had computed chunks.
    pub resumed: bool,
}

/// What a run did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// The sweep's identity hash.
    pub identity: String,
    /// This run's backend.
    pub backend: String,
    /// Cells per chunk of the store.
    pub chunk: u64,
    pub shard: Option<String>,
    /// True when the store is finished (false after a shard run).
    pub finished: bool,
    pub sweep: StageReport,
    pub rigid: Option<StageReport>,
    /// Chunks of the sweep and the rigid twins together.
    pub chunks_total: u64,
    /// Chunks that had receipts when this run started.
    pub chunks_before: u64,
    /// Chunks this run computed (its shard's, or all that were missing).
    pub chunks_computed: u64,
    /// Chunk files found damaged, truncated or foreign at finalisation and
    /// recomputed.
    pub recomputed: Vec<String>,
    pub timings: Timings,
}

/// One set of arrays sharing axes: the sweep, or its rigid twins.
struct Stage {
    /// Receipt prefix: "sweep" or "rigid".
    name: &'static str,
    /// Zarr group: "" or "rigid".
    group: &'static str,
    grid: Grid,
    layout: ChunkLayout,
    /// Number of the stage's first work unit.
    first_unit: u64,
}

impl Stage {
    fn node(&self) -> String {
        format!("/{}", self.group)
    }

    fn array_node(&self, name: &str) -> String {
        if self.group.is_empty() {
            format!("/{name}")
        } else {
            format!("/{}/{name}", self.group)
        }
    }
}

/// A finished chunk: what was written and its files' SHA-256.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Receipt {
    identity: String,
    stage: String,
    chunk: u64,
    start: u64,
    count: u64,
    /// Array name → SHA-256 (hex) of its chunk file.
    files: IndexMap<String, String>,
    compute_s: f64,
    backend: String,
}

/// `identity.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct IdentityFile {
    identity: String,
    chunk_cells: u64,
    document: Value,
}

fn now_unix() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// UDUNITS spelling of the summary fields' ASCII units ("uN*m" → "uN m");
/// axes take theirs from the parameter table.
pub fn udunits(unit: &str) -> String {
    match unit {
        "deg" => "degree".into(),
        "uN*m/rad" => "uN m rad-1".into(),
        "uN*m" => "uN m".into(),
        "mm^2" => "mm2".into(),
        "mg*mm^2" => "mg mm2".into(),
        u => u.to_string(),
    }
}

/// In words, for a summary field.
pub fn field_long_name(name: &str) -> &'static str {
    match name {
        "lift" => "mean lift of one wing",
        "drag_abs" => "mean absolute drag of one wing",
        "lift_to_drag" => "lift over absolute drag",
        "yaw" => "mean yaw torque of the wing pair",
        "phi_pp" => "peak-to-peak stroke angle",
        "phi_mean" => "mean stroke angle",
        "psi_max" => "largest absolute pitch angle",
        "psi_abs_mean" => "mean absolute pitch angle",
        "power" => "mean actuator power of one wing",
        "power_aero" => "mean aerodynamic and damping power of one wing",
        "periodicity" => "relative change between the last two cycles",
        _ => "summary field",
    }
}

/// The dataset dimension of a spec axis.
pub fn axis_dim(a: &Axis) -> Dim {
    Dim {
        name: a.key.clone(),
        units: a.unit().to_string(),
        long_name: a.def().map_or("hinge model", |d| d.doc).to_string(),
        spacing: a.spacing,
        coord: match &a.values {
            AxisValues::Number(v) => Coord::Number(v.clone()),
            AxisValues::Hinge(v) => Coord::Label(v.iter().map(|h| h.name().to_string()).collect()),
        },
    }
}

/// Array names of a stage: the summary fields, then `status`.
fn array_names() -> Vec<&'static str> {
    Summary::FIELDS
        .iter()
        .map(|f| f.name)
        .chain([store::STATUS])
        .collect()
}

/// The arrays of a stage (built, not written).
fn stage_arrays(
    st: &Stage,
    zs: &Arc<DirStore>,
    dir: &Path,
) -> Result<Vec<Array<DirStore>>, SweepError> {
    let dims: Vec<&str> = st.grid.axes.iter().map(|a| a.key.as_str()).collect();
    let mut out = Vec::new();
    for f in &Summary::FIELDS {
        out.push(store::build_array(
            zs,
            dir,
            &st.array_node(f.name),
            Elem::F64,
            &st.layout,
            &dims,
            store::var_attrs(&udunits(f.unit), field_long_name(f.name)),
        )?);
    }
    out.push(store::build_array(
        zs,
        dir,
        &st.array_node(store::STATUS),
        Elem::U8,
        &st.layout,
        &dims,
        store::status_attrs("simulation status"),
    )?);
    Ok(out)
}

fn group_meta_bytes(attrs: Map<String, Value>) -> Vec<u8> {
    serde_json::to_vec_pretty(&json!({
        "zarr_format": 3,
        "node_type": "group",
        "attributes": attrs,
    }))
    .expect("json serialises")
}

/// A store opened for computing.
struct Open {
    zs: Arc<DirStore>,
    chunk: u64,
    /// True when the identity existed before (another run made the store).
    joined: bool,
    finished: bool,
}

/// Create the store in `dir` for `ident`, or join the one there.
fn open_store(dir: &Path, ident: &Identity, chunk: u64) -> Result<Open, SweepError> {
    let meta_dir = dir.join(META_DIR);
    let id_path = meta_dir.join(IDENTITY_FILE);
    fs::create_dir_all(&meta_dir).map_err(io_at(&meta_dir))?;
    // The bookkeeping directory is an (empty) Zarr group, so Zarr readers
    // listing the store see a node, not a stray object.
    let gmeta = meta_dir.join("zarr.json");
    if !gmeta.exists() {
        let mut a = Map::new();
        a.insert(
            "description".into(),
            json!("flapscape bookkeeping: the sweep's identity and one receipt per finished chunk (no data)"),
        );
        sfs::create_exclusive(&gmeta, &group_meta_bytes(a)).map_err(io_at(&gmeta))?;
    }
    let mut joined = true;
    let stored: IdentityFile = loop {
        match fs::read(&id_path) {
            Ok(bytes) => {
                break serde_json::from_slice(&bytes).map_err(|e| SweepError::Corrupt {
                    path: id_path.clone(),
                    msg: e.to_string(),
                })?
            }
            Err(e) if e.kind() == io::ErrorKind::NotFound => {}
            Err(e) => return Err(io_at(&id_path)(e)),
        }
        // No identity yet: the directory must hold nothing but our own
        // bookkeeping (a run killed before it claimed the store).
        for entry in fs::read_dir(dir).map_err(io_at(dir))? {
            let entry = entry.map_err(io_at(dir))?;
            if entry.file_name() != META_DIR {
                return Err(SweepError::NotEmpty(dir.to_path_buf()));
            }
        }
        let mine = IdentityFile {
            identity: ident.hash.clone(),
            chunk_cells: chunk,
            document: ident.doc.clone(),
        };
        let bytes = serde_json::to_vec_pretty(&mine).expect("json serialises");
        if sfs::create_exclusive(&id_path, &bytes).map_err(io_at(&id_path))? {
            joined = false;
            break mine;
        }
    };
    if stored.identity != ident.hash {
        let was = Identity::from_doc(stored.document.clone());
        return Err(SweepError::IdentityMismatch {
            dir: dir.to_path_buf(),
            diff: was.difference(ident),
        });
    }
    let done = meta_dir.join(DONE_DIR);
    fs::create_dir_all(&done).map_err(io_at(&done))?;
    let finished = store::read_meta(dir, "/")?.and_then(|m| {
        m.get("attributes")
            .and_then(|a| a.get(store::ATTR_FINISHED))
            .cloned()
    }) == Some(Value::Bool(true));
    Ok(Open {
        zs: DirStore::unsynced(dir),
        chunk: stored.chunk_cells,
        joined,
        finished,
    })
}

/// Group attributes of an unfinished stage.
fn base_attrs(spec: &Spec, ident: &Identity, chunk: u64, rigid: bool) -> Map<String, Value> {
    let mut a = Map::new();
    a.insert(store::ATTR_FORMAT.into(), json!(store::FORMAT));
    a.insert(store::ATTR_FINISHED.into(), json!(false));
    a.insert(
        store::ATTR_VARIABLES.into(),
        json!(Summary::FIELDS.iter().map(|f| f.name).collect::<Vec<_>>()),
    );
    a.insert(
        "title".into(),
        json!(if rigid {
            "flapscape sweep: rigid twins (rigid hinge, the axes a rigid wing depends on)"
        } else {
            "flapscape sweep"
        }),
    );
    a.insert("program".into(), json!("flapscape"));
    a.insert("program_version".into(), json!(env!("CARGO_PKG_VERSION")));
    a.insert("identity".into(), json!(ident.hash));
    a.insert("arithmetic".into(), ident.doc["arithmetic"].clone());
    a.insert("chunk_cells".into(), json!(chunk));
    a.insert(
        "spec".into(),
        Value::Object(spec.source.clone().into_iter().collect()),
    );
    a
}

/// Group attributes of a finished stage: `base` ([`base_attrs`]) with the
/// run's backends, timings and status counts, and `flapscape_finished: true`.
fn finished_attrs(
    mut a: Map<String, Value>,
    backend: &str,
    backends: &[String],
    timings: &Timings,
    compute_all: f64,
    counts: Counts,
) -> Map<String, Value> {
    a.insert("backend".into(), json!(backend));
    a.insert("backends".into(), json!(backends));
    a.insert(
        "timings".into(),
        json!({
            "started_unix": timings.started_unix,
            "finished_unix": timings.finished_unix,
            "compute_s": timings.compute_s,
            "simulated": timings.simulated,
            "simulations_per_s": timings.simulations_per_s,
            "compute_s_all_runs": compute_all,
            "resumed": timings.resumed,
        }),
    );
    a.insert(
        "status_counts".into(),
        serde_json::to_value(counts).expect("json"),
    );
    a.insert(store::ATTR_FINISHED.into(), json!(true));
    a
}

/// Write whatever metadata is missing (idempotent: every process with the
/// same identity writes the same bytes; group metadata only if absent, so
/// a finished marker is never undone).
fn ensure_metadata(
    spec: &Spec,
    ident: &Identity,
    dir: &Path,
    open: &Open,
    stages: &[Stage],
) -> Result<(), SweepError> {
    for st in stages {
        let p = store::meta_path(dir, &st.node());
        if !p.exists() {
            let bytes = group_meta_bytes(base_attrs(spec, ident, open.chunk, st.group == "rigid"));
            sfs::create_exclusive(&p, &bytes).map_err(io_at(&p))?;
        }
        let dims: Vec<Dim> = st.grid.axes.iter().map(axis_dim).collect();
        store::write_coords(&open.zs, dir, &st.node(), &dims)?;
        for (a, name) in stage_arrays(st, &open.zs, dir)?.iter().zip(array_names()) {
            let node = st.array_node(name);
            if !store::meta_path(dir, &node).exists() {
                store::store_array_meta(a, dir, &node)?;
            }
        }
    }
    Ok(())
}

fn receipt_path(dir: &Path, st: &Stage, c: u64) -> PathBuf {
    dir.join(META_DIR)
        .join(DONE_DIR)
        .join(format!("{}-{c:010}.json", st.name))
}

fn read_receipt(dir: &Path, st: &Stage, c: u64, ident: &Identity) -> Option<Receipt> {
    let bytes = fs::read(receipt_path(dir, st, c)).ok()?;
    let r: Receipt = serde_json::from_slice(&bytes).ok()?;
    (r.identity == ident.hash && r.stage == st.name && r.chunk == c).then_some(r)
}

/// Integrate chunk `c` of `st` and write its chunk files and receipt.
#[allow(clippy::too_many_arguments)]
fn compute_unit(
    spec: &Spec,
    ident: &Identity,
    dir: &Path,
    zs: &Arc<DirStore>,
    st: &Stage,
    arrays: &[Array<DirStore>],
    c: u64,
    backend: &mut dyn Backend,
    progress: &mut dyn FnMut(u64),
) -> Result<f64, SweepError> {
    let (start, count) = st.layout.cells(c);
    let params = st.grid.params_range(start, count);
    let t0 = Instant::now();
    let summaries = backend.run(&params, &spec.numerics, progress)?;
    let compute_s = t0.elapsed().as_secs_f64();
    assert_eq!(
        summaries.len(),
        params.len(),
        "backend returned a wrong count"
    );
    let idx = st.layout.indices(c);
    let full = st.layout.chunk_cells() as usize;
    let zerr = |node: String| {
        move |e: zarrs::array::ArrayError| {
            SweepError::Store(StoreError::Zarr {
                path: dir.join(node.trim_start_matches('/')),
                source: Box::new(e),
            })
        }
    };
    let mut files = IndexMap::new();
    for ((a, f), name) in arrays.iter().zip(&Summary::FIELDS).zip(array_names()) {
        let mut v: Vec<f64> = summaries.iter().map(|s| (f.get)(s)).collect();
        v.resize(full, f64::NAN);
        a.store_chunk(&idx, v.as_slice())
            .map_err(zerr(st.array_node(name)))?;
    }
    let mut status: Vec<u8> = summaries.iter().map(|s| s.status as u8).collect();
    status.resize(full, STATUS_NOT_RUN);
    let sa = arrays.last().expect("status array");
    sa.store_chunk(&idx, status.as_slice())
        .map_err(zerr(st.array_node(store::STATUS)))?;
    for (a, name) in arrays.iter().zip(array_names()) {
        let p = zs.path(&a.chunk_key(&idx));
        let bytes = fs::read(&p).map_err(io_at(&p))?;
        files.insert(name.to_string(), identity::sha256_hex(&bytes));
    }
    let r = Receipt {
        identity: ident.hash.clone(),
        stage: st.name.to_string(),
        chunk: c,
        start,
        count,
        files,
        compute_s,
        backend: backend.describe(),
    };
    // Not fsynced: a receipt that outlives its chunk files after a power
    // loss is caught by the check against the files before finishing.
    let p = receipt_path(dir, st, c);
    sfs::write_whole_unsynced(&p, &serde_json::to_vec_pretty(&r).expect("json"))
        .map_err(io_at(&p))?;
    Ok(compute_s)
}

/// Check chunk `c` of `st` against its receipt: Err(reason) names what is wrong.
fn verify_unit(
    dir: &Path,
    zs: &Arc<DirStore>,
    st: &Stage,
    arrays: &[Array<DirStore>],
    c: u64,
    ident: &Identity,
) -> Result<Receipt, String> {
    let r = read_receipt(dir, st, c, ident)
        .ok_or_else(|| format!("chunk {c} of {} has no valid receipt", st.name))?;
    let idx = st.layout.indices(c);
    for (a, name) in arrays.iter().zip(array_names()) {
        let key = a.chunk_key(&idx);
        let p = zs.path(&key);
        let shown = p.strip_prefix(dir).unwrap_or(&p).display().to_string();
        let bytes = fs::read(&p).map_err(|_| format!("{shown} is missing"))?;
        if r.files.get(name).map(String::as_str) != Some(&identity::sha256_hex(&bytes)) {
            return Err(format!(
                "{shown} is damaged, truncated or from another sweep (checksum differs from its receipt)"
            ));
        }
    }
    Ok(r)
}

/// Remove the temporary files killed writers left (a finished store holds none).
fn remove_tmp_files(dir: &Path) -> Result<(), SweepError> {
    for entry in fs::read_dir(dir).map_err(io_at(dir))? {
        let p = entry.map_err(io_at(dir))?.path();
        if p.is_dir() {
            remove_tmp_files(&p)?;
        } else if sfs::is_tmp(&p) {
            fs::remove_file(&p).map_err(io_at(&p))?;
        }
    }
    Ok(())
}

/// The sweep's grid and, with `authority_ratio`, its rigid twins', every
/// cell validated; refuses a zero chunk size.
fn grids(spec: &Spec, chunk: u64) -> Result<(Grid, Option<Grid>), SweepError> {
    if chunk == 0 {
        return Err(SweepError::ZeroChunk);
    }
    let main = Grid::new(spec);
    main.validate_all()?;
    let rigid = if spec.authority_ratio {
        let r = main.rigid_twin();
        r.validate_all()?;
        Some(r)
    } else {
        None
    };
    Ok((main, rigid))
}

/// Run `spec` into `dir`. `progress(done, total)` is called with the number
/// of simulations finished (those of earlier runs included) and the total.
///
/// Every cell is validated before the first simulation. Without a shard,
/// on return the directory holds a finished store.
pub fn run(
    spec: &Spec,
    dir: &Path,
    backend: &mut dyn Backend,
    opts: &Options,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Report, SweepError> {
    let started_unix = now_unix();
    let (main, rigid) = grids(spec, opts.chunk)?;
    let ident = Identity::of(spec, backend.arithmetic());
    fs::create_dir_all(dir).map_err(io_at(dir))?;
    let open = open_store(dir, &ident, opts.chunk)?;
    if open.joined && !opts.resume && opts.shard.is_none() {
        return Err(if open.finished {
            SweepError::Finished(dir.to_path_buf())
        } else {
            SweepError::Unfinished(dir.to_path_buf())
        });
    }
    let chunk = open.chunk;
    let mut stages = Vec::new();
    let mut first_unit = 0u64;
    for (name, group, grid) in
        std::iter::once(("sweep", "", main)).chain(rigid.map(|g| ("rigid", "rigid", g)))
    {
        let shape: Vec<u64> = grid.shape().iter().map(|&n| n as u64).collect();
        let layout = ChunkLayout::new(&shape, chunk);
        let n = layout.count();
        stages.push(Stage {
            name,
            group,
            grid,
            layout,
            first_unit,
        });
        first_unit += n;
    }
    let chunks_total = first_unit;
    let total: u64 = stages.iter().map(|s| s.grid.len()).sum();
    let stage_report = |st: &Stage, counts: Counts| StageReport {
        group: st.group.to_string(),
        shape: st.grid.shape(),
        counts,
    };
    if open.finished {
        let mut reports = Vec::new();
        for st in &stages {
            let attrs = store::read_meta(dir, &st.node())?
                .and_then(|m| m.get("attributes").cloned())
                .unwrap_or(Value::Null);
            let counts = serde_json::from_value(attrs["status_counts"].clone()).unwrap_or_default();
            reports.push(stage_report(st, counts));
        }
        progress(total, total);
        let mut it = reports.into_iter();
        return Ok(Report {
            identity: ident.hash,
            backend: backend.describe(),
            chunk,
            shard: opts.shard.map(|s| s.to_string()),
            finished: true,
            sweep: it.next().expect("sweep stage"),
            rigid: it.next(),
            chunks_total,
            chunks_before: chunks_total,
            chunks_computed: 0,
            recomputed: Vec::new(),
            timings: Timings {
                started_unix,
                finished_unix: now_unix(),
                resumed: true,
                ..Timings::default()
            },
        });
    }
    ensure_metadata(spec, &ident, dir, &open, &stages)?;
    let arrays: Vec<Vec<Array<DirStore>>> = stages
        .iter()
        .map(|st| stage_arrays(st, &open.zs, dir))
        .collect::<Result<_, _>>()?;

    // What earlier runs and other shards finished.
    let mut done = 0u64;
    let mut chunks_before = 0u64;
    let mut todo = Vec::new();
    for (k, st) in stages.iter().enumerate() {
        for c in 0..st.layout.count() {
            let unit = st.first_unit + c;
            if read_receipt(dir, st, c, &ident).is_some() {
                done += st.layout.cells(c).1;
                chunks_before += 1;
            } else if opts.shard.is_none_or(|s| s.owns(unit)) {
                todo.push((k, c));
            }
        }
    }
    progress(done, total);
    let mut compute_s = 0.0;
    let mut simulated = 0u64;
    let mut chunks_computed = 0u64;
    for &(k, c) in &todo {
        let (st, arr) = (&stages[k], &arrays[k]);
        let count = st.layout.cells(c).1;
        let base = done;
        compute_s += compute_unit(spec, &ident, dir, &open.zs, st, arr, c, backend, &mut |j| {
            progress(base + j, total)
        })?;
        done += count;
        simulated += count;
        chunks_computed += 1;
        progress(done, total);
    }

    let mut timings = Timings {
        started_unix,
        finished_unix: 0.0,
        compute_s,
        simulated,
        simulations_per_s: 0.0,
        resumed: chunks_before > 0,
    };
    let per_s = |t: &Timings| {
        if t.compute_s > 0.0 {
            t.simulated as f64 / t.compute_s
        } else {
            0.0
        }
    };
    if opts.shard.is_some() {
        timings.finished_unix = now_unix();
        timings.simulations_per_s = per_s(&timings);
        let mut it = stages.iter().map(|st| stage_report(st, Counts::default()));
        return Ok(Report {
            identity: ident.hash,
            backend: backend.describe(),
            chunk,
            shard: opts.shard.map(|s| s.to_string()),
            finished: false,
            sweep: it.next().expect("sweep stage"),
            rigid: it.next(),
            chunks_total,
            chunks_before,
            chunks_computed,
            recomputed: Vec::new(),
            timings,
        });
    }

    // Finalise: every chunk file must match its receipt.
    let mut recomputed = Vec::new();
    let mut receipts: Vec<Receipt>;
    let mut pass = 0;
    loop {
        receipts = Vec::new();
        let mut bad = Vec::new();
        for (k, st) in stages.iter().enumerate() {
            for c in 0..st.layout.count() {
                match verify_unit(dir, &open.zs, st, &arrays[k], c, &ident) {
                    Ok(r) => receipts.push(r),
                    Err(why) => bad.push((k, c, why)),
                }
            }
        }
        if bad.is_empty() {
            break;
        }
        pass += 1;
        if pass > 2 {
            let (_, _, why) = &bad[0];
            return Err(SweepError::Corrupt {
                path: dir.to_path_buf(),
                msg: format!(
                    "{} chunk(s) still differ from their receipts after recomputing twice (first: {why}); is another process writing this store?",
                    bad.len()
                ),
            });
        }
        for (k, c, why) in bad {
            let (st, arr) = (&stages[k], &arrays[k]);
            let count = st.layout.cells(c).1;
            recomputed.push(why);
            compute_s += compute_unit(
                spec,
                &ident,
                dir,
                &open.zs,
                st,
                arr,
                c,
                backend,
                &mut |_| {},
            )?;
            simulated += count;
        }
    }
    progress(total, total);
    remove_tmp_files(dir)?;
    // Everything the finished marker vouches for reaches the disk first.
    sfs::sync_tree(dir).map_err(io_at(dir))?;
    let mut reports = Vec::new();
    for (k, st) in stages.iter().enumerate() {
        let node = st.array_node(store::STATUS);
        let status = store::read_u8(arrays[k].last().expect("status"), dir, &node)?;
        let mut counts = Counts::default();
        counts.add(status.as_slice().expect("standard layout"));
        if counts.not_run > 0 {
            return Err(SweepError::Corrupt {
                path: dir.join(node.trim_start_matches('/')),
                msg: format!("{} cells were never written", counts.not_run),
            });
        }
        reports.push(stage_report(st, counts));
    }
    timings.compute_s = compute_s;
    timings.simulated = simulated;
    timings.simulations_per_s = per_s(&timings);
    timings.finished_unix = now_unix();
    let mut backends: Vec<String> = receipts.iter().map(|r| r.backend.clone()).collect();
    backends.sort();
    backends.dedup();
    let compute_all: f64 = receipts.iter().map(|r| r.compute_s).sum();
    // The rigid group first, the root (the sweep's finished marker) last.
    for (st, rep) in stages.iter().zip(&reports).rev() {
        let a = finished_attrs(
            base_attrs(spec, &ident, chunk, st.group == "rigid"),
            &backend.describe(),
            &backends,
            &timings,
            compute_all,
            rep.counts,
        );
        let p = store::meta_path(dir, &st.node());
        sfs::write_whole(&p, &group_meta_bytes(a)).map_err(io_at(&p))?;
    }
    let mut it = reports.into_iter();
    Ok(Report {
        identity: ident.hash,
        backend: backend.describe(),
        chunk,
        shard: None,
        finished: true,
        sweep: it.next().expect("sweep stage"),
        rigid: it.next(),
        chunks_total,
        chunks_before,
        chunks_computed,
        recomputed,
        timings,
    })
}
