//! Tools over the loop: generating cases, searching for a detector's failures and adding them
//! to a suite, checking a suite's scripts, merging shards' reports, sweeping the decision rule,
//! and the rerunnable benchmarks.

pub mod bench;
pub mod check;
pub mod generate;
pub mod merge;
pub mod search;
pub mod suite_add;
pub mod tune;
