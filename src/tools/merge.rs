//! `hri-bench merge DIR... --out DIR`: the reports of a case list's shards (`--shard K/N`) put
//! back together. Every figure is recomputed from the per-case data (`Report::new` over the
//! cases in the full list's order), so a merged lockstep run equals the unsharded run.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::reporting::report::Report;
use crate::running::cases::Shard;

/// The merged report of `shards` (each a report folder or file and its report), and the
/// per-case trace files to copy: (from, to relative to the merged folder).
pub fn merge_reports(shards: Vec<(PathBuf, Report)>) -> Result<(Report, Vec<(PathBuf, String)>)> {
    let mut parsed: Vec<(Shard, PathBuf, Report)> = Vec::with_capacity(shards.len());
    for (path, report) in shards {
        let Some(text) = report.shard.as_deref() else {
            return Err(Error::bad_file(
                &path,
                "not a shard's report (it has no `shard`): run it with --shard K/N",
            ));
        };
        if !report.not_run.is_empty() {
            return Err(Error::bad_file(
                &path,
                format!(
                    "shard {text} stopped before {} of its cases ({}): run it again",
                    report.not_run.len(),
                    report.not_run.join(", ")
                ),
            ));
        }
        let shard = Shard::parse(text).map_err(|e| Error::bad_file(&path, e.to_string()))?;
        parsed.push((shard, path, report));
    }
    let Some((first_shard, first_path, first)) = parsed.first() else {
        return Err(Error::invalid("merge", "no report to merge"));
    };
    let count = first_shard.count;
    let settings = first.settings();
    for (shard, path, report) in &parsed {
        if shard.count != count {
            return Err(Error::bad_file(
                path,
                format!(
                    "shard {shard} of {} shards, but {} is of {count}",
                    shard.count,
                    first_path.display()
                ),
            ));
        }
        if report.settings() != settings {
            return Err(Error::bad_file(
                path,
                format!(
                    "its settings differ from {}'s (suite, mode, rule, latency, model and perception must match): {:?} vs {:?}",
                    first_path.display(),
                    report.settings(),
                    settings
                ),
            ));
        }
    }
    for index in 1..=count {
        let found = parsed.iter().filter(|(s, _, _)| s.index == index).count();
        if found != 1 {
            return Err(Error::invalid(
                "merge",
                format!(
                    "shard {index}/{count} given {found} times: give each of the {count} shards once"
                ),
            ));
        }
    }
    let total: usize = parsed.iter().map(|(_, _, r)| r.scenarios.len()).sum();
    let mut slots = vec![None; total];
    let mut traces = Vec::new();
    for (shard, path, report) in parsed {
        let folder = if path.is_dir() {
            path.clone()
        } else {
            path.parent().map_or_else(PathBuf::new, Path::to_path_buf)
        };
        for (position, scenario) in report.scenarios.into_iter().enumerate() {
            let full = shard.position_in_full(position);
            let Some(slot) = slots.get_mut(full) else {
                return Err(Error::bad_file(
                    &path,
                    format!("shard {shard} holds more cases than its place in {total} allows"),
                ));
            };
            if let Some(trace) = &scenario.trace {
                let from = folder.join(trace);
                if from.is_file() {
                    traces.push((from, trace.clone()));
                }
            }
            *slot = Some(scenario);
        }
    }
    let scenarios: Option<Vec<_>> = slots.into_iter().collect();
    let Some(scenarios) = scenarios else {
        return Err(Error::invalid(
            "merge",
            "the shards' case counts do not interleave into one list (shards of different selections?)",
        ));
    };
    Ok((Report::new(settings, scenarios), traces))
}
