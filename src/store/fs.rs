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
use std::io;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use zarrs::storage::byte_range::{ByteRange, ByteRangeIterator};
use zarrs::storage::{
    Bytes, MaybeBytes, MaybeBytesIterator, OffsetBytesIterator, ReadableStorageTraits,
    StorageError, StoreKey, StorePrefix, WritableStorageTraits,
};

use crate::fsutil::{fill_tmp, parent_dir as parent, write_counted};
pub use crate::fsutil::{is_tmp, sync_dir};

/// A temporary name beside `path`, unique to this process and call
/// (`NAME.PID.SEQ.tmp`).
fn tmp_for(path: &Path) -> io::Result<PathBuf> {
    crate::fsutil::unique_tmp(path).ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{} has no file name", path.display()),
        )
    })
}

/// A whole temporary file beside `path` holding `bytes` (fsynced when
/// `sync`); nothing is left when it fails.
fn write_tmp(path: &Path, bytes: &[u8], sync: bool) -> io::Result<PathBuf> {
    fs::create_dir_all(parent(path))?;
    let tmp = tmp_for(path)?;
    fill_tmp(&tmp, sync, |f| write_counted(f, bytes))?;
    Ok(tmp)
}

/// Rename `tmp` to `path`, removing `tmp` if that fails.
fn rename_or_remove(tmp: &Path, path: &Path) -> io::Result<()> {
    if let Err(e) = fs::rename(tmp, path) {
        let _ = fs::remove_file(tmp);
        return Err(e);
    }
    Ok(())
}

/// Write `bytes` to `path` whole (temp, fsync, rename, fsync dir). Safe
/// when several processes write the same path at once: the last rename
/// wins and every version is whole.
pub fn write_whole(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let tmp = write_tmp(path, bytes, true)?;
    rename_or_remove(&tmp, path)?;
    sync_dir(parent(path))
}

/// Write `bytes` to `path` whole (temp, rename) without waiting for the
/// disk: readers and killed writers still see whole files only; after a
/// power loss the file may be missing or empty, which the sweep's receipts
/// catch (every chunk is checked before a store is finished, and
/// [`sync_tree`] makes it durable first).
pub fn write_whole_unsynced(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let tmp = write_tmp(path, bytes, false)?;
    rename_or_remove(&tmp, path)
}

/// The I/O error inside a zarrs error, if any. zarrs wraps them
/// transparently (`source()` skips them), so each wrapper is opened here.
pub fn storage_io<'a>(e: &'a (dyn std::error::Error + 'static)) -> Option<&'a io::Error> {
    use zarrs::array::{ArrayCreateError, ArrayError, CodecError};
    use zarrs::group::GroupCreateError;
    fn of(s: &StorageError) -> Option<&io::Error> {
        match s {
            StorageError::IOError(io) => Some(io),
            _ => None,
        }
    }
    let mut cur = Some(e);
    while let Some(x) = cur {
        let found = if let Some(s) = x.downcast_ref::<StorageError>() {
            of(s)
        } else if let Some(ArrayError::StorageError(s)) = x.downcast_ref::<ArrayError>() {
            of(s)
        } else if let Some(ArrayError::CodecError(CodecError::StorageError(s))) =
            x.downcast_ref::<ArrayError>()
        {
            of(s)
        } else if let Some(ArrayCreateError::StorageError(s)) = x.downcast_ref::<ArrayCreateError>()
        {
            of(s)
        } else if let Some(GroupCreateError::StorageError(s)) = x.downcast_ref::<GroupCreateError>()
        {
            of(s)
        } else {
            crate::fsutil::io_source(x)
        };
        if found.is_some() {
            return found;
        }
        cur = x.source();
    }
    None
}

/// Make every file under `dir` durable: `syncfs` on Linux (one call for the
/// file system), else an fsync of every file and directory.
pub fn sync_tree(dir: &Path) -> io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use std::os::fd::AsRawFd;
        let f = File::open(dir)?;
        // SAFETY: syncfs takes any open descriptor on the file system.
        if unsafe { libc::syncfs(f.as_raw_fd()) } == 0 {
            return Ok(());
        }
    }
    fn walk(d: &Path) -> io::Result<()> {
        for e in fs::read_dir(d)? {
            let p = e?.path();
            if p.is_dir() {
                walk(&p)?;
            } else {
                File::open(&p)?.sync_all()?;
            }
        }
        sync_dir(d)
    }
    walk(dir)
}

/// Create `path` holding `bytes` only if it does not exist yet, atomically
/// across processes (a whole temporary file hard-linked to the name).
/// Returns false, writing nothing, when `path` already exists.
pub fn create_exclusive(path: &Path, bytes: &[u8]) -> io::Result<bool> {
    let tmp = write_tmp(path, bytes, true)?;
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

/// A directory as a zarrs store: keys are relative paths, values files.
#[derive(Debug, Clone)]
pub struct DirStore {
    root: PathBuf,
    /// fsync every value (else see [`write_whole_unsynced`]).
    durable: bool,
}

impl DirStore {
    /// A store whose every write is durable when it returns.
    pub fn new(root: &Path) -> Arc<DirStore> {
        Arc::new(DirStore {
            root: root.to_path_buf(),
            durable: true,
        })
    }

    /// A store whose writes are whole but not waited for (the sweep's
    /// chunks: verified against receipts and [`sync_tree`]d before the
    /// store is marked finished).
    pub fn unsynced(root: &Path) -> Arc<DirStore> {
        Arc::new(DirStore {
            root: root.to_path_buf(),
            durable: false,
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
        if self.durable {
            write_whole(&self.path(key), &value).map_err(storage_err)
        } else {
            write_whole_unsynced(&self.path(key), &value).map_err(storage_err)
        }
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
    fn io_errors_are_found_inside_zarrs_errors() {
        let full = io::Error::from_raw_os_error(libc::ENOSPC);
        let e = zarrs::array::ArrayError::StorageError(storage_err(full));
        let io = storage_io(&e).expect("the io error");
        assert_eq!(io.kind(), io::ErrorKind::StorageFull);
        let e = zarrs::array::ArrayError::CodecError(zarrs::array::CodecError::InvalidChecksum);
        assert!(storage_io(&e).is_none());
    }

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

    #[test]
    fn a_failed_rename_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        // A non-empty directory where the file should go: the rename fails
        // after the temporary file was written whole.
        let p = dir.path().join("c");
        fs::create_dir_all(p.join("inside")).unwrap();
        assert!(write_whole(&p, b"x").is_err());
        assert!(write_whole_unsynced(&p, b"x").is_err());
        let names: Vec<_> = fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("c")]);
    }
}
