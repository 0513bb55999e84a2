//! f32 throughput probe for the roofline in BENCHMARKS.md.
//!
//! ```text
//! cargo run --release --example f32_peak            # GPU (wgpu) and CPU probes
//! cargo run --release --example f32_peak -- gpu     # only the wgpu probe
//! cargo run --release --example f32_peak -- cpu     # only the CPU probe
//! ```
//!
//! GPU: a WGSL kernel in which every invocation runs 8 independent chains
//! `x = OP(x)·b + c` for OP = identity, sin, cos, exp, log and 1/x (and
//! `x = fma(x, b, c)` with the builtin), on whatever adapter wgpu picks (lavapipe here). The FMA kernel
//! kernels give the f32 peak (2 FLOP per link); each other kernel's time per
//! chain link, minus `muladd`'s, is OP's cost in FMA-equivalents.
//!
//! CPU: one thread per core of AVX2 FMA on 12 independent 8-lane
//! accumulators, the native peak that lavapipe's 256-bit code can approach;
//! and, timed in thread CPU time (so other processes' load does not count),
//! one thread of AVX2 FMA and of AVX-512 FMA (24 × 16-lane accumulators),
//! times the cores: the idle machine's peak per instruction set (the probe
//! of `flapscape bench`, `cli::bench_limit::Peak`).
//!
//! Prints one JSON object. Each measurement is the best of 3 timed runs after
//! a warm-up (which includes the shader compile).

use std::time::Instant;

use anyhow::{Context, Result};
use serde_json::{json, Value};
use wgpu::util::DeviceExt;

const CHAINS: usize = 8;
const WG: u32 = 64;
const UNROLL: usize = 32;

/// (name, chain link as a function of `X`, b, c, initial value): b and c
/// keep every chain bounded and away from special cases. `fma` uses the
/// builtin, `muladd` lets the compiler contract; the others are `muladd`
/// around one operation, so their cost is measured against `muladd`.
const OPS: [(&str, &str, f32, f32, f32); 7] = [
    ("fma", "fma(X, p.b, p.c)", 0.999, 0.001, 0.5),
    ("muladd", "X * p.b + p.c", 0.999, 0.001, 0.5),
    ("sin", "sin(X) * p.b + p.c", 0.9, 0.1, 0.5),
    ("cos", "cos(X) * p.b + p.c", 0.9, 0.1, 0.5),
    ("exp", "exp(X) * p.b + p.c", 0.5, -0.6, -0.3),
    ("log", "log(X) * p.b + p.c", 0.5, 1.5, 1.5),
    ("div", "(1.0 / X) * p.b + p.c", 0.5, 1.5, 1.5),
];

fn shader(op: &str) -> String {
    let mut init = String::new();
    let mut body = String::new();
    let mut sum = String::from("0.0");
    for k in 0..CHAINS {
        init += &format!("    var x{k} = p.x0 + f32(i % 7u) * 1e-6 + {k}.0 * 1e-7;\n");
        let e = op.replace('X', &format!("x{k}"));
        body += &format!("        x{k} = {e};\n");
    }
    // Unrolled: the loop's own overhead spread over UNROLL links per chain.
    body = body.repeat(UNROLL);
    for k in 0..CHAINS {
        sum += &format!(" + x{k}");
    }
    format!(
        r#"
struct P {{ iters: u32, b: f32, c: f32, x0: f32 }}
@group(0) @binding(0) var<uniform> p: P;
@group(0) @binding(1) var<storage, read_write> out: array<f32>;
@compute @workgroup_size({WG})
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {{
    let i = gid.x;
{init}    for (var it = 0u; it < p.iters; it++) {{
{body}    }}
    out[i] = {sum};
}}
"#
    )
}

fn gpu_probe() -> Result<Value> {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle());
    let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::HighPerformance,
        ..Default::default()
    }))
    .context("no wgpu adapter")?;
    let info = adapter.get_info();
    let (device, queue) =
        pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor::default()))?;
    let invocations: u32 = 1 << 16;
    let out = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("out"),
        size: invocations as u64 * 4,
        usage: wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
    let mut rows = Vec::new();
    let mut fma_ns_per_link = None;
    for (name, op, b, c, x0) in OPS {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(name),
            source: wgpu::ShaderSource::Wgsl(shader(op).into()),
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(name),
            layout: None,
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        let run = |iters: u32| -> Result<f64> {
            let mut bytes = Vec::new();
            bytes.extend_from_slice(&iters.to_le_bytes());
            for v in [b, c, x0] {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
            let uni = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("p"),
                contents: &bytes,
                usage: wgpu::BufferUsages::UNIFORM,
            });
            let bg = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: None,
                layout: &pipeline.get_bind_group_layout(0),
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: uni.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: out.as_entire_binding(),
                    },
                ],
            });
            let mut enc = device.create_command_encoder(&Default::default());
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                pass.set_pipeline(&pipeline);
                pass.set_bind_group(0, &bg, &[]);
                pass.dispatch_workgroups(invocations / WG, 1, 1);
            }
            let t0 = Instant::now();
            queue.submit([enc.finish()]);
            device.poll(wgpu::PollType::wait_indefinitely())?;
            Ok(t0.elapsed().as_secs_f64())
        };
        // Warm up (compiles), calibrate to ~0.25 s, then best of 3.
        run(1)?;
        let probe_iters = 32;
        let t = run(probe_iters)?.max(1e-4);
        let iters = ((probe_iters as f64 * 0.3 / t) as u32).clamp(4, 1 << 22);
        let best = (0..3)
            .map(|_| run(iters))
            .collect::<Result<Vec<_>>>()?
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        let links = invocations as f64 * (CHAINS * UNROLL) as f64 * iters as f64;
        let ns_per_link = best * 1e9 / links;
        let mut row = json!({
            "op": name, "iters": iters, "seconds": best,
            "links_per_s": links / best,
        });
        if name == "fma" || name == "muladd" {
            row["gflops"] = json!(2.0 * links / best / 1e9);
            if name == "muladd" {
                fma_ns_per_link = Some(ns_per_link);
            }
        } else if let Some(f) = fma_ns_per_link {
            row["fma_equivalents"] = json!(ns_per_link / f - 1.0);
            row["op_per_s"] = json!(1e9 / (ns_per_link - f).max(1e-12));
        }
        eprintln!("gpu {name}: {row}");
        rows.push(row);
    }
    Ok(json!({
        "adapter": format!("{} ({:?}, {})", info.name, info.backend, info.driver_info),
        "invocations": invocations, "chains": CHAINS, "unroll": UNROLL, "rows": rows,
    }))
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn fma_loop(iters: u64, seed: f32) -> f32 {
    use std::arch::x86_64::*;
    const ACC: usize = 12;
    let b = _mm256_set1_ps(0.999);
    let c = _mm256_set1_ps(0.001);
    let mut acc = [_mm256_set1_ps(seed); ACC];
    for (k, a) in acc.iter_mut().enumerate() {
        *a = _mm256_add_ps(*a, _mm256_set1_ps(k as f32 * 1e-3));
    }
    for _ in 0..iters {
        for a in acc.iter_mut() {
            *a = _mm256_fmadd_ps(*a, b, c);
        }
    }
    let mut s = _mm256_setzero_ps();
    for a in acc {
        s = _mm256_add_ps(s, a);
    }
    let mut v = [0f32; 8];
    _mm256_storeu_ps(v.as_mut_ptr(), s);
    v.iter().sum()
}

/// One thread's FMA rate at 256 and 512 bits, in CPU time, times the cores:
/// the machine's peak as if it were idle (this VM's two cores are shared).
/// The probe `flapscape bench` runs beside its rates (`cli::bench_limit`).
fn cpu_probe_cpu_time() -> Value {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get()) as f64;
    let peak = flapscape::cli::bench_limit::Peak::measure();
    let gflops = |lane_fma: Option<f64>| lane_fma.map(|r| 2.0 * r / 1e9);
    let (g256, g512) = (
        gflops(peak.avx2_lane_fma_per_s),
        gflops(peak.avx512_lane_fma_per_s),
    );
    eprintln!("cpu-time peak x {cores} cores: avx2 {g256:?} GFLOP/s, avx512 {g512:?} GFLOP/s");
    json!({"cores": cores, "avx2_fma_gflops": g256, "avx512_fma_gflops": g512})
}

fn cpu_probe() -> Result<Value> {
    #[cfg(target_arch = "x86_64")]
    {
        anyhow::ensure!(
            is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"),
            "no AVX2/FMA"
        );
        let threads = std::thread::available_parallelism()?.get();
        let flop_per_iter = 12.0 * 8.0 * 2.0;
        let run = |iters: u64| -> f64 {
            let t0 = Instant::now();
            let hs: Vec<_> = (0..threads)
                .map(|t| std::thread::spawn(move || unsafe { fma_loop(iters, 0.5 + t as f32) }))
                .collect();
            let s: f32 = hs.into_iter().map(|h| h.join().unwrap()).sum();
            std::hint::black_box(s);
            t0.elapsed().as_secs_f64()
        };
        let t = run(1 << 20).max(1e-4);
        let iters = ((1u64 << 20) as f64 * 0.25 / t) as u64;
        let best = (0..3).map(|_| run(iters)).fold(f64::INFINITY, f64::min);
        let gflops = threads as f64 * iters as f64 * flop_per_iter / best / 1e9;
        eprintln!("cpu avx2 fma: {threads} threads, {gflops:.1} GFLOP/s");
        Ok(
            json!({"threads": threads, "isa": "avx2 fma (256-bit)", "gflops": gflops,
                  "cpu_time": cpu_probe_cpu_time()}),
        )
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        Ok(json!(null))
    }
}

fn main() -> Result<()> {
    let which = std::env::args().nth(1).unwrap_or_else(|| "all".into());
    let mut out = json!({});
    if which == "all" || which == "gpu" {
        out["gpu"] = gpu_probe()?;
    }
    if which == "all" || which == "cpu" {
        out["cpu"] = cpu_probe()?;
    }
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}
