//! Intent models exported to ONNX (e.g. from PyTorch), run through ONNX Runtime by the intent
//! node in place of a burn model folder.
//!
//! Contract: one float input `[batch, 15, 58]` — the 58 *raw* features per frame in the
//! paper's layout (put any normalisation inside the exported graph) — and one float output
//! that is either per frame `[batch, 15]` (the last frame's value is the probability) or per
//! window `[batch]` / `[batch, 1]`. Until a track has 15 frames its first frame is repeated in
//! front. Other shapes are refused with an error naming the file and the shapes.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};

use hri_intent::features::{FEATURE_DIM, WINDOW};
use hri_perception::{InputTensor, Network, RuntimeConfig};

use crate::error::{Error, Result};

/// An ONNX intent model.
pub struct OnnxIntent {
    network: Network,
    path: PathBuf,
}

impl OnnxIntent {
    /// Loads the model and checks its output shape on a zero window.
    pub fn load(path: &Path) -> Result<Self> {
        let mut model = Self {
            network: Network::load(&RuntimeConfig::default(), path)?,
            path: path.to_path_buf(),
        };
        model.probability(&[[0.0; FEATURE_DIM]; WINDOW])?;
        Ok(model)
    }

    /// The probability for the newest frame of a full window.
    pub fn probability(&mut self, window: &[[f32; FEATURE_DIM]; WINDOW]) -> Result<f64> {
        let values: Vec<f32> = window.iter().flatten().copied().collect();
        let outputs = self
            .network
            .run(
                "intent (ONNX)",
                InputTensor::F32(vec![1, WINDOW as i64, FEATURE_DIM as i64], values),
            )
            .map_err(|e| {
                Error::bad_file(
                    &self.path,
                    format!("{e} (expected input [batch, {WINDOW}, {FEATURE_DIM}] float)"),
                )
            })?;
        let Some(output) = outputs.first() else {
            return Err(Error::bad_file(&self.path, "the model has no output"));
        };
        match output.shape.as_slice() {
            [1, t] if *t == WINDOW => Ok(f64::from(output.values[WINDOW - 1])),
            [1] | [1, 1] => Ok(f64::from(output.values[0])),
            other => Err(Error::bad_file(
                &self.path,
                format!(
                    "output shape {other:?}, expected [batch, {WINDOW}] (per frame) or [batch] / [batch, 1] (per window)"
                ),
            )),
        }
    }
}

/// One track's frames for an ONNX model.
#[derive(Default)]
pub struct OnnxStream {
    frames: VecDeque<[f32; FEATURE_DIM]>,
}

impl OnnxStream {
    /// Adds a frame and returns the model's probability for it.
    pub fn push(&mut self, model: &mut OnnxIntent, features: &[f32; FEATURE_DIM]) -> Result<f64> {
        if self.frames.len() == WINDOW {
            self.frames.pop_front();
        }
        self.frames.push_back(*features);
        let mut window = [self.frames[0]; WINDOW];
        let offset = WINDOW - self.frames.len();
        for (i, frame) in self.frames.iter().enumerate() {
            window[offset + i] = *frame;
        }
        model.probability(&window)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use hri_perception::onnx_writer::{int_attribute, ints_attribute, model, node, value_info};

    /// Test double: sigmoid of each frame's mean feature, per frame `[1, 15]`.
    fn mean_sigmoid(path: &Path, output_dims: &[u64], keep: bool) {
        let bytes = model(
            vec![
                node(
                    "ReduceMean",
                    &["features"],
                    &["mean"],
                    vec![
                        ints_attribute("axes", if keep { &[1, 2] } else { &[2] }),
                        int_attribute("keepdims", 0),
                    ],
                ),
                node("Sigmoid", &["mean"], &["probability"], vec![]),
            ],
            vec![value_info(
                "features",
                &[0, WINDOW as u64, FEATURE_DIM as u64],
            )],
            vec![value_info("probability", output_dims)],
        );
        std::fs::write(path, bytes).unwrap();
    }

    #[test]
    fn per_frame_and_per_window_outputs_stream_and_bad_shapes_are_refused() {
        let dir = std::env::temp_dir().join(format!("onnx-intent-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let per_frame = dir.join("per-frame.onnx");
        mean_sigmoid(&per_frame, &[0, WINDOW as u64], false);
        let mut model = OnnxIntent::load(&per_frame).unwrap();
        let mut stream = OnnxStream::default();
        let p = stream.push(&mut model, &[0.5; FEATURE_DIM]).unwrap();
        assert!((p - 1.0 / (1.0 + (-0.5f64).exp())).abs() < 1e-6, "{p}");
        let p = stream.push(&mut model, &[-2.0; FEATURE_DIM]).unwrap();
        assert!((p - 1.0 / (1.0 + 2.0f64.exp())).abs() < 1e-6, "{p}");

        // Per window: the mean over frames and features.
        let per_window = dir.join("per-window.onnx");
        mean_sigmoid(&per_window, &[0], true);
        let mut model = OnnxIntent::load(&per_window).unwrap();
        let mut stream = OnnxStream::default();
        stream.push(&mut model, &[1.0; FEATURE_DIM]).unwrap();
        let p = stream.push(&mut model, &[-1.0; FEATURE_DIM]).unwrap();
        // 14 padded copies of the first frame (1.0) and one −1.0: mean 13/15.
        assert!(
            (p - 1.0 / (1.0 + (-13.0f64 / 15.0).exp())).abs() < 1e-6,
            "{p}"
        );

        // A model whose output is [batch, 58] (no reduction over features) is refused.
        let wrong = dir.join("wrong.onnx");
        let bytes = model_identity(&wrong);
        std::fs::write(&wrong, bytes).unwrap();
        let message = OnnxIntent::load(&wrong).err().unwrap().to_string();
        assert!(
            message.contains("wrong.onnx") && message.contains("output shape"),
            "{message}"
        );
    }

    fn model_identity(_: &Path) -> Vec<u8> {
        model(
            vec![node(
                "ReduceMean",
                &["features"],
                &["out"],
                vec![ints_attribute("axes", &[1]), int_attribute("keepdims", 0)],
            )],
            vec![value_info(
                "features",
                &[0, WINDOW as u64, FEATURE_DIM as u64],
            )],
            vec![value_info("out", &[0, FEATURE_DIM as u64])],
        )
    }
}
