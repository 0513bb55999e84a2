//! Sweeps, reductions and `reproduce` end to end: the grid mapping, the
//! reducer on data with a known slope, crash safety, spec errors, agreement
//! with the reference integrator, exports read back by independent readers.
//! The store's failure cases (identity, shards, damaged chunks, kills) are
//! in `tests/store.rs`.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

mod common;
use common::CrashAfter;

use flapscape::dataset::{Coord, Dataset, Dim, Spacing, Variable};
use flapscape::engine::{Backend, CpuBackend};
use flapscape::params::{HingeKind, Numerics, Params, Transient};
use flapscape::reduce::{reduce_dir, Method};
use flapscape::reference::batch::run_scalar;
use flapscape::reference::Precision;
use flapscape::store;
use flapscape::summary::{Status, Summary};
use flapscape::sweep::grid::Grid;
use flapscape::sweep::spec::parse;
use flapscape::sweep::{self, Options};
use ndarray::{ArrayD, IxDyn};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flapscape"))
}

fn write_spec(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("spec.json");
    fs::write(&p, text).unwrap();
    p
}

/// Read an `.npy` with npyz (an independent reader of what we wrote).
fn npyz_f64(path: &Path) -> (Vec<u64>, Vec<f64>) {
    let f = npyz::NpyFile::new(std::io::BufReader::new(fs::File::open(path).unwrap())).unwrap();
    let shape = f.shape().to_vec();
    (shape, f.into_vec::<f64>().unwrap())
}

fn assert_ok(out: &Output) {
    assert!(
        out.status.success(),
        "exit {:?}\nstdout: {}\nstderr: {}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

const SMALL: &str = r#"{
  "freq": [100, 160],
  "kappa": {"linspace": [0.45, 0.55, 3]},
  "hinge": ["linear", "stop", "rigid"],
  "k0": {"logspace": [1, 4, 2]},
  "steps": 48, "transient": 4, "average": 2,
  "authority_ratio": true
}"#;

#[test]
fn grid_index_round_trip_matches_axis_values() {
    let s = parse(SMALL).unwrap();
    let g = Grid::new(&s);
    assert_eq!(g.shape(), vec![2, 3, 3, 2]);
    for flat in 0..g.len() {
        let idx = g.unravel(flat);
        assert_eq!(g.ravel(&idx), flat);
        let p = g.params(flat);
        assert_eq!(p.freq, [0.1, 0.16][idx[0]]);
        assert!((p.kappa - [0.45, 0.5, 0.55][idx[1]]).abs() < 1e-15);
        assert_eq!(
            p.hinge,
            [HingeKind::Linear, HingeKind::Stop, HingeKind::Rigid][idx[2]]
        );
        assert!((p.k0 - [1.0, 4.0][idx[3]]).abs() < 1e-12);
    }
    // Last axis fastest: cell 1 differs from cell 0 in k0 only.
    assert_eq!(g.params(1).k0, 4.0);
    assert_eq!(g.params(1).freq, 0.1);
    assert_eq!(g.rigid_twin().shape(), vec![2, 3]);
}

/// A synthetic finished sweep over (freq, kappa) with yaw = a(f)·(κ − ½),
/// odd about κ = ½ as MODEL.md §9 (an offset would make the cells
/// `symmetry_broken`, issue 24), written through the store API.
fn synthetic_sweep(
    dir: &Path,
    kappas: &[f64],
    slope: impl Fn(usize) -> f64,
    bad: Option<(usize, usize)>,
) {
    let freqs = [100.0, 150.0, 200.0];
    let dim = |name: &str, units: &str, v: &[f64]| Dim {
        name: name.into(),
        units: units.into(),
        long_name: name.into(),
        spacing: Spacing::List,
        coord: Coord::Number(v.to_vec()),
    };
    let mut ds = Dataset::new(vec![dim("freq", "Hz", &freqs), dim("kappa", "1", kappas)]);
    let shape = [freqs.len(), kappas.len()];
    let yaw = ArrayD::from_shape_fn(IxDyn(&shape), |i| slope(i[0]) * (kappas[i[1]] - 0.5));
    let ld = ArrayD::from_shape_fn(IxDyn(&shape), |i| 1.0 + i[0] as f64 + kappas[i[1]]);
    let status = ArrayD::from_shape_fn(IxDyn(&shape), |i| {
        if bad == Some((i[0], i[1])) {
            2u8
        } else {
            0
        }
    });
    // Error bars: 0.01 µN·m at κ index 0, 0.02 at index 1, …
    let yaw_err = ArrayD::from_shape_fn(IxDyn(&shape), |i| 0.01 * (1 + i[1]) as f64);
    for (name, data) in [("yaw", yaw), ("lift_to_drag", ld), ("yaw_err", yaw_err)] {
        ds.insert(name, Variable::new("1", name, "a test variable", data))
            .unwrap();
    }
    ds.set_status(status).unwrap();
    store::write_group(dir, "", &ds).unwrap();
}

fn values(ds: &Dataset, name: &str) -> Vec<f64> {
    ds.var(name).unwrap().data.iter().copied().collect()
}

#[test]
fn reducer_central_difference_on_known_slope() {
    let d = tempfile::tempdir().unwrap();
    synthetic_sweep(
        d.path(),
        &[0.45, 0.5, 0.55],
        |i| 2.0 - 3.0 * i as f64,
        Some((2, 0)),
    );
    let csv_path = d.path().join("table.csv");
    let r = reduce_dir(d.path(), Some(&csv_path)).unwrap();
    assert_eq!(r.kappa.method, Method::CentralDifference);
    assert_eq!(r.shape, vec![3]);
    let red = store::read(d.path(), "reduced").unwrap();
    assert_eq!(red.dim_names(), vec!["freq"]);
    let a = values(&red, "authority");
    assert!((a[0] - 2.0).abs() < 1e-12, "{a:?}");
    assert!((a[1] + 1.0).abs() < 1e-12, "{a:?}");
    assert!(a[2].is_nan(), "a diverged contributor must give NaN");
    let ld = values(&red, "lift_to_drag");
    assert!((ld[1] - 2.5).abs() < 1e-12);
    // The bars add through the κ rule: (0.01 + 0.03)/(2·0.05) = 0.4.
    let ae = values(&red, "authority_err");
    assert!(
        (ae[0] - 0.4).abs() < 1e-12 && (ae[1] - 0.4).abs() < 1e-12,
        "{ae:?}"
    );
    assert!(ae[2].is_nan());
    let mask: Vec<u8> = red.status.iter().copied().collect();
    assert_eq!(mask, vec![0, 0, Status::Diverged as u8]);
    assert_eq!(r.counts.diverged, 1);
    let csv = fs::read_to_string(&csv_path).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(
        rows[0],
        [
            "freq",
            "authority",
            "authority_err",
            "lift_to_drag",
            "trim_yaw",
            "status"
        ]
    );
    assert_eq!(rows.len(), 4);
    assert!(
        (rows[1][1].parse::<f64>().unwrap() - 2.0).abs() < 1e-12,
        "{csv}"
    );
    assert_eq!(rows[3][1], "NaN");
    assert_eq!(rows[3][5], "diverged");
}

#[test]
fn reducer_least_squares_on_known_slope() {
    let d = tempfile::tempdir().unwrap();
    synthetic_sweep(d.path(), &[0.3, 0.4, 0.6, 0.7], |i| 0.5 + i as f64, None);
    let r = reduce_dir(d.path(), None).unwrap();
    assert_eq!(r.kappa.method, Method::LeastSquares);
    let red = store::read(d.path(), "reduced").unwrap();
    let a = values(&red, "authority");
    for (i, v) in a.iter().enumerate() {
        assert!((v - (0.5 + i as f64)).abs() < 1e-12, "{a:?}");
    }
    assert!(
        !red.vars.contains_key("lift_to_drag"),
        "0.5 is not on the axis"
    );
}

#[test]
fn reducer_rejects_asymmetric_kappa() {
    let d = tempfile::tempdir().unwrap();
    synthetic_sweep(d.path(), &[0.4, 0.5, 0.7], |_| 1.0, None);
    let out = bin().arg("reduce").arg(d.path()).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not symmetric about 0.5"));
}

#[test]
fn spec_errors_exit_2_and_name_the_key() {
    let d = tempfile::tempdir().unwrap();
    for (text, needle) in [
        (r#"{"freq": 120, "kapa": [0.4, 0.6]}"#, "`kapa`"),
        (r#"{"kappa": []}"#, "`kappa`: empty axis"),
        (r#"{"k0": {"linspace": [1, 2, 0]}}"#, "`k0`: empty axis"),
        (r#"{"kappa": 0.5, "freq": [100, 1e999]}"#, "`freq`"),
        (r#"{"freq": [100, -20]}"#, "`freq` = -20"),
        (r#"{"stop": {"linspace": [30, 200, 3]}}"#, "`stop` = 200°"),
        (r#"{"kappa": [0.5, 1.0]}"#, "`kappa` = 1"),
    ] {
        let spec = write_spec(d.path(), text);
        let out = bin()
            .args(["sweep", "--backend", "cpu", spec.to_str().unwrap(), "--out"])
            .arg(d.path().join("never"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{text}: {err}");
        assert!(err.contains(needle), "{text}: {err}");
        assert!(
            !d.path().join("never").exists(),
            "no work may start: {text}"
        );
    }
}

/// Every file of the store's arrays (chunks and array metadata), by path;
/// not the group attributes (timings) nor `.flapscape/` (receipts).
fn read_all(dir: &Path) -> Vec<(String, Vec<u8>)> {
    read_all_files(dir)
}

/// Assert two stores hold byte-identical arrays (names first, for a short message).
fn assert_same_arrays(a: &Path, b: &Path) {
    let (x, y) = (read_all(a), read_all(b));
    let names = |v: &[(String, Vec<u8>)]| v.iter().map(|f| f.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(&x), names(&y), "the same files");
    for (f, g) in x.iter().zip(&y) {
        assert!(f.1 == g.1, "{} differs", f.0);
    }
}

fn read_all_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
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

#[test]
fn end_to_end_sweep_agrees_with_reference() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), SMALL);
    let out_dir = d.path().join("out");
    let out = bin()
        .args([
            "sweep",
            spec.to_str().unwrap(),
            "--backend",
            "cpu",
            "--chunk",
            "5",
            "--out",
        ])
        .arg(&out_dir)
        .output()
        .unwrap();
    assert_ok(&out);
    let ds = store::read(&out_dir, "").unwrap();
    assert_eq!(ds.shape(), vec![2, 3, 3, 2]);
    assert_eq!(ds.dim_names(), vec!["freq", "kappa", "hinge", "k0"]);
    assert_eq!(ds.attrs["status_counts"]["total"], 36);
    assert_eq!(ds.dims[0].units, "Hz");
    assert_eq!(ds.dims[3].units, "uN m rad-1");
    assert_eq!(ds.var("yaw").unwrap().units, "uN m");
    let rigid = store::read(&out_dir, "rigid").unwrap();
    assert_eq!(rigid.shape(), vec![2, 3]);
    // Exports, read back by independent readers: NetCDF with netcdf3,
    // .npy with npyz.
    let nc = d.path().join("sweep.nc");
    let npy = d.path().join("npy");
    assert_ok(
        &bin()
            .arg("export")
            .arg(&out_dir)
            .arg("--netcdf")
            .arg(&nc)
            .arg("--npy")
            .arg(&npy)
            .output()
            .unwrap(),
    );
    let mut r = netcdf3::FileReader::open(&nc).unwrap();
    let nc_yaw = r.read_var_f64("yaw").unwrap();
    let nc_status = r.read_var_i32("status").unwrap();
    assert_eq!(r.read_var_f64("freq").unwrap(), vec![100.0, 160.0]);
    assert_eq!(r.read_var_i32("hinge").unwrap(), vec![0, 1, 2]);
    let dsn = r.data_set();
    assert_eq!(
        dsn.get_var_attr_as_string("hinge", "flag_meanings")
            .unwrap(),
        "linear stop rigid"
    );
    assert_eq!(
        dsn.get_var_attr_as_string("k0", "units").unwrap(),
        "uN m rad-1"
    );
    assert_eq!(
        dsn.get_var("yaw").unwrap().dim_names(),
        vec!["freq", "kappa", "hinge", "k0"]
    );
    r.close();
    let (shape, yaw) = npyz_f64(&npy.join("yaw.npy"));
    assert_eq!(shape, vec![2, 3, 3, 2]);
    assert_eq!(yaw, nc_yaw, "the two exports hold the same numbers");
    let (_, lift) = npyz_f64(&npy.join("lift.npy"));
    let status: Vec<u8> = npyz::NpyFile::new(&fs::read(npy.join("status.npy")).unwrap()[..])
        .unwrap()
        .into_vec()
        .unwrap();
    assert_eq!(
        status.iter().map(|&s| s as i32).collect::<Vec<_>>(),
        nc_status
    );
    let from_store: Vec<f64> = ds.var("yaw").unwrap().data.iter().copied().collect();
    assert_eq!(from_store, yaw);
    let num = Numerics {
        steps: flapscape::params::Steps::Fixed(48),
        transient: Transient::Fixed(4),
        average: 2,
        ..Numerics::default()
    };
    // The exported numbers against the reference integrator.
    let mut flat = 0;
    for f in [0.1, 0.16] {
        for k in [0.45, 0.5, 0.55] {
            for h in [HingeKind::Linear, HingeKind::Stop, HingeKind::Rigid] {
                for k0 in [1.0, 4.0] {
                    let p = Params {
                        freq: f,
                        kappa: k,
                        hinge: h,
                        k0,
                        ..Params::default()
                    };
                    let s: Summary = run_scalar(&p, &num, Precision::F64);
                    assert!(
                        (yaw[flat] - s.yaw).abs() <= 1e-12 * s.yaw.abs().max(1e-3),
                        "cell {flat}"
                    );
                    assert!((lift[flat] - s.lift).abs() <= 1e-12 * s.lift.abs().max(1e-3));
                    assert_eq!(status[flat], s.status as u8);
                    flat += 1;
                }
            }
        }
    }
    // Rigid twins equal the rigid cells of the sweep itself.
    let ryaw: Vec<f64> = rigid.var("yaw").unwrap().data.iter().copied().collect();
    for i in 0..2 {
        for j in 0..3 {
            let in_sweep = yaw[((i * 3 + j) * 3 + 2) * 2];
            assert_eq!(ryaw[i * 3 + j], in_sweep);
        }
    }
    // Rigid authority > 0 at 100–160 Hz (MODEL.md §9): yaw(0.55) > yaw(0.45).
    for i in 0..2 {
        let cell = |j: usize| yaw[((i * 3 + j) * 3 + 2) * 2];
        assert!(cell(2) > cell(0) + 0.5, "{} {}", cell(0), cell(2));
    }
    // Reducing twice is harmless: the sweep's own arrays stay as they were.
    for _ in 0..2 {
        assert_ok(&bin().arg("reduce").arg(&out_dir).output().unwrap());
    }
    let again = store::read(&out_dir, "").unwrap();
    assert_eq!(again.vars, ds.vars);
    assert!(again
        .var("lift_to_drag")
        .unwrap()
        .data
        .iter()
        .all(|v| v.is_finite()));
    // Heatmaps: the default field is the authority ratio over freq × k0.
    let out = bin()
        .arg("plot")
        .arg(&out_dir)
        .args(["--at", "hinge=linear"])
        .output()
        .unwrap();
    assert_ok(&out);
    let listed = String::from_utf8_lossy(&out.stdout);
    assert!(
        listed.contains("authority_ratio-freq-k0-hinge=linear.png"),
        "{listed}"
    );
    let plots = d.path().join("out.plots");
    let png = plots.join("authority_ratio-freq-k0-hinge=linear.png");
    assert_eq!(&fs::read(&png).unwrap()[1..4], b"PNG");
    assert!(plots
        .join("authority_ratio-freq-k0-hinge=linear.svg")
        .exists());
    let out = bin()
        .arg("plot")
        .arg(&out_dir)
        .args(["--field", "yaw", "--at", "kappa=0.46", "--at", "hinge=stop"])
        .output()
        .unwrap();
    assert_ok(&out);
    assert!(String::from_utf8_lossy(&out.stderr).contains("kappa = 0.45"));
    // Hatching: every ok cell's yaw_err exceeds 0, none exceeds 1e9.
    let svg_of = |hatch: &str| {
        let plots = d.path().join(format!("hatch{hatch}"));
        assert_ok(
            &bin()
                .arg("plot")
                .arg(&out_dir)
                .args([
                    "--field",
                    "yaw",
                    "--at",
                    "hinge=stop",
                    "--hatch-error",
                    hatch,
                ])
                .arg("--out")
                .arg(&plots)
                .output()
                .unwrap(),
        );
        let svg = fs::read_dir(&plots)
            .unwrap()
            .map(|e| e.unwrap().path())
            .find(|p| p.extension().is_some_and(|x| x == "svg"))
            .unwrap();
        fs::read_to_string(svg).unwrap()
    };
    assert!(
        svg_of("0").contains("hatched: error bar yaw_err"),
        "hatched cells noted"
    );
    assert!(!svg_of("1e9").contains("hatched:"));
    let out = bin()
        .arg("plot")
        .arg(&out_dir)
        .args(["--at", "hinge=soft"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("`hinge`"));
    let red = store::read(&out_dir, "reduced").unwrap();
    assert_eq!(red.shape(), vec![2, 3, 2]);
    let ratio = values(&red, "authority_ratio");
    let ratio_err = values(&red, "authority_ratio_err");
    let a = values(&red, "authority");
    let a_err = values(&red, "authority_err");
    // The rigid hinge row of the ratio is exactly 1 where the cell is ok,
    // and its bar is first order in both (equal) bars: 2·δA/|A|.
    for i in 0..2 {
        for l in 0..2 {
            let k = (i * 3 + 2) * 2 + l;
            assert!((ratio[k] - 1.0).abs() < 1e-12, "{}", ratio[k]);
            let want = 2.0 * a_err[k] / a[k].abs();
            assert!(
                (ratio_err[k] - want).abs() <= 1e-12 * want,
                "{} vs {want}",
                ratio_err[k]
            );
            assert!(
                ratio_err[k] > 0.0 && ratio_err[k] < 1e-2,
                "{}",
                ratio_err[k]
            );
        }
    }
}

#[test]
fn interrupted_then_resumed_sweep_gives_identical_arrays() {
    let d = tempfile::tempdir().unwrap();
    let spec_path = write_spec(d.path(), SMALL);
    let full = d.path().join("full");
    assert_ok(
        &bin()
            .args([
                "sweep",
                "--backend",
                "cpu",
                spec_path.to_str().unwrap(),
                "--chunk",
                "7",
                "--out",
            ])
            .arg(&full)
            .output()
            .unwrap(),
    );

    // Crash after 3 chunks, leave a half-written temporary chunk file, then
    // resume with a different --chunk (ignored: the store's size is kept).
    let part = d.path().join("part");
    let spec = parse(SMALL).unwrap();
    let mut crashing = CrashAfter {
        inner: CpuBackend {
            precision: Precision::F64,
        },
        calls: 0,
        batches: 3,
        name: "cpu: crashing after 3 batches",
    };
    let opts = Options {
        chunk: 7,
        resume: false,
        shard: None,
    };
    let e = sweep::run(&spec, &part, &mut crashing, &opts, &mut |_, _| {}).unwrap_err();
    assert!(e.to_string().contains("simulated crash"));
    let receipts: Vec<_> = fs::read_dir(part.join(".flapscape/records/done"))
        .unwrap()
        .collect();
    assert_eq!(receipts.len(), 3, "finished chunks are kept");
    fs::create_dir_all(part.join("yaw/c/1/0/0")).unwrap();
    fs::write(part.join("yaw/c/1/0/0/0.123.0.tmp"), b"half a chunk").unwrap();
    assert!(
        matches!(
            store::read(&part, ""),
            Err(store::StoreError::Unfinished { .. })
        ),
        "an unfinished store is not read"
    );
    // Resuming on another kind of backend is refused (it would mix precisions).
    let mut other = CrashAfter {
        inner: CpuBackend {
            precision: Precision::F32,
        },
        calls: 0,
        batches: 100,
        name: "gpu: pretend",
    };
    let resume = Options {
        chunk: 7,
        resume: true,
        shard: None,
    };
    let e = sweep::run(&spec, &part, &mut other, &resume, &mut |_, _| {}).unwrap_err();
    assert!(
        e.to_string().contains("arithmetic: stored \"cpu_f64\""),
        "{e}"
    );
    assert_eq!(other.batches, 100, "no work was done");
    // Without --resume the directory is refused.
    let out = bin()
        .args([
            "sweep",
            "--backend",
            "cpu",
            spec_path.to_str().unwrap(),
            "--out",
        ])
        .arg(&part)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--resume"));
    // Nor may the resumed half use other CPU arithmetic.
    let out = bin()
        .args([
            "sweep",
            "--backend",
            "cpu",
            "--precision",
            "f32x8",
            spec_path.to_str().unwrap(),
            "--resume",
            "--out",
        ])
        .arg(&part)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("cpu_f64") && err.contains("cpu_f32x8"),
        "{err}"
    );
    let out = bin()
        .args([
            "sweep",
            "--backend",
            "cpu",
            spec_path.to_str().unwrap(),
            "--resume",
            "--chunk",
            "3",
            "--out",
        ])
        .arg(&part)
        .output()
        .unwrap();
    assert_ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("resume: 3 of"), "{err}");
    let ds = store::read(&part, "").unwrap();
    assert_eq!(ds.attrs["timings"]["resumed"], true);
    // Chunks of ≤ 7 cells over (2, 3, 3, 2) are (1, 1, 3, 2): the first
    // three held 18 cells.
    assert_eq!(ds.attrs["timings"]["simulated"], 36 + 6 - 18);
    assert!(read_all(&full).len() > 24);
    assert_same_arrays(&full, &part);
}

#[test]
fn killed_child_then_resumed_sweep_gives_identical_arrays() {
    let d = tempfile::tempdir().unwrap();
    // ~3000 default-resolution simulations: long enough to be killed mid-way.
    let text = r#"{"freq": {"linspace": [80, 250, 30]}, "k0": {"logspace": [0.5, 5, 50]}, "kappa": [0.45, 0.55]}"#;
    let spec_path = write_spec(d.path(), text);
    let killed = d.path().join("killed");
    let mut child = bin()
        .args([
            "sweep",
            "--backend",
            "cpu",
            spec_path.to_str().unwrap(),
            "--chunk",
            "40",
            "--out",
        ])
        .arg(&killed)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    loop {
        let n = fs::read_dir(killed.join(".flapscape/records/done"))
            .map(|it| it.count())
            .unwrap_or(0);
        if n >= 3 || t0.elapsed() > Duration::from_secs(120) {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    let out = bin()
        .args([
            "sweep",
            "--backend",
            "cpu",
            spec_path.to_str().unwrap(),
            "--resume",
            "--out",
        ])
        .arg(&killed)
        .output()
        .unwrap();
    assert_ok(&out);
    let run_full = |name: &str, chunk: &str| {
        let dir = d.path().join(name);
        assert_ok(
            &bin()
                .args([
                    "sweep",
                    "--backend",
                    "cpu",
                    spec_path.to_str().unwrap(),
                    "--chunk",
                    chunk,
                    "--out",
                ])
                .arg(&dir)
                .output()
                .unwrap(),
        );
        dir
    };
    let full = run_full("full", "40");
    // Another chunk size cuts other files but holds the same numbers.
    let coarse = run_full("coarse", "1000");
    assert_eq!(
        store::read(&coarse, "").unwrap().vars,
        store::read(&full, "").unwrap().vars
    );
    assert_same_arrays(&full, &killed);
    let ds = store::read(&killed, "").unwrap();
    assert_eq!(ds.attrs["status_counts"]["total"], 3000);
    assert_eq!(ds.shape(), vec![30, 50, 2]);
}

#[test]
fn reproduce_quick_writes_figures_and_known_numbers() {
    let d = tempfile::tempdir().unwrap();
    let out = bin()
        .args(["reproduce", "--quick", "--backend", "cpu", "--out"])
        .arg(d.path())
        .output()
        .unwrap();
    assert_ok(&out);
    for stem in [
        "fig2_coefficients",
        "fig3_torque_vs_kappa",
        "fig4_lift_to_drag_authority",
        "fig5_authority_vs_freq",
        "fig7_torque_vs_kappa_3d",
        "fig_design_map_linear",
        "fig_design_map_stop",
    ] {
        for ext in ["png", "svg"] {
            let p = d.path().join(format!("{stem}.{ext}"));
            assert!(
                fs::metadata(&p).unwrap().len() > 5_000,
                "{p:?} is too small"
            );
        }
    }
    let png = fs::read(d.path().join("fig5_authority_vs_freq.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let s: serde_json::Value =
        serde_json::from_slice(&fs::read(d.path().join("summary.json")).unwrap()).unwrap();
    let num = |p: &str| s.pointer(p).and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
    // MODEL.md §8 facts.
    assert!((num("/fig2/psi_star_deg") - 71.07).abs() < 0.01);
    assert!((num("/fig2/max_lift_to_drag") - 1.5435).abs() < 1e-4);
    // The κ-slope reverses in a band containing the max-L/D speed.
    let (lo, hi, v) = (
        num("/fig4/reversal_band_u/0"),
        num("/fig4/reversal_band_u/1"),
        num("/fig2/v_star"),
    );
    assert!(lo < v && v < hi, "{lo} {v} {hi}");
    assert!(num("/fig3/slope_constant_cd") < 0.0 && num("/fig3/slope_passive") > 0.0);
    // Fig. 7 is drawn at the operating point; tests/reproduce.rs checks
    // its numbers against the committed summary.
    assert_eq!(
        s.pointer("/fig7/criterion"),
        Some(&"max_lift_to_drag".into())
    );
    assert_eq!(
        s.pointer("/fig5/rigid_authority_positive_50_300_hz"),
        Some(&true.into())
    );
    assert_eq!(num("/design_map/simulations"), 180.0);
    assert_eq!(num("/design_map/rigid_twins"), 18.0);
    let csv = fs::read_to_string(d.path().join("fig5_authority_vs_freq.csv")).unwrap();
    assert!(
        csv.starts_with("freq_hz,stop_30deg,stop_60deg,stop_90deg,linear,rigid\n50,"),
        "{csv}"
    );
}

/// Issue 17: a chunk whose every cell diverges (0.5 Hz drives the wing
/// far past any stop) is data like any other, on every backend, through a
/// plain run, shards and resumes. zarrs skips a chunk equal to the fill
/// value (NaN) unless told not to; the store then had no file for it.
#[test]
fn a_chunk_of_only_diverged_cells_is_written_read_back_and_resumed() {
    let spec = parse(r#"{"freq": [0.5, 120], "k0": [1, 2]}"#).unwrap();
    let mut backends: Vec<(&str, Box<dyn Backend>)> = vec![
        (
            "f64",
            Box::new(CpuBackend {
                precision: Precision::F64,
            }),
        ),
        (
            "f32x8",
            Box::new(CpuBackend {
                precision: Precision::F32Simd,
            }),
        ),
    ];
    match sweep::backend_for(
        flapscape::engine::BackendChoice::Gpu,
        Precision::F64,
        &mut |_| {},
    ) {
        Ok(b) => backends.push(("gpu", b)),
        Err(e) if std::env::var("FLAPSCAPE_REQUIRE_GPU").as_deref() == Ok("1") => {
            panic!("FLAPSCAPE_REQUIRE_GPU=1 but no GPU backend: {e}")
        }
        Err(e) => eprintln!("skipping the GPU backend: {e}"),
    }
    let d = tempfile::tempdir().unwrap();
    for (name, mut b) in backends {
        let mut run = |dir: &Path, resume, shard| {
            let opts = Options {
                chunk: 2,
                resume,
                shard,
            };
            sweep::run(&spec, dir, b.as_mut(), &opts, &mut |_, _| {}).unwrap()
        };
        let whole = d.path().join(name);
        let r = run(&whole, false, None);
        assert_eq!(r.sweep.counts.diverged, 2, "{name}: {:?}", r.sweep.counts);
        assert_eq!(r.sweep.counts.ok + r.sweep.counts.not_periodic, 2, "{name}");
        // Chunk 0 (freq 0.5 Hz, both k0) has a file per array, all NaN.
        for f in Summary::FIELDS.iter().map(|f| f.name).chain(["status"]) {
            assert!(whole.join(f).join("c/0/0").is_file(), "{name}: {f}/c/0/0");
        }
        let ds = store::read(&whole, "").unwrap();
        let status: Vec<u8> = ds.status.iter().copied().collect();
        assert_eq!(&status[..2], &[Status::Diverged as u8; 2], "{name}");
        let lift = values(&ds, "lift");
        assert!(lift[..2].iter().all(|v| v.is_nan()), "{name}: {lift:?}");
        assert!(lift[2..].iter().all(|v| v.is_finite()), "{name}: {lift:?}");
        // Shard 0 of 2 computes only the diverged chunk; the resume adds the
        // other and finishes to the same bytes; a second resume verifies.
        let sharded = d.path().join(format!("{name}-sharded"));
        run(&sharded, false, Some(sweep::Shard { index: 0, count: 2 }));
        let r = run(&sharded, true, None);
        assert_eq!((r.chunks_before, r.chunks_computed), (1, 1), "{name}");
        assert_same_arrays(&whole, &sharded);
        let r = run(&sharded, true, None);
        assert!(
            r.recomputed.is_empty() && r.chunks_computed == 0,
            "{name}: {r:?}"
        );
        assert_same_arrays(&whole, &sharded);
    }
}
