//! Intervals for the bench's figures, so that a verdict says how sure it is: Wilson score
//! intervals for rates, exact (Garwood) Poisson intervals for counts per time, and seeded
//! percentile bootstrap intervals for medians, quantiles and paired differences.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The two-sided 95 % normal quantile.
pub const Z_95: f64 = 1.959_963_984_540_054;

/// Resamples of every bootstrap interval.
pub const BOOTSTRAP_RESAMPLES: usize = 2000;

/// A point estimate with its 95 % interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// The estimate.
    pub value: f64,
    /// Lower bound of the 95 % interval.
    pub low: f64,
    /// Upper bound.
    pub high: f64,
}

impl std::fmt::Display for Estimate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:.3} [{:.3}, {:.3}]", self.value, self.low, self.high)
    }
}

/// The Wilson score interval of `successes` out of `trials` (95 %); `None` without trials.
#[must_use]
pub fn wilson(successes: usize, trials: usize) -> Option<Estimate> {
    if trials == 0 {
        return None;
    }
    let n = trials as f64;
    let p = successes as f64 / n;
    let z2 = Z_95 * Z_95;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = Z_95 / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    Some(Estimate {
        value: p,
        low: (centre - half).max(0.0),
        high: (centre + half).min(1.0),
    })
}

/// The exact (Garwood) 95 % interval of a Poisson rate: `count` events in `exposure` units
/// (minutes, say); `None` without exposure.
#[must_use]
pub fn poisson_rate(count: usize, exposure: f64) -> Option<Estimate> {
    if exposure.is_nan() || exposure <= 0.0 {
        return None;
    }
    let k = count as f64;
    // Mean bounds: χ²(α/2; 2k)/2 and χ²(1 − α/2; 2k + 2)/2, i.e. gamma quantiles.
    let low = if count == 0 {
        0.0
    } else {
        gamma_quantile(0.025, k)
    };
    let high = gamma_quantile(0.975, k + 1.0);
    Some(Estimate {
        value: k / exposure,
        low: low / exposure,
        high: high / exposure,
    })
}

/// The value of `statistic` on `values` with a seeded percentile bootstrap 95 % interval;
/// `None` when there are no values.
pub fn bootstrap(values: &[f64], statistic: impl Fn(&[f64]) -> f64, seed: u64) -> Option<Estimate> {
    if values.is_empty() {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut sample = vec![0.0; values.len()];
    let mut estimates: Vec<f64> = (0..BOOTSTRAP_RESAMPLES)
        .map(|_| {
            for slot in &mut sample {
                *slot = values[rng.random_range(0..values.len())];
            }
            statistic(&sample)
        })
        .collect();
    estimates.sort_by(f64::total_cmp);
    Some(Estimate {
        value: statistic(values),
        low: quantile_sorted(&estimates, 0.025),
        high: quantile_sorted(&estimates, 0.975),
    })
}

/// The median.
#[must_use]
pub fn median(values: &[f64]) -> f64 {
    quantile(values, 0.5)
}

/// The `q` quantile with linear interpolation between order statistics (NaN when empty).
#[must_use]
pub fn quantile(values: &[f64], q: f64) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    quantile_sorted(&sorted, q)
}

fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let position = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let (below, above) = (position.floor() as usize, position.ceil() as usize);
    let weight = position - below as f64;
    sorted[below] * (1.0 - weight) + sorted[above] * weight
}

/// Mean and sample standard deviation (0 for one value); `None` when empty.
#[must_use]
pub fn mean_sd(values: &[f64]) -> Option<(f64, f64)> {
    if values.is_empty() {
        return None;
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let sd = if values.len() > 1 {
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    Some((mean, sd))
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7, 9 terms: about 15 significant digits).
#[must_use]
pub fn ln_gamma(x: f64) -> f64 {
    const COEFFICIENTS: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection.
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut sum = COEFFICIENTS[0];
    for (i, c) in COEFFICIENTS.iter().enumerate().skip(1) {
        sum += c / (x + i as f64);
    }
    let t = x + 7.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

/// The regularised lower incomplete gamma function P(a, x).
#[must_use]
pub fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let log_prefix = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        // Series.
        let (mut term, mut sum, mut n) = (1.0 / a, 1.0 / a, a);
        for _ in 0..1000 {
            n += 1.0;
            term *= x / n;
            sum += term;
            if term.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        (sum.ln() + log_prefix).exp().min(1.0)
    } else {
        // Continued fraction for Q(a, x) (Lentz).
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (1.0 - (h.ln() + log_prefix).exp()).max(0.0)
    }
}

/// The `p` quantile of the Gamma(shape, 1) distribution, by bisection on [`gamma_p`].
#[must_use]
pub fn gamma_quantile(p: f64, shape: f64) -> f64 {
    let (mut low, mut high) = (0.0, shape + 10.0 * shape.sqrt() + 20.0);
    while gamma_p(shape, high) < p {
        high *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (low + high);
        if gamma_p(shape, mid) < p {
            low = mid;
        } else {
            high = mid;
        }
        if high - low < 1e-12 * high.max(1.0) {
            break;
        }
    }
    0.5 * (low + high)
}

/// An estimate and its interval as text, scaled, to `digits` decimals: `value [low, high]`;
/// a dash for none. The one format of the reports' tables.
#[must_use]
pub fn interval(estimate: &Option<Estimate>, scale: f64, digits: usize) -> String {
    estimate.map_or("–".to_owned(), |e| {
        format!(
            "{:.digits$} [{:.digits$}, {:.digits$}]",
            e.value * scale,
            e.low * scale,
            e.high * scale
        )
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn close(a: f64, b: f64, tolerance: f64) -> bool {
        (a - b).abs() <= tolerance
    }

    #[test]
    fn wilson_matches_published_values() {
        // Reference values from the Wilson formula in Python and statsmodels'
        // proportion_confint(8, 10, method="wilson"): (0.4901625, 0.9433178).
        let e = wilson(8, 10).unwrap();
        assert!(
            close(e.low, 0.490_162_5, 1e-6) && close(e.high, 0.943_317_8, 1e-6),
            "{e}"
        );
        // (0, 20): (0, 0.1611252); (20, 20): (0.8388748, 1).
        let e = wilson(0, 20).unwrap();
        assert!(
            close(e.low, 0.0, 1e-12) && close(e.high, 0.161_125_2, 1e-6),
            "{e}"
        );
        let e = wilson(20, 20).unwrap();
        assert!(
            close(e.low, 0.838_874_8, 1e-6) && close(e.high, 1.0, 1e-12),
            "{e}"
        );
        // (57, 100): (0.4721539, 0.6626670).
        let e = wilson(57, 100).unwrap();
        assert!(
            close(e.low, 0.472_153_9, 1e-6) && close(e.high, 0.662_667_0, 1e-6),
            "{e}"
        );
        assert_eq!(wilson(0, 0), None);
    }

    #[test]
    fn exact_poisson_intervals_match_garwoods_table() {
        // scipy.stats.chi2.ppf(0.025, 2k) / 2 and chi2.ppf(0.975, 2k + 2) / 2 (the runtime venv's
        // scipy): k = 0 → [0, 3.6889]; 3 → [0.6187, 8.7673]; 10 → [4.7954, 18.3904].
        for (k, low, high) in [
            (0, 0.0, 3.688_879),
            (3, 0.618_672, 8.767_273),
            (10, 4.795_389, 18.390_356),
            (1, 0.025_318, 5.571_643),
        ] {
            let e = poisson_rate(k, 1.0).unwrap();
            assert!(
                close(e.low, low, 1e-5) && close(e.high, high, 1e-5),
                "{k}: {e}"
            );
        }
        // Per minute: 3 events in 4 minutes.
        let e = poisson_rate(3, 4.0).unwrap();
        assert!(close(e.value, 0.75, 1e-12) && close(e.high, 8.767_273 / 4.0, 1e-5));
        assert_eq!(poisson_rate(1, 0.0), None);
    }

    #[test]
    fn gamma_functions_match_known_values() {
        assert!(close(ln_gamma(5.0), 24f64.ln(), 1e-12));
        assert!(close(
            ln_gamma(0.5),
            std::f64::consts::PI.sqrt().ln(),
            1e-12
        ));
        // P(1, x) = 1 − e^(−x); scipy.special.gammainc(3, 2) = 0.3233235838.
        assert!(close(gamma_p(1.0, 0.7), 1.0 - (-0.7f64).exp(), 1e-13));
        assert!(close(gamma_p(3.0, 2.0), 0.323_323_583_8, 1e-9));
        assert!(close(
            gamma_p(3.0, 20.0),
            1.0 - 4.555_149_505_369_727e-7,
            1e-12
        ));
    }

    #[test]
    fn bootstrap_intervals_are_seeded_and_cover_the_estimate() {
        let values: Vec<f64> = (0..40).map(|i| f64::from(i % 10) * 100.0).collect();
        let a = bootstrap(&values, median, 7).unwrap();
        let b = bootstrap(&values, median, 7).unwrap();
        assert_eq!(a, b, "same seed, same interval");
        assert!(a.low <= a.value && a.value <= a.high, "{a}");
        assert!(a.high - a.low > 0.0);
        assert!(close(median(&[3.0, 1.0, 2.0, 10.0]), 2.5, 1e-12));
        assert!(close(quantile(&[0.0, 10.0], 0.9), 9.0, 1e-12));
        assert_eq!(bootstrap(&[], median, 1), None);
        let (mean, sd) = mean_sd(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]).unwrap();
        assert!(close(mean, 5.0, 1e-12) && close(sd, 2.138_089_935, 1e-9));
    }
}
