//! One grain of the many-grain world: its live solver, the checkpoints a collision rolls back
//! to, the record of its path that its contacts are searched on (the method's own continuous
//! output, step by step) and its pending output.
//!
//! # Memory (issue 12)
//!
//! Every grain holds two solvers at all times (`live`, `cp_now`) and a third (`cp_next`, a box
//! from the world's [`Spares`]) only while it steps across window ends, so what a solver
//! holds is paid two to three times per grain: 30 000 grains in 100 MB leave about 3 kB a
//! grain. The checkpoints are clones of the live solver, and a clone holds only what
//! continuing needs ([`Solver`]'s docs): no driver scratch (borrowed from a per-thread pool for
//! the duration of a step), and, taken between steps as [`Slot::advance`] and the world take
//! them, no continuous output of the last step (Dopri5 copies 1 of its 10 work rows, the
//! state) and no event record; restoring one (`live.rewind_to(&cp_now)`, a `clone_from` that keeps the work counters) reuses the live
//! solver's buffers and continues bit for bit as the original did. The live solver itself
//! holds its event record and its Zeno guard's event times only around an event. What does not
//! change is shared by a grain's three systems and by the grains of one size (`Arc`: the
//! flight, the bed constants, the solver's and the method's options, the tolerances), and a
//! grain's random stream is kept as its position ([`GrainSystem`]). The record's pieces keep 5
//! coefficients inline ([`Path`]); the record holds up to [`RECORD_INLINE`] pieces inline in
//! the slot (a longer one moves to the heap until the commit shrinks it back: until 18 Dec it
//! was a `Vec` grown by one piece and shrunk back at nearly every window crossing), the hop
//! buffers are sized to what they hold (`grain::clone_hops`), not to `Vec`'s minimum of 4, and
//! the record starts at the checkpoint (the piece that ends there is dropped). Trajectory fields are boxed
//! ([`Samples`]), for the scenes that ask for them.
//! Measured on the 3 000-grain strip (`tests/memory.rs`, heap per grain at the peak): 9.3 kB
//! at d7d4133, 3.46 kB at 80cf5c3, 2.71 kB at 4b78726, 2.47 kB at 6e0645a, 2.52 kB now over the set-up (0.001 s;
//! the record inline, three pieces in every slot);
//! 3.85 kB at 80cf5c3, 3.03 kB at 4b78726, 2.59 kB at 6e0645a, 2.53 kB now over 0.2 s (hops and collisions). A
//! solver is 464 B inline (552 B at 80cf5c3).

use super::grain::{GrainSystem, HopRecord};
use super::records::TrajectorySample;
use crate::collision::broad::SweptBox;
use crate::collision::narrow::Track;
use crate::integrators::{
    IntegrationError, Integrator, ResetAction, Solver, StepOutcome, DENSE_TERMS,
};

/// One piece of a grain's recorded path: the method's own continuous output of one step
/// (positions only), valid on `[t_a, t_b]` (a step cut back by a reset ends at the reset; a
/// step scanned in parts is one piece). A point piece (`h = 0`) holds a state set from outside
/// the step: the release, the state after a grain–grain collision, the rest position.
#[derive(Debug, Clone)]
pub(super) struct Piece {
    pub(super) t_a: f64,
    pub(super) t_b: f64,
    pub(super) path: Path,
}

impl Piece {
    pub(super) fn point(t: f64, y: [f64; 4]) -> Self {
        Self {
            t_a: t,
            t_b: t,
            path: Path::point(t, [y[0], y[1]]),
        }
    }
}

/// Coefficients of a [`Path`] kept inline: Dopri5's 5, the cubic Hermite's 4.
const INLINE_TERMS: usize = 5;

/// The time basis of a [`Path`]: start and length of the step (`h = 0`: a point).
#[derive(Debug, Clone, Copy)]
pub(super) struct Basis {
    pub(super) t0: f64,
    pub(super) h: f64,
}

/// The positions' continuous output of one step, as [`crate::integrators::DenseStep`] holds
/// it and evaluated by the same arithmetic, in less room (issue 12: a grain's record holds a
/// few pieces at all times): the first [`INLINE_TERMS`] coefficients inline, the rest of a
/// longer output (DOP853's 8) boxed. 112 B instead of 152.
#[derive(Debug, Clone)]
pub(super) struct Path {
    pub(super) basis: Basis,
    terms: u8,
    c: [[f64; INLINE_TERMS]; 2],
    more: Option<Box<[[f64; DENSE_TERMS - INLINE_TERMS]; 2]>>,
}

impl Path {
    /// The constant `y` at `t`.
    fn point(t: f64, y: [f64; 2]) -> Self {
        let mut c = [[0.0; INLINE_TERMS]; 2];
        c[0][0] = y[0];
        c[1][0] = y[1];
        Self {
            basis: Basis { t0: t, h: 0.0 },
            terms: 1,
            c,
            more: None,
        }
    }

    /// `method`'s last step ([`Integrator::export_dense`]).
    fn of<S: crate::integrators::System + ?Sized>(method: &impl Integrator<S>) -> Self {
        let mut full = [[0.0; DENSE_TERMS]; 2];
        let b = method.export_dense(&mut full);
        let mut c = [[0.0; INLINE_TERMS]; 2];
        for i in 0..2 {
            c[i].copy_from_slice(&full[i][..INLINE_TERMS]);
        }
        let more = (b.terms > INLINE_TERMS).then(|| {
            let mut m = [[0.0; DENSE_TERMS - INLINE_TERMS]; 2];
            for i in 0..2 {
                m[i].copy_from_slice(&full[i][INLINE_TERMS..]);
            }
            Box::new(m)
        });
        Self {
            basis: Basis { t0: b.t0, h: b.h },
            terms: b.terms as u8,
            c,
            more,
        }
    }

    /// Coefficient `k` of component `i`.
    #[inline(always)]
    fn coef(&self, i: usize, k: usize) -> f64 {
        if k < INLINE_TERMS {
            self.c[i][k]
        } else {
            self.more.as_ref().expect("a long output keeps its tail")[i][k - INLINE_TERMS]
        }
    }

    /// The value at `t` ([`crate::integrators::DenseStep::eval`]'s arithmetic).
    #[inline]
    pub(super) fn eval(&self, t: f64) -> [f64; 2] {
        let b = self.basis;
        let mut out = [0.0; 2];
        if b.h == 0.0 {
            for i in 0..2 {
                out[i] = self.c[i][0];
            }
            return out;
        }
        let terms = self.terms as usize;
        let th = (t - b.t0) / b.h;
        let th1 = 1.0 - th;
        if terms == INLINE_TERMS {
            // Dopri5's output, unrolled: the same operations in the same order as the loop.
            for i in 0..2 {
                let c = &self.c[i];
                let v = c[3] + th1 * c[4];
                let v = c[2] + th * v;
                let v = c[1] + th1 * v;
                out[i] = c[0] + th * v;
            }
            return out;
        }
        for i in 0..2 {
            let mut v = self.coef(i, terms - 1);
            for k in (0..terms - 1).rev() {
                let m = if k % 2 == 0 { th } else { th1 };
                v = self.coef(i, k) + m * v;
            }
            out[i] = v;
        }
        out
    }

    /// The value and its time derivative at `t` (a point: derivative 0), as
    /// [`crate::integrators::DenseStep::eval_with_derivative`].
    #[inline]
    pub(super) fn eval_with_derivative(&self, t: f64) -> ([f64; 2], [f64; 2]) {
        let b = self.basis;
        let mut val = [0.0; 2];
        let mut der = [0.0; 2];
        if b.h == 0.0 {
            for i in 0..2 {
                val[i] = self.c[i][0];
            }
            return (val, der);
        }
        let terms = self.terms as usize;
        let th = (t - b.t0) / b.h;
        let th1 = 1.0 - th;
        if terms == INLINE_TERMS {
            // Dopri5's output, unrolled: the same operations in the same order as the loop
            // (k = 3, 2, 1, 0: m = th1, th, th1, th; dm = -1, 1, -1, 1, and `x + dm * v` is
            // `x - v` or `x + v` exactly).
            for i in 0..2 {
                let c = &self.c[i];
                let (v, dv) = (c[4], 0.0);
                let (dv, v) = (th1 * dv - v, c[3] + th1 * v);
                let (dv, v) = (th * dv + v, c[2] + th * v);
                let (dv, v) = (th1 * dv - v, c[1] + th1 * v);
                let (dv, v) = (th * dv + v, c[0] + th * v);
                val[i] = v;
                der[i] = dv / b.h;
            }
            return (val, der);
        }
        for i in 0..2 {
            let mut v = self.coef(i, terms - 1);
            let mut dv = 0.0;
            for k in (0..terms - 1).rev() {
                let (m, dm) = if k % 2 == 0 { (th, 1.0) } else { (th1, -1.0) };
                dv = m * dv + dm * v;
                v = self.coef(i, k) + m * v;
            }
            val[i] = v;
            der[i] = dv / b.h;
        }
        (val, der)
    }
}

/// Boxed solvers not in use, for the next checkpoints (`Slot::cp_next`): one is borrowed at a
/// window crossing and given back at a commit after which its grain will not step in the next
/// window, so the world holds about as many as its stepping grains use, not one a grain. Memory (issue 12): a third solver inline in every slot
/// was 14 MB of the 30 000-grain strip, of which about half is held at the peak. Borrowed boxes
/// are overwritten with `clone_from` (no allocation once sized); a box and a fresh clone at each
/// crossing instead cost 18–34 % of the wall time (docs/model.md §5.2). Which box a grain gets
/// does not matter: `clone_from` overwrites every field, so the output does not depend on the
/// order in which threads take and give them back.
pub(super) type Spares<I> = std::sync::Mutex<Vec<Box<Solver<GrainSystem, I>>>>;

/// Spares a thread's share of a parallel pass takes from and gives back to, in batches: the
/// shared pool's lock is taken once per [`SPARE_BATCH`] boxes and when the share ends (its
/// boxes go back then), not at every crossing. (Measured: no gain beyond this machine's
/// noise over a lock per box, 30 000 grains × 0.2 s on two threads, 1.42–1.56 s against
/// 1.45–1.53 s; kept because it takes the lock far less often.)
pub(super) struct LocalSpares<'a, I: Integrator<GrainSystem>> {
    pool: &'a Spares<I>,
    boxes: Vec<Box<Solver<GrainSystem, I>>>,
}

/// Boxes a [`LocalSpares`] takes from the shared pool at once.
const SPARE_BATCH: usize = 32;

impl<'a, I: Integrator<GrainSystem>> LocalSpares<'a, I> {
    pub(super) fn new(pool: &'a Spares<I>) -> Self {
        Self {
            pool,
            boxes: Vec::new(),
        }
    }

    fn take(&mut self) -> Option<Box<Solver<GrainSystem, I>>> {
        if self.boxes.is_empty() {
            let mut pool = self.pool.lock().unwrap_or_else(|e| e.into_inner());
            let at = pool.len().saturating_sub(SPARE_BATCH);
            self.boxes.extend(pool.drain(at..));
        }
        self.boxes.pop()
    }

    fn give(&mut self, b: Box<Solver<GrainSystem, I>>) {
        self.boxes.push(b);
    }
}

impl<I: Integrator<GrainSystem>> Drop for LocalSpares<'_, I> {
    fn drop(&mut self) {
        if !self.boxes.is_empty() {
            let mut pool = self.pool.lock().unwrap_or_else(|e| e.into_inner());
            pool.append(&mut self.boxes);
        }
    }
}

/// A grain's trajectory samples in the many-grain world.
#[derive(Debug, Clone)]
pub(super) struct Samples {
    /// Grain index.
    pub(super) id: usize,
    /// Sampling interval (s).
    pub(super) dt: f64,
    /// Committed trajectory samples (final).
    pub(super) trajectory: Vec<TrajectorySample>,
    /// Samples taken since the last commit, from the integrator's dense output as the grain
    /// steps; a rollback drops those after the checkpoint. Sample indices
    /// `committed .. committed + pending.len()`.
    pub(super) pending: Vec<TrajectorySample>,
    pub(super) committed: u64,
}

impl Samples {
    pub(super) fn new(id: usize, dt: Option<f64>) -> Option<Box<Self>> {
        dt.map(|dt| {
            Box::new(Self {
                id,
                dt,
                trajectory: Vec::new(),
                pending: Vec::new(),
                committed: 0,
            })
        })
    }
}

/// Pieces a grain's record holds inline, in its slot: after a commit a record holds the
/// piece from the checkpoint on and the step across the window's end, and a window's next step
/// makes three; a longer record (an impact or a collision in the window) moves to the heap
/// until the commit shrinks it back.
pub(super) const RECORD_INLINE: usize = 3;

/// A grain's record of its path ([`Slot::record`]).
pub(super) type Record = smallvec::SmallVec<[Piece; RECORD_INLINE]>;

/// One grain. `repr(C)`, so that what the contact search reads (the record and the times beside
/// it) comes first, in the slot's first few cache lines ([`Slot::prefetch_track`]), before the
/// solvers.
#[derive(Clone)]
#[repr(C)]
pub(super) struct Slot<I: Integrator<GrainSystem>> {
    /// The path from `cp_now`'s time on, piece by piece, in time order and contiguous.
    pub(super) record: Record,
    pub(super) finished_at: Option<f64>,
    pub(super) t_release: f64,
    pub(super) t_end: f64,
    pub(super) diameter: f64,
    pub(super) mass: f64,
    /// Taken before the step that crosses the current window's end: the next `cp_now`. Held
    /// only from that step to the window's commit (`None` between, as in most windows of a
    /// grain in the middle of a long step), in a box borrowed from the world's [`Spares`] and
    /// given back at a commit after which the grain will not step in the next window
    /// ([`Slot::commit`]).
    pub(super) cp_next: Option<Box<Solver<GrainSystem, I>>>,
    pub(super) hops: Vec<HopRecord>,
    /// The trajectory samples, when the scene asks for them (boxed: 72 B a grain that most
    /// scenes of many grains do not use).
    pub(super) samples: Option<Box<Samples>>,
    pub(super) live: Solver<GrainSystem, I>,
    /// State at or before the current window's start: where a collision rolls back to.
    pub(super) cp_now: Solver<GrainSystem, I>,
}

impl<I: Integrator<GrainSystem> + Clone> Slot<I> {
    pub(super) fn y(&self) -> [f64; 4] {
        let y = self.live.y();
        [y[0], y[1], y[2], y[3]]
    }

    /// Records the live solver's last step as a piece up to its current time: a new piece, or
    /// the same step's piece (scanned in parts after an observed event) extended.
    pub(super) fn push_step(&mut self) {
        let m = self.live.method();
        let t = m.t();
        let t0 = m.t_prev();
        if let Some(last) = self.record.last_mut() {
            if last.path.basis.h != 0.0 && last.path.basis.t0 == t0 && last.t_a == t0 {
                last.t_b = last.t_b.max(t);
                return;
            }
            if last.t_b >= t {
                return;
            }
        }
        let path = Path::of(m);
        if path.basis.h == 0.0 {
            return;
        }
        self.push_piece(Piece {
            t_a: t0,
            t_b: t,
            path,
        });
    }

    /// Appends `p` to the record. Past [`RECORD_INLINE`] pieces (a window with an impact or a
    /// collision) it moves to the heap, growing as `SmallVec` does, and the commit shrinks it
    /// back ([`Slot::commit`]). (While the record was a `Vec`, it grew by exactly one piece at a
    /// time to save memory, a realloc per piece past its room.)
    fn push_piece(&mut self, p: Piece) {
        self.record.push(p);
    }

    /// Records an event at `t` that reset the state: the step's piece ends at `t` (the step was
    /// cut back there), and with `after` (a stop) a point piece holds the state after it.
    pub(super) fn push_event(&mut self, t: f64, after: Option<[f64; 4]>) {
        // The step the event cut back is the method's last (its interpolant stays valid on
        // [t_prev, t]).
        let m = self.live.method();
        let t0 = m.t_prev();
        match self.record.last_mut() {
            Some(last)
                if last.path.basis.h != 0.0 && last.path.basis.t0 == t0 && last.t_a == t0 =>
            {
                last.t_b = t;
            }
            _ => {
                let path = Path::of(m);
                if path.basis.h != 0.0 && t0 < t {
                    self.push_piece(Piece {
                        t_a: t0,
                        t_b: t,
                        path,
                    });
                }
            }
        }
        if let Some(a) = after {
            self.push_piece(Piece::point(t, a));
        }
    }

    /// Trajectory samples `t_release + k·dt_out` that the last step (or its part up to an
    /// event) covers, from the integrator's continuous output, as a lone grain's run takes
    /// them.
    /// Only samples at or before `limit` are taken (a replay stops at the contact time).
    pub(super) fn sample_step(&mut self, limit: f64) {
        let Some(smp) = self.samples.as_deref_mut() else {
            return;
        };
        let mut buf = [0.0; 4];
        let last = self.live.t_final().min(limit);
        loop {
            let k = smp.committed + smp.pending.len() as u64;
            let ts = self.t_release + k as f64 * smp.dt;
            if ts > last {
                break;
            }
            self.live.interpolate(ts.max(self.live.t_prev()), &mut buf);
            smp.pending.push(TrajectorySample {
                particle: smp.id,
                t: ts,
                x: buf[0],
                z: buf[1],
                u: buf[2],
                w: buf[3],
            });
        }
    }

    /// Steps until the grain's trajectory is final past `target` (or it ended), recording as
    /// it goes; saves `cp_next` before the step that crosses `target`.
    ///
    /// "Final" is [`Solver::t_final`], not the step end: after an observed event (the apex)
    /// the rest of its step is still to be scanned, and a bed impact found there cuts the
    /// step back. Stopping at the step end once dropped that rest when a collision restarted
    /// the grain at `target`: events in it were lost, and so were its trajectory samples.
    pub(super) fn advance(
        &mut self,
        target: f64,
        spares: &mut LocalSpares<'_, I>,
    ) -> Result<(), IntegrationError> {
        while self.finished_at.is_none() && self.live.t_final() < target {
            let scanned = self.live.t_final() == self.live.t();
            if scanned && self.live.t() + self.live.method().next_step_size() >= target {
                match &mut self.cp_next {
                    Some(next) => (**next).clone_from(&self.live),
                    None => {
                        let spare = spares.take();
                        self.cp_next = Some(match spare {
                            Some(mut b) => {
                                (*b).clone_from(&self.live);
                                b
                            }
                            None => Box::new(self.live.clone()),
                        });
                    }
                }
            }
            let outcome = self.live.step()?;
            self.sample_step(f64::INFINITY);
            if !self.record_outcome(outcome) {
                break;
            }
        }
        Ok(())
    }

    /// Records a step's outcome (its piece, an event's, the end); `false` when the solver
    /// reached an end before the grain's own (it does not step further).
    fn record_outcome(&mut self, outcome: StepOutcome) -> bool {
        match outcome {
            StepOutcome::Advanced => self.push_step(),
            StepOutcome::Event => {
                let ev = self.live.last_event();
                if ev.action == Some(ResetAction::Restart) {
                    let t = ev.t;
                    self.push_event(t, None);
                } else {
                    self.push_step();
                }
            }
            StepOutcome::Stopped => {
                let ev = self.live.last_event();
                let (t, a) = (ev.t, four(&ev.y_after));
                self.push_event(t, Some(a));
                self.finished_at = Some(self.live.t());
            }
            StepOutcome::ReachedEnd => {
                self.push_step();
                if self.live.t() >= self.t_end {
                    self.finished_at = Some(self.t_end);
                } else {
                    return false;
                }
            }
        }
        true
    }

    /// Brings a grain just rolled back to its checkpoint to the contact time `tc` along the
    /// path of its first pass, and returns its state there: the same steps, the same events up
    /// to `tc` ([`Solver::step_holding_after`]; the first pass took these steps from the same
    /// checkpoint, and a solver's steps do not depend on the windows), and the state at `tc`
    /// read from the continuous output of the step that covers it, as the contact was located
    /// on. The caller must restart the solver at `tc` ([`Solver::restart_at`]).
    ///
    /// Until 17 Dec the re-run was cut to land on `tc`: its last step was then shorter than
    /// the first pass's, and could find a grazing bed impact that the longer step had stepped
    /// over, so that the grain's hops came from another path than its committed samples and
    /// the contact's position (trial 3, `tests/trial3.rs`).
    pub(super) fn replay_to(&mut self, tc: f64) -> Result<[f64; 4], IntegrationError> {
        while self.finished_at.is_none() && self.live.t_final() < tc {
            let outcome = self.live.step_holding_after(tc)?;
            self.sample_step(tc);
            if !self.record_outcome(outcome) {
                break;
            }
        }
        // (A grain that ended before `tc`, which a contact search does not let meet another,
        // is read at its end.)
        let t = tc.clamp(self.live.t_prev(), self.live.t_final());
        let mut y = [0.0; 4];
        self.live.interpolate(t, &mut y);
        Ok(y)
    }

    /// The window ending at `hi` is final: commit the trajectory samples before `hi`, move the
    /// checkpoints on, keep only the record the next window needs, and take the committed
    /// hops out (into `hops`, for the sink).
    ///
    /// Buffers left empty are freed rather than kept (a grain completes a hop every few
    /// hundred windows, and three solvers each kept a hop buffer: about 2 kB a grain).
    ///
    /// The box of the next checkpoint stays for the next window's crossing if `steps_next` (the
    /// grain will step before the next window's end: the world reads it from its dense
    /// `reach`, not from the live solver), and goes back to `spares` otherwise: a grain in the middle of a long step holds none, and one that steps
    /// in every window (near the bed, colliding) keeps its own instead of taking and giving
    /// back one a window.
    pub(super) fn commit(&mut self, hi: f64, steps_next: bool, spares: &mut LocalSpares<'_, I>) {
        if let Some(smp) = self.samples.as_deref_mut() {
            let n = smp.pending.partition_point(|p| p.t < hi);
            if n > 0 {
                smp.trajectory.extend(smp.pending.drain(..n));
                smp.committed += n as u64;
            }
        }
        // The next checkpoint, if this window took one, becomes the current one; the old one
        // is overwritten before it is used again.
        if let Some(mut next) = self.cp_next.take() {
            if next.t() > self.cp_now.t() {
                std::mem::swap(&mut self.cp_now, &mut *next);
                let t_cp = self.cp_now.t();
                // Keep the record from the new checkpoint on: pieces that end at it are never
                // read again (every later read is at `t_cp` or after, where the piece that
                // starts at `t_cp` is the one read: the record is right-continuous), and a
                // rollback to it starts the record afresh there (`World::resolve`). Memory
                // (issue 12): the piece that ended at the checkpoint was kept until 17 Dec,
                // one piece (128 B) a grain at all times, 3.8 MB of the 30 000-grain strip.
                let first = self.record.partition_point(|p| p.t_b <= t_cp);
                let first = first.min(self.record.len().saturating_sub(1));
                self.record.drain(..first);
            }
            next.system_mut().hops = Vec::new();
            if steps_next {
                self.cp_next = Some(next);
            } else {
                spares.give(next);
            }
        }
        // Hops completed before the checkpoint can no longer be rolled back.
        let n = self.cp_now.system().hops.len();
        if n > 0 {
            let live = &mut self.live.system_mut().hops;
            self.hops.reserve_exact(n);
            self.hops.extend(live.drain(..n));
            if live.is_empty() {
                *live = Vec::new();
            }
            self.cp_now.system_mut().hops = Vec::new();
        }
        // A record that grew in a window with an impact or a collision gives its room back:
        // after a commit it holds two pieces (the one that ends at the checkpoint and the step
        // across the window's end), and one more is room for the next window's step. (It was
        // shrunk only past 16 pieces: the record's capacity was 4.25 pieces on average at the
        // commits of the 30 000-grain strip, 1 s, 17 MB; the length at a commit was 2 in all of
        // 598 sampled. The shrink is a realloc in place, once per impact or collision.)
        if self.record.spilled() {
            let len = self.record.len();
            if len <= RECORD_INLINE {
                self.record.shrink_to_fit();
            } else if self.record.capacity() > len + 1 {
                self.record.grow(len + 1);
            }
        }
    }

    /// Asks the cache for this slot's memory (a hint, [`prefetch_memory`]).
    #[inline]
    pub(super) fn prefetch(&self) {
        prefetch_memory((self as *const Self).cast(), std::mem::size_of::<Self>());
    }

    /// Asks the cache for what the contact search reads of this slot: the record and the
    /// fields before the solvers (a hint, [`prefetch_memory`]).
    #[inline]
    pub(super) fn prefetch_track(&self) {
        prefetch_memory(
            (self as *const Self).cast(),
            std::mem::offset_of!(Self, hops),
        );
    }

    /// Asks the cache for the next checkpoint's box, if the slot holds one (read from the
    /// slot: call [`Slot::prefetch`] some time before). (The live method's work array, on the
    /// heap too, was asked for the same way and measured no faster.)
    #[inline]
    pub(super) fn prefetch_next(&self) {
        if let Some(b) = &self.cp_next {
            prefetch_memory(
                (&**b as *const Solver<GrainSystem, I>).cast(),
                std::mem::size_of::<Solver<GrainSystem, I>>(),
            );
        }
    }

    /// Position and velocity at `t` from the record: the method's continuous output of the
    /// step that covers `t` (the later piece at a join: right-continuous, so at a reset the
    /// state after it), velocity its time derivative. Before the record: its first point;
    /// after it: its last.
    pub(super) fn state_at(&self, t: f64) -> ([f64; 2], [f64; 2]) {
        let r = &self.record;
        let i = r.partition_point(|p| p.t_a <= t).saturating_sub(1);
        let p = &r[i];
        p.path.eval_with_derivative(t.clamp(p.t_a, p.t_b))
    }

    /// Position at `t` (as [`Slot::state_at`]).
    pub(super) fn position_at(&self, t: f64) -> [f64; 2] {
        let r = &self.record;
        let i = r.partition_point(|p| p.t_a <= t).saturating_sub(1);
        let p = &r[i];
        p.path.eval(t.clamp(p.t_a, p.t_b))
    }

    /// The part of `[lo, hi]` the grain is alive in.
    pub(super) fn alive(&self, lo: f64, hi: f64) -> Option<(f64, f64)> {
        let start = self.record.first()?.t_a.max(self.t_release).max(lo);
        let end = self
            .finished_at
            .unwrap_or(f64::INFINITY)
            .min(self.t_end)
            .min(hi);
        let end = end.min(self.record.last()?.t_b);
        (start < end).then_some((start, end))
    }

    pub(super) fn swept_box(&self, id: usize, lo: f64, hi: f64, margin: f64) -> Option<SweptBox> {
        let (a, b) = self.alive(lo, hi)?;
        let mut bx = SweptBox::empty(id);
        let mut add = |p: [f64; 2]| bx.add(p);
        add(self.position_at(a));
        add(self.position_at(b));
        // Each piece's joins and the middle of its part in [a, b]: between samples a path of
        // acceleration g bulges at most g τ²/32 off the chords for a piece part of length τ
        // (2e-5 m, 0.3 % of D, for τ = 5 ms at 25 m/s²; the margin covers it).
        for p in self.record.iter().filter(|p| p.t_b > a && p.t_a < b) {
            if p.t_a > a {
                add(p.path.eval(p.t_a));
            }
            add(p.path.eval(0.5 * (p.t_a.max(a) + p.t_b.min(b))));
        }
        Some(bx.widened(0.5 * self.diameter + margin))
    }
}

/// Asks the cache for the `bytes` bytes from `p`, one line (64 B) at a time, into every level
/// (`_MM_HINT_T0`; into the second level only, `_MM_HINT_T1`, measured no faster on the
/// many-grain strip): a hint that reads nothing the program sees, so no result depends on it
/// (a no-op off x86_64).
#[inline(always)]
fn prefetch_memory(p: *const u8, bytes: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        let mut off = 0;
        while off < bytes {
            // SAFETY: a prefetch hint has no effect on memory and does not fault, whatever the
            // address (`wrapping_add` computes it without dereferencing); SSE, which provides
            // it, is part of every x86_64 target.
            unsafe {
                core::arch::x86_64::_mm_prefetch::<{ core::arch::x86_64::_MM_HINT_T0 }>(
                    p.wrapping_add(off).cast(),
                )
            };
            off += 64;
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (p, bytes);
}

pub(super) fn four(y: &[f64]) -> [f64; 4] {
    [y[0], y[1], y[2], y[3]]
}

impl<I: Integrator<GrainSystem> + Clone> Track for Slot<I> {
    fn state_at(&self, t: f64) -> ([f64; 2], [f64; 2]) {
        Slot::state_at(self, t)
    }
    fn breakpoints(&self, t0: f64, t1: f64, out: &mut Vec<f64>) {
        out.extend(
            self.record
                .iter()
                .map(|p| p.t_a)
                .filter(|&t| t > t0 && t < t1),
        );
    }
}
