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

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::data::{FrameRow, Track, group_tracks};
use crate::error::{IntentError, Result};
use crate::features::{FEATURE_DIM, InputVariant};
use crate::metrics::{LevelMetrics, SequenceRule, frame_metrics, sequence_windows};
use crate::model::{Architecture, ModelConfig};
use crate::normalize::Normalizer;
use crate::rvae::{AugmentReport, RvaeConfig, RvaeTrainOptions, TrainedRvae, train_rvae};
use crate::train::{TrainOptions, TrainedModel, train};
use crate::windows::windows;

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
    /// Rows.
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

/// Frame- and sequence-level metrics of one trained model on one test set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunMetrics {
    /// Per frame.
    pub frame: LevelMetrics,
    /// Per 15-frame window.
    pub sequence: LevelMetrics,
    /// Frames scored (every track's frames after its warm-up, [`crate::warm_up`]).
    #[serde(default)]
    pub frames: usize,
    /// Windows scored.
    #[serde(default)]
    pub windows: usize,
}

/// Mean, sample standard deviation and the 95 % Student-t interval of the mean.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeanSd {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 for one value).
    pub sd: f64,
    /// 95 % interval of the mean, `mean ± t(0.975, n − 1) · sd / √n` (the mean itself for one
    /// value).
    #[serde(default)]
    pub ci95: [f64; 2],
    /// Runs summarised.
    #[serde(default)]
    pub n: usize,
}

/// The 0.975 quantile of Student's t with `df` degrees of freedom (a table to 30, then the
/// Cornish–Fisher expansion around the normal quantile, within 1e-3 of it).
#[must_use]
pub fn t_975(df: usize) -> f64 {
    const TABLE: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::NAN,
        1..=30 => TABLE[df - 1],
        _ => {
            let (z, v): (f64, f64) = (1.959_964, df as f64);
            z + (z.powi(3) + z) / (4.0 * v)
                + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * v * v)
        }
    }
}

impl MeanSd {
    /// The summary of `values` (non-finite ones left out).
    #[must_use]
    pub fn of(values: &[f64]) -> Self {
        let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        let n = finite.len() as f64;
        if finite.is_empty() {
            return Self {
                mean: f64::NAN,
                sd: f64::NAN,
                ci95: [f64::NAN; 2],
                n: 0,
            };
        }
        let mean = finite.iter().sum::<f64>() / n;
        let sd = if finite.len() > 1 {
            (finite.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            0.0
        };
        let half = if finite.len() > 1 {
            t_975(finite.len() - 1) * sd / n.sqrt()
        } else {
            0.0
        };
        Self {
            mean,
            sd,
            ci95: [mean - half, mean + half],
            n: finite.len(),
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

/// Frame- and sequence-level metrics of `model` on `tracks`, over the frames each track has a
/// probability for (its frames after the warm-up, [`crate::warm_up`]); the sequence windows are
/// windows of those frames.
pub fn evaluate_model(
    model: &TrainedModel,
    tracks: &[Track],
    tau: f64,
    rule: &SequenceRule,
) -> Result<RunMetrics> {
    let (mut labels, mut probabilities) = (Vec::new(), Vec::new());
    let (mut truth, mut scores) = (Vec::new(), Vec::new());
    for track in tracks {
        let features: Vec<[f32; FEATURE_DIM]> = track.rows.iter().map(|r| r.features).collect();
        let windowed = model.windowed_probabilities(&features)?;
        let (l, p) = crate::warm_up::scored(&track.labels(), &windowed);
        let (t, s) = sequence_windows(&l, &p, rule)?;
        labels.extend(l);
        probabilities.extend(p);
        truth.extend(t);
        scores.extend(s);
    }
    Ok(RunMetrics {
        frame: frame_metrics(&labels, &probabilities, tau)?,
        sequence: frame_metrics(&truth, &scores, tau)?,
        frames: labels.len(),
        windows: truth.len(),
    })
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
    let normalizer = Normalizer::fit(training)?;
    let tracks = group_tracks(training);
    let mut train_windows = windows(&tracks, options.rule.window, &normalizer);
    if train_windows.is_empty() {
        return Err(IntentError::InvalidArgument {
            what: "training split",
            reason: format!("no track has {} frames", options.rule.window),
        });
    }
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

/// Runs both protocols on `rows`. `progress(done, total, what)` is called before each
/// training run.
pub fn run_protocol(
    rows: &[FrameRow],
    options: &ProtocolOptions,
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
    let halves = stratified_folds(&single_tracks, 2, options.seed.wrapping_add(1));
    let cells = options.architectures.len() * options.variants.len();
    let total = cells * (options.folds + if held_out_tracks.is_empty() { 0 } else { 2 });
    let mut done = 0usize;
    // One MINT-RVAE per training split (the folds' complements, then the two halves).
    let mut fold_rvaes: Vec<Option<TrainedRvae>> = (0..options.folds).map(|_| None).collect();
    let mut half_rvaes: [Option<TrainedRvae>; 2] = [None, None];
    let mut cross_validation = Vec::with_capacity(cells);
    let mut held_out_results = Vec::with_capacity(cells);
    for &architecture in &options.architectures {
        for &variant in &options.variants {
            let mut runs = Vec::with_capacity(options.folds);
            let mut augmentation = Vec::new();
            for (fold, fold_rvae) in fold_rvaes.iter_mut().enumerate() {
                progress(
                    done,
                    total,
                    &format!("{architecture:?} {} fold {}", variant.label(), fold + 1),
                );
                let (training, test): (Vec<FrameRow>, Vec<FrameRow>) = single
                    .iter()
                    .cloned()
                    .partition(|r| folds.get(&r.sequence) != Some(&fold));
                let test = group_tracks(&test);
                for seeded in seeded_options(options) {
                    let (model, report) =
                        train_variant(architecture, variant, &training, &seeded, fold_rvae)?;
                    augmentation.extend(report);
                    runs.push(evaluate_model(&model, &test, options.tau, &options.rule)?);
                }
                done += 1;
            }
            cross_validation.push(summarise(architecture, variant, runs, augmentation));
            if held_out_tracks.is_empty() {
                continue;
            }
            let mut runs = Vec::with_capacity(2);
            let mut augmentation = Vec::new();
            for (half, half_rvae) in half_rvaes.iter_mut().enumerate() {
                progress(
                    done,
                    total,
                    &format!("{architecture:?} {} half {}", variant.label(), half + 1),
                );
                let training: Vec<FrameRow> = single
                    .iter()
                    .filter(|r| halves.get(&r.sequence) == Some(&half))
                    .cloned()
                    .collect();
                for seeded in seeded_options(options) {
                    let (model, report) =
                        train_variant(architecture, variant, &training, &seeded, half_rvae)?;
                    augmentation.extend(report);
                    runs.push(evaluate_model(
                        &model,
                        &held_out_tracks,
                        options.tau,
                        &options.rule,
                    )?);
                }
                done += 1;
            }
            held_out_results.push(summarise(architecture, variant, runs, augmentation));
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
    fn mean_and_sample_sd() {
        let m = MeanSd::of(&[1.0, 2.0, 3.0, f64::NAN]);
        assert!((m.mean - 2.0).abs() < 1e-12);
        assert!((m.sd - 1.0).abs() < 1e-12);
        assert_eq!(MeanSd::of(&[4.0]).sd, 0.0);
    }
}
