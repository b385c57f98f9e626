//! A validated, simulator-independent robot description: links, joints, limits, inertials and
//! geometry, with forward kinematics. [`RobotModel`]s are made by the URDF reader
//! (`crate::urdf`), so one that exists is always simulable.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::error::{LoadWarning, Result, RobotError};
use crate::mesh::{MeshResolver, TriMesh};

/// The MyCobot 320 URDF shipped with hri-bench (see its header for where each number comes from).
pub const MYCOBOT_320_URDF: &str = include_str!("../../urdf/mycobot_320.urdf");

/// Name of the camera mount frame in the embedded MyCobot 320 model.
pub const MYCOBOT_CAMERA_LINK: &str = "camera_link";

/// Name of the flange link in the embedded MyCobot 320 model.
pub const MYCOBOT_FLANGE_LINK: &str = "link6";

/// How to read a URDF.
#[derive(Debug, Clone)]
pub struct LoadOptions {
    /// Where `package://` and relative mesh paths are searched (default: none besides the
    /// URDF's own folder).
    pub mesh_resolver: MeshResolver,
    /// Velocity limit for a movable joint that gives none, rad/s or m/s (default: `1.0`).
    pub default_velocity: f64,
    /// Acceleration limit, as a multiple of the velocity limit per second, for a movable joint
    /// that gives none (default: `2.0`, i.e. full speed in half a second).
    pub default_acceleration_per_velocity: f64,
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self {
            mesh_resolver: MeshResolver::default(),
            default_velocity: 1.0,
            default_acceleration_per_velocity: 2.0,
        }
    }
}

/// The kind of a joint that hri-robot simulates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis between limits.
    Revolute,
    /// Rotation about the axis without limits.
    Continuous,
    /// Translation along the axis between limits.
    Prismatic,
    /// Rigid attachment.
    Fixed,
}

impl JointKind {
    /// The URDF spelling.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
            JointKind::Fixed => "fixed",
        }
    }

    /// Whether the joint has a degree of freedom.
    #[must_use]
    pub fn is_movable(self) -> bool {
        self != JointKind::Fixed
    }
}

/// Limits of a movable joint (radians or metres, per second, per second squared, N·m or N).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lowest position (`-inf` for continuous joints).
    pub lower: f64,
    /// Highest position (`+inf` for continuous joints).
    pub upper: f64,
    /// Largest speed.
    pub velocity: f64,
    /// Largest acceleration.
    pub acceleration: f64,
    /// Largest effort; `f64::INFINITY` when the URDF gives none or zero.
    pub effort: f64,
}

impl JointLimits {
    /// `value` clamped into `[lower, upper]`.
    #[must_use]
    pub fn clamp(&self, value: f64) -> f64 {
        value.clamp(self.lower, self.upper)
    }
}

/// A joint of the model.
#[derive(Debug, Clone)]
pub struct Joint {
    /// The joint's name.
    pub name: String,
    /// Its kind.
    pub kind: JointKind,
    /// Index of the parent link in [`RobotModel::links`].
    pub parent: usize,
    /// Index of the child link.
    pub child: usize,
    /// Child link frame in the parent link frame at zero position.
    pub origin: Isometry3<f64>,
    /// Axis in the joint (child) frame, unit length.
    pub axis: Unit<Vector3<f64>>,
    /// Limits; `None` for fixed joints.
    pub limits: Option<JointLimits>,
    /// Index of this joint's coordinate in joint-space vectors; `None` for fixed joints.
    pub dof: Option<usize>,
}

impl Joint {
    /// The child frame in the parent frame at joint position `q`.
    #[must_use]
    pub fn transform(&self, q: f64) -> Isometry3<f64> {
        match self.kind {
            JointKind::Fixed => self.origin,
            JointKind::Revolute | JointKind::Continuous => {
                self.origin * UnitQuaternion::from_axis_angle(&self.axis, q)
            }
            JointKind::Prismatic => self.origin * Translation3::from(self.axis.into_inner() * q),
        }
    }
}

/// Mass properties of a link, in the link frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertial {
    /// Centre of mass in the link frame.
    pub center_of_mass: Vector3<f64>,
    /// Mass in kg.
    pub mass: f64,
    /// Inertia tensor about the centre of mass, axes of the link frame, kg·m².
    pub inertia: Matrix3<f64>,
}

/// A geometric primitive or mesh, in the URDF's conventions (cylinders and capsules along z).
#[derive(Debug, Clone)]
pub enum Geometry {
    /// Box with full side lengths.
    Box {
        /// Full extents along x, y, z.
        size: [f64; 3],
    },
    /// Cylinder along z, centred on the origin.
    Cylinder {
        /// Radius.
        radius: f64,
        /// Full length.
        length: f64,
    },
    /// Capsule along z (the cylindrical part's length), centred on the origin.
    Capsule {
        /// Radius.
        radius: f64,
        /// Length of the cylindrical part.
        length: f64,
    },
    /// Sphere.
    Sphere {
        /// Radius.
        radius: f64,
    },
    /// Triangle mesh read from a file, already scaled.
    Mesh {
        /// The file it was read from.
        path: PathBuf,
        /// The triangles.
        mesh: Arc<TriMesh>,
    },
}

/// A shape drawn for a link.
#[derive(Debug, Clone)]
pub struct Visual {
    /// Optional name from the URDF.
    pub name: Option<String>,
    /// Shape frame in the link frame.
    pub origin: Isometry3<f64>,
    /// The shape.
    pub geometry: Geometry,
    /// Linear RGBA colour from the visual's (or the robot's named) material, if any.
    pub color: Option<[f32; 4]>,
}

/// A shape used for contacts.
#[derive(Debug, Clone)]
pub struct Collision {
    /// Shape frame in the link frame.
    pub origin: Isometry3<f64>,
    /// The shape.
    pub geometry: Geometry,
}

/// A link of the model.
#[derive(Debug, Clone)]
pub struct Link {
    /// The link's name.
    pub name: String,
    /// Mass properties, when the URDF gives them.
    pub inertial: Option<Inertial>,
    /// Shapes to draw.
    pub visuals: Vec<Visual>,
    /// Shapes for contact.
    pub collisions: Vec<Collision>,
    /// Index of the joint whose child this link is; `None` for the root.
    pub parent_joint: Option<usize>,
}

/// A validated robot: links, joints, the tree between them, and the meshes it references.
#[derive(Debug, Clone)]
pub struct RobotModel {
    pub(crate) name: String,
    pub(crate) source_name: String,
    pub(crate) links: Vec<Link>,
    pub(crate) joints: Vec<Joint>,
    pub(crate) root: usize,
    /// Joint indices, every parent's joint before its children's.
    pub(crate) joints_in_tree_order: Vec<usize>,
    /// Joint index of each degree of freedom.
    pub(crate) dof_joints: Vec<usize>,
    pub(crate) warnings: Vec<LoadWarning>,
}

impl RobotModel {
    /// The embedded MyCobot 320.
    pub fn mycobot_320() -> Result<Self> {
        Self::from_urdf_str(
            MYCOBOT_320_URDF,
            "<embedded mycobot_320.urdf>",
            None,
            &LoadOptions::default(),
        )
    }

    /// Reads a URDF file; meshes are looked up next to it first, then in the search roots.
    pub fn from_file(path: &Path, options: &LoadOptions) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| RobotError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let dir = path.parent().map(Path::to_path_buf);
        Self::from_urdf_str(&text, &path.display().to_string(), dir.as_deref(), options)
    }

    /// The robot's name attribute.
    #[must_use]
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Where the model was read from.
    #[must_use]
    pub fn source_name(&self) -> &str {
        &self.source_name
    }

    /// All links, in file order.
    #[must_use]
    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// All joints, in file order.
    #[must_use]
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// Index of the root link.
    #[must_use]
    pub fn root_link(&self) -> usize {
        self.root
    }

    /// Joint indices ordered so that every joint comes after the joint of its parent link.
    #[must_use]
    pub fn joints_in_tree_order(&self) -> &[usize] {
        &self.joints_in_tree_order
    }

    /// Number of degrees of freedom (movable joints).
    #[must_use]
    pub fn dof(&self) -> usize {
        self.dof_joints.len()
    }

    /// The movable joints, in the order of joint-space vectors.
    pub fn dof_joints(&self) -> impl ExactSizeIterator<Item = &Joint> {
        self.dof_joints.iter().map(|&j| &self.joints[j])
    }

    /// The limits of every degree of freedom, in joint-space order.
    #[must_use]
    pub fn dof_limits(&self) -> Vec<JointLimits> {
        self.dof_joints().filter_map(|j| j.limits).collect()
    }

    /// Warnings collected while loading.
    #[must_use]
    pub fn warnings(&self) -> &[LoadWarning] {
        &self.warnings
    }

    /// Index of the link called `name`.
    pub fn link_index(&self, name: &str) -> Result<usize> {
        self.links
            .iter()
            .position(|l| l.name == name)
            .ok_or_else(|| RobotError::UnknownName {
                kind: "link",
                name: name.to_owned(),
                robot: self.name.clone(),
            })
    }

    /// Index of the joint called `name`.
    pub fn joint_index(&self, name: &str) -> Result<usize> {
        self.joints
            .iter()
            .position(|j| j.name == name)
            .ok_or_else(|| RobotError::UnknownName {
                kind: "joint",
                name: name.to_owned(),
                robot: self.name.clone(),
            })
    }

    /// Checks that `q` has one finite entry per degree of freedom.
    pub fn check_dof(&self, q: &[f64]) -> Result<()> {
        if q.len() != self.dof() {
            return Err(RobotError::WrongDof {
                expected: self.dof(),
                found: q.len(),
            });
        }
        if let Some(i) = q.iter().position(|v| !v.is_finite()) {
            return Err(RobotError::InvalidArgument {
                what: "joint vector",
                reason: format!(
                    "entry {i} ({}) is not finite",
                    self.joints[self.dof_joints[i]].name
                ),
            });
        }
        Ok(())
    }

    /// The pose of every link in the root link's frame at joint position `q`, indexed like
    /// [`Self::links`]. Computed from the URDF chain alone, independently of any simulator.
    pub fn forward_kinematics(&self, q: &[f64]) -> Result<Vec<Isometry3<f64>>> {
        self.check_dof(q)?;
        let mut poses = vec![Isometry3::identity(); self.links.len()];
        for &j in &self.joints_in_tree_order {
            let joint = &self.joints[j];
            let position = joint.dof.map_or(0.0, |d| q[d]);
            poses[joint.child] = poses[joint.parent] * joint.transform(position);
        }
        Ok(poses)
    }

    /// The pose of one link in the root frame at `q`.
    pub fn link_pose(&self, q: &[f64], link: &str) -> Result<Isometry3<f64>> {
        let index = self.link_index(link)?;
        Ok(self.forward_kinematics(q)?[index])
    }

    /// `q` with every entry clamped into its joint's limits, and the names of the joints that
    /// had to be clamped.
    pub fn clamp_to_limits(&self, q: &[f64]) -> Result<(Vec<f64>, Vec<ClampedJoint>)> {
        self.check_dof(q)?;
        let mut clamped = Vec::new();
        let out = self
            .dof_joints()
            .zip(q)
            .map(|(joint, &value)| {
                let limits = joint.limits.unwrap_or(JointLimits {
                    lower: f64::NEG_INFINITY,
                    upper: f64::INFINITY,
                    velocity: 1.0,
                    acceleration: 1.0,
                    effort: f64::INFINITY,
                });
                let inside = limits.clamp(value);
                if inside != value {
                    clamped.push(ClampedJoint {
                        joint: joint.name.clone(),
                        requested: value,
                        used: inside,
                    });
                }
                inside
            })
            .collect();
        Ok((out, clamped))
    }
}

/// A joint target that was moved inside its limits.
#[derive(Debug, Clone, PartialEq)]
pub struct ClampedJoint {
    /// The joint.
    pub joint: String,
    /// The value asked for.
    pub requested: f64,
    /// The value used.
    pub used: f64,
}

impl std::fmt::Display for ClampedJoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "target {:.4} for joint '{}' is outside its limits; clamped to {:.4}",
            self.requested, self.joint, self.used
        )
    }
}
