//! The static part of the world (room, props) and the arm as drawn, plus the camera taken from
//! the arm's `camera_link` by forward kinematics.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use hri_robot::{Geometry, RobotModel};

use crate::camera::{Camera, Intrinsics};
use crate::error::Result;
use crate::render::SceneMesh;
use crate::shapes::MeshBuilder;

/// A box-shaped prop (table, shelf, pillar).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Prop {
    /// Centre of the box in the world, m.
    pub center: [f64; 3],
    /// Rotation about the vertical axis, rad.
    #[serde(default)]
    pub yaw: f64,
    /// Full extents, m.
    pub size: [f64; 3],
    /// Linear RGB.
    pub color: [f32; 3],
}

/// A rectangular room: floor, four walls, props. The arm's base is at the world origin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Room {
    /// Extent along x, m; the room spans `[x_min, x_min + length]`.
    pub length: f64,
    /// Start of the room along x, m (behind the robot).
    pub x_min: f64,
    /// Extent along y, m, centred on y = 0.
    pub width: f64,
    /// Wall height, m.
    pub height: f64,
    /// Floor height, m (the arm stands on a table above it).
    pub floor_z: f64,
    /// Floor linear RGB.
    pub floor_color: [f32; 3],
    /// Wall linear RGB.
    pub wall_color: [f32; 3],
    /// Props.
    pub props: Vec<Prop>,
}

impl Default for Room {
    /// A 12 × 8 m hall, 3 m high, the arm on a 0.75 m table near the back wall.
    fn default() -> Self {
        Self {
            length: 12.0,
            x_min: -1.5,
            width: 8.0,
            height: 3.0,
            floor_z: -0.75,
            floor_color: [0.32, 0.3, 0.27],
            wall_color: [0.62, 0.6, 0.55],
            props: vec![Prop {
                center: [0.1, 0.0, -0.375],
                yaw: 0.0,
                size: [0.6, 1.0, 0.75],
                color: [0.35, 0.22, 0.12],
            }],
        }
    }
}

impl Room {
    /// Floor, walls and props as one mesh (instance id 0: background).
    #[must_use]
    pub fn mesh(&self) -> SceneMesh {
        let mut builder = MeshBuilder::new(0);
        let thickness = 0.05;
        let x_mid = self.x_min + self.length / 2.0;
        let z_mid = self.floor_z + self.height / 2.0;
        let at = |x: f64, y: f64, z: f64| Isometry3::translation(x, y, z);
        builder.add_box(
            &at(x_mid, 0.0, self.floor_z - thickness / 2.0),
            [self.length, self.width, thickness],
            self.floor_color,
        );
        for x in [self.x_min, self.x_min + self.length] {
            builder.add_box(
                &at(x, 0.0, z_mid),
                [thickness, self.width, self.height],
                self.wall_color,
            );
        }
        for y in [-self.width / 2.0, self.width / 2.0] {
            builder.add_box(
                &at(x_mid, y, z_mid),
                [self.length, thickness, self.height],
                self.wall_color,
            );
        }
        for prop in &self.props {
            let pose = Isometry3::from_parts(
                Translation3::new(prop.center[0], prop.center[1], prop.center[2]),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), prop.yaw),
            );
            builder.add_box(&pose, prop.size, prop.color);
        }
        builder.finish()
    }
}

/// The arm's visual shapes at the given link poses (world frame, indexed like the model's
/// links), as one mesh with instance id 0.
#[must_use]
pub fn arm_mesh(model: &RobotModel, link_poses_in_world: &[Isometry3<f64>]) -> SceneMesh {
    let mut builder = MeshBuilder::new(0);
    for (link, pose) in model.links().iter().zip(link_poses_in_world) {
        for visual in &link.visuals {
            let at = pose * visual.origin;
            let color = visual.color.map_or([0.8, 0.8, 0.8], |c| [c[0], c[1], c[2]]);
            match &visual.geometry {
                Geometry::Box { size } => builder.add_box(&at, *size, color),
                Geometry::Cylinder { radius, length } => {
                    builder.add_cylinder(&at, *radius, *length, color)
                }
                Geometry::Sphere { radius } => builder.add_capsule(&at, *radius, 0.0, color),
                Geometry::Capsule { radius, length } => {
                    builder.add_capsule(&at, *radius, *length, color)
                }
                Geometry::Mesh { mesh, .. } => {
                    builder.add_triangles(&at, &mesh.vertices, &mesh.triangles, color)
                }
            }
        }
    }
    builder.finish()
}

/// World poses of every link of `model` at `q`, for an arm whose base sits at `base_pose`.
pub fn link_poses_in_world(
    model: &RobotModel,
    base_pose: &Isometry3<f64>,
    q: &[f64],
) -> Result<Vec<Isometry3<f64>>> {
    Ok(model
        .forward_kinematics(q)?
        .into_iter()
        .map(|pose| base_pose * pose)
        .collect())
}

/// The camera on the arm: `camera_link`'s pose at `q` by forward kinematics, so the view moves
/// when the arm moves.
pub fn arm_camera(
    model: &RobotModel,
    base_pose: &Isometry3<f64>,
    q: &[f64],
    camera_link: &str,
    intrinsics: Intrinsics,
) -> Result<Camera> {
    let pose = base_pose * model.link_pose(q, camera_link)?;
    Ok(Camera::new(intrinsics, pose))
}
