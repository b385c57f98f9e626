//! `hri-bench intent train|eval|rvae`: backbones and MINT-RVAE on per-frame feature rows.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::{Args, Subcommand, ValueEnum};
use hri_bench::models::default_model;
#[cfg(feature = "burn")]
use hri_bench::models::training::fit_rvae;
#[cfg(not(feature = "burn"))]
use hri_bench::models::training::without_burn;
use hri_bench::models::training::{Augmentation, TrainRequest, train_on_rows};
use hri_bench::progress;
#[cfg(feature = "burn")]
use hri_bench::reporting::plot;
use hri_intent::data::{FrameRow, group_tracks, read_rows};
#[cfg(feature = "burn")]
use hri_intent::data::{write_csv, write_jsonl};
use hri_intent::features::{InputVariant, WINDOW};
use hri_intent::metrics::{MeanSd, SequenceRule, evaluate_model};
#[cfg(feature = "burn")]
use hri_intent::protocol::{
    Execution, ProtocolOptions, Variant, checkpoint_progress, run_protocol, tables_markdown,
};
#[cfg(feature = "burn")]
use hri_intent::realism::{DiscriminatorOptions, discriminative_score, pca_embedding};
#[cfg(feature = "burn")]
use hri_intent::rvae::{
    RvaeEngine, RvaeTrainOptions, SampleClass, TrainedRvae, window_is_positive,
};
use hri_intent::{Architecture, GruEngine, TrainedModel};
#[cfg(feature = "burn")]
use hri_intent::{Normalizer, Window, windows};
use serde::Serialize;

#[derive(Debug, Subcommand)]
pub enum IntentCommand {
    /// Train a backbone on feature rows (.jsonl or .csv) and save the model folder.
    Train(TrainArgs),
    /// Frame- and sequence-level AUROC, macro-F1 and balanced accuracy of a model on rows, or
    /// with `--protocol paper` the paper's whole evaluation (Tables II and III).
    Eval(EvalArgs),
    /// MINT-RVAE, the paper's generator of synthetic windows: train, sample, score realism.
    #[command(subcommand)]
    Rvae(RvaeCommand),
    /// Check the pinned default model against this checkout's recipe and training scripts,
    /// and print its folder; `--retrain` runs the recipe again and says where it differs.
    DefaultModel(DefaultModelArgs),
    /// Write a GRU model (the default one unless `--model`) as one ONNX file in the bench's
    /// intent contract, normalisation inside the graph, checked against the model through ONNX
    /// Runtime: for the Python client, ROS 2 nodes or any runtime.
    Export(ExportArgs),
}

#[derive(Debug, Args)]
pub struct ExportArgs {
    /// Intent model folder [default: the pinned default model].
    #[arg(long)]
    model: Option<PathBuf>,
    /// The ONNX file to write.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Debug, Args)]
pub struct DefaultModelArgs {
    /// Run the recipe again (about 5 min on 2 cores) and compare the result with the pinned
    /// model byte for byte: exits 1, naming each difference, if they differ.
    #[arg(long)]
    retrain: bool,
    /// The retrained model's folder [default: <cache>/intent-model/retrained].
    #[arg(long, requires = "retrain")]
    out: Option<PathBuf>,
    /// Replace the pinned model in the repository (models/default-intent) with the retrained
    /// one, for a change of the recipe or of the training scripts; commit it afterwards.
    #[arg(long, requires = "retrain")]
    update: bool,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Arch {
    Gru,
    Lstm,
    Transformer,
}

/// A row of the protocol's tables.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum TableRow {
    /// The 51 pose values.
    PoseOnly,
    /// The 7 emotion probabilities.
    EmotionOnly,
    /// All 58, no augmentation.
    Multimodal,
    /// All 58, the training split rebalanced with MINT-RVAE.
    MultimodalRvae,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Input {
    Pose,
    Emotion,
    Multimodal,
}

/// Augmentation of the training windows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Augment {
    /// Rebalance the minority class with MINT-RVAE windows.
    MintRvae,
}

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Feature rows: the native .jsonl format or CSV (see hri_intent::data).
    #[arg(long)]
    data: PathBuf,
    /// Backbone.
    #[arg(long, value_enum, default_value = "gru")]
    arch: Arch,
    /// Features the model reads.
    #[arg(long, value_enum, default_value = "multimodal")]
    input: Input,
    /// Hidden size (default: the paper's for this backbone and input).
    #[arg(long)]
    hidden: Option<usize>,
    /// Epochs.
    #[arg(long, default_value_t = 30)]
    epochs: usize,
    /// Seed of initialisation and shuffling.
    #[arg(long, default_value_t = 42)]
    seed: u64,
    /// Model folder to write.
    #[arg(long)]
    out: PathBuf,
    /// Rebalance the training windows before training.
    #[arg(long, value_enum)]
    augment: Option<Augment>,
    /// A MINT-RVAE folder (`intent rvae train`) to augment with; without it one is trained on
    /// the same rows first.
    #[arg(long, requires = "augment")]
    rvae_model: Option<PathBuf>,
    /// Epochs of that MINT-RVAE (paper: 700).
    #[arg(long, default_value_t = 700)]
    rvae_epochs: usize,
    /// That MINT-RVAE trains on the windows starting every N frames (1: all; 15: chunks).
    #[arg(long, default_value_t = 1,
        value_parser = window_stride)]
    rvae_stride: usize,
    /// Minority / majority window ratio after augmentation (1.0: balanced).
    #[arg(long, default_value_t = 1.0)]
    augment_ratio: f64,
    /// Train K models, seeded seed, seed + 1, …, into `<out>/seed-<s>` (one model: `<out>`).
    #[arg(long, default_value_t = 1,
        value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=100))]
    seeds: usize,
    /// Rows to evaluate every trained model on (with --seeds: mean ± s.d. and a 95 % interval
    /// over the seeds, written to `<out>/seeds.json`).
    #[arg(long)]
    eval: Option<PathBuf>,
}

/// Evaluation protocols.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Protocol {
    /// 5-fold stratified CV on the single-person environments, two-split held-out test on the
    /// multi-person one; Tables II and III.
    Paper,
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Feature rows to evaluate on (a file, or a folder of .jsonl/.csv files).
    #[arg(long)]
    data: PathBuf,
    /// Model folder (for a single evaluation).
    #[arg(
        long,
        required_unless_present = "protocol",
        conflicts_with = "protocol"
    )]
    model: Option<PathBuf>,
    /// Run a whole protocol instead: trains every architecture × variant itself.
    #[arg(long, value_enum, requires = "out")]
    protocol: Option<Protocol>,
    /// Folder for `tables.md`, `results.json` and `checkpoint/`, which the same command
    /// resumes from after an interruption (protocol only).
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    rule: super::DetectorArgs,
    /// Protocol: backbone training epochs.
    #[arg(long, default_value_t = 30)]
    epochs: usize,
    /// Protocol: MINT-RVAE training epochs (paper: 700).
    #[arg(long, default_value_t = 700)]
    rvae_epochs: usize,
    /// Protocol: MINT-RVAE trains on the windows starting every N frames (1: all; 15: chunks).
    #[arg(long, default_value_t = 1,
        value_parser = window_stride)]
    rvae_stride: usize,
    /// Protocol: cross-validation folds (paper: 5).
    #[arg(long, default_value_t = 5)]
    folds: usize,
    /// Protocol: environments held out of training (paper: the two-person Env3).
    #[arg(long, value_delimiter = ',', default_value = "two-person")]
    held_out: Vec<String>,
    /// Protocol: backbones.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "gru,lstm,transformer"
    )]
    arch: Vec<Arch>,
    /// Protocol: the tables' rows, in this order. Commands with other `--arch` or
    /// `--variants` may share one `--out` (one per core); a last one with all of them reads
    /// their runs and writes the whole tables.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "pose-only,emotion-only,multimodal,multimodal-rvae"
    )]
    variants: Vec<TableRow>,
    /// Protocol: seed of folds and training.
    #[arg(long, default_value_t = 42)]
    seed: u64,
    /// Protocol: training seeds per split (each run repeated with seed, seed + 1, …); the
    /// tables summarise every run with a 95 % interval.
    #[arg(long, default_value_t = 1,
        value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=100))]
    seeds: usize,
    /// Protocol: MINT-RVAEs trained at once, one per thread (default: one per CPU). The
    /// tables do not depend on it.
    #[arg(long,
        value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=256))]
    jobs: Option<usize>,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Subcommand)]
pub enum RvaeCommand {
    /// Train MINT-RVAE on feature rows and save the model folder.
    Train(RvaeTrainArgs),
    /// Generate windows and write them as feature rows (raw units, like recorded ones).
    Sample(RvaeSampleArgs),
    /// Realism of generated windows: discriminative score and a PCA plot of real vs synthetic.
    Score(RvaeScoreArgs),
}

#[derive(Debug, Args)]
pub struct RvaeTrainArgs {
    /// Feature rows (a file, or a folder of .jsonl/.csv files).
    #[arg(long)]
    data: PathBuf,
    /// Model folder to write.
    #[arg(long)]
    out: PathBuf,
    /// Epochs (paper: 700).
    #[arg(long, default_value_t = 700)]
    epochs: usize,
    /// Windows per step (paper: 64).
    #[arg(long, default_value_t = 64)]
    batch: usize,
    /// β warm-up length E_warm in epochs (paper: 5000).
    #[arg(long, default_value_t = 5000.0)]
    warmup_epochs: f64,
    /// Seed.
    #[arg(long, default_value_t = 42)]
    seed: u64,
    /// Train on the windows starting every N frames of a track: 1, every sliding window; 15,
    /// non-overlapping chunks (the paper gives no stride).
    #[arg(long, default_value_t = 1,
        value_parser = window_stride)]
    stride: usize,
    /// Threads for the hand-written pass: 1, or 2 to split its matrix products with a helper
    /// thread (the same weights either way) [default: the cores, at most 2].
    #[arg(long, default_value_t = default_threads(), hide_default_value = true,
        value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=256))]
    threads: usize,
}

/// The cores this process may use, at most the two the hand-written pass can use.
fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().min(2))
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Class {
    Intent,
    NoIntent,
    Any,
}

#[derive(Debug, Args)]
pub struct RvaeSampleArgs {
    /// MINT-RVAE folder.
    #[arg(long)]
    model: PathBuf,
    /// Windows to generate.
    #[arg(long, default_value_t = 100)]
    count: usize,
    /// Seed frames of which class.
    #[arg(long, value_enum, default_value = "intent")]
    class: Class,
    /// Seed of z and of the seed-frame draws.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Rows file to write (.jsonl or .csv); each window is one sequence `mint-rvae-N`.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Debug, Args)]
pub struct RvaeScoreArgs {
    /// MINT-RVAE folder.
    #[arg(long)]
    model: PathBuf,
    /// Real feature rows to compare with.
    #[arg(long)]
    data: PathBuf,
    /// Folder for `realism.json`, `embedding.svg` and `embedding.png`.
    #[arg(long)]
    out: PathBuf,
    /// Windows of each kind (at most the real ones available).
    #[arg(long, default_value_t = 1000)]
    count: usize,
    /// Discriminator epochs.
    #[arg(long, default_value_t = 20)]
    epochs: usize,
    /// Seed.
    #[arg(long, default_value_t = 7)]
    seed: u64,
}

pub fn run(command: IntentCommand) -> anyhow::Result<()> {
    match command {
        IntentCommand::Train(args) => train_command(&args),
        IntentCommand::Eval(args) => match args.protocol {
            Some(Protocol::Paper) => protocol_command(&args),
            None => eval_command(&args),
        },
        IntentCommand::Rvae(RvaeCommand::Train(args)) => rvae_train_command(&args),
        IntentCommand::Rvae(RvaeCommand::Sample(args)) => rvae_sample_command(&args),
        IntentCommand::Rvae(RvaeCommand::Score(args)) => rvae_score_command(&args),
        IntentCommand::DefaultModel(args) => default_model_command(&args),
        IntentCommand::Export(args) => export_command(&args),
    }
}

fn export_command(args: &ExportArgs) -> anyhow::Result<()> {
    let model = default_model::resolve(args.model.as_deref())?;
    let check = hri_bench::models::export::export(&model, &args.out)?;
    eprintln!(
        "intent export: {} → {} (ONNX Runtime matches the model to {:.1e} over {} frames)",
        model.display(),
        args.out.display(),
        check.max_difference,
        check.frames
    );
    println!("{}", args.out.display());
    Ok(())
}

fn default_model_command(args: &DefaultModelArgs) -> anyhow::Result<()> {
    if !args.retrain {
        let recipe = default_model::check_pin()?;
        eprintln!(
            "default model: {} pinned in {}, weights sha256 {}",
            recipe.recipe,
            default_model::PINNED_DIR,
            recipe.weights_sha256
        );
        println!("{}", default_model::ensure()?.display());
        return Ok(());
    }
    let out = args.out.clone().unwrap_or_else(|| {
        hri_bench::paths::cache_dir()
            .join("intent-model")
            .join("retrained")
    });
    let bar = progress::bar(
        0,
        "retraining the default intent model (about 5 min on 2 cores)",
    );
    let recipe = default_model::train_recipe(&out, &bar);
    bar.finish_and_clear();
    let recipe = recipe?;
    println!("{}", out.display());
    if args.update {
        let pinned = hri_bench::paths::repository_file(default_model::PINNED_DIR);
        for name in [
            "intent-model.json",
            "weights.safetensors",
            default_model::TRAINING_CASES_FILE,
            default_model::RECIPE_FILE,
        ] {
            std::fs::copy(out.join(name), pinned.join(name))
                .with_context(|| format!("copying {name} into {}", pinned.display()))?;
        }
        eprintln!(
            "default model: {} written into {} (weights sha256 {}); rebuild and commit it",
            recipe.recipe,
            pinned.display(),
            recipe.weights_sha256
        );
        return Ok(());
    }
    let differences = default_model::differences_from_pin(&out)?;
    let pinned = default_model::pinned_recipe()?;
    let code = if pinned.code_sha256 == recipe.code_sha256 {
        "the same code as the pin's".to_owned()
    } else {
        format!(
            "code that changed since the pin (sources sha256 {}, the pin's {})",
            recipe.code_sha256, pinned.code_sha256
        )
    };
    if differences.is_empty() {
        eprintln!(
            "default model: the recipe reproduced the pinned model byte for byte, with {code}"
        );
        return Ok(());
    }
    eprintln!("default model: retrained with {code}; it differs from the pin:");
    for line in &differences {
        eprintln!("  {line}");
    }
    bail!(
        "the retrained default model in {} differs from the pinned one in {} place(s), listed above",
        out.display(),
        differences.len()
    )
}

/// Trains one model with `seed` into `out`; returns it.
fn train_one(
    args: &TrainArgs,
    rows: &[FrameRow],
    seed: u64,
    out: &Path,
) -> anyhow::Result<TrainedModel> {
    let request = TrainRequest {
        architecture: architecture(args.arch),
        input: match args.input {
            Input::Pose => InputVariant::Pose,
            Input::Emotion => InputVariant::Emotion,
            Input::Multimodal => InputVariant::Multimodal,
        },
        hidden: args.hidden,
        epochs: args.epochs,
        seed,
        gru_engine: GruEngine::DEFAULT,
        augment: (args.augment == Some(Augment::MintRvae)).then(|| Augmentation {
            rvae_model: args.rvae_model.clone(),
            rvae_epochs: args.rvae_epochs,
            rvae_stride: args.rvae_stride,
            ratio: args.augment_ratio,
        }),
    };
    let bar = progress::bar(args.epochs as u64, "training");
    let trained = train_on_rows(rows, &request, &bar)
        .with_context(|| format!("training on {}", args.data.display()));
    bar.finish_and_clear();
    let trained = trained?;
    if let Some(report) = &trained.augmentation {
        println!(
            "MINT-RVAE augmentation: {} positive / {} negative windows; added {} {} windows ({} generated); minority/majority {:.2}",
            report.real_positive,
            report.real_negative,
            report.added,
            if report.minority_positive {
                "intent"
            } else {
                "no-intent"
            },
            report.generated,
            report.ratio_after
        );
    }
    trained
        .model
        .save(out)
        .with_context(|| format!("saving the model to {}", out.display()))?;
    let losses = &trained.model.training.epoch_losses;
    println!(
        "trained {:?} ({:?} input, hidden {}) on {} windows from {} tracks: loss {:.4} → {:.4}; saved {}",
        trained.config.architecture,
        trained.config.input,
        trained.config.hidden,
        trained.windows,
        trained.tracks,
        losses.first().copied().unwrap_or(f64::NAN),
        losses.last().copied().unwrap_or(f64::NAN),
        out.display()
    );
    Ok(trained.model)
}

#[derive(Debug, Serialize)]
struct SeedsReport {
    seeds: Vec<u64>,
    eval: Option<String>,
    final_loss: MeanSd,
    frame_auroc: Option<MeanSd>,
    frame_macro_f1: Option<MeanSd>,
    frame_balanced_accuracy: Option<MeanSd>,
    sequence_auroc: Option<MeanSd>,
    sequence_macro_f1: Option<MeanSd>,
    sequence_balanced_accuracy: Option<MeanSd>,
}

fn train_command(args: &TrainArgs) -> anyhow::Result<()> {
    let rows = read_rows(&args.data)?;
    if rows.is_empty() {
        bail!("{}: no rows", args.data.display());
    }
    let eval_tracks = match &args.eval {
        Some(path) => Some(group_tracks(&read_rows(path)?)),
        None => None,
    };
    let seeds: Vec<u64> = (0..args.seeds as u64)
        .map(|s| args.seed.wrapping_add(s))
        .collect();
    let (mut losses, mut metrics) = (Vec::new(), Vec::new());
    for &seed in &seeds {
        let out = if args.seeds == 1 {
            args.out.clone()
        } else {
            args.out.join(format!("seed-{seed}"))
        };
        let model = train_one(args, &rows, seed, &out)?;
        losses.push(
            model
                .training
                .epoch_losses
                .last()
                .copied()
                .unwrap_or(f64::NAN),
        );
        if let Some(tracks) = &eval_tracks {
            metrics.push(evaluate_model(
                &model,
                tracks,
                0.5,
                &SequenceRule::default(),
            )?);
        }
    }
    if args.seeds == 1 && eval_tracks.is_none() {
        return Ok(());
    }
    let column = |f: fn(&hri_intent::metrics::RunMetrics) -> f64| {
        (!metrics.is_empty()).then(|| MeanSd::of(&metrics.iter().map(f).collect::<Vec<_>>()))
    };
    let report = SeedsReport {
        seeds: seeds.clone(),
        eval: args.eval.as_ref().map(|p| p.display().to_string()),
        final_loss: MeanSd::of(&losses),
        frame_auroc: column(|m| m.frame.auroc),
        frame_macro_f1: column(|m| m.frame.macro_f1),
        frame_balanced_accuracy: column(|m| m.frame.balanced_accuracy),
        sequence_auroc: column(|m| m.sequence.auroc),
        sequence_macro_f1: column(|m| m.sequence.macro_f1),
        sequence_balanced_accuracy: column(|m| m.sequence.balanced_accuracy),
    };
    let show = |name: &str, m: &Option<MeanSd>| {
        if let Some(m) = m {
            println!(
                "  {name:<28} {:.3} ± {:.3} [95 % {:.3}, {:.3}] over {} seeds",
                m.mean, m.sd, m.ci95[0], m.ci95[1], m.n
            );
        }
    };
    println!("over training seeds {seeds:?}:");
    show("final training loss", &Some(report.final_loss));
    show("frame AUROC", &report.frame_auroc);
    show("frame macro-F1", &report.frame_macro_f1);
    show("frame balanced accuracy", &report.frame_balanced_accuracy);
    show("sequence AUROC", &report.sequence_auroc);
    show("sequence macro-F1", &report.sequence_macro_f1);
    show(
        "sequence balanced accuracy",
        &report.sequence_balanced_accuracy,
    );
    hri_bench::error::create_dir(&args.out)?;
    let path = args.out.join("seeds.json");
    std::fs::write(&path, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("writing {}", path.display()))?;
    println!("wrote {}", path.display());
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
    let Some(model_dir) = &args.model else {
        bail!("--model is required without --protocol");
    };
    let model = TrainedModel::load(model_dir)?;
    let rows = read_rows(&args.data)?;
    let tracks = group_tracks(&rows);
    let detector = args.rule.config()?;
    let rule = SequenceRule {
        k_run: detector.k_run,
        ..SequenceRule::default()
    };
    // The protocol's evaluation: every track's frames after its warm-up.
    let metrics = evaluate_model(&model, &tracks, detector.tau, &rule)?;
    let report = EvalReport {
        frames: metrics.frames,
        windows: metrics.windows,
        tau: detector.tau,
        k_run: detector.k_run,
        frame: metrics.frame,
        sequence: metrics.sequence,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!(
        "{} frames, {} windows, τ = {}, k_run = {} (each track's first {} frames have no probability)",
        report.frames,
        report.windows,
        report.tau,
        report.k_run,
        WINDOW - 1
    );
    for (level, m) in [("frame", report.frame), ("sequence", report.sequence)] {
        println!(
            "  {level:<9} AUROC {:.3}  macro-F1 {:.3}  balanced accuracy {:.3}",
            m.auroc, m.macro_f1, m.balanced_accuracy
        );
    }
    Ok(())
}

/// A MINT-RVAE window stride: a whole number of frames, 1 or more.
fn window_stride(text: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(0) => {
            Err("expected 1 or more (1 takes every window, 15 non-overlapping chunks)".to_owned())
        }
        Ok(stride) => Ok(stride),
        Err(e) => Err(format!("{e}; expected a whole number of frames, 1 or more")),
    }
}

#[cfg(feature = "burn")]
fn rows_and_windows(data: &Path) -> anyhow::Result<(Normalizer, Vec<Window>)> {
    let rows = read_rows(data)?;
    if rows.is_empty() {
        bail!("{}: no rows", data.display());
    }
    let normalizer = Normalizer::fit(&rows)?;
    let w = windows(&group_tracks(&rows), WINDOW, &normalizer);
    if w.is_empty() {
        bail!("{}: no track has {WINDOW} frames", data.display());
    }
    Ok((normalizer, w))
}

#[cfg(feature = "burn")]
fn rvae_train_command(args: &RvaeTrainArgs) -> anyhow::Result<()> {
    let (normalizer, training) = rows_and_windows(&args.data)?;
    let mut options = RvaeTrainOptions {
        epochs: args.epochs,
        batch: args.batch,
        seed: args.seed,
        engine: RvaeEngine::Backprop,
        stride: args.stride,
        ..RvaeTrainOptions::default()
    };
    options.loss.warmup_epochs = args.warmup_epochs;
    let bar = progress::bar(options.epochs as u64, "MINT-RVAE");
    let model = fit_rvae(&normalizer, &training, &options, args.threads, &bar);
    bar.finish_and_clear();
    let model = model?;
    model
        .save(&args.out)
        .with_context(|| format!("saving MINT-RVAE to {}", args.out.display()))?;
    plot::write_rvae_loss(&model.training, &args.out.join("loss.png"))?;
    let epochs = &model.training.epochs;
    let first = epochs.first().map_or(f64::NAN, |e| e.total);
    let last = epochs.last().map_or(f64::NAN, |e| e.total);
    let trained_on = || training.iter().filter(|w| model.training.options.takes(w));
    println!(
        "trained MINT-RVAE on {} windows ({} positive; stride {}) for {} epochs: loss {first:.4} → {last:.4}; saved {} (loss curve loss.png)",
        trained_on().count(),
        trained_on().filter(|w| window_is_positive(w)).count(),
        args.stride,
        epochs.len(),
        args.out.display()
    );
    Ok(())
}

#[cfg(feature = "burn")]
fn sample_class(class: Class) -> SampleClass {
    match class {
        Class::Intent => SampleClass::Intent,
        Class::NoIntent => SampleClass::NoIntent,
        Class::Any => SampleClass::Any,
    }
}

#[cfg(feature = "burn")]
fn rvae_sample_command(args: &RvaeSampleArgs) -> anyhow::Result<()> {
    let model = TrainedRvae::load(&args.model)?;
    let generated = model.sample(args.count, sample_class(args.class), args.seed)?;
    let mut rows = Vec::with_capacity(generated.len() * WINDOW);
    for (i, window) in generated.iter().enumerate() {
        for (k, (features, &label)) in window.features.iter().zip(&window.labels).enumerate() {
            rows.push(FrameRow {
                sequence: format!("mint-rvae-{i:05}"),
                environment: "synthetic".to_owned(),
                track: 0,
                frame: k as u32,
                time: k as f64 / 15.0,
                features: model.normalizer.invert(features),
                label,
            });
        }
    }
    match args.out.extension().and_then(|e| e.to_str()) {
        Some("csv") => write_csv(&args.out, &rows)?,
        Some("jsonl") => write_jsonl(&args.out, &rows)?,
        _ => bail!(
            "{}: unknown extension; expected .jsonl or .csv",
            args.out.display()
        ),
    }
    let positive = generated.iter().filter(|w| window_is_positive(w)).count();
    println!(
        "generated {} windows ({positive} intent by the paper's ≥ 7-frame rule) into {}",
        generated.len(),
        args.out.display()
    );
    Ok(())
}

#[cfg(feature = "burn")]
fn rvae_score_command(args: &RvaeScoreArgs) -> anyhow::Result<()> {
    let model = TrainedRvae::load(&args.model)?;
    let rows = read_rows(&args.data)?;
    if rows.is_empty() {
        bail!("{}: no rows", args.data.display());
    }
    // In the model's own normalisation, so real and generated windows are comparable.
    let mut real = windows(&group_tracks(&rows), WINDOW, &model.normalizer);
    if real.len() < 5 {
        bail!(
            "{}: fewer than 5 windows of {WINDOW} frames",
            args.data.display()
        );
    }
    let count = args.count.min(real.len());
    {
        use rand::SeedableRng;
        use rand::seq::SliceRandom;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(args.seed);
        real.shuffle(&mut rng);
        real.truncate(count);
    }
    let positive = real.iter().filter(|w| window_is_positive(w)).count();
    // As many intent-seeded windows as the real sample has positives, the rest no-intent.
    let mut synthetic = model.sample(positive, SampleClass::Intent, args.seed)?;
    synthetic.extend(model.sample(
        count - positive,
        SampleClass::NoIntent,
        args.seed.wrapping_add(1),
    )?);
    let bar = progress::spinner("training the real-vs-synthetic discriminator");
    let report = discriminative_score(
        &real,
        &synthetic,
        &DiscriminatorOptions {
            epochs: args.epochs,
            seed: args.seed,
            ..DiscriminatorOptions::default()
        },
    )?;
    bar.finish_and_clear();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let json = args.out.join("realism.json");
    std::fs::write(&json, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("writing {}", json.display()))?;
    let points = pca_embedding(&[&real, &synthetic]);
    plot::write_embedding(&points, report.discriminative_score, &args.out)?;
    println!(
        "discriminative score D = |0.5 − accuracy| = {:.3} (accuracy {:.3} on {} test windows; {} real + {} synthetic); wrote {} (realism.json, embedding.png)",
        report.discriminative_score,
        report.accuracy,
        report.test,
        report.real,
        report.synthetic,
        args.out.display()
    );
    Ok(())
}

#[cfg(feature = "burn")]
fn protocol_command(args: &EvalArgs) -> anyhow::Result<()> {
    let Some(out) = &args.out else {
        bail!("--protocol needs --out");
    };
    let rows = read_rows(&args.data)?;
    if rows.is_empty() {
        bail!("{}: no rows", args.data.display());
    }
    let detector = args.rule.config()?;
    let mut options = ProtocolOptions {
        folds: args.folds,
        held_out: args.held_out.clone(),
        architectures: args.arch.iter().map(|a| architecture(*a)).collect(),
        variants: args.variants.iter().map(|v| table_row(*v)).collect(),
        tau: detector.tau,
        seed: args.seed,
        seeds: args.seeds,
        ..ProtocolOptions::default()
    };
    options.rule.k_run = detector.k_run;
    options.train.epochs = args.epochs;
    options.train.seed = args.seed;
    options.rvae_train.epochs = args.rvae_epochs;
    options.rvae_train.stride = args.rvae_stride;
    options.rvae_train.seed = args.seed;
    // Every finished MINT-RVAE and backbone run is kept here, so that the same command
    // resumes an interrupted run (the paper's defaults take many hours).
    let checkpoint = out.join("checkpoint");
    let (rvaes, runs) = checkpoint_progress(&checkpoint)?;
    if rvaes + runs > 0 {
        eprintln!(
            "resuming from {}: {rvaes} MINT-RVAE(s) and {runs} backbone run(s) already finished",
            checkpoint.display()
        );
    }
    let execution = Execution {
        jobs: args
            .jobs
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, usize::from)),
        checkpoint: Some(checkpoint),
    };
    let bar = progress::bar(1, "paper protocol");
    let results = run_protocol(&rows, &options, &execution, |done, total, what| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        bar.set_message(what.to_owned());
    })?;
    bar.finish_and_clear();
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let tables = tables_markdown(&results);
    std::fs::write(out.join("tables.md"), &tables)
        .with_context(|| format!("writing {}", out.join("tables.md").display()))?;
    std::fs::write(
        out.join("results.json"),
        serde_json::to_string_pretty(&results)?,
    )
    .with_context(|| format!("writing {}", out.join("results.json").display()))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&results)?);
    } else {
        println!("{tables}");
        println!("wrote {} (tables.md, results.json)", out.display());
    }
    Ok(())
}

#[cfg(feature = "burn")]
fn table_row(row: TableRow) -> Variant {
    match row {
        TableRow::PoseOnly => Variant::PoseOnly,
        TableRow::EmotionOnly => Variant::EmotionOnly,
        TableRow::Multimodal => Variant::Multimodal,
        TableRow::MultimodalRvae => Variant::MultimodalRvae,
    }
}

fn architecture(arch: Arch) -> Architecture {
    match arch {
        Arch::Gru => Architecture::Gru,
        Arch::Lstm => Architecture::Lstm,
        Arch::Transformer => Architecture::Transformer,
    }
}

#[cfg(not(feature = "burn"))]
fn rvae_train_command(_: &RvaeTrainArgs) -> anyhow::Result<()> {
    Err(without_burn("`hri-bench intent rvae train`").into())
}

#[cfg(not(feature = "burn"))]
fn rvae_sample_command(_: &RvaeSampleArgs) -> anyhow::Result<()> {
    Err(without_burn("`hri-bench intent rvae sample`").into())
}

#[cfg(not(feature = "burn"))]
fn rvae_score_command(_: &RvaeScoreArgs) -> anyhow::Result<()> {
    Err(without_burn("`hri-bench intent rvae score`").into())
}

#[cfg(not(feature = "burn"))]
fn protocol_command(_: &EvalArgs) -> anyhow::Result<()> {
    Err(without_burn("`hri-bench intent eval --protocol paper`").into())
}
