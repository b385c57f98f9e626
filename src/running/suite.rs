//! Running a list of cases through the nodes: open the bus, start the nodes the run does not
//! leave to external processes, run every case with a [`Runner`], trace and report.
//! `run`, `test`, `demo`, `record`, `dataset` (full perception), `tune` and the benchmarks all
//! come here, with the intent model given explicitly.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

use hri_intent::DetectorConfig;
use hri_scenarios::Case;
use hri_sim::human::HumanAssets;
use indicatif::ProgressBar;

use crate::error::{Context, Error, Result};
use crate::reporting::report::{Report, RunSettings};
use crate::running::nodes::{
    ArmConfig, NODE_NAMES, NodeContext, Ros2Options, join, spawn_arm, spawn_intent,
    spawn_perception, spawn_ros2_bridge,
};
use crate::running::quantized::PerceptionSettings;
use crate::running::runner::{INTERRUPTED, Mode, Runner, run_id, stop_flag};
use crate::running::timeline::Timeline;
use crate::wire::bus::BusConfig;
use crate::wire::live::LiveView;
use crate::wire::trace::{Trace, TraceClock};

/// How to run a suite. [`SuiteOptions::new`] gives the embedded defaults for a model.
#[derive(Debug, Clone)]
pub struct SuiteOptions {
    /// Intent model: a folder from `intent train`, or an ONNX file (`*.onnx`).
    pub model: PathBuf,
    /// The decision rule (default τ = 0.5, k_run = 7, window 15).
    pub detector: DetectorConfig,
    /// Folder for report.json, report.md and junit.xml (default none).
    pub report: Option<PathBuf>,
    /// One MCAP trace of every case, end to end (default none: each failed case gets
    /// `<report>/failed-trace-<name>.mcap` when there is a report folder).
    pub record: Option<PathBuf>,
    /// What the traces' times count from (default the run's start, a real epoch).
    pub trace_clock: TraceClock,
    /// The traces also hold the camera, arm, perception and intent as ROS 2 data (`ros2msg`
    /// schemas, CDR; `--trace-ros2`; default false).
    pub trace_ros2: bool,
    /// The part of a case list these cases are (`--shard K/N`; default none), said in the
    /// report for `merge`.
    pub shard: Option<crate::running::cases::Shard>,
    /// A live view every traced message also streams to (`--live`; default none).
    pub live: Option<Arc<LiveView>>,
    /// Lockstep (default) or real time.
    pub mode: Mode,
    /// How long to wait for a node's answer to one frame (default 20 s).
    pub timeout: Duration,
    /// Pipeline latency in frames of sim time (default 0).
    pub latency_frames: u64,
    /// Nodes not started in this process (run with `hri-bench node NAME`; default none).
    pub external: Vec<String>,
    /// Zenoh endpoint to listen on for external nodes (default none: in-process only).
    pub listen: Option<String>,
    /// A Zenoh JSON5 configuration laid over the bench's defaults (TLS, a router; see
    /// [`crate::wire::bus`]).
    pub bus_config: Option<std::path::PathBuf>,
    /// Run id (key prefix on the bus; default from the process id).
    pub run_id: Option<String>,
    /// The arm controller's behaviour.
    pub arm: ArmConfig,
    /// Keep each case's perception rows in its score (for datasets; default false: a long
    /// suite should not hold every frame).
    pub keep_rows: bool,
    /// Incremented after each case ends (default none): for a caller that watches the run,
    /// e.g. `bench soak` sampling memory between cases.
    pub cases_done: Option<Arc<AtomicUsize>>,
    /// The perception networks' precision, threads, face-search interval, following and face
    /// model (default [`PerceptionSettings::default`]; int8 files are made into the cache on
    /// first use, [`crate::running::quantized`]).
    pub perception: PerceptionSettings,
    /// Cases run at once, each on its own runner, bus session and nodes (default 1). More than
    /// one needs lockstep, no suite-wide trace and no external nodes; see [`run_suite`].
    pub jobs: usize,
    /// Where the runner and the in-process nodes mark each frame's way round the loop
    /// (default none; read with one job, so that one case's frames are marked at a time).
    pub timeline: Option<Arc<Timeline>>,
    /// The intent node's place taken by a ROS 2 node on rmw_zenoh (`--ros2`; default none):
    /// the bench publishes its sensors and perception as ROS 2 topics and reads the decisions
    /// from one ([`crate::wire::ros2`]).
    pub ros2: Option<Ros2Options>,
    /// Camera faults injected into every case's frames, seeded by its seed (`--faults`;
    /// default none).
    pub faults: crate::running::faults::FaultSpec,
    /// Say each case's verdict as it ends, one line (default false): above the progress bar
    /// on a terminal, on stderr without one, so that a CI log shows a long run going.
    pub case_lines: bool,
}

/// What a report names as its model when the intent node was external.
pub const EXTERNAL_INTENT: &str = "an external intent node (its own model)";

/// What a report names as its model when a ROS 2 node decided.
pub const ROS2_INTENT: &str = "a ROS 2 node on /hri_bench/intent/decisions (its own model)";

impl SuiteOptions {
    /// The embedded defaults with `model`.
    #[must_use]
    pub fn new(model: PathBuf) -> Self {
        Self {
            model,
            detector: DetectorConfig::default(),
            report: None,
            record: None,
            trace_clock: TraceClock::default(),
            trace_ros2: false,
            shard: None,
            live: None,
            mode: Mode::Lockstep,
            timeout: Duration::from_secs(20),
            latency_frames: 0,
            external: Vec::new(),
            listen: None,
            bus_config: None,
            run_id: None,
            arm: ArmConfig::default(),
            keep_rows: false,
            cases_done: None,
            perception: PerceptionSettings::default(),
            jobs: 1,
            timeline: None,
            ros2: None,
            faults: crate::running::faults::FaultSpec::default(),
            case_lines: false,
        }
    }

    /// Checks the options before anything starts.
    pub fn validate(&self) -> Result<()> {
        for name in &self.external {
            if !NODE_NAMES.contains(&name.as_str()) {
                return Err(Error::invalid(
                    format!("--external {name}"),
                    format!("expected one of {}", NODE_NAMES.join(", ")),
                ));
            }
        }
        self.perception.validate()?;
        self.validate_jobs()?;
        if self.timeout.is_zero() {
            return Err(Error::invalid("--timeout", "expected a positive duration"));
        }
        self.detector.validate()?;
        self.arm.validate()?;
        if self.faults.delivers_late() && self.mode == Mode::Lockstep {
            return Err(Error::invalid(
                format!("--faults {}", self.faults.label()),
                "jitter and reorder need --mode realtime: in lockstep the sim waits for every frame's answers, so nothing arrives late or out of order",
            ));
        }
        // A model that cannot load fails here, naming its file, before a frame is rendered.
        if self.runs_here("intent") {
            crate::running::nodes::IntentTask::load(&self.model, self.detector)?;
        }
        Ok(())
    }

    /// Parallel cases only where each case's outcome cannot depend on the others: lockstep
    /// (real time would measure runners competing for the cores), one trace per runner at most,
    /// and nodes this process starts for each runner.
    fn validate_jobs(&self) -> Result<()> {
        let conflict = if self.jobs == 0 {
            Some("expected at least 1")
        } else if self.jobs == 1 {
            None
        } else if self.mode != Mode::Lockstep {
            Some(
                "more than one needs --mode lockstep (real-time runners would compete for the cores)",
            )
        } else if self.record.is_some() {
            Some(
                "more than one cannot write one --record trace; use --report for failed cases' traces",
            )
        } else if !self.external.is_empty() || self.listen.is_some() || self.ros2.is_some() {
            Some("more than one cannot share external nodes (--external, --listen, --ros2)")
        } else if self.live.is_some() {
            Some("more than one would interleave their cases in one --live view")
        } else {
            None
        };
        match conflict {
            Some(reason) => Err(Error::invalid("--jobs", format!("{}; {reason}", self.jobs))),
            None => Ok(()),
        }
    }

    /// The perception settings as reports name them: the precision, and the face-search
    /// interval when it is not every frame.
    #[must_use]
    pub fn perception_label(&self) -> String {
        self.perception.label()
    }

    fn runs_here(&self, node: &str) -> bool {
        let by_ros2 = node == "intent" && self.ros2.is_some();
        !by_ros2 && !self.external.iter().any(|n| n == node)
    }
}

/// Refuses, in lockstep, a file whose own faults delay or reorder frames.
fn refuse_late_deliveries(cases: &[Case], mode: Mode) -> Result<()> {
    if mode != Mode::Lockstep {
        return Ok(());
    }
    for case in cases {
        if let Some(text) = &case.faults
            && crate::running::faults::FaultSpec::parse(text)?.delivers_late()
        {
            return Err(Error::bad_file(
                &case.source,
                format!(
                    "faults = \"{text}\": jitter and reorder need --mode realtime (in lockstep nothing arrives late or out of order)"
                ),
            ));
        }
    }
    Ok(())
}

/// A suite's outcome: the report (also written to `report` when asked) and, in real time,
/// every frame's image → intent latency.
pub struct SuiteRun {
    /// Scores and totals.
    pub report: Report,
    /// Real-time mode: image → intent state latencies, ms.
    pub latencies_ms: Vec<f64>,
    /// The run id the nodes used.
    pub run_id: String,
}

pub use crate::running::cases::{load_cases, total_frames};

/// Runs `cases` through the nodes and scores them; writes the report when `options.report` is
/// set (also when a case errors or the run is interrupted: what was scored is kept).
///
/// With `options.jobs` > 1 the cases run on that many runners at once, each with its own bus
/// session, nodes and renderer, taking the next case as it finishes one; each case's score is
/// what a single runner would give (every node starts afresh on each case), and the report
/// lists the cases in their given order.
pub fn run_suite(
    label: &str,
    cases: &[Case],
    options: &SuiteOptions,
    progress: &ProgressBar,
) -> Result<SuiteRun> {
    if cases.is_empty() {
        return Err(Error::invalid(label, "no scenario to run"));
    }
    options.validate()?;
    refuse_late_deliveries(cases, options.mode)?;
    // Outputs first: a path that cannot be written fails before any node thread starts (a
    // process that exits with node threads inside ONNX Runtime can crash on the way out).
    if let Some(dir) = &options.report {
        crate::error::create_dir(dir)?;
    }
    let mut trace = suite_trace(options)?;
    let assets = HumanAssets::load(&crate::paths::asset_dir())?;
    let run = options.run_id.clone().unwrap_or_else(run_id);
    let queue = CaseQueue::new(cases);
    let jobs = options.jobs.clamp(1, cases.len());
    let mut shards = if jobs == 1 {
        vec![run_shard(
            &run,
            &queue,
            &assets,
            trace.as_mut(),
            options,
            progress,
        )]
    } else {
        std::thread::scope(|scope| {
            let handles: Vec<_> = (0..jobs)
                .map(|shard| {
                    let (run, queue, assets) = (format!("{run}-{shard}"), &queue, &assets);
                    scope.spawn(move || run_shard(&run, queue, assets, None, options, progress))
                })
                .collect();
            handles
                .into_iter()
                .map(|handle| {
                    handle.join().unwrap_or_else(|_| Shard {
                        error: Some((None, Error::invalid(label, "a runner thread panicked"))),
                        ..Shard::default()
                    })
                })
                .collect()
        })
    };
    let mut scored: Vec<(usize, crate::reporting::score::ScenarioScore)> = Vec::new();
    let mut latencies = Vec::new();
    // A runner that could not start (no case of its own) ranks before any case's error.
    let mut first_error: Option<(Option<usize>, Error)> = None;
    for shard in &mut shards {
        scored.append(&mut shard.scored);
        latencies.append(&mut shard.latencies_ms);
        if let Some((index, error)) = shard.error.take()
            && first_error.as_ref().is_none_or(|(first, _)| index < *first)
        {
            first_error = Some((index, error));
        }
    }
    scored.sort_by_key(|(index, _)| *index);
    let not_run: Vec<String> = cases
        .iter()
        .enumerate()
        .filter(|(index, _)| scored.binary_search_by_key(index, |(i, _)| *i).is_err())
        .map(|(_, case)| case.name.clone())
        .collect();
    let scores = scored.into_iter().map(|(_, score)| score).collect();
    if let Some(t) = trace.as_mut() {
        t.finish()?;
    }
    let mut report = Report::new(
        RunSettings {
            suite: label.to_owned(),
            mode: options.mode.as_str().to_owned(),
            rule: options.detector,
            latency_frames: options.latency_frames,
            // An external intent node runs its own model: the report must not credit ours.
            model: if options.runs_here("intent") {
                options.model.display().to_string()
            } else if options.ros2.is_some() {
                ROS2_INTENT.to_owned()
            } else {
                EXTERNAL_INTENT.to_owned()
            },
            perception: options.perception_label(),
        },
        scores,
    );
    report.not_run = not_run;
    report.shard = options.shard.map(|shard| shard.to_string());
    if let Some(dir) = &options.report {
        crate::reporting::output::write_report(&report, dir)?;
    }
    match first_error {
        Some((Some(index), error)) => {
            return Err(error).with_context(|| format!("scenario {}", cases[index].name));
        }
        Some((None, error)) => return Err(error),
        None => {}
    }
    Ok(SuiteRun {
        report,
        latencies_ms: latencies,
        run_id: run,
    })
}

/// The cases of a suite, handed out in order to whichever runner asks next; after a failure
/// no more are handed out.
struct CaseQueue<'a> {
    cases: &'a [Case],
    next: AtomicUsize,
    failed: AtomicBool,
}

impl<'a> CaseQueue<'a> {
    fn new(cases: &'a [Case]) -> Self {
        Self {
            cases,
            next: AtomicUsize::new(0),
            failed: AtomicBool::new(false),
        }
    }

    /// The next case and its index, or `None` when all are taken, one failed or the run was
    /// interrupted.
    fn take(&self) -> Option<(usize, &'a Case)> {
        if self.failed.load(Ordering::Relaxed) || INTERRUPTED.load(Ordering::Relaxed) {
            return None;
        }
        let index = self.next.fetch_add(1, Ordering::Relaxed);
        self.cases.get(index).map(|case| (index, case))
    }
}

/// What one runner scored (each case with its index in the suite) and the first error it met,
/// with its case's index (none when the runner itself did not start).
#[derive(Default)]
struct Shard {
    scored: Vec<(usize, crate::reporting::score::ScenarioScore)>,
    latencies_ms: Vec<f64>,
    error: Option<(Option<usize>, Error)>,
}

/// One runner: opens a bus session, starts the nodes this process runs, and runs cases from
/// `queue` until it is empty.
fn run_shard(
    run: &str,
    queue: &CaseQueue<'_>,
    assets: &HumanAssets,
    mut trace: Option<&mut Trace>,
    options: &SuiteOptions,
    progress: &ProgressBar,
) -> Shard {
    let mut shard = Shard::default();
    if let Err(error) = run_shard_cases(
        run, queue, assets, &mut trace, options, progress, &mut shard,
    ) {
        // The bus or a node did not start: no case to name.
        queue.failed.store(true, Ordering::Relaxed);
        shard.error.get_or_insert((None, error));
    }
    shard
}

fn run_shard_cases(
    run: &str,
    queue: &CaseQueue<'_>,
    assets: &HumanAssets,
    trace: &mut Option<&mut Trace>,
    options: &SuiteOptions,
    progress: &ProgressBar,
    shard: &mut Shard,
) -> Result<()> {
    let bus = BusConfig {
        listen: options.listen.iter().cloned().collect(),
        connect: options.ros2.iter().map(|r| r.router.clone()).collect(),
        file: options.bus_config.clone(),
    };
    let session = bus.open()?;
    let stop = stop_flag();
    let context = NodeContext {
        session: session.clone(),
        run: run.to_owned(),
        stop: stop.clone(),
        timeline: options.timeline.clone(),
    };
    let runner = Runner::new(
        session.clone(),
        run,
        options.mode,
        options.timeout,
        options.latency_frames,
        options.timeline.clone(),
    )?
    // An arm told never to greet has no response to score; an external arm has its own.
    .scoring_the_response(options.arm.greet || !options.runs_here("arm"))
    .with_faults(options.faults)
    .waiting_aloud_for(options.external.clone());
    let mut handles = Vec::new();
    let mut started = Ok(());
    if options.runs_here("perception") {
        match options
            .perception
            .config(&ProgressBar::hidden())
            .and_then(|config| spawn_perception(context.clone(), config))
        {
            Ok(handle) => handles.push(("perception", handle)),
            Err(e) => started = Err(e),
        }
    }
    if started.is_ok() && options.runs_here("intent") {
        match spawn_intent(context.clone(), options.model.clone(), options.detector) {
            Ok(handle) => handles.push(("intent", handle)),
            Err(e) => started = Err(e),
        }
    }
    if let (true, Some(ros2)) = (started.is_ok(), &options.ros2) {
        match spawn_ros2_bridge(context.clone(), ros2.clone(), options.detector) {
            Ok(handle) => handles.push(("intent", handle)),
            Err(e) => started = Err(e),
        }
    }
    if started.is_ok() && options.runs_here("arm") {
        match spawn_arm(context.clone(), options.arm) {
            Ok(handle) => handles.push(("arm", handle)),
            Err(e) => started = Err(e),
        }
    }
    if started.is_ok() {
        while let Some((index, case)) = queue.take() {
            progress.set_message(case.name.clone());
            match run_one(
                &runner,
                case,
                assets,
                trace.as_deref_mut(),
                options,
                progress,
            ) {
                Ok((mut score, case_latencies)) => {
                    shard.latencies_ms.extend(case_latencies);
                    if !options.keep_rows {
                        score.rows = Vec::new();
                    }
                    if options.case_lines {
                        say_case(progress, index, queue.cases.len(), &score);
                    }
                    shard.scored.push((index, score));
                    crate::process::release_free_memory();
                    if let Some(done) = &options.cases_done {
                        done.fetch_add(1, Ordering::Relaxed);
                    }
                }
                Err(e) => {
                    queue.failed.store(true, Ordering::Relaxed);
                    shard.error = Some((Some(index), e));
                    break;
                }
            }
        }
    }
    stop.store(true, Ordering::Relaxed);
    let _ = runner.stop_nodes();
    for (name, handle) in handles {
        if let Err(e) = join(name, handle) {
            log::debug!("{e}");
        }
    }
    started
}

/// The one trace of the whole suite (`--record`), streaming to the live view too, if asked.
fn suite_trace(options: &SuiteOptions) -> Result<Option<Trace>> {
    Ok(match &options.record {
        Some(path) => Some(
            Trace::create(path)?
                .with_clock(options.trace_clock)
                .with_ros2(options.trace_ros2)
                .with_live(options.live.clone()),
        ),
        None => None,
    })
}

/// One line for a case that ended: its place, name, verdict (with the first reason) and times.
fn say_case(
    progress: &ProgressBar,
    index: usize,
    total: usize,
    score: &crate::reporting::score::ScenarioScore,
) {
    let verdict = if score.passed {
        "pass".to_owned()
    } else {
        format!("FAIL: {}", score.reasons.first().map_or("", String::as_str))
    };
    let line = format!(
        "[{}/{total}] {}: {verdict} ({:.1} s of sim time in {:.1} s)",
        index + 1,
        score.name,
        score.duration_s,
        score.wall_s
    );
    crate::progress::say(progress, line);
}

/// One case, with its own trace kept only if it fails (when there is a report folder and no
/// suite-wide trace).
fn run_one(
    runner: &Runner,
    case: &Case,
    assets: &HumanAssets,
    suite_trace: Option<&mut Trace>,
    options: &SuiteOptions,
    progress: &ProgressBar,
) -> Result<(crate::reporting::score::ScenarioScore, Vec<f64>)> {
    let own = match (&suite_trace, &options.report) {
        (None, Some(dir)) => {
            let path = dir.join(format!("trace-{}.mcap", case.name.replace(['#', '/'], "-")));
            let trace = Trace::create(&path)?
                .with_clock(options.trace_clock)
                .with_ros2(options.trace_ros2)
                .with_live(options.live.clone());
            Some((trace, path))
        }
        _ => None,
    };
    let (outcome, own) = match own {
        Some((mut trace, path)) => {
            let outcome = runner.run_case(case, assets, Some(&mut trace), progress)?;
            trace.finish()?;
            (outcome, Some(path))
        }
        None => match (suite_trace, &options.live) {
            // Streamed only: no file to keep.
            (None, Some(live)) => {
                let mut streamed = Trace::live_only(live.clone());
                let outcome = runner.run_case(case, assets, Some(&mut streamed), progress)?;
                (outcome, None)
            }
            (suite_trace, _) => (runner.run_case(case, assets, suite_trace, progress)?, None),
        },
    };
    let mut score = outcome.score;
    if let Some(path) = own {
        if score.passed {
            let _ = std::fs::remove_file(&path);
        } else {
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let failed = path.with_file_name(format!("failed-{name}"));
            std::fs::rename(&path, &failed).map_err(|e| Error::io(&failed, "cannot rename", e))?;
            score.trace = Some(format!("failed-{name}"));
        }
    } else if let Some(record) = &options.record {
        score.trace = Some(record.display().to_string());
    }
    Ok((score, outcome.latencies_ms))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // a panic is how a test reports failure

    use super::*;

    fn with_jobs(jobs: usize) -> SuiteOptions {
        SuiteOptions {
            jobs,
            ..SuiteOptions::new(PathBuf::from("model"))
        }
    }

    #[test]
    fn parallel_cases_need_lockstep_one_runner_per_trace_and_local_nodes() {
        assert!(with_jobs(1).validate_jobs().is_ok());
        assert!(with_jobs(2).validate_jobs().is_ok());
        let refused = [
            with_jobs(0),
            SuiteOptions {
                mode: Mode::Realtime,
                ..with_jobs(2)
            },
            SuiteOptions {
                record: Some(PathBuf::from("all.mcap")),
                ..with_jobs(2)
            },
            SuiteOptions {
                external: vec!["perception".to_owned()],
                ..with_jobs(2)
            },
        ];
        for options in refused {
            let message = options.validate_jobs().unwrap_err().to_string();
            assert!(
                message.starts_with(&format!("--jobs: {};", options.jobs)),
                "{message}"
            );
        }
        // Real time on one runner is still fine.
        let realtime = SuiteOptions {
            mode: Mode::Realtime,
            ..with_jobs(1)
        };
        assert!(realtime.validate_jobs().is_ok());
    }
}
