//! `tune SUITE`: runs the suite once per model, keeps every person's per-frame probability
//! trace, then sweeps τ × k_run (× window) over the recorded traces and writes the trade-offs,
//! the Pareto front, a recommended detector config and plots.

use std::path::PathBuf;

use anyhow::bail;
use clap::Args;
use hri_bench::models::default_model;
use hri_bench::progress;
use hri_bench::running::suite::{SuiteOptions, load_cases, total_frames};
use hri_bench::tools::tune::{
    Constraint, TraceSource, TuneOptions, parse_range, person_traces, write_report,
};

#[derive(Debug, Args)]
pub struct TuneArgs {
    /// A scenario file or suite folder.
    suite: PathBuf,
    /// τ values: a:b:step.
    #[arg(long, default_value = "0.3:0.95:0.05")]
    tau: String,
    /// k_run values: a:b (step 1).
    #[arg(long, default_value = "1:15")]
    k_run: String,
    /// Sequence windows, frames: a:b or one value.
    #[arg(long, default_value = "15")]
    window: String,
    /// Intent model folders (several: side by side in the plots).
    #[arg(long)]
    model: Vec<PathBuf>,
    /// Only the first N variants of each file.
    #[arg(long)]
    variants: Option<u32>,
    /// Oracle traces (sim truth + noise through the model; no rendering or perception).
    #[arg(long)]
    oracle: bool,
    /// Recommend the best setting with at most this many false alarms per minute.
    #[arg(long)]
    max_false_alarms_per_min: Option<f64>,
    /// Recommend the best setting with a median onset latency at most this (e.g. 0.5s).
    #[arg(long)]
    max_latency: Option<String>,
    /// Output folder (traces cache, sweep.json, detector.toml, plots, report.html).
    #[arg(long, default_value = "tune-report")]
    out: PathBuf,
    /// Another scenario file or suite: the recommendation is scored on it too, out of sample
    /// (without it the report says its figures are in-sample).
    #[arg(long)]
    validate: Option<PathBuf>,
}

fn seconds(text: &str) -> anyhow::Result<f64> {
    let t = text.trim();
    let (number, scale) = if let Some(ms) = t.strip_suffix("ms") {
        (ms, 1e-3)
    } else if let Some(s) = t.strip_suffix('s') {
        (s, 1.0)
    } else {
        (t, 1.0)
    };
    match number.trim().parse::<f64>() {
        Ok(value) if value.is_finite() => Ok(value * scale),
        _ => bail!("--max-latency {text:?}: expected seconds, e.g. 0.5s or 500ms"),
    }
}

fn name_of(model: &std::path::Path) -> String {
    model
        .file_name()
        .map_or_else(|| "model".to_owned(), |n| n.to_string_lossy().into_owned())
}

/// The τ, k_run and window values to sweep, and the constraint a recommendation must meet.
type SweepGrid = (Vec<f64>, Vec<usize>, Vec<usize>, Constraint);

/// The grid to sweep and the constraint, checked.
fn sweep_grid(args: &TuneArgs) -> anyhow::Result<SweepGrid> {
    let taus = parse_range(&args.tau, "tau")?;
    let k_runs: Vec<usize> = parse_range(&args.k_run, "k-run")?
        .into_iter()
        .map(|k| k as usize)
        .collect();
    let windows: Vec<usize> = parse_range(&args.window, "window")?
        .into_iter()
        .map(|w| w as usize)
        .collect();
    if taus.iter().any(|t| !(0.0..=1.0).contains(t)) {
        bail!("--tau {}: values must lie in 0..=1", args.tau);
    }
    if k_runs.contains(&0) || windows.contains(&0) {
        bail!("--k-run and --window values must be at least 1");
    }
    let constraint = match (&args.max_false_alarms_per_min, &args.max_latency) {
        (Some(_), Some(_)) => bail!("give --max-false-alarms-per-min or --max-latency, not both"),
        (Some(f), None) if !(f.is_finite() && *f >= 0.0) => {
            bail!("--max-false-alarms-per-min {f}: expected a rate of at least 0 per minute")
        }
        (Some(f), None) => Constraint::MaxFalseAlarmsPerMin(*f),
        (None, Some(l)) => Constraint::MaxLatency(seconds(l)?),
        (None, None) => Constraint::MaxFalseAlarmsPerMin(0.1),
    };
    Ok((taus, k_runs, windows, constraint))
}

/// One line per model with its recommendation, then how it did out of sample.
fn print_outcome(args: &TuneArgs, outcome: &hri_bench::tools::tune::TuneOutcome) {
    for model in &outcome.models {
        println!(
            "{}: {} traces, {} settings swept in {:.3} s; Pareto front {} settings; recommended ({}): {}",
            model.name,
            model.traces,
            model.settings,
            model.sweep_s,
            model.front,
            outcome.constraint,
            model.recommended.map_or("none satisfies the constraint".to_owned(), |b| format!(
                "τ = {}, k_run = {}, window = {} (detection {:.0} %, median latency {}, {:.2} false alarms/min) → {}",
                b.setting.tau,
                b.setting.k_run,
                b.setting.window,
                100.0 * b.detection_rate.unwrap_or(0.0),
                b.median_latency_s.map_or("–".to_owned(), |l| format!("{l:+.2} s")),
                b.false_alarms_per_min,
                model.detector_file.display()
            ))
        );
    }
    for model in &outcome.models {
        match (&model.recommended, &model.validated) {
            (Some(_), Some(v)) => println!(
                "{}: the recommendation on {} (out of sample): detection {:.0} %, median latency {}, {:.2} false alarms/min",
                model.name,
                args.validate
                    .as_ref()
                    .map_or(String::new(), |p| p.display().to_string()),
                100.0 * v.detection_rate.unwrap_or(0.0),
                v.median_latency_s
                    .map_or("–".to_owned(), |l| format!("{l:+.2} s")),
                v.false_alarms_per_min
            ),
            (Some(_), None) => println!(
                "{}: these figures are in-sample (chosen and scored on the same traces); give --validate OTHER_SUITE to score the recommendation out of sample",
                model.name
            ),
            _ => {}
        }
    }
}

pub fn run(args: &TuneArgs) -> anyhow::Result<()> {
    let (taus, k_runs, windows, constraint) = sweep_grid(args)?;
    hri_bench::error::create_dir(&args.out)?;
    let models = if args.model.is_empty() {
        vec![default_model::resolve(None)?]
    } else {
        args.model.clone()
    };
    let cases = load_cases(&args.suite, args.variants, 0)?;
    let validation_cases = match &args.validate {
        Some(path) => Some(load_cases(path, args.variants, 0)?),
        None => None,
    };
    let mut traces = Vec::new();
    let mut validation = Vec::new();
    for model in &models {
        let name = name_of(model);
        let source = if args.oracle {
            TraceSource::Oracle {
                model: model.clone(),
                noise: hri_bench::models::dataset::DEFAULT_ORACLE_NOISE,
            }
        } else {
            TraceSource::Suite(Box::new(SuiteOptions::new(model.clone())))
        };
        let bar = progress::bar(total_frames(&cases), &format!("traces of {name}"));
        let cache = args.out.join(format!("traces-{name}.json"));
        let recorded = person_traces(&cases, &source, Some(&cache), &bar);
        bar.finish_and_clear();
        let (recorded, reused) = recorded?;
        if reused {
            eprintln!("traces: reusing {}", cache.display());
        }
        traces.push((name.clone(), recorded));
        if let Some(held) = &validation_cases {
            let bar = progress::bar(total_frames(held), &format!("validation traces of {name}"));
            let cache = args.out.join(format!("traces-{name}-validation.json"));
            let recorded = person_traces(held, &source, Some(&cache), &bar);
            bar.finish_and_clear();
            validation.push(recorded?.0);
        }
    }
    let options = TuneOptions {
        suite: args.suite.display().to_string(),
        taus,
        k_runs,
        windows,
        constraint,
        out: args.out.clone(),
        validation: args
            .validate
            .as_ref()
            .map(|p| (p.display().to_string(), validation)),
    };
    let bar = progress::bar(0, "sweep");
    let outcome = write_report(&options, &traces, &bar);
    bar.finish_and_clear();
    let outcome = outcome?;
    print_outcome(args, &outcome);
    println!("report: {}", outcome.report.display());
    Ok(())
}
