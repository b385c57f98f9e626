//! The paper's evaluation protocol (§IV-A) and its tables (Tables II and III).
//!
//! - **Cross-validation**: 5-fold stratified cross-validation over the single-person
//!   environments. The unit is the script ([`script_of`]: every variant `name#k` of a scenario
//!   file, and its rows from several sources, `name#k@source`): all frames of a script's
//!   sequences fall in one fold, the analogue of the paper's subject/session split, since the
//!   variants of one script are near copies of each other. Scripts are stratified by whether
//!   they hold an intent onset.
//! - **Held-out multi-person environment**: never trained on. The single-person scripts are
//!   split into two disjoint stratified halves (the paper splits by subject and session); a
//!   model is trained on each half and both are evaluated on the held-out environment.
//! - **Rows**: each architecture × {pose-only, emotion-only, multimodal, multimodal +
//!   MINT-RVAE}, six metrics (frame and sequence macro-F1, balanced accuracy, AUROC), mean ±
//!   s.d. over the folds (or the two halves).
//!
//! Normalisation statistics come from each training split only; the MINT-RVAE row trains a
//! MINT-RVAE on the training split and rebalances it before the backbone trains.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::data::{FrameRow, Track, group_tracks};
use crate::error::{IntentError, Result};
use crate::features::InputVariant;
use crate::metrics::{LevelMetrics, SequenceRule};
pub use crate::metrics::{MeanSd, RunMetrics, evaluate_model, t_975};
use crate::model::{Architecture, ModelConfig};
use crate::normalize::Normalizer;
use crate::rvae::{
    AugmentReport, RvaeConfig, RvaeTrainOptions, TrainedRvae, train_rvae, train_rvae_on_threads,
};
use crate::train::{TrainOptions, TrainedModel, train};
use crate::windows::{Window, windows};

/// One row of the paper's tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    /// The 51 pose values.
    PoseOnly,
    /// The 7 emotion probabilities.
    EmotionOnly,
    /// All 58, no augmentation.
    Multimodal,
    /// All 58, training split rebalanced with MINT-RVAE.
    MultimodalRvae,
}

impl Variant {
    /// All four, in the tables' order.
    pub const ALL: [Variant; 4] = [
        Variant::PoseOnly,
        Variant::EmotionOnly,
        Variant::Multimodal,
        Variant::MultimodalRvae,
    ];

    /// The features the backbone reads.
    #[must_use]
    pub fn input(self) -> InputVariant {
        match self {
            Variant::PoseOnly => InputVariant::Pose,
            Variant::EmotionOnly => InputVariant::Emotion,
            Variant::Multimodal | Variant::MultimodalRvae => InputVariant::Multimodal,
        }
    }

    /// The label in the tables.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            Variant::PoseOnly => "Pose-only",
            Variant::EmotionOnly => "Emotion-only",
            Variant::Multimodal => "Multimodal (no aug)",
            Variant::MultimodalRvae => "Multimodal (+VAE)",
        }
    }
}

/// What to run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProtocolOptions {
    /// Cross-validation folds (paper: 5).
    pub folds: usize,
    /// Environments held out of training and tested on (paper: Env3, the two-person one).
    pub held_out: Vec<String>,
    /// Backbones.
    pub architectures: Vec<Architecture>,
    /// The tables' rows: which inputs, with or without MINT-RVAE.
    pub variants: Vec<Variant>,
    /// Backbone training.
    pub train: TrainOptions,
    /// MINT-RVAE sizes.
    pub rvae: RvaeConfig,
    /// MINT-RVAE training.
    pub rvae_train: RvaeTrainOptions,
    /// Minority / majority window ratio after augmentation (1.0: balanced).
    pub augment_ratio: f64,
    /// Decision threshold τ for F1 and balanced accuracy.
    pub tau: f64,
    /// Sequence rule (T = 15, ≥ 7 positive frames, k_run = 7).
    pub rule: SequenceRule,
    /// Seed of the fold assignment.
    pub seed: u64,
    /// Training seeds per fold (or half): each run is repeated with the backbone seeded
    /// `train.seed`, `train.seed + 1`, …, and the tables summarise every run (default 1).
    #[serde(default = "one_seed")]
    pub seeds: usize,
}

fn one_seed() -> usize {
    1
}

impl Default for ProtocolOptions {
    fn default() -> Self {
        Self {
            folds: 5,
            held_out: vec!["two-person".to_owned()],
            architectures: vec![
                Architecture::Gru,
                Architecture::Lstm,
                Architecture::Transformer,
            ],
            variants: Variant::ALL.to_vec(),
            train: TrainOptions::default(),
            rvae: RvaeConfig::default(),
            rvae_train: RvaeTrainOptions::default(),
            augment_ratio: 1.0,
            tau: 0.5,
            rule: SequenceRule::default(),
            seed: 42,
            seeds: 1,
        }
    }
}

/// One table cell group: an architecture × variant over its runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TableRow {
    /// Backbone.
    pub architecture: Architecture,
    /// Row.
    pub variant: Variant,
    /// Each fold's (or half's) metrics.
    pub runs: Vec<RunMetrics>,
    /// The six summaries, in the tables' column order: frame F1, frame BA, frame AUROC,
    /// sequence F1, sequence BA, sequence AUROC.
    pub summary: [MeanSd; 6],
    /// What augmentation did in each run (MINT-RVAE rows only).
    pub augmentation: Vec<AugmentReport>,
}

/// Both tables and what they were computed on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProtocolResults {
    /// The options.
    pub options: ProtocolOptions,
    /// Sequences in the cross-validation set, and how many hold an onset.
    pub cv_sequences: usize,
    /// Sequences of the cross-validation set with an onset.
    pub cv_positive_sequences: usize,
    /// Sequences in the held-out environments.
    pub held_out_sequences: usize,
    /// Table II: cross-validation.
    pub cross_validation: Vec<TableRow>,
    /// Table III: trained on each half of the single-person data, tested on the held-out
    /// environments.
    pub held_out_results: Vec<TableRow>,
}

/// The script a sequence comes from: its name up to the variant (`#k`) or source (`@file`)
/// suffix. A sequence without either is a script of its own.
#[must_use]
pub fn script_of(sequence: &str) -> &str {
    sequence.split(['#', '@']).next().unwrap_or(sequence)
}

/// Script-level stratified fold of every sequence id: scripts ([`script_of`]) with and
/// without an onset are shuffled with `seed` and dealt round-robin, and every sequence of a
/// script gets its script's fold.
#[must_use]
pub fn stratified_folds(tracks: &[Track], folds: usize, seed: u64) -> BTreeMap<String, usize> {
    let mut positive: BTreeMap<&str, bool> = BTreeMap::new();
    for track in tracks {
        let has_onset = track.onset().is_some();
        let entry = positive.entry(script_of(&track.sequence)).or_insert(false);
        *entry |= has_onset;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut fold_of_script = BTreeMap::new();
    let mut next = 0usize;
    for class in [true, false] {
        let mut ids: Vec<&str> = positive
            .iter()
            .filter(|(_, p)| **p == class)
            .map(|(id, _)| *id)
            .collect();
        ids.shuffle(&mut rng);
        for id in ids {
            fold_of_script.insert(id, next % folds.max(1));
            next += 1;
        }
    }
    tracks
        .iter()
        .filter_map(|t| {
            fold_of_script
                .get(script_of(&t.sequence))
                .map(|&f| (t.sequence.clone(), f))
        })
        .collect()
}

/// Trains one backbone (with MINT-RVAE augmentation for that variant) on `training` rows.
/// `rvae` holds the MINT-RVAE of this training split once trained (it does not depend on the
/// backbone, so every architecture of a split shares it).
pub fn train_variant(
    architecture: Architecture,
    variant: Variant,
    training: &[FrameRow],
    options: &ProtocolOptions,
    rvae: &mut Option<TrainedRvae>,
) -> Result<(TrainedModel, Option<AugmentReport>)> {
    let (normalizer, mut train_windows) = split_windows(training, options.rule.window)?;
    let mut report = None;
    if variant == Variant::MultimodalRvae {
        if rvae.is_none() {
            *rvae = Some(train_rvae(
                &options.rvae,
                normalizer.clone(),
                &train_windows,
                &options.rvae_train,
                |_, _| {},
            )?);
        }
        let Some(rvae) = rvae.as_ref() else {
            return Err(IntentError::InvalidArgument {
                what: "protocol",
                reason: "MINT-RVAE missing after training".to_owned(),
            });
        };
        let (augmented, r) = rvae.augment(
            &train_windows,
            &normalizer,
            options.augment_ratio,
            options.seed,
        )?;
        train_windows = augmented;
        report = Some(r);
    }
    let config = ModelConfig::paper(architecture, variant.input());
    let model = train(
        &config,
        normalizer,
        &train_windows,
        &options.train,
        |_, _| {},
    )?;
    Ok((model, report))
}

fn summarise(
    architecture: Architecture,
    variant: Variant,
    runs: Vec<RunMetrics>,
    augmentation: Vec<AugmentReport>,
) -> TableRow {
    let column = |f: fn(&RunMetrics) -> f64| MeanSd::of(&runs.iter().map(f).collect::<Vec<_>>());
    let summary = [
        column(|r| r.frame.macro_f1),
        column(|r| r.frame.balanced_accuracy),
        column(|r| r.frame.auroc),
        column(|r| r.sequence.macro_f1),
        column(|r| r.sequence.balanced_accuracy),
        column(|r| r.sequence.auroc),
    ];
    TableRow {
        architecture,
        variant,
        runs,
        summary,
        augmentation,
    }
}

/// The options of each training seed: the backbone seeded `train.seed + s` for
/// `s < seeds` (the MINT-RVAE of a split is trained once and shared).
fn seeded_options(options: &ProtocolOptions) -> Vec<ProtocolOptions> {
    (0..options.seeds.max(1))
        .map(|s| {
            let mut seeded = options.clone();
            seeded.train.seed = options.train.seed.wrapping_add(s as u64);
            seeded
        })
        .collect()
}

/// How a protocol run is carried out. Nothing here changes its results: a run with any number
/// of jobs, resumed or not, gives the same tables bit for bit.
#[derive(Debug, Clone, Default)]
pub struct Execution {
    /// MINT-RVAEs trained at once, each on a thread of its own (0 and 1: one after the other).
    /// Each one's training is single-threaded and seeded, so its weights do not depend on
    /// what runs beside it; the backbones still train one at a time (burn's generator is
    /// global).
    pub jobs: usize,
    /// A folder that keeps every finished MINT-RVAE and backbone run ([`checkpoint_progress`]
    /// counts them): rerunning the same rows with the same options resumes there, and other
    /// rows or options are refused rather than mixed in.
    pub checkpoint: Option<PathBuf>,
}

/// One training split: a fold's complement (tested on the fold) or a half (tested on the
/// held-out environments).
struct Split {
    /// "fold 1", "half 2": the progress messages' name.
    name: String,
    /// "fold-1", "half-2": the checkpoint's name.
    key: String,
    training: Vec<FrameRow>,
    /// The fold's tracks; `None` for a half, which is tested on the held-out environments.
    test: Option<Vec<Track>>,
}

/// Runs both protocols on `rows`. `progress(done, total, what)` is called before each
/// training run and after each MINT-RVAE epoch; `done` counts finished MINT-RVAEs and
/// backbone runs, those read from the checkpoint included.
pub fn run_protocol(
    rows: &[FrameRow],
    options: &ProtocolOptions,
    execution: &Execution,
    mut progress: impl FnMut(usize, usize, &str),
) -> Result<ProtocolResults> {
    if options.folds < 2 {
        return Err(IntentError::InvalidArgument {
            what: "protocol",
            reason: format!("folds {} must be at least 2", options.folds),
        });
    }
    let (held_out_rows, single): (Vec<FrameRow>, Vec<FrameRow>) = rows
        .iter()
        .cloned()
        .partition(|r| options.held_out.contains(&r.environment));
    let single_tracks = group_tracks(&single);
    let folds = stratified_folds(&single_tracks, options.folds, options.seed);
    let scripts: std::collections::BTreeSet<&str> = folds.keys().map(|s| script_of(s)).collect();
    if scripts.len() < options.folds {
        return Err(IntentError::InvalidArgument {
            what: "protocol data",
            reason: format!(
                "{} single-person scripts cannot fill {} folds (every variant of a script stays in one fold)",
                scripts.len(),
                options.folds
            ),
        });
    }
    check_every_fold_has_an_onset(&single_tracks, &folds, options.folds)?;
    let cv_positive_sequences = {
        let mut with_onset: BTreeMap<&str, bool> = BTreeMap::new();
        for t in &single_tracks {
            *with_onset.entry(t.sequence.as_str()).or_insert(false) |= t.onset().is_some();
        }
        with_onset.values().filter(|p| **p).count()
    };
    let held_out_tracks = group_tracks(&held_out_rows);
    let held_out_sequences = held_out_tracks
        .iter()
        .map(|t| t.sequence.as_str())
        .collect::<std::collections::BTreeSet<_>>()
        .len();
    if !held_out_tracks.is_empty() {
        let labels: std::collections::BTreeSet<u8> = held_out_tracks
            .iter()
            .flat_map(|t| t.rows.iter().map(|r| r.label))
            .collect();
        if labels.len() < 2 {
            return Err(IntentError::InvalidArgument {
                what: "protocol data",
                reason: format!(
                    "the held-out environments ({}) hold frames of one class only: scoring them needs frames with and without intent",
                    options.held_out.join(", ")
                ),
            });
        }
    }
    let checkpoint = execution
        .checkpoint
        .as_deref()
        .map(|dir| Checkpoint::open(dir, rows, options))
        .transpose()?;
    // The training splits: the folds' complements, then the two halves.
    let mut splits: Vec<Split> = (0..options.folds)
        .map(|fold| {
            let (training, test): (Vec<FrameRow>, Vec<FrameRow>) = single
                .iter()
                .cloned()
                .partition(|r| folds.get(&r.sequence) != Some(&fold));
            Split {
                name: format!("fold {}", fold + 1),
                key: format!("fold-{}", fold + 1),
                training,
                test: Some(group_tracks(&test)),
            }
        })
        .collect();
    if !held_out_tracks.is_empty() {
        let halves = stratified_folds(&single_tracks, 2, options.seed.wrapping_add(1));
        splits.extend((0..2).map(|half| {
            Split {
                name: format!("half {}", half + 1),
                key: format!("half-{}", half + 1),
                training: single
                    .iter()
                    .filter(|r| halves.get(&r.sequence) == Some(&half))
                    .cloned()
                    .collect(),
                test: None,
            }
        }));
    }
    let wants_rvae = options.variants.contains(&Variant::MultimodalRvae);
    let cells = options.architectures.len() * options.variants.len();
    let total = cells * splits.len() + if wants_rvae { splits.len() } else { 0 };
    let mut done = 0usize;
    // One MINT-RVAE per training split, shared by every architecture of the split: all of
    // them first, `execution.jobs` at a time.
    let mut rvaes: Vec<Option<TrainedRvae>> = splits.iter().map(|_| None).collect();
    if wants_rvae {
        done += train_split_rvaes(
            &splits,
            options,
            execution.jobs,
            checkpoint.as_ref(),
            &mut rvaes,
            |finished, what| progress(finished, total, what),
        )?;
    }
    let mut cross_validation = Vec::with_capacity(cells);
    let mut held_out_results = Vec::with_capacity(cells);
    for &architecture in &options.architectures {
        for &variant in &options.variants {
            let (mut fold_runs, mut fold_augmentation) = (Vec::new(), Vec::new());
            let (mut half_runs, mut half_augmentation) = (Vec::new(), Vec::new());
            for (split, rvae) in splits.iter().zip(rvaes.iter_mut()) {
                progress(
                    done,
                    total,
                    &format!("{architecture:?} {} {}", variant.label(), split.name),
                );
                let test = split.test.as_ref().unwrap_or(&held_out_tracks);
                let (runs, augmentation) = if split.test.is_some() {
                    (&mut fold_runs, &mut fold_augmentation)
                } else {
                    (&mut half_runs, &mut half_augmentation)
                };
                for (seed_index, seeded) in seeded_options(options).iter().enumerate() {
                    let key = format!(
                        "{}-{}-{}-seed-{seed_index}",
                        architecture_key(architecture),
                        variant_key(variant),
                        split.key
                    );
                    let record = match checkpoint.as_ref().map(|c| c.run(&key)).transpose()? {
                        Some(Some(record)) => record,
                        _ => {
                            let (model, report) = train_variant(
                                architecture,
                                variant,
                                &split.training,
                                seeded,
                                rvae,
                            )?;
                            let metrics = evaluate_model(&model, test, options.tau, &options.rule)?;
                            let record = RunRecord::new(&metrics, report);
                            if let Some(c) = checkpoint.as_ref() {
                                c.save_run(&key, &record)?;
                            }
                            record
                        }
                    };
                    let (metrics, report) = record.into_parts();
                    augmentation.extend(report);
                    runs.push(metrics);
                }
                done += 1;
            }
            cross_validation.push(summarise(
                architecture,
                variant,
                fold_runs,
                fold_augmentation,
            ));
            if !held_out_tracks.is_empty() {
                held_out_results.push(summarise(
                    architecture,
                    variant,
                    half_runs,
                    half_augmentation,
                ));
            }
        }
    }
    progress(done, total, "done");
    Ok(ProtocolResults {
        options: options.clone(),
        cv_sequences: folds.len(),
        cv_positive_sequences,
        held_out_sequences,
        cross_validation,
        held_out_results,
    })
}

/// Refuses folds that cannot be scored before anything trains: each fold's test set needs
/// frames with intent (AUROC needs both classes; the frames before an onset are the other),
/// and since folds are made of whole scripts, that takes a script with an onset per fold.
fn check_every_fold_has_an_onset(
    tracks: &[Track],
    folds: &BTreeMap<String, usize>,
    fold_count: usize,
) -> Result<()> {
    let mut script_has_onset: BTreeMap<&str, bool> = BTreeMap::new();
    for track in tracks {
        *script_has_onset
            .entry(script_of(&track.sequence))
            .or_insert(false) |= track.onset().is_some();
    }
    let mut fold_has_onset = vec![false; fold_count];
    for (sequence, &fold) in folds {
        if let (Some(true), Some(seen)) = (
            script_has_onset.get(script_of(sequence)),
            fold_has_onset.get_mut(fold),
        ) {
            *seen = true;
        }
    }
    if fold_has_onset.iter().all(|seen| *seen) {
        return Ok(());
    }
    let with_onset = script_has_onset.values().filter(|o| **o).count();
    // Two folds are the fewest, so fewer than two onset scripts need more rows, not fewer folds.
    let remedy = if with_onset >= 2 {
        format!("use --folds {with_onset} or fewer, or rows of more scripts")
    } else {
        "the protocol needs rows of at least 2 scripts with an onset".to_owned()
    };
    Err(IntentError::InvalidArgument {
        what: "protocol data",
        reason: format!(
            "{with_onset} of the {} single-person scripts hold an intent onset, but each of {fold_count} folds needs one to be scored (every variant of a script stays in one fold): {remedy}",
            script_has_onset.len(),
        ),
    })
}

/// The normalisation statistics and windows a split's models train on.
fn split_windows(training: &[FrameRow], window: usize) -> Result<(Normalizer, Vec<Window>)> {
    let normalizer = Normalizer::fit(training)?;
    let train_windows = windows(&group_tracks(training), window, &normalizer);
    if train_windows.is_empty() {
        return Err(IntentError::InvalidArgument {
            what: "training split",
            reason: format!("no track has {window} frames"),
        });
    }
    Ok((normalizer, train_windows))
}

/// Fills `rvaes` with every split's MINT-RVAE: from the checkpoint where it has one, the
/// rest trained `jobs` at a time. Returns how many there are; `progress(finished, what)`
/// reports epochs.
fn train_split_rvaes(
    splits: &[Split],
    options: &ProtocolOptions,
    jobs: usize,
    checkpoint: Option<&Checkpoint>,
    rvaes: &mut [Option<TrainedRvae>],
    mut progress: impl FnMut(usize, &str),
) -> Result<usize> {
    // Every load before any training starts: loading builds a network, and building draws
    // from burn's global generator, which a training's seeded initialisation must have alone.
    let mut queue = Vec::new();
    for (index, split) in splits.iter().enumerate() {
        match checkpoint.map(|c| c.rvae(&split.key)).transpose()? {
            Some(Some(rvae)) => rvaes[index] = Some(rvae),
            _ => queue.push(index),
        }
    }
    let mut finished = splits.len() - queue.len();
    if queue.is_empty() {
        return Ok(finished);
    }
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let (sender, receiver) = std::sync::mpsc::channel::<(usize, Option<usize>)>();
    let (results, spawn_error) = std::thread::scope(|scope| {
        let mut spawn_error = None;
        let mut workers = Vec::new();
        let worker_count = jobs.clamp(1, queue.len());
        // A core left over per MINT-RVAE goes to its helper thread (same weights either way).
        let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
        let threads = (cores / worker_count).clamp(1, 2);
        for worker in 0..worker_count {
            let sender = sender.clone();
            let (queue, next, failed) = (&queue, &next, &failed);
            let spawned = std::thread::Builder::new()
                .name(format!("mint-rvae-{worker}"))
                .spawn_scoped(scope, move || {
                    let mut out = Vec::new();
                    while !failed.load(Ordering::Relaxed) {
                        let Some(&index) = queue.get(next.fetch_add(1, Ordering::Relaxed)) else {
                            break;
                        };
                        let trained =
                            train_split_rvae(&splits[index], options, threads, checkpoint, |e| {
                                let _ = sender.send((index, Some(e)));
                            });
                        failed.fetch_or(trained.is_err(), Ordering::Relaxed);
                        let _ = sender.send((index, None));
                        out.push((index, trained));
                    }
                    out
                });
            match spawned {
                Ok(handle) => workers.push(handle),
                Err(e) => spawn_error = Some(e),
            }
        }
        drop(sender);
        // Progress on this thread: the caller's callback need not be `Send`.
        let mut epochs: BTreeMap<usize, usize> = BTreeMap::new();
        for (index, epoch) in receiver {
            match epoch {
                Some(epoch) => {
                    epochs.insert(index, epoch + 1);
                }
                None => {
                    epochs.remove(&index);
                    finished += 1;
                }
            }
            let active: Vec<String> = epochs
                .iter()
                .map(|(&i, &e)| {
                    format!("{} epoch {e}/{}", splits[i].name, options.rvae_train.epochs)
                })
                .collect();
            progress(finished, &format!("MINT-RVAE {}", active.join(", ")));
        }
        let results: Vec<(usize, Result<TrainedRvae>)> = workers
            .into_iter()
            .flat_map(|worker| worker.join().unwrap_or_default())
            .collect();
        (results, spawn_error)
    });
    if results.len() < queue.len() && !failed.load(Ordering::Relaxed) {
        return Err(IntentError::InvalidArgument {
            what: "protocol",
            reason: match spawn_error {
                Some(e) => format!("no thread for MINT-RVAE training: {e}"),
                None => "a MINT-RVAE training thread stopped without a result".to_owned(),
            },
        });
    }
    for (index, trained) in results {
        rvaes[index] = Some(trained?);
    }
    Ok(finished)
}

/// Trains one split's MINT-RVAE and keeps it in the checkpoint.
fn train_split_rvae(
    split: &Split,
    options: &ProtocolOptions,
    threads: usize,
    checkpoint: Option<&Checkpoint>,
    mut on_epoch: impl FnMut(usize),
) -> Result<TrainedRvae> {
    let (normalizer, train_windows) = split_windows(&split.training, options.rule.window)?;
    let rvae = train_rvae_on_threads(
        &options.rvae,
        normalizer,
        &train_windows,
        &options.rvae_train,
        threads,
        |epoch, _| on_epoch(epoch),
    )?;
    if let Some(c) = checkpoint {
        c.save_rvae(&split.key, &rvae)?;
    }
    Ok(rvae)
}

fn architecture_key(architecture: Architecture) -> &'static str {
    match architecture {
        Architecture::Gru => "gru",
        Architecture::Lstm => "lstm",
        Architecture::Transformer => "transformer",
    }
}

fn variant_key(variant: Variant) -> &'static str {
    match variant {
        Variant::PoseOnly => "pose-only",
        Variant::EmotionOnly => "emotion-only",
        Variant::Multimodal => "multimodal",
        Variant::MultimodalRvae => "multimodal-rvae",
    }
}

/// Header of a protocol checkpoint's `protocol.json`.
const CHECKPOINT_FORMAT: &str = "hri-bench-protocol-checkpoint";
/// Version written by this crate.
const CHECKPOINT_VERSION: u32 = 1;

/// What a checkpoint was written for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct CheckpointHeader {
    format: String,
    version: u32,
    options: ProtocolOptions,
    /// Rows read.
    rows: usize,
    /// FNV-1a (64 bits) of every row's fields in order, hex.
    rows_fingerprint: String,
}

/// A backbone run as kept in the checkpoint; an undefined metric (NaN: one class only) is
/// `null`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RunRecord {
    /// AUROC, macro-F1, balanced accuracy per frame.
    frame: [Option<f64>; 3],
    /// The same per window.
    sequence: [Option<f64>; 3],
    frames: usize,
    windows: usize,
    augmentation: Option<AugmentReport>,
}

impl RunRecord {
    fn new(metrics: &RunMetrics, augmentation: Option<AugmentReport>) -> Self {
        let level = |m: &LevelMetrics| {
            [m.auroc, m.macro_f1, m.balanced_accuracy].map(|v| (!v.is_nan()).then_some(v))
        };
        Self {
            frame: level(&metrics.frame),
            sequence: level(&metrics.sequence),
            frames: metrics.frames,
            windows: metrics.windows,
            augmentation,
        }
    }

    fn into_parts(self) -> (RunMetrics, Option<AugmentReport>) {
        let level = |values: [Option<f64>; 3]| {
            let [auroc, macro_f1, balanced_accuracy] = values.map(|v| v.unwrap_or(f64::NAN));
            LevelMetrics {
                auroc,
                macro_f1,
                balanced_accuracy,
            }
        };
        (
            RunMetrics {
                frame: level(self.frame),
                sequence: level(self.sequence),
                frames: self.frames,
                windows: self.windows,
            },
            self.augmentation,
        )
    }
}

/// A protocol run's checkpoint folder: `protocol.json` (the options and a fingerprint of the
/// rows), `rvae/<split>/` (each split's MINT-RVAE folder) and `runs/<run>.json` (each
/// backbone run's metrics). Everything is written to a temporary name and renamed, so an
/// interrupted write leaves nothing half-written behind.
struct Checkpoint {
    dir: PathBuf,
}

impl Checkpoint {
    /// Opens `dir` for these rows and options, creating it if missing; refuses one written
    /// for other rows or options.
    fn open(dir: &Path, rows: &[FrameRow], options: &ProtocolOptions) -> Result<Self> {
        let header = CheckpointHeader {
            format: CHECKPOINT_FORMAT.to_owned(),
            version: CHECKPOINT_VERSION,
            options: options.clone(),
            rows: rows.len(),
            rows_fingerprint: format!("{:016x}", rows_fingerprint(rows)),
        };
        let path = dir.join("protocol.json");
        if path.is_file() {
            let text = std::fs::read_to_string(&path).map_err(|source| IntentError::Io {
                path: path.clone(),
                source,
            })?;
            let found: CheckpointHeader =
                serde_json::from_str(&text).map_err(|e| IntentError::Data {
                    path: path.clone(),
                    line: e.line(),
                    message: format!("not a protocol checkpoint header: {e}"),
                })?;
            let differs = if found.format != header.format || found.version != header.version {
                Some(format!(
                    "format {} version {}, expected {} version {}",
                    found.format, found.version, header.format, header.version
                ))
            } else if found.rows != header.rows || found.rows_fingerprint != header.rows_fingerprint
            {
                Some(format!(
                    "written for other rows ({} rows, fingerprint {}; these are {} rows, {})",
                    found.rows, found.rows_fingerprint, header.rows, header.rows_fingerprint
                ))
            } else if !same_runs(&found.options, &header.options) {
                Some(
                    "written with other options (folds, epochs, seeds, sizes or the sequence rule)"
                        .to_owned(),
                )
            } else {
                None
            };
            if let Some(differs) = differs {
                return Err(IntentError::Data {
                    path,
                    line: 0,
                    message: format!(
                        "{differs}; resume with the same rows and options, or give another output folder"
                    ),
                });
            }
        } else {
            let text = serde_json::to_string_pretty(&header).map_err(|e| {
                IntentError::InvalidArgument {
                    what: "protocol checkpoint",
                    reason: e.to_string(),
                }
            })?;
            write_atomically(&path, text.as_bytes())?;
        }
        Ok(Self {
            dir: dir.to_owned(),
        })
    }

    fn rvae_dir(&self, key: &str) -> PathBuf {
        self.dir.join("rvae").join(key)
    }

    /// The split's MINT-RVAE, if it was finished.
    fn rvae(&self, key: &str) -> Result<Option<TrainedRvae>> {
        let dir = self.rvae_dir(key);
        if dir.is_dir() {
            TrainedRvae::load(&dir).map(Some)
        } else {
            Ok(None)
        }
    }

    fn save_rvae(&self, key: &str, rvae: &TrainedRvae) -> Result<()> {
        let dir = self.rvae_dir(key);
        // One per writer: commands that share the folder never write into one another's.
        let partial = crate::partial::Partial::folder(&dir)?;
        rvae.save(partial.path())?;
        match std::fs::rename(partial.path(), &dir) {
            Ok(()) => Ok(()),
            // Another command sharing the folder finished the same split first; its model is
            // this one (same rows, options and seed), and runs already read from it stay valid.
            // Dropping `partial` removes this copy.
            Err(_) if dir.join("mint-rvae.json").is_file() => Ok(()),
            Err(source) => Err(IntentError::Io { path: dir, source }),
        }
    }

    fn run_path(&self, key: &str) -> PathBuf {
        self.dir.join("runs").join(format!("{key}.json"))
    }

    /// The backbone run's record, if it was finished.
    fn run(&self, key: &str) -> Result<Option<RunRecord>> {
        let path = self.run_path(key);
        if !path.is_file() {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&path).map_err(|source| IntentError::Io {
            path: path.clone(),
            source,
        })?;
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| IntentError::Data {
                path,
                line: e.line(),
                message: format!("not a protocol run record: {e}"),
            })
    }

    fn save_run(&self, key: &str, record: &RunRecord) -> Result<()> {
        let text =
            serde_json::to_string_pretty(record).map_err(|e| IntentError::InvalidArgument {
                what: "protocol run record",
                reason: e.to_string(),
            })?;
        write_atomically(&self.run_path(key), text.as_bytes())
    }
}

/// Whether a checkpoint written with `found` holds runs that `wanted` would train the same:
/// every option but which architectures and variants are run. A run's record is named by its
/// architecture, variant, split and seed and does not depend on the other cells, so commands
/// that take different `--arch` or `--variants` can share one folder (several processes, one
/// per core), and a last one with all of them writes the whole tables from their records.
fn same_runs(found: &ProtocolOptions, wanted: &ProtocolOptions) -> bool {
    let cells_aside = |options: &ProtocolOptions| ProtocolOptions {
        architectures: Vec::new(),
        variants: Vec::new(),
        ..options.clone()
    };
    cells_aside(found) == cells_aside(wanted)
}

/// How much of a protocol run a checkpoint folder holds: (finished MINT-RVAEs, finished
/// backbone runs); zeros for a folder that does not exist yet.
pub fn checkpoint_progress(dir: &Path) -> Result<(usize, usize)> {
    let count = |sub: &str, keep: fn(&Path) -> bool| -> Result<usize> {
        let path = dir.join(sub);
        if !path.is_dir() {
            return Ok(0);
        }
        let entries = std::fs::read_dir(&path).map_err(|source| IntentError::Io {
            path: path.clone(),
            source,
        })?;
        Ok(entries
            .filter_map(std::result::Result::ok)
            .filter(|e| keep(&e.path()))
            .count())
    };
    let rvaes = count("rvae", |p| p.is_dir() && !crate::partial::is_temporary(p))?;
    let runs = count("runs", |p| p.extension().is_some_and(|e| e == "json"))?;
    Ok((rvaes, runs))
}

/// Writes `bytes` to `path` through a temporary file beside it, creating the folder.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let io = |path: &Path| {
        let path = path.to_owned();
        move |source| IntentError::Io { path, source }
    };
    // One per writer: commands that share a checkpoint may write the same record at once.
    let temporary = crate::partial::Partial::file(path)?;
    std::fs::write(temporary.path(), bytes).map_err(io(temporary.path()))?;
    std::fs::rename(temporary.path(), path).map_err(io(path))
}

/// FNV-1a over every row's fields in order: a checkpoint's check that it is resumed on the
/// same rows (not a defence against anyone forging it).
fn rows_fingerprint(rows: &[FrameRow]) -> u64 {
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            hash = (hash ^ u64::from(b)).wrapping_mul(PRIME);
        }
    };
    for row in rows {
        eat(row.sequence.as_bytes());
        eat(&[0xff]);
        eat(row.environment.as_bytes());
        eat(&[0xff]);
        eat(&row.track.to_le_bytes());
        eat(&row.frame.to_le_bytes());
        eat(&row.time.to_bits().to_le_bytes());
        for v in &row.features {
            eat(&v.to_bits().to_le_bytes());
        }
        eat(&[row.label]);
    }
    hash
}

/// Both tables in the paper's layout (architecture × variant × six metrics, mean ± s.d. over
/// the runs and the 95 % interval of the mean), the best value of each column per table in
/// bold.
#[must_use]
pub fn tables_markdown(results: &ProtocolResults) -> String {
    let mut out = String::new();
    let o = &results.options;
    out.push_str(&format!(
        "# Intent detection, the paper's protocol\n\nτ = {}, T = {}, k_run = {}, a window truly positive from {} positive frames. Backbones: {} epochs, batch {}, Adam lr {}, {} training seed(s) per split; MINT-RVAE: {} epochs on the windows starting every {} frame(s), rebalanced to minority/majority = {}. Cells: mean ± s.d. over the runs (folds × seeds) [95 % Student-t interval of the mean].\n\n",
        o.tau,
        o.rule.window,
        o.rule.k_run,
        o.rule.min_positive_frames,
        o.train.epochs,
        o.train.batch,
        o.train.learning_rate,
        o.seeds.max(1),
        o.rvae_train.epochs,
        o.rvae_train.stride,
        o.augment_ratio
    ));
    out.push_str(&format!(
        "## Table II: {}-fold stratified cross-validation (script-level folds: every variant of a scenario file in one fold) on the single-person environments\n\n{} sequences, {} with an intent onset.\n\n",
        o.folds, results.cv_sequences, results.cv_positive_sequences
    ));
    out.push_str(&table(&results.cross_validation));
    if !results.held_out_results.is_empty() {
        out.push_str(&format!(
            "\n## Table III: held-out {} ({} sequences), models trained on each of two stratified halves of the single-person data\n\n",
            o.held_out.join(", "),
            results.held_out_sequences
        ));
        out.push_str(&table(&results.held_out_results));
    }
    out
}

fn table(rows: &[TableRow]) -> String {
    let mut best = [f64::NEG_INFINITY; 6];
    for row in rows {
        for (b, s) in best.iter_mut().zip(&row.summary) {
            if s.mean.is_finite() && s.mean > *b {
                *b = s.mean;
            }
        }
    }
    let mut out = String::from(
        "| Architecture | Variant | Frame F1 (Macro) | Frame Bal. Acc. | Frame AUROC | Seq F1 (Macro) | Seq Bal. Acc. | Seq AUROC |\n|---|---|---|---|---|---|---|---|\n",
    );
    let mut last = None;
    for row in rows {
        let architecture = if last == Some(row.architecture) {
            ""
        } else {
            match row.architecture {
                Architecture::Gru => "GRU",
                Architecture::Lstm => "LSTM",
                Architecture::Transformer => "Transformer",
            }
        };
        last = Some(row.architecture);
        out.push_str(&format!("| {architecture} | {} |", row.variant.label()));
        for (s, b) in row.summary.iter().zip(&best) {
            let cell = format!(
                "{:.3} ± {:.3} [{:.3}, {:.3}]",
                s.mean, s.sd, s.ci95[0], s.ci95[1]
            );
            if s.mean == *b {
                out.push_str(&format!(" **{cell}** |"));
            } else {
                out.push_str(&format!(" {cell} |"));
            }
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::FEATURE_DIM;

    fn track(sequence: &str, onset: Option<usize>) -> Track {
        Track {
            sequence: sequence.to_owned(),
            environment: "e".to_owned(),
            track: 0,
            rows: (0..20)
                .map(|f| FrameRow {
                    sequence: sequence.to_owned(),
                    environment: "e".to_owned(),
                    track: 0,
                    frame: f as u32,
                    time: 0.0,
                    features: [0.0; FEATURE_DIM],
                    label: u8::from(onset.is_some_and(|o| f >= o)),
                })
                .collect(),
        }
    }

    #[test]
    fn summaries_carry_a_t_interval() {
        // Mean 5, s.d. 2.138 over 8 values: t(0.975, 7) = 2.365 → 5 ± 1.788.
        let s = MeanSd::of(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert!((s.mean - 5.0).abs() < 1e-12 && s.n == 8);
        let half = 2.365 * s.sd / 8f64.sqrt();
        assert!((s.ci95[0] - (5.0 - half)).abs() < 1e-9, "{s:?}");
        assert!((t_975(40) - 2.021).abs() < 2e-3, "{}", t_975(40));
        assert!((t_975(120) - 1.980).abs() < 2e-3, "{}", t_975(120));
        let one = MeanSd::of(&[0.7]);
        assert_eq!((one.sd, one.ci95), (0.0, [0.7, 0.7]));
    }

    #[test]
    fn every_variant_of_a_script_falls_in_one_fold() {
        let mut tracks = Vec::new();
        for script in 0..6 {
            for variant in 0..4 {
                tracks.push(track(&format!("s{script}#{variant}"), Some(5)));
                // The same case's rows from a second file of rows.
                tracks.push(track(&format!("s{script}#{variant}@perception"), Some(5)));
            }
        }
        let folds = stratified_folds(&tracks, 3, 7);
        assert_eq!(folds.len(), 48);
        for script in 0..6 {
            let prefix = format!("s{script}#");
            let of_script: std::collections::BTreeSet<usize> = folds
                .iter()
                .filter(|(id, _)| id.starts_with(&prefix))
                .map(|(_, f)| *f)
                .collect();
            assert_eq!(of_script.len(), 1, "script {script}: {of_script:?}");
        }
        // Two scripts per fold.
        for fold in 0..3 {
            assert_eq!(folds.values().filter(|f| **f == fold).count(), 16);
        }
        assert_eq!(
            script_of("library-direct-approach#3@perception"),
            "library-direct-approach"
        );
        assert_eq!(script_of("plain"), "plain");
    }

    #[test]
    fn folds_keep_sequences_whole_and_stratify() {
        let mut tracks = Vec::new();
        for i in 0..10 {
            tracks.push(track(&format!("p{i}"), Some(5)));
        }
        for i in 0..15 {
            tracks.push(track(&format!("n{i}"), None));
        }
        // A second track of a sequence goes where its sequence goes.
        tracks.push(track("p0", None));
        let folds = stratified_folds(&tracks, 5, 1);
        assert_eq!(folds.len(), 25);
        for fold in 0..5 {
            let positives = folds
                .iter()
                .filter(|(id, f)| **f == fold && id.starts_with('p'))
                .count();
            let negatives = folds
                .iter()
                .filter(|(id, f)| **f == fold && id.starts_with('n'))
                .count();
            assert_eq!(positives, 2, "fold {fold}");
            assert_eq!(negatives, 3, "fold {fold}");
        }
        assert_eq!(folds, stratified_folds(&tracks, 5, 1), "seeded");
    }

    #[test]
    fn folds_without_an_onset_are_refused_before_anything_trains() {
        // Four of eight scripts with an onset: four folds can each have one, five cannot.
        // 40 frames: after the warm-up, windows of both classes are left to score.
        let rows: Vec<FrameRow> = (0..8)
            .flat_map(|s| {
                let onset = (s % 2 == 0).then_some(24);
                (0..40).map(move |f| {
                    let label = u8::from(onset.is_some_and(|o| f >= o));
                    let mut features = [0.3; FEATURE_DIM];
                    features[0] = f32::from(label);
                    FrameRow {
                        sequence: format!("s{s}#0"),
                        environment: "e".to_owned(),
                        track: 0,
                        frame: f,
                        time: f64::from(f) / 15.0,
                        features,
                        label,
                    }
                })
            })
            .collect();
        let options = |folds| ProtocolOptions {
            folds,
            architectures: vec![Architecture::Gru],
            variants: vec![Variant::PoseOnly],
            ..ProtocolOptions::default()
        };
        let refused = run_protocol(&rows, &options(5), &Execution::default(), |_, _, _| {});
        let message = refused.err().map(|e| e.to_string()).unwrap_or_default();
        assert!(
            message.contains("4 of the 8 single-person scripts") && message.contains("--folds 4"),
            "{message}"
        );
        // One onset script: no number of folds will do.
        let one: Vec<FrameRow> = rows
            .iter()
            .filter(|r| r.sequence != "s2#0" && r.sequence != "s4#0" && r.sequence != "s6#0")
            .cloned()
            .collect();
        let refused = run_protocol(&one, &options(2), &Execution::default(), |_, _, _| {});
        let message = refused.err().map(|e| e.to_string()).unwrap_or_default();
        assert!(
            message.contains("1 of the 5") && message.contains("at least 2 scripts"),
            "{message}"
        );
        let mut folds_seen = Vec::new();
        let mut four = options(4);
        four.train.epochs = 1;
        let results = run_protocol(&rows, &four, &Execution::default(), |done, _, _| {
            folds_seen.push(done);
        })
        .unwrap();
        assert_eq!(results.cross_validation[0].runs.len(), 4);
        assert!(folds_seen.contains(&4), "{folds_seen:?}");
    }

    #[test]
    fn mean_and_sample_sd() {
        let m = MeanSd::of(&[1.0, 2.0, 3.0, f64::NAN]);
        assert!((m.mean - 2.0).abs() < 1e-12);
        assert!((m.sd - 1.0).abs() < 1e-12);
        assert_eq!(MeanSd::of(&[4.0]).sd, 0.0);
    }
}
