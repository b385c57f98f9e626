//! Bad inputs across the command line, each with its exact error (issue 19). [`BAD_INPUTS`] is
//! the list: one row per input, the command it is given to, and the one `error:` line the bench
//! must print, with a non-zero exit, before it renders a frame or writes a result.
//!
//! `{dir}` in a row is this test's scratch folder, where [`prepare`] writes every bad file;
//! `{repo}` is the repository. A scenario row changes one line of [`SCENARIO`], a valid file
//! (checked first), so each error is that line's.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use hri_intent::data::{FrameRow, write_jsonl};
use hri_intent::features::FEATURE_DIM;
use hri_perception::onnx_writer::{int_attribute, ints_attribute, model, node, value_info};

/// This package's folder, read when the test runs: cargo may reuse a binary built in another
/// checkout that shares the target folder, with that checkout's path compiled in.
fn package_dir() -> std::path::PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .expect("cargo sets CARGO_MANIFEST_DIR when it runs a test")
        .into()
}

/// One bad input.
struct BadInput {
    /// What is wrong with it.
    what: &'static str,
    /// The command's arguments.
    args: &'static [&'static str],
    /// The `error:` line on stderr, exactly.
    error: &'static str,
    /// Exit status: 1 for the bench's own checks, 2 for argument parsing.
    code: i32,
}

/// A valid scenario; the scenario rows each change one of its lines.
const SCENARIO: &str = r#"name = "bad-input-base"
seed = 1
variants = 2
duration = 6.0

[room]
preset = "library"

[criteria]
onset_window = [-1.0, 2.0]
response_within = 2.5

[[person]]
start = { x = 5.0, y = 0.0, heading = 180 }
intent_from = 2

[[person.action]]
look = { at = "robot" }
[[person.action]]
walk = { to = [[1.4, 0.0]], speed = { uniform = [0.9, 1.3] } }
[[person.action]]
expression = { name = "happy", intensity = 1.0, ramp = 0.6 }
"#;

/// Scenario files: (file name, line of [`SCENARIO`] replaced, its replacement).
const SCENARIO_EDITS: &[(&str, &str, &str)] = &[
    ("nan.toml", "duration = 6.0", "duration = nan"),
    ("inf.toml", "duration = 6.0", "duration = inf"),
    ("huge.toml", "duration = 6.0", "duration = 1e12"),
    ("negative.toml", "duration = 6.0", "duration = -3.0"),
    ("string.toml", "duration = 6.0", "duration = \"long\""),
    (
        "table.toml",
        "duration = 6.0",
        "duration = { triangle = [1.0, 2.0] }",
    ),
    (
        "window.toml",
        "onset_window = [-1.0, 2.0]",
        "onset_window = [2.0, -1.0]",
    ),
    ("variants.toml", "variants = 2", "variants = 0"),
    (
        "uniform.toml",
        "speed = { uniform = [0.9, 1.3] }",
        "speed = { uniform = [1.3, 0.9] }",
    ),
    ("action.toml", "intent_from = 2", "intent_from = 30"),
    ("preset.toml", "preset = \"library\"", "preset = \"moon\""),
    ("expression.toml", "name = \"happy\"", "name = \"furious\""),
    ("syntax.toml", "seed = 1", "seed = one"),
    ("seed.toml", "seed = 1", "seed = -1"),
    ("name.toml", "name = \"bad-input-base\"\n", ""),
];

const BAD_INPUTS: &[BadInput] = &[
    // --- scenario files -----------------------------------------------------------------
    BadInput {
        what: "empty scenario file",
        args: &["run", "{dir}/empty.toml"],
        error: "error: {dir}/empty.toml:1:1: missing field `name`",
        code: 1,
    },
    BadInput {
        what: "scenario: a field missing",
        args: &["run", "{dir}/name.toml"],
        error: "error: {dir}/name.toml:1:1: missing field `name`",
        code: 1,
    },
    BadInput {
        what: "scenario: TOML syntax",
        args: &["run", "{dir}/syntax.toml"],
        error: "error: {dir}/syntax.toml:2:8: string values must be quoted, expected literal string",
        code: 1,
    },
    BadInput {
        what: "scenario: NaN",
        args: &["run", "{dir}/nan.toml"],
        error: "error: {dir}/nan.toml:4:12: duration (s): NaN is not a finite number",
        code: 1,
    },
    BadInput {
        what: "scenario: infinity",
        args: &["run", "{dir}/inf.toml"],
        error: "error: {dir}/inf.toml:4:12: duration (s): inf is not a finite number",
        code: 1,
    },
    BadInput {
        what: "scenario: a huge value",
        args: &["run", "{dir}/huge.toml"],
        error: "error: {dir}/huge.toml:4:12: duration (s): values reach [1000000000000, 1000000000000], expected within [0.5, 600]",
        code: 1,
    },
    BadInput {
        what: "scenario: a negative duration",
        args: &["run", "{dir}/negative.toml"],
        error: "error: {dir}/negative.toml:4:12: duration (s): values reach [-3, -3], expected within [0.5, 600]",
        code: 1,
    },
    BadInput {
        what: "scenario: a string for a number",
        args: &["run", "{dir}/string.toml"],
        error: "error: {dir}/string.toml:4:12: invalid type: string \"long\", expected a number, { uniform = [low, high] } or { normal = [mean, sd] }",
        code: 1,
    },
    BadInput {
        what: "scenario: an unknown distribution",
        args: &["run", "{dir}/table.toml"],
        error: "error: {dir}/table.toml:4:12: unknown field `triangle`, expected `uniform` or `normal`",
        code: 1,
    },
    BadInput {
        what: "scenario: a negative integer",
        args: &["run", "{dir}/seed.toml"],
        error: "error: {dir}/seed.toml:2:8: invalid value: integer `-1`, expected u64",
        code: 1,
    },
    BadInput {
        what: "scenario: an onset window that ends before it starts",
        args: &["run", "{dir}/window.toml"],
        error: "error: {dir}/window.toml:9:1: criteria.onset_window's late bound = -1 s: expected a finite bound after 2 s",
        code: 1,
    },
    BadInput {
        what: "scenario: zero variants",
        args: &["run", "{dir}/variants.toml"],
        error: "error: {dir}/variants.toml:3:12: variants = 0: expected 1..=10000",
        code: 1,
    },
    BadInput {
        what: "scenario: a reversed uniform range",
        args: &["run", "{dir}/uniform.toml"],
        error: "error: {dir}/uniform.toml:20:37: walk.speed (m/s): uniform = [1.3, 0.9]: expected finite low <= high",
        code: 1,
    },
    BadInput {
        what: "scenario: intent from an action that does not exist",
        args: &["run", "{dir}/action.toml"],
        error: "error: {dir}/action.toml:15:15: intent_from = 30: expected an action number 1..=3 (1-based)",
        code: 1,
    },
    BadInput {
        what: "scenario: an unknown room preset",
        args: &["run", "{dir}/preset.toml"],
        error: "error: {dir}/preset.toml:7:10: unknown variant `moon`, expected one of `library`, `corridor`, `empty`",
        code: 1,
    },
    BadInput {
        what: "scenario: an unknown expression",
        args: &["run", "{dir}/expression.toml"],
        error: "error: {dir}/expression.toml:21:1: expression.name = \"furious\": expected one of neutral, happy, surprise, sad, angry, fear, disgust",
        code: 1,
    },
    BadInput {
        what: "scenario: not UTF-8",
        args: &["run", "{dir}/binary.toml"],
        error: "error: {dir}/binary.toml: stream did not contain valid UTF-8",
        code: 1,
    },
    BadInput {
        what: "scenario file missing",
        args: &["run", "{dir}/missing.toml"],
        error: "error: {dir}/missing.toml: No such file or directory (os error 2)",
        code: 1,
    },
    BadInput {
        what: "a suite folder without scenarios",
        args: &["run", "{dir}/empty-folder"],
        error: "error: {dir}/empty-folder: no scenario files (*.toml) here or one folder down",
        code: 1,
    },
    // --- run options ----------------------------------------------------------------------
    BadInput {
        what: "τ above 1",
        args: &["run", "{dir}/base.toml", "--tau", "1.5"],
        error: "error: invalid detector tau: 1.5; expected a probability in [0, 1]",
        code: 1,
    },
    BadInput {
        what: "τ NaN",
        args: &["run", "{dir}/base.toml", "--tau", "nan"],
        error: "error: invalid detector tau: NaN; expected a probability in [0, 1]",
        code: 1,
    },
    BadInput {
        what: "k_run 0",
        args: &["run", "{dir}/base.toml", "--k-run", "0"],
        error: "error: invalid detector k_run: 0; expected 1..=15 (the window)",
        code: 1,
    },
    BadInput {
        what: "--variants 0",
        args: &["run", "{dir}/base.toml", "--variants", "0"],
        error: "error: --variants 0: expected at least 1 variant of each file",
        code: 1,
    },
    BadInput {
        what: "an unknown mode",
        args: &["run", "{dir}/base.toml", "--mode", "fast"],
        error: "error: invalid value 'fast' for '--mode <MODE>'\n  [possible values: lockstep, realtime]",
        code: 2,
    },
    BadInput {
        what: "a word for a number",
        args: &["run", "{dir}/base.toml", "--latency-frames", "abc"],
        error: "error: invalid value 'abc' for '--latency-frames <LATENCY_FRAMES>': invalid digit found in string",
        code: 2,
    },
    BadInput {
        what: "an unknown perception precision",
        args: &["run", "{dir}/base.toml", "--precision", "fp16"],
        error: "error: invalid value 'fp16' for '--precision <PRECISION>': invalid precision: \"fp16\": expected fp32, int8-static or int8-dynamic",
        code: 2,
    },
    BadInput {
        what: "a face refresh of zero",
        args: &["run", "{dir}/base.toml", "--face-refresh", "0"],
        error: "error: --face-refresh: 0; expected at least 1 (frames between a track's face searches)",
        code: 1,
    },
    BadInput {
        what: "following on crops with a zero detector interval",
        args: &["run", "{dir}/base.toml", "--follow", "0"],
        error: "error: --follow: 0; expected off or at least 1 (frames between multi-person detections)",
        code: 1,
    },
    BadInput {
        what: "following on crops with neither off nor a number",
        args: &["run", "{dir}/base.toml", "--follow", "never"],
        error: "error: invalid value 'never' for '--follow <N|off>': \"never\": expected off or a number of frames",
        code: 2,
    },
    BadInput {
        what: "an unknown face model",
        args: &["run", "{dir}/base.toml", "--face-model", "side"],
        error: "error: invalid value 'side' for '--face-model <FACE_MODEL>': invalid face model: \"side\": expected back or front",
        code: 2,
    },
    BadInput {
        what: "no runner at all",
        args: &["run", "{dir}/base.toml", "--jobs", "0"],
        error: "error: --jobs: 0; expected at least 1",
        code: 1,
    },
    BadInput {
        what: "parallel cases in real time",
        args: &[
            "run",
            "{dir}/base.toml",
            "--jobs",
            "2",
            "--mode",
            "realtime",
        ],
        error: "error: --jobs: 2; more than one needs --mode lockstep (real-time runners would compete for the cores)",
        code: 1,
    },
    BadInput {
        what: "an unknown precision for an external perception node",
        args: &[
            "node",
            "perception",
            "--connect",
            "tcp/127.0.0.1:9",
            "--run-id",
            "x",
            "--precision",
            "fp16",
        ],
        error: "error: invalid value 'fp16' for '--precision <PRECISION>': invalid precision: \"fp16\": expected fp32, int8-static or int8-dynamic",
        code: 2,
    },
    BadInput {
        what: "an unknown external node",
        args: &["run", "{dir}/base.toml", "--external", "camera"],
        error: "error: --external camera: expected one of perception, intent, arm",
        code: 1,
    },
    BadInput {
        what: "a user's intent model that does not exist: advice about their path, not the setup",
        args: &["run", "{dir}/base.toml", "--model", "{dir}/missing.onnx"],
        error: "error: --model {dir}/missing.onnx: no such file or folder; expected an intent model folder (from `hri-bench intent train`) or an ONNX file (`*.onnx`, input [batch, 15, 58])",
        code: 1,
    },
    BadInput {
        what: "a report folder that is a file",
        args: &["run", "{dir}/base.toml", "--report", "{dir}/a-file"],
        error: "error: {dir}/a-file: cannot create the folder: File exists (os error 17)",
        code: 1,
    },
    BadInput {
        what: "an unwritable trace path (under a file)",
        args: &[
            "run",
            "{dir}/base.toml",
            "--record",
            "{dir}/a-file/trace.mcap",
        ],
        error: "error: {dir}/a-file: cannot create the folder: File exists (os error 17)",
        code: 1,
    },
    // --- intent models --------------------------------------------------------------------
    BadInput {
        what: "a model folder that does not exist",
        args: &["run", "{dir}/base.toml", "--model", "{dir}/no-model"],
        error: "error: --model {dir}/no-model: no such file or folder; expected an intent model folder (from `hri-bench intent train`) or an ONNX file (`*.onnx`, input [batch, 15, 58])",
        code: 1,
    },
    BadInput {
        what: "an ONNX file that is text",
        args: &["run", "{dir}/base.toml", "--model", "{dir}/text.onnx"],
        error: "error: model file {dir}/text.onnx is not a loadable ONNX model (Load model from {dir}/text.onnx failed:Protobuf parsing failed.): delete it and rerun scripts/setup, or check the file",
        code: 1,
    },
    BadInput {
        what: "an ONNX model with the wrong input shape",
        args: &["run", "{dir}/base.toml", "--model", "{dir}/window-10.onnx"],
        error: "error: {dir}/window-10.onnx: running intent (ONNX): Got invalid dimensions for input: features for the following indices\n index: 1 Got: 15 Expected: 10\n Please fix either the inputs/outputs or the model. (expected input [batch, 15, 58] float)",
        code: 1,
    },
    BadInput {
        what: "an ONNX model with the wrong output shape",
        args: &[
            "run",
            "{dir}/base.toml",
            "--model",
            "{dir}/per-feature.onnx",
        ],
        error: "error: {dir}/per-feature.onnx: output shape [1, 58], expected [batch, 15] (per frame) or [batch] / [batch, 1] (per window)",
        code: 1,
    },
    BadInput {
        what: "a model folder of another version",
        args: &[
            "intent",
            "eval",
            "--data",
            "{dir}/rows.jsonl",
            "--model",
            "{dir}/model-v99",
        ],
        error: "error: {dir}/model-v99/intent-model.json:1: format hri-bench-intent-model v99; expected hri-bench-intent-model v1",
        code: 1,
    },
    BadInput {
        what: "a truncated safetensors file",
        args: &[
            "intent",
            "eval",
            "--data",
            "{dir}/rows.jsonl",
            "--model",
            "{dir}/model-cut",
        ],
        error: "error: {dir}/model-cut/weights.safetensors: cannot load the weights (a file cut short, or not this model's safetensors): tensor gru.new_gate.hidden_transform.bias: data_offsets missing or past the end",
        code: 1,
    },
    BadInput {
        what: "model weights missing",
        args: &[
            "intent",
            "eval",
            "--data",
            "{dir}/rows.jsonl",
            "--model",
            "{dir}/model-no-weights",
        ],
        error: "error: {dir}/model-no-weights/weights.safetensors: model weights missing",
        code: 1,
    },
    BadInput {
        what: "a model header that is not JSON",
        args: &[
            "intent",
            "eval",
            "--data",
            "{dir}/rows.jsonl",
            "--model",
            "{dir}/model-bad-json",
        ],
        error: "error: {dir}/model-bad-json/intent-model.json:1: EOF while parsing a value at line 1 column 36",
        code: 1,
    },
    BadInput {
        what: "an intent model given as MINT-RVAE",
        args: &[
            "intent",
            "rvae",
            "sample",
            "--model",
            "{dir}/model",
            "--out",
            "{dir}/samples.jsonl",
        ],
        error: "error: {dir}/model/mint-rvae.json: missing: the folder holds intent-model.json instead (a model of the other kind)",
        code: 1,
    },
    BadInput {
        what: "a MINT-RVAE window stride of zero",
        args: &[
            "intent",
            "rvae",
            "train",
            "--data",
            "{dir}/rows.jsonl",
            "--out",
            "{dir}/rvae",
            "--stride",
            "0",
        ],
        error: "error: invalid value '0' for '--stride <STRIDE>': expected 1 or more (1 takes every window, 15 non-overlapping chunks)",
        code: 2,
    },
    // --- detector files -------------------------------------------------------------------
    BadInput {
        what: "detector file without its [detector] table",
        args: &[
            "run",
            "{dir}/base.toml",
            "--detector",
            "{dir}/detector-flat.toml",
        ],
        error: "error: {dir}/detector-flat.toml: 2:1: unknown field `k_run`, expected `detector`",
        code: 1,
    },
    BadInput {
        what: "detector file: a string for τ",
        args: &[
            "run",
            "{dir}/base.toml",
            "--detector",
            "{dir}/detector-string.toml",
        ],
        error: "error: {dir}/detector-string.toml: 2:7: invalid type: string \"x\", expected f64",
        code: 1,
    },
    BadInput {
        what: "detector file: τ out of range",
        args: &[
            "run",
            "{dir}/base.toml",
            "--detector",
            "{dir}/detector-tau.toml",
        ],
        error: "error: {dir}/detector-tau.toml: invalid detector tau: 3; expected a probability in [0, 1]",
        code: 1,
    },
    // --- traces ---------------------------------------------------------------------------
    BadInput {
        what: "replay of a file that is not MCAP",
        args: &["replay", "{dir}/base.toml"],
        error: "error: {dir}/base.toml: not an MCAP file: it does not start with the MCAP magic bytes",
        code: 1,
    },
    BadInput {
        what: "replay of an empty file",
        args: &["replay", "{dir}/empty.mcap"],
        error: "error: {dir}/empty.mcap: not an MCAP file: it does not start with the MCAP magic bytes",
        code: 1,
    },
    BadInput {
        what: "a trace of another format version",
        args: &["replay", "{dir}/format-99.mcap"],
        error: "error: {dir}/format-99.mcap: trace format 99; this hri-bench (v0.1.0) reads trace formats 1 and 2: replay it with the hri-bench that wrote it, or record it again",
        code: 1,
    },
    BadInput {
        what: "a trace without a format record",
        args: &["replay", "{dir}/no-format.mcap"],
        error: "error: {dir}/no-format.mcap: no hri-bench trace-format record before the first message: not written by hri-bench, or by a version before trace format 1; record it again",
        code: 1,
    },
    BadInput {
        what: "replay with a face refresh of zero",
        args: &["replay", "{dir}/no-case.mcap", "--face-refresh", "0"],
        error: "error: --face-refresh: 0; expected at least 1 (frames between a track's face searches)",
        code: 1,
    },
    BadInput {
        what: "a trace without cases",
        args: &["replay", "{dir}/no-case.mcap"],
        error: "error: {dir}/no-case.mcap: no /run/case in this trace (record it with `hri-bench run --record`)",
        code: 1,
    },
    BadInput {
        what: "trace check of a missing file",
        args: &["trace", "check", "{dir}/missing.mcap"],
        error: "error: {dir}/missing.mcap: cannot read: No such file or directory (os error 2)",
        code: 1,
    },
    // --- URDF -----------------------------------------------------------------------------
    BadInput {
        what: "a URDF that is not XML",
        args: &["robot", "info", "{dir}/base.toml"],
        error: "error: {dir}/base.toml:1:1: invalid XML: unknown token at 1:1",
        code: 1,
    },
    BadInput {
        what: "a URDF joint naming a missing parent link",
        args: &[
            "robot",
            "info",
            "{repo}/robot/tests/fixtures/missing_parent.urdf",
        ],
        error: "error: {repo}/robot/tests/fixtures/missing_parent.urdf:7: joint 'hinge' names parent link 'bsae', which does not exist",
        code: 1,
    },
    // --- feature rows ---------------------------------------------------------------------
    BadInput {
        what: "an empty rows file",
        args: &[
            "intent",
            "train",
            "--data",
            "{dir}/empty.jsonl",
            "--out",
            "{dir}/never",
        ],
        error: "error: {dir}/empty.jsonl: no rows",
        code: 1,
    },
    BadInput {
        what: "a rows line of another format",
        args: &[
            "intent",
            "train",
            "--data",
            "{dir}/other.jsonl",
            "--out",
            "{dir}/never",
        ],
        error: "error: {dir}/other.jsonl:1: format is null; expected \"hri-bench-frames\"",
        code: 1,
    },
    BadInput {
        what: "a CSV without the expected columns",
        args: &[
            "intent",
            "train",
            "--data",
            "{dir}/columns.csv",
            "--out",
            "{dir}/never",
        ],
        error: "error: {dir}/columns.csv:1: missing column 'sequence' (expected sequence, environment, track, frame, time, the 58 feature columns nose_x … emotion_neutral, label)",
        code: 1,
    },
    BadInput {
        what: "an unknown architecture",
        args: &[
            "intent",
            "train",
            "--data",
            "{dir}/rows.jsonl",
            "--out",
            "{dir}/never",
            "--arch",
            "rnn",
        ],
        error: "error: invalid value 'rnn' for '--arch <ARCH>'\n  [possible values: gru, lstm, transformer]",
        code: 2,
    },
    // --- compare, tune, dataset, render, perceive -----------------------------------------
    BadInput {
        what: "compare: a report folder that does not exist",
        args: &["compare", "{dir}/no-report", "{dir}/no-report"],
        error: "error: {dir}/no-report: cannot read: No such file or directory (os error 2)",
        code: 1,
    },
    BadInput {
        what: "compare: a report.json that is not JSON",
        args: &["compare", "{dir}/bad-report", "{dir}/bad-report"],
        error: "error: {dir}/bad-report/report.json: not an hri-bench report.json: EOF while parsing an object at line 2 column 0",
        code: 1,
    },
    BadInput {
        what: "compare: a negative threshold",
        args: &[
            "compare",
            "{dir}/bad-report",
            "{dir}/bad-report",
            "--max-detection-drop=-2",
        ],
        error: "error: --max-detection-drop -2: expected a number of at least 0",
        code: 1,
    },
    BadInput {
        what: "compare: a latency that is not a duration",
        args: &[
            "compare",
            "{dir}/bad-report",
            "{dir}/bad-report",
            "--max-latency-regression",
            "soon",
        ],
        error: "error: --max-latency-regression \"soon\": expected a duration such as 100ms or 0.1s",
        code: 1,
    },
    BadInput {
        what: "tune: a reversed τ range",
        args: &["tune", "{dir}/base.toml", "--tau", "0.9:0.3:0.05"],
        error: "error: --tau \"0.9:0.3:0.05\": expected start <= end and a positive step",
        code: 1,
    },
    BadInput {
        what: "tune: k_run from 0",
        args: &["tune", "{dir}/base.toml", "--k-run", "0:5"],
        error: "error: --k-run and --window values must be at least 1",
        code: 1,
    },
    BadInput {
        what: "tune: a negative false-alarm budget",
        args: &["tune", "{dir}/base.toml", "--max-false-alarms-per-min=-1"],
        error: "error: --max-false-alarms-per-min -1: expected a rate of at least 0 per minute",
        code: 1,
    },
    BadInput {
        what: "dataset: negative noise",
        args: &[
            "dataset",
            "--suite",
            "{dir}/base.toml",
            "--out",
            "{dir}/never",
            "--oracle",
            "--noise=-0.1",
        ],
        error: "error: --noise: -0.1; expected 0–0.5 (fraction of the box height)",
        code: 1,
    },
    BadInput {
        what: "dataset: an output folder that is a file",
        args: &[
            "dataset",
            "--suite",
            "{dir}/base.toml",
            "--out",
            "{dir}/a-file",
            "--oracle",
        ],
        error: "error: {dir}/a-file: cannot create the folder: File exists (os error 17)",
        code: 1,
    },
    BadInput {
        what: "render: an unknown expression",
        args: &[
            "render",
            "--expression",
            "furious",
            "--out",
            "{dir}/never.png",
        ],
        error: "error: unknown expression 'furious'; known: neutral, happy, surprise, sad, angry, fear, disgust",
        code: 1,
    },
    BadInput {
        what: "render: an image 0 px wide",
        args: &["render", "--width", "0", "--out", "{dir}/never.png"],
        error: "error: invalid image size: 0×480; both sides must be at least 1 px",
        code: 1,
    },
    BadInput {
        what: "render: a person behind the camera",
        args: &["render", "--distance=-5", "--out", "{dir}/never.png"],
        error: "error: --distance: -5; expected more than 0.3 m",
        code: 1,
    },
    BadInput {
        what: "perceive: an image that is not PNG",
        args: &["perceive", "{dir}/base.toml"],
        error: "error: {dir}/base.toml: not a readable PNG: Invalid PNG signature.",
        code: 1,
    },
    BadInput {
        what: "perceive: an image that does not exist",
        args: &["perceive", "{dir}/missing.png"],
        error: "error: {dir}/missing.png: No such file or directory (os error 2)",
        code: 1,
    },
];

/// Rows for a tiny model: 4 tracks of 30 frames.
fn rows() -> Vec<FrameRow> {
    let mut out = Vec::new();
    for track in 0..4u32 {
        for frame in 0..30u32 {
            let positive = frame >= 15 && track % 2 == 0;
            let mut features = [0.3f32; FEATURE_DIM];
            features[0] = if positive { 0.8 } else { 0.2 };
            out.push(FrameRow {
                sequence: format!("seq-{track}"),
                environment: "library".into(),
                track: 0,
                frame,
                time: f64::from(frame) / 15.0,
                features,
                label: u8::from(positive),
            });
        }
    }
    out
}

/// An intent ONNX model reducing the features with `axes`, input `[batch, window, 58]`.
fn onnx_model(window: u64, axes: &[i64]) -> Vec<u8> {
    model(
        vec![node(
            "ReduceMean",
            &["features"],
            &["probability"],
            vec![ints_attribute("axes", axes), int_attribute("keepdims", 0)],
        )],
        vec![value_info("features", &[0, window, FEATURE_DIM as u64])],
        vec![value_info("probability", &[0, 0])],
    )
}

/// An MCAP file with one message on `topic`, and the trace-format record when `format` is
/// given.
fn mcap_file(path: &Path, format: Option<&str>, topic: &str) {
    let mut writer = mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(path).unwrap(),
    ))
    .unwrap();
    if let Some(format) = format {
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "hri-bench".into(),
                metadata: BTreeMap::from([("trace_format".to_owned(), format.to_owned())]),
            })
            .unwrap();
    }
    let schema = writer
        .add_schema("object", "jsonschema", br#"{"type":"object"}"#)
        .unwrap();
    let channel = writer
        .add_channel(schema, topic, "json", &BTreeMap::new())
        .unwrap();
    writer
        .write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channel,
                sequence: 1,
                log_time: 0,
                publish_time: 0,
            },
            b"{}",
        )
        .unwrap();
    writer.finish().unwrap();
}

fn write(path: PathBuf, bytes: impl AsRef<[u8]>) {
    std::fs::write(path, bytes).unwrap();
}

fn copy_model(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), to.join(entry.file_name())).unwrap();
    }
}

/// Writes every bad file under `dir` (and the valid ones they are made from).
fn prepare(dir: &Path) {
    if dir.exists() {
        std::fs::remove_dir_all(dir).unwrap();
    }
    std::fs::create_dir_all(dir.join("empty-folder")).unwrap();
    std::fs::create_dir_all(dir.join("bad-report")).unwrap();
    write(dir.join("base.toml"), SCENARIO);
    for (file, line, replacement) in SCENARIO_EDITS {
        assert!(
            SCENARIO.contains(line),
            "{file}: `{line}` is not in SCENARIO"
        );
        write(dir.join(file), SCENARIO.replacen(line, replacement, 1));
    }
    write(dir.join("empty.toml"), "");
    write(dir.join("binary.toml"), [0xff, 0xfe, 0x00, 0x80, 0x81]);
    write(dir.join("a-file"), "a file where a folder is expected");
    write(dir.join("text.onnx"), "not a protobuf");
    write(dir.join("window-10.onnx"), onnx_model(10, &[2]));
    write(dir.join("per-feature.onnx"), onnx_model(15, &[1]));
    write(dir.join("detector-flat.toml"), "tau = 0.5\nk_run = 7\n");
    write(
        dir.join("detector-string.toml"),
        "[detector]\ntau = \"x\"\nk_run = 7\n",
    );
    write(
        dir.join("detector-tau.toml"),
        "[detector]\ntau = 3.0\nk_run = 7\n",
    );
    write(dir.join("empty.mcap"), "");
    mcap_file(&dir.join("format-99.mcap"), Some("99"), "/run/case");
    mcap_file(&dir.join("no-format.mcap"), None, "/run/case");
    mcap_file(&dir.join("no-case.mcap"), Some("1"), "/arm/state");
    write(dir.join("empty.jsonl"), "");
    write(dir.join("other.jsonl"), "{\"case\": \"a\"}\n");
    write(dir.join("columns.csv"), "a,b,c\n1,2,3\n");
    write(dir.join("bad-report/report.json"), "{\n");

    // A tiny trained model, and folders broken in one way each.
    let rows_file = dir.join("rows.jsonl");
    write_jsonl(&rows_file, &rows()).unwrap();
    let model_dir = dir.join("model");
    let output = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args([
            "intent", "train", "--arch", "gru", "--hidden", "8", "--epochs", "1", "--data",
        ])
        .arg(&rows_file)
        .arg("--out")
        .arg(&model_dir)
        .output()
        .unwrap();
    common::assert_succeeded(&output);
    let header = std::fs::read_to_string(model_dir.join("intent-model.json")).unwrap();
    assert!(header.contains("\"version\": 1"), "{header}");
    let v99 = dir.join("model-v99");
    copy_model(&model_dir, &v99);
    write(
        v99.join("intent-model.json"),
        header.replacen("\"version\": 1", "\"version\": 99", 1),
    );
    let cut = dir.join("model-cut");
    copy_model(&model_dir, &cut);
    let weights = std::fs::read(model_dir.join("weights.safetensors")).unwrap();
    write(
        cut.join("weights.safetensors"),
        &weights[..weights.len() / 3],
    );
    let no_weights = dir.join("model-no-weights");
    copy_model(&model_dir, &no_weights);
    std::fs::remove_file(no_weights.join("weights.safetensors")).unwrap();
    let bad_json = dir.join("model-bad-json");
    copy_model(&model_dir, &bad_json);
    write(
        bad_json.join("intent-model.json"),
        "{\"format\": \"hri-bench-intent-model\",",
    );
}

/// Runs the bench with `args`; its exit status and stderr, or `None` if it ran past `limit`.
fn run_bench(args: &[String], xdg: &Path, limit: Duration) -> Option<(Option<i32>, String)> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args(args)
        .env("XDG_RUNTIME_DIR", xdg)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            let output = child.wait_with_output().unwrap();
            return Some((
                output.status.code(),
                String::from_utf8_lossy(&output.stderr).into_owned(),
            ));
        }
        if started.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The bench's error: the `error:` lines of stderr, without the graphics stack's own.
fn error_lines(stderr: &str) -> String {
    let mut lines = Vec::new();
    let mut in_error = false;
    for line in stderr.lines() {
        if line.starts_with("error: ") {
            in_error = !line.contains("EGL");
            if in_error {
                lines.push(line.to_owned());
            }
        } else if in_error && line.starts_with(' ') && !line.trim().is_empty() {
            // ONNX Runtime's messages go on over several indented lines.
            lines.push(line.to_owned());
        } else {
            in_error = false;
        }
    }
    lines.join("\n")
}

#[test]
fn every_bad_input_fails_fast_with_its_exact_error() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("bad_inputs");
    prepare(&dir);
    let xdg = dir.join("xdg");
    std::fs::create_dir_all(&xdg).unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&xdg, std::fs::Permissions::from_mode(0o700)).unwrap();
    }
    let repo = package_dir().display().to_string();
    let fill = |text: &str| {
        text.replace("{dir}", &dir.display().to_string())
            .replace("{repo}", &repo)
    };

    // The base scenario is valid: each edit's error is that edit's.
    let base = [
        "dataset",
        "--suite",
        "{dir}/base.toml",
        "--out",
        "{dir}/base-rows",
        "--oracle",
    ]
    .map(fill);
    let (code, stderr) = run_bench(&base, &xdg, Duration::from_secs(300)).unwrap();
    assert_eq!(code, Some(0), "the base scenario must be valid: {stderr}");

    let mut names = std::collections::BTreeSet::new();
    let mut failures = Vec::new();
    for input in BAD_INPUTS {
        assert!(names.insert(input.what), "listed twice: {}", input.what);
        let args: Vec<String> = input.args.iter().map(|a| fill(a)).collect();
        // Fail fast: a bad input is refused before any frame is rendered.
        let Some((code, stderr)) = run_bench(&args, &xdg, Duration::from_secs(60)) else {
            failures.push(format!("{}: still running after 60 s", input.what));
            continue;
        };
        let expected = fill(input.error);
        let got = error_lines(&stderr);
        if got != expected || code != Some(input.code) {
            failures.push(format!(
                "{}: hri-bench {}\n  expected (exit {}): {expected}\n  got      (exit {code:?}): {got}",
                input.what,
                args.join(" "),
                input.code
            ));
        }
        assert!(
            !dir.join("never").exists(),
            "{}: wrote its output",
            input.what
        );
    }
    assert!(BAD_INPUTS.len() >= 40, "{} bad inputs", BAD_INPUTS.len());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// `scripts/setup` refuses an option it does not know, or a stage it does not have, before it
/// installs or downloads anything: exit 2 and one `error:` line naming what it expected.
#[test]
fn the_setup_script_refuses_an_unknown_option_or_stage() {
    let script = package_dir().join("scripts/setup");
    let cases: &[(&[&str], &str)] = &[
        (
            &["--stage", "tests"],
            "[setup] error: --stage needs build, runtime or all, got \"tests\"",
        ),
        (
            &["--stage"],
            "[setup] error: --stage needs build, runtime or all, got \"\"",
        ),
        (
            &["--fast"],
            "[setup] error: unknown option --fast (expected --peer or --stage build|runtime|all)",
        ),
    ];
    for (args, expected) in cases {
        let output = Command::new("bash")
            .arg(&script)
            .args(*args)
            // An empty cache: were the option taken, the script would start installing.
            .env(
                "HRI_BENCH_CACHE",
                PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("no-setup"),
            )
            .output()
            .unwrap();
        assert_eq!(output.status.code(), Some(2), "scripts/setup {args:?}");
        assert_eq!(
            String::from_utf8_lossy(&output.stderr).trim_end(),
            *expected
        );
        assert!(
            output.stdout.is_empty(),
            "scripts/setup {args:?} printed {:?}",
            output.stdout
        );
    }
}

/// A value of `HRI_BENCH_SIMD` other than avx512, avx2 or none is refused before anything
/// runs (not read as unset in the middle of a training), with the variable and what it takes.
#[test]
fn an_unknown_simd_cap_is_refused() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("bad_simd");
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("never");
    let output = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args(["dataset", "--suite"])
        .arg(package_dir().join("scenarios/training"))
        .arg("--oracle")
        .arg("--out")
        .arg(&out)
        .env("HRI_BENCH_SIMD", "avx3")
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(1));
    assert_eq!(
        error_lines(&String::from_utf8_lossy(&output.stderr)),
        "error: invalid environment: HRI_BENCH_SIMD=avx3: expected avx512, avx2 or none"
    );
    assert!(!out.exists(), "wrote its output");
}
