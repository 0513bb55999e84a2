//! `flapscape devices`: the adapters wgpu can see (the index `--adapter`
//! and `FLAPSCAPE_ADAPTER` take; the PCI bus id tells identical cards apart),
//! the limits that size the GPU backend's chunks, and which path `auto` takes.

use crate::gpu::{list_adapters, AdapterReport};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Print JSON (one array of adapters) instead of text.
    #[arg(long)]
    pub json: bool,
}

fn mib(bytes: u64) -> String {
    format!("{:.0} MiB", bytes as f64 / (1u64 << 20) as f64)
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let adapters = list_adapters();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&adapters)?);
        return Ok(());
    }
    if adapters.is_empty() {
        println!(
            "no GPU adapters found (the GPU backend is unavailable; --backend auto uses the CPU)"
        );
        return Ok(());
    }
    for (i, a) in adapters.iter().enumerate() {
        print_adapter(i, a);
    }
    let hardware = adapters.iter().any(|a| a.device_type != "Cpu");
    let level = crate::reference::SimdLevel::configured();
    println!(
        "--backend auto takes {}",
        if hardware {
            "the first discrete, integrated or virtual GPU above".to_string()
        } else {
            format!(
                "the CPU's SIMD lanes ({}, {} per vector): software adapters are slower",
                level.name(),
                level.lanes()
            )
        }
    );
    Ok(())
}

fn print_adapter(i: usize, a: &AdapterReport) {
    println!("[{i}] {}", a.name);
    if !a.pci_bus_id.is_empty() {
        println!("    pci bus id                    {}", a.pci_bus_id);
    }
    println!("    backend                       {}", a.backend);
    println!("    device type                   {}", a.device_type);
    println!(
        "    driver                        {} {}",
        a.driver, a.driver_info
    );
    println!(
        "    max storage binding size      {}",
        mib(a.max_storage_buffer_binding_size)
    );
    println!(
        "    max buffer size               {}",
        mib(a.max_buffer_size)
    );
    println!(
        "    max workgroups per dimension  {}",
        a.max_compute_workgroups_per_dimension
    );
    println!(
        "    max invocations per workgroup {}",
        a.max_compute_invocations_per_workgroup
    );
    println!(
        "    subgroup size                 {}..{}",
        a.subgroup_size.0, a.subgroup_size.1
    );
    println!("    kernel workgroup size         {}", a.workgroup_size);
    println!(
        "    simulations per chunk         {} by the limits, {} by default",
        a.max_chunk_by_limits,
        a.max_chunk_by_limits
            .min(crate::gpu::context::DEFAULT_MAX_CHUNK as u64)
    );
}
