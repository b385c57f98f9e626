//! `hri-bench bench scenario`: the closed loop's real-time factors (full perception in serial
//! and pipelined lockstep, the oracle), Zenoh frame latency on loopback, memory over a long
//! oracle run, and each stage's share of a serial frame for one and for three people beside
//! its distance to the floor ([`stage_shares`]); for the serial lockstep runs, where a
//! frame's wall time went on its way round the loop (`*_legs_ms`, [`crate::running::timeline`]).

use std::sync::Arc;
use std::time::{Duration, Instant};

use hri_sim::World;
use hri_sim::human::HumanAssets;
use indicatif::ProgressBar;
use serde_json::{Map, Value, json};
use zenoh::Wait;

use super::median;
use crate::error::{Error, Result};
use crate::running::quantized::PerceptionSettings;
use crate::running::suite::{SuiteOptions, run_suite};
use crate::running::timeline::Timeline;

/// Every network on every frame (the default up to the default model's recipe v9), timed
/// beside the default.
const FULL: PerceptionSettings = PerceptionSettings::FULL;

/// A key's suffix for each setting that departs from the default
/// ([`PerceptionSettings::default`]): none for the default itself.
fn settings_suffix(settings: &PerceptionSettings) -> String {
    let default = PerceptionSettings::default();
    let mut suffix = String::new();
    if settings.face_refresh != default.face_refresh {
        suffix.push_str(&format!("_face_refresh_{}", settings.face_refresh));
    }
    if settings.follow != default.follow {
        match settings.follow {
            Some(n) => suffix.push_str(&format!("_follow_{n}")),
            None => suffix.push_str("_no_follow"),
        }
    }
    if settings.face_model != default.face_model {
        suffix.push_str(&format!("_{}_face", settings.face_model));
    }
    suffix
}

/// What `bench scenario` measures.
#[derive(Debug, Clone)]
pub struct ScenarioBenchOptions {
    /// Scenarios for the oracle memory run.
    pub cases: usize,
    /// Frames for the Zenoh latency measurement.
    pub frames: usize,
    /// Skip the full-perception lockstep run (the slow part).
    pub no_perception: bool,
    /// The intent model of the full-perception runs.
    pub model: std::path::PathBuf,
}

/// The figures, by name.
pub fn measure(
    options: &ScenarioBenchOptions,
    progress: &ProgressBar,
) -> Result<Map<String, Value>> {
    let mut out = Map::new();
    zenoh_latency(options, &mut out)?;
    let assets = HumanAssets::load(&crate::paths::asset_dir())?;
    oracle_real_time(options, &assets, &mut out, progress)?;
    if !options.no_perception {
        lockstep_runs(options, &mut out)?;
        stage_breakdowns(options, &assets, &mut out, progress)?;
    }
    Ok(out)
}

/// Zenoh frame latency between two sessions on loopback TCP (one process).
fn zenoh_latency(args: &ScenarioBenchOptions, out: &mut Map<String, Value>) -> Result<()> {
    let port = 17447 + (std::process::id() % 1000) as u16;
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let a = crate::wire::bus::BusConfig {
        listen: vec![endpoint.clone()],
        connect: Vec::new(),
        file: None,
    }
    .open()?;
    let b = crate::wire::bus::BusConfig {
        listen: Vec::new(),
        connect: vec![endpoint],
        file: None,
    }
    .open()?;
    let subscriber = b
        .declare_subscriber("bench/frames")
        .wait()
        .map_err(|e| Error::bus("bench: subscribing", e))?;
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
            .map_err(|e| Error::bus("bench: put", e))?;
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

    Ok(())
}

/// Oracle mode real-time factor and memory over many scenarios.
fn oracle_real_time(
    args: &ScenarioBenchOptions,
    assets: &HumanAssets,
    out: &mut Map<String, Value>,
    progress: &ProgressBar,
) -> Result<()> {
    let suite = crate::paths::suites_dir();
    let mut cases = Vec::new();
    for scenario in ["library", "corridor", "two-person", "negatives"] {
        for file in hri_scenarios::load_suite(&suite.join(scenario))? {
            cases.extend(file.expand());
        }
    }
    cases.truncate(args.cases);
    progress.set_length(cases.len() as u64);
    progress.set_position(0);
    let bar = progress;
    let (mut sim_s, started) = (0.0, Instant::now());
    let mut rss = Vec::new();
    for case in &cases {
        let mut world = World::new(case, assets, false)?;
        for _ in 0..world.frame_count() {
            let _ = world.observe()?;
            world.advance_frame();
        }
        sim_s += world.frame_count() as f64 * world.frame_period();
        rss.push(super::soak::status_kib("VmRSS:").unwrap_or(0));
        bar.inc(1);
    }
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
        json!(super::soak::status_kib("VmHWM:").unwrap_or(0) as f64 / 1024.0),
    );

    Ok(())
}

/// Lockstep with full perception: one library scenario through every node.
fn lockstep_runs(args: &ScenarioBenchOptions, out: &mut Map<String, Value>) -> Result<()> {
    let suite = crate::paths::suites_dir();
    let file = suite.join("library/direct-approach.toml");
    let case = hri_scenarios::load(&file)?.case(0);
    // Serial (the sim waits for each frame's command), and pipelined with one frame of
    // latency (the sim renders frame k + 1 while the nodes work on frame k) and with two
    // (render k + 1, pose k and the person stage on k − 1 at once: the perception node runs
    // its two stages on two threads). No overlap is possible without latency: the camera
    // rides on the arm, so frame k + 1 shows the command decided on frame k.
    // The factor is over the frame loop; the set-up (world, nodes loading their models,
    // the first frame's shaders) is reported beside it.
    // Then serial again with every network on every frame (`--face-refresh 1 --follow off
    // --face-model back`), and both settings with three people: issue 18's real-time
    // goals are over serial lockstep.
    let corridor =
        hri_scenarios::load(&suite.join("corridor/passers-and-approacher.toml"))?.case(0);
    let default = PerceptionSettings::default();
    let runs = [
        (&case, 0u64, default, "lockstep"),
        (&case, 1, default, "lockstep_pipelined_1_frame"),
        (&case, 2, default, "lockstep_pipelined_2_frames"),
        (&case, 0, FULL, "lockstep_full"),
        (&corridor, 0, default, "lockstep_3_people"),
        (&corridor, 0, FULL, "lockstep_3_people_full"),
    ];
    for (case, latency, perception, name) in runs {
        let mut options = SuiteOptions::new(args.model.clone());
        options.timeout = Duration::from_secs(30);
        options.latency_frames = latency;
        options.perception = perception;
        // Serial runs also say where a frame's wall time went, leg by leg.
        let timeline = (latency == 0).then(|| Arc::new(Timeline::new()));
        options.timeline = timeline.clone();
        let run = run_suite(
            "bench",
            std::slice::from_ref(case),
            &options,
            &ProgressBar::hidden(),
        )?;
        let sum = |field: fn(&crate::reporting::score::ScenarioScore) -> f64| -> f64 {
            run.report.scenarios.iter().map(field).sum()
        };
        let (sim_s, loop_s, wall_s) = (
            sum(|s| s.duration_s),
            sum(|s| s.loop_wall_s),
            sum(|s| s.wall_s),
        );
        let passed = run.report.summary.passed == run.report.summary.scenarios;
        out.insert(format!("{name}_sim_s"), json!(sim_s));
        out.insert(format!("{name}_real_time_factor"), json!(sim_s / loop_s));
        out.insert(format!("{name}_setup_s"), json!(wall_s - loop_s));
        out.insert(format!("{name}_passed"), json!(passed));
        out.insert(format!("{name}_perception"), json!(perception.label()));
        if let Some(timeline) = timeline {
            let (legs, frames) = timeline.legs();
            let total: f64 = legs.iter().map(|(_, ms)| ms).sum();
            let bus: f64 = legs
                .iter()
                .filter(|(leg, _)| leg.starts_with("bus_"))
                .map(|(_, ms)| ms)
                .sum();
            let mut by_leg: Map<String, Value> = legs
                .into_iter()
                .map(|(leg, ms)| (leg.to_owned(), json!(ms)))
                .collect();
            by_leg.insert("frames".into(), json!(frames));
            by_leg.insert("total".into(), json!(total));
            by_leg.insert("bus".into(), json!(bus));
            out.insert(format!("{name}_legs_ms"), Value::Object(by_leg));
        }
    }
    Ok(())
}

/// Where a serial frame's time goes, one person and three: every network on every
/// frame, then each of the default's savings added in turn (faces every third frame,
/// people followed on crops, the front-camera face detector: the default).
fn stage_breakdowns(
    args: &ScenarioBenchOptions,
    assets: &HumanAssets,
    out: &mut Map<String, Value>,
    progress: &ProgressBar,
) -> Result<()> {
    let suite = crate::paths::suites_dir();
    let default = PerceptionSettings::default();
    for (script, name) in [
        ("library/direct-approach.toml", "stages_1_person"),
        ("corridor/passers-and-approacher.toml", "stages_3_people"),
    ] {
        let case = hri_scenarios::load(&suite.join(script))?.case(0);
        let faces_less_often = PerceptionSettings {
            face_refresh: default.face_refresh,
            ..FULL
        };
        let followed = PerceptionSettings {
            follow: default.follow,
            ..faces_less_often
        };
        for settings in [FULL, faces_less_often, followed, default] {
            let key = format!("{name}{}", settings_suffix(&settings));
            let shares = stage_shares(&case, assets, &args.model, &settings, progress)?;
            out.insert(key, shares);
        }
    }
    Ok(())
}

/// Every stage of the serial loop timed in one thread, without the bus: physics (people and
/// arm stepped one frame), render, pose, face search, emotion, features + tracking, intent
/// (one model step and detector update per track). Returns the mean ms per frame of each, its
/// share, the compute-only real-time factor, the networks' floor (the GFLOP counted from
/// their graphs for the detections, crops, searches and faces this case had, over this CPU's
/// fp32 peak on the perception threads; `bench perception` says how the peak is reckoned),
/// and the pose and faces against the case's truth on every frame (people found, PCK at 0.2,
/// face recall), so that a cheaper setting's accuracy is read beside its speed.
pub fn stage_shares(
    case: &hri_scenarios::Case,
    assets: &HumanAssets,
    model: &std::path::Path,
    settings: &PerceptionSettings,
    progress: &ProgressBar,
) -> Result<Value> {
    use hri_perception::{FaceModel, Frame, Perception};
    let mut world = World::new(case, assets, true)?;
    let config = settings.config(&ProgressBar::hidden())?;
    let threads = config.runtime.threads as f64;
    let mut perception = Perception::new(&config)?;
    let mut intent =
        crate::running::nodes::IntentTask::load(model, hri_intent::DetectorConfig::default())?;
    let frames = world.frame_count();
    progress.set_length(frames);
    progress.set_position(0);
    // physics, render, pose, face, emotion, features + tracking, intent (ms, summed)
    let mut ms = [0.0f64; 7];
    let (mut searches, mut faces) = (0usize, 0usize);
    let (mut detections, mut crops) = (0usize, 0usize);
    // The pose and faces against the truth, as `bench perception` scores its renders.
    let mut accuracy = super::perception::Accuracy::default();
    let elapsed_ms = |start: Instant| start.elapsed().as_secs_f64() * 1e3;
    for _ in 0..frames {
        let start = Instant::now();
        let observation = world.observe()?;
        ms[1] += elapsed_ms(start);
        let image = observation
            .image
            .ok_or_else(|| Error::invalid("bench scenario", "no frame rendered"))?;
        let frame = Frame::from_rgb(image.width, image.height, image.rgb)?;
        let people = perception.process(&frame)?;
        accuracy.add_frame(&people, observation.truth.iter().map(|t| &t.truth));
        let t = perception.timings();
        ms[2] += t.pose_ms;
        ms[3] += t.face_ms;
        ms[4] += t.emotion_ms;
        ms[5] += t.features_ms + t.tracking_ms;
        // The searches and emotion reads that ran (a face refresh skips some).
        searches += t.face_searches as usize;
        faces += t.emotion_reads as usize;
        detections += t.pose_detections as usize;
        crops += t.pose_crops as usize;
        let start = Instant::now();
        for person in &people {
            intent.update_track(person.track_id, &person.features, person.bbox)?;
        }
        ms[6] += elapsed_ms(start);
        let start = Instant::now();
        world.advance_frame();
        ms[0] += elapsed_ms(start);
        progress.inc(1);
    }
    let n = frames.max(1) as f64;
    let total: f64 = ms.iter().sum::<f64>() / n;
    let names = [
        "physics",
        "render",
        "pose",
        "face",
        "emotion",
        "features_tracking",
        "intent",
    ];
    let mut stages = Map::new();
    for (name, sum) in names.iter().zip(ms) {
        stages.insert(
            (*name).to_owned(),
            json!({"ms_per_frame": sum / n, "share": sum / n / total}),
        );
    }
    let flops = super::perception::network_gflop()?;
    let gflop = |name: &str| flops[name]["gflop"].as_f64().unwrap_or(f64::NAN);
    let network_gflop = (gflop("movenet-multipose") * detections as f64
        + gflop("movenet-lightning") * crops as f64
        + gflop(match settings.face_model {
            FaceModel::Back => "blazeface",
            FaceModel::Front => "blazeface-front",
        }) * searches as f64
        + gflop("emotion") * faces as f64)
        / n;
    let (peak, rule) = super::perception::peak_gflop_per_s_per_core();
    let network_ms = (ms[2] + ms[3] + ms[4]) / n;
    Ok(json!({
        "people": case.people.len(),
        "face_refresh": settings.face_refresh,
        "follow": settings.follow,
        "face_model": settings.face_model.name(),
        "perception": settings.label(),
        "pose_detections": detections,
        "pose_crops": crops,
        "accuracy": {
            "counts": accuracy,
            "found": accuracy.found as f64 / accuracy.people.max(1) as f64,
            "pck_0_2": accuracy.pck(),
            "face_recall": accuracy.face_recall(),
        },
        "frames": frames,
        "compute_real_time_factor": world.frame_period() * 1e3 / total,
        "ms_per_frame": total,
        "stages": stages,
        "network_gflop_per_frame": network_gflop,
        "network_gflop_per_s": network_gflop / (network_ms / 1e3),
        "network_floor_ms_per_frame": network_gflop / (peak * threads) * 1e3,
        "peak_gflop_per_s": peak * threads,
        "peak_rule": format!("{rule} × {threads} threads"),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_timed_setting_gets_its_own_key_named_by_its_departures_from_the_default() {
        let faces_less_often = PerceptionSettings {
            face_refresh: 3,
            ..FULL
        };
        let followed = PerceptionSettings {
            follow: Some(15),
            ..faces_less_often
        };
        let keys: Vec<String> = [
            PerceptionSettings::default(),
            FULL,
            faces_less_often,
            followed,
            PerceptionSettings {
                follow: Some(5),
                ..PerceptionSettings::default()
            },
        ]
        .iter()
        .map(settings_suffix)
        .collect();
        assert_eq!(
            keys,
            [
                "",
                "_face_refresh_1_no_follow_back_face",
                "_no_follow_back_face",
                "_back_face",
                "_follow_5",
            ]
        );
    }
}
