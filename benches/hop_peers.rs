//! The canonical problem "hop" (Ref2002 grain from the bed's take-off height to its first
//! downward crossing of it, docs/model.md §2) against the `ode_solvers` crate's Dopri5 and
//! Dop853 at **equal landing-time error**, in the same run: for a ladder of tolerances each
//! solver's relative error of the landing time against the reference (SciPy's DOP853 at rtol
//! 1e-13, [`SCIPY_HOP_EVENT_TIME`]), its RHS evaluations and its median time per solve are
//! printed as CSV rows (`problem,solver,rtol,error,rhs_evals,seconds`, the columns of
//! `figures/work_precision_peers.csv`; the ladder: tenths of decades, 1e-4 … 1e-12). Two
//! readings of each solver's cost at the goal errors 1e-8 and 1e-10 follow on stderr: fitted
//! (least-squares lines of ln work and ln time against ln error through the points within a
//! decade of the goal, evaluated at it: [`fitted`]) and the threshold (the loosest tolerance
//! from which on every tighter one reaches the goal; and, where it differs, from which on
//! every tighter one is within 10 % of it, [`SLACK`]). Criterion then times each solver at its
//! threshold tolerances, and one evaluation of the right-hand side alone (the floor of any
//! solver's cost per evaluation).
//!
//! `ode_solvers` has no event location, so the landing is located the way a user of it
//! would: its `solout` stops the integration after the first accepted step that ends below
//! the take-off height while falling; then
//! - Dopri5: the crossing is the root of its continuous output (Shampine's 4th-order
//!   interpolant, `integrate_with_continuous_output_model`) on that step, by the Illinois
//!   method to 1e-15 s;
//! - Dop853: the crate exposes no interpolant of a step (only a fixed-`dx` grid), so the
//!   crossing is found by the secant method on re-integrations from the last accepted point
//!   before it (each a short Dop853 solve, counted in its RHS evaluations), started from the
//!   cubic Hermite estimate, to 1e-15 s.
//!
//! Ours ([`canonical::solve`], what `saltation bench-problem` runs) also locates the apex
//! (`w = 0`, an observed event) on the way; the peers do not. Our DOP853 there computes its
//! three dense-output stages only on the steps where a guard changes sign
//! (`Dop853Options::dense_on_crossings`, as SciPy's `solve_ivp` does for events), and steps
//! with Gustafsson's predictive controller (its default); `ode_solvers`' Dop853 has dop853.f's.
//!
//! `cargo bench --bench hop_peers` (about 3 minutes on 2 cores); the CSV rows go to stdout.

use std::cell::Cell;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ode_solvers::continuous_output_model::ContinuousOutputModel;
use ode_solvers::{Dop853 as PeerDop853, Dopri5 as PeerDopri5, OutputType, Vector4};
use saltation::integrators::{Method, System};
use saltation::physics::reference::Ref2002;
use saltation::studies::accuracy::SCIPY_HOP_EVENT_TIME;
use saltation::studies::canonical::{self, Problem, HOP_HORIZON};

/// Tenths of decades, 1e-4 … 1e-12 (81 tolerances, `10^(−4 − k/10)` to three digits, as
/// `tools/scipy_peer.py`'s). Until 18 Dec half decades (1 and 3 of each decade): on them our
/// Dopri5's rtol 3e-6 happened to land at 6.8e-9 while 2.5e-6 lands at 1.5e-7, so the
/// threshold reading depended on the ladder; before 17 Dec whole decades, where the goal 1e-8
/// fell between two points for both Dopri5s.
fn rtols() -> Vec<f64> {
    (0..=80)
        .map(|k| {
            let r = 10f64.powf(-4.0 - f64::from(k) / 10.0);
            format!("{r:.2e}").parse().unwrap()
        })
        .collect()
}
const GOALS: [f64; 2] = [1e-8, 1e-10];
/// The second reading of "reaches the goal": every tighter point within 10 % of it. A solver
/// whose one tighter point misses by a few per cent (`ode_solvers`' Dopri5 at rtol 3e-7:
/// 1.05e-8) is also timed at the tolerance that reading allows (`tools/peer_table.py
/// --slack 1.1` reads the CSV the same way).
const SLACK: f64 = 1.1;

/// An accepted point `(t, y, f(t, y))`.
type Point = (f64, [f64; 4], [f64; 4]);

/// The grain for `ode_solvers`, with the last two accepted points recorded by `solout`.
struct Peer<'a> {
    model: Ref2002,
    zc: f64,
    /// `(t, y, f)` of the last accepted point before the current one, and of the current one.
    last: &'a Cell<[Point; 2]>,
}

impl ode_solvers::System<f64, Vector4<f64>> for Peer<'_> {
    fn system(&self, t: f64, y: &Vector4<f64>, dy: &mut Vector4<f64>) {
        self.model.rhs(t, y.as_slice(), dy.as_mut_slice());
    }
    fn solout(&mut self, t: f64, y: &Vector4<f64>, dy: &Vector4<f64>) -> bool {
        let [_, cur] = self.last.get();
        let new = (t, [y[0], y[1], y[2], y[3]], [dy[0], dy[1], dy[2], dy[3]]);
        self.last.set([cur, new]);
        y[1] < self.zc && y[3] < 0.0
    }
}

fn y0(model: &Ref2002) -> [f64; 4] {
    Problem::Hop.initial_state(model)
}

/// Illinois (modified regula falsi) on `[a, b]` with `g(a)·g(b) < 0`, to `tol` in `t`.
fn illinois(mut g: impl FnMut(f64) -> f64, mut a: f64, mut b: f64, tol: f64) -> f64 {
    let (mut ga, mut gb) = (g(a), g(b));
    let mut side = 0;
    for _ in 0..100 {
        let c = (a * gb - b * ga) / (gb - ga);
        let gc = g(c);
        if gc == 0.0 || (b - a).abs() < tol {
            return c;
        }
        if gc * gb < 0.0 {
            (a, ga) = (b, gb);
            if side == -1 {
                ga *= 0.5;
            }
            side = -1;
        } else {
            if side == 1 {
                ga *= 0.5;
            }
            side = 1;
        }
        (b, gb) = (c, gc);
        if (b - a).abs() < tol {
            return b;
        }
    }
    b
}

/// `ode_solvers`' Dopri5 on "hop": the landing time and the RHS evaluations.
fn peer_dopri5(rtol: f64) -> (f64, u32) {
    let model = Problem::Hop.model();
    let zc = model.takeoff_height();
    let y = y0(&model);
    let last = Cell::new([(0.0, y, [0.0; 4]); 2]);
    let sys = Peer {
        model,
        zc,
        last: &last,
    };
    let mut s = PeerDopri5::new(
        sys,
        0.0,
        HOP_HORIZON,
        HOP_HORIZON,
        Vector4::from_column_slice(&y),
        rtol,
        rtol * 1e-3,
    );
    let mut cont = ContinuousOutputModel::default();
    let stats = s.integrate_with_continuous_output_model(&mut cont).unwrap();
    let [(ta, ..), (tb, ..)] = last.get();
    let t = illinois(|t| cont.evaluate(t).unwrap()[1] - zc, ta, tb, 1e-15);
    (t, stats.num_eval)
}

/// `ode_solvers`' Dop853 from `(t0, y0)` to `t1`: `z(t1)` and the RHS evaluations.
fn dop853_to(model: &Ref2002, t0: f64, y: [f64; 4], t1: f64, rtol: f64) -> (f64, u32) {
    let cell = Cell::new([(0.0, y, [0.0; 4]); 2]);
    let sys = Peer {
        model: model.clone(),
        zc: f64::NEG_INFINITY,
        last: &cell,
    };
    let mut s = PeerDop853::new(
        sys,
        t0,
        t1,
        t1 - t0,
        Vector4::from_column_slice(&y),
        rtol,
        rtol * 1e-3,
    );
    s.set_output(OutputType::Sparse);
    let stats = s.integrate().unwrap();
    (s.y_out().last().unwrap()[1], stats.num_eval)
}

/// `ode_solvers`' Dop853 on "hop": the landing time and the RHS evaluations.
fn peer_dop853(rtol: f64) -> (f64, u32) {
    let model = Problem::Hop.model();
    let zc = model.takeoff_height();
    let y = y0(&model);
    let last = Cell::new([(0.0, y, [0.0; 4]); 2]);
    let sys = Peer {
        model: model.clone(),
        zc,
        last: &last,
    };
    let mut s = PeerDop853::new(
        sys,
        0.0,
        HOP_HORIZON,
        HOP_HORIZON,
        Vector4::from_column_slice(&y),
        rtol,
        rtol * 1e-3,
    );
    s.set_output(OutputType::Sparse);
    let mut nfev = s.integrate().unwrap().num_eval;
    let [(ta, ya, fa), (tb, yb, fb)] = last.get();
    // Cubic Hermite estimate of the crossing on the last step, then the secant method on
    // re-integrations from the last point above the bed.
    let h = tb - ta;
    let herm = |t: f64| {
        let s = (t - ta) / h;
        let (h00, h10) = (
            2.0 * s.powi(3) - 3.0 * s * s + 1.0,
            s.powi(3) - 2.0 * s * s + s,
        );
        let (h01, h11) = (-2.0 * s.powi(3) + 3.0 * s * s, s.powi(3) - s * s);
        h00 * ya[1] + h10 * h * fa[1] + h01 * yb[1] + h11 * h * fb[1] - zc
    };
    let t_h = illinois(herm, ta, tb, 1e-15);
    let (mut t1, mut g1) = (tb, yb[1] - zc);
    let mut t2 = t_h;
    for _ in 0..20 {
        let (z2, n) = dop853_to(&model, ta, ya, t2, rtol);
        nfev += n;
        let g2 = z2 - zc;
        if g2 == 0.0 || (t2 - t1).abs() < 1e-15 {
            break;
        }
        let t3 = t2 - g2 * (t2 - t1) / (g2 - g1);
        (t1, g1, t2) = (t2, g2, t3);
    }
    (t2, nfev)
}

fn ours(m: Method) -> (f64, u32) {
    let o = canonical::solve(Problem::Hop, m).unwrap();
    (o.event_time.unwrap(), o.rhs_evals as u32)
}

fn method(name: &str, rtol: f64) -> Method {
    let atol = rtol * 1e-3;
    match name {
        "saltation dopri5" => Method::Dopri5 { rtol, atol },
        "saltation dop853" => Method::Dop853 { rtol, atol },
        _ => unreachable!(),
    }
}

type Solve = fn(&str, f64) -> (f64, u32);

const SOLVERS: [(&str, Solve); 4] = [
    ("saltation dopri5", |n, r| ours(method(n, r))),
    ("saltation dop853", |n, r| ours(method(n, r))),
    ("ode_solvers dopri5", |_, r| peer_dopri5(r)),
    ("ode_solvers dop853", |_, r| peer_dop853(r)),
];

/// Median per-solve time over 11 batches of about 20 ms each.
fn median_seconds(f: impl Fn() -> (f64, u32)) -> f64 {
    let start = Instant::now();
    std::hint::black_box(f());
    let one = start.elapsed().as_secs_f64().max(1e-7);
    let n = ((0.02 / one) as usize).clamp(1, 100_000);
    let mut v: Vec<f64> = (0..11)
        .map(|_| {
            let start = Instant::now();
            for _ in 0..n {
                std::hint::black_box(f());
            }
            start.elapsed().as_secs_f64() / n as f64
        })
        .collect();
    v.sort_by(f64::total_cmp);
    v[5]
}

fn error(t: f64) -> f64 {
    (t - SCIPY_HOP_EVENT_TIME).abs() / SCIPY_HOP_EVENT_TIME
}

/// The cost at error `goal` read from the work–precision points `(error, RHS evaluations,
/// seconds)` around it, as `tools/peer_table.py --rule fit`: least-squares lines of ln(work)
/// and ln(seconds) against ln(error) through the points within a decade of the goal (at
/// least five, on both sides of it), evaluated at the goal; `None` without such points.
fn fitted(points: &[(f64, u32, f64)], goal: f64) -> Option<(f64, f64)> {
    let near: Vec<_> = points
        .iter()
        .filter(|p| p.0 > 0.0 && p.0 >= goal / FIT_SPAN && p.0 <= goal * FIT_SPAN)
        .collect();
    if near.len() < 5 || !near.iter().any(|p| p.0 <= goal) || !near.iter().any(|p| p.0 > goal) {
        return None;
    }
    let line = |y: &dyn Fn(&(f64, u32, f64)) -> f64| {
        let n = near.len() as f64;
        let (mx, my) = near
            .iter()
            .fold((0.0, 0.0), |(a, b), p| (a + p.0.ln(), b + y(p)));
        let (mx, my) = (mx / n, my / n);
        let (sxx, sxy) = near.iter().fold((0.0, 0.0), |(a, b), p| {
            let dx = p.0.ln() - mx;
            (a + dx * dx, b + dx * (y(p) - my))
        });
        (my + sxy / sxx * (goal.ln() - mx)).exp()
    };
    Some((line(&|p| f64::from(p.1).ln()), line(&|p| p.2.ln())))
}

/// The fitted reading's span: points with errors within this factor of the goal.
const FIT_SPAN: f64 = 10.0;

fn bench(c: &mut Criterion) {
    println!("problem,solver,rtol,error,rhs_evals,seconds");
    // The loosest tolerance of the ladder at which each solver meets each goal.
    let mut at_goal: Vec<(&str, String, f64)> = Vec::new();
    for (name, f) in SOLVERS {
        // Per goal: strict, then with the slack.
        let mut met = [[None; 2]; 2];
        let mut points = Vec::new();
        for rtol in rtols() {
            let (t, nfev) = f(name, rtol);
            let e = error(t);
            let sec = median_seconds(|| f(name, rtol));
            println!("hop,{name},{rtol:.2e},{e:.3e},{nfev},{sec:.3e}");
            points.push((e, nfev, sec));
            // The loosest tolerance from which on every tighter one of the ladder meets the
            // goal: the error is not monotone in rtol, and a user cannot know which loose
            // tolerance happens to land close.
            for (k, goal) in GOALS.iter().enumerate() {
                for (j, bound) in [*goal, goal * SLACK].into_iter().enumerate() {
                    if e > bound {
                        met[k][j] = None;
                    } else if met[k][j].is_none() {
                        met[k][j] = Some(rtol);
                    }
                }
            }
        }
        for (k, goal) in GOALS.iter().enumerate() {
            match fitted(&points, *goal) {
                Some((n, sec)) => eprintln!(
                    "goal {goal:e} fitted: {name} {n:.0} RHS evaluations, {:.2} us",
                    sec * 1e6
                ),
                None => eprintln!("goal {goal:e} fitted: {name} has too few points near it"),
            }
            if let Some(r) = met[k][0] {
                eprintln!("goal {goal:e}: {name} needs rtol {r:e}");
                at_goal.push((name, format!("error {goal:e} (rtol {r:e})"), r));
            }
            match met[k][1] {
                Some(r) if met[k][0] != Some(r) => {
                    eprintln!("goal {goal:e} within 10 %: {name} needs rtol {r:e}");
                    at_goal.push((name, format!("error {goal:e} within 10 % (rtol {r:e})"), r));
                }
                _ => {}
            }
        }
    }
    let model = Problem::Hop.model();
    let y = y0(&model);
    c.bench_function("ref2002_rhs", |b| {
        let mut f = [0.0; 4];
        b.iter(|| {
            model.rhs(0.1, std::hint::black_box(&y), &mut f);
            std::hint::black_box(f)
        })
    });
    let mut g = c.benchmark_group("hop_at_equal_error");
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_secs(2));
    g.sample_size(20);
    for (name, label, rtol) in at_goal {
        let f = SOLVERS.iter().find(|s| s.0 == name).unwrap().1;
        g.bench_with_input(
            BenchmarkId::new(name.replace(' ', "_"), label),
            &rtol,
            |b, r| b.iter(|| f(name, *r)),
        );
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
