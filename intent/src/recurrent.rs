//! A GRU's steps forward and backward on flat `f32` buffers, and Adam, shared by the two
//! hand-written training passes: MINT-RVAE's (`rvae_backprop`) and the GRU backbone's
//! (`gru_backbone`). The gates are side by side in PyTorch's `nn.GRU` order and formula (reset
//! r, update z, candidate n; the reset applied after the hidden product):
//!
//! r = σ(W_ir x + b_ir + W_hr h + b_hr), z = σ(W_iz x + b_iz + W_hz h + b_hz),
//! n = tanh(W_in x + b_in + r ⊙ (W_hn h + b_hn)), h' = (1 − z) ⊙ n + z ⊙ h,
//!
//! which is also burn's `Gru` with `reset_after` (its default). Rows are step-major: row
//! `k · batch + b` is step k of sequence b.

use crate::dense::{Mat, gemm};

/// Adam's constants (burn's `AdamConfig` defaults).
const ADAM_BETA_1: f32 = 0.9;
const ADAM_BETA_2: f32 = 0.999;
const ADAM_EPSILON: f32 = 1e-5;

/// Adam's moments over a flat parameter vector.
#[derive(Debug, Clone)]
pub(crate) struct Adam {
    moment_1: Vec<f32>,
    moment_2: Vec<f32>,
    steps: i32,
}

impl Adam {
    /// Zero moments for `size` parameters.
    pub(crate) fn new(size: usize) -> Self {
        Self {
            moment_1: vec![0.0; size],
            moment_2: vec![0.0; size],
            steps: 0,
        }
    }

    /// One step with L2 weight decay, as burn's `Adam` with `WeightDecay` does it: g + λ·p into
    /// the moments, bias-corrected.
    pub(crate) fn step(
        &mut self,
        params: &mut [f32],
        grads: &[f32],
        learning_rate: f64,
        weight_decay: f64,
    ) {
        self.steps += 1;
        let time = self.steps;
        let correction_2 = (1.0 - ADAM_BETA_2.powi(time)).sqrt();
        let factor = correction_2 / (1.0 - ADAM_BETA_1.powi(time));
        let epsilon = ADAM_EPSILON * correction_2;
        let (lr, decay) = (learning_rate as f32, weight_decay as f32);
        for (((p, &g), m), v) in params
            .iter_mut()
            .zip(grads)
            .zip(&mut self.moment_1)
            .zip(&mut self.moment_2)
        {
            let g = g + decay * *p;
            *m = ADAM_BETA_1 * *m + (1.0 - ADAM_BETA_1) * g;
            *v = ADAM_BETA_2 * *v + (1.0 - ADAM_BETA_2) * g * g;
            *p -= lr * (*m * factor) / (v.sqrt() + epsilon);
        }
    }
}

/// One GRU's saved values over S steps of B rows.
#[derive(Debug, Default)]
pub(crate) struct GruTape {
    /// States h_0..h_S `[(S + 1) · B, H]`.
    pub(crate) states: Vec<f32>,
    /// r, z, n and the candidate's hidden product W_hn h + b_hn `[S · B, H]` each.
    pub(crate) reset: Vec<f32>,
    pub(crate) update: Vec<f32>,
    pub(crate) candidate: Vec<f32>,
    pub(crate) hidden_candidate: Vec<f32>,
}

impl GruTape {
    /// Sizes every buffer for `steps` steps of `batch` rows of `width`.
    pub(crate) fn resize(&mut self, steps: usize, batch: usize, width: usize) {
        self.states.resize((steps + 1) * batch * width, 0.0);
        for v in [
            &mut self.reset,
            &mut self.update,
            &mut self.candidate,
            &mut self.hidden_candidate,
        ] {
            v.resize(steps * batch * width, 0.0);
        }
    }
}

/// The logistic function.
pub(crate) fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

/// tanh through one `exp` (libm's `tanhf` goes through `expm1f` and was 15 % of an epoch):
/// sign(x)·(1 − e)/(1 + e) with e = exp(−2|x|) ∈ (0, 1], so nothing overflows; its absolute
/// error is a few units of f32's epsilon, under what training can tell.
pub(crate) fn tanh(x: f32) -> f32 {
    let e = (-2.0 * x.abs()).exp();
    ((1.0 - e) / (1.0 + e)).copysign(x)
}

/// Rows `[B, 3H]` of input gates (everything but the hidden product) and hidden gates
/// `W_h h + b_h`, the state h `[B, H]` → the next state, keeping r, z, n and W_hn h + b_hn.
#[allow(clippy::too_many_arguments)]
pub(crate) fn gru_step(
    input_gates: &[f32],
    hidden_gates: &[f32],
    state: &[f32],
    width: usize,
    reset: &mut [f32],
    update: &mut [f32],
    candidate: &mut [f32],
    hidden_candidate: &mut [f32],
    next: &mut [f32],
) {
    let rows = input_gates
        .chunks_exact(3 * width)
        .zip(hidden_gates.chunks_exact(3 * width))
        .zip(state.chunks_exact(width))
        .zip(reset.chunks_exact_mut(width))
        .zip(update.chunks_exact_mut(width))
        .zip(candidate.chunks_exact_mut(width))
        .zip(hidden_candidate.chunks_exact_mut(width))
        .zip(next.chunks_exact_mut(width));
    for (((((((gi, gh), h), r), z), n), ghn), out) in rows {
        for j in 0..width {
            let rr = sigmoid(gi[j] + gh[j]);
            let zz = sigmoid(gi[width + j] + gh[width + j]);
            let hn = gh[2 * width + j];
            let nn = tanh(gi[2 * width + j] + rr * hn);
            r[j] = rr;
            z[j] = zz;
            n[j] = nn;
            ghn[j] = hn;
            out[j] = nn + zz * (h[j] - nn);
        }
    }
}

/// The backward of [`gru_step`]: from dL/dh' `[B, H]` to dL/d(input gates) and
/// dL/d(hidden gates) `[B, 3H]`, and the direct part z ⊙ dh' of dL/dh (the part through the
/// hidden product is added by the caller).
#[allow(clippy::too_many_arguments)]
pub(crate) fn gru_step_backward(
    d_next: &[f32],
    state: &[f32],
    reset: &[f32],
    update: &[f32],
    candidate: &[f32],
    hidden_candidate: &[f32],
    width: usize,
    d_input_gates: &mut [f32],
    d_hidden_gates: &mut [f32],
    d_state: &mut [f32],
) {
    let rows = d_next
        .chunks_exact(width)
        .zip(state.chunks_exact(width))
        .zip(reset.chunks_exact(width))
        .zip(update.chunks_exact(width))
        .zip(candidate.chunks_exact(width))
        .zip(hidden_candidate.chunks_exact(width))
        .zip(d_input_gates.chunks_exact_mut(3 * width))
        .zip(d_hidden_gates.chunks_exact_mut(3 * width))
        .zip(d_state.chunks_exact_mut(width));
    for ((((((((dh, h), r), z), n), ghn), dgi), dgh), dprev) in rows {
        for j in 0..width {
            let d_candidate = dh[j] * (1.0 - z[j]);
            let d_update = dh[j] * (h[j] - n[j]);
            dprev[j] = dh[j] * z[j];
            let d_candidate_in = d_candidate * (1.0 - n[j] * n[j]);
            let d_reset = d_candidate_in * ghn[j];
            let d_reset_in = d_reset * r[j] * (1.0 - r[j]);
            let d_update_in = d_update * z[j] * (1.0 - z[j]);
            dgi[j] = d_reset_in;
            dgi[width + j] = d_update_in;
            dgi[2 * width + j] = d_candidate_in;
            dgh[j] = d_reset_in;
            dgh[width + j] = d_update_in;
            dgh[2 * width + j] = d_candidate_in * r[j];
        }
    }
}

/// A GRU's backward pass through its `steps` steps of `batch` rows of `width`: from dL/dh_S in
/// `carry` (plus, where the states fed outputs, their gradients `d_outputs` `[S · B, H]`, row
/// block k for h_{k+1}) to the gate gradients of every step and dL/dh_0 in `carry`.
/// `hidden_transposed` is W_hᵀ, row-major `[3H, H]`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn back_through_time(
    gru: &GruTape,
    hidden_transposed: &[f32],
    (steps, batch, width): (usize, usize, usize),
    d_outputs: Option<&[f32]>,
    d_input_gates: &mut [f32],
    d_hidden_gates: &mut [f32],
    carry: &mut [f32],
    d_next: &mut [f32],
) {
    let d_next = &mut d_next[..batch * width];
    for k in (0..steps).rev() {
        let cells = k * batch * width..(k + 1) * batch * width;
        let gate_cells = k * batch * 3 * width..(k + 1) * batch * 3 * width;
        d_next.copy_from_slice(&carry[..batch * width]);
        if let Some(d_outputs) = d_outputs {
            for (d, &out) in d_next.iter_mut().zip(&d_outputs[cells.clone()]) {
                *d += out;
            }
        }
        gru_step_backward(
            d_next,
            &gru.states[cells.clone()],
            &gru.reset[cells.clone()],
            &gru.update[cells.clone()],
            &gru.candidate[cells.clone()],
            &gru.hidden_candidate[cells],
            width,
            &mut d_input_gates[gate_cells.clone()],
            &mut d_hidden_gates[gate_cells.clone()],
            &mut carry[..batch * width],
        );
        gemm(
            Mat::new(&d_hidden_gates[gate_cells], batch, 3 * width),
            Mat::new(hidden_transposed, 3 * width, width),
            &mut carry[..batch * width],
            1.0,
        );
    }
}

impl GruTape {
    /// Runs the GRU from a zero state over `steps` steps of `batch` rows, from every step's
    /// input gates `[S · B, 3H]` (W_i x + b_i and anything else added) and the hidden weights
    /// W_h `[H, 3H]` and b_h `[3H]` (if any), keeping what [`back_through_time`] needs; `hidden_gates` is
    /// scratch.
    pub(crate) fn run_from_zero(
        &mut self,
        input_gates: &[f32],
        (hidden_weight, hidden_bias): (&[f32], Option<&[f32]>),
        (steps, batch, width): (usize, usize, usize),
        hidden_gates: &mut Vec<f32>,
    ) {
        self.resize(steps, batch, width);
        self.states[..batch * width].fill(0.0);
        if hidden_gates.len() < batch * 3 * width {
            hidden_gates.resize(batch * 3 * width, 0.0);
        }
        let hidden_gates = &mut hidden_gates[..batch * 3 * width];
        for k in 0..steps {
            let (done, ahead) = self.states.split_at_mut((k + 1) * batch * width);
            let state = &done[k * batch * width..];
            gemm(
                Mat::new(state, batch, width),
                Mat::new(hidden_weight, width, 3 * width),
                hidden_gates,
                0.0,
            );
            if let Some(bias) = hidden_bias {
                crate::dense::add_bias(hidden_gates, bias);
            }
            let block = k * batch * width..(k + 1) * batch * width;
            gru_step(
                &input_gates[k * batch * 3 * width..(k + 1) * batch * 3 * width],
                hidden_gates,
                state,
                width,
                &mut self.reset[block.clone()],
                &mut self.update[block.clone()],
                &mut self.candidate[block.clone()],
                &mut self.hidden_candidate[block],
                &mut ahead[..batch * width],
            );
        }
    }
}
