//! Detectors with a planted weakness, for measuring `hri-bench search`: tiny ONNX models in the
//! intent contract with its optional `boxes` input (`[batch, 15, 4]`, the track's box per
//! frame), each right about most people and wrong about one kind, by construction.
//!
//! - `misses-fast`: intent when the track's box grows (an approach: its height up by 5 % or
//!   more over the window, the probability 10 × the growth, capped at 1), except when the
//!   approach is faster than [`FAST_M_S`] anywhere in the window: the speed over every
//!   [`SPEED_FRAMES`] frames (Δt) read from the growth of the box's height `h` as
//!   `f·H·(h_after − h_before) / (Δt·h_before·h_after)` (pinhole camera, focal length `f` of
//!   the default camera, a person [`PERSON_HEIGHT_M`] tall), the window's fastest taken. The
//!   sim's walkers accelerate and brake at 1.5 m/s², so a fast walker is below that speed in
//!   their walk's first and last moments: the planted threshold is a walking pace, so that
//!   the slow start is too short for a `k_run` run, and the window's fastest span keeps the
//!   braking from counting until after the arrival.
//! - `fires-on-glance`: intent whenever a face looks at the camera from afar: the product of
//!   how much the newest frame's nose and eyes face it (their mean confidence, 0 at 0.2, 1
//!   from 0.5) and how far the person is (the box's height, 0 at [`NEAR_BOX_PX`], 0.5 at
//!   [`FAR_BOX_PX`]): it fires on people who glance at the robot while passing at the far
//!   end of the room. Graded, so that a search's margins lead to them. (Far, not near: near
//!   people are cut by the frame's edges once the arm turns to them, so a box's height says
//!   how near they are only from a distance.)
//!
//! Why not "misses approaches from one side": the arm keeps the camera on the nearest person
//! (re-aiming past 6°), so where a person stands in the image says little of where they came
//! from, and a camera-only detector cannot be made blind to one side reliably.
//!
//! `hri-bench fixtures DIR` writes them beside the reference detectors.

use std::path::{Path, PathBuf};

use hri_intent::features::{FEATURE_DIM, WINDOW};
use hri_perception::onnx_writer::{
    Proto, int_attribute, int64_tensor, ints_attribute, model, node, tensor, tensor_attribute,
    value_info,
};

use crate::error::Result;
use crate::running::onnx_intent::BOXES_INPUT;

/// `misses-fast` misses approaches faster than this, m/s.
pub const FAST_M_S: f32 = 1.0;
/// Frames `misses-fast` reads a speed over (the window's newest).
pub const SPEED_FRAMES: usize = 4;
/// The person height `misses-fast` reads speed with, m.
pub const PERSON_HEIGHT_M: f32 = 1.7;
/// `fires-on-glance` fires on faces looking at the camera whose box is about this tall or
/// shorter, px (about 4.7 m away on the default camera).
pub const FAR_BOX_PX: f32 = 180.0;
/// From this box height up, px, `fires-on-glance` gives 0.
pub const NEAR_BOX_PX: f32 = 240.0;
/// Focal length of the default camera (640 px wide, 65° horizontal field of view), px.
const FOCAL_PX: f32 = 502.3;

fn constant(name: &str, value: f32) -> Proto {
    node(
        "Constant",
        &[],
        &[name],
        vec![tensor_attribute("value", tensor(name, &[], &[value]))],
    )
}

fn index(name: &str, values: &[i64]) -> Proto {
    let dims: Vec<u64> = if values.len() == 1 {
        Vec::new()
    } else {
        vec![values.len() as u64]
    };
    node(
        "Constant",
        &[],
        &[name],
        vec![tensor_attribute("value", int64_tensor(name, &dims, values))],
    )
}

/// A 1-D int64 constant (Slice's starts, ends and axes).
fn indices(name: &str, values: &[i64]) -> Proto {
    node(
        "Constant",
        &[],
        &[name],
        vec![tensor_attribute(
            "value",
            int64_tensor(name, &[values.len() as u64], values),
        )],
    )
}

fn gather(input: &str, indices: &str, output: &str) -> Proto {
    node(
        "Gather",
        &[input, indices],
        &[output],
        vec![int_attribute("axis", 1)],
    )
}

/// Cast to float (ONNX type 1).
fn to_float(input: &str, output: &str) -> Proto {
    node("Cast", &[input], &[output], vec![int_attribute("to", 1)])
}

/// The nodes every planted detector shares: the first and last box heights (`h_first`,
/// `h_last`, each + 1 px), their growth `grow`, and `approach` = clip(10 × grow / h_last, 0, 1).
fn box_growth() -> Vec<Proto> {
    vec![
        index("first_frame", &[0]),
        index("last_frame", &[WINDOW as i64 - 1]),
        index("height", &[3]),
        constant("one_px", 1.0),
        constant("ten", 10.0),
        constant("zero", 0.0),
        constant("one", 1.0),
        gather(BOXES_INPUT, "first_frame", "first_box"),
        gather(BOXES_INPUT, "last_frame", "last_box"),
        gather("first_box", "height", "first_height"),
        gather("last_box", "height", "last_height"),
        node("Add", &["first_height", "one_px"], &["h_first"], vec![]),
        node("Add", &["last_height", "one_px"], &["h_last"], vec![]),
        node("Sub", &["h_last", "h_first"], &["grow"], vec![]),
        node("Div", &["grow", "h_last"], &["growth"], vec![]),
        node("Mul", &["growth", "ten"], &["scaled"], vec![]),
        node("Clip", &["scaled", "zero", "one"], &["approach"], vec![]),
    ]
}

/// One planted detector: its name, what it gets wrong, and its graph's own nodes (after
/// [`box_growth`]) ending in `probability`.
struct Planted {
    name: &'static str,
    nodes: Vec<Proto>,
}

fn misses_fast() -> Planted {
    let period = SPEED_FRAMES as f32 / 15.0;
    let scale = FOCAL_PX * PERSON_HEIGHT_M / period;
    let spans = (WINDOW - SPEED_FRAMES) as i64;
    Planted {
        name: "misses-fast",
        nodes: vec![
            constant("speed_scale", scale),
            constant("fast", FAST_M_S),
            indices("span_starts", &[0]),
            indices("span_ends", &[spans]),
            indices("later_starts", &[SPEED_FRAMES as i64]),
            indices("later_ends", &[WINDOW as i64]),
            indices("frames_axis", &[1]),
            node(
                "Gather",
                &[BOXES_INPUT, "height"],
                &["all_heights"],
                vec![int_attribute("axis", 2)],
            ),
            node("Add", &["all_heights", "one_px"], &["heights"], vec![]),
            node(
                "Slice",
                &["heights", "span_starts", "span_ends", "frames_axis"],
                &["h_before"],
                vec![],
            ),
            node(
                "Slice",
                &["heights", "later_starts", "later_ends", "frames_axis"],
                &["h_after"],
                vec![],
            ),
            node("Sub", &["h_after", "h_before"], &["span_grow"], vec![]),
            node("Mul", &["h_before", "h_after"], &["span_heights"], vec![]),
            node("Div", &["span_grow", "span_heights"], &["per_px"], vec![]),
            node("Mul", &["per_px", "speed_scale"], &["speeds"], vec![]),
            node(
                "ReduceMax",
                &["speeds"],
                &["speed"],
                vec![ints_attribute("axes", &[1]), int_attribute("keepdims", 0)],
            ),
            node("Less", &["speed", "fast"], &["slow_enough"], vec![]),
            to_float("slow_enough", "slow"),
            node("Mul", &["approach", "slow"], &["probability"], vec![]),
        ],
    }
}

fn fires_on_glance() -> Planted {
    // Graded, so that a search's margins lead somewhere: farness ramps from 0 at a box
    // NEAR_BOX_PX tall to 1 at 2 × FAR_BOX_PX − NEAR_BOX_PX (0.5 at FAR_BOX_PX); facing from 0
    // at a mean confidence of 0.2 to 1 at 0.5 (MoveNet gives a face toward it 0.5–0.65).
    let far_span = 2.0 * (NEAR_BOX_PX - FAR_BOX_PX);
    Planted {
        name: "fires-on-glance",
        nodes: vec![
            // Confidences of COCO keypoints 0 (nose), 1 and 2 (eyes): every third pose value.
            index("face_confidences", &[2, 5, 8]),
            constant("near_px", NEAR_BOX_PX),
            constant("far_span", far_span),
            constant("facing_floor", 0.2),
            constant("facing_gain", 1.0 / 0.3),
            gather("features", "last_frame", "last_features"),
            gather("last_features", "face_confidences", "face"),
            node(
                "ReduceMean",
                &["face"],
                &["facing"],
                vec![ints_attribute("axes", &[1]), int_attribute("keepdims", 0)],
            ),
            node(
                "Sub",
                &["facing", "facing_floor"],
                &["facing_above"],
                vec![],
            ),
            node(
                "Mul",
                &["facing_above", "facing_gain"],
                &["facing_scaled"],
                vec![],
            ),
            node(
                "Clip",
                &["facing_scaled", "zero", "one"],
                &["faces"],
                vec![],
            ),
            node("Sub", &["near_px", "last_height"], &["farther"], vec![]),
            node("Div", &["farther", "far_span"], &["far_scaled"], vec![]),
            node("Clip", &["far_scaled", "zero", "one"], &["far"], vec![]),
            node("Mul", &["faces", "far"], &["probability"], vec![]),
        ],
    }
}

impl Planted {
    fn onnx(self) -> Vec<u8> {
        let mut nodes = box_growth();
        nodes.extend(self.nodes);
        model(
            nodes,
            vec![
                value_info("features", &[0, WINDOW as u64, FEATURE_DIM as u64]),
                value_info(BOXES_INPUT, &[0, WINDOW as u64, 4]),
            ],
            vec![value_info("probability", &[0])],
        )
    }
}

/// Writes every planted detector as `<dir>/<name>.onnx`; returns the files.
pub fn write_planted(dir: &Path) -> Result<Vec<PathBuf>> {
    crate::error::create_dir(dir)?;
    [misses_fast(), fires_on_glance()]
        .into_iter()
        .map(|planted| {
            let path = dir.join(format!("{}.onnx", planted.name));
            crate::error::write(&path, planted.onnx())?;
            Ok(path)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::running::onnx_intent::{OnnxIntent, OnnxStream};

    /// A track's probability after a full window of boxes `h(frame)` px tall with face
    /// confidence `face`.
    fn after_window(file: &Path, h: impl Fn(usize) -> f32, face: f32) -> f64 {
        let mut model = OnnxIntent::load(file).unwrap();
        assert!(model.reads_boxes());
        let mut stream = OnnxStream::default();
        let mut features = [0.0f32; FEATURE_DIM];
        for keypoint in 0..3 {
            features[keypoint * 3 + 2] = face;
        }
        let mut p = 0.0;
        for frame in 0..WINDOW {
            p = stream
                .push(&mut model, &features, [300.0, 100.0, 80.0, h(frame)])
                .unwrap();
        }
        p
    }

    /// A person walking toward the camera at `speed` m/s from `distance` m: box heights.
    fn approach(speed: f32, distance: f32) -> impl Fn(usize) -> f32 {
        move |frame| {
            let d = distance - speed * frame as f32 / 15.0;
            FOCAL_PX * PERSON_HEIGHT_M / d - 1.0
        }
    }

    #[test]
    fn each_planted_detector_is_wrong_only_where_it_was_planted() {
        let dir = std::env::temp_dir().join(format!("planted-{}", std::process::id()));
        let files = write_planted(&dir).unwrap();
        let (fast, glance) = (&files[0], &files[1]);
        // misses-fast: an approach at 0.6 or 0.9 m/s is intent, at 1.1 or 1.6 m/s it is not;
        // standing still is not.
        for (speed, want) in [(0.6, 1.0), (0.9, 1.0), (1.1, 0.0), (1.6, 0.0)] {
            let p = after_window(fast, approach(speed, 5.0), 0.0);
            assert!((p - want).abs() < 1e-6, "{speed} m/s: {p}");
        }
        assert!(after_window(fast, |_| 200.0, 0.9) < 1e-6);
        // fires-on-glance: a face toward the camera, far; not near, not turned away; graded.
        assert!((after_window(glance, |_| 100.0, 0.8) - 1.0).abs() < 1e-6);
        assert!((after_window(glance, |_| 180.0, 0.8) - 0.5).abs() < 1e-6);
        assert!((after_window(glance, |_| 210.0, 0.8) - 0.25).abs() < 1e-6);
        assert!(after_window(glance, |_| 250.0, 0.8) < 1e-6);
        assert!(after_window(glance, |_| 100.0, 0.15) < 1e-6);
    }
}
