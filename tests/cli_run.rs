//! End-to-end runs of scenarios through the real pipeline (render → perception → intent → arm
//! over loopback Zenoh, lockstep). Needs what `scripts/setup` installs. The first run trains
//! the default intent model into the cache (a few minutes, once).

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

/// This package's folder, read when the test runs: cargo may reuse a binary built in another
/// checkout that shares the target folder, with that checkout's path compiled in.
fn package_dir() -> std::path::PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .expect("cargo sets CARGO_MANIFEST_DIR when it runs a test")
        .into()
}

fn out_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("cli_run")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The binary under test: this build's, or the one `HRI_BENCH_BIN` names (CI points it at
/// the release build without burn that `scripts/demo` ships).
fn binary() -> PathBuf {
    std::env::var_os("HRI_BENCH_BIN").map_or_else(
        || PathBuf::from(env!("CARGO_BIN_EXE_hri-bench")),
        |bin| std::fs::canonicalize(&bin).unwrap_or_else(|_| PathBuf::from(bin)),
    )
}

fn bench(args: &[&str]) -> Output {
    Command::new(binary())
        .args(args)
        .current_dir(package_dir())
        .output()
        .unwrap()
}

/// Runs the bench with `args`, killing it after `limit`; whether it finished in time.
fn bench_within(args: &[&str], limit: std::time::Duration) -> bool {
    let mut child = Command::new(binary())
        .args(args)
        .current_dir(package_dir())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    while started.elapsed() < limit {
        if child.try_wait().unwrap().is_some() {
            return true;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let _ = child.kill();
    let _ = child.wait();
    false
}

fn report(dir: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(dir.join("report.json")).unwrap()).unwrap()
}

/// The report without its wall-clock figures (set-up and loop seconds, processing times and
/// the compute-inclusive latencies built on them), which a busy machine changes.
fn without_wall_clock(mut report: Value) -> Value {
    for scenario in report["scenarios"].as_array_mut().unwrap() {
        for key in ["wall_s", "loop_wall_s", "median_compute_ms"] {
            scenario[key] = Value::Null;
        }
        for person in scenario["people"].as_array_mut().unwrap() {
            person["onset_latency_with_compute_ms"] = Value::Null;
        }
    }
    for key in ["median_compute_ms", "median_onset_latency_with_compute_ms"] {
        report["summary"][key] = Value::Null;
    }
    report
}

fn cache() -> PathBuf {
    std::env::var_os("HRI_BENCH_CACHE").map_or_else(
        || PathBuf::from(std::env::var_os("HOME").unwrap()).join(".cache/hri-bench"),
        PathBuf::from,
    )
}

/// A short scenario: one person stands for 1 s (looking ahead), then looks at the robot and
/// walks toward it (intent from then on); 4 s.
const SHORT: &str = r#"name = "short-walk"
seed = 5
duration = 4.0
[[person]]
start = { x = 4.0, y = 0.3, heading = 180 }
intent_from = 3
[[person.action]]
look = { at = "ahead" }
[[person.action]]
idle = { duration = 1.0 }
[[person.action]]
look = { at = "robot" }
[[person.action]]
walk = { to = [[2.0, 0.0]], speed = 1.0 }
"#;

/// Runs `hri-bench demo` into `dir` (with `model` if given); asserts it exits 0 once it has
/// run, leaves the report and a trace that opens, and states the verdict its report holds.
/// Returns that verdict and the verdict line.
fn demo_verdict(dir: &Path, model: Option<&Path>) -> (bool, String) {
    let mut args = vec!["demo", "--report", dir.to_str().unwrap()];
    if let Some(model) = model {
        args.extend(["--model", model.to_str().unwrap()]);
    }
    let output = bench(&args);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let passed = report(dir)["scenarios"][0]["passed"].as_bool().unwrap();
    let verdict = stdout
        .lines()
        .find(|line| line.starts_with("verdict: "))
        .unwrap_or_else(|| panic!("no verdict line in {stdout}"))
        .to_owned();
    assert_eq!(verdict.contains("passed this case"), passed, "{verdict}");
    assert_eq!(verdict.contains("FAILED this case"), !passed, "{verdict}");
    for file in ["report.md", "junit.xml", "demo.mcap", "contact-sheet.png"] {
        assert!(
            std::fs::metadata(dir.join(file)).unwrap().len() > 50,
            "{file}"
        );
    }
    // The contact sheet is a picture of the case, and the HTML report shows it.
    let sheet = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(dir.join("contact-sheet.png")).unwrap(),
    ))
    .read_info()
    .unwrap();
    assert!(sheet.info().width >= 1000 && sheet.info().height >= 600);
    assert_eq!(
        report(dir)["scenarios"][0]["contact_sheet"],
        "contact-sheet.png"
    );
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.contains("src=\"contact-sheet.png\""), "{html}");
    let trace = bench(&["trace", "check", dir.join("demo.mcap").to_str().unwrap()]);
    assert!(
        trace.status.success(),
        "{}",
        String::from_utf8_lossy(&trace.stderr)
    );
    (passed, verdict)
}

/// The README's demo exits 0 once it has run, whatever the model's verdict, and says which
/// verdict its report holds: the default model's, and a reference detector's that must fail
/// (always on: an early false alarm), with the `run` command whose exit status is the verdict.
#[test]
fn the_demo_runs_end_to_end_and_states_the_verdict_of_its_report() {
    let dir = out_dir("demo");
    let (_, verdict) = demo_verdict(&dir.join("default"), None);
    assert!(verdict.contains("the default intent model"), "{verdict}");

    let fixtures = dir.join("fixtures");
    let written = bench(&["fixtures", fixtures.to_str().unwrap()]);
    assert!(
        written.status.success(),
        "{}",
        String::from_utf8_lossy(&written.stderr)
    );
    let always_on = fixtures.join("always-on.onnx");
    let (passed, verdict) = demo_verdict(&dir.join("always-on"), Some(&always_on));
    assert!(!passed, "{verdict}");
    assert!(
        verdict.contains(&format!("--variants 1 --model {}", always_on.display())),
        "{verdict}"
    );
}

/// Writes the reference detectors into `dir` (`hri-bench fixtures`); returns their folder.
fn fixtures_in(dir: &Path) -> PathBuf {
    let fixtures = dir.join("fixtures");
    let written = bench(&["fixtures", fixtures.to_str().unwrap()]);
    assert!(
        written.status.success(),
        "{}",
        String::from_utf8_lossy(&written.stderr)
    );
    fixtures
}

/// What the bench does with a decision, whatever the detector: the always-on reference
/// detector (a known behaviour, unlike a trained model's) decides on the approaching person,
/// the arm greets them, the verdict and the exit status agree, and the trace replays to the
/// same decisions and opens in the official MCAP reader.
#[test]
fn a_decision_makes_the_arm_greet_and_the_trace_replays_and_opens() {
    let dir = out_dir("direct");
    let always_on = fixtures_in(&dir).join("always-on.onnx");
    let always_on = always_on.to_str().unwrap();
    let trace = dir.join("trace.mcap");
    let output = bench(&[
        "run",
        "scenarios/suites/library/direct-approach.toml",
        "--variants",
        "1",
        "--model",
        always_on,
        "--report",
        dir.to_str().unwrap(),
        "--record",
        trace.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    let live = report(&dir);
    let scenario = &live["scenarios"][0];
    // In view 2.5–3.5 s before the onset, always-on decides early: the case must fail, and
    // `run`'s exit status is that verdict.
    assert_eq!(scenario["passed"], false, "{scenario}");
    assert!(!output.status.success(), "{stdout}");
    assert!(
        scenario["reasons"]
            .to_string()
            .contains("early false alarm"),
        "{}",
        scenario["reasons"]
    );
    let decisions = scenario["decisions"].as_array().unwrap();
    assert!(!decisions.is_empty(), "{scenario}");
    assert_eq!(decisions[0]["person"], 0, "{scenario}");
    for file in ["report.md", "junit.xml"] {
        assert!(
            std::fs::metadata(dir.join(file)).unwrap().len() > 50,
            "{file}"
        );
    }

    // Replaying the trace with the same detector reproduces the live decisions frame for frame.
    let replay_dir = dir.join("replay");
    let replay = bench(&[
        "replay",
        trace.to_str().unwrap(),
        "--model",
        always_on,
        "--report",
        replay_dir.to_str().unwrap(),
    ]);
    assert!(
        String::from_utf8_lossy(&replay.stderr).contains("error: 1 of 1 scenarios failed"),
        "{}",
        String::from_utf8_lossy(&replay.stderr)
    );
    let replayed = report(&replay_dir);
    assert_eq!(replayed["scenarios"][0]["decisions"], scenario["decisions"]);
    assert_eq!(
        replayed["perception"],
        "fp32, faces every 3 frames, followed on crops, detector every 15 frames, front face model"
    );

    // Replay takes the perception flags of `run`, and its report names them; with another
    // perception the decisions may differ, so only a scored case is asserted here.
    let replay_with = |name: &str, flags: &[&str]| {
        let out = dir.join(name);
        let mut args = vec!["replay", trace.to_str().unwrap(), "--model", always_on];
        args.extend_from_slice(flags);
        args.extend(["--report", out.to_str().unwrap()]);
        let replay = bench(&args);
        let stderr = String::from_utf8_lossy(&replay.stderr).into_owned();
        assert!(
            replay.status.success() || stderr.contains("error: 1 of 1 scenarios failed"),
            "{stderr}"
        );
        report(&out)
    };
    let every_network_on_every_frame = [
        "--face-refresh",
        "1",
        "--follow",
        "off",
        "--face-model",
        "back",
    ];
    assert_eq!(
        replay_with("replay-full", &every_network_on_every_frame)["perception"],
        "fp32"
    );

    // Following people on crops is deterministic too: two replays, the same scores.
    let follow = |name: &str| replay_with(name, &["--follow", "5", "--face-model", "back"]);
    let (first, second) = (follow("replay-follow-a"), follow("replay-follow-b"));
    assert_eq!(
        first["perception"],
        "fp32, faces every 3 frames, followed on crops, detector every 5 frames"
    );
    // Every decision, and the per-frame probabilities behind the suite metrics.
    assert_eq!(
        first["scenarios"][0]["decisions"],
        second["scenarios"][0]["decisions"]
    );
    for field in ["frame_metrics", "sequence_metrics", "coverage"] {
        assert!(first["summary"][field].is_object(), "{field}");
        assert_eq!(first["summary"][field], second["summary"][field], "{field}");
    }
    assert_eq!(
        first["summary"]["median_onset_latency_ms"],
        second["summary"]["median_onset_latency_ms"]
    );

    every_message_validates_against_its_schema(&trace);

    // The official Python reader opens the trace, finds its summary (indexed) and every channel.
    let python = cache().join("runtime-venv/bin/python");
    let check = Command::new(python)
        .arg("-c")
        .arg(concat!(
            "import sys, json\n",
            "from mcap.reader import make_reader\n",
            "r = make_reader(open(sys.argv[1], 'rb'))\n",
            "s = r.get_summary()\n",
            "counts, behaviours = {}, set()\n",
            "for schema, channel, message in r.iter_messages():\n",
            "    data = json.loads(message.data)\n",
            "    counts[channel.topic] = counts.get(channel.topic, 0) + 1\n",
            "    if channel.topic == '/arm/command':\n",
            "        behaviours.add(data.get('behaviour'))\n",
            "print(json.dumps({'channels': sorted(c.topic for c in s.channels.values()),\n",
            "    'counts': counts, 'schemas': sorted(x.name for x in s.schemas.values()),\n",
            "    'behaviours': sorted(b for b in behaviours if b)}))\n",
        ))
        .arg(&trace)
        .output()
        .unwrap();
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
    let seen: Value = serde_json::from_slice(&check.stdout).unwrap();
    // The arm answered the decision by greeting.
    assert!(
        seen["behaviours"].to_string().contains("\"greet\""),
        "the arm never greeted: {seen}"
    );
    for topic in [
        "/camera/image",
        "/camera/annotations",
        "/camera/info",
        "/tf",
        "/people",
        "/truth/people",
        "/truth/labels",
        "/perception/people",
        "/intent/state",
        "/intent/probability",
        "/arm/state",
        "/arm/command",
        "/truth/annotations",
    ] {
        assert!(
            seen["counts"][topic].as_u64().unwrap_or(0) > 0,
            "{topic} missing: {seen}"
        );
    }
    // The repository's Foxglove layout shows only topics the trace has.
    let layout: Value = serde_json::from_slice(
        &std::fs::read(package_dir().join("foxglove/hri-bench.json")).unwrap(),
    )
    .unwrap();
    let mut referenced = Vec::new();
    fn topics_in(value: &Value, out: &mut Vec<String>) {
        match value {
            Value::String(s) if s.starts_with('/') => {
                out.push(s.split('.').next().unwrap_or(s).to_owned());
            }
            Value::Object(map) => {
                for (key, inner) in map {
                    if key.starts_with('/') {
                        out.push(key.clone());
                    }
                    topics_in(inner, out);
                }
            }
            Value::Array(items) => items.iter().for_each(|v| topics_in(v, out)),
            _ => {}
        }
    }
    topics_in(&layout["configById"], &mut referenced);
    referenced.retain(|t| {
        !["/move_base_simple/goal", "/clicked_point", "/initialpose"].contains(&t.as_str())
    });
    assert!(referenced.len() >= 8, "{referenced:?}");
    for topic in &referenced {
        assert!(
            seen["counts"][topic].as_u64().unwrap_or(0) > 0,
            "the layout shows {topic}, which the trace does not have"
        );
    }
    for schema in [
        "foxglove.RawImage",
        "foxglove.ImageAnnotations",
        "foxglove.FrameTransforms",
        "foxglove.SceneUpdate",
    ] {
        assert!(
            seen["schemas"].to_string().contains(schema),
            "{schema}: {seen}"
        );
    }
}

/// Every `hri.*` message in a trace validates against the JSON Schema the trace carries for it,
/// which is the one generated from the Rust type (not a bare `{"type": "object"}`).
fn every_message_validates_against_its_schema(trace: &Path) {
    let bytes = std::fs::read(trace).unwrap();
    let mut validators: std::collections::BTreeMap<String, jsonschema::Validator> =
        std::collections::BTreeMap::new();
    let mut checked: std::collections::BTreeMap<String, usize> = Default::default();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let Some(schema) = message.channel.schema.as_ref() else {
            continue;
        };
        if !schema.name.starts_with("hri.") {
            continue;
        }
        let validator = validators.entry(schema.name.clone()).or_insert_with(|| {
            let text: Value = serde_json::from_slice(&schema.data).unwrap();
            assert_eq!(
                hri_bench::wire::trace::schema_by_name(&schema.name),
                Some(text.clone()),
                "{}: the trace's schema is not the generated one",
                schema.name
            );
            jsonschema::validator_for(&text).unwrap()
        });
        let instance: Value = serde_json::from_slice(&message.data).unwrap();
        if let Err(error) = validator.validate(&instance) {
            panic!("{} on {}: {error}", schema.name, message.channel.topic);
        }
        *checked.entry(schema.name.clone()).or_default() += 1;
    }
    for name in [
        "hri.Case",
        "hri.CameraInfo",
        "hri.TruthMessage",
        "hri.ArmState",
        "hri.PeopleMessage",
        "hri.IntentMessage",
        "hri.ArmCommand",
        "hri.RunFrame",
        "hri.TruthLabels",
        "hri.IntentProbability",
    ] {
        assert!(
            checked.get(name).copied().unwrap_or(0) > 0,
            "{name}: {checked:?}"
        );
    }
}

/// A pass-by is scored: a detector that always says "intent" raises a false alarm on the
/// passer, one that never does passes (reference detectors: a known behaviour).
#[test]
fn a_pass_by_is_scored_and_an_alarm_on_the_passer_fails_it() {
    let dir = out_dir("pass-by");
    let fixtures = fixtures_in(&dir);
    let run_with = |detector: &str| {
        let out = dir.join(detector);
        let output = bench(&[
            "run",
            "scenarios/suites/library/pass-by.toml",
            "--variants",
            "1",
            "--model",
            fixtures.join(format!("{detector}.onnx")).to_str().unwrap(),
            "--report",
            out.to_str().unwrap(),
        ]);
        // Without a terminal each case says its verdict on stderr as it ends (a CI log).
        let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
        (output.status.success(), report(&out), stderr)
    };
    let (passed, never, said) = run_with("never-on");
    assert!(said.contains("[1/1] library-pass-by#0: pass ("), "{said}");
    let person = &never["scenarios"][0]["people"][0];
    assert_eq!(person["intends"], false);
    assert_eq!(person["false_alarm"], false, "{never}");
    assert!(person["onset_latency_ms"].is_null());
    assert!(passed, "{never}");
    let (passed, always, said) = run_with("always-on");
    assert!(
        said.contains("[1/1] library-pass-by#0: FAIL: person 0: false alarm at"),
        "{said}"
    );
    assert_eq!(
        always["scenarios"][0]["people"][0]["false_alarm"], true,
        "{always}"
    );
    assert!(!passed, "{always}");
}

#[test]
fn the_same_seed_gives_the_same_scores() {
    let dir = out_dir("seed");
    let file = dir.join("short.toml");
    std::fs::write(&file, SHORT).unwrap();
    let mut reports = Vec::new();
    // Twice serially, twice pipelined (a 2-frame latency lets the sim render ahead of the nodes).
    for (run, latency) in [("a", "0"), ("b", "0"), ("c", "2"), ("d", "2")] {
        let report_dir = dir.join(run);
        let _ = bench(&[
            "run",
            file.to_str().unwrap(),
            "--latency-frames",
            latency,
            "--report",
            report_dir.to_str().unwrap(),
        ]);
        reports.push(without_wall_clock(report(&report_dir)));
    }
    assert_eq!(reports[0], reports[1]);
    assert_eq!(
        reports[2], reports[3],
        "pipelined runs are deterministic too"
    );
    for report in &reports {
        assert_eq!(report["scenarios"][0]["frames"].as_u64(), Some(60));
        let people = report["scenarios"][0]["people"].as_array().unwrap();
        assert!(
            people[0]["detected"].as_bool().unwrap(),
            "every frame's intent reached the records: {report}"
        );
        assert!(
            report["summary"]["frame_metrics"]["auroc"].is_f64(),
            "{report}"
        );
        assert!(
            !people[0]["tracks"].as_array().unwrap().is_empty(),
            "{report}"
        );
    }
}

#[test]
fn a_killed_perception_node_fails_the_scenario_with_a_reason() {
    let dir = out_dir("kill");
    let file = dir.join("short.toml");
    // Long enough that the runner is still waiting on the node when it is killed, 10 s in,
    // on any host: 20 s of scenario had ended by then on one running it at 5× real time.
    std::fs::write(&file, SHORT.replace("duration = 4.0", "duration = 120.0")).unwrap();
    let port = 20000 + (std::process::id() % 20000);
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let started = Instant::now();
    let mut runner = Command::new(binary())
        .args([
            "run",
            file.to_str().unwrap(),
            "--external",
            "perception",
            "--listen",
            &endpoint,
        ])
        .args([
            "--run-id",
            "kill-test",
            "--timeout",
            "4",
            "--report",
            dir.to_str().unwrap(),
        ])
        .current_dir(package_dir())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(dir.join("runner.stderr")).unwrap())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(2));
    let mut node = Command::new(binary())
        .args([
            "node",
            "perception",
            "--connect",
            &endpoint,
            "--run-id",
            "kill-test",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Let it answer some frames, then kill it.
    std::thread::sleep(Duration::from_secs(8));
    node.kill().unwrap();
    let _ = node.wait();
    let status = loop {
        if let Some(status) = runner.try_wait().unwrap() {
            break status;
        }
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "the runner hangs"
        );
        std::thread::sleep(Duration::from_millis(200));
    };
    assert!(!status.success());
    let report = report(&dir);
    let scenario = &report["scenarios"][0];
    assert_eq!(scenario["passed"], false);
    let reason = scenario["reasons"][0].as_str().unwrap();
    assert!(
        reason.contains("perception node: no answer for frame"),
        "{reason}"
    );
    let frame: u64 = reason
        .split("frame ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        frame > 0,
        "the external node answered no frame before it was killed: {reason}"
    );
    // A failed scenario leaves its trace.
    assert!(dir.join("failed-trace-short-walk.mcap").is_file());
    // While the external node had not answered, the runner said what it waited for.
    let said = std::fs::read_to_string(dir.join("runner.stderr")).unwrap();
    assert!(
        said.contains("waiting for the perception node (run id kill-test"),
        "{said}"
    );
}

/// Cases are selected as a test runner selects tests: one by name (also past the variants
/// `test` runs by default), by a substring, or listed without running; a name that does not
/// exist fails with the names nearby.
#[test]
fn cases_are_listed_and_selected_by_name_and_pattern() {
    let lines = |output: &Output| -> Vec<String> {
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        String::from_utf8_lossy(&output.stdout)
            .lines()
            .map(str::to_owned)
            .collect()
    };
    let file = "scenarios/suites/library/direct-approach.toml";
    let one = bench(&[
        "run",
        &format!("{file}::library-direct-approach#17"),
        "--list",
    ]);
    assert_eq!(lines(&one), ["library-direct-approach#17"]);
    let named = bench(&["test", "--case", "library-direct-approach#17", "--list"]);
    assert_eq!(lines(&named), ["library-direct-approach#17"]);
    let pattern = lines(&bench(&["test", "-k", "negatives-walk-away", "--list"]));
    assert_eq!(
        pattern,
        [
            "negatives-walk-away#0",
            "negatives-walk-away#1",
            "negatives-walk-away#2"
        ]
    );
    let all = lines(&bench(&["test", "--list"]));
    assert!(
        all.len() > 50 && all.contains(&"library-direct-approach#2".to_owned()),
        "{all:?}"
    );
    let missing = bench(&[
        "run",
        file,
        "--case",
        "library-direct-approach#99",
        "--list",
    ]);
    assert!(!missing.status.success());
    let stderr = String::from_utf8_lossy(&missing.stderr);
    assert!(
        stderr.contains("no case named \"library-direct-approach#99\"")
            && stderr.contains("library-direct-approach#0"),
        "{stderr}"
    );
}

#[test]
fn a_malformed_scenario_names_file_line_and_column() {
    let dir = out_dir("bad");
    let file = dir.join("bad.toml");
    std::fs::write(&file, "name = \"x\"\nduration = 5.0\nspeed = 3\n").unwrap();
    let output = bench(&["run", file.to_str().unwrap()]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("bad.toml:3:1: unknown field `speed`"),
        "{stderr}"
    );
}

#[test]
fn two_people_crossing_keep_one_track_id_each() {
    // negatives/two-passers: two people cross in front of the robot in opposite directions
    // (about 6 s from side to side), one passing behind the other.
    let dir = out_dir("crossing");
    let output = bench(&[
        "run",
        "scenarios/suites/negatives/two-passers.toml",
        "--variants",
        "1",
        "--report",
        dir.to_str().unwrap(),
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stdout)
    );
    let report = report(&dir);
    for person in report["scenarios"][0]["people"].as_array().unwrap() {
        let tracks = person["tracks"].as_array().unwrap();
        assert_eq!(
            tracks.len(),
            1,
            "person {} had tracks {tracks:?}",
            person["id"]
        );
    }
}

/// Runs a long case, sends `signal` after a while, and checks that the report and a complete,
/// indexed trace were written anyway.
fn interrupted_run_still_writes_the_report_and_a_complete_trace(signal: &str) {
    let dir = out_dir(&format!("interrupted-{signal}"));
    let file = dir.join("long.toml");
    // Two variants: the run stops in the first, so the second is never run.
    let long = SHORT
        .replace("duration = 4.0", "duration = 120.0")
        .replace("seed = 5", "seed = 5\nvariants = 2");
    std::fs::write(&file, long).unwrap();
    let trace = dir.join("t.mcap");
    let mut child = Command::new(binary())
        .args([
            "run",
            file.to_str().unwrap(),
            "--report",
            dir.to_str().unwrap(),
        ])
        .arg("--record")
        .arg(&trace)
        .current_dir(package_dir())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(12));
    let status = Command::new("kill")
        .args([format!("-{signal}"), child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let exit = child.wait().unwrap();
    assert!(!exit.success(), "an interrupted run is not a pass");
    let reasons = report(&dir)["scenarios"][0]["reasons"].to_string();
    assert!(reasons.contains("interrupted at frame"), "{reasons}");
    // The case never run is in the report and skipped in JUnit, not counted as passed.
    assert_eq!(report(&dir)["not_run"], serde_json::json!(["short-walk#1"]));
    let junit = std::fs::read_to_string(dir.join("junit.xml")).unwrap();
    assert!(
        junit.contains("tests=\"2\" failures=\"1\" skipped=\"1\"")
            && junit.contains("name=\"short-walk#1\" time=\"0\"><skipped"),
        "{junit}"
    );
    let python = cache().join("runtime-venv/bin/python");
    let check = Command::new(python)
        .arg("-c")
        .arg(concat!(
            "import sys\n",
            "from mcap.reader import make_reader\n",
            "s = make_reader(open(sys.argv[1], 'rb')).get_summary()\n",
            "assert s is not None and s.statistics.message_count > 0 and s.chunk_indexes\n",
        ))
        .arg(&trace)
        .output()
        .unwrap();
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
}

#[test]
fn ctrl_c_still_writes_the_report_and_a_complete_trace() {
    interrupted_run_still_writes_the_report_and_a_complete_trace("INT");
}

/// SIGTERM is what CI systems send when they cancel a job.
#[test]
fn sigterm_still_writes_the_report_and_a_complete_trace() {
    interrupted_run_still_writes_the_report_and_a_complete_trace("TERM");
}

#[test]
fn real_time_mode_reports_end_to_end_latency() {
    let dir = out_dir("realtime");
    let file = dir.join("short.toml");
    std::fs::write(&file, SHORT).unwrap();
    let output = bench(&[
        "run",
        file.to_str().unwrap(),
        "--mode",
        "realtime",
        "--report",
        dir.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        stdout.contains("end-to-end latency (image → intent state): median"),
        "{stdout}"
    );
    assert_eq!(report(&dir)["mode"], "realtime");
    assert_eq!(report(&dir)["scenarios"][0]["frames"], 60);
}

#[test]
fn a_suite_runs_case_after_case_on_the_same_nodes() {
    // Several cases share the nodes; each case must start from clean node state (a stale
    // queue from the previous case once blocked the sim on the third case).
    let dir = out_dir("suite");
    let suite = dir.join("suite");
    std::fs::create_dir_all(&suite).unwrap();
    for name in ["a", "b", "c"] {
        std::fs::write(
            suite.join(format!("{name}.toml")),
            SHORT.replace("short-walk", &format!("short-{name}")),
        )
        .unwrap();
    }
    let started = Instant::now();
    let trace = dir.join("suite.mcap");
    let _ = bench(&[
        "run",
        suite.to_str().unwrap(),
        "--timeout",
        "10",
        "--report",
        dir.to_str().unwrap(),
        "--record",
        trace.to_str().unwrap(),
    ]);
    assert!(
        started.elapsed() < Duration::from_secs(240),
        "the suite took too long"
    );
    let report = without_wall_clock(report(&dir));
    let scenarios = report["scenarios"].as_array().unwrap();
    assert_eq!(scenarios.len(), 3);
    for scenario in scenarios {
        assert_eq!(scenario["frames"], 60, "{scenario}");
        // Same script, same seed: the same decision in every case.
        assert_eq!(scenario["people"], scenarios[0]["people"]);
    }
    cases_lie_end_to_end(&trace, scenarios);
}

/// The trace of a suite lays its cases end to end: disjoint time ranges a gap apart, from the
/// run's start (a real epoch), every frame named by its case; one case split off replays to
/// the decisions the run scored.
fn cases_lie_end_to_end(trace: &Path, scenarios: &[Value]) {
    let info = bench(&["trace", "info", trace.to_str().unwrap(), "--json"]);
    assert!(info.status.success());
    let info: Value = serde_json::from_slice(&info.stdout).unwrap();
    let ranges = info["case_ranges"].as_array().unwrap();
    let names: Vec<&Value> = scenarios.iter().map(|s| &s["name"]).collect();
    assert_eq!(ranges.iter().map(|r| &r["name"]).collect::<Vec<_>>(), names);
    let bound = |r: &Value, key: &str| r[key].as_u64().unwrap();
    // After 2020: a real epoch, not 1970.
    assert!(bound(&ranges[0], "start_ns") > 1_600_000_000_000_000_000);
    for pair in ranges.windows(2) {
        assert!(
            bound(&pair[1], "start_ns") >= bound(&pair[0], "end_ns") + 1_000_000_000,
            "cases overlap or touch: {pair:?}"
        );
    }
    let bytes = std::fs::read(trace).unwrap();
    let mut named_frames = 0;
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        if message.channel.topic != "/run/frame" {
            continue;
        }
        let frame: Value = serde_json::from_slice(&message.data).unwrap();
        let range = ranges
            .iter()
            .find(|r| (bound(r, "start_ns")..=bound(r, "end_ns")).contains(&message.log_time))
            .unwrap();
        assert_eq!(frame["case"], range["name"]);
        named_frames += 1;
    }
    assert_eq!(named_frames, 3 * 60);
    let one = trace.with_file_name("case-b.mcap");
    let name = scenarios[1]["name"].as_str().unwrap();
    let split = bench(&[
        "trace",
        "split",
        trace.to_str().unwrap(),
        "--case",
        name,
        "--out",
        one.to_str().unwrap(),
    ]);
    assert!(
        split.status.success(),
        "{}",
        String::from_utf8_lossy(&split.stderr)
    );
    let replay_dir = trace.with_file_name("replay-b");
    let _ = bench(&[
        "replay",
        one.to_str().unwrap(),
        "--report",
        replay_dir.to_str().unwrap(),
    ]);
    let replayed = report(&replay_dir);
    assert_eq!(replayed["scenarios"].as_array().unwrap().len(), 1);
    assert_eq!(replayed["scenarios"][0]["name"], scenarios[1]["name"]);
    assert_eq!(
        replayed["scenarios"][0]["decisions"],
        scenarios[1]["decisions"]
    );
}

/// A suite spread over three processes (`--shard K/3`) and merged equals one run of it, figure
/// for figure (less the wall clock), the verdict and the failed cases' traces included.
#[test]
fn three_shards_merged_equal_one_run() {
    let dir = out_dir("shards");
    let suite = dir.join("suite");
    std::fs::create_dir_all(&suite).unwrap();
    for (name, seed, x) in [
        ("a", 5, "4.0"),
        ("b", 6, "3.5"),
        ("c", 7, "4.5"),
        ("d", 8, "3.0"),
    ] {
        let script = SHORT
            .replace("short-walk", &format!("short-{name}"))
            .replace("seed = 5", &format!("seed = {seed}\nvariants = 2"))
            .replace("x = 4.0", &format!("x = {x}"));
        std::fs::write(suite.join(format!("{name}.toml")), script).unwrap();
    }
    let run = |report: &Path, shard: Option<&str>| {
        let mut args = vec![
            "run",
            suite.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ];
        if let Some(shard) = shard {
            args.extend(["--shard", shard]);
        }
        bench(&args)
    };
    let whole = run(&dir.join("whole"), None);
    let mut shard_dirs = Vec::new();
    for k in 1..=3 {
        let shard_dir = dir.join(format!("shard-{k}"));
        run(&shard_dir, Some(&format!("{k}/3")));
        let part = report(&shard_dir);
        assert_eq!(part["shard"], format!("{k}/3"));
        // 8 cases over 3 shards: 3, 3 and 2.
        assert_eq!(
            part["scenarios"].as_array().unwrap().len(),
            if k < 3 { 3 } else { 2 }
        );
        shard_dirs.push(shard_dir);
    }
    let merged_dir = dir.join("merged");
    let mut args = vec!["merge"];
    args.extend(shard_dirs.iter().map(|d| d.to_str().unwrap()));
    args.extend(["--out", merged_dir.to_str().unwrap()]);
    let merged = bench(&args);
    assert_eq!(
        merged.status.code(),
        whole.status.code(),
        "{}",
        String::from_utf8_lossy(&merged.stderr)
    );
    let (one, joined) = (
        without_wall_clock(report(&dir.join("whole"))),
        without_wall_clock(report(&merged_dir)),
    );
    assert_eq!(one["scenarios"].as_array().unwrap().len(), 8);
    assert!(
        one["scenarios"][0]["traces"].is_array(),
        "per-frame data missing: {one}"
    );
    assert_eq!(joined, one);
    for scenario in one["scenarios"].as_array().unwrap() {
        if let Some(trace) = scenario["trace"].as_str() {
            assert!(merged_dir.join(trace).is_file(), "{trace} not copied");
        }
    }
    // A shard missing, or given twice, is refused with the reason.
    let refused = bench(&[
        "merge",
        shard_dirs[0].to_str().unwrap(),
        shard_dirs[0].to_str().unwrap(),
        "--out",
        dir.join("bad").to_str().unwrap(),
    ]);
    assert!(!refused.status.success());
    assert!(
        String::from_utf8_lossy(&refused.stderr).contains("shard 1/3 given 2 times"),
        "{}",
        String::from_utf8_lossy(&refused.stderr)
    );
}

#[test]
fn parallel_cases_score_as_one_runner_does_in_suite_order() {
    // Three different cases (another start and seed each), on one runner and on two at once:
    // the same scores, listed in the suite's order, whichever runner finished first.
    let dir = out_dir("jobs");
    let suite = dir.join("suite");
    std::fs::create_dir_all(&suite).unwrap();
    for (name, seed, x) in [("a", 5, "4.0"), ("b", 6, "3.5"), ("c", 7, "4.5")] {
        let script = SHORT
            .replace("short-walk", &format!("short-{name}"))
            .replace("seed = 5", &format!("seed = {seed}"))
            .replace("x = 4.0", &format!("x = {x}"));
        std::fs::write(suite.join(format!("{name}.toml")), script).unwrap();
    }
    let mut reports = Vec::new();
    for jobs in ["1", "2"] {
        let report_dir = dir.join(format!("jobs-{jobs}"));
        let output = bench(&[
            "run",
            suite.to_str().unwrap(),
            "--jobs",
            jobs,
            "--report",
            report_dir.to_str().unwrap(),
        ]);
        assert!(
            report_dir.join("report.json").is_file(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        reports.push(without_wall_clock(report(&report_dir)));
    }
    let names: Vec<&str> = reports[1]["scenarios"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["short-a", "short-b", "short-c"]);
    assert_ne!(
        reports[0]["scenarios"][0]["people"], reports[0]["scenarios"][1]["people"],
        "the cases differ, so their order is checked"
    );
    assert_eq!(reports[0], reports[1]);
}

#[test]
fn parallel_cases_refuse_one_shared_trace() {
    let dir = out_dir("jobs-record");
    let file = dir.join("short.toml");
    std::fs::write(&file, SHORT).unwrap();
    let trace = dir.join("all.mcap");
    let output = bench(&[
        "run",
        file.to_str().unwrap(),
        "--jobs",
        "2",
        "--record",
        trace.to_str().unwrap(),
    ]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("--jobs: 2;") && stderr.contains("--record"),
        "{stderr}"
    );
    assert!(!trace.exists(), "nothing was started");
}

#[test]
fn oracle_dataset_skips_variants_and_is_reproducible() {
    let suite = "scenarios/training/library/cross-near.toml";
    let export = |name: &str| {
        let dir = out_dir(name);
        let out = bench(&[
            "dataset",
            "--suite",
            suite,
            "--oracle",
            "--variants",
            "3",
            "--skip-variants",
            "1",
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        std::fs::read_to_string(dir.join("rows.jsonl")).unwrap()
    };
    let first = export("dataset-a");
    assert_eq!(first, export("dataset-b"), "same seed, same rows");
    let mut sequences = std::collections::BTreeSet::new();
    for line in first.lines().skip(1) {
        let row: Value = serde_json::from_str(line).unwrap();
        sequences.insert(row["sequence"].as_str().unwrap().to_owned());
        assert_eq!(row["features"].as_array().unwrap().len(), 58);
    }
    let expected: std::collections::BTreeSet<String> = ["#1", "#2"]
        .iter()
        .map(|v| format!("train-cross-near{v}"))
        .collect();
    assert_eq!(sequences, expected, "variant 0 left out");

    // Skipping every variant is an error that says so.
    let dir = out_dir("dataset-none");
    let out = bench(&[
        "dataset",
        "--suite",
        suite,
        "--oracle",
        "--variants",
        "1",
        "--skip-variants",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("cross-near.toml") && stderr.contains("skipping 1"),
        "{stderr}"
    );
}

#[test]
fn real_time_verdicts_come_from_the_detector_not_from_the_drain() {
    // The last frame's arm answer used to be applied and dropped before the end-of-case drain
    // looked for it: the drain then waited in vain and failed the case on its timeout, more
    // often on a quiet machine (a fast pipeline answers within the frame) than on a busy one.
    let dir = out_dir("realtime-drain");
    let file = dir.join("short.toml");
    std::fs::write(&file, SHORT).unwrap();
    //
    // A runner that fell behind real time also used to stop emptying its queue, which its own
    // frames fill too, until its next put blocked on itself: the run hung (seen with the CPU
    // shared four ways). Each run must end, well within its limit.
    let run = |name: &str| {
        let report_dir = dir.join(name);
        let finished = bench_within(
            &[
                "run",
                file.to_str().unwrap(),
                "--mode",
                "realtime",
                "--timeout",
                "10",
                "--report",
                report_dir.to_str().unwrap(),
            ],
            std::time::Duration::from_secs(150),
        );
        assert!(finished, "{name}: the real-time run hung");
        report(&report_dir)["scenarios"][0]["reasons"].to_string()
    };
    for i in 0..5 {
        let reasons = run(&format!("quiet-{i}"));
        assert!(
            !reasons.contains("no answer for frame"),
            "quiet run {i}: {reasons}"
        );
    }
    // Two more processes spinning, one per core: the runner falls behind real time.
    /// Spinning processes, killed when dropped (also when a run's assertion fails).
    struct Spinners(Vec<std::process::Child>);
    impl Drop for Spinners {
        fn drop(&mut self) {
            for spinner in &mut self.0 {
                let _ = spinner.kill();
                let _ = spinner.wait();
            }
        }
    }
    let spinners = Spinners(
        (0..2)
            .map(|_| {
                Command::new("sh")
                    .args(["-c", "while :; do :; done"])
                    .spawn()
                    .unwrap()
            })
            .collect(),
    );
    let busy: Vec<String> = (0..5).map(|i| run(&format!("busy-{i}"))).collect();
    drop(spinners);
    for (i, reasons) in busy.iter().enumerate() {
        assert!(
            !reasons.contains("no answer for frame"),
            "busy run {i}: {reasons}"
        );
    }
}

#[test]
fn a_trace_cut_by_kill_9_is_read_up_to_the_cut_and_replayed() {
    let dir = out_dir("kill-9");
    let suite = dir.join("suite");
    std::fs::create_dir_all(&suite).unwrap();
    for name in ["a", "b", "c"] {
        let mut scenario = SHORT.replace("short-walk", &format!("short-{name}"));
        if name == "b" {
            // Long enough that the kill below lands inside it on a fast host too: its 4 s
            // version could end within the poll and the wait (a race seen once).
            scenario = scenario.replace("duration = 4.0", "duration = 20.0");
        }
        std::fs::write(suite.join(format!("{name}.toml")), scenario).unwrap();
    }
    let trace = dir.join("t.mcap");
    let mut recorder = Command::new(binary())
        .args(["record", suite.to_str().unwrap(), "--out"])
        .arg(&trace)
        .current_dir(package_dir())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait until the second case has begun, then kill the recorder without warning.
    let started = Instant::now();
    loop {
        let check = bench(&["trace", "check", "--json", trace.to_str().unwrap()]);
        let cases = serde_json::from_slice::<Value>(&check.stdout)
            .ok()
            .and_then(|v| v["cases"].as_u64())
            .unwrap_or(0);
        if cases >= 2 {
            break;
        }
        assert!(
            started.elapsed() < Duration::from_secs(180),
            "the recording never reached case 2"
        );
        std::thread::sleep(Duration::from_millis(300));
    }
    std::thread::sleep(Duration::from_millis(800));
    recorder.kill().unwrap(); // SIGKILL
    let _ = recorder.wait();

    // The check reads what is there, says it is not finished, and exits non-zero.
    let check = bench(&["trace", "check", trace.to_str().unwrap()]);
    assert!(!check.status.success());
    let stdout = String::from_utf8_lossy(&check.stdout);
    assert!(stdout.contains("NOT finished"), "{stdout}");
    let stderr = String::from_utf8_lossy(&check.stderr);
    assert!(stderr.contains("t.mcap"), "{stderr}");

    // The replay recovers the complete first case and the frames of the second.
    let replay_dir = dir.join("replay");
    let replay = bench(&[
        "replay",
        trace.to_str().unwrap(),
        "--report",
        replay_dir.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&replay.stderr);
    assert!(stderr.contains("replaying the"), "{stderr}");
    let replayed = report(&replay_dir);
    let scenarios = replayed["scenarios"].as_array().unwrap();
    assert!(scenarios.len() >= 2, "{replayed}");
    assert_eq!(scenarios[0]["frames"], 60, "the first case is whole");
    let last = scenarios.last().unwrap();
    assert!(
        last["reasons"].to_string().contains("cut short"),
        "the cut case says so: {last}"
    );
}

/// `bench … --json` is for scripts: the JSON alone on stdout, progress on stderr.
#[test]
fn bench_scenario_json_is_json_alone_on_stdout() {
    let output = bench(&[
        "bench",
        "scenario",
        "--json",
        "--no-perception",
        "--cases",
        "1",
        "--frames",
        "10",
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let report: Value = serde_json::from_slice(&output.stdout).unwrap_or_else(|e| {
        panic!(
            "stdout is not JSON alone ({e}):\n{}",
            String::from_utf8_lossy(&output.stdout)
        )
    });
    assert_eq!(report["oracle_cases"], 1);
    assert!(report["zenoh_frames"].as_u64().unwrap() > 0);
    assert!(report["oracle_real_time_factor"].as_f64().unwrap() > 0.0);
}
