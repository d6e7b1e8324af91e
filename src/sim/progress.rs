//! Progress of a running simulation, shared with whoever watches it (the CLI's progress bar)
//! and a way to stop it early (Ctrl-C): a few atomics, updated by the simulation at most once
//! per step, read from any thread.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Progress of one run: simulated time over the run's span, hops completed, and a cancel
/// flag. `Progress::default()` is a fresh one; share it by reference.
#[derive(Debug, Default)]
pub struct Progress {
    /// Simulated time summed over the grains, in units of 1 µs.
    micros_done: AtomicU64,
    /// Total simulated time the run will take, in units of 1 µs (set at the start).
    micros_total: AtomicU64,
    hops: AtomicU64,
    grains: AtomicU64,
    cancelled: AtomicBool,
}

impl Progress {
    /// A fresh progress record.
    pub fn new() -> Self {
        Self::default()
    }

    /// Fraction of the simulated time done, in `[0, 1]` (0 before the run starts).
    pub fn fraction(&self) -> f64 {
        let total = self.micros_total.load(Ordering::Relaxed);
        if total == 0 {
            return 0.0;
        }
        (self.micros_done.load(Ordering::Relaxed) as f64 / total as f64).clamp(0.0, 1.0)
    }

    /// Hops completed so far (all grains, counted or not).
    pub fn hops(&self) -> u64 {
        self.hops.load(Ordering::Relaxed)
    }

    /// Grains in the run.
    pub fn grains(&self) -> u64 {
        self.grains.load(Ordering::Relaxed)
    }

    /// Asks the simulation to stop: it returns [`crate::sim::SimError::Cancelled`] soon after.
    pub fn cancel(&self) {
        self.cancelled.store(true, Ordering::Relaxed);
    }

    /// Whether [`Progress::cancel`] was called.
    pub fn is_cancelled(&self) -> bool {
        self.cancelled.load(Ordering::Relaxed)
    }

    pub(crate) fn start(&self, grains: usize, total_seconds: f64) {
        self.grains.store(grains as u64, Ordering::Relaxed);
        self.micros_total
            .store(to_micros(total_seconds).max(1), Ordering::Relaxed);
    }

    /// Adds simulated time (s) and completed hops.
    pub(crate) fn add(&self, seconds: f64, hops: u64) {
        if seconds > 0.0 {
            self.micros_done
                .fetch_add(to_micros(seconds), Ordering::Relaxed);
        }
        if hops > 0 {
            self.hops.fetch_add(hops, Ordering::Relaxed);
        }
    }
}

fn to_micros(seconds: f64) -> u64 {
    (seconds * 1e6).clamp(0.0, u64::MAX as f64 / 4.0) as u64
}
