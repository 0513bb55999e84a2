//! A finished sweep directory as the explorer's list of [`Group`]s, read
//! through the results store (`store::read`): the explorer never knows the
//! storage format.

use std::path::Path;

use super::data::Group;
use super::error::ExploreError;

/// Every finished group of the store in `dir`: the sweep `""`, `rigid` when it
/// has rigid twins, `reduced` and `reduced/operating_point` once reduced.
pub fn load_dir(dir: &Path) -> Result<Vec<Group>, ExploreError> {
    let mut names = crate::store::groups(dir)?;
    // The sweep, its rigid twins, then the reductions (as the page lists them).
    names.sort_by_key(|n| (!n.is_empty(), n != "rigid", n.clone()));
    let mut groups = Vec::new();
    for name in names {
        // `.flapscape/` bookkeeping is hidden by `groups`; an unfinished
        // group other than the sweep itself is skipped, the sweep is
        // required, and a damaged group (checksums) is an error.
        match crate::store::read(dir, &name) {
            Ok(data) => groups.push(Group { name, data }),
            Err(crate::store::StoreError::Unfinished { .. }) if !name.is_empty() => {}
            Err(e) => return Err(e.into()),
        }
    }
    Ok(groups)
}
