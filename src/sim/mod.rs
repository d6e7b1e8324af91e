//! The simulation layer: grains as systems with events ([`GrainSystem`]), the run loop over a
//! scene's grains ([`run_scene`]) and the records it produces.

mod grain;
mod progress;
mod records;
mod run;
mod slot;
mod world;

pub use grain::{guard, GrainCounters, GrainSystem, HopRecord, CONTACT_HOP};
pub use progress::Progress;
pub use records::{
    replay, CollectSink, CollisionRecord, CollisionStats, CollisionTally, GrainEnd, GrainRun,
    LastingContact, RecordSink, RunCounters, RunOutput, TrajectorySample, WorldOutput,
    LASTING_CONTACT, LASTING_LISTED,
};
pub use run::{
    release_state, run_scene, run_scene_with_progress, simulate_scene, simulate_scene_into,
    simulate_scene_with_progress, SimError,
};
pub use world::{run_world, CASCADE_MAX};

/// Random streams. Every stream is ChaCha8 keyed by the scene's seed; the stream number says
/// whose it is, so no two users share one: grain `i`'s bed draws use stream `i`, its release
/// jitter `RELEASE_STREAM | i`, and the collision that is grain `a`'s `k`-th resolved contact
/// (`a` the pair's lower index) uses `PAIR_STREAM | a << 32 | k`.
pub const RELEASE_STREAM: u64 = 1 << 62;
/// See [`RELEASE_STREAM`].
pub const PAIR_STREAM: u64 = 1 << 63;
