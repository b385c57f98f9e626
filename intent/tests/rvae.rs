//! MINT-RVAE: it learns, is seeded, saves and loads exactly, generates valid windows and
//! rebalances a skewed set.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use hri_intent::data::{FrameRow, group_tracks};
use hri_intent::features::{EMOTION_DIM, FEATURE_DIM, KEYPOINTS, POSE_DIM};
use hri_intent::rvae::{
    RvaeConfig, RvaeEngine, RvaeTrainOptions, SampleClass, TrainedRvae, train_rvae,
    train_rvae_on_threads, window_is_positive,
};
use hri_intent::{IntentError, Normalizer, Window, windows};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Smoothly moving skeletons whose label switches on late in a third of the tracks, so that
/// positive windows are the minority.
fn rows(tracks: usize, frames: usize, seed: u64) -> Vec<FrameRow> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    for t in 0..tracks {
        let onset = if t % 3 == 0 { frames - 12 } else { frames + 1 };
        let phase: f32 = rng.random_range(0.0..6.0);
        for f in 0..frames {
            let mut features = [0.0f32; FEATURE_DIM];
            for k in 0..KEYPOINTS {
                let s = (phase + 0.2 * f as f32 + k as f32).sin();
                features[3 * k] = 0.5 + 0.1 * s + rng.random_range(-0.01..0.01);
                features[3 * k + 1] = k as f32 / 17.0 + 0.05 * s;
                features[3 * k + 2] = rng.random_range(0.6..1.0);
            }
            let happy = if f >= onset { 0.7 } else { 0.1 };
            for e in 0..EMOTION_DIM {
                features[POSE_DIM + e] = (1.0 - happy) / 6.0;
            }
            features[POSE_DIM + 3] = happy;
            out.push(FrameRow {
                sequence: format!("s{t}"),
                environment: "synthetic".into(),
                track: 0,
                frame: f as u32,
                time: f as f64 / 15.0,
                features,
                label: u8::from(f >= onset),
            });
        }
    }
    out
}

fn small() -> RvaeConfig {
    RvaeConfig {
        mlp: vec![32, 16],
        encoder_hidden: 16,
        latent: 8,
        decoder_hidden: 24,
        projection: 16,
        output_hidden: 32,
        ..RvaeConfig::default()
    }
}

fn data() -> (Normalizer, Vec<Window>) {
    let rows = rows(12, 30, 3);
    let normalizer = Normalizer::fit(&rows).unwrap();
    let w = windows(&group_tracks(&rows), 15, &normalizer);
    (normalizer, w)
}

fn options(epochs: usize) -> RvaeTrainOptions {
    let mut options = RvaeTrainOptions {
        epochs,
        batch: 32,
        learning_rate: 3e-3,
        ..RvaeTrainOptions::default()
    };
    options.loss.warmup_epochs = 10.0;
    options
}

/// Both engines (the hand-written pass, the default, and burn's autodiff) learn.
#[test]
fn loss_decreases_and_the_schedules_run() {
    for engine in [RvaeEngine::Backprop, RvaeEngine::Autodiff] {
        loss_decreases_with(engine);
    }
}

fn loss_decreases_with(engine: RvaeEngine) {
    let (normalizer, w) = data();
    let options = RvaeTrainOptions {
        engine,
        ..options(12)
    };
    let model = train_rvae(&small(), normalizer, &w, &options, |_, _| {}).unwrap();
    assert_eq!(model.training.options.engine, engine);
    let epochs = &model.training.epochs;
    assert_eq!(epochs.len(), 12);
    assert!(
        epochs[11].pose < epochs[0].pose * 0.8,
        "{engine:?}: pose loss {} → {}",
        epochs[0].pose,
        epochs[11].pose
    );
    assert!(epochs[11].emotion < epochs[0].emotion);
    assert_eq!(epochs[0].teacher_forcing, 1.0);
    assert_eq!(epochs[11].teacher_forcing, 0.0);
    assert_eq!(epochs[0].beta, 0.0);
    assert!(epochs[11].beta > 0.8 * 0.9);
    // The free-bits floor: 8 latents × 0.1.
    assert!(epochs.iter().all(|e| e.kl >= 0.8 - 1e-4), "{epochs:?}");
}

/// Model files written before the engine option hold no `engine`: they were trained through
/// burn's autodiff and read as such.
#[test]
fn options_without_an_engine_read_as_autodiff() {
    let mut json = serde_json::to_value(RvaeTrainOptions::default()).unwrap();
    assert_eq!(json["engine"], "backprop");
    json.as_object_mut().unwrap().remove("engine");
    let options: RvaeTrainOptions = serde_json::from_value(json).unwrap();
    assert_eq!(options.engine, RvaeEngine::Autodiff);
}

/// A stride keeps the windows that start on its multiples, which is training on exactly those
/// windows; files written before the option read as stride 1, and stride 0 is refused.
#[test]
fn a_stride_trains_on_every_nth_window_of_each_track() {
    let (normalizer, w) = data();
    // 12 tracks of 30 frames: 16 windows each, starting at 0..=15; stride 15 keeps 0 and 15.
    assert_eq!(w.len(), 12 * 16);
    let chunked = RvaeTrainOptions {
        stride: 15,
        ..options(2)
    };
    let strided = train_rvae(&small(), normalizer.clone(), &w, &chunked, |_, _| {}).unwrap();
    assert_eq!(strided.training.windows, 12 * 2);
    assert_eq!(strided.training.options.stride, 15);
    let chosen: Vec<Window> = w
        .iter()
        .filter(|x| x.start.is_multiple_of(15))
        .cloned()
        .collect();
    let direct = train_rvae(
        &small(),
        normalizer.clone(),
        &chosen,
        &options(2),
        |_, _| {},
    )
    .unwrap();
    assert_eq!(strided.training.epochs, direct.training.epochs);
    let every = train_rvae(&small(), normalizer.clone(), &w, &options(2), |_, _| {}).unwrap();
    assert_eq!(every.training.windows, 12 * 16);
    assert_ne!(every.training.epochs, strided.training.epochs);

    let mut json = serde_json::to_value(RvaeTrainOptions::default()).unwrap();
    assert_eq!(json["stride"], 1);
    json.as_object_mut().unwrap().remove("stride");
    let old: RvaeTrainOptions = serde_json::from_value(json).unwrap();
    assert_eq!(old.stride, 1);

    let zero = RvaeTrainOptions {
        stride: 0,
        ..options(2)
    };
    let error = train_rvae(&small(), normalizer, &w, &zero, |_, _| {}).unwrap_err();
    assert!(
        matches!(error, IntentError::InvalidArgument { .. })
            && error.to_string().contains("stride"),
        "{error}"
    );
}

#[test]
fn same_seed_same_model_and_save_load_is_exact() {
    let (normalizer, w) = data();
    let a = train_rvae(&small(), normalizer.clone(), &w, &options(2), |_, _| {}).unwrap();
    let b = train_rvae(&small(), normalizer.clone(), &w, &options(2), |_, _| {}).unwrap();
    assert_eq!(a.training.epochs, b.training.epochs);
    let samples_a = a.sample(5, SampleClass::Any, 11).unwrap();
    assert_eq!(samples_a, b.sample(5, SampleClass::Any, 11).unwrap());
    let mut other = options(2);
    other.seed = 43;
    let c = train_rvae(&small(), normalizer, &w, &other, |_, _| {}).unwrap();
    assert_ne!(a.training.epochs, c.training.epochs);

    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("rvae-model");
    a.save(&dir).unwrap();
    let loaded = TrainedRvae::load(&dir).unwrap();
    assert_eq!(loaded.config, a.config);
    assert_eq!(loaded.sample(5, SampleClass::Any, 11).unwrap(), samples_a);
}

/// With a helper thread the hand-written pass splits its products and GRU steps by rows; each
/// value is computed as on one thread, so the losses and the weights are the same bits.
#[test]
fn a_helper_thread_changes_no_bit() {
    let (normalizer, w) = data();
    let options = RvaeTrainOptions {
        batch: 64,
        ..options(2)
    };
    let config = RvaeConfig::default();
    let train = |threads| {
        train_rvae_on_threads(
            &config,
            normalizer.clone(),
            &w,
            &options,
            threads,
            |_, _| {},
        )
        .unwrap()
    };
    let (one, two) = (train(1), train(2));
    assert_eq!(one.training.epochs, two.training.epochs);
    assert_eq!(
        one.sample(8, SampleClass::Any, 3).unwrap(),
        two.sample(8, SampleClass::Any, 3).unwrap()
    );
}

#[test]
fn samples_are_valid_windows_and_augmentation_rebalances() {
    let (normalizer, w) = data();
    let model = train_rvae(&small(), normalizer, &w, &options(6), |_, _| {}).unwrap();
    let samples = model.sample(40, SampleClass::Intent, 5).unwrap();
    assert_eq!(samples.len(), 40);
    for s in &samples {
        assert_eq!(s.features.len(), 15);
        assert_eq!(s.labels.len(), 15);
        for f in &s.features {
            assert!(f.iter().all(|v| v.is_finite()));
            let emotions: f32 = f[POSE_DIM..].iter().sum();
            assert!((emotions - 1.0).abs() < 1e-3, "emotion sum {emotions}");
            assert!((0..KEYPOINTS).all(|k| (0.0..=1.0).contains(&f[3 * k + 2])));
        }
    }
    let positive = w.iter().filter(|x| window_is_positive(x)).count();
    assert!(positive * 2 < w.len(), "the fixture must be imbalanced");
    let (augmented, report) = model.augment(&w, &model.normalizer, 1.0, 9).unwrap();
    assert_eq!(report.real_positive, positive);
    assert!(report.minority_positive);
    assert_eq!(augmented.len(), w.len() + report.added);
    assert_eq!(&augmented[..w.len()], w.as_slice());
    assert!(
        augmented[w.len()..].iter().all(window_is_positive),
        "only minority windows are added"
    );
    if report.ratio_after < 1.0 {
        // Short only when generation kept missing the class, which the report must show.
        assert!(report.generated > report.added);
    }
    assert!(model.augment(&w, &model.normalizer, 0.0, 9).is_err());
}

#[test]
fn bad_model_folders_are_named() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("rvae-bad");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    match TrainedRvae::load(&dir) {
        Err(IntentError::Io { path, .. }) => assert!(path.ends_with("mint-rvae.json")),
        other => panic!("{other:?}"),
    }
    std::fs::write(dir.join("mint-rvae.json"), "{\"format\": 3}").unwrap();
    let err = TrainedRvae::load(&dir).unwrap_err().to_string();
    assert!(err.contains("mint-rvae.json:1"), "{err}");
}
