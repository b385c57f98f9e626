//! The backbones: they learn, save/load exactly, are seeded, and stream like they predict.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use hri_intent::data::{FrameRow, group_tracks};
use hri_intent::features::{FEATURE_DIM, InputVariant};
use hri_intent::{
    Architecture, GruEngine, IntentStream, ModelConfig, Normalizer, TrainOptions, TrainedModel,
    Window, train, windows,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Tracks whose label switches on when the nose x coordinate rises above 0.5 (a learnable
/// per-frame rule), with noise on every feature.
fn synthetic_rows(tracks: usize, frames: usize, seed: u64) -> Vec<FrameRow> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut rows = Vec::new();
    for t in 0..tracks {
        let onset = rng.random_range(5..frames - 5);
        for f in 0..frames {
            let mut features = [0.0f32; FEATURE_DIM];
            for v in &mut features {
                *v = rng.random_range(0.0..1.0);
            }
            let positive = f >= onset;
            features[0] = if positive {
                rng.random_range(0.6..1.0)
            } else {
                rng.random_range(0.0..0.4)
            };
            rows.push(FrameRow {
                sequence: format!("s{t}"),
                environment: "synthetic".into(),
                track: 0,
                frame: f as u32,
                time: f as f64 / 15.0,
                features,
                label: u8::from(positive),
            });
        }
    }
    rows
}

fn small(architecture: Architecture) -> ModelConfig {
    ModelConfig {
        hidden: 16,
        ..ModelConfig::paper(architecture, InputVariant::Multimodal)
    }
}

fn dataset() -> (Normalizer, Vec<Window>) {
    let rows = synthetic_rows(12, 30, 1);
    let normalizer = Normalizer::fit(&rows).unwrap();
    let tracks = group_tracks(&rows);
    let w = windows(&tracks, 15, &normalizer);
    (normalizer, w)
}

fn options(epochs: usize) -> TrainOptions {
    TrainOptions {
        epochs,
        batch: 32,
        learning_rate: 1e-2,
        ..TrainOptions::default()
    }
}

#[test]
fn every_backbone_learns_the_rule() {
    let (normalizer, w) = dataset();
    for (architecture, gru_engine) in [
        (Architecture::Gru, GruEngine::Burn),
        (Architecture::Gru, GruEngine::Backprop),
        (Architecture::Lstm, GruEngine::Burn),
        (Architecture::Transformer, GruEngine::Burn),
    ] {
        let model = train(
            &small(architecture),
            normalizer.clone(),
            &w,
            &TrainOptions {
                gru_engine,
                ..options(8)
            },
            |_, _| {},
        )
        .unwrap();
        let losses = &model.training.epoch_losses;
        assert!(
            losses.last().unwrap() < &(losses[0] * 0.7),
            "{architecture:?}: losses {losses:?}"
        );
        // And the predictions separate the classes.
        let features: Vec<&[[f32; FEATURE_DIM]]> =
            w.iter().map(|x| x.features.as_slice()).collect();
        let probabilities = model.predict_normalised(&features).unwrap();
        let (mut correct, mut total) = (0, 0);
        for (window, p) in w.iter().zip(&probabilities) {
            for (label, prob) in window.labels.iter().zip(p) {
                correct += usize::from((*prob >= 0.5) == (*label == 1));
                total += 1;
            }
        }
        assert!(
            correct as f64 > 0.85 * total as f64,
            "{architecture:?}: {correct}/{total}"
        );
    }
}

/// The GRU trained on its hand-written pass: seeded, and its folder (burn's tensor names) loads
/// into burn's GRU with the same probabilities to rounding.
#[test]
fn the_hand_written_gru_is_seeded_and_its_folder_loads_on_burn() {
    let (normalizer, w) = dataset();
    let config = small(Architecture::Gru);
    let hand = TrainOptions {
        gru_engine: GruEngine::Backprop,
        ..options(2)
    };
    let a = train(&config, normalizer.clone(), &w, &hand, |_, _| {}).unwrap();
    let b = train(&config, normalizer, &w, &hand, |_, _| {}).unwrap();
    assert_eq!(a.training.epoch_losses, b.training.epoch_losses);
    let features: Vec<&[[f32; FEATURE_DIM]]> =
        w.iter().take(5).map(|x| x.features.as_slice()).collect();
    let pa = a.predict_normalised(&features).unwrap();
    assert_eq!(pa, b.predict_normalised(&features).unwrap());
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("gru-backprop-model");
    a.save(&dir).unwrap();
    let loaded = TrainedModel::load(&dir).unwrap();
    assert_eq!(loaded.training.options.gru_engine, GruEngine::Backprop);
    for (x, y) in pa.iter().flatten().zip(
        loaded
            .predict_normalised(&features)
            .unwrap()
            .iter()
            .flatten(),
    ) {
        assert!((x - y).abs() < 1e-5, "{x} vs {y} after loading");
    }
}

#[test]
fn same_seed_same_weights_and_save_load_is_exact() {
    let (normalizer, w) = dataset();
    let config = small(Architecture::Gru);
    let a = train(&config, normalizer.clone(), &w, &options(2), |_, _| {}).unwrap();
    let b = train(&config, normalizer.clone(), &w, &options(2), |_, _| {}).unwrap();
    assert_eq!(a.training.epoch_losses, b.training.epoch_losses);
    let features: Vec<&[[f32; FEATURE_DIM]]> =
        w.iter().take(5).map(|x| x.features.as_slice()).collect();
    let pa = a.predict_normalised(&features).unwrap();
    assert_eq!(pa, b.predict_normalised(&features).unwrap());
    let other = train(
        &config,
        normalizer,
        &w,
        &TrainOptions {
            seed: 7,
            ..options(2)
        },
        |_, _| {},
    )
    .unwrap();
    assert_ne!(
        pa,
        other.predict_normalised(&features).unwrap(),
        "the seed matters"
    );

    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("gru-model");
    a.save(&dir).unwrap();
    let loaded = TrainedModel::load(&dir).unwrap();
    assert_eq!(loaded.config, a.config);
    assert_eq!(loaded.normalizer, a.normalizer);
    assert_eq!(loaded.predict_normalised(&features).unwrap(), pa);
    // A model of another architecture in the same folder is refused, not silently mixed.
    std::fs::write(
        dir.join("intent-model.json"),
        std::fs::read_to_string(dir.join("intent-model.json"))
            .unwrap()
            .replace("\"gru\"", "\"lstm\""),
    )
    .unwrap();
    assert!(TrainedModel::load(&dir).is_err());
    assert!(TrainedModel::load(std::path::Path::new("/nonexistent/model")).is_err());
}

#[test]
fn streaming_matches_window_prediction() {
    let rows = synthetic_rows(1, 25, 3);
    let normalizer = Normalizer::fit(&rows).unwrap();
    let tracks = group_tracks(&rows);
    let w = windows(&tracks, 15, &normalizer);
    let model = train(
        &small(Architecture::Transformer),
        normalizer,
        &w,
        &options(1),
        |_, _| {},
    )
    .unwrap();
    let mut stream = IntentStream::new(&model);
    let mut streamed = Vec::new();
    for row in &rows {
        streamed.push(stream.push(&model, &row.features).unwrap());
    }
    assert_eq!(stream.len(), 15);
    // Frame 20's streamed value is the last output of the window ending at frame 20.
    let window = &w[20 - 14];
    let batch = model
        .predict_normalised(&[window.features.as_slice()])
        .unwrap();
    assert!((batch[0][14] - streamed[20]).abs() < 1e-6);
    // The batched track evaluation gives every frame its streamed value, short prefixes too.
    let features: Vec<[f32; FEATURE_DIM]> = rows.iter().map(|r| r.features).collect();
    let batched = model.track_probabilities(&features).unwrap();
    assert_eq!(batched.len(), streamed.len());
    for (b, s) in batched.iter().zip(&streamed) {
        assert!((b - f64::from(*s)).abs() < 1e-5, "{b} vs {s}");
    }
    assert!(
        model
            .predict_normalised(&[&window.features[..3], &window.features[..4]])
            .is_err()
    );
}

#[test]
fn paper_sizes_build_and_run() {
    for (architecture, input, hidden) in [
        (Architecture::Gru, InputVariant::Pose, 256),
        (Architecture::Lstm, InputVariant::Emotion, 16),
        (Architecture::Gru, InputVariant::Multimodal, 96),
        (Architecture::Transformer, InputVariant::Multimodal, 256),
    ] {
        let config = ModelConfig::paper(architecture, input);
        assert_eq!(config.hidden, hidden);
        config.validate().unwrap();
    }
    assert!(
        ModelConfig {
            heads: 3,
            ..ModelConfig::paper(Architecture::Transformer, InputVariant::Multimodal)
        }
        .validate()
        .is_err()
    );
}
