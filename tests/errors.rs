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
        Err(IntegrationError::NonFinite { t, .. }) => assert!((t - 1.0).abs() < 1e-3),
        other => panic!("expected a step-size failure near t = 1, got {other:?}"),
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
        Err(IntegrationError::NoConvergence { t, iterations: 50 }) => {
            assert!((t - 0.01).abs() < 1e-15)
        }
        Err(IntegrationError::NonFinite { .. }) => {}
        other => panic!("expected NoConvergence, got {other:?}"),
    }
}

#[test]
fn step_budget_is_enforced() {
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
        Err(IntegrationError::StepBudgetExhausted { t, steps: 10 }) => {
            assert!((t - 0.1).abs() < 1e-12)
        }
        other => panic!("expected StepBudgetExhausted, got {other:?}"),
    }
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
    assert!((s.y()[0] - exact[0]).abs() < 1e-8);
}
