//! `flapscape explore DIR`: the landscape explorer in the browser.

use std::io::Write;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::PathBuf;

use anyhow::Context;

use super::input_error;
use crate::explore::{load::load_dir, page::static_page, server, ExploreError, Explorer};

/// Values (cells × fields, all groups) a static page may inline: ≈ 160 MB.
const MAX_STATIC_VALUES: usize = 16_000_000;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A finished sweep directory (reduced or not). Its sweep, rigid twins
    /// and reductions are read once at start; nothing else is served.
    pub dir: PathBuf,
    /// TCP port to listen on; 0 picks a free one (the URL is printed).
    #[arg(long, value_name = "PORT", default_value_t = 0)]
    pub port: u16,
    /// Address to listen on. The default serves this machine only; any
    /// other address lets the network run simulations on it.
    #[arg(long, value_name = "ADDR", default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
    pub bind: IpAddr,
    /// Write a self-contained static page (data inlined; hover works,
    /// clicking cannot simulate) to this file instead of serving.
    #[arg(long, value_name = "FILE.html")]
    pub html: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if let Some(path) = &args.html {
        crate::fsutil::check_output("--html", path, &[args.dir.as_path()])
            .map_err(|e| input_error(e.to_string()))?;
    }
    let groups = load_dir(&args.dir).map_err(|e| match e {
        ExploreError::Store(s) => super::export::store_error(s),
        other => input_error(other.to_string()),
    })?;
    let title = args.dir.file_name().map_or_else(
        || args.dir.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let explorer = Explorer::new(&title, groups).map_err(|e| input_error(e.to_string()))?;
    if let Some(path) = &args.html {
        let values: usize = explorer
            .groups
            .iter()
            .map(|g| g.data.len() * (g.data.vars.len() + 1))
            .sum();
        if values > MAX_STATIC_VALUES {
            return Err(input_error(format!(
                "--html: {} has {values} values, too many for one page (at most {MAX_STATIC_VALUES}, about 10 bytes each); serve it with flapscape explore {} instead",
                args.dir.display(),
                args.dir.display()
            )));
        }
        let page = static_page(&explorer);
        crate::fsutil::write_atomic(path, page.as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))?;
        println!(
            "flapscape explore: wrote {} ({} kB, static: no simulation)",
            path.display(),
            page.len() / 1000
        );
        return Ok(());
    }
    if !args.bind.is_loopback() {
        super::note(&format!(
            "listening on {}: every machine that can reach it can run simulations here",
            args.bind
        ));
    }
    let running = server::start(
        explorer,
        SocketAddr::new(args.bind, args.port),
        server::Options::default(),
    )?;
    let mut out = std::io::stdout();
    writeln!(
        out,
        "flapscape explore: serving {} at {} (Ctrl-C to stop)",
        args.dir.display(),
        running.url()
    )?;
    out.flush()?;
    running.wait()?;
    Ok(())
}
