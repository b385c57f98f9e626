//! # hri-sim
//!
//! The simulated world of hri-bench: a headless wgpu [`Renderer`] (a GPU when there is one,
//! Mesa's lavapipe or llvmpipe otherwise), a pinhole [`Camera`] taken from the arm's
//! `camera_link` by forward kinematics (or fixed), the room the arm stands in, and the shapes
//! the arm is drawn with, and the [`World`] of one scenario case that puts them together:
//! the arm in rapier, people following their scripts, each frame's image and labelled truth.
//!
//! People are MakeHuman bodies ([`human`]) skinned on the CPU and drawn with instance id
//! `person id + 1`; [`person_truth`] derives COCO-17 keypoints, boxes and face boxes from the
//! same skinned pose.
//!
//! Conventions: world z-up, metres; camera optical frame z forward, x right, y down; pixel
//! `(i, j)` covers `[i, i+1) × [j, j+1)`. [`Camera::project`] is the one projection used by the
//! renderer's matrix and by everything that needs pixels of 3-D points.

mod camera;
mod error;
pub mod human;
mod render;
mod room;
mod shapes;
mod truth;
mod world;

pub use camera::{Camera, DEFAULT_HFOV_DEG, Intrinsics, Projector};
pub use error::{Result, SimError};
pub use render::{
    MAX_INSTANCE_ID, RenderOptions, RenderedFrame, Renderer, Scene, SceneMesh, Vertex,
};
pub use room::{Prop, Room, arm_camera, arm_mesh, link_poses_in_world};
pub use shapes::{MeshBuilder, smooth_normals};
pub use truth::{
    KEY_JOINTS, OCCLUDED, OUTSIDE, PersonTruth, VISIBILITY_DEPTH_MARGIN, VISIBLE, person_truth,
    person_truth_unrendered,
};
pub use world::{
    HAIRS, LabelledTruth, Observation, PHYSICS_HZ, SHIRTS, SKINS, TROUSERS, World, body_params,
    room_for,
};
