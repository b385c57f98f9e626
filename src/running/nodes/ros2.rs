//! The ROS 2 bridge: the intent node's place taken by a ROS 2 node on rmw_zenoh. It publishes
//! the frames, their camera info, the arm's joints and perception's people and features as
//! ROS 2 messages ([`crate::wire::ros2`]), and turns the node's decisions back into
//! `intent/state`. It answers `node/ready` only while a ROS 2 node publishes the decisions
//! topic and subscribes to one of the bench's (their liveliness tokens say so), so no frame
//! goes out before the detector listens.
//!
//! [`Ros2Bridge`] is the plain logic (bench messages in, ROS messages out, decisions in,
//! intent state out); [`spawn_ros2_bridge`] runs it on the bus.

use std::collections::BTreeMap;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use hri_intent::{DetectorConfig, OnlineDetector};
use zenoh::Wait;

use super::{Link, NodeContext, Participant, decode, spawn_named};
use crate::error::{Error, Result};
use crate::wire::ros2::{self, RosGraph, RosTopic};
use crate::wire::topics::{
    self, ARM_STATE, ArmState, CAMERA_IMAGE, CAMERA_INFO, CameraInfo, Control, INTENT_STATE,
    IntentMessage, NODE_READY, NODE_STATUS, NodeReady, PERCEPTION_PEOPLE, PeopleMessage,
    RUN_CONTROL,
};

/// The bridge's topics on the bench's bus: it stands for the intent node.
pub(super) const PARTICIPANT: Participant = Participant {
    name: "intent",
    subscribes: &[
        CAMERA_IMAGE,
        CAMERA_INFO,
        ARM_STATE,
        PERCEPTION_PEOPLE,
        RUN_CONTROL,
    ],
    publishes: &[INTENT_STATE, NODE_READY, NODE_STATUS],
};

/// What the bridge joins: the ROS 2 domain, through which router.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ros2Options {
    /// `ROS_DOMAIN_ID`.
    pub domain: u32,
    /// The Zenoh router the ROS 2 nodes use (rmw_zenohd's endpoint; default
    /// [`DEFAULT_ROUTER`]): the bench's session connects to it.
    pub router: String,
}

/// The router rmw_zenoh's nodes meet at by default (`ros2 run rmw_zenoh_cpp rmw_zenohd`).
pub const DEFAULT_ROUTER: &str = "tcp/127.0.0.1:7447";

/// A ROS 2 message to publish: its topic and CDR payload.
pub type Outgoing = (&'static RosTopic, Vec<u8>);

/// One frame's parts, held until all three are in (each topic comes on its own subscriber).
#[derive(Default)]
struct PendingFrame {
    image: Option<(topics::FrameHeader, Vec<u8>)>,
    info: Option<CameraInfo>,
    arm: Option<ArmState>,
}

/// The bridge's logic, without a bus.
pub struct Ros2Bridge {
    rule: DetectorConfig,
    pending: BTreeMap<u64, PendingFrame>,
    /// Each sent frame's stamp → its index, for reading the decisions back.
    frames_by_stamp: BTreeMap<u64, u64>,
    detectors: BTreeMap<u32, (OnlineDetector, bool)>,
    cases: u64,
}

/// Frames remembered for matching decisions (far more than any pipeline holds).
const STAMPS_KEPT: usize = 512;

impl Ros2Bridge {
    /// A bridge applying `rule` to detections that carry no decision of their own.
    #[must_use]
    pub fn new(rule: DetectorConfig) -> Self {
        Self {
            rule,
            pending: BTreeMap::new(),
            frames_by_stamp: BTreeMap::new(),
            detectors: BTreeMap::new(),
            cases: 0,
        }
    }

    /// A new case: everything forgotten, and the detector told to forget too (an opaque label:
    /// nothing of the scenario).
    pub fn start_case(&mut self) -> Result<Outgoing> {
        self.pending.clear();
        self.frames_by_stamp.clear();
        self.detectors.clear();
        self.cases += 1;
        let message = ros2::msgs::StringMessage {
            data: format!("case {}", self.cases),
        };
        Ok((&ros2::RESET, ros2::encode(ros2::RESET.name, &message)?))
    }

    /// A bench message of `topic`; returns what to publish on ROS 2 (a frame's image, camera
    /// info and joints together once all three are in, in that order: info, joints, image).
    pub fn on_bench(&mut self, topic: &str, bytes: &[u8]) -> Result<Vec<Outgoing>> {
        let frame = match topic {
            CAMERA_IMAGE => {
                let (header, rgb) = topics::decode_frame(bytes)?;
                let frame = header.frame;
                self.pending.entry(frame).or_default().image = Some((header, rgb.to_vec()));
                frame
            }
            CAMERA_INFO => {
                let info: CameraInfo = decode(CAMERA_INFO, bytes)?;
                let frame = info.frame;
                self.pending.entry(frame).or_default().info = Some(info);
                frame
            }
            ARM_STATE => {
                let arm: ArmState = decode(ARM_STATE, bytes)?;
                let frame = arm.frame;
                self.pending.entry(frame).or_default().arm = Some(arm);
                frame
            }
            PERCEPTION_PEOPLE => {
                let people: PeopleMessage = decode(PERCEPTION_PEOPLE, bytes)?;
                return Ok(vec![
                    (
                        &ros2::PEOPLE,
                        ros2::encode(ros2::PEOPLE.name, &ros2::people(people.time_ns, &people))?,
                    ),
                    (
                        &ros2::FEATURES,
                        ros2::encode(ros2::FEATURES.name, &ros2::features(&people))?,
                    ),
                ]);
            }
            _ => return Ok(Vec::new()),
        };
        self.complete(frame)
    }

    fn complete(&mut self, frame: u64) -> Result<Vec<Outgoing>> {
        let ready = self
            .pending
            .get(&frame)
            .is_some_and(|p| p.image.is_some() && p.info.is_some() && p.arm.is_some());
        if !ready {
            return Ok(Vec::new());
        }
        // Frames before this one that never completed (real time drops images) are gone.
        self.pending = self.pending.split_off(&frame);
        let Some(PendingFrame {
            image: Some((header, rgb)),
            info: Some(info),
            arm: Some(arm),
        }) = self.pending.remove(&frame)
        else {
            return Ok(Vec::new());
        };
        let stamp = header.time_ns;
        self.frames_by_stamp.insert(stamp, frame);
        while self.frames_by_stamp.len() > STAMPS_KEPT {
            self.frames_by_stamp.pop_first();
        }
        let image = ros2::image(stamp, header.width, header.height, &rgb);
        Ok(vec![
            (
                &ros2::CAMERA_INFO,
                ros2::encode(ros2::CAMERA_INFO.name, &ros2::camera_info(stamp, &info))?,
            ),
            (
                &ros2::JOINT_STATES,
                ros2::encode(ros2::JOINT_STATES.name, &ros2::joint_state(stamp, &arm))?,
            ),
            (&ros2::IMAGE, ros2::encode(ros2::IMAGE.name, &image)?),
        ])
    }

    /// A decision message from the ROS 2 node: the intent state of the frame it is stamped
    /// with.
    pub fn on_decisions(&mut self, payload: &[u8]) -> Result<IntentMessage> {
        let message: ros2::msgs::Detection2DArray = ros2::decode(ros2::DECISIONS.name, payload)?;
        let stamp = message.header.stamp;
        let frame = stamp
            .to_ns()
            .and_then(|ns| self.frames_by_stamp.get(&ns).copied())
            .ok_or_else(|| {
                Error::bad_message(
                    ros2::DECISIONS.name,
                    format!(
                        "header.stamp {}.{:09}: expected the stamp of an image the bench sent in this case",
                        stamp.sec, stamp.nanosec
                    ),
                )
            })?;
        let decisions = ros2::read_decisions(&message)?;
        ros2::intent_state(frame, &decisions, self.rule, &mut self.detectors)
    }
}

/// Whether the graph holds a ROS 2 node that publishes the decisions and subscribes to one of
/// the bench's topics; `None` when it does, else what is missing.
fn missing_ros_node(session: &zenoh::Session, domain: u32, own_zid: &str) -> Option<String> {
    let replies = match session
        .liveliness()
        .get(format!("@ros2_lv/{domain}/**"))
        .timeout(Duration::from_millis(500))
        .wait()
    {
        Ok(replies) => replies,
        Err(e) => return Some(format!("the ROS 2 graph could not be read: {e}")),
    };
    let decisions = format!("/{}/", ros2::mangle(ros2::DECISIONS.name));
    let ours: Vec<String> = ros2::ROS_TOPICS
        .iter()
        .filter(|t| t.direction == ros2::Direction::Publishes)
        .map(|t| format!("/{}/", ros2::mangle(t.name)))
        .collect();
    let (mut publishes, mut subscribes) = (false, false);
    while let Ok(reply) = replies.recv() {
        let Ok(sample) = reply.result() else { continue };
        let token = sample.key_expr().as_str();
        if token.contains(&format!("/{own_zid}/")) {
            continue;
        }
        publishes |= token.contains("/MP/") && token.contains(&decisions);
        subscribes |= token.contains("/MS/") && ours.iter().any(|t| token.contains(t.as_str()));
    }
    match (publishes, subscribes) {
        (true, true) => None,
        (false, _) => Some(format!(
            "no ROS 2 node on domain {domain} publishes {} ({})",
            ros2::DECISIONS.name,
            ros2::DECISIONS.type_name
        )),
        (true, false) => Some(format!(
            "no ROS 2 node on domain {domain} subscribes to any of the bench's topics ({})",
            ros2::IMAGE.name
        )),
    }
}

/// One ROS 2 publisher with its sequence numbers and GID.
struct RosPublisher {
    publisher: zenoh::pubsub::Publisher<'static>,
    gid: [u8; 16],
    sequence: i64,
}

impl RosPublisher {
    fn put(&mut self, payload: Vec<u8>) -> Result<()> {
        self.sequence += 1;
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX));
        self.publisher
            .put(payload)
            .attachment(ros2::attachment(self.sequence, now, &self.gid))
            .wait()
            .map_err(|e| Error::bus("ros2: put", e))
    }
}

/// The bridge's side of the ROS 2 graph: its tokens (held while it runs), publishers and the
/// decisions' subscriber.
struct RosSide {
    _tokens: Vec<zenoh::liveliness::LivelinessToken>,
    publishers: BTreeMap<&'static str, RosPublisher>,
    decisions: super::Subscriber,
    zid: String,
    domain: u32,
}

impl RosSide {
    fn declare(session: &zenoh::Session, domain: u32) -> Result<Self> {
        let zid = session.zid().to_string();
        let graph = RosGraph {
            domain,
            zid: zid.clone(),
        };
        let bus = |what: &str, e: zenoh::Error| Error::bus(format!("ros2: {what}"), e);
        let mut tokens = vec![
            session
                .liveliness()
                .declare_token(graph.node_token())
                .wait()
                .map_err(|e| bus("the node's token", e))?,
        ];
        let mut publishers = BTreeMap::new();
        for topic in &ros2::ROS_TOPICS {
            let token = graph.entity_token(topic);
            tokens.push(
                session
                    .liveliness()
                    .declare_token(token.clone())
                    .wait()
                    .map_err(|e| bus(topic.name, e))?,
            );
            if topic.direction == ros2::Direction::Publishes {
                let publisher = session
                    .declare_publisher(ros2::data_key(domain, topic))
                    .congestion_control(zenoh::qos::CongestionControl::Block)
                    .wait()
                    .map_err(|e| bus(topic.name, e))?;
                publishers.insert(
                    topic.name,
                    RosPublisher {
                        publisher,
                        gid: ros2::gid(&token),
                        sequence: 0,
                    },
                );
            }
        }
        // Any type on the topic, so that a detector publishing another type or version hears
        // why it is not read.
        let decisions = session
            .declare_subscriber(format!(
                "{domain}/{}/**",
                ros2::DECISIONS.name.trim_matches('/')
            ))
            .wait()
            .map_err(|e| bus(ros2::DECISIONS.name, e))?;
        Ok(Self {
            _tokens: tokens,
            publishers,
            decisions,
            zid,
            domain,
        })
    }

    fn publish(&mut self, outgoing: Vec<Outgoing>) -> Result<()> {
        for (topic, payload) in outgoing {
            if let Some(publisher) = self.publishers.get_mut(topic.name) {
                publisher.put(payload)?;
            }
        }
        Ok(())
    }
}

/// Checks that a decision sample's key names the decisions' type and hash.
fn check_decision_key(domain: u32, key: &str) -> Result<()> {
    let expected = ros2::data_key(domain, &ros2::DECISIONS);
    if key == expected {
        return Ok(());
    }
    Err(Error::bad_message(
        ros2::DECISIONS.name,
        format!(
            "a sample on {key}; expected {} with hash {} (vision_msgs 4.1.1, ROS 2 Jazzy)",
            ros2::DECISIONS.type_name,
            ros2::DECISIONS.hash
        ),
    ))
}

/// Starts the bridge (thread `ros2-bridge`) on the context's session, which must reach the
/// ROS 2 node (through rmw_zenoh's router).
pub fn spawn_ros2_bridge(
    context: NodeContext,
    options: Ros2Options,
    rule: DetectorConfig,
) -> Result<JoinHandle<Result<()>>> {
    let link = Link::new(context.clone(), PARTICIPANT);
    spawn_named("ros2-bridge", move || {
        let mut ros = RosSide::declare(&context.session, options.domain)?;
        let subscribers = [CAMERA_INFO, ARM_STATE, CAMERA_IMAGE, PERCEPTION_PEOPLE]
            .map(|topic| link.subscribe(topic).map(|s| (topic, s)));
        let mut bench = Vec::new();
        for subscriber in subscribers {
            bench.push(subscriber?);
        }
        let control = link.subscribe(RUN_CONTROL)?;
        let mut bridge = Ros2Bridge::new(rule);
        let mut case: Option<String> = None;
        let mut said_waiting = false;
        let mut next_check = Instant::now();
        while !link.stopped() {
            let mut idle = true;
            while let Ok(Some(sample)) = control.try_recv() {
                idle = false;
                match decode::<Control>(RUN_CONTROL, &sample.payload().to_bytes()) {
                    Ok(Control::Start { case: label }) => {
                        // A new case is started only while the ROS 2 node is there; the runner
                        // repeats `start`, so the graph is read at most every 250 ms.
                        if case.as_deref() != Some(label.as_str()) {
                            if Instant::now() < next_check {
                                continue;
                            }
                            next_check = Instant::now() + Duration::from_millis(250);
                            if let Some(missing) =
                                missing_ros_node(&context.session, ros.domain, &ros.zid)
                            {
                                if !said_waiting {
                                    log::warn!("ros2: waiting: {missing}");
                                    eprintln!("ros2 bridge: waiting: {missing}");
                                    said_waiting = true;
                                }
                                continue;
                            }
                            let reset = bridge.start_case()?;
                            ros.publish(vec![reset])?;
                            case = Some(label.clone());
                        }
                        link.put_json(
                            NODE_READY,
                            &NodeReady {
                                version: topics::WIRE_VERSION,
                                node: link.name().to_owned(),
                                case: label,
                            },
                        )?;
                    }
                    Ok(Control::Stop) => return Ok(()),
                    Err(e) => log::warn!("ros2: {e}"),
                }
            }
            for (topic, subscriber) in &bench {
                while let Ok(Some(sample)) = subscriber.try_recv() {
                    idle = false;
                    let outgoing = bridge.on_bench(topic, &sample.payload().to_bytes());
                    match outgoing.and_then(|o| ros.publish(o)) {
                        Ok(()) => {}
                        Err(error) => link.report(&error),
                    }
                }
            }
            while let Ok(Some(sample)) = ros.decisions.try_recv() {
                idle = false;
                let answer = check_decision_key(ros.domain, sample.key_expr().as_str())
                    .and_then(|()| bridge.on_decisions(&sample.payload().to_bytes()))
                    .and_then(|state| link.put_json(INTENT_STATE, &state));
                if let Err(error) = answer {
                    log::warn!("ros2: {error}");
                    link.report(&error);
                }
            }
            if idle {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::wire::topics::{FrameHeader, WIRE_VERSION, encode_frame};

    fn info(frame: u64) -> Vec<u8> {
        serde_json::to_vec(&CameraInfo {
            version: WIRE_VERSION,
            frame,
            width: 4,
            height: 2,
            fx: 100.0,
            fy: 100.0,
            cx: 2.0,
            cy: 1.0,
            translation: [0.0; 3],
            rotation: [0.0, 0.0, 0.0, 1.0],
        })
        .unwrap()
    }

    fn arm(frame: u64) -> Vec<u8> {
        serde_json::to_vec(&ArmState {
            version: WIRE_VERSION,
            frame,
            time: 0.0,
            joints: vec![0.1; 6],
            moving: false,
            links: Vec::new(),
        })
        .unwrap()
    }

    fn image(frame: u64) -> Vec<u8> {
        let header = FrameHeader {
            frame,
            time_ns: frame * 66_666_667,
            width: 4,
            height: 2,
        };
        encode_frame(&header, &[7; 24])
    }

    /// A frame goes out once its three parts are in, whatever their order, stamped alike; a
    /// decision stamped as it comes back as that frame's intent state, and one with a stamp
    /// the bench never sent is refused with the stamp.
    #[test]
    fn frames_go_out_whole_and_decisions_come_back_to_their_frame() {
        let mut bridge = Ros2Bridge::new(DetectorConfig::default());
        let reset = bridge.start_case().unwrap();
        assert_eq!(reset.0.name, ros2::RESET.name);
        assert!(bridge.on_bench(CAMERA_IMAGE, &image(3)).unwrap().is_empty());
        assert!(bridge.on_bench(ARM_STATE, &arm(3)).unwrap().is_empty());
        let out = bridge.on_bench(CAMERA_INFO, &info(3)).unwrap();
        let names: Vec<&str> = out.iter().map(|(t, _)| t.name).collect();
        assert_eq!(
            names,
            [
                ros2::CAMERA_INFO.name,
                ros2::JOINT_STATES.name,
                ros2::IMAGE.name
            ]
        );
        let sent: ros2::msgs::Image = ros2::decode("image", &out[2].1).unwrap();
        let joints: ros2::msgs::JointState = ros2::decode("joints", &out[1].1).unwrap();
        assert_eq!(sent.header.stamp, joints.header.stamp);
        assert_eq!((sent.width, sent.height, sent.step), (4, 2, 12));
        assert_eq!(joints.name[5], "joint6");
        let decision = ros2::decisions(
            3 * 66_666_667,
            &IntentMessage {
                version: WIRE_VERSION,
                frame: 99,
                tau: 0.5,
                k_run: 7,
                tracks: Vec::new(),
            },
        );
        let state = bridge
            .on_decisions(&ros2::encode("d", &decision).unwrap())
            .unwrap();
        assert_eq!(state.frame, 3);
        let mut stray = decision;
        stray.header.stamp = ros2::msgs::Time::from_ns(5);
        let error = bridge
            .on_decisions(&ros2::encode("d", &stray).unwrap())
            .err()
            .unwrap()
            .to_string();
        assert!(error.contains("header.stamp 0.000000005"), "{error}");
        assert!(check_decision_key(0, &ros2::data_key(0, &ros2::DECISIONS)).is_ok());
        let other = check_decision_key(0, "0/hri_bench/intent/decisions/x::msg::dds_::Y_/RIHS01_0");
        assert!(other.is_err());
    }
}
