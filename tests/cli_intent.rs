//! End-to-end: `hri-bench intent train` and `intent eval` on a rows file.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

mod common;

use std::path::PathBuf;
use std::process::Command;

use hri_intent::data::{FrameRow, write_jsonl};
use hri_intent::features::FEATURE_DIM;

/// 8 tracks of 45 frames, onsets at frames 22–26: after each track's warm-up (its first 14
/// frames have no probability) both classes remain to be scored.
fn rows() -> Vec<FrameRow> {
    let mut out = Vec::new();
    for t in 0..8u32 {
        let onset = 22 + (t as usize % 5);
        for f in 0..45usize {
            let positive = f >= onset;
            let mut features = [0.3f32; FEATURE_DIM];
            features[0] =
                if positive { 0.8 } else { 0.2 } + 0.01 * ((f * 7 + t as usize) % 5) as f32;
            out.push(FrameRow {
                sequence: format!("seq-{t}"),
                environment: "library".into(),
                track: 0,
                frame: f as u32,
                time: f as f64 / 15.0,
                features,
                label: u8::from(positive),
            });
        }
    }
    out
}

#[test]
fn train_then_eval_from_the_command_line() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli_intent");
    std::fs::create_dir_all(&dir).unwrap();
    let data = dir.join("rows.jsonl");
    write_jsonl(&data, &rows()).unwrap();
    let model = dir.join("model");
    let output = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args([
            "intent", "train", "--arch", "gru", "--hidden", "16", "--epochs", "15", "--data",
        ])
        .arg(&data)
        .arg("--out")
        .arg(&model)
        .output()
        .unwrap();
    common::assert_succeeded(&output);
    assert!(
        model.join("intent-model.json").is_file() && model.join("weights.safetensors").is_file()
    );
    let output = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args(["intent", "eval", "--json", "--data"])
        .arg(&data)
        .arg("--model")
        .arg(&model)
        .output()
        .unwrap();
    common::assert_succeeded(&output);
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    // Scored: each track's 31 frames after its warm-up, and the 17 windows over them.
    assert_eq!(report["frames"].as_u64(), Some(8 * 31));
    assert_eq!(report["windows"].as_u64(), Some(8 * 17));
    // A separable rule: the trained model ranks frames well above chance.
    assert!(report["frame"]["auroc"].as_f64().unwrap() > 0.8, "{report}");
    for level in ["frame", "sequence"] {
        for metric in ["auroc", "macro_f1", "balanced_accuracy"] {
            let v = report[level][metric].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&v), "{level} {metric} = {v}");
        }
    }
}

#[test]
fn bad_rows_file_fails_with_file_and_line() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli_intent");
    std::fs::create_dir_all(&dir).unwrap();
    let data = dir.join("bad.jsonl");
    std::fs::write(
        &data,
        "{\"format\": \"hri-bench-frames\", \"version\": 1}\n{\"sequence\": 3}\n",
    )
    .unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args(["intent", "train", "--out", "/tmp/never", "--data"])
        .arg(&data)
        .output()
        .unwrap();
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("bad.jsonl:2"), "{stderr}");
}

/// Rows in three environments: two single-person ones (half the sequences with an onset) and
/// a two-person one, the paper's held-out kind.
fn environment_rows() -> Vec<FrameRow> {
    let mut out = Vec::new();
    for s in 0..14u32 {
        let environment = match s {
            0..=4 => "library",
            5..=9 => "corridor",
            _ => "two-person",
        };
        let tracks = if environment == "two-person" { 2 } else { 1 };
        for track in 0..tracks {
            let onset = if (s + track) % 2 == 0 { Some(12) } else { None };
            for f in 0..30usize {
                let positive = onset.is_some_and(|o| f >= o);
                let mut features = [0.3f32; FEATURE_DIM];
                features[0] = if positive { 0.8 } else { 0.2 } + 0.01 * ((f * 7) % 5) as f32;
                features[51] = if positive { 0.6 } else { 0.1 };
                features[57] = 1.0 - features[51];
                out.push(FrameRow {
                    sequence: format!("{environment}-{s}"),
                    environment: environment.into(),
                    track,
                    frame: f as u32,
                    time: f as f64 / 15.0,
                    features,
                    label: u8::from(positive),
                });
            }
        }
    }
    out
}

fn run(args: &[&str], paths: &[&std::path::Path]) -> std::process::Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_hri-bench"));
    command.args(args);
    for p in paths {
        command.arg(p);
    }
    let output = command.output().unwrap();
    assert!(
        output.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

#[test]
fn mint_rvae_train_sample_score_and_augmented_training() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli_rvae");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let data = dir.join("rows.jsonl");
    write_jsonl(&data, &environment_rows()).unwrap();
    let model = dir.join("rvae");
    run(
        &["intent", "rvae", "train", "--epochs", "2", "--data"],
        &[&data, std::path::Path::new("--out"), &model],
    );
    assert!(model.join("mint-rvae.json").is_file());
    assert!(model.join("loss.png").is_file());

    let samples = dir.join("samples.csv");
    let output = run(
        &["intent", "rvae", "sample", "--count", "6", "--model"],
        &[&model, std::path::Path::new("--out"), &samples],
    );
    assert!(String::from_utf8_lossy(&output.stdout).contains("generated 6 windows"));
    let generated = hri_intent::data::read_csv(&samples).unwrap();
    assert_eq!(generated.len(), 6 * 15, "15 frames per window");
    assert!(generated.iter().all(|r| r.environment == "synthetic"));

    let score = dir.join("score");
    run(
        &["intent", "rvae", "score", "--epochs", "3", "--model"],
        &[
            &model,
            std::path::Path::new("--data"),
            &data,
            std::path::Path::new("--out"),
            &score,
        ],
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(score.join("realism.json")).unwrap())
            .unwrap();
    let d = report["discriminative_score"].as_f64().unwrap();
    let accuracy = report["accuracy"].as_f64().unwrap();
    assert!((0.0..=0.5).contains(&d) && ((0.5 - accuracy).abs() - d).abs() < 1e-9);
    assert!(
        std::fs::read(score.join("embedding.png"))
            .unwrap()
            .starts_with(b"\x89PNG")
    );

    let augmented = dir.join("augmented-model");
    let output = run(
        &[
            "intent",
            "train",
            "--arch",
            "gru",
            "--hidden",
            "16",
            "--epochs",
            "2",
            "--augment",
            "mint-rvae",
            "--rvae-model",
        ],
        &[
            &model,
            std::path::Path::new("--data"),
            &data,
            std::path::Path::new("--out"),
            &augmented,
        ],
    );
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(text.contains("MINT-RVAE augmentation"), "{text}");
    assert!(augmented.join("intent-model.json").is_file());
}

/// `intent eval --protocol paper` on `data` into `out`, GRU only, backbones trained 2 epochs,
/// with `extra` flags.
fn small_protocol(
    data: &std::path::Path,
    out: &std::path::Path,
    extra: &[&str],
) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args(["intent", "eval", "--protocol", "paper", "--arch", "gru"])
        .args(["--epochs", "2"])
        .args(extra)
        .arg("--data")
        .arg(data)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn paper_protocol_writes_both_tables() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli_protocol");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let data_dir = dir.join("data");
    std::fs::create_dir_all(&data_dir).unwrap();
    // A folder of rows files, as `--data DIR` takes.
    let rows = environment_rows();
    let (first, second) = rows.split_at(rows.len() / 2);
    write_jsonl(&data_dir.join("a.jsonl"), first).unwrap();
    write_jsonl(&data_dir.join("b.jsonl"), second).unwrap();
    let out = dir.join("out");
    common::assert_succeeded(&small_protocol(&data_dir, &out, &["--rvae-epochs", "1"]));
    let tables = std::fs::read_to_string(out.join("tables.md")).unwrap();
    assert!(
        tables.contains("Table II") && tables.contains("Table III"),
        "{tables}"
    );
    for variant in [
        "Pose-only",
        "Emotion-only",
        "Multimodal (no aug)",
        "Multimodal (+VAE)",
    ] {
        assert_eq!(
            tables.matches(variant).count(),
            2,
            "{variant} in both tables"
        );
    }
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(results["cv_sequences"].as_u64(), Some(10));
    assert_eq!(results["held_out_sequences"].as_u64(), Some(4));
    let cv = results["cross_validation"].as_array().unwrap();
    assert_eq!(cv.len(), 4);
    for row in cv {
        assert_eq!(row["runs"].as_array().unwrap().len(), 5, "five folds");
        for cell in row["summary"].as_array().unwrap() {
            let mean = cell["mean"].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&mean), "{row}");
        }
    }
    let held_out = results["held_out_results"].as_array().unwrap();
    assert!(
        held_out
            .iter()
            .all(|r| r["runs"].as_array().unwrap().len() == 2)
    );
    assert!(
        !cv[3]["augmentation"].as_array().unwrap().is_empty(),
        "the +VAE row records its augmentation"
    );
    // Without --out the protocol is refused, naming the flag.
    let output = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args(["intent", "eval", "--protocol", "paper", "--data"])
        .arg(&data_dir)
        .output()
        .unwrap();
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("--out"));
}

#[test]
fn paper_protocol_resumes_its_checkpoint_and_does_not_depend_on_jobs() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli_protocol_resume");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let data = dir.join("rows.jsonl");
    write_jsonl(&data, &environment_rows()).unwrap();
    let protocol = |out: &std::path::Path, extra: &[&str]| {
        small_protocol(&data, out, &[&["--rvae-epochs", "3"], extra].concat())
    };
    let results = |out: &std::path::Path| std::fs::read(out.join("results.json")).unwrap();
    let (one, two) = (dir.join("one-job"), dir.join("two-jobs"));
    common::assert_succeeded(&protocol(&one, &["--jobs", "1"]));
    common::assert_succeeded(&protocol(&two, &["--jobs", "2"]));
    assert_eq!(
        results(&one),
        results(&two),
        "the tables do not depend on --jobs"
    );

    // The same protocol shared by two commands at once, each taking some of the tables'
    // rows into one folder; a last command with every row only reads their runs.
    let shared = dir.join("shared");
    let spawn = |rows: &str| {
        Command::new(env!("CARGO_BIN_EXE_hri-bench"))
            .args(["intent", "eval", "--protocol", "paper", "--arch", "gru"])
            .args(["--epochs", "2", "--rvae-epochs", "3", "--variants", rows])
            .arg("--data")
            .arg(&data)
            .arg("--out")
            .arg(&shared)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let first = spawn("pose-only,emotion-only");
    let second = spawn("multimodal-rvae,multimodal");
    for part in [first, second] {
        common::assert_succeeded(&part.wait_with_output().unwrap());
    }
    let output = protocol(&shared, &[]);
    common::assert_succeeded(&output);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("7 MINT-RVAE(s) and 28 backbone run(s)"),
        "{stderr}"
    );
    assert_eq!(
        results(&one),
        results(&shared),
        "shared by two commands = one"
    );
    // A command with only some rows writes only those.
    let output = protocol(&shared, &["--variants", "multimodal-rvae"]);
    common::assert_succeeded(&output);
    let tables = std::fs::read_to_string(shared.join("tables.md")).unwrap();
    assert!(
        tables.contains("Multimodal (+VAE)") && !tables.contains("Pose-only"),
        "{tables}"
    );
    let checkpoint = two.join("checkpoint");
    // 5 folds and 2 halves: 7 MINT-RVAEs, 4 variants × 7 splits backbone runs.
    let runs: Vec<PathBuf> = std::fs::read_dir(checkpoint.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(runs.len(), 28, "{runs:?}");
    assert_eq!(
        std::fs::read_dir(checkpoint.join("rvae")).unwrap().count(),
        7
    );

    // An interrupted run: one MINT-RVAE and two backbone runs never finished, and the killed
    // command left its temporaries of both (no lock held on them any more).
    std::fs::remove_dir_all(checkpoint.join("rvae/fold-2")).unwrap();
    std::fs::remove_file(checkpoint.join("runs/gru-multimodal-rvae-fold-2-seed-0.json")).unwrap();
    std::fs::remove_file(checkpoint.join("runs/gru-pose-only-half-1-seed-0.json")).unwrap();
    std::fs::remove_file(two.join("results.json")).unwrap();
    let killed_rvae = checkpoint.join("rvae/fold-2.partial-999999-1-0");
    std::fs::create_dir(&killed_rvae).unwrap();
    std::fs::write(killed_rvae.join("mint-rvae.json"), "{").unwrap();
    let killed_run = checkpoint.join("runs/gru-pose-only-half-1-seed-0.json.partial-999999-1-1");
    std::fs::write(&killed_run, "{").unwrap();
    let output = protocol(&two, &["--jobs", "2"]);
    common::assert_succeeded(&output);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("resuming from")
            && stderr.contains("6 MINT-RVAE(s) and 26 backbone run(s)"),
        "{stderr}"
    );
    assert_eq!(results(&one), results(&two), "resumed = uninterrupted");
    assert!(!killed_rvae.exists() && !killed_run.exists());
    assert_eq!(
        std::fs::read_dir(checkpoint.join("runs")).unwrap().count(),
        28
    );
    assert_eq!(
        std::fs::read_dir(checkpoint.join("rvae")).unwrap().count(),
        7
    );

    // The finished runs are read, not trained again: a record changed by hand shows.
    let record = checkpoint.join("runs/gru-emotion-only-fold-3-seed-0.json");
    let mut value: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&record).unwrap()).unwrap();
    value["frame"][0] = serde_json::json!(0.123_456);
    std::fs::write(&record, value.to_string()).unwrap();
    common::assert_succeeded(&protocol(&two, &[]));
    let resumed: serde_json::Value = serde_json::from_slice(&results(&two)).unwrap();
    assert_eq!(
        resumed["cross_validation"][1]["runs"][2]["frame"]["auroc"].as_f64(),
        Some(0.123_456),
        "{}",
        resumed["cross_validation"][1]
    );

    // Other options into the same folder are refused, naming the checkpoint.
    let output = protocol(&two, &["--seed", "7"]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("protocol.json") && stderr.contains("other options"),
        "{stderr}"
    );
    std::fs::write(&record, "{\"frame\": 1}").unwrap();
    let output = protocol(&two, &[]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("gru-emotion-only-fold-3-seed-0.json")
            && stderr.contains("not a protocol run record"),
        "{stderr}"
    );
}
