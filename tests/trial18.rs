//! Trial 18 (18 Dec): a sediment-transport researcher who will publish with saltation uses the
//! library as a Rust user (README "Integrate your own system": own `System`s with events,
//! observed events and resets, every method — rk4, verlet, dopri5, dop853, rodas, auto —, the
//! `Solver` API with bad inputs: NaN and infinite states, a state of the wrong length, zero,
//! negative and NaN tolerances and steps, `t_end < t0`, a right-hand side that turns NaN), checks
//! the numbers against closed forms (decay, harmonic oscillator, a bouncing ball with apexes, the
//! Zeno accumulation time, Prothero–Robinson) and measures the convergence orders the README
//! claims; then the command line's `numbers`, `bench-problem`, `accuracy --quick`, `study
//! sensitivity --quick`, `scene` and `calibrate` with hand-made CSV files (CRLF, a UTF-8 BOM,
//! quoted fields, extra and reordered columns, blank lines, multi-line quoted cells; and invalid
//! ones), and the README's and docs/model.md's work counts against the program and against the
//! peer crate `ode_solvers`. The Python bindings are in `python/tests/test_trial18.py`. Each test
//! says what was done, what was expected and from which doc line, and what was seen. Findings
//! were `#[ignore = "trial 18: ..."]` (they failed that day); all were fixed the same day
//! (session 18) and their tests run. The other tests check what held up.
//!
//! Findings:
//! - README.md:808 (Performance, "The canonical problems") lists Dopri5's RHS evaluations on
//!   "flight" as 38, 44, 86, 182, 422, 1016 at rtol 1e-3 … 1e-12, and README.md:800-801 says
//!   ours and `ode_solvers` "take the same steps and the same RHS evaluations"; `saltation
//!   bench-problem --problem flight --integrator dopri5 --rtol R` (the bench's own
//!   `Method::Dopri5`) gives 38, 50, 92, 194, 458, 1106, and at rtol 1e-6 15 accepted steps
//!   against `ode_solvers`' 14. The table's numbers are those of `hairer_controller()` (38, 44,
//!   86, 182, 422, 1016 measured here), the default before the predictive controller;
//!   likewise README.md:822 "Hop (events on): Dopri5 … at rtol 1e-6 (148 RHS evaluations)"
//!   where `bench-problem --problem hop --integrator dopri5` prints `"rhs_evals":128`;
//! - docs/model.md:183 (and README.md:404) give Prothero–Robinson `λ = −1e4` over [0, 10] at
//!   rtol 1e-6 as "auto … 150 steps / 1171 RHS (Rodas 135 / 1052, Dopri5 30 236 / 181 424)";
//!   the same problem (`y' = λ(y − cos t) − sin t`, `y(0) = 1`, analytic Jacobian) takes auto
//!   152 accepted steps / 1162 RHS and Dopri5 30 231 / 181 388 (Rodas 135 / 1052 as stated);
//! - `saltation calibrate` accepts a header with a column twice (`…,ubf,wbf,wbf` with the second
//!   `wbf` = 999 on every row) and silently uses the first: exit 0, the same fit as without it;
//!   a `grains.release.file` CSV with a repeated column is refused ("line 1: column `height`
//!   twice"), and docs/model.md:1674 says bad input is reported; Python's `calibrate` of such a
//!   DataFrame does the same;
//! - `Solver::new(sys, method, 0.0, &[1.0], …)` for a 2-dimensional system panics
//!   ("assertion `left == right` failed: initial state has the wrong length") and
//!   `Solver::restart_with(&[1.0])` panics in `copy_from_slice`, where `IntegrationError::
//!   InvalidSetting` is documented for "invalid solver settings or initial data"
//!   (src/integrators/error.rs) and every other bad initial datum (NaN, inf) is a typed error;
//! - a right-hand side that returns NaN from t = 0.5 on ends Dopri5, DOP853, Rodas and auto with
//!   `StepSizeTooSmall` ("step size too small at t = 4.9999999999999784e-1 s: h =
//!   1.0966001642334136e-15 s …; the problem may be stiff or discontinuous there — loosen
//!   rtol/atol or lower h_min"), advice that cannot help; RK4 and Verlet report `NonFinite`
//!   ("non-finite state at t = 5.01e-1 s: component 0 = NaN"), and docs/model.md:258 documents
//!   `NonFinite` as "checked after every step and reset";
//! - `EventOptions { max_iterations: 0, .. }` (also 1, 2, 5) is accepted, and the root finder's
//!   cap, once reached, leaves the event at the far end of its bracket without an error: the
//!   catalogue's ball dropped from 1 m under Dopri5 (rtol 1e-6) first hits the floor at
//!   1.1315 s instead of √(2/9.81) = 0.4515 s with a cap of 0, 1 or 2, and 0.0112 s late with
//!   5 (src/integrators/driver.rs: "Events are located to `time_rtol · (|t| + |h|)` in time";
//!   `time_rtol` and the Zeno guard are validated);
//! - a zero-dimensional system (`dim() = 0`) fails under Dopri5 and DOP853 with
//!   `StepSizeTooSmall` at t = 0, h = 5e-324 ("… loosen rtol/atol or lower h_min"), where Rodas
//!   and auto refuse it ("invalid solver setting `dim` = 0: rodas needs a state of at least one
//!   component") and RK4 and Verlet integrate it to t_end;
//! - `study readings --quick --seeds 4 --readings default,no-surface --out D` writes in
//!   report.md and `readings.json` `findings` (which `reproduce` then quotes into its own
//!   report.md) "Not run (the extended readings; `--all` or `--readings` runs them):
//!   fixed-step-no-exclusion, explicit-capped, density-capped, deep-capped.", leaving out the six
//!   readings `--readings` excluded (angle-density, angle-uniform, fixed-step, beta-cap-1,
//!   beta-constant, release-at-rest), followed by "Readings whose … interval reaches 2–2.5 …:
//!   none";
//! - `numbers --diameter 0.006 --density 1080 --shear-velocity 0.0429 --critical-shear-velocity
//!   0.0168` prints `"critical_shear_velocity":0.0168`, `"t_star":5.520727040816327` (from the
//!   given u*c) and `"theta_c":0.041632636794280795` (van Rijn's, whose u*c is 0.0140 and T*
//!   8.39): the record's θc disagrees with its own u*c and T* (the given u*c's θc is 0.0599);
//!   `summary.json` and `Scene.numbers()` name that number `theta_c_van_rijn`. Python's
//!   `numbers(…, critical_shear_velocity=0.0168)` the same.
//!
//! Held up: every other bad setting or initial datum is a typed `InvalidSetting` or `NonFinite`
//! naming its field under every method; the README's decay example at rtol 1e-8 under every
//! adaptive method; measured orders RK4 4.0, Verlet 2.0, Dopri5 5.0, DOP853 8.1, Rodas 4.0 and
//! the dense outputs' local orders; a bouncing ball's impacts and observed apexes to 1e-13 under
//! every method, also through `Method::from_settings` + `Method::visit`; a clone taken after an
//! observed event continuing bit for bit; the Zeno stop at `t∞`; Verlet's bounded energy over
//! 800 periods and its Newton half kick at k·dt = 100; auto on Prothero–Robinson; with
//! `hairer_controller()` our Dopri5 takes `ode_solvers`' steps on "flight"; `bench-problem`'s
//! accuracy claims (rtol 1e-12 within 3e-14 of SciPy, the default's 2.3e-9 and 2.1e-8, auto =
//! Dopri5 + 2 evaluations) and refusals; `numbers` against closed forms and its refusals;
//! `calibrate`'s CSV dialects (byte-identical output), bad rows by physical line, invalid files
//! refused with nothing written, and β, Φ, φ and the naive fit recomputed from the raw films;
//! `accuracy --quick`'s hop counts for a total error; `study sensitivity --quick`'s Morris
//! statistics; `scene --template` and a BOM + CRLF scene checking "ok".

mod common;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::process::Output;

use common::cli::{ok, refused, s, saltation, write};
use saltation::integrators::catalogue::{BouncingBall, ExponentialDecay, HarmonicOscillator};
use saltation::integrators::{
    Auto, AutoOptions, Counters, Direction, Dop853, Dop853Options, Dopri5, Dopri5Options,
    EventOptions, FiredEvent, ImplicitSolve, IntegrationError, Integrator, Method,
    MethodSettingError, MethodSettings, MethodVisitor, ResetAction, Rk4, Rodas, RodasOptions,
    SecondOrder, Setting, Solver, SolverOptions, StepOutcome, StormerVerlet, System, Tolerance,
    VerletOptions, ZenoAction, ZenoGuard,
};
use saltation::physics::reference::{Ref2002, Ref2002Params};
use serde_json::Value;

const HO: HarmonicOscillator = HarmonicOscillator { omega: 1.0 };

fn json_of(o: &Output) -> Value {
    ok(o);
    serde_json::from_slice(&o.stdout).unwrap()
}

fn bench(problem: &str, args: &[&str]) -> Value {
    let mut a = vec!["bench-problem", "--problem", problem];
    a.extend_from_slice(args);
    json_of(&saltation(&a))
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

/// Runs a solver to its end (or stop) and returns it, or the first error.
fn solve<S: System, I: Integrator<S>>(
    sys: S,
    m: I,
    t0: f64,
    y0: &[f64],
    t1: f64,
) -> Result<Solver<S, I>, IntegrationError> {
    let mut s = Solver::new(sys, m, t0, y0, t1, SolverOptions::default())?;
    s.solve_until(|_| {})?;
    Ok(s)
}

fn setting_field<T>(r: Result<T, IntegrationError>) -> String {
    match r {
        Err(IntegrationError::InvalidSetting { field, .. }) => field.to_string(),
        Err(e) => format!("other error: {e}"),
        Ok(_) => "accepted".into(),
    }
}

// ---------------------------------------------------------------------------------------------
// The library as a Rust user
// ---------------------------------------------------------------------------------------------

/// Bad settings and initial data on the harmonic oscillator, under each method: `Solver::new`
/// must return a typed error naming the setting (src/integrators/error.rs: `InvalidSetting`
/// "Invalid solver settings or initial data", `NonFinite` "A component of the state became NaN
/// or infinite"), never panic. Seen: each is refused with its field, as expected.
#[test]
fn bad_settings_and_initial_data_are_typed_errors_under_every_method() {
    let y = [1.0, 0.0];
    let d5 = |o: Dopri5Options| Dopri5::new(o);
    let cases: Vec<(&str, String)> = vec![
        (
            "t_end",
            setting_field(solve(HO, d5(Default::default()), 1.0, &y, 0.0)),
        ),
        (
            "t_end",
            setting_field(solve(HO, d5(Default::default()), 0.0, &y, f64::NAN)),
        ),
        (
            "t0",
            setting_field(solve(HO, d5(Default::default()), f64::NAN, &y, 1.0)),
        ),
        (
            "rtol/atol",
            setting_field(solve(
                HO,
                d5(Dopri5Options::with_tolerances(0.0, 0.0)),
                0.0,
                &y,
                1.0,
            )),
        ),
        (
            "rtol",
            setting_field(solve(HO, d5(Dopri5Options::with_rtol(-1.0)), 0.0, &y, 1.0)),
        ),
        (
            "rtol",
            setting_field(solve(
                HO,
                d5(Dopri5Options::with_rtol(f64::NAN)),
                0.0,
                &y,
                1.0,
            )),
        ),
        (
            "atol",
            setting_field(solve(
                HO,
                d5(Dopri5Options::with_tolerances(1e-6, f64::INFINITY)),
                0.0,
                &y,
                1.0,
            )),
        ),
        (
            "rtol",
            setting_field(solve(
                HO,
                d5(Dopri5Options {
                    rtol: Tolerance::PerComponent(vec![1e-6]),
                    ..Default::default()
                }),
                0.0,
                &y,
                1.0,
            )),
        ),
        (
            "h0",
            setting_field(solve(
                HO,
                d5(Dopri5Options {
                    h0: Some(-1.0),
                    ..Default::default()
                }),
                0.0,
                &y,
                1.0,
            )),
        ),
        (
            "safety",
            setting_field(solve(
                HO,
                d5(Dopri5Options {
                    safety: 2.0,
                    ..Default::default()
                }),
                0.0,
                &y,
                1.0,
            )),
        ),
        (
            "fac_max",
            setting_field(solve(
                HO,
                d5(Dopri5Options {
                    fac_max: 0.5,
                    ..Default::default()
                }),
                0.0,
                &y,
                1.0,
            )),
        ),
        (
            "fixed_step",
            setting_field(solve(
                HO,
                d5(Dopri5Options {
                    fixed_step: Some(0.0),
                    ..Default::default()
                }),
                0.0,
                &y,
                1.0,
            )),
        ),
        (
            "rtol/atol",
            setting_field(solve(
                HO,
                Dop853::new(Dop853Options::with_tolerances(0.0, 0.0)),
                0.0,
                &y,
                1.0,
            )),
        ),
        (
            "fixed_step",
            setting_field(solve(
                HO,
                Dop853::new(Dop853Options::fixed(f64::NAN)),
                0.0,
                &y,
                1.0,
            )),
        ),
        (
            "rtol",
            setting_field(solve(
                HO,
                Rodas::new(RodasOptions::with_rtol(-1.0)),
                0.0,
                &y,
                1.0,
            )),
        ),
        (
            "fixed_step",
            setting_field(solve(
                HO,
                Rodas::new(RodasOptions::fixed(-1.0)),
                0.0,
                &y,
                1.0,
            )),
        ),
        (
            "rtol",
            setting_field(solve(
                HO,
                Auto::new(AutoOptions::with_rtol(-1.0)),
                0.0,
                &y,
                1.0,
            )),
        ),
        (
            "rtol/atol",
            setting_field(solve(
                HO,
                Auto::new(AutoOptions::with_tolerances(0.0, 0.0)),
                0.0,
                &y,
                1.0,
            )),
        ),
        ("dt", setting_field(solve(HO, Rk4::new(0.0), 0.0, &y, 1.0))),
        (
            "dt",
            setting_field(solve(HO, Rk4::new(-1e-3), 0.0, &y, 1.0)),
        ),
        (
            "dt",
            setting_field(solve(HO, Rk4::new(f64::NAN), 0.0, &y, 1.0)),
        ),
        (
            "dt",
            setting_field(solve(HO, StormerVerlet::with_dt(0.0), 0.0, &y, 1.0)),
        ),
    ];
    for (want, got) in &cases {
        assert_eq!(want, got, "{cases:?}");
    }
    let zeno = Solver::new(
        HO,
        Rk4::new(1e-3),
        0.0,
        &y,
        1.0,
        SolverOptions {
            zeno: Some(ZenoGuard {
                max_events: 1,
                window: 1e-6,
            }),
            ..Default::default()
        },
    );
    assert_eq!(setting_field(zeno), "zeno");
    // A NaN or infinite initial state is NonFinite under every method, naming the component.
    fn nonfinite<I: Integrator<HarmonicOscillator>>(m: I, y0: [f64; 2]) -> Option<usize> {
        match Solver::new(HO, m, 0.0, &y0, 1.0, SolverOptions::default()) {
            Err(IntegrationError::NonFinite { component, .. }) => Some(component),
            _ => None,
        }
    }
    let bad = [f64::NAN, 0.0];
    let inf = [1.0, f64::INFINITY];
    assert_eq!(nonfinite(Dopri5::new(Default::default()), bad), Some(0));
    assert_eq!(nonfinite(Dop853::new(Default::default()), inf), Some(1));
    assert_eq!(nonfinite(Rodas::new(Default::default()), bad), Some(0));
    assert_eq!(
        nonfinite(Auto::new(AutoOptions::with_rtol(1e-6)), inf),
        Some(1)
    );
    assert_eq!(nonfinite(Rk4::new(1e-3), bad), Some(0));
    assert_eq!(nonfinite(StormerVerlet::with_dt(1e-3), bad), Some(0));
    // t_end = t0 is reached at once, without a step.
    let s = solve(HO, Dopri5::new(Default::default()), 1.0, &y, 1.0).unwrap();
    assert_eq!((s.t(), s.counters().steps_accepted), (1.0, 0));
    // An external restart to a NaN state is NonFinite too.
    let mut s = Solver::new(
        HO,
        Dopri5::new(Default::default()),
        0.0,
        &y,
        1.0,
        SolverOptions::default(),
    )
    .unwrap();
    s.step().unwrap();
    assert!(matches!(
        s.restart_with(&[f64::NAN, 0.0]),
        Err(IntegrationError::NonFinite { component: 0, .. })
    ));
}

/// `Solver::new` with an initial state of the wrong length (1 component for the 2-dimensional
/// oscillator) and `restart_with` of a 1-component state. Expected a typed
/// `IntegrationError::InvalidSetting` (src/integrators/error.rs: "Invalid solver settings or
/// initial data"; neither function documents a panic, unlike `interpolate` and `restart_at`,
/// which say "# Panics"). Seen: both panic ("initial state has the wrong length";
/// "copy_from_slice: source slice length (1) does not match destination slice length (2)").
#[test]
fn a_state_of_the_wrong_length_is_a_typed_error() {
    let r = std::panic::catch_unwind(|| {
        setting_field(Solver::new(
            HO,
            Dopri5::new(Default::default()),
            0.0,
            &[1.0],
            1.0,
            SolverOptions::default(),
        ))
    });
    assert!(
        r.is_ok(),
        "Solver::new panicked on a 1-component state of a 2-dimensional system"
    );
    assert_ne!(r.unwrap(), "accepted");
    let r = std::panic::catch_unwind(|| {
        let mut s = Solver::new(
            HO,
            Dopri5::new(Default::default()),
            0.0,
            &[1.0, 0.0],
            1.0,
            SolverOptions::default(),
        )
        .unwrap();
        s.step().unwrap();
        setting_field(s.restart_with(&[1.0]))
    });
    assert!(r.is_ok(), "restart_with panicked on a 1-component state");
    assert_ne!(r.unwrap(), "accepted");
}

/// The oscillator whose right-hand side returns NaN from `t > after` on.
#[derive(Clone)]
struct NanAfter {
    after: f64,
}
impl System for NanAfter {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, t: f64, y: &[f64], d: &mut [f64]) {
        d[0] = y[1];
        d[1] = if t > self.after { f64::NAN } else { -y[0] };
    }
}
impl SecondOrder for NanAfter {
    fn accel(&self, t: f64, q: &[f64], _v: &[f64], a: &mut [f64]) {
        a[0] = if t > self.after { f64::NAN } else { -q[0] };
    }
}

fn error_of<I: Integrator<NanAfter>>(m: I) -> Option<IntegrationError> {
    solve(NanAfter { after: 0.5 }, m, 0.0, &[1.0, 0.0], 1.0).err()
}

/// The fixed-step methods report a right-hand side that turns NaN as `NonFinite` (held up):
/// RK4 and Verlet at t = 0.501, the first step past 0.5. And a NaN right-hand side at t0 is
/// `NonFinite` under every method, from `Solver::new`.
#[test]
fn a_nan_rhs_is_non_finite_for_fixed_steps_and_at_the_start() {
    for e in [
        error_of(Rk4::new(1e-3)),
        error_of(StormerVerlet::with_dt(1e-3)),
    ] {
        match e {
            Some(IntegrationError::NonFinite { t, .. }) => {
                assert!((0.5..0.503).contains(&t), "{t}")
            }
            other => panic!("{other:?}"),
        }
    }
    let at0 = |r: Result<(), IntegrationError>| matches!(r, Err(IntegrationError::NonFinite { t, .. }) if t == 0.0);
    let sys = NanAfter { after: -1.0 };
    let y = [1.0, 0.0];
    assert!(at0(Solver::new(
        sys.clone(),
        Dopri5::new(Default::default()),
        0.0,
        &y,
        1.0,
        SolverOptions::default()
    )
    .map(|_| ())));
    assert!(at0(Solver::new(
        sys.clone(),
        Dop853::new(Default::default()),
        0.0,
        &y,
        1.0,
        SolverOptions::default()
    )
    .map(|_| ())));
    assert!(at0(Solver::new(
        sys.clone(),
        Rodas::new(Default::default()),
        0.0,
        &y,
        1.0,
        SolverOptions::default()
    )
    .map(|_| ())));
    assert!(at0(Solver::new(
        sys,
        Auto::new(AutoOptions::with_rtol(1e-6)),
        0.0,
        &y,
        1.0,
        SolverOptions::default()
    )
    .map(|_| ())));
}

/// The same NaN right-hand side from t = 0.5 under the adaptive methods. Expected the
/// `NonFinite` error the fixed-step methods give (docs/model.md:258: "`NonFinite {t, component,
/// value}` (checked after every step and reset)"), or at least an error that names the non-finite
/// value. Seen: `StepSizeTooSmall` at t ≈ 0.5 with h ≈ 1e-15 under all four ("the problem may
/// be stiff or discontinuous there — loosen rtol/atol or lower h_min"), advice that cannot help.
#[test]
fn a_nan_rhs_mid_run_is_non_finite_for_the_adaptive_methods() {
    let errs = [
        ("dopri5", error_of(Dopri5::new(Default::default()))),
        ("dop853", error_of(Dop853::new(Default::default()))),
        ("rodas", error_of(Rodas::new(Default::default()))),
        ("auto", error_of(Auto::new(AutoOptions::with_rtol(1e-6)))),
    ];
    for (name, e) in &errs {
        assert!(
            matches!(e, Some(IntegrationError::NonFinite { .. })),
            "{name}: {e:?}"
        );
    }
}

/// README.md:338-351, the decay example at rtol 1e-8, under every adaptive method (the README
/// shows Dopri5; README.md:413: Dopri5 "agrees to within 20 × the tolerance requested").
/// Seen: Dopri5, DOP853, Rodas and auto all within 1e-8 of e^{-1}.
#[test]
fn the_readmes_decay_example_holds_for_every_adaptive_method() {
    let exact = (-1.0f64).exp();
    let sys = ExponentialDecay { lambda: 1.0 };
    let e = [
        solve(
            sys,
            Dopri5::new(Dopri5Options::with_rtol(1e-8)),
            0.0,
            &[1.0],
            1.0,
        )
        .unwrap()
        .y()[0],
        solve(
            sys,
            Dop853::new(Dop853Options::with_rtol(1e-8)),
            0.0,
            &[1.0],
            1.0,
        )
        .unwrap()
        .y()[0],
        solve(
            sys,
            Rodas::new(RodasOptions::with_rtol(1e-8)),
            0.0,
            &[1.0],
            1.0,
        )
        .unwrap()
        .y()[0],
        solve(
            sys,
            Auto::new(AutoOptions::with_rtol(1e-8)),
            0.0,
            &[1.0],
            1.0,
        )
        .unwrap()
        .y()[0],
    ];
    for y in e {
        assert!((y - exact).abs() < 1e-8, "{e:?}");
    }
    // On the oscillator over 10 s the global error stays within a couple of rtol, 1e-4 … 1e-12.
    for r in [1e-4, 1e-6, 1e-8, 1e-10, 1e-12] {
        let ex = HO.exact([1.0, 0.5], 10.0);
        let errs = [
            solve(
                HO,
                Dopri5::new(Dopri5Options::with_rtol(r)),
                0.0,
                &[1.0, 0.5],
                10.0,
            )
            .unwrap()
            .y()
            .to_vec(),
            solve(
                HO,
                Dop853::new(Dop853Options::with_rtol(r)),
                0.0,
                &[1.0, 0.5],
                10.0,
            )
            .unwrap()
            .y()
            .to_vec(),
            solve(
                HO,
                Rodas::new(RodasOptions::with_rtol(r)),
                0.0,
                &[1.0, 0.5],
                10.0,
            )
            .unwrap()
            .y()
            .to_vec(),
            solve(
                HO,
                Auto::new(AutoOptions::with_rtol(r)),
                0.0,
                &[1.0, 0.5],
                10.0,
            )
            .unwrap()
            .y()
            .to_vec(),
        ];
        for y in &errs {
            let e = (y[0] - ex[0]).abs().max((y[1] - ex[1]).abs());
            assert!(e < 20.0 * r, "rtol {r}: error {e:e}");
        }
    }
}

/// Global error at t = 4 of the oscillator `[1, 0.5]` under a fixed step `h`.
fn global_err<I: Integrator<HarmonicOscillator>>(m: I) -> f64 {
    let s = solve(HO, m, 0.0, &[1.0, 0.5], 4.0).unwrap();
    let ex = HO.exact([1.0, 0.5], 4.0);
    (s.y()[0] - ex[0]).abs().max((s.y()[1] - ex[1]).abs())
}

/// Local error of the continuous output at the middle of one step of size `h` from `[1, 0.5]`.
fn dense_local_err<I: Integrator<HarmonicOscillator>>(m: I, h: f64) -> f64 {
    let mut s = Solver::new(HO, m, 0.0, &[1.0, 0.5], h, SolverOptions::default()).unwrap();
    s.step().unwrap();
    assert_eq!(s.t(), h);
    let mut out = [0.0; 2];
    s.interpolate(0.5 * h, &mut out);
    let ex = HO.exact([1.0, 0.5], 0.5 * h);
    (out[0] - ex[0]).abs().max((out[1] - ex[1]).abs())
}

fn order(e: &[f64]) -> f64 {
    (e[0] / e[e.len() - 1]).log2() / (e.len() - 1) as f64
}

/// README.md:860-861 "measured convergence orders (RK4 4, Dopri5 5 and its dense output 4,
/// DOP853 8 and 7, Rodas4 4 and 3, Verlet 2)". Measured here independently: global errors at
/// t = 4 of the oscillator under fixed steps halved twice, and the local error of the
/// continuous output at the middle of one step (order p_dense + 1). Seen: RK4 4.02, Verlet
/// 2.00, Dopri5 5.03, DOP853 8.06, Rodas 4.01; dense local orders as claimed (within 0.35).
#[test]
fn the_readmes_convergence_orders_measure_as_claimed() {
    let d5 = |h| {
        Dopri5::new(Dopri5Options {
            fixed_step: Some(h),
            ..Default::default()
        })
    };
    let sv = |h| {
        StormerVerlet::new(VerletOptions {
            velocity_dependent: false,
            ..VerletOptions::new(h)
        })
    };
    let g = |f: &dyn Fn(f64) -> f64, hs: [f64; 3]| order(&hs.map(f));
    let got = [
        (
            "rk4",
            g(&|h| global_err(Rk4::new(h)), [0.2, 0.1, 0.05]),
            4.0,
        ),
        ("verlet", g(&|h| global_err(sv(h)), [0.2, 0.1, 0.05]), 2.0),
        ("dopri5", g(&|h| global_err(d5(h)), [0.4, 0.2, 0.1]), 5.0),
        (
            "dop853",
            g(
                &|h| global_err(Dop853::new(Dop853Options::fixed(h))),
                [1.0, 0.5, 0.25],
            ),
            8.0,
        ),
        (
            "rodas",
            g(
                &|h| global_err(Rodas::new(RodasOptions::fixed(h))),
                [0.4, 0.2, 0.1],
            ),
            4.0,
        ),
    ];
    for (name, p, want) in got {
        assert!(
            (p - want).abs() < 0.25,
            "{name}: measured order {p:.2}, claimed {want}"
        );
    }
    let hs = [0.4, 0.2, 0.1];
    let dense = [
        (
            "dopri5 dense",
            order(&hs.map(|h| {
                dense_local_err(
                    Dopri5::new(Dopri5Options {
                        fixed_step: Some(h),
                        ..Default::default()
                    }),
                    h,
                )
            })),
            5.0,
        ),
        (
            "dop853 dense",
            order(
                &[0.8, 0.4, 0.2].map(|h| dense_local_err(Dop853::new(Dop853Options::fixed(h)), h)),
            ),
            8.0,
        ),
        (
            "rodas dense",
            order(&hs.map(|h| dense_local_err(Rodas::new(RodasOptions::fixed(h)), h))),
            4.0,
        ),
    ];
    for (name, p, want) in dense {
        assert!(
            p > want - 0.35,
            "{name}: local order {p:.2}, want ≥ {want} (dense order + 1)"
        );
    }
}

/// A ball dropped from 1 m with restitution 0.8: guard 0 is the floor (falling, reset
/// `w → −e w`, stop at the 4th impact), guard 1 is `w` (falling: the apex, observed).
#[derive(Clone)]
struct Ball {
    impacts: Vec<f64>,
    apexes: Vec<(f64, f64)>,
}
const G: f64 = 9.81;
const E: f64 = 0.8;
impl System for Ball {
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
    fn reset(&mut self, t: f64, y: &mut [f64], fired: &[FiredEvent]) -> ResetAction {
        if fired.iter().any(|f| f.index == 0) {
            self.impacts.push(t);
            y[1] *= -E;
            if self.impacts.len() == 4 {
                return ResetAction::Stop;
            }
            return ResetAction::Restart;
        }
        self.apexes.push((t, y[0]));
        ResetAction::Observe
    }
}
impl SecondOrder for Ball {
    fn accel(&self, _t: f64, _q: &[f64], _v: &[f64], a: &mut [f64]) {
        a[0] = -G;
    }
}

fn check_ball<I: Integrator<Ball>>(name: &str, m: I) {
    let b = Ball {
        impacts: vec![],
        apexes: vec![],
    };
    let mut s = Solver::new(b, m, 0.0, &[1.0, 0.0], 10.0, SolverOptions::default()).unwrap();
    let mut seen = 0;
    assert_eq!(
        s.solve_until(|_| seen += 1).unwrap(),
        StepOutcome::Stopped,
        "{name}"
    );
    let t1 = (2.0 / G).sqrt();
    let (mut v, mut t) = (G * t1, t1);
    let (mut imp, mut apex) = (vec![t1], vec![]);
    for _ in 0..3 {
        v *= E;
        apex.push((t + v / G, v * v / (2.0 * G)));
        t += 2.0 * v / G;
        imp.push(t);
    }
    let sys = s.system();
    assert_eq!(
        (
            sys.impacts.len(),
            sys.apexes.len(),
            seen,
            s.counters().events
        ),
        (4, 3, 7, 7),
        "{name}"
    );
    for (a, b) in sys.impacts.iter().zip(&imp) {
        assert!((a - b).abs() < 1e-13, "{name}: impact {a} vs {b}");
    }
    for (a, b) in sys.apexes.iter().zip(&apex) {
        assert!(
            (a.0 - b.0).abs() < 1e-13 && (a.1 - b.1).abs() < 1e-13,
            "{name}: apex {a:?} vs {b:?}"
        );
    }
    assert!(
        (s.t() - imp[3]).abs() < 1e-13,
        "{name}: stopped at {} not at the 4th impact {}",
        s.t(),
        imp[3]
    );
}

/// README.md:353-356 "Events: give the system guards … and a reset map (`reset` returns
/// `Restart`, `Observe` or `Stop`)". A bouncing ball with an observed apex under every method
/// (the solution is quadratic in t, so every method's continuous output is exact up to
/// roundoff): impacts at the closed-form geometric series and apexes at their times and
/// heights, to 1e-13, loose tolerances included; 7 events, the 4th impact a stop. Seen: all
/// within 5.4e-14.
#[test]
fn a_bouncing_ball_with_observed_apexes_under_every_method() {
    check_ball("rk4", Rk4::new(1e-3));
    check_ball("verlet", StormerVerlet::with_dt(1e-3));
    check_ball("dopri5", Dopri5::new(Dopri5Options::with_rtol(1e-10)));
    check_ball("dopri5 1e-3", Dopri5::new(Dopri5Options::with_rtol(1e-3)));
    check_ball("dop853", Dop853::new(Dop853Options::with_rtol(1e-10)));
    check_ball("dop853 1e-3", Dop853::new(Dop853Options::with_rtol(1e-3)));
    check_ball("rodas", Rodas::new(RodasOptions::with_rtol(1e-10)));
    check_ball("rodas 1e-3", Rodas::new(RodasOptions::with_rtol(1e-3)));
    check_ball("auto", Auto::new(AutoOptions::with_rtol(1e-10)));
}

/// README.md:868-869 "a bouncing ball's geometric series of impacts, and its Zeno stop at `t∞`":
/// the catalogue's ball (e = 0.5, from 1 m) under Dopri5, DOP853 and Rodas stops (Zeno guard,
/// `ZenoAction::Stop`) within 1e-8 s of `t∞ = t1 (1 + 2e/(1 − e))`; with `ZenoAction::Error`
/// it is `IntegrationError::Zeno`. Seen: 1.354570921… against 1.354570923, as expected.
#[test]
fn the_zeno_stop_lands_at_the_accumulation_time() {
    let b = BouncingBall::new(9.81, 0.5);
    let tinf = b.accumulation_time(1.0);
    let t = |s: Solver<BouncingBall, _>| s.t();
    let ends = [
        t(solve(
            b.clone(),
            Dopri5::new(Dopri5Options::with_rtol(1e-10)),
            0.0,
            &[1.0, 0.0],
            10.0,
        )
        .unwrap()),
        solve(
            b.clone(),
            Dop853::new(Dop853Options::with_rtol(1e-10)),
            0.0,
            &[1.0, 0.0],
            10.0,
        )
        .unwrap()
        .t(),
        solve(
            b.clone(),
            Rodas::new(RodasOptions::with_rtol(1e-10)),
            0.0,
            &[1.0, 0.0],
            10.0,
        )
        .unwrap()
        .t(),
    ];
    for e in ends {
        assert!((e - tinf).abs() < 1e-8, "{ends:?} vs {tinf}");
    }
    let mut err = b.clone();
    err.zeno_action = ZenoAction::Error;
    let r = solve(
        err,
        Dopri5::new(Dopri5Options::with_rtol(1e-10)),
        0.0,
        &[1.0, 0.0],
        10.0,
    );
    assert!(
        matches!(r, Err(IntegrationError::Zeno { .. })),
        "{:?}",
        r.err()
    );
}

/// Prothero–Robinson `y' = λ(y − cos t) − sin t`, λ = −1e4, `y(0) = 1`, analytic Jacobian.
#[derive(Clone)]
struct Prothero;
impl System for Prothero {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, t: f64, y: &[f64], d: &mut [f64]) {
        d[0] = -1e4 * (y[0] - t.cos()) - t.sin();
    }
    fn jacobian(&self, _t: f64, _y: &[f64], j: &mut [f64]) -> bool {
        j[0] = -1e4;
        true
    }
}

fn prothero<I: Integrator<Prothero>>(m: I) -> Counters {
    let s = solve(Prothero, m, 0.0, &[1.0], 10.0).unwrap();
    assert!((s.y()[0] - 10f64.cos()).abs() < 1e-6);
    s.counters()
}

/// The stiff claims hold in kind (held up): auto switches once and costs about what Rodas does,
/// Dopri5 200 times more (README.md:403-405).
#[test]
fn auto_on_prothero_robinson_costs_what_rodas_does() {
    let a = prothero(Auto::new(AutoOptions::with_rtol(1e-6)));
    let r = prothero(Rodas::new(RodasOptions::with_rtol(1e-6)));
    let d = prothero(Dopri5::new(Dopri5Options::with_rtol(1e-6)));
    assert_eq!(a.method_switches, 1);
    assert!(a.steps_accepted < r.steps_accepted + 30, "{a:?} {r:?}");
    assert!(d.steps_accepted > 150 * a.steps_accepted, "{a:?} {d:?}");
    assert_eq!(
        (r.steps_accepted, r.rhs_evals),
        (135, 1052),
        "Rodas as docs/model.md:183 says"
    );
    // Without an analytic Jacobian Rodas forms it by forward differences, `dim` more RHS
    // evaluations a Jacobian, counted (src/integrators/system.rs, `System::jacobian`): the
    // same steps and 135 more evaluations.
    let fd = solve(
        ProtheroNoJacobian,
        Rodas::new(RodasOptions::with_rtol(1e-6)),
        0.0,
        &[1.0],
        10.0,
    )
    .unwrap();
    assert_eq!(fd.method().finite_difference_jacobians(), 135);
    assert_eq!(
        (fd.counters().steps_accepted, fd.counters().rhs_evals),
        (135, 1052 + 135)
    );
    assert!((fd.y()[0] - 10f64.cos()).abs() < 1e-6);
}

/// [`Prothero`] without its Jacobian.
#[derive(Clone)]
struct ProtheroNoJacobian;
impl System for ProtheroNoJacobian {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, t: f64, y: &[f64], d: &mut [f64]) {
        Prothero.rhs(t, y, d)
    }
}

/// docs/model.md:182-183 "on Prothero–Robinson `λ = −1e4` over [0, 10] at rtol 1e-6 auto
/// switches once and takes 150 steps / 1171 RHS (Rodas 135 / 1052, Dopri5 30 236 / 181 424)"
/// (README.md:404: "150 vs 135 steps, Dopri5 30 236"). Seen on the same problem: auto 152
/// accepted (22 rejected) / 1162 RHS, Rodas 135 / 1052, Dopri5 30 231 / 181 388 (the figures
/// predated the predictive controller). Fixed the same day in the docs; the test reads the
/// documents and checks that they state the program's counts.
#[test]
fn prothero_robinson_counts_are_the_documented_ones() {
    let a = prothero(Auto::new(AutoOptions::with_rtol(1e-6)));
    let d = prothero(Dopri5::new(Dopri5Options::with_rtol(1e-6)));
    let group = |n: u64| {
        let s = n.to_string();
        if s.len() > 4 {
            format!("{} {}", &s[..s.len() - 3], &s[s.len() - 3..])
        } else {
            s
        }
    };
    let root = env!("CARGO_MANIFEST_DIR");
    let model = std::fs::read_to_string(format!("{root}/docs/model.md"))
        .unwrap()
        .replace('\n', " ");
    let readme = std::fs::read_to_string(format!("{root}/README.md"))
        .unwrap()
        .replace('\n', " ");
    let docs = format!(
        "takes {} steps / {} RHS (Rodas 135 / 1052, Dopri5 {} / {}",
        a.steps_accepted,
        a.rhs_evals,
        group(d.steps_accepted),
        group(d.rhs_evals)
    );
    assert!(model.contains(&docs), "docs/model.md lacks {docs:?}");
    let short = format!(
        "{} vs 135 steps, Dopri5 {}",
        a.steps_accepted,
        group(d.steps_accepted)
    );
    assert!(readme.contains(&short), "README.md lacks {short:?}");
}

// ---------------------------------------------------------------------------------------------
// The canonical problems: README numbers against bench-problem and the peer crate
// ---------------------------------------------------------------------------------------------

const FLIGHT_RTOLS: [&str; 6] = ["1e-3", "1e-4", "1e-6", "1e-8", "1e-10", "1e-12"];

/// README.md:808: "| RHS evaluations (ours) | 38 | 44 | 86 | 182 | 422 | 1016 |" for Dopri5 on
/// "flight" at rtol 1e-3 … 1e-12 (the bench's `Method::Dopri5 { rtol, atol: rtol·1e-3 }`,
/// benches/integrators.rs:68, what `bench-problem` solves). Seen: `bench-problem --problem
/// flight --integrator dopri5 --rtol R` prints `rhs_evals` 38, 50, 92, 194, 458, 1106; the
/// table's numbers were `Dopri5Options::hairer_controller()`'s (next test). And README.md:822
/// "Hop (events on): Dopri5 19.0 µs at rtol 1e-6 (148 RHS evaluations)": `bench-problem
/// --problem hop --integrator dopri5` prints 128 (as README.md:457 says elsewhere). Fixed the
/// same day: the table has a row for each controller, measured again; the test checks that
/// the default's row is the program's counts.
#[test]
fn the_readmes_canonical_work_counts_are_the_programs() {
    let cells: Vec<String> = FLIGHT_RTOLS
        .iter()
        .map(|r| {
            let v = bench("flight", &["--integrator", "dopri5", "--rtol", r]);
            format!(
                "{} ({})",
                v["rhs_evals"].as_u64().unwrap(),
                v["steps_accepted"].as_u64().unwrap()
            )
        })
        .collect();
    let row = format!("| RHS evaluations (steps) | {} |", cells.join(" | "));
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let default_row = readme
        .lines()
        .skip_while(|l| !l.starts_with("| saltation, default controller |"))
        .nth(1)
        .expect("the default controller's row");
    assert_eq!(default_row, row, "flight RHS evaluations of the default");
    let hop = bench("hop", &["--integrator", "dopri5"])["rhs_evals"]
        .as_u64()
        .unwrap();
    assert!(
        readme.contains(&format!(
            "Dopri5 14.7 µs at rtol 1e-6 ({hop} RHS evaluations)"
        )),
        "hop at rtol 1e-6: {hop}"
    );
}

/// README.md:800-801: "`ode_solvers` 0.6.2 solves "flight" with the same right-hand side in the
/// same run. Both take the same steps and the same RHS evaluations." Checked by running the
/// peer (a dev-dependency) on `Ref2002`: its Dopri5 takes 6, 7, 14, 30, 70, 169 accepted steps
/// at rtol 1e-3 … 1e-12; the default `Method::Dopri5` takes 6, 8, 15, 32, 76, 184. Only with
/// `hairer_controller()` are the steps the same (and the evaluations one fewer: 38 … 1016, the
/// table's). Fixed the same day: the README says so, and its rows for the peer and for ours
/// with the peer's controller are checked here against both solvers' counts.
#[test]
fn ours_and_the_peer_take_the_same_steps_on_flight() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let row_after = |head: &str| {
        readme
            .lines()
            .skip_while(|l| !l.starts_with(head))
            .nth(1)
            .unwrap_or_else(|| panic!("no row {head}"))
            .to_string()
    };
    let (mut ours, mut peer) = (vec![], vec![]);
    for r in [1e-3, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12] {
        let (peer_steps, peer_evals) = peer_flight(r);
        let model = Ref2002::new(Ref2002Params::default(), false);
        let s = solve(
            model,
            Dopri5::new(Dopri5Options::with_rtol(r).hairer_controller()),
            0.0,
            &[0.0, 0.012, 0.10, 0.10],
            0.25,
        )
        .unwrap();
        let c = s.counters();
        assert_eq!(c.steps_accepted, u64::from(peer_steps), "rtol {r}");
        ours.push(format!("{} ({})", c.rhs_evals, c.steps_accepted));
        peer.push(format!("{peer_evals} ({peer_steps})"));
    }
    let row = |v: &[String]| format!("| RHS evaluations (steps) | {} |", v.join(" | "));
    assert_eq!(
        row_after("| saltation, the peer's controller |"),
        row(&ours)
    );
    assert_eq!(row_after("| ode_solvers |"), row(&peer));
}

struct Peer(Ref2002);
impl ode_solvers::System<f64, ode_solvers::Vector4<f64>> for Peer {
    fn system(&self, t: f64, y: &ode_solvers::Vector4<f64>, dy: &mut ode_solvers::Vector4<f64>) {
        self.0.rhs(t, y.as_slice(), dy.as_mut_slice());
    }
}

fn peer_flight(rtol: f64) -> (u32, u32) {
    let model = Ref2002::new(Ref2002Params::default(), false);
    let y0 = ode_solvers::Vector4::new(0.0, 0.012, 0.10, 0.10);
    let mut p = ode_solvers::Dopri5::new(Peer(model), 0.0, 0.25, 0.25, y0, rtol, rtol * 1e-3);
    p.set_output(ode_solvers::OutputType::Sparse);
    let st = p.integrate().unwrap();
    (st.accepted_steps, st.num_eval)
}

/// What the README table does describe (held up): with Hairer's controller our Dopri5 takes the
/// peer's steps at every rtol, with one RHS evaluation fewer, 38, 44, 86, 182, 422, 1016.
#[test]
fn the_hairer_controller_takes_the_peers_steps_on_flight() {
    let mut evals = vec![];
    for r in [1e-3, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12] {
        let model = Ref2002::new(Ref2002Params::default(), false);
        let s = solve(
            model,
            Dopri5::new(Dopri5Options::with_rtol(r).hairer_controller()),
            0.0,
            &[0.0, 0.012, 0.10, 0.10],
            0.25,
        )
        .unwrap();
        let (peer_steps, peer_evals) = peer_flight(r);
        assert_eq!(s.counters().steps_accepted, peer_steps as u64, "rtol {r}");
        assert_eq!(s.counters().rhs_evals + 1, peer_evals as u64, "rtol {r}");
        evals.push(s.counters().rhs_evals);
    }
    assert_eq!(evals, [38, 44, 86, 182, 422, 1016]);
}

/// README.md:414-417 "At rtol 1e-12 it is within 3e-14 (relative) on the landing time and the
/// apex, and within 5e-14 on the flight's state (4.2e-14 on its `w`)"; README.md:456-457 the
/// default "landing time to 2.3e-9 and apex to 2.1e-8 with 128 RHS evaluations"; README.md:570
/// "`auto` is Dopri5 on these problems (never switches; two RHS evaluations more)". Against the
/// SciPy reference of tests/common (the same as the docs'). Seen: all as stated.
#[test]
fn bench_problem_meets_the_readmes_accuracy_claims() {
    use common::reference::*;
    let hop = bench("hop", &["--integrator", "dopri5", "--rtol", "1e-12"]);
    assert!(rel(hop["event_time"].as_f64().unwrap(), HOP_EVENT_TIME) < 3e-14);
    assert!(rel(hop["apex_z"].as_f64().unwrap(), HOP_APEX_Z) < 3e-14);
    let fl = bench("flight", &["--integrator", "dopri5", "--rtol", "1e-12"]);
    for (k, want) in FLIGHT_STATE.iter().enumerate() {
        assert!(
            rel(fl["state"][k].as_f64().unwrap(), *want) < 5e-14,
            "component {k}"
        );
    }
    let d = bench("hop", &["--integrator", "dopri5"]);
    assert_eq!(d["rhs_evals"], 128);
    let et = rel(d["event_time"].as_f64().unwrap(), HOP_EVENT_TIME);
    let az = rel(d["apex_z"].as_f64().unwrap(), HOP_APEX_Z);
    assert!((2.25e-9..2.35e-9).contains(&et), "{et:e}");
    assert!((2.05e-8..2.15e-8).contains(&az), "{az:e}");
    for p in ["hop", "flight"] {
        let a = bench(p, &["--integrator", "auto", "--rtol", "1e-8"]);
        let b = bench(p, &["--integrator", "dopri5", "--rtol", "1e-8"]);
        assert_eq!(a["state"], b["state"], "{p}");
        assert_eq!(a["steps_accepted"], b["steps_accepted"], "{p}");
        assert_eq!(
            a["rhs_evals"].as_u64().unwrap(),
            b["rhs_evals"].as_u64().unwrap() + 2,
            "{p}"
        );
    }
}

/// `bench-problem`'s bad values: one line naming the flag, the value and what is allowed, exit
/// 1, no panic (README.md:197-200). Seen: each as expected.
#[test]
fn bench_problem_refuses_bad_settings_naming_them() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["--integrator", "dopri5", "--rtol", "0"],
            "--rtol = 0: must be a finite number > 0",
        ),
        (&["--integrator", "dopri5", "--rtol", "nan"], "--rtol = NaN"),
        (
            &["--integrator", "dopri5", "--rtol", "1e-20"],
            "--rtol = 1e-20: must be in [1e-14, 0.1]",
        ),
        (&["--integrator", "dopri5", "--atol", "-1"], "--atol = -1"),
        (
            &["--integrator", "auto", "--atol", "1e-300"],
            "must be in [1e-100, 1]",
        ),
        (
            &["--integrator", "dopri5", "--dt", "1e-3"],
            "--dt applies to the fixed-step methods",
        ),
        (
            &["--integrator", "rk4", "--rtol", "1e-3"],
            "--rtol/--atol apply to the adaptive methods",
        ),
        (&["--integrator", "rk4", "--dt", "0"], "--dt = 0"),
        (
            &["--integrator", "rk4", "--dt", "1"],
            "--dt = 1: must be in [1e-7, 0.1]",
        ),
        (
            &["--integrator", "dopri5", "--repeat", "0"],
            "--repeat = 0: must be in [1, 100000000]",
        ),
    ];
    for (args, want) in cases {
        let mut a = vec!["bench-problem", "--problem", "hop"];
        a.extend_from_slice(args);
        let err = refused(&saltation(&a));
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(err.starts_with("saltation: error: "), "{err}");
    }
}

// ---------------------------------------------------------------------------------------------
// numbers
// ---------------------------------------------------------------------------------------------

/// README.md:141 `numbers --diameter 0.006 --density 1080 --flume-width 0.30 --depth 0.05
/// --slope 0.005 --json`, against closed forms computed here (docs/model.md §2: ν = 1e-6,
/// g = 9.81, ρ = 1000; u* = √(g R_h S0), R_h = BH/(B + 2H); D* = D((s−1)g/ν²)^{1/3}; van Rijn's
/// θc = 0.013 D*^0.29 for 20 < D* ≤ 150; u*c = √(θc (s−1) g D); T* = θ/θc − 1). Seen: all to
/// 1e-12.
#[test]
fn numbers_match_the_closed_forms() {
    let v = json_of(&saltation(&[
        "numbers",
        "--diameter",
        "0.006",
        "--density",
        "1080",
        "--flume-width",
        "0.30",
        "--depth",
        "0.05",
        "--slope",
        "0.005",
        "--json",
    ]));
    let (d, sg, g, nu) = (0.006f64, 1.08f64, 9.81f64, 1e-6f64);
    let us = (g * (0.3 * 0.05 / (0.3 + 0.1)) * 0.005).sqrt();
    let ds = d * ((sg - 1.0) * g / (nu * nu)).cbrt();
    let thc = 0.013 * ds.powf(0.29);
    let th = us * us / ((sg - 1.0) * g * d);
    let usc = (thc * (sg - 1.0) * g * d).sqrt();
    for (k, want) in [
        ("shear_velocity", us),
        ("d_star", ds),
        ("theta_c", thc),
        ("theta", th),
        ("critical_shear_velocity", usc),
        ("t_star", th / thc - 1.0),
    ] {
        assert!(
            rel(v[k].as_f64().unwrap(), want) < 1e-12,
            "{k}: {} vs {want}",
            v[k]
        );
    }
    // docs/model.md:1548-1549 "D ∈ {2, 4, 6} mm × s ∈ {1.08, 1.78} (D* from 18.4 to 118.2,
    // `saltation numbers --diameter D --density ρs`)".
    let dstar = |d: &str, rho: &str| {
        json_of(&saltation(&["numbers", "--diameter", d, "--density", rho]))["d_star"]
            .as_f64()
            .unwrap()
    };
    assert_eq!(format!("{:.1}", dstar("0.002", "1080")), "18.4");
    assert_eq!(format!("{:.1}", dstar("0.006", "1780")), "118.2");
    // Without a flow: u*, θ and T* are null, the grain's own numbers are still there.
    let v = json_of(&saltation(&[
        "numbers",
        "--diameter",
        "0.006",
        "--density",
        "1080",
    ]));
    assert!(v["shear_velocity"].is_null() && v["t_star"].is_null() && v["theta"].is_null());
    assert!(rel(v["d_star"].as_f64().unwrap(), ds) < 1e-12);
}

/// `numbers`' bad values name the flag, the value and the range, exit 1 (held up).
#[test]
fn numbers_refuses_bad_values_naming_them() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["--diameter", "-1", "--density", "1080"],
            "--diameter = -1: must be in [1e-5, 0.5]",
        ),
        (
            &["--diameter", "nan", "--density", "1080"],
            "--diameter = NaN: must be in [1e-5, 0.5]",
        ),
        (
            &["--diameter", "0.006", "--density", "1000"],
            "--density = 1000: must exceed the water density",
        ),
        (
            &[
                "--diameter",
                "0.006",
                "--density",
                "1080",
                "--shear-velocity",
                "inf",
            ],
            "--shear-velocity = inf: must be in [1e-7, 10]",
        ),
        (
            &[
                "--diameter",
                "0.006",
                "--density",
                "1080",
                "--depth",
                "0.05",
            ],
            "--flume-width, --depth and --slope go together",
        ),
        (
            &[
                "--diameter",
                "0.006",
                "--density",
                "1080",
                "--flume-width",
                "0.3",
                "--depth",
                "0.05",
                "--slope",
                "-0.005",
            ],
            "--slope = -0.005: must be in (0, 1]",
        ),
        (
            &[
                "--diameter",
                "0.006",
                "--density",
                "1080",
                "--shear-velocity",
                "0.04",
                "--flume-width",
                "0.3",
                "--depth",
                "0.05",
                "--slope",
                "0.005",
            ],
            "give one of them",
        ),
    ];
    for (args, want) in cases {
        let mut a = vec!["numbers"];
        a.extend_from_slice(args);
        let err = refused(&saltation(&a));
        assert!(err.contains(want), "{args:?}: {err}");
    }
}

// ---------------------------------------------------------------------------------------------
// calibrate with hand-made CSV files
// ---------------------------------------------------------------------------------------------

fn synth(dir: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let o = saltation(&["synth-collisions", "--n", "50", "--seed", "3"]);
    ok(&o);
    let text = String::from_utf8(o.stdout).unwrap();
    std::fs::write(dir.join("m.csv"), &text).unwrap();
    let mut lines = text
        .lines()
        .map(|l| l.split(',').map(str::to_string).collect::<Vec<_>>());
    let head = lines.next().unwrap();
    (head, lines.collect())
}

fn join(rows: &[Vec<String>], eol: &str) -> String {
    rows.iter().map(|r| r.join(",") + eol).collect()
}

fn calibrate(path: &Path) -> Output {
    saltation(&["calibrate", s(path), "--json", "--resamples", "0"])
}

/// docs/model.md:1672-1675 (calibrate's input) and the brief's odd but valid CSV: CRLF line
/// ends, a UTF-8 BOM, every cell quoted, an extra column, blank lines between rows, the columns
/// in reverse order, no final line end, all three of BOM + CRLF + quotes, a quoted extra cell
/// spanning two lines. Expected the same `--json` as the plain file. Seen: byte-identical, and
/// a bad row after blank lines or multi-line cells is reported by its physical line.
#[test]
fn calibrate_reads_odd_but_valid_csv_dialects_alike() {
    let dir = tempfile::tempdir().unwrap();
    let (h, body) = synth(dir.path());
    let base = calibrate(&dir.path().join("m.csv"));
    ok(&base);
    let mut all = vec![h.clone()];
    all.extend(body.iter().cloned());
    let quoted: Vec<Vec<String>> = all
        .iter()
        .map(|r| r.iter().map(|c| format!("\"{c}\"")).collect())
        .collect();
    let rev: Vec<Vec<String>> = all
        .iter()
        .map(|r| r.iter().rev().cloned().collect())
        .collect();
    let mut extra = vec![[h.clone(), vec!["note".into()]].concat()];
    extra.extend(
        body.iter()
            .map(|r| [r.clone(), vec!["film A".into()]].concat()),
    );
    let mut multiline = vec![[h.clone(), vec!["note".into()]].concat()];
    multiline.extend(
        body.iter()
            .map(|r| [r.clone(), vec!["\"two\nlines\"".into()]].concat()),
    );
    let plain = join(&all, "\n");
    let files = [
        ("crlf.csv", join(&all, "\r\n")),
        ("bom.csv", format!("\u{feff}{plain}")),
        ("quoted.csv", join(&quoted, "\n")),
        ("extra.csv", join(&extra, "\n")),
        ("blank.csv", join(&all, "\n\n")),
        ("reversed.csv", join(&rev, "\n")),
        ("noeol.csv", plain.trim_end().to_string()),
        (
            "bom_crlf_quoted.csv",
            format!("\u{feff}{}", join(&quoted, "\r\n")),
        ),
        ("multiline.csv", join(&multiline, "\n")),
    ];
    for (name, text) in &files {
        let p = write(dir.path(), name, text);
        let o = calibrate(&p);
        ok(&o);
        assert_eq!(
            o.stdout,
            base.stdout,
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(
            o.stderr.is_empty(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    // A bad cell on the 4th data row: line 9 after blank lines (1 header, blanks on 2, 4, 6, 8),
    // line 8 after three two-line rows, line 5 in CRLF.
    let mut bad = body.clone();
    bad[3][6] = "abc".into();
    let mut ab = vec![h.clone()];
    ab.extend(bad.iter().cloned());
    let mut mb = vec![[h.clone(), vec!["note".into()]].concat()];
    mb.extend(bad.iter().enumerate().map(|(i, r)| {
        [
            r.clone(),
            vec![if i < 3 {
                "\"two\nlines\"".into()
            } else {
                "x".into()
            }],
        ]
        .concat()
    }));
    for (name, text, line) in [
        ("blank_bad.csv", join(&ab, "\n\n"), 9),
        ("multiline_bad.csv", join(&mb, "\n"), 8),
        ("crlf_bad.csv", join(&ab, "\r\n"), 5),
    ] {
        let p = write(dir.path(), name, &text);
        let o = calibrate(&p);
        ok(&o);
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(
            err.contains(&format!(
                "line {line}: column `xa` = `abc` is not a number (row not used)"
            )),
            "{name}: {err}"
        );
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(
            (v["n_rows"].as_u64(), v["n_kept"].as_u64()),
            (Some(50), Some(49)),
            "{name}"
        );
    }
}

/// Invalid calibrate inputs: refused in one line naming the file and what is wrong, exit 1,
/// nothing written to `--out` (held up): a missing column, a header only, an empty file, a
/// semicolon-separated file, Latin-1 bytes, and only 4 rows (docs/model.md:1676 "fewer than 5
/// are kept").
#[test]
fn calibrate_refuses_invalid_files_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (h, body) = synth(dir.path());
    let mut all = vec![h.clone()];
    all.extend(body.iter().cloned());
    let missing: Vec<Vec<String>> = all.iter().map(|r| r[..r.len() - 1].to_vec()).collect();
    let semi: String = all.iter().map(|r| r.join(";") + "\n").collect();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "missing.csv",
            join(&missing, "\n").into_bytes(),
            "missing column `wbf` (required: id, dt, d,",
        ),
        (
            "header.csv",
            join(&all[..1], "\n").into_bytes(),
            "no usable collision: the file has a header but no data rows",
        ),
        ("empty.csv", vec![], "missing column `id`"),
        ("semi.csv", semi.into_bytes(), "missing column `id`"),
        (
            "latin1.csv",
            [b"id\xe9,".to_vec(), join(&all, "\n").into_bytes()].concat(),
            "stream did not contain valid UTF-8",
        ),
        (
            "four.csv",
            join(&all[..5], "\n").into_bytes(),
            "only 4 collisions kept (|k| ≤ 0.5); the fits need at least 5",
        ),
    ];
    for (name, bytes, want) in cases {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        let out = dir.path().join(format!("out-{name}"));
        let err = refused(&saltation(&[
            "calibrate",
            s(&p),
            "--json",
            "--resamples",
            "0",
            "--out",
            s(&out),
        ]));
        assert!(err.contains(want), "{name}: {err}");
        assert!(!out.exists(), "{name}: --out was created");
    }
}

/// A header naming `wbf` twice, the second column 999 on every row. Expected a refusal naming
/// the repeated column, as the other CSV reader of the product does (`grains.release.file`:
/// "line 1: column `height` twice (columns t, x, height, …)", checked here too), since the file
/// is ambiguous. Seen: calibrate exits 0 and uses the first `wbf`, silently (the same output as
/// without the duplicate).
#[test]
fn calibrate_refuses_a_repeated_column() {
    let dir = tempfile::tempdir().unwrap();
    let (h, body) = synth(dir.path());
    // The release file reader's behaviour, for comparison.
    write(dir.path(), "g.csv", "t,x,height,height\n0,0,0.01,0.02\n");
    let sc = write(dir.path(), "s.toml", "duration = 0.1\n[flow]\nshear_velocity = 0.0429\n[grains.release]\nschedule = \"list\"\nfile = \"g.csv\"\n");
    let err = refused(&saltation(&["scene", "--check", s(&sc)]));
    assert!(err.contains("column `height` twice"), "{err}");
    let mut rows = vec![[h.clone(), vec!["wbf".into()]].concat()];
    rows.extend(
        body.iter()
            .map(|r| [r.clone(), vec!["999".into()]].concat()),
    );
    let p = write(dir.path(), "dup.csv", &join(&rows, "\n"));
    let err = refused(&calibrate(&p));
    assert!(err.contains("wbf") && err.contains("twice"), "{err}");
}

// ---------------------------------------------------------------------------------------------
// accuracy --quick, study sensitivity --quick, scene
// ---------------------------------------------------------------------------------------------

fn md_rows(md: &str, header_start: &str) -> Vec<Vec<String>> {
    let mut lines = md
        .lines()
        .skip_while(|l| !l.starts_with(header_start))
        .skip(2);
    let mut out = vec![];
    for l in lines.by_ref() {
        if !l.starts_with('|') {
            break;
        }
        out.push(
            l.trim_matches('|')
                .split('|')
                .map(|c| c.trim().to_string())
                .collect(),
        );
    }
    out
}

/// `accuracy --quick` (README.md:421-444, docs/model.md §9): the table of the cheapest
/// (setting, hops) for a total error, recomputed from its own `accuracy.json`: hops =
/// ⌈cv² / (target² − e²)⌉ with the setting's integration error e from the CSV (the two "added
/// in quadrature"), and the sampling error = cv/√hops. Seen: 3348, 342006, 33755109 as printed.
#[test]
fn accuracy_quick_total_error_hops_follow_the_quadrature_rule() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("acc");
    ok(&saltation(&["accuracy", "--quick", "--out", s(&out)]));
    let j: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("accuracy.json")).unwrap()).unwrap();
    let cv = j["sh_cv"].as_f64().unwrap();
    let hops = j["scene_hops"].as_f64().unwrap();
    assert!(rel(j["sampling_error"].as_f64().unwrap(), cv / hops.sqrt()) < 1e-12);
    let md = std::fs::read_to_string(out.join("accuracy.md")).unwrap();
    let rows = md_rows(&md, "| total error on mean SH/D");
    assert_eq!(rows.len(), 3, "{md}");
    for r in rows {
        let target: f64 = r[0].trim_end_matches(" %").parse::<f64>().unwrap() / 100.0;
        let (method, rtol) = r[1].split_once(", rtol ").unwrap();
        let row = j["rows"]
            .as_array()
            .unwrap()
            .iter()
            .find(|x| {
                x["case"] == "scene"
                    && x["integrator"] == method
                    && rel(x["setting"].as_f64().unwrap(), rtol.parse().unwrap()) < 1e-9
            })
            .unwrap_or_else(|| panic!("no scene row for {r:?}"));
        let e = row["error"].as_f64().unwrap();
        let want = (cv * cv / (target * target - e * e)).ceil();
        assert_eq!(r[2].parse::<f64>().unwrap(), want, "{r:?}");
    }
}

/// `study sensitivity --quick --trajectories 2 --seeds 1` (README.md:98): 2 × (8 + 1) = 18
/// points, and for every output and factor μ* ≥ |μ|, n = 2 trajectories, `relative` = μ*/max,
/// and, where the two elementary effects differ in sign (μ* > |μ|), σ = √2 μ* exactly (held up).
#[test]
fn study_sensitivity_quick_morris_statistics_agree() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sens");
    ok(&saltation(&[
        "study",
        "sensitivity",
        "--quick",
        "--trajectories",
        "2",
        "--seeds",
        "1",
        "--out",
        s(&out),
    ]));
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "morris.png",
            "report.md",
            "sensitivity.csv",
            "sensitivity.json"
        ]
    );
    let j: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sensitivity.json")).unwrap())
            .unwrap();
    assert_eq!(j["points"], 18);
    for o in j["outputs"].as_array().unwrap() {
        let facs = o[1].as_array().unwrap();
        let max = facs
            .iter()
            .map(|f| f["mu_star"].as_f64().unwrap())
            .fold(0.0, f64::max);
        for f in facs {
            let (ms, mu, sg) = (
                f["mu_star"].as_f64().unwrap(),
                f["mu"].as_f64().unwrap(),
                f["sigma"].as_f64().unwrap(),
            );
            assert_eq!(f["n"], 2);
            assert!(ms + 1e-12 >= mu.abs(), "{o}");
            assert!(rel(f["relative"].as_f64().unwrap(), ms / max) < 1e-12 || max == 0.0);
            // Two effects a, b with |a| + |b| = 2μ*, a + b = 2μ: of opposite signs (μ* > |μ|)
            // they are μ* ± μ and ∓(μ* ∓ μ), so σ (sample standard deviation) = √2 μ*.
            if ms > mu.abs() + 1e-9 {
                assert!(rel(sg, std::f64::consts::SQRT_2 * ms) < 1e-9, "{f}");
            }
        }
    }
}

/// `scene --template` checks "ok"; `scene` with a BOM and CRLF line ends parses (held up).
#[test]
fn scene_template_and_a_bom_crlf_scene_check_ok() {
    let dir = tempfile::tempdir().unwrap();
    let t = saltation(&["scene", "--template"]);
    ok(&t);
    let p = dir.path().join("t.toml");
    std::fs::write(&p, &t.stdout).unwrap();
    let c = saltation(&["scene", "--check", s(&p)]);
    ok(&c);
    assert_eq!(String::from_utf8_lossy(&c.stdout).trim(), "ok");
    let p = write(
        dir.path(),
        "b.toml",
        "\u{feff}duration = 1\r\n[flow]\r\nshear_velocity = 0.05\r\n",
    );
    let c = saltation(&["scene", "--check", s(&p)]);
    ok(&c);
    assert_eq!(String::from_utf8_lossy(&c.stdout).trim(), "ok");
}

/// A bouncing ball (catalogue, e = 0.5, from 1 m) under Dopri5 at rtol 1e-6 with the root
/// finder's iteration cap `EventOptions::max_iterations` = 0, 2 and 5 (src/integrators/
/// driver.rs: "Events are located to `time_rtol · (|t| + |h|)` in time"; "Iteration cap of the
/// root finder (default 100 …)"; `time_rtol` and the Zeno guard are validated, this is not).
/// Expected: a cap too small to locate the event refused as `InvalidSetting`, or the event
/// located to the tolerance, or an error when the cap is reached. Seen: accepted, and the first
/// impact reported silently at 1.1315 s instead of t1 = 0.4515 s (0, 1 and 2 iterations: the
/// end of the unrefined step) and 0.0112 s late with 5.
#[test]
fn an_iteration_cap_too_small_to_locate_an_event_is_not_silent() {
    for cap in [0u32, 2, 5] {
        let b = BouncingBall::new(9.81, 0.5);
        let t1 = b.first_impact(1.0);
        let opts = SolverOptions {
            events: EventOptions {
                max_iterations: cap,
                ..Default::default()
            },
            ..Default::default()
        };
        let mut s = match Solver::new(
            b,
            Dopri5::new(Dopri5Options::with_rtol(1e-6)),
            0.0,
            &[1.0, 0.0],
            10.0,
            opts,
        ) {
            Err(IntegrationError::InvalidSetting { .. }) => continue,
            Err(e) => panic!("cap {cap}: {e}"),
            Ok(s) => s,
        };
        let mut failed = false;
        while s.system().impacts.is_empty() && s.t() < 10.0 {
            if s.step().is_err() {
                failed = true;
                break;
            }
        }
        if failed {
            continue;
        }
        let t = s.system().impacts[0];
        assert!(
            (t - t1).abs() < 1e-9,
            "cap {cap}: first impact at {t}, closed form {t1}"
        );
    }
}

/// The default cap locates the same impact to roundoff (held up).
#[test]
fn the_default_iteration_cap_locates_the_impact_to_roundoff() {
    let b = BouncingBall::new(9.81, 0.5);
    let t1 = b.first_impact(1.0);
    let s = solve(
        b,
        Dopri5::new(Dopri5Options::with_rtol(1e-6)),
        0.0,
        &[1.0, 0.0],
        10.0,
    )
    .unwrap();
    assert!((s.system().impacts[0] - t1).abs() < 1e-14);
}

/// A system of dimension 0 (no state: e.g. only a clock of events).
#[derive(Clone)]
struct Empty;
impl System for Empty {
    fn dim(&self) -> usize {
        0
    }
    fn rhs(&self, _t: f64, _y: &[f64], _d: &mut [f64]) {}
}
impl SecondOrder for Empty {
    fn accel(&self, _t: f64, _q: &[f64], _v: &[f64], _a: &mut [f64]) {}
}

fn empty_outcome<I: Integrator<Empty>>(m: I) -> String {
    let r = catch_unwind(AssertUnwindSafe(|| match solve(Empty, m, 0.0, &[], 1.0) {
        Ok(s) if s.t() == 1.0 => "reached the end".to_string(),
        Ok(s) => format!("stopped at {}", s.t()),
        Err(IntegrationError::InvalidSetting { field, .. }) => format!("refused: {field}"),
        Err(e) => format!("failed: {e}"),
    }));
    r.unwrap_or_else(|_| "panicked".into())
}

/// A zero-dimensional system under every method. RK4 and Verlet integrate it to t_end; Rodas
/// and auto refuse it as `InvalidSetting` `dim` ("rodas needs a state of at least one
/// component"). Expected Dopri5 and DOP853 to do one or the other. Seen: `StepSizeTooSmall` at
/// t = 0 with h = 5e-324 and 1e-323 ("the problem may be stiff or discontinuous there — loosen
/// rtol/atol or lower h_min"): the initial-step heuristic of an empty norm.
#[test]
fn a_zero_dimensional_system_is_integrated_or_refused_by_its_dimension() {
    let ok_outcome = |o: &str| o == "reached the end" || o == "refused: dim";
    for (name, o) in [
        ("rk4", empty_outcome(Rk4::new(1e-3))),
        ("verlet", empty_outcome(StormerVerlet::with_dt(1e-3))),
        ("rodas", empty_outcome(Rodas::new(Default::default()))),
        (
            "auto",
            empty_outcome(Auto::new(AutoOptions::with_rtol(1e-6))),
        ),
        ("dopri5", empty_outcome(Dopri5::new(Default::default()))),
        ("dop853", empty_outcome(Dop853::new(Default::default()))),
    ] {
        assert!(ok_outcome(&o), "{name}: {o}");
    }
}

/// README.md:406-408 "Störmer–Verlet keeps energy bounded over long conservative runs and has
/// a Newton half kick (`implicit = "newton"`) that is stable for stiff drag at any `dt`":
/// the oscillator over 10⁵ steps of 0.05 (≈ 800 periods): Verlet's energy error stays below
/// its first-period maximum × 1.01 while RK4's drifts monotonically; a linear drag of rate
/// k = 1e5 at dt = 1e-3 (k·dt = 100): fixed-point iteration fails with `NoConvergence`, Newton
/// finishes, bounded, its horizontal velocity damped by the trapezoidal rule's factor
/// (1 − kh/2)/(1 + kh/2) per step ("though not accurate at large `dt`"). Held up.
#[test]
fn verlet_energy_is_bounded_and_its_newton_kick_is_stable_for_stiff_drag() {
    let sv = StormerVerlet::new(VerletOptions {
        velocity_dependent: false,
        ..VerletOptions::new(0.05)
    });
    let mut s = Solver::new(HO, sv, 0.0, &[1.0, 0.0], 5000.0, SolverOptions::default()).unwrap();
    let e0 = HO.energy(&[1.0, 0.0]);
    let (mut first, mut worst) = (0.0f64, 0.0f64);
    while s.step().unwrap() != StepOutcome::ReachedEnd {
        let de = (HO.energy(s.y()) - e0).abs();
        if s.t() <= 2.0 * std::f64::consts::PI {
            first = first.max(de);
        }
        worst = worst.max(de);
    }
    assert!(
        worst <= 1.01 * first,
        "Verlet energy error {worst:e} against {first:e} in the first period"
    );
    let r = solve(HO, Rk4::new(0.05), 0.0, &[1.0, 0.0], 5000.0).unwrap();
    let rk_err = (HO.energy(r.y()) - e0).abs();
    assert!(
        rk_err > 10.0 * first.max(1e-12) || rk_err > 1e-6,
        "RK4 drift {rk_err:e}"
    );
    let drag = saltation::integrators::catalogue::LinearDragProjectile { g: 9.81, k: 1e5 };
    let y0 = [0.0, 0.0, 0.1, 0.1];
    let fp = solve(drag, StormerVerlet::with_dt(1e-3), 0.0, &y0, 0.1);
    assert!(
        matches!(fp, Err(IntegrationError::NoConvergence { .. })),
        "{:?}",
        fp.err()
    );
    let newton = StormerVerlet::new(VerletOptions {
        implicit: ImplicitSolve::Newton,
        ..VerletOptions::new(1e-3)
    });
    let s = solve(drag, newton, 0.0, &y0, 0.1).unwrap();
    // Stable, not accurate: each step multiplies u by the trapezoidal factor (1 − kh/2)/(1 + kh/2)
    // = −49/51, so u(0.1) = 0.1 · (49/51)^100 = 1.83e-3 (the exact u is 0.1 e^{−10⁴}).
    let factor: f64 = (1.0 - 50.0) / (1.0 + 50.0);
    assert!(rel(s.y()[2], 0.1 * factor.powi(100)) < 1e-6, "{:?}", s.y());
    assert!(s.y().iter().all(|v| v.abs() < 0.1), "{:?}", s.y());
}

/// The twelve readings `study readings --help` lists (its `--readings` possible values).
const READINGS: [&str; 12] = [
    "default",
    "angle-density",
    "angle-uniform",
    "fixed-step",
    "fixed-step-no-exclusion",
    "beta-cap-1",
    "beta-constant",
    "release-at-rest",
    "no-surface",
    "explicit-capped",
    "density-capped",
    "deep-capped",
];

/// `study readings --quick --seeds 4 --readings default,no-surface --out D` (its `--help`:
/// "--readings: Comma-separated reading names"). Its report.md (and `readings.json`
/// `findings`, which `reproduce` quotes into its own report.md when D is its `readings/`,
/// README.md:99) says "Not run (the extended readings; `--all` or `--readings` runs them):
/// fixed-step-no-exclusion, explicit-capped, density-capped, deep-capped." Expected every
/// reading that did not run to be listed (or the sentence to say that `--readings` chose a
/// subset): six more did not run (angle-density, angle-uniform, fixed-step, beta-cap-1,
/// beta-constant, release-at-rest), and the next line's "Readings whose … interval reaches
/// 2–2.5 …: none" then reads as a verdict over all of them. Seen: only the four extended ones.
#[test]
fn readings_report_lists_every_reading_it_did_not_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("readings");
    ok(&saltation(&[
        "study",
        "readings",
        "--quick",
        "--seeds",
        "4",
        "--readings",
        "default,no-surface",
        "--out",
        s(&out),
    ]));
    let ran: Vec<String> = common::cli::rows(&out.join("readings.csv"))
        .iter()
        .map(|r| r["reading"].clone())
        .collect();
    assert_eq!(ran, ["default", "no-surface"]);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let line = md
        .lines()
        .find(|l| l.contains("Not run"))
        .unwrap_or_else(|| panic!("{md}"));
    for r in READINGS.iter().filter(|r| !ran.iter().any(|x| x == *r)) {
        assert!(
            line.contains(r),
            "{r} did not run and is not listed: {line}"
        );
    }
}

/// Without `--readings` the default set runs and the four extended readings are "Not run"
/// (held up): the sentence is right in the case it was written for. Checked on the help text
/// only (running the eight default readings takes ~10 s): the help says so.
#[test]
fn readings_help_names_the_twelve_readings() {
    let o = saltation(&["study", "readings", "--help"]);
    ok(&o);
    let h = String::from_utf8_lossy(&o.stdout);
    for r in READINGS {
        assert!(h.contains(r), "{r}: {h}");
    }
}

/// `numbers --diameter 0.006 --density 1080 --shear-velocity 0.0429 --critical-shear-velocity
/// 0.0168` (run C-3 as Table 1 prints it; `--help`: "Critical shear velocity u*c (m/s); default
/// from van Rijn's Shields curve"). The record's own numbers must agree with each other:
/// u*c = √(θc (s − 1) g D) and T* = θ/θc − 1. Seen: `critical_shear_velocity` 0.0168 and
/// `t_star` 5.5207 (from the given u*c) beside `theta_c` 0.041633, van Rijn's, whose u*c would be
/// 0.0140 and T* 8.39; the θc of the given u*c is 0.05994. (`summary.json` and Python's
/// `Scene.numbers()` call the same number `theta_c_van_rijn`; `numbers` calls it `theta_c`.)
#[test]
fn numbers_with_a_given_critical_velocity_print_a_consistent_theta_c() {
    let v = json_of(&saltation(&[
        "numbers",
        "--diameter",
        "0.006",
        "--density",
        "1080",
        "--shear-velocity",
        "0.0429",
        "--critical-shear-velocity",
        "0.0168",
    ]));
    let sub = 0.08 * 9.81 * 0.006;
    let (th, usc, ts) = (
        v["theta"].as_f64().unwrap(),
        v["critical_shear_velocity"].as_f64().unwrap(),
        v["t_star"].as_f64().unwrap(),
    );
    assert_eq!(usc, 0.0168);
    assert!(
        rel(ts, 0.0429f64.powi(2) / 0.0168f64.powi(2) - 1.0) < 1e-12,
        "t_star {ts}"
    );
    if let Some(thc) = v["theta_c"].as_f64() {
        assert!(
            rel(thc, usc * usc / sub) < 1e-9,
            "theta_c {thc} is not the given u*c's {}",
            usc * usc / sub
        );
        assert!(
            rel(ts, th / thc - 1.0) < 1e-9,
            "t_star {ts} against theta/theta_c - 1 = {}",
            th / thc - 1.0
        );
    }
}

/// docs/model.md:1691-1700 (per kept collision: velocities moved to the contact instant by
/// ∓(1 − ρf/ρs) g dt/2, φ = atan2(zB − zA, xB − xA), Φ = (φ − atan2(wA − wB, uA − uB))/π
/// wrapped to [−½, ½), β the ratio of relative normal velocities) and the fits (β lognormal by
/// maximum likelihood), recomputed here from the raw films of `synth-collisions --n 50 --seed 3`
/// (noise-free: every k is 0): β to 1e-12 and Φ to 1e-14 against `collisions_analysed.csv`,
/// the naive fit's μ_ln, σ_ln (mean and n-denominator deviation of ln β) against
/// `calibration.json`, and `collision.toml` holding the corrected fit and parsing as a scene's
/// `[collision]` section (`scene --check`: ok). Held up.
#[test]
fn calibrate_recomputed_from_the_raw_films() {
    let dir = tempfile::tempdir().unwrap();
    synth(dir.path());
    let out = dir.path().join("cal");
    ok(&saltation(&[
        "calibrate",
        s(&dir.path().join("m.csv")),
        "--out",
        s(&out),
        "--resamples",
        "0",
    ]));
    let raw = common::cli::rows(&dir.path().join("m.csv"));
    let an = common::cli::rows(&out.join("collisions_analysed.csv"));
    assert_eq!(raw.len(), an.len());
    let f = common::cli::f;
    let mut lb = vec![];
    for (m, a) in raw.iter().zip(&an) {
        let gp = (1.0 - f(m, "rho_f") / f(m, "rho_s")) * 9.81 * f(m, "dt") / 2.0;
        let (nx, nz) = (f(m, "xb") - f(m, "xa"), f(m, "zb") - f(m, "za"));
        let l = nx.hypot(nz);
        let (nx, nz) = (nx / l, nz / l);
        let (wai, wbi, waf, wbf) = (
            f(m, "wai") - gp,
            f(m, "wbi") - gp,
            f(m, "waf") + gp,
            f(m, "wbf") + gp,
        );
        let vi = (f(m, "uai") - f(m, "ubi")) * nx + (wai - wbi) * nz;
        let vf = (f(m, "uaf") - f(m, "ubf")) * nx + (waf - wbf) * nz;
        let beta = -vf / vi;
        assert!(
            (beta - f(a, "beta")).abs() < 1e-12 * beta.abs().max(1.0),
            "{beta} {}",
            a["beta"]
        );
        let phi = nz.atan2(nx);
        let mut big_phi =
            (phi - (wai - wbi).atan2(f(m, "uai") - f(m, "ubi"))) / std::f64::consts::PI;
        big_phi = (big_phi + 0.5).rem_euclid(1.0) - 0.5;
        assert!(
            (big_phi - f(a, "Phi")).abs() < 1e-14,
            "{big_phi} {}",
            a["Phi"]
        );
        assert!((phi - f(a, "phi")).abs() < 1e-14);
        lb.push(beta.ln());
    }
    let n = lb.len() as f64;
    let mu = lb.iter().sum::<f64>() / n;
    let sd = (lb.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / n).sqrt();
    let j: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("calibration.json")).unwrap())
            .unwrap();
    assert!(
        rel(j["beta_naive"]["mu_ln"].as_f64().unwrap(), mu) < 1e-10,
        "{} {mu}",
        j["beta_naive"]["mu_ln"]
    );
    assert!(
        rel(j["beta_naive"]["sigma_ln"].as_f64().unwrap(), sd) < 1e-10,
        "{} {sd}",
        j["beta_naive"]["sigma_ln"]
    );
    let toml = std::fs::read_to_string(out.join("collision.toml")).unwrap();
    let num = |k: &str| -> f64 {
        toml.lines()
            .find_map(|l| l.strip_prefix(&format!("{k} = ")))
            .unwrap()
            .parse()
            .unwrap()
    };
    assert_eq!(num("beta_mu_ln"), j["beta"]["mu_ln"].as_f64().unwrap());
    assert_eq!(
        num("beta_sigma_ln"),
        j["beta"]["sigma_ln"].as_f64().unwrap()
    );
    let scene = write(
        dir.path(),
        "s.toml",
        &format!("duration = 0.5\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n{toml}"),
    );
    let c = saltation(&["scene", "--check", s(&scene)]);
    ok(&c);
    assert_eq!(String::from_utf8_lossy(&c.stdout).trim(), "ok");
}

/// A visitor that drops the ball of [`Ball`] with the method it is given.
struct DropBall;
impl MethodVisitor<Ball> for DropBall {
    type Output = Result<(Vec<f64>, Vec<(f64, f64)>), IntegrationError>;
    fn visit<I: Integrator<Ball> + Clone + Send>(self, m: I) -> Self::Output {
        let s = solve(
            Ball {
                impacts: vec![],
                apexes: vec![],
            },
            m,
            0.0,
            &[1.0, 0.0],
            10.0,
        )?;
        Ok((s.system().impacts.clone(), s.system().apexes.clone()))
    }
}

/// docs/model.md:130-134 "The method choice is one type, `integrators::Method` … (`Method::
/// from_settings`, defaults …) and run it through `Method::visit`, which builds the concrete
/// integrator". A user's own system through every name of `Method::NAMES` with default
/// settings: the ball's impacts agree across methods to 1e-13; a setting a method does not take
/// is `NotApplicable` naming it, an unknown name `Unknown` listing the six. Held up.
#[test]
fn a_users_system_runs_through_every_method_choice() {
    let mut first: Option<Vec<f64>> = None;
    for name in Method::NAMES {
        let m = Method::from_settings(name, MethodSettings::default()).unwrap();
        assert_eq!(m.name(), *name);
        let (imp, apex) = m.visit(DropBall).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!((imp.len(), apex.len()), (4, 3), "{name}");
        match &first {
            None => first = Some(imp),
            Some(f) => {
                for (a, b) in imp.iter().zip(f) {
                    assert!((a - b).abs() < 1e-13, "{name}: {a} vs {b}");
                }
            }
        }
    }
    let dt = MethodSettings {
        dt: Some(1e-3),
        ..Default::default()
    };
    let e = Method::from_settings("dopri5", dt).unwrap_err();
    assert_eq!(
        e,
        MethodSettingError::NotApplicable {
            method: "dopri5",
            setting: Setting::Dt
        }
    );
    let rt = MethodSettings {
        rtol: Some(1e-3),
        ..Default::default()
    };
    assert!(matches!(
        Method::from_settings("rk4", rt),
        Err(MethodSettingError::NotApplicable {
            setting: Setting::Rtol,
            ..
        })
    ));
    let im = MethodSettings {
        implicit: Some("newtonn"),
        ..Default::default()
    };
    assert!(Method::from_settings("verlet", im)
        .unwrap_err()
        .to_string()
        .contains("must be one of fixed_point, newton"));
    let u = Method::from_settings("euler", MethodSettings::default())
        .unwrap_err()
        .to_string();
    assert!(
        u.contains("dopri5, dop853, rodas, auto, rk4, verlet"),
        "{u}"
    );
}

/// Steps `s` to its end, returning every (t, y) after each step and the system's records.
fn trace<I: Integrator<Ball>>(
    s: &mut Solver<Ball, I>,
) -> (Vec<(u64, u64, u64)>, Vec<f64>, Counters) {
    let mut out = vec![];
    loop {
        let o = s.step().unwrap();
        out.push((s.t().to_bits(), s.y()[0].to_bits(), s.y()[1].to_bits()));
        if matches!(o, StepOutcome::ReachedEnd | StepOutcome::Stopped) {
            break;
        }
    }
    (out, s.system().impacts.clone(), s.counters())
}

fn clone_continues<I: Integrator<Ball> + Clone>(name: &str, m: I) {
    let mut a = Solver::new(
        Ball {
            impacts: vec![],
            apexes: vec![],
        },
        m,
        0.0,
        &[1.0, 0.0],
        10.0,
        SolverOptions::default(),
    )
    .unwrap();
    // Step to just after the first observed apex (the solver is then mid-step).
    loop {
        if a.step().unwrap() == StepOutcome::Event
            && a.last_event().action == Some(ResetAction::Observe)
        {
            break;
        }
    }
    let mut b = a.clone();
    let (ta, ia, ca) = trace(&mut a);
    let (tb, ib, cb) = trace(&mut b);
    assert_eq!(ta, tb, "{name}: the clone's steps differ");
    assert_eq!(ia, ib, "{name}");
    assert_eq!(ca, cb, "{name}");
}

/// src/integrators/driver.rs (`Solver`, "Checkpoints and memory"): "a clone … continues exactly
/// as the original would (the same steps, events, samples and outputs, bit for bit)", also
/// while the rest of a step is still to be scanned after an observed event. A user's ball with
/// an observed apex, cloned right after it, under every method: the same bits at every step,
/// the same impacts and counters. Held up.
#[test]
fn a_clone_taken_after_an_observed_event_continues_bit_for_bit() {
    clone_continues("rk4", Rk4::new(1e-3));
    clone_continues("verlet", StormerVerlet::with_dt(1e-3));
    clone_continues("dopri5", Dopri5::new(Dopri5Options::with_rtol(1e-8)));
    clone_continues("dop853", Dop853::new(Dop853Options::with_rtol(1e-8)));
    clone_continues("rodas", Rodas::new(RodasOptions::with_rtol(1e-8)));
    clone_continues("auto", Auto::new(AutoOptions::with_rtol(1e-8)));
}
