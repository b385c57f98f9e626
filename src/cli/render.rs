//! `hri-bench render`: one frame from the arm's camera with N people standing in front of it,
//! and its ground truth.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use hri_bench::running::snapshot::{SnapshotOptions, render_people};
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

pub fn run(args: &RenderArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    let options = SnapshotOptions {
        people: args.people,
        distance: args.distance,
        width: args.width,
        height: args.height,
        fov: args.fov,
        expression: args.expression.clone(),
        turn_deg: args.turn,
        look_height: args.look_height,
        gaze_at_camera: args.gaze == Gaze::Camera,
        speed: args.speed,
        phase: args.phase,
        hair: args.hair,
        wave: args.wave,
        assets: args
            .assets
            .clone()
            .unwrap_or_else(hri_bench::paths::asset_dir),
    };
    let snapshot = render_people(&options)?;
    snapshot.frame.write_png(&args.out)?;
    if let Some(path) = &args.truth {
        let truth = TruthFile {
            width: args.width,
            height: args.height,
            people: snapshot.truth,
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
        snapshot.adapter,
        started.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(())
}
