//! The detector settings file `tune` writes and `run --detector` / `node intent --detector`
//! read: a `[detector]` table with τ, k_run and the window.

use serde::Deserialize;

use super::Evaluation;
use crate::error::{Error, Result};

/// The detector config snippet (`run --detector FILE` and `node intent --detector FILE` read it).
#[must_use]
pub fn config_snippet(best: &Evaluation, why: &str) -> String {
    format!(
        "# hri-bench detector settings, chosen by `hri-bench tune` ({why})\n[detector]\ntau = {}\nk_run = {}\nwindow = {}\n",
        best.setting.tau, best.setting.k_run, best.setting.window
    )
}

/// The detector section of a config file.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectorFile {
    /// Settings.
    pub detector: hri_intent::DetectorConfig,
}

/// Reads a detector config snippet.
pub fn read_detector(path: &std::path::Path) -> Result<hri_intent::DetectorConfig> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, "cannot read", e))?;
    let file: DetectorFile = toml::from_str(&text).map_err(|e| {
        let (line, column) = e
            .span()
            .map(|s| {
                let before = &text[..s.start.min(text.len())];
                (
                    before.matches('\n').count() + 1,
                    before.rsplit('\n').next().map_or(0, str::len) + 1,
                )
            })
            .unwrap_or((1, 1));
        Error::bad_file(path, format!("{line}:{column}: {}", e.message().trim()))
    })?;
    let config = file.detector;
    config
        .validate()
        .map_err(|e| Error::bad_file(path, e.to_string()))?;
    Ok(config)
}

/// The decision rule: a detector file when given, else τ and k_run (window 15).
pub fn detector_config(
    file: Option<&std::path::Path>,
    tau: f64,
    k_run: usize,
) -> Result<hri_intent::DetectorConfig> {
    let config = match file {
        Some(path) => read_detector(path)?,
        None => hri_intent::DetectorConfig {
            tau,
            k_run,
            ..hri_intent::DetectorConfig::default()
        },
    };
    config.validate()?;
    Ok(config)
}
