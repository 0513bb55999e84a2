//! Does the anomalous yaw survive a fuller model? (issue 23, Must have 5.)
//! The yaw authority under docs/model-options.md's options, each alone and
//! all together, against MODEL.md's model:
//!
//! * [`table`]: at the operating point (the linear hinge's largest L/D at
//!   κ = 0.5, MODEL.md §7) of each model variant, the rigid wing, the 40°
//!   stop and the linear hinge (`fig_robustness.csv`, `fig_robustness`);
//! * [`curves`]: Fig. 5's authority against frequency with every option on,
//!   beside the default curves (`fig5_robustness`);
//! * [`island`]: the linear hinge's freq × k₀ map of the authority ratio,
//!   default and all options, on one colour scale (`fig_robustness_island`).
//!
//! All in memory through the chosen backend; the numbers go to
//! `robustness.json` and `summary.json`'s `robustness`.

pub mod curves;
pub mod island;
pub mod table;

use std::fs;
use std::path::Path;
use std::time::Instant;

use serde_json::{json, Value};

use super::{ReproduceError, Written};
use crate::engine::Backend;
use crate::params::{AeroModel, CopModel, ModelOption, Numerics, Params};
use crate::sweep::spec::{self, Spec};

/// One model of the comparison: MODEL.md's with some options set.
#[derive(Clone, Copy, Debug)]
pub struct Variant {
    /// Its key in the JSON summary.
    pub key: &'static str,
    /// Its name on the figures.
    pub label: &'static str,
    pub options: &'static [ModelOption],
}

const DICKINSON: ModelOption = ModelOption::Aero(AeroModel::Dickinson1999);
const MOVING: ModelOption = ModelOption::Cop(CopModel::Moving);
const ADDED_MASS: ModelOption = ModelOption::AddedMass(true);

/// MODEL.md's model, each option alone, all three: the table's rows.
pub const VARIANTS: [Variant; 5] = [
    Variant {
        key: "default",
        label: "default",
        options: &[],
    },
    Variant {
        key: "dickinson1999",
        label: "aero dickinson1999",
        options: &[DICKINSON],
    },
    Variant {
        key: "cop_moving",
        label: "cop moving",
        options: &[MOVING],
    },
    Variant {
        key: "added_mass",
        label: "added mass",
        options: &[ADDED_MASS],
    },
    Variant {
        key: "all",
        label: "all three",
        options: &[DICKINSON, MOVING, ADDED_MASS],
    },
];

/// [`VARIANTS`]' MODEL.md model and all-options model.
pub const DEFAULT: Variant = VARIANTS[0];
pub const ALL: Variant = VARIANTS[4];

impl Variant {
    /// `p` with this variant's options set.
    pub fn apply(&self, mut p: Params) -> Params {
        for o in self.options {
            o.apply(&mut p);
        }
        p
    }

    /// Is option `o` set (its value, not only its key)?
    pub fn has(&self, o: ModelOption) -> bool {
        self.options.contains(&o)
    }
}

/// The spec key of an option.
fn option_key(o: ModelOption) -> &'static str {
    match o {
        ModelOption::Aero(_) => "aero",
        ModelOption::Cop(_) => "cop",
        ModelOption::AddedMass(_) => "added_mass",
    }
}

/// Parse the spec `axes` (a JSON object) with every numerical setting of
/// `num` and the options of `v` added as the spec spells them.
pub fn spec_for(mut axes: Value, num: &Numerics, v: &Variant) -> Result<Spec, ReproduceError> {
    let o = axes.as_object_mut().expect("a spec is a JSON object");
    if let Value::Object(n) = serde_json::to_value(num).expect("numerics serialise") {
        o.extend(n);
    }
    for &opt in v.options {
        o.insert(option_key(opt).into(), json!(opt.name()));
    }
    Ok(spec::parse(&axes.to_string())?)
}

/// The runs of consecutive samples where `negative` holds, as
/// `[first, last]` frequencies (Hz): where a curve or a map's row is
/// reversed, gaps kept.
pub fn bands(freqs: &[f64], negative: &[bool]) -> Vec<[f64; 2]> {
    let mut out: Vec<[f64; 2]> = Vec::new();
    let mut open = false;
    for (&f, &n) in freqs.iter().zip(negative) {
        match (n, open) {
            (true, true) => out.last_mut().expect("an open band")[1] = f,
            (true, false) => out.push([f, f]),
            _ => {}
        }
        open = n;
    }
    out
}

/// The three parts, their figures and tables, and `robustness.json`.
pub fn robustness(
    out: &Path,
    quick: bool,
    num: &Numerics,
    backend: &mut dyn Backend,
    w: &mut Written,
) -> Result<Value, ReproduceError> {
    let started = Instant::now();
    let rows = table::operating_points(quick, num, backend)?;
    let t = table::write(out, quick, &rows, w)?;
    let op = |v: &Variant| {
        rows.iter()
            .find(|r| r.variant.key == v.key)
            .map_or(f64::NAN, |r| r.freq_hz)
    };
    let ops = (op(&DEFAULT), op(&ALL));
    let c = curves::fig5_all_options(out, quick, num, ops, backend, w)?;
    let i = island::reversed_island(out, quick, num, ops, backend, w)?;
    let simulations = t["simulations"].as_u64().unwrap_or(0)
        + c["simulations"].as_u64().unwrap_or(0)
        + i["simulations"].as_u64().unwrap_or(0);
    let summary = json!({
        "quick": quick,
        "backend": backend.describe(),
        "simulations": simulations,
        "wall_s": started.elapsed().as_secs_f64(),
        "operating_points": t,
        "fig5": c,
        "island": i,
    });
    let p = out.join("robustness.json");
    fs::write(&p, serde_json::to_vec_pretty(&summary).expect("json"))
        .map_err(|e| ReproduceError::io(&p, e))?;
    w.push(p);
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::bands;

    #[test]
    fn bands_keep_their_gaps() {
        let f = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let n = [true, false, true, true, false, true];
        assert_eq!(bands(&f, &n), vec![[1.0, 1.0], [3.0, 4.0], [6.0, 6.0]]);
        assert!(bands(&f, &[false; 6]).is_empty());
    }
}
