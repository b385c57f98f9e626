//! The nodes that process frames — perception, intent and the arm controller — split as copper
//! splits tasks from their runtime: each node's logic is a plain struct with a `step` that knows
//! nothing of Zenoh ([`PerceptionTask`], [`IntentTask`], [`ArmController`]), and its adapter here
//! only subscribes, decodes, calls, encodes and publishes. An adapter runs in its own named
//! thread on a Zenoh session (shared in-process by default, or its own process with
//! `hri-bench node`), ends on `run/control` `stop` or when its stop flag is set, and reports its
//! errors on `node/status`.
//!
//! Every participant declares the topics it subscribes to and publishes ([`Participant`]); the
//! adapters can only subscribe and publish what they declare, and `hri-bench topics` prints the
//! flows computed from the declarations ([`topic_flows`]).

mod arm;
mod intent;
mod perception;
mod ros2;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use zenoh::Wait;

pub use arm::{ArmConfig, ArmController, spawn_arm};
pub use intent::{IntentTask, spawn_intent};
pub use perception::{PerceptionTask, spawn_perception};
pub use ros2::{DEFAULT_ROUTER, Outgoing, Ros2Bridge, Ros2Options, spawn_ros2_bridge};

use crate::error::{Error, Result};
use crate::running::timeline::{Point, Timeline};
use crate::wire::topics::{
    self, Control, NODE_READY, NODE_STATUS, NodeReady, NodeStatus, RUN_CONTROL,
};

/// Who takes part in a run, with the topics it reads and writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Participant {
    /// Name (`perception`, `intent`, `arm`, `runner`).
    pub name: &'static str,
    /// Topics it subscribes to.
    pub subscribes: &'static [&'static str],
    /// Topics it publishes.
    pub publishes: &'static [&'static str],
}

/// The runner's topics: it plays the sim (image, camera, arm state) and the run's control,
/// and reads every node's answers. The truth (labels, onsets, intent flags) is not among them:
/// it never travels on the bus, where a node could read it; the runner hands it to the scorer
/// and the recorder in-process.
pub const RUNNER: Participant = Participant {
    name: "runner",
    subscribes: &[
        topics::PERCEPTION_PEOPLE,
        topics::INTENT_STATE,
        topics::ARM_COMMAND,
        NODE_STATUS,
        NODE_READY,
    ],
    publishes: &[
        topics::CAMERA_IMAGE,
        topics::CAMERA_INFO,
        topics::ARM_STATE,
        RUN_CONTROL,
    ],
};

/// The three nodes, in the order the runner starts them.
pub const NODES: [Participant; 3] = [
    perception::PARTICIPANT,
    intent::PARTICIPANT,
    arm::PARTICIPANT,
];

/// Names accepted by `hri-bench node` and `--external`.
pub const NODE_NAMES: [&str; 3] = [NODES[0].name, NODES[1].name, NODES[2].name];

/// One topic's producers and consumers, from the participants' declarations.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicFlow {
    /// The topic.
    pub topic: &'static str,
    /// Its message type.
    pub message: &'static str,
    /// Who publishes it.
    pub publishers: Vec<&'static str>,
    /// Who subscribes to it.
    pub subscribers: Vec<&'static str>,
}

/// Every topic of [`topics::TOPICS`] with who publishes and who subscribes to it, as the nodes
/// and the runner declare it. The recorder writes whatever the runner receives (and the truth
/// and case, which it is handed in-process).
#[must_use]
pub fn topic_flows() -> Vec<TopicFlow> {
    let participants: Vec<Participant> = NODES.iter().copied().chain([RUNNER]).collect();
    topics::TOPICS
        .iter()
        .map(|(topic, message, _)| TopicFlow {
            topic,
            message,
            publishers: participants
                .iter()
                .filter(|p| p.publishes.contains(topic))
                .map(|p| p.name)
                .collect(),
            subscribers: participants
                .iter()
                .filter(|p| p.subscribes.contains(topic))
                .map(|p| p.name)
                .collect(),
        })
        .collect()
}

/// What every node needs to run.
#[derive(Clone)]
pub struct NodeContext {
    /// The session.
    pub session: zenoh::Session,
    /// Run id (key prefix).
    pub run: String,
    /// Set to end the node.
    pub stop: Arc<AtomicBool>,
    /// Where the node marks each frame's way through it (default none; `bench scenario`'s
    /// lockstep runs, in one process).
    pub timeline: Option<Arc<Timeline>>,
}

/// A subscriber with its default FIFO handler.
pub(crate) type Subscriber =
    zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>;

/// A participant's view of the bus: it can only subscribe to and publish the topics it declares.
#[derive(Clone)]
pub(crate) struct Link {
    context: NodeContext,
    participant: Participant,
}

impl Link {
    pub(crate) fn new(context: NodeContext, participant: Participant) -> Self {
        Self {
            context,
            participant,
        }
    }

    pub(crate) fn name(&self) -> &'static str {
        self.participant.name
    }

    /// Frame `frame` reaches `point` in this node (a no-op without a timeline).
    pub(crate) fn mark(&self, point: Point, frame: u64) {
        if let Some(timeline) = &self.context.timeline {
            timeline.mark(point, frame);
        }
    }

    pub(crate) fn stopped(&self) -> bool {
        self.context.stop.load(Ordering::Relaxed)
    }

    /// Subscribes to a declared topic of this run.
    pub(crate) fn subscribe(&self, topic: &str) -> Result<Subscriber> {
        if !self.participant.subscribes.contains(&topic) {
            return Err(Error::node(
                self.name(),
                format!("subscribes to {topic}, which it does not declare"),
            ));
        }
        self.context
            .session
            .declare_subscriber(topics::key(&self.context.run, topic))
            .wait()
            .map_err(|e| Error::bus(format!("{}: subscribing to {topic}", self.name()), e))
    }

    /// Publishes on a declared topic of this run.
    pub(crate) fn put(&self, topic: &str, payload: Vec<u8>) -> Result<()> {
        if !self.participant.publishes.contains(&topic) {
            return Err(Error::node(
                self.name(),
                format!("publishes on {topic}, which it does not declare"),
            ));
        }
        // The answers are small and each one counts: a full queue waits, never drops them.
        self.context
            .session
            .put(topics::key(&self.context.run, topic), payload)
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .wait()
            .map_err(|e| Error::bus(format!("{}: put on {topic}", self.name()), e))
    }

    /// Publishes a JSON message.
    pub(crate) fn put_json<T: serde::Serialize>(&self, topic: &str, message: &T) -> Result<()> {
        let bytes = serde_json::to_vec(message).map_err(|e| Error::bad_message(topic, e))?;
        self.put(topic, bytes)
    }

    /// Tells the runner what went wrong.
    pub(crate) fn report(&self, error: &Error) {
        let status = NodeStatus {
            node: self.name().to_owned(),
            error: error.to_string(),
        };
        if let Err(e) = self.put_json(NODE_STATUS, &status) {
            log::warn!("{}: cannot report its failure ({error}): {e}", self.name());
        }
    }
}

/// Decodes a JSON message of `topic`.
pub(crate) fn decode<T: serde::de::DeserializeOwned>(topic: &str, bytes: &[u8]) -> Result<T> {
    serde_json::from_slice(bytes).map_err(|e| Error::bad_message(topic, format!("bad JSON: {e}")))
}

/// Runs `body` for each sample on `topic` until stopped; `on_start` once for every case the
/// runner starts (the runner repeats `start` until every node answers `node/ready`). An error
/// of `body` is reported on `node/status` (failing that case) and the node goes on.
pub(crate) fn serve(
    link: &Link,
    topic: &str,
    mut on_start: impl FnMut(),
    mut body: impl FnMut(&[u8]) -> Result<()>,
) -> Result<()> {
    let subscriber = link.subscribe(topic)?;
    let control = link.subscribe(RUN_CONTROL)?;
    let mut current_case: Option<String> = None;
    while !link.stopped() {
        while let Ok(Some(sample)) = control.try_recv() {
            match decode::<Control>(RUN_CONTROL, &sample.payload().to_bytes()) {
                Ok(Control::Start { case }) => {
                    if current_case.as_deref() != Some(case.as_str()) {
                        on_start();
                        current_case = Some(case.clone());
                    }
                    link.put_json(
                        NODE_READY,
                        &NodeReady {
                            version: topics::WIRE_VERSION,
                            node: link.name().to_owned(),
                            case,
                        },
                    )?;
                }
                Ok(Control::Stop) => return Ok(()),
                Err(e) => log::warn!("{}: {e}", link.name()),
            }
        }
        let Ok(Some(sample)) = subscriber.recv_timeout(Duration::from_millis(50)) else {
            continue;
        };
        // A message the node cannot handle fails the case it belongs to (the runner reads the
        // report), not the node: it goes on serving, so the suite goes on with the next case.
        if let Err(error) = body(&sample.payload().to_bytes()) {
            log::warn!("{}: {error}", link.name());
            link.report(&error);
        }
    }
    Ok(())
}

/// A node that could not start (its model or network failed to load) stays on the bus and
/// answers every `start` with its failure on `node/status` until stopped, so the runner fails
/// each case with the reason rather than waiting for a `ready` that never comes (a single
/// report sent before the runner subscribed would be lost). Returns `error`.
pub(crate) fn serve_failed(link: &Link, error: Error) -> Result<()> {
    log::warn!("{}: {error}", link.name());
    let Ok(control) = link.subscribe(RUN_CONTROL) else {
        link.report(&error);
        return Err(error);
    };
    link.report(&error);
    while !link.stopped() {
        match control.recv_timeout(Duration::from_millis(50)) {
            Ok(Some(sample)) => {
                match decode::<Control>(RUN_CONTROL, &sample.payload().to_bytes()) {
                    Ok(Control::Start { .. }) => link.report(&error),
                    Ok(Control::Stop) => break,
                    Err(e) => log::warn!("{}: {e}", link.name()),
                }
            }
            Ok(None) => {}
            Err(_) => break,
        }
    }
    Err(error)
}

/// Spawns a named thread.
pub(crate) fn spawn_named<T: Send + 'static>(
    name: &str,
    body: impl FnOnce() -> Result<T> + Send + 'static,
) -> Result<JoinHandle<Result<T>>> {
    std::thread::Builder::new()
        .name(name.to_owned())
        .spawn(body)
        .map_err(|e| Error::node(name, format!("cannot start its thread: {e}")))
}

/// Waits for a node's thread and returns its result (a panic becomes an error naming it).
pub fn join(name: &str, handle: JoinHandle<Result<()>>) -> Result<()> {
    handle
        .join()
        .unwrap_or_else(|_| Err(Error::node(name, "panicked")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_has_a_publisher_and_every_declared_topic_is_known() {
        let known: Vec<&str> = topics::TOPICS.iter().map(|t| t.0).collect();
        for participant in NODES.iter().chain([&RUNNER]) {
            for topic in participant.subscribes.iter().chain(participant.publishes) {
                assert!(known.contains(topic), "{}: {topic}", participant.name);
            }
        }
        for flow in topic_flows() {
            // The case goes into the trace only, written by the recorder in-process.
            if flow.topic != topics::RUN_CASE && flow.topic != topics::TRUTH_PEOPLE {
                assert!(
                    !flow.publishers.is_empty(),
                    "{} has no publisher",
                    flow.topic
                );
                assert!(
                    !flow.subscribers.is_empty(),
                    "{} has no subscriber",
                    flow.topic
                );
            }
        }
        // What the nodes really read: perception only the image, the arm its three inputs.
        let flows = topic_flows();
        let flow = |topic: &str| flows.iter().find(|f| f.topic == topic).cloned();
        assert_eq!(
            flow(topics::CAMERA_INFO).map(|f| f.subscribers),
            Some(vec!["arm"])
        );
        assert_eq!(
            flow(topics::PERCEPTION_PEOPLE).map(|f| f.subscribers),
            Some(vec!["intent", "runner"])
        );
        // The answers stay off the bus: nobody publishes or subscribes to the truth.
        let truth = flow(topics::TRUTH_PEOPLE).unwrap_or_else(|| panic!("no truth flow"));
        assert!(
            truth.publishers.is_empty() && truth.subscribers.is_empty(),
            "{truth:?}"
        );
    }
}
