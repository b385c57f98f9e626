//! One rendered frame from the arm's camera with people standing in front of it, and its
//! truth: what `hri-bench render` writes, for looking at the sim and checking perception.

use std::path::PathBuf;

use hri_perception::{Frame, PersonObservation};
use hri_robot::{LookAtOptions, MYCOBOT_CAMERA_LINK, RobotModel};
use hri_sim::human::motion::{MotionState, Proportions, bone_rotations, placement};
use hri_sim::human::{BodyParams, HumanAssets, HumanBody, HumanPose, expression_units};
use hri_sim::{
    Intrinsics, PersonTruth, RenderOptions, RenderedFrame, Renderer, Room, Scene, arm_camera,
    arm_mesh, link_poses_in_world, person_truth,
};
use nalgebra::{Isometry3, Point3};

use crate::error::{Error, Result};

/// What to draw. [`SnapshotOptions::default`] is one person 2.5 m away, 640×480.
#[derive(Debug, Clone, PartialEq)]
pub struct SnapshotOptions {
    /// People side by side in front of the camera.
    pub people: usize,
    /// Their distance from the camera, m.
    pub distance: f64,
    /// Image width, px.
    pub width: u32,
    /// Image height, px.
    pub height: u32,
    /// Horizontal field of view, degrees.
    pub fov: f64,
    /// Everyone's facial expression.
    pub expression: String,
    /// Turn the people by this much from facing the camera, degrees.
    pub turn_deg: f64,
    /// Height above the floor the camera aims at, m.
    pub look_height: f64,
    /// Heads and eyes toward the camera (else straight ahead).
    pub gaze_at_camera: bool,
    /// Walking speed for the gait pose, m/s (0: standing).
    pub speed: f64,
    /// Gait (or wave) phase, cycles.
    pub phase: f64,
    /// Short hair.
    pub hair: bool,
    /// Raise the right hand and wave.
    pub wave: bool,
    /// MakeHuman asset folder.
    pub assets: PathBuf,
}

impl Default for SnapshotOptions {
    fn default() -> Self {
        Self {
            people: 1,
            distance: 2.5,
            width: 640,
            height: 480,
            fov: hri_sim::DEFAULT_HFOV_DEG,
            expression: "neutral".to_owned(),
            turn_deg: 0.0,
            look_height: 1.2,
            gaze_at_camera: true,
            speed: 0.0,
            phase: 0.25,
            hair: false,
            wave: false,
            assets: crate::paths::asset_dir(),
        }
    }
}

/// A rendered frame and the truth of the people in it.
pub struct Snapshot {
    /// The frame (colour, instance ids, depth).
    pub frame: RenderedFrame,
    /// Per person.
    pub truth: Vec<PersonTruth>,
    /// The graphics adapter that drew it.
    pub adapter: String,
}

/// Body variety for the snapshot's people: alternate genders, a few skin tones and clothes.
pub fn default_body(index: usize, hair: bool) -> BodyParams {
    use hri_sim::{HAIRS, SHIRTS, SKINS, TROUSERS};
    BodyParams {
        gender: if index.is_multiple_of(2) { 0.8 } else { 0.2 },
        height: 0.4 + 0.1 * (index % 3) as f64,
        skin: SKINS[index % SKINS.len()],
        shirt: SHIRTS[index % SHIRTS.len()],
        trousers: TROUSERS[index % TROUSERS.len()],
        hair: hair.then(|| HAIRS[index % HAIRS.len()]),
        ..BodyParams::default()
    }
}

/// COCO-17 limbs [`draw_people`] draws.
pub const SKELETON: [(usize, usize); 16] = [
    (5, 7),
    (7, 9),
    (6, 8),
    (8, 10),
    (5, 6),
    (5, 11),
    (6, 12),
    (11, 12),
    (11, 13),
    (13, 15),
    (12, 14),
    (14, 16),
    (0, 1),
    (0, 2),
    (1, 3),
    (2, 4),
];

/// Renders the snapshot.
pub fn render_people(options: &SnapshotOptions) -> Result<Snapshot> {
    let args = options;
    if !(args.distance.is_finite() && args.distance > 0.3) {
        return Err(Error::invalid(
            "--distance",
            format!("{}; expected more than 0.3 m", args.distance),
        ));
    }
    if !(args.speed.is_finite() && (0.0..=3.0).contains(&args.speed)) {
        return Err(Error::invalid(
            "--speed",
            format!("{}; expected 0–3 m/s", args.speed),
        ));
    }
    if !(10.0..=170.0).contains(&args.fov) {
        return Err(Error::invalid(
            "--fov",
            format!("{}; expected 10–170 degrees", args.fov),
        ));
    }
    let model = RobotModel::mycobot_320()?;
    let room = Room::default();
    let base = Isometry3::identity();
    // Point the camera straight ahead at --look-height above the floor, `distance` away.
    let home = [0.0, -0.6, 1.2, 0.9, 0.0, 0.0];
    let ahead = Point3::new(args.distance + 0.1, 0.0, room.floor_z + args.look_height);
    let q = model.look_at(
        MYCOBOT_CAMERA_LINK,
        &ahead,
        &home,
        &LookAtOptions::default(),
    )?;
    let intrinsics = Intrinsics::from_fov(args.width, args.height, args.fov);
    let camera = arm_camera(&model, &base, &q, MYCOBOT_CAMERA_LINK, intrinsics)?;
    let eye = camera.world_from_camera.translation.vector;

    let mut scene = Scene {
        meshes: vec![
            room.mesh(),
            arm_mesh(&model, &link_poses_in_world(&model, &base, &q)?),
        ],
        ..Scene::default()
    };
    let mut posed = Vec::with_capacity(args.people);
    if args.people > 0 {
        let assets = HumanAssets::load(&args.assets)?;
        let expression = expression_units(&args.expression, 1.0)?;
        let spacing = 0.8;
        for i in 0..args.people {
            let mut body = HumanBody::build(&assets, &default_body(i, args.hair))?;
            body.prepare_expressions(&assets, &expression)?;
            let y = (i as f64 - (args.people as f64 - 1.0) / 2.0) * spacing;
            let x = eye.x + args.distance;
            let facing_camera = (eye.y - y).atan2(eye.x - x);
            let root = placement(
                x,
                y,
                room.floor_z,
                facing_camera + args.turn_deg.to_radians(),
            );
            let state = MotionState {
                speed: args.speed,
                gait_phase: args.phase,
                look_at: args.gaze_at_camera.then(|| Point3::from(eye)),
                wave_phase: args.wave.then_some(args.phase),
                idle_phase: 0.0,
            };
            let pose = HumanPose {
                root,
                bones: bone_rotations(&Proportions::of(&body)?, &root, &state),
                expression: expression.clone(),
            };
            let person = body.pose(&pose, i as u32 + 1)?;
            scene.meshes.push(person.mesh.clone());
            posed.push(person);
        }
    }
    let mut renderer = Renderer::new()?;
    let frame = renderer.render(
        &scene,
        &camera,
        RenderOptions {
            instance_ids: true,
            depth: true,
        },
    )?;
    let truth = posed
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let expression = (args.expression != "neutral").then(|| (args.expression.clone(), 1.0));
            person_truth(i as u32, p, &camera, &frame, expression)
        })
        .collect();
    Ok(Snapshot {
        frame,
        truth,
        adapter: renderer.adapter_description(),
    })
}

/// `frame` with each person drawn on it: the box (green), the skeleton between confident
/// keypoints (orange) and the face box (blue).
#[must_use]
pub fn draw_people(frame: &Frame, people: &[PersonObservation]) -> Frame {
    let mut canvas = frame.clone();
    for person in people {
        draw_box(&mut canvas, person.bbox, [0, 255, 0]);
        for (a, b) in SKELETON {
            let (p, q) = (person.keypoints[a], person.keypoints[b]);
            if p[2] >= 0.3 && q[2] >= 0.3 {
                draw_line(&mut canvas, (p[0], p[1]), (q[0], q[1]), [255, 64, 0]);
            }
        }
        if let Some(face) = person.face {
            draw_box(&mut canvas, face.bbox, [0, 160, 255]);
        }
    }
    canvas
}

fn put(frame: &mut Frame, x: i64, y: i64, color: [u8; 3]) {
    if x >= 0 && y >= 0 && (x as u32) < frame.width && (y as u32) < frame.height {
        let i = (y as usize * frame.width as usize + x as usize) * 3;
        frame.rgb[i..i + 3].copy_from_slice(&color);
    }
}

fn draw_line(frame: &mut Frame, a: (f32, f32), b: (f32, f32), color: [u8; 3]) {
    let steps = (b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil().max(1.0) as usize;
    for s in 0..=steps {
        let t = s as f32 / steps as f32;
        let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        put(frame, x as i64, y as i64, color);
        put(frame, x as i64 + 1, y as i64, color);
    }
}

fn draw_box(frame: &mut Frame, [x, y, w, h]: [f32; 4], color: [u8; 3]) {
    let corners = [(x, y), (x + w, y), (x + w, y + h), (x, y + h)];
    for i in 0..4 {
        draw_line(frame, corners[i], corners[(i + 1) % 4], color);
    }
}
