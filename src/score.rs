//! Scoring one case: per person, the signed onset latency of the decision against the scripted
//! truth, detection, false alarms and the arm's response, from the frame records the runner
//! (or a replay) collected. The suite's totals and files are in [`crate::report`].

use std::collections::BTreeMap;

use hri_perception::iou;
use hri_scenarios::Case;
use hri_sim::LabelledTruth;
use serde::{Deserialize, Serialize};

use crate::topics::{ArmCommand, Behaviour, IntentMessage};

/// What the scorer keeps of one frame.
#[derive(Debug, Clone)]
pub struct FrameRecord {
    /// Frame index.
    pub frame: u64,
    /// Sim time, s.
    pub time: f64,
    /// Truth.
    pub truth: Vec<LabelledTruth>,
    /// The intent node's answer, if it came.
    pub intent: Option<IntentMessage>,
    /// The arm controller's answer, if it came.
    pub command: Option<ArmCommand>,
    /// Arm moving at this frame.
    pub arm_moving: bool,
    /// Perception's raw 58 features per track id (for dataset export).
    pub features: Vec<(u32, [f32; hri_intent::features::FEATURE_DIM])>,
}

/// One exported feature row: person, frame, time, the track's features, the person's label.
pub type ExportRow = (u32, u64, f64, [f32; hri_intent::features::FEATURE_DIM], u8);

/// Score of one person.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PersonScore {
    /// Person id.
    pub id: u32,
    /// Whether the script gives them an intent.
    pub intends: bool,
    /// Truth onset, s.
    pub onset_s: Option<f64>,
    /// First decision on one of their tracks, s.
    pub decision_s: Option<f64>,
    /// decision − onset, ms (negative = early); null if missed or no intent.
    pub onset_latency_ms: Option<f64>,
    /// The same in frames.
    pub onset_latency_frames: Option<i64>,
    /// A decision was made for a person with intent.
    pub detected: bool,
    /// A decision was made for a person without intent.
    pub false_alarm: bool,
    /// onset → the arm starts its greeting, ms.
    pub response_latency_ms: Option<f64>,
    /// onset → greeting pose reached, ms.
    pub greeting_latency_ms: Option<f64>,
    /// Perception track ids matched to this person.
    pub tracks: Vec<u32>,
}

/// Score of one scenario case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioScore {
    /// Case name.
    pub name: String,
    /// Source file.
    pub file: String,
    /// Whether every criterion held.
    pub passed: bool,
    /// Why it failed.
    pub reasons: Vec<String>,
    /// Frames run.
    pub frames: u64,
    /// Sim seconds run.
    pub duration_s: f64,
    /// Wall seconds, setting up the world and starting the nodes included.
    pub wall_s: f64,
    /// Wall seconds of the frame loop alone (frame 0 published to the last answer): the case's
    /// real-time factor is `duration_s / loop_wall_s`.
    pub loop_wall_s: f64,
    /// Per person.
    pub people: Vec<PersonScore>,
    /// Per-frame (label, probability) of each person while in the scene, for the suite
    /// metrics; the probability is `None` where no track of theirs had one.
    #[serde(skip)]
    pub traces: Vec<(Vec<u8>, Vec<Option<f64>>)>,
    /// Perception features of the tracks matched to each person, with the person's label.
    #[serde(skip)]
    pub rows: Vec<ExportRow>,
}

/// Associates tracks to people by box IoU votes and scores every person. `check_response`:
/// whether the arm's response is part of the criteria (not in a replay, which has no arm).
#[must_use]
pub fn score_case(
    case: &Case,
    frames: &[FrameRecord],
    frame_period: f64,
    check_response: bool,
) -> ScenarioScore {
    let mut votes: BTreeMap<u32, BTreeMap<u32, usize>> = BTreeMap::new();
    for record in frames {
        let Some(intent) = &record.intent else {
            continue;
        };
        for track in &intent.tracks {
            let bbox = track.bbox;
            let best = record
                .truth
                .iter()
                .filter_map(|t| {
                    t.truth.bbox.map(|b| {
                        let b = b.map(|v| v as f32);
                        (t.id, iou(bbox, b))
                    })
                })
                .filter(|(_, overlap)| *overlap >= 0.3)
                .max_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((person, _)) = best {
                *votes
                    .entry(track.track_id)
                    .or_default()
                    .entry(person)
                    .or_default() += 1;
            }
        }
    }
    let owner: BTreeMap<u32, u32> = votes
        .iter()
        .filter_map(|(track, people)| {
            people
                .iter()
                .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
                .map(|(person, _)| (*track, *person))
        })
        .collect();
    let mut people = Vec::new();
    let mut traces = Vec::new();
    let mut reasons = Vec::new();
    for person in &case.people {
        let tracks: Vec<u32> = owner
            .iter()
            .filter(|(_, p)| **p == person.id)
            .map(|(t, _)| *t)
            .collect();
        let intends = person.intent_from.is_some();
        let onset = frames
            .iter()
            .flat_map(|f| f.truth.iter())
            .find(|t| t.id == person.id && t.onset.is_some())
            .and_then(|t| t.onset);
        let mut decision_frame = None;
        let (mut labels, mut probabilities) = (Vec::new(), Vec::new());
        for record in frames {
            let Some(truth) = record.truth.iter().find(|t| t.id == person.id) else {
                continue;
            };
            let mine: Vec<_> = record
                .intent
                .iter()
                .flat_map(|i| i.tracks.iter())
                .filter(|t| tracks.contains(&t.track_id))
                .collect();
            if decision_frame.is_none() && mine.iter().any(|t| t.decided) {
                decision_frame = Some(record);
            }
            labels.push(truth.label);
            probabilities.push(mine.iter().filter_map(|t| t.probability).reduce(f64::max));
        }
        traces.push((labels, probabilities));
        let decision_s = decision_frame.map(|r| r.time);
        let detected = intends && decision_s.is_some();
        let false_alarm = !intends && decision_s.is_some();
        let latency = match (onset, decision_s) {
            (Some(o), Some(d)) if intends => Some(d - o),
            _ => None,
        };
        let (mut response, mut greeting) = (None, None);
        if let (Some(onset), Some(decision)) = (onset, decision_frame) {
            let start = frames
                .iter()
                .filter(|r| r.frame >= decision.frame)
                .find(|r| {
                    r.arm_moving
                        && r.command.as_ref().is_some_and(|c| {
                            matches!(c.behaviour, Behaviour::Greet | Behaviour::Greeted)
                        })
                });
            if let Some(start) = start {
                response = Some((start.time - onset) * 1e3);
                greeting = frames
                    .iter()
                    .filter(|r| r.frame > start.frame)
                    .find(|r| !r.arm_moving)
                    .map(|r| (r.time - onset) * 1e3);
            }
        }
        let criteria = &case.criteria;
        if intends {
            match latency {
                None => reasons.push(format!("person {}: intent never detected", person.id)),
                Some(l) if l < criteria.onset_window[0] || l > criteria.onset_window[1] => reasons
                    .push(format!(
                        "person {}: detected {l:+.2} s from onset, outside [{}, {}] s",
                        person.id, criteria.onset_window[0], criteria.onset_window[1]
                    )),
                Some(_) => {}
            }
            if detected && check_response {
                match response {
                    None => reasons.push(format!(
                        "person {}: the arm never started a greeting",
                        person.id
                    )),
                    Some(ms) if ms / 1e3 > criteria.response_within => reasons.push(format!(
                        "person {}: arm responded {:.2} s after onset, more than {} s",
                        person.id,
                        ms / 1e3,
                        criteria.response_within
                    )),
                    Some(_) => {}
                }
            }
        } else if false_alarm && !criteria.allow_false_alarms {
            reasons.push(format!(
                "person {}: false alarm at {:.2} s (no intent in the script)",
                person.id,
                decision_s.unwrap_or_default()
            ));
        }
        people.push(PersonScore {
            id: person.id,
            intends,
            onset_s: onset,
            decision_s,
            onset_latency_ms: latency.map(|l| l * 1e3),
            onset_latency_frames: latency.map(|l| (l / frame_period).round() as i64),
            detected,
            false_alarm,
            response_latency_ms: response,
            greeting_latency_ms: greeting,
            tracks,
        });
    }
    let mut rows = Vec::new();
    for record in frames {
        for (track, features) in &record.features {
            let Some(person) = owner.get(track) else {
                continue;
            };
            if let Some(truth) = record.truth.iter().find(|t| t.id == *person) {
                rows.push((*person, record.frame, record.time, *features, truth.label));
            }
        }
    }
    ScenarioScore {
        name: case.name.clone(),
        file: case.source.display().to_string(),
        passed: reasons.is_empty(),
        reasons,
        frames: frames.len() as u64,
        duration_s: frames.len() as f64 * frame_period,
        wall_s: 0.0,
        loop_wall_s: 0.0,
        people,
        traces,
        rows,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::topics::{TrackIntent, WIRE_VERSION};

    /// Frames of 0.1 s; person 0 intends from 1.0 s (frame 10), person 1 never.
    const PERIOD: f64 = 0.1;

    fn case(onset_window: [f64; 2], response_within: f64) -> Case {
        let text = format!(
            r#"name = "constructed"
duration = 4.0
[camera]
rate = 10.0
[criteria]
onset_window = [{}, {}]
response_within = {response_within}
[[person]]
start = {{ x = 4.0, y = 0.5, heading = 180 }}
intent_from = 1
[[person.action]]
idle = {{ duration = 1.0 }}
[[person.action]]
walk = {{ to = [[1.5, 0.0]], speed = 1.0 }}
[[person]]
start = {{ x = 4.0, y = -1.5, heading = 90 }}
[[person.action]]
idle = {{ duration = 4.0 }}
"#,
            onset_window[0], onset_window[1]
        );
        hri_scenarios::load_str(&text, std::path::Path::new("constructed.toml"))
            .unwrap()
            .case(0)
    }

    fn truth(id: u32, frame: u64, bbox: Option<[f64; 4]>) -> LabelledTruth {
        let time = frame as f64 * PERIOD;
        let onset = (id == 0 && time >= 1.0).then_some(1.0);
        LabelledTruth {
            id,
            label: u8::from(onset.is_some()),
            onset,
            intends: id == 0,
            truth: hri_sim::PersonTruth {
                id,
                bbox,
                face_box: None,
                keypoints: Vec::new(),
                keypoints_3d: Vec::new(),
                joints_3d: BTreeMap::new(),
                expression: None,
            },
            position: [0.0, 0.0],
        }
    }

    const BOX_A: [f64; 4] = [100.0, 100.0, 80.0, 240.0];
    const BOX_B: [f64; 4] = [400.0, 120.0, 70.0, 220.0];

    fn track(id: u32, bbox: [f64; 4], decided: bool) -> TrackIntent {
        TrackIntent {
            track_id: id,
            probability: Some(if decided { 0.9 } else { 0.2 }),
            run: 0,
            decided,
            onset: false,
            bbox: bbox.map(|v| v as f32),
        }
    }

    /// 40 frames; track 1 on person 0, track 2 on person 1. `decide_a`/`decide_b`: the frames
    /// from which each track's decision holds; `greet_at`: the frame the arm starts greeting.
    fn frames(
        decide_a: Option<u64>,
        decide_b: Option<u64>,
        greet_at: Option<u64>,
    ) -> Vec<FrameRecord> {
        (0..40)
            .map(|k| {
                let tracks = vec![
                    track(1, BOX_A, decide_a.is_some_and(|d| k >= d)),
                    track(2, BOX_B, decide_b.is_some_and(|d| k >= d)),
                ];
                let greeting = greet_at.is_some_and(|g| k >= g);
                FrameRecord {
                    frame: k,
                    time: k as f64 * PERIOD,
                    truth: vec![truth(0, k, Some(BOX_A)), truth(1, k, Some(BOX_B))],
                    intent: Some(IntentMessage {
                        version: WIRE_VERSION,
                        frame: k,
                        tau: 0.5,
                        k_run: 7,
                        tracks,
                    }),
                    command: Some(ArmCommand {
                        version: WIRE_VERSION,
                        frame: k,
                        behaviour: if greeting {
                            Behaviour::Greet
                        } else {
                            Behaviour::Track
                        },
                        targets: None,
                        track_id: Some(1),
                    }),
                    arm_moving: greet_at.is_some_and(|g| k >= g && k < g + 5),
                    features: Vec::new(),
                }
            })
            .collect()
    }

    #[test]
    fn latency_is_signed_and_the_window_bounds_are_inclusive() {
        let case = case([-0.5, 0.5], 2.0);
        // Decision at frame 15 (1.5 s): 0.5 s late, on the late bound: passes.
        let score = score_case(&case, &frames(Some(15), None, Some(16)), PERIOD, true);
        let person = &score.people[0];
        assert!(score.passed, "{:?}", score.reasons);
        assert!((person.onset_latency_ms.unwrap() - 500.0).abs() < 1e-6);
        assert_eq!(person.onset_latency_frames, Some(5));
        assert!(person.detected && !person.false_alarm);
        // At frame 5 (0.5 s): 0.5 s early, negative, on the early bound: passes.
        let score = score_case(&case, &frames(Some(5), None, Some(10)), PERIOD, true);
        assert!((score.people[0].onset_latency_ms.unwrap() + 500.0).abs() < 1e-6);
        assert!(score.passed, "{:?}", score.reasons);
        // One frame past either bound fails, naming the person and the window.
        for decided in [4, 16] {
            let score = score_case(&case, &frames(Some(decided), None, Some(17)), PERIOD, true);
            assert!(!score.passed);
            assert!(
                score.reasons[0].contains("person 0") && score.reasons[0].contains("outside"),
                "{:?}",
                score.reasons
            );
        }
    }

    #[test]
    fn a_miss_and_a_false_alarm_fail_the_case() {
        let case = case([-1.0, 2.0], 2.0);
        let score = score_case(&case, &frames(None, Some(20), None), PERIOD, true);
        assert!(!score.passed);
        assert!(!score.people[0].detected);
        assert_eq!(score.people[0].onset_latency_ms, None);
        assert!(score.people[1].false_alarm);
        assert!(
            score.reasons.iter().any(|r| r.contains("never detected")),
            "{:?}",
            score.reasons
        );
        assert!(
            score
                .reasons
                .iter()
                .any(|r| r.contains("person 1") && r.contains("false alarm at 2.00 s")),
            "{:?}",
            score.reasons
        );
    }

    #[test]
    fn the_arm_must_start_its_greeting_in_time() {
        let case = case([-1.0, 2.0], 1.0);
        // Greeting from frame 18 (1.8 s): 800 ms after onset, within 1 s.
        let score = score_case(&case, &frames(Some(14), None, Some(18)), PERIOD, true);
        assert!(score.passed, "{:?}", score.reasons);
        let person = &score.people[0];
        assert!((person.response_latency_ms.unwrap() - 800.0).abs() < 1e-6);
        // The greeting pose is reached when the arm stops (frame 23).
        assert!((person.greeting_latency_ms.unwrap() - 1300.0).abs() < 1e-6);
        // From frame 22: too late.
        let score = score_case(&case, &frames(Some(14), None, Some(22)), PERIOD, true);
        assert!(score.reasons.iter().any(|r| r.contains("more than 1 s")));
        // Never: fails, unless the response is not checked (a replay).
        let score = score_case(&case, &frames(Some(14), None, None), PERIOD, true);
        assert!(score.reasons.iter().any(|r| r.contains("never started")));
        let score = score_case(&case, &frames(Some(14), None, None), PERIOD, false);
        assert!(score.passed, "{:?}", score.reasons);
    }

    #[test]
    fn tracks_belong_to_the_person_whose_box_they_overlap_and_unseen_people_are_missed() {
        let case = case([-1.0, 2.0], 2.0);
        let mut records = frames(Some(14), None, Some(15));
        // Person 1 leaves the view (no box) and its track disappears: never seen, no alarm.
        for record in &mut records {
            record.truth[1].truth.bbox = None;
            if let Some(intent) = record.intent.as_mut() {
                intent.tracks.retain(|t| t.track_id == 1);
            }
        }
        let score = score_case(&case, &records, PERIOD, true);
        assert_eq!(score.people[0].tracks, vec![1]);
        assert!(score.people[1].tracks.is_empty() && !score.people[1].false_alarm);
        assert!(score.passed, "{:?}", score.reasons);
        // A track that never overlaps anybody is nobody's.
        for record in &mut records {
            if let Some(intent) = record.intent.as_mut() {
                intent.tracks[0].bbox = [600.0, 0.0, 20.0, 20.0];
            }
        }
        let score = score_case(&case, &records, PERIOD, true);
        assert!(score.people[0].tracks.is_empty() && !score.people[0].detected);
        // Per-frame probabilities: the person's traces hold None without a track.
        assert!(score.traces[0].1.iter().all(Option::is_none));
    }
}
