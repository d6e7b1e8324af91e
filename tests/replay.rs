//! A re-run from a checkpoint held at a time inside a step (`Solver::step_holding_after`, then
//! `Solver::restart_at`): what the many-grain world does when it rolls a grain back to a
//! contact (`sim::world`, `Slot::replay_to`).
//!
//! The reference is the first run itself: up to the hold time the re-run must handle exactly
//! the first run's events (times and states after them, bit for bit) and no other, and its
//! state at the hold time must be the first run's continuous output there, bit for bit. Until
//! 17 Dec the re-run's last step was cut to land on the contact time: a different step, which
//! could find a grazing bed impact the first run's longer step did not (trial 3,
//! `tests/trial3.rs`).

use proptest::prelude::*;
use saltation::integrators::{Integrator, MethodVisitor, Solver, SolverOptions, StepOutcome};
use saltation::scene::Scene;
use saltation::sim::GrainSystem;

/// One grain of run C-3 on the geometric bed (impacts on crests, grazing ones included), over
/// several hops, with the scene's `method`.
fn scene(method: &str) -> Scene {
    Scene::from_toml(&format!(
        "seed = 3\nduration = 2.0\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n\
         slope = 0.005\ncritical_shear_velocity = 0.0168\n\
         [grains]\ndiameter = 0.006\ndensity = 1080.0\ncount = 1\n\
         [bed]\nmodel = \"geometric\"\n[integrator]\n{method}\n"
    ))
    .unwrap()
}

/// An event as bits: its time and the state after it.
type Event = Vec<u64>;

fn event_bits<I: Integrator<GrainSystem>>(s: &Solver<GrainSystem, I>) -> Event {
    let e = s.last_event();
    let mut v = vec![e.t.to_bits()];
    v.extend(e.y_after.iter().map(|x| x.to_bits()));
    v
}

struct Check {
    scene: Scene,
    /// Where in the run (by steps, 0..1) the checkpoint is taken.
    at_cp: f64,
    /// Where in the rest of the run the hold falls (0..1).
    frac: f64,
}

impl MethodVisitor<GrainSystem> for Check {
    type Output = Result<(), TestCaseError>;
    fn visit<I: Integrator<GrainSystem> + Clone + Send>(self, method: I) -> Self::Output {
        let Check { scene, at_cp, frac } = self;
        let fresh = grain_solver(&scene, method);

        // The first run: a checkpoint between steps after `k_cp` steps (`at_cp` of all the
        // run's steps); every event after it.
        // `hold` = None the first time (it only finds where the run ends), then the first
        // run's continuous output at the hold time is read when a step covers it.
        let first = |k_cp: usize, hold: Option<f64>| {
            let mut s = fresh.clone();
            let mut cp = None;
            let mut events = Vec::new();
            let mut at_hold = None;
            let mut steps = 0;
            loop {
                if cp.is_none() && steps >= k_cp && s.t_final() == s.t() {
                    cp = Some((s.clone(), events.len()));
                }
                let outcome = s.step().unwrap();
                steps += 1;
                if matches!(outcome, StepOutcome::Event | StepOutcome::Stopped) {
                    events.push(event_bits(&s));
                }
                if let (Some(h), None) = (hold, &at_hold) {
                    if cp.is_some() && s.t_prev() <= h && h <= s.t_final() {
                        let mut y = [0.0; 4];
                        s.interpolate(h, &mut y);
                        at_hold = Some(y.map(f64::to_bits));
                    }
                }
                if matches!(outcome, StepOutcome::Stopped | StepOutcome::ReachedEnd) {
                    break;
                }
            }
            let (cp, n_before) = cp.expect("the run takes more steps than the checkpoint's");
            (cp, events.split_off(n_before), at_hold, s.t(), steps)
        };
        let (_, all, _, _, steps) = first(0, None);
        // Several hops: apexes and impacts (the run's events).
        prop_assert!(
            steps > 20 && all.len() >= 6,
            "{steps} steps, {} events",
            all.len()
        );
        let k_cp = (at_cp * steps as f64) as usize;
        let (cp, _, _, t_last, _) = first(k_cp, None);
        let hold = cp.t() + frac * (t_last - cp.t());
        let (cp, events, at_hold, _, _) = first(k_cp, Some(hold));

        // The re-run from the checkpoint, held at `hold`.
        let mut r = cp.clone();
        let mut replayed = Vec::new();
        while r.t_final() < hold {
            match r.step_holding_after(hold).unwrap() {
                StepOutcome::Event | StepOutcome::Stopped => replayed.push(event_bits(&r)),
                StepOutcome::Advanced => {}
                StepOutcome::ReachedEnd => break,
            }
        }
        let expected: Vec<Event> = events
            .into_iter()
            .filter(|e| f64::from_bits(e[0]) <= hold)
            .collect();
        prop_assert_eq!(&replayed, &expected, "events up to the hold at {}", hold);
        let mut y = [0.0; 4];
        r.interpolate(hold.clamp(r.t_prev(), r.t_final()), &mut y);
        prop_assert_eq!(
            Some(y.map(f64::to_bits)),
            at_hold,
            "state at the hold {}",
            hold
        );

        // A reset there goes on to the end.
        r.restart_at(hold.clamp(r.t_prev(), r.t_final()), &y)
            .unwrap();
        loop {
            match r.step().unwrap() {
                StepOutcome::Stopped | StepOutcome::ReachedEnd => break,
                _ => prop_assert!(r.y().iter().all(|v| v.is_finite())),
            }
        }
        Ok(())
    }
}

const METHODS: [&str; 6] = [
    "method = \"dopri5\"\nrtol = 1e-6",
    "method = \"auto\"\nrtol = 1e-6",
    "method = \"dop853\"\nrtol = 1e-7",
    "method = \"rk4\"\ndt = 2e-4",
    "method = \"verlet\"\ndt = 2e-4",
    "method = \"rodas\"\nrtol = 1e-6",
];

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40))]

    /// Every method, checkpoints anywhere in the run, holds anywhere in the rest of it
    /// (inside steps, in the steps of apexes and impacts).
    #[test]
    fn a_held_rerun_is_the_first_run_up_to_the_hold(
        m in 0usize..METHODS.len(),
        at_cp in 0.0f64..0.9,
        frac in 0.0f64..1.0,
    ) {
        let scene = scene(METHODS[m]);
        let method = scene.integrator;
        method.visit(Check { scene, at_cp, frac })?;
    }
}

/// Grain 0 of `scene` with `method`, as the world builds its solver (released, settled on the
/// bed if released on it).
fn grain_solver<I: Integrator<GrainSystem>>(scene: &Scene, method: I) -> Solver<GrainSystem, I> {
    let (t0, mut y0) = saltation::sim::release_state(scene, 0);
    let mut system = GrainSystem::new(scene, 0, t0, &y0);
    let _ = system.settle_release(t0, &mut y0);
    Solver::new(
        system,
        method,
        t0,
        &y0,
        scene.duration,
        SolverOptions::default(),
    )
    .unwrap()
}

/// The grain of [`scene`] under Dopri5 at rtol 1e-6.
fn dopri5_grain<I: Integrator<GrainSystem>>(method: I) -> Solver<GrainSystem, I> {
    grain_solver(&scene("method = \"dopri5\"\nrtol = 1e-6"), method)
}

/// A step on a solver that holds an event back is a programmer error, not a silent wrong
/// result.
#[test]
#[should_panic(expected = "must be restarted")]
fn a_held_solver_must_be_restarted() {
    struct Held;
    impl MethodVisitor<GrainSystem> for Held {
        type Output = ();
        fn visit<I: Integrator<GrainSystem> + Clone + Send>(self, method: I) {
            let mut s = dopri5_grain(method);
            // Find the first event, then hold just before it from a checkpoint taken before
            // the step that finds it.
            let mut cp;
            loop {
                cp = s.clone();
                if s.step().unwrap() == StepOutcome::Event {
                    break;
                }
            }
            let t_event = s.last_event().t;
            let hold = cp.t() + 0.5 * (t_event - cp.t());
            while cp.t_final() < hold {
                cp.step_holding_after(hold).unwrap();
            }
            cp.step().unwrap();
        }
    }
    let scene = scene("method = \"dopri5\"\nrtol = 1e-6");
    scene.integrator.visit(Held);
}

/// A rewind to a checkpoint (`Solver::rewind_to`, what a rollback does) is the checkpoint's
/// state and continues as the checkpoint does, bit for bit, but keeps the work counted: the
/// counters after it are the rewound solver's, plus what the re-run itself does.
#[test]
fn a_rewind_keeps_the_work_counted() {
    struct Rewind;
    impl MethodVisitor<GrainSystem> for Rewind {
        type Output = ();
        fn visit<I: Integrator<GrainSystem> + Clone + Send>(self, method: I) {
            let mut s = dopri5_grain(method);
            for _ in 0..7 {
                s.step().unwrap();
            }
            while s.t_final() != s.t() {
                s.step().unwrap();
            }
            let cp = s.clone();
            for _ in 0..25 {
                s.step().unwrap();
            }
            let work = s.counters();
            s.rewind_to(&cp);
            assert_eq!(s.counters(), work);
            assert_eq!(s.t().to_bits(), cp.t().to_bits());
            let mut alone = cp.clone();
            for _ in 0..10 {
                s.step().unwrap();
                alone.step().unwrap();
            }
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(s.y()), bits(alone.y()));
            let (c, a, w0) = (s.counters(), alone.counters(), cp.counters());
            assert_eq!(c.rhs_evals, work.rhs_evals + a.rhs_evals - w0.rhs_evals);
            assert_eq!(
                c.steps_accepted,
                work.steps_accepted + a.steps_accepted - w0.steps_accepted
            );
            assert_eq!(
                c.steps_rejected,
                work.steps_rejected + a.steps_rejected - w0.steps_rejected
            );
            assert!(work.rhs_evals > cp.counters().rhs_evals);
        }
    }
    let scene = scene("method = \"dopri5\"\nrtol = 1e-6");
    scene.integrator.visit(Rewind);
}
