//! Subcommands. Each module holds one family, parses its arguments into the library's options,
//! shows progress, prints, and returns `anyhow::Result`; no module here imports another.

mod bench;
mod check;
mod compare;
mod dataset;
mod generate;
mod intent;
mod node;
mod perceive;
mod render;
mod replay;
mod robot;
mod router;
mod run;
mod search;
mod trace;
mod tune;

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

/// Test bench for human–robot interaction intent detection: a simulated MyCobot 320 arm with
/// a camera, scripted people, real perception and intent networks, onset scoring.
#[derive(Debug, Parser)]
#[command(name = "hri-bench", version, about, long_about = None)]
pub struct Cli {
    /// More log output on stderr (-v info, -vv debug).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The simulated arm: inspect a URDF, run the scripted demo.
    #[command(subcommand)]
    Robot(robot::RobotCommand),
    /// Intent models on feature rows: train, evaluate.
    #[command(subcommand)]
    Intent(intent::IntentCommand),
    /// Render one frame from the arm's camera with N people in front of it, plus its truth.
    Render(render::RenderArgs),
    /// People, keypoints, faces and emotions in one image (ONNX Runtime).
    Perceive(perceive::PerceiveArgs),
    /// Run a scenario file or suite through the nodes over Zenoh; score, report, trace.
    Run(run::RunArgs),
    /// The shipped regression suites (3 variants of every script) as a CI gate.
    Test(run::TestArgs),
    /// The README's main job: a library scenario end to end; report and trace. Exits 0 once
    /// it has run, whatever the detector's verdict, which it prints (`run` exits 1 on a failed
    /// one).
    Demo(run::DemoArgs),
    /// Whether a suite's scripts can judge a detector: load and bind every case, and score the
    /// constant detectors (always-on, never-on) on oracle traces; warns when one passes.
    Check(check::CheckArgs),
    /// Run scenarios and write every topic to an MCAP trace (no pass/fail exit).
    Record(run::RecordArgs),
    /// Compare two reports of the same suite case by case; non-zero exit on a significant
    /// regression.
    Compare(compare::CompareArgs),
    /// Join the reports of a suite's shards (`run --shard K/N`, `test --shard K/N`) into one,
    /// every figure recomputed from the cases; non-zero exit when a script failed.
    Merge(run::MergeArgs),
    /// Rerun perception and intent on a trace's frames and score again (a new model, an old trace).
    Replay(replay::ReplayArgs),
    /// Sweep τ × k_run over a suite's recorded probabilities: trade-offs, Pareto front, plots,
    /// and a recommended detector config.
    Tune(tune::TuneArgs),
    /// Sample whole cases from the behaviour grammar (intending and not, 1–4 people, cues
    /// drawn alike for both), each a concrete scenario file `run` accepts.
    Generate(generate::GenerateArgs),
    /// Search a scenario's distributions for a detector's failures (uniform, Halton or the
    /// cross-entropy method; oracle streams first, failures confirmed with full perception),
    /// each kept as a concrete scenario file with its MCAP trace.
    Search(search::SearchArgs),
    /// Suites of scenario files: add a counterexample as a regression script.
    #[command(subcommand)]
    Suite(search::SuiteCommand),
    /// Export per-frame features and labels of a suite (oracle mode: truth + noise).
    Dataset(dataset::DatasetArgs),
    /// Run one node (perception, intent, arm) as its own process on a runner's bus.
    Node(node::NodeArgs),
    /// A Zenoh router for nodes on other hosts: TLS with mutual authentication, each peer's
    /// certificate limited to its run's keys.
    Router(router::RouterArgs),
    /// The bus's topics and message types (for writing your own node): keys, the camera
    /// frame's binary header, who publishes and subscribes what; `--schema DIR` writes the JSON
    /// Schema of every message.
    Topics {
        /// Folder to write one `<hri.Type>.schema.json` per message into.
        #[arg(long, value_name = "DIR")]
        schema: Option<PathBuf>,
    },
    /// MCAP traces: check what one holds and what was lost.
    #[command(subcommand)]
    Trace(trace::TraceCommand),
    /// Write the reference detectors a trustworthy bench must fail (always-on, never-on,
    /// smile-only, facing-only) and the planted-weakness ones `search` must find (misses-fast,
    /// fires-on-glance) as ONNX intent models into a folder.
    Fixtures {
        /// Folder for the `.onnx` files.
        out: std::path::PathBuf,
    },
    /// Rerunnable speed measurements (physics steps/s, ...).
    #[command(subcommand)]
    Bench(bench::BenchCommand),
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    // A bad HRI_BENCH_SIMD is refused before anything runs, not read as unset mid-training.
    hri_intent::simd()?;
    match cli.command {
        Command::Robot(command) => robot::run(command),
        Command::Render(args) => render::run(&args),
        Command::Intent(command) => intent::run(command),
        Command::Perceive(args) => perceive::run(&args),
        Command::Run(args) => run::run(&args),
        Command::Test(args) => run::test(&args),
        Command::Demo(args) => run::demo(&args),
        Command::Dataset(args) => dataset::run(&args),
        Command::Generate(args) => generate::run(&args),
        Command::Search(args) => search::run(&args),
        Command::Suite(command) => search::suite(&command),
        Command::Record(args) => run::record(&args),
        Command::Check(args) => check::run(&args),
        Command::Merge(args) => run::merge(&args),
        Command::Replay(args) => replay::run(&args),
        Command::Compare(args) => compare::run(&args),
        Command::Trace(command) => trace::run(&command),
        Command::Tune(args) => tune::run(&args),
        Command::Node(args) => node::run(&args),
        Command::Router(args) => router::run(&args),
        Command::Topics { schema } => topics(schema.as_deref()),
        Command::Bench(command) => bench::run(command),
        Command::Fixtures { out } => {
            for file in hri_bench::running::fixtures::write_detectors(&out)?
                .into_iter()
                .chain(hri_bench::running::planted::write_planted(&out)?)
            {
                println!("{}", file.display());
            }
            Ok(())
        }
    }
}

/// The ROS 2 topics of `run --ros2` (docs/ros2.md), from [`hri_bench::wire::ros2::ROS_TOPICS`].
fn ros2_topics() {
    use hri_bench::wire::ros2::{self, Direction};
    println!(
        "\nwith --ros2 (domain 0 unless ROS_DOMAIN_ID): node /{}, CDR on rmw_zenoh's keys",
        ros2::NODE_NAME
    );
    for topic in ros2::ROS_TOPICS {
        let side = match topic.direction {
            Direction::Publishes => "bench →",
            Direction::Subscribes => "→ bench",
        };
        println!(
            "  {:<32} {side} {:<34} {}",
            topic.name, topic.type_name, topic.what
        );
    }
}

/// `topics`: the wire format from the code's own tables, and optionally every message's schema.
fn topics(schema_dir: Option<&std::path::Path>) -> anyhow::Result<()> {
    use hri_bench::wire::topics::{FRAME_HEADER_LAYOUT, HEADER_LEN, WIRE_VERSION};
    println!(
        "keys are hri/<run-id>/<topic>; wire version {WIRE_VERSION}; every message but camera/image is UTF-8 JSON with a version field"
    );
    println!(
        "\ncamera/image: a {HEADER_LEN}-byte header (little-endian), then width × height × 3 bytes of RGB8, rows top to bottom"
    );
    for (name, offset, kind, meaning) in FRAME_HEADER_LAYOUT {
        println!("  byte {offset:>2}  {kind:<7} {name:<9} {meaning}");
    }
    println!(
        "\n{:<18} {:<36} message",
        "topic", "publishers → subscribers"
    );
    for flow in hri_bench::running::nodes::topic_flows() {
        let publishers = if flow.publishers.is_empty() {
            "recorder (in-process)".to_owned()
        } else {
            flow.publishers.join(", ")
        };
        let subscribers = if flow.subscribers.is_empty() {
            "trace only".to_owned()
        } else {
            flow.subscribers.join(", ")
        };
        println!(
            "{:<18} {:<36} {}",
            flow.topic,
            format!("{publishers} → {subscribers}"),
            flow.message
        );
    }
    ros2_topics();
    match schema_dir {
        Some(dir) => {
            hri_bench::error::create_dir(dir)?;
            let schemas = hri_bench::wire::trace::every_schema();
            for (name, schema) in &schemas {
                let path = dir.join(format!("{name}.schema.json"));
                hri_bench::error::write(&path, format!("{schema:#}\n"))?;
            }
            println!(
                "\n{} JSON Schemas written to {}",
                schemas.len(),
                dir.display()
            );
        }
        None => println!(
            "\nJSON Schemas of every message: hri-bench topics --schema DIR (traces carry them too)"
        ),
    }
    Ok(())
}

/// Library warnings (`log::warn!`) go to stderr; `-v` adds info, `-vv` debug.
pub fn install_logger(verbosity: u8) {
    let level = match verbosity {
        0 => log::LevelFilter::Warn,
        1 => log::LevelFilter::Info,
        _ => log::LevelFilter::Debug,
    };
    log::set_max_level(level);
    // A failure here only means a logger was already installed.
    let _ = log::set_logger(&STDERR_LOGGER);
}

/// Prints `log` records to stderr as `warning: ...`.
struct StderrLogger;

/// The process-wide logger instance.
static STDERR_LOGGER: StderrLogger = StderrLogger;

impl log::Log for StderrLogger {
    fn enabled(&self, metadata: &log::Metadata) -> bool {
        metadata.level() <= log::max_level()
    }

    fn log(&self, record: &log::Record) {
        if self.enabled(record.metadata()) {
            let level = match record.level() {
                log::Level::Error => "error",
                log::Level::Warn => "warning",
                log::Level::Info => "info",
                log::Level::Debug | log::Level::Trace => "debug",
            };
            eprintln!("{level}: {}", record.args());
        }
    }

    fn flush(&self) {}
}

/// The decision rule of every command that runs or scores a detector: τ and k_run, or a
/// detector file from `hri-bench tune`; one [`hri_intent::DetectorConfig`] either way.
#[derive(Debug, Clone, Args)]
pub struct DetectorArgs {
    /// Decision threshold τ.
    #[arg(long, default_value_t = 0.5)]
    tau: f64,
    /// Consecutive frames ≥ τ for a decision (paper: 7).
    #[arg(long, default_value_t = hri_intent::features::K_RUN)]
    k_run: usize,
    /// Detector settings file written by `hri-bench tune` (overrides --tau and --k-run).
    #[arg(long)]
    detector: Option<PathBuf>,
}

impl DetectorArgs {
    /// The settings, checked.
    pub fn config(&self) -> anyhow::Result<hri_intent::DetectorConfig> {
        Ok(hri_bench::tools::tune::detector_config(
            self.detector.as_deref(),
            self.tau,
            self.k_run,
        )?)
    }
}
