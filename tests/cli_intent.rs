//! End-to-end: `hri-bench intent train` and `intent eval` on a rows file.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use std::path::PathBuf;
use std::process::Command;

use hri_intent::data::{FrameRow, write_jsonl};
use hri_intent::features::FEATURE_DIM;

fn rows() -> Vec<FrameRow> {
    let mut out = Vec::new();
    for t in 0..8u32 {
        let onset = 10 + (t as usize % 5);
        for f in 0..30usize {
            let positive = f >= onset;
            let mut features = [0.3f32; FEATURE_DIM];
            features[0] =
                if positive { 0.8 } else { 0.2 } + 0.01 * ((f * 7 + t as usize) % 5) as f32;
            out.push(FrameRow {
                sequence: format!("seq-{t}"),
                environment: "library".into(),
                track: 0,
                frame: f as u32,
                time: f as f64 / 15.0,
                features,
                label: u8::from(positive),
            });
        }
    }
    out
}

#[test]
fn train_then_eval_from_the_command_line() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli_intent");
    std::fs::create_dir_all(&dir).unwrap();
    let data = dir.join("rows.jsonl");
    write_jsonl(&data, &rows()).unwrap();
    let model = dir.join("model");
    let output = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args([
            "intent", "train", "--arch", "gru", "--hidden", "16", "--epochs", "15", "--data",
        ])
        .arg(&data)
        .arg("--out")
        .arg(&model)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(
        model.join("intent-model.json").is_file() && model.join("weights.safetensors").is_file()
    );
    let output = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args(["intent", "eval", "--json", "--data"])
        .arg(&data)
        .arg("--model")
        .arg(&model)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(report["frames"].as_u64(), Some(240));
    assert_eq!(report["windows"].as_u64(), Some(8 * 16));
    // A separable rule: the trained model ranks frames well above chance.
    assert!(report["frame"]["auroc"].as_f64().unwrap() > 0.8, "{report}");
    for level in ["frame", "sequence"] {
        for metric in ["auroc", "macro_f1", "balanced_accuracy"] {
            let v = report[level][metric].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&v), "{level} {metric} = {v}");
        }
    }
}

#[test]
fn bad_rows_file_fails_with_file_and_line() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli_intent");
    std::fs::create_dir_all(&dir).unwrap();
    let data = dir.join("bad.jsonl");
    std::fs::write(
        &data,
        "{\"format\": \"hri-bench-frames\", \"version\": 1}\n{\"sequence\": 3}\n",
    )
    .unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args(["intent", "train", "--out", "/tmp/never", "--data"])
        .arg(&data)
        .output()
        .unwrap();
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("bad.jsonl:2"), "{stderr}");
}
