//! MCAP traces that Foxglove Studio opens: every bus message as recorded (JSON, or the camera
//! frame as `foxglove.RawImage`), plus Foxglove views built from them — keypoints and boxes
//! over the image (`foxglove.ImageAnnotations`), arm links and camera (`foxglove.FrameTransforms`)
//! and people in 3-D (`foxglove.SceneUpdate`). Chunked and indexed; `finish` writes the summary.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::Context;
use base64::Engine;
use serde_json::{Value, json};

use crate::topics::{CameraInfo, IntentMessage, PeopleMessage, TruthMessage};

const RAW_IMAGE_SCHEMA: &str = r#"{"title":"foxglove.RawImage","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"frame_id":{"type":"string"},"width":{"type":"integer"},"height":{"type":"integer"},"encoding":{"type":"string"},"step":{"type":"integer"},"data":{"type":"string","contentEncoding":"base64"}}}"#;

/// An MCAP writer with one channel per topic.
pub struct Trace {
    path: PathBuf,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    channels: BTreeMap<String, u16>,
    schemas: BTreeMap<String, u16>,
    sequence: u32,
}

fn stamp(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

impl Trace {
    /// Creates `path`.
    pub fn create(path: &Path) -> anyhow::Result<Self> {
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("{}: cannot create the folder", parent.display()))?;
        }
        let file =
            File::create(path).with_context(|| format!("{}: cannot create", path.display()))?;
        let writer = mcap::Writer::new(BufWriter::new(file))
            .with_context(|| format!("{}: cannot start the MCAP file", path.display()))?;
        Ok(Self {
            path: path.to_path_buf(),
            writer: Some(writer),
            channels: BTreeMap::new(),
            schemas: BTreeMap::new(),
            sequence: 0,
        })
    }

    fn channel(&mut self, topic: &str, schema: &str, schema_text: &str) -> anyhow::Result<u16> {
        if let Some(id) = self.channels.get(topic) {
            return Ok(*id);
        }
        let writer = self.writer.as_mut().context("trace already finished")?;
        let schema_id = match self.schemas.get(schema) {
            Some(id) => *id,
            None => {
                let id = writer.add_schema(schema, "jsonschema", schema_text.as_bytes())?;
                self.schemas.insert(schema.to_owned(), id);
                id
            }
        };
        let id = writer.add_channel(schema_id, topic, "json", &BTreeMap::new())?;
        self.channels.insert(topic.to_owned(), id);
        Ok(id)
    }

    fn write(
        &mut self,
        topic: &str,
        schema: &str,
        schema_text: &str,
        time_ns: u64,
        data: &[u8],
    ) -> anyhow::Result<()> {
        let channel_id = self.channel(topic, schema, schema_text)?;
        self.sequence += 1;
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: time_ns,
            publish_time: time_ns,
        };
        self.writer
            .as_mut()
            .context("trace already finished")?
            .write_to_known_channel(&header, data)
            .with_context(|| format!("{}: writing {topic}", self.path.display()))
    }

    /// Records one bus message (`topic` without the run prefix) at sim time `time_ns`, plus the
    /// Foxglove views derived from it.
    pub fn record(&mut self, topic: &str, payload: &[u8], time_ns: u64) -> anyhow::Result<()> {
        match topic {
            crate::topics::CAMERA_IMAGE => {
                let (header, rgb) = crate::topics::decode_frame(payload)?;
                let message = json!({
                    "timestamp": stamp(time_ns),
                    "frame_id": "camera",
                    "width": header.width,
                    "height": header.height,
                    "encoding": "rgb8",
                    "step": header.width * 3,
                    "data": base64::engine::general_purpose::STANDARD.encode(rgb),
                });
                self.write(
                    "/camera/image",
                    "foxglove.RawImage",
                    RAW_IMAGE_SCHEMA,
                    time_ns,
                    &serde_json::to_vec(&message)?,
                )
            }
            crate::topics::CAMERA_INFO => {
                self.write(
                    "/camera/info",
                    "hri.CameraInfo",
                    OBJECT_SCHEMA,
                    time_ns,
                    payload,
                )?;
                let info: CameraInfo = serde_json::from_slice(payload)?;
                let transform =
                    transform_json(time_ns, "world", "camera", info.translation, info.rotation);
                self.write(
                    "/tf/camera",
                    "foxglove.FrameTransforms",
                    OBJECT_SCHEMA,
                    time_ns,
                    &serde_json::to_vec(&json!({"transforms": [transform]}))?,
                )
            }
            crate::topics::ARM_STATE => {
                self.write(
                    "/arm/state",
                    "hri.ArmState",
                    OBJECT_SCHEMA,
                    time_ns,
                    payload,
                )?;
                let state: crate::topics::ArmState = serde_json::from_slice(payload)?;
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
                    &serde_json::to_vec(&json!({"transforms": transforms}))?,
                )
            }
            crate::topics::TRUTH_PEOPLE => {
                self.write(
                    "/truth/people",
                    "hri.TruthMessage",
                    OBJECT_SCHEMA,
                    time_ns,
                    payload,
                )?;
                let truth: TruthMessage = serde_json::from_slice(payload)?;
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
                    &serde_json::to_vec(&json!({"deletions": [], "entities": entities}))?,
                )?;
                let labels: Vec<Value> = truth
                    .people
                    .iter()
                    .map(|p| json!({"id": p.id, "label": p.label}))
                    .collect();
                self.write(
                    "/truth/labels",
                    "hri.TruthLabels",
                    OBJECT_SCHEMA,
                    time_ns,
                    &serde_json::to_vec(&json!({"frame": truth.frame, "people": labels}))?,
                )
            }
            crate::topics::PERCEPTION_PEOPLE => {
                self.write(
                    "/perception/people",
                    "hri.PeopleMessage",
                    OBJECT_SCHEMA,
                    time_ns,
                    payload,
                )?;
                let people: PeopleMessage = serde_json::from_slice(payload)?;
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
                    &serde_json::to_vec(&json!({"circles": [], "points": points, "texts": texts}))?,
                )
            }
            crate::topics::INTENT_STATE => {
                self.write(
                    "/intent/state",
                    "hri.IntentMessage",
                    OBJECT_SCHEMA,
                    time_ns,
                    payload,
                )?;
                // A flat, plottable view: /intent/probability.tracks[:]{track_id==1}.probability
                let intent: IntentMessage = serde_json::from_slice(payload)?;
                let max = intent
                    .tracks
                    .iter()
                    .map(|t| t.probability)
                    .fold(0.0, f64::max);
                let decided = intent.tracks.iter().any(|t| t.decided);
                self.write("/intent/probability", "hri.IntentProbability", OBJECT_SCHEMA, time_ns, &serde_json::to_vec(&json!({"frame": intent.frame, "max_probability": max, "decided": u8::from(decided), "tracks": intent.tracks}))?)
            }
            other => {
                let name = format!("hri.{}", other.replace('/', "_"));
                self.write(&format!("/{other}"), &name, OBJECT_SCHEMA, time_ns, payload)
            }
        }
    }

    /// Flushes what is buffered (the file stays readable up to here if the process dies).
    pub fn flush(&mut self) -> anyhow::Result<()> {
        if let Some(writer) = self.writer.as_mut() {
            writer.flush()?;
        }
        Ok(())
    }

    /// Writes the summary and index; the file is complete after this.
    pub fn finish(&mut self) -> anyhow::Result<()> {
        if let Some(mut writer) = self.writer.take() {
            writer
                .finish()
                .with_context(|| format!("{}: finishing the MCAP file", self.path.display()))?;
        }
        Ok(())
    }
}

impl Drop for Trace {
    fn drop(&mut self) {
        if let Err(e) = self.finish() {
            log::error!("{e:#}");
        }
    }
}

const OBJECT_SCHEMA: &str = r#"{"type":"object"}"#;

fn transform_json(time_ns: u64, parent: &str, child: &str, t: [f64; 3], q: [f64; 4]) -> Value {
    json!({
        "timestamp": stamp(time_ns), "parent_frame_id": parent, "child_frame_id": child,
        "translation": {"x": t[0], "y": t[1], "z": t[2]},
        "rotation": {"x": q[0], "y": q[1], "z": q[2], "w": q[3]},
    })
}
