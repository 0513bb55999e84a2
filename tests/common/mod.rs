//! Helpers shared by the integration tests that compare whole stores or
//! report a child process's output (`mod common;` in each).
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Output;

/// A finished process's exit status, stdout and stderr, for assertion
/// messages.
pub fn text(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Every file under `root` by relative path, except group metadata (a
/// group's `zarr.json`, whose attributes hold timings and the run's history)
/// and the store's bookkeeping under `.flapscape/` (claims, chunk receipts):
/// the arrays' metadata and chunks, which must be byte-identical between
/// runs that computed the same sweep (and every other file of a directory
/// that is no store, such as a plot directory).
pub fn array_files(root: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.file_name().unwrap() == ".flapscape" {
                continue;
            }
            if p.is_dir() {
                walk(root, &p, out);
                continue;
            }
            let bytes = fs::read(&p).unwrap();
            if p.file_name().unwrap() == "zarr.json" {
                let meta: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                if meta["node_type"] == "group" {
                    continue;
                }
            }
            out.insert(p.strip_prefix(root).unwrap().to_path_buf(), bytes);
        }
    }
    let mut out = BTreeMap::new();
    walk(root, root, &mut out);
    out
}

/// A backend that "crashes" after `batches` batches, like a kill, counting
/// the batches it was given in `calls`.
pub struct CrashAfter {
    pub inner: flapscape::engine::CpuBackend,
    pub batches: usize,
    pub calls: usize,
    pub name: &'static str,
}

impl CrashAfter {
    /// A CPU backend in `precision` that runs `batches` batches, then fails.
    pub fn new(precision: flapscape::reference::Precision, batches: usize) -> CrashAfter {
        CrashAfter {
            inner: flapscape::engine::CpuBackend { precision },
            batches,
            calls: 0,
            name: "cpu: crashing",
        }
    }
}

impl flapscape::engine::Backend for CrashAfter {
    fn describe(&self) -> String {
        self.name.into()
    }
    fn arithmetic(&self) -> &'static str {
        self.inner.arithmetic()
    }
    fn run(
        &mut self,
        params: &[flapscape::params::Params],
        num: &flapscape::params::Numerics,
        progress: &mut dyn FnMut(u64),
    ) -> Result<Vec<flapscape::summary::Summary>, flapscape::engine::EngineError> {
        self.calls += 1;
        if self.batches == 0 {
            return Err(flapscape::engine::EngineError::Unsupported {
                what: "simulated crash".into(),
                backend: "test",
            });
        }
        self.batches -= 1;
        self.inner.run(params, num, progress)
    }
}

/// The issue-24 yawing design: stop hinge at 116°, k₀ = 0.3 µN·m/rad,
/// 204 Hz (a symmetry-broken orbit at κ = 0.5, yaw +4.7601 µN·m).
pub fn yawing_wing(kappa: f64) -> flapscape::params::Params {
    flapscape::params::Params {
        hinge: flapscape::params::HingeKind::Stop,
        stop: 116f64.to_radians(),
        k0: 0.3,
        freq: 0.204,
        kappa,
        ..flapscape::params::Params::default()
    }
}
