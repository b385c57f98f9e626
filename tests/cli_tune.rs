//! End-to-end: `hri-bench tune` on oracle traces writes the sweep, the recommended detector
//! config (which `run --detector` reads), plots as SVG and PNG, and an HTML report; a second
//! run with one more τ reuses the cached traces.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

mod common;

use std::path::PathBuf;
use std::process::Command;

/// This package's folder, read when the test runs: cargo may reuse a binary built in another
/// checkout that shares the target folder, with that checkout's path compiled in.
fn package_dir() -> std::path::PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .expect("cargo sets CARGO_MANIFEST_DIR when it runs a test")
        .into()
}

#[test]
fn tune_writes_a_recommendation_plots_and_a_report() {
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli_tune");
    let _ = std::fs::remove_dir_all(&out);
    let run = |taus: &str| {
        Command::new(env!("CARGO_BIN_EXE_hri-bench"))
            .args([
                "tune",
                "scenarios/suites/library",
                "--oracle",
                "--variants",
                "1",
            ])
            .args([
                "--tau",
                taus,
                "--k-run",
                "1:15",
                "--max-false-alarms-per-min",
                "0.5",
            ])
            .arg("--out")
            .arg(&out)
            .current_dir(package_dir())
            .output()
            .unwrap()
    };
    let first = run("0.3:0.9:0.1");
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let second = run("0.3:0.95:0.05");
    assert!(second.status.success());
    assert!(
        String::from_utf8_lossy(&second.stderr).contains("reusing"),
        "traces were not cached"
    );
    let sweep: serde_json::Value = serde_json::from_slice(
        &std::fs::read(named(&out, "sweep-default-gru-multimodal-", ".json")).unwrap(),
    )
    .unwrap();
    assert_eq!(sweep["settings"], 14 * 15);
    let best = &sweep["recommended"];
    assert!(best["false_alarms_per_min"].as_f64().unwrap() <= 0.5);
    for plot in [
        "roc-frame",
        "roc-sequence",
        "precision-recall",
        "tradeoff",
        "aligned-at-onset",
    ] {
        for ext in ["svg", "png"] {
            let len = std::fs::metadata(out.join(format!("{plot}.{ext}")))
                .unwrap()
                .len();
            assert!(len > 1000, "{plot}.{ext}: {len} bytes");
        }
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("tradeoff.svg") && html.contains("Recommended"));
    // Chosen and scored on the same traces: the report says its figures are in-sample.
    assert!(
        html.contains("in-sample"),
        "the report hides that it scores itself"
    );
    assert_eq!(sweep["in_sample"], true);

    // With another suite to validate on, the recommendation is scored there too.
    let validated = out.join("validated");
    let output = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args([
            "tune",
            "scenarios/suites/library",
            "--oracle",
            "--variants",
            "1",
        ])
        .args(["--tau", "0.3:0.9:0.1", "--k-run", "3:9"])
        .args(["--validate", "scenarios/suites/negatives", "--out"])
        .arg(&validated)
        .current_dir(package_dir())
        .output()
        .unwrap();
    common::assert_succeeded(&output);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(stdout.contains("(out of sample)"), "{stdout}");
    let html = std::fs::read_to_string(validated.join("report.html")).unwrap();
    assert!(html.contains("id=\"validation\"") && html.contains("negatives (validation)"));
    let sweep: serde_json::Value = serde_json::from_slice(
        &std::fs::read(named(&validated, "sweep-default-gru-multimodal-", ".json")).unwrap(),
    )
    .unwrap();
    assert_eq!(sweep["in_sample"], false);
    assert!(sweep["validation"]["recommended"]["false_alarms_per_min"].is_number());

    // The snippet is what the intent node reads: `run --detector` accepts it.
    let detector = named(&out, "detector-default-gru-multimodal-", ".toml");
    let text = std::fs::read_to_string(&detector).unwrap();
    assert!(text.contains("[detector]") && text.contains("k_run"));
    let bad = out.join("bad-detector.toml");
    std::fs::write(&bad, "[detector]\ntau = 0.5\nk_run = 0\n").unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args([
            "run",
            "scenarios/suites/library/pass-by.toml",
            "--variants",
            "1",
            "--detector",
        ])
        .arg(&bad)
        .current_dir(package_dir())
        .output()
        .unwrap();
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("bad-detector.toml"));
}

/// The one file in `dir` named `prefix…suffix` (the default model's folder name carries a
/// digest of the suites).
fn named(dir: &std::path::Path, prefix: &str, suffix: &str) -> std::path::PathBuf {
    let found: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let name = p.file_name().unwrap().to_string_lossy();
            name.starts_with(prefix) && name.ends_with(suffix)
        })
        .collect();
    assert_eq!(
        found.len(),
        1,
        "{prefix}*{suffix} in {}: {found:?}",
        dir.display()
    );
    found[0].clone()
}
