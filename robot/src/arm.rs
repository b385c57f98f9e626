//! The arm inside a rapier3d world: a reduced-coordinate multibody with position motors that
//! follow planned joint trajectories.
//!
//! Links joined by fixed joints are lumped into their parent's rigid body (their colliders and
//! mass are added there), as Gazebo and MuJoCo do: this avoids tiny, stiff bodies such as tool
//! or camera frames. Every movable joint becomes one multibody joint whose free axis is the
//! URDF axis. Robot links never collide with each other (one collision group for the arm), so
//! overlapping primitives at the joints cost nothing; they do collide with everything else.

use std::sync::Arc;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rapier3d::prelude::{
    ColliderBuilder, Group, InteractionGroups, InteractionTestMode, JointAxesMask, JointAxis,
    MassProperties, Mat3, MotorModel, MultibodyJointHandle, PhysicsWorld, Pose, RigidBodyBuilder,
    RigidBodyHandle, Rotation, Vec3,
};

use crate::error::{Result, RobotError};
use crate::kinematics::LookAtOptions;
use crate::model::{ClampedJoint, Geometry, JointKind, JointLimits, RobotModel};
use crate::trajectory::JointTrajectory;

/// Collision group of robot links (they are excluded from colliding with each other).
pub const ROBOT_COLLISION_GROUP: Group = Group::GROUP_1;

/// How the arm is built and driven.
#[derive(Debug, Clone)]
pub struct ArmConfig {
    /// Pose of the root link in the world (default: identity, base on the world origin).
    pub base_pose: Isometry3<f64>,
    /// Motor stiffness, acceleration-based (default: `1e6`; with the damping below it holds
    /// the MyCobot within ~0.1 mrad at 240 Hz).
    pub motor_stiffness: f32,
    /// Motor damping, acceleration-based (default: `2e3`).
    pub motor_damping: f32,
    /// Integral gain of the position loop, 1/s (default: `20`). rapier's motors are
    /// proportional-derivative, so gravity leaves a steady offset of about half a milliradian;
    /// like a servo's PID, the integral term shifts the motor target until the measured
    /// position meets the reference (time constant 1/gain).
    pub integral_gain: f64,
    /// Largest integral correction, rad or m (default: `0.05`), against wind-up when a joint
    /// is blocked.
    pub integral_limit: f64,
    /// Collision groups of every arm collider (default: member of
    /// [`ROBOT_COLLISION_GROUP`], colliding with every other group).
    pub collision_groups: InteractionGroups,
    /// Density for links without `<inertial>`, kg/m³ (default: `1000`, water).
    pub default_density: f32,
    /// Link used as the camera by [`Arm::look_at_world`] (default: `camera_link`).
    pub camera_link: String,
}

impl Default for ArmConfig {
    fn default() -> Self {
        Self {
            base_pose: Isometry3::identity(),
            motor_stiffness: 1.0e6,
            motor_damping: 2.0e3,
            integral_gain: 20.0,
            integral_limit: 0.05,
            collision_groups: InteractionGroups::new(
                ROBOT_COLLISION_GROUP,
                Group::ALL.difference(ROBOT_COLLISION_GROUP),
                InteractionTestMode::And,
            ),
            default_density: 1000.0,
            camera_link: crate::model::MYCOBOT_CAMERA_LINK.to_owned(),
        }
    }
}

/// Outcome of [`Arm::command`].
#[derive(Debug, Clone, PartialEq)]
pub struct CommandOutcome {
    /// Targets that had to be moved inside their limits (also logged as warnings).
    pub clamped: Vec<ClampedJoint>,
    /// Duration of the planned motion, s.
    pub duration: f64,
}

/// Where a degree of freedom lives in the rapier multibody.
#[derive(Debug, Clone, Copy)]
struct DofSlot {
    handle: MultibodyJointHandle,
    axis: JointAxis,
    /// Index of this axis in the joint's 6-entry generalized coordinates.
    coordinate: usize,
    max_force: f32,
}

/// A robot arm spawned into a rapier [`PhysicsWorld`] that the caller owns and steps.
///
/// Call [`Arm::prepare_step`] before every `world.step()` so that the motors aim at the
/// trajectory's state at the end of that step.
#[derive(Debug, Clone)]
pub struct Arm {
    model: Arc<RobotModel>,
    config: ArmConfig,
    bodies: Vec<RigidBodyHandle>,
    /// For each link: its rigid body (index into `bodies`) and the link frame in that body.
    link_bodies: Vec<(usize, Isometry3<f64>)>,
    dofs: Vec<DofSlot>,
    limits: Vec<JointLimits>,
    /// The position the motors aim at after the latest prepared step.
    reference: Vec<f64>,
    reference_velocity: Vec<f64>,
    /// Integral correction added to each motor target.
    integral: Vec<f64>,
    trajectory: Option<(JointTrajectory, f64)>,
    time: f64,
}

impl Arm {
    /// Builds the arm's bodies, colliders and multibody joints in `world`, at joint position 0.
    pub fn spawn(
        model: Arc<RobotModel>,
        world: &mut PhysicsWorld,
        config: ArmConfig,
    ) -> Result<Self> {
        let zero = vec![0.0; model.dof()];
        let poses = model.forward_kinematics(&zero)?;
        let links = model.links();
        let mut link_bodies: Vec<Option<(usize, Isometry3<f64>)>> = vec![None; links.len()];
        let mut body_links: Vec<Vec<usize>> = Vec::new();

        // Group links into rigid bodies: the root and every child of a movable joint starts one.
        let root = model.root_link();
        link_bodies[root] = Some((0, Isometry3::identity()));
        body_links.push(vec![root]);
        for &j in model.joints_in_tree_order() {
            let joint = &model.joints()[j];
            let Some((parent_body, parent_offset)) = link_bodies[joint.parent] else {
                continue; // unreachable for a validated tree: parents come first
            };
            if joint.kind.is_movable() {
                link_bodies[joint.child] = Some((body_links.len(), Isometry3::identity()));
                body_links.push(vec![joint.child]);
            } else {
                link_bodies[joint.child] = Some((parent_body, parent_offset * joint.origin));
                body_links[parent_body].push(joint.child);
            }
        }
        let link_bodies: Vec<(usize, Isometry3<f64>)> = link_bodies
            .into_iter()
            .map(|slot| slot.unwrap_or((0, Isometry3::identity())))
            .collect();

        // Rigid bodies with their mass properties and colliders.
        let mut bodies = Vec::with_capacity(body_links.len());
        for (body_index, members) in body_links.iter().enumerate() {
            let owner = members[0];
            let world_pose = config.base_pose * poses[owner];
            let builder = if body_index == 0 {
                RigidBodyBuilder::fixed()
            } else {
                RigidBodyBuilder::dynamic()
            };
            let mut mass = MassProperties::default();
            let mut has_mass = false;
            for &link in members {
                if let Some(inertial) = &links[link].inertial {
                    let i = inertial.inertia;
                    let matrix = Mat3::from_cols(
                        Vec3::new(i[(0, 0)] as f32, i[(1, 0)] as f32, i[(2, 0)] as f32),
                        Vec3::new(i[(0, 1)] as f32, i[(1, 1)] as f32, i[(2, 1)] as f32),
                        Vec3::new(i[(0, 2)] as f32, i[(1, 2)] as f32, i[(2, 2)] as f32),
                    );
                    let com = inertial.center_of_mass;
                    let props = MassProperties::with_inertia_matrix(
                        Vec3::new(com.x as f32, com.y as f32, com.z as f32),
                        inertial.mass as f32,
                        matrix,
                    );
                    mass += props.transform_by(&to_pose(&link_bodies[link].1));
                    has_mass = true;
                }
            }
            let has_density_shapes = members
                .iter()
                .any(|&l| links[l].inertial.is_none() && !links[l].collisions.is_empty());
            if body_index != 0 && !has_mass && !has_density_shapes {
                // A movable link with neither inertial nor shapes: give it 1 g so the
                // multibody stays well-posed (the loader already warned about it).
                mass = MassProperties::new(Vec3::ZERO, 1e-3, Vec3::splat(1e-8));
            }
            let body = builder
                .pose(to_pose(&world_pose))
                .additional_mass_properties(mass)
                .can_sleep(false)
                .build();
            let handle = world.bodies.insert(body);
            for &link in members {
                // Declared inertials are exact; shapes only carry mass for links without one.
                let density = if links[link].inertial.is_some() {
                    0.0
                } else {
                    config.default_density
                };
                for collision in &links[link].collisions {
                    let in_body = link_bodies[link].1 * collision.origin;
                    let collider =
                        collider_for(&collision.geometry, &in_body, model.as_ref(), link)?
                            .collision_groups(config.collision_groups)
                            .density(density)
                            .build();
                    world
                        .colliders
                        .insert_with_parent(collider, handle, &mut world.bodies);
                }
            }
            bodies.push(handle);
        }

        // Multibody joints, one per degree of freedom.
        let mut dofs = Vec::with_capacity(model.dof());
        for joint in model.dof_joints() {
            let (parent_body, parent_offset) = link_bodies[joint.parent];
            let (child_body, _) = link_bodies[joint.child];
            // rapier's free axis is the joint frame's x: rotate x onto the URDF axis.
            let align = UnitQuaternion::rotation_between(&Vector3::x(), &joint.axis)
                .unwrap_or_else(|| {
                    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
                });
            let frame1 = parent_offset * joint.origin * align;
            let frame2 = Isometry3::from_parts(Translation3::identity(), align);
            let (locked, axis, coordinate) = match joint.kind {
                JointKind::Prismatic => (JointAxesMask::LOCKED_PRISMATIC_AXES, JointAxis::LinX, 0),
                _ => (JointAxesMask::LOCKED_REVOLUTE_AXES, JointAxis::AngX, 3),
            };
            let limits = joint.limits.unwrap_or(JointLimits {
                lower: f64::NEG_INFINITY,
                upper: f64::INFINITY,
                velocity: 1.0,
                acceleration: 2.0,
                effort: f64::INFINITY,
            });
            let max_force = if limits.effort.is_finite() {
                limits.effort as f32
            } else {
                f32::MAX
            };
            let mut data = rapier3d::prelude::GenericJointBuilder::new(locked)
                .local_frame1(to_pose(&frame1))
                .local_frame2(to_pose(&frame2))
                .contacts_enabled(false)
                .motor_model(axis, MotorModel::AccelerationBased)
                .motor_position(axis, 0.0, config.motor_stiffness, config.motor_damping)
                .motor_max_force(axis, max_force);
            if joint.kind != JointKind::Continuous {
                data = data.limits(axis, [limits.lower as f32, limits.upper as f32]);
            }
            let handle = world
                .multibody_joints
                .insert(bodies[parent_body], bodies[child_body], data.build(), true)
                .ok_or_else(|| RobotError::Multibody {
                    joint: joint.name.clone(),
                })?;
            dofs.push(DofSlot {
                handle,
                axis,
                coordinate,
                max_force,
            });
        }

        let limits = model.dof_limits();
        let dof = model.dof();
        Ok(Self {
            model,
            config,
            bodies,
            link_bodies,
            dofs,
            limits,
            reference: vec![0.0; dof],
            reference_velocity: vec![0.0; dof],
            integral: vec![0.0; dof],
            trajectory: None,
            time: 0.0,
        })
    }

    /// The model the arm was built from.
    #[must_use]
    pub fn model(&self) -> &Arc<RobotModel> {
        &self.model
    }

    /// The configuration the arm was built with.
    #[must_use]
    pub fn config(&self) -> &ArmConfig {
        &self.config
    }

    /// Rigid-body handles of the arm (root first).
    #[must_use]
    pub fn body_handles(&self) -> &[RigidBodyHandle] {
        &self.bodies
    }

    /// Measured joint positions, in the model's joint-space order.
    #[must_use]
    pub fn joint_positions(&self, world: &PhysicsWorld) -> Vec<f64> {
        self.dofs
            .iter()
            .map(|slot| {
                world
                    .multibody_joints
                    .get(slot.handle)
                    .and_then(|(mb, link)| mb.link(link))
                    .map_or(f64::NAN, |l| f64::from(l.joint.coords()[slot.coordinate]))
            })
            .collect()
    }

    /// Joint velocities as rapier's solver holds them. At rest under gravity they carry a
    /// small stabilisation residue (≈0.05 rad/s) while the positions stay put;
    /// [`crate::ArmSim::joint_velocities`] differentiates positions instead, as an encoder would.
    #[must_use]
    pub fn joint_velocities(&self, world: &PhysicsWorld) -> Vec<f64> {
        self.dofs
            .iter()
            .map(|slot| {
                world
                    .multibody_joints
                    .get(slot.handle)
                    .and_then(|(mb, link)| mb.link(link).map(|l| mb.joint_velocity(l)))
                    .and_then(|v| v.iter().next().copied())
                    .map_or(f64::NAN, f64::from)
            })
            .collect()
    }

    /// The position the motors currently aim at.
    #[must_use]
    pub fn reference(&self) -> &[f64] {
        &self.reference
    }

    /// Whether a planned motion is still under way.
    #[must_use]
    pub fn is_moving(&self) -> bool {
        self.trajectory
            .as_ref()
            .is_some_and(|(t, start)| self.time < start + t.duration())
    }

    /// Arm-local time, s (advanced by [`Self::prepare_step`]).
    #[must_use]
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Plans a move from the current reference to `targets`, clamped into the joint limits
    /// (each clamp is returned and logged). A move under way is replaced; the new one starts
    /// from the current reference at rest.
    pub fn command(&mut self, targets: &[f64]) -> Result<CommandOutcome> {
        let (goal, clamped) = self.model.clamp_to_limits(targets)?;
        for c in &clamped {
            log::warn!("{c}");
        }
        let trajectory = JointTrajectory::plan(&self.reference, &goal, &self.limits)?;
        let duration = trajectory.duration();
        self.trajectory = Some((trajectory, self.time));
        Ok(CommandOutcome { clamped, duration })
    }

    /// Joint targets that point the camera link at `point_in_world`, starting from the current
    /// reference (see [`RobotModel::look_at`]).
    pub fn look_at_world(
        &self,
        point_in_world: &Point3<f64>,
        options: &LookAtOptions,
    ) -> Result<Vec<f64>> {
        let point_in_base = self
            .config
            .base_pose
            .inverse_transform_point(point_in_world);
        self.model.look_at(
            &self.config.camera_link,
            &point_in_base,
            &self.reference,
            options,
        )
    }

    /// Advances the arm clock by `dt` without touching the motors: what a sleeping arm does
    /// instead of [`Self::prepare_step`].
    pub fn advance_clock(&mut self, dt: f64) {
        self.time += dt;
    }

    /// Sets the motors toward the trajectory's state at `time + dt` and advances the arm clock.
    /// Call once before each `world.step()` whose timestep is `dt`.
    pub fn prepare_step(&mut self, world: &mut PhysicsWorld, dt: f64) {
        let measured = self.joint_positions(world);
        let limit = self.config.integral_limit;
        for ((integral, reference), q) in
            self.integral.iter_mut().zip(&self.reference).zip(&measured)
        {
            if q.is_finite() {
                *integral = (*integral + self.config.integral_gain * dt * (reference - q))
                    .clamp(-limit, limit);
            }
        }
        self.time += dt;
        if let Some((trajectory, start)) = &self.trajectory {
            let sample = trajectory.sample(self.time - start);
            self.reference = sample.position;
            self.reference_velocity = sample.velocity;
            if self.time >= start + trajectory.duration() {
                self.trajectory = None;
            }
        }
        for (i, slot) in self.dofs.iter().enumerate() {
            if let Some((mb, link)) = world.multibody_joints.get_mut(slot.handle)
                && let Some(link) = mb.link_mut(link)
            {
                link.joint.data.set_motor(
                    slot.axis,
                    (self.reference[i] + self.integral[i]) as f32,
                    self.reference_velocity[i] as f32,
                    self.config.motor_stiffness,
                    self.config.motor_damping,
                );
                link.joint
                    .data
                    .set_motor_max_force(slot.axis, slot.max_force);
            }
        }
    }

    /// Puts the arm at `q` instantly, at rest, with the motors holding it there. Targets are
    /// clamped into the limits like [`Self::command`]'s.
    pub fn teleport(&mut self, world: &mut PhysicsWorld, q: &[f64]) -> Result<Vec<ClampedJoint>> {
        let (q, clamped) = self.model.clamp_to_limits(q)?;
        let mut multibody = None;
        for (slot, &value) in self.dofs.iter().zip(&q) {
            if let Some((mb, link_id)) = world.multibody_joints.get_mut(slot.handle)
                && let Some(link) = mb.link_mut(link_id)
            {
                // Back to exactly zero, then out to exactly `value` (one combined displacement
                // would round in f32 and miss the target by an ulp).
                let current = link.joint.coords()[slot.coordinate];
                link.joint.apply_displacement(&[-current]);
                link.joint.apply_displacement(&[value as f32]);
                multibody = Some(slot.handle);
            }
        }
        if let Some(handle) = multibody
            && let Some((mb, _)) = world.multibody_joints.get_mut(handle)
        {
            mb.generalized_velocity_mut().fill(0.0);
            mb.forward_kinematics(&world.bodies, true);
            mb.update_rigid_bodies(&mut world.bodies, true);
        }
        self.reference.clone_from(&q);
        self.reference_velocity.fill(0.0);
        self.integral.fill(0.0);
        self.trajectory = None;
        Ok(clamped)
    }

    /// The pose of `link` in the world as rapier has it now.
    pub fn link_pose_world(&self, world: &PhysicsWorld, link: &str) -> Result<Isometry3<f64>> {
        let index = self.model.link_index(link)?;
        Ok(self.link_pose_world_by_index(world, index))
    }

    /// The pose of the link with index `index` in the world as rapier has it now.
    #[must_use]
    pub fn link_pose_world_by_index(&self, world: &PhysicsWorld, index: usize) -> Isometry3<f64> {
        let (body, offset) = self.link_bodies[index];
        let pose = world
            .bodies
            .get(self.bodies[body])
            .map_or(Isometry3::identity(), |b| from_pose(b.position()));
        pose * offset
    }
}

/// A rapier collider for one URDF collision shape placed at `in_body`.
fn collider_for(
    geometry: &Geometry,
    in_body: &Isometry3<f64>,
    model: &RobotModel,
    link: usize,
) -> Result<ColliderBuilder> {
    // rapier's cylinders and capsules run along y; URDF's along z.
    let z_to_y = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
    let (builder, pose) = match geometry {
        Geometry::Box { size } => (
            ColliderBuilder::cuboid(
                (size[0] / 2.0) as f32,
                (size[1] / 2.0) as f32,
                (size[2] / 2.0) as f32,
            ),
            *in_body,
        ),
        Geometry::Sphere { radius } => (ColliderBuilder::ball(*radius as f32), *in_body),
        Geometry::Cylinder { radius, length } => (
            ColliderBuilder::cylinder((length / 2.0) as f32, *radius as f32),
            in_body * z_to_y,
        ),
        Geometry::Capsule { radius, length } => (
            ColliderBuilder::capsule_z((length / 2.0) as f32, *radius as f32),
            *in_body,
        ),
        Geometry::Mesh { path, mesh } => {
            let points: Vec<Vec3> = mesh
                .vertices
                .iter()
                .map(|v| Vec3::new(v[0], v[1], v[2]))
                .collect();
            let builder =
                ColliderBuilder::convex_hull(&points).ok_or_else(|| RobotError::MeshLoad {
                    source_name: model.source_name().to_owned(),
                    link: model.links()[link].name.clone(),
                    path: path.clone(),
                    message: "its vertices are degenerate (no 3-D convex hull)".to_owned(),
                })?;
            (builder, *in_body)
        }
    };
    Ok(builder.position(to_pose(&pose)))
}

/// nalgebra f64 isometry → rapier (glam f32) pose.
#[must_use]
pub fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation;
    Pose::from_parts(
        Vec3::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

/// rapier (glam f32) pose → nalgebra f64 isometry.
#[must_use]
pub fn from_pose(pose: &Pose) -> Isometry3<f64> {
    let t = pose.translation;
    let q = pose.rotation;
    Isometry3::from_parts(
        Translation3::new(f64::from(t.x), f64::from(t.y), f64::from(t.z)),
        UnitQuaternion::new_normalize(nalgebra::Quaternion::new(
            f64::from(q.w),
            f64::from(q.x),
            f64::from(q.y),
            f64::from(q.z),
        )),
    )
}
