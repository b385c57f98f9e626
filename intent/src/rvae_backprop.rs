//! MINT-RVAE's training pass written out by hand: the forward pass of `rvae::RvaeNet` on a
//! batch, the loss of §III-B, every gradient by the chain rule, and burn's Adam with L2 weight
//! decay, on flat `f32` buffers.
//!
//! Why by hand: a profile of burn's autodiff epoch was spread over per-operation work (a graph
//! node, a fresh tensor and a copy for every small operation, separate kernels for every gate
//! function) and it trained at 0.3–0.5× PyTorch's speed on this project's CPU. Here a GRU step
//! is one matrix product and one loop over the gates in each direction, every product whose
//! rows do not depend on the recurrence (the encoder MLP, the input gates, the output MLP and
//! all weight gradients) is one product over the whole batch and all steps, and the large
//! buffers are kept from batch to batch. The arithmetic is the burn network's, checked gradient for
//! gradient against burn's autodiff on the same weights (`rvae::tests`).
//!
//! Rows are step-major: row `k · batch + b` is step k of window b. Matrices are row-major
//! with weights `[inputs, outputs]` as burn stores them.

use std::ops::Range;

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::dense::{
    Build, Mat, PlainBuild, Simd, add_bias_in, add_column_sums_in, both_in, gemm, split_columns,
};
use crate::features::{EMOTION_DIM, FEATURE_DIM, KEYPOINTS, POSE_DIM};
use crate::recurrent::{Adam, GruTape, back_through_time, gru_step_split, sigmoid, tanh};
use crate::rvae_config::{FRAME_DIM, RvaeConfig, RvaeLoss};

/// Where a linear layer's weight `[inputs, outputs]` and bias sit in the flat buffer.
#[derive(Debug, Clone)]
pub(crate) struct LinearSlot {
    /// Weight range.
    pub(crate) weight: Range<usize>,
    /// Bias range, if the layer has one.
    pub(crate) bias: Option<Range<usize>>,
    /// Inputs.
    pub(crate) inputs: usize,
    /// Outputs.
    pub(crate) outputs: usize,
}

/// A batch-norm layer's scale and shift.
#[derive(Debug, Clone)]
pub(crate) struct NormSlot {
    /// γ.
    pub(crate) gamma: Range<usize>,
    /// β.
    pub(crate) beta: Range<usize>,
}

/// Every parameter of the network, in one flat buffer.
#[derive(Debug, Clone)]
pub(crate) struct Layout {
    /// The encoder MLP: linear and batch norm per layer.
    pub(crate) mlp: Vec<(LinearSlot, NormSlot)>,
    /// Encoder GRU input gates `[mlp last, 3He]`.
    pub(crate) encoder_input: LinearSlot,
    /// Encoder GRU hidden gates `[He, 3He]`.
    pub(crate) encoder_hidden: LinearSlot,
    /// μ head.
    pub(crate) mean: LinearSlot,
    /// log σ² head.
    pub(crate) log_variance: LinearSlot,
    /// z → the decoder's first state.
    pub(crate) latent_to_state: LinearSlot,
    /// The decoder's input projection.
    pub(crate) project: LinearSlot,
    /// Decoder GRU input gates of the projection.
    pub(crate) decoder_input: LinearSlot,
    /// Decoder GRU hidden gates.
    pub(crate) decoder_hidden: LinearSlot,
    /// z's part of the decoder's input gates (no bias).
    pub(crate) latent_gates: LinearSlot,
    /// Output MLP hidden layer.
    pub(crate) output_hidden: LinearSlot,
    /// Output MLP last layer.
    pub(crate) output: LinearSlot,
    /// Values in all.
    pub(crate) size: usize,
}

impl Layout {
    /// Every linear layer, in the order [`Layout::new`] places their weights in the buffer.
    fn linears(&self) -> Vec<&LinearSlot> {
        let mut slots: Vec<&LinearSlot> = self.mlp.iter().map(|(slot, _)| slot).collect();
        slots.extend([
            &self.encoder_input,
            &self.encoder_hidden,
            &self.mean,
            &self.log_variance,
            &self.latent_to_state,
            &self.project,
            &self.decoder_input,
            &self.decoder_hidden,
            &self.latent_gates,
            &self.output_hidden,
            &self.output,
        ]);
        slots
    }

    /// The layout of a network of `config`'s sizes.
    pub(crate) fn new(config: &RvaeConfig) -> Self {
        let mut next = 0usize;
        let mut take = |n: usize| {
            let range = next..next + n;
            next += n;
            range
        };
        let mut linear = |inputs: usize, outputs: usize, bias: bool| LinearSlot {
            weight: take(inputs * outputs),
            bias: bias.then(|| take(outputs)),
            inputs,
            outputs,
        };
        let mut mlp_linears = Vec::with_capacity(config.mlp.len());
        let mut width = FRAME_DIM;
        for &outputs in &config.mlp {
            mlp_linears.push(linear(width, outputs, true));
            width = outputs;
        }
        let (he, hd) = (config.encoder_hidden, config.decoder_hidden);
        let encoder_input = linear(width, 3 * he, true);
        let encoder_hidden = linear(he, 3 * he, true);
        let mean = linear(he, config.latent, true);
        let log_variance = linear(he, config.latent, true);
        let latent_to_state = linear(config.latent, hd, true);
        let project = linear(FRAME_DIM, config.projection, true);
        let decoder_input = linear(config.projection, 3 * hd, true);
        let decoder_hidden = linear(hd, 3 * hd, true);
        let latent_gates = linear(config.latent, 3 * hd, false);
        let output_hidden = linear(hd, config.output_hidden, true);
        let output = linear(config.output_hidden, FRAME_DIM, true);
        let mlp = mlp_linears
            .into_iter()
            .map(|slot| {
                let norm = NormSlot {
                    gamma: take(slot.outputs),
                    beta: take(slot.outputs),
                };
                (slot, norm)
            })
            .collect();
        Self {
            mlp,
            encoder_input,
            encoder_hidden,
            mean,
            log_variance,
            latent_to_state,
            project,
            decoder_input,
            decoder_hidden,
            latent_gates,
            output_hidden,
            output,
            size: next,
        }
    }
}

/// Batch-norm constants (burn's `BatchNormConfig` defaults, which `RvaeConfig::init` uses).
const NORM_EPSILON: f32 = 1e-5;
const NORM_MOMENTUM: f32 = 0.1;

/// What changes from epoch to epoch: the teacher-forcing probability and β_e.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Schedule {
    /// Probability of feeding the decoder the true frame.
    pub(crate) teacher: f64,
    /// Weight of L_KL.
    pub(crate) beta: f64,
}

/// One batch's inputs to [`Backprop::gradients`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Batch<'a> {
    /// The windows, `[windows, T, 59]`, window-major.
    pub(crate) frames: &'a [f32],
    /// How many windows.
    pub(crate) windows: usize,
    /// This epoch's teacher forcing and β.
    pub(crate) schedule: Schedule,
    /// The loss's weights.
    pub(crate) loss: &'a RvaeLoss,
    /// ε, `[windows, latent]`.
    pub(crate) noise: &'a [f32],
}

/// The unweighted loss terms of one batch and their weighted total.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct BatchLoss {
    pub(crate) total: f64,
    pub(crate) pose: f64,
    pub(crate) emotion: f64,
    pub(crate) label: f64,
    pub(crate) kl: f64,
}

/// What the forward pass keeps for the backward one, and the backward pass's scratch; resized
/// to each batch and kept across batches.
#[derive(Debug, Default)]
struct Tape {
    /// Input of each MLP layer and, last, of the encoder GRU `[R, width]`.
    mlp_inputs: Vec<Vec<f32>>,
    /// The dropout draws of one layer: the top 24 bits of each `u32`, in row-major order.
    dropout_draws: Vec<u32>,
    /// x̂ of each batch norm `[R, width]` and its 1/σ `[width]`.
    norm_hat: Vec<Vec<f32>>,
    norm_inv_std: Vec<Vec<f32>>,
    encoder: GruTape,
    mean: Vec<f32>,
    log_variance: Vec<f32>,
    noise: Vec<f32>,
    latent: Vec<f32>,
    latent_gates: Vec<f32>,
    /// The decoder's input frames `[R, 59]`, projection after ReLU `[R, P]`, input gates.
    decoder_frames: Vec<f32>,
    projection: Vec<f32>,
    decoder_gates: Vec<f32>,
    decoder: GruTape,
    /// Output MLP hidden layer after ReLU `[R, O]` and raw outputs `[R, 59]`.
    output_hidden: Vec<f32>,
    raw: Vec<f32>,
    /// Scratch.
    step_gates: Vec<f32>,
    hidden_gates: Vec<f32>,
    d_raw: Vec<f32>,
    d_output_hidden: Vec<f32>,
    d_states: Vec<f32>,
    d_input_gates: Vec<f32>,
    d_hidden_gates: Vec<f32>,
    carry: Vec<f32>,
    d_projection: Vec<f32>,
    d_latent_gates: Vec<f32>,
    d_first_state: Vec<f32>,
    d_latent: Vec<f32>,
    d_mean: Vec<f32>,
    d_log_variance: Vec<f32>,
    d_mlp: Vec<f32>,
    d_mlp_next: Vec<f32>,
}

/// `out = x · W + b` for `rows` rows.
fn linear(
    build: impl Build,
    params: &[f32],
    slot: &LinearSlot,
    x: &[f32],
    rows: usize,
    out: &mut [f32],
) {
    let out = &mut out[..rows * slot.outputs];
    gemm(
        Mat::new(x, rows, slot.inputs),
        Mat::new(&params[slot.weight.clone()], slot.inputs, slot.outputs),
        out,
        0.0,
    );
    if let Some(bias) = &slot.bias {
        add_bias_in(build, out, &params[bias.clone()]);
    }
}

/// The weight and bias gradients of a layer that read `x` and got `dy` back.
fn linear_weight_gradients(
    build: impl Build,
    grads: &mut [f32],
    slot: &LinearSlot,
    x: &[f32],
    dy: &[f32],
    rows: usize,
) {
    gemm(
        Mat::new(x, rows, slot.inputs).t(),
        Mat::new(dy, rows, slot.outputs),
        &mut grads[slot.weight.clone()],
        1.0,
    );
    if let Some(bias) = &slot.bias {
        add_column_sums_in(
            build,
            &dy[..rows * slot.outputs],
            slot.outputs,
            &mut grads[bias.clone()],
        );
    }
}

/// `dx = dy · Wᵀ + beta · dx`, with Wᵀ from `transposed` (row-major `[outputs, inputs]`, so
/// that the product's right operand is row-major: [`gemm`]'s fast case).
fn linear_input_gradient(
    transposed: &[f32],
    slot: &LinearSlot,
    dy: &[f32],
    rows: usize,
    dx: &mut [f32],
    beta: f32,
) {
    gemm(
        Mat::new(dy, rows, slot.outputs),
        Mat::new(&transposed[slot.weight.clone()], slot.outputs, slot.inputs),
        &mut dx[..rows * slot.inputs],
        beta,
    );
}

/// Each weight of `params` transposed into the same range of `transposed`.
fn transpose_weights(layout: &Layout, params: &[f32], transposed: &mut [f32]) {
    let transpose = |slots: &[&LinearSlot], out: &mut [f32], offset: usize| {
        for slot in slots {
            let weight = &params[slot.weight.clone()];
            let out = &mut out[slot.weight.start - offset..slot.weight.end - offset];
            for (i, row) in weight.chunks_exact(slot.outputs).enumerate() {
                for (j, &v) in row.iter().enumerate() {
                    out[j * slot.inputs + i] = v;
                }
            }
        }
    };
    let slots = layout.linears();
    // Two groups of layers split where the buffer is, about half the values on either side
    // (on the helper thread when there is one; a copy is the same either way).
    let half = layout.size / 2;
    // The slots come in buffer order, so the layers before `first_late` end below `boundary`.
    let first_late = slots
        .iter()
        .position(|slot| slot.weight.start >= half)
        .unwrap_or(slots.len());
    let boundary = slots
        .get(first_late)
        .map_or(transposed.len(), |s| s.weight.start);
    let (early, late) = slots.split_at(first_late);
    let (out_early, out_late) = transposed.split_at_mut(boundary);
    crate::dense::both(
        || transpose(early, out_early, 0),
        || transpose(late, out_late, boundary),
    );
}

/// A raw output frame in frame space: pose as is, emotion softmax, label sigmoid.
pub(crate) fn activate_frame(raw: &[f32], out: &mut [f32]) {
    out[..POSE_DIM].copy_from_slice(&raw[..POSE_DIM]);
    softmax(&raw[POSE_DIM..FEATURE_DIM], &mut out[POSE_DIM..FEATURE_DIM]);
    out[FEATURE_DIM] = sigmoid(raw[FEATURE_DIM]);
}

fn softmax(logits: &[f32], out: &mut [f32]) {
    let top = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut sum = 0.0;
    for (o, &l) in out.iter_mut().zip(logits) {
        *o = (l - top).exp();
        sum += *o;
    }
    for o in out.iter_mut() {
        *o /= sum;
    }
}

/// The network's parameters, Adam's moments and the batch norms' running statistics, and the
/// training step over them.
#[derive(Debug)]
pub(crate) struct Backprop {
    config: RvaeConfig,
    layout: Layout,
    /// Parameters in [`Layout`] order.
    pub(crate) params: Vec<f32>,
    /// Each weight of `params` transposed, for the input gradients; refreshed after each step.
    transposed: Vec<f32>,
    grads: Vec<f32>,
    adam: Adam,
    /// Running mean and (biased) variance of each batch norm.
    pub(crate) running_mean: Vec<Vec<f32>>,
    pub(crate) running_var: Vec<Vec<f32>>,
    tape: Tape,
}

impl Backprop {
    /// A trainer starting from `params` (in `layout` order) and the given running statistics.
    pub(crate) fn new(
        config: &RvaeConfig,
        params: Vec<f32>,
        running_mean: Vec<Vec<f32>>,
        running_var: Vec<Vec<f32>>,
    ) -> Self {
        let layout = Layout::new(config);
        let size = layout.size;
        let mut transposed = vec![0.0; size];
        transpose_weights(&layout, &params, &mut transposed);
        Self {
            config: config.clone(),
            layout,
            params,
            transposed,
            grads: vec![0.0; size],
            adam: Adam::new(size),
            running_mean,
            running_var,
            tape: Tape::default(),
        }
    }

    /// The gradient of the last [`Self::gradients`] call, in layout order.
    #[cfg(test)]
    pub(crate) fn gradient(&self) -> &[f32] {
        &self.grads
    }

    /// Forward and backward over one batch: fills the gradient of the weighted total and
    /// returns the loss. `draws` gives the dropout masks and the teacher-forcing choices.
    pub(crate) fn gradients(&mut self, input: &Batch<'_>, draws: &mut ChaCha8Rng) -> BatchLoss {
        let level = crate::dense::simd().unwrap_or_else(|_| Simd::widest());
        self.gradients_built_for(level, input, draws)
    }

    /// [`Self::gradients`] through the build of its body for `level`, or for the widest level
    /// below it that this CPU has (`dense::Build`: the same bits in each, the batch norms,
    /// dropout, the masks and the loss more values an instruction in the wider ones).
    pub(crate) fn gradients_built_for(
        &mut self,
        level: Simd,
        input: &Batch<'_>,
        draws: &mut ChaCha8Rng,
    ) -> BatchLoss {
        crate::dense::return_from_vector_build!(level, |build| self
            .gradients_body(input, draws, build));
        self.gradients_body(input, draws, PlainBuild)
    }

    /// The body of [`Self::gradients`], inlined into each of its builds.
    #[allow(clippy::too_many_lines)]
    #[inline(always)]
    fn gradients_body(
        &mut self,
        input: &Batch<'_>,
        draws: &mut ChaCha8Rng,
        build: impl Build,
    ) -> BatchLoss {
        let Batch {
            frames,
            windows: batch,
            schedule: Schedule { teacher, beta },
            loss,
            noise,
        } = *input;
        let config = &self.config;
        let layout = &self.layout;
        let params = &self.params;
        let transposed = &self.transposed;
        let tape = &mut self.tape;
        let length = config.window;
        let steps = length - 1;
        let rows = steps * batch;
        let (he, hd, latent) = (config.encoder_hidden, config.decoder_hidden, config.latent);
        let frame = |b: usize, k: usize| &frames[(b * length + k) * FRAME_DIM..][..FRAME_DIM];

        // ---- Encoder MLP over frames 0..T−1.
        tape.mlp_inputs.resize_with(config.mlp.len() + 1, Vec::new);
        tape.norm_hat.resize_with(config.mlp.len(), Vec::new);
        tape.norm_inv_std.resize_with(config.mlp.len(), Vec::new);
        let first = &mut tape.mlp_inputs[0];
        first.resize(rows * FRAME_DIM, 0.0);
        for k in 0..steps {
            for b in 0..batch {
                first[(k * batch + b) * FRAME_DIM..][..FRAME_DIM].copy_from_slice(frame(b, k));
            }
        }
        let keep = 1.0 - config.dropout as f32;
        let scale = 1.0 / keep;
        for (l, (slot, norm)) in layout.mlp.iter().enumerate() {
            let width = slot.outputs;
            let (before, after) = tape.mlp_inputs.split_at_mut(l + 1);
            let x = &before[l];
            let out = &mut after[0];
            out.resize(rows * width, 0.0);
            linear(build, params, slot, x, rows, out);
            // Batch statistics over all rows (biased variance, as burn's batch norm), each
            // column on its own, so the columns split over the helper.
            let mut mean = vec![0.0f32; width];
            let mut variance = vec![0.0f32; width];
            {
                let first = split_columns(width);
                let out = &*out;
                let (mean_left, mean_right) = mean.split_at_mut(first);
                let (variance_left, variance_right) = variance.split_at_mut(first);
                both_in(
                    build,
                    #[inline(always)]
                    || column_statistics(out, width, 0..first, mean_left, variance_left),
                    #[inline(always)]
                    || column_statistics(out, width, first..width, mean_right, variance_right),
                );
            }
            let inv_std: Vec<f32> = variance
                .iter()
                .map(|v| 1.0 / (v + NORM_EPSILON).sqrt())
                .collect();
            for ((running, &m), (running_var, &v)) in self.running_mean[l]
                .iter_mut()
                .zip(&mean)
                .zip(self.running_var[l].iter_mut().zip(&variance))
            {
                *running = *running * (1.0 - NORM_MOMENTUM) + m * NORM_MOMENTUM;
                *running_var = *running_var * (1.0 - NORM_MOMENTUM) + v * NORM_MOMENTUM;
            }
            let hat = &mut tape.norm_hat[l];
            hat.resize(rows * width, 0.0);
            let normalization = Normalization {
                mean: &mean,
                inv_std: &inv_std,
                gamma: &params[norm.gamma.clone()],
                shift: &params[norm.beta.clone()],
            };
            // Rows split over the helper: the top rows draw their dropout from this stream as it
            // is, the bottom ones from a copy set to where the top rows' draws end, and this
            // stream then moves past both, so every value gets the draw one pass would give it.
            let top = rows / 2 * width;
            let (out_top, out_bottom) = out.split_at_mut(top);
            let (hat_top, hat_bottom) = hat.split_at_mut(top);
            if config.dropout > 0.0 {
                // `random::<f32>()` is (u >> 8) · 2⁻²⁴ of the next u32 u, exactly, so it is below
                // `keep` if and only if u >> 8 is below ⌈keep · 2²⁴⌉: the same test on the same
                // draws, taken in one pass and applied in another that vectorises.
                let dropout = Dropout {
                    threshold: (f64::from(keep) * f64::from(1u32 << 24)).ceil() as u32,
                    scale,
                };
                let bits = &mut tape.dropout_draws;
                bits.resize(rows * width, 0);
                let (bits_top, bits_bottom) = bits.split_at_mut(top);
                let start = draws.get_word_pos();
                let mut bottom_draws = draws.clone();
                bottom_draws.set_word_pos(start + top as u128);
                both_in(
                    build,
                    #[inline(always)]
                    || {
                        normalization.apply(out_top, hat_top);
                        dropout.apply(out_top, bits_top, draws);
                    },
                    #[inline(always)]
                    || {
                        normalization.apply(out_bottom, hat_bottom);
                        dropout.apply(out_bottom, bits_bottom, &mut bottom_draws);
                    },
                );
                draws.set_word_pos(start + (rows * width) as u128);
            } else {
                both_in(
                    build,
                    #[inline(always)]
                    || normalization.apply(out_top, hat_top),
                    #[inline(always)]
                    || normalization.apply(out_bottom, hat_bottom),
                );
            }
            tape.norm_inv_std[l] = inv_std;
        }

        // ---- Encoder GRU from a zero state; the heads read its last state.
        let encoder_in = &tape.mlp_inputs[config.mlp.len()];
        let gates = &mut tape.step_gates;
        gates.resize(rows * 3 * he.max(hd), 0.0);
        linear(
            build,
            params,
            &layout.encoder_input,
            encoder_in,
            rows,
            gates,
        );
        // Sized for the decoder's steps too, which reuse it.
        tape.hidden_gates.resize(batch * 3 * he.max(hd), 0.0);
        let hidden = &layout.encoder_hidden;
        tape.encoder.run_from_zero(
            &gates[..rows * 3 * he],
            (
                &params[hidden.weight.clone()],
                hidden.bias.as_ref().map(|b| &params[b.clone()]),
            ),
            (steps, batch, he),
            &mut tape.hidden_gates,
        );
        let last_state = &tape.encoder.states[steps * batch * he..];
        for v in [
            &mut tape.mean,
            &mut tape.log_variance,
            &mut tape.latent,
            &mut tape.noise,
        ] {
            v.resize(batch * latent, 0.0);
        }
        linear(
            build,
            params,
            &layout.mean,
            last_state,
            batch,
            &mut tape.mean,
        );
        linear(
            build,
            params,
            &layout.log_variance,
            last_state,
            batch,
            &mut tape.log_variance,
        );
        tape.noise.copy_from_slice(&noise[..batch * latent]);
        for i in 0..batch * latent {
            tape.latent[i] = tape.mean[i] + (0.5 * tape.log_variance[i]).exp() * tape.noise[i];
        }

        // ---- Decoder: state tanh(W z + b), input gates W_in·ReLU(W_p x + b_p) + W_z z.
        tape.latent_gates.resize(batch * 3 * hd, 0.0);
        gemm(
            Mat::new(&tape.latent, batch, latent),
            Mat::new(&params[layout.latent_gates.weight.clone()], latent, 3 * hd),
            &mut tape.latent_gates,
            0.0,
        );
        tape.decoder.resize(steps, batch, hd);
        {
            let first_state = &mut tape.decoder.states[..batch * hd];
            linear(
                build,
                params,
                &layout.latent_to_state,
                &tape.latent,
                batch,
                first_state,
            );
            for v in first_state.iter_mut() {
                *v = tanh(*v);
            }
        }
        let projection = config.projection;
        let output_width = config.output_hidden;
        tape.decoder_frames.resize(rows * FRAME_DIM, 0.0);
        tape.projection.resize(rows * projection, 0.0);
        tape.decoder_gates.resize(rows * 3 * hd, 0.0);
        tape.output_hidden.resize(rows * output_width, 0.0);
        tape.raw.resize(rows * FRAME_DIM, 0.0);
        // Under full teacher forcing every input is known up front: one product per layer.
        let all_truth = teacher >= 1.0;
        if all_truth {
            for k in 0..steps {
                for b in 0..batch {
                    tape.decoder_frames[(k * batch + b) * FRAME_DIM..][..FRAME_DIM]
                        .copy_from_slice(frame(b, k));
                }
            }
            decoder_inputs(build, params, layout, tape, 0..rows);
        }
        let mut fed_back = [0.0f32; FRAME_DIM];
        for k in 0..steps {
            let block = k * batch..(k + 1) * batch;
            if !all_truth {
                for b in 0..batch {
                    let truth = k == 0 || (teacher > 0.0 && draws.random::<f64>() < teacher);
                    let row = (k * batch + b) * FRAME_DIM;
                    if truth {
                        tape.decoder_frames[row..row + FRAME_DIM].copy_from_slice(frame(b, k));
                    } else {
                        let previous = ((k - 1) * batch + b) * FRAME_DIM;
                        activate_frame(&tape.raw[previous..previous + FRAME_DIM], &mut fed_back);
                        tape.decoder_frames[row..row + FRAME_DIM].copy_from_slice(&fed_back);
                    }
                }
                decoder_inputs(build, params, layout, tape, block.clone());
            }
            let step_gates = &mut tape.step_gates[..batch * 3 * hd];
            step_gates
                .copy_from_slice(&tape.decoder_gates[block.start * 3 * hd..block.end * 3 * hd]);
            for (g, l) in step_gates.iter_mut().zip(&tape.latent_gates) {
                *g += l;
            }
            let dec = &mut tape.decoder;
            let (done, ahead) = dec.states.split_at_mut((k + 1) * batch * hd);
            let state = &done[k * batch * hd..];
            linear(
                build,
                params,
                &layout.decoder_hidden,
                state,
                batch,
                &mut tape.hidden_gates,
            );
            let cells = block.start * hd..block.end * hd;
            gru_step_split(
                step_gates,
                &tape.hidden_gates[..batch * 3 * hd],
                state,
                hd,
                &mut dec.reset[cells.clone()],
                &mut dec.update[cells.clone()],
                &mut dec.candidate[cells.clone()],
                &mut dec.hidden_candidate[cells],
                &mut ahead[..batch * hd],
            );
            if !all_truth {
                decoder_outputs(build, params, layout, tape, block, batch);
            }
        }
        if all_truth {
            decoder_outputs(build, params, layout, tape, 0..rows, batch);
        }

        // ---- Loss and its gradient with respect to the raw outputs.
        tape.d_raw.resize(rows * FRAME_DIM, 0.0);
        let mut terms = output_loss(&tape.raw, frames, batch, length, loss, &mut tape.d_raw);
        let kl = kl_loss_and_gradient(
            &tape.mean,
            &tape.log_variance,
            batch,
            latent,
            loss.free_bits as f32,
            beta as f32,
            &mut tape.d_mean,
            &mut tape.d_log_variance,
        );
        terms.kl = kl;
        terms.total = loss.pose_weight * terms.pose
            + loss.emotion_weight * terms.emotion
            + loss.label_weight * terms.label
            + beta * kl;

        // ---- Backward.
        let grads = &mut self.grads;
        grads.fill(0.0);
        // Output MLP over all rows.
        linear_weight_gradients(
            build,
            grads,
            &layout.output,
            &tape.output_hidden,
            &tape.d_raw,
            rows,
        );
        tape.d_output_hidden.resize(rows * output_width, 0.0);
        linear_input_gradient(
            transposed,
            &layout.output,
            &tape.d_raw,
            rows,
            &mut tape.d_output_hidden,
            0.0,
        );
        for (d, &h) in tape.d_output_hidden.iter_mut().zip(&tape.output_hidden) {
            if h <= 0.0 {
                *d = 0.0;
            }
        }
        let decoder_outputs_in = &tape.decoder.states[batch * hd..];
        linear_weight_gradients(
            build,
            grads,
            &layout.output_hidden,
            decoder_outputs_in,
            &tape.d_output_hidden,
            rows,
        );
        tape.d_states.resize(rows * hd.max(he), 0.0);
        linear_input_gradient(
            transposed,
            &layout.output_hidden,
            &tape.d_output_hidden,
            rows,
            &mut tape.d_states,
            0.0,
        );
        // Decoder GRU, back through time.
        tape.d_input_gates.resize(rows * 3 * hd.max(he), 0.0);
        tape.d_hidden_gates.resize(rows * 3 * hd.max(he), 0.0);
        tape.carry.resize(batch * hd.max(he), 0.0);
        tape.carry[..batch * hd].fill(0.0);
        let mut d_next = vec![0.0f32; batch * hd.max(he)];
        back_through_time(
            &tape.decoder,
            &transposed[layout.decoder_hidden.weight.clone()],
            (steps, batch, hd),
            Some(&tape.d_states),
            &mut tape.d_input_gates,
            &mut tape.d_hidden_gates,
            &mut tape.carry,
            &mut d_next,
        );
        linear_weight_gradients(
            build,
            grads,
            &layout.decoder_hidden,
            &tape.decoder.states[..rows * hd],
            &tape.d_hidden_gates[..rows * 3 * hd],
            rows,
        );
        // The input gates: the projection's part per row, z's part summed over the steps.
        let d_gates = &tape.d_input_gates[..rows * 3 * hd];
        linear_weight_gradients(
            build,
            grads,
            &layout.decoder_input,
            &tape.projection,
            d_gates,
            rows,
        );
        tape.d_projection.resize(rows * projection, 0.0);
        linear_input_gradient(
            transposed,
            &layout.decoder_input,
            d_gates,
            rows,
            &mut tape.d_projection,
            0.0,
        );
        for (d, &p) in tape.d_projection.iter_mut().zip(&tape.projection) {
            if p <= 0.0 {
                *d = 0.0;
            }
        }
        linear_weight_gradients(
            build,
            grads,
            &layout.project,
            &tape.decoder_frames,
            &tape.d_projection,
            rows,
        );
        tape.d_latent_gates.resize(batch * 3 * hd, 0.0);
        tape.d_latent_gates.fill(0.0);
        for block in d_gates.chunks_exact(batch * 3 * hd) {
            for (s, v) in tape.d_latent_gates.iter_mut().zip(block) {
                *s += v;
            }
        }
        tape.d_latent.resize(batch * latent, 0.0);
        linear_weight_gradients(
            build,
            grads,
            &layout.latent_gates,
            &tape.latent,
            &tape.d_latent_gates,
            batch,
        );
        linear_input_gradient(
            transposed,
            &layout.latent_gates,
            &tape.d_latent_gates,
            batch,
            &mut tape.d_latent,
            0.0,
        );
        // The first state tanh(W z + b).
        tape.d_first_state.resize(batch * hd, 0.0);
        for ((d, &c), &h) in tape
            .d_first_state
            .iter_mut()
            .zip(&tape.carry[..batch * hd])
            .zip(&tape.decoder.states[..batch * hd])
        {
            *d = c * (1.0 - h * h);
        }
        linear_weight_gradients(
            build,
            grads,
            &layout.latent_to_state,
            &tape.latent,
            &tape.d_first_state,
            batch,
        );
        linear_input_gradient(
            transposed,
            &layout.latent_to_state,
            &tape.d_first_state,
            batch,
            &mut tape.d_latent,
            1.0,
        );
        // z = μ + exp(½ log σ²) ⊙ ε, on top of the KL term's gradients.
        for i in 0..batch * latent {
            let dz = tape.d_latent[i];
            tape.d_mean[i] += dz;
            tape.d_log_variance[i] += dz * 0.5 * (0.5 * tape.log_variance[i]).exp() * tape.noise[i];
        }
        let last_state = &tape.encoder.states[steps * batch * he..];
        linear_weight_gradients(build, grads, &layout.mean, last_state, &tape.d_mean, batch);
        linear_weight_gradients(
            build,
            grads,
            &layout.log_variance,
            last_state,
            &tape.d_log_variance,
            batch,
        );
        let carry = &mut tape.carry[..batch * he];
        linear_input_gradient(transposed, &layout.mean, &tape.d_mean, batch, carry, 0.0);
        linear_input_gradient(
            transposed,
            &layout.log_variance,
            &tape.d_log_variance,
            batch,
            carry,
            1.0,
        );
        // Encoder GRU, back through time.
        back_through_time(
            &tape.encoder,
            &transposed[layout.encoder_hidden.weight.clone()],
            (steps, batch, he),
            None,
            &mut tape.d_input_gates,
            &mut tape.d_hidden_gates,
            &mut tape.carry,
            &mut d_next,
        );
        linear_weight_gradients(
            build,
            grads,
            &layout.encoder_hidden,
            &tape.encoder.states[..rows * he],
            &tape.d_hidden_gates[..rows * 3 * he],
            rows,
        );
        let encoder_in = &tape.mlp_inputs[config.mlp.len()];
        let d_gates = &tape.d_input_gates[..rows * 3 * he];
        linear_weight_gradients(
            build,
            grads,
            &layout.encoder_input,
            encoder_in,
            d_gates,
            rows,
        );
        let last_width = layout.encoder_input.inputs;
        tape.d_mlp.resize(rows * last_width, 0.0);
        linear_input_gradient(
            transposed,
            &layout.encoder_input,
            d_gates,
            rows,
            &mut tape.d_mlp,
            0.0,
        );
        // The MLP: dropout and ReLU (a kept positive output passes `scale`), batch norm, linear.
        let scale = if config.dropout > 0.0 { scale } else { 1.0 };
        for (l, (slot, norm)) in layout.mlp.iter().enumerate().rev() {
            let width = slot.outputs;
            let output = &tape.mlp_inputs[l + 1];
            let hat = &tape.norm_hat[l];
            let inv_std = &tape.norm_inv_std[l];
            let d = &mut tape.d_mlp[..rows * width];
            let mut d_gamma = vec![0.0f32; width];
            let mut d_beta = vec![0.0f32; width];
            {
                // Each column on its own, so the columns split over the helper: the rows'
                // halves of `d` on either side of `first`.
                let gamma = &params[norm.gamma.clone()];
                let first = split_columns(width);
                let backward = NormBackward {
                    output,
                    hat,
                    width,
                    scale,
                    inverse_rows: 1.0 / rows as f32,
                };
                let (mut left, mut right): (Vec<&mut [f32]>, Vec<&mut [f32]>) = d
                    .chunks_exact_mut(width)
                    .map(|row| row.split_at_mut(first))
                    .unzip();
                let (gamma_left, gamma_right) = gamma.split_at(first);
                let (inv_std_left, inv_std_right) = inv_std.split_at(first);
                let (d_gamma_left, d_gamma_right) = d_gamma.split_at_mut(first);
                let (d_beta_left, d_beta_right) = d_beta.split_at_mut(first);
                both_in(
                    build,
                    #[inline(always)]
                    || {
                        backward.columns(
                            &mut left,
                            0..first,
                            (gamma_left, inv_std_left),
                            d_gamma_left,
                            d_beta_left,
                        );
                    },
                    #[inline(always)]
                    || {
                        backward.columns(
                            &mut right,
                            first..width,
                            (gamma_right, inv_std_right),
                            d_gamma_right,
                            d_beta_right,
                        );
                    },
                );
            }
            for (g, v) in grads[norm.gamma.clone()].iter_mut().zip(&d_gamma) {
                *g += v;
            }
            for (g, v) in grads[norm.beta.clone()].iter_mut().zip(&d_beta) {
                *g += v;
            }
            linear_weight_gradients(build, grads, slot, &tape.mlp_inputs[l], d, rows);
            if l > 0 {
                tape.d_mlp_next.resize(rows * slot.inputs, 0.0);
                linear_input_gradient(transposed, slot, d, rows, &mut tape.d_mlp_next, 0.0);
                std::mem::swap(&mut tape.d_mlp, &mut tape.d_mlp_next);
            }
        }
        terms
    }

    /// One Adam step with L2 weight decay over the last gradient, as burn's `Adam` with
    /// `WeightDecay` does it: g + λ·p into the moments, bias-corrected.
    pub(crate) fn adam(&mut self, learning_rate: f64, weight_decay: f64) {
        self.adam
            .step(&mut self.params, &self.grads, learning_rate, weight_decay);
        transpose_weights(&self.layout, &self.params, &mut self.transposed);
    }
}

/// The batch statistics of columns `columns` of `out` (`[rows, width]`): the mean and the biased
/// variance, each summed in f64 over the rows in order.
#[inline(always)]
fn column_statistics(
    out: &[f32],
    width: usize,
    columns: Range<usize>,
    mean: &mut [f32],
    variance: &mut [f32],
) {
    let rows = out.len() / width;
    let mut sums = vec![0.0f64; columns.len()];
    for row in out.chunks_exact(width) {
        for (s, &v) in sums.iter_mut().zip(&row[columns.clone()]) {
            *s += f64::from(v);
        }
    }
    for (m, s) in mean.iter_mut().zip(&sums) {
        *m = (s / rows as f64) as f32;
    }
    let mut squares = vec![0.0f64; columns.len()];
    for row in out.chunks_exact(width) {
        for ((s, &v), &m) in squares.iter_mut().zip(&row[columns.clone()]).zip(&*mean) {
            *s += f64::from(v - m) * f64::from(v - m);
        }
    }
    for (v, s) in variance.iter_mut().zip(&squares) {
        *v = (s / rows as f64) as f32;
    }
}

/// A batch norm's constants, one per column, in the forward pass.
#[derive(Clone, Copy)]
struct Normalization<'a> {
    mean: &'a [f32],
    inv_std: &'a [f32],
    gamma: &'a [f32],
    shift: &'a [f32],
}

impl Normalization<'_> {
    /// x̂ = (x − μ)·σ⁻¹ into `hat`, and ReLU(γ·x̂ + β) in place, over whole rows of `out`.
    #[inline(always)]
    fn apply(&self, out: &mut [f32], hat: &mut [f32]) {
        let width = self.mean.len();
        for (row, hat_row) in out.chunks_exact_mut(width).zip(hat.chunks_exact_mut(width)) {
            for (((v, h), (&m, &s)), (&g, &b)) in row
                .iter_mut()
                .zip(hat_row.iter_mut())
                .zip(self.mean.iter().zip(self.inv_std))
                .zip(self.gamma.iter().zip(self.shift))
            {
                *h = (*v - m) * s;
                *v = (g * *h + b).max(0.0);
            }
        }
    }
}

/// Inverted dropout: a value is kept, times `scale`, where the top 24 bits of its draw are
/// below `threshold`.
#[derive(Clone, Copy)]
struct Dropout {
    threshold: u32,
    scale: f32,
}

impl Dropout {
    /// Draws one `u32` per value of `out` into `bits`, in order, then drops out.
    #[inline(always)]
    fn apply(self, out: &mut [f32], bits: &mut [u32], draws: &mut ChaCha8Rng) {
        // `fill` takes the next u32s of the stream in order, as `next_u32` one by one would,
        // without updating the stream's index after every value.
        draws.fill(&mut *bits);
        for u in bits.iter_mut() {
            *u >>= 8;
        }
        for (v, &u) in out.iter_mut().zip(bits.iter()) {
            *v = if u < self.threshold {
                *v * self.scale
            } else {
                0.0
            };
        }
    }
}

/// What the backward pass through one MLP layer's dropout, rectifier and batch norm reads.
#[derive(Clone, Copy)]
struct NormBackward<'a> {
    /// The layer's output after dropout `[rows, width]`.
    output: &'a [f32],
    /// x̂ `[rows, width]`.
    hat: &'a [f32],
    width: usize,
    /// What a kept value was multiplied by (1 without dropout).
    scale: f32,
    inverse_rows: f32,
}

impl NormBackward<'_> {
    /// Over columns `columns` (`d`'s rows hold just those): the output's gradient becomes the
    /// normalised input's, γ·σ⁻¹·(d − mean(d) − x̂·mean(d·x̂)), and γ's and β's gradients go
    /// into `d_gamma` and `d_beta`. `(gamma, inv_std)` are those columns' γ and σ⁻¹.
    #[inline(always)]
    fn columns(
        &self,
        d: &mut [&mut [f32]],
        columns: Range<usize>,
        (gamma, inv_std): (&[f32], &[f32]),
        d_gamma: &mut [f32],
        d_beta: &mut [f32],
    ) {
        let width = self.width;
        for (r, row) in d.iter_mut().enumerate() {
            let output = &self.output[r * width..][columns.clone()];
            let hat = &self.hat[r * width..][columns.clone()];
            // A kept positive output passes `scale`; dropped or rectified ones pass nothing.
            for ((((v, &o), &h), dg), db) in row
                .iter_mut()
                .zip(output)
                .zip(hat)
                .zip(d_gamma.iter_mut())
                .zip(d_beta.iter_mut())
            {
                *v = if o > 0.0 { *v * self.scale } else { 0.0 };
                *dg += *v * h;
                *db += *v;
            }
        }
        // The per-column factors that come first in that order taken out of the loop: the
        // same operations in the same order.
        let factor: Vec<f32> = gamma.iter().zip(inv_std).map(|(g, s)| g * s).collect();
        let mean_d: Vec<f32> = d_beta.iter().map(|b| b * self.inverse_rows).collect();
        for (r, row) in d.iter_mut().enumerate() {
            let hat = &self.hat[r * width..][columns.clone()];
            for ((((v, &h), &f), &md), &dg) in row
                .iter_mut()
                .zip(hat)
                .zip(&factor)
                .zip(&mean_d)
                .zip(&*d_gamma)
            {
                *v = f * (*v - md - h * dg * self.inverse_rows);
            }
        }
    }
}

/// The decoder's projection and input gates of rows `rows` of `tape.decoder_frames`.
fn decoder_inputs(
    build: impl Build,
    params: &[f32],
    layout: &Layout,
    tape: &mut Tape,
    rows: Range<usize>,
) {
    let count = rows.len();
    let projection = &mut tape.projection[rows.start * layout.project.outputs..];
    linear(
        build,
        params,
        &layout.project,
        &tape.decoder_frames[rows.start * FRAME_DIM..],
        count,
        projection,
    );
    for v in &mut projection[..count * layout.project.outputs] {
        *v = v.max(0.0);
    }
    let gates_width = layout.decoder_input.outputs;
    linear(
        build,
        params,
        &layout.decoder_input,
        &tape.projection[rows.start * layout.project.outputs..],
        count,
        &mut tape.decoder_gates[rows.start * gates_width..],
    );
}

/// The output MLP of rows `rows` (state rows are one block of `batch` ahead: output k reads
/// h_{k+1}).
fn decoder_outputs(
    build: impl Build,
    params: &[f32],
    layout: &Layout,
    tape: &mut Tape,
    rows: Range<usize>,
    batch: usize,
) {
    let count = rows.len();
    let hd = layout.decoder_hidden.inputs;
    let width = layout.output_hidden.outputs;
    let batch_offset = batch;
    let hidden = &mut tape.output_hidden[rows.start * width..];
    linear(
        build,
        params,
        &layout.output_hidden,
        &tape.decoder.states[(rows.start + batch_offset) * hd..],
        count,
        hidden,
    );
    for v in &mut hidden[..count * width] {
        *v = v.max(0.0);
    }
    linear(
        build,
        params,
        &layout.output,
        &tape.output_hidden[rows.start * width..],
        count,
        &mut tape.raw[rows.start * FRAME_DIM..],
    );
}

/// L_pose, L_emo and L_label of raw outputs `[S · B, 59]` (step-major) against frames 1..T of
/// `frames` (window-major); writes the weighted gradient into `d_raw`.
fn output_loss(
    raw: &[f32],
    frames: &[f32],
    batch: usize,
    length: usize,
    loss: &RvaeLoss,
    d_raw: &mut [f32],
) -> BatchLoss {
    let steps = length - 1;
    let cells = (steps * batch) as f32;
    let delta = loss.huber_delta as f32;
    let share = loss.coordinate_share as f32;
    let floor = loss.confidence_floor as f32;
    let epsilon = loss.emotion_epsilon as f32;
    let pose_scale = loss.pose_weight as f32 / cells;
    let coordinate_gradient = pose_scale * share;
    let confidence_gradient = pose_scale * (1.0 - share) * 2.0 / KEYPOINTS as f32;
    let emotion_scale = loss.emotion_weight as f32 / cells;
    let label_scale = loss.label_weight as f32 / cells;
    let (mut coordinates, mut confidences, mut emotion, mut label) =
        (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut probabilities = [0.0f32; EMOTION_DIM];
    for k in 0..steps {
        for b in 0..batch {
            let row = (k * batch + b) * FRAME_DIM;
            let predicted = &raw[row..row + FRAME_DIM];
            let target = &frames[(b * length + k + 1) * FRAME_DIM..][..FRAME_DIM];
            let d = &mut d_raw[row..row + FRAME_DIM];
            let mut row_coordinates = 0.0f32;
            let mut row_confidences = 0.0f32;
            for j in 0..KEYPOINTS {
                let (dx, dy) = (
                    predicted[3 * j] - target[3 * j],
                    predicted[3 * j + 1] - target[3 * j + 1],
                );
                let squared = dx * dx + dy * dy;
                // The tiny offset keeps the gradient of the norm finite at a zero residual.
                let norm = (squared + 1e-12).sqrt();
                let weight = target[3 * j + 2] + floor;
                let (huber, slope) = if norm <= delta {
                    (squared / (2.0 * delta), 1.0 / delta)
                } else {
                    (norm - delta / 2.0, 1.0 / norm)
                };
                row_coordinates += weight * huber;
                d[3 * j] = coordinate_gradient * weight * slope * dx;
                d[3 * j + 1] = coordinate_gradient * weight * slope * dy;
                let confidence_error = predicted[3 * j + 2] - target[3 * j + 2];
                row_confidences += confidence_error * confidence_error;
                d[3 * j + 2] = confidence_gradient * confidence_error;
            }
            coordinates += f64::from(row_coordinates);
            confidences += f64::from(row_confidences);
            // KL(e ‖ softmax) and its gradient through the softmax.
            softmax(&predicted[POSE_DIM..FEATURE_DIM], &mut probabilities);
            let target_emotion = &target[POSE_DIM..FEATURE_DIM];
            let mut row_emotion = 0.0f32;
            let mut weighted = 0.0f32;
            let mut d_probabilities = [0.0f32; EMOTION_DIM];
            for c in 0..EMOTION_DIM {
                let (e, p) = (target_emotion[c], probabilities[c]);
                row_emotion += e * ((e + epsilon).ln() - (p + epsilon).ln());
                d_probabilities[c] = -e / (p + epsilon);
                weighted += p * d_probabilities[c];
            }
            emotion += f64::from(row_emotion);
            for c in 0..EMOTION_DIM {
                d[POSE_DIM + c] =
                    emotion_scale * probabilities[c] * (d_probabilities[c] - weighted);
            }
            // Binary cross-entropy with logits.
            let (x, y) = (predicted[FEATURE_DIM], target[FEATURE_DIM]);
            label += f64::from(x.max(0.0) - x * y + (-x.abs()).exp().ln_1p());
            d[FEATURE_DIM] = label_scale * (sigmoid(x) - y);
        }
    }
    let cells = f64::from(cells);
    let pose = f64::from(share) * coordinates / cells
        + f64::from(1.0 - share) * confidences / (cells * KEYPOINTS as f64);
    BatchLoss {
        total: 0.0,
        pose,
        emotion: emotion / cells,
        label: label / cells,
        kl: 0.0,
    }
}

/// L_KL with the free-bits floor, and β times its gradient into `d_mean`, `d_log_variance`.
#[allow(clippy::too_many_arguments)]
fn kl_loss_and_gradient(
    mean: &[f32],
    log_variance: &[f32],
    batch: usize,
    latent: usize,
    free_bits: f32,
    beta: f32,
    d_mean: &mut Vec<f32>,
    d_log_variance: &mut Vec<f32>,
) -> f64 {
    d_mean.resize(batch * latent, 0.0);
    d_log_variance.resize(batch * latent, 0.0);
    let mut per_latent = vec![0.0f32; latent];
    for (m_row, v_row) in mean
        .chunks_exact(latent)
        .zip(log_variance.chunks_exact(latent))
    {
        for j in 0..latent {
            per_latent[j] += 0.5 * (m_row[j] * m_row[j] + v_row[j].exp() - v_row[j] - 1.0);
        }
    }
    let inverse_batch = 1.0 / batch as f32;
    let mut total = 0.0f64;
    for value in &mut per_latent {
        *value *= inverse_batch;
        total += f64::from(value.max(free_bits));
    }
    for ((dm_row, dv_row), (m_row, v_row)) in d_mean
        .chunks_exact_mut(latent)
        .zip(d_log_variance.chunks_exact_mut(latent))
        .zip(
            mean.chunks_exact(latent)
                .zip(log_variance.chunks_exact(latent)),
        )
    {
        for j in 0..latent {
            // The floor passes no gradient below it (burn's clamp_min passes it at ≥).
            let active = if per_latent[j] >= free_bits {
                beta * inverse_batch
            } else {
                0.0
            };
            dm_row[j] = active * m_row[j];
            dv_row[j] = active * 0.5 * (v_row[j].exp() - 1.0);
        }
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `transpose_weights` splits the layers where the buffer is, which needs them in order.
    #[test]
    fn the_linear_layers_come_in_buffer_order() {
        let layout = Layout::new(&RvaeConfig::default());
        let starts: Vec<usize> = layout.linears().iter().map(|s| s.weight.start).collect();
        assert!(
            starts.windows(2).all(|pair| pair[0] < pair[1]),
            "{starts:?}"
        );
    }

    /// Values that are not round, with zeros and negatives among them.
    fn values(count: usize, seed: u32) -> Vec<f32> {
        (0..count)
            .map(|i| {
                let u = (i as u32).wrapping_mul(2_654_435_761).wrapping_add(seed) >> 8;
                if u.is_multiple_of(7) {
                    0.0
                } else {
                    (u as f32 / (1u32 << 24) as f32) * 4.0 - 1.7
                }
            })
            .collect()
    }

    fn same_bits(a: &[f32], b: &[f32]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
    }

    /// The dropout of a layer split in two rows' halves, the bottom half from a copy of the
    /// stream set past the top half's draws, keeps and scales the values one pass over one
    /// stream would, and leaves the stream where that pass would.
    #[test]
    fn dropout_split_over_two_streams_draws_as_one_stream() {
        use rand::{RngCore, SeedableRng};
        let (rows, width) = (37, 24);
        let original = values(rows * width, 5);
        let dropout = Dropout {
            threshold: (0.9f64 * f64::from(1u32 << 24)).ceil() as u32,
            scale: 1.0 / 0.9,
        };
        // A few draws first, so the stream starts inside a block.
        let mut one = ChaCha8Rng::seed_from_u64(11);
        for _ in 0..5 {
            one.next_u32();
        }
        let mut two = one.clone();
        let mut whole = original.clone();
        let mut bits = vec![0u32; whole.len()];
        dropout.apply(&mut whole, &mut bits, &mut one);

        let top = rows / 2 * width;
        let mut split = original.clone();
        let mut split_bits = vec![0u32; split.len()];
        let (out_top, out_bottom) = split.split_at_mut(top);
        let (bits_top, bits_bottom) = split_bits.split_at_mut(top);
        let start = two.get_word_pos();
        let mut bottom = two.clone();
        bottom.set_word_pos(start + top as u128);
        dropout.apply(out_top, bits_top, &mut two);
        dropout.apply(out_bottom, bits_bottom, &mut bottom);
        two.set_word_pos(start + (rows * width) as u128);

        assert!(same_bits(&whole, &split));
        assert!(
            whole
                .iter()
                .zip(&original)
                .any(|(d, o)| *d == 0.0 && *o != 0.0)
        );
        assert_eq!(one.next_u64(), two.next_u64());
    }

    /// Column halves of the batch statistics and of the backward pass through the batch norm,
    /// and the split bias sums, give the bits of one pass over all columns.
    #[test]
    fn column_halves_give_the_bits_of_one_pass() {
        let (rows, width) = (45, 80);
        let out = values(rows * width, 1);
        let (mut mean, mut variance) = (vec![0.0; width], vec![0.0; width]);
        column_statistics(&out, width, 0..width, &mut mean, &mut variance);
        let first = split_columns(width);
        let (mut mean_split, mut variance_split) = (vec![0.0; width], vec![0.0; width]);
        let (mean_left, mean_right) = mean_split.split_at_mut(first);
        let (variance_left, variance_right) = variance_split.split_at_mut(first);
        column_statistics(&out, width, 0..first, mean_left, variance_left);
        column_statistics(&out, width, first..width, mean_right, variance_right);
        assert!(same_bits(&mean, &mean_split) && same_bits(&variance, &variance_split));

        let hat = values(rows * width, 2);
        let gamma = values(width, 3);
        let inv_std = values(width, 4);
        let backward = NormBackward {
            output: &out,
            hat: &hat,
            width,
            scale: 1.25,
            inverse_rows: 1.0 / rows as f32,
        };
        let d = values(rows * width, 6);
        let mut whole = d.clone();
        let (mut d_gamma, mut d_beta) = (vec![0.0; width], vec![0.0; width]);
        let mut rows_whole: Vec<&mut [f32]> = whole.chunks_exact_mut(width).collect();
        backward.columns(
            &mut rows_whole,
            0..width,
            (&gamma, &inv_std),
            &mut d_gamma,
            &mut d_beta,
        );
        let mut split = d.clone();
        let (mut d_gamma_split, mut d_beta_split) = (vec![0.0; width], vec![0.0; width]);
        let (mut left, mut right): (Vec<&mut [f32]>, Vec<&mut [f32]>) = split
            .chunks_exact_mut(width)
            .map(|row| row.split_at_mut(first))
            .unzip();
        let (d_gamma_left, d_gamma_right) = d_gamma_split.split_at_mut(first);
        let (d_beta_left, d_beta_right) = d_beta_split.split_at_mut(first);
        backward.columns(
            &mut left,
            0..first,
            (&gamma[..first], &inv_std[..first]),
            d_gamma_left,
            d_beta_left,
        );
        backward.columns(
            &mut right,
            first..width,
            (&gamma[first..], &inv_std[first..]),
            d_gamma_right,
            d_beta_right,
        );
        assert!(same_bits(&whole, &split));
        assert!(same_bits(&d_gamma, &d_gamma_split) && same_bits(&d_beta, &d_beta_split));

        // Enough values that the sums split; with and without a helper thread.
        let (rows, cols) = (300, 200);
        let dy = values(rows * cols, 7);
        let mut sums = values(cols, 8);
        let mut sums_split = sums.clone();
        crate::dense::add_column_sums(&dy, cols, &mut sums);
        crate::dense::with_helper("sums-test", || {
            add_column_sums_in(PlainBuild, &dy, cols, &mut sums_split);
        })
        .unwrap();
        assert!(same_bits(&sums, &sums_split));
    }
}
