//! Stable person ids across frames: greedy assignment on a blend of box IoU and keypoint
//! similarity against each track's constant-velocity prediction.

use crate::image::iou;
use crate::pose::PoseDetection;

/// Tracker settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerConfig {
    /// A detection joins a track only at or above this similarity (0..1).
    pub min_similarity: f32,
    /// Frames a track survives unseen (coasting on its velocity) before it is dropped; a person
    /// who comes back later gets a new id.
    pub max_missed: u32,
    /// Weight of box IoU against keypoint similarity.
    pub iou_weight: f32,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            min_similarity: 0.2,
            max_missed: 15,
            iou_weight: 0.5,
        }
    }
}

#[derive(Debug, Clone)]
struct Track {
    id: u32,
    bbox: [f32; 4],
    keypoints: [[f32; 3]; 17],
    velocity: [f32; 2],
    missed: u32,
}

impl Track {
    fn predicted(&self) -> ([f32; 4], [[f32; 3]; 17]) {
        let steps = (self.missed + 1) as f32;
        let (dx, dy) = (self.velocity[0] * steps, self.velocity[1] * steps);
        let mut keypoints = self.keypoints;
        for point in &mut keypoints {
            point[0] += dx;
            point[1] += dy;
        }
        (
            [
                self.bbox[0] + dx,
                self.bbox[1] + dy,
                self.bbox[2],
                self.bbox[3],
            ],
            keypoints,
        )
    }
}

/// Object keypoint similarity with one shared κ: mean over points confident in both of
/// exp(−d² / (2 s² κ²)), s² = box area.
fn keypoint_similarity(a: &[[f32; 3]; 17], b: &[[f32; 3]; 17], bbox: [f32; 4]) -> f32 {
    const KAPPA: f32 = 0.1;
    let scale = (bbox[2] * bbox[3]).max(1.0);
    let (mut sum, mut count) = (0.0, 0);
    for (p, q) in a.iter().zip(b) {
        if p[2] < 0.2 || q[2] < 0.2 {
            continue;
        }
        let d2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
        sum += (-d2 / (2.0 * scale * KAPPA * KAPPA)).exp();
        count += 1;
    }
    if count == 0 { 0.0 } else { sum / count as f32 }
}

/// exp(−(d / h)² / (2 · 0.3²)) × (smaller / larger height), d the distance of the box centres
/// and h the larger box height: 1 for the same place and size, ≈ 0.7 a quarter-height apart.
fn centre_similarity(a: [f32; 4], b: [f32; 4]) -> f32 {
    let h = a[3].max(b[3]).max(1.0);
    let dx = (a[0] + a[2] / 2.0) - (b[0] + b[2] / 2.0);
    let dy = (a[1] + a[3] / 2.0) - (b[1] + b[3] / 2.0);
    let d2 = (dx * dx + dy * dy) / (h * h);
    (-d2 / (2.0 * 0.09)).exp() * (a[3].min(b[3]) / h)
}

/// Assigns track ids to pose detections frame by frame.
#[derive(Debug, Clone)]
pub struct Tracker {
    config: TrackerConfig,
    tracks: Vec<Track>,
    next_id: u32,
}

impl Tracker {
    /// An empty tracker; ids start at 1.
    #[must_use]
    pub fn new(config: TrackerConfig) -> Self {
        Self {
            config,
            tracks: Vec::new(),
            next_id: 1,
        }
    }

    /// Forgets every track (a new sequence).
    pub fn reset(&mut self) {
        self.tracks.clear();
        self.next_id = 1;
    }

    /// One frame's detections in, one id per detection out (same order).
    pub fn update(&mut self, detections: &[PoseDetection]) -> Vec<u32> {
        let predictions: Vec<_> = self.tracks.iter().map(Track::predicted).collect();
        let mut pairs = Vec::new();
        for (t, (pred_box, pred_points)) in predictions.iter().enumerate() {
            for (d, detection) in detections.iter().enumerate() {
                let overlap = self.config.iou_weight * iou(*pred_box, detection.bbox)
                    + (1.0 - self.config.iou_weight)
                        * keypoint_similarity(pred_points, &detection.keypoints, detection.bbox);
                // Fast lateral motion (a person crossing close to the camera, or the camera
                // panning) leaves consecutive boxes without overlap: also accept a near centre
                // at a similar size.
                let similarity = overlap.max(centre_similarity(*pred_box, detection.bbox));
                if similarity >= self.config.min_similarity {
                    pairs.push((similarity, t, d));
                }
            }
        }
        // Best pairs first; ties broken by index so that the result is deterministic.
        pairs.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        let mut track_taken = vec![false; self.tracks.len()];
        let mut ids = vec![0u32; detections.len()];
        for (_, t, d) in pairs {
            if track_taken[t] || ids[d] != 0 {
                continue;
            }
            track_taken[t] = true;
            ids[d] = self.tracks[t].id;
            let track = &mut self.tracks[t];
            let steps = (track.missed + 1) as f32;
            let centre = |b: [f32; 4]| [b[0] + b[2] / 2.0, b[1] + b[3] / 2.0];
            let (old, new) = (centre(track.bbox), centre(detections[d].bbox));
            let measured = [(new[0] - old[0]) / steps, (new[1] - old[1]) / steps];
            // Smoothed velocity: enough to carry a track through a short occlusion.
            track.velocity = [
                0.5 * track.velocity[0] + 0.5 * measured[0],
                0.5 * track.velocity[1] + 0.5 * measured[1],
            ];
            track.bbox = detections[d].bbox;
            track.keypoints = detections[d].keypoints;
            track.missed = 0;
        }
        for (t, taken) in track_taken.iter().enumerate() {
            if !taken {
                self.tracks[t].missed += 1;
            }
        }
        let max_missed = self.config.max_missed;
        self.tracks.retain(|t| t.missed <= max_missed);
        for (d, id) in ids.iter_mut().enumerate() {
            if *id == 0 {
                *id = self.next_id;
                self.next_id += 1;
                self.tracks.push(Track {
                    id: *id,
                    bbox: detections[d].bbox,
                    keypoints: detections[d].keypoints,
                    velocity: [0.0; 2],
                    missed: 0,
                });
            }
        }
        ids
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn person(x: f32) -> PoseDetection {
        let mut keypoints = [[0.0; 3]; 17];
        for (k, p) in keypoints.iter_mut().enumerate() {
            *p = [
                x + 20.0 + (k % 3) as f32 * 10.0,
                40.0 + k as f32 * 15.0,
                0.9,
            ];
        }
        PoseDetection {
            bbox: [x, 30.0, 60.0, 270.0],
            score: 0.8,
            keypoints,
        }
    }

    #[test]
    fn ids_survive_motion_and_crossing() {
        let mut tracker = Tracker::new(TrackerConfig::default());
        // Two people walking towards each other 8 px per frame, crossing at frame 25.
        let mut left_id = 0;
        let mut right_id = 0;
        for frame in 0..50 {
            let a = 100.0 + 8.0 * frame as f32;
            let b = 500.0 - 8.0 * frame as f32;
            // While they overlap, the one behind is not detected (occluded).
            let detections: Vec<_> = if (a - b).abs() < 40.0 {
                vec![person(a)]
            } else {
                vec![person(a), person(b)]
            };
            let ids = tracker.update(&detections);
            if frame == 0 {
                (left_id, right_id) = (ids[0], ids[1]);
            }
            assert_eq!(ids[0], left_id, "frame {frame}");
            if detections.len() == 2 {
                assert_eq!(ids[1], right_id, "frame {frame}");
            }
        }
    }

    #[test]
    fn a_fast_walker_keeps_its_id_without_box_overlap() {
        let mut tracker = Tracker::new(TrackerConfig::default());
        let narrow = |x: f32| {
            let mut p = person(x);
            p.bbox[2] = 40.0;
            p
        };
        let first = tracker.update(&[narrow(600.0)])[0];
        for step in 1..10 {
            // 48 px per frame, wider than the box: no IoU between consecutive frames.
            let ids = tracker.update(&[narrow(600.0 - 48.0 * step as f32)]);
            assert_eq!(ids[0], first, "step {step}");
        }
    }

    #[test]
    fn a_person_gone_too_long_comes_back_with_a_new_id() {
        let mut tracker = Tracker::new(TrackerConfig {
            max_missed: 3,
            ..TrackerConfig::default()
        });
        let first = tracker.update(&[person(100.0)])[0];
        assert_eq!(tracker.update(&[person(102.0)])[0], first);
        for _ in 0..5 {
            tracker.update(&[]);
        }
        let again = tracker.update(&[person(104.0)])[0];
        assert_ne!(again, first);
    }
}
