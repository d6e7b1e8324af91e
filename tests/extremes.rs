//! Stability at the extremes of the parameter space (issue 6). Each test states the expected
//! outcome: a clean run with finite results, or a clear typed error — never garbage.

use saltation::integrators::IntegrationError;
mod common;
use common::ucrit;
use saltation::scene::Scene;
use saltation::sim::{simulate_scene, SimError, WorldOutput};

fn scene(body: &str) -> Scene {
    Scene::from_toml(body).unwrap_or_else(|e| panic!("{e}\n{body}"))
}

/// Whether every hop record is finite. Passes with no hops: each test also states how many.
fn finite(out: &WorldOutput) -> bool {
    out.run.hops().all(|h| {
        [h.sh, h.sl, h.sv, h.u_impact, h.w_impact, h.t_impact]
            .iter()
            .all(|v| v.is_finite())
    })
}

fn tiny(integrator: &str) -> String {
    format!(
        "duration = 0.3\n[flow]\nshear_velocity = 0.02\n[grains]\ndiameter = 50e-6\ndensity = 2650.0\n{integrator}"
    )
}

/// A 50 µm quartz grain: drag relaxation time τ = (ρs + C_m ρ) D²/(18μ) ≈ 0.44 ms, far below a
/// hop. Expected: Dopri5 finishes (its cost and the stiffness diagnostic are reported below);
/// RK4 at dt = 5 ms (above its stability limit ≈ 2.8 τ) fails with a non-finite state naming
/// the grain and the time; Verlet with fixed-point iteration fails to converge (h > 2τ); Verlet
/// with the Newton half kick stays stable at dt ≈ 11 τ.
#[test]
fn tiny_grain_is_stiff() {
    let out = simulate_scene(&scene(&tiny(
        "[integrator]\nmethod = \"dopri5\"\nrtol = 1e-6\n",
    )))
    .unwrap();
    let c = out.run.counters();
    eprintln!(
        "tiny grain, dopri5: {} hops, {} RHS evaluations, {} stiffness flags",
        c.hops, c.rhs_evals, c.stiffness_flags
    );
    assert!(finite(&out) && c.hops > 0, "{c:?}");
    // It saltates: tens of hops in 0.3 s (36 at seed 1; hops of a few ms). Hairer's
    // stiffness test does not flag it (0 flags): Dopri5's step stays within its stability
    // region at rtol 1e-6, so the cost (about 1e4 RHS evaluations) is the diagnostic.
    assert!(c.hops >= 10 && c.rhs_evals < 100_000, "{c:?}");
    let dopri_top = out.run.hops().map(|h| h.sh).fold(0.0, f64::max);
    match simulate_scene(&scene(&tiny("[integrator]\nmethod = \"rk4\"\ndt = 5e-3\n"))) {
        Err(SimError::Integration {
            particle: 0,
            source: IntegrationError::NonFinite { t, .. },
        }) => {
            assert!(t > 0.0 && t < 0.3)
        }
        other => panic!("expected a non-finite state, got {other:?}"),
    }
    match simulate_scene(&scene(&tiny(
        "[integrator]\nmethod = \"verlet\"\ndt = 5e-3\n",
    ))) {
        Err(SimError::Integration {
            particle: 0,
            source: IntegrationError::NoConvergence { .. },
        }) => {}
        Err(SimError::Integration {
            particle: 0,
            source: IntegrationError::NonFinite { .. },
        }) => {}
        other => panic!("expected the fixed-point iteration to fail, got {other:?}"),
    }
    let out = simulate_scene(&scene(&tiny(
        "[integrator]\nmethod = \"verlet\"\ndt = 5e-3\nimplicit = \"newton\"\n",
    )))
    .unwrap();
    assert!(finite(&out) && out.run.counters().hops > 0);
    // No blow-up: at dt ≈ 11 τ the Newton half kick is first-order accurate at best, but its
    // highest hop stays within a factor 3 of the Dopri5 run's (a blow-up grows without bound).
    let top = out.run.hops().map(|h| h.sh).fold(0.0, f64::max);
    assert!(
        top < 3.0 * dopri_top && top > dopri_top / 3.0,
        "highest hop {top} m vs Dopri5 {dopri_top} m"
    );
}

/// A 5 cm grain of s = 20 at u* = 1.5 u*c: a clean run, finite hops.
#[test]
fn huge_heavy_grain() {
    let u = 1.5 * ucrit(0.05, 20_000.0);
    let out = simulate_scene(&scene(&format!(
        "duration = 3.0\n[flow]\nshear_velocity = {u}\n[grains]\ndiameter = 0.05\ndensity = 20000.0\n"
    )))
    .unwrap();
    let c = out.run.counters();
    assert!(finite(&out) && c.hops >= 3, "{c:?}");
}

/// A near-neutral grain (s = 1.01) at T* = 4 in 5 cm of water: a clean run of long, low hops.
/// (The old comment promised a reflection at the surface; at seed 1 none happens in 5 s: the
/// highest hop is below the surface's cap H − crest − D = 0.0428 m.) Hops of about half a
/// second: 5 to 20 in 5 s (9 at seed 1), and the surface is never passed.
#[test]
fn near_neutral_grain() {
    let u = ucrit(0.006, 1010.0) * 5f64.sqrt();
    let out = simulate_scene(&scene(&format!(
        "duration = 5.0\n[flow]\nshear_velocity = {u}\ndepth = 0.05\n[grains]\ndiameter = 0.006\ndensity = 1010.0\n"
    )))
    .unwrap();
    assert!(finite(&out));
    let c = out.run.counters();
    assert!((5..=20).contains(&c.hops), "{c:?}");
    let cap = 0.05 - 0.0012 - 0.006;
    assert!(out.run.hops().all(|h| h.sh <= cap + 1e-9 && h.sh >= 0.0));
    for h in out.run.hops().filter(|h| h.surface_hits > 0) {
        assert!(
            (h.sh - cap).abs() < 1e-9,
            "hop {}: SH {} vs {cap}",
            h.hop,
            h.sh
        );
    }
}

/// Just above threshold (T* = 0.01): weak hops, stops and relaunches, no chattering loop; the
/// run ends cleanly at its duration.
#[test]
fn flow_just_above_threshold() {
    let uc = ucrit(0.006, 1080.0);
    let out = simulate_scene(&scene(&format!(
        "duration = 5.0\n[flow]\nshear_velocity = {}\ncritical_shear_velocity = {uc}\n[grains]\ndiameter = 0.006\ndensity = 1080.0\n",
        uc * 1.01f64.sqrt()
    )))
    .unwrap();
    assert!(finite(&out));
    let c = out.run.counters();
    assert!(c.stops > 0 || c.hops > 0, "{c:?}");
}

/// Violent flow (T* = 100) in 5 cm of water: grains reach the surface and are reflected,
/// counted, and stay inside the water.
#[test]
fn violent_flow_reaches_the_surface() {
    let uc = ucrit(0.006, 1080.0);
    let out = simulate_scene(&scene(&format!(
        "duration = 3.0\n[flow]\nshear_velocity = {}\ncritical_shear_velocity = {uc}\ndepth = 0.05\n[grains]\ndiameter = 0.006\ndensity = 1080.0\n",
        uc * 101f64.sqrt()
    )))
    .unwrap();
    assert!(finite(&out));
    assert!(out.run.counters().surface_hits > 0);
    // Upper side: the surface's cap H − crest − D (geometry); lower side: a hop reflected at
    // the surface reached it, so its SH is the cap (to the event location, 1e-9 m).
    let cap = 0.05 - 0.0012 - 0.006;
    assert!(out.run.hops().all(|h| h.sh <= cap + 1e-9));
    let hit: Vec<_> = out.run.hops().filter(|h| h.surface_hits > 0).collect();
    assert!(!hit.is_empty());
    assert!(hit.iter().all(|h| (h.sh - cap).abs() < 1e-9));
}

/// Zero relative velocity (Re = 0): released with exactly the flow velocity and w = 0, every
/// drag law stays finite and the grain falls and hops. At that state drag is zero, so the
/// acceleration is the hand-computed one: du/dt = 0 (no slope), dw/dt = (F_L − W)/m_eff with
/// the Wiberg–Smith lift F_L = ½ρ C_L A (u_T² − u_B²) of the relative velocities at the top and
/// bottom (negative here: the log profile is steeper below the centre, so the grain is pulled
/// down and lands 3 % sooner than a free fall from 0.5 D under W/m_eff would).
#[test]
fn zero_relative_velocity() {
    for drag in ["clift_gauvin", "schiller_naumann"] {
        let out = simulate_scene(&scene(&format!(
            "duration = 1.0\n[flow]\nshear_velocity = 0.0429\n[forces]\ndrag = \"{drag}\"\n"
        )))
        .unwrap();
        assert!(finite(&out), "{drag}");
        let hops = &out.run.grains[0].hops;
        assert!(hops.len() >= 3, "{drag}: {} hops", hops.len());
        let g_eff: f64 = 80.0 * 9.81 / 1580.0;
        let t_free = (2.0 * 0.003 / g_eff).sqrt();
        let t = hops[0].t_impact;
        assert!(t < t_free && t > 0.9 * t_free, "{drag}: {t} vs {t_free}");
    }
    let z = 0.0012 + 0.003 + 0.5 * 0.006;
    let s = scene("[flow]\nshear_velocity = 0.0429\n");
    let u = s.flow.velocity(z);
    let f = saltation::physics::Flight::new(s.grain, s.fluid, s.flow, s.forces, s.slope);
    let (du, dw) = f.acceleration(z, u, 0.0);
    let uf = |z: f64| 0.0429 / 0.41 * (z / (0.006 / 30.0)).ln();
    let (ut, ub) = (uf(z + 0.003) - u, uf(z - 0.003) - u);
    let vol = std::f64::consts::PI * 0.006f64.powi(3) / 6.0;
    let area = std::f64::consts::PI * 0.006f64.powi(2) / 4.0;
    let lift = 0.5 * 1000.0 * 0.2 * area * (ut * ut - ub * ub);
    let hand = (lift - 80.0 * vol * 9.81) / (1580.0 * vol);
    assert_eq!(du, 0.0);
    assert!((dw - hand).abs() < 1e-12 * hand.abs(), "{dw} vs {hand}");
    assert!(lift < 0.0, "downward at zero relative velocity: {lift}");
}

/// A grain released resting on the bed (bottom on the crests, at rest) in a C-3 flow: the
/// guard starts at zero (undecided, no spurious event); the grain is lifted or stops and is
/// relaunched; the run ends cleanly.
#[test]
fn grain_released_resting_on_the_bed() {
    let out = simulate_scene(&scene(
        "duration = 3.0\n[flow]\nshear_velocity = 0.0429\n[grains.release]\nheight = 0.0\nu = 0.0\nw = 0.0\n",
    ))
    .unwrap();
    assert!(finite(&out));
    let c = out.run.counters();
    assert!(c.hops >= 3 || c.relaunches > 0, "{c:?}");
}

/// A grain released with its bottom on the crests (`height = 0`) moving with the flow
/// (`u = u_f(z)`, `w = 0`): it is on the bed at its release, so the release is a bed contact
/// (new-user trial: it used to sink through the bed at its settling velocity, 20 cm in 2 s,
/// with no bed impact). For both beds, Dopri5 and RK4, one grain and three colliding ones
/// (the paper schedule with a batch height of 0), and both stop rules. Expected: a bed impact
/// at the release, and no trajectory sample lower than a bed grain's top minus one grain
/// diameter (the pockets between geometric bed grains are shallower than that).
#[test]
fn grain_released_on_the_crests_does_not_sink() {
    for bed in ["stochastic", "geometric"] {
        for method in ["method = \"dopri5\"", "method = \"rk4\"\ndt = 1e-4"] {
            for (count, release, collision) in [
                (1, "height = 0.0", "model = \"none\""),
                (
                    3,
                    "schedule = \"paper\"\nheights = [0.0, 2.0, 3.5]",
                    "model = \"paper\"\nbeta_max = 1.0",
                ),
            ] {
                for on_stop in ["relaunch", "rest"] {
                    let text = format!(
                        "duration = 1.0\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n\
                         [grains]\ncount = {count}\n[grains.release]\n{release}\n[bed]\nmodel = \"{bed}\"\non_stop = \"{on_stop}\"\n\
                         [collision]\n{collision}\n[integrator]\n{method}\n\
                         [output]\ntrajectories = true\ndt_out = 1e-3\n"
                    );
                    let s = scene(&text);
                    let out = simulate_scene(&s).unwrap_or_else(|e| panic!("{e}\n{text}"));
                    assert!(finite(&out), "{text}");
                    assert!(out.run.counters().bed_impacts >= 1, "{text}");
                    let floor = s.bed.geometry.crest_level - s.grain.diameter;
                    let lowest = out
                        .run
                        .grains
                        .iter()
                        .flat_map(|g| g.trajectory.iter())
                        .map(|p| p.z)
                        .fold(f64::INFINITY, f64::min);
                    assert!(
                        lowest > floor,
                        "lowest centre {lowest} m below {floor} m\n{text}"
                    );
                }
            }
        }
    }
}

/// A grazing grain–grain contact: two grains at the same fall, centres exactly one diameter
/// apart vertically, passing each other horizontally in still water. The gap touches zero
/// without going negative. With the geometric response the approach along the line of
/// centres is zero, so nothing is exchanged. Expected: no NaN, at most one (empty) contact.
#[test]
fn grazing_grain_contact() {
    let text = "duration = 0.05\n[flow]\nshear_velocity = 1e-6\n[grains]\ndiameter = 0.006\ndensity = 2650.0\n\
        [grains.release]\nschedule = \"list\"\n\
        [[grains.release.grain]]\nt = 0.0\nx = -0.01\nheight = 3.0\nu = 0.2\n\
        [[grains.release.grain]]\nt = 0.0\nx = 0.01\nheight = 4.0\nu = -0.2\n\
        [collision]\nmodel = \"geometric\"\nbeta = \"constant\"\nbeta_constant = 1.0\n";
    let out = simulate_scene(&scene(text)).unwrap();
    assert!(finite(&out));
    assert!(out.collisions.len() <= 1, "{:?}", out.collisions);
    for c in &out.collisions {
        assert!(
            (c.ua_after - c.ua_before).abs() < 1e-3,
            "a grazing contact exchanges (almost) nothing: {c:?}"
        );
    }
}

/// A long run: 10⁶ hops of one grain (C-3, Dopri5 at rtol 1e-4). Expected: no NaN; the
/// running mean of SH/D stays within 4 sampling standard errors of its final value after the
/// first 10⁴ hops (no drift); memory flat: the hop buffer, drained as the caller goes, never
/// holds more than a handful of records (nothing grows per hop without trajectories).
#[test]
fn a_million_hops() {
    use saltation::integrators::{Dopri5, Dopri5Options, Solver, SolverOptions, StepOutcome};
    use saltation::sim::{release_state, GrainSystem};
    let s = scene("duration = 1e6\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\nslope = 0.005\ncritical_shear_velocity = 0.0168\n");
    let (t0, y0) = release_state(&s, 0);
    let sys = GrainSystem::new(&s, 0, t0, &y0);
    let mut solver = Solver::new(
        sys,
        Dopri5::new(Dopri5Options::with_rtol(1e-4)),
        t0,
        &y0,
        1e6,
        SolverOptions::default(),
    )
    .unwrap();
    let (mut n, mut mean, mut m2) = (0u64, 0.0f64, 0.0f64);
    let mut checkpoints = Vec::new();
    let mut max_buffer = 0;
    while n < 1_000_000 {
        match solver.step().unwrap() {
            StepOutcome::Stopped | StepOutcome::ReachedEnd => {
                panic!("the run ended early at {n} hops")
            }
            _ => {}
        }
        let hops = &mut solver.system_mut().hops;
        max_buffer = max_buffer.max(hops.len());
        for h in hops.drain(..) {
            assert!(h.sh.is_finite() && h.sl.is_finite() && h.duration > 0.0);
            if !h.counted {
                continue;
            }
            n += 1;
            let x = h.sh / 0.006;
            let d = x - mean;
            mean += d / n as f64;
            m2 += d * (x - mean);
            if n % 10_000 == 0 {
                checkpoints.push((n, mean));
            }
        }
    }
    assert!(solver.y().iter().all(|v| v.is_finite()));
    assert!(max_buffer <= 4, "hop buffer grew to {max_buffer}");
    let sd = (m2 / (n - 1) as f64).sqrt();
    for (k, m) in checkpoints {
        let se = sd / (k as f64).sqrt();
        assert!(
            (m - mean).abs() < 4.0 * se,
            "running mean {m} at {k} hops vs final {mean} (se {se})"
        );
    }
}

/// A bed event and a pair event at the same instant. One grain alone in still water finds its
/// landing time T_b and landing x. Two mirror-image grains are then placed so their centres
/// are exactly one diameter apart at T_b, the moment both touch the bed. Expected: both
/// grains land at T_b, to about the tolerance (rtol 1e-10: resolving the contact re-integrates
/// both to land on the contact time, so their steps differ from the solo run's); the pair
/// contact is found within 1 µs of it and resolved once; momentum is conserved in it; and
/// everything stays finite.
#[test]
fn simultaneous_bed_and_pair_events() {
    let (t_b, out) = mirror_runs();
    assert!(finite(&out));
    let (a, b) = (&out.run.grains[0].hops[0], &out.run.grains[1].hops[0]);
    // Grain A lands at T_b to 1e-9 s (rtol 1e-10 over 0.1 s: 1e-11 s, with room for the
    // re-integration). Grain B's landing is checked in `simultaneous_bed_and_pair_events_grain_b`
    // (it lands 2.1e-7 s later: the flow breaks the mirror).
    assert!((a.t_impact - t_b).abs() < 1e-9, "{} vs {t_b}", a.t_impact);
    assert!((b.t_impact - t_b).abs() < 1e-6, "{} vs {t_b}", b.t_impact);
    assert_eq!(
        out.collisions
            .iter()
            .filter(|c| (c.t - t_b).abs() < 1e-6)
            .count(),
        1,
        "{:?}",
        out.collisions
    );
    let c = &out.collisions[0];
    assert!(
        (c.t - t_b).abs() < 1e-6,
        "contact at {} vs bed at {t_b}",
        c.t
    );
    let p0 = c.m_a * c.ua_before + c.m_b * c.ub_before;
    let p1 = c.m_a * c.ua_after + c.m_b * c.ub_after;
    assert!((p0 - p1).abs() < 1e-15);
    let q0 = c.m_a * c.wa_before + c.m_b * c.wb_before;
    let q1 = c.m_a * c.wa_after + c.m_b * c.wb_after;
    assert!((q0 - q1).abs() < 1e-15);
}

/// The mirror construction of `simultaneous_bed_and_pair_events`: a lone grain's first landing
/// (time T_b, distance dx), then two such grains released mirror-wise so that their centres
/// are one diameter apart at T_b. Returns T_b and the two-grain run.
fn mirror_runs() -> (f64, WorldOutput) {
    let (d, v) = (0.006, 0.3);
    let common = "duration = 0.5\n[flow]\nshear_velocity = 1e-6\n[grains]\ndiameter = 0.006\ndensity = 2650.0\n\
                  [integrator]\nmethod = \"dopri5\"\nrtol = 1e-10\n";
    let one = format!(
        "{common}[grains.release]\nschedule = \"list\"\n[[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 2.0\nu = {v}\n"
    );
    let solo = simulate_scene(&scene(&one)).unwrap();
    let h0 = &solo.run.grains[0].hops[0];
    let (t_b, dx) = (h0.t_impact, h0.x_impact);
    let half = dx + 0.5 * d; // each grain travels dx; the centres meet at distance d
    let two = format!(
        "{common}[grains.release]\nschedule = \"list\"\n\
         [[grains.release.grain]]\nt = 0.0\nx = {}\nheight = 2.0\nu = {v}\n\
         [[grains.release.grain]]\nt = 0.0\nx = {half}\nheight = 2.0\nu = -{v}\n\
         [collision]\nmodel = \"geometric\"\nbeta = \"constant\"\nbeta_constant = 0.8\n",
        -half
    );
    (t_b, simulate_scene(&scene(&two)).unwrap())
}

/// Each grain of `simultaneous_bed_and_pair_events` lands where it lands alone, from the same
/// release, to 1e-12 s: the pair contact (located on the methods' own continuous output) does
/// not disturb a bed impact it coincides with. Grain B does not land at A's T_b: the "mirror"
/// is not one, the flow (u* = 1e-6 m/s) breaks it. Thrown against the flow, a lone grain lands
/// 2.1257e-7 s later than thrown with it (measured: 2.1257e-8, 2.1257e-7, 2.1257e-6 s at
/// u* = 1e-7, 1e-6, 1e-5 m/s, proportional to u*); that was the 2.1e-7 s once blamed on the
/// contact search, and it is asserted here as the difference of the two lone runs.
#[test]
fn simultaneous_bed_and_pair_events_grain_b() {
    let (t_b, out) = mirror_runs();
    let common = "duration = 0.5\n[flow]\nshear_velocity = 1e-6\n[grains]\ndiameter = 0.006\ndensity = 2650.0\n\
                  [integrator]\nmethod = \"dopri5\"\nrtol = 1e-10\n";
    let lone = |x: f64, u: f64| {
        let one = format!(
            "{common}[grains.release]\nschedule = \"list\"\n[[grains.release.grain]]\nt = 0.0\nx = {x}\nheight = 2.0\nu = {u}\n"
        );
        simulate_scene(&scene(&one)).unwrap().run.grains[0].hops[0].t_impact
    };
    let x_a = out.run.grains[0].hops[0].x_takeoff;
    let x_b = out.run.grains[1].hops[0].x_takeoff;
    let (a, b) = (&out.run.grains[0].hops[0], &out.run.grains[1].hops[0]);
    let (t_a_alone, t_b_alone) = (lone(x_a, 0.3), lone(x_b, -0.3));
    assert!(
        (a.t_impact - t_a_alone).abs() < 1e-12,
        "{} vs {t_a_alone}",
        a.t_impact
    );
    assert!(
        (b.t_impact - t_b_alone).abs() < 1e-12,
        "{} vs {t_b_alone}",
        b.t_impact
    );
    // The asymmetry of the flow, from the lone runs.
    let asym = t_b_alone - t_a_alone;
    assert!((asym - 2.1257e-7).abs() < 1e-10, "{asym}");
    // B lands after A by exactly the lone runs' difference (each within 1e-12 s above).
    assert!((b.t_impact - a.t_impact - asym).abs() < 2e-12);
    assert!((a.t_impact - t_b).abs() < 1e-11, "{} vs {t_b}", a.t_impact);
}

/// The smallest documented `atol` (1e-100, `scene::limits::ATOL`) on a grain released at
/// t = 0.3 s, as every grain after the first in a paper or uniform schedule is. The release
/// state has `w = 0`, so Hairer's initial-step heuristic scales that component by atol alone
/// and proposes h ≈ 2e-86 s, a step that does not move t = 0.3 (its ulp is 5.6e-17): every
/// adaptive method stopped at once with "step size too small at t = 3e-1 s" (found by a trial;
/// at rtol 1e-6 already from atol 1e-25). At t = 0 the same step advances t, so the grain
/// released at t = 0 ran. Reference: that grain at t = 0; the flow does not depend on time, so
/// the late grain makes the same hops 0.3 s later (within the tolerance, rtol 1e-12).
#[test]
fn smallest_atol_on_a_grain_released_after_t0() {
    let text = |t: f64, method: &str| {
        format!(
            "duration = 2.0\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n\
             critical_shear_velocity = 0.0168\n[grains]\ndiameter = 0.006\ndensity = 1080.0\n\
             [grains.release]\nschedule = \"list\"\n[[grains.release.grain]]\nt = {t}\n\
             x = 0.0\nheight = 0.5\n[integrator]\nmethod = \"{method}\"\nrtol = 1e-12\n\
             atol = 1e-100\n"
        )
    };
    for method in ["dopri5", "dop853", "rodas", "auto"] {
        let early = simulate_scene(&scene(&text(0.0, method))).unwrap();
        let late =
            simulate_scene(&scene(&text(0.3, method))).unwrap_or_else(|e| panic!("{method}: {e}"));
        let (a, b): (Vec<_>, Vec<_>) = (early.run.hops().collect(), late.run.hops().collect());
        assert!(a.len() >= 4, "{method}: {} hops", a.len());
        assert_eq!(a.len(), b.len(), "{method}");
        for (ha, hb) in a.iter().zip(&b) {
            assert!(
                (hb.t_impact - 0.3 - ha.t_impact).abs() < 1e-9,
                "{method}: {ha:?} {hb:?}"
            );
            assert!(
                (hb.sh - ha.sh).abs() < 1e-9 * 0.006,
                "{method}: {ha:?} {hb:?}"
            );
            assert!(
                (hb.sl - ha.sl).abs() < 1e-9 * 0.006,
                "{method}: {ha:?} {hb:?}"
            );
        }
    }
}
