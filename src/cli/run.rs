//! `run`, `test`, `demo` and `record`: scenarios through the nodes over Zenoh.

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::bail;
use clap::Args;
use hri_bench::models::default_model;
use hri_bench::progress;
use hri_bench::reporting::report::Report;
use hri_bench::running::cases::Shard;
use hri_bench::running::cases::{CaseFilter, select_cases, split_target};
use hri_bench::running::nodes::ArmConfig;
use hri_bench::running::quantized::PerceptionSettings;
use hri_bench::running::runner::{Mode, run_id};
use hri_bench::running::suite::{SuiteOptions, SuiteRun, load_cases, run_suite, total_frames};
use hri_bench::wire::trace::TraceClock;
use hri_perception::Precision;
use hri_scenarios::Case;

/// Lockstep or real time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ModeArg {
    /// Deterministic: the sim waits for each frame's answers.
    Lockstep,
    /// Paced by the wall clock; the pipeline runs asynchronously.
    Realtime,
}

/// How perception runs: shared by `run`, `test`, `replay` and `node perception`.
#[derive(Debug, Args, Clone)]
pub struct PerceptionArgs {
    /// ONNX Runtime intra-op threads per perception network.
    #[arg(long, default_value_t = hri_perception::DEFAULT_THREADS,
        value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    threads: usize,
    /// Precision of the pose and face networks: fp32, int8-static or int8-dynamic (int8 files
    /// are quantised into the cache on first use; `bench perception` compares them).
    #[arg(long, default_value = "fp32", value_parser = parse_precision)]
    precision: Precision,
    /// Search a track's face (and read its emotion) every N frames; in between it keeps its
    /// last ones (1: every frame).
    #[arg(long, default_value_t = PerceptionSettings::default().face_refresh)]
    face_refresh: u32,
    /// Follow each person with MoveNet Lightning on a crop around its last box, and run the
    /// multi-person network only every N frames, when someone is lost, when two people
    /// overlap, or while nobody is followed; `off`: the multi-person network on every frame.
    #[arg(long, value_name = "N|off",
        default_value_t = FollowArg(PerceptionSettings::default().follow),
        value_parser = parse_follow)]
    follow: FollowArg,
    /// Which BlazeFace searches the head regions: front (128 × 128) or back (256 × 256, six
    /// times the work; finds smaller faces).
    #[arg(long, default_value_t = PerceptionSettings::default().face_model,
        value_parser = parse_setting::<hri_perception::FaceModel>)]
    face_model: hri_perception::FaceModel,
}

impl PerceptionArgs {
    /// The settings, with the int8 networks quantised now (under a progress bar) if they are
    /// asked for and not cached yet, rather than silently inside a run.
    pub fn settings(&self) -> anyhow::Result<PerceptionSettings> {
        let settings = PerceptionSettings {
            precision: self.precision,
            threads: self.threads,
            face_refresh: self.face_refresh,
            follow: self.follow.0,
            face_model: self.face_model,
        };
        settings.validate()?;
        hri_bench::running::quantized::config_with_progress(self.precision)?;
        Ok(settings)
    }
}

/// Options shared by `run`, `test` and `demo`.
#[derive(Debug, Args, Clone)]
pub struct RunOptions {
    /// Folder for report.json, report.md, report.html, junit.xml and each failed case's trace
    /// (`failed-trace-<name>.mcap`).
    #[arg(long)]
    report: Option<PathBuf>,
    /// MCAP trace of every topic, cases end to end (default: each failed case gets
    /// `<report>/failed-trace-<name>.mcap`).
    #[arg(long)]
    record: Option<PathBuf>,
    /// What a trace's times count from: the run's start (a real epoch) or zero.
    #[arg(long, value_enum, default_value = "run-start")]
    trace_clock: TraceClock,
    /// Traces also hold the camera, joints, perception and decisions as ROS 2 messages
    /// (`ros2msg` schemas, CDR, on the /hri_bench/... topics of --ros2) for ROS tools and
    /// Foxglove's ROS panels.
    #[arg(long)]
    trace_ros2: bool,
    /// Stream the run live to Foxglove (a WebSocket server on HOST:PORT, default
    /// 127.0.0.1:8765): the trace's channels as they are recorded.
    #[arg(long, value_name = "HOST:PORT", num_args = 0..=1,
          default_missing_value = hri_bench::wire::live::DEFAULT_LIVE_ADDRESS)]
    live: Option<String>,
    /// Lockstep (deterministic) or real time.
    #[arg(long, value_enum, default_value = "lockstep")]
    mode: ModeArg,
    /// Intent model: a folder from `intent train`, or an ONNX file (`*.onnx`, input
    /// [batch, 15, 58] raw features; default: the bench's pinned default model).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Run only the first N variants of each file (default: every variant for `run` and
    /// `demo`, the first 3 for `test`).
    #[arg(long)]
    variants: Option<u32>,
    /// Seconds to wait for a node's answer to one frame before failing the scenario.
    #[arg(long, default_value_t = 20.0)]
    timeout: f64,
    /// Extra pipeline latency in frames of sim time (emulates the robot's compute).
    #[arg(long, default_value_t = 0)]
    latency_frames: u64,
    /// Nodes NOT started in this process (run them with `hri-bench node NAME --connect ...`).
    #[arg(long, value_delimiter = ',')]
    external: Vec<String>,
    /// Zenoh endpoint to listen on (for external nodes), e.g. tcp/127.0.0.1:7447.
    #[arg(long)]
    listen: Option<String>,
    /// A Zenoh JSON5 configuration laid over the bench's loopback defaults: TLS certificates,
    /// a router to connect to (docs/deploy.md, "Nodes on other hosts").
    #[arg(long)]
    bus_config: Option<PathBuf>,
    #[command(flatten)]
    perception: PerceptionArgs,
    #[command(flatten)]
    rule: super::DetectorArgs,
    /// Run id (key prefix on the bus; default: from the process id). External nodes need it.
    #[arg(long)]
    run_id: Option<String>,
    /// Arm controller: only keep the camera on the person, never greet (the arm's response
    /// is then not part of the criteria; what `tune` records with).
    #[arg(long)]
    no_greet: bool,
    /// Arm controller: nod amplitude of the greeting (joint 5), rad.
    #[arg(long, default_value_t = 0.35)]
    nod: f64,
    /// Arm controller: re-aim when the person is this far off the optical axis, degrees.
    #[arg(long, default_value_t = 6.0)]
    reaim_deg: f64,
    /// Cases run at once, each on its own runner and nodes (lockstep only; the scores do not
    /// change, the wall-clock fields do).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Camera faults in every case, seeded by its seed, e.g.
    /// `drop=0.05,burst=3,freeze=0.02,black=0.01,flicker=0.3` (shares of frames; burst: mean
    /// length of a run of dropped frames; flicker: brightness gain amplitude). Each case's
    /// report lists the frames hit.
    #[arg(long, value_name = "SPEC")]
    faults: Option<String>,
    /// A ROS 2 node on rmw_zenoh decides instead of the intent node: the bench publishes its
    /// camera, joints and perception as ROS 2 topics and reads /hri_bench/intent/decisions
    /// (docs/ros2.md).
    #[arg(long)]
    ros2: bool,
    /// The ROS 2 domain (default: ROS_DOMAIN_ID, else 0).
    #[arg(long, requires = "ros2")]
    ros2_domain: Option<u32>,
    /// The Zenoh router of the ROS 2 nodes (rmw_zenohd's endpoint).
    #[arg(long, requires = "ros2", default_value = hri_bench::running::nodes::DEFAULT_ROUTER)]
    ros2_router: String,
}

#[derive(Debug, Args)]
pub struct RunArgs {
    /// A scenario file or a folder of them (searched recursively one level); `TARGET::NAME#K`
    /// runs the one case NAME#K of it.
    target: PathBuf,
    #[command(flatten)]
    select: SelectArgs,
    #[command(flatten)]
    options: RunOptions,
}

/// Which cases to run, as a test runner selects tests, and whether only to list them.
#[derive(Debug, Args, Clone)]
pub struct SelectArgs {
    /// Run only this case (SCRIPT#VARIANT, e.g. library-direct-approach#17, from any of the
    /// file's variants); may be given more than once.
    #[arg(long = "case", value_name = "NAME#K")]
    cases: Vec<String>,
    /// Run only the cases whose name contains PATTERN (e.g. `-k negatives-`, `-k '#0'`).
    #[arg(short = 'k', value_name = "PATTERN")]
    pattern: Option<String>,
    /// Print the selected cases' names, one a line, and exit without running them.
    #[arg(long)]
    list: bool,
    /// Run only part K of N of the selection (cases K, K + N, K + 2N, … counting from 1), for
    /// spreading a suite over machines; `hri-bench merge` joins the parts' reports.
    #[arg(long, value_name = "K/N", value_parser = parse_shard)]
    shard: Option<Shard>,
}

/// Parses `--shard K/N`.
pub fn parse_shard(text: &str) -> Result<Shard, String> {
    Shard::parse(text).map_err(|e| e.to_string())
}

impl SelectArgs {
    /// The selected cases of `target` (`TARGET::NAME#K` names one), the first `variants` of
    /// each file unless cases are named.
    fn cases(&self, target: &Path, variants: Option<u32>) -> anyhow::Result<(PathBuf, Vec<Case>)> {
        let (target, named) = split_target(target);
        let filter = CaseFilter {
            names: self.cases.iter().cloned().chain(named).collect(),
            pattern: self.pattern.clone(),
        };
        let variants = if filter.by_name() { None } else { variants };
        let cases = load_cases(&target, variants, 0)?;
        let selected = select_cases(cases, &filter, &target)?;
        let mine = match self.shard {
            Some(shard) => shard.select(selected)?,
            None => selected,
        };
        Ok((target.clone(), mine))
    }

    /// With `--list`: prints the names and says so.
    fn listed(&self, cases: &[Case]) -> bool {
        if self.list {
            for case in cases {
                println!("{}", case.name);
            }
        }
        self.list
    }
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
    /// What the trace's times count from: the run's start (a real epoch) or zero.
    #[arg(long, value_enum, default_value = "run-start")]
    trace_clock: TraceClock,
}

#[derive(Debug, Args)]
pub struct TestArgs {
    /// The suites to test (default: the shipped regression suites, scenarios/suites);
    /// `PATH::NAME#K` tests one case.
    target: Option<PathBuf>,
    #[command(flatten)]
    select: SelectArgs,
    #[command(flatten)]
    options: RunOptions,
}

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Folder for the report and the trace.
    #[arg(long, default_value = "demo-report")]
    report: PathBuf,
    /// Intent model to demo: a folder from `intent train`, or an ONNX file (`*.onnx`, input
    /// [batch, 15, 58] raw features; default: the bench's pinned default model).
    #[arg(long)]
    model: Option<PathBuf>,
}

/// Parses a perception setting (precision, face model) for clap, with the library's message.
fn parse_setting<T>(s: &str) -> Result<T, String>
where
    T: std::str::FromStr<Err = hri_perception::PerceptionError>,
{
    s.parse()
        .map_err(|e: hri_perception::PerceptionError| e.to_string())
}

/// Parses `--precision`.
pub fn parse_precision(s: &str) -> Result<Precision, String> {
    parse_setting(s)
}

/// `--follow`: the frames between multi-person detections, or `None` for `off`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct FollowArg(Option<u32>);

impl std::fmt::Display for FollowArg {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            Some(frames) => write!(f, "{frames}"),
            None => f.write_str("off"),
        }
    }
}

/// Parses `--follow`: `off` or a number of frames (0 is refused later, by
/// [`PerceptionSettings::validate`], with the other settings' zeroes).
fn parse_follow(s: &str) -> Result<FollowArg, String> {
    if s == "off" {
        return Ok(FollowArg(None));
    }
    s.parse()
        .map(|frames| FollowArg(Some(frames)))
        .map_err(|_| format!("{s:?}: expected off or a number of frames"))
}

impl RunOptions {
    fn suite_options(&self) -> anyhow::Result<SuiteOptions> {
        let mut options = SuiteOptions::new(default_model::resolve(self.model.as_deref())?);
        options.detector = self.rule.config()?;
        options.report.clone_from(&self.report);
        options.record.clone_from(&self.record);
        options.trace_clock = self.trace_clock;
        options.trace_ros2 = self.trace_ros2;
        if let Some(address) = &self.live {
            let live = hri_bench::wire::live::LiveView::start(address)?;
            let host = address.rsplit_once(':').map_or("127.0.0.1", |(h, _)| h);
            eprintln!(
                "live view: ws://{host}:{} (Foxglove: Open connection → Foxglove WebSocket; layout foxglove/hri-bench.json)",
                live.port()
            );
            options.live = Some(std::sync::Arc::new(live));
        }
        options.mode = match self.mode {
            ModeArg::Lockstep => Mode::Lockstep,
            ModeArg::Realtime => Mode::Realtime,
        };
        if !(self.timeout.is_finite() && self.timeout > 0.0) {
            bail!(
                "--timeout {}: expected a positive number of seconds",
                self.timeout
            );
        }
        options.timeout = Duration::from_secs_f64(self.timeout);
        options.latency_frames = self.latency_frames;
        options.external.clone_from(&self.external);
        options.listen.clone_from(&self.listen);
        options.bus_config.clone_from(&self.bus_config);
        options.perception = self.perception.settings()?;
        options.run_id.clone_from(&self.run_id);
        options.jobs = self.jobs;
        options.case_lines = true;
        if let Some(spec) = &self.faults {
            options.faults = hri_bench::running::faults::FaultSpec::parse(spec)?;
        }
        if self.ros2 {
            options.ros2 = Some(hri_bench::running::nodes::Ros2Options {
                domain: hri_bench::wire::ros2::domain_from(self.ros2_domain)?,
                router: self.ros2_router.clone(),
            });
        }
        options.arm = ArmConfig {
            greet: !self.no_greet,
            nod: self.nod,
            reaim_deg: self.reaim_deg,
            ..ArmConfig::default()
        };
        if let Some(endpoint) = &options.listen {
            let run = options.run_id.get_or_insert_with(run_id);
            eprintln!(
                "run id {run}; external nodes: hri-bench node NAME --connect {endpoint} --run-id {run}"
            );
        }
        Ok(options)
    }
}

/// Runs `cases` with a progress bar and prints the report.
fn run_and_print(
    label: &str,
    cases: &[hri_scenarios::Case],
    options: &SuiteOptions,
) -> anyhow::Result<Report> {
    let bar = progress::bar(total_frames(cases), label);
    let outcome = run_suite(label, cases, options, &bar);
    bar.finish_and_clear();
    let SuiteRun {
        report,
        mut latencies_ms,
        ..
    } = outcome?;
    // With a report folder the tables are in its files; the log gets pytest's short summary.
    match &options.report {
        Some(dir) => {
            print!("{}", report.short_summary());
            println!(
                "report: {} (report.md, report.html, junit.xml)",
                dir.display()
            );
        }
        None => print!("{}", report.markdown()),
    }
    if options.mode == Mode::Realtime && !latencies_ms.is_empty() {
        latencies_ms.sort_by(f64::total_cmp);
        println!(
            "\nend-to-end latency (image → intent state): median {:.1} ms, p99 {:.1} ms over {} frames",
            latencies_ms[latencies_ms.len() / 2],
            latencies_ms[(latencies_ms.len() * 99 / 100).min(latencies_ms.len() - 1)],
            latencies_ms.len()
        );
    }
    Ok(report)
}

/// A non-zero exit when a script's verdict failed (all its cases must pass, or the share its
/// file states as `min_pass_rate`).
fn finish(report: &Report) -> anyhow::Result<()> {
    if !report.passed() {
        let failed: Vec<&str> = report
            .scripts
            .iter()
            .filter(|s| !s.verdict_passed)
            .map(|s| s.script.as_str())
            .collect();
        bail!(
            "{} of {} scripts failed ({} of {} cases): {}",
            failed.len(),
            report.scripts.len(),
            report.summary.scenarios - report.summary.passed,
            report.summary.scenarios,
            failed.join(", ")
        );
    }
    Ok(())
}

pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    let (target, cases) = args.select.cases(&args.target, args.options.variants)?;
    if args.select.listed(&cases) {
        return Ok(());
    }
    let mut options = args.options.suite_options()?;
    options.shard = args.select.shard;
    refuse_unbound(&cases, &options)?;
    let report = run_and_print(&target.display().to_string(), &cases, &options)?;
    finish(&report)
}

/// Refuses, before any node starts, cases that cannot judge a detector under the run's
/// decision rule (`hri_bench::running::binding`).
fn refuse_unbound(cases: &[hri_scenarios::Case], options: &SuiteOptions) -> anyhow::Result<()> {
    let assets = hri_sim::human::HumanAssets::load(&hri_bench::paths::asset_dir())?;
    Ok(hri_bench::running::binding::refuse_unbound(
        cases,
        &assets,
        options.detector,
    )?)
}

pub fn record(args: &RecordArgs) -> anyhow::Result<()> {
    let cases = load_cases(&args.target, args.variants, 0)?;
    let mut options = SuiteOptions::new(default_model::resolve(None)?);
    options.record = Some(args.out.clone());
    options.trace_clock = args.trace_clock;
    run_and_print(&args.target.display().to_string(), &cases, &options)?;
    println!("trace: {}", args.out.display());
    Ok(())
}

/// Variants of each script `test` runs by default: 19 scripts × 3 variants ≈ 9.5 sim-minutes,
/// which the serial lockstep loop ran in 1012 s (about 17 minutes) on the 2-core reference
/// machine while other work shared it (`hri-bench test`, debug build) — three draws per
/// script, so that one unlucky variant does not flip a verdict unnoticed, within a gate a team
/// can run on every change; `--variants` trades time for tighter intervals.
pub const TEST_VARIANTS: u32 = 3;

pub fn test(args: &TestArgs) -> anyhow::Result<()> {
    // The shipped regression suites: the first TEST_VARIANTS variants of every script.
    let variants = Some(args.options.variants.unwrap_or(TEST_VARIANTS));
    let target = args
        .target
        .clone()
        .unwrap_or_else(hri_bench::paths::suites_dir);
    let (_, cases) = args.select.cases(&target, variants)?;
    if args.select.listed(&cases) {
        return Ok(());
    }
    let mut options = args.options.suite_options()?;
    options.shard = args.select.shard;
    refuse_unbound(&cases, &options)?;
    let report = run_and_print("regression", &cases, &options)?;
    finish(&report)
}

/// `merge DIR... --out DIR`: the shards' reports as one, its files written, the verdict as the
/// exit status (as `run`'s).
pub fn merge(args: &MergeArgs) -> anyhow::Result<()> {
    let mut shards = Vec::with_capacity(args.reports.len());
    for path in &args.reports {
        shards.push((
            path.clone(),
            hri_bench::reporting::compare::read_report(path)?,
        ));
    }
    let (report, traces) = hri_bench::tools::merge::merge_reports(shards)?;
    hri_bench::error::create_dir(&args.out)?;
    for (from, name) in &traces {
        let to = args.out.join(name);
        std::fs::copy(from, &to)
            .map_err(|e| hri_bench::error::Error::io(&to, "cannot copy a case's trace to", e))?;
    }
    hri_bench::reporting::output::write_report(&report, &args.out)?;
    print!("{}", report.short_summary());
    println!(
        "report: {} (report.md, report.html, junit.xml), merged from {} shards",
        args.out.display(),
        args.reports.len()
    );
    finish(&report)
}

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shards' report folders (or report.json files), each of one `--shard K/N` run.
    #[arg(required = true)]
    reports: Vec<PathBuf>,
    /// Folder for the merged report.json, report.md, report.html and junit.xml.
    #[arg(long)]
    out: PathBuf,
}

pub fn demo(args: &DemoArgs) -> anyhow::Result<()> {
    let file = hri_bench::paths::suites_dir().join("library/direct-approach.toml");
    let cases = load_cases(&file, Some(1), 0)?;
    let trace = args.report.join("demo.mcap");
    let mut options = SuiteOptions::new(default_model::resolve(args.model.as_deref())?);
    options.report = Some(args.report.clone());
    options.record = Some(trace.clone());
    options.timeout = Duration::from_secs(30);
    refuse_unbound(&cases, &options)?;
    let mut report = run_and_print("demo (library direct approach)", &cases, &options)?;
    // The picture of what happened, from the trace alone, shown in report.html too.
    let sheet = "contact-sheet.png";
    if let (Some(recorded), Some(scored)) = (
        hri_bench::wire::trace::read_trace(&trace)?.first(),
        report.scenarios.first_mut(),
    ) {
        hri_bench::reporting::contact_sheet::write(recorded, &args.report.join(sheet))?;
        scored.contact_sheet = Some(sheet.to_owned());
        hri_bench::reporting::output::write_report(&report, &args.report)?;
    }
    println!(
        "\nreport: {} (report.json, report.md, junit.xml, report.html, {sheet}); trace: {} (open it in Foxglove Studio)",
        args.report.display(),
        trace.display()
    );
    // The demo shows the bench working; its verdict is the detector's, printed and in
    // report.json, and `run` is the command whose exit status is that verdict.
    let (which, model_flag) = match &args.model {
        Some(model) => (
            format!("the intent model {}", model.display()),
            format!(" --model {}", model.display()),
        ),
        None => ("the default intent model".to_owned(), String::new()),
    };
    if report.passed() {
        println!("verdict: {which} passed this case");
    } else {
        println!(
            "verdict: {which} FAILED this case (why: above). The demo ran end to end, so it \
             exits 0; `hri-bench run {} --variants 1{model_flag}` exits 1 on a failed verdict",
            file.display()
        );
    }
    Ok(())
}
