//! `method = "auto"` ([`Auto`], issue 15): it switches to Rodas on a stiff problem and not on a
//! non-stiff one, switches back when the stiffness fades, agrees with the fixed methods and
//! with the closed forms within tolerance, locates events and applies resets across a switch,
//! and is deterministic (a clone mid-run continues bit for bit). References: the closed forms
//! of the Prothero–Robinson problem (Prothero & Robinson 1974) and of the catalogue problems.

use saltation::integrators::catalogue::{HarmonicOscillator, LinearDragProjectile};
use saltation::integrators::{
    Active, Auto, AutoOptions, Counters, Direction, Dopri5, Dopri5Options, FiredEvent, Integrator,
    Method, ResetAction, Rodas, RodasOptions, Solver, SolverOptions, StepOutcome, System,
};
use saltation::studies::canonical::{solve, Problem};

/// `y' = λ(t)(y − cos t) − sin t`, exact `y = cos t` from `y(0) = 1` whatever `λ(t)`
/// (Prothero & Robinson 1974), with `λ(t) = λ0 e^{−decay·t}` (decay 0: the constant λ of
/// `tests/rodas.rs`). Optional events: guard 0 `y` (both directions, observed: the zeros of
/// the solution), guard 1 `t − t_jump` (rising: the state jumps by `+jump`, after which the
/// exact solution is `cos t + jump·exp(∫_{t_jump}^t λ)`).
#[derive(Clone)]
struct Pr {
    lambda0: f64,
    decay: f64,
    t_jump: Option<f64>,
    jump: f64,
    zeros: Vec<f64>,
}

impl Pr {
    fn new(lambda0: f64, decay: f64) -> Self {
        Self {
            lambda0,
            decay,
            t_jump: None,
            jump: 0.0,
            zeros: Vec::new(),
        }
    }
    fn lambda(&self, t: f64) -> f64 {
        self.lambda0 * (-self.decay * t).exp()
    }
    /// The closed form at `t`.
    fn exact(&self, t: f64) -> f64 {
        match self.t_jump {
            Some(tj) if t >= tj => {
                // ∫_{tj}^t λ0 e^{−d s} ds = (λ0/d)(e^{−d tj} − e^{−d t}).
                let int = if self.decay == 0.0 {
                    self.lambda0 * (t - tj)
                } else {
                    self.lambda0 / self.decay * ((-self.decay * tj).exp() - (-self.decay * t).exp())
                };
                t.cos() + self.jump * int.exp()
            }
            _ => t.cos(),
        }
    }
}

impl System for Pr {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, t: f64, y: &[f64], d: &mut [f64]) {
        d[0] = self.lambda(t) * (y[0] - t.cos()) - t.sin();
    }
    fn jacobian(&self, t: f64, _y: &[f64], jac: &mut [f64]) -> bool {
        jac[0] = self.lambda(t);
        true
    }
    fn n_events(&self) -> usize {
        if self.t_jump.is_some() {
            2
        } else {
            0
        }
    }
    fn event_direction(&self, k: usize) -> Direction {
        if k == 0 {
            Direction::Both
        } else {
            Direction::Rising
        }
    }
    fn guards(&self, t: f64, y: &[f64], g: &mut [f64]) {
        g[0] = y[0];
        g[1] = t - self.t_jump.unwrap_or(f64::INFINITY);
    }
    fn reset(&mut self, t: f64, y: &mut [f64], fired: &[FiredEvent]) -> ResetAction {
        if fired.iter().any(|f| f.index == 1) {
            y[0] += self.jump;
            return ResetAction::Restart;
        }
        self.zeros.push(t);
        ResetAction::Observe
    }
}

fn run<S: System, I: Integrator<S> + Clone>(sys: S, m: I, y0: &[f64], t_end: f64) -> Solver<S, I> {
    let mut s = Solver::new(sys, m, 0.0, y0, t_end, SolverOptions::default()).unwrap();
    assert_eq!(s.solve_until(|_| {}).unwrap(), StepOutcome::ReachedEnd);
    s
}

fn auto(rtol: f64) -> Auto {
    Auto::new(AutoOptions::with_rtol(rtol))
}

fn show(label: &str, c: Counters, err: f64) {
    eprintln!(
        "{label}: {} steps ({} rejected), {} rhs, {} jacobians, {} stiffness flags, {} switches, \
         error {err:.2e}",
        c.steps_accepted,
        c.steps_rejected,
        c.rhs_evals,
        c.jacobian_evals,
        c.stiffness_flags,
        c.method_switches
    );
}

/// On the stiff Prothero–Robinson problem (λ = −1e4, [0, 10], rtol 1e-6) auto switches to
/// Rodas once, early, and stays: it takes a small multiple of Rodas' steps and far fewer than
/// Dopri5 (measured: see the test output), with the error of both within 10·rtol of `cos t`.
#[test]
fn switches_to_rodas_on_a_stiff_problem() {
    let rtol = 1e-6;
    let t_end: f64 = 10.0;
    let exact = t_end.cos();
    let sa = run(Pr::new(-1e4, 0.0), auto(rtol), &[1.0], t_end);
    let sr = run(
        Pr::new(-1e4, 0.0),
        Rodas::new(RodasOptions::with_rtol(rtol)),
        &[1.0],
        t_end,
    );
    let sd = run(
        Pr::new(-1e4, 0.0),
        Dopri5::new(Dopri5Options::with_rtol(rtol)),
        &[1.0],
        t_end,
    );
    let (ca, cr, cd) = (sa.counters(), sr.counters(), sd.counters());
    let (ea, er, ed) = (
        (sa.y()[0] - exact).abs(),
        (sr.y()[0] - exact).abs(),
        (sd.y()[0] - exact).abs(),
    );
    show("auto", ca, ea);
    show("rodas", cr, er);
    show("dopri5", cd, ed);
    assert_eq!(ca.method_switches, 1, "one switch, to Rodas");
    assert_eq!(sa.method().active(), Active::Stiff);
    assert!(ea < 10.0 * rtol, "auto error {ea:e}");
    // Dopri5 until the first flag (15 stiff steps and the transient), then Rodas.
    assert!(
        ca.steps_accepted < cr.steps_accepted + 200,
        "{ca:?} vs {cr:?}"
    );
    assert!(
        20 * ca.steps_accepted < cd.steps_accepted,
        "{ca:?} vs {cd:?}"
    );
    assert!(10 * ca.rhs_evals < cd.rhs_evals, "{ca:?} vs {cd:?}");
}

/// On non-stiff problems (the harmonic oscillator over 20 periods, the linear-drag projectile)
/// auto never switches and is Dopri5 step for step: the same states bit for bit, the same
/// steps, and two RHS evaluations more (the stiff method's start).
#[test]
fn does_not_switch_on_non_stiff_problems() {
    let osc = HarmonicOscillator { omega: 1.0 };
    let drag = LinearDragProjectile { g: 9.81, k: 2.0 };
    for rtol in [1e-4, 1e-8] {
        let t_end = 40.0 * std::f64::consts::PI;
        let sa = run(osc, auto(rtol), &[1.0, 0.0], t_end);
        let sd = run(
            osc,
            Dopri5::new(Dopri5Options::with_rtol(rtol)),
            &[1.0, 0.0],
            t_end,
        );
        let (ca, cd) = (sa.counters(), sd.counters());
        assert_eq!(ca.method_switches, 0);
        assert_eq!(sa.y(), sd.y());
        assert_eq!(ca.steps_accepted, cd.steps_accepted);
        assert_eq!(ca.steps_rejected, cd.steps_rejected);
        assert_eq!(ca.rhs_evals, cd.rhs_evals + 2);
        let e = (sa.y()[0] - osc.exact([1.0, 0.0], t_end)[0]).abs();
        assert!(e < 1e3 * rtol, "oscillator at rtol {rtol:e}: error {e:e}");

        let y0 = [0.0, 0.0, 3.0, 5.0];
        let sa = run(drag, auto(rtol), &y0, 2.0);
        let sd = run(drag, Dopri5::new(Dopri5Options::with_rtol(rtol)), &y0, 2.0);
        assert_eq!(sa.counters().method_switches, 0);
        assert_eq!(sa.y(), sd.y());
    }
}

/// With a stiffness that fades (λ = −1e4·e^{−2t}: stiff until |λ| reaches a few tens near
/// t ≈ 3), auto goes to Rodas and comes back to Dopri5, and ends on Dopri5 with the error
/// within 10·rtol of `cos t`. The hysteresis bounds the round trips (measured 1).
#[test]
fn switches_back_when_the_stiffness_fades() {
    let rtol = 1e-6;
    let t_end: f64 = 10.0;
    let sys = Pr::new(-1e4, 2.0);
    let sa = run(sys.clone(), auto(rtol), &[1.0], t_end);
    let ca = sa.counters();
    let e = (sa.y()[0] - t_end.cos()).abs();
    show("auto, fading stiffness", ca, e);
    assert_eq!(sa.method().active(), Active::Explicit);
    assert!(
        ca.method_switches >= 2 && ca.method_switches.is_multiple_of(2),
        "{ca:?}"
    );
    assert!(ca.method_switches <= 6, "flip-flopping: {ca:?}");
    assert!(e < 10.0 * rtol, "error {e:e}");
}

/// Events and resets across switches: on the fading-stiffness problem with a jump of the
/// state at t = 4 (after the switch back) and the zeros of `y` observed, every zero is
/// located at the closed form's zero (bisection on the exact solution) to 1e-6 s and the final
/// state agrees with the closed form to 10·rtol; so in the constant-λ stiff variant (zeros
/// located on Rodas' continuous output, the jump applied while on Rodas).
#[test]
fn events_and_resets_work_across_switches() {
    let rtol = 1e-7;
    let t_end: f64 = 10.0;
    // (decay, jump time, method at the end): the constant-λ case also leaves Rodas for the
    // fast transient after the jump (Rodas' steps are then inside Dopri5's stability region)
    // and comes back once it has decayed — an odd number of switches.
    for (decay, t_jump, end) in [(2.0, 4.0, Active::Explicit), (0.0, 5.0, Active::Stiff)] {
        let mut sys = Pr::new(-1e4, decay);
        sys.t_jump = Some(t_jump);
        sys.jump = 0.5;
        let s = run(sys.clone(), auto(rtol), &[1.0], t_end);
        let c = s.counters();
        let e = (s.y()[0] - sys.exact(t_end)).abs();
        show(&format!("auto with events, decay {decay}"), c, e);
        assert_eq!(s.method().active(), end, "{c:?}");
        let parity = u64::from(end == Active::Stiff);
        assert!(
            c.method_switches >= 1 && c.method_switches % 2 == parity,
            "{c:?}"
        );
        assert!(c.method_switches <= 6, "flip-flopping: {c:?}");
        assert!(e < 10.0 * rtol, "final error {e:e}");
        let zeros = &s.system().zeros;
        // Zeros of the exact solution: bisection on sign changes over a fine grid.
        let mut exact = Vec::new();
        let n = 100_000;
        for i in 0..n {
            let (a, b) = (
                t_end * i as f64 / n as f64,
                t_end * (i + 1) as f64 / n as f64,
            );
            let (fa, fb) = (sys.exact(a), sys.exact(b));
            if fa * fb < 0.0 {
                let (mut lo, mut hi) = (a, b);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if (sys.exact(mid) * fa) > 0.0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                exact.push(0.5 * (lo + hi));
            }
        }
        assert_eq!(zeros.len(), exact.len(), "{zeros:?} vs {exact:?}");
        for (z, x) in zeros.iter().zip(&exact) {
            assert!((z - x).abs() < 1e-6, "zero at {z} vs exact {x}");
        }
    }
}

/// Same inputs, same bytes: two runs agree bit for bit, and a clone taken mid-run (a
/// checkpoint, after the switch to Rodas) continues exactly as the original.
#[test]
fn is_deterministic_and_checkpointable() {
    let mk = || {
        let mut p = Pr::new(-1e4, 2.0);
        p.t_jump = Some(4.0);
        p.jump = 0.5;
        Solver::new(p, auto(1e-6), 0.0, &[1.0], 10.0, SolverOptions::default()).unwrap()
    };
    let mut a = mk();
    let mut b = mk();
    while a.t() < 1.0 {
        a.step().unwrap();
        b.step().unwrap();
    }
    assert_eq!(a.method().active(), Active::Stiff);
    let mut c = Solver::clone(&a);
    for s in [&mut a, &mut b, &mut c] {
        assert_eq!(s.solve_until(|_| {}).unwrap(), StepOutcome::ReachedEnd);
    }
    assert_eq!(a.y(), b.y());
    assert_eq!(a.y(), c.y());
    assert_eq!(a.counters(), b.counters());
    assert_eq!(a.counters(), c.counters());
    assert_eq!(a.system().zeros, c.system().zeros);
}

/// On the canonical "hop" and "flight" problems (`bench-problem`) auto stays on Dopri5: the
/// landing time, the state and the steps are Dopri5's exactly.
#[test]
fn grain_problems_stay_on_dopri5() {
    for problem in [Problem::Hop, Problem::Flight] {
        for rtol in [1e-6, 1e-10] {
            let atol = rtol * 1e-3;
            let a = solve(problem, Method::Auto { rtol, atol }).unwrap();
            let d = solve(problem, Method::Dopri5 { rtol, atol }).unwrap();
            assert_eq!(a.integrator, "auto");
            assert_eq!(a.state, d.state);
            assert_eq!(a.event_time, d.event_time);
            assert_eq!(a.steps_accepted, d.steps_accepted);
            assert_eq!(a.rhs_evals, d.rhs_evals + 2);
        }
    }
}
