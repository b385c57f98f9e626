//! The online detector the intent node runs per track: the paper's sequence rule applied as
//! frames arrive — a decision holds once the probability has stayed ≥ τ for k_run consecutive
//! frames (§IV-A).

use serde::{Deserialize, Serialize};

use crate::error::{IntentError, Result};

/// Detector settings: the one type for τ, k_run and the window, from the command line and
/// detector files (`[detector]`) to the intent node and the report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectorConfig {
    /// Probability threshold τ (default 0.5).
    pub tau: f64,
    /// Consecutive frames at or above τ (default 7, the paper's k_run).
    pub k_run: usize,
    /// Window length the model reads, frames (default 15); k_run must not exceed it.
    #[serde(default = "default_window")]
    pub window: usize,
}

fn default_window() -> usize {
    crate::features::WINDOW
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            tau: 0.5,
            k_run: crate::features::K_RUN,
            window: crate::features::WINDOW,
        }
    }
}

impl DetectorConfig {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<()> {
        if !(0.0..=1.0).contains(&self.tau) {
            return Err(IntentError::InvalidArgument {
                what: "detector tau",
                reason: format!("{}; expected a probability in [0, 1]", self.tau),
            });
        }
        if self.k_run == 0 || self.k_run > self.window {
            return Err(IntentError::InvalidArgument {
                what: "detector k_run",
                reason: format!("{}; expected 1..={} (the window)", self.k_run, self.window),
            });
        }
        Ok(())
    }
}

/// What the detector says after one frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct DetectorState {
    /// Consecutive frames ≥ τ ending with this one.
    pub run: usize,
    /// The rule holds now (run ≥ k_run).
    pub decided: bool,
    /// This frame is the first of the track at which the rule holds (the detected onset).
    pub onset: bool,
}

/// One track's detector.
#[derive(Debug, Clone, PartialEq)]
pub struct OnlineDetector {
    config: DetectorConfig,
    run: usize,
    ever_decided: bool,
}

impl OnlineDetector {
    /// A detector with validated settings.
    pub fn new(config: DetectorConfig) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            config,
            run: 0,
            ever_decided: false,
        })
    }

    /// Feeds the probability of the next frame.
    pub fn update(&mut self, probability: f64) -> DetectorState {
        self.run = if probability >= self.config.tau {
            self.run + 1
        } else {
            0
        };
        let decided = self.run >= self.config.k_run;
        let onset = decided && !self.ever_decided;
        self.ever_decided |= decided;
        DetectorState {
            run: self.run,
            decided,
            onset,
        }
    }

    /// Feeds the next frame of a track, which may have no probability (its warm-up, see
    /// [`crate::warm_up`], or a frame its person was not tracked): such a frame ends any run.
    pub fn update_frame(&mut self, probability: Option<f64>) -> DetectorState {
        match probability {
            Some(p) => self.update(p),
            None => {
                self.run = 0;
                DetectorState {
                    run: 0,
                    decided: false,
                    onset: false,
                }
            }
        }
    }

    /// Frame index of the first decision over a whole probability trace, if any.
    pub fn first_decision(config: DetectorConfig, probabilities: &[f64]) -> Result<Option<usize>> {
        let mut detector = Self::new(config)?;
        Ok(probabilities.iter().position(|&p| detector.update(p).onset))
    }

    /// The frames at which the decision rule rises (held after not holding) over a whole
    /// trace of optional probabilities: every decision the detector makes, in order.
    pub fn rising_edges(
        config: DetectorConfig,
        probabilities: &[Option<f64>],
    ) -> Result<Vec<usize>> {
        let mut detector = Self::new(config)?;
        let mut held = false;
        let mut edges = Vec::new();
        for (i, &p) in probabilities.iter().enumerate() {
            let decided = detector.update_frame(p).decided;
            if decided && !held {
                edges.push(i);
            }
            held = decided;
        }
        Ok(edges)
    }
}
