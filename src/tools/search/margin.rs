//! How far a case was from failing: a signed margin per person and for the case, negative
//! exactly when the case failed.
//!
//! - An intending person decided inside their onset window: the time to the nearer bound, s
//!   (an early false alarm: how far before the window opened, negative; a late decision: how
//!   far past its close, negative).
//! - An intending person never decided: how close their best run came, in probability: over
//!   every `k_run` consecutive scored frames inside the window, the highest of the run's
//!   lowest probability, minus τ (negative).
//! - A person without intent (when false alarms count): τ minus that best run's probability
//!   over all their frames (negative once `k_run` frames in a row reached τ).
//!
//! So the unit is seconds where the detector decided on an intending person and probability
//! elsewhere; the case's margin is its people's smallest, and its sign is the verdict's (a case
//! failed for another reason — the arm's response, a decision on nobody — gets −0.001).

use hri_intent::DetectorConfig;
use hri_scenarios::Case;
use serde::{Deserialize, Serialize};

use crate::reporting::score::{DecisionKind, ScenarioScore};

/// The margin a failure with no graded distance gets (another criterion failed).
pub const FAILED_ELSEWHERE: f64 = -0.001;

/// One person's margin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PersonMargin {
    /// Person id (0-based, as in the report).
    pub person: u32,
    /// Whether they intend.
    pub intends: bool,
    /// The margin.
    pub margin: f64,
    /// `s` (a decision's time to the window's bounds) or `p` (a best run's probability to τ).
    pub unit: String,
    /// What it measures, in words.
    pub why: String,
}

/// A case's margin: its people's smallest, signed as the verdict.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Robustness {
    /// The case's margin (negative: failed).
    pub margin: f64,
    /// The verdict.
    pub passed: bool,
    /// Per person.
    pub people: Vec<PersonMargin>,
    /// Why it failed (the scorer's reasons).
    pub reasons: Vec<String>,
}

/// The highest, over every `k_run` consecutive frames that all have a probability and are
/// `kept`, of their lowest probability; `None` when no such run exists.
fn best_run(
    probabilities: &[Option<f64>],
    k_run: usize,
    kept: impl Fn(usize) -> bool,
) -> Option<f64> {
    let k_run = k_run.max(1);
    let mut best: Option<f64> = None;
    for start in 0..probabilities.len().saturating_sub(k_run - 1) {
        let run = &probabilities[start..start + k_run];
        if !(start..start + k_run).all(&kept) {
            continue;
        }
        let lowest = run
            .iter()
            .try_fold(f64::INFINITY, |low, p| p.map(|p| low.min(p)));
        if let Some(lowest) = lowest {
            best = Some(best.map_or(lowest, |b: f64| b.max(lowest)));
        }
    }
    best
}

fn person_margin(
    score: &ScenarioScore,
    index: usize,
    rule: DetectorConfig,
    allow_false_alarms: bool,
) -> Option<PersonMargin> {
    let person = &score.people[index];
    let frames = score.traces.get(index);
    let probabilities: &[Option<f64>] = frames.map_or(&[], |f| &f.probabilities);
    let times: &[f64] = frames.map_or(&[], |f| &f.times);
    let mine = |kind: DecisionKind| {
        score
            .decisions
            .iter()
            .find(|d| d.person == Some(person.id) && d.kind == kind)
            .map(|d| d.time_s)
    };
    let seconds = |margin: f64, why: String| PersonMargin {
        person: person.id,
        intends: person.intends,
        margin,
        unit: "s".to_owned(),
        why,
    };
    let probability = |margin: f64, why: String| PersonMargin {
        person: person.id,
        intends: person.intends,
        margin,
        unit: "p".to_owned(),
        why,
    };
    if person.intends {
        let Some([open, close]) = person.window_s else {
            return Some(seconds(
                FAILED_ELSEWHERE,
                "their onset never came within the case".to_owned(),
            ));
        };
        if let Some(early) = mine(DecisionKind::EarlyFalseAlarm) {
            return Some(seconds(
                early - open,
                format!("decided at {early:.2} s, before the window opened at {open:.2} s"),
            ));
        }
        if person.detected
            && let Some(at) = person.decision_s
        {
            return Some(seconds(
                (at - open).min(close - at),
                format!("decided at {at:.2} s inside [{open:.2}, {close:.2}] s"),
            ));
        }
        if let Some(late) = mine(DecisionKind::Late) {
            return Some(seconds(
                close - late,
                format!("decided at {late:.2} s, after the window closed at {close:.2} s"),
            ));
        }
        let inside = |i: usize| times.get(i).is_some_and(|t| *t >= open && *t <= close);
        let best = best_run(probabilities, rule.k_run, inside).unwrap_or(0.0);
        let margin = if best >= rule.tau {
            FAILED_ELSEWHERE
        } else {
            best - rule.tau
        };
        return Some(probability(
            margin,
            format!(
                "never decided: best {}-frame run inside the window held {best:.3} (τ {})",
                rule.k_run, rule.tau
            ),
        ));
    }
    if allow_false_alarms {
        return None;
    }
    let best = best_run(probabilities, rule.k_run, |_| true).unwrap_or(0.0);
    let mut margin = rule.tau - best;
    if person.false_alarm && margin >= 0.0 {
        margin = FAILED_ELSEWHERE;
    }
    Some(probability(
        margin,
        format!(
            "no intent: best {}-frame run held {best:.3} (τ {})",
            rule.k_run, rule.tau
        ),
    ))
}

/// The margin of `case`'s score under `rule` (the rule it was scored with).
#[must_use]
pub fn robustness(case: &Case, score: &ScenarioScore, rule: DetectorConfig) -> Robustness {
    let allow = case.criteria.allow_false_alarms;
    let people: Vec<PersonMargin> = (0..score.people.len())
        .filter_map(|i| person_margin(score, i, rule, allow))
        .collect();
    let smallest = people
        .iter()
        .map(|p| p.margin)
        .fold(f64::INFINITY, f64::min);
    // Nobody graded (no people, or only people whose false alarms are allowed): the verdict alone.
    let smallest = if smallest.is_finite() { smallest } else { 1.0 };
    let margin = match (score.passed, smallest < 0.0) {
        (true, true) => 0.0,
        (false, false) => FAILED_ELSEWHERE,
        _ => smallest,
    };
    Robustness {
        margin,
        passed: score.passed,
        people,
        reasons: score.reasons.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_best_run_is_the_highest_low_of_k_consecutive_frames() {
        let p = [0.2, 0.6, 0.7, 0.65, 0.4, 0.9, 0.9].map(Some);
        assert_eq!(best_run(&p, 3, |_| true), Some(0.6));
        assert_eq!(best_run(&p, 2, |_| true), Some(0.9));
        // A frame without a probability breaks a run; frames outside `kept` do not count.
        let mut gap = p;
        gap[2] = None;
        assert_eq!(best_run(&gap, 3, |_| true), Some(0.4));
        assert_eq!(best_run(&p, 3, |i| i < 3), Some(0.2));
        assert_eq!(best_run(&p, 8, |_| true), None);
    }
}
