//! `hri-bench perceive IMAGE.png`: people, keypoints, faces and emotions in one image.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use hri_intent::features::EMOTIONS;
use hri_perception::{
    Frame, Perception, PerceptionConfig, PersonObservation, PoseFormat, Precision, RuntimeConfig,
};
use serde_json::json;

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
    /// Precision of the pose and face networks: fp32, int8-static or int8-dynamic.
    #[arg(long, default_value = "fp32", value_parser = super::run::parse_precision)]
    precision: Precision,
}

fn parse_format(s: &str) -> Result<PoseFormat, String> {
    s.parse()
        .map_err(|e: hri_perception::PerceptionError| e.to_string())
}

/// Builds a perception config from the common CLI options (quantising the networks into the
/// cache first when an int8 precision is asked for and they are not there).
pub fn config(
    pose_model: Option<PathBuf>,
    pose_format: PoseFormat,
    pose_input: Option<usize>,
    threads: usize,
    precision: Precision,
) -> anyhow::Result<PerceptionConfig> {
    let mut config = PerceptionConfig {
        runtime: RuntimeConfig {
            threads,
            ..RuntimeConfig::default()
        },
        pose_format,
        ..hri_bench::running::quantized::config_with_progress(precision)?
    };
    if let Some(path) = pose_model {
        config.pose_model = path;
    }
    config.pose_input = pose_input.unwrap_or(match pose_format {
        PoseFormat::MoveNet => 256,
        PoseFormat::Yolov8 => 640,
    });
    Ok(config)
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
        args.precision,
    )?;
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
        hri_bench::running::snapshot::draw_people(&frame, &people)
            .write_png(path)
            .with_context(|| format!("writing --draw {}", path.display()))?;
    }
    Ok(())
}
