//! Analysis, pure: plain slices and records in, numbers and pictures out — hop statistics
//! ([`stats`]), the paper's power-law regressions ([`regression`]), seeded bootstrap intervals
//! over replicates ([`bootstrap`]), its figures ([`figures`])
//! and the experimental collision analysis ([`calibration`]). It imports nothing else of the
//! crate: simulations feed it from above (`sim`, `studies`), and the files it is written to
//! are `io`'s.

pub mod bootstrap;
pub mod calibration;
pub mod eiv;
pub mod figures;
pub mod published;
pub mod regression;
pub mod sketch;
pub mod stats;

pub use regression::{fit_power_law, FitError, PowerLawFit};
pub use sketch::{LogHistogram, StreamingSummary};
pub use stats::Summary;
