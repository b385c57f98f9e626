//! The safetensors format for f32 tensors, read and written without burn: an 8-byte
//! little-endian header length, a JSON header `{name: {"dtype", "shape", "data_offsets"}}`
//! (with an optional `__metadata__`), then the tensors' bytes, little-endian.

use std::path::Path;

use serde_json::{Map, Value, json};

use crate::error::{IntentError, Result};

/// One named f32 tensor, row-major.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Tensor {
    /// Its name in the file.
    pub(crate) name: String,
    /// Its shape.
    pub(crate) shape: Vec<usize>,
    /// Its values, row-major.
    pub(crate) values: Vec<f32>,
}

/// Writes `tensors` to `path` in their order (replacing a file there).
pub(crate) fn write_f32_tensors(path: &Path, tensors: &[Tensor]) -> Result<()> {
    let mut header = Map::new();
    header.insert(
        "__metadata__".to_owned(),
        json!({"format": "safetensors", "producer": "hri-bench"}),
    );
    let mut offset = 0usize;
    for tensor in tensors {
        let bytes = tensor.values.len() * 4;
        header.insert(
            tensor.name.clone(),
            json!({"dtype": "F32", "shape": tensor.shape, "data_offsets": [offset, offset + bytes]}),
        );
        offset += bytes;
    }
    let mut text = Value::Object(header).to_string().into_bytes();
    // The data starts 8-byte aligned; the format allows trailing spaces in the header.
    while !text.len().is_multiple_of(8) {
        text.push(b' ');
    }
    let mut out = Vec::with_capacity(8 + text.len() + offset);
    out.extend_from_slice(&(text.len() as u64).to_le_bytes());
    out.extend_from_slice(&text);
    for tensor in tensors {
        for v in &tensor.values {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    std::fs::write(path, out).map_err(|source| IntentError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Reads every tensor of a safetensors file; any dtype but F32 is refused (how a GRU's
/// weights load in every build; the LSTM and the Transformer load through burn's store).
pub(crate) fn read_f32_tensors(path: &Path) -> Result<Vec<Tensor>> {
    let bytes = std::fs::read(path).map_err(|source| IntentError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let bad = |message: String| IntentError::Data {
        path: path.to_path_buf(),
        line: 0,
        message: format!(
            "cannot load the weights (a file cut short, or not this model's safetensors): {message}"
        ),
    };
    let length = bytes
        .get(..8)
        .and_then(|b| <[u8; 8]>::try_from(b).ok())
        .map(u64::from_le_bytes)
        .ok_or_else(|| bad("shorter than its 8-byte header length".to_owned()))?;
    let header_end = usize::try_from(length)
        .ok()
        .and_then(|n| n.checked_add(8))
        .filter(|&end| end <= bytes.len())
        .ok_or_else(|| bad(format!("header length {length} past the end of the file")))?;
    let header: Map<String, Value> =
        serde_json::from_slice(&bytes[8..header_end]).map_err(|e| bad(format!("header: {e}")))?;
    let data = &bytes[header_end..];
    let mut tensors = Vec::new();
    for (name, entry) in header {
        if name == "__metadata__" {
            continue;
        }
        let dtype = entry.get("dtype").and_then(Value::as_str);
        if dtype != Some("F32") {
            return Err(bad(format!("tensor {name}: dtype {dtype:?}, expected F32")));
        }
        let numbers = |field: &str| -> Option<Vec<usize>> {
            entry
                .get(field)?
                .as_array()?
                .iter()
                .map(|v| v.as_u64().and_then(|n| usize::try_from(n).ok()))
                .collect()
        };
        let shape = numbers("shape").ok_or_else(|| bad(format!("tensor {name}: no shape")))?;
        let offsets = numbers("data_offsets")
            .filter(|o| o.len() == 2 && o[0] <= o[1] && o[1] <= data.len())
            .ok_or_else(|| {
                bad(format!(
                    "tensor {name}: data_offsets missing or past the end"
                ))
            })?;
        let count: usize = shape.iter().product();
        if offsets[1] - offsets[0] != count * 4 {
            return Err(bad(format!(
                "tensor {name}: {} bytes for shape {shape:?}",
                offsets[1] - offsets[0]
            )));
        }
        let values = data[offsets[0]..offsets[1]]
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        tensors.push(Tensor {
            name,
            shape,
            values,
        });
    }
    Ok(tensors)
}

/// Where two f32 safetensors files differ, one line per difference, in the first file's tensor
/// order: a tensor only one holds, another shape, or the values that differ (how many, the
/// first index, the largest difference). Empty when every tensor is equal bit for bit.
pub fn weight_differences(expected: &Path, actual: &Path) -> Result<Vec<String>> {
    let expected = read_f32_tensors(expected)?;
    let actual = read_f32_tensors(actual)?;
    let mut out = Vec::new();
    for tensor in &expected {
        let Some(other) = actual.iter().find(|t| t.name == tensor.name) else {
            out.push(format!("{}: missing from the second file", tensor.name));
            continue;
        };
        if other.shape != tensor.shape {
            out.push(format!(
                "{}: shape {:?}, expected {:?}",
                tensor.name, other.shape, tensor.shape
            ));
            continue;
        }
        let differing: Vec<usize> = (0..tensor.values.len())
            .filter(|&i| tensor.values[i].to_bits() != other.values[i].to_bits())
            .collect();
        if let Some(&first) = differing.first() {
            let largest = differing
                .iter()
                .map(|&i| (tensor.values[i] - other.values[i]).abs())
                .fold(0.0f32, f32::max);
            out.push(format!(
                "{}: {} of {} values differ, the first at index {first}, by at most {largest:e}",
                tensor.name,
                differing.len(),
                tensor.values.len()
            ));
        }
    }
    for tensor in &actual {
        if !expected.iter().any(|t| t.name == tensor.name) {
            out.push(format!("{}: only in the second file", tensor.name));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tensors_round_trip_and_bad_files_are_refused() {
        let dir = std::env::temp_dir().join(format!("safetensors-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("t.safetensors");
        let tensors = vec![
            Tensor {
                name: "a".to_owned(),
                shape: vec![2, 3],
                values: vec![1.0, -2.0, 3.5, 0.0, 1e-7, -0.25],
            },
            Tensor {
                name: "b.bias".to_owned(),
                shape: vec![1],
                values: vec![42.0],
            },
        ];
        write_f32_tensors(&path, &tensors).expect("write");
        let mut back = read_f32_tensors(&path).expect("read");
        back.sort_by(|x, y| x.name.cmp(&y.name));
        assert_eq!(back, tensors);
        let bytes = std::fs::read(&path).expect("bytes");
        std::fs::write(&path, &bytes[..bytes.len() - 4]).expect("cut");
        let error = read_f32_tensors(&path).expect_err("cut short");
        assert!(error.to_string().contains("t.safetensors"), "{error}");
        std::fs::write(&path, b"abc").expect("tiny");
        assert!(read_f32_tensors(&path).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
