//! Hairer's Rodas4 ([`Rodas`], issue 15): measured convergence orders of the solution and of
//! the dense output, tolerance proportionality, a stiff problem against Dopri5, events located
//! on the dense output, the finite-difference Jacobian against the analytic one, and the
//! grain's analytic Jacobian (`Flight::jacobian`) against central differences of its
//! right-hand side — each test naming its reference.

mod common;

use common::{integrate, loglog_slope, max_abs_diff};
use saltation::integrators::catalogue::{
    BouncingBall, ExponentialDecay, HarmonicOscillator, LinearDragProjectile,
};
use saltation::integrators::{
    Counters, Direction, Dopri5, Dopri5Options, FiredEvent, Integrator, ResetAction, Rodas,
    RodasOptions, Solver, SolverOptions, StepOutcome, System, ZenoGuard,
};
use saltation::physics::reference::Ref2002Params;
use saltation::physics::{DragLaw, Flight, Fluid, ForceSet, Grain, LiftModel, LogLaw, Roughness};

const G: f64 = 9.81;
const DECAY: ExponentialDecay = ExponentialDecay { lambda: 1.0 };
const OSC: HarmonicOscillator = HarmonicOscillator { omega: 1.0 };
const DRAG: LinearDragProjectile = LinearDragProjectile { g: 9.81, k: 2.0 };
const DRAG_Y0: [f64; 4] = [0.0, 0.0, 3.0, 5.0];

/// A catalogue problem with its (constant) analytic Jacobian, so that the convergence orders
/// are those of the method with an exact Jacobian (a Rosenbrock method's order conditions
/// assume one).
#[derive(Clone)]
struct WithJac<S> {
    sys: S,
    jac: Vec<f64>,
}

impl<S: System> System for WithJac<S> {
    fn dim(&self) -> usize {
        self.sys.dim()
    }
    fn rhs(&self, t: f64, y: &[f64], d: &mut [f64]) {
        self.sys.rhs(t, y, d)
    }
    fn jacobian(&self, _t: f64, _y: &[f64], jac: &mut [f64]) -> bool {
        jac.copy_from_slice(&self.jac);
        true
    }
}

fn osc() -> WithJac<HarmonicOscillator> {
    WithJac {
        sys: OSC,
        jac: vec![0.0, 1.0, -OSC.omega * OSC.omega, 0.0],
    }
}

fn drag() -> WithJac<LinearDragProjectile> {
    let k = DRAG.k;
    #[rustfmt::skip]
    let jac = vec![
        0.0, 0.0, 1.0, 0.0,
        0.0, 0.0, 0.0, 1.0,
        0.0, 0.0, -k, 0.0,
        0.0, 0.0, 0.0, -k,
    ];
    WithJac { sys: DRAG, jac }
}

fn decay() -> WithJac<ExponentialDecay> {
    WithJac {
        sys: DECAY,
        jac: vec![-DECAY.lambda],
    }
}

fn fixed(h: f64) -> Rodas {
    Rodas::new(RodasOptions {
        autonomous: true,
        ..RodasOptions::fixed(h)
    })
}

/// A named problem: what to run for an argument (a step, or which method).
type Case<A, R> = (&'static str, Box<dyn Fn(A) -> R>);

fn print_errors(label: &str, hs: &[f64], e: &[f64], slope: f64) {
    eprintln!("{label}: slope {slope:.3}");
    for (h, e) in hs.iter().zip(e) {
        eprintln!("  h = {h:.5}  error = {e:.3e}");
    }
}

/// Solves to `t_end` with no events; returns the final state and the work counters.
fn solve<S: System, I: Integrator<S> + Clone>(
    sys: S,
    method: I,
    y0: &[f64],
    t_end: f64,
) -> (Vec<f64>, Counters, I) {
    let mut s = Solver::new(sys, method, 0.0, y0, t_end, SolverOptions::default()).unwrap();
    assert_eq!(s.solve_until(|_| {}).unwrap(), StepOutcome::ReachedEnd);
    assert_eq!(s.t(), t_end);
    let (y, c) = (s.y().to_vec(), s.counters());
    (y, c, s.method().clone())
}

/// Fixed-step Rodas4 is fourth order (HNW II §IV.7: RODAS is of order 4): the global error at
/// `t_end` against the closed forms of the oscillator, the linear-drag projectile and the
/// decay (catalogue) falls with slope 4 in `h`.
#[test]
fn fixed_step_is_fourth_order() {
    let t_end = 10.0;
    let steps = [20usize, 28, 40, 56, 80];
    let hs: Vec<f64> = steps.iter().map(|n| t_end / *n as f64).collect();
    let problems: [Case<f64, f64>; 3] = [
        (
            "harmonic oscillator",
            Box::new(move |h| {
                let y = integrate(osc(), fixed(h), &[1.0, 0.0], t_end);
                max_abs_diff(&y, &OSC.exact([1.0, 0.0], t_end))
            }),
        ),
        (
            "linear-drag projectile",
            Box::new(move |h| {
                let y = integrate(drag(), fixed(h / 5.0), &DRAG_Y0, t_end / 5.0);
                max_abs_diff(&y, &DRAG.exact(DRAG_Y0, t_end / 5.0))
            }),
        ),
        (
            "exponential decay",
            Box::new(move |h| {
                let y = integrate(decay(), fixed(h / 2.0), &[1.0], t_end / 5.0);
                (y[0] - DECAY.exact(1.0, t_end / 5.0)).abs()
            }),
        ),
    ];
    for (name, err) in problems {
        let e: Vec<f64> = hs.iter().map(|h| err(*h)).collect();
        let slope = loglog_slope(&hs, &e);
        print_errors(name, &hs, &e, slope);
        assert!(
            (3.6..=4.6).contains(&slope),
            "{name}: measured order {slope:.3}, expected 4 (errors {e:?})"
        );
    }
}

/// Largest error of the dense output over one step from the exact initial value, at
/// θ = 0.1 … 0.9, against the closed-form solution.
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

/// The continuous output (`CONTRO` of rodas.f, "of order 3") has a local error O(h⁴) over one
/// step on the oscillator, the projectile and the decay (closed forms).
#[test]
fn dense_output_is_third_order() {
    let hs = [0.4, 0.28, 0.2, 0.14, 0.1];
    let cases: [Case<f64, f64>; 3] = [
        (
            "harmonic oscillator",
            Box::new(move |h| {
                local_dense_error(&osc(), &[1.0, 0.0], h, |t| {
                    OSC.exact([1.0, 0.0], t).to_vec()
                })
            }),
        ),
        (
            "linear-drag projectile",
            Box::new(move |h| {
                local_dense_error(&drag(), &DRAG_Y0, h / 2.0, |t| {
                    DRAG.exact(DRAG_Y0, t).to_vec()
                })
            }),
        ),
        (
            "exponential decay",
            Box::new(move |h| {
                local_dense_error(&decay(), &[1.0], h, |t| vec![DECAY.exact(1.0, t)])
            }),
        ),
    ];
    for (name, err) in cases {
        let e: Vec<f64> = hs.iter().map(|h| err(*h)).collect();
        let slope = loglog_slope(&hs, &e);
        print_errors(&format!("dense, {name}"), &hs, &e, slope);
        let order = slope - 1.0;
        assert!(
            (2.6..=3.8).contains(&order),
            "{name}: dense output order {order:.3}, expected 3 (local errors {e:?})"
        );
    }
}

/// Adaptive Rodas4 on the linear-drag projectile over 2 s (closed form): the error falls
/// monotonically with rtol over 1e-4 … 1e-10 and stays below 20·rtol relative to the
/// solution's scale (tolerance proportionality, HNW II §IV.7's work–precision tests).
#[test]
fn adaptive_error_falls_with_the_tolerance() {
    let t_end = 2.0;
    let exact = DRAG.exact(DRAG_Y0, t_end);
    let scale = exact.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let rtols = [1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10];
    let errs: Vec<f64> = rtols
        .iter()
        .map(|&r| {
            let opts = RodasOptions {
                autonomous: true,
                ..RodasOptions::with_rtol(r)
            };
            let (y, c, _) = solve(drag(), Rodas::new(opts), &DRAG_Y0, t_end);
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
        (0.6..=1.4).contains(&slope),
        "slope {slope:.3} (errors {errs:?})"
    );
    for w in errs.windows(2) {
        assert!(w[1] < w[0], "error does not fall with rtol: {errs:?}");
    }
    for (r, e) in rtols.iter().zip(&errs) {
        assert!(*e < 20.0 * r, "rtol {r:e}: error {e:e} exceeds 20·rtol");
    }
}

/// The stiff linear test problem `y' = λ(y − cos t) − sin t`, λ = −1e4, exact `y = cos t`
/// from `y(0) = 1` (HNW II §IV.1's `y' = −50(y − cos x)` made stiffer, in the form of
/// Prothero & Robinson 1974). Non-autonomous: Rodas forms `∂f/∂t` by a forward difference.
struct ProtheroRobinson {
    lambda: f64,
}

impl System for ProtheroRobinson {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, t: f64, y: &[f64], d: &mut [f64]) {
        d[0] = self.lambda * (y[0] - t.cos()) - t.sin();
    }
    fn jacobian(&self, _t: f64, _y: &[f64], jac: &mut [f64]) -> bool {
        jac[0] = self.lambda;
        true
    }
}

/// On the stiff Prothero–Robinson problem over [0, 10] at rtol 1e-6, Rodas4 (L-stable) takes
/// far fewer steps than Dopri5, whose step is held at its stability limit `|hλ| ≈ 3.3`
/// (HNW II §IV.1–2): measured in the test output, asserted with margin, and both reach the
/// exact `cos t` to within 10·rtol.
#[test]
fn stiff_problem_takes_far_fewer_steps_than_dopri5() {
    let sys = || ProtheroRobinson { lambda: -1e4 };
    let t_end = 10.0;
    let rtol = 1e-6;
    let (yr, cr, rodas) = solve(
        sys(),
        Rodas::new(RodasOptions::with_rtol(rtol)),
        &[1.0],
        t_end,
    );
    let (yd, cd, _) = solve(
        sys(),
        Dopri5::new(Dopri5Options::with_rtol(rtol)),
        &[1.0],
        t_end,
    );
    let exact = t_end.cos();
    let (er, ed) = ((yr[0] - exact).abs(), (yd[0] - exact).abs());
    eprintln!(
        "rodas: {} steps ({} rejected), {} rhs, {} jacobians, error {er:.2e}; dopri5: {} steps \
         ({} rejected), {} rhs, {} stiffness flags, error {ed:.2e}",
        cr.steps_accepted,
        cr.steps_rejected,
        cr.rhs_evals,
        cr.jacobian_evals,
        cd.steps_accepted,
        cd.steps_rejected,
        cd.rhs_evals,
        cd.stiffness_flags
    );
    assert!(er < 10.0 * rtol && ed < 10.0 * rtol, "{er:e} {ed:e}");
    assert_eq!(rodas.finite_difference_jacobians(), 0);
    assert!(
        (cr.steps_accepted * STEP_RATIO_MIN) < cd.steps_accepted,
        "rodas {} vs dopri5 {} steps",
        cr.steps_accepted,
        cd.steps_accepted
    );
    assert!(
        cr.rhs_evals * RHS_RATIO_MIN < cd.rhs_evals,
        "rodas {} vs dopri5 {} rhs",
        cr.rhs_evals,
        cd.rhs_evals
    );
}

/// Lower bounds of Dopri5/Rodas on the stiff problem (rtol 1e-6, λ = −1e4, [0, 10]):
/// measured steps 30_236/135 ≈ 224 and RHS evaluations 181_424/1_052 ≈ 172 (Rodas: 21
/// rejected steps, error 5.6e-8; Dopri5: 2012 stiffness flags, error 1.1e-7), with margin.
const STEP_RATIO_MIN: u64 = 100;
const RHS_RATIO_MIN: u64 = 50;

/// A projectile with linear drag thrown from the bed `z = 0`, stopping when it comes back
/// down (guard `z`, falling).
struct DragLanding(WithJac<LinearDragProjectile>);

impl System for DragLanding {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&self, t: f64, y: &[f64], d: &mut [f64]) {
        self.0.rhs(t, y, d)
    }
    fn jacobian(&self, t: f64, y: &[f64], jac: &mut [f64]) -> bool {
        self.0.jacobian(t, y, jac)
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

/// The landing of the drag projectile is located on the order-3 dense output close to the
/// exact root (closed form): within 10·rtol s at rtol 1e-6, 1e-8, 1e-10 (the trajectory is
/// not polynomial, so this tests the interpolant, not only the event machinery).
#[test]
fn landing_located_on_the_dense_output_matches_the_exact_time() {
    let exact = exact_landing_time();
    for rtol in [1e-6, 1e-8, 1e-10] {
        let opts = RodasOptions {
            autonomous: true,
            ..RodasOptions::with_rtol(rtol)
        };
        let mut s = Solver::new(
            DragLanding(drag()),
            Rodas::new(opts),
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
        assert!(
            (t - exact).abs() < 10.0 * rtol,
            "rtol {rtol:e}: {t} vs {exact}"
        );
    }
}

/// Bouncing ball with restitution 0.5 (catalogue; no analytic Jacobian, so the finite-
/// difference fallback runs): the impact times follow the closed-form geometric series
/// `t_k = t1 + Σ_{j<k} 2 e^j v1/g` to 1e-10 relative, the Zeno guard stops at the accumulation
/// time, and the continuous output of the step cut at the first impact stays valid on
/// `[t_prev, t_event]` (the free-fall parabola) — as `tests/dop853.rs` checks DOP853.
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
        Rodas::new(RodasOptions::with_rtol(1e-6)),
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
            (y[0] - (h - 0.5 * G * t * t)).abs() < 1e-12,
            "z({t}) = {}",
            y[0]
        );
        assert!((y[1] + G * t).abs() < 1e-11, "w({t}) = {}", y[1]);
    }
    assert_eq!(s.solve_until(|_| {}).unwrap(), StepOutcome::Stopped);
    assert!(s.last_event().zeno);
    let fd = s.method().finite_difference_jacobians();
    assert!(fd > 0 && fd == s.counters().jacobian_evals);
    let ball = s.system();
    let t1 = ball.first_impact(h);
    let v1 = G * t1;
    let mut expected = t1;
    for (k, t) in ball.impacts.iter().enumerate() {
        if k > 0 {
            expected += 2.0 * e.powi(k as i32) * v1 / G;
        }
        assert!(
            (t - expected).abs() < 1e-10 * expected,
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

/// The reference grain model "ref-2002" (`Ref2002Params::default()`, as `tests/physics.rs`
/// builds it) as a `Flight`.
fn ref_flight() -> Flight {
    let p = Ref2002Params::default();
    let flow = LogLaw::with_roughness(
        p.shear_velocity,
        p.kappa,
        Roughness::Rough,
        p.diameter,
        p.nu,
        None,
    )
    .unwrap();
    Flight::new(
        Grain {
            diameter: p.diameter,
            density: p.s * p.rho,
        },
        Fluid {
            density: p.rho,
            kinematic_viscosity: p.nu,
            gravity: p.g,
        },
        flow,
        ForceSet::default(),
        p.slope,
    )
}

/// A grain in flight as a system, with or without its analytic Jacobian.
struct FlightSys {
    flight: Flight,
    analytic: bool,
}

impl System for FlightSys {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&self, _t: f64, y: &[f64], d: &mut [f64]) {
        self.flight.rhs(y, d)
    }
    fn jacobian(&self, _t: f64, y: &[f64], jac: &mut [f64]) -> bool {
        if self.analytic {
            self.flight.jacobian(y, jac);
        }
        self.analytic
    }
}

/// The finite-difference Jacobian gives the same solution as the analytic one to about the
/// tolerance, and both reach the independent reference of the canonical `flight` problem
/// (SciPy's DOP853 at rtol 1e-13, `tests/common`: `y0 = [0, 0.012, 0.10, 0.10]`, t = 0.25 s)
/// to within 20·rtol relative, at rtol 1e-6 and 1e-9.
#[test]
fn finite_difference_jacobian_matches_the_analytic_one() {
    let y0 = [0.0, 0.012, 0.10, 0.10];
    let reference = common::reference::FLIGHT_STATE;
    let rel = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| ((x - y) / y).abs())
            .fold(0.0, f64::max)
    };
    for rtol in [1e-6, 1e-9] {
        let run = |analytic| {
            let opts = RodasOptions {
                autonomous: true,
                ..RodasOptions::with_rtol(rtol)
            };
            let sys = FlightSys {
                flight: ref_flight(),
                analytic,
            };
            solve(sys, Rodas::new(opts), &y0, 0.25)
        };
        let (ya, ca, ma) = run(true);
        let (yf, cf, mf) = run(false);
        let (d, ea, ef) = (rel(&ya, &yf), rel(&ya, &reference), rel(&yf, &reference));
        eprintln!(
            "rtol {rtol:e}: analytic {} steps {} rhs, fd {} steps {} rhs ({} fd jacobians); \
             analytic vs fd {d:.2e}, vs reference {ea:.2e} / {ef:.2e}",
            ca.steps_accepted,
            ca.rhs_evals,
            cf.steps_accepted,
            cf.rhs_evals,
            mf.finite_difference_jacobians()
        );
        assert_eq!(ma.finite_difference_jacobians(), 0);
        assert_eq!(mf.finite_difference_jacobians(), cf.jacobian_evals);
        assert!(d < 2.0 * rtol, "rtol {rtol:e}: analytic vs fd {d:e}");
        assert!(ea < 20.0 * rtol && ef < 20.0 * rtol, "{ea:e} {ef:e}");
    }
}

/// A deterministic uniform generator on [0, 1) (SplitMix64), for the random states below.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// `Flight::jacobian` agrees with a central difference of `Flight::rhs` (increment 1e-6 of
/// each component's scale; truncation and round-off both ~1e-10 relative) at 500 random
/// states per force set, for every drag law and lift model and with a free surface, away
/// from the kinks (`z ± D/2` inside `(z0, H)`): each entry within 1e-6 of the row's scale
/// `Σ_j |J_ij|·s_j` divided by `s_j` (state scales `s = [1 cm, 1 cm, 0.5 m/s, 0.5 m/s]`).
#[test]
fn flight_jacobian_matches_central_differences() {
    let base = ref_flight();
    let d = base.grain.diameter;
    let z0 = base.flow.z0;
    let depth = 0.05;
    let surface = LogLaw::new(base.flow.shear_velocity, base.flow.kappa, z0, Some(depth));
    let mut cases = Vec::new();
    for drag in [
        DragLaw::CliftGauvin,
        DragLaw::SchillerNaumann,
        DragLaw::Constant(0.45),
    ] {
        for lift in [
            LiftModel::None,
            LiftModel::WibergSmith { coefficient: 0.2 },
            LiftModel::Saffman { alpha: 20.0 },
        ] {
            for flow in [base.flow, surface] {
                let forces = ForceSet {
                    drag,
                    lift,
                    added_mass_coefficient: 0.5,
                };
                cases.push(Flight::new(base.grain, base.fluid, flow, forces, 0.01));
            }
        }
    }
    // A 50 µm grain too (viscous drag, Re ≪ 1).
    let tiny = Grain {
        diameter: 50e-6,
        density: 2650.0,
    };
    let flow = LogLaw::new(0.02, 0.41, 50e-6 / 30.0, None);
    cases.push(Flight::new(
        tiny,
        base.fluid,
        flow,
        ForceSet::default(),
        0.0,
    ));
    let scale = [0.01, 0.01, 0.5, 0.5];
    let mut rng = SplitMix(15);
    let mut worst = 0.0f64;
    for f in &cases {
        let d_case = f.grain.diameter;
        let z_lo = f.flow.z0 + 0.5 * d_case;
        let z_hi = f.flow.depth.map_or(0.08, |h| h - 0.5 * d_case);
        for _ in 0..500 {
            let z = z_lo + (z_hi - z_lo) * (0.01 + 0.98 * rng.next());
            let y = [
                rng.range(-0.1, 0.1),
                z,
                rng.range(-0.2, 0.8),
                rng.range(-0.5, 0.5),
            ];
            let mut jac = [0.0; 16];
            f.jacobian(&y, &mut jac);
            for i in 0..4 {
                let row: f64 = (0..4).map(|j| jac[4 * i + j].abs() * scale[j]).sum();
                for j in 0..4 {
                    let mut eps = 1e-6 * scale[j];
                    if j == 1 {
                        // Stay on one side of the kinks.
                        eps = eps.min(0.005 * (z - z_lo).min(z_hi - z));
                    }
                    let (mut yp, mut ym) = (y, y);
                    yp[j] += eps;
                    ym[j] -= eps;
                    let (mut fp, mut fm) = ([0.0; 4], [0.0; 4]);
                    f.rhs(&yp, &mut fp);
                    f.rhs(&ym, &mut fm);
                    let fd = (fp[i] - fm[i]) / (yp[j] - ym[j]);
                    let e = (jac[4 * i + j] - fd).abs() * scale[j] / row.max(1e-300);
                    worst = worst.max(e);
                    assert!(
                        e < 1e-6,
                        "{:?} at {y:?}: J[{i}][{j}] = {} vs central difference {fd} ({e:e})",
                        f.forces,
                        jac[4 * i + j]
                    );
                }
            }
        }
    }
    eprintln!(
        "worst relative disagreement {worst:.2e} over {} force sets (D = {d} m)",
        cases.len()
    );
}

/// At the kinks of the right-hand side `Flight::jacobian` is the one-sided derivative its
/// documentation names: the side below at the log law's floor (`z = z0` for drag, `z − D/2 =
/// z0` for Wiberg–Smith's bottom velocity), the side above at the surface (`z = H`, `z + D/2 =
/// H`). Checked against one-sided differences of `Flight::rhs` on that side (and shown to
/// differ from the other side's). Binary-exact `z0 = 2⁻¹³`, `D = 2⁻⁸`, `H = 2⁻⁵` m, so that
/// `z ± D/2` lands exactly on the kink.
#[test]
fn flight_jacobian_is_one_sided_at_the_kinks() {
    let base = ref_flight();
    let (z0, d, depth) = (2f64.powi(-13), 2f64.powi(-8), 2f64.powi(-5));
    let grain = Grain {
        diameter: d,
        density: 2650.0,
    };
    let flow = LogLaw::new(0.05, 0.41, z0, Some(depth));
    let make = |lift| {
        let forces = ForceSet {
            lift,
            ..ForceSet::default()
        };
        Flight::new(grain, base.fluid, flow, forces, 0.0)
    };
    let ws = LiftModel::WibergSmith { coefficient: 0.2 };
    // (name, flight, z, side: −1 below, +1 above)
    let cases = [
        ("drag at z = z0", make(LiftModel::None), z0, -1.0),
        ("lift bottom at z − D/2 = z0", make(ws), z0 + 0.5 * d, -1.0),
        ("drag at z = H", make(LiftModel::None), depth, 1.0),
        ("lift top at z + D/2 = H", make(ws), depth - 0.5 * d, 1.0),
    ];
    for (name, f, z, side) in cases {
        let y = [0.0, z, 0.05, 0.02];
        let mut jac = [0.0; 16];
        f.jacobian(&y, &mut jac);
        let one_sided = |s: f64| {
            let eps = 1e-9 * s;
            let mut yp = y;
            yp[1] += eps;
            let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
            f.rhs(&yp, &mut a);
            f.rhs(&y, &mut b);
            [(a[2] - b[2]) / eps, (a[3] - b[3]) / eps]
        };
        let (this, other) = (one_sided(side), one_sided(-side));
        eprintln!(
            "{name}: J[·][z] = ({:.6e}, {:.6e}), this side ({:.6e}, {:.6e}), other side \
             ({:.6e}, {:.6e})",
            jac[9], jac[13], this[0], this[1], other[0], other[1]
        );
        for (k, row) in [9, 13].into_iter().enumerate() {
            let scale = jac[row].abs().max(this[k].abs()).max(other[k].abs());
            assert!(
                (jac[row] - this[k]).abs() <= 1e-4 * scale,
                "{name}: J = {} vs one-sided {}",
                jac[row],
                this[k]
            );
        }
        let differs =
            (0..2).any(|k| (this[k] - other[k]).abs() > 1e-2 * this[k].abs().max(other[k].abs()));
        assert!(differs, "{name}: no kink seen ({this:?} vs {other:?})");
    }
}
