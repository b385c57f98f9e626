//! `search TARGET` (a falsification search for a detector's failures) and `suite add`.

use std::path::PathBuf;

use anyhow::bail;
use clap::{Args, Subcommand};
use hri_bench::models::default_model;
use hri_bench::progress;
use hri_bench::reporting::stats::interval;
use hri_bench::running::suite::SuiteOptions;
use hri_bench::tools::search::{Method, SearchOptions, search};

#[derive(Debug, Args)]
pub struct SearchArgs {
    /// A scenario file whose numbers to vary are distributions (`{ uniform = [a, b] }`,
    /// `{ normal = [mean, sd] }`).
    target: PathBuf,
    /// Intent model searched (default: the bench's pinned default model).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Samples in all (run again with a larger one to go on).
    #[arg(long, default_value_t = 200)]
    budget: usize,
    /// How the samples are chosen: uniform, halton, or cem (the cross-entropy method, after a
    /// uniform phase).
    #[arg(long, value_enum, default_value = "cem")]
    method: Method,
    /// Samples scored between checkpoints and between the cross-entropy method's refits.
    #[arg(long, default_value_t = 20)]
    batch: usize,
    /// The cross-entropy method's uniform phase, samples (default: a tenth of the budget, at
    /// least a batch): the failure rate is estimated from it.
    #[arg(long)]
    uniform: Option<usize>,
    /// Seed of every sample.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Oracle runs and full-perception runs at once.
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Output folder (resumed when it holds this search).
    #[arg(long)]
    out: PathBuf,
    /// The coverage map's two parameters, by name (`person1.start.y,person1.action2.speed`;
    /// default the first two; every run prints the names).
    #[arg(long, value_delimiter = ',')]
    axes: Option<Vec<String>>,
    /// Confirm at most this many oracle failures with full perception, lowest margin first.
    #[arg(long, default_value_t = 5)]
    confirm: usize,
    /// Oracle keypoint noise, fraction of the box height.
    #[arg(long, default_value_t = hri_bench::models::dataset::DEFAULT_ORACLE_NOISE)]
    noise: f64,
    /// On oracle streams, turn the camera with the arm controller as a full run does (its
    /// boxes then cut at the frame's edges as the confirmations' are); default: the camera
    /// stays where each case starts it.
    #[arg(long)]
    oracle_arm: bool,
    #[command(flatten)]
    rule: super::DetectorArgs,
}

pub fn run(args: &SearchArgs) -> anyhow::Result<()> {
    let mut suite = SuiteOptions::new(default_model::resolve(args.model.as_deref())?);
    suite.detector = args.rule.config()?;
    let axes = match args.axes.as_deref() {
        Some([x, y]) => Some([x.clone(), y.clone()]),
        Some(other) => bail!("--axes {}: expected two parameter names", other.join(",")),
        None => None,
    };
    let options = SearchOptions {
        target: args.target.clone(),
        method: args.method,
        budget: args.budget,
        batch: args.batch,
        uniform: args.uniform,
        seed: args.seed,
        jobs: args.jobs,
        out: args.out.clone(),
        axes,
        confirm: args.confirm,
        noise: args.noise,
        oracle_arm: args.oracle_arm,
        suite,
    };
    let bar = progress::bar(args.budget as u64, "search: samples on oracle streams");
    let outcome = search(&options, &bar, |line| progress::say(&bar, line));
    bar.finish_and_clear();
    let outcome = outcome?;
    println!(
        "searched {}: {} samples over {}",
        args.target.display(),
        outcome.samples.len(),
        outcome.settings.parameters.join(", ")
    );
    let (failures, scorable) = outcome.uniform_counts;
    println!(
        "oracle failure rate (uniform phase): {} ({failures} of {scorable}); first failure: {}",
        interval(&outcome.failure_rate, 1.0, 3),
        outcome
            .first_failure
            .map_or("none".to_owned(), |i| format!("sample {i}"))
    );
    let confirmed: Vec<_> = outcome.confirmations.iter().filter(|c| c.failed).collect();
    println!(
        "{} of {} oracle failures confirmed with full perception",
        confirmed.len(),
        outcome.confirmations.len()
    );
    for confirmation in confirmed {
        println!(
            "  {} (margin {:.3}): {}",
            confirmation.file.as_deref().unwrap_or("?"),
            confirmation.full.margin,
            confirmation.full.reasons.join("; ")
        );
    }
    println!("summary: {}", args.out.join("index.html").display());
    Ok(())
}

/// Suites of scenario files.
#[derive(Debug, Subcommand)]
pub enum SuiteCommand {
    /// Add a concrete case (a failure `search` kept) to a suite folder as a regression script,
    /// its criteria said in words in its header.
    Add {
        /// The case's scenario file.
        failure: PathBuf,
        /// The suite folder.
        suite: PathBuf,
        /// The script's name (default: the case's).
        #[arg(long)]
        name: Option<String>,
    },
}

pub fn suite(command: &SuiteCommand) -> anyhow::Result<()> {
    match command {
        SuiteCommand::Add {
            failure,
            suite,
            name,
        } => {
            let added = hri_bench::tools::suite_add::suite_add(failure, suite, name.as_deref())?;
            println!("{}", added.file.display());
            for line in added.header.lines() {
                println!("  {line}");
            }
            Ok(())
        }
    }
}
