//! The step controller on a grain's approach to the bed (issue 15). Diagnosis (measured by
//! recording the state at the start of every step with a rejected attempt, one C-3 grain over
//! 200 s, Dopri5, rtol 1e-6; `docs/model.md` §1.5): the rejected attempts (20 % of all) are not at the log law's floor or the surface cap
//! — the grain's bottom at contact is 1 mm above `z0` and the surface is never reached — but
//! spread over the last ~10 mm of every descent, where the forces steepen like `1/z` and the
//! error grows from step to step faster than Hairer's PI controller anticipates. Gustafsson's
//! predictive controller ([`Dopri5Options::predictive`], on by default since this issue, with
//! safety 0.85) extrapolates that trend. References:
//! the closed form of the linear-drag projectile (catalogue) and the default controller's own
//! hop statistics (same model, a different step sequence: equal within sampling error).

use saltation::integrators::catalogue::LinearDragProjectile;
use saltation::integrators::{Counters, Dopri5, Dopri5Options, Solver, SolverOptions, StepOutcome};
use saltation::scene::SceneFile;
use saltation::sim::{release_state, GrainSystem, HopRecord};

/// One C-3 grain (the template scene) over `duration` s with Dopri5 `opts`.
fn c3_grain(opts: Dopri5Options, duration: f64) -> (Vec<HopRecord>, Counters) {
    let scene = SceneFile::template()
        .with_duration(duration)
        .validate()
        .unwrap();
    let (t0, y0) = release_state(&scene, 0);
    let sys = GrainSystem::new(&scene, 0, t0, &y0);
    let mut s = Solver::new(
        sys,
        Dopri5::new(opts),
        t0,
        &y0,
        t0 + duration,
        SolverOptions::default(),
    )
    .unwrap();
    assert_eq!(s.solve_until(|_| {}).unwrap(), StepOutcome::ReachedEnd);
    (s.system().hops.clone(), s.counters())
}

fn rejected_fraction(c: &Counters) -> f64 {
    c.steps_rejected as f64 / (c.steps_accepted + c.steps_rejected) as f64
}

/// Mean and standard error of the counted hops' SH.
fn mean_se(h: &[HopRecord]) -> (f64, f64) {
    let v: Vec<f64> = h.iter().filter(|h| h.counted).map(|h| h.sh).collect();
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// The default controller (Gustafsson's predictive term, safety 0.85) against Hairer's PI
/// controller of dopri5.f ([`Dopri5Options::hairer_controller`], the default before issue 15)
/// on one C-3 grain over 200 s (430 hops) at rtol 1e-6. Measured (this test's output):
///
/// | controller | rejected / attempts | rejected per hop | RHS per hop |
/// |---|---|---|---|
/// | Hairer's PI (β 0.04, safety 0.9), before | 20.0 % (2122 of 10 604) | 4.93 | 150.0 |
/// | predictive, safety 0.9 | 6.6 % (610 of 9293) | 1.42 | 131.7 |
/// | predictive, safety 0.85 (default), after | 4.6 % (446 of 9636) | 1.04 | 136.5 |
///
/// The goal, at most 5 % of the attempts rejected, is asserted on the default; it
/// costs fewer RHS evaluations per hop than Hairer's; the first hop (before the trajectories
/// part: the bed draws depend on the impact) agrees to 1e-4 relative, and the mean SH within
/// three standard errors (measured: 1.467748e-2 and 1.467749e-2 m).
#[test]
fn default_controller_rejects_at_most_5_percent_on_a_c3_grain() {
    let rtol = 1e-6;
    let (hh, ch) = c3_grain(Dopri5Options::with_rtol(rtol).hairer_controller(), 200.0);
    let (hg, cg) = c3_grain(
        Dopri5Options {
            safety: 0.9,
            ..Dopri5Options::with_rtol(rtol)
        },
        200.0,
    );
    let (hd, cd) = c3_grain(Dopri5Options::with_rtol(rtol), 200.0);
    let rhs_hop = |c: &Counters, h: &[HopRecord]| c.rhs_evals as f64 / h.len() as f64;
    for (name, c, h) in [
        ("hairer", &ch, &hh),
        ("predictive 0.9", &cg, &hg),
        ("default", &cd, &hd),
    ] {
        let (m, se) = mean_se(h);
        eprintln!(
            "{name}: {} hops, {} of {} attempts rejected ({:.2} %), {:.2} rejected/hop, \
             {:.1} rhs/hop, mean SH {m:.6e} ± {se:.1e}",
            h.len(),
            c.steps_rejected,
            c.steps_accepted + c.steps_rejected,
            100.0 * rejected_fraction(c),
            c.steps_rejected as f64 / h.len() as f64,
            rhs_hop(c, h)
        );
    }
    let (fh, fg, fd) = (
        rejected_fraction(&ch),
        rejected_fraction(&cg),
        rejected_fraction(&cd),
    );
    assert!(fh > 0.15, "hairer {fh}");
    assert!(fg < 0.10, "predictive at safety 0.9 {fg}");
    assert!(fd <= 0.05, "default {fd}");
    assert!(rhs_hop(&cd, &hd) < rhs_hop(&ch, &hh));
    let ((mh, sh), (md, sd)) = (mean_se(&hh), mean_se(&hd));
    let (a, b) = (&hh[0], &hd[0]);
    for (x, y) in [(a.sh, b.sh), (a.sl, b.sl), (a.duration, b.duration)] {
        assert!((x - y).abs() < 1e-4 * x.abs(), "first hop: {x} vs {y}");
    }
    assert!(
        (mh - md).abs() < 3.0 * (sh * sh + sd * sd).sqrt(),
        "mean SH {mh} vs {md}"
    );
}

/// The default (predictive) controller keeps the tolerance proportionality of Hairer's: on the
/// linear-drag projectile over 2 s (closed form, catalogue) the error is within 20·rtol.
#[test]
fn predictive_controller_meets_the_tolerance() {
    let sys = LinearDragProjectile { g: 9.81, k: 2.0 };
    let y0 = [0.0, 0.0, 3.0, 5.0];
    for rtol in [1e-4, 1e-6, 1e-8, 1e-10] {
        let m = Dopri5::new(Dopri5Options::with_rtol(rtol));
        let mut s = Solver::new(sys, m, 0.0, &y0, 2.0, SolverOptions::default()).unwrap();
        assert_eq!(s.solve_until(|_| {}).unwrap(), StepOutcome::ReachedEnd);
        let exact = sys.exact(y0, 2.0);
        let e = (0..4)
            .map(|i| (s.y()[i] - exact[i]).abs() / exact[i].abs().max(1.0))
            .fold(0.0, f64::max);
        assert!(e < 20.0 * rtol, "rtol {rtol:e}: error {e:e}");
    }
}
