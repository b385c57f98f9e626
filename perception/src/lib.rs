//! # hri-perception
//!
//! Image in, people out, over ONNX Runtime: multi-person COCO-17 pose (MoveNet MultiPose, or a
//! user's YOLOv8-pose export), faces (BlazeFace), 7-class emotion (mini-Xception), the paper's
//! 58-value feature vector and stable track ids. Knows nothing of the simulator: it works on a
//! real camera's frames too.
//!
//! The runtime is loaded at run time (`ort` with `load-dynamic`) from `ORT_DYLIB_PATH` or the
//! setup's cache; the networks are converted by `scripts/setup` into `~/.cache/hri-bench/models`.

mod error;
mod face;
mod image;
pub mod onnx_writer;
mod pipeline;
mod pose;
mod runtime;
mod track;

pub use error::{PerceptionError, Result};
pub use face::{EMOTION_CROP_SCALE, EmotionNet, Face, FaceDetector, emotion_crop};
pub use image::{Frame, Letterbox, iou, nms};
pub use pipeline::{
    FaceModel, FaceStatus, FollowConfig, FramePoses, NO_FACE_EMOTION, Perception, PerceptionConfig,
    PersonObservation, PersonStage, PoseStage, Precision, StageTimings, head_region,
    quantized_models_dir,
};
pub use pose::{
    FOLLOW_CROP_SCALE, FollowPose, MoveNet, PoseDetection, PoseEstimator, PoseFormat, PoseRuns,
    SINGLE_POSE_INPUT, SinglePose, YoloPose, decode_movenet, decode_single_pose, decode_yolov8,
};
pub use runtime::{
    DEFAULT_THREADS, InputTensor, Network, OutputTensor, RuntimeConfig, cache_dir, default_library,
    default_models_dir, runtime_version,
};
pub use track::{Tracker, TrackerConfig};
