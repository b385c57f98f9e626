//! MCAP traces that Foxglove Studio opens: every bus message as recorded (JSON, or the camera
//! frame as `foxglove.RawImage`), plus Foxglove views built from them — keypoints and boxes
//! over the image (`foxglove.ImageAnnotations`), arm links and camera (`foxglove.FrameTransforms`)
//! and people in 3-D (`foxglove.SceneUpdate`). Chunked and indexed; `finish` writes the summary.
//! [`read_trace`] reads one back: each case with its frames and truth, for `replay`.
//!
//! A trace of several cases lays them end to end on one timeline: each case starts
//! [`CASE_GAP_NS`] after the previous one's last message, with a `foxglove.Log` marker on
//! `/run/log` and its `/run/case` record there, and every frame carries its case's name on
//! `/run/frame`. Times count from the run's start (a real epoch, [`TraceClock::RunStart`]) or
//! from zero ([`TraceClock::Sim`]).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use base64::Engine;
use hri_perception::Frame;
use hri_scenarios::Case;
use serde_json::{Value, json};

use std::sync::Arc;

use crate::error::{Error, Result};
use crate::wire::live::LiveView;
use crate::wire::topics::{CameraInfo, IntentMessage, PeopleMessage, TruthMessage};

/// Turns an MCAP error into ours, naming the file.
fn mcap_error(path: &Path, what: &str, error: impl std::fmt::Display) -> Error {
    Error::bad_file(path, format!("{what}: {error}"))
}

/// Decodes a recorded JSON message.
fn json_of<T: serde::de::DeserializeOwned>(topic: &str, payload: &[u8]) -> Result<T> {
    serde_json::from_slice(payload).map_err(|e| Error::bad_message(topic, format!("bad JSON: {e}")))
}

/// Decodes a JSON message read back from the trace at `path`, naming the file if it is bad.
fn json_in<T: serde::de::DeserializeOwned>(path: &Path, topic: &str, payload: &[u8]) -> Result<T> {
    serde_json::from_slice(payload)
        .map_err(|e| Error::bad_file(path, format!("a {topic} message is not valid JSON: {e}")))
}

/// Encodes a JSON value.
fn bytes_of(value: &Value) -> Vec<u8> {
    // A `Value` always serialises.
    value.to_string().into_bytes()
}

const RAW_IMAGE_SCHEMA: &str = r#"{"title":"foxglove.RawImage","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"frame_id":{"type":"string"},"width":{"type":"integer"},"height":{"type":"integer"},"encoding":{"type":"string"},"step":{"type":"integer"},"data":{"type":"string","contentEncoding":"base64"}}}"#;

/// The trace layout this version writes (topics, payloads, the case record, cases end to end).
/// A reader refuses a format it does not know, which it would misread; bump it when any of
/// those change.
pub const TRACE_FORMAT: u32 = 2;
/// The formats this version reads: format 1 logged every case from time zero, which reads the
/// same way (each case's times count from its `/run/case` record).
const READABLE_FORMATS: [u32; 2] = [1, 2];
/// The gap between one case's last message and the next case's first, ns.
pub const CASE_GAP_NS: u64 = 1_000_000_000;

/// What a trace's timestamps count from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum TraceClock {
    /// The run's start as a real (Unix) epoch: Foxglove shows the date and time of the run.
    #[default]
    RunStart,
    /// Zero: the first case's sim time as is; traces of the same run are byte for byte equal.
    Sim,
}

impl TraceClock {
    /// The time of the first case's start, ns.
    fn origin_ns(self) -> u64 {
        match self {
            Self::RunStart => std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)),
            Self::Sim => 0,
        }
    }
}
/// The MCAP metadata record that carries [`TRACE_FORMAT`], written first.
const FORMAT_RECORD: &str = "hri-bench";
const FORMAT_KEY: &str = "trace_format";

/// An MCAP writer with one channel per topic.
pub struct Trace {
    path: PathBuf,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    channels: BTreeMap<String, u16>,
    schemas: BTreeMap<String, u16>,
    sequence: u32,
    /// Where the timeline starts, ns.
    origin_ns: u64,
    /// What is added to a time within the current case (its start on the timeline), ns.
    case_start_ns: u64,
    /// The latest time written, ns (`None` before the first message).
    last_ns: Option<u64>,
    /// The current case's name, for `/run/frame`.
    case_name: String,
    /// Whether an MCAP file is written (not for a live view alone).
    file: bool,
    /// The live view every message also goes to, with each schema's text once resolved.
    live: Option<(Arc<LiveView>, BTreeMap<String, String>)>,
    /// Whether the camera, arm, perception and intent messages are also written as ROS 2
    /// messages (`ros2msg` schemas, CDR) on the ROS 2 topics of [`crate::wire::ros2`].
    ros2: bool,
}

fn stamp(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

/// The `foxglove.RawImage` JSON of an RGB8 frame, written out directly: its base64 pixels are
/// most of a trace's bytes, and a `serde_json::Value` copied them twice and scanned every
/// character for escaping, which base64 never needs (ARCHITECTURE, "What is left outside the
/// networks", has the perf samples of a recorded corridor run before and after). The bytes are
/// those `serde_json` writes for the same object, keys in its sorted order (a unit test
/// compares).
fn raw_image_json(width: u32, height: u32, rgb: &[u8], time_ns: u64) -> Vec<u8> {
    let mut out = String::with_capacity(rgb.len().div_ceil(3) * 4 + 160);
    out.push_str("{\"data\":\"");
    base64::engine::general_purpose::STANDARD.encode_string(rgb, &mut out);
    out.push_str(&format!(
        "\",\"encoding\":\"rgb8\",\"frame_id\":\"camera\",\"height\":{height},\"step\":{step},\
         \"timestamp\":{{\"nsec\":{nsec},\"sec\":{sec}}},\"width\":{width}}}",
        step = u64::from(width) * 3,
        nsec = time_ns % 1_000_000_000,
        sec = time_ns / 1_000_000_000,
    ));
    out.into_bytes()
}

impl Trace {
    /// Creates `path`.
    pub fn create(path: &Path) -> Result<Self> {
        let writer = open_mcap(path, TRACE_FORMAT)?;
        Ok(Self {
            path: path.to_path_buf(),
            writer: Some(writer),
            channels: BTreeMap::new(),
            schemas: BTreeMap::new(),
            sequence: 0,
            origin_ns: TraceClock::default().origin_ns(),
            case_start_ns: 0,
            last_ns: None,
            case_name: String::new(),
            file: true,
            live: None,
            ros2: false,
        })
    }

    /// A trace that writes no file, only streams to `live` (a run with `--live` and no trace).
    #[must_use]
    pub fn live_only(live: Arc<LiveView>) -> Self {
        Self {
            path: PathBuf::from("(live view)"),
            writer: None,
            channels: BTreeMap::new(),
            schemas: BTreeMap::new(),
            sequence: 0,
            origin_ns: TraceClock::default().origin_ns(),
            case_start_ns: 0,
            last_ns: None,
            case_name: String::new(),
            file: false,
            live: Some((live, BTreeMap::new())),
            ros2: false,
        }
    }

    /// The same trace, every message also streamed to `live`.
    #[must_use]
    pub fn with_live(mut self, live: Option<Arc<LiveView>>) -> Self {
        self.live = live.map(|live| (live, BTreeMap::new()));
        self
    }

    /// The same trace, also holding every camera, arm, perception and intent message as ROS 2
    /// data (`ros2msg` schemas, CDR) for ROS tools and Foxglove's ROS panels.
    #[must_use]
    pub fn with_ros2(mut self, on: bool) -> Self {
        self.ros2 = on;
        self
    }

    /// The same trace with its times counted from `clock`'s origin (before anything is
    /// recorded).
    #[must_use]
    pub fn with_clock(mut self, clock: TraceClock) -> Self {
        self.origin_ns = clock.origin_ns();
        self
    }

    /// Starts a case on the timeline: [`CASE_GAP_NS`] after the last message (at the origin
    /// for the first), its `/run/case` record (`payload`) first, then a marker on `/run/log`.
    fn begin_case(&mut self, case: &Value, payload: &[u8]) -> Result<()> {
        self.case_start_ns = self
            .last_ns
            .map_or(self.origin_ns, |last| last.saturating_add(CASE_GAP_NS));
        self.case_name = case["name"].as_str().unwrap_or("unnamed").to_owned();
        let at = self.case_start_ns;
        self.write("/run/case", "hri.Case", OBJECT_SCHEMA, at, payload)?;
        let marker = json!({
            "timestamp": stamp(at), "level": 2, "name": "hri-bench",
            "message": format!("case {} begins", self.case_name), "file": "", "line": 0,
        });
        self.write(
            "/run/log",
            "foxglove.Log",
            OBJECT_SCHEMA,
            at,
            &bytes_of(&marker),
        )
    }
    fn writer(&mut self) -> Result<&mut mcap::Writer<BufWriter<File>>> {
        let path = self.path.clone();
        self.writer
            .as_mut()
            .ok_or_else(|| Error::bad_file(&path, "the trace is already finished"))
    }

    fn channel(&mut self, topic: &str, schema: &str, schema_text: &str) -> Result<u16> {
        if let Some(id) = self.channels.get(topic) {
            return Ok(*id);
        }
        let text = resolved_schema(schema, schema_text);
        self.add_channel(topic, schema, ("jsonschema", &text), "json")
    }

    /// Declares `topic` with its schema (`name`, `(encoding, text)`, added once per name) and
    /// its messages' encoding.
    fn add_channel(
        &mut self,
        topic: &str,
        name: &str,
        (schema_encoding, text): (&str, &str),
        message_encoding: &str,
    ) -> Result<u16> {
        let path = self.path.clone();
        let known = self.schemas.get(name).copied();
        let writer = self.writer()?;
        let schema_id = match known {
            Some(id) => id,
            None => writer
                .add_schema(name, schema_encoding, text.as_bytes())
                .map_err(|e| mcap_error(&path, "adding a schema", e))?,
        };
        self.schemas.insert(name.to_owned(), schema_id);
        let id = self
            .writer()?
            .add_channel(schema_id, topic, message_encoding, &BTreeMap::new())
            .map_err(|e| mcap_error(&path, "adding a channel", e))?;
        self.channels.insert(topic.to_owned(), id);
        Ok(id)
    }

    /// Writes `message` as ROS 2 data on `topic` (with [`Self::with_ros2`], to a file).
    fn write_ros2<T: serde::Serialize>(
        &mut self,
        topic: &crate::wire::ros2::RosTopic,
        time_ns: u64,
        message: &T,
    ) -> Result<()> {
        if !(self.ros2 && self.file) {
            return Ok(());
        }
        let data = crate::wire::ros2::encode(topic.name, message)?;
        let channel_id = match self.channels.get(topic.name) {
            Some(id) => *id,
            None => {
                let text =
                    crate::wire::ros2::msgs::ros2msg_schema(topic.type_name).unwrap_or_default();
                self.add_channel(topic.name, topic.type_name, ("ros2msg", &text), "cdr")?
            }
        };
        self.last_ns = Some(self.last_ns.map_or(time_ns, |last| last.max(time_ns)));
        self.write_message(channel_id, topic.name, time_ns, &data)
    }

    /// Writes one message on a declared channel at `time_ns` (log and publish time).
    fn write_message(
        &mut self,
        channel_id: u16,
        topic: &str,
        time_ns: u64,
        data: &[u8],
    ) -> Result<()> {
        self.sequence += 1;
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: time_ns,
            publish_time: time_ns,
        };
        let path = self.path.clone();
        self.writer()?
            .write_to_known_channel(&header, data)
            .map_err(|e| mcap_error(&path, &format!("writing {topic}"), e))
    }

    /// The ROS 2 messages of one bus message (with [`Self::with_ros2`]).
    fn record_ros2(&mut self, topic: &str, payload: &[u8], time_ns: u64) -> Result<()> {
        use crate::wire::ros2;
        use crate::wire::topics::{ARM_STATE, CAMERA_INFO, INTENT_STATE, PERCEPTION_PEOPLE};
        if !(self.ros2 && self.file) {
            return Ok(());
        }
        match topic {
            CAMERA_INFO => {
                let info: CameraInfo = json_of(topic, payload)?;
                self.write_ros2(
                    &ros2::CAMERA_INFO,
                    time_ns,
                    &ros2::camera_info(time_ns, &info),
                )
            }
            ARM_STATE => {
                let arm: crate::wire::topics::ArmState = json_of(topic, payload)?;
                self.write_ros2(
                    &ros2::JOINT_STATES,
                    time_ns,
                    &ros2::joint_state(time_ns, &arm),
                )
            }
            PERCEPTION_PEOPLE => {
                let people: crate::wire::topics::PeopleMessage = json_of(topic, payload)?;
                self.write_ros2(&ros2::PEOPLE, time_ns, &ros2::people(time_ns, &people))?;
                self.write_ros2(&ros2::FEATURES, time_ns, &ros2::features(&people))
            }
            INTENT_STATE => {
                let intent: crate::wire::topics::IntentMessage = json_of(topic, payload)?;
                self.write_ros2(
                    &ros2::DECISIONS,
                    time_ns,
                    &ros2::decisions(time_ns, &intent),
                )
            }
            _ => Ok(()),
        }
    }

    fn write(
        &mut self,
        topic: &str,
        schema: &str,
        schema_text: &str,
        time_ns: u64,
        data: &[u8],
    ) -> Result<()> {
        self.last_ns = Some(self.last_ns.map_or(time_ns, |last| last.max(time_ns)));
        if let Some((live, texts)) = self.live.as_mut() {
            let text = texts
                .entry(schema.to_owned())
                .or_insert_with(|| resolved_schema(schema, schema_text));
            live.log(topic, schema, text, time_ns, data);
        }
        if !self.file {
            return Ok(());
        }
        let channel_id = self.channel(topic, schema, schema_text)?;
        self.write_message(channel_id, topic, time_ns, data)
    }

    /// Records a camera frame (RGB8 rows of `width × height`) at sim time `time_ns`, as
    /// recording its `camera/image` message would, without the wire header: the runner records
    /// its own frames so, after they are on the bus.
    pub fn record_image(
        &mut self,
        width: u32,
        height: u32,
        rgb: &[u8],
        time_ns: u64,
    ) -> Result<()> {
        let time_ns = self.case_start_ns.saturating_add(time_ns);
        self.write_image(width, height, rgb, time_ns)
    }

    /// [`Self::record_image`] at a time on the timeline.
    fn write_image(&mut self, width: u32, height: u32, rgb: &[u8], time_ns: u64) -> Result<()> {
        if self.ros2 && self.file {
            let image = crate::wire::ros2::image(time_ns, width, height, rgb);
            self.write_ros2(&crate::wire::ros2::IMAGE, time_ns, &image)?;
        }
        let message = raw_image_json(width, height, rgb, time_ns);
        self.write(
            "/camera/image",
            "foxglove.RawImage",
            RAW_IMAGE_SCHEMA,
            time_ns,
            &message,
        )
    }

    /// Records one bus message (`topic` without the run prefix) at sim time `time_ns` of its
    /// case, plus the Foxglove views derived from it. A `run/case` record starts a case on the
    /// timeline.
    pub fn record(&mut self, topic: &str, payload: &[u8], time_ns: u64) -> Result<()> {
        if topic == crate::wire::topics::RUN_CASE {
            let case: Value = json_of(topic, payload)?;
            return self.begin_case(&case, payload);
        }
        let time_ns = self.case_start_ns.saturating_add(time_ns);
        self.record_ros2(topic, payload, time_ns)?;
        match topic {
            crate::wire::topics::CAMERA_IMAGE => {
                let (header, rgb) = crate::wire::topics::decode_frame(payload)?;
                self.write_image(header.width, header.height, rgb, time_ns)
            }
            crate::wire::topics::CAMERA_INFO => self.record_camera_info(topic, payload, time_ns),
            crate::wire::topics::ARM_STATE => self.record_arm_state(topic, payload, time_ns),
            crate::wire::topics::TRUTH_PEOPLE => self.record_truth(topic, payload, time_ns),
            crate::wire::topics::PERCEPTION_PEOPLE => {
                self.record_perception(topic, payload, time_ns)
            }
            crate::wire::topics::INTENT_STATE => self.record_intent(topic, payload, time_ns),
            other => {
                let name = crate::wire::topics::TOPICS
                    .iter()
                    .find(|(topic, _, _)| *topic == other)
                    .map_or_else(
                        || format!("hri.{}", other.replace('/', "_")),
                        |(_, name, _)| format!("hri.{name}"),
                    );
                self.write(&format!("/{other}"), &name, OBJECT_SCHEMA, time_ns, payload)
            }
        }
    }

    /// The camera's info, and its pose as a transform.
    fn record_camera_info(&mut self, topic: &str, payload: &[u8], time_ns: u64) -> Result<()> {
        self.write(
            "/camera/info",
            "hri.CameraInfo",
            OBJECT_SCHEMA,
            time_ns,
            payload,
        )?;
        let info: CameraInfo = json_of(topic, payload)?;
        let transform = transform_json(time_ns, "world", "camera", info.translation, info.rotation);
        self.write(
            "/tf/camera",
            "foxglove.FrameTransforms",
            OBJECT_SCHEMA,
            time_ns,
            &bytes_of(&json!({"transforms": [transform]})),
        )
    }

    /// The arm's state, and its links' poses as transforms.
    fn record_arm_state(&mut self, topic: &str, payload: &[u8], time_ns: u64) -> Result<()> {
        self.write(
            "/arm/state",
            "hri.ArmState",
            OBJECT_SCHEMA,
            time_ns,
            payload,
        )?;
        let state: crate::wire::topics::ArmState = json_of(topic, payload)?;
        let transforms: Vec<Value> = state
            .links
            .iter()
            .map(|(link, t, q)| transform_json(time_ns, "world", link, *t, *q))
            .collect();
        self.write(
            "/tf",
            "foxglove.FrameTransforms",
            OBJECT_SCHEMA,
            time_ns,
            &bytes_of(&json!({"transforms": transforms})),
        )
    }

    /// The truth, and its views: keypoint spheres, labels, boxes over the image.
    fn record_truth(&mut self, topic: &str, payload: &[u8], time_ns: u64) -> Result<()> {
        self.write(
            "/truth/people",
            "hri.TruthMessage",
            OBJECT_SCHEMA,
            time_ns,
            payload,
        )?;
        let truth: TruthMessage = json_of(topic, payload)?;
        // The case's name on every frame, for Foxglove's panels and for a reader of the
        // timeline.
        let frame = RunFrame {
            case: self.case_name.clone(),
            frame: truth.frame,
            sim_time_s: truth.time,
        };
        self.write(
            "/run/frame",
            "hri.RunFrame",
            OBJECT_SCHEMA,
            time_ns,
            &serialized(&frame),
        )?;
        let entities: Vec<Value> = truth.people.iter().map(|p| {
            let spheres: Vec<Value> = p.truth.keypoints_3d.iter().map(|k| json!({
                "pose": {"position": {"x": k[0], "y": k[1], "z": k[2]}, "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}},
                "size": {"x": 0.06, "y": 0.06, "z": 0.06},
                "color": if p.label == 1 { json!({"r": 1.0, "g": 0.3, "b": 0.1, "a": 1.0}) } else { json!({"r": 0.2, "g": 0.6, "b": 1.0, "a": 1.0}) },
            })).collect();
            json!({
                "timestamp": stamp(time_ns), "frame_id": "world", "id": format!("person-{}", p.id),
                "lifetime": {"sec": 0, "nsec": 200_000_000}, "frame_locked": false, "metadata": [],
                "arrows": [], "cubes": [], "spheres": spheres, "cylinders": [], "lines": [],
                "triangles": [], "texts": [], "models": [],
            })
        }).collect();
        self.write(
            "/people",
            "foxglove.SceneUpdate",
            OBJECT_SCHEMA,
            time_ns,
            &bytes_of(&json!({"deletions": [], "entities": entities})),
        )?;
        let labels = TruthLabels {
            frame: truth.frame,
            people: truth
                .people
                .iter()
                .map(|p| PersonLabel {
                    id: p.id,
                    label: p.label,
                })
                .collect(),
        };
        self.write(
            "/truth/labels",
            "hri.TruthLabels",
            OBJECT_SCHEMA,
            time_ns,
            &serialized(&labels),
        )?;
        // The truth boxes over the image, magenta (perception's are green), with the
        // label: what the detector should have seen.
        let mut boxes = Vec::new();
        let mut texts = Vec::new();
        for person in &truth.people {
            let Some([x, y, w, h]) = person.truth.bbox else {
                continue;
            };
            boxes.push(json!({
                "timestamp": stamp(time_ns), "type": 2,
                "points": [{"x": x, "y": y}, {"x": x + w, "y": y}, {"x": x + w, "y": y + h}, {"x": x, "y": y + h}],
                "outline_color": {"r": 1.0, "g": 0.1, "b": 0.9, "a": 1.0}, "outline_colors": [],
                "fill_color": {"r": 0, "g": 0, "b": 0, "a": 0}, "thickness": 1,
            }));
            texts.push(json!({
                "timestamp": stamp(time_ns), "position": {"x": x, "y": y + h + 14.0},
                "text": format!("truth {} · {}", person.id, if person.label == 1 { "intent" } else { "no intent" }),
                "font_size": 12,
                "text_color": {"r": 1.0, "g": 0.1, "b": 0.9, "a": 1.0}, "background_color": {"r": 0, "g": 0, "b": 0, "a": 0.6},
            }));
        }
        self.write(
            "/truth/annotations",
            "foxglove.ImageAnnotations",
            OBJECT_SCHEMA,
            time_ns,
            &bytes_of(&json!({"circles": [], "points": boxes, "texts": texts})),
        )
    }

    /// Perception's people, and their boxes, keypoints and track ids over the image.
    fn record_perception(&mut self, topic: &str, payload: &[u8], time_ns: u64) -> Result<()> {
        self.write(
            "/perception/people",
            "hri.PeopleMessage",
            OBJECT_SCHEMA,
            time_ns,
            payload,
        )?;
        let people: PeopleMessage = json_of(topic, payload)?;
        let mut points = Vec::new();
        let mut texts = Vec::new();
        for person in &people.people {
            let [x, y, w, h] = person.bbox;
            points.push(json!({
                "timestamp": stamp(time_ns), "type": 2,
                "points": [{"x": x, "y": y}, {"x": x + w, "y": y}, {"x": x + w, "y": y + h}, {"x": x, "y": y + h}],
                "outline_color": {"r": 0.1, "g": 1.0, "b": 0.2, "a": 1.0}, "outline_colors": [],
                "fill_color": {"r": 0, "g": 0, "b": 0, "a": 0}, "thickness": 2,
            }));
            let keypoints: Vec<Value> = person
                .keypoints
                .iter()
                .filter(|k| k[2] >= 0.3)
                .map(|k| json!({"x": k[0], "y": k[1]}))
                .collect();
            points.push(json!({
                "timestamp": stamp(time_ns), "type": 1, "points": keypoints,
                "outline_color": {"r": 1.0, "g": 0.3, "b": 0.0, "a": 1.0}, "outline_colors": [],
                "fill_color": {"r": 1.0, "g": 0.3, "b": 0.0, "a": 1.0}, "thickness": 5,
            }));
            texts.push(json!({
                "timestamp": stamp(time_ns), "position": {"x": x, "y": y - 4.0},
                "text": format!("#{}", person.track_id), "font_size": 14,
                "text_color": {"r": 1, "g": 1, "b": 1, "a": 1}, "background_color": {"r": 0, "g": 0, "b": 0, "a": 0.6},
            }));
        }
        self.write(
            "/camera/annotations",
            "foxglove.ImageAnnotations",
            OBJECT_SCHEMA,
            time_ns,
            &bytes_of(&json!({"circles": [], "points": points, "texts": texts})),
        )
    }

    /// The intent node's answer, and a flat view of it to plot.
    fn record_intent(&mut self, topic: &str, payload: &[u8], time_ns: u64) -> Result<()> {
        self.write(
            "/intent/state",
            "hri.IntentMessage",
            OBJECT_SCHEMA,
            time_ns,
            payload,
        )?;
        // A flat, plottable view: /intent/probability.tracks[:]{track_id==1}.probability
        let intent: IntentMessage = json_of(topic, payload)?;
        let max = intent
            .tracks
            .iter()
            .filter_map(|t| t.probability)
            .fold(0.0, f64::max);
        let decided = intent.tracks.iter().any(|t| t.decided);
        let flat = IntentProbability {
            frame: intent.frame,
            tau: intent.tau,
            max_probability: max,
            decided: u8::from(decided),
            tracks: intent.tracks,
        };
        self.write(
            "/intent/probability",
            "hri.IntentProbability",
            OBJECT_SCHEMA,
            time_ns,
            &serialized(&flat),
        )
    }

    /// Flushes what is buffered (the file stays readable up to here if the process dies).
    pub fn flush(&mut self) -> Result<()> {
        let path = self.path.clone();
        if let Some(writer) = self.writer.as_mut() {
            writer
                .flush()
                .map_err(|e| mcap_error(&path, "flushing", e))?;
        }
        Ok(())
    }

    /// Writes the summary and index; the file is complete after this.
    pub fn finish(&mut self) -> Result<()> {
        if let Some(mut writer) = self.writer.take() {
            writer
                .finish()
                .map_err(|e| mcap_error(&self.path, "finishing the MCAP file", e))?;
        }
        Ok(())
    }
}

impl Drop for Trace {
    fn drop(&mut self) {
        if let Err(e) = self.finish() {
            log::error!("{e}");
        }
    }
}

const OBJECT_SCHEMA: &str = r#"{"type":"object"}"#;

/// The schema text a channel named `schema` carries: the one generated from its Rust type for
/// the bench's own messages (`schema_text` is then the bare object), else `schema_text`.
fn resolved_schema(schema: &str, schema_text: &str) -> String {
    if schema_text == OBJECT_SCHEMA {
        schema_by_name(schema).map_or_else(|| schema_text.to_owned(), |s| s.to_string())
    } else {
        schema_text.to_owned()
    }
}

/// JSON bytes of a message the trace derives (a struct: serialising it cannot fail).
fn serialized<T: serde::Serialize>(message: &T) -> Vec<u8> {
    serde_json::to_vec(message).unwrap_or_default()
}

/// `/run/frame`: the case and frame on view, one per frame (trace only).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct RunFrame {
    /// The case's name (`name#variant`).
    pub case: String,
    /// Frame index within the case.
    pub frame: u64,
    /// Sim time within the case, s.
    pub sim_time_s: f64,
}

/// `/truth/labels`: each person's label this frame, flat for Foxglove's plots (trace only).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct TruthLabels {
    /// Frame index.
    pub frame: u64,
    /// Per person.
    pub people: Vec<PersonLabel>,
}

/// One person's label in [`TruthLabels`].
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct PersonLabel {
    /// Person id.
    pub id: u32,
    /// 1 from the truth onset on.
    pub label: u8,
}

/// `/intent/probability`: the intent state flat, for Foxglove's plots (trace only).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct IntentProbability {
    /// Frame index.
    pub frame: u64,
    /// τ.
    pub tau: f64,
    /// The highest probability of any track this frame (0 without one).
    pub max_probability: f64,
    /// 1 when any track is decided.
    pub decided: u8,
    /// Every track's state.
    pub tracks: Vec<crate::wire::topics::TrackIntent>,
}

/// The JSON Schema of an `hri.*` schema name a trace uses: a wire message's
/// ([`crate::wire::topics::message_schema`]) or one the trace derives.
#[must_use]
pub fn schema_by_name(name: &str) -> Option<Value> {
    let derived = match name {
        "hri.RunFrame" => Some(schemars::schema_for!(RunFrame)),
        "hri.TruthLabels" => Some(schemars::schema_for!(TruthLabels)),
        "hri.IntentProbability" => Some(schemars::schema_for!(IntentProbability)),
        _ => None,
    };
    if let Some(schema) = derived {
        return Some(schema.to_value());
    }
    crate::wire::topics::TOPICS
        .iter()
        .filter_map(|(topic, _, _)| crate::wire::topics::message_schema(topic))
        .find(|(schema_name, _)| schema_name == name)
        .map(|(_, schema)| schema)
}

/// Every `hri.*` schema a trace can hold, by name: `hri-bench topics --schema DIR` writes them.
#[must_use]
pub fn every_schema() -> Vec<(String, Value)> {
    let mut schemas: Vec<(String, Value)> = crate::wire::topics::TOPICS
        .iter()
        .filter_map(|(topic, _, _)| crate::wire::topics::message_schema(topic))
        .collect();
    for name in ["hri.RunFrame", "hri.TruthLabels", "hri.IntentProbability"] {
        if let Some(schema) = schema_by_name(name) {
            schemas.push((name.to_owned(), schema));
        }
    }
    schemas
}

fn transform_json(time_ns: u64, parent: &str, child: &str, t: [f64; 3], q: [f64; 4]) -> Value {
    json!({
        "timestamp": stamp(time_ns), "parent_frame_id": parent, "child_frame_id": child,
        "translation": {"x": t[0], "y": t[1], "z": t[2]},
        "rotation": {"x": q[0], "y": q[1], "z": q[2], "w": q[3]},
    })
}

/// One case read back from a trace: the case, its frames and truth by sim time (ns).
pub struct RecordedCase {
    /// The case, as the runner recorded it first.
    pub case: Case,
    /// Where the case starts on the trace's timeline, ns (the times below count from it).
    pub start_ns: u64,
    /// Camera frames by sim time.
    pub images: BTreeMap<u64, Frame>,
    /// Truth by sim time.
    pub truth: BTreeMap<u64, TruthMessage>,
    /// The intent node's answers by frame number.
    pub intent: BTreeMap<u64, IntentMessage>,
}

/// What a trace holds, and what of it was lost if the process that wrote it died.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TraceCheck {
    /// File size, bytes.
    pub bytes: u64,
    /// Messages read.
    pub messages: usize,
    /// Messages per channel.
    pub channels: BTreeMap<String, usize>,
    /// Cases begun (`/run/case` records).
    pub cases: usize,
    /// Camera frames read.
    pub frames: usize,
    /// The trace format its `hri-bench` metadata record names; `None` when there is none
    /// (a file of another tool, or of hri-bench before trace formats were recorded).
    pub format: Option<u32>,
    /// Whether the file was finished (its summary and footer written).
    pub finished: bool,
    /// Where reading stopped and why, when the file was cut short or damaged: everything
    /// after it is lost.
    pub lost: Option<String>,
    /// Each case's name and time range on the timeline, in order.
    pub case_ranges: Vec<CaseRange>,
}

/// Where one case lies on a trace's timeline.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct CaseRange {
    /// The case's name.
    pub name: String,
    /// Its `/run/case` record's time, ns.
    pub start_ns: u64,
    /// Its last message's time, ns.
    pub end_ns: u64,
    /// Its camera frames.
    pub frames: usize,
}

/// One message read back: its topic, log time (ns) and payload.
struct ReadMessage<'a> {
    /// The trace format named so far (its record comes before the first message).
    format: Option<u32>,
    topic: &'a str,
    log_time: u64,
    data: &'a [u8],
}

/// The longest record the reader will buffer for a file of `file_len` bytes. A damaged length
/// field (a u64) must not make the reader allocate what it says: the MCAP crate's streaming
/// reader trusts it and aborts the process on a huge one, found by `tests/fuzz_readers.rs`.
/// Chunks are zstd-compressed, so a record may be longer than the file, but not by more than
/// this factor; the floor leaves room for a full-HD camera frame in a tiny trace.
fn record_length_limit(file_len: usize) -> usize {
    const FLOOR: usize = 64 << 20;
    const COMPRESSION_ALLOWANCE: usize = 256;
    file_len.saturating_mul(COMPRESSION_ALLOWANCE).max(FLOOR)
}

/// The trace format a `hri-bench` metadata record states.
fn format_of(path: &Path, metadata: &mcap::records::Metadata) -> Result<u32> {
    let value = metadata.metadata.get(FORMAT_KEY);
    value.and_then(|v| v.parse::<u32>().ok()).ok_or_else(|| {
        Error::bad_file(
            path,
            format!(
                "the {FORMAT_RECORD} metadata record's {FORMAT_KEY} = {value:?}: expected a whole number"
            ),
        )
    })
}

/// Counts one message read into `check`: its channel, a case begun (with its name and range),
/// a camera frame, and the current case's range.
fn account(check: &mut TraceCheck, topic: &str, log_time: u64, payload: &[u8]) {
    check.messages += 1;
    *check.channels.entry(topic.to_owned()).or_default() += 1;
    match topic {
        "/run/case" => {
            check.cases += 1;
            let name = serde_json::from_slice::<Value>(payload)
                .ok()
                .and_then(|case| case["name"].as_str().map(str::to_owned))
                .unwrap_or_default();
            check.case_ranges.push(CaseRange {
                name,
                start_ns: log_time,
                end_ns: log_time,
                frames: 0,
            });
        }
        "/camera/image" => check.frames += 1,
        _ => {}
    }
    if let Some(range) = check.case_ranges.last_mut() {
        range.end_ns = range.end_ns.max(log_time);
        range.frames += usize::from(topic == "/camera/image");
    }
}

/// Reads `bytes` message by message, handing each to `visit`, until the end or the first
/// damaged record; returns what was read and what was lost.
fn read_messages(
    path: &Path,
    bytes: &[u8],
    mut visit: impl FnMut(&ReadMessage<'_>) -> Result<()>,
) -> Result<TraceCheck> {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    if !bytes.starts_with(mcap::MAGIC) {
        return Err(Error::bad_file(
            path,
            "not an MCAP file: it does not start with the MCAP magic bytes",
        ));
    }
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_record_length_limit(record_length_limit(bytes.len()))
            // A damaged chunk is reported as where reading stopped, not read as messages.
            .with_validate_chunk_crcs(true),
    );
    let mut check = TraceCheck {
        bytes: bytes.len() as u64,
        messages: 0,
        channels: BTreeMap::new(),
        cases: 0,
        frames: 0,
        format: None,
        finished: false,
        lost: None,
        case_ranges: Vec::new(),
    };
    let mut topics: BTreeMap<u16, String> = BTreeMap::new();
    let mut unread = bytes;
    let stop = |check: &mut TraceCheck, why: String| {
        check.lost = Some(format!(
            "reading stopped after {} messages: {why} (the rest of the file is lost)",
            check.messages
        ));
    };
    while let Some(event) = reader.next_event() {
        let (opcode, data) = match event {
            Ok(LinearReadEvent::ReadRequest(wanted)) => {
                let given = wanted.min(unread.len());
                reader.insert(given).copy_from_slice(&unread[..given]);
                reader.notify_read(given);
                unread = &unread[given..];
                continue;
            }
            Ok(LinearReadEvent::Record { opcode, data }) => (opcode, data),
            Err(e) => {
                stop(&mut check, e.to_string());
                break;
            }
        };
        let record = match mcap::read::parse_record(opcode, data) {
            Ok(record) => record,
            Err(e) => {
                stop(&mut check, e.to_string());
                break;
            }
        };
        let (channel_id, log_time, payload) = match record {
            mcap::records::Record::Channel(channel) => {
                topics.insert(channel.id, channel.topic);
                continue;
            }
            mcap::records::Record::Message { header, data } => {
                (header.channel_id, header.log_time, data)
            }
            mcap::records::Record::Metadata(metadata) if metadata.name == FORMAT_RECORD => {
                check.format = Some(format_of(path, &metadata)?);
                continue;
            }
            _ => continue,
        };
        let Some(topic) = topics.get(&channel_id) else {
            stop(
                &mut check,
                format!("a message on channel {channel_id}, which was never declared"),
            );
            break;
        };
        account(&mut check, topic, log_time, &payload);
        visit(&ReadMessage {
            format: check.format,
            topic,
            log_time,
            data: &payload,
        })?;
    }
    // A finished file ends with its footer and the magic; a cut one does not.
    check.finished = check.lost.is_none() && bytes.ends_with(mcap::MAGIC);
    if !check.finished && check.lost.is_none() {
        check.lost = Some(
            "the file was not finished (no summary): the process writing it stopped".to_owned(),
        );
    }
    Ok(check)
}

/// What a trace holds and what was lost.
pub fn check_trace(path: &Path) -> Result<TraceCheck> {
    let bytes = crate::error::read(path)?;
    read_messages(path, &bytes, |_| Ok(()))
}

/// Reads every case of a trace written by `run --record` (or `demo`), as far as it can be
/// read: a trace cut short by a crash gives its cases up to the cut, the last one with the
/// frames recorded before it, and the check says what was lost.
pub fn read_trace_recovering(path: &Path) -> Result<(Vec<RecordedCase>, TraceCheck)> {
    let bytes = crate::error::read(path)?;
    read_trace_bytes(path, &bytes)
}

/// [`read_trace_recovering`] on bytes already read; `path` names them in errors.
pub fn read_trace_bytes(path: &Path, bytes: &[u8]) -> Result<(Vec<RecordedCase>, TraceCheck)> {
    read_cases(path, bytes, true)
}

/// Every case of a trace with its truth and intent answers but without its camera frames
/// (`images` left empty): what rescoring a detector needs, at a fraction of the memory.
pub fn read_trace_without_images(path: &Path) -> Result<(Vec<RecordedCase>, TraceCheck)> {
    let bytes = crate::error::read(path)?;
    read_cases(path, &bytes, false)
}

/// The cases of a trace, their camera frames decoded when `images`.
fn read_cases(path: &Path, bytes: &[u8], images: bool) -> Result<(Vec<RecordedCase>, TraceCheck)> {
    let mut cases: Vec<RecordedCase> = Vec::new();
    let mut format_checked = false;
    // Times in a case count from its `/run/case` record.
    let mut case_start = 0u64;
    let check = read_messages(path, bytes, |message| {
        let topic = message.topic;
        let data = message.data;
        if !format_checked {
            // The format record comes before the first message: check it before decoding.
            format_checked = true;
            if !message
                .format
                .is_some_and(|format| READABLE_FORMATS.contains(&format))
            {
                return Err(Error::bad_file(path, wrong_format(message.format)));
            }
        }
        let time_ns = message.log_time.saturating_sub(case_start);
        match topic {
            "/run/case" => {
                case_start = message.log_time;
                cases.push(RecordedCase {
                    case: serde_json::from_slice(data).map_err(|e| {
                        Error::bad_file(path, format!("/run/case is not a scenario case: {e}"))
                    })?,
                    start_ns: message.log_time,
                    images: BTreeMap::new(),
                    truth: BTreeMap::new(),
                    intent: BTreeMap::new(),
                });
            }
            "/intent/state" => {
                // An intent message before any case is not ours to place; the frames' check
                // below names a trace without cases.
                if let Some(current) = cases.last_mut() {
                    let intent: IntentMessage = json_in(path, topic, data)?;
                    current.intent.insert(intent.frame, intent);
                }
            }
            "/camera/image" | "/truth/people" => {
                let Some(current) = cases.last_mut() else {
                    return Err(Error::bad_file(
                        path,
                        format!("{topic} before any /run/case (not written by hri-bench?)"),
                    ));
                };
                if topic == "/truth/people" {
                    let truth: TruthMessage = json_in(path, topic, data)?;
                    current.truth.insert(time_ns, truth);
                } else if images {
                    let image: Value = json_in(path, topic, data)?;
                    let pixels = base64::engine::general_purpose::STANDARD
                        .decode(image["data"].as_str().unwrap_or_default())
                        .map_err(|e| {
                            Error::bad_file(path, format!("/camera/image data is not base64: {e}"))
                        })?;
                    let width = image["width"].as_u64().unwrap_or(0) as u32;
                    let height = image["height"].as_u64().unwrap_or(0) as u32;
                    current
                        .images
                        .insert(time_ns, Frame::from_rgb(width, height, pixels)?);
                }
            }
            _ => {}
        }
        Ok(())
    })?;
    if cases.is_empty() {
        return Err(Error::bad_file(
            path,
            match &check.lost {
                Some(lost) => format!("no complete case in this trace: {lost}"),
                None => "no /run/case in this trace (record it with `hri-bench run --record`)"
                    .to_owned(),
            },
        ));
    }
    Ok((cases, check))
}

/// Why a trace of `format` cannot be read by this version.
fn wrong_format(format: Option<u32>) -> String {
    match format {
        Some(format) => format!(
            "trace format {format}; this hri-bench (v{}) reads trace formats {}: replay it with the hri-bench that wrote it, or record it again",
            env!("CARGO_PKG_VERSION"),
            READABLE_FORMATS.map(|f| f.to_string()).join(" and ")
        ),
        None => format!(
            "no {FORMAT_RECORD} trace-format record before the first message: not written by hri-bench, or by a version before trace format 1; record it again"
        ),
    }
}

/// Creates the MCAP file `path` (and its folder) and writes the hri-bench record naming its
/// trace `format` first.
fn open_mcap(path: &Path, format: u32) -> Result<mcap::Writer<BufWriter<File>>> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        crate::error::create_dir(parent)?;
    }
    let file = File::create(path).map_err(|e| Error::io(path, "cannot create", e))?;
    let mut writer = mcap::Writer::new(BufWriter::new(file))
        .map_err(|e| mcap_error(path, "cannot start the MCAP file", e))?;
    writer
        .write_metadata(&mcap::records::Metadata {
            name: FORMAT_RECORD.to_owned(),
            metadata: BTreeMap::from([
                (FORMAT_KEY.to_owned(), format.to_string()),
                ("hri_bench".to_owned(), env!("CARGO_PKG_VERSION").to_owned()),
            ]),
        })
        .map_err(|e| mcap_error(path, "writing the format record", e))?;
    Ok(writer)
}

/// Writes the case named `name` of the trace at `path` to a trace of its own at `out`: every
/// message in the case's time range, times kept; the case's range.
pub fn split_case(path: &Path, name: &str, out: &Path) -> Result<CaseRange> {
    let bytes = crate::error::read(path)?;
    let check = read_messages(path, &bytes, |_| Ok(()))?;
    let Some(range) = check.case_ranges.iter().find(|r| r.name == name).cloned() else {
        let names: Vec<&str> = check.case_ranges.iter().map(|r| r.name.as_str()).collect();
        return Err(Error::bad_file(
            path,
            format!(
                "no case named {name:?}; the trace holds {}",
                if names.is_empty() {
                    "none".to_owned()
                } else {
                    names.join(", ")
                }
            ),
        ));
    };
    let mut writer = open_mcap(out, check.format.unwrap_or(TRACE_FORMAT))?;
    let stream =
        mcap::MessageStream::new(&bytes).map_err(|e| mcap_error(path, "reading messages", e))?;
    for message in stream {
        // A cut trace ends where reading stopped; `check` said what was lost.
        let Ok(message) = message else { break };
        if (range.start_ns..=range.end_ns).contains(&message.log_time) {
            writer
                .write(&message)
                .map_err(|e| mcap_error(out, "writing a message", e))?;
        }
    }
    writer
        .finish()
        .map_err(|e| mcap_error(out, "finishing the MCAP file", e))?;
    Ok(range)
}

/// [`read_trace_recovering`] without the check.
pub fn read_trace(path: &Path) -> Result<Vec<RecordedCase>> {
    Ok(read_trace_recovering(path)?.0)
}

#[cfg(test)]
mod tests {
    use base64::Engine;
    use serde_json::json;

    use super::{bytes_of, raw_image_json, stamp};

    /// The message as it was built before, through a `serde_json::Value`.
    fn through_a_value(width: u32, height: u32, rgb: &[u8], time_ns: u64) -> Vec<u8> {
        bytes_of(&json!({
            "timestamp": stamp(time_ns),
            "frame_id": "camera",
            "width": width,
            "height": height,
            "encoding": "rgb8",
            "step": width * 3,
            "data": base64::engine::general_purpose::STANDARD.encode(rgb),
        }))
    }

    #[test]
    fn the_raw_image_json_is_what_serde_json_writes() {
        let pixels: Vec<u8> = (0..=255).cycle().take(3 * 7 * 5 + 2).collect();
        // Every base64 padding (0, 1 and 2 bytes over), an empty frame, times around a second.
        for (width, height, len, time_ns) in [
            (7, 5, 105, 1_066_666_666),
            (7, 5, 106, 0),
            (7, 5, 107, 999_999_999),
            (0, 0, 0, 1_000_000_000),
            (640, 480, 104, u64::MAX),
        ] {
            let rgb = &pixels[..len];
            assert_eq!(
                String::from_utf8(raw_image_json(width, height, rgb, time_ns)).unwrap(),
                String::from_utf8(through_a_value(width, height, rgb, time_ns)).unwrap(),
                "{width} × {height}, {len} bytes, {time_ns} ns"
            );
        }
    }
}
