//! Dopri5's step controller on a saltating grain (docs/model.md §3.2, "Numerical note", and
//! §1.2, the stiffness test on every step).
//!
//! One grain of run C-3 (`scenes/C-3.toml`, the scene file as committed) for 480 s (about
//! 1000 hops), Dopri5 at rtol 1e-6 (atol 1e-9), with the controller's PI exponent β and safety
//! factor varied. Work counts (RHS evaluations, accepted and rejected steps) are deterministic;
//! every rejected attempt is classified by the state at the start of the step that was
//! rejected: on the approach to the bed (falling, bottom within 1 D of the crests) or
//! elsewhere. The cost of the stiffness test is timed by running the default controller with
//! the test on and off, interleaved, in 7 rounds of the fastest of 3 runs per arm; the spread
//! over the rounds shows the timing noise (wall times are machine- and load-dependent; the
//! work counts are not).
//!
//! `cargo run --release --example step_controller` writes `figures/studies/step_controller.md`
//! (or the path given as the first argument) and prints it. About 3 s.

use std::fmt::Write as _;
use std::time::Instant;

use saltation::integrators::{Dopri5, Dopri5Options, Solver, SolverOptions, StepOutcome};
use saltation::scene::Scene;
use saltation::sim::{release_state, GrainSystem};

const DURATION: f64 = 480.0;
const RTOL: f64 = 1e-6;

struct Work {
    hops: usize,
    counted_mean_sh_over_d: f64,
    rhs: u64,
    accepted: u64,
    rejected: u64,
    rejected_approach: u64,
    seconds: f64,
}

fn run(scene: &Scene, beta: f64, safety: f64, predictive: bool, stiffness_test: bool) -> Work {
    let opts = Dopri5Options {
        beta,
        safety,
        predictive,
        stiffness_test,
        ..Dopri5Options::with_rtol(RTOL)
    };
    let (t0, y0) = release_state(scene, 0);
    let system = GrainSystem::new(scene, 0, t0, &y0);
    let takeoff = system.takeoff_height();
    let d = scene.grain_of(0).diameter;
    let start = Instant::now();
    let mut s = Solver::new(
        system,
        Dopri5::new(opts),
        t0,
        &y0,
        t0 + scene.duration,
        SolverOptions::default(),
    )
    .expect("valid solver");
    let mut rejected_approach = 0;
    loop {
        let (z, w) = (s.y()[1], s.y()[3]);
        let before = s.counters().steps_rejected;
        let outcome = s.step().expect("the C-3 grain integrates");
        let new = s.counters().steps_rejected - before;
        if new > 0 && w < 0.0 && z - takeoff < d {
            rejected_approach += new;
        }
        if matches!(outcome, StepOutcome::Stopped | StepOutcome::ReachedEnd) {
            break;
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    let c = s.counters();
    let hops = &s.system().hops;
    let counted: Vec<f64> = hops
        .iter()
        .filter(|h| h.counted)
        .map(|h| h.sh / d)
        .collect();
    Work {
        hops: hops.len(),
        counted_mean_sh_over_d: counted.iter().sum::<f64>() / counted.len() as f64,
        rhs: c.rhs_evals,
        accepted: c.steps_accepted,
        rejected: c.steps_rejected,
        rejected_approach,
        seconds,
    }
}

fn main() {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "figures/studies/step_controller.md".into());
    let text = std::fs::read_to_string("scenes/C-3.toml").expect("run from the repository root");
    let mut file = saltation::scene::SceneFile::parse(&text).expect("valid scene");
    file.duration = Some(DURATION);
    let scene = file.validate().expect("valid scene");

    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Dopri5's step controller on a saltating grain\n\n\
         Written by `cargo run --release --example step_controller` \
         (`examples/step_controller.rs`). One grain of `scenes/C-3.toml` for {DURATION} s, \
         Dopri5 at rtol {RTOL:.0e}, atol {:.0e}. β is the PI exponent (the error enters as \
         `err^−(0.2 − 0.75β)·err_old^β`), safety the controller's factor; Hairer's defaults are \
         β = 0.04, safety 0.9. \"Predictive\": Gustafsson's predictive term on accepted steps \
         (as Hairer's rodas.f); the project's default is predictive with β = 0.04 and safety \
         0.85 (docs/model.md §1.5). \"On the approach\": rejected attempts whose step started \
         falling with the grain's bottom within 1 D of the crests.\n",
        RTOL * 1e-3
    );
    let _ = writeln!(
        md,
        "| β | safety | predictive | hops | RHS per hop | accepted per hop | rejected per hop | rejected / attempts | rejected on the approach | mean SH/D (counted) |\n\
         |---|---|---|---|---|---|---|---|---|---|"
    );
    for (beta, safety, predictive) in [
        (0.04, 0.9, false),
        (0.0, 0.9, false),
        (0.08, 0.9, false),
        (0.12, 0.9, false),
        (0.04, 0.8, false),
        (0.08, 0.8, false),
        (0.12, 0.8, false),
        (0.04, 0.9, true),
        (0.04, 0.85, true),
        (0.04, 0.8, true),
    ] {
        let w = run(&scene, beta, safety, predictive, true);
        let h = w.hops as f64;
        let _ = writeln!(
            md,
            "| {beta} | {safety} | {} | {} | {:.1} | {:.2} | {:.2} | {:.1} % | {:.0} % | {:.5} |",
            if predictive { "yes" } else { "no" },
            w.hops,
            w.rhs as f64 / h,
            w.accepted as f64 / h,
            w.rejected as f64 / h,
            100.0 * w.rejected as f64 / (w.accepted + w.rejected) as f64,
            100.0 * w.rejected_approach as f64 / w.rejected.max(1) as f64,
            w.counted_mean_sh_over_d,
        );
    }

    // The stiffness test: same steps either way (it only counts flags), so the time difference
    // is its cost. Seven rounds, each the fastest of 3 interleaved runs per arm; the spread of
    // the differences over the rounds is the timing noise.
    let mut diffs = Vec::new();
    let (mut rhs_on, mut rhs_off) = (0, 0);
    for _ in 0..7 {
        let (mut on, mut off) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..3 {
            let a = run(&scene, 0.04, 0.85, true, true);
            let b = run(&scene, 0.04, 0.85, true, false);
            on = on.min(a.seconds);
            off = off.min(b.seconds);
            rhs_on = a.rhs;
            rhs_off = b.rhs;
        }
        diffs.push(100.0 * (on - off) / off);
    }
    let mut sorted = diffs.clone();
    sorted.sort_by(f64::total_cmp);
    let _ = writeln!(
        md,
        "\nStiffness test (default controller): run time with the test on against off, in 7 \
         rounds of the fastest of 3 interleaved runs each: median {:+.1} %, range {:+.1} % to \
         {:+.1} % (rounds: {}). RHS evaluations {rhs_on} with it and {rhs_off} without (it \
         uses stages already computed). Timings depend on the machine and its load; a \
         difference inside the range of the rounds is not measurable.",
        sorted[3],
        sorted[0],
        sorted[6],
        diffs
            .iter()
            .map(|d| format!("{d:+.1} %"))
            .collect::<Vec<_>>()
            .join(", "),
    );
    if let Some(dir) = std::path::Path::new(&out).parent() {
        std::fs::create_dir_all(dir).expect("create the output directory");
    }
    std::fs::write(&out, &md).expect("write the table");
    print!("{md}");
    eprintln!("wrote {out}");
}
