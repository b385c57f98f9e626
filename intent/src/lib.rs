//! # hri-intent
//!
//! Everything the MINT-RVAE paper does after perception, on per-frame feature rows:
//! the 58-value feature layout ([`features`]), the on-disk row format with CSV import/export
//! ([`data`]), z-normalisation with training statistics ([`Normalizer`]), 15-frame windows
//! ([`windows()`]), the paper's metrics at frame and sequence level ([`metrics`]) and the online
//! decision rule the intent node runs ([`OnlineDetector`]) with its one warm-up rule
//! ([`warm_up`]: a track's first T − 1 frames have no probability); MINT-RVAE, the paper's generator
//! of synthetic windows against class imbalance ([`rvae`]), its realism check ([`realism`]), and
//! the paper's evaluation protocol and tables ([`protocol`]).
//!
//! Where the paper gives a number it is the default here: T = 15, k_run = 7, a window truly
//! positive from 7 positive frames (§IV-A); coordinates z-normalised, confidences and emotions
//! untouched (§II-A).

pub mod data;
mod dense;
mod detector;
mod error;
pub mod features;
mod folder;
#[cfg(feature = "burn")]
mod fused_gru;
mod gru_backbone;
pub mod metrics;
mod model;
mod normalize;
#[cfg(feature = "burn")]
mod pair;
pub mod partial;
#[cfg(feature = "burn")]
pub mod protocol;
pub mod realism;
mod recurrent;
#[cfg(feature = "burn")]
pub mod rvae;
#[cfg(feature = "burn")]
mod rvae_backprop;
#[cfg(feature = "burn")]
mod rvae_config;
mod safetensors;
mod train;
pub mod warm_up;
mod windows;

pub use dense::{SIMD_VARIABLE, Simd, simd};

/// The error of a build without the `reference-engines` feature asked for one: the engines the
/// product replaced stay as test oracles and benchmark baselines only.
#[cfg(all(feature = "burn", not(feature = "reference-engines")))]
pub(crate) fn reference_only(engine: &str) -> IntentError {
    IntentError::InvalidArgument {
        what: "engine",
        reason: format!(
            "{engine} is a reference engine (the tests compare the hand-written pass with it), built only with the `reference-engines` feature; the GRU and MINT-RVAE train on their hand-written passes"
        ),
    }
}
pub use detector::{DetectorConfig, DetectorState, OnlineDetector};
pub use error::{IntentError, Result};
#[cfg(feature = "burn")]
pub use model::IntentNet;
pub use model::{Architecture, ModelConfig};
pub use normalize::{MIN_STD, Normalizer};
pub use safetensors::weight_differences;
pub use train::{
    GateWeights, GruEngine, GruWeights, IntentStream, MODEL_FORMAT, MODEL_VERSION, TrainOptions,
    TrainedModel, TrainingRecord, train,
};
pub use windows::{Window, windows};
