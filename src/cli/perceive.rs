//! `hri-bench perceive IMAGE.png`: people, keypoints, faces and emotions in one image.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use hri_intent::features::EMOTIONS;
use hri_perception::{
    Frame, Perception, PerceptionConfig, PersonObservation, PoseFormat, RuntimeConfig,
};
use serde_json::json;

/// COCO-17 limbs drawn by `--draw`.
const SKELETON: [(usize, usize); 16] = [
    (5, 7),
    (7, 9),
    (6, 8),
    (8, 10),
    (5, 6),
    (5, 11),
    (6, 12),
    (11, 12),
    (11, 13),
    (13, 15),
    (12, 14),
    (14, 16),
    (0, 1),
    (0, 2),
    (1, 3),
    (2, 4),
];

#[derive(Debug, Args)]
pub struct PerceiveArgs {
    /// Input image (PNG).
    image: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Write the image with boxes, skeletons and faces drawn on it.
    #[arg(long)]
    draw: Option<PathBuf>,
    /// Pose model (default: the setup's MoveNet MultiPose).
    #[arg(long)]
    pose_model: Option<PathBuf>,
    /// Pose model output format.
    #[arg(long, default_value = "movenet", value_parser = parse_format)]
    pose_format: PoseFormat,
    /// Pose input side, px (multiple of 32): MoveNet's long side (256–512), YOLOv8's square (default 640).
    #[arg(long)]
    pose_input: Option<usize>,
    /// ONNX Runtime intra-op threads.
    #[arg(long, default_value_t = hri_perception::DEFAULT_THREADS,
        value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    threads: usize,
}

fn parse_format(s: &str) -> Result<PoseFormat, String> {
    s.parse()
        .map_err(|e: hri_perception::PerceptionError| e.to_string())
}

/// Builds a perception config from the common CLI options.
pub fn config(
    pose_model: Option<PathBuf>,
    pose_format: PoseFormat,
    pose_input: Option<usize>,
    threads: usize,
) -> PerceptionConfig {
    let mut config = PerceptionConfig {
        runtime: RuntimeConfig {
            threads,
            ..RuntimeConfig::default()
        },
        pose_format,
        ..PerceptionConfig::default()
    };
    if let Some(path) = pose_model {
        config.pose_model = path;
    }
    config.pose_input = pose_input.unwrap_or(match pose_format {
        PoseFormat::MoveNet => 256,
        PoseFormat::Yolov8 => 640,
    });
    config
}

/// The `--json` shape of one person.
pub fn person_json(person: &PersonObservation) -> serde_json::Value {
    let emotion = person.face.map(|_| {
        EMOTIONS
            .iter()
            .zip(person.emotion)
            .map(|(name, p)| ((*name).to_owned(), json!(p)))
            .collect::<serde_json::Map<_, _>>()
    });
    json!({
        "track_id": person.track_id,
        "box": person.bbox,
        "score": person.score,
        "keypoints": person.keypoints,
        "face": person.face.map(|f| json!({"box": f.bbox, "score": f.score})),
        "face_status": person.face_status,
        "emotion": emotion,
    })
}

pub fn run(args: &PerceiveArgs) -> anyhow::Result<()> {
    let frame = Frame::read_png(&args.image)?;
    let config = config(
        args.pose_model.clone(),
        args.pose_format,
        args.pose_input,
        args.threads,
    );
    let mut perception = Perception::new(&config)?;
    let people = perception.process(&frame)?;
    let timings = perception.timings();
    if args.json {
        let out = json!({
            "width": frame.width,
            "height": frame.height,
            "people": people.iter().map(person_json).collect::<Vec<_>>(),
            "timings_ms": timings,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "{}: {}×{}, {} people ({:.1} ms: pose {:.1}, face {:.1}, emotion {:.1})",
            args.image.display(),
            frame.width,
            frame.height,
            people.len(),
            timings.total_ms(),
            timings.pose_ms,
            timings.face_ms,
            timings.emotion_ms
        );
        for person in &people {
            let [x, y, w, h] = person.bbox;
            let emotion = match person.face {
                Some(face) => {
                    let (best, p) = person
                        .emotion
                        .iter()
                        .enumerate()
                        .max_by(|a, b| a.1.total_cmp(b.1))
                        .map_or((6, 0.0), |(i, p)| (i, *p));
                    format!("face {:.2}, {} {p:.2}", face.score, EMOTIONS[best])
                }
                None => format!("no face ({:?})", person.face_status),
            };
            println!(
                "  #{} box [{x:.0}, {y:.0}, {w:.0}, {h:.0}] score {:.2}, nose ({:.0}, {:.0}), {emotion}",
                person.track_id, person.score, person.keypoints[0][0], person.keypoints[0][1]
            );
        }
    }
    if let Some(path) = &args.draw {
        let mut canvas = frame.clone();
        for person in &people {
            draw_box(&mut canvas, person.bbox, [0, 255, 0]);
            for (a, b) in SKELETON {
                let (p, q) = (person.keypoints[a], person.keypoints[b]);
                if p[2] >= 0.3 && q[2] >= 0.3 {
                    draw_line(&mut canvas, (p[0], p[1]), (q[0], q[1]), [255, 64, 0]);
                }
            }
            if let Some(face) = person.face {
                draw_box(&mut canvas, face.bbox, [0, 160, 255]);
            }
        }
        canvas
            .write_png(path)
            .with_context(|| format!("writing --draw {}", path.display()))?;
    }
    Ok(())
}

fn put(frame: &mut Frame, x: i64, y: i64, color: [u8; 3]) {
    if x >= 0 && y >= 0 && (x as u32) < frame.width && (y as u32) < frame.height {
        let i = (y as usize * frame.width as usize + x as usize) * 3;
        frame.rgb[i..i + 3].copy_from_slice(&color);
    }
}

fn draw_line(frame: &mut Frame, a: (f32, f32), b: (f32, f32), color: [u8; 3]) {
    let steps = (b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil().max(1.0) as usize;
    for s in 0..=steps {
        let t = s as f32 / steps as f32;
        let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        put(frame, x as i64, y as i64, color);
        put(frame, x as i64 + 1, y as i64, color);
    }
}

fn draw_box(frame: &mut Frame, [x, y, w, h]: [f32; 4], color: [u8; 3]) {
    let corners = [(x, y), (x + w, y), (x + w, y + h), (x, y + h)];
    for i in 0..4 {
        draw_line(frame, corners[i], corners[(i + 1) % 4], color);
    }
}
