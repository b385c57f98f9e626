//! `hri-bench bench perception` and `hri-bench bench scenario`: rerunnable figures for the
//! perception stages (vs. Python's onnxruntime on the same frames) and for the closed loop
//! (real-time factors, Zenoh frame latency on loopback, memory over a long suite).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use clap::Args;
use hri_perception::{
    Frame, Perception, PerceptionConfig, PoseDetection, RuntimeConfig, StageTimings, cache_dir,
    emotion_crop, head_region,
};
use hri_sim::human::HumanAssets;
use hri_sim::human::assets::default_asset_dir;
use indicatif::ProgressBar;
use serde_json::json;
use zenoh::Wait;

use crate::world::World;

#[derive(Debug, Args)]
pub struct PerceptionBenchArgs {
    /// Timed iterations per frame and thread count (median reported).
    #[arg(long, default_value_t = 20)]
    iterations: usize,
    /// Skip the Python onnxruntime peer.
    #[arg(long)]
    no_peer: bool,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct ScenarioBenchArgs {
    /// Scenarios for the oracle memory run.
    #[arg(long, default_value_t = 100)]
    cases: usize,
    /// Frames for the Zenoh latency measurement.
    #[arg(long, default_value_t = 150)]
    frames: usize,
    /// Skip the full-perception lockstep run (the slow part).
    #[arg(long)]
    no_perception: bool,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

fn standing(people: usize) -> anyhow::Result<hri_scenarios::Case> {
    let mut text = String::from(
        "name = \"bench\"\nduration = 1.0\n[camera]\nmount = \"fixed\"\nposition = [0.0, 0.0, 0.5]\nlook_at = [3.0, 0.0, 0.45]\n",
    );
    for i in 0..people {
        let y = (i as f64 - (people as f64 - 1.0) / 2.0) * 0.8;
        text.push_str(&format!(
            "[[person]]\nbody = {{ gender = {}, shirt = {i}, skin = {i} }}\nstart = {{ x = 3.0, y = {y}, heading = 180 }}\n[[person.action]]\nlook = {{ at = \"robot\" }}\n",
            if i % 2 == 0 { 0.8 } else { 0.2 }
        ));
    }
    Ok(hri_scenarios::load_str(&text, std::path::Path::new("bench.toml"))?.case(0))
}

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values.get(values.len() / 2).copied().unwrap_or(f64::NAN)
}

pub fn perception(args: &PerceptionBenchArgs) -> anyhow::Result<()> {
    if args.iterations == 0 {
        bail!("--iterations must be at least 1");
    }
    let assets = HumanAssets::load(&default_asset_dir())?;
    let dir = std::env::temp_dir().join(format!("hri-bench-perception-{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    let mut frames = Vec::new();
    for people in [1usize, 3] {
        let mut world = World::new(&standing(people)?, &assets, true)?;
        let observation = world.observe()?;
        let image = observation.image.context("no frame rendered")?;
        let frame = Frame::from_rgb(image.width, image.height, image.rgb)?;
        frame.write_png(&dir.join(format!("frame-{people}.png")))?;
        frames.push((people, frame));
    }
    let bar = ProgressBar::new((frames.len() * 2 * args.iterations) as u64);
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
                std::fs::write(
                    dir.join(format!("regions-{people}.json")),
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
    bar.finish_and_clear();
    if !args.no_peer {
        let python = cache_dir().join("runtime-venv/bin/python");
        let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scripts/perception_peer.py");
        let mut results = Vec::new();
        for threads in ["1", "2"] {
            let output = std::process::Command::new(&python)
                .arg(&script)
                .arg(&dir)
                .args([threads, &args.iterations.to_string()])
                .output()
                .with_context(|| {
                    format!(
                        "{}: cannot run the Python peer (run scripts/setup)",
                        python.display()
                    )
                })?;
            if !output.status.success() {
                bail!(
                    "Python peer failed: {}",
                    String::from_utf8_lossy(&output.stderr)
                );
            }
            results.push(serde_json::from_slice::<serde_json::Value>(&output.stdout)?);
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
    if args.json {
        println!("{}", serde_json::to_string_pretty(&json!({"rows": rows}))?);
        return Ok(());
    }
    println!(
        "perception at 640×480 (median of {} runs; ms)",
        args.iterations
    );
    println!("people threads  pose   face  emotion features tracking  total | python  rust/python");
    for r in &rows {
        println!(
            "{:>6} {:>7} {:>6.1} {:>6.1} {:>8.2} {:>8.3} {:>8.3} {:>6.1} | {:>6} {:>8}",
            r["people"],
            r["threads"],
            r["pose_ms"].as_f64().unwrap_or(0.0),
            r["face_ms"].as_f64().unwrap_or(0.0),
            r["emotion_ms"].as_f64().unwrap_or(0.0),
            r["features_ms"].as_f64().unwrap_or(0.0),
            r["tracking_ms"].as_f64().unwrap_or(0.0),
            r["total_ms"].as_f64().unwrap_or(0.0),
            r["python_total_ms"]
                .as_f64()
                .map_or("–".to_owned(), |v| format!("{v:.1}")),
            r["rust_over_python"]
                .as_f64()
                .map_or("–".to_owned(), |v| format!("{v:.3}")),
        );
    }
    Ok(())
}

fn rss_kib(field: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status
        .lines()
        .find(|l| l.starts_with(field))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
}

pub fn scenario(args: &ScenarioBenchArgs) -> anyhow::Result<()> {
    let mut out = serde_json::Map::new();
    // 1. Zenoh frame latency between two sessions on loopback TCP (one process).
    let port = 17447 + (std::process::id() % 1000) as u16;
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let a = crate::bus::BusConfig {
        listen: vec![endpoint.clone()],
        connect: Vec::new(),
    }
    .open()?;
    let b = crate::bus::BusConfig {
        listen: Vec::new(),
        connect: vec![endpoint],
    }
    .open()?;
    let subscriber = b
        .declare_subscriber("bench/frames")
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    std::thread::sleep(Duration::from_millis(500));
    let origin = Instant::now();
    let frame = vec![127u8; 640 * 480 * 3 + 8];
    let mut latencies = Vec::new();
    for _ in 0..args.frames {
        let mut payload = frame.clone();
        let sent = origin.elapsed().as_nanos() as u64;
        payload[..8].copy_from_slice(&sent.to_le_bytes());
        a.put("bench/frames", payload)
            .wait()
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        if let Ok(Some(sample)) = subscriber.recv_timeout(Duration::from_secs(2)) {
            let bytes = sample.payload().to_bytes();
            let mut stamp = [0u8; 8];
            stamp.copy_from_slice(&bytes[..8]);
            latencies.push(
                (origin.elapsed().as_nanos() as u64 - u64::from_le_bytes(stamp)) as f64 / 1e6,
            );
        }
        std::thread::sleep(Duration::from_millis(33));
    }
    latencies.sort_by(f64::total_cmp);
    let p99 = latencies
        .get((latencies.len() * 99 / 100).min(latencies.len().saturating_sub(1)))
        .copied();
    out.insert("zenoh_frames".into(), json!(latencies.len()));
    out.insert("zenoh_median_ms".into(), json!(median(latencies.clone())));
    out.insert("zenoh_p99_ms".into(), json!(p99));
    drop(subscriber);
    let _ = (a.close().wait(), b.close().wait());

    // 2. Oracle mode real-time factor and memory over many scenarios.
    let assets = HumanAssets::load(&default_asset_dir())?;
    let suite = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/suites");
    let mut cases = Vec::new();
    for scenario in ["library", "corridor", "two-person", "negatives"] {
        for file in hri_scenarios::load_suite(&suite.join(scenario))? {
            cases.extend(file.expand());
        }
    }
    cases.truncate(args.cases);
    let bar = ProgressBar::new(cases.len() as u64);
    let (mut sim_s, started) = (0.0, Instant::now());
    let mut rss = Vec::new();
    for case in &cases {
        let mut world = World::new(case, &assets, false)?;
        for _ in 0..world.frame_count() {
            let _ = world.observe()?;
            world.advance_frame();
        }
        sim_s += world.frame_count() as f64 * world.frame_period();
        rss.push(rss_kib("VmRSS:").unwrap_or(0));
        bar.inc(1);
    }
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    out.insert("oracle_cases".into(), json!(cases.len()));
    out.insert("oracle_real_time_factor".into(), json!(sim_s / wall));
    let tenth = (rss.len() / 10).max(1);
    out.insert(
        "rss_mib_after_first_tenth".into(),
        json!(rss.get(tenth - 1).copied().unwrap_or(0) as f64 / 1024.0),
    );
    out.insert(
        "rss_mib_at_end".into(),
        json!(rss.last().copied().unwrap_or(0) as f64 / 1024.0),
    );
    out.insert(
        "peak_rss_mib".into(),
        json!(rss_kib("VmHWM:").unwrap_or(0) as f64 / 1024.0),
    );

    // 3. Lockstep with full perception: one library scenario through every node.
    if !args.no_perception {
        let file = suite.join("library/direct-approach.toml");
        let case = hri_scenarios::load(&file)?.case(0);
        // Serial (the sim waits for each frame's command) and pipelined with one frame of
        // latency (the sim renders frame k + 1 while the nodes work on frame k).
        // The factor is over the frame loop; the set-up (world, nodes loading their models,
        // the first frame's shaders) is reported beside it.
        for (latency, name) in [(0u64, "lockstep"), (1, "lockstep_pipelined_1_frame")] {
            let (sim_s, loop_s, wall_s, passed) = super::scenario::run_quiet(&case, latency)?;
            out.insert(format!("{name}_sim_s"), json!(sim_s));
            out.insert(format!("{name}_real_time_factor"), json!(sim_s / loop_s));
            out.insert(format!("{name}_setup_s"), json!(wall_s - loop_s));
            out.insert(format!("{name}_passed"), json!(passed));
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        for (key, value) in &out {
            println!("{key:<28} {value}");
        }
    }
    Ok(())
}
