//! The operating point and `reproduce` against independent truth: the
//! reduction of a small real sweep against `flapscape simulate` run alone
//! at the chosen frequency and its neighbours, and `reproduce --quick`
//! against the committed full `results/paper/summary.json`.

use std::fs;
use std::path::Path;
use std::process::{Command, Output};

use flapscape::engine::CpuBackend;
use flapscape::operating_point::{operating_point, Criterion};
use flapscape::reference::Precision;
use flapscape::reproduce::in_memory::run_spec;
use flapscape::sweep::spec;
use ndarray::IxDyn;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flapscape"))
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

/// `flapscape simulate --json` of one wing (CPU, f64: the reference).
fn simulate(freq: f64, kappa: f64, hinge: &str, k0: f64) -> serde_json::Value {
    let out = bin()
        .args([
            "simulate",
            "--backend",
            "cpu",
            "--precision",
            "f64",
            "--json",
        ])
        .args(["--freq", &freq.to_string(), "--kappa", &kappa.to_string()])
        .args(["--hinge", hinge])
        // The rigid wing reads no k0 (giving it is refused, issue 22).
        .args(if hinge == "rigid" {
            vec![]
        } else {
            vec!["--k0".to_string(), k0.to_string()]
        })
        .output()
        .unwrap();
    assert_ok(&out);
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn operating_point_of_a_real_sweep_matches_simulate() {
    // Linear hinges of three stiffnesses, 100–160 Hz in 5 Hz steps: the
    // default (k0 = 1.5) peaks near 129 Hz (MODEL.md §7), a softer hinge
    // lower, and k0 = 2.5 still gains L/D at 160 Hz (an edge design).
    let text = r#"{"freq": {"linspace": [100, 160, 13]}, "k0": [1.2, 1.5, 2.5],
                   "kappa": [0.45, 0.5, 0.55], "hinge": "linear", "authority_ratio": true}"#;
    let sp = spec::parse(text).unwrap();
    let mut cpu = CpuBackend {
        precision: Precision::F64,
    };
    let (ds, rigid) = run_spec(&sp, &mut cpu, &mut |_, _| {}).unwrap();
    let op = operating_point(&ds, rigid.as_ref(), Criterion::MaxLiftToDrag).unwrap();
    assert_eq!(op.dim_names(), vec!["k0"]);
    for (i, k0) in [1.2, 1.5].into_iter().enumerate() {
        assert_eq!(op.status[IxDyn(&[i])], 0, "k0 = {k0}");
        let v = |n: &str| op.vars[n].data[IxDyn(&[i])];
        let f = v("freq");
        // Independent truth: single runs at f and its neighbours.
        let ld = |f: f64| {
            simulate(f, 0.5, "linear", k0)["lift_to_drag"]
                .as_f64()
                .unwrap()
        };
        let (lo, mid, hi) = (ld(f - 5.0), ld(f), ld(f + 5.0));
        assert!(
            mid > lo && mid > hi,
            "k0 = {k0}: L/D {lo} {mid} {hi} around {f} Hz"
        );
        assert!(
            (mid - v("lift_to_drag")).abs() < 1e-9,
            "{mid} vs {}",
            v("lift_to_drag")
        );
        let at = |k: f64, h: &str| simulate(f, k, h, k0)["yaw"].as_f64().unwrap();
        let a = (at(0.55, "linear") - at(0.45, "linear")) / 0.1;
        let ar = (at(0.55, "rigid") - at(0.45, "rigid")) / 0.1;
        assert!(
            (a - v("authority")).abs() < 1e-9 * a.abs().max(1.0),
            "{a} vs {}",
            v("authority")
        );
        assert!((a / ar - v("authority_ratio")).abs() < 1e-9);
        let m = simulate(f, 0.5, "linear", k0);
        assert!((m["phi_pp"].as_f64().unwrap() - v("phi_pp")).abs() < 1e-12);
        assert!((m["psi_abs_mean"].as_f64().unwrap() - v("psi_abs_mean")).abs() < 1e-12);
        if k0 == 1.5 {
            // MODEL.md §7: 128–130 Hz, inside the reversed band.
            assert!((125.0..=135.0).contains(&f), "{f}");
            assert!(v("authority") < 0.0, "{}", v("authority"));
        }
    }
    let f = |i: usize| op.vars["freq"].data[IxDyn(&[i])];
    assert!(f(1) > f(0), "a stiffer hinge peaks at a higher frequency");
    // The stiff hinge: flagged, not reported as an optimum at 160 Hz.
    assert_eq!(
        op.status[IxDyn(&[2])],
        flapscape::operating_point::STATUS_EDGE
    );
    assert_eq!((op.vars["edge"].data[IxDyn(&[2])], f(2)), (1.0, 160.0));
    assert!(op.vars["authority"].data[IxDyn(&[2])].is_nan());
    let ld = |f: f64| {
        simulate(f, 0.5, "linear", 2.5)["lift_to_drag"]
            .as_f64()
            .unwrap()
    };
    assert!(ld(160.0) > ld(155.0), "L/D still rising at the scan's end");
    assert_eq!(flapscape::operating_point::counts(&op).edge_high, 1);
}

fn num(s: &serde_json::Value, p: &str) -> f64 {
    s.pointer(p)
        .and_then(|v| v.as_f64())
        .unwrap_or_else(|| panic!("{p} missing in summary.json"))
}

#[test]
fn reproduce_quick_regenerates_the_committed_summary() {
    let committed: serde_json::Value = serde_json::from_slice(
        &fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("results/paper/summary.json"))
            .unwrap(),
    )
    .unwrap();
    assert_eq!(committed["quick"], false);
    let d = tempfile::tempdir().unwrap();
    let out = bin()
        .args(["reproduce", "--quick", "--backend", "cpu", "--out"])
        .arg(d.path())
        .output()
        .unwrap();
    assert_ok(&out);
    let quick: serde_json::Value =
        serde_json::from_slice(&fs::read(d.path().join("summary.json")).unwrap()).unwrap();
    let close = |p: &str, rel: f64| {
        let (a, b) = (num(&quick, p), num(&committed, p));
        assert!(
            (a - b).abs() <= rel * b.abs(),
            "{p}: quick {a} vs committed {b} (tolerance {rel} relative)"
        );
    };
    // The translational model: closed forms and quadrature, independent of
    // the 2-DOF numerics; coarser grids only.
    close("/fig2/psi_star_deg", 1e-9);
    close("/fig2/max_lift_to_drag", 1e-9);
    close("/fig2/v_star", 1e-9);
    close("/fig2/epsilon_over_beta", 1e-3);
    close("/fig3/slope_constant_cd", 1e-6);
    close("/fig3/slope_passive", 1e-6);
    close("/fig4/authority_ratio_at_v_star", 1e-6);
    // The band's ends are grid samples: 60 speeds in quick, 320 in full.
    close("/fig4/reversal_band_u/0", 0.15);
    close("/fig4/reversal_band_u/1", 0.1);
    // The operating point: quick scans 100–160 Hz every 2 Hz at 64 steps
    // per cycle, the full one 80–200 Hz every 0.5 Hz at 256.
    let (fq, fc) = (
        num(&quick, "/fig7/freq_hz"),
        num(&committed, "/fig7/freq_hz"),
    );
    assert!((fq - fc).abs() <= 3.0, "operating point {fq} vs {fc} Hz");
    assert!(
        (125.0..=135.0).contains(&fc),
        "MODEL.md §7: 128–130 Hz, got {fc}"
    );
    assert_eq!(committed["fig7"]["criterion"], "max_lift_to_drag");
    for s in [&quick, &committed] {
        let a = |h: &str| num(s, &format!("/fig7/authority/{h}"));
        assert!(
            a("rigid") > 0.0 && a("stop40") > 0.0,
            "rigid and 40° stop keep normal yaw"
        );
        assert!(a("stop40") < a("rigid"), "the stop is shallower than rigid");
        assert!(
            a("linear") < 0.0,
            "the linear hinge reverses at its max-L/D frequency"
        );
    }
    // Measured: rigid and stop 0.1 %, linear 10 % (its slope is the small
    // difference of two large contributions, the most sensitive to 64
    // steps per cycle and to the 0.5 Hz shift of the operating point).
    close("/fig7/authority/rigid", 0.01);
    close("/fig7/authority/stop40", 0.01);
    close("/fig7/authority/linear", 0.2);
    close("/fig7/hinges/linear/lift_to_drag", 0.005);
    close("/fig7/hinges/linear/phi_pp_deg", 0.03);
    close("/fig7/hinges/linear/psi_abs_mean_deg", 0.03);
    // The hinge map: every design is counted once.
    let uniform = quick["hinge_map"]["uniform"].clone();
    let wrapped = serde_json::json!({ "hinge_map": uniform });
    for s in [&quick, &committed, &wrapped] {
        for k in ["stop_designs", "linear_designs"] {
            let c = |f: &str| num(s, &format!("/hinge_map/{k}/{f}"));
            // Issue 24's symmetry_broken (absent from summaries before it).
            let broken = s
                .pointer(&format!("/hinge_map/{k}/symmetry_broken"))
                .and_then(serde_json::Value::as_f64)
                .unwrap_or(0.0);
            assert_eq!(
                c("ok") + c("edge_low") + c("edge_high") + c("not_ok") + broken,
                c("designs"),
                "{k}"
            );
        }
    }
    // The committed hinge map is the refined one (161 × 161 designs at 1 Hz,
    // issue 19), beside the uniform 10⁶-simulation sweeps it replaced.
    assert!(num(&committed, "/hinge_map/uniform/simulations") >= 1e6);
    assert_eq!(
        num(&committed, "/hinge_map/stop_designs/designs"),
        161.0 * 161.0
    );
    assert!(
        num(&committed, "/hinge_map/simulations")
            < 0.25 * num(&committed, "/hinge_map/uniform/simulations")
    );
    assert!(num(&committed, "/design_map/simulations") >= 1e6);
    // Issue 24's map: its cells and designs add up, and its files exist.
    let sym = |f: &str| num(&quick, &format!("/hinge_map/symmetry/{f}"));
    assert!(sym("stop_cells_symmetry_broken") <= sym("stop_cells_checked"));
    assert_eq!(
        sym("stop_designs_broken_at_operating_point"),
        num(&quick, "/hinge_map/uniform/stop_designs/symmetry_broken")
    );
    for f in [
        "fig_symmetry_trim_yaw.png",
        "fig_symmetry_trim_yaw_max.svg",
        "fig_symmetry.csv",
        "fig_symmetry_by_freq.csv",
    ] {
        assert!(d.path().join(f).is_file(), "{f}");
    }
    // Issue 23's robustness part: written, listed as quick, and its
    // default row where the full committed run has it.
    let sidecar = fs::read_to_string(d.path().join("QUICK-LOW-RESOLUTION.txt")).unwrap();
    for f in [
        "fig_robustness.png",
        "fig_robustness.svg",
        "fig_robustness.csv",
        "fig5_robustness.png",
        "fig5_robustness.svg",
        "fig_robustness_island.png",
        "fig_robustness_island.svg",
        "robustness.json",
    ] {
        assert!(d.path().join(f).is_file(), "{f}");
        assert!(sidecar.contains(f), "{f} not listed as quick");
    }
    let full: serde_json::Value = serde_json::from_slice(
        &fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("results/paper/robustness.json"))
            .unwrap(),
    )
    .unwrap();
    assert_eq!(
        (&quick["robustness"]["quick"], &full["quick"]),
        (&true.into(), &false.into())
    );
    let row =
        |s: &serde_json::Value, p: &str| num(s, &format!("/operating_points/variants/default/{p}"));
    let q = &quick["robustness"];
    // The full scan is every 0.5 Hz, the quick one every 10 Hz.
    assert!((row(q, "freq_hz") - row(&full, "freq_hz")).abs() <= 5.0);
    // Fig. 7's operating point is the table's default row.
    assert_eq!(row(&full, "freq_hz"), num(&committed, "/fig7/freq_hz"));
    for s in [q, &full] {
        assert!(row(s, "authority_uNm/rigid") > 0.0 && row(s, "authority_uNm/stop40") > 0.0);
        assert!(
            row(s, "authority_ratio/linear") < 0.0,
            "the paper's reversal"
        );
    }
    let (a, b) = (
        row(q, "authority_ratio/stop40"),
        row(&full, "authority_ratio/stop40"),
    );
    assert!((a - b).abs() < 0.02, "40° stop ratio: quick {a}, full {b}");
}

/// The user's path: a sweep with `freq` and κ axes, `reduce
/// --operating-point`, then `plot` of the operating-point map. The chosen
/// frequency of every design is checked against the argmax of the sweep's
/// own L/D at κ = 0.5 (computed here from the stored sweep), its L/D against
/// `simulate` at that frequency, and designs whose maximum is the last
/// frequency sample must be flagged, not reported.
#[test]
fn reduce_operating_point_from_the_command_line() {
    let tmp = tempfile::tempdir().unwrap();
    let spec_path = tmp.path().join("spec.json");
    fs::write(
        &spec_path,
        r#"{"freq": {"linspace": [110, 150, 5]}, "k0": [1.0, 1.5], "stop": [40, 80],
            "kappa": [0.45, 0.5, 0.55], "hinge": "stop", "authority_ratio": true}"#,
    )
    .unwrap();
    let dir = tmp.path().join("s");
    let run = |args: &[&str]| {
        let out = bin().args(args).output().unwrap();
        assert_ok(&out);
        out
    };
    let d = dir.to_str().unwrap();
    run(&[
        "sweep",
        spec_path.to_str().unwrap(),
        "--out",
        d,
        "--backend",
        "cpu",
    ]);
    run(&["reduce", d, "--operating-point", "max-lift-to-drag"]);
    let sweep = flapscape::store::read(&dir, "").unwrap();
    let op = flapscape::store::read(&dir, "reduced/operating_point").unwrap();
    assert_eq!(op.dim_names(), ["k0", "stop"]);
    let freqs = sweep.dims[0].coord.numbers().unwrap().to_vec();
    let ld = &sweep.var("lift_to_drag").unwrap().data;
    let mut inside = 0;
    for (ik, &k0) in [1.0, 1.5].iter().enumerate() {
        for is in 0..2 {
            let col: Vec<f64> = (0..freqs.len())
                .map(|i| ld[IxDyn(&[i, ik, is, 1])])
                .collect();
            let best = (0..col.len())
                .max_by(|&a, &b| col[a].total_cmp(&col[b]))
                .unwrap();
            let status = op.status[IxDyn(&[ik, is])];
            if best == 0 || best + 1 == freqs.len() {
                assert_eq!(status, 3, "edge design k0 {k0}, stop {is}");
                continue;
            }
            assert_eq!(status, 0);
            inside += 1;
            let f = op.var("freq").unwrap().data[IxDyn(&[ik, is])];
            assert_eq!(f, freqs[best]);
            let stop = [40.0, 80.0][is];
            let out = bin()
                .args([
                    "simulate",
                    "--backend",
                    "cpu",
                    "--precision",
                    "f64",
                    "--json",
                ])
                .args([
                    "--freq",
                    &f.to_string(),
                    "--kappa",
                    "0.5",
                    "--hinge",
                    "stop",
                ])
                .args(["--stop", &stop.to_string(), "--k0", &k0.to_string()])
                .output()
                .unwrap();
            assert_ok(&out);
            let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
            let got = op.var("lift_to_drag").unwrap().data[IxDyn(&[ik, is])];
            assert!(
                (got - num(&s, "/lift_to_drag")).abs() < 1e-9,
                "{got} vs {s}"
            );
        }
    }
    assert!(inside > 0, "no design peaked inside the scan");
    let plots = tmp.path().join("plots");
    run(&[
        "plot",
        d,
        "--field",
        "operating_point/authority_ratio",
        "--out",
        plots.to_str().unwrap(),
    ]);
    let made: Vec<_> = fs::read_dir(&plots).unwrap().flatten().collect();
    assert!(
        made.iter()
            .any(|e| e.path().extension().is_some_and(|x| x == "png")),
        "no PNG in {}",
        plots.display()
    );
    let bad = bin()
        .args(["reduce", d, "--operating-point", "max-yaw"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("max-lift-to-drag"));
}

/// A CSV written by `reproduce`: its header and rows of numbers.
fn read_csv(p: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = fs::read_to_string(p).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

/// Issue 23's robustness part against direct runs of hand-built wings
/// (`Params` with the options set field by field, run one batch on the f64
/// reference): each model's operating point is the argmax of the linear
/// hinge's L/D over the scan, and every authority and ratio of the table,
/// one cell of each island map and one point of each Fig. 5 panel equal
/// central differences of those runs.
#[test]
fn robustness_quick_matches_direct_runs() {
    use flapscape::engine::Backend;
    use flapscape::params::{HingeKind, Params};
    use flapscape::reproduce::robustness::{self, island, table, ALL, DEFAULT, VARIANTS};
    use flapscape::reproduce::wing3d::H;
    let d = tempfile::tempdir().unwrap();
    let mut cpu = CpuBackend {
        precision: Precision::F64,
    };
    let numerics = flapscape::reproduce::numerics(true);
    let mut written = Vec::new();
    let s = robustness::robustness(d.path(), true, &numerics, &mut cpu, &mut written).unwrap();
    fn wing(v: &robustness::Variant, hinge: HingeKind, f: f64, k0: f64, kappa: f64) -> Params {
        v.apply(Params {
            freq: f * 1e-3,
            kappa,
            hinge,
            k0,
            stop: 40f64.to_radians(),
            ..Params::default()
        })
    }
    // ∂τ/∂κ at κ = 0.5 of each (hinge, f, k0), by central difference.
    fn authority(
        cpu: &mut CpuBackend,
        numerics: &flapscape::params::Numerics,
        v: &robustness::Variant,
        wings: &[(HingeKind, f64, f64)],
    ) -> Vec<f64> {
        let mut p = Vec::new();
        for &(h, f, k0) in wings {
            p.extend([0.5 - H, 0.5 + H].map(|k| wing(v, h, f, k0, k)));
        }
        let y = cpu.run(&p, numerics, &mut |_| {}).unwrap();
        assert!(y.iter().all(|x| x.status == flapscape::summary::Status::Ok));
        (0..wings.len())
            .map(|i| (y[2 * i + 1].yaw - y[2 * i].yaw) / (2.0 * H))
            .collect()
    }
    let close = |a: f64, b: f64, what: &str| {
        assert!(
            (a - b).abs() <= 1e-9 * b.abs().max(1.0),
            "{what}: table {a} vs direct {b}"
        )
    };
    let (lo, hi, n) = table::scan(true);
    let freqs: Vec<f64> = (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect();
    let mut linear_ratio = Vec::new();
    for v in &VARIANTS {
        let row = &s["operating_points"]["variants"][v.key];
        let ld: Vec<f64> = cpu
            .run(
                &freqs
                    .iter()
                    .map(|&f| wing(v, HingeKind::Linear, f, 1.5, 0.5))
                    .collect::<Vec<_>>(),
                &numerics,
                &mut |_| {},
            )
            .unwrap()
            .iter()
            .map(|x| x.lift_to_drag)
            .collect();
        let best = (0..n).max_by(|&a, &b| ld[a].total_cmp(&ld[b])).unwrap();
        assert!(best > 0 && best + 1 < n, "{}: L/D peaks on the edge", v.key);
        let f = freqs[best];
        assert_eq!(num(row, "/freq_hz"), f, "{}", v.key);
        assert_eq!(num(row, "/status"), 0.0);
        close(num(row, "/lift_to_drag_linear"), ld[best], "L/D");
        let a = authority(
            &mut cpu,
            &numerics,
            v,
            &[
                (HingeKind::Rigid, f, 1.5),
                (HingeKind::Stop, f, 1.5),
                (HingeKind::Linear, f, 1.5),
            ],
        );
        let at = |p: &str| num(row, p);
        close(at("/authority_uNm/rigid"), a[0], "rigid");
        close(at("/authority_uNm/stop40"), a[1], "stop");
        close(at("/authority_uNm/linear"), a[2], "linear");
        close(at("/authority_ratio/stop40"), a[1] / a[0], "stop ratio");
        close(at("/authority_ratio/linear"), a[2] / a[0], "linear ratio");
        linear_ratio.push(a[2] / a[0]);
        // The rigid wing and the 40° stop keep normal yaw in every model.
        assert!(a[0] > 0.0 && a[1] > 0.0, "{}: {a:?}", v.key);
    }
    // MODEL.md's model: the paper's reversal at the operating point.
    assert!(linear_ratio[0] < 0.0, "{linear_ratio:?}");
    // The CSV carries the same rows, the option flags first.
    let (header, rows) = read_csv(&d.path().join("fig_robustness.csv"));
    assert_eq!(header, table::HEADER);
    assert_eq!(rows.len(), VARIANTS.len());
    assert_eq!(&rows[4][..3], &[1.0, 1.0, 1.0]);
    assert_eq!(&rows[0][..3], &[0.0, 0.0, 0.0]);
    for (r, &ratio) in rows.iter().zip(&linear_ratio) {
        close(r[11], ratio, "CSV linear ratio");
        assert_eq!(r[9], 1.0, "the rigid wing against itself");
    }
    // One cell of each island map, against direct runs.
    let (ih, irows) = read_csv(&d.path().join("fig_robustness_island.csv"));
    let col = |name: &str| ih.iter().position(|h| h == name).unwrap();
    let g = &island::QUICK;
    assert_eq!(irows.len(), g.freq.2 * g.k0.2);
    let cell = irows
        .iter()
        .find(|r| r[0] == 120.0 && (r[1] - 1.2198).abs() < 1e-3)
        .expect("the cell at 120 Hz, k0 ≈ 1.22");
    for (v, tag) in [(DEFAULT, "default"), (ALL, "all_options")] {
        let a = authority(
            &mut cpu,
            &numerics,
            &v,
            &[
                (HingeKind::Linear, cell[0], cell[1]),
                (HingeKind::Rigid, cell[0], cell[1]),
            ],
        );
        close(
            cell[col(&format!("authority_ratio_{tag}"))],
            a[0] / a[1],
            tag,
        );
        close(cell[col(&format!("rigid_authority_{tag}_uNm"))], a[1], tag);
    }
    // The island's count is the CSV's anomalous cells.
    let anomalous = irows
        .iter()
        .filter(|r| r[col("not_ok_default")] == 0.0)
        .filter(|r| r[col("authority_ratio_default")] < 0.0)
        .filter(|r| r[col("rigid_authority_default_uNm")] > 0.0)
        .count();
    assert_eq!(num(&s, "/island/default/reversed"), anomalous as f64);
    assert!(anomalous > 0, "the default map has its island");
    // Fig. 5 with every option: the linear hinge at 140 Hz.
    let (fh, frows) = read_csv(&d.path().join("fig5_robustness.csv"));
    let r140 = frows.iter().find(|r| r[0] == 140.0).unwrap();
    let fcol = |name: &str| fh.iter().position(|h| h == name).unwrap();
    let a = authority(
        &mut cpu,
        &numerics,
        &ALL,
        &[(HingeKind::Linear, 140.0, 1.5)],
    );
    close(r140[fcol("linear_all_options_uNm")], a[0], "fig5 all");
    let a = authority(
        &mut cpu,
        &numerics,
        &DEFAULT,
        &[(HingeKind::Linear, 140.0, 1.5)],
    );
    close(r140[fcol("linear_default_uNm")], a[0], "fig5 default");
    // Every figure says it is quick on itself.
    for f in ["fig_robustness", "fig5_robustness", "fig_robustness_island"] {
        let svg = fs::read_to_string(d.path().join(format!("{f}.svg"))).unwrap();
        assert!(svg.contains("QUICK, LOW RESOLUTION"), "{f}.svg not stamped");
        assert!(d.path().join(format!("{f}.png")).is_file(), "{f}.png");
    }
    assert!(written.iter().any(|p| p.ends_with("robustness.json")));
}

/// The tiled refined hinge map (2 × 2 tiles of 5 × 5 designs) against one
/// refined sweep of the same 9 × 9 designs from the same start grid, and
/// against the uniform sweep's operating points for every design the
/// refinement simulated: the same operating points.
#[test]
fn tiled_hinge_map_equals_one_refined_sweep_and_the_uniform_map() {
    use flapscape::reproduce::hinge_tiles::{list, tiled_map, QUICK, VARS};
    let mut cpu = CpuBackend {
        precision: Precision::F64,
    };
    let tiled = tiled_map(&QUICK, &mut cpu, &mut |_, _| {}).unwrap();
    let whole = tiled_map(&QUICK.untiled(), &mut cpu, &mut |_, _| {}).unwrap();
    assert_eq!(tiled.tile_simulations.len(), 4);
    assert_eq!(whole.tile_simulations.len(), 1);
    assert_eq!((tiled.k0s.len(), tiled.stops.len()), (9, 9));
    assert_eq!(tiled.k0s, whole.k0s);
    assert_eq!(tiled.status, whole.status);
    assert_eq!(tiled.simulated, whole.simulated);
    let inferred = tiled.status.iter().filter(|&&s| s == 5).count();
    let ok = tiled.status.iter().filter(|&&s| s == 0).count();
    assert!(ok >= 20, "{ok} ok designs");
    for (k, v) in VARS.iter().enumerate() {
        for c in 0..81 {
            if tiled.status[c] == 0 || tiled.status[c] == 5 {
                let (a, b) = (tiled.vars[k][c], whole.vars[k][c]);
                assert!(
                    (a - b).abs() <= 1e-9 * b.abs().max(1.0),
                    "{v} at {c}: {a} vs {b}"
                );
            }
        }
    }
    // The uniform map over the same designs: every simulated ok design
    // has the scan's operating frequency and authority ratio.
    let text = format!(
        r#"{{"freq": {}, "k0": {}, "stop": {}, "kappa": [0.45, 0.5, 0.55], "hinge": "stop", "authority_ratio": true{}}}"#,
        QUICK.freq_json(),
        list(&tiled.k0s),
        list(&tiled.stops),
        QUICK.numerics()
    );
    let (ds, rigid) = run_spec(&spec::parse(&text).unwrap(), &mut cpu, &mut |_, _| {}).unwrap();
    let op = operating_point(&ds, rigid.as_ref(), Criterion::MaxLiftToDrag).unwrap();
    let mut compared = 0;
    for c in 0..81 {
        let u = IxDyn(&[c / 9, c % 9]);
        if !tiled.simulated[c] || tiled.status[c] != 0 || op.status[u.clone()] != 0 {
            continue;
        }
        compared += 1;
        assert_eq!(
            tiled.var("freq")[c],
            op.vars["freq"].data[u.clone()],
            "freq at {c}"
        );
        let (a, b) = (
            tiled.var("authority_ratio")[c],
            op.vars["authority_ratio"].data[u],
        );
        assert!(
            (a - b).abs() <= 1e-9 * b.abs().max(1.0),
            "ratio at {c}: {a} vs {b}"
        );
    }
    assert!(
        compared >= 20,
        "{compared} designs compared ({inferred} inferred)"
    );
}
