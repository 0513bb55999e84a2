//! Fig. 5 with every option on: the authority ∂τ/∂κ at κ = 0.5 against
//! frequency for Fig. 5's hinges (sampled every {} Hz) under MODEL.md's model (a) and with all
//! three options (b), side by side on one y scale, each with its operating
//! point. The curves are [`wing3d`]'s (same hinges, frequencies, lines).

use std::path::Path;

use serde_json::{json, Value};

use super::{bands, Variant, ALL, DEFAULT};
use crate::engine::Backend;
use crate::params::{HingeKind, Numerics};
use crate::plot::lines::{render_sized, Legend, Panel, VLine};
use crate::reproduce::wing3d::{self, authority_table, fig5_configs, fig5_freqs, H};
use crate::reproduce::{csv, stamped, ReproduceError, Written};
use crate::summary::Status;
use plotters::style::RGBColor;

/// The finite range of every curve, padded 6 %: one y scale for both panels.
fn common_range(tables: &[&Vec<Vec<f64>>]) -> Option<(f64, f64)> {
    let v: Vec<f64> = tables
        .iter()
        .flat_map(|t| t.iter().flatten().copied())
        .filter(|x| x.is_finite())
        .collect();
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min).min(0.0);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max).max(0.0);
    (!v.is_empty() && hi > lo).then_some((lo - 0.06 * (hi - lo), hi + 0.06 * (hi - lo)))
}

/// `fig5_robustness` (PNG + SVG) and `fig5_robustness.csv`; `ops` are the
/// default and all-options operating points (Hz, NaN: none).
pub fn fig5_all_options(
    out: &Path,
    quick: bool,
    num: &Numerics,
    ops: (f64, f64),
    backend: &mut dyn Backend,
    w: &mut Written,
) -> Result<Value, ReproduceError> {
    let configs = fig5_configs(quick);
    let freqs = fig5_freqs(quick);
    let (def, s_def) = authority_table(&configs, &freqs, num, DEFAULT.options, backend)?;
    let (all, s_all) = authority_table(&configs, &freqs, num, ALL.options, backend)?;
    let mut header = vec!["freq_hz".to_string()];
    for (tag, _) in [("default", &def), ("all_options", &all)] {
        header.extend(
            configs
                .iter()
                .map(|c| format!("{}_{tag}_uNm", c.name.replace('°', "deg").replace(' ', "_"))),
        );
    }
    let rows: Vec<Vec<f64>> = (0..freqs.len())
        .map(|fi| {
            std::iter::once(freqs[fi])
                .chain(def.iter().chain(&all).map(|a| a[fi]))
                .collect()
        })
        .collect();
    let hdr: Vec<&str> = header.iter().map(String::as_str).collect();
    w.push(csv(out, "fig5_robustness.csv", &hdr, &rows)?);
    let y_range = common_range(&[&def, &all]);
    let panel = |v: &Variant, tag: &str, auth: &[Vec<f64>], op: f64| Panel {
        title: format!("({tag}) {}: ∂τ/∂κ at κ = 0.5", v.label),
        x_label: "drive frequency [Hz]".into(),
        y_label: "∂τ_yaw/∂κ [µN·m]".into(),
        series: wing3d::fig5_series(&configs, &freqs, auth),
        zero_line: true,
        legend: Legend::UpperRight,
        vlines: op
            .is_finite()
            .then(|| VLine {
                color: RGBColor(200, 0, 0),
                ..VLine::new(op, format!("operating point, {op:.1} Hz"))
            })
            .into_iter()
            .collect(),
        y_range,
        ..Panel::default()
    };
    let panels = [
        panel(&DEFAULT, "a", &def, ops.0),
        panel(&ALL, "b", &all, ops.1),
    ];
    let linear = configs
        .iter()
        .position(|c| c.hinge == HingeKind::Linear)
        .expect("fig. 5 draws the linear hinge");
    let band = |a: &[Vec<f64>]| {
        let neg: Vec<bool> = a[linear].iter().map(|&x| x < 0.0).collect();
        bands(&freqs, &neg)
    };
    let words = |b: Vec<[f64; 2]>| {
        if b.is_empty() {
            return "not reversed at any sample".to_string();
        }
        let runs: Vec<String> = b.iter().map(|[x, y]| format!("{x}–{y} Hz")).collect();
        format!("reversed at {}", runs.join(", "))
    };
    let caption = [
        format!(
            "Fig. 5's hinges (sampled every {} Hz) under MODEL.md's model (a) and with aero = dickinson1999, cop = moving, added_mass = true (b); {} RK4 steps per cycle, h = {H}.",
            freqs[1] - freqs[0],
            num.steps
        ),
        format!(
            "The linear hinge (black dashed) is {} in (a) and {} in (b); red dotted: each model's operating point (the linear hinge's max L/D).",
            words(band(&def)),
            words(band(&all))
        ),
    ];
    w.extend(render_sized(
        &panels,
        2,
        &stamped(quick, &caption),
        (900, 620),
        &out.join("fig5_robustness"),
    )?);
    let not_ok =
        |s: &[crate::summary::Summary]| s.iter().filter(|x| x.status != Status::Ok).count();
    let rigid = configs.len() - 1;
    Ok(json!({
        "simulations": s_def.len() + s_all.len(),
        "not_ok": {"default": not_ok(&s_def), "all": not_ok(&s_all)},
        "freqs_hz": [freqs[0], freqs[freqs.len() - 1], freqs.len()],
        "linear_reversed_bands_hz": {
            "default": band(&def),
            "all": band(&all),
        },
        "rigid_authority_positive": {
            "default": def[rigid].iter().all(|&a| a > 0.0),
            "all": all[rigid].iter().all(|&a| a > 0.0),
        },
    }))
}
