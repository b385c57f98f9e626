//! z-normalisation of the 34 box-normalised coordinates with training-split statistics only;
//! confidences and emotion probabilities pass through untouched (paper §II-A).

use serde::{Deserialize, Serialize};

use crate::data::FrameRow;
use crate::error::{IntentError, Result};
use crate::features::{FEATURE_DIM, coordinate_columns};

/// Mean and standard deviation per coordinate column; stored with every model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalizer {
    /// Column index → (mean, std), for the 34 coordinate columns, in column order.
    pub columns: Vec<(usize, f32, f32)>,
}

/// Standard deviations below this are treated as this (a constant column stays finite).
pub const MIN_STD: f32 = 1e-6;

impl Normalizer {
    /// Statistics of the training rows (population standard deviation).
    pub fn fit(training: &[FrameRow]) -> Result<Self> {
        if training.is_empty() {
            return Err(IntentError::InvalidArgument {
                what: "training rows",
                reason: "no rows to compute normalisation statistics from".to_owned(),
            });
        }
        let n = training.len() as f64;
        let columns = coordinate_columns()
            .map(|c| {
                let mean = training
                    .iter()
                    .map(|r| f64::from(r.features[c]))
                    .sum::<f64>()
                    / n;
                let var = training
                    .iter()
                    .map(|r| (f64::from(r.features[c]) - mean).powi(2))
                    .sum::<f64>()
                    / n;
                (c, mean as f32, (var.sqrt() as f32).max(MIN_STD))
            })
            .collect();
        Ok(Self { columns })
    }

    /// A normaliser that changes nothing (for windows that are already normalised).
    #[must_use]
    pub fn identity() -> Self {
        Self {
            columns: Vec::new(),
        }
    }

    /// The normalised copy of one feature vector.
    #[must_use]
    pub fn apply(&self, features: &[f32; FEATURE_DIM]) -> [f32; FEATURE_DIM] {
        let mut out = *features;
        for &(c, mean, std) in &self.columns {
            out[c] = (features[c] - mean) / std;
        }
        out
    }

    /// Raw features back from normalised ones (the inverse of [`Self::apply`]); used to write
    /// generated sequences in the same units as recorded ones.
    #[must_use]
    pub fn invert(&self, normalised: &[f32; FEATURE_DIM]) -> [f32; FEATURE_DIM] {
        let mut out = *normalised;
        for &(c, mean, std) in &self.columns {
            out[c] = normalised[c] * std + mean;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(value: f32) -> FrameRow {
        FrameRow {
            sequence: "s".into(),
            environment: "e".into(),
            track: 0,
            frame: 0,
            time: 0.0,
            features: [value; FEATURE_DIM],
            label: 0,
        }
    }

    #[test]
    fn coordinates_are_standardised_and_the_rest_untouched() {
        let normalizer = Normalizer::fit(&[row(1.0), row(3.0)]).unwrap();
        assert_eq!(normalizer.columns.len(), 34);
        let out = normalizer.apply(&[3.0; FEATURE_DIM]);
        assert_eq!(out[0], 1.0); // (3 − 2) / 1
        assert_eq!(out[1], 1.0);
        assert_eq!(out[2], 3.0); // a confidence
        assert_eq!(out[FEATURE_DIM - 1], 3.0); // an emotion
        assert!(Normalizer::fit(&[]).is_err());
        let back = normalizer.invert(&out);
        assert_eq!(back, [3.0; FEATURE_DIM]);
    }
}
