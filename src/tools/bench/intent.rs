//! `hri-bench bench intent`: training throughput at the paper's sizes, streaming latency, and
//! one MINT-RVAE epoch next to the same epoch in PyTorch (the peer) when it is installed.

use std::path::{Path, PathBuf};
use std::time::Instant;

use hri_intent::data::{FrameRow, group_tracks};
use hri_intent::features::{FEATURE_DIM, InputVariant, WINDOW};
use hri_intent::rvae::{
    FRAME_DIM, RvaeConfig, RvaeEngine, RvaeTrainOptions, train_rvae_on_threads,
};
use hri_intent::{
    Architecture, GruEngine, IntentStream, ModelConfig, Normalizer, TrainOptions, train, windows,
};
use indicatif::ProgressBar;
use serde::Serialize;

use super::run_peer_script;
use crate::error::{Error, Result};

/// What `bench intent` measures.
#[derive(Debug, Clone)]
pub struct IntentBenchOptions {
    /// Windows in the synthetic training set.
    pub windows: usize,
    /// Frames streamed for the latency figure.
    pub frames: usize,
    /// Python with PyTorch for the peer (default: the venv `scripts/setup --peer` makes).
    pub peer_python: Option<PathBuf>,
    /// Skip the peer run.
    pub no_peer: bool,
}

impl Default for IntentBenchOptions {
    fn default() -> Self {
        Self {
            windows: 640,
            frames: 300,
            peer_python: None,
            no_peer: false,
        }
    }
}

/// One MINT-RVAE epoch, ours and PyTorch's.
#[derive(Debug, Clone, Serialize)]
pub struct RvaeRow {
    /// Windows in the epoch.
    pub windows: usize,
    /// The vector instructions the hand-written pass ran with (`avx512`, `avx2` or `none`:
    /// the widest this CPU has, capped by `HRI_BENCH_SIMD`).
    pub simd: &'static str,
    /// Ours (the default engine, the hand-written pass), windows/s, in the first epoch
    /// (teacher forcing 1, as the peer runs it).
    pub train_windows_per_second: f64,
    /// Ours in the middle epoch of three (teacher forcing 0.5: both the true frames and the
    /// fed-back predictions go through the decoder, as in nearly all of the paper's 700).
    pub scheduled_sampling_windows_per_second: f64,
    /// The same two epochs through burn's autodiff (the engine before the hand-written one),
    /// timed in the same run, just before it.
    pub autodiff_train_windows_per_second: f64,
    /// burn's autodiff at teacher forcing 0.5.
    pub autodiff_scheduled_sampling_windows_per_second: f64,
    /// The hand-written pass with a helper thread (`train_rvae_on_threads`, 2 threads; the same
    /// weights as on one), windows/s at teacher forcing 1, timed right after the one-thread run.
    pub two_threads_train_windows_per_second: f64,
    /// The same at teacher forcing 0.5.
    pub two_threads_scheduled_sampling_windows_per_second: f64,
    /// Hand-written / autodiff at teacher forcing 1 (> 1: the hand-written pass is faster).
    pub ratio_vs_autodiff: f64,
    /// How the peer ran, or why not.
    pub peer: String,
    /// PyTorch on one thread, windows/s.
    pub peer_windows_per_second_1_thread: Option<f64>,
    /// PyTorch on all threads, windows/s.
    pub peer_windows_per_second_all_threads: Option<f64>,
    /// Ours / PyTorch on one thread, from this run (> 1: we are faster).
    pub ratio_vs_peer_1_thread: Option<f64>,
    /// Ours / PyTorch on all threads.
    pub ratio_vs_peer_all_threads: Option<f64>,
    /// Ours on two threads / PyTorch on all threads.
    pub ratio_two_threads_vs_peer_all_threads: Option<f64>,
}

/// `bench intent`'s figures.
#[derive(Debug, Clone, Serialize)]
pub struct IntentReport {
    /// Each backbone at the paper's multimodal size.
    pub backbones: Vec<Row>,
    /// MINT-RVAE.
    pub mint_rvae: RvaeRow,
}

fn default_peer_python() -> PathBuf {
    crate::paths::cache_dir().join("torch-venv/bin/python")
}

fn run_peer(python: &Path, windows: &Path, count: usize, threads: usize) -> Result<f64> {
    let value = run_peer_script(
        python,
        "scripts/peer_mint_rvae.py",
        &[
            windows.as_os_str(),
            count.to_string().as_ref(),
            threads.to_string().as_ref(),
        ],
        &[],
    )?;
    value["windows_per_second"]
        .as_f64()
        .ok_or_else(|| Error::invalid("PyTorch peer", "no windows_per_second in its output"))
}

/// One backbone.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// Backbone.
    pub architecture: Architecture,
    /// What trained and ran it: `hand-written pass` or `burn`.
    pub engine: &'static str,
    /// Hidden size.
    pub hidden: usize,
    /// One training epoch, windows/s.
    pub train_windows_per_second: f64,
    /// Streaming inference per frame (full windows), median µs.
    pub stream_median_us_per_frame: f64,
    /// 90th percentile µs.
    pub stream_p90_us_per_frame: f64,
}

/// Deterministic pseudo-features: the benchmark measures speed, not learning.
fn rows(count: usize) -> Vec<FrameRow> {
    let frames_per_track = WINDOW + 15;
    (0..count)
        .map(|i| {
            let mut features = [0.0f32; FEATURE_DIM];
            for (k, v) in features.iter_mut().enumerate() {
                *v = (((i * 31 + k * 17) % 97) as f32) / 97.0;
            }
            FrameRow {
                sequence: format!("bench-{}", i / frames_per_track),
                environment: "bench".into(),
                track: 0,
                frame: (i % frames_per_track) as u32,
                time: (i % frames_per_track) as f64 / 15.0,
                features,
                label: u8::from(i % frames_per_track > 15),
            }
        })
        .collect()
}

/// Windows/s of the first (teacher forcing 1) and second (0.5) of three MINT-RVAE epochs on
/// `threads` threads.
fn rvae_epoch_rates(
    training: &[hri_intent::Window],
    normalizer: &Normalizer,
    engine: RvaeEngine,
    threads: usize,
) -> Result<[f64; 2]> {
    let start = Instant::now();
    let mut ends = Vec::with_capacity(3);
    train_rvae_on_threads(
        &RvaeConfig::default(),
        normalizer.clone(),
        training,
        &RvaeTrainOptions {
            epochs: 3,
            engine,
            ..RvaeTrainOptions::default()
        },
        threads,
        |_, _| ends.push(start.elapsed().as_secs_f64()),
    )?;
    let windows = training.len() as f64;
    Ok([windows / ends[0], windows / (ends[1] - ends[0])])
}

/// One backbone trained for an epoch and streamed frame by frame.
fn backbone_row(
    architecture: Architecture,
    gru_engine: GruEngine,
    normalizer: &Normalizer,
    training: &[hri_intent::Window],
    all: &[FrameRow],
    frames: usize,
    progress: &ProgressBar,
) -> Result<Row> {
    let config = ModelConfig::paper(architecture, InputVariant::Multimodal);
    progress.set_message(format!(
        "{architecture:?} (hidden {}): one epoch",
        config.hidden
    ));
    let options = TrainOptions {
        epochs: 1,
        gru_engine,
        ..TrainOptions::default()
    };
    let start = Instant::now();
    let model = train(&config, normalizer.clone(), training, &options, |_, _| {})?;
    let train_windows_per_second = training.len() as f64 / start.elapsed().as_secs_f64();
    let mut stream = IntentStream::new(&model);
    let mut times = Vec::with_capacity(frames);
    for row in all.iter().cycle().take(frames.max(WINDOW)) {
        let start = Instant::now();
        stream.push(&model, &row.features)?;
        times.push(start.elapsed().as_secs_f64() * 1e6);
    }
    // Only full windows count: the first frames run on shorter ones.
    let mut full: Vec<f64> = times.split_off(WINDOW - 1);
    full.sort_by(f64::total_cmp);
    Ok(Row {
        architecture,
        engine: if architecture == Architecture::Gru && gru_engine == GruEngine::Backprop {
            "hand-written pass"
        } else {
            "burn"
        },
        hidden: config.hidden,
        train_windows_per_second,
        stream_median_us_per_frame: full[full.len() / 2],
        stream_p90_us_per_frame: full[full.len() * 9 / 10],
    })
}

/// The same MINT-RVAE epoch in PyTorch, on one thread and on all: what ran (or why not),
/// and its windows/s.
fn peer_epoch_rates(
    args: &IntentBenchOptions,
    training: &[hri_intent::Window],
) -> Result<(String, Option<f64>, Option<f64>)> {
    let python = args.peer_python.clone().unwrap_or_else(default_peer_python);
    if args.no_peer {
        return Ok(("skipped (--no-peer)".to_owned(), None, None));
    }
    if !python.is_file() {
        let why = format!(
            "not installed ({} missing: run scripts/setup --peer)",
            python.display()
        );
        return Ok((why, None, None));
    }
    let file = std::env::temp_dir().join(format!("hri-bench-rvae-{}.f32", std::process::id()));
    let mut bytes = Vec::with_capacity(training.len() * WINDOW * FRAME_DIM * 4);
    for window in training {
        for (features, &label) in window.features.iter().zip(&window.labels) {
            for v in features.iter().copied().chain([f32::from(label)]) {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    crate::error::write(&file, &bytes)?;
    let threads = std::thread::available_parallelism().map_or(1, usize::from);
    let outcome = run_peer(&python, &file, training.len(), 1)
        .and_then(|one| Ok((one, run_peer(&python, &file, training.len(), threads)?)));
    let _ = std::fs::remove_file(&file);
    Ok(match outcome {
        Ok((one, all)) => (
            format!("PyTorch via {} (1 and {threads} threads)", python.display()),
            Some(one),
            Some(all),
        ),
        Err(e) => (format!("failed: {e}"), None, None),
    })
}

/// Training and streaming speed of each backbone, and one MINT-RVAE epoch beside PyTorch's.
pub fn measure(options: &IntentBenchOptions, progress: &ProgressBar) -> Result<IntentReport> {
    let args = options;
    // Each 30-frame track gives 16 windows of 15.
    let all = rows((args.windows.div_ceil(16) * (WINDOW + 15)).max(WINDOW + 15));
    let normalizer = Normalizer::fit(&all)?;
    let mut training = windows(&group_tracks(&all), WINDOW, &normalizer);
    training.truncate(args.windows.max(1));
    progress.set_length(6);
    let mut table = Vec::new();
    // The GRU twice: on its hand-written pass (every build's engine) and on burn, the
    // reference it replaced, trained and streamed in the same run.
    for (architecture, gru_engine) in [
        (Architecture::Gru, GruEngine::Backprop),
        (Architecture::Gru, GruEngine::Burn),
        (Architecture::Lstm, GruEngine::Burn),
        (Architecture::Transformer, GruEngine::Burn),
    ] {
        table.push(backbone_row(
            architecture,
            gru_engine,
            &normalizer,
            &training,
            &all,
            args.frames,
            progress,
        )?);
        progress.inc(1);
    }
    // MINT-RVAE at the paper's sizes, batch 64, three epochs: the first (teacher forcing 1, β 0)
    // is the one the peer runs; the second (teacher forcing 0.5) is what the paper's other
    // epochs cost. burn's autodiff first, then the hand-written pass, in one process.
    progress.set_message("MINT-RVAE: three epochs per engine".to_owned());
    let [autodiff_rate, autodiff_scheduled] =
        rvae_epoch_rates(&training, &normalizer, RvaeEngine::Autodiff, 1)?;
    let [rvae_rate, scheduled_rate] =
        rvae_epoch_rates(&training, &normalizer, RvaeEngine::Backprop, 1)?;
    let [two_threads_rate, two_threads_scheduled] =
        rvae_epoch_rates(&training, &normalizer, RvaeEngine::Backprop, 2)?;
    progress.inc(1);
    progress.set_message("PyTorch: the same epoch".to_owned());
    let (peer, peer_1, peer_all) = peer_epoch_rates(args, &training)?;
    progress.inc(1);
    let mint_rvae = RvaeRow {
        windows: training.len(),
        simd: hri_intent::simd()?.name(),
        train_windows_per_second: rvae_rate,
        scheduled_sampling_windows_per_second: scheduled_rate,
        autodiff_train_windows_per_second: autodiff_rate,
        autodiff_scheduled_sampling_windows_per_second: autodiff_scheduled,
        two_threads_train_windows_per_second: two_threads_rate,
        two_threads_scheduled_sampling_windows_per_second: two_threads_scheduled,
        ratio_vs_autodiff: rvae_rate / autodiff_rate,
        peer,
        peer_windows_per_second_1_thread: peer_1,
        peer_windows_per_second_all_threads: peer_all,
        ratio_vs_peer_1_thread: peer_1.map(|p| rvae_rate / p),
        ratio_vs_peer_all_threads: peer_all.map(|p| rvae_rate / p),
        ratio_two_threads_vs_peer_all_threads: peer_all.map(|p| two_threads_rate / p),
    };
    let report = IntentReport {
        backbones: table,
        mint_rvae,
    };
    Ok(report)
}
