//! Reading URDF into a [`RobotModel`].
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
use crate::mesh::{TriMesh, load_mesh_file};
use crate::model::{
    Collision, Geometry, Inertial, Joint, JointKind, JointLimits, Link, LoadOptions, RobotModel,
    Visual,
};

/// What the first (roxmltree) pass learns about one element.
#[derive(Debug, Clone, Default)]
struct ElementFacts {
    line: u32,
    has_inertial: bool,
    inertial_line: u32,
    has_limit: bool,
}

impl RobotModel {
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
