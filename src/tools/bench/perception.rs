//! `hri-bench bench perception`: milliseconds per perception stage for 1 and 3 rendered people
//! on 1 and 2 threads, at each precision of the pose and face networks (fp32, int8 static QDQ,
//! int8 dynamic), beside Python's onnxruntime running the fp32 models on the same frames; and
//! each precision's accuracy ([`accuracy`]): PCK at 0.2 and face recall on rendered people
//! against the sim's truth, and agreement with fp32 on scikit-image's photos.

use hri_perception::{
    Frame, Perception, PerceptionConfig, PersonObservation, Precision, RuntimeConfig, StageTimings,
    emotion_crop,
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
    /// Precisions timed and scored (default all three).
    pub precisions: Vec<Precision>,
}

impl Default for PerceptionBenchOptions {
    fn default() -> Self {
        Self {
            iterations: 20,
            no_peer: false,
            precisions: Precision::ALL.to_vec(),
        }
    }
}

/// The Python onnxruntime peer's totals on the same frames, and our ratio to them, added to
/// the fp32 rows.
fn add_peer_times(rows: &mut [Value], dir: &std::path::Path, iterations: usize) -> Result<()> {
    let python = crate::paths::cache_dir().join("runtime-venv/bin/python");
    let mut results = Vec::new();
    for threads in ["1", "2"] {
        results.push(run_peer_script(
            &python,
            "scripts/perception_peer.py",
            &[
                dir.as_os_str(),
                threads.as_ref(),
                iterations.to_string().as_ref(),
            ],
            &[],
        )?);
    }
    let peer = json!(results);
    for row in rows.iter_mut().filter(|r| r["precision"] == "fp32") {
        let threads = row["threads"].as_u64().unwrap_or(1) as usize;
        let name = format!("frame-{}", row["people"]);
        if let Some(python_ms) = peer[threads - 1]["frames"][&name].as_f64() {
            row["python_total_ms"] = json!(python_ms);
            row["rust_over_python"] =
                json!(row["total_ms"].as_f64().unwrap_or(f64::NAN) / python_ms);
        }
    }
    Ok(())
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
    if args.precisions.is_empty() {
        return Err(Error::invalid(
            "--precision",
            "none given; expected at least one",
        ));
    }
    let mut configs = Vec::new();
    for &precision in &args.precisions {
        configs.push((
            precision,
            crate::running::quantized::config(precision, progress)?,
        ));
    }
    progress.set_prefix("");
    progress.set_length((configs.len() * frames.len() * 2 * args.iterations) as u64);
    progress.set_position(0);
    let bar = progress;
    let mut rows = Vec::new();
    for (precision, base) in &configs {
        for threads in [1usize, 2] {
            let config = PerceptionConfig {
                runtime: RuntimeConfig {
                    threads,
                    ..RuntimeConfig::default()
                },
                ..base.clone()
            };
            let mut perception = Perception::new(&config)?;
            for (people, frame) in &frames {
                let found = perception.process(frame)?;
                if threads == 1 && *precision == Precision::Fp32 {
                    let heads: Vec<[f32; 3]> = found
                        .iter()
                        .filter_map(PersonObservation::head_region)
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
                let last = samples.last().copied().unwrap_or_default();
                let (searches, faces) = (last.face_searches, last.emotion_reads);
                rows.push(json!({
                "precision": precision.name(),
                "people": people, "found": found.len(), "threads": threads,
                "face_searches": searches, "faces": faces,
                "pose_ms": stage(|t| t.pose_ms), "face_ms": stage(|t| t.face_ms),
                "emotion_ms": stage(|t| t.emotion_ms), "features_ms": stage(|t| t.features_ms),
                "tracking_ms": stage(|t| t.tracking_ms), "total_ms": stage(StageTimings::total_ms),
            }));
            }
        }
    }
    let flops = network_gflop()?;
    let peak = peak_gflop_per_s_per_core();
    for row in &mut rows {
        add_floor(row, &flops, &peak);
    }
    if !args.no_peer && args.precisions.contains(&Precision::Fp32) {
        add_peer_times(&mut rows, &dir, args.iterations)?;
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(rows)
}

/// One precision's accuracy on rendered people (against the sim's truth) and on photos
/// (against fp32's own answers: the photos carry no keypoint truth).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct Accuracy {
    /// People in the rendered frames' truth.
    pub people: usize,
    /// Of those, found (a detection's box centre inside the truth box).
    pub found: usize,
    /// Visible truth keypoints of found people.
    pub keypoints: usize,
    /// Of those, within 0.2 × the torso diameter (left shoulder to right hip) of the truth.
    pub keypoints_correct: usize,
    /// Found people whose face is in the truth (facing the camera enough to have a face box).
    pub faces: usize,
    /// Of those, with a detected face whose centre lies inside the truth face box.
    pub faces_found: usize,
    /// Photo keypoints fp32 placed (confidence ≥ 0.3) on the person it found.
    pub photo_keypoints: usize,
    /// Of those, within 0.2 × fp32's torso diameter of fp32's point.
    pub photo_keypoints_agreeing: usize,
    /// Photos where this precision and fp32 agree on whether the person's face was found.
    pub photo_faces_agreeing: usize,
    /// Photos scored.
    pub photos: usize,
}

impl Accuracy {
    /// Scores one rendered frame's people against its truth: found, PCK at 0.2 of the visible
    /// keypoints, face recall.
    pub fn add_frame<'a>(
        &mut self,
        found: &[PersonObservation],
        truth: impl IntoIterator<Item = &'a hri_sim::PersonTruth>,
    ) {
        for person in truth {
            let Some(truth_box) = person.bbox else {
                continue;
            };
            self.people += 1;
            let Some(detection) = matched(found, truth_box) else {
                continue;
            };
            self.found += 1;
            let reach = 0.2 * torso(&person.keypoints);
            for (k, t) in person.keypoints.iter().enumerate() {
                if t[2] < 2.0 {
                    continue;
                }
                self.keypoints += 1;
                let p = detection.keypoints[k];
                let d =
                    ((f64::from(p[0]) - t[0]).powi(2) + (f64::from(p[1]) - t[1]).powi(2)).sqrt();
                self.keypoints_correct += usize::from(d <= reach);
            }
            if let Some(face_box) = person.face_box {
                self.faces += 1;
                self.faces_found += usize::from(
                    detection
                        .face
                        .is_some_and(|f| inside(centre(f.bbox), face_box)),
                );
            }
        }
    }

    /// PCK at 0.2 on the rendered frames.
    #[must_use]
    pub fn pck(&self) -> f64 {
        self.keypoints_correct as f64 / self.keypoints.max(1) as f64
    }

    /// Face recall on the rendered frames.
    #[must_use]
    pub fn face_recall(&self) -> f64 {
        self.faces_found as f64 / self.faces.max(1) as f64
    }

    /// Photo keypoints agreeing with fp32 within 0.2 × torso.
    #[must_use]
    pub fn photo_agreement(&self) -> f64 {
        self.photo_keypoints_agreeing as f64 / self.photo_keypoints.max(1) as f64
    }
}

/// Rendered accuracy frames: 1–3 people at 1.5, 2.5 and 4 m, facing the camera or turned
/// 45°, looking at it (standing bodies, not any scenario's: nothing here is a regression case).
fn accuracy_snapshots() -> Result<Vec<(Frame, Vec<hri_sim::PersonTruth>)>> {
    let mut out = Vec::new();
    for distance in [1.5, 2.5, 4.0] {
        for people in [1usize, 2, 3] {
            for turn_deg in [0.0, 45.0] {
                let snapshot = crate::running::snapshot::render_people(
                    &crate::running::snapshot::SnapshotOptions {
                        people,
                        distance,
                        turn_deg,
                        gaze_at_camera: true,
                        ..crate::running::snapshot::SnapshotOptions::default()
                    },
                )?;
                let image = snapshot.frame;
                out.push((
                    Frame::from_rgb(image.width, image.height, image.rgb)?,
                    snapshot.truth,
                ));
            }
        }
    }
    Ok(out)
}

fn centre(b: [f32; 4]) -> (f32, f32) {
    (b[0] + b[2] / 2.0, b[1] + b[3] / 2.0)
}

fn inside(point: (f32, f32), b: [f64; 4]) -> bool {
    let (x, y) = (f64::from(point.0), f64::from(point.1));
    x >= b[0] && x <= b[0] + b[2] && y >= b[1] && y <= b[1] + b[3]
}

/// The detection whose box centre lies inside `truth_box`, nearest its centre.
fn matched(found: &[PersonObservation], truth_box: [f64; 4]) -> Option<&PersonObservation> {
    let (tx, ty) = (
        truth_box[0] + truth_box[2] / 2.0,
        truth_box[1] + truth_box[3] / 2.0,
    );
    let distance = |p: &PersonObservation| {
        let (x, y) = centre(p.bbox);
        (f64::from(x) - tx).powi(2) + (f64::from(y) - ty).powi(2)
    };
    found
        .iter()
        .filter(|p| inside(centre(p.bbox), truth_box))
        .min_by(|a, b| distance(a).total_cmp(&distance(b)))
}

fn torso(points: &[[f64; 3]]) -> f64 {
    let (s, h) = (points[5], points[12]);
    ((s[0] - h[0]).powi(2) + (s[1] - h[1]).powi(2)).sqrt()
}

/// PCK at 0.2, face recall and photo agreement of each precision. The photos are
/// scikit-image's `astronaut.png` and `camera.png` from the setup's runtime venv.
pub fn accuracy(
    precisions: &[Precision],
    progress: &ProgressBar,
) -> Result<Vec<(Precision, Accuracy)>> {
    let snapshots = accuracy_snapshots()?;
    let photos: Vec<Frame> = ["astronaut.png", "camera.png"]
        .iter()
        .map(|name| Frame::read_png(&skimage_photo(name)?).map_err(Error::from))
        .collect::<Result<_>>()?;
    let reference = {
        let mut fp32 = Perception::new(&PerceptionConfig::default())?;
        photos
            .iter()
            .map(|photo| {
                fp32.reset();
                fp32.process(photo)
            })
            .collect::<std::result::Result<Vec<_>, _>>()?
    };
    let mut out = Vec::new();
    for &precision in precisions {
        let mut perception =
            Perception::new(&crate::running::quantized::config(precision, progress)?)?;
        let mut score = Accuracy::default();
        for (frame, truth) in &snapshots {
            perception.reset();
            let found = perception.process(frame)?;
            score.add_frame(&found, truth.iter());
            progress.tick();
        }
        for (photo, fp32) in photos.iter().zip(&reference) {
            perception.reset();
            let found = perception.process(photo)?;
            let Some(anchor) = fp32.first() else {
                continue;
            };
            score.photos += 1;
            let anchor_box = anchor.bbox.map(f64::from);
            let detection = matched(&found, anchor_box);
            score.photo_faces_agreeing +=
                usize::from(detection.is_some_and(|d| d.face.is_some()) == anchor.face.is_some());
            let points: Vec<[f64; 3]> = anchor.keypoints.iter().map(|p| p.map(f64::from)).collect();
            let reach = 0.2 * torso(&points);
            for (k, a) in points.iter().enumerate() {
                if a[2] < 0.3 {
                    continue;
                }
                score.photo_keypoints += 1;
                if let Some(d) = detection {
                    let p = d.keypoints[k];
                    let distance = ((f64::from(p[0]) - a[0]).powi(2)
                        + (f64::from(p[1]) - a[1]).powi(2))
                    .sqrt();
                    score.photo_keypoints_agreeing += usize::from(distance <= reach);
                }
            }
        }
        out.push((precision, score));
    }
    Ok(out)
}

/// A photo bundled with scikit-image in the setup's runtime venv.
fn skimage_photo(name: &str) -> Result<std::path::PathBuf> {
    let lib = crate::paths::cache_dir().join("runtime-venv/lib");
    let python = std::fs::read_dir(&lib)
        .map_err(|e| Error::io(&lib, "cannot list (run scripts/setup)", e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("python3"))
        })
        .ok_or_else(|| Error::bad_file(&lib, "no python3.* folder (run scripts/setup)"))?;
    Ok(python.join("site-packages/skimage/data").join(name))
}

/// GFLOP of each network at the pipeline's input shapes, counted from the ONNX graphs by
/// `scripts/count_flops.py` (Conv/MatMul/Gemm multiply-adds): `{name: {"gflop": G}}`.
pub(crate) fn network_gflop() -> Result<Value> {
    let python = crate::paths::cache_dir().join("runtime-venv/bin/python");
    let models = hri_perception::default_models_dir();
    run_peer_script(
        &python,
        "scripts/count_flops.py",
        &[models.as_os_str()],
        &[],
    )
}

/// This CPU's fp32 peak per core, GFLOP/s, and how it was reckoned: FLOPs per cycle from the
/// widest vector FMA `/proc/cpuinfo` lists (AVX-512: 2 units × 16 lanes × 2 = 64; AVX2 + FMA:
/// 32; else 8) × the clock its model name states (else `cpu MHz`). Turbo clocks are not
/// known here, so the true peak may be higher and the distances below optimistic.
pub(crate) fn peak_gflop_per_s_per_core() -> (f64, String) {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let flags = info
        .lines()
        .find(|l| l.starts_with("flags"))
        .unwrap_or_default();
    let has = |flag: &str| flags.split_whitespace().any(|f| f == flag);
    let per_cycle = if has("avx512f") {
        64.0
    } else if has("avx2") && has("fma") {
        32.0
    } else {
        8.0
    };
    let model = info
        .lines()
        .find(|l| l.starts_with("model name"))
        .unwrap_or_default();
    let stated_ghz = model
        .rsplit_once('@')
        .and_then(|(_, f)| f.trim().trim_end_matches("GHz").trim().parse::<f64>().ok());
    let mhz = info
        .lines()
        .find(|l| l.starts_with("cpu MHz"))
        .and_then(|l| l.split(':').nth(1))
        .and_then(|v| v.trim().parse::<f64>().ok());
    let ghz = stated_ghz.or(mhz.map(|m| m / 1000.0)).unwrap_or(f64::NAN);
    (
        per_cycle * ghz,
        format!("{per_cycle} FLOP/cycle × {ghz:.2} GHz per core"),
    )
}

/// Adds the GFLOP a row's stages did, the GFLOP/s they achieved and the fp32 peak of the
/// threads they ran on. Int8 rows count the same operations (GOP/s) against the fp32 peak.
fn add_floor(row: &mut Value, flops: &Value, peak: &(f64, String)) {
    let gflop = |name: &str| flops[name]["gflop"].as_f64().unwrap_or(f64::NAN);
    let count = |key: &str| row[key].as_f64().unwrap_or(0.0);
    let threads = count("threads");
    let pose = gflop("movenet-multipose");
    let face = gflop("blazeface") * count("face_searches");
    let emotion = gflop("emotion") * count("faces");
    let rate = |g: f64, ms: f64| if ms > 0.0 { g / (ms / 1e3) } else { f64::NAN };
    let total = pose + face + emotion;
    let achieved = json!({
        "pose": rate(pose, count("pose_ms")),
        "face": rate(face, count("face_ms")),
        "emotion": rate(emotion, count("emotion_ms")),
        "total": rate(total, count("total_ms")),
    });
    row["gflop"] = json!({"pose": pose, "face": face, "emotion": emotion, "total": total});
    row["gflop_per_s"] = achieved;
    row["peak_gflop_per_s"] = json!(peak.0 * threads);
    row["peak_rule"] = json!(peak.1);
    row["floor_ms"] = json!(total / (peak.0 * threads) * 1e3);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_floor_counts_each_search_and_face_once_and_scales_the_peak_by_threads() {
        let flops = json!({
            "movenet-multipose": {"gflop": 1.5},
            "blazeface": {"gflop": 0.4},
            "emotion": {"gflop": 0.1},
        });
        let mut row = json!({
            "threads": 2, "face_searches": 3, "faces": 2,
            "pose_ms": 15.0, "face_ms": 12.0, "emotion_ms": 2.0, "total_ms": 30.0,
        });
        add_floor(&mut row, &flops, &(100.0, "test peak".to_owned()));
        let close = |v: &Value, want: f64| (v.as_f64().unwrap_or(f64::NAN) - want).abs() < 1e-9;
        assert!(close(&row["gflop"]["face"], 1.2), "{row}");
        assert!(close(&row["gflop"]["total"], 2.9), "{row}");
        assert!(close(&row["gflop_per_s"]["pose"], 100.0), "{row}");
        assert!(close(&row["gflop_per_s"]["emotion"], 100.0), "{row}");
        assert!(close(&row["peak_gflop_per_s"], 200.0), "{row}");
        assert!(close(&row["floor_ms"], 14.5), "{row}");
    }
}
