//! `node`: one node (perception, intent, arm) as its own process on a runner's bus.

use std::path::PathBuf;

use anyhow::bail;
use clap::Args;
use hri_bench::models::default_model;
use hri_bench::running::nodes::{
    ArmConfig, NODE_NAMES, NodeContext, join, spawn_arm, spawn_intent, spawn_perception,
};
use hri_bench::running::runner::stop_flag;
use hri_bench::wire::bus::BusConfig;

use super::run::PerceptionArgs;

#[derive(Debug, Args)]
pub struct NodeArgs {
    /// perception, intent or arm.
    name: String,
    /// Zenoh endpoint of the runner, e.g. tcp/127.0.0.1:7447 (or a router's, set in
    /// `--bus-config`).
    #[arg(long, required_unless_present = "bus_config")]
    connect: Option<String>,
    /// A Zenoh JSON5 configuration laid over the bench's loopback defaults: TLS certificates
    /// and a router to connect to for a node on another host (docs/deploy.md).
    #[arg(long)]
    bus_config: Option<PathBuf>,
    /// Run id of the runner (printed by `run --listen`).
    #[arg(long)]
    run_id: String,
    /// Intent model folder (intent node).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Perception node: threads, precision, face refresh.
    #[command(flatten)]
    perception: PerceptionArgs,
    /// Intent node: the decision rule.
    #[command(flatten)]
    rule: super::DetectorArgs,
}

pub fn run(args: &NodeArgs) -> anyhow::Result<()> {
    if !NODE_NAMES.contains(&args.name.as_str()) {
        bail!(
            "node {:?}: expected one of {}",
            args.name,
            NODE_NAMES.join(", ")
        );
    }
    let bus = BusConfig {
        listen: Vec::new(),
        connect: args.connect.iter().cloned().collect(),
        file: args.bus_config.clone(),
    };
    let context = NodeContext {
        session: bus.open()?,
        run: args.run_id.clone(),
        stop: stop_flag(),
        // Its clock is not the runner's: a timeline is for nodes in the runner's process.
        timeline: None,
    };
    let handle = match args.name.as_str() {
        "perception" => {
            let config = args
                .perception
                .settings()?
                .config(&indicatif::ProgressBar::hidden())?;
            spawn_perception(context, config)?
        }
        "intent" => {
            let model = default_model::resolve(args.model.as_deref())?;
            let detector = args.rule.config()?;
            spawn_intent(context, model, detector)?
        }
        _ => spawn_arm(context, ArmConfig::default())?,
    };
    eprintln!(
        "node {} connected to {} (run {})",
        args.name,
        args.connect
            .as_deref()
            .or(args.bus_config.as_ref().and_then(|p| p.to_str()))
            .unwrap_or("the bus"),
        args.run_id
    );
    Ok(join(&args.name, handle)?)
}
