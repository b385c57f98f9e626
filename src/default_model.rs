//! The bench's default intent model: trained on first use by the bench's own steps, only on
//! the training scripts (`scenarios/training/`, never a regression scenario), cached in
//! `<cache>/intent-model/<recipe>-<digest>`, the digest taken over every training script, so
//! that editing one of them retrains it (and editing a regression scenario does not). The
//! folder lists every case its rows came from (`training-cases.json`).

use std::path::{Path, PathBuf};

use hri_intent::data::write_jsonl;
use hri_intent::features::InputVariant;
use hri_intent::{Architecture, GruEngine};
use indicatif::ProgressBar;

use crate::dataset::{DEFAULT_ORACLE_NOISE, oracle_rows, perception_rows};
use crate::digest::Digest;
use crate::error::{Error, Result};
use crate::suite::{SuiteOptions, load_cases};
use crate::training::{TrainRequest, train_on_rows};

/// The recipe's name; bump it when the recipe changes. v10: the perception rows are made with
/// the bench's default perception since it became faster (faces every third frame, people
/// followed on crops, the front-camera face model); v9 made them with every network on every
/// frame. Trained on burn ([`GruEngine::Burn`]) where it is built; a build without burn trains
/// the same recipe on the GRU's hand-written pass, which gives another model, kept apart under
/// [`RECIPE_BACKPROP`].
pub const RECIPE: &str = "default-gru-multimodal-v10";

/// The recipe's name when its GRUs train on the hand-written pass ([`GruEngine::Backprop`]).
pub const RECIPE_BACKPROP: &str = "default-gru-multimodal-v10-backprop";

/// The recipe name of this build's GRU engine.
#[must_use]
pub fn recipe() -> &'static str {
    match GruEngine::DEFAULT {
        GruEngine::Burn => RECIPE,
        GruEngine::Backprop => RECIPE_BACKPROP,
    }
}

/// Variants per training script in the oracle rows.
const ORACLE_VARIANTS: u32 = 6;
/// Variants per training script in the full-perception rows.
const PERCEPTION_VARIANTS: u32 = 2;
/// Perception cases run at once. A serial lockstep case keeps about one core busy (render,
/// then pose, then the person stage), so two runners fill both; the rows are the same as one
/// runner's, because each case starts every node afresh (not part of the recipe's name).
const PERCEPTION_JOBS: usize = 2;
/// Epochs of each training step.
const EPOCHS: usize = 12;
/// Seed of every step.
const SEED: u64 = 42;

/// The scenario folders the default model is trained on (`scenarios/training`).
#[must_use]
pub fn training_scenarios() -> PathBuf {
    crate::paths::scenarios_dir().join("training")
}

/// One case the default model's rows came from.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrainingCase {
    /// Case name (`name#variant`).
    pub name: String,
    /// Its scenario file.
    pub file: PathBuf,
    /// Its seed.
    pub seed: u64,
    /// Which rows: `oracle` or `perception`.
    pub rows: String,
}

/// The cases of each step of the recipe: (oracle cases, perception cases).
pub fn training_cases() -> Result<(Vec<hri_scenarios::Case>, Vec<hri_scenarios::Case>)> {
    let scenarios = training_scenarios();
    Ok((
        load_cases(&scenarios, Some(ORACLE_VARIANTS), 0)?,
        load_cases(&scenarios, Some(PERCEPTION_VARIANTS), 0)?,
    ))
}

/// The file in a model folder that lists the cases of its rows.
pub const TRAINING_CASES_FILE: &str = "training-cases.json";

/// FNV-1a over every scenario file under `root` (its suite folders included), path and bytes,
/// in path order.
pub fn scenarios_digest(root: &Path) -> Result<u64> {
    let mut files = hri_scenarios::scenario_files(root)?;
    let mut folders: Vec<PathBuf> = std::fs::read_dir(root)
        .map_err(|e| Error::io(root, "cannot list", e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    folders.sort();
    for folder in &folders {
        files.extend(hri_scenarios::scenario_files(folder)?);
    }
    files.sort();
    let mut digest = Digest::new();
    for file in &files {
        let relative = file.strip_prefix(root).unwrap_or(file);
        digest.update_bytes(relative.to_string_lossy().as_bytes());
        digest.update_bytes(&crate::error::read(file)?);
    }
    Ok(digest.value())
}

/// The default model's folder (it may not exist yet).
pub fn folder() -> Result<PathBuf> {
    let digest = scenarios_digest(&training_scenarios())?;
    Ok(crate::paths::cache_dir().join("intent-model").join(format!(
        "{}-{:08x}",
        recipe(),
        digest >> 32
    )))
}

/// `model` when given, else the default model (trained first if needed, with `progress`).
pub fn resolve(model: Option<&Path>, progress: &ProgressBar) -> Result<PathBuf> {
    match model {
        Some(path) => Ok(path.to_path_buf()),
        None => ensure(progress),
    }
}

/// [`resolve`] with the bench's progress bar on stderr while the default model trains.
pub fn resolve_with_progress(model: Option<&Path>) -> Result<PathBuf> {
    if model.is_some() || is_cached()? {
        return resolve(model, &ProgressBar::hidden());
    }
    let bar = crate::progress::bar(
        0,
        "training the default intent model once (4 to 5 min on 2 cores; it prints each step's time)",
    );
    let dir = ensure(&bar);
    bar.finish_and_clear();
    dir
}

/// Whether a trained default model is in the cache.
pub fn is_cached() -> Result<bool> {
    Ok(folder()?.join("intent-model.json").is_file())
}

/// The default intent model folder, trained first if it is not cached, in three seeded steps:
/// 1. oracle rows over the training scripts (first 6 variants of each file), and a pose-only
///    GRU on them: a bootstrap model for the next step's arm;
/// 2. full-perception rows (variants 0 and 1 of each file) with the bench's default
///    perception ([`crate::quantized::PerceptionSettings::default`]), the arm reacting to the
///    bootstrap model: MoveNet's and the emotion net's real features on rendered people, read
///    as the default runs read them;
/// 3. a multimodal GRU (the paper's best input) on both sets together. The oracle rows alone
///    do not transfer: the emotion net reads rendered faces otherwise than the oracle's clean
///    vectors, and MoveNet's keypoints on rendered bodies differ from the truth's.
///
/// `progress` shows each step. Concurrent first uses (parallel tests) each train the same
/// seeded model in a private folder; whichever lands first wins.
pub fn ensure(progress: &ProgressBar) -> Result<PathBuf> {
    let dir = folder()?;
    if dir.join("intent-model.json").is_file() {
        return Ok(dir);
    }
    // Locked while this process lives; a killed first use's folder goes at the next one.
    let partial = hri_intent::partial::Partial::folder(&dir)?;
    let work = partial.path();
    let rows_dir = work.join("rows");
    crate::error::create_dir(&rows_dir)?;
    let (oracle_cases, perception_cases) = training_cases()?;

    // Each step's wall time goes above the bar, so a slow first use says where it went.
    let mut step_started = std::time::Instant::now();
    let mut step_done = |what: &str| {
        let seconds = step_started.elapsed().as_secs_f64();
        progress.suspend(|| eprintln!("default model: {what} in {seconds:.0} s"));
        step_started = std::time::Instant::now();
    };
    progress.set_prefix("1/3 oracle rows");
    progress.set_length(crate::suite::total_frames(&oracle_cases));
    progress.set_position(0);
    let oracle = oracle_rows(&oracle_cases, DEFAULT_ORACLE_NOISE, progress)?;
    step_done("oracle rows");
    let request = |input| TrainRequest {
        architecture: Architecture::Gru,
        input,
        hidden: None,
        epochs: EPOCHS,
        seed: SEED,
        gru_engine: GruEngine::DEFAULT,
        augment: None,
    };
    progress.set_prefix("1/3 bootstrap model");
    let bootstrap = train_on_rows(&oracle, &request(InputVariant::Pose), progress)?;
    let bootstrap_dir = work.join("bootstrap-model");
    bootstrap.model.save(&bootstrap_dir)?;
    step_done("bootstrap model");

    progress.set_prefix("2/3 perception rows");
    progress.set_length(crate::suite::total_frames(&perception_cases));
    progress.set_position(0);
    let perception = perception_rows(
        &perception_cases,
        &SuiteOptions {
            jobs: PERCEPTION_JOBS,
            ..SuiteOptions::new(bootstrap_dir)
        },
        progress,
    )?;
    write_jsonl(&rows_dir.join("oracle.jsonl"), &oracle)?;
    write_jsonl(&rows_dir.join("perception.jsonl"), &perception)?;
    step_done("perception rows");

    progress.set_prefix("3/3 multimodal model");
    // Read back as a folder: the oracle and perception rows of one case share a sequence
    // name, and a folder keeps each file's sequences apart (`@<file stem>`).
    let rows = hri_intent::data::read_rows(&rows_dir)?;
    let model = train_on_rows(&rows, &request(InputVariant::Multimodal), progress)?;
    model.model.save(&work.join("model"))?;
    step_done("multimodal model");
    let listed: Vec<TrainingCase> = [("oracle", &oracle_cases), ("perception", &perception_cases)]
        .into_iter()
        .flat_map(|(rows, cases)| {
            cases.iter().map(move |c| TrainingCase {
                name: c.name.clone(),
                file: c.source.clone(),
                seed: c.seed,
                rows: rows.to_owned(),
            })
        })
        .collect();
    let listing = serde_json::to_string_pretty(&listed)
        .map_err(|e| Error::invalid("training cases", e.to_string()))?;
    crate::error::write(&work.join("model").join(TRAINING_CASES_FILE), listing)?;
    if std::fs::rename(work.join("model"), &dir).is_err()
        && !dir.join("intent-model.json").is_file()
    {
        return Err(Error::bad_file(
            &dir,
            "cannot move the trained default model into place",
        ));
    }
    // Dropping `partial` removes the rows and the bootstrap model.
    drop(partial);
    Ok(dir)
}
