//! `hri-bench replay trace.mcap`: reruns perception and intent on a trace's recorded frames
//! (a new model against an old trace) and scores again against the recorded truth. The arm is
//! not rerun, so the arm-response criterion is left out of a replay's pass/fail.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Context, bail};
use base64::Engine;
use clap::Args;
use hri_intent::DetectorConfig;
use hri_perception::{Frame, Perception, PerceptionConfig};
use hri_scenarios::Case;
use indicatif::ProgressBar;

use crate::score::{FrameRecord, Report, score_case};
use crate::topics::{IntentMessage, TruthMessage, WIRE_VERSION};

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// A trace written by `run --record` or `demo`.
    trace: PathBuf,
    /// Intent model: a folder or an `*.onnx` file (default: the bench's default model).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Decision threshold τ.
    #[arg(long, default_value_t = 0.5)]
    tau: f64,
    /// Consecutive frames ≥ τ.
    #[arg(long, default_value_t = 7)]
    k_run: usize,
    /// Folder for report.json, report.md, junit.xml.
    #[arg(long)]
    report: Option<PathBuf>,
}

struct RecordedCase {
    case: Case,
    images: BTreeMap<u64, Frame>,
    truth: BTreeMap<u64, TruthMessage>,
}

fn read_trace(path: &std::path::Path) -> anyhow::Result<Vec<RecordedCase>> {
    let bytes = std::fs::read(path).with_context(|| format!("{}: cannot read", path.display()))?;
    let mut cases: Vec<RecordedCase> = Vec::new();
    for message in mcap::MessageStream::new(&bytes)
        .with_context(|| format!("{}: not an MCAP file", path.display()))?
    {
        let message =
            message.with_context(|| format!("{}: corrupt MCAP record", path.display()))?;
        let topic = message.channel.topic.as_str();
        let data = &message.data;
        match topic {
            "/run/case" => cases.push(RecordedCase {
                case: serde_json::from_slice(data).with_context(|| {
                    format!("{}: /run/case is not a scenario case", path.display())
                })?,
                images: BTreeMap::new(),
                truth: BTreeMap::new(),
            }),
            "/camera/image" | "/truth/people" => {
                let Some(current) = cases.last_mut() else {
                    bail!(
                        "{}: {topic} before any /run/case (not written by hri-bench?)",
                        path.display()
                    );
                };
                if topic == "/truth/people" {
                    let truth: TruthMessage = serde_json::from_slice(data)?;
                    current.truth.insert(message.log_time, truth);
                } else {
                    let image: serde_json::Value = serde_json::from_slice(data)?;
                    let pixels = base64::engine::general_purpose::STANDARD
                        .decode(image["data"].as_str().unwrap_or_default())
                        .with_context(|| {
                            format!("{}: /camera/image data is not base64", path.display())
                        })?;
                    let width = image["width"].as_u64().unwrap_or(0) as u32;
                    let height = image["height"].as_u64().unwrap_or(0) as u32;
                    current
                        .images
                        .insert(message.log_time, Frame::from_rgb(width, height, pixels)?);
                }
            }
            _ => {}
        }
    }
    if cases.is_empty() {
        bail!(
            "{}: no /run/case in this trace (record it with `hri-bench run --record`)",
            path.display()
        );
    }
    Ok(cases)
}

pub fn run(args: &ReplayArgs) -> anyhow::Result<()> {
    let recorded = read_trace(&args.trace)?;
    let model_dir = match &args.model {
        Some(m) => m.clone(),
        None => super::scenario::default_model()?,
    };
    let detector = DetectorConfig {
        tau: args.tau,
        k_run: args.k_run,
        ..DetectorConfig::default()
    };
    let mut intent = crate::nodes::IntentTracks::load(&model_dir, detector)?;
    let mut perception = Perception::new(&PerceptionConfig::default())?;
    let total: usize = recorded.iter().map(|c| c.images.len()).sum();
    let bar = ProgressBar::new(total as u64);
    let mut scores = Vec::new();
    for recorded in &recorded {
        perception.reset();
        intent.reset();
        let mut records = Vec::new();
        for (frame_index, (time_ns, frame)) in recorded.images.iter().enumerate() {
            let Some(truth) = recorded.truth.get(time_ns) else {
                continue;
            };
            let people = perception.process(frame)?;
            let tracks = intent.update(&people)?;
            records.push(FrameRecord {
                frame: frame_index as u64,
                time: truth.time,
                truth: truth.people.clone(),
                intent: Some(IntentMessage {
                    version: WIRE_VERSION,
                    frame: frame_index as u64,
                    tau: args.tau,
                    k_run: args.k_run,
                    tracks,
                }),
                command: None,
                arm_moving: false,
                features: people.iter().map(|p| (p.track_id, p.features)).collect(),
            });
            bar.inc(1);
        }
        let period = 1.0 / recorded.case.camera.rate;
        scores.push(score_case(&recorded.case, &records, period, false));
    }
    bar.finish_and_clear();
    let report = Report::new(
        &format!("replay of {}", args.trace.display()),
        "replay",
        args.tau,
        args.k_run,
        scores,
    );
    if let Some(dir) = &args.report {
        report.write(dir)?;
    }
    print!("{}", report.markdown());
    if report.summary.passed < report.summary.scenarios {
        bail!(
            "{} of {} scenarios failed",
            report.summary.scenarios - report.summary.passed,
            report.summary.scenarios
        );
    }
    Ok(())
}
