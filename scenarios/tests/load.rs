//! Scenario files: the shipped suites load and expand; malformed files give line-accurate
//! errors; variants are seeded and reproducible.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use std::path::{Path, PathBuf};

use hri_scenarios::{Action, ScenarioError, load_str, load_suite};

const GOOD: &str = r#"name = "ok"
duration = 5.0

[[person]]
start = { x = 4.0, y = 0.0, heading = 180 }
intent_from = 1

[[person.action]]
walk = { to = [[1.5, 0.0]], speed = 1.0 }
"#;

fn error_at(source: &str) -> (usize, usize, String) {
    match load_str(source, Path::new("bad.toml")).unwrap_err() {
        ScenarioError::Invalid {
            line,
            column,
            message,
            path,
        } => {
            assert_eq!(path, PathBuf::from("bad.toml"));
            (line, column, message)
        }
        other => panic!("unexpected {other}"),
    }
}

#[test]
fn a_good_file_expands() {
    let scenario = load_str(GOOD, Path::new("good.toml")).unwrap();
    let cases = scenario.expand();
    assert_eq!(cases.len(), 1);
    assert_eq!(cases[0].people[0].intent_from, Some(0));
    assert!(matches!(cases[0].people[0].actions[0], Action::Walk { .. }));
    assert_eq!(cases[0].camera.rate, 15.0);
    // Hair is opt-in: absent in the file, none in the case.
    assert_eq!(cases[0].people[0].body.hair, None);
    let haired = GOOD.replace(
        "start = { x = 4.0",
        "body = { hair = 3 }\nstart = { x = 4.0",
    );
    let case = load_str(&haired, Path::new("hair.toml")).unwrap().case(0);
    assert_eq!(case.people[0].body.hair, Some(3));
}

#[test]
fn malformed_files_name_the_line_and_column() {
    let unknown_action = format!("{GOOD}[[person.action]]\njump = {{ height = 2 }}\n");
    let cases: Vec<(&str, usize, &str)> = vec![
        // 1. TOML syntax
        ("name = \"x\"\nduration = = 5\n", 2, "expected"),
        // 2. unknown top-level field
        (
            "name = \"x\"\nduration = 5.0\ncolour = 3\n",
            3,
            "unknown field",
        ),
        // 3. wrong type
        (
            "name = \"x\"\nduration = \"long\"\n",
            2,
            "expected a number, { uniform = [low, high] }",
        ),
        // 4. missing required field
        (
            "name = \"x\"\n[[person]]\nstart = { x = 1.0, y = 0.0 }\n",
            1,
            "duration",
        ),
        // 5. unknown action
        (&unknown_action, 11, "unknown variant"),
        // 6. speed out of range
        (
            "name = \"x\"\nduration = 5.0\n[[person]]\nstart = { x = 1.0, y = 0.0 }\n[[person.action]]\nwalk = { to = [[1.0, 1.0]], speed = 9.0 }\n",
            6,
            "walk.speed",
        ),
        // 7. intent_from beyond the script
        (
            "name = \"x\"\nduration = 5.0\n[[person]]\nstart = { x = 1.0, y = 0.0 }\nintent_from = 4\n[[person.action]]\nidle = { duration = 1.0 }\n",
            5,
            "intent_from = 4",
        ),
        // 8. bad distribution
        (
            "name = \"x\"\nduration = { uniform = [5.0, 2.0] }\n",
            2,
            "low <= high",
        ),
        // 9. unknown expression
        (
            "name = \"x\"\nduration = 5.0\n[[person]]\nstart = { x = 1.0, y = 0.0 }\n[[person.action]]\nexpression = { name = \"smug\" }\n",
            5,
            "smug",
        ),
        // 10. camera rate out of range
        (
            "name = \"x\"\nduration = 5.0\n[camera]\nrate = 500.0\n",
            3,
            "camera.rate",
        ),
        // 11. robot start with the wrong joint count
        (
            "name = \"x\"\nduration = 5.0\n[robot]\nstart = [0.0, 1.0]\n",
            3,
            "6 finite joint angles",
        ),
        // 12. body parameter out of 0..1
        (
            "name = \"x\"\nduration = 5.0\n[[person]]\nbody = { gender = 2.0 }\nstart = { x = 1.0, y = 0.0 }\n",
            4,
            "body.gender",
        ),
        // 13. bad look target
        (
            "name = \"x\"\nduration = 5.0\n[[person]]\nstart = { x = 1.0, y = 0.0 }\n[[person.action]]\nlook = { at = \"moon\" }\n",
            5,
            "look.at",
        ),
        // 14. unknown mount
        (
            "name = \"x\"\nduration = 5.0\n[camera]\nmount = \"ceiling\"\n",
            4,
            "unknown variant",
        ),
    ];
    for (i, (source, line, needle)) in cases.iter().enumerate() {
        let (got_line, column, message) = error_at(source);
        assert_eq!(got_line, *line, "case {}: {message}", i + 1);
        assert!(column >= 1);
        assert!(
            message.contains(needle),
            "case {}: {message:?} lacks {needle:?}",
            i + 1
        );
    }
}

#[test]
fn variants_are_seeded_and_differ() {
    let source = r#"name = "v"
seed = 9
variants = 5
duration = { uniform = [4.0, 8.0] }
"#;
    let scenario = load_str(source, Path::new("v.toml")).unwrap();
    let a = scenario.expand();
    let b = scenario.expand();
    assert_eq!(a, b, "same seed, same cases");
    assert_eq!(a.len(), 5);
    assert_eq!(a[3].name, "v#3");
    let durations: Vec<f64> = a.iter().map(|c| c.duration).collect();
    assert!(durations.iter().all(|d| (4.0..=8.0).contains(d)));
    assert!(durations.windows(2).any(|w| w[0] != w[1]), "{durations:?}");
}

#[test]
fn the_shipped_suites_and_training_scripts_load_and_hold_hundreds_of_sequences() {
    let mut total = 0;
    let mut with_intent = 0;
    for (root, suite) in ["suites", "training"].into_iter().flat_map(|root| {
        ["library", "corridor", "two-person", "negatives"].map(move |suite| (root, suite))
    }) {
        let root = std::path::PathBuf::from(
            std::env::var("CARGO_MANIFEST_DIR")
                .expect("cargo sets CARGO_MANIFEST_DIR when it runs a test"),
        )
        .join(root);
        let scenarios = load_suite(&root.join(suite)).unwrap();
        assert!(!scenarios.is_empty(), "{suite}");
        for scenario in scenarios {
            for case in scenario.expand() {
                total += 1;
                if case.people.iter().any(|p| p.intent_from.is_some()) {
                    with_intent += 1;
                }
                if suite == "negatives" {
                    assert!(
                        case.people.iter().all(|p| p.intent_from.is_none()),
                        "{}",
                        case.name
                    );
                }
            }
        }
    }
    assert!(total >= 400, "{total} sequences");
    assert!(
        with_intent >= 80 && with_intent < total,
        "{with_intent} of {total} with intent"
    );
}

#[test]
fn criteria_that_cannot_fail_are_refused_where_they_are_written() {
    let with = |criteria: &str| format!("{GOOD}\n[criteria]\n{criteria}\n");
    // A late bound after the end of the 5 s scenario can never fail.
    let (line, column, message) = error_at(&with("onset_window = [-1.0, 6.0]"));
    assert_eq!((line, column), (11, 1), "{message}");
    assert!(
        message.contains("after the end of the scenario"),
        "{message}"
    );
    // The early bound after the late one.
    let (_, _, message) = error_at(&with("onset_window = [2.0, 1.0]"));
    assert!(
        message.contains("expected a finite bound after 2 s"),
        "{message}"
    );
    // A response deadline after the end.
    let (_, _, message) = error_at(&with("response_within = 5.0"));
    assert!(message.contains("criteria.response_within"), "{message}");
    // "arrival" for a person who never walks from their onset on.
    let standing = GOOD.replace(
        "walk = { to = [[1.5, 0.0]], speed = 1.0 }",
        "idle = { duration = 2.0 }",
    );
    let (_, _, message) = error_at(&format!(
        "{standing}\n[criteria]\nonset_window = [-1.0, \"arrival\"]\n"
    ));
    assert!(message.contains("never arrive"), "{message}");
    // Neither a number nor "arrival".
    let (_, _, message) = error_at(&with("onset_window = [-1.0, \"soon\"]"));
    assert!(message.contains("\"arrival\""), "{message}");
}

#[test]
fn arrival_bounds_parse_with_an_offset() {
    for (text, offset) in [("arrival", 0.0), ("arrival+0.5", 0.5), ("arrival-1", -1.0)] {
        let source = format!(
            "{GOOD}\n[criteria]\nonset_window = [-1.0, \"{text}\"]\nresponse_within = \"{text}\"\n"
        );
        let case = load_str(&source, Path::new("arrival.toml"))
            .unwrap()
            .case(0);
        assert_eq!(
            case.criteria.onset_window.1,
            hri_scenarios::Deadline::Arrival(offset)
        );
        assert_eq!(
            case.criteria.onset_window.1.resolve(1.0, Some(4.0), 9.0),
            4.0 + offset
        );
        // Not arrived within the case: the case's end bounds it.
        assert_eq!(case.criteria.onset_window.1.resolve(1.0, None, 9.0), 9.0);
        let json = serde_json::to_string(&case.criteria).unwrap();
        let back: hri_scenarios::Criteria = serde_json::from_str(&json).unwrap();
        assert_eq!(back, case.criteria, "{json}");
    }
}

/// The shipped search targets load and name the distributions their comments promise.
#[test]
fn the_search_targets_name_their_distributions() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("search");
    for scenario in load_suite(&root).unwrap() {
        let source = std::fs::read_to_string(scenario.path()).unwrap();
        let parameters = scenario.parameters();
        assert!(parameters.len() >= 4, "{}", scenario.name);
        for parameter in &parameters {
            assert!(
                source[parameter.span.clone()].contains("uniform"),
                "{parameter:?}"
            );
        }
        for named in ["person1.start.x", "person1.body.height"] {
            assert!(parameters.iter().any(|p| p.name == named), "{named}");
        }
        // Each comment's parameter names are real ones.
        for word in source.split(|c: char| c.is_whitespace() || c == ',' || c == '(' || c == ')') {
            let word = word.trim_end_matches(['.', ';', ':']);
            if word.starts_with("person1.")
                && !word.ends_with('/')
                && word.matches('.').count() >= 2
            {
                assert!(
                    parameters.iter().any(|p| p.name == word),
                    "{}: {word}",
                    scenario.name
                );
            }
        }
    }
}

/// Overlays: each draws its numbers, names its parameters, and a bad one is refused at its
/// line with what is expected.
#[test]
fn overlays_load_draw_and_refuse_bad_triggers_by_line() {
    let with = |overlay: &str| format!("{GOOD}{overlay}");
    let good = with(
        "[[person.overlay]]\nwhen = { within = { uniform = [2.0, 3.0] } }\nlook = \"robot\"\nhold = 1.5\n\
         [[person.overlay]]\nwhen = { after = 1 }\nexpression = { name = \"happy\", intensity = 0.8 }\n",
    );
    let scenario = load_str(&good, Path::new("overlay.toml")).unwrap();
    let names: Vec<String> = scenario.parameters().into_iter().map(|p| p.name).collect();
    assert_eq!(names, ["person1.overlay1.when.within"]);
    let case = scenario.case(0);
    let overlays = &case.people[0].overlays;
    assert_eq!(overlays.len(), 2);
    match overlays[0].when {
        hri_scenarios::When::Within(d) => assert!((2.0..=3.0).contains(&d)),
        ref other => panic!("{other:?}"),
    }
    assert_eq!(overlays[1].when, hri_scenarios::When::After(0));
    for (overlay, expected) in [
        (
            "when = { after = 1 }\nlook = \"robot\"\nwave = 1.0\n",
            "2 effects",
        ),
        (
            "when = { after = 4 }\nwave = 1.0\n",
            "when.after = 4: expected an action number 1..=1",
        ),
        (
            "when = { beside = { person = 3, within = 1.0 } }\nwave = 1.0\n",
            "when.beside.person = 3",
        ),
        (
            "when = { at = 1.0 }\nwave = 1.0\nhold = 2.0\n",
            "only a look holds",
        ),
        (
            "when = { soon = 1.0 }\nwave = 1.0\n",
            "unknown variant `soon`",
        ),
    ] {
        let (line, _, message) = error_at(&with(&format!("[[person.overlay]]\n{overlay}")));
        assert!(message.contains(expected), "{overlay}: {message}");
        assert!(line >= 10, "{overlay}: line {line}");
    }
}

/// Appearance values may be distributions: each variant draws a palette index (rounded down).
#[test]
fn skin_clothes_and_hair_may_be_distributions() {
    let source = GOOD.replace(
        "start = {",
        "body = { skin = { uniform = [0, 6] }, shirt = 2.7, hair = { uniform = [0, 5] } }\nstart = {",
    );
    let mut scenario = load_str(&source, Path::new("looks.toml")).unwrap();
    let names: Vec<String> = scenario.parameters().into_iter().map(|p| p.name).collect();
    assert_eq!(names, ["person1.body.skin", "person1.body.hair"]);
    scenario.variants = toml::Spanned::new(0..0, 40);
    let skins: std::collections::BTreeSet<u32> = scenario
        .expand()
        .iter()
        .map(|c| c.people[0].body.skin)
        .collect();
    assert!(
        skins.len() >= 4 && skins.iter().all(|s| *s <= 6),
        "{skins:?}"
    );
    let case = scenario.case(0);
    assert_eq!(case.people[0].body.shirt, 2);
    assert!(case.people[0].body.hair.is_some_and(|h| h <= 5));
    let (_, _, message) = error_at(&GOOD.replace("start = {", "body = { skin = -1 }\nstart = {"));
    assert!(message.contains("body.skin (palette index)"), "{message}");
}

/// A `[light]` table draws its numbers (search parameters `light.*`) and refuses values out of
/// range by name.
#[test]
fn the_light_table_draws_and_refuses_bad_values() {
    let source = GOOD.replace(
        "[[person]]",
        "[light]\nintensity = { uniform = [0.5, 1.5] }\ntemperature = 2700\n\n[[person]]",
    );
    let scenario = load_str(&source, Path::new("lit.toml")).unwrap();
    let names: Vec<String> = scenario.parameters().into_iter().map(|p| p.name).collect();
    assert_eq!(names, ["light.intensity"]);
    let light = scenario.case(0).light.unwrap();
    assert!((0.5..=1.5).contains(&light.intensity) && light.temperature == 2700.0);
    assert!(
        load_str(GOOD, Path::new("dark.toml"))
            .unwrap()
            .case(0)
            .light
            .is_none()
    );
    let (_, _, message) =
        error_at(&GOOD.replace("[[person]]", "[light]\nelevation = 120\n[[person]]"));
    assert!(message.contains("light.elevation (deg)"), "{message}");
}
