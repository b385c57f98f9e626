//! Helpers shared by the end-to-end tests: running the binary, and joining a run's bus from an outside session.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure
#![allow(dead_code)] // each test binary uses its own subset

use std::time::Duration;

use hri_bench::wire::bus::BusConfig;

/// The package's folder (where the binary runs from in the tests).
pub fn package_dir() -> std::path::PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .expect("cargo sets CARGO_MANIFEST_DIR when it runs a test")
        .into()
}

/// A fresh folder for a test's files: `<target tmp>/<test>/<name>`.
pub fn out_dir(test: &str, name: &str) -> std::path::PathBuf {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(test)
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The setup's runtime venv's Python (onnxruntime, mcap, eclipse-zenoh, the client's
/// dependencies).
pub fn runtime_python() -> std::path::PathBuf {
    std::env::var_os("HRI_BENCH_CACHE")
        .map_or_else(
            || std::path::PathBuf::from(std::env::var_os("HOME").unwrap()).join(".cache/hri-bench"),
            std::path::PathBuf::from,
        )
        .join("runtime-venv/bin/python")
}

/// A 3 s scenario: one person starts `x` m in front of the robot, `y` m to its side, looks at
/// it and walks up to 2 m from it, intending to interact.
pub fn walk_up(name: &str, seed: u64, x: f64, y: f64) -> String {
    format!(
        r#"name = "{name}"
seed = {seed}
duration = 3.0
[[person]]
start = {{ x = {x:?}, y = {y:?}, heading = 180 }}
intent_from = 1
[[person.action]]
look = {{ at = "robot" }}
[[person.action]]
walk = {{ to = [[2.0, 0.0]], speed = 1.0 }}
"#
    )
}

/// A loopback TCP endpoint on a port that is free now.
pub fn free_endpoint() -> String {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    format!("tcp/127.0.0.1:{port}")
}

/// An outside session connected to `endpoint`, retrying for up to 10 s while the run starts
/// listening there.
pub fn connect_when_listening(endpoint: &str) -> zenoh::Session {
    (0..100)
        .find_map(|_| {
            std::thread::sleep(Duration::from_millis(100));
            BusConfig {
                listen: Vec::new(),
                connect: vec![endpoint.to_owned()],
                file: None,
            }
            .open()
            .ok()
        })
        .unwrap()
}

/// Fails the test with the command's stderr unless it exited successfully.
pub fn assert_succeeded(output: &std::process::Output) {
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
}

/// The `report.json` a run wrote into `report_dir`, parsed; fails the test with the run's
/// output when it wrote none.
pub fn read_report(
    report_dir: &std::path::Path,
    output: &std::process::Output,
) -> serde_json::Value {
    let text = std::fs::read(report_dir.join("report.json")).unwrap_or_else(|_| {
        panic!(
            "no report: {}\n{}",
            String::from_utf8_lossy(&output.stdout),
            String::from_utf8_lossy(&output.stderr)
        )
    });
    serde_json::from_slice(&text).unwrap()
}
