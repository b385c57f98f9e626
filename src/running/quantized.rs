//! The int8 pose and face networks, made once into the cache on first use: frames of the
//! **training** scripts rendered by the sim (never a regression script: calibration is
//! training data too), the fp32 pipeline's head regions on them, then ONNX Runtime's
//! quantisation tools in the setup's runtime venv (`scripts/quantize_models.py`) write a
//! static QDQ and a dynamic int8 file of each network
//! into [`hri_perception::quantized_models_dir`].

use std::path::{Path, PathBuf};
use std::process::Command;

use hri_perception::{
    Frame, Perception, PerceptionConfig, PersonObservation, Precision, quantized_models_dir,
};
use hri_sim::World;
use hri_sim::human::HumanAssets;
use indicatif::ProgressBar;
use serde_json::json;

use crate::error::{Error, Result};

/// Every this many frames of a training case is a calibration frame (15 fps: 1.3 s apart).
const CALIBRATION_STRIDE: u64 = 20;
/// Training cases rendered for calibration: variant 0 of each training script.
const CALIBRATION_VARIANTS: u32 = 1;

const COMPLETE: &str = ".complete";

/// How a run sets up perception (`--precision`, `--threads`, `--face-refresh`, `--follow` on
/// `run`, `test`, `replay` and `node perception`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PerceptionSettings {
    /// The pose and face networks' precision (default fp32).
    pub precision: Precision,
    /// ONNX Runtime intra-op threads per network.
    pub threads: usize,
    /// Frames between a track's face searches ([`PerceptionConfig::face_refresh`]; 1: every
    /// frame).
    pub face_refresh: u32,
    /// Follow people with MoveNet Lightning on crops, the multi-person detector every this
    /// many frames ([`hri_perception::FollowConfig`]); `None`: the detector on every frame.
    pub follow: Option<u32>,
    /// Which BlazeFace searches the head regions (the front-camera one is fp32 at every
    /// precision: only the back-camera one is quantised).
    pub face_model: hri_perception::FaceModel,
}

/// The default face-search interval: a track's face every third frame (5 times a second at
/// 15 fps).
pub const DEFAULT_FACE_REFRESH: u32 = 3;
/// The default multi-person detection interval while people are followed on crops: every
/// 15th frame, once a second at 15 fps.
pub const DEFAULT_FOLLOW: u32 = 15;

/// The bench's default: fp32, faces every [`DEFAULT_FACE_REFRESH`] frames, people followed
/// on crops with the multi-person network every [`DEFAULT_FOLLOW`] frames, and the
/// front-camera face model. About twice as fast as [`PerceptionSettings::FULL`] and, with
/// the default intent model trained on rows made so, better on every suite figure
/// (ARCHITECTURE.md, "Following on crops").
impl Default for PerceptionSettings {
    fn default() -> Self {
        Self {
            face_refresh: DEFAULT_FACE_REFRESH,
            follow: Some(DEFAULT_FOLLOW),
            face_model: hri_perception::FaceModel::Front,
            ..Self::FULL
        }
    }
}

impl PerceptionSettings {
    /// Every network on every frame: MultiPose for everyone, the back-camera face model over
    /// every track's head regions (`--face-refresh 1 --follow off --face-model back`; the
    /// bench's default up to the default model's recipe v9, and what `bench perception`
    /// times).
    pub const FULL: Self = Self {
        precision: Precision::Fp32,
        threads: hri_perception::DEFAULT_THREADS,
        face_refresh: 1,
        follow: None,
        face_model: hri_perception::FaceModel::Back,
    };

    /// Refuses zero threads and a zero face refresh, naming the flag.
    pub fn validate(&self) -> Result<()> {
        if self.threads == 0 {
            return Err(Error::invalid("--threads", "0; expected at least 1"));
        }
        if self.face_refresh == 0 {
            return Err(Error::invalid(
                "--face-refresh",
                "0; expected at least 1 (frames between a track's face searches)",
            ));
        }
        if self.follow == Some(0) {
            return Err(Error::invalid(
                "--follow",
                "0; expected off or at least 1 (frames between multi-person detections)",
            ));
        }
        Ok(())
    }

    /// The settings as reports name them: the precision, then each departure from
    /// [`Self::FULL`] (the face-search interval when it is not every frame, the detector's
    /// interval when people are followed on crops, the face model when it is not the back one).
    #[must_use]
    pub fn label(&self) -> String {
        let mut label = self.precision.name().to_owned();
        if self.face_refresh != 1 {
            label.push_str(&format!(", faces every {} frames", self.face_refresh));
        }
        if let Some(n) = self.follow {
            label.push_str(&format!(", followed on crops, detector every {n} frames"));
        }
        if self.face_model != hri_perception::FaceModel::Back {
            label.push_str(&format!(", {} face model", self.face_model));
        }
        label
    }

    /// The perception config, quantising the int8 networks into the cache first if they are
    /// asked for and missing.
    pub fn config(&self, progress: &ProgressBar) -> Result<PerceptionConfig> {
        self.validate()?;
        let base = config(self.precision, progress)?;
        let face_model = match self.face_model {
            hri_perception::FaceModel::Back => base.face_model.clone(),
            other => other.model_path(),
        };
        Ok(PerceptionConfig {
            runtime: hri_perception::RuntimeConfig {
                threads: self.threads,
                ..hri_perception::RuntimeConfig::default()
            },
            face_refresh: self.face_refresh,
            follow: self.follow.map(hri_perception::FollowConfig::every),
            face_model,
            ..base
        })
    }
}

/// Whether the quantised networks of `precision` are in the cache (fp32: always).
#[must_use]
pub fn is_cached(precision: Precision) -> bool {
    precision == Precision::Fp32 || quantized_models_dir().join(COMPLETE).is_file()
}

/// The perception config of `precision` with its networks in the cache, quantising them
/// first (about a minute of rendering and calibration) if they are not.
pub fn config(precision: Precision, progress: &ProgressBar) -> Result<PerceptionConfig> {
    if !is_cached(precision) {
        ensure(progress)?;
    }
    Ok(PerceptionConfig::default().with_precision(precision))
}

/// [`config`] with a spinner on stderr while the networks are quantised.
pub fn config_with_progress(precision: Precision) -> Result<PerceptionConfig> {
    if is_cached(precision) {
        return config(precision, &ProgressBar::hidden());
    }
    let bar = crate::progress::bar(0, "quantising the pose and face networks once");
    let result = config(precision, &bar);
    bar.finish_and_clear();
    result
}

/// Renders the calibration frames, runs the quantisation script and moves its output into
/// place. Concurrent first uses each work in a private folder; whichever lands first wins.
pub fn ensure(progress: &ProgressBar) -> Result<PathBuf> {
    let dir = quantized_models_dir();
    if dir.join(COMPLETE).is_file() {
        return Ok(dir);
    }
    // Locked while this process lives; a killed first use's folder goes at the next one.
    let partial = hri_intent::partial::Partial::folder(&dir)?;
    let work = partial.path();
    let frames_dir = work.join("calibration");
    crate::error::create_dir(&frames_dir)?;
    let frames = write_calibration_frames(&frames_dir, progress)?;
    progress.set_prefix("quantising (ONNX Runtime tools)");
    let out = work.join("models");
    run_quantize_script(&frames_dir, &out)?;
    crate::error::write(
        &out.join(COMPLETE),
        json!({ "calibration_frames": frames }).to_string(),
    )?;
    if let Some(parent) = dir.parent() {
        crate::error::create_dir(parent)?;
    }
    if std::fs::rename(&out, &dir).is_err() && !dir.join(COMPLETE).is_file() {
        return Err(Error::bad_file(
            &dir,
            "cannot move the quantised networks into place",
        ));
    }
    // Dropping `partial` removes the calibration frames.
    drop(partial);
    Ok(dir)
}

/// Every [`CALIBRATION_STRIDE`]th frame of variant 0 of each training script, as
/// `calib-NNNN.png` beside `calib-NNNN.regions.json` (the head regions the fp32 pipeline
/// searches for faces in). Returns the number of frames.
fn write_calibration_frames(dir: &Path, progress: &ProgressBar) -> Result<usize> {
    let assets = HumanAssets::load(&crate::paths::asset_dir())?;
    let cases = crate::running::cases::load_cases(
        &crate::paths::training_scenarios(),
        Some(CALIBRATION_VARIANTS),
        0,
    )?;
    let mut perception = Perception::new(&PerceptionConfig::default())?;
    progress.set_prefix("calibration frames (training scripts)");
    progress.set_length(crate::running::cases::total_frames(&cases));
    progress.set_position(0);
    let mut written = 0;
    let mut renderer = Some(hri_sim::Renderer::new()?);
    for case in &cases {
        let mut world = World::with_renderer(case, &assets, renderer.take())?;
        for frame_index in 0..world.frame_count() {
            if frame_index % CALIBRATION_STRIDE == CALIBRATION_STRIDE / 2 {
                let observation = world.observe()?;
                let image = observation.image.ok_or_else(|| {
                    Error::invalid("quantisation calibration", "the sim rendered no frame")
                })?;
                let frame = Frame::from_rgb(image.width, image.height, image.rgb)?;
                let heads: Vec<[f32; 3]> = perception
                    .process(&frame)?
                    .iter()
                    .filter_map(PersonObservation::head_region)
                    .collect();
                let stem = dir.join(format!("calib-{written:04}"));
                frame.write_png(&stem.with_extension("png"))?;
                crate::error::write(
                    &stem.with_extension("regions.json"),
                    json!({ "heads": heads }).to_string(),
                )?;
                written += 1;
            }
            world.advance_frame();
            progress.inc(1);
        }
        perception.reset();
        renderer = world.into_renderer();
    }
    Ok(written)
}

fn run_quantize_script(frames_dir: &Path, out: &Path) -> Result<()> {
    let python = crate::paths::cache_dir().join("runtime-venv/bin/python");
    let script = crate::paths::repository_file("scripts/quantize_models.py");
    let output = Command::new(&python)
        .arg(&script)
        .arg(frames_dir)
        .arg(hri_perception::default_models_dir())
        .arg(out)
        .output()
        .map_err(|e| Error::io(&python, "cannot run (run scripts/setup)", e))?;
    if !output.status.success() {
        let stderr = String::from_utf8_lossy(&output.stderr);
        let last = stderr.lines().rev().find(|l| !l.trim().is_empty());
        return Err(Error::invalid(
            script.display().to_string(),
            format!(
                "quantisation failed: {} (run scripts/setup: the runtime venv needs onnx)",
                last.unwrap_or("no output")
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_label_names_every_setting_that_departs_from_every_network_on_every_frame_and_zeroes_are_refused()
     {
        let full = PerceptionSettings::FULL;
        assert_eq!(full.label(), "fp32");
        let default = PerceptionSettings::default();
        assert_eq!(
            default,
            PerceptionSettings {
                face_refresh: 3,
                follow: Some(15),
                face_model: hri_perception::FaceModel::Front,
                ..full
            }
        );
        assert_eq!(
            default.label(),
            "fp32, faces every 3 frames, followed on crops, detector every 15 frames, front face model"
        );
        assert!(default.validate().is_ok());
        assert!(full.validate().is_ok());
        for bad in [
            PerceptionSettings {
                follow: Some(0),
                ..default
            },
            PerceptionSettings {
                face_refresh: 0,
                ..default
            },
            PerceptionSettings {
                threads: 0,
                ..default
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }
}
