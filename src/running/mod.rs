//! Running cases: scenario files as cases (and whether they can judge a detector), the frame loop and its nodes, suites of cases,
//! camera faults injected into the frames, replays of traces, the fixture detectors, ONNX intent models and int8 perception networks
//! the nodes run, and where a frame's time goes.

pub mod binding;
pub mod cases;
pub mod faults;
pub mod fixtures;
pub mod nodes;
pub mod onnx_intent;
pub mod planted;
pub mod quantized;
pub mod replay;
pub mod runner;
pub mod snapshot;
pub mod suite;
pub mod timeline;
