//! Hairer's DOP853 ([`Dop853`], issue 15): measured convergence orders of the solution and of
//! the dense output, tolerance proportionality and cost against Dopri5, event location on the
//! dense output, and a comparison with the `ode_solvers` crate's Dop853 — all on the exact
//! problems of `saltation::integrators::catalogue`, each test naming its reference.

mod common;

use common::{integrate, loglog_slope, max_abs_diff};
use saltation::integrators::catalogue::{
    BouncingBall, ExponentialDecay, HarmonicOscillator, LinearDragProjectile,
};
use saltation::integrators::{
    Counters, Direction, Dop853, Dop853Options, Dopri5, Dopri5Options, FiredEvent, Integrator,
    ResetAction, Solver, SolverOptions, StepOutcome, System, ZenoGuard,
};

const G: f64 = 9.81;
const DECAY: ExponentialDecay = ExponentialDecay { lambda: 1.0 };
const OSC: HarmonicOscillator = HarmonicOscillator { omega: 1.0 };
const DRAG: LinearDragProjectile = LinearDragProjectile { g: 9.81, k: 2.0 };
const DRAG_Y0: [f64; 4] = [0.0, 0.0, 3.0, 5.0];

/// A named problem: what to run for an argument (a step, or which method).
type Case<A, R> = (&'static str, Box<dyn Fn(A) -> R>);

fn fixed(h: f64) -> Dop853 {
    Dop853::new(Dop853Options::fixed(h))
}

/// Solves to `t_end` with no events; returns the final state and the work counters.
fn solve<S: System, I: Integrator<S>>(
    sys: S,
    method: I,
    y0: &[f64],
    t_end: f64,
) -> (Vec<f64>, Counters) {
    let mut s = Solver::new(sys, method, 0.0, y0, t_end, SolverOptions::default()).unwrap();
    assert_eq!(s.solve_until(|_| {}).unwrap(), StepOutcome::ReachedEnd);
    assert_eq!(s.t(), t_end);
    (s.y().to_vec(), s.counters())
}

fn print_errors(label: &str, hs: &[f64], e: &[f64], slope: f64) {
    eprintln!("{label}: slope {slope:.3}");
    for (h, e) in hs.iter().zip(e) {
        eprintln!("  h = {h:.5}  error = {e:.3e}");
    }
}

/// Fixed-step DOP853 is eighth order: the global error at `t_end` against the closed-form
/// solutions of the harmonic oscillator (`q = cos t`), the linear-drag projectile and the
/// exponential decay (catalogue) falls with slope 8 in `h` (HNW I §II.10: order 8). The steps
/// keep the errors between ~1e-5 and ~1e-13, above round-off.
#[test]
fn fixed_step_is_eighth_order() {
    let t_end = 10.0;
    let steps = [10usize, 14, 20, 28, 40];
    let hs: Vec<f64> = steps.iter().map(|n| t_end / *n as f64).collect();
    let problems: [Case<f64, f64>; 3] = [
        (
            "harmonic oscillator",
            Box::new(move |h| {
                let y = integrate(OSC, fixed(h), &[1.0, 0.0], t_end);
                max_abs_diff(&y, &OSC.exact([1.0, 0.0], t_end))
            }),
        ),
        (
            "linear-drag projectile",
            Box::new(move |h| {
                let y = integrate(DRAG, fixed(h), &DRAG_Y0, t_end / 5.0);
                max_abs_diff(&y, &DRAG.exact(DRAG_Y0, t_end / 5.0))
            }),
        ),
        (
            "exponential decay",
            Box::new(move |h| {
                let y = integrate(DECAY, fixed(h), &[1.0], t_end / 5.0);
                (y[0] - DECAY.exact(1.0, t_end / 5.0)).abs()
            }),
        ),
    ];
    for (name, err) in problems {
        let e: Vec<f64> = hs.iter().map(|h| err(*h)).collect();
        let slope = loglog_slope(&hs, &e);
        print_errors(name, &hs, &e, slope);
        assert!(
            (7.6..=8.5).contains(&slope),
            "{name}: measured order {slope:.3}, expected 8 (errors {e:?})"
        );
    }
}

/// Largest error of the dense output over one step from the exact initial value, at
/// θ = 0.1 … 0.9, against the closed-form solution. An output of order p has local error
/// O(h^(p+1)).
fn local_dense_error<S: System>(
    sys: &S,
    y0: &[f64],
    h: f64,
    exact: impl Fn(f64) -> Vec<f64>,
) -> f64 {
    let mut m = fixed(h);
    let mut ctr = Counters::default();
    m.start(sys, 0.0, y0, &mut ctr).unwrap();
    m.step(sys, h, &mut ctr).unwrap();
    assert_eq!(Integrator::<S>::t(&m), h);
    let mut out = vec![0.0; y0.len()];
    (1..10)
        .map(|j| {
            let t = h * j as f64 / 10.0;
            Integrator::<S>::dense(&m, t, &mut out);
            max_abs_diff(&out, &exact(t))
        })
        .fold(0.0, f64::max)
}

/// The dense output (`CONTD8`, HNW I §II.6 and dop853.f) is of order 7: its local error over
/// one step falls as h^8, on the oscillator, the projectile and the decay (closed forms).
#[test]
fn dense_output_is_seventh_order() {
    let hs = [0.8, 0.56, 0.4, 0.28, 0.2];
    let cases: [Case<f64, f64>; 3] = [
        (
            "harmonic oscillator",
            Box::new(move |h| {
                local_dense_error(&OSC, &[1.0, 0.0], h, |t| OSC.exact([1.0, 0.0], t).to_vec())
            }),
        ),
        (
            "linear-drag projectile",
            Box::new(move |h| {
                local_dense_error(&DRAG, &DRAG_Y0, h / 2.0, |t| {
                    DRAG.exact(DRAG_Y0, t).to_vec()
                })
            }),
        ),
        (
            "exponential decay",
            Box::new(move |h| local_dense_error(&DECAY, &[1.0], h, |t| vec![DECAY.exact(1.0, t)])),
        ),
    ];
    for (name, err) in cases {
        let e: Vec<f64> = hs.iter().map(|h| err(*h)).collect();
        let slope = loglog_slope(&hs, &e);
        print_errors(&format!("dense, {name}"), &hs, &e, slope);
        let order = slope - 1.0;
        assert!(
            (6.6..=7.6).contains(&order),
            "{name}: dense output order {order:.3}, expected 7 (local errors {e:?})"
        );
    }
}

/// The dense output stays of high order through an adaptive run: the largest error of
/// `Solver::interpolate` at 200 points of the oscillator over [0, 10] (closed form) is within
/// a small multiple of the error at the step ends, at rtol 1e-6 … 1e-10.
#[test]
fn dense_output_is_as_accurate_as_the_steps_in_an_adaptive_run() {
    for rtol in [1e-6, 1e-8, 1e-10] {
        let mut s = Solver::new(
            OSC,
            Dop853::new(Dop853Options::with_rtol(rtol)),
            0.0,
            &[1.0, 0.0],
            10.0,
            SolverOptions::default(),
        )
        .unwrap();
        let (mut e_ends, mut e_dense) = (0.0f64, 0.0f64);
        let mut out = [0.0; 2];
        let mut k = 1;
        while s.step().unwrap() != StepOutcome::ReachedEnd {
            e_ends = e_ends.max(max_abs_diff(s.y(), &OSC.exact([1.0, 0.0], s.t())));
            while k <= 200 && 0.05 * k as f64 <= s.t() {
                let t = 0.05 * k as f64;
                s.interpolate(t, &mut out);
                e_dense = e_dense.max(max_abs_diff(&out, &OSC.exact([1.0, 0.0], t)));
                k += 1;
            }
        }
        eprintln!(
            "rtol {rtol:e}: max error at step ends {e_ends:.2e}, of the dense output {e_dense:.2e}"
        );
        assert!(
            e_dense <= 5.0 * e_ends + 1e-14,
            "rtol {rtol:e}: dense {e_dense:e} vs step ends {e_ends:e}"
        );
    }
}

/// Adaptive DOP853 on the linear-drag projectile over 2 s (closed form): the error falls
/// with rtol over 1e-6 … 1e-12 (monotonically, slope ≥ 0.7 in log–log) and stays below
/// 10·rtol relative to the solution's scale.
#[test]
fn adaptive_error_falls_with_the_tolerance() {
    let t_end = 2.0;
    let exact = DRAG.exact(DRAG_Y0, t_end);
    let scale = exact.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let rtols = [1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12];
    let errs: Vec<f64> = rtols
        .iter()
        .map(|&r| {
            let (y, c) = solve(
                DRAG,
                Dop853::new(Dop853Options::with_rtol(r)),
                &DRAG_Y0,
                t_end,
            );
            let e = max_abs_diff(&y, &exact) / scale;
            eprintln!(
                "rtol {r:e}: relative error {e:.3e}, rhs {} steps {} rejected {}",
                c.rhs_evals, c.steps_accepted, c.steps_rejected
            );
            e
        })
        .collect();
    let slope = loglog_slope(&rtols, &errs);
    eprintln!("error vs rtol slope {slope:.3}");
    assert!(
        (0.7..=1.3).contains(&slope),
        "slope {slope:.3} (errors {errs:?})"
    );
    for w in errs.windows(2) {
        assert!(w[1] < w[0], "error does not fall with rtol: {errs:?}");
    }
    for (r, e) in rtols.iter().zip(&errs) {
        assert!(*e < 10.0 * r, "rtol {r:e}: error {e:e} exceeds 10·rtol");
    }
}

/// At tight tolerances the eighth-order method needs fewer evaluations of `f` than Dopri5
/// for an accuracy as good within 3× (HNW I §II.10, whose work–precision diagrams show DOP853
/// ahead of DOPRI5 at stringent tolerances). Oscillator over 20 s and projectile over 2 s (closed forms), rtol 1e-10, with
/// the dense output on (15 evaluations per step).
#[test]
fn fewer_rhs_evaluations_than_dopri5_at_tight_tolerance() {
    let rtol = 1e-10;
    let cases: [Case<bool, (f64, u64)>; 2] = [
        (
            "harmonic oscillator",
            Box::new(move |dop853| {
                let t_end = 20.0;
                let (y, c) = if dop853 {
                    solve(
                        OSC,
                        Dop853::new(Dop853Options::with_rtol(rtol)),
                        &[1.0, 0.0],
                        t_end,
                    )
                } else {
                    solve(
                        OSC,
                        Dopri5::new(Dopri5Options::with_rtol(rtol)),
                        &[1.0, 0.0],
                        t_end,
                    )
                };
                (max_abs_diff(&y, &OSC.exact([1.0, 0.0], t_end)), c.rhs_evals)
            }),
        ),
        (
            "linear-drag projectile",
            Box::new(move |dop853| {
                let t_end = 2.0;
                let (y, c) = if dop853 {
                    solve(
                        DRAG,
                        Dop853::new(Dop853Options::with_rtol(rtol)),
                        &DRAG_Y0,
                        t_end,
                    )
                } else {
                    solve(
                        DRAG,
                        Dopri5::new(Dopri5Options::with_rtol(rtol)),
                        &DRAG_Y0,
                        t_end,
                    )
                };
                (max_abs_diff(&y, &DRAG.exact(DRAG_Y0, t_end)), c.rhs_evals)
            }),
        ),
    ];
    for (name, run) in cases {
        let (e8, n8) = run(true);
        let (e5, n5) = run(false);
        let ratio = n8 as f64 / n5 as f64;
        eprintln!(
            "{name}, rtol {rtol:e}: dop853 {n8} rhs (error {e8:.2e}), dopri5 {n5} rhs \
             (error {e5:.2e}), ratio {ratio:.3}"
        );
        assert!(ratio < RHS_RATIO_MAX, "{name}: ratio {ratio:.3}");
        assert!(
            e8 <= 3.0 * e5,
            "{name}: dop853 error {e8:e} vs dopri5 {e5:e}"
        );
    }
}

/// Bound on the ratio of RHS evaluations DOP853/Dopri5 at rtol 1e-10: measured 0.241
/// (oscillator, 992/4118) and 0.326 (projectile, 257/788), with margin.
const RHS_RATIO_MAX: f64 = 0.45;

/// A projectile with linear drag thrown from the bed `z = 0`, stopping when it comes back
/// down (guard `z`, falling).
struct DragLanding(LinearDragProjectile);

impl System for DragLanding {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&self, t: f64, y: &[f64], d: &mut [f64]) {
        self.0.rhs(t, y, d)
    }
    fn n_events(&self) -> usize {
        1
    }
    fn event_direction(&self, _k: usize) -> Direction {
        Direction::Falling
    }
    fn guards(&self, _t: f64, y: &[f64], g: &mut [f64]) {
        g[0] = y[1];
    }
    fn reset(&mut self, _t: f64, _y: &mut [f64], _f: &[FiredEvent]) -> ResetAction {
        ResetAction::Stop
    }
}

/// The landing time of the drag projectile: the root of the closed-form `z(t)` (catalogue)
/// by Newton's method, with `z' = w(t)`.
fn exact_landing_time() -> f64 {
    let mut t: f64 = 1.0;
    for _ in 0..50 {
        let y = DRAG.exact(DRAG_Y0, t);
        t -= y[1] / y[3];
    }
    assert!(DRAG.exact(DRAG_Y0, t)[1].abs() < 1e-14);
    t
}

/// The landing of the drag projectile is located on the dense output within 1e-10 s of the
/// exact root at rtol 1e-10 (the trajectory is not polynomial, so this tests the
/// interpolant, not only the event machinery); measured 7e-9, 8e-11, 1.2e-11 s at rtol 1e-6,
/// 1e-8, 1e-10.
#[test]
fn landing_located_on_the_dense_output_matches_the_exact_time() {
    let exact = exact_landing_time();
    for (rtol, tol) in [(1e-6, 1e-7), (1e-8, 1e-9), (1e-10, 1e-10)] {
        let mut s = Solver::new(
            DragLanding(DRAG),
            Dop853::new(Dop853Options::with_rtol(rtol)),
            0.0,
            &DRAG_Y0,
            10.0,
            SolverOptions::default(),
        )
        .unwrap();
        assert_eq!(s.solve_until(|_| {}).unwrap(), StepOutcome::Stopped);
        let t = s.last_event().t;
        eprintln!(
            "rtol {rtol:e}: landing {t:.15} vs exact {exact:.15}, |Δt| = {:.2e}, {} steps",
            (t - exact).abs(),
            s.counters().steps_accepted
        );
        assert!((t - exact).abs() < tol, "rtol {rtol:e}: {t} vs {exact}");
    }
}

/// The oscillator's `q = sin t` falls through zero at t = π (closed form); located to 1e-10
/// at rtol 1e-10 (as `tests/events.rs` checks Dopri5 at 1e-12), with several steps before.
#[test]
fn oscillator_zero_at_pi() {
    struct Osc(HarmonicOscillator, Vec<f64>);
    impl System for Osc {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, t: f64, y: &[f64], d: &mut [f64]) {
            self.0.rhs(t, y, d)
        }
        fn n_events(&self) -> usize {
            1
        }
        fn guards(&self, _t: f64, y: &[f64], g: &mut [f64]) {
            g[0] = y[0];
        }
        fn reset(&mut self, t: f64, _y: &mut [f64], _f: &[FiredEvent]) -> ResetAction {
            self.1.push(t);
            ResetAction::Observe
        }
    }
    let mut s = Solver::new(
        Osc(OSC, Vec::new()),
        Dop853::new(Dop853Options::with_rtol(1e-10)),
        0.0,
        &[0.0, 1.0],
        7.0,
        SolverOptions::default(),
    )
    .unwrap();
    s.solve_until(|_| {}).unwrap();
    let times = &s.system().1;
    assert_eq!(times.len(), 2, "{times:?}");
    for (k, t) in times.iter().enumerate() {
        let exact = std::f64::consts::PI * (k + 1) as f64;
        assert!((t - exact).abs() < 1e-10, "zero {k}: {t} vs {exact}");
    }
}

/// Bouncing ball with restitution 0.5 (catalogue): the impact times form the closed-form
/// geometric series `t_k = t1 + Σ_{j<k} 2 e^j v1/g` to 1e-12 relative and the Zeno guard stops
/// at the accumulation time — the test `tests/events.rs` runs for the other methods. Each
/// impact restarts the method; the continuous output of the step cut at the first impact
/// stays valid on `[t_prev, t_event]` (the free-fall parabola).
#[test]
fn bouncing_ball_series_zeno_and_restart() {
    let (h, e) = (1.0, 0.5);
    let opts = SolverOptions {
        zeno: Some(ZenoGuard {
            max_events: 10,
            window: 1e-7,
        }),
        ..SolverOptions::default()
    };
    let mut s = Solver::new(
        BouncingBall::new(G, e),
        Dop853::new(Dop853Options::with_rtol(1e-6)),
        0.0,
        &[h, 0.0],
        100.0,
        opts,
    )
    .unwrap();
    while s.step().unwrap() != StepOutcome::Event {}
    let r = s.last_event().clone();
    assert_eq!(r.action, Some(ResetAction::Restart));
    let mut y = [0.0; 2];
    for th in [0.1, 0.5, 0.9] {
        let t = s.t_prev() + th * (r.t - s.t_prev());
        s.interpolate(t, &mut y);
        assert!(
            (y[0] - (h - 0.5 * G * t * t)).abs() < 1e-13,
            "z({t}) = {}",
            y[0]
        );
        assert!((y[1] + G * t).abs() < 1e-12, "w({t}) = {}", y[1]);
    }
    assert_eq!(s.solve_until(|_| {}).unwrap(), StepOutcome::Stopped);
    assert!(s.last_event().zeno);
    let ball = s.system();
    let t1 = ball.first_impact(h);
    let v1 = G * t1;
    let mut expected = t1;
    for (k, t) in ball.impacts.iter().enumerate() {
        if k > 0 {
            expected += 2.0 * e.powi(k as i32) * v1 / G;
        }
        assert!(
            (t - expected).abs() < 1e-12 * expected,
            "impact {k} at {t}, series {expected}"
        );
    }
    assert!(
        (30..=36).contains(&ball.impacts.len()),
        "{} impacts",
        ball.impacts.len()
    );
    let t_inf = ball.accumulation_time(h);
    assert!(
        s.t() <= t_inf && t_inf - s.t() <= 1e-7,
        "stopped at {}, t∞ = {t_inf}",
        s.t()
    );
}

/// A dropped ball (catalogue, `e = 0`) hits the floor at `√(2h/g)` to 1e-12 relative.
#[test]
fn dropped_ball_hits_the_floor_at_the_closed_form_time() {
    let exact = (2.0 * 1.0 / G).sqrt();
    let mut s = Solver::new(
        BouncingBall::new(G, 0.0),
        Dop853::new(Dop853Options::with_rtol(1e-8)),
        0.0,
        &[1.0, 0.0],
        10.0,
        SolverOptions::default(),
    )
    .unwrap();
    assert_eq!(s.solve_until(|_| {}).unwrap(), StepOutcome::Stopped);
    let t = s.last_event().t;
    assert!(((t - exact) / exact).abs() < 1e-12, "{t} vs {exact}");
}

struct Peer(LinearDragProjectile);

impl ode_solvers::System<f64, ode_solvers::Vector4<f64>> for Peer {
    fn system(&self, t: f64, y: &ode_solvers::Vector4<f64>, dy: &mut ode_solvers::Vector4<f64>) {
        self.0.rhs(t, y.as_slice(), dy.as_mut_slice());
    }
}

/// Against the `ode_solvers` crate's Dop853 (a port of the same Fortran) on the linear-drag
/// projectile over 2 s (closed form) at rtol 1e-6, 1e-8, 1e-10 (atol = rtol·1e-3): our error
/// is not worse than 3× theirs (measured: equal to 3 digits, one RHS evaluation fewer) and
/// our work not more than theirs. Like for like: dop853.f's controller (ours defaults to the
/// predictive one), and our dense output switched off (theirs in `Sparse` output computes
/// none); both are printed.
#[test]
fn not_worse_than_ode_solvers_dop853() {
    let t_end = 2.0;
    let exact = DRAG.exact(DRAG_Y0, t_end);
    for rtol in [1e-6, 1e-8, 1e-10] {
        let atol = rtol * 1e-3;
        let opts = Dop853Options {
            dense_output: false,
            ..Dop853Options::with_tolerances(rtol, atol).hairer_controller()
        };
        let (y, c) = solve(DRAG, Dop853::new(opts), &DRAG_Y0, t_end);
        let ours = max_abs_diff(&y, &exact);
        let y0 = ode_solvers::Vector4::from_column_slice(&DRAG_Y0);
        let mut peer = ode_solvers::Dop853::new(Peer(DRAG), 0.0, t_end, t_end, y0, rtol, atol);
        peer.set_output(ode_solvers::OutputType::Sparse);
        let stats = peer.integrate().unwrap();
        let yp = peer.y_out().last().unwrap();
        let theirs = max_abs_diff(yp.as_slice(), &exact);
        eprintln!(
            "rtol {rtol:e}: ours error {ours:.3e} rhs {} steps {} rejected {}; ode_solvers \
             error {theirs:.3e} rhs {} steps {} rejected {}",
            c.rhs_evals,
            c.steps_accepted,
            c.steps_rejected,
            stats.num_eval,
            stats.accepted_steps,
            stats.rejected_steps
        );
        assert!(
            ours <= 3.0 * theirs + 1e-15,
            "rtol {rtol:e}: ours {ours:e} vs ode_solvers {theirs:e}"
        );
        assert!(
            c.rhs_evals <= stats.num_eval as u64,
            "rtol {rtol:e}: more work than ode_solvers"
        );
    }
}

/// Bad settings are refused at `start`, naming the field.
#[test]
fn invalid_settings_are_refused() {
    use saltation::integrators::IntegrationError;
    let bad = |o: Dop853Options| {
        let mut m = Dop853::new(o);
        match m.start(&OSC, 0.0, &[1.0, 0.0], &mut Counters::default()) {
            Err(IntegrationError::InvalidSetting { field, .. }) => field,
            other => panic!("expected InvalidSetting, got {other:?}"),
        }
    };
    assert_eq!(
        bad(Dop853Options {
            nstiff: Some(0),
            ..Dop853Options::default()
        }),
        "nstiff"
    );
    assert_eq!(
        bad(Dop853Options {
            fac_min: 1.5,
            ..Dop853Options::default()
        }),
        "fac_min"
    );
    assert_eq!(bad(Dop853Options::with_tolerances(0.0, 0.0)), "rtol/atol");
}

/// The stiffness test (dop853.f label 64: `h|λ| > 6.1` on fifteen tested steps): the decay
/// with λ = 1e4 over 1 s, where the step is held at DOP853's stability limit (h|λ| ≈ 6), is
/// flagged, on every step with `nstiff = 1` and also with Hairer's default `nstiff = 1000`
/// (tested from the 1000th step on); the non-stiff oscillator is never flagged; `None`
/// switches the test off.
#[test]
fn stiffness_test_flags_a_stiff_decay_only() {
    let stiff = ExponentialDecay { lambda: 1e4 };
    let flags = |sys: &dyn Fn(Dop853) -> Counters, nstiff| {
        sys(Dop853::new(Dop853Options {
            nstiff,
            ..Dop853Options::with_rtol(1e-6)
        }))
        .stiffness_flags
    };
    let run_stiff = |m: Dop853| solve(stiff, m, &[1.0], 1.0).1;
    let run_osc = |m: Dop853| solve(OSC, m, &[1.0, 0.0], 100.0).1;
    let c = run_stiff(Dop853::new(Dop853Options::with_rtol(1e-6)));
    eprintln!(
        "stiff decay: {} steps, {} rejected, {} flags (nstiff 1000)",
        c.steps_accepted, c.steps_rejected, c.stiffness_flags
    );
    let (f1, f1000, f_off) = (
        flags(&run_stiff, Some(1)),
        flags(&run_stiff, Some(1000)),
        flags(&run_stiff, None),
    );
    eprintln!("stiff decay flags: nstiff 1 → {f1}, 1000 → {f1000}, off → {f_off}");
    assert!(f1 > 0 && f1000 > 0 && f_off == 0);
    assert!(f1 >= f1000);
    assert_eq!(flags(&run_osc, Some(1)), 0);
}

/// Counts this thread's allocations (the test harness runs tests on several threads).
struct CountingAlloc;

thread_local! {
    static ALLOCATIONS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

unsafe impl std::alloc::GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        std::alloc::System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        std::alloc::System.dealloc(ptr, layout)
    }
}

#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc;

fn allocations() -> u64 {
    ALLOCATIONS.with(|c| c.get())
}

/// The `Integrator` contract: no allocation after `start` — not in `step` (adaptive, with
/// rejections, and fixed), `dense`, `restart` or `clone_from` into a sized clone — here over
/// 2000 steps of the oscillator at several dimensions' kernels (2 and a runtime 3).
#[test]
fn no_allocation_after_start() {
    struct Three;
    impl System for Three {
        fn dim(&self) -> usize {
            3
        }
        fn rhs(&self, _t: f64, y: &[f64], d: &mut [f64]) {
            d[0] = y[1];
            d[1] = -y[0];
            d[2] = -y[2];
        }
    }
    fn run<S: System>(sys: &S, y0: &[f64], opts: Dop853Options) {
        let mut m = Dop853::new(opts);
        let mut ctr = Counters::default();
        m.start(sys, 0.0, y0, &mut ctr).unwrap();
        let mut copy = m.clone();
        let mut out = vec![0.0; y0.len()];
        let y_reset = y0.to_vec();
        let before = allocations();
        for k in 0..1000 {
            m.step(sys, 1e3, &mut ctr).unwrap();
            let t_mid = 0.5 * (Integrator::<S>::t_prev(&m) + Integrator::<S>::t(&m));
            Integrator::<S>::dense(&m, t_mid, &mut out);
            if k % 100 == 99 {
                m.restart(sys, t_mid, &y_reset, &mut ctr).unwrap();
                copy.clone_from(&m);
            }
        }
        assert_eq!(allocations() - before, 0, "allocations after start");
    }
    run(&OSC, &[1.0, 0.0], Dop853Options::with_rtol(1e-9));
    run(&OSC, &[1.0, 0.0], Dop853Options::fixed(0.01));
    run(&Three, &[1.0, 0.0, 1.0], Dop853Options::with_rtol(1e-9));
}

/// A reset that changes the state (the oscillator's velocity reversed when `q` falls through
/// 0 at t = π/2, from `q = cos t`): the method restarts at the event, and the dense output of
/// the cut step still interpolates the pre-event trajectory (closed form) on
/// `[t_prev, t_event)` to the method's accuracy (measured 1.1e-11 at rtol 1e-10, bound 1e-10);
/// after it, from `(q, v) = (0, +1)` at π/2, the solution is `q = −cos t`, `v = sin t`
/// (closed form), reached at t = 3 to 1e-9.
#[test]
fn restart_keeps_the_cut_steps_dense_output_and_continues_exactly() {
    struct Reflect(HarmonicOscillator);
    impl System for Reflect {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, t: f64, y: &[f64], d: &mut [f64]) {
            self.0.rhs(t, y, d)
        }
        fn n_events(&self) -> usize {
            1
        }
        fn event_direction(&self, _k: usize) -> Direction {
            Direction::Falling
        }
        fn guards(&self, _t: f64, y: &[f64], g: &mut [f64]) {
            g[0] = y[0];
        }
        fn reset(&mut self, _t: f64, y: &mut [f64], _f: &[FiredEvent]) -> ResetAction {
            y[1] = -y[1];
            ResetAction::Restart
        }
    }
    let mut s = Solver::new(
        Reflect(OSC),
        Dop853::new(Dop853Options::with_rtol(1e-10)),
        0.0,
        &[1.0, 0.0],
        3.0,
        SolverOptions::default(),
    )
    .unwrap();
    while s.step().unwrap() != StepOutcome::Event {}
    let t_ev = s.last_event().t;
    assert!((t_ev - std::f64::consts::FRAC_PI_2).abs() < 1e-10, "{t_ev}");
    let t_prev = s.t_prev();
    assert!(t_prev < t_ev);
    let mut y = [0.0; 2];
    let mut worst = 0.0f64;
    // Up to just before the event: at t_event itself the solver returns the current state,
    // which is the state after the reset.
    for th in [0.0, 0.25, 0.5, 0.75, 0.999] {
        let t = t_prev + th * (t_ev - t_prev);
        s.interpolate(t, &mut y);
        worst = worst.max(max_abs_diff(&y, &OSC.exact([1.0, 0.0], t)));
    }
    eprintln!("cut step [{t_prev}, {t_ev}]: largest dense-output error {worst:.2e}");
    assert!(
        worst < 1e-10,
        "dense output of the cut step: error {worst:e}"
    );
    // After the reflection at π/2 (q = 0, v = +1): q = sin(t − π/2) = −cos t.
    assert_eq!(s.solve_until(|_| {}).unwrap(), StepOutcome::ReachedEnd);
    let (q, v) = (s.y()[0], s.y()[1]);
    assert!(
        (q + 3.0f64.cos()).abs() < 1e-9,
        "q(3) = {q} vs {}",
        -3.0f64.cos()
    );
    assert!(
        (v - 3.0f64.sin()).abs() < 1e-9,
        "v(3) = {v} vs {}",
        3.0f64.sin()
    );
}

/// A clone is a checkpoint: continuing from it gives the same trajectory, bit for bit.
#[test]
fn a_clone_continues_identically() {
    let mut a = Solver::new(
        OSC,
        Dop853::new(Dop853Options::with_rtol(1e-8)),
        0.0,
        &[1.0, 0.0],
        10.0,
        SolverOptions::default(),
    )
    .unwrap();
    for _ in 0..3 {
        a.step().unwrap();
    }
    let mut b = a.clone();
    a.solve_until(|_| {}).unwrap();
    b.solve_until(|_| {}).unwrap();
    assert_eq!(a.y(), b.y());
    assert_eq!(a.counters(), b.counters());
}

/// One canonical hop (`docs/model.md` §2: the Ref2002 grain from the take-off height to its
/// first downward crossing of it, apex located on the way) with the given DOP853 settings.
fn hop(opts: Dop853Options) -> (f64, [f64; 4], Counters) {
    use saltation::studies::canonical::{Problem, HOP_HORIZON};
    let model = Problem::Hop.model();
    let y0 = Problem::Hop.initial_state(&model);
    let mut s = Solver::new(
        model,
        Dop853::new(opts),
        0.0,
        &y0,
        HOP_HORIZON,
        SolverOptions::default(),
    )
    .unwrap();
    assert_eq!(s.solve_until(|_| {}).unwrap(), StepOutcome::Stopped);
    let y = s.y();
    (s.t(), [y[0], y[1], y[2], y[3]], s.counters())
}

fn rel_to_scipy(t: f64) -> f64 {
    use saltation::studies::accuracy::SCIPY_HOP_EVENT_TIME;
    (t - SCIPY_HOP_EVENT_TIME).abs() / SCIPY_HOP_EVENT_TIME
}

/// The predictive controller (the default) against dop853.f's on the canonical hop, whose
/// steps shrink on the approach to the bed: at rtol 1e-8 … 1e-10 it rejects fewer attempts
/// and takes fewer RHS evaluations, and its landing time agrees with SciPy's DOP853 at rtol
/// 1e-13 (`SCIPY_HOP_EVENT_TIME`) to within 100·rtol (measured: 0.2–0.8·rtol… printed).
#[test]
fn predictive_controller_rejects_fewer_attempts_on_the_hop() {
    for rtol in [1e-8, 1e-9, 1e-10] {
        let (tp, _, p) = hop(Dop853Options::with_rtol(rtol));
        let (th, _, h) = hop(Dop853Options::with_rtol(rtol).hairer_controller());
        eprintln!(
            "rtol {rtol:e}: predictive {} RHS, {} accepted, {} rejected, error {:.3e}; \
             dop853.f's {} RHS, {} accepted, {} rejected, error {:.3e}",
            p.rhs_evals,
            p.steps_accepted,
            p.steps_rejected,
            rel_to_scipy(tp),
            h.rhs_evals,
            h.steps_accepted,
            h.steps_rejected,
            rel_to_scipy(th)
        );
        assert!(p.steps_rejected < h.steps_rejected, "rtol {rtol:e}");
        assert!(p.rhs_evals < h.rhs_evals, "rtol {rtol:e}");
        assert!(rel_to_scipy(tp) < 100.0 * rtol, "rtol {rtol:e}: {tp}");
    }
}

/// `dense_on_crossings` changes nothing but the work: the same steps, the same landing time
/// and state bit for bit (the events are located on the same seventh-order output, computed
/// on the steps across which a guard changes sign), and three RHS evaluations fewer per other
/// step (one guard evaluation more per step instead). At rtol 1e-9 the landing agrees with
/// SciPy's DOP853 at rtol 1e-13 to 1e-10.
#[test]
fn dense_output_only_on_crossing_steps_gives_the_same_hop() {
    for rtol in [1e-6, 1e-9, 1e-12] {
        let lazy = Dop853Options {
            dense_on_crossings: true,
            ..Dop853Options::with_rtol(rtol)
        };
        let (tl, yl, l) = hop(lazy);
        let (ta, ya, a) = hop(Dop853Options::with_rtol(rtol));
        assert_eq!((tl, yl), (ta, ya), "rtol {rtol:e}");
        assert_eq!(
            (l.steps_accepted, l.steps_rejected, l.events),
            (a.steps_accepted, a.steps_rejected, a.events)
        );
        // The take-off step (the bed guard is zero at its start), the apex's and the
        // landing's compute the stages (the landing's step may also be the apex's).
        let saved = a.rhs_evals - l.rhs_evals;
        assert_eq!(saved % 3, 0, "rtol {rtol:e}");
        let full_steps = a.steps_accepted - saved / 3;
        eprintln!(
            "rtol {rtol:e}: {} accepted steps, {full_steps} with the dense stages; RHS {} → {}",
            a.steps_accepted, a.rhs_evals, l.rhs_evals
        );
        assert!((2..=3).contains(&full_steps), "rtol {rtol:e}: {full_steps}");
        if rtol == 1e-9 {
            assert!(rel_to_scipy(tl) < 1e-10, "{tl}");
        }
    }
}

/// With `dense_on_crossings`, the continuous output of a step without a sign change is the
/// cubic Hermite of the step ends (exported with 4 terms), that of a crossing step CONTD8 (8
/// terms, order 7): on the oscillator `y = cos t` with the guard `y`, the crossing step's
/// output is within 1e-9 of the exact solution at rtol 1e-10, the other steps' within the
/// Hermite's own error.
#[test]
fn dense_on_crossings_exports_contd8_only_on_crossing_steps() {
    use saltation::integrators::DenseStep;
    struct Osc;
    impl System for Osc {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, _t: f64, y: &[f64], d: &mut [f64]) {
            d[0] = y[1];
            d[1] = -y[0];
        }
        fn n_events(&self) -> usize {
            1
        }
        fn guards(&self, _t: f64, y: &[f64], g: &mut [f64]) {
            g[0] = y[0];
        }
    }
    let mut m = Dop853::new(Dop853Options {
        dense_on_crossings: true,
        ..Dop853Options::with_rtol(1e-10)
    });
    let mut ctr = Counters::default();
    m.start(&Osc, 0.0, &[1.0, 0.0], &mut ctr).unwrap();
    let (mut crossing, mut other) = (0, 0);
    let mut first = true;
    while Integrator::<Osc>::t(&m) < 6.0 {
        let y_start = Integrator::<Osc>::y(&m)[0];
        m.step(&Osc, 6.0, &mut ctr).unwrap();
        let d = DenseStep::<2>::of::<Osc>(&m);
        let (a, b) = (Integrator::<Osc>::t_prev(&m), Integrator::<Osc>::t(&m));
        // The first step after the start gets the stages too (the driver's settle grace reads
        // it; `a_geometric_rebound_into_the_next_bed_grain_…`).
        let crossed = std::mem::take(&mut first) || y_start * Integrator::<Osc>::y(&m)[0] <= 0.0;
        let err = (0..=16)
            .map(|k| {
                let t = a + (b - a) * k as f64 / 16.0;
                (d.eval(t)[0] - t.cos()).abs()
            })
            .fold(0.0, f64::max);
        if crossed {
            crossing += 1;
            assert_eq!(d.basis.terms, 8, "[{a}, {b}]");
            assert!(err < 1e-9, "crossing step [{a}, {b}]: {err:e}");
        } else {
            other += 1;
            assert_eq!(d.basis.terms, 4, "[{a}, {b}]");
        }
    }
    // cos t changes sign at π/2 and 3π/2 on [0, 6]; and the first step.
    assert_eq!(crossing, 3);
    assert!(other > 2);
}

/// `dense_on_crossings` on a system without events (the guards are never called): no dense
/// stages at all, 12 evaluations per accepted step instead of 15, and the same steps and end
/// state as with the stages (linear-drag projectile over 2 s, closed form to 1e-9 at rtol
/// 1e-10).
#[test]
fn dense_on_crossings_without_events_computes_no_stages() {
    let t_end = 2.0;
    let opts = Dop853Options::with_rtol(1e-10);
    let lazy = Dop853Options {
        dense_on_crossings: true,
        ..opts.clone()
    };
    let (ya, a) = solve(DRAG, Dop853::new(opts), &DRAG_Y0, t_end);
    let (yl, l) = solve(DRAG, Dop853::new(lazy), &DRAG_Y0, t_end);
    assert_eq!(ya, yl);
    assert_eq!(a.steps_accepted, l.steps_accepted);
    assert_eq!(a.rhs_evals - l.rhs_evals, 3 * a.steps_accepted);
    assert!(max_abs_diff(&yl, &DRAG.exact(DRAG_Y0, t_end)) < 1e-9);
}

/// The scene `text` run without trajectory output and with it (every step's continuous
/// output read: DOP853's dense stages on every step).
fn without_and_with_trajectories(
    text: &str,
) -> (saltation::sim::RunOutput, saltation::sim::RunOutput) {
    let run = |extra: &str| {
        let scene = saltation::scene::SceneFile::parse(&format!("{text}{extra}"))
            .unwrap()
            .validate()
            .unwrap();
        saltation::sim::run_scene(&scene).unwrap()
    };
    (
        run(""),
        run("[output]\ntrajectories = true\ndt_out = 0.01\n"),
    )
}

/// A lone grain's run without trajectory output reads DOP853's continuous output only at its
/// events, so it computes the three dense-output stages only on the steps across which a
/// guard changes sign ([`saltation::integrators::Reading::AtEvents`]). Reference: the same
/// scene with trajectory output (every step's output read, all stages computed). The steps
/// and events are the same bit for bit (every hop record equal), with fewer evaluations.
#[test]
fn a_lone_grain_without_trajectories_computes_dense_stages_only_at_events() {
    let text = "duration = 40.0\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\nslope = 0.005\n\
                critical_shear_velocity = 0.0168\n[grains]\ndiameter = 0.006\ndensity = 1080.0\n\
                count = 2\n[integrator]\nmethod = \"dop853\"\nrtol = 1e-6\n";
    let (lean, full) = without_and_with_trajectories(text);
    let mut hops = 0;
    for (a, b) in lean.grains.iter().zip(&full.grains) {
        assert_eq!(a.hops, b.hops, "the same hops, bit for bit");
        assert_eq!(a.integrator.steps_accepted, b.integrator.steps_accepted);
        assert_eq!(a.integrator.steps_rejected, b.integrator.steps_rejected);
        assert!(
            (a.integrator.rhs_evals as f64) < 0.95 * b.integrator.rhs_evals as f64,
            "{} against {} evaluations",
            a.integrator.rhs_evals,
            b.integrator.rhs_evals
        );
        hops += a.hops.len();
    }
    assert!(hops > 100, "{hops} hops");
}

/// A rebound off a geometric bed grain that heads into the next bed grain (`w ≤ 0`) meets the
/// bed guard twice in its first step: the reset leaves the gap a few 1e-15 m inside the first
/// grain, the grain leaves it, and the step ends inside the second. The guard has the same
/// sign at both ends, but the driver takes a fired guard's starting sign at `a + τ` (the
/// settle grace after a reset, read on the continuous output) and so locates the second
/// contact on that step: DOP853 must compute the dense stages on the first step after every
/// (re)start. Before, such steps got the cubic Hermite and the contact moved by 1e-8 s, and
/// every hop after it differed (found by a trial: 3 of 18 random geometric-bed scenes).
/// Reference: the same scene with trajectory output (every step's stages computed).
#[test]
fn a_geometric_rebound_into_the_next_bed_grain_gives_the_same_hops_without_trajectories() {
    let text = "seed = 940092\nduration = 7.0\n[flow]\nshear_velocity = 0.2049884610908091\n\
                depth = 0.09828833498223509\nslope = 0.02\n\
                critical_shear_velocity = 0.06489973319372641\n[grains]\n\
                diameter = 0.005782562792199089\ndensity = 2650.0\ncount = 3\n\
                [grains.release]\nschedule = \"paper\"\ninterval = 0.25040678072471434\n\
                jitter = 0.1\n[bed]\nmodel = \"geometric\"\nrestitution = 0.36328723188173007\n\
                friction = 0.04608738200121626\non_stop = \"rest\"\n[integrator]\n\
                atol = 7.842321004687748e-10\nmethod = \"dop853\"\nrtol = 0.008761719057137261\n";
    let (lean, full) = without_and_with_trajectories(text);
    let mut hops = 0;
    for (i, (a, b)) in lean.grains.iter().zip(&full.grains).enumerate() {
        assert_eq!(a.hops.len(), b.hops.len(), "grain {i}: as many hops");
        for (k, (ha, hb)) in a.hops.iter().zip(&b.hops).enumerate() {
            assert_eq!(ha, hb, "grain {i}, hop {k}: the same hop, bit for bit");
        }
        assert_eq!(a.integrator.steps_accepted, b.integrator.steps_accepted);
        assert_eq!(a.integrator.steps_rejected, b.integrator.steps_rejected);
        // Since 17 Dec a geometric-bed run reads the continuous output inside every step near
        // the bed grains (the dip check), so it computes the dense stages on every step with
        // trajectories or without: the same evaluations.
        assert_eq!(a.integrator.rhs_evals, b.integrator.rhs_evals);
        hops += a.hops.len();
    }
    assert!(hops > 60, "{hops} hops");
}
