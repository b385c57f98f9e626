//! The error type of the `hri-intent` crate.

use std::path::PathBuf;

/// What can go wrong with intent data, models and metrics.
#[derive(Debug, thiserror::Error)]
pub enum IntentError {
    /// A file could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A data file holds something other than what its format says.
    #[error("{path}{}: {message}", line_suffix(*line))]
    Data {
        /// The file.
        path: PathBuf,
        /// 1-based line (0 when not tied to a line).
        line: usize,
        /// What was found and what was expected.
        message: String,
    },
    /// Arguments that do not fit together (lengths, empty inputs, out-of-range thresholds).
    #[error("invalid {what}: {reason}")]
    InvalidArgument {
        /// The argument.
        what: &'static str,
        /// Why.
        reason: String,
    },
}

/// `:line` for a 1-based line, nothing for 0 (an error not tied to a line).
fn line_suffix(line: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!(":{line}")
    }
}

/// Result alias of this crate.
pub type Result<T, E = IntentError> = std::result::Result<T, E>;
