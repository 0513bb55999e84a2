//! What the explorer shows: a list of named [`Dataset`] groups (the sweep
//! `""`, `rigid`, `reduced`, `reduced/operating_point`, …) and the JSON the
//! API answers with: the description of every group, 2-D slices, single
//! cells, and the whole data inlined for a static page.
//!
//! Fields are addressed as `group/variable` (`rigid/yaw`,
//! `reduced/authority_ratio`), the sweep's own as plain `variable`; every
//! group also has the pseudo-field `status` (its status codes).

use indexmap::IndexMap;
use ndarray::ArrayD;
use serde_json::{json, Map, Value};

use super::error::{one_of, ApiError, ExploreError};
use crate::dataset::{Coord, Dataset, Dim, Spacing, STATUS_NOT_RUN};
use crate::summary::Status;

/// One named dataset.
#[derive(Clone, Debug)]
pub struct Group {
    /// `""` for the sweep, else the store's group path (`rigid`, `reduced`, …).
    pub name: String,
    pub data: Dataset,
}

/// The datasets of one sweep directory, ready to be served.
#[derive(Clone, Debug)]
pub struct Explorer {
    pub groups: Vec<Group>,
    /// Shown as the page's title (the directory's name).
    pub title: String,
    /// The sweep's spec as written (`attrs["spec"]` of the sweep group):
    /// its scalar entries are the parameters every cell shares.
    pub spec: Map<String, Value>,
    /// The sweep's `arithmetic` attribute (`cpu_f64`, `cpu_f32x8_fma`,
    /// `gpu_f32`, …): what a cell's `simulate` line must run to reproduce it.
    pub arithmetic: Option<String>,
    /// A refined sweep's simulated cells, per group ([`super::samples`]);
    /// `None` for a uniform sweep.
    pub simulated: Option<Vec<ArrayD<bool>>>,
}

/// The pseudo-field that every group has: its status codes.
pub const STATUS_FIELD: &str = "status";

/// Name of a status code, for hover text and counts.
pub fn status_name(code: u8) -> &'static str {
    if code == STATUS_NOT_RUN {
        return "not_run";
    }
    if code == crate::dataset::STATUS_INFERRED {
        return "inferred";
    }
    if code == crate::status_counts::SYMMETRY_BROKEN {
        return "symmetry_broken";
    }
    Status::from_code(code as u32).map_or("unknown", Status::name)
}

/// Fields drawn with the diverging map (white at zero), and those whose zero
/// contour is drawn (the authorities and the yaw torque itself).
pub fn signed_field(var: &str) -> (bool, bool) {
    match var {
        "authority" | "authority_ratio" | "yaw" | "rigid_authority" => (true, true),
        "phi_mean" | "power_aero" => (true, false),
        _ => (false, false),
    }
}

/// JSON numbers for an f64 slice; NaN and ±∞ become `null`.
fn num(x: f64) -> Value {
    if x.is_finite() {
        Value::from(x)
    } else {
        Value::Null
    }
}

/// A dimension as the API describes it.
pub fn dim_json(d: &Dim) -> Value {
    let (kind, values) = match &d.coord {
        Coord::Number(v) => ("number", v.iter().map(|&x| num(x)).collect::<Vec<_>>()),
        Coord::Label(v) => (
            "label",
            v.iter()
                .map(|s| Value::from(s.as_str()))
                .collect::<Vec<_>>(),
        ),
    };
    json!({
        "name": d.name,
        "units": d.units,
        "unit_text": crate::units::pretty(&d.units),
        "long_name": d.long_name,
        "spacing": match d.spacing {
            Spacing::List => "list",
            Spacing::Linspace => "linspace",
            Spacing::Logspace => "logspace",
        },
        "kind": kind,
        "values": values,
    })
}

/// Parameters every simulation accepts at `/api/simulate` (the `simulate`
/// flags in snake_case) that a cell's coordinates or the spec may set.
pub fn is_simulate_key(key: &str) -> bool {
    super::simulate::keys().contains(&key)
}

impl Explorer {
    /// Serve `groups` (at least one; names unique). The sweep group `""`, if
    /// present, supplies the spec in its `attrs["spec"]`.
    pub fn new(title: &str, groups: Vec<Group>) -> Result<Explorer, ExploreError> {
        if groups.is_empty() {
            return Err(ExploreError::Empty);
        }
        for (i, g) in groups.iter().enumerate() {
            if groups[..i].iter().any(|h| h.name == g.name) {
                return Err(ExploreError::DuplicateGroup(g.name.clone()));
            }
        }
        let main = groups.iter().find(|g| g.name.is_empty()).or(groups.first());
        let attr = |k: &str| main.and_then(|g| g.data.attrs.get(k));
        let spec = attr("spec")
            .and_then(Value::as_object)
            .cloned()
            .unwrap_or_default();
        let arithmetic = attr("arithmetic").and_then(Value::as_str).map(String::from);
        Ok(Explorer {
            simulated: super::samples::simulated(&groups),
            groups,
            title: title.to_string(),
            spec,
            arithmetic,
        })
    }

    /// The field's qualified name.
    fn qualified(group: &str, var: &str) -> String {
        if group.is_empty() {
            var.to_string()
        } else {
            format!("{group}/{var}")
        }
    }

    /// Every field name, qualified, in group order (status last per group).
    pub fn field_names(&self) -> Vec<String> {
        self.groups
            .iter()
            .flat_map(|g| {
                g.data
                    .vars
                    .keys()
                    .map(|v| Self::qualified(&g.name, v))
                    .chain(std::iter::once(Self::qualified(&g.name, STATUS_FIELD)))
                    .collect::<Vec<_>>()
            })
            .collect()
    }

    /// Find field `name`: its group and variable (`None` for `status`).
    pub fn field<'a>(&'a self, name: &'a str) -> Result<(&'a Group, Option<&'a str>), ApiError> {
        let mut best: Option<(&Group, &str)> = None;
        for g in &self.groups {
            let var = if g.name.is_empty() {
                Some(name)
            } else {
                name.strip_prefix(g.name.as_str())
                    .and_then(|r| r.strip_prefix('/'))
            };
            if let Some(var) = var {
                if var == STATUS_FIELD || g.data.vars.contains_key(var) {
                    // The longest group prefix wins (reduced/operating_point/x).
                    if best.is_none_or(|(b, _)| b.name.len() < g.name.len()) {
                        best = Some((g, var));
                    }
                }
            }
        }
        match best {
            Some((g, v)) if v == STATUS_FIELD => Ok((g, None)),
            Some((g, v)) => Ok((g, Some(v))),
            None => Err(ApiError::bad("name", name, one_of(self.field_names()))),
        }
    }

    /// The group named `name`.
    pub fn group(&self, name: &str) -> Result<&Group, ApiError> {
        self.groups.iter().find(|g| g.name == name).ok_or_else(|| {
            ApiError::bad(
                "group",
                name,
                one_of(self.groups.iter().map(|g| match g.name.as_str() {
                    "" => "\"\" (the sweep)".to_string(),
                    n => format!("\"{n}\""),
                })),
            )
        })
    }

    /// The field shown first: authority ratio, else authority, else yaw.
    pub fn default_field(&self) -> String {
        for f in ["reduced/authority_ratio", "reduced/authority", "yaw"] {
            if self.field(f).is_ok() {
                return f.to_string();
            }
        }
        self.field_names()[0].clone()
    }

    /// The spec's scalars that `/api/simulate` accepts: what every cell shares.
    pub fn base_params(&self) -> Map<String, Value> {
        self.spec
            .iter()
            .filter(|(k, v)| {
                is_simulate_key(k) && (v.is_number() || v.is_string() || v.is_boolean())
            })
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect()
    }

    /// `GET /api/sweep`.
    pub fn sweep_json(&self, simulate: bool) -> Value {
        let groups: Vec<Value> = self
            .groups
            .iter()
            .map(|g| {
                let mut fields: Vec<Value> = g
                    .data
                    .vars
                    .iter()
                    .map(|(name, v)| {
                        let (signed, zero) = signed_field(name);
                        json!({
                            "name": Self::qualified(&g.name, name),
                            "group": g.name,
                            "var": name,
                            "units": v.units,
                            "unit_text": crate::units::pretty(&v.units),
                            "long_name": v.long_name,
                            "signed": signed,
                            "zero_contour": zero,
                        })
                    })
                    .collect();
                fields.push(json!({
                    "name": Self::qualified(&g.name, STATUS_FIELD),
                    "group": g.name,
                    "var": STATUS_FIELD,
                    "units": "",
                    "unit_text": "",
                    "long_name": "status (0 ok, 1 not_periodic, 2 diverged, 255 not run)",
                    "signed": false,
                    "zero_contour": false,
                    "status": true,
                }));
                json!({
                    "name": g.name,
                    "label": if g.name.is_empty() { "sweep" } else { g.name.as_str() },
                    "dims": g.data.dims.iter().map(dim_json).collect::<Vec<_>>(),
                    "cells": g.data.len(),
                    "fields": fields,
                    "status_counts": status_counts(&g.data),
                })
            })
            .collect();
        let main = self
            .groups
            .iter()
            .find(|g| g.name.is_empty())
            .unwrap_or(&self.groups[0]);
        json!({
            "title": self.title,
            "axes": main.data.dims.iter().map(dim_json).collect::<Vec<_>>(),
            "status_counts": status_counts(&main.data),
            "fields": groups.iter().flat_map(|g| g["fields"].as_array().cloned().unwrap_or_default()).collect::<Vec<_>>(),
            "default_field": self.default_field(),
            "groups": groups,
            "refine": main.data.attrs.get("refine").cloned().unwrap_or(Value::Null),
            "simulate": {
                "enabled": simulate,
                "base": self.base_params(),
                "keys": super::simulate::keys(),
                "limits": super::simulate::Limits::default().to_json(),
                "kappa_scan": super::simulate::KAPPA_SCAN,
            },
        })
    }

    /// `GET /api/field`: field `name` over dimensions `x` and `y` (rows: y),
    /// the group's other dimensions fixed by `at` (nearest value) or at
    /// their middle value.
    pub fn field_json(
        &self,
        name: &str,
        x: Option<&str>,
        y: Option<&str>,
        at: &[(String, String)],
    ) -> Result<Value, ApiError> {
        let (g, var) = self.field(name)?;
        let ds = &g.data;
        let (xi, yi) = pick_xy(ds, name, x, y)?;
        let fixed = fixed_cells(ds, name, (xi, yi), at)?;
        let data = var.map(|v| &ds.vars[v]);
        let mut cut = slice_values(ds, data, &fixed, (xi, yi));
        let (units, long_name) = match data {
            Some(d) => (d.units.clone(), d.long_name.clone()),
            None => (String::new(), "status".to_string()),
        };
        let (signed, zero) = var.map_or((false, false), signed_field);
        let simulated = self.simulated_rows(g, &fixed, (xi, yi));
        let at_json: Map<String, Value> = (0..ds.dims.len())
            .filter(|&k| Some(k) != xi && Some(k) != yi)
            .map(|k| {
                (
                    ds.dims[k].name.clone(),
                    json!({"index": fixed[k], "value": coord_json(&ds.dims[k], fixed[k])}),
                )
            })
            .collect();
        Ok(json!({
            "name": name,
            "group": g.name,
            "var": var.unwrap_or(STATUS_FIELD),
            "unit_text": crate::units::pretty(&units),
            "units": units,
            "long_name": long_name,
            "signed": signed,
            "zero_contour": zero,
            "x": xi.map(|k| dim_json(&ds.dims[k])),
            "y": yi.map(|k| dim_json(&ds.dims[k])),
            "at": at_json,
            "values": cut.values,
            "status": cut.codes,
            "simulated": simulated,
            "range": if cut.lo <= cut.hi { json!({"min": cut.lo, "max": cut.hi}) } else { Value::Null },
            "limit": percentile95(&mut cut.abs_ok).map_or(Value::Null, Value::from),
        }))
    }

    /// `GET /api/cell`: one cell of `group` by index along every dimension.
    pub fn cell_json(&self, group: &str, index: &[usize]) -> Result<Value, ApiError> {
        let g = self.group(group)?;
        let ds = &g.data;
        let shape = ds.shape();
        if index.len() != shape.len() {
            return Err(ApiError::bad(
                "index",
                format!("{index:?}"),
                if shape.is_empty() {
                    "empty: this group is a single cell, with no dimension".to_string()
                } else {
                    format!(
                        "{} comma-separated indices, one per dimension ({})",
                        shape.len(),
                        ds.dim_names().join(", ")
                    )
                },
            ));
        }
        for (k, (&i, &n)) in index.iter().zip(&shape).enumerate() {
            if i >= n {
                return Err(ApiError::bad(
                    "index",
                    format!("{i} along {}", ds.dims[k].name),
                    format!("an index in 0..{}", n),
                ));
            }
        }
        let params: Map<String, Value> = ds
            .dims
            .iter()
            .zip(index)
            .map(|(d, &i)| (d.name.clone(), coord_json(d, i)))
            .collect();
        let ix = ndarray::IxDyn(index);
        let values: Map<String, Value> = ds
            .vars
            .iter()
            .map(|(n, v)| (n.clone(), num(v.data[&ix])))
            .collect();
        let units: Map<String, Value> = ds
            .vars
            .iter()
            .map(|(n, v)| (n.clone(), Value::from(v.units.as_str())))
            .collect();
        let code = ds.status[&ix];
        Ok(json!({
            "group": g.name,
            "index": index,
            "params": params,
            "units": units,
            "dim_units": ds.dims.iter().map(|d| (d.name.clone(), Value::from(d.units.as_str()))).collect::<Map<_, _>>(),
            "values": values,
            "status": status_name(code),
            "status_code": code,
            "simulate": self.simulate_query(g, index),
            "command": self.command(g, index),
        }))
    }

    /// The `flapscape simulate …` line of a cell ([`super::command`]).
    pub fn command(&self, g: &Group, index: &[usize]) -> Value {
        let arithmetic = self.arithmetic.as_deref();
        let args = super::command::simulate_args(
            &self.simulate_query(g, index),
            &g.data.dim_names(),
            arithmetic,
        );
        super::command::command_json(&args, arithmetic)
    }

    /// A refined sweep's simulated cells of `g`'s x–y slice, rows y (null
    /// for a uniform sweep).
    fn simulated_rows(
        &self,
        g: &Group,
        fixed: &[usize],
        xy: (Option<usize>, Option<usize>),
    ) -> Value {
        let Some(all) = &self.simulated else {
            return Value::Null;
        };
        let k = self.groups.iter().position(|h| h.name == g.name);
        let mask = &all[k.expect("g is one of the groups")];
        let rows = slice_rows(&g.data.shape(), fixed, xy, |idx| Value::from(mask[idx]));
        Value::from(rows)
    }

    /// The `/api/simulate` parameters of a cell: the spec's scalars, then the
    /// cell's coordinates (those that are simulate keys); a rigid-twin cell
    /// has `hinge = rigid`.
    pub fn simulate_query(&self, g: &Group, index: &[usize]) -> Map<String, Value> {
        let mut q = self.base_params();
        for (d, &i) in g.data.dims.iter().zip(index) {
            if is_simulate_key(&d.name) {
                q.insert(d.name.clone(), coord_json(d, i));
            }
        }
        // A parameter the group holds per cell (the operating point's `freq`).
        for (name, v) in &g.data.vars {
            let x = v.data[ndarray::IxDyn(index)];
            let param = crate::params::param_def(name).is_some();
            if param && g.data.dim_index(name).is_err() && x.is_finite() {
                q.insert(name.clone(), num(x));
            }
        }
        if g.name == "rigid" {
            q.insert("hinge".into(), Value::from("rigid"));
        }
        q
    }

    /// Every group's full arrays, for a static page (numbers rounded to f32,
    /// NaN as null; flat, row-major).
    pub fn inline_json(&self) -> Value {
        let groups: IndexMap<String, Value> = self
            .groups
            .iter()
            .map(|g| {
                let vars: Map<String, Value> = g
                    .data
                    .vars
                    .iter()
                    .map(|(n, v)| {
                        let flat: Vec<Value> = v
                            .data
                            .iter()
                            .map(|&x| {
                                if x.is_finite() && (x as f32).is_finite() {
                                    // f32's shortest round-trip text: 7 digits, short JSON.
                                    serde_json::from_str(&format!("{}", x as f32))
                                        .unwrap_or(Value::Null)
                                } else {
                                    Value::Null
                                }
                            })
                            .collect();
                        (n.clone(), Value::Array(flat))
                    })
                    .collect();
                let simulated = self.simulated.as_ref().map(|all| {
                    let k = self.groups.iter().position(|h| h.name == g.name).expect("a group");
                    all[k].iter().map(|&b| u8::from(b)).collect::<Vec<u8>>()
                });
                (
                    g.name.clone(),
                    json!({"status": g.data.status.iter().copied().collect::<Vec<u8>>(), "vars": vars, "simulated": simulated}),
                )
            })
            .collect();
        json!({ "sweep": self.sweep_json(false), "groups": groups })
    }
}

/// Cells per status name.
/// The x and y dimensions of a field's slice: as named, else the first
/// two with more than one value (x the first dimension when none has).
fn pick_xy(
    ds: &Dataset,
    name: &str,
    x: Option<&str>,
    y: Option<&str>,
) -> Result<(Option<usize>, Option<usize>), ApiError> {
    let names = one_of(ds.dim_names());
    let find = |key: &str, n: &str| {
        ds.dim_index(n)
            .map_err(|_| ApiError::bad(key, n, format!("a dimension of {name}: {names}")))
    };
    let free: Vec<usize> = (0..ds.dims.len())
        .filter(|&k| ds.dims[k].len() > 1)
        .collect();
    let xi = match x {
        Some(n) => Some(find("x", n)?),
        None => free.first().copied().or((!ds.dims.is_empty()).then_some(0)),
    };
    let yi = match y {
        Some(n) => Some(find("y", n)?),
        None => free.iter().copied().find(|&k| Some(k) != xi),
    };
    if xi.is_some() && xi == yi {
        return Err(ApiError::bad(
            "y",
            y.unwrap_or(""),
            "a dimension other than x",
        ));
    }
    Ok((xi, yi))
}

/// The cell of every dimension: from `at` (nearest value; each dimension
/// once, not x or y), else the middle one.
fn fixed_cells(
    ds: &Dataset,
    name: &str,
    (xi, yi): (Option<usize>, Option<usize>),
    at: &[(String, String)],
) -> Result<Vec<usize>, ApiError> {
    let names = one_of(ds.dim_names());
    let mut fixed: Vec<usize> = ds.dims.iter().map(|d| d.len() / 2).collect();
    let mut seen: Vec<&str> = Vec::new();
    for (n, v) in at {
        let k = ds
            .dim_index(n)
            .map_err(|_| ApiError::bad("at", n, format!("a dimension of {name}: {names}")))?;
        let bad = |allowed: &str| ApiError::bad("at", format!("{n}={v}"), allowed.to_string());
        if Some(k) == xi || Some(k) == yi {
            return Err(bad("a dimension other than x and y"));
        }
        if seen.contains(&n.as_str()) {
            return Err(bad("each dimension once"));
        }
        seen.push(n);
        fixed[k] = coord_index(&ds.dims[k], v).map_err(|allowed| bad(&allowed))?;
    }
    Ok(fixed)
}

/// A field's x–y slice as JSON rows, its status codes, and the range and
/// |values| of its ok cells.
struct SliceValues {
    values: Vec<Value>,
    codes: Vec<Value>,
    lo: f64,
    hi: f64,
    abs_ok: Vec<f64>,
}

/// The slice of `data` (None: the status codes) with every dimension but
/// x and y at `fixed`.
fn slice_values(
    ds: &Dataset,
    data: Option<&crate::dataset::Variable>,
    fixed: &[usize],
    xy: (Option<usize>, Option<usize>),
) -> SliceValues {
    let shape = ds.shape();
    let slice = data.and_then(|d| d.data.as_slice());
    let status_slice = ds.status.as_slice();
    let (mut lo, mut hi, mut abs_ok) = (f64::INFINITY, f64::NEG_INFINITY, Vec::new());
    let rows = slice_rows(&shape, fixed, xy, |idx| {
        let flat = idx
            .iter()
            .zip(&shape)
            .fold(0usize, |acc, (&a, &n)| acc * n + a);
        let s = status_slice.map_or_else(|| ds.status[idx], |st| st[flat]);
        let z = match (data, slice) {
            (None, _) => s as f64,
            (Some(_), Some(sl)) => sl[flat],
            (Some(d), None) => d.data[idx],
        };
        let drawn = s == Status::Ok as u8 || s == crate::dataset::STATUS_INFERRED;
        if (data.is_none() || drawn) && z.is_finite() {
            lo = lo.min(z);
            hi = hi.max(z);
            abs_ok.push(z.abs());
        }
        (num(z), Value::from(s))
    });
    let (values, codes) = rows
        .into_iter()
        .map(|row| {
            let (v, c): (Vec<Value>, Vec<Value>) = row.into_iter().unzip();
            (Value::Array(v), Value::Array(c))
        })
        .unzip();
    SliceValues {
        values,
        codes,
        lo,
        hi,
        abs_ok,
    }
}

/// `cell(index)` over the x–y slice through `fixed` (every other dimension
/// held), as rows along y of cells along x.
fn slice_rows<T>(
    shape: &[usize],
    fixed: &[usize],
    (xi, yi): (Option<usize>, Option<usize>),
    mut cell: impl FnMut(&[usize]) -> T,
) -> Vec<Vec<T>> {
    let nx = xi.map_or(1, |k| shape[k]);
    let ny = yi.map_or(1, |k| shape[k]);
    let mut idx = fixed.to_vec();
    (0..ny)
        .map(|j| {
            (0..nx)
                .map(|i| {
                    if let Some(k) = xi {
                        idx[k] = i;
                    }
                    if let Some(k) = yi {
                        idx[k] = j;
                    }
                    cell(&idx)
                })
                .collect()
        })
        .collect()
}

fn status_counts(ds: &Dataset) -> Map<String, Value> {
    let mut m = Map::new();
    for s in Status::ALL {
        m.insert(s.name().to_string(), Value::from(0u64));
    }
    for (code, n) in ds.status_counts() {
        let k = status_name(code).to_string();
        let prev = m.get(&k).and_then(Value::as_u64).unwrap_or(0);
        m.insert(k, Value::from(prev + n));
    }
    m
}

/// The 95th percentile of |value| over ok cells: the diverging map's limit.
fn percentile95(a: &mut [f64]) -> Option<f64> {
    if a.is_empty() {
        return None;
    }
    a.sort_by(f64::total_cmp);
    let lim = a[((a.len() - 1) as f64 * 0.95).round() as usize];
    Some(if lim > 0.0 { lim } else { a[a.len() - 1] })
}

/// Coordinate `i` of `d` as JSON.
pub fn coord_json(d: &Dim, i: usize) -> Value {
    match &d.coord {
        Coord::Number(v) => num(v[i]),
        Coord::Label(v) => Value::from(v[i].as_str()),
    }
}

/// The index along `d` of `text`: the nearest number, or the exact label.
/// On failure, the allowed values in words.
pub fn coord_index(d: &Dim, text: &str) -> Result<usize, String> {
    match &d.coord {
        Coord::Number(v) => {
            let x: f64 = text
                .trim()
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .ok_or_else(|| {
                    format!(
                        "a finite number in {} (the nearest value is taken)",
                        d.units
                    )
                })?;
            Ok(v.iter()
                .enumerate()
                .min_by(|p, q| (p.1 - x).abs().total_cmp(&(q.1 - x).abs()))
                .map(|(j, _)| j)
                .unwrap_or(0))
        }
        Coord::Label(v) => v.iter().position(|s| s == text).ok_or_else(|| one_of(v)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::Variable;
    use ndarray::{ArrayD, IxDyn};

    fn ds() -> Dataset {
        let dims = vec![
            Dim {
                name: "freq".into(),
                units: "Hz".into(),
                long_name: "drive frequency".into(),
                spacing: Spacing::Linspace,
                coord: Coord::Number(vec![100.0, 150.0, 200.0]),
            },
            Dim {
                name: "hinge".into(),
                units: "".into(),
                long_name: "hinge".into(),
                spacing: Spacing::List,
                coord: Coord::Label(vec!["linear".into(), "stop".into()]),
            },
        ];
        let mut d = Dataset::new(dims);
        let data = ArrayD::from_shape_fn(IxDyn(&[3, 2]), |i| (10 * i[0] + i[1]) as f64);
        d.insert(
            "yaw",
            Variable {
                units: "uN m".into(),
                long_name: "yaw".into(),
                description: String::new(),
                flags: Vec::new(),
                data,
            },
        )
        .unwrap();
        let mut st = ArrayD::zeros(IxDyn(&[3, 2]));
        st[[2, 1]] = 2u8;
        d.set_status(st).unwrap();
        d
    }

    #[test]
    fn slices_index_row_major_and_mask_status() {
        let e = Explorer::new(
            "t",
            vec![Group {
                name: String::new(),
                data: ds(),
            }],
        )
        .unwrap();
        let v = e
            .field_json("yaw", Some("hinge"), Some("freq"), &[])
            .unwrap();
        // rows are y (freq), columns x (hinge): value 10·i_freq + i_hinge
        assert_eq!(v["values"][2][1], json!(21.0));
        assert_eq!(v["values"][1][0], json!(10.0));
        assert_eq!(v["status"][2][1], json!(2));
        // the diverged cell does not enter the range
        assert_eq!(v["range"]["max"], json!(20.0));
        let c = e.cell_json("", &[1, 1]).unwrap();
        assert_eq!(c["params"]["freq"], json!(150.0));
        assert_eq!(c["params"]["hinge"], json!("stop"));
        assert_eq!(c["values"]["yaw"], json!(11.0));
        assert_eq!(c["simulate"]["hinge"], json!("stop"));
        assert!(e.field_json("yaw", Some("k0"), None, &[]).is_err());
        // A parameter held per cell (as the operating point holds each
        // design's freq) is simulated and written on the cell's line.
        let mut op = ds();
        let k0 = op.vars["yaw"].clone();
        op.insert("k0", k0).unwrap();
        let g = Group {
            name: "reduced/operating_point".into(),
            data: op,
        };
        assert_eq!(e.simulate_query(&g, &[1, 1])["k0"], json!(11.0));
        let line = e.command(&g, &[1, 1])["text"].as_str().unwrap().to_string();
        assert!(line.contains("--k0 11 "), "{line}");
        assert!(e.cell_json("", &[3, 0]).is_err());
    }
}
