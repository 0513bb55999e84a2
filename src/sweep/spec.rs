//! Sweep specs: a JSON object whose keys are parameter names (the
//! `simulate` flags in snake_case, in user units) and whose values fix a
//! parameter (a scalar) or make an axis (a list, `{"linspace": [a, b, n]}`
//! or `{"logspace": [a, b, n]}`).
//!
//! `a` and `b` of `linspace`/`logspace` are the endpoint *values*, not
//! exponents: `{"logspace": [0.3, 30, 3]}` is `[0.3, 3, 30]`. Axes keep the
//! order they have in the file; that order is the order of the array
//! dimensions (row-major, the last axis varies fastest).
//!
//! ```json
//! {
//!   "freq": {"linspace": [50, 300, 416]},
//!   "k0": {"logspace": [0.2, 20, 401]},
//!   "kappa": [0.45, 0.5, 0.55],
//!   "hinge": ["linear", "stop"],
//!   "stop": 40,
//!   "authority_ratio": true
//! }
//! ```

use indexmap::IndexMap;
use serde_json::Value;

use crate::engine::BackendChoice;
use crate::params::{HingeKind, Numerics, Params};

/// A parameter that a spec may fix or sweep.
#[derive(Clone, Copy, Debug)]
pub struct ParamKey {
    /// The key as written in specs (and as `simulate` spells the flag).
    pub name: &'static str,
    /// The user-facing unit (ASCII, as in `Summary::FIELDS`).
    pub unit: &'static str,
    /// Converts a user value to internal units and stores it.
    pub set: fn(&mut Params, f64),
    /// True when a rigid wing's result does not depend on the parameter
    /// (MODEL.md §3: the rigid model is 1-DOF, ψ ≡ 0).
    pub hinge_only: bool,
}

/// Every numeric parameter key, in a fixed order.
pub const PARAM_KEYS: &[ParamKey] = &[
    ParamKey {
        name: "freq",
        unit: "Hz",
        set: |p, v| p.freq = v * 1e-3,
        hinge_only: false,
    },
    ParamKey {
        name: "kappa",
        unit: "1",
        set: |p, v| p.kappa = v,
        hinge_only: false,
    },
    ParamKey {
        name: "stop",
        unit: "deg",
        set: |p, v| p.stop = v.to_radians(),
        hinge_only: true,
    },
    ParamKey {
        name: "stop_ratio",
        unit: "1",
        set: |p, v| p.stop_ratio = v,
        hinge_only: true,
    },
    ParamKey {
        name: "stop_width",
        unit: "deg",
        set: |p, v| p.stop_width = v.to_radians(),
        hinge_only: true,
    },
    ParamKey {
        name: "k0",
        unit: "uN*m/rad",
        set: |p, v| p.k0 = v,
        hinge_only: true,
    },
    ParamKey {
        name: "mmax",
        unit: "uN*m",
        set: |p, v| p.mmax = v,
        hinge_only: false,
    },
    ParamKey {
        name: "kt",
        unit: "uN*m/rad",
        set: |p, v| p.kt = v,
        hinge_only: false,
    },
    ParamKey {
        name: "crd",
        unit: "1",
        set: |p, v| p.crd = v,
        hinge_only: true,
    },
    ParamKey {
        name: "root_offset",
        unit: "mm",
        set: |p, v| p.root_offset = v,
        hinge_only: false,
    },
    ParamKey {
        name: "area",
        unit: "mm^2",
        set: |p, v| p.area = v,
        hinge_only: false,
    },
    ParamKey {
        name: "span",
        unit: "mm",
        set: |p, v| p.span = v,
        hinge_only: false,
    },
    ParamKey {
        name: "inertia_stroke",
        unit: "mg*mm^2",
        set: |p, v| p.inertia_stroke = v,
        hinge_only: false,
    },
    ParamKey {
        name: "inertia_pitch",
        unit: "mg*mm^2",
        set: |p, v| p.inertia_pitch = v,
        hinge_only: true,
    },
    ParamKey {
        name: "inertia_cross",
        unit: "mg*mm^2",
        set: |p, v| p.inertia_cross = v,
        hinge_only: true,
    },
];

/// Keys that are not physical parameters.
const OTHER_KEYS: &[&str] = &[
    "hinge",
    "steps",
    "transient",
    "average",
    "periodic_tol",
    "backend",
    "authority_ratio",
];

/// The key table entry for `name`.
pub fn param_key(name: &str) -> Option<&'static ParamKey> {
    PARAM_KEYS.iter().find(|k| k.name == name)
}

pub use crate::dataset::Spacing;

/// The values along one axis, in user units.
#[derive(Clone, Debug, PartialEq)]
pub enum AxisValues {
    Number(Vec<f64>),
    Hinge(Vec<HingeKind>),
}

/// One swept parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// The spec key (`freq`, `hinge`, …).
    pub key: String,
    pub spacing: Spacing,
    pub values: AxisValues,
}

impl Axis {
    pub fn len(&self) -> usize {
        match &self.values {
            AxisValues::Number(v) => v.len(),
            AxisValues::Hinge(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The user-facing unit ("1" for dimensionless, "" for the hinge).
    pub fn unit(&self) -> &'static str {
        param_key(&self.key).map_or("", |k| k.unit)
    }

    /// True when rigid-wing results do not depend on this axis.
    pub fn hinge_only(&self) -> bool {
        self.key == "hinge" || param_key(&self.key).is_some_and(|k| k.hinge_only)
    }

    /// Store value `i` of this axis into `p`.
    pub fn apply(&self, i: usize, p: &mut Params) {
        match &self.values {
            AxisValues::Number(v) => (param_key(&self.key).expect("known key").set)(p, v[i]),
            AxisValues::Hinge(v) => p.hinge = v[i],
        }
    }

    /// Value `i` as JSON (a number, or the hinge name).
    pub fn value_json(&self, i: usize) -> Value {
        match &self.values {
            AxisValues::Number(v) => Value::from(v[i]),
            AxisValues::Hinge(v) => Value::from(v[i].name()),
        }
    }

    /// Value `i` as text, for messages and CSV.
    pub fn value_text(&self, i: usize) -> String {
        match &self.values {
            AxisValues::Number(v) => format!("{}", v[i]),
            AxisValues::Hinge(v) => v[i].name().to_string(),
        }
    }
}

/// A parsed sweep spec.
#[derive(Clone, Debug)]
pub struct Spec {
    /// The swept parameters, in file order.
    pub axes: Vec<Axis>,
    /// Every other parameter: defaults overridden by the spec's scalars.
    pub base: Params,
    /// Steps, transient and averaged cycles, periodicity threshold.
    pub numerics: Numerics,
    /// The spec's `backend`, if given (the command line overrides it).
    pub backend: Option<BackendChoice>,
    /// `authority_ratio: true`: also run the rigid twin of every cell.
    pub authority_ratio: bool,
    /// The spec as written (key order kept), stored in the manifest.
    pub source: IndexMap<String, Value>,
}

/// A spec that cannot be run. Every message names the offending key.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    #[error("not valid JSON: {0}")]
    Json(String),
    #[error("the spec must be a JSON object of parameter names")]
    NotObject,
    #[error("unknown key `{key}` (known: {known})")]
    UnknownKey { key: String, known: String },
    #[error("`{key}`: {msg}")]
    Key { key: String, msg: String },
    #[error("`{key}` = {value} at grid point {at}: must be {allowed}")]
    OutOfRange {
        key: String,
        value: String,
        allowed: String,
        at: String,
    },
}

fn key_err(key: &str, msg: impl Into<String>) -> SpecError {
    SpecError::Key {
        key: key.to_string(),
        msg: msg.into(),
    }
}

/// Parse a spec from JSON text. Checks keys and axis shapes, not ranges:
/// call [`crate::sweep::grid::Grid::validate_all`] for those.
pub fn parse(text: &str) -> Result<Spec, SpecError> {
    let map: IndexMap<String, Value> = match serde_json::from_str::<Value>(text) {
        Ok(Value::Object(_)) => {
            serde_json::from_str(text).map_err(|e| SpecError::Json(e.to_string()))?
        }
        Ok(_) => return Err(SpecError::NotObject),
        Err(e) => return Err(json_error(text, &e)),
    };
    from_map(&map)
}

/// A JSON syntax error, attributed to the last key before it when there is
/// one (so `"freq": [1e999]` names `freq`).
fn json_error(text: &str, e: &serde_json::Error) -> SpecError {
    let offset: usize = text
        .split_inclusive('\n')
        .take(e.line().saturating_sub(1))
        .map(str::len)
        .sum::<usize>()
        + e.column();
    let before = &text[..offset.min(text.len())];
    let key = PARAM_KEYS
        .iter()
        .map(|k| k.name)
        .chain(OTHER_KEYS.iter().copied())
        .filter_map(|k| before.rfind(&format!("\"{k}\"")).map(|at| (at, k)))
        .max();
    match key {
        Some((_, k)) => key_err(
            k,
            format!("not valid JSON (non-finite or malformed value?): {e}"),
        ),
        None => SpecError::Json(e.to_string()),
    }
}

fn known_keys() -> String {
    PARAM_KEYS
        .iter()
        .map(|k| k.name)
        .chain(OTHER_KEYS.iter().copied())
        .collect::<Vec<_>>()
        .join(", ")
}

fn from_map(map: &IndexMap<String, Value>) -> Result<Spec, SpecError> {
    let mut base = Params::default();
    let mut numerics = Numerics::default();
    let mut axes = Vec::new();
    let mut backend = None;
    let mut authority_ratio = false;
    let mut hinge_given = false;
    for (key, value) in map {
        let key = key.as_str();
        if let Some(pk) = param_key(key) {
            match number_or_axis(key, value)? {
                Either::Scalar(v) => (pk.set)(&mut base, v),
                Either::Axis(spacing, values) => axes.push(Axis {
                    key: key.to_string(),
                    spacing,
                    values: AxisValues::Number(values),
                }),
            }
            continue;
        }
        match key {
            "hinge" => {
                hinge_given = true;
                let parse_one = |v: &Value| -> Result<HingeKind, SpecError> {
                    v.as_str().and_then(HingeKind::parse).ok_or_else(|| {
                        key_err(
                            key,
                            format!("{v} is not one of \"linear\", \"stop\", \"rigid\""),
                        )
                    })
                };
                match value {
                    Value::Array(list) => {
                        if list.is_empty() {
                            return Err(key_err(key, "empty axis"));
                        }
                        let values = list.iter().map(parse_one).collect::<Result<_, _>>()?;
                        axes.push(Axis {
                            key: key.to_string(),
                            spacing: Spacing::List,
                            values: AxisValues::Hinge(values),
                        });
                    }
                    v => base.hinge = parse_one(v)?,
                }
            }
            "steps" | "transient" | "average" => {
                let n = value
                    .as_u64()
                    .filter(|&n| n <= u32::MAX as u64)
                    .ok_or_else(|| {
                        key_err(key, format!("{value} is not a non-negative integer (a scalar: numerics cannot be swept)"))
                    })? as u32;
                match key {
                    "steps" => numerics.steps = n,
                    "transient" => numerics.transient = n,
                    _ => numerics.average = n,
                }
            }
            "periodic_tol" => {
                numerics.periodic_tol = value
                    .as_f64()
                    .ok_or_else(|| key_err(key, format!("{value} is not a number")))?
            }
            "backend" => {
                backend = Some(match value.as_str() {
                    Some("auto") => BackendChoice::Auto,
                    Some("gpu") => BackendChoice::Gpu,
                    Some("cpu") => BackendChoice::Cpu,
                    _ => {
                        return Err(key_err(
                            key,
                            format!("{value} is not one of \"auto\", \"gpu\", \"cpu\""),
                        ))
                    }
                })
            }
            "authority_ratio" => {
                authority_ratio = value
                    .as_bool()
                    .ok_or_else(|| key_err(key, format!("{value} is not true or false")))?
            }
            _ => {
                return Err(SpecError::UnknownKey {
                    key: key.to_string(),
                    known: known_keys(),
                })
            }
        }
    }
    if !hinge_given && map.contains_key("stop") {
        base.hinge = HingeKind::Stop;
    }
    numerics
        .validate()
        .map_err(|e| key_err(e.field, format!("{} must be {}", e.value, e.allowed)))?;
    Ok(Spec {
        axes,
        base,
        numerics,
        backend,
        authority_ratio,
        source: map.clone(),
    })
}

enum Either {
    Scalar(f64),
    Axis(Spacing, Vec<f64>),
}

fn finite(key: &str, v: &Value) -> Result<f64, SpecError> {
    match v.as_f64() {
        Some(x) if x.is_finite() => Ok(x),
        _ => Err(key_err(key, format!("{v} is not a finite number"))),
    }
}

fn number_or_axis(key: &str, value: &Value) -> Result<Either, SpecError> {
    match value {
        Value::Number(_) => Ok(Either::Scalar(finite(key, value)?)),
        Value::Array(list) => {
            if list.is_empty() {
                return Err(key_err(key, "empty axis"));
            }
            let v = list
                .iter()
                .map(|x| finite(key, x))
                .collect::<Result<_, _>>()?;
            Ok(Either::Axis(Spacing::List, v))
        }
        Value::Object(obj) if obj.len() == 1 => {
            let (kind, args) = obj.iter().next().expect("one entry");
            let spacing = match kind.as_str() {
                "linspace" => Spacing::Linspace,
                "logspace" => Spacing::Logspace,
                other => {
                    return Err(key_err(
                        key,
                        format!("unknown axis form `{other}` (use a list, linspace or logspace)"),
                    ))
                }
            };
            let args = args.as_array().filter(|a| a.len() == 3).ok_or_else(|| {
                key_err(key, format!("{kind} takes [first, last, count]"))
            })?;
            let a = finite(key, &args[0])?;
            let b = finite(key, &args[1])?;
            let n = args[2]
                .as_u64()
                .ok_or_else(|| key_err(key, format!("{kind} count {} is not an integer", args[2])))?;
            if n == 0 {
                return Err(key_err(key, "empty axis (count 0)"));
            }
            if n > 100_000_000 {
                return Err(key_err(key, format!("{kind} count {n} is too large")));
            }
            let n = n as usize;
            let values = match spacing {
                Spacing::Logspace => {
                    if !(a > 0.0 && b > 0.0) {
                        return Err(key_err(
                            key,
                            format!("logspace endpoints must be > 0 (they are values, not exponents): got {a}, {b}"),
                        ));
                    }
                    spaced(a.ln(), b.ln(), n).into_iter().map(f64::exp).collect()
                }
                _ => spaced(a, b, n),
            };
            // exp(ln a) need not be exactly a: pin the endpoints to what was written.
            let mut values: Vec<f64> = values;
            values[0] = a;
            if n > 1 {
                values[n - 1] = b;
            }
            Ok(Either::Axis(spacing, values))
        }
        _ => Err(key_err(
            key,
            format!("{value} is not a number, a list, {{\"linspace\": [a, b, n]}} or {{\"logspace\": [a, b, n]}}"),
        )),
    }
}

/// n evenly spaced points from a to b inclusive.
fn spaced(a: f64, b: f64, n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![a];
    }
    (0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_keep_file_order_and_units_convert() {
        let s = parse(r#"{"kappa": [0.4, 0.6], "freq": {"linspace": [100, 200, 3]}, "stop": 30}"#)
            .unwrap();
        assert_eq!(s.axes[0].key, "kappa");
        assert_eq!(s.axes[1].key, "freq");
        assert_eq!(
            s.axes[1].values,
            AxisValues::Number(vec![100.0, 150.0, 200.0])
        );
        assert_eq!(s.base.hinge, HingeKind::Stop);
        assert!((s.base.stop - 30f64.to_radians()).abs() < 1e-15);
        let mut p = s.base;
        s.axes[1].apply(2, &mut p);
        assert!((p.freq - 0.2).abs() < 1e-15);
    }

    #[test]
    fn logspace_takes_endpoint_values() {
        let s = parse(r#"{"k0": {"logspace": [0.1, 10, 3]}}"#).unwrap();
        let AxisValues::Number(v) = &s.axes[0].values else {
            panic!()
        };
        assert_eq!(v[0], 0.1);
        assert!((v[1] - 1.0).abs() < 1e-12);
        assert_eq!(v[2], 10.0);
    }

    #[test]
    fn explicit_hinge_wins_over_stop() {
        let s = parse(r#"{"stop": 30, "hinge": "linear"}"#).unwrap();
        assert_eq!(s.base.hinge, HingeKind::Linear);
    }

    #[test]
    fn errors_name_the_key() {
        for (text, key) in [
            (r#"{"frq": 100}"#, "frq"),
            (r#"{"kappa": []}"#, "kappa"),
            (r#"{"k0": {"linspace": [1, 2, 0]}}"#, "k0"),
            (r#"{"k0": {"logspace": [0, 2, 3]}}"#, "k0"),
            (r#"{"hinge": ["soft"]}"#, "hinge"),
            (r#"{"steps": [64, 128]}"#, "steps"),
            (r#"{"kappa": 0.5, "freq": [100, 1e999]}"#, "freq"),
        ] {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.contains(key), "{text}: {e}");
        }
    }
}
