//! Tools over the loop: generating cases, checking a suite's scripts, merging shards' reports, sweeping the
//! decision rule, and the rerunnable benchmarks.

pub mod bench;
pub mod check;
pub mod generate;
pub mod merge;
pub mod tune;
