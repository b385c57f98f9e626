//! `hri-bench render`: one frame from the arm's camera with N people standing in front of it,
//! and its ground truth.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Args;
use hri_robot::{LookAtOptions, MYCOBOT_CAMERA_LINK, RobotModel};
use hri_sim::human::motion::{MotionState, Proportions, bone_rotations, placement};
use hri_sim::human::{BodyParams, HumanAssets, HumanBody, HumanPose, expression_units};
use hri_sim::{
    Intrinsics, RenderOptions, Renderer, Room, Scene, arm_camera, arm_mesh, link_poses_in_world,
    person_truth,
};
use nalgebra::{Isometry3, Point3};
use serde::Serialize;

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// People standing side by side in front of the camera.
    #[arg(long, default_value_t = 1)]
    people: usize,
    /// Their distance from the camera, m.
    #[arg(long, default_value_t = 2.5)]
    distance: f64,
    /// Output PNG.
    #[arg(long, default_value = "frame.png")]
    out: PathBuf,
    /// Ground truth JSON (keypoints, boxes, face boxes).
    #[arg(long)]
    truth: Option<PathBuf>,
    /// Image width, px.
    #[arg(long, default_value_t = 640)]
    width: u32,
    /// Image height, px.
    #[arg(long, default_value_t = 480)]
    height: u32,
    /// Horizontal field of view, degrees.
    #[arg(long, default_value_t = hri_sim::DEFAULT_HFOV_DEG)]
    fov: f64,
    /// Facial expression of everyone (neutral, happy, surprise, sad, angry, fear, disgust).
    #[arg(long, default_value = "neutral")]
    expression: String,
    /// Turn the people to face this way, degrees (0 = toward the camera, 90 = their left side).
    #[arg(long, default_value_t = 0.0)]
    turn: f64,
    /// Height above the floor the camera aims at, m, at the people's distance.
    #[arg(long, default_value_t = 1.2)]
    look_height: f64,
    /// Where heads and eyes turn: toward the camera, or straight ahead.
    #[arg(long, value_enum, default_value = "camera")]
    gaze: Gaze,
    /// Walking speed, m/s (0: standing). The legs and arms take the gait pose for --phase.
    #[arg(long, default_value_t = 0.0)]
    speed: f64,
    /// Gait phase, cycles (0–1: one cycle is two steps).
    #[arg(long, default_value_t = 0.25)]
    phase: f64,
    /// Give the people short hair (palette colours; default bald, as in the shipped suites).
    #[arg(long)]
    hair: bool,
    /// Raise the right hand and wave (at wave phase --phase).
    #[arg(long)]
    wave: bool,
    /// MakeHuman asset folder (default: what scripts/setup extracted).
    #[arg(long)]
    assets: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Gaze {
    /// Head and eyes toward the camera, within their limits.
    Camera,
    /// Head straight ahead.
    Ahead,
}

#[derive(Debug, Serialize)]
struct TruthFile {
    width: u32,
    height: u32,
    people: Vec<hri_sim::PersonTruth>,
}

/// Body variety for the default people: alternate genders, a few skin tones and clothes.
fn default_body(index: usize, hair: bool) -> BodyParams {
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

pub fn run(args: &RenderArgs) -> anyhow::Result<()> {
    if !(args.distance.is_finite() && args.distance > 0.3) {
        bail!("--distance {}: expected more than 0.3 m", args.distance);
    }
    if !(args.speed.is_finite() && (0.0..=3.0).contains(&args.speed)) {
        bail!("--speed {}: expected 0–3 m/s", args.speed);
    }
    if !(10.0..=170.0).contains(&args.fov) {
        bail!("--fov {}: expected 10–170 degrees", args.fov);
    }
    let started = Instant::now();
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
    let assets_dir = args
        .assets
        .clone()
        .unwrap_or_else(hri_bench::paths::asset_dir);
    let mut posed = Vec::with_capacity(args.people);
    if args.people > 0 {
        let assets = HumanAssets::load(&assets_dir)?;
        let expression = expression_units(&args.expression, 1.0)?;
        let spacing = 0.8;
        for i in 0..args.people {
            let mut body = HumanBody::build(&assets, &default_body(i, args.hair))?;
            body.prepare_expressions(&assets, &expression)?;
            let y = (i as f64 - (args.people as f64 - 1.0) / 2.0) * spacing;
            let x = eye.x + args.distance;
            let facing_camera = (eye.y - y).atan2(eye.x - x);
            let root = placement(x, y, room.floor_z, facing_camera + args.turn.to_radians());
            let state = MotionState {
                speed: args.speed,
                gait_phase: args.phase,
                look_at: (args.gaze == Gaze::Camera).then(|| Point3::from(eye)),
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
    frame.write_png(&args.out)?;
    let people: Vec<_> = posed
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let expression = (args.expression != "neutral").then(|| (args.expression.clone(), 1.0));
            person_truth(i as u32, p, &camera, &frame, expression)
        })
        .collect();
    if let Some(path) = &args.truth {
        let truth = TruthFile {
            width: args.width,
            height: args.height,
            people,
        };
        let text = serde_json::to_string_pretty(&truth)?;
        std::fs::write(path, text)
            .with_context(|| format!("{}: cannot write the truth file", path.display()))?;
    }
    println!(
        "rendered {}×{} with {} people at {:.2} m on {} in {:.2} s → {}",
        args.width,
        args.height,
        args.people,
        args.distance,
        renderer.adapter_description(),
        started.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(())
}
