//! Output files: the one way flapscape writes a file a user named, and the
//! pieces the store's own writes share with it.
//!
//! * [`check_output`] refuses, before any work, an output path that would
//!   destroy what is being read: the input itself, a file inside the store
//!   being read, a directory, a path without a file name.
//! * [`write_atomic`] / [`write_with`] write a regular file (or a new one)
//!   whole: a temporary file beside it (`NAME.PID.SEQ.tmp`), fsync, rename,
//!   fsync the directory, so a crash leaves the old file or the new one. A
//!   symbolic link to a regular file is kept and its target replaced. A
//!   character device or FIFO (`/dev/stdout`, `/dev/full`, a named pipe,
//!   a link to one) is written through in place, never renamed over; block
//!   devices and sockets are refused.
//! * Every error path removes the temporary file; a later write of the same
//!   path removes the temporaries that dead processes left beside it.
//! * [`fault`] is the test hook that makes the Nth write fail.
//! * [`cause`] names what an I/O error means for the user (a full disk, a
//!   read-only file system, permissions), so no caller calls it damage.

use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

pub mod fault {
    //! Test hook: `FLAPSCAPE_FAULT=enospc:N` (or `eio:N`, `erofs:N`,
    //! `eacces:N`) makes the Nth file write of this process (counting from
    //! 1, every store chunk, receipt, metadata file and output) fail with
    //! that error, after its temporary file was created, as a full disk
    //! would. Read once per process; unset or unparsable: no fault. Used by
    //! `tests/faults.rs`; nothing else sets it.

    use std::io;
    use std::sync::atomic::{AtomicU64, Ordering};
    use std::sync::OnceLock;

    /// The environment variable.
    pub const VAR: &str = "FLAPSCAPE_FAULT";

    static PLAN: OnceLock<Option<(i32, u64)>> = OnceLock::new();
    static WRITES: AtomicU64 = AtomicU64::new(0);

    fn plan() -> Option<(i32, u64)> {
        *PLAN.get_or_init(|| {
            let v = std::env::var(VAR).ok()?;
            let (kind, n) = v.split_once(':')?;
            let errno = match kind {
                "enospc" => libc::ENOSPC,
                "eio" => libc::EIO,
                "erofs" => libc::EROFS,
                "eacces" => libc::EACCES,
                _ => return None,
            };
            Some((errno, n.parse().ok().filter(|&n| n > 0)?))
        })
    }

    /// Count one write; the planned one fails.
    pub fn write() -> io::Result<()> {
        let Some((errno, n)) = plan() else {
            return Ok(());
        };
        if WRITES.fetch_add(1, Ordering::Relaxed) + 1 == n {
            return Err(io::Error::from_raw_os_error(errno));
        }
        Ok(())
    }
}

/// What an I/O error says about the machine rather than the data, in
/// words (`None`: nothing to add, the error speaks for itself). Callers
/// that would otherwise suspect damage ask this first.
pub fn cause(e: &io::Error) -> Option<&'static str> {
    use io::ErrorKind as K;
    Some(match e.kind() {
        K::StorageFull | K::QuotaExceeded => "the file system is full",
        K::ReadOnlyFilesystem => "the file system is read-only",
        K::PermissionDenied => "permission denied",
        K::FileTooLarge => "the file is larger than this file system allows",
        _ => return None,
    })
}

/// The I/O error at the root of `e`'s source chain, if any (zarrs wraps
/// them in `Arc`s).
pub fn io_source<'a>(e: &'a (dyn std::error::Error + 'static)) -> Option<&'a io::Error> {
    let mut cur = Some(e);
    while let Some(x) = cur {
        if let Some(io) = x.downcast_ref::<io::Error>() {
            return Some(io);
        }
        if let Some(io) = x.downcast_ref::<std::sync::Arc<io::Error>>() {
            return Some(io);
        }
        cur = x.source();
    }
    None
}

/// The errno for an [`io::ErrorKind`] that libraries report without one
/// (NetCDF's writer keeps only the kind), so the message reads as the
/// operating system's ("No space left on device (os error 28)").
pub fn error_from_kind(kind: io::ErrorKind) -> io::Error {
    use io::ErrorKind as K;
    let errno = match kind {
        K::StorageFull => libc::ENOSPC,
        K::QuotaExceeded => libc::EDQUOT,
        K::ReadOnlyFilesystem => libc::EROFS,
        K::PermissionDenied => libc::EACCES,
        K::NotFound => libc::ENOENT,
        K::FileTooLarge => libc::EFBIG,
        K::IsADirectory => libc::EISDIR,
        _ => return io::Error::from(kind),
    };
    io::Error::from_raw_os_error(errno)
}

/// An output path refused before any work (the CLI exits with status 2).
#[derive(Debug, thiserror::Error)]
#[error("{flag} {}: {reason}", path.display())]
pub struct OutputRefused {
    pub flag: String,
    pub path: PathBuf,
    pub reason: String,
}

/// `path` made absolute and free of `.`/`..` and symbolic links, as far
/// as it exists (the missing tail is appended as written).
fn resolve(path: &Path) -> io::Result<PathBuf> {
    let abs = std::path::absolute(path)?;
    let mut existing = abs.as_path();
    let mut tail = Vec::new();
    loop {
        match fs::canonicalize(existing) {
            Ok(c) => {
                let mut out = c;
                for part in tail.iter().rev() {
                    match part {
                        Component::ParentDir => {
                            out.pop();
                        }
                        Component::Normal(n) => out.push(n),
                        _ => {}
                    }
                }
                return Ok(out);
            }
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                let last = existing.components().next_back();
                match (existing.parent(), last) {
                    (Some(p), Some(c)) => {
                        tail.push(c);
                        existing = p;
                    }
                    _ => return Err(e),
                }
            }
            Err(e) => return Err(e),
        }
    }
}

/// Refuse an output path (given as `flag`) that names no file, a
/// directory, an input, or a path inside an input directory (a store
/// being read). Call it before any work, so a long run is not lost to a
/// refusal at the end.
pub fn check_output(flag: &str, path: &Path, inputs: &[&Path]) -> Result<(), OutputRefused> {
    let refuse = |reason: String| OutputRefused {
        flag: flag.to_string(),
        path: path.to_path_buf(),
        reason,
    };
    if path.as_os_str().is_empty() {
        return Err(refuse("is empty; give a file name".into()));
    }
    if path.file_name().is_none() || fs::metadata(path).is_ok_and(|m| m.is_dir()) {
        return Err(refuse("is a directory, not a file name".into()));
    }
    let out = resolve(path).map_err(|e| refuse(format!("cannot be resolved: {e}")))?;
    clear_of_inputs(&out, inputs).map_err(refuse)
}

/// Like [`check_output`] for an output directory (`plot --out`,
/// `export --npy`): refused when it is an input or lies inside one, or
/// names something that is not a directory.
pub fn check_output_dir(flag: &str, dir: &Path, inputs: &[&Path]) -> Result<(), OutputRefused> {
    let refuse = |reason: String| OutputRefused {
        flag: flag.to_string(),
        path: dir.to_path_buf(),
        reason,
    };
    if dir.as_os_str().is_empty() {
        return Err(refuse("is empty; give a directory".into()));
    }
    if fs::metadata(dir).is_ok_and(|m| !m.is_dir()) {
        return Err(refuse(
            "exists and is not a directory; give a directory (created if missing)".into(),
        ));
    }
    let out = resolve(dir).map_err(|e| refuse(format!("cannot be resolved: {e}")))?;
    clear_of_inputs(&out, inputs).map_err(refuse)
}

/// Why the resolved output `out` may not be written: it is one of
/// `inputs`, or lies inside an input directory (the store being read).
fn clear_of_inputs(out: &Path, inputs: &[&Path]) -> Result<(), String> {
    for input in inputs {
        let Ok(inp) = fs::canonicalize(input) else {
            continue;
        };
        if out == inp {
            return Err(format!(
                "is the input {}; write the output elsewhere",
                input.display()
            ));
        }
        if inp.is_dir() && out.starts_with(&inp) {
            return Err(format!(
                "is inside the store {} being read; write outputs outside it",
                input.display()
            ));
        }
    }
    Ok(())
}

static SEQ: AtomicU64 = AtomicU64::new(0);

/// A temporary name beside `path`, unique to this process and call
/// (`NAME.PID.SEQ.tmp`), or None when `path` has no file name.
pub fn unique_tmp(path: &Path) -> Option<PathBuf> {
    let mut name = path.file_name()?.to_os_string();
    name.push(format!(
        ".{}.{}.tmp",
        std::process::id(),
        SEQ.fetch_add(1, Ordering::Relaxed)
    ));
    Some(path.with_file_name(name))
}

/// True for a temporary name that [`unique_tmp`] gives (`*.tmp`).
pub fn is_tmp(path: &Path) -> bool {
    path.extension().is_some_and(|e| e == "tmp")
}

/// The process that wrote temporary file `tmp` of `name`, if the name is
/// one [`unique_tmp`] gives for it.
fn tmp_owner(name: &str, tmp: &str) -> Option<u32> {
    let rest = tmp.strip_prefix(name)?.strip_prefix('.')?;
    let rest = rest.strip_suffix(".tmp")?;
    let (pid, seq) = rest.split_once('.')?;
    seq.parse::<u64>().ok()?;
    pid.parse().ok()
}

/// Whether process `pid` is alive on this machine.
#[cfg(unix)]
fn alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    let Ok(pid) = libc::pid_t::try_from(pid) else {
        return false;
    };
    // SAFETY: signal 0 only checks that the process exists.
    let r = unsafe { libc::kill(pid, 0) };
    r == 0 || io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

/// Off Unix every owner counts as alive (nothing is removed).
#[cfg(not(unix))]
fn alive(_pid: u32) -> bool {
    true
}

/// Remove the temporary files of `path` that processes no longer alive
/// left beside it (a killed earlier write). Best effort.
pub fn remove_stale_tmps(path: &Path) {
    let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
        return;
    };
    let Ok(entries) = fs::read_dir(parent_dir(path)) else {
        return;
    };
    for e in entries.flatten() {
        let tmp = e.file_name();
        let Some(owner) = tmp.to_str().and_then(|t| tmp_owner(name, t)) else {
            continue;
        };
        if !alive(owner) {
            let _ = fs::remove_file(e.path());
        }
    }
}

/// The directory holding `path` ("." for a bare file name).
pub fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// fsync a directory, so a rename in it is durable. A no-op off Unix.
pub fn sync_dir(dir: &Path) -> io::Result<()> {
    #[cfg(unix)]
    File::open(dir)?.sync_all()?;
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

/// Write all of `bytes` to `f`, counting one write for [`fault`].
pub fn write_counted(f: &mut File, bytes: &[u8]) -> io::Result<()> {
    fault::write()?;
    f.write_all(bytes)
}

/// Create temporary file `tmp`, fill it with `fill` and, if `sync`, fsync
/// it; on any failure the temporary file is removed.
pub fn fill_tmp(
    tmp: &Path,
    sync: bool,
    fill: impl FnOnce(&mut File) -> io::Result<()>,
) -> io::Result<()> {
    let done = (|| {
        let mut f = OpenOptions::new().write(true).create_new(true).open(tmp)?;
        fill(&mut f)?;
        if sync {
            f.sync_all()?;
        }
        Ok(())
    })();
    if done.is_err() {
        let _ = fs::remove_file(tmp);
    }
    done
}

/// Where a write of `path` goes.
enum Target {
    /// A regular file (or none yet) at this path: replace it whole.
    Replace(PathBuf),
    /// A character device or FIFO: write through it in place.
    InPlace(PathBuf),
}

fn refused(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

/// Whether following `path`'s symbolic links passes through `/proc` or
/// `/dev/fd` (`/dev/stdout` → `/proc/self/fd/1`): such a path is an open
/// descriptor, written in place whatever file it leads to.
fn through_fd(path: &Path) -> bool {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        let Ok(next) = fs::read_link(&p) else {
            return false;
        };
        let next = parent_dir(&p).join(next);
        if next.starts_with("/proc") || next.starts_with("/dev/fd") {
            return true;
        }
        p = next;
    }
    false
}

fn target(path: &Path) -> io::Result<Target> {
    if path.file_name().is_none() {
        return Err(io::Error::new(
            io::ErrorKind::IsADirectory,
            "is a directory, not a file name",
        ));
    }
    let link = fs::symlink_metadata(path).map(|m| m.file_type().is_symlink());
    let meta = match fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            if link.unwrap_or(false) {
                return Err(refused(
                    "is a symbolic link to a file that does not exist; remove it or name its target"
                        .into(),
                ));
            }
            return Ok(Target::Replace(path.to_path_buf()));
        }
        Err(e) => return Err(e),
    };
    #[cfg(unix)]
    use std::os::unix::fs::FileTypeExt;
    let ft = meta.file_type();
    if ft.is_dir() {
        return Err(io::Error::new(
            io::ErrorKind::IsADirectory,
            "is a directory, not a file name",
        ));
    }
    #[cfg(unix)]
    if ft.is_block_device() || ft.is_socket() {
        return Err(refused(
            "is a block device or socket; flapscape writes regular files, character devices and FIFOs"
                .into(),
        ));
    }
    if !ft.is_file() || through_fd(path) {
        return Ok(Target::InPlace(path.to_path_buf()));
    }
    if link.unwrap_or(false) {
        return Ok(Target::Replace(fs::canonicalize(path)?));
    }
    Ok(Target::Replace(path.to_path_buf()))
}

/// Write `bytes` to `path` as an output (see the module doc): a regular
/// file is replaced whole, a device or FIFO written in place. A failed
/// write (a full disk, `path` naming a directory) leaves no temporary
/// file. The error is the bare `io::Error`: callers name the path once.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    match target(path)? {
        Target::InPlace(p) => {
            let mut f = OpenOptions::new().write(true).open(&p)?;
            write_counted(&mut f, bytes)?;
            f.flush()
        }
        Target::Replace(p) => {
            remove_stale_tmps(&p);
            let tmp = unique_tmp(&p).expect("a file name");
            fill_tmp(&tmp, true, |f| write_counted(f, bytes))?;
            commit(&tmp, &p)
        }
    }
}

/// Rename `tmp` over `path` and fsync the directory; removes `tmp` if the
/// rename fails.
fn commit(tmp: &Path, path: &Path) -> io::Result<()> {
    if let Err(e) = fault::write().and_then(|()| fs::rename(tmp, path)) {
        let _ = fs::remove_file(tmp);
        return Err(e);
    }
    sync_dir(parent_dir(path))
}

/// Write `path` as an output through a writer that needs a file name
/// (NetCDF, PNG encoders): `make(tmp)` writes a temporary file, which then
/// replaces `path` whole, or, for a device or FIFO, is copied into it in
/// place. The temporary file is removed on every path. `io` turns an I/O
/// failure of this function into the caller's error.
pub fn write_with<E>(
    path: &Path,
    make: impl FnOnce(&Path) -> Result<(), E>,
    io: impl Fn(io::Error) -> E,
) -> Result<(), E> {
    let (tmp, dest) = match target(path).map_err(&io)? {
        Target::Replace(p) => {
            remove_stale_tmps(&p);
            (unique_tmp(&p).expect("a file name"), Target::Replace(p))
        }
        Target::InPlace(p) => {
            let name = p.file_name().expect("a file name").to_string_lossy();
            let scratch = std::env::temp_dir().join(format!("flapscape-{name}"));
            (
                unique_tmp(&scratch).expect("a file name"),
                Target::InPlace(p),
            )
        }
    };
    if let Err(e) = make(&tmp) {
        let _ = fs::remove_file(&tmp);
        return Err(e);
    }
    let done = match dest {
        Target::Replace(p) => File::open(&tmp)
            .and_then(|f| f.sync_all())
            .and_then(|()| commit(&tmp, &p)),
        Target::InPlace(p) => (|| {
            let bytes = fs::read(&tmp)?;
            let mut f = OpenOptions::new().write(true).open(&p)?;
            write_counted(&mut f, &bytes)?;
            f.flush()
        })(),
    };
    let _ = fs::remove_file(&tmp);
    done.map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmps(dir: &Path) -> Vec<String> {
        fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".tmp"))
            .collect()
    }

    #[test]
    fn replaces_whole_files_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.csv");
        write_atomic(&p, b"first").unwrap();
        write_atomic(&p, b"second").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"second");
        assert!(tmps(dir.path()).is_empty());
    }

    #[test]
    fn a_directory_is_refused_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let sub = dir.path().join("sub");
        fs::create_dir(&sub).unwrap();
        let e = write_atomic(&sub, b"x").unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::IsADirectory);
        let e = write_atomic(&dir.path().join("nonexist/.."), b"x").unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::IsADirectory);
        let missing = dir.path().join("no/such/dir/file");
        assert_eq!(
            write_atomic(&missing, b"x").unwrap_err().kind(),
            io::ErrorKind::NotFound
        );
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_symlink_to_a_file_keeps_the_link_and_replaces_its_target() {
        let dir = tempfile::tempdir().unwrap();
        let real = dir.path().join("real.csv");
        fs::write(&real, b"old").unwrap();
        let link = dir.path().join("link.csv");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        write_atomic(&link, b"new").unwrap();
        assert!(fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(fs::read(&real).unwrap(), b"new");
        let dangling = dir.path().join("dangling");
        std::os::unix::fs::symlink(dir.path().join("nowhere"), &dangling).unwrap();
        let e = write_atomic(&dangling, b"x").unwrap_err();
        assert!(e.to_string().contains("does not exist"), "{e}");
        assert!(tmps(dir.path()).is_empty());
    }

    #[test]
    fn a_fifo_is_written_through_in_place() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || fs::read(&fifo).unwrap())
        };
        write_with(&fifo, |tmp| fs::write(tmp, b"through the pipe"), |e| e).unwrap();
        assert_eq!(reader.join().unwrap(), b"through the pipe");
        let ft = fs::symlink_metadata(&fifo).unwrap().file_type();
        use std::os::unix::fs::FileTypeExt;
        assert!(ft.is_fifo(), "the FIFO is still a FIFO");
        assert!(tmps(dir.path()).is_empty());
    }

    #[test]
    fn dev_null_stays_a_device() {
        write_atomic(Path::new("/dev/null"), b"gone").unwrap();
        use std::os::unix::fs::FileTypeExt;
        assert!(fs::metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device());
    }

    #[test]
    fn a_failed_writer_leaves_no_temporary_and_stale_ones_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.nc");
        let e = write_with(
            &p,
            |tmp| {
                fs::write(tmp, b"half")?;
                Err(io::Error::from_raw_os_error(libc::ENOSPC))
            },
            |e| e,
        )
        .unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::StorageFull);
        assert!(!p.exists());
        // A temporary of a process that no longer runs (pid above the
        // kernel's limit), one of a live process, and an unrelated file.
        fs::write(dir.path().join("out.nc.99999999.3.tmp"), b"stale").unwrap();
        let live = format!("out.nc.{}.999.tmp", std::process::id());
        fs::write(dir.path().join(&live), b"live").unwrap();
        fs::write(dir.path().join("other.99999999.1.tmp"), b"not ours").unwrap();
        write_atomic(&p, b"whole").unwrap();
        let mut left = tmps(dir.path());
        left.sort();
        let mut want = vec![live, "other.99999999.1.tmp".to_string()];
        want.sort();
        assert_eq!(left, want);
    }

    #[test]
    fn outputs_inside_an_input_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let store = dir.path().join("demo");
        fs::create_dir_all(store.join("yaw")).unwrap();
        fs::write(store.join("zarr.json"), b"{}").unwrap();
        let inputs = [store.as_path()];
        for bad in [
            store.join("zarr.json"),
            store.join("yaw/new.csv"),
            store.join("yaw/../x.nc"),
            store.join("missing/deeper/x.nc"),
        ] {
            let e = check_output("--csv", &bad, &inputs).unwrap_err();
            assert!(e.to_string().contains("inside the store"), "{e}");
        }
        let e = check_output("--csv", &store, &inputs).unwrap_err();
        assert!(e.to_string().contains("is a directory"), "{e}");
        let e = check_output("--trace", Path::new("nonexist/.."), &[]).unwrap_err();
        assert!(e.to_string().contains("is a directory"), "{e}");
        let spec = dir.path().join("spec.json");
        fs::write(&spec, b"{}").unwrap();
        let e = check_output("--out", &spec, &[&spec]).unwrap_err();
        assert!(e.to_string().contains("is the input"), "{e}");
        check_output("--csv", &dir.path().join("demo.csv"), &inputs).unwrap();
        check_output("--csv", &dir.path().join("demo2/x.csv"), &inputs).unwrap();
        check_output_dir("--out", &dir.path().join("demo.plots"), &inputs).unwrap();
        let e = check_output_dir("--out", &store.join("plots"), &inputs).unwrap_err();
        assert!(e.to_string().contains("inside the store"), "{e}");
        let e = check_output_dir("--out", &spec, &inputs).unwrap_err();
        assert!(e.to_string().contains("not a directory"), "{e}");
    }

    #[test]
    fn errors_of_the_machine_are_named() {
        let full = io::Error::from_raw_os_error(libc::ENOSPC);
        assert_eq!(cause(&full), Some("the file system is full"));
        let ro = io::Error::from_raw_os_error(libc::EROFS);
        assert_eq!(cause(&ro), Some("the file system is read-only"));
        assert_eq!(
            cause(&io::Error::from_raw_os_error(libc::EPERM)),
            Some("permission denied")
        );
        assert_eq!(cause(&io::Error::from_raw_os_error(libc::EIO)), None);
        let k = error_from_kind(io::ErrorKind::StorageFull);
        assert_eq!(k.raw_os_error(), Some(libc::ENOSPC));
        let wrapped = std::sync::Arc::new(io::Error::from_raw_os_error(libc::EACCES));
        #[derive(Debug, thiserror::Error)]
        #[error("outer")]
        struct Outer(#[source] std::sync::Arc<io::Error>);
        let o = Outer(wrapped);
        assert_eq!(
            io_source(&o).map(io::Error::kind),
            Some(io::ErrorKind::PermissionDenied)
        );
    }
}
