//! The records a run produces, as the output files show them: per grain ([`GrainRun`]: hops,
//! trajectory samples, counters), per run ([`RunOutput`], [`RunCounters`]), and with
//! grain–grain collisions ([`CollisionRecord`], [`CollisionStats`], [`WorldOutput`]).

use super::grain::{GrainCounters, HopRecord};
use crate::integrators::Counters;

/// One sample of a trajectory, from the continuous output.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, Default)]
pub struct TrajectorySample {
    /// Grain index.
    pub particle: usize,
    /// Time (s).
    pub t: f64,
    /// Position (m).
    pub x: f64,
    /// Height of the centre (m).
    pub z: f64,
    /// Velocity (m/s).
    pub u: f64,
    /// Velocity (m/s).
    pub w: f64,
}

/// What one grain produced.
#[derive(Debug, Clone, PartialEq)]
pub struct GrainRun {
    /// The grain's diameter D (m): its own for a `list` release, else the scene's.
    pub diameter: f64,
    /// Completed hops.
    pub hops: Vec<HopRecord>,
    /// Trajectory samples (empty unless requested).
    pub trajectory: Vec<TrajectorySample>,
    /// Grain counters.
    pub grain: GrainCounters,
    /// Integrator counters.
    pub integrator: Counters,
    /// Whether the grain came to rest.
    pub resting: bool,
}

impl GrainRun {
    /// What a sink is told when the grain is done ([`RecordSink::grain_done`]).
    pub fn end(&self) -> GrainEnd {
        GrainEnd {
            diameter: self.diameter,
            grain: self.grain,
            integrator: self.integrator,
            resting: self.resting,
        }
    }

    /// Hands the whole grain to `sink` as grain `i`: its hops, its samples, its end.
    pub fn hand_to(&self, i: usize, sink: &mut dyn RecordSink) {
        sink.hops(i, self.diameter, &self.hops);
        sink.samples(i, &self.trajectory);
        sink.grain_done(i, &self.end());
    }
}

/// Counters summed over the grains of a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct RunCounters {
    /// Completed hops (all, counted or not).
    pub hops: u64,
    /// Hops entering the statistics.
    pub hops_counted: u64,
    /// Bed impacts.
    pub bed_impacts: u64,
    /// Repeated impacts.
    pub repeated_impacts: u64,
    /// Stops.
    pub stops: u64,
    /// Relaunches.
    pub relaunches: u64,
    /// Surface reflections.
    pub surface_hits: u64,
    /// Grains at rest at the end.
    pub grains_resting: u64,
    /// RHS evaluations.
    pub rhs_evals: u64,
    /// Accepted steps.
    pub steps_accepted: u64,
    /// Rejected steps.
    pub steps_rejected: u64,
    /// Dopri5 stiffness flags.
    pub stiffness_flags: u64,
    /// Jacobians formed by the stiff method (Rodas, or `auto` while on Rodas).
    pub jacobian_evals: u64,
    /// Switches between Dopri5 and Rodas of `method = "auto"`.
    pub method_switches: u64,
}

impl RunCounters {
    /// Counts hops.
    pub fn add_hops(&mut self, hops: &[HopRecord]) {
        self.hops += hops.len() as u64;
        self.hops_counted += hops.iter().filter(|h| h.counted).count() as u64;
    }

    /// Adds a finished grain's counters.
    pub fn add_grain(&mut self, end: &GrainEnd) {
        let (g, i) = (&end.grain, &end.integrator);
        self.bed_impacts += g.bed_impacts;
        self.repeated_impacts += g.repeated_impacts;
        self.stops += g.stops;
        self.relaunches += g.relaunches;
        self.surface_hits += g.surface_hits;
        self.grains_resting += u64::from(end.resting);
        self.rhs_evals += i.rhs_evals;
        self.steps_accepted += i.steps_accepted;
        self.steps_rejected += i.steps_rejected;
        self.stiffness_flags += i.stiffness_flags;
        self.jacobian_evals += i.jacobian_evals;
        self.method_switches += i.method_switches;
    }
}

/// The records of a run, in grain order.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutput {
    /// Per grain.
    pub grains: Vec<GrainRun>,
}

impl RunOutput {
    /// All hops, grain by grain.
    pub fn hops(&self) -> impl Iterator<Item = &HopRecord> {
        self.grains.iter().flat_map(|g| g.hops.iter())
    }

    /// SH/D and SV/u* of the counted hops, grain by grain (the samples every statistic of a
    /// run is computed from). Each hop is normalised by its own grain's diameter; u* is the
    /// scene's.
    pub fn counted_sh_sv(&self, ustar: f64) -> (Vec<f64>, Vec<f64>) {
        self.grains
            .iter()
            .flat_map(|g| g.hops.iter().map(move |h| (g.diameter, h)))
            .filter(|(_, h)| h.counted)
            .map(|(d, h)| (h.sh / d, h.sv / ustar))
            .unzip()
    }

    /// Summed counters.
    pub fn counters(&self) -> RunCounters {
        let mut c = RunCounters::default();
        for g in &self.grains {
            c.add_hops(&g.hops);
            c.add_grain(&GrainEnd {
                diameter: g.diameter,
                grain: g.grain,
                integrator: g.integrator,
                resting: g.resting,
            });
        }
        c
    }
}

/// One grain–grain collision, as written to `collisions.csv` (SI).
#[derive(Debug, Clone, PartialEq, serde::Serialize, Default)]
pub struct CollisionRecord {
    /// Time (s).
    pub t: f64,
    /// First grain (the lower index).
    pub a: usize,
    /// Second grain.
    pub b: usize,
    /// Masses ρs V (kg): the momentum balance uses the grain masses without added mass.
    pub m_a: f64,
    /// See `m_a`.
    pub m_b: f64,
    /// Velocities before (m/s).
    pub ua_before: f64,
    /// See `ua_before`.
    pub wa_before: f64,
    /// See `ua_before`.
    pub ub_before: f64,
    /// See `ua_before`.
    pub wb_before: f64,
    /// Velocities after (m/s).
    pub ua_after: f64,
    /// See `ua_after`.
    pub wa_after: f64,
    /// See `ua_after`.
    pub ub_after: f64,
    /// See `ua_after`.
    pub wb_after: f64,
    /// Angle of the collision normal (A → B) to the x axis (rad).
    pub phi: f64,
    /// Dimensionless angle Φ of Eq. 12 (NaN for the geometric response).
    #[serde(rename = "Phi")]
    pub big_phi: f64,
    /// β.
    pub beta: f64,
    /// Kinetic energy of the pair before and after (J).
    pub ke_before: f64,
    /// See `ke_before`.
    pub ke_after: f64,
}

/// A lasting contact: a streak of one pair's contacts (each within 1 ms of the one before)
/// that reached [`LASTING_CONTACT`] (100) contacts. The model has no resting contact between grains
/// (docs/model.md §5.2): a pair pressed together chatters instead, and a grain pinned between
/// another and the bed makes a hop of each bounce (trial 19: 125 949 contacts in 1 µs, hops of
/// 3 ps). The hops of either grain that overlap the span `[t_first, t_last + 1 ms]` are not
/// counted ([`CollisionStats::hops_in_lasting_contacts`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct LastingContact {
    /// The pair's lower grain index.
    pub a: usize,
    /// The pair's higher grain index.
    pub b: usize,
    /// The streak's first contact (s).
    pub t_first: f64,
    /// Its last contact (s).
    pub t_last: f64,
    /// Its contacts: collisions and touches (contacts where the pair was already moving apart).
    pub contacts: u32,
    /// Of them, collisions.
    pub collisions: u32,
    /// Hops of the two grains that it took out of the statistics (they were counted before).
    pub hops_not_counted: u64,
}

/// Contacts of one pair in a streak from which the streak is a [`LastingContact`] (its grains'
/// hops in it are not counted), and from which a run that runs out of steps (a grain of the
/// pair) or out of its collision budget is said to have met one (`SimError::LastingContact`)
/// rather than only to have run out. Chosen from
/// the streaks measured (18 Dec, streaks of collisions.csv, each contact within 1 ms of the one
/// before): the longest streaks of pairs that part and meet again were 3–4 contacts for 6 mm
/// grains (the dense strip of 10 000 under both responses, 218 590 collisions) and 6 for
/// 0.2 mm grains under the geometric response (30 grains, 79 819 collisions); chatters of
/// pairs pressed together were 31 to 15 790 contacts, and a fine grain pinned under a 2 cm
/// grain whose chatter the run's end cut short 769 (trial 20). Until trial 20 it was 1 000,
/// which left that pinned grain's 683 picosecond hops counted.
pub const LASTING_CONTACT: u32 = 100;

/// Lasting contacts listed in [`CollisionStats::lasting_contact_list`] (the first ones met;
/// all are counted in [`CollisionStats::lasting_contacts`]). Until trial 20, 20: a run of 33
/// lasting contacts listed none of the pair that took its 117 862 hops.
pub const LASTING_LISTED: usize = 1000;

/// Counters of grain–grain collisions in a run.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct CollisionStats {
    /// Collisions.
    pub count: u64,
    /// Collisions a grain takes part in per second of its life: `2 · count / Σ lifetimes`,
    /// a lifetime from the grain's release to the run's end or to its coming to rest.
    pub per_grain_second: f64,
    /// Share of collisions with β > 1 (they add kinetic energy); `None` (`null` in
    /// summary.json) when no collision was resolved, as the other statistics of an empty set
    /// (until 18 Dec 0.0, which a merged mean over seeds then counted as a share).
    pub beta_gt_1_fraction: Option<f64>,
    /// Net kinetic energy added by the collisions with β > 1 (J).
    pub energy_added: f64,
    /// Net change of kinetic energy over all collisions (J).
    pub energy_change: f64,
    /// Synchronisation windows used.
    pub windows: u64,
    /// Lasting contacts met ([`LastingContact`]; 0 in a run whose pairs all part).
    pub lasting_contacts: u64,
    /// Hops that the hop rule counts (`hop ≥ 3`, not relaunched, not cut) but whose flight
    /// overlaps a lasting contact of their grain: recorded in hops.csv with `counted = false`,
    /// left out of `stats` (the chatter of a pinned grain, not saltation).
    pub hops_in_lasting_contacts: u64,
    /// The first [`LASTING_LISTED`] lasting contacts, in the order they became lasting.
    pub lasting_contact_list: Vec<LastingContact>,
}

impl CollisionStats {
    /// Summarises collision records over the grains' total lifetime (s).
    pub fn of(records: &[CollisionRecord], lifetime: f64, windows: u64) -> Self {
        let mut t = CollisionTally::default();
        records.iter().for_each(|c| t.add(c));
        t.stats(lifetime, windows)
    }
}

/// What a run with grain–grain collisions produced.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldOutput {
    /// Per-grain records, as for a run without collisions.
    pub run: RunOutput,
    /// Every collision, in the order resolved (time order).
    pub collisions: Vec<CollisionRecord>,
    /// Summary.
    pub stats: CollisionStats,
}

/// The running counts of a [`CollisionStats`], one collision at a time: the same sums in the
/// same order as [`CollisionStats::of`], so the same bits, without holding the records.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CollisionTally {
    count: u64,
    beta_gt_1: u64,
    energy_added: f64,
    energy_change: f64,
}

impl Default for CollisionTally {
    fn default() -> Self {
        // An empty sum's value, as `CollisionStats::of` sums (`Sum for f64`).
        let empty: f64 = [0.0f64; 0].iter().sum();
        Self {
            count: 0,
            beta_gt_1: 0,
            energy_added: empty,
            energy_change: empty,
        }
    }
}

impl CollisionTally {
    /// Counts one collision.
    pub fn add(&mut self, c: &CollisionRecord) {
        self.count += 1;
        let de = c.ke_after - c.ke_before;
        if c.beta > 1.0 {
            self.beta_gt_1 += 1;
            self.energy_added += de;
        }
        self.energy_change += de;
    }

    /// Collisions counted.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The summary over the grains' total lifetime (s) and the windows used.
    pub fn stats(&self, lifetime: f64, windows: u64) -> CollisionStats {
        let n = self.count as f64;
        CollisionStats {
            count: self.count,
            per_grain_second: if lifetime > 0.0 {
                2.0 * n / lifetime
            } else {
                0.0
            },
            beta_gt_1_fraction: (self.count > 0).then(|| self.beta_gt_1 as f64 / n),
            // `+ 0.0` turns an empty sum's -0.0 (Rust's `Sum for f64` starts there) into 0.0
            // and leaves every other value's bits alone: a run without a collision of β > 1
            // wrote `"energy_added": -0.0` into summary.json and `-0` into a sweep's runs.csv.
            energy_added: self.energy_added + 0.0,
            energy_change: self.energy_change + 0.0,
            windows,
            lasting_contacts: 0,
            hops_in_lasting_contacts: 0,
            lasting_contact_list: Vec::new(),
        }
    }
}

/// What a grain ended with, besides its hops and samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrainEnd {
    /// The grain's diameter D (m).
    pub diameter: f64,
    /// Grain counters.
    pub grain: GrainCounters,
    /// Integrator counters.
    pub integrator: Counters,
    /// Whether the grain came to rest.
    pub resting: bool,
}

/// Where a run puts its records as they become final, so that a run need not hold them all
/// (the `saltation run` writer streams them to its files: `saltation::io::RunWriter`).
///
/// The order of the calls is deterministic (never the thread count's): hops and trajectory
/// samples of one grain arrive in time order, grains interleaved (window by window, grain
/// order within a window, for a run with collisions; grain by grain without); collisions in
/// the order they were resolved; each grain's [`RecordSink::grain_done`] once, in grain
/// order, after its last hop and sample.
pub trait RecordSink {
    /// Hops of grain `grain` (diameter `diameter`) that can no longer change.
    fn hops(&mut self, grain: usize, diameter: f64, hops: &[HopRecord]);
    /// Trajectory samples of grain `grain` that can no longer change.
    fn samples(&mut self, grain: usize, samples: &[TrajectorySample]);
    /// A grain–grain collision, resolved.
    fn collision(&mut self, c: &CollisionRecord);
    /// Grain `grain` is done.
    fn grain_done(&mut self, grain: usize, end: &GrainEnd);
}

/// A [`RecordSink`] that keeps everything: the records of [`WorldOutput`].
#[derive(Debug, Clone, Default)]
pub struct CollectSink {
    grains: Vec<GrainRun>,
    collisions: Vec<CollisionRecord>,
}

impl CollectSink {
    /// A sink for `n` grains.
    pub fn new(n: usize) -> Self {
        Self {
            grains: (0..n)
                .map(|_| GrainRun {
                    diameter: f64::NAN,
                    hops: Vec::new(),
                    trajectory: Vec::new(),
                    grain: GrainCounters::default(),
                    integrator: Counters::default(),
                    resting: false,
                })
                .collect(),
            collisions: Vec::new(),
        }
    }

    /// The records, with the run's collision summary.
    pub fn into_output(self, stats: CollisionStats) -> WorldOutput {
        WorldOutput {
            run: RunOutput {
                grains: self.grains,
            },
            collisions: self.collisions,
            stats,
        }
    }
}

impl RecordSink for CollectSink {
    fn hops(&mut self, grain: usize, _diameter: f64, hops: &[HopRecord]) {
        self.grains[grain].hops.extend_from_slice(hops);
    }
    fn samples(&mut self, grain: usize, samples: &[TrajectorySample]) {
        self.grains[grain].trajectory.extend_from_slice(samples);
    }
    fn collision(&mut self, c: &CollisionRecord) {
        self.collisions.push(c.clone());
    }
    fn grain_done(&mut self, grain: usize, end: &GrainEnd) {
        let g = &mut self.grains[grain];
        g.diameter = end.diameter;
        g.grain = end.grain;
        g.integrator = end.integrator;
        g.resting = end.resting;
    }
}

/// Feeds a [`WorldOutput`] held in memory to a sink, grain by grain (the order of a run
/// without collisions; a streaming writer's files do not depend on the order of grains).
pub fn replay(out: &WorldOutput, sink: &mut dyn RecordSink) {
    for (i, g) in out.run.grains.iter().enumerate() {
        sink.hops(i, g.diameter, &g.hops);
        sink.samples(i, &g.trajectory);
    }
    for c in &out.collisions {
        sink.collision(c);
    }
    for (i, g) in out.run.grains.iter().enumerate() {
        sink.grain_done(i, &g.end());
    }
}
