//! Per-solve time of the canonical problem "flight" (Ref2002 grain in the log-law flow, 0.25 s,
//! no events) with our [`Dop853`] and the `ode_solvers` crate's Dop853 at the same tolerances
//! (rtol 1e-8 and 1e-10, atol = rtol·1e-3), with our Dopri5 alongside for scale. Ours runs
//! twice: with the seventh-order dense output (15 RHS per step, what events need) and without
//! it (12 per step, like `ode_solvers` in `Sparse` output). Work counts (RHS evaluations) are
//! printed once per setting so time and work can be read side by side.
//!
//! `cargo bench --bench dop853` (about 30 s on 2 cores; `-- --quick` for a rough run).

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ode_solvers::{Dop853 as PeerDop853, OutputType, Vector4};
use saltation::integrators::{
    Counters, Dop853, Dop853Options, Dopri5, Dopri5Options, Integrator, Solver, SolverOptions,
    System,
};
use saltation::physics::reference::Ref2002;
use saltation::studies::canonical::{Problem, FLIGHT_T_END};

const RTOLS: [f64; 2] = [1e-8, 1e-10];

struct Peer(Ref2002);

impl ode_solvers::System<f64, Vector4<f64>> for Peer {
    fn system(&self, t: f64, y: &Vector4<f64>, dy: &mut Vector4<f64>) {
        self.0.rhs(t, y.as_slice(), dy.as_mut_slice());
    }
}

/// Our solve of "flight" with `method`: the final `u` and the counters.
fn ours<I: Integrator<Ref2002>>(method: I) -> (f64, Counters) {
    let model = Problem::Flight.model();
    let y0 = Problem::Flight.initial_state(&model);
    let mut s = Solver::new(
        model,
        method,
        0.0,
        &y0,
        FLIGHT_T_END,
        SolverOptions::default(),
    )
    .unwrap();
    s.solve_until(|_| {}).unwrap();
    (s.y()[2], s.counters())
}

/// `ode_solvers`' Dop853 on "flight": the final `u` and its RHS count.
fn peer(rtol: f64) -> (f64, u32) {
    let model = Problem::Flight.model();
    let y0 = Problem::Flight.initial_state(&model);
    let mut s = PeerDop853::new(
        Peer(model),
        0.0,
        FLIGHT_T_END,
        FLIGHT_T_END,
        Vector4::from_column_slice(&y0),
        rtol,
        rtol * 1e-3,
    );
    s.set_output(OutputType::Sparse);
    let stats = s.integrate().unwrap();
    (s.y_out().last().unwrap()[2], stats.num_eval)
}

fn dop853(rtol: f64, dense_output: bool) -> Dop853 {
    Dop853::new(Dop853Options {
        dense_output,
        ..Dop853Options::with_rtol(rtol)
    })
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("dop853_flight");
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_secs(2));
    g.sample_size(20);
    for rtol in RTOLS {
        let label = format!("{rtol:e}");
        let (u_d, c_d) = ours(dop853(rtol, true));
        let (u_s, c_s) = ours(dop853(rtol, false));
        let (u_5, c_5) = ours(Dopri5::new(Dopri5Options::with_rtol(rtol)));
        let (u_p, n_p) = peer(rtol);
        eprintln!(
            "work flight/{label}: dop853 {} rhs ({} steps, {} rejected, u {u_d:.15}); \
             dop853 without dense output {} rhs (u {u_s:.15}); ode_solvers dop853 {n_p} rhs \
             (u {u_p:.15}); dopri5 {} rhs (u {u_5:.15})",
            c_d.rhs_evals, c_d.steps_accepted, c_d.steps_rejected, c_s.rhs_evals, c_5.rhs_evals
        );
        g.bench_with_input(BenchmarkId::new("dop853", &label), &rtol, |b, r| {
            b.iter(|| ours(dop853(*r, true)))
        });
        g.bench_with_input(
            BenchmarkId::new("dop853_no_dense", &label),
            &rtol,
            |b, r| b.iter(|| ours(dop853(*r, false))),
        );
        g.bench_with_input(
            BenchmarkId::new("ode_solvers_dop853", &label),
            &rtol,
            |b, r| b.iter(|| peer(*r)),
        );
        g.bench_with_input(BenchmarkId::new("dopri5", &label), &rtol, |b, r| {
            b.iter(|| ours(Dopri5::new(Dopri5Options::with_rtol(*r))))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
