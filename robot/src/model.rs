//! A validated, simulator-independent robot description read from URDF.
//!
//! Reading happens in two passes over the same text: `roxmltree` first, for well-formedness with
//! line and column, for the raw joint type strings, for which elements are present (an absent
//! `<inertial>` is not the same as a zero mass) and for the harmless elements we skip; then
//! `urdf-rs` for the typed values. The tree is then checked (links exist, one root, no cycle,
//! positive mass and inertia) and meshes are resolved and read, so a [`RobotModel`] that exists
//! is always simulable.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::{Isometry3, Matrix3, SymmetricEigen, Translation3, Unit, UnitQuaternion, Vector3};

use crate::error::{LinkRole, LoadWarning, Result, RobotError, WarningKind};
use crate::mesh::{MeshResolver, TriMesh, load_mesh_file};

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
    name: String,
    source_name: String,
    links: Vec<Link>,
    joints: Vec<Joint>,
    root: usize,
    /// Joint indices, every parent's joint before its children's.
    joints_in_tree_order: Vec<usize>,
    /// Joint index of each degree of freedom.
    dof_joints: Vec<usize>,
    warnings: Vec<LoadWarning>,
}

/// What the first (roxmltree) pass learns about one element.
#[derive(Debug, Clone, Default)]
struct ElementFacts {
    line: u32,
    has_inertial: bool,
    inertial_line: u32,
    has_limit: bool,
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

    /// Reads URDF text. `source_name` is used in messages; `urdf_dir` anchors relative mesh paths.
    pub fn from_urdf_str(
        text: &str,
        source_name: &str,
        urdf_dir: Option<&Path>,
        options: &LoadOptions,
    ) -> Result<Self> {
        let source = source_name.to_owned();
        let mut warnings = Vec::new();
        let (link_facts, joint_facts) = first_pass(text, &source, &mut warnings)?;
        let robot = urdf_rs::read_from_string(text).map_err(|e| RobotError::Schema {
            source_name: source.clone(),
            message: e.to_string(),
        })?;
        if robot.links.is_empty() {
            return Err(RobotError::NoLinks {
                source_name: source,
            });
        }
        let materials: HashMap<&str, [f32; 4]> = robot
            .materials
            .iter()
            .filter_map(|m| m.color.as_ref().map(|c| (m.name.as_str(), rgba(&c.rgba.0))))
            .collect();

        // Links.
        let mut link_index: HashMap<String, usize> = HashMap::new();
        let mut mesh_cache: HashMap<PathBuf, Arc<TriMesh>> = HashMap::new();
        let mut links = Vec::with_capacity(robot.links.len());
        for (i, link) in robot.links.iter().enumerate() {
            let facts = link_facts.get(&link.name).cloned().unwrap_or_default();
            if link_index.insert(link.name.clone(), i).is_some() {
                return Err(RobotError::DuplicateName {
                    source_name: source,
                    line: facts.line,
                    kind: "link",
                    name: link.name.clone(),
                });
            }
            let inertial = if facts.has_inertial {
                Some(validate_inertial(
                    &link.inertial,
                    &link.name,
                    facts.inertial_line,
                    &source,
                )?)
            } else {
                None
            };
            let mut load_geometry = |geometry: &urdf_rs::Geometry| {
                convert_geometry(
                    geometry,
                    &link.name,
                    &source,
                    urdf_dir,
                    options,
                    &mut mesh_cache,
                )
            };
            let mut visuals = Vec::with_capacity(link.visual.len());
            for visual in &link.visual {
                let color = visual.material.as_ref().and_then(|m| {
                    m.color
                        .as_ref()
                        .map(|c| rgba(&c.rgba.0))
                        .or_else(|| materials.get(m.name.as_str()).copied())
                });
                visuals.push(Visual {
                    name: visual.name.clone(),
                    origin: isometry(&visual.origin),
                    geometry: load_geometry(&visual.geometry)?,
                    color,
                });
            }
            let mut collisions = Vec::with_capacity(link.collision.len());
            for collision in &link.collision {
                collisions.push(Collision {
                    origin: isometry(&collision.origin),
                    geometry: load_geometry(&collision.geometry)?,
                });
            }
            links.push(Link {
                name: link.name.clone(),
                inertial,
                visuals,
                collisions,
                parent_joint: None,
            });
        }

        // Joints.
        let mut joint_names: HashMap<String, usize> = HashMap::new();
        let mut joints = Vec::with_capacity(robot.joints.len());
        let mut parents_of: BTreeMap<usize, Vec<String>> = BTreeMap::new();
        for (i, joint) in robot.joints.iter().enumerate() {
            let facts = joint_facts.get(&joint.name).cloned().unwrap_or_default();
            if joint_names.insert(joint.name.clone(), i).is_some() {
                return Err(RobotError::DuplicateName {
                    source_name: source,
                    line: facts.line,
                    kind: "joint",
                    name: joint.name.clone(),
                });
            }
            let find = |name: &str, role: LinkRole| {
                link_index
                    .get(name)
                    .copied()
                    .ok_or_else(|| RobotError::MissingLink {
                        source_name: source.clone(),
                        line: facts.line,
                        joint: joint.name.clone(),
                        role,
                        link: name.to_owned(),
                    })
            };
            let parent = find(&joint.parent.link, LinkRole::Parent)?;
            let child = find(&joint.child.link, LinkRole::Child)?;
            let kind = match joint.joint_type {
                urdf_rs::JointType::Revolute => JointKind::Revolute,
                urdf_rs::JointType::Continuous => JointKind::Continuous,
                urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                urdf_rs::JointType::Fixed => JointKind::Fixed,
                ref other => {
                    return Err(RobotError::UnsupportedJointType {
                        source_name: source,
                        line: facts.line,
                        joint: joint.name.clone(),
                        found: format!("{other:?}").to_lowercase(),
                    });
                }
            };
            let axis_raw = Vector3::from(joint.axis.xyz.0);
            let axis = if kind.is_movable() {
                if !(axis_raw.iter().all(|v| v.is_finite()) && axis_raw.norm() > 1e-9) {
                    return Err(RobotError::InvalidAxis {
                        source_name: source,
                        joint: joint.name.clone(),
                        axis: joint.axis.xyz.0,
                    });
                }
                Unit::new_normalize(axis_raw)
            } else {
                Vector3::x_axis()
            };
            let limits = if kind.is_movable() {
                Some(convert_limits(
                    joint,
                    kind,
                    facts.has_limit,
                    &source,
                    options,
                    &mut warnings,
                )?)
            } else {
                None
            };
            parents_of
                .entry(child)
                .or_default()
                .push(joint.name.clone());
            joints.push(Joint {
                name: joint.name.clone(),
                kind,
                parent,
                child,
                origin: isometry(&joint.origin),
                axis,
                limits,
                dof: None,
            });
        }

        // Tree structure: one parent per link, one root, no cycle.
        for (&child, names) in &parents_of {
            if names.len() > 1 {
                return Err(RobotError::MultipleParents {
                    source_name: source,
                    link: links[child].name.clone(),
                    joints: names.clone(),
                });
            }
        }
        for (j, joint) in joints.iter().enumerate() {
            links[joint.child].parent_joint = Some(j);
        }
        let roots: Vec<usize> = (0..links.len())
            .filter(|&l| links[l].parent_joint.is_none())
            .collect();
        if roots.len() > 1 {
            return Err(RobotError::MultipleRoots {
                source_name: source,
                roots: roots.iter().map(|&l| links[l].name.clone()).collect(),
            });
        }
        let Some(&root) = roots.first() else {
            return Err(RobotError::Cycle {
                source_name: source.clone(),
                links: find_cycle(&links, &joints, 0),
            });
        };
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); links.len()];
        for (j, joint) in joints.iter().enumerate() {
            children[joint.parent].push(j);
        }
        let mut joints_in_tree_order = Vec::with_capacity(joints.len());
        let mut reached = vec![false; links.len()];
        let mut queue = std::collections::VecDeque::from([root]);
        reached[root] = true;
        while let Some(link) = queue.pop_front() {
            for &j in &children[link] {
                let child = joints[j].child;
                if !reached[child] {
                    reached[child] = true;
                    joints_in_tree_order.push(j);
                    queue.push_back(child);
                }
            }
        }
        if let Some(stray) = reached.iter().position(|r| !r) {
            return Err(RobotError::Cycle {
                source_name: source,
                links: find_cycle(&links, &joints, stray),
            });
        }
        let mut dof_joints = Vec::new();
        for &j in &joints_in_tree_order {
            if joints[j].kind.is_movable() {
                joints[j].dof = Some(dof_joints.len());
                dof_joints.push(j);
                let child = &links[joints[j].child];
                if child.inertial.is_none() {
                    warnings.push(LoadWarning {
                        source_name: source.clone(),
                        line: link_facts.get(&child.name).map(|f| f.line),
                        kind: WarningKind::MissingInertial {
                            link: child.name.clone(),
                        },
                    });
                }
            }
        }
        for w in &warnings {
            log::warn!("{w}");
        }
        Ok(Self {
            name: robot.name,
            source_name: source,
            links,
            joints,
            root,
            joints_in_tree_order,
            dof_joints,
            warnings,
        })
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

const IGNORED_ELEMENTS: [&str; 6] = [
    "transmission",
    "gazebo",
    "mimic",
    "safety_controller",
    "calibration",
    "dynamics",
];
const KNOWN_JOINT_TYPES: [&str; 6] = [
    "revolute",
    "continuous",
    "prismatic",
    "fixed",
    "floating",
    "planar",
];

type FactsByName = HashMap<String, ElementFacts>;

fn first_pass(
    text: &str,
    source: &str,
    warnings: &mut Vec<LoadWarning>,
) -> Result<(FactsByName, FactsByName)> {
    let doc = roxmltree::Document::parse(text).map_err(|e| {
        let pos = e.pos();
        RobotError::Xml {
            source_name: source.to_owned(),
            line: pos.row,
            column: pos.col,
            message: e.to_string(),
        }
    })?;
    let robot = doc.root_element();
    if robot.tag_name().name() != "robot" {
        return Err(RobotError::Schema {
            source_name: source.to_owned(),
            message: format!(
                "the root element is <{}>, expected <robot>",
                robot.tag_name().name()
            ),
        });
    }
    let line_of = |node: roxmltree::Node| doc.text_pos_at(node.range().start).row;
    let mut ignored = |node: roxmltree::Node, owner: Option<&str>| {
        warnings.push(LoadWarning {
            source_name: source.to_owned(),
            line: Some(line_of(node)),
            kind: WarningKind::IgnoredElement {
                element: node.tag_name().name().to_owned(),
                owner: owner.map(str::to_owned),
            },
        });
    };
    let mut links = HashMap::new();
    let mut joints = HashMap::new();
    for node in robot.children().filter(roxmltree::Node::is_element) {
        match node.tag_name().name() {
            "link" => {
                let name = node.attribute("name").unwrap_or_default();
                let mut facts = ElementFacts {
                    line: line_of(node),
                    ..ElementFacts::default()
                };
                if let Some(inertial) = node.children().find(|c| c.has_tag_name("inertial")) {
                    facts.has_inertial = true;
                    facts.inertial_line = line_of(inertial);
                }
                for child in node.children().filter(roxmltree::Node::is_element) {
                    if IGNORED_ELEMENTS.contains(&child.tag_name().name()) {
                        ignored(child, Some(name));
                    }
                }
                links.entry(name.to_owned()).or_insert(facts);
            }
            "joint" => {
                let name = node.attribute("name").unwrap_or_default();
                let line = line_of(node);
                let found = node.attribute("type").unwrap_or_default();
                if !KNOWN_JOINT_TYPES.contains(&found) {
                    return Err(RobotError::UnknownJointType {
                        source_name: source.to_owned(),
                        line,
                        joint: name.to_owned(),
                        found: found.to_owned(),
                    });
                }
                let facts = ElementFacts {
                    line,
                    has_limit: node.children().any(|c| c.has_tag_name("limit")),
                    ..ElementFacts::default()
                };
                for child in node.children().filter(roxmltree::Node::is_element) {
                    if IGNORED_ELEMENTS.contains(&child.tag_name().name()) {
                        ignored(child, Some(name));
                    }
                }
                joints.entry(name.to_owned()).or_insert(facts);
            }
            "material" => {}
            _ => ignored(node, None),
        }
    }
    Ok((links, joints))
}

fn rgba(values: &[f64; 4]) -> [f32; 4] {
    values.map(|v| v as f32)
}

/// URDF `<origin xyz rpy>` as an isometry (rpy = fixed-axis roll about x, pitch about y, yaw
/// about z, i.e. R = Rz(yaw) · Ry(pitch) · Rx(roll)).
fn isometry(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = pose.xyz.0;
    let [roll, pitch, yaw] = pose.rpy.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    )
}

fn validate_inertial(
    inertial: &urdf_rs::Inertial,
    link: &str,
    line: u32,
    source: &str,
) -> Result<Inertial> {
    let mass = inertial.mass.value;
    if !(mass.is_finite() && mass > 0.0) {
        return Err(RobotError::NonPositiveMass {
            source_name: source.to_owned(),
            line,
            link: link.to_owned(),
            mass,
        });
    }
    let i = &inertial.inertia;
    let local = Matrix3::new(
        i.ixx, i.ixy, i.ixz, //
        i.ixy, i.iyy, i.iyz, //
        i.ixz, i.iyz, i.izz,
    );
    let invalid = |reason: String| RobotError::InvalidInertia {
        source_name: source.to_owned(),
        line,
        link: link.to_owned(),
        reason,
    };
    if local.iter().any(|v| !v.is_finite()) {
        return Err(invalid("an entry is not finite".to_owned()));
    }
    let principal = SymmetricEigen::new(local).eigenvalues;
    let mut moments = [principal[0], principal[1], principal[2]];
    moments.sort_by(f64::total_cmp);
    if moments[0] <= 0.0 {
        return Err(invalid(format!(
            "principal moments ({:.3e}, {:.3e}, {:.3e}) kg·m² must all be positive (ixx={}, iyy={}, izz={})",
            moments[0], moments[1], moments[2], i.ixx, i.iyy, i.izz
        )));
    }
    // A rigid body's largest principal moment cannot exceed the sum of the other two.
    if moments[2] > (moments[0] + moments[1]) * (1.0 + 1e-6) {
        return Err(invalid(format!(
            "principal moments ({:.3e}, {:.3e}, {:.3e}) kg·m² violate the triangle inequality (largest > sum of the others)",
            moments[0], moments[1], moments[2]
        )));
    }
    let frame = isometry(&inertial.origin);
    let rotation = frame.rotation.to_rotation_matrix();
    Ok(Inertial {
        center_of_mass: frame.translation.vector,
        mass,
        inertia: rotation.matrix() * local * rotation.matrix().transpose(),
    })
}

fn convert_limits(
    joint: &urdf_rs::Joint,
    kind: JointKind,
    has_limit: bool,
    source: &str,
    options: &LoadOptions,
    warnings: &mut Vec<LoadWarning>,
) -> Result<JointLimits> {
    let invalid = |reason: String| RobotError::InvalidLimits {
        source_name: source.to_owned(),
        joint: joint.name.clone(),
        reason,
    };
    let limit = &joint.limit;
    let (lower, upper) = match kind {
        JointKind::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
        _ => {
            if !has_limit {
                return Err(invalid(format!(
                    "a {} joint needs <limit lower=... upper=... velocity=... effort=...>",
                    kind.as_str()
                )));
            }
            if !(limit.lower.is_finite() && limit.upper.is_finite()) || limit.lower > limit.upper {
                return Err(invalid(format!(
                    "lower {} must be finite and not above upper {}",
                    limit.lower, limit.upper
                )));
            }
            (limit.lower, limit.upper)
        }
    };
    if limit.velocity < 0.0 || limit.velocity.is_nan() {
        return Err(invalid(format!(
            "velocity {} must not be negative",
            limit.velocity
        )));
    }
    let velocity = if limit.velocity > 0.0 && limit.velocity.is_finite() {
        limit.velocity
    } else {
        warnings.push(LoadWarning {
            source_name: source.to_owned(),
            line: None,
            kind: WarningKind::DefaultVelocityLimit {
                joint: joint.name.clone(),
                value: options.default_velocity,
            },
        });
        options.default_velocity
    };
    if limit.acceleration <= 0.0 || limit.acceleration.is_nan() {
        return Err(invalid(format!(
            "acceleration {} must be positive",
            limit.acceleration
        )));
    }
    let acceleration = if limit.acceleration.is_finite() {
        limit.acceleration
    } else {
        let value = velocity * options.default_acceleration_per_velocity;
        warnings.push(LoadWarning {
            source_name: source.to_owned(),
            line: None,
            kind: WarningKind::DefaultAccelerationLimit {
                joint: joint.name.clone(),
                value,
            },
        });
        value
    };
    if limit.effort < 0.0 || limit.effort.is_nan() {
        return Err(invalid(format!(
            "effort {} must not be negative",
            limit.effort
        )));
    }
    // Zero effort is what many vendor files write when they do not know: read it as unlimited.
    let effort = if limit.effort > 0.0 {
        limit.effort
    } else {
        f64::INFINITY
    };
    Ok(JointLimits {
        lower,
        upper,
        velocity,
        acceleration,
        effort,
    })
}

fn convert_geometry(
    geometry: &urdf_rs::Geometry,
    link: &str,
    source: &str,
    urdf_dir: Option<&Path>,
    options: &LoadOptions,
    cache: &mut HashMap<PathBuf, Arc<TriMesh>>,
) -> Result<Geometry> {
    Ok(match geometry {
        urdf_rs::Geometry::Box { size } => Geometry::Box { size: size.0 },
        urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder {
            radius: *radius,
            length: *length,
        },
        urdf_rs::Geometry::Capsule { radius, length } => Geometry::Capsule {
            radius: *radius,
            length: *length,
        },
        urdf_rs::Geometry::Sphere { radius } => Geometry::Sphere { radius: *radius },
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let path = options
                .mesh_resolver
                .resolve(filename, urdf_dir)
                .map_err(|tried| RobotError::MeshNotFound {
                    source_name: source.to_owned(),
                    link: link.to_owned(),
                    filename: filename.clone(),
                    tried,
                })?;
            let raw = match cache.get(&path) {
                Some(mesh) => Arc::clone(mesh),
                None => {
                    let mesh = Arc::new(load_mesh_file(&path).map_err(|message| {
                        RobotError::MeshLoad {
                            source_name: source.to_owned(),
                            link: link.to_owned(),
                            path: path.clone(),
                            message,
                        }
                    })?);
                    cache.insert(path.clone(), Arc::clone(&mesh));
                    mesh
                }
            };
            let mesh = match scale {
                Some(s) if s.0 != [1.0, 1.0, 1.0] => Arc::new(raw.scaled(s.0)),
                _ => raw,
            };
            Geometry::Mesh { path, mesh }
        }
    })
}

/// Follows parent joints from `start` until a link repeats; returns the loop.
fn find_cycle(links: &[Link], joints: &[Joint], start: usize) -> Vec<String> {
    let mut order = Vec::new();
    let mut seen = vec![usize::MAX; links.len()];
    let mut current = start;
    loop {
        if seen[current] != usize::MAX {
            return order[seen[current]..]
                .iter()
                .map(|&l: &usize| links[l].name.clone())
                .collect();
        }
        seen[current] = order.len();
        order.push(current);
        match links[current].parent_joint {
            Some(j) => current = joints[j].parent,
            // No parent at all: not a cycle from here; report the chain we walked.
            None => return order.iter().map(|&l| links[l].name.clone()).collect(),
        }
    }
}
