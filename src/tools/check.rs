//! `hri-bench check TARGET`: whether a suite's scripts can judge a detector, without running
//! one through perception. Each case is loaded and bound ([`binding_problems`]: every person in
//! view long enough for a decision, every approach's late bounds no later than the person's
//! arrival), then the constant reference detectors (always-on, never-on) are scored on its
//! oracle streams by `run`'s scorer: a script that a constant detector passes has a criterion
//! that cannot tell a detector from it.

use std::collections::BTreeMap;
use std::path::Path;

use hri_intent::DetectorConfig;
use hri_intent::features::{K_RUN, WINDOW};
use hri_scenarios::{Case, Deadline};
use hri_sim::World;
use hri_sim::human::HumanAssets;
use indicatif::ProgressBar;
use serde::Serialize;

use crate::error::Result;
use crate::models::dataset::DEFAULT_ORACLE_NOISE;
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

/// Why `case` cannot judge every detector: a person in view for fewer frames than a decision
/// needs (a full window and a k_run run), an onset that never comes, an intending person who
/// never arrives, a late bound after the arrival, or an arm deadline past it (beyond the
/// response's stated slack) or past the case's end. Runs the case's world without rendering.
pub fn binding_problems(case: &Case, assets: &HumanAssets) -> Result<Vec<String>> {
    let mut world = World::new(case, assets, false)?;
    let people = case.people.len();
    let mut in_view = vec![0usize; people];
    let (mut onset, mut arrival) = (vec![None; people], vec![None; people]);
    for _ in 0..world.frame_count() {
        let observation = world.observe()?;
        for person in &observation.truth {
            let i = person.id as usize;
            if person.truth.bbox.is_some() {
                in_view[i] += 1;
            }
            onset[i] = onset[i].or(person.onset);
            arrival[i] = arrival[i].or(person.arrival);
        }
        world.advance_frame();
    }
    // Frames in view a decision needs: the warm-up, then k_run frames at or above τ.
    let needed = WINDOW - 1 + K_RUN;
    let end = case.duration;
    let mut problems = Vec::new();
    for person in &case.people {
        let i = person.id as usize;
        if in_view[i] < needed {
            problems.push(format!(
                "{} person {}: in view for {} frames, fewer than the {needed} a decision needs",
                case.name, person.id, in_view[i]
            ));
        }
        if person.intent_from.is_none() {
            continue;
        }
        let Some(onset) = onset[i] else {
            problems.push(format!(
                "{}: person {}'s onset never comes",
                case.name, person.id
            ));
            continue;
        };
        let Some(arrived) = arrival[i] else {
            problems.push(format!("{}: person {} never arrives", case.name, person.id));
            continue;
        };
        let criteria = &case.criteria;
        let late = criteria.onset_window.1.resolve(onset, Some(arrived), end);
        if late > arrived + 1e-9 {
            problems.push(format!(
                "{}: person {} may be decided until {late:.2} s, after arriving at {arrived:.2} s",
                case.name, person.id
            ));
        }
        let response = criteria.response_within.resolve(onset, Some(arrived), end);
        let slack = match criteria.response_within {
            Deadline::Arrival(offset) => offset.max(0.0),
            Deadline::Seconds(_) => 1.0,
        };
        if response > arrived + slack + 1e-9 || response > end {
            problems.push(format!(
                "{}: the arm may respond until {response:.2} s (arrival {arrived:.2} s, end {end} s)",
                case.name
            ));
        }
    }
    Ok(problems)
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
        entry.problems.extend(binding_problems(case, &assets)?);
    }
    for (name, always) in [("always-on", true), ("never-on", false)] {
        progress.set_message(name);
        let source = TraceSource::Oracle {
            model: constant(name),
            noise: DEFAULT_ORACLE_NOISE,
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
