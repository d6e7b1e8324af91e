//! "Model only what a scene requires": one grain under run C-3 for ~1000 hops with drag only,
//! drag + lift, all forces (drag + lift + added mass), and all forces with grain–grain
//! collisions switched on (a one-grain world: the collision machinery with nobody to hit).
//! Time per hop, RHS evaluations per hop and time per evaluation are printed.
//!
//! `cargo bench --bench terms` (about 30 s).

use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use saltation::scene::Scene;
use saltation::sim::simulate_scene;

fn scene(forces: &str, collision: &str) -> Scene {
    Scene::from_toml(&format!(
        "duration = 480.0\n[flow]\nshear_velocity = 0.0429\ncritical_shear_velocity = 0.0168\ndepth = 0.05\nslope = 0.005\n\
         [forces]\n{forces}\n[collision]\n{collision}\n"
    ))
    .unwrap()
}

fn bench(c: &mut Criterion) {
    let cases = [
        (
            "drag_only",
            scene(
                "lift = \"none\"\nadded_mass_coefficient = 0.0",
                "model = \"none\"",
            ),
        ),
        (
            "drag_lift",
            scene(
                "lift = \"wiberg_smith\"\nadded_mass_coefficient = 0.0",
                "model = \"none\"",
            ),
        ),
        (
            "all_forces",
            scene(
                "lift = \"wiberg_smith\"\nadded_mass_coefficient = 0.5",
                "model = \"none\"",
            ),
        ),
        (
            "all_forces_collisions_on",
            scene(
                "lift = \"wiberg_smith\"\nadded_mass_coefficient = 0.5",
                "model = \"paper\"",
            ),
        ),
    ];
    let mut g = c.benchmark_group("terms_c3_one_grain");
    g.sample_size(10);
    g.warm_up_time(Duration::from_millis(300));
    g.measurement_time(Duration::from_secs(2));
    for (name, s) in &cases {
        let t = Instant::now();
        let out = simulate_scene(s).unwrap();
        let secs = t.elapsed().as_secs_f64();
        let k = out.run.counters();
        eprintln!(
            "work {name}: {} hops, {:.1} RHS/hop, {:.2} µs/hop, {:.1} ns/RHS",
            k.hops,
            k.rhs_evals as f64 / k.hops as f64,
            secs / k.hops as f64 * 1e6,
            secs / k.rhs_evals as f64 * 1e9
        );
        g.bench_with_input(BenchmarkId::from_parameter(name), s, |b, s| {
            b.iter(|| simulate_scene(s).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
