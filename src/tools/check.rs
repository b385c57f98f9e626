//! `hri-bench check TARGET`: whether a suite's scripts can judge a detector, without running
//! one through perception. Each case is loaded and bound
//! ([`crate::running::binding::binding_problems`]: every person in
//! view long enough for a decision, every approach's late bounds no later than the person's
//! arrival), then the constant reference detectors (always-on, never-on) are scored on its
//! oracle streams by `run`'s scorer: a script that a constant detector passes has a criterion
//! that cannot tell a detector from it.

use std::collections::BTreeMap;
use std::path::Path;

use hri_intent::DetectorConfig;
use hri_scenarios::Case;
use hri_sim::human::HumanAssets;
use indicatif::ProgressBar;
use serde::Serialize;

use crate::error::Result;
use crate::models::dataset::DEFAULT_ORACLE_NOISE;
use crate::running::binding::{Strictness, binding_problems};
use crate::running::fixtures::write_detectors;
use crate::tools::tune::{TraceSource, case_streams};

/// What `check` found in one scenario file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScriptCheck {
    /// The file.
    pub file: String,
    /// Its cases checked.
    pub cases: usize,
    /// Whether anyone in it intends.
    pub has_intent: bool,
    /// Why a case cannot judge a detector (an error).
    pub problems: Vec<String>,
    /// Cases the always-on detector passes (oracle streams).
    pub always_on_passes: usize,
    /// Cases the never-on detector passes.
    pub never_on_passes: usize,
    /// What a reader should look at (a constant detector passes).
    pub warnings: Vec<String>,
}

/// Checks every case of `cases`, per file: binding, then the constant detectors on oracle
/// streams (their ONNX files written into `scratch`).
pub fn check_cases(
    cases: &[Case],
    scratch: &Path,
    progress: &ProgressBar,
) -> Result<Vec<ScriptCheck>> {
    let assets = HumanAssets::load(&crate::paths::asset_dir())?;
    let detectors = write_detectors(scratch)?;
    let constant = |name: &str| {
        detectors
            .iter()
            .find(|p| p.file_stem().is_some_and(|s| s == name))
            .cloned()
            .unwrap_or_default()
    };
    let mut by_file: BTreeMap<String, ScriptCheck> = BTreeMap::new();
    for case in cases {
        let file = case.source.display().to_string();
        let entry = by_file.entry(file.clone()).or_insert_with(|| ScriptCheck {
            file,
            cases: 0,
            has_intent: false,
            problems: Vec::new(),
            always_on_passes: 0,
            never_on_passes: 0,
            warnings: Vec::new(),
        });
        entry.cases += 1;
        entry.has_intent |= case.people.iter().any(|p| p.intent_from.is_some());
        entry.problems.extend(binding_problems(
            case,
            &assets,
            DetectorConfig::default(),
            Strictness::Suite,
        )?);
    }
    for (name, always) in [("always-on", true), ("never-on", false)] {
        progress.set_message(name);
        let source = TraceSource::Oracle {
            model: constant(name),
            noise: DEFAULT_ORACLE_NOISE,
            arm: None,
        };
        let (streams, _) = case_streams(cases, &source, None, progress)?;
        for stream in &streams {
            let passed = stream.score(DetectorConfig::default())?.passed;
            if let Some(entry) = by_file.get_mut(&stream.case.source.display().to_string()) {
                let count = if always {
                    &mut entry.always_on_passes
                } else {
                    &mut entry.never_on_passes
                };
                *count += usize::from(passed);
            }
        }
    }
    for check in by_file.values_mut() {
        check.warnings = constant_warnings(check);
    }
    Ok(by_file.into_values().collect())
}

/// The warnings a script's constant-detector results call for: always-on passing anything,
/// never-on passing a script where someone intends.
fn constant_warnings(check: &ScriptCheck) -> Vec<String> {
    let mut warnings = Vec::new();
    if check.always_on_passes > 0 {
        warnings.push(format!(
            "an always-on detector passes {} of its {} cases (oracle traces): nothing in it fires early enough to be caught; give the person time in view before their onset, or tighten the onset window's early bound",
            check.always_on_passes, check.cases
        ));
    }
    if check.has_intent && check.never_on_passes > 0 {
        warnings.push(format!(
            "a detector that never fires passes {} of its {} cases (oracle traces): a miss is not failing it; check its criteria and that the intending person's onset comes within the case",
            check.never_on_passes, check.cases
        ));
    }
    warnings
}
