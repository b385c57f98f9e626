//! Tools over the loop: checking a suite's scripts, merging shards' reports, sweeping the
//! decision rule, and the rerunnable benchmarks.

pub mod bench;
pub mod check;
pub mod merge;
pub mod tune;
