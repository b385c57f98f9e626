//! `hri-bench robot demo`: the arm's scripted moves (look at three people around it, nod a
//! greeting, go home) in its own fixed-step world: tracking error, steps/s, and a digest of the
//! trajectory that pins determinism across processes.

use std::sync::Arc;
use std::time::Instant;

use hri_robot::{ArmSim, ArmSimConfig, LookAtOptions, MYCOBOT_CAMERA_LINK, RobotModel};
use nalgebra::Point3;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::wire::digest::Digest;

/// One leg of the demo: where the arm goes and why.
struct Leg {
    label: &'static str,
    target: Vec<f64>,
}

/// The scripted demo: look at three people standing around the arm, nod a greeting, go home.
fn demo_script(model: &RobotModel) -> Result<Vec<Leg>> {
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

/// One leg's figures.
#[derive(Debug, Clone, Serialize)]
pub struct LegReport {
    /// What the leg does.
    pub label: &'static str,
    /// Planned duration, s.
    pub duration_s: f64,
    /// Largest joint tracking error while moving, rad.
    pub max_tracking_error_moving_rad: f64,
    /// Tracking error once settled, rad.
    pub tracking_error_at_rest_rad: f64,
}

/// The demo's figures.
#[derive(Debug, Clone, Serialize)]
pub struct DemoReport {
    /// The robot's name.
    pub robot: String,
    /// Physics rate, Hz.
    pub rate_hz: f64,
    /// Steps run.
    pub steps: u64,
    /// Sim seconds.
    pub sim_time_s: f64,
    /// Wall seconds.
    pub wall_time_s: f64,
    /// Steps per wall second.
    pub steps_per_second: f64,
    /// Largest tracking error while moving, rad.
    pub max_tracking_error_moving_rad: f64,
    /// Largest tracking error at rest, rad.
    pub max_tracking_error_at_rest_rad: f64,
    /// Joint positions at the end, rad.
    pub final_joint_positions: Vec<f64>,
    /// FNV-1a over the bits of every joint position at every step: equal digests mean
    /// bit-identical trajectories.
    pub trajectory_digest: String,
    /// Each leg.
    pub legs: Vec<LegReport>,
}

/// Runs the scripted moves on `model` at `rate_hz`, settling `settle_s` after each leg.
pub fn run_demo(model: RobotModel, rate_hz: f64, settle_s: f64) -> Result<DemoReport> {
    if !(settle_s.is_finite() && settle_s >= 0.0) {
        return Err(Error::invalid(
            "--settle",
            format!("{settle_s}; expected a non-negative number of seconds"),
        ));
    }
    if !(rate_hz.is_finite() && rate_hz >= 1.0) {
        return Err(Error::invalid(
            "--rate",
            format!("{rate_hz}; expected at least 1 Hz"),
        ));
    }
    let model = Arc::new(model);
    let legs = demo_script(&model)?;
    let config = ArmSimConfig {
        rate_hz,
        ..ArmSimConfig::default()
    };
    let mut sim = ArmSim::new(Arc::clone(&model), config)?;
    let settle_steps = (settle_s * rate_hz).round() as u64;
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
    Ok(DemoReport {
        robot: model.name().to_owned(),
        rate_hz,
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
    })
}
