//! Per-frame rows and their files.
//!
//! ## Native format: JSON Lines (`.jsonl`)
//! The first line is a header, `{"format": "hri-bench-frames", "version": 1}`; every further line
//! is one [`FrameRow`]:
//! `{"sequence": "lib-003", "environment": "library", "track": 0, "frame": 12, "time": 0.8,
//!   "features": [58 numbers], "label": 1}`.
//! Rows of one (sequence, track) are in frame order; `label` is 1 from the intent onset on.
//!
//! ## CSV import/export
//! Header `sequence,environment,track,frame,time,` then the 58 feature names
//! ([`feature_names`]: `nose_x,nose_y,nose_c,…,emotion_angry,…,emotion_neutral`), then `label`.
//! The paper's released feature tables can be brought in by renaming their columns to these.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{IntentError, Result};
use crate::features::{EMOTIONS, FEATURE_DIM, KEYPOINTS};

/// COCO keypoint names, in order.
pub const KEYPOINT_NAMES: [&str; KEYPOINTS] = [
    "nose",
    "left_eye",
    "right_eye",
    "left_ear",
    "right_ear",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
];

/// Header line of the native format.
pub const FORMAT_NAME: &str = "hri-bench-frames";
/// Version written by this crate.
pub const FORMAT_VERSION: u32 = 1;

/// One person in one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameRow {
    /// Sequence id (a recording, or a scenario variant).
    pub sequence: String,
    /// Environment (`library`, `corridor`, `two-person`, …): the unit of the paper's splits.
    pub environment: String,
    /// Person / track id within the sequence.
    pub track: u32,
    /// Frame index within the sequence.
    pub frame: u32,
    /// Time since the sequence start, s.
    pub time: f64,
    /// The 58 features (see [`crate::features`]).
    #[serde(with = "feature_array")]
    pub features: [f32; FEATURE_DIM],
    /// 1 when the person intends to interact in this frame, else 0.
    pub label: u8,
}

mod feature_array {
    use serde::{Deserialize, Deserializer, Serializer};

    use crate::features::FEATURE_DIM;

    pub fn serialize<S: Serializer>(values: &[f32; FEATURE_DIM], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(values.iter())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f32; FEATURE_DIM], D::Error> {
        let values = Vec::<f32>::deserialize(d)?;
        let found = values.len();
        values.try_into().map_err(|_| {
            serde::de::Error::custom(format!("expected {FEATURE_DIM} features, found {found}"))
        })
    }
}

/// The 58 feature column names of the CSV format.
#[must_use]
pub fn feature_names() -> Vec<String> {
    let mut names: Vec<String> = KEYPOINT_NAMES
        .iter()
        .flat_map(|k| [format!("{k}_x"), format!("{k}_y"), format!("{k}_c")])
        .collect();
    names.extend(EMOTIONS.iter().map(|e| format!("emotion_{e}")));
    names
}

/// One person's frames in one sequence, in frame order.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// Sequence id.
    pub sequence: String,
    /// Environment.
    pub environment: String,
    /// Track id.
    pub track: u32,
    /// Frames.
    pub rows: Vec<FrameRow>,
}

impl Track {
    /// Frame labels.
    #[must_use]
    pub fn labels(&self) -> Vec<u8> {
        self.rows.iter().map(|r| r.label).collect()
    }

    /// Index of the first positive frame (the onset), if any.
    #[must_use]
    pub fn onset(&self) -> Option<usize> {
        self.rows.iter().position(|r| r.label == 1)
    }
}

/// Rows grouped into tracks, sorted by (sequence, track).
#[must_use]
pub fn group_tracks(rows: &[FrameRow]) -> Vec<Track> {
    let mut tracks: BTreeMap<(String, u32), Track> = BTreeMap::new();
    for row in rows {
        tracks
            .entry((row.sequence.clone(), row.track))
            .or_insert_with(|| Track {
                sequence: row.sequence.clone(),
                environment: row.environment.clone(),
                track: row.track,
                rows: Vec::new(),
            })
            .rows
            .push(row.clone());
    }
    let mut out: Vec<Track> = tracks.into_values().collect();
    for track in &mut out {
        track.rows.sort_by_key(|r| r.frame);
    }
    out
}

fn check_row(row: &FrameRow, path: &Path, line: usize) -> Result<()> {
    let bad = |message: String| IntentError::Data {
        path: path.to_path_buf(),
        line,
        message,
    };
    if row.label > 1 {
        return Err(bad(format!("label is {}; expected 0 or 1", row.label)));
    }
    if let Some(i) = row.features.iter().position(|v| !v.is_finite()) {
        return Err(bad(format!(
            "feature {} ({}) is not finite",
            i,
            feature_names()[i]
        )));
    }
    if !row.time.is_finite() {
        return Err(bad("time is not finite".to_owned()));
    }
    Ok(())
}

/// Writes rows in the native format.
pub fn write_jsonl(path: &Path, rows: &[FrameRow]) -> Result<()> {
    let io = |source| IntentError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut out = BufWriter::new(std::fs::File::create(path).map_err(io)?);
    let header = serde_json::json!({"format": FORMAT_NAME, "version": FORMAT_VERSION});
    writeln!(out, "{header}").map_err(io)?;
    for row in rows {
        let line = serde_json::to_string(row).map_err(|e| io(std::io::Error::other(e)))?;
        writeln!(out, "{line}").map_err(io)?;
    }
    out.flush().map_err(io)
}

/// Reads rows in the native format; errors name the file and line.
pub fn read_jsonl(path: &Path) -> Result<Vec<FrameRow>> {
    let file = std::fs::File::open(path).map_err(|source| IntentError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut rows = Vec::new();
    for (number, line) in BufReader::new(file).lines().enumerate() {
        let line_no = number + 1;
        let line = line.map_err(|source| IntentError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let bad = |message: String| IntentError::Data {
            path: path.to_path_buf(),
            line: line_no,
            message,
        };
        if line_no == 1 {
            let header: serde_json::Value =
                serde_json::from_str(&line).map_err(|e| bad(format!("the first line must be the header {{\"format\": \"{FORMAT_NAME}\", \"version\": {FORMAT_VERSION}}}: {e}")))?;
            if header["format"] != FORMAT_NAME {
                return Err(bad(format!(
                    "format is {}; expected \"{FORMAT_NAME}\"",
                    header["format"]
                )));
            }
            if header["version"].as_u64() != Some(u64::from(FORMAT_VERSION)) {
                return Err(bad(format!(
                    "version is {}; this build reads version {FORMAT_VERSION}",
                    header["version"]
                )));
            }
            continue;
        }
        if line.trim().is_empty() {
            continue;
        }
        let row: FrameRow =
            serde_json::from_str(&line).map_err(|e| bad(format!("column {}: {e}", e.column())))?;
        check_row(&row, path, line_no)?;
        rows.push(row);
    }
    Ok(rows)
}

/// Writes rows as CSV (see the module docs for the columns).
pub fn write_csv(path: &Path, rows: &[FrameRow]) -> Result<()> {
    let csv_error = |e: csv::Error| IntentError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    };
    let mut writer = csv::Writer::from_path(path).map_err(csv_error)?;
    let mut header = vec![
        "sequence".to_owned(),
        "environment".to_owned(),
        "track".to_owned(),
        "frame".to_owned(),
        "time".to_owned(),
    ];
    header.extend(feature_names());
    header.push("label".to_owned());
    writer.write_record(&header).map_err(csv_error)?;
    for row in rows {
        let mut record = vec![
            row.sequence.clone(),
            row.environment.clone(),
            row.track.to_string(),
            row.frame.to_string(),
            row.time.to_string(),
        ];
        record.extend(row.features.iter().map(ToString::to_string));
        record.push(row.label.to_string());
        writer.write_record(&record).map_err(csv_error)?;
    }
    writer.flush().map_err(|source| IntentError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Reads CSV rows; the header must hold every column (in any order; extra columns are
/// ignored). Errors name the file, line and column.
pub fn read_csv(path: &Path) -> Result<Vec<FrameRow>> {
    let mut reader = csv::Reader::from_path(path).map_err(|e| IntentError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    })?;
    let header = reader
        .headers()
        .map_err(|e| IntentError::Data {
            path: path.to_path_buf(),
            line: 1,
            message: format!("unreadable header: {e}"),
        })?
        .clone();
    let column = |name: &str| -> Result<usize> {
        header.iter().position(|h| h.trim() == name).ok_or_else(|| IntentError::Data {
            path: path.to_path_buf(),
            line: 1,
            message: format!("missing column '{name}' (expected sequence, environment, track, frame, time, the 58 feature columns nose_x … emotion_neutral, label)"),
        })
    };
    let fixed = ["sequence", "environment", "track", "frame", "time", "label"].map(column);
    let [sequence, environment, track, frame, time, label] = {
        let mut out = [0usize; 6];
        for (slot, index) in out.iter_mut().zip(fixed) {
            *slot = index?;
        }
        out
    };
    let feature_columns: Vec<usize> = feature_names()
        .iter()
        .map(|n| column(n))
        .collect::<Result<_>>()?;
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| IntentError::Data {
            path: path.to_path_buf(),
            line: e.position().map_or(0, |p| p.line() as usize),
            message: e.to_string(),
        })?;
        let line = record.position().map_or(0, |p| p.line() as usize);
        let field = |index: usize| record.get(index).unwrap_or("").trim();
        let parse_error = |name: &str, expected: &str| IntentError::Data {
            path: path.to_path_buf(),
            line,
            message: format!(
                "column '{name}': '{}' is not {expected}",
                field(header.iter().position(|h| h.trim() == name).unwrap_or(0))
            ),
        };
        let mut features = [0f32; FEATURE_DIM];
        for (slot, (&index, name)) in features
            .iter_mut()
            .zip(feature_columns.iter().zip(feature_names()))
        {
            *slot = field(index)
                .parse()
                .map_err(|_| parse_error(&name, "a number"))?;
        }
        let row = FrameRow {
            sequence: field(sequence).to_owned(),
            environment: field(environment).to_owned(),
            track: field(track)
                .parse()
                .map_err(|_| parse_error("track", "a non-negative integer"))?,
            frame: field(frame)
                .parse()
                .map_err(|_| parse_error("frame", "a non-negative integer"))?,
            time: field(time)
                .parse()
                .map_err(|_| parse_error("time", "a number of seconds"))?,
            features,
            label: field(label)
                .parse()
                .map_err(|_| parse_error("label", "0 or 1"))?,
        };
        check_row(&row, path, line)?;
        rows.push(row);
    }
    Ok(rows)
}

/// Reads a `.jsonl` or `.csv` file by extension, or every such file in a folder (sorted by
/// name, not recursive). In a folder, a sequence name that an earlier file already used gets
/// `@<file stem>` appended, so two files' tracks (oracle and perception rows of the same case,
/// say) never merge into one.
pub fn read_rows(path: &Path) -> Result<Vec<FrameRow>> {
    if path.is_dir() {
        let listing = std::fs::read_dir(path).map_err(|source| IntentError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut files: Vec<PathBuf> = listing
            .filter_map(|entry| entry.ok().map(|e| e.path()))
            .filter(|p| {
                p.is_file()
                    && matches!(
                        p.extension().and_then(|e| e.to_str()),
                        Some("jsonl" | "csv")
                    )
            })
            .collect();
        files.sort();
        if files.is_empty() {
            return Err(IntentError::Data {
                path: path.to_path_buf(),
                line: 0,
                message: "folder holds no .jsonl or .csv rows file".to_owned(),
            });
        }
        let mut rows = Vec::new();
        let mut seen = std::collections::BTreeSet::new();
        for file in files {
            let mut file_rows = read_rows(&file)?;
            let names: std::collections::BTreeSet<String> =
                file_rows.iter().map(|r| r.sequence.clone()).collect();
            let stem = file
                .file_stem()
                .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
            for row in &mut file_rows {
                if seen.contains(&row.sequence) {
                    row.sequence = format!("{}@{stem}", row.sequence);
                }
            }
            seen.extend(names);
            rows.extend(file_rows);
        }
        return Ok(rows);
    }
    match path.extension().and_then(|e| e.to_str()) {
        Some("jsonl") => read_jsonl(path),
        Some("csv") => read_csv(path),
        _ => Err(IntentError::Data {
            path: PathBuf::from(path),
            line: 0,
            message: "unknown extension: expected .jsonl (native) or .csv".to_owned(),
        }),
    }
}
