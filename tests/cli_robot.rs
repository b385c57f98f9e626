//! End-to-end: the `hri-bench` binary's robot and bench subcommands, as a user runs them.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use std::process::{Command, Output};

/// This package's folder, read when the test runs: cargo may reuse a binary built in another
/// checkout that shares the target folder, with that checkout's path compiled in.
fn package_dir() -> std::path::PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .expect("cargo sets CARGO_MANIFEST_DIR when it runs a test")
        .into()
}

fn hri_bench(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args(args)
        .output()
        .expect("the hri-bench binary runs")
}

fn json(output: &Output) -> serde_json::Value {
    assert!(
        output.status.success(),
        "exit {:?}\nstderr: {}",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("stdout is JSON")
}

#[test]
fn help_lists_the_subcommands() {
    let output = hri_bench(&["--help"]);
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success());
    for needle in ["robot", "bench"] {
        assert!(text.contains(needle), "{text}");
    }
    let robot_help = String::from_utf8_lossy(&hri_bench(&["robot", "--help"]).stdout).into_owned();
    assert!(
        robot_help.contains("info") && robot_help.contains("demo"),
        "{robot_help}"
    );
}

#[test]
fn robot_info_json_has_the_documented_shape() {
    let info = json(&hri_bench(&["robot", "info", "--json"]));
    let joints = info["joints"].as_array().unwrap();
    assert_eq!(joints.len(), 7); // six revolute + the fixed camera mount
    for field in [
        "name", "type", "parent", "child", "axis", "lower", "upper", "velocity", "effort",
    ] {
        assert!(joints[0].get(field).is_some(), "missing {field}");
    }
    assert_eq!(joints[0]["name"], "joint1");
    assert_eq!(joints[0]["type"], "revolute");
    assert_eq!(joints[6]["type"], "fixed");
    let position: Vec<f64> = info["flange_at_zero"]["position"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let expected = [0.0, -0.137, 0.523];
    for (got, want) in position.iter().zip(expected) {
        assert!((got - want).abs() < 1e-3, "{position:?}");
    }
    assert_eq!(info["flange_at_zero"]["rpy"].as_array().unwrap().len(), 3);
}

#[test]
fn robot_info_reads_a_urdf_file_and_prints_a_table() {
    let urdf = package_dir()
        .join("urdf/mycobot_320.urdf")
        .display()
        .to_string();
    let output = hri_bench(&["robot", "info", &urdf]);
    assert!(output.status.success());
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(
        text.contains("joint6") && text.contains("revolute"),
        "{text}"
    );
    assert!(text.contains("flange 'link6'"), "{text}");
}

#[test]
fn bad_urdf_exits_non_zero_naming_file_and_line() {
    let urdf = package_dir()
        .join("robot/tests/fixtures/unknown_joint_type.urdf")
        .display()
        .to_string();
    let output = hri_bench(&["robot", "info", &urdf]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("unknown_joint_type.urdf:7"), "{stderr}");
    assert!(stderr.contains("revolut"), "{stderr}");
}

#[test]
fn harmless_elements_are_printed_as_warnings() {
    let urdf = package_dir()
        .join("robot/tests/fixtures/harmless_extras.urdf")
        .display()
        .to_string();
    let output = hri_bench(&["robot", "info", &urdf]);
    assert!(output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("warning:") && stderr.contains("<transmission>"),
        "{stderr}"
    );
}

#[test]
fn demo_tracks_and_is_bit_identical_across_processes() {
    let first = json(&hri_bench(&["robot", "demo", "--json"]));
    let second = json(&hri_bench(&["robot", "demo", "--json"]));
    assert_eq!(first["trajectory_digest"], second["trajectory_digest"]);
    assert_eq!(
        first["final_joint_positions"],
        second["final_joint_positions"]
    );
    assert!(first["steps"].as_u64().unwrap() > 1000);
    assert!(first["max_tracking_error_at_rest_rad"].as_f64().unwrap() < 1e-3);
    assert!(first["steps_per_second"].as_f64().unwrap() > 0.0);
    assert!(first["legs"].as_array().unwrap().len() >= 5);
}

#[test]
fn physics_bench_reports_both_cases() {
    let report = json(&hri_bench(&[
        "bench",
        "physics",
        "--seconds",
        "0.2",
        "--json",
    ]));
    let cases = report["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 2);
    for case in cases {
        assert!(case["steps"].as_u64().unwrap() > 0);
    }
    assert!(report["ratio_with_people_to_alone"].as_f64().unwrap() > 0.0);
}

#[test]
fn bad_arguments_exit_non_zero() {
    let output = hri_bench(&["bench", "physics", "--seconds=0"]);
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("--seconds"));
    // Zero perception threads is refused up front, not by a node that never gets ready.
    let output = hri_bench(&["run", "scenarios/suites/library", "--threads", "0"]);
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("--threads"));
}
