//! The bench's own model never trains on what it is scored on: no regression case, file,
//! seed or script reaches the default model's rows, and the model is named by the training
//! scripts alone (editing a regression scenario does not retrain it).

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use hri_bench::models::default_model::{self, TRAINING_CASES_FILE, TrainingCase};
use hri_bench::running::suite::load_cases;

fn repository(relative: &str) -> PathBuf {
    PathBuf::from(
        std::env::var("CARGO_MANIFEST_DIR")
            .expect("cargo sets CARGO_MANIFEST_DIR when it runs a test"),
    )
    .join(relative)
}

/// A scenario file's script: its people, paths and actions, without the name, description,
/// seed, variant count, criteria or comments.
fn script(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let value: toml::Value = toml::from_str(&text).unwrap();
    value["person"].to_string()
}

fn files(root: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(root).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            out.extend(files(&path));
        } else if path.extension().is_some_and(|e| e == "toml") {
            out.push(path);
        }
    }
    out.sort();
    out
}

#[test]
fn no_regression_case_file_seed_or_script_reaches_the_default_models_rows() {
    let suites = repository("scenarios/suites");
    let training = repository("scenarios/training");
    assert_eq!(
        std::fs::canonicalize(default_model::training_scenarios()).unwrap(),
        std::fs::canonicalize(&training).unwrap()
    );
    let regression = load_cases(&suites, None, 0).unwrap();
    let (oracle, perception) = default_model::training_cases().unwrap();
    assert!(!oracle.is_empty() && !perception.is_empty());
    let names: BTreeSet<&str> = regression.iter().map(|c| c.name.as_str()).collect();
    let seeds: BTreeSet<u64> = regression.iter().map(|c| c.seed).collect();
    let regression_files: BTreeSet<PathBuf> = files(&suites)
        .iter()
        .map(|f| std::fs::canonicalize(f).unwrap())
        .collect();
    for case in oracle.iter().chain(&perception) {
        assert!(
            !names.contains(case.name.as_str()),
            "{} is a regression case",
            case.name
        );
        assert!(
            !seeds.contains(&case.seed),
            "{}: seed {} is a regression seed",
            case.name,
            case.seed
        );
        let file = std::fs::canonicalize(&case.source).unwrap();
        assert!(
            !regression_files.contains(&file),
            "{} is a regression file",
            file.display()
        );
        assert!(file.starts_with(std::fs::canonicalize(&training).unwrap()));
    }
    // No training file shares a script (people, paths, actions) with a regression file.
    let regression_scripts: Vec<(PathBuf, String)> = files(&suites)
        .into_iter()
        .map(|f| (f.clone(), script(&f)))
        .collect();
    for file in files(&training) {
        let mine = script(&file);
        for (other, theirs) in &regression_scripts {
            assert_ne!(
                &mine,
                theirs,
                "{} repeats {}",
                file.display(),
                other.display()
            );
        }
    }
    // The model folder lists the cases its rows came from: none is a regression case.
    let folder = default_model::folder().unwrap();
    if let Ok(listing) = std::fs::read(folder.join(TRAINING_CASES_FILE)) {
        let listed: Vec<TrainingCase> = serde_json::from_slice(&listing).unwrap();
        assert_eq!(listed.len(), oracle.len() + perception.len());
        for case in &listed {
            assert!(!names.contains(case.name.as_str()), "{}", case.name);
            assert!(!seeds.contains(&case.seed), "{}", case.name);
        }
    }
}

#[test]
fn the_default_model_is_named_by_the_training_scripts_only() {
    let copy = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("leakage-digest");
    let _ = std::fs::remove_dir_all(&copy);
    std::fs::create_dir_all(copy.join("training/library")).unwrap();
    let original = repository("scenarios/training/library/cross-near.toml");
    let copied = copy.join("training/library/cross-near.toml");
    std::fs::copy(&original, &copied).unwrap();
    let before = default_model::scenarios_digest(&copy.join("training")).unwrap();
    // A regression suite beside it changes nothing.
    std::fs::create_dir_all(copy.join("suites/library")).unwrap();
    std::fs::copy(
        repository("scenarios/suites/library/pass-by.toml"),
        copy.join("suites/library/pass-by.toml"),
    )
    .unwrap();
    assert_eq!(
        default_model::scenarios_digest(&copy.join("training")).unwrap(),
        before
    );
    // Editing a training script does.
    let mut text = std::fs::read_to_string(&copied).unwrap();
    text.push_str("\n# edited\n");
    std::fs::write(&copied, text).unwrap();
    assert_ne!(
        default_model::scenarios_digest(&copy.join("training")).unwrap(),
        before
    );
}
