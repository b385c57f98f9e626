//! Threshold tuning on recorded probability traces: every (τ, k_run, window) setting scored
//! for detection rate, onset latency, false alarms per minute and the paper's frame- and
//! sequence-level metrics; the Pareto front of latency against false alarms; a recommended
//! setting under a constraint; SVG plots and an HTML report. Nothing here reruns a network.

use std::fmt::Write as _;

use hri_intent::metrics::{Confusion, SequenceRule, roc_curve, sequence_windows};
use serde::{Deserialize, Serialize};

/// One person's recorded trace in one scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PersonTrace {
    /// Scenario case name.
    pub scenario: String,
    /// Person id.
    pub person: u32,
    /// Whether the script gives the person an intent.
    pub intends: bool,
    /// Frame of the truth onset (index into the trace).
    pub onset_frame: Option<usize>,
    /// Seconds per frame.
    pub frame_period: f64,
    /// Truth label per frame.
    pub labels: Vec<u8>,
    /// Intent probability per frame (0 where the person had no track).
    pub probabilities: Vec<f64>,
}

/// One setting of the decision rule.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Setting {
    /// τ.
    pub tau: f64,
    /// Consecutive frames ≥ τ.
    pub k_run: usize,
    /// Sequence window, frames.
    pub window: usize,
}

/// What a setting achieves over the traces.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// The setting.
    pub setting: Setting,
    /// Detected / people with intent (`None` without any).
    pub detection_rate: Option<f64>,
    /// Median signed onset latency of detections, s.
    pub median_latency_s: Option<f64>,
    /// 90th percentile, s.
    pub p90_latency_s: Option<f64>,
    /// Decisions on people without intent per minute of traces.
    pub false_alarms_per_min: f64,
    /// Frame-level macro-F1 at τ.
    pub frame_macro_f1: f64,
    /// Frame-level balanced accuracy at τ.
    pub frame_balanced_accuracy: f64,
    /// Sequence-level macro-F1 (windows ≥ 7 positive frames, predicted by the k_run rule).
    pub sequence_macro_f1: f64,
    /// Sequence-level balanced accuracy.
    pub sequence_balanced_accuracy: f64,
}

/// First frame at which `k_run` consecutive probabilities are ≥ `tau`.
#[must_use]
pub fn first_decision(probabilities: &[f64], tau: f64, k_run: usize) -> Option<usize> {
    let mut run = 0;
    probabilities.iter().position(|&p| {
        run = if p >= tau { run + 1 } else { 0 };
        run >= k_run.max(1)
    })
}

fn percentile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    // Nearest rank.
    let rank = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    Some(sorted[rank - 1])
}

/// Scores one setting over every trace.
#[must_use]
pub fn evaluate(traces: &[PersonTrace], setting: Setting) -> Evaluation {
    let (mut intending, mut detected, mut false_alarms) = (0usize, 0usize, 0usize);
    let mut latencies = Vec::new();
    let mut minutes = 0.0;
    let (mut labels, mut predictions) = (Vec::new(), Vec::new());
    let (mut window_truth, mut window_predictions) = (Vec::new(), Vec::new());
    let rule = SequenceRule {
        window: setting.window,
        min_positive_frames: hri_intent::features::K_RUN.min(setting.window),
        k_run: setting.k_run.min(setting.window),
    };
    for trace in traces {
        minutes += trace.labels.len() as f64 * trace.frame_period / 60.0;
        let decision = first_decision(&trace.probabilities, setting.tau, setting.k_run);
        if trace.intends {
            intending += 1;
            if let (Some(d), Some(onset)) = (decision, trace.onset_frame) {
                detected += 1;
                latencies.push((d as f64 - onset as f64) * trace.frame_period);
            }
        } else if decision.is_some() {
            false_alarms += 1;
        }
        labels.extend_from_slice(&trace.labels);
        predictions.extend(trace.probabilities.iter().map(|&p| p >= setting.tau));
        if let Ok((truth, scores)) = sequence_windows(&trace.labels, &trace.probabilities, &rule) {
            window_truth.extend(truth);
            window_predictions.extend(scores.iter().map(|&s| s >= setting.tau));
        }
    }
    latencies.sort_by(f64::total_cmp);
    let frame = Confusion::new(&labels, &predictions).unwrap_or_default();
    let sequence = Confusion::new(&window_truth, &window_predictions).unwrap_or_default();
    Evaluation {
        setting,
        detection_rate: (intending > 0).then(|| detected as f64 / intending as f64),
        median_latency_s: percentile(&latencies, 0.5),
        p90_latency_s: percentile(&latencies, 0.9),
        false_alarms_per_min: if minutes > 0.0 {
            false_alarms as f64 / minutes
        } else {
            0.0
        },
        frame_macro_f1: frame.macro_f1(),
        frame_balanced_accuracy: frame.balanced_accuracy(),
        sequence_macro_f1: sequence.macro_f1(),
        sequence_balanced_accuracy: sequence.balanced_accuracy(),
    }
}

/// `a:b:step` (inclusive, rounded to the step) or a single value.
pub fn parse_range(text: &str, what: &str) -> anyhow::Result<Vec<f64>> {
    let parts: Vec<&str> = text.split(':').collect();
    let number = |s: &str| {
        s.trim().parse::<f64>().map_err(|_| {
            anyhow::anyhow!(
                "--{what} {text:?}: {s:?} is not a number (expected a:b:step, a:b or a)"
            )
        })
    };
    let (start, end, step) = match parts.as_slice() {
        [a] => (number(a)?, number(a)?, 1.0),
        [a, b] => (number(a)?, number(b)?, 1.0),
        [a, b, c] => (number(a)?, number(b)?, number(c)?),
        _ => anyhow::bail!("--{what} {text:?}: expected a:b:step, a:b or a"),
    };
    if !(step > 0.0 && start <= end) {
        anyhow::bail!("--{what} {text:?}: expected start <= end and a positive step");
    }
    let count = ((end - start) / step + 1e-9).floor() as usize + 1;
    if count > 10_000 {
        anyhow::bail!("--{what} {text:?}: {count} values, more than 10000");
    }
    Ok((0..count)
        .map(|i| ((start + i as f64 * step) * 1e9).round() / 1e9)
        .collect())
}

/// Settings not dominated in (median latency, false alarms per minute), among those that detect
/// something; sorted by latency.
#[must_use]
pub fn pareto_front(evaluations: &[Evaluation]) -> Vec<Evaluation> {
    let candidates: Vec<&Evaluation> = evaluations
        .iter()
        .filter(|e| e.median_latency_s.is_some())
        .collect();
    let key = |e: &Evaluation| {
        (
            e.median_latency_s.unwrap_or(f64::INFINITY),
            e.false_alarms_per_min,
        )
    };
    let mut front: Vec<Evaluation> = candidates
        .iter()
        .filter(|e| {
            let (l, f) = key(e);
            !candidates.iter().any(|o| {
                let (lo, fo) = key(o);
                lo <= l && fo <= f && (lo < l || fo < f)
            })
        })
        .map(|e| **e)
        .collect();
    front.sort_by(|a, b| {
        key(a)
            .0
            .total_cmp(&key(b).0)
            .then(key(a).1.total_cmp(&key(b).1))
    });
    front.dedup_by(|a, b| key(a) == key(b));
    front
}

/// A user constraint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Constraint {
    /// At most this many false alarms per minute; then most detections, least latency.
    MaxFalseAlarmsPerMin(f64),
    /// Median latency at most this many s; then fewest false alarms, most detections.
    MaxLatency(f64),
}

/// The best setting that satisfies `constraint`, if any.
#[must_use]
pub fn recommend(evaluations: &[Evaluation], constraint: Constraint) -> Option<Evaluation> {
    let detection = |e: &Evaluation| e.detection_rate.unwrap_or(0.0);
    let latency = |e: &Evaluation| e.median_latency_s.unwrap_or(f64::INFINITY);
    let mut ok: Vec<&Evaluation> = evaluations
        .iter()
        .filter(|e| match constraint {
            Constraint::MaxFalseAlarmsPerMin(max) => e.false_alarms_per_min <= max,
            Constraint::MaxLatency(max) => e.median_latency_s.is_some_and(|l| l <= max),
        })
        .collect();
    ok.sort_by(|a, b| match constraint {
        Constraint::MaxFalseAlarmsPerMin(_) => detection(b)
            .total_cmp(&detection(a))
            .then(latency(a).total_cmp(&latency(b)))
            .then(b.setting.k_run.cmp(&a.setting.k_run)),
        Constraint::MaxLatency(_) => a
            .false_alarms_per_min
            .total_cmp(&b.false_alarms_per_min)
            .then(detection(b).total_cmp(&detection(a)))
            .then(latency(a).total_cmp(&latency(b))),
    });
    ok.first().map(|e| **e)
}

/// The detector config snippet (`run --detector FILE` and `node intent --detector FILE` read it).
#[must_use]
pub fn config_snippet(best: &Evaluation, why: &str) -> String {
    format!(
        "# hri-bench detector settings, chosen by `hri-bench tune` ({why})\n[detector]\ntau = {}\nk_run = {}\nwindow = {}\n",
        best.setting.tau, best.setting.k_run, best.setting.window
    )
}

/// The detector section of a config file.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectorFile {
    /// Settings.
    pub detector: DetectorSection,
}

/// `[detector]`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectorSection {
    /// τ.
    pub tau: f64,
    /// k_run.
    pub k_run: usize,
    /// Window.
    #[serde(default = "default_window")]
    pub window: usize,
}

fn default_window() -> usize {
    hri_intent::features::WINDOW
}

/// Reads a detector config snippet.
pub fn read_detector(path: &std::path::Path) -> anyhow::Result<hri_intent::DetectorConfig> {
    let text =
        std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let file: DetectorFile = toml::from_str(&text).map_err(|e| {
        let (line, column) = e
            .span()
            .map(|s| {
                let before = &text[..s.start.min(text.len())];
                (
                    before.matches('\n').count() + 1,
                    before.rsplit('\n').next().map_or(0, str::len) + 1,
                )
            })
            .unwrap_or((1, 1));
        anyhow::anyhow!("{}:{line}:{column}: {}", path.display(), e.message().trim())
    })?;
    let config = hri_intent::DetectorConfig {
        tau: file.detector.tau,
        k_run: file.detector.k_run,
        window: file.detector.window,
    };
    config
        .validate()
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    Ok(config)
}

// --- Plots (SVG) ------------------------------------------------------------------------------

/// A line series for [`line_chart`].
pub struct Series<'a> {
    /// Legend.
    pub name: &'a str,
    /// Colour (CSS).
    pub color: &'a str,
    /// Points.
    pub points: Vec<(f64, f64)>,
    /// Draw markers instead of a line.
    pub markers: bool,
    /// Optional band (x, low, high) drawn under the line.
    pub band: Vec<(f64, f64, f64)>,
}

/// A self-contained SVG line chart with axes, ticks, labels and a legend.
#[must_use]
pub fn line_chart(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series<'_>],
    x_range: (f64, f64),
    y_range: (f64, f64),
) -> String {
    let (w, h, left, right, top, bottom) = (640.0, 420.0, 64.0, 20.0, 36.0, 52.0);
    let (x0, x1) = x_range;
    let (y0, y1) = y_range;
    let sx = |x: f64| left + (x - x0) / (x1 - x0).max(1e-12) * (w - left - right);
    let sy = |y: f64| h - bottom - (y - y0) / (y1 - y0).max(1e-12) * (h - top - bottom);
    let mut svg = String::new();
    let _ = write!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = write!(
        svg,
        r#"<rect width="{w}" height="{h}" fill="white"/><text x="{}" y="22" text-anchor="middle" font-size="15">{}</text>"#,
        w / 2.0,
        escape(title)
    );
    for i in 0..=5 {
        let fx = x0 + (x1 - x0) * i as f64 / 5.0;
        let fy = y0 + (y1 - y0) * i as f64 / 5.0;
        let _ = write!(
            svg,
            r##"<line x1="{0}" y1="{1}" x2="{0}" y2="{2}" stroke="#e5e5e5"/><text x="{0}" y="{3}" text-anchor="middle">{4}</text>"##,
            sx(fx),
            top,
            h - bottom,
            h - bottom + 16.0,
            tick(fx)
        );
        let _ = write!(
            svg,
            r##"<line x1="{0}" y1="{1}" x2="{2}" y2="{1}" stroke="#e5e5e5"/><text x="{3}" y="{4}" text-anchor="end">{5}</text>"##,
            left,
            sy(fy),
            w - right,
            left - 6.0,
            sy(fy) + 4.0,
            tick(fy)
        );
    }
    let _ = write!(
        svg,
        r##"<rect x="{left}" y="{top}" width="{}" height="{}" fill="none" stroke="#333"/>"##,
        w - left - right,
        h - top - bottom
    );
    let _ = write!(
        svg,
        r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
        (left + w - right) / 2.0,
        h - 12.0,
        escape(x_label)
    );
    let _ = write!(
        svg,
        r#"<text transform="translate(16 {}) rotate(-90)" text-anchor="middle">{}</text>"#,
        (top + h - bottom) / 2.0,
        escape(y_label)
    );
    for (i, s) in series.iter().enumerate() {
        if !s.band.is_empty() {
            let mut path = String::new();
            for (x, _, hi) in &s.band {
                let _ = write!(path, "{:.1},{:.1} ", sx(*x), sy(*hi));
            }
            for (x, lo, _) in s.band.iter().rev() {
                let _ = write!(path, "{:.1},{:.1} ", sx(*x), sy(*lo));
            }
            let _ = write!(
                svg,
                r#"<polygon points="{path}" fill="{}" fill-opacity="0.2" stroke="none"/>"#,
                s.color
            );
        }
        // A line needs two points; a single point is drawn as a marker.
        if s.markers || s.points.len() < 2 {
            for (x, y) in &s.points {
                let _ = write!(
                    svg,
                    r#"<circle cx="{:.1}" cy="{:.1}" r="3" fill="{}"/>"#,
                    sx(*x),
                    sy(*y),
                    s.color
                );
            }
        } else {
            let points: String = s
                .points
                .iter()
                .map(|(x, y)| format!("{:.1},{:.1} ", sx(*x), sy(*y)))
                .collect();
            let _ = write!(
                svg,
                r#"<polyline points="{points}" fill="none" stroke="{}" stroke-width="2"/>"#,
                s.color
            );
        }
        let ly = top + 14.0 + 16.0 * i as f64;
        let _ = write!(
            svg,
            r#"<rect x="{}" y="{}" width="12" height="4" fill="{}"/><text x="{}" y="{}">{}</text>"#,
            left + 12.0,
            ly - 4.0,
            s.color,
            left + 30.0,
            ly + 1.0,
            escape(s.name)
        );
    }
    svg.push_str("</svg>\n");
    svg
}

/// Rasterises an SVG chart to PNG (text in the system's sans-serif font; the setup installs
/// DejaVu).
pub fn svg_to_png(svg: &str, path: &std::path::Path) -> anyhow::Result<()> {
    let mut options = resvg::usvg::Options::default();
    options.fontdb_mut().load_system_fonts();
    options.fontdb_mut().set_sans_serif_family("DejaVu Sans");
    options.font_family = "DejaVu Sans".to_owned();
    let tree = resvg::usvg::Tree::from_str(svg, &options)
        .map_err(|e| anyhow::anyhow!("{}: bad SVG: {e}", path.display()))?;
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| anyhow::anyhow!("{}: empty chart", path.display()))?;
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    let png = pixmap
        .encode_png()
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    std::fs::write(path, png).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

fn tick(v: f64) -> String {
    if v.abs() >= 100.0 || v == v.round() {
        format!("{v:.0}")
    } else {
        format!("{v:.2}")
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// (false positive rate, true positive rate) points of a curve.
pub type Curve = Vec<(f64, f64)>;

/// ROC points (FPR, TPR) of the frame level and the sequence level for one window/k_run.
#[must_use]
pub fn roc_points(traces: &[PersonTrace], window: usize, k_run: usize) -> (Curve, Curve) {
    let (mut labels, mut scores) = (Vec::new(), Vec::new());
    let (mut window_truth, mut window_scores) = (Vec::new(), Vec::new());
    let rule = SequenceRule {
        window,
        min_positive_frames: hri_intent::features::K_RUN.min(window),
        k_run: k_run.min(window),
    };
    for t in traces {
        labels.extend_from_slice(&t.labels);
        scores.extend_from_slice(&t.probabilities);
        if let Ok((truth, s)) = sequence_windows(&t.labels, &t.probabilities, &rule) {
            window_truth.extend(truth);
            window_scores.extend(s.into_iter().map(|v| if v.is_finite() { v } else { 0.0 }));
        }
    }
    let curve = |l: &[u8], s: &[f64]| {
        roc_curve(l, s)
            .map(|c| c.into_iter().map(|(_, fpr, tpr)| (fpr, tpr)).collect())
            .unwrap_or_default()
    };
    (
        curve(&labels, &scores),
        curve(&window_truth, &window_scores),
    )
}

/// Median and quartiles of the probability at each offset from the onset (frames), over the
/// traces of people with intent: the paper's "aligned at onset" figure.
#[must_use]
pub fn aligned_at_onset(
    traces: &[PersonTrace],
    before: usize,
    after: usize,
) -> Vec<(f64, f64, f64, f64)> {
    let mut out = Vec::new();
    let period = traces.first().map_or(1.0, |t| t.frame_period);
    for offset in -(before as i64)..=(after as i64) {
        let mut values: Vec<f64> = traces
            .iter()
            .filter_map(|t| {
                let onset = t.onset_frame? as i64;
                let i = onset + offset;
                (i >= 0)
                    .then(|| t.probabilities.get(i as usize).copied())
                    .flatten()
            })
            .collect();
        if values.is_empty() {
            continue;
        }
        values.sort_by(f64::total_cmp);
        let q = |p: f64| percentile(&values, p).unwrap_or(0.0);
        out.push((offset as f64 * period, q(0.25), q(0.5), q(0.75)));
    }
    out
}

/// Frame-level precision and recall at each τ.
#[must_use]
pub fn precision_recall(traces: &[PersonTrace], taus: &[f64]) -> Vec<(f64, f64, f64)> {
    let labels: Vec<u8> = traces
        .iter()
        .flat_map(|t| t.labels.iter().copied())
        .collect();
    let probabilities: Vec<f64> = traces
        .iter()
        .flat_map(|t| t.probabilities.iter().copied())
        .collect();
    taus.iter()
        .map(|&tau| {
            let predictions: Vec<bool> = probabilities.iter().map(|&p| p >= tau).collect();
            let c = Confusion::new(&labels, &predictions).unwrap_or_default();
            (tau, c.precision(), c.recall())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// Two people with intent (onsets at frames 10 and 5) and one without, 0.1 s per frame.
    fn constructed() -> Vec<PersonTrace> {
        let ramp = |onset: usize, rise: usize, len: usize| -> (Vec<u8>, Vec<f64>) {
            let labels = (0..len).map(|i| u8::from(i >= onset)).collect();
            let probs = (0..len)
                .map(|i| if i >= onset + rise { 0.9 } else { 0.2 })
                .collect();
            (labels, probs)
        };
        let (l0, p0) = ramp(10, 3, 40); // p ≥ 0.5 from frame 13
        let (l1, p1) = ramp(5, 8, 40); // from frame 13 as well
        let mut p2 = vec![0.1; 40];
        for p in &mut p2[20..24] {
            *p = 0.8; // a 4-frame blip: an alarm only for k_run <= 4
        }
        vec![
            PersonTrace {
                scenario: "a".into(),
                person: 0,
                intends: true,
                onset_frame: Some(10),
                frame_period: 0.1,
                labels: l0,
                probabilities: p0,
            },
            PersonTrace {
                scenario: "b".into(),
                person: 0,
                intends: true,
                onset_frame: Some(5),
                frame_period: 0.1,
                labels: l1,
                probabilities: p1,
            },
            PersonTrace {
                scenario: "c".into(),
                person: 0,
                intends: false,
                onset_frame: None,
                frame_period: 0.1,
                labels: vec![0; 40],
                probabilities: p2,
            },
        ]
    }

    #[test]
    fn sweep_metrics_match_hand_computed_values() {
        let traces = constructed();
        // k_run = 3: decisions at frame 15 for both (13 + 3 − 1): latencies 0.5 s and 1.0 s;
        // the blip (4 frames) is a false alarm; 12 s of traces in all → 5 per minute.
        let e = evaluate(
            &traces,
            Setting {
                tau: 0.5,
                k_run: 3,
                window: 15,
            },
        );
        assert_eq!(e.detection_rate, Some(1.0));
        assert!((e.median_latency_s.unwrap() - 0.5).abs() < 1e-9);
        assert!((e.p90_latency_s.unwrap() - 1.0).abs() < 1e-9);
        assert!((e.false_alarms_per_min - 5.0).abs() < 1e-9);
        // Frames: positives = 30 + 35 = 65; predicted positive = 27 + 27 + 4 = 58, of which
        // tp = 54, fp = 4; negatives = 10 + 5 + 40 = 55 → tn = 51, fn = 11.
        let (tp, fp, tn, fn_) = (54.0, 4.0, 51.0, 11.0);
        let balanced = (tp / (tp + fn_) + tn / (tn + fp)) / 2.0;
        assert!(
            (e.frame_balanced_accuracy - balanced).abs() < 1e-9,
            "{}",
            e.frame_balanced_accuracy
        );
        let f1 = |tp: f64, fp: f64, fn_: f64| 2.0 * tp / (2.0 * tp + fp + fn_);
        assert!((e.frame_macro_f1 - (f1(tp, fp, fn_) + f1(tn, fn_, fp)) / 2.0).abs() < 1e-9);
        // k_run = 5: the blip no longer alarms; decisions at frame 17.
        let e = evaluate(
            &traces,
            Setting {
                tau: 0.5,
                k_run: 5,
                window: 15,
            },
        );
        assert_eq!(e.false_alarms_per_min, 0.0);
        assert!((e.median_latency_s.unwrap() - 0.7).abs() < 1e-9);
        // τ above every probability: nothing detected.
        let e = evaluate(
            &traces,
            Setting {
                tau: 0.95,
                k_run: 1,
                window: 15,
            },
        );
        assert_eq!(e.detection_rate, Some(0.0));
        assert_eq!(e.median_latency_s, None);
    }

    #[test]
    fn the_recommendation_satisfies_its_constraint_and_lies_on_the_front() {
        let traces = constructed();
        let mut all = Vec::new();
        for tau in parse_range("0.3:0.95:0.05", "tau").unwrap() {
            for k in 1..=15 {
                all.push(evaluate(
                    &traces,
                    Setting {
                        tau,
                        k_run: k,
                        window: 15,
                    },
                ));
            }
        }
        assert_eq!(all.len(), 14 * 15);
        let best = recommend(&all, Constraint::MaxFalseAlarmsPerMin(0.1)).unwrap();
        assert!(best.false_alarms_per_min <= 0.1);
        assert_eq!(best.detection_rate, Some(1.0));
        // The 4-frame blip at 0.8 is suppressed either by k_run ≥ 5 or by τ above 0.8.
        assert!(
            best.setting.k_run >= 5 || best.setting.tau > 0.8,
            "{best:?}"
        );
        let fast = recommend(&all, Constraint::MaxLatency(0.5)).unwrap();
        assert!(fast.median_latency_s.unwrap() <= 0.5);
        let front = pareto_front(&all);
        assert!(!front.is_empty());
        for a in &front {
            for b in &front {
                let dominated = b.median_latency_s <= a.median_latency_s
                    && b.false_alarms_per_min <= a.false_alarms_per_min
                    && (b.median_latency_s < a.median_latency_s
                        || b.false_alarms_per_min < a.false_alarms_per_min);
                assert!(!dominated);
            }
        }
        let snippet = config_snippet(&best, "test");
        let path = std::env::temp_dir().join(format!("detector-{}.toml", std::process::id()));
        std::fs::write(&path, snippet).unwrap();
        let read = read_detector(&path).unwrap();
        assert_eq!(
            (read.tau, read.k_run),
            (best.setting.tau, best.setting.k_run)
        );
    }

    #[test]
    fn ranges_parse_and_bad_ones_are_refused() {
        assert_eq!(parse_range("1:3", "k-run").unwrap(), vec![1.0, 2.0, 3.0]);
        assert_eq!(
            parse_range("0.3:0.4:0.05", "tau").unwrap(),
            vec![0.3, 0.35, 0.4]
        );
        assert!(parse_range("0.9:0.1:0.1", "tau").is_err());
        assert!(parse_range("a:b", "tau").is_err());
    }

    #[test]
    fn charts_are_svg_with_their_labels() {
        let traces = constructed();
        let (frame, _) = roc_points(&traces, 15, 7);
        let svg = line_chart(
            "ROC",
            "FPR",
            "TPR",
            &[Series {
                name: "frame",
                color: "#1f77b4",
                points: frame,
                markers: false,
                band: vec![],
            }],
            (0.0, 1.0),
            (0.0, 1.0),
        );
        assert!(svg.starts_with("<svg") && svg.contains("polyline") && svg.contains(">FPR<"));
        let png = std::env::temp_dir().join(format!("roc-{}.png", std::process::id()));
        svg_to_png(&svg, &png).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(bytes.len() > 2000, "{} bytes", bytes.len());
        let aligned = aligned_at_onset(&traces, 5, 10);
        assert_eq!(aligned.len(), 16);
        assert!((aligned[5].2 - 0.2).abs() < 1e-9, "{aligned:?}");
    }
}
