//! Whether a case can judge a detector, checked on every case a scoring command runs (`run`,
//! `test`, `demo`, `tune`) and by `hri-bench check`: a case a detector cannot fail, or cannot
//! pass, measures nothing, so it is refused before anything runs, naming its file.

use hri_intent::DetectorConfig;
use hri_scenarios::{Case, Criteria, Deadline};
use hri_sim::World;
use hri_sim::human::HumanAssets;

use crate::error::{Error, Result};

/// How much a binding check asks of a case.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strictness {
    /// What every scored case must meet: a detector can pass and fail it.
    Run,
    /// What a shipped regression script meets besides (`check`, the suites' test): every
    /// intending person also arrives within the case, so the late bound is the arrival's.
    Suite,
}

/// Why `case` cannot judge every detector, for the decision rule `detector`: a person in view
/// for fewer frames than a decision needs (a full window and a k_run run; for a person without
/// intent under [`Strictness::Run`], only when nobody in the case can be judged), an onset that
/// never comes, an intending person who never arrives ([`Strictness::Suite`] only), a late
/// bound after the arrival, or an arm deadline past it (beyond the response's stated slack) or
/// past the case's end (under [`Strictness::Run`], the first two only for bounds the script
/// writes). Runs the case's world without rendering.
pub fn binding_problems(
    case: &Case,
    assets: &HumanAssets,
    detector: DetectorConfig,
    strictness: Strictness,
) -> Result<Vec<String>> {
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
    let needed = detector.window.saturating_sub(1) + detector.k_run;
    let end = case.duration;
    let mut problems = Vec::new();
    // A person without intent seen too briefly to decide on cannot fail a case, which is only
    // wrong for a case nobody else can fail either (or for a shipped script, which must not
    // hold such people).
    let someone_judged = case
        .people
        .iter()
        .any(|p| in_view[p.id as usize] >= needed || p.intent_from.is_some());
    for person in &case.people {
        let i = person.id as usize;
        let flagged =
            person.intent_from.is_some() || strictness == Strictness::Suite || !someone_judged;
        if in_view[i] < needed && flagged {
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
            if strictness == Strictness::Suite {
                problems.push(format!("{}: person {} never arrives", case.name, person.id));
            }
            continue;
        };
        let criteria = &case.criteria;
        // Under `Run`, the bounds a script writes itself; the defaults (a late bound 2 s after
        // the onset, a response within 2.5 s) are a first script's convenience and may reach
        // past a quick arrival.
        let defaults = Criteria::default();
        let judged = |written: bool| strictness == Strictness::Suite || written;
        let late = criteria.onset_window.1.resolve(onset, Some(arrived), end);
        if late > arrived + 1e-9 && judged(criteria.onset_window != defaults.onset_window) {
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
        let response_written = criteria.response_within != defaults.response_within;
        if (response > arrived + slack + 1e-9 && judged(response_written)) || response > end {
            problems.push(format!(
                "{}: the arm may respond until {response:.2} s (arrival {arrived:.2} s, end {end} s)",
                case.name
            ));
        }
    }
    Ok(problems)
}

/// Refuses `cases` when one cannot judge a detector under `detector`: the error names each
/// case's file and problem, and how to see more (`hri-bench check FILE`).
pub fn refuse_unbound(
    cases: &[Case],
    assets: &HumanAssets,
    detector: DetectorConfig,
) -> Result<()> {
    let mut problems = Vec::new();
    for case in cases {
        for problem in binding_problems(case, assets, detector, Strictness::Run)? {
            problems.push(format!("{}: {problem}", case.source.display()));
        }
    }
    if problems.is_empty() {
        return Ok(());
    }
    let shown = problems.len().min(10);
    Err(Error::invalid(
        "scenario criteria",
        format!(
            "{} problem(s) make these cases unable to judge a detector (it could never fail, or never pass, them):\n  {}{}\n`hri-bench check FILE` explains each script; fix the criteria or the people's timing",
            problems.len(),
            problems[..shown].join("\n  "),
            if problems.len() > shown {
                format!("\n  … and {} more", problems.len() - shown)
            } else {
                String::new()
            }
        ),
    ))
}
