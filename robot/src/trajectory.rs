//! Time-parameterised joint-space motion: a straight line in joint space timed by one shared
//! trapezoidal velocity profile, so every joint starts and stops together and none exceeds its
//! velocity or acceleration limit.

use crate::error::{Result, RobotError};
use crate::model::JointLimits;

/// A sample of a trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectorySample {
    /// Positions.
    pub position: Vec<f64>,
    /// Velocities.
    pub velocity: Vec<f64>,
}

/// A synchronised trapezoidal joint trajectory from rest to rest.
///
/// All joints follow `q(t) = start + (goal − start) · s(t)` where `s` rises from 0 to 1 with a
/// trapezoidal speed profile (or a triangular one for short moves). The profile's normalised
/// speed and acceleration are the tightest of the joints' `velocity / |Δq|` and
/// `acceleration / |Δq|`, so the slowest joint sets the pace and no joint is over its limits.
#[derive(Debug, Clone, PartialEq)]
pub struct JointTrajectory {
    start: Vec<f64>,
    goal: Vec<f64>,
    /// Normalised cruise speed, 1/s.
    cruise_speed: f64,
    /// Normalised acceleration, 1/s².
    acceleration: f64,
    /// Time spent accelerating (and decelerating), s.
    ramp_time: f64,
    duration: f64,
}

impl JointTrajectory {
    /// Plans a move from `start` to `goal` (same length as `limits`) at rest at both ends.
    pub fn plan(start: &[f64], goal: &[f64], limits: &[JointLimits]) -> Result<Self> {
        if start.len() != limits.len() || goal.len() != limits.len() {
            return Err(RobotError::WrongDof {
                expected: limits.len(),
                found: if start.len() == limits.len() {
                    goal.len()
                } else {
                    start.len()
                },
            });
        }
        let mut cruise_speed = f64::INFINITY;
        let mut acceleration = f64::INFINITY;
        for ((a, b), limit) in start.iter().zip(goal).zip(limits) {
            let distance = (b - a).abs();
            if !distance.is_finite() {
                return Err(RobotError::InvalidArgument {
                    what: "trajectory",
                    reason: format!("start {a} or goal {b} is not finite"),
                });
            }
            if distance > 0.0 {
                cruise_speed = cruise_speed.min(limit.velocity / distance);
                acceleration = acceleration.min(limit.acceleration / distance);
            }
        }
        if !cruise_speed.is_finite() {
            // Already there: a zero-length trajectory.
            return Ok(Self {
                start: start.to_vec(),
                goal: goal.to_vec(),
                cruise_speed: 0.0,
                acceleration: 0.0,
                ramp_time: 0.0,
                duration: 0.0,
            });
        }
        // Trapezoid for a unit distance; triangular when the cruise speed is never reached.
        let (ramp_time, duration) = if cruise_speed * cruise_speed / acceleration >= 1.0 {
            let ramp = (1.0 / acceleration).sqrt();
            cruise_speed = acceleration * ramp;
            (ramp, 2.0 * ramp)
        } else {
            let ramp = cruise_speed / acceleration;
            (ramp, ramp + 1.0 / cruise_speed)
        };
        Ok(Self {
            start: start.to_vec(),
            goal: goal.to_vec(),
            cruise_speed,
            acceleration,
            ramp_time,
            duration,
        })
    }

    /// Total duration, s.
    #[must_use]
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Where the trajectory ends.
    #[must_use]
    pub fn goal(&self) -> &[f64] {
        &self.goal
    }

    /// Normalised progress `s` and its rate at time `t` (clamped to the trajectory's span).
    fn progress(&self, t: f64) -> (f64, f64) {
        if self.duration <= 0.0 || t >= self.duration {
            return (1.0, 0.0);
        }
        let t = t.max(0.0);
        let a = self.acceleration;
        let ramp = self.ramp_time;
        if t < ramp {
            (0.5 * a * t * t, a * t)
        } else if t <= self.duration - ramp {
            (
                0.5 * a * ramp * ramp + self.cruise_speed * (t - ramp),
                self.cruise_speed,
            )
        } else {
            let remaining = self.duration - t;
            (1.0 - 0.5 * a * remaining * remaining, a * remaining)
        }
    }

    /// Positions and velocities at time `t` after the start.
    #[must_use]
    pub fn sample(&self, t: f64) -> TrajectorySample {
        let (s, rate) = self.progress(t);
        let (position, velocity) = self
            .start
            .iter()
            .zip(&self.goal)
            .map(|(a, b)| {
                if s >= 1.0 {
                    (*b, 0.0)
                } else {
                    (a + (b - a) * s, (b - a) * rate)
                }
            })
            .unzip();
        TrajectorySample { position, velocity }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits(velocity: f64, acceleration: f64) -> JointLimits {
        JointLimits {
            lower: -3.0,
            upper: 3.0,
            velocity,
            acceleration,
            effort: 1.0,
        }
    }

    #[test]
    fn ends_at_goal_and_respects_every_limit() {
        let lims = [limits(2.0, 4.0), limits(1.0, 6.0), limits(2.6, 1.0)];
        let start = [0.0, 0.5, -1.0];
        let goal = [1.5, -0.5, -0.2];
        let traj = JointTrajectory::plan(&start, &goal, &lims).unwrap();
        let dt = 1e-3;
        let mut previous = traj.sample(0.0);
        assert_eq!(previous.position, start.to_vec());
        let steps = (traj.duration() / dt).ceil() as usize + 10;
        for k in 1..=steps {
            let now = traj.sample(k as f64 * dt);
            for (j, limit) in lims.iter().enumerate() {
                assert!(now.velocity[j].abs() <= limit.velocity + 1e-9);
                let acc = (now.velocity[j] - previous.velocity[j]) / dt;
                assert!(
                    acc.abs() <= limit.acceleration * 1.0001 + 1e-6,
                    "joint {j} acc {acc}"
                );
            }
            previous = now;
        }
        assert_eq!(previous.position, goal.to_vec());
        assert!(previous.velocity.iter().all(|v| *v == 0.0));
    }

    #[test]
    fn short_moves_use_a_triangular_profile() {
        let traj = JointTrajectory::plan(&[0.0], &[0.01], &[limits(2.0, 4.0)]).unwrap();
        // 0.01 rad at 4 rad/s²: 2·sqrt(0.01/4) = 0.1 s, peak speed 0.2 rad/s.
        assert!((traj.duration() - 0.1).abs() < 1e-12);
        let middle = traj.sample(0.05);
        assert!((middle.velocity[0] - 0.2).abs() < 1e-12);
        assert!((middle.position[0] - 0.005).abs() < 1e-12);
    }

    #[test]
    fn joints_are_synchronised() {
        let lims = [limits(1.0, 2.0), limits(1.0, 2.0)];
        let traj = JointTrajectory::plan(&[0.0, 0.0], &[2.0, 0.5], &lims).unwrap();
        let half = traj.sample(traj.duration() / 2.0);
        assert!((half.position[0] - 1.0).abs() < 1e-12);
        assert!((half.position[1] - 0.25).abs() < 1e-12);
        // The 2 rad joint sets the pace: normalised speed 0.5/s and acceleration 1/s², so
        // 0.5 s up, 1.5 s cruising, 0.5 s down.
        assert!((traj.duration() - 2.5).abs() < 1e-12, "{}", traj.duration());
    }

    #[test]
    fn zero_moves_are_instant() {
        let traj = JointTrajectory::plan(&[0.3], &[0.3], &[limits(1.0, 1.0)]).unwrap();
        assert_eq!(traj.duration(), 0.0);
        assert_eq!(traj.sample(0.0).position, vec![0.3]);
    }
}
