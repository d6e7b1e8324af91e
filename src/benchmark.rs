//! The canonical problems `flight` and `hop` (`docs/model.md` §2) solved by any of
//! the integrators, with work counters and optional in-process timing. Backs the
//! `saltation bench-problem` command, the tests and the criterion benches.

use std::time::Instant;

use crate::integrators::{
    Dopri5, Dopri5Options, IntegrationError, Integrator, Rk4, Solver, SolverOptions, StepOutcome,
    StormerVerlet, VerletOptions,
};
use crate::physics::reference::{Ref2002, Ref2002Params};

/// End time of the `flight` problem (s).
pub const FLIGHT_T_END: f64 = 0.25;
/// Safety horizon of the `hop` problem (s): a hop that has not landed by then is an error.
pub const HOP_HORIZON: f64 = 10.0;
/// Default fixed step of RK4 and Verlet (s).
pub const DEFAULT_DT: f64 = 1e-4;
/// Default relative tolerance of Dopri5.
pub const DEFAULT_RTOL: f64 = 1e-6;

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

/// Which integrator, with its settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MethodChoice {
    /// Fixed-step RK4 with step `dt` (s).
    Rk4 { dt: f64 },
    /// Adaptive Dopri5 with scalar tolerances.
    Dopri5 { rtol: f64, atol: f64 },
    /// Störmer–Verlet with step `dt` (s).
    Verlet { dt: f64 },
}

impl MethodChoice {
    /// The name used on the command line and in JSON.
    pub fn name(&self) -> &'static str {
        match self {
            MethodChoice::Rk4 { .. } => "rk4",
            MethodChoice::Dopri5 { .. } => "dopri5",
            MethodChoice::Verlet { .. } => "verlet",
        }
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

/// Solves `problem` once with the chosen method.
pub fn solve(problem: Problem, method: MethodChoice) -> Result<BenchOutput, IntegrationError> {
    match method {
        MethodChoice::Rk4 { dt } => solve_with(problem, method, Rk4::new(dt)),
        MethodChoice::Dopri5 { rtol, atol } => solve_with(
            problem,
            method,
            Dopri5::new(Dopri5Options::with_tolerances(rtol, atol)),
        ),
        MethodChoice::Verlet { dt } => {
            solve_with(problem, method, StormerVerlet::new(VerletOptions::new(dt)))
        }
    }
}

/// Solves `problem` `repeat` times (≥ 1) in-process and adds `seconds_per_solve`, the median
/// of the per-solve times of up to 11 batches.
pub fn solve_timed(
    problem: Problem,
    method: MethodChoice,
    repeat: usize,
) -> Result<BenchOutput, IntegrationError> {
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
    choice: MethodChoice,
    method: I,
) -> Result<BenchOutput, IntegrationError> {
    let model = problem.model();
    let y0 = problem.initial_state(&model);
    let t_end = match problem {
        Problem::Flight => FLIGHT_T_END,
        Problem::Hop => HOP_HORIZON,
    };
    let mut solver = Solver::new(model, method, 0.0, &y0, t_end, SolverOptions::default())?;
    let end = solver.solve_until(|_| {})?;
    let c = solver.counters();
    let y = solver.y();
    let state = [y[0], y[1], y[2], y[3]];
    let (rtol, atol, dt) = match choice {
        MethodChoice::Rk4 { dt } | MethodChoice::Verlet { dt } => (None, None, Some(dt)),
        MethodChoice::Dopri5 { rtol, atol } => (Some(rtol), Some(atol), None),
    };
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
