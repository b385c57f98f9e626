//! `hri-bench bench soak` on a few oracle cases: one RSS sample per case, JSON alone on stdout,
//! the growth figure finite. (The 1,000-case figure is a local run: see the README.) Needs the
//! default model.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

mod common;

use std::process::Command;

#[test]
fn a_short_soak_samples_memory_after_every_case() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("soak");
    let output = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args([
            "bench",
            "soak",
            "--oracle-cases",
            "6",
            "--perception-cases",
            "0",
            "--json",
        ])
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    common::assert_succeeded(&output);
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let parts = report["parts"].as_array().unwrap();
    assert_eq!(parts.len(), 1);
    let oracle = &parts[0];
    assert_eq!(oracle["part"], "oracle");
    assert_eq!(oracle["cases"], 6);
    let samples = oracle["rss_mib"].as_array().unwrap();
    assert_eq!(samples.len(), 6);
    for (index, sample) in samples.iter().enumerate() {
        assert_eq!(sample[0].as_u64().unwrap(), index as u64 + 1);
        assert!(sample[1].as_f64().unwrap() > 10.0, "{sample}");
    }
    assert!(
        oracle["growth_mib_per_100_cases"]
            .as_f64()
            .unwrap()
            .is_finite()
    );
    // The intent model really decided on some of the shipped cases (a soak of a loop that
    // does nothing would measure nothing).
    assert!(oracle["frames"].as_u64().unwrap() > 6 * 30);
    assert!(
        oracle["cases_with_a_decision"].as_u64().unwrap() >= 1,
        "{oracle}"
    );
    for file in ["soak.json", "rss.svg", "rss.png"] {
        assert!(dir.join(file).is_file(), "{file}");
    }
}
