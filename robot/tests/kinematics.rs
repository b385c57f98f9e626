//! Forward kinematics from the URDF chain against rapier's multibody, and the look-at solver.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use std::sync::Arc;

use hri_robot::{
    ArmSim, ArmSimConfig, LookAtOptions, MYCOBOT_CAMERA_LINK, MYCOBOT_FLANGE_LINK, RobotModel,
    optical_axis_angle,
};
use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_configuration(model: &RobotModel, rng: &mut ChaCha8Rng) -> Vec<f64> {
    model
        .dof_limits()
        .iter()
        .map(|l| rng.random_range(l.lower..=l.upper))
        .collect()
}

#[test]
fn flange_at_zero_matches_the_vendor_figure() {
    let model = RobotModel::mycobot_320().unwrap();
    let flange = model.link_pose(&[0.0; 6], MYCOBOT_FLANGE_LINK).unwrap();
    let expected = Vector3::new(0.0, -0.137, 0.523);
    let error = (flange.translation.vector - expected).norm();
    assert!(error < 1e-3, "flange at {:?}", flange.translation.vector);
}

#[test]
fn urdf_fk_matches_rapier_link_poses_over_random_configurations() {
    let model = Arc::new(RobotModel::mycobot_320().unwrap());
    let mut sim = ArmSim::new(model.clone(), ArmSimConfig::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut worst_position = 0.0f64;
    let mut worst_angle = 0.0f64;
    for _ in 0..128 {
        // Round through f32 first: rapier stores joint coordinates in f32.
        let q: Vec<f64> = random_configuration(&model, &mut rng)
            .into_iter()
            .map(|v| f64::from(v as f32))
            .collect();
        sim.teleport(&q).unwrap();
        let fk = model.forward_kinematics(&q).unwrap();
        for (index, link) in model.links().iter().enumerate() {
            let simulated = sim.link_pose_world(&link.name).unwrap();
            worst_position = worst_position
                .max((simulated.translation.vector - fk[index].translation.vector).norm());
            worst_angle = worst_angle.max(simulated.rotation.angle_to(&fk[index].rotation));
        }
        assert_eq!(sim.joint_positions(), q);
    }
    assert!(
        worst_position < 1e-6,
        "worst position error {worst_position} m"
    );
    assert!(worst_angle < 1e-5, "worst rotation error {worst_angle} rad");
}

#[test]
fn fk_rejects_wrong_length_vectors() {
    let model = RobotModel::mycobot_320().unwrap();
    let err = model.forward_kinematics(&[0.0; 5]).unwrap_err();
    assert!(err.to_string().contains("expected 6"), "{err}");
}

#[test]
fn look_at_points_the_camera_at_targets_in_front_of_the_arm() {
    let model = RobotModel::mycobot_320().unwrap();
    let home = [0.0, -0.6, 1.2, 0.9, 0.0, 0.0];
    let targets = [
        Point3::new(1.5, 0.0, 1.0),
        Point3::new(2.0, 1.0, 1.6),
        Point3::new(1.2, -1.5, 0.6),
        Point3::new(-1.0, 2.0, 1.2),
    ];
    for target in targets {
        let q = model
            .look_at(
                MYCOBOT_CAMERA_LINK,
                &target,
                &home,
                &LookAtOptions::default(),
            )
            .unwrap_or_else(|e| panic!("{target:?}: {e}"));
        let camera = model.link_pose(&q, MYCOBOT_CAMERA_LINK).unwrap();
        let angle = optical_axis_angle(&camera, &target);
        assert!(angle < 1e-3, "{target:?}: off by {angle} rad");
        // Level horizon: image right (camera x) stays horizontal, image down points down.
        let right = camera.rotation * Vector3::x();
        let down = camera.rotation * Vector3::y();
        assert!(right.z.abs() < 1e-3, "{target:?}: tilted horizon {right:?}");
        assert!(down.z < 0.0, "{target:?}: upside down");
        let (clamped, hits) = model.clamp_to_limits(&q).unwrap();
        assert!(hits.is_empty());
        assert_eq!(clamped, q);
    }
}

#[test]
fn look_at_a_point_inside_the_base_is_unreachable() {
    let model = RobotModel::mycobot_320().unwrap();
    // Straight below the flange, inside the base column: the camera cannot turn that far.
    let err = model
        .look_at(
            MYCOBOT_CAMERA_LINK,
            &Point3::new(0.0, 0.0, 0.05),
            &[0.0; 6],
            &LookAtOptions {
                max_iterations: 20,
                ..LookAtOptions::default()
            },
        )
        .map(|q| {
            let camera = model.link_pose(&q, MYCOBOT_CAMERA_LINK).unwrap();
            optical_axis_angle(&camera, &Point3::new(0.0, 0.0, 0.05))
        });
    // Either the solver says so, or (if it found a way) the answer must be exact.
    match err {
        Err(e) => assert!(e.to_string().contains("cannot point"), "{e}"),
        Ok(angle) => assert!(angle < 1e-3),
    }
}
