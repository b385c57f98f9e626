//! Procedural motion for MakeHuman bodies: a relaxed stance (the base mesh stands with its arms
//! out), a walk cycle whose stride matches the speed, head and gaze turned toward a target
//! within limits, and a wave.
//!
//! Rotations are about bone heads in the body frame's axes (x forward, y left, z up), composed
//! down the rig, as [`super::HumanPose`] expects.

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

use super::HumanBody;
use crate::error::Result;

/// Head turn limits, rad: yaw (left/right), pitch (up/down).
pub const HEAD_YAW_LIMIT: f64 = 1.2;
/// See [`HEAD_YAW_LIMIT`].
pub const HEAD_PITCH_LIMIT: f64 = 0.6;

/// What the body does at one instant, besides where it stands.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotionState {
    /// Walking speed, m/s (0 = standing).
    pub speed: f64,
    /// Gait phase in cycles (one cycle = two steps); advance it with [`gait_rate`].
    pub gait_phase: f64,
    /// World point the head turns toward, if any.
    pub look_at: Option<Point3<f64>>,
    /// Wave progress in cycles, if waving (right hand raised, forearm swinging).
    pub wave_phase: Option<f64>,
    /// Sway phase in cycles for idle breathing/sway while standing.
    pub idle_phase: f64,
}

/// Geometry of a body that the motion needs (leg length for the stride, rest arm directions).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proportions {
    /// Hip joint to ankle, m.
    pub leg_length: f64,
    /// Rest directions (body frame, unit) of the upper arm and forearm, left then right.
    pub arms: [(Vector3<f64>, Vector3<f64>); 2],
}

impl Proportions {
    /// Measures a body.
    pub fn of(body: &HumanBody) -> Result<Self> {
        let hip = body.bone_head("upperleg01.L")?;
        let knee = body.bone_head("lowerleg01.L")?;
        let ankle = body.bone_head("foot.L")?;
        let arm = |side: &str| -> Result<(Vector3<f64>, Vector3<f64>)> {
            let shoulder = body.bone_head(&format!("upperarm01.{side}"))?;
            let elbow = body.bone_head(&format!("lowerarm01.{side}"))?;
            let wrist = body.bone_head(&format!("wrist.{side}"))?;
            Ok(((elbow - shoulder).normalize(), (wrist - elbow).normalize()))
        };
        Ok(Self {
            leg_length: (knee - hip).norm() + (ankle - knee).norm(),
            arms: [arm("L")?, arm("R")?],
        })
    }

    /// Step length at `speed`, m: longer steps when faster, as people walk (≈0.7 m at 1.3 m/s
    /// for a 0.9 m leg).
    #[must_use]
    pub fn step_length(&self, speed: f64) -> f64 {
        (self.leg_length * (0.35 + 0.3 * speed.min(2.0))).max(0.05)
    }

    /// Hip swing amplitude that makes that step length, rad.
    #[must_use]
    pub fn hip_amplitude(&self, speed: f64) -> f64 {
        (self.step_length(speed) / (2.0 * self.leg_length))
            .clamp(0.0, 0.9)
            .asin()
    }
}

/// Gait cycles per second at `speed`: one cycle covers two steps, so the feet do not slide.
#[must_use]
pub fn gait_rate(proportions: &Proportions, speed: f64) -> f64 {
    if speed <= 0.0 {
        0.0
    } else {
        speed / (2.0 * proportions.step_length(speed))
    }
}

fn about(axis: Vector3<f64>, angle: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle)
}

/// Bone rotations for `state` of a body standing at `root` (body frame in the world).
#[must_use]
pub fn bone_rotations(
    proportions: &Proportions,
    root: &Isometry3<f64>,
    state: &MotionState,
) -> BTreeMap<String, UnitQuaternion<f64>> {
    let mut bones = BTreeMap::new();
    let tau = std::f64::consts::TAU;
    let x = Vector3::x();
    let y = Vector3::y();
    let z = Vector3::z();
    let walking = state.speed > 0.0;
    let phase = state.gait_phase * tau;
    let hip = if walking {
        proportions.hip_amplitude(state.speed)
    } else {
        0.0
    };
    let arm_swing = 0.6 * hip;
    // Arms hang 8° out from the sides, swinging opposite to the legs; elbows slightly bent.
    let abduction = 8f64.to_radians();
    for (index, (side, sign)) in [("L", 1.0), ("R", -1.0)].into_iter().enumerate() {
        let (upper_rest, fore_rest) = proportions.arms[index];
        let swing = about(y, -sign * arm_swing * phase.sin());
        let mut upper_target = swing * Vector3::new(0.0, sign * abduction.sin(), -abduction.cos());
        let flex = 0.2 + 0.3 * arm_swing;
        let mut fore_target = swing * Vector3::new(flex.sin(), sign * abduction.sin(), -flex.cos());
        if let (Some(wave), "R") = (state.wave_phase, side) {
            // Upper arm out and up, forearm up, swinging side to side.
            upper_target = Vector3::new(0.15, -0.8, 0.45);
            let a = 0.35 * (wave * tau).sin();
            fore_target = Vector3::new(0.15, -a.sin(), a.cos());
        }
        let upper =
            UnitQuaternion::rotation_between(&upper_rest, &upper_target).unwrap_or_default();
        let fore = UnitQuaternion::rotation_between(&fore_rest, &(upper.inverse() * fore_target))
            .unwrap_or_default();
        bones.insert(format!("upperarm01.{side}"), upper);
        bones.insert(format!("lowerarm01.{side}"), fore);
    }
    if walking {
        // Hips swing about y (pitch: positive y rotation moves a leg backwards? forward is +x,
        // so a rotation of −θ about y swings the foot forward).
        for (side, sign) in [("L", 1.0), ("R", -1.0)] {
            let swing = sign * hip * phase.sin();
            bones.insert(format!("upperleg01.{side}"), about(y, -swing));
            // Knee bends while the leg swings forward (the first half of its cycle).
            let swing_phase = (phase
                + if sign > 0.0 {
                    0.0
                } else {
                    std::f64::consts::PI
                })
            .rem_euclid(tau);
            let knee = if swing_phase < std::f64::consts::PI {
                1.1 * hip * (swing_phase).sin()
            } else {
                0.15 * hip * (swing_phase).sin().abs()
            };
            bones.insert(format!("lowerleg01.{side}"), about(y, knee));
        }
        bones.insert("spine05".to_owned(), about(z, 0.08 * phase.sin()));
    } else {
        // Idle: a little sway of the trunk.
        let sway = 0.015 * (state.idle_phase * tau).sin();
        bones.insert("spine05".to_owned(), about(x, sway));
    }
    if let Some(target) = state.look_at {
        // Turn neck and head toward the target, shared 40/60, within limits.
        let in_body = root.inverse_transform_point(&target);
        let head_height = 1.55;
        let direction = in_body.coords - Vector3::new(0.0, 0.0, head_height);
        let yaw = direction
            .y
            .atan2(direction.x)
            .clamp(-HEAD_YAW_LIMIT, HEAD_YAW_LIMIT);
        let horizontal = (direction.x * direction.x + direction.y * direction.y).sqrt();
        // Looking down is a positive rotation about y (the face's +x goes to −z).
        let pitch = (-direction.z)
            .atan2(horizontal)
            .clamp(-HEAD_PITCH_LIMIT, HEAD_PITCH_LIMIT);
        bones.insert(
            "neck01".to_owned(),
            about(z, 0.4 * yaw) * about(y, 0.4 * pitch),
        );
        bones.insert(
            "head".to_owned(),
            about(z, 0.6 * yaw) * about(y, 0.6 * pitch),
        );
    }
    bones
}

/// The body frame standing at `(x, y)` on a floor at height `floor_z`, facing `yaw` (rad,
/// 0 = world +x).
#[must_use]
pub fn placement(x: f64, y: f64, floor_z: f64, yaw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        nalgebra::Translation3::new(x, y, floor_z),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
    )
}
