//! Running a scene: every grain integrated on its own (its own adaptive steps and continuous
//! output), in parallel over grains, results gathered in grain order so the output does not
//! depend on the thread count.

use rayon::prelude::*;

use super::grain::GrainSystem;
use super::records::{
    CollectSink, CollisionStats, GrainRun, RecordSink, RunOutput, TrajectorySample,
};
use super::Progress;
use crate::collision::BedModel;
use crate::integrators::{
    IntegrationError, Integrator, MethodVisitor, Reading, ResetAction, Solver, SolverOptions,
    StepOutcome,
};
use crate::scene::Scene;

/// A simulation failure, naming the grain.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// The integration of one grain failed.
    #[error("grain {particle}")]
    Integration {
        /// The grain.
        particle: usize,
        /// What went wrong.
        #[source]
        source: IntegrationError,
    },
    /// A collision sent a grain faster than max(1000 u*, 10 m/s, 10 × the fastest release speed): collisions with β > 1 keep
    /// adding energy.
    #[error(
        "grain {particle} reached {speed:.3e} m/s (over max(1000 u*, 10 m/s, 10 × the fastest release speed)) after a collision at t = {t:e} s \
         with beta = {beta:.3}: collisions with beta > 1 can add energy without bound (cap beta with \
         collision.beta_max, e.g. 1, or use a constant beta); with beta <= 1 the grain was already \
         that fast (check the release velocities and the flow)"
    )]
    Runaway {
        /// The grain.
        particle: usize,
        /// Time of the collision (s).
        t: f64,
        /// Its speed after it (m/s).
        speed: f64,
        /// β of the collision.
        beta: f64,
    },
    /// A grain was released overlapping (or touching) a grain already in flight: with a
    /// collision model the pair would never be seen to collide.
    #[error(
        "grain {particle} is released at t = {t} s with its centre {distance:.3e} m from grain {other} \
         (in flight), not more than their contact distance {contact:.3e} m: grains must not start \
         overlapping; lengthen grains.release.interval (or separate the listed releases)"
    )]
    ReleaseOverlap {
        /// The grain released.
        particle: usize,
        /// The grain in flight it overlaps.
        other: usize,
        /// Release time (s).
        t: f64,
        /// Distance of the centres (m).
        distance: f64,
        /// Contact distance (D_a + D_b)/2 (m).
        contact: f64,
    },
    /// The run resolved `collision.max_collisions` contacts (collisions, and touches of pairs
    /// already moving apart) and would resolve more.
    #[error("{}", budget_message(*limit, *t, *touches, *no_exclusion))]
    CollisionBudget {
        /// The budget (contacts).
        limit: u64,
        /// Time of the contact that would have exceeded it (s).
        t: f64,
        /// Of the contacts resolved, the touches: contacts located where the pair was already
        /// moving apart along the line of centres (the geometric response), which change no
        /// velocity but cost a collision's work (both grains replayed and restarted). Until 18
        /// Dec they were not counted, and a lasting contact's chatter of them ran on past the
        /// budget (a streak of 151 114 contacts beside a budget of 100 000).
        touches: u64,
        /// Whether the scene tests contacts at fixed steps without exclusion
        /// (`exclusion = "none"`), where settled grains collide at every check: the message
        /// names that cause only then (it named it for every scene, also one with located
        /// contacts that merely had more collisions than its budget; found by a trial).
        no_exclusion: bool,
    },
    /// Grains collided again and again at one instant without coming apart: an inelastic
    /// collapse, which pairwise collisions cannot resolve (trial 8: a stack of grains in lasting
    /// contact with the geometric response and β = 0.1 collided thousands of times at one
    /// instant, and the run never ended).
    #[error(
        "grains {a} and {b} collided {count} times at t = {t:e} s without coming apart (more than {limit} collisions of one grain at one instant): an inelastic collapse of grains in lasting contact, which pairwise collisions cannot resolve; release the grains apart, or use a β nearer 1 or collision.model = \"paper\""
    )]
    CollisionCascade {
        /// The grain with the most collisions at the instant.
        a: usize,
        /// Its partner in the last of them.
        b: usize,
        /// The instant (s).
        t: f64,
        /// Grain `a`'s collisions at it.
        count: u32,
        /// The limit ([`crate::sim::CASCADE_MAX`]).
        limit: u32,
    },
    /// A grain ran out of steps, or the run out of its collision budget, while a pair was in
    /// a long streak of contacts without being seen apart: a lasting contact (the flow
    /// pressing a light grain on a heavier one), which the model, having no resting contact
    /// between grains, resolves only as an endless chatter of collisions (trial 11: a 10 µm
    /// grain on a 0.5 m one, one collision every 6 ns from t = 0.1106 s until its 10⁸ steps
    /// were spent at 0.119 s; trial 14: with short windows, until the 10⁷ collisions of
    /// `collision.max_collisions`).
    #[error(
        "{ended}, in a lasting contact: grains {a} and {b} {} from t = {t_first:e} to {t_last:e} s without coming apart, which the model cannot resolve (it has no resting contact between grains: docs/model.md §5.2); release the grains apart, or use collision.model = \"paper\"",
        streak_text(*count, *collisions)
    )]
    LastingContact {
        /// The pair's lower index.
        a: usize,
        /// The pair's higher index.
        b: usize,
        /// The grain that ran out of steps (`a` or `b`), or `None` when the run's collision
        /// budget ended it.
        particle: Option<usize>,
        /// The streak's first collision (s).
        t_first: f64,
        /// Its last (s).
        t_last: f64,
        /// The pair's contacts in the streak: its collisions and its touches (contacts where it
        /// was already moving apart, which change no velocity).
        count: u32,
        /// Of them, the collisions (until 18 Dec the message said "collided `count` times",
        /// touches included: 151 114 beside a run's 100 000 collisions).
        collisions: u32,
        /// What ended the run: "grain 1: step budget exhausted at t = … s after … steps", or
        /// "10000000 grain-grain collisions resolved by t = … s (collision.max_collisions)".
        ended: String,
    },
    /// The run was cancelled through its [`Progress`] (Ctrl-C in the CLI).
    #[error("cancelled")]
    Cancelled,
}

/// What a spent collision budget says first (also the start of a lasting contact's message
/// when the budget ended the run): the contacts resolved, and of them the touches if any.
pub(crate) fn budget_head(limit: u64, t: f64, touches: u64) -> String {
    if touches == 0 {
        format!("{limit} grain-grain collisions resolved by t = {t:e} s (collision.max_collisions)")
    } else {
        format!(
            "{limit} grain-grain contacts resolved by t = {t:e} s ({} collisions and {touches} \
             touches of pairs already moving apart; collision.max_collisions)",
            limit - touches.min(limit)
        )
    }
}

/// A lasting contact's streak: "collided N times", or with touches among its contacts "met N
/// times (C collisions, the others touches while already moving apart)".
fn streak_text(count: u32, collisions: u32) -> String {
    if collisions == count {
        format!("collided {count} times")
    } else {
        format!(
            "met {count} times ({collisions} collisions, the others touches while already moving apart)"
        )
    }
}

/// The message of [`SimError::CollisionBudget`].
fn budget_message(limit: u64, t: f64, touches: u64, no_exclusion: bool) -> String {
    let head = budget_head(limit, t, touches);
    if no_exclusion {
        format!(
            "{head}: pairs are colliding without end (settled grains with exclusion = \"none\" \
             collide at every check, and a fine check_interval makes that millions a second); \
             raise collision.max_collisions if the run really needs more, or coarsen \
             check_interval"
        )
    } else {
        format!("{head}: raise collision.max_collisions if the run needs more collisions")
    }
}

/// Initial state and release time of grain `i`: bottom `height·D` above the crests at `x`
/// (plus the paper schedule's seeded jitter, drawn from the grain's own release stream),
/// velocity `(u, w)` with `u` defaulting to the flow velocity at the centre.
pub fn release_state(scene: &Scene, i: usize) -> (f64, [f64; 4]) {
    let r = scene.release(i);
    let d = scene.grain_of(i).diameter;
    let z = scene.bed.geometry.takeoff_height(d) + r.height * d;
    let u = r.u.unwrap_or_else(|| scene.flow.velocity(z));
    let mut x = r.x;
    if scene.release_jitter > 0.0 {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(scene.seed);
        rng.set_stream(crate::sim::RELEASE_STREAM | i as u64);
        x += rng.random_range(-1.0..1.0) * scene.release_jitter * d;
    }
    (r.t, [x, z, u, r.w])
}

/// Runs every grain of the scene, each on its own (grains do not interact). For a scene with
/// a grain–grain collision model use [`crate::sim::run_world`] (or [`simulate_scene`], which
/// picks).
pub fn run_scene(scene: &Scene) -> Result<RunOutput, SimError> {
    run_scene_with_progress(scene, &Progress::new())
}

/// [`run_scene`], reporting to `progress` and stopping with [`SimError::Cancelled`] when it is
/// cancelled.
pub fn run_scene_with_progress(scene: &Scene, progress: &Progress) -> Result<RunOutput, SimError> {
    let mut sink = CollectSink::new(scene.count);
    run_scene_into(scene, progress, &mut sink)?;
    Ok(sink.into_output(CollisionStats::default()).run)
}

/// Grains run at once (in parallel) before their records go to the sink: the records held
/// in memory are those of at most this many grains.
const BATCH: usize = 1024;

/// Trajectory samples a batch may hold (about 25 MB): with trajectories, a batch has at most
/// `SAMPLE_BUDGET / samples per grain` grains (at least one). Until 17 Dec a batch was always
/// 1024 grains, whole trajectories held until the batch ended (a new user's trial: 200 grains
/// × 2 s at dt_out 1e-4 peaked at 197 MB, one C-3 grain × 100 s at 5e-5 at 103 MB).
const SAMPLE_BUDGET: usize = 1 << 19;

/// Samples handed to the sink at a time by a grain that runs alone ([`SAMPLE_BUDGET`] or more
/// samples: one grain at a time, on the calling thread, its samples streamed as they come).
const SAMPLE_CHUNK: usize = 1 << 14;

/// Simulated time (s) a batch of grains runs between two hand-overs of their completed hops
/// to the sink, so that the hops held are those of one slice, whatever the duration. Until 18
/// Dec each grain held all of its hops to its end, and a copy of them (trial 13: one C-3 grain
/// peaked at 191 MB for 690 681 hops, 270 B a hop, though the README said runs stream them).
/// At C-3's 2.3 hops/s a slice is some 20 hops a grain, 2 MB for a batch of 1 024; the grains'
/// steps do not depend on it (a grain stops after the step that crosses the slice's end and
/// takes the next one from there), so neither do the files.
const SLICE: f64 = 8.0;

/// [`run_scene_with_progress`], handing each grain's records to `sink` (grain by grain) instead
/// of keeping them: grains run in parallel batches of [`BATCH`] (fewer with trajectories:
/// [`SAMPLE_BUDGET`]), in slices of [`SLICE`] simulated seconds after each of which their
/// completed hops go to the sink, so at most one slice's hops and one batch's samples are
/// held; a grain whose trajectory alone exceeds the budget runs by itself and streams its
/// samples in chunks of [`SAMPLE_CHUNK`]. The sink's files do not depend on how the records
/// are batched or sliced (the same bytes).
pub fn run_scene_into(
    scene: &Scene,
    progress: &Progress,
    sink: &mut dyn RecordSink,
) -> Result<(), SimError> {
    progress.start(scene.count, scene.duration * scene.count as f64);
    let per_grain = scene.trajectories_dt.map_or(0, |dt| {
        // Samples t0 + k·dt ≤ t0 + duration (an upper bound: one more for roundoff).
        ((scene.duration / dt).min(1e15) as usize).saturating_add(2)
    });
    let streaming = per_grain >= SAMPLE_BUDGET;
    let batch = if streaming {
        1
    } else {
        SAMPLE_BUDGET
            .checked_div(per_grain)
            .map_or(BATCH, |b| b.clamp(1, BATCH))
    };
    // A lone grain's output is read at its events and, with trajectories, at every sample;
    // on the geometric bed also inside every step near the bed grains (the dip check,
    // `BedGeometry::hidden_dip`), which must read the same interpolant with trajectories or
    // without (trial 5: DOP853's cubic Hermite between events found other dips than its
    // order-7 output, and the hops differed).
    let reading = if scene.trajectories_dt.is_some() || scene.bed.model == BedModel::Geometric {
        Reading::EveryStep
    } else {
        Reading::AtEvents
    };
    for lo in (0..scene.count).step_by(batch) {
        let hi = (lo + batch).min(scene.count);
        scene.integrator.visit_reading(
            reading,
            Batch {
                scene,
                grains: lo..hi,
                streaming,
                progress,
                sink: &mut *sink,
            },
        )?;
    }
    Ok(())
}

/// Hands trajectory chunks of a grain to the sink while the grain runs.
type Emit<'a> = &'a mut dyn FnMut(&[TrajectorySample]);

/// Runs the grains `grains` with the scene's method, in slices of [`SLICE`]; with
/// `streaming` (one grain), its samples go to the sink in chunks as they come.
struct Batch<'a> {
    scene: &'a Scene,
    grains: std::ops::Range<usize>,
    streaming: bool,
    progress: &'a Progress,
    sink: &'a mut dyn RecordSink,
}

impl MethodVisitor<GrainSystem> for Batch<'_> {
    type Output = Result<(), SimError>;
    fn visit<I: Integrator<GrainSystem> + Clone + Send>(self, method: I) -> Self::Output {
        let Batch {
            scene,
            grains,
            streaming,
            progress,
            sink,
        } = self;
        let fail = |i: usize, e: Interrupt| match e {
            Interrupt::Cancelled => SimError::Cancelled,
            Interrupt::Failed(source) => SimError::Integration {
                particle: i,
                source,
            },
        };
        // Every grain runs to its end (or error) and the first error in grain order is
        // reported: a short-circuiting parallel collect would report whichever failing grain
        // a thread met first, and the same scene could fail differently from run to run.
        let mut runs: Vec<Result<Lone<I>, SimError>> = grains
            .clone()
            .into_par_iter()
            .map(|i| Lone::new(scene, i, method.clone()).map_err(|e| fail(i, e)))
            .collect();
        // Each slice ends `SLICE` after the earliest time a grain still running has reached,
        // so that a batch whose releases are far apart skips the time between them (trial
        // 14: 1 000 grains released 999 s apart took 3.5 s, visiting every slice of the
        // span, against 0.03 s). The slices' ends do not change a grain's steps.
        while let Some(t_min) = runs
            .iter()
            .filter_map(|r| r.as_ref().ok().filter(|g| !g.done))
            .map(|g| g.solver.t())
            .min_by(f64::total_cmp)
        {
            let until = t_min + SLICE;
            if streaming {
                let r = &mut runs[0];
                if let Ok(g) = r {
                    let i = g.i;
                    let mut emit = |chunk: &[TrajectorySample]| sink.samples(i, chunk);
                    if let Err(e) = g.advance(scene, progress, until, Some(&mut emit)) {
                        *r = Err(fail(i, e));
                    }
                }
            } else {
                runs.par_iter_mut().for_each(|r| {
                    if let Ok(g) = r {
                        if let Err(e) = g.advance(scene, progress, until, None) {
                            let i = g.i;
                            *r = Err(fail(i, e));
                        }
                    }
                });
            }
            for g in runs.iter_mut().flatten() {
                g.hand_hops(progress, &mut *sink);
            }
        }
        let mut first_error = None;
        for r in runs {
            match r {
                Ok(g) if first_error.is_none() => {
                    let i = g.i;
                    g.finish(progress).hand_to(i, &mut *sink);
                }
                Ok(_) => {}
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
        first_error.map_or(Ok(()), Err)
    }
}

/// Why a grain's loop ended early.
enum Interrupt {
    Cancelled,
    Failed(IntegrationError),
}

impl From<IntegrationError> for Interrupt {
    fn from(e: IntegrationError) -> Self {
        Interrupt::Failed(e)
    }
}

/// Steps between two progress reports of one grain (a report is two relaxed atomic adds).
const PROGRESS_EVERY: u32 = 256;

/// One grain running on its own, resumable: [`Lone::advance`] steps it to a time, its
/// completed hops are handed on between ([`Lone::hand_hops`]), and [`Lone::finish`] gives the
/// rest.
struct Lone<I: Integrator<GrainSystem>> {
    i: usize,
    t0: f64,
    solver: Solver<GrainSystem, I>,
    done: bool,
    trajectory: Vec<TrajectorySample>,
    next_sample: u64,
    t_reported: f64,
    /// Hops of `solver.system().hops` already reported to the progress.
    hops_reported: usize,
    since_report: u32,
}

impl<I: Integrator<GrainSystem>> Lone<I> {
    fn new(scene: &Scene, i: usize, method: I) -> Result<Self, Interrupt> {
        let (t0, mut y0) = release_state(scene, i);
        let mut system = GrainSystem::new(scene, i, t0, &y0);
        let rests = system.settle_release(t0, &mut y0) == Some(ResetAction::Stop);
        let solver = Solver::new(
            system,
            method,
            t0,
            &y0,
            t0 + scene.duration,
            SolverOptions::default(),
        )?;
        Ok(Self {
            i,
            t0,
            solver,
            done: rests,
            trajectory: Vec::new(),
            next_sample: 0,
            t_reported: t0,
            hops_reported: 0,
            since_report: 0,
        })
    }

    /// Steps until the grain ends or its time reaches `until` (the step that crosses it
    /// included); with `emit`, trajectory samples go to it in chunks of [`SAMPLE_CHUNK`].
    fn advance(
        &mut self,
        scene: &Scene,
        progress: &Progress,
        until: f64,
        mut emit: Option<Emit<'_>>,
    ) -> Result<(), Interrupt> {
        let mut buf = [0.0; 4];
        while !self.done && self.solver.t() < until {
            let outcome = self.solver.step()?;
            self.since_report += 1;
            if self.since_report >= PROGRESS_EVERY {
                self.since_report = 0;
                if progress.is_cancelled() {
                    return Err(Interrupt::Cancelled);
                }
                let (t, n) = (self.solver.t(), self.solver.system().hops.len());
                progress.add(t - self.t_reported, (n - self.hops_reported) as u64);
                (self.t_reported, self.hops_reported) = (t, n);
            }
            if let Some(dt_out) = scene.trajectories_dt {
                // Samples t0 + k·dt_out that the last step (or its part up to an event) covers.
                loop {
                    let ts = self.t0 + self.next_sample as f64 * dt_out;
                    if ts > self.solver.t_final() {
                        break;
                    }
                    self.solver
                        .interpolate(ts.max(self.solver.t_prev()), &mut buf);
                    self.trajectory.push(TrajectorySample {
                        particle: self.i,
                        t: ts,
                        x: buf[0],
                        z: buf[1],
                        u: buf[2],
                        w: buf[3],
                    });
                    self.next_sample += 1;
                }
                if let Some(emit) = emit.as_mut() {
                    if self.trajectory.len() >= SAMPLE_CHUNK {
                        emit(&self.trajectory);
                        self.trajectory.clear();
                    }
                }
            }
            match outcome {
                StepOutcome::Advanced | StepOutcome::Event => {}
                StepOutcome::Stopped | StepOutcome::ReachedEnd => self.done = true,
            }
        }
        Ok(())
    }

    /// Hands the grain's completed hops to `sink` and forgets them (the hop index is kept by
    /// the grain's system, not by the list).
    fn hand_hops(&mut self, progress: &Progress, sink: &mut dyn RecordSink) {
        let sys = self.solver.system_mut();
        if sys.hops.is_empty() {
            return;
        }
        progress.add(0.0, (sys.hops.len() - self.hops_reported) as u64);
        self.hops_reported = 0;
        sink.hops(self.i, sys.flight.grain.diameter, &sys.hops);
        sys.hops.clear();
    }

    /// The grain's records not yet handed on, its counters and its end.
    fn finish(mut self, progress: &Progress) -> GrainRun {
        let integrator = self.solver.counters();
        let end = self.solver.t_end();
        let sys = self.solver.system_mut();
        progress.add(
            end - self.t_reported,
            (sys.hops.len() - self.hops_reported) as u64,
        );
        GrainRun {
            diameter: sys.flight.grain.diameter,
            hops: std::mem::take(&mut sys.hops),
            trajectory: self.trajectory,
            grain: sys.counters,
            integrator,
            resting: sys.resting,
        }
    }
}

/// Runs a scene with or without grain–grain collisions, as the scene says. Without a collision
/// model, or with a single grain (nobody to collide with), the grains run on their own and
/// the collision list is empty.
pub fn simulate_scene(scene: &Scene) -> Result<super::WorldOutput, SimError> {
    simulate_scene_with_progress(scene, &Progress::new())
}

/// [`simulate_scene`], reporting to `progress` (simulated time, hops) and stopping with
/// [`SimError::Cancelled`] soon after `progress` is cancelled.
pub fn simulate_scene_with_progress(
    scene: &Scene,
    progress: &Progress,
) -> Result<super::WorldOutput, SimError> {
    let mut sink = CollectSink::new(scene.count);
    let stats = simulate_scene_into(scene, progress, &mut sink)?;
    Ok(sink.into_output(stats))
}

/// [`simulate_scene_with_progress`], handing the records to `sink` as they become final
/// instead of keeping them (see [`RecordSink`] for the order); returns the collision summary
/// (the default without a collision model).
pub fn simulate_scene_into(
    scene: &Scene,
    progress: &Progress,
    sink: &mut dyn RecordSink,
) -> Result<CollisionStats, SimError> {
    match &scene.collision {
        Some(cfg) if scene.count > 1 => super::world::run_world_into(scene, cfg, progress, sink),
        _ => {
            run_scene_into(scene, progress, sink)?;
            Ok(CollisionStats::default())
        }
    }
}
