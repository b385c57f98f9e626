//! # hri-bench
//!
//! The closed loop of the bench, as a library: a scenario case becomes a simulated world
//! ([`hri_sim::World`]), whose frames the [`runner`] publishes on a loopback Zenoh bus ([`bus`],
//! every topic and message in [`topics`]) to the perception, intent and arm nodes ([`nodes`]);
//! their answers are scored against the script's truth ([`score`], [`report`]) and every
//! message is written to an MCAP trace ([`trace`]). [`suite`] runs many cases on one set of
//! nodes; [`replay`] reruns perception and intent on a trace; [`dataset`], [`training`] and
//! [`default_model`] make the intent model the bench ships; [`tune`] sweeps the decision rule
//! over recorded probabilities; [`plot`] draws the charts.
//!
//! The `hri-bench` binary only parses arguments, shows progress and prints; everything it runs
//! is here.
//!
//! ```no_run
//! # fn main() -> hri_bench::Result<()> {
//! use hri_bench::suite::{SuiteOptions, load_cases, run_suite};
//! let cases = load_cases("scenarios/suites/library/direct-approach.toml".as_ref(), Some(1), 0)?;
//! let model = hri_bench::default_model::ensure()?;
//! let run = run_suite("demo", &cases, &SuiteOptions::new(model), &indicatif::ProgressBar::hidden())?;
//! println!("{}", run.report.markdown());
//! # Ok(())
//! # }
//! ```

pub mod bench;
pub mod bus;
pub mod cases;
pub mod compare;
pub mod contact_sheet;
pub mod dataset;
pub mod default_model;
pub mod digest;
pub mod error;
pub mod fixtures;
pub mod html;
pub mod nodes;
pub mod onnx_intent;
pub mod output;
pub mod paths;
pub mod plot;
pub mod process;
pub mod progress;
pub mod quantized;
pub mod replay;
pub mod report;
pub mod runner;
pub mod score;
pub mod snapshot;
pub mod stats;
pub mod suite;
pub mod timeline;
pub mod topics;
pub mod trace;
pub mod training;
pub mod tune;

pub use error::{Context, Error, Result};
