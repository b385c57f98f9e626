//! `report.html`: a self-contained page (inline SVG and CSS, nothing fetched at view time)
//! beside every `report.json` and comparison. A run's page has the summary with its
//! intervals, detection-rate bars with Wilson intervals and onset-latency strip plots per
//! script, and every failing case with its reasons, a link to its MCAP trace and its
//! probability over time aligned to the truth onset, with τ drawn.

use std::fmt::Write as _;

use crate::reporting::compare::{Comparison, Verdict};
use crate::reporting::plot::{Series, escape, line_chart};
use crate::reporting::report::Report;
use crate::reporting::stats::{Estimate, interval};

const STYLE: &str = "body{font-family:sans-serif;max-width:1100px;margin:1em auto;color:#222}\
table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #ccc;padding:3px 7px;\
text-align:left}th{background:#f3f3f3}.fail{color:#b00;font-weight:bold}.pass{color:#070}\
.case{border:1px solid #ddd;padding:0.5em 1em;margin:1em 0}";

fn page(title: &str, body: &str) -> String {
    format!(
        "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>{}</title><style>{STYLE}</style></head>\n<body>\n{body}</body></html>\n",
        escape(title)
    )
}

/// Horizontal bars (0–1) with interval whiskers, one per labelled row.
fn bars_with_intervals(title: &str, rows: &[(String, Option<Estimate>)]) -> String {
    let (w, left, row_h, top) = (760.0, 260.0, 22.0, 34.0);
    let h = top + row_h * rows.len() as f64 + 30.0;
    let x = |v: f64| left + v.clamp(0.0, 1.0) * (w - left - 30.0);
    let mut svg = format!(
        r#"<svg class="plot" xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12"><text x="{}" y="20" text-anchor="middle" font-size="14">{}</text>"#,
        w / 2.0,
        escape(title)
    );
    for tick in [0.0, 0.25, 0.5, 0.75, 1.0] {
        let _ = write!(
            svg,
            r##"<line x1="{0}" y1="{top}" x2="{0}" y2="{1}" stroke="#e5e5e5"/><text x="{0}" y="{2}" text-anchor="middle">{3:.0} %</text>"##,
            x(tick),
            h - 28.0,
            h - 12.0,
            tick * 100.0
        );
    }
    for (i, (label, estimate)) in rows.iter().enumerate() {
        let y = top + row_h * i as f64;
        let _ = write!(
            svg,
            r#"<text x="{}" y="{}" text-anchor="end">{}</text>"#,
            left - 8.0,
            y + 14.0,
            escape(label)
        );
        match estimate {
            Some(e) => {
                let _ = write!(
                    svg,
                    r##"<rect x="{left}" y="{}" width="{}" height="12" fill="#4c78a8"/><line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#222" stroke-width="2"/>"##,
                    y + 4.0,
                    x(e.value) - left,
                    x(e.low),
                    y + 10.0,
                    x(e.high),
                    y + 10.0
                );
            }
            None => {
                let _ = write!(
                    svg,
                    r##"<text x="{}" y="{}" fill="#888">no intending person</text>"##,
                    left + 4.0,
                    y + 14.0
                );
            }
        }
    }
    svg.push_str("</svg>\n");
    svg
}

/// One row of dots per script (each detection's onset latency), with the median marked.
fn strip_plot(title: &str, rows: &[(String, Vec<f64>)]) -> String {
    let all: Vec<f64> = rows.iter().flat_map(|r| r.1.iter().copied()).collect();
    let (lo, hi) = all
        .iter()
        .fold((0.0f64, 500.0f64), |(a, b), &v| (a.min(v), b.max(v)));
    let (w, left, row_h, top) = (760.0, 260.0, 22.0, 34.0);
    let h = top + row_h * rows.len() as f64 + 34.0;
    let span = (hi - lo).max(1.0);
    let x = |v: f64| left + (v - lo) / span * (w - left - 30.0);
    let mut svg = format!(
        r#"<svg class="plot" xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12"><text x="{}" y="20" text-anchor="middle" font-size="14">{}</text>"#,
        w / 2.0,
        escape(title)
    );
    for i in 0..=5 {
        let v = lo + span * f64::from(i) / 5.0;
        let _ = write!(
            svg,
            r##"<line x1="{0}" y1="{top}" x2="{0}" y2="{1}" stroke="#e5e5e5"/><text x="{0}" y="{2}" text-anchor="middle">{3:+.0} ms</text>"##,
            x(v),
            h - 30.0,
            h - 14.0,
            v
        );
    }
    let _ = write!(
        svg,
        r##"<line x1="{0}" y1="{top}" x2="{0}" y2="{1}" stroke="#999" stroke-dasharray="4 3"/>"##,
        x(0.0),
        h - 30.0
    );
    for (i, (label, values)) in rows.iter().enumerate() {
        let y = top + row_h * i as f64 + 10.0;
        let _ = write!(
            svg,
            r#"<text x="{}" y="{}" text-anchor="end">{}</text>"#,
            left - 8.0,
            y + 4.0,
            escape(label)
        );
        for (k, v) in values.iter().enumerate() {
            // A small deterministic jitter keeps equal values apart.
            let jitter = ((k * 7) % 5) as f64 - 2.0;
            let _ = write!(
                svg,
                r##"<circle cx="{:.1}" cy="{:.1}" r="3" fill="#4c78a8" fill-opacity="0.7"/>"##,
                x(*v),
                y + jitter
            );
        }
        if !values.is_empty() {
            let m = crate::reporting::stats::median(values);
            let _ = write!(
                svg,
                r##"<line x1="{0:.1}" y1="{1}" x2="{0:.1}" y2="{2}" stroke="#d62728" stroke-width="2"/>"##,
                x(m),
                y - 8.0,
                y + 8.0
            );
        }
    }
    svg.push_str("</svg>\n");
    svg
}

/// The page of a run's report.
#[must_use]
pub fn report(report: &Report) -> String {
    let mut body = String::new();
    summary_section(&mut body, report);
    scripts_section(&mut body, report);
    untested_and_sheets(&mut body, report);
    failing_cases(&mut body, report);
    page(&format!("hri-bench report: {}", report.suite), &body)
}

/// The title line and the suite's summary table.
fn summary_section(body: &mut String, report: &Report) {
    let s = &report.summary;
    let _ = writeln!(
        body,
        "<h1>hri-bench report: {}</h1>\n<p>{} of {} scripts passed ({} of {} cases) · mode {} · τ = {} · k_run = {} · model <code>{}</code> · perception {}</p>",
        escape(&report.suite),
        s.scripts_passed,
        s.scripts,
        s.passed,
        s.scenarios,
        escape(&report.mode),
        report.rule.tau,
        report.rule.k_run,
        escape(&report.model),
        escape(&report.perception)
    );
    let _ = writeln!(
        body,
        "<h2>Summary (95 % intervals)</h2>\n<table id=\"summary\"><tr><th>detection rate %</th><td>{}</td></tr><tr><th>false alarms / min</th><td>{} ({} in all, {} on nobody)</td></tr><tr><th>median onset latency ms</th><td>{}</td></tr><tr><th>p90 onset latency ms</th><td>{}</td></tr><tr><th>with measured compute, median ms</th><td>{}</td></tr><tr><th>distance at detection m</th><td>{}</td></tr><tr><th>frame level</th><td>{}</td></tr><tr><th>sequence level</th><td>{}</td></tr><tr><th>scored frames</th><td>{} of {} person-frames (not in view {}, not tracked {}, warming up {})</td></tr><tr><th>untested people</th><td>{}</td></tr><tr><th>identity switches</th><td>{} ({} decisions carried to a further person)</td></tr></table>",
        interval(&s.detection_rate_interval, 100.0, 0),
        interval(&s.false_alarms_per_min_interval, 1.0, 2),
        s.false_alarms,
        s.spurious_decisions,
        interval(&s.median_onset_latency_interval_ms, 1.0, 0),
        interval(&s.p90_onset_latency_interval_ms, 1.0, 0),
        s.median_onset_latency_with_compute_ms
            .map_or("–".to_owned(), |v| format!("{v:+.0}")),
        interval(&s.median_distance_interval_m, 1.0, 2),
        s.frame_metrics.map_or("n/a".to_owned(), |m| format!(
            "AUROC {:.3}, macro-F1 {:.3}, balanced accuracy {:.3}",
            m.auroc, m.macro_f1, m.balanced_accuracy
        )),
        s.sequence_metrics.map_or("n/a".to_owned(), |m| format!(
            "AUROC {:.3}, macro-F1 {:.3}, balanced accuracy {:.3}",
            m.auroc, m.macro_f1, m.balanced_accuracy
        )),
        s.coverage.scored,
        s.coverage.frames,
        s.coverage.not_seen,
        s.coverage.not_tracked,
        s.coverage.warming_up,
        s.untested_people,
        s.identity_switches,
        s.handover_decisions,
    );
}

/// The per-script table, detection bars and latency strips.
fn scripts_section(body: &mut String, report: &Report) {
    body.push_str("<h2>Per script</h2>\n<table id=\"scripts\"><tr><th>script</th><th>cases</th><th>passed</th><th>verdict</th><th>detection %</th><th>false alarms/min</th><th>median latency ms</th><th>p90 ms</th></tr>\n");
    for script in &report.scripts {
        let _ = writeln!(
            body,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td class=\"{}\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(&script.script),
            script.cases,
            script.passed,
            if script.verdict_passed {
                "pass"
            } else {
                "fail"
            },
            if script.verdict_passed {
                "pass"
            } else {
                "FAIL"
            },
            interval(&script.detection_rate, 100.0, 0),
            interval(&script.false_alarms_per_min, 1.0, 2),
            interval(&script.median_onset_latency_ms, 1.0, 0),
            interval(&script.p90_onset_latency_ms, 1.0, 0),
        );
    }
    body.push_str("</table>\n");
    let detection: Vec<(String, Option<Estimate>)> = report
        .scripts
        .iter()
        .map(|s| (s.script.clone(), s.detection_rate))
        .collect();
    body.push_str(&bars_with_intervals(
        "Detection rate per script (Wilson 95 % interval)",
        &detection,
    ));
    let latencies: Vec<(String, Vec<f64>)> = report
        .scripts
        .iter()
        .filter(|s| !s.latencies_ms.is_empty())
        .map(|s| (s.script.clone(), s.latencies_ms.clone()))
        .collect();
    if !latencies.is_empty() {
        body.push_str(&strip_plot(
            "Onset latency per script (each detection; red: median)",
            &latencies,
        ));
    }
}

/// Who went untested, and the contact sheets of the cases that have one.
fn untested_and_sheets(body: &mut String, report: &Report) {
    let untested: Vec<_> = report
        .scenarios
        .iter()
        .filter(|s| !s.warnings.is_empty())
        .collect();
    if !untested.is_empty() {
        let _ = writeln!(
            body,
            "<h2>Not tested ({})</h2>\n<ul id=\"untested\">{}</ul>",
            untested.len(),
            untested
                .iter()
                .map(|s| format!(
                    "<li>{}: {}</li>",
                    escape(&s.name),
                    escape(&s.warnings.join("; "))
                ))
                .collect::<String>()
        );
    }
    let sheets: Vec<_> = report
        .scenarios
        .iter()
        .filter_map(|s| s.contact_sheet.as_ref().map(|sheet| (s, sheet)))
        .collect();
    if !sheets.is_empty() {
        let _ = writeln!(body, "<h2>What happened</h2>");
        for (scenario, sheet) in sheets {
            let _ = writeln!(
                body,
                "<figure class=\"sheet\"><img src=\"{}\" alt=\"contact sheet of {}\" style=\"max-width:100%\"><figcaption>{} ({}): frames with each track's box, id and probability (red once decided) and the truth's boxes (dashed), then every track's probability over time with τ, the onset window (green) and the decisions (red)</figcaption></figure>",
                escape(sheet),
                escape(&scenario.name),
                escape(&scenario.name),
                if scenario.passed { "passed" } else { "failed" }
            );
        }
    }
}

/// Every failing case: its reasons, its trace and its probability over time.
fn failing_cases(body: &mut String, report: &Report) {
    let failing: Vec<_> = report.scenarios.iter().filter(|s| !s.passed).collect();
    let _ = writeln!(body, "<h2>Failing cases ({})</h2>", failing.len());
    for (index, scenario) in failing.iter().enumerate() {
        let _ = writeln!(
            body,
            "<div class=\"case\" id=\"case-{index}\"><h3>{}</h3><ul>{}</ul><p>{}</p>",
            escape(&scenario.name),
            scenario
                .reasons
                .iter()
                .map(|r| format!("<li>{}</li>", escape(r)))
                .collect::<String>(),
            scenario.trace.as_ref().map_or(
                "no trace kept (run with --report or --record)".to_owned(),
                |t| format!(
                    "trace: <a class=\"trace\" href=\"{}\">{}</a> (open it in Foxglove Studio with foxglove/hri-bench.json)",
                    escape(t),
                    escape(t)
                )
            )
        );
        body.push_str(&probability_plot(report, scenario));
        body.push_str("</div>\n");
    }
}

/// Each person's probability over time, aligned to the first intending person's onset (or to
/// the case start), with τ.
fn probability_plot(report: &Report, scenario: &crate::reporting::score::ScenarioScore) -> String {
    const COLORS: [&str; 4] = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"];
    let origin = scenario
        .people
        .iter()
        .find_map(|p| p.onset_s)
        .unwrap_or(0.0);
    let names: Vec<String> = scenario
        .people
        .iter()
        .map(|p| {
            format!(
                "person {}{}",
                p.id,
                if p.intends { " (intends)" } else { "" }
            )
        })
        .collect();
    let mut series: Vec<Series<'_>> = Vec::new();
    let mut x_range = (f64::INFINITY, f64::NEG_INFINITY);
    for (i, frames) in scenario.traces.iter().enumerate() {
        let points: Vec<(f64, f64)> = frames
            .times
            .iter()
            .zip(&frames.probabilities)
            .filter_map(|(t, p)| p.map(|p| (t - origin, p)))
            .collect();
        for t in &frames.times {
            x_range = (x_range.0.min(t - origin), x_range.1.max(t - origin));
        }
        series.push(Series {
            name: names.get(i).map_or("person", String::as_str),
            color: COLORS[i % COLORS.len()],
            points,
            markers: false,
            band: Vec::new(),
        });
    }
    if !x_range.0.is_finite() {
        return "<p>no frames recorded for this case</p>\n".to_owned();
    }
    let tau = format!("τ = {}", report.rule.tau);
    series.push(Series {
        name: &tau,
        color: "#888888",
        points: vec![(x_range.0, report.rule.tau), (x_range.1, report.rule.tau)],
        markers: false,
        band: Vec::new(),
    });
    let svg = line_chart(
        &format!(
            "{}: P(intent) of each person's track, 0 = truth onset",
            scenario.name
        ),
        "time from onset, s",
        "P(intent)",
        &series,
        x_range,
        (0.0, 1.0),
    );
    svg.replacen("<svg ", "<svg class=\"plot probability\" ", 1)
}

/// The page of a comparison.
#[must_use]
pub fn comparison(c: &Comparison) -> String {
    let mut body = String::new();
    let _ = writeln!(
        body,
        "<h1>hri-bench compare: {}</h1>\n<p>baseline <code>{}</code> · new <code>{}</code> · {} paired cases · verdict: <span class=\"{}\">{}</span></p>",
        escape(&c.new.suite),
        escape(&c.baseline.model),
        escape(&c.new.model),
        c.paired,
        if c.regressed { "fail" } else { "pass" },
        if c.regressed {
            "REGRESSED"
        } else {
            "no significant regression"
        }
    );
    body.push_str("<table id=\"metrics\"><tr><th>group</th><th>metric</th><th>baseline</th><th>new</th><th>new − baseline [95 % paired bootstrap]</th><th>allowed</th><th>verdict</th></tr>\n");
    for group in std::iter::once(&c.suite).chain(&c.scripts) {
        for m in &group.metrics {
            let _ = writeln!(
                body,
                "<tr><td>{} ({} cases)</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"{}\">{}</td></tr>",
                escape(&group.name),
                group.cases,
                m.metric,
                m.baseline.map_or("–".to_owned(), |v| format!("{v:.3}")),
                m.new.map_or("–".to_owned(), |v| format!("{v:.3}")),
                m.difference.map_or("–".to_owned(), |d| format!(
                    "{:+.3} [{:+.3}, {:+.3}]",
                    d.value, d.low, d.high
                )),
                m.threshold,
                if m.verdict == Verdict::Regressed {
                    "fail"
                } else {
                    "pass"
                },
                m.verdict
            );
        }
    }
    body.push_str("</table>\n");
    // The suite's detection rate on each side, as bars.
    let rate = |v: Option<f64>| {
        v.map(|v| Estimate {
            value: v,
            low: v,
            high: v,
        })
    };
    let detection = &c.suite.metrics[0];
    body.push_str(&bars_with_intervals(
        "Detection rate, baseline and new",
        &[
            ("baseline".to_owned(), rate(detection.baseline)),
            ("new".to_owned(), rate(detection.new)),
        ],
    ));
    for (title, list) in [
        ("Newly failing", &c.newly_failing),
        ("Newly passing", &c.newly_passing),
        ("Not paired", &c.unpaired),
    ] {
        let _ = writeln!(
            body,
            "<h2>{title} ({})</h2><p>{}</p>",
            list.len(),
            escape(&list.join(", "))
        );
    }
    page("hri-bench compare", &body)
}
