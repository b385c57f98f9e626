//! Faces (BlazeFace: the back-camera model at 256 × 256 by default, or the front-camera one at
//! 128 × 128) and 7-class emotion (mini-Xception, 64 × 64 grey), with the crop rules both
//! depend on.

use std::path::Path;

use crate::image::{Frame, nms};
use crate::runtime::{InputTensor, Network, RuntimeConfig};
use crate::{PerceptionError, Result};

/// The back-camera BlazeFace's input side, taken when a model does not declare its own.
const FACE_INPUT: usize = 256;
/// The emotion network's input side.
const EMOTION_INPUT: usize = 64;
/// Side of the emotion crop relative to the larger side of the face box, centred on the box.
/// The note on the networks measured that the crop size changes the answer: ×0.9–1.0 of the
/// face box turned several rendered grins into "happy" where ×1.2 did not.
pub const EMOTION_CROP_SCALE: f32 = 0.95;

/// A face in image pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Face {
    /// `[x, y, w, h]` in pixels.
    pub bbox: [f32; 4],
    /// Detector score in 0..1.
    pub score: f32,
}

/// The 896 BlazeFace anchor centres (normalised): a 16 × 16 grid with two anchors per cell,
/// then an 8 × 8 grid with six, cell centres at (i + 0.5) / grid.
fn anchors() -> Vec<[f32; 2]> {
    let mut out = Vec::with_capacity(896);
    for (grid, per_cell) in [(16usize, 2usize), (8, 6)] {
        for y in 0..grid {
            for x in 0..grid {
                for _ in 0..per_cell {
                    out.push([
                        (x as f32 + 0.5) / grid as f32,
                        (y as f32 + 0.5) / grid as f32,
                    ]);
                }
            }
        }
    }
    out
}

/// BlazeFace over square regions of a frame. Both of the package's models share the anchor
/// layout (16 × 16 cells with two anchors, 8 × 8 with six, over the input); they differ in the
/// input side, which is read from the model.
#[derive(Debug)]
pub struct FaceDetector {
    network: Network,
    anchors: Vec<[f32; 2]>,
    /// Input side in pixels (256 back camera, 128 front camera).
    input: usize,
    /// Faces below this score are dropped.
    pub min_score: f32,
}

impl FaceDetector {
    /// Loads `blazeface.onnx` or `blazeface-front.onnx`: a square NHWC input whose side is
    /// a multiple of 16.
    pub fn load(config: &RuntimeConfig, path: &Path) -> Result<Self> {
        let network = Network::load(config, path)?;
        let input = match network.input_shape().as_deref() {
            Some([_, h, w, 3]) if h == w && *h > 0 && h % 16 == 0 => *h as usize,
            Some([_, h, w, 3]) if *h <= 0 && *w <= 0 => FACE_INPUT,
            other => {
                return Err(PerceptionError::ModelShape {
                    path: path.to_path_buf(),
                    reason: format!(
                        "input shape {other:?}, expected [1, S, S, 3] with S a multiple of 16"
                    ),
                });
            }
        };
        Ok(Self {
            network,
            anchors: anchors(),
            input,
            min_score: 0.5,
        })
    }

    /// Faces inside the square `[x, y, side, side]` of `frame`, best first, in frame pixels.
    pub fn detect_in(&mut self, frame: &Frame, region: [f32; 3]) -> Result<Vec<Face>> {
        let [x, y, side] = region;
        let pixels: Vec<f32> = frame
            .crop_square(x, y, side, self.input)
            .into_iter()
            .map(|v| v / 127.5 - 1.0)
            .collect();
        let n = self.input as i64;
        let outputs = self
            .network
            .run("BlazeFace", InputTensor::F32(vec![1, n, n, 3], pixels))?;
        // The converted graph's output order is not the anchor order: pick tensors by shape.
        let find = |anchors: usize, width: usize| {
            outputs
                .iter()
                .find(|o| o.shape.len() == 3 && o.shape[1] == anchors && o.shape[2] == width)
        };
        let (Some(scores16), Some(boxes16), Some(scores8), Some(boxes8)) =
            (find(512, 1), find(512, 16), find(384, 1), find(384, 16))
        else {
            return Err(PerceptionError::ModelShape {
                path: self.network.path.clone(),
                reason: format!(
                    "outputs {:?}, expected [1,512,1], [1,512,16], [1,384,1], [1,384,16]",
                    outputs.iter().map(|o| &o.shape).collect::<Vec<_>>()
                ),
            });
        };
        let scores: Vec<f32> = scores16
            .values
            .iter()
            .chain(&scores8.values)
            .copied()
            .collect();
        let raw: Vec<&[f32]> = boxes16
            .values
            .chunks_exact(16)
            .chain(boxes8.values.chunks_exact(16))
            .collect();
        let input = self.input as f32;
        let scale = side / input;
        let mut boxes = Vec::new();
        let mut kept_scores = Vec::new();
        for (i, (&logit, raw)) in scores.iter().zip(&raw).enumerate() {
            let score = 1.0 / (1.0 + (-logit.clamp(-80.0, 80.0)).exp());
            if score < self.min_score {
                continue;
            }
            let centre_x = self.anchors[i][0] * input + raw[0];
            let centre_y = self.anchors[i][1] * input + raw[1];
            let (w, h) = (raw[2], raw[3]);
            boxes.push([
                x + (centre_x - w / 2.0) * scale,
                y + (centre_y - h / 2.0) * scale,
                w * scale,
                h * scale,
            ]);
            kept_scores.push(score);
        }
        Ok(nms(&boxes, &kept_scores, 0.3)
            .into_iter()
            .map(|i| Face {
                bbox: boxes[i],
                score: kept_scores[i],
            })
            .collect())
    }
}

/// The emotion crop of a face box: a square of side `EMOTION_CROP_SCALE ×` the box's larger
/// side, centred on the box, as `[x, y, side]`.
#[must_use]
pub fn emotion_crop(face: [f32; 4]) -> [f32; 3] {
    let side = face[2].max(face[3]) * EMOTION_CROP_SCALE;
    [
        face[0] + face[2] / 2.0 - side / 2.0,
        face[1] + face[3] / 2.0 - side / 2.0,
        side,
    ]
}

/// The 7-class emotion network (DeepFace's order: angry, disgust, fear, happy, sad, surprise,
/// neutral).
#[derive(Debug)]
pub struct EmotionNet {
    network: Network,
}

impl EmotionNet {
    /// Loads `emotion.onnx`.
    pub fn load(config: &RuntimeConfig, path: &Path) -> Result<Self> {
        Ok(Self {
            network: Network::load(config, path)?,
        })
    }

    /// Emotion probabilities for each face box, in one batch.
    pub fn classify(&mut self, frame: &Frame, faces: &[[f32; 4]]) -> Result<Vec<[f32; 7]>> {
        if faces.is_empty() {
            return Ok(Vec::new());
        }
        let plane = EMOTION_INPUT * EMOTION_INPUT;
        let mut batch = Vec::with_capacity(faces.len() * plane);
        for face in faces {
            let [x, y, side] = emotion_crop(*face);
            let rgb = frame.crop_square(x, y, side, EMOTION_INPUT);
            // ITU-R 601 luma in 0..1, then (g − 0.5) × 2 as the network was trained.
            batch.extend(rgb.chunks_exact(3).map(|p| {
                let grey = (0.2989 * p[0] + 0.587 * p[1] + 0.114 * p[2]) / 255.0;
                (grey - 0.5) * 2.0
            }));
        }
        let n = EMOTION_INPUT as i64;
        let outputs = self.network.run(
            "emotion",
            InputTensor::F32(vec![faces.len() as i64, n, n, 1], batch),
        )?;
        let output = outputs
            .first()
            .filter(|o| o.values.len() == 7 * faces.len())
            .ok_or_else(|| PerceptionError::ModelShape {
                path: self.network.path.clone(),
                reason: format!("expected an output of [{}, 7]", faces.len()),
            })?;
        Ok(output
            .values
            .chunks_exact(7)
            .map(|row| {
                let mut probabilities = [0.0; 7];
                probabilities.copy_from_slice(row);
                probabilities
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anchors_follow_the_two_grids() {
        let a = anchors();
        assert_eq!(a.len(), 896);
        assert_eq!(a[0], a[1]);
        assert!((a[0][0] - 1.0 / 32.0).abs() < 1e-6);
        assert!((a[512][0] - 1.0 / 16.0).abs() < 1e-6);
        assert!((a[895][1] - 15.0 / 16.0).abs() < 1e-6);
    }

    #[test]
    fn emotion_crop_is_centred_and_scaled() {
        let [x, y, side] = emotion_crop([100.0, 50.0, 40.0, 50.0]);
        assert!((side - 47.5).abs() < 1e-4);
        assert!((x + side / 2.0 - 120.0).abs() < 1e-4 && (y + side / 2.0 - 75.0).abs() < 1e-4);
    }
}
