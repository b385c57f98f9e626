//! Where a lockstep frame's wall time goes on its way round the loop: the sim and each node
//! mark the moment a frame reaches a point (rendered, published, received, answered), and
//! [`Timeline::legs`] averages the time between consecutive points over every frame that
//! passed them all. The nodes must share the runner's process (an external node's clock is
//! its own), so `bench scenario` uses it on its in-process lockstep runs. The marks read the
//! wall clock only; nothing they record reaches a message or a result.

use std::sync::Mutex;
use std::time::Instant;

/// A point on a frame's way round the lockstep loop, in the order a serial frame passes them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Point {
    /// The sim starts the frame: people's motion, physics, render and truth.
    SimStart,
    /// The frame is rendered.
    Rendered,
    /// Its camera info, arm state and image are on the bus.
    ImagePublished,
    /// The perception node has decoded the image.
    PoseStart,
    /// The pose stage is done.
    PoseDone,
    /// The person stage (faces, emotion, tracks, features) takes the frame.
    PeopleStart,
    /// Its people are on the bus.
    PeoplePublished,
    /// The intent node has decoded them.
    IntentStart,
    /// Its intent state is on the bus.
    IntentPublished,
    /// The arm node has decoded it.
    ArmStart,
    /// Its command is on the bus.
    ArmPublished,
    /// The sim has collected the frame's answers and applies the command.
    Collected,
}

/// Every point in loop order.
pub const POINTS: [Point; 12] = [
    Point::SimStart,
    Point::Rendered,
    Point::ImagePublished,
    Point::PoseStart,
    Point::PoseDone,
    Point::PeopleStart,
    Point::PeoplePublished,
    Point::IntentStart,
    Point::IntentPublished,
    Point::ArmStart,
    Point::ArmPublished,
    Point::Collected,
];

/// The name of the leg that ends at `POINTS[i + 1]`, and of the last one, from a frame's
/// collection to the next frame's start (applying the command, records, progress).
pub const LEG_NAMES: [&str; 12] = [
    "sim_render",
    "sim_publish",
    "bus_image_to_perception",
    "pose",
    "handoff_to_person_stage",
    "person_stage",
    "bus_people_to_intent",
    "intent",
    "bus_intent_to_arm",
    "arm",
    "bus_command_to_sim",
    "sim_apply_to_next_frame",
];

/// Marks of one run, shared by the runner and the nodes of its process.
#[derive(Debug)]
pub struct Timeline {
    origin: Instant,
    marks: Mutex<Vec<(Point, u64, u64)>>,
}

impl Default for Timeline {
    fn default() -> Self {
        Self::new()
    }
}

impl Timeline {
    /// An empty timeline; its clock starts now.
    #[must_use]
    pub fn new() -> Self {
        Self {
            origin: Instant::now(),
            marks: Mutex::new(Vec::new()),
        }
    }

    /// Frame `frame` reaches `point` now.
    pub fn mark(&self, point: Point, frame: u64) {
        let at_us = u64::try_from(self.origin.elapsed().as_micros()).unwrap_or(u64::MAX);
        self.record(point, frame, at_us);
    }

    /// Frame `frame` reached `point` at `at_us` microseconds after the timeline began (the
    /// unit tests give the times themselves).
    fn record(&self, point: Point, frame: u64, at_us: u64) {
        // A poisoned lock only means a marking thread panicked; its marks are still sound.
        let mut marks = self
            .marks
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        marks.push((point, frame, at_us));
    }

    /// The mean milliseconds of each leg, in loop order, over the frames that reached every
    /// point (the last leg over those whose next frame started too), and how many frames
    /// those were. A frame marked twice at one point (a case run again under the same frame
    /// numbers) keeps its first mark of each point within its case: marks are read in order,
    /// and a new [`Point::SimStart`] of a frame number starts that frame afresh.
    #[must_use]
    pub fn legs(&self) -> (Vec<(&'static str, f64)>, usize) {
        let marks = self
            .marks
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        // Frames in the order their sim starts came, each with its points' times.
        let mut frames: Vec<(u64, [Option<u64>; POINTS.len()])> = Vec::new();
        let mut latest: std::collections::HashMap<u64, usize> = std::collections::HashMap::new();
        for &(point, frame, at) in marks.iter() {
            let slot = point as usize;
            if point == Point::SimStart {
                latest.insert(frame, frames.len());
                frames.push((frame, [None; POINTS.len()]));
            }
            let Some(&index) = latest.get(&frame) else {
                continue;
            };
            let times = &mut frames[index].1;
            if times[slot].is_none() {
                times[slot] = Some(at);
            }
        }
        let mut sums = [0.0f64; POINTS.len()];
        let mut counts = [0usize; POINTS.len()];
        let mut complete = 0usize;
        for (i, (frame, times)) in frames.iter().enumerate() {
            let Some(all) = times.iter().copied().collect::<Option<Vec<u64>>>() else {
                continue;
            };
            complete += 1;
            for leg in 0..POINTS.len() - 1 {
                sums[leg] += all[leg + 1].saturating_sub(all[leg]) as f64 / 1e3;
                counts[leg] += 1;
            }
            let next = frames
                .get(i + 1)
                .filter(|(next, _)| *next == frame + 1)
                .and_then(|(_, t)| t[0]);
            if let Some(next_start) = next {
                let last = POINTS.len() - 1;
                sums[last] += next_start.saturating_sub(all[last]) as f64 / 1e3;
                counts[last] += 1;
            }
        }
        let legs = LEG_NAMES
            .iter()
            .zip(sums.iter().zip(&counts))
            .map(|(name, (&sum, &count))| (*name, sum / count.max(1) as f64))
            .collect();
        (legs, complete)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn legs_are_the_mean_times_between_consecutive_points_of_complete_frames() {
        let timeline = Timeline::new();
        // Frame 0: each leg i takes i + 1 ms; frame 1 twice as long; frame 2 never answered.
        for (frame, scale) in [(0u64, 1u64), (1, 2)] {
            let base = frame * 1_000_000;
            let mut at = base;
            for (i, point) in POINTS.iter().enumerate() {
                timeline.record(*point, frame, at);
                at += (i as u64 + 1) * 1000 * scale;
            }
        }
        timeline.record(Point::SimStart, 2, 3_000_000);
        timeline.record(Point::Rendered, 2, 3_001_000);
        let (legs, complete) = timeline.legs();
        assert_eq!(complete, 2);
        assert_eq!(legs.len(), POINTS.len());
        for (i, (name, ms)) in legs.iter().take(POINTS.len() - 1).enumerate() {
            assert_eq!(*name, LEG_NAMES[i]);
            assert!((ms - 1.5 * (i as f64 + 1.0)).abs() < 1e-9, "{name}: {ms}");
        }
        // The last leg: frame 0's collection (66 ms) to frame 1's start (1,000 ms); frame 1's
        // successor never completed, but it started, so it counts too.
        let (name, ms) = legs[POINTS.len() - 1];
        assert_eq!(name, "sim_apply_to_next_frame");
        let frame0_collected = (1..POINTS.len() as u64).sum::<u64>() * 1000;
        let frame1_collected = 1_000_000 + (1..POINTS.len() as u64).sum::<u64>() * 2000;
        let expected =
            ((1_000_000 - frame0_collected) + (3_000_000 - frame1_collected)) as f64 / 2e3;
        assert!((ms - expected).abs() < 1e-9, "{ms} against {expected}");
    }

    #[test]
    fn a_case_run_again_under_the_same_frame_numbers_starts_its_frames_afresh() {
        let timeline = Timeline::new();
        for run in 0..2u64 {
            for (i, point) in POINTS.iter().enumerate() {
                // The second run's legs are all 3 ms.
                let step = if run == 0 { 1000 } else { 3000 };
                timeline.record(*point, 0, run * 10_000_000 + i as u64 * step);
            }
        }
        let (legs, complete) = timeline.legs();
        assert_eq!(complete, 2);
        assert!((legs[0].1 - 2.0).abs() < 1e-9, "{}", legs[0].1);
        // Same frame number twice: not frame k and k + 1, so no last leg.
        assert_eq!(legs[POINTS.len() - 1].1, 0.0);
    }
}
