//! What a detector said, frame by frame, recorded once per model: per case the truth and every
//! track's box and probability ([`CaseStream`]). Three sources ([`TraceSource`]): a
//! full-perception run of the suite, recorded as an MCAP trace (the default); a trace the user
//! recorded (`run --record`, an external intent node's too); or the oracle (truth + noise
//! through the intent node's logic), a cheap pre-filter. Each setting of the sweep is then
//! scored on the streams by the scorer `run` uses ([`CaseStream::score`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use hri_intent::{DetectorConfig, OnlineDetector, warm_up};
use hri_scenarios::Case;
use hri_sim::LabelledTruth;
use indicatif::ProgressBar;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::models::dataset::oracle_frames_steering;
use crate::reporting::score::{FrameRecord, ScenarioScore, score_case};
use crate::running::nodes::IntentTask;
use crate::running::nodes::{ArmConfig, ArmController};
use crate::running::runner::{arm_state, camera_info};
use crate::running::suite::{SuiteOptions, run_suite};
use crate::wire::digest::Digest;
use crate::wire::topics::{IntentMessage, TrackIntent, WIRE_VERSION};
use crate::wire::trace::read_trace_without_images;

/// One track in one frame: where it was and the probability the intent node gave it (`None`
/// in its warm-up).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StreamTrack {
    /// Perception track id.
    pub track_id: u32,
    /// Box, px.
    pub bbox: [f32; 4],
    /// Intent probability.
    pub probability: Option<f64>,
}

/// One frame: its truth and the intent node's tracks.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StreamFrame {
    /// Frame index.
    pub frame: u64,
    /// Sim time, s.
    pub time: f64,
    /// Truth of every person in the scene (the scorer's, never the detector's).
    pub truth: Vec<LabelledTruth>,
    /// The intent node's tracks; `None` when it did not answer this frame.
    pub tracks: Option<Vec<StreamTrack>>,
}

/// One case's frames as the intent node saw them.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CaseStream {
    /// The case.
    pub case: Case,
    /// Its frames, in order.
    pub frames: Vec<StreamFrame>,
}

impl CaseStream {
    /// Seconds per frame.
    #[must_use]
    pub fn frame_period(&self) -> f64 {
        1.0 / self.case.camera.rate
    }

    /// The fewest frames a track had seen when its first probability came: the window the
    /// stream was recorded with (`None` without any probability).
    #[must_use]
    pub fn recorded_window(&self) -> Option<usize> {
        let mut seen: BTreeMap<u32, usize> = BTreeMap::new();
        let mut window: Option<usize> = None;
        let mut first_found: std::collections::BTreeSet<u32> = Default::default();
        for track in self
            .frames
            .iter()
            .filter_map(|f| f.tracks.as_ref())
            .flatten()
        {
            let count = seen.entry(track.track_id).or_default();
            *count += 1;
            if track.probability.is_some() && first_found.insert(track.track_id) {
                window = Some(window.map_or(*count, |w| w.min(*count)));
            }
        }
        window
    }

    /// The case scored under `setting` exactly as `replay` of the same frames with that
    /// detector scores it: each track's decision rule rerun on its probabilities (a track's
    /// first `window − 1` frames have none), then [`score_case`]. The arm's response is not
    /// part of it, as in a replay: the arm is not rerun. Fails on a setting the intent node
    /// would refuse.
    pub fn score(&self, setting: DetectorConfig) -> Result<ScenarioScore> {
        let fresh = OnlineDetector::new(setting)?;
        let mut tracks: BTreeMap<u32, (usize, OnlineDetector)> = BTreeMap::new();
        let records: Vec<FrameRecord> = self
            .frames
            .iter()
            .map(|frame| FrameRecord {
                frame: frame.frame,
                time: frame.time,
                truth: frame.truth.clone(),
                intent: frame.tracks.as_ref().map(|frame_tracks| IntentMessage {
                    version: WIRE_VERSION,
                    frame: frame.frame,
                    tau: setting.tau,
                    k_run: setting.k_run,
                    tracks: frame_tracks
                        .iter()
                        .map(|track| {
                            let (seen, detector) = tracks
                                .entry(track.track_id)
                                .or_insert_with(|| (0, fresh.clone()));
                            *seen += 1;
                            let probability = track
                                .probability
                                .filter(|_| warm_up::has_full_window(*seen, setting.window));
                            let state = detector.update_frame(probability);
                            TrackIntent {
                                track_id: track.track_id,
                                probability,
                                run: state.run,
                                decided: state.decided,
                                first_decision: state.onset,
                                bbox: track.bbox,
                            }
                        })
                        .collect(),
                }),
                command: None,
                arm_moving: false,
                features: Vec::new(),
                compute_ms: None,
            })
            .collect();
        Ok(score_case(&self.case, &records, self.frame_period(), false))
    }
}

/// Where the streams come from.
#[derive(Debug, Clone)]
pub enum TraceSource {
    /// Full runs of the suite (rendering, perception, intent and arm over the bus), recorded
    /// as an MCAP trace at `trace`; the model and settings are the options', except that the
    /// arm keeps the camera on the most likely person but never greets: the camera rides on
    /// the arm, so a greeting would make the frames after it depend on the recording's
    /// detector. Each setting's verdicts are then those of `run --no-greet --detector`.
    Suite {
        /// How to run the suite.
        options: Box<SuiteOptions>,
        /// Where the trace goes (kept: it opens in Foxglove and replays).
        trace: PathBuf,
    },
    /// Traces recorded before, by `run --record` or `replay --record`: their cases are the
    /// ones they hold, in order, their probabilities those of whatever intent node ran.
    Recorded(Vec<PathBuf>),
    /// The oracle: the sim's truth keypoints with this noise (fraction of the box height),
    /// through the intent node's logic with the given model. A pre-filter: no rendering, no
    /// perception, so its figures are not what `run` gives.
    Oracle {
        /// The intent model.
        model: PathBuf,
        /// Keypoint noise.
        noise: f64,
        /// With a decision rule, the arm controller turns the camera as in a full run,
        /// reacting to the oracle's decisions under that rule; without, the camera stays where
        /// each case starts it.
        arm: Option<DetectorConfig>,
    },
}

impl TraceSource {
    /// What the streams are, in words, for the report.
    #[must_use]
    pub fn describe(&self) -> String {
        match self {
            Self::Suite { options, .. } => format!(
                "full-perception runs ({} mode, latency {} frames, the arm tracking but never greeting, as `run --no-greet`; with greetings, a run's camera moves after its first one, so its later verdicts may differ)",
                options.mode.as_str(),
                options.latency_frames
            ),
            Self::Recorded(paths) => format!(
                "the recorded trace{} {}",
                if paths.len() == 1 { "" } else { "s" },
                paths
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            Self::Oracle { noise, .. } => format!(
                "oracle traces (truth keypoints, noise {noise}): a pre-filter, not what `run` gives"
            ),
        }
    }

    /// Whether the figures are the oracle's pre-filter.
    #[must_use]
    pub fn is_oracle(&self) -> bool {
        matches!(self, Self::Oracle { .. })
    }

    /// The traces the streams are read from, in order (what `replay` checks against); none
    /// for the oracle.
    #[must_use]
    pub fn traces(&self) -> Vec<&Path> {
        match self {
            Self::Suite { trace, .. } => vec![trace.as_path()],
            Self::Recorded(paths) => paths.iter().map(PathBuf::as_path).collect(),
            Self::Oracle { .. } => Vec::new(),
        }
    }

    fn cache_key(&self, cases: &[Case]) -> Result<String> {
        let mut digest = Digest::new();
        let cases_json =
            serde_json::to_vec(cases).map_err(|e| Error::invalid("cases", e.to_string()))?;
        digest.update_bytes(&cases_json);
        let canonical = |p: &Path| {
            std::fs::canonicalize(p)
                .unwrap_or_else(|_| p.to_path_buf())
                .display()
                .to_string()
        };
        Ok(match self {
            Self::Suite { options, .. } => format!(
                "suite greet=false mode={} latency={} model={} perception={} cases={:016x}",
                options.mode.as_str(),
                options.latency_frames,
                canonical(&options.model),
                options.perception.label(),
                digest.value()
            ),
            Self::Recorded(paths) => format!(
                "traces {}",
                paths
                    .iter()
                    .map(|p| canonical(p))
                    .collect::<Vec<_>>()
                    .join(" ")
            ),
            Self::Oracle { model, noise, arm } => format!(
                "oracle noise={noise} arm={arm:?} model={} cases={:016x}",
                canonical(model),
                digest.value()
            ),
        })
    }
}

#[derive(Debug, Serialize, Deserialize)]
struct StreamCache {
    key: String,
    streams: Vec<CaseStream>,
}

/// Every case's stream over `cases` (ignored for a recorded trace, which holds its own), reusing
/// `cache` when it was written for the same cases, model and source; the flag says whether it
/// did.
pub fn case_streams(
    cases: &[Case],
    source: &TraceSource,
    cache: Option<&Path>,
    progress: &ProgressBar,
) -> Result<(Vec<CaseStream>, bool)> {
    let key = source.cache_key(cases)?;
    if let Some(cache) = cache
        && let Ok(bytes) = std::fs::read(cache)
        && let Ok(cached) = serde_json::from_slice::<StreamCache>(&bytes)
        && cached.key == key
        && source.traces().iter().all(|p| p.exists())
    {
        return Ok((cached.streams, true));
    }
    let streams = match source {
        TraceSource::Suite { options, trace } => {
            let mut options = SuiteOptions {
                record: Some(trace.clone()),
                jobs: 1,
                ..(**options).clone()
            };
            options.arm.greet = false;
            run_suite("tune", cases, &options, progress)?;
            trace_streams(trace)?
        }
        TraceSource::Recorded(traces) => {
            let mut streams = Vec::new();
            for trace in traces {
                streams.extend(trace_streams(trace)?);
            }
            streams
        }
        TraceSource::Oracle { model, noise, arm } => {
            oracle_streams(cases, model, *noise, *arm, progress)?
        }
    };
    if let Some(cache) = cache {
        let bytes = serde_json::to_vec(&StreamCache {
            key,
            streams: streams.clone(),
        })
        .map_err(|e| Error::invalid("streams", e.to_string()))?;
        crate::error::write(cache, bytes)?;
    }
    Ok((streams, false))
}

/// The streams of every case in a trace, which must be complete.
pub fn trace_streams(path: &Path) -> Result<Vec<CaseStream>> {
    let (recorded, check) = read_trace_without_images(path)?;
    let mut streams = Vec::with_capacity(recorded.len());
    for recorded in recorded {
        let expected = recorded.case.frame_count();
        let frames: Vec<StreamFrame> = recorded
            .truth
            .into_values()
            .map(|truth| StreamFrame {
                frame: truth.frame,
                time: truth.time,
                tracks: recorded.intent.get(&truth.frame).map(|intent| {
                    intent
                        .tracks
                        .iter()
                        .map(|t| StreamTrack {
                            track_id: t.track_id,
                            bbox: t.bbox,
                            probability: t.probability,
                        })
                        .collect()
                }),
                truth: truth.people,
            })
            .collect();
        if (frames.len() as u64) < expected {
            return Err(Error::bad_file(
                path,
                format!(
                    "case {} holds {} of its {expected} frames{}: tuning needs whole cases (record them again)",
                    recorded.case.name,
                    frames.len(),
                    check
                        .lost
                        .as_ref()
                        .map_or(String::new(), |lost| format!(" ({lost})"))
                ),
            ));
        }
        streams.push(CaseStream {
            case: recorded.case,
            frames,
        });
    }
    Ok(streams)
}

/// Oracle streams: one track per person in view (its id the person's, its box the truth's),
/// through the intent node's logic with `model`; with `arm`, the arm controller's logic turns
/// the camera as the arm node would, on these decisions.
fn oracle_streams(
    cases: &[Case],
    model: &Path,
    noise: f64,
    arm: Option<DetectorConfig>,
    progress: &ProgressBar,
) -> Result<Vec<CaseStream>> {
    // The streams keep only the probabilities; the rule matters for the arm's reactions.
    let mut task = IntentTask::load(model, arm.unwrap_or_default())?;
    let mut controller = ArmController::new(ArmConfig::default())?;
    let mut streams: Vec<CaseStream> = cases
        .iter()
        .map(|case| CaseStream {
            case: case.clone(),
            frames: Vec::new(),
        })
        .collect();
    let mut current = usize::MAX;
    oracle_frames_steering(
        cases,
        noise,
        progress,
        |case, observation, world, features| {
            if case != current {
                task.reset();
                controller.reset();
                current = case;
            }
            let mut tracks = Vec::new();
            for (person, features) in observation.truth.iter().zip(features) {
                if let (Some(features), Some(bbox)) = (features, person.truth.bbox) {
                    tracks.push(task.update_track(person.id, features, bbox.map(|v| v as f32))?);
                }
            }
            streams[case].frames.push(StreamFrame {
                frame: observation.frame,
                time: observation.time,
                truth: observation.truth.clone(),
                tracks: Some(
                    tracks
                        .iter()
                        .map(|t| StreamTrack {
                            track_id: t.track_id,
                            bbox: t.bbox,
                            probability: t.probability,
                        })
                        .collect(),
                ),
            });
            if arm.is_none() {
                return Ok(None);
            }
            let intent = IntentMessage {
                version: WIRE_VERSION,
                frame: observation.frame,
                tau: task.detector().tau,
                k_run: task.detector().k_run,
                tracks,
            };
            let camera = camera_info(observation.frame, observation);
            let state = arm_state(observation.frame, observation, world)?;
            Ok(controller
                .step(&intent, Some(&camera), Some(&state))
                .targets)
        },
    )?;
    Ok(streams)
}
