//! The error type of the `hri-bench` library: every failure names what it was doing (a file, a
//! topic, a node, an option) and what was expected. The binary turns it into its message and a
//! non-zero exit.

use std::path::{Path, PathBuf};

/// What can go wrong in the bench's loop, its files and its nodes.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// From the simulated world (rendering, people, the case world).
    #[error(transparent)]
    Sim(#[from] hri_sim::SimError),
    /// From the robot model or the simulated arm.
    #[error(transparent)]
    Robot(#[from] hri_robot::RobotError),
    /// From the intent models, rows or metrics.
    #[error(transparent)]
    Intent(#[from] hri_intent::IntentError),
    /// From perception (ONNX Runtime, the networks, images).
    #[error(transparent)]
    Perception(#[from] hri_perception::PerceptionError),
    /// From reading scenario files.
    #[error(transparent)]
    Scenario(#[from] hri_scenarios::ScenarioError),
    /// A file or folder could not be read, written or created.
    #[error("{}: {what}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What was being done (`cannot write`, `cannot create the folder`, ...).
        what: &'static str,
        /// The cause.
        source: std::io::Error,
    },
    /// A file exists but its content is not what was expected.
    #[error("{}: {reason}", path.display())]
    BadFile {
        /// The file.
        path: PathBuf,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// A message on the bus (or one read back from a trace) is malformed.
    #[error("{topic}: {reason}")]
    BadMessage {
        /// The topic.
        topic: String,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// The Zenoh session failed.
    #[error("zenoh: {0}")]
    Bus(String),
    /// A value given by the caller is out of its domain.
    #[error("{what}: {reason}")]
    Invalid {
        /// The option or field, e.g. `--tau`.
        what: String,
        /// What was given and what was expected.
        reason: String,
    },
    /// A node failed or could not start.
    #[error("{node} node: {reason}")]
    Node {
        /// perception, intent or arm.
        node: String,
        /// What happened.
        reason: String,
    },
    /// An error with what the bench was doing when it happened.
    #[error("{context}: {source}")]
    Context {
        /// What was being done.
        context: String,
        /// The cause.
        source: Box<Error>,
    },
}

/// Result alias of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An I/O error on `path`.
    pub fn io(path: &Path, what: &'static str, source: std::io::Error) -> Self {
        Self::Io {
            path: path.to_path_buf(),
            what,
            source,
        }
    }

    /// A file whose content is wrong.
    pub fn bad_file(path: &Path, reason: impl Into<String>) -> Self {
        Self::BadFile {
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }

    /// A bad argument or field.
    pub fn invalid(what: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Invalid {
            what: what.into(),
            reason: reason.into(),
        }
    }

    /// A malformed message on `topic`.
    pub fn bad_message(topic: impl Into<String>, reason: impl std::fmt::Display) -> Self {
        Self::BadMessage {
            topic: topic.into(),
            reason: reason.to_string(),
        }
    }

    /// A node's failure.
    pub fn node(node: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Node {
            node: node.into(),
            reason: reason.into(),
        }
    }

    /// A Zenoh failure.
    pub fn bus(what: impl std::fmt::Display, error: impl std::fmt::Display) -> Self {
        Self::Bus(format!("{what}: {error}"))
    }
}

/// Adds what the bench was doing to an error, like `anyhow::Context`, keeping the cause.
pub trait Context<T> {
    /// Wraps the error with `context`.
    fn context(self, context: impl Into<String>) -> Result<T>;
    /// Wraps the error with a lazily built context.
    fn with_context<S: Into<String>>(self, context: impl FnOnce() -> S) -> Result<T>;
}

impl<T, E: Into<Error>> Context<T> for std::result::Result<T, E> {
    fn context(self, context: impl Into<String>) -> Result<T> {
        self.map_err(|e| Error::Context {
            context: context.into(),
            source: Box::new(e.into()),
        })
    }

    fn with_context<S: Into<String>>(self, context: impl FnOnce() -> S) -> Result<T> {
        self.map_err(|e| Error::Context {
            context: context().into(),
            source: Box::new(e.into()),
        })
    }
}

/// Reads a file, naming it on failure.
pub fn read(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| Error::io(path, "cannot read", e))
}

/// Writes a file, naming it on failure.
pub fn write(path: &Path, contents: impl AsRef<[u8]>) -> Result<()> {
    std::fs::write(path, contents).map_err(|e| Error::io(path, "cannot write", e))
}

/// Creates a folder and its parents, naming it on failure (a path that is a file included).
pub fn create_dir(path: &Path) -> Result<()> {
    std::fs::create_dir_all(path).map_err(|e| Error::io(path, "cannot create the folder", e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn context_keeps_the_cause_and_names_the_file() {
        let result: Result<()> = Err(Error::invalid("--tau", "1.5; expected 0–1"));
        let error = result.context("reading detector.toml").err();
        assert_eq!(
            error.map(|e| e.to_string()),
            Some("reading detector.toml: --tau: 1.5; expected 0–1".to_owned())
        );
        let missing = read(Path::new("/nonexistent/hri-bench/file.json"))
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(
            missing.starts_with("/nonexistent/hri-bench/file.json: cannot read"),
            "{missing}"
        );
    }
}
