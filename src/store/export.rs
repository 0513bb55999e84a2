//! Exports of one [`Dataset`] for tools that do not read Zarr v3:
//!
//! * NetCDF classic (CDF-1; 64-bit offset CDF-2 past 2 GiB), for MATLAB's
//!   `ncread` and `xarray.open_dataset`: one variable per dataset variable
//!   (`float64`, NaN where not computed; a coded one such as `edge` as
//!   `int` with `flag_values` / `flag_meanings`), each with `units`,
//!   `long_name` and `description`, coordinate variables named like
//!   their dimensions, `status` as `int` with `flag_values` /
//!   `flag_meanings` (not `short`: the netcdf3 writer pads an attribute
//!   with fill bytes, and five `short` flag values need padding, which
//!   strict readers refuse), a label dimension as `int` codes with
//!   `flag_values` / `flag_meanings`; global attributes: numbers as
//!   `double` (the `fixed_*` parameters: `ncreadatt(f, "/", "fixed_mmax")`
//!   is 18), text as text, nested values as JSON text; and
//!   [`MATLAB_ORDER`] under `dimension_order`, since MATLAB's `ncread`
//!   returns the dimensions reversed.
//! * `.npy` files (numpy `<f8` / `|u1`, C order) in a directory: one per
//!   variable, `status.npy`, `coord_<dim>.npy` per dimension (label
//!   dimensions as `|u1` codes), and `metadata.json` with names, units,
//!   labels and attributes.
//!
//! Every file is written as [`crate::fsutil`] writes outputs: whole
//! (temp, fsync, rename) for regular files, in place for devices and FIFOs.

use std::path::{Path, PathBuf};

use npyz::WriterBuilder;
use serde_json::{json, Value};

use crate::dataset::{Coord, Dataset};
use crate::fsutil::{error_from_kind, write_atomic, write_with};

/// Failures of an export.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("NetCDF: {0}")]
    NetCdf(String),
}

fn io_at(path: &Path) -> impl Fn(std::io::Error) -> ExportError + '_ {
    move |source| ExportError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn nc<E: std::fmt::Debug>(e: E) -> ExportError {
    ExportError::NetCdf(format!("{e:?}"))
}

/// A NetCDF writer's failure at `path`: its I/O errors (which keep only
/// their kind) as the operating system names them.
fn nc_at(path: &Path) -> impl Fn(netcdf3::error::WriteError) -> ExportError + '_ {
    move |e| match e {
        netcdf3::error::WriteError::IOErrorKind(kind) => ExportError::Io {
            path: path.to_path_buf(),
            source: error_from_kind(kind),
        },
        other => nc(other),
    }
}

/// The `dimension_order` global attribute: how MATLAB sees the arrays.
pub const MATLAB_ORDER: &str = "Variables are stored in C (row-major) order, dimensions as listed in the file (the last varies fastest). MATLAB's ncread and Fortran readers return them reversed: size(ncread(f, 'yaw')) lists the last dimension first; permute(x, ndims(x):-1:1) restores the listed order. Python (xarray, netCDF4) keeps the listed order.";

fn attr_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Write `ds` as a NetCDF classic file at `path`.
/// The NetCDF header of `ds`: dimensions, variables with their attributes
/// (units, long_name, description, flags) and the global attributes.
fn netcdf_definition(ds: &Dataset) -> Result<netcdf3::DataSet, ExportError> {
    use netcdf3::{DataSet, DataType};
    let mut d = DataSet::new();
    for dim in &ds.dims {
        d.add_fixed_dim(&dim.name, dim.len()).map_err(nc)?;
    }
    for dim in &ds.dims {
        let n = &dim.name;
        match &dim.coord {
            Coord::Number(_) => {
                d.add_var_f64(n, &[n]).map_err(nc)?;
                if !dim.units.is_empty() {
                    d.add_var_attr_string(n, "units", &dim.units).map_err(nc)?;
                }
            }
            Coord::Label(names) => {
                d.add_var_i32(n, &[n]).map_err(nc)?;
                let codes: Vec<i32> = (0..names.len() as i32).collect();
                d.add_var_attr_i32(n, "flag_values", codes).map_err(nc)?;
                d.add_var_attr_string(n, "flag_meanings", names.join(" "))
                    .map_err(nc)?;
            }
        }
        d.add_var_attr_string(n, "long_name", &dim.long_name)
            .map_err(nc)?;
        d.add_var_attr_string(n, "description", super::coord_description(dim))
            .map_err(nc)?;
        d.add_var_attr_string(n, "spacing", attr_text(&json!(dim.spacing)))
            .map_err(nc)?;
    }
    let dims = ds.dim_names();
    for (name, v) in &ds.vars {
        if v.flags.is_empty() {
            d.add_var_f64(name, &dims).map_err(nc)?;
        } else {
            d.add_var_i32(name, &dims).map_err(nc)?;
            d.add_var_attr_i32(
                name,
                "flag_values",
                v.flags.iter().map(|f| f.0 as i32).collect(),
            )
            .map_err(nc)?;
            let meanings: Vec<&str> = v.flags.iter().map(|f| f.1.as_str()).collect();
            d.add_var_attr_string(name, "flag_meanings", meanings.join(" "))
                .map_err(nc)?;
        }
        d.add_var_attr_string(name, "units", &v.units).map_err(nc)?;
        d.add_var_attr_string(name, "long_name", &v.long_name)
            .map_err(nc)?;
        d.add_var_attr_string(name, "description", &v.description)
            .map_err(nc)?;
    }
    d.add_var("status", &dims, DataType::I32).map_err(nc)?;
    d.add_var_attr_string("status", "long_name", super::STATUS_LONG_NAME)
        .map_err(nc)?;
    d.add_var_attr_string("status", "description", super::STATUS_DESCRIPTION)
        .map_err(nc)?;
    d.add_var_attr_i32(
        "status",
        "flag_values",
        super::STATUS_FLAGS.iter().map(|f| f.0 as i32).collect(),
    )
    .map_err(nc)?;
    d.add_var_attr_string(
        "status",
        "flag_meanings",
        super::STATUS_FLAGS
            .iter()
            .map(|f| f.1)
            .collect::<Vec<_>>()
            .join(" "),
    )
    .map_err(nc)?;
    d.add_global_attr_string("Conventions", "CF-1.8")
        .map_err(nc)?;
    d.add_global_attr_string("dimension_order", MATLAB_ORDER)
        .map_err(nc)?;
    for (k, v) in &ds.attrs {
        if !netcdf3::is_valid_name(k) || k == "dimension_order" {
            continue;
        }
        match v.as_f64() {
            Some(x) => d.add_global_attr_f64(k, vec![x]).map_err(nc)?,
            None => d.add_global_attr_string(k, attr_text(v)).map_err(nc)?,
        }
    }
    Ok(d)
}

pub fn to_netcdf(ds: &Dataset, path: &Path) -> Result<(), ExportError> {
    use netcdf3::{FileWriter, Version};
    let d = netcdf_definition(ds)?;
    let bytes: u64 = (ds.len() as u64) * (8 * ds.vars.len() as u64 + 2);
    let version = if bytes < (1 << 31) - (1 << 24) {
        Version::Classic
    } else {
        Version::Offset64Bit
    };
    let write = |tmp: &Path| -> Result<(), ExportError> {
        let mut w = FileWriter::open(tmp).map_err(nc_at(path))?;
        w.set_def(&d, version, 0).map_err(nc_at(path))?;
        for dim in &ds.dims {
            match &dim.coord {
                Coord::Number(v) => w.write_var_f64(&dim.name, v).map_err(nc_at(path))?,
                Coord::Label(names) => {
                    let codes: Vec<i32> = (0..names.len() as i32).collect();
                    w.write_var_i32(&dim.name, &codes).map_err(nc_at(path))?
                }
            }
        }
        for (name, v) in &ds.vars {
            let data = v.data.as_standard_layout();
            let data = data.as_slice().expect("standard layout");
            if v.flags.is_empty() {
                w.write_var_f64(name, data).map_err(nc_at(path))?;
            } else {
                // NaN (no code) as the int fill value NetCDF defines.
                let codes: Vec<i32> = data
                    .iter()
                    .map(|&x| {
                        if x.is_finite() {
                            x as i32
                        } else {
                            i32::MIN + 1
                        }
                    })
                    .collect();
                w.write_var_i32(name, &codes).map_err(nc_at(path))?;
            }
        }
        let st: Vec<i32> = ds.status.iter().map(|&s| s as i32).collect();
        w.write_var_i32("status", &st).map_err(nc_at(path))?;
        w.close().map_err(nc_at(path))
    };
    write_with(path, write, io_at(path))
}

fn npy_bytes<T: npyz::AutoSerialize + Clone>(
    shape: &[usize],
    data: impl IntoIterator<Item = T>,
) -> std::io::Result<Vec<u8>> {
    let shape: Vec<u64> = shape.iter().map(|&n| n as u64).collect();
    let mut buf = Vec::new();
    let mut w = npyz::WriteOptions::new()
        .default_dtype()
        .shape(&shape)
        .writer(&mut buf)
        .begin_nd()?;
    w.extend(data)?;
    w.finish()?;
    Ok(buf)
}

/// Write `ds` as `.npy` files and `metadata.json` into `outdir` (created
/// if needed). Returns the files written.
pub fn to_npy(ds: &Dataset, outdir: &Path) -> Result<Vec<PathBuf>, ExportError> {
    std::fs::create_dir_all(outdir).map_err(io_at(outdir))?;
    let mut files = Vec::new();
    let mut put = |name: String, bytes: std::io::Result<Vec<u8>>| -> Result<(), ExportError> {
        let p = outdir.join(name);
        let bytes = bytes.map_err(io_at(&p))?;
        write_atomic(&p, &bytes).map_err(io_at(&p))?;
        files.push(p);
        Ok(())
    };
    let shape = ds.shape();
    for (name, v) in &ds.vars {
        put(
            format!("{name}.npy"),
            npy_bytes(&shape, v.data.as_standard_layout().iter().copied()),
        )?;
    }
    put(
        "status.npy".into(),
        npy_bytes(&shape, ds.status.as_standard_layout().iter().copied()),
    )?;
    for d in &ds.dims {
        let bytes = match &d.coord {
            Coord::Number(v) => npy_bytes(&[v.len()], v.iter().copied()),
            Coord::Label(names) => npy_bytes(&[names.len()], 0..names.len() as u8),
        };
        put(format!("coord_{}.npy", d.name), bytes)?;
    }
    let meta = json!({
        "order": "C",
        "dims": ds.dims.iter().map(|d| json!({
            "name": d.name,
            "units": d.units,
            "long_name": d.long_name,
            "spacing": d.spacing,
            "file": format!("coord_{}.npy", d.name),
            "labels": match &d.coord { Coord::Label(l) => json!(l), Coord::Number(_) => Value::Null },
        })).collect::<Vec<_>>(),
        "variables": ds.vars.iter().map(|(n, v)| json!({
            "name": n, "units": v.units, "long_name": v.long_name, "description": v.description,
            "flag_values": v.flags.iter().map(|f| f.0).collect::<Vec<_>>(),
            "flag_meanings": v.flags.iter().map(|f| f.1.as_str()).collect::<Vec<_>>(),
            "file": format!("{n}.npy"),
        })).collect::<Vec<_>>(),
        "status": {
            "file": "status.npy",
            "flag_values": super::STATUS_FLAGS.iter().map(|f| f.0).collect::<Vec<_>>(),
            "flag_meanings": super::STATUS_FLAGS.iter().map(|f| f.1).collect::<Vec<_>>(),
        },
        "attributes": ds.attrs,
    });
    put(
        "metadata.json".into(),
        Ok(serde_json::to_vec_pretty(&meta).expect("json")),
    )?;
    Ok(files)
}
