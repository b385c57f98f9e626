//! A detector in Python joins a run: the client in `clients/python` serves the default model,
//! exported to ONNX by `hri-bench intent export`, through Python's onnxruntime as the run's
//! external intent node. In lockstep it gives the Rust node's scores: every verdict, reason,
//! decision and latency equal, every probability within [`PROBABILITY_TOLERANCE`] of the
//! hand-written GRU's.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

mod common;

use std::path::PathBuf;
use std::process::{Command, Stdio};

use common::{hri_bench as run, package_dir, runtime_python as python};

/// The exported graph on ONNX Runtime and the hand-written GRU differ by f32 rounding.
const PROBABILITY_TOLERANCE: f64 = 1e-5;

fn out_dir(name: &str) -> PathBuf {
    common::out_dir("python_client", name)
}

fn binary() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_hri-bench"))
}

/// This checkout's client (not the copy the setup installed), with `args`.
fn client(args: &[&str]) -> Command {
    let mut command = Command::new(python());
    command
        .args(["-m", "hri_bench_client"])
        .args(args)
        .env("PYTHONPATH", package_dir().join("clients/python"))
        .current_dir(package_dir());
    command
}

#[test]
fn a_python_intent_node_scores_as_the_rust_node_in_lockstep() {
    let dir = out_dir("lockstep");
    let suite = common::approach_and_pass_suite(&dir, "py");
    let onnx = dir.join("default-intent.onnx");
    let exported = run(&["intent", "export", "--out", onnx.to_str().unwrap()]);
    common::assert_succeeded(&exported);
    assert!(
        String::from_utf8_lossy(&exported.stderr).contains("ONNX Runtime matches the model"),
        "{}",
        String::from_utf8_lossy(&exported.stderr)
    );

    // The Rust intent node on the pinned model (the hand-written GRU), in this process.
    let (rust_code, rust_json, rust_trace) = common::reference_run(&suite, &dir);

    // The same suite with the Python client as the external intent node.
    let endpoint = common::free_endpoint();
    let python_report = dir.join("python");
    let python_trace = dir.join("python.mcap");
    let runner = Command::new(binary())
        .args(["run", suite.to_str().unwrap(), "--external", "intent"])
        .args(["--listen", &endpoint, "--run-id", "py-lockstep"])
        .args(["--report", python_report.to_str().unwrap()])
        .args(["--record", python_trace.to_str().unwrap()])
        .args(["--trace-clock", "sim", "--timeout", "60"])
        .current_dir(package_dir())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut node = client(&[
        "intent",
        "--model",
        onnx.to_str().unwrap(),
        "--connect",
        &endpoint,
        "--run-id",
        "py-lockstep",
    ])
    .stdout(Stdio::null())
    .stderr(std::fs::File::create(dir.join("node.stderr")).unwrap())
    .spawn()
    .unwrap();
    let output = runner.wait_with_output().unwrap();
    // The runner's stop ends the node.
    let node_status = common::wait_or_kill(&mut node, 20);
    let python_json = common::read_report(&python_report, &output);
    let node_said = std::fs::read_to_string(dir.join("node.stderr")).unwrap();
    assert!(
        node_status.is_some_and(|s| s.success()),
        "the Python node did not end cleanly on the runner's stop: {node_said}"
    );
    assert_eq!(rust_code, output.status.code(), "{node_said}");

    common::assert_same_scores(
        (rust_json, &rust_trace),
        (python_json, &python_trace),
        PROBABILITY_TOLERANCE,
    );
}

/// The client's own unit tests (the decision rule, the window, the wire, the tasks without a
/// bus) run with this checkout's code.
#[test]
fn the_python_clients_unit_tests_pass() {
    let output = Command::new(python())
        .args(["-m", "unittest", "discover", "-s", "tests"])
        .current_dir(package_dir().join("clients/python"))
        .env("PYTHONPATH", package_dir().join("clients/python"))
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
}

/// A model that does not exist fails the node at once with the file's name.
#[test]
fn a_missing_model_fails_the_python_node_with_its_name() {
    let output = client(&[
        "intent",
        "--model",
        "no-such-model.onnx",
        "--connect",
        "tcp/127.0.0.1:9",
        "--run-id",
        "x",
    ])
    .output()
    .unwrap();
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("no-such-model.onnx"), "{stderr}");
}

/// The perception + intent entry point: a Python detector that reads the raw frames answers
/// for both nodes, sees every frame with its camera info and arm state, and the run completes
/// every frame in lockstep on its answers alone.
#[test]
fn a_python_perception_and_intent_node_reads_every_frame() {
    let dir = out_dir("perception-intent");
    let scenario = dir.join("walk.toml");
    std::fs::write(&scenario, common::walk_up("py-frames", 6, 4.0, 0.0)).unwrap();
    let endpoint = common::free_endpoint();
    let report = dir.join("report");
    let runner = Command::new(binary())
        .args(["run", scenario.to_str().unwrap()])
        .args(["--external", "perception,intent", "--listen", &endpoint])
        .args(["--run-id", "py-frames", "--timeout", "30"])
        .args(["--report", report.to_str().unwrap()])
        .current_dir(package_dir())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let script = r#"
import sys
from hri_bench_client import PerceptionIntentNode, Person
seen = []
def detector(frame):
    seen.append((frame.frame, frame.image.shape, frame.camera is not None and frame.camera["frame"] == frame.frame,
                 frame.arm is not None and frame.arm["frame"] == frame.frame))
    height, width, _ = frame.image.shape
    return [Person(track_id=1, box=[0, 0, width, height], probability=0.1)]
PerceptionIntentNode(detector, sys.argv[1], sys.argv[2]).serve()
frames = [s[0] for s in seen]
print(len(seen), frames == list(range(len(seen))), all(s[2] and s[3] for s in seen), seen[0][1][2])
"#;
    let node = Command::new(python())
        .args(["-c", script, &endpoint, "py-frames"])
        .env("PYTHONPATH", package_dir().join("clients/python"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let output = runner.wait_with_output().unwrap();
    let node_output = node.wait_with_output().unwrap();
    let json = common::read_report(&report, &output);
    let scenario_report = &json["scenarios"][0];
    let frames = scenario_report["frames"].as_u64().unwrap();
    let said = String::from_utf8_lossy(&node_output.stdout);
    assert_eq!(
        said.trim(),
        format!("{frames} True True 3"),
        "the node saw other frames: {}",
        String::from_utf8_lossy(&node_output.stderr)
    );
    assert!(frames > 30, "{json}");
    let reasons = scenario_report["reasons"].to_string();
    assert!(!reasons.contains("node"), "{reasons}");
    // Its probabilities stay under τ: the intending person is missed, as scored.
    assert_eq!(scenario_report["passed"], false, "{json}");
}
