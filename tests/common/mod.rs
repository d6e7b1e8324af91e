//! Helpers shared by the integration tests.
#![allow(dead_code)]

use saltation::integrators::{Integrator, Solver, SolverOptions, StepOutcome, System};

/// Least-squares slope of `ln(err)` against `ln(h)`.
pub fn loglog_slope(h: &[f64], err: &[f64]) -> f64 {
    assert_eq!(h.len(), err.len());
    let x: Vec<f64> = h.iter().map(|v| v.ln()).collect();
    let y: Vec<f64> = err.iter().map(|v| v.ln()).collect();
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// Integrates from `(0, y0)` to `t_end` with no events and returns the final state.
pub fn integrate<S: System, I: Integrator<S>>(
    sys: S,
    method: I,
    y0: &[f64],
    t_end: f64,
) -> Vec<f64> {
    let mut s = Solver::new(sys, method, 0.0, y0, t_end, SolverOptions::default()).unwrap();
    assert_eq!(s.solve_until(|_| {}).unwrap(), StepOutcome::ReachedEnd);
    assert_eq!(s.t(), t_end, "the last step must land exactly on t_end");
    s.y().to_vec()
}

/// Largest absolute difference between two vectors.
pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Independent high-accuracy reference of the canonical problems: SciPy 1.17.1's DOP853 at
/// rtol 1e-13, atol 1e-16 (`tools/reference_ref2002.py`; its rtol 1e-12 vs 1e-13 difference,
/// 2.4e-13 relative at most, bounds the reference's own error).
pub mod reference {
    /// `flight`: state `[x, z, u, w]` at `t = 0.25` s.
    pub const FLIGHT_STATE: [f64; 4] = [
        0.07511354691344369,
        0.017886871169994184,
        0.3907277769107804,
        -0.02694916163520223,
    ];
    /// `hop`: landing time (s).
    pub const HOP_EVENT_TIME: f64 = 0.4555812097629946;
    /// `hop`: state at the landing.
    pub const HOP_STATE: [f64; 4] = [
        0.1464101600559532,
        0.004200000000000002,
        0.3773270472525803,
        -0.0825692265081362,
    ];
    /// `hop`: apex height of the grain centre (m).
    pub const HOP_APEX_Z: f64 = 0.01386429949882281;
}
