//! One long-lived GPU context: instance, adapter, device, queue, the
//! compiled kernel and its bind group layout, and the chunk size the
//! adapter's limits allow.
//!
//! Device acquisition ([`GpuContext::open`], [`GpuContext::from_adapter`]) is
//! separate from the work ([`super::runner`]), so tests and tools can build
//! one context and run many batches on it.

use std::borrow::Cow;

use crate::backend::{AdapterSelector, EngineError, GpuError};

use super::layout::{Job, BYTES_PER_SIM, MAX_STRIDE};

/// The kernel source, embedded at build time.
pub const SHADER: &str = include_str!("../../shaders/wing.wgsl");

/// Default cap on simulations per chunk: 2^20 (about 300 MB of buffers).
/// Larger batches run as several chunks on the same buffers.
pub const DEFAULT_MAX_CHUNK: u32 = 1 << 20;

/// Default target of RK4 steps per invocation per dispatch: 1024, i.e. four
/// cycles at the default 256 steps per cycle. Each dispatch is its own
/// submission, so no submission runs long (watchdogs) and progress is
/// reported between them.
pub const DEFAULT_STEPS_PER_DISPATCH: u32 = 1024;

/// Smallest default workgroup size (the kernel's `WG` override): 64, two
/// NVIDIA warps or one AMD wave64. See [`default_workgroup_size`].
pub const DEFAULT_WORKGROUP_SIZE: u32 = 64;

/// The workgroup size for an adapter: [`DEFAULT_WORKGROUP_SIZE`] rounded up
/// to whole subgroups of the adapter's largest subgroup size, within its
/// limits. The kernel has no shared memory and no barriers, so any size
/// works; on lavapipe sizes 8 to 256 ran within 4 % of each other.
pub fn default_workgroup_size(info: &wgpu::AdapterInfo, limits: &wgpu::Limits) -> u32 {
    let sg = info.subgroup_max_size.clamp(1, 128);
    clamp_workgroup_size(DEFAULT_WORKGROUP_SIZE.div_ceil(sg) * sg, limits)
}

fn clamp_workgroup_size(wg: u32, limits: &wgpu::Limits) -> u32 {
    wg.clamp(1, limits.max_compute_invocations_per_workgroup)
        .min(limits.max_compute_workgroup_size_x)
}

/// How to build a [`GpuContext`]. `Default` suits any adapter.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GpuOptions {
    /// Which adapter ([`adapters`] order); `None`: wgpu's high-performance
    /// default.
    pub adapter: Option<AdapterSelector>,
    /// Cap on simulations per chunk (default [`DEFAULT_MAX_CHUNK`]); the
    /// adapter's limits may lower it further. Tests set it small to exercise
    /// chunking without allocating gigabytes.
    pub max_chunk: u32,
    /// Workgroup size; `None` (the default) picks
    /// [`default_workgroup_size`] for the adapter. Clamped to
    /// `max_compute_invocations_per_workgroup` and `max_compute_workgroup_size_x`.
    pub workgroup_size: Option<u32>,
    /// Target RK4 steps per simulation per dispatch (default
    /// [`DEFAULT_STEPS_PER_DISPATCH`]); a dispatch advances
    /// max(1, this / steps) whole cycles.
    pub steps_per_dispatch: u32,
}

impl Default for GpuOptions {
    fn default() -> Self {
        GpuOptions {
            adapter: None,
            max_chunk: DEFAULT_MAX_CHUNK,
            workgroup_size: None,
            steps_per_dispatch: DEFAULT_STEPS_PER_DISPATCH,
        }
    }
}

/// What `flapscape devices` shows of one adapter.
#[derive(Clone, Debug, serde::Serialize)]
pub struct AdapterReport {
    /// Position in [`adapters`] (what `--adapter INDEX` takes).
    pub index: usize,
    pub name: String,
    /// PCI bus id (tells identical cards apart; empty when the driver gives none).
    pub pci_bus_id: String,
    /// Vulkan, Metal, Dx12, Gl…
    pub backend: String,
    /// DiscreteGpu, IntegratedGpu, VirtualGpu, Cpu (a software rasterizer), Other.
    pub device_type: String,
    pub driver: String,
    pub driver_info: String,
    /// Bytes.
    pub max_storage_buffer_binding_size: u64,
    /// Bytes.
    pub max_buffer_size: u64,
    pub max_compute_workgroups_per_dimension: u32,
    pub max_compute_invocations_per_workgroup: u32,
    /// Smallest and largest subgroup size.
    pub subgroup_size: (u32, u32),
    /// The kernel's workgroup size on this adapter.
    pub workgroup_size: u32,
    /// Simulations per chunk these limits allow (before [`DEFAULT_MAX_CHUNK`]).
    pub max_chunk_by_limits: u64,
}

impl AdapterReport {
    pub fn new(index: usize, info: &wgpu::AdapterInfo, limits: &wgpu::Limits) -> AdapterReport {
        AdapterReport {
            index,
            name: info.name.clone(),
            pci_bus_id: info.device_pci_bus_id.clone(),
            backend: format!("{:?}", info.backend),
            device_type: format!("{:?}", info.device_type),
            driver: info.driver.clone(),
            driver_info: info.driver_info.clone(),
            max_storage_buffer_binding_size: limits.max_storage_buffer_binding_size,
            max_buffer_size: limits.max_buffer_size,
            max_compute_workgroups_per_dimension: limits.max_compute_workgroups_per_dimension,
            max_compute_invocations_per_workgroup: limits.max_compute_invocations_per_workgroup,
            subgroup_size: (info.subgroup_min_size, info.subgroup_max_size),
            workgroup_size: default_workgroup_size(info, limits),
            max_chunk_by_limits: chunk_limit(limits, default_workgroup_size(info, limits)),
        }
    }
}

fn instance() -> wgpu::Instance {
    // WGPU_BACKEND etc. are honoured, as in every wgpu program.
    wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env())
}

/// Every adapter wgpu can see on this machine, in a fixed order (the
/// indices `--adapter` takes); empty when none.
pub fn adapters() -> Vec<wgpu::Adapter> {
    let inst = instance();
    pollster::block_on(inst.enumerate_adapters(wgpu::Backends::all()))
}

/// Reports of [`adapters`].
pub fn list_adapters() -> Vec<AdapterReport> {
    adapters()
        .iter()
        .enumerate()
        .map(|(i, a)| AdapterReport::new(i, &a.get_info(), &a.limits()))
        .collect()
}

/// Rank of a device type for `auto`: discrete before integrated before
/// virtual before other; `None` for software rasterizers (device type Cpu).
fn hardware_rank(t: wgpu::DeviceType) -> Option<u8> {
    match t {
        wgpu::DeviceType::DiscreteGpu => Some(0),
        wgpu::DeviceType::IntegratedGpu => Some(1),
        wgpu::DeviceType::VirtualGpu => Some(2),
        wgpu::DeviceType::Other => Some(3),
        wgpu::DeviceType::Cpu => None,
    }
}

/// Index of the best hardware adapter (not a software rasterizer), if any.
pub fn best_hardware_adapter(adapters: &[wgpu::Adapter]) -> Option<usize> {
    adapters
        .iter()
        .enumerate()
        .filter_map(|(i, a)| hardware_rank(a.get_info().device_type).map(|r| (r, i)))
        .min()
        .map(|(_, i)| i)
}

/// The index in `infos` that `sel` names: an index, or the one adapter
/// whose name or PCI bus id contains the text (case-insensitive).
pub fn select_adapter(
    infos: &[wgpu::AdapterInfo],
    sel: &AdapterSelector,
) -> Result<usize, GpuError> {
    let available = || {
        infos
            .iter()
            .enumerate()
            .map(|(i, a)| format!("[{i}] {} {}", a.name, a.device_pci_bus_id))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let not_found = || GpuError::AdapterNotFound {
        selector: sel.clone(),
        available: if infos.is_empty() {
            "none".into()
        } else {
            available()
        },
    };
    match sel {
        AdapterSelector::Index(i) if *i < infos.len() => Ok(*i),
        AdapterSelector::Index(_) => Err(not_found()),
        AdapterSelector::Name(n) => {
            let n = n.to_lowercase();
            let hits: Vec<usize> = (0..infos.len())
                .filter(|&i| {
                    infos[i].name.to_lowercase().contains(&n)
                        || (!infos[i].device_pci_bus_id.is_empty()
                            && infos[i].device_pci_bus_id.to_lowercase().contains(&n))
                })
                .collect();
            match hits.as_slice() {
                [i] => Ok(*i),
                [] => Err(not_found()),
                // Identical cards share a name: the index or the bus id decides.
                _ => Err(GpuError::AdapterNotFound {
                    selector: sel.clone(),
                    available: format!(
                        "{} match; give an index or a PCI bus id: {}",
                        hits.len(),
                        available()
                    ),
                }),
            }
        }
    }
}

/// Simulations one chunk may hold under `limits` with workgroup size `wg`:
/// every per-simulation buffer within one storage binding and one buffer,
/// and the 2-D dispatch within the workgroup-count limit.
pub fn chunk_limit(limits: &wgpu::Limits, wg: u32) -> u64 {
    let by_binding = limits.max_storage_buffer_binding_size / MAX_STRIDE;
    let by_buffer = limits.max_buffer_size / MAX_STRIDE;
    let dim = limits.max_compute_workgroups_per_dimension as u64;
    let by_dispatch = dim.saturating_mul(dim).saturating_mul(wg as u64);
    by_binding
        .min(by_buffer)
        .min(by_dispatch)
        .min(u32::MAX as u64)
}

/// A device ready to run the wing kernel. Build once, run many batches.
pub struct GpuContext {
    pub(crate) adapter_info: wgpu::AdapterInfo,
    pub(crate) limits: wgpu::Limits,
    pub(crate) device: wgpu::Device,
    pub(crate) queue: wgpu::Queue,
    pub(crate) pipeline: wgpu::ComputePipeline,
    pub(crate) layout: wgpu::BindGroupLayout,
    /// The kernel's `WG`.
    pub(crate) workgroup_size: u32,
    /// Simulations per chunk (a multiple of the workgroup size).
    pub(crate) max_chunk: u32,
    pub(crate) steps_per_dispatch: u32,
    // Keeps the adapter (and so the instance) alive with the device.
    _adapter: wgpu::Adapter,
}

impl GpuContext {
    /// The adapter `options.adapter` names, else the default one
    /// (high-performance preference); [`GpuError::NoAdapter`] when wgpu
    /// finds none.
    pub fn open(options: GpuOptions) -> Result<GpuContext, EngineError> {
        let adapter = match &options.adapter {
            Some(sel) => {
                let mut all = adapters();
                let infos: Vec<wgpu::AdapterInfo> = all.iter().map(|a| a.get_info()).collect();
                if infos.is_empty() {
                    return Err(GpuError::NoAdapter.into());
                }
                all.swap_remove(select_adapter(&infos, sel)?)
            }
            None => {
                let inst = instance();
                pollster::block_on(inst.request_adapter(&wgpu::RequestAdapterOptions {
                    power_preference: wgpu::PowerPreference::HighPerformance,
                    ..Default::default()
                }))
                .map_err(|_| GpuError::NoAdapter)?
            }
        };
        GpuContext::from_adapter(adapter, options)
    }

    /// A context on a given adapter: request the device with the adapter's
    /// own limits (so chunks can be as large as the hardware allows), compile
    /// the kernel with the chosen workgroup size.
    pub fn from_adapter(
        adapter: wgpu::Adapter,
        options: GpuOptions,
    ) -> Result<GpuContext, EngineError> {
        let adapter_info = adapter.get_info();
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("flapscape"),
            required_features: wgpu::Features::empty(),
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|source| GpuError::RequestDevice {
            adapter: adapter_info.name.clone(),
            source,
        })?;

        let workgroup_size = match options.workgroup_size {
            Some(wg) => clamp_workgroup_size(wg, &limits),
            None => default_workgroup_size(&adapter_info, &limits),
        };
        let by_limits = chunk_limit(&limits, workgroup_size);
        let mut max_chunk = (options.max_chunk.max(1) as u64).min(by_limits);
        if max_chunk >= workgroup_size as u64 {
            max_chunk -= max_chunk % workgroup_size as u64;
        }
        let uniform_ok = limits.max_uniform_buffer_binding_size >= size_of::<Job>() as u64;
        if max_chunk == 0 || !uniform_ok || limits.max_storage_buffers_per_shader_stage < 3 {
            return Err(GpuError::TooLimited {
                adapter: adapter_info.name.clone(),
            }
            .into());
        }

        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("wing.wgsl"),
            source: wgpu::ShaderSource::Wgsl(Cow::Borrowed(SHADER)),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("wing"),
            entries: &super::layout::bind_group_layout_entries(),
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("wing"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("wing"),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some("main"),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &[("WG", workgroup_size as f64)],
                ..Default::default()
            },
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Compile(e).into());
        }

        Ok(GpuContext {
            adapter_info,
            limits,
            device,
            queue,
            pipeline,
            layout,
            workgroup_size,
            max_chunk: max_chunk as u32,
            steps_per_dispatch: options.steps_per_dispatch.max(1),
            _adapter: adapter,
        })
    }

    /// The adapter's name, backend, type and driver.
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.adapter_info
    }

    /// The limits the device was created with (the adapter's).
    pub fn limits(&self) -> &wgpu::Limits {
        &self.limits
    }

    /// The kernel's workgroup size `WG`.
    pub fn workgroup_size(&self) -> u32 {
        self.workgroup_size
    }

    /// Simulations per chunk.
    pub fn max_chunk(&self) -> u32 {
        self.max_chunk
    }

    /// Device memory one full chunk takes (bytes).
    pub fn chunk_bytes(&self) -> u64 {
        self.max_chunk as u64 * BYTES_PER_SIM
    }

    /// "llvmpipe (LLVM 15.0.7, 256 bits) (Vulkan)".
    pub fn adapter_label(&self) -> String {
        format!(
            "{} ({:?})",
            self.adapter_info.name, self.adapter_info.backend
        )
    }
}
