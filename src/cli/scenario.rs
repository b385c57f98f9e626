//! `run`, `test`, `demo`, `dataset` and `node`: scenarios through the nodes over Zenoh.

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Context, bail};
use clap::Args;
use hri_intent::DetectorConfig;
use hri_intent::data::FrameRow;
use hri_intent::features::{EMOTION_DIM, FEATURE_DIM, POSE_DIM, pose_features};
use hri_perception::{NO_FACE_EMOTION, PerceptionConfig, RuntimeConfig, cache_dir};
use hri_scenarios::Case;
use hri_sim::human::HumanAssets;
use hri_sim::human::assets::default_asset_dir;
use indicatif::{ProgressBar, ProgressStyle};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::bus::BusConfig;
use crate::digest::Digest;
use crate::nodes::{
    ArmBehaviour, NODE_NAMES, NodeContext, spawn_arm, spawn_intent, spawn_perception,
};
use crate::runner::{Mode, Runner, run_id, stop_flag};
use crate::score::Report;
use crate::trace::Trace;
use crate::world::World;

/// Options shared by `run`, `test` and `demo`.
#[derive(Debug, Args, Clone)]
pub struct RunOptions {
    /// Folder for report.json, report.md and junit.xml.
    #[arg(long)]
    pub(crate) report: Option<PathBuf>,
    /// MCAP trace of every topic (default: failed scenarios get `<report>/failed-<name>.mcap`).
    #[arg(long)]
    pub(crate) record: Option<PathBuf>,
    /// Lockstep (deterministic) or real time.
    #[arg(long, value_enum, default_value = "lockstep")]
    pub(crate) mode: Mode,
    /// Intent model: a folder from `intent train`, or an ONNX file (`*.onnx`, input
    /// [batch, 15, 58] raw features; default: the bench's default model, trained on first use).
    #[arg(long)]
    pub(crate) model: Option<PathBuf>,
    /// Decision threshold τ.
    #[arg(long, default_value_t = 0.5)]
    pub(crate) tau: f64,
    /// Consecutive frames ≥ τ for a decision (paper: 7).
    #[arg(long, default_value_t = 7)]
    pub(crate) k_run: usize,
    /// Run only the first N variants of each file.
    #[arg(long)]
    pub(crate) variants: Option<u32>,
    /// Seconds to wait for a node's answer to one frame before failing the scenario.
    #[arg(long, default_value_t = 20.0)]
    pub(crate) timeout: f64,
    /// Extra pipeline latency in frames of sim time (emulates the robot's compute).
    #[arg(long, default_value_t = 0)]
    pub(crate) latency_frames: u64,
    /// Nodes NOT started in this process (run them with `hri-bench node NAME --connect ...`).
    #[arg(long, value_delimiter = ',')]
    pub(crate) external: Vec<String>,
    /// Zenoh endpoint to listen on (for external nodes), e.g. tcp/127.0.0.1:7447.
    #[arg(long)]
    pub(crate) listen: Option<String>,
    /// ONNX Runtime intra-op threads per perception network.
    #[arg(long, default_value_t = hri_perception::DEFAULT_THREADS,
        value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub(crate) threads: usize,
    /// Run id (key prefix on the bus; default: from the process id). External nodes need it.
    #[arg(long)]
    pub(crate) run_id: Option<String>,
    /// Detector settings file written by `hri-bench tune` (overrides --tau and --k-run).
    #[arg(long)]
    pub(crate) detector: Option<PathBuf>,
    /// Arm controller: only keep the camera on the person, never greet.
    #[arg(long)]
    pub(crate) no_greet: bool,
    /// Arm controller: nod amplitude of the greeting (joint 5), rad.
    #[arg(long, default_value_t = 0.35)]
    pub(crate) nod: f64,
    /// Arm controller: re-aim when the person is this far off the optical axis, degrees.
    #[arg(long, default_value_t = 6.0)]
    pub(crate) reaim_deg: f64,
    /// Keep each case's perception rows in its score (for `dataset`; not a flag).
    #[arg(skip)]
    pub(crate) keep_rows: bool,
}

impl Default for RunOptions {
    /// The embedded defaults: lockstep, default model, τ = 0.5, k_run = 7, no files.
    fn default() -> Self {
        Self {
            report: None,
            record: None,
            mode: Mode::Lockstep,
            model: None,
            tau: 0.5,
            k_run: 7,
            variants: None,
            timeout: 20.0,
            latency_frames: 0,
            external: Vec::new(),
            listen: None,
            threads: hri_perception::DEFAULT_THREADS,
            run_id: None,
            detector: None,
            no_greet: false,
            nod: 0.35,
            reaim_deg: 6.0,
            keep_rows: false,
        }
    }
}

#[derive(Debug, Args)]
pub struct RunArgs {
    /// A scenario file or a folder of them (searched recursively one level).
    target: PathBuf,
    #[command(flatten)]
    options: RunOptions,
}

#[derive(Debug, Args)]
pub struct RecordArgs {
    /// A scenario file or folder.
    target: PathBuf,
    /// The MCAP file to write.
    #[arg(long, default_value = "trace.mcap")]
    out: PathBuf,
    /// Only the first N variants of each file.
    #[arg(long)]
    variants: Option<u32>,
}

#[derive(Debug, Args)]
pub struct TestArgs {
    #[command(flatten)]
    options: RunOptions,
}

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Folder for the report and the trace.
    #[arg(long, default_value = "demo-report")]
    report: PathBuf,
}

#[derive(Debug, Args)]
pub struct DatasetArgs {
    /// A scenario file or folder.
    #[arg(long)]
    suite: PathBuf,
    /// Output folder (rows.jsonl).
    #[arg(long)]
    out: PathBuf,
    /// Oracle mode: the sim's truth keypoints plus noise instead of rendering and perception
    /// (without it: full runs, perception's features of the tracks matched to each person).
    #[arg(long)]
    oracle: bool,
    /// Keypoint noise, as a fraction of the box height (oracle mode).
    #[arg(long, default_value_t = 0.01)]
    noise: f64,
    /// Only the first N variants of each file.
    #[arg(long)]
    variants: Option<u32>,
    /// Leave out the first N variants of each file (of the first `--variants`), e.g. 1 to keep
    /// the regression suite's own cases (`hri-bench test` runs variant 0) out of training data.
    #[arg(long, default_value_t = 0)]
    skip_variants: u32,
    /// Intent model of the full runs (what the arm reacts to; default: the bench's default).
    #[arg(long)]
    model: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct NodeArgs {
    /// perception, intent or arm.
    name: String,
    /// Zenoh endpoint of the runner, e.g. tcp/127.0.0.1:7447.
    #[arg(long)]
    connect: String,
    /// Run id of the runner (printed by `run --listen`).
    #[arg(long)]
    run_id: String,
    /// Intent model folder (intent node).
    #[arg(long)]
    model: Option<PathBuf>,
    /// τ (intent node).
    #[arg(long, default_value_t = 0.5)]
    tau: f64,
    /// k_run (intent node).
    #[arg(long, default_value_t = 7)]
    k_run: usize,
    /// Detector settings file written by `hri-bench tune` (intent node; overrides τ, k_run).
    #[arg(long)]
    detector: Option<PathBuf>,
}

/// The decision rule: a `tune` detector file when given, else τ and k_run (window 15).
fn detector_config(file: Option<&Path>, tau: f64, k_run: usize) -> anyhow::Result<DetectorConfig> {
    let config = match file {
        Some(path) => crate::tune::read_detector(path)?,
        None => DetectorConfig {
            tau,
            k_run,
            ..DetectorConfig::default()
        },
    };
    config.validate()?;
    Ok(config)
}

/// The repository's scenario folder (next to the binary's sources, or ./scenarios).
fn scenarios_dir() -> PathBuf {
    let local = PathBuf::from("scenarios");
    if local.is_dir() {
        return local;
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios")
}

/// Every case under `target`: a file, a folder of files, or a folder of suite folders.
pub(crate) fn cases(target: &Path, variants: Option<u32>) -> anyhow::Result<Vec<Case>> {
    cases_skipping(target, variants, 0)
}

/// Like [`cases`], without the first `skip` variants of each file.
fn cases_skipping(target: &Path, variants: Option<u32>, skip: u32) -> anyhow::Result<Vec<Case>> {
    let mut files = Vec::new();
    if target.is_dir() {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(target)
            .with_context(|| format!("{}: cannot read", target.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .collect();
        entries.sort();
        for entry in entries {
            if entry.is_dir() {
                files.extend(hri_scenarios::load_suite(&entry)?);
            } else if entry.extension().is_some_and(|x| x == "toml") {
                files.push(hri_scenarios::load(&entry)?);
            }
        }
        if files.is_empty() {
            bail!(
                "{}: no scenario files (*.toml) here or one folder down",
                target.display()
            );
        }
    } else {
        files.push(hri_scenarios::load(target)?);
    }
    let mut out = Vec::new();
    for scenario in &files {
        let mut expanded = scenario.expand();
        if let Some(n) = variants {
            expanded.truncate(n as usize);
        }
        out.extend(expanded.into_iter().skip(skip as usize));
    }
    Ok(out)
}

pub(crate) fn progress_bar(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} {what} [{{bar:30}}] {{pos}}/{{len}} {{msg}} ({{eta}})"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// The default model's folder. Its name carries the recipe version and a digest of the suite
/// files it is trained on, so that editing a scenario retrains it instead of reusing a model
/// of other data.
fn default_model_dir() -> anyhow::Result<PathBuf> {
    let suites = scenarios_dir().join("suites");
    // Every file of every suite folder, in path order.
    let mut files = hri_scenarios::scenario_files(&suites)?;
    let mut folders: Vec<PathBuf> = std::fs::read_dir(&suites)
        .with_context(|| format!("{}: cannot list", suites.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    folders.sort();
    for folder in &folders {
        files.extend(hri_scenarios::scenario_files(folder)?);
    }
    files.sort();
    let mut digest = Digest::new();
    for file in &files {
        let relative = file.strip_prefix(&suites).unwrap_or(file);
        digest.update_bytes(relative.to_string_lossy().as_bytes());
        digest.update_bytes(
            &std::fs::read(file).with_context(|| format!("{}: cannot read", file.display()))?,
        );
    }
    Ok(cache_dir().join("intent-model").join(format!(
        "{DEFAULT_MODEL_RECIPE}-{:08x}",
        digest.value() >> 32
    )))
}

/// The default model's recipe (see [`ensure_default_model`]); bump it when the recipe changes.
const DEFAULT_MODEL_RECIPE: &str = "default-gru-multimodal-v8";

/// The default intent model folder, trained first if needed (see [`ensure_default_model`]).
pub fn default_model() -> anyhow::Result<PathBuf> {
    ensure_default_model()
}

/// Variants per scenario file in the default model's oracle rows.
const DEFAULT_ORACLE_VARIANTS: u32 = 6;
/// Variants per scenario file in its perception rows, after leaving out variant 0 (the
/// regression suite's own case, so that `hri-bench test` stays unseen).
const DEFAULT_PERCEPTION_VARIANTS: u32 = 3;

/// Trains the default model on first use, with the bench's own commands, in three seeded steps:
/// 1. `dataset --oracle` over the shipped suites (first 6 variants of each file), and a
///    pose-only GRU on it: a bootstrap model for the next step's arm;
/// 2. `dataset` with full perception (variants 1 and 2 of each file), the arm reacting to
///    the bootstrap model: MoveNet's and the emotion net's real features on rendered people;
/// 3. a multimodal GRU (the paper's best input) on both sets together. The oracle rows alone
///    do not transfer: the emotion net reads rendered faces otherwise than the oracle's clean
///    vectors, and MoveNet's keypoints on rendered bodies differ from the truth's.
fn ensure_default_model() -> anyhow::Result<PathBuf> {
    let dir = default_model_dir()?;
    if dir.join("intent-model.json").is_file() {
        return Ok(dir);
    }
    eprintln!(
        "training the default intent model (once, about 10 minutes on 2 cores; cached in {})",
        dir.display()
    );
    // Build in a private folder and rename: concurrent first uses (parallel tests) each
    // train the same seeded model, and whichever rename lands first wins.
    let work = dir.with_extension(format!("partial-{}", std::process::id()));
    let data = work.join("rows");
    let train = |data: PathBuf, input, out: PathBuf| {
        super::intent::train_command(&super::intent::TrainArgs {
            data,
            arch: super::intent::Arch::Gru,
            input,
            hidden: None,
            epochs: 12,
            seed: 42,
            out,
            augment: None,
            rvae_model: None,
            rvae_epochs: 0,
            augment_ratio: 1.0,
        })
    };
    let oracle = work.join("oracle");
    dataset(&DatasetArgs {
        suite: scenarios_dir().join("suites"),
        out: oracle.clone(),
        oracle: true,
        noise: 0.01,
        variants: Some(DEFAULT_ORACLE_VARIANTS),
        skip_variants: 0,
        model: None,
    })?;
    let bootstrap = work.join("bootstrap-model");
    train(
        oracle.join("rows.jsonl"),
        super::intent::Input::Pose,
        bootstrap.clone(),
    )?;
    let perception = work.join("perception");
    dataset(&DatasetArgs {
        suite: scenarios_dir().join("suites"),
        out: perception.clone(),
        oracle: false,
        noise: 0.0,
        variants: Some(DEFAULT_PERCEPTION_VARIANTS),
        skip_variants: 1,
        model: Some(bootstrap),
    })?;
    std::fs::create_dir_all(&data).with_context(|| format!("{}: cannot create", data.display()))?;
    for (from, name) in [(&oracle, "oracle.jsonl"), (&perception, "perception.jsonl")] {
        std::fs::rename(from.join("rows.jsonl"), data.join(name))
            .with_context(|| format!("{}: cannot move the rows", data.display()))?;
    }
    train(data, super::intent::Input::Multimodal, work.join("model"))?;
    if std::fs::rename(work.join("model"), &dir).is_err()
        && !dir.join("intent-model.json").is_file()
    {
        bail!(
            "{}: cannot move the trained default model into place",
            dir.display()
        );
    }
    let _ = std::fs::remove_dir_all(&work);
    Ok(dir)
}

/// Runs `cases` and writes the report; returns it.
pub(crate) fn run_cases(
    label: &str,
    cases: &[Case],
    options: &RunOptions,
) -> anyhow::Result<Report> {
    if cases.is_empty() {
        bail!("{label}: no scenario to run");
    }
    for name in &options.external {
        if !NODE_NAMES.contains(&name.as_str()) {
            bail!(
                "--external {name}: expected one of {}",
                NODE_NAMES.join(", ")
            );
        }
    }
    let model = match &options.model {
        Some(path) => path.clone(),
        None => ensure_default_model()?,
    };
    let detector = detector_config(options.detector.as_deref(), options.tau, options.k_run)?;
    let assets = HumanAssets::load(&default_asset_dir())?;
    let bus = match &options.listen {
        Some(endpoint) => BusConfig {
            listen: vec![endpoint.clone()],
            connect: Vec::new(),
        },
        None => BusConfig::default(),
    };
    let session = bus.open()?;
    let run = options.run_id.clone().unwrap_or_else(run_id);
    if options.listen.is_some() {
        eprintln!(
            "run id {run}; external nodes: hri-bench node NAME --connect {} --run-id {run}",
            options.listen.clone().unwrap_or_default()
        );
    }
    let stop = stop_flag();
    let context = NodeContext {
        session: session.clone(),
        run: run.clone(),
        stop: stop.clone(),
    };
    let mut handles = Vec::new();
    if !options.external.iter().any(|n| n == "perception") {
        let config = PerceptionConfig {
            runtime: RuntimeConfig {
                threads: options.threads,
                ..RuntimeConfig::default()
            },
            ..PerceptionConfig::default()
        };
        handles.push(spawn_perception(context.clone(), config));
    }
    if !options.external.iter().any(|n| n == "intent") {
        handles.push(spawn_intent(context.clone(), model.clone(), detector));
    }
    if !options.external.iter().any(|n| n == "arm") {
        if !(0.0..=1.0).contains(&options.nod) || !(0.5..=45.0).contains(&options.reaim_deg) {
            bail!(
                "--nod {} / --reaim-deg {}: expected 0–1 rad and 0.5–45 degrees",
                options.nod,
                options.reaim_deg
            );
        }
        let behaviour = ArmBehaviour {
            greet: !options.no_greet,
            nod: options.nod,
            reaim_deg: options.reaim_deg,
            ..ArmBehaviour::default()
        };
        handles.push(spawn_arm(context.clone(), behaviour));
    }
    let mut runner = Runner::new(
        session.clone(),
        &run,
        options.mode,
        Duration::from_secs_f64(options.timeout),
    )?;
    runner.latency_frames = options.latency_frames;
    let total: u64 = cases
        .iter()
        .map(|c| (c.duration * c.camera.rate).floor() as u64)
        .sum();
    let progress = progress_bar(total, label);
    let mut scores = Vec::new();
    let mut latencies = Vec::new();
    let mut trace = match &options.record {
        Some(path) => Some(Trace::create(path)?),
        None => None,
    };
    let mut result = Ok(());
    for case in cases {
        progress.set_message(case.name.clone());
        // Failed scenarios get a trace of their own when no --record was asked for.
        let mut own = None;
        if trace.is_none()
            && let Some(dir) = &options.report
        {
            let path = dir.join(format!("trace-{}.mcap", case.name.replace(['#', '/'], "-")));
            own = Some((Trace::create(&path)?, path));
        }
        let tracer = trace.as_mut().or(own.as_mut().map(|(t, _)| t));
        match runner.run_case(case, &assets, tracer, &progress) {
            Ok(outcome) => {
                if let Some((mut t, path)) = own {
                    t.finish()?;
                    if outcome.score.passed {
                        let _ = std::fs::remove_file(&path);
                    } else {
                        let failed = path.with_file_name(format!(
                            "failed-{}",
                            path.file_name()
                                .map(|n| n.to_string_lossy().into_owned())
                                .unwrap_or_default()
                        ));
                        let _ = std::fs::rename(&path, failed);
                    }
                }
                latencies.extend(outcome.latencies_ms);
                let mut score = outcome.score;
                if !options.keep_rows {
                    // Only `dataset` reads them; a long suite should not hold every frame.
                    score.rows = Vec::new();
                }
                scores.push(score);
                crate::process::release_free_memory();
            }
            Err(e) => {
                result = Err(e.context(format!("scenario {}", case.name)));
                break;
            }
        }
        if crate::runner::INTERRUPTED.load(std::sync::atomic::Ordering::Relaxed) {
            break;
        }
    }
    progress.finish_and_clear();
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let _ = runner.stop_nodes();
    for handle in handles {
        let _ = handle.join();
    }
    if let Some(t) = trace.as_mut() {
        t.finish()?;
    }
    let mode = match options.mode {
        Mode::Lockstep => "lockstep",
        Mode::Realtime => "realtime",
    };
    let report = Report::new(label, mode, detector.tau, detector.k_run, scores);
    if let Some(dir) = &options.report {
        report.write(dir)?;
    }
    print!("{}", report.markdown());
    if options.mode == Mode::Realtime && !latencies.is_empty() {
        latencies.sort_by(f64::total_cmp);
        println!(
            "\nend-to-end latency (image → intent state): median {:.1} ms, p99 {:.1} ms over {} frames",
            latencies[latencies.len() / 2],
            latencies[(latencies.len() * 99 / 100).min(latencies.len() - 1)],
            latencies.len()
        );
    }
    result?;
    Ok(report)
}

/// Runs one case with the default pipeline and no output files; returns (sim s, passed).
/// Runs one case quietly for the benchmark: (sim seconds, frame-loop wall seconds, wall
/// seconds with set-up, passed).
pub fn run_quiet(case: &Case, latency_frames: u64) -> anyhow::Result<(f64, f64, f64, bool)> {
    let options = RunOptions {
        variants: Some(1),
        timeout: 30.0,
        latency_frames,
        ..RunOptions::default()
    };
    let report = run_cases("bench", std::slice::from_ref(case), &options)?;
    let sum = |field: fn(&crate::score::ScenarioScore) -> f64| -> f64 {
        report.scenarios.iter().map(field).sum()
    };
    Ok((
        sum(|s| s.duration_s),
        sum(|s| s.loop_wall_s),
        sum(|s| s.wall_s),
        report.summary.passed == report.summary.scenarios,
    ))
}

fn finish(report: &Report) -> anyhow::Result<()> {
    if report.summary.passed < report.summary.scenarios {
        bail!(
            "{} of {} scenarios failed",
            report.summary.scenarios - report.summary.passed,
            report.summary.scenarios
        );
    }
    Ok(())
}

pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    let cases = cases(&args.target, args.options.variants)?;
    let report = run_cases(&args.target.display().to_string(), &cases, &args.options)?;
    finish(&report)
}

pub fn record(args: &RecordArgs) -> anyhow::Result<()> {
    let cases = cases(&args.target, args.variants)?;
    let options = RunOptions {
        record: Some(args.out.clone()),
        variants: args.variants,
        timeout: 20.0,
        ..RunOptions::default()
    };
    run_cases(&args.target.display().to_string(), &cases, &options)?;
    println!("trace: {}", args.out.display());
    Ok(())
}

pub fn test(args: &TestArgs) -> anyhow::Result<()> {
    // The shipped regression suite: the first variant of every scenario file.
    let mut options = args.options.clone();
    options.variants = Some(options.variants.unwrap_or(1));
    let cases = cases(&scenarios_dir().join("suites"), options.variants)?;
    let report = run_cases("regression", &cases, &options)?;
    finish(&report)
}

pub fn demo(args: &DemoArgs) -> anyhow::Result<()> {
    let file = scenarios_dir()
        .join("suites")
        .join("library")
        .join("direct-approach.toml");
    let cases = cases(&file, Some(1))?;
    let trace = args.report.join("demo.mcap");
    let options = RunOptions {
        report: Some(args.report.clone()),
        record: Some(trace.clone()),
        variants: Some(1),
        timeout: 30.0,
        ..RunOptions::default()
    };
    let report = run_cases("demo (library direct approach)", &cases, &options)?;
    println!(
        "\nreport: {} (report.json, report.md, junit.xml); trace: {} (open it in Foxglove Studio)",
        args.report.display(),
        trace.display()
    );
    finish(&report)
}

/// Oracle features of one truth person: keypoints with Gaussian pixel noise (σ = `noise` × box
/// height); confidence where visible falls with the person's size in pixels the way MoveNet's
/// did on rendered people (about 0.45 at 100 px tall, 0.8 from 300 px; ± 0.1), 0.05 elsewhere; emotion from the scripted
/// expression when the face is visible (blended with neutral by intensity, plus noise),
/// otherwise the no-face vector.
pub(crate) fn oracle_features(
    truth: &hri_sim::PersonTruth,
    noise: f64,
    rng: &mut ChaCha8Rng,
) -> Option<[f32; FEATURE_DIM]> {
    let bbox = truth.bbox?;
    let sigma = noise * bbox[3];
    let gauss = |rng: &mut ChaCha8Rng| {
        let u1: f64 = rng.random_range(f64::EPSILON..1.0);
        let u2: f64 = rng.random();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    };
    let mut keypoints = [[0.0f32; 3]; 17];
    for (k, point) in truth.keypoints.iter().enumerate().take(17) {
        let visible = point[2] >= 2.0;
        let base = (0.28 + 0.0017 * bbox[3]).clamp(0.3, 0.8);
        let confidence = if visible {
            (base + 0.1 * gauss(rng)).clamp(0.1, 1.0)
        } else {
            0.05
        };
        keypoints[k] = [
            (point[0] + sigma * gauss(rng)) as f32,
            (point[1] + sigma * gauss(rng)) as f32,
            confidence as f32,
        ];
    }
    let mut features = [0.0f32; FEATURE_DIM];
    features[..POSE_DIM].copy_from_slice(&pose_features(&keypoints, bbox.map(|v| v as f32)));
    let emotion: [f32; EMOTION_DIM] = if truth.face_box.is_some() {
        let mut e = [0.02f32; EMOTION_DIM];
        e[6] = 0.7;
        if let Some((name, intensity)) = &truth.expression
            && let Some(i) = hri_intent::features::EMOTIONS
                .iter()
                .position(|n| n == name)
        {
            let w = (*intensity as f32).clamp(0.0, 1.0) * 0.8;
            e[i] += w;
            e[6] -= w.min(0.6);
        }
        for v in &mut e {
            *v = (*v + 0.05 * gauss(rng) as f32).max(0.001);
        }
        let sum: f32 = e.iter().sum();
        e.map(|v| v / sum)
    } else {
        NO_FACE_EMOTION
    };
    features[POSE_DIM..].copy_from_slice(&emotion);
    Some(features)
}

pub fn dataset(args: &DatasetArgs) -> anyhow::Result<()> {
    if !args.oracle {
        return perception_dataset(args);
    }
    if !(0.0..=0.5).contains(&args.noise) {
        bail!(
            "--noise {}: expected 0–0.5 (fraction of the box height)",
            args.noise
        );
    }
    let cases = cases_skipping(&args.suite, args.variants, args.skip_variants)?;
    if cases.is_empty() {
        bail!(
            "{}: no case left after skipping {} variant(s) of each file",
            args.suite.display(),
            args.skip_variants
        );
    }
    let assets = HumanAssets::load(&default_asset_dir())?;
    let total: u64 = cases
        .iter()
        .map(|c| (c.duration * c.camera.rate).floor() as u64)
        .sum();
    let progress = progress_bar(total, "oracle dataset");
    let mut rows = Vec::new();
    for case in &cases {
        progress.set_message(case.name.clone());
        let mut world = World::new(case, &assets, false)?;
        let mut rng = ChaCha8Rng::seed_from_u64(case.seed ^ 0x0a11_ce5e);
        let environment = case
            .source
            .parent()
            .and_then(|p| p.file_name())
            .map_or_else(
                || "unknown".to_owned(),
                |n| n.to_string_lossy().into_owned(),
            );
        for _ in 0..world.frame_count() {
            let observation = world.observe()?;
            for person in &observation.truth {
                if let Some(features) = oracle_features(&person.truth, args.noise, &mut rng) {
                    rows.push(FrameRow {
                        sequence: case.name.clone(),
                        environment: environment.clone(),
                        track: person.id,
                        frame: observation.frame as u32,
                        time: observation.time,
                        features,
                        label: person.label,
                    });
                }
            }
            world.advance_frame();
            progress.inc(1);
        }
    }
    progress.finish_and_clear();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create", args.out.display()))?;
    let path = args.out.join("rows.jsonl");
    hri_intent::data::write_jsonl(&path, &rows)?;
    let positives = rows.iter().filter(|r| r.label == 1).count();
    println!(
        "{} rows from {} cases ({} positive) → {}",
        rows.len(),
        cases.len(),
        positives,
        path.display()
    );
    Ok(())
}

/// Rows from real perception runs: every frame's tracks matched to a scripted person, with
/// that person's label (the matching is the scorer's IoU vote).
fn perception_dataset(args: &DatasetArgs) -> anyhow::Result<()> {
    let cases = cases_skipping(&args.suite, args.variants, args.skip_variants)?;
    let options = RunOptions {
        model: args.model.clone(),
        keep_rows: true,
        ..RunOptions::default()
    };
    let report = run_cases("dataset", &cases, &options)?;
    let mut rows = Vec::new();
    for (scenario, case) in report.scenarios.iter().zip(&cases) {
        let environment = case
            .source
            .parent()
            .and_then(|p| p.file_name())
            .map_or_else(
                || "unknown".to_owned(),
                |n| n.to_string_lossy().into_owned(),
            );
        for (person, frame, time, features, label) in &scenario.rows {
            rows.push(FrameRow {
                sequence: scenario.name.clone(),
                environment: environment.clone(),
                track: *person,
                frame: *frame as u32,
                time: *time,
                features: *features,
                label: *label,
            });
        }
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create", args.out.display()))?;
    let path = args.out.join("rows.jsonl");
    hri_intent::data::write_jsonl(&path, &rows)?;
    println!(
        "{} rows from {} cases ({} positive, real perception) → {}",
        rows.len(),
        cases.len(),
        rows.iter().filter(|r| r.label == 1).count(),
        path.display()
    );
    Ok(())
}

pub fn node(args: &NodeArgs) -> anyhow::Result<()> {
    let bus = BusConfig {
        listen: Vec::new(),
        connect: vec![args.connect.clone()],
    };
    let session = bus.open()?;
    let context = NodeContext {
        session,
        run: args.run_id.clone(),
        stop: stop_flag(),
    };
    let handle = match args.name.as_str() {
        "perception" => spawn_perception(context, PerceptionConfig::default()),
        "intent" => {
            let model = match &args.model {
                Some(m) => m.clone(),
                None => ensure_default_model()?,
            };
            let detector = detector_config(args.detector.as_deref(), args.tau, args.k_run)?;
            spawn_intent(context, model, detector)
        }
        "arm" => spawn_arm(context, ArmBehaviour::default()),
        other => bail!("node {other:?}: expected one of {}", NODE_NAMES.join(", ")),
    };
    eprintln!(
        "node {} connected to {} (run {})",
        args.name, args.connect, args.run_id
    );
    handle
        .join()
        .map_err(|_| anyhow::anyhow!("node {} panicked", args.name))?
}
