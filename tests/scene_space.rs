//! End to end over the scene space (issue 18, "Gaps"): a proptest strategy over valid scenes —
//! D from 50 µm to 5 cm, ρs from 1050 to 8000 kg/m³ (grain masses 7e-11 kg … 0.52 kg), u* from
//! 0 to 20 u*c, with and without a free surface, slopes, both bed models with Stokes damping
//! on or off and grain/bed size ratios 0.1–10, every collision model and β law, every drag,
//! lift and roughness choice, all three integrators, 1–30 grains released together or one by
//! one with speeds up to 10 m/s — each run through the library, checking what must hold for
//! every scene whatever its physics:
//!
//! - it ends, in success or in a typed error, within a work bound (RHS evaluations, from the
//!   counters: no wall-clock assert);
//! - no NaN or infinity in any hop record, trajectory sample or collision record;
//! - every hop's SH is its trajectory's maximum: SH ≥ the highest sampled bottom height of the
//!   hop (less a 1e-9 m tolerance, roundoff of the dense output), and SH − that maximum ≤
//!   max|w|·dt_out + ½ a dt_out² (the apex lies within one sampling interval of a sample);
//! - the counters agree with the records, by rules written out here: the counted flag is
//!   `hop ≥ 3 && !relaunched && !cut` (MODEL §4); hop indices run 0, 1, 2, … per grain; every
//!   relaunch but possibly the unfinished last one starts a recorded relaunched hop; the
//!   surface hits of the records are those counted, less the unfinished hop's; the collision
//!   count equals the records, which are in time order, and each counts in the hops of its two
//!   grains;
//! - the same scene gives the same output twice (determinism).
//!
//! Failing cases are kept by proptest in `tests/scene_space.proptest-regressions` (re-run
//! first on every run); commit that file with the fix.

use proptest::prelude::*;
mod common;
use common::ucrit;
use saltation::scene::Scene;
use saltation::sim::{simulate_scene, SimError, WorldOutput};

/// One drawn scene, before it is written as TOML.
#[derive(Debug, Clone)]
struct Drawn {
    seed: u64,
    duration: f64,
    diameter: f64,
    density: f64,
    ustar_over_ucrit: f64,
    depth_factor: Option<f64>,
    slope: f64,
    roughness: u8,
    roughness_factor: f64,
    bed_geometric: bool,
    bed_ratio: f64,
    restitution: f64,
    friction: f64,
    stokes_damping: bool,
    rest_on_stop: bool,
    collision: u8,
    beta: u8,
    beta_value: f64,
    drag: u8,
    drag_coefficient: f64,
    lift: u8,
    lift_value: f64,
    added_mass: f64,
    integrator: u8,
    tolerance: f64,
    count: usize,
    list: Option<Vec<ListGrain>>,
    height: f64,
    interval: f64,
    samples: f64,
}

#[derive(Debug, Clone)]
struct ListGrain {
    t: f64,
    x: f64,
    height: f64,
    u: f64,
    w: f64,
    size: f64,
    density: f64,
}

fn list_grain() -> impl Strategy<Value = ListGrain> {
    (
        0.0f64..0.05,
        -0.02f64..0.02,
        0.0f64..5.0,
        -10.0f64..10.0,
        -10.0f64..10.0,
        0.5f64..2.0,
        1050.0f64..8000.0,
    )
        .prop_map(|(t, x, height, u, w, size, density)| ListGrain {
            t,
            x,
            height,
            u,
            w,
            size,
            density,
        })
}

fn drawn() -> impl Strategy<Value = Drawn> {
    let flow = (
        any::<u64>(),
        0.05f64..0.25,
        (50e-6f64).ln()..(0.05f64).ln(),
        1050.0f64..8000.0,
        prop_oneof![Just(0.0), 0.0f64..20.0],
        proptest::option::of(1.05f64..30.0),
        0.0f64..0.05,
        0u8..4,
        0.3f64..3.0,
    );
    let bed = (
        any::<bool>(),
        (0.1f64).ln()..(10.0f64).ln(),
        0.0f64..=1.0,
        0.0f64..0.5,
        any::<bool>(),
        any::<bool>(),
    );
    let pairs = (0u8..3, 0u8..3, 0.0f64..2.0);
    let forces = (
        0u8..3,
        0.1f64..2.0,
        0u8..3,
        0.0f64..1.0,
        0.0f64..1.0,
        0u8..4,
        0.0f64..1.0,
    );
    let release = (
        1usize..=30,
        proptest::option::of(proptest::collection::vec(list_grain(), 1..=30)),
        0.0f64..5.0,
        prop_oneof![Just(0.0), 0.0f64..0.02],
        200.0f64..800.0,
    );
    (flow, bed, pairs, forces, release).prop_map(
        |(
            (seed, duration, ln_d, density, ustar, depth, slope, roughness, roughness_factor),
            (bed_geometric, ln_ratio, restitution, friction, stokes_damping, rest_on_stop),
            (collision, beta, beta_value),
            (drag, drag_coefficient, lift, lift_value, added_mass, integrator, tolerance),
            (count, list, height, interval, samples),
        )| Drawn {
            seed,
            duration,
            diameter: ln_d.exp(),
            density,
            ustar_over_ucrit: ustar,
            depth_factor: depth,
            slope,
            roughness,
            roughness_factor,
            bed_geometric,
            bed_ratio: ln_ratio.exp(),
            restitution,
            friction,
            stokes_damping,
            rest_on_stop,
            collision,
            beta,
            beta_value,
            drag,
            drag_coefficient,
            lift,
            lift_value,
            added_mass,
            integrator,
            tolerance,
            count,
            list,
            height,
            interval,
            samples,
        },
    )
}

impl Drawn {
    fn dt_out(&self) -> f64 {
        self.duration / self.samples
    }

    /// The scene file.
    fn toml(&self) -> String {
        let d = self.diameter;
        // The scene takes bed grains of 10 µm to 0.5 m.
        let d_bed = (d * self.bed_ratio).clamp(1e-5, 0.5);
        let crest = 0.2 * d_bed;
        let ustar = (self.ustar_over_ucrit * ucrit(d, self.density)).max(1e-6);
        let d_max = match &self.list {
            Some(l) => l.iter().map(|g| g.size * d).fold(d, f64::max),
            None => d,
        };
        // Every grain must start with its top below the surface (the scene refuses it
        // otherwise): the depth is a factor over the highest top at release.
        let top_max = match &self.list {
            Some(l) => l
                .iter()
                .map(|g| crest + g.size * d * (1.0 + g.height))
                .fold(0.0, f64::max),
            None => crest + d * (1.0 + self.height),
        };
        let depth = self.depth_factor.map(|f| f * top_max.max(crest + d_max));
        let mut t = format!(
            "seed = {}\nduration = {}\n[flow]\nshear_velocity = {ustar}\nslope = {}\n",
            self.seed, self.duration, self.slope
        );
        if let Some(h) = depth {
            t += &format!("depth = {h}\n");
        }
        let ks = d_bed;
        let z0_rough = ks / 30.0;
        // van Rijn's z0 = 0.11 ν/u* + 0.033 ks grows without bound as u* → 0; the scene refuses
        // a z0 above the grain centre at take-off, so the strategy uses it only below that.
        let vr_ok = 0.11e-6 / ustar + 0.033 * ks < crest + 0.5 * d;
        match (self.roughness, depth) {
            (0, _) => t += "roughness = \"rough\"\n",
            (1, _) | (3, None) if vr_ok => t += "roughness = \"van_rijn\"\n",
            (_, None) | (1, _) => t += "roughness = \"rough\"\n",
            (2, _) => {
                t += &format!(
                    "roughness = \"given\"\nz0 = {}\n",
                    z0_rough * self.roughness_factor
                )
            }
            (_, Some(h)) => {
                // A mean velocity reachable by the log law: that of the rough z0, ±10 %; the
                // scene takes mean velocities from 1e-4 m/s, so slower flows stay rough.
                let mean = ustar / 0.41 * ((h / z0_rough).ln() - 1.0 + z0_rough / h);
                let f = 0.9 + 0.2 * (self.roughness_factor - 0.3) / 2.7;
                if mean * f >= 2e-4 {
                    t += &format!("roughness = \"fitted\"\nmean_velocity = {}\n", mean * f)
                } else {
                    t += "roughness = \"rough\"\n"
                }
            }
        }
        t += &format!(
            "[grains]\ndiameter = {d}\ndensity = {}\n[grains.release]\n",
            self.density
        );
        match &self.list {
            None => {
                t = t.replace(
                    "[grains.release]\n",
                    &format!("count = {}\n[grains.release]\n", self.count),
                );
                // With collisions on, grains released at one point at one time overlap, which
                // the scene refuses: keep them a millisecond apart.
                let interval = if self.collision > 0 && self.count > 1 {
                    self.interval.max(1e-3)
                } else {
                    self.interval
                };
                t += &format!(
                    "schedule = \"uniform\"\nheight = {}\ninterval = {interval}\n",
                    self.height
                );
            }
            Some(l) => {
                t += "schedule = \"list\"\n";
                for g in l {
                    t += &format!(
                        "[[grains.release.grain]]\nt = {}\nx = {}\nheight = {}\nu = {}\nw = {}\ndiameter = {}\ndensity = {}\n",
                        g.t, g.x, g.height, g.u, g.w, g.size * d, g.density
                    );
                }
            }
        }
        t += &format!(
            "[bed]\nmodel = \"{}\"\ndiameter = {d_bed}\nrestitution = {}\nfriction = {}\nstokes_damping = {}\non_stop = \"{}\"\n",
            if self.bed_geometric { "geometric" } else { "stochastic" },
            self.restitution,
            self.friction,
            self.stokes_damping,
            if self.rest_on_stop { "rest" } else { "relaunch" }
        );
        if self.collision > 0 {
            t += &format!(
                "[collision]\nmodel = \"{}\"\n",
                if self.collision == 1 {
                    "paper"
                } else {
                    "geometric"
                }
            );
            t += &match self.beta {
                0 => String::new(),
                1 => format!("beta_max = {}\n", 0.5 + self.beta_value),
                _ => format!("beta = \"constant\"\nbeta_constant = {}\n", self.beta_value),
            };
        }
        t += "[forces]\n";
        t += &match self.drag {
            0 => "drag = \"clift_gauvin\"\n".to_string(),
            1 => "drag = \"schiller_naumann\"\n".to_string(),
            _ => format!(
                "drag = \"constant\"\ndrag_coefficient = {}\n",
                self.drag_coefficient
            ),
        };
        t += &match self.lift {
            0 => format!(
                "lift = \"wiberg_smith\"\nlift_coefficient = {}\n",
                0.5 * self.lift_value
            ),
            1 => format!(
                "lift = \"saffman\"\nsaffman_alpha = {}\n",
                40.0 * self.lift_value
            ),
            _ => "lift = \"none\"\n".to_string(),
        };
        t += &format!("added_mass_coefficient = {}\n", self.added_mass);
        // Dopri5 rtol 1e-8 … 1e-3; fixed steps 1e-5 … 1e-3 s.
        let rtol = 10f64.powf(-8.0 + 5.0 * self.tolerance);
        let dt = 10f64.powf(-5.0 + 2.0 * self.tolerance);
        t += &match self.integrator {
            0 => format!("[integrator]\nmethod = \"dopri5\"\nrtol = {rtol}\n"),
            1 => format!("[integrator]\nmethod = \"rk4\"\ndt = {dt}\n"),
            2 => format!("[integrator]\nmethod = \"verlet\"\ndt = {dt}\n"),
            _ => format!("[integrator]\nmethod = \"verlet\"\ndt = {dt}\nimplicit = \"newton\"\n"),
        };
        t += &format!(
            "[output]\ntrajectories = true\ndt_out = {}\n",
            self.dt_out()
        );
        t
    }
}

/// Work bound: RHS evaluations per grain per simulated second. The largest seen over the
/// strategy is about 2e6 (a 50 µm grain chattering on the bed under Dopri5 at rtol 1e-8, or
/// RK4 at dt = 1e-5 s: 4e5 evaluations per second plus its events); ten times that is a hang.
const MAX_RHS_PER_GRAIN_SECOND: f64 = 2e7;

/// The checks on a successful run; `Err` names the first that fails.
fn check(out: &WorldOutput, scene: &Scene, dt_out: f64, sh_vs_samples: bool) -> Result<(), String> {
    let c = out.run.counters();
    let grains = out.run.grains.len() as f64;
    let per = c.rhs_evals as f64 / (grains * scene.duration);
    if per > MAX_RHS_PER_GRAIN_SECOND {
        return Err(format!("{per:e} RHS evaluations per grain-second"));
    }
    if out.run.grains.len() != scene.count {
        return Err(format!("{} grain records for {}", grains, scene.count));
    }
    let g_eff = 10.0 * scene.fluid.gravity;
    // How far a sample may sit above SH: the apex is located as the root of the interpolant's
    // w and SH read there, while the samples are the interpolant's z, whose own maximum is
    // displaced by the interpolant's inconsistency (z' ≠ w between steps). 1e-9 m of roundoff
    // plus, for fixed steps, 1 % of the one-step gravity drop g dt² (a second-order
    // interpolant), for Dopri5 rtol·D (its dense output is accurate to the tolerance). A
    // wrong SH (taken at take-off, at a step end, or reset) is off by a fraction of the hop.
    let sample_tol = 1e-9
        + match (scene.integrator.tolerances(), scene.integrator.fixed_step()) {
            (Some((rtol, _)), _) => rtol * scene.min_diameter(),
            (_, Some(dt)) => 1e-2 * scene.fluid.gravity * dt * dt,
            _ => unreachable!("a method has tolerances or a fixed step"),
        };
    for (i, g) in out.run.grains.iter().enumerate() {
        let zt = scene.bed.geometry.takeoff_height(g.diameter);
        for p in &g.trajectory {
            if ![p.t, p.x, p.z, p.u, p.w].iter().all(|v| v.is_finite()) {
                return Err(format!("grain {i}: non-finite sample {p:?}"));
            }
        }
        let (mut relaunched, mut surface) = (0u64, 0u64);
        for (k, h) in g.hops.iter().enumerate() {
            let vals = [
                h.t_takeoff,
                h.t_impact,
                h.duration,
                h.x_takeoff,
                h.x_impact,
                h.sl,
                h.sh,
                h.sv,
                h.u_takeoff,
                h.w_takeoff,
                h.u_impact,
                h.w_impact,
                h.takeoff_angle_deg,
                h.impact_angle_deg,
            ];
            if !vals.iter().all(|v| v.is_finite()) {
                return Err(format!("grain {i}: non-finite hop {h:?}"));
            }
            if h.hop as usize != k || h.particle != i {
                return Err(format!("grain {i}: hop {k} numbered {}", h.hop));
            }
            let counted = h.hop >= 3 && !h.relaunched && !h.cut;
            if h.counted != counted {
                return Err(format!("grain {i}: counted flag wrong on {h:?}"));
            }
            if k > 0 && h.t_takeoff < g.hops[k - 1].t_impact {
                return Err(format!(
                    "grain {i}: hop {k} takes off before the last landed"
                ));
            }
            relaunched += u64::from(h.relaunched);
            surface += u64::from(h.surface_hits);
            // SH lies between the bottom height at take-off and the surface's cap, and is the
            // maximum of the hop: at least its take-off height.
            let start = g
                .trajectory
                .iter()
                .find(|p| p.t == h.t_takeoff)
                .map(|p| p.z - zt);
            if let Some(z0) = start {
                if h.sh < z0 - sample_tol {
                    return Err(format!(
                        "grain {i} hop {k}: SH {} below its take-off {z0}",
                        h.sh
                    ));
                }
            }
            // (Not hop 0: the scene accepts a release above the surface — reported — and hop 0's
            // SH is then its release height.)
            if let (Some(depth), true) = (scene.flow.depth, k > 0) {
                let cap = depth - scene.bed.geometry.crest_level - g.diameter;
                if h.sh > cap + 1e-9 {
                    return Err(format!(
                        "grain {i} hop {k}: SH {} above the surface cap {cap}",
                        h.sh
                    ));
                }
            }
            if !sh_vs_samples {
                continue;
            }
            // SH against the samples of this hop.
            let inside: Vec<_> = g
                .trajectory
                .iter()
                .filter(|p| p.t >= h.t_takeoff && p.t <= h.t_impact)
                .collect();
            if inside.is_empty() {
                continue;
            }
            let top = inside.iter().map(|p| p.z - zt).fold(f64::MIN, f64::max);
            if h.sh < top - sample_tol {
                return Err(format!(
                    "grain {i} hop {k}: SH {} below a sampled bottom height {top} (by {:e} m)",
                    h.sh,
                    top - h.sh
                ));
            }
            // Between samples: the apex (or the surface, or a collision's turning point) is
            // within dt_out of a sample of the hop, or of its take-off or landing.
            let w_max = inside
                .iter()
                .map(|p| p.w.abs())
                .chain([h.w_takeoff.abs(), h.w_impact.abs()])
                .chain(
                    out.collisions
                        .iter()
                        .filter(|c| c.t >= h.t_takeoff && c.t <= h.t_impact)
                        .flat_map(|c| {
                            [c.wa_before, c.wa_after, c.wb_before, c.wb_after].map(f64::abs)
                        }),
                )
                .fold(0.0, f64::max);
            let first = inside[0].t - h.t_takeoff;
            let slack = w_max * dt_out + 0.5 * g_eff * dt_out * dt_out + 1e-9;
            if first <= dt_out && h.sh - top > slack {
                return Err(format!(
                    "grain {i} hop {k}: SH {} above every sample ({top}) by more than {slack:e} m",
                    h.sh
                ));
            }
        }
        let gc = &g.grain;
        // Each relaunch starts a hop; all but the unfinished last one are recorded.
        if !(gc.relaunches == relaunched || gc.relaunches == relaunched + 1) {
            return Err(format!(
                "grain {i}: {} relaunches, {relaunched} relaunched hops",
                gc.relaunches
            ));
        }
        if surface > gc.surface_hits {
            return Err(format!(
                "grain {i}: {surface} surface hits in the hops, {} counted",
                gc.surface_hits
            ));
        }
        if gc.relaunches > gc.stops {
            return Err(format!("grain {i}: more relaunches than stops {gc:?}"));
        }
    }
    let counted = out.run.hops().filter(|h| h.counted).count() as u64;
    if c.hops_counted != counted || c.hops != out.run.hops().count() as u64 {
        return Err(format!("counters {c:?} vs records"));
    }
    let st = &out.stats;
    // The share of β > 1 is null exactly when no collision was resolved.
    if st.beta_gt_1_fraction.is_some() != (st.count > 0) {
        return Err(format!(
            "beta_gt_1_fraction with {} collisions: {st:?}",
            st.count
        ));
    }
    let sv = [
        st.per_grain_second,
        st.beta_gt_1_fraction.unwrap_or(0.0),
        st.energy_added,
        st.energy_change,
    ];
    if !sv.iter().all(|x| x.is_finite()) {
        return Err(format!("non-finite collision stats {st:?}"));
    }
    if st.count != out.collisions.len() as u64 {
        return Err(format!(
            "{} collisions counted, {} records",
            st.count,
            out.collisions.len()
        ));
    }
    if scene.collision.is_none() && !out.collisions.is_empty() {
        return Err("collisions without a collision model".into());
    }
    for c in &out.collisions {
        let v = [
            c.t,
            c.m_a,
            c.m_b,
            c.ua_before,
            c.wa_before,
            c.ub_before,
            c.wb_before,
            c.ua_after,
            c.wa_after,
            c.ub_after,
            c.wb_after,
            c.phi,
            c.beta,
            c.ke_before,
            c.ke_after,
        ];
        if !v.iter().all(|x| x.is_finite()) || c.a >= c.b || c.b >= scene.count {
            return Err(format!("bad collision record {c:?}"));
        }
        // Φ (Eq. 12) is drawn by the paper response only; the geometric response records NaN
        // (documented on `CollisionRecord::big_phi`; it reaches collisions.csv as "NaN").
        let geometric = matches!(
            scene.collision.as_ref().map(|k| k.model),
            Some(saltation::collision::PairModel::Geometric)
        );
        if geometric != c.big_phi.is_nan() || (!geometric && c.big_phi.abs() > 0.5) {
            return Err(format!("Φ of {c:?}"));
        }
        // Momentum is conserved in every collision (Eq. 13), to roundoff.
        let p = (c.m_a * c.ua_before.hypot(c.wa_before) + c.m_b * c.ub_before.hypot(c.wb_before))
            .max(1e-300);
        let dpx = c.m_a * (c.ua_after - c.ua_before) + c.m_b * (c.ub_after - c.ub_before);
        let dpz = c.m_a * (c.wa_after - c.wa_before) + c.m_b * (c.wb_after - c.wb_before);
        if dpx.abs() > 1e-9 * p || dpz.abs() > 1e-9 * p {
            return Err(format!("momentum not conserved in {c:?}"));
        }
    }
    if out.collisions.windows(2).any(|w| w[1].t < w[0].t) {
        return Err("collisions out of time order".into());
    }
    let per_hop: u64 = out.run.hops().map(|h| u64::from(h.pair_collisions)).sum();
    if per_hop > 2 * st.count {
        return Err(format!(
            "{per_hop} collisions in hops, {} records",
            st.count
        ));
    }
    Ok(())
}

fn run_case(d: &Drawn, sh_vs_samples: bool) -> Result<(), TestCaseError> {
    let text = d.toml();
    let scene = match Scene::from_toml(&text) {
        Ok(s) => s,
        // The strategy draws valid scenes; a refusal is a bug in the strategy or the validator.
        Err(e) => return Err(TestCaseError::fail(format!("{e}\n{text}"))),
    };
    let a = simulate_scene(&scene);
    let b = simulate_scene(&scene);
    // Compared through their Debug text (exact: shortest round-trip floats), since the
    // geometric response's documented NaN Φ makes `==` false on equal outputs.
    prop_assert!(
        format!("{a:?}") == format!("{b:?}"),
        "not deterministic\n{text}"
    );
    match a {
        Ok(out) => {
            if let Err(why) = check(&out, &scene, d.dt_out(), sh_vs_samples) {
                return Err(TestCaseError::fail(format!("{why}\n{text}")));
            }
        }
        Err(SimError::Cancelled) => prop_assert!(false, "cancelled without a cancel\n{text}"),
        // Typed failures (non-finite state of an unstable fixed step, no convergence, a
        // runaway of β > 1) are legitimate ends; they must name a grain of the scene.
        Err(SimError::Integration { particle, .. }) | Err(SimError::Runaway { particle, .. }) => {
            prop_assert!(particle < scene.count, "{particle}\n{text}")
        }
        // A random release onto a grain in flight, with collisions on, is refused at the
        // release; it names two grains of the scene that really touch there.
        Err(SimError::ReleaseOverlap {
            particle,
            other,
            distance,
            contact,
            ..
        }) => prop_assert!(
            particle < scene.count && other < scene.count && distance <= contact,
            "{particle} {other}\n{text}"
        ),
        Err(e) => prop_assert!(false, "unexpected failure {e}\n{text}"),
    }
    Ok(())
}

/// 64 cases (about 8 s on 2 cores, most of it the few 30-grain scenes), from a fixed seed so
/// that CI is reproducible; `PROPTEST_RNG_SEED=N` explores other scenes, and
/// `PROPTEST_CASES=N` more of them.
fn config() -> ProptestConfig {
    let mut c = ProptestConfig::with_cases(64);
    if matches!(c.rng_seed, proptest::test_runner::RngSeed::Random) {
        c.rng_seed = proptest::test_runner::RngSeed::Fixed(18);
    }
    if std::env::var_os("PROPTEST_CASES").is_none() {
        c.cases = 64;
    }
    c
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn every_scene_ends_cleanly_and_its_records_agree(d in drawn()) {
        run_case(&d, true)?;
    }
}

/// 512 cases: validation only, no run (well under a second).
fn config_validate_only() -> ProptestConfig {
    let mut c = config();
    if std::env::var_os("PROPTEST_CASES").is_none() {
        c.cases = 512;
    }
    c
}

proptest! {
    #![proptest_config(config_validate_only())]

    /// `Scene::file` (every default filled in, issue 11) validates to the same scene, over
    /// the whole scene space, and so does its TOML echo (as `summary.json`'s `scene` shows it).
    #[test]
    fn the_filled_in_file_validates_to_the_same_scene(d in drawn()) {
        let text = d.toml();
        let scene = Scene::from_toml(&text).map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        let again = scene.file.validate();
        prop_assert!(again.as_ref() == Ok(&scene), "{:?}\n{}", again, text);
        let echo = toml::to_string(&scene.file).unwrap();
        let echoed = Scene::from_toml(&echo);
        prop_assert!(echoed.as_ref() == Ok(&scene), "{:?}\n{}", echoed, echo);
    }
}

/// Trajectory samples converge with the tolerance like the hop records do (a regression:
/// found by the property test above on main at 2b4e728, fixed by 296e9d5): 17 grains of 120–440 µm in
/// 0.5 mm of water, Dopri5. At rtol 1e-8 and 1e-11 the hop records agree (grain 6, hop 16 lands
/// at t = 0.0567135645 s in both, SH 5.9726e-6 m to 3e-15 m), but the sample at t = 0.056614 s,
/// 0.1 ms before that landing, is z = 1.78949e-4 m, w = +0.0818 m/s at rtol 1e-8 (rising, and
/// above the hop's SH) against z = 1.73852e-4 m, w = −0.0085 m/s at rtol 1e-11 (falling to the
/// landing, as it must). At rtol 1e-8 the sample falls in the step that ends at the bed impact,
/// and it is interpolated after the rebound's reset (the post-impact w); at rtol 1e-11 the
/// steps are shorter and it lies in an earlier step (the restart had clobbered the step's
/// interpolant).
#[test]
fn samples_before_a_reset_converge() {
    let text =
        std::fs::read_to_string("tests/reference/scene_space_samples_before_event.toml").unwrap();
    let run = |rtol: &str| {
        let t: String = text
            .lines()
            .map(|l| {
                if l.starts_with("rtol") {
                    format!("rtol = {rtol}\n")
                } else {
                    format!("{l}\n")
                }
            })
            .collect();
        simulate_scene(&Scene::from_toml(&t).unwrap()).unwrap()
    };
    let (a, b) = (run("1e-8"), run("1e-11"));
    // Every sample inside a hop that both runs agree on (same impact time within 1e-9 s)
    // must agree too: the samples are the continuous output, converged at both tolerances.
    // Before the fix, samples in the step that ends at a bed impact came from a clobbered
    // interpolant or from after the rebound.
    let mut checked = 0;
    for (ga, gb) in a.run.grains.iter().zip(&b.run.grains) {
        for (ha, hb) in ga.hops.iter().zip(&gb.hops) {
            if (ha.t_impact - hb.t_impact).abs() > 1e-9
                || (ha.t_takeoff - hb.t_takeoff).abs() > 1e-9
            {
                break;
            }
            let inside = |g: &saltation::sim::GrainRun| -> Vec<saltation::sim::TrajectorySample> {
                g.trajectory
                    .iter()
                    .filter(|p| p.t > ha.t_takeoff + 1e-9 && p.t < ha.t_impact - 1e-9)
                    .copied()
                    .collect()
            };
            let (pa, pb) = (inside(ga), inside(gb));
            assert_eq!(pa.len(), pb.len());
            for (p, q) in pa.iter().zip(&pb) {
                assert!(
                    (p.z - q.z).abs() < 1e-8 && (p.w - q.w).abs() < 1e-5,
                    "rtol 1e-8: {p:?}\nrtol 1e-11: {q:?}"
                );
                checked += 1;
            }
        }
    }
    assert!(checked >= 100, "{checked} samples compared");
}

/// A hop must stay below the water surface: SH ≤ H − crest − D. Found by the property test:
/// 6 grains in 1.25 mm of water, Dopri5 at rtol 3.4e-4; grain 5 (D = 1.08 mm, cap
/// 5.954e-5 m) has hops 1, 3, 4, 5, 6 reflected at the surface with SH = 5.954e-5 m exactly,
/// but hop 2 (take-off w = 0.0387 m/s) records SH = 7.835e-5 m with no surface hit: the grain
/// rose through the surface and came back within one step (the surface guard is negative at
/// both step ends, so no crossing is seen), and the apex event then raised SH above the cap.
#[test]
fn surface_crossing_within_one_step() {
    let text =
        std::fs::read_to_string("tests/reference/scene_space_surface_crossing.toml").unwrap();
    let scene = Scene::from_toml(&text).unwrap();
    let out = simulate_scene(&scene).unwrap();
    let g = &out.run.grains[5];
    let cap = scene.flow.depth.unwrap() - scene.bed.geometry.crest_level - g.diameter;
    for h in g.hops.iter().skip(1) {
        assert!(
            h.sh <= cap + 1e-9,
            "hop {}: SH {} above the cap {cap}",
            h.hop,
            h.sh
        );
    }
}
