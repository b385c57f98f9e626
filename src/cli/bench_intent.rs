//! `hri-bench bench intent`: training throughput at the paper's sizes, streaming latency, and
//! one MINT-RVAE epoch next to the same epoch in PyTorch (the peer) when it is installed.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Args;
use hri_intent::data::{FrameRow, group_tracks};
use hri_intent::features::{FEATURE_DIM, InputVariant, WINDOW};
use hri_intent::rvae::{FRAME_DIM, RvaeConfig, RvaeTrainOptions, train_rvae};
use hri_intent::{
    Architecture, IntentStream, ModelConfig, Normalizer, TrainOptions, train, windows,
};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

#[derive(Debug, Args)]
pub struct IntentBenchArgs {
    /// Windows in the synthetic training set.
    #[arg(long, default_value_t = 640)]
    windows: usize,
    /// Frames streamed for the latency figure.
    #[arg(long, default_value_t = 300)]
    frames: usize,
    /// Python with PyTorch for the peer (default: the venv `scripts/setup --peer` makes).
    #[arg(long)]
    peer_python: Option<PathBuf>,
    /// Skip the peer run.
    #[arg(long)]
    no_peer: bool,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Serialize)]
struct RvaeRow {
    windows: usize,
    train_windows_per_second: f64,
    peer: String,
    peer_windows_per_second_1_thread: Option<f64>,
    peer_windows_per_second_all_threads: Option<f64>,
    /// Ours / PyTorch on one thread, from this run (> 1: we are faster).
    ratio_vs_peer_1_thread: Option<f64>,
    /// Ours / PyTorch on all threads.
    ratio_vs_peer_all_threads: Option<f64>,
}

#[derive(Debug, Serialize)]
struct Report {
    backbones: Vec<Row>,
    mint_rvae: RvaeRow,
}

fn default_peer_python() -> PathBuf {
    hri_perception::cache_dir().join("torch-venv/bin/python")
}

fn run_peer(python: &Path, windows: &Path, count: usize, threads: usize) -> anyhow::Result<f64> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/peer_mint_rvae.py");
    let output = Command::new(python)
        .arg(&script)
        .arg(windows)
        .arg(count.to_string())
        .arg(threads.to_string())
        .output()
        .with_context(|| format!("cannot run {}", python.display()))?;
    if !output.status.success() {
        bail!(
            "PyTorch peer failed: {}",
            String::from_utf8_lossy(&output.stderr)
                .lines()
                .last()
                .unwrap_or("no output")
        );
    }
    let value: serde_json::Value =
        serde_json::from_slice(&output.stdout).context("the PyTorch peer printed no JSON")?;
    value["windows_per_second"]
        .as_f64()
        .context("no windows_per_second in the peer's output")
}

#[derive(Debug, Serialize)]
struct Row {
    architecture: Architecture,
    hidden: usize,
    train_windows_per_second: f64,
    stream_median_us_per_frame: f64,
    stream_p90_us_per_frame: f64,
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

pub fn run(args: &IntentBenchArgs) -> anyhow::Result<()> {
    // Each 30-frame track gives 16 windows of 15.
    let all = rows((args.windows.div_ceil(16) * (WINDOW + 15)).max(WINDOW + 15));
    let normalizer = Normalizer::fit(&all)?;
    let mut training = windows(&group_tracks(&all), WINDOW, &normalizer);
    training.truncate(args.windows.max(1));
    let progress = ProgressBar::new(5);
    progress.set_style(
        ProgressStyle::with_template("{spinner} {msg:<40} [{bar:20}] {pos}/{len}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut table = Vec::new();
    for architecture in [
        Architecture::Gru,
        Architecture::Lstm,
        Architecture::Transformer,
    ] {
        let config = ModelConfig::paper(architecture, InputVariant::Multimodal);
        progress.set_message(format!(
            "{architecture:?} (hidden {}): one epoch",
            config.hidden
        ));
        let options = TrainOptions {
            epochs: 1,
            ..TrainOptions::default()
        };
        let start = Instant::now();
        let model = train(&config, normalizer.clone(), &training, &options, |_, _| {})?;
        let train_windows_per_second = training.len() as f64 / start.elapsed().as_secs_f64();
        let mut stream = IntentStream::new(&model);
        let mut times = Vec::with_capacity(args.frames);
        for row in all.iter().cycle().take(args.frames.max(WINDOW)) {
            let start = Instant::now();
            stream.push(&model, &row.features)?;
            times.push(start.elapsed().as_secs_f64() * 1e6);
        }
        // Only full windows count: the first frames run on shorter ones.
        let mut full: Vec<f64> = times.split_off(WINDOW - 1);
        full.sort_by(f64::total_cmp);
        table.push(Row {
            architecture,
            hidden: config.hidden,
            train_windows_per_second,
            stream_median_us_per_frame: full[full.len() / 2],
            stream_p90_us_per_frame: full[full.len() * 9 / 10],
        });
        progress.inc(1);
    }
    // MINT-RVAE at the paper's sizes: one epoch, batch 64 (teacher forcing 1, β 0 in epoch 0).
    progress.set_message("MINT-RVAE: one epoch".to_owned());
    let start = Instant::now();
    train_rvae(
        &RvaeConfig::default(),
        normalizer.clone(),
        &training,
        &RvaeTrainOptions {
            epochs: 1,
            ..RvaeTrainOptions::default()
        },
        |_, _| {},
    )?;
    let rvae_rate = training.len() as f64 / start.elapsed().as_secs_f64();
    progress.inc(1);
    progress.set_message("PyTorch: the same epoch".to_owned());
    let python = args.peer_python.clone().unwrap_or_else(default_peer_python);
    let (mut peer_1, mut peer_all) = (None, None);
    let peer = if args.no_peer {
        "skipped (--no-peer)".to_owned()
    } else if !python.is_file() {
        format!(
            "not installed ({} missing: run scripts/setup --peer)",
            python.display()
        )
    } else {
        let file = std::env::temp_dir().join(format!("hri-bench-rvae-{}.f32", std::process::id()));
        let mut bytes = Vec::with_capacity(training.len() * WINDOW * FRAME_DIM * 4);
        for window in &training {
            for (features, &label) in window.features.iter().zip(&window.labels) {
                for v in features.iter().copied().chain([f32::from(label)]) {
                    bytes.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
        std::fs::write(&file, &bytes).with_context(|| format!("writing {}", file.display()))?;
        let threads = std::thread::available_parallelism().map_or(1, usize::from);
        let outcome = run_peer(&python, &file, training.len(), 1)
            .and_then(|one| Ok((one, run_peer(&python, &file, training.len(), threads)?)));
        let _ = std::fs::remove_file(&file);
        match outcome {
            Ok((one, all)) => {
                peer_1 = Some(one);
                peer_all = Some(all);
                format!("PyTorch via {} (1 and {threads} threads)", python.display())
            }
            Err(e) => format!("failed: {e:#}"),
        }
    };
    progress.inc(1);
    progress.finish_and_clear();
    let mint_rvae = RvaeRow {
        windows: training.len(),
        train_windows_per_second: rvae_rate,
        peer,
        peer_windows_per_second_1_thread: peer_1,
        peer_windows_per_second_all_threads: peer_all,
        ratio_vs_peer_1_thread: peer_1.map(|p| rvae_rate / p),
        ratio_vs_peer_all_threads: peer_all.map(|p| rvae_rate / p),
    };
    let report = Report {
        backbones: table,
        mint_rvae,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!(
        "intent benchmark: pose+emotion (58 inputs), T = {WINDOW}, batch 64, burn flex CPU backend"
    );
    for row in &report.backbones {
        println!(
            "  {:<12} hidden {:>3}: training {:>7.0} windows/s; streaming {:>7.0} µs/frame median, {:>7.0} p90",
            format!("{:?}", row.architecture),
            row.hidden,
            row.train_windows_per_second,
            row.stream_median_us_per_frame,
            row.stream_p90_us_per_frame
        );
    }
    let r = &report.mint_rvae;
    println!(
        "  MINT-RVAE (MLP 256-128-64, GRU 128, latent 32): training {:.0} windows/s over {} windows",
        r.train_windows_per_second, r.windows
    );
    match (
        r.peer_windows_per_second_1_thread,
        r.peer_windows_per_second_all_threads,
    ) {
        (Some(one), Some(all)) => println!(
            "  peer, the same epoch in {}: {one:.0} windows/s on 1 thread (ours/peer {:.2}), {all:.0} on all threads (ours/peer {:.2})",
            r.peer,
            r.train_windows_per_second / one,
            r.train_windows_per_second / all
        ),
        _ => println!("  peer: {}", r.peer),
    }
    Ok(())
}
