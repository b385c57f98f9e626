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
    // Oracle figures are a pre-filter, and the report says so.
    assert!(
        html.contains("a pre-filter"),
        "the oracle's figures pass for run's"
    );
    assert_eq!(sweep["oracle_pre_filter"], true);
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

/// The tune/run invariant: on full-perception traces, every setting's predicted verdict,
/// latencies and false alarms are what `replay` gives with that detector (checked by
/// `--verify-replay`) and what `run --no-greet --detector` gives on the same cases. The
/// facing-only fixture detector (a known behaviour, not a trained model's) has probabilities
/// that vary with the person's pose, so settings pass and fail.
#[test]
fn tune_predicts_what_run_gives_with_each_setting() {
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli_tune_invariant");
    let _ = std::fs::remove_dir_all(&out);
    let bench = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_hri-bench"))
            .args(args)
            .current_dir(package_dir())
            .output()
            .unwrap()
    };
    let fixtures = out.join("fixtures");
    common::assert_succeeded(&bench(&["fixtures", fixtures.to_str().unwrap()]));
    let model = fixtures.join("facing-only.onnx");
    let model = model.to_str().unwrap();
    let suite = "scenarios/suites/library/direct-approach.toml";
    let tuned = bench(&[
        "tune",
        suite,
        "--variants",
        "2",
        "--model",
        model,
        "--tau",
        "0.3:0.9:0.15",
        "--k-run",
        "1:13:4",
        "--verify-replay",
        "3",
        "--out",
        out.to_str().unwrap(),
    ]);
    common::assert_succeeded(&tuned);
    let stderr = String::from_utf8_lossy(&tuned.stderr);
    assert!(stderr.contains("verified: `replay`"), "{stderr}");
    assert!(out.join("traces-facing-only.onnx.mcap").exists());
    let verdicts: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("verdicts-facing-only.onnx.json")).unwrap())
            .unwrap();
    let verdicts = verdicts.as_array().unwrap();
    assert_eq!(verdicts.len(), 5 * 4);
    // One setting that passes every case and one that fails some, when the sweep has both.
    let passes = |v: &serde_json::Value| {
        v["cases"]
            .as_array()
            .unwrap()
            .iter()
            .all(|c| c["passed"] == true)
    };
    let chosen: Vec<&serde_json::Value> = [
        verdicts.iter().find(|v| passes(v)),
        verdicts.iter().find(|v| !passes(v)),
    ]
    .into_iter()
    .flatten()
    .collect();
    assert!(!chosen.is_empty());
    for (index, predicted) in chosen.into_iter().enumerate() {
        let setting = &predicted["setting"];
        let detector = out.join(format!("detector-{index}.toml"));
        std::fs::write(
            &detector,
            format!(
                "[detector]\ntau = {}\nk_run = {}\nwindow = {}\n",
                setting["tau"], setting["k_run"], setting["window"]
            ),
        )
        .unwrap();
        let report = out.join(format!("run-{index}"));
        let run = bench(&[
            "run",
            suite,
            "--variants",
            "2",
            "--model",
            model,
            "--no-greet",
            "--detector",
            detector.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ]);
        let live: serde_json::Value = serde_json::from_slice(
            &std::fs::read(report.join("report.json"))
                .unwrap_or_else(|_| panic!("{}", String::from_utf8_lossy(&run.stderr))),
        )
        .unwrap();
        for (case, scored) in predicted["cases"]
            .as_array()
            .unwrap()
            .iter()
            .zip(live["scenarios"].as_array().unwrap())
        {
            assert_eq!(case["name"], scored["name"]);
            assert_eq!(
                case["passed"], scored["passed"],
                "{setting}: {case} vs {scored}"
            );
            assert_eq!(case["reasons"], scored["reasons"], "{setting}");
            let latencies: Vec<&serde_json::Value> = scored["people"]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| &p["onset_latency_ms"])
                .collect();
            assert_eq!(
                case["latency_ms"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .collect::<Vec<_>>(),
                latencies,
                "{setting}"
            );
            let false_alarms = scored["decisions"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|d| {
                    ["early_false_alarm", "false_alarm", "spurious"]
                        .contains(&d["kind"].as_str().unwrap())
                })
                .count();
            assert_eq!(case["false_alarms"], false_alarms, "{setting}");
        }
    }
}
