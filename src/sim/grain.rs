//! One saltating grain as a [`System`] with events: its flight (physics), its contacts with
//! the bed (collision), and the recording of its hops.
//!
//! Guards (all located on the integrator's continuous output):
//! - 0, **bed** (falling): stochastic bed `z − (Δ + D/2)`; geometric bed the gap to the
//!   nearest bed grain. Reset: rebound (repeated impacts while it still points into the bed),
//!   stop detection, relaunch or rest; the hop ends and the next begins.
//! - 1, **apex** (falling zero of `w`): observed, raises the hop's SH.
//! - 2, **surface** (rising, only with a depth): `z − (H − D/2)`; reset `w → −|w|`, counted.
//!
//! SH is the maximum of `z − (Δ + D/2)` over the hop, whatever happens in it. The trajectory
//! is smooth between resets, so its maximum is either at an interior apex (the located falling
//! zero of `w`) or at a reset: a surface reflection, a grain–grain collision (applied by the
//! world through [`GrainSystem::note_pair_collision`]) or the take-off. Every one of these
//! raises the hop's SH with the height at that instant. A reset that turns `w` from rising to
//! falling (the surface, a collision) has no zero of `w` to locate: without the second rule
//! such hops kept an earlier apex, or 0.

use std::cell::RefCell;
use std::sync::{Arc, Weak};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::collision::BedModel;
use crate::integrators::{Direction, FiredEvent, ResetAction, SecondOrder, System, ZenoAction};
use crate::physics::Flight;
use crate::scene::{BedConfig, OnStop, Scene};

/// Guard indices.
pub mod guard {
    /// Bed contact.
    pub const BED: usize = 0;
    /// Apex.
    pub const APEX: usize = 1;
    /// Water surface.
    pub const SURFACE: usize = 2;
}

/// One hop: from one bed impact (or the release, hop 0) to the next impact.
#[derive(Debug, Clone, PartialEq, serde::Serialize, Default)]
pub struct HopRecord {
    /// Grain index.
    pub particle: usize,
    /// Hop index of that grain (0 starts at the release).
    pub hop: u32,
    /// Take-off time (s).
    pub t_takeoff: f64,
    /// Impact time (s).
    pub t_impact: f64,
    /// Duration (s).
    pub duration: f64,
    /// Take-off position (m).
    pub x_takeoff: f64,
    /// Impact position (m).
    pub x_impact: f64,
    /// Saltation length SL = Δx (m).
    pub sl: f64,
    /// Saltation height SH: highest bottom of the grain above the crest level (m).
    pub sh: f64,
    /// Saltation velocity SV = SL / duration (m/s).
    pub sv: f64,
    /// Take-off velocity (m/s).
    pub u_takeoff: f64,
    /// Take-off velocity (m/s).
    pub w_takeoff: f64,
    /// Impact velocity (m/s).
    pub u_impact: f64,
    /// Impact velocity (m/s).
    pub w_impact: f64,
    /// Take-off angle atan2(w, u) (degrees).
    pub takeoff_angle_deg: f64,
    /// Impact angle atan2(−w, u) (degrees, positive downward).
    pub impact_angle_deg: f64,
    /// Whether the hop started from a relaunch after a stop (its take-off is artificial).
    pub relaunched: bool,
    /// Whether the hop was cut short by a stop caught by the Zeno guard (chattering on the
    /// bed) rather than ended by a located bed impact: `t_impact` is then the time of the stop.
    pub cut: bool,
    /// Grain–grain collisions during the hop (0 without a collision model).
    pub pair_collisions: u32,
    /// Reflections at the water surface during the hop.
    pub surface_hits: u32,
    /// Whether the hop enters the statistics (see [`HopRecord::is_counted`]).
    pub counted: bool,
}

impl HopRecord {
    /// Index of the first counted hop: hop 0 runs from the release to the first impact, and
    /// the first two bed-to-bed hops (1 and 2) are the start-up transient (MODEL §4: "the
    /// first 2 hops of every particle are left out").
    pub const FIRST_COUNTED: u32 = 3;

    /// The counted-hop rule: a hop enters the statistics when it is a whole physical hop past
    /// the start-up, i.e. `hop ≥ 3`, it did not take off from a relaunch (an artificial
    /// take-off velocity) and it was not cut by a stop (it ended in a located bed impact). A
    /// hop that ends in an impact too weak to rebound is counted: its take-off and its
    /// landing are both real; the hop after it (the relaunch) is not.
    pub fn is_counted(hop: u32, relaunched: bool, cut: bool) -> bool {
        hop >= Self::FIRST_COUNTED && !relaunched && !cut
    }

    /// A *contact hop*: one with a grain–grain collision in it that lasted less than
    /// [`CONTACT_HOP`] · √(D/g) (D the grain's diameter, g gravity), which is not counted.
    /// The model has no resting contact: a grain pressed on the bed by another bounces
    /// between the two, and each bounce is a "hop" of picoseconds to nanoseconds (trial 19:
    /// 125 948 of them; trials 20 and 21: chatters of 15 and 53 contacts, cut short by the
    /// grains parting or the run's end, whose bounces were all of a run's counted hops). A
    /// streak of 100 contacts is a lasting contact (docs/model.md §5.2), but a shorter chatter
    /// is not: this rule catches its bounces whatever their number.
    pub fn is_contact_hop(pair_collisions: u32, duration: f64, contact_hop_time: f64) -> bool {
        pair_collisions > 0 && duration < contact_hop_time
    }
}

/// Shortest hop with a grain–grain collision in it that is counted, in units of the grain's
/// time scale √(D/g) ([`HopRecord::is_contact_hop`]): 2.5 µs for a 6 mm grain, 0.57 µs for
/// 0.32 mm. Measured (18 Dec, hops with a collision, duration / √(D/g)): the bounces of pinned
/// grains at most 1.2e-5 (trial 19's 112 447 and the short chatters of trials 20 and 21);
/// under the paper's response, in the dense strip of 30 000 grains (34 664 such hops) and the
/// paper's 30-grain scene, at least 5.8e-4 and 3.8e-2; under the geometric response the dense
/// strip's shortest were 4e-5 (a 1 µs hop of a 6 mm grain rising 5e-8 m, between two
/// neighbours: a short chatter, not counted) and then 1.3e-4.
pub const CONTACT_HOP: f64 = 1e-4;

/// Counters of one grain.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct GrainCounters {
    /// Bed impacts.
    pub bed_impacts: u64,
    /// Repeated impacts drawn because a rebound still pointed into the bed.
    pub repeated_impacts: u64,
    /// Stops (too weak a rebound, or chattering caught by the Zeno guard).
    pub stops: u64,
    /// Relaunches after a stop.
    pub relaunches: u64,
    /// Reflections at the water surface.
    pub surface_hits: u64,
}

#[derive(Debug, Clone, Copy)]
struct HopInProgress {
    index: u32,
    t0: f64,
    x0: f64,
    u0: f64,
    w0: f64,
    sh: f64,
    relaunched: bool,
    pair_collisions: u32,
    surface_hits: u32,
}

/// What a grain's guards and reset maps read and never change, behind an `Arc` that its live
/// solver and its checkpoints share (and the grains that have the same, see [`shared`]).
#[derive(Debug, PartialEq)]
struct GrainConstants {
    bed: BedConfig,
    takeoff_z: f64,
    surface_z: Option<f64>,
    relaunch_velocity: [f64; 2],
    /// The scene's seed: with the stream `particle`, names the grain's random stream.
    seed: u64,
    /// [`CONTACT_HOP`] · √(D/g) (s): a hop with a collision in it and shorter than this is not
    /// counted ([`HopRecord::is_contact_hop`]).
    contact_hop_time: f64,
}

thread_local! {
    /// The flight and constants of the grain made last on this thread: a world makes its
    /// grains one after the other, and grains of one size share them.
    static LAST_MADE: RefCell<(Weak<Flight>, Weak<GrainConstants>)> =
        const { RefCell::new((Weak::new(), Weak::new())) };
}

/// `value` behind an `Arc`: the one `last` points to if it is still alive and equal (the
/// grains of a scene with one grain size then share one flight and one set of constants,
/// instead of 350 B each), a new one otherwise. Equal values are the same numbers: they come
/// from the same scene-wide inputs and the grain's positive diameter and density.
fn shared<T: PartialEq>(last: &mut Weak<T>, value: T) -> Arc<T> {
    if let Some(a) = last.upgrade() {
        if *a == value {
            return a;
        }
    }
    let a = Arc::new(value);
    *last = Arc::downgrade(&a);
    a
}

/// The grain system.
///
/// Memory (issue 12): the many-grain world keeps three copies of every grain's system (the
/// live solver and two checkpoints), so the system holds only what changes as the grain
/// moves. The flight dynamics and the other constants are shared (`Arc`, read through one
/// pointer) by the copies of a grain and by the grains made one after the other with the same
/// (one size: see `shared`), and the random stream is kept as its position: the generator
/// (ChaCha8, 304 B) is rebuilt at that word position at a bed impact, the only place that
/// draws, and gives the same numbers bit for bit as one generator kept alive would.
#[derive(Debug)]
pub struct GrainSystem {
    /// The flight dynamics (shared by the copies of the grain's system).
    pub flight: Arc<Flight>,
    consts: Arc<GrainConstants>,
    /// The grain's index (below `scene::limits::GRAINS_COUNT_MAX`; `u32`, so that it packs
    /// with the flags: 8 B off each of a grain's three copies).
    particle: u32,
    /// Position of the grain's random stream, in 32-bit words ([`ChaCha8Rng::get_word_pos`]).
    rng_word_pos: u64,
    hop: HopInProgress,
    /// Completed hops.
    pub hops: Vec<HopRecord>,
    /// Counters.
    pub counters: GrainCounters,
    /// Whether the grain came to rest (`on_stop = "rest"`).
    pub resting: bool,
    /// Geometric bed: the last rebound still headed down (into the next bed grain), so the
    /// next contact continues the same impact sequence instead of ending a hop.
    awaiting_takeoff: bool,
}

// Field by field, reusing the destination's buffers, as `clone_reusing!` does, except that the
// hop buffer is sized to its hops and no more (`clone_hops`). Both list every field (an
// exhaustive destructuring: a field added to the struct and not here is a compile error).
impl Clone for GrainSystem {
    fn clone(&self) -> Self {
        let Self {
            flight,
            consts,
            particle,
            rng_word_pos,
            hop,
            hops,
            counters,
            resting,
            awaiting_takeoff,
        } = self;
        // `Vec::clone` allocates exactly `len`.
        Self {
            flight: Arc::clone(flight),
            consts: Arc::clone(consts),
            particle: *particle,
            rng_word_pos: *rng_word_pos,
            hop: *hop,
            hops: hops.clone(),
            counters: *counters,
            resting: *resting,
            awaiting_takeoff: *awaiting_takeoff,
        }
    }

    fn clone_from(&mut self, src: &Self) {
        let Self {
            flight,
            consts,
            particle,
            rng_word_pos,
            hop,
            hops,
            counters,
            resting,
            awaiting_takeoff,
        } = src;
        // `Arc::clone_from` is a plain `clone`: two atomic writes to a count that every grain
        // of one size shares, at every checkpoint, on both threads (the line moves between the
        // cores). The grain's own copies already point at the same flight and constants.
        if !Arc::ptr_eq(&self.flight, flight) {
            self.flight = Arc::clone(flight);
        }
        if !Arc::ptr_eq(&self.consts, consts) {
            self.consts = Arc::clone(consts);
        }
        self.particle = *particle;
        self.rng_word_pos = *rng_word_pos;
        self.hop = *hop;
        clone_hops(&mut self.hops, hops);
        self.counters = *counters;
        self.resting = *resting;
        self.awaiting_takeoff = *awaiting_takeoff;
    }
}

/// `dst = src`, reusing `dst`'s buffer when it is large enough and otherwise sizing it to
/// `src` exactly. Memory (issue 12): `Vec`'s own `clone_from` (and `push`) grows a buffer to
/// at least 4 records (544 B), and the many-grain world's checkpoints copy a grain's one or
/// two hops not yet handed on at every window: 10.9 MB of hop buffers at the peak of the
/// 30 000-grain strip (0.2 s, massif), most of it room for records never written.
pub(crate) fn clone_hops(dst: &mut Vec<HopRecord>, src: &[HopRecord]) {
    dst.clear();
    dst.reserve_exact(src.len());
    dst.extend_from_slice(src);
}

/// Draws of one contact's normal before giving up on shadowing.
const MAX_SHADOW_DRAWS: u32 = 100;

/// Geometric bed: a bed grain within this fraction of the grain's diameter counts as touched
/// at a rebound (`BedGeometry::touched_into`): far more than the travel during the driver's
/// grace interval after a reset (about 1e-11 m), far less than any gap a step could cross
/// unseen.
const VALLEY_TOUCH: f64 = 1e-6;

/// Geometric bed: after a rebound the grain's centre is placed this fraction of its diameter
/// clear of the bed grains it touches ([`crate::collision::BedGeometry::separate`]): above the
/// located contact's rounding error inside the bed grain (about 1e-13 D) and what the event
/// time tolerance allows (about 1e-11 D at 1 m/s), far below [`VALLEY_TOUCH`], so that the
/// valley rule still sees a bed grain touched.
const REBOUND_CLEAR: f64 = 1e-9;

impl GrainSystem {
    /// Grain `particle` of `scene`, released at time `t0` in state `y0`. Its random stream is
    /// ChaCha8 seeded with the scene's seed on stream `particle`: independent of every other
    /// grain and of the thread that runs it.
    ///
    /// The grain flies with its own diameter and density ([`Scene::grain_of`]: a `list`
    /// release may give each grain its own), which set its forces, its take-off height and the
    /// height at which it meets the water surface.
    pub fn new(scene: &Scene, particle: usize, t0: f64, y0: &[f64; 4]) -> Self {
        let grain = scene.grain_of(particle);
        let flight = Flight::new(grain, scene.fluid, scene.flow, scene.forces, scene.slope);
        let d = grain.diameter;
        let takeoff_z = scene.bed.geometry.takeoff_height(d);
        let ustar = scene.flow.shear_velocity;
        let consts = GrainConstants {
            bed: scene.bed,
            takeoff_z,
            surface_z: scene.flow.depth.map(|h| h - 0.5 * d),
            relaunch_velocity: [2.0 * ustar, 2.0 * ustar],
            seed: scene.seed,
            contact_hop_time: CONTACT_HOP * (d / scene.fluid.gravity).sqrt(),
        };
        let (flight, consts) =
            LAST_MADE.with_borrow_mut(|(f, c)| (shared(f, flight), shared(c, consts)));
        Self {
            flight,
            consts,
            particle: u32::try_from(particle).expect("grain indices are below 2^32"),
            rng_word_pos: 0,
            hop: HopInProgress {
                index: 0,
                t0,
                x0: y0[0],
                u0: y0[2],
                w0: y0[3],
                sh: y0[1] - takeoff_z,
                relaunched: false,
                pair_collisions: 0,
                surface_hits: 0,
            },
            hops: Vec::new(),
            counters: GrainCounters::default(),
            resting: false,
            awaiting_takeoff: false,
        }
    }

    /// Height of the grain centre when its bottom is on the crest level (m).
    pub fn takeoff_height(&self) -> f64 {
        self.consts.takeoff_z
    }

    /// The grain's random stream at its current position: ChaCha8 seeded with the scene's
    /// seed, stream `particle`, at the word position kept. Store its
    /// [`ChaCha8Rng::get_word_pos`] back after drawing.
    fn rng(&self) -> ChaCha8Rng {
        let mut rng = ChaCha8Rng::seed_from_u64(self.consts.seed);
        rng.set_stream(u64::from(self.particle));
        rng.set_word_pos(u128::from(self.rng_word_pos));
        rng
    }

    /// Counts a grain–grain collision at `t` in the hop in progress, the grain being in state
    /// `y` at the contact (its position is unchanged by the collision) and leaving it with
    /// velocity `v_after`: the height there may be the highest of the hop. On the geometric
    /// bed, between a rebound still heading into the next bed grain and the take-off, no hop is
    /// in progress: the collision launches the grain, and a new hop starts at it. (Until 17 Dec
    /// it was counted into the hop already closed, and that flight was in no row; trial 4.)
    pub fn note_pair_collision(&mut self, t: f64, y: &[f64], v_after: [f64; 2]) {
        if self.awaiting_takeoff {
            self.awaiting_takeoff = false;
            self.open_hop(t, &[y[0], y[1], v_after[0], v_after[1]], false);
        } else {
            self.raise_sh(y);
        }
        self.hop.pair_collisions += 1;
    }

    /// Raises the hop's SH to the height of state `y`, if higher.
    #[inline]
    fn raise_sh(&mut self, y: &[f64]) {
        self.hop.sh = self.hop.sh.max(y[1] - self.consts.takeoff_z);
    }

    fn close_hop(&mut self, t: f64, y: &[f64], cut: bool) {
        let h = self.hop;
        let duration = t - h.t0;
        let sl = y[0] - h.x0;
        // Room for this hop only (`clone_hops`): a grain holds one or two hops at a time.
        self.hops.reserve_exact(1);
        self.hops.push(HopRecord {
            particle: self.particle as usize,
            hop: h.index,
            t_takeoff: h.t0,
            t_impact: t,
            duration,
            x_takeoff: h.x0,
            x_impact: y[0],
            sl,
            sh: h.sh,
            sv: if duration > 0.0 { sl / duration } else { 0.0 },
            u_takeoff: h.u0,
            w_takeoff: h.w0,
            u_impact: y[2],
            w_impact: y[3],
            takeoff_angle_deg: h.w0.atan2(h.u0).to_degrees(),
            impact_angle_deg: (-y[3]).atan2(y[2]).to_degrees(),
            relaunched: h.relaunched,
            cut,
            pair_collisions: h.pair_collisions,
            surface_hits: h.surface_hits,
            counted: HopRecord::is_counted(h.index, h.relaunched, cut)
                && !HopRecord::is_contact_hop(
                    h.pair_collisions,
                    duration,
                    self.consts.contact_hop_time,
                ),
        });
    }

    fn open_hop(&mut self, t: f64, y: &[f64], relaunched: bool) {
        self.hop = HopInProgress {
            index: self.hop.index + 1,
            t0: t,
            x0: y[0],
            u0: y[2],
            w0: y[3],
            sh: y[1] - self.consts.takeoff_z,
            relaunched,
            pair_collisions: 0,
            surface_hits: 0,
        };
    }

    /// The rebound off the bed at `(x, z)` with incoming velocity `v`; `None` if the grain
    /// stopped.
    fn rebound(&mut self, x: f64, z: f64, v_in: [f64; 2]) -> Option<[f64; 2]> {
        let d = self.flight.grain.diameter;
        let rho_s = self.flight.grain.density;
        let mu = self.flight.fluid.dynamic_viscosity();
        let bed = self.consts.bed;
        let geo = bed.geometry;
        let law = bed.rebound;
        let mut v = v_in;
        match bed.model {
            BedModel::Stochastic => {
                let mut rng = self.rng();
                for attempt in 0..bed.max_repeated_impacts {
                    if attempt > 0 {
                        self.counters.repeated_impacts += 1;
                    }
                    let n = geo.stochastic_normal(d, v, &mut rng, MAX_SHADOW_DRAWS);
                    let vn = (v[0] * n[0] + v[1] * n[1]).abs();
                    let e = law.effective_restitution(vn, rho_s, d, mu);
                    v = law.rebound(v, n, e);
                    if v[1] > 0.0 {
                        break;
                    }
                }
                // Below 2^64 words: a grain draws a few words per impact.
                self.rng_word_pos = rng.get_word_pos() as u64;
                if v[1] <= 0.0 {
                    return None;
                }
            }
            BedModel::Geometric => {
                // The contact is with a definite bed grain; a rebound still heading down meets
                // the next grain as a new located event. Unless the grain already touches that
                // grain (in a valley it touches two): then the rebound off it follows at once,
                // a repeated impact, and so on while the grain moves into a bed grain it
                // touches. (Until 17 Dec such a rebound was left to the guard, which cannot see
                // a contact that is already closed: the grain sank through the bed, trial 4.)
                let touch = VALLEY_TOUCH * d;
                let (_, mut k) = geo.gap(d, x, z);
                let mut wedged = true;
                for attempt in 0..bed.max_repeated_impacts {
                    if attempt > 0 {
                        self.counters.repeated_impacts += 1;
                    }
                    let n = geo.geometric_normal(k, x, z);
                    let vn = (v[0] * n[0] + v[1] * n[1]).abs();
                    let e = law.effective_restitution(vn, rho_s, d, mu);
                    v = law.rebound(v, n, e);
                    match geo.touched_into(d, x, z, v, k, touch) {
                        Some(j) => k = j,
                        None => {
                            wedged = false;
                            break;
                        }
                    }
                }
                if wedged {
                    // Still moving into the bed grains it touches after every rebound: held in
                    // the valley, a stop.
                    return None;
                }
                // Too weak to rise off the bed grain: the normal velocity after the rebound
                // against what presses the grain onto the bed grain (gravity's normal part,
                // less the centripetal need of the tangential velocity on the contact circle)
                // gives a rise below the stop threshold. A stop, as for a rebound upwards with
                // too low an apex (below). Without it a grain left sliding on a bed grain's
                // flank (restitution 0 or small) chattered in ever shorter excursions until
                // one ended inside the driver's grace interval after the reset, where no
                // crossing is seen, and it sank through the bed (trial 4).
                let n = geo.geometric_normal(k, x, z);
                let vn = v[0] * n[0] + v[1] * n[1];
                let vt2 = (v[0] * v[0] + v[1] * v[1] - vn * vn).max(0.0);
                let r_contact = 0.5 * (d + geo.diameter);
                // What presses the grain onto the bed grain: every force of the grain's
                // equations at the contact with the rebound's velocity (submerged weight,
                // drag, lift, ...: `Flight::acceleration`), its part along −n, less the
                // centripetal need. Until 17 Dec gravity's part alone: a grain rebounding
                // along a bed grain's upstream flank, pushed onto it by the drag, was taken
                // to leave the surface and slid along it in micro-hops (trial 5).
                let (ax, az) = self.flight.acceleration(z, v[0], v[1]);
                let press = -(ax * n[0] + az * n[1]) - vt2 / r_contact;
                if press > 0.0 && vn * vn < 2.0 * press * bed.stop_apex_fraction * d {
                    return None;
                }
                if v[1] <= 0.0 {
                    return Some(v);
                }
            }
        }
        // Too weak to leave the bed: the apex of a free rise under submerged gravity.
        let apex = v[1] * v[1] / (2.0 * self.flight.effective_gravity);
        if apex < bed.stop_apex_fraction * d {
            return None;
        }
        Some(v)
    }

    /// Whether a relaunch with `(2u*, 2u*)` would itself clear the stop threshold. When it
    /// would not (a flow too weak to move the grain), relaunching would only stop again at
    /// once, forever: the grain rests instead.
    fn relaunch_can_leave(&self) -> bool {
        let w = self.consts.relaunch_velocity[1];
        w * w / (2.0 * self.flight.effective_gravity)
            >= self.consts.bed.stop_apex_fraction * self.flight.grain.diameter
    }

    /// A stopped grain: relaunch (state changed, `true`) or rest (`false`).
    fn stop(&mut self, y: &mut [f64]) -> bool {
        self.counters.stops += 1;
        let c = &*self.consts;
        match c.bed.on_stop {
            OnStop::Relaunch if self.relaunch_can_leave() => {
                self.counters.relaunches += 1;
                y[1] = y[1].max(c.takeoff_z);
                y[2] = c.relaunch_velocity[0];
                y[3] = c.relaunch_velocity[1];
                true
            }
            OnStop::Relaunch | OnStop::Rest => {
                self.resting = true;
                y[2] = 0.0;
                y[3] = 0.0;
                false
            }
        }
    }
}

impl GrainSystem {
    /// A grain released with its bottom on (or below) the bed and not rising is on the bed at
    /// its release: the bed contact is applied at `t0` before the first step (rebound, stop,
    /// relaunch or rest, as at any impact), and `y` becomes the state after it. Without this a
    /// grain released at `height = 0` falling with the flow never crossed the bed guard (it
    /// starts at zero, and a guard that is zero at `t0` does not fire, `docs/model.md` §1.3)
    /// and sank through the bed. Returns the contact's [`ResetAction`] (`Stop`: the grain
    /// rests from its release), or `None` when the grain is above the bed or rising.
    pub fn settle_release(&mut self, t0: f64, y: &mut [f64; 4]) -> Option<ResetAction> {
        let mut g = [0.0; 3];
        let n = self.n_events();
        self.guards(t0, y, &mut g[..n]);
        if g[guard::BED] > 0.0 || y[3] > 0.0 {
            return None;
        }
        let fired = [FiredEvent {
            index: guard::BED,
            direction: Direction::Falling,
        }];
        Some(self.reset(t0, y, &fired))
    }
}

impl System for GrainSystem {
    fn dim(&self) -> usize {
        4
    }

    #[inline]
    fn rhs(&self, _t: f64, y: &[f64], dydt: &mut [f64]) {
        self.flight.rhs(y, dydt);
    }

    /// The flow is steady: the grain's equations do not depend on time.
    fn is_autonomous(&self) -> bool {
        true
    }

    /// The analytic Jacobian of the grain's equations ([`crate::physics::Flight::jacobian`]),
    /// for the stiff method.
    fn jacobian(&self, _t: f64, y: &[f64], jac: &mut [f64]) -> bool {
        self.flight.jacobian(y, jac);
        true
    }

    fn n_events(&self) -> usize {
        if self.consts.surface_z.is_some() {
            3
        } else {
            2
        }
    }

    fn event_direction(&self, k: usize) -> Direction {
        if k == guard::SURFACE {
            Direction::Rising
        } else {
            Direction::Falling
        }
    }

    #[inline]
    fn guards(&self, _t: f64, y: &[f64], g: &mut [f64]) {
        let c = &*self.consts;
        g[guard::BED] = match c.bed.model {
            BedModel::Stochastic => y[1] - c.takeoff_z,
            BedModel::Geometric => c.bed.geometry.gap(self.flight.grain.diameter, y[0], y[1]).0,
        };
        g[guard::APEX] = y[3];
        if let Some(zs) = c.surface_z {
            g[guard::SURFACE] = y[1] - zs;
        }
    }

    /// The geometric bed's crests can hide a crossing inside a step
    /// ([`crate::collision::BedGeometry::hidden_dip`]). The stochastic bed's level could hide
    /// one only in a trough below the crests inside one step, which is not checked (none was
    /// found in the scenes measured, `docs/model.md` §1.3).
    #[inline]
    fn may_hide_crossings(&self) -> bool {
        self.consts.bed.model == BedModel::Geometric
    }

    fn hidden_crossing(
        &self,
        t0: f64,
        t1: f64,
        dense: &mut dyn FnMut(f64, &mut [f64]),
    ) -> Option<f64> {
        self.consts
            .bed
            .geometry
            .hidden_dip(self.flight.grain.diameter, t0, t1, dense)
    }

    fn reset(&mut self, t: f64, y: &mut [f64], fired: &[FiredEvent]) -> ResetAction {
        let has = |k| fired.iter().any(|f| f.index == k);
        // Whatever fired, the state before the reset is a point of the hop.
        self.raise_sh(y);
        if has(guard::BED) {
            self.counters.bed_impacts += 1;
            if self.awaiting_takeoff {
                self.counters.repeated_impacts += 1;
            } else {
                self.close_hop(t, y, false);
            }
            let relaunched = match self.rebound(y[0], y[1], [y[2], y[3]]) {
                Some(v) => {
                    y[2] = v[0];
                    y[3] = v[1];
                    if self.consts.bed.model == BedModel::Geometric {
                        // Clear of the bed grains by a hair, so that the bed guard starts the
                        // next step positive (`BedGeometry::separate`).
                        let d = self.flight.grain.diameter;
                        (y[0], y[1]) =
                            self.consts
                                .bed
                                .geometry
                                .separate(d, y[0], y[1], REBOUND_CLEAR * d);
                    }
                    if v[1] <= 0.0 {
                        // Geometric bed: heading into the next bed grain; no hop yet.
                        self.awaiting_takeoff = true;
                        return ResetAction::Restart;
                    }
                    false
                }
                None => {
                    if !self.stop(y) {
                        return ResetAction::Stop;
                    }
                    true
                }
            };
            self.awaiting_takeoff = false;
            self.open_hop(t, y, relaunched);
            return ResetAction::Restart;
        }
        if has(guard::SURFACE) {
            self.counters.surface_hits += 1;
            self.hop.surface_hits += 1;
            y[3] = -y[3].abs();
            return ResetAction::Restart;
        }
        // Apex only: SH was raised above.
        ResetAction::Observe
    }

    fn on_zeno(&mut self, t: f64, y: &mut [f64]) -> ZenoAction {
        // Chattering on the bed is a stop. The hop in progress (if one is: on the geometric
        // bed a rebound may still be heading into the next bed grain) is cut there, recorded
        // with `cut = true` and never counted; the relaunch opens a new hop.
        self.raise_sh(y);
        if !self.awaiting_takeoff {
            self.close_hop(t, y, true);
        }
        self.awaiting_takeoff = false;
        if self.stop(y) {
            self.open_hop(t, y, true);
            ZenoAction::SwitchMode
        } else {
            ZenoAction::Stop
        }
    }
}

impl SecondOrder for GrainSystem {
    #[inline]
    fn accel(&self, _t: f64, q: &[f64], v: &[f64], a: &mut [f64]) {
        let (du, dw) = self.flight.acceleration(q[1], v[0], v[1]);
        a[0] = du;
        a[1] = dw;
    }
}
