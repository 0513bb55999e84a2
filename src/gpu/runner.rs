//! Running a batch on a [`GpuContext`]: chunking, dispatch splitting,
//! read-back, and the [`GpuBackend`] that implements [`Backend`].
//!
//! Per chunk of at most `max_chunk` simulations, each with its own steps
//! per cycle (`SimParams::steps`; a chunk is in `params::kernel_class_order`, by
//! steps, then kernel class, so neighbouring invocations share their loop
//! length and branches):
//!
//! 1. `write_buffer` the chunk's [`SimParams`]; `clear_buffer` its states
//!    (every simulation from rest) or `write_buffer` them with each start
//!    state (a warm start); `clear_buffer` its [`Control`] count;
//! 2. one submission per dispatch, each advancing every running simulation
//!    by a few whole cycles (state stays on the GPU; a finished simulation
//!    idles), and copying the count of finished simulations into one of two
//!    small read-back buffers: while dispatch k runs, the count after k − 1
//!    is read, which gives progress and tells when to stop (every
//!    simulation finished: settled and averaged, capped, or diverged);
//! 3. a last submission copies the summaries (with each simulation's end
//!    and half-phase states) into a `MAP_READ | COPY_DST` staging buffer,
//!    which is mapped and read.
//!
//! A dispatch advances each running simulation by `steps_per_dispatch / N`
//! cycles, N the chunk's largest count, so its work stays bounded.
//!
//! Buffers are created on first use, sized for the largest chunk seen so far
//! (never above `max_chunk`), and reused for every later chunk and batch.

use bytemuck::Zeroable;

use crate::backend::{
    check_lengths, check_steps_call, Backend, EngineError, GpuError, Outcome, Start,
};
use crate::model::dynamics::State;
use crate::params::{kernel_class_order, Numerics, Params};
use crate::summary::Summary;

use super::context::GpuContext;
use super::layout::{Control, Job, SimParams, SimState, SimSummary};

const STATE: u64 = size_of::<SimState>() as u64;
const PARAMS: u64 = size_of::<SimParams>() as u64;
const SUMMARY: u64 = size_of::<SimSummary>() as u64;
const CONTROL: u64 = size_of::<Control>() as u64;

/// The buffers of one chunk and their bind group.
struct ChunkBuffers {
    /// Simulations they hold.
    capacity: u32,
    job: wgpu::Buffer,
    params: wgpu::Buffer,
    states: wgpu::Buffer,
    summaries: wgpu::Buffer,
    staging: wgpu::Buffer,
    control: wgpu::Buffer,
    /// Two read-back copies of `control`, used in turn.
    control_read: [wgpu::Buffer; 2],
    bind_group: wgpu::BindGroup,
}

impl ChunkBuffers {
    fn new(ctx: &GpuContext, capacity: u32) -> Result<ChunkBuffers, EngineError> {
        let d = &ctx.device;
        let scope_oom = d.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let scope_val = d.push_error_scope(wgpu::ErrorFilter::Validation);
        let n = capacity as u64;
        let buf = |label, size, usage| {
            d.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        };
        use wgpu::BufferUsages as U;
        let job = buf("job", size_of::<Job>() as u64, U::UNIFORM | U::COPY_DST);
        let params = buf("params", n * PARAMS, U::STORAGE | U::COPY_DST);
        let states = buf("states", n * STATE, U::STORAGE | U::COPY_DST);
        let summaries = buf("summaries", n * SUMMARY, U::STORAGE | U::COPY_SRC);
        let staging = buf("staging", n * SUMMARY, U::MAP_READ | U::COPY_DST);
        let control = buf("control", CONTROL, U::STORAGE | U::COPY_SRC | U::COPY_DST);
        let control_read = [0, 1].map(|_| buf("control_read", CONTROL, U::MAP_READ | U::COPY_DST));
        let bind_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("wing"),
            layout: &ctx.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: job.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: params.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: states.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: summaries.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: control.as_entire_binding(),
                },
            ],
        });
        let val = pollster::block_on(scope_val.pop());
        let oom = pollster::block_on(scope_oom.pop());
        if let Some(source) = val.or(oom) {
            return Err(GpuError::Allocate { capacity, source }.into());
        }
        Ok(ChunkBuffers {
            capacity,
            job,
            params,
            states,
            summaries,
            staging,
            control,
            control_read,
            bind_group,
        })
    }
}

/// Workgroup counts (x, y) covering `n` invocations of `wg` each, with x
/// within the per-dimension limit (the kernel flattens them back).
pub fn dispatch_size(n: u32, wg: u32, max_per_dim: u32) -> (u32, u32) {
    let groups = n.div_ceil(wg).max(1);
    let x = groups.min(max_per_dim);
    (x, groups.div_ceil(x))
}

/// Read a mapped-for-read buffer's `Control` count (the submission that
/// wrote it has completed).
fn read_count(
    ctx: &GpuContext,
    buf: &wgpu::Buffer,
    written: wgpu::SubmissionIndex,
) -> Result<u32, EngineError> {
    let slice = buf.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    // Not `wait_indefinitely`: that would wait for the dispatch queued behind.
    ctx.device
        .poll(wgpu::PollType::Wait {
            submission_index: Some(written),
            timeout: None,
        })
        .map_err(GpuError::Poll)?;
    rx.recv()
        .map_err(|_| GpuError::MapLost)?
        .map_err(GpuError::Map)?;
    let count = {
        let view = slice.get_mapped_range().map_err(GpuError::MapRange)?;
        bytemuck::pod_read_unaligned::<Control>(&view).finished
    };
    buf.unmap();
    Ok(count)
}

/// The GPU backend: a [`GpuContext`] and its reusable buffers.
///
/// `progress` reports simulation-equivalents of work done (a chunk of n
/// simulations a third of the way through its cycles counts n/3), so a
/// progress bar moves between dispatches, not only between chunks.
pub struct GpuBackend {
    ctx: GpuContext,
    buffers: Option<ChunkBuffers>,
}

impl GpuBackend {
    pub fn new(ctx: GpuContext) -> GpuBackend {
        GpuBackend { ctx, buffers: None }
    }

    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    /// Allocate the buffers for a batch of `n` simulations now (capped at the
    /// chunk size), so the first run does not pay for it (benchmarks).
    pub fn reserve(&mut self, n: usize) -> Result<(), EngineError> {
        let n = n.min(self.ctx.max_chunk as usize).max(1) as u32;
        self.buffers(n).map(|_| ())
    }

    /// Buffers holding at least `n` simulations (n ≤ max_chunk).
    fn buffers(&mut self, n: u32) -> Result<&ChunkBuffers, EngineError> {
        let grow = self.buffers.as_ref().is_none_or(|b| b.capacity < n);
        if grow {
            // Drop the old ones first so both never coexist.
            self.buffers = None;
            self.buffers = Some(ChunkBuffers::new(&self.ctx, n)?);
        }
        Ok(self.buffers.as_ref().expect("just created"))
    }

    /// Run the simulations `batch.params[order[..]]` as one chunk;
    /// outcomes come back in `order`'s order.
    fn run_chunk(
        &mut self,
        batch: &Batch,
        order: &[usize],
        done_before: u64,
        progress: &mut dyn FnMut(u64),
    ) -> Result<Vec<Outcome>, EngineError> {
        let num = batch.num;
        let n = order.len() as u32;
        let (host, starts) = batch.records(order);
        let most = order.iter().map(|&i| batch.steps[i]).max().unwrap_or(1);
        let wg = self.ctx.workgroup_size;
        let (gx, gy) = dispatch_size(n, wg, self.ctx.limits.max_compute_workgroups_per_dimension);
        let per = (self.ctx.steps_per_dispatch / most).max(1);
        // Every simulation finishes within max_cycles; one dispatch more
        // than that bound means the kernel is broken, not slow.
        let max_dispatches = num.max_cycles().div_ceil(per) + 1;
        self.buffers(n)?;
        let ctx = &self.ctx;
        let b = self.buffers.as_ref().expect("allocated above");

        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        ctx.queue
            .write_buffer(&b.params, 0, bytemuck::cast_slice(&host));
        if let Some(starts) = &starts {
            ctx.queue
                .write_buffer(&b.states, 0, bytemuck::cast_slice(starts));
        }
        let job = Job::new(num, n, per);
        ctx.queue.write_buffer(&b.job, 0, bytemuck::bytes_of(&job));
        let wait = |idx: wgpu::SubmissionIndex| {
            ctx.device
                .poll(wgpu::PollType::Wait {
                    submission_index: Some(idx),
                    timeout: None,
                })
                .map(|_| ())
                .map_err(|e| EngineError::from(GpuError::Poll(e)))
        };
        let mut pending: Option<(wgpu::SubmissionIndex, usize)> = None;
        let mut finished = 0u32;
        let mut k = 0u32;
        while finished < n {
            if k == max_dispatches {
                return Err(GpuError::Unfinished {
                    finished,
                    n,
                    dispatches: k,
                }
                .into());
            }
            let mut enc = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("wing"),
                });
            if k == 0 {
                if starts.is_none() {
                    enc.clear_buffer(&b.states, 0, Some(n as u64 * STATE));
                }
                enc.clear_buffer(&b.control, 0, None);
            }
            {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("wing"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&ctx.pipeline);
                pass.set_bind_group(0, &b.bind_group, &[]);
                pass.dispatch_workgroups(gx, gy, 1);
            }
            let slot = (k % 2) as usize;
            enc.copy_buffer_to_buffer(&b.control, 0, &b.control_read[slot], 0, CONTROL);
            let idx = ctx.queue.submit([enc.finish()]);
            k += 1;
            // Read the count of the previous dispatch while this one runs.
            if let Some((prev, prev_slot)) = pending.replace((idx, slot)) {
                finished = read_count(ctx, &b.control_read[prev_slot], prev)?;
                progress(done_before + finished as u64);
            }
        }
        // The last dispatch (if the loop ended on its predecessor's count).
        if let Some((idx, _)) = pending.take() {
            wait(idx)?;
        }
        let mut enc = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("wing"),
            });
        enc.copy_buffer_to_buffer(&b.summaries, 0, &b.staging, 0, n as u64 * SUMMARY);
        wait(ctx.queue.submit([enc.finish()]))?;
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Run(e).into());
        }
        read_outcomes(ctx, &b.staging, n)
    }
}

/// Map the `MAP_READ` buffer `staging` (filled by a submission that has
/// completed) and read its first `n` records as outcomes.
fn read_outcomes(
    ctx: &GpuContext,
    staging: &wgpu::Buffer,
    n: u32,
) -> Result<Vec<Outcome>, EngineError> {
    let slice = staging.slice(0..n as u64 * SUMMARY);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    ctx.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(GpuError::Poll)?;
    rx.recv()
        .map_err(|_| GpuError::MapLost)?
        .map_err(GpuError::Map)?;
    let out = {
        let view = slice.get_mapped_range().map_err(GpuError::MapRange)?;
        let raw: &[SimSummary] = bytemuck::cast_slice(&view);
        raw.iter()
            .map(|s| {
                s.to_outcome()
                    .ok_or_else(|| EngineError::from(GpuError::BadStatus(s.status)))
            })
            .collect::<Result<Vec<_>, _>>()
    };
    staging.unmap();
    out
}

impl Backend for GpuBackend {
    fn arithmetic(&self) -> &'static str {
        "gpu_f32"
    }

    fn describe(&self) -> String {
        format!(
            "gpu: {} [{:?}], workgroup {}, chunk {}",
            self.ctx.adapter_info.name,
            self.ctx.adapter_info.backend,
            self.ctx.workgroup_size,
            self.ctx.max_chunk
        )
    }

    fn run(
        &mut self,
        params: &[Params],
        num: &Numerics,
        progress: &mut dyn FnMut(u64),
    ) -> Result<Vec<Summary>, EngineError> {
        let out = self.run_auto_from(params, &[], num, progress)?;
        Ok(out.into_iter().map(|o| o.summary).collect())
    }

    fn run_from(
        &mut self,
        params: &[Params],
        init: &[State<f64>],
        num: &Numerics,
    ) -> Result<Vec<Outcome>, EngineError> {
        self.run_auto_from(params, init, num, &mut |_| {})
    }

    fn run_steps_from(
        &mut self,
        params: &[Params],
        init: &[Start],
        steps: &[u32],
        num: &Numerics,
    ) -> Result<Vec<Outcome>, EngineError> {
        check_steps_call(params.len(), init.len(), steps, num)?;
        let batch = Batch {
            params,
            init,
            steps,
            num,
        };
        self.run_steps(&batch, &mut |_| {})
    }
}

/// One batch as the kernel runs it: simulation i is `params[i]` at
/// `steps[i]` steps per cycle from `init[i]` (`init` empty: from rest).
struct Batch<'a> {
    params: &'a [Params],
    init: &'a [Start],
    steps: &'a [u32],
    num: &'a Numerics,
}

impl Batch<'_> {
    /// The kernel's records of the simulations `order`: their parameters,
    /// and with a warm start their states before the first cycle (status 0
    /// = not started, `y` the start `fresh_state` takes; None: from rest,
    /// the states are cleared).
    fn records(&self, order: &[usize]) -> (Vec<SimParams>, Option<Vec<SimState>>) {
        let host = order
            .iter()
            .map(|&i| SimParams::gpu(&self.params[i], self.steps[i]))
            .collect();
        let starts = (!self.init.is_empty()).then(|| {
            order
                .iter()
                .map(|&i| {
                    let mut s = SimState::zeroed();
                    s.track.y = self.init[i].y.map(|c| c as f32);
                    s.track.contraction = self.init[i].contraction as f32;
                    s
                })
                .collect()
        });
        (host, starts)
    }
}

impl GpuBackend {
    /// `num.steps` (auto: the ladder of [`crate::steps::run_auto`], every
    /// rung after the first warm-started on the GPU from the state the
    /// previous one ended in, simulations at different rungs in one
    /// dispatch) from the start states `init` (empty: rest).
    fn run_auto_from(
        &mut self,
        params: &[Params],
        init: &[State<f64>],
        num: &Numerics,
        progress: &mut dyn FnMut(u64),
    ) -> Result<Vec<Outcome>, EngineError> {
        num.validate()?;
        check_lengths(params.len(), init.len(), None)?;
        // One call may mix rungs: they share the dispatches.
        crate::steps::run_auto(params, init, num, |ps, ys, steps, n| {
            let batch = Batch {
                params: ps,
                init: ys,
                steps,
                num: n,
            };
            self.run_steps(&batch, progress)
        })
    }

    /// [`Backend::run_steps_from`] after its checks, in chunks (one
    /// dispatch may mix counts; a simulation's numbers do not depend on its
    /// neighbours or their counts).
    fn run_steps(
        &mut self,
        batch: &Batch,
        progress: &mut dyn FnMut(u64),
    ) -> Result<Vec<Outcome>, EngineError> {
        let order = kernel_class_order(batch.params, batch.steps);
        let mut out = vec![Outcome::none(); batch.params.len()];
        let mut done = 0u64;
        for chunk in order.chunks(self.ctx.max_chunk as usize) {
            let outcomes = self.run_chunk(batch, chunk, done, progress)?;
            for (&i, o) in chunk.iter().zip(outcomes) {
                out[i] = o;
            }
            done += chunk.len() as u64;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dispatch_covers_every_simulation_once() {
        for &(n, wg, dim) in &[
            (1, 64, 65535),
            (4097, 64, 65535),
            (1000, 8, 16),
            (255, 64, 2),
        ] {
            let (x, y) = dispatch_size(n, wg, dim);
            assert!(x <= dim && y <= dim.max(y));
            let invocations = x as u64 * y as u64 * wg as u64;
            assert!(invocations >= n as u64, "{n} {wg} {dim}");
            // At most one partial row of workgroups beyond what is needed.
            assert!(invocations < n as u64 + (x as u64 + 1) * wg as u64);
        }
    }
}
