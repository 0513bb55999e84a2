//! A sweep spec run in memory into [`Dataset`]s (the sweep and, with
//! `authority_ratio`, its rigid twins), for the figures that reduce a grid
//! at once and need no resumable directory.

use ndarray::{ArrayD, IxDyn};

use super::ReproduceError;
use crate::dataset::{Coord, Dataset, Dim, Variable};
use crate::engine::Backend;
use crate::summary::Summary;
use crate::sweep::grid::Grid;
use crate::sweep::spec::{AxisValues, Spec};

/// Simulations per backend call (keeps memory and progress steady).
const CHUNK: u64 = 1 << 16;

/// Words for a spec key, for titles and attributes.
pub fn long_name(key: &str) -> String {
    match key {
        "freq" => "drive frequency",
        "kappa" => "split-cycle parameter",
        "k0" => "hinge stiffness k0",
        "stop" => "hinge stop angle",
        "hinge" => "hinge kind",
        other => other,
    }
    .to_string()
}

fn dims(g: &Grid) -> Vec<Dim> {
    g.axes
        .iter()
        .map(|a| Dim {
            name: a.key.clone(),
            units: a.unit().to_string(),
            long_name: long_name(&a.key),
            spacing: a.spacing,
            coord: match &a.values {
                AxisValues::Number(v) => Coord::Number(v.clone()),
                AxisValues::Hinge(h) => Coord::Label(h.iter().map(|k| k.name().into()).collect()),
            },
        })
        .collect()
}

fn run_grid(
    g: &Grid,
    spec: &Spec,
    backend: &mut dyn Backend,
    done: &mut u64,
    total: u64,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Dataset, ReproduceError> {
    g.validate_all()?;
    let mut ds = Dataset::new(dims(g));
    let shape: Vec<usize> = ds.shape();
    let n = g.len();
    let mut fields: Vec<Vec<f64>> = vec![Vec::with_capacity(n as usize); Summary::FIELDS.len()];
    let mut status = Vec::with_capacity(n as usize);
    let mut start = 0;
    while start < n {
        let count = CHUNK.min(n - start);
        let s = backend.run(&g.params_range(start, count), &spec.numerics, &mut |_| {})?;
        for x in &s {
            for (f, v) in Summary::FIELDS.iter().zip(fields.iter_mut()) {
                v.push((f.get)(x));
            }
            status.push(x.status as u8);
        }
        start += count;
        *done += count;
        progress(*done, total);
    }
    for (f, v) in Summary::FIELDS.iter().zip(fields) {
        ds.insert(
            f.name,
            Variable {
                units: f.unit.to_string(),
                long_name: f.name.replace('_', " "),
                data: ArrayD::from_shape_vec(IxDyn(&shape), v).expect("one value per cell"),
            },
        )?;
    }
    ds.set_status(ArrayD::from_shape_vec(IxDyn(&shape), status).expect("one status per cell"))?;
    ds.attrs
        .insert("spec".into(), serde_json::json!(spec.source.clone()));
    ds.attrs
        .insert("backend".into(), serde_json::json!(backend.describe()));
    Ok(ds)
}

/// Run every cell of `spec` (and its rigid twins when the spec asks for the
/// authority ratio). `progress(done, total)` counts simulations of both.
pub fn run_spec(
    spec: &Spec,
    backend: &mut dyn Backend,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<(Dataset, Option<Dataset>), ReproduceError> {
    let main = Grid::new(spec);
    let rigid = spec.authority_ratio.then(|| main.rigid_twin());
    let total = main.len() + rigid.as_ref().map_or(0, Grid::len);
    let mut done = 0;
    let ds = run_grid(&main, spec, backend, &mut done, total, progress)?;
    let rs = match rigid {
        Some(g) => Some(run_grid(&g, spec, backend, &mut done, total, progress)?),
        None => None,
    };
    Ok((ds, rs))
}
