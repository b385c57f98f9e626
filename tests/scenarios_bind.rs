//! The shipped regression scripts can judge every detector: each person is in view long enough
//! for a decision (a full window and a k_run run), and each approach's late bounds fall no later
//! than the person's arrival (plus the response's stated slack), inside the scenario. Runs the
//! scripts' worlds without rendering (the oracle), first variants of each file. Needs the
//! MakeHuman assets that `scripts/setup` extracts.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use hri_bench::running::suite::load_cases;
use hri_intent::features::{K_RUN, WINDOW};
use hri_scenarios::Deadline;
use hri_sim::World;
use hri_sim::human::HumanAssets;

/// Variants of each file checked.
const VARIANTS: u32 = 4;

#[test]
fn every_person_is_in_view_long_enough_and_every_bound_binds() {
    let assets = HumanAssets::load(&hri_bench::paths::asset_dir()).unwrap();
    let suites = std::path::PathBuf::from(
        std::env::var("CARGO_MANIFEST_DIR")
            .expect("cargo sets CARGO_MANIFEST_DIR when it runs a test"),
    )
    .join("scenarios/suites");
    let cases = load_cases(&suites, Some(VARIANTS), 0).unwrap();
    // Frames in view a decision needs: the warm-up, then k_run frames at or above τ.
    let needed = WINDOW - 1 + K_RUN;
    let mut problems = Vec::new();
    for case in &cases {
        let mut world = World::new(case, &assets, false).unwrap();
        let mut in_view = vec![0usize; case.people.len()];
        let (mut onset, mut arrival) =
            (vec![None; case.people.len()], vec![None; case.people.len()]);
        for _ in 0..world.frame_count() {
            let observation = world.observe().unwrap();
            for person in &observation.truth {
                let i = person.id as usize;
                if person.truth.bbox.is_some() {
                    in_view[i] += 1;
                }
                onset[i] = onset[i].or(person.onset);
                arrival[i] = arrival[i].or(person.arrival);
            }
            world.advance_frame();
        }
        let end = case.duration;
        for person in &case.people {
            let i = person.id as usize;
            if in_view[i] < needed {
                problems.push(format!(
                    "{} person {}: in view for {} frames, fewer than the {needed} a decision needs",
                    case.name, person.id, in_view[i]
                ));
            }
            if person.intent_from.is_none() {
                continue;
            }
            let Some(onset) = onset[i] else {
                problems.push(format!(
                    "{}: person {}'s onset never comes",
                    case.name, person.id
                ));
                continue;
            };
            let Some(arrived) = arrival[i] else {
                problems.push(format!("{}: person {} never arrives", case.name, person.id));
                continue;
            };
            let late = case
                .criteria
                .onset_window
                .1
                .resolve(onset, Some(arrived), end);
            if late > arrived + 1e-9 {
                problems.push(format!(
                    "{}: person {} may be decided until {late:.2} s, after arriving at {arrived:.2} s",
                    case.name, person.id
                ));
            }
            let response = case
                .criteria
                .response_within
                .resolve(onset, Some(arrived), end);
            let slack = match case.criteria.response_within {
                Deadline::Arrival(offset) => offset.max(0.0),
                Deadline::Seconds(_) => 1.0,
            };
            if response > arrived + slack + 1e-9 || response > end {
                problems.push(format!(
                    "{}: the arm may respond until {response:.2} s (arrival {arrived:.2} s, end {end} s)",
                    case.name
                ));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert!(cases.len() >= 19 * VARIANTS as usize);
}
