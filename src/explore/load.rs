//! A finished sweep directory as the explorer's list of [`Group`]s.
//!
//! This is the one place that knows how the results are stored: a Zarr
//! store ([`crate::store::groups`] + [`crate::store::read`], every finished
//! group), or else the older layout (`manifest.json`, one `.npy` per field,
//! `rigid_*.npy`, `reduced/`), kept until `sweep` writes only the store.

use std::path::Path;

use ndarray::{ArrayD, IxDyn};
use serde_json::Value;

use super::data::Group;
use super::error::ExploreError;
use crate::dataset::{Coord, Dataset, Dim, Variable};
use crate::sweep::manifest::AxisInfo;
use crate::sweep::store::{read_f64_shaped, read_u8_shaped};

fn dims_of(axes: &[AxisInfo]) -> Vec<Dim> {
    axes.iter()
        .map(|a| Dim {
            name: a.name.clone(),
            units: a.unit.clone(),
            long_name: a.name.clone(),
            spacing: a.spacing,
            coord: match a.numbers() {
                Some(v) => Coord::Number(v),
                None => Coord::Label((0..a.len()).map(|i| a.text(i)).collect()),
            },
        })
        .collect()
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ExploreError + '_ {
    move |source| ExploreError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn shaped(dir: &Path, file: &str, shape: &[usize]) -> Result<ArrayD<f64>, ExploreError> {
    let p = dir.join(file);
    let v = read_f64_shaped(&p, shape).map_err(io(&p))?;
    Ok(ArrayD::from_shape_vec(IxDyn(shape), v).expect("read_f64_shaped checks the shape"))
}

fn status(dir: &Path, file: &str, shape: &[usize]) -> Result<ArrayD<u8>, ExploreError> {
    let p = dir.join(file);
    let v = read_u8_shaped(&p, shape).map_err(io(&p))?;
    Ok(ArrayD::from_shape_vec(IxDyn(shape), v).expect("read_u8_shaped checks the shape"))
}

fn bad(dir: &Path, e: crate::dataset::DatasetError) -> ExploreError {
    ExploreError::Load {
        dir: dir.to_path_buf(),
        message: e.to_string(),
    }
}

/// Every group of the finished sweep in `dir`: the sweep `""` first, then
/// `rigid`, `reduced`, … A subgroup that is not finished (a reduction being
/// written) is left out; the sweep itself must be finished.
pub fn load_dir(dir: &Path) -> Result<Vec<Group>, ExploreError> {
    use crate::store::{self, StoreError};
    if let Ok(names) = store::groups(dir) {
        if names.iter().any(|n| n.is_empty()) {
            let mut groups = Vec::new();
            for name in names {
                match store::read(dir, &name) {
                    Ok(data) => groups.push(Group { name, data }),
                    Err(StoreError::Unfinished { .. }) if !name.is_empty() => {}
                    Err(e) => {
                        return Err(ExploreError::Load {
                            dir: dir.to_path_buf(),
                            message: e.to_string(),
                        })
                    }
                }
            }
            groups.sort_by_key(|g| !g.name.is_empty());
            return Ok(groups);
        }
    }
    let m = crate::sweep::read_manifest(dir)?;
    let mut groups = Vec::new();
    let stages = std::iter::once(("", &m.sweep, "status.npy"))
        .chain(m.rigid.iter().map(|r| ("rigid", r, "rigid_status.npy")));
    for (name, stage, status_file) in stages {
        let mut ds = Dataset::new(dims_of(&stage.axes));
        for f in stage.fields.iter().filter(|f| f.dtype == "<f8") {
            let var = Variable {
                units: f.unit.clone(),
                long_name: f.name.clone(),
                data: shaped(dir, &f.file, &stage.shape)?,
            };
            ds.insert(&f.name, var).map_err(|e| bad(dir, e))?;
        }
        ds.set_status(status(dir, status_file, &stage.shape)?)
            .map_err(|e| bad(dir, e))?;
        ds.attrs.insert(
            "spec".into(),
            Value::Object(m.spec.clone().into_iter().collect()),
        );
        ds.attrs
            .insert("backend".into(), Value::from(m.backend.as_str()));
        groups.push(Group {
            name: name.to_string(),
            data: ds,
        });
    }
    if let Some(r) = crate::reduce::read_report(dir) {
        let mut ds = Dataset::new(dims_of(&r.axes));
        for a in r.arrays.iter().filter(|a| a.dtype == "<f8") {
            let var = Variable {
                units: a.unit.clone(),
                long_name: a.description.clone(),
                data: shaped(dir, &a.file, &r.shape)?,
            };
            ds.insert(&a.name, var).map_err(|e| bad(dir, e))?;
        }
        let sf = format!("{}/reduced_status.npy", crate::reduce::REDUCED_DIR);
        ds.set_status(status(dir, &sf, &r.shape)?)
            .map_err(|e| bad(dir, e))?;
        groups.push(Group {
            name: "reduced".into(),
            data: ds,
        });
    }
    Ok(groups)
}
