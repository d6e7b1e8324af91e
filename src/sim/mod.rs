//! The simulation layer: grains as systems with events ([`GrainSystem`]), the run loop over a
//! scene's grains ([`run_scene`]) and the records it produces.

mod grain;
mod run;

pub use grain::{guard, GrainCounters, GrainSystem, HopRecord};
pub use run::{run_scene, GrainRun, RunCounters, RunOutput, SimError, TrajectorySample};
