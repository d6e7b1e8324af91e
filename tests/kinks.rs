//! The step controller on a grain's approach to the bed (issue 15). Diagnosis (measured by
//! recording the state at the start of every step with a rejected attempt, one C-3 grain over
//! 200 s, Dopri5, rtol 1e-6; `docs/model.md` §1.5): the rejected attempts (20 % of all) are not at the log law's floor or the surface cap
//! — the grain's bottom at contact is 1 mm above `z0` and the surface is never reached — but
//! spread over the last ~10 mm of every descent, where the forces steepen like `1/z` and the
//! error grows from step to step faster than Hairer's PI controller anticipates. Gustafsson's
//! predictive controller ([`Dopri5Options::predictive`]) extrapolates that trend. References:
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

/// On one C-3 grain over 100 s at rtol 1e-6 the predictive controller rejects far fewer
/// attempts than the default (measured over 200 s: 6.6 % vs 20.0 %, RHS per hop 131.7 vs
/// 150.0), the first hop (before the trajectories part: the bed draws depend on the impact)
/// agrees to 1e-4 relative, and the mean SH agrees within three standard errors.
#[test]
fn predictive_controller_cuts_rejections_on_a_c3_grain() {
    let rtol = 1e-6;
    let (hd, cd) = c3_grain(Dopri5Options::with_rtol(rtol), 100.0);
    let (hp, cp) = c3_grain(
        Dopri5Options {
            predictive: true,
            ..Dopri5Options::with_rtol(rtol)
        },
        100.0,
    );
    let (fd, fp) = (rejected_fraction(&cd), rejected_fraction(&cp));
    let rhs_hop = |c: &Counters, h: &[HopRecord]| c.rhs_evals as f64 / h.len() as f64;
    let ((md, sd), (mp, sp)) = (mean_se(&hd), mean_se(&hp));
    eprintln!("mean SH relative difference {:.1e}", (md - mp).abs() / md);
    eprintln!(
        "default: {} hops, {:.1} % rejected, {:.1} rhs/hop, mean SH {md:.4e} ± {sd:.1e}; \
         predictive: {} hops, {:.1} % rejected, {:.1} rhs/hop, mean SH {mp:.4e} ± {sp:.1e}",
        hd.len(),
        100.0 * fd,
        rhs_hop(&cd, &hd),
        hp.len(),
        100.0 * fp,
        rhs_hop(&cp, &hp)
    );
    assert!(fd > 0.15, "default {fd}");
    assert!(fp < 0.10, "predictive {fp}");
    assert!(rhs_hop(&cp, &hp) < rhs_hop(&cd, &hd));
    let (a, b) = (&hd[0], &hp[0]);
    for (x, y) in [(a.sh, b.sh), (a.sl, b.sl), (a.duration, b.duration)] {
        assert!((x - y).abs() < 1e-4 * x.abs(), "first hop: {x} vs {y}");
    }
    assert!(
        (md - mp).abs() < 3.0 * (sd * sd + sp * sp).sqrt(),
        "mean SH {md} vs {mp}"
    );
}

/// The predictive controller keeps the tolerance proportionality of the default one: on the
/// linear-drag projectile over 2 s (closed form, catalogue) the error is within 20·rtol.
#[test]
fn predictive_controller_meets_the_tolerance() {
    let sys = LinearDragProjectile { g: 9.81, k: 2.0 };
    let y0 = [0.0, 0.0, 3.0, 5.0];
    for rtol in [1e-4, 1e-6, 1e-8, 1e-10] {
        let m = Dopri5::new(Dopri5Options {
            predictive: true,
            ..Dopri5Options::with_rtol(rtol)
        });
        let mut s = Solver::new(sys, m, 0.0, &y0, 2.0, SolverOptions::default()).unwrap();
        assert_eq!(s.solve_until(|_| {}).unwrap(), StepOutcome::ReachedEnd);
        let exact = sys.exact(y0, 2.0);
        let e = (0..4)
            .map(|i| (s.y()[i] - exact[i]).abs() / exact[i].abs().max(1.0))
            .fold(0.0, f64::max);
        assert!(e < 20.0 * rtol, "rtol {rtol:e}: error {e:e}");
    }
}
