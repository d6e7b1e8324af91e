//! Analysis of simulation records: hop statistics (and, in later issues, regressions,
//! figures, calibration). Reads plain records; never reaches into a running simulation.

pub mod calibration;
pub mod figures;
pub mod regression;
pub mod stats;

pub use regression::{fit_power_law, FitError, PowerLawFit};
pub use stats::Summary;
