//! Files out: the atomic output-set writer ([`OutputSet`], [`write_atomic`]), the files of a run
//! ([`write_run`]: `summary.json`, `hops.csv`, `collisions.csv`, `trajectories.csv`), the files
//! of a calibration ([`write_calibration`]) and the encoders they share ([`to_csv`],
//! [`to_json`], [`write_json_atomic`]). Nothing below `io` and `studies` imports this module.

mod calibration;
mod run;
mod set;
mod spill;

use std::path::Path;

use serde::Serialize;

pub use calibration::{write_calibration, write_calibration_into};
pub use run::{
    write_run, write_run_into, HopStats, HopStatsBuilder, HopStatsPhysical, Numbers, RunSummary,
    RunWriter, SummaryCounters,
};
pub use set::{entry_kind, write_atomic, Abandon, EncodeError, OutputError, OutputSet};

/// The files `saltation run` writes ([`write_run`]).
pub const RUN_FILES: &[&str] = &[
    "summary.json",
    "hops.csv",
    "collisions.csv",
    "trajectories.csv",
];
/// The files `saltation calibrate --out` writes.
pub const CALIBRATE_FILES: &[&str] = &[
    "calibration.json",
    "collisions_analysed.csv",
    "collision.toml",
    "k.png",
    "phi.png",
    "beta.png",
    "beta_fits.png",
];
/// The files `saltation accuracy` writes.
pub const ACCURACY_FILES: &[&str] = &[
    "work_precision.csv",
    "work_precision.png",
    "accuracy.md",
    "accuracy.json",
];
/// The files `saltation reproduce` writes (merged into its directory).
pub const REPRODUCE_FILES: &[&str] = &[
    "fig11.png",
    "fig12.png",
    "fig13.png",
    "fig_published.png",
    "report.json",
    "report.md",
];
/// The files `saltation study readings` writes (merged into its directory).
pub const READINGS_FILES: &[&str] = &["readings.json", "readings.csv", "report.md", "readings.png"];
/// The files `saltation study sensitivity` writes (merged into its directory).
pub const SENSITIVITY_FILES: &[&str] = &[
    "sensitivity.json",
    "sensitivity.csv",
    "report.md",
    "morris.png",
];

/// Encodes records as CSV with a header row.
pub fn to_csv<T: Serialize>(
    path: &Path,
    rows: impl IntoIterator<Item = T>,
) -> Result<Vec<u8>, OutputError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).map_err(|e| OutputError::encode(path, e))?;
    }
    w.into_inner()
        .map_err(|e| OutputError::encode(path, e.into_error()))
}

/// Encodes `value` as pretty-printed JSON with a trailing newline: the bytes of every JSON file
/// the crate writes (`summary.json`, `report.json`, `accuracy.json`, `calibration.json`).
/// `path` names the file in an error.
pub fn to_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<Vec<u8>, OutputError> {
    let mut json = serde_json::to_vec_pretty(value).map_err(|e| OutputError::encode(path, e))?;
    json.push(b'\n');
    Ok(json)
}

/// Writes `value` to `path` as [`to_json`] encodes it, atomically ([`write_atomic`]).
pub fn write_json_atomic<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<(), OutputError> {
    write_atomic(path, &to_json(path, value)?)
}
