//! Long-time energy behaviour on the harmonic oscillator (issue 2): Störmer–Verlet's energy
//! error stays bounded over 10⁶ steps, RK4's drifts at the same step.

mod common;

use saltation::integrators::catalogue::HarmonicOscillator;
use saltation::integrators::{
    Integrator, Rk4, Solver, SolverOptions, StepOutcome, StormerVerlet, VerletOptions,
};

const OMEGA: f64 = 1.0;
const DT: f64 = 0.1;
const STEPS: usize = 1_000_000;

/// Relative energy error after every step.
fn energy_errors<I: Integrator<HarmonicOscillator>>(method: I) -> (Vec<f64>, Vec<f64>) {
    let osc = HarmonicOscillator { omega: OMEGA };
    let y0 = [1.0, 0.0];
    let e0 = osc.energy(&y0);
    let t_end = DT * STEPS as f64;
    let mut s = Solver::new(osc, method, 0.0, &y0, t_end, SolverOptions::default()).unwrap();
    let mut errs = Vec::with_capacity(STEPS);
    let mut last = Vec::with_capacity(2);
    while s.step().unwrap() == StepOutcome::Advanced {
        errs.push((osc.energy(s.y()) - e0) / e0);
        last = s.y().to_vec();
    }
    (errs, last)
}

#[test]
fn verlet_energy_error_is_bounded_and_rk4_drifts() {
    let verlet = StormerVerlet::new(VerletOptions {
        velocity_dependent: false,
        ..VerletOptions::new(DT)
    });
    let (ev, yv) = energy_errors(verlet);
    assert_eq!(ev.len(), STEPS);
    // Velocity Verlet on q'' = −ω²q conserves the modified energy
    // Ẽ = ½v² + ½ω²(1 − (hω)²/4) q² exactly (Hairer, Lubich & Wanner, GNI §I.1.4, an
    // elementary computation for this linear map), so E itself oscillates within
    // [−(hω)²/4, 0] relative to E0 = ½ω² q0² (v0 = 0), and does not drift.
    let bound = (DT * OMEGA).powi(2) / 4.0;
    let worst = ev.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    assert!(
        worst <= bound * (1.0 + 1e-6),
        "verlet max |ΔE/E| = {worst:e}, bound {bound:e}"
    );
    let modified =
        |y: &[f64]| 0.5 * y[1] * y[1] + 0.5 * OMEGA * OMEGA * (1.0 - bound) * y[0] * y[0];
    let m0 = modified(&[1.0, 0.0]);
    let drift = ((modified(&yv) - m0) / m0).abs();
    assert!(drift < 1e-9, "modified energy drifted by {drift:e}");
    // No secular trend: the worst error of the last tenth is no larger than of the first.
    let tenth = STEPS / 10;
    let first = ev[..tenth].iter().fold(0.0f64, |m, e| m.max(e.abs()));
    let final_ = ev[STEPS - tenth..]
        .iter()
        .fold(0.0f64, |m, e| m.max(e.abs()));
    assert!(
        final_ <= first * (1.0 + 1e-6),
        "verlet energy grows: {first:e} → {final_:e}"
    );

    // RK4's stability function R(z) = 1 + z + z²/2 + z³/6 + z⁴/24 at z = i·hω has
    // |R|² = 1 − (hω)⁶/72 + (hω)⁸/576 < 1, so the energy decays as |R|^(2n): a drift.
    let (er, _) = energy_errors(Rk4::new(DT));
    let x = DT * OMEGA;
    let r2 = 1.0 - x.powi(6) / 72.0 + x.powi(8) / 576.0;
    let expected = r2.powi(STEPS as i32) - 1.0;
    let got = *er.last().unwrap();
    assert!(
        expected < -0.01,
        "the drift this test expects is about {expected:e}"
    );
    assert!(
        ((got - expected) / expected).abs() < 1e-6,
        "rk4 energy drift {got:e}, analytic {expected:e}"
    );
    // Monotone decay: the drift is secular, not an oscillation.
    assert!(er.windows(2).all(|w| w[1] < w[0]));
}
