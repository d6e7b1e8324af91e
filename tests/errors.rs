//! Typed integration errors carry the data to act on (issue 2).

use saltation::integrators::catalogue::{ExponentialDecay, LinearDragProjectile};
use saltation::integrators::{
    Dopri5, Dopri5Options, IntegrationError, Rk4, Solver, SolverOptions, StormerVerlet, System,
    Tolerance,
};

/// `y' = y²`, `y(0) = 1`: exact `1/(1 − t)`, blowing up at `t = 1`.
struct BlowUp;
impl System for BlowUp {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, _t: f64, y: &[f64], d: &mut [f64]) {
        d[0] = y[0] * y[0];
    }
}

#[test]
fn dopri5_reports_step_size_too_small_at_a_singularity() {
    let mut s = Solver::new(
        BlowUp,
        Dopri5::new(Dopri5Options::with_rtol(1e-8)),
        0.0,
        &[1.0],
        2.0,
        SolverOptions::default(),
    )
    .unwrap();
    match s.solve_until(|_| {}) {
        Err(IntegrationError::StepSizeTooSmall { t, h, .. }) => {
            // The numerical singularity lies within about rtol of the exact one.
            assert!((t - 1.0).abs() < 1e-6, "t = {t}");
            assert!(h < 1e-12);
        }
        other => panic!("expected StepSizeTooSmall near t = 1, got {other:?}"),
    }
}

/// RK4 on `y' = −10⁶ y` with `dt = 0.1`, far above its stability limit `2.785/10⁶`: the
/// iterate grows by |R(−10⁵)| ≈ 4·10¹⁸ a step and overflows; the error names the component.
#[test]
fn rk4_above_its_stability_limit_fails_with_non_finite_state() {
    let mut s = Solver::new(
        ExponentialDecay { lambda: 1e6 },
        Rk4::new(0.1),
        0.0,
        &[1.0],
        10.0,
        SolverOptions::default(),
    )
    .unwrap();
    match s.solve_until(|_| {}) {
        Err(IntegrationError::NonFinite {
            t,
            component: 0,
            value,
        }) => {
            assert!(t > 0.0 && t < 10.0);
            assert!(!value.is_finite());
            let msg = IntegrationError::NonFinite {
                t,
                component: 0,
                value,
            }
            .to_string();
            assert!(msg.contains("reduce dt"), "{msg}");
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
}

/// Verlet's implicit half kick on a linear drag with `h·k/2 = 50 > 1` cannot converge by
/// fixed-point iteration: a clear error, not garbage.
#[test]
fn verlet_above_the_drag_limit_fails_with_no_convergence() {
    let p = LinearDragProjectile { g: 9.81, k: 1e4 };
    let mut s = Solver::new(
        p,
        StormerVerlet::with_dt(0.01),
        0.0,
        &[0.0, 0.0, 1.0, 1.0],
        1.0,
        SolverOptions::default(),
    )
    .unwrap();
    match s.solve_until(|_| {}) {
        // The first half kick fails: at the end of the first step, t = dt.
        Err(IntegrationError::NoConvergence { t, iterations: 50 }) => {
            assert!((t - 0.01).abs() < 1e-15, "t = {t}")
        }
        other => panic!("expected NoConvergence after 50 iterations, got {other:?}"),
    }
}

/// An adaptive method stops when the budget is spent: exactly `max_steps` attempts.
#[test]
fn step_budget_is_enforced() {
    let opts = SolverOptions {
        max_steps: 10,
        ..SolverOptions::default()
    };
    let mut s = Solver::new(
        ExponentialDecay { lambda: 1.0 },
        Dopri5::new(Dopri5Options::with_rtol(1e-12)),
        0.0,
        &[1.0],
        100.0,
        opts,
    )
    .unwrap();
    match s.solve_until(|_| {}) {
        Err(IntegrationError::StepBudgetExhausted { t, steps: 10 }) => {
            let c = s.counters();
            assert_eq!(c.steps_accepted + c.steps_rejected, 10);
            // It stopped where the accepted steps got to, far short of t_end.
            assert_eq!(t, s.t());
            assert!(t > 0.0 && t < 100.0, "t = {t}");
        }
        other => panic!("expected StepBudgetExhausted, got {other:?}"),
    }
}

/// A fixed step is refused before any step when reaching `t_end` needs more steps than the
/// budget: 1 s at dt = 0.01 s is 100 steps, the budget 10.
#[test]
fn fixed_step_beyond_the_budget_is_refused_up_front() {
    let opts = SolverOptions {
        max_steps: 10,
        ..SolverOptions::default()
    };
    let mut s = Solver::new(
        ExponentialDecay { lambda: 1.0 },
        Rk4::new(0.01),
        0.0,
        &[1.0],
        1.0,
        opts,
    )
    .unwrap();
    match s.solve_until(|_| {}) {
        Err(IntegrationError::StepBudgetInsufficient {
            t,
            t_end,
            dt,
            needed,
            left,
        }) => {
            assert_eq!((t, t_end, dt, left), (0.0, 1.0, 0.01, 10));
            assert!((needed - 100.0).abs() < 1e-9, "needed = {needed}");
            assert_eq!(s.counters().steps_accepted, 0);
        }
        other => panic!("expected StepBudgetInsufficient, got {other:?}"),
    }
    let mut v = Solver::new(
        LinearDragProjectile { g: 9.81, k: 1.0 },
        StormerVerlet::with_dt(0.01),
        0.0,
        &[0.0, 0.0, 1.0, 1.0],
        1.0,
        opts,
    )
    .unwrap();
    assert!(matches!(
        v.solve_until(|_| {}),
        Err(IntegrationError::StepBudgetInsufficient { left: 10, .. })
    ));
    // Exactly at the budget (10 steps of 0.1 s) it runs to the end.
    let mut ok = Solver::new(
        ExponentialDecay { lambda: 1.0 },
        Rk4::new(0.1),
        0.0,
        &[1.0],
        1.0,
        opts,
    )
    .unwrap();
    ok.solve_until(|_| {}).unwrap();
    assert_eq!(ok.counters().steps_accepted, 10);
}

#[test]
fn invalid_settings_are_named() {
    let decay = ExponentialDecay { lambda: 1.0 };
    let field = |r: Result<_, IntegrationError>| match r {
        Err(IntegrationError::InvalidSetting { field, .. }) => field,
        Err(e) => panic!("unexpected {e}"),
        Ok(_) => panic!("accepted"),
    };
    let o = SolverOptions::default();
    assert_eq!(
        field(Solver::new(decay, Rk4::new(0.0), 0.0, &[1.0], 1.0, o).map(|_| ())),
        "dt"
    );
    assert_eq!(
        field(Solver::new(decay, Rk4::new(f64::NAN), 0.0, &[1.0], 1.0, o).map(|_| ())),
        "dt"
    );
    assert_eq!(
        field(Solver::new(decay, Rk4::new(0.1), 1.0, &[1.0], 0.0, o).map(|_| ())),
        "t_end"
    );
    assert_eq!(
        field(
            Solver::new(
                decay,
                Dopri5::new(Dopri5Options::with_tolerances(-1.0, 1e-9)),
                0.0,
                &[1.0],
                1.0,
                o
            )
            .map(|_| ())
        ),
        "rtol"
    );
    let per = Dopri5Options {
        atol: Tolerance::PerComponent(vec![1e-9, 1e-9]),
        ..Dopri5Options::default()
    };
    assert_eq!(
        field(Solver::new(decay, Dopri5::new(per), 0.0, &[1.0], 1.0, o).map(|_| ())),
        "atol"
    );
    let zero = Dopri5Options::with_tolerances(0.0, 0.0);
    assert_eq!(
        field(Solver::new(decay, Dopri5::new(zero), 0.0, &[1.0], 1.0, o).map(|_| ())),
        "rtol/atol"
    );
    match Solver::new(decay, Rk4::new(0.1), 0.0, &[f64::NAN], 1.0, o) {
        Err(IntegrationError::NonFinite { component: 0, .. }) => {}
        _ => panic!("a NaN initial state must be refused"),
    }
}

/// A per-component tolerance is honoured: a tight atol on one component only.
#[test]
fn per_component_tolerances_are_accepted() {
    let p = LinearDragProjectile { g: 9.81, k: 2.0 };
    let opts = Dopri5Options {
        rtol: Tolerance::PerComponent(vec![1e-10, 1e-4, 1e-4, 1e-4]),
        atol: Tolerance::Scalar(1e-12),
        ..Dopri5Options::default()
    };
    let y0 = [0.0, 0.0, 3.0, 5.0];
    let mut s = Solver::new(
        p,
        Dopri5::new(opts),
        0.0,
        &y0,
        1.0,
        SolverOptions::default(),
    )
    .unwrap();
    s.solve_until(|_| {}).unwrap();
    let exact = p.exact(y0, 1.0);
    let err: Vec<f64> = (0..4).map(|i| (s.y()[i] - exact[i]).abs()).collect();
    // Component 0 at rtol 1e-10, the others at 1e-4: each within its own tolerance times
    // the scale of its component (|y| ≤ 5 here) over the unit interval.
    assert!(err[0] < 1e-8, "x: {}", err[0]);
    for i in 1..4 {
        assert!(err[i] < 1e-3, "component {i}: {}", err[i]);
    }
    // The tight component is really tighter: a loose-only run misses it by more.
    let loose = Dopri5Options {
        rtol: Tolerance::Scalar(1e-4),
        atol: Tolerance::Scalar(1e-12),
        ..Dopri5Options::default()
    };
    let mut l = Solver::new(
        p,
        Dopri5::new(loose),
        0.0,
        &y0,
        1.0,
        SolverOptions::default(),
    )
    .unwrap();
    l.solve_until(|_| {}).unwrap();
    assert!((l.y()[0] - exact[0]).abs() > 10.0 * err[0]);
}
