//! Where the bench finds what the setup installed and what the repository ships: one rule for
//! each, used by every command.

use std::path::PathBuf;

pub use hri_perception::cache_dir;

/// The MakeHuman data `scripts/setup` extracted: `$HRI_BENCH_ASSETS`, else
/// `<cache>/assets/mpfb2`.
#[must_use]
pub fn asset_dir() -> PathBuf {
    hri_sim::human::assets::default_asset_dir(&cache_dir())
}

/// The repository's scenario folder: `./scenarios` when run from the repository root, else the
/// one next to the sources this binary was built from.
#[must_use]
pub fn scenarios_dir() -> PathBuf {
    let local = PathBuf::from("scenarios");
    if local.is_dir() {
        return local;
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios")
}

/// The shipped regression suites (`scenarios/suites`).
#[must_use]
pub fn suites_dir() -> PathBuf {
    scenarios_dir().join("suites")
}

/// A file of the repository (scripts, peers), next to the sources this binary was built from.
#[must_use]
pub fn repository_file(relative: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(relative)
}
