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
        if let Some(faults) = &scenario.faults {
            crate::running::faults::FaultSpec::parse(faults).map_err(|e| {
                Error::bad_file(scenario.path(), format!("faults = \"{faults}\": {e}"))
            })?;
        }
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

/// Which of a target's cases to run, as a test runner selects tests: by name (`--case
/// NAME#K`, or `TARGET::NAME#K`), by a substring of the name (`-k`), or all.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CaseFilter {
    /// Exact case names (`library-direct-approach#17`); each must exist.
    pub names: Vec<String>,
    /// A substring every selected name contains.
    pub pattern: Option<String>,
}

impl CaseFilter {
    /// Whether it selects by name: then every variant of each file must be loaded, not only
    /// the first few, so that `NAME#17` can be found.
    #[must_use]
    pub fn by_name(&self) -> bool {
        !self.names.is_empty()
    }
}

/// Splits `TARGET::NAME#K` into the target and the case name; a plain target has none.
#[must_use]
pub fn split_target(target: &Path) -> (PathBuf, Option<String>) {
    let text = target.to_string_lossy();
    match text.rsplit_once("::") {
        Some((path, name)) if !name.is_empty() => (PathBuf::from(path), Some(name.to_owned())),
        _ => (target.to_path_buf(), None),
    }
}

/// The cases `filter` selects, in their order; an error names a case that does not exist (with
/// the names nearby, so a typo is seen) or a filter that selects nothing.
pub fn select_cases(cases: Vec<Case>, filter: &CaseFilter, target: &Path) -> Result<Vec<Case>> {
    for name in &filter.names {
        if !cases.iter().any(|c| &c.name == name) {
            let script = name.split('#').next().unwrap_or(name);
            let mut nearby: Vec<&str> = cases
                .iter()
                .map(|c| c.name.as_str())
                .filter(|n| n.starts_with(script))
                .take(3)
                .collect();
            if nearby.is_empty() {
                nearby = cases.iter().map(|c| c.name.as_str()).take(3).collect();
            }
            return Err(Error::bad_file(
                target,
                format!(
                    "no case named {name:?} here: case names are SCRIPT#VARIANT, e.g. {} (`--list` prints them all)",
                    nearby.join(", ")
                ),
            ));
        }
    }
    let selected: Vec<Case> = cases
        .into_iter()
        .filter(|c| filter.names.is_empty() || filter.names.contains(&c.name))
        .filter(|c| {
            filter
                .pattern
                .as_ref()
                .is_none_or(|p| c.name.contains(p.as_str()))
        })
        .collect();
    if selected.is_empty() {
        return Err(Error::bad_file(
            target,
            format!(
                "-k {:?} selects no case (it matches a substring of names such as library-direct-approach#0; `--list` prints them)",
                filter.pattern.as_deref().unwrap_or_default()
            ),
        ));
    }
    Ok(selected)
}

/// Frames in all of `cases`.
#[must_use]
pub fn total_frames(cases: &[Case]) -> u64 {
    cases.iter().map(Case::frame_count).sum()
}

/// One of N deterministic parts of a case list (`--shard K/N`): the cases at positions
/// K − 1, K − 1 + N, K − 1 + 2N, … of the full selection, so that every shard gets every
/// script's variants about evenly and `merge` restores the full order by interleaving.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// This shard, from 1.
    pub index: usize,
    /// How many there are.
    pub count: usize,
}

impl Shard {
    /// Reads `K/N` (1 ≤ K ≤ N).
    pub fn parse(text: &str) -> Result<Self> {
        let bad = || {
            Error::invalid(
                format!("--shard {text}"),
                "expected K/N with 1 ≤ K ≤ N, e.g. 2/3",
            )
        };
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            k.trim().parse::<usize>().map_err(|_| bad())?,
            n.trim().parse::<usize>().map_err(|_| bad())?,
        );
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }

    /// This shard's cases of the full list, in order.
    pub fn select(self, cases: Vec<Case>) -> Result<Vec<Case>> {
        let total = cases.len();
        let mine: Vec<Case> = cases
            .into_iter()
            .skip(self.index - 1)
            .step_by(self.count)
            .collect();
        if mine.is_empty() {
            return Err(Error::invalid(
                format!("--shard {self}"),
                format!(
                    "no case for this shard: the selection holds {total}, fewer than {} shards",
                    self.count
                ),
            ));
        }
        Ok(mine)
    }

    /// Where the `position`-th case of this shard stands in the full list.
    #[must_use]
    pub fn position_in_full(self, position: usize) -> usize {
        position * self.count + self.index - 1
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn direct_approach() -> (PathBuf, Vec<Case>) {
        let file = crate::paths::suites_dir().join("library/direct-approach.toml");
        let cases = load_cases(&file, None, 0).unwrap();
        (file, cases)
    }

    #[test]
    fn a_case_is_selected_by_name_and_by_pattern() {
        let (file, cases) = direct_approach();
        let named = CaseFilter {
            names: vec!["library-direct-approach#17".to_owned()],
            pattern: None,
        };
        let one = select_cases(cases.clone(), &named, &file).unwrap();
        assert_eq!(one.len(), 1);
        assert_eq!(one[0].name, "library-direct-approach#17");
        let pattern = CaseFilter {
            names: Vec::new(),
            pattern: Some("#1".to_owned()),
        };
        let names: Vec<String> = select_cases(cases, &pattern, &file)
            .unwrap()
            .into_iter()
            .map(|c| c.name)
            .collect();
        assert!(
            names.len() > 1 && names.iter().all(|n| n.contains("#1")),
            "{names:?}"
        );
    }

    #[test]
    fn a_missing_case_or_an_empty_selection_is_an_error_that_names_it() {
        let (file, cases) = direct_approach();
        let missing = CaseFilter {
            names: vec!["library-direct-aproach#1".to_owned()],
            pattern: None,
        };
        let error = select_cases(cases.clone(), &missing, &file)
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("\"library-direct-aproach#1\"")
                && error.contains("library-direct-approach#0"),
            "{error}"
        );
        let nothing = CaseFilter {
            names: Vec::new(),
            pattern: Some("no such".to_owned()),
        };
        let error = select_cases(cases, &nothing, &file)
            .unwrap_err()
            .to_string();
        assert!(error.contains("selects no case"), "{error}");
    }

    #[test]
    fn shards_partition_the_cases_and_interleave_back() {
        let (_, cases) = direct_approach();
        let names: Vec<String> = cases.iter().map(|c| c.name.clone()).collect();
        let mut restored = vec![String::new(); names.len()];
        for index in 1..=3 {
            let shard = Shard::parse(&format!("{index}/3")).unwrap();
            for (position, case) in shard.select(cases.clone()).unwrap().iter().enumerate() {
                let full = shard.position_in_full(position);
                assert!(restored[full].is_empty(), "{full} twice");
                restored[full].clone_from(&case.name);
            }
        }
        assert_eq!(restored, names);
        for bad in ["0/3", "4/3", "3", "a/b", "1/0"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        let many = Shard::parse("5/99").unwrap();
        assert!(many.select(cases[..3].to_vec()).is_err());
    }

    #[test]
    fn a_target_splits_at_its_last_double_colon() {
        assert_eq!(
            split_target(Path::new(
                "scenarios/suites/library::library-direct-approach#17"
            )),
            (
                PathBuf::from("scenarios/suites/library"),
                Some("library-direct-approach#17".to_owned())
            )
        );
        assert_eq!(
            split_target(Path::new("a/b.toml")),
            (PathBuf::from("a/b.toml"), None)
        );
    }
}
