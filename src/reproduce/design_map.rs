//! The design-space map: authority ratio over drive frequency × hinge
//! stiffness k₀ for linear and 40°-stop hinges, from a sweep of ≥ 10⁶
//! simulations (`--quick`: a few hundred) with rigid twins.

use std::fs;
use std::path::Path;

use serde_json::json;

use super::{ReproduceError, Written};
use crate::engine::Backend;
use crate::plot::{plot_dir, PlotRequest};
use crate::reduce::reduce_dir;
use crate::store;
use crate::sweep::{self, spec, Options};

/// The full map: 416 frequencies × 401 stiffnesses × κ {0.45, 0.5, 0.55} ×
/// {linear, stop 40°} = 1 000 896 simulations, plus 1 248 rigid twins.
pub const FULL_SPEC: &str = r#"{
  "freq": {"linspace": [50, 300, 416]},
  "k0": {"logspace": [0.3, 10, 401]},
  "kappa": [0.45, 0.5, 0.55],
  "hinge": ["linear", "stop"],
  "stop": 40,
  "authority_ratio": true
}"#;

/// `--quick`: 6 × 5 × 3 × 2 cells at 64 steps per cycle.
pub const QUICK_SPEC: &str = r#"{
  "freq": {"linspace": [60, 300, 6]},
  "k0": {"logspace": [0.3, 10, 5]},
  "kappa": [0.45, 0.5, 0.55],
  "hinge": ["linear", "stop"],
  "stop": 40,
  "steps": 64, "transient": 6, "average": 2,
  "authority_ratio": true
}"#;

/// Run (or resume) the map's sweep in `out/design_map`, reduce it, and
/// draw the authority ratio for both hinges.
pub fn design_map(
    out: &Path,
    quick: bool,
    backend: &mut dyn Backend,
    progress: &mut dyn FnMut(u64, u64),
    w: &mut Written,
) -> Result<serde_json::Value, ReproduceError> {
    let text = if quick { QUICK_SPEC } else { FULL_SPEC };
    let spec = spec::parse(text)?;
    let spec_path = out.join("design_map_spec.json");
    fs::write(&spec_path, text).map_err(|e| ReproduceError::io(&spec_path, e))?;
    w.push(spec_path);
    let dir = out.join("design_map");
    let opts = Options {
        chunk: sweep::DEFAULT_CHUNK,
        resume: true,
        shard: None,
    };
    let m = sweep::run(&spec, &dir, backend, &opts, progress)?;
    let r = reduce_dir(&dir, None)?;
    let reduced = store::read(&dir, crate::reduce::REDUCED_GROUP)
        .map_err(crate::reduce::ReduceError::from)?;
    let ratio = reduced
        .var("authority_ratio")
        .map_err(crate::reduce::ReduceError::from)?
        .data
        .as_standard_layout()
        .to_owned();
    let status = reduced.status.as_standard_layout().to_owned();
    // Reduced axes: freq, k0, hinge (hinge fastest).
    let mut per_hinge = serde_json::Map::new();
    for (h, name) in ["linear", "stop"].iter().enumerate() {
        let cells: Vec<(f64, u8)> = ratio
            .iter()
            .zip(status.iter())
            .skip(h)
            .step_by(2)
            .map(|(&v, &s)| (v, s))
            .collect();
        let ok: Vec<f64> = cells.iter().filter(|c| c.1 == 0).map(|c| c.0).collect();
        per_hinge.insert(
            name.to_string(),
            json!({
                "cells": cells.len(),
                "ok": ok.len(),
                "reversed_fraction": ok.iter().filter(|&&v| v < 0.0).count() as f64 / ok.len().max(1) as f64,
                "vanishing_fraction_abs_lt_0_2": ok.iter().filter(|&&v| v.abs() < 0.2).count() as f64 / ok.len().max(1) as f64,
            }),
        );
        let req = PlotRequest {
            field: Some("authority_ratio".into()),
            x: Some("freq".into()),
            y: Some("k0".into()),
            at: vec![("hinge".into(), name.to_string())],
            limit: None,
            out: None,
        };
        let plotted = plot_dir(&dir, &req)?;
        for f in plotted.files {
            let ext = f
                .extension()
                .and_then(|e| e.to_str())
                .unwrap_or("png")
                .to_string();
            let dst = out.join(format!("fig_design_map_{name}.{ext}"));
            fs::copy(&f, &dst).map_err(|e| ReproduceError::io(&dst, e))?;
            w.push(dst);
        }
    }
    let summary = json!({
        "simulations": m.sweep.counts.total,
        "rigid_twins": m.rigid.as_ref().map_or(0, |r| r.counts.total),
        "shape": m.sweep.shape,
        "counts": m.sweep.counts,
        "backend": m.backend,
        "compute_s": m.timings.compute_s,
        "simulated_this_run": m.timings.simulated,
        "simulations_per_s": m.timings.simulations_per_s,
        "resumed": m.timings.resumed,
        "reduced_counts": r.counts,
        "authority_ratio": per_hinge,
    });
    let p = out.join("design_map.json");
    fs::write(&p, serde_json::to_vec_pretty(&summary).expect("json"))
        .map_err(|e| ReproduceError::io(&p, e))?;
    w.push(p);
    Ok(summary)
}
