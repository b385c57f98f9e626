//! Runs scenario cases through the nodes over Zenoh. Lockstep (default): the sim publishes
//! frame k and advances only when the arm command for frame k − L has arrived, L the pipeline
//! latency in frames (0 by default: frame k's own command), or a timeout, which fails the case
//! and names the node that did not answer. Real time: the sim is paced by the
//! wall clock and applies whatever command arrived last; latencies are measured.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context;
use hri_scenarios::Case;
use hri_sim::human::HumanAssets;
use nalgebra::UnitQuaternion;
use zenoh::Wait;

use crate::score::{FrameRecord, ScenarioScore, score_case};
use crate::topics::{
    self, ARM_COMMAND, ARM_STATE, ArmCommand, ArmState, CAMERA_IMAGE, CAMERA_INFO, CameraInfo,
    Control, FrameHeader, INTENT_STATE, IntentMessage, NODE_READY, NODE_STATUS, NodeReady,
    NodeStatus, PERCEPTION_PEOPLE, RUN_CASE, RUN_CONTROL, TRUTH_PEOPLE, TruthMessage, WIRE_VERSION,
};
use crate::trace::Trace;
use crate::world::World;

/// Lockstep or real time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// Deterministic: the sim waits for each frame's answers.
    Lockstep,
    /// Paced by the wall clock; the pipeline runs asynchronously.
    Realtime,
}

/// Set by Ctrl-C: the runner stops at the next frame and writes what it has.
pub static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// A runner on one session.
pub struct Runner {
    /// The session.
    pub session: zenoh::Session,
    /// Run id.
    pub run: String,
    /// Mode.
    pub mode: Mode,
    /// How long to wait for a node's answer to one frame.
    pub timeout: Duration,
    /// Extra processing latency of the pipeline in sim frames (emulates a slower robot).
    pub latency_frames: u64,
    cases_started: std::sync::atomic::AtomicU64,
    /// The renderer of the previous case, reused by the next.
    renderer: std::sync::Mutex<Option<hri_sim::Renderer>>,
    subscriber:
        zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
}

/// Result of one case.
pub struct CaseRun {
    /// Score.
    pub score: ScenarioScore,
    /// Real-time mode: image → intent state latencies, ms.
    pub latencies_ms: Vec<f64>,
}

impl Runner {
    /// Subscribes to everything of run `run`.
    pub fn new(
        session: zenoh::Session,
        run: &str,
        mode: Mode,
        timeout: Duration,
    ) -> anyhow::Result<Self> {
        let subscriber = session
            .declare_subscriber(format!("hri/{run}/**"))
            .wait()
            .map_err(|e| anyhow::anyhow!("subscribing to hri/{run}/**: {e}"))?;
        Ok(Self {
            session,
            run: run.to_owned(),
            mode,
            timeout,
            latency_frames: 0,
            cases_started: std::sync::atomic::AtomicU64::new(0),
            renderer: std::sync::Mutex::new(None),
            subscriber,
        })
    }

    fn put(&self, topic: &str, payload: Vec<u8>) -> anyhow::Result<()> {
        self.session
            .put(topics::key(&self.run, topic), payload)
            .wait()
            .map_err(|e| anyhow::anyhow!("zenoh put on {topic}: {e}"))
    }

    /// Tells the nodes to stop.
    pub fn stop_nodes(&self) -> anyhow::Result<()> {
        self.put(RUN_CONTROL, serde_json::to_vec(&Control::Stop)?)
    }

    /// Sends `start` until every node has answered `node/ready` for `case`; returns the reason
    /// when one does not answer within the timeout (or reports an error).
    fn start_nodes(&self, case: &str) -> anyhow::Result<Option<String>> {
        let deadline = Instant::now() + self.timeout;
        let mut ready: Vec<String> = Vec::new();
        let start = serde_json::to_vec(&Control::Start {
            case: case.to_owned(),
        })?;
        let prefix = format!("hri/{}/", self.run);
        let mut next_send = Instant::now();
        while ready.len() < crate::nodes::NODE_NAMES.len() {
            let now = Instant::now();
            if now >= deadline {
                let missing: Vec<&str> = crate::nodes::NODE_NAMES
                    .iter()
                    .copied()
                    .filter(|n| !ready.iter().any(|r| r == n))
                    .collect();
                return Ok(Some(format!(
                    "{} node: not ready within {:.1} s (not running, or not on this bus and run id)",
                    missing.join(", "),
                    self.timeout.as_secs_f64()
                )));
            }
            if now >= next_send {
                self.put(RUN_CONTROL, start.clone())?;
                next_send = now + Duration::from_millis(250);
            }
            let wait = next_send
                .min(deadline)
                .saturating_duration_since(Instant::now());
            let Ok(Some(sample)) = self.subscriber.recv_timeout(wait) else {
                continue;
            };
            let key = sample.key_expr().as_str().to_owned();
            let topic = key.strip_prefix(&prefix).unwrap_or(&key);
            if topic == NODE_READY {
                let message: NodeReady = serde_json::from_slice(&sample.payload().to_bytes())?;
                if message.case == case && !ready.contains(&message.node) {
                    ready.push(message.node);
                }
            } else if topic == NODE_STATUS {
                let status: NodeStatus = serde_json::from_slice(&sample.payload().to_bytes())?;
                return Ok(Some(format!(
                    "{} node failed: {}",
                    status.node, status.error
                )));
            }
        }
        Ok(None)
    }

    /// Runs one case; `trace` records every message.
    pub fn run_case(
        &self,
        case: &Case,
        assets: &HumanAssets,
        mut trace: Option<&mut Trace>,
        progress: &indicatif::ProgressBar,
    ) -> anyhow::Result<CaseRun> {
        let started = Instant::now();
        let reused = self.renderer.lock().ok().and_then(|mut slot| slot.take());
        let renderer = match reused {
            Some(renderer) => renderer,
            None => hri_sim::Renderer::new()?,
        };
        let mut world = World::with_renderer(case, assets, Some(renderer))?;
        // Drain anything left from a previous case, then start the case on every node and wait
        // until each has answered (a node still loading its models would miss frame 0).
        while let Ok(Some(_)) = self.subscriber.try_recv() {}
        let label = format!(
            "{}@{}",
            case.name,
            self.cases_started.fetch_add(1, Ordering::Relaxed)
        );
        let mut failure: Option<String> = self.start_nodes(&label)?;
        // The case itself goes into the trace first, so `replay` can score the trace again.
        if let Some(trace) = trace.as_deref_mut() {
            trace.record(RUN_CASE, &serde_json::to_vec(case)?, 0)?;
        }
        let frames = world.frame_count();
        let period = world.frame_period();
        let mut records: Vec<FrameRecord> = Vec::with_capacity(frames as usize);
        let mut answers = Answers::default();
        let mut published_at: BTreeMap<u64, Instant> = BTreeMap::new();
        let mut latencies = Vec::new();
        let prefix = format!("hri/{}/", self.run);
        let wall_start = Instant::now();
        for k in 0..frames {
            if failure.is_some() {
                break;
            }
            if INTERRUPTED.load(Ordering::Relaxed) {
                failure = Some(format!("interrupted at frame {k}"));
                break;
            }
            let observation = world.observe()?;
            let time_ns = (observation.time * 1e9).round() as u64;
            self.publish_observation(k, &observation, &world)?;
            published_at.insert(k, Instant::now());
            let mut record = FrameRecord {
                frame: k,
                time: observation.time,
                truth: observation.truth,
                intent: None,
                command: None,
                arm_moving: observation.arm_moving,
                features: Vec::new(),
            };
            // The command decided on frame k − latency is applied now. In lockstep the sim waits
            // for exactly that frame's answers, so with a latency of L frames it renders the
            // next L frames while the nodes still work on this one (a pipeline, still
            // deterministic); with L = 0 it waits for frame k itself. In real time it waits for
            // the wall clock and applies whatever arrived last.
            let apply = k.checked_sub(self.latency_frames);
            let (until, deadline) = match self.mode {
                Mode::Lockstep => (apply, Instant::now() + self.timeout),
                Mode::Realtime => (
                    None,
                    wall_start + Duration::from_secs_f64((k + 1) as f64 * period),
                ),
            };
            // Lockstep, first L frames: nothing to wait for yet.
            let nothing_due = self.mode == Mode::Lockstep && until.is_none();
            if !nothing_due {
                failure = self.collect(
                    &mut answers,
                    until,
                    deadline,
                    &prefix,
                    time_ns,
                    trace.as_deref_mut(),
                    &published_at,
                    &mut latencies,
                )?;
            }
            if failure.is_some() {
                records.push(record);
                break;
            }
            let command = match self.mode {
                Mode::Lockstep => apply.and_then(|f| answers.commands.get(&f).cloned()),
                Mode::Realtime => {
                    record.intent = answers.intents.values().last().cloned();
                    answers.commands.values().last().cloned()
                }
            };
            if let Some(command) = &command {
                if let Some(targets) = &command.targets {
                    world.command_arm(targets)?;
                }
                if self.mode == Mode::Realtime {
                    answers.commands.retain(|f, _| *f > command.frame);
                }
            }
            record.command = command;
            records.push(record);
            world.advance_frame();
            progress.inc(1);
        }
        // The last frames' answers (all of them in lockstep) complete the records. In real
        // time the frames still in flight get their latency measured (on a loaded machine a
        // short case may otherwise end before any answer), and a node that stopped answering
        // fails the case here as in lockstep.
        if failure.is_none()
            && let Some(last) = records.last().map(|r| r.frame)
        {
            failure = self.collect(
                &mut answers,
                Some(last),
                Instant::now() + self.timeout,
                &prefix,
                records.last().map_or(0, |r| (r.time * 1e9).round() as u64),
                trace.as_deref_mut(),
                &published_at,
                &mut latencies,
            )?;
        }
        let loop_wall_s = wall_start.elapsed().as_secs_f64();
        for record in &mut records {
            if self.mode == Mode::Lockstep {
                record.intent = answers.intents.get(&record.frame).cloned();
                if record.command.is_none() {
                    record.command = answers.commands.get(&record.frame).cloned();
                }
            }
            if let Some(features) = answers.features.remove(&record.frame) {
                record.features = features;
            }
        }
        if let Some(trace) = trace {
            trace.flush()?;
        }
        if let Ok(mut slot) = self.renderer.lock() {
            *slot = world.into_renderer();
        }
        let mut score = score_case(case, &records, period, true);
        score.wall_s = started.elapsed().as_secs_f64();
        score.loop_wall_s = loop_wall_s;
        if let Some(reason) = failure {
            score.passed = false;
            score.reasons.insert(0, reason);
        }
        Ok(CaseRun {
            score,
            latencies_ms: latencies,
        })
    }
}

/// What the nodes have answered so far, by frame.
#[derive(Default)]
struct Answers {
    people: std::collections::BTreeSet<u64>,
    features: BTreeMap<u64, Vec<(u32, [f32; hri_intent::features::FEATURE_DIM])>>,
    intents: BTreeMap<u64, IntentMessage>,
    commands: BTreeMap<u64, ArmCommand>,
}

impl Answers {
    fn complete(&self, frame: u64) -> bool {
        self.intents.contains_key(&frame) && self.commands.contains_key(&frame)
    }
}

impl Runner {
    /// Publishes the camera info, arm state, truth and image of frame `k`.
    fn publish_observation(
        &self,
        k: u64,
        observation: &crate::world::Observation,
        world: &World,
    ) -> anyhow::Result<()> {
        let time_ns = (observation.time * 1e9).round() as u64;
        let pose = observation.camera.world_from_camera;
        let q = pose.rotation.coords;
        let info = CameraInfo {
            version: WIRE_VERSION,
            frame: k,
            width: observation.camera.intrinsics.width,
            height: observation.camera.intrinsics.height,
            fx: observation.camera.intrinsics.fx,
            fy: observation.camera.intrinsics.fy,
            cx: observation.camera.intrinsics.cx,
            cy: observation.camera.intrinsics.cy,
            translation: pose.translation.vector.into(),
            rotation: [q.x, q.y, q.z, q.w],
        };
        let links = hri_sim::link_poses_in_world(
            world.model(),
            &nalgebra::Isometry3::identity(),
            &observation.joints,
        )?
        .into_iter()
        .enumerate()
        .map(|(i, p)| {
            let r: UnitQuaternion<f64> = p.rotation;
            (
                world.model().links()[i].name.clone(),
                p.translation.vector.into(),
                [r.i, r.j, r.k, r.w],
            )
        })
        .collect();
        let arm_state = ArmState {
            version: WIRE_VERSION,
            frame: k,
            time: observation.time,
            joints: observation.joints.clone(),
            moving: observation.arm_moving,
            links,
        };
        let truth = TruthMessage {
            version: WIRE_VERSION,
            frame: k,
            time: observation.time,
            people: observation.truth.clone(),
        };
        self.put(CAMERA_INFO, serde_json::to_vec(&info)?)?;
        self.put(ARM_STATE, serde_json::to_vec(&arm_state)?)?;
        self.put(TRUTH_PEOPLE, serde_json::to_vec(&truth)?)?;
        let image = observation
            .image
            .as_ref()
            .context("the world did not render")?;
        let header = FrameHeader {
            frame: k,
            time_ns,
            width: image.width,
            height: image.height,
        };
        self.put(CAMERA_IMAGE, topics::encode_frame(&header, &image.rgb))?;
        Ok(())
    }

    /// Receives answers until frame `until` has its intent and arm command (lockstep) or until
    /// `deadline` (real time, `until` = None). Returns the failure, if any: a lockstep deadline
    /// names the first node that did not answer `until`, and a node's own failure report.
    #[allow(clippy::too_many_arguments)]
    fn collect(
        &self,
        answers: &mut Answers,
        until: Option<u64>,
        deadline: Instant,
        prefix: &str,
        time_ns: u64,
        mut trace: Option<&mut Trace>,
        published_at: &BTreeMap<u64, Instant>,
        latencies: &mut Vec<f64>,
    ) -> anyhow::Result<Option<String>> {
        loop {
            if until.is_some_and(|f| answers.complete(f)) {
                return Ok(None);
            }
            let now = Instant::now();
            if now >= deadline {
                let Some(frame) = until else {
                    return Ok(None);
                };
                let node = if !answers.people.contains(&frame) {
                    "perception"
                } else if !answers.intents.contains_key(&frame) {
                    "intent"
                } else {
                    "arm"
                };
                return Ok(Some(format!(
                    "{node} node: no answer for frame {frame} within {:.1} s",
                    self.timeout.as_secs_f64()
                )));
            }
            let Ok(Some(sample)) = self.subscriber.recv_timeout(deadline - now) else {
                continue;
            };
            let key = sample.key_expr().as_str().to_owned();
            let topic = key.strip_prefix(prefix).unwrap_or(&key).to_owned();
            let payload = sample.payload().to_bytes();
            if let Some(trace) = trace.as_deref_mut() {
                trace.record(&topic, &payload, time_ns)?;
            }
            match topic.as_str() {
                PERCEPTION_PEOPLE => {
                    let message: crate::topics::PeopleMessage = serde_json::from_slice(&payload)?;
                    answers.people.insert(message.frame);
                    answers.features.insert(
                        message.frame,
                        message
                            .people
                            .iter()
                            .map(|p| (p.track_id, p.features))
                            .collect(),
                    );
                }
                INTENT_STATE => {
                    let message: IntentMessage = serde_json::from_slice(&payload)?;
                    if let Some(at) = published_at.get(&message.frame) {
                        latencies.push(at.elapsed().as_secs_f64() * 1e3);
                    }
                    answers.intents.insert(message.frame, message);
                }
                ARM_COMMAND => {
                    let command: ArmCommand = serde_json::from_slice(&payload)?;
                    answers.commands.insert(command.frame, command);
                }
                NODE_STATUS => {
                    let status: NodeStatus = serde_json::from_slice(&payload)?;
                    return Ok(Some(format!(
                        "{} node failed: {}",
                        status.node, status.error
                    )));
                }
                _ => {}
            }
        }
    }
}

/// A fresh run id (process id and a counter): keeps concurrent runs apart on one bus.
#[must_use]
pub fn run_id() -> String {
    static COUNTER: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    format!(
        "run{}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    )
}

/// The stop flag nodes share with the runner.
#[must_use]
pub fn stop_flag() -> Arc<AtomicBool> {
    Arc::new(AtomicBool::new(false))
}
