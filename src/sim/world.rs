//! Many grains that collide (Eqs. 11–14): each grain integrated on its own, with its own
//! adaptive steps, synchronised only to locate and resolve contacts.
//!
//! Time is cut into windows `[T, T + Δ]`, `Δ = window_max` (shorter only to meet a release or
//! the end), whatever the grains' speeds. In each window:
//! 1. every grain is advanced until it has passed `T + Δ`, taking its own steps (one step may
//!    span many windows). It records each step's own continuous output
//!    ([`crate::integrators::Integrator::export_dense`]: Dopri5's order-4 interpolant,
//!    DOP853's order-7, Rodas' `CONTRO`, the cubic Hermite of RK4 and Störmer–Verlet), cut at
//!    every reset: the trajectory on which contacts are found, the same the grain's events and
//!    trajectory samples are read from. Before the step that crosses the window end, the grain
//!    saves a checkpoint (a clone of its solver);
//! 2. broad phase: sort-and-sweep along x over the boxes the grains sweep in the window (boxes
//!    computed and swept in parallel);
//! 3. narrow phase: for each candidate pair (in parallel, collected in candidate order), the
//!    earliest time its gap `|p_A − p_B| − (D_A + D_B)/2` goes from positive to zero (Eq. 11),
//!    located with the crate's root finder on the trajectories. Each pair's interval is cut so
//!    that the pair moves at most `¼ min(D_A, D_B)` relative to each other between samples: the
//!    bound that once set every grain's window length is now paid only by pairs that may meet;
//! 4. the earliest contact of all (a heap ordered by time, then pair) is resolved. Only its two grains go back to their
//!    checkpoints and replay their first pass's steps up to the contact time, where their
//!    state is read from the step's continuous output ([`Slot::replay_to`]). The response
//!    (Eqs. 12–14 or the line of centres) replaces their velocities, and they restart there and
//!    advance to the window end again. No other grain is rolled back. Their contacts are
//!    searched again (their boxes grow to cover their new paths), contacts found earlier that
//!    involve them are stale (a per-grain count of resolved contacts tells), and the next
//!    earliest contact is resolved, until none is left. Steps 1 and 5 (commit) run in parallel
//!    over the grains, each grain's work independent of every other's.
//!
//! A pair that has collided is excluded until it has separated (its gap positive again),
//! except that a touching pair's exclusion ends when one of its grains collides with a third
//! (a Newton's cradle); the collision happens at the positions on the recorded outputs where
//! the contact was located (docs/model.md §5.3, "Flicker re-collisions").
//! The readings of `collision.contact = "fixed_step"` replace step 3's located contact by the
//! first check time `k · check_interval` at which the pair overlaps
//! ([`narrow::first_overlap_on_grid`]), and `exclusion = "none"` lets a pair still overlapping
//! at the next check time collide again (docs/model.md §5.4).
//! Random draws of the `k`-th collision of pair `(a, b)` come from that event's own stream
//! ([`crate::sim::PAIR_STREAM`]), so the physics does not depend on the order in which
//! threads finish. Contacts are resolved in time order, ties broken by `(a, b)`; parallel work
//! is always collected in grain or candidate order. So the output does not depend on the
//! thread count, byte for byte (`tests/scale.rs`). A grain no other comes near is never rolled
//! back and takes exactly the steps it takes alone.

use std::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;

use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::grain::{GrainSystem, HopRecord};
use super::records::{
    CollectSink, CollisionRecord, CollisionStats, CollisionTally, GrainEnd, LastingContact,
    RecordSink, WorldOutput, LASTING_CONTACT, LASTING_LISTED,
};
use super::run::release_state;
use super::slot::{LocalSpares, Piece, Samples, Slot, Spares};
use super::{Progress, SimError, PAIR_STREAM};
use crate::collision::broad::{sweep_sorted, SweptBox};
use crate::collision::narrow;
use crate::collision::narrow::ContactRule;
use crate::collision::pair::{geometric_response, kinetic_energy, paper_response};
use crate::collision::PairModel;
use crate::integrators::{
    IntegrationError, Integrator, MethodVisitor, ResetAction, Solver, SolverOptions,
};
use crate::scene::{CollisionConfig, Scene};

/// Runs a scene whose grains collide. Errors name the grain.
pub fn run_world(scene: &Scene, cfg: &CollisionConfig) -> Result<WorldOutput, SimError> {
    run_world_with_progress(scene, cfg, &Progress::new())
}

/// [`run_world`], reporting to `progress` once per window and stopping with
/// [`SimError::Cancelled`] when it is cancelled.
pub fn run_world_with_progress(
    scene: &Scene,
    cfg: &CollisionConfig,
    progress: &Progress,
) -> Result<WorldOutput, SimError> {
    let mut sink = CollectSink::new(scene.count);
    let stats = run_world_into(scene, cfg, progress, &mut sink)?;
    Ok(sink.into_output(stats))
}

/// [`run_world_with_progress`], handing hops and trajectory samples to `sink` window by
/// window as they become final, and collisions as they are resolved, instead of keeping them.
pub(super) fn run_world_into(
    scene: &Scene,
    cfg: &CollisionConfig,
    progress: &Progress,
    sink: &mut dyn RecordSink,
) -> Result<CollisionStats, SimError> {
    /// Runs the world with the scene's method.
    struct Visit<'a> {
        scene: &'a Scene,
        cfg: &'a CollisionConfig,
        progress: &'a Progress,
        sink: &'a mut dyn RecordSink,
    }
    impl MethodVisitor<GrainSystem> for Visit<'_> {
        type Output = Result<CollisionStats, SimError>;
        fn visit<I: Integrator<GrainSystem> + Clone + Send>(self, method: I) -> Self::Output {
            World::new(self.scene, self.cfg, || method.clone())?.run(self.progress, self.sink)
        }
    }
    scene.integrator.visit(Visit {
        scene,
        cfg,
        progress,
        sink,
    })
}

struct World<'s, I: Integrator<GrainSystem>> {
    scene: &'s Scene,
    cfg: CollisionConfig,
    slots: Vec<Slot<I>>,
    /// Pairs excluded until they separate.
    excluded: HashSet<(usize, usize)>,
    /// Each pair's [`Streak`] of collisions, while it lasts (pruned at each window's end).
    streaks: HashMap<(usize, usize), Streak>,
    /// The streaks that became lasting contacts, in that order (their spans grow while they
    /// last; each keeps its count of the hops it took out of the statistics).
    lasting: Vec<LastingContact>,
    /// Each grain's lasting contacts (indices into `lasting`).
    lasting_of: HashMap<usize, Vec<u32>>,
    /// Grains whose finished hops are held back from the sink: they overlap a streak of the
    /// grain that may still become a lasting contact ([`World::hand_on`]).
    held: Vec<usize>,
    /// Touches resolved: contacts where the pair was already moving apart along the line of
    /// centres (the geometric response leaves its velocities alone). Counted in the collision
    /// budget, which bounds the work.
    touches: u64,
    /// Each pair's latest contact time (fixed-step contacts: a pair collides at most once per
    /// check time).
    last_contact: HashMap<(usize, usize), f64>,
    /// Collisions resolved in the current window (handed to the sink at its end).
    collisions: Vec<CollisionRecord>,
    /// Running counts of the collisions handed on.
    tally: CollisionTally,
    /// Hops handed to the sink so far.
    hops_out: usize,
    windows: u64,
    /// Each grain's window-start box's `x_min` (its key in `sorted`; NaN: no box). Memory
    /// (issue 12): a copy of the boxes was 1.3 MB of the 30 000-grain strip.
    start_x: Vec<f64>,
    candidates: Vec<(usize, usize)>,
    /// Each grain's current box in this window (updated after it collides).
    box_of: Vec<Option<SweptBox>>,
    /// Window-start boxes sorted by `x_min`, and the widest of them.
    sorted: Vec<(f64, usize)>,
    /// Scratch for [`World::resort_boxes`]: grain already placed.
    listed: Vec<bool>,
    widest: f64,
    /// How far left of its sort key (its window-start `x_min`) a box that grew after a
    /// collision reaches, at most (0 before any).
    left_slack: f64,
    /// Each grain's count of contacts resolved: a pending contact is stale once either of its
    /// grains has collided since it was found.
    version: Vec<u32>,
    /// Contacts found and not yet resolved, earliest first (ties by pair).
    pending: BinaryHeap<Reverse<Contact>>,
    scratch: Vec<f64>,
    /// The runaway speed ([`runaway_limit`], m/s).
    runaway: f64,
    /// Scratch: a grain's box neighbours (`World::resolve`).
    near: Vec<usize>,
    /// Each grain's [`reach`], kept beside the slots so that the window's passes skip
    /// grains with nothing to do without touching their solvers (30 000 grains' slots are
    /// some 150 MB; a pass that reads every one costs more than the work it finds).
    reach: Vec<f64>,
    /// The distinct release times, in order (a window never skips past one, and only a
    /// window that starts at one has releases to check).
    releases: Vec<f64>,
    /// Grains that stepped or were reset since the last commit: only these have anything to
    /// commit (without trajectory samples, which later windows commit from earlier steps).
    moved: Vec<bool>,
    /// Grains with hops or trajectory samples to hand on after the last commit, in order.
    handoff: Vec<usize>,
    /// Each grain's last recorded piece with what its box needs, beside the slots
    /// ([`window_box`]).
    hot: Vec<Hot>,
    /// Boxes for the grains' next checkpoints ([`Spares`]).
    spares: Spares<I>,
    /// The spares' low point in each of the last [`SPARE_MEMORY`] windows.
    spare_low: [usize; SPARE_MEMORY],
    /// The boxes' margin: 5 % of the smallest grain's diameter (m).
    margin: f64,
    /// The end of the last window, while its commit is still to be done (by the next
    /// window's first pass, [`World::advance_all`], or by `finish`).
    uncommitted: Option<f64>,
}

/// Most collisions one grain may take part in at one instant (the same contact time, bit for
/// bit) before the run stops with [`SimError::CollisionCascade`]. A Newton's cradle resolves
/// in one or two per grain; a stack of grains in lasting contact with β < 1 under the
/// geometric response collides without end at one instant (an inelastic collapse: trial 8,
/// 9 000 collisions of 10 grains at one instant, then a hang).
pub const CASCADE_MAX: u32 = 100;

/// Longest time (s) between two collisions of a pair in one [`Streak`].
const STREAK_GAP: f64 = 1e-3;

/// A window that would end this close before a release or the run's end (s) ends there instead
/// ([`World::run`]).
const SNAP: f64 = 1e-9;

/// Collisions resolved between two looks at the run's cancellation inside a window.
const CANCEL_EVERY: u64 = 64;

/// Grains in one share of the window's first pass ([`World::advance_all`]).
const PASS_CHUNK: usize = 64;

/// How many grains ahead of the one it steps the first pass asks the cache for a slot it will
/// touch (and for its next checkpoint's box half as far ahead, once the slot that points at it
/// is in cache). A grain's step and commit take about a microsecond, a slot read from memory a
/// tenth of that: a few grains ahead is enough.
const PREFETCH_AHEAD: usize = 4;

/// Windows a spare checkpoint may stay unused before it is freed ([`World::commit`]).
const SPARE_MEMORY: usize = 16;

/// A pair's collisions, each within [`STREAK_GAP`] of the one before (under the geometric
/// response a pair in lasting contact chatters: trial 11's light pair took 184 943 collisions
/// in 1.6 ms and came apart; its boulder one every 6 ns without end). Until trial 14 a streak
/// ended when the pair was seen apart at a window's end, which with windows of 1 µs happened
/// between every two collisions of the chatter.
#[derive(Debug, Clone, Copy)]
struct Streak {
    t_first: f64,
    t_last: f64,
    /// Contacts: collisions and touches.
    count: u32,
    /// Of them, collisions (the others changed no velocity).
    collisions: u32,
    /// Its index in [`World::lasting`], once it has [`LASTING_CONTACT`] contacts.
    lasting: Option<u32>,
}

/// What the box of a grain that one recorded step carries through a whole window needs, kept
/// in one dense array: most grains in most windows are in the middle of a step (a free
/// grain's Dopri5 step spans several windows), and their boxes are computed from it without
/// reading their slots.
#[derive(Debug, Clone)]
struct Hot {
    last: Piece,
    t_release: f64,
    t_end: f64,
    diameter: f64,
}

impl Hot {
    fn of<I: Integrator<GrainSystem> + Clone>(s: &Slot<I>) -> Self {
        Self {
            last: s
                .record
                .last()
                .expect("a grain's record is never empty")
                .clone(),
            t_release: s.t_release,
            t_end: s.t_end,
            diameter: s.diameter,
        }
    }

    /// `Hot::of(s)` in place (reusing the boxed tail of a long output).
    fn update<I: Integrator<GrainSystem> + Clone>(&mut self, s: &Slot<I>) {
        self.last
            .clone_from(s.record.last().expect("a grain's record is never empty"));
    }
}

impl<'s, I: Integrator<GrainSystem> + Clone + Send> World<'s, I> {
    fn new(
        scene: &'s Scene,
        cfg: &CollisionConfig,
        make: impl Fn() -> I,
    ) -> Result<Self, SimError> {
        // Each grain's set-up is its own (its solver started on its release state): built in
        // parallel and collected in grain order, the first error in grain order. The methods
        // are made here, one a grain, because `I` need only be `Send`.
        let methods: Vec<I> = (0..scene.count).map(|_| make()).collect();
        let built: Vec<Result<Slot<I>, SimError>> = methods
            .into_par_iter()
            .enumerate()
            .with_min_len(256)
            .map(|(i, method)| {
                let (t0, mut y0) = release_state(scene, i);
                let mut system = GrainSystem::new(scene, i, t0, &y0);
                let rests = system.settle_release(t0, &mut y0) == Some(ResetAction::Stop);
                let t_end = t0 + scene.duration;
                let live = Solver::new(system, method, t0, &y0, t_end, SolverOptions::default())
                    .map_err(|source| SimError::Integration {
                        particle: i,
                        source,
                    })?;
                Ok(Slot {
                    cp_now: live.clone(),
                    cp_next: None,
                    live,
                    record: smallvec::smallvec![Piece::point(t0, y0)],
                    t_release: t0,
                    t_end,
                    diameter: scene.grain_of(i).diameter,
                    mass: scene.grain_of(i).mass(),
                    hops: Vec::new(),
                    samples: Samples::new(i, scene.trajectories_dt),
                    finished_at: rests.then_some(t0),
                })
            })
            .collect();
        let slots = built.into_iter().collect::<Result<Vec<_>, _>>()?;
        let reach = slots.iter().map(reach).collect();
        let hot = slots.iter().map(Hot::of).collect();
        let mut releases: Vec<f64> = slots.iter().map(|s| s.t_release).collect();
        releases.sort_by(f64::total_cmp);
        releases.dedup();
        Ok(Self {
            scene,
            cfg: *cfg,
            slots,
            excluded: HashSet::default(),
            streaks: HashMap::default(),
            lasting: Vec::new(),
            lasting_of: HashMap::default(),
            held: Vec::new(),
            touches: 0,
            last_contact: HashMap::default(),
            collisions: Vec::new(),
            tally: CollisionTally::default(),
            hops_out: 0,
            windows: 0,
            start_x: vec![f64::NAN; scene.count],
            candidates: Vec::new(),
            box_of: vec![None; scene.count],
            sorted: Vec::new(),
            listed: Vec::new(),
            widest: 0.0,
            left_slack: 0.0,
            version: vec![0; scene.count],
            pending: BinaryHeap::new(),
            scratch: Vec::new(),
            runaway: runaway_limit(scene),
            near: Vec::new(),
            reach,
            hot,
            releases,
            moved: vec![true; scene.count],
            handoff: Vec::new(),
            spares: Spares::default(),
            spare_low: [0; SPARE_MEMORY],
            margin: 0.05 * scene.min_diameter(),
            uncommitted: None,
        })
    }

    fn run(
        mut self,
        progress: &Progress,
        sink: &mut dyn RecordSink,
    ) -> Result<CollisionStats, SimError> {
        let t_first = self
            .slots
            .iter()
            .map(|s| s.t_release)
            .fold(f64::INFINITY, f64::min);
        let t_last = self.slots.iter().map(|s| s.t_end).fold(0.0, f64::max);
        progress.start(self.slots.len(), t_last - t_first);
        let mut hops_reported = 0usize;
        let mut t = t_first;
        while t < t_last {
            if progress.is_cancelled() {
                return Err(SimError::Cancelled);
            }
            // The window is `window_max` whatever the grains' speeds: the narrow phase cuts each
            // candidate pair's interval so that the pair cannot pass through each other between
            // two samples (narrow::earliest_contact), so only pairs that may meet pay for fast
            // grains, not every grain through short windows.
            let dt = self.cfg.window_max;
            // Do not skip past a release: a new grain joins at its window's start.
            let later = self.releases.partition_point(|&r| r <= t);
            let next_release = self.releases.get(later).copied().unwrap_or(f64::INFINITY);
            // A window ends at the next release, exactly, however close it is, and one that
            // would end within `SNAP` of a release or of the end is stretched to it (window
            // ends summed in floating point fall a few ulps off a release on the window grid).
            // Until 18 Dec a window was at least 1e-9 s long instead: it stepped over a
            // release that close to its start, whose grains were then never checked for
            // overlap (trial 8: releases 9e-10 s apart; and any release a summed window end
            // fell just short of). If `t + dt` rounds to `t`, the window runs to the next
            // release or the end, so time always moves.
            let stop = next_release.min(t_last);
            let hi = t + dt;
            let hi = if hi > t && hi < stop - SNAP { hi } else { stop };
            self.check_releases(t)?;
            if self.slots.len() >= 64 && rayon::current_num_threads() > 1 {
                // On one of the pool's threads: the window's parallel parts (a few for each
                // phase) are then shared out by work stealing from a worker instead of each
                // being sent from outside the pool and waited for (a sleeping thread woken
                // twice per part): measured 10 % less wall time on two threads at 3 000
                // grains × 1 s (0.668 → 0.601 s, 0.684 → 0.610 s; fastest of 3 and 5 runs).
                // The work and its order are the same either way.
                let this = &mut self;
                if let Err(e) = rayon::scope(move |_| this.window(t, hi, progress)) {
                    return Err(self.explain(e));
                }
            } else if let Err(e) = self.window(t, hi, progress) {
                return Err(self.explain(e));
            }
            self.hand_on(sink);
            progress.add(hi - t, (self.hops_out - hops_reported) as u64);
            hops_reported = self.hops_out;
            t = hi;
        }
        self.finish(sink)
    }

    /// Grains released at `t` must not overlap (or touch) a grain already in flight: a pair
    /// that starts in contact is never seen to collide (the gap must go from positive to
    /// zero). Grains released together were checked by the scene. Candidates come from the
    /// previous window's boxes sorted by `x_min` (binary search): O(log N + k) a release.
    fn check_releases(&self, t: f64) -> Result<(), SimError> {
        if self.releases.binary_search_by(|r| r.total_cmp(&t)).is_err() {
            return Ok(());
        }
        for (i, s) in self.slots.iter().enumerate() {
            if s.t_release != t {
                continue;
            }
            let (p, _) = s.state_at(t);
            let reach = 0.5 * s.diameter;
            let start = self
                .sorted
                .partition_point(|&(x, _)| x < p[0] - reach - self.widest);
            for &(x_min, j) in &self.sorted[start..] {
                if x_min > p[0] + reach {
                    break;
                }
                let o = &self.slots[j];
                if j == i || o.t_release >= t || o.finished_at.is_some_and(|f| f <= t) {
                    continue;
                }
                if o.record.first().is_none_or(|r| r.t_a > t) {
                    continue;
                }
                let (q, _) = o.state_at(t);
                let contact = 0.5 * (s.diameter + o.diameter);
                let distance = (q[0] - p[0]).hypot(q[1] - p[1]);
                if distance <= contact {
                    return Err(SimError::ReleaseOverlap {
                        particle: i,
                        other: j,
                        t,
                        distance,
                        contact,
                    });
                }
            }
        }
        Ok(())
    }

    /// Advances every grain whose trajectory is not yet final past `hi` (a Dopri5 step of a
    /// free grain spans several windows; the rest are skipped on `reach` alone), and computes
    /// every grain's box over the window `[lo, hi]` into `box_of` in the same pass, while a
    /// grain that just stepped has its slot in cache (issue 12: a second pass over the slots
    /// of the grains that stepped cost a third of the first; the boxes are the same bits).
    fn advance_all(&mut self, lo: f64, hi: f64) -> Result<(), SimError> {
        type Item<'a, I> = (
            usize,
            (
                (((&'a mut Slot<I>, &'a mut f64), &'a mut bool), &'a mut Hot),
                &'a mut Option<SweptBox>,
            ),
        );
        let spares = &self.spares;
        let margin = self.margin;
        // The last window's commit, if it is still to be done ([`World::window`]), for each
        // grain before it steps: the same per-grain work as [`World::commit`]'s pass.
        let pending = self.uncommitted.take();
        let all = self.scene.trajectories_dt.is_some();
        let keep_until = pending.map(|t| t + self.cfg.window_max);
        // `Ok(true)`: the grain has committed records to hand on.
        let step = |local: &mut LocalSpares<'_, I>,
                    (i, ((((s, r), m), h), bx)): Item<'_, I>|
         -> Result<bool, SimError> {
            let mut handoff = false;
            if let (Some(prev), Some(keep)) = (pending, keep_until) {
                handoff = commit_grain(s, m, *r, prev, keep, all, local);
            }
            if *r < hi {
                s.advance(hi, local)
                    .map_err(|source| SimError::Integration {
                        particle: i,
                        source,
                    })?;
                *r = reach(s);
                *m = true;
                h.update(s);
            }
            *bx = window_box(s, h, *r, i, lo, hi, margin);
            Ok(handoff)
        };
        let mut box_of = std::mem::take(&mut self.box_of);
        // Grains with records to hand on, and the errors, in grain order (the first error in
        // grain order is reported, whatever the thread timing: a short-circuiting
        // `try_for_each` reports whichever failing grain a thread met first). Only these are
        // collected: a `Result` per stepped grain was 2.7 MB of the 30 000-grain strip's heap
        // (issue 12).
        let keep = |(i, r): (usize, Result<bool, SimError>)| match r {
            Ok(true) => Some(Ok(i)),
            Ok(false) => None,
            Err(e) => Some(Err(e)),
        };
        // Each share of the pass is a run of `PASS_CHUNK` grains stepped in order, so that it
        // can see the grains ahead of the one it steps and ask the cache for the slots it will
        // touch (`Slot::prefetch`): a grain's slot (1.4 kB) is read from memory at its commit,
        // and the pass touches about a third of the grains in a window, too sparsely for the
        // hardware's own prefetcher (issue 12: the commit's first reads of a slot were most of
        // its time). A hint: the results do not depend on it.
        let chunk = |local: &mut LocalSpares<'_, I>,
                     base: usize,
                     slots: &mut [Slot<I>],
                     reach: &mut [f64],
                     moved: &mut [bool],
                     hot: &mut [Hot],
                     boxes: &mut [Option<SweptBox>]|
         -> Vec<Result<usize, SimError>> {
            let mut out = Vec::new();
            let touched = |j: usize, reach: &[f64], moved: &[bool]| {
                reach[j] < hi || (pending.is_some() && (all || moved[j]))
            };
            for k in 0..slots.len() {
                if let Some(j) = k.checked_add(PREFETCH_AHEAD).filter(|&j| j < slots.len()) {
                    if touched(j, reach, moved) {
                        slots[j].prefetch();
                    }
                }
                if let Some(j) = k
                    .checked_add(PREFETCH_AHEAD / 2)
                    .filter(|&j| j < slots.len())
                {
                    if touched(j, reach, moved) {
                        slots[j].prefetch_next();
                    }
                }
                let item = (
                    base + k,
                    (
                        (((&mut slots[k], &mut reach[k]), &mut moved[k]), &mut hot[k]),
                        &mut boxes[k],
                    ),
                );
                if let Some(r) = keep((base + k, step(local, item))) {
                    out.push(r);
                }
            }
            out
        };
        let listed: Vec<Result<usize, SimError>> = if self.slots.len() >= 64 {
            self.slots
                .par_chunks_mut(PASS_CHUNK)
                .zip(self.reach.par_chunks_mut(PASS_CHUNK))
                .zip(self.moved.par_chunks_mut(PASS_CHUNK))
                .zip(self.hot.par_chunks_mut(PASS_CHUNK))
                .zip(box_of.par_chunks_mut(PASS_CHUNK))
                .enumerate()
                .map_init(
                    || LocalSpares::new(spares),
                    |local, (c, ((((s, r), m), h), b))| chunk(local, c * PASS_CHUNK, s, r, m, h, b),
                )
                .flat_map_iter(Vec::into_iter)
                .collect()
        } else {
            let mut local = LocalSpares::new(spares);
            chunk(
                &mut local,
                0,
                &mut self.slots,
                &mut self.reach,
                &mut self.moved,
                &mut self.hot,
                &mut box_of,
            )
        };
        self.box_of = box_of;
        if pending.is_some() {
            self.trim_spares();
        }
        let mut handoff = std::mem::take(&mut self.handoff);
        handoff.clear();
        for r in listed {
            match r {
                Ok(i) => handoff.push(i),
                Err(e) => return Err(e),
            }
        }
        if pending.is_some() {
            self.handoff = handoff;
        }
        Ok(())
    }

    fn window(&mut self, lo: f64, hi: f64, progress: &Progress) -> Result<(), SimError> {
        self.windows += 1;
        // The grains' steps, and every grain's box over the window (the broad phase's input).
        self.advance_all(lo, hi)?;
        let margin = self.margin;
        self.widest = 0.0;
        self.left_slack = 0.0;
        for (x, b) in self.start_x.iter_mut().zip(&self.box_of) {
            *x = b.map_or(f64::NAN, |b| b.x_min);
        }
        for b in self.box_of.iter().flatten() {
            self.widest = self.widest.max(b.x_max - b.x_min);
        }
        self.resort_boxes();
        sweep_sorted(&self.sorted, &self.box_of, &mut self.candidates);
        let mut pending = std::mem::take(&mut self.pending);
        pending.clear();
        let mut scratch = std::mem::take(&mut self.scratch);
        // The candidates' earliest contacts, in parallel, collected in candidate order.
        // In shares of `PASS_CHUNK` candidates, each asking the cache for the two grains'
        // records a few candidates ahead (`Slot::prefetch_track`; a hint, as in the first pass).
        let mut found: Vec<Option<f64>> = vec![None; self.candidates.len()];
        {
            let this = &*self;
            found
                .par_chunks_mut(PASS_CHUNK)
                .zip(this.candidates.par_chunks(PASS_CHUNK))
                .for_each_init(Vec::new, |pts, (found, pairs)| {
                    for (k, (f, &(a, b))) in found.iter_mut().zip(pairs).enumerate() {
                        if let Some(&(p, q)) = pairs.get(k + PREFETCH_AHEAD) {
                            this.slots[p].prefetch_track();
                            this.slots[q].prefetch_track();
                        }
                        *f = this.earliest_contact(a, b, lo, hi, pts);
                    }
                });
        }
        for (&(a, b), tc) in self.candidates.iter().zip(found) {
            if let Some(t) = tc {
                pending.push(Reverse(Contact {
                    t,
                    a,
                    b,
                    va: self.version[a],
                    vb: self.version[b],
                }));
            }
        }
        // Resolve in time order; after each, search the two grains' contacts again.
        let mut floor = lo;
        let mut neighbours: Vec<usize> = Vec::new();
        // The grains' collisions at the instant being resolved (few: a grain takes part in
        // one or a few collisions at one instant, a cradle's), for the cascade guard.
        let mut instant = (f64::NAN, Vec::<(usize, u32)>::new());
        let mut resolved = 0u64;
        while let Some(Reverse(c)) = pending.pop() {
            if c.va != self.version[c.a] || c.vb != self.version[c.b] {
                continue;
            }
            // A window can resolve many collisions (and, before the cascade guard, did so
            // without end): the run stops here too when it is cancelled (SIGTERM, Ctrl-C),
            // not only between windows (trial 8).
            if resolved.is_multiple_of(CANCEL_EVERY) && progress.is_cancelled() {
                return Err(SimError::Cancelled);
            }
            resolved += 1;
            let (tc, a, b) = (c.t, c.a, c.b);
            if tc != instant.0 {
                instant.0 = tc;
                instant.1.clear();
            }
            for g in [a, b] {
                let n = match instant.1.iter_mut().find(|(h, _)| *h == g) {
                    Some((_, n)) => {
                        *n += 1;
                        *n
                    }
                    None => {
                        instant.1.push((g, 1));
                        1
                    }
                };
                if n > CASCADE_MAX {
                    return Err(SimError::CollisionCascade {
                        a: g,
                        b: if g == a { b } else { a },
                        t: tc,
                        count: n,
                        limit: CASCADE_MAX,
                    });
                }
            }
            self.resolve(tc, a, b, hi)?;
            floor = floor.max(tc);
            self.version[a] += 1;
            self.version[b] += 1;
            for g in [a, b] {
                // The box grows to cover the new path too (a superset: more candidates, never
                // fewer); its sort key stays, so the search bounds widen instead.
                if let Some(new) = self.slots[g].swept_box(g, floor, hi, margin) {
                    let grown = match self.box_of[g] {
                        Some(old) => SweptBox {
                            id: g,
                            x_min: old.x_min.min(new.x_min),
                            x_max: old.x_max.max(new.x_max),
                            z_min: old.z_min.min(new.z_min),
                            z_max: old.z_max.max(new.z_max),
                        },
                        None => new,
                    };
                    let key = self.key_of(g).unwrap_or(grown.x_min);
                    self.widest = self.widest.max(grown.x_max - key);
                    self.left_slack = self.left_slack.max(key - grown.x_min);
                    self.box_of[g] = Some(grown);
                }
            }
            for g in [a, b] {
                self.neighbours(g, &mut neighbours);
                for &o in &neighbours {
                    self.slots[o].prefetch_track();
                }
                for &o in &neighbours {
                    if g == b && o == a {
                        continue;
                    }
                    let (p, q) = (g.min(o), g.max(o));
                    if let Some(t) = self.earliest_contact(p, q, floor, hi, &mut scratch) {
                        pending.push(Reverse(Contact {
                            t,
                            a: p,
                            b: q,
                            va: self.version[p],
                            vb: self.version[q],
                        }));
                    }
                }
            }
        }
        self.pending = pending;
        self.scratch = scratch;
        // Exclusions end once the pair has separated (or one of the two is gone).
        let slots = &self.slots;
        let alive_at =
            |s: &Slot<I>| s.finished_at.is_none_or(|f| f > hi) && s.alive(lo, hi).is_some();
        let held = |&(a, b): &(usize, usize)| {
            let (sa, sb) = (&slots[a], &slots[b]);
            alive_at(sa)
                && alive_at(sb)
                && crate::collision::pair::gap(
                    sa.position_at(hi),
                    sb.position_at(hi),
                    sa.diameter,
                    sb.diameter,
                ) <= 0.0
        };
        if self.excluded.len() >= EXCLUSIONS_IN_PARALLEL {
            // Decided in parallel (each pair reads its two grains' records only); the set is
            // the same whatever the order.
            // In shares of `PASS_CHUNK` pairs, each asking the cache for the records of the
            // pair a few ahead (the set's order is random in the grains).
            let pairs: Vec<(usize, usize)> = self.excluded.iter().copied().collect();
            let ended: Vec<(usize, usize)> = pairs
                .par_chunks(PASS_CHUNK)
                .flat_map_iter(|share| {
                    share.iter().enumerate().filter_map(move |(k, p)| {
                        if let Some(&(a, b)) = share.get(k + PREFETCH_AHEAD) {
                            slots[a].prefetch_track();
                            slots[b].prefetch_track();
                        }
                        (!held(p)).then_some(*p)
                    })
                })
                .collect();
            for pair in ended {
                self.excluded.remove(&pair);
            }
        } else {
            self.excluded.retain(held);
        }
        // A streak is over once its pair has gone `STREAK_GAP` without a collision.
        self.streaks.retain(|_, s| s.t_last >= hi - STREAK_GAP);
        // A fixed-step pair's last contact matters only while it is not before the window
        // start (`first_overlap_on_grid` checks times after it and in the window).
        self.last_contact.retain(|_, t| *t >= hi);
        // The window is final. Its commit is done grain by grain in the next window's first
        // pass, before each grain steps (one pass over the slots instead of two: issue 12), or
        // by `finish` after the last window; the records it makes final are handed on after
        // that pass, before the next commit.
        self.note_spare_low();
        self.uncommitted = Some(hi);
        Ok(())
    }

    /// Rebuilds `sorted` (the boxes by `(x_min, id)`) from this window's boxes, starting from
    /// the previous window's order: grains move a fraction of a diameter per window, so that
    /// order is nearly right and an insertion sort finishes it in O(N + inversions) instead of
    /// a full O(N log N) sort. `(x_min, id)` is a strict total order (ids are distinct), so
    /// the result is the same sequence whatever the algorithm. If the order is far off (the
    /// first window, a release of many grains), it falls back to the full sort.
    fn resort_boxes(&mut self) {
        let key = |x: &(f64, usize), y: &(f64, usize)| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1));
        let mut listed = std::mem::take(&mut self.listed);
        listed.clear();
        listed.resize(self.box_of.len(), false);
        let box_of = &self.box_of;
        self.sorted.retain_mut(|e| match box_of[e.1] {
            Some(b) => {
                e.0 = b.x_min;
                listed[e.1] = true;
                true
            }
            None => false,
        });
        for (g, b) in self.box_of.iter().enumerate() {
            if let (Some(b), false) = (b, listed[g]) {
                self.sorted.push((b.x_min, g));
            }
        }
        self.listed = listed;
        // Insertion sort with a budget of element moves; past it, the full sort.
        let v = &mut self.sorted;
        let budget = 8 * v.len() + 64;
        let mut moves = 0usize;
        let mut done = true;
        for i in 1..v.len() {
            if key(&v[i - 1], &v[i]) != Ordering::Greater {
                continue;
            }
            let x = v[i];
            let mut j = i;
            while j > 0 && key(&v[j - 1], &x) == Ordering::Greater {
                v[j] = v[j - 1];
                j -= 1;
                moves += 1;
            }
            v[j] = x;
            if moves > budget {
                done = false;
                break;
            }
        }
        if !done {
            v.par_sort_unstable_by(key);
        }
    }

    /// The window-start `x_min` of grain `g`'s box: its sort key in `sorted` (`None`: it had no
    /// box at the window start).
    fn key_of(&self, g: usize) -> Option<f64> {
        let x = self.start_x[g];
        (!x.is_nan()).then_some(x)
    }

    /// Grains whose current box overlaps `g`'s: a binary search in the window-start boxes
    /// sorted by `x_min` (a box reaches at most `widest` right of its key and `left_slack` left
    /// of it, boxes that grew after a collision included). O(log N + k).
    fn neighbours(&self, g: usize, out: &mut Vec<usize>) {
        out.clear();
        let Some(bg) = self.box_of[g] else {
            return;
        };
        let overlaps = |o: usize| {
            self.box_of[o].is_some_and(|bo| {
                bo.x_min <= bg.x_max
                    && bg.x_min <= bo.x_max
                    && bo.z_min <= bg.z_max
                    && bg.z_min <= bo.z_max
            })
        };
        let start = self
            .sorted
            .partition_point(|&(x, _)| x < bg.x_min - self.widest);
        for &(x, o) in &self.sorted[start..] {
            if x > bg.x_max + self.left_slack {
                break;
            }
            if o != g && overlaps(o) {
                out.push(o);
            }
        }
        out.sort_unstable();
    }

    /// The earliest time in `[lo, hi]` at which the gap of pair `(a, b)` goes from positive to
    /// zero on their trajectories (for an excluded pair: after it has separated).
    fn earliest_contact(
        &self,
        a: usize,
        b: usize,
        lo: f64,
        hi: f64,
        pts: &mut Vec<f64>,
    ) -> Option<f64> {
        let (sa, sb) = (&self.slots[a], &self.slots[b]);
        let (a0, a1) = sa.alive(lo, hi)?;
        let (b0, b1) = sb.alive(lo, hi)?;
        if let ContactRule::FixedStep { interval } = self.cfg.contact {
            // An explicit scheme's test: overlap at the check times only; a pair collides at
            // most once per check time (its last collision is where the next search starts).
            let after = self
                .last_contact
                .get(&(a, b))
                .copied()
                .unwrap_or(f64::NEG_INFINITY);
            return narrow::first_overlap_on_grid(
                sa,
                sb,
                sa.diameter,
                sb.diameter,
                a0.max(b0),
                a1.min(b1),
                interval,
                after,
                self.cfg.exclude_until_separated && self.excluded.contains(&(a, b)),
            );
        }
        narrow::earliest_contact(
            sa,
            sb,
            sa.diameter,
            sb.diameter,
            a0.max(b0),
            a1.min(b1),
            self.excluded.contains(&(a, b)),
            matches!(self.cfg.model, PairModel::Geometric),
            pts,
        )
    }

    fn resolve(&mut self, tc: f64, a: usize, b: usize, hi: f64) -> Result<(), SimError> {
        // The contact was located on the grains' recorded continuous outputs: the collision
        // happens at the positions read there, where the gap is zero (its contact side). (Once
        // they were the ends of re-integrated steps landing on `tc`, off by the solvers'
        // local error, 1e-9–1e-8 m at rtol 1e-6: pairs left still apart and approaching
        // collided again 1e-10–1e-7 s later, 76 of the 362 collisions of
        // `scenes/paper-multi.toml`, docs/model.md §5.3.)
        let at_contact = [self.slots[a].position_at(tc), self.slots[b].position_at(tc)];
        // Bring both grains back to the contact time from their checkpoints, along the steps
        // of their first pass (`Slot::replay_to`), so that hops, samples and the contact come
        // from one path; the velocities at the contact are read from the same step's output.
        let mut at_tc = [[0.0; 4]; 2];
        for (k, g) in [a, b].into_iter().enumerate() {
            let s = &mut self.slots[g];
            // (The work done since the checkpoint stays counted: `rhs_evals` and the step
            // counts of a run are the work it did, replays included.)
            s.live.rewind_to(&s.cp_now);
            s.finished_at = None;
            let t_cp = s.live.t();
            s.record.retain(|p| p.t_b <= t_cp);
            if s.record.is_empty() {
                let y = s.y();
                s.record.push(Piece::point(t_cp, y));
            }
            if let Some(smp) = s.samples.as_deref_mut() {
                smp.pending.retain(|p| p.t <= t_cp);
            }
            at_tc[k] = s.replay_to(tc).map_err(|source| SimError::Integration {
                particle: g,
                source,
            })?;
        }
        // The budget bounds the work: touches cost a collision's (both grains replayed here and
        // restarted), so they count too.
        let resolved = self.tally.count() + self.collisions.len() as u64 + self.touches;
        if resolved >= self.cfg.max_collisions {
            return Err(SimError::CollisionBudget {
                limit: self.cfg.max_collisions,
                t: tc,
                touches: self.touches,
                no_exclusion: matches!(self.cfg.contact, ContactRule::FixedStep { .. })
                    && !self.cfg.exclude_until_separated,
            });
        }
        let [ya, yb] = at_tc;
        let (ya, yb) = (
            [at_contact[0][0], at_contact[0][1], ya[2], ya[3]],
            [at_contact[1][0], at_contact[1][1], yb[2], yb[3]],
        );
        let (ma, mb) = (self.slots[a].mass, self.slots[b].mass);
        let (va, vb) = ([ya[2], ya[3]], [yb[2], yb[3]]);
        if matches!(self.cfg.contact, ContactRule::FixedStep { .. }) {
            self.last_contact.insert((a, b), tc);
        }
        // The collision's own stream: grain `a`'s (the lower index's) `version[a]`-th contact,
        // which names this collision and no other, in the canonical resolution order, whatever
        // the threads did. No per-pair count is kept, so memory does not grow with the number
        // of distinct pairs that ever met (issue 12).
        let mut rng = ChaCha8Rng::seed_from_u64(self.scene.seed);
        rng.set_stream(pair_stream(a, self.version[a]));
        let beta = self.cfg.beta.sample(&mut rng);
        let (va2, vb2, phi, big_phi) = match self.cfg.model {
            PairModel::Paper => {
                let big_phi = self.cfg.angle.sample(&mut rng);
                let (a2, b2, phi) = paper_response(va, vb, ma, mb, big_phi, beta);
                (a2, b2, phi, big_phi)
            }
            PairModel::Geometric => {
                match geometric_response([ya[0], ya[1]], [yb[0], yb[1]], va, vb, ma, mb, beta) {
                    Some((a2, b2, phi)) => (a2, b2, phi, f64::NAN),
                    None => {
                        // Touching but already separating along the line of centres: both
                        // go on from the contact unchanged (restarted there, where their
                        // replays stopped).
                        for (g, y) in [(a, ya), (b, yb)] {
                            self.restart_at_contact(g, tc, &y)?;
                        }
                        self.touches += 1;
                        self.exclude(a, b, tc, false);
                        return self.after_contact(a, b, tc, hi);
                    }
                }
            }
        };
        self.collisions.push(CollisionRecord {
            t: tc,
            a,
            b,
            m_a: ma,
            m_b: mb,
            ua_before: va[0],
            wa_before: va[1],
            ub_before: vb[0],
            wb_before: vb[1],
            ua_after: va2[0],
            wa_after: va2[1],
            ub_after: vb2[0],
            wb_after: vb2[1],
            phi,
            big_phi,
            beta,
            ke_before: kinetic_energy(va, vb, ma, mb),
            ke_after: kinetic_energy(va2, vb2, ma, mb),
        });
        let limit = self.runaway;
        for (g, v) in [(a, va2), (b, vb2)] {
            let speed = v[0].hypot(v[1]);
            if !(speed <= limit) {
                return Err(SimError::Runaway {
                    particle: g,
                    t: tc,
                    speed,
                    beta,
                });
            }
        }
        for (g, y, v) in [(a, ya, va2), (b, yb, vb2)] {
            self.restart_at_contact(g, tc, &[y[0], y[1], v[0], v[1]])?;
            self.slots[g]
                .live
                .system_mut()
                .note_pair_collision(tc, &y, v);
        }
        // The pair is excluded until it separates (MODEL: a random normal may leave it
        // overlapping). An exclusion of either grain with a third one that it is touching
        // (gap zero to within `TOUCH` of its diameter: rounding, not an overlap) ends here: it
        // guarded the outcome of that pair's own collision, and this one has changed the
        // grain's velocity (a Newton's cradle: B, just hit by A, hits C at the same instant and
        // comes back at A while still touching it). Overlapping pairs stay excluded.
        let slots = &self.slots;
        let touching = |g: usize, p: [f64; 2], o: usize| {
            let (so, sg) = (&slots[o], &slots[g]);
            let reach = TOUCH * sg.diameter.min(so.diameter);
            crate::collision::pair::gap(p, so.position_at(tc), sg.diameter, so.diameter).abs()
                <= reach
        };
        // A touching grain is among the box neighbours (both boxes hold the positions at `tc`),
        // so only those are looked at: O(neighbours), not O(exclusions), per collision.
        let mut near = std::mem::take(&mut self.near);
        let mut lifted = Vec::new();
        for (g, pos, partner) in [(a, at_contact[0], b), (b, at_contact[1], a)] {
            self.neighbours(g, &mut near);
            for &o in &near {
                let pair = (g.min(o), g.max(o));
                if o != partner && self.excluded.contains(&pair) && touching(g, pos, o) {
                    lifted.push(pair);
                }
            }
        }
        self.near = near;
        for pair in lifted {
            self.excluded.remove(&pair);
        }
        self.exclude(a, b, tc, true);
        self.after_contact(a, b, tc, hi)
    }

    /// Excludes the pair `(a, b)` after its contact at `tc` (a collision, or a touch while
    /// already moving apart) until it separates, and counts the contact in its [`Streak`].
    fn exclude(&mut self, a: usize, b: usize, tc: f64, collided: bool) {
        self.excluded.insert((a, b));
        let fresh = Streak {
            t_first: tc,
            t_last: tc,
            count: 0,
            collisions: 0,
            lasting: None,
        };
        let s = self.streaks.entry((a, b)).or_insert(fresh);
        if tc - s.t_last > STREAK_GAP {
            *s = fresh;
        }
        s.t_last = tc;
        s.count = s.count.saturating_add(1);
        s.collisions = s.collisions.saturating_add(u32::from(collided));
        if s.count >= LASTING_CONTACT {
            let k = *s.lasting.get_or_insert_with(|| {
                let k = self.lasting.len() as u32;
                self.lasting.push(LastingContact {
                    a,
                    b,
                    t_first: s.t_first,
                    ..LastingContact::default()
                });
                for g in [a, b] {
                    self.lasting_of.entry(g).or_default().push(k);
                }
                k
            });
            let l = &mut self.lasting[k as usize];
            (l.t_last, l.contacts, l.collisions) = (s.t_last, s.count, s.collisions);
        }
    }

    /// Per grain, the first contact of the earliest streak it is in that may still become a
    /// lasting contact (shorter than [`LASTING_CONTACT`] and not over: a streak in the
    /// map had a contact within [`STREAK_GAP`] of the last window's end), sorted by grain. A
    /// hop of such a grain that ends after that time overlaps the streak, so whether it is
    /// counted is not known yet ([`World::hand_on`]).
    fn undecided_from(&self) -> Vec<(usize, f64)> {
        let mut from: Vec<(usize, f64)> = Vec::new();
        for (&(a, b), s) in &self.streaks {
            if s.lasting.is_none() {
                from.push((a, s.t_first));
                from.push((b, s.t_first));
            }
        }
        from.sort_unstable_by(|x, y| x.0.cmp(&y.0).then(x.1.total_cmp(&y.1)));
        from.dedup_by_key(|x| x.0);
        from
    }

    /// A grain that ran out of steps while in a long streak of collisions with another
    /// ([`LASTING_CONTACT`] or more), or a run that ran out of its collision budget while
    /// a pair was in one, met a lasting contact, which the model cannot resolve: said so
    /// ([`SimError::LastingContact`]) instead of only "step budget exhausted" (which reads
    /// as a solver's trouble; trial 11: a 10 µm grain pressed on a 0.5 m one collided with it
    /// every 6 ns until its 10⁸ steps were spent) or "raise collision.max_collisions" (which
    /// only makes the run longer; trial 14). Other errors are returned as they are.
    fn explain(&self, e: SimError) -> SimError {
        // The grain that ran out of steps, or none for the collision budget (any pair).
        let (grain, ended) = match &e {
            SimError::Integration {
                particle,
                source: IntegrationError::StepBudgetExhausted { t, steps },
            } => (
                Some(*particle),
                format!(
                    "grain {particle}: step budget exhausted at t = {t:e} s after {steps} steps"
                ),
            ),
            // (Without exclusion at fixed-step checks, settled grains collide at every check,
            // and the budget's own message names that cause.)
            SimError::CollisionBudget {
                limit,
                t,
                touches,
                no_exclusion: false,
            } => (None, super::run::budget_head(*limit, *t, *touches)),
            _ => return e,
        };
        // The longest streak (of the grain, if one ran out of steps), ties to the lowest pair
        // (the map's order is not the program's: the choice must not depend on it).
        let longest = self
            .streaks
            .iter()
            .filter(|((a, b), s)| {
                grain.is_none_or(|g| *a == g || *b == g) && s.count >= LASTING_CONTACT
            })
            .max_by(|(p, s), (q, r)| s.count.cmp(&r.count).then(q.cmp(p)));
        match longest {
            Some((&(a, b), s)) => SimError::LastingContact {
                a,
                b,
                particle: grain,
                t_first: s.t_first,
                t_last: s.t_last,
                count: s.count,
                collisions: s.collisions,
                ended,
            },
            None => e,
        }
    }

    /// Restarts grain `g`, replayed to the contact at `tc`, there with the state `y`.
    fn restart_at_contact(&mut self, g: usize, tc: f64, y: &[f64; 4]) -> Result<(), SimError> {
        let s = &mut self.slots[g];
        let t = tc.clamp(s.live.t_prev(), s.live.t_final());
        s.live
            .restart_at(t, y)
            .map_err(|source| SimError::Integration {
                particle: g,
                source,
            })?;
        s.record.push(Piece::point(t, *y));
        Ok(())
    }

    /// After a contact at `tc`: both grains checkpoint there and advance to the window end.
    fn after_contact(&mut self, a: usize, b: usize, tc: f64, hi: f64) -> Result<(), SimError> {
        for g in [a, b] {
            let s = &mut self.slots[g];
            s.record.retain(|p| p.t_a >= tc);
            // The hops completed before `tc` are final (every contact before `tc` is resolved,
            // and no rollback goes behind the checkpoint taken here): they move to the slot's
            // hand-on buffer now instead of being copied into the checkpoint. Until 18 Dec
            // (trial 19) they stayed in the live solver until the window's commit, and every
            // contact's checkpoint (and every rollback to it) copied them all: a fine grain
            // pinned between a boulder and the bed, 125 949 contacts and as many hops in one
            // window, cost ~3 ms a contact, quadratic in the window's hops. (`append`, not
            // `reserve_exact`: amortised growth while a window collects many.)
            let live = &mut s.live.system_mut().hops;
            if !live.is_empty() {
                s.hops.append(live);
            }
            s.cp_now.clone_from(&s.live);
            // Not newer than `cp_now`: the commit would not use it.
            if let Some(spare) = s.cp_next.take() {
                self.spares
                    .get_mut()
                    .unwrap_or_else(|e| e.into_inner())
                    .push(spare);
            }
            s.advance(hi, &mut LocalSpares::new(&self.spares))
                .map_err(|source| SimError::Integration {
                    particle: g,
                    source,
                })?;
            self.reach[g] = reach(s);
            self.moved[g] = true;
            self.hot[g].update(s);
        }
        Ok(())
    }

    /// The window `[lo, hi]` is final: commit the trajectory samples before `hi`, move the
    /// checkpoints on, keep only the record the next window needs, and take the committed
    /// hops out.
    fn commit(&mut self, hi: f64) {
        // Each grain's own bookkeeping: independent, so in parallel; only grains that moved
        // have any (or all, when trajectory samples of earlier steps may fall in the window).
        // Spares unused through the last `SPARE_MEMORY` windows are freed: the pool's low point
        // of each window (its boxes taken, none yet given back by a commit) is what that
        // window left idle. Keeping every box would hold the most any window ever used (all
        // the grains, in the first windows, where every grain steps), the memory the boxes
        // are to save; freeing at once what one window left idle allocated again whatever
        // the next took more (measured: 24 % more wall time at 30 000 grains × 0.2 s, one
        // thread, with each window's boxes all given back and the spares cut to their count).
        self.note_spare_low();
        let all = self.scene.trajectories_dt.is_some();
        let keep_until = hi + self.cfg.window_max;
        let spares = &self.spares;
        self.handoff = self
            .slots
            .par_iter_mut()
            .zip(self.moved.par_iter_mut())
            .zip(self.reach.par_iter())
            .enumerate()
            .with_min_len(256)
            .map_init(
                || LocalSpares::new(spares),
                |local, (i, ((s, m), r))| {
                    commit_grain(s, m, *r, hi, keep_until, all, local).then_some(i)
                },
            )
            .flatten()
            .collect();
        self.trim_spares();
    }

    /// The spare pool's length at a window's end (its boxes taken, none yet given back by a
    /// commit): what that window left idle.
    fn note_spare_low(&mut self) {
        let pool = self.spares.get_mut().unwrap_or_else(|e| e.into_inner());
        self.spare_low[self.windows as usize % SPARE_MEMORY] = pool.len();
    }

    /// Frees the spares that no window of the last [`SPARE_MEMORY`] used.
    fn trim_spares(&mut self) {
        let idle = self.spare_low.iter().copied().min().unwrap_or(0);
        if idle > 0 {
            let pool = self.spares.get_mut().unwrap_or_else(|e| e.into_inner());
            pool.truncate(pool.len().saturating_sub(idle));
            for low in &mut self.spare_low {
                *low = low.saturating_sub(idle);
            }
        }
    }

    /// Hands the records made final by the last commit to the sink (grain order) and the
    /// window's collisions (resolution order), so that the world holds only what a rollback
    /// may still change. After a window, the last commit is the one before it (done in its
    /// first pass): its hops come out one window after its collisions, in the same order
    /// within each kind, which is all a sink sees (hops and collisions are separate streams).
    ///
    /// A grain's hops that overlap a streak of its grain that may still become a lasting
    /// contact are held back (and the grain listed in `held`) until the streak is over or
    /// lasting; each hop handed on is first marked not counted if it overlaps a lasting
    /// contact of its grain ([`mark_lasting`]). So whether a hop is counted depends on the
    /// run only, never on where the windows fell. A grain holds hops at most while one of its
    /// streaks lasts (a streak shorter than lasting is at most 99 ms long, most under 1 ms).
    /// With `all` (the run's end, when every streak is final) nothing is held.
    fn hand_on_all(&mut self, sink: &mut dyn RecordSink, all: bool) {
        for c in self.collisions.drain(..) {
            self.tally.add(&c);
            sink.collision(&c);
        }
        let undecided = if all {
            Vec::new()
        } else {
            self.undecided_from()
        };
        if !self.held.is_empty() {
            // Grain order, each once (the sink sees grains in increasing order in a window).
            self.handoff.append(&mut self.held);
            self.handoff.sort_unstable();
            self.handoff.dedup();
        }
        for &i in &self.handoff {
            let s = &mut self.slots[i];
            if !s.hops.is_empty() {
                let n = match undecided.binary_search_by(|x| x.0.cmp(&i)) {
                    Ok(k) => {
                        let from = undecided[k].1;
                        s.hops.partition_point(|h| h.t_impact <= from)
                    }
                    Err(_) => s.hops.len(),
                };
                if n > 0 {
                    if let Some(ks) = self.lasting_of.get(&i) {
                        mark_lasting(&mut s.hops[..n], ks, &mut self.lasting);
                    }
                    self.hops_out += n;
                    sink.hops(i, s.diameter, &s.hops[..n]);
                }
                if n == s.hops.len() {
                    // Taken, not cleared: a grain holds no hop buffer between its hops.
                    s.hops = Vec::new();
                } else {
                    s.hops.drain(..n);
                    self.held.push(i);
                }
            }
            if let Some(smp) = s.samples.as_deref_mut() {
                if !smp.trajectory.is_empty() {
                    sink.samples(i, &smp.trajectory);
                    smp.trajectory.clear();
                }
            }
        }
        self.handoff.clear();
    }

    /// [`World::hand_on_all`] between windows.
    fn hand_on(&mut self, sink: &mut dyn RecordSink) {
        self.hand_on_all(sink, false);
    }

    fn finish(mut self, sink: &mut dyn RecordSink) -> Result<CollisionStats, SimError> {
        if let Some(hi) = self.uncommitted.take() {
            self.commit(hi);
        }
        self.hand_on_all(sink, true);
        let mut lifetime = 0.0;
        for (i, s) in self.slots.iter_mut().enumerate() {
            let hops = &mut s.live.system_mut().hops;
            if let Some(ks) = self.lasting_of.get(&i) {
                mark_lasting(hops, ks, &mut self.lasting);
            }
            sink.hops(i, s.diameter, hops);
            hops.clear();
            if let Some(smp) = s.samples.as_deref_mut() {
                sink.samples(i, &smp.pending);
                smp.pending.clear();
            }
            let end = s.finished_at.unwrap_or(s.t_end);
            lifetime += end - s.t_release;
            let sys = s.live.system();
            sink.grain_done(
                i,
                &GrainEnd {
                    diameter: s.diameter,
                    grain: sys.counters,
                    integrator: s.live.counters(),
                    resting: sys.resting,
                },
            );
        }
        let mut stats = self.tally.stats(lifetime, self.windows);
        stats.lasting_contacts = self.lasting.len() as u64;
        stats.hops_in_lasting_contacts = self.lasting.iter().map(|l| l.hops_not_counted).sum();
        self.lasting.truncate(LASTING_LISTED);
        stats.lasting_contact_list = self.lasting;
        Ok(stats)
    }
}

/// Marks not counted each counted hop among `hops` (one grain's) whose flight overlaps one of
/// its lasting contacts `ks`: it ends after the contact's first collision and takes off
/// before [`STREAK_GAP`] after its last (the streak's own reach: a contact within it would
/// have continued the streak), and counts it to the first such contact. Called only on hops
/// whose overlap is final ([`World::hand_on_all`]).
fn mark_lasting(hops: &mut [HopRecord], ks: &[u32], lasting: &mut [LastingContact]) {
    for h in hops.iter_mut().filter(|h| h.counted) {
        let hit = ks.iter().find(|&&k| {
            let l = &lasting[k as usize];
            h.t_impact > l.t_first && h.t_takeoff <= l.t_last + STREAK_GAP
        });
        if let Some(&k) = hit {
            h.counted = false;
            lasting[k as usize].hops_not_counted += 1;
        }
    }
}

/// One grain's part of the commit of the window ending at `hi` ([`Slot::commit`]), if it has
/// any (it `moved` since the last, or trajectory samples are written: `all`); `true` if it then
/// has records to hand on. `reach` is the grain's [`reach`] (`live.t_final()`, infinite once
/// it has ended): it keeps its next checkpoint's box if it will step before `keep_until`.
fn commit_grain<I: Integrator<GrainSystem> + Clone>(
    s: &mut Slot<I>,
    moved: &mut bool,
    reach: f64,
    hi: f64,
    keep_until: f64,
    all: bool,
    local: &mut LocalSpares<'_, I>,
) -> bool {
    if !(all || *moved) {
        return false;
    }
    s.commit(hi, reach < keep_until, local);
    *moved = false;
    let samples = s.samples.as_ref().is_some_and(|m| !m.trajectory.is_empty());
    !s.hops.is_empty() || samples
}

/// Grain `g`'s box in the window `[lo, hi]`: [`Slot::swept_box`], read from its [`Hot`] copy
/// when its last recorded piece spans the whole window (the same evaluations, so the same box
/// to the bit), from the slot otherwise. `reach` is the grain's [`reach`].
fn window_box<I: Integrator<GrainSystem> + Clone>(
    s: &Slot<I>,
    h: &Hot,
    reach: f64,
    g: usize,
    lo: f64,
    hi: f64,
    margin: f64,
) -> Option<SweptBox> {
    let p = &h.last;
    let inside = reach.is_finite()
        && h.t_release <= lo
        && h.t_end >= hi
        && p.path.basis.h != 0.0
        && p.t_a <= lo
        && p.t_b >= hi
        && lo < hi;
    if !inside {
        return s.swept_box(g, lo, hi, margin);
    }
    let mut bx = SweptBox::empty(g);
    for t in [lo, hi, 0.5 * (lo + hi)] {
        bx.add(p.path.eval(t));
    }
    Some(bx.widened(0.5 * h.diameter + margin))
}

/// The time up to which the grain's trajectory is final ([`Solver::t_final`]; infinite once
/// it has ended): [`Slot::advance`] to a time before it does nothing.
fn reach<I: Integrator<GrainSystem> + Clone>(s: &Slot<I>) -> f64 {
    if s.finished_at.is_some() {
        f64::INFINITY
    } else {
        s.live.t_final()
    }
}

/// The random stream of the collision that is grain `a`'s `contact`-th resolved contact (`a`
/// the pair's lower index): `PAIR_STREAM | a << 32 | contact`. Grain indices are below 2²⁰
/// (`scene::limits::GRAINS_COUNT_MAX`) and a grain's contacts below 2³² (a run resolves at
/// most `scene::limits::MAX_COLLISIONS`), so streams never repeat.
fn pair_stream(a: usize, contact: u32) -> u64 {
    PAIR_STREAM | (a as u64) << 32 | u64::from(contact)
}

/// Fewest excluded pairs whose ends are decided in parallel: below, the parallel part costs
/// more than it saves (measured at 3 000 grains × 1 s, some 600 pairs: 0.043 s in all on one
/// thread, 0.067 s on two).
const EXCLUSIONS_IN_PARALLEL: usize = 4096;

/// Two grains whose gap is within this fraction of the smaller diameter are touching, not
/// overlapping (the gap of a pair that collided, read from two solvers' outputs, is zero to
/// rounding: about 1e-16 of the positions).
use crate::collision::narrow::TOUCH;

/// The speed past which a grain has run away (m/s): far beyond anything a grain reaches in
/// water, 1000 u*, never below 10 m/s, and never below ten times the fastest release speed
/// of the scene (releases are allowed up to ±100 m/s, `scene::limits::RELEASE_SPEED`: a grain
/// launched fast is not a runaway because it collides).
fn runaway_limit(scene: &Scene) -> f64 {
    let fastest = (0..scene.count)
        .map(|i| {
            let (_, y) = release_state(scene, i);
            y[2].hypot(y[3])
        })
        .fold(0.0, f64::max);
    (1000.0 * scene.flow.shear_velocity)
        .max(10.0)
        .max(10.0 * fastest)
}

/// A contact found in a window: pair `(a, b)` touches at `t`; `va`, `vb` are the grains'
/// [`World::version`] when it was found. Ordered by time, ties by pair: the canonical order
/// contacts are resolved in, whatever order they were found in.
#[derive(Debug, Clone, Copy)]
struct Contact {
    t: f64,
    a: usize,
    b: usize,
    va: u32,
    vb: u32,
}

impl Ord for Contact {
    fn cmp(&self, other: &Self) -> Ordering {
        self.t
            .total_cmp(&other.t)
            .then((self.a, self.b).cmp(&(other.a, other.b)))
            .then((self.va, self.vb).cmp(&(other.va, other.vb)))
    }
}
impl PartialOrd for Contact {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl PartialEq for Contact {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Contact {}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrators::{Dopri5, Dopri5Options};
    use crate::scene::SceneFile;

    /// The dense strip of `benches/world.rs` with `n` grains over `duration`.
    fn strip(n: usize, duration: f64) -> Scene {
        let d = 0.006;
        let mut text = format!(
            "duration = {duration}\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\nslope = 0.005\n\
             critical_shear_velocity = 0.0168\n[grains]\ndiameter = 0.006\ndensity = 1080.0\n\
             [grains.release]\nschedule = \"list\"\n"
        );
        for i in 0..n {
            let x = (i / 3) as f64 * 3.0 * d + (i % 3) as f64 * d;
            let h = [0.5, 2.0, 3.5][i % 3];
            text += &format!("[[grains.release.grain]]\nt = 0.0\nx = {x:?}\nheight = {h}\n");
        }
        text += "[collision]\nmodel = \"paper\"\nbeta_max = 1.0\n";
        SceneFile::parse(&text).unwrap().validate().unwrap()
    }

    /// A cancelled run stops inside a window, at its next collision, not only between windows
    /// (trial 8: a window that resolved collisions without end ignored SIGTERM). Windows with
    /// no collision to resolve run as before; the strip's first window with one returns
    /// `Cancelled`. Reference: the same strip uncancelled collides in that window.
    #[test]
    fn a_cancelled_run_stops_inside_a_window() {
        let scene = strip(300, 0.2);
        let cfg = scene.collision.expect("collisions on");
        let make = || Dopri5::new(Dopri5Options::with_tolerances(1e-6, 1e-9));
        let cancelled = Progress::new();
        cancelled.cancel();
        let mut world = World::new(&scene, &cfg, make).unwrap();
        let mut sink = CollectSink::new(scene.count);
        let mut t = 0.0;
        let stopped_at = loop {
            assert!(t < scene.duration, "the strip never collided");
            let hi = (t + cfg.window_max).min(scene.duration);
            match world.window(t, hi, &cancelled) {
                Ok(()) => {
                    world.hand_on(&mut sink);
                    t = hi;
                }
                Err(SimError::Cancelled) => break t,
                Err(e) => panic!("{e}"),
            }
        };
        assert_eq!(world.tally.count(), 0, "no collision before the stop");
        // Uncancelled, the same windows run and the stopping window resolves collisions.
        let mut world = World::new(&scene, &cfg, make).unwrap();
        let mut t = 0.0;
        while t <= stopped_at {
            let hi = (t + cfg.window_max).min(scene.duration);
            world.window(t, hi, &Progress::new()).unwrap();
            world.hand_on(&mut sink);
            t = hi;
        }
        assert!(world.tally.count() > 0);
    }

    /// The box a window reads from the dense copy of a grain's last step is the box its slot
    /// gives, bit for bit, for every grain in every window of a colliding strip; and the dense
    /// copy is used for most grain-windows (the reason it exists).
    #[test]
    fn boxes_from_the_dense_copy_are_the_slots_boxes() {
        let scene = strip(300, 0.2);
        let cfg = scene.collision.expect("collisions on");
        let mut world = World::new(&scene, &cfg, || {
            Dopri5::new(Dopri5Options::with_tolerances(1e-6, 1e-9))
        })
        .unwrap();
        let margin = 0.05 * scene.min_diameter();
        let (mut t, mut fast, mut all) = (0.0, 0usize, 0usize);
        let mut sink = CollectSink::new(scene.count);
        while t < scene.duration {
            let hi = (t + cfg.window_max).min(scene.duration);
            world.advance_all(t, hi).unwrap();
            for g in 0..scene.count {
                let from_slot = world.slots[g].swept_box(g, t, hi, margin);
                assert_eq!(world.box_of[g], from_slot, "grain {g}, [{t}, {hi}]");
                let h = &world.hot[g];
                if world.reach[g].is_finite() && h.last.t_a <= t && h.last.t_b >= hi {
                    fast += 1;
                }
                all += 1;
            }
            world.window(t, hi, &Progress::new()).unwrap();
            world.hand_on(&mut sink);
            t = hi;
        }
        assert!(world.tally.count() > 0, "the strip collides");
        assert!(
            fast * 2 > all,
            "dense copy used for {fast} of {all} grain-windows"
        );
    }
}
