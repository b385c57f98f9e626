//! Pointing a camera link at a world point: a small damped-least-squares solver over the
//! model's own forward kinematics (no simulator involved).

use nalgebra::{DMatrix, DVector, Isometry3, Point3, Vector3};

use crate::error::{Result, RobotError};
use crate::model::RobotModel;

/// Settings of [`RobotModel::look_at`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LookAtOptions {
    /// Also keep the image level: the camera's x axis (image right) horizontal and its y axis
    /// (image down) pointing downwards, so people appear upright (default: `true`).
    pub keep_level: bool,
    /// Damping λ of the least-squares step (default: `0.05`).
    pub damping: f64,
    /// Largest joint change per iteration, rad (default: `0.2`).
    pub max_step: f64,
    /// Convergence threshold on the pointing error, rad (default: `1e-4`).
    pub tolerance: f64,
    /// Iteration cap (default: `200`).
    pub max_iterations: usize,
}

impl Default for LookAtOptions {
    fn default() -> Self {
        Self {
            keep_level: true,
            damping: 0.05,
            max_step: 0.2,
            tolerance: 1e-4,
            max_iterations: 200,
        }
    }
}

/// Pointing error of an optical frame (z forward, x right, y down) relative to a target:
/// horizontal and vertical angle of the target off the optical axis, and optionally the roll
/// that tilts the horizon.
fn pointing_error(camera: &Isometry3<f64>, target: &Point3<f64>, keep_level: bool) -> Vec<f64> {
    let in_camera = camera.inverse_transform_point(target);
    let mut error = vec![
        in_camera.x.atan2(in_camera.z),
        in_camera.y.atan2(in_camera.z),
    ];
    if keep_level {
        let right = camera.rotation * Vector3::x();
        error.push(right.z.clamp(-1.0, 1.0).asin());
    }
    error
}

/// Angle between the optical axis of `camera` and the direction to `target`, rad.
#[must_use]
pub fn optical_axis_angle(camera: &Isometry3<f64>, target: &Point3<f64>) -> f64 {
    let in_camera = camera.inverse_transform_point(target);
    let direction = in_camera.coords.normalize();
    direction.z.clamp(-1.0, 1.0).acos()
}

impl RobotModel {
    /// Joint positions, starting from `seed`, that point `camera_link`'s optical axis (+z) at
    /// `target` (in the root link's frame). Only the joints on the chain from the root to the
    /// camera move; every result is inside the joint limits.
    ///
    /// Errors with [`RobotError::LookAtUnreachable`] when the residual angle stays above
    /// `10 × tolerance` (a target inside the arm, or one the limits do not let it face).
    pub fn look_at(
        &self,
        camera_link: &str,
        target: &Point3<f64>,
        seed: &[f64],
        options: &LookAtOptions,
    ) -> Result<Vec<f64>> {
        let camera_index = self.link_index(camera_link)?;
        self.check_dof(seed)?;
        if !target.coords.iter().all(|v| v.is_finite()) {
            return Err(RobotError::InvalidArgument {
                what: "look-at target",
                reason: format!("{target:?} is not finite"),
            });
        }
        let chain = self.dofs_on_chain(camera_index);
        let limits = self.dof_limits();
        let (mut q, _) = self.clamp_to_limits(seed)?;

        // Turn the base toward the target first: DLS converges slowly from behind.
        if let Some(&first) = chain.first() {
            let base = self.forward_kinematics(&q)?[camera_index];
            let in_camera = base.inverse_transform_point(target);
            if in_camera.z <= 0.0 {
                let here = base.translation.vector;
                let now = here.y.atan2(here.x);
                let wanted = target.y.atan2(target.x);
                q[first] = limits[first].clamp(q[first] + wrap_angle(wanted - now));
            }
        }

        let step_h = 1e-6;
        let mut iterations = 0;
        let mut error = self.look_at_error(&q, camera_index, target, options.keep_level)?;
        while iterations < options.max_iterations && norm(&error) > options.tolerance {
            iterations += 1;
            let rows = error.len();
            let mut jacobian = DMatrix::zeros(rows, chain.len());
            for (column, &dof) in chain.iter().enumerate() {
                let mut plus = q.clone();
                let mut minus = q.clone();
                plus[dof] += step_h;
                minus[dof] -= step_h;
                let e_plus = self.look_at_error(&plus, camera_index, target, options.keep_level)?;
                let e_minus =
                    self.look_at_error(&minus, camera_index, target, options.keep_level)?;
                for row in 0..rows {
                    jacobian[(row, column)] = (e_plus[row] - e_minus[row]) / (2.0 * step_h);
                }
            }
            let e = DVector::from_column_slice(&error);
            let damping = options.damping * options.damping;
            let jjt = &jacobian * jacobian.transpose() + DMatrix::identity(rows, rows) * damping;
            let Some(solved) = jjt.lu().solve(&(-e)) else {
                break;
            };
            let mut delta = jacobian.transpose() * solved;
            let largest = delta.amax();
            if largest > options.max_step {
                delta *= options.max_step / largest;
            }
            for (column, &dof) in chain.iter().enumerate() {
                q[dof] = limits[dof].clamp(q[dof] + delta[column]);
            }
            error = self.look_at_error(&q, camera_index, target, options.keep_level)?;
        }
        let camera = self.forward_kinematics(&q)?[camera_index];
        let residual = optical_axis_angle(&camera, target);
        if residual > options.tolerance * 10.0 {
            return Err(RobotError::LookAtUnreachable {
                link: camera_link.to_owned(),
                target: [target.x, target.y, target.z],
                residual_rad: residual,
                iterations,
            });
        }
        Ok(q)
    }

    fn look_at_error(
        &self,
        q: &[f64],
        camera_index: usize,
        target: &Point3<f64>,
        keep_level: bool,
    ) -> Result<Vec<f64>> {
        let camera = self.forward_kinematics(q)?[camera_index];
        Ok(pointing_error(&camera, target, keep_level))
    }

    /// The degrees of freedom between the root and `link`, root first.
    #[must_use]
    pub fn dofs_on_chain(&self, link: usize) -> Vec<usize> {
        let mut dofs = Vec::new();
        let mut current = link;
        while let Some(j) = self.links()[current].parent_joint {
            let joint = &self.joints()[j];
            if let Some(dof) = joint.dof {
                dofs.push(dof);
            }
            current = joint.parent;
        }
        dofs.reverse();
        dofs
    }
}

fn norm(values: &[f64]) -> f64 {
    values.iter().map(|v| v * v).sum::<f64>().sqrt()
}

fn wrap_angle(angle: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let wrapped = (angle + std::f64::consts::PI).rem_euclid(two_pi) - std::f64::consts::PI;
    if wrapped.is_finite() { wrapped } else { 0.0 }
}
