//! Model folders shared by the backbones and MINT-RVAE: a JSON header with a format name and
//! version beside `weights.safetensors` (burn's tensor names; the GRU writes the same names
//! without burn, `gru_backbone`).

use std::path::Path;

#[cfg(feature = "burn")]
use burn::store::{ModuleSnapshot, SafetensorsStore};
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::error::{IntentError, Result};

/// The weights file in every model folder.
const WEIGHTS: &str = "weights.safetensors";

/// Writes `header` as `dir/json_name` (the folder is created).
pub(crate) fn save_header<T: Serialize>(dir: &Path, json_name: &str, header: &T) -> Result<()> {
    let io = |source| IntentError::Io {
        path: dir.to_path_buf(),
        source,
    };
    std::fs::create_dir_all(dir).map_err(io)?;
    let text = serde_json::to_string_pretty(header).map_err(|e| io(std::io::Error::other(e)))?;
    std::fs::write(dir.join(json_name), text).map_err(io)
}

/// The weights file of a model folder.
pub(crate) fn weights_path(dir: &Path) -> std::path::PathBuf {
    dir.join(WEIGHTS)
}

/// The weights file of a model folder, refused with a clear error when it is not there.
pub(crate) fn existing_weights(dir: &Path) -> Result<std::path::PathBuf> {
    let weights = weights_path(dir);
    if weights.is_file() {
        Ok(weights)
    } else {
        Err(IntentError::Io {
            path: weights,
            source: std::io::Error::new(std::io::ErrorKind::NotFound, "model weights missing"),
        })
    }
}

/// Writes `header` as `dir/json_name` and the net's weights (the folder is created; an existing
/// model there is replaced).
#[cfg(feature = "burn")]
pub(crate) fn save<T: Serialize, M: ModuleSnapshot>(
    dir: &Path,
    json_name: &str,
    header: &T,
    net: &M,
) -> Result<()> {
    save_header(dir, json_name, header)?;
    let mut store = SafetensorsStore::from_file(weights_path(dir)).overwrite(true);
    net.save_into(&mut store).map_err(|e| IntentError::Io {
        path: dir.to_path_buf(),
        source: std::io::Error::other(format!("{e:?}")),
    })
}

/// Reads `dir/json_name`, checking its `format` and `version` before the rest of the header.
pub(crate) fn read_header<T: DeserializeOwned>(
    dir: &Path,
    json_name: &str,
    format: &str,
    version: u32,
) -> Result<T> {
    let json = dir.join(json_name);
    let text = std::fs::read_to_string(&json).map_err(|source| {
        // A folder of the other kind is an easy mistake (an intent model given as MINT-RVAE).
        let other = ["intent-model.json", "mint-rvae.json"]
            .into_iter()
            .find(|name| *name != json_name && dir.join(name).is_file());
        match (source.kind(), other) {
            (std::io::ErrorKind::NotFound, Some(other)) => IntentError::Data {
                path: json.clone(),
                line: 0,
                message: format!(
                    "missing: the folder holds {other} instead (a model of the other kind)"
                ),
            },
            _ => IntentError::Io {
                path: json.clone(),
                source,
            },
        }
    })?;
    let bad = |line: usize, message: String| IntentError::Data {
        path: json.clone(),
        line,
        message,
    };
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| bad(e.line(), e.to_string()))?;
    let found_format = value.get("format").and_then(serde_json::Value::as_str);
    let found_version = value.get("version").and_then(serde_json::Value::as_u64);
    if found_format != Some(format) || found_version != Some(u64::from(version)) {
        return Err(bad(
            1,
            format!(
                "format {} v{}; expected {format} v{version}",
                found_format.unwrap_or("(none)"),
                found_version.map_or_else(|| "(none)".to_owned(), |v| v.to_string())
            ),
        ));
    }
    serde_json::from_value(value).map_err(|e| bad(0, e.to_string()))
}

/// Loads `dir/weights.safetensors` into `net`, refusing a file that lacks some of its tensors.
#[cfg(feature = "burn")]
pub(crate) fn load_weights<M: ModuleSnapshot>(dir: &Path, net: &mut M) -> Result<()> {
    let weights = existing_weights(dir)?;
    let mut store = SafetensorsStore::from_file(weights.clone());
    let applied = net.load_from(&mut store).map_err(|e| IntentError::Data {
        path: weights.clone(),
        line: 0,
        message: format!(
            "cannot load the weights (a file cut short, or not this model's safetensors): {e}"
        ),
    })?;
    if !applied.missing.is_empty() {
        return Err(IntentError::Data {
            path: weights,
            line: 0,
            message: format!(
                "weights missing for {:?} (a model of another architecture?)",
                applied.missing
            ),
        });
    }
    Ok(())
}
