//! What one thread keeps between solves (the event-record and scratch pools, Dopri5's shared
//! settings and tolerances) never changes a result: a solve on a thread that has run other
//! solves, with other settings, gives the same bits as the same solve on a fresh thread.

use saltation::integrators::{
    Dopri5, Dopri5Options, IntegrationError, Method, Solver, SolverOptions, Tolerance,
};
use saltation::studies::canonical::{self, BenchOutput, Problem};

fn methods() -> Vec<Method> {
    let mut m = Vec::new();
    for rtol in [1e-4, 1e-6, 1e-9] {
        let atol = rtol * 1e-3;
        m.push(Method::Dopri5 { rtol, atol });
        m.push(Method::Dop853 { rtol, atol });
        m.push(Method::Rodas { rtol, atol });
        m.push(Method::Auto { rtol, atol });
    }
    m.push(Method::Rk4 { dt: 1e-3 });
    m.push(Method::Verlet {
        dt: 1e-3,
        newton: false,
    });
    m
}

/// Every result field as bits (`PartialEq` on floats would let `-0.0 == 0.0` through).
fn bits(o: &BenchOutput) -> Vec<u64> {
    let mut v = vec![
        o.rhs_evals,
        o.steps_accepted,
        o.steps_rejected,
        o.event_time.unwrap_or(f64::NAN).to_bits(),
        o.t_end.unwrap_or(f64::NAN).to_bits(),
        o.apex_z.unwrap_or(f64::NAN).to_bits(),
    ];
    v.extend(o.state.iter().map(|x| x.to_bits()));
    v
}

fn solve(p: Problem, m: Method) -> Vec<u64> {
    bits(&canonical::solve(p, m).unwrap())
}

/// Each solve on its own fresh thread, then all of them one after the other (twice, in two
/// orders) on this thread.
#[test]
fn a_solve_after_other_solves_has_the_bits_of_a_fresh_one() {
    let cases: Vec<(Problem, Method)> = [Problem::Hop, Problem::Flight]
        .into_iter()
        .flat_map(|p| methods().into_iter().map(move |m| (p, m)))
        .collect();
    let fresh: Vec<Vec<u64>> = cases
        .iter()
        .map(|&(p, m)| std::thread::spawn(move || solve(p, m)).join().unwrap())
        .collect();
    for (k, &(p, m)) in cases.iter().enumerate() {
        assert_eq!(solve(p, m), fresh[k], "{p:?} {m:?} after the others");
    }
    for (k, &(p, m)) in cases.iter().enumerate().rev() {
        assert_eq!(solve(p, m), fresh[k], "{p:?} {m:?} in reverse order");
        assert_eq!(solve(p, m), fresh[k], "{p:?} {m:?} twice in a row");
    }
}

/// Dopri5's settings and tolerances are shared only when their bits are the same: a solve
/// with per-component tolerances equal to scalar ones, or with other tolerances, gives its
/// own result; bad tolerances are refused also right after good ones were cached, with the
/// error a fresh thread gives.
#[test]
fn shared_dopri5_settings_are_checked_and_exact() {
    let run = |o: Dopri5Options| -> Result<(Vec<u64>, u64), IntegrationError> {
        let model = Problem::Hop.model();
        let y0 = Problem::Hop.initial_state(&model);
        let mut s = Solver::new(
            model,
            Dopri5::new(o),
            0.0,
            &y0,
            10.0,
            SolverOptions::default(),
        )?;
        s.solve_until(|_| {})?;
        let c = s.counters();
        let mut v: Vec<u64> = s.y().iter().map(|x| x.to_bits()).collect();
        v.push(s.t().to_bits());
        Ok((v, c.rhs_evals))
    };
    let scalar = Dopri5Options::with_tolerances(1e-6, 1e-9);
    let per = Dopri5Options {
        rtol: Tolerance::PerComponent(vec![1e-6; 4]),
        atol: Tolerance::PerComponent(vec![1e-9; 4]),
        ..Dopri5Options::default()
    };
    let fresh = std::thread::spawn({
        let scalar = scalar.clone();
        move || run(scalar).unwrap()
    })
    .join()
    .unwrap();
    assert_eq!(run(per.clone()).unwrap(), fresh, "per-component = scalar");
    assert_eq!(
        run(scalar.clone()).unwrap(),
        fresh,
        "scalar after per-component"
    );
    let looser = Dopri5Options::with_tolerances(1e-4, 1e-7);
    assert_ne!(run(looser).unwrap(), fresh, "other tolerances, other steps");
    assert_eq!(run(scalar.clone()).unwrap(), fresh, "and back");

    // Refused after a cached hit, with the same errors as on a fresh thread.
    for bad in [
        Dopri5Options::with_tolerances(f64::NAN, 1e-9),
        Dopri5Options::with_tolerances(1e-6, -1.0),
        Dopri5Options::with_tolerances(0.0, 0.0),
        Dopri5Options {
            rtol: Tolerance::PerComponent(vec![1e-6; 3]),
            ..scalar.clone()
        },
    ] {
        let here = run(bad.clone()).unwrap_err();
        let there = std::thread::spawn(move || run(bad).unwrap_err())
            .join()
            .unwrap();
        assert_eq!(here, there);
        assert!(matches!(here, IntegrationError::InvalidSetting { .. }));
    }
    assert_eq!(run(scalar).unwrap(), fresh, "good again after the refusals");
}
