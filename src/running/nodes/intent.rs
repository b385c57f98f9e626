//! Intent node: `perception/people` → `intent/state`, one model stream and one online detector
//! per track.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::thread::JoinHandle;

use hri_intent::features::FEATURE_DIM;
use hri_intent::{DetectorConfig, IntentStream, OnlineDetector, TrainedModel, warm_up};

use super::{Link, NodeContext, Participant, decode, serve, serve_failed, spawn_named};
use crate::error::{Context, Error, Result};
use crate::running::onnx_intent::{OnnxIntent, OnnxStream};
use crate::running::timeline::Point;
use crate::wire::topics::{
    INTENT_STATE, IntentMessage, NODE_READY, NODE_STATUS, PERCEPTION_PEOPLE, PeopleMessage,
    RUN_CONTROL, TrackIntent, WIRE_VERSION,
};

/// The intent node's topics.
pub(super) const PARTICIPANT: Participant = Participant {
    name: "intent",
    subscribes: &[PERCEPTION_PEOPLE, RUN_CONTROL],
    publishes: &[INTENT_STATE, NODE_READY, NODE_STATUS],
};

/// The model an intent node runs: a burn model folder, or an ONNX file (`*.onnx`).
enum Backend {
    Burn(Box<TrainedModel>),
    Onnx(OnnxIntent),
}

enum Stream {
    Burn(IntentStream),
    Onnx(OnnxStream),
}

/// One track's model stream, detector and age.
struct TrackState {
    stream: Stream,
    detector: OnlineDetector,
    /// Frames seen so far.
    frames: usize,
}

/// The intent node's logic: the model (a burn folder or an `*.onnx` file), one stream and one
/// online detector per track id. The node, `replay` and `tune --oracle` all run it.
///
/// A frame's probability is the model's output for the window of T frames ending at it; a
/// track's first T − 1 frames have none ([`hri_intent::warm_up`]) and never count toward a
/// decision (a person seen for a moment gives the model too little motion to read).
pub struct IntentTask {
    backend: Backend,
    detector: DetectorConfig,
    tracks: BTreeMap<u32, TrackState>,
}

impl IntentTask {
    /// Loads the model at `path` with the decision rule `detector`.
    pub fn load(path: &Path, detector: DetectorConfig) -> Result<Self> {
        detector.validate()?;
        let backend = if path.extension().is_some_and(|e| e == "onnx") {
            Backend::Onnx(OnnxIntent::load(path)?)
        } else {
            Backend::Burn(Box::new(
                TrainedModel::load(path)
                    .with_context(|| format!("intent model {}", path.display()))?,
            ))
        };
        Ok(Self {
            backend,
            detector,
            tracks: BTreeMap::new(),
        })
    }

    /// The decision rule.
    #[must_use]
    pub fn detector(&self) -> DetectorConfig {
        self.detector
    }

    /// Forgets every track (a new case).
    pub fn reset(&mut self) {
        self.tracks.clear();
    }

    /// One frame of one track: its features and box in, its intent state out.
    pub fn update_track(
        &mut self,
        track_id: u32,
        features: &[f32; FEATURE_DIM],
        bbox: [f32; 4],
    ) -> Result<TrackIntent> {
        let track = match self.tracks.entry(track_id) {
            std::collections::btree_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::btree_map::Entry::Vacant(e) => {
                let stream = match &self.backend {
                    Backend::Burn(model) => Stream::Burn(IntentStream::new(model)),
                    Backend::Onnx(_) => Stream::Onnx(OnnxStream::default()),
                };
                e.insert(TrackState {
                    stream,
                    detector: OnlineDetector::new(self.detector)?,
                    frames: 0,
                })
            }
        };
        track.frames += 1;
        let output = match (&mut self.backend, &mut track.stream) {
            (Backend::Burn(model), Stream::Burn(s)) => f64::from(s.push(model, features)?),
            (Backend::Onnx(model), Stream::Onnx(s)) => s.push(model, features, bbox)?,
            _ => return Err(Error::node("intent", "stream and model kinds differ")),
        };
        let probability =
            warm_up::has_full_window(track.frames, self.detector.window).then_some(output);
        let state = track.detector.update_frame(probability);
        Ok(TrackIntent {
            track_id,
            probability,
            run: state.run,
            decided: state.decided,
            first_decision: state.onset,
            bbox,
        })
    }

    /// One frame's people in, one intent state per person out.
    pub fn step(&mut self, people: &PeopleMessage) -> Result<IntentMessage> {
        let mut tracks = Vec::with_capacity(people.people.len());
        for person in &people.people {
            tracks.push(self.update_track(person.track_id, &person.features, person.bbox)?);
        }
        Ok(IntentMessage {
            version: WIRE_VERSION,
            frame: people.frame,
            tau: self.detector.tau,
            k_run: self.detector.k_run,
            tracks,
        })
    }
}

/// Starts the intent node (thread `intent`).
pub fn spawn_intent(
    context: NodeContext,
    model_path: PathBuf,
    detector: DetectorConfig,
) -> Result<JoinHandle<Result<()>>> {
    let link = Link::new(context, PARTICIPANT);
    spawn_named("intent", move || {
        let task = match IntentTask::load(&model_path, detector) {
            Ok(t) => std::cell::RefCell::new(t),
            Err(error) => return serve_failed(&link, error),
        };
        serve(
            &link,
            PERCEPTION_PEOPLE,
            || task.borrow_mut().reset(),
            |bytes| {
                let people: PeopleMessage = decode(PERCEPTION_PEOPLE, bytes)?;
                link.mark(Point::IntentStart, people.frame);
                let intent = task.borrow_mut().step(&people)?;
                link.put_json(INTENT_STATE, &intent)?;
                link.mark(Point::IntentPublished, people.frame);
                Ok(())
            },
        )
    })
}
