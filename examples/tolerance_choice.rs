//! How the integrator setting changes mean SH over ~1000 hops of one grain (C-3), against a
//! Dopri5 run at rtol 1e-12, and what a hop costs. Backs the README's choice of the default
//! tolerance. `cargo run --release --example tolerance_choice`
use std::time::Instant;

use saltation::scene::{Scene, TEMPLATE};
use saltation::sim::run_scene;

fn run(method: &str) -> (f64, usize, f64, f64, f64) {
    let text = TEMPLATE
        .replace("duration = 10.0", "duration = 480.0")
        .replace(
            "method = \"dopri5\"",
            &format!("method = \"{}\"", method.split(' ').next().unwrap()),
        )
        .replace("rtol = 1e-6 ", method.split_once(' ').unwrap().1);
    let scene = Scene::from_toml(&text).unwrap();
    let t = Instant::now();
    let out = run_scene(&scene).unwrap();
    let wall = t.elapsed().as_secs_f64();
    let sh: Vec<f64> = out
        .hops()
        .filter(|h| h.counted)
        .map(|h| h.sh / 0.006)
        .collect();
    let mean = sh.iter().sum::<f64>() / sh.len() as f64;
    let sd = (sh.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (sh.len() - 1) as f64).sqrt();
    let hops = out.counters().hops as usize;
    (
        mean,
        hops,
        out.counters().rhs_evals as f64 / hops as f64,
        wall / hops as f64,
        sd / (sh.len() as f64).sqrt(),
    )
}

fn main() {
    let (reference, n, _, _, se) = run("dopri5 rtol = 1e-12");
    println!("reference dopri5 rtol 1e-12: mean SH/D = {reference:.6} over the counted of {n} hops (standard error {se:.4})");
    println!("| setting | mean SH/D | rel. diff vs 1e-12 | RHS/hop | µs/hop |");
    for m in [
        "dopri5 rtol = 1e-3",
        "dopri5 rtol = 1e-4",
        "dopri5 rtol = 1e-5",
        "dopri5 rtol = 1e-6",
        "dopri5 rtol = 1e-8",
        "dopri5 rtol = 1e-10",
        "rk4 dt = 1e-3",
        "rk4 dt = 1e-4",
        "verlet dt = 1e-4",
        "verlet dt = 1e-5",
    ] {
        let (mean, _, rhs, sec, _) = run(m);
        println!(
            "| {m} | {mean:.5} | {:.2e} | {rhs:.0} | {:.1} |",
            ((mean - reference) / reference).abs(),
            sec * 1e6
        );
    }
}
