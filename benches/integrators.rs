//! Per-solve time of the canonical problems "flight" and "hop" for every integrator over a
//! sweep of settings, with the peer `ode_solvers` (Dopri5 and Rk4) on "flight" at the same
//! settings in the same run, and our Dopri5 with the peer's step-size controller
//! (`dopri5_hairer`: the same steps as the peer's, so the times compare the cost per step). Work counts (RHS evaluations) are printed once per setting so
//! time and work can be read side by side.
//!
//! `cargo bench --bench integrators` (about 2 minutes on 2 cores).

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ode_solvers::{Dopri5 as PeerDopri5, OutputType, Rk4 as PeerRk4, Vector4};
use saltation::integrators::{Dopri5, Dopri5Options, Method, Solver, SolverOptions, System};
use saltation::physics::reference::{Ref2002, Ref2002Params};
use saltation::studies::canonical::{self, Problem, FLIGHT_T_END};

const RTOLS: [f64; 6] = [1e-3, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12];
const DTS: [f64; 3] = [1e-3, 1e-4, 1e-5];

struct Peer(Ref2002);

impl ode_solvers::System<f64, Vector4<f64>> for Peer {
    fn system(&self, t: f64, y: &Vector4<f64>, dy: &mut Vector4<f64>) {
        self.0.rhs(t, y.as_slice(), dy.as_mut_slice());
    }
}

fn flight_y0() -> Vector4<f64> {
    Vector4::new(0.0, 0.012, 0.10, 0.10)
}

fn peer_dopri5(rtol: f64) -> f64 {
    let (evals, _, u) = peer_dopri5_work(rtol);
    std::hint::black_box(evals as f64 + u)
}

/// Our Dopri5 with `dopri5.f`'s controller (`Dopri5Options::hairer_controller`), the one
/// `ode_solvers` implements: the same step sequence as the peer, so the two times compare the
/// implementations' cost per step (the default, with the predictive term, takes other steps).
fn ours_dopri5_hairer(rtol: f64) -> (u64, u64, f64) {
    let model = Ref2002::new(Ref2002Params::default(), false);
    let opts = Dopri5Options::with_tolerances(rtol, rtol * 1e-3).hairer_controller();
    let y0 = Problem::Flight.initial_state(&model);
    let mut s = Solver::new(
        model,
        Dopri5::new(opts),
        0.0,
        &y0,
        FLIGHT_T_END,
        SolverOptions::default(),
    )
    .unwrap();
    s.solve_until(|_| {}).unwrap();
    let c = s.counters();
    (c.rhs_evals, c.steps_accepted, s.y()[2])
}

/// The peer's Dopri5 on flight: RHS evaluations, accepted steps and the final `u`.
fn peer_dopri5_work(rtol: f64) -> (u64, u64, f64) {
    let model = Ref2002::new(Ref2002Params::default(), false);
    let mut s = PeerDopri5::new(Peer(model), 0.0, 0.25, 0.25, flight_y0(), rtol, rtol * 1e-3);
    s.set_output(OutputType::Sparse);
    let stats = s.integrate().unwrap();
    let u = s.y_out().last().unwrap()[2];
    (stats.num_eval as u64, stats.accepted_steps as u64, u)
}

fn peer_rk4(dt: f64) -> f64 {
    let model = Ref2002::new(Ref2002Params::default(), false);
    let mut s = PeerRk4::new(Peer(model), 0.0, flight_y0(), 0.25, dt);
    s.integrate().unwrap();
    std::hint::black_box(s.y_out().last().unwrap()[2])
}

fn print_work(problem: Problem, m: Method, label: &str) {
    let o = canonical::solve(problem, m).unwrap();
    eprintln!(
        "work {:?}/{}/{label}: rhs_evals {} steps {} rejected {}",
        problem,
        m.name(),
        o.rhs_evals,
        o.steps_accepted,
        o.steps_rejected
    );
}

fn bench(c: &mut Criterion) {
    for problem in [Problem::Flight, Problem::Hop] {
        let mut g = c.benchmark_group(format!("{problem:?}").to_lowercase());
        g.warm_up_time(Duration::from_millis(500));
        g.measurement_time(Duration::from_secs(2));
        g.sample_size(20);
        for rtol in RTOLS {
            let atol = rtol * 1e-3;
            for m in [
                Method::Dopri5 { rtol, atol },
                Method::Dop853 { rtol, atol },
                Method::Rodas { rtol, atol },
                Method::Auto { rtol, atol },
            ] {
                // Rodas (order 4) at rtol 1e-12 takes tens of thousands of steps: left out.
                if m.name() == "rodas" && rtol < 1e-10 {
                    continue;
                }
                print_work(problem, m, &format!("{rtol:e}"));
                g.bench_with_input(
                    BenchmarkId::new(m.name(), format!("{rtol:e}")),
                    &m,
                    |b, m| b.iter(|| canonical::solve(problem, *m).unwrap()),
                );
            }
            if problem == Problem::Flight {
                let (evals, steps, _) = ours_dopri5_hairer(rtol);
                let (peer_evals, peer_steps, _) = peer_dopri5_work(rtol);
                eprintln!(
                    "work Flight/dopri5_hairer/{rtol:e}: rhs_evals {evals} steps {steps}; \
                     ode_solvers_dopri5: rhs_evals {peer_evals} steps {peer_steps}"
                );
                g.bench_with_input(
                    BenchmarkId::new("dopri5_hairer", format!("{rtol:e}")),
                    &rtol,
                    |b, r| b.iter(|| ours_dopri5_hairer(*r)),
                );
                g.bench_with_input(
                    BenchmarkId::new("ode_solvers_dopri5", format!("{rtol:e}")),
                    &rtol,
                    |b, r| b.iter(|| peer_dopri5(*r)),
                );
            }
        }
        for dt in DTS {
            for m in [Method::Rk4 { dt }, Method::Verlet { dt, newton: false }] {
                print_work(problem, m, &format!("{dt:e}"));
                g.bench_with_input(BenchmarkId::new(m.name(), format!("{dt:e}")), &m, |b, m| {
                    b.iter(|| canonical::solve(problem, *m).unwrap())
                });
            }
            if problem == Problem::Flight {
                g.bench_with_input(
                    BenchmarkId::new("ode_solvers_rk4", format!("{dt:e}")),
                    &dt,
                    |b, dt| b.iter(|| peer_rk4(*dt)),
                );
            }
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
