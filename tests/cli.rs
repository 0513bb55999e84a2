//! The `flapscape` binary, run as a user would.

use std::process::{Command, Output};

/// Run the binary; no run may end in a panic (exit status 101).
fn flapscape(args: &[&str]) -> Output {
    let o = Command::new(env!("CARGO_BIN_EXE_flapscape"))
        .args(args)
        .output()
        .expect("the binary runs");
    assert_ne!(
        o.status.code(),
        Some(101),
        "flapscape {args:?} panicked: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Bad input: exit status 2, the field named on stderr, no panic.
macro_rules! rejects {
    ($name:ident, $field:expr, [$($arg:expr),*]) => {
        #[test]
        fn $name() {
            let o = flapscape(&["simulate", "--backend", "cpu", $($arg),*]);
            let err = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "stderr: {err}");
            assert!(err.contains($field), "stderr must name {}: {err}", $field);
            assert!(!err.contains("panicked"), "{err}");
            assert!(stdout(&o).is_empty());
        }
    };
}

rejects!(rejects_zero_frequency, "freq", ["--freq", "0"]);
rejects!(rejects_nan_frequency, "freq", ["--freq", "nan"]);
rejects!(rejects_kappa_one, "kappa", ["--kappa", "1"]);
rejects!(rejects_kappa_zero, "kappa", ["--kappa", "0"]);
rejects!(rejects_negative_k0, "k0", ["--k0", "-1"]);
rejects!(rejects_stop_at_180, "stop", ["--stop", "180"]);
rejects!(rejects_stop_at_zero, "stop", ["--stop", "0"]);
rejects!(
    rejects_stop_ratio_below_one,
    "stop_ratio",
    ["--stop", "40", "--stop-ratio", "0.5"]
);
rejects!(
    rejects_zero_stop_width,
    "stop_width",
    ["--stop", "40", "--stop-width", "0"]
);
rejects!(rejects_infinite_mmax, "mmax", ["--mmax", "inf"]);
rejects!(rejects_zero_kt, "kt", ["--kt", "0"]);
rejects!(rejects_negative_crd, "crd", ["--crd", "-0.1"]);
rejects!(
    rejects_nan_root_offset,
    "root_offset",
    ["--root-offset", "nan"]
);
rejects!(rejects_zero_area, "area", ["--area", "0"]);
rejects!(rejects_negative_span, "span", ["--span", "-15"]);
rejects!(
    rejects_zero_stroke_inertia,
    "inertia_stroke",
    ["--inertia-stroke", "0"]
);
rejects!(
    rejects_zero_pitch_inertia,
    "inertia_pitch",
    ["--inertia-pitch", "0"]
);
rejects!(
    rejects_singular_mass_matrix,
    "inertia_cross",
    ["--inertia-cross", "4"]
);
rejects!(rejects_few_steps, "steps", ["--steps", "4"]);
rejects!(rejects_zero_average, "average", ["--average", "0"]);
rejects!(
    rejects_negative_transient,
    "transient",
    ["--transient", "-1"]
);

#[test]
fn simulate_json_has_every_summary_field_in_model_units() {
    let o = flapscape(&[
        "simulate",
        "--backend",
        "cpu",
        "--hinge",
        "stop",
        "--stop",
        "40",
        "--kappa",
        "0.45",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in [
        "lift",
        "drag_abs",
        "lift_to_drag",
        "yaw",
        "phi_pp",
        "phi_mean",
        "psi_max",
        "psi_abs_mean",
        "power",
        "periodicity",
        "status",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["status"], "ok");
    // Radians in JSON: ψ stays below the 40° stop plus a few degrees of overshoot.
    let psi_max = v["psi_max"].as_f64().unwrap();
    assert!(psi_max > 0.5 && psi_max < 50f64.to_radians(), "{psi_max}");
    // §9: yaw = −2 k_t φ̄ with the default k_t = 36.
    let (yaw, phi_mean) = (v["yaw"].as_f64().unwrap(), v["phi_mean"].as_f64().unwrap());
    assert!((yaw + 72.0 * phi_mean).abs() < 1e-4, "{yaw} {phi_mean}");
    assert!(yaw < 0.0, "κ < 0.5 makes negative yaw on the left wing");
}

#[test]
fn stop_alone_implies_stop_hinge_and_text_report_has_units() {
    let o = flapscape(&[
        "simulate",
        "--backend",
        "cpu",
        "--stop",
        "40",
        "--kappa",
        "0.45",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("stop hinge at 40.0°"), "{text}");
    for unit in ["µN·m", "mN", "°", "mW", "status"] {
        assert!(text.contains(unit), "missing {unit} in {text}");
    }
}

#[test]
fn trace_writes_the_averaged_cycles() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trace.csv");
    let o = flapscape(&[
        "simulate",
        "--backend",
        "cpu",
        "--steps",
        "64",
        "--transient",
        "6",
        "--average",
        "2",
        "--trace",
        path.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(&path).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert_eq!(header, "t_ms,phi_rad,psi_rad,dphi_rad_per_ms,dpsi_rad_per_ms,m_act_uNm,lift_mN,drag_mN,yaw_moment_uNm");
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 2 * 64);
    // Time runs over two periods of 1/120 s = 8.333 ms; M_act starts at +M_max.
    let last_t = rows.last().unwrap()[0];
    assert!(
        (last_t - (2.0 * 1000.0 / 120.0 - 1000.0 / 120.0 / 64.0)).abs() < 1e-9,
        "{last_t}"
    );
    assert!((rows[0][5] - 18.0).abs() < 1e-12);
}

#[test]
fn quasi_steady_json_at_max_lift_to_drag_speed() {
    let o = flapscape(&["quasi-steady", "--speed", "1.3936", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!((v["psi"].as_f64().unwrap().to_degrees() - 71.07).abs() < 0.05);
    assert!((v["lift_to_drag"].as_f64().unwrap() - 1.5435).abs() < 1e-3);
    assert!(v["authority_ratio"].as_f64().unwrap() < 0.0);
    assert!(v["cl"].as_f64().is_some() && v["cd"].as_f64().is_some());
}

#[test]
fn quasi_steady_rejects_negative_speed() {
    let o = flapscape(&["quasi-steady", "--speed", "-1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("speed"));
}

/// Issue 23's "done when": `simulate --aero dickinson1999 --cop moving
/// --added-mass` runs on every backend, and the GPU (and the f32 SIMD
/// lanes) agree with the f64 reference. Without an adapter the GPU run is
/// skipped with a line, unless FLAPSCAPE_REQUIRE_GPU=1.
#[test]
fn every_model_option_runs_on_every_backend() {
    let options = ["--aero", "dickinson1999", "--cop", "moving", "--added-mass"];
    let run = |backend: &[&str]| {
        let mut args = vec!["simulate", "--kappa", "0.45", "--json"];
        args.extend(options);
        args.extend(backend);
        flapscape(&args)
    };
    let value = |o: &Output| -> serde_json::Value {
        assert!(o.status.success(), "{}", stderr(o));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let reference = value(&run(&["--backend", "cpu", "--precision", "f64"]));
    let yaw = reference["yaw"].as_f64().unwrap();
    // The options keep the sign convention: κ < 0.5 gives negative yaw.
    assert!(yaw < 0.0 && yaw > -2.0, "{yaw}");
    let drag = reference["drag_abs"].as_f64().unwrap();
    let mut others = vec![(
        "cpu f32-simd",
        run(&["--backend", "cpu", "--precision", "f32-simd"]),
    )];
    let gpu = run(&["--backend", "gpu"]);
    if gpu.status.success() || std::env::var("FLAPSCAPE_REQUIRE_GPU").as_deref() == Ok("1") {
        others.push(("gpu", gpu));
    } else {
        eprintln!("SKIPPED GPU (no adapter): {}", stderr(&gpu));
    }
    for (name, o) in &others {
        let v = value(o);
        for (k, scale) in [("yaw", drag * 15.0), ("lift", drag), ("drag_abs", drag)] {
            let (a, b) = (v[k].as_f64().unwrap(), reference[k].as_f64().unwrap());
            assert!((a - b).abs() < 1e-4 * scale, "{name} {k}: {a} vs f64 {b}");
        }
    }
}

/// README.md's parameter table is the one in `src/params.rs`, verbatim.
#[test]
fn readme_lists_the_parameter_table() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let table = flapscape::params::markdown_table();
    assert!(
        readme.contains(&table),
        "README.md's parameter table is stale; replace it with:\n{table}"
    );
}

// ---- Outputs never clobber (issue 17) -------------------------------------

/// A finished, reduced sweep of 2 × 3 cells in `dir/demo`.
fn demo_store(dir: &std::path::Path) -> std::path::PathBuf {
    let spec = dir.join("spec.json");
    std::fs::write(
        &spec,
        r#"{"freq": [100, 160], "kappa": [0.45, 0.5, 0.55], "steps": 48, "transient": 4, "average": 2}"#,
    )
    .unwrap();
    let demo = dir.join("demo");
    let d = demo.to_str().unwrap();
    let o = flapscape(&[
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        d,
        "--backend",
        "cpu",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = flapscape(&["reduce", d]);
    assert!(o.status.success(), "{}", stderr(&o));
    demo
}

/// Every file under `dir` with its bytes.
fn snapshot(dir: &std::path::Path) -> Vec<(std::path::PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(snapshot(&p));
        } else {
            out.push((p.clone(), std::fs::read(&p).unwrap()));
        }
    }
    out.sort();
    out
}

#[test]
fn outputs_inside_the_store_or_onto_an_input_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let demo = demo_store(dir.path());
    let d = demo.to_str().unwrap();
    let before = snapshot(&demo);
    let inside = |rel: &str| demo.join(rel).to_str().unwrap().to_string();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                "export".into(),
                d.into(),
                "--netcdf".into(),
                inside("zarr.json"),
            ],
            "--netcdf",
        ),
        (
            vec![
                "export".into(),
                d.into(),
                "--netcdf".into(),
                inside("yaw/new.nc"),
            ],
            "--netcdf",
        ),
        (
            vec!["export".into(), d.into(), "--npy".into(), inside("npy")],
            "--npy",
        ),
        (
            vec![
                "reduce".into(),
                d.into(),
                "--csv".into(),
                inside("yaw/zarr.json"),
            ],
            "--csv",
        ),
        (
            vec![
                "explore".into(),
                d.into(),
                "--html".into(),
                inside("status/zarr.json"),
            ],
            "--html",
        ),
        (
            vec!["explore".into(), d.into(), "--html".into(), d.into()],
            "--html",
        ),
        (
            vec!["plot".into(), d.into(), "--out".into(), inside("plots")],
            "--out",
        ),
    ];
    for (args, flag) in &cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = flapscape(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(flag) && err.contains("inside the store")
                || err.contains("is a directory"),
            "{args:?}: {err}"
        );
    }
    assert!(
        snapshot(&demo) == before,
        "a refused output changed the store"
    );
    // A path through a symbolic link into the store is inside it too.
    let link = dir.path().join("link");
    std::os::unix::fs::symlink(&demo, &link).unwrap();
    let via = link.join("zarr.json");
    let o = flapscape(&["export", d, "--netcdf", via.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(snapshot(&demo) == before);
    // Beside the store is fine.
    let nc = dir.path().join("demo.nc");
    let o = flapscape(&["export", d, "--netcdf", nc.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(&std::fs::read(&nc).unwrap()[..3], b"CDF");
}

/// Every command that writes an output file, told to write `out`
/// (`d`: a finished store).
fn every_writer<'a>(d: &'a str, out: &'a str) -> [Vec<&'a str>; 4] {
    [
        vec!["export", d, "--netcdf", out],
        vec!["reduce", d, "--csv", out],
        vec!["explore", d, "--html", out],
        vec![
            "simulate",
            "--backend",
            "cpu",
            "--steps",
            "32",
            "--transient",
            "2",
            "--average",
            "2",
            "--trace",
            out,
        ],
    ]
}

#[test]
fn special_files_are_written_through_and_never_replaced() {
    use std::os::unix::fs::FileTypeExt;
    let dir = tempfile::tempdir().unwrap();
    let demo = demo_store(dir.path());
    let d = demo.to_str().unwrap();
    // /dev/null stays a device for every writer.
    for args in every_writer(d, "/dev/null") {
        let o = flapscape(&args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        let ft = std::fs::metadata("/dev/null").unwrap().file_type();
        assert!(ft.is_char_device(), "{args:?} replaced /dev/null");
    }
    // A FIFO receives the file; it stays a FIFO.
    let fifo = dir.path().join("pipe.nc");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(fifo).unwrap())
    };
    let o = flapscape(&["export", d, "--netcdf", fifo.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let got = reader.join().unwrap();
    let file = dir.path().join("file.nc");
    let o = flapscape(&["export", d, "--netcdf", file.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        got,
        std::fs::read(&file).unwrap(),
        "the FIFO got the whole file"
    );
    assert!(std::fs::symlink_metadata(&fifo)
        .unwrap()
        .file_type()
        .is_fifo());
    // A link to /dev/stdout: the CSV goes to standard output, the link stays.
    let link = dir.path().join("out.csv");
    std::os::unix::fs::symlink("/dev/stdout", &link).unwrap();
    let o = flapscape(&["reduce", d, "--csv", link.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).starts_with("freq,"), "{}", stdout(&o));
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    // /dev/full: the error says the disk is full and names it, no temporary left.
    for args in every_writer(d, "/dev/full") {
        let o = flapscape(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains("/dev/full") && err.contains("No space left on device"),
            "{args:?}: {err}"
        );
        assert!(std::fs::metadata("/dev/full")
            .unwrap()
            .file_type()
            .is_char_device());
    }
    let tmps: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(tmps.is_empty(), "{tmps:?}");
}

#[test]
fn output_paths_that_name_no_file_are_refused_clearly() {
    let dir = tempfile::tempdir().unwrap();
    // `nonexist/..` has no file name (this panicked once).
    let o = flapscape(&[
        "simulate",
        "--backend",
        "cpu",
        "--steps",
        "32",
        "--transient",
        "2",
        "--average",
        "2",
        "--trace",
        "nonexist/..",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--trace nonexist/..: is a directory"),
        "{}",
        stderr(&o)
    );
    let demo = demo_store(dir.path());
    let file = dir.path().join("spec.json");
    // plot --out names a file: say so, not "File exists (os error 17)".
    let o = flapscape(&[
        "plot",
        demo.to_str().unwrap(),
        "--out",
        file.to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--out") && err.contains("not a directory"),
        "{err}"
    );
    assert!(!err.contains("os error 17"), "{err}");
}

/// A message that lists nothing where it means to list something, or names
/// an empty name: "one of " then nothing, "``", "()", "(groups: )".
fn names_nothing(msg: &str) -> Option<&'static str> {
    let msg = msg.replace("\"\" (the sweep)", "the sweep");
    for bad in ["``", "()", "(groups: )", "''", "\"\""] {
        if msg.contains(bad) {
            return Some(bad);
        }
    }
    for (i, _) in msg.match_indices("one of") {
        let rest = msg[i + "one of".len()..].trim_start_matches(' ');
        if rest.is_empty() || rest.starts_with([')', ';', ',', '.', '\n']) {
            return Some("one of (nothing)");
        }
    }
    None
}

#[test]
fn no_message_names_an_empty_set_or_an_empty_name() {
    assert_eq!(names_nothing("must be one of "), Some("one of (nothing)"));
    assert_eq!(names_nothing("group `` is not finished"), Some("``"));
    assert_eq!(names_nothing("one of a, b"), None);
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let e = empty.to_str().unwrap();
    // An unfinished store: one shard of two.
    let spec = dir.path().join("spec.json");
    std::fs::write(
        &spec,
        r#"{"freq": [100, 160], "kappa": [0.45, 0.5, 0.55], "steps": 48, "transient": 4, "average": 2}"#,
    )
    .unwrap();
    let half = dir.path().join("half");
    let h = half.to_str().unwrap();
    let s = spec.to_str().unwrap();
    let o = flapscape(&[
        "sweep",
        s,
        "--out",
        h,
        "--backend",
        "cpu",
        "--chunk",
        "3",
        "--shard",
        "0/2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let demo = demo_store(dir.path());
    let d = demo.to_str().unwrap();
    let cases: Vec<Vec<&str>> = vec![
        vec!["reduce", e],
        vec!["plot", e],
        vec!["export", e, "--netcdf", "/dev/null"],
        vec!["explore", e],
        vec!["reduce", h],
        vec!["plot", h],
        vec!["export", h, "--netcdf", "/dev/null"],
        vec!["explore", h, "--html", "/dev/null"],
        vec!["export", d, "--group", "nonsense", "--netcdf", "/dev/null"],
        vec!["plot", d, "--field", "nonsense"],
        vec!["plot", d, "--x", "nonsense"],
        vec!["plot", d, "--at", "hinge=nonsense"],
        vec!["sweep", s, "--out", s],
        vec!["slurm", s, "--out", h, "--tasks", "0", "--dry-run"],
        vec!["simulate", "--trace", ""],
    ];
    for args in &cases {
        let o = flapscape(args);
        assert_ne!(o.status.code(), Some(0), "{args:?} succeeded");
        let err = stderr(&o);
        assert!(!err.trim().is_empty(), "{args:?}: no message");
        if let Some(bad) = names_nothing(&err) {
            panic!("{args:?}: the message names nothing ({bad}): {err}");
        }
    }
}

// ---- Plot defaults (issue 22) ----------------------------------------------

/// A 2 × 2 × 3 sweep with κ as the third axis, in `dir/k3`.
fn kappa_third_store(dir: &std::path::Path) -> std::path::PathBuf {
    let spec = dir.join("k3.json");
    std::fs::write(
        &spec,
        r#"{"freq": [100, 160], "k0": [1, 2], "kappa": [0.45, 0.5, 0.6], "steps": 48, "transient": 4, "average": 2}"#,
    )
    .unwrap();
    let store = dir.join("k3");
    let o = flapscape(&[
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        store.to_str().unwrap(),
        "--backend",
        "cpu",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    store
}

/// The text of every `<text>` element of an SVG.
fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let body = t.split_once('>')?.1;
            Some(body.split_once("</text>")?.0.trim().to_string())
        })
        .collect()
}

/// Significant digits of every number in `text` (`8.375e-7` has 4).
fn max_significant_digits(text: &str) -> usize {
    let mut best = 0;
    for word in text.split(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-')) {
        let mantissa = word.split('e').next().unwrap_or("");
        let digits: String = mantissa.chars().filter(|c| c.is_ascii_digit()).collect();
        let sig = digits.trim_start_matches('0');
        let sig = if mantissa.contains('.') {
            sig
        } else {
            sig.trim_end_matches('0')
        };
        best = best.max(sig.len());
    }
    best
}

#[test]
fn yaw_never_defaults_to_the_symmetric_kappa() {
    let dir = tempfile::tempdir().unwrap();
    let store = kappa_third_store(dir.path());
    let s = store.to_str().unwrap();
    let o = flapscape(&["plot", s, "--field", "yaw"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(
        err.contains("slice kappa = 0.45 (default: the κ nearest 0.5 but not 0.5, where yaw is zero by symmetry"),
        "{err}"
    );
    assert!(
        stdout(&o).contains("yaw-freq-k0-kappa=0.45.svg"),
        "{}",
        stdout(&o)
    );
    // Other fields keep the middle value.
    let o = flapscape(&["plot", s, "--field", "lift"]);
    assert!(
        stderr(&o).contains("slice kappa = 0.5 (default: middle value"),
        "{}",
        stderr(&o)
    );
    // An explicit κ = 0.5 is honoured.
    let o = flapscape(&["plot", s, "--field", "yaw", "--at", "kappa=0.5"]);
    assert!(stdout(&o).contains("kappa=0.5.svg"), "{}", stdout(&o));
}

#[test]
fn at_outside_the_axis_is_refused_naming_its_range() {
    let dir = tempfile::tempdir().unwrap();
    let store = kappa_third_store(dir.path());
    let s = store.to_str().unwrap();
    for (at, needle) in [
        (
            "kappa=0.7",
            "--at kappa=0.7 lies outside the axis: kappa runs from 0.45 to 0.6 (3 values)",
        ),
        ("kappa=0.1", "kappa runs from 0.45 to 0.6 (3 values)"),
        (
            "freq=50",
            "--at freq=50 lies outside the axis: freq runs from 100 to 160 Hz (2 values)",
        ),
        ("freq=inf", "inf is not a number"),
    ] {
        let o = flapscape(&["plot", s, "--x", "k0", "--y", "kappa", "--at", at]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{at}: {err}");
        assert!(err.contains(needle), "{at}: {err}");
        assert!(stdout(&o).is_empty());
    }
    // Inside the axis, between grid values: the nearest.
    let o = flapscape(&["plot", s, "--x", "k0", "--y", "kappa", "--at", "freq=140"]);
    assert!(
        stderr(&o).contains("freq = 160 (from --at freq=140)"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn figure_notes_have_few_digits_and_units() {
    let dir = tempfile::tempdir().unwrap();
    let store = kappa_third_store(dir.path());
    let s = store.to_str().unwrap();
    // A threshold that hatches every cell (error bars are far above 1e-12).
    let o = flapscape(&[
        "plot",
        s,
        "--field",
        "yaw",
        "--hatch-error",
        "1.23456789e-12",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let svg_path = stdout(&o)
        .lines()
        .find(|l| l.ends_with(".svg"))
        .unwrap()
        .to_string();
    let texts = svg_texts(&std::fs::read_to_string(&svg_path).unwrap());
    let scale = texts
        .iter()
        .find(|t| t.starts_with("Colour scale ±"))
        .expect("a colour note");
    assert!(scale.contains(" µN·m ("), "{scale}");
    let hatch = texts
        .iter()
        .find(|t| t.starts_with("hatched:"))
        .expect("a hatch note");
    assert!(
        hatch.contains("yaw_err &gt; 1.235e-12 µN·m") || hatch.contains("yaw_err > 1.235e-12 µN·m"),
        "{hatch}"
    );
    for t in &texts {
        assert!(max_significant_digits(t) <= 4, "too many digits: {t}");
    }
}

#[test]
fn status_maps_get_a_categorical_legend() {
    let dir = tempfile::tempdir().unwrap();
    let store = kappa_third_store(dir.path());
    let o = flapscape(&["plot", store.to_str().unwrap(), "--field", "status"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let svg_path = stdout(&o)
        .lines()
        .find(|l| l.ends_with(".svg"))
        .unwrap()
        .to_string();
    let texts = svg_texts(&std::fs::read_to_string(&svg_path).unwrap());
    // One legend entry per status shown, with its cell count: 4 in all.
    let counted: u32 = texts
        .iter()
        .filter_map(|t| {
            let (name, n) = t.strip_suffix(')')?.split_once(" (")?;
            ["ok", "not_periodic", "diverged"]
                .contains(&name)
                .then(|| n.parse::<u32>().ok())?
        })
        .sum();
    assert_eq!(counted, 4, "{texts:?}");
    assert!(
        texts
            .iter()
            .any(|t| t.starts_with("Colours: one per category")),
        "{texts:?}"
    );
    assert!(
        !texts.iter().any(|t| t.starts_with("Colour scale")),
        "{texts:?}"
    );
}

// ---- The validated path is the default path (issue 22 item 4) ---------------

/// `validate` runs the SIMD lanes at the run-time level (the level
/// `FLAPSCAPE_SIMD` forces here) and holds them to the GPU's tolerances:
/// against the f32 twin and against f64.
#[test]
fn validate_checks_the_simd_lanes_auto_runs() {
    let o = Command::new(env!("CARGO_BIN_EXE_flapscape"))
        .args(["validate", "--n", "24", "--json"])
        .env("FLAPSCAPE_SIMD", "sse")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(
        (r["simd_level"].as_str(), r["simd_lanes"].as_u64()),
        (Some("sse"), Some(4))
    );
    let pairs = r["pairs"].as_array().unwrap();
    for label in ["simd~f32", "simd~f64"] {
        let p = pairs
            .iter()
            .find(|p| p["label"] == label)
            .unwrap_or_else(|| panic!("{label}"));
        assert_eq!(p["checked"], true, "{label}");
        assert_eq!(p["twin"], label == "simd~f32", "{label}");
        // Compared on real simulations, with errors of f32 size (not 0: a
        // comparison of a side with itself would be).
        assert!(p["comparison"]["both_ok"].as_u64().unwrap() > 12, "{p}");
        let yaw = p["comparison"]["fields"]
            .as_array()
            .unwrap()
            .iter()
            .find(|f| f["name"] == "lift")
            .unwrap()["max"]
            .as_f64()
            .unwrap();
        assert!(yaw > 0.0 && yaw < 1e-4, "{label}: lift error {yaw}");
    }
    // The table names the level and has a column per pair.
    let o = Command::new(env!("CARGO_BIN_EXE_flapscape"))
        .args(["validate", "--n", "8"])
        .env("FLAPSCAPE_SIMD", "scalar")
        .output()
        .unwrap();
    let out = stdout(&o);
    assert!(out.contains("simd: scalar (1 lanes)"), "{out}");
    let head = out.lines().find(|l| l.starts_with("field")).unwrap();
    assert!(
        head.contains("simd~f32") && head.contains("simd~f64"),
        "{head}"
    );
}

/// `simulate` says which path ran in its header on stdout, and `--help`
/// says what `auto` picks.
#[test]
fn simulate_prints_its_path_and_help_says_what_auto_picks() {
    let o = flapscape(&[
        "simulate",
        "--backend",
        "cpu",
        "--precision",
        "f32-simd",
        "--steps",
        "64",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let path = stdout(&o)
        .lines()
        .find(|l| l.trim_start().starts_with("path"))
        .unwrap_or_else(|| panic!("{}", stdout(&o)))
        .to_string();
    assert!(
        path.contains("cpu") && path.contains("f32-simd") && path.contains("lanes"),
        "{path}"
    );
    assert!(path.contains("--backend cpu"), "{path}");
    let o = flapscape(&["simulate", "--backend", "cpu", "--steps", "64"]);
    assert!(stdout(&o).contains("f64 (--backend cpu)"), "{}", stdout(&o));
    let help = stdout(&flapscape(&["simulate", "--help"]));
    let precision = help.split("--precision").nth(1).unwrap();
    assert!(
        precision.contains("auto") && precision.contains("SIMD lanes"),
        "{precision}"
    );
    let help = stdout(&flapscape(&["sweep", "--help"]));
    assert!(
        help.contains("else the CPU's f32\n") || help.contains("SIMD lanes at the run-time level"),
        "{help}"
    );
}

// ---- Numbers people read (issue 22 item 7) -----------------------------------

/// No number printed outside `--json` by simulate, sweep, reduce, plot or
/// validate has more than 7 significant digits (f32 lanes hold about 7).
#[test]
fn printed_numbers_have_at_most_seven_significant_digits() {
    let dir = tempfile::tempdir().unwrap();
    let store = demo_store(dir.path());
    let s = store.to_str().unwrap();
    let plot_out = dir.path().join("figs");
    let runs: Vec<Vec<&str>> = vec![
        vec!["simulate"],
        vec![
            "simulate",
            "--backend",
            "cpu",
            "--mmax",
            "123.456",
            "--freq",
            "87.3",
            "--steps",
            "64",
        ],
        vec![
            "simulate",
            "--stop",
            "40",
            "--stop-ratio",
            "3.3",
            "--k0",
            "0.7",
            "--steps",
            "64",
        ],
        vec!["reduce", s],
        vec![
            "plot",
            s,
            "--field",
            "yaw",
            "--out",
            plot_out.to_str().unwrap(),
        ],
        vec!["validate", "--n", "8"],
    ];
    for args in &runs {
        let o = flapscape(args);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
        for line in stdout(&o).lines().chain(stderr(&o).lines()) {
            assert!(
                max_significant_digits(line) <= 7,
                "{args:?} printed more than 7 significant digits: {line}"
            );
        }
    }
    // The sweep's own lines (demo_store ran one; run another here).
    let spec = dir.path().join("s.json");
    std::fs::write(
        &spec,
        r#"{"freq": [97.3, 131.7], "k0": [1.234, 2.5], "steps": 48, "transient": 4, "average": 2}"#,
    )
    .unwrap();
    let o = flapscape(&[
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        dir.path().join("s2").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for line in stdout(&o).lines().chain(stderr(&o).lines()) {
        assert!(max_significant_digits(line) <= 7, "sweep printed: {line}");
    }
}
