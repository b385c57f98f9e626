//! The paper's evaluation (§IV-A): frame-level and sequence-level AUROC, macro-F1 and balanced
//! accuracy, and the sequence rule — a window is truly positive when at least 7 of its 15
//! frames are labelled positive, and predicted positive when the probability stays ≥ τ for at
//! least k_run = 7 consecutive frames.

use serde::{Deserialize, Serialize};

use crate::data::Track;
use crate::error::{IntentError, Result};
use crate::features::FEATURE_DIM;
use crate::train::TrainedModel;

fn check_lengths(labels: usize, other: usize, what: &'static str) -> Result<()> {
    if labels != other {
        return Err(IntentError::InvalidArgument {
            what,
            reason: format!("{labels} labels but {other} scores/predictions"),
        });
    }
    if labels == 0 {
        return Err(IntentError::InvalidArgument {
            what,
            reason: "no samples".to_owned(),
        });
    }
    Ok(())
}

/// Area under the ROC curve: the probability that a random positive scores above a random
/// negative, ties counting one half (Mann–Whitney U with average ranks; equals scikit-learn's
/// `roc_auc_score`). Errors when a class is missing or a score is NaN.
pub fn auroc(labels: &[u8], scores: &[f64]) -> Result<f64> {
    check_lengths(labels.len(), scores.len(), "AUROC input")?;
    if scores.iter().any(|s| s.is_nan()) {
        return Err(IntentError::InvalidArgument {
            what: "AUROC input",
            reason: "a score is NaN".to_owned(),
        });
    }
    let positives = labels.iter().filter(|&&l| l == 1).count();
    let negatives = labels.len() - positives;
    if positives == 0 || negatives == 0 {
        return Err(IntentError::InvalidArgument {
            what: "AUROC input",
            reason: format!(
                "{positives} positives and {negatives} negatives: AUROC needs both classes"
            ),
        });
    }
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|&a, &b| scores[a].total_cmp(&scores[b]));
    // Average 1-based ranks over runs of equal scores.
    let mut rank_sum_positive = 0.0;
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && scores[order[j + 1]] == scores[order[i]] {
            j += 1;
        }
        let average_rank = (i + j) as f64 / 2.0 + 1.0;
        for &k in &order[i..=j] {
            if labels[k] == 1 {
                rank_sum_positive += average_rank;
            }
        }
        i = j + 1;
    }
    let p = positives as f64;
    let u = rank_sum_positive - p * (p + 1.0) / 2.0;
    Ok(u / (p * negatives as f64))
}

/// ROC curve points `(false positive rate, true positive rate, threshold)`, from the strictest
/// threshold (+∞, nothing positive) to the loosest.
pub fn roc_curve(labels: &[u8], scores: &[f64]) -> Result<Vec<(f64, f64, f64)>> {
    auroc(labels, scores)?; // same validation
    let positives = labels.iter().filter(|&&l| l == 1).count() as f64;
    let negatives = labels.len() as f64 - positives;
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]));
    let mut points = vec![(0.0, 0.0, f64::INFINITY)];
    let (mut tp, mut fp) = (0.0, 0.0);
    let mut i = 0;
    while i < order.len() {
        let threshold = scores[order[i]];
        while i < order.len() && scores[order[i]] == threshold {
            if labels[order[i]] == 1 {
                tp += 1.0;
            } else {
                fp += 1.0;
            }
            i += 1;
        }
        points.push((fp / negatives, tp / positives, threshold));
    }
    Ok(points)
}

/// Counts of a binary decision against the truth.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Confusion {
    /// Positive and predicted positive.
    pub tp: usize,
    /// Negative but predicted positive.
    pub fp: usize,
    /// Negative and predicted negative.
    pub tn: usize,
    /// Positive but predicted negative.
    pub fn_: usize,
}

impl Confusion {
    /// Counts `predictions` against `labels`.
    pub fn new(labels: &[u8], predictions: &[bool]) -> Result<Self> {
        check_lengths(labels.len(), predictions.len(), "confusion input")?;
        let mut c = Self::default();
        for (&l, &p) in labels.iter().zip(predictions) {
            match (l == 1, p) {
                (true, true) => c.tp += 1,
                (false, true) => c.fp += 1,
                (false, false) => c.tn += 1,
                (true, false) => c.fn_ += 1,
            }
        }
        Ok(c)
    }

    fn f1(tp: usize, fp: usize, fn_: usize) -> f64 {
        let denominator = 2 * tp + fp + fn_;
        // No sample and no prediction of the class: 0, as scikit-learn's zero_division default.
        if denominator == 0 {
            0.0
        } else {
            2.0 * tp as f64 / denominator as f64
        }
    }

    /// Unweighted mean of the F1 of both classes.
    #[must_use]
    pub fn macro_f1(&self) -> f64 {
        (Self::f1(self.tp, self.fp, self.fn_) + Self::f1(self.tn, self.fn_, self.fp)) / 2.0
    }

    /// Mean recall over the classes present in the truth.
    #[must_use]
    pub fn balanced_accuracy(&self) -> f64 {
        let mut recalls = Vec::with_capacity(2);
        if self.tp + self.fn_ > 0 {
            recalls.push(self.tp as f64 / (self.tp + self.fn_) as f64);
        }
        if self.tn + self.fp > 0 {
            recalls.push(self.tn as f64 / (self.tn + self.fp) as f64);
        }
        if recalls.is_empty() {
            0.0
        } else {
            recalls.iter().sum::<f64>() / recalls.len() as f64
        }
    }

    /// Precision of the positive class (0 when nothing is predicted positive).
    #[must_use]
    pub fn precision(&self) -> f64 {
        if self.tp + self.fp == 0 {
            0.0
        } else {
            self.tp as f64 / (self.tp + self.fp) as f64
        }
    }

    /// Recall of the positive class (0 when there is no positive).
    #[must_use]
    pub fn recall(&self) -> f64 {
        if self.tp + self.fn_ == 0 {
            0.0
        } else {
            self.tp as f64 / (self.tp + self.fn_) as f64
        }
    }
}

/// The three numbers the paper reports per level.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LevelMetrics {
    /// Area under the ROC curve.
    pub auroc: f64,
    /// Macro-F1 at τ.
    pub macro_f1: f64,
    /// Balanced accuracy at τ.
    pub balanced_accuracy: f64,
}

/// The sequence rule's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SequenceRule {
    /// Window length T (paper: 15).
    pub window: usize,
    /// Positive frames that make a window truly positive (paper: 7, half the window).
    pub min_positive_frames: usize,
    /// Consecutive frames ≥ τ that make a window predicted positive (paper: k_run = 7).
    pub k_run: usize,
}

impl Default for SequenceRule {
    fn default() -> Self {
        Self {
            window: crate::features::WINDOW,
            min_positive_frames: crate::features::K_RUN,
            k_run: crate::features::K_RUN,
        }
    }
}

/// The score of a window under the k_run rule: the largest τ for which some k_run consecutive
/// probabilities are all ≥ τ (max over runs of the run's minimum). The window is predicted
/// positive at τ exactly when this score is ≥ τ, so it also ranks windows for AUROC.
#[must_use]
pub fn run_score(probabilities: &[f64], k_run: usize) -> f64 {
    if k_run == 0 || probabilities.len() < k_run {
        return f64::NEG_INFINITY;
    }
    probabilities
        .windows(k_run)
        .map(|run| run.iter().copied().fold(f64::INFINITY, f64::min))
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Frame-level metrics of per-frame probabilities at threshold τ.
pub fn frame_metrics(labels: &[u8], probabilities: &[f64], tau: f64) -> Result<LevelMetrics> {
    let auroc = auroc(labels, probabilities)?;
    let predictions: Vec<bool> = probabilities.iter().map(|&p| p >= tau).collect();
    let c = Confusion::new(labels, &predictions)?;
    Ok(LevelMetrics {
        auroc,
        macro_f1: c.macro_f1(),
        balanced_accuracy: c.balanced_accuracy(),
    })
}

/// Window truth and scores over one track's frames (windows of `rule.window`, stride 1).
pub fn sequence_windows(
    labels: &[u8],
    probabilities: &[f64],
    rule: &SequenceRule,
) -> Result<(Vec<u8>, Vec<f64>)> {
    check_lengths(labels.len(), probabilities.len(), "sequence input")?;
    if rule.k_run == 0 || rule.k_run > rule.window || rule.min_positive_frames > rule.window {
        return Err(IntentError::InvalidArgument {
            what: "sequence rule",
            reason: format!(
                "k_run {} and min_positive_frames {} must be in 1..={}",
                rule.k_run, rule.min_positive_frames, rule.window
            ),
        });
    }
    if labels.len() < rule.window {
        return Ok((Vec::new(), Vec::new()));
    }
    let truth = labels
        .windows(rule.window)
        .map(|w| u8::from(w.iter().filter(|&&l| l == 1).count() >= rule.min_positive_frames))
        .collect();
    let scores = probabilities
        .windows(rule.window)
        .map(|w| run_score(w, rule.k_run))
        .collect();
    Ok((truth, scores))
}

/// Sequence-level metrics from window truths and run scores at threshold τ.
pub fn sequence_metrics(window_truth: &[u8], run_scores: &[f64], tau: f64) -> Result<LevelMetrics> {
    frame_metrics(window_truth, run_scores, tau)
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
