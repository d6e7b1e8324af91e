//! Event detection, location and resets (issue 2), on problems whose event times are known in
//! closed form.

mod common;

use proptest::prelude::*;
use saltation::integrators::catalogue::{BouncingBall, HarmonicOscillator};
use saltation::integrators::{
    Direction, Dopri5, Dopri5Options, EventOptions, FiredEvent, IntegrationError, Integrator,
    ResetAction, Rk4, Solver, SolverOptions, StepOutcome, StormerVerlet, System, ZenoAction,
    ZenoGuard,
};

const G: f64 = 9.81;

fn drop_time<I: Integrator<BouncingBall>>(method: I, h: f64) -> f64 {
    let mut s = Solver::new(
        BouncingBall::new(G, 0.0),
        method,
        0.0,
        &[h, 0.0],
        10.0,
        SolverOptions::default(),
    )
    .unwrap();
    assert_eq!(s.solve_until(|_| {}).unwrap(), StepOutcome::Stopped);
    let rec = s.last_event();
    assert_eq!(
        rec.fired,
        vec![FiredEvent {
            index: 0,
            direction: Direction::Falling
        }]
    );
    assert_eq!(s.t(), rec.t);
    rec.t
}

/// A ball dropped from height h hits z = 0 at √(2h/g) (closed form) to 1e-12 relative, with
/// every method: the trajectory is a quadratic, which all three integrate and interpolate
/// exactly, so what is tested is the event machinery.
#[test]
fn dropped_ball_hits_the_floor_at_the_closed_form_time() {
    let h = 1.0;
    let exact = (2.0 * h / G).sqrt();
    for (name, t) in [
        ("rk4", drop_time(Rk4::new(1e-2), h)),
        (
            "dopri5",
            drop_time(Dopri5::new(Dopri5Options::with_rtol(1e-8)), h),
        ),
        ("verlet", drop_time(StormerVerlet::with_dt(1e-2), h)),
    ] {
        assert!(
            ((t - exact) / exact).abs() < 1e-12,
            "{name}: {t} vs {exact}"
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// The same for random heights and steps: location does not depend on where steps fall.
    #[test]
    fn drop_time_is_exact_for_any_height_and_step(h in 1e-4f64..100.0, dt in 1e-3f64..0.3) {
        let exact = (2.0 * h / G).sqrt();
        let t = drop_time(Rk4::new(dt), h);
        prop_assert!(((t - exact) / exact).abs() < 1e-12, "rk4 {} vs {}", t, exact);
        let t = drop_time(StormerVerlet::with_dt(dt), h);
        prop_assert!(((t - exact) / exact).abs() < 1e-12, "verlet {} vs {}", t, exact);
    }
}

/// Bouncing ball with restitution e: impact times form the exact geometric series
/// `t_k = t1 + Σ_{j<k} 2 e^j v1/g`, and the Zeno guard (10 events within 1e-7 s) stops it at
/// the accumulation time `t∞ = t1 + 2 e v1/(g(1−e))` (closed form; the time still left after
/// the guard trips is bounded by its window) instead of looping forever.
#[test]
fn bouncing_ball_impacts_form_the_geometric_series_and_zeno_stops_at_t_infinity() {
    let (h, e): (f64, f64) = (1.0, 0.5);
    let opts = SolverOptions {
        zeno: Some(ZenoGuard {
            max_events: 10,
            window: 1e-7,
        }),
        ..SolverOptions::default()
    };
    fn run<I: Integrator<BouncingBall>>(method: I, opts: SolverOptions) -> (BouncingBall, f64) {
        let mut s = Solver::new(
            BouncingBall::new(G, 0.5),
            method,
            0.0,
            &[1.0, 0.0],
            100.0,
            opts,
        )
        .unwrap();
        assert_eq!(s.solve_until(|_| {}).unwrap(), StepOutcome::Stopped);
        assert!(s.last_event().zeno);
        (s.system().clone(), s.t())
    }
    for (name, (ball, t_stop)) in [
        ("rk4", run(Rk4::new(1e-2), opts)),
        (
            "dopri5",
            run(Dopri5::new(Dopri5Options::with_rtol(1e-6)), opts),
        ),
        ("verlet", run(StormerVerlet::with_dt(1e-2), opts)),
    ] {
        let t1 = ball.first_impact(h);
        let v1 = G * t1;
        let mut expected = t1;
        for (k, t) in ball.impacts.iter().enumerate() {
            if k > 0 {
                expected += 2.0 * e.powi(k as i32) * v1 / G;
            }
            assert!(
                (t - expected).abs() < 1e-12 * expected,
                "{name}: impact {k} at {t}, series {expected}"
            );
        }
        let t_inf = ball.accumulation_time(h);
        // Trips when flights fall to ~5e-8 s: about 24 + 9 impacts.
        assert!(
            (30..=36).contains(&ball.impacts.len()),
            "{name}: {} impacts",
            ball.impacts.len()
        );
        assert!(
            t_stop <= t_inf && t_inf - t_stop <= 1e-7,
            "{name}: stopped at {t_stop}, t∞ = {t_inf}"
        );
    }
}

/// The other two Zeno outcomes: an error naming the time, or a mode switch (the ball comes to
/// rest) after which integration goes on to the end.
#[test]
fn zeno_guard_error_and_switch_mode() {
    let opts = SolverOptions::default();
    let mut ball = BouncingBall::new(G, 0.5);
    ball.zeno_action = ZenoAction::Error;
    let mut s = Solver::new(ball, Rk4::new(1e-2), 0.0, &[1.0, 0.0], 5.0, opts).unwrap();
    match s.solve_until(|_| {}) {
        Err(IntegrationError::Zeno {
            t,
            events: 10,
            window,
        }) => {
            assert_eq!(window, 1e-6);
            assert!((t - BouncingBall::new(G, 0.5).accumulation_time(1.0)).abs() < 1e-6);
        }
        other => panic!("expected a Zeno error, got {other:?}"),
    }
    let mut ball = BouncingBall::new(G, 0.5);
    ball.zeno_action = ZenoAction::SwitchMode;
    let mut s = Solver::new(ball, Rk4::new(1e-2), 0.0, &[1.0, 0.0], 5.0, opts).unwrap();
    // At rest on the floor the guard is exactly 0 and stays 0 (undecided), so nothing fires.
    let mut resting_events = 0;
    let end = s
        .solve_until(|r| {
            if r.t > 1.5 {
                resting_events += 1
            }
        })
        .unwrap();
    assert_eq!(end, StepOutcome::ReachedEnd);
    assert_eq!(s.t(), 5.0);
    assert_eq!(resting_events, 0);
    // Free fall from rest at z = 0 would go below the floor; the mode switch set a = −g still,
    // so the state is the free fall from (t_zeno, 0, 0): z(5) = −½g(5 − t_zeno)²,
    // w(5) = −g(5 − t_zeno) (RK4 is exact on a quadratic), with t_zeno the accumulation time
    // t∞ of the impacts to the Zeno window, 1e-6 s (as in the error case above). Checks that
    // the restart used the switched state, with its numbers.
    let t_inf = BouncingBall::new(G, 0.5).accumulation_time(1.0);
    let fall = 5.0 - t_inf;
    let (z, w) = (s.y()[0], s.y()[1]);
    assert!(
        (z + 0.5 * G * fall * fall).abs() <= G * fall * 1e-6 + 1e-9,
        "z = {z} vs {}",
        -0.5 * G * fall * fall
    );
    assert!(
        (w + G * fall).abs() <= G * 1e-6 + 1e-9,
        "w = {w} vs {}",
        -G * fall
    );
}

/// A guard of `y` with its direction filter.
type Guard = (Direction, Box<dyn Fn(f64) -> f64>);

/// Test system: `y' = 1` (so `y = t`) with arbitrary guards of `(t, y)`.
struct Clock {
    guards: Vec<Guard>,
    action: ResetAction,
    fired: Vec<(f64, Vec<FiredEvent>)>,
}

impl Clock {
    fn new(action: ResetAction, guards: Vec<Guard>) -> Self {
        Self {
            guards,
            action,
            fired: Vec::new(),
        }
    }
}

impl System for Clock {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, _t: f64, _y: &[f64], dydt: &mut [f64]) {
        dydt[0] = 1.0;
    }
    fn n_events(&self) -> usize {
        self.guards.len()
    }
    fn event_direction(&self, k: usize) -> Direction {
        self.guards[k].0
    }
    fn guards(&self, _t: f64, y: &[f64], g: &mut [f64]) {
        for (k, (_, f)) in self.guards.iter().enumerate() {
            g[k] = f(y[0]);
        }
    }
    fn reset(&mut self, t: f64, _y: &mut [f64], fired: &[FiredEvent]) -> ResetAction {
        self.fired.push((t, fired.to_vec()));
        self.action
    }
}

struct Fired {
    fired: Vec<(f64, Vec<FiredEvent>)>,
}

fn run_clock(clock: Clock, dt: f64, t_end: f64, samples: usize) -> Fired {
    let opts = SolverOptions {
        events: EventOptions {
            samples,
            ..EventOptions::default()
        },
        ..SolverOptions::default()
    };
    let mut s = Solver::new(clock, Rk4::new(dt), 0.0, &[0.0], t_end, opts).unwrap();
    s.solve_until(|_| {}).unwrap();
    Fired {
        fired: s.system().fired.clone(),
    }
}

fn g(f: impl Fn(f64) -> f64 + 'static) -> Box<dyn Fn(f64) -> f64> {
    Box::new(f)
}

/// Guards crossing at the same instant (and one within the time tolerance) are reported as
/// one event, sorted by index; a guard crossing later is its own event.
#[test]
fn simultaneous_events_are_reported_together_in_index_order() {
    let clock = Clock::new(
        ResetAction::Restart,
        vec![
            (Direction::Both, g(|y| 2.0 * (y - 0.55))),
            (Direction::Rising, g(|y| y - 0.55)),
            (Direction::Both, g(|y| y - 0.56)),
            (Direction::Falling, g(|y| 0.55 + 1e-16 - y)),
        ],
    );
    let c = run_clock(clock, 0.1, 1.0, 0);
    assert_eq!(c.fired.len(), 2, "{:?}", c.fired);
    let (t, ref f) = c.fired[0];
    assert!((t - 0.55).abs() < 1e-14);
    let idx: Vec<usize> = f.iter().map(|e| e.index).collect();
    assert_eq!(idx, vec![0, 1, 3]);
    assert_eq!(f[2].direction, Direction::Falling);
    assert_eq!(f[0].direction, Direction::Rising);
    assert!((c.fired[1].0 - 0.56).abs() < 1e-14);
    assert_eq!(
        c.fired[1].1,
        vec![FiredEvent {
            index: 2,
            direction: Direction::Rising
        }]
    );
}

/// A guard that is exactly zero at t0 does not fire there (it is the initial condition); one
/// that starts at zero and comes back later fires then. Here q = sin t: zero at t = 0, falling
/// through zero at t = π.
#[test]
fn guard_zero_at_t0_does_not_fire_but_its_later_crossing_does() {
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
    let sys = Osc(HarmonicOscillator { omega: 1.0 }, Vec::new());
    let mut s = Solver::new(
        sys,
        Dopri5::new(Dopri5Options::with_rtol(1e-12)),
        0.0,
        &[0.0, 1.0],
        4.0,
        SolverOptions::default(),
    )
    .unwrap();
    s.solve_until(|_| {}).unwrap();
    let times = &s.system().1;
    assert_eq!(times.len(), 1, "{times:?}");
    assert!(
        (times[0] - std::f64::consts::PI).abs() < 1e-10,
        "{}",
        times[0]
    );
}

/// A crossing inside the very last step (ending on t_end) is found.
#[test]
fn event_in_the_last_step_is_found() {
    let clock = Clock::new(
        ResetAction::Restart,
        vec![(Direction::Rising, g(|y| y - 0.999))],
    );
    let c = run_clock(clock, 0.1, 1.0, 0);
    assert_eq!(c.fired.len(), 1);
    assert!((c.fired[0].0 - 0.999).abs() < 1e-14);
}

/// A guard that touches zero and turns back never fires — also when a step lands exactly on
/// the touching point — and a landing exactly on a true root fires once, at the root.
#[test]
fn touching_guard_does_not_fire_and_a_root_on_a_step_end_fires_once() {
    let clock = Clock::new(
        ResetAction::Restart,
        vec![
            (Direction::Both, g(|y| (y - 0.5) * (y - 0.5))),
            (Direction::Both, g(|y| 0.5 - y)),
        ],
    );
    // dt = 0.25: steps end at 0.5 exactly.
    let c = run_clock(clock, 0.25, 1.0, 0);
    assert_eq!(c.fired.len(), 1, "{:?}", c.fired);
    assert_eq!(c.fired[0].0, 0.5);
    assert_eq!(
        c.fired[0].1,
        vec![FiredEvent {
            index: 1,
            direction: Direction::Falling
        }]
    );
}

/// Two crossings inside one step cancel at the step ends; interior samples of the continuous
/// output find them (the default, 0 samples, does not: a documented limitation).
#[test]
fn interior_samples_catch_a_double_crossing_within_one_step() {
    let guards = || vec![(Direction::Falling, g(|y| (y - 1.0) * (y - 1.0) - 0.01))];
    // dt = 0.75: the step [0.75, 1.5] holds both roots, 0.9 and 1.1; 3 samples put one at
    // 0.9375, inside.
    let c = run_clock(Clock::new(ResetAction::Observe, guards()), 0.75, 2.0, 0);
    assert!(c.fired.is_empty());
    let c = run_clock(Clock::new(ResetAction::Observe, guards()), 0.75, 2.0, 3);
    assert_eq!(c.fired.len(), 1, "{:?}", c.fired);
    assert!((c.fired[0].0 - 0.9).abs() < 1e-13, "{}", c.fired[0].0);
}

/// Observed events do not cut the step: an apex and a landing inside one long step are both
/// reported, in time order, with the landing last (ball thrown up at 5 m/s from z = 0.1 m).
#[test]
fn observed_event_and_a_later_stop_in_the_same_step() {
    struct Throw(Vec<(f64, usize)>);
    impl System for Throw {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, _t: f64, y: &[f64], d: &mut [f64]) {
            d[0] = y[1];
            d[1] = -G;
        }
        fn n_events(&self) -> usize {
            2
        }
        fn event_direction(&self, _k: usize) -> Direction {
            Direction::Falling
        }
        fn guards(&self, _t: f64, y: &[f64], g: &mut [f64]) {
            g[0] = y[0];
            g[1] = y[1];
        }
        fn reset(&mut self, t: f64, _y: &mut [f64], f: &[FiredEvent]) -> ResetAction {
            self.0.push((t, f[0].index));
            if f[0].index == 0 {
                ResetAction::Stop
            } else {
                ResetAction::Observe
            }
        }
    }
    let (z0, w0) = (0.1, 5.0);
    let mut s = Solver::new(
        Throw(Vec::new()),
        Rk4::new(10.0),
        0.0,
        &[z0, w0],
        20.0,
        SolverOptions::default(),
    )
    .unwrap();
    assert_eq!(s.step().unwrap(), StepOutcome::Event);
    assert_eq!(s.step().unwrap(), StepOutcome::Stopped);
    assert_eq!(s.step().unwrap(), StepOutcome::Stopped);
    let ev = &s.system().0;
    let t_apex = w0 / G;
    let t_land = (w0 + (w0 * w0 + 2.0 * G * z0).sqrt()) / G;
    assert_eq!(ev.len(), 2);
    assert_eq!(ev[0].1, 1);
    assert!((ev[0].0 - t_apex).abs() < 1e-13);
    assert_eq!(ev[1].1, 0);
    assert!((ev[1].0 - t_land).abs() < 1e-13);
    assert_eq!(s.counters().steps_accepted, 1);
}

/// The event record carries the state before and after the reset.
#[test]
fn event_record_holds_states_before_and_after() {
    let mut s = Solver::new(
        BouncingBall::new(G, 0.5),
        Rk4::new(1e-2),
        0.0,
        &[1.0, 0.0],
        10.0,
        SolverOptions::default(),
    )
    .unwrap();
    loop {
        if s.step().unwrap() == StepOutcome::Event {
            break;
        }
    }
    let r = s.last_event();
    let v1 = (2.0 * G).sqrt();
    assert!(r.y_before[0].abs() < 1e-13);
    assert!((r.y_before[1] + v1).abs() < 1e-12);
    assert!((r.y_after[1] - 0.5 * v1).abs() < 1e-12);
    assert_eq!(r.action, Some(ResetAction::Restart));
    // The continuous output of the cut step stays valid up to the event.
    let mut y = [0.0; 2];
    let t = 0.5 * (s.t_prev() + r.t);
    s.interpolate(t, &mut y);
    assert!((y[0] - (1.0 - 0.5 * G * t * t)).abs() < 1e-13);
    assert_eq!(s.counters().events, 1);
}
