//! Phase 4: what a run did, built in one place for shard runs and
//! finishing runs alike.

use super::compute::{Run, Tally};
use super::{now_unix, Counts, Options, Report, StageReport, Timings};
use crate::engine::Backend;

/// This run's timings.
pub(super) fn timings(tally: &Tally, started_unix: f64, finished_unix: f64) -> Timings {
    Timings {
        started_unix,
        finished_unix,
        compute_s: tally.compute_s,
        simulated: tally.simulated,
        simulations_per_s: if tally.compute_s > 0.0 {
            tally.simulated as f64 / tally.compute_s
        } else {
            0.0
        },
        resumed: tally.chunks_before > 0,
    }
}

/// The report of a run; `counts` per stage when it finished the store
/// (None for a shard, which does not read the other shards' chunks).
pub(super) fn build(
    run: &Run,
    backend: &dyn Backend,
    opts: &Options,
    counts: Option<Vec<Counts>>,
    tally: Tally,
) -> Report {
    let finished = counts.is_some();
    let counts = counts.unwrap_or_else(|| vec![Counts::default(); run.plans.len()]);
    let mut stages = run
        .plans
        .iter()
        .zip(counts)
        .map(|(st, counts)| StageReport {
            group: st.group.to_string(),
            shape: st.grid.shape(),
            counts,
        });
    Report {
        identity: run.ident.hash.clone(),
        backend: backend.describe(),
        chunk: run.chunk,
        shard: opts.shard.map(|s| s.to_string()),
        finished,
        sweep: stages.next().expect("sweep stage"),
        rigid: stages.next(),
        chunks_total: run.chunks_total(),
        chunks_before: tally.chunks_before,
        chunks_computed: tally.chunks_computed,
        timings: timings(&tally, run.started_unix, now_unix()),
        recomputed: tally.recomputed,
    }
}
