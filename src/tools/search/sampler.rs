//! Where a search looks next: points of the unit cube, one coordinate per distribution.
//!
//! - `uniform`: independent uniform points (seeded per sample).
//! - `halton`: the Halton sequence (the `halton` crate), one prime base per coordinate,
//!   shifted by a seeded random offset (a Cranley–Patterson rotation) so seeds differ.
//! - `cem`: the cross-entropy method. Its first tenth of the budget (at least a batch; or
//!   `--uniform N`) is uniform (the uniform phase, from which the failure rate is estimated);
//!   then batches drawn from independent
//!   normals per coordinate, truncated to [0, 1], refitted after each batch to its lowest-margin
//!   fifth (mean and spread smoothed, the spread kept ≥ 0.05). Written here rather than taken
//!   from a crate: the maintained CEM implementations (`eqsolver`'s `CrossEntropy`) run their
//!   own loop over a closure, where a search must evaluate a batch in parallel, stop at a
//!   budget and resume from its recorded samples.
//!
//! Every point is a function of the seed, its index and the margins recorded before its batch,
//! so a resumed search draws the same points.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Share of a batch the cross-entropy method refits to.
const ELITE_SHARE: f64 = 0.2;
/// Weight of a refit against the previous distribution.
const SMOOTHING: f64 = 0.7;
/// The smallest spread a coordinate keeps.
const MIN_SPREAD: f64 = 0.05;

/// A sampling method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Independent uniform points.
    Uniform,
    /// A randomly shifted Halton sequence.
    Halton,
    /// The cross-entropy method after a uniform phase.
    Cem,
}

impl Method {
    /// Its name.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Uniform => "uniform",
            Self::Halton => "halton",
            Self::Cem => "cem",
        }
    }
}

/// The samples of a search's uniform phase by default (every sample but the cross-entropy
/// method's).
#[must_use]
pub fn uniform_phase(method: Method, budget: usize, batch: usize) -> usize {
    match method {
        Method::Cem => (budget / 10).max(batch).min(budget),
        _ => budget,
    }
}

/// The sampler's state.
#[derive(Debug, Clone)]
pub struct Sampler {
    method: Method,
    dim: usize,
    seed: u64,
    uniform: usize,
    mean: Vec<f64>,
    spread: Vec<f64>,
    fitted: bool,
}

const PRIMES: [u8; 54] = [
    2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53, 59, 61, 67, 71, 73, 79, 83, 89, 97,
    101, 103, 107, 109, 113, 127, 131, 137, 139, 149, 151, 157, 163, 167, 173, 179, 181, 191, 193,
    197, 199, 211, 223, 227, 229, 233, 239, 241, 251,
];

impl Sampler {
    /// A sampler of `dim` coordinates; `uniform` samples come before the cross-entropy
    /// method's first refit.
    pub fn new(method: Method, dim: usize, seed: u64, uniform: usize) -> Result<Self> {
        if method == Method::Halton && dim > PRIMES.len() {
            return Err(Error::invalid(
                "--method halton",
                format!(
                    "{dim} distributions; expected at most {} (one prime base each)",
                    PRIMES.len()
                ),
            ));
        }
        Ok(Self {
            method,
            dim,
            seed,
            uniform,
            mean: vec![0.5; dim],
            spread: vec![0.5; dim],
            fitted: false,
        })
    }

    fn rng(&self, index: usize) -> ChaCha8Rng {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(index as u64);
        rng
    }

    /// Sample `index`'s point.
    #[must_use]
    pub fn point(&self, index: usize) -> Vec<f64> {
        let mut rng = self.rng(index);
        match self.method {
            Method::Halton => {
                let mut shift = self.rng(usize::MAX);
                PRIMES[..self.dim]
                    .iter()
                    .map(|base| {
                        let offset: f64 = shift.random();
                        (halton::number(*base, index + 1) + offset).fract()
                    })
                    .collect()
            }
            Method::Cem if index >= self.uniform && self.fitted => (0..self.dim)
                .map(|j| truncated_normal(&mut rng, self.mean[j], self.spread[j]))
                .collect(),
            _ => (0..self.dim).map(|_| rng.random()).collect(),
        }
    }

    /// Refits the cross-entropy method to a finished batch (points and margins, in order);
    /// the other methods ignore it.
    pub fn observe(&mut self, points: &[Vec<f64>], margins: &[f64]) {
        if self.method != Method::Cem || points.is_empty() {
            return;
        }
        let mut order: Vec<usize> = (0..points.len()).collect();
        order.sort_by(|a, b| margins[*a].total_cmp(&margins[*b]).then(a.cmp(b)));
        let elites = ((points.len() as f64 * ELITE_SHARE).ceil() as usize)
            .max(2)
            .min(points.len());
        let chosen = &order[..elites];
        for (j, (mean_j, spread_j)) in self.mean.iter_mut().zip(&mut self.spread).enumerate() {
            let values: Vec<f64> = chosen.iter().map(|i| points[*i][j]).collect();
            let mean = values.iter().sum::<f64>() / values.len() as f64;
            let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / values.len() as f64;
            *mean_j = SMOOTHING * mean + (1.0 - SMOOTHING) * *mean_j;
            *spread_j = (SMOOTHING * var.sqrt() + (1.0 - SMOOTHING) * *spread_j).max(MIN_SPREAD);
        }
        self.fitted = true;
    }

    /// The cross-entropy method's current distribution: mean and spread per coordinate.
    #[must_use]
    pub fn distribution(&self) -> (&[f64], &[f64]) {
        (&self.mean, &self.spread)
    }
}

/// A normal draw truncated to [0, 1] (rejection; clamped after 64 tries).
fn truncated_normal(rng: &mut ChaCha8Rng, mean: f64, spread: f64) -> f64 {
    let normal = hri_scenarios::Num::Normal {
        normal: [mean, spread],
    };
    let mut value = mean;
    for _ in 0..64 {
        value = normal.draw(rng);
        if (0.0..=1.0).contains(&value) {
            return value;
        }
    }
    value.clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_are_in_the_cube_and_repeatable() {
        for method in [Method::Uniform, Method::Halton, Method::Cem] {
            let sampler = Sampler::new(method, 5, 9, 10).unwrap_or_else(|e| panic!("{e}"));
            for index in 0..40 {
                let point = sampler.point(index);
                assert_eq!(point.len(), 5);
                assert!(point.iter().all(|v| (0.0..=1.0).contains(v)), "{point:?}");
                assert_eq!(point, sampler.point(index));
            }
        }
    }

    #[test]
    fn halton_points_fill_the_square_evenly() {
        let sampler = Sampler::new(Method::Halton, 2, 3, 0).unwrap_or_else(|e| panic!("{e}"));
        let mut cells = [0usize; 16];
        for index in 0..160 {
            let p = sampler.point(index);
            cells[(p[0] * 4.0) as usize * 4 + (p[1] * 4.0) as usize] += 1;
        }
        // Base 2 along x: each quarter of the width holds a quarter of the points, ±1; 10 per
        // cell on average, none far from it.
        for column in cells.chunks(4) {
            assert!(
                (39..=41).contains(&column.iter().sum::<usize>()),
                "{cells:?}"
            );
        }
        assert!(cells.iter().all(|c| (5..=15).contains(c)), "{cells:?}");
    }

    #[test]
    fn the_cross_entropy_method_moves_toward_low_margins() {
        let mut sampler = Sampler::new(Method::Cem, 2, 1, 20).unwrap_or_else(|e| panic!("{e}"));
        // Margin = distance from (0.9, 0.1): the failures lie in that corner.
        let margin = |p: &[f64]| ((p[0] - 0.9).powi(2) + (p[1] - 0.1).powi(2)).sqrt();
        let mut index = 0;
        for _ in 0..6 {
            let points: Vec<Vec<f64>> = (index..index + 20).map(|i| sampler.point(i)).collect();
            index += 20;
            let margins: Vec<f64> = points.iter().map(|p| margin(p)).collect();
            sampler.observe(&points, &margins);
        }
        let (mean, _) = sampler.distribution();
        assert!(margin(mean) < 0.12, "{mean:?}");
        let late: Vec<f64> = (index..index + 50)
            .map(|i| margin(&sampler.point(i)))
            .collect();
        let near = late.iter().filter(|m| **m < 0.2).count();
        assert!(near > 30, "{near} of 50 near the corner");
    }
}
