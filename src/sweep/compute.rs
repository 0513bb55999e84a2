//! Phase 2: claim or join the store, write the metadata every process
//! writes alike, and compute the chunks no receipt covers (one shard's, or
//! all), one at a time: memory holds the chunk in flight and one bit per
//! chunk of the receipt listing, nothing per chunk computed.

use std::fs;
use std::path::Path;
use std::time::Instant;

use indexmap::IndexMap;

use super::identity::Identity;
use super::open::{base_attrs, group_meta_bytes, open_store};
use super::plan::{Grids, StagePlan};
use super::receipt::{self, Done, Receipt};
use super::spec::Spec;
use super::{io_at, Options, Shard, SweepError};
use crate::dataset::Dim;
use crate::engine::Backend;
use crate::store::{self, arrays::VarDef, fs as sfs, ChunkedGroup, DirStore, FileSum};
use crate::summary::Summary;

/// What this run did so far.
#[derive(Clone, Debug, Default)]
pub(super) struct Tally {
    /// Chunks with a receipt when the run started.
    pub chunks_before: u64,
    /// Chunks computed because no receipt covered them.
    pub chunks_computed: u64,
    pub simulated: u64,
    pub compute_s: f64,
    /// Chunk files the verification found wrong and had recomputed.
    pub recomputed: Vec<String>,
}

/// A store opened for this run: its stages and their arrays.
pub(super) struct Run<'a> {
    pub spec: &'a Spec,
    pub ident: &'a Identity,
    pub dir: &'a Path,
    /// Cells per chunk of the store.
    pub chunk: u64,
    pub plans: Vec<StagePlan>,
    /// The arrays of each stage, as `plans`.
    pub arrays: Vec<ChunkedGroup>,
    /// Each stage's coordinate chunk files (relative to the store).
    pub coord_files: Vec<Vec<String>>,
    /// Coordinate files of a finished store that were missing or differed
    /// and were rewritten, in words.
    pub coord_repairs: Vec<String>,
    pub started_unix: f64,
    /// A refined sweep's simulated cells: the sweep's chunk files are
    /// built from them, not simulated chunk by chunk.
    pub refined: Option<super::refine::Cells>,
    /// A refined sweep's group attribute `refine`.
    pub refine_attrs: Option<serde_json::Value>,
}

impl<'a> Run<'a> {
    /// Claim `dir` or join the sweep there (refused without `--resume` or a
    /// shard), then write whatever metadata is missing.
    pub fn open(
        spec: &'a Spec,
        ident: &'a Identity,
        dir: &'a Path,
        grids: Grids,
        opts: &Options,
        started_unix: f64,
    ) -> Result<Run<'a>, SweepError> {
        let open = open_store(dir, ident, opts.chunk)?;
        if open.joined && !opts.resume && opts.shard.is_none() {
            return Err(if open.finished {
                SweepError::Finished(dir.to_path_buf())
            } else {
                SweepError::Unfinished(dir.to_path_buf())
            });
        }
        let plans = grids.stages(open.chunk);
        let arrays = plans
            .iter()
            .map(|st| stage_arrays(st, &open.zs, dir, ident))
            .collect::<Result<_, _>>()?;
        let mut run = Run {
            spec,
            ident,
            dir,
            chunk: open.chunk,
            plans,
            arrays,
            coord_files: Vec::new(),
            coord_repairs: Vec::new(),
            started_unix,
            refined: None,
            refine_attrs: None,
        };
        let coords = run.ensure_metadata(&open.zs)?;
        for f in coords
            .iter()
            .flatten()
            .filter(|f| !f.unchanged && open.finished)
        {
            run.coord_repairs.push(format!(
                "{} was missing or differed from the spec's coordinates; rewritten",
                f.rel
            ));
        }
        run.coord_files = coords
            .into_iter()
            .map(|files| files.into_iter().map(|f| f.rel).collect())
            .collect();
        Ok(run)
    }

    pub fn total_cells(&self) -> u64 {
        self.plans.iter().map(|s| s.grid.len()).sum()
    }

    pub fn chunks_total(&self) -> u64 {
        self.plans.iter().map(|s| s.layout.count()).sum()
    }

    /// Write whatever metadata is missing (idempotent: every process with
    /// the same identity writes the same bytes; group metadata only if
    /// absent, so a finished marker is never undone). Coordinates are
    /// rewritten every run, which also repairs a damaged one.
    fn ensure_metadata(
        &self,
        zs: &std::sync::Arc<DirStore>,
    ) -> Result<Vec<Vec<store::CoordFile>>, SweepError> {
        let mut coord_files = Vec::new();
        for (st, arrays) in self.plans.iter().zip(&self.arrays) {
            let p = store::meta_path(self.dir, &format!("/{}", st.group));
            if !p.exists() {
                let attrs = base_attrs(self.spec, self.ident, self.chunk, st.group == "rigid");
                sfs::create_exclusive(&p, &group_meta_bytes(attrs)).map_err(io_at(&p))?;
            }
            let dims: Vec<Dim> = crate::dataset::grid_dims(&st.grid);
            coord_files.push(store::write_coords(
                zs,
                self.dir,
                &format!("/{}", st.group),
                &dims,
            )?);
            arrays.write_missing_meta()?;
        }
        Ok(coord_files)
    }

    /// Compute every chunk without a receipt file (one listing of the
    /// receipts) that `shard` owns (all without one).
    pub fn compute_missing(
        &self,
        backend: &mut dyn Backend,
        shard: Option<Shard>,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<Tally, SweepError> {
        let done = Done::list(self.dir, &self.plans)?;
        let total = self.total_cells();
        let mut cells_done = done.cells(&self.plans);
        let mut tally = Tally {
            chunks_before: done.count(),
            recomputed: self.coord_repairs.clone(),
            ..Tally::default()
        };
        progress(cells_done, total);
        for (k, st) in self.plans.iter().enumerate() {
            for c in 0..st.layout.count() {
                if done.has(k, c) || !shard.is_none_or(|s| s.owns(st.first_unit + c)) {
                    continue;
                }
                let base = cells_done;
                let count = st.layout.cells(c).1;
                tally.compute_s +=
                    self.compute_unit(k, c, backend, &mut |j| progress(base + j, total))?;
                cells_done += count;
                tally.simulated += count;
                tally.chunks_computed += 1;
                progress(cells_done, total);
            }
        }
        Ok(tally)
    }

    /// Integrate chunk `c` of stage `k` (a refined sweep's chunk: rebuild
    /// it from the simulated cells), write its chunk files, then its
    /// receipt; returns the seconds spent integrating.
    pub fn compute_unit(
        &self,
        k: usize,
        c: u64,
        backend: &mut dyn Backend,
        progress: &mut dyn FnMut(u64),
    ) -> Result<f64, SweepError> {
        if k == 0 && self.refined.is_some() {
            self.store_refined_unit(c, 0.0, &backend.describe())?;
            return Ok(0.0);
        }
        let st = &self.plans[k];
        let (start, count) = st.layout.cells(c);
        let params = st.grid.params_range(start, count);
        let t0 = Instant::now();
        let summaries = backend.run(&params, &self.spec.numerics, progress)?;
        let compute_s = t0.elapsed().as_secs_f64();
        assert_eq!(
            summaries.len(),
            params.len(),
            "backend returned a wrong count"
        );
        let columns: Vec<Vec<f64>> = Summary::FIELDS
            .iter()
            .map(|f| summaries.iter().map(|s| (f.get)(s)).collect())
            .collect();
        let status: Vec<u8> = summaries.iter().map(|s| s.status as u8).collect();
        self.store_unit(k, c, &columns, &status, compute_s, &backend.describe())?;
        Ok(compute_s)
    }

    /// Write chunk `c` of the sweep from a refined sweep's cells.
    pub fn store_refined_unit(
        &self,
        c: u64,
        compute_s: f64,
        backend: &str,
    ) -> Result<(), SweepError> {
        let cells = self.refined.as_ref().expect("a refined sweep");
        let (start, count) = self.plans[0].layout.cells(c);
        let (columns, status) = cells.range(start, count);
        self.store_unit(0, c, &columns, &status, compute_s, backend)
    }

    /// Write chunk `c` of stage `k` (one column per summary field, and the
    /// statuses), then its receipt.
    pub fn store_unit(
        &self,
        k: usize,
        c: u64,
        columns: &[Vec<f64>],
        status: &[u8],
        compute_s: f64,
        backend: &str,
    ) -> Result<(), SweepError> {
        let (st, arrays) = (&self.plans[k], &self.arrays[k]);
        let (start, count) = st.layout.cells(c);
        arrays.write_chunk(c, columns, status)?;
        let mut files = IndexMap::new();
        for (name, rel) in arrays.chunk_files(c) {
            let p = self.dir.join(&rel);
            let bytes = fs::read(&p).map_err(io_at(&p))?;
            files.insert(name.to_string(), FileSum::of(&bytes).sha256);
        }
        receipt::write(
            self.dir,
            &Receipt {
                identity: self.ident.hash.clone(),
                stage: st.name.to_string(),
                chunk: c,
                start,
                count,
                files,
                compute_s,
                backend: backend.to_string(),
            },
        )
    }
}

/// The arrays of a stage (built, not written): the summary fields (in the
/// element type the identity's arithmetic stores), then `status`.
fn stage_arrays(
    st: &StagePlan,
    zs: &std::sync::Arc<DirStore>,
    dir: &Path,
    ident: &Identity,
) -> Result<ChunkedGroup, SweepError> {
    let dims: Vec<&str> = st.grid.axes.iter().map(|a| a.key.as_str()).collect();
    let arithmetic = ident.doc["arithmetic"].as_str().unwrap_or("");
    Ok(ChunkedGroup::new(
        zs,
        dir,
        st.group,
        st.layout.clone(),
        &dims,
        &VarDef::summary(),
        store::summary_elem(arithmetic),
    )?)
}
