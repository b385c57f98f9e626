//! Tools over the loop: checking a suite's scripts, sweeping the decision rule, and the
//! rerunnable benchmarks.

pub mod bench;
pub mod check;
pub mod tune;
