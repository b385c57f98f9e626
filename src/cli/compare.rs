//! `compare BASELINE NEW`: two reports of the same suite, paired case by case; a non-zero exit
//! on a significant regression (the CI gate).

use std::path::PathBuf;

use anyhow::bail;
use clap::Args;
use hri_bench::reporting::compare::{Thresholds, compare, read_report};

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The accepted report: a report folder or its report.json.
    baseline: PathBuf,
    /// The report of the change.
    new: PathBuf,
    /// Allowed increase of the median onset latency (e.g. 100ms, 0.1s).
    #[arg(long, default_value = "100ms")]
    max_latency_regression: String,
    /// Allowed drop of the detection rate (a share: 0.05 = 5 points).
    #[arg(long, default_value_t = 0.05)]
    max_detection_drop: f64,
    /// Allowed increase of false alarms per minute.
    #[arg(long, default_value_t = 0.1)]
    max_false_alarm_increase: f64,
    /// Compare reports of different suites or settings (τ, k_run, mode, latency) anyway.
    #[arg(long)]
    allow_different_settings: bool,
    /// Folder for compare.json, compare.md, junit.xml and report.html.
    #[arg(long, default_value = "compare-report")]
    report: PathBuf,
}

fn milliseconds(text: &str) -> anyhow::Result<f64> {
    let t = text.trim();
    let (number, scale) = if let Some(ms) = t.strip_suffix("ms") {
        (ms, 1.0)
    } else if let Some(s) = t.strip_suffix('s') {
        (s, 1e3)
    } else {
        (t, 1.0)
    };
    match number.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v * scale),
        _ => bail!("--max-latency-regression {text:?}: expected a duration such as 100ms or 0.1s"),
    }
}

pub fn run(args: &CompareArgs) -> anyhow::Result<()> {
    for (flag, value) in [
        ("--max-detection-drop", args.max_detection_drop),
        ("--max-false-alarm-increase", args.max_false_alarm_increase),
    ] {
        if !(value.is_finite() && value >= 0.0) {
            bail!("{flag} {value}: expected a number of at least 0");
        }
    }
    let thresholds = Thresholds {
        max_latency_regression_ms: milliseconds(&args.max_latency_regression)?,
        max_detection_drop: args.max_detection_drop,
        max_false_alarm_increase_per_min: args.max_false_alarm_increase,
    };
    let baseline = read_report(&args.baseline)?;
    let new = read_report(&args.new)?;
    let comparison = compare(&baseline, &new, thresholds, args.allow_different_settings)?;
    hri_bench::reporting::output::write_comparison(&comparison, &args.report)?;
    print!("{}", comparison.markdown());
    for warning in &comparison.warnings {
        eprintln!("warning: {warning}");
    }
    println!(
        "\nwrote {} (compare.json, compare.md, junit.xml, report.html)",
        args.report.display()
    );
    if comparison.regressed {
        bail!("a metric regressed significantly (see above)");
    }
    Ok(())
}
