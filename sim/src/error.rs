//! The error type of the `hri-sim` crate.

use std::path::PathBuf;

/// What can go wrong in the simulated world.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// wgpu found no adapter at all.
    #[error(
        "no graphics adapter found ({0}). On a machine without a GPU install Mesa's software renderers: \
         `apt-get install mesa-vulkan-drivers libvulkan1` (lavapipe, Vulkan) or \
         `apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri` (llvmpipe, GL; then WGPU_BACKEND=gl); \
         scripts/setup installs both"
    )]
    NoAdapter(String),
    /// The adapter would not give a device, or a GPU operation failed.
    #[error("graphics device error: {0}")]
    Device(String),
    /// An asset folder or file is missing.
    #[error("{path}: {what} not found{hint}")]
    MissingAsset {
        /// What was looked for.
        path: PathBuf,
        /// What it is.
        what: &'static str,
        /// How to get it.
        hint: String,
    },
    /// An asset file exists but is malformed.
    #[error("{path}:{line}: {message}")]
    Asset {
        /// The file.
        path: PathBuf,
        /// 1-based line (0 when not line-based).
        line: usize,
        /// What is wrong and what was expected.
        message: String,
    },
    /// A name that the assets do not define (morph target, bone, ...).
    #[error("unknown {kind} '{name}'; known: {known}")]
    UnknownName {
        /// `morph target`, `bone`, ...
        kind: &'static str,
        /// The name asked for.
        name: String,
        /// A few valid names.
        known: String,
    },
    /// A value given by the caller is out of its domain.
    #[error("invalid {what}: {reason}")]
    InvalidArgument {
        /// The argument.
        what: &'static str,
        /// Why.
        reason: String,
    },
    /// Writing an output file failed.
    #[error("{path}: cannot write: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A scenario case asks for something the world cannot do (a start pose out of reach, ...).
    #[error("{path}: {field}: {reason}")]
    Case {
        /// The scenario file.
        path: PathBuf,
        /// The field, e.g. `robot.start`.
        field: &'static str,
        /// What went wrong.
        reason: String,
    },
    /// An error from the robot crate.
    #[error(transparent)]
    Robot(#[from] hri_robot::RobotError),
}

/// Result alias of this crate.
pub type Result<T, E = SimError> = std::result::Result<T, E>;
