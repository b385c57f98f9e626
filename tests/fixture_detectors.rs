//! A criterion that cannot fail is a bug: each reference detector (`hri-bench fixtures`) runs
//! through `hri-bench run` on regression scenarios its cue cannot pass, and fails them; the
//! constant ones score a frame and sequence AUROC of exactly 0.5 (the metrics score only the
//! frames where the detector had its chance, so the bench's gating cannot lift them). Needs
//! what `scripts/setup` installs.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn out_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fixture-detectors");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `scenario` (variant 0) with `model`; returns the exit success and the report.
fn run(model: &Path, scenario: &str, report: &Path) -> (bool, Value) {
    let output = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args(["run", scenario, "--variants", "1", "--model"])
        .arg(model)
        .arg("--report")
        .arg(report)
        .current_dir(
            std::env::var("CARGO_MANIFEST_DIR")
                .expect("cargo sets CARGO_MANIFEST_DIR when it runs a test"),
        )
        .output()
        .unwrap();
    (
        output.status.success(),
        common::read_report(report, &output),
    )
}

fn reasons(report: &Value) -> String {
    report["scenarios"][0]["reasons"].to_string()
}

#[test]
fn every_reference_detector_fails_what_its_cue_cannot_pass() {
    let dir = out_dir();
    let written = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .arg("fixtures")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        written.status.success(),
        "{}",
        String::from_utf8_lossy(&written.stderr)
    );
    let model = |name: &str| dir.join(format!("{name}.onnx"));
    let direct = "scenarios/suites/library/direct-approach.toml";

    // Always on: decides on everyone it sees, the passer included.
    let (passed, report) = run(
        &model("always-on"),
        "scenarios/suites/library/pass-by.toml",
        &dir.join("always-pass-by"),
    );
    assert!(!passed, "always-on passed the pass-by");
    assert!(
        reasons(&report).contains("false alarm"),
        "{}",
        reasons(&report)
    );
    // On an approach it decides long before the onset: an early false alarm. Its metrics are
    // those of a constant: AUROC exactly 0.5, whatever the gating.
    let (passed, report) = run(&model("always-on"), direct, &dir.join("always-direct"));
    assert!(!passed, "always-on passed the direct approach");
    assert!(
        reasons(&report).contains("early false alarm"),
        "{}",
        reasons(&report)
    );
    for level in ["frame_metrics", "sequence_metrics"] {
        assert_eq!(
            report["summary"][level]["auroc"], 0.5,
            "{level}: {}",
            report["summary"]
        );
    }

    // Never on: misses the approach, AUROC 0.5 too.
    let (passed, report) = run(&model("never-on"), direct, &dir.join("never-direct"));
    assert!(!passed, "never-on passed the direct approach");
    assert!(
        reasons(&report).contains("never detected"),
        "{}",
        reasons(&report)
    );
    assert_eq!(report["summary"]["frame_metrics"]["auroc"], 0.5);

    // Smile only: a neutral face that approaches is missed.
    let (passed, report) = run(
        &model("smile-only"),
        "scenarios/suites/library/late-look-approach.toml",
        &dir.join("smile-late-look"),
    );
    assert!(!passed, "smile-only passed the neutral late-look approach");
    assert!(
        reasons(&report).contains("person 0"),
        "{}",
        reasons(&report)
    );

    // Facing only: a person who faces the robot without intent is a false alarm.
    let (passed, report) = run(
        &model("facing-only"),
        "scenarios/suites/negatives/wave-to-someone-behind.toml",
        &dir.join("facing-wave"),
    );
    assert!(
        !passed,
        "facing-only passed the wave at someone behind the robot"
    );
    assert!(
        reasons(&report).contains("false alarm"),
        "{}",
        reasons(&report)
    );
}
