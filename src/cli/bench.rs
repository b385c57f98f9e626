//! `hri-bench bench …`: rerunnable speed measurements (the library's [`hri_bench::tools::bench`]),
//! printed as text or as JSON alone on stdout (`--json`).

use std::path::PathBuf;

use clap::{Args, Subcommand};
use hri_bench::models::default_model;
use hri_bench::progress;
#[cfg(feature = "reference-engines")]
use hri_bench::tools::bench::intent::IntentBenchOptions;
use hri_bench::tools::bench::perception::PerceptionBenchOptions;
use hri_bench::tools::bench::physics::PhysicsOptions;
use hri_bench::tools::bench::render::RenderBenchOptions;
use hri_bench::tools::bench::scenario::ScenarioBenchOptions;
#[cfg(feature = "reference-engines")]
use hri_intent::features::WINDOW;
use hri_perception::Precision;
use serde_json::json;

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Physics steps/s of the arm alone and with 3 kinematic human-sized bodies walking nearby.
    Physics(PhysicsArgs),
    /// Frames/s of skinning + render + readback at 640×480 with 1 and 3 walking people,
    /// and the same scene drawn by pyrender (the peer) when it is installed.
    Render(RenderBenchArgs),
    /// Training windows/s of each backbone at the paper's sizes and streaming µs per frame.
    Intent(IntentBenchArgs),
    /// Per-stage perception latency for 1 and 3 people, 1 and 2 threads, vs. Python's
    /// onnxruntime running the same models on the same frames.
    Perception(PerceptionBenchArgs),
    /// Closed loop: lockstep real-time factor with full perception, oracle real-time factor,
    /// Zenoh frame latency on loopback, memory over a 100-scenario oracle run.
    Scenario(ScenarioBenchArgs),
    /// How the emotion network reads the rendered faces: a 7 × 7 confusion matrix of the
    /// sim's expressions at 1, 2 and 3 m (full perception on every frame).
    Emotion(EmotionBenchArgs),
    /// Memory over a long run in one process: oracle cases through the intent node's logic and
    /// full-perception cases through every node, RSS after each case, growth per 100 cases.
    Soak(SoakArgs),
}

#[derive(Debug, Args)]
pub struct SoakArgs {
    /// Oracle cases (0 skips the part).
    #[arg(long, default_value_t = 1000)]
    oracle_cases: usize,
    /// Full-perception cases (0 skips the part).
    #[arg(long, default_value_t = 100)]
    perception_cases: usize,
    /// Intent model (default: the bench's default model).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Write soak.json, rss.svg and rss.png into this folder.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct PhysicsArgs {
    /// Wall-clock seconds to measure each case (after a 0.5 s warm-up).
    #[arg(long, default_value_t = 3.0)]
    seconds: f64,
    /// Physics rate, Hz.
    #[arg(long, default_value_t = 240.0)]
    rate: f64,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct EmotionBenchArgs {
    /// Camera-to-face distances, m.
    #[arg(long, value_delimiter = ',', default_value = "1,2,3")]
    distances: Vec<f64>,
    /// People (varied bodies, skins, head turns) per expression and distance.
    #[arg(long, default_value_t = 6)]
    people: usize,
    /// Frames read per person.
    #[arg(long, default_value_t = 8)]
    frames: usize,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct RenderBenchArgs {
    /// Frames measured per case.
    #[arg(long, default_value_t = 40)]
    frames: usize,
    /// Image width, px.
    #[arg(long, default_value_t = 640)]
    width: u32,
    /// Image height, px.
    #[arg(long, default_value_t = 480)]
    height: u32,
    /// Python with pyrender for the peer run (default: the venv that `scripts/setup --peer` makes).
    #[arg(long)]
    peer_python: Option<PathBuf>,
    /// Draw people at full detail instead of the level of detail of their distance, which is
    /// what the scenarios draw.
    #[arg(long)]
    full_detail: bool,
    /// Skip the peer run.
    #[arg(long)]
    no_peer: bool,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct IntentBenchArgs {
    /// Windows in the synthetic training set.
    #[arg(long, default_value_t = 640)]
    windows: usize,
    /// Frames streamed for the latency figure.
    #[arg(long, default_value_t = 300)]
    frames: usize,
    /// Python with PyTorch for the peer (default: the venv `scripts/setup --peer` makes).
    #[arg(long)]
    peer_python: Option<PathBuf>,
    /// Skip the peer run.
    #[arg(long)]
    no_peer: bool,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct PerceptionBenchArgs {
    /// Timed iterations per frame and thread count (median reported).
    #[arg(long, default_value_t = 20)]
    iterations: usize,
    /// Skip the Python onnxruntime peer.
    #[arg(long)]
    no_peer: bool,
    /// Precisions to time and score, comma-separated (int8 files are quantised into the cache
    /// on first use).
    #[arg(long, value_delimiter = ',', default_value = "fp32,int8-static,int8-dynamic",
        value_parser = super::run::parse_precision)]
    precision: Vec<Precision>,
    /// Skip the accuracy part (PCK, face recall, photo agreement).
    #[arg(long)]
    no_accuracy: bool,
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
    /// Intent model of the full-perception runs (default: the bench's default model).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// Runs a measurement with a progress bar; prints its JSON alone on stdout and returns `None`
/// when `json`, else returns the report for the text printer.
fn measured<T: serde::Serialize>(
    label: &str,
    json: bool,
    measure: impl FnOnce(&progress::ProgressBar) -> hri_bench::Result<T>,
) -> anyhow::Result<Option<T>> {
    let bar = progress::bar(0, label);
    let report = measure(&bar);
    bar.finish_and_clear();
    let report = report?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(None);
    }
    Ok(Some(report))
}

pub fn run(command: BenchCommand) -> anyhow::Result<()> {
    match command {
        BenchCommand::Physics(args) => physics(&args),
        BenchCommand::Render(args) => render(&args),
        BenchCommand::Intent(args) => intent(&args),
        BenchCommand::Perception(args) => perception(&args),
        BenchCommand::Scenario(args) => scenario(&args),
        BenchCommand::Soak(args) => soak(&args),
        BenchCommand::Emotion(args) => emotion(&args),
    }
}

fn emotion(args: &EmotionBenchArgs) -> anyhow::Result<()> {
    use hri_bench::tools::bench::emotion::{self, EmotionBenchOptions};
    let options = EmotionBenchOptions {
        distances: args.distances.clone(),
        people: args.people,
        frames: args.frames,
        ..EmotionBenchOptions::default()
    };
    let assets = hri_sim::human::HumanAssets::load(&hri_bench::paths::asset_dir())?;
    let config = hri_bench::running::quantized::config_with_progress(Precision::Fp32)?;
    let scratch = std::env::temp_dir().join(format!("hri-bench-emotion-{}", std::process::id()));
    let report = measured("faces read", args.json, |bar| {
        bar.set_length(emotion::case_count(&options));
        emotion::run(&options, &assets, &config, &scratch, bar)
    });
    let _ = std::fs::remove_dir_all(&scratch);
    let Some(report) = report? else {
        return Ok(());
    };
    println!(
        "emotion benchmark: the top class of each rendered expression, {} frames per row",
        report.frames_per_expression
    );
    for matrix in &report.matrices {
        println!(
            "\n{:<9}{}",
            format!("{} m", matrix.distance_m),
            matrix
                .read_as
                .iter()
                .map(|c| format!("{c:>9}"))
                .collect::<String>()
        );
        for (row, counts) in matrix.counts.iter().enumerate() {
            println!(
                "{:<9}{}   recall {:.2}",
                matrix.rendered[row],
                counts.iter().map(|c| format!("{c:>9}")).collect::<String>(),
                matrix.recall[row]
            );
        }
    }
    Ok(())
}

fn physics(args: &PhysicsArgs) -> anyhow::Result<()> {
    let options = PhysicsOptions {
        seconds: args.seconds,
        rate: args.rate,
    };
    let Some(report) = measured("physics (ms)", args.json, |bar| {
        hri_bench::tools::bench::physics::measure_physics(&options, bar)
    })?
    else {
        return Ok(());
    };
    println!(
        "physics benchmark, MyCobot 320 at {} Hz, {} s per case, single thread",
        report.rate_hz, report.seconds
    );
    for case in &report.cases {
        println!(
            "  {:<28} {:>9.0} steps/s  ({:>6.1}x real time, {} steps in {:.2} s)",
            case.case, case.steps_per_second, case.real_time_factor, case.steps, case.wall_s
        );
    }
    println!(
        "  ratio with people / alone: {:.3}",
        report.ratio_with_people_to_alone
    );
    Ok(())
}

fn render(args: &RenderBenchArgs) -> anyhow::Result<()> {
    let options = RenderBenchOptions {
        frames: args.frames,
        width: args.width,
        height: args.height,
        peer_python: args.peer_python.clone(),
        full_detail: args.full_detail,
        no_peer: args.no_peer,
    };
    let Some(report) = measured("render (frames)", args.json, |bar| {
        hri_bench::tools::bench::render::measure(&options, bar)
    })?
    else {
        return Ok(());
    };
    println!(
        "render benchmark, {}×{} on {}, median of {} frames, people at {}",
        report.width,
        report.height,
        report.adapter,
        report.frames,
        if report.full_detail {
            "full detail"
        } else {
            "the level of detail of their distance"
        }
    );
    for case in &report.cases {
        println!(
            "  {} people: full frame {:>6.1} ms ({:>5.1} fps; CPU {:>5.1} ms; skinning {:>5.1} ms; {} triangles), render+readback {:>6.1} ms{}",
            case.people,
            case.full_frame_ms,
            case.full_frame_fps,
            case.full_frame_cpu_ms,
            case.skinning_ms,
            case.triangles,
            case.render_only_ms,
            match (case.peer_render_ms, case.peer_ratio) {
                (Some(p), Some(r)) => format!(", pyrender {p:.1} ms (peer/ours {r:.2}x)"),
                _ => String::new(),
            }
        );
    }
    println!("  peer: {}", report.peer);
    Ok(())
}

#[cfg(feature = "reference-engines")]
fn intent(args: &IntentBenchArgs) -> anyhow::Result<()> {
    let options = IntentBenchOptions {
        windows: args.windows,
        frames: args.frames,
        peer_python: args.peer_python.clone(),
        no_peer: args.no_peer,
    };
    let Some(report) = measured("intent", args.json, |bar| {
        hri_bench::tools::bench::intent::measure(&options, bar)
    })?
    else {
        return Ok(());
    };
    println!(
        "intent benchmark: pose+emotion (58 inputs), T = {WINDOW}, batch 64; the GRU on its hand-written pass (every build's) and on burn (the reference), the LSTM and the Transformer on burn's flex CPU backend"
    );
    for row in &report.backbones {
        println!(
            "  {:<12} {:<18} hidden {:>3}: training {:>7.0} windows/s; streaming {:>7.0} µs/frame median, {:>7.0} p90",
            format!("{:?}", row.architecture),
            row.engine,
            row.hidden,
            row.train_windows_per_second,
            row.stream_median_us_per_frame,
            row.stream_p90_us_per_frame
        );
    }
    let r = &report.mint_rvae;
    println!(
        "  MINT-RVAE (MLP 256-128-64, GRU 128, latent 32): training {:.0} windows/s over {} windows at teacher forcing 1, {:.0} at 0.5 (hand-written pass, {} kernels)",
        r.train_windows_per_second, r.windows, r.scheduled_sampling_windows_per_second, r.simd
    );
    println!(
        "  MINT-RVAE on two threads (the same weights): {:.0} windows/s at teacher forcing 1, {:.0} at 0.5",
        r.two_threads_train_windows_per_second, r.two_threads_scheduled_sampling_windows_per_second
    );
    println!(
        "  MINT-RVAE through burn's autodiff, the same run: {:.0} windows/s at teacher forcing 1, {:.0} at 0.5 (hand-written / autodiff {:.2})",
        r.autodiff_train_windows_per_second,
        r.autodiff_scheduled_sampling_windows_per_second,
        r.ratio_vs_autodiff
    );
    match (
        r.peer_windows_per_second_1_thread,
        r.peer_windows_per_second_all_threads,
    ) {
        (Some(one), Some(all)) => println!(
            "  peer, the same epoch in {}: {one:.0} windows/s on 1 thread (ours/peer {:.2}), {all:.0} on all threads (ours/peer {:.2}; ours on two threads/peer {:.2})",
            r.peer,
            r.train_windows_per_second / one,
            r.train_windows_per_second / all,
            r.two_threads_train_windows_per_second / all
        ),
        _ => println!("  peer: {}", r.peer),
    }
    Ok(())
}

fn perception(args: &PerceptionBenchArgs) -> anyhow::Result<()> {
    let options = PerceptionBenchOptions {
        iterations: args.iterations,
        no_peer: args.no_peer,
        precisions: args.precision.clone(),
    };
    let Some(report) = measured("perception", args.json, |bar| {
        let rows = hri_bench::tools::bench::perception::measure(&options, bar)?;
        let accuracy = if args.no_accuracy {
            Vec::new()
        } else {
            bar.set_prefix("accuracy");
            hri_bench::tools::bench::perception::accuracy(&options.precisions, bar)?
                .into_iter()
                .map(|(precision, a)| {
                    json!({"precision": precision.name(), "pck_0_2": a.pck(),
                        "face_recall": a.face_recall(), "photo_agreement": a.photo_agreement(),
                        "counts": a})
                })
                .collect()
        };
        Ok(json!({"rows": rows, "accuracy": accuracy}))
    })?
    else {
        return Ok(());
    };
    let rows = report["rows"].as_array().cloned().unwrap_or_default();
    println!(
        "perception at 640×480 (median of {} runs; ms)",
        args.iterations
    );
    println!(
        "precision     people threads  pose   face  emotion features tracking  total | python  rust/python | GFLOP/s pose  total  of peak  floor ms"
    );
    for r in &rows {
        println!(
            "{:<13} {:>6} {:>7} {:>6.1} {:>6.1} {:>8.2} {:>8.3} {:>8.3} {:>6.1} | {:>6} {:>8} | {:>12.1} {:>6.1} {:>7.1}% {:>9.1}",
            r["precision"].as_str().unwrap_or("?"),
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
            r["gflop_per_s"]["pose"].as_f64().unwrap_or(f64::NAN),
            r["gflop_per_s"]["total"].as_f64().unwrap_or(f64::NAN),
            100.0 * r["gflop_per_s"]["total"].as_f64().unwrap_or(f64::NAN)
                / r["peak_gflop_per_s"].as_f64().unwrap_or(f64::NAN),
            r["floor_ms"].as_f64().unwrap_or(f64::NAN),
        );
    }
    if let Some(rule) = rows.first().and_then(|r| r["peak_rule"].as_str()) {
        println!(
            "GFLOP counted from the graphs (scripts/count_flops.py); peak fp32: {rule} × threads; int8 rows count the same operations"
        );
    }
    let accuracy = report["accuracy"].as_array().cloned().unwrap_or_default();
    if !accuracy.is_empty() {
        println!(
            "\naccuracy: rendered people vs the sim's truth; photos (scikit-image) vs fp32's answers"
        );
        println!(
            "precision     found      PCK@0.2              face recall      photo keypoints agreeing with fp32"
        );
    }
    for a in &accuracy {
        let c = &a["counts"];
        let n = |k: &str| c[k].as_u64().unwrap_or(0);
        println!(
            "{:<13} {:>3}/{:<4} {:.3} ({:>4}/{:<4})  {:.3} ({:>3}/{:<3})  {:.3} ({}/{}), faces agree on {}/{} photos",
            a["precision"].as_str().unwrap_or("?"),
            n("found"),
            n("people"),
            a["pck_0_2"].as_f64().unwrap_or(f64::NAN),
            n("keypoints_correct"),
            n("keypoints"),
            a["face_recall"].as_f64().unwrap_or(f64::NAN),
            n("faces_found"),
            n("faces"),
            a["photo_agreement"].as_f64().unwrap_or(f64::NAN),
            n("photo_keypoints_agreeing"),
            n("photo_keypoints"),
            n("photo_faces_agreeing"),
            n("photos"),
        );
    }
    Ok(())
}

fn scenario(args: &ScenarioBenchArgs) -> anyhow::Result<()> {
    let model = default_model::resolve(args.model.as_deref())?;
    let options = ScenarioBenchOptions {
        cases: args.cases,
        frames: args.frames,
        no_perception: args.no_perception,
        model,
    };
    if let Some(out) = measured("scenario", args.json, |bar| {
        hri_bench::tools::bench::scenario::measure(&options, bar)
    })? {
        for (key, value) in out.iter().filter(|(_, v)| !v.is_object()) {
            println!("{key:<28} {value}");
        }
        for (key, value) in out.iter().filter(|(_, v)| v.is_object()) {
            if key.ends_with("_legs_ms") {
                print_legs(key, value);
            } else {
                print_stage_shares(key, value);
            }
        }
    }
    Ok(())
}

/// One `*_legs_ms` entry of `bench scenario`: a serial lockstep frame's way round the loop.
fn print_legs(key: &str, value: &serde_json::Value) {
    let number = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    println!(
        "\n{key}: {:.1} ms a frame over {} frames, of which the bus {:.2} ms",
        number(&value["total"]),
        value["frames"],
        number(&value["bus"]),
    );
    let total = number(&value["total"]);
    for leg in hri_bench::running::timeline::LEG_NAMES {
        let ms = number(&value[leg]);
        println!("  {leg:<26} {ms:>7.2} ms {:>5.1} %", 100.0 * ms / total);
    }
}

/// One `stages_*` entry of `bench scenario` as a table.
fn print_stage_shares(key: &str, value: &serde_json::Value) {
    let number = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    println!(
        "\n{key}: {} people, {} frames, {:.1} ms a frame, compute-only {:.2}× real time; \
         {} multi-person detections, {} single-person crops",
        value["people"],
        value["frames"],
        number(&value["ms_per_frame"]),
        number(&value["compute_real_time_factor"]),
        value["pose_detections"],
        value["pose_crops"],
    );
    if let Some(stages) = value["stages"].as_object() {
        for (stage, figures) in stages {
            println!(
                "  {stage:<18} {:>7.2} ms {:>5.1} %",
                number(&figures["ms_per_frame"]),
                100.0 * number(&figures["share"])
            );
        }
    }
    println!(
        "  networks: {:.2} GFLOP a frame at {:.1} GFLOP/s; floor {:.1} ms at the fp32 peak {:.0} GFLOP/s ({})",
        number(&value["network_gflop_per_frame"]),
        number(&value["network_gflop_per_s"]),
        number(&value["network_floor_ms_per_frame"]),
        number(&value["peak_gflop_per_s"]),
        value["peak_rule"].as_str().unwrap_or("?")
    );
    let accuracy = &value["accuracy"];
    println!(
        "  against the truth: {:.3} of people found, PCK@0.2 {:.3}, face recall {:.3}",
        number(&accuracy["found"]),
        number(&accuracy["pck_0_2"]),
        number(&accuracy["face_recall"]),
    );
}

fn soak(args: &SoakArgs) -> anyhow::Result<()> {
    let options = hri_bench::tools::bench::soak::SoakOptions {
        oracle_cases: args.oracle_cases,
        perception_cases: args.perception_cases,
        model: default_model::resolve(args.model.as_deref())?,
    };
    if let Some(out) = &args.out {
        hri_bench::error::create_dir(out)?;
    }
    let bar = progress::bar(0, "soak");
    let report = hri_bench::tools::bench::soak::measure(&options, &bar);
    bar.finish_and_clear();
    let report = report?;
    if let Some(out) = &args.out {
        hri_bench::tools::bench::soak::write(&report, out)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!(
        "{:<11} {:>6} {:>8} {:>8} {:>12} {:>11} {:>26} {:>12} {:>9} {:>26}",
        "part",
        "cases",
        "frames",
        "wall s",
        "decided/pass",
        "RSS MiB",
        "growth MiB/100 [95 %]",
        "results/100",
        "noise sd",
        "heap growth MiB/100 [95 %]"
    );
    for part in &report.parts {
        let [low, high] = part.growth_ci95_mib_per_100_cases;
        let growth = format!("{:.2} [{low:.2}, {high:.2}]", part.growth_mib_per_100_cases);
        let [low, high] = part.heap_growth_ci95_mib_per_100_cases;
        let heap = if part.heap_in_use_mib.is_empty() {
            "not measured".to_owned()
        } else {
            format!(
                "{:.2} [{low:.2}, {high:.2}]",
                part.heap_growth_mib_per_100_cases
            )
        };
        println!(
            "{:<11} {:>6} {:>8} {:>8.0} {:>12} {:>5.1}→{:<5.1} {growth:>26} {:>12.2} {:>9.2} {heap:>26}",
            part.part,
            part.cases,
            part.frames,
            part.wall_s,
            part.cases_with_a_decision,
            part.rss_after_warm_up_mib,
            part.rss_at_end_mib,
            part.results_held_mib_per_100_cases,
            part.residual_sd_mib
        );
    }
    println!("peak RSS {:.0} MiB", report.peak_rss_mib);
    Ok(())
}

#[cfg(not(feature = "reference-engines"))]
fn intent(_: &IntentBenchArgs) -> anyhow::Result<()> {
    anyhow::bail!(
        "`hri-bench bench intent` times the hand-written passes beside burn's reference engines, which only a build with `--features reference-engines` has: cargo run --release --features reference-engines -- bench intent"
    )
}
