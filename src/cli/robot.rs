//! `hri-bench robot info` and `hri-bench robot demo`.

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, Subcommand};
use hri_robot::{LoadOptions, MeshResolver, RobotModel};
use nalgebra::Isometry3;
use serde::Serialize;

#[derive(Debug, Subcommand)]
pub enum RobotCommand {
    /// Print the joint table and the flange pose at zero of a URDF (default: the embedded MyCobot 320).
    Info(InfoArgs),
    /// Run a scripted joint trajectory on the simulated arm; print tracking error and steps/s.
    Demo(DemoArgs),
}

/// Which robot to load.
#[derive(Debug, Args)]
pub struct ModelArgs {
    /// Folders searched for `package://` and relative mesh paths (repeatable).
    #[arg(long = "mesh-root", value_name = "DIR")]
    mesh_roots: Vec<PathBuf>,
}

#[derive(Debug, Args)]
pub struct InfoArgs {
    /// URDF file; the embedded MyCobot 320 when omitted.
    urdf: Option<PathBuf>,
    /// Link reported as the flange (default: the child of the last movable joint).
    #[arg(long)]
    flange: Option<String>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    model: ModelArgs,
}

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// URDF file; the embedded MyCobot 320 when omitted (the demo needs its `camera_link`).
    #[arg(long)]
    urdf: Option<PathBuf>,
    /// Physics rate, Hz.
    #[arg(long, default_value_t = 240.0)]
    rate: f64,
    /// Rest time after each move before the tracking error at rest is read, s.
    #[arg(long, default_value_t = 0.5)]
    settle: f64,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    model: ModelArgs,
}

pub fn run(command: RobotCommand) -> anyhow::Result<()> {
    match command {
        RobotCommand::Info(args) => info(&args),
        RobotCommand::Demo(args) => demo(&args),
    }
}

fn load_model(urdf: Option<&Path>, model: &ModelArgs) -> anyhow::Result<RobotModel> {
    let options = LoadOptions {
        mesh_resolver: MeshResolver::new(model.mesh_roots.clone()),
        ..LoadOptions::default()
    };
    Ok(match urdf {
        Some(path) => RobotModel::from_file(path, &options)?,
        None => {
            RobotModel::mycobot_320().context("the embedded MyCobot 320 URDF failed to load")?
        }
    })
}

#[derive(Debug, Serialize)]
struct JointRow {
    name: String,
    #[serde(rename = "type")]
    kind: &'static str,
    parent: String,
    child: String,
    axis: [f64; 3],
    /// `null` when unlimited (continuous joints, fixed joints).
    lower: Option<f64>,
    upper: Option<f64>,
    velocity: Option<f64>,
    acceleration: Option<f64>,
    effort: Option<f64>,
}

#[derive(Debug, Serialize)]
struct PoseJson {
    link: String,
    position: [f64; 3],
    rpy: [f64; 3],
}

#[derive(Debug, Serialize)]
struct InfoJson {
    robot: String,
    source: String,
    dof: usize,
    joints: Vec<JointRow>,
    flange_at_zero: PoseJson,
    warnings: Vec<String>,
}

fn finite(value: f64) -> Option<f64> {
    value.is_finite().then_some(value)
}

fn pose_json(link: &str, pose: &Isometry3<f64>) -> PoseJson {
    let t = pose.translation.vector;
    let (roll, pitch, yaw) = pose.rotation.euler_angles();
    PoseJson {
        link: link.to_owned(),
        position: [t.x, t.y, t.z],
        rpy: [roll, pitch, yaw],
    }
}

fn info(args: &InfoArgs) -> anyhow::Result<()> {
    let model = load_model(args.urdf.as_deref(), &args.model)?;
    let links = model.links();
    let joints: Vec<JointRow> = model
        .joints_in_tree_order()
        .iter()
        .map(|&j| {
            let joint = &model.joints()[j];
            let limits = joint.limits;
            JointRow {
                name: joint.name.clone(),
                kind: joint.kind.as_str(),
                parent: links[joint.parent].name.clone(),
                child: links[joint.child].name.clone(),
                axis: [joint.axis.x, joint.axis.y, joint.axis.z],
                lower: limits.and_then(|l| finite(l.lower)),
                upper: limits.and_then(|l| finite(l.upper)),
                velocity: limits.and_then(|l| finite(l.velocity)),
                acceleration: limits.and_then(|l| finite(l.acceleration)),
                effort: limits.and_then(|l| finite(l.effort)),
            }
        })
        .collect();
    let flange = match &args.flange {
        Some(name) => name.clone(),
        None => model
            .dof_joints()
            .last()
            .map(|j| links[j.child].name.clone())
            .unwrap_or_else(|| links[model.root_link()].name.clone()),
    };
    let flange_pose = model.link_pose(&vec![0.0; model.dof()], &flange)?;
    let report = InfoJson {
        robot: model.name().to_owned(),
        source: model.source_name().to_owned(),
        dof: model.dof(),
        joints,
        flange_at_zero: pose_json(&flange, &flange_pose),
        warnings: model.warnings().iter().map(ToString::to_string).collect(),
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!(
        "robot '{}' from {} — {} degrees of freedom",
        report.robot, report.source, report.dof
    );
    println!(
        "{:<14} {:<10} {:<8} {:<12} {:>18} {:>9} {:>9} {:>9} {:>8}",
        "joint", "type", "parent", "child", "axis", "lower", "upper", "vel", "effort"
    );
    let show = |v: Option<f64>| v.map_or_else(|| "-".to_owned(), |v| format!("{v:.4}"));
    for row in &report.joints {
        println!(
            "{:<14} {:<10} {:<8} {:<12} {:>18} {:>9} {:>9} {:>9} {:>8}",
            row.name,
            row.kind,
            row.parent,
            row.child,
            format!(
                "({:.2}, {:.2}, {:.2})",
                row.axis[0], row.axis[1], row.axis[2]
            ),
            show(row.lower),
            show(row.upper),
            show(row.velocity),
            show(row.effort),
        );
    }
    let f = &report.flange_at_zero;
    println!(
        "flange '{}' at q = 0: position ({:.4}, {:.4}, {:.4}) m, rpy ({:.4}, {:.4}, {:.4}) rad (base frame)",
        f.link, f.position[0], f.position[1], f.position[2], f.rpy[0], f.rpy[1], f.rpy[2]
    );
    Ok(())
}

fn demo(args: &DemoArgs) -> anyhow::Result<()> {
    let model = load_model(args.urdf.as_deref(), &args.model)?;
    let report = hri_bench::tools::bench::robot::run_demo(model, args.rate, args.settle)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!(
        "robot demo: '{}' at {} Hz, {} legs, {:.2} s simulated",
        report.robot,
        report.rate_hz,
        report.legs.len(),
        report.sim_time_s
    );
    for leg in &report.legs {
        println!(
            "  {:<38} {:>5.2} s   max error moving {:>7.3} mrad   at rest {:>7.4} mrad",
            leg.label,
            leg.duration_s,
            leg.max_tracking_error_moving_rad * 1e3,
            leg.tracking_error_at_rest_rad * 1e3
        );
    }
    println!(
        "tracking error: max {:.3} mrad while moving, max {:.4} mrad at rest (target < 1 mrad)",
        report.max_tracking_error_moving_rad * 1e3,
        report.max_tracking_error_at_rest_rad * 1e3
    );
    println!(
        "speed: {} steps in {:.3} s wall = {:.0} steps/s ({:.1}x real time)",
        report.steps,
        report.wall_time_s,
        report.steps_per_second,
        report.sim_time_s / report.wall_time_s.max(1e-9)
    );
    println!("trajectory digest: {}", report.trajectory_digest);
    Ok(())
}
