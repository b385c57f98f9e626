//! Tools over the loop: sweeping the decision rule, and the rerunnable benchmarks.

pub mod bench;
pub mod tune;
