//! Multi-person COCO-17 pose behind one trait: MoveNet MultiPose (default) and the YOLOv8-pose
//! output format, so a user can drop in an ultralytics `yolov8n-pose.onnx`.

use std::path::Path;

use crate::image::{Frame, Letterbox, iou, nms};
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
    /// The networks the last [`PoseEstimator::estimate`] ran (a multi-person detector: one
    /// detection, no crops).
    fn last_runs(&self) -> PoseRuns {
        PoseRuns {
            detections: 1,
            crops: 0,
        }
    }
    /// Forgets what earlier frames taught it (a new sequence). Stateless estimators ignore it.
    fn reset(&mut self) {}
}

/// How many pose networks one frame ran: what the frame's pose time paid for.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PoseRuns {
    /// Multi-person detector passes over the whole frame.
    pub detections: u32,
    /// Single-person passes over one person's crop ([`FollowPose`]).
    pub crops: u32,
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
            .map(crate::image::round_to_i32)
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

/// MoveNet Lightning's input side: it takes a fixed 192 × 192 square.
pub const SINGLE_POSE_INPUT: usize = 192;

/// MoveNet Lightning: the COCO-17 keypoints of the one person in a square crop, for a third of
/// MultiPose's work (0.54 against 1.46 GFLOP at 640 × 480).
#[derive(Debug)]
pub struct SinglePose {
    network: Network,
}

impl SinglePose {
    /// Loads `movenet-lightning.onnx` (int32 `[1, 192, 192, 3]` in, `[1, 1, 17, 3]` out).
    pub fn load(config: &RuntimeConfig, path: &Path) -> Result<Self> {
        Ok(Self {
            network: Network::load(config, path)?,
        })
    }

    /// The keypoints of the person in the square `[x, y, side]` of `frame` (it may reach past
    /// the border, which reads as black), in frame pixels.
    pub fn estimate_in(&mut self, frame: &Frame, region: [f32; 3]) -> Result<[[f32; 3]; 17]> {
        let [x, y, side] = region;
        let pixels: Vec<i32> = frame
            .crop_square(x, y, side, SINGLE_POSE_INPUT)
            .into_iter()
            .map(crate::image::round_to_i32)
            .collect();
        let n = SINGLE_POSE_INPUT as i64;
        let outputs = self.network.run(
            "MoveNet Lightning",
            InputTensor::I32(vec![1, n, n, 3], pixels),
        )?;
        match outputs.first() {
            Some(output) if output.values.len() == 51 => {
                Ok(decode_single_pose(&output.values, region))
            }
            Some(output) => Err(PerceptionError::ModelShape {
                path: self.network.path.clone(),
                reason: format!("output shape {:?}, expected [1, 1, 17, 3]", output.shape),
            }),
            None => Err(PerceptionError::ModelShape {
                path: self.network.path.clone(),
                reason: "no output".to_owned(),
            }),
        }
    }
}

/// Decodes MoveNet Lightning's 17 × (y, x, score), normalised to the square crop `[x, y, side]`,
/// into frame pixels.
#[must_use]
pub fn decode_single_pose(values: &[f32], region: [f32; 3]) -> [[f32; 3]; 17] {
    let [x0, y0, side] = region;
    let mut keypoints = [[0.0; 3]; 17];
    for (point, row) in keypoints.iter_mut().zip(values.chunks_exact(3)) {
        *point = [x0 + row[1] * side, y0 + row[0] * side, row[2]];
    }
    keypoints
}

/// Keypoints at or above this confidence span a followed person's extent.
const FOLLOW_KEYPOINT_CONFIDENCE: f32 = 0.3;
/// A followed person's crop: a square this many times the larger side of its last box, centred
/// on the box, so that a frame's motion stays inside it.
pub const FOLLOW_CROP_SCALE: f32 = 1.25;

/// Multi-person pose for less work: a multi-person detector finds people, then MoveNet
/// Lightning follows each on a crop around its last box. The detector runs on the first frame,
/// every `detect_every` frames after, on the frame after a followed person was lost (mean
/// keypoint confidence under `min_score`, or fewer than two keypoints confident in this frame
/// and the last: they walked out of view or turned away), on every frame after someone was
/// hidden (two crops settled on one person, or a detection found fewer people than were
/// followed) until it finds as many people as before or `search_when_hidden` frames have
/// passed, on every frame where two followed boxes overlap (a crop would hold both people),
/// and on every frame while nobody is followed. So a newcomer waits at most `detect_every` − 1
/// frames while others are in view, and a person who comes back from behind another within
/// `search_when_hidden` frames is found again at once. A followed person's box moves and
/// scales with its keypoints, so that its box-normalised features keep the detector's
/// framing. Deterministic: the state is the last frame's poses and frame counters.
pub struct FollowPose {
    detector: Box<dyn PoseEstimator>,
    single: SinglePose,
    detect_every: u32,
    /// Followed people below this mean keypoint confidence are lost.
    pub min_score: f32,
    /// Frames the detector runs on after someone was hidden (default 0: no search beyond the
    /// other rules).
    /// The pipeline sets the tracker's `max_missed`, so the detector searches for as long as
    /// the hidden person's track coasts and can take them back under their id.
    pub search_when_hidden: u32,
    followed: Vec<Followed>,
    frames_to_detect: u32,
    /// Frames of search left after someone was hidden, and how many people were followed
    /// before: the search ends early once the detector finds that many again.
    searching: u32,
    expected: usize,
    last_runs: PoseRuns,
}

impl std::fmt::Debug for FollowPose {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FollowPose")
            .field("detector", &self.detector.name())
            .field("detect_every", &self.detect_every)
            .field("followed", &self.followed.len())
            .finish_non_exhaustive()
    }
}

/// A person [`FollowPose`] follows: its last pose.
#[derive(Debug, Clone)]
struct Followed {
    pose: PoseDetection,
}

/// The largest change of scale a followed box takes in one frame (and its inverse the
/// smallest): a person walking at 1.5 m/s, 2 m from the camera, grows 5 % a frame at 15 fps.
const FOLLOW_MAX_SCALE_STEP: f32 = 1.25;

/// The centroid of `points` and their mean distance to it.
fn centroid_and_spread(points: &[[f32; 2]]) -> ([f32; 2], f32) {
    let n = points.len().max(1) as f32;
    let (sx, sy) = points
        .iter()
        .fold((0.0, 0.0), |(sx, sy), p| (sx + p[0], sy + p[1]));
    let centre = [sx / n, sy / n];
    let spread = points
        .iter()
        .map(|p| ((p[0] - centre[0]).powi(2) + (p[1] - centre[1]).powi(2)).sqrt())
        .sum::<f32>()
        / n;
    (centre, spread)
}

impl Followed {
    /// The square this person is looked for in next.
    fn crop(&self) -> [f32; 3] {
        let [x, y, w, h] = self.pose.bbox;
        let side = w.max(h).max(1.0) * FOLLOW_CROP_SCALE;
        [x + w / 2.0 - side / 2.0, y + h / 2.0 - side / 2.0, side]
    }

    /// Moves to this frame's keypoints; `None` when the person is lost (mean confidence under
    /// `min_score`, or fewer than two keypoints confident in both frames). The box moves with
    /// the keypoints confident in both frames: it keeps its place relative to their centroid,
    /// scaled by their spread, so it keeps the detector's framing whichever points are seen.
    fn update(&self, keypoints: [[f32; 3]; 17], min_score: f32) -> Option<Self> {
        let score = keypoints.iter().map(|p| p[2]).sum::<f32>() / 17.0;
        if score < min_score {
            return None;
        }
        let (old, new): (Vec<[f32; 2]>, Vec<[f32; 2]>) = self
            .pose
            .keypoints
            .iter()
            .zip(&keypoints)
            .filter(|(a, b)| {
                a[2] >= FOLLOW_KEYPOINT_CONFIDENCE && b[2] >= FOLLOW_KEYPOINT_CONFIDENCE
            })
            .map(|(a, b)| ([a[0], a[1]], [b[0], b[1]]))
            .unzip();
        if old.len() < 2 {
            return None;
        }
        let (old_centre, old_spread) = centroid_and_spread(&old);
        let (new_centre, new_spread) = centroid_and_spread(&new);
        let scale = if old_spread > 1.0 {
            (new_spread / old_spread).clamp(1.0 / FOLLOW_MAX_SCALE_STEP, FOLLOW_MAX_SCALE_STEP)
        } else {
            1.0
        };
        let [x, y, w, h] = self.pose.bbox;
        let cx = new_centre[0] + scale * (x + w / 2.0 - old_centre[0]);
        let cy = new_centre[1] + scale * (y + h / 2.0 - old_centre[1]);
        let (w, h) = (w * scale, h * scale);
        Some(Self {
            pose: PoseDetection {
                bbox: [cx - w / 2.0, cy - h / 2.0, w, h],
                score,
                keypoints,
            },
        })
    }
}

impl FollowPose {
    /// Follows the people `detector` finds with `single`, running `detector` every
    /// `detect_every` frames (at least 1; 1 runs it on every frame and never follows).
    pub fn new(
        detector: Box<dyn PoseEstimator>,
        single: SinglePose,
        detect_every: u32,
    ) -> Result<Self> {
        if detect_every == 0 {
            return Err(PerceptionError::InvalidConfig {
                what: "detect_every",
                reason: "0: expected at least 1 (frames between multi-person detections)"
                    .to_owned(),
            });
        }
        Ok(Self {
            detector,
            single,
            detect_every,
            min_score: 0.2,
            search_when_hidden: 0,
            followed: Vec::new(),
            frames_to_detect: 0,
            searching: 0,
            expected: 0,
            last_runs: PoseRuns::default(),
        })
    }

    /// Searches with the detector until it finds `followed` people again, for at most
    /// `search_when_hidden` frames.
    fn start_search(&mut self, followed: usize) {
        self.expected = if self.searching > 0 {
            self.expected.max(followed)
        } else {
            followed
        };
        self.searching = self.search_when_hidden;
    }

    fn detect(&mut self, frame: &Frame) -> Result<Vec<PoseDetection>> {
        let people = self.detector.estimate(frame)?;
        if people.len() < self.followed.len() {
            // Someone followed a frame ago is not found: most likely hidden behind another.
            self.start_search(self.followed.len());
        } else if people.len() >= self.expected {
            self.searching = 0;
        }
        self.followed = people
            .iter()
            .map(|pose| Followed { pose: pose.clone() })
            .collect();
        self.frames_to_detect = self.detect_every - 1;
        self.last_runs = PoseRuns {
            detections: 1,
            crops: 0,
        };
        Ok(people)
    }

    fn follow(&mut self, frame: &Frame) -> Result<Vec<PoseDetection>> {
        let mut next: Vec<Followed> = Vec::with_capacity(self.followed.len());
        let mut lost = false;
        for person in &self.followed {
            let keypoints = self.single.estimate_in(frame, person.crop())?;
            match person.update(keypoints, self.min_score) {
                Some(moved) => next.push(moved),
                None => lost = true,
            }
        }
        self.last_runs = PoseRuns {
            detections: 0,
            crops: self.followed.len() as u32,
        };
        // Two crops that settled on one person: the better-scored keeps it.
        let boxes: Vec<[f32; 4]> = next.iter().map(|p| p.pose.bbox).collect();
        let scores: Vec<f32> = next.iter().map(|p| p.pose.score).collect();
        let kept = nms(&boxes, &scores, 0.5);
        let merged = kept.len() < next.len();
        self.followed = kept.into_iter().map(|i| next[i].clone()).collect();
        if merged {
            // One of them is likely hidden behind the other.
            self.start_search(next.len());
        }
        if lost || merged {
            self.frames_to_detect = 0;
        } else {
            self.frames_to_detect = self.frames_to_detect.saturating_sub(1);
        }
        Ok(self.followed.iter().map(|p| p.pose.clone()).collect())
    }
}

/// Whether two followed people's boxes overlap: a crop would then hold both, and a
/// single-person network may settle on either.
fn crowded(followed: &[Followed]) -> bool {
    followed.iter().enumerate().any(|(i, a)| {
        followed[i + 1..]
            .iter()
            .any(|b| iou(a.pose.bbox, b.pose.bbox) > 0.0)
    })
}

impl PoseEstimator for FollowPose {
    fn estimate(&mut self, frame: &Frame) -> Result<Vec<PoseDetection>> {
        let searching = self.searching > 0;
        self.searching = self.searching.saturating_sub(1);
        if self.followed.is_empty()
            || self.frames_to_detect == 0
            || searching
            || crowded(&self.followed)
        {
            self.detect(frame)
        } else {
            self.follow(frame)
        }
    }

    fn name(&self) -> &'static str {
        "movenet-lightning-follow"
    }

    fn last_runs(&self) -> PoseRuns {
        self.last_runs
    }

    fn reset(&mut self) {
        self.detector.reset();
        self.followed.clear();
        self.frames_to_detect = 0;
        self.searching = 0;
        self.expected = 0;
    }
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

    /// A person of confident keypoints laid on a grid around (`cx`, `cy`), `size` apart.
    fn person(cx: f32, cy: f32, size: f32, confidence: f32) -> PoseDetection {
        let mut keypoints = [[0.0; 3]; 17];
        for (k, point) in keypoints.iter_mut().enumerate() {
            let (col, row) = ((k % 3) as f32 - 1.0, (k / 3) as f32 - 2.0);
            *point = [cx + col * size, cy + row * size, confidence];
        }
        PoseDetection {
            bbox: [cx - 2.0 * size, cy - 3.0 * size, 4.0 * size, 6.0 * size],
            score: 0.8,
            keypoints,
        }
    }

    #[test]
    fn single_pose_rows_map_back_through_the_crop() {
        let mut values = vec![0.0f32; 51];
        values[..3].copy_from_slice(&[0.25, 0.5, 0.9]); // nose: y, x, score
        values[48..].copy_from_slice(&[1.0, 0.0, 0.1]); // right ankle
        let keypoints = decode_single_pose(&values, [100.0, 50.0, 200.0]);
        assert_eq!(keypoints[0], [200.0, 100.0, 0.9]);
        assert_eq!(keypoints[16], [100.0, 250.0, 0.1]);
    }

    #[test]
    fn a_followed_box_moves_and_scales_with_its_keypoints() {
        let before = Followed {
            pose: person(100.0, 200.0, 10.0, 0.9),
        };
        // The crop is the box's larger side × FOLLOW_CROP_SCALE, centred on the box.
        let [x, y, side] = before.crop();
        assert!((side - 60.0 * FOLLOW_CROP_SCALE).abs() < 1e-4);
        assert!((x + side / 2.0 - 100.0).abs() < 1e-4 && (y + side / 2.0 - 200.0).abs() < 1e-4);
        // Moved by (30, −10) and 10 % larger: the box follows, keeping its framing.
        let moved = before
            .update(person(130.0, 190.0, 11.0, 0.9).keypoints, 0.2)
            .expect("still followed");
        let want = person(130.0, 190.0, 11.0, 0.9).bbox;
        for (got, want) in moved.pose.bbox.iter().zip(want) {
            assert!(
                (got - want).abs() < 1e-3,
                "{:?} against {want:?}",
                moved.pose.bbox
            );
        }
        assert!((moved.pose.score - 0.9).abs() < 1e-6);
        // A jump in scale is held to FOLLOW_MAX_SCALE_STEP a frame.
        let jumped = before
            .update(person(100.0, 200.0, 30.0, 0.9).keypoints, 0.2)
            .expect("still followed");
        assert!((jumped.pose.bbox[3] - 60.0 * FOLLOW_MAX_SCALE_STEP).abs() < 1e-3);
        // Lost: too little confidence, or under two points confident in both frames.
        assert!(
            before
                .update(person(100.0, 200.0, 10.0, 0.1).keypoints, 0.2)
                .is_none()
        );
        let mut one_common = person(100.0, 200.0, 10.0, 0.9).keypoints;
        for point in one_common.iter_mut().skip(1) {
            point[2] = 0.29;
        }
        assert!(before.update(one_common, 0.2).is_none());
    }

    #[test]
    fn overlapping_followed_boxes_call_for_the_detector() {
        let at = |cx: f32| Followed {
            pose: person(cx, 200.0, 10.0, 0.9),
        };
        // Boxes are 40 wide: centres 41 apart do not touch, 39 apart do.
        assert!(!crowded(&[at(100.0), at(141.0), at(300.0)]));
        assert!(crowded(&[at(100.0), at(300.0), at(139.0)]));
        assert!(!crowded(&[at(100.0)]));
    }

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
