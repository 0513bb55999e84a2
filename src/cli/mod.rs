//! The command line: one module per subcommand, each with its `Args` and
//! `run`. Errors that are the user's (bad input) carry [`InputError`] or
//! [`ParamError`](crate::params::ParamError) and exit with status 2.

use clap::{Parser, Subcommand};

pub mod bench;
pub mod bench_limit;
pub mod devices;
pub mod explore;
pub mod export;
pub mod param_flags;
pub mod plot;
pub mod quasi;
pub mod reduce;
pub mod reproduce;
pub mod simulate;
pub mod slurm;
pub mod sweep;
pub mod validate;

/// Design-space explorer for passively pitching flapping wings (MODEL.md).
///
/// Units: frequencies in Hz, angles in degrees, torques in µN·m, stiffness
/// in µN·m/rad, lengths in mm, areas in mm² at the command line; results in
/// mN, µN·m, mW and radians (JSON) or degrees (text).
#[derive(Debug, Parser)]
#[command(name = "flapscape", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Integrate one wing and print its cycle-averaged summary.
    Simulate(simulate::Args),
    /// The translational quasi-steady model (MODEL.md §8) at one speed.
    QuasiSteady(quasi::Args),
    /// List GPU adapters wgpu can see.
    Devices(devices::Args),
    /// Random simulations on the GPU and on the CPU reference, compared field by field.
    Validate(validate::Args),
    /// Throughput in simulation-steps per second, GPU vs CPU, side by side.
    Bench(bench::Args),
    /// Run a sweep spec (JSON) over its Cartesian product into a Zarr v3 store (or one shard of it).
    Sweep(sweep::Args),
    /// Export one group of a store as NetCDF classic (MATLAB) or .npy files.
    Export(export::Args),
    /// Reduce a finished sweep to yaw-authority and lift-to-drag landscapes.
    Reduce(reduce::Args),
    /// Draw heatmaps of a sweep or its reductions (PNG and SVG).
    Plot(plot::Args),
    /// Regenerate the paper's figures from the model.
    Reproduce(reproduce::Args),
    /// Run a sweep on a Slurm cluster: an array job of shards, then a finalising job.
    Slurm(slurm::Args),
    /// Explore a finished sweep in the browser: heatmaps, hover, click to simulate.
    Explore(explore::Args),
}

/// Bad input that is not a single parameter (a file, a flag combination…).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct InputError(pub String);

pub fn input_error(msg: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(InputError(msg.into()))
}

/// Parse the command line and run it.
pub fn run() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Simulate(a) => simulate::run(a),
        Command::QuasiSteady(a) => quasi::run(a),
        Command::Devices(a) => devices::run(a),
        Command::Validate(a) => validate::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Export(a) => export::run(a),
        Command::Reduce(a) => reduce::run(a),
        Command::Plot(a) => plot::run(a),
        Command::Reproduce(a) => reproduce::run(a),
        Command::Slurm(a) => slurm::run(a),
        Command::Explore(a) => explore::run(a),
    }
}

/// Print a backend note (`auto`'s choice) on stderr.
pub fn note(message: &str) {
    eprintln!("flapscape: {message}");
}

/// The message printed for an error: its chain of causes joined by ": ",
/// each cause left out when the text so far already says it (errors whose
/// `Display` includes their source, e.g. "{path}: {source}", would
/// otherwise repeat it), so a path or an OS error appears once.
pub fn error_message(e: &anyhow::Error) -> String {
    let mut msg = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if msg.is_empty() {
            msg = text;
        } else if !msg.contains(&text) {
            msg.push_str(": ");
            msg.push_str(&text);
        }
    }
    msg
}

/// Exit status for an error: 2 for bad input, 1 otherwise.
pub fn exit_code(e: &anyhow::Error) -> i32 {
    let user = e.chain().any(|c| {
        c.is::<InputError>()
            || c.is::<crate::params::ParamError>()
            || c.downcast_ref::<crate::backend::EngineError>()
                .is_some_and(|e| e.is_input())
    });
    if user {
        2
    } else {
        1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("{path}: {source}")]
    struct AtPath {
        path: String,
        source: std::io::Error,
    }

    #[test]
    fn a_cause_already_in_the_message_is_not_repeated() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file");
        let e = anyhow::Error::new(AtPath {
            path: "/x/chunks".into(),
            source: io,
        })
        .context("writing the sweep");
        assert_eq!(
            error_message(&e),
            "writing the sweep: /x/chunks: No such file"
        );
        let e = anyhow::anyhow!("inner").context("outer");
        assert_eq!(error_message(&e), "outer: inner");
    }
}
