//! `reproduce`'s robustness part alone (issue 23: does the anomalous yaw
//! survive docs/model-options.md's options?), at full size, on the backend
//! `reproduce` picks by default, into `results/paper/` or the directory
//! given; prints the files written and the cost.
//!
//! ```text
//! cargo run --release --example robustness [-- OUT_DIR]
//! ```

use std::path::PathBuf;

use flapscape::engine::BackendChoice;
use flapscape::reference::Precision;
use flapscape::reproduce::{numerics, robustness::robustness};

fn main() -> anyhow::Result<()> {
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "results/paper".into()),
    );
    std::fs::create_dir_all(&out)?;
    let mut backend =
        flapscape::sweep::backend_for(BackendChoice::Auto, Precision::F64, &mut |m| {
            eprintln!("{m}")
        })?;
    let mut written = Vec::new();
    let s = robustness(
        &out,
        false,
        &numerics(false),
        backend.as_mut(),
        &mut written,
    )?;
    for f in &written {
        println!("{}", f.display());
    }
    eprintln!(
        "robustness: {} simulations on {}, {:.1} s",
        s["simulations"],
        s["backend"],
        s["wall_s"].as_f64().unwrap_or(f64::NAN)
    );
    Ok(())
}
