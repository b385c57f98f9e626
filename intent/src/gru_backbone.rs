//! The GRU backbone of the paper (§IV-A: one GRU layer and a linear head on every frame)
//! written out by hand on flat `f32` buffers: its forward pass, the per-frame binary
//! cross-entropy, every gradient by the chain rule through time, and Adam with L2 weight decay.
//!
//! Why by hand: the same reasons as MINT-RVAE's pass (`rvae_backprop`), and one more: a build
//! of the bench that trains and runs the default model without burn builds in minutes less
//! (the `burn` feature; ARCHITECTURE, "Builds and the cold start"). The steps are
//! `recurrent`'s, the network is burn's `Gru` (with `reset_after`) and `Linear`, and its
//! weights are stored under burn's tensor names, so a GRU model folder that burn wrote loads
//! here; the tests check it against burn's forward pass and autodiff on the same weights.
//!
//! Initialisation has burn's distributions, those the GRU was trained with before this pass:
//! each gate transform's weight and bias from N(0, 2 / (fan_in + H)) (burn's `Gru` default,
//! Xavier normal), the head's from U(−1/√H, 1/√H) (burn's `Linear` default), drawn from a
//! ChaCha8 stream of the seed (not burn's generator, so the draws differ).

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::dense::{Mat, add_bias, add_column_sums, gemm};
use crate::error::{IntentError, Result};
use crate::recurrent::{Adam, GruTape, back_through_time};
use crate::safetensors::{Tensor, read_f32_tensors, write_f32_tensors};

/// ChaCha8 stream of the initial weights (stream 0, the seed's default, shuffles the windows).
const INIT_STREAM: u64 = 1;

/// Where each tensor lies in the flat parameter vector; weights `[inputs, outputs]` row-major
/// as burn stores them, the GRU's gates fused `[·, 3H]` in the order r, z, n.
#[derive(Debug, Clone)]
struct Layout {
    inputs: usize,
    hidden: usize,
    input_weight: Range<usize>,
    input_bias: Range<usize>,
    hidden_weight: Range<usize>,
    hidden_bias: Range<usize>,
    head_weight: Range<usize>,
    head_bias: Range<usize>,
    size: usize,
}

impl Layout {
    fn new(inputs: usize, hidden: usize) -> Self {
        let mut next = 0;
        let mut take = |n: usize| {
            let range = next..next + n;
            next += n;
            range
        };
        let input_weight = take(inputs * 3 * hidden);
        let input_bias = take(3 * hidden);
        let hidden_weight = take(hidden * 3 * hidden);
        let hidden_bias = take(3 * hidden);
        let head_weight = take(hidden);
        let head_bias = take(1);
        Self {
            inputs,
            hidden,
            input_weight,
            input_bias,
            hidden_weight,
            hidden_bias,
            head_weight,
            head_bias,
            size: next,
        }
    }
}

/// A draw from N(0, 1) (Box–Muller).
fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    // 1 − U lies in (0, 1], so the logarithm is finite.
    let u: f64 = 1.0 - rng.random::<f64>();
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// burn's name of each gate, in the fused order r, z, n.
const GATES: [&str; 3] = ["reset_gate", "update_gate", "new_gate"];

/// A single-layer GRU with a per-frame linear head.
#[derive(Debug, Clone)]
pub(crate) struct GruBackbone {
    layout: Layout,
    params: Vec<f32>,
}

/// What the forward pass keeps for the backward one, and scratch; kept across batches.
#[derive(Debug, Default)]
struct Tape {
    /// Inputs, step-major `[S · B, inputs]`.
    inputs: Vec<f32>,
    input_gates: Vec<f32>,
    hidden_gates: Vec<f32>,
    gru: GruTape,
    /// Logits, step-major `[S · B]`.
    logits: Vec<f32>,
    d_states: Vec<f32>,
    d_input_gates: Vec<f32>,
    d_hidden_gates: Vec<f32>,
    carry: Vec<f32>,
    d_next: Vec<f32>,
}

impl GruBackbone {
    /// Fresh weights for `inputs` values a frame and a state of `hidden`, from `seed`.
    pub(crate) fn new(inputs: usize, hidden: usize, seed: u64) -> Self {
        let layout = Layout::new(inputs, hidden);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(INIT_STREAM);
        let mut params = vec![0.0; layout.size];
        // Xavier: σ = √(2 / (fan_in + fan_out)) per transform, its bias included (as burn's
        // `Linear` initialises it).
        for (range, fan_in) in [
            (layout.input_weight.clone(), inputs),
            (layout.input_bias.clone(), inputs),
            (layout.hidden_weight.clone(), hidden),
            (layout.hidden_bias.clone(), hidden),
        ] {
            let sd = (2.0 / (fan_in + hidden) as f64).sqrt();
            for p in &mut params[range] {
                *p = (sd * standard_normal(&mut rng)) as f32;
            }
        }
        let bound = 1.0 / (hidden as f32).sqrt();
        for range in [layout.head_weight.clone(), layout.head_bias.clone()] {
            for p in &mut params[range] {
                *p = rng.random_range(-bound..bound);
            }
        }
        Self { layout, params }
    }

    /// Runs the windows `[batch, steps, inputs]` (window-major) into `tape`, logits step-major.
    fn forward(&self, windows: &[f32], batch: usize, steps: usize, tape: &mut Tape) {
        let Layout { inputs, hidden, .. } = self.layout;
        let rows = batch * steps;
        let params = &self.params;
        // Step-major rows, so that each step's rows are one block.
        tape.inputs.resize(rows * inputs, 0.0);
        for b in 0..batch {
            for k in 0..steps {
                let from = (b * steps + k) * inputs;
                let to = (k * batch + b) * inputs;
                tape.inputs[to..to + inputs].copy_from_slice(&windows[from..from + inputs]);
            }
        }
        tape.input_gates.resize(rows * 3 * hidden, 0.0);
        gemm(
            Mat::new(&tape.inputs, rows, inputs),
            Mat::new(
                &params[self.layout.input_weight.clone()],
                inputs,
                3 * hidden,
            ),
            &mut tape.input_gates,
            0.0,
        );
        add_bias(
            &mut tape.input_gates,
            &params[self.layout.input_bias.clone()],
        );
        tape.gru.run_from_zero(
            &tape.input_gates,
            (
                &params[self.layout.hidden_weight.clone()],
                Some(&params[self.layout.hidden_bias.clone()]),
            ),
            (steps, batch, hidden),
            &mut tape.hidden_gates,
        );
        tape.logits.resize(rows, 0.0);
        gemm(
            Mat::new(&tape.gru.states[batch * hidden..], rows, hidden),
            Mat::new(&params[self.layout.head_weight.clone()], hidden, 1),
            &mut tape.logits,
            0.0,
        );
        add_bias(&mut tape.logits, &params[self.layout.head_bias.clone()]);
    }

    /// Per-frame logits `[batch, steps]` (window-major) of windows `[batch, steps, inputs]`.
    pub(crate) fn logits(&self, windows: &[f32], batch: usize, steps: usize) -> Vec<f32> {
        let mut tape = Tape::default();
        self.forward(windows, batch, steps, &mut tape);
        let mut out = vec![0.0; batch * steps];
        for b in 0..batch {
            for k in 0..steps {
                out[b * steps + k] = tape.logits[k * batch + b];
            }
        }
        out
    }

    /// Input values a frame.
    pub(crate) fn inputs(&self) -> usize {
        self.layout.inputs
    }

    /// The tensors under burn's names and shapes (`Gru`'s three gate controllers, `Linear`'s
    /// weight `[inputs, outputs]` and bias).
    fn tensors(&self) -> Vec<Tensor> {
        let Layout { inputs, hidden, .. } = self.layout;
        let p = &self.params;
        // Columns g·H..(g+1)·H of a fused `[rows, 3H]` weight, or of a fused bias.
        let columns = |range: &Range<usize>, rows: usize, g: usize| -> Vec<f32> {
            p[range.clone()]
                .chunks_exact(3 * hidden)
                .take(rows)
                .flat_map(|row| row[g * hidden..(g + 1) * hidden].iter().copied())
                .collect()
        };
        let mut out = Vec::new();
        for (g, gate) in GATES.iter().enumerate() {
            for (transform, weight, bias, rows) in [
                (
                    "input_transform",
                    &self.layout.input_weight,
                    &self.layout.input_bias,
                    inputs,
                ),
                (
                    "hidden_transform",
                    &self.layout.hidden_weight,
                    &self.layout.hidden_bias,
                    hidden,
                ),
            ] {
                out.push(Tensor {
                    name: format!("gru.{gate}.{transform}.weight"),
                    shape: vec![rows, hidden],
                    values: columns(weight, rows, g),
                });
                out.push(Tensor {
                    name: format!("gru.{gate}.{transform}.bias"),
                    shape: vec![hidden],
                    values: columns(bias, 1, g),
                });
            }
        }
        out.push(Tensor {
            name: "head.weight".to_owned(),
            shape: vec![hidden, 1],
            values: p[self.layout.head_weight.clone()].to_vec(),
        });
        out.push(Tensor {
            name: "head.bias".to_owned(),
            shape: vec![1],
            values: p[self.layout.head_bias.clone()].to_vec(),
        });
        out
    }

    /// The weights gate by gate, for an exporter ([`crate::GruWeights`]).
    pub(crate) fn weights(&self) -> crate::GruWeights {
        let mut tensors: BTreeMap<String, Vec<f32>> = self
            .tensors()
            .into_iter()
            .map(|t| (t.name, t.values))
            .collect();
        let mut take = |name: &str| tensors.remove(name).unwrap_or_default();
        let gates = GATES.map(|gate| crate::GateWeights {
            input_weight: take(&format!("gru.{gate}.input_transform.weight")),
            input_bias: take(&format!("gru.{gate}.input_transform.bias")),
            hidden_weight: take(&format!("gru.{gate}.hidden_transform.weight")),
            hidden_bias: take(&format!("gru.{gate}.hidden_transform.bias")),
        });
        crate::GruWeights {
            inputs: self.layout.inputs,
            hidden: self.layout.hidden,
            gates,
            head_weight: take("head.weight"),
            head_bias: take("head.bias").first().copied().unwrap_or_default(),
        }
    }

    /// Writes the weights as safetensors under burn's names.
    pub(crate) fn save_weights(&self, path: &Path) -> Result<()> {
        write_f32_tensors(path, &self.tensors())
    }

    // With burn built, loaded models run on burn (`TrainedModel::load`): this reader serves the
    // build without it, and the tests.
    #[cfg_attr(feature = "burn", allow(dead_code))]
    /// Reads weights for `inputs` values a frame and a state of `hidden` from a safetensors
    /// file with burn's names (written by [`Self::save_weights`] or by burn's `Gru`).
    pub(crate) fn load_weights(path: &Path, inputs: usize, hidden: usize) -> Result<Self> {
        let mut found: BTreeMap<String, Tensor> = read_f32_tensors(path)?
            .into_iter()
            .map(|t| (t.name.clone(), t))
            .collect();
        let mut net = Self {
            layout: Layout::new(inputs, hidden),
            params: Vec::new(),
        };
        net.params = vec![0.0; net.layout.size];
        let expected = net.tensors();
        let missing: Vec<&str> = expected
            .iter()
            .filter(|t| !found.contains_key(&t.name))
            .map(|t| t.name.as_str())
            .collect();
        if !missing.is_empty() {
            return Err(IntentError::Data {
                path: path.to_path_buf(),
                line: 0,
                message: format!(
                    "weights missing for {missing:?} (a model of another architecture?)"
                ),
            });
        }
        let mut tensors = Vec::with_capacity(expected.len());
        for want in expected {
            let Some(have) = found.remove(&want.name) else {
                continue;
            };
            if have.shape != want.shape {
                return Err(IntentError::Data {
                    path: path.to_path_buf(),
                    line: 0,
                    message: format!(
                        "tensor {} has shape {:?}; this model's config needs {:?}",
                        want.name, have.shape, want.shape
                    ),
                });
            }
            tensors.push(have);
        }
        net.set_tensors(&tensors);
        Ok(net)
    }

    #[cfg_attr(feature = "burn", allow(dead_code))]
    /// The inverse of [`Self::tensors`] (the same names, in the same order, checked by the caller).
    fn set_tensors(&mut self, tensors: &[Tensor]) {
        let hidden = self.layout.hidden;
        let mut next = tensors.iter();
        for g in 0..GATES.len() {
            for (weight, bias) in [
                (
                    self.layout.input_weight.clone(),
                    self.layout.input_bias.clone(),
                ),
                (
                    self.layout.hidden_weight.clone(),
                    self.layout.hidden_bias.clone(),
                ),
            ] {
                for range in [weight, bias] {
                    let Some(tensor) = next.next() else { return };
                    for (row, values) in self.params[range]
                        .chunks_exact_mut(3 * hidden)
                        .zip(tensor.values.chunks_exact(hidden))
                    {
                        row[g * hidden..(g + 1) * hidden].copy_from_slice(values);
                    }
                }
            }
        }
        for range in [
            self.layout.head_weight.clone(),
            self.layout.head_bias.clone(),
        ] {
            if let Some(tensor) = next.next() {
                self.params[range].copy_from_slice(&tensor.values);
            }
        }
    }
}

/// Rows of a batch below which it is not split in two (a thread's start costs more than half
/// of such a batch).
const SPLIT_FROM: usize = 16;

/// One half of a batch's forward and backward pass: its tape and its gradient.
#[derive(Debug, Default)]
struct Half {
    tape: Tape,
    grads: Vec<f32>,
}

impl Half {
    /// Forward and backward over `batch` windows (see [`GruTrainer::gradients`]) into
    /// `self.grads`, every frame's loss weighted by `scale`; returns the unweighted loss sum.
    #[allow(clippy::too_many_arguments)]
    fn run(
        &mut self,
        net: &GruBackbone,
        hidden_transposed: &[f32],
        windows: &[f32],
        labels: &[f32],
        batch: usize,
        steps: usize,
        scale: f32,
    ) -> f64 {
        let Self { tape, grads } = self;
        grads.clear();
        grads.resize(net.layout.size, 0.0);
        if batch == 0 {
            return 0.0;
        }
        net.forward(windows, batch, steps, tape);
        let layout = &net.layout;
        let Layout { inputs, hidden, .. } = *layout;
        let rows = batch * steps;
        // Loss max(x, 0) − x·y + log(1 + e^(−|x|)); dL/dx = (σ(x) − y) · scale. The logits'
        // buffer becomes dL/dlogit.
        let mut total = 0.0f64;
        for b in 0..batch {
            for k in 0..steps {
                let row = k * batch + b;
                let x = tape.logits[row];
                let y = labels[b * steps + k];
                total += f64::from(x.max(0.0) - x * y + (-x.abs()).exp().ln_1p());
                tape.logits[row] = (crate::recurrent::sigmoid(x) - y) * scale;
            }
        }
        let d_logits = &tape.logits;
        let states = &tape.gru.states;
        // Head: dW = Σ h·dlogit, db = Σ dlogit; the states' gradients dlogit · wᵀ.
        gemm(
            Mat::new(&states[batch * hidden..], rows, hidden).t(),
            Mat::new(d_logits, rows, 1),
            &mut grads[layout.head_weight.clone()],
            1.0,
        );
        grads[layout.head_bias.start] = d_logits.iter().sum();
        let head = &net.params[layout.head_weight.clone()];
        tape.d_states.resize(rows * hidden, 0.0);
        for (row, &d) in tape.d_states.chunks_exact_mut(hidden).zip(d_logits) {
            for (out, &w) in row.iter_mut().zip(head) {
                *out = d * w;
            }
        }
        // Back through time from dL/dh_S = 0 (the last state feeds only its own logit).
        tape.d_input_gates.resize(rows * 3 * hidden, 0.0);
        tape.d_hidden_gates.resize(rows * 3 * hidden, 0.0);
        tape.carry.resize(batch * hidden, 0.0);
        tape.carry.fill(0.0);
        tape.d_next.resize(batch * hidden, 0.0);
        back_through_time(
            &tape.gru,
            hidden_transposed,
            (steps, batch, hidden),
            Some(&tape.d_states),
            &mut tape.d_input_gates,
            &mut tape.d_hidden_gates,
            &mut tape.carry,
            &mut tape.d_next,
        );
        // The weight gradients over every step at once: h_k for the hidden product of step k,
        // the inputs for the input product.
        for (x, width, d_gates, weight, bias) in [
            (
                &states[..rows * hidden],
                hidden,
                &tape.d_hidden_gates,
                &layout.hidden_weight,
                &layout.hidden_bias,
            ),
            (
                &tape.inputs[..],
                inputs,
                &tape.d_input_gates,
                &layout.input_weight,
                &layout.input_bias,
            ),
        ] {
            gemm(
                Mat::new(x, rows, width).t(),
                Mat::new(d_gates, rows, 3 * hidden),
                &mut grads[weight.clone()],
                1.0,
            );
            add_column_sums(d_gates, 3 * hidden, &mut grads[bias.clone()]);
        }
        total
    }
}

/// Trains a [`GruBackbone`]: keeps the gradient, Adam's moments and the tapes across batches.
///
/// A batch is always cut in the same two halves (from [`SPLIT_FROM`] windows), whose passes
/// run on two threads and whose gradients are added in one order, so the result is the same
/// on one core or many, and from run to run.
#[derive(Debug)]
pub(crate) struct GruTrainer {
    net: GruBackbone,
    grads: Vec<f32>,
    /// W_hᵀ `[3H, H]`, refreshed after each step.
    hidden_transposed: Vec<f32>,
    adam: Adam,
    halves: [Half; 2],
}

impl GruTrainer {
    /// A trainer starting from `net`.
    pub(crate) fn new(net: GruBackbone) -> Self {
        let size = net.layout.size;
        let mut trainer = Self {
            grads: vec![0.0; size],
            hidden_transposed: vec![0.0; net.layout.hidden_weight.len()],
            adam: Adam::new(size),
            halves: Default::default(),
            net,
        };
        trainer.transpose_hidden();
        trainer
    }

    fn transpose_hidden(&mut self) {
        let h3 = 3 * self.net.layout.hidden;
        let hidden = self.net.layout.hidden;
        let weight = &self.net.params[self.net.layout.hidden_weight.clone()];
        for (i, row) in weight.chunks_exact(h3).enumerate() {
            for (j, &v) in row.iter().enumerate() {
                self.hidden_transposed[j * hidden + i] = v;
            }
        }
    }

    /// Forward and backward over `batch` windows `[batch, steps, inputs]` with 0/1 labels
    /// `[batch, steps]` (both window-major): fills the gradient of the mean binary
    /// cross-entropy over every frame and returns that loss.
    pub(crate) fn gradients(
        &mut self,
        windows: &[f32],
        labels: &[f32],
        batch: usize,
        steps: usize,
    ) -> Result<f64> {
        let scale = 1.0 / (batch * steps) as f64;
        let first = if batch >= SPLIT_FROM {
            batch / 2
        } else {
            batch
        };
        let inputs = self.net.layout.inputs;
        let (windows_0, windows_1) = windows.split_at(first * steps * inputs);
        let (labels_0, labels_1) = labels.split_at(first * steps);
        let (net, transposed) = (&self.net, &self.hidden_transposed);
        let [half_0, half_1] = &mut self.halves;
        let run = |half: &mut Half, windows: &[f32], labels: &[f32], rows: usize| {
            half.run(net, transposed, windows, labels, rows, steps, scale as f32)
        };
        let run_0 = |half: &mut Half| run(half, windows_0, labels_0, first);
        let run_1 = |half: &mut Half| run(half, windows_1, labels_1, batch - first);
        let (loss_0, loss_1) = if first == batch {
            (run_0(half_0), run_1(half_1))
        } else {
            std::thread::scope(|scope| {
                let other = std::thread::Builder::new()
                    .name("gru-backprop".to_owned())
                    .spawn_scoped(scope, || run_1(half_1))
                    .map_err(|e| IntentError::InvalidArgument {
                        what: "GRU training",
                        reason: format!("cannot start its second thread: {e}"),
                    })?;
                let loss_0 = run_0(half_0);
                let loss_1 = other
                    .join()
                    .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
                Ok::<_, IntentError>((loss_0, loss_1))
            })?
        };
        for ((g, &a), &b) in self
            .grads
            .iter_mut()
            .zip(&self.halves[0].grads)
            .zip(&self.halves[1].grads)
        {
            *g = a + b;
        }
        Ok((loss_0 + loss_1) * scale)
    }

    /// One Adam step with L2 weight decay over the last gradient.
    pub(crate) fn adam(&mut self, learning_rate: f64, weight_decay: f64) {
        self.adam.step(
            &mut self.net.params,
            &self.grads,
            learning_rate,
            weight_decay,
        );
        self.transpose_hidden();
    }

    /// The network as trained so far.
    pub(crate) fn into_net(self) -> GruBackbone {
        self.net
    }

    /// The gradient of the last [`Self::gradients`] call, in layout order.
    #[cfg(test)]
    fn gradient(&self) -> &[f32] {
        &self.grads
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn windows(batch: usize, steps: usize, inputs: usize, seed: u64) -> (Vec<f32>, Vec<f32>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let x = (0..batch * steps * inputs)
            .map(|_| rng.random_range(-1.5..1.5))
            .collect();
        let y = (0..batch * steps)
            .map(|_| f32::from(u8::from(rng.random_bool(0.4))))
            .collect();
        (x, y)
    }

    /// Every gradient against a central difference of the loss, in f64 terms of f32 noise.
    #[test]
    fn gradients_match_finite_differences() {
        let (batch, steps, inputs, hidden) = (3, 5, 4, 6);
        let (x, y) = windows(batch, steps, inputs, 9);
        let net = GruBackbone::new(inputs, hidden, 5);
        let mut trainer = GruTrainer::new(net.clone());
        trainer.gradients(&x, &y, batch, steps).expect("gradients");
        let analytic = trainer.gradient().to_vec();
        let loss_at = |params: &[f32]| {
            let mut probe = GruTrainer::new(GruBackbone {
                layout: net.layout.clone(),
                params: params.to_vec(),
            });
            probe.gradients(&x, &y, batch, steps).expect("gradients")
        };
        let h = 1e-2f32;
        let mut worst = 0.0f64;
        for i in 0..net.params.len() {
            let mut up = net.params.clone();
            up[i] += h;
            let mut down = net.params.clone();
            down[i] -= h;
            let numeric = (loss_at(&up) - loss_at(&down)) / (2.0 * f64::from(h));
            let error = (numeric - f64::from(analytic[i])).abs();
            worst = worst.max(error / (1e-3 + numeric.abs()));
        }
        assert!(worst < 2e-2, "worst relative gradient error {worst}");
    }

    /// A batch cut in two halves has the gradient of the whole: the mean of the halves'.
    #[test]
    fn a_split_batch_has_the_gradient_of_the_whole() {
        let (batch, steps, inputs, hidden) = (2 * SPLIT_FROM, 4, 3, 5);
        let (x, y) = windows(batch, steps, inputs, 21);
        let net = GruBackbone::new(inputs, hidden, 8);
        let gradient_of = |x: &[f32], y: &[f32], batch: usize| {
            let mut trainer = GruTrainer::new(net.clone());
            let loss = trainer.gradients(x, y, batch, steps).expect("gradients");
            (loss, trainer.gradient().to_vec())
        };
        let (loss, whole) = gradient_of(&x, &y, batch);
        let half = batch / 2;
        // Each half alone is under SPLIT_FROM windows: one pass each.
        let (loss_a, a) = gradient_of(&x[..half * steps * inputs], &y[..half * steps], half);
        let (loss_b, b) = gradient_of(&x[half * steps * inputs..], &y[half * steps..], half);
        assert!((loss - (loss_a + loss_b) / 2.0).abs() < 1e-6, "{loss}");
        for ((w, a), b) in whole.iter().zip(&a).zip(&b) {
            assert!((w - (a + b) / 2.0).abs() < 1e-6, "{w} vs {a}, {b}");
        }
    }

    /// Saving under burn's names and loading gives the same network.
    #[test]
    fn weights_round_trip_through_safetensors() {
        let net = GruBackbone::new(4, 3, 11);
        let dir = std::env::temp_dir().join(format!("gru-backbone-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("weights.safetensors");
        net.save_weights(&path).expect("save");
        let back = GruBackbone::load_weights(&path, 4, 3).expect("load");
        assert_eq!(back.params, net.params);
        let wrong = GruBackbone::load_weights(&path, 4, 5).expect_err("wrong hidden size");
        assert!(wrong.to_string().contains("shape"), "{wrong}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A few hundred steps on a learnable rule drive the loss down; the same seed gives the
    /// same weights.
    #[test]
    fn training_learns_and_is_deterministic() {
        // 16 windows: every batch is cut in two halves on two threads.
        let (batch, steps, inputs, hidden) = (SPLIT_FROM, 6, 3, 8);
        let run = || {
            let mut trainer = GruTrainer::new(GruBackbone::new(inputs, hidden, 3));
            let mut losses = Vec::new();
            for step in 0..300u64 {
                let (x, _) = windows(batch, steps, inputs, step);
                // Positive from the frame where the first input's running sum turns positive.
                let mut y = vec![0.0; batch * steps];
                for b in 0..batch {
                    let mut sum = 0.0;
                    for k in 0..steps {
                        sum += x[(b * steps + k) * inputs];
                        y[b * steps + k] = f32::from(u8::from(sum > 0.0));
                    }
                }
                losses.push(trainer.gradients(&x, &y, batch, steps).expect("gradients"));
                trainer.adam(1e-2, 1e-5);
            }
            (losses, trainer.into_net().params)
        };
        let (losses, params) = run();
        let first: f64 = losses[..20].iter().sum::<f64>() / 20.0;
        let last: f64 = losses[280..].iter().sum::<f64>() / 20.0;
        assert!(last < 0.6 * first, "loss {first} → {last}");
        assert_eq!(run().1, params);
    }

    /// burn's `Gru` and `Linear` (the network the LSTM and the Transformer sit beside, and
    /// the one GRU models were trained with before this pass), saved by burn, load here and
    /// give the same logits.
    #[cfg(feature = "burn")]
    #[test]
    fn burn_gru_weights_load_and_give_burn_logits() {
        use burn::tensor::{Device, Tensor as BurnTensor, TensorData};

        use crate::features::InputVariant;
        use crate::model::{Architecture, ModelConfig};

        let config = ModelConfig {
            hidden: 7,
            ..ModelConfig::paper(Architecture::Gru, InputVariant::Emotion)
        };
        let inputs = config.input.dim();
        let (batch, steps) = (3, 6);
        let burn_net = {
            let _serialised = crate::train::TRAINING_LOCK
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            let device = Device::flex();
            device.seed(17);
            config.init(&device).expect("burn GRU")
        };
        let dir = std::env::temp_dir().join(format!("gru-vs-burn-{}", std::process::id()));
        crate::folder::save(&dir, "header.json", &serde_json::json!({}), &burn_net)
            .expect("burn saves");
        let ours = GruBackbone::load_weights(&crate::folder::weights_path(&dir), inputs, 7)
            .expect("burn's file loads");
        let (x, _) = windows(batch, steps, inputs, 4);
        let expected: Vec<f32> = burn_net
            .forward(BurnTensor::from_data(
                TensorData::new(x.clone(), [batch, steps, inputs]),
                &Device::flex(),
            ))
            .into_data()
            .try_to_vec::<f32>()
            .expect("f32 logits");
        let got = ours.logits(&x, batch, steps);
        for (a, b) in got.iter().zip(&expected) {
            assert!((a - b).abs() < 1e-5, "{a} vs burn's {b}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
