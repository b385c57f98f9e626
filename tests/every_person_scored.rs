//! No person in a shipped regression script goes unscored, and none escapes a detector that
//! says "intent" about everyone. The first variants of every file run with full perception
//! (the real networks over ONNX Runtime) and a fixture detector whose behaviour is known
//! without training (`hri-bench fixtures`). Needs what `scripts/setup` installs.
//!
//! - **never-on**: every person must be scored on at least a decision's worth of frames
//!   (`score::MIN_SCORED_FRAMES`). The arm only follows people and never greets, so what the
//!   camera sees is the script's doing, not a detector's: a script in which the tracker never
//!   gives a detector its chance on someone cannot fail it on them, and is refused here.
//! - **always-on**: it must raise a false alarm on every person without intent whom it is
//!   scored on, whether its track rose on them or was handed to them already decided.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

mod common;

use std::path::PathBuf;
use std::process::Command;

use serde_json::Value;

/// Variants of each file run.
const VARIANTS: u32 = 3;

/// Runs the shipped suites' first variants with fixture `detector`; returns the report. Both
/// fixtures fail some script, so the run must exit non-zero.
fn run_suites(detector: &str) -> Value {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("every-person-{detector}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let bench = env!("CARGO_BIN_EXE_hri-bench");
    common::assert_succeeded(
        &Command::new(bench)
            .arg("fixtures")
            .arg(&dir)
            .output()
            .unwrap(),
    );
    let report_dir = dir.join("report");
    let output = Command::new(bench)
        .args([
            "run",
            "scenarios/suites",
            "--variants",
            &VARIANTS.to_string(),
        ])
        .arg("--model")
        .arg(dir.join(format!("{detector}.onnx")))
        .arg("--report")
        .arg(&report_dir)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let report = common::read_report(&report_dir, &output);
    assert!(!output.status.success(), "{detector} passed the suites");
    let cases = report["scenarios"].as_array().unwrap();
    assert!(
        cases.len() >= 19 * VARIANTS as usize,
        "{} cases",
        cases.len()
    );
    // The case says so whenever someone is untested.
    for case in cases {
        let people = case["people"].as_array().unwrap();
        let named = people.iter().filter(|p| p["untested"] == true).count();
        assert_eq!(
            case["warnings"].as_array().unwrap().len(),
            named,
            "{}: {}",
            case["name"],
            case["warnings"]
        );
    }
    report
}

/// `name person id: what` for each person of each case that `pick` selects.
fn people_where(report: &Value, pick: impl Fn(&Value) -> bool, what: &str) -> Vec<String> {
    let mut found = Vec::new();
    for case in report["scenarios"].as_array().unwrap() {
        for person in case["people"].as_array().unwrap() {
            if pick(person) {
                found.push(format!(
                    "{} person {}: {}",
                    case["name"].as_str().unwrap(),
                    person["id"],
                    person[what]
                ));
            }
        }
    }
    found
}

#[test]
fn every_person_of_every_shipped_script_is_scored() {
    let report = run_suites("never-on");
    let untested = people_where(&report, |p| p["untested"] == true, "coverage");
    assert!(
        untested.is_empty(),
        "people no detector is scored on (move them into view or drop them):\n{}",
        untested.join("\n")
    );
    assert_eq!(report["summary"]["untested_people"], 0);
}

#[test]
fn always_on_raises_a_false_alarm_on_every_scored_person_without_intent() {
    let report = run_suites("always-on");
    let escaped = people_where(
        &report,
        |p| p["intends"] == false && p["untested"] == false && p["false_alarms"] == 0,
        "tracks",
    );
    assert!(
        escaped.is_empty(),
        "people without intent on whom always-on raised no false alarm:\n{}",
        escaped.join("\n")
    );
}
