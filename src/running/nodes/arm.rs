//! Arm controller: `intent/state` (+ the same frame's `camera/info` and `arm/state`) →
//! `arm/command`, one per frame.
//!
//! [`ArmController`] keeps the camera on the most likely person; on a decision it turns to
//! the decided track and nods (joint 5 down, then up), and from then on stays with that person.
//! Every command names the track it serves and says what the arm is doing ([`Behaviour`]).

use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use hri_robot::{LookAtOptions, MYCOBOT_CAMERA_LINK, RobotModel};
use nalgebra::{Point3, Quaternion, UnitQuaternion, Vector3};

use super::{Link, NodeContext, Participant, decode, serve, serve_failed, spawn_named};
use crate::error::{Error, Result};
use crate::running::timeline::Point;
use crate::wire::topics::{
    ARM_COMMAND, ARM_STATE, ArmCommand, ArmState, Behaviour, CAMERA_INFO, CameraInfo, INTENT_STATE,
    IntentMessage, NODE_READY, NODE_STATUS, RUN_CONTROL, TrackIntent, WIRE_VERSION,
};

/// The arm controller's topics.
pub(super) const PARTICIPANT: Participant = Participant {
    name: "arm",
    subscribes: &[INTENT_STATE, CAMERA_INFO, ARM_STATE, RUN_CONTROL],
    publishes: &[ARM_COMMAND, NODE_READY, NODE_STATUS],
};

/// How the arm controller behaves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmConfig {
    /// Re-aim when the person is more than this far off the optical axis, degrees
    /// (default 6, range 0.5–45).
    pub reaim_deg: f64,
    /// Assumed standing height of a person, m, for the distance from the box height
    /// (default 1.7).
    pub person_height: f64,
    /// Nod amplitude of the greeting (joint 5), rad (default 0.35, range 0–1).
    pub nod: f64,
    /// Whether to greet at all (default true).
    pub greet: bool,
}

impl Default for ArmConfig {
    fn default() -> Self {
        Self {
            reaim_deg: 6.0,
            person_height: 1.7,
            nod: 0.35,
            greet: true,
        }
    }
}

impl ArmConfig {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<()> {
        if !(0.0..=1.0).contains(&self.nod) {
            return Err(Error::invalid(
                "--nod",
                format!("{} rad; expected 0–1", self.nod),
            ));
        }
        if !(0.5..=45.0).contains(&self.reaim_deg) {
            return Err(Error::invalid(
                "--reaim-deg",
                format!("{} degrees; expected 0.5–45", self.reaim_deg),
            ));
        }
        if !(self.person_height.is_finite() && self.person_height > 0.5) {
            return Err(Error::invalid(
                "person height",
                format!("{} m; expected more than 0.5", self.person_height),
            ));
        }
        Ok(())
    }
}

/// Where a greeting is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum GreetPhase {
    /// Turning the camera to the person.
    Orient,
    /// Nodding down.
    NodDown,
    /// Nodding back up.
    NodUp,
    /// Done.
    Done,
}

/// A greeting under way: whom, where, since which frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Greeting {
    track: u32,
    phase: GreetPhase,
    since: u64,
}

/// The arm controller's logic, driven frame by frame without any bus.
#[derive(Debug)]
pub struct ArmController {
    config: ArmConfig,
    model: RobotModel,
    attended: Option<u32>,
    greeting: Option<Greeting>,
}

impl ArmController {
    /// A controller for the embedded MyCobot 320.
    pub fn new(config: ArmConfig) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            config,
            model: RobotModel::mycobot_320()?,
            attended: None,
            greeting: None,
        })
    }

    /// Forgets the attended person and any greeting (a new case).
    pub fn reset(&mut self) {
        self.attended = None;
        self.greeting = None;
    }

    /// The command for one frame: `intent` with the same frame's camera and arm state (without
    /// either, the arm stays idle).
    pub fn step(
        &mut self,
        intent: &IntentMessage,
        camera: Option<&CameraInfo>,
        arm: Option<&ArmState>,
    ) -> ArmCommand {
        let mut command = ArmCommand {
            version: WIRE_VERSION,
            frame: intent.frame,
            behaviour: Behaviour::Idle,
            targets: None,
            track_id: None,
        };
        let (Some(camera), Some(arm)) = (camera, arm) else {
            return command;
        };
        let frame = intent.frame;
        if self.greeting.is_none()
            && self.config.greet
            && let Some(track) = intent.tracks.iter().find(|t| t.decided)
        {
            self.greeting = Some(Greeting {
                track: track.track_id,
                phase: GreetPhase::Orient,
                since: frame,
            });
        }
        if self.greeting.is_none() {
            // Warm-up frames have no probability yet: they rank as 0.
            self.attended = intent
                .tracks
                .iter()
                .max_by(|a, b| {
                    a.probability
                        .unwrap_or(0.0)
                        .total_cmp(&b.probability.unwrap_or(0.0))
                })
                .map(|t| t.track_id);
        }
        let focus = self.greeting.map(|g| g.track).or(self.attended);
        let track = focus.and_then(|id| intent.tracks.iter().find(|t| t.track_id == id));
        command.track_id = focus;
        match (self.greeting, track) {
            (Some(greeting), _) => {
                command.behaviour = Behaviour::Greet;
                let settled = !arm.moving && frame > greeting.since + 1;
                let next = match greeting.phase {
                    GreetPhase::Orient if frame == greeting.since => {
                        command.targets = track.and_then(|t| self.aim(camera, arm, t));
                        // Nothing to aim at: go straight to the nod.
                        command.targets.is_none().then_some(GreetPhase::NodDown)
                    }
                    GreetPhase::Orient => settled.then_some(GreetPhase::NodDown),
                    GreetPhase::NodDown | GreetPhase::NodUp if !settled => None,
                    GreetPhase::NodDown => Some(GreetPhase::NodUp),
                    GreetPhase::NodUp => Some(GreetPhase::Done),
                    GreetPhase::Done => None,
                };
                if let Some(next) = next {
                    let mut q = arm.joints.clone();
                    let nod = match next {
                        GreetPhase::NodDown => Some(self.config.nod),
                        GreetPhase::NodUp => Some(-self.config.nod),
                        GreetPhase::Orient | GreetPhase::Done => None,
                    };
                    if let (Some(nod), Some(wrist)) = (nod, q.get_mut(4)) {
                        *wrist += nod;
                        command.targets = Some(q);
                    }
                    self.greeting = Some(Greeting {
                        phase: next,
                        since: frame,
                        ..greeting
                    });
                }
                if greeting.phase == GreetPhase::Done {
                    command.behaviour = Behaviour::Greeted;
                }
            }
            (None, Some(track)) => {
                command.behaviour = Behaviour::Track;
                if !arm.moving {
                    command.targets = self.aim(camera, arm, track);
                }
            }
            (None, None) => {}
        }
        command
    }

    /// Joint targets that centre `track`'s head in the image, or `None` when it is already
    /// within the re-aim angle (or out of reach).
    fn aim(&self, camera: &CameraInfo, arm: &ArmState, track: &TrackIntent) -> Option<Vec<f64>> {
        let [x, y, w, h] = track.bbox.map(f64::from);
        if h < 4.0 || w < 2.0 {
            return None;
        }
        let (u, v) = (x + w / 2.0, y + 0.1 * h);
        let z = (camera.fy * self.config.person_height / h).clamp(0.8, 10.0);
        let ray = Vector3::new(
            (u - camera.cx) / camera.fx,
            (v - camera.cy) / camera.fy,
            1.0,
        )
        .normalize();
        let angle = ray.z.clamp(-1.0, 1.0).acos().to_degrees();
        if angle < self.config.reaim_deg {
            return None;
        }
        let [qx, qy, qz, qw] = camera.rotation;
        let rotation = UnitQuaternion::from_quaternion(Quaternion::new(qw, qx, qy, qz));
        let in_camera = ray * (z / ray.z.max(0.1));
        let t = Vector3::from(camera.translation);
        let target = Point3::from(t + rotation * in_camera);
        self.model
            .look_at(
                MYCOBOT_CAMERA_LINK,
                &target,
                &arm.joints,
                &LookAtOptions::default(),
            )
            .ok()
    }
}

/// Starts the arm controller (thread `arm`).
pub fn spawn_arm(context: NodeContext, config: ArmConfig) -> Result<JoinHandle<Result<()>>> {
    let link = Link::new(context, PARTICIPANT);
    spawn_named("arm", move || {
        let subscribed = ArmController::new(config).and_then(|controller| {
            Ok((
                controller,
                link.subscribe(CAMERA_INFO)?,
                link.subscribe(ARM_STATE)?,
            ))
        });
        let (controller, info_sub, state_sub) = match subscribed {
            Ok(parts) => parts,
            Err(error) => return serve_failed(&link, error),
        };
        let controller = std::cell::RefCell::new(controller);
        let mut camera: Option<CameraInfo> = None;
        let mut arm: Option<ArmState> = None;
        let reset = std::cell::Cell::new(false);
        serve(
            &link,
            INTENT_STATE,
            || {
                // A new case: drop the previous case's camera and arm states (its frame
                // numbers would shadow the new ones, and an undrained queue blocks the sim).
                while let Ok(Some(_)) = info_sub.try_recv() {}
                while let Ok(Some(_)) = state_sub.try_recv() {}
                reset.set(true);
            },
            |bytes| {
                if reset.replace(false) {
                    controller.borrow_mut().reset();
                    camera = None;
                    arm = None;
                }
                let intent: IntentMessage = decode(INTENT_STATE, bytes)?;
                link.mark(Point::ArmStart, intent.frame);
                // Lockstep determinism: act on this frame's camera and arm state, not on
                // whichever arrived last (the sim sends both before the frame's image).
                let deadline = Instant::now() + Duration::from_secs(5);
                while camera.as_ref().is_none_or(|c| c.frame != intent.frame)
                    && Instant::now() < deadline
                {
                    if let Ok(Some(s)) = info_sub.recv_timeout(Duration::from_millis(20)) {
                        camera = decode(CAMERA_INFO, &s.payload().to_bytes()).ok();
                    }
                }
                while arm.as_ref().is_none_or(|a| a.frame != intent.frame)
                    && Instant::now() < deadline
                {
                    if let Ok(Some(s)) = state_sub.recv_timeout(Duration::from_millis(20)) {
                        arm = decode(ARM_STATE, &s.payload().to_bytes()).ok();
                    }
                }
                let command = controller
                    .borrow_mut()
                    .step(&intent, camera.as_ref(), arm.as_ref());
                link.put_json(ARM_COMMAND, &command)?;
                link.mark(Point::ArmPublished, intent.frame);
                Ok(())
            },
        )
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// A camera 1 m up looking down +x (optical z = world x), 640×480.
    fn camera(frame: u64) -> CameraInfo {
        // Optical frame: z forward = world +x, x right = world −y, y down = world −z.
        let rotation = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::new(
            0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 0.0, -1.0, 0.0,
        ));
        let q = UnitQuaternion::from_rotation_matrix(&rotation);
        CameraInfo {
            version: WIRE_VERSION,
            frame,
            width: 640,
            height: 480,
            fx: 500.0,
            fy: 500.0,
            cx: 320.0,
            cy: 240.0,
            translation: [0.0, 0.0, 1.0],
            rotation: [q.i, q.j, q.k, q.w],
        }
    }

    fn arm(frame: u64, moving: bool) -> ArmState {
        ArmState {
            version: WIRE_VERSION,
            frame,
            time: frame as f64 / 15.0,
            joints: vec![0.0, -0.6, 1.2, 0.9, 0.0, 0.0],
            moving,
            links: Vec::new(),
        }
    }

    fn track(id: u32, probability: Option<f64>, decided: bool, x: f32) -> TrackIntent {
        TrackIntent {
            track_id: id,
            probability,
            run: 0,
            decided,
            first_decision: decided,
            bbox: [x, 220.0, 60.0, 200.0],
        }
    }

    fn intent(frame: u64, tracks: Vec<TrackIntent>) -> IntentMessage {
        IntentMessage {
            version: WIRE_VERSION,
            frame,
            tau: 0.5,
            k_run: 7,
            tracks,
        }
    }

    #[test]
    fn without_camera_or_arm_state_the_arm_stays_idle() {
        let mut controller = ArmController::new(ArmConfig::default()).unwrap();
        let message = intent(0, vec![track(1, Some(0.9), true, 300.0)]);
        let command = controller.step(&message, None, Some(&arm(0, false)));
        assert_eq!(command.behaviour, Behaviour::Idle);
        assert_eq!((command.targets, command.track_id), (None, None));
        // Nothing to attend to either.
        let command = controller.step(&intent(1, vec![]), Some(&camera(1)), Some(&arm(1, false)));
        assert_eq!(command.behaviour, Behaviour::Idle);
    }

    #[test]
    fn it_tracks_the_most_likely_person_and_reaims_only_when_off_axis() {
        let mut controller = ArmController::new(ArmConfig::default()).unwrap();
        // Track 2 is likelier but sits at the image centre: no re-aim needed.
        let message = intent(
            0,
            vec![
                track(1, Some(0.2), false, 40.0),
                track(2, Some(0.4), false, 290.0),
            ],
        );
        let command = controller.step(&message, Some(&camera(0)), Some(&arm(0, false)));
        assert_eq!(command.behaviour, Behaviour::Track);
        assert_eq!(command.track_id, Some(2));
        assert_eq!(command.targets, None);
        // Now track 1 (far left) is likelier: the arm turns to it, unless it is still moving.
        let message = intent(
            1,
            vec![
                track(1, Some(0.45), false, 40.0),
                track(2, Some(0.4), false, 290.0),
            ],
        );
        let moving = controller.step(&message, Some(&camera(1)), Some(&arm(1, true)));
        assert_eq!((moving.track_id, moving.targets.clone()), (Some(1), None));
        let command = controller.step(&message, Some(&camera(1)), Some(&arm(1, false)));
        let targets = command.targets.unwrap();
        // Person on the image's left = world +y: joint 1 turns positive.
        assert!(targets[0] > 0.05, "{targets:?}");
    }

    #[test]
    fn a_decision_starts_a_greeting_that_orients_nods_and_ends() {
        let config = ArmConfig::default();
        let mut controller = ArmController::new(config).unwrap();
        let decided = |f: u64| {
            intent(
                f,
                vec![
                    track(3, Some(0.2), false, 300.0),
                    track(7, Some(0.9), true, 40.0),
                ],
            )
        };
        // Frame 10: the decision on track 7; the arm turns toward it.
        let c = controller.step(&decided(10), Some(&camera(10)), Some(&arm(10, false)));
        assert_eq!((c.behaviour, c.track_id), (Behaviour::Greet, Some(7)));
        assert!(c.targets.is_some());
        // While it turns: no new target.
        let c = controller.step(&decided(11), Some(&camera(11)), Some(&arm(11, true)));
        assert_eq!((c.behaviour, c.targets), (Behaviour::Greet, None));
        // Settled: nod down by `nod` on joint 5.
        let c = controller.step(&decided(12), Some(&camera(12)), Some(&arm(12, false)));
        let down = c.targets.unwrap();
        assert!((down[4] - config.nod).abs() < 1e-12, "{down:?}");
        // One frame later the arm has not settled (since + 1): wait.
        let c = controller.step(&decided(13), Some(&camera(13)), Some(&arm(13, false)));
        assert_eq!(c.targets, None);
        // Then nod up, then done: greeted, staying with track 7 even if another decides.
        let c = controller.step(&decided(14), Some(&camera(14)), Some(&arm(14, false)));
        assert!((c.targets.unwrap()[4] + config.nod).abs() < 1e-12);
        let c = controller.step(&decided(16), Some(&camera(16)), Some(&arm(16, false)));
        assert_eq!(c.behaviour, Behaviour::Greet);
        let other = intent(18, vec![track(3, Some(0.9), true, 300.0)]);
        let c = controller.step(&other, Some(&camera(18)), Some(&arm(18, false)));
        assert_eq!((c.behaviour, c.track_id), (Behaviour::Greeted, Some(7)));
        // A new case forgets it.
        controller.reset();
        let c = controller.step(&other, Some(&camera(0)), Some(&arm(0, false)));
        assert_eq!((c.behaviour, c.track_id), (Behaviour::Greet, Some(3)));
    }

    #[test]
    fn no_greeting_when_disabled_and_bad_settings_are_refused() {
        let mut controller = ArmController::new(ArmConfig {
            greet: false,
            ..ArmConfig::default()
        })
        .unwrap();
        let message = intent(0, vec![track(1, Some(0.9), true, 300.0)]);
        let c = controller.step(&message, Some(&camera(0)), Some(&arm(0, false)));
        assert_eq!(c.behaviour, Behaviour::Track);
        for bad in [
            ArmConfig {
                nod: 2.0,
                ..ArmConfig::default()
            },
            ArmConfig {
                reaim_deg: 0.1,
                ..ArmConfig::default()
            },
        ] {
            assert!(ArmController::new(bad).is_err());
        }
        let behaviour = serde_json::to_string(&Behaviour::Greeted).unwrap();
        assert_eq!(behaviour, "\"greeted\"");
    }
}
