//! Comparing two reports of the same suite (a baseline a team accepted, and a change): cases
//! paired by name, which ones newly fail or pass, and per script and for the suite the
//! difference in detection rate, false alarms per minute and median onset latency with a
//! paired bootstrap 95 % interval (the paired cases resampled together). A metric has
//! *regressed* when its interval lies wholly on the worse side of zero and the difference is
//! worse than the threshold the user allows; *improved* when its interval lies wholly on the
//! better side; otherwise there is no significant change. This is the CI gate.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::reporting::report::{Report, RunSettings, script_of};
use crate::reporting::score::ScenarioScore;
use crate::reporting::stats::{BOOTSTRAP_RESAMPLES, Estimate, median};

/// What counts as a regression.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Thresholds {
    /// Allowed increase of the median onset latency, ms (default 100).
    pub max_latency_regression_ms: f64,
    /// Allowed drop of the detection rate, as a share (default 0.05).
    pub max_detection_drop: f64,
    /// Allowed increase of false alarms per minute (default 0.1).
    pub max_false_alarm_increase_per_min: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Self {
            max_latency_regression_ms: 100.0,
            max_detection_drop: 0.05,
            max_false_alarm_increase_per_min: 0.1,
        }
    }
}

/// A metric's verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Significantly worse, and by more than allowed.
    Regressed,
    /// Significantly better.
    Improved,
    /// Neither.
    NoSignificantChange,
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Regressed => "regressed",
            Self::Improved => "improved",
            Self::NoSignificantChange => "no significant change",
        })
    }
}

/// One metric, baseline against new.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricComparison {
    /// `detection_rate`, `false_alarms_per_min` or `median_onset_latency_ms`.
    pub metric: String,
    /// On the baseline's paired cases.
    pub baseline: Option<f64>,
    /// On the new report's paired cases.
    pub new: Option<f64>,
    /// new − baseline with its paired bootstrap 95 % interval.
    pub difference: Option<Estimate>,
    /// How much worse is allowed.
    pub threshold: f64,
    /// The verdict.
    pub verdict: Verdict,
}

/// The comparison of a group of paired cases (one script, or the whole suite).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroupComparison {
    /// The script, or `suite`.
    pub name: String,
    /// Paired cases.
    pub cases: usize,
    /// Detection rate, false alarms per minute, median latency.
    pub metrics: Vec<MetricComparison>,
}

/// Two reports compared.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// The baseline's settings.
    pub baseline: RunSettings,
    /// The new report's settings.
    pub new: RunSettings,
    /// The thresholds used.
    pub thresholds: Thresholds,
    /// Cases in both.
    pub paired: usize,
    /// Passed in the baseline, failed in the new report.
    pub newly_failing: Vec<String>,
    /// Failed in the baseline, passed in the new report.
    pub newly_passing: Vec<String>,
    /// Cases only in one of them (not compared).
    pub unpaired: Vec<String>,
    /// The whole suite.
    pub suite: GroupComparison,
    /// Per script.
    pub scripts: Vec<GroupComparison>,
    /// Whether any metric of the suite or of a script regressed: the gate.
    pub regressed: bool,
    /// What limits the comparison (too few paired cases for its intervals to say much).
    #[serde(default)]
    pub warnings: Vec<String>,
}

/// Paired cases below which `compare` warns: a bootstrap over fewer says little, and its
/// interval is wide or degenerate.
pub const MIN_PAIRED_CASES: usize = 10;

/// Reads a report: a `report.json` file or a report folder holding one.
pub fn read_report(path: &Path) -> Result<Report> {
    let file = if path.is_dir() {
        path.join("report.json")
    } else {
        path.to_path_buf()
    };
    let bytes = crate::error::read(&file)?;
    serde_json::from_slice(&bytes)
        .map_err(|e| Error::bad_file(&file, format!("not an hri-bench report.json: {e}")))
}

/// Per case: (intending people, detected, false alarms, minutes, latencies).
#[derive(Debug, Clone)]
struct CaseFigures {
    intending: usize,
    detected: usize,
    false_alarms: usize,
    minutes: f64,
    latencies: Vec<f64>,
}

fn figures(score: &ScenarioScore) -> CaseFigures {
    let intending: Vec<_> = score.people.iter().filter(|p| p.intends).collect();
    CaseFigures {
        intending: intending.len(),
        detected: intending.iter().filter(|p| p.detected).count(),
        false_alarms: score
            .decisions
            .iter()
            .filter(|d| d.kind.is_false_alarm())
            .count(),
        minutes: score.duration_s / 60.0,
        latencies: intending
            .iter()
            .filter_map(|p| p.onset_latency_ms)
            .collect(),
    }
}

/// A metric over some cases.
type Metric = fn(&[&CaseFigures]) -> Option<f64>;

fn detection_rate(cases: &[&CaseFigures]) -> Option<f64> {
    let intending: usize = cases.iter().map(|c| c.intending).sum();
    (intending > 0)
        .then(|| cases.iter().map(|c| c.detected).sum::<usize>() as f64 / intending as f64)
}

fn false_alarms_per_min(cases: &[&CaseFigures]) -> Option<f64> {
    let minutes: f64 = cases.iter().map(|c| c.minutes).sum();
    (minutes > 0.0).then(|| cases.iter().map(|c| c.false_alarms).sum::<usize>() as f64 / minutes)
}

fn median_latency(cases: &[&CaseFigures]) -> Option<f64> {
    let latencies: Vec<f64> = cases
        .iter()
        .flat_map(|c| c.latencies.iter().copied())
        .collect();
    (!latencies.is_empty()).then(|| median(&latencies))
}

/// The paired bootstrap of `metric(new) − metric(baseline)` over paired cases.
fn paired_difference(
    pairs: &[(CaseFigures, CaseFigures)],
    metric: Metric,
    seed: u64,
) -> Option<Estimate> {
    let baseline: Vec<&CaseFigures> = pairs.iter().map(|p| &p.0).collect();
    let new: Vec<&CaseFigures> = pairs.iter().map(|p| &p.1).collect();
    let value = metric(&new)? - metric(&baseline)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut differences = Vec::with_capacity(BOOTSTRAP_RESAMPLES);
    let (mut b, mut n) = (
        Vec::with_capacity(pairs.len()),
        Vec::with_capacity(pairs.len()),
    );
    for _ in 0..BOOTSTRAP_RESAMPLES {
        b.clear();
        n.clear();
        for _ in 0..pairs.len() {
            let i = rng.random_range(0..pairs.len());
            b.push(&pairs[i].0);
            n.push(&pairs[i].1);
        }
        if let (Some(x), Some(y)) = (metric(&n), metric(&b)) {
            differences.push(x - y);
        }
    }
    if differences.is_empty() {
        return None;
    }
    Some(Estimate {
        value,
        low: crate::reporting::stats::quantile(&differences, 0.025),
        high: crate::reporting::stats::quantile(&differences, 0.975),
    })
}

/// `worse` is +1 when a larger value is worse (latency, false alarms), −1 when smaller is.
fn verdict(difference: Option<Estimate>, worse: f64, threshold: f64) -> Verdict {
    let Some(d) = difference else {
        return Verdict::NoSignificantChange;
    };
    let (worsening, low, high) = if worse > 0.0 {
        (d.value, d.low, d.high)
    } else {
        (-d.value, -d.high, -d.low)
    };
    if low > 0.0 && worsening > threshold {
        Verdict::Regressed
    } else if high < 0.0 {
        Verdict::Improved
    } else {
        Verdict::NoSignificantChange
    }
}

fn compare_group(
    name: &str,
    pairs: &[(CaseFigures, CaseFigures)],
    thresholds: &Thresholds,
) -> GroupComparison {
    let mut digest = crate::wire::digest::Digest::new();
    digest.update_bytes(name.as_bytes());
    let seed = digest.value();
    let metrics: [(&str, Metric, f64, f64); 3] = [
        (
            "detection_rate",
            detection_rate,
            -1.0,
            thresholds.max_detection_drop,
        ),
        (
            "false_alarms_per_min",
            false_alarms_per_min,
            1.0,
            thresholds.max_false_alarm_increase_per_min,
        ),
        (
            "median_onset_latency_ms",
            median_latency,
            1.0,
            thresholds.max_latency_regression_ms,
        ),
    ];
    let baseline: Vec<&CaseFigures> = pairs.iter().map(|p| &p.0).collect();
    let new: Vec<&CaseFigures> = pairs.iter().map(|p| &p.1).collect();
    GroupComparison {
        name: name.to_owned(),
        cases: pairs.len(),
        metrics: metrics
            .iter()
            .enumerate()
            .map(|(i, (metric, f, worse, threshold))| {
                let difference = paired_difference(pairs, *f, seed.wrapping_add(i as u64));
                MetricComparison {
                    metric: (*metric).to_owned(),
                    baseline: f(&baseline),
                    new: f(&new),
                    difference,
                    threshold: *threshold,
                    verdict: verdict(difference, *worse, *threshold),
                }
            })
            .collect(),
    }
}

/// Whether two runs were made with the same suite and decision rule; an error that says how
/// they differ when not.
fn same_settings(a: &RunSettings, b: &RunSettings) -> Result<()> {
    let same = |x: &RunSettings, y: &RunSettings| {
        x.suite == y.suite
            && x.mode == y.mode
            && x.rule == y.rule
            && x.latency_frames == y.latency_frames
    };
    if !same(a, b) {
        return Err(Error::invalid(
            "compare",
            format!(
                "the reports were run differently (baseline: suite {:?}, {} τ = {} k_run = {} window = {} latency {}; new: suite {:?}, {} τ = {} k_run = {} window = {} latency {}); compare runs of the same suite and settings, or pass --allow-different-settings",
                a.suite,
                a.mode,
                a.rule.tau,
                a.rule.k_run,
                a.rule.window,
                a.latency_frames,
                b.suite,
                b.mode,
                b.rule.tau,
                b.rule.k_run,
                b.rule.window,
                b.latency_frames
            ),
        ));
    }
    Ok(())
}

/// Compares `new` with `baseline`. Refuses reports of different suites or settings (mode,
/// τ, k_run, latency) unless `allow_different_settings`; the models may differ (that is what
/// one compares).
pub fn compare(
    baseline: &Report,
    new: &Report,
    thresholds: Thresholds,
    allow_different_settings: bool,
) -> Result<Comparison> {
    let (a, b) = (baseline.settings(), new.settings());
    if !allow_different_settings {
        same_settings(&a, &b)?;
    }
    let by_name: BTreeMap<&str, &ScenarioScore> = baseline
        .scenarios
        .iter()
        .map(|s| (s.name.as_str(), s))
        .collect();
    let new_names: BTreeMap<&str, &ScenarioScore> =
        new.scenarios.iter().map(|s| (s.name.as_str(), s)).collect();
    let mut pairs: Vec<(&str, &ScenarioScore, &ScenarioScore)> = Vec::new();
    let mut unpaired = Vec::new();
    for (name, score) in &by_name {
        match new_names.get(name) {
            Some(other) => pairs.push((name, score, other)),
            None => unpaired.push(format!("{name} (baseline only)")),
        }
    }
    for name in new_names.keys().filter(|n| !by_name.contains_key(*n)) {
        unpaired.push(format!("{name} (new only)"));
    }
    if pairs.is_empty() {
        return Err(Error::invalid(
            "compare",
            "the reports share no case (cases are paired by name, e.g. library-direct-approach#0)",
        ));
    }
    let newly_failing = pairs
        .iter()
        .filter(|(_, a, b)| a.passed && !b.passed)
        .map(|(n, _, _)| (*n).to_owned())
        .collect();
    let newly_passing = pairs
        .iter()
        .filter(|(_, a, b)| !a.passed && b.passed)
        .map(|(n, _, _)| (*n).to_owned())
        .collect();
    let figures_of =
        |subset: &[&(&str, &ScenarioScore, &ScenarioScore)]| -> Vec<(CaseFigures, CaseFigures)> {
            subset
                .iter()
                .map(|(_, a, b)| (figures(a), figures(b)))
                .collect()
        };
    let all: Vec<&(&str, &ScenarioScore, &ScenarioScore)> = pairs.iter().collect();
    let suite = compare_group("suite", &figures_of(&all), &thresholds);
    let mut scripts_seen: Vec<&str> = Vec::new();
    for (name, _, _) in &pairs {
        let script = script_of(name);
        if !scripts_seen.contains(&script) {
            scripts_seen.push(script);
        }
    }
    let scripts: Vec<GroupComparison> = scripts_seen
        .iter()
        .map(|script| {
            let subset: Vec<&(&str, &ScenarioScore, &ScenarioScore)> = pairs
                .iter()
                .filter(|(n, _, _)| script_of(n) == *script)
                .collect();
            compare_group(script, &figures_of(&subset), &thresholds)
        })
        .collect();
    let regressed = std::iter::once(&suite)
        .chain(&scripts)
        .flat_map(|g| &g.metrics)
        .any(|m| m.verdict == Verdict::Regressed);
    let mut warnings = Vec::new();
    if pairs.len() < MIN_PAIRED_CASES {
        warnings.push(format!(
            "only {} paired cases (fewer than {MIN_PAIRED_CASES}): the intervals say little; run more variants of each script (--variants) in both reports",
            pairs.len()
        ));
    }
    Ok(Comparison {
        baseline: a,
        new: b,
        thresholds,
        paired: pairs.len(),
        warnings,
        newly_failing,
        newly_passing,
        unpaired,
        suite,
        scripts,
        regressed,
    })
}

impl Comparison {
    /// Markdown: the verdict, the suite's metrics, the scripts', the cases that changed.
    #[must_use]
    pub fn markdown(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "# hri-bench compare: {}\n\nbaseline model {} · new model {} · {} paired cases · verdict: **{}**\n",
            self.new.suite,
            self.baseline.model,
            self.new.model,
            self.paired,
            if self.regressed {
                "REGRESSED"
            } else {
                "no significant regression"
            }
        );
        for warning in &self.warnings {
            let _ = writeln!(out, "**Warning:** {warning}\n");
        }
        let _ = writeln!(
            out,
            "| group | metric | baseline | new | new − baseline [95 % paired bootstrap] | allowed | verdict |\n|---|---|---|---|---|---|---|"
        );
        let value = |v: Option<f64>| v.map_or("–".to_owned(), |v| format!("{v:.3}"));
        for group in std::iter::once(&self.suite).chain(&self.scripts) {
            for m in &group.metrics {
                let _ = writeln!(
                    out,
                    "| {} ({} cases) | {} | {} | {} | {} | {} | {} |",
                    group.name,
                    group.cases,
                    m.metric,
                    value(m.baseline),
                    value(m.new),
                    m.difference.map_or("–".to_owned(), |d| format!(
                        "{:+.3} [{:+.3}, {:+.3}]",
                        d.value, d.low, d.high
                    )),
                    m.threshold,
                    if m.verdict == Verdict::Regressed {
                        format!("**{}**", m.verdict)
                    } else {
                        m.verdict.to_string()
                    }
                );
            }
        }
        for (title, list) in [
            ("Newly failing", &self.newly_failing),
            ("Newly passing", &self.newly_passing),
            ("Not paired", &self.unpaired),
        ] {
            if !list.is_empty() {
                let _ = writeln!(out, "\n{title}: {}", list.join(", "));
            }
        }
        out
    }

    /// JUnit XML: one test case per group and metric; a regression is a failure.
    #[must_use]
    pub fn junit(&self) -> String {
        let escape = crate::reporting::plot::escape;
        let groups: Vec<&GroupComparison> =
            std::iter::once(&self.suite).chain(&self.scripts).collect();
        let total: usize = groups.iter().map(|g| g.metrics.len()).sum();
        let failures = groups
            .iter()
            .flat_map(|g| &g.metrics)
            .filter(|m| m.verdict == Verdict::Regressed)
            .count();
        let mut out = format!(
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites>\n  <testsuite name=\"compare {}\" tests=\"{total}\" failures=\"{failures}\">\n",
            escape(&self.new.suite)
        );
        for group in groups {
            for m in &group.metrics {
                let _ = write!(
                    out,
                    "    <testcase classname=\"{}\" name=\"{}\"",
                    escape(&group.name),
                    m.metric
                );
                if m.verdict == Verdict::Regressed {
                    let _ = write!(
                        out,
                        ">\n      <failure message=\"{} regressed by {:+.3} (allowed {})\"/>\n    </testcase>\n",
                        m.metric,
                        m.difference.map_or(f64::NAN, |d| d.value),
                        m.threshold
                    );
                } else {
                    out.push_str("/>\n");
                }
            }
        }
        out.push_str("  </testsuite>\n</testsuites>\n");
        out
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::reporting::score::{Coverage, Decision, DecisionKind, PersonScore};

    fn person(latency_ms: Option<f64>) -> PersonScore {
        PersonScore {
            id: 0,
            intends: true,
            onset_s: Some(1.0),
            arrival_s: Some(5.0),
            window_s: Some([0.0, 5.0]),
            decision_s: latency_ms.map(|l| 1.0 + l / 1e3),
            onset_latency_ms: latency_ms,
            onset_latency_frames: None,
            onset_latency_with_compute_ms: None,
            detected: latency_ms.is_some(),
            false_alarm: false,
            false_alarms: 0,
            repeats: 0,
            late: false,
            distance_at_decision_m: None,
            time_to_correct_ms: None,
            response_latency_ms: None,
            greeting_latency_ms: None,
            tracks: vec![1],
            coverage: Coverage::default(),
            untested: false,
        }
    }

    fn case(name: &str, latency_ms: Option<f64>, false_alarms: usize) -> ScenarioScore {
        ScenarioScore {
            name: name.to_owned(),
            file: "x.toml".to_owned(),
            passed: latency_ms.is_some() && false_alarms == 0,
            reasons: Vec::new(),
            frames: 150,
            duration_s: 10.0,
            wall_s: 0.0,
            loop_wall_s: 0.0,
            people: vec![person(latency_ms)],
            decisions: (0..false_alarms)
                .map(|i| Decision {
                    frame: i as u64,
                    time_s: 0.1,
                    track: 2,
                    person: None,
                    kind: DecisionKind::Spurious,
                    handover: false,
                })
                .collect(),
            identity_switches: Vec::new(),
            warnings: Vec::new(),
            min_pass_rate: 1.0,
            median_compute_ms: None,
            trace: None,
            contact_sheet: None,
            traces: Vec::new(),
            faults: None,
            rows: Vec::new(),
        }
    }

    fn report(scenarios: Vec<ScenarioScore>) -> Report {
        Report::new(
            RunSettings {
                suite: "regression".to_owned(),
                mode: "lockstep".to_owned(),
                rule: hri_intent::DetectorConfig::default(),
                latency_frames: 0,
                model: "m".to_owned(),
                perception: "fp32".to_owned(),
            },
            scenarios,
        )
    }

    /// A report's decision rule is one `DetectorConfig`, written flat (`tau`, `k_run`,
    /// `window`) as before it was one type, so older reports without a window still read.
    #[test]
    fn a_report_writes_its_rule_flat_and_reads_reports_without_a_window() {
        let written = report(vec![case("s0#0", Some(500.0), 0)]);
        let mut json = serde_json::to_value(&written).unwrap();
        assert_eq!(
            (
                json["tau"].as_f64(),
                json["k_run"].as_u64(),
                json["window"].as_u64()
            ),
            (Some(0.5), Some(7), Some(15))
        );
        json.as_object_mut().unwrap().remove("window");
        json["k_run"] = 5.into();
        let read: Report = serde_json::from_value(json).unwrap();
        assert_eq!(
            read.rule,
            hri_intent::DetectorConfig {
                tau: 0.5,
                k_run: 5,
                window: 15
            }
        );
    }

    /// 3 scripts × 20 variants with latencies spread 300–900 ms.
    fn suite(shift: impl Fn(usize) -> f64) -> Report {
        let mut scenarios = Vec::new();
        for script in 0..3 {
            for variant in 0..20 {
                let i = script * 20 + variant;
                let latency = 300.0 + ((i * 37) % 61) as f64 * 10.0 + shift(i);
                scenarios.push(case(&format!("s{script}#{variant}"), Some(latency), 0));
            }
        }
        report(scenarios)
    }

    #[test]
    fn a_planted_regression_is_flagged_and_noise_is_not() {
        let baseline = suite(|_| 0.0);
        // Every latency 300 ms later: significant and beyond the 100 ms allowed.
        let slower = suite(|_| 300.0);
        let c = compare(&baseline, &slower, Thresholds::default(), false).unwrap();
        assert!(c.regressed);
        let latency = &c.suite.metrics[2];
        assert_eq!(latency.verdict, Verdict::Regressed, "{latency:?}");
        let d = latency.difference.unwrap();
        assert!(d.low > 200.0 && d.high < 400.0, "{d:?}");
        assert_eq!(c.paired, 60);
        assert!(c.warnings.is_empty(), "{:?}", c.warnings);
        // Three paired cases: compared, with a warning that says the intervals say little.
        let few = report(baseline.scenarios[..3].to_vec());
        let c = compare(&few, &few, Thresholds::default(), false).unwrap();
        assert_eq!(c.paired, 3);
        assert!(
            c.warnings[0].contains("only 3 paired cases"),
            "{:?}",
            c.warnings
        );
        assert!(c.markdown().contains("only 3 paired cases"));
        // Noise: each case ±40 ms, no systematic shift.
        let noisy = suite(|i| if i % 2 == 0 { 40.0 } else { -40.0 });
        let c = compare(&baseline, &noisy, Thresholds::default(), false).unwrap();
        assert!(!c.regressed, "{}", c.markdown());
        assert_eq!(c.suite.metrics[2].verdict, Verdict::NoSignificantChange);
        // Faster by 300 ms: improved.
        let faster = suite(|_| -300.0);
        let c = compare(&baseline, &faster, Thresholds::default(), false).unwrap();
        assert_eq!(c.suite.metrics[2].verdict, Verdict::Improved);
        assert!(!c.regressed);
    }

    #[test]
    fn lost_detections_and_new_false_alarms_are_regressions() {
        let baseline = suite(|_| 0.0);
        let mut worse = suite(|_| 0.0);
        for (i, s) in worse.scenarios.iter_mut().enumerate() {
            if i % 3 == 0 {
                *s = case(&s.name, None, 2);
            }
        }
        let worse = report(worse.scenarios);
        let c = compare(&baseline, &worse, Thresholds::default(), false).unwrap();
        assert_eq!(
            c.suite.metrics[0].verdict,
            Verdict::Regressed,
            "{}",
            c.markdown()
        );
        assert_eq!(c.suite.metrics[1].verdict, Verdict::Regressed);
        assert_eq!(c.newly_failing.len(), 20);
        assert!(c.junit().contains("failures=\"") && c.junit().contains("<failure"));
    }

    #[test]
    fn different_suites_or_settings_are_refused_unless_asked() {
        let baseline = suite(|_| 0.0);
        let mut other = suite(|_| 0.0);
        other.rule.tau = 0.7;
        let error = compare(&baseline, &other, Thresholds::default(), false)
            .err()
            .unwrap()
            .to_string();
        assert!(
            error.contains("run differently") && error.contains("τ = 0.7"),
            "{error}"
        );
        assert!(compare(&baseline, &other, Thresholds::default(), true).is_ok());
        let mut unrelated = report(vec![case("t#0", Some(100.0), 0)]);
        unrelated.suite = "regression".to_owned();
        let error = compare(&baseline, &unrelated, Thresholds::default(), false)
            .err()
            .unwrap()
            .to_string();
        assert!(error.contains("share no case"), "{error}");
    }
}
