//! Evaluation: the stress suite (every solver against the ground truth,
//! relative to each case's conditioning), the error-against-run-time
//! report, and their charts.

pub(crate) mod chart;
pub(crate) mod clock;
pub mod probe;
pub mod report;
pub mod stress;
