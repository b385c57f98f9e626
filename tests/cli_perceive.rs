//! End-to-end accuracy of `hri-bench perceive` on frames rendered by `hri-bench render` and on
//! scikit-image's bundled photos. Needs what `scripts/setup` installs: the MakeHuman assets,
//! ONNX Runtime and the converted networks.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn out_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli_perceive");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run(args: &[&str]) -> String {
    let output = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "hri-bench {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout).unwrap()
}

/// Renders a frame and returns (perception JSON, truth JSON).
fn render_and_perceive(name: &str, extra: &[&str]) -> (Value, Value) {
    let dir = out_dir();
    let png = dir.join(format!("{name}.png"));
    let truth = dir.join(format!("{name}.json"));
    let mut args = vec![
        "render",
        "--out",
        png.to_str().unwrap(),
        "--truth",
        truth.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    run(&args);
    let seen: Value =
        serde_json::from_str(&run(&["perceive", png.to_str().unwrap(), "--json"])).unwrap();
    let truth: Value = serde_json::from_slice(&std::fs::read(&truth).unwrap()).unwrap();
    (seen, truth)
}

fn point(v: &Value) -> [f64; 3] {
    [
        v[0].as_f64().unwrap(),
        v[1].as_f64().unwrap(),
        v[2].as_f64().unwrap(),
    ]
}

fn centre(b: &Value) -> (f64, f64) {
    (
        b[0].as_f64().unwrap() + b[2].as_f64().unwrap() / 2.0,
        b[1].as_f64().unwrap() + b[3].as_f64().unwrap() / 2.0,
    )
}

/// (people detected, people in truth, keypoints within 0.2 × torso diameter, visible truth
/// keypoints). A truth person counts as detected by the nearest detection whose box centre lies
/// inside its box.
fn score(seen: &Value, truth: &Value) -> (usize, usize, usize, usize) {
    let detections = seen["people"].as_array().unwrap();
    let (mut found, mut correct, mut visible) = (0, 0, 0);
    let people = truth["people"].as_array().unwrap();
    for person in people {
        let b = &person["box"];
        let (bx, by, bw, bh) = (
            b[0].as_f64().unwrap(),
            b[1].as_f64().unwrap(),
            b[2].as_f64().unwrap(),
            b[3].as_f64().unwrap(),
        );
        let (tx, ty) = centre(b);
        let Some(detection) = detections
            .iter()
            .filter(|d| {
                let (x, y) = centre(&d["box"]);
                x >= bx && x <= bx + bw && y >= by && y <= by + bh
            })
            .min_by(|a, b| {
                let da = centre(&a["box"]);
                let db = centre(&b["box"]);
                ((da.0 - tx).powi(2) + (da.1 - ty).powi(2))
                    .total_cmp(&((db.0 - tx).powi(2) + (db.1 - ty).powi(2)))
            })
        else {
            continue;
        };
        found += 1;
        let truth_points: Vec<[f64; 3]> = person["keypoints"]
            .as_array()
            .unwrap()
            .iter()
            .map(point)
            .collect();
        // Torso diameter: left shoulder to right hip (the PCK reference length).
        let (s, h) = (truth_points[5], truth_points[12]);
        let torso = ((s[0] - h[0]).powi(2) + (s[1] - h[1]).powi(2)).sqrt();
        for (k, t) in truth_points.iter().enumerate() {
            if t[2] < 2.0 {
                continue;
            }
            visible += 1;
            let p = point(&detection["keypoints"][k]);
            if ((p[0] - t[0]).powi(2) + (p[1] - t[1]).powi(2)).sqrt() <= 0.2 * torso {
                correct += 1;
            }
        }
    }
    (found, people.len(), correct, visible)
}

#[test]
fn rendered_people_are_found_with_accurate_keypoints() {
    let (mut found, mut total, mut correct, mut visible) = (0, 0, 0, 0);
    let mut report = Vec::new();
    for distance in ["1.5", "3", "5"] {
        for (view, turn) in [("front", "0"), ("side", "90")] {
            for people in ["1", "2"] {
                let name = format!("acc-{distance}-{view}-{people}");
                let (seen, truth) = render_and_perceive(
                    &name,
                    &[
                        "--people",
                        people,
                        "--distance",
                        distance,
                        "--turn",
                        turn,
                        "--gaze",
                        "ahead",
                    ],
                );
                let (f, t, c, v) = score(&seen, &truth);
                report.push(format!("{name}: {f}/{t} found, PCK {c}/{v}"));
                (found, total, correct, visible) = (found + f, total + t, correct + c, visible + v);
            }
        }
    }
    let detection = found as f64 / total as f64;
    let pck = correct as f64 / visible as f64;
    assert!(detection >= 0.95, "detection {detection:.3}: {report:#?}");
    assert!(pck >= 0.9, "PCK@0.2 {pck:.3}: {report:#?}");
}

fn emotion(seen: &Value, name: &str) -> f64 {
    seen["people"][0]["emotion"][name]
        .as_f64()
        .unwrap_or_else(|| {
            panic!("no emotion (face not found): {seen}");
        })
}

#[test]
fn rendered_expressions_read_as_the_note_says() {
    // The camera the note's readings were taken with (67°, `render`'s default then; it shares
    // the scenarios' 65° now): a face a few pixels larger or smaller reads differently.
    let common = [
        "--people",
        "1",
        "--distance",
        "1.5",
        "--look-height",
        "1.5",
        "--fov",
        "67",
    ];
    let (neutral, _) = render_and_perceive(
        "emo-neutral",
        &[&common[..], &["--expression", "neutral"]].concat(),
    );
    let (surprise, _) = render_and_perceive(
        "emo-surprise",
        &[&common[..], &["--expression", "surprise"]].concat(),
    );
    let (happy, _) = render_and_perceive(
        "emo-happy",
        &[&common[..], &["--expression", "happy"]].concat(),
    );
    let argmax = |seen: &Value| {
        [
            "angry", "disgust", "fear", "happy", "sad", "surprise", "neutral",
        ]
        .into_iter()
        .max_by(|a, b| emotion(seen, a).total_cmp(&emotion(seen, b)))
        .unwrap()
    };
    // The emotion net is the weak link on rendered faces (models-and-assets note): it reads
    // neutral and surprise, and a grin raises P(happy) without always winning.
    assert_eq!(argmax(&neutral), "neutral", "{neutral}");
    assert_eq!(argmax(&surprise), "surprise", "{surprise}");
    assert!(
        emotion(&happy, "happy") > emotion(&neutral, "happy"),
        "happy {} vs neutral {}",
        emotion(&happy, "happy"),
        emotion(&neutral, "happy")
    );
}

fn skimage_photo(name: &str) -> PathBuf {
    let cache = std::env::var_os("HRI_BENCH_CACHE").map_or_else(
        || PathBuf::from(std::env::var_os("HOME").unwrap()).join(".cache/hri-bench"),
        PathBuf::from,
    );
    let lib = cache.join("runtime-venv/lib");
    let python = std::fs::read_dir(&lib)
        .unwrap_or_else(|e| panic!("{}: {e} (run scripts/setup)", lib.display()))
        .map(|e| e.unwrap().path())
        .find(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("python3")
        })
        .unwrap();
    python.join("site-packages/skimage/data").join(name)
}

fn nose_in_face(person: &Value) -> bool {
    let nose = point(&person["keypoints"][0]);
    let b = &person["face"]["box"];
    let (x, y, w, h) = (
        b[0].as_f64().unwrap(),
        b[1].as_f64().unwrap(),
        b[2].as_f64().unwrap(),
        b[3].as_f64().unwrap(),
    );
    nose[0] >= x && nose[0] <= x + w && nose[1] >= y && nose[1] <= y + h
}

#[test]
fn real_photos_people_faces_and_a_smile() {
    for (photo, smiling) in [("astronaut.png", true), ("camera.png", false)] {
        let path = skimage_photo(photo);
        let seen: Value =
            serde_json::from_str(&run(&["perceive", path.to_str().unwrap(), "--json"])).unwrap();
        let people = seen["people"].as_array().unwrap();
        assert_eq!(people.len(), 1, "{photo}: {seen}");
        assert!(
            nose_in_face(&people[0]),
            "{photo}: nose outside the face: {seen}"
        );
        if smiling {
            assert!(emotion(&seen, "happy") > 0.5, "{photo}: {seen}");
        }
    }
}

#[test]
fn draw_writes_an_annotated_png_and_bad_input_names_the_file() {
    let dir = out_dir();
    let drawn = dir.join("astronaut-drawn.png");
    run(&[
        "perceive",
        skimage_photo("astronaut.png").to_str().unwrap(),
        "--draw",
        drawn.to_str().unwrap(),
    ]);
    assert_eq!(&std::fs::read(&drawn).unwrap()[1..4], b"PNG");

    let bogus = dir.join("not-a.png");
    std::fs::write(&bogus, b"hello").unwrap();
    for (args, expected) in [
        (
            vec!["perceive", bogus.to_str().unwrap()],
            "not a readable PNG",
        ),
        (
            vec![
                "perceive",
                bogus.to_str().unwrap(),
                "--pose-format",
                "openpose",
            ],
            "expected movenet or yolov8",
        ),
        (
            vec![
                "perceive",
                skimage_photo("camera.png").to_str().unwrap(),
                "--pose-model",
                "/nonexistent/pose.onnx",
            ],
            "/nonexistent/pose.onnx not found",
        ),
    ] {
        let output = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
            .args(&args)
            .output()
            .unwrap();
        assert!(!output.status.success());
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
    }
    let _ = Path::new("");
}
