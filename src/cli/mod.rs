//! Subcommands. Each module holds one family (`robot`, `bench`) and returns `anyhow::Result`.

mod bench;
mod bench_intent;
mod bench_pipeline;
mod bench_render;
mod intent;
mod perceive;
mod render;
mod replay;
mod robot;
mod scenario;
mod tune;

use clap::{Parser, Subcommand};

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
    Run(scenario::RunArgs),
    /// The shipped regression suite (first variant of every scenario) as a CI gate.
    Test(scenario::TestArgs),
    /// The README's main job: a library scenario end to end; report and trace.
    Demo(scenario::DemoArgs),
    /// Run scenarios and write every topic to an MCAP trace (no pass/fail exit).
    Record(scenario::RecordArgs),
    /// Rerun perception and intent on a trace's frames and score again (a new model, an old trace).
    Replay(replay::ReplayArgs),
    /// Sweep τ × k_run over a suite's recorded probabilities: trade-offs, Pareto front, plots,
    /// and a recommended detector config.
    Tune(tune::TuneArgs),
    /// Export per-frame features and labels of a suite (oracle mode: truth + noise).
    Dataset(scenario::DatasetArgs),
    /// Run one node (perception, intent, arm) as its own process on a runner's bus.
    Node(scenario::NodeArgs),
    /// The bus's topics and message types (for writing your own node).
    Topics,
    /// Rerunnable speed measurements (physics steps/s, ...).
    #[command(subcommand)]
    Bench(bench::BenchCommand),
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Robot(command) => robot::run(command),
        Command::Render(args) => render::run(&args),
        Command::Intent(command) => intent::run(command),
        Command::Perceive(args) => perceive::run(&args),
        Command::Run(args) => scenario::run(&args),
        Command::Test(args) => scenario::test(&args),
        Command::Demo(args) => scenario::demo(&args),
        Command::Dataset(args) => scenario::dataset(&args),
        Command::Record(args) => scenario::record(&args),
        Command::Replay(args) => replay::run(&args),
        Command::Tune(args) => tune::run(&args),
        Command::Node(args) => scenario::node(&args),
        Command::Topics => {
            println!("keys are hri/<run-id>/<topic>; see src/topics.rs for the wire format");
            for (topic, flow, message) in crate::topics::TOPICS {
                println!("{topic:<20} {flow:<38} {message}");
            }
            Ok(())
        }
        Command::Bench(command) => bench::run(command),
    }
}

/// Prints `log` records to stderr as `warning: ...`.
pub struct StderrLogger;

/// The process-wide logger instance.
pub static STDERR_LOGGER: StderrLogger = StderrLogger;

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
