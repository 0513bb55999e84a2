//! The one labelled-array type between the results store and its readers.
//!
//! A [`Dataset`] is what a sweep (or a reduction of it) *is*, independent of
//! how it is stored: named dimensions with coordinate values, units and
//! spacing; named floating-point variables over all of those dimensions; and
//! a status array (MODEL.md §6 codes) over the same dimensions. Only
//! `sweep::store` knows the on-disk format; `reduce`, `plot`, `reproduce` and
//! `explore` take and give `Dataset`s.
//!
//! Layout: row-major (C order), dimensions in `dims` order, the last fastest,
//! exactly as a sweep spec lists its axes. [`grid_dims`] labels a grid and
//! [`SummaryColumns`] gathers its summaries: the sweep, the in-memory runs
//! and the tests build datasets of grids this one way. Units are UDUNITS
//! spellings; [`crate::units::pretty`] makes them readable at display.

use indexmap::IndexMap;
use ndarray::{ArrayD, IxDyn};
use serde::{Deserialize, Serialize};

use crate::summary::Summary;
use crate::sweep::grid::Grid;
use crate::sweep::spec::{Axis, AxisValues, Spec};

/// How an axis was written in the spec (kept so plots can use log axes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Spacing {
    List,
    Linspace,
    Logspace,
}

/// The coordinate values along one dimension, in user units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Coord {
    /// Numbers in the dimension's `units` (Hz, degree, uN m rad-1, …).
    Number(Vec<f64>),
    /// Names (the hinge axis: "linear", "stop", "rigid").
    Label(Vec<String>),
}

impl Coord {
    pub fn len(&self) -> usize {
        match self {
            Coord::Number(v) => v.len(),
            Coord::Label(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The values as numbers, or None for a label axis.
    pub fn numbers(&self) -> Option<&[f64]> {
        match self {
            Coord::Number(v) => Some(v),
            Coord::Label(_) => None,
        }
    }

    /// Value `i` as text, for messages, labels and CSV.
    pub fn text(&self, i: usize) -> String {
        match self {
            Coord::Number(v) => format!("{}", v[i]),
            Coord::Label(v) => v[i].clone(),
        }
    }
}

/// One dimension: the swept parameter's spec key, its unit and values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dim {
    /// The spec key (`freq`, `k0`, `kappa`, `stop`, `hinge`, …).
    pub name: String,
    /// UDUNITS spelling of the user-facing unit (`Hz`, `degree`,
    /// `uN m rad-1`, `1` for dimensionless, `` for labels).
    pub units: String,
    /// In words, for plots and attributes ("drive frequency").
    pub long_name: String,
    pub spacing: Spacing,
    pub coord: Coord,
}

impl Dim {
    pub fn len(&self) -> usize {
        self.coord.len()
    }

    pub fn is_empty(&self) -> bool {
        self.coord.is_empty()
    }
}

/// One floating-point variable over all of the dataset's dimensions.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    /// UDUNITS spelling (`mN`, `uN m`, `rad`, `mW`, `1`).
    pub units: String,
    /// A few words that fit a colourbar ("mean yaw torque (wing pair)"):
    /// the `long_name` attribute.
    pub long_name: String,
    /// The sentence that says what the values are: the `description`
    /// attribute.
    pub description: String,
    /// A coded variable (`edge`: −1, 0, 1): its codes and their names, the
    /// CF `flag_values` / `flag_meanings` (stored as `int8`). Empty for a
    /// quantity.
    pub flags: Vec<(i8, String)>,
    pub data: ArrayD<f64>,
}

impl Variable {
    /// A quantity in `units` with its short name and its sentence.
    pub fn new(units: &str, long_name: &str, description: &str, data: ArrayD<f64>) -> Variable {
        Variable {
            units: units.to_string(),
            long_name: long_name.to_string(),
            description: description.to_string(),
            flags: Vec::new(),
            data,
        }
    }

    /// The variable of summary field `f` (its unit, long name and description).
    pub fn of_field(f: &crate::summary::Field, data: ArrayD<f64>) -> Variable {
        Variable::new(f.unit, f.long_name, &f.description(), data)
    }
}

/// A labelled n-dimensional result: a sweep, its rigid twins, or a reduction.
#[derive(Clone, Debug, PartialEq)]
pub struct Dataset {
    pub dims: Vec<Dim>,
    /// Variables in storage order (MODEL.md §6 order for a sweep).
    pub vars: IndexMap<String, Variable>,
    /// Status code per cell ([`crate::summary::Status`] codes; a cell that
    /// was never computed holds [`STATUS_NOT_RUN`]). Cells whose status is
    /// not ok are masked by every reader.
    pub status: ArrayD<u8>,
    /// Free-form metadata (spec, program version, backend, timings, counts).
    pub attrs: serde_json::Map<String, serde_json::Value>,
}

/// Status code of a cell that no run has written (the store's fill value).
pub const STATUS_NOT_RUN: u8 = 255;
/// Status of a reduced cell a refined sweep never simulated, filled by
/// multilinear interpolation ([`crate::refine::infer`]).
pub const STATUS_INFERRED: u8 = 5;

/// A variable or dimension that does not fit the dataset.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("array {name} has shape {got:?}, the dataset's dimensions are {want:?}")]
    Shape {
        name: String,
        got: Vec<usize>,
        want: Vec<usize>,
    },
    #[error("no dimension named {name} (dimensions: {known})")]
    UnknownDim { name: String, known: String },
    #[error("no variable named {name} (variables: {known})")]
    UnknownVar { name: String, known: String },
}

impl Dataset {
    /// An empty dataset over `dims`: no variables, every cell not run.
    pub fn new(dims: Vec<Dim>) -> Dataset {
        let shape: Vec<usize> = dims.iter().map(Dim::len).collect();
        Dataset {
            dims,
            vars: IndexMap::new(),
            status: ArrayD::from_elem(IxDyn(&shape), STATUS_NOT_RUN),
            attrs: serde_json::Map::new(),
        }
    }

    /// Lengths of the dimensions, in order.
    pub fn shape(&self) -> Vec<usize> {
        self.dims.iter().map(Dim::len).collect()
    }

    /// Number of cells (product of the shape).
    pub fn len(&self) -> usize {
        self.status.len()
    }

    pub fn is_empty(&self) -> bool {
        self.status.is_empty()
    }

    /// Position of dimension `name`.
    pub fn dim_index(&self, name: &str) -> Result<usize, DatasetError> {
        self.dims
            .iter()
            .position(|d| d.name == name)
            .ok_or_else(|| DatasetError::UnknownDim {
                name: name.to_string(),
                known: self.dim_names().join(", "),
            })
    }

    pub fn dim_names(&self) -> Vec<&str> {
        self.dims.iter().map(|d| d.name.as_str()).collect()
    }

    /// Variable `name`.
    pub fn var(&self, name: &str) -> Result<&Variable, DatasetError> {
        self.vars.get(name).ok_or_else(|| DatasetError::UnknownVar {
            name: name.to_string(),
            known: self.vars.keys().cloned().collect::<Vec<_>>().join(", "),
        })
    }

    /// Add (or replace) a variable, checking its shape.
    pub fn insert(&mut self, name: &str, var: Variable) -> Result<(), DatasetError> {
        let want = self.shape();
        if var.data.shape() != want.as_slice() {
            return Err(DatasetError::Shape {
                name: name.to_string(),
                got: var.data.shape().to_vec(),
                want,
            });
        }
        self.vars.insert(name.to_string(), var);
        Ok(())
    }

    /// Replace the status array, checking its shape.
    pub fn set_status(&mut self, status: ArrayD<u8>) -> Result<(), DatasetError> {
        let want = self.shape();
        if status.shape() != want.as_slice() {
            return Err(DatasetError::Shape {
                name: "status".to_string(),
                got: status.shape().to_vec(),
                want,
            });
        }
        self.status = status;
        Ok(())
    }

    /// True where the cell's simulation ended `ok`.
    pub fn ok_mask(&self) -> ArrayD<bool> {
        self.status.mapv(|s| s == crate::summary::Status::Ok as u8)
    }

    /// How many cells hold each status code, in code order.
    pub fn status_counts(&self) -> std::collections::BTreeMap<u8, u64> {
        let mut counts = std::collections::BTreeMap::new();
        for &s in &self.status {
            *counts.entry(s).or_insert(0) += 1;
        }
        counts
    }
}

/// The first words of a parameter's doc line, up to a `:`, `,` or ` (`:
/// an axis label ("Split-cycle parameter"); the whole line is the
/// coordinate's `description`.
fn short_doc(doc: &str) -> &str {
    let end = [": ", ", ", " ("]
        .iter()
        .filter_map(|p| doc.find(p))
        .min()
        .unwrap_or(doc.len());
    &doc[..end]
}

/// The dimension of a sweep-spec axis: its key, the parameter table's
/// UDUNITS unit and doc (the hinge axis: its labels), spacing and values.
pub fn axis_dim(a: &Axis) -> Dim {
    Dim {
        name: a.key.clone(),
        units: a.unit().to_string(),
        long_name: match a.key.as_str() {
            "aero" => "coefficient fit",
            "cop" => "centre of pressure",
            "added_mass" => "thin-plate added mass",
            _ => a.def().map_or("hinge model", |d| short_doc(d.doc)),
        }
        .to_string(),
        spacing: a.spacing,
        coord: match &a.values {
            AxisValues::Number(v) => Coord::Number(v.clone()),
            AxisValues::Hinge(v) => Coord::Label(v.iter().map(|h| h.name().to_string()).collect()),
            AxisValues::Option(v) => Coord::Label(v.iter().map(|o| o.name().to_string()).collect()),
        },
    }
}

/// Prefix of the attributes that hold a parameter the sweep held fixed.
pub const FIXED_PREFIX: &str = "fixed_";

/// The parameters a spec holds fixed (every row of the parameter and
/// numerics tables, and the hinge and model options, that is not an axis)
/// as scalar attributes a reader sees without parsing the spec's JSON:
/// `fixed_<key>` the value in the user unit (a number, or a name such as
/// `"stop"`, or `"auto"`), `fixed_<key>_units` its UDUNITS unit (numbers
/// only) and `fixed_<key>_long_name` what it is. Attributes rather than
/// scalar variables: xarray lists them in `ds.attrs` and MATLAB reads one
/// with `ncreadatt(file, "/", "fixed_mmax")`, while a scalar variable would
/// sit among the data variables of every `ds.data_vars` loop. A parameter
/// no hinge of the grid reads (the stop's with a linear hinge) is left out:
/// it was not held at anything.
pub fn fixed_attrs(spec: &Spec) -> serde_json::Map<String, serde_json::Value> {
    use serde_json::{json, Value};
    let swept = |k: &str| spec.axes.iter().any(|a| a.key == k);
    let given = |k: &str| spec.source.get(k).and_then(Value::as_f64);
    let hinges = spec.hinges();
    let mut m = serde_json::Map::new();
    let mut put = |key: &str, value: Value, units: Option<&str>, long_name: String| {
        m.insert(format!("{FIXED_PREFIX}{key}"), value);
        if let Some(u) = units {
            m.insert(format!("{FIXED_PREFIX}{key}_units"), json!(u));
        }
        m.insert(format!("{FIXED_PREFIX}{key}_long_name"), json!(long_name));
    };
    let b = &spec.base;
    let labels = [
        ("hinge", json!(b.hinge.name()), "hinge model"),
        ("aero", json!(b.aero.name()), "coefficient fit"),
        ("cop", json!(b.cop.name()), "centre of pressure"),
        ("added_mass", json!(b.added_mass), "thin-plate added mass"),
    ];
    for (key, value, long_name) in labels {
        if !swept(key) {
            put(key, value, None, long_name.to_string());
        }
    }
    for d in crate::params::PARAMS {
        if swept(d.name) || !hinges.iter().any(|h| h.uses(d)) {
            continue;
        }
        // The spec's number as written (or the table's default): the value
        // back from internal units could read 40.00000000000001.
        let v = given(d.name).unwrap_or(d.default);
        put(
            d.name,
            json!(v),
            Some(d.unit),
            format!("{} ({})", d.doc, d.symbol),
        );
    }
    for d in crate::params::NUMERICS {
        let v = match (d.get)(&spec.numerics) {
            Some(v) => json!(v),
            None => json!("auto"),
        };
        put(d.name, v, Some("1"), format!("{} ({})", d.doc, d.symbol));
    }
    m
}

/// Copy the [`fixed_attrs`] of `from` (a sweep's attributes) into `to` (a
/// reduction's): what the sweep held fixed, the reduction did too.
pub fn copy_fixed(
    from: &serde_json::Map<String, serde_json::Value>,
    to: &mut serde_json::Map<String, serde_json::Value>,
) {
    for (k, v) in from {
        if k.starts_with(FIXED_PREFIX) {
            to.insert(k.clone(), v.clone());
        }
    }
}

/// The dimensions of a grid, in its axes' (the spec's) order: the one way a
/// sweep, an in-memory run and a test label a grid.
pub fn grid_dims(g: &Grid) -> Vec<Dim> {
    g.axes.iter().map(axis_dim).collect()
}

/// Summaries gathered cell by cell (in a grid's flat order) into a
/// dataset's variables — every field of the summary table, with its unit
/// and long name — and its status.
#[derive(Clone, Debug)]
pub struct SummaryColumns {
    fields: Vec<Vec<f64>>,
    status: Vec<u8>,
}

impl SummaryColumns {
    /// Room for `n` cells.
    pub fn with_capacity(n: usize) -> SummaryColumns {
        SummaryColumns {
            fields: (0..Summary::COUNT).map(|_| Vec::with_capacity(n)).collect(),
            status: Vec::with_capacity(n),
        }
    }

    /// The next cell's summary.
    pub fn push(&mut self, s: &Summary) {
        for (column, v) in self.fields.iter_mut().zip(s.record().values()) {
            column.push(v);
        }
        self.status.push(s.status as u8);
    }

    /// The dataset over `dims` (one summary per cell, row-major).
    pub fn into_dataset(self, dims: Vec<Dim>) -> Result<Dataset, DatasetError> {
        let mut ds = Dataset::new(dims);
        let shape = ds.shape();
        let array = |name: &str, v: Vec<f64>| {
            let got = vec![v.len()];
            ArrayD::from_shape_vec(IxDyn(&shape), v).map_err(|_| DatasetError::Shape {
                name: name.to_string(),
                got,
                want: shape.clone(),
            })
        };
        for (f, v) in Summary::FIELDS.iter().zip(self.fields) {
            let data = array(f.name, v)?;
            ds.insert(f.name, Variable::of_field(f, data))?;
        }
        let got = vec![self.status.len()];
        let status = ArrayD::from_shape_vec(IxDyn(&shape), self.status).map_err(|_| {
            DatasetError::Shape {
                name: "status".into(),
                got,
                want: shape.clone(),
            }
        })?;
        ds.set_status(status)?;
        Ok(ds)
    }
}

/// The summaries of every cell of `g`, in its flat order, as a dataset.
pub fn from_summaries(g: &Grid, out: &[Summary]) -> Result<Dataset, DatasetError> {
    let mut c = SummaryColumns::with_capacity(out.len());
    for s in out {
        c.push(s);
    }
    c.into_dataset(grid_dims(g))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dim(name: &str, n: usize) -> Dim {
        Dim {
            name: name.into(),
            units: "1".into(),
            long_name: name.into(),
            spacing: Spacing::Linspace,
            coord: Coord::Number((0..n).map(|i| i as f64).collect()),
        }
    }

    #[test]
    fn shapes_are_checked_and_names_found() {
        let mut ds = Dataset::new(vec![dim("freq", 3), dim("k0", 2)]);
        assert_eq!(ds.shape(), vec![3, 2]);
        assert_eq!(ds.len(), 6);
        assert_eq!(ds.dim_index("k0").unwrap(), 1);
        assert!(ds.dim_index("kappa").is_err());
        let good = Variable::new("1", "x", "a test value", ArrayD::zeros(IxDyn(&[3, 2])));
        ds.insert("x", good).unwrap();
        let bad = Variable::new("1", "y", "a test value", ArrayD::zeros(IxDyn(&[2, 3])));
        assert!(matches!(
            ds.insert("y", bad),
            Err(DatasetError::Shape { .. })
        ));
        assert_eq!(ds.status_counts().get(&STATUS_NOT_RUN), Some(&6));
        assert!(ds.ok_mask().iter().all(|&m| !m));
    }

    /// A grid's summaries become one variable per summary field, with the
    /// table's UDUNITS unit and long name, over the grid's labelled axes.
    #[test]
    fn summaries_of_a_grid() {
        let spec = crate::sweep::spec::parse(
            r#"{"freq": [100, 150], "k0": {"logspace": [0.5, 4, 3]}, "hinge": ["linear", "stop"]}"#,
        )
        .unwrap();
        let g = Grid::new(&spec);
        let mut out = vec![Summary::diverged_after(3.0); g.len() as usize];
        out[5].yaw = 0.25;
        out[5].status = crate::summary::Status::Ok;
        let ds = from_summaries(&g, &out).unwrap();
        assert_eq!(ds.shape(), vec![2, 3, 2]);
        assert_eq!(ds.dims[1].units, "uN m rad-1");
        assert_eq!(ds.dims[1].spacing, Spacing::Logspace);
        assert_eq!(
            ds.dims[2].coord,
            Coord::Label(vec!["linear".into(), "stop".into()])
        );
        let yaw = ds.var("yaw").unwrap();
        assert_eq!(
            (yaw.units.as_str(), yaw.long_name.as_str()),
            ("uN m", "mean yaw torque (wing pair)")
        );
        assert_eq!(yaw.data[[0, 2, 1]], 0.25);
        assert_eq!(ds.status[[0, 2, 1]], 0);
        assert_eq!(ds.var("cycles").unwrap().data[[1, 0, 0]], 3.0);
        assert_eq!(ds.vars.len(), Summary::COUNT);
        assert!(from_summaries(&g, &out[..3]).is_err());
    }
}
