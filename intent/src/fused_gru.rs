//! MINT-RVAE's GRU cell with its three gates side by side, in PyTorch's `nn.GRU` layout and
//! formula (reset r, update z, candidate n; the reset applied after the hidden product):
//!
//! r = σ(W_ir x + b_ir + W_hr h + b_hr), z = σ(W_iz x + b_iz + W_hz h + b_hz),
//! n = tanh(W_in x + b_in + r ⊙ (W_hn h + b_hn)), h' = (1 − z) ⊙ n + z ⊙ h.
//!
//! Why not burn's `Gru`: it runs six matrix products a step (an input and a hidden one per
//! gate) and writes every step's state into a sequence tensor with a slice assignment whose
//! backward pass copies the whole sequence again. Here a step is one hidden product
//! `[batch, H] × [H, 3H]`, and the input products of every step are done in one product
//! before the loop ([`FusedGru::input_gates`]): the profile of a MINT-RVAE epoch is matrix
//! products, so fewer and larger ones are what speeds it up (`hri-bench bench intent`).

use burn::module::Module;
use burn::nn::{Initializer, Linear, LinearConfig};
use burn::tensor::activation::{sigmoid, tanh};
use burn::tensor::{Device, Tensor};

/// A GRU cell with fused gates; inputs go through [`Self::input_gates`], then [`Self::step`].
#[derive(Module, Debug)]
pub(crate) struct FusedGru {
    /// W_i· and b_i· of the three gates, `[input, 3H]`.
    pub(crate) input: Linear,
    /// W_h· and b_h·, `[H, 3H]`.
    pub(crate) hidden: Linear,
}

/// `Linear(inputs → 3 · hidden)` initialised as PyTorch initialises `nn.GRU`: every weight and
/// bias from U(−1/√H, 1/√H).
pub(crate) fn gate_linear(inputs: usize, hidden: usize, bias: bool, device: &Device) -> Linear {
    let bound = 1.0 / (hidden as f64).sqrt();
    LinearConfig::new(inputs, 3 * hidden)
        .with_bias(bias)
        .with_initializer(Initializer::Uniform {
            min: -bound,
            max: bound,
        })
        .init(device)
}

impl FusedGru {
    /// A cell reading `inputs` values with a state of `hidden`.
    pub(crate) fn new(inputs: usize, hidden: usize, device: &Device) -> Self {
        Self {
            input: gate_linear(inputs, hidden, true, device),
            hidden: gate_linear(hidden, hidden, true, device),
        }
    }

    /// State width H.
    pub(crate) fn state_width(&self) -> usize {
        self.hidden.weight.val().dims()[0]
    }

    /// W_i x + b_i of the three gates for rows of inputs `[rows, input]` → `[rows, 3H]`: call it
    /// once on every step's inputs stacked.
    pub(crate) fn input_gates(&self, inputs: Tensor<2>) -> Tensor<2> {
        self.input.forward(inputs)
    }

    /// One step from the input gates `[batch, 3H]` (of [`Self::input_gates`], plus anything
    /// else added to them) and the state `[batch, H]` to the next state.
    pub(crate) fn step(&self, input_gates: Tensor<2>, state: Tensor<2>) -> Tensor<2> {
        let width = self.state_width();
        let hidden_gates = self.hidden.forward(state.clone());
        let reset_update = sigmoid(
            input_gates.clone().narrow(1, 0, 2 * width)
                + hidden_gates.clone().narrow(1, 0, 2 * width),
        );
        let reset = reset_update.clone().narrow(1, 0, width);
        let update = reset_update.narrow(1, width, width);
        let candidate = tanh(
            input_gates.narrow(1, 2 * width, width)
                + reset * hidden_gates.narrow(1, 2 * width, width),
        );
        // (1 − z) n + z h, written with one product.
        candidate.clone() + update * (state - candidate)
    }

    /// The last state after reading `inputs` `[batch, steps, input]` from a zero state.
    #[cfg(feature = "reference-engines")]
    pub(crate) fn last_state(&self, inputs: Tensor<3>) -> Tensor<2> {
        let [batch, steps, width] = inputs.dims();
        let state_width = self.state_width();
        let gates = self
            .input_gates(inputs.reshape([batch * steps, width]))
            .reshape([batch, steps, 3 * state_width]);
        let mut state = Tensor::zeros([batch, state_width], &gates.device());
        for step in 0..steps {
            state = self.step(gates.clone().narrow(1, step, 1).squeeze_dim::<2>(1), state);
        }
        state
    }
}

#[cfg(test)]
mod tests {
    use burn::tensor::TensorData;

    use super::*;

    fn values(t: Tensor<2>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().expect("f32 tensor")
    }

    /// The cell against the GRU formula written out by hand for one unit, one input.
    #[test]
    fn a_step_follows_the_gru_formula() {
        let device = Device::flex();
        let mut cell = FusedGru::new(1, 1, &device);
        // Gate order r, z, n: input weights 0.5, −1, 2 with biases 0.1, 0.2, 0.3; hidden
        // weights 1, 0.5, −0.5 with biases 0, 0.1, 0.2.
        let set = |linear: &mut Linear, weights: [f32; 3], bias: [f32; 3]| {
            linear.weight = burn::module::Param::from_tensor(Tensor::from_data(
                TensorData::new(weights.to_vec(), [1, 3]),
                &device,
            ));
            linear.bias = Some(burn::module::Param::from_tensor(Tensor::from_data(
                TensorData::new(bias.to_vec(), [3]),
                &device,
            )));
        };
        set(&mut cell.input, [0.5, -1.0, 2.0], [0.1, 0.2, 0.3]);
        set(&mut cell.hidden, [1.0, 0.5, -0.5], [0.0, 0.1, 0.2]);
        let (x, h) = (0.8f64, -0.4f64);
        let sig = |v: f64| 1.0 / (1.0 + (-v).exp());
        let r = sig(0.5 * x + 0.1 + h);
        let z = sig(-x + 0.2 + 0.5 * h + 0.1);
        let n = (2.0 * x + 0.3 + r * (-0.5 * h + 0.2)).tanh();
        let expected = (1.0 - z) * n + z * h;
        let input = Tensor::from_data(TensorData::new(vec![x as f32], [1, 1]), &device);
        let state = Tensor::from_data(TensorData::new(vec![h as f32], [1, 1]), &device);
        let next = values(cell.step(cell.input_gates(input), state))[0];
        assert!(
            (f64::from(next) - expected).abs() < 1e-6,
            "{next} vs {expected}"
        );
    }

    /// Batching the input products over the steps gives the states of stepping one by one.
    #[test]
    fn last_state_equals_stepping_each_input() {
        let device = Device::flex();
        device.seed(3);
        let cell = FusedGru::new(4, 6, &device);
        let inputs = Tensor::<3>::random(
            [2, 5, 4],
            burn::tensor::Distribution::Normal(0.0, 1.0),
            &device,
        );
        let mut state = Tensor::zeros([2, 6], &device);
        for step in 0..5 {
            let x = inputs.clone().narrow(1, step, 1).squeeze_dim::<2>(1);
            state = cell.step(cell.input_gates(x), state);
        }
        let batched = values(cell.last_state(inputs));
        for (a, b) in batched.iter().zip(values(state)) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
    }
}
