//! Row files: round trips and clear errors.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use std::path::PathBuf;

use hri_intent::data::{
    FrameRow, feature_names, group_tracks, read_csv, read_jsonl, read_rows, write_csv, write_jsonl,
};
use hri_intent::features::FEATURE_DIM;
use hri_intent::{IntentError, Normalizer, windows};

fn dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("intent-data");
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn rows() -> Vec<FrameRow> {
    (0..40)
        .map(|i| {
            let mut features = [0.0f32; FEATURE_DIM];
            for (k, f) in features.iter_mut().enumerate() {
                *f = ((i * 7 + k) % 13) as f32 / 13.0;
            }
            FrameRow {
                sequence: format!("seq-{}", i / 20),
                environment: "library".into(),
                track: (i % 2) as u32,
                frame: (i / 2) as u32,
                time: (i / 2) as f64 / 15.0,
                features,
                label: u8::from(i % 20 >= 12),
            }
        })
        .collect()
}

#[test]
fn jsonl_and_csv_round_trip_exactly() {
    let rows = rows();
    let jsonl = dir().join("rows.jsonl");
    write_jsonl(&jsonl, &rows).unwrap();
    let back = read_jsonl(&jsonl).unwrap();
    let first_difference = back.iter().zip(&rows).position(|(a, b)| a != b);
    assert_eq!(first_difference, None);
    assert_eq!(back.len(), rows.len());
    let csv = dir().join("rows.csv");
    write_csv(&csv, &rows).unwrap();
    assert!(read_csv(&csv).unwrap() == rows, "CSV round trip differs");
    assert!(read_rows(&csv).unwrap() == rows);
    assert_eq!(feature_names().len(), FEATURE_DIM);
}

#[test]
fn tracks_windows_and_normalisation() {
    let rows = rows();
    let tracks = group_tracks(&rows);
    assert_eq!(tracks.len(), 4); // 2 sequences × 2 tracks, 10 frames each
    assert!(
        tracks
            .iter()
            .all(|t| t.rows.windows(2).all(|w| w[0].frame < w[1].frame))
    );
    let normalizer = Normalizer::fit(&rows).unwrap();
    let short = windows(&tracks, 15, &normalizer);
    assert!(short.is_empty(), "10-frame tracks give no 15-frame window");
    let w = windows(&tracks, 5, &normalizer);
    assert_eq!(w.len(), 4 * 6);
    assert_eq!(w[0].features.len(), 5);
}

#[test]
fn bad_files_name_file_line_and_field() {
    let path = dir().join("bad.csv");
    write_csv(&path, &rows()[..3]).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    lines[2] = lines[2].replacen(",library,", ",library,x", 1);
    std::fs::write(&path, lines.join("\n")).unwrap();
    let err = read_csv(&path).unwrap_err();
    let IntentError::Data { line, message, .. } = &err else {
        panic!("{err:?}")
    };
    assert_eq!(*line, 3, "{err}");
    assert!(message.contains("track"), "{err}");

    let missing = dir().join("missing.csv");
    std::fs::write(&missing, "sequence,environment,frame\n").unwrap();
    let err = read_csv(&missing).unwrap_err();
    assert!(err.to_string().contains("missing column 'track'"), "{err}");

    let jsonl = dir().join("bad.jsonl");
    std::fs::write(&jsonl, "{\"format\": \"something-else\", \"version\": 1}\n").unwrap();
    assert!(read_jsonl(&jsonl).unwrap_err().to_string().contains(":1:"));
    let good = serde_json::to_string(&rows()[0]).unwrap();
    std::fs::write(
        &jsonl,
        format!(
            "{{\"format\": \"hri-bench-frames\", \"version\": 1}}\n{good}\n{}\n",
            good.replace("\"label\":0", "\"label\":3")
        ),
    )
    .unwrap();
    let err = read_jsonl(&jsonl).unwrap_err();
    assert!(
        err.to_string().contains(":3:") && err.to_string().contains("label"),
        "{err}"
    );
    assert!(read_rows(&dir().join("x.parquet")).is_err());
}

#[test]
fn a_folder_keeps_the_same_sequence_from_two_files_apart() {
    let folder = dir().join("two-sources");
    let _ = std::fs::remove_dir_all(&folder);
    std::fs::create_dir_all(&folder).unwrap();
    let original = rows();
    write_jsonl(&folder.join("oracle.jsonl"), &original).unwrap();
    write_jsonl(&folder.join("perception.jsonl"), &original).unwrap();
    let read = read_rows(&folder).unwrap();
    assert_eq!(read.len(), 2 * original.len());
    let tracks = group_tracks(&read);
    // 2 sequences × 2 tracks per file, none merged: each keeps its own 10 frames.
    assert_eq!(tracks.len(), 8);
    assert!(tracks.iter().all(|t| t.rows.len() == 10));
    assert!(tracks.iter().any(|t| t.sequence == "seq-0@perception"));
    assert!(tracks.iter().any(|t| t.sequence == "seq-0"));
}
