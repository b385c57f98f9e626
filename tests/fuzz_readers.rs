//! Every reader of outside input, fuzzed with proptest (stable Rust): the scenario TOML reader,
//! the URDF loader, the frame header decoder, every JSON message of the bus, the MCAP trace
//! reader, the intent and MINT-RVAE model folders (JSON header + safetensors), the row files
//! (JSON Lines and CSV) and the `--detector` file. Inputs are valid files (the shipped ones, or
//! small ones made here) mutated byte by byte (flips, cuts, insertions, duplicated spans) and
//! arbitrary bytes; each reader must return (an error is fine) without panicking, within its
//! input's size.
//!
//! CI runs a bounded number of cases (`PROPTEST_CASES`, 48 by default here); a longer local run:
//! `PROPTEST_CASES=20000 cargo test --release --test fuzz_readers`. Failures proptest finds are
//! kept in `tests/fuzz_readers.proptest-regressions` and rerun first, as regression tests.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

/// Cases per reader (heavier readers take a quarter).
fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(48)
}

fn runner(cases: u32) -> TestRunner {
    TestRunner::new(Config {
        cases,
        failure_persistence: Some(Box::new(
            proptest::test_runner::FileFailurePersistence::WithSource("proptest-regressions"),
        )),
        ..Config::default()
    })
}

fn repository(relative: &str) -> PathBuf {
    PathBuf::from(
        std::env::var("CARGO_MANIFEST_DIR")
            .expect("cargo sets CARGO_MANIFEST_DIR when it runs a test"),
    )
    .join(relative)
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("fuzz")
        .join(name);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// One edit of a byte string.
#[derive(Debug, Clone)]
enum Edit {
    Flip(usize, u8),
    Cut(usize),
    Insert(usize, Vec<u8>),
    Repeat(usize, usize),
    Remove(usize, usize),
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    let edit = prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Flip(i, b)),
        any::<usize>().prop_map(Edit::Cut),
        (
            any::<usize>(),
            proptest::collection::vec(any::<u8>(), 1..12)
        )
            .prop_map(|(i, b)| Edit::Insert(i, b)),
        (any::<usize>(), 1usize..64).prop_map(|(i, n)| Edit::Repeat(i, n)),
        (any::<usize>(), 1usize..64).prop_map(|(i, n)| Edit::Remove(i, n)),
    ];
    proptest::collection::vec(edit, 1..6)
}

/// A valid input with edits applied (or, one time in eight, arbitrary bytes).
fn mutated(seed: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut out = seed.to_vec();
    for edit in edits {
        let len = out.len().max(1);
        match edit {
            Edit::Flip(i, b) => {
                if !out.is_empty() {
                    let i = i % out.len();
                    out[i] ^= b | 1;
                }
            }
            Edit::Cut(i) => out.truncate(i % len),
            Edit::Insert(i, bytes) => {
                let i = i % (out.len() + 1);
                out.splice(i..i, bytes.iter().copied());
            }
            Edit::Repeat(i, n) => {
                if !out.is_empty() {
                    let start = i % out.len();
                    let end = (start + n).min(out.len());
                    let span: Vec<u8> = out[start..end].to_vec();
                    out.splice(end..end, span);
                }
            }
            Edit::Remove(i, n) => {
                if !out.is_empty() {
                    let start = i % out.len();
                    let end = (start + n).min(out.len());
                    out.drain(start..end);
                }
            }
        }
    }
    out
}

/// Runs `read` on mutations of `seed` (and on arbitrary bytes).
fn fuzz(name: &str, seed: &[u8], cases: u32, read: impl Fn(&[u8])) {
    let strategy = prop_oneof![
        7 => edits().prop_map(Some),
        1 => Just(None),
    ];
    let arbitrary = proptest::collection::vec(any::<u8>(), 0..512);
    runner(cases)
        .run(&(strategy, arbitrary), |(edits, noise)| {
            let input = match edits {
                Some(edits) => mutated(seed, &edits),
                None => noise,
            };
            read(&input);
            Ok(())
        })
        .unwrap_or_else(|e| panic!("{name}: {e}"));
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

#[test]
fn scenario_files() {
    let seed = std::fs::read(repository(
        "scenarios/suites/two-person/loiter-then-decide.toml",
    ))
    .unwrap();
    fuzz("scenario TOML", &seed, cases(), |bytes| {
        if let Ok(scenario) = hri_scenarios::load_str(&text(bytes), Path::new("fuzz.toml")) {
            // A file that loads must expand into cases too.
            let _ = scenario.case(0);
        }
    });
}

#[test]
fn urdf_files() {
    let seed = std::fs::read(repository("urdf/mycobot_320.urdf")).unwrap();
    fuzz("URDF", &seed, cases() / 2, |bytes| {
        let _ = hri_robot::RobotModel::from_urdf_str(
            &text(bytes),
            "fuzz.urdf",
            None,
            &hri_robot::LoadOptions::default(),
        );
    });
}

#[test]
fn frame_headers() {
    let header = hri_bench::wire::topics::FrameHeader {
        frame: 7,
        time_ns: 466_666_667,
        width: 4,
        height: 2,
    };
    let seed = hri_bench::wire::topics::encode_frame(&header, &[9; 24]);
    fuzz("camera/image header", &seed, cases() * 4, |bytes| {
        let _ = hri_bench::wire::topics::decode_frame(bytes);
    });
}

#[test]
fn bus_messages() {
    use hri_bench::wire::topics::*;
    let seeds: Vec<(&str, String)> = vec![
        (
            CAMERA_INFO,
            r#"{"version":2,"frame":3,"width":640,"height":480,"fx":500.0,"fy":500.0,"cx":320.0,"cy":240.0,"translation":[0.0,0.1,1.0],"rotation":[0.0,0.0,0.0,1.0]}"#.to_owned(),
        ),
        (
            ARM_STATE,
            r#"{"version":2,"frame":3,"time":0.2,"joints":[0.0,-0.6,1.2,0.9,0.0,0.0],"moving":false,"links":[["link1",[0.0,0.0,0.17],[0.0,0.0,0.0,1.0]]]}"#.to_owned(),
        ),
        (
            INTENT_STATE,
            r#"{"version":2,"frame":3,"tau":0.5,"k_run":7,"tracks":[{"track_id":1,"probability":0.7,"run":2,"decided":false,"first_decision":false,"box":[1.0,2.0,30.0,80.0]}]}"#.to_owned(),
        ),
        (
            ARM_COMMAND,
            r#"{"version":2,"frame":3,"behaviour":"greet","targets":[0.1,0.2,0.3,0.4,0.5,0.6],"track_id":1}"#.to_owned(),
        ),
        (RUN_CONTROL, r#"{"kind":"start","case":"a#0@1"}"#.to_owned()),
        (NODE_STATUS, r#"{"node":"intent","error":"boom"}"#.to_owned()),
        (NODE_READY, r#"{"version":2,"node":"arm","case":"a#0@1"}"#.to_owned()),
        (
            PERCEPTION_PEOPLE,
            r#"{"version":2,"frame":3,"time_ns":200000000,"people":[],"timings":{"pose_ms":1.0,"face_ms":0.5,"emotion_ms":0.1,"features_ms":0.01,"tracking_ms":0.01}}"#.to_owned(),
        ),
    ];
    for (topic, seed) in seeds {
        // The seed itself decodes: the fuzzing starts from a valid message.
        let valid: Result<serde_json::Value, _> = serde_json::from_str(&seed);
        assert!(valid.is_ok(), "{topic}");
        fuzz(topic, seed.as_bytes(), cases(), |bytes| {
            let _ = serde_json::from_slice::<CameraInfo>(bytes);
            let _ = serde_json::from_slice::<ArmState>(bytes);
            let _ = serde_json::from_slice::<IntentMessage>(bytes);
            let _ = serde_json::from_slice::<ArmCommand>(bytes);
            let _ = serde_json::from_slice::<Control>(bytes);
            let _ = serde_json::from_slice::<NodeStatus>(bytes);
            let _ = serde_json::from_slice::<NodeReady>(bytes);
            let _ = serde_json::from_slice::<PeopleMessage>(bytes);
        });
    }
}

/// A small valid trace: one case, three 8×6 frames with truth and people. Each test names its
/// own file: tests run in parallel, and one writing the file another reads made both flaky.
fn small_trace(name: &str) -> Vec<u8> {
    let dir = scratch("trace");
    let path = dir.join(format!("{name}.mcap"));
    let case = hri_scenarios::load_str(
        "name = \"tiny\"\nduration = 1.0\n[[person]]\nstart = { x = 3.0, y = 0.0 }\n",
        Path::new("tiny.toml"),
    )
    .unwrap()
    .case(0);
    let mut trace = hri_bench::wire::trace::Trace::create(&path).unwrap();
    trace
        .record(
            hri_bench::wire::topics::RUN_CASE,
            &serde_json::to_vec(&case).unwrap(),
            0,
        )
        .unwrap();
    for frame in 0..3u64 {
        let time_ns = frame * 66_666_667;
        let header = hri_bench::wire::topics::FrameHeader {
            frame,
            time_ns,
            width: 8,
            height: 6,
        };
        let image = hri_bench::wire::topics::encode_frame(&header, &[frame as u8; 8 * 6 * 3]);
        trace
            .record(hri_bench::wire::topics::CAMERA_IMAGE, &image, time_ns)
            .unwrap();
        let truth = serde_json::json!({"version": 2, "frame": frame, "time": time_ns as f64 / 1e9, "people": []});
        trace
            .record(
                hri_bench::wire::topics::TRUTH_PEOPLE,
                truth.to_string().as_bytes(),
                time_ns,
            )
            .unwrap();
        trace.flush().unwrap();
    }
    trace.finish().unwrap();
    std::fs::read(&path).unwrap()
}

#[test]
fn mcap_traces() {
    let seed = small_trace("fuzzed");
    let (cases, check) =
        hri_bench::wire::trace::read_trace_bytes(Path::new("seed.mcap"), &seed).unwrap();
    assert_eq!((cases.len(), check.frames, check.finished), (1, 3, true));
    fuzz("MCAP trace", &seed, cases_for_heavy(), |bytes| {
        let _ = hri_bench::wire::trace::read_trace_bytes(Path::new("fuzz.mcap"), bytes);
    });
}

/// Every 8-byte window of a good trace overwritten with a huge length, one at a time: the MCAP
/// crate's streaming reader once allocated whatever a record or chunk said it held and aborted
/// the process ("memory allocation of 7017772031026397193 bytes failed"), found by this file's
/// fuzzing; the reader now bounds record lengths by the file's size.
#[test]
fn mcap_huge_lengths_do_not_allocate() {
    let seed = small_trace("huge-lengths");
    let mut damaged_reads = 0;
    for at in 0..seed.len().saturating_sub(8) {
        let mut bytes = seed.clone();
        bytes[at..at + 8].copy_from_slice(&0x6161_6161_6161_6161u64.to_le_bytes());
        match hri_bench::wire::trace::read_trace_bytes(Path::new("huge.mcap"), &bytes) {
            Ok((_, check)) if check.lost.is_some() => damaged_reads += 1,
            Ok(_) => {}
            Err(e) => {
                assert!(e.to_string().contains("huge.mcap"), "{e}");
                damaged_reads += 1;
            }
        }
    }
    // Most windows fall in a length or a checksum that the reader must notice.
    assert!(damaged_reads > 0);
}

fn cases_for_heavy() -> u32 {
    (cases() / 4).max(4)
}

/// Rows of two short tracks, written as JSON Lines and CSV.
fn rows() -> Vec<hri_intent::data::FrameRow> {
    (0..40)
        .map(|i| {
            let mut features = [0.25f32; hri_intent::features::FEATURE_DIM];
            features[0] = (i % 7) as f32 / 7.0;
            hri_intent::data::FrameRow {
                sequence: format!("s{}#0", i / 20),
                environment: "library".to_owned(),
                track: 0,
                frame: (i % 20) as u32,
                time: (i % 20) as f64 / 15.0,
                features,
                label: u8::from(i % 20 > 10),
            }
        })
        .collect()
}

#[test]
fn row_files() {
    let dir = scratch("rows");
    for (name, write) in [
        (
            "rows.jsonl",
            hri_intent::data::write_jsonl as fn(&Path, &[_]) -> _,
        ),
        ("rows.csv", hri_intent::data::write_csv),
    ] {
        let path = dir.join(name);
        write(&path, &rows()).unwrap();
        let seed = std::fs::read(&path).unwrap();
        let target = dir.join(format!("fuzz-{name}"));
        fuzz(name, &seed, cases(), |bytes| {
            std::fs::write(&target, bytes).unwrap();
            let _ = hri_intent::data::read_rows(&target);
        });
    }
}

#[test]
fn detector_files() {
    let seed = b"# hri-bench detector settings\n[detector]\ntau = 0.55\nk_run = 6\nwindow = 15\n";
    let target = scratch("detector").join("detector.toml");
    fuzz("detector file", seed, cases(), |bytes| {
        std::fs::write(&target, bytes).unwrap();
        let _ = hri_bench::tools::tune::read_detector(&target);
    });
}

/// A tiny trained GRU, saved once, with the normaliser and windows it was trained on.
fn model_folders() -> &'static (PathBuf, hri_intent::Normalizer, Vec<hri_intent::Window>) {
    static FOLDERS: OnceLock<(PathBuf, hri_intent::Normalizer, Vec<hri_intent::Window>)> =
        OnceLock::new();
    FOLDERS.get_or_init(|| {
        let dir = scratch("models");
        let rows = rows();
        let normalizer = hri_intent::Normalizer::fit(&rows).unwrap();
        let windows = hri_intent::windows(
            &hri_intent::data::group_tracks(&rows),
            hri_intent::features::WINDOW,
            &normalizer,
        );
        let mut config = hri_intent::ModelConfig::paper(
            hri_intent::Architecture::Gru,
            hri_intent::features::InputVariant::Multimodal,
        );
        config.hidden = 4;
        let options = hri_intent::TrainOptions {
            epochs: 1,
            ..hri_intent::TrainOptions::default()
        };
        let model =
            hri_intent::train(&config, normalizer.clone(), &windows, &options, |_, _| {}).unwrap();
        let intent = dir.join("intent");
        model.save(&intent).unwrap();
        (intent, normalizer, windows)
    })
}

/// A MINT-RVAE folder (the `burn` feature's), trained for an epoch on the rows of
/// [`model_folders`].
#[cfg(feature = "burn")]
fn rvae_folder() -> &'static Path {
    static FOLDER: OnceLock<PathBuf> = OnceLock::new();
    FOLDER.get_or_init(|| {
        let (_, normalizer, windows) = model_folders();
        let rvae = hri_intent::rvae::train_rvae(
            &hri_intent::rvae::RvaeConfig::default(),
            normalizer.clone(),
            windows,
            &hri_intent::rvae::RvaeTrainOptions {
                epochs: 1,
                ..hri_intent::rvae::RvaeTrainOptions::default()
            },
            |_, _| {},
        )
        .unwrap();
        let rvae_dir = scratch("rvae-model").join("rvae");
        rvae.save(&rvae_dir).unwrap();
        rvae_dir
    })
}

/// Fuzzes one file of a model folder (the rest left valid) through `load`.
fn fuzz_folder(name: &str, folder: &Path, file: &str, load: impl Fn(&Path)) {
    let copy = scratch(&format!("folder-{name}"));
    for entry in std::fs::read_dir(folder).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), copy.join(entry.file_name())).unwrap();
    }
    let seed = std::fs::read(folder.join(file)).unwrap();
    load(&copy); // the valid folder loads
    fuzz(name, &seed, cases_for_heavy(), |bytes| {
        std::fs::write(copy.join(file), bytes).unwrap();
        load(&copy);
    });
}

#[test]
fn intent_model_folders() {
    let (intent, _, _) = model_folders();
    let load = |dir: &Path| {
        let _ = hri_intent::TrainedModel::load(dir);
    };
    assert!(hri_intent::TrainedModel::load(intent).is_ok());
    fuzz_folder("intent-model.json", intent, "intent-model.json", load);
    fuzz_folder("intent weights", intent, "weights.safetensors", load);
}

#[cfg(feature = "burn")]
#[test]
fn mint_rvae_folders() {
    let rvae = rvae_folder();
    let load = |dir: &Path| {
        let _ = hri_intent::rvae::TrainedRvae::load(dir);
    };
    assert!(hri_intent::rvae::TrainedRvae::load(rvae).is_ok());
    fuzz_folder("mint-rvae.json", rvae, "mint-rvae.json", load);
    fuzz_folder("MINT-RVAE weights", rvae, "weights.safetensors", load);
}
