//! The canonical problems `flight` and `hop` (`docs/model.md` §2) solved by any of
//! the integrators, with work counters and optional in-process timing. Backs the
//! `saltation bench-problem` command, the tests and the criterion benches.

use std::time::Instant;

use crate::integrators::{
    Dop853, Dop853Options, IntegrationError, Integrator, Method, MethodVisitor, Solver,
    SolverOptions, StepOutcome,
};
use crate::physics::reference::{Ref2002, Ref2002Params};

/// End time of the `flight` problem (s).
pub const FLIGHT_T_END: f64 = 0.25;
/// Safety horizon of the `hop` problem (s): a hop that has not landed by then is an error.
pub const HOP_HORIZON: f64 = 10.0;
/// Default fixed step of RK4 and Verlet (s): the crate's one default,
/// [`crate::integrators::DEFAULT_DT`].
pub const DEFAULT_DT: f64 = crate::integrators::DEFAULT_DT;
/// Default relative tolerance of the adaptive methods: the crate's one default,
/// [`crate::integrators::DEFAULT_RTOL`].
pub const DEFAULT_RTOL: f64 = crate::integrators::DEFAULT_RTOL;

/// Allowed fixed step `dt` of RK4 and Verlet (s). Below 1e-7 s the steps add nothing: RK4's
/// error at dt = 1e-5 s is already at roundoff (docs/model.md §2 convergence study), and the
/// hop (it lands at 0.456 s) then takes 4.6·10⁶ steps; above 0.1 s a step spans the whole flight. (`dt =
/// 1e-300` ran for minutes.)
pub const DT_RANGE: (f64, f64) = (1e-7, 0.1);
/// Allowed relative tolerance of Dopri5: 1e-14 is about 45 ulp, the tightest a double can
/// honour; above 0.1 the error control means nothing. (`rtol = 1e-300` ran for minutes.)
pub const RTOL_RANGE: (f64, f64) = (1e-14, 0.1);
/// Allowed absolute tolerance of Dopri5 (m, m/s): from 1e-100 (in effect pure relative
/// control: the states of both problems are of order 0.01–1) to 1. Below about 1e-154 the
/// squared scaled norms of Hairer's initial-step heuristic overflow for a component that
/// starts at 0 (x): atol = 1e-300 failed with h = 0 at t = 0.
pub const ATOL_RANGE: (f64, f64) = (1e-100, 1.0);
/// Step budget of one canonical solve: twice what the finest allowed dt (1e-7 s) needs to
/// reach the hop's 10 s landing horizon (10⁸ steps), so no in-range setting is refused; the
/// hop itself lands at 0.456 s. A fixed step is refused up front when the horizon needs more
/// (`IntegrationError::StepBudgetInsufficient`), an adaptive solve stops when it is spent.
pub const MAX_STEPS: u64 = 200_000_000;

/// A setting of [`solve`] outside its documented range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "--{option} = {}: must be in [{}, {}] ({why})",
    crate::scene::num(*value),
    crate::scene::num(*lo),
    crate::scene::num(*hi)
)]
pub struct RangeError {
    /// `dt`, `rtol` or `atol` (the command-line option).
    pub option: &'static str,
    /// The value given.
    pub value: f64,
    /// Smallest allowed value.
    pub lo: f64,
    /// Largest allowed value.
    pub hi: f64,
    /// Where the range comes from.
    pub why: &'static str,
}

/// Checks a method's settings against [`DT_RANGE`], [`RTOL_RANGE`] and [`ATOL_RANGE`].
pub fn check(method: &Method) -> Result<(), RangeError> {
    {
        let check = |option, value: f64, (lo, hi): (f64, f64), why| {
            if value.is_finite() && value >= lo && value <= hi {
                Ok(())
            } else {
                Err(RangeError {
                    option,
                    value,
                    lo,
                    hi,
                    why,
                })
            }
        };
        if let Some(dt) = method.fixed_step() {
            check(
                "dt",
                dt,
                DT_RANGE,
                "fixed step in seconds; smaller steps only add roundoff and time",
            )?;
        }
        if let Some((rtol, atol)) = method.tolerances() {
            check(
                "rtol",
                rtol,
                RTOL_RANGE,
                "1e-14 is about 45 ulp, the tightest a double honours",
            )?;
            check("atol", atol, ATOL_RANGE, "absolute tolerance of the state")?;
        }
        Ok(())
    }
}

/// Why a canonical solve failed: a setting out of range, or the integration itself.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BenchError {
    /// A setting outside its documented range (nothing was computed).
    #[error(transparent)]
    Range(#[from] RangeError),
    /// The integration failed (e.g. the step budget [`MAX_STEPS`] ran out).
    #[error(transparent)]
    Integration(#[from] IntegrationError),
}

/// Which canonical problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Problem {
    /// `y0 = [0, 0.012, 0.10, 0.10]`, `t ∈ [0, 0.25]` s, no bed; the state at `t = 0.25`.
    Flight,
    /// `y0 = [0, Δ + D/2, 0.15, 0.10]` until the first downward crossing of `z = Δ + D/2`.
    Hop,
}

impl Problem {
    /// Initial state `[x, z, u, w]`.
    pub fn initial_state(self, model: &Ref2002) -> [f64; 4] {
        match self {
            Problem::Flight => [0.0, 0.012, 0.10, 0.10],
            Problem::Hop => [0.0, model.takeoff_height(), 0.15, 0.10],
        }
    }
    /// The model with the events this problem needs.
    pub fn model(self) -> Ref2002 {
        Ref2002::new(Ref2002Params::default(), self == Problem::Hop)
    }
}

/// The result of one canonical solve, as printed by `bench-problem --json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BenchOutput {
    /// `flight` or `hop`.
    pub problem: Problem,
    /// `rk4`, `dopri5` or `verlet`.
    pub integrator: &'static str,
    /// Relative tolerance (Dopri5) or null.
    pub rtol: Option<f64>,
    /// Absolute tolerance (Dopri5) or null.
    pub atol: Option<f64>,
    /// Fixed step (RK4, Verlet) or null.
    pub dt: Option<f64>,
    /// End time (flight) or null.
    pub t_end: Option<f64>,
    /// Landing time (hop) or null.
    pub event_time: Option<f64>,
    /// `[x, z, u, w]` at `t_end` (flight) or at the landing (hop).
    pub state: [f64; 4],
    /// Largest height of the grain centre in the flight, located as the event `w = 0` (hop).
    pub apex_z: Option<f64>,
    /// Right-hand-side evaluations of one solve.
    pub rhs_evals: u64,
    /// Accepted steps of one solve.
    pub steps_accepted: u64,
    /// Rejected steps of one solve.
    pub steps_rejected: u64,
    /// Median wall time of one solve over batches (present only with `--repeat`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seconds_per_solve: Option<f64>,
}

/// Solves `problem` once with the chosen method, after checking its settings
/// ([`check`]), within the step budget [`MAX_STEPS`].
pub fn solve(problem: Problem, method: Method) -> Result<BenchOutput, BenchError> {
    check(&method)?;
    solve_checked(problem, method, MAX_STEPS).map_err(BenchError::from)
}

/// [`solve`] without the range check and with a given step budget: for library users who
/// explore outside the ranges; the budget still bounds the work.
pub fn solve_with_budget(
    problem: Problem,
    method: Method,
    max_steps: u64,
) -> Result<BenchOutput, IntegrationError> {
    solve_checked(problem, method, max_steps)
}

fn solve_checked(
    problem: Problem,
    method: Method,
    max_steps: u64,
) -> Result<BenchOutput, IntegrationError> {
    /// Solves with the chosen method's type.
    struct Visit {
        problem: Problem,
        choice: Method,
        max_steps: u64,
    }
    impl MethodVisitor<Ref2002> for Visit {
        type Output = Result<BenchOutput, IntegrationError>;
        fn visit<I: Integrator<Ref2002> + Clone + Send>(self, method: I) -> Self::Output {
            solve_with(self.problem, self.choice, method, self.max_steps)
        }
    }
    let visit = Visit {
        problem,
        choice: method,
        max_steps,
    };
    match method {
        // The canonical solves read the continuous output only where a guard changes sign
        // (the hop's apex and landing; the flight has no events): DOP853 computes its three
        // dense-output stages only on those steps, as SciPy's `solve_ivp` does for events
        // (docs/model.md §1.6). Same steps, same events, three evaluations fewer per step.
        Method::Dop853 { rtol, atol } => visit.visit(Dop853::new(Dop853Options {
            dense_on_crossings: true,
            ..Dop853Options::with_tolerances(rtol, atol)
        })),
        _ => method.visit(visit),
    }
}

/// Solves `problem` `repeat` times (≥ 1) in-process and adds `seconds_per_solve`, the median
/// of the per-solve times of up to 11 batches.
pub fn solve_timed(
    problem: Problem,
    method: Method,
    repeat: usize,
) -> Result<BenchOutput, BenchError> {
    let repeat = repeat.max(1);
    let mut out = solve(problem, method)?;
    let batches = repeat.min(11);
    let mut per_solve = Vec::with_capacity(batches);
    for b in 0..batches {
        let n = repeat / batches + usize::from(b < repeat % batches);
        let start = Instant::now();
        for _ in 0..n {
            std::hint::black_box(solve(problem, method)?);
        }
        per_solve.push(start.elapsed().as_secs_f64() / n as f64);
    }
    per_solve.sort_by(f64::total_cmp);
    out.seconds_per_solve = Some(per_solve[per_solve.len() / 2]);
    Ok(out)
}

fn solve_with<I: Integrator<Ref2002>>(
    problem: Problem,
    choice: Method,
    method: I,
    max_steps: u64,
) -> Result<BenchOutput, IntegrationError> {
    let model = problem.model();
    let y0 = problem.initial_state(&model);
    let t_end = match problem {
        Problem::Flight => FLIGHT_T_END,
        Problem::Hop => HOP_HORIZON,
    };
    let opts = SolverOptions {
        max_steps,
        ..SolverOptions::default()
    };
    let mut solver = Solver::new(model, method, 0.0, &y0, t_end, opts)?;
    let end = solver.solve_until(|_| {})?;
    let c = solver.counters();
    let y = solver.y();
    let state = [y[0], y[1], y[2], y[3]];
    let (rtol, atol) = choice.tolerances().unzip();
    let dt = choice.fixed_step();
    let (t_end_out, event_time, apex_z) = match problem {
        Problem::Flight => (Some(solver.t()), None, None),
        Problem::Hop => {
            if end != StepOutcome::Stopped {
                return Err(IntegrationError::InvalidSetting {
                    field: "problem",
                    value: "hop".into(),
                    reason: "the grain did not land within the 10 s horizon",
                });
            }
            (None, Some(solver.t()), Some(solver.system().apex_z))
        }
    };
    Ok(BenchOutput {
        problem,
        integrator: choice.name(),
        rtol,
        atol,
        dt,
        t_end: t_end_out,
        event_time,
        state,
        apex_z,
        rhs_evals: c.rhs_evals,
        steps_accepted: c.steps_accepted,
        steps_rejected: c.steps_rejected,
        seconds_per_solve: None,
    })
}
