//! Threshold tuning on recorded detector streams: every (τ, k_run, window) setting scored by
//! the scorer `run` uses ([`crate::reporting::score::score_case`]: onset windows, early false
//! alarms, the people decided on) for cases passed, detection rate, onset latency and false
//! alarms per minute, with the paper's frame- and sequence-level metrics; the Pareto front of
//! latency against false alarms; a recommended setting under a constraint, with a word when
//! it lies on the grid's edge; SVG plots and an HTML report ([`write_report`]). The streams
//! are recorded once per model ([`case_streams`]); nothing in the sweep reruns a network, and
//! a setting's verdicts are those `replay` gives with it on the same trace ([`verify_replay`]).

mod detector_file;
mod report;
mod traces;
mod verify;

pub use detector_file::{DetectorFile, config_snippet, detector_config, read_detector};
pub use report::{TuneOptions, TuneOutcome, write_report};
pub use traces::{CaseStream, StreamFrame, StreamTrack, TraceSource, case_streams, trace_streams};
pub use verify::{Mismatch, settings_to_verify, verify_replay};

use hri_intent::metrics::{Confusion, SequenceRule, roc_curve, sequence_windows};
use hri_intent::{DetectorConfig, warm_up};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::reporting::score::ScenarioScore;

/// One person's probability trace in one case, as the scorer matched it to them.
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

/// Every person's trace of a scored case.
fn traces_of(score: &ScenarioScore, frame_period: f64) -> Vec<PersonTrace> {
    score
        .people
        .iter()
        .zip(&score.traces)
        .map(|(person, frames)| PersonTrace {
            scenario: score.name.clone(),
            person: person.id,
            intends: person.intends,
            onset_frame: frames.labels.iter().position(|&l| l == 1),
            frame_period,
            labels: frames.labels.clone(),
            probabilities: frames.probabilities.clone(),
        })
        .collect()
}

/// Every person's trace over the streams, matched as the scorer matches them, under the
/// paper's rule with `window`: what the ROC and onset-aligned charts draw.
pub fn person_traces(streams: &[CaseStream], window: usize) -> Result<Vec<PersonTrace>> {
    let setting = DetectorConfig {
        k_run: hri_intent::features::K_RUN.min(window),
        window,
        ..DetectorConfig::default()
    };
    let mut traces = Vec::new();
    for stream in streams {
        traces.extend(traces_of(&stream.score(setting)?, stream.frame_period()));
    }
    Ok(traces)
}

/// What a setting achieves over the streams.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// The setting.
    pub setting: DetectorConfig,
    /// Cases scored.
    pub cases: usize,
    /// Cases passed, by `run`'s criteria less the arm's response (which needs the arm rerun).
    pub passed: usize,
    /// Detected in their onset window / people with intent (`None` without any).
    pub detection_rate: Option<f64>,
    /// Median signed onset latency of detections, s.
    pub median_latency_s: Option<f64>,
    /// 90th percentile, s.
    pub p90_latency_s: Option<f64>,
    /// False alarms (early, on people without intent, on tracks matching nobody) per minute
    /// of cases.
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

/// One case's verdict under one setting: what `run` and `replay` report of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseVerdict {
    /// Case name.
    pub name: String,
    /// Whether it passed.
    pub passed: bool,
    /// Why not.
    pub reasons: Vec<String>,
    /// Each person's onset latency, ms (`None`: not detected, or no intent).
    pub latency_ms: Vec<Option<f64>>,
    /// False alarms in the case.
    pub false_alarms: usize,
}

impl CaseVerdict {
    /// The verdict of a scored case.
    #[must_use]
    pub fn of(score: &ScenarioScore) -> Self {
        Self {
            name: score.name.clone(),
            passed: score.passed,
            reasons: score.reasons.clone(),
            latency_ms: score.people.iter().map(|p| p.onset_latency_ms).collect(),
            false_alarms: score
                .decisions
                .iter()
                .filter(|d| d.kind.is_false_alarm())
                .count(),
        }
    }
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

/// Scores one setting over every stream: the summary and each case's verdict.
pub fn evaluate(
    streams: &[CaseStream],
    setting: DetectorConfig,
) -> Result<(Evaluation, Vec<CaseVerdict>)> {
    let mut scores = Vec::with_capacity(streams.len());
    for stream in streams {
        scores.push(stream.score(setting)?);
    }
    let periods: Vec<f64> = streams.iter().map(CaseStream::frame_period).collect();
    let verdicts = scores.iter().map(CaseVerdict::of).collect();
    Ok((summarize(setting, &scores, &periods), verdicts))
}

/// A setting's figures from its scored cases (`periods`: each case's seconds per frame).
fn summarize(setting: DetectorConfig, scores: &[ScenarioScore], periods: &[f64]) -> Evaluation {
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
    for (score, &period) in scores.iter().zip(periods) {
        minutes += score.duration_s / 60.0;
        false_alarms += score
            .decisions
            .iter()
            .filter(|d| d.kind.is_false_alarm())
            .count();
        for person in score.people.iter().filter(|p| p.intends) {
            intending += 1;
            if person.detected {
                detected += 1;
                latencies.extend(person.onset_latency_ms.map(|l| l / 1e3));
            }
        }
        for trace in traces_of(score, period) {
            let (scored_labels, scored) = trace.scored();
            predictions.extend(scored.iter().map(|&p| p >= setting.tau));
            let windows = sequence_windows(&scored_labels, &scored, &rule);
            labels.extend(scored_labels);
            if let Ok((truth, values)) = windows {
                window_truth.extend(truth);
                window_predictions.extend(values.iter().map(|&v| v >= setting.tau));
            }
        }
    }
    latencies.sort_by(f64::total_cmp);
    let frame = Confusion::new(&labels, &predictions).unwrap_or_default();
    let sequence = Confusion::new(&window_truth, &window_predictions).unwrap_or_default();
    Evaluation {
        setting,
        cases: scores.len(),
        passed: scores.iter().filter(|s| s.passed).count(),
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

/// The settings of a grid the intent node accepts (k_run at most the window), in order.
#[must_use]
pub fn grid(taus: &[f64], k_runs: &[usize], windows: &[usize]) -> Vec<DetectorConfig> {
    let mut settings = Vec::new();
    for &tau in taus {
        for &k_run in k_runs {
            for &window in windows {
                let setting = DetectorConfig { tau, k_run, window };
                if setting.validate().is_ok() {
                    settings.push(setting);
                }
            }
        }
    }
    settings
}

/// What to say when `best` lies on an edge of the swept grid that could be widened: the best
/// setting may lie beyond it.
#[must_use]
pub fn grid_edge_warnings(
    best: &DetectorConfig,
    taus: &[f64],
    k_runs: &[usize],
    windows: &[usize],
) -> Vec<String> {
    let mut warnings = Vec::new();
    let (low_tau, high_tau) = (taus.first().copied(), taus.last().copied());
    if taus.len() > 1 && low_tau == Some(best.tau) && best.tau > 0.0 {
        warnings.push(format!(
            "τ = {} is the lowest τ swept: the best τ may lie below it; widen the range, e.g. --tau {}:{}:0.05",
            best.tau,
            ((best.tau - 0.25).max(0.05) * 100.0).round() / 100.0,
            high_tau.unwrap_or(best.tau)
        ));
    }
    if taus.len() > 1 && high_tau == Some(best.tau) && best.tau < 1.0 {
        warnings.push(format!(
            "τ = {} is the highest τ swept: the best τ may lie above it; widen the range, e.g. --tau {}:{}:0.01",
            best.tau,
            low_tau.unwrap_or(best.tau),
            ((best.tau + 0.04).min(0.99) * 100.0).round() / 100.0
        ));
    }
    let (low_k, high_k) = (k_runs.iter().min(), k_runs.iter().max());
    if k_runs.len() > 1 && low_k == Some(&best.k_run) && best.k_run > 1 {
        warnings.push(format!(
            "k_run = {} is the lowest k_run swept: widen the range, e.g. --k-run 1:{}",
            best.k_run,
            high_k.unwrap_or(&best.k_run)
        ));
    }
    if k_runs.len() > 1 && high_k == Some(&best.k_run) {
        let widest = windows.iter().max().copied().unwrap_or(best.window);
        warnings.push(if best.k_run < widest {
            format!(
                "k_run = {} is the highest k_run swept: widen the range, e.g. --k-run {}:{widest}",
                best.k_run,
                low_k.unwrap_or(&1)
            )
        } else {
            format!(
                "k_run = {} is the window's length, the most it allows: a longer window (--window) would allow more",
                best.k_run
            )
        });
    }
    warnings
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
    /// At most this many false alarms per minute; then most cases passed, most detections,
    /// least latency.
    MaxFalseAlarmsPerMin(f64),
    /// Median latency at most this many s; then most cases passed, fewest false alarms, most
    /// detections.
    MaxLatency(f64),
}

/// The best setting that satisfies `constraint`, if any: the most cases passed first.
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
        Constraint::MaxFalseAlarmsPerMin(_) => b
            .passed
            .cmp(&a.passed)
            .then(detection(b).total_cmp(&detection(a)))
            .then(latency(a).total_cmp(&latency(b)))
            .then(b.setting.k_run.cmp(&a.setting.k_run)),
        Constraint::MaxLatency(_) => b
            .passed
            .cmp(&a.passed)
            .then(a.false_alarms_per_min.total_cmp(&b.false_alarms_per_min))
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

    /// A 4 s case at 10 Hz, onset window [−0.5 s, +1.0 s]: person 0 intends from 1.0 s
    /// (frame 10), person 1 never does. Track 1 covers person 0 with probability 0.2, then
    /// 0.9 from frame `rise`; track 2 covers person 1 at 0.1 with a 4-frame blip of 0.8 at
    /// frames 20–23.
    fn stream(rise: u64) -> CaseStream {
        let text = r#"name = "constructed"
duration = 4.0
[camera]
rate = 10.0
[criteria]
onset_window = [-0.5, 1.0]
[[person]]
start = { x = 4.0, y = 0.5, heading = 180 }
intent_from = 2
[[person.action]]
idle = { duration = 1.0 }
[[person.action]]
walk = { to = [[1.5, 0.0]], speed = 1.0 }
[[person]]
start = { x = 4.0, y = -1.5, heading = 90 }
[[person.action]]
idle = { duration = 4.0 }
"#;
        let case = hri_scenarios::load_str(text, std::path::Path::new("constructed.toml"))
            .unwrap()
            .case(0);
        let boxes = [[100.0, 100.0, 80.0, 240.0], [400.0, 120.0, 70.0, 220.0]];
        let truth = |id: u32, frame: u64| {
            let time = frame as f64 * 0.1;
            let onset = (id == 0 && time >= 1.0 - 1e-9).then_some(1.0);
            hri_sim::LabelledTruth {
                id,
                label: u8::from(onset.is_some()),
                onset,
                intends: id == 0,
                arrival: None,
                truth: hri_sim::PersonTruth {
                    id,
                    bbox: Some(boxes[id as usize]),
                    face_box: None,
                    keypoints: Vec::new(),
                    keypoints_3d: Vec::new(),
                    joints_3d: std::collections::BTreeMap::new(),
                    expression: None,
                },
                position: [3.0, 0.0],
            }
        };
        let frames = (0..40)
            .map(|k| StreamFrame {
                frame: k,
                time: k as f64 * 0.1,
                truth: vec![truth(0, k), truth(1, k)],
                tracks: Some(vec![
                    StreamTrack {
                        track_id: 1,
                        bbox: boxes[0].map(|v| v as f32),
                        probability: Some(if k >= rise { 0.9 } else { 0.2 }),
                    },
                    StreamTrack {
                        track_id: 2,
                        bbox: boxes[1].map(|v| v as f32),
                        probability: Some(if (20..24).contains(&k) { 0.8 } else { 0.1 }),
                    },
                ]),
            })
            .collect();
        CaseStream { case, frames }
    }

    fn setting(tau: f64, k_run: usize, window: usize) -> DetectorConfig {
        DetectorConfig { tau, k_run, window }
    }

    #[test]
    fn a_setting_is_scored_by_the_run_scorer_with_its_window_and_false_alarms() {
        let streams = [stream(13)];
        assert_eq!(streams[0].recorded_window(), Some(1));
        // Window 15: a track's first 14 frames have no probability, so track 1 runs from
        // frame 14; k_run 3 decides at frame 16 (1.6 s, 0.6 s after the onset, inside the
        // window), and the blip alarms at frame 22: one false alarm in 4 s, 15 a minute.
        let (e, verdicts) = evaluate(&streams, setting(0.5, 3, 15)).unwrap();
        assert_eq!((e.cases, e.passed), (1, 0));
        assert_eq!(e.detection_rate, Some(1.0));
        assert!((e.median_latency_s.unwrap() - 0.6).abs() < 1e-9, "{e:?}");
        assert!((e.false_alarms_per_min - 15.0).abs() < 1e-9, "{e:?}");
        assert_eq!(verdicts[0].false_alarms, 1);
        assert!(
            verdicts[0].reasons[0].contains("person 1: false alarm at 2.20 s"),
            "{verdicts:?}"
        );
        // k_run 5: the blip no longer alarms, the detection comes at frame 18: a pass.
        let (e, verdicts) = evaluate(&streams, setting(0.5, 5, 15)).unwrap();
        assert_eq!(e.passed, 1, "{verdicts:?}");
        assert!((e.median_latency_s.unwrap() - 0.8).abs() < 1e-9);
        assert_eq!(e.false_alarms_per_min, 0.0);
        // τ above every probability: a miss, which fails the case.
        let (e, verdicts) = evaluate(&streams, setting(0.95, 1, 15)).unwrap();
        assert_eq!((e.passed, e.detection_rate), (0, Some(0.0)));
        assert!(verdicts[0].reasons[0].contains("intent never detected"));
        // A window the traces were not recorded with cannot be rescored below it, and a
        // setting the intent node refuses is refused.
        assert!(evaluate(&streams, setting(0.5, 9, 7)).is_err());
    }

    /// The bug this scorer replaced: any decision on an intending person counted as a
    /// detection however early. A decision before the onset window opens is an early false
    /// alarm that fails the case.
    #[test]
    fn a_decision_before_the_onset_window_is_an_early_false_alarm() {
        let streams = [stream(0)];
        // Window 3, k_run 3: track 1's first probability comes at frame 2, its decision at
        // frame 4 (0.4 s); the window opens at 0.5 s.
        let (e, verdicts) = evaluate(&streams, setting(0.5, 3, 3)).unwrap();
        assert_eq!(e.passed, 0);
        assert_eq!(e.detection_rate, Some(0.0));
        assert!(e.false_alarms_per_min > 0.0);
        assert!(
            verdicts[0]
                .reasons
                .iter()
                .any(|r| r.contains("person 0: early false alarm at 0.40 s")),
            "{verdicts:?}"
        );
    }

    #[test]
    fn the_recommendation_passes_most_cases_and_lies_on_the_front() {
        let streams = [stream(13), stream(15)];
        let taus = parse_range("0.3:0.95:0.05", "tau").unwrap();
        let k_runs: Vec<usize> = (1..=20).collect();
        let settings = grid(&taus, &k_runs, &[15]);
        // k_run 16–20 exceed the window: the intent node would refuse them.
        assert_eq!(settings.len(), 14 * 15);
        let all: Vec<Evaluation> = settings
            .iter()
            .map(|s| evaluate(&streams, *s).unwrap().0)
            .collect();
        let best = recommend(&all, Constraint::MaxFalseAlarmsPerMin(0.1)).unwrap();
        assert!(best.false_alarms_per_min <= 0.1);
        assert_eq!(best.passed, 2, "{best:?}");
        // The 4-frame blip at 0.8 is suppressed either by k_run ≥ 5 or by τ above 0.8.
        assert!(
            best.setting.k_run >= 5 || best.setting.tau > 0.8,
            "{best:?}"
        );
        let fast = recommend(&all, Constraint::MaxLatency(0.7)).unwrap();
        assert!(fast.median_latency_s.unwrap() <= 0.7);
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
    fn a_recommendation_on_the_grid_edge_says_so() {
        let taus = [0.3, 0.4, 0.5];
        let k_runs = [3, 4, 5];
        let edge = grid_edge_warnings(&setting(0.3, 4, 15), &taus, &k_runs, &[15]);
        assert_eq!(edge.len(), 1, "{edge:?}");
        assert!(edge[0].contains("lowest τ") && edge[0].contains("--tau"));
        let corner = grid_edge_warnings(&setting(0.5, 5, 15), &taus, &k_runs, &[15]);
        assert_eq!(corner.len(), 2, "{corner:?}");
        assert!(corner[1].contains("--k-run 3:15"), "{corner:?}");
        assert!(grid_edge_warnings(&setting(0.4, 4, 15), &taus, &k_runs, &[15]).is_empty());
        // k_run 1 cannot go lower; one value swept is no edge to widen.
        assert!(grid_edge_warnings(&setting(0.4, 1, 15), &taus, &[1, 2], &[15]).is_empty());
        assert!(grid_edge_warnings(&setting(0.5, 7, 15), &[0.5], &[7], &[15]).is_empty());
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
        traces[0].probabilities[16] = None;
        // The frame metrics leave it out: 39 frames scored.
        let (l, _) = traces[0].scored();
        assert_eq!(l.len(), 39);
    }

    /// A frame without a probability in the middle of a run ends it, as in the intent node.
    #[test]
    fn a_frame_without_a_probability_ends_a_run() {
        let mut gap = stream(13);
        // With no probability at frame 16, k_run 3 first holds at frame 19 (17..=19), not 16.
        if let Some(tracks) = gap.frames[16].tracks.as_mut() {
            tracks[0].probability = None;
        }
        let (e, _) = evaluate(&[gap], setting(0.5, 3, 15)).unwrap();
        assert!((e.median_latency_s.unwrap() - 0.9).abs() < 1e-9, "{e:?}");
    }
}
