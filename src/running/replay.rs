//! Replaying a trace: the recorded frames through the perception and intent nodes' logic again
//! (a new model against an old trace), scored against the recorded truth. The arm is not
//! rerun, so the arm-response criterion is left out of a replay's pass/fail.

use std::path::Path;

use hri_intent::DetectorConfig;
use indicatif::ProgressBar;

use crate::error::Result;
use crate::reporting::report::{Report, RunSettings};
use crate::reporting::score::{FrameRecord, score_case};
use crate::running::nodes::{IntentTask, PerceptionTask};
use crate::running::quantized::PerceptionSettings;
use crate::wire::topics::{CAMERA_IMAGE, FrameHeader, INTENT_STATE, PERCEPTION_PEOPLE};
use crate::wire::trace::{Trace, TraceCheck, TraceClock, read_trace_recovering};

/// Replays `trace` with `model`, `detector` and perception set up by `perception_settings`
/// (the recorded frames are perceived again); `record` writes what the nodes say again (the
/// case, truth, frames, people and intent of every frame) as a new trace. A trace cut short
/// (a crashed run) is replayed as far as it goes: the case it was cut in fails with a reason
/// that says so, and the check says what was lost.
pub fn replay(
    trace: &Path,
    model: &Path,
    detector: DetectorConfig,
    perception_settings: &PerceptionSettings,
    record: Option<&Path>,
    progress: &ProgressBar,
) -> Result<(Report, TraceCheck)> {
    let (recorded, check) = read_trace_recovering(trace)?;
    let mut intent = IntentTask::load(model, detector)?;
    let mut perception = PerceptionTask::new(&perception_settings.config(progress)?)?;
    // The new trace counts its times as the recording did: from zero, or from a real epoch.
    let clock = if recorded.first().is_some_and(|c| c.start_ns == 0) {
        TraceClock::Sim
    } else {
        TraceClock::RunStart
    };
    let mut out = match record {
        Some(path) => Some(Trace::create(path)?.with_clock(clock)),
        None => None,
    };
    progress.set_length(recorded.iter().map(|c| c.images.len() as u64).sum());
    let mut scores = Vec::new();
    for recorded in &recorded {
        perception.reset();
        intent.reset();
        if let Some(out) = out.as_mut() {
            let case = serde_json::to_vec(&recorded.case)
                .map_err(|e| crate::error::Error::bad_message(crate::wire::topics::RUN_CASE, e))?;
            out.record(crate::wire::topics::RUN_CASE, &case, 0)?;
        }
        let mut records = Vec::new();
        for (frame_index, (time_ns, frame)) in recorded.images.iter().enumerate() {
            let Some(truth) = recorded.truth.get(time_ns) else {
                continue;
            };
            let header = FrameHeader {
                frame: frame_index as u64,
                time_ns: *time_ns,
                width: frame.width,
                height: frame.height,
            };
            let people = perception.step(&header, frame)?;
            let message = intent.step(&people)?;
            if let Some(out) = out.as_mut() {
                out.record(crate::wire::topics::TRUTH_PEOPLE, &json(truth)?, *time_ns)?;
                out.record(
                    CAMERA_IMAGE,
                    &crate::wire::topics::encode_frame(&header, &frame.rgb),
                    *time_ns,
                )?;
                out.record(PERCEPTION_PEOPLE, &json(&people)?, *time_ns)?;
                out.record(INTENT_STATE, &json(&message)?, *time_ns)?;
            }
            records.push(FrameRecord {
                frame: frame_index as u64,
                time: truth.time,
                truth: truth.people.clone(),
                features: people
                    .people
                    .iter()
                    .map(|p| (p.track_id, p.features))
                    .collect(),
                intent: Some(message),
                command: None,
                arm_moving: false,
                compute_ms: None,
            });
            progress.inc(1);
        }
        let period = 1.0 / recorded.case.camera.rate;
        let mut score = score_case(&recorded.case, &records, period, false);
        let expected = recorded.case.frame_count();
        if (records.len() as u64) < expected {
            score.passed = false;
            score.reasons.insert(
                0,
                format!(
                    "the trace holds {} of the case's {expected} frames{}: scored on those",
                    records.len(),
                    if check.lost.is_some() {
                        " (cut short)"
                    } else {
                        ""
                    }
                ),
            );
        }
        scores.push(score);
    }
    if let Some(out) = out.as_mut() {
        out.finish()?;
    }
    let report = Report::new(
        RunSettings {
            suite: format!("replay of {}", trace.display()),
            mode: "replay".to_owned(),
            rule: detector,
            latency_frames: 0,
            model: model.display().to_string(),
            perception: perception_settings.label(),
        },
        scores,
    );
    Ok((report, check))
}

/// JSON bytes of a message the replay records.
fn json<T: serde::Serialize>(message: &T) -> Result<Vec<u8>> {
    serde_json::to_vec(message)
        .map_err(|e| crate::error::Error::invalid("replayed message", e.to_string()))
}
