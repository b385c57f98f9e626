//! `--faults`: camera faults injected into a run's frames are seeded by the case, listed in its
//! report frame by frame, and change what the nodes see: a dropped frame is never delivered.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

mod common;

use common::hri_bench as run;

const SPEC: &str = "drop=0.2,burst=2,freeze=0.1,black=0.05,flicker=0.3";

#[test]
fn faults_are_seeded_listed_and_dropped_frames_never_delivered() {
    let dir = common::out_dir("faults", "run");
    let scenario = dir.join("walk.toml");
    std::fs::write(&scenario, common::walk_up("faulty-walk", 5, 4.0, 0.0)).unwrap();
    let mut reports = Vec::new();
    for attempt in ["a", "b"] {
        let report = dir.join(attempt);
        let trace = dir.join(format!("{attempt}.mcap"));
        let output = run(&[
            "run",
            scenario.to_str().unwrap(),
            "--faults",
            SPEC,
            "--report",
            report.to_str().unwrap(),
            "--record",
            trace.to_str().unwrap(),
            "--trace-clock",
            "sim",
        ]);
        let json = common::read_report(&report, &output);
        let case = &json["scenarios"][0];
        let faults = &case["faults"];
        let dropped = faults["dropped"].as_array().unwrap().len() as u64;
        assert!(dropped > 0, "{faults}");
        assert!(!faults["frozen"].as_array().unwrap().is_empty(), "{faults}");
        assert_eq!(
            faults["spec"].as_str().unwrap(),
            "drop=0.2,burst=2,freeze=0.1,black=0.05,flicker=0.3"
        );
        // Every frame is run and scored, but the dropped ones never reach a node.
        let frames = case["frames"].as_u64().unwrap();
        let check = hri_bench::wire::trace::check_trace(&trace).unwrap();
        assert_eq!(check.frames as u64, frames - dropped, "{faults}");
        let markdown = std::fs::read_to_string(report.join("report.md")).unwrap();
        assert!(
            markdown.contains(
                "(faults `drop=0.2,burst=2,freeze=0.1,black=0.05,flicker=0.3`): dropped frames "
            ),
            "{markdown}"
        );
        reports.push(common::comparable(json));
    }
    assert_eq!(
        reports[0], reports[1],
        "the same seed gave other faults or scores"
    );
}

#[test]
fn a_bad_fault_spec_is_refused_by_name() {
    let output = run(&[
        "run",
        "scenarios/suites/library/direct-approach.toml",
        "--faults",
        "smoke=0.1",
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{stderr}");
    assert!(
        stderr.contains("--faults smoke=0.1") && stderr.contains("unknown fault"),
        "{stderr}"
    );
}

/// A file's own `faults` apply without `--faults`, in place of it; a bad one is refused naming
/// the file; delivery faults (jitter, reordering) need real time, where they are listed.
#[test]
fn a_file_carries_its_own_faults_and_delivery_faults_run_in_real_time() {
    let dir = common::out_dir("faults", "file");
    let with_faults = |name: &str, faults: &str| {
        let path = dir.join(format!("{name}.toml"));
        let text = common::walk_up(name, 9, 4.0, 0.0).replacen(
            "duration = 3.0",
            &format!("faults = \"{faults}\"\nduration = 3.0"),
            1,
        );
        std::fs::write(&path, text).unwrap();
        path
    };
    let own = with_faults("own-faults", "drop=0.3,burst=2");
    let report = dir.join("own");
    let output = run(&[
        "run",
        own.to_str().unwrap(),
        "--faults",
        "black=0.5",
        "--report",
        report.to_str().unwrap(),
    ]);
    let faults = common::read_report(&report, &output)["scenarios"][0]["faults"].clone();
    assert!(
        faults["spec"]
            .as_str()
            .unwrap()
            .starts_with("drop=0.3,burst=2,"),
        "{faults}"
    );
    assert!(
        !faults["dropped"].as_array().unwrap().is_empty(),
        "{faults}"
    );
    assert!(
        faults["black"].as_array().unwrap().is_empty(),
        "the file's faults replace --faults"
    );

    let bad = with_faults("bad-faults", "drop=2");
    let output = run(&["run", bad.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("bad-faults.toml") && stderr.contains("faults = \"drop=2\""),
        "{stderr}"
    );

    let late = with_faults("late-frames", "jitter=30,reorder=0.3");
    let output = run(&["run", late.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("late-frames.toml") && stderr.contains("--mode realtime"),
        "{stderr}"
    );
    let report = dir.join("realtime");
    let output = run(&[
        "run",
        late.to_str().unwrap(),
        "--mode",
        "realtime",
        "--report",
        report.to_str().unwrap(),
    ]);
    let case = common::read_report(&report, &output)["scenarios"][0].clone();
    let faults = &case["faults"];
    let reordered = faults["reordered"].as_array().unwrap();
    assert!(reordered.len() > 3, "{faults}");
    let delay = faults["max_delay_ms"].as_f64().unwrap();
    assert!(delay > 0.0 && delay <= 30.0, "{faults}");
    assert_eq!(case["frames"].as_u64(), Some(45), "every frame ran: {case}");
    let markdown = std::fs::read_to_string(report.join("report.md")).unwrap();
    assert!(markdown.contains("delivered after the next"), "{markdown}");
}
