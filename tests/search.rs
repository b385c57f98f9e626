//! `hri-bench search` and `suite add`: a search finds a detector's failures, confirms them with
//! full perception, keeps each as a scenario file that fails again when run, resumes from its
//! folder, refuses another search's folder by name; a kept failure becomes a suite's script.
//!
//! The detectors are the bench's fixtures (always-on, smile-only), whose verdicts follow from
//! their read-out, not from how well a trained model does.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

mod common;

use std::path::Path;

use common::hri_bench as run;

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap_or_else(|e| panic!("{path:?}: {e}")))
        .unwrap()
}

fn search(model: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "search",
        "scenarios/search/passer.toml",
        "--model",
        model.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--batch",
        "4",
    ];
    args.extend_from_slice(extra);
    run(&args)
}

/// Runs `file` with `model` twice; both fail alike; returns the reasons.
fn fails_again(file: &Path, model: &Path) -> serde_json::Value {
    let mut reasons = Vec::new();
    for attempt in ["again-1", "again-2"] {
        let report = common::out_dir("search", attempt);
        let output = run(&[
            "run",
            file.to_str().unwrap(),
            "--model",
            model.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ]);
        assert_eq!(output.status.code(), Some(1), "{file:?} passed");
        reasons.push(common::read_report(&report, &output)["scenarios"][0]["reasons"].clone());
    }
    assert_eq!(reasons[0], reasons[1]);
    reasons.swap_remove(0)
}

/// The planted weaknesses are found within the stated budgets (the default seed), confirmed
/// with full perception, and each kept file fails again when run.
#[test]
fn planted_weaknesses_are_found_and_their_files_fail_again() {
    let fixtures = common::out_dir("search", "planted-fixtures");
    common::assert_succeeded(&run(&["fixtures", fixtures.to_str().unwrap()]));
    for (target, detector, method, budget) in [
        ("approach", "misses-fast", "uniform", "12"),
        ("passer", "fires-on-glance", "cem", "60"),
    ] {
        let model = fixtures.join(format!("{detector}.onnx"));
        let out = common::out_dir("search", detector);
        common::assert_succeeded(&run(&[
            "search",
            &format!("scenarios/search/{target}.toml"),
            "--model",
            model.to_str().unwrap(),
            "--method",
            method,
            "--budget",
            budget,
            "--confirm",
            "3",
            "--out",
            out.to_str().unwrap(),
        ]));
        let summary = json(&out.join("summary.json"));
        let confirmed = summary["confirmations"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["failed"] == true)
            .unwrap_or_else(|| {
                panic!(
                    "{detector}: nothing confirmed: {}",
                    summary["confirmations"]
                )
            })
            .clone();
        let kept = out.join(confirmed["file"].as_str().unwrap());
        assert_eq!(
            fails_again(&kept, &model),
            confirmed["full"]["reasons"],
            "{detector}"
        );
    }
}

#[test]
fn a_search_finds_confirms_keeps_and_resumes_and_a_failure_joins_a_suite() {
    let fixtures = common::out_dir("search", "fixtures");
    common::assert_succeeded(&run(&["fixtures", fixtures.to_str().unwrap()]));
    let always_on = fixtures.join("always-on.onnx");
    let out = common::out_dir("search", "always-on");
    let output = search(
        &always_on,
        &out,
        &["--budget", "12", "--method", "cem", "--confirm", "1"],
    );
    common::assert_succeeded(&output);
    let summary = json(&out.join("summary.json"));
    let samples = summary["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 12);
    // Every passer is a false alarm for a detector that always fires: each margin negative.
    for sample in samples {
        let margin = sample["oracle"]["margin"].as_f64().unwrap();
        assert!(margin < 0.0, "{sample}");
        let file = out.join(sample["file"].as_str().unwrap());
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(
            !text.contains("uniform") && text.contains("variants = 1"),
            "{text}"
        );
    }
    assert_eq!(summary["uniform_counts"], serde_json::json!([4, 4]));
    assert_eq!(summary["failure_rate"]["value"].as_f64(), Some(1.0));
    let confirmation = &summary["confirmations"][0];
    assert_eq!(confirmation["failed"], true, "{confirmation}");
    let kept = out.join(confirmation["file"].as_str().unwrap());
    let trace = out.join(confirmation["trace"].as_str().unwrap());
    assert!(kept.is_file() && trace.is_file(), "{confirmation}");
    assert!(
        std::fs::read(out.join("coverage.png"))
            .unwrap()
            .starts_with(b"\x89PNG")
    );
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(html.contains("<b>fails</b>") && html.contains("coverage.png"));

    // The kept file fails again when run, for the same reasons, twice alike.
    assert_eq!(
        fails_again(&kept, &always_on),
        confirmation["full"]["reasons"]
    );

    // A larger budget goes on from the recorded samples; they stay as they were.
    let before = std::fs::read_to_string(out.join("samples.jsonl")).unwrap();
    common::assert_succeeded(&search(
        &always_on,
        &out,
        &["--budget", "16", "--method", "cem", "--confirm", "1"],
    ));
    let after = std::fs::read_to_string(out.join("samples.jsonl")).unwrap();
    assert!(after.starts_with(&before) && after.lines().count() == 16);
    assert_eq!(
        json(&out.join("summary.json"))["confirmations"]
            .as_array()
            .unwrap()
            .len(),
        1
    );
    // Other settings in the same folder are refused by name.
    let refused = search(&always_on, &out, &["--budget", "16", "--seed", "2"]);
    assert!(!refused.status.success());
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        stderr.contains("search.json") && stderr.contains("`seed`"),
        "{stderr}"
    );

    // The failure joins a suite with its criteria in words; a second time it is refused.
    let suite = common::out_dir("search", "suite");
    let added = run(&[
        "suite",
        "add",
        kept.to_str().unwrap(),
        suite.to_str().unwrap(),
    ]);
    common::assert_succeeded(&added);
    let script = std::fs::read_dir(&suite)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let text = std::fs::read_to_string(&script).unwrap();
    assert!(
        text.contains("# It passes when:") && text.contains("no decision on person 1"),
        "{text}"
    );
    assert!(
        text.contains("Found failing by `hri-bench search`: person 0: false alarm"),
        "{text}"
    );
    common::assert_succeeded(&run(&["check", suite.to_str().unwrap()]));
    let again = run(&[
        "suite",
        "add",
        kept.to_str().unwrap(),
        suite.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&again.stderr).contains("already has the name"));
}

/// Smile-only reads the emotion network's "happy": on oracle streams (the scripted expression)
/// the passers it fires on are the ones who smile broadly, and the search's margins say so.
#[test]
fn margins_follow_the_parameter_a_detector_is_weak_on() {
    let fixtures = common::out_dir("search", "smile-fixtures");
    common::assert_succeeded(&run(&["fixtures", fixtures.to_str().unwrap()]));
    let out = common::out_dir("search", "smile-only");
    common::assert_succeeded(&search(
        &fixtures.join("smile-only.onnx"),
        &out,
        &[
            "--budget",
            "24",
            "--method",
            "uniform",
            "--confirm",
            "0",
            "--axes",
            "person1.action2.intensity,person1.action3.speed",
        ],
    ));
    let summary = json(&out.join("summary.json"));
    let intensity = summary["settings"]["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .position(|p| p == "person1.action2.intensity")
        .unwrap();
    let (mut failed, mut passed) = (Vec::new(), Vec::new());
    for sample in summary["samples"].as_array().unwrap() {
        let value = sample["values"][intensity].as_f64().unwrap();
        if sample["oracle"]["passed"] == true {
            passed.push(value);
        } else {
            failed.push(value);
        }
    }
    assert!(
        !failed.is_empty() && !passed.is_empty(),
        "{failed:?} {passed:?}"
    );
    // With --oracle-arm the arm turns the camera to the passer on the oracle streams too: the
    // same samples, other boxes and faces, other margins.
    let turned = common::out_dir("search", "smile-only-arm");
    common::assert_succeeded(&search(
        &fixtures.join("smile-only.onnx"),
        &turned,
        &[
            "--budget",
            "24",
            "--method",
            "uniform",
            "--confirm",
            "0",
            "--oracle-arm",
        ],
    ));
    let margins = |summary: &serde_json::Value| -> Vec<f64> {
        summary["samples"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["oracle"]["margin"].as_f64().unwrap())
            .collect()
    };
    let turned_summary = json(&turned.join("summary.json"));
    assert_eq!(turned_summary["settings"]["oracle_arm"], true);
    assert_ne!(margins(&summary), margins(&turned_summary));
    let lowest_failed = failed.iter().copied().fold(f64::INFINITY, f64::min);
    let highest_passed = passed.iter().copied().fold(0.0, f64::max);
    assert!(
        lowest_failed > 0.3 && highest_passed < 1.0,
        "{failed:?} {passed:?}"
    );
}

#[test]
fn bad_targets_and_axes_are_refused_by_name() {
    let dir = common::out_dir("search", "bad");
    let fixed = dir.join("fixed.toml");
    std::fs::write(&fixed, "name = \"fixed\"\nduration = 5.0\n").unwrap();
    let out = dir.join("out");
    let output = run(&[
        "search",
        fixed.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        !output.status.success() && stderr.contains("fixed.toml"),
        "{stderr}"
    );
    assert!(stderr.contains("nothing to search"), "{stderr}");
    let output = run(&[
        "search",
        "scenarios/search/passer.toml",
        "--out",
        out.to_str().unwrap(),
        "--axes",
        "person1.start.z,person1.action3.speed",
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("--axes person1.start.z") && stderr.contains("person1.start.x"),
        "{stderr}"
    );
    let generator = dir.join("generator.toml");
    std::fs::write(&generator, "[generator]\nmax_people = 7\n").unwrap();
    let output = run(&[
        "search",
        generator.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("generator.toml") && stderr.contains("generator.max_people = 7"),
        "{stderr}"
    );
}

/// A generator target: each sample is a whole generated case, its file one `run` accepts.
#[test]
fn a_generator_target_samples_whole_cases() {
    let out = common::out_dir("search", "generator");
    common::assert_succeeded(&run(&[
        "search",
        "scenarios/generators/up-to-two.toml",
        "--budget",
        "4",
        "--method",
        "halton",
        "--confirm",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]));
    let summary = json(&out.join("summary.json"));
    assert_eq!(summary["settings"]["parameters"][0], "draw01");
    let samples = summary["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 4);
    let mut texts = Vec::new();
    for sample in samples {
        let file = out.join(sample["file"].as_str().unwrap());
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(text.contains("Generated by `hri-bench generate`"), "{text}");
        hri_scenarios::load(&file).unwrap();
        texts.push(text);
    }
    texts.dedup();
    assert_eq!(texts.len(), 4, "four points, four cases");
}
