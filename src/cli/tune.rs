//! `hri-bench tune SUITE`: runs the suite once per model, keeps every person's per-frame
//! probability trace, then sweeps τ × k_run (× window) over the recorded traces — no network
//! reruns — and writes the trade-offs, the Pareto front, a recommended detector config and plots.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Args;
use hri_intent::{IntentStream, TrainedModel};
use hri_sim::human::HumanAssets;
use hri_sim::human::assets::default_asset_dir;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::tune::{
    Constraint, Evaluation, PersonTrace, Series, Setting, aligned_at_onset, config_snippet,
    evaluate, line_chart, pareto_front, parse_range, precision_recall, recommend, roc_points,
};
use crate::world::World;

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
}

#[derive(Debug, Serialize, Deserialize)]
struct TraceCache {
    key: String,
    traces: Vec<PersonTrace>,
}

fn traces_for(args: &TuneArgs, model: &PathBuf) -> anyhow::Result<Vec<PersonTrace>> {
    let cases = super::scenario::cases(&args.suite, args.variants)?;
    let key = format!(
        "suite={} variants={:?} oracle={} model={} cases={}",
        args.suite.display(),
        args.variants,
        args.oracle,
        std::fs::canonicalize(model)
            .unwrap_or_else(|_| model.clone())
            .display(),
        serde_json::to_string(&cases)?.len()
    );
    let name = model
        .file_name()
        .map_or_else(|| "model".to_owned(), |n| n.to_string_lossy().into_owned());
    let cache = args.out.join(format!("traces-{name}.json"));
    if let Ok(bytes) = std::fs::read(&cache)
        && let Ok(cached) = serde_json::from_slice::<TraceCache>(&bytes)
        && cached.key == key
    {
        eprintln!("traces: reusing {}", cache.display());
        return Ok(cached.traces);
    }
    let traces = if args.oracle {
        oracle_traces(&cases, model)?
    } else {
        let options = super::scenario::RunOptions {
            model: Some(model.clone()),
            ..Default::default()
        };
        let report = super::scenario::run_cases("tune", &cases, &options)?;
        let mut traces = Vec::new();
        for (scenario, case) in report.scenarios.iter().zip(&cases) {
            for (person, (labels, probabilities)) in scenario.people.iter().zip(&scenario.traces) {
                traces.push(PersonTrace {
                    scenario: scenario.name.clone(),
                    person: person.id,
                    intends: person.intends,
                    onset_frame: labels.iter().position(|&l| l == 1),
                    frame_period: 1.0 / case.camera.rate,
                    labels: labels.clone(),
                    probabilities: probabilities.clone(),
                });
            }
        }
        traces
    };
    std::fs::write(
        &cache,
        serde_json::to_vec(&TraceCache {
            key,
            traces: traces.clone(),
        })?,
    )
    .with_context(|| format!("{}: cannot write", cache.display()))?;
    Ok(traces)
}

fn oracle_traces(
    cases: &[hri_scenarios::Case],
    model_dir: &std::path::Path,
) -> anyhow::Result<Vec<PersonTrace>> {
    let model = TrainedModel::load(model_dir)?;
    let assets = HumanAssets::load(&default_asset_dir())?;
    let total: u64 = cases
        .iter()
        .map(|c| (c.duration * c.camera.rate).floor() as u64)
        .sum();
    let bar = super::scenario::progress_bar(total, "oracle traces");
    let mut traces = Vec::new();
    for case in cases {
        let mut world = World::new(case, &assets, false)?;
        let mut rng = ChaCha8Rng::seed_from_u64(case.seed ^ 0x7e57);
        let mut per_person: BTreeMap<u32, (IntentStream, Vec<u8>, Vec<f64>)> = BTreeMap::new();
        for _ in 0..world.frame_count() {
            let observation = world.observe()?;
            for person in &observation.truth {
                let entry = per_person
                    .entry(person.id)
                    .or_insert_with(|| (IntentStream::new(&model), Vec::new(), Vec::new()));
                let probability =
                    match super::scenario::oracle_features(&person.truth, 0.01, &mut rng) {
                        Some(features) => f64::from(entry.0.push(&model, &features)?),
                        None => 0.0,
                    };
                entry.1.push(person.label);
                entry.2.push(probability);
            }
            world.advance_frame();
            bar.inc(1);
        }
        for (id, (_, labels, probabilities)) in per_person {
            let intends = case
                .people
                .iter()
                .any(|p| p.id == id && p.intent_from.is_some());
            traces.push(PersonTrace {
                scenario: case.name.clone(),
                person: id,
                intends,
                onset_frame: labels.iter().position(|&l| l == 1),
                frame_period: 1.0 / case.camera.rate,
                labels,
                probabilities,
            });
        }
    }
    bar.finish_and_clear();
    Ok(traces)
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
    let value: f64 = number.trim().parse().map_err(|_| {
        anyhow::anyhow!("--max-latency {text:?}: expected seconds, e.g. 0.5s or 500ms")
    })?;
    Ok(value * scale)
}

const COLORS: [&str; 4] = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"];
const RECALL_COLORS: [&str; 4] = ["#ff7f0e", "#e377c2", "#8c564b", "#17becf"];

pub fn run(args: &TuneArgs) -> anyhow::Result<()> {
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
        (Some(f), None) => Constraint::MaxFalseAlarmsPerMin(*f),
        (None, Some(l)) => Constraint::MaxLatency(seconds(l)?),
        (None, None) => Constraint::MaxFalseAlarmsPerMin(0.1),
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create", args.out.display()))?;
    let models = if args.model.is_empty() {
        vec![super::scenario::default_model()?]
    } else {
        args.model.clone()
    };
    let mut html = String::from(
        "<!doctype html><meta charset=\"utf-8\"><title>hri-bench tune</title><body style=\"font-family:sans-serif;max-width:1100px\">\n",
    );
    let _ = writeln!(
        html,
        "<h1>Tuning onset thresholds: {}</h1>",
        args.suite.display()
    );
    let mut all_traces = Vec::new();
    let mut summary = Vec::new();
    for model in &models {
        let traces = traces_for(args, model)?;
        if traces.is_empty() {
            bail!(
                "{}: the suite produced no person traces",
                args.suite.display()
            );
        }
        let started = Instant::now();
        let mut settings = Vec::new();
        for &tau in &taus {
            for &k_run in &k_runs {
                for &window in &windows {
                    settings.push(Setting { tau, k_run, window });
                }
            }
        }
        let bar = super::scenario::progress_bar(settings.len() as u64, "sweep");
        let evaluations: Vec<Evaluation> = settings
            .iter()
            .map(|s| {
                bar.inc(1);
                evaluate(&traces, *s)
            })
            .collect();
        bar.finish_and_clear();
        let sweep_s = started.elapsed().as_secs_f64();
        let front = pareto_front(&evaluations);
        let best = recommend(&evaluations, constraint);
        let name = model
            .file_name()
            .map_or_else(|| "model".to_owned(), |n| n.to_string_lossy().into_owned());
        std::fs::write(
            args.out.join(format!("sweep-{name}.json")),
            serde_json::to_string_pretty(&serde_json::json!({
                "model": model, "settings": evaluations.len(), "sweep_seconds": sweep_s,
                "evaluations": evaluations, "pareto_front": front, "recommended": best,
            }))?,
        )?;
        let why = match constraint {
            Constraint::MaxFalseAlarmsPerMin(f) => format!("at most {f} false alarms/min"),
            Constraint::MaxLatency(l) => format!("median onset latency at most {l} s"),
        };
        if let Some(best) = &best {
            std::fs::write(
                args.out.join(format!("detector-{name}.toml")),
                config_snippet(best, &why),
            )?;
        }
        println!(
            "{name}: {} traces, {} settings swept in {:.3} s; Pareto front {} settings; recommended ({why}): {}",
            traces.len(),
            evaluations.len(),
            sweep_s,
            front.len(),
            best.map_or("none satisfies the constraint".to_owned(), |b| format!(
                "τ = {}, k_run = {}, window = {} (detection {:.0} %, median latency {}, {:.2} false alarms/min) → {}",
                b.setting.tau,
                b.setting.k_run,
                b.setting.window,
                100.0 * b.detection_rate.unwrap_or(0.0),
                b.median_latency_s.map_or("–".to_owned(), |l| format!("{l:+.2} s")),
                b.false_alarms_per_min,
                args.out.join(format!("detector-{name}.toml")).display()
            ))
        );
        let _ = writeln!(
            html,
            "<h2>{name}</h2><p>{} person traces; {} settings in {:.3} s. Recommended ({why}): <b>{}</b> (<code>detector-{name}.toml</code>)</p>",
            traces.len(),
            evaluations.len(),
            sweep_s,
            best.map_or("none".to_owned(), |b| format!(
                "τ = {}, k_run = {}, window = {}",
                b.setting.tau, b.setting.k_run, b.setting.window
            ))
        );
        let _ = writeln!(
            html,
            "<table border=1 cellpadding=3><tr><th>τ</th><th>k_run</th><th>window</th><th>detection</th><th>median latency s</th><th>p90 s</th><th>false alarms/min</th><th>frame F1</th><th>frame BA</th><th>seq F1</th><th>seq BA</th></tr>"
        );
        for e in &front {
            let _ = writeln!(
                html,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.2}</td><td>{}</td><td>{}</td><td>{:.3}</td><td>{:.3}</td><td>{:.3}</td><td>{:.3}</td><td>{:.3}</td></tr>",
                e.setting.tau,
                e.setting.k_run,
                e.setting.window,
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
        summary.push((name, evaluations, front));
        all_traces.push(traces);
    }
    // Plots: every model side by side.
    let mut plots = Vec::new();
    let window = windows[0];
    let k_default = if k_runs.contains(&7) { 7 } else { k_runs[0] };
    let mut frame_roc = Vec::new();
    let mut seq_roc = Vec::new();
    let mut pr = Vec::new();
    let mut aligned = Vec::new();
    let mut tradeoff = Vec::new();
    let names: Vec<String> = summary.iter().map(|s| s.0.clone()).collect();
    let labels: Vec<[String; 4]> = names
        .iter()
        .map(|n| {
            [
                format!("{n} precision"),
                format!("{n} recall"),
                format!("{n} settings"),
                format!("{n} Pareto front"),
            ]
        })
        .collect();
    for (i, traces) in all_traces.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let (f, s) = roc_points(traces, window, k_default);
        frame_roc.push(Series {
            name: &names[i],
            color,
            points: f,
            markers: false,
            band: vec![],
        });
        seq_roc.push(Series {
            name: &names[i],
            color,
            points: s,
            markers: false,
            band: vec![],
        });
        let curve = precision_recall(traces, &taus);
        pr.push(Series {
            name: &labels[i][0],
            color,
            points: curve.iter().map(|c| (c.0, c.1)).collect(),
            markers: false,
            band: vec![],
        });
        pr.push(Series {
            name: &labels[i][1],
            color: RECALL_COLORS[i % RECALL_COLORS.len()],
            points: curve.iter().map(|c| (c.0, c.2)).collect(),
            markers: false,
            band: vec![],
        });
        let a = aligned_at_onset(traces, 45, 75);
        aligned.push(Series {
            name: &names[i],
            color,
            points: a.iter().map(|p| (p.0, p.2)).collect(),
            markers: false,
            band: a.iter().map(|p| (p.0, p.1, p.3)).collect(),
        });
        let (_, evaluations, front) = &summary[i];
        tradeoff.push(Series {
            name: &labels[i][2],
            color: "#bbbbbb",
            points: evaluations
                .iter()
                .filter_map(|e| e.median_latency_s.map(|l| (l, e.false_alarms_per_min)))
                .collect(),
            markers: true,
            band: vec![],
        });
        tradeoff.push(Series {
            name: &labels[i][3],
            color,
            points: front
                .iter()
                .filter_map(|e| e.median_latency_s.map(|l| (l, e.false_alarms_per_min)))
                .collect(),
            markers: false,
            band: vec![],
        });
    }
    let range_of = |series: &[Series<'_>], pad: f64| {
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
    };
    let (tx, ty) = range_of(&tradeoff, 0.1);
    let (ax, _) = range_of(&aligned, 0.0);
    for (file, svg) in [
        (
            "roc-frame.svg",
            line_chart(
                "ROC, frame level",
                "false positive rate",
                "true positive rate",
                &frame_roc,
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
                &seq_roc,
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
                &pr,
                (taus[0], *taus.last().unwrap_or(&1.0)),
                (0.0, 1.0),
            ),
        ),
        (
            "tradeoff.svg",
            line_chart(
                "Median onset latency vs false alarms",
                "median onset latency, s",
                "false alarms per minute",
                &tradeoff,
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
                &aligned,
                ax,
                (0.0, 1.0),
            ),
        ),
    ] {
        let path = args.out.join(file);
        std::fs::write(&path, &svg).with_context(|| format!("{}: cannot write", path.display()))?;
        crate::tune::svg_to_png(&svg, &path.with_extension("png"))?;
        plots.push(file);
    }
    html.push_str("<h2>Plots</h2>\n");
    for file in &plots {
        let png = file.replace(".svg", ".png");
        let _ = writeln!(
            html,
            "<p><img src=\"{file}\" alt=\"{file}\"> <a href=\"{png}\">PNG</a></p>"
        );
    }
    html.push_str("</body>\n");
    std::fs::write(args.out.join("report.html"), html)?;
    println!("report: {}", args.out.join("report.html").display());
    Ok(())
}
