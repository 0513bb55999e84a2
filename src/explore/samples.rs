//! Which cells of a refined sweep were simulated (issue 19): the overlay
//! that shows where the work went.
//!
//! The sweep and its rigid twins: a cell was simulated unless its status
//! is `not_run` (255). A reduction (`reduced`, `reduced/operating_point`)
//! whose dimensions are all sweep dimensions: a cell was simulated when
//! any sweep cell with the same coordinates along those dimensions was
//! (an `inferred` cell whose corner was not ok carries that corner's
//! status, so its own status cannot tell). Any other group: its status is
//! neither `not_run` nor `inferred`.

use ndarray::{ArrayD, IxDyn};

use super::data::Group;
use crate::dataset::{Dataset, STATUS_INFERRED, STATUS_NOT_RUN};

/// Per group (same order), its simulated cells; `None` for a uniform
/// sweep (no `refine` attribute on the sweep group).
pub fn simulated(groups: &[Group]) -> Option<Vec<ArrayD<bool>>> {
    let sweep = groups.iter().find(|g| g.name.is_empty())?;
    sweep.data.attrs.get("refine")?;
    Some(groups.iter().map(|g| of_group(g, &sweep.data)).collect())
}

fn of_group(g: &Group, sweep: &Dataset) -> ArrayD<bool> {
    let own = || {
        g.data
            .status
            .mapv(|s| s != STATUS_NOT_RUN && s != STATUS_INFERRED)
    };
    if g.name.is_empty() || g.name == "rigid" {
        return own();
    }
    // Each dimension of g as a dimension of the sweep, of the same length.
    let pos: Option<Vec<usize>> = g
        .data
        .dims
        .iter()
        .map(|d| {
            sweep
                .dim_index(&d.name)
                .ok()
                .filter(|&k| sweep.dims[k].len() == d.len())
        })
        .collect();
    let Some(pos) = pos else { return own() };
    let mut out = ArrayD::from_elem(IxDyn(&g.data.shape()), false);
    for (idx, &s) in sweep.status.indexed_iter() {
        if s != STATUS_NOT_RUN {
            let here: Vec<usize> = pos.iter().map(|&k| idx[k]).collect();
            out[IxDyn(&here)] = true;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::{grid_dims, Dim};
    use crate::sweep::{grid::Grid, spec};

    /// k0 (3 values) × kappa (2): a spec's own dimensions.
    fn dims() -> Vec<Dim> {
        let s = spec::parse(r#"{"k0": [1, 2, 3], "kappa": [0.45, 0.55]}"#).unwrap();
        grid_dims(&Grid::new(&s))
    }

    #[test]
    fn a_reduction_is_simulated_where_any_sweep_cell_was() {
        let mut sweep = Dataset::new(dims());
        sweep.status[[0, 1]] = 0;
        sweep.status[[2, 0]] = 2; // diverged, but simulated
        let mut red = Dataset::new(dims()[..1].to_vec());
        red.status.fill(STATUS_INFERRED);
        red.status[[2]] = 2;
        let mut groups = vec![
            Group {
                name: String::new(),
                data: sweep.clone(),
            },
            Group {
                name: "reduced".into(),
                data: red,
            },
        ];
        assert!(
            simulated(&groups).is_none(),
            "a uniform sweep has no overlay"
        );
        groups[0]
            .data
            .attrs
            .insert("refine".into(), serde_json::json!({}));
        let s = simulated(&groups).unwrap();
        assert_eq!(
            s[0].iter().copied().collect::<Vec<_>>(),
            [false, true, false, false, true, false]
        );
        assert_eq!(
            s[1].iter().copied().collect::<Vec<_>>(),
            [true, false, true]
        );
    }
}
