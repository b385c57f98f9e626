//! The error type of the `hri-perception` crate.

use std::path::PathBuf;

/// What can go wrong loading the runtime and the networks or running them.
#[derive(Debug, thiserror::Error)]
pub enum PerceptionError {
    /// The ONNX Runtime shared library is missing or is not a usable ONNX Runtime.
    #[error(
        "ONNX Runtime library {path}: {reason}. Run scripts/setup (it installs onnxruntime 1.32 and links it at ~/.cache/hri-bench/lib/libonnxruntime.so) or set ORT_DYLIB_PATH to a libonnxruntime.so >= 1.17"
    )]
    Runtime {
        /// The library path tried.
        path: PathBuf,
        /// What failed.
        reason: String,
    },
    /// A model file is missing.
    #[error(
        "model file {path} not found: run scripts/setup (it converts the perception networks into ~/.cache/hri-bench/models) or pass the right path"
    )]
    ModelMissing {
        /// The path tried.
        path: PathBuf,
    },
    /// A model file exists but ONNX Runtime cannot load it.
    #[error(
        "model file {path} is not a loadable ONNX model ({reason}): delete it and rerun scripts/setup, or check the file"
    )]
    ModelCorrupt {
        /// The file.
        path: PathBuf,
        /// ONNX Runtime's message.
        reason: String,
    },
    /// A model's inputs or outputs are not what its decoder expects.
    #[error("model {path}: {reason}")]
    ModelShape {
        /// The file.
        path: PathBuf,
        /// What was found and what was expected.
        reason: String,
    },
    /// Running a model failed.
    #[error("running {model}: {reason}")]
    Inference {
        /// Which model.
        model: &'static str,
        /// ONNX Runtime's message.
        reason: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {reason}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        reason: String,
    },
    /// A configuration value outside its range.
    #[error("invalid {what}: {reason}")]
    InvalidConfig {
        /// The setting.
        what: &'static str,
        /// Why.
        reason: String,
    },
}

/// Result alias of this crate.
pub type Result<T, E = PerceptionError> = std::result::Result<T, E>;
