//! One grain's ~1000 hops under the paper's run C-3 conditions (Table 1) with each
//! integrator: the cost per hop (time here; RHS evaluations per hop are printed once).
//!
//! `cargo bench --bench grain` (about 1 minute). Divide the time per iteration by the printed
//! hop count for the cost per hop.

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use saltation::scene::{IntegratorSection, Scene, SceneFile};
use saltation::sim::run_scene;

/// The template (run C-3, one grain) for 480 s with the given integrator.
fn scene(integrator: IntegratorSection) -> Scene {
    SceneFile::template()
        .with_duration(480.0)
        .with_integrator(integrator)
        .validate()
        .unwrap()
}

/// The adaptive method `name` at `rtol` (default atol).
fn adaptive(name: &str, rtol: f64) -> IntegratorSection {
    IntegratorSection {
        method: Some(name.into()),
        rtol: Some(rtol),
        ..IntegratorSection::default()
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("c3_1000_hops");
    g.sample_size(10);
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_secs(3));
    for (method, setting, integrator) in [
        (
            "dopri5",
            "rtol = 1e-4",
            IntegratorSection::dopri5(1e-4, None),
        ),
        (
            "dopri5",
            "rtol = 1e-6",
            IntegratorSection::dopri5(1e-6, None),
        ),
        (
            "dopri5",
            "rtol = 1e-8",
            IntegratorSection::dopri5(1e-8, None),
        ),
        ("dop853", "rtol = 1e-6", adaptive("dop853", 1e-6)),
        ("rodas", "rtol = 1e-6", adaptive("rodas", 1e-6)),
        ("auto", "rtol = 1e-6", adaptive("auto", 1e-6)),
        ("rk4", "dt = 1e-3", IntegratorSection::rk4(1e-3)),
        ("verlet", "dt = 1e-3", IntegratorSection::verlet(1e-3)),
    ] {
        let s = scene(integrator);
        let out = run_scene(&s).unwrap();
        let c = out.counters();
        eprintln!(
            "work {method} {setting}: hops {} rhs_evals/hop {:.1}",
            c.hops,
            c.rhs_evals as f64 / c.hops as f64
        );
        g.bench_with_input(
            BenchmarkId::new(method, setting.replace(" = ", "_")),
            &s,
            |b, s| b.iter(|| run_scene(s).unwrap()),
        );
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
