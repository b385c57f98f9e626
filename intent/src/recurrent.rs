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
        let constants = AdamStep {
            learning_rate: learning_rate as f32,
            decay: weight_decay as f32,
            factor,
            epsilon,
        };
        #[cfg(feature = "burn")]
        if params.len() >= 2 * ADAM_SPLIT_FROM && crate::dense::has_helper() {
            // Each parameter's update reads only its own values: halves give the same bits.
            let half = params.len() / 2;
            let (params_0, params_1) = params.split_at_mut(half);
            let (grads_0, grads_1) = grads.split_at(half);
            let (m_0, m_1) = self.moment_1.split_at_mut(half);
            let (v_0, v_1) = self.moment_2.split_at_mut(half);
            crate::dense::both(
                || constants.apply(params_0, grads_0, m_0, v_0),
                || constants.apply(params_1, grads_1, m_1, v_1),
            );
            return;
        }
        constants.apply(params, grads, &mut self.moment_1, &mut self.moment_2);
    }
}

/// Parameters from which [`Adam::step`] gives half of them to a helper thread.
#[cfg(feature = "burn")]
const ADAM_SPLIT_FROM: usize = 1 << 14;

/// Below this |g|, (1 − β₂)·g² is under f32's smallest normal (1.18e-38): 0.001 · (3.4e-18)² =
/// 1.16e-38.
const ADAM_UNDERFLOWING_GRADIENT: f32 = 3.4e-18;

/// One Adam step's constants.
#[derive(Debug, Clone, Copy)]
struct AdamStep {
    learning_rate: f32,
    decay: f32,
    factor: f32,
    epsilon: f32,
}

impl AdamStep {
    /// The step over `params` with their gradients and moments.
    fn apply(self, params: &mut [f32], grads: &[f32], moment_1: &mut [f32], moment_2: &mut [f32]) {
        let (lr, decay, factor, epsilon) =
            (self.learning_rate, self.decay, self.factor, self.epsilon);
        for (((p, &g), m), v) in params.iter_mut().zip(grads).zip(moment_1).zip(moment_2) {
            let g = g + decay * *p;
            *m = ADAM_BETA_1 * *m + (1.0 - ADAM_BETA_1) * g;
            // A gradient this small adds less than f32's smallest normal to v, which a v of
            // 2⁻¹⁰² or more does not feel; computing it anyway underflows, a slow path of the
            // CPU: late in MINT-RVAE's training it made an epoch 1.4× slower.
            let square = if g.abs() < ADAM_UNDERFLOWING_GRADIENT {
                0.0
            } else {
                (1.0 - ADAM_BETA_2) * g * g
            };
            *v = ADAM_BETA_2 * *v + square;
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

/// Rows of a step from which [`gru_step_split`] and the backward pass hand half to a helper.
#[cfg(feature = "burn")]
const SPLIT_FROM_ROWS: usize = 16;

/// [`gru_step`], its rows split in two between this thread and its helper when it has one
/// (`dense::with_helper`): every row is computed as on one thread.
#[allow(clippy::too_many_arguments)]
pub(crate) fn gru_step_split(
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
    #[cfg(feature = "burn")]
    {
        let rows = state.len() / width.max(1);
        if rows >= SPLIT_FROM_ROWS && crate::dense::has_helper() {
            let top = rows / 2;
            let (cells, gates) = (top * width, top * 3 * width);
            let (input_0, input_1) = input_gates.split_at(gates);
            let (hidden_0, hidden_1) = hidden_gates.split_at(gates);
            let (state_0, state_1) = state.split_at(cells);
            let (reset_0, reset_1) = reset.split_at_mut(cells);
            let (update_0, update_1) = update.split_at_mut(cells);
            let (candidate_0, candidate_1) = candidate.split_at_mut(cells);
            let (hidden_candidate_0, hidden_candidate_1) = hidden_candidate.split_at_mut(cells);
            let (next_0, next_1) = next.split_at_mut(cells);
            crate::dense::both(
                || {
                    gru_step(
                        input_0,
                        hidden_0,
                        state_0,
                        width,
                        reset_0,
                        update_0,
                        candidate_0,
                        hidden_candidate_0,
                        next_0,
                    );
                },
                || {
                    gru_step(
                        input_1,
                        hidden_1,
                        state_1,
                        width,
                        reset_1,
                        update_1,
                        candidate_1,
                        hidden_candidate_1,
                        next_1,
                    );
                },
            );
            return;
        }
    }
    gru_step(
        input_gates,
        hidden_gates,
        state,
        width,
        reset,
        update,
        candidate,
        hidden_candidate,
        next,
    );
}

/// [`gru_step_backward`], its rows split like [`gru_step_split`]'s.
#[allow(clippy::too_many_arguments)]
fn gru_step_backward_split(
    d_next: &[f32],
    saved: [&[f32]; 5],
    width: usize,
    d_input_gates: &mut [f32],
    d_hidden_gates: &mut [f32],
    d_state: &mut [f32],
) {
    let [state, reset, update, candidate, hidden_candidate] = saved;
    #[cfg(feature = "burn")]
    {
        let rows = d_next.len() / width.max(1);
        if rows >= SPLIT_FROM_ROWS && crate::dense::has_helper() {
            let top = rows / 2;
            let (cells, gates) = (top * width, top * 3 * width);
            let (d_next_0, d_next_1) = d_next.split_at(cells);
            let (state_0, state_1) = state.split_at(cells);
            let (reset_0, reset_1) = reset.split_at(cells);
            let (update_0, update_1) = update.split_at(cells);
            let (candidate_0, candidate_1) = candidate.split_at(cells);
            let (hidden_candidate_0, hidden_candidate_1) = hidden_candidate.split_at(cells);
            let (d_input_0, d_input_1) = d_input_gates.split_at_mut(gates);
            let (d_hidden_0, d_hidden_1) = d_hidden_gates.split_at_mut(gates);
            let (d_state_0, d_state_1) = d_state.split_at_mut(cells);
            crate::dense::both(
                || {
                    gru_step_backward(
                        d_next_0,
                        state_0,
                        reset_0,
                        update_0,
                        candidate_0,
                        hidden_candidate_0,
                        width,
                        d_input_0,
                        d_hidden_0,
                        d_state_0,
                    );
                },
                || {
                    gru_step_backward(
                        d_next_1,
                        state_1,
                        reset_1,
                        update_1,
                        candidate_1,
                        hidden_candidate_1,
                        width,
                        d_input_1,
                        d_hidden_1,
                        d_state_1,
                    );
                },
            );
            return;
        }
    }
    gru_step_backward(
        d_next,
        state,
        reset,
        update,
        candidate,
        hidden_candidate,
        width,
        d_input_gates,
        d_hidden_gates,
        d_state,
    );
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
        gru_step_backward_split(
            d_next,
            [
                &gru.states[cells.clone()],
                &gru.reset[cells.clone()],
                &gru.update[cells.clone()],
                &gru.candidate[cells.clone()],
                &gru.hidden_candidate[cells],
            ],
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
            gru_step_split(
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
