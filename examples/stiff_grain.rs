//! Is a tiny grain stiff enough for Rodas4 to beat Dopri5? Cost of one hop and of a fixed
//! flight time of a 50 µm quartz grain (the tiny-grain scene of `tests/extremes.rs`:
//! u* = 0.02 m/s, D = 50 µm, ρs = 2650 kg/m³; drag relaxation time ≈ 0.44 ms) and, for
//! contrast, of the 6 mm reference grain (ref-2002), at rtol 1e-6: right-hand side
//! evaluations, Jacobians, steps and wall time per solve, for Dopri5 and for Rodas with the
//! analytic Jacobian (`Flight::jacobian`) and with finite differences.
//!
//! `cargo run --release --example stiff_grain`
//!
//! Measured (2026-12-13, shared 2-core machine, wall times ±50 % between runs):
//!
//! | case | Dopri5 steps / RHS / µs | Rodas (analytic J) steps / RHS / J / µs | Rodas (FD J) RHS / µs |
//! |---|---|---|---|
//! | 50 µm, one hop (6.1 ms ≈ 14 τ) | 37 / 226 / 31–50 | 53 / 332 / 53 / 96–126 | 544 / 151–172 |
//! | 50 µm, 0.3 s of flight (≈ 700 τ) | 272 / 1640 / 240–304 | 64 / 391 / 64 / 85–88 | 647 / 105–179 |
//! | 6 mm ref-2002, 0.25 s | 14 / 86 / 11–12 | 29 / 176 / 29 / 38–78 | 292 / 47–74 |
//!
//! `auto` (measured 2026-12-14, same machine): one 50 µm hop 37 steps / 228 RHS / 53 µs, no
//! switch (Dopri5's `h·|λ|` never stays above 2.97 for 15 of the hop's 37 steps); 0.3 s of
//! flight 68 steps / 434 RHS / 14 Jacobians / 162 µs with one switch to Rodas (3.8× fewer RHS
//! than Dopri5); the 6 mm grain 14 steps / 88 RHS, no switch. So for the mean SH of a 50 µm
//! grain, a statistic of hops, neither Rodas nor auto is 3× cheaper than Dopri5: each hop
//! (≈ 14 τ) is accuracy-limited, not stability-limited; only flights much longer than τ are.
//!
//! A hop of a tiny grain is too short to be stiff: Dopri5's step is set by accuracy there and
//! it is 2–4× cheaper. Over long flights Dopri5 is held at its stability limit (h ≈ 1.1 ms ≈
//! 2.5 τ, without a single stiffness flag) and Rodas takes 4× fewer steps and RHS
//! evaluations and about 3× less time.
use std::time::Instant;

use saltation::integrators::{
    Auto, AutoOptions, Counters, Direction, Dopri5, Dopri5Options, FiredEvent, Integrator,
    ResetAction, Rodas, RodasOptions, Solver, SolverOptions, System,
};
use saltation::physics::reference::Ref2002Params;
use saltation::physics::{Flight, Fluid, ForceSet, Grain, LogLaw, Roughness};
use saltation::scene::Scene;

/// A grain in flight, landing (stop) when its centre falls through `z_land` if `land`.
struct Hop {
    flight: Flight,
    analytic: bool,
    z_land: Option<f64>,
}

impl System for Hop {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&self, _t: f64, y: &[f64], d: &mut [f64]) {
        self.flight.rhs(y, d)
    }
    fn jacobian(&self, _t: f64, y: &[f64], jac: &mut [f64]) -> bool {
        if self.analytic {
            self.flight.jacobian(y, jac);
        }
        self.analytic
    }
    fn n_events(&self) -> usize {
        usize::from(self.z_land.is_some())
    }
    fn event_direction(&self, _k: usize) -> Direction {
        Direction::Falling
    }
    fn guards(&self, _t: f64, y: &[f64], g: &mut [f64]) {
        if let Some(z) = self.z_land {
            g[0] = y[1] - z;
        }
    }
    fn reset(&mut self, _t: f64, _y: &mut [f64], _f: &[FiredEvent]) -> ResetAction {
        ResetAction::Stop
    }
}

struct Cost {
    t_end: f64,
    y: Vec<f64>,
    ctr: Counters,
    jac: u64,
    micros: f64,
}

fn run<I: Integrator<Hop> + Clone>(
    make: impl Fn() -> Hop,
    method: I,
    y0: &[f64],
    t_end: f64,
    jac: impl Fn(&Solver<Hop, I>) -> u64,
) -> Cost {
    let solve = || {
        let mut s = Solver::new(
            make(),
            method.clone(),
            0.0,
            y0,
            t_end,
            SolverOptions::default(),
        )
        .unwrap();
        s.solve_until(|_| {}).unwrap();
        s
    };
    let s = solve();
    let reps = 200;
    let t0 = Instant::now();
    for _ in 0..reps {
        std::hint::black_box(solve());
    }
    Cost {
        t_end: s.t(),
        y: s.y().to_vec(),
        ctr: s.counters(),
        jac: jac(&s),
        micros: t0.elapsed().as_secs_f64() / reps as f64 * 1e6,
    }
}

fn report(label: &str, make: &dyn Fn(bool) -> Hop, y0: &[f64], t_end: f64) {
    let rtol = 1e-6;
    let rodas = Rodas::new(RodasOptions {
        autonomous: true,
        ..RodasOptions::with_rtol(rtol)
    });
    let d5 = run(
        || make(true),
        Dopri5::new(Dopri5Options::with_rtol(rtol)),
        y0,
        t_end,
        |_| 0,
    );
    let ra = run(
        || make(true),
        rodas.clone(),
        y0,
        t_end,
        |s| s.counters().jacobian_evals,
    );
    let rf = run(
        || make(false),
        rodas,
        y0,
        t_end,
        |s| s.counters().jacobian_evals,
    );
    let au = run(
        || make(true),
        Auto::new(AutoOptions::with_rtol(rtol)),
        y0,
        t_end,
        |s| s.counters().jacobian_evals,
    );
    println!("{label}");
    for (name, c) in [
        ("dopri5", &d5),
        ("rodas, analytic J", &ra),
        ("rodas, FD J", &rf),
        ("auto", &au),
    ] {
        println!(
            "  {name:<18} t_end {:.6} s  steps {:>6} (+{:>3} rejected)  rhs {:>7}  jacobians {:>5}  \
             stiffness flags {:>3}  switches {:>2}  {:>9.1} µs/solve  y = {:.6e} {:.6e} {:.6e} {:.6e}",
            c.t_end,
            c.ctr.steps_accepted,
            c.ctr.steps_rejected,
            c.ctr.rhs_evals,
            c.jac,
            c.ctr.stiffness_flags,
            c.ctr.method_switches,
            c.micros,
            c.y[0],
            c.y[1],
            c.y[2],
            c.y[3]
        );
    }
}

fn main() {
    // The tiny-grain scene of tests/extremes.rs.
    let s = Scene::from_toml(
        "duration = 0.3\n[flow]\nshear_velocity = 0.02\n[grains]\ndiameter = 50e-6\ndensity = 2650.0\n",
    )
    .unwrap();
    let flight = Flight::new(s.grain, s.fluid, s.flow, s.forces, s.slope);
    let d = s.grain.diameter;
    let z_t = s.bed.geometry.takeoff_height(d);
    let ustar = s.flow.shear_velocity;
    let tiny = |z_land: Option<f64>| {
        let f = flight.clone();
        move |analytic| Hop {
            flight: f.clone(),
            analytic,
            z_land,
        }
    };
    // One hop: launched from the take-off height with (u, w) = (u*, 2u*) until it falls back.
    let hop = tiny(Some(z_t));
    report(
        "50 µm grain, one hop from the take-off height, (u, w) = (u*, 2u*), rtol 1e-6",
        &hop,
        &[0.0, z_t, ustar, 2.0 * ustar],
        1.0,
    );
    // A fixed flight time: released at rest 20 D above the take-off height, 0.3 s, no bed.
    let fly = tiny(None);
    report(
        "50 µm grain, 0.3 s of flight from rest at z_t + 20 D (no bed), rtol 1e-6",
        &fly,
        &[0.0, z_t + 20.0 * d, 0.0, 0.0],
        0.3,
    );
    // Contrast: the 6 mm reference grain's canonical flight problem.
    let p = Ref2002Params::default();
    let flow = LogLaw::with_roughness(
        p.shear_velocity,
        p.kappa,
        Roughness::Rough,
        p.diameter,
        p.nu,
        None,
    )
    .unwrap();
    let big = Flight::new(
        Grain {
            diameter: p.diameter,
            density: p.s * p.rho,
        },
        Fluid {
            density: p.rho,
            kinematic_viscosity: p.nu,
            gravity: p.g,
        },
        flow,
        ForceSet::default(),
        p.slope,
    );
    let make = move |analytic| Hop {
        flight: big.clone(),
        analytic,
        z_land: None,
    };
    report(
        "6 mm reference grain (ref-2002), canonical flight y0 = [0, 0.012, 0.1, 0.1], 0.25 s",
        &make,
        &[0.0, 0.012, 0.10, 0.10],
        0.25,
    );
}
