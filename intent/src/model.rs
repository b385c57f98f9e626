//! The paper's intent backbones (§IV-A): single-layer GRU (trained and run by hand,
//! `gru_backbone`) and, on burn's pure-Rust CPU backend (the `burn` feature), LSTM with a
//! linear head and a compact Transformer encoder (learnable positional embedding,
//! one block, 4 heads, LayerNorm + linear head). Each maps a window `[batch, T, inputs]` to a
//! per-frame logit `[batch, T]`; the Transformer attends causally so that frame t sees frames
//! ≤ t only, like the recurrent models — the last frame's output is what a live detector uses.

#[cfg(feature = "burn")]
use burn::module::{Module, Param};
#[cfg(feature = "burn")]
use burn::nn::attention::generate_autoregressive_mask;
#[cfg(feature = "burn")]
use burn::nn::transformer::{
    TransformerEncoder, TransformerEncoderConfig, TransformerEncoderInput,
};
#[cfg(feature = "reference-engines")]
use burn::nn::{Gru, GruConfig};
#[cfg(feature = "burn")]
use burn::nn::{LayerNorm, LayerNormConfig, Linear, LinearConfig, Lstm, LstmConfig};
#[cfg(feature = "burn")]
use burn::tensor::{Device, Distribution, Tensor};
use serde::{Deserialize, Serialize};

use crate::error::{IntentError, Result};
use crate::features::{InputVariant, WINDOW};

/// The three backbones of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Architecture {
    /// Single-layer GRU + linear head.
    Gru,
    /// Single-layer LSTM + linear head.
    Lstm,
    /// One Transformer encoder block, 4 heads, learnable positions, LayerNorm + linear head.
    Transformer,
}

/// What a model is: enough to rebuild it before loading weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// Backbone.
    pub architecture: Architecture,
    /// Which features it reads.
    pub input: InputVariant,
    /// Hidden size (GRU/LSTM state, Transformer model width).
    pub hidden: usize,
    /// Window length T.
    pub window: usize,
    /// Attention heads (Transformer only).
    pub heads: usize,
    /// Dropout in the Transformer block.
    pub dropout: f64,
}

impl ModelConfig {
    /// The paper's sizes (§IV-A): pose-only 256, emotion-only 16, pose+emotion 96 for GRU/LSTM
    /// and 256 for the Transformer; T = 15; 4 heads.
    #[must_use]
    pub fn paper(architecture: Architecture, input: InputVariant) -> Self {
        let hidden = match (input, architecture) {
            (InputVariant::Pose, _) => 256,
            (InputVariant::Emotion, _) => 16,
            (InputVariant::Multimodal, Architecture::Transformer) => 256,
            (InputVariant::Multimodal, _) => 96,
        };
        Self {
            architecture,
            input,
            hidden,
            window: WINDOW,
            heads: 4,
            dropout: 0.1,
        }
    }

    /// Checks sizes.
    pub fn validate(&self) -> Result<()> {
        let bad = |reason: String| IntentError::InvalidArgument {
            what: "model config",
            reason,
        };
        if self.hidden == 0 || self.window == 0 {
            return Err(bad("hidden and window must be positive".to_owned()));
        }
        if self.architecture == Architecture::Transformer
            && (self.heads == 0 || !self.hidden.is_multiple_of(self.heads))
        {
            return Err(bad(format!(
                "hidden {} must be a multiple of heads {}",
                self.hidden, self.heads
            )));
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return Err(bad(format!("dropout {} must be in [0, 1)", self.dropout)));
        }
        Ok(())
    }

    /// Builds the network with fresh weights on `device` (burn's; the GRU trains on its
    /// hand-written pass, and this builds burn's `Gru`, the reference its tests compare with).
    #[cfg(feature = "burn")]
    pub fn init(&self, device: &Device) -> Result<IntentNet> {
        self.validate()?;
        let inputs = self.input.dim();
        #[cfg(feature = "reference-engines")]
        let gru: Option<Gru> = (self.architecture == Architecture::Gru)
            .then(|| GruConfig::new(inputs, self.hidden, true).init(device));
        #[cfg(not(feature = "reference-engines"))]
        if self.architecture == Architecture::Gru {
            return Err(crate::reference_only("burn's GRU"));
        }
        let lstm = (self.architecture == Architecture::Lstm)
            .then(|| LstmConfig::new(inputs, self.hidden, true).init(device));
        let transformer =
            (self.architecture == Architecture::Transformer).then(|| TransformerBackbone {
                project: LinearConfig::new(inputs, self.hidden).init(device),
                positions: Param::from_tensor(Tensor::random(
                    [self.window, self.hidden],
                    Distribution::Normal(0.0, 0.02),
                    device,
                )),
                encoder: TransformerEncoderConfig::new(self.hidden, 2 * self.hidden, self.heads, 1)
                    .with_dropout(self.dropout)
                    .init(device),
                norm: LayerNormConfig::new(self.hidden).init(device),
            });
        Ok(IntentNet {
            #[cfg(feature = "reference-engines")]
            gru,
            lstm,
            transformer,
            head: LinearConfig::new(self.hidden, 1).init(device),
        })
    }
}

/// The Transformer's parts.
#[cfg(feature = "burn")]
#[derive(Module, Debug)]
pub struct TransformerBackbone {
    project: Linear,
    positions: Param<Tensor<2>>,
    encoder: TransformerEncoder,
    norm: LayerNorm,
}

/// One of the three backbones with its per-frame linear head, on burn.
#[cfg(feature = "burn")]
#[derive(Module, Debug)]
pub struct IntentNet {
    /// burn's GRU: the reference the hand-written pass is tested against, not a product engine.
    #[cfg(feature = "reference-engines")]
    gru: Option<Gru>,
    lstm: Option<Lstm>,
    transformer: Option<TransformerBackbone>,
    head: Linear,
}

#[cfg(feature = "burn")]
impl IntentNet {
    /// Per-frame logits `[batch, T]` of windows `[batch, T, inputs]` (T ≤ the configured
    /// window for the Transformer).
    #[must_use]
    pub fn forward(&self, windows: Tensor<3>) -> Tensor<2> {
        #[cfg(feature = "reference-engines")]
        if let Some(gru) = &self.gru {
            return self
                .head
                .forward(gru.forward(windows, None))
                .squeeze_dim::<2>(2);
        }
        let hidden = if let Some(lstm) = &self.lstm {
            lstm.forward(windows, None).0
        } else if let Some(t) = &self.transformer {
            let [batch, length, _] = windows.dims();
            let device = windows.device();
            let positions = t.positions.val().narrow(0, 0, length).unsqueeze_dim::<3>(0);
            let x = t.project.forward(windows) + positions;
            let mask = generate_autoregressive_mask(batch, length, &device);
            let x = t
                .encoder
                .forward(TransformerEncoderInput::new(x).mask_attn(mask));
            t.norm.forward(x)
        } else {
            // Unreachable for nets built by `ModelConfig::init`; a zero state keeps this total.
            let [batch, length, _] = windows.dims();
            let [hidden, _] = self.head.weight.dims();
            Tensor::zeros([batch, length, hidden], &windows.device())
        };
        self.head.forward(hidden).squeeze_dim::<2>(2)
    }
}
