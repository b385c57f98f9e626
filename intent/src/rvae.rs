//! MINT-RVAE (paper §III): a recurrent VAE over 15-frame windows of pose, emotion and the
//! intent label, trained to predict each next frame, then sampled from N(0, I) to generate
//! windows that rebalance the minority class.
//!
//! ## Architecture (§III-A)
//! Each frame is x = [58 features (coordinates z-normalised), label] (D = 59).
//! - Encoder: per-frame MLP 256 → 128 → 64 (linear + batch norm + ReLU + dropout), a GRU, and
//!   from its last state the heads μ and log σ² of a latent z of size 32; z = μ + σ ⊙ ε.
//! - Decoder: a GRU whose state starts at tanh(W z); at every step its input is
//!   [z, ReLU(W_in x̃_k)] (z concatenated with the projected input). An output MLP maps the
//!   state to the next frame: pose linear, emotion softmax, label sigmoid.
//!
//! The paper does not state the GRU and projection widths; here they are 128 (encoder and
//! decoder state), 64 (input projection) and 128 (output MLP), all in [`RvaeConfig`].
//!
//! ## Training (§III-B)
//! The encoder reads frames 1..T−1; the decoder predicts frames 2..T one step ahead, fed the
//! true frame with the teacher-forcing probability τ_e (annealed linearly from 1 at the first
//! epoch to 0 at the last) and its own previous prediction otherwise (scheduled sampling; the
//! fed-back prediction is detached). The loss is λp·L_pose + λe·L_emo + λy·L_label + β_e·L_KL
//! with, as in the paper:
//! - L_pose = 0.8 · (1/(T−1)) Σ_k Σ_j (c + ν) ρ_δ(p̂ − p) + 0.2 · MSE(ĉ, c), ρ_δ the Huber
//!   function of each keypoint's 2-D residual norm, δ = 1, ν = 0.1, c the target confidence;
//! - L_emo = mean over steps of KL(e ‖ ê) = Σ_c e log((e + ε)/(ê + ε)), ε = 1e-8 (the paper
//!   names no ε; it keeps log 0 out of one-hot targets);
//! - L_label = binary cross-entropy of the label;
//! - L_KL = Σ_m max(KL_m, δ_FB), KL_m the batch-mean KL of latent m against N(0, 1), δ_FB = 0.1;
//! - β_e = β_max · min(e / E_warm, 1), β_max = 0.8, E_warm = 5000 epochs (the paper's numbers:
//!   with its 700 epochs β never passes 0.112);
//! - λp = 20, λe = 10, λy = 1; Adam, lr 1e-3, L2 weight decay 1e-5, batch 64, 700 epochs.
//!
//! All are [`RvaeLoss`] / [`RvaeTrainOptions`] fields with these defaults.
//!
//! ## Generation
//! z ~ N(0, I), the decoder seeded with a real first frame (drawn from a bank of training first
//! frames kept with the model, of the wanted class when one is asked for) and fed back its own
//! predictions for T − 1 steps. A generated window's labels are its label outputs ≥ 0.5.
//!
//! ## Model files
//! A folder with `mint-rvae.json` (`{"format": "hri-bench-mint-rvae", "version": 2, …}`) and
//! `weights.safetensors`.
//!
//! ## Speed
//! Training runs on `rvae_backprop`: the forward pass, the loss and every gradient written out
//! by hand over flat buffers, with burn's Adam, from the same initial weights
//! ([`RvaeEngine::Backprop`], the default). The same network trained through burn's autodiff
//! ([`RvaeEngine::Autodiff`]) is kept as the reference the hand-written gradients are tested
//! against and as the baseline of `hri-bench bench intent`. Both GRUs are `FusedGru` cells
//! (`fused_gru.rs`: PyTorch's `nn.GRU` formula and initialisation). The hand-written pass's
//! matrix products are `dense.rs`'s kernels, which give the same bits with AVX-512 as with AVX2
//! and FMA (`matrixmultiply` on CPUs with neither). A seed gives the same MINT-RVAE on every
//! run of one machine; across machines libm's `exp` (glibc picks it by CPU) may still differ.
//! The default intent model does not use MINT-RVAE.

use std::path::Path;

use burn::module::{Module, Param, RunningState};
use burn::nn::{BatchNorm, BatchNormConfig, Dropout, DropoutConfig, Linear, LinearConfig};
#[cfg(feature = "reference-engines")]
use burn::optim::decay::WeightDecayConfig;
#[cfg(feature = "reference-engines")]
use burn::optim::{AdamConfig, GradientsParams};
#[cfg(feature = "reference-engines")]
use burn::tensor::Distribution;
use burn::tensor::activation::{relu, sigmoid, softmax, tanh};
use burn::tensor::{Device, Tensor, TensorData};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{IntentError, Result};
#[cfg(feature = "reference-engines")]
use crate::features::KEYPOINTS;
use crate::features::{EMOTION_DIM, FEATURE_DIM, K_RUN, POSE_DIM};
use crate::fused_gru::{FusedGru, gate_linear};
use crate::normalize::Normalizer;
use crate::rvae_backprop::{Backprop, Batch, Layout, LinearSlot, Schedule};
pub use crate::rvae_config::{FRAME_DIM, RvaeConfig, RvaeLoss};
#[cfg(feature = "reference-engines")]
use crate::train::bce_with_logits;
use crate::train::{TRAINING_LOCK, check_training_inputs};
use crate::windows::Window;

/// Header of `mint-rvae.json`.
pub const RVAE_FORMAT: &str = "hri-bench-mint-rvae";
/// Version written by this crate.
/// 2: the GRUs are `FusedGru`s in PyTorch's layout (version 1 held burn `Gru`s).
pub const RVAE_VERSION: u32 = 2;
/// First frames kept per class to seed generation.
const SEED_BANK_PER_CLASS: usize = 512;
/// Windows decoded per batch when sampling.
const SAMPLE_BATCH: usize = 256;

impl RvaeConfig {
    fn init(&self, device: &Device) -> Result<RvaeNet> {
        self.validate()?;
        let mut mlp = Vec::with_capacity(self.mlp.len());
        let mut width = FRAME_DIM;
        for &next in &self.mlp {
            mlp.push(MlpBlock {
                linear: LinearConfig::new(width, next).init(device),
                norm: BatchNormConfig::new(next).init(device),
                dropout: DropoutConfig::new(self.dropout).init(),
            });
            width = next;
        }
        Ok(RvaeNet {
            mlp,
            encoder: FusedGru::new(width, self.encoder_hidden, device),
            mean: LinearConfig::new(self.encoder_hidden, self.latent).init(device),
            log_variance: LinearConfig::new(self.encoder_hidden, self.latent).init(device),
            latent_to_state: LinearConfig::new(self.latent, self.decoder_hidden).init(device),
            project: LinearConfig::new(FRAME_DIM, self.projection).init(device),
            // The decoder reads [z, projection]: z's part of its input product is its own
            // matrix so that it is computed once per window, not once per step.
            decoder: FusedGru::new(self.projection, self.decoder_hidden, device),
            latent_gates: gate_linear(self.latent, self.decoder_hidden, false, device),
            output_hidden: LinearConfig::new(self.decoder_hidden, self.output_hidden).init(device),
            output: LinearConfig::new(self.output_hidden, FRAME_DIM).init(device),
        })
    }
}

/// How the gradients are computed. Both train the same network from the same initial weights
/// with the same loss and optimiser; their random draws (dropout, ε, teacher forcing) come from
/// different generators, so the same seed gives each its own weights.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RvaeEngine {
    /// The hand-written forward and backward pass (`rvae_backprop`): the default, several
    /// times faster.
    Backprop,
    /// burn's autodiff: the reference, and how models written before this option were trained.
    Autodiff,
}

impl RvaeEngine {
    /// The engine of model files written before the option existed.
    fn before_the_option() -> Self {
        Self::Autodiff
    }
}

/// Optimisation settings of §III-B.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RvaeTrainOptions {
    /// Epochs (paper: 700).
    pub epochs: usize,
    /// Windows per step (paper: 64).
    pub batch: usize,
    /// Adam learning rate (paper: 1e-3).
    pub learning_rate: f64,
    /// L2 weight decay (paper: 1e-5).
    pub weight_decay: f64,
    /// Seed of initialisation, shuffling, ε and the teacher-forcing draws.
    pub seed: u64,
    /// Loss weights.
    pub loss: RvaeLoss,
    /// How the gradients are computed.
    #[serde(default = "RvaeEngine::before_the_option")]
    pub engine: RvaeEngine,
    /// Which of the sliding windows train it: those whose first frame is a multiple of
    /// `stride` into its track. 1 (the default) takes every window; the window length (15)
    /// cuts each track into non-overlapping chunks. The paper trains on "chunks of data
    /// sequence (with a window size of T = 15 frames)" (§III-A) and gives no stride.
    #[serde(default = "RvaeTrainOptions::every_window")]
    pub stride: usize,
}

impl RvaeTrainOptions {
    /// The stride of models saved before the option: every window.
    fn every_window() -> usize {
        1
    }

    /// Whether `window` is one of those that train at this stride.
    #[must_use]
    pub fn takes(&self, window: &Window) -> bool {
        window.start.is_multiple_of(self.stride.max(1))
    }
}

impl Default for RvaeTrainOptions {
    fn default() -> Self {
        Self {
            epochs: 700,
            batch: 64,
            learning_rate: 1e-3,
            weight_decay: 1e-5,
            seed: 42,
            loss: RvaeLoss::default(),
            engine: RvaeEngine::Backprop,
            stride: 1,
        }
    }
}

/// Teacher-forcing probability of epoch `epoch` of `epochs`: linear from 1 to 0.
#[must_use]
pub fn teacher_forcing(epoch: usize, epochs: usize) -> f64 {
    if epochs <= 1 {
        return 1.0;
    }
    1.0 - epoch as f64 / (epochs - 1) as f64
}

/// Mean loss terms of one epoch (unweighted terms, and the weighted total).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RvaeEpoch {
    /// λp·L_pose + λe·L_emo + λy·L_label + β_e·L_KL.
    pub total: f64,
    /// L_pose.
    pub pose: f64,
    /// L_emo.
    pub emotion: f64,
    /// L_label.
    pub label: f64,
    /// L_KL (after the free-bits floor).
    pub kl: f64,
    /// β_e used.
    pub beta: f64,
    /// Teacher-forcing probability used.
    pub teacher_forcing: f64,
}

/// What is stored about a training run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RvaeRecord {
    /// Options used.
    pub options: RvaeTrainOptions,
    /// Per-epoch losses.
    pub epochs: Vec<RvaeEpoch>,
    /// Windows trained on.
    pub windows: usize,
}

#[derive(Module, Debug)]
struct MlpBlock {
    linear: Linear,
    norm: BatchNorm,
    dropout: Dropout,
}

#[derive(Module, Debug)]
struct RvaeNet {
    mlp: Vec<MlpBlock>,
    encoder: FusedGru,
    mean: Linear,
    log_variance: Linear,
    latent_to_state: Linear,
    project: Linear,
    decoder: FusedGru,
    latent_gates: Linear,
    output_hidden: Linear,
    output: Linear,
}

/// The decoder's raw outputs over T − 1 steps and the posterior.
#[cfg(feature = "reference-engines")]
struct Decoded {
    /// Raw outputs `[batch, T − 1, 59]` (pose linear; emotion and label before softmax/sigmoid).
    raw: Tensor<3>,
    mean: Tensor<2>,
    log_variance: Tensor<2>,
}

impl RvaeNet {
    /// μ and log σ² of windows `[batch, steps, 59]`.
    #[cfg(feature = "reference-engines")]
    fn encode(&self, frames: Tensor<3>) -> (Tensor<2>, Tensor<2>) {
        let [batch, steps, dim] = frames.dims();
        let mut x = frames.reshape([batch * steps, dim]);
        for block in &self.mlp {
            x = block
                .dropout
                .forward(relu(block.norm.forward(block.linear.forward(x))));
        }
        let [_, width] = x.dims();
        let last = self.encoder.last_state(x.reshape([batch, steps, width]));
        (
            self.mean.forward(last.clone()),
            self.log_variance.forward(last),
        )
    }

    /// The decoder's input gates of frames `[rows, 59]`: the projection's part only (z's part,
    /// [`Self::latent_gates`], is added once per window).
    fn frame_gates(&self, frames: Tensor<2>) -> Tensor<2> {
        self.decoder.input_gates(relu(self.project.forward(frames)))
    }

    /// The raw next frame `[batch, 59]` of a decoder state.
    fn output(&self, state: Tensor<2>) -> Tensor<2> {
        self.output.forward(relu(self.output_hidden.forward(state)))
    }

    /// Decodes T − 1 steps from the first frame of `frames` `[batch, T, 59]` and `latent`;
    /// `teacher` is the probability of feeding the true frame instead of the prediction.
    #[cfg(feature = "reference-engines")]
    fn decode(&self, frames: &Tensor<3>, latent: Tensor<2>, teacher: f64) -> Tensor<3> {
        let [batch, length, dim] = frames.dims();
        let device = frames.device();
        let steps = length - 1;
        let latent_gates = self.latent_gates.forward(latent.clone());
        let mut state = tanh(self.latent_to_state.forward(latent));
        let gate_width = 3 * self.decoder.state_width();
        // The true frames' gates in one product: every step may read them, except under full
        // scheduled sampling, where only the first step does.
        let truth_steps = if teacher > 0.0 { steps } else { 1 };
        let truth_gates = self
            .frame_gates(
                frames
                    .clone()
                    .narrow(1, 0, truth_steps)
                    .reshape([batch * truth_steps, dim]),
            )
            .reshape([batch, truth_steps, gate_width]);
        let truth = |k: usize| truth_gates.clone().narrow(1, k, 1).squeeze_dim::<2>(1);
        if teacher >= 1.0 {
            // Nothing is fed back: the output MLP runs once over every step's state.
            let mut states = Vec::with_capacity(steps);
            for k in 0..steps {
                state = self.decoder.step(truth(k) + latent_gates.clone(), state);
                states.push(state.clone().unsqueeze_dim::<3>(1));
            }
            let width = self.decoder.state_width();
            let states = Tensor::cat(states, 1).reshape([batch * steps, width]);
            return self.output(states).reshape([batch, steps, FRAME_DIM]);
        }
        let mut previous: Option<Tensor<2>> = None;
        let mut outputs = Vec::with_capacity(steps);
        for k in 0..steps {
            // The gates are a row-wise function of the frame, so choosing gates row by row is
            // choosing frames row by row.
            let gates = match previous {
                None => truth(k),
                Some(predicted) if teacher <= 0.0 => self.frame_gates(predicted),
                Some(predicted) => {
                    let keep =
                        Tensor::<2>::random([batch, 1], Distribution::Bernoulli(teacher), &device);
                    truth(k) * keep.clone()
                        + self.frame_gates(predicted) * keep.neg().add_scalar(1.0)
                }
            };
            state = self.decoder.step(gates + latent_gates.clone(), state);
            let raw = self.output(state.clone());
            previous = Some(activate(raw.clone()).detach());
            outputs.push(raw.unsqueeze_dim::<3>(1));
        }
        Tensor::cat(outputs, 1)
    }

    /// T − 1 frames decoded autoregressively from `first` `[batch, 59]` and `latent`, each
    /// prediction fed back as the next input.
    fn generate(&self, first: Tensor<2>, latent: Tensor<2>, length: usize) -> Tensor<3> {
        let latent_gates = self.latent_gates.forward(latent.clone());
        let mut state = tanh(self.latent_to_state.forward(latent));
        let mut frame = first;
        let mut outputs = Vec::with_capacity(length - 1);
        for _ in 1..length {
            state = self
                .decoder
                .step(self.frame_gates(frame) + latent_gates.clone(), state);
            frame = activate(self.output(state.clone()));
            outputs.push(frame.clone().unsqueeze_dim::<3>(1));
        }
        Tensor::cat(outputs, 1)
    }

    /// The autodiff engine's forward pass; `noise` is ε `[batch, latent]`.
    #[cfg(feature = "reference-engines")]
    fn forward_train(&self, frames: Tensor<3>, teacher: f64, noise: Tensor<2>) -> Decoded {
        let [_, length, _] = frames.dims();
        let (mean, log_variance) = self.encode(frames.clone().narrow(1, 0, length - 1));
        let z = mean.clone() + log_variance.clone().mul_scalar(0.5).exp() * noise;
        Decoded {
            raw: self.decode(&frames, z, teacher),
            mean,
            log_variance,
        }
    }
}

impl RvaeNet {
    /// Each linear layer with its place in `layout`.
    fn linears<'a>(&'a self, layout: &'a Layout) -> Vec<(&'a Linear, &'a LinearSlot)> {
        let mut pairs: Vec<(&Linear, &LinearSlot)> = self
            .mlp
            .iter()
            .zip(&layout.mlp)
            .map(|(block, (slot, _))| (&block.linear, slot))
            .collect();
        pairs.extend([
            (&self.encoder.input, &layout.encoder_input),
            (&self.encoder.hidden, &layout.encoder_hidden),
            (&self.mean, &layout.mean),
            (&self.log_variance, &layout.log_variance),
            (&self.latent_to_state, &layout.latent_to_state),
            (&self.project, &layout.project),
            (&self.decoder.input, &layout.decoder_input),
            (&self.decoder.hidden, &layout.decoder_hidden),
            (&self.latent_gates, &layout.latent_gates),
            (&self.output_hidden, &layout.output_hidden),
            (&self.output, &layout.output),
        ]);
        pairs
    }

    /// The same, to write.
    fn linears_mut<'a>(&'a mut self, layout: &'a Layout) -> Vec<(&'a mut Linear, &'a LinearSlot)> {
        let Self {
            mlp,
            encoder,
            mean,
            log_variance,
            latent_to_state,
            project,
            decoder,
            latent_gates,
            output_hidden,
            output,
        } = self;
        let mut pairs: Vec<(&mut Linear, &LinearSlot)> = mlp
            .iter_mut()
            .zip(&layout.mlp)
            .map(|(block, (slot, _))| (&mut block.linear, slot))
            .collect();
        pairs.extend([
            (&mut encoder.input, &layout.encoder_input),
            (&mut encoder.hidden, &layout.encoder_hidden),
            (mean, &layout.mean),
            (log_variance, &layout.log_variance),
            (latent_to_state, &layout.latent_to_state),
            (project, &layout.project),
            (&mut decoder.input, &layout.decoder_input),
            (&mut decoder.hidden, &layout.decoder_hidden),
            (latent_gates, &layout.latent_gates),
            (output_hidden, &layout.output_hidden),
            (output, &layout.output),
        ]);
        pairs
    }

    /// Every parameter in `layout` order, and the batch norms' running means and variances.
    #[allow(clippy::type_complexity)]
    fn flat_parameters(&self, layout: &Layout) -> Result<(Vec<f32>, Vec<Vec<f32>>, Vec<Vec<f32>>)> {
        let mut params = vec![0.0f32; layout.size];
        for (linear, slot) in self.linears(layout) {
            params[slot.weight.clone()].copy_from_slice(&to_vec(linear.weight.val())?);
            if let (Some(bias), Some(range)) = (&linear.bias, &slot.bias) {
                params[range.clone()].copy_from_slice(&to_vec(bias.val())?);
            }
        }
        let (mut means, mut variances) = (Vec::new(), Vec::new());
        for (block, (_, norm)) in self.mlp.iter().zip(&layout.mlp) {
            params[norm.gamma.clone()].copy_from_slice(&to_vec(block.norm.gamma.val())?);
            params[norm.beta.clone()].copy_from_slice(&to_vec(block.norm.beta.val())?);
            means.push(to_vec(block.norm.running_mean.value())?);
            variances.push(to_vec(block.norm.running_var.value())?);
        }
        Ok((params, means, variances))
    }

    /// Sets every parameter from `params` (in `layout` order) and the running statistics.
    fn set_flat_parameters(
        &mut self,
        layout: &Layout,
        params: &[f32],
        running_mean: &[Vec<f32>],
        running_var: &[Vec<f32>],
    ) {
        let device = Device::flex();
        let vector = |values: &[f32]| {
            Tensor::<1>::from_data(TensorData::new(values.to_vec(), [values.len()]), &device)
        };
        for (linear, slot) in self.linears_mut(layout) {
            linear.weight = Param::from_tensor(Tensor::<2>::from_data(
                TensorData::new(
                    params[slot.weight.clone()].to_vec(),
                    [slot.inputs, slot.outputs],
                ),
                &device,
            ));
            if let Some(range) = &slot.bias {
                linear.bias = Some(Param::from_tensor(vector(&params[range.clone()])));
            }
        }
        for (l, (block, (_, norm))) in self.mlp.iter_mut().zip(&layout.mlp).enumerate() {
            block.norm.gamma = Param::from_tensor(vector(&params[norm.gamma.clone()]));
            block.norm.beta = Param::from_tensor(vector(&params[norm.beta.clone()]));
            block.norm.running_mean = RunningState::new(vector(&running_mean[l]));
            block.norm.running_var = RunningState::new(vector(&running_var[l]));
        }
    }
}

/// A raw output frame `[batch, 59]` in frame space: pose as is, emotion softmax, label sigmoid.
fn activate(raw: Tensor<2>) -> Tensor<2> {
    Tensor::cat(
        vec![
            raw.clone().narrow(1, 0, POSE_DIM),
            softmax(raw.clone().narrow(1, POSE_DIM, EMOTION_DIM), 1),
            sigmoid(raw.narrow(1, FEATURE_DIM, 1)),
        ],
        1,
    )
}

/// L_pose of predicted and target pose blocks `[batch, steps, 51]` (x, y, c per keypoint).
#[cfg(feature = "reference-engines")]
fn pose_loss(predicted: Tensor<3>, target: Tensor<3>, loss: &RvaeLoss) -> Tensor<1> {
    let [batch, steps, _] = target.dims();
    let predicted = predicted.reshape([batch, steps, KEYPOINTS, 3]);
    let target = target.reshape([batch, steps, KEYPOINTS, 3]);
    let residual = predicted.clone().narrow(3, 0, 2) - target.clone().narrow(3, 0, 2);
    let squared = residual.square().sum_dim(3);
    // The tiny offset keeps the gradient of the norm finite at a zero residual.
    let norm = squared.clone().add_scalar(1e-12).sqrt();
    let delta = loss.huber_delta;
    let inside = norm.clone().lower_equal_elem(delta).float();
    let huber = inside.clone() * squared.div_scalar(2.0 * delta)
        + inside.neg().add_scalar(1.0) * norm.sub_scalar(delta / 2.0);
    let confidence = target.narrow(3, 2, 1);
    let weighted = (confidence.clone().add_scalar(loss.confidence_floor) * huber).sum_dim(2);
    let coordinates = weighted.mean();
    let confidences = (predicted.narrow(3, 2, 1) - confidence).square().mean();
    coordinates.mul_scalar(loss.coordinate_share)
        + confidences.mul_scalar(1.0 - loss.coordinate_share)
}

/// L_emo: mean over steps of KL(target ‖ predicted), both `[batch, steps, 7]` distributions.
#[cfg(feature = "reference-engines")]
fn emotion_loss(predicted: Tensor<3>, target: Tensor<3>, epsilon: f64) -> Tensor<1> {
    let ratio = target.clone().add_scalar(epsilon).log() - predicted.add_scalar(epsilon).log();
    (target * ratio).sum_dim(2).mean()
}

/// L_KL with the free-bits floor: Σ_m max(mean over the batch of KL_m, δ_FB).
#[cfg(feature = "reference-engines")]
fn kl_loss(mean: Tensor<2>, log_variance: Tensor<2>, free_bits: f64) -> Tensor<1> {
    let per_entry = (mean.square() + log_variance.clone().exp() - log_variance)
        .sub_scalar(1.0)
        .mul_scalar(0.5);
    per_entry.mean_dim(0).clamp_min(free_bits).sum()
}

/// The four terms of one batch.
#[cfg(feature = "reference-engines")]
struct LossTerms {
    pose: Tensor<1>,
    emotion: Tensor<1>,
    label: Tensor<1>,
    kl: Tensor<1>,
}

#[cfg(feature = "reference-engines")]
fn loss_terms(decoded: &Decoded, targets: Tensor<3>, loss: &RvaeLoss) -> LossTerms {
    let raw = decoded.raw.clone();
    let [batch, steps, _] = raw.dims();
    let emotion_probabilities = softmax(raw.clone().narrow(2, POSE_DIM, EMOTION_DIM), 2);
    let label_logits = raw
        .clone()
        .narrow(2, FEATURE_DIM, 1)
        .reshape([batch, steps]);
    LossTerms {
        pose: pose_loss(
            raw.narrow(2, 0, POSE_DIM),
            targets.clone().narrow(2, 0, POSE_DIM),
            loss,
        ),
        emotion: emotion_loss(
            emotion_probabilities,
            targets.clone().narrow(2, POSE_DIM, EMOTION_DIM),
            loss.emotion_epsilon,
        ),
        label: bce_with_logits(
            label_logits,
            targets.narrow(2, FEATURE_DIM, 1).reshape([batch, steps]),
        ),
        kl: kl_loss(
            decoded.mean.clone(),
            decoded.log_variance.clone(),
            loss.free_bits,
        ),
    }
}

/// The frame vector of window frame `k`: 58 features then the label.
fn frame_vector(window: &Window, k: usize) -> [f32; FRAME_DIM] {
    let mut out = [0.0; FRAME_DIM];
    out[..FEATURE_DIM].copy_from_slice(&window.features[k]);
    out[FEATURE_DIM] = f32::from(window.labels[k]);
    out
}

#[cfg(feature = "reference-engines")]
fn frames_tensor(windows: &[&Window], device: &Device) -> Tensor<3> {
    let length = windows.first().map_or(0, |w| w.features.len());
    let mut values = Vec::with_capacity(windows.len() * length * FRAME_DIM);
    for window in windows {
        for k in 0..length {
            values.extend_from_slice(&frame_vector(window, k));
        }
    }
    Tensor::from_data(
        TensorData::new(values, [windows.len(), length, FRAME_DIM]),
        device,
    )
}

/// Whether a window is positive under the paper's sequence truth (≥ 7 positive frames).
#[must_use]
pub fn window_is_positive(window: &Window) -> bool {
    window.labels.iter().filter(|&&l| l == 1).count() >= K_RUN
}

/// A trained MINT-RVAE with the normalisation it was trained under and its seed frames.
#[derive(Debug)]
pub struct TrainedRvae {
    /// Sizes.
    pub config: RvaeConfig,
    /// Statistics of the coordinates (the windows it reads and writes are normalised).
    pub normalizer: Normalizer,
    /// How it was trained.
    pub training: RvaeRecord,
    seeds: SeedBank,
    net: RvaeNet,
}

/// First frames of training windows, by window class, that seed generation.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
struct SeedBank {
    positive: Vec<Vec<f32>>,
    negative: Vec<Vec<f32>>,
}

#[derive(Serialize, Deserialize)]
struct RvaeFile {
    format: String,
    version: u32,
    config: RvaeConfig,
    normalizer: Normalizer,
    training: RvaeRecord,
    seeds: SeedBank,
}

/// Trains MINT-RVAE on normalised windows (all of `config.window` frames) with
/// `options.engine`, on the calling thread. `on_epoch(epoch, losses)` is called after each
/// epoch. Same seed, same weights.
pub fn train_rvae(
    config: &RvaeConfig,
    normalizer: Normalizer,
    windows: &[Window],
    options: &RvaeTrainOptions,
    on_epoch: impl FnMut(usize, &RvaeEpoch),
) -> Result<TrainedRvae> {
    train_rvae_on_threads(config, normalizer, windows, options, 1, on_epoch)
}

/// [`train_rvae`] on `threads` threads: with 2 or more the hand-written pass
/// ([`RvaeEngine::Backprop`]) splits each large matrix product by rows between the calling
/// thread and one helper thread (more are not used). Every value is computed as on one thread,
/// so the weights are the same bits at any count; burn's autodiff ignores `threads`.
///
/// # Errors
/// As [`train_rvae`], and if the helper thread cannot be started.
pub fn train_rvae_on_threads(
    config: &RvaeConfig,
    normalizer: Normalizer,
    windows: &[Window],
    options: &RvaeTrainOptions,
    threads: usize,
    mut on_epoch: impl FnMut(usize, &RvaeEpoch),
) -> Result<TrainedRvae> {
    config.validate()?;
    if options.stride == 0 {
        return Err(IntentError::InvalidArgument {
            what: "MINT-RVAE options",
            reason: "stride must be at least 1 (1 takes every window)".to_owned(),
        });
    }
    // The windows say where they start, so every stride-th one of each track is a filter.
    let strided: Vec<Window>;
    let windows = if options.stride > 1 {
        strided = windows
            .iter()
            .filter(|w| options.takes(w))
            .cloned()
            .collect();
        &strided[..]
    } else {
        windows
    };
    check_training_inputs(
        windows,
        config.window,
        options.batch,
        options.epochs,
        ("MINT-RVAE training windows", "MINT-RVAE options"),
    )?;
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let (net, history) = match options.engine {
        RvaeEngine::Backprop if threads >= 2 => {
            let trained = crate::dense::with_helper("mint-rvae-products", || {
                train_backprop(config, windows, options, &mut rng, &mut on_epoch)
            })
            .map_err(|e| IntentError::InvalidArgument {
                what: "MINT-RVAE training",
                reason: format!("cannot start its helper thread: {e}"),
            })?;
            trained?
        }
        RvaeEngine::Backprop => train_backprop(config, windows, options, &mut rng, &mut on_epoch)?,
        #[cfg(feature = "reference-engines")]
        RvaeEngine::Autodiff => train_autodiff(config, windows, options, &mut rng, &mut on_epoch)?,
        #[cfg(not(feature = "reference-engines"))]
        RvaeEngine::Autodiff => {
            return Err(crate::reference_only("MINT-RVAE through burn's autodiff"));
        }
    };
    let mut seeds = SeedBank::default();
    let mut shuffled: Vec<&Window> = windows.iter().collect();
    shuffled.shuffle(&mut rng);
    for window in shuffled {
        let bank = if window_is_positive(window) {
            &mut seeds.positive
        } else {
            &mut seeds.negative
        };
        if bank.len() < SEED_BANK_PER_CLASS {
            bank.push(frame_vector(window, 0).to_vec());
        }
    }
    Ok(TrainedRvae {
        config: config.clone(),
        normalizer,
        training: RvaeRecord {
            options: options.clone(),
            epochs: history,
            windows: windows.len(),
        },
        seeds,
        net,
    })
}

/// Sums of one epoch's batch losses → the epoch's record.
#[derive(Default)]
struct EpochSums {
    sums: [f64; 5],
    batches: usize,
}

impl EpochSums {
    fn add(&mut self, terms: [f64; 5]) {
        for (sum, term) in self.sums.iter_mut().zip(terms) {
            *sum += term;
        }
        self.batches += 1;
    }

    fn record(&self, beta: f64, teacher: f64) -> RvaeEpoch {
        let n = self.batches.max(1) as f64;
        RvaeEpoch {
            total: self.sums[0] / n,
            pose: self.sums[1] / n,
            emotion: self.sums[2] / n,
            label: self.sums[3] / n,
            kl: self.sums[4] / n,
            beta,
            teacher_forcing: teacher,
        }
    }
}

/// The initial network of `seed`, the same for both engines. It draws from burn's global
/// generator, so the caller holds [`TRAINING_LOCK`].
fn initial_net(config: &RvaeConfig, seed: u64) -> Result<RvaeNet> {
    let device = Device::flex().autodiff();
    device.seed(seed);
    config.init(&device)
}

fn training_lock() -> std::sync::MutexGuard<'static, ()> {
    TRAINING_LOCK
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The epochs both engines share: shuffle, the epoch's schedule, `step` on every batch (it
/// returns the batch's total, pose, emotion, label and KL terms), the epoch's record.
fn run_epochs(
    windows: usize,
    options: &RvaeTrainOptions,
    rng: &mut ChaCha8Rng,
    on_epoch: &mut impl FnMut(usize, &RvaeEpoch),
    mut step: impl FnMut(&[usize], Schedule) -> [f64; 5],
) -> Vec<RvaeEpoch> {
    let mut order: Vec<usize> = (0..windows).collect();
    let mut history = Vec::with_capacity(options.epochs);
    for epoch in 0..options.epochs {
        order.shuffle(rng);
        let schedule = Schedule {
            teacher: teacher_forcing(epoch, options.epochs),
            beta: options.loss.beta(epoch),
        };
        let mut sums = EpochSums::default();
        for chunk in order.chunks(options.batch) {
            sums.add(step(chunk, schedule));
        }
        let record = sums.record(schedule.beta, schedule.teacher);
        history.push(record);
        on_epoch(epoch, &record);
    }
    history
}

/// [`RvaeEngine::Backprop`]: dropout masks, ε and the teacher-forcing draws from a second
/// stream of the seed's generator.
fn train_backprop(
    config: &RvaeConfig,
    windows: &[Window],
    options: &RvaeTrainOptions,
    rng: &mut ChaCha8Rng,
    on_epoch: &mut impl FnMut(usize, &RvaeEpoch),
) -> Result<(RvaeNet, Vec<RvaeEpoch>)> {
    let mut net = {
        let _serialised = training_lock();
        initial_net(config, options.seed)?.valid()
    };
    let layout = Layout::new(config);
    let (params, running_mean, running_var) = net.flat_parameters(&layout)?;
    let mut trainer = Backprop::new(config, params, running_mean, running_var);
    let mut draws = ChaCha8Rng::seed_from_u64(options.seed);
    draws.set_stream(1);
    let mut frames = Vec::new();
    let mut noise = Vec::new();
    let history = run_epochs(windows.len(), options, rng, on_epoch, |chunk, schedule| {
        frames.clear();
        for &i in chunk {
            for k in 0..config.window {
                frames.extend_from_slice(&frame_vector(&windows[i], k));
            }
        }
        noise.clear();
        noise.extend((0..chunk.len() * config.latent).map(|_| standard_normal(&mut draws)));
        let input = Batch {
            frames: &frames,
            windows: chunk.len(),
            schedule,
            loss: &options.loss,
            noise: &noise,
        };
        let terms = trainer.gradients(&input, &mut draws);
        trainer.adam(options.learning_rate, options.weight_decay);
        [
            terms.total,
            terms.pose,
            terms.emotion,
            terms.label,
            terms.kl,
        ]
    });
    net.set_flat_parameters(
        &layout,
        &trainer.params,
        &trainer.running_mean,
        &trainer.running_var,
    );
    Ok((net, history))
}

/// [`RvaeEngine::Autodiff`]: burn's autodiff and optimiser; dropout, ε and the teacher-forcing
/// draws from burn's global generator (held for the whole run).
#[cfg(feature = "reference-engines")]
fn train_autodiff(
    config: &RvaeConfig,
    windows: &[Window],
    options: &RvaeTrainOptions,
    rng: &mut ChaCha8Rng,
    on_epoch: &mut impl FnMut(usize, &RvaeEpoch),
) -> Result<(RvaeNet, Vec<RvaeEpoch>)> {
    let _serialised = training_lock();
    let device = Device::flex().autodiff();
    let mut net = initial_net(config, options.seed)?;
    let mut optimizer = AdamConfig::new()
        .with_weight_decay(Some(WeightDecayConfig::new(options.weight_decay as f32)))
        .init();
    let weights = &options.loss;
    let history = run_epochs(windows.len(), options, rng, on_epoch, |chunk, schedule| {
        let batch: Vec<&Window> = chunk.iter().map(|&i| &windows[i]).collect();
        let frames = frames_tensor(&batch, &device);
        let targets = frames.clone().narrow(1, 1, config.window - 1);
        let noise = Tensor::<2>::random(
            [batch.len(), config.latent],
            Distribution::Normal(0.0, 1.0),
            &device,
        );
        let decoded = net.forward_train(frames, schedule.teacher, noise);
        let terms = loss_terms(&decoded, targets, weights);
        let total = terms.pose.clone().mul_scalar(weights.pose_weight)
            + terms.emotion.clone().mul_scalar(weights.emotion_weight)
            + terms.label.clone().mul_scalar(weights.label_weight)
            + terms.kl.clone().mul_scalar(schedule.beta);
        let values = [&total, &terms.pose, &terms.emotion, &terms.label, &terms.kl]
            .map(|term| f64::from(term.clone().into_scalar::<f32>()));
        let grads = GradientsParams::from_grads(total.backward(), &net);
        // The optimiser takes the module by value; the clone shares its tensors.
        net = optimizer.step(options.learning_rate, net.clone(), grads);
        values
    });
    Ok((net.valid(), history))
}

/// Which windows to generate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SampleClass {
    /// Seeds from positive (intent) windows.
    Intent,
    /// Seeds from negative windows.
    NoIntent,
    /// Seeds from either.
    Any,
}

/// How augmentation went.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AugmentReport {
    /// Positive windows before.
    pub real_positive: usize,
    /// Negative windows before.
    pub real_negative: usize,
    /// Whether the minority class was the positive one.
    pub minority_positive: bool,
    /// Windows generated in all.
    pub generated: usize,
    /// Generated windows of the minority class that were added.
    pub added: usize,
    /// Minority / majority windows after.
    pub ratio_after: f64,
}

impl TrainedRvae {
    /// Generates `count` windows (normalised features, labels from the label head ≥ 0.5),
    /// z ~ N(0, I) and seed frames drawn with `seed`.
    pub fn sample(&self, count: usize, class: SampleClass, seed: u64) -> Result<Vec<Window>> {
        let bank: Vec<&Vec<f32>> = match class {
            SampleClass::Intent => self.seeds.positive.iter().collect(),
            SampleClass::NoIntent => self.seeds.negative.iter().collect(),
            SampleClass::Any => self
                .seeds
                .positive
                .iter()
                .chain(&self.seeds.negative)
                .collect(),
        };
        if bank.is_empty() && count > 0 {
            return Err(IntentError::InvalidArgument {
                what: "MINT-RVAE sampling",
                reason: format!("the model holds no seed frame of class {class:?}"),
            });
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let device = Device::flex();
        let length = self.config.window;
        let mut out = Vec::with_capacity(count);
        while out.len() < count {
            let batch = (count - out.len()).min(SAMPLE_BATCH);
            let mut first = Vec::with_capacity(batch * FRAME_DIM);
            for _ in 0..batch {
                let pick = rng.random_range(0..bank.len());
                first.extend_from_slice(bank[pick]);
            }
            let latent: Vec<f32> = (0..batch * self.config.latent)
                .map(|_| standard_normal(&mut rng))
                .collect();
            let first = Tensor::<2>::from_data(TensorData::new(first, [batch, FRAME_DIM]), &device);
            let latent = Tensor::<2>::from_data(
                TensorData::new(latent, [batch, self.config.latent]),
                &device,
            );
            let frames = self.net.generate(first.clone(), latent, length);
            let values = to_vec(Tensor::cat(vec![first.unsqueeze_dim::<3>(1), frames], 1))?;
            for (i, window) in values.chunks(length * FRAME_DIM).enumerate() {
                let mut features = Vec::with_capacity(length);
                let mut labels = Vec::with_capacity(length);
                for frame in window.chunks(FRAME_DIM) {
                    let mut f = [0.0f32; FEATURE_DIM];
                    f.copy_from_slice(&frame[..FEATURE_DIM]);
                    // Confidences are probabilities; the linear pose head can overshoot.
                    for c in f[..POSE_DIM].iter_mut().skip(2).step_by(3) {
                        *c = c.clamp(0.0, 1.0);
                    }
                    features.push(f);
                    labels.push(u8::from(frame[FEATURE_DIM] >= 0.5));
                }
                out.push(Window {
                    track: out.len() + i,
                    start: 0,
                    features,
                    labels,
                });
            }
        }
        Ok(out)
    }

    /// Rebalances `windows` (normalised with `target`): adds generated windows of the minority
    /// class until minority / majority reaches `ratio` (e.g. 1.0 for balance). Generated windows
    /// are brought from this model's normalisation to `target`'s; those whose labels land in
    /// the other class are dropped; generation stops after 20 rounds even if short.
    pub fn augment(
        &self,
        windows: &[Window],
        target: &Normalizer,
        ratio: f64,
        seed: u64,
    ) -> Result<(Vec<Window>, AugmentReport)> {
        if !(ratio > 0.0 && ratio.is_finite()) {
            return Err(IntentError::InvalidArgument {
                what: "augmentation ratio",
                reason: format!("{ratio} must be a positive number"),
            });
        }
        let positive = windows.iter().filter(|w| window_is_positive(w)).count();
        let negative = windows.len() - positive;
        let minority_positive = positive <= negative;
        let (minority, majority) = if minority_positive {
            (positive, negative)
        } else {
            (negative, positive)
        };
        let wanted = (ratio * majority as f64).ceil() as usize;
        let class = if minority_positive {
            SampleClass::Intent
        } else {
            SampleClass::NoIntent
        };
        let mut out = windows.to_vec();
        let (mut generated, mut added) = (0usize, 0usize);
        for round in 0..20u64 {
            let needed = wanted.saturating_sub(minority + added);
            if needed == 0 {
                break;
            }
            let batch = self.sample(needed, class, seed.wrapping_add(round))?;
            generated += batch.len();
            for mut window in batch {
                if window_is_positive(&window) == minority_positive && minority + added < wanted {
                    window.track = usize::MAX - added;
                    if self.normalizer != *target {
                        for frame in &mut window.features {
                            *frame = target.apply(&self.normalizer.invert(frame));
                        }
                    }
                    out.push(window);
                    added += 1;
                }
            }
        }
        let report = AugmentReport {
            real_positive: positive,
            real_negative: negative,
            minority_positive,
            generated,
            added,
            ratio_after: (minority + added) as f64 / majority.max(1) as f64,
        };
        Ok((out, report))
    }

    /// Saves the model folder (created if missing).
    pub fn save(&self, dir: &Path) -> Result<()> {
        let file = RvaeFile {
            format: RVAE_FORMAT.to_owned(),
            version: RVAE_VERSION,
            config: self.config.clone(),
            normalizer: self.normalizer.clone(),
            training: self.training.clone(),
            seeds: self.seeds.clone(),
        };
        crate::folder::save(dir, "mint-rvae.json", &file, &self.net)
    }

    /// Loads a folder written by [`Self::save`].
    pub fn load(dir: &Path) -> Result<Self> {
        let file: RvaeFile =
            crate::folder::read_header(dir, "mint-rvae.json", RVAE_FORMAT, RVAE_VERSION)?;
        if file
            .seeds
            .positive
            .iter()
            .chain(&file.seeds.negative)
            .any(|s| s.len() != FRAME_DIM)
        {
            return Err(IntentError::Data {
                path: dir.join("mint-rvae.json"),
                line: 0,
                message: format!("seed frames must have {FRAME_DIM} values"),
            });
        }
        // Building the network draws its throwaway weights from burn's global generator:
        // not while a training thread's seeded initialisation runs.
        let mut net = {
            let _serialised = training_lock();
            file.config.init(&Device::flex())?
        };
        crate::folder::load_weights(dir, &mut net)?;
        Ok(Self {
            config: file.config,
            normalizer: file.normalizer,
            training: file.training,
            seeds: file.seeds,
            net,
        })
    }
}

/// One N(0, 1) draw (Box–Muller), from the crate's seeded generator so that sampling does not
/// touch burn's global one.
fn standard_normal(rng: &mut ChaCha8Rng) -> f32 {
    let u1: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let u2: f64 = rng.random();
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

fn to_vec<const D: usize>(tensor: Tensor<D>) -> Result<Vec<f32>> {
    tensor
        .into_data()
        .try_to_vec::<f32>()
        .map_err(|e| IntentError::InvalidArgument {
            what: "tensor data",
            reason: format!("{e:?}"),
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dense::Simd;

    fn tensor3(values: Vec<f32>, shape: [usize; 3]) -> Tensor<3> {
        Tensor::from_data(TensorData::new(values, shape), &Device::flex())
    }

    fn scalar(t: Tensor<1>) -> f64 {
        f64::from(t.into_scalar::<f32>())
    }

    /// Small sizes, all different, so that a swapped dimension cannot go unnoticed.
    fn odd_sizes() -> RvaeConfig {
        RvaeConfig {
            window: 6,
            mlp: vec![13, 11],
            encoder_hidden: 9,
            latent: 5,
            decoder_hidden: 7,
            projection: 6,
            output_hidden: 8,
            dropout: 0.0,
        }
    }

    /// Windows `[batch, T, 59]`: coordinates around 0 (some residuals past the Huber δ),
    /// confidences in [0, 1], emotion distributions, labels 0/1.
    fn random_frames(batch: usize, length: usize, rng: &mut ChaCha8Rng) -> Vec<f32> {
        let mut frames = Vec::with_capacity(batch * length * FRAME_DIM);
        for _ in 0..batch * length {
            for _ in 0..KEYPOINTS {
                frames.push(2.0 * standard_normal(rng));
                frames.push(standard_normal(rng));
                frames.push(rng.random::<f32>());
            }
            let emotion: Vec<f32> = (0..EMOTION_DIM)
                .map(|_| rng.random::<f32>().powi(3))
                .collect();
            let sum: f32 = emotion.iter().sum();
            frames.extend(emotion.iter().map(|e| e / sum));
            frames.push(f32::from(u8::from(rng.random::<bool>())));
        }
        frames
    }

    fn close(ours: &[f32], reference: &[f32], what: &str) {
        let norm = reference.iter().map(|v| v * v).sum::<f32>().sqrt();
        let error = ours
            .iter()
            .zip(reference)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f32>()
            .sqrt();
        assert!(
            error <= 2e-3 * norm + 1e-6,
            "{what}: |ours − burn| = {error}, |burn| = {norm}"
        );
    }

    /// The builds of the pass's own loops (plain, AVX2, AVX-512: as many as this CPU has) give
    /// the same loss and gradient bits, with dropout and teacher forcing drawing from the
    /// stream and rows wide enough for the vector loops' full registers.
    #[test]
    fn every_build_of_the_pass_gives_the_same_bits() {
        let config = RvaeConfig {
            window: 6,
            mlp: vec![48, 37],
            encoder_hidden: 21,
            latent: 5,
            decoder_hidden: 19,
            projection: 17,
            output_hidden: 33,
            dropout: 0.25,
        };
        let loss = RvaeLoss::default();
        let batch = 9;
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let frames = random_frames(batch, config.window, &mut rng);
        let noise: Vec<f32> = (0..batch * config.latent)
            .map(|_| standard_normal(&mut rng))
            .collect();
        let layout = Layout::new(&config);
        let net = {
            let _serialised = training_lock();
            initial_net(&config, 7).unwrap()
        };
        let (params, means, variances) = net.valid().flat_parameters(&layout).unwrap();
        let levels: Vec<Simd> = [Simd::None, Simd::Avx2, Simd::Avx512]
            .into_iter()
            .filter(|&level| level <= Simd::widest())
            .collect();
        let mut runs = Vec::new();
        for &level in &levels {
            let mut pass = Backprop::new(&config, params.clone(), means.clone(), variances.clone());
            let mut draws = ChaCha8Rng::seed_from_u64(3);
            let input = Batch {
                frames: &frames,
                windows: batch,
                schedule: Schedule {
                    teacher: 0.5,
                    beta: 0.3,
                },
                loss: &loss,
                noise: &noise,
            };
            let value = pass.gradients_built_for(level, &input, &mut draws);
            let bits: Vec<u32> = pass.gradient().iter().map(|g| g.to_bits()).collect();
            runs.push((level, value.total.to_bits(), bits, draws.random::<u64>()));
        }
        let (_, total, bits, next) = &runs[0];
        assert!(bits.iter().any(|&b| b != 0), "an all-zero gradient");
        for (level, other_total, other_bits, other_next) in &runs[1..] {
            assert_eq!(other_total, total, "{level:?}: the loss");
            assert_eq!(other_next, next, "{level:?}: the draws taken");
            let first = bits.iter().zip(other_bits).position(|(a, b)| a != b);
            assert_eq!(
                first, None,
                "{level:?}: the gradient's first differing value"
            );
        }
    }

    /// The hand-written pass against burn's autodiff on the same weights, windows and ε, with
    /// full teacher forcing and with none (no random draws: dropout 0): the loss, every
    /// parameter's gradient, the batch norms' running statistics, then one Adam step.
    #[test]
    #[cfg(feature = "reference-engines")]
    fn hand_written_gradients_match_burn_autodiff() {
        let config = odd_sizes();
        let loss = RvaeLoss::default();
        let (batch, length) = (5, config.window);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let frames = random_frames(batch, length, &mut rng);
        let noise: Vec<f32> = (0..batch * config.latent)
            .map(|_| standard_normal(&mut rng))
            .collect();
        let layout = Layout::new(&config);
        // Initialisation draws from burn's global generator.
        let _serialised = training_lock();
        for teacher in [1.0, 0.0] {
            let net = initial_net(&config, 3).unwrap();
            let device = Device::flex().autodiff();
            let frames_tensor = Tensor::<3>::from_data(
                TensorData::new(frames.clone(), [batch, length, FRAME_DIM]),
                &device,
            );
            let noise_tensor = Tensor::<2>::from_data(
                TensorData::new(noise.clone(), [batch, config.latent]),
                &device,
            );
            let (params, means, variances) = net.valid().flat_parameters(&layout).unwrap();
            let mut ours = Backprop::new(&config, params, means, variances);
            let beta = 0.3;
            let decoded = net.forward_train(frames_tensor.clone(), teacher, noise_tensor);
            let terms = loss_terms(&decoded, frames_tensor.narrow(1, 1, length - 1), &loss);
            let total = terms.pose.mul_scalar(loss.pose_weight)
                + terms.emotion.mul_scalar(loss.emotion_weight)
                + terms.label.mul_scalar(loss.label_weight)
                + terms.kl.mul_scalar(beta);
            let reference = f64::from(total.clone().into_scalar::<f32>());
            let mut draws = ChaCha8Rng::seed_from_u64(0);
            let input = Batch {
                frames: &frames,
                windows: batch,
                schedule: Schedule { teacher, beta },
                loss: &loss,
                noise: &noise,
            };
            let value = ours.gradients(&input, &mut draws);
            assert!(
                (value.total - reference).abs() <= 1e-4 * reference.abs(),
                "teacher {teacher}: loss {} vs burn's {reference}",
                value.total
            );
            let grads = total.backward();
            let gradient = ours.gradient();
            for (i, (linear, slot)) in net.linears(&layout).into_iter().enumerate() {
                let weight = to_vec(linear.weight.val().grad(&grads).unwrap()).unwrap();
                close(
                    &gradient[slot.weight.clone()],
                    &weight,
                    &format!("linear {i} weight (teacher {teacher})"),
                );
                if let (Some(bias), Some(range)) = (&linear.bias, &slot.bias) {
                    let bias = to_vec(bias.val().grad(&grads).unwrap()).unwrap();
                    close(
                        &gradient[range.clone()],
                        &bias,
                        &format!("linear {i} bias (teacher {teacher})"),
                    );
                }
            }
            for (l, (block, (_, norm))) in net.mlp.iter().zip(&layout.mlp).enumerate() {
                let gamma = to_vec(block.norm.gamma.val().grad(&grads).unwrap()).unwrap();
                let shift = to_vec(block.norm.beta.val().grad(&grads).unwrap()).unwrap();
                close(
                    &gradient[norm.gamma.clone()],
                    &gamma,
                    &format!("norm {l} γ"),
                );
                close(&gradient[norm.beta.clone()], &shift, &format!("norm {l} β"));
                close(
                    &ours.running_mean[l],
                    &to_vec(block.norm.running_mean.value_sync()).unwrap(),
                    "running mean",
                );
                close(
                    &ours.running_var[l],
                    &to_vec(block.norm.running_var.value_sync()).unwrap(),
                    "running variance",
                );
            }
            if teacher >= 1.0 {
                let mut optimizer = AdamConfig::new()
                    .with_weight_decay(Some(WeightDecayConfig::new(1e-5)))
                    .init();
                let grads = GradientsParams::from_grads(grads, &net);
                let stepped = optimizer.step(1e-3, net, grads);
                ours.adam(1e-3, 1e-5);
                let (expected, _, _) = stepped.valid().flat_parameters(&layout).unwrap();
                close(&ours.params, &expected, "parameters after one Adam step");
                // A step must move them, or the comparison above proves nothing.
                let (before, _, _) = initial_net(&config, 3)
                    .unwrap()
                    .valid()
                    .flat_parameters(&layout)
                    .unwrap();
                assert!(
                    ours.params
                        .iter()
                        .zip(&before)
                        .any(|(a, b)| (a - b).abs() > 1e-4)
                );
            }
        }
    }

    #[test]
    fn pose_loss_matches_a_hand_computed_value() {
        // One step, 17 keypoints. Keypoint 0: residual (0.3, 0.4), norm 0.5 ≤ δ → 0.25/2 = 0.125,
        // weight c + ν = 0.9 + 0.1 = 1.0. Keypoint 1: residual (3, 4), norm 5 > δ → 5 − 0.5 =
        // 4.5, weight 0 + 0.1. Others exact with c = 0.5 → 0. Coordinate term = 0.125 + 0.45.
        // Confidences: predicted 0.5 everywhere; errors 0.4 (kp 0) and 0.5 (kp 1) → MSE =
        // (0.16 + 0.25) / 17.
        let mut target = vec![0.0f32; POSE_DIM];
        let mut predicted = vec![0.0f32; POSE_DIM];
        for k in 0..KEYPOINTS {
            target[3 * k + 2] = 0.5;
            predicted[3 * k + 2] = 0.5;
        }
        target[2] = 0.9;
        predicted[0] = 0.3;
        predicted[1] = 0.4;
        target[5] = 0.0;
        predicted[3] = 3.0;
        predicted[4] = 4.0;
        let loss = RvaeLoss::default();
        let value = scalar(pose_loss(
            tensor3(predicted, [1, 1, POSE_DIM]),
            tensor3(target, [1, 1, POSE_DIM]),
            &loss,
        ));
        let expected = 0.8 * (0.125 + 0.45) + 0.2 * (0.16 + 0.25) / 17.0;
        assert!((value - expected).abs() < 1e-5, "{value} vs {expected}");
    }

    #[test]
    fn emotion_loss_is_the_kl_of_target_to_prediction() {
        let target = vec![0.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0];
        let predicted = vec![0.25, 0.25, 0.1, 0.1, 0.1, 0.1, 0.1];
        let value = scalar(emotion_loss(
            tensor3(predicted, [1, 1, EMOTION_DIM]),
            tensor3(target, [1, 1, EMOTION_DIM]),
            1e-8,
        ));
        // 2 · 0.5 · ln(0.5 / 0.25) = ln 2; zero-probability targets add nothing.
        assert!((value - 2f64.ln()).abs() < 1e-5, "{value}");
    }

    #[test]
    fn label_loss_is_binary_cross_entropy() {
        let device = Device::flex();
        let logits = Tensor::<2>::from_data(TensorData::new(vec![0.0f32, 2.0], [1, 2]), &device);
        let targets = Tensor::<2>::from_data(TensorData::new(vec![1.0f32, 0.0], [1, 2]), &device);
        let value = scalar(bce_with_logits(logits, targets));
        // (−ln σ(0) − ln(1 − σ(2))) / 2 = (ln 2 + ln(1 + e²)) / 2.
        let expected = (2f64.ln() + (1.0 + 2f64.exp()).ln()) / 2.0;
        assert!((value - expected).abs() < 1e-5, "{value} vs {expected}");
    }

    #[test]
    fn kl_loss_applies_the_free_bits_floor_per_latent() {
        let device = Device::flex();
        // Latent 0: μ = 1, log σ² = 0 → KL 0.5. Latent 1: μ = 0, log σ² = 0 → 0, floored to 0.1.
        let mean = Tensor::<2>::from_data(TensorData::new(vec![1.0f32, 0.0], [1, 2]), &device);
        let log_variance =
            Tensor::<2>::from_data(TensorData::new(vec![0.0f32, 0.0], [1, 2]), &device);
        let value = scalar(kl_loss(mean, log_variance, 0.1));
        assert!((value - 0.6).abs() < 1e-6, "{value}");
    }

    #[test]
    fn schedules_follow_the_paper() {
        let loss = RvaeLoss::default();
        assert_eq!(loss.beta(0), 0.0);
        assert!((loss.beta(2500) - 0.4).abs() < 1e-12);
        assert!((loss.beta(9000) - 0.8).abs() < 1e-12);
        assert_eq!(teacher_forcing(0, 11), 1.0);
        assert!((teacher_forcing(5, 11) - 0.5).abs() < 1e-12);
        assert_eq!(teacher_forcing(10, 11), 0.0);
    }

    #[test]
    fn activation_makes_emotions_a_distribution_and_the_label_a_probability() {
        let device = Device::flex();
        let raw = Tensor::<2>::random([3, FRAME_DIM], Distribution::Normal(0.0, 3.0), &device);
        let values = to_vec(activate(raw.clone())).unwrap();
        let raw = to_vec(raw).unwrap();
        for (frame, raw) in values.chunks(FRAME_DIM).zip(raw.chunks(FRAME_DIM)) {
            assert_eq!(frame[..POSE_DIM], raw[..POSE_DIM]);
            let sum: f32 = frame[POSE_DIM..FEATURE_DIM].iter().sum();
            assert!((sum - 1.0).abs() < 1e-5);
            assert!((0.0..=1.0).contains(&frame[FEATURE_DIM]));
        }
    }
}
