//! Nodes that misbehave fail their case with a reason naming the node, and the suite goes on:
//! an external intent node that answers garbage, one that speaks another wire version, and one
//! whose model cannot load.
//! (A killed node and a node that stops answering are in `tests/cli_run.rs`.) Needs what
//! `scripts/setup` installs and the default model.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

mod common;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use hri_bench::progress::ProgressBar;
use hri_bench::running::suite::{SuiteOptions, load_cases, run_suite};
use hri_bench::wire::topics::{self, Control, NodeReady};
use zenoh::Wait;

const SHORT: &str = r#"name = "misbehave"
seed = 3
duration = 3.0
[[person]]
start = { x = 3.5, y = 0.2, heading = 180 }
[[person.action]]
walk = { to = [[2.5, 0.0]], speed = 0.8 }
"#;

/// How the fake intent node misbehaves.
#[derive(Clone, Copy)]
enum Fault {
    /// Ready, then bytes that are not an `IntentMessage`.
    Garbage,
    /// Ready, but of wire version 1.
    OldVersion,
    /// The real intent node, given a model that does not exist.
    CannotLoad,
}

/// Runs two cases with the intent node replaced by a fake one on an outside session; returns
/// each case's reasons.
fn run_with(fault: Fault, tag: &str) -> Vec<String> {
    let dir =
        std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("misbehave-{tag}"));
    let suite = dir.join("suite");
    std::fs::create_dir_all(&suite).unwrap();
    for name in ["a", "b"] {
        std::fs::write(
            suite.join(format!("{name}.toml")),
            SHORT.replace("misbehave", &format!("misbehave-{name}")),
        )
        .unwrap();
    }
    let cases = load_cases(&suite, Some(1), 0).unwrap();
    let model = hri_bench::models::default_model::ensure().unwrap();
    let endpoint = common::free_endpoint();
    let run = format!("misbehave-{tag}-{}", std::process::id());
    let mut options = SuiteOptions::new(model);
    options.listen = Some(endpoint.clone());
    options.run_id = Some(run.clone());
    options.external = vec!["intent".to_owned()];
    options.timeout = Duration::from_secs(6);
    let runner = std::thread::Builder::new()
        .name("suite".to_owned())
        .spawn(move || run_suite("misbehave", &cases, &options, &ProgressBar::hidden()))
        .unwrap();

    let session = common::connect_when_listening(&endpoint);
    let done = Arc::new(AtomicBool::new(false));
    let stop = done.clone();
    if let Fault::CannotLoad = fault {
        let node = hri_bench::running::nodes::spawn_intent(
            hri_bench::running::nodes::NodeContext {
                session,
                run,
                stop: done.clone(),
                timeline: None,
            },
            dir.join("no-such-model"),
            hri_intent::DetectorConfig::default(),
        )
        .unwrap();
        let outcome = runner.join().unwrap().unwrap();
        done.store(true, Ordering::Relaxed);
        let error = node.join().unwrap().unwrap_err().to_string();
        assert!(error.contains("no-such-model"), "{error}");
        return outcome
            .report
            .scenarios
            .iter()
            .map(|s| s.reasons.join("; "))
            .collect();
    }
    let fake = std::thread::Builder::new()
        .name("fake-intent".to_owned())
        .spawn(move || {
            let control = session
                .declare_subscriber(topics::key(&run, topics::RUN_CONTROL))
                .wait()
                .unwrap();
            let people = session
                .declare_subscriber(topics::key(&run, topics::PERCEPTION_PEOPLE))
                .wait()
                .unwrap();
            while !stop.load(Ordering::Relaxed) {
                while let Ok(Some(sample)) = control.try_recv() {
                    if let Ok(Control::Start { case }) =
                        serde_json::from_slice::<Control>(&sample.payload().to_bytes())
                    {
                        let ready = NodeReady {
                            version: match fault {
                                Fault::OldVersion => 1,
                                _ => topics::WIRE_VERSION,
                            },
                            node: "intent".to_owned(),
                            case,
                        };
                        session
                            .put(
                                topics::key(&run, topics::NODE_READY),
                                serde_json::to_vec(&ready).unwrap(),
                            )
                            .wait()
                            .unwrap();
                    }
                }
                if let Ok(Some(_)) = people.recv_timeout(Duration::from_millis(20)) {
                    session
                        .put(
                            topics::key(&run, topics::INTENT_STATE),
                            b"{not json".to_vec(),
                        )
                        .wait()
                        .unwrap();
                }
            }
        })
        .unwrap();
    let outcome = runner.join().unwrap().unwrap();
    assert_eq!(
        outcome.report.model,
        hri_bench::running::suite::EXTERNAL_INTENT,
        "the report credits the external node, not --model"
    );
    done.store(true, Ordering::Relaxed);
    fake.join().unwrap();
    assert!(dir.join("suite").is_dir());
    outcome
        .report
        .scenarios
        .iter()
        .map(|s| s.reasons.join("; "))
        .collect()
}

#[test]
fn a_node_that_answers_garbage_fails_each_case_naming_it() {
    let reasons = run_with(Fault::Garbage, "garbage");
    assert_eq!(reasons.len(), 2, "the suite stopped: {reasons:?}");
    for reason in &reasons {
        assert!(reason.contains("intent node answered garbage"), "{reason}");
    }
}

#[test]
fn a_node_of_another_wire_version_is_refused_naming_it() {
    let reasons = run_with(Fault::OldVersion, "version");
    assert_eq!(reasons.len(), 2, "the suite stopped: {reasons:?}");
    for reason in &reasons {
        assert!(
            reason.contains("intent node: speaks wire version 1, expected 2"),
            "{reason}"
        );
    }
}

#[test]
fn a_node_whose_model_cannot_load_fails_each_case_naming_it() {
    let reasons = run_with(Fault::CannotLoad, "cannot-load");
    assert_eq!(reasons.len(), 2, "the suite stopped: {reasons:?}");
    for reason in &reasons {
        // Its failure, not the runner's timeout waiting for a `ready` that never comes.
        assert!(
            reason.contains("intent node failed: intent model") && reason.contains("no-such-model"),
            "{reason}"
        );
    }
}
