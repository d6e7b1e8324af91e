//! The canonical problems "flight" and "hop" (force model "ref-2002") against an independent
//! high-accuracy reference (SciPy DOP853, `tests/common/mod.rs`), against the peer crate
//! `ode_solvers`, and through the `saltation bench-problem` command.

mod common;

use common::reference;
use ode_solvers::{Dopri5 as PeerDopri5, OutputType, Rk4 as PeerRk4, Vector4};
use saltation::integrators::Method;
use saltation::integrators::System;
use saltation::physics::reference::{Ref2002, Ref2002Params};
use saltation::studies::canonical::{self, Problem};

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

fn max_rel_state(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    // Relative to each component's magnitude (all four are far from zero here).
    a.iter()
        .zip(b)
        .map(|(x, y)| rel(*x, *y))
        .fold(0.0, f64::max)
}

/// Dopri5 agrees with the reference to about the tolerance requested, across 1e-4..1e-12.
#[test]
fn dopri5_agrees_with_the_reference_to_about_the_tolerance() {
    for rtol in [1e-4, 1e-6, 1e-8, 1e-10, 1e-12] {
        let m = Method::Dopri5 {
            rtol,
            atol: rtol * 1e-3,
        };
        let f = canonical::solve(Problem::Flight, m).unwrap();
        let e = max_rel_state(&f.state, &reference::FLIGHT_STATE);
        assert!(e < 20.0 * rtol + 1e-13, "flight rtol {rtol:e}: error {e:e}");
        let h = canonical::solve(Problem::Hop, m).unwrap();
        let et = rel(h.event_time.unwrap(), reference::HOP_EVENT_TIME);
        let ea = rel(h.apex_z.unwrap(), reference::HOP_APEX_Z);
        let es = max_rel_state(&h.state, &reference::HOP_STATE);
        assert!(
            et < 20.0 * rtol + 1e-13,
            "hop rtol {rtol:e}: event time error {et:e}"
        );
        assert!(
            ea < 20.0 * rtol + 1e-13,
            "hop rtol {rtol:e}: apex error {ea:e}"
        );
        assert!(
            es < 20.0 * rtol + 1e-13,
            "hop rtol {rtol:e}: state error {es:e}"
        );
    }
}

/// RK4 (error ∝ dt⁴) and Verlet (∝ dt²) converge to the same reference.
#[test]
fn fixed_step_methods_converge_to_the_reference() {
    let f = canonical::solve(Problem::Flight, Method::Rk4 { dt: 1e-3 }).unwrap();
    assert!(max_rel_state(&f.state, &reference::FLIGHT_STATE) < 1e-9);
    let h = canonical::solve(Problem::Hop, Method::Rk4 { dt: 1e-3 }).unwrap();
    assert!(rel(h.event_time.unwrap(), reference::HOP_EVENT_TIME) < 1e-9);
    assert!(rel(h.apex_z.unwrap(), reference::HOP_APEX_Z) < 1e-9);
    let f = canonical::solve(
        Problem::Flight,
        Method::Verlet {
            dt: 1e-4,
            newton: false,
        },
    )
    .unwrap();
    assert!(max_rel_state(&f.state, &reference::FLIGHT_STATE) < 1e-6);
    let h = canonical::solve(
        Problem::Hop,
        Method::Verlet {
            dt: 1e-4,
            newton: false,
        },
    )
    .unwrap();
    assert!(rel(h.event_time.unwrap(), reference::HOP_EVENT_TIME) < 1e-7);
    assert!(rel(h.apex_z.unwrap(), reference::HOP_APEX_Z) < 1e-7);
}

/// The peer: `ode_solvers` wraps the same right-hand side.
struct Peer(Ref2002);

impl ode_solvers::System<f64, Vector4<f64>> for Peer {
    fn system(&self, t: f64, y: &Vector4<f64>, dy: &mut Vector4<f64>) {
        self.0.rhs(t, y.as_slice(), dy.as_mut_slice());
    }
}

fn peer_dopri5(rtol: f64) -> [f64; 4] {
    let model = Ref2002::new(Ref2002Params::default(), false);
    let y0 = Vector4::new(0.0, 0.012, 0.10, 0.10);
    let mut s = PeerDopri5::new(
        Peer(model),
        0.0,
        canonical::FLIGHT_T_END,
        0.25,
        y0,
        rtol,
        rtol * 1e-3,
    );
    s.set_output(OutputType::Sparse);
    s.integrate().unwrap();
    let (t, y) = (s.x_out(), s.y_out());
    assert_eq!(*t.last().unwrap(), canonical::FLIGHT_T_END);
    let y = y.last().unwrap();
    [y[0], y[1], y[2], y[3]]
}

/// Cross-check against `ode_solvers`' Dopri5 on "flight" at the same tolerances: the two
/// agree with each other (and with the reference) within the tolerance.
#[test]
fn dopri5_matches_ode_solvers_dopri5_on_flight() {
    for rtol in [1e-6, 1e-8, 1e-10] {
        let ours = canonical::solve(
            Problem::Flight,
            Method::Dopri5 {
                rtol,
                atol: rtol * 1e-3,
            },
        )
        .unwrap();
        let peer = peer_dopri5(rtol);
        let d = max_rel_state(&ours.state, &peer);
        assert!(
            d < 20.0 * rtol,
            "rtol {rtol:e}: ours vs ode_solvers differ by {d:e}"
        );
        assert!(max_rel_state(&peer, &reference::FLIGHT_STATE) < 20.0 * rtol);
    }
}

/// And RK4 against `ode_solvers`' Rk4 at the same step (dt divides 0.25, since the peer takes
/// ceil(T/dt) full steps): the same method, so the same numbers to roundoff.
#[test]
fn rk4_matches_ode_solvers_rk4_on_flight() {
    let dt = 1e-3;
    let ours = canonical::solve(Problem::Flight, Method::Rk4 { dt }).unwrap();
    let model = Ref2002::new(Ref2002Params::default(), false);
    let mut s = PeerRk4::new(
        Peer(model),
        0.0,
        Vector4::new(0.0, 0.012, 0.10, 0.10),
        0.25,
        dt,
    );
    s.integrate().unwrap();
    let y = s.y_out().last().unwrap();
    let peer = [y[0], y[1], y[2], y[3]];
    assert!(max_rel_state(&ours.state, &peer) < 1e-11);
    assert_eq!(ours.steps_accepted, 250);
}

/// Work counters are part of the contract: Dopri5 costs 6 evaluations per step attempt plus
/// the FSAL start and the two of HINIT.
#[test]
fn dopri5_work_counts_are_consistent() {
    let f = canonical::solve(
        Problem::Flight,
        Method::Dopri5 {
            rtol: 1e-6,
            atol: 1e-9,
        },
    )
    .unwrap();
    assert_eq!(f.rhs_evals, 6 * (f.steps_accepted + f.steps_rejected) + 2);
    let r = canonical::solve(Problem::Flight, Method::Rk4 { dt: 1e-3 }).unwrap();
    assert_eq!(r.rhs_evals, 4 * 250 + 1);
}

/// A solve stopped by its event (the hop's landing) does no work after the stop
/// (`Integrator::stop_at`): Dopri5's count is the flight's formula, with no derivative and no
/// HINIT at the landing state (before 17 Dec: two evaluations more). The landing state is
/// still the located one: the reference's, to the tolerance.
#[test]
fn a_stopped_dopri5_solve_does_no_work_after_the_stop() {
    for rtol in [1e-4, 1e-6, 1e-9] {
        let m = Method::Dopri5 {
            rtol,
            atol: rtol * 1e-3,
        };
        let h = canonical::solve(Problem::Hop, m).unwrap();
        assert_eq!(
            h.rhs_evals,
            6 * (h.steps_accepted + h.steps_rejected) + 2,
            "rtol {rtol:e}"
        );
        assert!(rel(h.event_time.unwrap(), reference::HOP_EVENT_TIME) < 20.0 * rtol);
        assert!(max_rel_state(&h.state, &reference::HOP_STATE) < 20.0 * rtol);
    }
}

/// The command prints one JSON object with the documented keys and the same numbers.
#[test]
fn bench_problem_command_prints_the_documented_json() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_saltation"))
        .args([
            "bench-problem",
            "--problem",
            "hop",
            "--integrator",
            "dopri5",
            "--rtol",
            "1e-10",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "problem",
        "integrator",
        "event_time",
        "state",
        "apex_z",
        "rhs_evals",
        "steps_accepted",
        "steps_rejected",
    ] {
        assert!(!v[key].is_null(), "missing {key}: {v}");
    }
    assert_eq!(v["problem"], "hop");
    assert_eq!(
        v["atol"].as_f64().unwrap(),
        1e-13,
        "default atol = rtol·1e-3"
    );
    assert!(rel(v["event_time"].as_f64().unwrap(), reference::HOP_EVENT_TIME) < 2e-9);
    // The landing state and apex against SciPy's DOP853 too (rtol 1e-10: about 1e-9), and
    // the state printed is the library's.
    let state: Vec<f64> = v["state"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(max_rel_state(&state.try_into().unwrap(), &reference::HOP_STATE) < 1e-8);
    assert!(rel(v["apex_z"].as_f64().unwrap(), reference::HOP_APEX_Z) < 1e-9);
    // And the counts are the library's for the same solve (the command adds nothing).
    let lib = canonical::solve(
        Problem::Hop,
        Method::Dopri5 {
            rtol: 1e-10,
            atol: 1e-13,
        },
    )
    .unwrap();
    let n = |k: &str| v[k].as_u64().unwrap();
    assert_eq!(
        (n("rhs_evals"), n("steps_accepted"), n("steps_rejected")),
        (lib.rhs_evals, lib.steps_accepted, lib.steps_rejected)
    );
    assert_eq!(v["event_time"].as_f64(), lib.event_time);
    assert!(v.get("seconds_per_solve").is_none());

    let out = std::process::Command::new(env!("CARGO_BIN_EXE_saltation"))
        .args([
            "bench-problem",
            "--problem",
            "flight",
            "--integrator",
            "verlet",
            "--dt",
            "1e-3",
            "--repeat",
            "3",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["t_end"].as_f64().unwrap(), 0.25);
    assert!(v["seconds_per_solve"].as_f64().unwrap() > 0.0);
    // The state printed is the library's Verlet solve at dt = 1e-3 (JSON floats round-trip
    // exactly), and that solve is second-order accurate against SciPy's DOP853: its error
    // at dt = 1e-3 is 4 × (within 5 %) its error at 5e-4, and below 2e-5 relative (1.19e-5).
    let lib = canonical::solve(
        Problem::Flight,
        Method::Verlet {
            dt: 1e-3,
            newton: false,
        },
    )
    .unwrap();
    let printed: Vec<f64> = v["state"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(printed, lib.state.to_vec());
    let half = canonical::solve(
        Problem::Flight,
        Method::Verlet {
            dt: 5e-4,
            newton: false,
        },
    )
    .unwrap();
    let (e1, e2) = (
        max_rel_state(&lib.state, &reference::FLIGHT_STATE),
        max_rel_state(&half.state, &reference::FLIGHT_STATE),
    );
    assert!((e1 / e2 - 4.0).abs() < 0.2 && e1 < 2e-5, "{e1:e} {e2:e}");
}

/// Bad flags give a one-line reason and a non-zero exit, no panic.
#[test]
fn bench_problem_rejects_bad_settings() {
    for args in [
        vec!["--integrator", "dopri5", "--rtol=-1"],
        vec!["--integrator", "rk4", "--dt", "NaN"],
        vec!["--integrator", "rk4", "--rtol", "1e-6"],
        vec!["--integrator", "dopri5", "--dt", "1e-3"],
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_saltation"))
            .args(["bench-problem", "--problem", "flight"])
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.starts_with("saltation: error: --"), "{args:?}: {err}");
        assert!(!err.contains("panicked"));
    }
}

/// The figures README ("The integrators", Accuracy) and docs/model.md §2 quote for Dopri5 at
/// rtol 1e-12 against SciPy's reference: the hop's landing time and apex within 3e-14
/// relative, the flight's state within 5e-14 (its `w` is 4.2e-14 off; the docs said 3e-14
/// for the flight too).
#[test]
fn dopri5_at_1e_12_is_within_the_documented_errors() {
    let m = Method::Dopri5 {
        rtol: 1e-12,
        atol: 1e-15,
    };
    let f = canonical::solve(Problem::Flight, m).unwrap();
    let ef = max_rel_state(&f.state, &reference::FLIGHT_STATE);
    assert!(ef < 5e-14 && ef > 3e-14, "flight: {ef:e}");
    let h = canonical::solve(Problem::Hop, m).unwrap();
    assert!(rel(h.event_time.unwrap(), reference::HOP_EVENT_TIME) < 3e-14);
    assert!(rel(h.apex_z.unwrap(), reference::HOP_APEX_Z) < 3e-14);
}
