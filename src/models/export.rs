//! `hri-bench intent export`: a GRU intent model folder as one ONNX file in the bench's
//! intent contract (input `[batch, 15, 58]` raw features, output `[batch, 15]` per-frame
//! probability, see [`crate::running::onnx_intent`]), the z-normalisation inside the graph.
//! Any ONNX Runtime then runs the default model: Python's (`clients/python`), the intent
//! node's with `--model FILE.onnx`, a team's own.
//!
//! The graph: `Sub` and `Div` by the model's statistics (mean 0 and std 1 on the columns it
//! leaves alone, so they pass unchanged), a `Gather` of the columns the input variant reads,
//! ONNX's `GRU` with `linear_before_reset = 1` (PyTorch's and the hand-written pass's formula,
//! [`hri_intent::GruWeights`]), the linear head and a `Sigmoid`.

use std::path::Path;

use hri_intent::features::{FEATURE_DIM, InputVariant, POSE_DIM, WINDOW};
use hri_intent::{GruWeights, IntentStream, TrainedModel};
use hri_perception::onnx_writer::{
    Proto, int_attribute, int64_tensor, ints_attribute, model, node, tensor, tensor_attribute,
    value_info,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::{Context, Error, Result};
use crate::running::onnx_intent::{OnnxIntent, OnnxStream};

/// ONNX's gate order z, r, h as indices into [`GruWeights::gates`] (r, z, n).
const ONNX_GATE_ORDER: [usize; 3] = [1, 0, 2];

/// The largest difference between the exported graph and the model that an export accepts
/// (f32 rounding of two implementations of the same formula is about 1e-7).
pub const EXPORT_TOLERANCE: f64 = 1e-5;

/// What [`export`] wrote and checked.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportCheck {
    /// Frames compared between ONNX Runtime and the model.
    pub frames: usize,
    /// The largest probability difference on them.
    pub max_difference: f64,
}

/// The ONNX bytes of a GRU model; an error for the LSTM and the Transformer.
pub fn gru_onnx(trained: &TrainedModel) -> Result<Vec<u8>> {
    let Some(weights) = trained.gru_weights() else {
        return Err(Error::invalid(
            "intent export",
            format!(
                "the model is a {:?}; export writes GRU models (the paper's default backbone)",
                trained.config.architecture
            ),
        ));
    };
    Ok(graph(&weights, trained))
}

/// The graph of `weights` with `trained`'s statistics and input variant.
fn graph(weights: &GruWeights, trained: &TrainedModel) -> Vec<u8> {
    let (inputs, hidden) = (weights.inputs, weights.hidden);
    let mut mean = [0.0f32; FEATURE_DIM];
    let mut std = [1.0f32; FEATURE_DIM];
    for &(column, m, s) in &trained.normalizer.columns {
        if column < FEATURE_DIM {
            mean[column] = m;
            std[column] = s;
        }
    }
    let selected: Vec<i64> = match trained.config.input {
        InputVariant::Pose => (0..POSE_DIM as i64).collect(),
        InputVariant::Emotion => (POSE_DIM as i64..FEATURE_DIM as i64).collect(),
        InputVariant::Multimodal => (0..FEATURE_DIM as i64).collect(),
    };
    let (w, r, b) = onnx_gru_tensors(weights);
    let h = hidden as u64;
    let mut nodes = vec![
        constant("mean", &[FEATURE_DIM as u64], &mean),
        constant("std", &[FEATURE_DIM as u64], &std),
        node("Sub", &["features", "mean"], &["centred"], vec![]),
        node("Div", &["centred", "std"], &["normalised"], vec![]),
        int_constant("columns", &[selected.len() as u64], &selected),
        node(
            "Gather",
            &["normalised", "columns"],
            &["selected"],
            vec![int_attribute("axis", 2)],
        ),
        // ONNX's GRU reads [sequence, batch, inputs].
        node(
            "Transpose",
            &["selected"],
            &["steps"],
            vec![ints_attribute("perm", &[1, 0, 2])],
        ),
        constant("W", &[1, 3 * h, inputs as u64], &w),
        constant("R", &[1, 3 * h, h], &r),
        constant("B", &[1, 6 * h], &b),
        node(
            "GRU",
            &["steps", "W", "R", "B"],
            &["states"],
            vec![
                int_attribute("hidden_size", hidden as i64),
                int_attribute("linear_before_reset", 1),
            ],
        ),
        int_constant("direction_axis", &[1], &[1]),
        node(
            "Squeeze",
            &["states", "direction_axis"],
            &["hidden"],
            vec![],
        ),
        constant("head_weight", &[h, 1], &weights.head_weight),
        constant("head_bias", &[1], &[weights.head_bias]),
        node("MatMul", &["hidden", "head_weight"], &["weighted"], vec![]),
        node("Add", &["weighted", "head_bias"], &["logits"], vec![]),
        node("Sigmoid", &["logits"], &["step_probability"], vec![]),
        int_constant("output_axis", &[1], &[2]),
        node(
            "Squeeze",
            &["step_probability", "output_axis"],
            &["per_step"],
            vec![],
        ),
    ];
    nodes.push(node(
        "Transpose",
        &["per_step"],
        &["probability"],
        vec![ints_attribute("perm", &[1, 0])],
    ));
    model(
        nodes,
        vec![value_info(
            "features",
            &[0, WINDOW as u64, FEATURE_DIM as u64],
        )],
        vec![value_info("probability", &[0, WINDOW as u64])],
    )
}

/// A `Constant` node whose output is named as its tensor `value`.
fn constant_node(name: &str, value: Proto) -> Proto {
    node(
        "Constant",
        &[],
        &[name],
        vec![tensor_attribute("value", value)],
    )
}

/// A `Constant` node of a float tensor.
fn constant(name: &str, dims: &[u64], values: &[f32]) -> Proto {
    constant_node(name, tensor(name, dims, values))
}

/// A `Constant` node of an int64 tensor.
fn int_constant(name: &str, dims: &[u64], values: &[i64]) -> Proto {
    constant_node(name, int64_tensor(name, dims, values))
}

/// W `[1, 3H, inputs]`, R `[1, 3H, H]` and B `[1, 6H]` in ONNX's gate order and row-vector
/// convention (each gate's matrix transposed from burn's `[inputs, hidden]`).
fn onnx_gru_tensors(weights: &GruWeights) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let (inputs, hidden) = (weights.inputs, weights.hidden);
    let transposed = |matrix: &[f32], rows: usize| -> Vec<f32> {
        (0..hidden)
            .flat_map(|j| (0..rows).map(move |i| matrix[i * hidden + j]))
            .collect()
    };
    let mut w = Vec::with_capacity(3 * hidden * inputs);
    let mut r = Vec::with_capacity(3 * hidden * hidden);
    let mut input_biases = Vec::with_capacity(3 * hidden);
    let mut hidden_biases = Vec::with_capacity(3 * hidden);
    for gate in ONNX_GATE_ORDER.map(|g| &weights.gates[g]) {
        w.extend(transposed(&gate.input_weight, inputs));
        r.extend(transposed(&gate.hidden_weight, hidden));
        input_biases.extend_from_slice(&gate.input_bias);
        hidden_biases.extend_from_slice(&gate.hidden_bias);
    }
    input_biases.extend(hidden_biases);
    (w, r, input_biases)
}

/// Exports the model folder `model_dir` to `out` and checks the file: ONNX Runtime's
/// probabilities for a seeded track of plausible features against the model's own, frame by
/// frame; an error when they differ by more than [`EXPORT_TOLERANCE`].
pub fn export(model_dir: &Path, out: &Path) -> Result<ExportCheck> {
    let trained = TrainedModel::load(model_dir)
        .with_context(|| format!("intent model {}", model_dir.display()))?;
    crate::error::write(out, gru_onnx(&trained)?)?;
    let check = compare(&trained, out)?;
    if check.max_difference > EXPORT_TOLERANCE {
        return Err(Error::bad_file(
            out,
            format!(
                "the exported graph's probabilities differ from the model's by up to {:.2e} (more than {EXPORT_TOLERANCE:.0e})",
                check.max_difference
            ),
        ));
    }
    Ok(check)
}

/// Runs the exported file and the model on the same seeded track, as the intent node feeds
/// them, and returns the largest difference over the frames with a full window.
pub fn compare(trained: &TrainedModel, onnx: &Path) -> Result<ExportCheck> {
    let mut exported = OnnxIntent::load(onnx)?;
    let mut onnx_stream = OnnxStream::default();
    let mut stream = IntentStream::new(trained);
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let mut max_difference = 0.0f64;
    let mut frames = 0;
    let mut features = [0.0f32; FEATURE_DIM];
    for frame in 0..4 * WINDOW {
        // A slowly drifting pose (box-normalised coordinates in [0, 1], confidences) and an
        // emotion vector summing to one.
        for (k, value) in features[..POSE_DIM].iter_mut().enumerate() {
            let drift: f32 = rng.random_range(-0.05..0.05);
            *value = if k % 3 == 2 {
                rng.random_range(0.0..1.0)
            } else {
                (*value + drift).clamp(0.0, 1.0)
            };
        }
        let mut emotion: Vec<f32> = (POSE_DIM..FEATURE_DIM)
            .map(|_| rng.random_range(0.01..1.0))
            .collect();
        let sum: f32 = emotion.iter().sum();
        emotion.iter_mut().for_each(|e| *e /= sum);
        features[POSE_DIM..].copy_from_slice(&emotion);
        let expected = f64::from(stream.push(trained, &features)?);
        let got = onnx_stream.push(&mut exported, &features, [0.0; 4])?;
        if frame + 1 >= WINDOW {
            frames += 1;
            max_difference = max_difference.max((expected - got).abs());
        }
    }
    Ok(ExportCheck {
        frames,
        max_difference,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// The pinned default model, exported, gives the model's own probabilities through ONNX
    /// Runtime; a wrong gate order (a plausible exporter bug) would not.
    #[test]
    fn the_exported_default_model_runs_as_the_model_does() {
        let dir = std::env::temp_dir().join(format!("export-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let model_dir = crate::models::default_model::resolve(None).unwrap();
        let out = dir.join("default.onnx");
        let check = export(&model_dir, &out).unwrap();
        assert_eq!(check.frames, 3 * WINDOW + 1);
        assert!(check.max_difference <= EXPORT_TOLERANCE, "{check:?}");

        // The same weights with r and z swapped, a plausible exporter bug: the check sees it.
        let trained = TrainedModel::load(&model_dir).unwrap();
        let mut swapped = trained.gru_weights().unwrap();
        swapped.gates.swap(0, 1);
        let wrong = dir.join("swapped.onnx");
        std::fs::write(&wrong, graph(&swapped, &trained)).unwrap();
        let check = compare(&trained, &wrong).unwrap();
        assert!(check.max_difference > 1e-3, "{check:?}");
    }
}
