//! How real generated windows look (paper §III-C): the discriminative score of a small RNN
//! trained to tell real from synthetic windows, and a 2-D embedding of both for a plot.

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{IntentError, Result};
use crate::features::{FEATURE_DIM, InputVariant};
use crate::model::{Architecture, ModelConfig};
use crate::normalize::Normalizer;
use crate::train::{TrainOptions, train};
use crate::windows::Window;

/// Settings of the discriminator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DiscriminatorOptions {
    /// GRU state size (default 16: "a lightweight RNN").
    pub hidden: usize,
    /// Training epochs (default 20).
    pub epochs: usize,
    /// Share of windows it trains on (paper: 0.8); the rest are the test set.
    pub train_share: f64,
    /// Seed of the split and the training.
    pub seed: u64,
}

impl Default for DiscriminatorOptions {
    fn default() -> Self {
        Self {
            hidden: 16,
            epochs: 20,
            train_share: 0.8,
            seed: 7,
        }
    }
}

/// The discriminative score and what it was measured on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RealismReport {
    /// Real windows used (as many as synthetic ones).
    pub real: usize,
    /// Synthetic windows used.
    pub synthetic: usize,
    /// Test windows.
    pub test: usize,
    /// Test accuracy of the real-vs-synthetic classifier.
    pub accuracy: f64,
    /// D = |0.5 − accuracy|: 0 when the classifier cannot tell them apart.
    pub discriminative_score: f64,
    /// The discriminator's settings.
    pub options: DiscriminatorOptions,
}

/// Trains a one-layer GRU on the 58 features of real (class 1) and synthetic (class 0) windows,
/// equal numbers of each, split `train_share` / rest, and scores it on the held-out part.
/// The windows' own intent labels are not shown to it.
pub fn discriminative_score(
    real: &[Window],
    synthetic: &[Window],
    options: &DiscriminatorOptions,
) -> Result<RealismReport> {
    let per_class = real.len().min(synthetic.len());
    if per_class < 5 {
        return Err(IntentError::InvalidArgument {
            what: "realism check",
            reason: format!(
                "needs at least 5 real and 5 synthetic windows; got {} and {}",
                real.len(),
                synthetic.len()
            ),
        });
    }
    if !(0.0 < options.train_share && options.train_share < 1.0) {
        return Err(IntentError::InvalidArgument {
            what: "realism check",
            reason: format!("train share {} must be in (0, 1)", options.train_share),
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut pick = |windows: &[Window], class: u8| -> Vec<Window> {
        let mut chosen: Vec<&Window> = windows.iter().collect();
        chosen.shuffle(&mut rng);
        chosen
            .into_iter()
            .take(per_class)
            .map(|w| Window {
                labels: vec![class; w.features.len()],
                ..w.clone()
            })
            .collect()
    };
    let mut all = pick(real, 1);
    all.extend(pick(synthetic, 0));
    all.shuffle(&mut rng);
    let train_count = ((all.len() as f64) * options.train_share).round() as usize;
    let train_count = train_count.clamp(1, all.len() - 1);
    let (training, test) = all.split_at(train_count);
    let length = training[0].features.len();
    let config = ModelConfig {
        architecture: Architecture::Gru,
        input: InputVariant::Multimodal,
        hidden: options.hidden,
        window: length,
        heads: 1,
        dropout: 0.0,
    };
    let model = train(
        &config,
        Normalizer::identity(),
        training,
        &TrainOptions {
            epochs: options.epochs,
            seed: options.seed,
            ..TrainOptions::default()
        },
        |_, _| {},
    )?;
    let inputs: Vec<&[[f32; FEATURE_DIM]]> = test.iter().map(|w| w.features.as_slice()).collect();
    let probabilities = model.predict_normalised(&inputs)?;
    let correct = probabilities
        .iter()
        .zip(test)
        .filter(|(p, w)| {
            let said_real = p.last().copied().unwrap_or(0.0) >= 0.5;
            said_real == (w.labels[0] == 1)
        })
        .count();
    let accuracy = correct as f64 / test.len() as f64;
    Ok(RealismReport {
        real: per_class,
        synthetic: per_class,
        test: test.len(),
        accuracy,
        discriminative_score: (0.5 - accuracy).abs(),
        options: options.clone(),
    })
}

/// Projects every window (its T × 58 features, flattened) onto the first two principal axes of
/// all windows given, for a real-vs-synthetic scatter plot. Returns one list per group, in order.
#[must_use]
pub fn pca_embedding(groups: &[&[Window]]) -> Vec<Vec<[f64; 2]>> {
    let rows: Vec<Vec<f64>> = groups
        .iter()
        .flat_map(|g| g.iter())
        .map(|w| {
            w.features
                .iter()
                .flat_map(|f| f.iter().map(|&v| f64::from(v)))
                .collect()
        })
        .collect();
    let dim = rows.iter().map(Vec::len).min().unwrap_or(0);
    if rows.is_empty() || dim == 0 {
        return groups.iter().map(|_| Vec::new()).collect();
    }
    let n = rows.len() as f64;
    let mut mean = vec![0.0; dim];
    for row in &rows {
        for (m, v) in mean.iter_mut().zip(row) {
            *m += v / n;
        }
    }
    let centred: Vec<Vec<f64>> = rows
        .iter()
        .map(|r| r.iter().zip(&mean).map(|(v, m)| v - m).collect())
        .collect();
    let mut axes: Vec<Vec<f64>> = Vec::with_capacity(2);
    for axis in 0..2 {
        // Power iteration on XᵀX, orthogonal to the axes already found; a fixed start keeps
        // the plot the same run to run.
        let mut v: Vec<f64> = (0..dim)
            .map(|i| 1.0 + ((i * (axis + 3)) % 7) as f64 / 7.0)
            .collect();
        for _ in 0..100 {
            let projections: Vec<f64> = centred.iter().map(|r| dot(r, &v)).collect();
            let mut next = vec![0.0; dim];
            for (r, p) in centred.iter().zip(&projections) {
                for (x, value) in next.iter_mut().zip(r) {
                    *x += p * value;
                }
            }
            for found in &axes {
                let along = dot(&next, found);
                for (x, f) in next.iter_mut().zip(found) {
                    *x -= along * f;
                }
            }
            let norm = dot(&next, &next).sqrt();
            if norm < 1e-12 {
                break;
            }
            v = next.into_iter().map(|x| x / norm).collect();
        }
        axes.push(v);
    }
    let mut out = Vec::with_capacity(groups.len());
    let mut index = 0;
    for group in groups {
        let mut points = Vec::with_capacity(group.len());
        for _ in 0..group.len() {
            let r = &centred[index];
            points.push([dot(r, &axes[0]), dot(r, &axes[1])]);
            index += 1;
        }
        out.push(points);
    }
    out
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn window(value: f32, slope: f32) -> Window {
        Window {
            track: 0,
            start: 0,
            features: (0..15)
                .map(|k| [value + slope * k as f32; FEATURE_DIM])
                .collect(),
            labels: vec![0; 15],
        }
    }

    #[test]
    fn pca_separates_groups_that_differ_along_one_direction() {
        let a: Vec<Window> = (0..10).map(|i| window(i as f32 * 0.01, 0.0)).collect();
        let b: Vec<Window> = (0..10)
            .map(|i| window(5.0 + i as f32 * 0.01, 0.0))
            .collect();
        let points = pca_embedding(&[&a, &b]);
        assert_eq!(points[0].len(), 10);
        let (max_a, min_b) = (
            points[0].iter().map(|p| p[0]).fold(f64::MIN, f64::max),
            points[1].iter().map(|p| p[0]).fold(f64::MAX, f64::min),
        );
        let (min_a, max_b) = (
            points[0].iter().map(|p| p[0]).fold(f64::MAX, f64::min),
            points[1].iter().map(|p| p[0]).fold(f64::MIN, f64::max),
        );
        assert!(max_a < min_b || max_b < min_a, "groups overlap on axis 1");
    }

    #[test]
    fn an_obvious_fake_is_caught_and_a_copy_is_not() {
        let real: Vec<Window> = (0..60)
            .map(|i| window((i % 7) as f32 * 0.1, 0.05))
            .collect();
        let fake: Vec<Window> = (0..60)
            .map(|i| window(3.0 + (i % 7) as f32 * 0.1, -0.05))
            .collect();
        let options = DiscriminatorOptions {
            epochs: 15,
            ..DiscriminatorOptions::default()
        };
        let caught = discriminative_score(&real, &fake, &options).unwrap();
        assert!(caught.accuracy > 0.9, "{caught:?}");
        assert!(caught.discriminative_score > 0.4);
        let copy = discriminative_score(&real, &real.clone(), &options).unwrap();
        assert!(copy.discriminative_score < 0.25, "{copy:?}");
        assert!(discriminative_score(&real[..3], &fake, &options).is_err());
    }
}
