//! `hri-bench intent train|eval`: backbones on per-frame feature rows.

use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::{Args, Subcommand, ValueEnum};
use hri_intent::data::{group_tracks, read_rows};
use hri_intent::features::{InputVariant, WINDOW};
use hri_intent::metrics::{SequenceRule, frame_metrics, sequence_windows};
use hri_intent::{
    Architecture, ModelConfig, Normalizer, TrainOptions, TrainedModel, train, windows,
};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

#[derive(Debug, Subcommand)]
pub enum IntentCommand {
    /// Train a backbone on feature rows (.jsonl or .csv) and save the model folder.
    Train(TrainArgs),
    /// Frame- and sequence-level AUROC, macro-F1 and balanced accuracy of a model on rows.
    Eval(EvalArgs),
    /// Train the bench's default model if it is not cached yet, and print its folder.
    DefaultModel,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub(crate) enum Arch {
    Gru,
    Lstm,
    Transformer,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub(crate) enum Input {
    Pose,
    Emotion,
    Multimodal,
}

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Feature rows: the native .jsonl format or CSV (see hri_intent::data).
    #[arg(long)]
    pub(crate) data: PathBuf,
    /// Backbone.
    #[arg(long, value_enum, default_value = "gru")]
    pub(crate) arch: Arch,
    /// Features the model reads.
    #[arg(long, value_enum, default_value = "multimodal")]
    pub(crate) input: Input,
    /// Hidden size (default: the paper's for this backbone and input).
    #[arg(long)]
    pub(crate) hidden: Option<usize>,
    /// Epochs.
    #[arg(long, default_value_t = 30)]
    pub(crate) epochs: usize,
    /// Seed of initialisation and shuffling.
    #[arg(long, default_value_t = 42)]
    pub(crate) seed: u64,
    /// Model folder to write.
    #[arg(long)]
    pub(crate) out: PathBuf,
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Feature rows to evaluate on.
    #[arg(long)]
    data: PathBuf,
    /// Model folder.
    #[arg(long)]
    model: PathBuf,
    /// Decision threshold τ.
    #[arg(long, default_value_t = 0.5)]
    tau: f64,
    /// Consecutive frames ≥ τ for a positive window (paper: 7).
    #[arg(long, default_value_t = 7)]
    k_run: usize,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

pub fn run(command: IntentCommand) -> anyhow::Result<()> {
    match command {
        IntentCommand::Train(args) => train_command(&args),
        IntentCommand::Eval(args) => eval_command(&args),
        IntentCommand::DefaultModel => {
            println!("{}", super::scenario::default_model()?.display());
            Ok(())
        }
    }
}

pub(crate) fn train_command(args: &TrainArgs) -> anyhow::Result<()> {
    let rows = read_rows(&args.data)?;
    if rows.is_empty() {
        bail!("{}: no rows", args.data.display());
    }
    let architecture = match args.arch {
        Arch::Gru => Architecture::Gru,
        Arch::Lstm => Architecture::Lstm,
        Arch::Transformer => Architecture::Transformer,
    };
    let input = match args.input {
        Input::Pose => InputVariant::Pose,
        Input::Emotion => InputVariant::Emotion,
        Input::Multimodal => InputVariant::Multimodal,
    };
    let mut config = ModelConfig::paper(architecture, input);
    if let Some(hidden) = args.hidden {
        config.hidden = hidden;
    }
    // Training statistics only: the rows given here are the training split.
    let normalizer = Normalizer::fit(&rows)?;
    let tracks = group_tracks(&rows);
    let training_windows = windows(&tracks, WINDOW, &normalizer);
    if training_windows.is_empty() {
        bail!(
            "{}: no track has {WINDOW} frames, so there is no window to train on",
            args.data.display()
        );
    }
    let options = TrainOptions {
        epochs: args.epochs,
        seed: args.seed,
        ..TrainOptions::default()
    };
    let progress = ProgressBar::new(args.epochs as u64);
    progress.set_style(
        ProgressStyle::with_template("{spinner} training [{bar:30}] epoch {pos}/{len} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let model = train(
        &config,
        normalizer,
        &training_windows,
        &options,
        |_, loss| {
            progress.set_message(format!("loss {loss:.4}"));
            progress.inc(1);
        },
    )?;
    progress.finish_and_clear();
    model
        .save(&args.out)
        .with_context(|| format!("saving the model to {}", args.out.display()))?;
    let losses = &model.training.epoch_losses;
    println!(
        "trained {:?} ({:?} input, hidden {}) on {} windows from {} tracks: loss {:.4} → {:.4}; saved {}",
        config.architecture,
        config.input,
        config.hidden,
        training_windows.len(),
        tracks.len(),
        losses.first().copied().unwrap_or(f64::NAN),
        losses.last().copied().unwrap_or(f64::NAN),
        args.out.display()
    );
    Ok(())
}

#[derive(Debug, Serialize)]
struct EvalReport {
    frames: usize,
    windows: usize,
    tau: f64,
    k_run: usize,
    frame: hri_intent::metrics::LevelMetrics,
    sequence: hri_intent::metrics::LevelMetrics,
}

fn eval_command(args: &EvalArgs) -> anyhow::Result<()> {
    let model = TrainedModel::load(&args.model)?;
    let rows = read_rows(&args.data)?;
    let tracks = group_tracks(&rows);
    let rule = SequenceRule {
        k_run: args.k_run,
        ..SequenceRule::default()
    };
    let (mut frame_labels, mut frame_probabilities) = (Vec::new(), Vec::new());
    let (mut window_truth, mut window_scores) = (Vec::new(), Vec::new());
    for track in &tracks {
        // The probability of each frame is the model's output for the window ending there.
        let mut stream = hri_intent::IntentStream::new(&model);
        let mut probabilities = Vec::with_capacity(track.rows.len());
        for row in &track.rows {
            probabilities.push(f64::from(stream.push(&model, &row.features)?));
        }
        let labels = track.labels();
        let (truth, scores) = sequence_windows(&labels, &probabilities, &rule)?;
        frame_labels.extend(labels);
        frame_probabilities.extend(probabilities);
        window_truth.extend(truth);
        window_scores.extend(scores);
    }
    let report = EvalReport {
        frames: frame_labels.len(),
        windows: window_truth.len(),
        tau: args.tau,
        k_run: args.k_run,
        frame: frame_metrics(&frame_labels, &frame_probabilities, args.tau)?,
        sequence: frame_metrics(&window_truth, &window_scores, args.tau)?,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!(
        "{} frames, {} windows, τ = {}, k_run = {}",
        report.frames, report.windows, report.tau, report.k_run
    );
    for (level, m) in [("frame", report.frame), ("sequence", report.sequence)] {
        println!(
            "  {level:<9} AUROC {:.3}  macro-F1 {:.3}  balanced accuracy {:.3}",
            m.auroc, m.macro_f1, m.balanced_accuracy
        );
    }
    Ok(())
}
