//! `tune SUITE` / `tune --traces TRACE.mcap`: records the suite once per model (full
//! perception, an MCAP trace kept in the output folder) or reads a recorded trace, then scores
//! every τ × k_run (× window) setting on it with `run`'s scorer and writes the trade-offs, the
//! Pareto front, a recommended detector config and plots.

use std::path::PathBuf;

use anyhow::bail;
use clap::Args;
use hri_bench::models::default_model;
use hri_bench::progress;
use hri_bench::running::suite::{SuiteOptions, load_cases, total_frames};
use hri_bench::tools::tune::{
    Constraint, TraceSource, TuneOptions, case_streams, grid, parse_range, settings_to_verify,
    trace_streams, verify_replay, write_report,
};

#[derive(Debug, Args)]
pub struct TuneArgs {
    /// A scenario file or suite folder, run with full perception and recorded once per model.
    #[arg(required_unless_present = "traces", conflicts_with = "traces")]
    suite: Option<PathBuf>,
    /// Tune on traces recorded before (`run --record`; an external intent node's too) instead
    /// of running a suite: their cases and probabilities as recorded, in the order given
    /// (several: e.g. the traces of a suite's shards).
    #[arg(long, value_name = "TRACE.mcap", conflicts_with = "oracle")]
    traces: Vec<PathBuf>,
    /// Record only part K of N of the suite's cases (K, K + N, …); `--traces` with every
    /// shard's `traces-MODEL.mcap` then tunes on the whole suite.
    #[arg(long, value_name = "K/N", value_parser = super::run::parse_shard)]
    shard: Option<hri_bench::running::cases::Shard>,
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
    /// Oracle traces (sim truth + noise through the model; no rendering or perception): a
    /// cheap pre-filter, labelled so; confirm on full-perception traces.
    #[arg(long)]
    oracle: bool,
    /// After the sweep, replay the trace with this many settings (the recommendation, the
    /// grid's corners and middle) and fail if any case's verdict differs from the sweep's.
    #[arg(long, value_name = "N", default_value_t = 0)]
    verify_replay: usize,
    /// Recommend the best setting with at most this many false alarms per minute.
    #[arg(long)]
    max_false_alarms_per_min: Option<f64>,
    /// Recommend the best setting with a median onset latency at most this (e.g. 0.5s).
    #[arg(long)]
    max_latency: Option<String>,
    /// Output folder (traces-MODEL.mcap, streams cache, sweep-MODEL.json, verdicts-MODEL.json,
    /// detector-MODEL.toml, plots, report.html).
    #[arg(long, default_value = "tune-report")]
    out: PathBuf,
    /// Another scenario file, suite or recorded trace (`*.mcap`): the recommendation is scored
    /// on it too, out of sample (without it the report says its figures are in-sample).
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
            "{}: {} cases, {} settings swept in {:.3} s; Pareto front {} settings; recommended ({}): {}",
            model.name,
            model.cases,
            model.settings,
            model.sweep_s,
            model.front,
            outcome.constraint,
            model.recommended.map_or("none satisfies the constraint".to_owned(), |b| format!(
                "τ = {}, k_run = {}, window = {} (passes {} of {} cases, detection {:.0} %, median latency {}, {:.2} false alarms/min) → {}",
                b.setting.tau,
                b.setting.k_run,
                b.setting.window,
                b.passed,
                b.cases,
                100.0 * b.detection_rate.unwrap_or(0.0),
                b.median_latency_s.map_or("–".to_owned(), |l| format!("{l:+.2} s")),
                b.false_alarms_per_min,
                model.detector_file.display()
            ))
        );
    }
    for model in &outcome.models {
        for warning in &model.warnings {
            eprintln!("warning: {}: {warning}", model.name);
        }
    }
    for model in &outcome.models {
        match (&model.recommended, &model.validated) {
            (Some(_), Some(v)) => println!(
                "{}: the recommendation on {} (out of sample): passes {} of {} cases, detection {:.0} %, median latency {}, {:.2} false alarms/min",
                model.name,
                args.validate
                    .as_ref()
                    .map_or(String::new(), |p| p.display().to_string()),
                v.passed,
                v.cases,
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

/// Where one model's streams come from, for the swept cases or the validation ones.
fn source_for(
    args: &TuneArgs,
    model: &std::path::Path,
    recorded: &[PathBuf],
    trace: PathBuf,
) -> TraceSource {
    if !recorded.is_empty() {
        TraceSource::Recorded(recorded.to_vec())
    } else if args.oracle {
        TraceSource::Oracle {
            model: model.to_path_buf(),
            noise: hri_bench::models::dataset::DEFAULT_ORACLE_NOISE,
            arm: None,
        }
    } else {
        TraceSource::Suite {
            options: Box::new(SuiteOptions::new(model.to_path_buf())),
            trace,
        }
    }
}

/// The cases of a suite, or none for a recorded trace (which holds its own).
fn cases_of(
    path: &std::path::Path,
    variants: Option<u32>,
) -> anyhow::Result<Vec<hri_scenarios::Case>> {
    if is_trace(path) {
        Ok(Vec::new())
    } else {
        Ok(load_cases(path, variants, 0)?)
    }
}

/// Refuses a suite whose cases cannot judge a detector. The late bounds and arrivals do not
/// depend on the swept rule; the frames in view are checked for the paper's.
fn refuse_unbound(cases: &[hri_scenarios::Case]) -> anyhow::Result<()> {
    if cases.is_empty() {
        return Ok(());
    }
    let assets = hri_sim::human::HumanAssets::load(&hri_bench::paths::asset_dir())?;
    Ok(hri_bench::running::binding::refuse_unbound(
        cases,
        &assets,
        hri_intent::DetectorConfig::default(),
    )?)
}

fn is_trace(path: &std::path::Path) -> bool {
    path.extension().is_some_and(|e| e == "mcap")
}

/// Records (or reuses) one model's streams of `cases`, with a progress bar.
fn streams_for(
    source: &TraceSource,
    cases: &[hri_scenarios::Case],
    cache: &std::path::Path,
    label: &str,
) -> anyhow::Result<Vec<hri_bench::tools::tune::CaseStream>> {
    let bar = progress::bar(total_frames(cases), label);
    let recorded = case_streams(cases, source, Some(cache), &bar);
    bar.finish_and_clear();
    let (streams, reused) = recorded?;
    if reused {
        eprintln!("traces: reusing {}", cache.display());
    }
    Ok(streams)
}

pub fn run(args: &TuneArgs) -> anyhow::Result<()> {
    let (taus, k_runs, windows, constraint) = sweep_grid(args)?;
    hri_bench::error::create_dir(&args.out)?;
    let models = if args.model.is_empty() {
        match args.traces.first() {
            // A recorded trace's probabilities are its own; a model is only needed to verify.
            Some(trace) if args.verify_replay == 0 => vec![PathBuf::from(
                trace
                    .file_stem()
                    .map_or("trace".into(), |s| s.to_os_string()),
            )],
            _ => vec![default_model::resolve(None)?],
        }
    } else {
        args.model
            .iter()
            .map(|model| default_model::resolve(Some(model)))
            .collect::<Result<Vec<_>, _>>()?
    };
    if !args.traces.is_empty() && models.len() > 1 {
        bail!("--traces holds one detector's probabilities: give at most one --model");
    }
    let suite = args
        .suite
        .as_deref()
        .or(args.traces.first().map(PathBuf::as_path));
    let mut cases = match &args.suite {
        Some(path) => load_cases(path, args.variants, 0)?,
        None => Vec::new(),
    };
    if let Some(shard) = args.shard {
        if cases.is_empty() {
            bail!("--shard splits a suite's cases: give a suite, not --traces");
        }
        cases = shard.select(cases)?;
    }
    refuse_unbound(&cases)?;
    let validation_cases = match &args.validate {
        Some(path) => Some(cases_of(path, args.variants)?),
        None => None,
    };
    let mut streams = Vec::new();
    let mut validation = Vec::new();
    let mut source_label = String::new();
    for model in &models {
        let name = name_of(model);
        let source = source_for(
            args,
            model,
            &args.traces,
            args.out.join(format!("traces-{name}.mcap")),
        );
        source_label = source.describe();
        let cache = args.out.join(format!("streams-{name}.json"));
        let swept = streams_for(&source, &cases, &cache, &format!("traces of {name}"))?;
        if let (Some(held), Some(path)) = (&validation_cases, &args.validate) {
            let validation_source = source_for(
                args,
                model,
                if is_trace(path) {
                    std::slice::from_ref(path)
                } else {
                    &[]
                },
                args.out.join(format!("traces-{name}-validation.mcap")),
            );
            let cache = args.out.join(format!("streams-{name}-validation.json"));
            let label = format!("validation traces of {name}");
            validation.push(streams_for(&validation_source, held, &cache, &label)?);
        }
        if args.verify_replay > 0 {
            verify(args, model, &source, &swept, (&taus, &k_runs, &windows))?;
        }
        streams.push((name, swept));
    }
    let options = TuneOptions {
        suite: suite.map_or_else(String::new, |p| p.display().to_string()),
        source: source_label,
        oracle: args.oracle,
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
    let outcome = write_report(&options, &streams, &bar);
    bar.finish_and_clear();
    let outcome = outcome?;
    print_outcome(args, &outcome);
    println!("report: {}", outcome.report.display());
    Ok(())
}

/// `--verify-replay N`: replays the trace with N settings and fails on any difference.
fn verify(
    args: &TuneArgs,
    model: &std::path::Path,
    source: &TraceSource,
    streams: &[hri_bench::tools::tune::CaseStream],
    (taus, k_runs, windows): (&[f64], &[usize], &[usize]),
) -> anyhow::Result<()> {
    let traces = source.traces();
    if traces.is_empty() {
        bail!("--verify-replay needs a trace: tune without --oracle, or with --traces");
    }
    let settings = grid(taus, k_runs, windows);
    let chosen = settings_to_verify(&settings, None, args.verify_replay);
    let frames: usize = streams.iter().map(|s| s.frames.len()).sum();
    let bar = progress::bar((frames * chosen.len()) as u64, "verify against replay");
    let perception = hri_bench::running::quantized::PerceptionSettings::default();
    let mut mismatches = Vec::new();
    for trace in &traces {
        // Each trace against its own cases' streams (a suite's source has one trace).
        let own = if traces.len() == 1 {
            streams.to_vec()
        } else {
            trace_streams(trace)?
        };
        mismatches.extend(verify_replay(
            trace,
            model,
            &perception,
            &own,
            &chosen,
            &bar,
        )?);
    }
    bar.finish_and_clear();
    if let Some(first) = mismatches.first() {
        bail!(
            "the sweep and `replay` disagree on {} case(s); first: τ = {}, k_run = {}, case {}: {}",
            mismatches.len(),
            first.setting.tau,
            first.setting.k_run,
            first.case,
            first.what
        );
    }
    eprintln!(
        "verified: `replay` of {} with {} settings gives the sweep's verdict, latencies, false alarms and decisions on all {} cases",
        traces
            .iter()
            .map(|t| t.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
        chosen.len(),
        streams.len()
    );
    Ok(())
}
