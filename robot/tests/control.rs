//! Joint-space control in rapier: clamping, tracking at rest, determinism.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use std::sync::Arc;

use hri_robot::{ArmSim, ArmSimConfig, RobotModel};

fn sim() -> ArmSim {
    let model = Arc::new(RobotModel::mycobot_320().unwrap());
    ArmSim::new(model, ArmSimConfig::default()).unwrap()
}

fn run_to_rest(sim: &mut ArmSim, targets: &[f64]) {
    sim.command(targets).unwrap();
    while sim.is_moving() {
        sim.step();
    }
    sim.step_n(120); // 0.5 s to settle
}

#[test]
fn targets_beyond_limits_are_clamped_and_reported() {
    let mut sim = sim();
    let outcome = sim.command(&[4.0, 0.0, -3.0, 0.0, 0.0, 0.0]).unwrap();
    let names: Vec<&str> = outcome.clamped.iter().map(|c| c.joint.as_str()).collect();
    assert_eq!(names, ["joint1", "joint3"]);
    assert_eq!(outcome.clamped[0].used, 2.9322);
    assert_eq!(outcome.clamped[1].used, -2.5307);
    while sim.is_moving() {
        sim.step();
    }
    sim.step_n(120);
    let q = sim.joint_positions();
    assert!((q[0] - 2.9322).abs() < 1e-3, "{q:?}");
    assert!((q[2] + 2.5307).abs() < 1e-3, "{q:?}");
}

#[test]
fn tracks_within_one_milliradian_after_settling() {
    let mut sim = sim();
    let poses = [
        [0.8, -0.5, 1.0, 0.6, -0.4, 0.3],
        [-1.2, 0.7, -1.1, -0.5, 0.9, -1.5],
        [0.0, -1.4, 1.6, 1.2, 0.0, 0.0], // upper arm near horizontal: most gravity load
    ];
    for target in poses {
        run_to_rest(&mut sim, &target);
        let q = sim.joint_positions();
        for (j, (actual, wanted)) in q.iter().zip(target).enumerate() {
            assert!(
                (actual - wanted).abs() < 1e-3,
                "joint{} at {actual}, wanted {wanted}",
                j + 1
            );
        }
        let v = sim.joint_velocities();
        assert!(v.iter().all(|v| v.abs() < 1e-2), "{v:?}");
    }
}

#[test]
fn motion_respects_velocity_limits() {
    let mut sim = sim();
    sim.command(&[2.0, -1.0, 1.5, 1.0, 1.0, 2.0]).unwrap();
    let limits = sim.arm().model().dof_limits();
    let mut fastest = [0.0f64; 6];
    while sim.is_moving() {
        sim.step();
        for (f, v) in fastest.iter_mut().zip(sim.joint_velocities()) {
            *f = f.max(v.abs());
        }
    }
    for (j, (f, l)) in fastest.iter().zip(&limits).enumerate() {
        assert!(
            *f <= l.velocity * 1.05,
            "joint{} reached {f} rad/s > {}",
            j + 1,
            l.velocity
        );
        assert!(*f > 0.0);
    }
}

fn trajectory_bits() -> Vec<u64> {
    let mut sim = sim();
    let mut bits = Vec::new();
    for target in [
        [0.5, -0.4, 0.8, 0.2, -0.3, 0.1],
        [-0.7, 0.3, -0.5, 0.6, 0.4, -0.9],
    ] {
        sim.command(&target).unwrap();
        for _ in 0..300 {
            sim.step();
            bits.extend(sim.joint_positions().iter().map(|v| v.to_bits()));
        }
    }
    bits
}

#[test]
fn two_runs_are_bit_identical() {
    let first = trajectory_bits();
    let second = trajectory_bits();
    assert_eq!(first.len(), 2 * 300 * 6);
    assert!(first == second, "the two runs diverged");
}

#[test]
fn configurable_rate_changes_the_timestep() {
    let model = Arc::new(RobotModel::mycobot_320().unwrap());
    let config = ArmSimConfig {
        rate_hz: 120.0,
        ..ArmSimConfig::default()
    };
    let mut sim = ArmSim::new(model.clone(), config).unwrap();
    sim.step_n(120);
    assert!((sim.time() - 1.0).abs() < 1e-12);
    let bad = ArmSim::new(
        model,
        ArmSimConfig {
            rate_hz: 0.0,
            ..ArmSimConfig::default()
        },
    );
    assert!(bad.is_err());
}

#[test]
fn a_settled_arm_sleeps_where_it_rests_and_a_command_wakes_it() {
    let model = Arc::new(RobotModel::mycobot_320().unwrap());
    let awake_config = ArmSimConfig {
        sleep_when_settled: false,
        ..ArmSimConfig::default()
    };
    let mut sleeper = ArmSim::new(model.clone(), ArmSimConfig::default()).unwrap();
    let mut awake = ArmSim::new(model, awake_config).unwrap();
    let target = [0.3, -0.4, 0.5, 0.0, 0.2, 0.0];
    for sim in [&mut sleeper, &mut awake] {
        sim.command(&target).unwrap();
    }
    // Through the move and well past it: the sleeper dozes off once settled.
    for _ in 0..(5 * 240) {
        sleeper.step();
        awake.step();
    }
    assert!(sleeper.is_sleeping(), "the arm never settled");
    assert!(!awake.is_sleeping());
    let gap = |a: &ArmSim, b: &ArmSim| {
        a.joint_positions()
            .iter()
            .zip(b.joint_positions())
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    assert!(
        gap(&sleeper, &awake) < 1e-5,
        "rest poses differ by {}",
        gap(&sleeper, &awake)
    );
    assert!(sleeper.joint_velocities().iter().all(|v| *v == 0.0));
    assert!((sleeper.time() - awake.time()).abs() < 1e-12);

    // A command wakes it, and the move ends where the always-awake arm's does.
    let back = [0.0; 6];
    for sim in [&mut sleeper, &mut awake] {
        sim.command(&back).unwrap();
    }
    assert!(!sleeper.is_sleeping());
    for _ in 0..(5 * 240) {
        sleeper.step();
        awake.step();
    }
    assert!(
        gap(&sleeper, &awake) < 1e-4,
        "after the wake-up move: {}",
        gap(&sleeper, &awake)
    );
    assert!(sleeper.tracking_error() < 1e-3);
}
