//! Scenes: a TOML file that says what to simulate and switches on only what it needs.
//!
//! [`SceneFile`] is the file as written (serde, unknown keys refused); [`SceneFile::validate`]
//! checks every field against its allowed range, refuses contradictory options, and builds the
//! [`Scene`] the simulation runs. All units SI. `saltation scene --template` prints a commented
//! default scene ([`TEMPLATE`]).

use serde::{Deserialize, Serialize};

use crate::collision::{BedGeometry, BedModel, BetaLaw, PairModel, ReboundLaw};
use crate::physics::{
    flume_shear_velocity, numbers, DragLaw, Fluid, ForceSet, Grain, LiftModel, LogLaw, Roughness,
};

/// What is wrong with a scene. Every variant names the field, the value and what is allowed.
///
/// Every message is one line of bounded length: a value is cut to [`MAX_ECHO_CHARS`]
/// characters and any other part to [`MAX_PART_CHARS`] (with "…"), so a 20 MB string value or
/// a parser error about a 10⁵-deep nesting does not flood the terminal.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneError {
    /// The TOML does not parse or does not fit the schema (includes unknown keys).
    #[error("scene does not parse: {}", clip(.0, MAX_PART_CHARS))]
    Parse(String),
    /// A field has a value outside its allowed range.
    #[error("scene field `{field}` = {}: {}", clip(.value, MAX_ECHO_CHARS), clip(.allowed, MAX_PART_CHARS))]
    Invalid {
        field: &'static str,
        value: String,
        allowed: String,
    },
    /// Options that cannot go together.
    #[error("scene fields {fields}: {}", clip(.reason, MAX_PART_CHARS))]
    Contradiction {
        fields: &'static str,
        reason: String,
    },
}

/// Longest echo of a value in an error message (characters).
pub const MAX_ECHO_CHARS: usize = 80;
/// Longest explanation (or parser message) in an error message (characters).
pub const MAX_PART_CHARS: usize = 400;

/// `s` cut to at most `max` characters (on a character boundary), with "…" when cut; line
/// breaks become spaces so the message stays one line.
pub fn clip(s: &str, max: usize) -> String {
    let mut out: String = s
        .chars()
        .take(max)
        .map(|c| if c == '\n' || c == '\r' { ' ' } else { c })
        .collect();
    if s.chars().nth(max).is_some() {
        out.push('…');
    }
    out
}

/// A number as a short string: plain in [1e-4, 1e15), else in exponent form (so 1e-300 is not
/// echoed as 300 zeros).
pub fn num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e15).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// How a value is echoed in an error message.
trait Echo {
    fn echo(&self) -> String;
}
impl Echo for f64 {
    fn echo(&self) -> String {
        num(*self)
    }
}
impl Echo for &str {
    fn echo(&self) -> String {
        clip(self, MAX_ECHO_CHARS)
    }
}
impl Echo for usize {
    fn echo(&self) -> String {
        self.to_string()
    }
}
impl Echo for u32 {
    fn echo(&self) -> String {
        self.to_string()
    }
}

fn invalid(field: &'static str, value: impl Echo, allowed: &str) -> SceneError {
    SceneError::Invalid {
        field,
        value: clip(&value.echo(), MAX_ECHO_CHARS),
        allowed: allowed.to_string(),
    }
}

fn in_range(field: &'static str, v: f64, lo: f64, hi: f64) -> Result<f64, SceneError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(v)
    } else {
        Err(invalid(
            field,
            v,
            &format!("must be in [{}, {}]", num(lo), num(hi)),
        ))
    }
}

/// `v` in the closed range `(lo, hi)`; a lower bound of 0 is exclusive (`> 0`).
fn range(field: &'static str, v: f64, (lo, hi): (f64, f64)) -> Result<f64, SceneError> {
    let ok = v.is_finite() && v <= hi && if lo == 0.0 { v > 0.0 } else { v >= lo };
    if ok {
        Ok(v)
    } else if lo == 0.0 {
        Err(invalid(field, v, &format!("must be in (0, {}]", num(hi))))
    } else {
        Err(invalid(
            field,
            v,
            &format!("must be in [{}, {}]", num(lo), num(hi)),
        ))
    }
}

/// A release velocity component within ±[`limits::RELEASE_SPEED`] m/s.
fn speed(field: &'static str, v: f64) -> Result<f64, SceneError> {
    let m = limits::RELEASE_SPEED;
    in_range(field, v, -m, m)
}

fn finite(field: &'static str, v: f64) -> Result<f64, SceneError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(field, v, "must be a finite number"))
    }
}

/// The documented ranges of the physical and numerical fields (SI units). Each bound says
/// where it comes from; a value outside is refused by [`SceneFile::validate`] with the field's
/// TOML path. The ranges are wide on purpose (the physics of the model holds over them); what
/// they exclude are values that make a derived number (z0, settling velocity, D*, θ, mass,
/// submerged weight) overflow, underflow to zero, or lose the precision of a step.
pub mod limits {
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
    /// Work bound: grains × duration (grain·s). Hop records are kept in memory (about 200 B
    /// each; C-3 makes 2.3 hops per grain-second, small grains more): 10⁶ grain·s is about
    /// 2.3·10⁶ C-3 records, ~0.5 GB. The paper's scene (30 grains × 10 s = 300 grain·s) is
    /// 3000 times below; a 10⁶ s single-grain run (10⁶ hops, `tests/extremes.rs`) is at it.
    pub const GRAIN_SECONDS_MAX: f64 = 1.0e6;
    /// Work bound for the fixed-step methods (rk4, verlet): grains × duration / dt steps (and
    /// duration / dt per grain at most the solver's step budget, 10⁸). At
    /// about 0.3 µs a step (one grain, RK4) 10⁹ steps are some minutes; the paper's scene at
    /// the default dt = 1e-4 s needs 3·10⁶.
    pub const FIXED_STEPS_MAX: f64 = 1.0e9;
    /// Trajectory samples kept in memory (grains × duration / dt_out): 2·10⁷ samples of 48 B
    /// are about 1 GB.
    pub const TRAJECTORY_SAMPLES_MAX: f64 = 2.0e7;
    /// Memory of the many-grain world per grain (bytes), measured: the paper scene with 999
    /// and 9999 grains for 0.05 s (`/usr/bin/time -v saltation run`, 13.6 MB and 89.4 MB
    /// maximum resident set) gives 8.4 kB a grain (each grain holds about three solver clones
    /// and its records).
    pub const WORLD_BYTES_PER_GRAIN: f64 = 8.4e3;
    /// Largest memory estimate of a world with collisions (bytes): 1 GiB, about 1.3·10⁵
    /// grains (10⁶ grains grew past 6 GB).
    pub const WORLD_BYTES_MAX: f64 = 1024.0 * 1024.0 * 1024.0;
}

/// The scene file as written.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Seed of all random streams (default 1).
    pub seed: Option<u64>,
    /// Simulated time per grain (s), counted from its release (default 10). Range
    /// [[`limits::DURATION_MIN`], [`limits::TIME_MAX`]] = [1e-6, 1e6] s (release time +
    /// duration ≤ 1e6 s: f64 time resolution); grains × duration ≤
    /// [`limits::GRAIN_SECONDS_MAX`] (work bound).
    pub duration: Option<f64>,
    #[serde(default)]
    pub fluid: FluidSection,
    #[serde(default)]
    pub flow: FlowSection,
    #[serde(default)]
    pub grains: GrainsSection,
    #[serde(default)]
    pub bed: BedSection,
    #[serde(default)]
    pub collision: CollisionSection,
    #[serde(default)]
    pub forces: ForcesSection,
    #[serde(default)]
    pub integrator: IntegratorSection,
    #[serde(default)]
    pub output: OutputSection,
}

/// `[fluid]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidSection {
    /// ρ (kg/m³), default 1000. Range [0.1, 2e4] ([`limits::FLUID_DENSITY`]: dilute gas to
    /// mercury).
    pub density: Option<f64>,
    /// ν (m²/s), default 1.0e-6. Range [1e-7, 1e-2] ([`limits::KINEMATIC_VISCOSITY`]: liquid
    /// metals to heavy oils).
    pub kinematic_viscosity: Option<f64>,
    /// g (m/s²), default 9.81. Range [0.1, 100] ([`limits::GRAVITY`]: small moons to 10 g).
    pub gravity: Option<f64>,
}

/// `[flow]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowSection {
    /// u* (m/s). If absent, computed from the flume: `√(g R_h S0)` with `flume_width`,
    /// `depth`, `slope`. Range [1e-7, 10] m/s ([`limits::SHEAR_VELOCITY`]: still water to far
    /// above any river).
    pub shear_velocity: Option<f64>,
    /// Flume width B (m), for u* from the flume geometry. Range [1e-3, 1e4] m
    /// ([`limits::FLUME_WIDTH`]).
    pub flume_width: Option<f64>,
    /// Flow depth H (m): free surface (velocity capped, grains reflected). Default: none.
    /// Range: above the crest level + the largest grain diameter, at most 1.1e4 m
    /// ([`limits::DEPTH_MAX`], the deepest ocean); every released grain's top must be below it.
    pub depth: Option<f64>,
    /// Bed slope S0 (default 0). Range [0, 1].
    pub slope: Option<f64>,
    /// κ (default 0.41). Range [0.1, 1] (von Kármán's constant is 0.40–0.41).
    pub kappa: Option<f64>,
    /// `rough` (z0 = k_s/30, default), `van_rijn`, `fitted` (to `mean_velocity`), `given` (`z0`).
    pub roughness: Option<String>,
    /// Roughness height k_s (m), default the bed grain diameter. Range [1e-6, 10] m
    /// ([`limits::ROUGHNESS_HEIGHT`]); the resulting z0 must lie below the grain centre at
    /// take-off.
    pub roughness_height: Option<f64>,
    /// Measured depth-averaged velocity (m/s), for `roughness = "fitted"`. Range [1e-4, 100]
    /// m/s ([`limits::MEAN_VELOCITY`]).
    pub mean_velocity: Option<f64>,
    /// z0 (m), for `roughness = "given"`. Range [1e-9 m ([`limits::Z0_MIN`]), crest level +
    /// D/2).
    pub z0: Option<f64>,
    /// Critical shear velocity u*c (m/s) for T*; default from van Rijn's Shields curve. Range
    /// [1e-7, 10] m/s ([`limits::SHEAR_VELOCITY`]).
    pub critical_shear_velocity: Option<f64>,
}

/// `[grains]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GrainsSection {
    /// D (m), default 0.006 (the paper's flume grains). Range [1e-5, 0.5] m
    /// ([`limits::DIAMETER`]: fine silt to boulders).
    pub diameter: Option<f64>,
    /// ρs (kg/m³), default 1080 (s = 1.08, Table 1). Range (fluid.density, 2.5e4]
    /// ([`limits::GRAIN_DENSITY_MAX`]: osmium with margin).
    pub density: Option<f64>,
    /// Number of grains (default 1). Grains do not see each other unless a collision model is
    /// selected. Range [1, 10⁶]; with a collision model the world's memory estimate
    /// (count × [`limits::WORLD_BYTES_PER_GRAIN`], measured) must stay below
    /// [`limits::WORLD_BYTES_MAX`] (1 GiB, about 1.3·10⁵ grains).
    pub count: Option<usize>,
    #[serde(default)]
    pub release: ReleaseSection,
}

/// `[grains.release]`.
///
/// - `schedule = "uniform"` (default): every grain starts at `x`, its bottom `height` (in D)
///   above the crests, velocity `(u, w)`; grain `i` is released at `i · interval`.
/// - `schedule = "paper"`: the paper's scene, batches of `heights.len()` grains (default
///   bottom heights 0.5, 2.0, 3.5 D) every `interval` (default 0.1 s); count default 30
///   (10 batches); `u = u_f(z)`, `w = 0`; a seeded jitter of ±`jitter`·D (default 0.1) in x.
/// - `schedule = "list"`: one `[[grains.release.grain]]` table per grain with `t`, `x`,
///   `height` (in D), optional `u`, `w`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReleaseSection {
    /// `uniform` (default), `paper` or `list`.
    pub schedule: Option<String>,
    /// Bottom heights of a batch, in D (schedule `paper`). Each as `height`; with a collision
    /// model, two heights of a batch at least 1 D apart (the grains must not overlap).
    pub heights: Option<Vec<f64>>,
    /// Jitter of x, in D (schedule `paper`). Range [0, 10].
    pub jitter: Option<f64>,
    /// The grains (schedule `list`).
    pub grain: Option<Vec<ReleaseEntry>>,
    /// Streamwise position (m), default 0. Range |x| ≤ 10⁶ D
    /// ([`limits::RELEASE_X_MAX_IN_D`]: f64 keeps 1e-9 of a hop).
    pub x: Option<f64>,
    /// Bottom height above the crest level, in grain diameters (default 0.5): the centre
    /// starts at Δ + D/2 + height·D. Range [0, 10⁴] ([`limits::RELEASE_HEIGHT_MAX`]); with a
    /// water surface the grain's top, Δ + D + height·D, must be below `flow.depth`.
    pub height: Option<f64>,
    /// Streamwise velocity (m/s); default the flow velocity at the grain centre. Range ±100
    /// m/s ([`limits::RELEASE_SPEED`]).
    pub u: Option<f64>,
    /// Vertical velocity (m/s), default 0. Range ±100 m/s ([`limits::RELEASE_SPEED`]).
    pub w: Option<f64>,
    /// Release interval between grains (s), default 0. Range [0, 1e6] s; the last release +
    /// duration ≤ 1e6 s ([`limits::TIME_MAX`]). With a collision model and grains at one
    /// place, 0 makes them overlap and is refused.
    pub interval: Option<f64>,
}

/// One grain of a `list` release.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReleaseEntry {
    /// Release time (s). Range [0, 1e6 s − duration] ([`limits::TIME_MAX`]).
    pub t: f64,
    /// Streamwise position (m). Range |x| ≤ 10⁶ D of this grain
    /// ([`limits::RELEASE_X_MAX_IN_D`]).
    pub x: f64,
    /// Bottom height above the crest level, in D; as `grains.release.height`. With a
    /// collision model, grains listed at one time must be at least (D_a + D_b)/2 apart.
    pub height: f64,
    /// Streamwise velocity (m/s); default the flow velocity at the centre. Range ±100 m/s.
    pub u: Option<f64>,
    /// Vertical velocity (m/s), default 0. Range ±100 m/s.
    pub w: Option<f64>,
    /// This grain's diameter (m); default `grains.diameter`. Range [1e-5, 0.5] m.
    pub diameter: Option<f64>,
    /// This grain's density (kg/m³); default `grains.density`. Range (fluid.density, 2.5e4].
    pub density: Option<f64>,
}

/// `[bed]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BedSection {
    /// `stochastic` (default) or `geometric`.
    pub model: Option<BedModel>,
    /// D_bed (m), default the grain diameter. Range [1e-5, 0.5] m ([`limits::DIAMETER`]).
    pub diameter: Option<f64>,
    /// Crest level Δ (m), default 0.2 D_bed. Range [0, D_bed].
    pub crest_level: Option<f64>,
    /// e, default 0.65. Range [0, 1] (a rebound cannot gain energy).
    pub restitution: Option<f64>,
    /// f, default 0.1. Range [0, 10].
    pub friction: Option<f64>,
    /// Stokes-number damping of e, default false.
    pub stokes_damping: Option<bool>,
    /// A rebound whose predicted apex is below this fraction of D means the grain stopped
    /// (default 0.01).
    pub stop_apex_fraction: Option<f64>,
    /// Stochastic bed: contact draws per impact, the first included (default 10): a rebound
    /// still pointing into the bed meets the next bed grain, so at most 9 repeated impacts
    /// follow the first before the grain counts as stopped. Unused on the geometric bed,
    /// where every contact is a located event.
    pub max_repeated_impacts: Option<u32>,
    /// `relaunch` (default: (u, w) = (2u*, 2u*) from the crest, van Rijn 1984) or `rest`.
    pub on_stop: Option<OnStop>,
}

/// What a grain that stopped does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OnStop {
    /// Relaunched with `(u, w) = (2u*, 2u*)` from the crest level (counted).
    Relaunch,
    /// Rests on the bed for the rest of the run.
    Rest,
}

/// `[collision]` (grain–grain).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CollisionSection {
    /// `none` (default), `paper` (Eqs. 11–14, random Φ) or `geometric` (line of centres).
    pub model: Option<String>,
    /// `lognormal` (default) or `constant`.
    pub beta: Option<String>,
    /// μ of ln β (default −0.354, Eq. 10).
    pub beta_mu_ln: Option<f64>,
    /// σ of ln β (default 1.761, Eq. 10).
    pub beta_sigma_ln: Option<f64>,
    /// Upper bound of β (default none). Range [1e-6, 1e6].
    pub beta_max: Option<f64>,
    /// β for `beta = "constant"`. Range [0, 100].
    pub beta_constant: Option<f64>,
    /// Longest synchronisation window (s), default 5e-3. Range [1e-6, 1] s.
    pub window_max: Option<f64>,
}

/// `[forces]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForcesSection {
    /// `clift_gauvin` (default), `schiller_naumann`, `constant`.
    pub drag: Option<String>,
    /// C_D for `drag = "constant"`.
    pub drag_coefficient: Option<f64>,
    /// `wiberg_smith` (default), `saffman`, `none`.
    pub lift: Option<String>,
    /// C_L for `wiberg_smith` (default 0.2).
    pub lift_coefficient: Option<f64>,
    /// α_L for `saffman` (default 20).
    pub saffman_alpha: Option<f64>,
    /// C_m (default 0.5; 0 switches added mass off).
    pub added_mass_coefficient: Option<f64>,
}

/// `[integrator]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorSection {
    /// `dopri5` (default), `rk4`, `verlet`.
    pub method: Option<String>,
    /// Fixed step (s) for rk4/verlet, default 1e-4. Range [1e-9, 0.1] s, and duration/dt ≤
    /// 10⁸ steps per grain (the solver's step budget), grains × duration/dt ≤
    /// [`limits::FIXED_STEPS_MAX`] = 10⁹ steps in all (work bound).
    pub dt: Option<f64>,
    /// rtol for dopri5, default 1e-6. Range [1e-14, 0.1] (1e-14 ≈ 45 ulp).
    pub rtol: Option<f64>,
    /// atol for dopri5, default rtol·1e-3. Range [1e-100, 1]: below ~1e-154 the scaled norms
    /// of Hairer's initial-step heuristic overflow for a component that starts at 0.
    pub atol: Option<f64>,
    /// verlet only: how the implicit velocity half kick is solved, `fixed_point` (default) or
    /// `newton` (stable for stiff drag, e.g. tiny grains, at any dt).
    pub implicit: Option<String>,
}

/// `[output]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Write `trajectories.csv` (default false).
    pub trajectories: Option<bool>,
    /// Sampling interval of the trajectories (s), default 1e-3. Range [1e-7 s, duration], and
    /// grains × duration / dt_out ≤ [`limits::TRAJECTORY_SAMPLES_MAX`] = 2·10⁷ samples.
    pub dt_out: Option<f64>,
}

/// A validated integrator choice: the crate-wide [`Method`](crate::integrators::Method).
pub use crate::integrators::Method as IntegratorChoice;

/// Where and when one grain is released.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Release {
    /// Release time (s).
    pub t: f64,
    /// Streamwise position (m).
    pub x: f64,
    /// Bottom height above the crests, in D.
    pub height: f64,
    /// Streamwise velocity (m/s); `None`: the flow velocity at the centre.
    pub u: Option<f64>,
    /// Vertical velocity (m/s).
    pub w: f64,
    /// This grain, if it differs from the scene's `grains` (list schedule only).
    #[serde(skip)]
    pub grain: Option<Grain>,
}

/// The grain–grain collision model as validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CollisionConfig {
    /// How the normal is chosen.
    pub model: PairModel,
    /// The law of β.
    pub beta: BetaLaw,
    /// Longest synchronisation window (s).
    pub window_max: f64,
}

/// The bed as validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BedConfig {
    /// Which model.
    pub model: BedModel,
    /// Geometry.
    pub geometry: BedGeometry,
    /// Rebound law.
    pub rebound: ReboundLaw,
    /// Stop threshold on the predicted apex, in D.
    pub stop_apex_fraction: f64,
    /// Contact draws per impact on the stochastic bed, the first included.
    pub max_repeated_impacts: u32,
    /// What a stopped grain does.
    pub on_stop: OnStop,
}

/// A validated scene: everything the simulation needs, defaults filled in.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// The file it came from, with defaults filled in (echoed in `summary.json`).
    pub file: SceneFile,
    /// Seed.
    pub seed: u64,
    /// Simulated time per grain (s).
    pub duration: f64,
    /// Fluid.
    pub fluid: Fluid,
    /// Grain.
    pub grain: Grain,
    /// Number of grains.
    pub count: usize,
    /// Release of each grain (jitter not yet applied: see [`crate::sim::release_state`]).
    pub releases: Vec<Release>,
    /// Seeded jitter of the release x, in D (paper schedule).
    pub release_jitter: f64,
    /// Grain–grain collisions (`None`: grains do not see each other).
    pub collision: Option<CollisionConfig>,
    /// Flow profile.
    pub flow: LogLaw,
    /// Bed slope.
    pub slope: f64,
    /// Critical shear velocity (m/s) and where it came from.
    pub critical_shear_velocity: f64,
    /// `"scene"` or `"van_rijn_1984"`.
    pub critical_shear_velocity_source: &'static str,
    /// Forces.
    pub forces: ForceSet,
    /// Bed.
    pub bed: BedConfig,
    /// Integrator.
    pub integrator: IntegratorChoice,
    /// Trajectory sampling interval, if trajectories are written.
    pub trajectories_dt: Option<f64>,
}

impl SceneFile {
    /// Parses TOML text.
    pub fn parse(text: &str) -> Result<Self, SceneError> {
        toml::from_str(text).map_err(|e| {
            // Cut before flattening: a parser message can quote the whole offending input.
            let msg = e.to_string();
            let head: String = msg.trim().chars().take(4 * MAX_PART_CHARS).collect();
            SceneError::Parse(clip(&head.replace('\n', " "), MAX_PART_CHARS))
        })
    }

    /// Checks every field and builds the scene.
    pub fn validate(&self) -> Result<Scene, SceneError> {
        let seed = self.seed.unwrap_or(1);
        let duration = range(
            "duration",
            self.duration.unwrap_or(10.0),
            (limits::DURATION_MIN, limits::TIME_MAX),
        )?;

        let f = &self.fluid;
        let fluid = Fluid {
            density: range(
                "fluid.density",
                f.density.unwrap_or(1000.0),
                limits::FLUID_DENSITY,
            )?,
            kinematic_viscosity: range(
                "fluid.kinematic_viscosity",
                f.kinematic_viscosity.unwrap_or(1.0e-6),
                limits::KINEMATIC_VISCOSITY,
            )?,
            gravity: range("fluid.gravity", f.gravity.unwrap_or(9.81), limits::GRAVITY)?,
        };

        let g = &self.grains;
        let diameter = range(
            "grains.diameter",
            g.diameter.unwrap_or(0.006),
            limits::DIAMETER,
        )?;
        let density = range(
            "grains.density",
            g.density.unwrap_or(1080.0),
            (0.0, limits::GRAIN_DENSITY_MAX),
        )?;
        if density <= fluid.density {
            return Err(invalid(
                "grains.density",
                density,
                &format!(
                    "must exceed fluid.density = {} (specific gravity s > 1): a grain that does not sink does not saltate",
                    fluid.density
                ),
            ));
        }
        let grain = Grain { diameter, density };
        let r = &g.release;
        let schedule = r.schedule.as_deref().unwrap_or("uniform");
        let only = |present: bool, field: &'static str, sched: &str| -> Result<(), SceneError> {
            if present {
                Err(SceneError::Contradiction {
                    fields: field,
                    reason: format!("used only with schedule = \"{sched}\" (got \"{schedule}\")"),
                })
            } else {
                Ok(())
            }
        };
        let (releases, release_jitter) = match schedule {
            "uniform" | "paper" => {
                only(
                    r.grain.is_some(),
                    "grains.release.grain, grains.release.schedule",
                    "list",
                )?;
                let paper = schedule == "paper";
                if !paper {
                    only(
                        r.heights.is_some(),
                        "grains.release.heights, grains.release.schedule",
                        "paper",
                    )?;
                    only(
                        r.jitter.is_some(),
                        "grains.release.jitter, grains.release.schedule",
                        "paper",
                    )?;
                }
                let heights = match (&r.heights, paper) {
                    (Some(h), _) => h.clone(),
                    (None, true) => vec![0.5, 2.0, 3.5],
                    (None, false) => vec![r.height.unwrap_or(0.5)],
                };
                if heights.is_empty() {
                    return Err(invalid(
                        "grains.release.heights",
                        "[]",
                        "needs at least one height",
                    ));
                }
                let height_field = if r.heights.is_some() {
                    "grains.release.heights"
                } else {
                    "grains.release.height"
                };
                for h in &heights {
                    in_range(height_field, *h, 0.0, limits::RELEASE_HEIGHT_MAX)?;
                }
                if paper && r.height.is_some() {
                    return Err(SceneError::Contradiction {
                        fields: "grains.release.height, grains.release.schedule",
                        reason: "the paper schedule takes `heights` (one per grain of a batch)"
                            .into(),
                    });
                }
                let count = g
                    .count
                    .unwrap_or(if paper { 10 * heights.len() } else { 1 });
                if count == 0 || count > 1_000_000 {
                    return Err(invalid("grains.count", count, "must be in [1, 1000000]"));
                }
                if paper && !count.is_multiple_of(heights.len()) {
                    return Err(invalid(
                        "grains.count",
                        count,
                        &format!(
                            "must be a multiple of the batch size {} (schedule \"paper\")",
                            heights.len()
                        ),
                    ));
                }
                let interval = in_range(
                    "grains.release.interval",
                    r.interval.unwrap_or(if paper { 0.1 } else { 0.0 }),
                    0.0,
                    limits::TIME_MAX,
                )?;
                let x = finite("grains.release.x", r.x.unwrap_or(0.0))?;
                let u = r.u.map(|u| speed("grains.release.u", u)).transpose()?;
                let w = speed("grains.release.w", r.w.unwrap_or(0.0))?;
                if paper && (r.u.is_some() || r.w.is_some()) {
                    return Err(SceneError::Contradiction {
                        fields: "grains.release.u/w, grains.release.schedule",
                        reason: "the paper schedule releases with u = u_f(z), w = 0".into(),
                    });
                }
                let per = if paper { heights.len() } else { 1 };
                let releases = (0..count)
                    .map(|i| Release {
                        t: (i / per) as f64 * interval,
                        x,
                        height: heights[i % heights.len()],
                        u,
                        w,
                        grain: None,
                    })
                    .collect();
                let jitter = if paper {
                    in_range("grains.release.jitter", r.jitter.unwrap_or(0.1), 0.0, 10.0)?
                } else {
                    0.0
                };
                (releases, jitter)
            }
            "list" => {
                for (present, field) in [
                    (r.x.is_some(), "grains.release.x"),
                    (r.height.is_some(), "grains.release.height"),
                    (r.u.is_some(), "grains.release.u"),
                    (r.w.is_some(), "grains.release.w"),
                    (r.interval.is_some(), "grains.release.interval"),
                    (r.heights.is_some(), "grains.release.heights"),
                    (r.jitter.is_some(), "grains.release.jitter"),
                ] {
                    if present {
                        return Err(SceneError::Contradiction {
                            fields: "grains.release.*, grains.release.schedule",
                            reason: format!("{field} does not apply to schedule = \"list\": give each grain in [[grains.release.grain]]"),
                        });
                    }
                }
                let list = r.grain.as_ref().filter(|l| !l.is_empty()).ok_or(
                    SceneError::Contradiction {
                        fields: "grains.release.grain, grains.release.schedule",
                        reason: "schedule = \"list\" needs at least one [[grains.release.grain]]"
                            .into(),
                    },
                )?;
                if let Some(c) = g.count {
                    if c != list.len() {
                        return Err(invalid(
                            "grains.count",
                            c,
                            &format!(
                                "must equal the {} listed grains (or be left out)",
                                list.len()
                            ),
                        ));
                    }
                }
                let mut releases = Vec::with_capacity(list.len());
                for e in list {
                    let own = if e.diameter.is_some() || e.density.is_some() {
                        let d = range(
                            "grains.release.grain.diameter",
                            e.diameter.unwrap_or(diameter),
                            limits::DIAMETER,
                        )?;
                        let rho = range(
                            "grains.release.grain.density",
                            e.density.unwrap_or(density),
                            (0.0, limits::GRAIN_DENSITY_MAX),
                        )?;
                        if rho <= fluid.density {
                            return Err(invalid(
                                "grains.release.grain.density",
                                rho,
                                &format!("must exceed fluid.density = {} (s > 1)", fluid.density),
                            ));
                        }
                        Some(Grain {
                            diameter: d,
                            density: rho,
                        })
                    } else {
                        None
                    };
                    releases.push(Release {
                        t: in_range("grains.release.grain.t", e.t, 0.0, limits::TIME_MAX)?,
                        x: finite("grains.release.grain.x", e.x)?,
                        height: in_range(
                            "grains.release.grain.height",
                            e.height,
                            0.0,
                            limits::RELEASE_HEIGHT_MAX,
                        )?,
                        u: e.u
                            .map(|u| speed("grains.release.grain.u", u))
                            .transpose()?,
                        w: speed("grains.release.grain.w", e.w.unwrap_or(0.0))?,
                        grain: own,
                    });
                }
                (releases, 0.0)
            }
            other => {
                return Err(invalid(
                    "grains.release.schedule",
                    other,
                    "must be one of uniform, paper, list",
                ))
            }
        };
        let count = releases.len();

        // Bed geometry first: the roughness height defaults to the bed grain size.
        let b = &self.bed;
        let d_bed = range(
            "bed.diameter",
            b.diameter.unwrap_or(diameter),
            limits::DIAMETER,
        )?;
        let crest = in_range(
            "bed.crest_level",
            b.crest_level.unwrap_or(0.2 * d_bed),
            0.0,
            d_bed,
        )?;
        let geometry = BedGeometry {
            diameter: d_bed,
            crest_level: crest,
        };

        let fl = &self.flow;
        let slope = in_range("flow.slope", fl.slope.unwrap_or(0.0), 0.0, 1.0)?;
        let kappa = in_range("flow.kappa", fl.kappa.unwrap_or(0.41), 0.1, 1.0)?;
        let depth = fl
            .depth
            .map(|h| range("flow.depth", h, (0.0, limits::DEPTH_MAX)))
            .transpose()?;
        if let Some(h) = depth {
            let d_max = releases
                .iter()
                .filter_map(|r| r.grain.map(|g| g.diameter))
                .fold(diameter, f64::max);
            let needed = geometry.takeoff_height(d_max) + 0.5 * d_max;
            if h <= needed {
                return Err(invalid(
                    "flow.depth",
                    h,
                    &format!("must exceed the crest level plus one grain diameter ({needed} m)"),
                ));
            }
        }
        let shear_velocity = match (fl.shear_velocity, fl.flume_width) {
            (Some(u), _) => range("flow.shear_velocity", u, limits::SHEAR_VELOCITY)?,
            (None, Some(b)) => {
                let b = range("flow.flume_width", b, limits::FLUME_WIDTH)?;
                let h = depth.ok_or(SceneError::Contradiction {
                    fields: "flow.flume_width, flow.depth",
                    reason: "u* from the flume geometry needs the depth too".into(),
                })?;
                if slope <= 0.0 {
                    return Err(invalid(
                        "flow.slope",
                        slope,
                        "must be > 0 when u* comes from the flume geometry",
                    ));
                }
                flume_shear_velocity(fluid.gravity, b, h, slope)
            }
            (None, None) => {
                return Err(SceneError::Contradiction {
                    fields: "flow.shear_velocity, flow.flume_width",
                    reason: "give the shear velocity, or the flume width with depth and slope"
                        .into(),
                })
            }
        };
        let ks = range(
            "flow.roughness_height",
            fl.roughness_height.unwrap_or(d_bed),
            limits::ROUGHNESS_HEIGHT,
        )?;
        let roughness_name = fl.roughness.as_deref().unwrap_or("rough");
        let roughness = match roughness_name {
            "rough" => Roughness::Rough,
            "van_rijn" => Roughness::VanRijn,
            "fitted" => Roughness::FittedToMeanVelocity(range(
                "flow.mean_velocity",
                fl.mean_velocity.ok_or(SceneError::Contradiction {
                    fields: "flow.roughness, flow.mean_velocity",
                    reason: "roughness = \"fitted\" needs mean_velocity".into(),
                })?,
                limits::MEAN_VELOCITY,
            )?),
            "given" => Roughness::Given(range(
                "flow.z0",
                fl.z0.ok_or(SceneError::Contradiction {
                    fields: "flow.roughness, flow.z0",
                    reason: "roughness = \"given\" needs z0".into(),
                })?,
                (limits::Z0_MIN, 1.0),
            )?),
            other => {
                return Err(invalid(
                    "flow.roughness",
                    other,
                    "must be one of rough, van_rijn, fitted, given",
                ))
            }
        };
        if fl.z0.is_some() && roughness_name != "given" {
            return Err(SceneError::Contradiction {
                fields: "flow.z0, flow.roughness",
                reason: format!(
                    "z0 is used only with roughness = \"given\" (got \"{roughness_name}\")"
                ),
            });
        }
        if fl.mean_velocity.is_some() && roughness_name != "fitted" && fl.roughness.is_some() {
            return Err(SceneError::Contradiction {
                fields: "flow.mean_velocity, flow.roughness",
                reason: format!(
                    "mean_velocity is used only with roughness = \"fitted\" (got \"{roughness_name}\")"
                ),
            });
        }
        let flow = LogLaw::with_roughness(
            shear_velocity,
            kappa,
            roughness,
            ks,
            fluid.kinematic_viscosity,
            depth,
        )
        .map_err(|e| {
            invalid(
                "flow.mean_velocity",
                fl.mean_velocity.unwrap_or(f64::NAN),
                &e.to_string(),
            )
        })?;
        if flow.z0 >= crest + 0.5 * diameter {
            return Err(invalid(
                "flow.z0",
                flow.z0,
                "must lie below the grain centre at take-off (crest level + D/2)",
            ));
        }
        let (critical_shear_velocity, critical_shear_velocity_source) =
            match fl.critical_shear_velocity {
                Some(u) => (
                    range("flow.critical_shear_velocity", u, limits::SHEAR_VELOCITY)?,
                    "scene",
                ),
                None => {
                    let ds = numbers::d_star(&grain, &fluid);
                    let tc = numbers::critical_shields_van_rijn(ds);
                    (
                        numbers::critical_shear_velocity(&grain, &fluid, tc),
                        "van_rijn_1984",
                    )
                }
            };

        let fo = &self.forces;
        let drag = match fo.drag.as_deref().unwrap_or("clift_gauvin") {
            "clift_gauvin" => DragLaw::CliftGauvin,
            "schiller_naumann" => DragLaw::SchillerNaumann,
            "constant" => DragLaw::Constant(in_range(
                "forces.drag_coefficient",
                fo.drag_coefficient.ok_or(SceneError::Contradiction {
                    fields: "forces.drag, forces.drag_coefficient",
                    reason: "drag = \"constant\" needs drag_coefficient".into(),
                })?,
                1e-3,
                100.0,
            )?),
            other => {
                return Err(invalid(
                    "forces.drag",
                    other,
                    "must be one of clift_gauvin, schiller_naumann, constant",
                ))
            }
        };
        if fo.drag_coefficient.is_some() && !matches!(drag, DragLaw::Constant(_)) {
            return Err(SceneError::Contradiction {
                fields: "forces.drag_coefficient, forces.drag",
                reason: "drag_coefficient is used only with drag = \"constant\"".into(),
            });
        }
        let lift_name = fo.lift.as_deref().unwrap_or("wiberg_smith");
        let lift = match lift_name {
            "wiberg_smith" => LiftModel::WibergSmith {
                coefficient: in_range(
                    "forces.lift_coefficient",
                    fo.lift_coefficient.unwrap_or(0.2),
                    0.0,
                    10.0,
                )?,
            },
            "saffman" => LiftModel::Saffman {
                alpha: in_range(
                    "forces.saffman_alpha",
                    fo.saffman_alpha.unwrap_or(20.0),
                    0.0,
                    1e3,
                )?,
            },
            "none" => LiftModel::None,
            other => {
                return Err(invalid(
                    "forces.lift",
                    other,
                    "must be one of wiberg_smith, saffman, none",
                ))
            }
        };
        if fo.lift_coefficient.is_some() && lift_name != "wiberg_smith" {
            return Err(SceneError::Contradiction {
                fields: "forces.lift_coefficient, forces.lift",
                reason: format!("lift_coefficient is used only with lift = \"wiberg_smith\" (got \"{lift_name}\")"),
            });
        }
        if fo.saffman_alpha.is_some() && lift_name != "saffman" {
            return Err(SceneError::Contradiction {
                fields: "forces.saffman_alpha, forces.lift",
                reason: format!(
                    "saffman_alpha is used only with lift = \"saffman\" (got \"{lift_name}\")"
                ),
            });
        }
        let forces = ForceSet {
            drag,
            lift,
            added_mass_coefficient: in_range(
                "forces.added_mass_coefficient",
                fo.added_mass_coefficient.unwrap_or(0.5),
                0.0,
                10.0,
            )?,
        };

        let bed = BedConfig {
            model: b.model.unwrap_or(BedModel::Stochastic),
            geometry,
            rebound: ReboundLaw {
                restitution: in_range("bed.restitution", b.restitution.unwrap_or(0.65), 0.0, 1.0)?,
                friction: in_range("bed.friction", b.friction.unwrap_or(0.1), 0.0, 10.0)?,
                stokes_damping: b.stokes_damping.unwrap_or(false),
            },
            stop_apex_fraction: in_range(
                "bed.stop_apex_fraction",
                b.stop_apex_fraction.unwrap_or(0.01),
                0.0,
                10.0,
            )?,
            max_repeated_impacts: {
                let m = b.max_repeated_impacts.unwrap_or(10);
                if !(1..=1000).contains(&m) {
                    return Err(invalid(
                        "bed.max_repeated_impacts",
                        m,
                        "must be in [1, 1000]",
                    ));
                }
                m
            },
            on_stop: b.on_stop.unwrap_or(OnStop::Relaunch),
        };

        let c = &self.collision;
        let collision = match c.model.as_deref().unwrap_or("none") {
            "none" => {
                if c.beta.is_some()
                    || c.beta_mu_ln.is_some()
                    || c.beta_sigma_ln.is_some()
                    || c.beta_max.is_some()
                    || c.beta_constant.is_some()
                    || c.window_max.is_some()
                {
                    return Err(SceneError::Contradiction {
                        fields: "collision.*, collision.model",
                        reason: "collision options need model = \"paper\" or \"geometric\"".into(),
                    });
                }
                None
            }
            m @ ("paper" | "geometric") => {
                let model = if m == "paper" {
                    PairModel::Paper
                } else {
                    PairModel::Geometric
                };
                let beta = match c.beta.as_deref().unwrap_or("lognormal") {
                    "lognormal" => {
                        if c.beta_constant.is_some() {
                            return Err(SceneError::Contradiction {
                                fields: "collision.beta_constant, collision.beta",
                                reason: "beta_constant is used only with beta = \"constant\""
                                    .into(),
                            });
                        }
                        BetaLaw::LogNormal {
                            mu_ln: in_range(
                                "collision.beta_mu_ln",
                                c.beta_mu_ln.unwrap_or(crate::collision::pair::PAPER_MU_LN),
                                -20.0,
                                20.0,
                            )?,
                            sigma_ln: in_range(
                                "collision.beta_sigma_ln",
                                c.beta_sigma_ln
                                    .unwrap_or(crate::collision::pair::PAPER_SIGMA_LN),
                                1e-6,
                                10.0,
                            )?,
                            max: match c.beta_max {
                                Some(b) => in_range("collision.beta_max", b, 1e-6, 1e6)?,
                                None => f64::INFINITY,
                            },
                        }
                    }
                    "constant" => {
                        if c.beta_mu_ln.is_some()
                            || c.beta_sigma_ln.is_some()
                            || c.beta_max.is_some()
                        {
                            return Err(SceneError::Contradiction {
                                fields:
                                    "collision.beta_mu_ln/beta_sigma_ln/beta_max, collision.beta",
                                reason: "lognormal parameters do not apply to beta = \"constant\""
                                    .into(),
                            });
                        }
                        BetaLaw::Constant(in_range(
                            "collision.beta_constant",
                            c.beta_constant.ok_or(SceneError::Contradiction {
                                fields: "collision.beta, collision.beta_constant",
                                reason: "beta = \"constant\" needs beta_constant".into(),
                            })?,
                            0.0,
                            100.0,
                        )?)
                    }
                    other => {
                        return Err(invalid(
                            "collision.beta",
                            other,
                            "must be one of lognormal, constant",
                        ))
                    }
                };
                Some(CollisionConfig {
                    model,
                    beta,
                    window_max: in_range(
                        "collision.window_max",
                        c.window_max.unwrap_or(5e-3),
                        1e-6,
                        1.0,
                    )?,
                })
            }
            other => {
                return Err(invalid(
                    "collision.model",
                    other,
                    "must be one of none, paper, geometric",
                ))
            }
        };

        let it = &self.integrator;
        let integrator = match it.method.as_deref().unwrap_or("dopri5") {
            "dopri5" | "rk4" if it.implicit.is_some() => {
                return Err(SceneError::Contradiction {
                    fields: "integrator.implicit, integrator.method",
                    reason: "implicit applies to verlet only".into(),
                })
            }
            "dopri5" => {
                if it.dt.is_some() {
                    return Err(SceneError::Contradiction {
                        fields: "integrator.dt, integrator.method",
                        reason: "dopri5 is adaptive: give rtol/atol, not dt".into(),
                    });
                }
                let rtol = in_range("integrator.rtol", it.rtol.unwrap_or(1e-6), 1e-14, 0.1)?;
                let atol = in_range(
                    "integrator.atol",
                    it.atol.unwrap_or(rtol * 1e-3),
                    1e-100,
                    1.0,
                )?;
                IntegratorChoice::Dopri5 { rtol, atol }
            }
            m @ ("rk4" | "verlet") => {
                if it.rtol.is_some() || it.atol.is_some() {
                    return Err(SceneError::Contradiction {
                        fields: "integrator.rtol/atol, integrator.method",
                        reason: format!("{m} has a fixed step: give dt, not rtol/atol"),
                    });
                }
                let dt = in_range("integrator.dt", it.dt.unwrap_or(1e-4), 1e-9, 0.1)?;
                if m == "rk4" {
                    IntegratorChoice::Rk4 { dt }
                } else {
                    let newton = match it.implicit.as_deref().unwrap_or("fixed_point") {
                        "fixed_point" => false,
                        "newton" => true,
                        other => {
                            return Err(invalid(
                                "integrator.implicit",
                                other,
                                "must be one of fixed_point, newton",
                            ))
                        }
                    };
                    IntegratorChoice::Verlet { dt, newton }
                }
            }
            other => {
                return Err(invalid(
                    "integrator.method",
                    other,
                    "must be one of dopri5, rk4, verlet",
                ))
            }
        };

        let o = &self.output;
        let trajectories_dt = if o.trajectories.unwrap_or(false) {
            Some(in_range(
                "output.dt_out",
                o.dt_out.unwrap_or(1e-3),
                1e-7,
                duration,
            )?)
        } else {
            if o.dt_out.is_some() {
                return Err(SceneError::Contradiction {
                    fields: "output.dt_out, output.trajectories",
                    reason: "dt_out is used only with trajectories = true".into(),
                });
            }
            None
        };

        let scene = Scene {
            file: self.clone(),
            seed,
            duration,
            fluid,
            grain,
            count,
            releases,
            release_jitter,
            collision,
            flow,
            slope,
            critical_shear_velocity,
            critical_shear_velocity_source,
            forces,
            bed,
            integrator,
            trajectories_dt,
        };
        let fields = ReleaseFields::of(schedule);
        check_releases(&scene, fields)?;
        check_derived(&scene)?;
        check_work(&scene)?;
        Ok(scene)
    }
}

/// The TOML paths of a release's fields under its schedule.
#[derive(Clone, Copy)]
struct ReleaseFields {
    t: &'static str,
    x: &'static str,
    height: &'static str,
    list: bool,
}

impl ReleaseFields {
    fn of(schedule: &str) -> Self {
        match schedule {
            "list" => Self {
                t: "grains.release.grain.t",
                x: "grains.release.grain.x",
                height: "grains.release.grain.height",
                list: true,
            },
            "paper" => Self {
                t: "grains.release.interval",
                x: "grains.release.x",
                height: "grains.release.heights",
                list: false,
            },
            _ => Self {
                t: "grains.release.interval",
                x: "grains.release.x",
                height: "grains.release.height",
                list: false,
            },
        }
    }
}

/// Where each grain starts: its top below the water surface, |x| and the time it lives to
/// within [`limits`], and, with a collision model, no two grains released at the same time
/// overlapping (centre distance below the contact distance (D_a + D_b)/2). Grains released at
/// different times are not compared: the earlier one has moved on.
fn check_releases(scene: &Scene, f: ReleaseFields) -> Result<(), SceneError> {
    let geometry = scene.bed.geometry;
    let which = |i: usize| {
        if f.list {
            format!("grain {i}: ")
        } else {
            String::new()
        }
    };
    for (i, r) in scene.releases.iter().enumerate() {
        let d = scene.grain_of(i).diameter;
        if let Some(h) = scene.flow.depth {
            // Centre at Δ + D/2 + height·D (`sim::release_state`), top D/2 above it.
            let top = geometry.takeoff_height(d) + r.height * d + 0.5 * d;
            if !(top < h) {
                let max = (h - geometry.takeoff_height(d) - 0.5 * d) / d;
                return Err(invalid(
                    f.height,
                    r.height,
                    &format!(
                        "{}the grain's top (crest level + D + height·D = {top:.6} m) must be below the water surface (flow.depth = {h} m): height < {max:.6} (in D = {d} m)",
                        which(i)
                    ),
                ));
            }
        }
        let x_max = limits::RELEASE_X_MAX_IN_D * d;
        if !(r.x.abs() <= x_max) {
            return Err(invalid(
                f.x,
                r.x,
                &format!(
                    "{}|x| must be <= {x_max:e} m (10⁶ D: beyond it f64 loses 1e-9 of a hop)",
                    which(i)
                ),
            ));
        }
        if !(r.t + scene.duration <= limits::TIME_MAX) {
            let value = if f.list {
                r.t
            } else {
                scene.file.grains.release.interval.unwrap_or(f64::NAN)
            };
            return Err(invalid(
                f.t,
                value,
                &format!(
                    "grain {i} is released at {} s; release time + duration ({} s) must be <= {:e} s (beyond it f64 time loses 1e-9 of a hop)",
                    r.t,
                    scene.duration,
                    limits::TIME_MAX
                ),
            ));
        }
    }
    if scene.collision.is_some() && scene.count > 1 {
        check_overlaps(scene, f)?;
    }
    Ok(())
}

/// Grains released at the same time must not overlap. Sorted by (t, x), each grain is compared
/// with the later ones of its time whose x is within the largest contact distance.
fn check_overlaps(scene: &Scene, f: ReleaseFields) -> Result<(), SceneError> {
    let n = scene.count;
    let centre = |i: usize| {
        let r = &scene.releases[i];
        let d = scene.grain_of(i).diameter;
        (r.x, scene.bed.geometry.takeoff_height(d) + r.height * d, d)
    };
    let d_max = (0..n)
        .map(|i| scene.grain_of(i).diameter)
        .fold(0.0, f64::max);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        let (ra, rb) = (&scene.releases[a], &scene.releases[b]);
        ra.t.total_cmp(&rb.t).then(ra.x.total_cmp(&rb.x))
    });
    for (k, &a) in order.iter().enumerate() {
        let (xa, za, da) = centre(a);
        for &b in &order[k + 1..] {
            if scene.releases[b].t != scene.releases[a].t || scene.releases[b].x - xa > d_max {
                break;
            }
            let (xb, zb, db) = centre(b);
            let dist = (xb - xa).hypot(zb - za);
            let contact = 0.5 * (da + db);
            // Touching counts: a gap that starts at zero is not seen as a contact.
            if dist <= contact {
                let (lo, hi) = (a.min(b), a.max(b));
                let field = if f.list {
                    "grains.release.grain, collision.model"
                } else if scene.releases[a].height == scene.releases[b].height {
                    "grains.release.interval, collision.model"
                } else {
                    "grains.release.heights, collision.model"
                };
                return Err(SceneError::Contradiction {
                    fields: field,
                    reason: format!(
                        "grains {lo} and {hi} are released at the same time t = {} s with their centres {dist:e} m apart, not more than the contact distance (D_a + D_b)/2 = {contact:e} m: with a collision model, grains must not start overlapping or touching (give them distinct positions{})",
                        scene.releases[a].t,
                        if f.list { "" } else { ", or an interval long enough for each grain to leave the release point" }
                    ),
                });
            }
        }
    }
    Ok(())
}

/// The derived numbers every run uses must be finite and positive; each failure names the
/// field most responsible. With every field inside [`limits`] these hold; the check is the
/// backstop that keeps `null` out of `summary.json`.
fn check_derived(scene: &Scene) -> Result<(), SceneError> {
    let fluid = &scene.fluid;
    let bad = |field: &'static str, value: f64, what: &str, v: f64| {
        invalid(
            field,
            value,
            &format!("gives a non-finite or non-positive {what} ({v}); choose a value inside its documented range"),
        )
    };
    let mut grains = vec![(scene.grain, "grains.diameter", "grains.density")];
    for r in &scene.releases {
        if let Some(g) = r.grain {
            grains.push((
                g,
                "grains.release.grain.diameter",
                "grains.release.grain.density",
            ));
        }
    }
    for (g, d_field, rho_field) in grains {
        let mass = g.mass();
        if !(mass.is_finite() && mass > 0.0) {
            return Err(bad(d_field, g.diameter, "grain mass", mass));
        }
        let weight = (g.density - fluid.density) * g.volume() * fluid.gravity;
        if !(weight.is_finite() && weight > 0.0) {
            return Err(bad(rho_field, g.density, "submerged weight", weight));
        }
        let ds = numbers::d_star(&g, fluid);
        if !(ds.is_finite() && ds > 0.0) {
            return Err(bad(d_field, g.diameter, "D*", ds));
        }
        let theta = numbers::shields(&g, fluid, scene.flow.shear_velocity);
        if !(theta.is_finite() && theta > 0.0) {
            return Err(bad(
                "flow.shear_velocity",
                scene.flow.shear_velocity,
                "Shields number θ",
                theta,
            ));
        }
        match numbers::settling_velocity(&g, fluid, scene.forces.drag) {
            Ok(ws) if ws.is_finite() && ws > 0.0 => {}
            Ok(ws) => return Err(bad(d_field, g.diameter, "settling velocity", ws)),
            Err(e) => {
                return Err(invalid(
                    d_field,
                    g.diameter,
                    &format!("no settling velocity: {e}"),
                ))
            }
        }
    }
    let z0 = scene.flow.z0;
    if !(z0.is_finite() && z0 > 0.0) {
        let field = match scene.file.flow.roughness.as_deref() {
            Some("given") => "flow.z0",
            Some("fitted") => "flow.mean_velocity",
            _ => "flow.roughness_height",
        };
        return Err(bad(field, z0, "roughness length z0", z0));
    }
    let top = scene
        .flow
        .depth
        .unwrap_or(scene.bed.geometry.crest_level + 100.0 * scene.grain.diameter);
    let u_top = scene.flow.velocity(top);
    if !u_top.is_finite() {
        return Err(bad(
            "flow.shear_velocity",
            scene.flow.shear_velocity,
            "flow velocity",
            u_top,
        ));
    }
    let uc = scene.critical_shear_velocity;
    let t_star = numbers::transport_stage(scene.flow.shear_velocity, uc);
    if !(uc.is_finite() && uc > 0.0 && t_star.is_finite()) {
        return Err(bad(
            "flow.critical_shear_velocity",
            uc,
            "critical shear velocity or T*",
            uc,
        ));
    }
    Ok(())
}

/// Bounds the work up front (see [`limits`]): grains × duration, steps of a fixed-step method,
/// trajectory samples and the memory of a world with collisions. Each refusal gives the
/// estimate and the field to change.
fn check_work(scene: &Scene) -> Result<(), SceneError> {
    let n = scene.count as f64;
    if scene.collision.is_some() {
        let bytes = n * limits::WORLD_BYTES_PER_GRAIN;
        if bytes > limits::WORLD_BYTES_MAX {
            return Err(invalid(
                "grains.count",
                scene.count,
                &format!(
                    "with a collision model the world needs about {:.2} GB ({} B a grain, measured), more than the limit {:.2} GB: at most {} grains",
                    bytes / 1e9,
                    limits::WORLD_BYTES_PER_GRAIN,
                    limits::WORLD_BYTES_MAX / 1e9,
                    (limits::WORLD_BYTES_MAX / limits::WORLD_BYTES_PER_GRAIN).floor()
                ),
            ));
        }
    }
    let grain_seconds = n * scene.duration;
    if grain_seconds > limits::GRAIN_SECONDS_MAX {
        return Err(invalid(
            "duration",
            scene.duration,
            &format!(
                "grains.count × duration = {} × {} s = {grain_seconds:e} grain·s exceeds the work bound {:e} grain·s (hop records are kept in memory: about {:.1e} records at C-3's 2.3 hops/s); lower duration or grains.count",
                scene.count,
                scene.duration,
                limits::GRAIN_SECONDS_MAX,
                2.3 * grain_seconds
            ),
        ));
    }
    if let IntegratorChoice::Rk4 { dt } | IntegratorChoice::Verlet { dt, .. } = scene.integrator {
        let per_grain = scene.duration / dt;
        let budget = crate::integrators::SolverOptions::default().max_steps as f64;
        if per_grain > budget {
            return Err(invalid(
                "integrator.dt",
                dt,
                &format!(
                    "duration / dt = {per_grain:.3e} steps per grain exceeds the solver's step budget {budget:e}; raise dt or lower duration"
                ),
            ));
        }
        let steps = grain_seconds / dt;
        if steps > limits::FIXED_STEPS_MAX {
            return Err(invalid(
                "integrator.dt",
                dt,
                &format!(
                    "grains.count × duration / dt = {steps:.3e} steps exceeds the work bound {:e} (minutes of work at ~0.3 µs a step); raise dt or lower duration or grains.count",
                    limits::FIXED_STEPS_MAX
                ),
            ));
        }
    }
    if let Some(dt_out) = scene.trajectories_dt {
        let samples = grain_seconds / dt_out;
        if samples > limits::TRAJECTORY_SAMPLES_MAX {
            return Err(invalid(
                "output.dt_out",
                dt_out,
                &format!(
                    "grains.count × duration / dt_out = {samples:.3e} trajectory samples exceeds {:e} (~1 GB in memory); raise dt_out or lower duration or grains.count",
                    limits::TRAJECTORY_SAMPLES_MAX
                ),
            ));
        }
    }
    Ok(())
}

impl Scene {
    /// Grain `i` (its own size and density with a `list` release, else the scene's).
    pub fn grain_of(&self, i: usize) -> Grain {
        self.releases[i].grain.unwrap_or(self.grain)
    }

    /// The smallest grain diameter of the scene (m).
    pub fn min_diameter(&self) -> f64 {
        (0..self.count)
            .map(|i| self.grain_of(i).diameter)
            .fold(self.grain.diameter, f64::min)
    }

    /// Parses and validates TOML text.
    pub fn from_toml(text: &str) -> Result<Self, SceneError> {
        SceneFile::parse(text)?.validate()
    }
}

/// The commented default scene printed by `saltation scene --template`: the paper's run C-3
/// (Table 1) for one grain, with every option and its default.
pub const TEMPLATE: &str = r#"# saltation scene. Units SI. Every key is optional unless marked; the values shown are the
# defaults (or, where marked "C-3", the paper's Table 1 run C-3).

seed = 1              # seed of every random stream (per grain)
duration = 10.0       # s of simulated time per grain, from its release

[fluid]
density = 1000.0              # kg/m^3
kinematic_viscosity = 1.0e-6  # m^2/s
gravity = 9.81                # m/s^2

[flow]
shear_velocity = 0.0429   # m/s (C-3). Required unless flume_width (+ depth, slope) is given:
# flume_width = 0.30      # m; then u* = sqrt(g R_h S0), R_h = B H/(B + 2H)
depth = 0.05              # m (C-3): free surface; velocity capped there, grains reflected
slope = 0.005             # bed slope S0 (C-3); default 0
kappa = 0.41
roughness = "rough"       # rough (z0 = ks/30) | van_rijn | fitted (needs mean_velocity) | given (needs z0)
# roughness_height = 0.006  # ks (m), default the bed grain diameter
# mean_velocity = 0.603     # m/s, only with roughness = "fitted" (C-3: 60.3 cm/s)
# z0 = 0.0002               # m, only with roughness = "given"
critical_shear_velocity = 0.0168  # m/s (C-3); default from van Rijn's Shields curve

[grains]
diameter = 0.006          # m (C-3)
density = 1080.0          # kg/m^3 (C-3: s = 1.08)
count = 1                 # grains that do not see each other (collision model "none")

[grains.release]
schedule = "uniform"      # uniform | paper (batches of `heights`, default 3 grains every 0.1 s,
                          # 30 grains) | list (one [[grains.release.grain]] per grain: t, x, height,
                          # u, w, and optionally its own diameter and density)
x = 0.0                   # m
height = 0.5              # bottom height above the crests, in D (paper: heights = [0.5, 2.0, 3.5])
# u = 0.3                 # m/s; default the flow velocity at the grain centre
w = 0.0                   # m/s
interval = 0.0            # s between the releases of successive grains (paper: between batches, 0.1)
# jitter = 0.1            # paper only: seeded x jitter, +- jitter x D

[bed]
model = "stochastic"      # stochastic | geometric
# diameter = 0.006        # m, default the grain diameter
# crest_level = 0.0012    # m, default 0.2 x bed grain diameter
restitution = 0.65        # e (Moreno-Casas et al. 2020)
friction = 0.1            # f (Moreno-Casas et al. 2020)
stokes_damping = false    # e_wet = e exp(-35/St) (Legendre et al. 2006)
stop_apex_fraction = 0.01 # a rebound whose apex is below this x D has stopped
max_repeated_impacts = 10  # stochastic bed: contact draws per impact, the first included
on_stop = "relaunch"      # relaunch with (u, w) = (2u*, 2u*) (van Rijn 1984) | rest

[collision]
model = "none"            # grain-grain collisions: none | paper (Eqs. 11-14, random angle) | geometric
# beta = "lognormal"      # lognormal (Eq. 10) | constant (needs beta_constant)
# beta_mu_ln = -0.354     # Eq. 10
# beta_sigma_ln = 1.761   # Eq. 10
# beta_max = 1.0          # cap beta (beta > 1 adds kinetic energy); default none
# window_max = 5e-3       # s, longest synchronisation window for locating contacts

[forces]
drag = "clift_gauvin"     # clift_gauvin | schiller_naumann | constant (needs drag_coefficient)
lift = "wiberg_smith"     # wiberg_smith | saffman | none
lift_coefficient = 0.2    # C_L, only with wiberg_smith
# saffman_alpha = 20.0    # only with saffman
added_mass_coefficient = 0.5  # C_m; 0 switches added mass off

[integrator]
method = "dopri5"         # dopri5 | rk4 | verlet
rtol = 1e-6               # dopri5 only; atol defaults to rtol x 1e-3
# dt = 1e-4               # s, rk4 and verlet only
# implicit = "fixed_point" # verlet only: fixed_point | newton (stable for stiff, tiny grains)

[output]
trajectories = false      # write trajectories.csv
# dt_out = 1e-3           # s, sampling of the trajectories (only with trajectories = true)
"#;
