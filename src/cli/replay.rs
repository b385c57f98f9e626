//! `replay trace.mcap`: reruns perception and intent on a trace's recorded frames (a new model
//! against an old trace) and scores again against the recorded truth.

use std::path::PathBuf;

use anyhow::bail;
use clap::Args;
use hri_bench::models::default_model;
use hri_bench::progress;

use super::run::PerceptionArgs;

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// A trace written by `run --record` or `demo`.
    trace: PathBuf,
    /// Intent model: a folder or an `*.onnx` file (default: the bench's default model).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Folder for report.json, report.md, junit.xml.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Write the replayed messages (frames, truth, people, intent) as a new MCAP trace.
    #[arg(long)]
    record: Option<PathBuf>,
    #[command(flatten)]
    perception: PerceptionArgs,
    #[command(flatten)]
    rule: super::DetectorArgs,
}

pub fn run(args: &ReplayArgs) -> anyhow::Result<()> {
    let model = default_model::resolve(args.model.as_deref())?;
    let detector = args.rule.config()?;
    let perception = args.perception.settings()?;
    let bar = progress::bar(0, "replay");
    let report = hri_bench::running::replay::replay(
        &args.trace,
        &model,
        detector,
        &perception,
        args.record.as_deref(),
        &bar,
    );
    bar.finish_and_clear();
    let (report, check) = report?;
    if let Some(lost) = &check.lost {
        eprintln!(
            "warning: {}: {lost}; replaying the {} cases ({} frames) read before it",
            args.trace.display(),
            check.cases,
            check.frames
        );
    }
    if let Some(dir) = &args.report {
        hri_bench::reporting::output::write_report(&report, dir)?;
    }
    print!("{}", report.markdown());
    if !report.passed() {
        bail!(
            "{} of {} scenarios failed",
            report.summary.scenarios - report.summary.passed,
            report.summary.scenarios
        );
    }
    Ok(())
}
