//! Threshold tuning on recorded probability traces: every (τ, k_run, window) setting scored
//! for detection rate, onset latency, false alarms per minute and the paper's frame- and
//! sequence-level metrics; the Pareto front of latency against false alarms; a recommended
//! setting under a constraint; SVG plots and an HTML report ([`write_report`]). The traces are
//! recorded once per model ([`person_traces`]); nothing in the sweep reruns a network.

mod detector_file;
mod report;
mod traces;

pub use detector_file::{DetectorFile, config_snippet, detector_config, read_detector};
pub use report::{TuneOptions, TuneOutcome, write_report};
pub use traces::{TraceSource, person_traces};

use hri_intent::metrics::{Confusion, SequenceRule, roc_curve, sequence_windows};
use hri_intent::{DetectorConfig, OnlineDetector, warm_up};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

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
    /// Intent probability per frame: `None` where the person had no track, or their track
    /// was in its warm-up ([`hri_intent::warm_up`]).
    pub probabilities: Vec<Option<f64>>,
}

impl PersonTrace {
    /// The frames with a probability: `(labels, probabilities)`.
    #[must_use]
    pub fn scored(&self) -> (Vec<u8>, Vec<f64>) {
        warm_up::scored(&self.labels, &self.probabilities)
    }
}

/// What a setting achieves over the traces.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// The setting.
    pub setting: DetectorConfig,
    /// Detected / people with intent (`None` without any).
    pub detection_rate: Option<f64>,
    /// Median signed onset latency of detections, s.
    pub median_latency_s: Option<f64>,
    /// 90th percentile, s.
    pub p90_latency_s: Option<f64>,
    /// Decisions on people without intent (every one) per minute of traces.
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

/// Every frame at which the intent node's detector ([`OnlineDetector`]) starts deciding on
/// `probabilities` under `setting` (each rising edge: every decision counts).
fn decisions(probabilities: &[Option<f64>], setting: DetectorConfig) -> Vec<usize> {
    let config = DetectorConfig {
        tau: setting.tau,
        k_run: setting.k_run,
        window: setting.window.max(setting.k_run),
    };
    OnlineDetector::rising_edges(config, probabilities).unwrap_or_default()
}

/// The `q` quantile of sorted values by nearest rank.
pub(crate) fn percentile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    // Nearest rank.
    let rank = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    Some(sorted[rank - 1])
}

/// Scores one setting over every trace.
#[must_use]
pub fn evaluate(traces: &[PersonTrace], setting: DetectorConfig) -> Evaluation {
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
        let edges = decisions(&trace.probabilities, setting);
        if trace.intends {
            intending += 1;
            if let (Some(&d), Some(onset)) = (edges.first(), trace.onset_frame) {
                detected += 1;
                latencies.push((d as f64 - onset as f64) * trace.frame_period);
            }
        } else {
            false_alarms += edges.len();
        }
        let (scored_labels, scored) = trace.scored();
        predictions.extend(scored.iter().map(|&p| p >= setting.tau));
        let windows = sequence_windows(&scored_labels, &scored, &rule);
        labels.extend(scored_labels);
        if let Ok((truth, scores)) = windows {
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
pub fn parse_range(text: &str, what: &str) -> Result<Vec<f64>> {
    let option = format!("--{what} {text:?}");
    let parts: Vec<&str> = text.split(':').collect();
    let number = |s: &str| {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                Error::invalid(
                    &option,
                    format!("{s:?} is not a number (expected a:b:step, a:b or a)"),
                )
            })
    };
    let (start, end, step) = match parts.as_slice() {
        [a] => (number(a)?, number(a)?, 1.0),
        [a, b] => (number(a)?, number(b)?, 1.0),
        [a, b, c] => (number(a)?, number(b)?, number(c)?),
        _ => return Err(Error::invalid(&option, "expected a:b:step, a:b or a")),
    };
    if !(step > 0.0 && start <= end) {
        return Err(Error::invalid(
            &option,
            "expected start <= end and a positive step",
        ));
    }
    let count = ((end - start) / step + 1e-9).floor() as usize + 1;
    if count > 10_000 {
        return Err(Error::invalid(
            &option,
            format!("{count} values, more than 10000"),
        ));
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
        let (l, p) = t.scored();
        let windows = sequence_windows(&l, &p, &rule);
        labels.extend(l);
        scores.extend(p);
        if let Ok((truth, s)) = windows {
            window_truth.extend(truth);
            window_scores.extend(s.into_iter().map(|v| if v.is_finite() { v } else { 0.0 }));
        }
    }
    let curve = |l: &[u8], s: &[f64]| {
        roc_curve(l, s)
            .map(|c| c.into_iter().map(|(fpr, tpr, _)| (fpr, tpr)).collect())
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
                    .then(|| t.probabilities.get(i as usize).copied().flatten())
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
    let (mut labels, mut probabilities) = (Vec::new(), Vec::new());
    for trace in traces {
        let (l, p) = trace.scored();
        labels.extend(l);
        probabilities.extend(p);
    }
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

    /// The ROC curves are (false positive rate, true positive rate) from (0, 0) to (1, 1):
    /// they once plotted the threshold (+∞ first) as the true positive rate.
    #[test]
    fn roc_points_lie_in_the_unit_square_from_corner_to_corner() {
        let (frame, sequence) = roc_points(&constructed(), 15, 7);
        for curve in [&frame, &sequence] {
            assert!(curve.len() >= 2, "{curve:?}");
            assert!(
                curve
                    .iter()
                    .all(|&(x, y)| (0.0..=1.0).contains(&x) && (0.0..=1.0).contains(&y)),
                "{curve:?}"
            );
            assert_eq!(curve.first(), Some(&(0.0, 0.0)));
            assert_eq!(curve.last(), Some(&(1.0, 1.0)));
        }
    }

    /// Two people with intent (onsets at frames 10 and 5) and one without, 0.1 s per frame.
    fn constructed() -> Vec<PersonTrace> {
        let ramp = |onset: usize, rise: usize, len: usize| -> (Vec<u8>, Vec<Option<f64>>) {
            let labels = (0..len).map(|i| u8::from(i >= onset)).collect();
            let probs = (0..len)
                .map(|i| Some(if i >= onset + rise { 0.9 } else { 0.2 }))
                .collect();
            (labels, probs)
        };
        let (l0, p0) = ramp(10, 3, 40); // p ≥ 0.5 from frame 13
        let (l1, p1) = ramp(5, 8, 40); // from frame 13 as well
        let mut p2 = vec![Some(0.1); 40];
        for p in &mut p2[20..24] {
            *p = Some(0.8); // a 4-frame blip: an alarm only for k_run <= 4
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
            DetectorConfig {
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
            DetectorConfig {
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
            DetectorConfig {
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
                    DetectorConfig {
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
    fn curves_skip_frames_without_a_probability() {
        let mut traces = constructed();
        let (frame, _) = roc_points(&traces, 15, 7);
        assert!(frame.len() > 2);
        let aligned = aligned_at_onset(&traces, 5, 10);
        assert_eq!(aligned.len(), 16);
        assert!((aligned[5].2 - 0.2).abs() < 1e-9, "{aligned:?}");
        // A gap (no probability) in the middle of a run ends it, as in the intent node: with
        // frame 16 missing, k_run = 5 first holds at frame 21 for person a (17..=21).
        traces[0].probabilities[16] = None;
        let e = evaluate(
            &traces[..1],
            DetectorConfig {
                tau: 0.5,
                k_run: 5,
                window: 15,
            },
        );
        assert!((e.median_latency_s.unwrap() - 1.1).abs() < 1e-9, "{e:?}");
        // And the frame metrics leave it out: 39 frames scored.
        let (l, _) = traces[0].scored();
        assert_eq!(l.len(), 39);
    }
}
