//! The simulated world of one scenario case: the arm in rapier, the camera on it (or fixed),
//! MakeHuman people following their scripts, the renderer, and the per-frame truth with the
//! intent label. Deterministic: the same case gives the same frames and truth.
//!
//! This is where a scenario file becomes pixels and truth; the bench's runner only publishes
//! what [`World::observe`] returns and applies the arm commands it gets back.

use std::sync::Arc;

use hri_robot::{ArmSim, ArmSimConfig, LookAtOptions, MYCOBOT_CAMERA_LINK, RobotModel};
use hri_scenarios::{Action, Case, Effect, Gaze, PersonCase, RoomPreset, When};
use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};

use crate::camera::{Camera, Intrinsics};
use crate::error::{Result, SimError};
use crate::human::motion::{
    MotionState, PathFollower, Proportions, Waypoint, bone_rotations, placement, ramp,
};
use crate::human::{BodyParams, HumanAssets, HumanBody, HumanPose, PosedHuman, expression_units};
use crate::render::{RenderOptions, RenderedFrame, Renderer, Scene};
use crate::room::{Prop, Room, arm_mesh, link_poses_in_world};
use crate::truth::{PersonTruth, person_truth, person_truth_unrendered};

/// Physics rate, Hz.
pub const PHYSICS_HZ: f64 = 240.0;

/// Skin tones (linear RGB) that a scenario body's `skin` index picks from.
pub const SKINS: [[f32; 3]; 4] = [
    [0.72, 0.5, 0.38],
    [0.45, 0.3, 0.2],
    [0.85, 0.66, 0.55],
    [0.3, 0.2, 0.14],
];
/// Shirt colours (linear RGB) that a scenario body's `shirt` index picks from.
pub const SHIRTS: [[f32; 3]; 4] = [
    [0.12, 0.25, 0.55],
    [0.55, 0.12, 0.1],
    [0.2, 0.45, 0.2],
    [0.6, 0.55, 0.2],
];
/// Trouser colours (linear RGB) that a scenario body's `trousers` index picks from.
pub const TROUSERS: [[f32; 3]; 3] = [[0.15, 0.15, 0.17], [0.1, 0.12, 0.3], [0.35, 0.3, 0.25]];
/// Hair colours (linear RGB): black, dark brown, brown, blond, grey.
pub const HAIRS: [[f32; 3]; 5] = [
    [0.02, 0.018, 0.016],
    [0.06, 0.035, 0.02],
    [0.16, 0.09, 0.045],
    [0.5, 0.38, 0.2],
    [0.42, 0.42, 0.4],
];

/// Linear RGB of a key light of colour temperature `kelvin`, relative to white: a
/// piecewise-linear fit to the black body's colour (2 700 K warm, 6 500 K white, 9 000 K blue).
fn temperature_rgb(kelvin: f64) -> [f64; 3] {
    const POINTS: [(f64, [f64; 3]); 5] = [
        (2_000.0, [1.0, 0.54, 0.17]),
        (2_700.0, [1.0, 0.70, 0.42]),
        (4_500.0, [1.0, 0.87, 0.75]),
        (6_500.0, [1.0, 1.0, 1.0]),
        (9_000.0, [0.82, 0.88, 1.0]),
    ];
    let k = kelvin.clamp(POINTS[0].0, POINTS[POINTS.len() - 1].0);
    for pair in POINTS.windows(2) {
        let ((k0, a), (k1, b)) = (pair[0], pair[1]);
        if k <= k1 {
            let t = (k - k0) / (k1 - k0);
            return [0, 1, 2].map(|i| a[i] + t * (b[i] - a[i]));
        }
    }
    POINTS[POINTS.len() - 1].1
}

/// Lights `scene` as `light` says: the key light's direction, strength and colour (today's at
/// 4 500 K, intensity 1) and the ambient's strength.
fn lit(scene: &mut Scene, light: &hri_scenarios::Light) {
    let (azimuth, elevation) = (light.azimuth.to_radians(), light.elevation.to_radians());
    // The direction the light travels: from where it stands toward the scene.
    scene.light_direction = nalgebra::Vector3::new(
        -(elevation.cos() * azimuth.cos()) as f32,
        -(elevation.cos() * azimuth.sin()) as f32,
        -elevation.sin() as f32,
    );
    let base = Scene::default();
    let (now, reference) = (temperature_rgb(light.temperature), temperature_rgb(4_500.0));
    for i in 0..3 {
        scene.light_color[i] =
            (f64::from(base.light_color[i]) * light.intensity * now[i] / reference[i]) as f32;
        scene.ambient[i] = (f64::from(base.ambient[i]) * light.ambient) as f32;
    }
}

/// Standard normal draws a sensor's noise picks from (more would cost time for nothing: a
/// frame draws about a million).
const NOISE_TABLE: usize = 4096;

/// `rgb` through `sensor`: every level scaled by the gain, then Gaussian read noise and shot
/// noise (σ² = read² + (shot² × level)), rounded and clamped to 8 bits. Seeded by `seed` (the
/// case's) and `frame`: the same case gives the same noisy frames.
fn through_sensor(rgb: &mut [u8], sensor: &hri_scenarios::Sensor, seed: u64, frame: u64) {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5e45_0001);
    // The scenario format's own normal draw (Box–Muller), not another copy of it.
    let standard = hri_scenarios::Num::Normal { normal: [0.0, 1.0] };
    let table: Vec<f64> = (0..NOISE_TABLE).map(|_| standard.draw(&mut rng)).collect();
    rng.set_stream(frame);
    let (read, shot) = (
        sensor.read_noise * sensor.read_noise,
        sensor.shot_noise * sensor.shot_noise,
    );
    let mut bits = 0u64;
    for (i, value) in rgb.iter_mut().enumerate() {
        if i % 5 == 0 {
            bits = rng.random();
        }
        let pick = ((bits >> (12 * (i % 5))) as usize) % NOISE_TABLE;
        let level = f64::from(*value) * sensor.gain;
        let sigma = (read + shot * level).sqrt();
        *value = (level + sigma * table[pick]).round().clamp(0.0, 255.0) as u8;
    }
}

/// The room of a preset.
#[must_use]
pub fn room_for(preset: RoomPreset) -> Room {
    let mut room = Room::default();
    match preset {
        RoomPreset::Empty => {}
        RoomPreset::Library => {
            for (i, y) in [-3.7, 3.7].into_iter().enumerate() {
                for x in [3.0, 6.0] {
                    room.props.push(Prop {
                        center: [x, y, room.floor_z + 0.9],
                        yaw: 0.0,
                        size: [1.6, 0.4, 1.8],
                        color: if i == 0 {
                            [0.3, 0.2, 0.12]
                        } else {
                            [0.28, 0.18, 0.1]
                        },
                    });
                }
            }
        }
        RoomPreset::Corridor => {
            room.wall_color = [0.7, 0.72, 0.75];
            room.floor_color = [0.25, 0.25, 0.28];
        }
    }
    room
}

/// Body parameters of a scenario body.
#[must_use]
pub fn body_params(case: &hri_scenarios::BodyCase) -> BodyParams {
    BodyParams {
        gender: case.gender,
        age: case.age,
        height: case.height,
        weight: case.weight,
        skin: SKINS[case.skin as usize % SKINS.len()],
        shirt: SHIRTS[case.shirt as usize % SHIRTS.len()],
        trousers: TROUSERS[case.trousers as usize % TROUSERS.len()],
        hair: case.hair.map(|h| HAIRS[h as usize % HAIRS.len()]),
        ..BodyParams::default()
    }
}

/// Truth for one person in one frame, with the intent label.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct LabelledTruth {
    /// Person id (index in the scenario).
    pub id: u32,
    /// 1 from the truth onset on.
    pub label: u8,
    /// Truth onset, s of sim time, once it has happened.
    pub onset: Option<f64>,
    /// Whether the scenario gives this person an intent at all.
    pub intends: bool,
    /// When the person arrived (the end of their last walk from the onset on), s of sim time,
    /// once it has happened; `None` for someone without intent.
    #[serde(default)]
    pub arrival: Option<f64>,
    /// Boxes, keypoints, expression.
    pub truth: PersonTruth,
    /// Floor position, m.
    pub position: [f64; 2],
}

struct PersonRuntime {
    case: PersonCase,
    body: HumanBody,
    proportions: Proportions,
    follower: PathFollower,
    action: usize,
    action_started: Option<f64>,
    gaze: Option<Gaze>,
    wave: Option<(f64, f64)>,
    expression: Option<(String, f64, f64, f64, f64)>,
    onset: Option<f64>,
    /// The action whose end is the person's arrival: their last walk from the onset on.
    arrival_action: Option<usize>,
    arrival: Option<f64>,
    gone: bool,
    idle_phase: f64,
    /// Per overlay, whether it has fired.
    fired: Vec<bool>,
    /// A held look laid over the script's gaze, until a time.
    glance: Option<(Gaze, f64)>,
}

/// Where each person stands, by id, while in the scene.
type Whereabouts = Vec<Option<[f64; 2]>>;

impl PersonRuntime {
    fn step(&mut self, t: f64, dt: f64, everyone: &Whereabouts) {
        if self.gone {
            return;
        }
        if t >= self.case.delay {
            self.advance_script(t);
            self.fire_overlays(t, everyone);
        }
        self.follower.step(dt, &self.proportions);
        self.idle_phase += dt * 0.25;
    }

    /// Starts every overlay whose trigger has come: a look, an expression or a wave laid
    /// over whatever the script is doing.
    fn fire_overlays(&mut self, t: f64, everyone: &Whereabouts) {
        let [x, y] = self.follower.position();
        for index in 0..self.case.overlays.len() {
            if self.fired[index] {
                continue;
            }
            let overlay = &self.case.overlays[index];
            let due = match &overlay.when {
                When::At(at) => t >= *at,
                When::After(action) => {
                    self.action > *action
                        || (self.action == *action && self.action_started.is_some())
                }
                When::Within(distance) => x.hypot(y) <= *distance,
                When::Beside { person, within } => everyone
                    .get(*person as usize)
                    .copied()
                    .flatten()
                    .is_some_and(|[ox, oy]| (ox - x).hypot(oy - y) <= *within),
            };
            if !due {
                continue;
            }
            self.fired[index] = true;
            match overlay.effect.clone() {
                Effect::Look {
                    at,
                    hold: Some(hold),
                } => self.glance = Some((at, t + hold)),
                Effect::Look { at, hold: None } => {
                    self.gaze = Some(at);
                    self.glance = None;
                }
                Effect::Expression {
                    name,
                    intensity,
                    ramp,
                } => {
                    let from = self.current_expression(t).map_or(0.0, |(_, v)| v);
                    self.expression = Some((name, from, intensity, t, ramp));
                }
                Effect::Wave(duration) => self.wave = Some((t, t + duration)),
            }
        }
    }

    /// A new path follower, taking over the current one's speed and gait when that walked
    /// through its last point (a walk that stopped starts the next from rest, as always).
    fn take_over(&self, follower: PathFollower) -> PathFollower {
        if self.follower.is_through() {
            follower.taking_over(&self.follower)
        } else {
            follower
        }
    }

    /// Where the person looks now: a held overlay look, else the script's.
    fn gaze_at(&self, t: f64) -> Option<&Gaze> {
        match &self.glance {
            Some((gaze, until)) if t < *until => Some(gaze),
            _ => self.gaze.as_ref(),
        }
    }

    fn advance_script(&mut self, t: f64) {
        while let Some(action) = self.case.actions.get(self.action).cloned() {
            let start = if let Some(start) = self.action_started {
                start
            } else {
                self.action_started = Some(t);
                if self.case.intent_from == Some(self.action) {
                    self.onset = Some(t);
                }
                let position = self.follower.position();
                let heading = self.follower.heading();
                match &action {
                    Action::Walk { to, speed, through } => {
                        let waypoints = to
                            .iter()
                            .map(|&p| Waypoint {
                                position: p,
                                speed: *speed,
                            })
                            .collect();
                        let follower =
                            self.take_over(PathFollower::new(position, heading, waypoints));
                        self.follower = if *through {
                            follower.through()
                        } else {
                            follower
                        };
                    }
                    Action::Leave { to, speed } => {
                        self.follower = self.take_over(PathFollower::new(
                            position,
                            heading,
                            vec![Waypoint {
                                position: *to,
                                speed: *speed,
                            }],
                        ));
                    }
                    Action::Turn { heading } => self.follower.turn_in_place(*heading),
                    Action::Look { at } => self.gaze = Some(at.clone()),
                    Action::Wave { duration } => self.wave = Some((t, t + duration)),
                    Action::Expression {
                        name,
                        intensity,
                        ramp,
                    } => {
                        let from = self.current_expression(t).map_or(0.0, |(_, v)| v);
                        self.expression = Some((name.clone(), from, *intensity, t, *ramp));
                    }
                    Action::Idle { .. } => {}
                }
                t
            };
            let done = match &action {
                Action::Walk { .. } | Action::Turn { .. } => self.follower.is_done(),
                Action::Leave { .. } => {
                    let done = self.follower.is_done();
                    self.gone |= done;
                    done
                }
                Action::Idle { duration } | Action::Wave { duration } => t - start >= *duration,
                Action::Look { .. } | Action::Expression { .. } => true,
            };
            if !done {
                break;
            }
            if self.arrival_action == Some(self.action) {
                self.arrival = Some(t);
            }
            self.action += 1;
            self.action_started = None;
        }
    }

    fn current_expression(&self, t: f64) -> Option<(String, f64)> {
        self.expression
            .as_ref()
            .map(|(name, from, to, start, duration)| {
                (name.clone(), ramp(t, *start, *duration, *from, *to))
            })
    }

    fn pose(&self, t: f64, floor_z: f64, camera: &Camera, rendered: bool) -> Result<PosedHuman> {
        let camera_eye = Point3::from(camera.world_from_camera.translation.vector);
        let [x, y] = self.follower.position();
        let root = placement(x, y, floor_z, self.follower.heading());
        let look_at = match self.gaze_at(t) {
            Some(Gaze::Named(name)) if name == "robot" => Some(camera_eye),
            Some(Gaze::Point(p)) => Some(Point3::new(p[0], p[1], p[2])),
            _ => None,
        };
        let wave_phase = self
            .wave
            .filter(|(start, end)| t >= *start && t < *end)
            .map(|(start, _)| (t - start) * 1.5);
        let state = MotionState {
            speed: self.follower.speed(),
            gait_phase: self.follower.gait_phase(),
            look_at,
            wave_phase,
            idle_phase: self.idle_phase,
        };
        let expression = match self.current_expression(t) {
            Some((name, intensity)) if intensity > 0.0 => expression_units(&name, intensity)?,
            _ => Vec::new(),
        };
        let pose = HumanPose {
            root,
            bones: bone_rotations(&self.proportions, &root, &state),
            expression,
        };
        if !rendered {
            // Oracle mode: only what the truth reads is skinned.
            return self.body.pose_for_truth(&pose);
        }
        // The level of detail of the person's distance: most of lavapipe's frame is per
        // triangle, and the truth is the full mesh's at every level.
        let pixel = camera.pixel_size_at(&Point3::from(root.translation.vector));
        self.body.pose_with_detail(&pose, self.case.id + 1, pixel)
    }
}

/// One frame's observation of the world.
pub struct Observation {
    /// Frame index.
    pub frame: u64,
    /// Sim time, s.
    pub time: f64,
    /// The camera this frame was taken with.
    pub camera: Camera,
    /// The rendered frame, when rendering.
    pub image: Option<RenderedFrame>,
    /// Truth per person still in the scene.
    pub truth: Vec<LabelledTruth>,
    /// Joint positions, rad.
    pub joints: Vec<f64>,
    /// Whether the arm is executing a move.
    pub arm_moving: bool,
}

/// The world of one case.
pub struct World {
    case: Case,
    model: Arc<RobotModel>,
    arm: ArmSim,
    room: Room,
    people: Vec<PersonRuntime>,
    intrinsics: Intrinsics,
    renderer: Option<Renderer>,
    time: f64,
    frame: u64,
    steps_per_frame: u64,
}

impl World {
    /// Builds the world; `render` opens a renderer (oracle mode does not).
    pub fn new(case: &Case, assets: &HumanAssets, render: bool) -> Result<Self> {
        let renderer = if render { Some(Renderer::new()?) } else { None };
        Self::with_renderer(case, assets, renderer)
    }

    /// Builds the world around a renderer already open (a suite reuses one for every case:
    /// opening a device compiles its shaders again, and lavapipe keeps some of each device's
    /// memory), or none for oracle mode. [`Self::into_renderer`] hands it back.
    pub fn with_renderer(
        case: &Case,
        assets: &HumanAssets,
        renderer: Option<Renderer>,
    ) -> Result<Self> {
        let model = Arc::new(RobotModel::mycobot_320()?);
        let mut arm = ArmSim::new(model.clone(), ArmSimConfig::default())?;
        let room = room_for(case.room);
        let start = match &case.robot_start {
            Some(q) => q.clone(),
            None => model.look_at(
                MYCOBOT_CAMERA_LINK,
                &Point3::new(3.0, 0.0, room.floor_z + 1.3),
                &[0.0, -0.6, 1.2, 0.9, 0.0, 0.0],
                &LookAtOptions::default(),
            )?,
        };
        arm.teleport(&start).map_err(|e| SimError::Case {
            path: case.source.clone(),
            field: "robot.start",
            reason: e.to_string(),
        })?;
        let mut people = Vec::with_capacity(case.people.len());
        for person in &case.people {
            let mut body = HumanBody::build(assets, &body_params(&person.body))?;
            let mut units = Vec::new();
            for action in &person.actions {
                if let Action::Expression { name, .. } = action {
                    units.extend(expression_units(name, 1.0)?);
                }
            }
            for overlay in &person.overlays {
                if let Effect::Expression { name, .. } = &overlay.effect {
                    units.extend(expression_units(name, 1.0)?);
                }
            }
            body.prepare_expressions(assets, &units)?;
            let proportions = Proportions::of(&body)?;
            let arrival_action = person.intent_from.and_then(|from| {
                person
                    .actions
                    .iter()
                    .rposition(|a| matches!(a, Action::Walk { .. }))
                    .filter(|&last| last >= from)
            });
            people.push(PersonRuntime {
                arrival_action,
                arrival: None,
                follower: PathFollower::new(person.start, person.heading, Vec::new()),
                case: person.clone(),
                body,
                proportions,
                action: 0,
                action_started: None,
                gaze: None,
                wave: None,
                expression: None,
                onset: None,
                gone: false,
                idle_phase: f64::from(person.id) * 0.37,
                fired: vec![false; person.overlays.len()],
                glance: None,
            });
        }
        let steps_per_frame = (PHYSICS_HZ / case.camera.rate).round().max(1.0) as u64;
        Ok(Self {
            intrinsics: Intrinsics::from_fov(
                case.camera.width,
                case.camera.height,
                case.camera.fov,
            ),
            renderer,
            case: case.clone(),
            model,
            arm,
            room,
            people,
            time: 0.0,
            frame: 0,
            steps_per_frame,
        })
    }

    /// The renderer, for the next case.
    #[must_use]
    pub fn into_renderer(self) -> Option<Renderer> {
        self.renderer
    }

    /// The robot model.
    #[must_use]
    pub fn model(&self) -> &Arc<RobotModel> {
        &self.model
    }

    /// Frames in the whole case ([`Case::frame_count`]).
    #[must_use]
    pub fn frame_count(&self) -> u64 {
        self.case.frame_count()
    }

    /// Frame period, s.
    #[must_use]
    pub fn frame_period(&self) -> f64 {
        self.steps_per_frame as f64 / PHYSICS_HZ
    }

    /// The camera at the current arm pose.
    pub fn camera(&self) -> Result<Camera> {
        Ok(match self.case.camera.mount {
            hri_scenarios::CameraMount::Arm => {
                let pose = self.arm.link_pose_world(MYCOBOT_CAMERA_LINK)?;
                Camera::new(self.intrinsics, pose)
            }
            hri_scenarios::CameraMount::Fixed => {
                let [x, y, z] = self.case.camera.position;
                let [a, b, c] = self.case.camera.look_at;
                Camera::look_at(self.intrinsics, Point3::new(x, y, z), Point3::new(a, b, c))
            }
        })
    }

    /// Joint targets for the arm (a planned move replacing any under way).
    pub fn command_arm(&mut self, targets: &[f64]) -> Result<()> {
        self.arm.command(targets)?;
        Ok(())
    }

    /// Renders (if rendering) and takes the truth of the current instant.
    pub fn observe(&mut self) -> Result<Observation> {
        let camera = self.camera()?;
        let rendered = self.renderer.is_some();
        let mut posed = Vec::new();
        for person in &self.people {
            if !person.gone {
                posed.push((
                    person.case.id,
                    person.pose(self.time, self.room.floor_z, &camera, rendered)?,
                ));
            }
        }
        let joints = self.arm.joint_positions();
        let image = match &mut self.renderer {
            Some(renderer) => {
                let base = Isometry3::identity();
                let mut scene = Scene {
                    meshes: vec![
                        self.room.mesh(),
                        arm_mesh(
                            &self.model,
                            &link_poses_in_world(&self.model, &base, &joints)?,
                        ),
                    ],
                    ..Scene::default()
                };
                if let Some(light) = &self.case.light {
                    lit(&mut scene, light);
                }
                scene
                    .meshes
                    .extend(posed.iter().map(|(_, p)| p.mesh.clone()));
                let mut frame = renderer.render(
                    &scene,
                    &camera,
                    RenderOptions {
                        instance_ids: true,
                        depth: true,
                    },
                )?;
                if let Some(sensor) = &self.case.sensor {
                    through_sensor(&mut frame.rgb, sensor, self.case.seed, self.frame);
                }
                Some(frame)
            }
            None => None,
        };
        let mut truth = Vec::with_capacity(posed.len());
        for (id, person) in &posed {
            let runtime = &self.people[*id as usize];
            let expression = runtime
                .current_expression(self.time)
                .filter(|(_, v)| *v > 0.0);
            let person_truth = match &image {
                Some(frame) => person_truth(*id, person, &camera, frame, expression),
                None => person_truth_unrendered(*id, person, &camera, expression),
            };
            let label = u8::from(runtime.onset.is_some_and(|onset| self.time >= onset));
            truth.push(LabelledTruth {
                id: *id,
                label,
                onset: runtime.onset,
                intends: runtime.case.intent_from.is_some(),
                arrival: runtime.arrival,
                truth: person_truth,
                position: runtime.follower.position(),
            });
        }
        Ok(Observation {
            frame: self.frame,
            time: self.time,
            camera,
            image,
            truth,
            joints,
            arm_moving: self.arm.is_moving(),
        })
    }

    /// Advances physics and people by one frame period.
    pub fn advance_frame(&mut self) {
        let dt = 1.0 / PHYSICS_HZ;
        for _ in 0..self.steps_per_frame {
            self.arm.step();
            let mut everyone: Whereabouts = Vec::new();
            for person in &self.people {
                let id = person.case.id as usize;
                if everyone.len() <= id {
                    everyone.resize(id + 1, None);
                }
                everyone[id] = (!person.gone).then(|| person.follower.position());
            }
            for person in &mut self.people {
                person.step(self.time, dt, &everyone);
            }
            self.time += dt;
        }
        self.frame += 1;
    }
}
