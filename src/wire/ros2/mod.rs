//! ROS 2 on the bus without ROS installed: the bench's camera, arm and perception output as
//! ROS 2 messages in CDR on rmw_zenoh's key expressions, with the liveliness tokens a ROS 2
//! graph reads, and the detector's decisions read back from a ROS 2 topic — so a node on
//! `rmw_zenoh_cpp` (ROS 2 Jazzy, rmw_zenoh 0.2) joins a run unchanged.
//!
//! The formats, as rmw_zenoh_cpp writes them (its `liveliness_utils.cpp` and
//! `attachment_helpers.cpp`; checked in the tests):
//!
//! - a topic's data key: `<domain>/<topic without its leading slash>/<pkg>::msg::dds_::<Type>_/<RIHS01 hash>`;
//! - a liveliness token: `@ros2_lv/<domain>/<zenoh id>/<node id>/<entity id>/<NN|MP|MS>/<enclave>/<namespace>/<node>`
//!   and, for a publisher or subscription, `/<topic>/<type>/<hash>/<qos>`, with every `/` of a
//!   name written `%` (an empty one is `%`);
//! - QoS `<reliability>:<durability>:<history>,<depth>:<deadline s>,<ns>:<lifespan s>,<ns>:<liveliness>,<s>,<ns>`,
//!   each field empty where it is ROS's default (reliable, volatile, keep last, infinite);
//! - every sample's attachment, in Zenoh's own serialisation: the sequence number (i64), the
//!   source timestamp (i64, ns since the Unix epoch), the publisher's GID (16 bytes, with its
//!   length), the GID being the XXH3-128 of the publisher's token;
//! - the payload: CDR little-endian after its 4-byte encapsulation header `00 01 00 00`.
//!
//! CDR comes from `cdr-encoding` (RustDDS's serde codec, maintained by Atostek): ROS 2's wire
//! format through serde, with no ROS installation or code generation. The key and token
//! formats are a page of string building, written here against rmw_zenoh_cpp's source rather
//! than taken from a crate (the Rust ports of rmw_zenoh pull in a whole ROS client library).

pub mod msgs;

use crate::error::{Error, Result};
use crate::wire::topics::{ArmState, CameraInfo, IntentMessage, PeopleMessage, TrackIntent};

/// The node every bench entity belongs to.
pub const NODE_NAME: &str = "hri_bench";

/// The camera's optical frame (`header.frame_id`).
pub const CAMERA_FRAME: &str = "camera_optical";

/// The class of the intent hypothesis in a decision: its score is the probability.
pub const INTENT_CLASS: &str = "intent";

/// The class whose score says the detector's decision holds now (≥ 0.5); a detection without
/// one is decided by the bench's rule (τ, k_run) on its probabilities.
pub const DECIDED_CLASS: &str = "decided";

/// What a ROS 2 entity of the bench is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// The bench publishes it.
    Publishes,
    /// The bench subscribes to it.
    Subscribes,
}

/// One ROS 2 topic of the bench.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RosTopic {
    /// Fully qualified name.
    pub name: &'static str,
    /// `pkg/msg/Type`.
    pub type_name: &'static str,
    /// The type's RIHS01 hash (ROS 2 Jazzy's; vision_msgs 4.1.1).
    pub hash: &'static str,
    /// The bench's side.
    pub direction: Direction,
    /// What it carries.
    pub what: &'static str,
}

const IMAGE_HASH: &str = "RIHS01_d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47";
const CAMERA_INFO_HASH: &str =
    "RIHS01_b3dfd68ff46c9d56c80fd3bd4ed22c7a4ddce8c8348f2f59c299e73118e7e275";
const JOINT_STATE_HASH: &str =
    "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e";
const DETECTION_2D_ARRAY_HASH: &str =
    "RIHS01_214274120007f4a683866481336b70310268cfa107aebe9d594a6acf75bda968";
const FLOAT32_MULTI_ARRAY_HASH: &str =
    "RIHS01_0599f6f85b4bfca379873a0b4375a0aca022156bd2d7021275d116ed1fa8bfe0";
const STRING_HASH: &str = "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18";

/// The camera frames.
pub const IMAGE: RosTopic = RosTopic {
    name: "/hri_bench/camera/image_raw",
    type_name: "sensor_msgs/msg/Image",
    hash: IMAGE_HASH,
    direction: Direction::Publishes,
    what: "each frame, rgb8",
};
/// Each frame's intrinsics.
pub const CAMERA_INFO: RosTopic = RosTopic {
    name: "/hri_bench/camera/camera_info",
    type_name: "sensor_msgs/msg/CameraInfo",
    hash: CAMERA_INFO_HASH,
    direction: Direction::Publishes,
    what: "each frame's pinhole intrinsics",
};
/// The arm's joints.
pub const JOINT_STATES: RosTopic = RosTopic {
    name: "/hri_bench/joint_states",
    type_name: "sensor_msgs/msg/JointState",
    hash: JOINT_STATE_HASH,
    direction: Direction::Publishes,
    what: "each frame's joint positions",
};
/// Perception's tracked people.
pub const PEOPLE: RosTopic = RosTopic {
    name: "/hri_bench/perception/people",
    type_name: "vision_msgs/msg/Detection2DArray",
    hash: DETECTION_2D_ARRAY_HASH,
    direction: Direction::Publishes,
    what: "tracked people: box, track id, person score",
};
/// Perception's features, one row per person of the same frame's `PEOPLE`, in its order.
pub const FEATURES: RosTopic = RosTopic {
    name: "/hri_bench/perception/features",
    type_name: "std_msgs/msg/Float32MultiArray",
    hash: FLOAT32_MULTI_ARRAY_HASH,
    direction: Direction::Publishes,
    what: "per person: track id, then the paper's 58 raw features",
};
/// A new case: the detector forgets its tracks.
pub const RESET: RosTopic = RosTopic {
    name: "/hri_bench/reset",
    type_name: "std_msgs/msg/String",
    hash: STRING_HASH,
    direction: Direction::Publishes,
    what: "a new case starts (an opaque label): forget every track",
};
/// The detector's decisions.
pub const DECISIONS: RosTopic = RosTopic {
    name: "/hri_bench/intent/decisions",
    type_name: "vision_msgs/msg/Detection2DArray",
    hash: DETECTION_2D_ARRAY_HASH,
    direction: Direction::Subscribes,
    what: "per person and frame (the image's stamp): box, track id, `intent` score = probability, optional `decided`",
};

/// Every ROS 2 topic of the bench, entity ids 1, 2, … in this order.
pub const ROS_TOPICS: [RosTopic; 7] = [
    IMAGE,
    CAMERA_INFO,
    JOINT_STATES,
    PEOPLE,
    FEATURES,
    RESET,
    DECISIONS,
];

/// Every `/` of a name written `%`, as rmw_zenoh mangles names in tokens (`%` when empty).
#[must_use]
pub fn mangle(name: &str) -> String {
    if name.is_empty() {
        "%".to_owned()
    } else {
        name.replace('/', "%")
    }
}

/// `pkg/msg/Type` as DDS names it: `pkg::msg::dds_::Type_`.
#[must_use]
pub fn dds_type(type_name: &str) -> String {
    let mut parts = type_name.split('/');
    let package = parts.next().unwrap_or_default();
    let kind = parts.next().unwrap_or("msg");
    let ty = parts.next().unwrap_or_default();
    format!("{package}::{kind}::dds_::{ty}_")
}

/// `topic`'s data key on `domain`.
#[must_use]
pub fn data_key(domain: u32, topic: &RosTopic) -> String {
    format!(
        "{domain}/{}/{}/{}",
        topic.name.trim_matches('/'),
        dds_type(topic.type_name),
        topic.hash
    )
}

/// Reliable, volatile, keep the last `depth`: rmw_zenoh's QoS string (the default profile's
/// fields empty; rmw_zenoh 0.2 writes the depth always).
#[must_use]
pub fn qos(depth: u32) -> String {
    format!("::,{depth}:,:,:,,")
}

/// Depth of every bench entity's history (ROS's default).
pub const QOS_DEPTH: u32 = 10;

/// The ROS 2 identity of the bench on one domain: its session's Zenoh id and the domain.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RosGraph {
    /// `ROS_DOMAIN_ID`.
    pub domain: u32,
    /// The session's Zenoh id, as tokens write it (lowercase hex).
    pub zid: String,
}

impl RosGraph {
    /// The node's token.
    #[must_use]
    pub fn node_token(&self) -> String {
        format!(
            "@ros2_lv/{}/{}/0/0/NN/%/%/{NODE_NAME}",
            self.domain, self.zid
        )
    }

    /// The token of the bench's entity on `topic` (entity id: its place in [`ROS_TOPICS`] + 1).
    #[must_use]
    pub fn entity_token(&self, topic: &RosTopic) -> String {
        let id = ROS_TOPICS
            .iter()
            .position(|t| t == topic)
            .map_or(ROS_TOPICS.len() + 1, |i| i + 1);
        let kind = match topic.direction {
            Direction::Publishes => "MP",
            Direction::Subscribes => "MS",
        };
        format!(
            "@ros2_lv/{}/{}/0/{id}/{kind}/%/%/{NODE_NAME}/{}/{}/{}/{}",
            self.domain,
            self.zid,
            mangle(topic.name),
            dds_type(topic.type_name),
            topic.hash,
            qos(QOS_DEPTH)
        )
    }
}

/// The GID rmw_zenoh gives an entity: the XXH3-128 of its token, low 64 bits first, each
/// little-endian.
#[must_use]
pub fn gid(token: &str) -> [u8; 16] {
    let hash = xxhash_rust::xxh3::xxh3_128(token.as_bytes());
    // rmw_zenoh copies the low then the high 64 bits of its hash struct.
    let low = u64::try_from(hash & u128::from(u64::MAX)).unwrap_or(0);
    let high = u64::try_from(hash >> 64).unwrap_or(0);
    let mut out = [0u8; 16];
    out[..8].copy_from_slice(&low.to_le_bytes());
    out[8..].copy_from_slice(&high.to_le_bytes());
    out
}

/// A sample's attachment: sequence number, source timestamp (ns since the Unix epoch) and
/// the publisher's GID, in Zenoh's serialisation.
#[must_use]
pub fn attachment(sequence: i64, timestamp_ns: i64, gid: &[u8; 16]) -> Vec<u8> {
    let mut serializer = zenoh_ext::ZSerializer::new();
    serializer.serialize(sequence);
    serializer.serialize(timestamp_ns);
    serializer.serialize(gid.as_slice());
    serializer.finish().to_bytes().into_owned()
}

/// Reads an attachment back (sequence number, timestamp, GID).
pub fn read_attachment(bytes: &[u8]) -> Result<(i64, i64, [u8; 16])> {
    let zbytes = zenoh::bytes::ZBytes::from(bytes.to_vec());
    let mut reader = zenoh_ext::ZDeserializer::new(&zbytes);
    let bad = |e: zenoh_ext::ZDeserializeError| {
        Error::bad_message(
            "a ROS 2 attachment",
            format!("{e}; expected sequence number, timestamp and a 16-byte GID"),
        )
    };
    let sequence: i64 = reader.deserialize().map_err(bad)?;
    let timestamp: i64 = reader.deserialize().map_err(bad)?;
    let gid: Vec<u8> = reader.deserialize().map_err(bad)?;
    let gid: [u8; 16] = gid.try_into().map_err(|g: Vec<u8>| {
        Error::bad_message(
            "a ROS 2 attachment",
            format!("a {}-byte GID, expected 16", g.len()),
        )
    })?;
    if !reader.done() {
        return Err(Error::bad_message(
            "a ROS 2 attachment",
            "bytes after the GID",
        ));
    }
    Ok((sequence, timestamp, gid))
}

/// CDR little-endian with its encapsulation header.
pub fn encode<T: serde::Serialize>(topic: &str, message: &T) -> Result<Vec<u8>> {
    let body = cdr_encoding::to_vec::<T, byteorder::LittleEndian>(message)
        .map_err(|e| Error::bad_message(topic, format!("CDR: {e}")))?;
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&[0, 1, 0, 0]);
    out.extend_from_slice(&body);
    Ok(out)
}

/// Reads a CDR payload (either byte order, as its header says).
pub fn decode<T: serde::de::DeserializeOwned>(topic: &str, bytes: &[u8]) -> Result<T> {
    let bad = |reason: String| Error::bad_message(topic, reason);
    let Some((header, body)) = bytes.split_at_checked(4) else {
        return Err(bad(format!(
            "{} bytes, shorter than CDR's 4-byte header",
            bytes.len()
        )));
    };
    let decoded = match header {
        [0, 1, _, _] => cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(body),
        [0, 0, _, _] => cdr_encoding::from_bytes::<T, byteorder::BigEndian>(body),
        _ => {
            return Err(bad(format!(
                "encapsulation {header:02x?}, expected plain CDR (00 00 or 00 01)"
            )));
        }
    };
    decoded
        .map(|(message, _)| message)
        .map_err(|e| bad(format!("CDR: {e}")))
}

fn header(time_ns: u64) -> msgs::Header {
    msgs::Header {
        stamp: msgs::Time::from_ns(time_ns),
        frame_id: CAMERA_FRAME.to_owned(),
    }
}

/// A frame as `sensor_msgs/Image` (rgb8).
#[must_use]
pub fn image(time_ns: u64, width: u32, height: u32, rgb: &[u8]) -> msgs::Image {
    msgs::Image {
        header: header(time_ns),
        height,
        width,
        encoding: "rgb8".to_owned(),
        is_bigendian: 0,
        step: width * 3,
        data: rgb.to_vec(),
    }
}

/// A frame's camera as `sensor_msgs/CameraInfo` (a distortion-free pinhole).
#[must_use]
pub fn camera_info(time_ns: u64, info: &CameraInfo) -> msgs::CameraInfo {
    let (fx, fy, cx, cy) = (info.fx, info.fy, info.cx, info.cy);
    msgs::CameraInfo {
        header: header(time_ns),
        height: info.height,
        width: info.width,
        distortion_model: "plumb_bob".to_owned(),
        d: vec![0.0; 5],
        k: [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        binning_x: 0,
        binning_y: 0,
        roi: msgs::RegionOfInterest::default(),
    }
}

/// The arm's joints as `sensor_msgs/JointState`, named as the URDF names them.
#[must_use]
pub fn joint_state(time_ns: u64, arm: &ArmState) -> msgs::JointState {
    msgs::JointState {
        header: msgs::Header {
            stamp: msgs::Time::from_ns(time_ns),
            frame_id: String::new(),
        },
        name: (1..=arm.joints.len())
            .map(|i| format!("joint{i}"))
            .collect(),
        position: arm.joints.clone(),
        velocity: Vec::new(),
        effort: Vec::new(),
    }
}

fn bounding_box(bbox: [f32; 4]) -> msgs::BoundingBox2D {
    let [x, y, w, h] = bbox.map(f64::from);
    msgs::BoundingBox2D {
        center: msgs::Pose2D {
            position: msgs::Point2D {
                x: x + w / 2.0,
                y: y + h / 2.0,
            },
            theta: 0.0,
        },
        size_x: w,
        size_y: h,
    }
}

fn hypothesis(class_id: &str, score: f64) -> msgs::ObjectHypothesisWithPose {
    msgs::ObjectHypothesisWithPose {
        hypothesis: msgs::ObjectHypothesis {
            class_id: class_id.to_owned(),
            score,
        },
        pose: msgs::PoseWithCovariance::default(),
    }
}

/// Perception's people as `vision_msgs/Detection2DArray`: each person's box, track id and
/// person score, stamped `time_ns`. Nothing of the truth: it is what perception saw.
#[must_use]
pub fn people(time_ns: u64, message: &PeopleMessage) -> msgs::Detection2DArray {
    msgs::Detection2DArray {
        header: header(time_ns),
        detections: message
            .people
            .iter()
            .map(|person| msgs::Detection2D {
                header: header(time_ns),
                results: vec![hypothesis("person", f64::from(person.score))],
                bbox: bounding_box(person.bbox),
                id: person.track_id.to_string(),
            })
            .collect(),
    }
}

/// Perception's features as `std_msgs/Float32MultiArray`: a row per person, in the order of
/// [`people`], holding the track id then the 58 raw features.
#[must_use]
pub fn features(message: &PeopleMessage) -> msgs::Float32MultiArray {
    let columns = hri_intent::features::FEATURE_DIM + 1;
    let rows = message.people.len();
    let mut data = Vec::with_capacity(rows * columns);
    for person in &message.people {
        // Track ids are small counters: exact in an f32 up to 2²⁴.
        #[allow(clippy::cast_precision_loss)]
        data.push(person.track_id as f32);
        data.extend_from_slice(&person.features);
    }
    let size = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
    msgs::Float32MultiArray {
        layout: msgs::MultiArrayLayout {
            dim: vec![
                msgs::MultiArrayDimension {
                    label: "people".to_owned(),
                    size: size(rows),
                    stride: size(rows * columns),
                },
                msgs::MultiArrayDimension {
                    label: "track_id_then_features".to_owned(),
                    size: size(columns),
                    stride: size(columns),
                },
            ],
            data_offset: 0,
        },
        data,
    }
}

/// The bench's intent state as decisions, the message a ROS 2 detector answers with: what a
/// trace's ROS channel holds for `intent/state`.
#[must_use]
pub fn decisions(time_ns: u64, message: &IntentMessage) -> msgs::Detection2DArray {
    msgs::Detection2DArray {
        header: header(time_ns),
        detections: message
            .tracks
            .iter()
            .map(|track| {
                let mut results = Vec::new();
                if let Some(p) = track.probability {
                    results.push(hypothesis(INTENT_CLASS, p));
                }
                results.push(hypothesis(
                    DECIDED_CLASS,
                    if track.decided { 1.0 } else { 0.0 },
                ));
                msgs::Detection2D {
                    header: header(time_ns),
                    results,
                    bbox: bounding_box(track.bbox),
                    id: track.track_id.to_string(),
                }
            })
            .collect(),
    }
}

/// One detection of a decision message, read: the track, its box (`[x, y, w, h]`), its
/// probability and, when the detector says it, its decision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReadDecision {
    /// Track id (`id`, a decimal number).
    pub track_id: u32,
    /// `[x, y, w, h]`, px.
    pub bbox: [f32; 4],
    /// The `intent` score (none: the detector's warm-up).
    pub probability: Option<f64>,
    /// The `decided` score ≥ 0.5 (none: the bench's rule decides).
    pub decided: Option<bool>,
}

/// Reads a decision message's detections, each checked: a numeric `id`, a finite box and
/// scores in [0, 1].
pub fn read_decisions(message: &msgs::Detection2DArray) -> Result<Vec<ReadDecision>> {
    let topic = DECISIONS.name;
    message
        .detections
        .iter()
        .enumerate()
        .map(|(i, detection)| {
            let track_id = detection.id.trim().parse::<u32>().map_err(|_| {
                Error::bad_message(
                    topic,
                    format!(
                        "detections[{i}].id {:?}: expected the track id, a whole number (perception's, or the detector's own)",
                        detection.id
                    ),
                )
            })?;
            let b = &detection.bbox;
            let (cx, cy) = (b.center.position.x, b.center.position.y);
            if ![cx, cy, b.size_x, b.size_y].iter().all(|v| v.is_finite()) {
                return Err(Error::bad_message(
                    topic,
                    format!("detections[{i}].bbox: expected finite numbers"),
                ));
            }
            #[allow(clippy::cast_possible_truncation)]
            let bbox = [
                (cx - b.size_x / 2.0) as f32,
                (cy - b.size_y / 2.0) as f32,
                b.size_x as f32,
                b.size_y as f32,
            ];
            let mut probability = None;
            let mut decided = None;
            for (j, result) in detection.results.iter().enumerate() {
                let score = result.hypothesis.score;
                let field = || format!("detections[{i}].results[{j}]");
                let known = [INTENT_CLASS, DECIDED_CLASS];
                if known.contains(&result.hypothesis.class_id.as_str())
                    && !(0.0..=1.0).contains(&score)
                {
                    return Err(Error::bad_message(
                        topic,
                        format!("{} score {score}: expected 0 to 1", field()),
                    ));
                }
                match result.hypothesis.class_id.as_str() {
                    INTENT_CLASS => probability = Some(score),
                    DECIDED_CLASS => decided = Some(score >= 0.5),
                    _ => {}
                }
            }
            Ok(ReadDecision {
                track_id,
                bbox,
                probability,
                decided,
            })
        })
        .collect()
}

/// The decisions of one frame as the bench's intent state, each track's rule state from
/// `detectors` (one per track, updated here) where the detector does not decide itself.
pub fn intent_state(
    frame: u64,
    decisions: &[ReadDecision],
    config: hri_intent::DetectorConfig,
    detectors: &mut std::collections::BTreeMap<u32, (hri_intent::OnlineDetector, bool)>,
) -> Result<IntentMessage> {
    let mut tracks = Vec::with_capacity(decisions.len());
    for decision in decisions {
        let (detector, decided_before) = match detectors.entry(decision.track_id) {
            std::collections::btree_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::btree_map::Entry::Vacant(e) => {
                e.insert((hri_intent::OnlineDetector::new(config)?, false))
            }
        };
        let rule = detector.update_frame(decision.probability);
        let decided = decision.decided.unwrap_or(rule.decided);
        let first_decision = decided && !*decided_before;
        *decided_before |= decided;
        tracks.push(TrackIntent {
            track_id: decision.track_id,
            probability: decision.probability,
            run: rule.run,
            decided,
            first_decision,
            bbox: decision.bbox,
        });
    }
    Ok(IntentMessage {
        version: crate::wire::topics::WIRE_VERSION,
        frame,
        tau: config.tau,
        k_run: config.k_run,
        tracks,
    })
}

/// `ROS_DOMAIN_ID` as ROS reads it (0 when unset), or `explicit`.
pub fn domain_from(explicit: Option<u32>) -> Result<u32> {
    if let Some(domain) = explicit {
        return Ok(domain);
    }
    match std::env::var("ROS_DOMAIN_ID") {
        Err(_) => Ok(0),
        Ok(text) if text.trim().is_empty() => Ok(0),
        Ok(text) => text.trim().parse().map_err(|_| {
            Error::invalid(
                "ROS_DOMAIN_ID",
                format!("{text:?}: expected a whole number (the ROS 2 domain)"),
            )
        }),
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// Bytes captured from ROS 2 Jazzy's talker (rmw_zenoh_cpp 0.2.13, domain 87): its
    /// publisher's token, one sample's key, attachment and payload ("Hello World: 3").
    const TALKER_TOKEN: &str = "@ros2_lv/87/78cf7f7f723020cd89f943acf3eb2710/0/11/MP/%/%/talker/%chatter/std_msgs::msg::dds_::String_/RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18/::,7:,:,:,,";
    const TALKER_KEY: &str = "87/chatter/std_msgs::msg::dds_::String_/RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18";
    const TALKER_ATTACHMENT: &str =
        "0300000000000000dca5f02d39ace8181031b1bb10e2fda68e3b7018e216540748";
    const TALKER_PAYLOAD: &str = "000100000f00000048656c6c6f20576f726c643a203300";

    fn hex(text: &str) -> Vec<u8> {
        (0..text.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&text[i..i + 2], 16).unwrap())
            .collect()
    }

    const CHATTER: RosTopic = RosTopic {
        name: "/chatter",
        type_name: "std_msgs/msg/String",
        hash: STRING_HASH,
        direction: Direction::Publishes,
        what: "",
    };

    #[test]
    fn keys_attachment_gid_and_payload_are_the_talkers() {
        assert_eq!(data_key(87, &CHATTER), TALKER_KEY);
        let attachment_bytes = hex(TALKER_ATTACHMENT);
        let (sequence, stamp, talker_gid) = read_attachment(&attachment_bytes).unwrap();
        assert_eq!(sequence, 3);
        assert!(stamp > 1_700_000_000_000_000_000);
        assert_eq!(talker_gid, gid(TALKER_TOKEN));
        assert_eq!(attachment(sequence, stamp, &talker_gid), attachment_bytes);
        let message: msgs::StringMessage = decode("chatter", &hex(TALKER_PAYLOAD)).unwrap();
        assert_eq!(message.data, "Hello World: 3");
        assert_eq!(encode("chatter", &message).unwrap(), hex(TALKER_PAYLOAD));
        for bad in [
            &attachment_bytes[..20],
            &attachment_bytes[..attachment_bytes.len() - 1],
        ] {
            assert!(read_attachment(bad).is_err());
        }
    }

    #[test]
    fn the_bench_tokens_have_the_talkers_shape() {
        let graph = RosGraph {
            domain: 87,
            zid: "78cf7f7f723020cd89f943acf3eb2710".into(),
        };
        let talker_like = TALKER_TOKEN
            .replace("/0/11/", "/0/1/")
            .replace(
                "/talker/%chatter/",
                "/hri_bench/%hri_bench%camera%image_raw/",
            )
            .replace(
                "std_msgs::msg::dds_::String_",
                "sensor_msgs::msg::dds_::Image_",
            )
            .replace(STRING_HASH, IMAGE_HASH)
            .replace("::,7:", "::,10:");
        assert_eq!(graph.entity_token(&IMAGE), talker_like);
        assert!(
            graph
                .entity_token(&DECISIONS)
                .contains("/0/7/MS/%/%/hri_bench/")
        );
        assert_eq!(
            graph.node_token(),
            "@ros2_lv/87/78cf7f7f723020cd89f943acf3eb2710/0/0/NN/%/%/hri_bench"
        );
        assert_eq!(
            data_key(0, &IMAGE),
            format!("0/hri_bench/camera/image_raw/sensor_msgs::msg::dds_::Image_/{IMAGE_HASH}")
        );
    }

    #[test]
    fn every_topic_type_has_its_definition_and_the_cdr_survives() {
        for topic in ROS_TOPICS {
            assert!(msgs::ros2msg_schema(topic.type_name).is_some(), "{topic:?}");
        }
        let array = msgs::Detection2DArray {
            header: header(1_500_000_000),
            detections: vec![msgs::Detection2D {
                header: header(1_500_000_000),
                results: vec![
                    hypothesis(INTENT_CLASS, 0.75),
                    hypothesis(DECIDED_CLASS, 1.0),
                ],
                bbox: bounding_box([10.0, 20.0, 30.0, 40.0]),
                id: "3".into(),
            }],
        };
        let bytes = encode("decisions", &array).unwrap();
        let back: msgs::Detection2DArray = decode("decisions", &bytes).unwrap();
        assert_eq!(back, array);
        let read = read_decisions(&back).unwrap();
        assert_eq!(
            read,
            vec![ReadDecision {
                track_id: 3,
                bbox: [10.0, 20.0, 30.0, 40.0],
                probability: Some(0.75),
                decided: Some(true),
            }]
        );
        let mut bad = array.clone();
        bad.detections[0].id = "person-3".into();
        let error = read_decisions(&bad).err().unwrap().to_string();
        assert!(error.contains("detections[0].id \"person-3\""), "{error}");
        bad = array;
        bad.detections[0].results[0].hypothesis.score = 1.5;
        let error = read_decisions(&bad).err().unwrap().to_string();
        assert!(error.contains("results[0] score 1.5"), "{error}");
        assert!(decode::<msgs::StringMessage>("x", &[0, 1]).is_err());
        assert!(decode::<msgs::StringMessage>("x", &[7, 7, 0, 0, 1, 0, 0, 0, 0]).is_err());
    }

    /// Without a `decided` hypothesis the bench's rule decides on the probabilities: k_run
    /// frames ≥ τ, the first of them the onset.
    #[test]
    fn probabilities_alone_are_decided_by_the_rule() {
        let config = hri_intent::DetectorConfig::default();
        let mut detectors = std::collections::BTreeMap::new();
        let mut onsets = Vec::new();
        for frame in 0..12u64 {
            let decision = ReadDecision {
                track_id: 1,
                bbox: [0.0; 4],
                probability: (frame >= 2).then_some(0.9),
                decided: None,
            };
            let state = intent_state(frame, &[decision], config, &mut detectors).unwrap();
            if state.tracks[0].first_decision {
                onsets.push(frame);
            }
        }
        let k_run = u64::try_from(config.k_run).unwrap();
        assert_eq!(onsets, vec![2 + k_run - 1]);
    }
}
