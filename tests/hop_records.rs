//! Issue 10: hop records under every event, each grain with its own size, no hangs.
//!
//! The independent view of a hop is its own trajectory: `trajectories.csv`'s samples, taken
//! from the integrator's continuous output every `dt_out`. SH (the highest bottom above the
//! crest level over the hop) must equal the maximum of those samples, from above, within what
//! sampling can miss: the samples lie on the trajectory, so `max ≤ SH`, and the true maximum
//! is at most `max|w| · dt_out` above the highest sample.

use proptest::prelude::*;
use saltation::physics::{numbers, DragLaw, Fluid, Grain};
use saltation::scene::Scene;
use saltation::sim::{simulate_scene, HopRecord, SimError, WorldOutput};

fn scene(text: &str) -> Scene {
    Scene::from_toml(text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn scene_file(name: &str) -> String {
    std::fs::read_to_string(format!("{}/scenes/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

/// Checks every hop's SH, SL and duration against the grain's own trajectory samples;
/// returns the hops checked, and of those with a surface reflection and a pair collision.
fn check_against_trajectories(scene: &Scene, out: &WorldOutput) -> (usize, usize, usize) {
    let dt_out = scene
        .trajectories_dt
        .expect("the scene must ask for trajectories");
    let (mut n, mut n_surface, mut n_pair) = (0, 0, 0);
    for (i, g) in out.run.grains.iter().enumerate() {
        let d = g.diameter;
        let crest = scene.bed.geometry.takeoff_height(d); // centre height of a grain on the crests
        for h in &g.hops {
            // Samples of this hop strictly inside it (the ends are events).
            let pts: Vec<_> = g
                .trajectory
                .iter()
                .filter(|s| s.t > h.t_takeoff && s.t < h.t_impact)
                .collect();
            assert!(pts.iter().all(|s| s.particle == i));
            if pts.is_empty() {
                continue;
            }
            let z_max = pts
                .iter()
                .map(|s| s.z - crest)
                .fold(h.sh.min(0.0), f64::max);
            let w_max = pts.iter().map(|s| s.w.abs()).fold(0.0, f64::max);
            // The continuous output's own consistency: the apex is the located zero of the
            // interpolated w, the samples are the interpolated z (for RK4 and Verlet two
            // separate cubic Hermites), which differ at the 1e-10 m level; 1e-6 D allows it.
            let tol = 1e-6 * d;
            let slack = w_max * dt_out + tol;
            assert!(
                z_max <= h.sh + tol && h.sh - z_max <= slack,
                "grain {i} hop {}: SH {} but the trajectory's maximum is {z_max} (slack {slack}); {h:?}",
                h.hop,
                h.sh
            );
            // SL and the duration are the ends' difference; the samples lie between them.
            assert_eq!(h.sl, h.x_impact - h.x_takeoff);
            assert_eq!(h.duration, h.t_impact - h.t_takeoff);
            n += 1;
            n_surface += usize::from(h.surface_hits > 0);
            n_pair += usize::from(h.pair_collisions > 0);
        }
    }
    (n, n_surface, n_pair)
}

const TRAJECTORIES: &str = "\n[output]\ntrajectories = true\ndt_out = 1e-4\n";

/// The issue's reproduction: C-3 in 2 cm of water, where half the hops reach the surface and
/// reported SH = 0 before the fix.
#[test]
fn issue_10_sh_of_hops_reflected_at_the_surface() {
    let text = scene_file("C-3.toml")
        .replace("depth = 0.05", "depth = 0.02")
        .replace("duration = 10.0", "duration = 3.0")
        + TRAJECTORIES;
    let s = scene(&text);
    let out = simulate_scene(&s).unwrap();
    let (n, n_surface, _) = check_against_trajectories(&s, &out);
    assert!(n >= 10, "{n} hops");
    assert!(n_surface >= 5, "{n_surface} hops reach the surface");
    // A hop reflected at the surface rose until its top met it: SH = H − D − Δ exactly
    // (bottom at H − D, crests at Δ = 0.2 D): 0.02 − 0.006 − 0.0012 = 0.0128 m.
    for h in out.run.hops().filter(|h| h.surface_hits > 0) {
        assert!((h.sh - 0.0128).abs() < 1e-9, "{h:?}");
    }
    // Counters against records: the grain's surface reflections are those of its hops plus
    // any in the hop still in flight at the end.
    let in_hops: u64 = out.run.hops().map(|h| u64::from(h.surface_hits)).sum();
    let counted = out.run.counters().surface_hits;
    assert!(
        in_hops <= counted && counted <= in_hops + 1,
        "{in_hops} {counted}"
    );
}

/// The issue's second reproduction: the paper's 30-grain scene, where 122 of the 334 hops
/// with a pair collision were under-reported. Every hop, with every integrator.
#[test]
fn issue_10_sh_of_hops_with_pair_collisions() {
    let base = scene_file("paper-multi.toml").replace("duration = 10.0", "duration = 4.0");
    for (method, n_min) in [
        ("method = \"dopri5\"\nrtol = 1e-6", 200),
        ("method = \"rk4\"\ndt = 2e-4", 200),
        ("method = \"verlet\"\ndt = 2e-4", 200),
    ] {
        let text = base
            .replace("method = \"dopri5\"\nrtol = 1e-6", method)
            .replace("model = \"paper\"", "model = \"paper\"\nbeta_max = 1.0")
            + TRAJECTORIES;
        let s = scene(&text);
        let out = simulate_scene(&s).unwrap();
        let (n, _, n_pair) = check_against_trajectories(&s, &out);
        eprintln!("{method}: {n} hops checked, {n_pair} with a pair collision");
        assert!(n >= n_min, "{method}: {n} hops");
        assert!(
            n_pair >= 50,
            "{method}: {n_pair} hops with a pair collision"
        );
        // Collision counts: every collision is in the hops (or in flight) of both its grains.
        let in_hops: u64 = out.run.hops().map(|h| u64::from(h.pair_collisions)).sum();
        let records = 2 * out.collisions.len() as u64;
        assert!(in_hops <= records, "{method}: {in_hops} > {records}");
        assert!(
            records - in_hops <= 2 * s.count as u64,
            "{method}: {records} collision ends, {in_hops} in hops"
        );
    }
}

/// The hop chain of every grain is whole: indices 0, 1, 2, … with no gap, each hop starting
/// where and when the previous one ended; the counted flag is the documented rule; the
/// summary's counters equal the records.
///
/// On the geometric bed a rebound may still head into the next bed grain: the impacts that
/// follow belong to no hop, so a hop takes off at the last of them, after the previous hop's
/// impact.
fn check_hop_chain(out: &WorldOutput, geometric_bed: bool) {
    for g in &out.run.grains {
        for (k, h) in g.hops.iter().enumerate() {
            assert_eq!(h.hop as usize, k);
            assert_eq!(
                h.counted,
                h.hop >= 3 && !h.relaunched && !h.cut,
                "counted rule: {h:?}"
            );
            if k > 0 {
                let p = &g.hops[k - 1];
                if geometric_bed {
                    assert!(h.t_takeoff >= p.t_impact, "{p:?} -> {h:?}");
                } else {
                    assert_eq!(h.t_takeoff, p.t_impact, "{p:?} -> {h:?}");
                    assert_eq!(h.x_takeoff, p.x_impact, "{p:?} -> {h:?}");
                }
            }
        }
    }
    let c = out.run.counters();
    assert_eq!(c.hops, out.run.hops().count() as u64);
    assert_eq!(
        c.hops_counted,
        out.run.hops().filter(|h| h.counted).count() as u64
    );
    // Every relaunch opens a hop flagged `relaunched` (the last may still be in flight).
    let flagged = out.run.hops().filter(|h| h.relaunched).count() as u64;
    assert!(flagged <= c.relaunches && c.relaunches <= flagged + out.run.grains.len() as u64);
}

#[test]
fn counted_hop_rule_and_hop_chain() {
    // A weak flow (u* just above critical) stops grains often: relaunches, and with the
    // geometric bed, repeated impacts and Zeno stops.
    for bed in ["stochastic", "geometric"] {
        let text = scene_file("paper-multi.toml")
            .replace("duration = 10.0", "duration = 3.0")
            .replace("shear_velocity = 0.0429", "shear_velocity = 0.019")
            .replace("model = \"paper\"", "model = \"paper\"\nbeta_max = 1.0")
            + &format!("\n[bed]\nmodel = \"{bed}\"\n");
        let out = simulate_scene(&scene(&text)).unwrap();
        check_hop_chain(&out, bed == "geometric");
        assert!(
            out.run.counters().relaunches > 0,
            "{bed}: the scene must relaunch"
        );
    }
    assert_eq!(HopRecord::FIRST_COUNTED, 3);
    assert!(!HopRecord::is_counted(2, false, false));
    assert!(HopRecord::is_counted(3, false, false));
    assert!(!HopRecord::is_counted(9, true, false));
    assert!(!HopRecord::is_counted(9, false, true));
}

/// One listed grain with its own diameter (and density): its hops must not depend on the
/// scene's default grain.
#[test]
fn issue_10_a_listed_grain_flies_with_its_own_size() {
    let run = |default_d: f64, default_rho: f64, own: &str| {
        let text = format!(
            "seed = 3\nduration = 2.0\n[flow]\nshear_velocity = 0.04\ndepth = 0.05\nslope = 0.005\n\
             critical_shear_velocity = 0.0168\n\
             [grains]\ndiameter = {default_d}\ndensity = {default_rho}\n\
             [grains.release]\nschedule = \"list\"\n\
             [[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 1.0\n{own}\n\
             [bed]\ndiameter = 0.004\n"
        );
        simulate_scene(&scene(&text)).unwrap().run.grains[0]
            .hops
            .clone()
    };
    let own = "diameter = 0.004\ndensity = 1500.0";
    let a = run(0.004, 1500.0, own);
    let b = run(0.006, 1080.0, own);
    assert!(a.len() >= 5, "{} hops", a.len());
    assert_eq!(
        a, b,
        "the listed grain's hops depend on the scene's default grain"
    );
    // And its own size does matter (the test is not vacuous).
    let c = run(0.004, 1500.0, "diameter = 0.005\ndensity = 1500.0");
    assert_ne!(a, c);
}

/// A mixed-size scene in still, deep water: each grain falls at its own settling velocity,
/// the root of drag = submerged weight computed independently by
/// [`numbers::settling_velocity`].
#[test]
fn mixed_sizes_settle_at_their_own_velocities() {
    // u* = 1e-6 m/s: a flow too weak to matter (the scene requires u* > 0).
    let text = "seed = 1\nduration = 1.5\n[flow]\nshear_velocity = 1e-6\n\
        critical_shear_velocity = 0.0168\n\
        [grains]\ndiameter = 0.003\ndensity = 2650.0\n\
        [grains.release]\nschedule = \"list\"\n\
        [[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 400.0\nu = 0.0\ndiameter = 0.002\n\
        [[grains.release.grain]]\nt = 0.0\nx = 0.5\nheight = 200.0\nu = 0.0\ndiameter = 0.004\n\
        [output]\ntrajectories = true\ndt_out = 0.01\n";
    let s = scene(text);
    let out = simulate_scene(&s).unwrap();
    let fluid = Fluid::default();
    for (g, d) in out.run.grains.iter().zip([0.002, 0.004]) {
        let grain = Grain {
            diameter: d,
            density: 2650.0,
        };
        let ws = numbers::settling_velocity(&grain, &fluid, DragLaw::CliftGauvin).unwrap();
        // After 0.5 s (many response times) the fall speed has converged.
        let late: Vec<_> = g
            .trajectory
            .iter()
            .filter(|p| p.t > 0.5 && g.hops.first().is_none_or(|h| p.t < h.t_impact))
            .collect();
        assert!(
            late.len() >= 10,
            "D = {d}: {} samples in free fall",
            late.len()
        );
        for p in late {
            assert!(
                (-p.w - ws).abs() < 1e-3 * ws,
                "D = {d}: falls at {} m/s, settling velocity {ws}",
                -p.w
            );
        }
    }
}

/// The issue's hang: RK4 with a step far beyond the stability limit of a 0.1 mm grain. With
/// collisions off it ends at once with the non-finite error; with them on it must end the
/// same way, not spin with windows shrinking below the resolution of t.
#[test]
fn issue_10_unstable_fixed_step_with_collisions_ends_with_the_same_error() {
    let text = |collision: &str, method: &str| {
        format!(
            "seed = 1\nduration = 0.5\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\nslope = 0.005\n\
             critical_shear_velocity = 0.0168\n\
             [grains]\ndiameter = 1e-4\ndensity = 2650.0\ncount = 2\n\
             [grains.release]\nschedule = \"uniform\"\ninterval = 0.05\n\
             [collision]\nmodel = \"{collision}\"\n\
             [integrator]\nmethod = \"{method}\"\ndt = 0.005\n"
        )
    };
    for method in ["rk4", "verlet"] {
        let off = simulate_scene(&scene(&text("none", method))).unwrap_err();
        for collision in ["paper", "geometric"] {
            // Run on a thread so that a regression fails the test (after a generous bound)
            // instead of hanging the suite.
            let t = text(collision, method);
            let (tx, rx) = std::sync::mpsc::channel();
            std::thread::spawn(move || {
                let _ = tx.send(simulate_scene(&scene(&t)));
            });
            let on = rx
                .recv_timeout(std::time::Duration::from_secs(120))
                .unwrap_or_else(|_| panic!("{method}/{collision}: still running after 120 s"))
                .unwrap_err();
            let kind = |e: &SimError| match e {
                SimError::Integration { source, .. } => {
                    std::mem::discriminant(source) == std::mem::discriminant(&off_source(&off))
                }
                _ => false,
            };
            assert!(
                kind(&on),
                "{method}/{collision}: {on:?}, without collisions {off:?}"
            );
        }
    }
}

fn off_source(e: &SimError) -> saltation::integrators::IntegrationError {
    match e {
        SimError::Integration { source, .. } => source.clone(),
        other => panic!("expected an integration error, got {other:?}"),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    /// SH equals the trajectory's maximum over random scenes with a shallow surface and
    /// colliding grains, with every integrator.
    #[test]
    fn sh_is_the_trajectory_maximum(
        seed in 0u64..1000,
        depth in 0.015f64..0.05,
        ustar_factor in 1.2f64..3.0,
        count in 2usize..7,
        model in prop::sample::select(vec!["paper", "geometric"]),
        bed in prop::sample::select(vec!["stochastic", "geometric"]),
        method in prop::sample::select(vec![
            "method = \"dopri5\"\nrtol = 1e-6",
            "method = \"rk4\"\ndt = 2e-4",
            "method = \"verlet\"\ndt = 2e-4",
        ]),
    ) {
        let text = format!(
            "seed = {seed}\nduration = 1.5\n[flow]\nshear_velocity = {}\ndepth = {depth}\n\
             slope = 0.005\ncritical_shear_velocity = 0.0168\n\
             [grains]\ndiameter = 0.004\ndensity = 1080.0\ncount = {count}\n\
             [grains.release]\nschedule = \"uniform\"\ninterval = 0.05\n\
             [bed]\nmodel = \"{bed}\"\n\
             [collision]\nmodel = \"{model}\"\nbeta_max = 1.0\n\
             [integrator]\n{method}\n{TRAJECTORIES}",
            0.0168 * ustar_factor
        );
        let s = scene(&text);
        let out = simulate_scene(&s).unwrap();
        check_against_trajectories(&s, &out);
        check_hop_chain(&out, bed == "geometric");
    }
}

/// Several grains fail: the error reported is the first in grain order, every time (a
/// short-circuiting parallel collect reported whichever failing grain a thread met first,
/// found by the scene-space property test as "not deterministic").
#[test]
fn the_first_failing_grain_is_reported_whatever_the_threads() {
    let text = "seed = 1\nduration = 0.5\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n\
        slope = 0.005\ncritical_shear_velocity = 0.0168\n\
        [grains]\ndiameter = 1e-4\ndensity = 2650.0\ncount = 16\n\
        [grains.release]\nschedule = \"uniform\"\ninterval = 0.001\n\
        [integrator]\nmethod = \"rk4\"\ndt = 0.005\n";
    let s = scene(text);
    for _ in 0..10 {
        match simulate_scene(&s) {
            Err(SimError::Integration { particle, .. }) => assert_eq!(particle, 0),
            other => panic!("expected grain 0's integration error, got {other:?}"),
        }
    }
}

/// Found by a new user: a grain released onto a grain already in flight (uniform releases
/// 5 ms apart, the first grain 1.9 mm downstream) overlapped it for 0.14 s with no collision,
/// since a contact is the gap going from positive to zero. Refused at the release, naming both.
#[test]
fn a_release_onto_a_grain_in_flight_is_refused() {
    let text = |interval: f64| {
        format!(
            "duration = 1.0\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n\
             [grains]\ndiameter = 0.006\ndensity = 1080.0\ncount = 5\n\
             [grains.release]\ninterval = {interval}\n\
             [collision]\nmodel = \"geometric\"\nbeta_max = 1.0\n"
        )
    };
    match simulate_scene(&scene(&text(0.005))) {
        Err(SimError::ReleaseOverlap {
            particle,
            other,
            t,
            distance,
            contact,
        }) => {
            assert_eq!((particle, other), (1, 0));
            assert_eq!(t, 0.005);
            assert!(
                distance <= contact && contact == 0.006,
                "{distance} {contact}"
            );
        }
        other => panic!("expected a release overlap, got {other:?}"),
    }
    // 50 ms apart the first grain has moved on (about 15 mm at 0.3 m/s): accepted.
    assert!(simulate_scene(&scene(&text(0.05))).is_ok());
    // Released exactly touching, at one time: the scene refuses it (the gap starts at zero).
    let touching = "duration = 0.5\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n\
        [grains]\ndiameter = 0.006\ndensity = 1080.0\n[grains.release]\nschedule = \"list\"\n\
        [[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 1.0\nu = 0.3\n\
        [[grains.release.grain]]\nt = 0.0\nx = 0.006\nheight = 1.0\nu = 0.2\n\
        [collision]\nmodel = \"geometric\"\n";
    let e = Scene::from_toml(touching).unwrap_err().to_string();
    assert!(
        e.contains("grains 0 and 1") && e.contains("touching"),
        "{e}"
    );
}
