//! The error and warning types of the `hri-robot` crate.

use std::fmt;
use std::path::PathBuf;

/// Everything that can go wrong while loading a URDF or driving the arm.
///
/// Each variant names the file (`source` is the path, or `<embedded>` / `<string>`), the element
/// (link or joint) and, where the XML gives one, the line, so a user can find the fault.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    /// The URDF file could not be read at all.
    #[error("{path}: cannot read the URDF file: {source}")]
    Read {
        /// The path that was opened.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The text is not well-formed XML.
    #[error("{source_name}:{line}:{column}: invalid XML: {message}")]
    Xml {
        /// File name (or `<string>`).
        source_name: String,
        /// 1-based line.
        line: u32,
        /// 1-based column.
        column: u32,
        /// What the XML parser expected.
        message: String,
    },
    /// Well-formed XML that is not a URDF document urdf-rs can read (wrong root element,
    /// a number that does not parse, a required attribute missing).
    #[error("{source_name}: not a valid URDF document: {message}")]
    Schema {
        /// File name (or `<string>`).
        source_name: String,
        /// urdf-rs's description of the fault.
        message: String,
    },
    /// A `<joint type="...">` that URDF does not define.
    #[error(
        "{source_name}:{line}: joint '{joint}' has unknown type '{found}' (expected one of revolute, continuous, prismatic, fixed, floating, planar)"
    )]
    UnknownJointType {
        /// File name.
        source_name: String,
        /// 1-based line of the `<joint>` element.
        line: u32,
        /// The joint's name.
        joint: String,
        /// The type string found.
        found: String,
    },
    /// A URDF joint type that exists but that a fixed-base arm multibody cannot represent.
    #[error(
        "{source_name}:{line}: joint '{joint}' has type '{found}', which hri-robot does not simulate (supported: revolute, continuous, prismatic, fixed)"
    )]
    UnsupportedJointType {
        /// File name.
        source_name: String,
        /// 1-based line of the `<joint>` element.
        line: u32,
        /// The joint's name.
        joint: String,
        /// The type string found.
        found: String,
    },
    /// A joint refers to a link that the file does not define.
    #[error(
        "{source_name}:{line}: joint '{joint}' names {role} link '{link}', which does not exist"
    )]
    MissingLink {
        /// File name.
        source_name: String,
        /// 1-based line of the `<joint>` element.
        line: u32,
        /// The joint's name.
        joint: String,
        /// `parent` or `child`.
        role: LinkRole,
        /// The missing link name.
        link: String,
    },
    /// Two links or two joints share a name.
    #[error("{source_name}:{line}: duplicate {kind} name '{name}'")]
    DuplicateName {
        /// File name.
        source_name: String,
        /// 1-based line of the second definition.
        line: u32,
        /// `link` or `joint`.
        kind: &'static str,
        /// The repeated name.
        name: String,
    },
    /// A link is the child of more than one joint.
    #[error(
        "{source_name}: link '{link}' is the child of several joints ({joints:?}); a URDF must be a tree"
    )]
    MultipleParents {
        /// File name.
        source_name: String,
        /// The link.
        link: String,
        /// The joints that claim it as child.
        joints: Vec<String>,
    },
    /// More than one link has no parent joint.
    #[error("{source_name}: the URDF has {} root links ({roots:?}); expected exactly one", roots.len())]
    MultipleRoots {
        /// File name.
        source_name: String,
        /// The links that are nobody's child.
        roots: Vec<String>,
    },
    /// The joints form a loop (every link has a parent, or a chain returns to itself).
    #[error(
        "{source_name}: the joints form a cycle through links {links:?}; a URDF must be a tree"
    )]
    Cycle {
        /// File name.
        source_name: String,
        /// Links on the cycle, in order.
        links: Vec<String>,
    },
    /// The file defines no link.
    #[error("{source_name}: the URDF defines no link")]
    NoLinks {
        /// File name.
        source_name: String,
    },
    /// An `<inertial>` with a mass that is zero, negative or not finite.
    #[error(
        "{source_name}:{line}: link '{link}' has mass {mass}; expected a positive, finite mass in kg"
    )]
    NonPositiveMass {
        /// File name.
        source_name: String,
        /// 1-based line of the `<inertial>` element.
        line: u32,
        /// The link.
        link: String,
        /// The mass found.
        mass: f64,
    },
    /// An inertia tensor that is not positive definite (or violates the triangle inequality).
    #[error("{source_name}:{line}: link '{link}' has an invalid inertia tensor: {reason}")]
    InvalidInertia {
        /// File name.
        source_name: String,
        /// 1-based line of the `<inertial>` element.
        line: u32,
        /// The link.
        link: String,
        /// Why the tensor was rejected.
        reason: String,
    },
    /// A joint whose `<axis>` is zero or not finite.
    #[error("{source_name}: joint '{joint}' has axis {axis:?}; expected a non-zero finite vector")]
    InvalidAxis {
        /// File name.
        source_name: String,
        /// The joint.
        joint: String,
        /// The axis found.
        axis: [f64; 3],
    },
    /// A joint whose limits are inconsistent (lower above upper, negative velocity, ...).
    #[error("{source_name}: joint '{joint}' has invalid limits: {reason}")]
    InvalidLimits {
        /// File name.
        source_name: String,
        /// The joint.
        joint: String,
        /// What is wrong.
        reason: String,
    },
    /// A mesh file referenced by a link was not found under any search root.
    #[error(
        "{source_name}: link '{link}' references mesh '{filename}', which was not found; tried: {}",
        display_paths(tried)
    )]
    MeshNotFound {
        /// File name of the URDF.
        source_name: String,
        /// The link that references the mesh.
        link: String,
        /// The filename as written in the URDF.
        filename: String,
        /// Every path that was tried, in order.
        tried: Vec<PathBuf>,
    },
    /// A mesh file exists but could not be parsed, or has a format we do not read.
    #[error("{source_name}: link '{link}': cannot load mesh {path}: {message}")]
    MeshLoad {
        /// File name of the URDF.
        source_name: String,
        /// The link that references the mesh.
        link: String,
        /// The resolved mesh path.
        path: PathBuf,
        /// What went wrong (parser message, unsupported extension, empty mesh).
        message: String,
    },
    /// A link or joint name asked for by the caller does not exist in the model.
    #[error("no {kind} named '{name}' in robot '{robot}'")]
    UnknownName {
        /// `link` or `joint`.
        kind: &'static str,
        /// The name asked for.
        name: String,
        /// The robot's name.
        robot: String,
    },
    /// A joint-space vector has the wrong number of entries.
    #[error("expected {expected} joint values (one per movable joint), got {found}")]
    WrongDof {
        /// Movable joints in the model.
        expected: usize,
        /// Entries given.
        found: usize,
    },
    /// A value given by the caller is out of its domain (NaN target, zero rate, ...).
    #[error("invalid {what}: {reason}")]
    InvalidArgument {
        /// The argument.
        what: &'static str,
        /// Why.
        reason: String,
    },
    /// The look-at solver could not point the camera at the target.
    #[error(
        "cannot point '{link}' at ({:.3}, {:.3}, {:.3}) m: residual angle {residual_rad:.4} rad after {iterations} iterations (out of reach or blocked by joint limits)",
        target[0], target[1], target[2]
    )]
    LookAtUnreachable {
        /// The camera link.
        link: String,
        /// The world point.
        target: [f64; 3],
        /// Remaining angle between the optical axis and the target direction.
        residual_rad: f64,
        /// Iterations spent.
        iterations: usize,
    },
    /// rapier refused to build the multibody (should not happen for a validated tree).
    #[error("rapier rejected joint '{joint}' while building the multibody")]
    Multibody {
        /// The joint being inserted.
        joint: String,
    },
}

fn display_paths(paths: &[PathBuf]) -> String {
    if paths.is_empty() {
        return "(no search root configured)".to_owned();
    }
    paths
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Which end of a joint a link is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkRole {
    /// The joint's `<parent link=...>`.
    Parent,
    /// The joint's `<child link=...>`.
    Child,
}

impl fmt::Display for LinkRole {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            LinkRole::Parent => "parent",
            LinkRole::Child => "child",
        })
    }
}

/// Result alias of this crate.
pub type Result<T, E = RobotError> = std::result::Result<T, E>;

/// Something in a URDF that was accepted but not fully honoured. Loading goes on; the caller
/// decides whether to print it (the CLI does).
#[derive(Debug, Clone, PartialEq)]
pub struct LoadWarning {
    /// File name.
    pub source_name: String,
    /// 1-based line of the element, when known.
    pub line: Option<u32>,
    /// What was found.
    pub kind: WarningKind,
}

/// The kinds of [`LoadWarning`].
#[derive(Debug, Clone, PartialEq)]
pub enum WarningKind {
    /// An element hri-robot reads past: `<transmission>`, `<gazebo>`, `<mimic>`,
    /// `<safety_controller>`, `<calibration>`, `<dynamics>`.
    IgnoredElement {
        /// The element's tag name.
        element: String,
        /// The link or joint it belongs to, when inside one.
        owner: Option<String>,
    },
    /// A movable link without `<inertial>`: its mass comes from its collision shapes at the
    /// default density instead.
    MissingInertial {
        /// The link.
        link: String,
    },
    /// A movable joint without a velocity limit (or `velocity="0"`): a default was used.
    DefaultVelocityLimit {
        /// The joint.
        joint: String,
        /// The value used, rad/s or m/s.
        value: f64,
    },
    /// A movable joint without an acceleration limit: a default was used.
    DefaultAccelerationLimit {
        /// The joint.
        joint: String,
        /// The value used, rad/s² or m/s².
        value: f64,
    },
}

impl fmt::Display for LoadWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "{}:{line}: ", self.source_name)?,
            None => write!(f, "{}: ", self.source_name)?,
        }
        match &self.kind {
            WarningKind::IgnoredElement { element, owner } => {
                write!(f, "ignoring <{element}>")?;
                if let Some(owner) = owner {
                    write!(f, " in '{owner}'")?;
                }
                f.write_str(" (not simulated by hri-robot)")
            }
            WarningKind::MissingInertial { link } => write!(
                f,
                "link '{link}' has no <inertial>; its mass comes from its collision shapes at the default density"
            ),
            WarningKind::DefaultVelocityLimit { joint, value } => {
                write!(f, "joint '{joint}' has no velocity limit; using {value}")
            }
            WarningKind::DefaultAccelerationLimit { joint, value } => {
                write!(
                    f,
                    "joint '{joint}' has no acceleration limit; using {value}"
                )
            }
        }
    }
}
