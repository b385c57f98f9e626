//! The nodes that process frames: perception, intent and the arm controller. Each is a thin
//! adapter from a library API to topics; it runs in its own thread on a Zenoh session (shared
//! in-process by default, or its own process with `hri-bench node`). A node ends on
//! `run/control` `stop` or when its stop flag is set, and reports errors on `node/status`.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use anyhow::Context;
use hri_intent::{DetectorConfig, IntentStream, OnlineDetector, TrainedModel};
use hri_perception::{Frame, FramePoses, Perception, PerceptionConfig, PersonStage};
use hri_robot::{LookAtOptions, MYCOBOT_CAMERA_LINK, RobotModel};
use nalgebra::{Point3, Quaternion, UnitQuaternion, Vector3};
use zenoh::Wait;

use crate::topics::{
    self, ARM_COMMAND, ARM_STATE, ArmCommand, ArmState, CAMERA_IMAGE, CAMERA_INFO, CameraInfo,
    Control, INTENT_STATE, IntentMessage, NODE_READY, NODE_STATUS, NodeReady, NodeStatus,
    PERCEPTION_PEOPLE, PeopleMessage, RUN_CONTROL, TrackIntent, WIRE_VERSION,
};

/// Names accepted by `hri-bench node`.
pub const NODE_NAMES: [&str; 3] = ["perception", "intent", "arm"];

/// What every node needs to run.
#[derive(Clone)]
pub struct NodeContext {
    /// The session.
    pub session: zenoh::Session,
    /// Run id (key prefix).
    pub run: String,
    /// Set to end the node.
    pub stop: Arc<AtomicBool>,
}

impl NodeContext {
    fn key(&self, topic: &str) -> String {
        topics::key(&self.run, topic)
    }

    fn put(&self, topic: &str, payload: Vec<u8>) -> anyhow::Result<()> {
        self.session
            .put(self.key(topic), payload)
            .wait()
            .map_err(|e| anyhow::anyhow!("zenoh put on {topic}: {e}"))
    }

    fn put_json<T: serde::Serialize>(&self, topic: &str, message: &T) -> anyhow::Result<()> {
        self.put(topic, serde_json::to_vec(message)?)
    }

    fn report(&self, node: &str, error: &anyhow::Error) {
        let status = NodeStatus {
            node: node.to_owned(),
            error: format!("{error:#}"),
        };
        let _ = self.put_json(NODE_STATUS, &status);
    }
}

/// Runs `body` for each sample on `topic` until stopped; `on_start` on every `run/control`
/// start message.
fn serve(
    context: &NodeContext,
    node: &'static str,
    topic: &str,
    mut on_start: impl FnMut(),
    mut body: impl FnMut(&[u8]) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let subscriber = context
        .session
        .declare_subscriber(context.key(topic))
        .wait()
        .map_err(|e| anyhow::anyhow!("{node}: subscribing to {topic}: {e}"))?;
    let control = context
        .session
        .declare_subscriber(context.key(RUN_CONTROL))
        .wait()
        .map_err(|e| anyhow::anyhow!("{node}: subscribing to run/control: {e}"))?;
    // The runner repeats `start` until every node answers: reset once per case label.
    let mut current_case: Option<String> = None;
    while !context.stop.load(Ordering::Relaxed) {
        while let Ok(Some(sample)) = control.try_recv() {
            match serde_json::from_slice::<Control>(&sample.payload().to_bytes()) {
                Ok(Control::Start { case }) => {
                    if current_case.as_deref() != Some(case.as_str()) {
                        on_start();
                        current_case = Some(case.clone());
                    }
                    context.put_json(
                        NODE_READY,
                        &NodeReady {
                            node: node.to_owned(),
                            case,
                        },
                    )?;
                }
                Ok(Control::Stop) => return Ok(()),
                Err(e) => log::warn!("{node}: bad run/control message: {e}"),
            }
        }
        let Ok(Some(sample)) = subscriber.recv_timeout(Duration::from_millis(50)) else {
            continue;
        };
        if let Err(error) = body(&sample.payload().to_bytes()) {
            context.report(node, &error);
            return Err(error);
        }
    }
    Ok(())
}

/// What the perception node's pose thread hands its person thread, in frame order.
enum PersonWork {
    /// A new case: forget the tracks.
    Reset,
    /// A frame and its poses.
    Frame {
        header: topics::FrameHeader,
        frame: Frame,
        poses: FramePoses,
    },
}

/// Perception node: `camera/image` → `perception/people`.
///
/// Two threads: one runs the pose network, the other faces, emotion, features and tracking,
/// so that when frames queue up (a pipelined lockstep, real time) the pose network already
/// works on frame k + 1 while the person stage finishes frame k. Each frame's message is the
/// same as from one thread: the person stage sees the frames in order.
pub fn spawn_perception(
    context: NodeContext,
    config: PerceptionConfig,
) -> JoinHandle<anyhow::Result<()>> {
    std::thread::spawn(move || {
        let (mut pose_stage, person_stage) = match Perception::new(&config) {
            Ok(p) => p.into_stages(),
            Err(e) => {
                let error = anyhow::Error::new(e);
                context.report("perception", &error);
                return Err(error);
            }
        };
        // Two frames queued at most: the pose thread never runs far ahead of the sim.
        let (work, queue) = std::sync::mpsc::sync_channel::<PersonWork>(2);
        let person_thread = spawn_person_stage(context.clone(), person_stage, queue);
        let served = serve(
            &context,
            "perception",
            CAMERA_IMAGE,
            || {
                // A closed queue means the person thread failed; the next frame reports it.
                let _ = work.send(PersonWork::Reset);
            },
            |bytes| {
                let (header, rgb) = topics::decode_frame(bytes)?;
                let frame = Frame::from_rgb(header.width, header.height, rgb.to_vec())?;
                let poses = pose_stage.estimate(&frame)?;
                if work
                    .send(PersonWork::Frame {
                        header,
                        frame,
                        poses,
                    })
                    .is_err()
                {
                    anyhow::bail!("perception: the person stage (faces, emotion) stopped");
                }
                Ok(())
            },
        );
        drop(work);
        let person_result = person_thread
            .join()
            .unwrap_or_else(|_| Err(anyhow::anyhow!("perception: the person stage panicked")));
        // The person stage's own error says more than the pose thread's "it stopped".
        person_result.and(served)
    })
}

/// The perception node's second thread: faces, emotion, features, tracks; publishes.
fn spawn_person_stage(
    context: NodeContext,
    mut stage: PersonStage,
    queue: std::sync::mpsc::Receiver<PersonWork>,
) -> JoinHandle<anyhow::Result<()>> {
    std::thread::spawn(move || {
        for work in queue {
            let (header, frame, poses) = match work {
                PersonWork::Reset => {
                    stage.reset();
                    continue;
                }
                PersonWork::Frame {
                    header,
                    frame,
                    poses,
                } => (header, frame, poses),
            };
            let published = stage
                .process(&frame, poses)
                .map_err(anyhow::Error::new)
                .and_then(|(people, timings)| {
                    context.put_json(
                        PERCEPTION_PEOPLE,
                        &PeopleMessage {
                            version: WIRE_VERSION,
                            frame: header.frame,
                            time_ns: header.time_ns,
                            people,
                            timings,
                        },
                    )
                });
            if let Err(error) = published {
                context.report("perception", &error);
                return Err(error);
            }
        }
        Ok(())
    })
}

/// The model an intent node runs: a burn model folder, or an ONNX file (`*.onnx`).
enum IntentBackend {
    Burn(Box<TrainedModel>),
    Onnx(crate::onnx_intent::OnnxIntent),
}

enum TrackStream {
    Burn(IntentStream),
    Onnx(crate::onnx_intent::OnnxStream),
}

/// One track's model stream, detector and age.
struct TrackState {
    stream: TrackStream,
    detector: OnlineDetector,
    /// Frames seen so far.
    frames: usize,
}

/// Per-track intent state: the model (a burn folder or an `*.onnx` file), one stream and one
/// online detector per track id. The intent node and `replay` share it.
///
/// A frame's probability is the model's output for the window of T frames ending at it, as in
/// the paper, so a track's first T − 1 frames have none: they are reported as probability 0
/// and never count toward a decision (a person seen for a moment gives the model too little
/// motion to read, and it would otherwise guess from a single stance).
pub struct IntentTracks {
    backend: IntentBackend,
    detector: DetectorConfig,
    tracks: BTreeMap<u32, TrackState>,
}

impl IntentTracks {
    /// Loads the model at `path`.
    pub fn load(path: &std::path::Path, detector: DetectorConfig) -> anyhow::Result<Self> {
        detector.validate()?;
        let backend = if path.extension().is_some_and(|e| e == "onnx") {
            IntentBackend::Onnx(crate::onnx_intent::OnnxIntent::load(path)?)
        } else {
            IntentBackend::Burn(Box::new(
                TrainedModel::load(path)
                    .with_context(|| format!("intent model {}", path.display()))?,
            ))
        };
        Ok(Self {
            backend,
            detector,
            tracks: BTreeMap::new(),
        })
    }

    /// Forgets every track (a new case).
    pub fn reset(&mut self) {
        self.tracks.clear();
    }

    /// One frame's people in, one intent state per person out.
    pub fn update(
        &mut self,
        people: &[hri_perception::PersonObservation],
    ) -> anyhow::Result<Vec<TrackIntent>> {
        let mut out = Vec::with_capacity(people.len());
        for person in people {
            let track = match self.tracks.entry(person.track_id) {
                std::collections::btree_map::Entry::Occupied(e) => e.into_mut(),
                std::collections::btree_map::Entry::Vacant(e) => {
                    let stream = match &self.backend {
                        IntentBackend::Burn(model) => TrackStream::Burn(IntentStream::new(model)),
                        IntentBackend::Onnx(_) => {
                            TrackStream::Onnx(crate::onnx_intent::OnnxStream::default())
                        }
                    };
                    e.insert(TrackState {
                        stream,
                        detector: OnlineDetector::new(self.detector)?,
                        frames: 0,
                    })
                }
            };
            track.frames += 1;
            let model_probability = match (&mut self.backend, &mut track.stream) {
                (IntentBackend::Burn(model), TrackStream::Burn(s)) => {
                    f64::from(s.push(model, &person.features)?)
                }
                (IntentBackend::Onnx(model), TrackStream::Onnx(s)) => {
                    s.push(model, &person.features)?
                }
                _ => anyhow::bail!("intent: stream and model kinds differ"),
            };
            let probability = if track.frames >= self.detector.window {
                model_probability
            } else {
                0.0
            };
            let state = track.detector.update(probability);
            out.push(TrackIntent {
                track_id: person.track_id,
                probability,
                run: state.run,
                decided: state.decided,
                onset: state.onset,
                bbox: person.bbox,
            });
        }
        Ok(out)
    }
}

/// Intent node: `perception/people` → `intent/state`, one stream and detector per track.
pub fn spawn_intent(
    context: NodeContext,
    model_path: PathBuf,
    detector: DetectorConfig,
) -> JoinHandle<anyhow::Result<()>> {
    std::thread::spawn(move || {
        let tracks = match IntentTracks::load(&model_path, detector) {
            Ok(t) => std::cell::RefCell::new(t),
            Err(error) => {
                context.report("intent", &error);
                return Err(error);
            }
        };
        let ctx = context.clone();
        serve(
            &context,
            "intent",
            PERCEPTION_PEOPLE,
            || tracks.borrow_mut().reset(),
            |bytes| {
                let message: PeopleMessage =
                    serde_json::from_slice(bytes).context("perception/people: bad JSON")?;
                let out = tracks.borrow_mut().update(&message.people)?;
                ctx.put_json(
                    INTENT_STATE,
                    &IntentMessage {
                        version: WIRE_VERSION,
                        frame: message.frame,
                        tau: detector.tau,
                        k_run: detector.k_run,
                        tracks: out,
                    },
                )
            },
        )
    })
}

/// How the arm controller behaves.
#[derive(Debug, Clone, Copy)]
pub struct ArmBehaviour {
    /// Re-aim when the person is more than this far off the optical axis, degrees.
    pub reaim_deg: f64,
    /// Assumed standing height of a person, m (for the distance from the box height).
    pub person_height: f64,
    /// Nod amplitude of the greeting (joint 5), rad.
    pub nod: f64,
    /// Whether to greet at all.
    pub greet: bool,
}

impl Default for ArmBehaviour {
    fn default() -> Self {
        Self {
            reaim_deg: 6.0,
            person_height: 1.7,
            nod: 0.35,
            greet: true,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Greeting {
    Orient,
    NodDown,
    NodUp,
    Done,
}

/// Arm controller: keeps the camera on the person of interest; on a decision, orients toward
/// them and nods. `intent/state` (+ latest `perception/people`, `camera/info`, `arm/state`)
/// → `arm/command`, one per frame.
pub fn spawn_arm(context: NodeContext, behaviour: ArmBehaviour) -> JoinHandle<anyhow::Result<()>> {
    std::thread::spawn(move || {
        let model = match RobotModel::mycobot_320() {
            Ok(m) => m,
            Err(e) => {
                let error = anyhow::Error::new(e);
                context.report("arm", &error);
                return Err(error);
            }
        };
        let info_sub = context
            .session
            .declare_subscriber(context.key(CAMERA_INFO))
            .wait();
        let state_sub = context
            .session
            .declare_subscriber(context.key(ARM_STATE))
            .wait();
        let (Ok(info_sub), Ok(state_sub)) = (info_sub, state_sub) else {
            let error = anyhow::anyhow!("arm: cannot subscribe to camera/info and arm/state");
            context.report("arm", &error);
            return Err(error);
        };
        let mut info: Option<CameraInfo> = None;
        let mut arm: Option<ArmState> = None;
        let mut attended: Option<u32> = None;
        let mut greeting: Option<(u32, Greeting, u64)> = None;
        let ctx = context.clone();
        let reset = std::cell::Cell::new(false);
        serve(
            &context,
            "arm",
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
                    attended = None;
                    greeting = None;
                    info = None;
                    arm = None;
                }
                let message: IntentMessage =
                    serde_json::from_slice(bytes).context("intent/state: bad JSON")?;
                // Lockstep determinism: act on this frame's camera and arm state, not on
                // whichever arrived last (the sim sends both before the frame's image).
                let deadline = std::time::Instant::now() + Duration::from_secs(5);
                while info.as_ref().is_none_or(|i| i.frame != message.frame)
                    && std::time::Instant::now() < deadline
                {
                    if let Ok(Some(s)) = info_sub.recv_timeout(Duration::from_millis(20)) {
                        info = serde_json::from_slice(&s.payload().to_bytes()).ok();
                    }
                }
                while arm.as_ref().is_none_or(|a| a.frame != message.frame)
                    && std::time::Instant::now() < deadline
                {
                    if let Ok(Some(s)) = state_sub.recv_timeout(Duration::from_millis(20)) {
                        arm = serde_json::from_slice(&s.payload().to_bytes()).ok();
                    }
                }
                let mut command = ArmCommand {
                    version: WIRE_VERSION,
                    frame: message.frame,
                    behaviour: "idle".to_owned(),
                    targets: None,
                    track_id: None,
                };
                if let (Some(info), Some(arm)) = (&info, &arm) {
                    if greeting.is_none()
                        && behaviour.greet
                        && let Some(track) = message.tracks.iter().find(|t| t.decided)
                    {
                        greeting = Some((track.track_id, Greeting::Orient, message.frame));
                    }
                    if greeting.is_none() {
                        attended = message
                            .tracks
                            .iter()
                            .max_by(|a, b| a.probability.total_cmp(&b.probability))
                            .map(|t| t.track_id);
                    }
                    let focus = greeting.map(|g| g.0).or(attended);
                    let track =
                        focus.and_then(|id| message.tracks.iter().find(|t| t.track_id == id));
                    command.track_id = focus;
                    match (greeting, track) {
                        (Some((id, phase, since)), _) => {
                            command.behaviour = "greet".to_owned();
                            let settled = !arm.moving && message.frame > since + 1;
                            let next = match phase {
                                Greeting::Orient => {
                                    if message.frame == since {
                                        command.targets = track
                                            .and_then(|t| aim(&model, info, arm, t, &behaviour));
                                        // Nothing to aim at: go straight to the nod.
                                        if command.targets.is_none() {
                                            Some(Greeting::NodDown)
                                        } else {
                                            None
                                        }
                                    } else if settled {
                                        Some(Greeting::NodDown)
                                    } else {
                                        None
                                    }
                                }
                                Greeting::NodDown | Greeting::NodUp if !settled => None,
                                Greeting::NodDown => Some(Greeting::NodUp),
                                Greeting::NodUp => Some(Greeting::Done),
                                Greeting::Done => None,
                            };
                            if let Some(next) = next {
                                let mut q = arm.joints.clone();
                                match next {
                                    Greeting::NodDown => q[4] += behaviour.nod,
                                    Greeting::NodUp => q[4] -= behaviour.nod,
                                    _ => {}
                                }
                                if matches!(next, Greeting::NodDown | Greeting::NodUp) {
                                    command.targets = Some(q);
                                }
                                greeting = Some((id, next, message.frame));
                            }
                            if phase == Greeting::Done {
                                command.behaviour = "greeted".to_owned();
                            }
                        }
                        (None, Some(track)) => {
                            command.behaviour = "track".to_owned();
                            if !arm.moving {
                                command.targets = aim(&model, info, arm, track, &behaviour);
                            }
                        }
                        (None, None) => {}
                    }
                }
                ctx.put_json(ARM_COMMAND, &command)
            },
        )
    })
}

/// Joint targets that centre `track`'s head in the image, or `None` when it is already within
/// the re-aim angle.
fn aim(
    model: &RobotModel,
    info: &CameraInfo,
    arm: &ArmState,
    track: &TrackIntent,
    behaviour: &ArmBehaviour,
) -> Option<Vec<f64>> {
    let [x, y, w, h] = track.bbox.map(f64::from);
    if h < 4.0 || w < 2.0 {
        return None;
    }
    let (u, v) = (x + w / 2.0, y + 0.1 * h);
    let z = (info.fy * behaviour.person_height / h).clamp(0.8, 10.0);
    let ray = Vector3::new((u - info.cx) / info.fx, (v - info.cy) / info.fy, 1.0).normalize();
    let angle = ray.z.clamp(-1.0, 1.0).acos().to_degrees();
    if angle < behaviour.reaim_deg {
        return None;
    }
    let [qx, qy, qz, qw] = info.rotation;
    let rotation = UnitQuaternion::from_quaternion(Quaternion::new(qw, qx, qy, qz));
    let in_camera = ray * (z / ray.z.max(0.1));
    let t = Vector3::from(info.translation);
    let target = Point3::from(t + rotation * in_camera);
    model
        .look_at(
            MYCOBOT_CAMERA_LINK,
            &target,
            &arm.joints,
            &LookAtOptions::default(),
        )
        .ok()
}
