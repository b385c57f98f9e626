//! Scenario files as cases: the lowest layer of running anything, used by suites, the
//! default model's recipe and the int8 calibration alike.

use std::path::{Path, PathBuf};

use hri_scenarios::Case;

use crate::error::{Error, Result};

/// Every case under `target` (a file, a folder of files, or a folder of suite folders), the
/// first `variants` of each file (all when `None`), without the first `skip` of them.
pub fn load_cases(target: &Path, variants: Option<u32>, skip: u32) -> Result<Vec<Case>> {
    if variants == Some(0) {
        return Err(Error::invalid(
            "--variants 0",
            "expected at least 1 variant of each file",
        ));
    }
    let mut files = Vec::new();
    if target.is_dir() {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(target)
            .map_err(|e| Error::io(target, "cannot list", e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .collect();
        entries.sort();
        for entry in entries {
            if entry.is_dir() {
                files.extend(hri_scenarios::load_suite(&entry)?);
            } else if entry.extension().is_some_and(|x| x == "toml") {
                files.push(hri_scenarios::load(&entry)?);
            }
        }
        if files.is_empty() {
            return Err(Error::bad_file(
                target,
                "no scenario files (*.toml) here or one folder down",
            ));
        }
    } else {
        files.push(hri_scenarios::load(target)?);
    }
    let mut out = Vec::new();
    for scenario in &files {
        let mut expanded = scenario.expand();
        if let Some(n) = variants {
            expanded.truncate(n as usize);
        }
        out.extend(expanded.into_iter().skip(skip as usize));
    }
    if out.is_empty() {
        return Err(Error::bad_file(
            target,
            format!("no case left after skipping {skip} variant(s) of each file"),
        ));
    }
    Ok(out)
}

/// Frames in all of `cases`.
#[must_use]
pub fn total_frames(cases: &[Case]) -> u64 {
    cases.iter().map(Case::frame_count).sum()
}
