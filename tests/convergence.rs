//! Measured convergence orders (issue 2): the slope of log(error) against log(h) on problems
//! with exact solutions (`saltation::integrators::catalogue`), each within ±0.2 of the order.

mod common;

use common::{integrate, loglog_slope, max_abs_diff};
use saltation::integrators::catalogue::{
    ExponentialDecay, HarmonicOscillator, LinearDragProjectile,
};
use saltation::integrators::{
    Counters, Dopri5, Dopri5Options, Integrator, Rk4, StormerVerlet, System,
};

const DECAY: ExponentialDecay = ExponentialDecay { lambda: 1.0 };
const OSC: HarmonicOscillator = HarmonicOscillator { omega: 1.0 };
const DRAG: LinearDragProjectile = LinearDragProjectile { g: 9.81, k: 2.0 };
const DRAG_Y0: [f64; 4] = [0.0, 0.0, 3.0, 5.0];
const T_END: f64 = 1.0;

fn dopri5_fixed(h: f64) -> Dopri5 {
    Dopri5::new(Dopri5Options {
        fixed_step: Some(h),
        ..Dopri5Options::default()
    })
}

/// Global errors at `T_END` of the two second-order problems for step `h`.
fn second_order_errors<M>(make: &impl Fn(f64) -> M, h: f64) -> Vec<f64>
where
    M: Integrator<HarmonicOscillator> + Integrator<LinearDragProjectile>,
{
    let y = integrate(OSC, make(h), &[1.0, 0.0], T_END);
    let e_osc = max_abs_diff(&y, &OSC.exact([1.0, 0.0], T_END));
    let y = integrate(DRAG, make(h), &DRAG_Y0, T_END);
    vec![e_osc, max_abs_diff(&y, &DRAG.exact(DRAG_Y0, T_END))]
}

fn decay_error<M: Integrator<ExponentialDecay>>(make: &impl Fn(f64) -> M, h: f64) -> f64 {
    let y = integrate(DECAY, make(h), &[1.0], T_END);
    (y[0] - DECAY.exact(1.0, T_END)).abs()
}

fn check_slope(name: &str, problem: &str, hs: &[f64], e: &[f64], order: f64) {
    let slope = loglog_slope(hs, e);
    assert!(
        (slope - order).abs() <= 0.2,
        "{name}, {problem}: measured order {slope:.3}, expected {order} ± 0.2 (errors {e:?})"
    );
}

fn assert_orders<M>(name: &str, make: impl Fn(f64) -> M, steps: &[usize], order: f64)
where
    M: Integrator<HarmonicOscillator> + Integrator<LinearDragProjectile>,
{
    let hs: Vec<f64> = steps.iter().map(|n| T_END / *n as f64).collect();
    let errs: Vec<Vec<f64>> = hs.iter().map(|h| second_order_errors(&make, *h)).collect();
    for (p, problem) in ["harmonic oscillator", "linear-drag projectile"]
        .iter()
        .enumerate()
    {
        let e: Vec<f64> = errs.iter().map(|v| v[p]).collect();
        check_slope(name, problem, &hs, &e, order);
    }
}

fn assert_decay_order<M: Integrator<ExponentialDecay>>(
    name: &str,
    make: impl Fn(f64) -> M,
    steps: &[usize],
    order: f64,
) {
    let hs: Vec<f64> = steps.iter().map(|n| T_END / *n as f64).collect();
    let e: Vec<f64> = hs.iter().map(|h| decay_error(&make, *h)).collect();
    check_slope(name, "exponential decay", &hs, &e, order);
}

#[test]
fn rk4_is_fourth_order() {
    assert_orders("rk4", Rk4::new, &[10, 20, 40, 80, 160], 4.0);
    assert_decay_order("rk4", Rk4::new, &[10, 20, 40, 80, 160], 4.0);
}

#[test]
fn dopri5_fixed_step_is_fifth_order() {
    assert_orders("dopri5 fixed step", dopri5_fixed, &[8, 16, 32, 64], 5.0);
    assert_decay_order("dopri5 fixed step", dopri5_fixed, &[8, 16, 32, 64], 5.0);
}

#[test]
fn verlet_is_second_order() {
    // Harmonic oscillator (position-only force: the explicit symplectic method) and the
    // projectile with linear drag (velocity-dependent: implicit half kick).
    assert_orders(
        "verlet",
        StormerVerlet::with_dt,
        &[20, 40, 80, 160, 320],
        2.0,
    );
}

/// Largest error of the continuous output over one step from the exact initial value, sampled
/// at θ = 0.1 … 0.9. A continuous output of order p has local error O(h^(p+1)).
fn local_dense_error<S: System, M: Integrator<S>>(
    sys: &S,
    mut method: M,
    y0: &[f64],
    h: f64,
    exact: impl Fn(f64) -> Vec<f64>,
) -> f64 {
    let mut ctr = Counters::default();
    method.start(sys, 0.0, y0, &mut ctr).unwrap();
    method.step(sys, h, &mut ctr).unwrap();
    assert_eq!(method.t(), h);
    let mut out = vec![0.0; y0.len()];
    (1..10)
        .map(|j| {
            let t = h * j as f64 / 10.0;
            method.dense(t, &mut out);
            max_abs_diff(&out, &exact(t))
        })
        .fold(0.0, f64::max)
}

const DENSE_STEPS: [f64; 5] = [0.2, 0.1, 0.05, 0.025, 0.0125];

fn check_dense(name: &str, problem: &str, e: &[f64], order: f64) {
    let measured = loglog_slope(&DENSE_STEPS, e) - 1.0;
    assert!(
        (measured - order).abs() <= 0.2,
        "{name} dense output, {problem}: measured order {measured:.3}, expected {order} ± 0.2 \
         (local errors {e:?})"
    );
}

fn assert_dense_order<M>(name: &str, make: impl Fn(f64) -> M, order: f64)
where
    M: Integrator<HarmonicOscillator> + Integrator<LinearDragProjectile>,
{
    let osc: Vec<f64> = DENSE_STEPS
        .iter()
        .map(|&h| {
            local_dense_error(&OSC, make(h), &[1.0, 0.0], h, |t| {
                OSC.exact([1.0, 0.0], t).to_vec()
            })
        })
        .collect();
    check_dense(name, "harmonic oscillator", &osc, order);
    let drag: Vec<f64> = DENSE_STEPS
        .iter()
        .map(|&h| {
            local_dense_error(&DRAG, make(h), &DRAG_Y0, h, |t| {
                DRAG.exact(DRAG_Y0, t).to_vec()
            })
        })
        .collect();
    check_dense(name, "linear-drag projectile", &drag, order);
}

fn assert_decay_dense_order<M: Integrator<ExponentialDecay>>(
    name: &str,
    make: impl Fn(f64) -> M,
    order: f64,
) {
    let e: Vec<f64> = DENSE_STEPS
        .iter()
        .map(|&h| local_dense_error(&DECAY, make(h), &[1.0], h, |t| vec![DECAY.exact(1.0, t)]))
        .collect();
    check_dense(name, "exponential decay", &e, order);
}

#[test]
fn dopri5_dense_output_is_fourth_order() {
    assert_dense_order("dopri5", dopri5_fixed, 4.0);
    assert_decay_dense_order("dopri5", dopri5_fixed, 4.0);
}

#[test]
fn rk4_hermite_output_is_third_order() {
    assert_dense_order("rk4", Rk4::new, 3.0);
    assert_decay_dense_order("rk4", Rk4::new, 3.0);
}

#[test]
fn verlet_hermite_output_is_second_order() {
    assert_dense_order("verlet", StormerVerlet::with_dt, 2.0);
}

/// Global error of adaptive Dopri5 falls roughly in proportion to rtol over 1e-4..1e-10
/// (atol = rtol·1e-3), on the projectile with linear drag (exact solution above).
#[test]
fn dopri5_error_is_proportional_to_tolerance() {
    let t_end = 2.0;
    let exact = DRAG.exact(DRAG_Y0, t_end);
    let rtols = [1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10];
    let errs: Vec<f64> = rtols
        .iter()
        .map(|&r| {
            let y = integrate(
                DRAG,
                Dopri5::new(Dopri5Options::with_rtol(r)),
                &DRAG_Y0,
                t_end,
            );
            // Error relative to the solution's scale (its largest component).
            max_abs_diff(&y, &exact) / exact.iter().fold(0.0f64, |m, v| m.max(v.abs()))
        })
        .collect();
    let slope = loglog_slope(&rtols, &errs);
    assert!(
        (0.75..=1.15).contains(&slope),
        "error vs rtol slope {slope:.3} (errors {errs:?})"
    );
    for (r, e) in rtols.iter().zip(&errs) {
        assert!(*e < 10.0 * r, "rtol {r:e}: error {e:e} exceeds 10·rtol");
    }
}
