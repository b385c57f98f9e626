//! The sweep checked against `replay`: for some settings, the recorded trace replayed with
//! that detector (perception and intent rerun on its frames), and every case's verdict,
//! reasons, latencies and decisions compared with what the sweep scored for it.

use std::path::Path;

use hri_intent::DetectorConfig;
use indicatif::ProgressBar;
use serde::Serialize;

use super::{CaseStream, CaseVerdict};
use crate::error::Result;
use crate::running::quantized::PerceptionSettings;
use crate::running::replay::replay;

/// Where the sweep and a replay disagree.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mismatch {
    /// The setting.
    pub setting: DetectorConfig,
    /// The case.
    pub case: String,
    /// What differs, with both sides.
    pub what: String,
}

/// Replays `trace` with `model` under each of `settings` and compares every case with the
/// sweep's score of `streams` (read from that trace) under the same setting; the mismatches,
/// none when the sweep predicts what `replay` gives.
pub fn verify_replay(
    trace: &Path,
    model: &Path,
    perception: &PerceptionSettings,
    streams: &[CaseStream],
    settings: &[DetectorConfig],
    progress: &ProgressBar,
) -> Result<Vec<Mismatch>> {
    let mut mismatches = Vec::new();
    for &setting in settings {
        progress.set_message(format!(
            "replay τ = {}, k_run = {}",
            setting.tau, setting.k_run
        ));
        let (report, _) = replay(trace, model, setting, perception, None, progress)?;
        let mismatch = |case: &str, what: String| Mismatch {
            setting,
            case: case.to_owned(),
            what,
        };
        if report.scenarios.len() != streams.len() {
            mismatches.push(mismatch(
                "",
                format!(
                    "replay scored {} cases, the sweep {}",
                    report.scenarios.len(),
                    streams.len()
                ),
            ));
            continue;
        }
        for (replayed, stream) in report.scenarios.iter().zip(streams) {
            let swept = stream.score(setting)?;
            let (a, b) = (CaseVerdict::of(&swept), CaseVerdict::of(replayed));
            if a != b {
                mismatches.push(mismatch(
                    &replayed.name,
                    format!("sweep {a:?}, replay {b:?}"),
                ));
            } else if swept.decisions != replayed.decisions {
                mismatches.push(mismatch(
                    &replayed.name,
                    format!(
                        "decisions: sweep {:?}, replay {:?}",
                        swept.decisions, replayed.decisions
                    ),
                ));
            }
        }
    }
    Ok(mismatches)
}

/// A few settings worth replaying from a sweep: the recommendation, the grid's corners and its
/// middle, at most `count`, each once.
#[must_use]
pub fn settings_to_verify(
    grid: &[DetectorConfig],
    recommended: Option<DetectorConfig>,
    count: usize,
) -> Vec<DetectorConfig> {
    let mut chosen: Vec<DetectorConfig> = Vec::new();
    let candidates = recommended
        .into_iter()
        .chain(grid.first().copied())
        .chain(grid.last().copied())
        .chain(grid.get(grid.len() / 2).copied())
        .chain(grid.get(grid.len() / 4).copied())
        .chain(grid.get(3 * grid.len() / 4).copied());
    for setting in candidates {
        if chosen.len() < count && !chosen.contains(&setting) {
            chosen.push(setting);
        }
    }
    chosen
}
