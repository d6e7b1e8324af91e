//! The caller-owned stepping loop: one [`Solver`] drives one [`Integrator`] on one [`System`],
//! detects and locates events on the continuous output, applies resets, guards against Zeno
//! behaviour and counts the work.

use std::sync::Arc;

use super::error::check_finite;
use super::{
    Counters, Direction, FiredEvent, IntegrationError, Integrator, ResetAction, System, ZenoAction,
};

/// How events are detected and located.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventOptions {
    /// Extra sign checks at this many evenly spaced interior points of each step's continuous
    /// output (default 0: only the step ends). Catches a guard that crosses twice in one step.
    pub samples: usize,
    /// Events are located to `time_rtol · (|t| + |h|)` in time (default `1e-14`). Guards whose
    /// roots lie within that tolerance of each other fire together as one event.
    pub time_rtol: f64,
    /// Iteration cap of the root finder (default 100; it bisects after 20 slow iterations). At
    /// least [`EventOptions::iterations_needed`] for `time_rtol` (68 for the default).
    pub max_iterations: u32,
}

impl EventOptions {
    /// The root finder's iterations that always close a bracket to `time_rtol` (the
    /// smallest `max_iterations` [`Solver::new`] accepts): at most 20 regula-falsi steps
    /// that fail to halve the bracket ([`super::roots::anderson_bjorck`] then bisects), and
    /// as many halvings as take a bracket of at most `|t| + |h|` to `time_rtol · (|t| + |h|)`,
    /// no finer than a double resolves: `21 + ⌈log2(1/max(time_rtol, ε))⌉` (68 for the default
    /// 1e-14).
    pub fn iterations_needed(time_rtol: f64) -> u32 {
        let halvings = (1.0 / time_rtol.max(f64::EPSILON)).log2().ceil();
        21 + halvings as u32
    }
}

impl Default for EventOptions {
    fn default() -> Self {
        Self {
            samples: 0,
            time_rtol: 1e-14,
            max_iterations: 100,
        }
    }
}

/// The Zeno guard: at most `max_events` state-changing events within any window of `window`
/// seconds. When it trips, the system's [`System::on_zeno`] chooses what happens.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZenoGuard {
    /// Events allowed in the window before the guard trips (≥ 2).
    pub max_events: usize,
    /// The window (s).
    pub window: f64,
}

impl Default for ZenoGuard {
    /// 10 events within 1 µs (a saltating grain's bed events are milliseconds apart).
    fn default() -> Self {
        Self {
            max_events: 10,
            window: 1e-6,
        }
    }
}

/// Settings of a [`Solver`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverOptions {
    /// Event detection and location.
    pub events: EventOptions,
    /// The Zeno guard (default on, [`ZenoGuard::default`]).
    pub zeno: Option<ZenoGuard>,
    /// Budget of step attempts (accepted + rejected) over the solver's life (default 10⁸:
    /// sized for long single-grain runs, 10⁶ hops of Dopri5 take some 10⁷ steps). A fixed-step
    /// method is refused up front ([`IntegrationError::StepBudgetInsufficient`]) when reaching
    /// `t_end` needs more steps than are left; an adaptive one stops when the budget is spent.
    pub max_steps: u64,
}

impl Default for SolverOptions {
    fn default() -> Self {
        Self {
            events: EventOptions::default(),
            zeno: Some(ZenoGuard::default()),
            max_steps: 100_000_000,
        }
    }
}

/// Why [`Solver::step`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StepOutcome {
    /// One step was taken (or the rest of one scanned) with no event.
    Advanced,
    /// An event was handled; see [`Solver::last_event`]. The solver may be mid-step (after an
    /// observed event) or restarted at the event time (after a reset).
    Event,
    /// Integration stopped at an event, by the system's choice or the Zeno guard's; see
    /// [`Solver::last_event`]. Further calls return `Stopped` again.
    Stopped,
    /// `t_end` was reached. Further calls return `ReachedEnd` again until
    /// [`Solver::set_t_end`] moves it.
    ReachedEnd,
}

/// One handled event, `(t, index, direction, state before, state after)`, with every guard
/// that fired within the time tolerance.
#[derive(Debug, Default, PartialEq, serde::Serialize)]
pub struct EventRecord {
    /// Event time (s): the right end of the located bracket, so every fired guard has crossed.
    pub t: f64,
    /// The guards that fired, sorted by index (the order the reset map applies them in).
    pub fired: Vec<FiredEvent>,
    /// State at the event, from the continuous output.
    pub y_before: Vec<f64>,
    /// State after the reset map (equal to `y_before` for an observed event).
    pub y_after: Vec<f64>,
    /// What the reset map decided.
    pub action: Option<ResetAction>,
    /// Whether the Zeno guard tripped at this event.
    pub zeno: bool,
}

crate::clone_reusing!(impl for EventRecord {
    t,
    fired,
    y_before,
    y_after,
    action,
    zeno,
});

/// What [`Solver::last_event`] shows when the last [`Solver::step`] handled no event (and in a
/// checkpoint taken between steps).
static NO_EVENT: EventRecord = EventRecord {
    t: f64::NAN,
    fired: Vec::new(),
    y_before: Vec::new(),
    y_after: Vec::new(),
    action: None,
    zeno: false,
};

thread_local! {
    /// Event records of the solvers this thread stepped, free for the next event. A solver
    /// holds a record only from an event until its next step (memory, issue 12: 30 000 grains'
    /// live solvers each held one, about 260 B with its buffers, 7.9 MB of the 30 000-grain
    /// strip's heap, where a few percent of them hold one between windows).
    #[allow(clippy::vec_box)]
    static RECORD_POOL: std::cell::RefCell<Vec<Box<EventRecord>>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

/// Most records a thread's pool keeps: records taken on one thread may be given back on
/// another, and a pool that only receives stays bounded (the rest are freed).
const RECORD_POOL_MAX: usize = 64;

impl EventRecord {
    /// A record from this thread's pool (its buffers sized by an earlier event), or a new one
    /// with no buffers (sized at its first event). Its contents are stale: the event handling
    /// overwrites every field.
    fn take() -> Box<Self> {
        RECORD_POOL.with_borrow_mut(|p| p.pop()).unwrap_or_else(|| {
            Box::new(Self {
                t: f64::NAN,
                ..Self::default()
            })
        })
    }

    /// Gives `rec` back to this thread's pool (or frees it, when the pool is full or the
    /// thread's pools are already gone: a solver dropped during thread exit).
    fn give_back(rec: Box<Self>) {
        let _ = RECORD_POOL.try_with(|p| {
            let mut p = p.borrow_mut();
            if p.len() < RECORD_POOL_MAX {
                p.push(rec);
            }
        });
    }
}

/// A short vector kept inline up to `N` elements, on the heap beyond: a solver's per-guard
/// state (a grain has 2 or 3 guards) costs no allocation, and a checkpoint copies it in place.
#[derive(Debug)]
enum Small<T: Copy, const N: usize> {
    Inline { len: u8, buf: [T; N] },
    Heap(Box<[T]>),
}

impl<T: Copy, const N: usize> Small<T, N> {
    /// `n` copies of `x`.
    fn filled(x: T, n: usize) -> Self {
        if n <= N && N <= u8::MAX as usize {
            Small::Inline {
                len: n as u8,
                buf: [x; N],
            }
        } else {
            Small::Heap(vec![x; n].into_boxed_slice())
        }
    }
}

impl<T: Copy, const N: usize> std::ops::Deref for Small<T, N> {
    type Target = [T];
    #[inline]
    fn deref(&self) -> &[T] {
        match self {
            Small::Inline { len, buf } => &buf[..*len as usize],
            Small::Heap(v) => v,
        }
    }
}

impl<T: Copy, const N: usize> std::ops::DerefMut for Small<T, N> {
    #[inline]
    fn deref_mut(&mut self) -> &mut [T] {
        match self {
            Small::Inline { len, buf } => &mut buf[..*len as usize],
            Small::Heap(v) => v,
        }
    }
}

impl<T: Copy, const N: usize> Clone for Small<T, N> {
    fn clone(&self) -> Self {
        match self {
            Small::Inline { len, buf } => Small::Inline {
                len: *len,
                buf: *buf,
            },
            Small::Heap(v) => Small::Heap(v.clone()),
        }
    }
    fn clone_from(&mut self, src: &Self) {
        match (self, src) {
            (Small::Heap(a), Small::Heap(b)) if a.len() == b.len() => a.copy_from_slice(b),
            (dst, src) => *dst = src.clone(),
        }
    }
}

/// The driver's scratch: values that live only while a step is scanned (the guards at the
/// step's end, the sub-interval ends of the scan, the root finder's brackets and states). Not
/// a solver's own: borrowed from a per-thread pool for the duration of a step that scans, and
/// kept only while the rest of a step is still to be scanned after an observed event (the
/// solvers a thread steps one after the other share one), so a solver between steps and its
/// checkpoints hold none.
#[derive(Debug)]
struct Scratch {
    /// Guard values at the end of the step being scanned.
    g_end: Small<f64, 4>,
    g_lo: Small<f64, 4>,
    g_hi: Small<f64, 4>,
    g_mid: Small<f64, 4>,
    y_tmp: Small<f64, 4>,
    bracket_lo: Small<f64, 4>,
    bracket_hi: Small<f64, 4>,
    crossed: Small<Option<Direction>, 4>,
    start_sign: Small<f64, 4>,
}

thread_local! {
    /// Scratch of the solvers this thread steps (one per nesting level of `step`). Boxed: a
    /// solver holds its borrowed scratch by pointer (8 B, not 300), moved in and out.
    #[allow(clippy::vec_box)]
    static SCRATCH_POOL: std::cell::RefCell<Vec<Box<Scratch>>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

impl Scratch {
    /// A scratch for dimension `n` and `n_ev` guards, from the pool if it has one.
    fn take(n: usize, n_ev: usize) -> Box<Self> {
        let mut sc = SCRATCH_POOL
            .with_borrow_mut(|p| p.pop())
            .unwrap_or_else(|| Box::new(Self::new(n, n_ev)));
        if sc.y_tmp.len() != n || sc.g_lo.len() != n_ev {
            *sc = Self::new(n, n_ev);
        }
        sc
    }

    /// A scratch from the pool holding `self`'s guards at the step's end (for a clone of a
    /// solver whose last step is partly scanned).
    fn with_g_end(&self) -> Box<Self> {
        let mut sc = Self::take(self.y_tmp.len(), self.g_end.len());
        sc.g_end.clone_from(&self.g_end);
        sc
    }

    fn give_back(sc: Box<Self>) {
        SCRATCH_POOL.with_borrow_mut(|p| p.push(sc));
    }

    /// [`Scratch::give_back`] from a dropped solver: bounded like the record pool (a world
    /// dropping many solvers mid-step must not grow the pool), and a no-op once the thread's
    /// pools are gone.
    fn give_back_bounded(sc: Box<Self>) {
        let _ = SCRATCH_POOL.try_with(|p| {
            let mut p = p.borrow_mut();
            if p.len() < RECORD_POOL_MAX {
                p.push(sc);
            }
        });
    }

    fn new(n: usize, n_ev: usize) -> Self {
        Self {
            g_end: Small::filled(0.0, n_ev),
            g_lo: Small::filled(0.0, n_ev),
            g_hi: Small::filled(0.0, n_ev),
            g_mid: Small::filled(0.0, n_ev),
            y_tmp: Small::filled(0.0, n),
            bracket_lo: Small::filled(0.0, n_ev),
            bracket_hi: Small::filled(0.0, n_ev),
            crossed: Small::filled(None, n_ev),
            start_sign: Small::filled(0.0, n_ev),
        }
    }
}

/// The scratch of a solver that is scanning (taken by [`Solver::step`] before any scan, held
/// while `scan_pending`).
macro_rules! sc {
    ($s:expr) => {
        $s.scratch
            .as_deref_mut()
            .expect("the scratch is taken before a scan")
    };
}

/// The Zeno guard's recent event times, in time order: none most of the time (a grain's bed
/// events are milliseconds apart, the window 1 µs), so they are boxed, one pointer inline
/// (memory, issue 12: a `Vec` is three words in each of a grain's three solvers), and the
/// buffer goes with the last of them.
// The box is the point: one pointer inline where a `Vec` is three words.
#[allow(clippy::box_collection)]
#[derive(Debug, Clone, Default)]
struct ZenoTimes(Option<Box<Vec<f64>>>);

impl std::ops::Deref for ZenoTimes {
    type Target = [f64];
    #[inline]
    fn deref(&self) -> &[f64] {
        self.0.as_deref().map_or(&[], |v| v.as_slice())
    }
}

impl ZenoTimes {
    /// Drops the `k` oldest (the buffer too when none is left).
    #[inline]
    fn drop_oldest(&mut self, k: usize) {
        if let Some(v) = &mut self.0 {
            v.drain(..k);
            if v.is_empty() {
                self.0 = None;
            }
        }
    }

    /// Appends `t` (the latest).
    #[inline]
    fn push(&mut self, t: f64) {
        self.0.get_or_insert_with(Default::default).push(t);
    }

    /// `src`, reusing the buffer.
    #[inline]
    fn copy_from(&mut self, src: &[f64]) {
        if src.is_empty() {
            self.0 = None;
        } else {
            let v = self.0.get_or_insert_with(Default::default);
            v.clear();
            v.extend_from_slice(src);
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Status {
    Running,
    Stopped,
    Finished,
    /// After [`Solver::step_holding_after`] held an event back: the trajectory is final up to
    /// the hold time, and only [`Solver::restart_at`] may follow.
    Held,
}

/// The driver of one integration (cloneable: a clone is a checkpoint to return to). The caller
/// owns the loop:
///
/// ```
/// use saltation::integrators::{catalogue::ExponentialDecay, Rk4, Solver, SolverOptions, StepOutcome};
/// let mut s = Solver::new(ExponentialDecay { lambda: 1.0 }, Rk4::new(1e-3), 0.0, &[1.0], 1.0,
///                         SolverOptions::default()).unwrap();
/// while s.step().unwrap() != StepOutcome::ReachedEnd {}
/// assert!((s.y()[0] - (-1.0f64).exp()).abs() < 1e-12);
/// ```
///
/// # Checkpoints and memory
///
/// The many-grain world keeps every grain's live solver and two clones of it, checkpoints a
/// collision rolls back to (issue 12: 30 000 grains in 100 MB), so a clone holds only what
/// continuing from its point needs, and continues exactly as the original would (the same
/// steps, events, samples and outputs, bit for bit):
/// - **state**: the method's point and memory ([`Integrator::checkpoint_from`]), the end time,
///   the counters, the guards' values, last signs and grace flags where the unscanned part of
///   the last step begins, the Zeno guard's recent events, and the system;
/// - **not held, scratch**: the guards at the end of the step being scanned, the scan's
///   sub-interval values, the root finder's brackets and states, borrowed from a per-thread
///   pool for the duration of a step (and kept while its rest is still to be scanned);
/// - **the last step**, copied only while it is partly scanned (after an observed event, its
///   rest still to be scanned): the method's continuous output of that step and the record of
///   its last event. A clone taken between steps has a zero-length last step at its point (as
///   after a start: [`Solver::t_prev`] is its time, [`Solver::interpolate`] only there) and no
///   event ([`Solver::last_event`] has `t = NaN` and no guard fired, unless the solver
///   stopped: it keeps the stop's record, which [`Solver::step`] reports again); interpolate
///   or read the event on the original before cloning if you need them.
///
/// - **the Zeno guard's recent events**, only those within its window of the current time:
///   older ones can never be part of a trip again (every later event is more than the window
///   after them), so a checkpoint without them trips exactly when the original would.
///
/// The per-guard state is inline (up to 4 guards, on the heap beyond). The event record is
/// borrowed from a per-thread pool at an event and given back at the next step (a stopped
/// solver keeps its stop's), so a solver between steps mostly holds none. `clone_from`
/// reuses the destination's buffers: a checkpoint allocates nothing once sized.
pub struct Solver<S: System, I: Integrator<S>> {
    system: S,
    method: I,
    t_end: f64,
    /// Shared by a solver's clones (and by every solver with the default options).
    opts: Arc<SolverOptions>,
    ctr: Counters,
    status: Status,
    /// Number of guards (`u32`: it packs with the flags).
    n_ev: u32,
    /// Each guard's direction filter, last sign and grace flag.
    guard: Small<Guard, 4>,
    /// Guard values at `scan_from` (where the unscanned part of the last step begins).
    g_start: Small<f64, 4>,
    settle_pending: bool,
    scan_from: f64,
    scan_pending: bool,
    /// The event the last [`Solver::step`] handled (borrowed from the pool); `None` when it
    /// handled none, and in a checkpoint taken between steps.
    record: Option<Box<EventRecord>>,
    /// The Zeno guard's memory: the times of the last state-changing events (at most
    /// `max_events`, in time order) that a later one could trip with, i.e. within the window
    /// of the latest (see `zeno_check`).
    zeno_times: ZenoTimes,
    /// Borrowed from the pool during a step that scans and while `scan_pending` (it holds the
    /// guards at the step's end), `None` otherwise.
    scratch: Option<Box<Scratch>>,
}

// A clone is a checkpoint (see the type's docs); `clone_from` reuses the buffers (no
// allocation once sized), which the many-grain world relies on. Both list every field (an
// exhaustive destructuring: a field added to the struct and not here is a compile error).
impl<S: System + Clone, I: Integrator<S> + Clone> Clone for Solver<S, I> {
    fn clone(&self) -> Self {
        let Self {
            system,
            method,
            t_end,
            opts,
            ctr,
            status,
            n_ev,
            guard,
            g_start,
            settle_pending,
            scan_from,
            scan_pending,
            record,
            zeno_times,
            scratch,
        } = self;
        let last_step = *scan_pending;
        // A stopped solver reports its stop again (`step` returns `Stopped`): keep its record.
        let record = if last_step || *status == Status::Stopped {
            record.clone()
        } else {
            None
        };
        let stale = if last_step { 0 } else { self.zeno_stale() };
        Self {
            system: system.clone(),
            method: method.checkpoint(last_step),
            t_end: *t_end,
            opts: Arc::clone(opts),
            ctr: *ctr,
            status: *status,
            n_ev: *n_ev,
            guard: guard.clone(),
            g_start: g_start.clone(),
            settle_pending: *settle_pending,
            scan_from: *scan_from,
            scan_pending: *scan_pending,
            record,
            zeno_times: {
                let mut z = ZenoTimes::default();
                z.copy_from(&zeno_times[stale..]);
                z
            },
            // While the last step is partly scanned, the guards at its end.
            scratch: scratch
                .as_deref()
                .filter(|_| last_step)
                .map(|sc| sc.with_g_end()),
        }
    }

    fn clone_from(&mut self, src: &Self) {
        let Self {
            system,
            method,
            t_end,
            opts,
            ctr,
            status,
            n_ev,
            guard,
            g_start,
            settle_pending,
            scan_from,
            scan_pending,
            record,
            zeno_times,
            scratch,
        } = src;
        let last_step = *scan_pending;
        let stale = if last_step { 0 } else { src.zeno_stale() };
        self.system.clone_from(system);
        self.method.checkpoint_from(method, last_step);
        self.t_end = *t_end;
        if !Arc::ptr_eq(&self.opts, opts) {
            self.opts = Arc::clone(opts);
        }
        self.ctr = *ctr;
        self.status = *status;
        self.n_ev = *n_ev;
        self.guard.clone_from(guard);
        self.g_start.clone_from(g_start);
        match scratch.as_deref().filter(|_| last_step) {
            Some(sc) => {
                let mine = self.scratch.get_or_insert_with(|| sc.with_g_end());
                mine.g_end.clone_from(&sc.g_end);
            }
            None => {
                if let Some(sc) = self.scratch.take() {
                    Scratch::give_back(sc);
                }
            }
        }
        self.settle_pending = *settle_pending;
        self.scan_from = *scan_from;
        self.scan_pending = *scan_pending;
        if last_step || *status == Status::Stopped {
            if self.record.is_none() && record.is_some() {
                self.record = Some(EventRecord::take());
            }
            self.record.clone_from(record);
        } else if let Some(r) = self.record.take() {
            EventRecord::give_back(r);
        }
        self.zeno_times.copy_from(&zeno_times[stale..]);
    }
}

/// A state of `n` components for a system of dimension `n`, or the typed refusal naming
/// `field` (a slice of the wrong length is the caller's data, not a programmer error of ours).
fn check_len(field: &'static str, y: &[f64], n: usize) -> Result<(), IntegrationError> {
    if y.len() == n {
        Ok(())
    } else {
        Err(IntegrationError::InvalidSetting {
            field,
            value: format!("a state of {} components", y.len()),
            reason: "must have one component per dimension of the system (`System::dim`)",
        })
    }
}

/// A dropped solver gives its borrowed buffers back to this thread's pools (a stopped solver
/// holds its stop's event record: a canonical hop solve ends so, and the next solve's events
/// then take the record and its three buffers from the pool instead of four allocations).
impl<S: System, I: Integrator<S>> Drop for Solver<S, I> {
    fn drop(&mut self) {
        if let Some(r) = self.record.take() {
            EventRecord::give_back(r);
        }
        if let Some(sc) = self.scratch.take() {
            Scratch::give_back_bounded(sc);
        }
    }
}

impl<S: System, I: Integrator<S>> Solver<S, I> {
    /// Starts `method` on `system` at `(t0, y0)`, to integrate until `t_end`.
    pub fn new(
        system: S,
        mut method: I,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        opts: SolverOptions,
    ) -> Result<Self, IntegrationError> {
        if system.dim() == 0 {
            // Every method refuses it alike (trial 18: Dopri5 and DOP853 ended with a step
            // size of 5e-324 as "too small", RK4 and Verlet integrated nothing to t_end).
            return Err(IntegrationError::InvalidSetting {
                field: "dim",
                value: "0".into(),
                reason: "a system needs a state of at least one component",
            });
        }
        check_len("y0", y0, system.dim())?;
        if !t0.is_finite() {
            return Err(IntegrationError::InvalidSetting {
                field: "t0",
                value: t0.to_string(),
                reason: "must be finite",
            });
        }
        if !(t_end >= t0) {
            return Err(IntegrationError::InvalidSetting {
                field: "t_end",
                value: t_end.to_string(),
                reason: "must be >= t0 (integration runs forward in time)",
            });
        }
        if !(opts.events.time_rtol > 0.0 && opts.events.time_rtol < 1e-3) {
            return Err(IntegrationError::InvalidSetting {
                field: "events.time_rtol",
                value: opts.events.time_rtol.to_string(),
                reason: "must be in (0, 1e-3)",
            });
        }
        let needed = EventOptions::iterations_needed(opts.events.time_rtol);
        if opts.events.max_iterations < needed {
            return Err(IntegrationError::InvalidSetting {
                field: "events.max_iterations",
                value: format!(
                    "{} (with events.time_rtol = {:e}, at least {needed})",
                    opts.events.max_iterations, opts.events.time_rtol
                ),
                reason: "must be at least 21 + ⌈log2(1/time_rtol)⌉: the root finder's 20 \
                         regula-falsi steps that may not halve a bracket and the bisections \
                         that close it to time_rtol; fewer would leave an event late without \
                         a word",
            });
        }
        if let Some(z) = opts.zeno {
            if z.max_events < 2 || !(z.window > 0.0) {
                return Err(IntegrationError::InvalidSetting {
                    field: "zeno",
                    value: format!("{} events / {} s", z.max_events, z.window),
                    reason: "need max_events >= 2 and window > 0",
                });
            }
        }
        let mut ctr = Counters::default();
        method.start(&system, t0, y0, &mut ctr)?;
        let n_ev = system.n_events();
        let n_ev_u32 = u32::try_from(n_ev).expect("fewer than 2^32 guards");
        let mut guard = Small::filled(
            Guard {
                dir: Direction::Both,
                sign: 0,
                settling: false,
            },
            n_ev,
        );
        for (k, g) in guard.iter_mut().enumerate() {
            g.dir = system.event_direction(k);
        }
        let opts = if opts == SolverOptions::default() {
            static DEFAULT: std::sync::OnceLock<Arc<SolverOptions>> = std::sync::OnceLock::new();
            Arc::clone(DEFAULT.get_or_init(|| Arc::new(SolverOptions::default())))
        } else {
            Arc::new(opts)
        };
        let mut s = Self {
            system,
            method,
            t_end,
            opts,
            ctr,
            status: Status::Running,
            n_ev: n_ev_u32,
            guard,
            g_start: Small::filled(0.0, n_ev),
            settle_pending: false,
            scan_from: t0,
            scan_pending: false,
            record: None,
            zeno_times: ZenoTimes::default(),
            scratch: None,
        };
        s.guards_at_current();
        Ok(s)
    }

    /// The system (e.g. to read what its reset maps recorded).
    pub fn system(&self) -> &S {
        &self.system
    }
    /// Mutable access to the system. Changing its dynamics between steps is the caller's
    /// responsibility; call [`Solver::restart_with`] afterwards if `f` changed discontinuously.
    pub fn system_mut(&mut self) -> &mut S {
        &mut self.system
    }
    /// The method.
    pub fn method(&self) -> &I {
        &self.method
    }
    /// Current time.
    pub fn t(&self) -> f64 {
        self.method.t()
    }
    /// Current state.
    pub fn y(&self) -> &[f64] {
        self.method.y()
    }
    /// Start of the last step; the continuous output is valid on `[t_prev, t]`.
    pub fn t_prev(&self) -> f64 {
        self.method.t_prev()
    }
    /// The time up to which the trajectory is final: the current time, or, while the rest of
    /// a step is still to be scanned after an observed event in it, that event's time. The
    /// continuous output beyond it may still be cut back by a later event in the same step
    /// (a bed impact after the apex, say): sample output only up to here.
    pub fn t_final(&self) -> f64 {
        if self.scan_pending {
            self.scan_from
        } else {
            self.method.t()
        }
    }
    /// The end time.
    pub fn t_end(&self) -> f64 {
        self.t_end
    }
    /// Work counters.
    pub fn counters(&self) -> Counters {
        self.ctr
    }
    /// The event the last [`Solver::step`] handled (for [`StepOutcome::Event`] and
    /// [`StepOutcome::Stopped`]; a stopped solver keeps its stop's). After a step that handled
    /// none, and before any, a record with `t = NaN` and no guard fired: read it after the
    /// step that returned the event.
    pub fn last_event(&self) -> &EventRecord {
        self.record.as_deref().unwrap_or(&NO_EVENT)
    }

    /// How many of the Zeno guard's oldest times are more than its window before the current
    /// time: every later event is more than the window after them, so they can never be part
    /// of a trip, and a checkpoint taken between steps leaves them out.
    fn zeno_stale(&self) -> usize {
        let Some(z) = self.opts.zeno else {
            return self.zeno_times.len();
        };
        let t = self.method.t();
        self.zeno_times
            .iter()
            .position(|&e| !(t - e > z.window))
            .unwrap_or(self.zeno_times.len())
    }

    /// Drops the Zeno guard's times that can no longer be part of a trip ([`Solver::zeno_stale`],
    /// as a checkpoint does), and its buffer with the last of them: a solver holds event times
    /// only within the window after an event (1 µs by default), not a buffer for them
    /// throughout (memory, issue 12).
    fn drop_stale_zeno_times(&mut self) {
        if self.zeno_times.is_empty() {
            return;
        }
        let stale = self.zeno_stale();
        self.zeno_times.drop_oldest(stale);
    }

    /// Returns to `checkpoint` (a clone taken earlier, see the type's docs) but keeps this
    /// solver's work counters: the work done since the checkpoint was done, and a re-run
    /// from it adds its own ([`Solver::counters`] counts every step attempted, including
    /// those a rollback threw away). The step budget (`SolverOptions::max_steps`) therefore
    /// bounds the work too. Everything else is the checkpoint's, as with `clone_from`.
    pub fn rewind_to(&mut self, checkpoint: &Self)
    where
        S: Clone,
        I: Clone,
    {
        let ctr = self.ctr;
        self.clone_from(checkpoint);
        self.ctr = ctr;
    }

    /// Evaluates the continuous output of the last step at `t ∈ [t_prev, t]`.
    ///
    /// # Panics
    /// If `t` lies outside the last step (a programmer error).
    pub fn interpolate(&self, t: f64, out: &mut [f64]) {
        let (a, b) = (self.method.t_prev(), self.method.t());
        let slack = 1e-12 * (a.abs() + b.abs() + (b - a));
        assert!(
            t >= a - slack && t <= b + slack,
            "interpolation at t = {t} outside the last step [{a}, {b}]"
        );
        if t == b {
            out.copy_from_slice(self.method.y());
        } else {
            self.method.dense(t, out);
        }
    }

    /// Moves the end time (e.g. to the next synchronisation time). A solver that had reached
    /// its end goes on if the new end is later.
    pub fn set_t_end(&mut self, t_end: f64) {
        assert!(
            t_end >= self.method.t() || self.scan_pending,
            "t_end must not be before the current time"
        );
        self.t_end = t_end;
        if self.status == Status::Finished && t_end > self.method.t() {
            self.status = Status::Running;
        }
    }

    /// Replaces the state at the current time (an external reset, e.g. a grain–grain
    /// collision resolved by the caller) and restarts the method there. Any unscanned part of
    /// the last step is dropped.
    pub fn restart_with(&mut self, y: &[f64]) -> Result<(), IntegrationError> {
        check_len("y", y, self.system.dim())?;
        let t = self.method.t();
        self.method.restart(&self.system, t, y, &mut self.ctr)?;
        self.after_external_restart();
        Ok(())
    }

    /// Replaces the state at `t`, a time of the last step up to which the trajectory is final
    /// ([`Solver::t_prev`] ≤ `t` ≤ [`Solver::t_final`]), and restarts the method there: the
    /// rest of the step is dropped, as an event's reset drops it. With
    /// [`Solver::step_holding_after`] a caller re-runs a solve from a checkpoint along the
    /// steps it took the first time and resets it at a time inside one of them (the
    /// many-grain world's rollback to a contact, `sim::world`), where a step cut to land on
    /// that time would be a different step, with events of its own.
    ///
    /// # Panics
    /// If `t` lies outside that part of the last step (a programmer error).
    pub fn restart_at(&mut self, t: f64, y: &[f64]) -> Result<(), IntegrationError> {
        let (a, b) = (self.method.t_prev(), self.t_final());
        assert!(
            t >= a && t <= b,
            "restart at t = {t} outside the final part [{a}, {b}] of the last step"
        );
        check_len("y", y, self.system.dim())?;
        self.method.restart(&self.system, t, y, &mut self.ctr)?;
        self.after_external_restart();
        Ok(())
    }

    /// The driver's side of a restart by the caller: the unscanned part of the last step is
    /// dropped and the guards start afresh at the new state.
    fn after_external_restart(&mut self) {
        self.scan_pending = false;
        if let Some(sc) = self.scratch.take() {
            Scratch::give_back(sc);
        }
        self.guards_at_current();
        if matches!(self.status, Status::Stopped | Status::Held) {
            self.status = Status::Running;
        }
    }

    fn guards_at_current(&mut self) {
        if self.n_ev > 0 {
            self.system
                .guards(self.method.t(), self.method.y(), &mut self.g_start);
            self.ctr.guard_evals += 1;
            self.scan_from = self.method.t();
            for k in 0..self.n_ev as usize {
                self.guard[k].sign = sign0(self.g_start[k]) as i8;
                self.guard[k].settling = self.g_start[k] == 0.0;
            }
            self.settle_pending = self.guard.iter().any(|g| g.settling);
        }
    }

    /// Advances by at most one step; says why it stopped.
    pub fn step(&mut self) -> Result<StepOutcome, IntegrationError> {
        self.step_holding_after(f64::INFINITY)
    }

    /// Steps exactly as [`Solver::step`] does (the same step sizes, the same search for
    /// events over the whole step), but handles no event located after `t_hold`: when the
    /// earliest one lies past it, the step's trajectory is final up to `t_hold`
    /// ([`Solver::t_final`]), the event is neither handled nor reported (the outcome is
    /// [`StepOutcome::Advanced`]) and only [`Solver::restart_at`] (or reading the last step)
    /// may follow. A step that reaches past `t_hold` with no event is an ordinary step. So a
    /// re-run from a checkpoint takes the first run's steps and handles the first run's events
    /// up to `t_hold`, and no others (a step cut to land on `t_hold` could find a grazing
    /// event that the longer step did not).
    ///
    /// # Panics
    /// If the solver holds an event from an earlier call (a programmer error).
    pub fn step_holding_after(&mut self, t_hold: f64) -> Result<StepOutcome, IntegrationError> {
        // The previous step's event record is done with (a stopped solver reports its stop
        // again and keeps it).
        if self.status != Status::Stopped {
            if let Some(r) = self.record.take() {
                EventRecord::give_back(r);
            }
        }
        if !self.scan_pending {
            self.drop_stale_zeno_times();
        }
        let outcome = self.step_inner(t_hold);
        // Kept while the rest of the step is still to be scanned (it holds the guards at the
        // step's end).
        if !self.scan_pending {
            if let Some(sc) = self.scratch.take() {
                Scratch::give_back(sc);
            }
        }
        outcome
    }

    fn step_inner(&mut self, t_hold: f64) -> Result<StepOutcome, IntegrationError> {
        match self.status {
            Status::Stopped => return Ok(StepOutcome::Stopped),
            Status::Finished => return Ok(StepOutcome::ReachedEnd),
            Status::Held => panic!(
                "a solver that held an event back at t = {} must be restarted (Solver::restart_at)",
                self.scan_from
            ),
            Status::Running => {}
        }
        if !self.scan_pending {
            // An end within roundoff of the current time is reached: a step to it would be
            // below the resolution of t (it happens when an event lands just before the end).
            let t = self.method.t();
            if t >= self.t_end || self.t_end - t <= END_ROUNDOFF * t.abs().max(f64::MIN_POSITIVE) {
                self.status = Status::Finished;
                return Ok(StepOutcome::ReachedEnd);
            }
            let attempts = self.ctr.steps_accepted + self.ctr.steps_rejected;
            if attempts >= self.opts.max_steps {
                return Err(IntegrationError::StepBudgetExhausted {
                    t: self.method.t(),
                    steps: attempts,
                });
            }
            if self.method.is_fixed_step() {
                // The steps to `t_end` are known: refuse now what the budget cannot finish
                // (one step of slack for the landing rule).
                let dt = self.method.next_step_size();
                let needed = (self.t_end - t) / dt;
                let left = self.opts.max_steps - attempts;
                if !(needed <= left as f64 + 1.0) {
                    return Err(IntegrationError::StepBudgetInsufficient {
                        t,
                        t_end: self.t_end,
                        dt,
                        needed,
                        left,
                    });
                }
            }
            self.method.step(&self.system, self.t_end, &mut self.ctr)?;
            let n_ev = self.n_ev as usize;
            if n_ev == 0 {
                return Ok(StepOutcome::Advanced);
            }
            if n_ev <= FAST_GUARDS && self.opts.events.samples == 0 && !self.settle_pending {
                // The common step: no grace interval, no interior samples. The guards at its
                // end go to the stack; when none of them crosses (most steps), the step is
                // scanned here, exactly as `scan` would (one sub-interval `g_start → g_end`),
                // without borrowing the scratch. A crossing hands the values to the scratch
                // and the full scan, which finds the same crossing.
                let mut g = [0.0; FAST_GUARDS];
                let g_end = &mut g[..n_ev];
                self.system.guards(self.method.t(), self.method.y(), g_end);
                self.ctr.guard_evals += 1;
                if !self.crosses_from_start(g_end)
                    && self
                        .hidden_crossing(self.scan_from, self.method.t())
                        .is_none()
                {
                    let guard = &mut self.guard[..n_ev];
                    for k in 0..n_ev {
                        if g_end[k] != 0.0 {
                            guard[k].sign = sign0(g_end[k]) as i8;
                        }
                    }
                    self.g_start.copy_from_slice(g_end);
                    self.scan_from = self.method.t();
                    return Ok(StepOutcome::Advanced);
                }
                let sc = self
                    .scratch
                    .insert(Scratch::take(self.method.y().len(), n_ev));
                sc.g_end.copy_from_slice(g_end);
            } else {
                let sc = self
                    .scratch
                    .insert(Scratch::take(self.method.y().len(), n_ev));
                self.system
                    .guards(self.method.t(), self.method.y(), &mut sc.g_end);
                self.ctr.guard_evals += 1;
            }
            self.scan_from = self.method.t_prev();
            self.scan_pending = true;
        }
        match self.scan() {
            None => {
                self.scan_pending = false;
                std::mem::swap(&mut self.g_start, &mut sc!(self).g_end);
                self.scan_from = self.method.t();
                Ok(StepOutcome::Advanced)
            }
            Some(t_event) if t_event > t_hold => {
                // Held back: final up to `t_hold`, the rest is dropped by the restart that
                // must follow (the scratch and the event record stay borrowed until then).
                self.scan_from = t_hold.max(self.scan_from);
                self.status = Status::Held;
                Ok(StepOutcome::Advanced)
            }
            Some(t_event) => self.handle_event(t_event),
        }
    }

    /// Steps until the end or a stop, calling `on_event` for every handled event.
    pub fn solve_until(
        &mut self,
        mut on_event: impl FnMut(&EventRecord),
    ) -> Result<StepOutcome, IntegrationError> {
        loop {
            match self.step()? {
                StepOutcome::Advanced => {}
                StepOutcome::Event => on_event(self.last_event()),
                StepOutcome::Stopped => {
                    on_event(self.last_event());
                    return Ok(StepOutcome::Stopped);
                }
                StepOutcome::ReachedEnd => return Ok(StepOutcome::ReachedEnd),
            }
        }
    }

    fn eval_guards_at(&mut self, t: f64, which: Buf) {
        let sc = sc!(self);
        if t == self.method.t() {
            sc.y_tmp.copy_from_slice(self.method.y());
        } else {
            self.method.dense(t, &mut sc.y_tmp);
        }
        let g = match which {
            Buf::Hi => &mut sc.g_hi,
            Buf::Mid => &mut sc.g_mid,
        };
        self.system.guards(t, &sc.y_tmp, g);
        self.ctr.guard_evals += 1;
    }

    /// Scans `(scan_from, t]` of the last step for crossings; on one, locates the earliest
    /// root(s), fills `record.fired`, and returns the event time.
    fn scan(&mut self) -> Option<f64> {
        let (a, b) = (self.scan_from, self.method.t());
        let h_step = b - self.method.t_prev();
        let tol = self.opts.events.time_rtol * (b.abs() + h_step.abs());
        let m = self.opts.events.samples;
        sc!(self).g_lo.copy_from_slice(&self.g_start);
        let mut lo = a;
        if self.settle_pending {
            // Grace interval after a start or reset: the guards that fired (or start at zero)
            // take their sign at `a + τ` as their starting sign; their crossings inside it are
            // the reset settling, not events.
            self.settle_pending = false;
            let tau = SETTLE_FACTOR * tol;
            if b - a > 2.0 * tau {
                let s = a + tau;
                self.eval_guards_at(s, Buf::Hi);
                if self.interval_crosses(true) {
                    return Some(self.locate_all(lo, s, tol, true));
                }
                lo = s;
            }
        }
        let start = lo;
        if let Some(td) = self.hidden_crossing(lo, b) {
            // A crossing the end values do not show (`System::hidden_crossing`): the guards
            // at `td` bracket it with those at `lo`.
            self.eval_guards_at(td, Buf::Hi);
            if self.interval_crosses(false) {
                return Some(self.locate_all(lo, td, tol, false));
            }
            lo = td;
        }
        for j in 1..=m + 1 {
            let hi = if j == m + 1 {
                let sc = sc!(self);
                sc.g_hi.copy_from_slice(&sc.g_end);
                b
            } else {
                let s = start + (b - start) * j as f64 / (m + 1) as f64;
                if s <= lo {
                    continue;
                }
                self.eval_guards_at(s, Buf::Hi);
                s
            };
            if self.interval_crosses(false) {
                return Some(self.locate_all(lo, hi, tol, false));
            }
            lo = hi;
        }
        None
    }

    /// The system's [`System::hidden_crossing`] on `(a, b]` of the last step, when it has any
    /// (`System::may_hide_crossings`): a time strictly inside at which a guard is across.
    #[inline]
    fn hidden_crossing(&mut self, a: f64, b: f64) -> Option<f64> {
        if !self.system.may_hide_crossings() || !(b > a) {
            return None;
        }
        let method = &self.method;
        let td = self
            .system
            .hidden_crossing(a, b, &mut |t, out| method.dense(t, out))?;
        (td > a && td < b).then_some(td)
    }

    /// Whether any guard crosses (in its direction) between `g_start` and `g_end`: the test of
    /// [`Solver::interval_crosses`] on one sub-interval without settling guards, changing
    /// nothing.
    #[inline]
    fn crosses_from_start(&self, g_end: &[f64]) -> bool {
        let n_ev = g_end.len();
        let (guard, g_start) = (&self.guard[..n_ev], &self.g_start[..n_ev]);
        (0..n_ev).any(|k| {
            let st = if g_start[k] == 0.0 {
                f64::from(guard[k].sign)
            } else {
                sign0(g_start[k])
            };
            guard[k].dir.crossing(st, g_end[k]).is_some()
        })
    }

    /// Checks the sub-interval with guard values `g_lo` → `g_hi` for accepted crossings
    /// (ignoring settling guards when `settle`). Without one, it advances: the sign memory
    /// takes the non-zero values of `g_hi`, which becomes the next `g_lo`.
    fn interval_crosses(&mut self, settle: bool) -> bool {
        let n_ev = self.n_ev as usize;
        let sc = sc!(self);
        // Exact-length slices, taken once: each index of a `Small` otherwise matches its
        // variant and checks its bounds.
        let guard = &mut self.guard[..n_ev];
        let (g_lo, g_hi) = (&sc.g_lo[..n_ev], &sc.g_hi[..n_ev]);
        let start_sign = &mut sc.start_sign[..n_ev];
        let crossed = &mut sc.crossed[..n_ev];
        let mut any = false;
        for k in 0..n_ev {
            let st = if g_lo[k] == 0.0 {
                f64::from(guard[k].sign)
            } else {
                sign0(g_lo[k])
            };
            start_sign[k] = st;
            crossed[k] = if settle && guard[k].settling {
                None
            } else {
                guard[k].dir.crossing(st, g_hi[k])
            };
            any |= crossed[k].is_some();
        }
        if !any {
            for k in 0..n_ev {
                if g_hi[k] != 0.0 {
                    guard[k].sign = sign0(g_hi[k]) as i8;
                }
            }
            std::mem::swap(&mut sc.g_lo, &mut sc.g_hi);
        }
        any
    }

    /// Locates the earliest root(s) in `[lo, hi]`, whose crossings `interval_crosses` found.
    ///
    /// A guard that shows no crossing between the sampled values may still have crossed and
    /// come back inside `[lo, hi]`: a narrow excursion between two samples, such as a grain's
    /// top rising through the water surface and falling back within one sub-interval. Its
    /// value at the located event tells: if it is across there, its root comes first, and the
    /// search narrows to `[lo, t_event]` with it included. (The apex of such an excursion is an
    /// event itself, so the excursion is seen.)
    fn locate_all(&mut self, lo: f64, hi: f64, tol: f64, settle: bool) -> f64 {
        let mut hi = hi;
        for _ in 0..=self.n_ev as usize {
            let t_event = self.locate_earliest(lo, hi, tol);
            if !(t_event < hi) {
                return t_event;
            }
            self.eval_guards_at(t_event, Buf::Mid);
            let sc = sc!(self);
            let missed = (0..self.n_ev as usize).any(|k| {
                sc.crossed[k].is_none()
                    && !(settle && self.guard[k].settling)
                    && self.guard[k]
                        .dir
                        .crossing(sc.start_sign[k], sc.g_mid[k])
                        .is_some()
            });
            if !missed {
                return t_event;
            }
            hi = t_event;
            sc.g_hi.copy_from_slice(&sc.g_mid);
            for k in 0..self.n_ev as usize {
                sc.crossed[k] = if settle && self.guard[k].settling {
                    None
                } else {
                    self.guard[k].dir.crossing(sc.start_sign[k], sc.g_hi[k])
                };
            }
        }
        self.locate_earliest(lo, hi, tol)
    }

    fn locate_earliest(&mut self, lo: f64, hi: f64, tol: f64) -> f64 {
        let mut t_min = f64::INFINITY;
        for k in 0..self.n_ev as usize {
            let sc = sc!(self);
            if sc.crossed[k].is_some() {
                let (ga, gb) = (sc.g_lo[k], sc.g_hi[k]);
                let side = sc.start_sign[k];
                let (a, b) = self.locate(k, lo, hi, ga, gb, side, tol);
                let sc = sc!(self);
                sc.bracket_lo[k] = a;
                sc.bracket_hi[k] = b;
                t_min = t_min.min(b);
            }
        }
        // Every guard whose root lies within the tolerance of the earliest fires with it.
        let mut t_event = t_min;
        let rec = self.record.get_or_insert_with(EventRecord::take);
        rec.fired.clear();
        let sc = sc!(self);
        for k in 0..self.n_ev as usize {
            if let Some(direction) = sc.crossed[k] {
                if sc.bracket_lo[k] <= t_min + tol {
                    t_event = t_event.max(sc.bracket_hi[k]);
                    rec.fired.push(FiredEvent {
                        index: k,
                        direction,
                    });
                }
            }
        }
        t_event
    }

    /// Anderson–Björck regula falsi ([`super::roots::anderson_bjorck`]) on guard `k` over
    /// `[a, b]`: `g(a)` is on the starting `side` (or exactly zero: then the root is `a`) and
    /// `g(b)` strictly across. Returns the final bracket.
    #[allow(clippy::too_many_arguments)]
    fn locate(
        &mut self,
        k: usize,
        a: f64,
        b: f64,
        ga: f64,
        gb: f64,
        side: f64,
        tol: f64,
    ) -> (f64, f64) {
        let max_iterations = self.opts.events.max_iterations;
        let g = |c: f64| {
            self.eval_guards_at(c, Buf::Mid);
            sc!(self).g_mid[k]
        };
        super::roots::anderson_bjorck(g, a, b, ga, gb, side, tol, max_iterations)
    }

    fn handle_event(&mut self, t_event: f64) -> Result<StepOutcome, IntegrationError> {
        let mut rec = self.record.take().unwrap_or_else(EventRecord::take);
        let outcome = self.handle_event_with(&mut rec, t_event);
        self.record = Some(rec);
        outcome
    }

    fn handle_event_with(
        &mut self,
        rec: &mut EventRecord,
        t_event: f64,
    ) -> Result<StepOutcome, IntegrationError> {
        let t_cur = self.method.t();
        // (Emptied by a checkpoint taken between steps; no allocation once sized.)
        let n = self.method.y().len();
        rec.y_before.resize(n, 0.0);
        rec.y_after.resize(n, 0.0);
        if t_event == t_cur {
            rec.y_before.copy_from_slice(self.method.y());
        } else {
            self.method.dense(t_event, &mut rec.y_before);
        }
        rec.t = t_event;
        rec.zeno = false;
        rec.y_after.copy_from_slice(&rec.y_before);
        let action = self.system.reset(t_event, &mut rec.y_after, &rec.fired);
        rec.action = Some(action);
        self.ctr.events += 1;
        match action {
            ResetAction::Observe => {
                rec.y_after.copy_from_slice(&rec.y_before);
                // Continue scanning the rest of the step from the event (re-detection needs
                // the guard to return to its starting side first).
                self.system
                    .guards(t_event, &rec.y_before, &mut self.g_start);
                self.ctr.guard_evals += 1;
                for k in 0..self.n_ev as usize {
                    if self.g_start[k] != 0.0 {
                        self.guard[k].sign = sign0(self.g_start[k]) as i8;
                    }
                }
                for f in &rec.fired {
                    self.guard[f.index].sign = sign0(self.g_start[f.index]) as i8;
                }
                self.scan_from = t_event;
                if t_event >= t_cur {
                    self.scan_pending = false;
                }
                Ok(StepOutcome::Event)
            }
            ResetAction::Stop => {
                check_finite(t_event, &rec.y_after)?;
                self.method
                    .stop_at(&self.system, t_event, &rec.y_after, &mut self.ctr)?;
                self.scan_pending = false;
                self.status = Status::Stopped;
                Ok(StepOutcome::Stopped)
            }
            ResetAction::Restart => {
                check_finite(t_event, &rec.y_after)?;
                self.method
                    .restart(&self.system, t_event, &rec.y_after, &mut self.ctr)?;
                self.scan_pending = false;
                self.guards_at_current();
                for f in &rec.fired {
                    self.guard[f.index].settling = true;
                }
                self.settle_pending |= !rec.fired.is_empty();
                self.zeno_check(rec, t_event)
            }
        }
    }

    fn zeno_check(
        &mut self,
        rec: &mut EventRecord,
        t_event: f64,
    ) -> Result<StepOutcome, IntegrationError> {
        let Some(z) = self.opts.zeno else {
            return Ok(StepOutcome::Event);
        };
        let cap = z.max_events;
        // The guard trips when the last `cap` events (this one included) lie within the
        // window: event times only grow, so the times more than the window before this event
        // can never be part of a trip again, and what is left after dropping them, with this
        // one, trips when it is `cap` events long. (A ring of the last `cap` times, as this
        // was, tells the same: its oldest is within the window exactly then.)
        let stale = self
            .zeno_times
            .iter()
            .position(|&e| !(t_event - e > z.window))
            .unwrap_or(self.zeno_times.len());
        self.zeno_times.drop_oldest(stale);
        if self.zeno_times.len() >= cap {
            // After a stop by the guard: keep the last `cap`.
            self.zeno_times.drop_oldest(1);
        }
        self.zeno_times.push(t_event);
        if self.zeno_times.len() < cap {
            return Ok(StepOutcome::Event);
        }
        rec.zeno = true;
        let sc = sc!(self);
        sc.y_tmp.copy_from_slice(self.method.y());
        let t = self.method.t();
        match self.system.on_zeno(t, &mut sc.y_tmp) {
            ZenoAction::Error => Err(IntegrationError::Zeno {
                t,
                events: cap,
                window: z.window,
            }),
            ZenoAction::Stop => {
                rec.y_after.copy_from_slice(&sc.y_tmp);
                self.method
                    .stop_at(&self.system, t, &sc.y_tmp, &mut self.ctr)?;
                self.status = Status::Stopped;
                Ok(StepOutcome::Stopped)
            }
            ZenoAction::SwitchMode => {
                rec.y_after.copy_from_slice(&sc.y_tmp);
                self.method
                    .restart(&self.system, t, &sc.y_tmp, &mut self.ctr)?;
                self.guards_at_current();
                self.zeno_times = ZenoTimes::default();
                Ok(StepOutcome::Event)
            }
        }
    }
}

/// The grace interval after a reset, in units of the event time tolerance: a reset state lies
/// on the crossed side of its guard by up to about the tolerance times the guard's rate, and
/// gets back within about as long.
pub const SETTLE_FACTOR: f64 = 100.0;

/// Most guards [`Solver::step`] scans on the stack (a grain has 2 or 3; more take the scratch).
const FAST_GUARDS: usize = 4;

/// Relative distance to `t_end` below which it counts as reached (about 45 ulp).
pub const END_ROUNDOFF: f64 = 1e-14;

/// −1, 0 or +1.
#[inline]
fn sign0(g: f64) -> f64 {
    if g > 0.0 {
        1.0
    } else if g < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// One guard's filter and memory.
#[derive(Debug, Clone, Copy)]
struct Guard {
    dir: Direction,
    /// Last non-zero sign (−1, +1; 0: undecided since the last start/reset). Exact as `f64`.
    sign: i8,
    /// In its grace interval after a start or reset (see [`SETTLE_FACTOR`]).
    settling: bool,
}

#[derive(Clone, Copy)]
enum Buf {
    Hi,
    Mid,
}
