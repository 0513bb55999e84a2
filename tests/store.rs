//! The results store under failure: identity (reordered keys, other
//! arithmetic, other numerics), concurrent writers with different specs,
//! shards in any order and from job-array environments, bit-flipped,
//! truncated and foreign chunks, kills at any moment. Every case ends in a
//! refusal or in arrays byte-identical to one uninterrupted process.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::Duration;

use flapscape::store::{self, StoreError};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_flapscape"));
    // Tests must not pick up a job array they happen to run in.
    for k in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_MIN",
        "SLURM_ARRAY_TASK_STEP",
        "SLURM_ARRAY_TASK_COUNT",
        "JOB_COMPLETION_INDEX",
    ] {
        c.env_remove(k);
    }
    c
}

const SPEC: &str = r#"{
  "freq": [100, 160],
  "kappa": {"linspace": [0.45, 0.55, 3]},
  "hinge": ["linear", "stop", "rigid"],
  "k0": {"logspace": [1, 4, 2]},
  "steps": 48, "transient": 4, "average": 2,
  "authority_ratio": true
}"#;

/// The same sweep with the scalar keys in another order (same identity).
const SPEC_SCALARS_MOVED: &str = r#"{
  "authority_ratio": true,
  "average": 2, "transient": 4, "steps": 48,
  "freq": [100, 160],
  "kappa": {"linspace": [0.45, 0.55, 3]},
  "hinge": ["linear", "stop", "rigid"],
  "k0": {"logspace": [1, 4, 2]}
}"#;

/// The same axes in another order: other arrays, another identity.
const SPEC_AXES_MOVED: &str = r#"{
  "kappa": {"linspace": [0.45, 0.55, 3]},
  "freq": [100, 160],
  "hinge": ["linear", "stop", "rigid"],
  "k0": {"logspace": [1, 4, 2]},
  "steps": 48, "transient": 4, "average": 2,
  "authority_ratio": true
}"#;

/// Same shape as SPEC, other frequencies: its chunks are "foreign" ones.
const SPEC_OTHER: &str = r#"{
  "freq": [110, 170],
  "kappa": {"linspace": [0.45, 0.55, 3]},
  "hinge": ["linear", "stop", "rigid"],
  "k0": {"logspace": [1, 4, 2]},
  "steps": 48, "transient": 4, "average": 2,
  "authority_ratio": true
}"#;

/// Chunks of ≤ 5 cells: (2, 3, 3, 2) → 12 chunks of (1, 1, 2, 2); the rigid
/// (2, 3) → 2 chunks of (1, 3); 14 work units.
const CHUNK: &str = "5";
const UNITS: u64 = 14;

fn spec_file(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    fs::write(&p, text).unwrap();
    p
}

fn sweep_cmd(spec: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = bin();
    c.args(["sweep", "--backend", "cpu", "--chunk", CHUNK])
        .arg(spec)
        .arg("--out")
        .arg(out)
        .args(extra);
    c
}

fn run(spec: &Path, out: &Path, extra: &[&str]) -> Output {
    sweep_cmd(spec, out, extra).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn assert_ok(o: &Output) {
    assert!(o.status.success(), "exit {:?}: {}", o.status, stderr(o));
}

fn assert_refused(o: &Output, needle: &str) {
    assert_eq!(o.status.code(), Some(2), "{}", stderr(o));
    assert!(
        stderr(o).contains(needle),
        "wanted {needle:?} in: {}",
        stderr(o)
    );
}

/// Every file of the store's arrays (chunks and array metadata), by path;
/// not the group attributes (timings) nor `.flapscape/` (receipts).
fn array_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    fn walk(root: &Path, d: &Path, out: &mut Vec<(String, Vec<u8>)>) {
        for e in fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
            if rel.starts_with(".flapscape") {
                continue;
            }
            if p.is_dir() {
                walk(root, &p, out);
            } else if !(rel == "zarr.json" || rel == "rigid/zarr.json") {
                out.push((rel, fs::read(&p).unwrap()));
            }
        }
    }
    let mut files = Vec::new();
    walk(dir, dir, &mut files);
    files.sort();
    files
}

fn assert_same_arrays(reference: &Path, b: &Path) {
    let (x, y) = (array_files(reference), array_files(b));
    let names = |v: &[(String, Vec<u8>)]| v.iter().map(|f| f.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(&x), names(&y), "the same files");
    assert!(x.len() > 12 * 14, "every array's chunks are there");
    for (f, g) in x.iter().zip(&y) {
        assert!(f.1 == g.1, "{} differs from the single-process run", f.0);
    }
    // And the store reads back as the same dataset.
    let (p, q) = (
        store::read(reference, "").unwrap(),
        store::read(b, "").unwrap(),
    );
    assert_eq!(p.vars, q.vars);
    assert_eq!(p.status, q.status);
}

/// One uninterrupted single-process run of `text`.
fn reference(d: &Path, text: &str) -> PathBuf {
    let spec = spec_file(d, "reference.json", text);
    let out = d.join("reference");
    assert_ok(&run(&spec, &out, &[]));
    out
}

#[test]
fn reordered_keys_other_arithmetic_or_numerics_cannot_resume() {
    let d = tempfile::tempdir().unwrap();
    let full = reference(d.path(), SPEC);
    let spec = spec_file(d.path(), "spec.json", SPEC);
    let part = d.path().join("part");
    // Half the chunks, then a resume with the axes in another order.
    assert_ok(&run(&spec, &part, &["--shard", "0/2"]));
    let moved = spec_file(d.path(), "moved.json", SPEC_AXES_MOVED);
    assert_refused(
        &run(&moved, &part, &["--resume"]),
        "axes (in file order): stored [freq, kappa, hinge, k0], this spec [kappa, freq, hinge, k0]",
    );
    // A shard of it is refused just the same.
    assert_refused(
        &run(&moved, &part, &["--shard", "1/2"]),
        "holds a different sweep",
    );
    // Other CPU arithmetic would mix f64 and f32 cells.
    assert_refused(
        &run(&spec, &part, &["--resume", "--precision", "f32x8"]),
        "arithmetic: stored \"cpu_f64\", this run \"cpu_f32x8",
    );
    // Other numerics.
    let steps = spec_file(
        d.path(),
        "steps.json",
        &SPEC.replace("\"steps\": 48", "\"steps\": 64"),
    );
    assert_refused(
        &run(&steps, &part, &["--resume"]),
        "numerics.steps: stored 48, this run 64",
    );
    // Moving only the scalar keys changes nothing: the resume completes.
    let scalars = spec_file(d.path(), "scalars.json", SPEC_SCALARS_MOVED);
    let o = run(&scalars, &part, &["--resume"]);
    assert_ok(&o);
    assert!(
        stderr(&o).contains(&format!("resume: 7 of {UNITS} chunks")),
        "{}",
        stderr(&o)
    );
    assert_same_arrays(&full, &part);
    // A finished store: a plain run is refused, a resume is a no-op.
    assert_refused(&run(&spec, &part, &[]), "already holds a finished sweep");
    assert_ok(&run(&spec, &part, &["--resume"]));
    assert_refused(
        &run(&moved, &part, &["--resume"]),
        "holds a different sweep",
    );
}

#[test]
fn two_concurrent_specs_cannot_both_write() {
    let d = tempfile::tempdir().unwrap();
    let ref_a = reference(d.path(), SPEC);
    let dir_b = d.path().join("b");
    fs::create_dir(&dir_b).unwrap();
    let ref_b = reference(&dir_b, SPEC_OTHER);
    let a = spec_file(d.path(), "a.json", SPEC);
    let b = spec_file(d.path(), "b.json", SPEC_OTHER);
    for round in 0..4 {
        let out = d.path().join(format!("race{round}"));
        let spawn = |s: &Path| -> Child {
            sweep_cmd(s, &out, &[])
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        };
        let (ca, cb) = (spawn(&a), spawn(&b));
        let (oa, ob) = (
            ca.wait_with_output().unwrap(),
            cb.wait_with_output().unwrap(),
        );
        let (wa, wb) = (oa.status.success(), ob.status.success());
        assert!(
            wa != wb,
            "exactly one writer wins: {} / {}",
            stderr(&oa),
            stderr(&ob)
        );
        let (loser, winner_ref) = if wa { (&ob, &ref_a) } else { (&oa, &ref_b) };
        assert_refused(loser, "holds a different sweep");
        assert_same_arrays(winner_ref, &out);
    }
    // The same spec twice at once without --resume: one is refused.
    let out = d.path().join("twice");
    let spawn = || -> Child {
        sweep_cmd(&a, &out, &[])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (c1, c2) = (spawn(), spawn());
    let (o1, o2) = (
        c1.wait_with_output().unwrap(),
        c2.wait_with_output().unwrap(),
    );
    assert!(
        o1.status.success() != o2.status.success(),
        "{} / {}",
        stderr(&o1),
        stderr(&o2)
    );
    let loser = if o1.status.success() { &o2 } else { &o1 };
    assert_eq!(loser.status.code(), Some(2), "{}", stderr(loser));
    assert!(
        stderr(loser).contains("holds an unfinished sweep")
            || stderr(loser).contains("finished sweep")
    );
    assert_same_arrays(&ref_a, &out);
}

#[test]
fn shards_from_flags_and_job_arrays_give_one_process_arrays() {
    let d = tempfile::tempdir().unwrap();
    let full = reference(d.path(), SPEC);
    let spec = spec_file(d.path(), "spec.json", SPEC);
    let out = d.path().join("sharded");
    // Three shards at once: an explicit one, a Slurm array task whose ids
    // start at 10, a Kubernetes Indexed Job.
    let mut s0 = sweep_cmd(&spec, &out, &["--shard", "0/3"]);
    let mut s1 = sweep_cmd(&spec, &out, &[]);
    s1.env("SLURM_ARRAY_TASK_ID", "12")
        .env("SLURM_ARRAY_TASK_MIN", "10")
        .env("SLURM_ARRAY_TASK_STEP", "2")
        .env("SLURM_ARRAY_TASK_COUNT", "3");
    let mut s2 = sweep_cmd(&spec, &out, &["--shards", "3"]);
    s2.env("JOB_COMPLETION_INDEX", "2");
    let children: Vec<Child> = [&mut s0, &mut s1, &mut s2]
        .into_iter()
        .map(|c| {
            c.stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    let outs: Vec<Output> = children
        .into_iter()
        .map(|c| c.wait_with_output().unwrap())
        .collect();
    for (o, who) in outs.iter().zip(["shard 0/3", "shard 1/3", "shard 2/3"]) {
        assert_ok(o);
        assert!(stderr(o).contains(who), "{}", stderr(o));
    }
    assert!(
        matches!(store::read(&out, ""), Err(StoreError::Unfinished { .. })),
        "shards leave finishing to --resume"
    );
    let o = run(&spec, &out, &["--resume"]);
    assert_ok(&o);
    assert!(
        stderr(&o).contains(&format!("resume: {UNITS} of {UNITS} chunks were finished by earlier runs or shards; computed the other 0")),
        "{}",
        stderr(&o)
    );
    assert_same_arrays(&full, &out);

    // Two of three shards, in reverse order; the resume computes the third's
    // 5 chunks (units 1, 4, 7, 10, 13).
    let out2 = d.path().join("two_of_three");
    assert_ok(&run(&spec, &out2, &["--shard", "2/3"]));
    assert_ok(&run(&spec, &out2, &["--shard", "0/3"]));
    let o = run(&spec, &out2, &["--resume"]);
    assert_ok(&o);
    assert!(
        stderr(&o).contains("computed the other 5"),
        "{}",
        stderr(&o)
    );
    assert_same_arrays(&full, &out2);

    // A task id off the array's step, or a missing count, is bad input.
    let mut bad = sweep_cmd(&spec, &d.path().join("bad"), &[]);
    bad.env("SLURM_ARRAY_TASK_ID", "11")
        .env("SLURM_ARRAY_TASK_MIN", "10")
        .env("SLURM_ARRAY_TASK_STEP", "2")
        .env("SLURM_ARRAY_TASK_COUNT", "3");
    assert_refused(&bad.output().unwrap(), "SLURM_ARRAY_TASK_ID = 11");
    let mut bad = sweep_cmd(&spec, &d.path().join("bad"), &[]);
    bad.env("JOB_COMPLETION_INDEX", "0");
    assert_refused(&bad.output().unwrap(), "--shards N");
    assert_refused(
        &run(&spec, &d.path().join("bad"), &["--shard", "3/3"]),
        "--shard 3/3",
    );
}

/// Flip one bit in the middle of a file.
fn flip_bit(p: &Path) {
    let mut b = fs::read(p).unwrap();
    let i = b.len() / 2;
    b[i] ^= 0x04;
    fs::write(p, b).unwrap();
}

#[test]
fn damaged_truncated_and_foreign_chunks_are_recomputed_never_assembled() {
    let d = tempfile::tempdir().unwrap();
    let full = reference(d.path(), SPEC);
    let other = d.path().join("other");
    assert_ok(&run(
        &spec_file(d.path(), "other.json", SPEC_OTHER),
        &other,
        &[],
    ));
    let spec = spec_file(d.path(), "spec.json", SPEC);
    let out = d.path().join("damaged");
    // Every chunk computed by one shard; nothing finished yet.
    assert_ok(&run(&spec, &out, &["--shard", "0/1"]));
    flip_bit(&out.join("yaw/c/0/1/0/0"));
    let lift = out.join("lift/c/1/2/1/0");
    let n = fs::metadata(&lift).unwrap().len();
    fs::OpenOptions::new()
        .write(true)
        .open(&lift)
        .unwrap()
        .set_len(n - 3)
        .unwrap();
    // A valid chunk (good checksum, right size) of another sweep, with
    // other numbers.
    assert_ne!(
        fs::read(other.join("rigid/yaw/c/1/0")).unwrap(),
        fs::read(out.join("rigid/yaw/c/1/0")).unwrap()
    );
    fs::copy(other.join("rigid/yaw/c/1/0"), out.join("rigid/yaw/c/1/0")).unwrap();
    let o = run(&spec, &out, &["--resume"]);
    assert_ok(&o);
    let err = stderr(&o);
    for name in ["yaw/c/0/1/0/0", "lift/c/1/2/1/0", "rigid/yaw/c/1/0"] {
        assert!(
            err.contains(&format!(
                "recomputed a chunk: {name} is damaged, truncated or from another sweep"
            )),
            "{name}: {err}"
        );
    }
    assert_same_arrays(&full, &out);

    // In a finished store a damaged chunk fails its checksum when read: it
    // is named, never used.
    flip_bit(&out.join("yaw/c/1/1/0/0"));
    let o = bin().arg("reduce").arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("yaw/c/1/1/0/0 differs from its SHA-256 checksum"),
        "{}",
        stderr(&o)
    );
    assert!(matches!(
        store::read(&out, ""),
        Err(StoreError::Tampered { .. })
    ));
    let nc = d.path().join("x.nc");
    let o = bin()
        .arg("export")
        .arg(&out)
        .arg("--netcdf")
        .arg(&nc)
        .output()
        .unwrap();
    assert!(!o.status.success() && !nc.exists(), "{}", stderr(&o));
}

#[test]
fn a_kill_at_any_moment_leaves_a_store_resume_completes() {
    let d = tempfile::tempdir().unwrap();
    let full = reference(d.path(), SPEC);
    let spec = spec_file(d.path(), "spec.json", SPEC);

    // Killed before it claimed the directory: only bookkeeping temporaries.
    let early = d.path().join("early");
    fs::create_dir_all(early.join(".flapscape/records")).unwrap();
    fs::write(
        early.join(".flapscape/records/identity.json.77.0.tmp"),
        b"{\"iden",
    )
    .unwrap();
    assert_ok(&run(&spec, &early, &[]));
    assert_same_arrays(&full, &early);

    // Killed right after the claim: a live directory; resume completes it.
    let claimed = d.path().join("claimed");
    assert_ok(&run(&spec, &claimed, &["--shard", "0/1"]));
    for entry in fs::read_dir(&claimed).unwrap() {
        let p = entry.unwrap().path();
        if p.file_name().unwrap() != ".flapscape" {
            if p.is_dir() {
                fs::remove_dir_all(&p).unwrap();
            } else {
                fs::remove_file(&p).unwrap();
            }
        }
    }
    fs::remove_dir_all(claimed.join(".flapscape/records/done")).unwrap();
    assert_refused(&run(&spec, &claimed, &[]), "pass --resume");
    assert_ok(&run(&spec, &claimed, &["--resume"]));
    assert_same_arrays(&full, &claimed);

    // SIGKILL after a range of delays: during start-up, creation, mid-run,
    // finalisation. Whatever is left, --resume completes it identically.
    for (i, ms) in [0u64, 1, 2, 4, 8, 12, 16, 25, 40, 60, 90, 130]
        .iter()
        .enumerate()
    {
        let out = d.path().join(format!("killed{i}"));
        let mut child = sweep_cmd(&spec, &out, &[])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(*ms));
        let _ = child.kill();
        child.wait().unwrap();
        if !out.exists() {
            continue;
        }
        let o = run(&spec, &out, &["--resume"]);
        assert_ok(&o);
        assert_same_arrays(&full, &out);
    }
}

/// Copy a directory tree.
fn copy_tree(from: &Path, to: &Path) {
    fs::create_dir_all(to).unwrap();
    for e in fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let q = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_tree(&p, &q);
        } else {
            fs::copy(&p, &q).unwrap();
        }
    }
}

/// Issue 17: a finished store whose chunk file was deleted, replaced by
/// another chunk of the same array (its crc32c passes) or truncated is
/// refused by every reader, naming the file and the repair command, and
/// `sweep --resume` repairs it to the bytes of an untouched run: a data
/// chunk, a rigid twin's, a status chunk and a coordinate.
#[test]
fn a_tampered_finished_store_is_refused_by_readers_and_repaired_by_resume() {
    let d = tempfile::tempdir().unwrap();
    let full = reference(d.path(), SPEC);
    let spec = spec_file(d.path(), "spec.json", SPEC);
    // (the file, another file of the same array with other bytes, its group)
    let cases = [
        ("yaw/c/1/1/0/0", "yaw/c/0/1/0/0", ""),
        ("rigid/drag_abs/c/1/0", "rigid/drag_abs/c/0/0", "rigid"),
        // The rigid hinge block is one row and padding: other bytes.
        ("status/c/0/2/0/0", "status/c/0/2/1/0", ""),
        ("k0/c/0", "freq/c/0", ""),
    ];
    let mut n = 0;
    for (file, other, group) in cases {
        assert_ne!(
            fs::read(full.join(file)).unwrap(),
            fs::read(full.join(other)).unwrap(),
            "{other} must differ from {file}"
        );
        for how in ["delete", "swap", "truncate"] {
            n += 1;
            let out = d.path().join(format!("t{n}"));
            copy_tree(&full, &out);
            let target = out.join(file);
            match how {
                "delete" => fs::remove_file(&target).unwrap(),
                "swap" => {
                    fs::copy(out.join(other), &target).unwrap();
                }
                _ => {
                    let len = fs::metadata(&target).unwrap().len();
                    fs::OpenOptions::new()
                        .write(true)
                        .open(&target)
                        .unwrap()
                        .set_len(len - 3)
                        .unwrap();
                }
            }
            let case = format!("{how} {file}");
            match store::read(&out, group) {
                Err(StoreError::Tampered { path, repair, .. }) => {
                    assert_eq!(path, target, "{case}");
                    assert!(repair.contains("--resume"), "{case}: {repair}");
                }
                other => panic!("{case}: read gave {other:?}"),
            }
            let o = bin().arg("reduce").arg(&out).output().unwrap();
            assert_eq!(o.status.code(), Some(2), "{case}: {}", stderr(&o));
            let e = stderr(&o);
            assert!(
                e.contains(&format!("{} ", target.display()))
                    && e.contains(&format!(
                        "flapscape sweep SPEC --out {} --resume",
                        out.display()
                    )),
                "{case}: {e}"
            );
            let o = run(&spec, &out, &["--resume"]);
            assert_ok(&o);
            assert!(
                stderr(&o).contains(file),
                "{case}: the repair names it: {}",
                stderr(&o)
            );
            assert_same_arrays(&full, &out);
            assert!(store::read(&out, "rigid").is_ok(), "{case}");
        }
    }
    // The export and the plot of a tampered store write nothing.
    let out = d.path().join("t1");
    fs::remove_file(out.join("rigid/yaw/c/0/0")).unwrap();
    let nc = d.path().join("t.nc");
    let o = bin()
        .args(["export", "--group", "rigid", "--netcdf"])
        .arg(&nc)
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success() && !nc.exists(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("rigid/yaw/c/0/0 is missing"),
        "{}",
        stderr(&o)
    );
}

/// 10¹⁰ cells in 2.5·10⁹ chunks of 4.
const HUGE: &str = r#"{
  "freq": {"linspace": [100, 200, 4000]},
  "k0": {"logspace": [1, 4, 2500]},
  "kappa": {"linspace": [0.45, 0.55, 1000]},
  "steps": 48, "transient": 4, "average": 2
}"#;

/// Resident memory of process `pid` in bytes (Linux).
fn rss_bytes(pid: u32) -> u64 {
    let status = fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let line = status.lines().find(|l| l.starts_with("VmRSS:")).unwrap();
    let kb: u64 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
    kb * 1024
}

/// Issue 17: a 10¹⁰-cell sweep. `--dry-run` prints the plan (simulations,
/// chunks, an estimated time) and writes nothing; a real run starts
/// computing at once (no probe per chunk, no list of 2.5·10⁹ work units)
/// in bounded memory; a dry run of the started store counts its chunks.
#[test]
fn a_huge_grid_prints_its_plan_and_starts_at_once_in_bounded_memory() {
    let d = tempfile::tempdir().unwrap();
    let spec = spec_file(d.path(), "huge.json", HUGE);
    let out = d.path().join("huge");
    let dry = || {
        bin()
            .args(["sweep", "--backend", "cpu", "--chunk", "4", "--dry-run"])
            .arg(&spec)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap()
    };
    let o = dry();
    assert_ok(&o);
    assert!(!out.exists(), "--dry-run writes nothing");
    let e = stderr(&o);
    assert!(
        e.contains("plan: 10000000000 simulations (4000×2500×1000) in 2500000000 chunks of at most 4 cells; 0 chunks done before, 2500000000 to compute (10000000000 simulations); estimated ")
            && e.contains("calibrated: 4 simulations spread over the grid"),
        "{e}"
    );
    let mut child = bin()
        .args(["sweep", "--backend", "cpu", "--chunk", "4"])
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    let first = out.join(".flapscape/records/done/sweep-0000000000.json");
    while !first.exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "no chunk finished within a minute"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(500));
    let rss = rss_bytes(child.id());
    let _ = child.kill();
    child.wait().unwrap();
    assert!(rss < 200 << 20, "resident memory {} MiB", rss >> 20);
    let o = dry();
    assert_ok(&o);
    let e = stderr(&o);
    let done: u64 = e
        .split(" chunks done before")
        .next()
        .and_then(|s| s.rsplit(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{e}"));
    assert!(done >= 1, "{e}");
}

// ---- Metadata a reader can trust (issue 22 item 3) -------------------------

/// Words that mark a placeholder `long_name`.
const PLACEHOLDERS: [&str; 3] = ["summary field", "variable", "todo"];

/// A sweep with an operating point to find: every group a store can hold.
const SPEC_OP: &str = r#"{
  "freq": [80, 120, 160],
  "kappa": [0.45, 0.5, 0.55],
  "k0": [1, 2],
  "steps": 48, "transient": 4, "average": 2,
  "authority_ratio": true
}"#;

/// `dir/st`, swept in `precision` on the CPU, reduced with the operating
/// point (max L/D).
fn full_store(dir: &Path, precision: &str) -> PathBuf {
    let spec = spec_file(dir, "op.json", SPEC_OP);
    let out = dir.join("st");
    assert_ok(&run(&spec, &out, &["--precision", precision]));
    assert_ok(
        &bin()
            .args(["reduce", out.to_str().unwrap()])
            .args(["--operating-point", "max-lift-to-drag"])
            .output()
            .unwrap(),
    );
    out
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&fs::read(p).unwrap()).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Every array's `zarr.json` under `dir` (the hidden records left out).
fn array_metas(dir: &Path) -> Vec<(PathBuf, serde_json::Value)> {
    let mut out = Vec::new();
    for e in fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        if !p.is_dir() || name.starts_with('.') {
            continue;
        }
        let meta = p.join("zarr.json");
        if meta.is_file() {
            let m = json(&meta);
            if m["node_type"] == "array" {
                out.push((p.clone(), m));
                continue;
            }
        }
        out.extend(array_metas(&p));
    }
    out
}

/// Every stored variable and coordinate: a units attribute (coordinates of
/// labels: flags instead), a short long_name that is no placeholder, a
/// description; a status array whose flags name every code it holds; the
/// operating point's `edge` an int8 with flags; the fixed parameters as
/// scalar attributes on every group.
#[test]
fn every_stored_variable_has_a_true_short_name_units_and_a_description() {
    let d = tempfile::tempdir().unwrap();
    let out = full_store(d.path(), "f64");
    let metas = array_metas(&out);
    assert!(metas.len() > 40, "{} arrays", metas.len());
    for (p, m) in &metas {
        let a = &m["attributes"];
        let text = |k: &str| {
            a[k].as_str()
                .unwrap_or_else(|| panic!("{}: no {k}", p.display()))
        };
        let long = text("long_name");
        // A variable's fits a colourbar; a coordinate's an axis.
        let most = if a.get("spacing").is_some() { 52 } else { 32 };
        assert!(
            !long.is_empty() && long.chars().count() <= most,
            "{}: {long:?}",
            p.display()
        );
        for w in PLACEHOLDERS {
            assert!(
                !long.to_lowercase().contains(w),
                "{}: placeholder {long:?}",
                p.display()
            );
        }
        let description = text("description");
        assert!(
            description.len() > 12 && description != long,
            "{}: description {description:?}",
            p.display()
        );
        if a.get("flag_values").is_none() {
            text("units");
        }
    }
    // The operating point: edge is int8 with its flags, status lists 3.
    let op = out.join("reduced/operating_point");
    let edge = json(&op.join("edge/zarr.json"));
    assert_eq!(edge["data_type"], "int8");
    assert_eq!(
        edge["attributes"]["flag_values"],
        serde_json::json!([-1, 0, 1])
    );
    assert_eq!(
        edge["attributes"]["flag_meanings"],
        "low_edge inside high_edge"
    );
    let ds = store::read(&out, "reduced/operating_point").unwrap();
    let e = ds.var("edge").unwrap();
    assert!(
        e.data.iter().all(|&x| [-1.0, 0.0, 1.0].contains(&x)),
        "{:?}",
        e.data
    );
    assert_eq!(e.flags.len(), 3);
    for group in ["", "rigid", "reduced", "reduced/operating_point"] {
        let ds = store::read(&out, group).unwrap();
        let codes: Vec<u8> = store::STATUS_FLAGS.iter().map(|f| f.0).collect();
        for s in ds.status.iter() {
            assert!(codes.contains(s), "group {group:?}: status {s} has no flag");
        }
        assert_eq!(ds.attrs["fixed_mmax"], 18.0, "group {group:?}");
        assert_eq!(ds.attrs["fixed_mmax_units"], "uN m", "group {group:?}");
        assert_eq!(ds.attrs["fixed_steps"], 48.0, "group {group:?}");
        // An axis is not a fixed parameter.
        assert!(!ds.attrs.contains_key("fixed_k0"), "group {group:?}");
        for (name, v) in &ds.vars {
            assert!(!v.description.is_empty(), "{group}/{name}");
        }
    }
    let st = json(&op.join("status/zarr.json"));
    let values = st["attributes"]["flag_values"].as_array().unwrap().clone();
    let meanings: Vec<&str> = st["attributes"]["flag_meanings"]
        .as_str()
        .unwrap()
        .split(' ')
        .collect();
    assert_eq!(values.len(), meanings.len());
    let edge_at = meanings.iter().position(|m| *m == "edge").unwrap();
    assert_eq!(values[edge_at], 3);
    assert!(meanings.contains(&"symmetry_broken") && meanings.contains(&"inferred"));

    // The NetCDF export: the same names, units, descriptions, flags, and
    // the fixed parameters as numbers; the dimension order for MATLAB.
    let nc = d.path().join("op.nc");
    assert_ok(
        &bin()
            .args([
                "export",
                out.to_str().unwrap(),
                "--group",
                "reduced/operating_point",
                "--netcdf",
            ])
            .arg(&nc)
            .output()
            .unwrap(),
    );
    let mut r = netcdf3::FileReader::open(&nc).unwrap();
    let edge_codes = r.read_var_i32("edge").unwrap();
    let dsn = r.data_set();
    assert_eq!(
        dsn.get_var_attr_i32("edge", "flag_values").unwrap(),
        &[-1, 0, 1]
    );
    assert_eq!(edge_codes.len(), 2);
    for name in dsn.get_var_names() {
        let long = dsn
            .get_var_attr_as_string(&name, "long_name")
            .unwrap_or_default();
        let most = if dsn.get_var_attr(&name, "spacing").is_some() {
            52
        } else {
            32
        };
        assert!(
            !long.is_empty() && long.chars().count() <= most,
            "{name}: {long:?}"
        );
        for w in PLACEHOLDERS {
            assert!(!long.to_lowercase().contains(w), "{name}: {long:?}");
        }
        assert!(
            dsn.get_var_attr_as_string(&name, "description").is_some(),
            "{name}"
        );
        let flagged = dsn.get_var_attr_i32(&name, "flag_values").is_some();
        assert!(
            flagged || dsn.get_var_attr_as_string(&name, "units").is_some(),
            "{name}"
        );
    }
    assert_eq!(dsn.get_global_attr_f64("fixed_mmax").unwrap(), &[18.0]);
    assert_eq!(
        dsn.get_global_attr_as_string("fixed_mmax_units").unwrap(),
        "uN m"
    );
    let order = dsn.get_global_attr_as_string("dimension_order").unwrap();
    assert!(
        order.contains("MATLAB") && order.contains("reversed"),
        "{order}"
    );
    let sflags = dsn.get_var_attr_i32("status", "flag_values").unwrap();
    assert!(sflags.contains(&3) && sflags.contains(&4) && sflags.contains(&255));
}

/// A sweep in f32 (the SIMD lanes, what `auto` runs without a GPU) stores
/// float32 through gzip, and the values are the lanes' values bit for bit
/// (the in-memory run of the same spec on the same backend); an f64 sweep
/// stays float64, uncompressed. The identity records the layout, so an f32
/// store cannot be resumed in f64.
#[test]
fn f32_sweeps_store_gzip_float32_with_the_lanes_values_bit_for_bit() {
    let d = tempfile::tempdir().unwrap();
    let spec_path = spec_file(d.path(), "s.json", SPEC);
    let out = d.path().join("f32");
    assert_ok(&run(&spec_path, &out, &["--precision", "f32-simd"]));
    for name in ["yaw", "cycles", "rigid/lift", "settle_distance"] {
        let m = json(&out.join(name).join("zarr.json"));
        assert_eq!(m["data_type"], "float32", "{name}");
        let codecs: Vec<&str> = m["codecs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["name"].as_str().unwrap())
            .collect();
        assert_eq!(codecs, ["bytes", "gzip", "crc32c"], "{name}");
    }
    assert_eq!(json(&out.join("status/zarr.json"))["data_type"], "uint8");
    let spec = flapscape::sweep::spec::parse(SPEC).unwrap();
    let mut backend = flapscape::engine::open_backend(
        flapscape::engine::BackendChoice::Cpu,
        flapscape::reference::Precision::F32Simd,
    )
    .unwrap();
    let mem =
        flapscape::sweep::memory::run(&spec, backend.as_mut(), 1 << 15, &mut |_, _| {}).unwrap();
    for (group, want) in [("", &mem.sweep), ("rigid", mem.rigid.as_ref().unwrap())] {
        let got = store::read(&out, group).unwrap();
        assert_eq!(got.status, want.status, "{group}");
        for (name, v) in &want.vars {
            let g = &got.var(name).unwrap().data;
            for (a, b) in g.iter().zip(v.data.iter()) {
                assert_eq!(
                    (*b as f32) as f64,
                    *b,
                    "{group}/{name}: {b} is not an f32 value"
                );
                assert_eq!(
                    a.to_bits(),
                    b.to_bits(),
                    "{group}/{name}: stored {a}, computed {b}"
                );
            }
        }
    }
    // f64: float64, no gzip.
    let out64 = d.path().join("f64");
    assert_ok(&run(&spec_path, &out64, &["--precision", "f64"]));
    let m = json(&out64.join("yaw/zarr.json"));
    assert_eq!(m["data_type"], "float64");
    assert!(!m["codecs"].to_string().contains("gzip"));
    // The f32 store refuses an f64 resume, naming what differs.
    let o = run(&spec_path, &out, &["--precision", "f64", "--resume"]);
    assert_refused(&o, "storage");
}
