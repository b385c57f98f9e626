//! `hri-bench generate`: the same seed writes the same scenario files, every one loads, binds
//! and runs, and bad arguments are refused by name.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

mod common;

use std::path::{Path, PathBuf};

use common::hri_bench as run;

fn scenario_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

#[test]
fn the_same_seed_writes_the_same_cases_and_each_runs() {
    let (a, b) = (
        common::out_dir("generate", "a"),
        common::out_dir("generate", "b"),
    );
    for dir in [&a, &b] {
        let output = run(&[
            "generate",
            "--count",
            "4",
            "--seed",
            "9",
            "--out",
            dir.to_str().unwrap(),
        ]);
        common::assert_succeeded(&output);
        let stdout = String::from_utf8_lossy(&output.stdout);
        assert!(stdout.contains("looks at the robot"), "{stdout}");
    }
    let (files_a, files_b) = (scenario_files(&a), scenario_files(&b));
    assert_eq!(files_a.len(), 4);
    for (x, y) in files_a.iter().zip(&files_b) {
        assert_eq!(x.file_name(), y.file_name());
        assert_eq!(
            std::fs::read(x).unwrap(),
            std::fs::read(y).unwrap(),
            "{x:?}"
        );
    }
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("generated.json")).unwrap()).unwrap();
    assert_eq!(manifest["cases"].as_array().unwrap().len(), 4);
    // Another seed draws other cases.
    let c = common::out_dir("generate", "c");
    common::assert_succeeded(&run(&[
        "generate",
        "--count",
        "1",
        "--seed",
        "10",
        "--out",
        c.to_str().unwrap(),
    ]));
    assert_ne!(
        std::fs::read(&scenario_files(&c)[0]).unwrap(),
        std::fs::read(&files_a[0]).unwrap()
    );

    // Every case binds as a shipped script does, and one runs end to end.
    let check = run(&["check", a.to_str().unwrap()]);
    common::assert_succeeded(&check);
    let report = common::out_dir("generate", "report");
    let output = run(&[
        "run",
        files_a[0].to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(
        matches!(output.status.code(), Some(0 | 1)),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let json = common::read_report(&report, &output);
    assert!(
        json["scenarios"][0]["frames"].as_u64().unwrap() > 100,
        "{json}"
    );
}

#[test]
fn bad_arguments_are_refused_by_name() {
    let out = common::out_dir("generate", "bad");
    for (args, expected) in [
        (vec!["--count", "0"], "--count 0"),
        (vec!["--max-people", "5"], "--max-people 5"),
    ] {
        let mut all = vec!["generate", "--out", out.to_str().unwrap()];
        all.extend(args);
        let output = run(&all);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(
            !output.status.success() && stderr.contains(expected),
            "{stderr}"
        );
    }
}

/// `--faults` writes the spec into every case, where `run` reads it; a bad one is refused.
#[test]
fn generated_cases_carry_their_faults() {
    let dir = common::out_dir("generate", "faults");
    common::assert_succeeded(&run(&[
        "generate",
        "--count",
        "2",
        "--faults",
        "drop=0.1,burst=2",
        "--out",
        dir.to_str().unwrap(),
    ]));
    for file in scenario_files(&dir) {
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(text.contains("faults = \"drop=0.1,burst=2\"\n"), "{text}");
        hri_scenarios::load(&file).unwrap();
    }
    let output = run(&[
        "generate",
        "--faults",
        "smoke=1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&output.stderr).contains("unknown fault"));
}
