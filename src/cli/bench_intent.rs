//! `hri-bench bench intent`: training throughput at the paper's sizes and streaming latency.

use std::time::Instant;

use clap::Args;
use hri_intent::data::{FrameRow, group_tracks};
use hri_intent::features::{FEATURE_DIM, InputVariant, WINDOW};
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
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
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
    let progress = ProgressBar::new(3);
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
    progress.finish_and_clear();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&table)?);
        return Ok(());
    }
    println!(
        "intent benchmark: pose+emotion (58 inputs), T = {WINDOW}, batch 64, burn flex CPU backend"
    );
    for row in &table {
        println!(
            "  {:<12} hidden {:>3}: training {:>7.0} windows/s; streaming {:>7.0} µs/frame median, {:>7.0} p90",
            format!("{:?}", row.architecture),
            row.hidden,
            row.train_windows_per_second,
            row.stream_median_us_per_frame,
            row.stream_p90_us_per_frame
        );
    }
    println!("  peer (the same epoch in PyTorch): not measured in this build (see the issue note)");
    Ok(())
}
