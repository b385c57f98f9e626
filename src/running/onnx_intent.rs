//! Intent models exported to ONNX (e.g. from PyTorch), run through ONNX Runtime by the intent
//! node in place of a burn model folder.
//!
//! Contract: one float input `[batch, 15, 58]` — the 58 *raw* features per frame in the
//! paper's layout (put any normalisation inside the exported graph) — optionally a second,
//! named `boxes`, `[batch, 15, 4]`: the track's box per frame (`x, y, w, h`, pixels of the
//! camera image) for models that read where and how large a person is — and one float output
//! that is either per frame `[batch, 15]` (the last frame's value is the probability) or per
//! window `[batch]` / `[batch, 1]`. Until a track has 15 frames its first frame is repeated in
//! front. Other shapes and inputs are refused with an error naming the file and what is expected.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};

use hri_intent::features::{FEATURE_DIM, WINDOW};

/// The optional second input's name.
pub const BOXES_INPUT: &str = "boxes";

/// A window of a track's boxes, `x, y, w, h` px per frame.
pub type BoxWindow = [[f32; 4]; WINDOW];
use hri_perception::{InputTensor, Network, RuntimeConfig};

use crate::error::{Error, Result};

/// An ONNX intent model.
pub struct OnnxIntent {
    network: Network,
    path: PathBuf,
    reads_boxes: bool,
}

impl OnnxIntent {
    /// Loads the model and checks its output shape on a zero window.
    pub fn load(path: &Path) -> Result<Self> {
        let network = Network::load(&RuntimeConfig::default(), path)?;
        let names = network.input_names();
        let reads_boxes = match names.as_slice() {
            [_] => false,
            [_, second] if second == BOXES_INPUT => true,
            other => {
                return Err(Error::bad_file(
                    path,
                    format!(
                        "inputs {other:?}; expected one, [batch, {WINDOW}, {FEATURE_DIM}] features, or a second named `{BOXES_INPUT}`, [batch, {WINDOW}, 4]"
                    ),
                ));
            }
        };
        let mut model = Self {
            network,
            path: path.to_path_buf(),
            reads_boxes,
        };
        model.probability(&[[0.0; FEATURE_DIM]; WINDOW], &[[0.0; 4]; WINDOW])?;
        Ok(model)
    }

    /// Whether the model takes the track's boxes too.
    #[must_use]
    pub fn reads_boxes(&self) -> bool {
        self.reads_boxes
    }

    /// The probability for the newest frame of a full window (`boxes` read only by a model
    /// that takes them).
    pub fn probability(
        &mut self,
        window: &[[f32; FEATURE_DIM]; WINDOW],
        boxes: &BoxWindow,
    ) -> Result<f64> {
        let values: Vec<f32> = window.iter().flatten().copied().collect();
        let mut inputs = vec![InputTensor::F32(
            vec![1, WINDOW as i64, FEATURE_DIM as i64],
            values,
        )];
        if self.reads_boxes {
            inputs.push(InputTensor::F32(
                vec![1, WINDOW as i64, 4],
                boxes.iter().flatten().copied().collect(),
            ));
        }
        let outputs = self
            .network
            .run_inputs("intent (ONNX)", inputs)
            .map_err(|e| {
                Error::bad_file(
                    &self.path,
                    format!(
                        "{e} (expected input [batch, {WINDOW}, {FEATURE_DIM}] float{})",
                        if self.reads_boxes {
                            " and boxes [batch, 15, 4]"
                        } else {
                            ""
                        }
                    ),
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
    frames: VecDeque<([f32; FEATURE_DIM], [f32; 4])>,
}

impl OnnxStream {
    /// Adds a frame (its features and the track's box) and returns the model's probability
    /// for it.
    pub fn push(
        &mut self,
        model: &mut OnnxIntent,
        features: &[f32; FEATURE_DIM],
        bbox: [f32; 4],
    ) -> Result<f64> {
        if self.frames.len() == WINDOW {
            self.frames.pop_front();
        }
        self.frames.push_back((*features, bbox));
        let (first_features, first_box) = self.frames[0];
        let mut window = [first_features; WINDOW];
        let mut boxes = [first_box; WINDOW];
        let offset = WINDOW - self.frames.len();
        for (i, (frame, bbox)) in self.frames.iter().enumerate() {
            window[offset + i] = *frame;
            boxes[offset + i] = *bbox;
        }
        model.probability(&window, &boxes)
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
        let p = stream
            .push(&mut model, &[0.5; FEATURE_DIM], [0.0; 4])
            .unwrap();
        assert!((p - 1.0 / (1.0 + (-0.5f64).exp())).abs() < 1e-6, "{p}");
        let p = stream
            .push(&mut model, &[-2.0; FEATURE_DIM], [0.0; 4])
            .unwrap();
        assert!((p - 1.0 / (1.0 + 2.0f64.exp())).abs() < 1e-6, "{p}");

        // Per window: the mean over frames and features.
        let per_window = dir.join("per-window.onnx");
        mean_sigmoid(&per_window, &[0], true);
        let mut model = OnnxIntent::load(&per_window).unwrap();
        let mut stream = OnnxStream::default();
        stream
            .push(&mut model, &[1.0; FEATURE_DIM], [0.0; 4])
            .unwrap();
        let p = stream
            .push(&mut model, &[-1.0; FEATURE_DIM], [0.0; 4])
            .unwrap();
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
