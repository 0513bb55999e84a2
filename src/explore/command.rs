//! The `flapscape simulate …` line that reproduces a stored cell: the
//! flags of the CLI (`--kebab-name`, from the parameter table), values in
//! the units the flags take (the spec's and the coordinates' own numbers,
//! printed to round-trip exactly), the hinge, the model options, the
//! numerics the spec set, and the backend and precision of the store's
//! `arithmetic`, so the line computes the stored numbers bit for bit on a
//! machine with the same SIMD family.
//!
//! Left out: parameters at their defaults that the sweep did not sweep,
//! and rows the cell's hinge does not read (`simulate` refuses those,
//! [`crate::params::check_hinge_uses`]).

use serde_json::{json, Map, Value};

use crate::params::{HingeKind, NUMERICS, PARAMS};

/// The `simulate` flag of a table row or spec key.
fn flag(name: &str) -> String {
    format!("--{}", name.replace('_', "-"))
}

/// A query value as a command-line word: numbers as the shortest text
/// that reads back as the same f64, text as it is.
fn word(v: &Value) -> Option<String> {
    match v {
        Value::Number(n) => n
            .as_u64()
            .map(|u| u.to_string())
            .or_else(|| n.as_i64().map(|i| i.to_string()))
            .or_else(|| n.as_f64().map(|x| format!("{x}"))),
        Value::String(s) => Some(s.clone()),
        Value::Bool(b) => Some(b.to_string()),
        _ => None,
    }
}

/// `--backend …` and `--precision …` that run a store's `arithmetic`
/// (`cpu_f64`, `cpu_f32`, `cpu_f32x8[_fma]`, `gpu_f32`); the CPU f64
/// reference when the store does not say.
pub fn backend_flags(arithmetic: Option<&str>) -> Vec<&'static str> {
    match arithmetic {
        Some("gpu_f32") => vec!["--backend", "gpu"],
        Some("cpu_f32") => vec!["--backend", "cpu", "--precision", "f32"],
        Some(a) if a.starts_with("cpu_f32x8") => {
            vec!["--backend", "cpu", "--precision", "f32-simd"]
        }
        _ => vec!["--backend", "cpu", "--precision", "f64"],
    }
}

/// The cell's hinge: named, else implied by a stop angle.
fn hinge_of(query: &Map<String, Value>) -> HingeKind {
    query
        .get("hinge")
        .and_then(Value::as_str)
        .and_then(|h| h.parse().ok())
        .unwrap_or_else(|| HingeKind::unnamed(query.contains_key("stop")))
}

/// The arguments after `flapscape` (`simulate`, flags) for a cell whose
/// `/api/simulate` query is `query` (user units); `swept` names the
/// group's dimensions, always written.
pub fn simulate_args(
    query: &Map<String, Value>,
    swept: &[&str],
    arithmetic: Option<&str>,
) -> Vec<String> {
    let hinge = hinge_of(query);
    let mut args = vec![
        "simulate".to_string(),
        "--hinge".into(),
        hinge.name().into(),
    ];
    for d in PARAMS.iter().filter(|d| hinge.uses(d)) {
        let Some(v) = query.get(d.name) else { continue };
        let keep = swept.contains(&d.name) || v.as_f64() != Some(d.default);
        if let (true, Some(w)) = (keep, word(v)) {
            args.extend([flag(d.name), w]);
        }
    }
    for (key, default) in [("aero", "paper"), ("cop", "fixed")] {
        if let Some(w) = query.get(key).and_then(word) {
            if w != default || swept.contains(&key) {
                args.extend([flag(key), w]);
            }
        }
    }
    if query.get("added_mass").and_then(word).as_deref() == Some("true") {
        args.push(flag("added_mass"));
    }
    for d in NUMERICS {
        let Some(w) = query.get(d.name).and_then(word) else {
            continue;
        };
        let default = d.parse(&w).ok() == Some(d.default);
        if !default || swept.contains(&d.name) {
            args.extend([flag(d.name), w]);
        }
    }
    args.extend(backend_flags(arithmetic).into_iter().map(String::from));
    args
}

/// The API's description of the line: its words, the text to copy, the
/// arithmetic it reproduces.
pub fn command_json(args: &[String], arithmetic: Option<&str>) -> Value {
    let text = std::iter::once("flapscape")
        .chain(args.iter().map(String::as_str))
        .collect::<Vec<_>>()
        .join(" ");
    json!({
        "args": args,
        "text": text,
        "arithmetic": arithmetic,
        "note": match arithmetic {
            Some(a) if a.starts_with("cpu_f32x8") => format!("reproduces the stored cell ({a} arithmetic: the SIMD lanes give these bits on a CPU of the same family, {})", if a.ends_with("_fma") { "AVX2 or AVX-512" } else { "SSE or scalar" }),
            Some(a) => format!("reproduces the stored cell ({a} arithmetic)"),
            None => "the store does not record its arithmetic: this runs the CPU f64 reference".to_string(),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(v: Value) -> Map<String, Value> {
        v.as_object().unwrap().clone()
    }

    #[test]
    fn flags_follow_the_table_and_the_hinge() {
        let q = map(
            json!({"hinge": "linear", "stop": 30, "freq": 137.5, "k0": 1.4937589616544857,
                           "kt": 36, "steps": 64, "transient": "auto", "added_mass": true}),
        );
        let a = simulate_args(&q, &["freq", "k0"], Some("cpu_f32x8_fma"));
        let text = a.join(" ");
        assert_eq!(
            text,
            "simulate --hinge linear --freq 137.5 --k0 1.4937589616544857 --added-mass --steps 64 \
             --backend cpu --precision f32-simd"
        );
        // The stop hinge reads the stop; the rigid wing neither k0 nor the stop.
        let q = map(json!({"hinge": "stop", "stop": 30, "freq": 100}));
        assert!(simulate_args(&q, &["freq"], None)
            .join(" ")
            .contains("--stop 30"));
        let q = map(json!({"hinge": "rigid", "stop": 30, "k0": 2, "freq": 100}));
        let t = simulate_args(&q, &["freq"], Some("gpu_f32")).join(" ");
        assert_eq!(t, "simulate --hinge rigid --freq 100 --backend gpu");
    }
}
