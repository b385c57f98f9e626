//! The lockstep timeline (`hri_bench::running::timeline`): a short case run with every node in this
//! process marks each frame at every point of the loop, so `bench scenario` can say where a
//! serial frame's time went; and it changes nothing the case scores.
#![allow(clippy::unwrap_used)]

use std::sync::Arc;

use hri_bench::progress::ProgressBar;
use hri_bench::running::suite::{SuiteOptions, load_cases, run_suite};
use hri_bench::running::timeline::{LEG_NAMES, Timeline};

mod common;

#[test]
fn every_frame_of_a_serial_case_passes_every_point_and_the_score_is_unchanged() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("timeline");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("short.toml");
    std::fs::write(&file, common::walk_up("timeline", 4, 3.5, 0.2)).unwrap();
    let cases = load_cases(&file, Some(1), 0).unwrap();
    let model = hri_bench::models::default_model::ensure().unwrap();

    let plain = SuiteOptions::new(model.clone());
    let without = run_suite("timeline-off", &cases, &plain, &ProgressBar::hidden()).unwrap();
    let timeline = Arc::new(Timeline::new());
    let mut marked = SuiteOptions::new(model);
    marked.timeline = Some(timeline.clone());
    let with = run_suite("timeline-on", &cases, &marked, &ProgressBar::hidden()).unwrap();

    let frames = with.report.scenarios[0].frames;
    assert_eq!(frames, 45, "3 s at 15 fps");
    let (legs, complete) = timeline.legs();
    // Lockstep with no latency collects every frame's answers before the next starts.
    assert_eq!(complete, frames as usize, "{legs:?}");
    let names: Vec<&str> = legs.iter().map(|(name, _)| *name).collect();
    assert_eq!(names, LEG_NAMES);
    for (name, ms) in &legs {
        assert!(ms.is_finite() && *ms >= 0.0, "{name}: {ms}");
    }
    let ms = |leg: &str| legs.iter().find(|(name, _)| *name == leg).unwrap().1;
    // Rendering and the pose network take real time; the marks sit around them.
    assert!(ms("sim_render") > 0.0 && ms("pose") > 0.0, "{legs:?}");

    // The marks read the clock only: the same case scores the same with and without them
    // (all but the latency plus each frame's measured compute time, which is the clock's).
    let score = |run: &hri_bench::running::suite::SuiteRun| {
        let s = &run.report.scenarios[0];
        let mut people = serde_json::to_value(&s.people).unwrap();
        for person in people.as_array_mut().unwrap() {
            person
                .as_object_mut()
                .unwrap()
                .remove("onset_latency_with_compute_ms");
        }
        (s.passed, people)
    };
    assert_eq!(score(&with), score(&without));
}
