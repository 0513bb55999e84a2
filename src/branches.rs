//! Yaw authority along each branch of a symmetry-broken orbit (issue 24,
//! `reduce --branches`).
//!
//! A reduced cell that is [`SYMMETRY_BROKEN`] settled at κ = 0.5 on one of
//! a pair of mirror-image orbits, and its sweep's κ = 0.5 ± h points may lie
//! on either. The derivative a controller around that trim point sees is
//! taken along one branch: the κ = 0.5 simulation is run again (keeping its
//! final state y₀ and half-phase state y(T/2)), and every κ point of the
//! rule is run warm-started from y₀ (the branch it settled on) and from
//! −y(T/2) (the cycle-start state of its mirror image,
//! S(y)(t) = −y(t + T/2)), plus κ = 0.5 itself from the mirror state. All
//! runs of all cells go to the backend in two batches. The κ rule of the
//! reduction then gives each branch's authority, with its error bar.
//!
//! By the drive's symmetry −M_κ(t + κT) = M₁₋κ(t), the mirror branch at
//! 0.5 ± h is the negated branch at 0.5 ∓ h, so the two slopes are the same
//! number computed from different runs, and the two trim yaws are opposite:
//! what `tests/symmetry.rs` checks.

use ndarray::{ArrayD, Dimension, IxDyn};
use serde_json::json;

use crate::backend::{Backend, EngineError, Outcome};
use crate::dataset::{DatasetError, Variable};
use crate::model::dynamics::State;
use crate::params::{Numerics, Params};
use crate::reduce::{Reduced, SYMMETRY_BROKEN};
use crate::summary::Status;
use crate::sweep::grid::Grid;
use crate::sweep::spec::{self, SpecError};

/// Failures of [`branches`].
#[derive(Debug, thiserror::Error)]
pub enum BranchError {
    #[error(
        "the sweep has no `spec` attribute to rebuild its cells from (written by flapscape sweep)"
    )]
    NoSpec,
    #[error("the sweep's stored spec does not parse")]
    Spec(#[source] SpecError),
    #[error("the sweep's axes {sweep:?} are not its spec's {spec:?}")]
    Axes {
        sweep: Vec<String>,
        spec: Vec<String>,
    },
    #[error("per-branch authority needs kappa = 0.5 on the kappa axis (it is the trim point the branches start from); the axis is {0:?}")]
    NoCenter(Vec<f64>),
    #[error("running the branch simulations")]
    Engine(#[source] EngineError),
    #[error(transparent)]
    Dataset(#[from] DatasetError),
}

impl BranchError {
    /// The user's input is at fault (exit status 2).
    pub fn is_input(&self) -> bool {
        match self {
            BranchError::Engine(e) => e.is_input(),
            BranchError::Dataset(_) => false,
            _ => true,
        }
    }
}

/// What [`branches`] computed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BranchCounts {
    /// Symmetry-broken cells.
    pub cells: u64,
    /// Cells with both branch authorities (every branch run ok).
    pub both: u64,
    /// Simulations run.
    pub simulations: u64,
}

/// The branch variables, in output order: name, long_name (a few words,
/// for a colourbar), description.
pub const BRANCH_VARS: [(&str, &str, &str); 6] = [
    (
        "branch_authority",
        "yaw authority on own branch",
        "Yaw authority d(yaw)/d(kappa) along the branch the kappa = 0.5 orbit settled on (warm-started from it).",
    ),
    (
        "branch_authority_err",
        "error bar, own-branch authority",
        "Error bar of branch_authority: the yaw error bars through the kappa rule.",
    ),
    (
        "mirror_authority",
        "yaw authority on mirror branch",
        "Yaw authority d(yaw)/d(kappa) along the mirror-image branch (warm-started from the mirrored state).",
    ),
    (
        "mirror_authority_err",
        "error bar, mirror authority",
        "Error bar of mirror_authority: the yaw error bars through the kappa rule.",
    ),
    (
        "branch_yaw",
        "trim yaw on own branch",
        "Mean yaw torque at kappa = 0.5 on the branch the orbit settled on (signed trim yaw).",
    ),
    (
        "mirror_yaw",
        "trim yaw on mirror branch",
        "Mean yaw torque at kappa = 0.5 on the mirror-image branch (signed trim yaw).",
    ),
];

/// One symmetry-broken cell: where it is and its κ points' parameters.
struct Cell {
    /// Index over the reduced dimensions.
    at: Vec<usize>,
    /// Parameters at each κ value of the axis.
    params: Vec<Params>,
}

/// The symmetry-broken cells of `reduced`, each with its parameters at
/// every κ value (rebuilt from the sweep's stored spec).
fn broken_cells(
    sweep: &crate::dataset::Dataset,
    reduced: &Reduced,
) -> Result<(Vec<Cell>, Numerics), BranchError> {
    let text = match sweep.attrs.get("spec") {
        Some(serde_json::Value::String(s)) => s.clone(),
        Some(v @ serde_json::Value::Object(_)) => v.to_string(),
        _ => return Err(BranchError::NoSpec),
    };
    let spec = spec::parse(&text).map_err(BranchError::Spec)?;
    let grid = Grid::new(&spec);
    let names: Vec<String> = sweep.dim_names().iter().map(|s| s.to_string()).collect();
    let spec_names: Vec<String> = grid.axes.iter().map(|a| a.key.clone()).collect();
    if names != spec_names || grid.shape() != sweep.shape() {
        return Err(BranchError::Axes {
            sweep: names,
            spec: spec_names,
        });
    }
    let k = sweep.dim_index("kappa")?;
    let nk = sweep.dims[k].len();
    let cells = reduced
        .dataset
        .status
        .indexed_iter()
        .filter(|(_, &s)| s == SYMMETRY_BROKEN)
        .map(|(idx, _)| {
            let at: Vec<usize> = idx.slice().to_vec();
            let params = (0..nk)
                .map(|j| {
                    let mut full = at.clone();
                    full.insert(k, j);
                    grid.params(grid.ravel(&full))
                })
                .collect();
            Cell { at, params }
        })
        .collect();
    Ok((cells, spec.numerics))
}

/// −y: the mirror image's cycle-start state from the half-phase state.
fn mirror(half: &State<f64>) -> State<f64> {
    half.map(|x| -x)
}

/// Σ_j w_j yaw_j and Σ_j |w_j|·yaw_err_j over one branch's outcomes (NaN
/// unless every used run is ok).
fn slope(runs: &[Outcome], weights: &[f64]) -> (f64, f64) {
    let mut a = 0.0;
    let mut e = 0.0;
    for (o, &w) in runs.iter().zip(weights) {
        if w == 0.0 {
            continue;
        }
        if o.summary.status != Status::Ok {
            return (f64::NAN, f64::NAN);
        }
        a += w * o.summary.yaw;
        e += w.abs() * o.summary.yaw_err.abs();
    }
    (a, e)
}

/// Compute the per-branch authority of every [`SYMMETRY_BROKEN`] cell of
/// `reduced` (a reduction of `sweep`) on `backend` and add the
/// [`BRANCH_VARS`] to its dataset (NaN in every other cell), with the
/// attribute `branches`.
pub fn branches(
    sweep: &crate::dataset::Dataset,
    reduced: &mut Reduced,
    backend: &mut dyn Backend,
) -> Result<BranchCounts, BranchError> {
    let rule = reduced.kappa.clone();
    let c = rule
        .center
        .ok_or_else(|| BranchError::NoCenter(rule.values.clone()))?;
    let (cells, num) = broken_cells(sweep, reduced)?;
    let nk = rule.values.len();
    let shape = reduced.dataset.status.shape().to_vec();
    let mut out: Vec<ArrayD<f64>> = BRANCH_VARS
        .iter()
        .map(|_| ArrayD::from_elem(IxDyn(&shape), f64::NAN))
        .collect();
    let mut counts = BranchCounts {
        cells: cells.len() as u64,
        ..BranchCounts::default()
    };
    if !cells.is_empty() {
        // Batch 1: the trim points again, for their states.
        let centers: Vec<Params> = cells.iter().map(|x| x.params[c]).collect();
        let trims = backend
            .run_from(&centers, &[], &num)
            .map_err(BranchError::Engine)?;
        // Batch 2: every κ point from y₀ and from the mirror, per cell.
        let mut params = Vec::with_capacity(cells.len() * 2 * nk);
        let mut init = Vec::with_capacity(params.capacity());
        for (cell, t) in cells.iter().zip(&trims) {
            if t.summary.status != Status::Ok {
                continue;
            }
            for start in [t.state, mirror(&t.half)] {
                for p in &cell.params {
                    params.push(*p);
                    init.push(start);
                }
            }
        }
        let runs = if params.is_empty() {
            Vec::new()
        } else {
            backend
                .run_from(&params, &init, &num)
                .map_err(BranchError::Engine)?
        };
        counts.simulations = (centers.len() + params.len()) as u64;
        let mut runs = runs.chunks(2 * nk);
        for (cell, t) in cells.iter().zip(&trims) {
            if t.summary.status != Status::Ok {
                continue;
            }
            let r = runs.next().expect("two branches per ok trim point");
            let (own, mir) = r.split_at(nk);
            let (a, ae) = slope(own, &rule.weights);
            let (m, me) = slope(mir, &rule.weights);
            let at = IxDyn(&cell.at);
            let yaw = |o: &Outcome| {
                if o.summary.status == Status::Ok {
                    o.summary.yaw
                } else {
                    f64::NAN
                }
            };
            for (v, x) in out.iter_mut().zip([a, ae, m, me, yaw(t), yaw(&mir[c])]) {
                v[&at] = x;
            }
            counts.both += (a.is_finite() && m.is_finite()) as u64;
        }
    }
    for ((name, long_name, description), data) in BRANCH_VARS.iter().zip(out) {
        reduced
            .dataset
            .insert(name, Variable::new("uN m", long_name, description, data))?;
    }
    reduced.dataset.attrs.insert(
        "branches".into(),
        json!({
            "cells": counts.cells,
            "both_branches": counts.both,
            "simulations": counts.simulations,
            "backend": backend.describe(),
            "method": "kappa = 0.5 run again; every kappa point warm-started from its final state and from the mirror of its half-phase state",
        }),
    );
    Ok(counts)
}
