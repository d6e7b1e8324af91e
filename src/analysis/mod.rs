//! Analysis of simulation records: hop statistics (and, in later issues, regressions,
//! figures, calibration). Reads plain records; never reaches into a running simulation.

pub mod stats;

pub use stats::Summary;
