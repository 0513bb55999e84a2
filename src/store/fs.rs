//! The directory under a store, as zarrs sees it: every value (chunk or
//! `zarr.json`) is written whole — a temporary file with a name unique to
//! this process, fsync, rename, fsync the directory — so a reader or a
//! killed writer never sees half a file, and several processes may write
//! the same metadata at once. zarrs' own filesystem store writes in place;
//! this one replaces it.
//!
//! Reads open the file each time (no handle cache), so a value replaced by
//! another process is seen at once.

use std::fs::{self, File};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use zarrs::storage::byte_range::{ByteRange, ByteRangeIterator};
use zarrs::storage::{
    Bytes, MaybeBytes, MaybeBytesIterator, OffsetBytesIterator, ReadableStorageTraits,
    StorageError, StoreKey, StorePrefix, WritableStorageTraits,
};

pub use crate::fsutil::sync_dir;

static SEQ: AtomicU64 = AtomicU64::new(0);

/// A temporary name beside `path`, unique to this process and call
/// (`NAME.PID.SEQ.tmp`).
pub fn unique_tmp(path: &Path) -> PathBuf {
    let mut name = path.file_name().expect("a file name").to_os_string();
    name.push(format!(
        ".{}.{}.tmp",
        std::process::id(),
        SEQ.fetch_add(1, Ordering::Relaxed)
    ));
    path.with_file_name(name)
}

fn parent(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

fn write_tmp(path: &Path, bytes: &[u8]) -> io::Result<PathBuf> {
    fs::create_dir_all(parent(path))?;
    let tmp = unique_tmp(path);
    let mut f = File::create(&tmp)?;
    f.write_all(bytes)?;
    f.sync_all()?;
    Ok(tmp)
}

/// Write `bytes` to `path` whole (temp, fsync, rename, fsync dir). Safe
/// when several processes write the same path at once: the last rename
/// wins and every version is whole.
pub fn write_whole(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let tmp = write_tmp(path, bytes)?;
    if let Err(e) = fs::rename(&tmp, path) {
        let _ = fs::remove_file(&tmp);
        return Err(e);
    }
    sync_dir(parent(path))
}

/// Create `path` holding `bytes` only if it does not exist yet, atomically
/// across processes (a whole temporary file hard-linked to the name).
/// Returns false, writing nothing, when `path` already exists.
pub fn create_exclusive(path: &Path, bytes: &[u8]) -> io::Result<bool> {
    let tmp = write_tmp(path, bytes)?;
    let linked = fs::hard_link(&tmp, path);
    let _ = fs::remove_file(&tmp);
    match linked {
        Ok(()) => {
            sync_dir(parent(path))?;
            Ok(true)
        }
        Err(e) if e.kind() == io::ErrorKind::AlreadyExists => Ok(false),
        Err(e) => Err(e),
    }
}

/// True for the temporary files [`write_whole`] leaves when killed.
pub fn is_tmp(path: &Path) -> bool {
    path.extension().is_some_and(|e| e == "tmp")
}

/// A directory as a zarrs store: keys are relative paths, values files.
#[derive(Debug, Clone)]
pub struct DirStore {
    root: PathBuf,
}

impl DirStore {
    pub fn new(root: &Path) -> Arc<DirStore> {
        Arc::new(DirStore {
            root: root.to_path_buf(),
        })
    }

    /// The file holding `key`.
    pub fn path(&self, key: &StoreKey) -> PathBuf {
        self.root.join(key.as_str())
    }

    fn prefix_path(&self, prefix: &StorePrefix) -> PathBuf {
        self.root.join(prefix.as_str())
    }
}

fn storage_err(e: io::Error) -> StorageError {
    StorageError::IOError(Arc::new(e))
}

impl ReadableStorageTraits for DirStore {
    fn get_partial_many<'a>(
        &'a self,
        key: &StoreKey,
        byte_ranges: ByteRangeIterator<'a>,
    ) -> Result<MaybeBytesIterator<'a>, StorageError> {
        let bytes = match fs::read(self.path(key)) {
            Ok(b) => Bytes::from(b),
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(storage_err(e)),
        };
        let size = bytes.len() as u64;
        let out: Vec<Result<Bytes, StorageError>> = byte_ranges
            .map(|r: ByteRange| {
                let range = r.to_range(size);
                if range.end > size || range.start > range.end {
                    return Err(StorageError::from(
                        zarrs::storage::byte_range::InvalidByteRangeError::new(r, size),
                    ));
                }
                Ok(bytes.slice(range.start as usize..range.end as usize))
            })
            .collect();
        Ok(Some(Box::new(out.into_iter())))
    }

    fn get(&self, key: &StoreKey) -> Result<MaybeBytes, StorageError> {
        match fs::read(self.path(key)) {
            Ok(b) => Ok(Some(Bytes::from(b))),
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(storage_err(e)),
        }
    }

    fn size_key(&self, key: &StoreKey) -> Result<Option<u64>, StorageError> {
        match fs::metadata(self.path(key)) {
            Ok(m) => Ok(Some(m.len())),
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(storage_err(e)),
        }
    }

    fn supports_get_partial(&self) -> bool {
        false
    }
}

impl WritableStorageTraits for DirStore {
    fn set(&self, key: &StoreKey, value: Bytes) -> Result<(), StorageError> {
        write_whole(&self.path(key), &value).map_err(storage_err)
    }

    fn set_partial_many(
        &self,
        key: &StoreKey,
        offset_values: OffsetBytesIterator,
    ) -> Result<(), StorageError> {
        // Read, patch, replace whole (never used by the store's own writes).
        let mut bytes = fs::read(self.path(key)).unwrap_or_default();
        for (offset, value) in offset_values {
            let offset = offset as usize;
            if bytes.len() < offset + value.len() {
                bytes.resize(offset + value.len(), 0);
            }
            bytes[offset..offset + value.len()].copy_from_slice(&value);
        }
        self.set(key, Bytes::from(bytes))
    }

    fn erase(&self, key: &StoreKey) -> Result<(), StorageError> {
        match fs::remove_file(self.path(key)) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(storage_err(e)),
        }
    }

    fn erase_prefix(&self, prefix: &StorePrefix) -> Result<(), StorageError> {
        match fs::remove_dir_all(self.prefix_path(prefix)) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(storage_err(e)),
        }
    }

    fn supports_set_partial(&self) -> bool {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exclusive_create_lets_one_writer_win() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("id.json");
        assert!(create_exclusive(&p, b"first").unwrap());
        assert!(!create_exclusive(&p, b"second").unwrap());
        assert_eq!(fs::read(&p).unwrap(), b"first");
        let left: Vec<_> = fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(left.len(), 1, "no temporary left behind");
    }

    #[test]
    fn whole_writes_replace_and_leave_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a/b/c.bin");
        write_whole(&p, b"one").unwrap();
        write_whole(&p, b"two").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"two");
        assert_eq!(fs::read_dir(p.parent().unwrap()).unwrap().count(), 1);
    }
}
