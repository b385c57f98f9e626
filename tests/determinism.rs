//! Same case, same messages (copper's record A == record B == resim(A)): one short case is run
//! twice through the whole loop in lockstep and recorded, then the first trace is replayed
//! through the perception and intent nodes' logic and recorded again. The three traces are
//! compared message by message, per channel, by a digest of each message: not only the report.
//!
//! The one field left out of the digest is `perception/people`'s `timings` (wall-clock
//! milliseconds of each perception stage, which a busy machine changes); everything else,
//! frames included, must be bit-identical.
//!
//! `scripts/check` runs this as its own named step (`cargo test --test determinism --
//! --ignored`); it needs what `scripts/setup` installs and the default model.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use hri_bench::progress::ProgressBar;
use hri_bench::running::suite::{SuiteOptions, run_suite};
use hri_bench::wire::digest::Digest;

mod common;

fn out_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("determinism");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Per channel: the number of messages and a digest of their (log time, payload) sequence.
fn channel_digests(path: &Path) -> BTreeMap<String, (usize, u64)> {
    let bytes = std::fs::read(path).unwrap();
    let mut digests: BTreeMap<String, (usize, Digest)> = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let topic = message.channel.topic.clone();
        let mut payload: serde_json::Value = serde_json::from_slice(&message.data).unwrap();
        if topic == "/perception/people"
            && let Some(object) = payload.as_object_mut()
        {
            object.remove("timings");
        }
        let entry = digests.entry(topic).or_insert((0, Digest::new()));
        entry.0 += 1;
        entry.1.update_bytes(&message.log_time.to_le_bytes());
        entry.1.update_bytes(payload.to_string().as_bytes());
    }
    digests
        .into_iter()
        .map(|(topic, (count, digest))| (topic, (count, digest.value())))
        .collect()
}

#[test]
#[ignore = "a named step of scripts/check (needs the setup's models and the default model)"]
fn two_recordings_and_a_replay_carry_the_same_messages() {
    let dir = out_dir();
    let file = dir.join("walk.toml");
    // One person walks toward the robot for 3 s, intending to interact.
    std::fs::write(&file, common::walk_up("determinism-walk", 5, 4.0, 0.3)).unwrap();
    let cases = hri_bench::running::suite::load_cases(&file, Some(1), 0).unwrap();
    let model = hri_bench::models::default_model::ensure().unwrap();
    let record = |name: &str| {
        let path = dir.join(name);
        let mut options = SuiteOptions::new(model.clone());
        options.record = Some(path.clone());
        // Times from zero: a real epoch would differ between the two recordings.
        options.trace_clock = hri_bench::wire::trace::TraceClock::Sim;
        let run = run_suite("determinism", &cases, &options, &ProgressBar::hidden()).unwrap();
        (path, run.report)
    };
    let (a, report_a) = record("a.mcap");
    let (b, report_b) = record("b.mcap");
    let digests_a = channel_digests(&a);
    let digests_b = channel_digests(&b);
    for topic in [
        "/run/case",
        "/camera/image",
        "/camera/info",
        "/arm/state",
        "/truth/people",
        "/perception/people",
        "/intent/state",
        "/arm/command",
    ] {
        let (count, _) = digests_a.get(topic).copied().unwrap_or_default();
        assert!(count > 0, "{topic} is missing from the trace");
    }
    assert_eq!(
        digests_a, digests_b,
        "two recordings of the same case differ"
    );
    // The person's score, without the one wall-clock figure in it (the compute-inclusive
    // latency adds the frame's measured processing time).
    let person = |r: &hri_bench::reporting::report::Report| {
        let mut p = r.scenarios[0].people[0].clone();
        p.onset_latency_with_compute_ms = None;
        p
    };
    assert_eq!(person(&report_a), person(&report_b));

    // The replay reruns perception and intent on A's frames: every channel it writes again
    // carries the same messages as A's.
    let replayed = dir.join("replay.mcap");
    let (report_r, _) = hri_bench::running::replay::replay(
        &a,
        &model,
        hri_intent::DetectorConfig::default(),
        &hri_bench::running::quantized::PerceptionSettings::default(),
        Some(&replayed),
        &ProgressBar::hidden(),
    )
    .unwrap();
    let digests_r = channel_digests(&replayed);
    for topic in [
        "/run/case",
        "/camera/image",
        "/truth/people",
        "/perception/people",
        "/camera/annotations",
        "/intent/state",
        "/intent/probability",
    ] {
        assert_eq!(
            digests_r.get(topic),
            digests_a.get(topic),
            "{topic}: the replay differs from the recording"
        );
    }
    assert_eq!(
        person(&report_r).onset_latency_ms,
        person(&report_a).onset_latency_ms
    );
}
