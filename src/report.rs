//! A suite's report: every case's score, the totals and the paper's frame- and sequence-level
//! metrics, written as JSON, Markdown and JUnit XML.

use std::fmt::Write as _;
use std::path::Path;

use hri_intent::metrics::{SequenceRule, frame_metrics, sequence_metrics, sequence_windows};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::score::{PersonScore, ScenarioScore};

/// A suite's report.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Report {
    /// What was run.
    pub suite: String,
    /// lockstep or realtime.
    pub mode: String,
    /// τ and k_run of the decision rule.
    pub tau: f64,
    /// k_run.
    pub k_run: usize,
    /// Every scenario.
    pub scenarios: Vec<ScenarioScore>,
    /// Totals.
    pub summary: Summary,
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
    /// Median onset latency, ms.
    pub median_onset_latency_ms: Option<f64>,
    /// False alarms.
    pub false_alarms: usize,
    /// Per minute of sim time.
    pub false_alarms_per_min: f64,
    /// Frame-level AUROC, macro-F1, balanced accuracy (null when a class is missing).
    pub frame_metrics: Option<hri_intent::metrics::LevelMetrics>,
    /// Sequence-level (15-frame windows, ≥ 7 positive; predicted by the k_run rule).
    pub sequence_metrics: Option<hri_intent::metrics::LevelMetrics>,
}

impl Report {
    /// Totals over `scenarios`.
    #[must_use]
    pub fn new(
        suite: &str,
        mode: &str,
        tau: f64,
        k_run: usize,
        scenarios: Vec<ScenarioScore>,
    ) -> Self {
        let intending: Vec<&PersonScore> = scenarios
            .iter()
            .flat_map(|s| &s.people)
            .filter(|p| p.intends)
            .collect();
        let mut latencies: Vec<f64> = intending
            .iter()
            .filter_map(|p| p.onset_latency_ms)
            .collect();
        latencies.sort_by(f64::total_cmp);
        let false_alarms = scenarios
            .iter()
            .flat_map(|s| &s.people)
            .filter(|p| p.false_alarm)
            .count();
        let minutes: f64 = scenarios.iter().map(|s| s.duration_s).sum::<f64>() / 60.0;
        let (mut labels, mut probabilities) = (Vec::new(), Vec::new());
        let (mut window_truth, mut window_scores) = (Vec::new(), Vec::new());
        let rule = SequenceRule {
            k_run,
            ..SequenceRule::default()
        };
        for (l, p) in scenarios.iter().flat_map(|s| &s.traces) {
            let p: Vec<f64> = p.iter().map(|v| v.unwrap_or(0.0)).collect();
            let p = &p;
            labels.extend_from_slice(l);
            probabilities.extend_from_slice(p);
            if let Ok((t, s)) = sequence_windows(l, p, &rule) {
                window_truth.extend(t);
                window_scores.extend(s);
            }
        }
        let summary = Summary {
            scenarios: scenarios.len(),
            passed: scenarios.iter().filter(|s| s.passed).count(),
            detection_rate: (!intending.is_empty()).then(|| {
                intending.iter().filter(|p| p.detected).count() as f64 / intending.len() as f64
            }),
            median_onset_latency_ms: (!latencies.is_empty())
                .then(|| latencies[latencies.len() / 2]),
            false_alarms,
            false_alarms_per_min: if minutes > 0.0 {
                false_alarms as f64 / minutes
            } else {
                0.0
            },
            frame_metrics: frame_metrics(&labels, &probabilities, tau).ok(),
            sequence_metrics: sequence_metrics(&window_truth, &window_scores, tau).ok(),
        };
        Self {
            suite: suite.to_owned(),
            mode: mode.to_owned(),
            tau,
            k_run,
            scenarios,
            summary,
        }
    }

    /// The Markdown summary table.
    #[must_use]
    pub fn markdown(&self) -> String {
        let mut out = String::new();
        let s = &self.summary;
        let _ = writeln!(out, "# hri-bench report: {}\n", self.suite);
        let _ = writeln!(
            out,
            "{} of {} scenarios passed · mode {} · τ = {} · k_run = {}\n",
            s.passed, s.scenarios, self.mode, self.tau, self.k_run
        );
        let _ = writeln!(
            out,
            "| scenario | result | person | intent | onset latency | detected | false alarm | arm response |"
        );
        let _ = writeln!(out, "|---|---|---|---|---|---|---|---|");
        let ms = |v: Option<f64>| v.map_or("–".to_owned(), |v| format!("{:+.0} ms", v));
        for scenario in &self.scenarios {
            for (i, p) in scenario.people.iter().enumerate() {
                let _ = writeln!(
                    out,
                    "| {} | {} | {} | {} | {} | {} | {} | {} |",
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
                    if p.detected { "yes" } else { "no" },
                    if p.false_alarm { "**yes**" } else { "no" },
                    ms(p.response_latency_ms),
                );
            }
        }
        let _ = writeln!(out);
        for scenario in self.scenarios.iter().filter(|s| !s.passed) {
            let _ = writeln!(out, "- {}: {}", scenario.name, scenario.reasons.join("; "));
        }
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
            "\nDetection rate: {}; median onset latency: {}; false alarms: {} ({:.2}/min)",
            s.detection_rate
                .map_or("n/a".to_owned(), |r| format!("{:.0} %", 100.0 * r)),
            ms(s.median_onset_latency_ms),
            s.false_alarms,
            s.false_alarms_per_min
        );
        let _ = writeln!(
            out,
            "\nFrame level: {}\n\nSequence level: {}",
            metric(&s.frame_metrics),
            metric(&s.sequence_metrics)
        );
        out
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
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites>\n  <testsuite name=\"{}\" tests=\"{}\" failures=\"{failures}\" time=\"{time:.3}\">\n",
            escape(&self.suite),
            self.scenarios.len()
        );
        for s in &self.scenarios {
            let _ = write!(
                out,
                "    <testcase classname=\"{}\" name=\"{}\" time=\"{:.3}\"",
                escape(&s.file),
                escape(&s.name),
                s.wall_s
            );
            if s.passed {
                out.push_str("/>\n");
            } else {
                let _ = write!(
                    out,
                    ">\n      <failure message=\"{}\"/>\n    </testcase>\n",
                    escape(&s.reasons.join("; "))
                );
            }
        }
        out.push_str("  </testsuite>\n</testsuites>\n");
        out
    }

    /// Writes `report.json`, `report.md` and `junit.xml` into `dir`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        crate::error::create_dir(dir)?;
        let json = serde_json::to_string_pretty(self)
            .map_err(|e| Error::invalid("report", e.to_string()))?;
        for (name, text) in [
            ("report.json", json),
            ("report.md", self.markdown()),
            ("junit.xml", self.junit()),
        ] {
            crate::error::write(&dir.join(name), text)?;
        }
        Ok(())
    }
}
