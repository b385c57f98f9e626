//! Scoring: per person, the signed onset latency of the decision against the scripted truth,
//! detection, false alarms and the arm's response; per suite, the paper's frame- and
//! sequence-level metrics. Reports as JSON, Markdown and JUnit XML.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context;
use hri_intent::metrics::{SequenceRule, frame_metrics, sequence_metrics, sequence_windows};
use hri_perception::iou;
use hri_scenarios::Case;
use serde::{Deserialize, Serialize};

use crate::topics::{ArmCommand, IntentMessage};
use crate::world::LabelledTruth;

/// What the scorer keeps of one frame.
#[derive(Debug, Clone)]
pub struct FrameRecord {
    /// Frame index.
    pub frame: u64,
    /// Sim time, s.
    pub time: f64,
    /// Truth.
    pub truth: Vec<LabelledTruth>,
    /// The intent node's answer, if it came.
    pub intent: Option<IntentMessage>,
    /// The arm controller's answer, if it came.
    pub command: Option<ArmCommand>,
    /// Arm moving at this frame.
    pub arm_moving: bool,
    /// Perception's raw 58 features per track id (for dataset export).
    pub features: Vec<(u32, [f32; hri_intent::features::FEATURE_DIM])>,
}

/// One exported feature row: person, frame, time, the track's features, the person's label.
pub type ExportRow = (u32, u64, f64, [f32; hri_intent::features::FEATURE_DIM], u8);

/// Score of one person.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PersonScore {
    /// Person id.
    pub id: u32,
    /// Whether the script gives them an intent.
    pub intends: bool,
    /// Truth onset, s.
    pub onset_s: Option<f64>,
    /// First decision on one of their tracks, s.
    pub decision_s: Option<f64>,
    /// decision − onset, ms (negative = early); null if missed or no intent.
    pub onset_latency_ms: Option<f64>,
    /// The same in frames.
    pub onset_latency_frames: Option<i64>,
    /// A decision was made for a person with intent.
    pub detected: bool,
    /// A decision was made for a person without intent.
    pub false_alarm: bool,
    /// onset → the arm starts its greeting, ms.
    pub response_latency_ms: Option<f64>,
    /// onset → greeting pose reached, ms.
    pub greeting_latency_ms: Option<f64>,
    /// Perception track ids matched to this person.
    pub tracks: Vec<u32>,
}

/// Score of one scenario case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioScore {
    /// Case name.
    pub name: String,
    /// Source file.
    pub file: String,
    /// Whether every criterion held.
    pub passed: bool,
    /// Why it failed.
    pub reasons: Vec<String>,
    /// Frames run.
    pub frames: u64,
    /// Sim seconds run.
    pub duration_s: f64,
    /// Wall seconds, setting up the world and starting the nodes included.
    pub wall_s: f64,
    /// Wall seconds of the frame loop alone (frame 0 published to the last answer): the case's
    /// real-time factor is `duration_s / loop_wall_s`.
    pub loop_wall_s: f64,
    /// Per person.
    pub people: Vec<PersonScore>,
    /// Per-frame (label, probability) of each person, for the suite metrics.
    #[serde(skip)]
    pub traces: Vec<(Vec<u8>, Vec<f64>)>,
    /// Perception features of the tracks matched to each person, with the person's label.
    #[serde(skip)]
    pub rows: Vec<ExportRow>,
}

/// Associates tracks to people by box IoU votes and scores every person. `check_response`:
/// whether the arm's response is part of the criteria (not in a replay, which has no arm).
#[must_use]
pub fn score_case(
    case: &Case,
    frames: &[FrameRecord],
    frame_period: f64,
    check_response: bool,
) -> ScenarioScore {
    let mut votes: BTreeMap<u32, BTreeMap<u32, usize>> = BTreeMap::new();
    for record in frames {
        let Some(intent) = &record.intent else {
            continue;
        };
        for track in &intent.tracks {
            let bbox = track.bbox;
            let best = record
                .truth
                .iter()
                .filter_map(|t| {
                    t.truth.bbox.map(|b| {
                        let b = b.map(|v| v as f32);
                        (t.id, iou(bbox, b))
                    })
                })
                .filter(|(_, overlap)| *overlap >= 0.3)
                .max_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((person, _)) = best {
                *votes
                    .entry(track.track_id)
                    .or_default()
                    .entry(person)
                    .or_default() += 1;
            }
        }
    }
    let owner: BTreeMap<u32, u32> = votes
        .iter()
        .filter_map(|(track, people)| {
            people
                .iter()
                .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
                .map(|(person, _)| (*track, *person))
        })
        .collect();
    let mut people = Vec::new();
    let mut traces = Vec::new();
    let mut reasons = Vec::new();
    for person in &case.people {
        let tracks: Vec<u32> = owner
            .iter()
            .filter(|(_, p)| **p == person.id)
            .map(|(t, _)| *t)
            .collect();
        let intends = person.intent_from.is_some();
        let onset = frames
            .iter()
            .flat_map(|f| f.truth.iter())
            .find(|t| t.id == person.id && t.onset.is_some())
            .and_then(|t| t.onset);
        let mut decision_frame = None;
        let (mut labels, mut probabilities) = (Vec::new(), Vec::new());
        for record in frames {
            let Some(truth) = record.truth.iter().find(|t| t.id == person.id) else {
                continue;
            };
            let mine: Vec<_> = record
                .intent
                .iter()
                .flat_map(|i| i.tracks.iter())
                .filter(|t| tracks.contains(&t.track_id))
                .collect();
            if decision_frame.is_none() && mine.iter().any(|t| t.decided) {
                decision_frame = Some(record);
            }
            labels.push(truth.label);
            probabilities.push(mine.iter().map(|t| t.probability).fold(0.0, f64::max));
        }
        traces.push((labels, probabilities));
        let decision_s = decision_frame.map(|r| r.time);
        let detected = intends && decision_s.is_some();
        let false_alarm = !intends && decision_s.is_some();
        let latency = match (onset, decision_s) {
            (Some(o), Some(d)) if intends => Some(d - o),
            _ => None,
        };
        let (mut response, mut greeting) = (None, None);
        if let (Some(onset), Some(decision)) = (onset, decision_frame) {
            let start = frames
                .iter()
                .filter(|r| r.frame >= decision.frame)
                .find(|r| {
                    r.arm_moving
                        && r.command
                            .as_ref()
                            .is_some_and(|c| c.behaviour.starts_with("greet"))
                });
            if let Some(start) = start {
                response = Some((start.time - onset) * 1e3);
                greeting = frames
                    .iter()
                    .filter(|r| r.frame > start.frame)
                    .find(|r| !r.arm_moving)
                    .map(|r| (r.time - onset) * 1e3);
            }
        }
        let criteria = &case.criteria;
        if intends {
            match latency {
                None => reasons.push(format!("person {}: intent never detected", person.id)),
                Some(l) if l < criteria.onset_window[0] || l > criteria.onset_window[1] => reasons
                    .push(format!(
                        "person {}: detected {l:+.2} s from onset, outside [{}, {}] s",
                        person.id, criteria.onset_window[0], criteria.onset_window[1]
                    )),
                Some(_) => {}
            }
            if detected && check_response {
                match response {
                    None => reasons.push(format!(
                        "person {}: the arm never started a greeting",
                        person.id
                    )),
                    Some(ms) if ms / 1e3 > criteria.response_within => reasons.push(format!(
                        "person {}: arm responded {:.2} s after onset, more than {} s",
                        person.id,
                        ms / 1e3,
                        criteria.response_within
                    )),
                    Some(_) => {}
                }
            }
        } else if false_alarm && !criteria.allow_false_alarms {
            reasons.push(format!(
                "person {}: false alarm at {:.2} s (no intent in the script)",
                person.id,
                decision_s.unwrap_or_default()
            ));
        }
        people.push(PersonScore {
            id: person.id,
            intends,
            onset_s: onset,
            decision_s,
            onset_latency_ms: latency.map(|l| l * 1e3),
            onset_latency_frames: latency.map(|l| (l / frame_period).round() as i64),
            detected,
            false_alarm,
            response_latency_ms: response,
            greeting_latency_ms: greeting,
            tracks,
        });
    }
    let mut rows = Vec::new();
    for record in frames {
        for (track, features) in &record.features {
            let Some(person) = owner.get(track) else {
                continue;
            };
            if let Some(truth) = record.truth.iter().find(|t| t.id == *person) {
                rows.push((*person, record.frame, record.time, *features, truth.label));
            }
        }
    }
    ScenarioScore {
        name: case.name.clone(),
        file: case.source.display().to_string(),
        passed: reasons.is_empty(),
        reasons,
        frames: frames.len() as u64,
        duration_s: frames.len() as f64 * frame_period,
        wall_s: 0.0,
        loop_wall_s: 0.0,
        people,
        traces,
        rows,
    }
}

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
    pub fn write(&self, dir: &Path) -> anyhow::Result<()> {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create the report folder", dir.display()))?;
        for (name, text) in [
            ("report.json", serde_json::to_string_pretty(self)?),
            ("report.md", self.markdown()),
            ("junit.xml", self.junit()),
        ] {
            let path = dir.join(name);
            std::fs::write(&path, text)
                .with_context(|| format!("{}: cannot write", path.display()))?;
        }
        Ok(())
    }
}
