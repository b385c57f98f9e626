//! A ROS 2 node on rmw_zenoh joins a run without ROS installed: `run --ros2` publishes the
//! camera, the arm and perception as ROS 2 messages and reads the decisions back from
//! `/hri_bench/intent/decisions`. The node here is `tests/ros2/jazzy_node.py`, a stand-in for a
//! ROS 2 Jazzy node written from rmw_zenoh's formats: it plays rmw_zenohd, holds every key
//! expression, liveliness token and attachment to rmw_zenoh's format and every type hash to the
//! one rosbags computes, decodes every message with rosbags' CDR reader, and serves the default
//! model exported to ONNX. In lockstep its run scores as the Rust intent node's, and the run's
//! trace carries the ROS 2 messages (`--trace-ros2`) as ROS tools read them.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

mod common;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

use common::{hri_bench as run, package_dir, runtime_python as python};

/// The exported graph on ONNX Runtime and the hand-written GRU differ by f32 rounding.
const PROBABILITY_TOLERANCE: f64 = 1e-5;

#[test]
fn a_ros2_node_on_rmw_zenoh_joins_and_scores_as_the_rust_node() {
    let dir = common::out_dir("ros2", "lockstep");
    let suite = common::approach_and_pass_suite(&dir, "ros");
    let onnx = dir.join("default-intent.onnx");
    common::assert_succeeded(&run(&["intent", "export", "--out", onnx.to_str().unwrap()]));

    let (rust_code, rust_json, rust_trace) = common::reference_run(&suite, &dir);

    // The ROS 2 side: rmw_zenohd and the detector, up before the bench.
    let router = common::free_endpoint();
    let summary = dir.join("ros-node.json");
    let mut node = Command::new(python())
        .arg(package_dir().join("tests/ros2/jazzy_node.py"))
        .args(["--listen", &router, "--model", onnx.to_str().unwrap()])
        .args(["--summary", summary.to_str().unwrap(), "--timeout", "400"])
        .env("PYTHONPATH", package_dir().join("clients/python"))
        .stdout(Stdio::piped())
        .stderr(std::fs::File::create(dir.join("ros-node.stderr")).unwrap())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(node.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    assert_eq!(
        line.trim(),
        "ready",
        "{}",
        std::fs::read_to_string(dir.join("ros-node.stderr")).unwrap_or_default()
    );

    let ros_report = dir.join("ros");
    let ros_trace = dir.join("ros.mcap");
    let ros = run(&[
        "run",
        suite.to_str().unwrap(),
        "--ros2",
        "--ros2-router",
        &router,
        "--ros2-domain",
        "0",
        "--report",
        ros_report.to_str().unwrap(),
        "--record",
        ros_trace.to_str().unwrap(),
        "--trace-ros2",
        "--trace-clock",
        "sim",
        "--timeout",
        "60",
    ]);
    // The bench's leaving ends the node.
    let status = common::wait_or_kill(&mut node, 30);
    let ros_json = common::read_report(&ros_report, &ros);
    let node_said = std::fs::read_to_string(dir.join("ros-node.stderr")).unwrap();
    let seen: serde_json::Value = serde_json::from_slice(
        &std::fs::read(&summary)
            .unwrap_or_else(|_| panic!("the ROS 2 node wrote no summary: {node_said}")),
    )
    .unwrap();
    assert_eq!(
        seen["errors"],
        serde_json::json!([]),
        "{seen:#}\n{node_said}"
    );
    assert!(status.is_some_and(|s| s.success()), "{seen:#}\n{node_said}");
    assert_eq!(
        ros_json["model"].as_str(),
        Some(hri_bench::running::suite::ROS2_INTENT)
    );

    // Every frame reached the node whole, each case began with a reset, and every frame's
    // features were answered.
    let frames: u64 = rust_json["scenarios"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["frames"].as_u64().unwrap())
        .sum();
    let counts = &seen["counts"];
    for topic in [
        "/hri_bench/camera/image_raw",
        "/hri_bench/camera/camera_info",
        "/hri_bench/joint_states",
        "/hri_bench/perception/people",
        "/hri_bench/perception/features",
    ] {
        assert_eq!(counts[topic].as_u64(), Some(frames), "{topic}: {seen:#}");
    }
    assert_eq!(counts["/hri_bench/reset"].as_u64(), Some(2), "{seen:#}");
    assert_eq!(seen["decisions_sent"].as_u64(), Some(frames));
    assert_eq!(rust_code, ros.status.code());

    // The trace's ROS 2 channels read as ROS tools read them: one message per frame on each.
    let read = Command::new(python())
        .arg(package_dir().join("tests/ros2/read_trace.py"))
        .arg(&ros_trace)
        .output()
        .unwrap();
    common::assert_succeeded(&read);
    let channels: serde_json::Value = serde_json::from_slice(&read.stdout).unwrap();
    for (topic, count) in channels.as_object().unwrap() {
        assert_eq!(count.as_u64(), Some(frames), "{topic}: {channels}");
    }
    assert_eq!(channels.as_object().unwrap().len(), 6, "{channels}");

    // The ROS channels change nothing of what the trace holds for the bench.
    common::assert_same_scores(
        (rust_json, &rust_trace),
        (ros_json, &ros_trace),
        PROBABILITY_TOLERANCE,
    );
}

/// With no ROS 2 node on the graph the bench says what it waits for and fails the case when
/// the wait runs out, rather than sending frames nobody reads.
#[test]
fn without_a_ros2_node_the_bench_says_what_is_missing() {
    let dir = common::out_dir("ros2", "missing");
    let scenario = dir.join("walk.toml");
    std::fs::write(&scenario, common::walk_up("ros-missing", 6, 4.0, 0.0)).unwrap();
    // A router with nobody on it.
    let router = common::free_endpoint();
    let script = "import sys, time, zenoh\n\
        c = zenoh.Config()\n\
        c.insert_json5('mode', '\"router\"')\n\
        c.insert_json5('scouting/multicast/enabled', 'false')\n\
        c.insert_json5('scouting/gossip/enabled', 'false')\n\
        c.insert_json5('listen/endpoints', '[\"' + sys.argv[1] + '\"]')\n\
        s = zenoh.open(c)\n\
        print('ready', flush=True)\n\
        time.sleep(120)\n";
    let mut zenohd = Command::new(python())
        .args(["-c", script, &router])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(zenohd.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let report = dir.join("report");
    let output = run(&[
        "run",
        scenario.to_str().unwrap(),
        "--ros2",
        "--ros2-router",
        &router,
        "--ros2-domain",
        "0",
        "--timeout",
        "3",
        "--report",
        report.to_str().unwrap(),
    ]);
    let _ = zenohd.kill();
    let _ = zenohd.wait();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{stderr}");
    assert!(
        stderr.contains(
            "no ROS 2 node on domain 0 publishes /hri_bench/intent/decisions (vision_msgs/msg/Detection2DArray)"
        ),
        "{stderr}"
    );
    let json = common::read_report(&report, &output);
    assert_eq!(json["scenarios"][0]["passed"], serde_json::json!(false));
}

/// `hri-bench topics` lists every ROS 2 topic with its type, from the code's own table.
#[test]
fn topics_lists_the_ros2_topics() {
    let output = run(&["topics"]);
    common::assert_succeeded(&output);
    let text = String::from_utf8_lossy(&output.stdout);
    for topic in hri_bench::wire::ros2::ROS_TOPICS {
        assert!(
            text.lines()
                .any(|l| l.contains(topic.name) && l.contains(topic.type_name)),
            "{} missing from:\n{text}",
            topic.name
        );
    }
}
