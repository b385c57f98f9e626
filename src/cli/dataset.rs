//! `dataset`: per-frame features and labels of a suite, from the oracle or full perception.

use std::path::PathBuf;

use clap::Args;
use hri_bench::models::dataset::{oracle_rows, perception_rows};
use hri_bench::models::default_model;
use hri_bench::progress;
use hri_bench::running::suite::{SuiteOptions, load_cases, total_frames};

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
    #[arg(long, default_value_t = hri_bench::models::dataset::DEFAULT_ORACLE_NOISE)]
    noise: f64,
    /// Only the first N variants of each file.
    #[arg(long)]
    variants: Option<u32>,
    /// Leave out the first N variants of each file (of the first `--variants`).
    #[arg(long, default_value_t = 0)]
    skip_variants: u32,
    /// Intent model of the full runs (what the arm reacts to; default: the bench's default).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Full runs: cases run at once, each on its own runner and nodes (the rows do not change).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// How perception runs in the full runs (ignored with `--oracle`).
    #[command(flatten)]
    perception: super::run::PerceptionArgs,
    /// Only part K of N of the cases (K, K + N, …): the shards' row files together are the
    /// whole dataset (`intent train --data` reads a folder of them).
    #[arg(long, value_name = "K/N", value_parser = super::run::parse_shard)]
    shard: Option<hri_bench::running::cases::Shard>,
}

pub fn run(args: &DatasetArgs) -> anyhow::Result<()> {
    let mut cases = load_cases(&args.suite, args.variants, args.skip_variants)?;
    if let Some(shard) = args.shard {
        cases = shard.select(cases)?;
    }
    let rows = if args.oracle {
        let bar = progress::bar(total_frames(&cases), "oracle dataset");
        let rows = oracle_rows(&cases, args.noise, &bar);
        bar.finish_and_clear();
        rows?
    } else {
        let model = default_model::resolve(args.model.as_deref())?;
        let bar = progress::bar(total_frames(&cases), "dataset");
        let options = SuiteOptions {
            jobs: args.jobs,
            perception: args.perception.settings()?,
            ..SuiteOptions::new(model)
        };
        let rows = perception_rows(&cases, &options, &bar);
        bar.finish_and_clear();
        rows?
    };
    hri_bench::error::create_dir(&args.out)?;
    let path = args.out.join("rows.jsonl");
    hri_intent::data::write_jsonl(&path, &rows)?;
    println!(
        "{} rows from {} cases ({} positive, {}) → {}",
        rows.len(),
        cases.len(),
        rows.iter().filter(|r| r.label == 1).count(),
        if args.oracle {
            "oracle"
        } else {
            "real perception"
        },
        path.display()
    );
    Ok(())
}
