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
//! The keys, their units and their ranges are the parameter table's
//! ([`crate::params::PARAMS`], [`crate::params::NUMERICS`]) plus `hinge`,
//! `backend` and `authority_ratio`. Any byte sequence is either a spec or a
//! [`SpecError`] (never a panic): a byte-order mark, invalid UTF-8, duplicate
//! keys at any depth, nesting deeper than 128 levels and grids larger than
//! [`crate::sweep::grid::MAX_CELLS`] are refused, and messages quote at most
//! [`EXCERPT`] characters of what was written.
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

use std::fmt;

use indexmap::IndexMap;
use serde::de::{self, DeserializeSeed, MapAccess, SeqAccess, Visitor};
use serde_json::Value;

use crate::engine::BackendChoice;
use crate::params::{
    fmt_number, numeric_def, param_def, HingeKind, ModelOption, Numerics, ParamDef, Params,
    NUMERICS, PARAMS,
};

/// Keys that are not rows of the parameter table.
const OTHER_KEYS: &[&str] = &[
    "hinge",
    "backend",
    "authority_ratio",
    "aero",
    "cop",
    "added_mass",
    "refine",
];

/// The most values one axis may have (10⁷: 80 MB of coordinates).
pub const MAX_AXIS_LEN: u64 = 10_000_000;

/// The most characters of the input a message quotes.
pub const EXCERPT: usize = 40;

pub use crate::dataset::Spacing;

/// The values along one axis, in user units.
#[derive(Clone, Debug, PartialEq)]
pub enum AxisValues {
    Number(Vec<f64>),
    Hinge(Vec<HingeKind>),
    /// A model option's values (`aero`, `cop`, `added_mass`).
    Option(Vec<ModelOption>),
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
            AxisValues::Option(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The parameter-table row of a numeric axis (None for the hinge).
    pub fn def(&self) -> Option<&'static ParamDef> {
        param_def(&self.key)
    }

    /// The user-facing unit in UDUNITS spelling, as stored in `units`
    /// attributes (`Hz`, `degree`, `uN m rad-1`; "1" for dimensionless,
    /// "" for the hinge names).
    pub fn unit(&self) -> &'static str {
        self.def().map_or("", |d| d.unit)
    }

    /// True when rigid-wing results do not depend on this axis.
    pub fn hinge_only(&self) -> bool {
        match &self.values {
            AxisValues::Option(_) => ModelOption::hinge_only(&self.key),
            _ => self.def().is_none_or(|d| !d.rigid),
        }
    }

    /// Store value `i` of this axis into `p`.
    pub fn apply(&self, i: usize, p: &mut Params) {
        match (&self.values, self.def()) {
            (AxisValues::Number(v), Some(d)) => d.set_user(p, v[i]),
            (AxisValues::Hinge(v), _) => p.hinge = v[i],
            (AxisValues::Option(v), _) => v[i].apply(p),
            // A numeric axis with no table row cannot come out of `parse`.
            (AxisValues::Number(_), None) => {}
        }
    }

    /// Value `i` as JSON (a number, or the hinge name).
    pub fn value_json(&self, i: usize) -> Value {
        match &self.values {
            AxisValues::Number(v) => Value::from(v[i]),
            AxisValues::Hinge(v) => Value::from(v[i].name()),
            AxisValues::Option(v) => match v[i] {
                ModelOption::AddedMass(b) => Value::from(b),
                o => Value::from(o.name()),
            },
        }
    }

    /// Value `i` as text, for messages and CSV.
    pub fn value_text(&self, i: usize) -> String {
        match &self.values {
            AxisValues::Number(v) => format!("{}", v[i]),
            AxisValues::Hinge(v) => v[i].name().to_string(),
            AxisValues::Option(v) => v[i].name().to_string(),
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
    /// `refine`: adaptive refinement toward a field's level
    /// ([`crate::refine`]); None for a uniform sweep.
    pub refine: Option<crate::refine::spec::Refine>,
}

/// A spec that cannot be run. Every message names the offending key (or
/// where in the text the problem is) and quotes at most [`EXCERPT`]
/// characters of the input.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    #[error("not valid JSON{at}: {msg}")]
    Json {
        /// " in `freq` (at freq[1]), line 1 column 20 (near `1e999]}`)" or "".
        at: String,
        msg: String,
    },
    #[error("starts with a UTF-8 byte-order mark; save the spec as plain UTF-8 without one")]
    Bom,
    #[error("not UTF-8 text: invalid byte at offset {offset} (after `{before}`)")]
    Utf8 { offset: usize, before: String },
    #[error("the spec must be a JSON object of parameter names, not {found}")]
    NotObject { found: &'static str },
    #[error("unknown key `{key}` (known: {known})")]
    UnknownKey { key: String, known: String },
    #[error("`{key}`: {msg}")]
    Key { key: String, msg: String },
    #[error("`{key}` = {value} at {at}: must be {allowed}")]
    OutOfRange {
        key: String,
        value: String,
        allowed: String,
        at: String,
    },
    #[error("the grid has {cells} cells ({shape}); at most {max} are allowed (flat indices must stay exact in f64, JSON and numpy)")]
    TooLarge {
        /// The product, or "more than 2^64" when it overflows.
        cells: String,
        shape: String,
        max: u64,
    },
}

fn key_err(key: &str, msg: impl Into<String>) -> SpecError {
    SpecError::Key {
        key: excerpt(key),
        msg: msg.into(),
    }
}

/// At most [`EXCERPT`] characters of `s`, control characters escaped,
/// with "…" when cut.
pub fn excerpt(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars().take(EXCERPT) {
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    if s.chars().nth(EXCERPT).is_some() {
        out.push('…');
    }
    out
}

/// A JSON value for a message: at most [`EXCERPT`] characters of it.
fn show(v: &Value) -> String {
    match v {
        Value::Array(a) if a.len() > 8 => format!("a list of {} values", a.len()),
        Value::Object(o) if o.len() > 4 => format!("an object of {} keys", o.len()),
        _ => excerpt(&v.to_string()),
    }
}

/// Parse a spec from the bytes of a file: refuses a byte-order mark and
/// invalid UTF-8 (naming the offset), then [`parse`].
pub fn parse_bytes(bytes: &[u8]) -> Result<Spec, SpecError> {
    if bytes.starts_with(&[0xEF, 0xBB, 0xBF]) {
        return Err(SpecError::Bom);
    }
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let offset = e.valid_up_to();
        let before = std::str::from_utf8(&bytes[offset.saturating_sub(EXCERPT)..offset])
            .unwrap_or("")
            .to_string();
        SpecError::Utf8 {
            offset,
            before: excerpt(&before),
        }
    })?;
    parse(text)
}

/// Parse a spec from JSON text. Checks keys, axis shapes, every value's
/// range (each axis value once) and the grid's size; the cross-field rules
/// over the whole grid are [`crate::sweep::grid::Grid::validate_all`]'s.
pub fn parse(text: &str) -> Result<Spec, SpecError> {
    if text.starts_with('\u{feff}') {
        return Err(SpecError::Bom);
    }
    let mut de = serde_json::Deserializer::from_str(text);
    let mut track = serde_path_to_error::Track::new();
    let parsed = TopLevel.deserialize(serde_path_to_error::Deserializer::new(&mut de, &mut track));
    let map = match parsed.and_then(|m| de.end().map(|()| m)) {
        Ok(m) => m,
        Err(e) => return Err(json_error(text, &track.path().to_string(), e)),
    };
    let map = match map {
        Ok(map) => map,
        Err(found) => return Err(SpecError::NotObject { found }),
    };
    let spec = from_map(map)?;
    crate::sweep::grid::check_size(&spec.axes)?;
    Ok(spec)
}

/// A JSON error with where it happened: the path (`freq[1]`), line and
/// column, and a short excerpt of the text there.
fn json_error(text: &str, path: &str, inner: serde_json::Error) -> SpecError {
    let mut at = String::new();
    if path != "." && !path.is_empty() {
        // "freq[1]" → in `freq` (at freq[1]): the key first, as other errors name it.
        let key = path.split(['[', '.']).next().unwrap_or(path);
        at.push_str(&format!(" in `{}`", excerpt(key)));
        if key != path {
            at.push_str(&format!(" (at {})", excerpt(path)));
        }
    }
    if inner.line() > 0 {
        let offset: usize = text
            .split_inclusive('\n')
            .take(inner.line() - 1)
            .map(str::len)
            .sum::<usize>()
            + inner.column().saturating_sub(1);
        let mut start = offset.min(text.len());
        while !text.is_char_boundary(start) {
            start -= 1;
        }
        let mut before = start.saturating_sub(EXCERPT / 2);
        while !text.is_char_boundary(before) {
            before -= 1;
        }
        let window: String = text[before..].chars().take(EXCERPT).collect();
        at.push_str(&format!(
            ", line {} column {} (near `{}`)",
            inner.line(),
            inner.column(),
            excerpt(&window)
        ));
    }
    // serde_json's message ends in its own " at line L column C".
    let msg = inner.to_string();
    let msg = match msg.rfind(" at line ") {
        Some(i) => msg[..i].to_string(),
        None => msg,
    };
    SpecError::Json { at, msg }
}

/// The top-level object, key order kept, or the kind of JSON found instead.
struct TopLevel;

impl<'de> DeserializeSeed<'de> for TopLevel {
    type Value = Result<IndexMap<String, Value>, &'static str>;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for TopLevel {
    type Value = Result<IndexMap<String, Value>, &'static str>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a JSON object")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut m: A) -> Result<Self::Value, A::Error> {
        let mut out = IndexMap::new();
        while let Some(key) = m.next_key::<String>()? {
            if out.contains_key(&key) {
                return Err(de::Error::custom(format!(
                    "duplicate key `{}` (each key may appear once)",
                    excerpt(&key)
                )));
            }
            let v = m.next_value_seed(Strict)?;
            out.insert(key, v);
        }
        Ok(Ok(out))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut s: A) -> Result<Self::Value, A::Error> {
        while s.next_element_seed(Strict)?.is_some() {}
        Ok(Err("a list"))
    }
    fn visit_bool<E>(self, _: bool) -> Result<Self::Value, E> {
        Ok(Err("a boolean"))
    }
    fn visit_i64<E>(self, _: i64) -> Result<Self::Value, E> {
        Ok(Err("a number"))
    }
    fn visit_u64<E>(self, _: u64) -> Result<Self::Value, E> {
        Ok(Err("a number"))
    }
    fn visit_f64<E>(self, _: f64) -> Result<Self::Value, E> {
        Ok(Err("a number"))
    }
    fn visit_str<E>(self, _: &str) -> Result<Self::Value, E> {
        Ok(Err("a string"))
    }
    fn visit_unit<E>(self) -> Result<Self::Value, E> {
        Ok(Err("null"))
    }
}

/// Any JSON value, refusing duplicate keys in every object at any depth.
struct Strict;

impl<'de> DeserializeSeed<'de> for Strict {
    type Value = Value;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for Strict {
    type Value = Value;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a JSON value")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut m: A) -> Result<Value, A::Error> {
        let mut out = serde_json::Map::new();
        while let Some(key) = m.next_key::<String>()? {
            if out.contains_key(&key) {
                return Err(de::Error::custom(format!(
                    "duplicate key `{}` (each key may appear once)",
                    excerpt(&key)
                )));
            }
            let v = m.next_value_seed(Strict)?;
            out.insert(key, v);
        }
        Ok(Value::Object(out))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut s: A) -> Result<Value, A::Error> {
        let mut out = Vec::new();
        while let Some(v) = s.next_element_seed(Strict)? {
            out.push(v);
        }
        Ok(Value::Array(out))
    }
    fn visit_bool<E>(self, v: bool) -> Result<Value, E> {
        Ok(Value::Bool(v))
    }
    fn visit_i64<E>(self, v: i64) -> Result<Value, E> {
        Ok(Value::from(v))
    }
    fn visit_u64<E>(self, v: u64) -> Result<Value, E> {
        Ok(Value::from(v))
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Value, E> {
        serde_json::Number::from_f64(v)
            .map(Value::Number)
            .ok_or_else(|| E::custom(format!("{v} is not a finite number")))
    }
    fn visit_str<E>(self, v: &str) -> Result<Value, E> {
        Ok(Value::String(v.to_string()))
    }
    fn visit_string<E>(self, v: String) -> Result<Value, E> {
        Ok(Value::String(v))
    }
    fn visit_unit<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }
}

fn known_keys() -> String {
    PARAMS
        .iter()
        .map(|d| d.name)
        .chain(NUMERICS.iter().map(|d| d.name))
        .chain(OTHER_KEYS.iter().copied())
        .collect::<Vec<_>>()
        .join(", ")
}

/// True for every key a spec may hold.
pub fn is_key(name: &str) -> bool {
    param_def(name).is_some() || numeric_def(name).is_some() || OTHER_KEYS.contains(&name)
}

fn from_map(map: IndexMap<String, Value>) -> Result<Spec, SpecError> {
    let mut base = Params::default();
    let mut numerics = Numerics::default();
    let mut axes = Vec::new();
    let mut backend = None;
    let mut authority_ratio = false;
    let mut hinge_given = false;
    let mut refine = None;
    for (key, value) in &map {
        let key = key.as_str();
        if let Some(d) = param_def(key) {
            param_value(d, key, value, &mut base, &mut axes)?;
            continue;
        }
        if let Some(d) = numeric_def(key) {
            numeric_value(d, key, value, &mut numerics)?;
            continue;
        }
        match key {
            "hinge" => {
                hinge_given = true;
                let parse_one = |v: &Value| -> Result<HingeKind, SpecError> {
                    v.as_str().and_then(|s| s.parse().ok()).ok_or_else(|| {
                        key_err(
                            key,
                            format!("{} is not one of {}", show(v), HingeKind::quoted_names()),
                        )
                    })
                };
                match labels(key, value, parse_one)? {
                    Labels::One(h) => base.hinge = h,
                    Labels::Axis(values) => axes.push(label_axis(key, AxisValues::Hinge(values))),
                }
            }
            "aero" | "cop" | "added_mass" => {
                let parse_one = |v: &Value| -> Result<ModelOption, SpecError> {
                    let text = match v {
                        Value::String(t) => t.clone(),
                        Value::Bool(b) if key == "added_mass" => b.to_string(),
                        _ => show(v),
                    };
                    ModelOption::parse(key, &text).map_err(|e| key_err(key, e))
                };
                match labels(key, value, parse_one)? {
                    Labels::One(o) => o.apply(&mut base),
                    Labels::Axis(values) => axes.push(label_axis(key, AxisValues::Option(values))),
                }
            }
            "backend" => {
                backend = Some(value.as_str().and_then(|s| s.parse().ok()).ok_or_else(|| {
                    key_err(
                        key,
                        format!(
                            "{} is not one of {}",
                            show(value),
                            BackendChoice::quoted_names()
                        ),
                    )
                })?)
            }
            "authority_ratio" => {
                authority_ratio = value
                    .as_bool()
                    .ok_or_else(|| key_err(key, format!("{} is not true or false", show(value))))?
            }
            "refine" => refine = Some(value),
            _ => {
                return Err(SpecError::UnknownKey {
                    key: excerpt(key),
                    known: known_keys(),
                })
            }
        }
    }
    let refine = refine
        .map(|v| crate::refine::spec::parse(v, &axes, authority_ratio))
        .transpose()
        .map_err(|(key, msg)| key_err(&key, msg))?;
    if !hinge_given {
        base.hinge = HingeKind::unnamed(map.contains_key("stop"));
    }
    numerics
        .validate()
        .map_err(|e| out_of_range(e, "the numerics"))?;
    Ok(Spec {
        axes,
        base,
        numerics,
        backend,
        authority_ratio,
        source: map,
        refine,
    })
}

impl Spec {
    /// The hinges the grid runs: the hinge axis's values, else the base's.
    pub fn hinges(&self) -> Vec<HingeKind> {
        self.axes
            .iter()
            .find_map(|a| match &a.values {
                AxisValues::Hinge(v) => Some(v.clone()),
                AxisValues::Number(_) | AxisValues::Option(_) => None,
            })
            .unwrap_or_else(|| vec![self.base.hinge])
    }

    /// Refuse a parameter key that no hinge of the grid reads
    /// (`{"hinge": "linear", "stop": 40}`), naming both
    /// ([`crate::params::check_hinge_uses`]). `parse` itself accepts it, so
    /// the explorer's rigid-twin queries (the sweep's k₀ with
    /// `hinge = rigid`) still parse.
    pub fn check_hinge_uses(&self) -> Result<(), SpecError> {
        let hinges = self.hinges();
        for (key, value) in &self.source {
            if let Some(d) = param_def(key) {
                let given = match value.as_f64() {
                    Some(v) => d.show(v),
                    None => show(value),
                };
                crate::params::check_hinge_uses(&hinges, d, &given)
                    .map_err(|e| key_err(key, e.to_string()))?;
            }
        }
        Ok(())
    }

    /// The likely unit slips of the grid ([`crate::params::plausibility`]
    /// of the base wing under each hinge with each axis value in turn), the
    /// first of each kind.
    pub fn plausibility(&self) -> Vec<crate::params::Implausible> {
        let mut out: Vec<crate::params::Implausible> = Vec::new();
        let mut push = |p: &Params| {
            for w in crate::params::plausibility(p) {
                if !out
                    .iter()
                    .any(|o| std::mem::discriminant(o) == std::mem::discriminant(&w))
                {
                    out.push(w);
                }
            }
        };
        for h in self.hinges() {
            let base = Params {
                hinge: h,
                ..self.base
            };
            push(&base);
            for a in self.axes.iter().filter(|a| a.key != "hinge") {
                for i in 0..a.len() {
                    let mut p = base;
                    a.apply(i, &mut p);
                    push(&p);
                }
            }
        }
        out
    }
}

/// A parameter key's value: a fixed value set on `base`, or an axis
/// pushed to `axes`; every value range-checked.
fn param_value(
    d: &crate::params::ParamDef,
    key: &str,
    value: &Value,
    base: &mut Params,
    axes: &mut Vec<Axis>,
) -> Result<(), SpecError> {
    match number_or_axis(key, value)? {
        Either::Scalar(v) => {
            d.check(v).map_err(|e| out_of_range(e, "its fixed value"))?;
            d.set_user(base, v);
        }
        Either::Axis(spacing, values) => {
            for (i, &v) in values.iter().enumerate() {
                d.check(v).map_err(|e| {
                    out_of_range(e, &format!("axis value {} of {}", i + 1, values.len()))
                })?;
            }
            axes.push(Axis {
                key: key.to_string(),
                spacing,
                values: AxisValues::Number(values),
            })
        }
    }
    Ok(())
}

/// A numerical setting's value (a number, or "auto" where the row takes
/// it), range-checked and set on `numerics`.
fn numeric_value(
    d: &crate::params::NumericDef,
    key: &str,
    value: &Value,
    numerics: &mut Numerics,
) -> Result<(), SpecError> {
    let v = match value {
        Value::Number(_) => Some(finite(key, value)?),
        Value::String(w) if d.auto && w == "auto" => None,
        _ => {
            return Err(key_err(
                key,
                format!(
                    "{} is not {} (numerics are scalars: they cannot be swept)",
                    show(value),
                    if d.auto {
                        "a number or \"auto\""
                    } else {
                        "a number"
                    }
                ),
            ))
        }
    };
    d.check_value(v)
        .map_err(|e| out_of_range(e, "its fixed value"))?;
    (d.set)(numerics, v);
    Ok(())
}

fn out_of_range(e: crate::params::ParamError, at: &str) -> SpecError {
    SpecError::OutOfRange {
        key: e.field.to_string(),
        value: e.value,
        allowed: e.allowed,
        at: at.to_string(),
    }
}

enum Either {
    Scalar(f64),
    Axis(Spacing, Vec<f64>),
}

/// A label key's value (`hinge`, the model options): one name for every
/// cell, or a non-empty list of them (an axis).
enum Labels<T> {
    One(T),
    Axis(Vec<T>),
}

fn labels<T>(
    key: &str,
    value: &Value,
    parse_one: impl Fn(&Value) -> Result<T, SpecError>,
) -> Result<Labels<T>, SpecError> {
    match value {
        Value::Array(list) if list.is_empty() => Err(key_err(key, "empty axis")),
        Value::Array(list) => Ok(Labels::Axis(
            list.iter().map(parse_one).collect::<Result<_, _>>()?,
        )),
        v => Ok(Labels::One(parse_one(v)?)),
    }
}

/// The axis of a label key, in list order.
fn label_axis(key: &str, values: AxisValues) -> Axis {
    Axis {
        key: key.to_string(),
        spacing: Spacing::List,
        values,
    }
}

fn finite(key: &str, v: &Value) -> Result<f64, SpecError> {
    match v.as_f64() {
        Some(x) if x.is_finite() => Ok(x),
        _ => Err(key_err(key, format!("{} is not a finite number", show(v)))),
    }
}

fn number_or_axis(key: &str, value: &Value) -> Result<Either, SpecError> {
    match value {
        Value::Number(_) => Ok(Either::Scalar(finite(key, value)?)),
        Value::Array(list) => {
            if list.is_empty() {
                return Err(key_err(key, "empty axis"));
            }
            if list.len() as u64 > MAX_AXIS_LEN {
                return Err(key_err(
                    key,
                    format!("an axis of {} values; at most {MAX_AXIS_LEN}", list.len()),
                ));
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
                        format!(
                            "unknown axis form `{}` (use a list, linspace or logspace)",
                            excerpt(other)
                        ),
                    ))
                }
            };
            let args = args.as_array().filter(|a| a.len() == 3).ok_or_else(|| {
                key_err(key, format!("{kind} takes [first, last, count]"))
            })?;
            let a = finite(key, &args[0])?;
            let b = finite(key, &args[1])?;
            let n = args[2].as_u64().ok_or_else(|| {
                key_err(
                    key,
                    format!("{kind} count {} is not a whole number ≥ 1", show(&args[2])),
                )
            })?;
            if n == 0 {
                return Err(key_err(key, "empty axis (count 0)"));
            }
            if n > MAX_AXIS_LEN {
                return Err(key_err(
                    key,
                    format!("{kind} count {n} is too large (at most {MAX_AXIS_LEN})"),
                ));
            }
            let n = n as usize;
            let values = match spacing {
                Spacing::Logspace => {
                    if !(a > 0.0 && b > 0.0) {
                        return Err(key_err(
                            key,
                            format!(
                                "logspace endpoints must be > 0 (they are values, not exponents): got {}, {}",
                                fmt_number(a),
                                fmt_number(b)
                            ),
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
            format!(
                "{} is not a number, a list, {{\"linspace\": [a, b, n]}} or {{\"logspace\": [a, b, n]}}",
                show(value)
            ),
        )),
    }
}

/// n evenly spaced points from a to b inclusive. (For endpoints near
/// ±f64::MAX, b − a overflows and the values come out infinite: the range
/// check then refuses them.)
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

    /// The model options are spec keys: a scalar sets the base, a list is a
    /// label axis; `cop` is the one the rigid twins ignore; bad values are
    /// refused naming the key and the allowed values.
    #[test]
    fn model_options_are_scalars_or_label_axes() {
        use crate::params::{AeroModel, CopModel};
        let s = parse(
            r#"{"aero": "dickinson1999", "cop": ["fixed", "moving"], "added_mass": [false, true]}"#,
        )
        .unwrap();
        assert_eq!(s.base.aero, AeroModel::Dickinson1999);
        assert_eq!(s.axes.len(), 2);
        assert!(s.axes[0].hinge_only() && !s.axes[1].hinge_only());
        let mut p = s.base;
        s.axes[0].apply(1, &mut p);
        s.axes[1].apply(1, &mut p);
        assert_eq!((p.cop, p.added_mass), (CopModel::Moving, true));
        assert_eq!(s.axes[1].value_json(1), Value::from(true));
        assert_eq!(s.axes[0].value_text(0), "fixed");
        assert!(parse(r#"{"added_mass": true}"#).unwrap().base.added_mass);
        for (bad, needle) in [
            (r#"{"aero": "paper2"}"#, "\"paper\", \"dickinson1999\""),
            (r#"{"cop": 3}"#, "\"fixed\", \"moving\""),
            (r#"{"added_mass": "yes"}"#, "false, true"),
            (r#"{"added_mass": []}"#, "empty axis"),
        ] {
            let e = parse(bad).unwrap_err().to_string();
            assert!(e.contains(needle), "{bad}: {e}");
        }
    }

    #[test]
    fn explicit_hinge_wins_over_stop_and_a_stop_it_ignores_is_refused() {
        let s = parse(r#"{"stop": 30, "hinge": "linear"}"#).unwrap();
        assert_eq!(s.base.hinge, HingeKind::Linear);
        let e = s.check_hinge_uses().unwrap_err().to_string();
        assert!(
            e.contains("`stop`") && e.contains("30°") && e.contains("linear"),
            "{e}"
        );
        let s = parse(r#"{"k0": [1, 2], "hinge": "rigid"}"#).unwrap();
        let e = s.check_hinge_uses().unwrap_err().to_string();
        assert!(e.contains("`k0`") && e.contains("rigid"), "{e}");
        // A hinge axis that includes the stop hinge reads the stop.
        let s = parse(r#"{"stop": 30, "hinge": ["linear", "stop"]}"#).unwrap();
        assert!(s.check_hinge_uses().is_ok());
        assert!(parse(r#"{"stop": 30}"#).unwrap().check_hinge_uses().is_ok());
    }

    #[test]
    fn slips_are_found_on_axes_under_each_hinge() {
        let s =
            parse(r#"{"freq": [0.12, 120], "stop": 0.7, "hinge": ["linear", "stop"]}"#).unwrap();
        let w: Vec<String> = s.plausibility().iter().map(|w| w.to_string()).collect();
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(w[0].contains("did you mean 120 Hz"), "{w:?}");
        assert!(
            w[1].contains("stop = 0.7°") && w[1].contains("radians"),
            "{w:?}"
        );
        assert!(parse(r#"{"freq": [100, 120]}"#)
            .unwrap()
            .plausibility()
            .is_empty());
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
            (r#"{"kappa": 0.5, "kappa": 0.6}"#, "duplicate key `kappa`"),
            (
                r#"{"k0": {"logspace": [1, 2, 3], "logspace": [1, 2, 4]}}"#,
                "duplicate key `logspace`",
            ),
            (r#"{"freq": 1e308}"#, "`freq` = 1e308"),
            (r#"{"mmax": 0}"#, "`mmax` = 0"),
            (r#"{"transient": 4294967295}"#, "`transient` = 4294967295"),
            (
                r#"{"steps": 12345678901234567890123}"#,
                "`steps` = 1.2345678901234568e22",
            ),
            (r#"{"average": 2.5}"#, "`average` = 2.5"),
            (
                r#"{"steps": 1000000, "transient": 1000000}"#,
                "`steps` = 1000000",
            ),
        ] {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.contains(key), "{text}: {e}");
        }
    }

    #[test]
    fn hostile_bytes_are_errors_with_bounded_messages() {
        let long_key = format!(r#"{{"{}": 1}}"#, "k".repeat(100_000));
        let deep = "[".repeat(100_000);
        let long_value = format!(r#"{{"hinge": "{}"}}"#, "x".repeat(100_000));
        for bytes in [
            "\u{feff}{\"freq\": 100}".as_bytes(),
            b"\xef\xbb\xbf{\"freq\": 100}",
            b"{\"freq\": [100, \xff]}",
            "{\"freq\": é}".as_bytes(),
            "{\"fréq\": 1, é".as_bytes(),
            b"[1, 2]",
            b"",
            b"{\"freq\": 100} trailing",
            long_key.as_bytes(),
            long_value.as_bytes(),
            deep.as_bytes(),
        ] {
            let e = parse_bytes(bytes).unwrap_err().to_string();
            assert!(e.chars().count() < 400, "{} chars: {e}", e.len());
        }
        assert!(matches!(
            parse_bytes(b"\xef\xbb\xbf{}"),
            Err(SpecError::Bom)
        ));
        let e = parse_bytes(b"{\"freq\": [100, \xff]}")
            .unwrap_err()
            .to_string();
        assert!(e.contains("offset 15"), "{e}");
        let e = parse(&long_key).unwrap_err().to_string();
        assert!(e.contains(&format!("`{}…`", "k".repeat(EXCERPT))), "{e}");
    }

    /// Numerics serialised (serde, as reproduce and identities write them)
    /// parse back as the same numerics: "auto" and fixed transients alike.
    #[test]
    fn serialised_numerics_parse_back() {
        for num in [
            Numerics::default(),
            Numerics {
                transient: crate::params::Transient::Fixed(7),
                settle_tol: 3e-6,
                max_transient: 50,
                ..Numerics::default()
            },
        ] {
            let mut v = serde_json::json!({"kappa": [0.45, 0.55]});
            if let serde_json::Value::Object(n) = serde_json::to_value(num).unwrap() {
                v.as_object_mut().unwrap().extend(n);
            }
            assert_eq!(parse(&v.to_string()).unwrap().numerics, num, "{v}");
        }
        let e = parse(r#"{"transient": "sometimes"}"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("`transient`") && e.contains("\"auto\""), "{e}");
        let e = parse(r#"{"average": "auto"}"#).unwrap_err().to_string();
        assert!(e.contains("`average`") && e.contains("not a number"), "{e}");
    }

    #[test]
    fn every_table_row_is_a_key_with_its_unit() {
        for d in crate::params::PARAMS {
            let s = parse(&format!(r#"{{"{}": [{}]}}"#, d.name, d.default)).unwrap();
            assert_eq!(s.axes[0].unit(), d.unit);
            assert_eq!(s.axes[0].hinge_only(), !d.rigid);
            let mut p = Params::default();
            s.axes[0].apply(0, &mut p);
            assert_eq!(p, Params::default(), "{}", d.name);
        }
        for d in crate::params::NUMERICS {
            assert!(is_key(d.name));
        }
    }
}
