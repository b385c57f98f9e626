//! `check TARGET`: whether a suite's scripts can judge a detector, before running one: every
//! case loaded and bound, and the constant reference detectors scored on oracle streams.

use std::path::PathBuf;

use anyhow::bail;
use clap::Args;
use hri_bench::progress;
use hri_bench::running::suite::{load_cases, total_frames};
use hri_bench::tools::check::check_cases;

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// A scenario file or suite folder.
    target: PathBuf,
    /// Only the first N variants of each file (default: every variant).
    #[arg(long)]
    variants: Option<u32>,
    /// Exit non-zero on a warning too (a script a constant detector passes).
    #[arg(long)]
    deny_warnings: bool,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(args: &CheckArgs) -> anyhow::Result<()> {
    let cases = load_cases(&args.target, args.variants, 0)?;
    let scratch = std::env::temp_dir().join(format!("hri-bench-check-{}", std::process::id()));
    // Three passes over the cases: binding, always-on, never-on.
    let bar = progress::bar(2 * total_frames(&cases), "oracle traces");
    let checked = check_cases(&cases, &scratch, &bar);
    bar.finish_and_clear();
    let _ = std::fs::remove_dir_all(&scratch);
    let checked = checked?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&checked)?);
    }
    let (mut problems, mut warnings) = (0, 0);
    for script in &checked {
        problems += script.problems.len();
        warnings += script.warnings.len();
        if args.json {
            continue;
        }
        let verdict = if !script.problems.is_empty() {
            "ERROR"
        } else if !script.warnings.is_empty() {
            "warn"
        } else {
            "ok"
        };
        println!(
            "{verdict:<5} {} ({} cases; always-on passes {}, never-on {})",
            script.file, script.cases, script.always_on_passes, script.never_on_passes
        );
        for problem in &script.problems {
            println!("      error: {problem}");
        }
        for warning in &script.warnings {
            println!("      warning: {warning}");
        }
    }
    if problems > 0 {
        bail!(
            "{problems} problem(s) in {}: those cases cannot judge a detector",
            args.target.display()
        );
    }
    if warnings > 0 && args.deny_warnings {
        bail!(
            "{warnings} warning(s) in {} (--deny-warnings)",
            args.target.display()
        );
    }
    eprintln!(
        "checked {} cases in {} files: {problems} problems, {warnings} warnings",
        cases.len(),
        checked.len()
    );
    Ok(())
}
