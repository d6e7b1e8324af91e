//! `bench-problem` cannot run forever (issue 10, "Hangs"): settings outside the documented
//! ranges of `saltation::studies::canonical` are refused with the option named, and behind the ranges
//! the step budget ends any solve with bounded work.

use std::process::Command;

use saltation::integrators::{IntegrationError, Method};
use saltation::studies::canonical::{
    self, BenchError, Problem, RangeError, ATOL_RANGE, DT_RANGE, MAX_STEPS, RTOL_RANGE,
};

fn bench(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_saltation"))
        .arg("bench-problem")
        .args(args)
        .output()
        .unwrap()
}

/// Through the binary: exit 1, one line naming the option, its value and the range.
#[test]
fn cli_refuses_out_of_range_settings() {
    for (args, option, range) in [
        (
            &["--problem", "hop", "--integrator", "rk4", "--dt", "1e-300"][..],
            "--dt = 1e-300",
            "[1e-7, 0.1]",
        ),
        (
            &["--problem", "hop", "--integrator", "verlet", "--dt", "1"][..],
            "--dt = 1:",
            "[1e-7, 0.1]",
        ),
        (
            &[
                "--problem",
                "hop",
                "--integrator",
                "dopri5",
                "--rtol",
                "1e-300",
            ][..],
            "--rtol = 1e-300",
            "[1e-14, 0.1]",
        ),
        (
            &[
                "--problem",
                "flight",
                "--integrator",
                "dopri5",
                "--rtol",
                "1e-6",
                "--atol",
                "10",
            ][..],
            "--atol = 10:",
            "[1e-100, 1]",
        ),
    ] {
        let out = bench(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(out.stdout.is_empty(), "{args:?} printed a result");
        assert!(
            err.contains(option) && err.contains(range),
            "{args:?}: {err}"
        );
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    }
}

/// The ranges' ends are accepted and solve (the hop lands): no in-range setting is refused.
#[test]
fn range_ends_are_accepted() {
    // The hop lands at 0.45558121 s (Dopri5 at rtol 1e-6 gives 0.4555812070, at 1e-12
    // 0.4555812098: `saltation bench-problem --problem hop --integrator dopri5 --rtol R`). RK4 at dt = 0.01 s and the tightest tolerances stay
    // close to it; the loosest tolerances (rtol 0.1, atol 1: 4 accepted steps) still land, at
    // 0.567 s, within 25 %.
    for (m, tol) in [
        (
            Method::Rk4 {
                dt: DT_RANGE.1 / 10.0,
            },
            1e-4,
        ),
        (
            Method::Dopri5 {
                rtol: RTOL_RANGE.0,
                atol: ATOL_RANGE.0,
            },
            1e-8,
        ),
        (
            Method::Dopri5 {
                rtol: RTOL_RANGE.1,
                atol: ATOL_RANGE.1,
            },
            0.12,
        ),
    ] {
        let h = canonical::solve(Problem::Hop, m).unwrap_or_else(|e| panic!("{m:?}: {e}"));
        let t = h.event_time.unwrap();
        assert!((t - 0.455_581_21).abs() < tol, "{m:?}: {t}");
    }
    // The finest dt against the budget: the landing horizon at dt = 1e-7 is within MAX_STEPS.
    assert!(canonical::HOP_HORIZON / DT_RANGE.0 <= MAX_STEPS as f64);
}

/// Through the library: the range error names the option.
#[test]
fn library_refuses_out_of_range_settings() {
    match canonical::solve(Problem::Hop, Method::Rk4 { dt: 1e-300 }) {
        Err(BenchError::Range(RangeError {
            option: "dt",
            value,
            ..
        })) => {
            assert_eq!(value, 1e-300)
        }
        other => panic!("expected a dt range error, got {other:?}"),
    }
    match canonical::solve(
        Problem::Hop,
        Method::Dopri5 {
            rtol: 1e-300,
            atol: 1e-303,
        },
    ) {
        Err(BenchError::Range(RangeError { option: "rtol", .. })) => {}
        other => panic!("expected an rtol range error, got {other:?}"),
    }
    match canonical::solve(
        Problem::Flight,
        Method::Dopri5 {
            rtol: 1e-6,
            atol: f64::NAN,
        },
    ) {
        Err(BenchError::Range(RangeError { option: "atol", .. })) => {}
        other => panic!("expected an atol range error, got {other:?}"),
    }
}

/// Behind the ranges, the budget: RK4 at dt = 1e-300 is refused before its first step (the
/// 10 s horizon needs 10³⁰¹ steps, more than MAX_STEPS), with no work done.
#[test]
fn budget_refuses_a_fixed_step_it_cannot_finish() {
    match canonical::solve_with_budget(Problem::Hop, Method::Rk4 { dt: 1e-300 }, MAX_STEPS) {
        Err(IntegrationError::StepBudgetInsufficient {
            t, needed, left, ..
        }) => {
            assert_eq!(t, 0.0);
            assert!((needed - 1e301).abs() < 1e287, "needed = {needed:e}");
            assert_eq!(left, MAX_STEPS);
        }
        other => panic!("expected StepBudgetInsufficient, got {other:?}"),
    }
}

/// Dopri5 at rtol = 1e-300 takes steps of ~1e-60 s (the error per step must be below
/// 1e-302 of the state): the budget ends it after exactly that many attempts, at a time far
/// before the landing.
#[test]
fn budget_ends_an_adaptive_solve_that_does_not_advance() {
    let budget = 20_000;
    match canonical::solve_with_budget(
        Problem::Hop,
        Method::Dopri5 {
            rtol: 1e-300,
            atol: 1e-303,
        },
        budget,
    ) {
        Err(IntegrationError::StepBudgetExhausted { t, steps }) => {
            assert_eq!(steps, budget);
            assert!(t < 1e-6, "t = {t:e}");
        }
        other => panic!("expected StepBudgetExhausted, got {other:?}"),
    }
}
