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

#[cfg(all(test, target_arch = "x86_64"))]
use crate::dense::{Avx2Build, Avx512Build, Build};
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
///
/// Where the level in use ([`crate::dense::simd`]) has AVX2 and FMA or AVX-512, the gates run
/// in that build with [`exp_below_88`], libm's `expf` written out so that it vectorises; a row
/// with an argument it does not cover runs again through libm. The same bits either way.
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
    macro_rules! rows {
        ($vector_exp:expr) => {
            gru_step_rows(
                $vector_exp,
                input_gates,
                hidden_gates,
                state,
                width,
                [reset, update, candidate, hidden_candidate, next],
            )
        };
    }
    crate::dense::return_from_vector_build!(rows!(true));
    rows!(false);
}

/// [`gru_step`]'s loops, inlined into each build; `vector_exp` takes [`exp_below_88`] where it
/// covers every argument of a row (it needs FMA to be fast and `expf`'s bits to be libm's).
#[inline(always)]
fn gru_step_rows(
    vector_exp: bool,
    input_gates: &[f32],
    hidden_gates: &[f32],
    state: &[f32],
    width: usize,
    [reset, update, candidate, hidden_candidate, next]: [&mut [f32]; 5],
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
        if vector_exp {
            // sigmoid and tanh as below, each exp through `exp_below_88`; `outside` notes an
            // argument it does not cover, and then the row is done again through libm.
            let mut outside = false;
            for j in 0..width {
                let reset_argument = -(gi[j] + gh[j]);
                let update_argument = -(gi[width + j] + gh[width + j]);
                let rr = 1.0 / (1.0 + exp_below_88(reset_argument));
                let zz = 1.0 / (1.0 + exp_below_88(update_argument));
                let hn = gh[2 * width + j];
                let x = gi[2 * width + j] + rr * hn;
                let candidate_argument = -2.0 * x.abs();
                let e = exp_below_88(candidate_argument);
                let nn = ((1.0 - e) / (1.0 + e)).copysign(x);
                outside |= !exp_covers(reset_argument)
                    | !exp_covers(update_argument)
                    | !exp_covers(candidate_argument);
                r[j] = rr;
                z[j] = zz;
                n[j] = nn;
                ghn[j] = hn;
                out[j] = nn + zz * (h[j] - nn);
            }
            if !outside {
                continue;
            }
        }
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

/// 2^(i/32) for i in 0..32 as f64 bits, each less i << 47, so that adding k << 47 for
/// k ≡ i (mod 32) gives 2^(k/32): the table of glibc's `expf` (ARM's optimized-routines
/// algorithm, glibc 2.28 and later), as this machine's libm holds it.
const EXP2_TABLE: [u64; 32] = [
    0x3ff0000000000000,
    0x3fefd9b0d3158574,
    0x3fefb5586cf9890f,
    0x3fef9301d0125b51,
    0x3fef72b83c7d517b,
    0x3fef54873168b9aa,
    0x3fef387a6e756238,
    0x3fef1e9df51fdee1,
    0x3fef06fe0a31b715,
    0x3feef1a7373aa9cb,
    0x3feedea64c123422,
    0x3feece086061892d,
    0x3feebfdad5362a27,
    0x3feeb42b569d4f82,
    0x3feeab07dd485429,
    0x3feea47eb03a5585,
    0x3feea09e667f3bcd,
    0x3fee9f75e8ec5f74,
    0x3feea11473eb0187,
    0x3feea589994cce13,
    0x3feeace5422aa0db,
    0x3feeb737b0cdc5e5,
    0x3feec49182a3f090,
    0x3feed503b23e255d,
    0x3feee89f995ad3ad,
    0x3feeff76f2fb5e47,
    0x3fef199bdd85529c,
    0x3fef3720dcef9069,
    0x3fef5818dcfba487,
    0x3fef7c97337b9b5f,
    0x3fefa4afa2a490da,
    0x3fefd0765b6e4540,
];

/// Whether [`exp_below_88`] covers `x`: |x| < 88 (f32's top 12 bits below glibc's cut), which
/// leaves out infinities and NaN too.
#[inline(always)]
pub(crate) fn exp_covers(x: f32) -> bool {
    (x.to_bits() >> 20) & 0x7ff < 0x42b
}

/// e^x for |x| < 88 ([`exp_covers`]) with the bits of glibc's `expf` on a CPU with FMA
/// (`__expf_fma`, which libm picks there): x·32/ln 2 = k + r, e^x = 2^(k/32)·2^(r/32), the
/// first from a table and the second a cubic, in f64, each step the operation (fused or not)
/// that `__expf_fma` takes. Plain arithmetic, so it vectorises where libm's call does not;
/// `mul_add` is one instruction only in a build with FMA. Outside |x| < 88 glibc takes other
/// paths (overflow, underflow, NaN), so callers check [`exp_covers`] and use libm there.
#[inline(always)]
pub(crate) fn exp_below_88(x: f32) -> f32 {
    const THIRTY_TWO_OVER_LN_2: f64 = f64::from_bits(0x4047_1547_652b_82fe);
    // 1.5 · 2^52: adding it rounds to an integer, left in the low bits.
    const ROUNDING_SHIFT: f64 = f64::from_bits(0x4338_0000_0000_0000);
    const C0: f64 = f64::from_bits(0x3ebc_6af8_4b91_2394);
    const C1: f64 = f64::from_bits(0x3f2e_bfce_50fa_c4f3);
    const C2: f64 = f64::from_bits(0x3f96_2e42_ff0c_52d6);
    let xd = f64::from(x);
    let shifted = THIRTY_TWO_OVER_LN_2.mul_add(xd, ROUNDING_SHIFT);
    let k = shifted.to_bits();
    let kd = shifted - ROUNDING_SHIFT;
    let r = THIRTY_TWO_OVER_LN_2.mul_add(xd, -kd);
    let scale = f64::from_bits(EXP2_TABLE[(k & 31) as usize].wrapping_add(k << 47));
    let z = r.mul_add(C0, C1);
    let r2 = r * r;
    let y = r.mul_add(C2, 1.0);
    let y = z.mul_add(r2, y);
    (y * scale) as f32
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
/// hidden product is added by the caller). In the build of the level in use, as [`gru_step`].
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
    macro_rules! rows {
        () => {
            gru_step_backward_rows(
                d_next,
                [state, reset, update, candidate, hidden_candidate],
                width,
                d_input_gates,
                d_hidden_gates,
                d_state,
            )
        };
    }
    crate::dense::return_from_vector_build!(rows!());
    rows!();
}

/// [`gru_step_backward`]'s loops, inlined into each build.
#[inline(always)]
fn gru_step_backward_rows(
    d_next: &[f32],
    [state, reset, update, candidate, hidden_candidate]: [&[f32]; 5],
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
        let (dgi_reset, dgi) = dgi.split_at_mut(width);
        let (dgi_update, dgi_candidate) = dgi.split_at_mut(width);
        let (dgh_reset, dgh) = dgh.split_at_mut(width);
        let (dgh_update, dgh_candidate) = dgh.split_at_mut(width);
        let (dgi_candidate, dgh_candidate) =
            (&mut dgi_candidate[..width], &mut dgh_candidate[..width]);
        // Sixteen cells at a time, read into arrays, computed, then stored: with seven slices
        // written and six read, the compiler does not vectorise a loop over the slices
        // themselves (too many overlaps to rule out), but it does over arrays it holds.
        let whole = width / CELL_LANES;
        {
            let [dh, h, r, z, n, ghn] =
                [dh, h, r, z, n, ghn].map(|v| v.as_chunks::<CELL_LANES>().0);
            let dprev = dprev.as_chunks_mut::<CELL_LANES>().0;
            let dgi_reset = dgi_reset.as_chunks_mut::<CELL_LANES>().0;
            let dgi_update = dgi_update.as_chunks_mut::<CELL_LANES>().0;
            let dgi_candidate = dgi_candidate.as_chunks_mut::<CELL_LANES>().0;
            let dgh_reset = dgh_reset.as_chunks_mut::<CELL_LANES>().0;
            let dgh_update = dgh_update.as_chunks_mut::<CELL_LANES>().0;
            let dgh_candidate = dgh_candidate.as_chunks_mut::<CELL_LANES>().0;
            for c in 0..whole {
                let (dh, h, r, z, n, ghn) = (dh[c], h[c], r[c], z[c], n[c], ghn[c]);
                let mut out = [[0.0f32; CELL_LANES]; 5];
                for l in 0..CELL_LANES {
                    let cell = backward_cell(dh[l], h[l], r[l], z[l], n[l], ghn[l]);
                    for (o, v) in out.iter_mut().zip(cell) {
                        o[l] = v;
                    }
                }
                let [
                    d_state,
                    d_reset_in,
                    d_update_in,
                    d_candidate_in,
                    d_candidate_hidden,
                ] = out;
                dprev[c] = d_state;
                dgi_reset[c] = d_reset_in;
                dgi_update[c] = d_update_in;
                dgi_candidate[c] = d_candidate_in;
                dgh_reset[c] = d_reset_in;
                dgh_update[c] = d_update_in;
                dgh_candidate[c] = d_candidate_hidden;
            }
        }
        for j in whole * CELL_LANES..width {
            let [
                d_state,
                d_reset_in,
                d_update_in,
                d_candidate_in,
                d_candidate_hidden,
            ] = backward_cell(dh[j], h[j], r[j], z[j], n[j], ghn[j]);
            dprev[j] = d_state;
            dgi_reset[j] = d_reset_in;
            dgi_update[j] = d_update_in;
            dgi_candidate[j] = d_candidate_in;
            dgh_reset[j] = d_reset_in;
            dgh_update[j] = d_update_in;
            dgh_candidate[j] = d_candidate_hidden;
        }
    }
}

/// Cells of a row that [`gru_step_backward`] computes together: one AVX-512 register of f32.
const CELL_LANES: usize = 16;

/// One cell of [`gru_step_backward`]: from dL/dh' and the saved h, r, z, n and W_hn h + b_hn to
/// z ⊙ dh' (h's direct part), the reset, update and candidate gates' input gradients, and the
/// candidate's hidden-gate gradient (times r).
#[inline(always)]
fn backward_cell(dh: f32, h: f32, r: f32, z: f32, n: f32, ghn: f32) -> [f32; 5] {
    let d_candidate = dh * (1.0 - z);
    let d_update = dh * (h - n);
    let d_state = dh * z;
    let d_candidate_in = d_candidate * (1.0 - n * n);
    let d_reset = d_candidate_in * ghn;
    let d_reset_in = d_reset * r * (1.0 - r);
    let d_update_in = d_update * z * (1.0 - z);
    [
        d_state,
        d_reset_in,
        d_update_in,
        d_candidate_in,
        d_candidate_in * r,
    ]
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Checks `exp_below_88` against libm on every `step`-th f32 bit pattern it covers, in a
    /// build with FMA (where libm's `expf` is glibc's `__expf_fma`); false where the CPU has no
    /// FMA, which the written-out exp is never used without.
    fn exp_matches_libm_every(step: usize) -> bool {
        #[cfg(target_arch = "x86_64")]
        if let Some(build) = Avx2Build::new() {
            let mut checked = 0u64;
            build.run(|| {
                for bits in (0..=u32::MAX).step_by(step) {
                    let x = f32::from_bits(bits);
                    if exp_covers(x) {
                        assert_eq!(
                            exp_below_88(x).to_bits(),
                            x.exp().to_bits(),
                            "e^{x:e}: {} against libm's {}",
                            exp_below_88(x),
                            x.exp()
                        );
                        checked += 1;
                    }
                }
            });
            assert!(checked > (1u64 << 31) / step as u64, "{checked} values");
            return true;
        }
        false
    }

    /// The written-out exp gives libm's bits: every 97th f32 it covers. A check of this
    /// host's libm (glibc's `__expf_fma`), not of our code, so not a test that fails on
    /// another libm: `cargo test -p hri-intent --lib -- --ignored exp` (ARCHITECTURE.md,
    /// "Checks of the host").
    #[test]
    #[ignore = "a check of the host's libm: cargo test -p hri-intent --lib -- --ignored exp"]
    fn the_written_out_exp_gives_libm_bits() {
        if !exp_matches_libm_every(97) {
            eprintln!("no FMA on this CPU: the written-out exp is not used here");
        }
    }

    /// The same over every f32 it covers (about 2.2 billion; some tens of seconds):
    /// `cargo test -p hri-intent --lib -- --ignored every_f32`.
    #[test]
    #[ignore = "a check of the host's libm over every f32, some tens of seconds"]
    fn the_written_out_exp_gives_libm_bits_for_every_f32() {
        assert!(exp_matches_libm_every(1), "no FMA on this CPU");
    }

    /// A GRU step's rows through the written-out exp (with arguments past its range in some
    /// rows, which then go through libm) give the bits of the rows through libm: a check of
    /// the host's libm, like the one above.
    #[cfg(target_arch = "x86_64")]
    #[test]
    #[ignore = "a check of the host's libm: cargo test -p hri-intent --lib -- --ignored exp"]
    fn both_exps_give_a_step_the_same_bits() {
        if Avx2Build::new().is_none() {
            return;
        }
        let (rows, width) = (9, 40);
        let value = |i: usize, spread: f32| {
            let u = (i as u32).wrapping_mul(2_654_435_761) >> 8;
            (u as f32 / (1u32 << 24) as f32 - 0.5) * spread
        };
        let mut input_gates: Vec<f32> = (0..rows * 3 * width).map(|i| value(i, 12.0)).collect();
        let hidden_gates: Vec<f32> = (0..rows * 3 * width).map(|i| value(i + 7, 6.0)).collect();
        let state: Vec<f32> = (0..rows * width).map(|i| value(i + 3, 2.0)).collect();
        // Rows 2 and 5 have an argument past 88, row 7 a NaN.
        input_gates[2 * 3 * width + 5] = 150.0;
        input_gates[5 * 3 * width + 2 * width + 1] = -95.0;
        input_gates[7 * 3 * width + width + 3] = f32::NAN;
        let run = |vector_exp: bool| {
            let mut out = vec![vec![0.0f32; rows * width]; 5];
            let [a, b, c, d, e] = &mut out[..] else {
                unreachable!()
            };
            let written = [
                a.as_mut_slice(),
                b.as_mut_slice(),
                c.as_mut_slice(),
                d.as_mut_slice(),
                e.as_mut_slice(),
            ];
            let (gates, hidden, state) = (&input_gates[..], &hidden_gates[..], &state[..]);
            match (vector_exp, Avx512Build::new(), Avx2Build::new()) {
                (true, Some(build), _) => {
                    build.run(|| gru_step_rows(true, gates, hidden, state, width, written));
                }
                (true, None, Some(build)) => {
                    build.run(|| gru_step_rows(true, gates, hidden, state, width, written));
                }
                _ => gru_step_rows(false, gates, hidden, state, width, written),
            }
            out
        };
        let bits = |buffers: Vec<Vec<f32>>| -> Vec<u32> {
            buffers.concat().iter().map(|v| v.to_bits()).collect()
        };
        assert_eq!(bits(run(true)), bits(run(false)));
    }
}
