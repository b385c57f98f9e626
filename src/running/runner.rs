//! The frame loop: runs scenario cases through the nodes over Zenoh.
//!
//! Lockstep (default): the sim publishes frame k and advances only when the arm command for
//! frame k − L has arrived, L the pipeline latency in frames (0 by default: frame k's own
//! command), or a timeout, which fails the case and names the node that did not answer. Real
//! time: the sim is paced by the wall clock and applies whatever command arrived last;
//! latencies are measured.
//!
//! [`Runner::run_case`] is the whole loop of one case: build the [`World`], start the nodes,
//! then per frame observe → publish → collect the answers → apply the arm command → advance;
//! finally score the frames ([`crate::reporting::score::score_case`]).

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::running::timeline::{Point, Timeline};

use hri_scenarios::Case;
use hri_sim::human::HumanAssets;
use hri_sim::{Observation, World};
use indicatif::ProgressBar;
use nalgebra::UnitQuaternion;
use zenoh::Wait;

use crate::error::{Error, Result};
use crate::reporting::score::{FrameRecord, ScenarioScore, score_case};
use crate::running::faults::{self, FaultSpec, FrameFault};
use crate::running::nodes::{NODE_NAMES, RUNNER as PARTICIPANT, Subscriber};
use crate::wire::topics::{
    self, ARM_COMMAND, ARM_STATE, ArmCommand, ArmState, CAMERA_IMAGE, CAMERA_INFO, CameraInfo,
    Control, FrameHeader, INTENT_STATE, IntentMessage, NODE_READY, NODE_STATUS, NodeReady,
    NodeStatus, PERCEPTION_PEOPLE, PeopleMessage, RUN_CASE, RUN_CONTROL, TRUTH_PEOPLE,
    TruthMessage, WIRE_VERSION,
};
use crate::wire::trace::Trace;

/// Lockstep or real time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Deterministic: the sim waits for each frame's answers.
    Lockstep,
    /// Paced by the wall clock; the pipeline runs asynchronously.
    Realtime,
}

impl Mode {
    /// `lockstep` or `realtime`.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Lockstep => "lockstep",
            Self::Realtime => "realtime",
        }
    }
}

/// Set by Ctrl-C (the binary installs the handler): the runner stops at the next frame and the
/// suite writes what it has.
pub static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// A runner on one session.
pub struct Runner {
    session: zenoh::Session,
    run: String,
    mode: Mode,
    timeout: Duration,
    latency_frames: u64,
    cases_started: std::sync::atomic::AtomicU64,
    /// The renderer of the previous case, reused by the next.
    renderer: std::sync::Mutex<Option<hri_sim::Renderer>>,
    subscriber: Subscriber,
    /// Where the sim marks each frame's start, render, publication and collection.
    timeline: Option<Arc<Timeline>>,
    /// Whether the arm's response is part of a case's criteria.
    check_response: bool,
    /// Nodes run by other processes: while they have not answered, the runner says so.
    external: Vec<String>,
    /// Camera faults injected into every case (default none).
    faults: FaultSpec,
}

/// Result of one case.
pub struct CaseRun {
    /// Score.
    pub score: ScenarioScore,
    /// Every frame's image → intent state latency, ms (in lockstep: the processing time).
    pub latencies_ms: Vec<f64>,
}

/// What the nodes have answered so far in one case, by frame.
#[derive(Default)]
struct Answers {
    people: std::collections::BTreeSet<u64>,
    features: BTreeMap<u64, Vec<(u32, [f32; hri_intent::features::FEATURE_DIM])>>,
    intents: BTreeMap<u64, IntentMessage>,
    commands: BTreeMap<u64, ArmCommand>,
    /// When each frame was published.
    published_at: BTreeMap<u64, Instant>,
    /// Image published → its intent state received, ms, by frame.
    compute_ms: BTreeMap<u64, f64>,
    /// Sim time of each published frame, ns.
    frame_ns: BTreeMap<u64, u64>,
    /// Every frame the arm has answered. Real time applies and drops commands as they come,
    /// so `commands` alone cannot tell the end-of-case drain that the last frame's answer
    /// already came (it waited for it in vain, and the case failed on the drain's timeout).
    commanded: std::collections::BTreeSet<u64>,
    /// Each frame's injected fault (empty: none).
    faults: Vec<FrameFault>,
    /// Frames dropped by a fault: nobody answers them.
    dropped: std::collections::BTreeSet<u64>,
    /// The last image delivered, for a frozen frame.
    last_image: Option<Vec<u8>>,
    /// Real time: how each frame goes out (empty: at once, in order).
    delivery: Vec<faults::Delivery>,
    /// Real time: a frame held back to go out after the next one.
    held: Option<(u64, Parcel)>,
}

/// One frame's messages, topic and payload, in the order they go out.
type Parcel = Vec<(&'static str, Vec<u8>)>;

impl Answers {
    /// Whether all three answers to `frame` are in: perception's people, the intent state and
    /// the arm's command. Perception's message is not implied by the other two: the bus hands
    /// it to the intent node and to the runner one after the other, so on a loaded machine the
    /// intent and arm answers can overtake it (seen as a last frame without features).
    fn complete(&self, frame: u64) -> bool {
        self.dropped.contains(&frame)
            || self.people.contains(&frame)
                && self.intents.contains_key(&frame)
                && self.commanded.contains(&frame)
    }
}

impl Runner {
    /// Subscribes to the answers of run `run`. `timeout`: how long to wait for a node's
    /// answer to one frame; `latency_frames`: the pipeline latency L of the lockstep;
    /// `timeline`: where to mark each frame's way round the loop (none by default).
    pub fn new(
        session: zenoh::Session,
        run: &str,
        mode: Mode,
        timeout: Duration,
        latency_frames: u64,
        timeline: Option<Arc<Timeline>>,
    ) -> Result<Self> {
        let subscriber = session
            .declare_subscriber(format!("hri/{run}/**"))
            .wait()
            .map_err(|e| Error::bus(format!("subscribing to hri/{run}/**"), e))?;
        Ok(Self {
            session,
            run: run.to_owned(),
            mode,
            timeout,
            latency_frames,
            cases_started: std::sync::atomic::AtomicU64::new(0),
            renderer: std::sync::Mutex::new(None),
            subscriber,
            timeline,
            check_response: true,
            external: Vec::new(),
            faults: FaultSpec::default(),
        })
    }

    /// Injects `faults` into every case's camera frames, seeded by each case's seed.
    #[must_use]
    pub fn with_faults(mut self, faults: FaultSpec) -> Self {
        self.faults = faults;
        self
    }

    /// Names the nodes other processes run: the runner says once per case that it waits for
    /// them when they have not answered within a second.
    #[must_use]
    pub fn waiting_aloud_for(mut self, external: Vec<String>) -> Self {
        self.external = external;
        self
    }

    /// Whether the arm's greeting is part of the criteria (default yes; no for an arm told
    /// never to greet, whose cases are scored on their decisions alone, as a replay's are).
    #[must_use]
    pub fn scoring_the_response(mut self, check: bool) -> Self {
        self.check_response = check;
        self
    }

    fn mark(&self, point: Point, frame: u64) {
        if let Some(timeline) = &self.timeline {
            timeline.mark(point, frame);
        }
    }

    fn put(&self, topic: &str, payload: Vec<u8>) -> Result<()> {
        debug_assert!(PARTICIPANT.publishes.contains(&topic), "{topic}");
        // Zenoh drops a message whose queue stays full (its default): in lockstep every frame
        // must arrive, so a slow node (another process, a loaded host) slows the run instead
        // of losing a frame; in real time only the camera's frames may be dropped, as a real
        // camera's are.
        let congestion = if self.mode == Mode::Lockstep || topic != CAMERA_IMAGE {
            zenoh::qos::CongestionControl::Block
        } else {
            zenoh::qos::CongestionControl::Drop
        };
        self.session
            .put(topics::key(&self.run, topic), payload)
            .congestion_control(congestion)
            .wait()
            .map_err(|e| Error::bus(format!("runner: put on {topic}"), e))
    }

    fn put_json<T: serde::Serialize>(&self, topic: &str, message: &T) -> Result<()> {
        let bytes = serde_json::to_vec(message).map_err(|e| Error::bad_message(topic, e))?;
        self.put(topic, bytes)
    }

    /// Tells the nodes to stop.
    pub fn stop_nodes(&self) -> Result<()> {
        self.put_json(RUN_CONTROL, &Control::Stop)
    }

    /// The topic of a sample of this run.
    fn topic_of(&self, sample: &zenoh::sample::Sample) -> String {
        let key = sample.key_expr().as_str();
        let prefix = format!("hri/{}/", self.run);
        key.strip_prefix(&prefix).unwrap_or(key).to_owned()
    }

    /// Sends `start` until every node has answered `node/ready` for `case`; returns the reason
    /// when one does not answer within the timeout (or reports an error).
    fn start_nodes(&self, case: &str, progress: &ProgressBar) -> Result<Option<CaseFailure>> {
        let deadline = Instant::now() + self.timeout;
        let mut said_at = Some(Instant::now() + Duration::from_secs(1));
        let mut ready: Vec<String> = Vec::new();
        let start = Control::Start {
            case: case.to_owned(),
        };
        let mut next_send = Instant::now();
        while ready.len() < NODE_NAMES.len() {
            let now = Instant::now();
            if now >= deadline {
                let missing: Vec<&str> = NODE_NAMES
                    .iter()
                    .copied()
                    .filter(|n| !ready.iter().any(|r| r == n))
                    .collect();
                return Ok(Some(CaseFailure::NotReady {
                    nodes: missing.join(", "),
                    seconds: self.timeout.as_secs_f64(),
                }));
            }
            if said_at.is_some_and(|at| now >= at) {
                said_at = None;
                let waiting: Vec<&str> = self
                    .external
                    .iter()
                    .map(String::as_str)
                    .filter(|n| !ready.iter().any(|r| r == n))
                    .collect();
                if !waiting.is_empty() {
                    crate::progress::say(
                        progress,
                        format!(
                            "waiting for the {} node (run id {}; start it with `hri-bench node {} --connect ENDPOINT --run-id {}`)…",
                            waiting.join(" and "),
                            self.run,
                            waiting[0],
                            self.run
                        ),
                    );
                }
            }
            if now >= next_send {
                self.put_json(RUN_CONTROL, &start)?;
                next_send = now + Duration::from_millis(250);
            }
            let wait = next_send
                .min(deadline)
                .saturating_duration_since(Instant::now());
            let Ok(Some(sample)) = self.subscriber.recv_timeout(wait) else {
                continue;
            };
            let topic = self.topic_of(&sample);
            let payload = sample.payload().to_bytes();
            if topic == NODE_READY {
                let message: NodeReady = match crate::running::nodes::decode(NODE_READY, &payload) {
                    Ok(m) => m,
                    Err(e) => return Ok(Some(CaseFailure::garbage("a", &e))),
                };
                if message.version != WIRE_VERSION {
                    return Ok(Some(CaseFailure::WireVersion {
                        node: message.node,
                        version: message.version,
                    }));
                }
                if message.case == case && !ready.contains(&message.node) {
                    ready.push(message.node);
                }
            } else if topic == NODE_STATUS {
                let status: NodeStatus = match crate::running::nodes::decode(NODE_STATUS, &payload)
                {
                    Ok(s) => s,
                    Err(e) => return Ok(Some(CaseFailure::garbage("a", &e))),
                };
                return Ok(Some(CaseFailure::NodeFailed {
                    node: status.node,
                    error: status.error,
                }));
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
        progress: &ProgressBar,
    ) -> Result<CaseRun> {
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
        // An opaque label: a scenario's name can say what its people intend, and every node
        // reads `run/control`.
        let label = format!(
            "case-{}",
            self.cases_started.fetch_add(1, Ordering::Relaxed)
        );
        let mut failure: Option<CaseFailure> = self.start_nodes(&label, progress)?;
        // The case itself goes into the trace first, so `replay` can score the trace again.
        if let Some(trace) = trace.as_deref_mut() {
            let bytes = serde_json::to_vec(case).map_err(|e| Error::bad_message(RUN_CASE, e))?;
            trace.record(RUN_CASE, &bytes, 0)?;
        }
        let frames = world.frame_count();
        let period = world.frame_period();
        let mut records: Vec<FrameRecord> = Vec::with_capacity(frames as usize);
        let mut answers = Answers::default();
        // A file's own faults take the place of the run's (checked when it was loaded).
        let spec = match &case.faults {
            Some(text) => FaultSpec::parse(text)?,
            None => self.faults,
        };
        if !spec.is_none() {
            answers.faults = spec.schedule(case.seed, frames);
        }
        if self.mode == Mode::Realtime && spec.delivers_late() {
            answers.delivery = spec.delivery(case.seed, frames, period * 1e3);
        }
        let wall_start = Instant::now();
        for k in 0..frames {
            if failure.is_some() {
                break;
            }
            if INTERRUPTED.load(Ordering::Relaxed) {
                failure = Some(CaseFailure::Interrupted { frame: k });
                break;
            }
            failure = self.step_frame(
                k,
                &mut world,
                &mut answers,
                &mut records,
                wall_start,
                trace.as_deref_mut(),
            )?;
            if failure.is_none() {
                progress.inc(1);
            }
        }
        // A frame still held back (the next one was dropped) goes out now.
        if let Some((frame, messages)) = answers.held.take() {
            for (topic, bytes) in messages {
                self.put(topic, bytes)?;
            }
            answers.published_at.insert(frame, Instant::now());
        }
        // The last frames' answers (all of them in lockstep) complete the records. In real
        // time the frames still in flight get their latency measured (on a loaded machine a
        // short case may otherwise end before any answer), and a node that stopped answering
        // fails the case here as in lockstep.
        if failure.is_none()
            && let Some(last) = records.last()
        {
            let (frame, time_ns) = (last.frame, (last.time * 1e9).round() as u64);
            failure = self.collect(
                &mut answers,
                Some(frame),
                Instant::now() + self.timeout,
                time_ns,
                trace.as_deref_mut(),
            )?;
        }
        let loop_wall_s = wall_start.elapsed().as_secs_f64();
        self.complete_records(&mut records, &mut answers);
        if let Some(trace) = trace {
            trace.flush()?;
        }
        if let Ok(mut slot) = self.renderer.lock() {
            *slot = world.into_renderer();
        }
        let mut score = score_case(case, &records, period, self.check_response);
        if !spec.is_none() {
            score.faults = Some(faults::injected(&spec, &answers.faults, &answers.delivery));
        }
        score.wall_s = started.elapsed().as_secs_f64();
        score.loop_wall_s = loop_wall_s;
        if let Some(reason) = failure {
            score.passed = false;
            score.reasons.insert(0, reason.to_string());
        }
        Ok(CaseRun {
            score,
            latencies_ms: answers.compute_ms.into_values().collect(),
        })
    }

    /// One frame of a case: render, publish, collect the answers due and apply the arm's
    /// command. Returns the failure that ends the case, if any.
    fn step_frame(
        &self,
        k: u64,
        world: &mut World,
        answers: &mut Answers,
        records: &mut Vec<FrameRecord>,
        wall_start: Instant,
        mut trace: Option<&mut Trace>,
    ) -> Result<Option<CaseFailure>> {
        let period = world.frame_period();
        let mut failure = None;
        self.mark(Point::SimStart, k);
        let observation = world.observe()?;
        self.mark(Point::Rendered, k);
        let time_ns = (observation.time * 1e9).round() as u64;
        if let Some(trace) = trace.as_deref_mut() {
            let truth = TruthMessage {
                version: WIRE_VERSION,
                frame: k,
                time: observation.time,
                people: observation.truth.clone(),
            };
            let bytes =
                serde_json::to_vec(&truth).map_err(|e| Error::bad_message(TRUTH_PEOPLE, e))?;
            trace.record(TRUTH_PEOPLE, &bytes, time_ns)?;
        }
        self.publish_observation(k, &observation, world, answers, trace.as_deref_mut())?;
        self.mark(Point::ImagePublished, k);
        answers.frame_ns.insert(k, time_ns);
        let mut record = FrameRecord {
            frame: k,
            time: observation.time,
            truth: observation.truth,
            intent: None,
            command: None,
            arm_moving: observation.arm_moving,
            features: Vec::new(),
            compute_ms: None,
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
            failure = self.collect(answers, until, deadline, time_ns, trace.as_deref_mut())?;
        }
        if let Some(collected) = until {
            self.mark(Point::Collected, collected);
        }
        if failure.is_some() {
            records.push(record);
            return Ok(failure);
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
        // Every frame ends its MCAP chunk: a process killed mid-case leaves a trace whose
        // frames up to the last complete one can still be read (`hri-bench trace check`).
        if let Some(trace) = trace {
            trace.flush()?;
        }
        world.advance_frame();
        Ok(None)
    }

    /// The answers collected after their frames (all of them in lockstep) put into the records.
    fn complete_records(&self, records: &mut [FrameRecord], answers: &mut Answers) {
        for record in records.iter_mut() {
            if self.mode == Mode::Lockstep {
                record.intent = answers.intents.get(&record.frame).cloned();
                if record.command.is_none() {
                    record.command = answers.commands.get(&record.frame).cloned();
                }
            }
            if let Some(features) = answers.features.remove(&record.frame) {
                record.features = features;
            }
            record.compute_ms = answers.compute_ms.get(&record.frame).copied();
        }
    }

    /// Publishes the camera info, arm state and image of frame `k` (never the truth), and
    /// records them as published, at the frame's sim time.
    fn publish_observation(
        &self,
        k: u64,
        observation: &Observation,
        world: &World,
        answers: &mut Answers,
        mut trace: Option<&mut Trace>,
    ) -> Result<()> {
        let fault = usize::try_from(k)
            .ok()
            .and_then(|i| answers.faults.get(i).copied())
            .unwrap_or(FrameFault::Clean);
        if fault == FrameFault::Dropped {
            answers.dropped.insert(k);
            return Ok(());
        }
        let time_ns = (observation.time * 1e9).round() as u64;
        let info = camera_info(k, observation);
        let arm_state = arm_state(k, observation, world)?;
        let info = serde_json::to_vec(&info).map_err(|e| Error::bad_message(CAMERA_INFO, e))?;
        let arm_state =
            serde_json::to_vec(&arm_state).map_err(|e| Error::bad_message(ARM_STATE, e))?;
        if let Some(trace) = trace.as_deref_mut() {
            trace.record(CAMERA_INFO, &info, time_ns)?;
            trace.record(ARM_STATE, &arm_state, time_ns)?;
        }
        let image = observation
            .image
            .as_ref()
            .ok_or_else(|| Error::node("runner", "the world did not render"))?;
        let header = FrameHeader {
            frame: k,
            time_ns,
            width: image.width,
            height: image.height,
        };
        // Without faults the rendered pixels go out as they are, uncopied.
        let faulted = match fault {
            FrameFault::Clean => None,
            other => faults::apply(other, &image.rgb, answers.last_image.as_deref()),
        };
        let rgb = faulted.as_deref().unwrap_or(&image.rgb);
        let parcel = vec![
            (CAMERA_INFO, info),
            (ARM_STATE, arm_state),
            (CAMERA_IMAGE, topics::encode_frame(&header, rgb)),
        ];
        self.deliver(k, parcel, answers)?;
        // Recorded once the frame is on its way, so that perception works while the trace
        // encodes it; nothing else is recorded in between, so the trace's order is the same.
        if let Some(trace) = trace {
            trace.record_image(image.width, image.height, rgb, time_ns)?;
        }
        if !answers.faults.is_empty() {
            answers.last_image = Some(rgb.to_vec());
        }
        Ok(())
    }

    /// Sends frame `k`'s messages: at once, or (real time, with delivery faults) after its
    /// delay, or held back and sent after the next frame's.
    fn deliver(&self, k: u64, parcel: Parcel, answers: &mut Answers) -> Result<()> {
        let delivery = usize::try_from(k)
            .ok()
            .and_then(|i| answers.delivery.get(i).copied())
            .unwrap_or_default();
        if delivery.after_next {
            answers.held = Some((k, parcel));
            return Ok(());
        }
        if delivery.delay_ms > 0.0 {
            std::thread::sleep(Duration::from_secs_f64(delivery.delay_ms / 1e3));
        }
        let held = answers.held.take();
        for (frame, messages) in std::iter::once((k, parcel)).chain(held) {
            for (topic, bytes) in messages {
                self.put(topic, bytes)?;
            }
            answers.published_at.insert(frame, Instant::now());
        }
        Ok(())
    }

    /// Receives answers until frame `until` has its intent and arm command (lockstep) or until
    /// `deadline` (real time, `until` = None), recording each message at sim time `time_ns`.
    /// Returns the failure, if any: a lockstep deadline names the first node that did not answer
    /// `until`, and a node's own failure report.
    fn collect(
        &self,
        answers: &mut Answers,
        until: Option<u64>,
        deadline: Instant,
        time_ns: u64,
        mut trace: Option<&mut Trace>,
    ) -> Result<Option<CaseFailure>> {
        loop {
            if until.is_some_and(|f| answers.complete(f)) {
                return Ok(None);
            }
            let now = Instant::now();
            // Past the deadline, what has already arrived is still taken in before returning:
            // a runner that falls behind real time would otherwise never empty its queue, which
            // its own frames fill too, and its next put would block on itself (seen under load).
            let arrived = if now >= deadline {
                self.subscriber.try_recv().ok().flatten()
            } else {
                None
            };
            if now >= deadline && arrived.is_none() {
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
                return Ok(Some(CaseFailure::NoAnswer {
                    node,
                    frame,
                    seconds: self.timeout.as_secs_f64(),
                }));
            }
            let sample = match arrived {
                Some(sample) => sample,
                None => {
                    let Ok(Some(sample)) = self.subscriber.recv_timeout(deadline - now) else {
                        continue;
                    };
                    sample
                }
            };
            let topic = self.topic_of(&sample);
            let payload = sample.payload().to_bytes();
            if let Some(failure) =
                self.take_answer(answers, &topic, &payload, time_ns, trace.as_deref_mut())?
            {
                return Ok(Some(failure));
            }
        }
    }

    /// Takes one message in: records it at the sim time of the frame it answers and files it
    /// in `answers`. Returns the failure it means, if any (garbage, another wire version, a
    /// node's own failure report).
    fn take_answer(
        &self,
        answers: &mut Answers,
        topic: &str,
        payload: &[u8],
        time_ns: u64,
        trace: Option<&mut Trace>,
    ) -> Result<Option<CaseFailure>> {
        // Each answer is recorded at the sim time of the frame it answers, not of the frame
        // being collected when it arrived (arrival order across nodes is the machine's):
        // two recordings of a case are then identical. The runner's own messages were
        // recorded as published; the start handshake's stragglers (a late `ready`, the
        // runner's repeated `start`) say nothing about the case.
        // An answer that does not decode, or speaks another wire version, fails the case
        // naming the node that sent it (the suite goes on with the next case).
        let node = match topic {
            PERCEPTION_PEOPLE => "perception",
            INTENT_STATE => "intent",
            ARM_COMMAND => "arm",
            _ => "a",
        };
        let answered = match topic {
            PERCEPTION_PEOPLE | INTENT_STATE | ARM_COMMAND => {
                let frame: FrameOf = match crate::running::nodes::decode(topic, payload) {
                    Ok(f) => f,
                    Err(e) => return Ok(Some(CaseFailure::garbage(node, &e))),
                };
                if frame.version != WIRE_VERSION {
                    return Ok(Some(CaseFailure::TopicWireVersion {
                        node,
                        topic: topic.to_owned(),
                        version: frame.version,
                    }));
                }
                Some(
                    answers
                        .frame_ns
                        .get(&frame.frame)
                        .copied()
                        .unwrap_or(time_ns),
                )
            }
            NODE_STATUS => Some(time_ns),
            _ => None,
        };
        if let (Some(trace), Some(at)) = (trace, answered) {
            trace.record(topic, payload, at)?;
        }
        match topic {
            PERCEPTION_PEOPLE => {
                let message: PeopleMessage = match crate::running::nodes::decode(topic, payload) {
                    Ok(m) => m,
                    Err(e) => return Ok(Some(CaseFailure::garbage(node, &e))),
                };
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
                let message: IntentMessage = match crate::running::nodes::decode(topic, payload) {
                    Ok(m) => m,
                    Err(e) => return Ok(Some(CaseFailure::garbage(node, &e))),
                };
                if let Some(at) = answers.published_at.get(&message.frame) {
                    answers
                        .compute_ms
                        .insert(message.frame, at.elapsed().as_secs_f64() * 1e3);
                }
                answers.intents.insert(message.frame, message);
            }
            ARM_COMMAND => {
                let command: ArmCommand = match crate::running::nodes::decode(topic, payload) {
                    Ok(m) => m,
                    Err(e) => return Ok(Some(CaseFailure::garbage(node, &e))),
                };
                answers.commanded.insert(command.frame);
                answers.commands.insert(command.frame, command);
            }
            NODE_STATUS => {
                let status: NodeStatus = match crate::running::nodes::decode(topic, payload) {
                    Ok(s) => s,
                    Err(e) => return Ok(Some(CaseFailure::garbage("a", &e))),
                };
                return Ok(Some(CaseFailure::NodeFailed {
                    node: status.node,
                    error: status.error,
                }));
            }
            _ => {}
        }
        Ok(None)
    }
}

/// Why a case stopped before it ran to its end; its text is the first reason in the report.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CaseFailure {
    /// Nodes that did not answer the start of the case.
    #[error(
        "{nodes} node: not ready within {seconds:.1} s (not running, or not on this bus and run id)"
    )]
    NotReady {
        /// Their names, comma-separated.
        nodes: String,
        /// The timeout.
        seconds: f64,
    },
    /// A node's readiness in another wire version.
    #[error(
        "{node} node: speaks wire version {version}, expected {WIRE_VERSION} (a node of another hri-bench version)"
    )]
    WireVersion {
        /// The node.
        node: String,
        /// Its version.
        version: u16,
    },
    /// An answer in another wire version.
    #[error("{node} node: {topic} of wire version {version}, expected {WIRE_VERSION}")]
    TopicWireVersion {
        /// The node.
        node: &'static str,
        /// The topic.
        topic: String,
        /// Its version.
        version: u16,
    },
    /// An answer that does not decode (`a` when the topic names no node).
    #[error("{node} node answered garbage: {error}")]
    Garbage {
        /// The node.
        node: &'static str,
        /// What was wrong.
        error: String,
    },
    /// A node's own failure report.
    #[error("{node} node failed: {error}")]
    NodeFailed {
        /// The node.
        node: String,
        /// Its report.
        error: String,
    },
    /// No answer within the timeout (lockstep), naming the first node that did not answer.
    #[error("{node} node: no answer for frame {frame} within {seconds:.1} s")]
    NoAnswer {
        /// The node.
        node: &'static str,
        /// The frame.
        frame: u64,
        /// The timeout.
        seconds: f64,
    },
    /// Ctrl-C or SIGTERM.
    #[error("interrupted at frame {frame}")]
    Interrupted {
        /// The frame it stopped at.
        frame: u64,
    },
}

impl CaseFailure {
    fn garbage(node: &'static str, error: &impl std::fmt::Display) -> Self {
        Self::Garbage {
            node,
            error: error.to_string(),
        }
    }
}

/// The frame a node's answer is for, and the wire version it speaks (every answer message
/// has both).
#[derive(serde::Deserialize)]
struct FrameOf {
    version: u16,
    frame: u64,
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

/// Frame `k`'s camera info as the bus carries it.
#[must_use]
pub fn camera_info(k: u64, observation: &Observation) -> CameraInfo {
    let pose = observation.camera.world_from_camera;
    let q = pose.rotation.coords;
    CameraInfo {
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
    }
}

/// Frame `k`'s arm state (joints, motion, every link's pose) as the bus carries it.
pub fn arm_state(k: u64, observation: &Observation, world: &World) -> Result<ArmState> {
    let links = hri_sim::link_poses_in_world(
        world.model(),
        &nalgebra::Isometry3::identity(),
        &observation.joints,
    )?
    .into_iter()
    .zip(world.model().links())
    .map(|(p, link)| {
        let r: UnitQuaternion<f64> = p.rotation;
        (
            link.name.clone(),
            p.translation.vector.into(),
            [r.i, r.j, r.k, r.w],
        )
    })
    .collect();
    Ok(ArmState {
        version: WIRE_VERSION,
        frame: k,
        time: observation.time,
        joints: observation.joints.clone(),
        moving: observation.arm_moving,
        links,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_is_complete_only_with_perceptions_intents_and_the_arms_answers() {
        let mut answers = Answers::default();
        answers.intents.insert(
            7,
            IntentMessage {
                version: WIRE_VERSION,
                frame: 7,
                tau: 0.5,
                k_run: 7,
                tracks: Vec::new(),
            },
        );
        answers.commanded.insert(7);
        assert!(
            !answers.complete(7),
            "intent and arm answered, perception's message not yet in"
        );
        answers.people.insert(7);
        assert!(answers.complete(7));
        assert!(!answers.complete(8));
    }
}
