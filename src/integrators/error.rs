//! Typed errors and work counters of the integrators.

/// Why an integration could not go on. Every variant carries the data needed to act on it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum IntegrationError {
    /// The adaptive controller asked for a step below `h_min` (or below what `t` can resolve).
    #[error(
        "step size too small at t = {t:e} s: h = {h:e} s (h_min = {h_min:e} s); \
         the problem may be stiff or discontinuous there — loosen rtol/atol or lower h_min"
    )]
    StepSizeTooSmall {
        /// Time reached (s).
        t: f64,
        /// The step the controller asked for (s).
        h: f64,
        /// The smallest step allowed (s).
        h_min: f64,
    },

    /// More steps (accepted + rejected) than the budget allows.
    #[error(
        "step budget exhausted at t = {t:e} s after {steps} steps; raise max_steps or \
         shorten the run"
    )]
    StepBudgetExhausted {
        /// Time reached (s).
        t: f64,
        /// Steps taken (accepted + rejected).
        steps: u64,
    },

    /// A fixed-step method would need more steps to reach `t_end` than the step budget has
    /// left: refused before any of them is taken (a `dt` of 1e-300 would otherwise run until
    /// the budget is spent, minutes for the default budget of 10⁸).
    #[error(
        "step budget too small: reaching t_end = {t_end:e} s from t = {t:e} s with dt = {dt:e} s \
         takes {needed:e} steps, {left} left of the budget; raise dt or max_steps, or shorten \
         the run"
    )]
    StepBudgetInsufficient {
        /// Current time (s).
        t: f64,
        /// End time asked for (s).
        t_end: f64,
        /// The fixed step (s).
        dt: f64,
        /// Steps needed to reach `t_end`.
        needed: f64,
        /// Steps left of the budget.
        left: u64,
    },

    /// A component of the state became NaN or infinite: after a fixed step, at a (re)start, or
    /// at an adaptive method's attempts while its step size shrank to nothing (the right-hand
    /// side is not finite there at any step: the component is the attempt's state's, or its
    /// stages' where the state stayed finite).
    #[error(
        "non-finite state at t = {t:e} s: component {component} = {value}; with a fixed-step \
         method this usually means dt is above the stability limit — reduce dt or use dopri5; \
         with an adaptive one, that the right-hand side is not finite there at any step size"
    )]
    NonFinite {
        /// Time (s).
        t: f64,
        /// Index of the first non-finite component.
        component: usize,
        /// Its value.
        value: f64,
    },

    /// The implicit velocity half kick of Störmer–Verlet did not converge.
    #[error(
        "implicit velocity iteration of verlet did not converge at t = {t:e} s within \
         {iterations} iterations; dt is above the limit (about twice the drag relaxation time) \
         — reduce dt or use dopri5"
    )]
    NoConvergence {
        /// Time (s).
        t: f64,
        /// Iterations taken.
        iterations: u32,
    },

    /// The Zeno guard tripped and the system chose [`crate::integrators::ZenoAction::Error`].
    #[error("Zeno behaviour at t = {t:e} s: {events} state-changing events within {window:e} s")]
    Zeno {
        /// Time (s).
        t: f64,
        /// State-changing events within the window.
        events: usize,
        /// The guard's window (s).
        window: f64,
    },

    /// Invalid solver settings or initial data.
    #[error("invalid solver setting `{field}` = {value}: {reason}")]
    InvalidSetting {
        /// The setting.
        field: &'static str,
        /// Its value, as text.
        value: String,
        /// What is wrong with it.
        reason: &'static str,
    },
}

/// Work done by one solve. All counts are cumulative from the solver's construction.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Counters {
    /// Accepted steps (a step cut back to an event counts once).
    pub steps_accepted: u64,
    /// Rejected step attempts (adaptive methods only).
    pub steps_rejected: u64,
    /// Evaluations of the right-hand side (for Störmer–Verlet: of the acceleration).
    pub rhs_evals: u64,
    /// Calls of [`crate::integrators::System::guards`] (each evaluates all guards).
    pub guard_evals: u64,
    /// Events reported (each reported event counts once, however many guards fired in it).
    pub events: u64,
    /// Accepted steps at which Hairer's stiffness test flagged the problem (Dopri5 and DOP853).
    pub stiffness_flags: u64,
    /// Jacobians `∂f/∂y` formed by the stiff method ([`crate::integrators::Rodas`], one per
    /// step, kept over its rejected attempts), analytic or by forward differences (whose
    /// right-hand side evaluations are counted in `rhs_evals`).
    pub jacobian_evals: u64,
    /// Switches between the non-stiff and the stiff method of
    /// [`crate::integrators::Auto`] (`method = "auto"`), both directions.
    pub method_switches: u64,
}

/// Checks that every component is finite; the first offender is reported.
#[inline]
pub(crate) fn check_finite(t: f64, y: &[f64]) -> Result<(), IntegrationError> {
    match y.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(component) => Err(IntegrationError::NonFinite {
            t,
            component,
            value: y[component],
        }),
    }
}

/// What an adaptive method's shrinking step ends with when its last attempt's error estimate
/// was not finite: [`IntegrationError::NonFinite`] at the attempt's end `t1`, naming the first
/// non-finite component of `rows` (the attempt's state first, then its stages), instead of
/// [`IntegrationError::StepSizeTooSmall`]'s advice to loosen the tolerances, which cannot help
/// a right-hand side that is NaN there (trial 18). `None` for a finite estimate.
#[inline]
pub(crate) fn non_finite_attempt(t1: f64, err: f64, rows: &[&[f64]]) -> Option<IntegrationError> {
    if err.is_finite() {
        return None;
    }
    let (component, value) = rows
        .iter()
        .find_map(|r| r.iter().position(|v| !v.is_finite()).map(|i| (i, r[i])))
        .unwrap_or((0, err));
    Some(IntegrationError::NonFinite {
        t: t1,
        component,
        value,
    })
}
