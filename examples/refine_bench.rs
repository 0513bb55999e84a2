//! Refined against uniform sweeps (issue 19, BENCHMARKS.md §8), one run
//! each, side by side, on the CPU's SIMD lanes:
//!
//! ```text
//! cargo run --release --example refine_bench            # both maps
//! cargo run --release --example refine_bench -- a       # one
//! cargo run --release --example refine_bench -- a --a-size 129 --margin
//! cargo run --release --example refine_bench -- a --export DIR
//! ```
//!
//! `--a-size N` sets map (a)'s points per axis (default 257; (N − 1) / 8 a
//! power of two), `--margin` adds a third run with `"margin": true`,
//! `--export DIR` writes `DIR/map_a_uniform.json` (the uniform map (a):
//! axes, authority ratio and status per cell) for the python-adaptive
//! peer (`benches/peers/adaptive_map_a.py`).
//!
//! (a) the linear hinge's freq × k₀ authority-ratio map (reduced over κ);
//! (b) the stop hinge's k₀ × ψ₀ map of the authority ratio at each
//! design's max-L/D frequency (the operating point: a full scan of `freq`
//! against the search). For each: simulations and wall time (sweep +
//! reduction), the fraction of finest cells whose sign class (F < 0,
//! F ≥ 0, not ok) differs from the uniform run's, how many of those are ok
//! in both and more than one finest cell away from the uniform zero
//! contour, how many not-ok cells were missed, and for (b) the operating
//! frequency's agreement with the full scan. Prints one JSON object.

use std::path::Path;
use std::time::Instant;

use flapscape::dataset::{Dataset, STATUS_INFERRED};
use flapscape::engine::CpuBackend;
use flapscape::operating_point::{operating_point, Criterion};
use flapscape::reference::Precision;
use flapscape::refine::infer::fill_refined;
use flapscape::store;
use flapscape::sweep::{self, spec, Options};
use ndarray::IxDyn;
use serde_json::{json, Value};

fn map_a(n: usize) -> String {
    format!(
        r#"{{"freq": {{"linspace": [50, 300, {n}]}}, "k0": {{"logspace": [0.3, 10, {n}]}},
  "kappa": [0.45, 0.5, 0.55], "hinge": "linear", "authority_ratio": true"#
    )
}
const REFINE_A: &str = r#""refine": {"field": "authority_ratio", "level": 0, "start": 9}"#;
const MAP_B: &str = r#"{"freq": {"linspace": [60, 300, 61]}, "k0": {"logspace": [0.3, 10, 33]},
  "stop": {"linspace": [20, 120, 33]}, "kappa": [0.45, 0.5, 0.55], "hinge": "stop", "authority_ratio": true"#;
const REFINE_B: &str = r#""refine": {"operating_point": "max-lift-to-drag", "field": "operating_point/authority_ratio", "level": 0, "start": 9}"#;

/// Sweep `text` into `dir` and reduce it to the map (`op`: the operating
/// point); returns the map, the seconds, the simulations, the sweep.
fn map(text: &str, dir: &Path, op: bool) -> (Dataset, f64, u64, Dataset) {
    let s = spec::parse(text).expect("spec");
    let mut b = CpuBackend {
        precision: Precision::F32Simd,
    };
    let opts = Options {
        chunk: sweep::DEFAULT_CHUNK,
        resume: false,
        shard: None,
    };
    let t0 = Instant::now();
    let rep = sweep::run(&s, dir, &mut b, &opts, &mut |_, _| {}).expect("sweep");
    let ds = store::read(dir, "").expect("read");
    let rigid = store::read(dir, "rigid").expect("rigid");
    let mut m = if op {
        operating_point(&ds, Some(&rigid), Criterion::MaxLiftToDrag).expect("op")
    } else {
        flapscape::reduce::reduce(&ds, Some(&rigid))
            .expect("reduce")
            .dataset
    };
    fill_refined(&mut m, &ds.attrs).expect("fill");
    let secs = t0.elapsed().as_secs_f64();
    (m, secs, rep.timings.simulated, ds)
}

/// 0: F < 0, 1: F ≥ 0, 2: not ok.
fn classes(m: &Dataset) -> Vec<u8> {
    let v = m.var("authority_ratio").expect("ratio");
    v.data
        .iter()
        .zip(m.status.iter())
        .map(|(&x, &s)| match s {
            0 | STATUS_INFERRED if x.is_finite() => u8::from(x >= 0.0),
            _ => 2,
        })
        .collect()
}

fn compare(u: &Dataset, r: &Dataset) -> Value {
    let (cu, cr) = (classes(u), classes(r));
    let shape = u.shape();
    let (n0, n1) = (shape[0], shape[1]);
    let near = |i: usize| {
        let (a, b) = (i / n1, i % n1);
        (a.saturating_sub(1)..(a + 2).min(n0))
            .flat_map(|x| (b.saturating_sub(1)..(b + 2).min(n1)).map(move |y| x * n1 + y))
            .any(|j| cu[j] < 2 && cu[j] != cu[i])
    };
    let differ = cu.iter().zip(&cr).filter(|(a, b)| a != b).count();
    let far = (0..cu.len())
        .filter(|&i| cu[i] < 2 && cr[i] < 2 && cu[i] != cr[i] && !near(i))
        .count();
    let missed_not_ok = (0..cu.len()).filter(|&i| cu[i] == 2 && cr[i] < 2).count();
    let inferred = r.status.iter().filter(|&&s| s == STATUS_INFERRED).count();
    json!({
        "finest_cells": cu.len(),
        "inferred": inferred,
        "class_differs": differ,
        "class_differs_fraction": differ as f64 / cu.len() as f64,
        "ok_both_differ_beyond_one_cell": far,
        "not_ok_missed": missed_not_ok,
        "reversed_uniform": cu.iter().filter(|&&c| c == 0).count(),
        "reversed_refined": cr.iter().filter(|&&c| c == 0).count(),
    })
}

/// How the search's operating frequencies compare with the full scan's,
/// over the designs the refinement simulated that are ok in both; each
/// other one with the L/D (κ = 0.5) of both frequencies and their error
/// bars from the uniform sweep `us` (`[freq, k0, stop, kappa]`).
fn freq_agreement(u: &Dataset, r: &Dataset, us: &Dataset) -> Value {
    let (fu, fr) = (u.var("freq").unwrap(), r.var("freq").unwrap());
    let freqs = us.dims[0].coord.numbers().expect("freq").to_vec();
    let ld = &us.var("lift_to_drag").unwrap().data;
    let ld_err = &us.var("lift_to_drag_err").unwrap().data;
    let ns = u.shape()[1];
    let (mut same, mut neighbour, mut status_differs) = (0, 0, Vec::new());
    let mut others = Vec::new();
    let cells = fu.data.iter().zip(fr.data.iter());
    for (d, ((a, b), (&su, &sr))) in cells.zip(u.status.iter().zip(r.status.iter())).enumerate() {
        if sr == STATUS_INFERRED {
            continue;
        }
        if su != sr {
            status_differs.push(json!({
                "design": [d / ns, d % ns], "scan_status": su, "search_status": sr,
                "scan_hz": a, "search_hz": b,
            }));
            continue;
        }
        if su != 0 || a == b {
            same += usize::from(su == 0);
            continue;
        }
        let at = |f: f64| {
            let fi = freqs
                .iter()
                .position(|&x| x == f)
                .expect("a scanned frequency");
            let ix = IxDyn(&[fi, d / ns, d % ns, 1]);
            (ld[&ix], ld_err[&ix])
        };
        let ((lu, eu), (lr, er)) = (at(*a), at(*b));
        let within = (lu - lr).abs() <= eu + er;
        if within && (a - b).abs() <= freqs[1] - freqs[0] + 1e-9 {
            neighbour += 1;
            continue;
        }
        others.push(json!({
            "design": [d / ns, d % ns], "scan_hz": a, "search_hz": b,
            "scan_ld": lu, "scan_ld_err": eu, "search_ld": lr, "search_ld_err": er,
            "within_error_bars": within,
        }));
    }
    json!({"same": same, "neighbour_within_error_bar": neighbour, "other": others.len(),
           "others": others, "status_differs": status_differs})
}

/// Map (a)'s uniform authority ratio and status, for the peer.
fn export(dir: &Path, m: &Dataset) {
    let axis = |k: usize| m.dims[k].coord.numbers().expect("numeric").to_vec();
    let v = json!({
        "dims": [m.dims[0].name, m.dims[1].name],
        "freq": axis(0), "k0": axis(1),
        "authority_ratio": m.var("authority_ratio").unwrap().data.iter().map(|x| if x.is_finite() { json!(x) } else { json!(null) }).collect::<Vec<_>>(),
        "status": m.status.iter().copied().collect::<Vec<u8>>(),
    });
    std::fs::create_dir_all(dir).expect("export dir");
    std::fs::write(dir.join("map_a_uniform.json"), v.to_string()).expect("export");
}

/// The value after flag `name`.
fn flag(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .cloned()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let which: Vec<&String> = args.iter().filter(|a| *a == "a" || *a == "b").collect();
    let margin = args.iter().any(|a| a == "--margin");
    let a_size: usize = flag(&args, "--a-size").map_or(257, |n| n.parse().expect("--a-size N"));
    let export_dir = flag(&args, "--export");
    let tmp = tempfile::tempdir().expect("tmp");
    let mut out = serde_json::Map::new();
    let map_a_text = map_a(a_size);
    for (name, base, refine, op) in [
        ("a", map_a_text.as_str(), REFINE_A, false),
        ("b", MAP_B, REFINE_B, true),
    ] {
        if !which.is_empty() && !which.iter().any(|w| *w == name) {
            continue;
        }
        let uni = format!("{base}}}");
        let (u, tu, su, us) = map(&uni, &tmp.path().join(format!("{name}-uniform")), op);
        if let (Some(d), false) = (&export_dir, op) {
            export(Path::new(d), &u);
        }
        let mut v = json!({"uniform": {"simulations": su, "wall_s": tu}});
        let variants = [("refined", false), ("margin", true)];
        for (label, with_margin) in variants.into_iter().filter(|x| !x.1 || margin) {
            let refine = if with_margin {
                refine.replace('}', r#", "margin": true}"#)
            } else {
                refine.to_string()
            };
            let refd = format!("{base}, {refine}}}");
            let (r, tr, sr, _) = map(&refd, &tmp.path().join(format!("{name}-{label}")), op);
            let mut w = json!({
                "simulations": sr,
                "wall_s": tr,
                "simulation_ratio": su as f64 / sr as f64,
                "wall_ratio": tu / tr,
                "boundary": compare(&u, &r),
            });
            if op {
                w["operating_freq"] = freq_agreement(&u, &r, &us);
            }
            v[label] = w;
        }
        out.insert(name.into(), v);
    }
    println!(
        "{}",
        serde_json::to_string_pretty(&Value::Object(out)).unwrap()
    );
}
