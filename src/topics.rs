//! Every topic and message of the bench, in one place. The wire format, so that a node in any
//! language can join:
//!
//! - Keys are `hri/<run>/<topic>`; `<run>` keeps concurrent runs apart.
//! - `camera/image` is binary: the 32-byte header below, then `width × height × 3` bytes of RGB8,
//!   rows top to bottom. Header (little-endian): `b"HRIF"`, u16 version (1), u16 encoding
//!   (1 = rgb8), u64 frame, u64 sim time in ns, u32 width, u32 height.
//! - Every other topic is UTF-8 JSON of the struct named in [`TOPICS`], with a `version` field.

use serde::{Deserialize, Serialize};

/// Wire version of every message.
pub const WIRE_VERSION: u16 = 1;

/// (topic, producer → consumers, message type).
pub const TOPICS: [(&str, &str, &str); 10] = [
    (
        CAMERA_IMAGE,
        "sim → perception, recorder",
        "binary FrameHeader + RGB8",
    ),
    (CAMERA_INFO, "sim → perception, arm, recorder", "CameraInfo"),
    (TRUTH_PEOPLE, "sim → scorer, recorder", "TruthMessage"),
    (ARM_STATE, "sim → arm, scorer, recorder", "ArmState"),
    (
        PERCEPTION_PEOPLE,
        "perception → intent, arm, recorder",
        "PeopleMessage",
    ),
    (
        INTENT_STATE,
        "intent → arm, scorer, recorder",
        "IntentMessage",
    ),
    (ARM_COMMAND, "arm → sim, scorer, recorder", "ArmCommand"),
    (RUN_CONTROL, "runner → nodes", "Control"),
    (NODE_STATUS, "nodes → runner", "NodeStatus"),
    (
        NODE_READY,
        "nodes → runner (answer to each start)",
        "NodeReady",
    ),
];

/// Camera frames.
pub const CAMERA_IMAGE: &str = "camera/image";
/// Intrinsics and extrinsics of each frame.
pub const CAMERA_INFO: &str = "camera/info";
/// Ground truth per person, with the intent label.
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
const HEADER_LEN: usize = 32;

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
pub fn decode_frame(bytes: &[u8]) -> anyhow::Result<(FrameHeader, &[u8])> {
    anyhow::ensure!(
        bytes.len() >= HEADER_LEN,
        "camera/image: {} bytes, shorter than the 32-byte header",
        bytes.len()
    );
    anyhow::ensure!(
        &bytes[..4] == MAGIC,
        "camera/image: bad magic {:?}, expected HRIF",
        &bytes[..4]
    );
    let u16_at = |i: usize| u16::from_le_bytes([bytes[i], bytes[i + 1]]);
    let u32_at =
        |i: usize| u32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    let u64_at = |i: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&bytes[i..i + 8]);
        u64::from_le_bytes(b)
    };
    anyhow::ensure!(
        u16_at(4) == WIRE_VERSION,
        "camera/image: version {}, expected {WIRE_VERSION}",
        u16_at(4)
    );
    anyhow::ensure!(
        u16_at(6) == 1,
        "camera/image: encoding {}, expected 1 (rgb8)",
        u16_at(6)
    );
    let header = FrameHeader {
        frame: u64_at(8),
        time_ns: u64_at(16),
        width: u32_at(24),
        height: u32_at(28),
    };
    let body = &bytes[HEADER_LEN..];
    anyhow::ensure!(
        body.len() == header.width as usize * header.height as usize * 3,
        "camera/image: {} bytes of pixels for {}×{} rgb8",
        body.len(),
        header.width,
        header.height
    );
    Ok((header, body))
}

/// `camera/info`.
#[derive(Debug, Clone, Serialize, Deserialize)]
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
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TruthMessage {
    /// Wire version.
    pub version: u16,
    /// Frame index.
    pub frame: u64,
    /// Sim time, s.
    pub time: f64,
    /// People in the scene.
    pub people: Vec<crate::world::LabelledTruth>,
}

/// `arm/state`.
#[derive(Debug, Clone, Serialize, Deserialize)]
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
#[derive(Debug, Clone, Serialize, Deserialize)]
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
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrackIntent {
    /// Perception track id.
    pub track_id: u32,
    /// Probability of intent for the newest frame.
    pub probability: f64,
    /// Consecutive frames ≥ τ.
    pub run: usize,
    /// Decision rule holds now.
    pub decided: bool,
    /// First frame of this track's decision.
    pub onset: bool,
    /// Box, px (for the arm and the scorer).
    #[serde(rename = "box")]
    pub bbox: [f32; 4],
}

/// `intent/state`.
#[derive(Debug, Clone, Serialize, Deserialize)]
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
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ArmCommand {
    /// Wire version.
    pub version: u16,
    /// The frame this answers.
    pub frame: u64,
    /// `idle`, `track` or `greet`.
    pub behaviour: String,
    /// Joint targets to move to, if any.
    pub targets: Option<Vec<f64>>,
    /// The track the arm attends to.
    pub track_id: Option<u32>,
}

/// `run/control`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Control {
    /// A new case starts: nodes reset their state (once per label; the runner repeats the
    /// message until every node has answered `node/ready`).
    Start {
        /// Case label, unique within the run.
        case: String,
    },
    /// The run is over: nodes exit.
    Stop,
}

/// `node/status`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct NodeStatus {
    /// Node name.
    pub node: String,
    /// What went wrong.
    pub error: String,
}

/// `node/ready`: sent by a node for every `run/control` start; the runner starts a case only
/// when every node has answered, so no frame goes to a node that is still loading.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct NodeReady {
    /// Node name.
    pub node: String,
    /// The case it reset for.
    pub case: String,
}
