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

/// A path of the repository: under the working directory when it is there (run from the
/// repository root, as the scripts and cargo's test runner do), else next to the sources this
/// binary was built from. The working directory comes first because cargo reuses a build made
/// in another checkout that shares its target folder, and the path compiled in is that
/// checkout's, which may be gone or hold other files.
fn in_repository(relative: &str) -> PathBuf {
    let local = PathBuf::from(relative);
    if local.exists() {
        return local;
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(relative)
}

/// The repository's scenario folder (`scenarios`, found as [`repository_file`] finds files).
#[must_use]
pub fn scenarios_dir() -> PathBuf {
    in_repository("scenarios")
}

/// The scripts the bench's own models learn from (`scenarios/training`), never a regression
/// script: the default intent model's rows and the int8 calibration frames.
#[must_use]
pub fn training_scenarios() -> PathBuf {
    scenarios_dir().join("training")
}

/// The shipped regression suites (`scenarios/suites`).
#[must_use]
pub fn suites_dir() -> PathBuf {
    scenarios_dir().join("suites")
}

/// A file of the repository (scripts, peers): under the working directory when it is there,
/// else next to the sources this binary was built from.
#[must_use]
pub fn repository_file(relative: &str) -> PathBuf {
    in_repository(relative)
}
