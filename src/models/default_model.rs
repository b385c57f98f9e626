//! The bench's default intent model: the project's own small GRU, pinned in the repository
//! (`models/default-intent/`, about 200 KB) and compiled into every build, so that the demo,
//! the tests and every machine run the same bytes with no training on first use.
//!
//! Its recipe trains only on the training scripts (`scenarios/training/`, never a regression
//! scenario). `recipe.json` beside the weights records the recipe, the digest of the training
//! scripts, of the rows and of the code it was trained from; `hri-bench intent default-model
//! --retrain` runs the recipe again and says where the result differs from the pin. The folder
//! lists every case its rows came from (`training-cases.json`).

use std::path::{Path, PathBuf};

use hri_intent::data::write_jsonl;
use hri_intent::features::InputVariant;
use hri_intent::{Architecture, GruEngine};
use indicatif::ProgressBar;
use serde::{Deserialize, Serialize};
use sha2::{Digest as _, Sha256};

use crate::error::{Error, Result};
use crate::models::dataset::{DEFAULT_ORACLE_NOISE, oracle_rows, perception_rows};
use crate::models::training::{TrainRequest, train_on_rows};
use crate::running::cases::load_cases;
use crate::running::suite::SuiteOptions;
use crate::wire::digest::Digest;

/// The recipe's name; bump it when the recipe changes. v11: every GRU of the recipe (the
/// bootstrap model that drives the arm while the perception rows are made, and the model)
/// trains and runs on the hand-written pass in every build, so one recipe gives one model; v10
/// trained on burn where it was built and on the hand-written pass elsewhere, two models.
pub const RECIPE: &str = "default-gru-multimodal-v11";

/// The pinned model's folder in the repository.
pub const PINNED_DIR: &str = "models/default-intent";

/// The file of a model folder that records its recipe and digests.
pub const RECIPE_FILE: &str = "recipe.json";

/// The file in a model folder that lists the cases of its rows.
pub const TRAINING_CASES_FILE: &str = "training-cases.json";

/// The pinned model's files, compiled in: (file name, bytes).
const PINNED_FILES: [(&str, &[u8]); 4] = [
    (
        "intent-model.json",
        include_bytes!("../../models/default-intent/intent-model.json"),
    ),
    (
        "weights.safetensors",
        include_bytes!("../../models/default-intent/weights.safetensors"),
    ),
    (
        TRAINING_CASES_FILE,
        include_bytes!("../../models/default-intent/training-cases.json"),
    ),
    (
        RECIPE_FILE,
        include_bytes!("../../models/default-intent/recipe.json"),
    ),
];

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

/// The scenario folders the default model is trained on ([`crate::paths::training_scenarios`]).
#[must_use]
pub fn training_scenarios() -> PathBuf {
    crate::paths::training_scenarios()
}

/// What `recipe.json` records of a trained default model.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Recipe {
    /// The recipe's name ([`RECIPE`]).
    pub recipe: String,
    /// FNV-1a (64 bit, hex) over the training scripts' paths and bytes ([`scenarios_digest`]).
    pub training_scripts_fnv1a64: String,
    /// SHA-256 of the oracle rows (`rows/oracle.jsonl` as written).
    pub oracle_rows_sha256: String,
    /// SHA-256 of the full-perception rows (`rows/perception.jsonl` as written).
    pub perception_rows_sha256: String,
    /// SHA-256 of `weights.safetensors`.
    pub weights_sha256: String,
    /// SHA-256 over the Rust sources of the workspace that made the rows and the model
    /// ([`code_digest`]): informative, since every code change moves it.
    pub code_sha256: String,
    /// The command that reproduces the model.
    pub command: String,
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

/// The pinned model's recipe, as compiled in.
pub fn pinned_recipe() -> Result<Recipe> {
    let bytes = PINNED_FILES
        .iter()
        .find(|(name, _)| *name == RECIPE_FILE)
        .map_or(&[][..], |(_, bytes)| *bytes);
    serde_json::from_slice(bytes).map_err(|e| {
        Error::invalid(
            "models/default-intent/recipe.json",
            format!("not a recipe record ({e})"),
        )
    })
}

/// The pinned model's folder in the cache, `<cache>/intent-model/<recipe>-<weights digest>`
/// (it may not be written yet: [`ensure`]).
pub fn folder() -> Result<PathBuf> {
    let recipe = pinned_recipe()?;
    let short = recipe
        .weights_sha256
        .get(..16)
        .unwrap_or(&recipe.weights_sha256);
    Ok(crate::paths::cache_dir()
        .join("intent-model")
        .join(format!("{}-{short}", recipe.recipe)))
}

/// The pinned default model as a model folder: its compiled-in bytes written into the cache
/// once ([`folder`]; named by the weights' digest, so a folder there is always these bytes).
pub fn ensure() -> Result<PathBuf> {
    let dir = folder()?;
    if PINNED_FILES
        .iter()
        .all(|(name, _)| dir.join(name).is_file())
    {
        return Ok(dir);
    }
    // Locked while this process lives; concurrent first uses write the same bytes.
    let partial = hri_intent::partial::Partial::folder(&dir)?;
    for (name, bytes) in PINNED_FILES {
        crate::error::write(&partial.path().join(name), bytes)?;
    }
    if std::fs::rename(partial.path(), &dir).is_err() && !dir.join("intent-model.json").is_file() {
        return Err(Error::bad_file(
            &dir,
            "cannot move the pinned default model into place",
        ));
    }
    drop(partial);
    Ok(dir)
}

/// `model` when given, else the pinned default model ([`ensure`]).
pub fn resolve(model: Option<&Path>) -> Result<PathBuf> {
    match model {
        // The user's own path: say so, not that the setup left something out.
        Some(path) if !path.exists() => Err(Error::invalid(
            format!("--model {}", path.display()),
            "no such file or folder; expected an intent model folder (from `hri-bench intent train`) or an ONNX file (`*.onnx`, input [batch, 15, 58])",
        )),
        Some(path) => Ok(path.to_path_buf()),
        None => ensure(),
    }
}

/// Checks that the pin was trained on today's training scripts: an edited training script
/// means the committed model no longer follows its recipe, and must be retrained.
pub fn check_pin() -> Result<Recipe> {
    let recipe = pinned_recipe()?;
    let scripts = format!("{:016x}", scenarios_digest(&training_scenarios())?);
    if recipe.recipe != RECIPE || recipe.training_scripts_fnv1a64 != scripts {
        return Err(Error::invalid(
            PINNED_DIR,
            format!(
                "the pinned default model was trained by recipe {} on training scripts {}, this checkout has recipe {RECIPE} and training scripts {scripts}: retrain it with `hri-bench intent default-model --retrain --update` and commit {PINNED_DIR}",
                recipe.recipe, recipe.training_scripts_fnv1a64
            ),
        ));
    }
    Ok(recipe)
}

/// SHA-256 of a file, hex.
fn file_sha256(path: &Path) -> Result<String> {
    Ok(hex(&Sha256::digest(crate::error::read(path)?)))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// SHA-256 over the workspace's Rust sources (each crate's `src/`, path and bytes, in path
/// order), read from the repository.
pub fn code_digest() -> Result<String> {
    let mut files = Vec::new();
    for root in [
        "src",
        "intent/src",
        "perception/src",
        "robot/src",
        "scenarios/src",
        "sim/src",
    ] {
        collect_sources(&crate::paths::repository_file(root), &mut files)?;
    }
    files.sort();
    let mut hasher = Sha256::new();
    for (relative, path) in &files {
        hasher.update(relative.as_bytes());
        hasher.update(crate::error::read(path)?);
    }
    Ok(hex(&hasher.finalize()))
}

fn collect_sources(dir: &Path, out: &mut Vec<(String, PathBuf)>) -> Result<()> {
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, "cannot list", e))?;
    for entry in entries {
        let path = entry.map_err(|e| Error::io(dir, "cannot list", e))?.path();
        if path.is_dir() {
            collect_sources(&path, out)?;
        } else if path.extension().is_some_and(|e| e == "rs" || e == "wgsl") {
            let relative = path
                .components()
                .skip_while(|c| c.as_os_str() == ".")
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect::<Vec<_>>()
                .join("/");
            out.push((relative, path));
        }
    }
    Ok(())
}

/// Runs the recipe into `out` (a model folder with its `recipe.json`), in three seeded steps:
/// 1. oracle rows over the training scripts (first 6 variants of each file), and a pose-only
///    GRU on them: a bootstrap model for the next step's arm;
/// 2. full-perception rows (variants 0 and 1 of each file) with the bench's default
///    perception ([`crate::running::quantized::PerceptionSettings::default`]), the arm reacting to the
///    bootstrap model: MoveNet's and the emotion net's real features on rendered people, read
///    as the default runs read them;
/// 3. a multimodal GRU (the paper's best input) on both sets together. The oracle rows alone
///    do not transfer: the emotion net reads rendered faces otherwise than the oracle's clean
///    vectors, and MoveNet's keypoints on rendered bodies differ from the truth's.
///
/// `progress` shows each step; about 5 min on 2 cores.
pub fn train_recipe(out: &Path, progress: &ProgressBar) -> Result<Recipe> {
    let partial = hri_intent::partial::Partial::folder(out)?;
    let work = partial.path();
    let rows_dir = work.join("rows");
    crate::error::create_dir(&rows_dir)?;
    let (oracle_cases, perception_cases) = training_cases()?;

    // Each step's wall time goes above the bar, so a slow run says where it went.
    let mut step_started = std::time::Instant::now();
    let mut step_done = |what: &str| {
        let seconds = step_started.elapsed().as_secs_f64();
        progress.suspend(|| eprintln!("default model: {what} in {seconds:.0} s"));
        step_started = std::time::Instant::now();
    };
    progress.set_prefix("1/3 oracle rows");
    progress.set_length(crate::running::cases::total_frames(&oracle_cases));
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
    progress.set_length(crate::running::cases::total_frames(&perception_cases));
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
    let model_dir = work.join("model");
    model.model.save(&model_dir)?;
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
    crate::error::write(&model_dir.join(TRAINING_CASES_FILE), listing)?;
    let recipe = Recipe {
        recipe: RECIPE.to_owned(),
        training_scripts_fnv1a64: format!("{:016x}", scenarios_digest(&training_scenarios())?),
        oracle_rows_sha256: file_sha256(&rows_dir.join("oracle.jsonl"))?,
        perception_rows_sha256: file_sha256(&rows_dir.join("perception.jsonl"))?,
        weights_sha256: file_sha256(&hri_intent_weights(&model_dir))?,
        code_sha256: code_digest()?,
        command: "hri-bench intent default-model --retrain".to_owned(),
    };
    let text = serde_json::to_string_pretty(&recipe)
        .map_err(|e| Error::invalid("recipe", e.to_string()))?;
    crate::error::write(&model_dir.join(RECIPE_FILE), text + "\n")?;
    if out.exists() {
        std::fs::remove_dir_all(out).map_err(|e| Error::io(out, "cannot replace", e))?;
    }
    std::fs::rename(&model_dir, out).map_err(|e| Error::io(out, "cannot move into place", e))?;
    // Dropping `partial` removes the rows and the bootstrap model.
    drop(partial);
    Ok(recipe)
}

fn hri_intent_weights(model_dir: &Path) -> PathBuf {
    model_dir.join("weights.safetensors")
}

/// Where a retrained model folder differs from the pin, one line per difference (empty when
/// it is the pin byte for byte): the recipe's digests first, so a difference in the rows is
/// told apart from one in training, then each file. The code's digest is left out: every
/// change of the sources moves it, whether or not it changes the model.
pub fn differences_from_pin(retrained: &Path) -> Result<Vec<String>> {
    let pinned_dir = ensure()?;
    let pinned = pinned_recipe()?;
    let read_recipe = |dir: &Path| -> Result<Recipe> {
        let path = dir.join(RECIPE_FILE);
        serde_json::from_slice(&crate::error::read(&path)?)
            .map_err(|e| Error::invalid(path.display().to_string(), e.to_string()))
    };
    let retrained_recipe = read_recipe(retrained)?;
    let mut out = Vec::new();
    let fields = [
        ("recipe", &pinned.recipe, &retrained_recipe.recipe),
        (
            "training scripts",
            &pinned.training_scripts_fnv1a64,
            &retrained_recipe.training_scripts_fnv1a64,
        ),
        (
            "oracle rows",
            &pinned.oracle_rows_sha256,
            &retrained_recipe.oracle_rows_sha256,
        ),
        (
            "perception rows",
            &pinned.perception_rows_sha256,
            &retrained_recipe.perception_rows_sha256,
        ),
    ];
    for (what, pin, now) in fields {
        if pin != now {
            out.push(format!("{what}: {now}, the pin has {pin}"));
        }
    }
    for (name, _) in PINNED_FILES {
        if name == RECIPE_FILE {
            continue;
        }
        let (a, b) = (pinned_dir.join(name), retrained.join(name));
        if crate::error::read(&a)? == crate::error::read(&b)? {
            continue;
        }
        if name == "weights.safetensors" {
            out.extend(
                hri_intent::weight_differences(&a, &b)?
                    .into_iter()
                    .map(|line| format!("{name}: {line}")),
            );
        } else {
            out.push(format!("{name}: differs from the pin's"));
        }
    }
    Ok(out)
}
