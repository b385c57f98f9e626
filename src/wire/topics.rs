//! Every topic and message of the bench, in one place. The wire format, so that a node in any
//! language can join:
//!
//! - Keys are `hri/<run>/<topic>`; `<run>` keeps concurrent runs apart.
//! - `camera/image` is binary: the [`HEADER_LEN`]-byte header laid out in
//!   [`FRAME_HEADER_LAYOUT`], then `width × height × 3` bytes of RGB8, rows top to bottom.
//! - Every other topic is UTF-8 JSON of the struct named in [`TOPICS`], with a `version` field;
//!   [`message_schema`] gives its JSON Schema, generated from the Rust type (`hri-bench topics
//!   --schema DIR` writes them, and every trace carries them in its schema records).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Wire version of every message (2: warm-up frames carry no probability, the arm's behaviour
/// is an enum).
pub const WIRE_VERSION: u16 = 2;

/// Every topic with its message type and what it carries. Who publishes and who subscribes is
/// declared by the participants themselves ([`crate::running::nodes::topic_flows`]).
pub const TOPICS: [(&str, &str, &str); 11] = [
    (
        CAMERA_IMAGE,
        "binary FrameHeader + RGB8",
        "the arm camera's frames",
    ),
    (
        CAMERA_INFO,
        "CameraInfo",
        "intrinsics and pose of each frame's camera",
    ),
    (
        TRUTH_PEOPLE,
        "TruthMessage",
        "per-person truth with the label",
    ),
    (ARM_STATE, "ArmState", "joint state and link poses"),
    (
        PERCEPTION_PEOPLE,
        "PeopleMessage",
        "tracked people with features",
    ),
    (
        INTENT_STATE,
        "IntentMessage",
        "per-track probability and decision",
    ),
    (
        ARM_COMMAND,
        "ArmCommand",
        "the arm controller's answer to each frame",
    ),
    (RUN_CONTROL, "Control", "case start and run stop"),
    (RUN_CASE, "Case", "the case a trace's frames belong to"),
    (NODE_STATUS, "NodeStatus", "a node's failure"),
    (NODE_READY, "NodeReady", "a node has reset for a case"),
];

/// Camera frames.
pub const CAMERA_IMAGE: &str = "camera/image";
/// Intrinsics and extrinsics of each frame.
pub const CAMERA_INFO: &str = "camera/info";
/// Ground truth per person, with the intent label. Written into traces by the recorder
/// in-process; never published, so no node can read the answers.
pub const TRUTH_PEOPLE: &str = "truth/people";
/// Joint state and behaviour.
pub const ARM_STATE: &str = "arm/state";
/// Tracked people with features.
pub const PERCEPTION_PEOPLE: &str = "perception/people";
/// Per-track intent probability and decision.
pub const INTENT_STATE: &str = "intent/state";
/// Joint targets or a named behaviour.
pub const ARM_COMMAND: &str = "arm/command";
/// Start/stop of a run.
pub const RUN_CONTROL: &str = "run/control";
/// The scenario case of a trace (written by the recorder only, first in each case).
pub const RUN_CASE: &str = "run/case";
/// Node errors.
pub const NODE_STATUS: &str = "node/status";
/// A node has reset for a case and is subscribed.
pub const NODE_READY: &str = "node/ready";

/// The key of `topic` in run `run`.
#[must_use]
pub fn key(run: &str, topic: &str) -> String {
    format!("hri/{run}/{topic}")
}

/// Header of a `camera/image` message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameHeader {
    /// Frame index.
    pub frame: u64,
    /// Sim time, ns.
    pub time_ns: u64,
    /// px.
    pub width: u32,
    /// px.
    pub height: u32,
}

const MAGIC: &[u8; 4] = b"HRIF";
/// Bytes of a `camera/image` header.
pub const HEADER_LEN: usize = 32;

/// The `camera/image` header field by field: name, byte offset, type (little-endian) and
/// meaning. [`encode_frame`] writes it and [`decode_frame`] reads it so (a unit test holds them
/// to it); `hri-bench topics` prints it.
pub const FRAME_HEADER_LAYOUT: [(&str, usize, &str, &str); 7] = [
    ("magic", 0, "4 bytes", "\"HRIF\""),
    ("version", 4, "u16", "the wire version (WIRE_VERSION)"),
    ("encoding", 6, "u16", "1 = rgb8"),
    ("frame", 8, "u64", "frame index"),
    ("time_ns", 16, "u64", "sim time, ns"),
    ("width", 24, "u32", "px"),
    ("height", 28, "u32", "px"),
];

/// The JSON Schema of `topic`'s message, named as traces name it (`hri.<Type>`), generated
/// from the Rust type; `None` for `camera/image` (binary) and unknown topics.
#[must_use]
pub fn message_schema(topic: &str) -> Option<(String, serde_json::Value)> {
    let schema = match topic {
        CAMERA_INFO => schemars::schema_for!(CameraInfo),
        TRUTH_PEOPLE => schemars::schema_for!(TruthMessage),
        ARM_STATE => schemars::schema_for!(ArmState),
        PERCEPTION_PEOPLE => schemars::schema_for!(PeopleMessage),
        INTENT_STATE => schemars::schema_for!(IntentMessage),
        ARM_COMMAND => schemars::schema_for!(ArmCommand),
        RUN_CONTROL => schemars::schema_for!(Control),
        RUN_CASE => schemars::schema_for!(hri_scenarios::Case),
        NODE_STATUS => schemars::schema_for!(NodeStatus),
        NODE_READY => schemars::schema_for!(NodeReady),
        _ => return None,
    };
    let name = TOPICS
        .iter()
        .find(|(t, _, _)| *t == topic)
        .map_or("message", |(_, name, _)| name);
    Some((format!("hri.{name}"), schema.to_value()))
}

/// Encodes a frame.
#[must_use]
pub fn encode_frame(header: &FrameHeader, rgb: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_LEN + rgb.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&WIRE_VERSION.to_le_bytes());
    out.extend_from_slice(&1u16.to_le_bytes());
    out.extend_from_slice(&header.frame.to_le_bytes());
    out.extend_from_slice(&header.time_ns.to_le_bytes());
    out.extend_from_slice(&header.width.to_le_bytes());
    out.extend_from_slice(&header.height.to_le_bytes());
    out.extend_from_slice(rgb);
    out
}

/// Decodes a frame, checking magic, version, encoding and length.
pub fn decode_frame(bytes: &[u8]) -> Result<(FrameHeader, &[u8])> {
    let bad = |reason: String| Err(Error::bad_message(CAMERA_IMAGE, reason));
    if bytes.len() < HEADER_LEN {
        return bad(format!(
            "{} bytes, shorter than the {HEADER_LEN}-byte header",
            bytes.len()
        ));
    }
    if &bytes[..4] != MAGIC {
        return bad(format!("bad magic {:?}, expected HRIF", &bytes[..4]));
    }
    let u16_at = |i: usize| u16::from_le_bytes([bytes[i], bytes[i + 1]]);
    let u32_at =
        |i: usize| u32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    let u64_at = |i: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&bytes[i..i + 8]);
        u64::from_le_bytes(b)
    };
    if u16_at(4) != WIRE_VERSION {
        return bad(format!(
            "wire version {}, expected {WIRE_VERSION} (a node of another hri-bench version?)",
            u16_at(4)
        ));
    }
    if u16_at(6) != 1 {
        return bad(format!("encoding {}, expected 1 (rgb8)", u16_at(6)));
    }
    let header = FrameHeader {
        frame: u64_at(8),
        time_ns: u64_at(16),
        width: u32_at(24),
        height: u32_at(28),
    };
    let body = &bytes[HEADER_LEN..];
    // Checked: a hostile header's width × height × 3 overflows even a u64.
    let expected = u64::from(header.width)
        .checked_mul(u64::from(header.height))
        .and_then(|pixels| pixels.checked_mul(3));
    if expected != Some(body.len() as u64) {
        return bad(format!(
            "{} bytes of pixels for {}×{} rgb8, expected {}",
            body.len(),
            header.width,
            header.height,
            expected.map_or("more than fits in memory".to_owned(), |e| e.to_string())
        ));
    }
    Ok((header, body))
}

/// `camera/info`.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct CameraInfo {
    /// Wire version.
    pub version: u16,
    /// Frame index.
    pub frame: u64,
    /// px.
    pub width: u32,
    /// px.
    pub height: u32,
    /// Focal lengths and principal point, px.
    pub fx: f64,
    /// px.
    pub fy: f64,
    /// px.
    pub cx: f64,
    /// px.
    pub cy: f64,
    /// Camera optical frame in the world: translation, m.
    pub translation: [f64; 3],
    /// Rotation quaternion `[x, y, z, w]`.
    pub rotation: [f64; 4],
}

/// `truth/people`.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct TruthMessage {
    /// Wire version.
    pub version: u16,
    /// Frame index.
    pub frame: u64,
    /// Sim time, s.
    pub time: f64,
    /// People in the scene.
    pub people: Vec<hri_sim::LabelledTruth>,
}

/// `arm/state`.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ArmState {
    /// Wire version.
    pub version: u16,
    /// Frame index.
    pub frame: u64,
    /// Sim time, s.
    pub time: f64,
    /// Joint positions, rad.
    pub joints: Vec<f64>,
    /// Whether a move is under way.
    pub moving: bool,
    /// Link poses in the world: (link, translation, quaternion xyzw).
    pub links: Vec<(String, [f64; 3], [f64; 4])>,
}

/// `perception/people`.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct PeopleMessage {
    /// Wire version.
    pub version: u16,
    /// Frame index.
    pub frame: u64,
    /// Sim time, ns.
    pub time_ns: u64,
    /// Tracked people.
    pub people: Vec<hri_perception::PersonObservation>,
    /// Stage timings.
    pub timings: hri_perception::StageTimings,
}

/// One track in `intent/state`.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct TrackIntent {
    /// Perception track id.
    pub track_id: u32,
    /// Probability of intent for the newest frame: the model's output for the window of the
    /// T frames ending here; `null` while the track has fewer than T frames (the warm-up, see
    /// [`hri_intent::warm_up`]).
    pub probability: Option<f64>,
    /// Consecutive frames ≥ τ.
    pub run: usize,
    /// Decision rule holds now.
    pub decided: bool,
    /// The first frame at which the rule holds on this track (the detector's own onset, not
    /// the truth's).
    pub first_decision: bool,
    /// Box, px (for the arm and the scorer).
    #[serde(rename = "box")]
    pub bbox: [f32; 4],
}

/// `intent/state`.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct IntentMessage {
    /// Wire version.
    pub version: u16,
    /// Frame index.
    pub frame: u64,
    /// τ.
    pub tau: f64,
    /// k_run.
    pub k_run: usize,
    /// Tracks of this frame.
    pub tracks: Vec<TrackIntent>,
}

/// `arm/command`.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ArmCommand {
    /// Wire version.
    pub version: u16,
    /// The frame this answers.
    pub frame: u64,
    /// What the arm is doing.
    pub behaviour: Behaviour,
    /// Joint targets to move to, if any.
    pub targets: Option<Vec<f64>>,
    /// The track the arm attends to.
    pub track_id: Option<u32>,
}

/// What the arm controller is doing, as it says in each `arm/command`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Behaviour {
    /// Nobody to attend to.
    Idle,
    /// Keeping the camera on the most likely person.
    Track,
    /// Greeting a person it decided intends to interact: turning to them, then nodding.
    Greet,
    /// The greeting is over; it stays with that person.
    Greeted,
}

/// `run/control`.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Control {
    /// A new case starts: nodes reset their state (once per label; the runner repeats the
    /// message until every node has answered `node/ready`).
    Start {
        /// Case label, unique within the run and opaque (`case-<n>`): nothing of the scenario.
        case: String,
    },
    /// The run is over: nodes exit.
    Stop,
}

/// `node/status`.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct NodeStatus {
    /// Node name.
    pub node: String,
    /// What went wrong.
    pub error: String,
}

/// `node/ready`: sent by a node for every `run/control` start; the runner starts a case only
/// when every node has answered, so no frame goes to a node that is still loading.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct NodeReady {
    /// Wire version the node speaks: the runner refuses a node of another version.
    #[serde(default)]
    pub version: u16,
    /// Node name.
    pub node: String,
    /// The case it reset for.
    pub case: String,
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn frame() -> (FrameHeader, Vec<u8>) {
        let header = FrameHeader {
            frame: 41,
            time_ns: 2_733_333_333,
            width: 4,
            height: 3,
        };
        (header, (0..36).collect())
    }

    /// The documented layout is the one the encoder writes: every field at its offset.
    #[test]
    fn the_frame_header_is_laid_out_as_documented() {
        let (header, rgb) = frame();
        let bytes = encode_frame(&header, &rgb);
        let field = |name: &str| {
            let (_, offset, kind, _) = FRAME_HEADER_LAYOUT
                .iter()
                .find(|f| f.0 == name)
                .copied()
                .unwrap();
            let len = match kind {
                "u16" => 2,
                "u32" => 4,
                "u64" => 8,
                _ => 4,
            };
            let mut value = [0u8; 8];
            value[..len].copy_from_slice(&bytes[offset..offset + len]);
            u64::from_le_bytes(value)
        };
        assert_eq!(&bytes[..4], b"HRIF");
        assert_eq!(field("version"), u64::from(WIRE_VERSION));
        assert_eq!(field("encoding"), 1);
        assert_eq!(field("frame"), header.frame);
        assert_eq!(field("time_ns"), header.time_ns);
        assert_eq!(field("width"), u64::from(header.width));
        assert_eq!(field("height"), u64::from(header.height));
        let (_, last, _, _) = FRAME_HEADER_LAYOUT[FRAME_HEADER_LAYOUT.len() - 1];
        assert_eq!(last + 4, HEADER_LEN);
    }

    /// The messages a trace may not hold (the handshake) validate against their schemas too,
    /// and a wrong one does not.
    #[test]
    fn handshake_messages_validate_against_their_schemas() {
        let validate = |topic: &str, message: serde_json::Value| {
            let (_, schema) = message_schema(topic).unwrap();
            jsonschema::validator_for(&schema)
                .unwrap()
                .is_valid(&message)
        };
        let ready = NodeReady {
            version: WIRE_VERSION,
            node: "intent".into(),
            case: "a@0".into(),
        };
        assert!(validate(NODE_READY, serde_json::to_value(&ready).unwrap()));
        let status = NodeStatus {
            node: "intent".into(),
            error: "boom".into(),
        };
        assert!(validate(
            NODE_STATUS,
            serde_json::to_value(&status).unwrap()
        ));
        for control in [Control::Start { case: "a@0".into() }, Control::Stop] {
            assert!(validate(
                RUN_CONTROL,
                serde_json::to_value(&control).unwrap()
            ));
        }
        assert!(!validate(RUN_CONTROL, serde_json::json!({"kind": "pause"})));
        assert!(!validate(
            NODE_READY,
            serde_json::json!({"version": 2, "node": 3, "case": "a"})
        ));
    }

    #[test]
    fn every_json_topic_has_a_schema() {
        for (topic, name, _) in TOPICS {
            let schema = message_schema(topic);
            if topic == CAMERA_IMAGE {
                assert!(schema.is_none());
                continue;
            }
            let (schema_name, schema) = schema.unwrap();
            assert_eq!(schema_name, format!("hri.{name}"));
            assert!(schema["$schema"].is_string(), "{topic}: {schema}");
        }
    }

    #[test]
    fn a_frame_survives_encoding() {
        let (header, rgb) = frame();
        let bytes = encode_frame(&header, &rgb);
        assert_eq!(bytes.len(), 32 + 36);
        let (decoded, pixels) = decode_frame(&bytes).unwrap();
        assert_eq!(decoded, header);
        assert_eq!(pixels, rgb.as_slice());
    }

    #[test]
    fn every_bad_header_is_refused_with_its_reason() {
        let (header, rgb) = frame();
        let good = encode_frame(&header, &rgb);
        let mut cases: Vec<(Vec<u8>, &str)> = vec![
            (good[..31].to_vec(), "shorter than the 32-byte header"),
            (Vec::new(), "0 bytes"),
        ];
        let mut magic = good.clone();
        magic[0] = b'X';
        cases.push((magic, "bad magic"));
        let mut version = good.clone();
        version[4] = 9;
        cases.push((version, "wire version 9"));
        let mut encoding = good.clone();
        encoding[6] = 2;
        cases.push((encoding, "encoding 2, expected 1"));
        cases.push((
            good[..good.len() - 1].to_vec(),
            "35 bytes of pixels for 4×3",
        ));
        let mut huge = good.clone();
        huge[24..28].copy_from_slice(&u32::MAX.to_le_bytes());
        huge[28..32].copy_from_slice(&u32::MAX.to_le_bytes());
        cases.push((huge, "bytes of pixels for 4294967295×4294967295"));
        for (bytes, expected) in cases {
            let error = decode_frame(&bytes).err().unwrap().to_string();
            assert!(
                error.starts_with("camera/image: ") && error.contains(expected),
                "{error} (expected {expected:?})"
            );
        }
    }

    #[test]
    fn messages_keep_their_wire_names() {
        let command = ArmCommand {
            version: WIRE_VERSION,
            frame: 3,
            behaviour: Behaviour::Greet,
            targets: None,
            track_id: Some(2),
        };
        let text = serde_json::to_string(&command).unwrap();
        assert!(text.contains(r#""behaviour":"greet""#), "{text}");
        let track = TrackIntent {
            track_id: 1,
            probability: None,
            run: 0,
            decided: false,
            first_decision: false,
            bbox: [1.0, 2.0, 3.0, 4.0],
        };
        let text = serde_json::to_string(&track).unwrap();
        assert!(text.contains(r#""probability":null"#) && text.contains(r#""box":"#));
        let control: Control = serde_json::from_str(r#"{"kind":"start","case":"a@0"}"#).unwrap();
        assert!(matches!(control, Control::Start { case } if case == "a@0"));
    }
}
