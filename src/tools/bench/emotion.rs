//! `hri-bench bench emotion`: how the emotion network reads the rendered faces. Each of the
//! sim's seven expressions is rendered on people of varied bodies facing the camera at 1, 2 and
//! 3 m, and the full perception pipeline (pose, BlazeFace, mini-Xception) reads every frame;
//! the result is one 7 × 7 confusion matrix per distance (rows: the expression rendered,
//! columns: the network's top class), with the frames where no face was found counted apart.

use std::path::Path;

use hri_intent::features::EMOTIONS;
use hri_perception::{FaceStatus, Frame, Perception, PerceptionConfig};
use hri_sim::human::HumanAssets;
use indicatif::ProgressBar;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::running::cases::load_cases;

/// The sim's expression presets, as scenario files name them.
pub const EXPRESSIONS: [&str; 7] = [
    "neutral", "happy", "surprise", "sad", "angry", "fear", "disgust",
];

/// Where the arm's camera sits in the default pose, world m (its optical centre).
const CAMERA: [f64; 3] = [0.17, 0.0, 0.46];
/// Height of a standing person's eyes in the world frame, m (the floor is at −0.75).
const FACE_Z: f64 = 0.78;

/// What `bench emotion` measures.
#[derive(Debug, Clone)]
pub struct EmotionBenchOptions {
    /// Camera-to-face distances, m.
    pub distances: Vec<f64>,
    /// People (bodies, skins, a small turn of the head) per expression and distance.
    pub people: usize,
    /// Frames read per person, after the expression has ramped in.
    pub frames: usize,
    /// Seed of the bodies.
    pub seed: u64,
}

impl Default for EmotionBenchOptions {
    fn default() -> Self {
        Self {
            distances: vec![1.0, 2.0, 3.0],
            people: 6,
            frames: 8,
            seed: 1,
        }
    }
}

/// One distance's confusion matrix.
#[derive(Debug, Clone, Serialize)]
pub struct ConfusionMatrix {
    /// Camera to face, m.
    pub distance_m: f64,
    /// Rows: the rendered expressions ([`EXPRESSIONS`]).
    pub rendered: Vec<String>,
    /// Columns: the network's classes (DeepFace's order), then `no face`.
    pub read_as: Vec<String>,
    /// Frames per (rendered, read) pair.
    pub counts: Vec<Vec<usize>>,
    /// Per rendered expression: the share of its frames whose top class is that expression.
    pub recall: Vec<f64>,
}

/// The whole measurement.
#[derive(Debug, Clone, Serialize)]
pub struct EmotionBench {
    /// Frames read per cell row.
    pub frames_per_expression: usize,
    /// One matrix per distance.
    pub matrices: Vec<ConfusionMatrix>,
}

/// A scenario of one person at `distance` m from the camera, facing it, with `expression`.
fn scenario(expression: &str, distance: f64, person: usize, seed: u64) -> String {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(person as u64);
    let x = CAMERA[0] + distance;
    format!(
        "name = \"emotion-{expression}-{distance}-{person}\"\nseed = {seed}\nduration = 3.0\n\
         [camera]\nmount = \"fixed\"\nposition = [{cx}, {cy}, {cz}]\nlook_at = [{x}, 0.0, {fz}]\n\
         [[person]]\nbody = {{ gender = {g:.3}, age = {a:.3}, height = 0.5, weight = {w:.3}, skin = {skin}, shirt = {shirt}, hair = {hair} }}\n\
         start = {{ x = {x}, y = {y:.3}, heading = {h:.2} }}\n\
         [[person.action]]\nlook = {{ at = \"robot\" }}\n\
         [[person.action]]\nexpression = {{ name = \"{expression}\", intensity = 1.0, ramp = 0.2 }}\n\
         [[person.action]]\nidle = {{ duration = 3.0 }}\n",
        cx = CAMERA[0],
        cy = CAMERA[1],
        cz = CAMERA[2],
        fz = FACE_Z,
        g = rng.random_range(0.0..1.0),
        a = rng.random_range(0.3..0.7),
        w = rng.random_range(0.3..0.7),
        skin = rng.random_range(0..6u32),
        shirt = rng.random_range(0..8u32),
        hair = rng.random_range(0..5u32),
        y = rng.random_range(-0.05..0.05),
        h = 180.0 + rng.random_range(-10.0..10.0),
    )
}

/// The network's reading of one frame's person: a class index, or [`EMOTIONS`]`.len()` for no
/// face (the largest person; none in view counts as no face).
fn read(perception: &mut Perception, frame: &Frame) -> Result<usize> {
    let people = perception.process(frame)?;
    let Some(person) = people
        .iter()
        .max_by(|a, b| (a.bbox[2] * a.bbox[3]).total_cmp(&(b.bbox[2] * b.bbox[3])))
    else {
        return Ok(EMOTIONS.len());
    };
    if person.face_status != FaceStatus::Found {
        return Ok(EMOTIONS.len());
    }
    Ok(person
        .emotion
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map_or(EMOTIONS.len(), |(i, _)| i))
}

/// Renders and reads every expression at every distance (`scratch` holds the scenario files).
pub fn run(
    options: &EmotionBenchOptions,
    assets: &HumanAssets,
    config: &PerceptionConfig,
    scratch: &Path,
    progress: &ProgressBar,
) -> Result<EmotionBench> {
    if options.people == 0 || options.frames == 0 || options.distances.is_empty() {
        return Err(Error::invalid(
            "bench emotion",
            "expected at least one distance, person and frame",
        ));
    }
    crate::error::create_dir(scratch)?;
    let mut perception = Perception::new(config)?;
    let mut renderer = Some(hri_sim::Renderer::new()?);
    let mut matrices = Vec::new();
    for &distance in &options.distances {
        let mut counts = vec![vec![0usize; EMOTIONS.len() + 1]; EXPRESSIONS.len()];
        for (row, expression) in EXPRESSIONS.iter().enumerate() {
            for person in 0..options.people {
                let file = scratch.join(format!("emotion-{row}-{person}.toml"));
                crate::error::write(&file, scenario(expression, distance, person, options.seed))?;
                let case = load_cases(&file, Some(1), 0)?
                    .into_iter()
                    .next()
                    .ok_or_else(|| Error::bad_file(&file, "no case"))?;
                let mut world = hri_sim::World::with_renderer(&case, assets, renderer.take())?;
                perception.reset();
                // 0.6 s for the look and the expression to settle, then the frames read.
                let settle = 9;
                for k in 0..settle + options.frames {
                    let observation = world.observe()?;
                    if k >= settle {
                        let image = observation
                            .image
                            .ok_or_else(|| Error::node("bench", "the world did not render"))?;
                        let frame = Frame::from_rgb(image.width, image.height, image.rgb)?;
                        counts[row][read(&mut perception, &frame)?] += 1;
                    }
                    world.advance_frame();
                }
                renderer = world.into_renderer();
                progress.inc(1);
            }
        }
        #[allow(clippy::cast_precision_loss)] // frame counts
        let recall = EXPRESSIONS
            .iter()
            .enumerate()
            .map(|(row, expression)| {
                let column = EMOTIONS.iter().position(|e| e == expression).unwrap_or(0);
                let total: usize = counts[row].iter().sum();
                counts[row][column] as f64 / total.max(1) as f64
            })
            .collect();
        matrices.push(ConfusionMatrix {
            distance_m: distance,
            rendered: EXPRESSIONS.iter().map(|e| (*e).to_owned()).collect(),
            read_as: EMOTIONS
                .iter()
                .map(|e| (*e).to_owned())
                .chain(["no face".to_owned()])
                .collect(),
            counts,
            recall,
        });
    }
    Ok(EmotionBench {
        frames_per_expression: options.people * options.frames,
        matrices,
    })
}

/// Cases `run` renders (for a progress bar).
#[must_use]
pub fn case_count(options: &EmotionBenchOptions) -> u64 {
    (options.distances.len() * EXPRESSIONS.len() * options.people) as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_rendered_expression_is_a_class_of_the_network() {
        for expression in EXPRESSIONS {
            assert!(EMOTIONS.contains(&expression), "{expression}");
        }
    }

    #[test]
    fn the_scenario_puts_the_face_at_the_distance() {
        let dir = std::env::temp_dir().join(format!("hri-emotion-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
        let file = dir.join("e.toml");
        std::fs::write(&file, scenario("happy", 2.0, 3, 1)).unwrap_or_else(|e| panic!("{e}"));
        let cases = load_cases(&file, None, 0).unwrap_or_else(|e| panic!("{e}"));
        let x = cases[0].people[0].start[0];
        assert!((x - CAMERA[0] - 2.0).abs() < 1e-9, "{x}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
