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

#[test]
fn dickinson_fits_run_on_the_cpu_and_are_refused_on_the_gpu() {
    let auto = flapscape(&[
        "simulate",
        "--aero",
        "dickinson1999",
        "--kappa",
        "0.45",
        "--json",
    ]);
    assert!(auto.status.success(), "{}", stderr(&auto));
    let v: serde_json::Value = serde_json::from_slice(&auto.stdout).unwrap();
    let yaw = v["yaw"].as_f64().unwrap();
    // A different fit, the same sign convention: κ < 0.5 gives negative yaw.
    assert!(yaw < 0.0 && yaw > -1.0, "{yaw}");
    let gpu = flapscape(&["simulate", "--aero", "dickinson1999", "--backend", "gpu"]);
    assert_eq!(gpu.status.code(), Some(2));
    assert!(stderr(&gpu).contains("dickinson1999"));
}
