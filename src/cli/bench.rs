//! `hri-bench bench physics`: rerunnable physics throughput figures.

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::bail;
use clap::{Args, Subcommand};
use hri_robot::rapier3d::prelude::{
    ColliderBuilder, Group, InteractionGroups, InteractionTestMode, Pose, RigidBodyBuilder,
    RigidBodyHandle, Vec3,
};
use hri_robot::{ArmSim, ArmSimConfig, RobotModel};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Physics steps/s of the arm alone and with 3 kinematic human-sized bodies walking nearby.
    Physics(PhysicsArgs),
    /// Frames/s of skinning + render + readback at 640×480 with 1 and 3 walking people,
    /// and the same scene drawn by pyrender (the peer) when it is installed.
    Render(crate::cli::bench_render::RenderBenchArgs),
    /// Training windows/s of each backbone at the paper's sizes and streaming µs per frame.
    Intent(crate::cli::bench_intent::IntentBenchArgs),
    /// Per-stage perception latency for 1 and 3 people, 1 and 2 threads, vs. Python's
    /// onnxruntime running the same models on the same frames.
    Perception(crate::cli::bench_pipeline::PerceptionBenchArgs),
    /// Closed loop: lockstep real-time factor with full perception, oracle real-time factor,
    /// Zenoh frame latency on loopback, memory over a 100-scenario oracle run.
    Scenario(crate::cli::bench_pipeline::ScenarioBenchArgs),
}

#[derive(Debug, Args)]
pub struct PhysicsArgs {
    /// Wall-clock seconds to measure each case (after a 0.5 s warm-up).
    #[arg(long, default_value_t = 3.0)]
    seconds: f64,
    /// Physics rate, Hz.
    #[arg(long, default_value_t = 240.0)]
    rate: f64,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

pub fn run(command: BenchCommand) -> anyhow::Result<()> {
    match command {
        BenchCommand::Physics(args) => physics(&args),
        BenchCommand::Render(args) => crate::cli::bench_render::run(&args),
        BenchCommand::Intent(args) => crate::cli::bench_intent::run(&args),
        BenchCommand::Perception(args) => crate::cli::bench_pipeline::perception(&args),
        BenchCommand::Scenario(args) => crate::cli::bench_pipeline::scenario(&args),
    }
}

#[derive(Debug, Serialize)]
struct CaseResult {
    case: &'static str,
    steps: u64,
    wall_s: f64,
    steps_per_second: f64,
    real_time_factor: f64,
}

#[derive(Debug, Serialize)]
struct PhysicsReport {
    rate_hz: f64,
    cases: Vec<CaseResult>,
    /// Steps/s with people ÷ steps/s alone, from this one run.
    ratio_with_people_to_alone: f64,
}

/// A person-sized kinematic capsule walking a circle around the arm.
struct Walker {
    body: RigidBodyHandle,
    radius: f32,
    phase: f32,
    angular_speed: f32,
}

const PERSON_RADIUS: f32 = 0.18;
/// Half of the cylindrical part: 2 × 0.7 + 2 × 0.18 = 1.76 m tall.
const PERSON_HALF_HEIGHT: f32 = 0.7;

fn add_walkers(sim: &mut ArmSim) -> Vec<Walker> {
    let people_group = InteractionGroups::new(Group::GROUP_2, Group::ALL, InteractionTestMode::And);
    let world = sim.world_mut();
    [(0.8f32, 0.0f32, 0.6f32), (1.0, 2.1, -0.5), (1.25, 4.2, 0.4)]
        .into_iter()
        .map(|(radius, phase, angular_speed)| {
            let start = Vec3::new(
                radius * phase.cos(),
                radius * phase.sin(),
                PERSON_HALF_HEIGHT + PERSON_RADIUS,
            );
            let body = world.bodies.insert(
                RigidBodyBuilder::kinematic_position_based()
                    .pose(Pose::from_translation(start))
                    .build(),
            );
            let collider = ColliderBuilder::capsule_z(PERSON_HALF_HEIGHT, PERSON_RADIUS)
                .collision_groups(people_group)
                .build();
            world
                .colliders
                .insert_with_parent(collider, body, &mut world.bodies);
            Walker {
                body,
                radius,
                phase,
                angular_speed,
            }
        })
        .collect()
}

fn move_walkers(sim: &mut ArmSim, walkers: &[Walker]) {
    let t = sim.time() as f32;
    let world = sim.world_mut();
    for walker in walkers {
        let angle = walker.phase + walker.angular_speed * t;
        let position = Vec3::new(
            walker.radius * angle.cos(),
            walker.radius * angle.sin(),
            PERSON_HALF_HEIGHT + PERSON_RADIUS,
        );
        if let Some(body) = world.bodies.get_mut(walker.body) {
            body.set_next_kinematic_position(Pose::from_translation(position));
        }
    }
}

/// Cycles the arm between two poses so the solver always has work.
fn keep_arm_moving(sim: &mut ArmSim, leg: &mut usize) -> anyhow::Result<()> {
    const POSES: [[f64; 6]; 2] = [
        [0.9, -0.8, 1.3, 0.7, -0.5, 0.6],
        [-0.9, -0.3, 0.7, 1.1, 0.5, -0.6],
    ];
    if !sim.is_moving() {
        sim.command(&POSES[*leg % 2])?;
        *leg += 1;
    }
    Ok(())
}

fn measure(
    case: &'static str,
    with_people: bool,
    args: &PhysicsArgs,
    model: &Arc<RobotModel>,
    progress: &ProgressBar,
) -> anyhow::Result<CaseResult> {
    let config = ArmSimConfig {
        rate_hz: args.rate,
        ..ArmSimConfig::default()
    };
    let mut sim = ArmSim::new(Arc::clone(model), config)?;
    let walkers = if with_people {
        add_walkers(&mut sim)
    } else {
        Vec::new()
    };
    let mut leg = 0;
    let mut run_for = |duration: Duration, sim: &mut ArmSim| -> anyhow::Result<(u64, f64)> {
        let start = Instant::now();
        let mut steps = 0u64;
        while start.elapsed() < duration {
            // Check the clock every 64 steps only: reading it costs more than a step's share.
            for _ in 0..64 {
                keep_arm_moving(sim, &mut leg)?;
                move_walkers(sim, &walkers);
                sim.step();
            }
            steps += 64;
            progress.set_position(progress.position().max(start.elapsed().as_millis() as u64));
        }
        Ok((steps, start.elapsed().as_secs_f64()))
    };
    progress.set_message(format!("{case}: warm-up"));
    progress.set_position(0);
    run_for(Duration::from_millis(500), &mut sim)?;
    progress.set_message(case.to_owned());
    progress.set_position(0);
    let (steps, wall) = run_for(Duration::from_secs_f64(args.seconds), &mut sim)?;
    let steps_per_second = steps as f64 / wall;
    Ok(CaseResult {
        case,
        steps,
        wall_s: wall,
        steps_per_second,
        real_time_factor: steps_per_second / args.rate,
    })
}

fn physics(args: &PhysicsArgs) -> anyhow::Result<()> {
    if !(args.seconds.is_finite() && args.seconds > 0.0) {
        bail!("--seconds {}: expected a positive duration", args.seconds);
    }
    let model = Arc::new(RobotModel::mycobot_320()?);
    let progress = ProgressBar::new((args.seconds * 1000.0) as u64);
    progress.set_style(
        ProgressStyle::with_template("{spinner} {msg:<32} [{bar:30}] {pos}/{len} ms")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let alone = measure("arm alone", false, args, &model, &progress)?;
    let with_people = measure("arm + 3 kinematic people", true, args, &model, &progress)?;
    progress.finish_and_clear();
    let report = PhysicsReport {
        rate_hz: args.rate,
        ratio_with_people_to_alone: with_people.steps_per_second / alone.steps_per_second,
        cases: vec![alone, with_people],
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!(
        "physics benchmark, MyCobot 320 at {} Hz, {} s per case, single thread",
        args.rate, args.seconds
    );
    for case in &report.cases {
        println!(
            "  {:<28} {:>9.0} steps/s  ({:>6.1}x real time, {} steps in {:.2} s)",
            case.case, case.steps_per_second, case.real_time_factor, case.steps, case.wall_s
        );
    }
    println!(
        "  ratio with people / alone: {:.3}",
        report.ratio_with_people_to_alone
    );
    Ok(())
}
