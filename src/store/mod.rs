//! The results store: a directory that is a Zarr v3 hierarchy, the only
//! place that knows the on-disk format. Everything else takes and gives
//! [`Dataset`]s.
//!
//! Layout of one group (the sweep at the root, `rigid/`, `reduced/`,
//! `reduced/operating_point/`):
//!
//! * one array per variable, `dimension_names` = the dataset's dimensions
//!   in order, attributes `units` (UDUNITS), `long_name` (a few words, what
//!   a colourbar says) and `description` (the sentence): `float64` with
//!   fill value NaN; a sweep computed in f32 (GPU, f32, SIMD lanes) stores
//!   its summary fields as `float32` (the lanes' values exactly) through
//!   the standard `gzip` codec (level [`GZIP_LEVEL`]), which zarr-python
//!   and xarray read without extras; a coded variable (`edge`) as `int8`
//!   with CF `flag_values` / `flag_meanings` (fill −128);
//! * one 1-D coordinate array per dimension, named like it: `float64` values
//!   in user units with `units`, `long_name`, `spacing`; a label dimension
//!   (the hinge) is a `uint8` code 0…n−1 with CF `flag_values` /
//!   `flag_meanings` (xarray reads it as integers: `sel(hinge=1)`);
//! * `status`: `uint8`, fill value 255 ([`STATUS_NOT_RUN`]), `flag_values`
//!   `[0, 1, 2, 3, 4, 5, 255]`, `flag_meanings` `"ok not_periodic diverged
//!   edge symmetry_broken inferred not_run"` ([`STATUS_FLAGS`]: every code
//!   any group uses; 3: an operating point on the scan's edge, 4: a
//!   symmetry-broken reduced cell, 5: a refined sweep's reduced cell filled
//!   by interpolation);
//! * group attributes: the dataset's own attributes plus
//!   `flapscape_format` (1), `flapscape_variables` (variable order) and
//!   `flapscape_finished` (written `true` last, atomically: a group without
//!   it is not read).
//!
//! Every chunk passes the `crc32c` codec, so a flipped bit fails to read.
//! Every file appears whole (see [`fs`]).

pub mod arrays;
pub mod chunks;
pub mod export;
pub mod fs;
pub mod manifest;
pub mod records;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use ndarray::{ArrayD, IxDyn};
use serde_json::{json, Map, Value};
use zarrs::array::codec::{Crc32cCodec, GzipCodec};
use zarrs::array::CodecOptions;
use zarrs::array::{data_type, Array, ArrayBuilder, ArrayMetadataOptions};
use zarrs::group::GroupBuilder;

use crate::dataset::{Coord, Dataset, Dim, Spacing, Variable, STATUS_NOT_RUN};
pub use arrays::ChunkedGroup;
pub use chunks::ChunkLayout;
pub use fs::DirStore;
pub use manifest::{FileSum, Manifest};
pub use records::{consolidate, ensure_meta_group, META_DIR, META_GROUP};

/// Version of this layout, in every group's `flapscape_format`.
pub const FORMAT: u64 = 1;
pub const ATTR_FORMAT: &str = "flapscape_format";
pub const ATTR_FINISHED: &str = "flapscape_finished";
pub const ATTR_VARIABLES: &str = "flapscape_variables";
/// Name of the status array in every group.
pub const STATUS: &str = "status";
/// Status codes and names, as in the status array's attributes.
pub const STATUS_FLAGS: [(u8, &str); 7] = [
    (0, "ok"),
    (1, "not_periodic"),
    (2, "diverged"),
    (crate::operating_point::STATUS_EDGE, "edge"),
    (crate::status_counts::SYMMETRY_BROKEN, "symmetry_broken"),
    (crate::dataset::STATUS_INFERRED, "inferred"),
    (STATUS_NOT_RUN, "not_run"),
];
/// The gzip level of `float32` arrays: level 1 compresses the sweep's
/// arrays nearly as well as 6 at a fraction of the time (BENCHMARKS.md).
pub const GZIP_LEVEL: u32 = 1;
/// Fill value of an `int8` coded variable (a NaN in the dataset).
pub const CODE_FILL: i8 = i8::MIN;

/// The element type a sweep's summary arrays are stored in: `float32` for
/// arithmetic in f32 (`gpu_f32`, `cpu_f32`, the SIMD lanes' `cpu_f32x8*`),
/// whose values every f32 holds exactly, else `float64`.
pub fn summary_elem(arithmetic: &str) -> Elem {
    if arithmetic
        == crate::arith::arithmetic(
            crate::arith::Precision::F64,
            crate::arith::SimdLevel::Scalar,
        )
    {
        Elem::F64
    } else {
        Elem::F32
    }
}

/// Cells per chunk of arrays written by [`write_group`].
pub const GROUP_CHUNK_CELLS: u64 = 1 << 18;

/// Failures of the store.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{dir}: {} is not in this store (groups: {known}); a sweep directory is made by `flapscape sweep`", group_words(group))]
    NoGroup {
        dir: PathBuf,
        group: String,
        known: String,
    },
    #[error("{dir}: {} is not finished (a run was interrupted or is still writing); finish it (sweep --resume, or rerun reduce) first", group_words(group))]
    Unfinished { dir: PathBuf, group: String },
    #[error("{path}: {msg}")]
    Corrupt { path: PathBuf, msg: String },
    #[error("{path}: {source}{}", zarr_hint(&**source))]
    Zarr {
        path: PathBuf,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    #[error("`{0}` is not a group name (letters, digits, `_`, `-`, separated by `/`)")]
    BadGroup(String),
    /// A chunk file of a finished group that does not match the group's
    /// checksums (missing, truncated, swapped, foreign).
    #[error("{path} {why}: the store was changed after it was finished, so it is not read. To repair it: {repair}")]
    Tampered {
        path: PathBuf,
        why: String,
        repair: String,
    },
    #[error("{dir}: group `{group}` is marked finished but has no checksums ({manifest} is missing), so its chunks cannot be verified. To repair it: {repair}")]
    NoChecksums {
        dir: PathBuf,
        group: String,
        manifest: PathBuf,
        repair: String,
    },
}

/// What a Zarr error means for the user: an I/O error (a full disk, a
/// read-only file system, permissions) speaks for itself; anything else
/// came from the file's bytes, which are then damaged or truncated.
fn zarr_hint(source: &(dyn std::error::Error + Send + Sync + 'static)) -> &'static str {
    match fs::storage_io(source) {
        Some(_) => "",
        None => {
            " (the file is damaged or truncated; rerun the sweep or the reduction that wrote it)"
        }
    }
}

/// A group as messages name it: "the sweep group" for `""`, else
/// "group `NAME`".
pub fn group_words(group: &str) -> String {
    if group.is_empty() {
        "the sweep group".into()
    } else {
        format!("group `{group}`")
    }
}

fn zerr(path: &Path) -> impl FnOnce(Box<dyn std::error::Error + Send + Sync>) -> StoreError + '_ {
    move |source| StoreError::Zarr {
        path: path.to_path_buf(),
        source,
    }
}

fn ioerr(path: &Path) -> impl FnOnce(std::io::Error) -> StoreError + '_ {
    move |source| StoreError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Check a group name and return its zarr node path ("/" for the root).
fn node_path(group: &str) -> Result<String, StoreError> {
    let ok = group.is_empty()
        || group.split('/').all(|p| {
            !p.is_empty()
                && !p.starts_with('.')
                && p.chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        });
    if !ok {
        return Err(StoreError::BadGroup(group.to_string()));
    }
    Ok(format!("/{group}"))
}

/// `"/a/b"` + `"x"` → `"/a/b/x"`.
fn child(node: &str, name: &str) -> String {
    if node == "/" {
        format!("/{name}")
    } else {
        format!("{node}/{name}")
    }
}

/// The `zarr.json` of node `node` under `dir`.
pub fn meta_path(dir: &Path, node: &str) -> PathBuf {
    dir.join(node.trim_start_matches('/')).join("zarr.json")
}

/// Read a JSON file, or None when it does not exist.
pub fn read_json<T: serde::de::DeserializeOwned>(p: &Path) -> Result<Option<T>, StoreError> {
    match std::fs::read(p) {
        Ok(b) => serde_json::from_slice(&b)
            .map(Some)
            .map_err(|e| StoreError::Corrupt {
                path: p.to_path_buf(),
                msg: e.to_string(),
            }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(ioerr(p)(e)),
    }
}

/// Read a node's `zarr.json`, or None when it does not exist.
pub fn read_meta(dir: &Path, node: &str) -> Result<Option<Value>, StoreError> {
    read_json(&meta_path(dir, node))
}

fn attrs_of(meta: &Value) -> Map<String, Value> {
    meta.get("attributes")
        .and_then(Value::as_object)
        .cloned()
        .unwrap_or_default()
}

fn is_group(meta: &Option<Value>) -> bool {
    meta.as_ref()
        .and_then(|m| m.get("node_type"))
        .and_then(Value::as_str)
        == Some("group")
}

/// Metadata options: no zarrs version stamp, so arrays written by two
/// builds of flapscape with the same zarrs are byte-identical.
fn meta_opts() -> ArrayMetadataOptions {
    ArrayMetadataOptions::default().with_include_zarrs_metadata(false)
}

/// Codec options: write every chunk, even one that is all fill value, so
/// that a chunk's file exists exactly when it was computed.
pub fn codec_opts() -> CodecOptions {
    CodecOptions::default()
        .with_store_empty_chunks(true)
        .with_validate_checksums(true)
}

/// Store one chunk with [`codec_opts`] (zarrs' `store_chunk` uses its
/// defaults, which skip a chunk that is all fill value: an all-NaN chunk
/// of diverged cells would then have no file).
pub fn store_chunk<T: zarrs::array::Element>(
    a: &Array<DirStore>,
    idx: &[u64],
    data: &[T],
) -> Result<(), zarrs::array::ArrayError> {
    a.store_chunk_opt(idx, data, &codec_opts())
}

/// Write group metadata `attrs` at `node`.
pub fn write_group_meta(
    store: &Arc<DirStore>,
    dir: &Path,
    node: &str,
    attrs: Map<String, Value>,
) -> Result<(), StoreError> {
    let p = meta_path(dir, node);
    let g = GroupBuilder::new()
        .attributes(attrs)
        .build(store.clone(), node)
        .map_err(|e| zerr(&p)(Box::new(e)))?;
    g.store_metadata().map_err(|e| zerr(&p)(Box::new(e)))
}

/// Element type of a stored array.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Elem {
    F64,
    /// gzip-compressed (see [`summary_elem`]).
    F32,
    U8,
    /// A coded variable's codes.
    I8,
}

impl Elem {
    /// The Zarr `data_type` name.
    pub fn name(self) -> &'static str {
        match self {
            Elem::F64 => "float64",
            Elem::F32 => "float32",
            Elem::U8 => "uint8",
            Elem::I8 => "int8",
        }
    }
}

/// Build (without writing) an array at `node`.
pub fn build_array(
    store: &Arc<DirStore>,
    dir: &Path,
    node: &str,
    elem: Elem,
    layout: &ChunkLayout,
    dims: &[&str],
    attrs: Map<String, Value>,
) -> Result<Array<DirStore>, StoreError> {
    let p = meta_path(dir, node);
    let mut b = match elem {
        Elem::F64 => ArrayBuilder::new(
            layout.shape.clone(),
            layout.chunk.clone(),
            data_type::float64(),
            f64::NAN,
        ),
        Elem::F32 => ArrayBuilder::new(
            layout.shape.clone(),
            layout.chunk.clone(),
            data_type::float32(),
            f32::NAN,
        ),
        Elem::U8 => ArrayBuilder::new(
            layout.shape.clone(),
            layout.chunk.clone(),
            data_type::uint8(),
            STATUS_NOT_RUN,
        ),
        Elem::I8 => ArrayBuilder::new(
            layout.shape.clone(),
            layout.chunk.clone(),
            data_type::int8(),
            CODE_FILL,
        ),
    };
    let mut codecs: Vec<Arc<dyn zarrs::array::codec::api::BytesToBytesCodecTraits>> = Vec::new();
    if elem == Elem::F32 {
        codecs.push(Arc::new(
            GzipCodec::new(GZIP_LEVEL).expect("a valid gzip level"),
        ));
    }
    codecs.push(Arc::new(Crc32cCodec::new()));
    b.bytes_to_bytes_codecs(codecs)
        .dimension_names(Some(dims.iter().map(|d| d.to_string())))
        .attributes(attrs);
    let a = b
        .build(store.clone(), node)
        .map_err(|e| zerr(&p)(Box::new(e)))?;
    Ok(a.with_metadata_options(meta_opts())
        .with_codec_options(codec_opts()))
}

/// Write an array's `zarr.json`.
pub fn store_array_meta(a: &Array<DirStore>, dir: &Path, node: &str) -> Result<(), StoreError> {
    a.store_metadata()
        .map_err(|e| zerr(&meta_path(dir, node))(Box::new(e)))
}

/// Open an existing array.
pub fn open_array(
    store: &Arc<DirStore>,
    dir: &Path,
    node: &str,
) -> Result<Array<DirStore>, StoreError> {
    let a =
        Array::open(store.clone(), node).map_err(|e| zerr(&meta_path(dir, node))(Box::new(e)))?;
    Ok(a.with_codec_options(codec_opts()))
}

/// The path of the first chunk of `a` that fails to decode, for messages.
fn bad_chunk<T: zarrs::array::ElementOwned>(a: &Array<DirStore>, dir: &Path) -> Option<PathBuf> {
    let grid: Vec<u64> = a.chunk_grid_shape().to_vec();
    let n: u64 = grid.iter().product();
    (0..n).find_map(|mut c| {
        let mut idx = vec![0u64; grid.len()];
        for k in (0..grid.len()).rev() {
            idx[k] = c % grid[k];
            c /= grid[k];
        }
        a.retrieve_chunk::<Vec<T>>(&idx)
            .is_err()
            .then(|| dir.join(a.chunk_key(&idx).as_str()))
    })
}

fn read_elems<T: zarrs::array::ElementOwned + Clone>(
    a: &Array<DirStore>,
    dir: &Path,
    node: &str,
) -> Result<ArrayD<T>, StoreError> {
    let data: Vec<T> = a.retrieve_array_subset(&a.subset_all()).map_err(|e| {
        let path = bad_chunk::<T>(a, dir).unwrap_or_else(|| dir.join(node.trim_start_matches('/')));
        StoreError::Zarr {
            path,
            source: Box::new(e),
        }
    })?;
    let shape: Vec<usize> = a.shape().iter().map(|&n| n as usize).collect();
    ArrayD::from_shape_vec(IxDyn(&shape), data).map_err(|e| StoreError::Corrupt {
        path: dir.join(node.trim_start_matches('/')),
        msg: e.to_string(),
    })
}

/// Read a whole array (every chunk decoded and its crc32c checked); an
/// error names the first damaged chunk file.
pub fn read_f64(a: &Array<DirStore>, dir: &Path, node: &str) -> Result<ArrayD<f64>, StoreError> {
    read_elems(a, dir, node)
}

/// Read a whole `uint8` array.
pub fn read_u8(a: &Array<DirStore>, dir: &Path, node: &str) -> Result<ArrayD<u8>, StoreError> {
    read_elems(a, dir, node)
}

/// Read a whole variable array of element type `elem` as f64 (`float32`
/// values exactly, `int8` codes with [`CODE_FILL`] as NaN).
pub fn read_as_f64(
    a: &Array<DirStore>,
    dir: &Path,
    node: &str,
    elem: Elem,
) -> Result<ArrayD<f64>, StoreError> {
    Ok(match elem {
        Elem::F32 => read_elems::<f32>(a, dir, node)?.mapv(f64::from),
        Elem::I8 => read_elems::<i8>(a, dir, node)?.mapv(|c| {
            if c == CODE_FILL {
                f64::NAN
            } else {
                f64::from(c)
            }
        }),
        Elem::U8 => read_elems::<u8>(a, dir, node)?.mapv(f64::from),
        Elem::F64 => read_elems(a, dir, node)?,
    })
}

/// The element type named by an array's `zarr.json` (`data_type`).
fn elem_of(meta: &Value) -> Option<Elem> {
    let name = meta.get("data_type").and_then(Value::as_str)?;
    [Elem::F64, Elem::F32, Elem::U8, Elem::I8]
        .into_iter()
        .find(|e| e.name() == name)
}

/// The status array's `long_name` and `description`.
pub const STATUS_LONG_NAME: &str = "simulation status";
pub const STATUS_DESCRIPTION: &str = "How the cell's simulation (or reduction) ended, as a code: see flag_values and flag_meanings; readers mask every cell that is not ok (0).";

/// Attributes of the status array.
pub fn status_attrs(long_name: &str) -> Map<String, Value> {
    let mut m = Map::new();
    m.insert("long_name".into(), json!(long_name));
    m.insert("description".into(), json!(STATUS_DESCRIPTION));
    m.insert(
        "flag_values".into(),
        json!(STATUS_FLAGS.iter().map(|f| f.0).collect::<Vec<_>>()),
    );
    m.insert(
        "flag_meanings".into(),
        json!(STATUS_FLAGS
            .iter()
            .map(|f| f.1)
            .collect::<Vec<_>>()
            .join(" ")),
    );
    m
}

/// Attributes of a variable: `units`, `long_name`, `description`, and for
/// a coded one CF `flag_values` / `flag_meanings`.
pub fn var_attrs(v: &Variable) -> Map<String, Value> {
    let mut m = Map::new();
    m.insert("units".into(), json!(v.units));
    m.insert("long_name".into(), json!(v.long_name));
    m.insert("description".into(), json!(v.description));
    if !v.flags.is_empty() {
        m.insert(
            "flag_values".into(),
            json!(v.flags.iter().map(|f| f.0).collect::<Vec<_>>()),
        );
        m.insert(
            "flag_meanings".into(),
            json!(v
                .flags
                .iter()
                .map(|f| f.1.as_str())
                .collect::<Vec<_>>()
                .join(" ")),
        );
    }
    m
}

/// The flags of a coded variable's attributes (empty for a quantity).
fn flags_of(attrs: &Map<String, Value>) -> Vec<(i8, String)> {
    let values = attrs.get("flag_values").and_then(Value::as_array);
    let meanings = attrs.get("flag_meanings").and_then(Value::as_str);
    match (values, meanings) {
        (Some(v), Some(m)) => v
            .iter()
            .zip(m.split(' '))
            .filter_map(|(c, n)| Some((i8::try_from(c.as_i64()?).ok()?, n.to_string())))
            .collect(),
        _ => Vec::new(),
    }
}

/// The `description` of a dimension's coordinate: the parameter table's
/// doc and symbol, or the label axis's choices.
pub fn coord_description(d: &Dim) -> String {
    match (crate::params::param_def(&d.name), &d.coord) {
        (Some(p), _) => format!(
            "{} ({}), in {}",
            p.doc,
            p.symbol,
            crate::units::pretty(p.unit)
        ),
        (None, Coord::Label(names)) => format!("{}: one of {}", d.long_name, names.join(", ")),
        (None, Coord::Number(_)) => d.long_name.clone(),
    }
}

/// The attributes of a dimension's coordinate array: `long_name`,
/// `spacing`, and `units` (numbers) or CF `flag_values` / `flag_meanings`
/// (labels, stored as `uint8` codes 0…n−1).
pub fn coord_attrs(d: &Dim) -> Map<String, Value> {
    let mut attrs = Map::new();
    attrs.insert("long_name".into(), json!(d.long_name));
    attrs.insert("description".into(), json!(coord_description(d)));
    attrs.insert(
        "spacing".into(),
        serde_json::to_value(d.spacing).expect("spacing"),
    );
    match &d.coord {
        Coord::Number(_) => {
            attrs.insert("units".into(), json!(d.units));
        }
        Coord::Label(names) => {
            let n = names.len().min(256);
            attrs.insert(
                "flag_values".into(),
                json!((0..n).map(|c| c as u8).collect::<Vec<_>>()),
            );
            attrs.insert("flag_meanings".into(), json!(names.join(" ")));
        }
    }
    attrs
}

/// The chunk files of array `a`, as paths relative to the store.
pub fn chunk_files(a: &Array<DirStore>) -> Vec<String> {
    let grid: Vec<u64> = a.chunk_grid_shape().to_vec();
    let n: u64 = grid.iter().product();
    (0..n)
        .map(|mut c| {
            let mut idx = vec![0u64; grid.len()];
            for k in (0..grid.len()).rev() {
                idx[k] = c % grid[k];
                c /= grid[k];
            }
            a.chunk_key(&idx).as_str().to_string()
        })
        .collect()
}

/// A coordinate chunk file [`write_coords`] wrote.
pub struct CoordFile {
    /// Path relative to the store.
    pub rel: String,
    /// False when the file was missing or held other bytes before.
    pub unchanged: bool,
}

/// Write the coordinate arrays of `dims` into group `node` (whole, one
/// chunk each); returns their chunk files.
pub fn write_coords(
    store: &Arc<DirStore>,
    dir: &Path,
    node: &str,
    dims: &[Dim],
) -> Result<Vec<CoordFile>, StoreError> {
    let mut files = Vec::new();
    let mut note = |a: &Array<DirStore>, before: Option<Vec<u8>>| {
        for rel in chunk_files(a) {
            let now = std::fs::read(dir.join(&rel)).ok();
            files.push(CoordFile {
                unchanged: before.is_some() && before == now,
                rel,
            });
        }
    };
    let previous = |a: &Array<DirStore>| std::fs::read(dir.join(a.chunk_key(&[0]).as_str())).ok();
    for d in dims {
        let cnode = child(node, &d.name);
        let layout = ChunkLayout::new(&[d.len() as u64], u64::MAX);
        let attrs = coord_attrs(d);
        match &d.coord {
            Coord::Number(v) => {
                let a = build_array(store, dir, &cnode, Elem::F64, &layout, &[&d.name], attrs)?;
                store_array_meta(&a, dir, &cnode)?;
                let before = previous(&a);
                store_chunk(&a, &[0], v.as_slice())
                    .map_err(|e| zerr(&meta_path(dir, &cnode))(Box::new(e)))?;
                note(&a, before);
            }
            Coord::Label(names) => {
                if names.len() > 255 {
                    return Err(StoreError::Corrupt {
                        path: meta_path(dir, &cnode),
                        msg: format!("{} labels; at most 255 fit a uint8 code", names.len()),
                    });
                }
                let a = build_array(store, dir, &cnode, Elem::U8, &layout, &[&d.name], attrs)?;
                store_array_meta(&a, dir, &cnode)?;
                let codes: Vec<u8> = (0..names.len() as u8).collect();
                let before = previous(&a);
                store_chunk(&a, &[0], codes.as_slice())
                    .map_err(|e| zerr(&meta_path(dir, &cnode))(Box::new(e)))?;
                note(&a, before);
            }
        }
    }
    Ok(files)
}

/// A finished group opened for reading: every array it opens is first
/// checked against the group's checksums.
struct Verified<'a> {
    dir: &'a Path,
    group: &'a str,
    store: Arc<DirStore>,
    sums: Manifest,
}

impl<'a> Verified<'a> {
    /// The checksums of finished group `group` (refused when it has none).
    fn new(dir: &'a Path, group: &'a str) -> Result<Verified<'a>, StoreError> {
        let sums = manifest::read(dir, group)?.ok_or_else(|| StoreError::NoChecksums {
            dir: dir.to_path_buf(),
            group: group.to_string(),
            manifest: manifest::path(dir, group),
            repair: manifest::repair_hint(dir, group),
        })?;
        Ok(Verified {
            dir,
            group,
            store: DirStore::new(dir),
            sums,
        })
    }

    /// Open the array at `node` once each of its chunk files matches its
    /// size and SHA-256.
    fn open(&self, node: &str) -> Result<Array<DirStore>, StoreError> {
        let a = open_array(&self.store, self.dir, node)?;
        for rel in chunk_files(&a) {
            manifest::check_file(self.dir, &self.sums, &rel).map_err(|why| {
                StoreError::Tampered {
                    path: self.dir.join(&rel),
                    why,
                    repair: manifest::repair_hint(self.dir, self.group),
                }
            })?;
        }
        Ok(a)
    }
}

/// Read coordinate array `name` of group `node`.
fn read_coord(g: &Verified, node: &str, name: &str) -> Result<Dim, StoreError> {
    let dir = g.dir;
    let cnode = child(node, name);
    let meta = read_meta(dir, &cnode)?.ok_or_else(|| StoreError::Corrupt {
        path: meta_path(dir, &cnode),
        msg: format!("no coordinate array for dimension `{name}`"),
    })?;
    let attrs = attrs_of(&meta);
    let text = |k: &str| {
        attrs
            .get(k)
            .and_then(Value::as_str)
            .unwrap_or("")
            .to_string()
    };
    let spacing: Spacing = attrs
        .get("spacing")
        .and_then(|v| serde_json::from_value(v.clone()).ok())
        .unwrap_or(Spacing::List);
    let a = g.open(&cnode)?;
    let coord = if let Some(meanings) = attrs.get("flag_meanings").and_then(Value::as_str) {
        let names: Vec<String> = meanings.split(' ').map(str::to_string).collect();
        let codes = read_u8(&a, dir, &cnode)?;
        let labels = codes
            .iter()
            .map(|&c| {
                names
                    .get(c as usize)
                    .cloned()
                    .ok_or_else(|| StoreError::Corrupt {
                        path: meta_path(dir, &cnode),
                        msg: format!("code {c} has no flag meaning"),
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Coord::Label(labels)
    } else {
        Coord::Number(read_f64(&a, dir, &cnode)?.into_raw_vec_and_offset().0)
    };
    Ok(Dim {
        name: name.to_string(),
        units: text("units"),
        long_name: text("long_name"),
        spacing,
        coord,
    })
}

fn known_groups(dir: &Path) -> String {
    let known: Vec<String> = groups(dir)
        .unwrap_or_default()
        .into_iter()
        .map(|g| {
            if g.is_empty() {
                "\"\" (the sweep)".into()
            } else {
                g
            }
        })
        .collect();
    if known.is_empty() {
        "none: it holds no flapscape group".into()
    } else {
        known.join(", ")
    }
}

/// The variables a group's attributes list (`flapscape_variables`).
fn variable_names(attrs: &serde_json::Map<String, Value>) -> Vec<String> {
    match attrs.get(ATTR_VARIABLES).and_then(Value::as_array) {
        Some(v) => v
            .iter()
            .filter_map(|x| x.as_str().map(str::to_string))
            .collect(),
        None => Vec::new(),
    }
}

/// Variable `name`'s `zarr.json` (at `vnode`) and the element type it is
/// stored in.
fn variable_meta(dir: &Path, vnode: &str, name: &str) -> Result<(Value, Elem), StoreError> {
    let vmeta = read_meta(dir, vnode)?.ok_or_else(|| StoreError::Corrupt {
        path: meta_path(dir, vnode),
        msg: format!("variable `{name}` is listed but has no array"),
    })?;
    let elem = elem_of(&vmeta).ok_or_else(|| StoreError::Corrupt {
        path: meta_path(dir, vnode),
        msg: format!(
            "variable `{name}` has data type {}; flapscape stores float64, float32 or int8",
            vmeta.get("data_type").unwrap_or(&Value::Null)
        ),
    })?;
    Ok((vmeta, elem))
}

/// Read group `group` of the store in `dir` (`""` the sweep, `"rigid"`,
/// `"reduced"`, `"reduced/operating_point"`, …) into a [`Dataset`]. A group
/// not marked finished is refused; so is one whose chunk files (data,
/// status, coordinates) do not all match the size and SHA-256 its
/// [`manifest`] lists, naming the file and the command that repairs it.
/// Every chunk is then decoded and its crc32c checked.
pub fn read(dir: &Path, group: &str) -> Result<Dataset, StoreError> {
    read_with_types(dir, group).map(|(ds, _)| ds)
}

/// [`read`], and the element type each variable is stored in, by name
/// (the dataset holds every one as f64; the Python package gives them back
/// in their stored type, as xarray's `open_zarr` does).
pub fn read_with_types(
    dir: &Path,
    group: &str,
) -> Result<(Dataset, Vec<(String, Elem)>), StoreError> {
    let node = node_path(group)?;
    let meta = read_meta(dir, &node)?;
    if !is_group(&meta) {
        return Err(StoreError::NoGroup {
            dir: dir.to_path_buf(),
            group: group.to_string(),
            known: known_groups(dir),
        });
    }
    let mut attrs = attrs_of(meta.as_ref().expect("group meta"));
    if attrs.get(ATTR_FINISHED) != Some(&Value::Bool(true)) {
        return Err(StoreError::Unfinished {
            dir: dir.to_path_buf(),
            group: group.to_string(),
        });
    }
    let g = Verified::new(dir, group)?;
    let snode = child(&node, STATUS);
    let smeta = read_meta(dir, &snode)?.ok_or_else(|| StoreError::Corrupt {
        path: meta_path(dir, &snode),
        msg: "the group has no status array".into(),
    })?;
    let dim_names: Vec<String> = smeta
        .get("dimension_names")
        .and_then(Value::as_array)
        .map(|v| {
            v.iter()
                .map(|x| x.as_str().unwrap_or("").to_string())
                .collect()
        })
        .unwrap_or_default();
    let dims = dim_names
        .iter()
        .map(|n| read_coord(&g, &node, n))
        .collect::<Result<Vec<_>, _>>()?;
    let mut ds = Dataset::new(dims);
    let sarr = g.open(&snode)?;
    let status = read_u8(&sarr, dir, &snode)?;
    ds.set_status(status).map_err(|e| StoreError::Corrupt {
        path: meta_path(dir, &snode),
        msg: e.to_string(),
    })?;
    let mut types = Vec::new();
    for name in variable_names(&attrs) {
        let vnode = child(&node, &name);
        let (vmeta, elem) = variable_meta(dir, &vnode, &name)?;
        types.push((name.clone(), elem));
        let va = attrs_of(&vmeta);
        let text = |k: &str| va.get(k).and_then(Value::as_str).unwrap_or("").to_string();
        let a = g.open(&vnode)?;
        let data = read_as_f64(&a, dir, &vnode, elem)?;
        ds.insert(
            &name,
            Variable {
                units: text("units"),
                long_name: text("long_name"),
                description: text("description"),
                flags: flags_of(&va),
                data,
            },
        )
        .map_err(|e| StoreError::Corrupt {
            path: meta_path(dir, &vnode),
            msg: e.to_string(),
        })?;
    }
    for k in [ATTR_FORMAT, ATTR_FINISHED, ATTR_VARIABLES] {
        attrs.shift_remove(k);
    }
    ds.attrs = attrs;
    Ok((ds, types))
}

/// Names of the arrays directly in group `node`.
fn child_arrays(dir: &Path, node: &str) -> Vec<String> {
    let gdir = dir.join(node.trim_start_matches('/'));
    let mut out = Vec::new();
    if let Ok(rd) = std::fs::read_dir(&gdir) {
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            let m = read_meta(dir, &child(node, &name)).ok().flatten();
            if m.as_ref()
                .and_then(|m| m.get("node_type"))
                .and_then(Value::as_str)
                == Some("array")
            {
                out.push(name);
            }
        }
    }
    out.sort();
    out
}

/// Write `ds` as group `group` of the store in `dir`, replacing the arrays
/// of an earlier version of that group (its child groups are kept). The
/// group is marked unfinished first and finished last, so an interrupted
/// write is never read.
pub fn write_group(dir: &Path, group: &str, ds: &Dataset) -> Result<(), StoreError> {
    let node = node_path(group)?;
    let store = DirStore::new(dir);
    // Parents must be groups.
    let mut parent = String::new();
    for part in group.split('/').filter(|p| !p.is_empty()) {
        let pnode = node_path(&parent)?;
        if !is_group(&read_meta(dir, &pnode)?) {
            let mut a = Map::new();
            a.insert(ATTR_FORMAT.into(), json!(FORMAT));
            write_group_meta(&store, dir, &pnode, a)?;
        }
        parent = if parent.is_empty() {
            part.to_string()
        } else {
            format!("{parent}/{part}")
        };
    }
    let mut attrs = ds.attrs.clone();
    attrs.insert(ATTR_FORMAT.into(), json!(FORMAT));
    attrs.insert(
        ATTR_VARIABLES.into(),
        json!(ds.vars.keys().cloned().collect::<Vec<_>>()),
    );
    attrs.insert(ATTR_FINISHED.into(), json!(false));
    write_group_meta(&store, dir, &node, attrs.clone())?;
    for name in child_arrays(dir, &node) {
        let p = dir.join(node.trim_start_matches('/')).join(&name);
        std::fs::remove_dir_all(&p).map_err(ioerr(&p))?;
    }
    let mut files: Vec<String> = write_coords(&store, dir, &node, &ds.dims)?
        .into_iter()
        .map(|f| f.rel)
        .collect();
    let shape: Vec<u64> = ds.shape().iter().map(|&n| n as u64).collect();
    let layout = ChunkLayout::new(&shape, GROUP_CHUNK_CELLS);
    let dims = ds.dim_names();
    let mut write =
        |name: &str, elem: Elem, attrs: Map<String, Value>, f: &dyn Fn(u64, u64) -> Chunk| {
            let vnode = child(&node, name);
            let a = build_array(&store, dir, &vnode, elem, &layout, &dims, attrs)?;
            store_array_meta(&a, dir, &vnode)?;
            for c in 0..layout.count() {
                let (start, count) = layout.cells(c);
                let idx = layout.indices(c);
                let r = match f(start, count) {
                    Chunk::F64(mut v) => {
                        v.resize(layout.chunk_cells() as usize, f64::NAN);
                        store_chunk(&a, &idx, v.as_slice())
                    }
                    Chunk::I8(mut v) => {
                        v.resize(layout.chunk_cells() as usize, CODE_FILL);
                        store_chunk(&a, &idx, v.as_slice())
                    }
                    Chunk::U8(mut v) => {
                        v.resize(layout.chunk_cells() as usize, STATUS_NOT_RUN);
                        store_chunk(&a, &idx, v.as_slice())
                    }
                };
                r.map_err(|e| zerr(&meta_path(dir, &vnode))(Box::new(e)))?;
            }
            files.extend(chunk_files(&a));
            Ok::<(), StoreError>(())
        };
    for (name, v) in &ds.vars {
        let flat = v.data.as_standard_layout();
        let flat = flat.as_slice().expect("standard layout");
        let cells = |s: u64, n: u64| &flat[s as usize..(s + n) as usize];
        if v.flags.is_empty() {
            write(name, Elem::F64, var_attrs(v), &|s, n| {
                Chunk::F64(cells(s, n).to_vec())
            })?;
        } else {
            write(name, Elem::I8, var_attrs(v), &|s, n| {
                Chunk::I8(cells(s, n).iter().map(|&x| code_of(x)).collect())
            })?;
        }
    }
    let st = ds.status.as_standard_layout();
    let st = st.as_slice().expect("standard layout");
    write(STATUS, Elem::U8, status_attrs(STATUS_LONG_NAME), &|s, n| {
        Chunk::U8(st[s as usize..(s + n) as usize].to_vec())
    })?;
    let mut sums = Manifest {
        group: group.to_string(),
        ..Manifest::default()
    };
    manifest::add_files(dir, &mut sums, files)?;
    manifest::write(dir, &sums)?;
    attrs.insert(ATTR_FINISHED.into(), json!(true));
    write_group_meta(&store, dir, &node, attrs)?;
    consolidate(dir)
}

/// The values of one chunk, before padding.
pub enum Chunk {
    F64(Vec<f64>),
    U8(Vec<u8>),
    I8(Vec<i8>),
}

/// The `int8` code of a coded variable's value (NaN, or a value that is
/// no code, is the fill [`CODE_FILL`]).
fn code_of(x: f64) -> i8 {
    if x.is_finite() && x.fract() == 0.0 && (-127.0..=127.0).contains(&x) {
        x as i8
    } else {
        CODE_FILL
    }
}

/// Every group of the store in `dir` (`""` for the root), sorted; finished
/// or not (see [`read`]).
pub fn groups(dir: &Path) -> Result<Vec<String>, StoreError> {
    fn walk(dir: &Path, group: &str, out: &mut Vec<String>) {
        let node = format!("/{group}");
        if !is_group(&read_meta(dir, &node).ok().flatten()) {
            return;
        }
        out.push(group.to_string());
        let gdir = dir.join(group);
        let Ok(rd) = std::fs::read_dir(&gdir) else {
            return;
        };
        let mut names: Vec<String> = rd
            .flatten()
            .filter(|e| e.path().is_dir())
            .map(|e| e.file_name().to_string_lossy().to_string())
            .filter(|n| !n.starts_with('.'))
            .collect();
        names.sort();
        for n in names {
            let g = if group.is_empty() {
                n
            } else {
                format!("{group}/{n}")
            };
            walk(dir, &g, out);
        }
    }
    if !dir.is_dir() {
        return Err(StoreError::Io {
            path: dir.to_path_buf(),
            source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such directory"),
        });
    }
    let mut out = Vec::new();
    walk(dir, "", &mut out);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::Spacing;

    fn sample() -> Dataset {
        let dims = vec![
            Dim {
                name: "freq".into(),
                units: "Hz".into(),
                long_name: "drive frequency".into(),
                spacing: Spacing::Linspace,
                coord: Coord::Number(vec![100.0, 150.0, 200.0]),
            },
            Dim {
                name: "hinge".into(),
                units: String::new(),
                long_name: "hinge model".into(),
                spacing: Spacing::List,
                coord: Coord::Label(vec!["linear".into(), "stop".into()]),
            },
        ];
        let mut ds = Dataset::new(dims);
        let data = ArrayD::from_shape_fn(IxDyn(&[3, 2]), |i| i[0] as f64 * 10.0 + i[1] as f64);
        ds.insert(
            "yaw",
            Variable::new("uN m", "yaw torque", "a test yaw", data),
        )
        .unwrap();
        let mut st = ArrayD::zeros(IxDyn(&[3, 2]));
        st[[2, 1]] = 2u8;
        ds.set_status(st).unwrap();
        ds.attrs.insert("note".into(), json!("hello"));
        ds
    }

    #[test]
    fn group_round_trip_keeps_everything() {
        let dir = tempfile::tempdir().unwrap();
        let ds = sample();
        write_group(dir.path(), "reduced/operating_point", &ds).unwrap();
        let back = read(dir.path(), "reduced/operating_point").unwrap();
        assert_eq!(back, ds);
        assert_eq!(
            groups(dir.path()).unwrap(),
            vec!["", "reduced", "reduced/operating_point"]
        );
        // Rewriting with fewer variables drops the old arrays.
        let mut small = ds.clone();
        small.vars.clear();
        write_group(dir.path(), "reduced/operating_point", &small).unwrap();
        assert_eq!(read(dir.path(), "reduced/operating_point").unwrap(), small);
        assert!(!dir.path().join("reduced/operating_point/yaw").exists());
    }

    #[test]
    fn unfinished_and_missing_groups_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        write_group(dir.path(), "reduced", &sample()).unwrap();
        assert!(matches!(
            read(dir.path(), "rigid"),
            Err(StoreError::NoGroup { .. })
        ));
        assert!(matches!(
            read(dir.path(), "../x"),
            Err(StoreError::BadGroup(_))
        ));
        // Mark it unfinished, as a killed writer leaves it.
        let p = meta_path(dir.path(), "/reduced");
        let text = std::fs::read_to_string(&p).unwrap().replace(
            "\"flapscape_finished\": true",
            "\"flapscape_finished\": false",
        );
        std::fs::write(&p, text).unwrap();
        assert!(matches!(
            read(dir.path(), "reduced"),
            Err(StoreError::Unfinished { .. })
        ));
    }

    #[test]
    fn a_flipped_bit_fails_its_sha256_then_its_crc32c() {
        let dir = tempfile::tempdir().unwrap();
        write_group(dir.path(), "g", &sample()).unwrap();
        let chunk = dir.path().join("g/yaw/c/0/0");
        let mut b = std::fs::read(&chunk).unwrap();
        b[5] ^= 0x10;
        std::fs::write(&chunk, &b).unwrap();
        let e = read(dir.path(), "g").unwrap_err();
        assert!(
            matches!(&e, StoreError::Tampered { path, .. } if *path == chunk),
            "{e}"
        );
        // With checksums forged to match, the chunk's own crc32c still fails.
        let mut m = manifest::read(dir.path(), "g").unwrap().unwrap();
        m.files.insert("g/yaw/c/0/0".into(), FileSum::of(&b));
        manifest::write(dir.path(), &m).unwrap();
        let e = read(dir.path(), "g").unwrap_err();
        assert!(matches!(e, StoreError::Zarr { .. }), "{e}");
    }

    #[test]
    fn missing_swapped_and_unlisted_chunks_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let mut ds = sample();
        // An all-NaN variable: its chunk is written, listed and checked.
        let nan = ArrayD::from_elem(IxDyn(&[3, 2]), f64::NAN);
        ds.insert("lift", Variable::new("mN", "lift", "a test lift", nan))
            .unwrap();
        write_group(dir.path(), "g", &ds).unwrap();
        let d = dir.path();
        assert!(
            d.join("g/lift/c/0/0").is_file(),
            "an all-fill chunk has a file"
        );
        let refused = |why: &str| match read(d, "g") {
            Err(StoreError::Tampered { why: w, .. }) => assert!(w.contains(why), "{w}"),
            other => panic!("{other:?}"),
        };
        let good = std::fs::read(d.join("g/lift/c/0/0")).unwrap();
        std::fs::remove_file(d.join("g/lift/c/0/0")).unwrap();
        refused("is missing");
        // Another valid chunk of the same shape: crc32c passes, SHA-256 not.
        std::fs::copy(d.join("g/yaw/c/0/0"), d.join("g/lift/c/0/0")).unwrap();
        refused("differs from its SHA-256");
        std::fs::write(d.join("g/lift/c/0/0"), &good[..good.len() - 1]).unwrap();
        refused("is 51 bytes, its checksum entry says 52");
        std::fs::write(d.join("g/lift/c/0/0"), &good).unwrap();
        let back = read(d, "g").unwrap();
        assert!(back.var("lift").unwrap().data.iter().all(|v| v.is_nan()));
        assert_eq!(back.var("yaw").unwrap(), ds.var("yaw").unwrap());
        let mut m = manifest::read(d, "g").unwrap().unwrap();
        m.files.remove("g/freq/c/0");
        manifest::write(d, &m).unwrap();
        refused("is not listed");
        std::fs::remove_file(manifest::path(d, "g")).unwrap();
        assert!(matches!(read(d, "g"), Err(StoreError::NoChecksums { .. })));
    }
}
