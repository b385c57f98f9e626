//! The whole perception pass: pose → head regions → faces → emotion → features → track ids.

use std::path::PathBuf;
use std::time::Instant;

use hri_intent::features::{EMOTION_DIM, FEATURE_DIM, POSE_DIM, pose_features};
use serde::{Deserialize, Serialize};

use crate::face::{EmotionNet, Face, FaceDetector};
use crate::image::{Frame, iou};
use crate::pose::{MoveNet, PoseDetection, PoseEstimator, PoseFormat, YoloPose};
use crate::runtime::{RuntimeConfig, default_models_dir};
use crate::track::{Tracker, TrackerConfig};
use crate::{PerceptionError, Result};

/// The emotion vector of a person whose face was not found: uniform over the seven classes
/// (no evidence either way), flagged by [`FaceStatus::NotFound`].
pub const NO_FACE_EMOTION: [f32; EMOTION_DIM] = [1.0 / 7.0; EMOTION_DIM];

/// Whether a person's emotion came from a face.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaceStatus {
    /// A face was found in the head region; the emotion is the network's.
    Found,
    /// No head keypoint was confident enough to look for a face.
    NoHead,
    /// The head region held no face (turned away, too small, occluded).
    NotFound,
}

/// Milliseconds spent per stage on the last frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimings {
    /// Pose network and decoding.
    pub pose_ms: f64,
    /// BlazeFace over every head region.
    pub face_ms: f64,
    /// The emotion batch.
    pub emotion_ms: f64,
    /// Feature vectors.
    pub features_ms: f64,
    /// Track assignment.
    pub tracking_ms: f64,
}

impl StageTimings {
    /// Sum of the stages.
    #[must_use]
    pub fn total_ms(&self) -> f64 {
        self.pose_ms + self.face_ms + self.emotion_ms + self.features_ms + self.tracking_ms
    }
}

/// One tracked person in one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PersonObservation {
    /// Stable id across frames (from 1).
    pub track_id: u32,
    /// `[x, y, w, h]` in pixels.
    #[serde(rename = "box")]
    pub bbox: [f32; 4],
    /// Person score.
    pub score: f32,
    /// COCO-17 `[x, y, confidence]` in pixels.
    pub keypoints: [[f32; 3]; 17],
    /// The face, if found.
    pub face: Option<Face>,
    /// Where the emotion came from.
    pub face_status: FaceStatus,
    /// Emotion probabilities, DeepFace's order ([`NO_FACE_EMOTION`] without a face).
    pub emotion: [f32; EMOTION_DIM],
    /// The paper's 58 raw features: box-normalised keypoints with confidences, then emotion.
    /// Not yet z-normalised: that uses the statistics stored with the intent model.
    #[serde(with = "serde_feature_array")]
    pub features: [f32; FEATURE_DIM],
}

mod serde_feature_array {
    use hri_intent::features::FEATURE_DIM;
    use serde::{Deserialize, Deserializer, Serializer, de::Error};

    pub fn serialize<S: Serializer>(v: &[f32; FEATURE_DIM], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f32; FEATURE_DIM], D::Error> {
        let values = Vec::<f32>::deserialize(d)?;
        values.try_into().map_err(|v: Vec<f32>| {
            D::Error::custom(format!("expected 58 features, got {}", v.len()))
        })
    }
}

impl serde::Serialize for Face {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("Face", 2)?;
        st.serialize_field("box", &self.bbox)?;
        st.serialize_field("score", &self.score)?;
        st.end()
    }
}

impl<'de> serde::Deserialize<'de> for Face {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        #[derive(Deserialize)]
        struct Wire {
            #[serde(rename = "box")]
            bbox: [f32; 4],
            score: f32,
        }
        let wire = Wire::deserialize(d)?;
        Ok(Face {
            bbox: wire.bbox,
            score: wire.score,
        })
    }
}

/// What the perception pass loads and how it runs.
#[derive(Debug, Clone, PartialEq)]
pub struct PerceptionConfig {
    /// Runtime library, threads, spinning.
    pub runtime: RuntimeConfig,
    /// Pose model file.
    pub pose_model: PathBuf,
    /// Pose model output format.
    pub pose_format: PoseFormat,
    /// Pose input side: MoveNet's long side (multiple of 32, 256–512; the short side follows
    /// the frame), YOLOv8's square.
    pub pose_input: usize,
    /// People below this score are dropped.
    pub min_person_score: f32,
    /// BlazeFace model file.
    pub face_model: PathBuf,
    /// Emotion model file.
    pub emotion_model: PathBuf,
    /// Tracker settings.
    pub tracker: TrackerConfig,
}

impl Default for PerceptionConfig {
    fn default() -> Self {
        let models = default_models_dir();
        Self {
            runtime: RuntimeConfig::default(),
            pose_model: models.join("movenet-multipose.onnx"),
            pose_format: PoseFormat::MoveNet,
            pose_input: 256,
            min_person_score: 0.2,
            face_model: models.join("blazeface.onnx"),
            emotion_model: models.join("emotion.onnx"),
            tracker: TrackerConfig::default(),
        }
    }
}

/// Head keypoints (nose, eyes, ears) confident enough to place a face search.
const HEAD_POINTS: [usize; 5] = [0, 1, 2, 3, 4];
const HEAD_MIN_CONFIDENCE: f32 = 0.3;

/// The square face-search region of a person, `[x, y, side]`: centred on the mean of the
/// confident head keypoints, four head sizes wide, where the head size is the largest spread
/// of those points or 8 % of the box height, whichever is larger. `None` without a head point.
#[must_use]
pub fn head_region(person: &PoseDetection) -> Option<[f32; 3]> {
    let points: Vec<[f32; 3]> = HEAD_POINTS
        .iter()
        .map(|&k| person.keypoints[k])
        .filter(|p| p[2] >= HEAD_MIN_CONFIDENCE)
        .collect();
    if points.is_empty() {
        return None;
    }
    let n = points.len() as f32;
    let cx = points.iter().map(|p| p[0]).sum::<f32>() / n;
    let cy = points.iter().map(|p| p[1]).sum::<f32>() / n;
    let mut spread: f32 = 0.0;
    for a in &points {
        for b in &points {
            spread = spread.max(((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt());
        }
    }
    let head = spread.max(0.08 * person.bbox[3]).max(8.0);
    let side = 4.0 * head;
    Some([cx - side / 2.0, cy - side / 2.0, side])
}

/// Pose, faces, emotion, features and tracking for a camera's frames: a [`PoseStage`] then a
/// [`PersonStage`]. [`Perception::into_stages`] splits them so that a caller can run the pose
/// network on the next frame while the person stage still works on this one; each frame's
/// result is the same either way.
pub struct Perception {
    pose: PoseStage,
    people: PersonStage,
    timings: StageTimings,
}

impl std::fmt::Debug for Perception {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Perception")
            .field("pose", &self.pose.estimator.name())
            .field("timings", &self.timings)
            .finish_non_exhaustive()
    }
}

impl Perception {
    /// Loads the runtime and the three networks.
    pub fn new(config: &PerceptionConfig) -> Result<Self> {
        if !(0.0..=1.0).contains(&config.min_person_score) {
            return Err(PerceptionError::InvalidConfig {
                what: "min_person_score",
                reason: format!("{}: expected 0..=1", config.min_person_score),
            });
        }
        let estimator: Box<dyn PoseEstimator> = match config.pose_format {
            PoseFormat::MoveNet => {
                let mut net =
                    MoveNet::load(&config.runtime, &config.pose_model, config.pose_input)?;
                net.min_score = config.min_person_score;
                Box::new(net)
            }
            PoseFormat::Yolov8 => {
                let mut net =
                    YoloPose::load(&config.runtime, &config.pose_model, config.pose_input)?;
                net.min_score = config.min_person_score;
                Box::new(net)
            }
        };
        Ok(Self {
            pose: PoseStage { estimator },
            people: PersonStage {
                faces: FaceDetector::load(&config.runtime, &config.face_model)?,
                emotion: EmotionNet::load(&config.runtime, &config.emotion_model)?,
                tracker: Tracker::new(config.tracker),
            },
            timings: StageTimings::default(),
        })
    }

    /// Stage timings of the last [`Perception::process`] call.
    #[must_use]
    pub fn timings(&self) -> StageTimings {
        self.timings
    }

    /// Forgets the tracks (start of a new sequence).
    pub fn reset(&mut self) {
        self.people.reset();
    }

    /// Everything about the people in one frame, in detection order.
    pub fn process(&mut self, frame: &Frame) -> Result<Vec<PersonObservation>> {
        let poses = self.pose.estimate(frame)?;
        let (observations, timings) = self.people.process(frame, poses)?;
        self.timings = timings;
        Ok(observations)
    }

    /// The two stages, to run on two threads (frames must reach the person stage in order).
    #[must_use]
    pub fn into_stages(self) -> (PoseStage, PersonStage) {
        (self.pose, self.people)
    }
}

/// The poses of one frame and the time the pose network took.
#[derive(Debug, Clone, PartialEq)]
pub struct FramePoses {
    /// People found, best score first.
    pub people: Vec<PoseDetection>,
    /// Milliseconds of the pose stage.
    pub pose_ms: f64,
}

/// The first stage of [`Perception`]: the pose network and its decoding.
pub struct PoseStage {
    estimator: Box<dyn PoseEstimator>,
}

impl std::fmt::Debug for PoseStage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PoseStage")
            .field("pose", &self.estimator.name())
            .finish()
    }
}

impl PoseStage {
    /// The people in `frame` and their keypoints.
    pub fn estimate(&mut self, frame: &Frame) -> Result<FramePoses> {
        let start = Instant::now();
        let people = self.estimator.estimate(frame)?;
        Ok(FramePoses {
            people,
            pose_ms: ms_since(start),
        })
    }
}

/// The second stage of [`Perception`]: faces in the head regions, emotion, features and track
/// ids. It keeps the tracks, so it must see a sequence's frames in order.
#[derive(Debug)]
pub struct PersonStage {
    faces: FaceDetector,
    emotion: EmotionNet,
    tracker: Tracker,
}

impl PersonStage {
    /// Forgets the tracks (start of a new sequence).
    pub fn reset(&mut self) {
        self.tracker.reset();
    }

    /// Everything about the people of `poses`, found in `frame`, in detection order, and the
    /// time of every stage (the pose stage's from `poses`).
    pub fn process(
        &mut self,
        frame: &Frame,
        poses: FramePoses,
    ) -> Result<(Vec<PersonObservation>, StageTimings)> {
        let FramePoses { people, pose_ms } = poses;
        let mut timings = StageTimings {
            pose_ms,
            ..StageTimings::default()
        };
        let start = Instant::now();
        let mut faces: Vec<(Option<Face>, FaceStatus)> = Vec::with_capacity(people.len());
        for person in &people {
            faces.push(match head_region(person) {
                None => (None, FaceStatus::NoHead),
                Some(region) => match self.faces.detect_in(frame, region)?.first() {
                    Some(face) => (Some(*face), FaceStatus::Found),
                    None => (None, FaceStatus::NotFound),
                },
            });
        }
        // Each face belongs to at most one person: where two head regions saw the same face,
        // the person whose nose is nearer its centre keeps it.
        for a in 0..faces.len() {
            for b in a + 1..faces.len() {
                if let (Some(fa), Some(fb)) = (faces[a].0, faces[b].0)
                    && iou(fa.bbox, fb.bbox) > 0.5
                {
                    let distance = |p: &PoseDetection, f: &Face| {
                        let (cx, cy) = (f.bbox[0] + f.bbox[2] / 2.0, f.bbox[1] + f.bbox[3] / 2.0);
                        (p.keypoints[0][0] - cx).powi(2) + (p.keypoints[0][1] - cy).powi(2)
                    };
                    let loser = if distance(&people[a], &fa) <= distance(&people[b], &fb) {
                        b
                    } else {
                        a
                    };
                    faces[loser] = (None, FaceStatus::NotFound);
                }
            }
        }
        timings.face_ms = ms_since(start);

        let start = Instant::now();
        let boxes: Vec<[f32; 4]> = faces.iter().filter_map(|f| f.0.map(|f| f.bbox)).collect();
        let mut emotions = self.emotion.classify(frame, &boxes)?.into_iter();
        timings.emotion_ms = ms_since(start);

        let start = Instant::now();
        let mut observations = Vec::with_capacity(people.len());
        for (person, (face, face_status)) in people.iter().zip(&faces) {
            let emotion = if face.is_some() {
                emotions.next().unwrap_or(NO_FACE_EMOTION)
            } else {
                NO_FACE_EMOTION
            };
            let mut features = [0.0; FEATURE_DIM];
            features[..POSE_DIM].copy_from_slice(&pose_features(&person.keypoints, person.bbox));
            features[POSE_DIM..].copy_from_slice(&emotion);
            observations.push(PersonObservation {
                track_id: 0,
                bbox: person.bbox,
                score: person.score,
                keypoints: person.keypoints,
                face: *face,
                face_status: *face_status,
                emotion,
                features,
            });
        }
        timings.features_ms = ms_since(start);

        let start = Instant::now();
        for (observation, id) in observations.iter_mut().zip(self.tracker.update(&people)) {
            observation.track_id = id;
        }
        timings.tracking_ms = ms_since(start);
        Ok((observations, timings))
    }
}

fn ms_since(start: Instant) -> f64 {
    start.elapsed().as_secs_f64() * 1e3
}
