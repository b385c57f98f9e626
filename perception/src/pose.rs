//! Multi-person COCO-17 pose behind one trait: MoveNet MultiPose (default) and the YOLOv8-pose
//! output format, so a user can drop in an ultralytics `yolov8n-pose.onnx`.

use std::path::Path;

use crate::image::{Frame, Letterbox, nms};
use crate::runtime::{InputTensor, Network, RuntimeConfig};
use crate::{PerceptionError, Result};

/// One detected person in image pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseDetection {
    /// `[x, y, w, h]` in pixels.
    pub bbox: [f32; 4],
    /// Person score in 0..1.
    pub score: f32,
    /// COCO-17 `[x, y, confidence]` in pixels, COCO order.
    pub keypoints: [[f32; 3]; 17],
}

/// Anything that finds people and their keypoints in a frame.
pub trait PoseEstimator: Send {
    /// People in `frame`, best score first.
    fn estimate(&mut self, frame: &Frame) -> Result<Vec<PoseDetection>>;
    /// A short name for reports.
    fn name(&self) -> &'static str;
}

/// Which output format a pose model speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseFormat {
    /// MoveNet MultiPose: int32 `[1, H, W, 3]` in, `[1, 6, 56]` out.
    MoveNet,
    /// YOLOv8-pose: float `[1, 3, S, S]` in 0..1, `[1, 56, N]` out.
    Yolov8,
}

impl std::str::FromStr for PoseFormat {
    type Err = PerceptionError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "movenet" => Ok(Self::MoveNet),
            "yolov8" => Ok(Self::Yolov8),
            other => Err(PerceptionError::InvalidConfig {
                what: "pose format",
                reason: format!("{other:?}: expected movenet or yolov8"),
            }),
        }
    }
}

fn check_input_size(size: usize, range: std::ops::RangeInclusive<usize>) -> Result<()> {
    if !size.is_multiple_of(32) || !range.contains(&size) {
        return Err(PerceptionError::InvalidConfig {
            what: "pose input size",
            reason: format!(
                "{size}: expected a multiple of 32 in {}..={}",
                range.start(),
                range.end()
            ),
        });
    }
    Ok(())
}

/// MoveNet MultiPose. The network takes any input whose sides are multiples of 32: the frame
/// is scaled to `input_size` on its long side and the short side padded to the next multiple
/// (a 640 × 480 frame becomes 256 × 192, a quarter less work than the 256 × 256 square).
#[derive(Debug)]
pub struct MoveNet {
    network: Network,
    input_size: usize,
    /// People below this score are dropped.
    pub min_score: f32,
}

impl MoveNet {
    /// Loads the model with `input_size` pixels on the input's long side (multiple of 32,
    /// 256–512).
    pub fn load(config: &RuntimeConfig, path: &Path, input_size: usize) -> Result<Self> {
        check_input_size(input_size, 256..=512)?;
        Ok(Self {
            network: Network::load(config, path)?,
            input_size,
            min_score: 0.2,
        })
    }
}

impl PoseEstimator for MoveNet {
    fn estimate(&mut self, frame: &Frame) -> Result<Vec<PoseDetection>> {
        let letterbox = Letterbox::fit_long_side(frame.width, frame.height, self.input_size, 32);
        let pixels: Vec<i32> = letterbox
            .apply(frame)
            .into_iter()
            .map(|v| v.round() as i32)
            .collect();
        let shape = vec![1, letterbox.height as i64, letterbox.width as i64, 3];
        let outputs = self
            .network
            .run("MoveNet", InputTensor::I32(shape, pixels))?;
        let output = outputs.first().ok_or_else(|| PerceptionError::ModelShape {
            path: self.network.path.clone(),
            reason: "no output".to_owned(),
        })?;
        if output.shape.last() != Some(&56) {
            return Err(PerceptionError::ModelShape {
                path: self.network.path.clone(),
                reason: format!("output shape {:?}, expected [1, 6, 56]", output.shape),
            });
        }
        Ok(decode_movenet(&output.values, &letterbox, self.min_score))
    }

    fn name(&self) -> &'static str {
        "movenet-multipose"
    }
}

/// Decodes MoveNet MultiPose rows of 56: 17 × (y, x, score), then y_min, x_min, y_max, x_max,
/// person score, all normalised to the input's sides.
#[must_use]
pub fn decode_movenet(values: &[f32], letterbox: &Letterbox, min_score: f32) -> Vec<PoseDetection> {
    let (input_w, input_h) = (letterbox.width as f32, letterbox.height as f32);
    let mut people: Vec<PoseDetection> = values
        .chunks_exact(56)
        .filter(|row| row[55] >= min_score)
        .map(|row| {
            let mut keypoints = [[0.0; 3]; 17];
            for (k, point) in keypoints.iter_mut().enumerate() {
                let (x, y) = letterbox.to_image(row[3 * k + 1] * input_w, row[3 * k] * input_h);
                *point = [x, y, row[3 * k + 2]];
            }
            let (x0, y0) = letterbox.to_image(row[52] * input_w, row[51] * input_h);
            let (x1, y1) = letterbox.to_image(row[54] * input_w, row[53] * input_h);
            PoseDetection {
                bbox: [x0, y0, (x1 - x0).max(0.0), (y1 - y0).max(0.0)],
                score: row[55],
                keypoints,
            }
        })
        .collect();
    people.sort_by(|a, b| b.score.total_cmp(&a.score));
    people
}

/// A YOLOv8-pose model (ultralytics export) on a letterboxed square input.
#[derive(Debug)]
pub struct YoloPose {
    network: Network,
    input_size: usize,
    /// Candidates below this score are dropped before NMS.
    pub min_score: f32,
    /// NMS IoU threshold.
    pub iou_threshold: f32,
}

impl YoloPose {
    /// Loads a YOLOv8-pose export with a square input of `input_size` (multiple of 32, 32–1280).
    pub fn load(config: &RuntimeConfig, path: &Path, input_size: usize) -> Result<Self> {
        check_input_size(input_size, 32..=1280)?;
        Ok(Self {
            network: Network::load(config, path)?,
            input_size,
            min_score: 0.25,
            iou_threshold: 0.45,
        })
    }
}

impl PoseEstimator for YoloPose {
    fn estimate(&mut self, frame: &Frame) -> Result<Vec<PoseDetection>> {
        let letterbox = Letterbox::fit(frame.width, frame.height, self.input_size);
        let hwc = letterbox.apply(frame);
        let plane = self.input_size * self.input_size;
        // HWC 0..255 → CHW 0..1, as ultralytics exports expect.
        let mut chw = vec![0.0f32; 3 * plane];
        for (i, pixel) in hwc.chunks_exact(3).enumerate() {
            for c in 0..3 {
                chw[c * plane + i] = pixel[c] / 255.0;
            }
        }
        let side = self.input_size as i64;
        let outputs = self
            .network
            .run("YOLOv8-pose", InputTensor::F32(vec![1, 3, side, side], chw))?;
        let output = outputs.first().ok_or_else(|| PerceptionError::ModelShape {
            path: self.network.path.clone(),
            reason: "no output".to_owned(),
        })?;
        if output.shape.len() != 3 || output.shape[1] != 56 {
            return Err(PerceptionError::ModelShape {
                path: self.network.path.clone(),
                reason: format!("output shape {:?}, expected [1, 56, N]", output.shape),
            });
        }
        Ok(decode_yolov8(
            &output.values,
            output.shape[2],
            &letterbox,
            self.min_score,
            self.iou_threshold,
        ))
    }

    fn name(&self) -> &'static str {
        "yolov8-pose"
    }
}

/// Decodes a YOLOv8-pose `[1, 56, n]` tensor (channel-major: row c holds channel c of every
/// candidate): centre x, centre y, w, h, score, then 17 × (x, y, confidence), in input pixels.
/// Drops candidates under `min_score`, then applies NMS at `iou_threshold`.
#[must_use]
pub fn decode_yolov8(
    values: &[f32],
    n: usize,
    letterbox: &Letterbox,
    min_score: f32,
    iou_threshold: f32,
) -> Vec<PoseDetection> {
    if values.len() < 56 * n {
        return Vec::new();
    }
    let at = |channel: usize, i: usize| values[channel * n + i];
    let mut candidates = Vec::new();
    for i in 0..n {
        let score = at(4, i);
        if score < min_score {
            continue;
        }
        let (cx, cy, w, h) = (at(0, i), at(1, i), at(2, i), at(3, i));
        let (x0, y0) = letterbox.to_image(cx - w / 2.0, cy - h / 2.0);
        let mut keypoints = [[0.0; 3]; 17];
        for (k, point) in keypoints.iter_mut().enumerate() {
            let (x, y) = letterbox.to_image(at(5 + 3 * k, i), at(6 + 3 * k, i));
            *point = [x, y, at(7 + 3 * k, i)];
        }
        candidates.push(PoseDetection {
            bbox: [x0, y0, w / letterbox.scale, h / letterbox.scale],
            score,
            keypoints,
        });
    }
    let boxes: Vec<[f32; 4]> = candidates.iter().map(|c| c.bbox).collect();
    let scores: Vec<f32> = candidates.iter().map(|c| c.score).collect();
    nms(&boxes, &scores, iou_threshold)
        .into_iter()
        .map(|i| candidates[i].clone())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn movenet_rows_map_back_through_the_letterbox() {
        let letterbox = Letterbox::fit_long_side(640, 480, 256, 32);
        let mut row = vec![0.0f32; 56];
        row[0] = 0.5; // nose y
        row[1] = 0.25; // nose x
        row[2] = 0.9;
        row[51..56].copy_from_slice(&[0.25, 0.125, 0.75, 0.375, 0.8]);
        let mut low = row.clone();
        low[55] = 0.1;
        row.extend(low);
        let people = decode_movenet(&row, &letterbox, 0.2);
        assert_eq!(people.len(), 1);
        let nose = people[0].keypoints[0];
        assert!((nose[0] - 160.0).abs() < 1e-3 && (nose[1] - 240.0).abs() < 1e-3);
        assert!((people[0].bbox[0] - 80.0).abs() < 1e-3);
        // Normalised to the 192-pixel input height: 0.5 × 192 / 0.4.
        assert!((people[0].bbox[3] - 240.0).abs() < 1e-3);
    }

    #[test]
    fn pose_format_parses() {
        assert_eq!("yolov8".parse::<PoseFormat>().unwrap(), PoseFormat::Yolov8);
        assert!("openpose".parse::<PoseFormat>().is_err());
    }
}
