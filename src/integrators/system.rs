//! The state-space interface every integrator works on.
//!
//! A [`System`] is a first-order ODE `y' = f(t, y)` written in place on slices, plus optional
//! events: guard functions `g_k(t, y)` whose sign changes mark discrete happenings (a grain
//! touching the bed, an apex) and a reset map that replaces the state when they fire.
//! [`SecondOrder`] adds the structure `q'' = a(t, q, q')` that Störmer–Verlet needs.

/// Which sign changes of a guard count as an event.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// From `g > 0` to `g ≤ 0` (e.g. a falling grain reaching the bed).
    Falling,
    /// From `g < 0` to `g ≥ 0`.
    Rising,
    /// Either of the above.
    Both,
}

impl Direction {
    /// Whether a guard that was last seen with sign `s_start` (−1, 0 or +1) and now has the
    /// value `g_end` has crossed in a direction this filter accepts, and if so in which.
    ///
    /// Both ends must be strictly signed: a guard exactly at zero is *undecided*. The driver
    /// keeps each guard's last non-zero sign, so a guard that lands on zero at a step end and
    /// goes on fires in the next step (located at the zero), one that touches zero and turns
    /// back never fires, and one that is zero at `t0` or right after a reset takes the side it
    /// leaves to without firing (the re-detection policy of `docs/model.md`).
    #[inline]
    pub fn crossing(self, s_start: f64, g_end: f64) -> Option<Direction> {
        let falling = s_start > 0.0 && g_end < 0.0;
        let rising = s_start < 0.0 && g_end > 0.0;
        match self {
            Direction::Falling if falling => Some(Direction::Falling),
            Direction::Rising if rising => Some(Direction::Rising),
            Direction::Both if falling => Some(Direction::Falling),
            Direction::Both if rising => Some(Direction::Rising),
            _ => None,
        }
    }
}

/// One guard that fired: its index and the direction it actually crossed in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct FiredEvent {
    /// Index `k` of the guard `g_k`.
    pub index: usize,
    /// [`Direction::Falling`] or [`Direction::Rising`] (never `Both`).
    pub direction: Direction,
}

/// What the system's reset map did with the state at an event.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ResetAction {
    /// The state was replaced (or may have been): cut the step at the event and restart the
    /// method there (FSAL derivative recomputed). Counts towards the Zeno guard.
    Restart,
    /// The event is only observed (e.g. an apex): the state is unchanged, the step is not cut,
    /// integration goes on from where it was. Changes the system makes to `y` are ignored.
    Observe,
    /// Stop integrating at the event, with the state the reset map left.
    Stop,
}

/// What to do when the Zeno guard trips (more state-changing events in a time window than the
/// bound allows).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ZenoAction {
    /// Stop integrating at the current event (the solver reports [`crate::integrators::StepOutcome::Stopped`]).
    Stop,
    /// Fail with [`crate::integrators::IntegrationError::Zeno`].
    Error,
    /// The system switched mode (it changed `y` and/or its own parameters): restart there and
    /// clear the guard's history.
    SwitchMode,
}

/// A first-order system `y' = f(t, y)` with optional events.
///
/// Only [`System::dim`] and [`System::rhs`] are required. `rhs` takes `&self`: a right-hand
/// side is a pure function of `(t, y)`; anything stateful (random draws, counters, mode
/// switches) belongs in [`System::reset`] or [`System::on_zeno`], which take `&mut self`.
pub trait System {
    /// Length of the state vector `y`.
    fn dim(&self) -> usize;

    /// Writes `f(t, y)` into `dydt`. Must not allocate: it is called in the innermost loop.
    fn rhs(&self, t: f64, y: &[f64], dydt: &mut [f64]);

    /// Number of guard functions (default 0: no events).
    fn n_events(&self) -> usize {
        0
    }

    /// The direction filter of guard `k` (default [`Direction::Both`]).
    fn event_direction(&self, _k: usize) -> Direction {
        Direction::Both
    }

    /// Writes all guard values `g_k(t, y)` into `g` (length [`System::n_events`]).
    fn guards(&self, _t: f64, _y: &[f64], _g: &mut [f64]) {}

    /// Whether [`System::hidden_crossing`] can find anything (default `false`: the driver never
    /// calls it, and a system without hidden crossings pays nothing). Asked on every step:
    /// it must be cheap (a flag).
    fn may_hide_crossings(&self) -> bool {
        false
    }

    /// A crossing that the guard values at the ends of `[t0, t1]` do not show: a guard that
    /// crosses in its direction and comes back inside the interval (a fast grain grazing a
    /// bed grain's crest within one step, both ends clear of it). Given the step's continuous
    /// output `dense(t, y)` on `[t0, t1]`, returns the earliest time found inside at which
    /// some guard is across (strictly on the other side of zero from where it started); the
    /// driver then locates the crossing on `[t0, t]` as any other. `None`: nothing found.
    /// Called on every step of a solver whose system says [`System::may_hide_crossings`],
    /// after the end-point check finds no crossing, and on every sub-interval that the
    /// driver scans; must not allocate.
    fn hidden_crossing(
        &self,
        _t0: f64,
        _t1: f64,
        _dense: &mut dyn FnMut(f64, &mut [f64]),
    ) -> Option<f64> {
        None
    }

    /// The reset map, called once per event with every guard that fired within the time
    /// tolerance, sorted by index (the order in which they are to be applied). `y` holds the
    /// state at the event on entry; the system may replace it.
    fn reset(&mut self, _t: f64, _y: &mut [f64], _fired: &[FiredEvent]) -> ResetAction {
        ResetAction::Restart
    }

    /// Called when the Zeno guard trips at time `t` with state `y` (after the reset that
    /// tripped it). The default is to fail.
    fn on_zeno(&mut self, _t: f64, _y: &mut [f64]) -> ZenoAction {
        ZenoAction::Error
    }

    /// Whether `f` does not depend on `t` (default `false`). A method that needs `∂f/∂t`
    /// (Rosenbrock, [`crate::integrators::Rodas`]) then takes it as zero instead of spending
    /// one RHS evaluation per step on a difference.
    fn is_autonomous(&self) -> bool {
        false
    }

    /// Writes the Jacobian `∂f/∂y` at `(t, y)` into `jac`, row-major `dim × dim`
    /// (`jac[i·dim + j] = ∂f_i/∂y_j`), and returns `true`; must not allocate. The default
    /// writes nothing and returns `false`: the system has no analytic Jacobian, and a method
    /// that needs one ([`crate::integrators::Rodas`]) forms it by forward differences of
    /// [`System::rhs`] (`dim` extra evaluations, counted in
    /// [`crate::integrators::Counters::rhs_evals`]).
    fn jacobian(&self, _t: f64, _y: &[f64], _jac: &mut [f64]) -> bool {
        false
    }
}

/// Second-order structure `q'' = a(t, q, q')` with the state laid out as `y = [q, v]`,
/// `dim = 2 · n_q`. Used by [`crate::integrators::StormerVerlet`]; the system's
/// [`System::rhs`] must agree with it (`dq/dt = v`, `dv/dt = a`).
pub trait SecondOrder: System {
    /// Writes the acceleration `a(t, q, v)` into `a` (each slice of length `dim / 2`).
    fn accel(&self, t: f64, q: &[f64], v: &[f64], a: &mut [f64]);
}
