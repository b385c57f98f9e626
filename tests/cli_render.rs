//! End-to-end: `hri-bench render` writes a PNG and truth a person can use.
//! Needs the MakeHuman assets that `scripts/setup` extracts.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

mod common;

use std::path::PathBuf;
use std::process::Command;

fn out_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli_render");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn render_writes_a_png_and_truth_in_the_documented_shape() {
    let dir = out_dir();
    let (png, truth) = (dir.join("two.png"), dir.join("two.json"));
    let output = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args(["render", "--people", "2", "--distance", "3"])
        .arg("--out")
        .arg(&png)
        .arg("--truth")
        .arg(&truth)
        .output()
        .unwrap();
    common::assert_succeeded(&output);
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    let truth: serde_json::Value = serde_json::from_slice(&std::fs::read(&truth).unwrap()).unwrap();
    assert_eq!(
        (truth["width"].as_u64(), truth["height"].as_u64()),
        (Some(640), Some(480))
    );
    let people = truth["people"].as_array().unwrap();
    assert_eq!(people.len(), 2);
    let mut centres = Vec::new();
    for person in people {
        let b: Vec<f64> = person["box"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(b.len(), 4);
        assert!(
            b[3] > 150.0 && b[3] < 480.0,
            "a 1.7 m person at 3 m is ~300 px tall: {b:?}"
        );
        centres.push(b[0] + b[2] / 2.0);
        assert_eq!(
            person["face_box"].as_array().unwrap().len(),
            4,
            "they face the camera"
        );
        let keypoints = person["keypoints"].as_array().unwrap();
        assert_eq!(keypoints.len(), 17);
        let visible = keypoints
            .iter()
            .filter(|k| k[2].as_f64() == Some(2.0))
            .count();
        assert!(visible >= 13, "{visible} of 17 visible");
        // Every visible keypoint lies inside the person's box.
        for k in keypoints.iter().filter(|k| k[2].as_f64() == Some(2.0)) {
            let (x, y) = (k[0].as_f64().unwrap(), k[1].as_f64().unwrap());
            assert!(
                x >= b[0] - 2.0
                    && x <= b[0] + b[2] + 2.0
                    && y >= b[1] - 2.0
                    && y <= b[1] + b[3] + 2.0
            );
        }
    }
    assert!(
        (centres[0] - centres[1]).abs() > 60.0,
        "side by side: {centres:?}"
    );
}

#[test]
fn unknown_expression_and_missing_assets_fail_clearly() {
    let dir = out_dir();
    let output = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args(["render", "--expression", "smug", "--out"])
        .arg(dir.join("x.png"))
        .output()
        .unwrap();
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("smug") && stderr.contains("happy"),
        "{stderr}"
    );
    let output = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args(["render", "--assets", "/nonexistent/mpfb2", "--out"])
        .arg(dir.join("y.png"))
        .output()
        .unwrap();
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("/nonexistent/mpfb2") && stderr.contains("scripts/setup"),
        "{stderr}"
    );
}
