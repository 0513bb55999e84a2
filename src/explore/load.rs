//! A finished sweep directory as the explorer's list of [`Group`]s: one
//! [`crate::store::read`] per group of the store (the sweep `""`, `rigid`,
//! `reduced`, …); only the store knows the format.

use std::path::Path;

use super::data::Group;
use super::error::ExploreError;
use crate::store;

/// Every finished group of the store in `dir`: the sweep `""`, `rigid` when
/// it has rigid twins, `reduced` once it was reduced, and any other group
/// written with [`store::write_group`].
pub fn load_dir(dir: &Path) -> Result<Vec<Group>, ExploreError> {
    let mut groups = Vec::new();
    let mut names = store::groups(dir)?;
    // The sweep, its rigid twins, its reduction, then the rest.
    names.sort_by_key(|n| match n.as_str() {
        "" => (0, String::new()),
        "rigid" => (1, String::new()),
        "reduced" => (2, String::new()),
        other => (3, other.to_string()),
    });
    for name in names {
        // The bookkeeping group and bare parent groups hold no dataset.
        let node = format!("/{name}");
        let has_status =
            store::read_meta(dir, &format!("{}/status", node.trim_end_matches('/')))?.is_some();
        if !has_status {
            continue;
        }
        groups.push(Group {
            data: store::read(dir, &name)?,
            name,
        });
    }
    Ok(groups)
}
