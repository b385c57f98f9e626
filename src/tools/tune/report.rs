//! The sweep's report: per model the evaluations, the Pareto front and the recommended
//! detector file; plots of every model side by side (frame and sequence ROC, precision and
//! recall against τ, the latency/false-alarm trade-off, the probability aligned at onset) as
//! SVG and PNG; and `report.html` linking them.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use indicatif::ProgressBar;

use super::{
    CaseStream, CaseVerdict, Constraint, Evaluation, PersonTrace, aligned_at_onset, config_snippet,
    evaluate, grid, grid_edge_warnings, pareto_front, person_traces, precision_recall, recommend,
    roc_points,
};
use crate::error::{Error, Result};
use crate::reporting::plot::{Series, escape, line_chart, svg_to_png};

const COLORS: [&str; 4] = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"];
const RECALL_COLORS: [&str; 4] = ["#ff7f0e", "#e377c2", "#8c564b", "#17becf"];

/// What to sweep and where to write it.
#[derive(Debug, Clone)]
pub struct TuneOptions {
    /// The suite's name, for the report's title.
    pub suite: String,
    /// What the streams are ([`super::TraceSource::describe`]), said on the report.
    pub source: String,
    /// Whether they are the oracle's: the report labels its figures a pre-filter.
    pub oracle: bool,
    /// τ values.
    pub taus: Vec<f64>,
    /// k_run values.
    pub k_runs: Vec<usize>,
    /// Sequence windows.
    pub windows: Vec<usize>,
    /// What the recommendation must satisfy.
    pub constraint: Constraint,
    /// Output folder.
    pub out: PathBuf,
    /// Another suite's traces per model (same order as the swept models), on which each
    /// recommendation is scored out of sample; `None`: the report says its figures are
    /// in-sample.
    pub validation: Option<(String, Vec<Vec<CaseStream>>)>,
}

/// What the sweep found for one model.
#[derive(Debug, Clone)]
pub struct ModelOutcome {
    /// The model's name (its folder or file name).
    pub name: String,
    /// Cases swept.
    pub cases: usize,
    /// Person traces swept.
    pub traces: usize,
    /// Settings evaluated.
    pub settings: usize,
    /// Seconds the sweep took.
    pub sweep_s: f64,
    /// Settings on the Pareto front.
    pub front: usize,
    /// The recommended setting, if one satisfies the constraint (its figures on the swept
    /// suite: in-sample).
    pub recommended: Option<Evaluation>,
    /// The same setting on the validation suite, when one was given (out of sample).
    pub validated: Option<Evaluation>,
    /// The detector file written for it.
    pub detector_file: PathBuf,
    /// What the reader should know of the recommendation: it lies on the grid's edge.
    pub warnings: Vec<String>,
    /// Every setting's per-case verdicts (`verdicts-<model>.json`).
    pub verdicts_file: PathBuf,
}

/// What `tune` wrote.
#[derive(Debug, Clone)]
pub struct TuneOutcome {
    /// Per model.
    pub models: Vec<ModelOutcome>,
    /// The constraint in words.
    pub constraint: String,
    /// The HTML report.
    pub report: PathBuf,
}

/// The constraint in words.
#[must_use]
pub fn describe(constraint: Constraint) -> String {
    match constraint {
        Constraint::MaxFalseAlarmsPerMin(f) => format!("at most {f} false alarms/min"),
        Constraint::MaxLatency(l) => format!("median onset latency at most {l} s"),
    }
}

/// One model's sweep: every setting's evaluation, the front and what was written for it.
struct SweptModel {
    traces: Vec<PersonTrace>,
    evaluations: Vec<Evaluation>,
    front: Vec<Evaluation>,
    outcome: ModelOutcome,
}

/// Sweeps every setting over each model's traces and writes `sweep-<model>.json`,
/// `detector-<model>.toml`, the plots (SVG and PNG) and `report.html` into `options.out`.
pub fn write_report(
    options: &TuneOptions,
    models: &[(String, Vec<CaseStream>)],
    progress: &ProgressBar,
) -> Result<TuneOutcome> {
    let (taus, k_runs, windows) = (&options.taus, &options.k_runs, &options.windows);
    if taus.is_empty() || k_runs.is_empty() || windows.is_empty() {
        return Err(Error::invalid("tune", "no setting to sweep"));
    }
    crate::error::create_dir(&options.out)?;
    let mut html = String::from(
        "<!doctype html><meta charset=\"utf-8\"><title>hri-bench tune</title><body style=\"font-family:sans-serif;max-width:1100px\">\n",
    );
    let _ = writeln!(
        html,
        "<h1>Tuning onset thresholds: {}</h1>",
        escape(&options.suite)
    );
    let mut swept = Vec::new();
    let _ = writeln!(
        html,
        "<p id=\"source\">Scored by the scorer of <code>run</code> on {}{}.</p>",
        escape(&options.source),
        if options.oracle {
            ": <b>a pre-filter</b>: confirm the recommendation on full-perception traces (tune without --oracle)"
        } else {
            ""
        }
    );
    for (index, (name, streams)) in models.iter().enumerate() {
        let model = sweep_model(options, index, name, streams, progress)?;
        model_section(&mut html, options, index, &model);
        swept.push(model);
    }
    let plots = write_plots(options, &swept)?;
    html.push_str("<h2>Plots</h2>\n");
    for file in &plots {
        let png = file.replace(".svg", ".png");
        let _ = writeln!(
            html,
            "<p><img src=\"{file}\" alt=\"{file}\"> <a href=\"{png}\">PNG</a></p>"
        );
    }
    html.push_str("</body>\n");
    let report = options.out.join("report.html");
    crate::error::write(&report, html)?;
    Ok(TuneOutcome {
        models: swept.into_iter().map(|model| model.outcome).collect(),
        constraint: describe(options.constraint),
        report,
    })
}

/// Evaluates every setting of the grid on one model's streams and writes its sweep, its
/// per-case verdicts and its detector file.
fn sweep_model(
    options: &TuneOptions,
    index: usize,
    name: &str,
    streams: &[CaseStream],
    progress: &ProgressBar,
) -> Result<SweptModel> {
    if streams.is_empty() {
        return Err(Error::invalid(&options.suite, "no case to tune on"));
    }
    check_windows(options, streams)?;
    let started = Instant::now();
    let settings = grid(&options.taus, &options.k_runs, &options.windows);
    if settings.is_empty() {
        return Err(Error::invalid(
            "--k-run",
            "every k_run swept is longer than every window: no setting the intent node accepts",
        ));
    }
    progress.set_length(settings.len() as u64);
    progress.set_position(0);
    progress.set_message(name.to_owned());
    let mut evaluations = Vec::with_capacity(settings.len());
    let mut verdicts: Vec<serde_json::Value> = Vec::with_capacity(settings.len());
    for &setting in &settings {
        let (evaluation, cases): (Evaluation, Vec<CaseVerdict>) = evaluate(streams, setting)?;
        evaluations.push(evaluation);
        verdicts.push(serde_json::json!({"setting": setting, "cases": cases}));
        progress.inc(1);
    }
    let sweep_s = started.elapsed().as_secs_f64();
    let front = pareto_front(&evaluations);
    let best = recommend(&evaluations, options.constraint);
    let warnings = best.map_or_else(Vec::new, |b| {
        grid_edge_warnings(&b.setting, &options.taus, &options.k_runs, &options.windows)
    });
    let validated = match (&options.validation, &best) {
        (Some((_, per_model)), Some(b)) => match per_model.get(index) {
            Some(validation) => Some(evaluate(validation, b.setting)?.0),
            None => None,
        },
        _ => None,
    };
    let validation = match (&options.validation, &validated) {
        (Some((suite, _)), Some(recommended)) => {
            Some(serde_json::json!({"suite": suite, "recommended": recommended}))
        }
        _ => None,
    };
    let sweep = serde_json::json!({
        "model": name, "source": options.source, "oracle_pre_filter": options.oracle,
        "settings": evaluations.len(), "sweep_seconds": sweep_s,
        "evaluations": evaluations, "pareto_front": front, "recommended": best,
        "warnings": warnings, "in_sample": validation.is_none(), "validation": validation,
    });
    crate::error::write(
        &options.out.join(format!("sweep-{name}.json")),
        format!("{sweep:#}"),
    )?;
    let verdicts_file = options.out.join(format!("verdicts-{name}.json"));
    crate::error::write(
        &verdicts_file,
        serde_json::Value::Array(verdicts).to_string(),
    )?;
    let detector_file = options.out.join(format!("detector-{name}.toml"));
    if let Some(best) = &best {
        crate::error::write(
            &detector_file,
            config_snippet(best, &describe(options.constraint)),
        )?;
    }
    let traces = person_traces(streams, options.windows[0])?;
    let outcome = ModelOutcome {
        name: name.to_owned(),
        cases: streams.len(),
        traces: traces.len(),
        settings: evaluations.len(),
        sweep_s,
        front: front.len(),
        recommended: best,
        validated,
        detector_file,
        warnings,
        verdicts_file,
    };
    Ok(SweptModel {
        traces,
        evaluations,
        front,
        outcome,
    })
}

/// Refuses windows shorter than the one the streams were recorded with: those frames of a
/// track's warm-up have no probability to rescore.
fn check_windows(options: &TuneOptions, streams: &[CaseStream]) -> Result<()> {
    let recorded = streams.iter().filter_map(CaseStream::recorded_window).max();
    if let (Some(recorded), Some(&shortest)) = (recorded, options.windows.iter().min())
        && shortest < recorded
    {
        return Err(Error::invalid(
            "--window",
            format!(
                "{shortest}: the traces were recorded with a window of {recorded} frames, so a track's first {} frames have no probability to rescore; sweep windows of at least {recorded}",
                recorded - 1
            ),
        ));
    }
    Ok(())
}

/// One row of an evaluation table: detection, latencies, false alarms and the F1s.
fn evaluation_row(label: &str, e: &Evaluation) -> String {
    format!(
        "<tr><td>{label}</td><td>{}/{}</td><td>{:.2}</td><td>{}</td><td>{}</td><td>{:.3}</td><td>{:.3}</td><td>{:.3}</td></tr>",
        e.passed,
        e.cases,
        e.detection_rate.unwrap_or(0.0),
        e.median_latency_s
            .map_or("–".into(), |v| format!("{v:+.2}")),
        e.p90_latency_s.map_or("–".into(), |v| format!("{v:+.2}")),
        e.false_alarms_per_min,
        e.frame_macro_f1,
        e.sequence_macro_f1
    )
}

/// A model's section of `report.html`: the recommendation, in and out of sample, and the
/// Pareto front.
fn model_section(html: &mut String, options: &TuneOptions, index: usize, model: &SweptModel) {
    let outcome = &model.outcome;
    let name = &outcome.name;
    let why = describe(options.constraint);
    let best = outcome.recommended;
    let _ = writeln!(
        html,
        "<h2>{name}</h2><p>{} cases, {} person traces; {} settings in {:.3} s. Recommended ({why}): <b>{}</b> (<code>detector-{name}.toml</code>)</p>",
        outcome.cases,
        outcome.traces,
        outcome.settings,
        outcome.sweep_s,
        best.map_or("none".to_owned(), |b| format!(
            "τ = {}, k_run = {}, window = {}",
            b.setting.tau, b.setting.k_run, b.setting.window
        ))
    );
    for warning in &outcome.warnings {
        let _ = writeln!(
            html,
            "<p class=\"warning\"><b>Warning:</b> {}</p>",
            escape(warning)
        );
    }
    match (&options.validation, &best) {
        (Some((suite, per_model)), Some(b)) => {
            let _ = writeln!(
                html,
                "<p id=\"validation\">The recommendation, chosen on {}, scored on it (in-sample) and on {} (out of sample):</p><table border=1 cellpadding=3><tr><th>suite</th><th>passed</th><th>detection</th><th>median latency s</th><th>p90 s</th><th>false alarms/min</th><th>frame F1</th><th>seq F1</th></tr>{}{}</table>",
                escape(&options.suite),
                escape(suite),
                evaluation_row(&format!("{} (in-sample)", escape(&options.suite)), b),
                per_model
                    .get(index)
                    .and_then(|v| evaluate(v, b.setting).ok())
                    .map(|(v, _)| evaluation_row(&format!("{} (validation)", escape(suite)), &v))
                    .unwrap_or_default()
            );
        }
        _ => {
            let _ = writeln!(
                html,
                "<p id=\"in-sample\"><b>These figures are in-sample:</b> the recommendation was chosen on the same traces it is scored on, so they flatter it. Give <code>--validate OTHER_SUITE</code> to score it on cases it was not chosen on.</p>"
            );
        }
    }
    let _ = writeln!(
        html,
        "<table border=1 cellpadding=3><tr><th>τ</th><th>k_run</th><th>window</th><th>passed</th><th>detection</th><th>median latency s</th><th>p90 s</th><th>false alarms/min</th><th>frame F1</th><th>frame BA</th><th>seq F1</th><th>seq BA</th></tr>"
    );
    for e in &model.front {
        let _ = writeln!(
            html,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}/{}</td><td>{:.2}</td><td>{}</td><td>{}</td><td>{:.3}</td><td>{:.3}</td><td>{:.3}</td><td>{:.3}</td><td>{:.3}</td></tr>",
            e.setting.tau,
            e.setting.k_run,
            e.setting.window,
            e.passed,
            e.cases,
            e.detection_rate.unwrap_or(0.0),
            e.median_latency_s
                .map_or("–".into(), |v| format!("{v:+.2}")),
            e.p90_latency_s.map_or("–".into(), |v| format!("{v:+.2}")),
            e.false_alarms_per_min,
            e.frame_macro_f1,
            e.frame_balanced_accuracy,
            e.sequence_macro_f1,
            e.sequence_balanced_accuracy
        );
    }
    html.push_str("</table>\n");
}

/// The five charts' series, every model side by side.
#[derive(Default)]
struct ChartSeries<'a> {
    frame_roc: Vec<Series<'a>>,
    seq_roc: Vec<Series<'a>>,
    precision_recall: Vec<Series<'a>>,
    aligned: Vec<Series<'a>>,
    tradeoff: Vec<Series<'a>>,
}

/// Adds one model's curves to every chart.
fn add_model_series<'a>(
    charts: &mut ChartSeries<'a>,
    options: &TuneOptions,
    index: usize,
    model: &SweptModel,
    labels: &'a [String; 5],
) {
    let (window, k_default) = (options.windows[0], default_k_run(&options.k_runs));
    let traces = &model.traces;
    let color = COLORS[index % COLORS.len()];
    let line = |name: &'a str, color: &'a str, points: Vec<(f64, f64)>| Series {
        name,
        color,
        points,
        markers: false,
        band: vec![],
    };
    let (frame, sequence) = roc_points(traces, window, k_default);
    charts.frame_roc.push(line(&labels[0], color, frame));
    charts.seq_roc.push(line(&labels[0], color, sequence));
    let curve = precision_recall(traces, &options.taus);
    charts.precision_recall.push(line(
        &labels[1],
        color,
        curve.iter().map(|c| (c.0, c.1)).collect(),
    ));
    charts.precision_recall.push(line(
        &labels[2],
        RECALL_COLORS[index % RECALL_COLORS.len()],
        curve.iter().map(|c| (c.0, c.2)).collect(),
    ));
    let aligned = aligned_at_onset(traces, 45, 75);
    charts.aligned.push(Series {
        band: aligned.iter().map(|p| (p.0, p.1, p.3)).collect(),
        ..line(
            &labels[0],
            color,
            aligned.iter().map(|p| (p.0, p.2)).collect(),
        )
    });
    let latency_and_alarms = |evaluations: &[Evaluation]| -> Vec<(f64, f64)> {
        evaluations
            .iter()
            .filter_map(|e| e.median_latency_s.map(|l| (l, e.false_alarms_per_min)))
            .collect()
    };
    charts.tradeoff.push(Series {
        markers: true,
        ..line(
            &labels[3],
            "#bbbbbb",
            latency_and_alarms(&model.evaluations),
        )
    });
    charts
        .tradeoff
        .push(line(&labels[4], color, latency_and_alarms(&model.front)));
}

/// The k_run the ROC curves use: the paper's 7 when swept, else the first.
fn default_k_run(k_runs: &[usize]) -> usize {
    if k_runs.contains(&7) { 7 } else { k_runs[0] }
}

/// The x and y ranges that hold every point of the series (a unit square when there is none).
fn range_of(series: &[Series<'_>], pad: f64) -> ((f64, f64), (f64, f64)) {
    let xs = series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let ys = series.iter().flat_map(|s| s.points.iter().map(|p| p.1));
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let (y0, y1) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if x0.is_finite() {
        ((x0 - pad, x1 + pad), (y0.min(0.0), (y1 * 1.1).max(0.1)))
    } else {
        ((0.0, 1.0), (0.0, 1.0))
    }
}

/// Draws the five charts of every model side by side, as SVG and PNG; returns the SVG names.
fn write_plots(options: &TuneOptions, swept: &[SweptModel]) -> Result<Vec<&'static str>> {
    let taus = &options.taus;
    let (window, k_default) = (options.windows[0], default_k_run(&options.k_runs));
    let labels: Vec<[String; 5]> = swept
        .iter()
        .map(|model| {
            let n = &model.outcome.name;
            [
                n.clone(),
                format!("{n} precision"),
                format!("{n} recall"),
                format!("{n} settings"),
                format!("{n} Pareto front"),
            ]
        })
        .collect();
    let mut charts = ChartSeries::default();
    for (index, model) in swept.iter().enumerate() {
        add_model_series(&mut charts, options, index, model, &labels[index]);
    }
    let (tx, ty) = range_of(&charts.tradeoff, 0.1);
    let (ax, _) = range_of(&charts.aligned, 0.0);
    let mut plots = Vec::new();
    for (file, svg) in [
        (
            "roc-frame.svg",
            line_chart(
                "ROC, frame level",
                "false positive rate",
                "true positive rate",
                &charts.frame_roc,
                (0.0, 1.0),
                (0.0, 1.0),
            ),
        ),
        (
            "roc-sequence.svg",
            line_chart(
                &format!("ROC, sequence level (window {window}, k_run {k_default})"),
                "false positive rate",
                "true positive rate",
                &charts.seq_roc,
                (0.0, 1.0),
                (0.0, 1.0),
            ),
        ),
        (
            "precision-recall.svg",
            line_chart(
                "Frame-level precision and recall vs τ",
                "τ",
                "value",
                &charts.precision_recall,
                (taus[0], taus[taus.len() - 1]),
                (0.0, 1.0),
            ),
        ),
        (
            "tradeoff.svg",
            line_chart(
                "Median onset latency vs false alarms",
                "median onset latency, s",
                "false alarms per minute",
                &charts.tradeoff,
                tx,
                ty,
            ),
        ),
        (
            "aligned-at-onset.svg",
            line_chart(
                "Median P(intent) aligned at onset (quartile band)",
                "time from onset, s",
                "P(intent)",
                &charts.aligned,
                ax,
                (0.0, 1.0),
            ),
        ),
    ] {
        let path = options.out.join(file);
        crate::error::write(&path, &svg)?;
        svg_to_png(&svg, &path.with_extension("png"))?;
        plots.push(file);
    }
    Ok(plots)
}
