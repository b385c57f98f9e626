//! `hri-bench bench perception`: milliseconds per perception stage for 1 and 3 rendered people
//! on 1 and 2 threads, beside Python's onnxruntime running the same models on the same frames.

use hri_perception::{
    Frame, Perception, PerceptionConfig, PoseDetection, RuntimeConfig, StageTimings, emotion_crop,
    head_region,
};
use hri_sim::World;
use hri_sim::human::HumanAssets;
use indicatif::ProgressBar;
use serde_json::{Value, json};

use super::{median, run_peer_script, standing};
use crate::error::{Error, Result};

/// What `bench perception` measures.
#[derive(Debug, Clone)]
pub struct PerceptionBenchOptions {
    /// Timed iterations per frame and thread count (median reported).
    pub iterations: usize,
    /// Skip the Python onnxruntime peer.
    pub no_peer: bool,
}

impl Default for PerceptionBenchOptions {
    fn default() -> Self {
        Self {
            iterations: 20,
            no_peer: false,
        }
    }
}

/// Per-stage medians: one JSON row per (people, threads), with the peer's total and the ratio
/// when the peer ran.
pub fn measure(options: &PerceptionBenchOptions, progress: &ProgressBar) -> Result<Vec<Value>> {
    let args = options;
    if args.iterations == 0 {
        return Err(Error::invalid("--iterations", "0; expected at least 1"));
    }
    let assets = HumanAssets::load(&crate::paths::asset_dir())?;
    let dir = std::env::temp_dir().join(format!("hri-bench-perception-{}", std::process::id()));
    crate::error::create_dir(&dir)?;
    let mut frames = Vec::new();
    for people in [1usize, 3] {
        let mut world = World::new(&standing(people)?, &assets, true)?;
        let observation = world.observe()?;
        let image = observation
            .image
            .ok_or_else(|| Error::invalid("bench perception", "no frame rendered"))?;
        let frame = Frame::from_rgb(image.width, image.height, image.rgb)?;
        frame.write_png(&dir.join(format!("frame-{people}.png")))?;
        frames.push((people, frame));
    }
    progress.set_length((frames.len() * 2 * args.iterations) as u64);
    let bar = progress;
    let mut rows = Vec::new();
    for threads in [1usize, 2] {
        let config = PerceptionConfig {
            runtime: RuntimeConfig {
                threads,
                ..RuntimeConfig::default()
            },
            ..PerceptionConfig::default()
        };
        let mut perception = Perception::new(&config)?;
        for (people, frame) in &frames {
            let found = perception.process(frame)?;
            if threads == 1 {
                let heads: Vec<[f32; 3]> = found
                    .iter()
                    .filter_map(|p| {
                        head_region(&PoseDetection {
                            bbox: p.bbox,
                            score: p.score,
                            keypoints: p.keypoints,
                        })
                    })
                    .collect();
                let faces: Vec<[f32; 3]> = found
                    .iter()
                    .filter_map(|p| p.face.map(|f| emotion_crop(f.bbox)))
                    .collect();
                crate::error::write(
                    &dir.join(format!("regions-{people}.json")),
                    json!({"heads": heads, "faces": faces}).to_string(),
                )?;
            }
            let mut samples: Vec<StageTimings> = Vec::new();
            for _ in 0..args.iterations {
                perception.process(frame)?;
                samples.push(perception.timings());
                bar.inc(1);
            }
            let stage = |f: fn(&StageTimings) -> f64| median(samples.iter().map(f).collect());
            rows.push(json!({
                "people": people, "found": found.len(), "threads": threads,
                "pose_ms": stage(|t| t.pose_ms), "face_ms": stage(|t| t.face_ms),
                "emotion_ms": stage(|t| t.emotion_ms), "features_ms": stage(|t| t.features_ms),
                "tracking_ms": stage(|t| t.tracking_ms), "total_ms": stage(StageTimings::total_ms),
            }));
        }
    }
    if !args.no_peer {
        let python = crate::paths::cache_dir().join("runtime-venv/bin/python");
        let mut results = Vec::new();
        for threads in ["1", "2"] {
            results.push(run_peer_script(
                &python,
                "scripts/perception_peer.py",
                &[
                    dir.as_os_str(),
                    threads.as_ref(),
                    args.iterations.to_string().as_ref(),
                ],
                &[],
            )?);
        }
        let peer = json!(results);
        for row in &mut rows {
            let threads = row["threads"].as_u64().unwrap_or(1) as usize;
            let name = format!("frame-{}", row["people"]);
            if let Some(python_ms) = peer[threads - 1]["frames"][&name].as_f64() {
                row["python_total_ms"] = json!(python_ms);
                row["rust_over_python"] =
                    json!(row["total_ms"].as_f64().unwrap_or(f64::NAN) / python_ms);
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(rows)
}
