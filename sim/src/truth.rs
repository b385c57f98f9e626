//! Per-frame ground truth from the same skinned pose that is rendered: COCO-17 keypoints in
//! pixels with visibility, the person's box from the instance-id mask, the face box.

use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::human::PosedHuman;
use crate::render::RenderedFrame;

/// COCO visibility: outside the image.
pub const OUTSIDE: u8 = 0;
/// COCO visibility: in the image but hidden (by the person's own body or something else).
pub const OCCLUDED: u8 = 1;
/// COCO visibility: seen.
pub const VISIBLE: u8 = 2;

/// How far in front of a keypoint (m) the rendered surface of the same person may be and the
/// keypoint still count as seen: joints sit inside the body, about a limb's radius behind the
/// skin. A forearm or another person crossing in front is nearer than this and hides it.
pub const VISIBILITY_DEPTH_MARGIN: f64 = 0.2;

/// The skeleton joints reported in [`PersonTruth::joints_3d`] (the rig's body bones; face and
/// finger bones left out).
pub const KEY_JOINTS: [&str; 25] = [
    "root",
    "spine05",
    "spine03",
    "spine01",
    "neck01",
    "head",
    "clavicle.L",
    "upperarm01.L",
    "lowerarm01.L",
    "wrist.L",
    "clavicle.R",
    "upperarm01.R",
    "lowerarm01.R",
    "wrist.R",
    "pelvis.L",
    "upperleg01.L",
    "lowerleg01.L",
    "foot.L",
    "pelvis.R",
    "upperleg01.R",
    "lowerleg01.R",
    "foot.R",
    "eye.L",
    "eye.R",
    "jaw",
];

/// Truth for one person in one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct PersonTruth {
    /// The person's id (their instance id in the render is `id + 1`).
    pub id: u32,
    /// `[x, y, w, h]` px of the visible mask; `None` when no pixel shows the person.
    #[serde(rename = "box")]
    pub bbox: Option<[f64; 4]>,
    /// `[x, y, w, h]` px of the face when it faces the camera and is in the image.
    pub face_box: Option<[f64; 4]>,
    /// `[x, y, visibility]` × 17 in COCO order (pixels; visibility 0 outside, 1 occluded, 2 visible).
    pub keypoints: Vec<[f64; 3]>,
    /// World positions of the COCO keypoints, m.
    pub keypoints_3d: Vec<[f64; 3]>,
    /// World positions of the skeleton's joints (bone heads), m, by bone name.
    pub joints_3d: std::collections::BTreeMap<String, [f64; 3]>,
    /// The scripted expression, if any, and its intensity in [0, 1].
    pub expression: Option<(String, f64)>,
}

/// Truth for `person` (instance id `id + 1`) seen by `camera` in `frame`, which must carry
/// instance ids and depth. `expression` is the scripted expression and intensity, if any.
#[must_use]
pub fn person_truth(
    id: u32,
    person: &PosedHuman,
    camera: &Camera,
    frame: &RenderedFrame,
    expression: Option<(String, f64)>,
) -> PersonTruth {
    // Ids are stored in one byte; a larger one is never drawn, so it matches no pixel.
    let instance = u8::try_from(id + 1).ok();
    let (w, h) = (frame.width as usize, frame.height as usize);
    let ids = frame.instance_ids.as_deref().unwrap_or(&[]);
    let depth = frame.depth.as_deref().unwrap_or(&[]);
    let projector = camera.projector();
    let keypoints = person
        .keypoints
        .iter()
        .map(|p| match projector.project(p) {
            Some(([u, v], z)) if u >= 0.0 && v >= 0.0 && u < w as f64 && v < h as f64 => {
                let pixel = (v as usize) * w + u as usize;
                let seen = instance.is_some()
                    && ids.get(pixel).copied() == instance
                    && depth
                        .get(pixel)
                        .is_some_and(|&d| f64::from(d) >= z - VISIBILITY_DEPTH_MARGIN);
                [u, v, f64::from(if seen { VISIBLE } else { OCCLUDED })]
            }
            Some(([u, v], _)) => [u, v, f64::from(OUTSIDE)],
            None => [0.0, 0.0, f64::from(OUTSIDE)],
        })
        .collect();
    let bounds = instance.and_then(|instance| instance_bounds(ids, w, instance));
    let bbox = bounds.map(|[x0, y0, x1, y1]| {
        [
            x0 as f64,
            y0 as f64,
            (x1 - x0 + 1) as f64,
            (y1 - y0 + 1) as f64,
        ]
    });
    let face_box = face_box(person, camera, w as f64, h as f64);
    assemble(id, person, bbox, face_box, keypoints, expression)
}

/// The smallest `[x0, y0, x1, y1]` (inclusive) holding every pixel of `ids` (rows of `width`)
/// that is `instance`, if any is. Row by row: a row without it is skipped by `contains`
/// (memchr), and in a row with it only the stretches before its first and after its last
/// pixel are read, so three people cost less than one pass over the frame pixel by pixel.
fn instance_bounds(ids: &[u8], width: usize, instance: u8) -> Option<[usize; 4]> {
    if width == 0 {
        return None;
    }
    let mut bounds: Option<[usize; 4]> = None;
    for (y, row) in ids.chunks(width).enumerate() {
        if !row.contains(&instance) {
            continue;
        }
        let first = row.iter().position(|&id| id == instance).unwrap_or(0);
        let last = row.iter().rposition(|&id| id == instance).unwrap_or(first);
        let b = bounds.get_or_insert([first, y, last, y]);
        b[0] = b[0].min(first);
        b[2] = b[2].max(last);
        b[3] = y;
    }
    bounds
}

/// The parts of a truth record that do not depend on how it was seen: 3-D keypoints and the
/// key joints, from the same posed mesh.
fn assemble(
    id: u32,
    person: &PosedHuman,
    bbox: Option<[f64; 4]>,
    face_box: Option<[f64; 4]>,
    keypoints: Vec<[f64; 3]>,
    expression: Option<(String, f64)>,
) -> PersonTruth {
    PersonTruth {
        id,
        bbox,
        face_box,
        keypoints,
        keypoints_3d: person.keypoints.iter().map(|p| [p.x, p.y, p.z]).collect(),
        joints_3d: person
            .joints
            .iter()
            .filter(|(name, _)| KEY_JOINTS.contains(&name.as_str()))
            .map(|(name, p)| (name.clone(), [p.x, p.y, p.z]))
            .collect(),
        expression,
    }
}

/// The face box of `person` in a `w × h` image: the extent of the projected face vertices when
/// the head faces the camera and the whole face is inside the image, else `None`.
fn face_box(person: &PosedHuman, camera: &Camera, w: f64, h: f64) -> Option<[f64; 4]> {
    let (head, forward) = person.head;
    let to_camera = camera.world_from_camera.translation.vector - head.coords;
    if forward.dot(&to_camera) <= 0.0 {
        return None;
    }
    let projector = camera.projector();
    let (mut min_u, mut min_v, mut max_u, mut max_v) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    let mut any = false;
    for ([u, v], _) in person.face.iter().filter_map(|p| projector.project(p)) {
        any = true;
        (min_u, max_u) = (min_u.min(u), max_u.max(u));
        (min_v, max_v) = (min_v.min(v), max_v.max(v));
    }
    let inside = min_u >= 0.0 && min_v >= 0.0 && max_u <= w && max_v <= h;
    (inside && any).then_some([min_u, min_v, max_u - min_u, max_v - min_v])
}

/// Truth without a rendered frame (the bench's oracle mode): no depth test, so keypoints are
/// visible or outside; the box is the extent of the projected outline (every seventh mesh vertex), clipped to
/// the image. Much cheaper than rendering, and the same keypoint and face definitions.
#[must_use]
pub fn person_truth_unrendered(
    id: u32,
    person: &PosedHuman,
    camera: &Camera,
    expression: Option<(String, f64)>,
) -> PersonTruth {
    let (w, h) = (
        f64::from(camera.intrinsics.width),
        f64::from(camera.intrinsics.height),
    );
    let projector = camera.projector();
    let keypoints = person
        .keypoints
        .iter()
        .map(|p| match projector.project(p) {
            Some(([u, v], _)) if u >= 0.0 && v >= 0.0 && u < w && v < h => {
                [u, v, f64::from(VISIBLE)]
            }
            Some(([u, v], _)) => [u, v, f64::from(OUTSIDE)],
            None => [0.0, 0.0, f64::from(OUTSIDE)],
        })
        .collect();
    let (mut x0, mut y0, mut x1, mut y1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for p in &person.outline {
        if let Some(([u, v], _)) = projector.project(p) {
            x0 = x0.min(u.clamp(0.0, w));
            y0 = y0.min(v.clamp(0.0, h));
            x1 = x1.max(u.clamp(0.0, w));
            y1 = y1.max(v.clamp(0.0, h));
        }
    }
    let bbox = (x1 > x0 + 1.0 && y1 > y0 + 1.0).then_some([x0, y0, x1 - x0, y1 - y0]);
    let face_box = face_box(person, camera, w, h);
    assemble(id, person, bbox, face_box, keypoints, expression)
}

#[cfg(test)]
mod tests {
    use super::instance_bounds;

    /// The definition, pixel by pixel.
    fn brute_force(ids: &[u8], width: usize, instance: u8) -> Option<[usize; 4]> {
        let mut bounds: Option<[usize; 4]> = None;
        for (i, &id) in ids.iter().enumerate() {
            if id == instance {
                let (x, y) = (i % width, i / width);
                let b = bounds.get_or_insert([x, y, x, y]);
                b[0] = b[0].min(x);
                b[1] = b[1].min(y);
                b[2] = b[2].max(x);
                b[3] = b[3].max(y);
            }
        }
        bounds
    }

    #[test]
    fn instance_bounds_are_the_extent_of_the_instances_pixels() {
        let (width, height) = (29, 17);
        // Sparse ids from a fixed LCG: most pixels background (0), a few of instances 1–4.
        let mut state = 7_u32;
        let ids: Vec<u8> = (0..width * height)
            .map(|_| {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                let draw = (state >> 24) as u8;
                if draw < 16 { draw % 4 + 1 } else { 0 }
            })
            .collect();
        for instance in 1..=5 {
            assert_eq!(
                instance_bounds(&ids, width, instance),
                brute_force(&ids, width, instance),
                "instance {instance}"
            );
        }
        assert_eq!(instance_bounds(&ids, width, 5), None);
        // One pixel in the last column of the last row, and a ragged last row.
        let mut one = vec![0_u8; width * height];
        one[width * height - 1] = 9;
        assert_eq!(
            instance_bounds(&one, width, 9),
            Some([width - 1, height - 1, width - 1, height - 1])
        );
        assert_eq!(
            instance_bounds(&one[..width * 2 + 3], width, 0),
            Some([0, 0, width - 1, 2])
        );
        assert_eq!(instance_bounds(&[], width, 1), None);
        assert_eq!(instance_bounds(&one, 0, 9), None);
    }
}
