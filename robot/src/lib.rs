//! # hri-robot
//!
//! The simulated arm of hri-bench: any URDF read into a validated [`RobotModel`], built into
//! rapier3d as a reduced-coordinate multibody ([`Arm`]), driven by position motors that follow
//! synchronised trapezoidal trajectories ([`JointTrajectory`]), with forward kinematics and a
//! camera look-at solver computed from the URDF chain alone, independently of the simulator.
//!
//! ## Quick start
//! ```
//! use std::sync::Arc;
//! use hri_robot::{ArmSim, ArmSimConfig, RobotModel};
//!
//! let model = Arc::new(RobotModel::mycobot_320()?);
//! let mut sim = ArmSim::new(model.clone(), ArmSimConfig::default())?;
//! sim.command(&[0.5, -0.3, 0.4, 0.0, 0.2, 0.0])?;
//! while sim.is_moving() {
//!     sim.step();
//! }
//! sim.step_n(60); // settle
//! assert!(sim.tracking_error() < 1e-3);
//! # Ok::<(), hri_robot::RobotError>(())
//! ```
//!
//! ## Conventions
//! - World and base frames are z-up (ROS REP 103); gravity is −z.
//! - Joint-space vectors hold one entry per movable joint, in tree order (for the MyCobot:
//!   joint1 … joint6).
//! - Collision meshes become convex hulls (one per mesh: cheap and stable for an arm next to
//!   people; a convex decomposition would cost far more per step for no use here). Visual
//!   meshes are kept as triangles in [`Visual`] for the renderer.
//! - Fixed joints are lumped into the parent body; see [`Arm`].
//!
//! ## Limitations
//! `floating` and `planar` joints are refused with [`RobotError::UnsupportedJointType`];
//! `<transmission>`, `<gazebo>`, `<mimic>`, `<calibration>`, `<dynamics>` and
//! `<safety_controller>` are read past with a [`LoadWarning`].

mod arm;
mod arm_sim;
mod error;
mod kinematics;
mod mesh;
mod model;
mod trajectory;
mod urdf;

pub use arm::{Arm, ArmConfig, CommandOutcome, ROBOT_COLLISION_GROUP, from_pose, to_pose};
pub use arm_sim::{ArmSim, ArmSimConfig, SETTLE_STEPS};
pub use error::{LinkRole, LoadWarning, Result, RobotError, WarningKind};
pub use kinematics::{LookAtOptions, optical_axis_angle};
pub use mesh::{MeshResolver, TriMesh, load_mesh_file};
pub use model::{
    ClampedJoint, Collision, Geometry, Inertial, Joint, JointKind, JointLimits, Link, LoadOptions,
    MYCOBOT_320_URDF, MYCOBOT_CAMERA_LINK, MYCOBOT_FLANGE_LINK, RobotModel, Visual,
};
pub use trajectory::{JointTrajectory, TrajectorySample};

/// Re-exported so that users of [`Arm`] and [`ArmSim::world_mut`] name the same rapier.
pub use rapier3d;
