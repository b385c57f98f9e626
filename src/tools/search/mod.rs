//! `hri-bench search TARGET`: a falsification search for a detector's failures over a
//! scenario file's distributions.
//!
//! Each sample is a point of the unit cube ([`space`]: one coordinate per distribution, its
//! quantile), written as a concrete scenario file (every number fixed, its seed recorded) and
//! run on **oracle** streams first (the sim's truth keypoints plus noise through the model:
//! cheap, no rendering), scored by `run`'s scorer and graded by a signed [`margin`]. The
//! [`sampler`] picks the points: uniform, Halton, or the cross-entropy method, which
//! concentrates on low margins. The oracle's failures with the lowest margins are then run
//! through **full perception** (rendering, pose, faces, the nodes over Zenoh): a confirmed
//! failure keeps its scenario file and MCAP trace under `failures/`, ready for
//! `hri-bench suite add`. The failure rate is estimated, with its Wilson interval, from the
//! uniform phase (a uniform point is a draw from the scenario as written).
//!
//! The output folder holds the settings (`search.json`), every sample as it is scored
//! (`samples.jsonl`) and every confirmation (`confirmed.jsonl`); run again with the same
//! settings (a larger `--budget` included) and the search goes on from where it stopped.

pub mod margin;
mod output;
pub mod sampler;
pub mod space;

use std::path::{Path, PathBuf};

use hri_intent::DetectorConfig;
use hri_scenarios::Case;
use hri_sim::human::HumanAssets;
use indicatif::ProgressBar;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::reporting::stats::{Estimate, wilson};
use crate::running::binding::{Strictness, binding_problems};
use crate::running::cases::load_cases;
use crate::running::suite::{SuiteOptions, run_suite};
use crate::tools::tune::{TraceSource, case_streams};
pub use margin::{PersonMargin, Robustness, robustness};
pub use sampler::{Method, Sampler, uniform_phase};
pub use space::Space;

/// What to search.
#[derive(Debug, Clone)]
pub struct SearchOptions {
    /// The scenario file with distributions.
    pub target: PathBuf,
    /// Sampling method.
    pub method: Method,
    /// Samples in all (a resumed search stops at this count).
    pub budget: usize,
    /// Samples scored between checkpoints (and between the cross-entropy method's refits).
    pub batch: usize,
    /// The cross-entropy method's uniform phase, samples (default: a tenth of the budget, at
    /// least a batch).
    pub uniform: Option<usize>,
    /// Seed of every point.
    pub seed: u64,
    /// Oracle runs at once.
    pub jobs: usize,
    /// Output folder.
    pub out: PathBuf,
    /// The coverage map's two parameters (default: the first two).
    pub axes: Option<[String; 2]>,
    /// At most this many oracle failures confirmed with full perception (lowest margin first).
    pub confirm: usize,
    /// Oracle keypoint noise (fraction of the box height).
    pub noise: f64,
    /// On oracle streams, the arm turns the camera as in a full run (otherwise it stays where
    /// each case starts it).
    pub oracle_arm: bool,
    /// The full-perception runs' options: the model and decision rule searched, perception.
    pub suite: SuiteOptions,
}

/// What a search's samples depend on: a resumed search must match it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// The target file.
    pub target: String,
    /// Its text's SHA-256.
    pub target_sha256: String,
    /// The model.
    pub model: String,
    /// Sampling method.
    pub method: Method,
    /// Seed.
    pub seed: u64,
    /// Batch size.
    pub batch: usize,
    /// Samples in the uniform phase.
    pub uniform_phase: usize,
    /// The decision rule.
    pub rule: DetectorConfig,
    /// Oracle noise.
    pub noise: f64,
    /// Whether the oracle's camera turns with the arm.
    #[serde(default)]
    pub oracle_arm: bool,
    /// The distributions searched, in order.
    pub parameters: Vec<String>,
}

/// One sample, scored on oracle streams.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Its index.
    pub index: usize,
    /// `uniform`, `halton` or `cem` (the cross-entropy method's refitted batches).
    pub phase: String,
    /// The point of the cube.
    pub point: Vec<f64>,
    /// The parameters' values.
    pub values: Vec<f64>,
    /// Its scenario file, relative to the output folder.
    pub file: String,
    /// Why it cannot judge a detector (a person never long enough in view, …): not scored.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub unscorable: Vec<String>,
    /// Its oracle margin and verdict (absent when unscorable).
    pub oracle: Option<Robustness>,
}

impl Sample {
    /// The margin the sampler ranks by: unscorable samples rank last.
    #[must_use]
    pub fn rank_margin(&self) -> f64 {
        self.oracle.as_ref().map_or(f64::INFINITY, |r| r.margin)
    }

    /// Whether the oracle failed it.
    #[must_use]
    pub fn oracle_failed(&self) -> bool {
        self.oracle.as_ref().is_some_and(|r| !r.passed)
    }
}

/// One oracle failure run through full perception.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Confirmation {
    /// The sample.
    pub index: usize,
    /// Whether full perception failed it too.
    pub failed: bool,
    /// Its margin and verdict with full perception.
    pub full: Robustness,
    /// The scenario file kept (`failures/…toml`), relative to the output folder.
    pub file: Option<String>,
    /// Its MCAP trace, relative to the output folder.
    pub trace: Option<String>,
}

/// A search's results.
#[derive(Debug, Clone, Serialize)]
pub struct SearchOutcome {
    /// The settings.
    pub settings: Settings,
    /// The budget.
    pub budget: usize,
    /// Every sample.
    pub samples: Vec<Sample>,
    /// Every confirmation.
    pub confirmations: Vec<Confirmation>,
    /// Oracle failure rate over the uniform phase's scorable samples (Wilson 95 %).
    pub failure_rate: Option<Estimate>,
    /// Its counts: failures, scorable samples.
    pub uniform_counts: (usize, usize),
    /// The first sample the oracle failed, if any.
    pub first_failure: Option<usize>,
}

const SAMPLES: &str = "samples.jsonl";
const CONFIRMED: &str = "confirmed.jsonl";

/// What one line-per-record file holds; a line cut short by an interruption is dropped.
fn read_lines<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<Vec<T>> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(Vec::new());
    };
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    let mut records = Vec::with_capacity(lines.len());
    for (number, line) in lines.iter().enumerate() {
        match serde_json::from_str(line) {
            Ok(record) => records.push(record),
            Err(_) if number + 1 == lines.len() && !text.ends_with('\n') => {
                log::warn!("{}: dropped its last line, cut short", path.display());
            }
            Err(e) => {
                return Err(Error::bad_file(
                    path,
                    format!(
                        "line {}: {e}; expected one JSON record per line",
                        number + 1
                    ),
                ));
            }
        }
    }
    Ok(records)
}

fn append_line(path: &Path, record: &impl Serialize) -> Result<()> {
    use std::io::Write as _;
    let mut line =
        serde_json::to_string(record).map_err(|e| Error::bad_file(path, e.to_string()))?;
    line.push('\n');
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(|e| Error::io(path, "cannot open", e))?;
    file.write_all(line.as_bytes())
        .and_then(|()| file.sync_data())
        .map_err(|e| Error::io(path, "cannot write", e))
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest as _;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The settings of `options` over `space`; refuses a folder that holds another search.
fn settings(options: &SearchOptions, space: &Space) -> Result<Settings> {
    let settings = Settings {
        target: options.target.display().to_string(),
        target_sha256: sha256_hex(space.source.as_bytes()),
        model: options.suite.model.display().to_string(),
        method: options.method,
        seed: options.seed,
        batch: options.batch,
        uniform_phase: match options.method {
            Method::Cem => options
                .uniform
                .unwrap_or_else(|| uniform_phase(options.method, options.budget, options.batch))
                .min(options.budget),
            _ => options.budget,
        },
        rule: options.suite.detector,
        noise: options.noise,
        oracle_arm: options.oracle_arm,
        parameters: space.parameters.iter().map(|p| p.name.clone()).collect(),
    };
    let file = options.out.join("search.json");
    if let Ok(bytes) = std::fs::read(&file) {
        let mut earlier: Settings = serde_json::from_slice(&bytes)
            .map_err(|e| Error::bad_file(&file, format!("{e}; expected a search's settings")))?;
        // The default uniform phase follows the budget; a resumed search keeps the first one
        // (uniform and Halton searches are uniform throughout).
        let mut now = settings.clone();
        if options.uniform.is_none() || options.method != Method::Cem {
            now.uniform_phase = earlier.uniform_phase;
        }
        if earlier != now {
            let differs = differing_field(&earlier, &now);
            return Err(Error::bad_file(
                &file,
                format!(
                    "holds another search ({differs} differs); resume with the same settings or use another --out"
                ),
            ));
        }
        earlier.uniform_phase = now.uniform_phase;
        return Ok(earlier);
    }
    let json =
        serde_json::to_vec_pretty(&settings).map_err(|e| Error::bad_file(&file, e.to_string()))?;
    crate::error::write(&file, json)?;
    Ok(settings)
}

fn differing_field(a: &Settings, b: &Settings) -> String {
    let (a, b) = (serde_json::to_value(a), serde_json::to_value(b));
    if let (Ok(serde_json::Value::Object(a)), Ok(serde_json::Value::Object(b))) = (a, b) {
        for (key, value) in &a {
            if b.get(key) != Some(value) {
                return format!("`{key}`");
            }
        }
    }
    "a setting".to_owned()
}

/// The batches' bounds: the cross-entropy method refits after its uniform phase and after
/// each later batch; every batch is a checkpoint.
fn batches(settings: &Settings, budget: usize) -> Vec<(usize, usize, bool)> {
    let mut bounds = Vec::new();
    let mut start = 0;
    while start < budget {
        let end = (start + settings.batch).min(budget);
        let end = if start < settings.uniform_phase {
            end.min(settings.uniform_phase)
        } else {
            end
        };
        let refit = settings.method == Method::Cem
            && (end == settings.uniform_phase || start >= settings.uniform_phase);
        bounds.push((start, end, refit));
        start = end;
    }
    bounds
}

/// Runs the search (see the module's description); `progress` counts the samples scored
/// (its length is set to the budget), then the confirmations' frames; `say` gets a line per
/// batch and confirmation.
pub fn search(
    options: &SearchOptions,
    progress: &ProgressBar,
    mut say: impl FnMut(String),
) -> Result<SearchOutcome> {
    for (what, value) in [
        ("--budget", options.budget),
        ("--batch", options.batch),
        ("--jobs", options.jobs),
    ] {
        if value == 0 {
            return Err(Error::invalid(format!("{what} 0"), "expected at least 1"));
        }
    }
    let space = Space::load(&options.target)?;
    let axes = output::axes(&space, options.axes.as_ref())?;
    crate::error::create_dir(&options.out.join("cases"))?;
    let settings = settings(options, &space)?;
    let assets = HumanAssets::load(&crate::paths::asset_dir())?;
    let mut samples: Vec<Sample> = read_lines(&options.out.join(SAMPLES))?;
    samples.sort_by_key(|s| s.index);
    samples.dedup_by_key(|s| s.index);
    let mut sampler = Sampler::new(
        settings.method,
        space.dim(),
        settings.seed,
        settings.uniform_phase,
    )?;
    let context = Context {
        options,
        space: &space,
        settings: &settings,
        assets: &assets,
    };
    progress.set_length(options.budget as u64);
    progress.set_position(samples.len().min(options.budget) as u64);
    for (start, end, refit) in batches(&settings, options.budget) {
        let points: Vec<Vec<f64>> = (start..end).map(|i| sampler.point(i)).collect();
        let done = samples
            .iter()
            .filter(|s| (start..end).contains(&s.index))
            .count();
        if done < end - start {
            let fresh = context.score_batch(start, &points, &samples, &ProgressBar::hidden())?;
            progress.inc(fresh.len() as u64);
            let failed = fresh.iter().filter(|s| s.oracle_failed()).count();
            say(format!(
                "samples {start}–{}: {failed} of {} failed on oracle streams",
                end - 1,
                fresh.len()
            ));
            samples.extend(fresh);
            samples.sort_by_key(|s| s.index);
        } else {
            check_replayed(&options.out, &samples[start..end], &points)?;
        }
        if refit {
            let block_start = if start < settings.uniform_phase {
                0
            } else {
                start
            };
            let block = &samples[block_start..end];
            let block_points: Vec<Vec<f64>> = block.iter().map(|s| s.point.clone()).collect();
            let margins: Vec<f64> = block.iter().map(Sample::rank_margin).collect();
            sampler.observe(&block_points, &margins);
        }
    }
    samples.truncate(options.budget);
    let confirmations = context.confirm(&samples, progress, &mut say)?;
    let outcome = outcome(settings.clone(), options.budget, samples, confirmations);
    output::write(&options.out, &space, &outcome, axes)?;
    Ok(outcome)
}

/// Refuses a resumed batch whose recorded points are not the ones the settings draw.
fn check_replayed(out: &Path, recorded: &[Sample], points: &[Vec<f64>]) -> Result<()> {
    for (sample, point) in recorded.iter().zip(points) {
        let same = sample.point.len() == point.len()
            && sample
                .point
                .iter()
                .zip(point)
                .all(|(a, b)| (a - b).abs() < 1e-12);
        if !same {
            return Err(Error::bad_file(
                &out.join(SAMPLES),
                format!(
                    "sample {} was drawn at another point than these settings draw; use another --out",
                    sample.index
                ),
            ));
        }
    }
    Ok(())
}

fn outcome(
    settings: Settings,
    budget: usize,
    samples: Vec<Sample>,
    confirmations: Vec<Confirmation>,
) -> SearchOutcome {
    let uniform: Vec<&Sample> = samples
        .iter()
        .filter(|s| s.index < settings.uniform_phase && s.oracle.is_some())
        .collect();
    let failures = uniform.iter().filter(|s| s.oracle_failed()).count();
    SearchOutcome {
        failure_rate: wilson(failures, uniform.len()),
        uniform_counts: (failures, uniform.len()),
        first_failure: samples.iter().find(|s| s.oracle_failed()).map(|s| s.index),
        settings,
        budget,
        samples,
        confirmations,
    }
}

/// What scoring a batch needs.
struct Context<'a> {
    options: &'a SearchOptions,
    space: &'a Space,
    settings: &'a Settings,
    assets: &'a HumanAssets,
}

impl Context<'_> {
    fn name(&self, index: usize) -> String {
        format!("{}-s{index:04}", self.space.name)
    }

    /// Writes sample `index`'s scenario file and loads its case.
    fn write_case(&self, index: usize, values: &[f64]) -> Result<(String, Case)> {
        let name = self.name(index);
        let mut seeder = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(
            self.settings.seed ^ 0x5ea7_c4ed,
        );
        seeder.set_stream(index as u64);
        let seed: u64 = rand::Rng::random(&mut seeder);
        let header = format!(
            "Sample {index} of `hri-bench search {}` (method {}, seed {}): every number fixed.",
            self.settings.target,
            self.settings.method.as_str(),
            self.settings.seed
        );
        let text = self.space.concrete(values, &name, seed, &header);
        let relative = format!("cases/{name}.toml");
        let path = self.options.out.join(&relative);
        crate::error::write(&path, text.as_bytes())?;
        let mut cases = load_cases(&path, None, 0)?;
        let case = cases
            .pop()
            .ok_or_else(|| Error::bad_file(&path, "expands into no case"))?;
        Ok((relative, case))
    }

    /// Scores the batch's samples not yet recorded (on oracle streams, `jobs` at once) and
    /// appends them to `samples.jsonl`.
    fn score_batch(
        &self,
        start: usize,
        points: &[Vec<f64>],
        recorded: &[Sample],
        progress: &ProgressBar,
    ) -> Result<Vec<Sample>> {
        let mut pending = Vec::new();
        for (offset, point) in points.iter().enumerate() {
            let index = start + offset;
            if recorded.iter().any(|s| s.index == index) {
                continue;
            }
            let values = self.space.values(point);
            let (file, case) = self.write_case(index, &values)?;
            let unscorable =
                binding_problems(&case, self.assets, self.settings.rule, Strictness::Run)?;
            let phase = match self.settings.method {
                Method::Cem if index >= self.settings.uniform_phase => "cem",
                Method::Halton => "halton",
                _ => "uniform",
            };
            pending.push((
                Sample {
                    index,
                    phase: phase.to_owned(),
                    point: point.clone(),
                    values,
                    file,
                    unscorable,
                    oracle: None,
                },
                case,
            ));
        }
        let scorable: Vec<Case> = pending
            .iter()
            .filter(|(s, _)| s.unscorable.is_empty())
            .map(|(_, c)| c.clone())
            .collect();
        let mut scored = self.oracle(&scorable, progress)?.into_iter();
        let mut fresh = Vec::with_capacity(pending.len());
        for (mut sample, _) in pending {
            if sample.unscorable.is_empty() {
                sample.oracle = scored.next();
            }
            append_line(&self.options.out.join(SAMPLES), &sample)?;
            fresh.push(sample);
        }
        Ok(fresh)
    }

    /// Every case's oracle margin, the cases split over `jobs` threads (each with its own
    /// intent model).
    fn oracle(&self, cases: &[Case], progress: &ProgressBar) -> Result<Vec<Robustness>> {
        if cases.is_empty() {
            return Ok(Vec::new());
        }
        let source = TraceSource::Oracle {
            model: self.options.suite.model.clone(),
            noise: self.settings.noise,
            arm: self.settings.oracle_arm.then_some(self.settings.rule),
        };
        let rule = self.settings.rule;
        let score = |chunk: &[Case]| -> Result<Vec<Robustness>> {
            let (streams, _) = case_streams(chunk, &source, None, progress)?;
            streams
                .iter()
                .map(|stream| Ok(robustness(&stream.case, &stream.score(rule)?, rule)))
                .collect()
        };
        let jobs = self.options.jobs.min(cases.len());
        if jobs <= 1 {
            return score(cases);
        }
        let size = cases.len().div_ceil(jobs);
        let results: Vec<Result<Vec<Robustness>>> = std::thread::scope(|scope| {
            let handles: Vec<_> = cases
                .chunks(size)
                .map(|chunk| scope.spawn(move || score(chunk)))
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join().unwrap_or_else(|_| {
                        Err(Error::invalid("search", "an oracle thread panicked"))
                    })
                })
                .collect()
        });
        let mut all = Vec::with_capacity(cases.len());
        for result in results {
            all.extend(result?);
        }
        Ok(all)
    }

    /// Runs the oracle's lowest-margin failures not yet confirmed through full perception
    /// (up to `confirm` in all), keeping each confirmed one's file and trace in `failures/`.
    fn confirm(
        &self,
        samples: &[Sample],
        progress: &ProgressBar,
        say: &mut impl FnMut(String),
    ) -> Result<Vec<Confirmation>> {
        let out = &self.options.out;
        let mut confirmations: Vec<Confirmation> = read_lines(&out.join(CONFIRMED))?;
        let mut candidates: Vec<&Sample> = samples
            .iter()
            .filter(|s| s.oracle_failed() && !confirmations.iter().any(|c| c.index == s.index))
            .collect();
        candidates.sort_by(|a, b| a.rank_margin().total_cmp(&b.rank_margin()));
        candidates.truncate(self.options.confirm.saturating_sub(confirmations.len()));
        if candidates.is_empty() {
            return Ok(confirmations);
        }
        let failures = out.join("failures");
        crate::error::create_dir(&failures)?;
        let mut cases = Vec::with_capacity(candidates.len());
        for sample in &candidates {
            cases.extend(load_cases(&out.join(&sample.file), None, 0)?);
        }
        progress.set_message("full perception");
        progress.set_position(0);
        progress.set_length(crate::running::cases::total_frames(&cases));
        let suite = SuiteOptions {
            report: Some(failures.clone()),
            record: None,
            jobs: self.options.jobs.min(cases.len()),
            ..self.options.suite.clone()
        };
        let run = run_suite("search", &cases, &suite, progress)?;
        for ((sample, case), score) in candidates.iter().zip(&cases).zip(&run.report.scenarios) {
            let full = robustness(case, score, self.settings.rule);
            let failed = !score.passed;
            let file = if failed {
                let kept = format!("failures/{}.toml", case.name);
                std::fs::copy(out.join(&sample.file), out.join(&kept))
                    .map_err(|e| Error::io(&out.join(&kept), "cannot copy", e))?;
                Some(kept)
            } else {
                None
            };
            say(format!(
                "sample {}: {} with full perception (margin {:.3}; oracle {:.3})",
                sample.index,
                if failed { "fails" } else { "passes" },
                full.margin,
                sample.rank_margin()
            ));
            let confirmation = Confirmation {
                index: sample.index,
                failed,
                full,
                file,
                trace: score.trace.as_ref().map(|t| format!("failures/{t}")),
            };
            append_line(&out.join(CONFIRMED), &confirmation)?;
            confirmations.push(confirmation);
        }
        Ok(confirmations)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(method: Method, uniform_phase: usize) -> Settings {
        Settings {
            target: String::new(),
            target_sha256: String::new(),
            model: String::new(),
            method,
            seed: 0,
            batch: 20,
            uniform_phase,
            rule: DetectorConfig::default(),
            noise: 0.01,
            oracle_arm: false,
            parameters: Vec::new(),
        }
    }

    #[test]
    fn batches_cover_the_budget_and_refit_after_the_uniform_phase() {
        let cem = batches(&settings(Method::Cem, 50), 110);
        assert_eq!(
            cem,
            [
                (0, 20, false),
                (20, 40, false),
                (40, 50, true),
                (50, 70, true),
                (70, 90, true),
                (90, 110, true)
            ]
        );
        let uniform = batches(&settings(Method::Uniform, 45), 45);
        assert_eq!(uniform, [(0, 20, false), (20, 40, false), (40, 45, false)]);
    }
}
