//! A sweep run in memory: the [`Dataset`]s that [`crate::store::read`]
//! gives for the root and `rigid/` groups of a finished store of the same
//! spec (same dimensions, coordinates, variables, units, long names,
//! attributes and values), without a directory. The Python package's
//! `sweep(spec)` without `out`.
//!
//! Cells are computed chunk by chunk in the store's [`ChunkLayout`], so
//! `chunk_cells` means what it means in a store; the values do not depend
//! on it (a simulation never depends on its neighbours).

use ndarray::{ArrayD, IxDyn};

use super::{
    axis_dim, base_attrs, field_long_name, finished_attrs, now_unix, udunits, Counts, Grid,
    Identity, Spec, SweepError, Timings,
};
use crate::dataset::{Dataset, Variable};
use crate::engine::Backend;
use crate::store::{self, ChunkLayout};
use crate::summary::Summary;

/// The sweep and, with `authority_ratio`, its rigid twins.
#[derive(Clone, Debug)]
pub struct InMemory {
    pub sweep: Dataset,
    pub rigid: Option<Dataset>,
    pub timings: Timings,
}

/// One stage's values, flat in row-major order.
struct Values {
    fields: Vec<Vec<f64>>,
    status: Vec<u8>,
}

fn compute(
    grid: &Grid,
    spec: &Spec,
    chunk: u64,
    backend: &mut dyn Backend,
    done: &mut u64,
    total: u64,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Values, SweepError> {
    let shape: Vec<u64> = grid.shape().iter().map(|&n| n as u64).collect();
    let layout = ChunkLayout::new(&shape, chunk);
    let n = grid.len() as usize;
    let mut v = Values {
        fields: vec![Vec::with_capacity(n); Summary::FIELDS.len()],
        status: Vec::with_capacity(n),
    };
    for c in 0..layout.count() {
        let (start, count) = layout.cells(c);
        let base = *done;
        let out = backend.run(&grid.params_range(start, count), &spec.numerics, &mut |j| {
            progress(base + j, total)
        })?;
        for s in &out {
            for (f, col) in Summary::FIELDS.iter().zip(v.fields.iter_mut()) {
                col.push((f.get)(s));
            }
            v.status.push(s.status as u8);
        }
        *done += count;
        progress(*done, total);
    }
    Ok(v)
}

fn dataset(grid: &Grid, v: Values) -> Result<Dataset, SweepError> {
    let mut ds = Dataset::new(grid.axes.iter().map(axis_dim).collect());
    let shape = IxDyn(&ds.shape());
    let bad = |e: ndarray::ShapeError| SweepError::Corrupt {
        path: "memory".into(),
        msg: e.to_string(),
    };
    for (f, col) in Summary::FIELDS.iter().zip(v.fields) {
        let var = Variable {
            units: udunits(f.unit),
            long_name: field_long_name(f.name).to_string(),
            data: ArrayD::from_shape_vec(shape.clone(), col).map_err(bad)?,
        };
        ds.insert(f.name, var).map_err(|e| SweepError::Corrupt {
            path: "memory".into(),
            msg: e.to_string(),
        })?;
    }
    let status = ArrayD::from_shape_vec(shape, v.status).map_err(bad)?;
    ds.set_status(status).map_err(|e| SweepError::Corrupt {
        path: "memory".into(),
        msg: e.to_string(),
    })?;
    Ok(ds)
}

/// Run every cell of `spec` (and its rigid twins with `authority_ratio`)
/// on `backend`, `chunk` cells per backend call. `progress(done, total)`
/// counts the simulations of both. Every cell is validated first.
pub fn run(
    spec: &Spec,
    backend: &mut dyn Backend,
    chunk: u64,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<InMemory, SweepError> {
    let started_unix = now_unix();
    let (main, rigid) = super::grids(spec, chunk)?;
    let ident = Identity::of(spec, backend.arithmetic());
    let total = main.len() + rigid.as_ref().map_or(0, Grid::len);
    let mut done = 0;
    progress(0, total);
    let t0 = std::time::Instant::now();
    let mut stages = Vec::new();
    for grid in std::iter::once(&main).chain(rigid.as_ref()) {
        let v = compute(grid, spec, chunk, backend, &mut done, total, progress)?;
        let mut counts = Counts::default();
        counts.add(&v.status);
        stages.push((grid, v, counts));
    }
    let compute_s = t0.elapsed().as_secs_f64();
    let timings = Timings {
        started_unix,
        finished_unix: now_unix(),
        compute_s,
        simulated: total,
        simulations_per_s: if compute_s > 0.0 {
            total as f64 / compute_s
        } else {
            0.0
        },
        resumed: false,
    };
    let describe = backend.describe();
    let mut out = Vec::new();
    for (k, (grid, v, counts)) in stages.into_iter().enumerate() {
        let mut ds = dataset(grid, v)?;
        let mut attrs = finished_attrs(
            base_attrs(spec, &ident, chunk, k == 1),
            &describe,
            std::slice::from_ref(&describe),
            &timings,
            compute_s,
            counts,
        );
        // What `store::read` keeps of a group's attributes.
        for key in [
            store::ATTR_FORMAT,
            store::ATTR_FINISHED,
            store::ATTR_VARIABLES,
        ] {
            attrs.shift_remove(key);
        }
        ds.attrs = attrs;
        out.push(ds);
    }
    let mut it = out.into_iter();
    Ok(InMemory {
        sweep: it.next().expect("the sweep stage"),
        rigid: it.next(),
        timings,
    })
}
