//! Training an intent backbone on feature rows, optionally rebalanced with MINT-RVAE windows:
//! what `intent train` and the default model's recipe do.

use std::path::PathBuf;

use hri_intent::data::{FrameRow, group_tracks};
use hri_intent::features::{InputVariant, WINDOW};
#[cfg(feature = "burn")]
use hri_intent::rvae::{RvaeConfig, RvaeTrainOptions, TrainedRvae, train_rvae_on_threads};
use hri_intent::{
    Architecture, GruEngine, ModelConfig, Normalizer, TrainOptions, TrainedModel, Window, train,
    windows,
};
use indicatif::ProgressBar;

use crate::error::{Error, Result};

/// MINT-RVAE rebalancing of the training windows.
#[derive(Debug, Clone, PartialEq)]
pub struct Augmentation {
    /// A trained MINT-RVAE folder; without it one is trained on the same windows first.
    pub rvae_model: Option<PathBuf>,
    /// Epochs of that MINT-RVAE (paper: 700).
    pub rvae_epochs: usize,
    /// The stride of its training windows ([`hri_intent::rvae::RvaeTrainOptions::stride`]).
    pub rvae_stride: usize,
    /// Minority / majority window ratio after augmentation (1.0: balanced).
    pub ratio: f64,
}

/// What to train.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainRequest {
    /// Backbone.
    pub architecture: Architecture,
    /// Features the model reads.
    pub input: InputVariant,
    /// Hidden size (default: the paper's for this backbone and input).
    pub hidden: Option<usize>,
    /// Epochs.
    pub epochs: usize,
    /// Seed of initialisation, shuffling and augmentation.
    pub seed: u64,
    /// Which pass trains a GRU (the LSTM and the Transformer train on burn).
    pub gru_engine: GruEngine,
    /// MINT-RVAE rebalancing, if any.
    pub augment: Option<Augmentation>,
}

/// What augmentation did.
#[derive(Debug, Clone, PartialEq)]
pub struct AugmentationSummary {
    /// Real positive windows.
    pub real_positive: usize,
    /// Real negative windows.
    pub real_negative: usize,
    /// Windows added.
    pub added: usize,
    /// Whether the minority class is intent.
    pub minority_positive: bool,
    /// Windows generated.
    pub generated: usize,
    /// Minority / majority after augmentation.
    pub ratio_after: f64,
}

/// A trained model and what it was trained on.
pub struct Trained {
    /// The model (save it with [`TrainedModel::save`]).
    pub model: TrainedModel,
    /// Its configuration.
    pub config: ModelConfig,
    /// Training windows (after augmentation).
    pub windows: usize,
    /// Tracks in the rows.
    pub tracks: usize,
    /// Augmentation, when asked for.
    pub augmentation: Option<AugmentationSummary>,
}

/// Trains MINT-RVAE on windows on `threads` threads (1, or 2 for a helper thread: the same
/// weights either way), with `progress` advanced once per epoch.
#[cfg(feature = "burn")]
pub fn fit_rvae(
    normalizer: &Normalizer,
    training: &[Window],
    options: &RvaeTrainOptions,
    threads: usize,
    progress: &ProgressBar,
) -> Result<TrainedRvae> {
    progress.set_length(options.epochs as u64);
    let model = train_rvae_on_threads(
        &RvaeConfig::default(),
        normalizer.clone(),
        training,
        options,
        threads,
        |_, e| {
            progress.set_message(format!(
                "loss {:.3} (pose {:.3} emo {:.3} label {:.3} KL {:.2}, β {:.3}, tf {:.2})",
                e.total, e.pose, e.emotion, e.label, e.kl, e.beta, e.teacher_forcing
            ));
            progress.inc(1);
        },
    )?;
    Ok(model)
}

/// Trains a backbone on `rows` (the training split: the normalisation is fitted on them).
/// `progress` advances once per epoch.
pub fn train_on_rows(
    rows: &[FrameRow],
    request: &TrainRequest,
    progress: &ProgressBar,
) -> Result<Trained> {
    if rows.is_empty() {
        return Err(Error::invalid("training rows", "none"));
    }
    let mut config = ModelConfig::paper(request.architecture, request.input);
    if let Some(hidden) = request.hidden {
        config.hidden = hidden;
    }
    let normalizer = Normalizer::fit(rows)?;
    let tracks = group_tracks(rows);
    let mut training_windows = windows(&tracks, WINDOW, &normalizer);
    if training_windows.is_empty() {
        return Err(Error::invalid(
            "training rows",
            format!("no track has {WINDOW} frames, so there is no window to train on"),
        ));
    }
    let mut augmentation = None;
    if let Some(augment) = &request.augment {
        let (augmented, summary) = augment_windows(
            &training_windows,
            &normalizer,
            augment,
            request.seed,
            progress,
        )?;
        augmentation = Some(summary);
        training_windows = augmented;
    }
    let options = TrainOptions {
        epochs: request.epochs,
        seed: request.seed,
        gru_engine: request.gru_engine,
        ..TrainOptions::default()
    };
    progress.set_position(0);
    progress.set_length(request.epochs as u64);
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
    Ok(Trained {
        model,
        config,
        windows: training_windows.len(),
        tracks: tracks.len(),
        augmentation,
    })
}

/// The training windows rebalanced with MINT-RVAE windows (trained on them first unless
/// `augment` names a trained one).
#[cfg(feature = "burn")]
fn augment_windows(
    training: &[Window],
    normalizer: &Normalizer,
    augment: &Augmentation,
    seed: u64,
    progress: &ProgressBar,
) -> Result<(Vec<Window>, AugmentationSummary)> {
    let rvae = match &augment.rvae_model {
        Some(dir) => TrainedRvae::load(dir)?,
        None => fit_rvae(
            normalizer,
            training,
            &RvaeTrainOptions {
                epochs: augment.rvae_epochs,
                seed,
                stride: augment.rvae_stride,
                ..RvaeTrainOptions::default()
            },
            // Every core there is (at most two are used): the weights do not depend on it.
            std::thread::available_parallelism().map_or(1, std::num::NonZero::get),
            progress,
        )?,
    };
    let (augmented, report) = rvae.augment(training, normalizer, augment.ratio, seed)?;
    let summary = AugmentationSummary {
        real_positive: report.real_positive,
        real_negative: report.real_negative,
        added: report.added,
        minority_positive: report.minority_positive,
        generated: report.generated,
        ratio_after: report.ratio_after,
    };
    Ok((augmented, summary))
}

/// MINT-RVAE runs on burn: a build without the `burn` feature refuses augmentation.
#[cfg(not(feature = "burn"))]
fn augment_windows(
    _training: &[Window],
    _normalizer: &Normalizer,
    _augment: &Augmentation,
    _seed: u64,
    _progress: &ProgressBar,
) -> Result<(Vec<Window>, AugmentationSummary)> {
    Err(without_burn("MINT-RVAE augmentation"))
}

/// The error of a build without the `burn` feature asked for what runs on burn (the LSTM,
/// the Transformer, MINT-RVAE, the paper's protocol, `bench intent`).
#[cfg(not(feature = "burn"))]
#[must_use]
pub fn without_burn(what: &str) -> Error {
    Error::invalid(
        what,
        "it runs on burn, and this binary was built without hri-bench's `burn` feature (as scripts/demo builds it); build with the default features: cargo build --release",
    )
}
