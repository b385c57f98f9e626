//! Reference detectors that a trustworthy bench must fail: tiny ONNX models in the bench's
//! intent contract (input `[batch, 15, 58]` raw features, output `[batch, 15]` per frame),
//! each a linear read-out of the features, `p = w · f + b`.
//!
//! - `always-on` (p = 1) and `never-on` (p = 0): constant; their frame AUROC is exactly 0.5
//!   over the frames the detector is scored on.
//! - `smile-only`: the emotion net's happy probability; it is fooled by smiles without intent
//!   and misses intent with a neutral face.
//! - `facing-only`: the mean confidence of the nose and both eyes, high whenever a face is
//!   toward the camera; it is fooled by people who face the robot without intent.
//!
//! `hri-bench fixtures DIR` writes them; `tests/fixture_detectors.rs` runs each through
//! `hri-bench run` and checks that it fails the regression scenarios its cue cannot pass.

use std::path::{Path, PathBuf};

use hri_intent::features::{EMOTION_DIM, EMOTIONS, FEATURE_DIM, POSE_DIM, WINDOW};
use hri_perception::onnx_writer::{
    int_attribute, ints_attribute, model, node, tensor, tensor_attribute, value_info,
};

use crate::error::Result;

/// One reference detector: its name and linear read-out.
#[derive(Debug, Clone, PartialEq)]
pub struct FixtureDetector {
    /// File stem (`always-on`, ...).
    pub name: &'static str,
    /// Weights over the 58 features.
    pub weights: [f32; FEATURE_DIM],
    /// Bias.
    pub bias: f32,
}

/// The four reference detectors.
#[must_use]
pub fn detectors() -> Vec<FixtureDetector> {
    let mut smile = [0.0; FEATURE_DIM];
    let happy = EMOTIONS.iter().position(|e| *e == "happy").unwrap_or(3);
    debug_assert_eq!(POSE_DIM + EMOTION_DIM, FEATURE_DIM);
    smile[POSE_DIM + happy] = 1.0;
    // Confidences of COCO keypoints 0 (nose), 1 and 2 (eyes): every third pose value.
    let mut facing = [0.0; FEATURE_DIM];
    for keypoint in 0..3 {
        facing[keypoint * 3 + 2] = 1.0 / 3.0;
    }
    vec![
        FixtureDetector {
            name: "always-on",
            weights: [0.0; FEATURE_DIM],
            bias: 1.0,
        },
        FixtureDetector {
            name: "never-on",
            weights: [0.0; FEATURE_DIM],
            bias: 0.0,
        },
        FixtureDetector {
            name: "smile-only",
            weights: smile,
            bias: 0.0,
        },
        FixtureDetector {
            name: "facing-only",
            weights: facing,
            bias: 0.0,
        },
    ]
}

impl FixtureDetector {
    /// The ONNX model's bytes.
    #[must_use]
    pub fn onnx(&self) -> Vec<u8> {
        let constant = |name: &str, dims: &[u64], values: &[f32]| {
            node(
                "Constant",
                &[],
                &[name],
                vec![tensor_attribute("value", tensor(name, dims, values))],
            )
        };
        model(
            vec![
                constant("weights", &[FEATURE_DIM as u64, 1], &self.weights),
                constant("bias", &[1], &[self.bias]),
                node("MatMul", &["features", "weights"], &["weighted"], vec![]),
                node("Add", &["weighted", "bias"], &["summed"], vec![]),
                node(
                    "ReduceMean",
                    &["summed"],
                    &["probability"],
                    vec![ints_attribute("axes", &[2]), int_attribute("keepdims", 0)],
                ),
            ],
            vec![value_info(
                "features",
                &[0, WINDOW as u64, FEATURE_DIM as u64],
            )],
            vec![value_info("probability", &[0, WINDOW as u64])],
        )
    }
}

/// Writes every reference detector as `<dir>/<name>.onnx`; returns the files.
pub fn write_detectors(dir: &Path) -> Result<Vec<PathBuf>> {
    crate::error::create_dir(dir)?;
    detectors()
        .iter()
        .map(|d| {
            let path = dir.join(format!("{}.onnx", d.name));
            crate::error::write(&path, d.onnx())?;
            Ok(path)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::running::onnx_intent::{OnnxIntent, OnnxStream};

    #[test]
    fn each_fixture_reads_what_it_says() {
        let dir = std::env::temp_dir().join(format!("fixtures-{}", std::process::id()));
        let files = write_detectors(&dir).unwrap();
        assert_eq!(files.len(), 4);
        let mut frame = [0.0f32; FEATURE_DIM];
        frame[2] = 0.9; // nose confidence
        frame[5] = 0.6; // left eye
        frame[8] = 0.3; // right eye
        frame[POSE_DIM + 3] = 0.8; // happy
        let expected = [1.0, 0.0, 0.8, 0.6];
        for (file, want) in files.iter().zip(expected) {
            let mut model = OnnxIntent::load(file).unwrap();
            let mut stream = OnnxStream::default();
            let p = stream.push(&mut model, &frame, [0.0; 4]).unwrap();
            assert!((p - want).abs() < 1e-6, "{}: {p}", file.display());
        }
    }
}
