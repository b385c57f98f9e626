//! Recording every person's per-frame probability trace once per model: from full-perception
//! runs of the suite, or from the oracle (truth + noise through the intent node's own logic,
//! [`IntentTask`]), cached in the output folder under a key of what produced them.

use std::collections::BTreeMap;
use std::path::Path;

use hri_intent::DetectorConfig;
use hri_scenarios::Case;
use indicatif::ProgressBar;
use serde::{Deserialize, Serialize};

use super::PersonTrace;
use crate::error::{Error, Result};
use crate::models::dataset::oracle_samples;
use crate::running::nodes::IntentTask;
use crate::running::suite::{SuiteOptions, run_suite};
use crate::wire::digest::Digest;

/// Where the traces come from.
#[derive(Debug, Clone)]
pub enum TraceSource {
    /// Full runs: rendering, perception, intent and arm over the bus (the model and settings
    /// are the options').
    Suite(Box<SuiteOptions>),
    /// The oracle: the sim's truth keypoints with this noise (fraction of the box height),
    /// through the intent node's logic with the given model.
    Oracle {
        /// The intent model.
        model: std::path::PathBuf,
        /// Keypoint noise.
        noise: f64,
    },
}

impl TraceSource {
    fn model(&self) -> &Path {
        match self {
            Self::Suite(options) => &options.model,
            Self::Oracle { model, .. } => model,
        }
    }

    fn describe(&self) -> String {
        match self {
            Self::Suite(options) => format!(
                "suite mode={} latency={} detector={:?}",
                options.mode.as_str(),
                options.latency_frames,
                options.detector
            ),
            Self::Oracle { noise, .. } => format!("oracle noise={noise}"),
        }
    }
}

#[derive(Debug, Serialize, Deserialize)]
struct TraceCache {
    key: String,
    traces: Vec<PersonTrace>,
}

/// Every person's trace over `cases`, reusing `cache` when it was written for the same cases,
/// model and source; the flag says whether it did.
pub fn person_traces(
    cases: &[Case],
    source: &TraceSource,
    cache: Option<&Path>,
    progress: &ProgressBar,
) -> Result<(Vec<PersonTrace>, bool)> {
    let model = source.model();
    let mut digest = Digest::new();
    let cases_json =
        serde_json::to_vec(cases).map_err(|e| Error::invalid("cases", e.to_string()))?;
    digest.update_bytes(&cases_json);
    let key = format!(
        "{} model={} cases={:016x}",
        source.describe(),
        std::fs::canonicalize(model)
            .unwrap_or_else(|_| model.to_path_buf())
            .display(),
        digest.value()
    );
    if let Some(cache) = cache
        && let Ok(bytes) = std::fs::read(cache)
        && let Ok(cached) = serde_json::from_slice::<TraceCache>(&bytes)
        && cached.key == key
    {
        return Ok((cached.traces, true));
    }
    let traces = match source {
        TraceSource::Suite(options) => suite_traces(cases, options, progress)?,
        TraceSource::Oracle { model, noise } => oracle_traces(cases, model, *noise, progress)?,
    };
    if let Some(cache) = cache {
        let bytes = serde_json::to_vec(&TraceCache {
            key,
            traces: traces.clone(),
        })
        .map_err(|e| Error::invalid("traces", e.to_string()))?;
        crate::error::write(cache, bytes)?;
    }
    Ok((traces, false))
}

fn suite_traces(
    cases: &[Case],
    options: &SuiteOptions,
    progress: &ProgressBar,
) -> Result<Vec<PersonTrace>> {
    let run = run_suite("tune", cases, options, progress)?;
    let mut traces = Vec::new();
    for (scenario, case) in run.report.scenarios.iter().zip(cases) {
        for (person, frames) in scenario.people.iter().zip(&scenario.traces) {
            traces.push(PersonTrace {
                scenario: scenario.name.clone(),
                person: person.id,
                intends: person.intends,
                onset_frame: frames.labels.iter().position(|&l| l == 1),
                frame_period: 1.0 / case.camera.rate,
                labels: frames.labels.clone(),
                probabilities: frames.probabilities.clone(),
            });
        }
    }
    Ok(traces)
}

fn oracle_traces(
    cases: &[Case],
    model: &Path,
    noise: f64,
    progress: &ProgressBar,
) -> Result<Vec<PersonTrace>> {
    // The node's logic, one track per person; the detector's settings do not matter here,
    // only the probabilities.
    let mut task = IntentTask::load(model, DetectorConfig::default())?;
    // Per case, per person: labels and probabilities.
    type Person = (Vec<u8>, Vec<Option<f64>>);
    let mut per_case: Vec<BTreeMap<u32, Person>> = vec![BTreeMap::new(); cases.len()];
    let mut current = usize::MAX;
    oracle_samples(cases, noise, progress, |sample| {
        if sample.case != current {
            task.reset();
            current = sample.case;
        }
        let probability = match (sample.features, sample.bbox) {
            (Some(features), Some(bbox)) => {
                task.update_track(sample.person, &features, bbox.map(|v| v as f32))?
                    .probability
            }
            _ => None,
        };
        let entry = per_case[sample.case].entry(sample.person).or_default();
        entry.0.push(sample.label);
        entry.1.push(probability);
        Ok(())
    })?;
    let mut traces = Vec::new();
    for (case, people) in cases.iter().zip(per_case) {
        for (id, (labels, probabilities)) in people {
            let intends = case
                .people
                .iter()
                .any(|p| p.id == id && p.intent_from.is_some());
            traces.push(PersonTrace {
                scenario: case.name.clone(),
                person: id,
                intends,
                onset_frame: labels.iter().position(|&l| l == 1),
                frame_period: 1.0 / case.camera.rate,
                labels,
                probabilities,
            });
        }
    }
    Ok(traces)
}
