//! Metrics and decisions on constructed cases, hand-computed values and scikit-learn.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use hri_intent::metrics::{
    Confusion, SequenceRule, auroc, frame_metrics, roc_curve, run_score, sequence_windows,
};
use hri_intent::{DetectorConfig, OnlineDetector};

#[test]
fn auroc_by_hand_including_ties() {
    // Positives 0.8, 0.4; negatives 0.4, 0.1. Pairs: (0.8>0.4) 1, (0.8>0.1) 1, (0.4=0.4) ½,
    // (0.4>0.1) 1 → 3.5 / 4.
    let value = auroc(&[1, 1, 0, 0], &[0.8, 0.4, 0.4, 0.1]).unwrap();
    assert!((value - 0.875).abs() < 1e-15);
    // All tied: ½.
    assert_eq!(auroc(&[1, 0, 1, 0], &[0.3; 4]).unwrap(), 0.5);
    // Perfect and inverted.
    assert_eq!(auroc(&[0, 0, 1], &[0.1, 0.2, 0.9]).unwrap(), 1.0);
    assert_eq!(auroc(&[1, 1, 0], &[0.1, 0.2, 0.9]).unwrap(), 0.0);
    // One class only is an error, as in scikit-learn.
    assert!(auroc(&[1, 1], &[0.1, 0.2]).is_err());
    assert!(auroc(&[1, 0], &[f64::NAN, 0.2]).is_err());
    assert!(auroc(&[1, 0], &[0.3]).is_err());
}

#[test]
fn roc_curve_steps_through_tied_thresholds() {
    let points = roc_curve(&[1, 1, 0, 0], &[0.8, 0.4, 0.4, 0.1]).unwrap();
    let rates: Vec<(f64, f64)> = points.iter().map(|p| (p.0, p.1)).collect();
    assert_eq!(rates, [(0.0, 0.0), (0.0, 0.5), (0.5, 1.0), (1.0, 1.0)]);
    // Trapezoids under those points give the AUROC again.
    let area: f64 = points
        .windows(2)
        .map(|w| (w[1].0 - w[0].0) * (w[1].1 + w[0].1) / 2.0)
        .sum();
    assert!((area - 0.875).abs() < 1e-15);
}

#[test]
fn macro_f1_and_balanced_accuracy_by_hand() {
    // tp 2, fn 1, fp 1, tn 4.
    let labels = [1, 1, 1, 0, 0, 0, 0, 0];
    let predictions = [true, true, false, true, false, false, false, false];
    let c = Confusion::new(&labels, &predictions).unwrap();
    assert_eq!((c.tp, c.fn_, c.fp, c.tn), (2, 1, 1, 4));
    // F1(1) = 4/6, F1(0) = 8/10 → macro 0.7333…; BA = (2/3 + 4/5) / 2.
    assert!((c.macro_f1() - (4.0 / 6.0 + 0.8) / 2.0).abs() < 1e-15);
    assert!((c.balanced_accuracy() - (2.0 / 3.0 + 0.8) / 2.0).abs() < 1e-15);
}

#[test]
fn agrees_with_scikit_learn_on_random_data() {
    let text = std::fs::read_to_string(format!(
        "{}/tests/fixtures/sklearn_reference.json",
        std::env::var("CARGO_MANIFEST_DIR")
            .expect("cargo sets CARGO_MANIFEST_DIR when it runs a test")
    ))
    .unwrap();
    let reference: serde_json::Value = serde_json::from_str(&text).unwrap();
    let cases = reference["cases"].as_array().unwrap();
    assert!(cases.len() >= 5);
    for (i, case) in cases.iter().enumerate() {
        let labels: Vec<u8> = case["labels"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap() as u8)
            .collect();
        let scores: Vec<f64> = case["scores"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let tau = case["tau"].as_f64().unwrap();
        let ours = frame_metrics(&labels, &scores, tau).unwrap();
        for (name, value) in [
            ("auroc", ours.auroc),
            ("macro_f1", ours.macro_f1),
            ("balanced_accuracy", ours.balanced_accuracy),
        ] {
            let expected = case[name].as_f64().unwrap();
            assert!(
                (value - expected).abs() < 1e-12,
                "case {i} {name}: ours {value}, scikit-learn {expected}"
            );
        }
    }
}

#[test]
fn sequence_rule_on_constructed_windows() {
    let rule = SequenceRule::default();
    assert_eq!(
        (rule.window, rule.min_positive_frames, rule.k_run),
        (15, 7, 7)
    );
    // Onset at frame 10 of 30: window starting at s has max(0, min(15, s + 15 − 10)) positives,
    // so windows from s = 2 on are truly positive (7 positives).
    let labels: Vec<u8> = (0..30).map(|f| u8::from(f >= 10)).collect();
    // Probability 0.9 from frame 12 on: a run of 7 frames ≥ τ fits in windows starting at
    // s ≥ 12 + 7 − 15 = 4.
    let probabilities: Vec<f64> = (0..30).map(|f| if f >= 12 { 0.9 } else { 0.2 }).collect();
    let (truth, scores) = sequence_windows(&labels, &probabilities, &rule).unwrap();
    assert_eq!(truth.len(), 16);
    let first_true = truth.iter().position(|&t| t == 1).unwrap();
    assert_eq!(first_true, 2);
    let predicted: Vec<bool> = scores.iter().map(|&s| s >= 0.5).collect();
    assert_eq!(predicted.iter().position(|&p| p), Some(4));
    // Six frames above τ are not enough; seven are.
    assert!(run_score(&[0.9, 0.9, 0.9, 0.9, 0.9, 0.9, 0.1, 0.9], 7) < 0.5);
    assert_eq!(
        run_score(&[0.1, 0.6, 0.7, 0.8, 0.9, 0.9, 0.9, 0.95], 7),
        0.6
    );
    assert!(
        sequence_windows(&labels, &probabilities, &SequenceRule { k_run: 16, ..rule }).is_err()
    );
}

#[test]
fn online_detector_fires_after_k_run_frames_at_or_above_tau() {
    let config = DetectorConfig {
        tau: 0.6,
        k_run: 3,
        window: 15,
    };
    let trace = [0.1, 0.7, 0.6, 0.2, 0.6, 0.61, 0.9, 0.95, 0.3, 0.8];
    let mut detector = OnlineDetector::new(config).unwrap();
    let states: Vec<_> = trace.iter().map(|&p| detector.update(p)).collect();
    let decided: Vec<bool> = states.iter().map(|s| s.decided).collect();
    assert_eq!(
        decided,
        [
            false, false, false, false, false, false, true, true, false, false
        ]
    );
    assert_eq!(states.iter().filter(|s| s.onset).count(), 1);
    assert_eq!(
        OnlineDetector::first_decision(config, &trace).unwrap(),
        Some(6)
    );
    // Exactly τ counts (≥).
    assert_eq!(
        OnlineDetector::first_decision(config, &[0.6, 0.6, 0.6]).unwrap(),
        Some(2)
    );
    assert!(OnlineDetector::new(DetectorConfig { k_run: 0, ..config }).is_err());
    assert!(OnlineDetector::new(DetectorConfig { tau: 1.5, ..config }).is_err());
}

#[test]
fn the_offline_rule_and_the_online_detector_agree() {
    // A window is predicted positive iff the detector, run over it, decides at some frame.
    let probabilities: Vec<f64> = (0..60)
        .map(|i| ((i as f64 * 0.37).sin() + 1.0) / 2.0)
        .collect();
    let rule = SequenceRule::default();
    let labels = vec![0u8; probabilities.len()];
    let (_, scores) = sequence_windows(&labels, &probabilities, &rule).unwrap();
    for tau in [0.3, 0.5, 0.7, 0.9] {
        for (start, score) in scores.iter().enumerate() {
            let window = &probabilities[start..start + rule.window];
            let config = DetectorConfig {
                tau,
                k_run: rule.k_run,
                window: rule.window,
            };
            let online = OnlineDetector::first_decision(config, window)
                .unwrap()
                .is_some();
            assert_eq!(online, *score >= tau, "tau {tau}, window {start}");
        }
    }
}
