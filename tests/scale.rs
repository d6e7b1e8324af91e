//! Many grains at scale (issue 12): contacts located on the methods' own continuous output,
//! and outputs that do not depend on the thread count.

use saltation::scene::Scene;
use saltation::sim::simulate_scene;

fn scene(body: &str) -> Scene {
    Scene::from_toml(body).unwrap_or_else(|e| panic!("{e}\n{body}"))
}

/// Two grains thrown at each other in nearly still water (u* = 1e-6 m/s), B a little higher
/// than A so that they meet off-centre, mid-flight (t ≈ 0.039 s), long before either lands.
fn head_on(integrator: &str) -> String {
    format!(
        "duration = 0.06\n[flow]\nshear_velocity = 1e-6\n[grains]\ndiameter = 0.006\ndensity = 2650.0\n\
         [integrator]\n{integrator}\n[grains.release]\nschedule = \"list\"\n\
         [[grains.release.grain]]\nt = 0.0\nx = -0.02\nheight = 4.0\nu = 0.5\nw = 0.1\n\
         [[grains.release.grain]]\nt = 0.0\nx = 0.02\nheight = 4.6\nu = -0.5\n\
         [collision]\nmodel = \"geometric\"\nbeta = \"constant\"\nbeta_constant = 0.8\n"
    )
}

/// The time of the first (and only) contact of [`head_on`].
fn contact_time(integrator: &str) -> f64 {
    let out = simulate_scene(&scene(&head_on(integrator))).unwrap();
    assert_eq!(out.collisions.len(), 1, "{:?}", out.collisions);
    out.collisions[0].t
}

/// Least-squares slope of `ln y` against `ln x`.
fn log_slope(x: &[f64], y: &[f64]) -> f64 {
    let (lx, ly): (Vec<f64>, Vec<f64>) = x.iter().zip(y).map(|(a, b)| (a.ln(), b.ln())).unzip();
    let n = lx.len() as f64;
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = lx.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// The reference contact time of [`head_on`]: DOP853 at rtol 1e-13 (its order-7 interpolant),
/// checked against an independent computation, RK4 at dt = 1.25e-4 s with its own cubic
/// Hermite (the two agree to 2e-14 s, measured).
fn reference() -> f64 {
    let tight = contact_time("method = \"dop853\"\nrtol = 1e-13");
    let rk4 = contact_time("method = \"rk4\"\ndt = 1.25e-4");
    assert!((tight - rk4).abs() < 1e-13, "{tight} vs {rk4}");
    tight
}

/// A contact time converges at the order of the method and its continuous output, now that
/// contacts are located on that output. Fixed-step methods, dt halved from 4 ms: RK4 (order 4,
/// cubic Hermite with local error O(h⁴)) measures slope 3.9, Störmer–Verlet (order 2) 2.0.
/// Adaptive methods, rtol from 1e-4 to 1e-9: errors follow the tolerance (measured slopes in
/// rtol: Dopri5 0.78, DOP853 0.72, Rodas 1.00) down to 2e-12 s at rtol 1e-9. On step-end
/// Hermite records (before this change) DOP853 was 7.6e-6 s off at rtol 1e-6 (now 3.7e-9) and
/// stalled at 3.8e-7 s at rtol 1e-9 (slope 0.31)
/// and Rodas at 4e-10 s: the records' O(h⁴) error, with the long steps of a high-order method.
#[test]
fn contact_time_converges_with_the_method_order() {
    let reference = reference();
    let dts = [4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4];
    for (method, order) in [("rk4", 4.0), ("verlet", 2.0)] {
        let errs: Vec<f64> = dts
            .iter()
            .map(|dt| {
                (contact_time(&format!("method = \"{method}\"\ndt = {dt}")) - reference).abs()
            })
            .collect();
        let slope = log_slope(&dts, &errs);
        assert!(
            (slope - order).abs() < 0.3,
            "{method}: slope {slope}, errors {errs:?}"
        );
    }
    let rtols = [1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9];
    for method in ["dopri5", "dop853", "rodas"] {
        let errs: Vec<f64> = rtols
            .iter()
            .map(|r| {
                (contact_time(&format!("method = \"{method}\"\nrtol = {r}")) - reference).abs()
            })
            .collect();
        let slope = log_slope(&rtols, &errs);
        assert!(
            slope > 0.6,
            "{method}: slope {slope} in rtol, errors {errs:?}"
        );
        assert!(errs[5] < 1e-11, "{method}: error {} at rtol 1e-9", errs[5]);
        assert!(errs[2] < 5e-9, "{method}: error {} at rtol 1e-6", errs[2]);
    }
}
