//! `hri-bench bench physics`: rerunnable physics throughput figures, the arm alone and with
//! three kinematic human-sized bodies walking nearby.

use std::sync::Arc;
use std::time::{Duration, Instant};

use hri_robot::rapier3d::prelude::{
    ColliderBuilder, Group, InteractionGroups, InteractionTestMode, Pose, RigidBodyBuilder,
    RigidBodyHandle, Vec3,
};
use hri_robot::{ArmSim, ArmSimConfig, RobotModel};
use indicatif::ProgressBar;
use serde::Serialize;

use crate::error::{Error, Result};

/// What `bench physics` measures.
#[derive(Debug, Clone, Copy)]
pub struct PhysicsOptions {
    /// Wall-clock seconds to measure each case (after a 0.5 s warm-up; default 3).
    pub seconds: f64,
    /// Physics rate, Hz (default 240).
    pub rate: f64,
}

impl Default for PhysicsOptions {
    fn default() -> Self {
        Self {
            seconds: 3.0,
            rate: 240.0,
        }
    }
}

/// One case's throughput.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    /// Which case.
    pub case: &'static str,
    /// Steps run.
    pub steps: u64,
    /// Wall seconds.
    pub wall_s: f64,
    /// Steps per second.
    pub steps_per_second: f64,
    /// Sim seconds per wall second.
    pub real_time_factor: f64,
}

/// `bench physics`'s figures.
#[derive(Debug, Clone, Serialize)]
pub struct PhysicsReport {
    /// Physics rate, Hz.
    pub rate_hz: f64,
    /// Seconds per case.
    pub seconds: f64,
    /// The arm alone, then with people.
    pub cases: Vec<CaseResult>,
    /// Steps/s with people ÷ steps/s alone, from this one run.
    pub ratio_with_people_to_alone: f64,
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
fn keep_arm_moving(sim: &mut ArmSim, leg: &mut usize) -> Result<()> {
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
    args: &PhysicsOptions,
    model: &Arc<RobotModel>,
    progress: &ProgressBar,
) -> Result<CaseResult> {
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
    let mut run_for = |duration: Duration, sim: &mut ArmSim| -> Result<(u64, f64)> {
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

/// Steps/s of the arm alone and with three walkers; `progress` counts milliseconds of each case.
pub fn measure_physics(args: &PhysicsOptions, progress: &ProgressBar) -> Result<PhysicsReport> {
    if !(args.seconds.is_finite() && args.seconds > 0.0) {
        return Err(Error::invalid(
            "--seconds",
            format!("{}; expected a positive duration", args.seconds),
        ));
    }
    if !(args.rate.is_finite() && args.rate >= 1.0) {
        return Err(Error::invalid(
            "--rate",
            format!("{}; expected at least 1 Hz", args.rate),
        ));
    }
    let model = Arc::new(RobotModel::mycobot_320()?);
    progress.set_length((args.seconds * 1000.0) as u64);
    let alone = measure("arm alone", false, args, &model, progress)?;
    let with_people = measure("arm + 3 kinematic people", true, args, &model, progress)?;
    let report = PhysicsReport {
        rate_hz: args.rate,
        seconds: args.seconds,
        ratio_with_people_to_alone: with_people.steps_per_second / alone.steps_per_second,
        cases: vec![alone, with_people],
    };
    Ok(report)
}
