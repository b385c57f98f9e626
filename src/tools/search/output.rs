//! A search's summary: `summary.json`, the coverage map (`coverage.png`, `.svg`: every
//! sample over two parameters, coloured by margin) and `index.html`.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{Error, Result};
use crate::reporting::plot::{Series, escape, line_chart, svg_to_png};
use crate::reporting::stats::interval;

use super::{SearchOutcome, Space};

/// The coverage map's axes: two parameter indices (the second `None` for a one-parameter
/// target, whose map puts the margin on the vertical axis).
pub(super) fn axes(space: &Space, named: Option<&[String; 2]>) -> Result<(usize, Option<usize>)> {
    match named {
        Some([x, y]) => Ok((space.axis(x)?, Some(space.axis(y)?))),
        None if space.dim() >= 2 => Ok((0, Some(1))),
        None => Ok((0, None)),
    }
}

/// Margin bands of the map, lowest first: (upper bound, legend, colour).
const BANDS: [(f64, &str, &str); 5] = [
    (-0.2, "margin < -0.2 (failed)", "#b2182b"),
    (0.0, "-0.2 to 0 (failed)", "#ef8a62"),
    (0.1, "0 to 0.1", "#fddbc7"),
    (0.3, "0.1 to 0.3", "#67a9cf"),
    (f64::INFINITY, "> 0.3", "#2166ac"),
];

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (low, high) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
        (l.min(v), h.max(v))
    });
    if !low.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((high - low) * 0.05).max(1e-3);
    (low - pad, high + pad)
}

/// The coverage map as SVG.
fn coverage_svg(space: &Space, outcome: &SearchOutcome, (x, y): (usize, Option<usize>)) -> String {
    let scored: Vec<(f64, f64, f64, usize)> = outcome
        .samples
        .iter()
        .filter_map(|s| {
            let margin = s.oracle.as_ref()?.margin;
            let vertical = y.map_or(margin, |y| s.values[y]);
            Some((s.values[x], vertical, margin, s.index))
        })
        .collect();
    let mut series: Vec<Series<'_>> = Vec::new();
    let mut lower = f64::NEG_INFINITY;
    for (upper, name, color) in BANDS {
        let points: Vec<(f64, f64)> = scored
            .iter()
            .filter(|(_, _, m, _)| *m >= lower && *m < upper)
            .map(|(a, b, _, _)| (*a, *b))
            .collect();
        lower = upper;
        if !points.is_empty() {
            series.push(Series {
                name,
                color,
                points,
                markers: true,
                band: Vec::new(),
            });
        }
    }
    let confirmed: Vec<(f64, f64)> = outcome
        .confirmations
        .iter()
        .filter(|c| c.failed)
        .filter_map(|c| scored.iter().find(|s| s.3 == c.index))
        .map(|(a, b, _, _)| (*a, *b))
        .collect();
    if !confirmed.is_empty() {
        series.push(Series {
            name: "confirmed with full perception",
            color: "#000000",
            points: confirmed,
            markers: true,
            band: Vec::new(),
        });
    }
    let x_name = &space.parameters[x].name;
    let y_name = y.map_or("oracle margin", |y| space.parameters[y].name.as_str());
    line_chart(
        &format!(
            "{} samples of {} by oracle margin ({})",
            scored.len(),
            space.name,
            outcome.settings.method.as_str()
        ),
        x_name,
        y_name,
        &series,
        range(scored.iter().map(|s| s.0)),
        range(scored.iter().map(|s| s.1)),
    )
}

/// Writes `summary.json`, `coverage.svg`, `coverage.png` and `index.html` into `out`.
pub(super) fn write(
    out: &Path,
    space: &Space,
    outcome: &SearchOutcome,
    axes: (usize, Option<usize>),
) -> Result<()> {
    let summary = out.join("summary.json");
    let json =
        serde_json::to_vec_pretty(outcome).map_err(|e| Error::bad_file(&summary, e.to_string()))?;
    crate::error::write(&summary, json)?;
    let svg = coverage_svg(space, outcome, axes);
    crate::error::write(&out.join("coverage.svg"), svg.as_bytes())?;
    svg_to_png(&svg, &out.join("coverage.png"))?;
    crate::error::write(&out.join("index.html"), html(space, outcome).as_bytes())
}

fn html(space: &Space, outcome: &SearchOutcome) -> String {
    let settings = &outcome.settings;
    let mut page = String::new();
    let _ = write!(
        page,
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>search: {name}</title>\
         <style>body{{font-family:sans-serif;max-width:70em;margin:2em auto}}\
         td,th{{padding:2px 8px;text-align:left;vertical-align:top}}\
         tr:nth-child(even){{background:#f4f4f4}}</style></head><body>\
         <h1>Failures of {model} on {name}</h1>\
         <p>{n} samples of <code>{target}</code> ({dim} distributions), method <b>{method}</b>, \
         seed {seed}, τ {tau}, k_run {k_run}; oracle streams first (noise {noise}), the lowest \
         margins confirmed with full perception.</p>",
        name = escape(&space.name),
        model = escape(&settings.model),
        n = outcome.samples.len(),
        target = escape(&settings.target),
        dim = space.dim(),
        method = settings.method.as_str(),
        seed = settings.seed,
        tau = settings.rule.tau,
        k_run = settings.rule.k_run,
        noise = settings.noise,
    );
    let (failures, scorable) = outcome.uniform_counts;
    let unscorable = outcome
        .samples
        .iter()
        .filter(|s| !s.unscorable.is_empty())
        .count();
    let _ = write!(
        page,
        "<p>Failure rate on oracle streams over the uniform phase: <b>{}</b> ({failures} of \
         {scorable} scorable samples; Wilson 95 %). First oracle failure: sample {}. \
         Unscorable samples (cannot judge a detector, listed in samples.jsonl): {unscorable}.</p>\
         <img src=\"coverage.png\" alt=\"coverage map\">",
        interval(&outcome.failure_rate, 1.0, 3),
        outcome
            .first_failure
            .map_or("none".to_owned(), |i| i.to_string()),
    );
    page.push_str(
        "<h2>Confirmed with full perception</h2><table><tr><th>sample</th><th>verdict</th>\
         <th>margin (full / oracle)</th><th>why</th><th>parameters</th><th>files</th></tr>",
    );
    for confirmation in &outcome.confirmations {
        let Some(sample) = outcome
            .samples
            .iter()
            .find(|s| s.index == confirmation.index)
        else {
            continue;
        };
        let parameters: Vec<String> = space
            .parameters
            .iter()
            .zip(&sample.values)
            .map(|(p, v)| format!("{} = {v:.3}", escape(&p.name)))
            .collect();
        let mut files = format!("<a href=\"{0}\">{0}</a>", escape(&sample.file));
        for link in [&confirmation.file, &confirmation.trace]
            .into_iter()
            .flatten()
        {
            let _ = write!(files, "<br><a href=\"{0}\">{0}</a>", escape(link));
        }
        let _ = write!(
            page,
            "<tr><td>{}</td><td>{}</td><td>{:.3} / {:.3}</td><td>{}</td><td>{}</td><td>{files}</td></tr>",
            sample.index,
            if confirmation.failed {
                "<b>fails</b>"
            } else {
                "passes (oracle only)"
            },
            confirmation.full.margin,
            sample.rank_margin(),
            escape(&confirmation.full.reasons.join("; ")),
            parameters.join("<br>"),
        );
    }
    page.push_str(
        "</table><p>Each kept file fails again when run: <code>hri-bench run FILE</code>; \
        add it to a suite with <code>hri-bench suite add FILE SUITE/</code>.</p></body></html>\n",
    );
    page
}
