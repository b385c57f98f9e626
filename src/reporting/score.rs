//! Scoring one case from the frame records the runner (or a replay) collected.
//!
//! **Every decision counts, on whoever is under it.** Each rising edge of a track's decided
//! state is a decision, attributed to the person whose truth box matches the track *at that
//! frame* (IoU ≥ 0.3, one track per person per frame, greedily by overlap). A track stays
//! decided while it lives, so when the tracker hands it to another person (passers crossing,
//! an occlusion) the detector is in effect saying "this person intends" about them too: once
//! the decided track has covered a further person for [`HANDOVER_FRAMES`] consecutive frames,
//! that is a decision on them as well, timed at the frame it reached them. A decision that
//! matches nobody is a spurious false alarm; one on a person without intent is a false alarm;
//! one on an intending person before onset + `onset_window.0` is an early false alarm; the
//! first one inside the window is the detection; later ones are re-decisions; one after the
//! late bound without an earlier detection is late (a miss). The arm's greeting counts only if
//! the track it serves is the intending person's at that frame ("wrong person" otherwise).
//! Every change of the person under a track is reported as an identity switch.
//!
//! **Metrics of the detector, not of the gating.** Each person's per-frame probability is the
//! matched track's; frames where the person is not seen, not tracked, or their track is in its
//! warm-up have none, are left out of the frame and sequence metrics, and are reported as
//! coverage ([`Coverage`]). A person with fewer than [`MIN_SCORED_FRAMES`] scored frames is
//! *untested*: no detector could have been judged on them, and the case says so. The suite's
//! totals are in [`crate::reporting::report`].

use std::collections::{BTreeMap, BTreeSet};

use hri_intent::features::K_RUN;
use hri_perception::iou;
use hri_scenarios::Case;
use hri_sim::LabelledTruth;
use serde::{Deserialize, Serialize};

use crate::wire::topics::{ArmCommand, Behaviour, IntentMessage, TrackIntent};

/// Overlap a track needs with a person's truth box to be theirs in a frame.
pub const MATCH_IOU: f32 = 0.3;

/// Consecutive frames a decided track must cover a further person before its decision is
/// theirs too: the paper's k_run (section III-C), fixed by the bench rather than taken from
/// the detector's own setting, so that no detector can shorten or stretch it, and long enough
/// that two boxes brushing past each other for a frame or two do not count.
pub const HANDOVER_FRAMES: usize = K_RUN;

/// Scored frames a person needs before the case has tested a detector on them: a k_run run,
/// the least a decision on them needs. Scored frames come after the track's warm-up (T − 1
/// frames without a probability), so a fresh track needs T − 1 + k_run frames on them.
pub const MIN_SCORED_FRAMES: usize = K_RUN;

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
    /// Measured processing time of this frame: its image published → its `intent/state`
    /// received, ms (`None` in a replay).
    pub compute_ms: Option<f64>,
}

/// One exported feature row: person, frame, time, the track's features, the person's label.
pub type ExportRow = (u32, u64, f64, [f32; hri_intent::features::FEATURE_DIM], u8);

/// What a decision was, by whom it was made and when.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DecisionKind {
    /// The first decision on an intending person inside the onset window.
    Detection,
    /// A later decision on a person already detected.
    Repeat,
    /// On an intending person before the onset window opened.
    EarlyFalseAlarm,
    /// On an intending person after the late bound, never detected before.
    Late,
    /// On a person without intent.
    FalseAlarm,
    /// On a track that matched nobody at that frame.
    Spurious,
}

impl DecisionKind {
    /// Whether it counts as a false alarm.
    #[must_use]
    pub fn is_false_alarm(self) -> bool {
        matches!(
            self,
            Self::EarlyFalseAlarm | Self::FalseAlarm | Self::Spurious
        )
    }
}

/// One rising edge of a track's decided state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    /// Frame index.
    pub frame: u64,
    /// Sim time, s.
    pub time_s: f64,
    /// The track.
    pub track: u32,
    /// The person it matched at that frame, if any.
    pub person: Option<u32>,
    /// What it was.
    pub kind: DecisionKind,
    /// The track was already decided when it reached this person: its decision came with
    /// it from someone (or somewhere) else, and `frame` is the first of the
    /// [`HANDOVER_FRAMES`] frames it covered them.
    #[serde(default)]
    pub handover: bool,
}

/// The person under a track changed from one frame to a later one (the tracker handed the
/// track to someone else).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IdentitySwitch {
    /// Frame index of the first frame on the new person.
    pub frame: u64,
    /// Sim time of that frame, s.
    pub time_s: f64,
    /// The track.
    pub track: u32,
    /// The person it covered last.
    pub from: u32,
    /// The person it covers from this frame.
    pub to: u32,
    /// Whether the track was in its decided state: the switch carried a decision.
    pub decided: bool,
}

/// Frames of one person, by whether the detector had its chance.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Coverage {
    /// Frames the person was in the scene.
    pub frames: usize,
    /// Of which no pixel of them was in view.
    pub not_seen: usize,
    /// In view, but no track matched them.
    pub not_tracked: usize,
    /// Tracked, but the track had fewer than T frames ([`hri_intent::warm_up`]).
    pub warming_up: usize,
    /// Tracked with a probability: the frames the metrics score.
    pub scored: usize,
}

impl Coverage {
    /// Adds another person's or case's frames.
    pub fn add(&mut self, other: &Self) {
        self.frames += other.frames;
        self.not_seen += other.not_seen;
        self.not_tracked += other.not_tracked;
        self.warming_up += other.warming_up;
        self.scored += other.scored;
    }

    /// Scored frames / frames (`None` without frames).
    #[must_use]
    pub fn share(&self) -> Option<f64> {
        (self.frames > 0).then(|| self.scored as f64 / self.frames as f64)
    }
}

/// Score of one person.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PersonScore {
    /// Person id.
    pub id: u32,
    /// Whether the script gives them an intent.
    pub intends: bool,
    /// Truth onset, s.
    pub onset_s: Option<f64>,
    /// When they arrived (the end of their last walk from the onset on), s.
    pub arrival_s: Option<f64>,
    /// The onset window in sim time, s: `[onset + early, late bound]`.
    pub window_s: Option<[f64; 2]>,
    /// The detection's time (intending) or the first false alarm's (otherwise), s.
    pub decision_s: Option<f64>,
    /// detection − onset, ms (negative = before it); null if missed or no intent.
    pub onset_latency_ms: Option<f64>,
    /// The same in frames.
    pub onset_latency_frames: Option<i64>,
    /// The detection's latency plus the measured processing time of its frame (image
    /// published → intent answered), ms: what a robot whose pipeline takes that long would
    /// see. Lockstep applies no processing time to the sim, so the plain latency leaves it out.
    pub onset_latency_with_compute_ms: Option<f64>,
    /// Detected inside the onset window.
    pub detected: bool,
    /// Any false alarm on this person (early, or without intent).
    pub false_alarm: bool,
    /// False alarms on this person.
    pub false_alarms: usize,
    /// Decisions after the detection.
    pub repeats: usize,
    /// Decided only after the late bound.
    pub late: bool,
    /// Distance from the robot's base at the detection (or the first false alarm), m.
    pub distance_at_decision_m: Option<f64>,
    /// Intending: from the onset until the detector's decision holds on them for good, ms.
    /// Without intent: from their first frame until it never holds on them again (0 if it
    /// never did). Null when it never settles.
    pub time_to_correct_ms: Option<f64>,
    /// onset → the arm starts greeting this person, ms.
    pub response_latency_ms: Option<f64>,
    /// onset → greeting pose reached, ms.
    pub greeting_latency_ms: Option<f64>,
    /// Perception track ids matched to this person in some frame.
    pub tracks: Vec<u32>,
    /// Whether the detector had its chance, frame by frame.
    pub coverage: Coverage,
    /// Fewer than [`MIN_SCORED_FRAMES`] scored frames: no detector was tested on them.
    #[serde(default)]
    pub untested: bool,
}

/// One person's per-frame truth and probability, for the suite metrics and `tune`; written
/// into `report.json` so that `merge` recomputes the suite's frame metrics from shards.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PersonFrames {
    /// Label per frame in the scene.
    pub labels: Vec<u8>,
    /// The matched track's probability per frame (`None`: not seen, not tracked, warming up).
    pub probabilities: Vec<Option<f64>>,
    /// Sim time of each frame, s.
    pub times: Vec<f64>,
}

/// What was injected into one case: the spec and the frames each fault hit.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct InjectedFaults {
    /// The spec, as `--faults` takes it (`running::faults`).
    pub spec: String,
    /// Frames dropped.
    pub dropped: Vec<u64>,
    /// Frames frozen.
    pub frozen: Vec<u64>,
    /// Frames black.
    pub black: Vec<u64>,
    /// Frames whose brightness flickered.
    pub flickered: usize,
    /// Real time: frames delivered after the next one.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub reordered: Vec<u64>,
    /// Real time: the longest delivery delay applied, ms.
    #[serde(default)]
    pub max_delay_ms: f64,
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
    /// Every decision the detector made, in order.
    pub decisions: Vec<Decision>,
    /// Every change of the person under a track, in order.
    #[serde(default)]
    pub identity_switches: Vec<IdentitySwitch>,
    /// What the case could not test (untested people), beside the pass/fail reasons.
    #[serde(default)]
    pub warnings: Vec<String>,
    /// The share of its script's cases that must pass (the file's `min_pass_rate`).
    #[serde(default = "one")]
    pub min_pass_rate: f64,
    /// Median processing time of a frame (image → intent), ms, when measured.
    pub median_compute_ms: Option<f64>,
    /// The MCAP trace that holds this case, relative to the report folder, when one was kept.
    #[serde(default)]
    pub trace: Option<String>,
    /// The case's contact sheet (PNG), relative to the report folder, when one was drawn.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact_sheet: Option<String>,
    /// Per person, their frames for the suite metrics.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub traces: Vec<PersonFrames>,
    /// The camera faults injected into this case (`--faults`), frame by frame.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub faults: Option<InjectedFaults>,
    /// Perception features of the tracks matched to each person, with the person's label.
    #[serde(skip)]
    pub rows: Vec<ExportRow>,
}

fn one() -> f64 {
    1.0
}

/// Track → person of one frame: pairs with IoU ≥ [`MATCH_IOU`], the largest overlap first,
/// one track per person and one person per track.
#[must_use]
pub fn match_tracks(tracks: &[TrackIntent], truth: &[LabelledTruth]) -> BTreeMap<u32, u32> {
    let mut pairs: Vec<(f32, u32, u32)> = Vec::new();
    for track in tracks {
        for person in truth {
            if let Some(b) = person.truth.bbox {
                let overlap = iou(track.bbox, b.map(|v| v as f32));
                if overlap >= MATCH_IOU {
                    pairs.push((overlap, track.track_id, person.id));
                }
            }
        }
    }
    pairs.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut owner = BTreeMap::new();
    let mut taken = std::collections::BTreeSet::new();
    for (_, track, person) in pairs {
        if !owner.contains_key(&track) && taken.insert(person) {
            owner.insert(track, person);
        }
    }
    owner
}

/// Scores every person and decision of a case. `check_response`: whether the arm's response
/// is part of the criteria (not in a replay, which has no arm).
#[must_use]
pub fn score_case(
    case: &Case,
    frames: &[FrameRecord],
    frame_period: f64,
    check_response: bool,
) -> ScenarioScore {
    let owners: Vec<BTreeMap<u32, u32>> = frames
        .iter()
        .map(|r| {
            r.intent
                .as_ref()
                .map(|i| match_tracks(&i.tracks, &r.truth))
                .unwrap_or_default()
        })
        .collect();
    let end = frames.last().map_or(0.0, |r| r.time + frame_period);
    let windows = onset_windows(case, frames, end);
    let (decisions, detected, identity_switches) =
        classify_decisions(case, frames, &owners, &windows);
    let greeting = greeting_start(frames, &owners);
    let context = CaseContext {
        case,
        frames,
        owners: &owners,
        windows: &windows,
        decisions: &decisions,
        detected: &detected,
        greeting: greeting.as_ref(),
        end,
        frame_period,
        check_response,
    };
    let mut people = Vec::new();
    let mut traces = Vec::new();
    let mut reasons = Vec::new();
    let mut warnings = Vec::new();
    for person in &case.people {
        let scored = score_person(&context, person.id, person.intent_from.is_some());
        people.push(scored.score);
        traces.push(scored.frames);
        reasons.extend(scored.reasons);
        warnings.extend(scored.warning);
    }
    let criteria = &case.criteria;
    if !criteria.allow_false_alarms {
        for spurious in decisions
            .iter()
            .filter(|d| d.kind == DecisionKind::Spurious)
        {
            reasons.push(format!(
                "spurious false alarm at {:.2} s: track {} matched nobody's truth box",
                spurious.time_s, spurious.track
            ));
        }
    }
    let mut compute: Vec<f64> = frames.iter().filter_map(|r| r.compute_ms).collect();
    compute.sort_by(f64::total_cmp);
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
        decisions,
        identity_switches,
        warnings,
        min_pass_rate: criteria.min_pass_rate,
        median_compute_ms: compute.get(compute.len() / 2).copied(),
        trace: None,
        contact_sheet: None,
        traces,
        faults: None,
        rows: feature_rows(frames, &owners),
    }
}

/// What scoring one person needs to know of the whole case.
struct CaseContext<'a> {
    case: &'a Case,
    frames: &'a [FrameRecord],
    owners: &'a [BTreeMap<u32, u32>],
    /// Per intending person whose onset came: the onset window, s.
    windows: &'a BTreeMap<u32, (f64, f64)>,
    decisions: &'a [Decision],
    /// Per detected person: the index of their detection in `decisions`.
    detected: &'a BTreeMap<u32, usize>,
    greeting: Option<&'a GreetingStart>,
    /// The case's end, s.
    end: f64,
    frame_period: f64,
    check_response: bool,
}

/// A person's onset or arrival, as the truth reports it once it has happened.
fn first_truth(
    frames: &[FrameRecord],
    id: u32,
    field: fn(&LabelledTruth) -> Option<f64>,
) -> Option<f64> {
    frames
        .iter()
        .flat_map(|r| r.truth.iter())
        .filter(|t| t.id == id)
        .find_map(field)
}

/// Each person's onset window, from their onset and arrival as they happened.
fn onset_windows(case: &Case, frames: &[FrameRecord], end: f64) -> BTreeMap<u32, (f64, f64)> {
    let window = &case.criteria.onset_window;
    case.people
        .iter()
        .filter_map(|p| {
            let onset = first_truth(frames, p.id, |t| t.onset)?;
            let arrival = first_truth(frames, p.id, |t| t.arrival);
            let late = window.1.resolve(onset, arrival, end);
            Some((p.id, (onset + window.0, late)))
        })
        .collect()
}

/// Every decision, attributed to the person under its track where it reached them and
/// classified; the detected people (their detection's index); every identity switch.
fn classify_decisions(
    case: &Case,
    frames: &[FrameRecord],
    owners: &[BTreeMap<u32, u32>],
    windows: &BTreeMap<u32, (f64, f64)>,
) -> (Vec<Decision>, BTreeMap<u32, usize>, Vec<IdentitySwitch>) {
    let (reached, identity_switches) = decisions_reached(frames, owners);
    let mut decisions: Vec<Decision> = Vec::new();
    let mut detected: BTreeMap<u32, usize> = BTreeMap::new();
    for reach in reached {
        let record = &frames[reach.index];
        let person = reach.person;
        let intends = person
            .and_then(|p| case.people.iter().find(|c| c.id == p))
            .is_some_and(|c| c.intent_from.is_some());
        let kind = match person {
            None => DecisionKind::Spurious,
            Some(_) if !intends => DecisionKind::FalseAlarm,
            Some(p) if detected.contains_key(&p) => DecisionKind::Repeat,
            Some(p) => match windows.get(&p) {
                Some(&(open, _)) if record.time < open - 1e-9 => DecisionKind::EarlyFalseAlarm,
                Some(&(_, close)) if record.time > close + 1e-9 => DecisionKind::Late,
                Some(_) => DecisionKind::Detection,
                // The onset never came within the case: every decision is early.
                None => DecisionKind::EarlyFalseAlarm,
            },
        };
        if kind == DecisionKind::Detection
            && let Some(p) = person
        {
            detected.insert(p, decisions.len());
        }
        decisions.push(Decision {
            frame: record.frame,
            time_s: record.time,
            track: reach.track,
            person,
            kind,
            handover: reach.handover,
        });
    }
    (decisions, detected, identity_switches)
}

/// One person's score, their frames for the report's metrics, why they fail the case and
/// whether they went untested.
struct ScoredPerson {
    score: PersonScore,
    frames: PersonFrames,
    reasons: Vec<String>,
    warning: Option<String>,
}

/// One person's frames walked through: coverage, labels and probabilities, whether a decision
/// held on them, the tracks that covered them and where they stood at the decision.
struct PersonWalk {
    coverage: Coverage,
    frames: PersonFrames,
    /// (time, decided) per frame they were in.
    decided_frames: Vec<(f64, bool)>,
    tracks: Vec<u32>,
    position_at_decision: Option<[f64; 2]>,
}

fn walk_person(context: &CaseContext<'_>, id: u32, decision_frame: Option<u64>) -> PersonWalk {
    let (mut coverage, mut frames) = (Coverage::default(), PersonFrames::default());
    let mut decided_frames = Vec::new();
    let mut tracks: Vec<u32> = Vec::new();
    let mut position_at_decision = None;
    for (record, owner) in context.frames.iter().zip(context.owners) {
        let Some(truth) = record.truth.iter().find(|t| t.id == id) else {
            continue;
        };
        coverage.frames += 1;
        let track = owner.iter().find(|(_, p)| **p == id).and_then(|(t, _)| {
            record
                .intent
                .as_ref()?
                .tracks
                .iter()
                .find(|x| x.track_id == *t)
        });
        if let Some(track) = track
            && !tracks.contains(&track.track_id)
        {
            tracks.push(track.track_id);
        }
        let probability = track.and_then(|t| t.probability);
        match (truth.truth.bbox, track, probability) {
            (None, _, _) => coverage.not_seen += 1,
            (Some(_), None, _) => coverage.not_tracked += 1,
            (Some(_), Some(_), None) => coverage.warming_up += 1,
            (Some(_), Some(_), Some(_)) => coverage.scored += 1,
        }
        frames.labels.push(truth.label);
        frames.probabilities.push(probability);
        frames.times.push(record.time);
        decided_frames.push((record.time, track.is_some_and(|t| t.decided)));
        if decision_frame == Some(record.frame) {
            position_at_decision = Some(truth.position);
        }
    }
    tracks.sort_unstable();
    // A suite keeps every case's traces for its report: no spare capacity held per case.
    frames.labels.shrink_to_fit();
    frames.probabilities.shrink_to_fit();
    frames.times.shrink_to_fit();
    PersonWalk {
        coverage,
        frames,
        decided_frames,
        tracks,
        position_at_decision,
    }
}

/// How long until the decision became right and stayed so, ms: from the onset for a person
/// who intends, from their first frame for one who does not.
fn time_to_correct_ms(
    decided_frames: &[(f64, bool)],
    intends: bool,
    onset: Option<f64>,
) -> Option<f64> {
    let settled_from = |want: bool| {
        let mut from = decided_frames.first().map(|f| f.0);
        for (time, decided) in decided_frames {
            if *decided != want {
                from = None;
            } else if from.is_none() {
                from = Some(*time);
            }
        }
        from
    };
    if intends {
        onset.and_then(|o| {
            let settled = settled_from(true)?;
            Some((settled - o).max(0.0) * 1e3)
        })
    } else {
        let first = decided_frames.first().map(|f| f.0)?;
        settled_from(false).map(|settled| (settled - first) * 1e3)
    }
}

fn score_person(context: &CaseContext<'_>, id: u32, intends: bool) -> ScoredPerson {
    let frames = context.frames;
    let onset = first_truth(frames, id, |t| t.onset);
    let arrival = first_truth(frames, id, |t| t.arrival);
    let mine: Vec<&Decision> = context
        .decisions
        .iter()
        .filter(|d| d.person == Some(id))
        .collect();
    let detection = context.detected.get(&id).map(|&i| &context.decisions[i]);
    let false_alarms: Vec<&Decision> = mine
        .iter()
        .copied()
        .filter(|d| d.kind.is_false_alarm())
        .collect();
    let late = mine.iter().copied().find(|d| d.kind == DecisionKind::Late);
    let decision = detection.or_else(|| false_alarms.first().copied());
    let walk = walk_person(context, id, decision.map(|d| d.frame));
    let coverage = walk.coverage;
    let untested = coverage.scored < MIN_SCORED_FRAMES;
    let warning = untested.then(|| {
        format!(
            "person {id}: untested: {} of {} frames scored (not in view {}, not tracked {}, warming up {}); a decision needs {MIN_SCORED_FRAMES}",
            coverage.scored,
            coverage.frames,
            coverage.not_seen,
            coverage.not_tracked,
            coverage.warming_up
        )
    });
    let latency = match (onset, detection) {
        (Some(o), Some(d)) => Some(d.time_s - o),
        _ => None,
    };
    let compute_ms = detection
        .and_then(|d| frames.iter().find(|r| r.frame == d.frame))
        .and_then(|r| r.compute_ms);
    let (mut response, mut greeting_reached) = (None, None);
    if let (Some(onset), Some(_)) = (onset, detection)
        && let Some(start) = context.greeting
        && start.person == Some(id)
        && let Some(moving_at) = start.moving_at
    {
        response = Some((moving_at - onset) * 1e3);
        greeting_reached = start.reached_at.map(|t| (t - onset) * 1e3);
    }
    let mut reasons = Vec::new();
    if intends {
        intent_reasons(context, id, detection, late, onset, arrival, &mut reasons);
    }
    if !context.case.criteria.allow_false_alarms {
        false_alarm_reasons(context, id, &false_alarms, &mut reasons);
    }
    let score = PersonScore {
        id,
        intends,
        onset_s: onset,
        arrival_s: arrival,
        window_s: context.windows.get(&id).map(|w| [w.0, w.1]),
        decision_s: decision.map(|d| d.time_s),
        onset_latency_ms: latency.map(|l| l * 1e3),
        onset_latency_frames: latency.map(|l| (l / context.frame_period).round() as i64),
        onset_latency_with_compute_ms: latency.and_then(|l| compute_ms.map(|c| l * 1e3 + c)),
        detected: detection.is_some(),
        false_alarm: !false_alarms.is_empty(),
        false_alarms: false_alarms.len(),
        repeats: mine
            .iter()
            .filter(|d| d.kind == DecisionKind::Repeat)
            .count(),
        late: late.is_some() && detection.is_none(),
        distance_at_decision_m: walk
            .position_at_decision
            .map(|[x, y]| (x * x + y * y).sqrt()),
        time_to_correct_ms: time_to_correct_ms(&walk.decided_frames, intends, onset),
        response_latency_ms: response,
        greeting_latency_ms: greeting_reached,
        tracks: walk.tracks,
        coverage,
        untested,
    };
    ScoredPerson {
        score,
        frames: walk.frames,
        reasons,
        warning,
    }
}

/// Why an intending person fails the case: missed, late, no onset, or the arm's greeting
/// wrong, missing or after its deadline.
fn intent_reasons(
    context: &CaseContext<'_>,
    id: u32,
    detection: Option<&Decision>,
    late: Option<&Decision>,
    onset: Option<f64>,
    arrival: Option<f64>,
    reasons: &mut Vec<String>,
) {
    let criteria = &context.case.criteria;
    match (detection, late, context.windows.get(&id)) {
        (Some(_), _, _) => {}
        (None, Some(late), Some(&(_, close))) => reasons.push(format!(
            "person {id}: decided at {:.2} s, after the late bound {close:.2} s ({}); a miss",
            late.time_s, criteria.onset_window.1
        )),
        (None, _, None) => reasons.push(format!(
            "person {id}: the onset never happened within the case"
        )),
        (None, _, Some(_)) => {
            reasons.push(format!("person {id}: intent never detected"));
        }
    }
    let (true, Some(_), Some(onset)) = (context.check_response, detection, onset) else {
        return;
    };
    let deadline = criteria
        .response_within
        .resolve(onset, arrival, context.end);
    match context.greeting {
        None => reasons.push(format!("person {id}: the arm never started a greeting")),
        Some(start) if start.person == Some(id) && start.moving_at.is_none() => {
            reasons.push(format!(
                "person {id}: the arm never started a greeting (commanded at {:.2} s, never moved)",
                start.time
            ));
        }
        Some(start) if start.person != Some(id) => reasons.push(format!(
            "person {id}: wrong person: the arm greeted track {} ({}) at {:.2} s",
            start.track.map_or("none".to_owned(), |t| t.to_string()),
            start
                .person
                .map_or("nobody".to_owned(), |p| format!("person {p}")),
            start.time
        )),
        Some(start) if start.moving_at.is_some_and(|t| t > deadline + 1e-9) => {
            reasons.push(format!(
                "person {id}: arm responded {:.2} s after onset, after its deadline ({} = {:.2} s)",
                start.moving_at.unwrap_or(f64::NAN) - onset,
                criteria.response_within,
                deadline - onset
            ));
        }
        Some(_) => {}
    }
}

/// A reason for each false alarm on a person.
fn false_alarm_reasons(
    context: &CaseContext<'_>,
    id: u32,
    false_alarms: &[&Decision],
    reasons: &mut Vec<String>,
) {
    for alarm in false_alarms {
        // Said of a decision the track brought with it, so the reader looks for the
        // switch rather than for a rise in this person's probability.
        let carried = if alarm.handover {
            format!("; track {} came to them already decided", alarm.track)
        } else {
            String::new()
        };
        reasons.push(match alarm.kind {
            DecisionKind::EarlyFalseAlarm => format!(
                "person {id}: early false alarm at {:.2} s (the onset window opens at {:.2} s{carried})",
                alarm.time_s,
                context.windows.get(&id).map_or(f64::NAN, |w| w.0)
            ),
            _ => format!(
                "person {id}: false alarm at {:.2} s (no intent in the script{carried})",
                alarm.time_s
            ),
        });
    }
}

/// The feature rows of every tracked person with their truth's label, for the report.
fn feature_rows(frames: &[FrameRecord], owners: &[BTreeMap<u32, u32>]) -> Vec<ExportRow> {
    let mut rows = Vec::new();
    for (record, owner) in frames.iter().zip(owners) {
        for (track, features) in &record.features {
            let Some(person) = owner.get(track) else {
                continue;
            };
            if let Some(truth) = record.truth.iter().find(|t| t.id == *person) {
                rows.push((*person, record.frame, record.time, *features, truth.label));
            }
        }
    }
    rows
}

/// A decision reaching a person (or nobody): in which frame (an index into the records), by
/// which track, and whether the track rose there or came already decided (a handover).
struct Reach {
    index: usize,
    track: u32,
    person: Option<u32>,
    handover: bool,
}

/// Where every track's decisions reached someone, in frame order, and every identity switch.
/// A rising edge reaches the person under the track at that frame (or nobody); while the track
/// stays decided, each further person it covers for [`HANDOVER_FRAMES`] consecutive frames is
/// reached too, at the first of those frames.
fn decisions_reached(
    frames: &[FrameRecord],
    owners: &[BTreeMap<u32, u32>],
) -> (Vec<Reach>, Vec<IdentitySwitch>) {
    let mut reached = Vec::new();
    let mut switches = Vec::new();
    // Per track: decided in the last frame it came in; whom its current decision reached;
    // whom it covered last; the further person it covers now (since which record, how long).
    let mut decided: BTreeMap<u32, bool> = BTreeMap::new();
    let mut reached_people: BTreeMap<u32, BTreeSet<u32>> = BTreeMap::new();
    let mut last_person: BTreeMap<u32, u32> = BTreeMap::new();
    let mut covering: BTreeMap<u32, (u32, usize, usize)> = BTreeMap::new();
    for (index, (record, owner)) in frames.iter().zip(owners).enumerate() {
        let Some(intent) = &record.intent else {
            continue;
        };
        // A track missing from a frame covers nobody in it: its run starts again.
        covering.retain(|track, _| intent.tracks.iter().any(|t| t.track_id == *track));
        for track in &intent.tracks {
            let id = track.track_id;
            let person = owner.get(&id).copied();
            if let Some(to) = person
                && let Some(from) = last_person.insert(id, to)
                && from != to
            {
                switches.push(IdentitySwitch {
                    frame: record.frame,
                    time_s: record.time,
                    track: id,
                    from,
                    to,
                    decided: track.decided,
                });
            }
            let was = decided.insert(id, track.decided).unwrap_or(false);
            if !track.decided {
                reached_people.remove(&id);
                covering.remove(&id);
                continue;
            }
            let people = reached_people.entry(id).or_default();
            if !was {
                reached.push(Reach {
                    index,
                    track: id,
                    person,
                    handover: false,
                });
                people.extend(person);
                covering.remove(&id);
                continue;
            }
            match person {
                Some(p) if !people.contains(&p) => {
                    let run = covering.entry(id).or_insert((p, index, 0));
                    if run.0 != p {
                        *run = (p, index, 0);
                    }
                    run.2 += 1;
                    if run.2 >= HANDOVER_FRAMES {
                        reached.push(Reach {
                            index: run.1,
                            track: id,
                            person: Some(p),
                            handover: true,
                        });
                        people.insert(p);
                        covering.remove(&id);
                    }
                }
                _ => {
                    covering.remove(&id);
                }
            }
        }
    }
    // A handover is found HANDOVER_FRAMES after it began: put it back in frame order, so that
    // the first decision on a person in the window is the detection.
    reached.sort_by_key(|r| (r.index, r.track));
    (reached, switches)
}

/// The arm's first greeting: when the command said so, whom it served, when the arm moved and
/// when it came to rest.
struct GreetingStart {
    time: f64,
    track: Option<u32>,
    person: Option<u32>,
    /// When the arm first moved in the greeting (`None`: it never did).
    moving_at: Option<f64>,
    reached_at: Option<f64>,
}

fn greeting_start(frames: &[FrameRecord], owners: &[BTreeMap<u32, u32>]) -> Option<GreetingStart> {
    let is_greeting = |r: &FrameRecord| {
        r.command
            .as_ref()
            .is_some_and(|c| matches!(c.behaviour, Behaviour::Greet | Behaviour::Greeted))
    };
    let start = frames.iter().position(is_greeting)?;
    let record = &frames[start];
    let track = record.command.as_ref().and_then(|c| c.track_id);
    let person = track.and_then(|t| owners[start].get(&t).copied());
    let moving = frames[start..]
        .iter()
        .position(|r| r.arm_moving && is_greeting(r))
        .map(|i| start + i);
    let moving_at = moving.map(|i| frames[i].time);
    let reached_at = moving.and_then(|i| {
        frames[i + 1..]
            .iter()
            .find(|r| !r.arm_moving)
            .map(|r| r.time)
    });
    Some(GreetingStart {
        time: record.time,
        track,
        person,
        moving_at,
        reached_at,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::wire::topics::WIRE_VERSION;

    /// Frames of 0.1 s. Person 0 stands for 1 s, then walks up (intent from 1.0 s, frame 10);
    /// person 1 never intends.
    const PERIOD: f64 = 0.1;
    const FRAMES: u64 = 40;
    const BOX_A: [f64; 4] = [100.0, 100.0, 80.0, 240.0];
    const BOX_B: [f64; 4] = [400.0, 120.0, 70.0, 220.0];

    fn scenario(criteria: &str) -> Case {
        let text = format!(
            r#"name = "constructed"
duration = 4.0
[camera]
rate = 10.0
[criteria]
{criteria}
[[person]]
start = {{ x = 4.0, y = 0.5, heading = 180 }}
intent_from = 2
[[person.action]]
idle = {{ duration = 1.0 }}
[[person.action]]
walk = {{ to = [[1.5, 0.0]], speed = 1.0 }}
[[person]]
start = {{ x = 4.0, y = -1.5, heading = 90 }}
[[person.action]]
idle = {{ duration = 4.0 }}
"#
        );
        hri_scenarios::load_str(&text, std::path::Path::new("constructed.toml"))
            .unwrap()
            .case(0)
    }

    /// Person 0 is 3 m away, arrives (truth) at 2.5 s.
    fn truth(id: u32, frame: u64, bbox: Option<[f64; 4]>) -> LabelledTruth {
        let time = frame as f64 * PERIOD;
        let onset = (id == 0 && time >= 1.0).then_some(1.0);
        LabelledTruth {
            id,
            label: u8::from(onset.is_some()),
            onset,
            intends: id == 0,
            arrival: (id == 0 && time >= 2.5).then_some(2.5),
            truth: hri_sim::PersonTruth {
                id,
                bbox,
                face_box: None,
                keypoints: Vec::new(),
                keypoints_3d: Vec::new(),
                joints_3d: BTreeMap::new(),
                expression: None,
            },
            position: if id == 0 { [3.0, 0.0] } else { [4.0, -1.5] },
        }
    }

    fn track(id: u32, bbox: [f64; 4], decided: bool) -> TrackIntent {
        TrackIntent {
            track_id: id,
            probability: Some(if decided { 0.9 } else { 0.2 }),
            run: 0,
            decided,
            first_decision: false,
            bbox: bbox.map(|v| v as f32),
        }
    }

    /// (track id, box, decided) of each track in a frame.
    type Tracks = Vec<(u32, [f64; 4], bool)>;

    /// A script of the frames: for each frame, its tracks, and the arm's command.
    struct Script {
        /// The tracks of each frame.
        tracks: Box<dyn Fn(u64) -> Tracks>,
        /// The frame the arm starts greeting and the track it serves.
        greet: Option<(u64, u32)>,
    }

    impl Script {
        /// Track 1 on person 0, track 2 on person 1, decided from the given frames.
        fn decisions(a: Vec<(u64, u64)>, b: Vec<(u64, u64)>) -> Self {
            Self {
                tracks: Box::new(move |k| {
                    let on = |spans: &[(u64, u64)]| spans.iter().any(|&(s, e)| k >= s && k < e);
                    vec![(1, BOX_A, on(&a)), (2, BOX_B, on(&b))]
                }),
                greet: None,
            }
        }

        fn greet(mut self, frame: u64, track: u32) -> Self {
            self.greet = Some((frame, track));
            self
        }

        fn frames(&self) -> Vec<FrameRecord> {
            (0..FRAMES)
                .map(|k| {
                    let tracks = (self.tracks)(k)
                        .into_iter()
                        .map(|(id, b, d)| track(id, b, d))
                        .collect();
                    let greeting = self.greet.filter(|(g, _)| k >= *g);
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
                            behaviour: if greeting.is_some() {
                                Behaviour::Greet
                            } else {
                                Behaviour::Track
                            },
                            targets: None,
                            track_id: Some(greeting.map_or(1, |g| g.1)),
                        }),
                        arm_moving: greeting.is_some_and(|(g, _)| k < g + 5),
                        features: Vec::new(),
                        compute_ms: Some(40.0),
                    }
                })
                .collect()
        }
    }

    const WINDOW: &str = "onset_window = [-0.5, 1.0]\nresponse_within = 2.0";

    #[test]
    fn latency_is_signed_and_the_window_bounds_are_inclusive() {
        let case = scenario(WINDOW);
        // Decision at frame 20 (2.0 s): 1.0 s late, on the late bound: a detection.
        let score = score_case(
            &case,
            &Script::decisions(vec![(20, 40)], vec![])
                .greet(21, 1)
                .frames(),
            PERIOD,
            true,
        );
        let person = &score.people[0];
        assert!(score.passed, "{:?}", score.reasons);
        assert!((person.onset_latency_ms.unwrap() - 1000.0).abs() < 1e-6);
        assert_eq!(person.onset_latency_frames, Some(10));
        assert!((person.onset_latency_with_compute_ms.unwrap() - 1040.0).abs() < 1e-6);
        assert_eq!(person.window_s, Some([0.5, 2.0]));
        assert!(person.detected && !person.false_alarm);
        assert!((person.distance_at_decision_m.unwrap() - 3.0).abs() < 1e-9);
        // At frame 5 (0.5 s): 0.5 s before the onset, on the early bound: a detection.
        let score = score_case(
            &case,
            &Script::decisions(vec![(5, 40)], vec![])
                .greet(6, 1)
                .frames(),
            PERIOD,
            true,
        );
        assert!((score.people[0].onset_latency_ms.unwrap() + 500.0).abs() < 1e-6);
        assert!(score.passed, "{:?}", score.reasons);
    }

    #[test]
    fn an_early_decision_is_a_false_alarm_and_a_later_one_the_detection() {
        let case = scenario(WINDOW);
        // Decided at 0.4 s (before the window opens at 0.5 s), dropped, decided again at 1.5 s
        // and again at 3.0 s.
        let script = Script::decisions(vec![(4, 8), (15, 25), (30, 40)], vec![]).greet(16, 1);
        let score = score_case(&case, &script.frames(), PERIOD, true);
        let kinds: Vec<DecisionKind> = score.decisions.iter().map(|d| d.kind).collect();
        assert_eq!(
            kinds,
            vec![
                DecisionKind::EarlyFalseAlarm,
                DecisionKind::Detection,
                DecisionKind::Repeat
            ]
        );
        let person = &score.people[0];
        assert!(person.detected && person.false_alarm);
        assert_eq!((person.false_alarms, person.repeats), (1, 1));
        assert!((person.onset_latency_ms.unwrap() - 500.0).abs() < 1e-6);
        assert!(!score.passed);
        assert!(
            score.reasons[0].contains("early false alarm at 0.40 s"),
            "{:?}",
            score.reasons
        );
        // Only after the late bound: a miss, said so.
        let score = score_case(
            &case,
            &Script::decisions(vec![(21, 40)], vec![]).frames(),
            PERIOD,
            true,
        );
        assert!(!score.people[0].detected && score.people[0].late);
        assert!(
            score.reasons[0].contains("after the late bound"),
            "{:?}",
            score.reasons
        );
    }

    #[test]
    fn decisions_on_people_without_intent_and_on_nobody_are_false_alarms() {
        let case = scenario(WINDOW);
        let score = score_case(
            &case,
            &Script::decisions(vec![], vec![(10, 15), (20, 40)]).frames(),
            PERIOD,
            true,
        );
        assert!(
            score
                .reasons
                .iter()
                .any(|r| r.contains("intent never detected"))
        );
        let passer = &score.people[1];
        assert_eq!(passer.false_alarms, 2);
        assert!(
            score
                .reasons
                .iter()
                .any(|r| r.contains("person 1: false alarm at 2.00 s")),
            "{:?}",
            score.reasons
        );
        // A decided track far from everybody: spurious.
        let spurious = Script {
            tracks: Box::new(|k| vec![(9, [600.0, 0.0, 20.0, 20.0], k >= 12)]),
            greet: None,
        };
        let score = score_case(&case, &spurious.frames(), PERIOD, true);
        assert_eq!(score.decisions[0].kind, DecisionKind::Spurious);
        assert_eq!(score.decisions[0].person, None);
        assert!(
            score
                .reasons
                .iter()
                .any(|r| r.contains("spurious false alarm at 1.20 s"))
        );
        // Tolerated when the scenario says so.
        let lenient = scenario(&format!("{WINDOW}\nallow_false_alarms = true"));
        let score = score_case(&lenient, &spurious.frames(), PERIOD, true);
        assert!(score.reasons.iter().all(|r| !r.contains("false alarm")));
    }

    #[test]
    fn a_decision_belongs_to_whom_the_track_covers_at_that_frame() {
        let case = scenario(WINDOW);
        // One track sits on the passer until frame 14 (deciding at frame 12, a false alarm),
        // then on the approacher for the rest: a case-wide majority would have given the
        // passer's decision to the approacher. Then it drops and decides again on the
        // approacher at frame 18: the detection.
        let script = Script {
            tracks: Box::new(|k| {
                let bbox = if k < 14 { BOX_B } else { BOX_A };
                vec![(5, bbox, (12..16).contains(&k) || k >= 18)]
            }),
            greet: Some((19, 5)),
        };
        let score = score_case(&case, &script.frames(), PERIOD, true);
        let kinds: Vec<(Option<u32>, DecisionKind)> =
            score.decisions.iter().map(|d| (d.person, d.kind)).collect();
        assert_eq!(
            kinds,
            vec![
                (Some(1), DecisionKind::FalseAlarm),
                (Some(0), DecisionKind::Detection)
            ]
        );
        assert_eq!(score.people[0].tracks, vec![5]);
        assert_eq!(score.people[1].tracks, vec![5]);
        assert!((score.people[0].onset_latency_ms.unwrap() - 800.0).abs() < 1e-6);
        // Two tracks on one person: the better overlap is theirs, the other matches nobody.
        let truth = vec![truth(0, 0, Some(BOX_A))];
        let tracks = vec![
            track(1, [110.0, 110.0, 80.0, 240.0], false),
            track(2, BOX_A, false),
        ];
        let owners = match_tracks(&tracks, &truth);
        assert_eq!(owners.get(&2), Some(&0));
        assert_eq!(owners.get(&1), None);
    }

    /// The constructed case's frames with nobody intending: two passers.
    fn without_intent(mut records: Vec<FrameRecord>) -> Vec<FrameRecord> {
        for record in &mut records {
            for person in &mut record.truth {
                (person.label, person.onset, person.arrival) = (0, None, None);
                person.intends = false;
            }
        }
        records
    }

    fn passers() -> Case {
        let mut case = scenario(WINDOW);
        case.people[0].intent_from = None;
        case
    }

    fn kinds(score: &ScenarioScore) -> Vec<(Option<u32>, DecisionKind, bool)> {
        score
            .decisions
            .iter()
            .map(|d| (d.person, d.kind, d.handover))
            .collect()
    }

    #[test]
    fn a_decided_track_handed_to_another_passer_is_a_false_alarm_on_them_too() {
        // Track 1 decides on passer 0 at 0.5 s, then the tracker hands it to passer 1 at
        // 1.5 s, still decided, for the rest of the case.
        let script = Script {
            tracks: Box::new(|k| vec![(1, if k < 15 { BOX_A } else { BOX_B }, k >= 5)]),
            greet: None,
        };
        let score = score_case(&passers(), &without_intent(script.frames()), PERIOD, true);
        assert_eq!(
            kinds(&score),
            vec![
                (Some(0), DecisionKind::FalseAlarm, false),
                (Some(1), DecisionKind::FalseAlarm, true)
            ]
        );
        // Timed at the frame it reached them, not HANDOVER_FRAMES later.
        assert_eq!(score.decisions[1].frame, 15);
        assert_eq!(score.people[1].false_alarms, 1);
        assert!(
            score.reasons.iter().any(|r| r
                == "person 1: false alarm at 1.50 s (no intent in the script; track 1 came to them already decided)"),
            "{:?}",
            score.reasons
        );
        assert_eq!(
            score.identity_switches,
            vec![IdentitySwitch {
                frame: 15,
                time_s: 1.5,
                track: 1,
                from: 0,
                to: 1,
                decided: true
            }]
        );
        // Brushing past the other passer for one frame fewer than HANDOVER_FRAMES is no
        // decision on them, though both switches are reported.
        let brush = HANDOVER_FRAMES as u64 - 1;
        let script = Script {
            tracks: Box::new(move |k| {
                let on_b = (15..15 + brush).contains(&k);
                vec![(1, if on_b { BOX_B } else { BOX_A }, k >= 5)]
            }),
            greet: None,
        };
        let score = score_case(&passers(), &without_intent(script.frames()), PERIOD, true);
        assert_eq!(
            kinds(&score),
            vec![(Some(0), DecisionKind::FalseAlarm, false)]
        );
        assert_eq!(score.people[1].false_alarms, 0);
        assert_eq!(score.identity_switches.len(), 2);
        // Back on passer 0 the same decision does not count twice.
        assert_eq!(score.people[0].false_alarms, 1);
    }

    #[test]
    fn a_decision_carried_between_approacher_and_passer_counts_on_each() {
        let case = scenario(WINDOW);
        // Detected on the approacher at 1.2 s; the track then goes to the passer at 2.5 s.
        let script = Script {
            tracks: Box::new(|k| vec![(1, if k < 25 { BOX_A } else { BOX_B }, k >= 12)]),
            greet: Some((13, 1)),
        };
        let score = score_case(&case, &script.frames(), PERIOD, true);
        assert_eq!(
            kinds(&score),
            vec![
                (Some(0), DecisionKind::Detection, false),
                (Some(1), DecisionKind::FalseAlarm, true)
            ]
        );
        assert!((score.people[0].onset_latency_ms.unwrap() - 200.0).abs() < 1e-6);
        assert!(
            score
                .reasons
                .iter()
                .any(|r| r.starts_with("person 1: false alarm at 2.50 s")),
            "{:?}",
            score.reasons
        );
        // The other way: decided on the passer at 0.2 s, handed to the approacher at 1.4 s,
        // inside the window: the detection, with the latency of the frame it reached them.
        let script = Script {
            tracks: Box::new(|k| vec![(1, if k < 14 { BOX_B } else { BOX_A }, k >= 2)]),
            greet: Some((15, 1)),
        };
        let score = score_case(&case, &script.frames(), PERIOD, true);
        assert_eq!(
            kinds(&score),
            vec![
                (Some(1), DecisionKind::FalseAlarm, false),
                (Some(0), DecisionKind::Detection, true)
            ]
        );
        assert!((score.people[0].onset_latency_ms.unwrap() - 400.0).abs() < 1e-6);
        // Handed over at 0.3 s, before the window opens at 0.5 s: an early false alarm.
        let script = Script {
            tracks: Box::new(|k| vec![(1, if k < 3 { BOX_B } else { BOX_A }, k >= 2)]),
            greet: None,
        };
        let score = score_case(&case, &script.frames(), PERIOD, true);
        assert_eq!(score.decisions[1].kind, DecisionKind::EarlyFalseAlarm);
        assert_eq!(score.decisions[1].frame, 3);
        assert!(!score.people[0].detected);
        assert!(
            score.reasons.iter().any(|r| r.contains(
                "early false alarm at 0.30 s (the onset window opens at 0.50 s; track 1 came to them already decided)"
            )),
            "{:?}",
            score.reasons
        );
    }

    /// Track 1 starts on the approacher and is handed to the passer at frame 6, while it is
    /// still warming up (no probability until frame 14); it decides on the passer at 2.0 s.
    fn switch_in_warm_up() -> Vec<FrameRecord> {
        let script = Script {
            tracks: Box::new(|k| vec![(1, if k < 6 { BOX_A } else { BOX_B }, k >= 20)]),
            greet: None,
        };
        let mut records = script.frames();
        for record in &mut records {
            if record.frame < 14
                && let Some(intent) = record.intent.as_mut()
            {
                intent.tracks[0].probability = None;
            }
        }
        records
    }

    #[test]
    fn a_switch_during_warm_up_carries_no_decision() {
        let case = scenario(WINDOW);
        let score = score_case(&case, &switch_in_warm_up(), PERIOD, true);
        assert_eq!(
            kinds(&score),
            vec![(Some(1), DecisionKind::FalseAlarm, false)]
        );
        assert_eq!(score.identity_switches.len(), 1);
        assert!(!score.identity_switches[0].decided);
        assert_eq!(score.identity_switches[0].frame, 6);
        // The approacher lost the track in its warm-up: never scored, so untested, and said.
        let approacher = &score.people[0];
        assert_eq!(
            (approacher.coverage.warming_up, approacher.coverage.scored),
            (6, 0)
        );
        assert!(approacher.untested && !score.people[1].untested);
        assert!(
            score.warnings.iter().any(|w| w
                == "person 0: untested: 0 of 40 frames scored (not in view 0, not tracked 34, warming up 6); a decision needs 7"),
            "{:?}",
            score.warnings
        );
    }

    #[test]
    fn untested_people_and_carried_decisions_reach_every_report_format() {
        // The warm-up switch's case: the approacher untested, the passer decided on; then a
        // handover on top, so the summary counts a carried decision too.
        let untested = score_case(&scenario(WINDOW), &switch_in_warm_up(), PERIOD, true);
        let carried = Script {
            tracks: Box::new(|k| vec![(1, if k < 15 { BOX_A } else { BOX_B }, k >= 5)]),
            greet: None,
        };
        let carried = score_case(&passers(), &without_intent(carried.frames()), PERIOD, true);
        let report = crate::reporting::report::Report::new(
            crate::reporting::report::RunSettings {
                suite: "constructed".to_owned(),
                mode: "lockstep".to_owned(),
                rule: hri_intent::DetectorConfig::default(),
                latency_frames: 0,
                model: "test double".to_owned(),
                perception: "fp32".to_owned(),
            },
            vec![untested, carried],
        );
        let summary = &report.summary;
        assert_eq!(
            (
                summary.untested_people,
                summary.identity_switches,
                summary.handover_decisions
            ),
            (1, 2, 1)
        );
        assert!(
            report
                .markdown()
                .contains("- constructed (not tested): person 0: untested: 0 of 40 frames scored"),
            "{}",
            report.markdown()
        );
        let junit = report.junit();
        assert!(
            junit.contains("<system-out>person 0: untested: 0 of 40 frames scored"),
            "{junit}"
        );
        assert_eq!(junit.matches("<testcase").count(), 2);
        assert_eq!(junit.matches("</testcase>").count(), 2);
        let html = crate::reporting::html::report(&report);
        assert!(html.contains("<h2>Not tested (1)</h2>"));
        assert!(html.contains("<tr><th>untested people</th><td>1</td></tr>"));
    }

    #[test]
    fn the_arm_must_greet_the_intending_person_in_time() {
        let case = scenario(WINDOW);
        // Greeting track 1 (person 0) from 1.8 s: 800 ms after the onset.
        let script = Script::decisions(vec![(14, 40)], vec![]).greet(18, 1);
        let score = score_case(&case, &script.frames(), PERIOD, true);
        assert!(score.passed, "{:?}", score.reasons);
        let person = &score.people[0];
        assert!((person.response_latency_ms.unwrap() - 800.0).abs() < 1e-6);
        // The greeting pose is reached when the arm stops (frame 23).
        assert!((person.greeting_latency_ms.unwrap() - 1300.0).abs() < 1e-6);
        // Greeting the passer's track: wrong person.
        let score = score_case(
            &case,
            &Script::decisions(vec![(14, 40)], vec![])
                .greet(18, 2)
                .frames(),
            PERIOD,
            true,
        );
        assert!(
            score
                .reasons
                .iter()
                .any(|r| r.contains("wrong person") && r.contains("person 1")),
            "{:?}",
            score.reasons
        );
        assert_eq!(score.people[0].response_latency_ms, None);
        // From frame 31: 2.1 s, after the 2 s deadline.
        let score = score_case(
            &case,
            &Script::decisions(vec![(14, 40)], vec![])
                .greet(31, 1)
                .frames(),
            PERIOD,
            true,
        );
        assert!(
            score
                .reasons
                .iter()
                .any(|r| r.contains("after its deadline"))
        );
        // "arrival" (2.5 s): 1.8 s passes, 2.6 s does not.
        let by_arrival =
            scenario("onset_window = [-0.5, \"arrival\"]\nresponse_within = \"arrival\"");
        let on_time = Script::decisions(vec![(14, 40)], vec![]).greet(18, 1);
        assert!(score_case(&by_arrival, &on_time.frames(), PERIOD, true).passed);
        let late = Script::decisions(vec![(14, 40)], vec![]).greet(26, 1);
        let score = score_case(&by_arrival, &late.frames(), PERIOD, true);
        assert!(
            score
                .reasons
                .iter()
                .any(|r| r.contains("after its deadline (arrival"))
        );
        // A decision after the arrival is late.
        let score = score_case(
            &by_arrival,
            &Script::decisions(vec![(26, 40)], vec![]).frames(),
            PERIOD,
            false,
        );
        assert!(score.people[0].late, "{:?}", score.reasons);
        // Never greeting fails, unless the response is not checked (a replay).
        let never = Script::decisions(vec![(14, 40)], vec![]);
        let score = score_case(&case, &never.frames(), PERIOD, true);
        assert!(score.reasons.iter().any(|r| r.contains("never started")));
        assert!(score_case(&case, &never.frames(), PERIOD, false).passed);
    }

    #[test]
    fn coverage_says_why_frames_are_not_scored_and_unseen_people_are_missed() {
        let case = scenario(WINDOW);
        // Person 0: out of view for frames 0–9, untracked for 10–14, warming up for 15–19.
        let mut records = Script::decisions(vec![], vec![]).frames();
        for record in &mut records {
            let k = record.frame;
            if k < 10 {
                record.truth[0].truth.bbox = None;
            }
            if let Some(intent) = record.intent.as_mut() {
                if k < 15 {
                    intent.tracks.retain(|t| t.track_id != 1);
                } else if k < 20 {
                    intent.tracks[0].probability = None;
                }
            }
        }
        let score = score_case(&case, &records, PERIOD, true);
        let coverage = score.people[0].coverage;
        assert_eq!(
            (
                coverage.frames,
                coverage.not_seen,
                coverage.not_tracked,
                coverage.warming_up,
                coverage.scored
            ),
            (40, 10, 5, 5, 20)
        );
        assert_eq!(score.traces[0].probabilities.iter().flatten().count(), 20);
        assert!(!score.people[0].untested && score.warnings.is_empty());
        // With the track only from frame 34: 6 scored frames, one fewer than a decision
        // needs: untested, and the case says so.
        for record in &mut records {
            if record.frame < 34
                && let Some(intent) = record.intent.as_mut()
            {
                intent.tracks.retain(|t| t.track_id != 1);
            }
        }
        let score = score_case(&case, &records, PERIOD, true);
        assert_eq!(score.people[0].coverage.scored, MIN_SCORED_FRAMES - 1);
        assert!(score.people[0].untested && !score.people[1].untested);
        assert_eq!(score.warnings.len(), 1);
        assert!(
            score.warnings[0].starts_with("person 0: untested: 6 of 40 frames scored"),
            "{:?}",
            score.warnings
        );
        assert!(score.reasons.iter().any(|r| r.contains("never detected")));
        // The passer, never decided, was right from their first frame.
        assert_eq!(score.people[1].time_to_correct_ms, Some(0.0));
    }

    #[test]
    fn a_person_never_seen_is_a_miss_and_judged_on_no_frame() {
        let case = scenario(WINDOW);
        let mut records = Script::decisions(vec![], vec![]).frames();
        for record in &mut records {
            record.truth[0].truth.bbox = None;
            if let Some(intent) = record.intent.as_mut() {
                intent.tracks.retain(|t| t.track_id != 1);
            }
        }
        let score = score_case(&case, &records, PERIOD, true);
        let person = &score.people[0];
        assert_eq!((person.coverage.not_seen, person.coverage.scored), (40, 0));
        assert!(person.tracks.is_empty() && !person.detected && !person.late);
        assert!(
            score
                .reasons
                .iter()
                .any(|r| r == "person 0: intent never detected"),
            "{:?}",
            score.reasons
        );
    }

    #[test]
    fn time_to_correct_is_when_the_decision_holds_for_good() {
        let case = scenario(WINDOW);
        // Decided 1.5–2.0 s, dropped, decided again from 2.5 s to the end: correct for good
        // from 2.5 s, 1.5 s after the onset.
        let script = Script::decisions(vec![(15, 20), (25, 40)], vec![(30, 33)]).greet(16, 1);
        let score = score_case(&case, &script.frames(), PERIOD, true);
        assert!((score.people[0].time_to_correct_ms.unwrap() - 1500.0).abs() < 1e-6);
        // The passer's last false alarm ends at 3.3 s: right for good from there.
        assert!((score.people[1].time_to_correct_ms.unwrap() - 3300.0).abs() < 1e-6);
    }
}
