//! The paper's per-frame feature layout (§II-A): 17 COCO keypoints as (x, y, confidence) with
//! x and y normalised by the person's box, then the 7-class emotion vector — 58 values.

use serde::{Deserialize, Serialize};

/// COCO-17 keypoints per person.
pub const KEYPOINTS: usize = 17;
/// Pose part: `[x1, y1, c1, …, x17, y17, c17]`.
pub const POSE_DIM: usize = 3 * KEYPOINTS;
/// Emotion part, DeepFace's order: angry, disgust, fear, happy, sad, surprise, neutral.
pub const EMOTION_DIM: usize = 7;
/// The whole feature vector.
pub const FEATURE_DIM: usize = POSE_DIM + EMOTION_DIM;
/// Emotion names in feature order.
pub const EMOTIONS: [&str; EMOTION_DIM] = [
    "angry", "disgust", "fear", "happy", "sad", "surprise", "neutral",
];
/// Window length T of the paper (§III-A, §IV-A).
pub const WINDOW: usize = 15;
/// Consecutive frames at or above τ that make a positive sequence decision (§IV-A).
pub const K_RUN: usize = 7;

/// Column indices of the 34 box-normalised coordinates (the only z-normalised features).
pub fn coordinate_columns() -> impl Iterator<Item = usize> {
    (0..KEYPOINTS).flat_map(|k| [3 * k, 3 * k + 1])
}

/// Which features a model reads (the paper's ablations).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InputVariant {
    /// The 51 pose values.
    Pose,
    /// The 7 emotion probabilities.
    Emotion,
    /// All 58.
    Multimodal,
}

impl InputVariant {
    /// Number of inputs.
    #[must_use]
    pub fn dim(self) -> usize {
        match self {
            InputVariant::Pose => POSE_DIM,
            InputVariant::Emotion => EMOTION_DIM,
            InputVariant::Multimodal => FEATURE_DIM,
        }
    }

    /// The slice of a 58-value feature vector this variant reads.
    #[must_use]
    pub fn select(self, features: &[f32; FEATURE_DIM]) -> &[f32] {
        match self {
            InputVariant::Pose => &features[..POSE_DIM],
            InputVariant::Emotion => &features[POSE_DIM..],
            InputVariant::Multimodal => features,
        }
    }
}

/// Builds the pose part from pixel keypoints `[x, y, confidence]` and the person's box
/// `[x_min, y_min, w, h]`: `((x − x_min) / w, (y − y_min) / h, c)` as in the paper.
#[must_use]
pub fn pose_features(keypoints: &[[f32; 3]; KEYPOINTS], bbox: [f32; 4]) -> [f32; POSE_DIM] {
    let mut out = [0.0; POSE_DIM];
    let (w, h) = (bbox[2].max(f32::EPSILON), bbox[3].max(f32::EPSILON));
    for (k, [x, y, c]) in keypoints.iter().enumerate() {
        out[3 * k] = (x - bbox[0]) / w;
        out[3 * k + 1] = (y - bbox[1]) / h;
        out[3 * k + 2] = *c;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_matches_the_paper() {
        assert_eq!((POSE_DIM, FEATURE_DIM), (51, 58));
        let columns: Vec<usize> = coordinate_columns().collect();
        assert_eq!(columns.len(), 34);
        assert_eq!(&columns[..4], &[0, 1, 3, 4]);
        assert!(
            columns.iter().all(|c| c % 3 != 2),
            "confidences are never coordinates"
        );
        let mut keypoints = [[0.0f32; 3]; KEYPOINTS];
        keypoints[0] = [150.0, 50.0, 0.9];
        let pose = pose_features(&keypoints, [100.0, 40.0, 100.0, 200.0]);
        assert_eq!(&pose[..3], &[0.5, 0.05, 0.9]);
    }
}
