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

/// The report with what may differ between two runs of the same scores nulled: wall-clock
/// figures, the run's provenance (the model's name, which node ran where).
pub fn comparable(mut report: serde_json::Value) -> serde_json::Value {
    for scenario in report["scenarios"].as_array_mut().unwrap() {
        for key in [
            "wall_s",
            "loop_wall_s",
            "median_compute_ms",
            "trace",
            "traces",
        ] {
            scenario[key] = serde_json::Value::Null;
        }
        for person in scenario["people"].as_array_mut().unwrap() {
            person["onset_latency_with_compute_ms"] = serde_json::Value::Null;
        }
    }
    for key in ["median_compute_ms", "median_onset_latency_with_compute_ms"] {
        report["summary"][key] = serde_json::Value::Null;
    }
    report["provenance"] = serde_json::Value::Null;
    report["model"] = serde_json::Value::Null;
    report
}

/// Whether two JSON values are equal, numbers to within `tolerance`; the first difference.
pub fn difference(
    a: &serde_json::Value,
    b: &serde_json::Value,
    at: &str,
    tolerance: f64,
) -> Option<String> {
    match (a, b) {
        (serde_json::Value::Number(x), serde_json::Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            ((x - y).abs() > tolerance).then(|| format!("{at}: {x} vs {y}"))
        }
        (serde_json::Value::Array(x), serde_json::Value::Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .enumerate()
            .find_map(|(i, (x, y))| difference(x, y, &format!("{at}[{i}]"), tolerance)),
        (serde_json::Value::Object(x), serde_json::Value::Object(y)) if x.len() == y.len() => {
            x.iter().find_map(|(k, v)| {
                y.get(k).map_or_else(
                    || Some(format!("{at}.{k}: missing")),
                    |w| difference(v, w, &format!("{at}.{k}"), tolerance),
                )
            })
        }
        _ => (a != b).then(|| format!("{at}: {a} vs {b}")),
    }
}

/// Every frame's intent state of a trace: (case, frame, track, probability, run, decided,
/// first decision).
pub type Decisions = Vec<(String, u64, u32, Option<f64>, usize, bool, bool)>;

pub fn decisions(trace: &std::path::Path) -> Decisions {
    let (cases, _) = hri_bench::wire::trace::read_trace_without_images(trace).unwrap();
    cases
        .iter()
        .flat_map(|case| {
            case.intent.values().flat_map(move |message| {
                message.tracks.iter().map(move |t| {
                    (
                        case.case.name.clone(),
                        message.frame,
                        t.track_id,
                        t.probability,
                        t.run,
                        t.decided,
                        t.first_decision,
                    )
                })
            })
        })
        .collect()
}

/// Two runs of the same suite score alike: every verdict, reason, decision and latency equal,
/// every report figure within 1e-4 (a probability-derived figure, AUROC, may move by rounding),
/// and every frame's decision state equal with its probability within `tolerance`. Each run is
/// its `report.json` and its trace.
pub fn assert_same_scores(
    (reference, reference_trace): (serde_json::Value, &std::path::Path),
    (other, other_trace): (serde_json::Value, &std::path::Path),
    tolerance: f64,
) {
    let (reference, other) = (comparable(reference), comparable(other));
    let scenarios = reference["scenarios"].as_array().unwrap();
    assert!(!scenarios.is_empty(), "{reference}");
    for (r, o) in scenarios.iter().zip(other["scenarios"].as_array().unwrap()) {
        for key in ["name", "passed", "reasons", "frames"] {
            assert_eq!(r[key], o[key], "{key}: {r} vs {o}");
        }
    }
    if let Some(difference) = difference(&reference, &other, "report", 1e-4) {
        panic!("the reports differ: {difference}");
    }
    let (reference, other) = (decisions(reference_trace), decisions(other_trace));
    assert_eq!(reference.len(), other.len());
    assert!(
        reference.iter().any(|d| d.3.is_some()),
        "no frame had a probability: nothing was compared"
    );
    for (r, o) in reference.iter().zip(&other) {
        assert_eq!((&r.0, r.1, r.2), (&o.0, o.1, o.2));
        assert_eq!((r.4, r.5, r.6), (o.4, o.5, o.6), "{r:?} vs {o:?}");
        match (r.3, o.3) {
            (Some(a), Some(b)) => assert!((a - b).abs() <= tolerance, "{r:?} {o:?}"),
            (a, b) => assert_eq!(a, b, "{r:?} vs {o:?}"),
        }
    }
}

/// A suite of two cases in `dir/suite`: `<prefix>-approach` walks up to the robot,
/// `<prefix>-pass` passes by looking at it.
pub fn approach_and_pass_suite(dir: &std::path::Path, prefix: &str) -> std::path::PathBuf {
    let suite = dir.join("suite");
    std::fs::create_dir_all(&suite).unwrap();
    std::fs::write(
        suite.join("approach.toml"),
        walk_up(&format!("{prefix}-approach"), 3, 4.5, 0.4),
    )
    .unwrap();
    std::fs::write(
        suite.join("pass.toml"),
        format!(
            r#"name = "{prefix}-pass"
seed = 4
duration = 3.0
[[person]]
start = {{ x = 3.5, y = 1.8, heading = -90 }}
[[person.action]]
look = {{ at = "robot" }}
[[person.action]]
walk = {{ to = [[3.5, -1.8]], speed = 1.2 }}
"#
        ),
    )
    .unwrap();
    suite
}

/// Runs the bench's binary with `args` from the package folder.
pub fn hri_bench(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args(args)
        .current_dir(package_dir())
        .output()
        .unwrap()
}

/// The reference run of `suite`: the bench's own intent node on the pinned model, in the
/// runner's process, with its report and trace (sim clock) in `dir/rust` and `dir/rust.mcap`;
/// returns the exit code, the parsed report and the trace's path.
pub fn reference_run(
    suite: &std::path::Path,
    dir: &std::path::Path,
) -> (Option<i32>, serde_json::Value, std::path::PathBuf) {
    let (report, trace) = (dir.join("rust"), dir.join("rust.mcap"));
    let output = hri_bench(&[
        "run",
        suite.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
        "--record",
        trace.to_str().unwrap(),
        "--trace-clock",
        "sim",
    ]);
    let json = read_report(&report, &output);
    (output.status.code(), json, trace)
}

/// Waits up to `seconds` for `child` to exit by itself; kills it past that and returns `None`.
pub fn wait_or_kill(
    child: &mut std::process::Child,
    seconds: u64,
) -> Option<std::process::ExitStatus> {
    let started = std::time::Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return Some(status);
        }
        if started.elapsed() > Duration::from_secs(seconds) {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}
