//! Claiming or joining a store: the sweep's identity created exclusively
//! (the first writer decides what the store holds), compared by every
//! later process; the group attributes of a sweep.

use std::fs;
use std::path::Path;
use std::sync::Arc;

use serde::{Deserialize, Serialize};
use serde_json::{json, Map, Value};

use super::identity::Identity;
use super::spec::Spec;
use super::{io_at, SweepError, DONE_DIR, IDENTITY_FILE, META_DIR};
use crate::store::{self, fs as sfs, DirStore};
use crate::summary::Summary;

/// `identity.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct IdentityFile {
    identity: String,
    chunk_cells: u64,
    document: Value,
}

/// A store opened for computing.
pub(super) struct Open {
    pub zs: Arc<DirStore>,
    pub chunk: u64,
    /// True when the identity existed before (another run made the store).
    pub joined: bool,
    pub finished: bool,
}

fn read_identity(dir: &Path) -> Result<Option<IdentityFile>, SweepError> {
    Ok(store::read_json(&dir.join(META_DIR).join(IDENTITY_FILE))?)
}

fn check_same(dir: &Path, stored: &IdentityFile, ident: &Identity) -> Result<(), SweepError> {
    if stored.identity == ident.hash {
        return Ok(());
    }
    let was = Identity::from_doc(stored.document.clone());
    Err(SweepError::IdentityMismatch {
        dir: dir.to_path_buf(),
        diff: was.difference(ident),
    })
}

/// The chunk size of the store in `dir` when it holds `ident`'s sweep,
/// None when it holds none; another sweep is refused. Reads only.
pub(super) fn stored_identity(dir: &Path, ident: &Identity) -> Result<Option<u64>, SweepError> {
    match read_identity(dir)? {
        Some(stored) => {
            check_same(dir, &stored, ident)?;
            Ok(Some(stored.chunk_cells))
        }
        None => Ok(None),
    }
}

/// Create the store in `dir` for `ident`, or join the one there.
pub(super) fn open_store(dir: &Path, ident: &Identity, chunk: u64) -> Result<Open, SweepError> {
    fs::create_dir_all(dir).map_err(io_at(dir))?;
    let id_path = dir.join(META_DIR).join(IDENTITY_FILE);
    let mut joined = true;
    let stored: IdentityFile = loop {
        if let Some(stored) = read_identity(dir)? {
            break stored;
        }
        // No identity yet: the directory must hold nothing but our own
        // bookkeeping (a run killed before it claimed the store).
        let legacy = dir.join(store::META_GROUP).join(IDENTITY_FILE);
        if legacy.exists() {
            return Err(SweepError::Corrupt {
                path: legacy,
                msg: format!(
                    "a store of an earlier flapscape (bookkeeping directly in {}/, now in {}/); rerun the sweep into a new directory",
                    store::META_GROUP,
                    store::META_DIR
                ),
            });
        }
        for entry in fs::read_dir(dir).map_err(io_at(dir))? {
            let entry = entry.map_err(io_at(dir))?;
            if entry.file_name() != store::META_GROUP {
                return Err(SweepError::NotEmpty(dir.to_path_buf()));
            }
        }
        store::ensure_meta_group(dir)?;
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
    check_same(dir, &stored, ident)?;
    store::ensure_meta_group(dir)?;
    let done = dir.join(META_DIR).join(DONE_DIR);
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

pub(super) fn group_meta_bytes(attrs: Map<String, Value>) -> Vec<u8> {
    serde_json::to_vec_pretty(&json!({
        "zarr_format": 3,
        "node_type": "group",
        "attributes": attrs,
    }))
    .expect("json serialises")
}

/// Group attributes of an unfinished stage.
pub(super) fn base_attrs(
    spec: &Spec,
    ident: &Identity,
    chunk: u64,
    rigid: bool,
) -> Map<String, Value> {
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
    a.extend(crate::dataset::fixed_attrs(spec));
    a.insert(
        "spec".into(),
        Value::Object(spec.source.clone().into_iter().collect()),
    );
    a
}
