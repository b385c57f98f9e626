//! Training a backbone on windows (binary cross-entropy on every frame, Adam with L2 weight
//! decay), the trained model's file, per-window prediction and the streaming API.
//!
//! The LSTM and the Transformer train and run on burn (the `burn` feature). The GRU trains and
//! runs on its hand-written pass (`gru_backbone`) in every build, so that no cargo feature
//! changes a GRU's weights or probabilities; burn's GRU ([`GruEngine::Burn`]) is kept as the
//! reference the pass is tested and benchmarked against, and is not reachable from the CLI.
//!
//! ## Model files
//! A model is a folder: `intent-model.json` (`{"format": "hri-bench-intent-model", "version": 1,
//! "config": …, "normalizer": …, "training": …}`) and `weights.safetensors` (burn's tensor names).

use std::collections::VecDeque;
use std::path::Path;

#[cfg(feature = "burn")]
use burn::module::Module;
#[cfg(feature = "burn")]
use burn::optim::decay::WeightDecayConfig;
#[cfg(feature = "burn")]
use burn::optim::{AdamConfig, GradientsParams};
#[cfg(feature = "burn")]
use burn::tensor::{Device, Tensor, TensorData, activation::sigmoid};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{IntentError, Result};
use crate::features::FEATURE_DIM;
use crate::gru_backbone::{GruBackbone, GruTrainer};
#[cfg(feature = "burn")]
use crate::model::IntentNet;
use crate::model::{Architecture, ModelConfig};
use crate::normalize::Normalizer;
use crate::windows::Window;

/// Header of `intent-model.json`.
pub const MODEL_FORMAT: &str = "hri-bench-intent-model";
/// Version written by this crate.
pub const MODEL_VERSION: u32 = 1;

/// Serialises training runs on burn in one process (see [`train`]).
#[cfg(feature = "burn")]
pub(crate) static TRAINING_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Optimisation settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainOptions {
    /// Passes over the windows (default 30).
    pub epochs: usize,
    /// Windows per step (default 64, as the paper's MINT-RVAE training).
    pub batch: usize,
    /// Adam learning rate (default 1e-3).
    pub learning_rate: f64,
    /// L2 weight decay (default 1e-5).
    pub weight_decay: f64,
    /// Seed of weight initialisation and shuffling (default 42).
    pub seed: u64,
    /// Which pass trained a GRU (default [`GruEngine::DEFAULT`]; files written before the
    /// option were trained on burn).
    #[serde(default = "trained_on_burn")]
    pub gru_engine: GruEngine,
}

/// Which pass trains a GRU backbone; the LSTM and the Transformer train on burn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GruEngine {
    /// The hand-written pass (`gru_backbone`): the engine of every build and of the pinned
    /// default model, a few times faster than burn's.
    Backprop,
    /// burn's `Gru` through its autodiff: the reference the hand-written pass is tested
    /// against (`tests/models.rs`) and benchmarked beside (`bench intent`).
    Burn,
}

impl GruEngine {
    /// The hand-written pass, in every build.
    pub const DEFAULT: Self = Self::Backprop;
}

fn trained_on_burn() -> GruEngine {
    GruEngine::Burn
}

impl Default for TrainOptions {
    fn default() -> Self {
        Self {
            epochs: 30,
            batch: 64,
            learning_rate: 1e-3,
            weight_decay: 1e-5,
            seed: 42,
            gru_engine: GruEngine::DEFAULT,
        }
    }
}

/// A trained backbone with everything needed to run it on raw features.
#[derive(Debug)]
pub struct TrainedModel {
    /// Architecture and sizes.
    pub config: ModelConfig,
    /// Training-split statistics for the coordinates.
    pub normalizer: Normalizer,
    /// How it was trained, and the mean loss of each epoch.
    pub training: TrainingRecord,
    net: Network,
}

/// The network behind a [`TrainedModel`].
#[derive(Debug)]
enum Network {
    /// A GRU on its hand-written pass (trained by it, or loaded without burn).
    Gru(GruBackbone),
    /// Any backbone on burn.
    #[cfg(feature = "burn")]
    Burn(Box<IntentNet>),
}

/// What is stored about the training run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingRecord {
    /// The options used.
    pub options: TrainOptions,
    /// Mean loss per epoch.
    pub epoch_losses: Vec<f64>,
    /// Windows trained on.
    pub windows: usize,
}

#[derive(Serialize, Deserialize)]
struct ModelFile {
    format: String,
    version: u32,
    config: ModelConfig,
    normalizer: Normalizer,
    training: TrainingRecord,
}

#[cfg(feature = "burn")]
fn batch_tensor(
    config: &ModelConfig,
    windows: &[&[[f32; FEATURE_DIM]]],
    device: &Device,
) -> Tensor<3> {
    let length = windows.first().map_or(0, |w| w.len());
    let dim = config.input.dim();
    let mut values = Vec::with_capacity(windows.len() * length * dim);
    for window in windows {
        for frame in *window {
            values.extend_from_slice(config.input.select(frame));
        }
    }
    Tensor::from_data(
        TensorData::new(values, [windows.len(), length, dim]),
        device,
    )
}

/// Mean binary cross-entropy of logits against 0/1 targets, in the stable form
/// max(x, 0) − x·y + log(1 + e^(−|x|)).
#[cfg(feature = "burn")]
pub(crate) fn bce_with_logits(logits: Tensor<2>, targets: Tensor<2>) -> Tensor<1> {
    let loss =
        logits.clone().clamp_min(0.0) - logits.clone() * targets + logits.abs().neg().exp().log1p();
    loss.mean()
}

/// The checks every training run makes: some windows, all `window` frames long, positive
/// batch and epochs. `what` names the windows and the options in the error.
pub(crate) fn check_training_inputs(
    windows: &[Window],
    window: usize,
    batch: usize,
    epochs: usize,
    what: (&'static str, &'static str),
) -> Result<()> {
    if windows.is_empty() {
        return Err(IntentError::InvalidArgument {
            what: what.0,
            reason: "none".to_owned(),
        });
    }
    if windows.iter().any(|w| w.features.len() != window) {
        return Err(IntentError::InvalidArgument {
            what: what.0,
            reason: format!("every window must have {window} frames"),
        });
    }
    if batch == 0 || epochs == 0 {
        return Err(IntentError::InvalidArgument {
            what: what.1,
            reason: "batch and epochs must be positive".to_owned(),
        });
    }
    Ok(())
}

/// Trains `config` on `windows` (already normalised with `normalizer`, all of one length).
/// `on_epoch(epoch, mean_loss)` is called after each epoch (for progress bars).
///
/// The same seed gives the same weights, in one process and across processes. Runs on the
/// GRU's hand-written pass are independent of each other; concurrent runs on burn in one
/// process run one after the other, because burn's random generator is global. Without the
/// `burn` feature only the GRU trains, on the hand-written pass.
pub fn train(
    config: &ModelConfig,
    normalizer: Normalizer,
    windows: &[Window],
    options: &TrainOptions,
    on_epoch: impl FnMut(usize, f64),
) -> Result<TrainedModel> {
    check_training_inputs(
        windows,
        config.window,
        options.batch,
        options.epochs,
        ("training windows", "train options"),
    )?;
    config.validate()?;
    let (net, epoch_losses) = match (config.architecture, options.gru_engine) {
        (Architecture::Gru, GruEngine::Backprop) => train_gru(config, windows, options, on_epoch)?,
        #[cfg(feature = "burn")]
        _ => {
            let (net, losses) = train_on_burn(config, windows, options, on_epoch)?;
            (Network::Burn(Box::new(net)), losses)
        }
        #[cfg(not(feature = "burn"))]
        (architecture, _) => return Err(needs_burn(architecture)),
    };
    Ok(TrainedModel {
        config: config.clone(),
        normalizer,
        training: TrainingRecord {
            options: options.clone(),
            epoch_losses,
            windows: windows.len(),
        },
        net,
    })
}

/// The error of a build without burn asked for a backbone that needs it.
#[cfg(not(feature = "burn"))]
fn needs_burn(architecture: Architecture) -> IntentError {
    IntentError::InvalidArgument {
        what: "architecture",
        reason: format!(
            "the {architecture:?} on burn needs the `burn` feature, which this build lacks (it trains and runs the GRU on its hand-written pass only): build with the default features"
        ),
    }
}

/// Each window's selected inputs `[batch, T, inputs]` and labels `[batch, T]`, window-major.
fn batch_values(
    config: &ModelConfig,
    windows: &[Window],
    chunk: &[usize],
    inputs: &mut Vec<f32>,
    labels: &mut Vec<f32>,
) {
    inputs.clear();
    labels.clear();
    for &i in chunk {
        for frame in &windows[i].features {
            inputs.extend_from_slice(config.input.select(frame));
        }
        labels.extend(windows[i].labels.iter().map(|&l| f32::from(l)));
    }
}

/// The GRU on its hand-written pass: the same shuffles and batches as the burn backbones.
fn train_gru(
    config: &ModelConfig,
    windows: &[Window],
    options: &TrainOptions,
    mut on_epoch: impl FnMut(usize, f64),
) -> Result<(Network, Vec<f64>)> {
    let mut trainer = GruTrainer::new(GruBackbone::new(
        config.input.dim(),
        config.hidden,
        options.seed,
    ));
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut order: Vec<usize> = (0..windows.len()).collect();
    let mut epoch_losses = Vec::with_capacity(options.epochs);
    let (mut inputs, mut labels) = (Vec::new(), Vec::new());
    for epoch in 0..options.epochs {
        order.shuffle(&mut rng);
        let mut total = 0.0;
        let mut batches = 0usize;
        for chunk in order.chunks(options.batch) {
            batch_values(config, windows, chunk, &mut inputs, &mut labels);
            total += trainer.gradients(&inputs, &labels, chunk.len(), config.window)?;
            batches += 1;
            trainer.adam(options.learning_rate, options.weight_decay);
        }
        let mean = total / batches.max(1) as f64;
        epoch_losses.push(mean);
        on_epoch(epoch, mean);
    }
    Ok((Network::Gru(trainer.into_net()), epoch_losses))
}

/// The LSTM or the Transformer through burn's autodiff and Adam.
#[cfg(feature = "burn")]
fn train_on_burn(
    config: &ModelConfig,
    windows: &[Window],
    options: &TrainOptions,
    mut on_epoch: impl FnMut(usize, f64),
) -> Result<(IntentNet, Vec<f64>)> {
    // burn's random generator is one per backend, shared by every thread: hold this lock for
    // the whole run so that initialisation and dropout draw the same numbers every time.
    let _serialised = TRAINING_LOCK
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let device = Device::flex().autodiff();
    device.seed(options.seed);
    let mut net = config.init(&device)?;
    let mut optimizer = AdamConfig::new()
        .with_weight_decay(Some(WeightDecayConfig::new(options.weight_decay as f32)))
        .init();
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut order: Vec<usize> = (0..windows.len()).collect();
    let mut epoch_losses = Vec::with_capacity(options.epochs);
    for epoch in 0..options.epochs {
        order.shuffle(&mut rng);
        let mut total = 0.0;
        let mut batches = 0usize;
        for chunk in order.chunks(options.batch) {
            let features: Vec<&[[f32; FEATURE_DIM]]> = chunk
                .iter()
                .map(|&i| windows[i].features.as_slice())
                .collect();
            let labels: Vec<f32> = chunk
                .iter()
                .flat_map(|&i| windows[i].labels.iter().map(|&l| f32::from(l)))
                .collect();
            let input = batch_tensor(config, &features, &device);
            let targets = Tensor::<2>::from_data(
                TensorData::new(labels, [chunk.len(), config.window]),
                &device,
            );
            let loss = bce_with_logits(net.forward(input), targets);
            total += f64::from(loss.clone().into_scalar::<f32>());
            batches += 1;
            let grads = GradientsParams::from_grads(loss.backward(), &net);
            net = optimizer.step(options.learning_rate, net, grads);
        }
        let mean = total / batches.max(1) as f64;
        epoch_losses.push(mean);
        on_epoch(epoch, mean);
    }
    Ok((net.valid(), epoch_losses))
}

/// One GRU gate's weights in burn's layout: a transform's weight is `[inputs, hidden]`
/// row-major, applied as `x · W + b`.
#[derive(Debug, Clone, PartialEq)]
pub struct GateWeights {
    /// `W_i·` `[inputs, hidden]`.
    pub input_weight: Vec<f32>,
    /// `b_i·` `[hidden]`.
    pub input_bias: Vec<f32>,
    /// `W_h·` `[hidden, hidden]`.
    pub hidden_weight: Vec<f32>,
    /// `b_h·` `[hidden]`.
    pub hidden_bias: Vec<f32>,
}

/// A GRU model's weights, what an exporter (`hri-bench intent export`) writes into another
/// format. The formula is PyTorch's `nn.GRU` (the reset applied after the hidden product) with
/// a per-frame linear head and a sigmoid.
#[derive(Debug, Clone, PartialEq)]
pub struct GruWeights {
    /// Input values a frame.
    pub inputs: usize,
    /// State size H.
    pub hidden: usize,
    /// The reset, update and candidate gates, in that order.
    pub gates: [GateWeights; 3],
    /// The head's weight `[hidden]`.
    pub head_weight: Vec<f32>,
    /// The head's bias.
    pub head_bias: f32,
}

impl TrainedModel {
    /// The GRU's weights, for an exporter; `None` for the LSTM and the Transformer.
    #[must_use]
    pub fn gru_weights(&self) -> Option<GruWeights> {
        match &self.net {
            Network::Gru(net) => Some(net.weights()),
            #[cfg(feature = "burn")]
            Network::Burn(_) => None,
        }
    }

    /// Per-frame probabilities of windows of normalised features.
    pub fn predict_normalised(&self, windows: &[&[[f32; FEATURE_DIM]]]) -> Result<Vec<Vec<f32>>> {
        let Some(first) = windows.first() else {
            return Ok(Vec::new());
        };
        let length = first.len();
        if length == 0 || length > self.config.window || windows.iter().any(|w| w.len() != length) {
            return Err(IntentError::InvalidArgument {
                what: "prediction windows",
                reason: format!(
                    "all windows need the same length, 1..={} frames",
                    self.config.window
                ),
            });
        }
        let values: Vec<f32> = match &self.net {
            Network::Gru(net) => {
                let mut inputs = Vec::with_capacity(windows.len() * length * net.inputs());
                for window in windows {
                    for frame in *window {
                        inputs.extend_from_slice(self.config.input.select(frame));
                    }
                }
                net.logits(&inputs, windows.len(), length)
                    .into_iter()
                    .map(crate::recurrent::sigmoid)
                    .collect()
            }
            #[cfg(feature = "burn")]
            Network::Burn(net) => {
                let device = Device::flex();
                let input = batch_tensor(&self.config, windows, &device);
                let probabilities = sigmoid(net.forward(input));
                probabilities.into_data().try_to_vec::<f32>().map_err(|e| {
                    IntentError::InvalidArgument {
                        what: "model output",
                        reason: format!("{e:?}"),
                    }
                })?
            }
        };
        Ok(values.chunks(length).map(<[f32]>::to_vec).collect())
    }

    /// Per-frame probabilities of one track's raw features, each frame's being the model's
    /// output for the window of up to T frames ending there (what [`IntentStream`] returns
    /// frame by frame). Batched: the backbones are causal, so the first window's outputs are
    /// the outputs of its prefixes.
    pub fn track_probabilities(&self, features: &[[f32; FEATURE_DIM]]) -> Result<Vec<f64>> {
        let normalised: Vec<[f32; FEATURE_DIM]> =
            features.iter().map(|f| self.normalizer.apply(f)).collect();
        let window = self.config.window;
        if normalised.len() <= window {
            if normalised.is_empty() {
                return Ok(Vec::new());
            }
            let out = self.predict_normalised(&[normalised.as_slice()])?;
            return Ok(out[0].iter().map(|&p| f64::from(p)).collect());
        }
        let mut out: Vec<f64> = Vec::with_capacity(normalised.len());
        let starts: Vec<usize> = (0..=normalised.len() - window).collect();
        for chunk in starts.chunks(512) {
            let batch: Vec<&[[f32; FEATURE_DIM]]> =
                chunk.iter().map(|&s| &normalised[s..s + window]).collect();
            let probabilities = self.predict_normalised(&batch)?;
            for (&start, p) in chunk.iter().zip(&probabilities) {
                if start == 0 {
                    out.extend(p.iter().map(|&v| f64::from(v)));
                } else {
                    out.push(p.last().copied().map_or(0.0, f64::from));
                }
            }
        }
        Ok(out)
    }

    /// The probabilities of one track's frames under the warm-up rule ([`crate::warm_up`]):
    /// the model's output for the window of T frames ending at each frame, `None` for the first
    /// T − 1 frames.
    pub fn windowed_probabilities(
        &self,
        features: &[[f32; FEATURE_DIM]],
    ) -> Result<Vec<Option<f64>>> {
        let outputs = self.track_probabilities(features)?;
        Ok(crate::warm_up::mask(&outputs, self.config.window))
    }

    /// Saves the model folder (created if missing; retraining into it replaces the model).
    pub fn save(&self, dir: &Path) -> Result<()> {
        let file = ModelFile {
            format: MODEL_FORMAT.to_owned(),
            version: MODEL_VERSION,
            config: self.config.clone(),
            normalizer: self.normalizer.clone(),
            training: self.training.clone(),
        };
        match &self.net {
            Network::Gru(net) => {
                crate::folder::save_header(dir, "intent-model.json", &file)?;
                net.save_weights(&crate::folder::weights_path(dir))
            }
            #[cfg(feature = "burn")]
            Network::Burn(net) => {
                crate::folder::save(dir, "intent-model.json", &file, net.as_ref())
            }
        }
    }

    /// Loads a model folder written by [`Self::save`].
    pub fn load(dir: &Path) -> Result<Self> {
        let file: ModelFile =
            crate::folder::read_header(dir, "intent-model.json", MODEL_FORMAT, MODEL_VERSION)?;
        file.config.validate()?;
        // A GRU runs on the hand-written pass in every build (burn's GRU gives the same logits
        // to about 1e-6, not bit for bit, so running it would let a feature change results);
        // the LSTM and the Transformer run on burn.
        let net = match file.config.architecture {
            Architecture::Gru => Network::Gru(GruBackbone::load_weights(
                &crate::folder::existing_weights(dir)?,
                file.config.input.dim(),
                file.config.hidden,
            )?),
            #[cfg(feature = "burn")]
            _ => {
                // Building the network draws its throwaway weights from burn's global
                // generator: not while a training's seeded initialisation runs.
                let mut net = {
                    let _serialised = TRAINING_LOCK
                        .lock()
                        .unwrap_or_else(std::sync::PoisonError::into_inner);
                    file.config.init(&Device::flex())?
                };
                crate::folder::load_weights(dir, &mut net)?;
                Network::Burn(Box::new(net))
            }
            #[cfg(not(feature = "burn"))]
            other => {
                return Err(IntentError::Data {
                    path: dir.join("intent-model.json"),
                    line: 0,
                    message: needs_burn(other).to_string(),
                });
            }
        };
        Ok(Self {
            config: file.config,
            normalizer: file.normalizer,
            training: file.training,
            net,
        })
    }
}

/// One track's live intent estimate: keeps the last T normalised frames and returns the
/// probability of the newest frame each time one arrives.
#[derive(Debug, Clone)]
pub struct IntentStream {
    frames: VecDeque<[f32; FEATURE_DIM]>,
    window: usize,
}

impl IntentStream {
    /// An empty stream for `model`'s window.
    #[must_use]
    pub fn new(model: &TrainedModel) -> Self {
        Self {
            frames: VecDeque::with_capacity(model.config.window),
            window: model.config.window,
        }
    }

    /// Adds one frame of raw (not yet normalised) features; returns the newest frame's probability.
    pub fn push(&mut self, model: &TrainedModel, features: &[f32; FEATURE_DIM]) -> Result<f32> {
        if self.frames.len() == self.window {
            self.frames.pop_front();
        }
        self.frames.push_back(model.normalizer.apply(features));
        let window: Vec<[f32; FEATURE_DIM]> = self.frames.iter().copied().collect();
        let probabilities = model.predict_normalised(&[window.as_slice()])?;
        Ok(probabilities
            .first()
            .and_then(|p| p.last())
            .copied()
            .unwrap_or(0.0))
    }

    /// Frames held (≤ T).
    #[must_use]
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether no frame has arrived.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }
}
