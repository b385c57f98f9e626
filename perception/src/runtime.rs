//! Loading ONNX Runtime (dynamically, from the setup's pip wheel) and the networks.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use ort::session::Session;
use ort::session::builder::GraphOptimizationLevel;

use crate::{PerceptionError, Result};

/// Where the runtime library and the models are found, and how sessions run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RuntimeConfig {
    /// `libonnxruntime.so`; default `ORT_DYLIB_PATH`, else the setup's cache link.
    pub library: PathBuf,
    /// Intra-op threads per session (≥ 1; default [`DEFAULT_THREADS`]).
    pub threads: usize,
    /// Let idle ONNX Runtime threads spin. Off by default: with spinning on, two threads on
    /// this two-core machine ran slower than one (models-and-assets note).
    pub spinning: bool,
}

/// Intra-op threads per network by default. On this project's 2-core machine, 2 threads run
/// MoveNet at 24 ms against 43 ms on one (`hri-bench bench perception`) and the serial
/// lockstep loop at 1.3× real time against 0.9–1.0×; the sim's render and the person stage
/// still find a core while the pose network waits for its next frame.
pub const DEFAULT_THREADS: usize = 2;

impl Default for RuntimeConfig {
    fn default() -> Self {
        Self {
            library: default_library(),
            threads: DEFAULT_THREADS,
            spinning: false,
        }
    }
}

/// The cache folder the setup writes to: `$HRI_BENCH_CACHE`, else `~/.cache/hri-bench`.
#[must_use]
pub fn cache_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("HRI_BENCH_CACHE") {
        return PathBuf::from(dir);
    }
    let home = std::env::var_os("HOME").map_or_else(|| PathBuf::from("."), PathBuf::from);
    home.join(".cache").join("hri-bench")
}

/// `ORT_DYLIB_PATH` when set, else `<cache>/lib/libonnxruntime.so`.
#[must_use]
pub fn default_library() -> PathBuf {
    std::env::var_os("ORT_DYLIB_PATH")
        .map(PathBuf::from)
        .unwrap_or_else(|| cache_dir().join("lib").join("libonnxruntime.so"))
}

/// The folder of the converted networks: `<cache>/models`.
#[must_use]
pub fn default_models_dir() -> PathBuf {
    cache_dir().join("models")
}

static ENVIRONMENT: OnceLock<std::result::Result<ort::environment::Environment, String>> =
    OnceLock::new();
static LOADED_FROM: OnceLock<PathBuf> = OnceLock::new();

/// Loads the ONNX Runtime library once per process. A second call with another path is an
/// error (the library cannot be swapped inside a process).
fn environment(library: &Path) -> Result<&'static ort::environment::Environment> {
    let runtime_error = |reason: String| PerceptionError::Runtime {
        path: library.to_path_buf(),
        reason,
    };
    if !library.exists() {
        return Err(runtime_error("file not found".to_owned()));
    }
    if let Some(previous) = LOADED_FROM.get()
        && previous != library
    {
        return Err(runtime_error(format!(
            "this process already loaded ONNX Runtime from {}",
            previous.display()
        )));
    }
    let environment = ENVIRONMENT.get_or_init(|| {
        let _ = LOADED_FROM.set(library.to_path_buf());
        ort::init_from(library)
            .map_err(|e| e.to_string())?
            .with_name("hri-bench")
            .build()
            .map_err(|e| e.to_string())
    });
    environment
        .as_ref()
        .map_err(|reason| runtime_error(reason.clone()))
}

/// The version string of the loaded runtime (loading it if needed).
pub fn runtime_version(config: &RuntimeConfig) -> Result<String> {
    environment(&config.library)?;
    Ok(ort::info()
        .split(',')
        .find_map(|part| part.trim().strip_prefix("git-branch=rel-"))
        .unwrap_or("unknown")
        .to_owned())
}

/// One network in an ONNX Runtime session.
#[derive(Debug)]
pub struct Network {
    /// The model file.
    pub path: PathBuf,
    pub(crate) session: Session,
}

impl Network {
    /// Loads `path` with `config`'s threads and spinning.
    pub fn load(config: &RuntimeConfig, path: &Path) -> Result<Self> {
        if config.threads == 0 {
            return Err(PerceptionError::InvalidConfig {
                what: "threads",
                reason: "must be at least 1".to_owned(),
            });
        }
        let environment = environment(&config.library)?;
        if !path.is_file() {
            return Err(PerceptionError::ModelMissing {
                path: path.to_path_buf(),
            });
        }
        let corrupt = |reason: String| PerceptionError::ModelCorrupt {
            path: path.to_path_buf(),
            reason,
        };
        let session = Session::builder(environment)
            .map_err(|e| corrupt(e.to_string()))?
            .with_optimization_level(GraphOptimizationLevel::Level3)
            .map_err(|e| corrupt(e.to_string()))?
            .with_intra_threads(config.threads)
            .map_err(|e| corrupt(e.to_string()))?
            .with_inter_threads(1)
            .map_err(|e| corrupt(e.to_string()))?
            .with_intra_op_spinning(config.spinning)
            .map_err(|e| corrupt(e.to_string()))?
            .with_inter_op_spinning(config.spinning)
            .map_err(|e| corrupt(e.to_string()))?
            .commit_from_file(path)
            .map_err(|e| corrupt(e.to_string()))?;
        Ok(Self {
            path: path.to_path_buf(),
            session,
        })
    }

    /// The first input's shape as the model declares it (−1 for a free dimension), if it is a
    /// tensor.
    #[must_use]
    pub fn input_shape(&self) -> Option<Vec<i64>> {
        let input = self.session.inputs().first()?;
        input.dtype().tensor_shape().map(|shape| shape.to_vec())
    }

    /// Names of the model's inputs.
    #[must_use]
    pub fn input_names(&self) -> Vec<String> {
        self.session
            .inputs()
            .iter()
            .map(|i| i.name().to_owned())
            .collect()
    }

    /// Runs the model on one f32 or i32 tensor; returns every output as `(shape, values)` in
    /// the model's output order.
    pub fn run(&mut self, model: &'static str, input: InputTensor) -> Result<Vec<OutputTensor>> {
        self.run_inputs(model, vec![input])
    }

    /// Runs the model on its inputs in the model's input order; returns every output as
    /// `(shape, values)` in the model's output order.
    pub fn run_inputs(
        &mut self,
        model: &'static str,
        inputs: Vec<InputTensor>,
    ) -> Result<Vec<OutputTensor>> {
        let failed = |e: ort::Error| PerceptionError::Inference {
            model,
            reason: e.to_string(),
        };
        let mut values: Vec<ort::session::SessionInputValue<'_>> = Vec::with_capacity(inputs.len());
        for input in inputs {
            values.push(match input {
                InputTensor::F32(shape, data) => ort::value::Tensor::from_array((shape, data))
                    .map_err(failed)?
                    .into(),
                InputTensor::I32(shape, data) => ort::value::Tensor::from_array((shape, data))
                    .map_err(failed)?
                    .into(),
            });
        }
        let outputs = self.session.run(values.as_slice()).map_err(failed)?;
        let mut result = Vec::with_capacity(outputs.len());
        for (_, output) in outputs.iter() {
            let (shape, values) = output.try_extract_tensor::<f32>().map_err(failed)?;
            result.push(OutputTensor {
                shape: shape.iter().map(|&d| d.max(0) as usize).collect(),
                values: values.to_vec(),
            });
        }
        Ok(result)
    }
}

/// One input tensor: shape and row-major values.
#[derive(Debug, Clone)]
pub enum InputTensor {
    /// 32-bit floats.
    F32(Vec<i64>, Vec<f32>),
    /// 32-bit integers (MoveNet takes 0..255 as int32).
    I32(Vec<i64>, Vec<i32>),
}

/// One output tensor.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputTensor {
    /// Dimensions.
    pub shape: Vec<usize>,
    /// Row-major values.
    pub values: Vec<f32>,
}
