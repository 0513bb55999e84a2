//! `flapscape._core`: the library's functions for Python, and nothing
//! else. Every call parses with the library's spec parser, runs the
//! library's backends, sweeps, store and reductions, and hands arrays to
//! numpy without copying. The Python package (`flapscape/__init__.py`)
//! turns the records this module returns into xarray objects.
//!
//! At the boundary: long calls run with the GIL released
//! ([`Python::detach`]); every few tenths of a second they re-attach to
//! report progress and check for signals, and a `KeyboardInterrupt` stops
//! the run between two slices ([`flapscape::backend::Interruptible`]). A
//! Rust panic becomes a `RuntimeError`, never a crash.

use std::cell::RefCell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyReadonlyArrayDyn};
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use flapscape::backend::{Backend, BackendChoice, EngineError, Interruptible};
use flapscape::dataset::{Coord, Dataset, Dim, Spacing, Variable};
use flapscape::operating_point::{self as op, Criterion};
use flapscape::reduce::{self, ReduceError};
use flapscape::reference::Precision;
use flapscape::store::{self, StoreError};
use flapscape::summary::Summary;
use flapscape::sweep::{self, spec, SweepError};

pyo3::create_exception!(
    flapscape,
    SpecError,
    PyValueError,
    "A spec, keyword or option that cannot be run; the message names the field, the value and the allowed range."
);

/// How often a long call re-attaches to report progress and check signals.
const TICK: Duration = Duration::from_millis(100);

/// A failure on the Rust side, mapped to a Python exception after the GIL
/// is back.
enum Failure {
    Spec(String),
    Value(String),
    NotFound(String),
    Os(String),
    Runtime(String),
    /// A Python exception raised while re-attached (KeyboardInterrupt, or
    /// one from the progress callback).
    Py(PyErr),
}

impl Failure {
    fn into_py(self) -> PyErr {
        match self {
            Failure::Spec(m) => SpecError::new_err(m),
            Failure::Value(m) => PyValueError::new_err(m),
            Failure::NotFound(m) => PyFileNotFoundError::new_err(m),
            Failure::Os(m) => PyOSError::new_err(m),
            Failure::Runtime(m) => PyRuntimeError::new_err(m),
            Failure::Py(e) => e,
        }
    }

    fn engine(e: EngineError) -> Failure {
        if e.is_input() {
            Failure::Spec(e.to_string())
        } else {
            Failure::Runtime(chain(&e))
        }
    }

    fn store(e: StoreError) -> Failure {
        match e {
            StoreError::Io { ref source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
                Failure::NotFound(e.to_string())
            }
            StoreError::Io { .. } => Failure::Os(e.to_string()),
            StoreError::NoGroup { .. }
            | StoreError::BadGroup(_)
            | StoreError::Unfinished { .. } => Failure::Value(e.to_string()),
            other => Failure::Runtime(chain(&other)),
        }
    }

    fn sweep(e: SweepError) -> Failure {
        match e {
            SweepError::Spec(e) => Failure::Spec(e.to_string()),
            SweepError::Engine(e) => Failure::engine(e),
            SweepError::Store(e) => Failure::store(e),
            SweepError::Io { .. } => Failure::Os(e.to_string()),
            SweepError::Corrupt { .. } => Failure::Runtime(e.to_string()),
            other => Failure::Value(other.to_string()),
        }
    }

    fn reduce(e: ReduceError) -> Failure {
        match e {
            ReduceError::Store(e) => Failure::store(e),
            ReduceError::Io { .. } => Failure::Os(e.to_string()),
            other => Failure::Value(other.to_string()),
        }
    }
}

/// An error and its sources, one line.
fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut src = e.source();
    while let Some(x) = src {
        s.push_str(": ");
        s.push_str(&x.to_string());
        src = x.source();
    }
    s
}

/// Run `f` with the GIL released; a panic inside becomes a `RuntimeError`.
fn detached<T: Send>(py: Python<'_>, f: impl FnOnce() -> Result<T, Failure> + Send) -> PyResult<T> {
    let r = py.detach(move || {
        catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|p| {
            let what = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(Failure::Runtime(format!(
                "flapscape: internal error (a Rust panic: {what}); please report it"
            )))
        })
    });
    r.map_err(Failure::into_py)
}

/// Re-attaches at most every [`TICK`]: reports progress to the Python
/// callable and checks for signals. The first Python error stops the run.
struct Ticker {
    progress: Option<Py<PyAny>>,
    last: Option<Instant>,
    error: Option<PyErr>,
}

impl Ticker {
    fn new(progress: Option<Py<PyAny>>) -> RefCell<Ticker> {
        RefCell::new(Ticker {
            progress,
            last: None,
            error: None,
        })
    }

    /// True when the run must stop.
    fn tick(&mut self, done: u64, total: u64, force: bool) -> bool {
        if self.error.is_some() {
            return true;
        }
        if !force && self.last.is_some_and(|t| t.elapsed() < TICK) {
            return false;
        }
        self.last = Some(Instant::now());
        let r = Python::attach(|py| -> PyResult<()> {
            py.check_signals()?;
            if let Some(cb) = &self.progress {
                cb.call1(py, (done, total))?;
            }
            Ok(())
        });
        if let Err(e) = r {
            self.error = Some(e);
        }
        self.error.is_some()
    }

    /// The failure for a run that returned `e`: the Python error that
    /// stopped it, if any.
    fn failure(&mut self, e: Failure) -> Failure {
        self.error.take().map_or(e, Failure::Py)
    }
}

fn precision_of(s: &str) -> Result<Precision, Failure> {
    serde_json::from_value(serde_json::Value::from(s)).map_err(|_| {
        Failure::Spec(format!(
            "precision = {s:?}: must be one of \"f64\", \"f32\", \"f32x8\""
        ))
    })
}

fn backend_of(s: &str) -> Result<BackendChoice, Failure> {
    serde_json::from_value(serde_json::Value::from(s)).map_err(|_| {
        Failure::Spec(format!(
            "backend = {s:?}: must be one of \"auto\", \"gpu\", \"cpu\""
        ))
    })
}

fn parse_spec(text: &str) -> Result<spec::Spec, Failure> {
    let s = spec::parse(text).map_err(|e| Failure::Spec(e.to_string()))?;
    sweep::grid::Grid::new(&s)
        .validate_all()
        .map_err(|e| Failure::Spec(e.to_string()))?;
    Ok(s)
}

fn open_backend(choice: BackendChoice, precision: Precision) -> Result<Box<dyn Backend>, Failure> {
    sweep::backend_for(choice, precision, &mut |_| {}).map_err(Failure::engine)
}

// ---------------------------------------------------------------- records

/// A [`Dataset`] as plain Python: `dims` (name, units, long_name, spacing,
/// values or labels, coordinate attributes as JSON), `vars` (name, units,
/// long_name, float64 array, attributes as JSON), `status` (uint8 array,
/// attributes as JSON), `attrs` (JSON text).
fn record<'py>(py: Python<'py>, ds: Dataset) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let dims = PyList::empty(py);
    for d in &ds.dims {
        let x = PyDict::new(py);
        x.set_item("name", &d.name)?;
        x.set_item("attrs", json_text(&store::coord_attrs(d)))?;
        match &d.coord {
            Coord::Number(v) => x.set_item("values", v.clone().into_pyarray(py))?,
            Coord::Label(l) => x.set_item("labels", l.clone())?,
        }
        dims.append(x)?;
    }
    out.set_item("dims", dims)?;
    let vars = PyList::empty(py);
    for (name, v) in ds.vars {
        let x = PyDict::new(py);
        x.set_item("name", name)?;
        x.set_item("attrs", json_text(&store::var_attrs(&v)))?;
        x.set_item("data", v.data.into_pyarray(py))?;
        vars.append(x)?;
    }
    out.set_item("vars", vars)?;
    out.set_item("status", ds.status.into_pyarray(py))?;
    out.set_item(
        "status_attrs",
        json_text(&store::status_attrs("simulation status")),
    )?;
    out.set_item("attrs", json_text(&ds.attrs))?;
    Ok(out)
}

fn json_text(m: &serde_json::Map<String, serde_json::Value>) -> String {
    serde_json::to_string(m).expect("JSON serialises")
}

fn item<'py, T: FromPyObjectOwned<'py>>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<T> {
    match d.get_item(key)? {
        Some(v) => v.extract::<T>().map_err(Into::into),
        None => Err(PyValueError::new_err(format!("record has no `{key}`"))),
    }
}

fn attrs_of(text: &str) -> PyResult<serde_json::Map<String, serde_json::Value>> {
    serde_json::from_str(text).map_err(|e| PyValueError::new_err(format!("attributes: {e}")))
}

fn text_attr(a: &serde_json::Map<String, serde_json::Value>, k: &str) -> String {
    a.get(k)
        .and_then(serde_json::Value::as_str)
        .unwrap_or("")
        .to_string()
}

/// The inverse of [`record`].
fn dataset_of(r: &Bound<'_, PyDict>) -> PyResult<Dataset> {
    let mut dims = Vec::new();
    for d in item::<Bound<PyList>>(r, "dims")?.iter() {
        let d = d.cast_into::<PyDict>()?;
        let a = attrs_of(&item::<String>(&d, "attrs")?)?;
        let coord = match d.get_item("labels")? {
            Some(l) if !l.is_none() => Coord::Label(l.extract()?),
            _ => {
                let v: PyReadonlyArrayDyn<f64> = item(&d, "values")?;
                Coord::Number(v.as_array().iter().copied().collect())
            }
        };
        dims.push(Dim {
            name: item(&d, "name")?,
            units: text_attr(&a, "units"),
            long_name: text_attr(&a, "long_name"),
            spacing: a
                .get("spacing")
                .and_then(|v| serde_json::from_value(v.clone()).ok())
                .unwrap_or(Spacing::List),
            coord,
        });
    }
    let mut ds = Dataset::new(dims);
    let bad = |e: flapscape::dataset::DatasetError| PyValueError::new_err(e.to_string());
    let status: PyReadonlyArrayDyn<u8> = item(r, "status")?;
    ds.set_status(status.as_array().to_owned()).map_err(bad)?;
    for v in item::<Bound<PyList>>(r, "vars")?.iter() {
        let v = v.cast_into::<PyDict>()?;
        let a = attrs_of(&item::<String>(&v, "attrs")?)?;
        let data: PyReadonlyArrayDyn<f64> = item(&v, "data")?;
        let name: String = item(&v, "name")?;
        let data: ArrayD<f64> = data.as_array().to_owned();
        let data = data
            .into_shape_with_order(IxDyn(&ds.shape()))
            .map_err(|e| PyValueError::new_err(format!("variable {name}: {e}")))?;
        ds.insert(
            &name,
            Variable {
                units: text_attr(&a, "units"),
                long_name: text_attr(&a, "long_name"),
                description: text_attr(&a, "description"),
                flags: Vec::new(),
                data,
            },
        )
        .map_err(bad)?;
    }
    ds.attrs = attrs_of(&item::<String>(r, "attrs")?)?;
    Ok(ds)
}

// -------------------------------------------------------------- functions

/// One simulation of the spec `spec_json` (scalars only). Returns the
/// summary as a dict (the `simulate --json` fields), the trace columns (or
/// None) and the backend's description.
#[pyfunction]
#[pyo3(signature = (spec_json, precision, trace))]
fn simulate<'py>(
    py: Python<'py>,
    spec_json: String,
    precision: String,
    trace: bool,
) -> PyResult<(Bound<'py, PyDict>, Option<Bound<'py, PyList>>, String)> {
    let text = spec_json;
    let (summary, cols, describe) = detached(py, move || {
        let precision = precision_of(&precision)?;
        let s = parse_spec(&text)?;
        if let Some(a) = s.axes.first() {
            return Err(Failure::Spec(format!(
                "`{}` = {}: simulate takes one value per key (a number, or a hinge name); sweep a list with flapscape.sweep",
                a.key,
                spec::excerpt(&s.source[&a.key].to_string())
            )));
        }
        if s.authority_ratio {
            return Err(Failure::Spec(
                "`authority_ratio`: a sweep option (the rigid twins of a grid); simulate hinge=\"rigid\" for one rigid wing".into(),
            ));
        }
        if trace {
            flapscape::simulate::check_trace_rows(&s.numerics)
                .map_err(|e| Failure::Spec(e.to_string()))?;
        }
        let mut backend = open_backend(s.backend.unwrap_or(BackendChoice::Auto), precision)?;
        let out = backend
            .run(&[s.base], &s.numerics, &mut |_| {})
            .map_err(Failure::engine)?;
        let cols =
            trace.then(|| flapscape::simulate::trace_columns(&s.base, &s.numerics, precision));
        Ok((out[0], cols, backend.describe()))
    })?;
    let d = summary_dict(py, &summary)?;
    let cols = match cols {
        Some(cols) => {
            let l = PyList::empty(py);
            for (c, v) in flapscape::simulate::TRACE_COLUMNS.iter().zip(cols) {
                l.append((c.name, c.units, c.long_name, v.into_pyarray(py)))?;
            }
            Some(l)
        }
        None => None,
    };
    Ok((d, cols, describe))
}

/// The likely unit slips of the spec `spec_json` (`Spec::plausibility`,
/// the messages the CLI warns with on stderr); empty when none.
#[pyfunction]
fn plausibility(spec_json: String) -> PyResult<Vec<String>> {
    let s = parse_spec(&spec_json).map_err(Failure::into_py)?;
    Ok(s.plausibility().iter().map(ToString::to_string).collect())
}

fn summary_dict<'py>(py: Python<'py>, s: &Summary) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for f in &Summary::FIELDS {
        d.set_item(f.name, (f.get)(s))?;
    }
    d.set_item("status", s.status.name())?;
    Ok(d)
}

/// Run the sweep `spec_json`: into the store `out` (created or resumed;
/// returns None), or in memory (returns the sweep's record and the rigid
/// twins' or None). `progress(done, total)` is called about every 0.1 s.
#[pyfunction]
#[pyo3(name = "sweep", signature = (spec_json, out, backend, precision, chunk, progress))]
fn run_sweep<'py>(
    py: Python<'py>,
    spec_json: String,
    out: Option<PathBuf>,
    backend: Option<String>,
    precision: String,
    chunk: u64,
    progress: Option<Py<PyAny>>,
) -> PyResult<Option<(Bound<'py, PyDict>, Option<Bound<'py, PyDict>>)>> {
    let text = spec_json;
    let memory = detached(py, move || {
        let precision = precision_of(&precision)?;
        let choice = backend.as_deref().map(backend_of).transpose()?;
        let s = parse_spec(&text)?;
        let choice = choice.or(s.backend).unwrap_or(BackendChoice::Auto);
        let mut inner = open_backend(choice, precision)?;
        // The type a store of this run keeps its summary fields in (float32
        // for f32 arithmetic): an in-memory sweep is given back in it too.
        let elem = store::summary_elem(inner.arithmetic());
        let ticker = Ticker::new(progress);
        let total = std::cell::Cell::new(0u64);
        let mut stop = |done: u64| ticker.borrow_mut().tick(done, total.get(), false);
        let mut b = Interruptible {
            inner: inner.as_mut(),
            stop: &mut stop,
        };
        let mut report = |done: u64, n: u64| {
            total.set(n);
            ticker.borrow_mut().tick(done, n, done == n);
        };
        let r = match &out {
            Some(dir) => {
                let opts = sweep::Options {
                    chunk,
                    resume: true,
                    shard: None,
                };
                sweep::run(&s, dir, &mut b, &opts, &mut report).map(|_| None)
            }
            None => sweep::memory::run(&s, &mut b, chunk, &mut report).map(|m| Some((m, elem))),
        };
        let mut t = ticker.borrow_mut();
        match r {
            Ok(m) => match t.error.take() {
                Some(e) => Err(Failure::Py(e)),
                None => Ok(m),
            },
            Err(e) => Err(t.failure(Failure::sweep(e))),
        }
    })?;
    match memory {
        Some((m, elem)) => {
            let types: Vec<(String, store::Elem)> = flapscape::summary::Summary::FIELDS
                .iter()
                .map(|f| (f.name.to_string(), elem))
                .collect();
            let typed = |ds| {
                let rec = record(py, ds)?;
                stored_dtypes(&rec, &types)?;
                Ok::<_, PyErr>(rec)
            };
            let rigid = m.rigid.map(typed).transpose()?;
            Ok(Some((typed(m.sweep)?, rigid)))
        }
        None => Ok(None),
    }
}

/// Group `group` of the finished store in `path`.
#[pyfunction]
fn read<'py>(py: Python<'py>, path: PathBuf, group: String) -> PyResult<Bound<'py, PyDict>> {
    let ds = detached(py, move || {
        if !path.is_dir() {
            return Err(Failure::NotFound(format!(
                "{}: no such directory (a store is made by flapscape.sweep(spec, out=...) or `flapscape sweep`)",
                path.display()
            )));
        }
        store::read_with_types(&path, &group).map_err(Failure::store)
    })?;
    let (ds, types) = ds;
    let out = record(py, ds)?;
    stored_dtypes(&out, &types)?;
    Ok(out)
}

/// Each variable of a record read from a store (or computed in memory)
/// gets `dtype`, the name of the type it is stored in (`float32` for an f32
/// sweep's summary fields), so that the Python side gives it back as
/// xarray's `open_zarr` does.
fn stored_dtypes(rec: &Bound<'_, PyDict>, types: &[(String, store::Elem)]) -> PyResult<()> {
    let vars = item::<Bound<'_, PyList>>(rec, "vars")?;
    for v in vars.iter() {
        let v = v.cast_into::<PyDict>()?;
        let name: String = item(&v, "name")?;
        if let Some((_, e)) = types.iter().find(|(n, _)| *n == name) {
            v.set_item("dtype", e.name())?;
        }
    }
    Ok(())
}

/// Every group of the store in `path` (`""` the sweep).
#[pyfunction]
fn groups(py: Python<'_>, path: PathBuf) -> PyResult<Vec<String>> {
    detached(py, move || store::groups(&path).map_err(Failure::store))
}

fn criterion_of(s: Option<String>) -> Result<Option<Criterion>, Failure> {
    s.map(|c| {
        c.parse::<Criterion>()
            .map_err(|e| Failure::Spec(e.to_string()))
    })
    .transpose()
}

/// `flapscape reduce DIR [--operating-point C]`: writes `reduced/` (and
/// `reduced/operating_point/`) into the store.
#[pyfunction]
#[pyo3(signature = (path, operating_point))]
fn reduce_store(py: Python<'_>, path: PathBuf, operating_point: Option<String>) -> PyResult<()> {
    detached(py, move || {
        let criterion = criterion_of(operating_point)?;
        reduce::reduce_dir(&path, None).map_err(Failure::reduce)?;
        if let Some(c) = criterion {
            let (sweep, rigid) = reduce::read_sweep(&path).map_err(Failure::store)?;
            let o = op::operating_point(&sweep, rigid.as_ref(), c)
                .map_err(|e| Failure::Value(e.to_string()))?;
            store::write_group(&path, op::GROUP, &o).map_err(Failure::store)?;
        }
        Ok(())
    })
}

/// The reduction of an in-memory sweep (and its rigid twins): the
/// `reduced` record, and the operating point's with a criterion.
#[pyfunction]
#[pyo3(signature = (sweep, rigid, operating_point))]
fn reduce_records<'py>(
    py: Python<'py>,
    sweep: &Bound<'py, PyDict>,
    rigid: Option<&Bound<'py, PyDict>>,
    operating_point: Option<String>,
) -> PyResult<(Bound<'py, PyDict>, Option<Bound<'py, PyDict>>)> {
    let sweep = dataset_of(sweep)?;
    let rigid = rigid.map(dataset_of).transpose()?;
    let (red, o) = detached(py, move || {
        let criterion = criterion_of(operating_point)?;
        let r = reduce::reduce(&sweep, rigid.as_ref()).map_err(Failure::reduce)?;
        let o = match criterion {
            Some(c) => Some(
                op::operating_point(&sweep, rigid.as_ref(), c)
                    .map_err(|e| Failure::Value(e.to_string()))?,
            ),
            None => None,
        };
        Ok((r.dataset, o))
    })?;
    let o = o.map(|o| record(py, o)).transpose()?;
    Ok((record(py, red)?, o))
}

/// A range's ends, each open or closed.
fn bounds(r: &flapscape::params::Range) -> serde_json::Value {
    serde_json::json!({"min": r.min, "min_open": r.min_open, "max": r.max, "max_open": r.max_open})
}

/// The parameter table (physical parameters, then numerics) as JSON text.
#[pyfunction]
fn parameters() -> String {
    let mut rows = Vec::new();
    for d in flapscape::params::PARAMS {
        rows.push(serde_json::json!({
            "name": d.name,
            "kind": "parameter",
            "symbol": d.symbol,
            "unit": d.unit,
            "unit_text": d.unit_text(),
            "default": d.default,
            "range": d.range.describe(&d.unit_text()),
            "bounds": bounds(&d.range),
            "doc": d.doc,
            "why": d.why,
            "rigid": d.rigid,
        }));
    }
    for d in flapscape::params::NUMERICS {
        rows.push(serde_json::json!({
            "name": d.name,
            "kind": "numerics",
            "symbol": d.symbol,
            "unit": "1",
            "unit_text": "",
            "default": d.default.map_or(serde_json::Value::from("auto"), serde_json::Value::from),
            "range": d.allowed(),
            "bounds": bounds(&d.range),
            "doc": d.doc,
            "why": d.why,
            "rigid": true,
        }));
    }
    serde_json::to_string(&rows).expect("JSON serialises")
}

#[pymodule]
#[pyo3(name = "_core")]
fn core_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("SpecError", m.py().get_type::<SpecError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(run_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(read, m)?)?;
    m.add_function(wrap_pyfunction!(groups, m)?)?;
    m.add_function(wrap_pyfunction!(reduce_store, m)?)?;
    m.add_function(wrap_pyfunction!(reduce_records, m)?)?;
    m.add_function(wrap_pyfunction!(parameters, m)?)?;
    m.add_function(wrap_pyfunction!(plausibility, m)?)?;
    Ok(())
}
