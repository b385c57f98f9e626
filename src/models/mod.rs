//! The intent models the bench makes: feature rows from scenario cases, training, the pinned
//! default model.

pub mod dataset;
pub mod default_model;
pub mod export;
pub mod training;
