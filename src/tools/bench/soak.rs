//! `hri-bench bench soak`: many cases in one process with the resident memory (RSS) sampled
//! after each, to show it stays flat. Two parts, as a nightly run meets them:
//!
//! 1. **Oracle cases**: the sim's truth with noise through the intent node's own logic
//!    ([`IntentTask`]: the model and one online detector per person), case after case, with
//!    one task reset between cases as the node does.
//! 2. **Full-perception cases**: one [`run_suite`] over the cases, the nodes (rendering,
//!    ONNX Runtime, Zenoh) living across all of them, as in `hri-bench test`.
//!
//! Cases cycle through every variant of the shipped regression suites. Growth is the slope of
//! a least-squares line through the samples after the first tenth of the cases (allocator
//! arenas and caches fill there), per 100 cases, beside the spread of those samples (the
//! noise it is to be read against).

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use hri_intent::DetectorConfig;
use hri_scenarios::Case;
use indicatif::ProgressBar;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::models::dataset::{DEFAULT_ORACLE_NOISE, oracle_samples};
use crate::running::nodes::IntentTask;
use crate::running::suite::{SuiteOptions, run_suite};

/// What `bench soak` runs.
#[derive(Debug, Clone)]
pub struct SoakOptions {
    /// Oracle cases (0: skip the part).
    pub oracle_cases: usize,
    /// Full-perception cases (0: skip the part).
    pub perception_cases: usize,
    /// The intent model.
    pub model: PathBuf,
}

/// One part's memory over its cases.
#[derive(Debug, Clone, Serialize)]
pub struct SoakPart {
    /// `oracle` or `perception`.
    pub part: String,
    /// Cases run.
    pub cases: usize,
    /// Frames run.
    pub frames: u64,
    /// Wall-clock seconds.
    pub wall_s: f64,
    /// RSS after each case, MiB: `(cases done, MiB)`.
    pub rss_mib: Vec<(usize, f64)>,
    /// RSS after the first tenth of the cases, MiB (the start of the fit).
    pub rss_after_warm_up_mib: f64,
    /// RSS after the last case, MiB.
    pub rss_at_end_mib: f64,
    /// Growth per 100 cases, MiB: the least-squares slope after the warm-up, × 100.
    pub growth_mib_per_100_cases: f64,
    /// Standard deviation of the samples after the warm-up about that line, MiB: the noise.
    pub residual_sd_mib: f64,
    /// Largest minus smallest sample after the warm-up, MiB.
    pub range_after_warm_up_mib: f64,
    /// 95 % interval of that growth (the slope's standard error × 1.96).
    pub growth_ci95_mib_per_100_cases: [f64; 2],
    /// What the run's own results hold per 100 cases, MiB (full-perception part: the suite
    /// keeps each case's score and per-frame traces for its report), which the process must
    /// grow by; 0 for the oracle part, which keeps nothing.
    pub results_held_mib_per_100_cases: f64,
    /// Every case's verdict counts (full-perception part: passed; oracle: cases with a
    /// decision), so a soak that stopped working is seen.
    pub cases_with_a_decision: usize,
    /// What the program holds on the heap after each case, MiB (`mallinfo2`: in use in every
    /// arena plus mapped blocks; empty off glibc): a leak grows it, pages the allocator or a
    /// driver keeps resident do not.
    pub heap_in_use_mib: Vec<(usize, f64)>,
    /// The heap's growth per 100 cases after the warm-up, MiB, fitted as the RSS's.
    pub heap_growth_mib_per_100_cases: f64,
    /// 95 % interval of that growth.
    pub heap_growth_ci95_mib_per_100_cases: [f64; 2],
    /// Standard deviation of the heap samples about their line, MiB.
    pub heap_residual_sd_mib: f64,
}

/// The soak's figures.
#[derive(Debug, Clone, Serialize)]
pub struct SoakReport {
    /// The process's peak RSS at the end, MiB.
    pub peak_rss_mib: f64,
    /// Each part run.
    pub parts: Vec<SoakPart>,
}

/// A kernel figure of this process from `/proc/self/status` (`VmRSS:`, `VmHWM:`), KiB.
pub(crate) fn status_kib(field: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status
        .lines()
        .find(|l| l.starts_with(field))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
}

fn rss_mib() -> f64 {
    status_kib("VmRSS:").unwrap_or(0) as f64 / 1024.0
}

/// One memory sample after a case: (cases done, RSS MiB, heap in use MiB when known).
type Sample = (usize, f64, Option<f64>);

fn sample(cases_done: usize) -> Sample {
    let heap = crate::process::heap_in_use_bytes().map(|b| b as f64 / (1024.0 * 1024.0));
    (cases_done, rss_mib(), heap)
}

/// Growth per 100 cases, its 95 % interval and the residual s.d. of `series` after the
/// warm-up.
fn trend(series: &[(usize, f64)], warm_up: usize) -> (f64, [f64; 2], f64) {
    let after: Vec<(usize, f64)> = series.iter().skip(warm_up).copied().collect();
    let (slope, residual_sd, standard_error) = fit(&after);
    (
        slope * 100.0,
        [
            (slope - 1.96 * standard_error) * 100.0,
            (slope + 1.96 * standard_error) * 100.0,
        ],
        residual_sd,
    )
}

/// `count` cases cycling through every variant of every shipped regression script, the
/// scripts interleaved so that each hundred holds all of them.
pub fn soak_cases(count: usize) -> Result<Vec<Case>> {
    let suites = crate::paths::suites_dir();
    let mut per_script: Vec<Vec<Case>> = Vec::new();
    let mut folders: Vec<PathBuf> = std::fs::read_dir(&suites)
        .map_err(|e| Error::io(&suites, "cannot list", e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    folders.sort();
    for folder in folders {
        for file in hri_scenarios::load_suite(&folder)? {
            per_script.push(file.expand());
        }
    }
    let longest = per_script.iter().map(Vec::len).max().unwrap_or(0);
    let mut all = Vec::new();
    for variant in 0..longest {
        for script in &per_script {
            if let Some(case) = script.get(variant) {
                all.push(case.clone());
            }
        }
    }
    if all.is_empty() {
        return Err(Error::bad_file(&suites, "no regression case to soak with"));
    }
    // More cases than variants: run them again (a soak measures the process, not the cases).
    Ok(all.iter().cycle().take(count).cloned().collect())
}

/// Slope per case, residual s.d. and the slope's standard error of the least-squares line
/// through `points`.
fn fit(points: &[(usize, f64)]) -> (f64, f64, f64) {
    let n = points.len() as f64;
    if points.len() < 3 {
        return (0.0, 0.0, 0.0);
    }
    let mean_x = points.iter().map(|p| p.0 as f64).sum::<f64>() / n;
    let mean_y = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = points.iter().map(|p| (p.0 as f64 - mean_x).powi(2)).sum();
    let sxy: f64 = points
        .iter()
        .map(|p| (p.0 as f64 - mean_x) * (p.1 - mean_y))
        .sum();
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let residual = points
        .iter()
        .map(|p| (p.1 - mean_y - slope * (p.0 as f64 - mean_x)).powi(2))
        .sum::<f64>()
        / (n - 2.0).max(1.0);
    let standard_error = if sxx > 0.0 {
        (residual / sxx).sqrt()
    } else {
        0.0
    };
    (slope, residual.sqrt(), standard_error)
}

/// Heap bytes a case's score holds (its strings, people, decisions and per-frame traces).
fn score_bytes(score: &crate::reporting::score::ScenarioScore) -> usize {
    use std::mem::size_of;
    let traces: usize = score
        .traces
        .iter()
        .map(|t| {
            t.labels.capacity()
                + t.probabilities.capacity() * size_of::<Option<f64>>()
                + t.times.capacity() * size_of::<f64>()
        })
        .sum();
    size_of::<crate::reporting::score::ScenarioScore>()
        + score.name.capacity()
        + score.file.capacity()
        + score.reasons.iter().map(String::capacity).sum::<usize>()
        + score.people.capacity() * size_of::<crate::reporting::score::PersonScore>()
        + score.decisions.capacity() * size_of::<crate::reporting::score::Decision>()
        + score.traces.capacity() * size_of::<crate::reporting::score::PersonFrames>()
        + traces
}

fn part(
    name: &str,
    cases: usize,
    frames: u64,
    wall_s: f64,
    samples: &[Sample],
    with_decision: usize,
    results_held_bytes: usize,
) -> SoakPart {
    let rss: Vec<(usize, f64)> = samples.iter().map(|s| (s.0, s.1)).collect();
    let heap: Vec<(usize, f64)> = samples
        .iter()
        .filter_map(|s| s.2.map(|h| (s.0, h)))
        .collect();
    let warm_up = (rss.len() / 10).max(1);
    let after: Vec<(usize, f64)> = rss.iter().skip(warm_up).copied().collect();
    let (growth, growth_ci95, residual_sd) = trend(&rss, warm_up);
    let (heap_growth, heap_growth_ci95, heap_residual_sd) = trend(&heap, warm_up);
    let (low, high) = after
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.1), hi.max(p.1))
        });
    SoakPart {
        part: name.to_owned(),
        cases,
        frames,
        wall_s,
        rss_after_warm_up_mib: rss.get(warm_up - 1).map_or(0.0, |p| p.1),
        rss_at_end_mib: rss.last().map_or(0.0, |p| p.1),
        growth_mib_per_100_cases: growth,
        growth_ci95_mib_per_100_cases: growth_ci95,
        results_held_mib_per_100_cases: results_held_bytes as f64 / cases.max(1) as f64 * 100.0
            / (1024.0 * 1024.0),
        residual_sd_mib: residual_sd,
        range_after_warm_up_mib: if after.is_empty() { 0.0 } else { high - low },
        rss_mib: rss,
        cases_with_a_decision: with_decision,
        heap_in_use_mib: heap,
        heap_growth_mib_per_100_cases: heap_growth,
        heap_growth_ci95_mib_per_100_cases: heap_growth_ci95,
        heap_residual_sd_mib: heap_residual_sd,
    }
}

/// The oracle part: each case's people through the intent task, RSS after each case.
fn oracle_part(
    cases: &[Case],
    model: &std::path::Path,
    progress: &ProgressBar,
) -> Result<SoakPart> {
    let mut task = IntentTask::load(model, DetectorConfig::default())?;
    progress.set_length(cases.len() as u64);
    progress.set_position(0);
    progress.set_message("oracle cases");
    let started = Instant::now();
    let (mut rss, mut frames, mut with_decision) = (Vec::new(), 0u64, 0usize);
    for (index, case) in cases.iter().enumerate() {
        task.reset();
        let mut decided = false;
        oracle_samples(
            std::slice::from_ref(case),
            DEFAULT_ORACLE_NOISE,
            &ProgressBar::hidden(),
            |sample| {
                if let (Some(features), Some(bbox)) = (sample.features, sample.bbox) {
                    let state =
                        task.update_track(sample.person, &features, bbox.map(|v| v as f32))?;
                    decided |= state.decided;
                }
                Ok(())
            },
        )?;
        frames += case.frame_count();
        with_decision += usize::from(decided);
        rss.push(sample(index + 1));
        progress.inc(1);
    }
    Ok(part(
        "oracle",
        cases.len(),
        frames,
        started.elapsed().as_secs_f64(),
        &rss,
        with_decision,
        0,
    ))
}

/// The full-perception part: one suite run over every case, RSS sampled as each case ends.
fn perception_part(
    cases: &[Case],
    model: &std::path::Path,
    progress: &ProgressBar,
) -> Result<SoakPart> {
    let done = Arc::new(AtomicUsize::new(0));
    let finished = Arc::new(AtomicBool::new(false));
    let sampler = {
        let (done, finished) = (done.clone(), finished.clone());
        std::thread::Builder::new()
            .name("soak-rss".to_owned())
            .spawn(move || {
                let (mut seen, mut samples) = (0usize, Vec::new());
                while !finished.load(Ordering::Relaxed) {
                    let now = done.load(Ordering::Relaxed);
                    if now != seen {
                        seen = now;
                        samples.push(sample(now));
                    }
                    std::thread::sleep(Duration::from_millis(20));
                }
                samples
            })
            .map_err(|e| Error::node("soak-rss", format!("cannot start its thread: {e}")))?
    };
    let mut options = SuiteOptions::new(model.to_path_buf());
    options.cases_done = Some(done);
    progress.set_length(crate::running::suite::total_frames(cases));
    progress.set_position(0);
    let started = Instant::now();
    let run = run_suite("soak", cases, &options, progress);
    finished.store(true, Ordering::Relaxed);
    let samples = sampler
        .join()
        .map_err(|_| Error::node("soak-rss", "panicked"))?;
    let run = run?;
    let passed = run.report.scenarios.iter().filter(|s| s.passed).count();
    let held = run.report.scenarios.iter().map(score_bytes).sum();
    Ok(part(
        "perception",
        run.report.scenarios.len(),
        crate::running::suite::total_frames(cases),
        started.elapsed().as_secs_f64(),
        &samples,
        passed,
        held,
    ))
}

/// Runs the parts asked for.
pub fn measure(options: &SoakOptions, progress: &ProgressBar) -> Result<SoakReport> {
    let mut parts = Vec::new();
    if options.oracle_cases > 0 {
        let cases = soak_cases(options.oracle_cases)?;
        parts.push(oracle_part(&cases, &options.model, progress)?);
    }
    if options.perception_cases > 0 {
        let cases = soak_cases(options.perception_cases)?;
        parts.push(perception_part(&cases, &options.model, progress)?);
    }
    Ok(SoakReport {
        peak_rss_mib: status_kib("VmHWM:").unwrap_or(0) as f64 / 1024.0,
        parts,
    })
}

/// Writes `soak.json`, `rss.svg` and `rss.png` into `dir`.
pub fn write(report: &SoakReport, dir: &std::path::Path) -> Result<()> {
    let json = serde_json::to_string_pretty(report)
        .map_err(|e| Error::bad_file(&dir.join("soak.json"), e.to_string()))?;
    crate::error::write(&dir.join("soak.json"), json)?;
    let svg = rss_chart(report);
    crate::error::write(&dir.join("rss.svg"), &svg)?;
    crate::reporting::plot::svg_to_png(&svg, &dir.join("rss.png"))
}

/// RSS over cases as an SVG chart, one line per part.
#[must_use]
pub fn rss_chart(report: &SoakReport) -> String {
    // RSS in full colour, the heap in use (what the program holds) in the lighter shade.
    let colors = [("#1f77b4", "#9ecae1"), ("#d62728", "#fc9272")];
    let names: Vec<(String, String)> = report
        .parts
        .iter()
        .map(|p| (format!("{} RSS", p.part), format!("{} heap in use", p.part)))
        .collect();
    let line = |name, color, series: &[(usize, f64)]| crate::reporting::plot::Series {
        name,
        color,
        points: series.iter().map(|&(n, mib)| (n as f64, mib)).collect(),
        markers: false,
        band: Vec::new(),
    };
    let series: Vec<crate::reporting::plot::Series<'_>> = report
        .parts
        .iter()
        .zip(colors)
        .zip(&names)
        .flat_map(|((part, (rss, heap)), (rss_name, heap_name))| {
            [
                line(rss_name.as_str(), rss, &part.rss_mib),
                line(heap_name.as_str(), heap, &part.heap_in_use_mib),
            ]
        })
        .filter(|s| !s.points.is_empty())
        .collect();
    let all = || report.parts.iter().flat_map(|p| p.rss_mib.iter());
    let x_max = all().map(|p| p.0).max().unwrap_or(1) as f64;
    let y_max = all().map(|p| p.1).fold(0.0, f64::max);
    crate::reporting::plot::line_chart(
        "Memory over a soak (bench soak): resident and heap in use",
        "cases done",
        "MiB",
        &series,
        (0.0, x_max.max(1.0)),
        (0.0, (y_max * 1.1).max(1.0)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_finds_a_planted_slope_and_the_noise_about_it() {
        let flat: Vec<(usize, f64)> = (1..=100)
            .map(|n| (n, 500.0 + if n % 2 == 0 { 1.0 } else { -1.0 }))
            .collect();
        let (slope, sd, se) = fit(&flat);
        assert!(slope.abs() < 1e-3, "{slope}");
        assert!((sd - 1.0).abs() < 0.02, "{sd}");
        // Noise of ±1 MiB over 100 cases: the interval covers 0 and is narrower than 1 MiB.
        assert!(slope.abs() < 1.96 * se && 1.96 * se * 100.0 < 1.0, "{se}");
        // 2 MiB per 100 cases.
        let leaking: Vec<(usize, f64)> = (1..=100).map(|n| (n, 500.0 + 0.02 * n as f64)).collect();
        let (slope, sd, _) = fit(&leaking);
        assert!((slope * 100.0 - 2.0).abs() < 1e-9, "{slope}");
        assert!(sd < 1e-9, "{sd}");
        // The heap grows by half the RSS's: each trend is fitted on its own series.
        let samples: Vec<Sample> = leaking
            .iter()
            .map(|&(n, mib)| (n, mib, Some(100.0 + 0.01 * n as f64)))
            .collect();
        let summary = part("oracle", 100, 0, 1.0, &samples, 0, 1024 * 1024);
        assert!((summary.growth_mib_per_100_cases - 2.0).abs() < 1e-9);
        assert!((summary.heap_growth_mib_per_100_cases - 1.0).abs() < 1e-9);
        assert_eq!(summary.heap_in_use_mib.len(), 100);
        assert!((summary.results_held_mib_per_100_cases - 1.0).abs() < 1e-9);
        assert!((summary.rss_after_warm_up_mib - 500.2).abs() < 1e-9);
    }
}
