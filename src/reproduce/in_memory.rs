//! A sweep spec run in memory into [`Dataset`]s (the sweep and, with
//! `authority_ratio`, its rigid twins), for the figures that reduce a grid
//! at once and need no resumable directory.

use super::ReproduceError;
use crate::dataset::{grid_dims, Dataset, SummaryColumns};
use crate::engine::Backend;
use crate::sweep::grid::Grid;
use crate::sweep::spec::Spec;

/// Simulations per backend call (keeps memory and progress steady).
const CHUNK: u64 = 1 << 16;

fn run_grid(
    g: &Grid,
    spec: &Spec,
    backend: &mut dyn Backend,
    done: &mut u64,
    total: u64,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Dataset, ReproduceError> {
    g.validate_all()?;
    let n = g.len();
    let mut columns = SummaryColumns::with_capacity(n as usize);
    let mut start = 0;
    while start < n {
        let count = CHUNK.min(n - start);
        let s = backend.run(&g.params_range(start, count), &spec.numerics, &mut |_| {})?;
        for x in &s {
            columns.push(x);
        }
        start += count;
        *done += count;
        progress(*done, total);
    }
    let mut ds = columns.into_dataset(grid_dims(g))?;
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
