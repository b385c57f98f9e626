//! `hri-bench bench emotion` renders every expression and reads it through full perception:
//! one row per expression, every frame counted once, a column per class and one for no face.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

mod common;

use std::process::Command;

#[test]
fn every_expression_is_rendered_and_every_frame_counted_once() {
    let output = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args(["bench", "emotion", "--distances", "2", "--people", "1"])
        .args(["--frames", "2", "--json"])
        .current_dir(common::package_dir())
        .output()
        .unwrap();
    common::assert_succeeded(&output);
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let matrices = report["matrices"].as_array().unwrap();
    assert_eq!(matrices.len(), 1);
    let matrix = &matrices[0];
    assert_eq!(matrix["read_as"].as_array().unwrap().len(), 8);
    let rows = matrix["counts"].as_array().unwrap();
    assert_eq!(rows.len(), 7);
    for row in rows {
        let total: u64 = row
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_u64().unwrap())
            .sum();
        assert_eq!(total, 2, "{matrix}");
    }
    for recall in matrix["recall"].as_array().unwrap() {
        assert!((0.0..=1.0).contains(&recall.as_f64().unwrap()));
    }
}
