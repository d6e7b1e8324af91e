//! The project's studies, each one command: [`reproduce`] (the paper's figures and fits),
//! [`accuracy`] (work–precision of every integrator), [`canonical`] (the canonical problems
//! `flight` and `hop` of `bench-problem`), [`sweep`] and [`merge`] (ensembles over seeds and
//! scene keys, in shards for Slurm job arrays) and [`synth`] (synthetic collision measurements for
//! `calibrate`). They sit on top of everything else: nothing in the library imports them.
//!
//! A long study reports its progress to a [`ProgressSink`] and draws nothing itself; the
//! command line shows it as a bar.

pub mod accuracy;
pub mod canonical;
pub mod merge;
pub mod readings;
pub mod reproduce;
pub mod sensitivity;
pub mod sweep;
pub mod synth;

/// Where a long study reports how far it got (the CLI draws a bar from it; the library draws
/// nothing). Called from the study's worker threads, hence `Sync`.
pub trait ProgressSink: Sync {
    /// The work begins: `total` steps, each one of `what` (e.g. `"runs"`).
    fn start(&self, total: u64, what: &str);
    /// `n` more steps are done.
    fn inc(&self, n: u64);
    /// The work is done.
    fn finish(&self);
}

/// A [`ProgressSink`] that ignores everything.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NoProgress;

impl ProgressSink for NoProgress {
    fn start(&self, _total: u64, _what: &str) {}
    fn inc(&self, _n: u64) {}
    fn finish(&self) {}
}
