//! `reproduce`'s hinge design map alone, at full size (BENCHMARKS.md §8).
//!
//! ```text
//! cargo run --release --example hinge_map -- tiles        # the refined map only
//! cargo run --release --example hinge_map -- full OUT     # hinge_map() into OUT
//! ```
//!
//! `tiles`: the tiled refined stop-hinge map ([`hinge_tiles::FULL`]),
//! then the uniform stop-hinge sweep of today's map (61 × 72 × 76 × 3)
//! and its operating points, back to back, with their wall times. `full`:
//! `reproduce`'s hinge-map step (figures, CSV and the symmetry map) into
//! OUT. Prints one JSON object.

use std::time::Instant;

use flapscape::engine::CpuBackend;
use flapscape::operating_point::{operating_point, Criterion};
use flapscape::reference::Precision;
use flapscape::reproduce::hinge_tiles::{self, FULL};
use flapscape::reproduce::in_memory::run_spec;
use flapscape::sweep::spec;
use serde_json::json;

const UNIFORM: &str = r#"{"freq": {"linspace": [60, 300, 61]}, "k0": {"logspace": [0.3, 10, 72]}, "stop": {"linspace": [20, 120, 76]}, "kappa": [0.45, 0.5, 0.55], "hinge": "stop", "authority_ratio": true}"#;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut b = CpuBackend {
        precision: Precision::F32Simd,
    };
    let out = match args.first().map(String::as_str) {
        Some("full") => {
            let dir = std::path::PathBuf::from(args.get(1).expect("full OUT"));
            std::fs::create_dir_all(&dir).expect("OUT");
            let mut w = Vec::new();
            let t0 = Instant::now();
            let s = flapscape::reproduce::hinge_map::hinge_map(
                &dir,
                false,
                &mut b,
                &mut |_, _| {},
                &mut w,
            )
            .expect("hinge map");
            json!({"wall_s": t0.elapsed().as_secs_f64(), "summary": s})
        }
        _ => {
            let t0 = Instant::now();
            let m = hinge_tiles::tiled_map(&FULL, &mut b, &mut |_, _| {}).expect("tiles");
            let refined_s = t0.elapsed().as_secs_f64();
            let t1 = Instant::now();
            let sp = spec::parse(UNIFORM).expect("spec");
            let (ds, rigid) = run_spec(&sp, &mut b, &mut |_, _| {}).expect("uniform");
            let op = operating_point(&ds, rigid.as_ref(), Criterion::MaxLiftToDrag).expect("op");
            let uniform_s = t1.elapsed().as_secs_f64();
            json!({
                "refined": {"wall_s": refined_s, "simulations": m.simulations(),
                    "rigid": m.rigid_simulations, "tile_simulations": m.tile_simulations,
                    "designs": m.status.len(),
                    "designs_simulated": m.simulated.iter().filter(|&&x| x).count(),
                    "inferred": m.status.iter().filter(|&&x| x == 5).count()},
                "uniform": {"wall_s": uniform_s,
                    "simulations": ds.len() + rigid.as_ref().map_or(0, |r| r.len()),
                    "designs": op.status.len()},
            })
        }
    };
    println!("{}", serde_json::to_string_pretty(&out).expect("json"));
}
