//! The system under test never sees the answers: a session from outside the run connects to
//! its listener, takes the arm node's place (so the run waits for it before the first frame),
//! subscribes to every key it can, and finds no label, onset, arrival or intent flag in any
//! message, while it does see the frames, people and decisions it needs. Needs what
//! `scripts/setup` installs and the default model.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

mod common;

use std::sync::{Arc, Mutex};

use hri_bench::progress::ProgressBar;
use hri_bench::running::nodes::{ArmConfig, NodeContext, spawn_arm};
use hri_bench::running::suite::{SuiteOptions, load_cases, run_suite};
use zenoh::Wait;

/// JSON keys that would give the answers away.
const TRUTH_KEYS: [&str; 5] = ["label", "onset", "intends", "arrival", "intent_from"];

fn keys(value: &serde_json::Value, out: &mut Vec<String>) {
    match value {
        serde_json::Value::Object(map) => {
            for (key, inner) in map {
                out.push(key.clone());
                keys(inner, out);
            }
        }
        serde_json::Value::Array(items) => items.iter().for_each(|v| keys(v, out)),
        _ => {}
    }
}

#[test]
fn an_outside_session_sees_no_label_or_onset() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("truth-off-bus");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("short.toml");
    std::fs::write(&file, common::walk_up("truth-off-bus", 9, 3.5, 0.2)).unwrap();
    let cases = load_cases(&file, Some(1), 0).unwrap();
    let model = hri_bench::models::default_model::ensure().unwrap();
    // A free loopback port for the run's listener.
    let endpoint = common::free_endpoint();
    let run_id = format!("truth-test-{}", std::process::id());
    let mut options = SuiteOptions::new(model);
    options.listen = Some(endpoint.clone());
    options.run_id = Some(run_id.clone());
    options.external = vec!["arm".to_owned()];
    let runner = std::thread::Builder::new()
        .name("suite".to_owned())
        .spawn(move || run_suite("truth", &cases, &options, &ProgressBar::hidden()))
        .unwrap();

    // The outside session: connect (retrying while the run starts listening), subscribe to
    // everything, and run the arm node.
    let outside = common::connect_when_listening(&endpoint);
    // (key, payload) of every sample the outside session receives.
    type Seen = Vec<(String, Vec<u8>)>;
    let seen: Arc<Mutex<Seen>> = Arc::default();
    let sink = seen.clone();
    let _everything = outside
        .declare_subscriber("**")
        .callback(move |sample| {
            sink.lock().unwrap().push((
                sample.key_expr().as_str().to_owned(),
                sample.payload().to_bytes().into_owned(),
            ));
        })
        .wait()
        .unwrap();
    let arm = spawn_arm(
        NodeContext {
            session: outside.clone(),
            run: run_id.clone(),
            stop: hri_bench::running::runner::stop_flag(),
            timeline: None,
        },
        ArmConfig::default(),
    )
    .unwrap();
    let run = runner.join().unwrap().unwrap();
    hri_bench::running::nodes::join("arm", arm).unwrap();
    assert_eq!(run.report.scenarios.len(), 1);
    assert!(
        run.report.scenarios[0]
            .reasons
            .iter()
            .all(|r| !r.contains("not ready")),
        "{:?}",
        run.report.scenarios[0].reasons
    );

    let seen = seen.lock().unwrap();
    let topics: std::collections::BTreeSet<String> = seen
        .iter()
        .map(|(key, _)| key.trim_start_matches(&format!("hri/{run_id}/")).to_owned())
        .collect();
    for needed in [
        "camera/image",
        "camera/info",
        "arm/state",
        "perception/people",
        "intent/state",
        "arm/command",
    ] {
        assert!(topics.contains(needed), "{needed} not seen: {topics:?}");
    }
    assert!(!topics.contains("truth/people"), "{topics:?}");
    for (key, payload) in seen.iter() {
        let Ok(value) = serde_json::from_slice::<serde_json::Value>(payload) else {
            continue; // the binary frames
        };
        let mut found = Vec::new();
        keys(&value, &mut found);
        for banned in TRUTH_KEYS {
            assert!(
                !found.iter().any(|k| k == banned),
                "{key} carries {banned:?}: {value}"
            );
        }
    }
}
