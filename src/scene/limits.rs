//! The documented ranges of the physical and numerical fields (SI units). Each bound says
//! where it comes from; a value outside is refused by [`SceneFile::validate`](super::SceneFile::validate) with the field's
//! TOML path. The ranges are wide on purpose (the physics of the model holds over them); what
//! they exclude are values that make a derived number (z0, settling velocity, D*, θ, mass,
//! submerged weight) overflow, underflow to zero, or lose the precision of a step.

/// `fluid.density` (kg/m³): from a dilute gas (0.1) to mercury (13 546) with margin.
pub const FLUID_DENSITY: (f64, f64) = (0.1, 2.0e4);
/// `fluid.kinematic_viscosity` (m²/s): liquid metals (~1e-7) to heavy oils and honey (~1e-2).
pub const KINEMATIC_VISCOSITY: (f64, f64) = (1.0e-7, 1.0e-2);
/// `fluid.gravity` (m/s²): small moons (0.1) to 10 Earth g (centrifuge experiments).
pub const GRAVITY: (f64, f64) = (0.1, 100.0);
/// Grain and bed grain diameters (m): fine silt (10 µm, below which grains are carried in
/// suspension, not saltation) to boulders (0.5 m).
pub const DIAMETER: (f64, f64) = (1.0e-5, 0.5);
/// Grain density (kg/m³), upper bound: osmium (22 590) with margin. The lower bound is the
/// fluid density (the grain must sink).
pub const GRAIN_DENSITY_MAX: f64 = 2.5e4;
/// `flow.shear_velocity`, `flow.critical_shear_velocity` (m/s): 1e-7 (still water for
/// every grain in range, used to study settling) to 10 (far above any river, ~0.3).
pub const SHEAR_VELOCITY: (f64, f64) = (1.0e-7, 10.0);
/// `flow.depth` (m), upper bound: the deepest ocean trench (~1.1e4).
pub const DEPTH_MAX: f64 = 1.1e4;
/// `flow.flume_width` (m): a 1 mm channel to a 10 km wide river.
pub const FLUME_WIDTH: (f64, f64) = (1.0e-3, 1.0e4);
/// `flow.roughness_height` (m): the grain-size range with a factor 0.1 below and 20 above
/// (bedforms).
pub const ROUGHNESS_HEIGHT: (f64, f64) = (1.0e-6, 10.0);
/// `flow.mean_velocity` (m/s): 0.1 mm/s to 100 m/s.
pub const MEAN_VELOCITY: (f64, f64) = (1.0e-4, 100.0);
/// `flow.z0` (m), lower bound (the upper bound is the grain centre at take-off).
pub const Z0_MIN: f64 = 1.0e-9;
/// Release velocities `u`, `w` (m/s): ±100, ten times the fastest speeds of water
/// saltation (issue 18: speeds to 10 m/s).
pub const RELEASE_SPEED: f64 = 100.0;
/// Release bottom height, in D: 10⁴ D, far above any saltation height (SH/D < 10 in the
/// paper's data); with a water surface the grain's top must also be below it.
pub const RELEASE_HEIGHT_MAX: f64 = 1.0e4;
/// Largest time (s) a grain lives to: release time plus `duration`. A step of a grain at
/// time t keeps the resolution of t, ulp(t) ≈ 2.2e-16 t; at t = 10⁶ s that is 1.2e-10 s,
/// 1.2e-9 of a 0.1 s hop (C-3 hops last ~0.4 s), so event times keep about 1e-9 relative
/// precision over a hop. A 10⁶ s single-grain run (10⁶ hops, `tests/extremes.rs`) is at
/// the bound.
pub const TIME_MAX: f64 = 1.0e6;
/// Shortest `duration` (s): one window of the Zeno guard (1 µs, `ZenoGuard::default`);
/// below it not even one bed event can be resolved.
pub const DURATION_MIN: f64 = 1.0e-6;
/// Largest |x| of a release, in units of the grain's own D. A hop is at least about one D
/// long; at |x| = 10⁶ D the resolution of x, ulp(x) ≈ 2.2e-16 |x| = 2.2e-10 D, is below
/// 1e-9 of the shortest hop. (At x = 1e16 m every hop had `sl = 0`.)
pub const RELEASE_X_MAX_IN_D: f64 = 1.0e6;
/// Work bound: grains × duration (grain·s). A run held in memory (Python's `saltation.run`,
/// the library's `simulate_scene`) keeps every hop record (about 200 B each; C-3 makes 2.3
/// hops per grain-second, small grains more): 10⁶ grain·s is about 2.3·10⁶ C-3 records,
/// ~0.5 GB. (`saltation run` streams them to disk: since 18 Dec also without collisions.) The paper's scene (30 grains × 10 s = 300 grain·s) is
/// 3000 times below; a 10⁶ s single-grain run (10⁶ hops, `tests/extremes.rs`) is at it.
pub const GRAIN_SECONDS_MAX: f64 = 1.0e6;
/// Work bound for the fixed-step methods (rk4, verlet): grains × duration / dt steps (and
/// duration / dt per grain at most the solver's step budget, 10⁸). At
/// about 0.3 µs a step (one grain, RK4) 10⁹ steps are some minutes; the paper's scene at
/// the default dt = 1e-4 s needs 3·10⁶.
pub const FIXED_STEPS_MAX: f64 = 1.0e9;
/// Trajectory samples of a run (grains × duration / dt_out): 2·10⁷ samples are about 2 GB
/// of `trajectories.csv` (about 95 B a row). They are streamed to the file as the run goes
/// (docs/model.md §3.6), so the bound is on the output's size, not on memory (until trial
/// 11, 18 Dec, its message still said "~1 GB in memory", from when samples were held).
pub const TRAJECTORY_SAMPLES_MAX: f64 = 2.0e7;
/// Bytes of `trajectories.csv` per sample, measured (for the message of
/// [`TRAJECTORY_SAMPLES_MAX`]).
pub const TRAJECTORY_BYTES_PER_SAMPLE: f64 = 95.0;
/// Memory of the many-grain world per grain (bytes), measured: the dense strip of
/// `benches/world.rs` with 10⁵ grains for 10 s peaks at 286 MB (`/usr/bin/time`, 18 Dec
/// 2026: 2.9 kB a grain; 91 MB at 30 000 grains × 1 s), and the README gives about 3 kB.
/// Until trial 11 (18 Dec) 8.4 kB, measured on 13 Dec before the grains' memory was cut.
pub const WORLD_BYTES_PER_GRAIN: f64 = 3.0e3;
/// Largest memory estimate of a world with collisions (bytes): 1 GiB, about 3.6·10⁵
/// grains (10⁶ grains grew past 6 GB at the memory of 13 Dec).
pub const WORLD_BYTES_MAX: f64 = 1024.0 * 1024.0 * 1024.0;

// Ranges of the remaining fields (each used by its field's doc and by the validator).

/// `duration` (s): [[`DURATION_MIN`], [`TIME_MAX`]].
pub const DURATION: (f64, f64) = (DURATION_MIN, TIME_MAX);
/// `grains.density` (kg/m³): (0, [`GRAIN_DENSITY_MAX`]]; the validator also asks for more than
/// `fluid.density` (the grain must sink).
pub const GRAIN_DENSITY: (f64, f64) = (0.0, GRAIN_DENSITY_MAX);
/// `grains.count`, upper bound: 10⁶ grains (the work bound [`GRAIN_SECONDS_MAX`] at 1 s each).
pub const GRAINS_COUNT_MAX: usize = 1_000_000;
/// Release bottom heights, in D: [0, [`RELEASE_HEIGHT_MAX`]].
pub const RELEASE_HEIGHT: (f64, f64) = (0.0, RELEASE_HEIGHT_MAX);
/// Release times and `grains.release.interval` (s): [0, [`TIME_MAX`]].
pub const RELEASE_TIME: (f64, f64) = (0.0, TIME_MAX);
/// `grains.release.jitter`, in D: [0, 10] (more than a few D is no longer a jitter).
pub const RELEASE_JITTER: (f64, f64) = (0.0, 10.0);
/// `bed.crest_level`, in units of the bed grain diameter: [0, 1] (the crests are at most one
/// bed grain above the theoretical bed level).
pub const CREST_LEVEL_IN_D_BED: (f64, f64) = (0.0, 1.0);
/// `bed.restitution` e: [0, 1] (a rebound cannot gain energy).
pub const RESTITUTION: (f64, f64) = (0.0, 1.0);
/// `bed.friction` f: [0, 10] (measured values are below 1; a wide margin).
pub const FRICTION: (f64, f64) = (0.0, 10.0);
/// `bed.stop_apex_fraction`, in D: (0, 10]. Not 0: the stop rules are what end a sequence of
/// rebounds that converges, and with 0 a grain settled in a geometric bed's valley bounced for
/// ever at a fixed sub-microsecond period the Zeno guard does not catch (trial 5: 60 776 hops
/// in 0.05 s; `tests/trial5.rs`).
pub const STOP_APEX_FRACTION: (f64, f64) = (0.0, 10.0);
/// `bed.max_repeated_impacts`: [1, 1000] contact draws per impact (the first is always drawn).
pub const MAX_REPEATED_IMPACTS: (u32, u32) = (1, 1000);
/// `flow.depth` (m): (0, [`DEPTH_MAX`]]; the validator also asks for more than the crest level
/// plus the largest grain diameter.
pub const DEPTH: (f64, f64) = (0.0, DEPTH_MAX);
/// `flow.slope` S0: [0, 1] (a 45° bed; the flume of the paper has 0.005).
pub const SLOPE: (f64, f64) = (0.0, 1.0);
/// `flow.kappa` κ: [0.1, 1] (von Kármán's constant is 0.40–0.41).
pub const KAPPA: (f64, f64) = (0.1, 1.0);
/// `flow.z0` (m), upper bound: 1 m, a loose cap; the binding bound is the grain centre at
/// take-off (crest level + D/2).
pub const Z0_MAX: f64 = 1.0;
/// `flow.z0` (m): [[`Z0_MIN`], [`Z0_MAX`]].
pub const Z0: (f64, f64) = (Z0_MIN, Z0_MAX);
/// `forces.drag_coefficient` C_D: [1e-3, 100] (a sphere's C_D is 0.1–0.5 above Re ~ 10³;
/// margins both ways).
pub const DRAG_COEFFICIENT: (f64, f64) = (1.0e-3, 100.0);
/// `forces.lift_coefficient` C_L: [0, 10] (0.2 is the usual value; wide margin).
pub const LIFT_COEFFICIENT: (f64, f64) = (0.0, 10.0);
/// `forces.saffman_alpha` α_L: [0, 1000] (20 is the usual value; wide margin).
pub const SAFFMAN_ALPHA: (f64, f64) = (0.0, 1.0e3);
/// `forces.added_mass_coefficient` C_m: [0, 10] (0.5 for a sphere; 0 switches it off).
pub const ADDED_MASS_COEFFICIENT: (f64, f64) = (0.0, 10.0);
/// `collision.beta_mu_ln`: [−20, 20] (e^±20 ≈ 2·10^±9: beyond it β is 0 or infinite in
/// practice).
pub const BETA_MU_LN: (f64, f64) = (-20.0, 20.0);
/// `collision.beta_sigma_ln`: [1e-6, 10] (a lognormal needs σ > 0; e^10 ≈ 2·10⁴ spread is far
/// beyond the paper's 1.761).
pub const BETA_SIGMA_LN: (f64, f64) = (1.0e-6, 10.0);
/// `collision.beta_max`: [1e-6, 1e6].
pub const BETA_MAX: (f64, f64) = (1.0e-6, 1.0e6);
/// `collision.beta_constant`: [0, 100] (β > 1 adds kinetic energy; 100 is a wide margin).
pub const BETA_CONSTANT: (f64, f64) = (0.0, 100.0);
/// `collision.window_max` (s): [1e-6, 1] (one Zeno window to a few hops).
pub const WINDOW_MAX: (f64, f64) = (1.0e-6, 1.0);
/// `collision.check_interval` (s): [1e-6, 1] (fixed-step contact checks: from far finer than
/// any explicit scheme's step to a few hops).
pub const CHECK_INTERVAL: (f64, f64) = (1.0e-6, 1.0);
/// `collision.max_collisions`: [1, 10⁹] (10⁹ collisions take hours; a grain's contacts are
/// counted in 32 bits, which name each collision's random stream).
pub const MAX_COLLISIONS: (u64, u64) = (1, 1_000_000_000);
/// `integrator.rtol`: [1e-14, 0.1] (1e-14 ≈ 45 ulp; above 0.1 nothing is resolved).
pub const RTOL: (f64, f64) = (1.0e-14, 0.1);
/// `integrator.atol`: [1e-100, 1]: below ~1e-154 the scaled norms of Hairer's initial-step
/// heuristic overflow for a component that starts at 0.
pub const ATOL: (f64, f64) = (1.0e-100, 1.0);
/// `integrator.dt` (s): [1e-9, 0.1] (a 0.1 s step does not resolve a hop; also duration/dt
/// within the solver's step budget and [`FIXED_STEPS_MAX`]).
pub const DT: (f64, f64) = (1.0e-9, 0.1);
/// `output.dt_out` (s), lower bound: 1e-7 s (the upper bound is `duration`; also
/// [`TRAJECTORY_SAMPLES_MAX`]).
pub const DT_OUT_MIN: f64 = 1.0e-7;
