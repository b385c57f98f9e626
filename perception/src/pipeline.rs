//! The whole perception pass: pose → head regions → faces → emotion → features → track ids.

use std::collections::HashMap;
use std::path::PathBuf;
use std::time::Instant;

use hri_intent::features::{EMOTION_DIM, FEATURE_DIM, POSE_DIM, pose_features};
use serde::{Deserialize, Serialize};

use crate::face::{EmotionNet, Face, FaceDetector};
use crate::image::{Frame, iou};
use crate::pose::{
    FollowPose, MoveNet, PoseDetection, PoseEstimator, PoseFormat, PoseRuns, SinglePose, YoloPose,
};
use crate::runtime::{RuntimeConfig, default_models_dir};
use crate::track::{Tracker, TrackerConfig};
use crate::{PerceptionError, Result};

/// The emotion vector of a person whose face was not found: uniform over the seven classes
/// (no evidence either way), flagged by [`FaceStatus::NotFound`].
pub const NO_FACE_EMOTION: [f32; EMOTION_DIM] = [1.0 / 7.0; EMOTION_DIM];

/// Whether a person's emotion came from a face.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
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
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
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
    /// Head regions BlazeFace ran on (fewer than the people with a face refresh).
    #[serde(default)]
    pub face_searches: u32,
    /// Faces the emotion batch read.
    #[serde(default)]
    pub emotion_reads: u32,
    /// Multi-person detector passes (1 a frame unless people are followed on crops).
    #[serde(default = "one")]
    pub pose_detections: u32,
    /// Single-person passes over crops ([`PerceptionConfig::follow`]).
    #[serde(default)]
    pub pose_crops: u32,
}

fn one() -> u32 {
    1
}

impl StageTimings {
    /// Sum of the stages.
    #[must_use]
    pub fn total_ms(&self) -> f64 {
        self.pose_ms + self.face_ms + self.emotion_ms + self.features_ms + self.tracking_ms
    }
}

/// One tracked person in one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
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
    #[schemars(with = "Option<FaceWire>")]
    pub face: Option<Face>,
    /// Where the emotion came from.
    pub face_status: FaceStatus,
    /// Emotion probabilities, DeepFace's order ([`NO_FACE_EMOTION`] without a face).
    pub emotion: [f32; EMOTION_DIM],
    /// The paper's 58 raw features: box-normalised keypoints with confidences, then emotion.
    /// Not yet z-normalised: that uses the statistics stored with the intent model.
    #[serde(with = "serde_feature_array")]
    #[schemars(schema_with = "serde_feature_array::schema")]
    pub features: [f32; FEATURE_DIM],
}

impl PersonObservation {
    /// The square region its face was searched in ([`head_region`] of its pose).
    #[must_use]
    pub fn head_region(&self) -> Option<[f32; 3]> {
        head_region(&PoseDetection {
            bbox: self.bbox,
            score: self.score,
            keypoints: self.keypoints,
        })
    }
}

mod serde_feature_array {
    use hri_intent::features::FEATURE_DIM;
    use serde::{Deserialize, Deserializer, Serializer, de::Error};

    pub fn serialize<S: Serializer>(v: &[f32; FEATURE_DIM], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter())
    }

    /// Exactly [`FEATURE_DIM`] numbers (schemars derives arrays of at most 32).
    pub fn schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "type": "array", "items": {"type": "number"},
            "minItems": FEATURE_DIM, "maxItems": FEATURE_DIM,
        })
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

/// A face as the wire carries it (its JSON shape, and its schema).
#[derive(Deserialize, schemars::JsonSchema)]
#[schemars(rename = "Face")]
struct FaceWire {
    /// `[x, y, w, h]` in pixels.
    #[serde(rename = "box")]
    bbox: [f32; 4],
    /// Detector score in 0..1.
    score: f32,
}

impl<'de> serde::Deserialize<'de> for Face {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let wire = FaceWire::deserialize(d)?;
        Ok(Face {
            bbox: wire.bbox,
            score: wire.score,
        })
    }
}

/// The numeric precision of the pose and face networks (the emotion net, 0.13 of a frame's
/// 1.8 GFLOP, stays fp32). The int8 files come from ONNX Runtime's quantisation tools
/// (`scripts/quantize_models.py`, calibrated on frames of the training scripts) into
/// [`quantized_models_dir`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Precision {
    /// The converted fp32 networks.
    #[default]
    Fp32,
    /// Static QDQ: uint8 activations calibrated min-max, int8 weights per channel.
    Int8Static,
    /// Dynamic: int8 weights, activations quantised at run time.
    Int8Dynamic,
}

impl Precision {
    /// Every precision, in report order.
    pub const ALL: [Self; 3] = [Self::Fp32, Self::Int8Static, Self::Int8Dynamic];

    /// The name used on the command line and in reports.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Fp32 => "fp32",
            Self::Int8Static => "int8-static",
            Self::Int8Dynamic => "int8-dynamic",
        }
    }

    /// The file of network `stem` (`movenet-multipose`, `blazeface`) at this precision.
    #[must_use]
    pub fn model_path(self, stem: &str) -> PathBuf {
        match self {
            Self::Fp32 => default_models_dir().join(format!("{stem}.onnx")),
            _ => quantized_models_dir().join(format!("{stem}.{}.onnx", self.name())),
        }
    }
}

impl std::fmt::Display for Precision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Precision {
    type Err = PerceptionError;
    fn from_str(s: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| PerceptionError::InvalidConfig {
                what: "precision",
                reason: format!("{s:?}: expected fp32, int8-static or int8-dynamic"),
            })
    }
}

/// Which of the package's BlazeFace models searches the head regions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FaceModel {
    /// The back-camera model, 256 × 256 (0.38 GFLOP a search): the library's default
    /// ([`PerceptionConfig::default`] runs every network on every frame; the bench's default
    /// perception uses the front one).
    #[default]
    Back,
    /// The front-camera model, 128 × 128 (0.06 GFLOP a search), trained on faces that fill
    /// more of the picture.
    Front,
}

impl FaceModel {
    /// Both, in report order.
    pub const ALL: [Self; 2] = [Self::Back, Self::Front];

    /// The name used on the command line and in reports.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Back => "back",
            Self::Front => "front",
        }
    }

    /// The setup's fp32 file of this model.
    #[must_use]
    pub fn model_path(self) -> PathBuf {
        match self {
            Self::Back => default_models_dir().join("blazeface.onnx"),
            Self::Front => default_models_dir().join("blazeface-front.onnx"),
        }
    }
}

impl std::fmt::Display for FaceModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for FaceModel {
    type Err = PerceptionError;
    fn from_str(s: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| PerceptionError::InvalidConfig {
                what: "face model",
                reason: format!("{s:?}: expected back or front"),
            })
    }
}

/// Where the quantised networks live: `<cache>/models/int8-r2` (bump the revision when the
/// recipe changes, so a stale file is never loaded).
#[must_use]
pub fn quantized_models_dir() -> PathBuf {
    default_models_dir().join("int8-r2")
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
    /// Search a track's face and read its emotion every this many frames (1: every frame,
    /// the default). In between, the track keeps its last face, status and emotion: the
    /// face search is a third of a person's perception time (`bench perception`), and a
    /// rendered expression changes over seconds, not frames.
    pub face_refresh: u32,
    /// Follow people with MoveNet Lightning on crops between multi-person detections
    /// ([`FollowPose`]); `None` (the default) runs the multi-person network on every frame.
    pub follow: Option<FollowConfig>,
}

/// How [`FollowPose`] follows people between multi-person detections.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FollowConfig {
    /// The single-person network (`movenet-lightning.onnx`).
    pub model: PathBuf,
    /// Frames between multi-person detections while everyone stays followed.
    pub detect_every: u32,
}

impl FollowConfig {
    /// The setup's Lightning file, detecting every `detect_every` frames.
    #[must_use]
    pub fn every(detect_every: u32) -> Self {
        Self {
            model: default_models_dir().join("movenet-lightning.onnx"),
            detect_every,
        }
    }
}

impl PerceptionConfig {
    /// The default networks at `precision`: pose and face model files swapped, the rest kept.
    #[must_use]
    pub fn with_precision(self, precision: Precision) -> Self {
        Self {
            pose_model: precision.model_path("movenet-multipose"),
            face_model: precision.model_path("blazeface"),
            ..self
        }
    }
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
            face_refresh: 1,
            follow: None,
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
        if config.face_refresh == 0 {
            return Err(PerceptionError::InvalidConfig {
                what: "face_refresh",
                reason: "0: expected at least 1 (frames between face searches)".to_owned(),
            });
        }
        if !(0.0..=1.0).contains(&config.min_person_score) {
            return Err(PerceptionError::InvalidConfig {
                what: "min_person_score",
                reason: format!("{}: expected 0..=1", config.min_person_score),
            });
        }
        let detector: Box<dyn PoseEstimator> = match config.pose_format {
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
        let estimator: Box<dyn PoseEstimator> = match &config.follow {
            None => detector,
            Some(follow) => {
                let single = SinglePose::load(&config.runtime, &follow.model)?;
                let mut net = FollowPose::new(detector, single, follow.detect_every)?;
                net.min_score = config.min_person_score;
                net.search_when_hidden = config.tracker.max_missed;
                Box::new(net)
            }
        };
        Ok(Self {
            pose: PoseStage { estimator },
            people: PersonStage {
                faces: FaceDetector::load(&config.runtime, &config.face_model)?,
                emotion: EmotionNet::load(&config.runtime, &config.emotion_model)?,
                tracker: Tracker::new(config.tracker),
                face_refresh: config.face_refresh,
                frame: 0,
                recent: HashMap::new(),
            },
            timings: StageTimings::default(),
        })
    }

    /// Stage timings of the last [`Perception::process`] call.
    #[must_use]
    pub fn timings(&self) -> StageTimings {
        self.timings
    }

    /// Forgets the tracks and the followed people (start of a new sequence).
    pub fn reset(&mut self) {
        self.pose.reset();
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
    /// The networks it ran.
    pub runs: PoseRuns,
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
            runs: self.estimator.last_runs(),
        })
    }

    /// Forgets the people followed so far (start of a new sequence).
    pub fn reset(&mut self) {
        self.estimator.reset();
    }
}

/// The second stage of [`Perception`]: faces in the head regions, emotion, features and track
/// ids. It keeps the tracks, so it must see a sequence's frames in order.
#[derive(Debug)]
pub struct PersonStage {
    faces: FaceDetector,
    emotion: EmotionNet,
    tracker: Tracker,
    face_refresh: u32,
    /// Frames processed since the last reset.
    frame: u64,
    /// Each track's last face search: (frame, face, status, emotion).
    recent: HashMap<u32, RecentFace>,
}

/// A track's last face search and emotion reading.
#[derive(Debug, Clone, Copy)]
struct RecentFace {
    frame: u64,
    face: Option<Face>,
    status: FaceStatus,
    emotion: [f32; EMOTION_DIM],
}

impl PersonStage {
    /// Forgets the tracks (start of a new sequence).
    pub fn reset(&mut self) {
        self.tracker.reset();
        self.frame = 0;
        self.recent.clear();
    }

    /// Everything about the people of `poses`, found in `frame`, in detection order, and the
    /// time of every stage (the pose stage's from `poses`).
    pub fn process(
        &mut self,
        frame: &Frame,
        poses: FramePoses,
    ) -> Result<(Vec<PersonObservation>, StageTimings)> {
        let FramePoses {
            people,
            pose_ms,
            runs,
        } = poses;
        let mut timings = StageTimings {
            pose_ms,
            pose_detections: runs.detections,
            pose_crops: runs.crops,
            ..StageTimings::default()
        };
        // Tracking needs only the poses; it runs first so that a track's last face search
        // can stand in for this frame's (`face_refresh`).
        let start = Instant::now();
        let ids = self.tracker.update(&people);
        timings.tracking_ms = ms_since(start);
        let frame_index = self.frame;
        self.frame += 1;
        let reused: Vec<Option<RecentFace>> = ids
            .iter()
            .map(|id| {
                self.recent
                    .get(id)
                    .filter(|r| frame_index - r.frame < u64::from(self.face_refresh))
                    .copied()
            })
            .collect();

        let start = Instant::now();
        let mut faces: Vec<(Option<Face>, FaceStatus)> = Vec::with_capacity(people.len());
        for (person, reuse) in people.iter().zip(&reused) {
            faces.push(match (reuse, head_region(person)) {
                (Some(recent), _) => (recent.face, recent.status),
                (None, None) => (None, FaceStatus::NoHead),
                (None, Some(region)) => {
                    timings.face_searches += 1;
                    match self.faces.detect_in(frame, region)?.first() {
                        Some(face) => (Some(*face), FaceStatus::Found),
                        None => (None, FaceStatus::NotFound),
                    }
                }
            });
        }
        // Each face belongs to at most one person: where two head regions saw the same face,
        // the person whose nose is nearer its centre keeps it.
        for a in 0..faces.len() {
            for b in a + 1..faces.len() {
                if reused[a].is_some() || reused[b].is_some() {
                    continue;
                }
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
        let boxes: Vec<[f32; 4]> = faces
            .iter()
            .zip(&reused)
            .filter(|(_, reuse)| reuse.is_none())
            .filter_map(|(f, _)| f.0.map(|f| f.bbox))
            .collect();
        timings.emotion_reads = boxes.len() as u32;
        let mut emotions = self.emotion.classify(frame, &boxes)?.into_iter();
        timings.emotion_ms = ms_since(start);

        let start = Instant::now();
        let mut observations = Vec::with_capacity(people.len());
        for (((person, (face, face_status)), reuse), &id) in
            people.iter().zip(&faces).zip(&reused).zip(&ids)
        {
            let emotion = match reuse {
                Some(recent) => recent.emotion,
                None if face.is_some() => emotions.next().unwrap_or(NO_FACE_EMOTION),
                None => NO_FACE_EMOTION,
            };
            if reuse.is_none() && self.face_refresh > 1 {
                self.recent.insert(
                    id,
                    RecentFace {
                        frame: frame_index,
                        face: *face,
                        status: *face_status,
                        emotion,
                    },
                );
            }
            let mut features = [0.0; FEATURE_DIM];
            features[..POSE_DIM].copy_from_slice(&pose_features(&person.keypoints, person.bbox));
            features[POSE_DIM..].copy_from_slice(&emotion);
            observations.push(PersonObservation {
                track_id: id,
                bbox: person.bbox,
                score: person.score,
                keypoints: person.keypoints,
                face: *face,
                face_status: *face_status,
                emotion,
                features,
            });
        }
        // Tracks not seen this frame lose their last face: it would be stale by their return.
        self.recent.retain(|id, _| ids.contains(id));
        timings.features_ms = ms_since(start);
        Ok((observations, timings))
    }
}

fn ms_since(start: Instant) -> f64 {
    start.elapsed().as_secs_f64() * 1e3
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn precisions_parse_back_from_their_names_and_pick_their_own_files() {
        for precision in Precision::ALL {
            assert_eq!(precision.name().parse::<Precision>().ok(), Some(precision));
        }
        assert!("fp16".parse::<Precision>().is_err());
        let fp32 = PerceptionConfig::default().with_precision(Precision::Fp32);
        assert_eq!(fp32, PerceptionConfig::default());
        let int8 = PerceptionConfig::default().with_precision(Precision::Int8Static);
        assert_eq!(
            int8.pose_model,
            quantized_models_dir().join("movenet-multipose.int8-static.onnx")
        );
        assert_eq!(
            int8.face_model,
            quantized_models_dir().join("blazeface.int8-static.onnx")
        );
        // The emotion net stays fp32 at every precision.
        assert_eq!(int8.emotion_model, fp32.emotion_model);
    }
}
