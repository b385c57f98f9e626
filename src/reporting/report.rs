//! A suite's report: every case's score, the totals and the paper's frame- and sequence-level
//! metrics, written as JSON, Markdown and JUnit XML.

use std::fmt::Write as _;

use hri_intent::DetectorConfig;
use hri_intent::metrics::{SequenceRule, frame_metrics, sequence_metrics, sequence_windows};
use serde::{Deserialize, Serialize};

use crate::reporting::score::{Coverage, PersonFrames, PersonScore, ScenarioScore};
use crate::reporting::stats::{
    Estimate, bootstrap, interval, median, poisson_rate, quantile, wilson,
};

/// What a run was: the settings two reports must share to be compared.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSettings {
    /// What was run (a file, a folder, `regression`).
    pub suite: String,
    /// `lockstep`, `realtime` or `replay`.
    pub mode: String,
    /// The decision rule: τ, k_run and the window (`tau`, `k_run`, `window` in the JSON).
    #[serde(flatten)]
    pub rule: DetectorConfig,
    /// Pipeline latency in frames (lockstep).
    pub latency_frames: u64,
    /// The intent model (a folder or an ONNX file).
    pub model: String,
    /// The perception networks' precision (`fp32`, `int8-static`, `int8-dynamic`).
    pub perception: String,
}

/// A suite's report.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Report {
    /// What was run.
    pub suite: String,
    /// lockstep or realtime.
    pub mode: String,
    /// The decision rule: τ, k_run and the window (`tau`, `k_run`, `window` in the JSON;
    /// reports from before the window was recorded read as 15).
    #[serde(flatten)]
    pub rule: DetectorConfig,
    /// Pipeline latency in frames.
    #[serde(default)]
    pub latency_frames: u64,
    /// The intent model.
    #[serde(default)]
    pub model: String,
    /// The perception networks' precision (reports from before it was recorded: `fp32`).
    #[serde(default = "fp32")]
    pub perception: String,
    /// Every scenario case.
    pub scenarios: Vec<ScenarioScore>,
    /// Per script (scenario file), over its variants.
    #[serde(default)]
    pub scripts: Vec<ScriptSummary>,
    /// Totals.
    pub summary: Summary,
    /// Cases the run stopped before (interrupted, or after a case's error): not scored, and
    /// listed as skipped in JUnit so that a CI system does not count them as passed.
    #[serde(default)]
    pub not_run: Vec<String>,
    /// `K/N` when the run was one shard of a case list (`--shard`): `merge` puts the shards'
    /// cases back in the full list's order.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<String>,
}

/// A signed duration in ms, or a dash.
fn ms(value: Option<f64>) -> String {
    value.map_or("–".to_owned(), |v| format!("{v:+.0} ms"))
}

fn fp32() -> String {
    "fp32".to_owned()
}

/// One script's figures over its variants, with 95 % intervals: Wilson for rates, exact
/// Poisson for false alarms per minute, seeded bootstrap for latencies and distances.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScriptSummary {
    /// The script (a case's name without `#variant`).
    pub script: String,
    /// Its file.
    pub file: String,
    /// Cases (variants) run.
    pub cases: usize,
    /// Cases that passed.
    pub passed: usize,
    /// Passed / cases.
    pub pass_rate: Option<Estimate>,
    /// The share of cases that must pass (the script's `min_pass_rate`; 1: every case).
    pub min_pass_rate: f64,
    /// Whether the script passes: every case, or at least `min_pass_rate` of them.
    pub verdict_passed: bool,
    /// Intending people detected / intending people.
    pub detection_rate: Option<Estimate>,
    /// False alarms per minute of sim time.
    pub false_alarms_per_min: Option<Estimate>,
    /// False alarms.
    pub false_alarms: usize,
    /// Sim minutes run.
    pub minutes: f64,
    /// Median onset latency of the detections, ms.
    pub median_onset_latency_ms: Option<Estimate>,
    /// 90th percentile onset latency, ms.
    pub p90_onset_latency_ms: Option<Estimate>,
    /// Median distance from the robot at the detection, m.
    pub median_distance_m: Option<Estimate>,
    /// Every detection's onset latency, ms (for plots and paired comparisons).
    pub latencies_ms: Vec<f64>,
}

/// The script a case belongs to: its name up to `#variant`.
#[must_use]
pub fn script_of(case_name: &str) -> &str {
    case_name.split('#').next().unwrap_or(case_name)
}

/// A seed of its own for each script's bootstrap, from its name.
fn seed_of(name: &str) -> u64 {
    let mut digest = crate::wire::digest::Digest::new();
    digest.update_bytes(name.as_bytes());
    digest.value()
}

/// Rates and intervals of a group of cases.
struct GroupFigures {
    detection: Option<Estimate>,
    false_alarm_rate: Option<Estimate>,
    false_alarms: usize,
    minutes: f64,
    latency: Option<Estimate>,
    p90: Option<Estimate>,
    distance: Option<Estimate>,
    latencies: Vec<f64>,
}

/// The figures of a group of cases (a script, or the suite), bootstrapped with a seed of
/// its name.
fn group_figures(name: &str, cases: &[&ScenarioScore]) -> GroupFigures {
    let intending: Vec<&PersonScore> = cases
        .iter()
        .flat_map(|s| &s.people)
        .filter(|p| p.intends)
        .collect();
    let detected = intending.iter().filter(|p| p.detected).count();
    let false_alarms: usize = cases
        .iter()
        .map(|s| {
            s.decisions
                .iter()
                .filter(|d| d.kind.is_false_alarm())
                .count()
        })
        .sum();
    let minutes: f64 = cases.iter().map(|s| s.duration_s).sum::<f64>() / 60.0;
    let latencies: Vec<f64> = intending
        .iter()
        .filter_map(|p| p.onset_latency_ms)
        .collect();
    let distances: Vec<f64> = intending
        .iter()
        .filter_map(|p| p.distance_at_decision_m)
        .collect();
    let seed = seed_of(name);
    GroupFigures {
        detection: wilson(detected, intending.len()),
        false_alarm_rate: poisson_rate(false_alarms, minutes),
        false_alarms,
        minutes,
        latency: bootstrap(&latencies, median, seed),
        p90: bootstrap(&latencies, |v| quantile(v, 0.9), seed.wrapping_add(1)),
        distance: bootstrap(&distances, median, seed.wrapping_add(2)),
        latencies,
    }
}

/// The per-script summaries of `scenarios`, in order of first appearance.
#[must_use]
pub fn script_summaries(scenarios: &[ScenarioScore]) -> Vec<ScriptSummary> {
    let mut names: Vec<&str> = Vec::new();
    for s in scenarios {
        let name = script_of(&s.name);
        if !names.contains(&name) {
            names.push(name);
        }
    }
    names
        .into_iter()
        .map(|name| {
            let cases: Vec<&ScenarioScore> = scenarios
                .iter()
                .filter(|s| script_of(&s.name) == name)
                .collect();
            let passed = cases.iter().filter(|s| s.passed).count();
            let min_pass_rate = cases.first().map_or(1.0, |s| s.min_pass_rate);
            let figures = group_figures(name, &cases);
            ScriptSummary {
                script: name.to_owned(),
                file: cases.first().map(|s| s.file.clone()).unwrap_or_default(),
                cases: cases.len(),
                passed,
                pass_rate: wilson(passed, cases.len()),
                min_pass_rate,
                verdict_passed: passed == cases.len()
                    || (min_pass_rate < 1.0 && passed as f64 >= min_pass_rate * cases.len() as f64),
                detection_rate: figures.detection,
                false_alarms_per_min: figures.false_alarm_rate,
                false_alarms: figures.false_alarms,
                minutes: figures.minutes,
                median_onset_latency_ms: figures.latency,
                p90_onset_latency_ms: figures.p90,
                median_distance_m: figures.distance,
                latencies_ms: figures.latencies,
            }
        })
        .collect()
}

/// Suite totals.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Summary {
    /// Scenario count.
    pub scenarios: usize,
    /// Passed.
    pub passed: usize,
    /// People with intent detected / people with intent.
    pub detection_rate: Option<f64>,
    /// Median onset latency in sim time, ms.
    pub median_onset_latency_ms: Option<f64>,
    /// Median onset latency with each detection frame's measured processing time added, ms.
    pub median_onset_latency_with_compute_ms: Option<f64>,
    /// Median processing time of a frame (image → intent), ms.
    pub median_compute_ms: Option<f64>,
    /// Every false-alarm decision: on people without intent, early on intending people, and
    /// on tracks that matched nobody.
    pub false_alarms: usize,
    /// Of which matched nobody.
    pub spurious_decisions: usize,
    /// Decisions after a detection (counted, not false alarms).
    pub repeat_decisions: usize,
    /// Decisions a track brought, already decided, to a further person (of every kind).
    #[serde(default)]
    pub handover_decisions: usize,
    /// Changes of the person under a track, over every case.
    #[serde(default)]
    pub identity_switches: usize,
    /// People with too few scored frames for any detector to be judged on them.
    #[serde(default)]
    pub untested_people: usize,
    /// False alarms per minute of sim time.
    pub false_alarms_per_min: f64,
    /// Frame-level AUROC, macro-F1, balanced accuracy over the scored frames (null when a
    /// class is missing).
    pub frame_metrics: Option<hri_intent::metrics::LevelMetrics>,
    /// Sequence-level (15-frame windows of consecutive scored frames, ≥ 7 positive; predicted
    /// by the k_run rule).
    pub sequence_metrics: Option<hri_intent::metrics::LevelMetrics>,
    /// Every person's frames by whether the detector had its chance; the metrics score only
    /// `scored` ones.
    pub coverage: Coverage,
    /// `coverage.scored / coverage.frames`.
    pub coverage_share: Option<f64>,
    /// Scripts whose verdict passed.
    #[serde(default)]
    pub scripts_passed: usize,
    /// Scripts.
    #[serde(default)]
    pub scripts: usize,
    /// The detection rate with its Wilson 95 % interval.
    #[serde(default)]
    pub detection_rate_interval: Option<Estimate>,
    /// False alarms per minute with the exact Poisson 95 % interval.
    #[serde(default)]
    pub false_alarms_per_min_interval: Option<Estimate>,
    /// Median onset latency with a bootstrap 95 % interval, ms.
    #[serde(default)]
    pub median_onset_latency_interval_ms: Option<Estimate>,
    /// 90th percentile onset latency with a bootstrap 95 % interval, ms.
    #[serde(default)]
    pub p90_onset_latency_interval_ms: Option<Estimate>,
    /// Median distance at the detection with a bootstrap 95 % interval, m.
    #[serde(default)]
    pub median_distance_interval_m: Option<Estimate>,
}

/// Labels and scores, one per frame or window.
pub type Scored = (Vec<u8>, Vec<f64>);

/// Labels and probabilities of the scored frames, and the sequence windows over runs of
/// consecutive scored frames (a window never spans a frame without a probability).
#[must_use]
pub fn scored_frames(traces: &[&PersonFrames], rule: &SequenceRule) -> (Scored, Scored) {
    let (mut labels, mut probabilities) = (Vec::new(), Vec::new());
    let (mut window_truth, mut window_scores) = (Vec::new(), Vec::new());
    for trace in traces {
        let mut run: (Vec<u8>, Vec<f64>) = (Vec::new(), Vec::new());
        let mut flush = |run: &mut (Vec<u8>, Vec<f64>)| {
            if let Ok((t, s)) = sequence_windows(&run.0, &run.1, rule) {
                window_truth.extend(t);
                window_scores.extend(s);
            }
            run.0.clear();
            run.1.clear();
        };
        for (label, probability) in trace.labels.iter().zip(&trace.probabilities) {
            match probability {
                Some(p) => {
                    labels.push(*label);
                    probabilities.push(*p);
                    run.0.push(*label);
                    run.1.push(*p);
                }
                None => flush(&mut run),
            }
        }
        flush(&mut run);
    }
    ((labels, probabilities), (window_truth, window_scores))
}

/// The upper middle value (the one a report has always printed as the median).
fn upper_median(mut values: Vec<f64>) -> Option<f64> {
    values.sort_by(f64::total_cmp);
    values.get(values.len() / 2).copied()
}

impl Report {
    /// Totals over `scenarios`.
    #[must_use]
    pub fn new(settings: RunSettings, scenarios: Vec<ScenarioScore>) -> Self {
        let RunSettings {
            suite,
            mode,
            rule,
            latency_frames,
            model,
            perception,
        } = settings;
        let intending: Vec<&PersonScore> = scenarios
            .iter()
            .flat_map(|s| &s.people)
            .filter(|p| p.intends)
            .collect();
        let latencies: Vec<f64> = intending
            .iter()
            .filter_map(|p| p.onset_latency_ms)
            .collect();
        let with_compute: Vec<f64> = intending
            .iter()
            .filter_map(|p| p.onset_latency_with_compute_ms)
            .collect();
        let decisions = || scenarios.iter().flat_map(|s| &s.decisions);
        let false_alarms = decisions().filter(|d| d.kind.is_false_alarm()).count();
        let minutes: f64 = scenarios.iter().map(|s| s.duration_s).sum::<f64>() / 60.0;
        let sequence_rule = SequenceRule {
            k_run: rule.k_run,
            ..SequenceRule::default()
        };
        let traces: Vec<&PersonFrames> = scenarios.iter().flat_map(|s| &s.traces).collect();
        let ((labels, probabilities), (window_truth, window_scores)) =
            scored_frames(&traces, &sequence_rule);
        let mut coverage = Coverage::default();
        for person in scenarios.iter().flat_map(|s| &s.people) {
            coverage.add(&person.coverage);
        }
        let scripts = script_summaries(&scenarios);
        let all: Vec<&ScenarioScore> = scenarios.iter().collect();
        let figures = group_figures(&suite, &all);
        let summary = Summary {
            scenarios: scenarios.len(),
            passed: scenarios.iter().filter(|s| s.passed).count(),
            detection_rate: (!intending.is_empty()).then(|| {
                intending.iter().filter(|p| p.detected).count() as f64 / intending.len() as f64
            }),
            median_onset_latency_ms: upper_median(latencies),
            median_onset_latency_with_compute_ms: upper_median(with_compute),
            median_compute_ms: upper_median(
                scenarios
                    .iter()
                    .filter_map(|s| s.median_compute_ms)
                    .collect(),
            ),
            false_alarms,
            spurious_decisions: decisions()
                .filter(|d| d.kind == crate::reporting::score::DecisionKind::Spurious)
                .count(),
            repeat_decisions: decisions()
                .filter(|d| d.kind == crate::reporting::score::DecisionKind::Repeat)
                .count(),
            handover_decisions: decisions().filter(|d| d.handover).count(),
            identity_switches: scenarios.iter().map(|s| s.identity_switches.len()).sum(),
            untested_people: scenarios
                .iter()
                .flat_map(|s| &s.people)
                .filter(|p| p.untested)
                .count(),
            false_alarms_per_min: if minutes > 0.0 {
                false_alarms as f64 / minutes
            } else {
                0.0
            },
            frame_metrics: frame_metrics(&labels, &probabilities, rule.tau).ok(),
            sequence_metrics: sequence_metrics(&window_truth, &window_scores, rule.tau).ok(),
            coverage_share: coverage.share(),
            coverage,
            scripts_passed: scripts.iter().filter(|s| s.verdict_passed).count(),
            scripts: scripts.len(),
            detection_rate_interval: figures.detection,
            false_alarms_per_min_interval: figures.false_alarm_rate,
            median_onset_latency_interval_ms: figures.latency,
            p90_onset_latency_interval_ms: figures.p90,
            median_distance_interval_m: figures.distance,
        };
        Self {
            suite,
            mode,
            rule,
            latency_frames,
            model,
            perception,
            scenarios,
            scripts,
            summary,
            not_run: Vec::new(),
            shard: None,
        }
    }

    /// The settings it was run with.
    #[must_use]
    pub fn settings(&self) -> RunSettings {
        RunSettings {
            suite: self.suite.clone(),
            mode: self.mode.clone(),
            rule: self.rule,
            latency_frames: self.latency_frames,
            model: self.model.clone(),
            perception: self.perception.clone(),
        }
    }

    /// Whether the suite passes: every script's verdict (all its cases, or at least its
    /// `min_pass_rate` of them).
    #[must_use]
    pub fn passed(&self) -> bool {
        self.scripts.iter().all(|s| s.verdict_passed)
    }

    /// The Markdown summary table.
    #[must_use]
    pub fn markdown(&self) -> String {
        let mut out = String::new();
        let s = &self.summary;
        let _ = writeln!(out, "# hri-bench report: {}\n", self.suite);
        let _ = writeln!(
            out,
            "{} of {} scripts passed ({} of {} cases) · mode {} · τ = {} · k_run = {} · model {} · perception {}\n",
            s.scripts_passed,
            s.scripts,
            s.passed,
            s.scenarios,
            self.mode,
            self.rule.tau,
            self.rule.k_run,
            self.model,
            self.perception
        );
        self.markdown_cases(&mut out);
        self.markdown_scripts(&mut out);
        self.markdown_suite(&mut out);
        out
    }

    /// What a terminal or CI log shows when the report's files hold the tables: the verdict
    /// line, the suite's headline figures, each failed case with its reasons, and the cases
    /// not run (pytest's short summary).
    #[must_use]
    pub fn short_summary(&self) -> String {
        let mut out = String::new();
        let s = &self.summary;
        let _ = writeln!(
            out,
            "{} of {} scripts passed ({} of {} cases) · τ = {} · k_run = {} · model {}",
            s.scripts_passed,
            s.scripts,
            s.passed,
            s.scenarios,
            self.rule.tau,
            self.rule.k_run,
            self.model
        );
        let _ = writeln!(
            out,
            "detection {} · median onset latency {} · {:.2} false alarms/min",
            s.detection_rate
                .map_or("–".to_owned(), |d| format!("{:.0} %", 100.0 * d)),
            s.median_onset_latency_ms
                .map_or("–".to_owned(), |l| format!("{l:+.0} ms")),
            s.false_alarms_per_min
        );
        for scenario in self.scenarios.iter().filter(|c| !c.passed) {
            let _ = writeln!(
                out,
                "FAILED {}: {}",
                scenario.name,
                scenario.reasons.join("; ")
            );
        }
        if !self.not_run.is_empty() {
            let _ = writeln!(
                out,
                "NOT RUN {} cases: {}",
                self.not_run.len(),
                self.not_run.join(", ")
            );
        }
        out
    }

    /// The per-person table, then why each failing case failed and who went untested.
    fn markdown_cases(&self, out: &mut String) {
        let _ = writeln!(
            out,
            "| scenario | result | person | intent | onset latency | with compute | detected | false alarms | distance | arm response | scored frames |"
        );
        let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|---|---|");
        for scenario in &self.scenarios {
            for (i, p) in scenario.people.iter().enumerate() {
                let _ = writeln!(
                    out,
                    "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                    if i == 0 { scenario.name.as_str() } else { "" },
                    if i > 0 {
                        ""
                    } else if scenario.passed {
                        "pass"
                    } else {
                        "**FAIL**"
                    },
                    p.id,
                    if p.intends { "yes" } else { "no" },
                    ms(p.onset_latency_ms),
                    ms(p.onset_latency_with_compute_ms),
                    if p.detected {
                        "yes"
                    } else if p.late {
                        "late"
                    } else {
                        "no"
                    },
                    if p.false_alarms > 0 {
                        format!("**{}**", p.false_alarms)
                    } else {
                        "0".to_owned()
                    },
                    p.distance_at_decision_m
                        .map_or("–".to_owned(), |d| format!("{d:.2} m")),
                    ms(p.response_latency_ms),
                    p.coverage
                        .share()
                        .map_or("–".to_owned(), |c| format!("{:.0} %", 100.0 * c)),
                );
            }
        }
        let _ = writeln!(out);
        for scenario in self.scenarios.iter().filter(|s| !s.passed) {
            let _ = writeln!(out, "- {}: {}", scenario.name, scenario.reasons.join("; "));
        }
        for scenario in self.scenarios.iter().filter(|s| !s.warnings.is_empty()) {
            let _ = writeln!(
                out,
                "- {} (not tested): {}",
                scenario.name,
                scenario.warnings.join("; ")
            );
        }
        for scenario in &self.scenarios {
            if let Some(faults) = &scenario.faults {
                let frames = |list: &[u64]| {
                    let shown: Vec<String> = list.iter().take(12).map(u64::to_string).collect();
                    let more = list.len().saturating_sub(12);
                    match (list.len(), more) {
                        (0, _) => "none".to_owned(),
                        (_, 0) => shown.join(", "),
                        _ => format!("{} and {more} more", shown.join(", ")),
                    }
                };
                let late = if faults.reordered.is_empty() && faults.max_delay_ms == 0.0 {
                    String::new()
                } else {
                    format!(
                        "; delivered after the next {}; delays up to {:.0} ms",
                        frames(&faults.reordered),
                        faults.max_delay_ms
                    )
                };
                let _ = writeln!(
                    out,
                    "- {} (faults `{}`): dropped frames {}; frozen {}; black {}; {} flickered{late}",
                    scenario.name,
                    faults.spec,
                    frames(&faults.dropped),
                    frames(&faults.frozen),
                    frames(&faults.black),
                    faults.flickered
                );
            }
        }
        if !self.not_run.is_empty() {
            let _ = writeln!(
                out,
                "- not run ({} cases; the run stopped before them): {}",
                self.not_run.len(),
                self.not_run.join(", ")
            );
        }
    }

    /// The per-script table with intervals.
    fn markdown_scripts(&self, out: &mut String) {
        let _ = writeln!(
            out,
            "\n## Per script (95 % intervals: Wilson, exact Poisson, bootstrap)\n\n| script | cases | passed | verdict | detection % | false alarms/min | median latency ms | p90 latency ms | distance m |\n|---|---|---|---|---|---|---|---|---|"
        );
        for script in &self.scripts {
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                script.script,
                script.cases,
                script.passed,
                if script.verdict_passed {
                    "pass".to_owned()
                } else if script.min_pass_rate < 1.0 {
                    format!("**FAIL** (< {:.0} %)", 100.0 * script.min_pass_rate)
                } else {
                    "**FAIL**".to_owned()
                },
                interval(&script.detection_rate, 100.0, 0),
                interval(&script.false_alarms_per_min, 1.0, 2),
                interval(&script.median_onset_latency_ms, 1.0, 0),
                interval(&script.p90_onset_latency_ms, 1.0, 0),
                interval(&script.median_distance_m, 1.0, 2),
            );
        }
    }

    /// The suite's totals, the paper's metrics and the coverage.
    fn markdown_suite(&self, out: &mut String) {
        let s = &self.summary;
        let metric = |m: &Option<hri_intent::metrics::LevelMetrics>| {
            m.map_or("n/a (one class only)".to_owned(), |m| {
                format!(
                    "AUROC {:.3}, macro-F1 {:.3}, balanced accuracy {:.3}",
                    m.auroc, m.macro_f1, m.balanced_accuracy
                )
            })
        };
        let _ = writeln!(
            out,
            "\nSuite: detection {} %, false alarms {} /min, median onset latency {} ms, p90 {} ms, distance at detection {} m (95 % intervals)",
            interval(&s.detection_rate_interval, 100.0, 0),
            interval(&s.false_alarms_per_min_interval, 1.0, 2),
            interval(&s.median_onset_latency_interval_ms, 1.0, 0),
            interval(&s.p90_onset_latency_interval_ms, 1.0, 0),
            interval(&s.median_distance_interval_m, 1.0, 2),
        );
        let _ = writeln!(
            out,
            "\nDetection rate: {}; median onset latency: {} in sim time, {} with each detection frame's measured processing time (median {} a frame); false alarms: {} ({:.2}/min, {} on nobody); re-decisions: {}; decisions carried to a further person: {}; identity switches: {}; untested people: {}",
            s.detection_rate
                .map_or("n/a".to_owned(), |r| format!("{:.0} %", 100.0 * r)),
            ms(s.median_onset_latency_ms),
            ms(s.median_onset_latency_with_compute_ms),
            s.median_compute_ms
                .map_or("–".to_owned(), |v| format!("{v:.0} ms")),
            s.false_alarms,
            s.false_alarms_per_min,
            s.spurious_decisions,
            s.repeat_decisions,
            s.handover_decisions,
            s.identity_switches,
            s.untested_people
        );
        let c = &s.coverage;
        let _ = writeln!(
            out,
            "\nFrame level: {}\n\nSequence level: {}\n\nCoverage: the metrics score {} of {} person-frames ({}); not in view {}, not tracked {}, warming up {}",
            metric(&s.frame_metrics),
            metric(&s.sequence_metrics),
            c.scored,
            c.frames,
            s.coverage_share
                .map_or("–".to_owned(), |v| format!("{:.0} %", 100.0 * v)),
            c.not_seen,
            c.not_tracked,
            c.warming_up
        );
    }

    /// JUnit XML: one test case per scenario.
    #[must_use]
    pub fn junit(&self) -> String {
        let escape = |s: &str| {
            s.replace('&', "&amp;")
                .replace('<', "&lt;")
                .replace('>', "&gt;")
                .replace('"', "&quot;")
        };
        let failures = self.scenarios.iter().filter(|s| !s.passed).count();
        let time: f64 = self.scenarios.iter().map(|s| s.wall_s).sum();
        let mut out = format!(
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites>\n  <testsuite name=\"{}\" tests=\"{}\" failures=\"{failures}\" skipped=\"{}\" time=\"{time:.3}\">\n",
            escape(&self.suite),
            self.scenarios.len() + self.not_run.len(),
            self.not_run.len()
        );
        for name in &self.not_run {
            let _ = writeln!(
                out,
                "    <testcase classname=\"{}\" name=\"{}\" time=\"0\"><skipped message=\"not run: the run stopped before this case\"/></testcase>",
                escape(&self.suite),
                escape(name)
            );
        }
        for s in &self.scenarios {
            let _ = write!(
                out,
                "    <testcase classname=\"{}\" name=\"{}\" time=\"{:.3}\"",
                escape(&s.file),
                escape(&s.name),
                s.wall_s
            );
            if s.passed && s.warnings.is_empty() {
                out.push_str("/>\n");
                continue;
            }
            out.push_str(">\n");
            if !s.passed {
                let _ = writeln!(
                    out,
                    "      <failure message=\"{}\"/>",
                    escape(&s.reasons.join("; "))
                );
            }
            if !s.warnings.is_empty() {
                let _ = writeln!(
                    out,
                    "      <system-out>{}</system-out>",
                    escape(&s.warnings.join("\n"))
                );
            }
            out.push_str("    </testcase>\n");
        }
        out.push_str("  </testsuite>\n</testsuites>\n");
        out
    }
}
