//! # hri-bench
//!
//! The closed loop of the bench, as a library, in layers that follow the data:
//!
//! - [`wire`]: what travels and is kept — every topic and message ([`wire::topics`]), the
//!   loopback Zenoh session ([`wire::bus`]) and the MCAP traces ([`wire::trace`]);
//! - [`running`]: a scenario case becomes a simulated world ([`hri_sim::World`]) whose frames
//!   the [`running::runner`] publishes to the perception, intent and arm nodes
//!   ([`running::nodes`]); [`running::suite`] runs many cases on one set of nodes and
//!   [`running::replay`] reruns perception and intent on a trace;
//! - [`reporting`]: the answers scored against the script's truth ([`reporting::score`]), the
//!   suite's report, comparisons, intervals, pages, charts and contact sheets;
//! - [`models`]: feature rows, training and the pinned default intent model;
//! - [`tools`]: tuning the decision rule ([`tools::tune`]) and the benchmarks
//!   ([`tools::bench`]).
//!
//! The `hri-bench` binary only parses arguments, shows progress and prints; everything it runs
//! is here.
//!
//! ```no_run
//! # fn main() -> hri_bench::Result<()> {
//! use hri_bench::running::suite::{SuiteOptions, load_cases, run_suite};
//! let cases = load_cases("scenarios/suites/library/direct-approach.toml".as_ref(), Some(1), 0)?;
//! let model = hri_bench::models::default_model::ensure()?;
//! let run = run_suite("demo", &cases, &SuiteOptions::new(model), &indicatif::ProgressBar::hidden())?;
//! println!("{}", run.report.markdown());
//! # Ok(())
//! # }
//! ```

// Long functions are split along their steps: one screen a function.
#![warn(clippy::too_many_lines)]

pub mod error;
pub mod models;
pub mod paths;
pub mod process;
pub mod progress;
pub mod reporting;
pub mod running;
pub mod tools;
pub mod wire;

pub use error::{Context, Error, Result};
