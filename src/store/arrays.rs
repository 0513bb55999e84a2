//! The arrays of one group that a sweep fills one work unit (chunk) at a
//! time: one array per variable (`float64`, or gzip-compressed `float32`
//! for a sweep in f32: [`super::summary_elem`]) and `status`, all on the same
//! [`ChunkLayout`]. Callers see chunk numbers, columns of values and file
//! paths, never Zarr.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde_json::{Map, Value};
use zarrs::array::Array;

use super::{
    build_array, child, chunk_files, meta_path, node_path, status_attrs, store_array_meta,
    store_chunk, var_attrs, ChunkLayout, DirStore, Elem, StoreError, STATUS, STATUS_LONG_NAME,
};
use crate::dataset::{Variable, STATUS_NOT_RUN};

/// One variable of a [`ChunkedGroup`]: name, UDUNITS unit, long name,
/// description.
pub struct VarDef<'a> {
    pub name: &'a str,
    pub units: String,
    pub long_name: &'a str,
    pub description: String,
}

impl VarDef<'_> {
    /// The variables of the summary table, in storage order.
    pub fn summary() -> Vec<VarDef<'static>> {
        crate::summary::Summary::FIELDS
            .iter()
            .map(|f| VarDef {
                name: f.name,
                units: f.unit.to_string(),
                long_name: f.long_name,
                description: f.description(),
            })
            .collect()
    }
}

/// The variables and status of one group, chunked by `layout`.
pub struct ChunkedGroup {
    dir: PathBuf,
    node: String,
    layout: ChunkLayout,
    /// The variables' element type (`F64` or `F32`).
    elem: Elem,
    /// The variables in order, then `status`.
    arrays: Vec<(String, Array<DirStore>)>,
}

impl ChunkedGroup {
    /// The arrays of `group` (built, not written) over dimensions `dims`,
    /// the variables stored as `elem` (`F64`, or `F32` for values
    /// computed in f32).
    pub fn new(
        zs: &Arc<DirStore>,
        dir: &Path,
        group: &str,
        layout: ChunkLayout,
        dims: &[&str],
        vars: &[VarDef],
        elem: Elem,
    ) -> Result<ChunkedGroup, StoreError> {
        assert!(
            matches!(elem, Elem::F64 | Elem::F32),
            "summary arrays are floats"
        );
        let node = node_path(group)?;
        let mut arrays = Vec::new();
        for v in vars {
            let vnode = child(&node, v.name);
            let var = Variable::new(&v.units, v.long_name, &v.description, Default::default());
            let a = build_array(zs, dir, &vnode, elem, &layout, dims, var_attrs(&var))?;
            arrays.push((v.name.to_string(), a));
        }
        let snode = child(&node, STATUS);
        let attrs: Map<String, Value> = status_attrs(STATUS_LONG_NAME);
        let a = build_array(zs, dir, &snode, Elem::U8, &layout, dims, attrs)?;
        arrays.push((STATUS.to_string(), a));
        Ok(ChunkedGroup {
            dir: dir.to_path_buf(),
            node,
            layout,
            elem,
            arrays,
        })
    }

    pub fn layout(&self) -> &ChunkLayout {
        &self.layout
    }

    /// Write each array's `zarr.json` that does not exist yet (every
    /// process of one sweep writes the same bytes).
    pub fn write_missing_meta(&self) -> Result<(), StoreError> {
        for (name, a) in &self.arrays {
            let vnode = child(&self.node, name);
            if !meta_path(&self.dir, &vnode).exists() {
                store_array_meta(a, &self.dir, &vnode)?;
            }
        }
        Ok(())
    }

    fn zerr(&self, name: &str, e: zarrs::array::ArrayError) -> StoreError {
        let node = child(&self.node, name);
        StoreError::Zarr {
            path: self.dir.join(node.trim_start_matches('/')),
            source: Box::new(e),
        }
    }

    /// Write chunk `c`: one column of values per variable and the
    /// statuses, each as long as the chunk's cells (padded here), every
    /// file written even when it holds only fill values. In a `float32`
    /// group each value is rounded to f32 (exact for values an f32
    /// backend computed).
    pub fn write_chunk(
        &self,
        c: u64,
        columns: &[Vec<f64>],
        status: &[u8],
    ) -> Result<(), StoreError> {
        let idx = self.layout.indices(c);
        let full = self.layout.chunk_cells() as usize;
        let (vars, st) = self.arrays.split_at(self.arrays.len() - 1);
        assert_eq!(columns.len(), vars.len(), "one column per variable");
        for ((name, a), col) in vars.iter().zip(columns) {
            let r = if self.elem == Elem::F32 {
                let mut v: Vec<f32> = col.iter().map(|&x| x as f32).collect();
                v.resize(full, f32::NAN);
                store_chunk(a, &idx, v.as_slice())
            } else {
                let mut v = col.clone();
                v.resize(full, f64::NAN);
                store_chunk(a, &idx, v.as_slice())
            };
            r.map_err(|e| self.zerr(name, e))?;
        }
        let mut s = status.to_vec();
        s.resize(full, STATUS_NOT_RUN);
        store_chunk(&st[0].1, &idx, s.as_slice()).map_err(|e| self.zerr(STATUS, e))
    }

    /// The files of chunk `c`: (array name, path relative to the store),
    /// the variables first, then `status`.
    pub fn chunk_files(&self, c: u64) -> Vec<(&str, String)> {
        let idx = self.layout.indices(c);
        self.arrays
            .iter()
            .map(|(name, a)| (name.as_str(), a.chunk_key(&idx).as_str().to_string()))
            .collect()
    }

    /// Every chunk file of every array (for a finished group's checksums).
    pub fn all_files(&self) -> impl Iterator<Item = String> + '_ {
        self.arrays.iter().flat_map(|(_, a)| chunk_files(a))
    }

    /// The statuses of chunk `c`'s cells (decoded, crc32c checked; the
    /// padding of an edge chunk left out).
    pub fn status_chunk(&self, c: u64) -> Result<Vec<u8>, StoreError> {
        let (_, count) = self.layout.cells(c);
        let idx = self.layout.indices(c);
        let a = &self.arrays.last().expect("status array").1;
        let mut v: Vec<u8> = a
            .retrieve_chunk_opt(&idx, &super::codec_opts())
            .map_err(|e| StoreError::Zarr {
                path: self.dir.join(a.chunk_key(&idx).as_str()),
                source: Box::new(e),
            })?;
        v.truncate(count as usize);
        Ok(v)
    }
}
