//! `hri-bench robot info` and `hri-bench robot demo`.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use hri_bench::digest::Digest;
use hri_robot::{
    ArmSim, ArmSimConfig, LoadOptions, LookAtOptions, MYCOBOT_CAMERA_LINK, MeshResolver, RobotModel,
};
use nalgebra::{Isometry3, Point3};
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

/// One leg of the demo: where the arm goes and why.
struct Leg {
    label: &'static str,
    target: Vec<f64>,
}

/// The scripted demo: look at three people standing around the arm, nod a greeting, go home.
fn demo_script(model: &RobotModel) -> anyhow::Result<Vec<Leg>> {
    let home = vec![0.0, -0.6, 1.2, 0.9, 0.0, 0.0];
    let options = LookAtOptions::default();
    let mut legs = vec![Leg {
        label: "home (camera forward, level)",
        target: home.clone(),
    }];
    let people = [
        ("look at a person 2 m ahead", Point3::new(2.0, 0.0, 1.5)),
        (
            "look at a person 1.5 m to the left",
            Point3::new(0.8, 1.3, 1.6),
        ),
        (
            "look at a person 1.2 m to the right",
            Point3::new(0.7, -1.0, 1.2),
        ),
    ];
    let mut seed = home.clone();
    for (label, point) in people {
        let target = model.look_at(MYCOBOT_CAMERA_LINK, &point, &seed, &options)?;
        seed.clone_from(&target);
        legs.push(Leg { label, target });
    }
    let mut nod = seed.clone();
    nod[4] += 0.35;
    legs.push(Leg {
        label: "greeting nod (wrist)",
        target: nod,
    });
    legs.push(Leg {
        label: "back to the person",
        target: seed,
    });
    legs.push(Leg {
        label: "home",
        target: home,
    });
    Ok(legs)
}

#[derive(Debug, Serialize)]
struct LegReport {
    label: &'static str,
    duration_s: f64,
    max_tracking_error_moving_rad: f64,
    tracking_error_at_rest_rad: f64,
}

#[derive(Debug, Serialize)]
struct DemoReport {
    robot: String,
    rate_hz: f64,
    steps: u64,
    sim_time_s: f64,
    wall_time_s: f64,
    steps_per_second: f64,
    max_tracking_error_moving_rad: f64,
    max_tracking_error_at_rest_rad: f64,
    final_joint_positions: Vec<f64>,
    /// FNV-1a over the bits of every joint position at every step: equal digests mean
    /// bit-identical trajectories.
    trajectory_digest: String,
    legs: Vec<LegReport>,
}

fn demo(args: &DemoArgs) -> anyhow::Result<()> {
    if !(args.settle.is_finite() && args.settle >= 0.0) {
        bail!(
            "--settle {}: expected a non-negative number of seconds",
            args.settle
        );
    }
    let model = Arc::new(load_model(args.urdf.as_deref(), &args.model)?);
    let legs = demo_script(&model)?;
    let config = ArmSimConfig {
        rate_hz: args.rate,
        ..ArmSimConfig::default()
    };
    let mut sim = ArmSim::new(Arc::clone(&model), config)?;
    let settle_steps = (args.settle * args.rate).round() as u64;
    let mut digest = Digest::new();
    let mut reports = Vec::with_capacity(legs.len());
    let started = Instant::now();
    for leg in &legs {
        let outcome = sim.command(&leg.target)?;
        let mut moving_error = 0.0f64;
        while sim.is_moving() {
            sim.step();
            moving_error = moving_error.max(sim.tracking_error());
            digest.update_f64s(&sim.joint_positions());
        }
        for _ in 0..settle_steps {
            sim.step();
            digest.update_f64s(&sim.joint_positions());
        }
        reports.push(LegReport {
            label: leg.label,
            duration_s: outcome.duration,
            max_tracking_error_moving_rad: moving_error,
            tracking_error_at_rest_rad: sim.tracking_error(),
        });
    }
    let wall = started.elapsed().as_secs_f64();
    let report = DemoReport {
        robot: model.name().to_owned(),
        rate_hz: args.rate,
        steps: sim.steps(),
        sim_time_s: sim.time(),
        wall_time_s: wall,
        steps_per_second: sim.steps() as f64 / wall.max(1e-9),
        max_tracking_error_moving_rad: reports
            .iter()
            .map(|r| r.max_tracking_error_moving_rad)
            .fold(0.0, f64::max),
        max_tracking_error_at_rest_rad: reports
            .iter()
            .map(|r| r.tracking_error_at_rest_rad)
            .fold(0.0, f64::max),
        final_joint_positions: sim.joint_positions(),
        trajectory_digest: format!("{:016x}", digest.value()),
        legs: reports,
    };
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
