//! MINT-RVAE's sizes and loss weights (§III-B), shared by the network (`rvae`) and its
//! hand-written training pass (`rvae_backprop`), which both read them and neither owns.

use serde::{Deserialize, Serialize};

use crate::error::{IntentError, Result};
use crate::features::{FEATURE_DIM, WINDOW};

/// Values per MINT-RVAE frame: the 58 features and the label (the paper's D = 59).
pub const FRAME_DIM: usize = FEATURE_DIM + 1;

/// Sizes of the network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RvaeConfig {
    /// Window length T (paper: 15).
    pub window: usize,
    /// Widths of the per-frame encoder MLP (paper: 256, 128, 64).
    pub mlp: Vec<usize>,
    /// Encoder GRU state (not stated in the paper; 128).
    pub encoder_hidden: usize,
    /// Latent size (paper: 32).
    pub latent: usize,
    /// Decoder GRU state (not stated; 128).
    pub decoder_hidden: usize,
    /// Width of the decoder's input projection (not stated; 64).
    pub projection: usize,
    /// Hidden width of the output MLP (not stated; 128).
    pub output_hidden: usize,
    /// Dropout of the encoder MLP (not stated; 0.1).
    pub dropout: f64,
}

impl Default for RvaeConfig {
    fn default() -> Self {
        Self {
            window: WINDOW,
            mlp: vec![256, 128, 64],
            encoder_hidden: 128,
            latent: 32,
            decoder_hidden: 128,
            projection: 64,
            output_hidden: 128,
            dropout: 0.1,
        }
    }
}

impl RvaeConfig {
    /// Checks sizes.
    pub fn validate(&self) -> Result<()> {
        let sizes = [
            self.encoder_hidden,
            self.latent,
            self.decoder_hidden,
            self.projection,
            self.output_hidden,
        ];
        if self.window < 2 || self.mlp.is_empty() || self.mlp.contains(&0) || sizes.contains(&0) {
            return Err(IntentError::InvalidArgument {
                what: "MINT-RVAE config",
                reason: "window must be ≥ 2 and every width positive".to_owned(),
            });
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return Err(IntentError::InvalidArgument {
                what: "MINT-RVAE config",
                reason: format!("dropout {} must be in [0, 1)", self.dropout),
            });
        }
        Ok(())
    }
}

/// Loss weights and constants of §III-B.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RvaeLoss {
    /// λp (paper: 20).
    pub pose_weight: f64,
    /// λe (paper: 10).
    pub emotion_weight: f64,
    /// λy (paper: 1).
    pub label_weight: f64,
    /// β_max (paper: 0.8).
    pub beta_max: f64,
    /// E_warm in epochs (paper: 5000).
    pub warmup_epochs: f64,
    /// δ_FB of the free-bits floor (paper: 0.1).
    pub free_bits: f64,
    /// δ of the Huber function (paper: 1).
    pub huber_delta: f64,
    /// ν, the confidence floor of the Huber weights (paper: 0.1).
    pub confidence_floor: f64,
    /// Share of the coordinate term in L_pose; the rest is the confidence MSE (paper: 0.8).
    pub coordinate_share: f64,
    /// ε inside the emotion KL's logarithms (not stated in the paper; 1e-8).
    pub emotion_epsilon: f64,
}

impl Default for RvaeLoss {
    fn default() -> Self {
        Self {
            pose_weight: 20.0,
            emotion_weight: 10.0,
            label_weight: 1.0,
            beta_max: 0.8,
            warmup_epochs: 5000.0,
            free_bits: 0.1,
            huber_delta: 1.0,
            confidence_floor: 0.1,
            coordinate_share: 0.8,
            emotion_epsilon: 1e-8,
        }
    }
}

impl RvaeLoss {
    /// β_e of epoch `epoch` (0-based): β_max · min(e / E_warm, 1).
    #[must_use]
    pub fn beta(&self, epoch: usize) -> f64 {
        if self.warmup_epochs <= 0.0 {
            return self.beta_max;
        }
        self.beta_max * (epoch as f64 / self.warmup_epochs).min(1.0)
    }
}
