//! Feature rows from scenario cases, for training and tuning.
//!
//! Two sources: the **oracle** (the sim's truth keypoints plus noise, no rendering or
//! perception; [`oracle_samples`] is the one oracle loop, used by `dataset --oracle` and
//! `tune --oracle`) and **full perception** runs ([`perception_rows`]: every frame's tracks
//! matched to a scripted person by the scorer, with that person's label).

use hri_intent::data::FrameRow;
use hri_intent::features::{EMOTION_DIM, EMOTIONS, FEATURE_DIM, POSE_DIM, pose_features};
use hri_perception::NO_FACE_EMOTION;
use hri_scenarios::Case;
use hri_sim::human::HumanAssets;
use hri_sim::{Observation, World};
use indicatif::ProgressBar;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::{Error, Result};
use crate::running::suite::{SuiteOptions, run_suite};

/// The default keypoint noise of oracle features, as a fraction of the box height.
pub const DEFAULT_ORACLE_NOISE: f64 = 0.01;

/// Oracle features of one truth person: keypoints with Gaussian pixel noise (σ = `noise` × box
/// height); confidence where visible falls with the person's size in pixels the way MoveNet's
/// did on rendered people (about 0.45 at 100 px tall, 0.8 from 300 px; ± 0.1), 0.05 elsewhere;
/// emotion from the scripted expression when the face is visible (blended with neutral by
/// intensity, plus noise), otherwise the no-face vector. `None` when the person has no box
/// (out of view).
pub fn oracle_features(
    truth: &hri_sim::PersonTruth,
    noise: f64,
    rng: &mut ChaCha8Rng,
) -> Option<[f32; FEATURE_DIM]> {
    let bbox = truth.bbox?;
    let sigma = noise * bbox[3];
    let gauss = |rng: &mut ChaCha8Rng| {
        let u1: f64 = rng.random_range(f64::EPSILON..1.0);
        let u2: f64 = rng.random();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    };
    let mut keypoints = [[0.0f32; 3]; 17];
    for (k, point) in truth.keypoints.iter().enumerate().take(17) {
        let visible = point[2] >= 2.0;
        let base = (0.28 + 0.0017 * bbox[3]).clamp(0.3, 0.8);
        let confidence = if visible {
            (base + 0.1 * gauss(rng)).clamp(0.1, 1.0)
        } else {
            0.05
        };
        keypoints[k] = [
            (point[0] + sigma * gauss(rng)) as f32,
            (point[1] + sigma * gauss(rng)) as f32,
            confidence as f32,
        ];
    }
    let mut features = [0.0f32; FEATURE_DIM];
    features[..POSE_DIM].copy_from_slice(&pose_features(&keypoints, bbox.map(|v| v as f32)));
    let emotion: [f32; EMOTION_DIM] = if truth.face_box.is_some() {
        let mut e = [0.02f32; EMOTION_DIM];
        e[6] = 0.7;
        if let Some((name, intensity)) = &truth.expression
            && let Some(i) = EMOTIONS.iter().position(|n| n == name)
        {
            let w = (*intensity as f32).clamp(0.0, 1.0) * 0.8;
            e[i] += w;
            e[6] -= w.min(0.6);
        }
        for v in &mut e {
            *v = (*v + 0.05 * gauss(rng) as f32).max(0.001);
        }
        let sum: f32 = e.iter().sum();
        e.map(|v| v / sum)
    } else {
        NO_FACE_EMOTION
    };
    features[POSE_DIM..].copy_from_slice(&emotion);
    Some(features)
}

/// One person in one oracle frame.
#[derive(Debug, Clone)]
pub struct OracleSample {
    /// Index of the case in the list given.
    pub case: usize,
    /// Frame index.
    pub frame: u64,
    /// Sim time, s.
    pub time: f64,
    /// Person id.
    pub person: u32,
    /// Truth label.
    pub label: u8,
    /// Oracle features, `None` when the person is out of view.
    pub features: Option<[f32; FEATURE_DIM]>,
    /// The person's truth box, px.
    pub bbox: Option<[f64; 4]>,
}

/// The one oracle loop: every case's frames without rendering, each person still in the scene
/// with their oracle features (noise `noise`, seeded by the case), handed to `visit` in order.
pub fn oracle_samples(
    cases: &[Case],
    noise: f64,
    progress: &ProgressBar,
    mut visit: impl FnMut(&OracleSample) -> Result<()>,
) -> Result<()> {
    oracle_frames(cases, noise, progress, |case, observation, features| {
        for (person, features) in observation.truth.iter().zip(features) {
            visit(&OracleSample {
                case,
                frame: observation.frame,
                time: observation.time,
                person: person.id,
                label: person.label,
                features: *features,
                bbox: person.truth.bbox,
            })?;
        }
        Ok(())
    })
}

/// [`oracle_samples`] a frame at a time: the case's index, the frame's observation (its truth
/// people in order) and each of those people's oracle features, every frame of every case,
/// those with nobody in the scene included. The camera stays where the case starts it.
pub fn oracle_frames(
    cases: &[Case],
    noise: f64,
    progress: &ProgressBar,
    mut visit: impl FnMut(usize, &Observation, &[Option<[f32; FEATURE_DIM]>]) -> Result<()>,
) -> Result<()> {
    oracle_frames_steering(cases, noise, progress, |case, observation, _, features| {
        visit(case, observation, features).map(|()| None)
    })
}

/// [`oracle_frames`] with the world in hand: `visit` may return joint targets, which the arm
/// is commanded to before the next frame (so the camera on it moves as in a full run).
pub fn oracle_frames_steering(
    cases: &[Case],
    noise: f64,
    progress: &ProgressBar,
    mut visit: impl FnMut(
        usize,
        &Observation,
        &World,
        &[Option<[f32; FEATURE_DIM]>],
    ) -> Result<Option<Vec<f64>>>,
) -> Result<()> {
    if !(0.0..=0.5).contains(&noise) {
        return Err(Error::invalid(
            "--noise",
            format!("{noise}; expected 0–0.5 (fraction of the box height)"),
        ));
    }
    let assets = HumanAssets::load(&crate::paths::asset_dir())?;
    for (index, case) in cases.iter().enumerate() {
        progress.set_message(case.name.clone());
        let mut world = World::new(case, &assets, false)?;
        let mut rng = ChaCha8Rng::seed_from_u64(case.seed ^ 0x0a11_ce5e);
        for _ in 0..world.frame_count() {
            let observation = world.observe()?;
            let features: Vec<_> = observation
                .truth
                .iter()
                .map(|person| oracle_features(&person.truth, noise, &mut rng))
                .collect();
            if let Some(targets) = visit(index, &observation, &world, &features)? {
                world.command_arm(&targets)?;
            }
            world.advance_frame();
            progress.inc(1);
        }
    }
    Ok(())
}

/// The environment a case's rows belong to: the name of its suite folder.
#[must_use]
pub fn environment_of(case: &Case) -> String {
    case.source
        .parent()
        .and_then(|p| p.file_name())
        .map_or_else(
            || "unknown".to_owned(),
            |n| n.to_string_lossy().into_owned(),
        )
}

/// Oracle rows of every person in view in every frame of `cases`.
pub fn oracle_rows(cases: &[Case], noise: f64, progress: &ProgressBar) -> Result<Vec<FrameRow>> {
    let environments: Vec<String> = cases.iter().map(environment_of).collect();
    let mut rows = Vec::new();
    oracle_samples(cases, noise, progress, |sample| {
        if let Some(features) = sample.features {
            rows.push(FrameRow {
                sequence: cases[sample.case].name.clone(),
                environment: environments[sample.case].clone(),
                track: sample.person,
                frame: sample.frame as u32,
                time: sample.time,
                features,
                label: sample.label,
            });
        }
        Ok(())
    })?;
    Ok(rows)
}

/// Rows from full perception runs of `cases` (the arm reacting to `options.model`): every
/// frame's tracks matched to a scripted person, with that person's label.
pub fn perception_rows(
    cases: &[Case],
    options: &SuiteOptions,
    progress: &ProgressBar,
) -> Result<Vec<FrameRow>> {
    let options = SuiteOptions {
        keep_rows: true,
        ..options.clone()
    };
    let run = run_suite("dataset", cases, &options, progress)?;
    let mut rows = Vec::new();
    for (scenario, case) in run.report.scenarios.iter().zip(cases) {
        let environment = environment_of(case);
        for (person, frame, time, features, label) in &scenario.rows {
            rows.push(FrameRow {
                sequence: scenario.name.clone(),
                environment: environment.clone(),
                track: *person,
                frame: *frame as u32,
                time: *time,
                features: *features,
                label: *label,
            });
        }
    }
    Ok(rows)
}
