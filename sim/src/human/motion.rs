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

/// Eye rotation limit beyond the head's, rad.
pub const EYE_LIMIT: f64 = 0.5;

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

/// A point of a scripted floor path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoint {
    /// Floor position, m.
    pub position: [f64; 2],
    /// Speed while walking toward this point, m/s.
    pub speed: f64,
}

/// Walks a person along waypoints on the floor: straight legs between points at each leg's
/// speed, heading turned toward the next point at a limited rate (smooth turns), gait phase
/// advanced so that the stride matches the speed. Stepped with a fixed `dt`: deterministic.
#[derive(Debug, Clone, PartialEq)]
pub struct PathFollower {
    position: [f64; 2],
    heading: f64,
    waypoints: Vec<Waypoint>,
    next: usize,
    speed: f64,
    gait_phase: f64,
    pending_turn: Option<f64>,
    /// Through the last waypoint without braking; done on reaching it.
    through: bool,
    /// Largest turn rate, rad/s (default 2.5).
    pub max_turn_rate: f64,
    /// Acceleration toward the leg's speed, m/s² (default 1.5).
    pub acceleration: f64,
}

impl PathFollower {
    /// Starts at `position` facing `heading`, at rest.
    #[must_use]
    pub fn new(position: [f64; 2], heading: f64, waypoints: Vec<Waypoint>) -> Self {
        Self {
            position,
            heading,
            waypoints,
            next: 0,
            speed: 0.0,
            gait_phase: 0.0,
            pending_turn: None,
            through: false,
            max_turn_rate: 2.5,
            acceleration: 1.5,
        }
    }

    /// Walks through the last waypoint without braking and is done on reaching it, still at
    /// speed.
    #[must_use]
    pub fn through(mut self) -> Self {
        self.through = true;
        self
    }

    /// Takes over from `previous` at its speed and gait phase (a walk after a walk through).
    #[must_use]
    pub fn taking_over(mut self, previous: &PathFollower) -> Self {
        self.speed = previous.speed;
        self.gait_phase = previous.gait_phase;
        self
    }

    /// Whether it walks through its last waypoint.
    #[must_use]
    pub fn is_through(&self) -> bool {
        self.through
    }

    /// Stops, then turns on the spot to face `heading` (rad) before walking on.
    pub fn turn_in_place(&mut self, heading: f64) {
        self.pending_turn = Some(heading);
    }

    /// Advances by `dt` seconds.
    pub fn step(&mut self, dt: f64, proportions: &Proportions) {
        if let Some(goal) = self.pending_turn {
            self.speed = (self.speed - self.acceleration * dt).max(0.0);
            if self.speed == 0.0 {
                let turn = wrap(goal - self.heading);
                let max_turn = self.max_turn_rate * dt;
                self.heading += turn.clamp(-max_turn, max_turn);
                // Small steps on the spot while turning.
                self.gait_phase +=
                    0.8 * dt * turn.signum() * f64::from(u8::from(turn.abs() > 1e-3));
                if turn.abs() <= max_turn {
                    self.heading = goal;
                    self.pending_turn = None;
                }
            }
            self.advance(dt, proportions);
            return;
        }
        let Some(target) = self.waypoints.get(self.next).copied() else {
            // Path done: slow to a stop.
            self.speed = (self.speed - self.acceleration * dt).max(0.0);
            self.advance(dt, proportions);
            return;
        };
        let dx = target.position[0] - self.position[0];
        let dy = target.position[1] - self.position[1];
        let distance = (dx * dx + dy * dy).sqrt();
        // Brake for the last waypoint, so the person stops on it (unless walking through).
        let last = self.next + 1 == self.waypoints.len() && !self.through;
        let wanted = if last {
            target
                .speed
                .min((2.0 * self.acceleration * distance).sqrt())
        } else {
            target.speed
        };
        // Walking through, the last point counts as reached within a stride's reach (the
        // heading need not swing round for a point just missed).
        let reach = if self.through && self.next + 1 == self.waypoints.len() {
            0.15
        } else {
            0.05
        };
        if distance < reach || (last && distance < 0.02) {
            self.next += 1;
        }
        let desired = dy.atan2(dx);
        let turn = (desired - self.heading + std::f64::consts::PI)
            .rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        let max_turn = self.max_turn_rate * dt;
        self.heading += turn.clamp(-max_turn, max_turn);
        let delta = (wanted - self.speed).clamp(-self.acceleration * dt, self.acceleration * dt);
        self.speed += delta;
        // Turning on the spot while far off course: walk slowly.
        if turn.abs() > 1.0 {
            self.speed = self.speed.min(0.3);
        }
        self.advance(dt, proportions);
    }

    fn advance(&mut self, dt: f64, proportions: &Proportions) {
        self.position[0] += self.speed * self.heading.cos() * dt;
        self.position[1] += self.speed * self.heading.sin() * dt;
        self.gait_phase += gait_rate(proportions, self.speed) * dt;
    }

    /// Floor position, m.
    #[must_use]
    pub fn position(&self) -> [f64; 2] {
        self.position
    }

    /// Heading, rad (0 = world +x).
    #[must_use]
    pub fn heading(&self) -> f64 {
        self.heading
    }

    /// Current speed, m/s.
    #[must_use]
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// Gait phase in cycles.
    #[must_use]
    pub fn gait_phase(&self) -> f64 {
        self.gait_phase
    }

    /// Whether every waypoint was reached, no turn is pending and the person stands still.
    #[must_use]
    pub fn is_done(&self) -> bool {
        self.next >= self.waypoints.len()
            && (self.through || self.speed == 0.0)
            && self.pending_turn.is_none()
    }
}

fn wrap(angle: f64) -> f64 {
    (angle + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// Intensity of an expression ramped linearly from `from` to `to` over `duration` s starting at
/// `start` s, at time `t` (held before and after).
#[must_use]
pub fn ramp(t: f64, start: f64, duration: f64, from: f64, to: f64) -> f64 {
    if duration <= 0.0 || t >= start + duration {
        if t >= start { to } else { from }
    } else if t <= start {
        from
    } else {
        from + (to - from) * (t - start) / duration
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn proportions() -> Proportions {
        Proportions {
            leg_length: 0.9,
            arms: [(Vector3::y(), Vector3::y()), (-Vector3::y(), -Vector3::y())],
        }
    }

    #[test]
    fn stride_matches_speed_so_feet_do_not_slide() {
        let p = proportions();
        for speed in [0.5, 1.0, 1.4, 1.8] {
            // Distance per gait cycle equals two step lengths.
            let per_cycle = speed / gait_rate(&p, speed);
            assert!((per_cycle - 2.0 * p.step_length(speed)).abs() < 1e-12);
            // And the hip swing produces that step: 2·L·sin(θ) = step.
            let step = 2.0 * p.leg_length * p.hip_amplitude(speed).sin();
            assert!((step - p.step_length(speed)).abs() < 1e-9);
        }
        assert_eq!(gait_rate(&p, 0.0), 0.0);
    }

    #[test]
    fn turning_in_place_does_not_move_the_person() {
        let p = proportions();
        let mut walker = PathFollower::new([1.0, 2.0], 0.0, Vec::new());
        walker.turn_in_place(std::f64::consts::PI / 2.0);
        for _ in 0..240 {
            walker.step(1.0 / 240.0, &p);
        }
        assert_eq!(walker.position(), [1.0, 2.0]);
        assert!((walker.heading() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!(walker.is_done());
    }

    #[test]
    fn ramps_hold_then_interpolate() {
        assert_eq!(ramp(0.5, 1.0, 2.0, 0.0, 1.0), 0.0);
        assert!((ramp(2.0, 1.0, 2.0, 0.0, 1.0) - 0.5).abs() < 1e-12);
        assert_eq!(ramp(5.0, 1.0, 2.0, 0.0, 1.0), 1.0);
        assert_eq!(ramp(1.0, 1.0, 0.0, 0.2, 0.9), 0.9);
    }

    #[test]
    fn path_follower_reaches_its_waypoints_and_stops() {
        let p = proportions();
        let mut walker = PathFollower::new(
            [5.0, 2.0],
            std::f64::consts::PI,
            vec![
                Waypoint {
                    position: [3.0, 0.5],
                    speed: 1.3,
                },
                Waypoint {
                    position: [1.0, 0.0],
                    speed: 1.0,
                },
            ],
        );
        let dt = 1.0 / 240.0;
        let mut steps = 0;
        while !walker.is_done() && steps < 240 * 30 {
            walker.step(dt, &p);
            assert!(walker.speed() <= 1.3 + 1e-9);
            steps += 1;
        }
        assert!(walker.is_done(), "still walking after 30 s");
        let [x, y] = walker.position();
        assert!(
            (x - 1.0).abs() < 0.1 && y.abs() < 0.1,
            "stopped at ({x}, {y})"
        );
        assert!(walker.gait_phase() > 1.0);
    }

    /// A walk through its last point hands its speed to the next walk: the person changes
    /// pace and direction without stopping; a walk that stops starts the next from rest.
    #[test]
    fn a_walk_through_hands_its_speed_to_the_next() {
        let p = proportions();
        let dt = 1.0 / 240.0;
        let leg = |to: [f64; 2], speed: f64| {
            vec![Waypoint {
                position: to,
                speed,
            }]
        };
        let finish = |walker: &mut PathFollower| {
            let mut steps = 0;
            while !walker.is_done() && steps < 240 * 30 {
                walker.step(dt, &p);
                steps += 1;
            }
            assert!(walker.is_done());
        };
        let mut first =
            PathFollower::new([6.0, 2.0], std::f64::consts::PI, leg([4.0, 2.0], 1.5)).through();
        finish(&mut first);
        assert!(
            first.speed() > 1.4,
            "slowed at the point: {}",
            first.speed()
        );
        let mut second = PathFollower::new(first.position(), first.heading(), leg([2.0, 0.0], 0.8))
            .taking_over(&first);
        let mut lowest = f64::INFINITY;
        let mut steps = 0;
        while !second.is_done() && steps < 240 * 30 {
            second.step(dt, &p);
            if second.position()[0] > 2.6 {
                lowest = lowest.min(second.speed());
            }
            steps += 1;
        }
        assert!(lowest > 0.75, "stopped between the walks: {lowest}");
        let [x, y] = second.position();
        assert!((x - 2.0).abs() < 0.1 && y.abs() < 0.1, "({x}, {y})");
        // Without `through`, the first walk ends at rest.
        let mut stopping =
            PathFollower::new([6.0, 2.0], std::f64::consts::PI, leg([4.0, 2.0], 1.5));
        finish(&mut stopping);
        assert_eq!(stopping.speed(), 0.0);
    }
}
