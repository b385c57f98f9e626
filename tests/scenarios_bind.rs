//! The shipped regression scripts can judge every detector: each person is in view long enough
//! for a decision (a full window and a k_run run), and each approach's late bounds fall no later
//! than the person's arrival (plus the response's stated slack), inside the scenario
//! ([`hri_bench::running::binding::binding_problems`], what `hri-bench check` and every scoring command run). Runs the
//! scripts' worlds without rendering (the oracle), first variants of each file. Needs the
//! MakeHuman assets that `scripts/setup` extracts.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use hri_bench::running::binding::{Strictness, binding_problems};
use hri_bench::running::suite::load_cases;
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
    let mut problems = Vec::new();
    for case in &cases {
        problems.extend(
            binding_problems(
                case,
                &assets,
                hri_intent::DetectorConfig::default(),
                Strictness::Suite,
            )
            .unwrap(),
        );
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert!(cases.len() >= 19 * VARIANTS as usize);
}
