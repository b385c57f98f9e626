//! A self-contained fixed-step world holding just the arm: what `hri-bench robot demo`, the
//! physics benchmark and the tests drive. The `sim` crate builds its own world around an
//! [`Arm`] instead.

use std::sync::Arc;

use nalgebra::Isometry3;
use rapier3d::prelude::{IntegrationParameters, PhysicsWorld, Vec3};

use crate::arm::{Arm, ArmConfig, CommandOutcome};
use crate::error::{Result, RobotError};
use crate::model::{ClampedJoint, RobotModel};

/// Settings of an [`ArmSim`].
#[derive(Debug, Clone)]
pub struct ArmSimConfig {
    /// Physics rate, Hz (default: `240`).
    pub rate_hz: f64,
    /// Gravity in the world frame, m/s² (default: `[0, 0, -9.81]`; the world is z-up like ROS).
    pub gravity: [f64; 3],
    /// How the arm is built.
    pub arm: ArmConfig,
    /// Let the arm sleep once it has settled (no move planned, every joint still for
    /// [`SETTLE_STEPS`] steps), as rapier lets resting bodies sleep; a command or a teleport
    /// wakes it. Only while the world holds nothing but the arm: bodies added through
    /// [`ArmSim::world_mut`] keep it stepping (default: `true`).
    pub sleep_when_settled: bool,
}

/// Consecutive still steps after which a settled arm sleeps (0.2 s at 240 Hz).
pub const SETTLE_STEPS: u32 = 48;

/// Largest joint change over one step, rad (or m), that still counts as still: a few f32
/// steps at a joint angle near 1 rad (rapier is single precision), 0.5 mrad/s at 240 Hz.
const STILL_STEP: f64 = 2e-6;

impl Default for ArmSimConfig {
    fn default() -> Self {
        Self {
            rate_hz: 240.0,
            gravity: [0.0, 0.0, -9.81],
            arm: ArmConfig::default(),
            sleep_when_settled: true,
        }
    }
}

/// A rapier world stepped at a fixed rate with one arm in it.
///
/// Deterministic: single-threaded rapier, no wall clock, so the same commands give
/// bit-identical joint trajectories in one process and across processes.
pub struct ArmSim {
    world: PhysicsWorld,
    arm: Arm,
    dt: f64,
    steps: u64,
    /// Positions before and after the latest step, for encoder-style velocities.
    previous_positions: Vec<f64>,
    positions: Vec<f64>,
    sleep_when_settled: bool,
    /// Rigid bodies of the arm itself: a world with more never sleeps.
    arm_bodies: usize,
    /// Consecutive still steps so far; the arm sleeps at [`SETTLE_STEPS`].
    still_steps: u32,
}

impl ArmSim {
    /// A world with gravity and the arm at joint position 0.
    pub fn new(model: Arc<RobotModel>, config: ArmSimConfig) -> Result<Self> {
        if !(config.rate_hz.is_finite() && config.rate_hz > 0.0) {
            return Err(RobotError::InvalidArgument {
                what: "physics rate",
                reason: format!("{} Hz; expected a positive number", config.rate_hz),
            });
        }
        let dt = 1.0 / config.rate_hz;
        let mut world = PhysicsWorld {
            gravity: Vec3::new(
                config.gravity[0] as f32,
                config.gravity[1] as f32,
                config.gravity[2] as f32,
            ),
            integration_parameters: IntegrationParameters {
                dt: dt as f32,
                ..IntegrationParameters::default()
            },
            ..PhysicsWorld::default()
        };
        let arm = Arm::spawn(model, &mut world, config.arm)?;
        let positions = arm.joint_positions(&world);
        let arm_bodies = world.bodies.len();
        Ok(Self {
            world,
            arm,
            dt,
            steps: 0,
            previous_positions: positions.clone(),
            positions,
            sleep_when_settled: config.sleep_when_settled,
            arm_bodies,
            still_steps: 0,
        })
    }

    /// Advances one physics step (only the clock while the arm sleeps).
    pub fn step(&mut self) {
        self.steps += 1;
        if self.is_sleeping() {
            self.arm.advance_clock(self.dt);
            self.previous_positions.clone_from(&self.positions);
            return;
        }
        self.arm.prepare_step(&mut self.world, self.dt);
        self.world.step();
        self.previous_positions =
            std::mem::replace(&mut self.positions, self.arm.joint_positions(&self.world));
        let still = !self.arm.is_moving()
            && self
                .positions
                .iter()
                .zip(&self.previous_positions)
                .all(|(now, before)| (now - before).abs() < STILL_STEP);
        self.still_steps = if still { self.still_steps + 1 } else { 0 };
    }

    /// Whether the arm has settled and physics is skipped until the next command.
    #[must_use]
    pub fn is_sleeping(&self) -> bool {
        self.sleep_when_settled
            && self.still_steps >= SETTLE_STEPS
            && self.world.bodies.len() == self.arm_bodies
    }

    /// Advances `n` steps.
    pub fn step_n(&mut self, n: u64) {
        for _ in 0..n {
            self.step();
        }
    }

    /// Steps taken so far.
    #[must_use]
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Simulated time, s (steps × dt, so it never drifts).
    #[must_use]
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.dt
    }

    /// The timestep, s.
    #[must_use]
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The arm.
    #[must_use]
    pub fn arm(&self) -> &Arm {
        &self.arm
    }

    /// The rapier world (to add bodies around the arm).
    pub fn world_mut(&mut self) -> &mut PhysicsWorld {
        &mut self.world
    }

    /// The rapier world.
    #[must_use]
    pub fn world(&self) -> &PhysicsWorld {
        &self.world
    }

    /// Measured joint positions.
    #[must_use]
    pub fn joint_positions(&self) -> Vec<f64> {
        self.positions.clone()
    }

    /// Joint velocities over the latest step, (q_now − q_before) / dt, as an encoder would
    /// measure them.
    #[must_use]
    pub fn joint_velocities(&self) -> Vec<f64> {
        self.positions
            .iter()
            .zip(&self.previous_positions)
            .map(|(now, before)| (now - before) / self.dt)
            .collect()
    }

    /// See [`Arm::command`].
    pub fn command(&mut self, targets: &[f64]) -> Result<CommandOutcome> {
        self.still_steps = 0;
        self.arm.command(targets)
    }

    /// See [`Arm::teleport`].
    pub fn teleport(&mut self, q: &[f64]) -> Result<Vec<ClampedJoint>> {
        self.still_steps = 0;
        let clamped = self.arm.teleport(&mut self.world, q)?;
        self.positions = self.arm.joint_positions(&self.world);
        self.previous_positions.clone_from(&self.positions);
        Ok(clamped)
    }

    /// Whether a commanded motion is still under way.
    #[must_use]
    pub fn is_moving(&self) -> bool {
        self.arm.is_moving()
    }

    /// Pose of `link` in the world, from rapier.
    pub fn link_pose_world(&self, link: &str) -> Result<Isometry3<f64>> {
        self.arm.link_pose_world(&self.world, link)
    }

    /// Largest |reference − measured| over the joints, rad (or m).
    #[must_use]
    pub fn tracking_error(&self) -> f64 {
        self.joint_positions()
            .iter()
            .zip(self.arm.reference())
            .map(|(q, r)| (q - r).abs())
            .fold(0.0, f64::max)
    }
}
