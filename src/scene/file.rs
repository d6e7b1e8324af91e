//! [`SceneFile`]: the scene file as written, its sections, and typed setters to build one in
//! code (so no code builds a scene by splicing TOML text).
//!
//! Every field's doc states its unit, its default (with a link to the default's one home) and
//! its range (with a link to the named bound in [`limits`], which the validator uses too).

use serde::{Deserialize, Serialize};

#[cfg(doc)]
use super::limits;
#[cfg(doc)]
use crate::collision::{bed, pair, ReboundLaw};
#[cfg(doc)]
use crate::integrators::{ATOL_PER_RTOL, DEFAULT_DT, DEFAULT_RTOL};
#[cfg(doc)]
use crate::physics::{flow, forces, numbers, Fluid, Grain};

use super::error::{clip, SceneError, MAX_PART_CHARS};
use crate::collision::{BedModel, OnStop};

/// The scene file as written: every key optional (`None`: its default). Build one by parsing
/// ([`SceneFile::parse`]) or in code from [`SceneFile::template`] or `SceneFile::default()`
/// with the `with_*` setters, then [`SceneFile::validate`] it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Seed of all random streams. Default 1 ([`super::DEFAULT_SEED`]).
    pub seed: Option<u64>,
    /// Simulated time per grain (s), counted from its release. Default 10 s
    /// ([`super::DEFAULT_DURATION`]). Range [1e-6, 1e6] s ([`limits::DURATION`]); release
    /// time + duration ≤ [`limits::TIME_MAX`] (f64 time resolution); grains × duration ≤
    /// [`limits::GRAIN_SECONDS_MAX`] (work bound).
    pub duration: Option<f64>,
    /// `[fluid]`.
    #[serde(default)]
    pub fluid: FluidSection,
    /// `[flow]`.
    #[serde(default)]
    pub flow: FlowSection,
    /// `[grains]` (and `[grains.release]`).
    #[serde(default)]
    pub grains: GrainsSection,
    /// `[bed]`.
    #[serde(default)]
    pub bed: BedSection,
    /// `[collision]` (grain–grain).
    #[serde(default)]
    pub collision: CollisionSection,
    /// `[forces]`.
    #[serde(default)]
    pub forces: ForcesSection,
    /// `[integrator]`.
    #[serde(default)]
    pub integrator: IntegratorSection,
    /// `[output]`.
    #[serde(default)]
    pub output: OutputSection,
}

/// `[fluid]`. Defaults: water, [`Fluid::default`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidSection {
    /// ρ (kg/m³). Default 1000 ([`Fluid::default`]). Range [0.1, 2e4]
    /// ([`limits::FLUID_DENSITY`]: dilute gas to mercury).
    pub density: Option<f64>,
    /// ν (m²/s). Default 1.0e-6 ([`Fluid::default`]). Range [1e-7, 1e-2]
    /// ([`limits::KINEMATIC_VISCOSITY`]: liquid metals to heavy oils).
    pub kinematic_viscosity: Option<f64>,
    /// g (m/s²). Default 9.81 ([`Fluid::default`]). Range [0.1, 100] ([`limits::GRAVITY`]:
    /// small moons to 10 g).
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
    /// Flume width B (m), for u* from the flume geometry. No default. Range [1e-3, 1e4] m
    /// ([`limits::FLUME_WIDTH`]).
    pub flume_width: Option<f64>,
    /// Flow depth H (m): free surface (velocity capped, grains reflected). Default: none.
    /// Range (0, 1.1e4] m ([`limits::DEPTH`], the deepest ocean), and above the crest level +
    /// the largest grain diameter; every released grain's top must be below it.
    pub depth: Option<f64>,
    /// Bed slope S0 (dimensionless). Default 0. Range [0, 1] ([`limits::SLOPE`]).
    pub slope: Option<f64>,
    /// κ. Default 0.41 ([`flow::DEFAULT_KAPPA`]). Range [0.1, 1] ([`limits::KAPPA`]).
    pub kappa: Option<f64>,
    /// `rough` (z0 = k_s/30, default), `van_rijn`, `fitted` (to `mean_velocity`), `given` (`z0`).
    pub roughness: Option<String>,
    /// Roughness height k_s (m). Default the bed grain diameter. Range [1e-6, 10] m
    /// ([`limits::ROUGHNESS_HEIGHT`]); the resulting z0 must lie below the grain centre at
    /// take-off.
    pub roughness_height: Option<f64>,
    /// Measured depth-averaged velocity (m/s), for `roughness = "fitted"`. No default. Range
    /// [1e-4, 100] m/s ([`limits::MEAN_VELOCITY`]).
    pub mean_velocity: Option<f64>,
    /// z0 (m), for `roughness = "given"`. No default. Range [1e-9, 1] m ([`limits::Z0`]) and
    /// below the grain centre at take-off (crest level + D/2).
    pub z0: Option<f64>,
    /// The water surface at `depth`: `reflecting` (default: the velocity is capped at
    /// `u_f(H)` above it and grains are reflected) or `absent` (a deep flow: the depth sets u*
    /// from the flume and a fitted roughness, but the log law goes on above it and nothing
    /// reflects). Needs `depth`.
    pub surface: Option<String>,
    /// Critical shear velocity u*c (m/s) for T*. Default from van Rijn's Shields curve
    /// ([`numbers::critical_shear_velocity_van_rijn`]). Range [1e-7, 10] m/s
    /// ([`limits::SHEAR_VELOCITY`]).
    pub critical_shear_velocity: Option<f64>,
}

/// `[grains]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GrainsSection {
    /// D (m). Default 0.006, the paper's flume grains ([`Grain::default`]). Range [1e-5, 0.5]
    /// m ([`limits::DIAMETER`]: fine silt to boulders).
    pub diameter: Option<f64>,
    /// ρs (kg/m³). Default 1080, s = 1.08 ([`Grain::default`]). Range (fluid.density, 2.5e4]
    /// ([`limits::GRAIN_DENSITY`]: osmium with margin).
    pub density: Option<f64>,
    /// Number of grains. Default 1 (`paper` schedule: [`super::PAPER_BATCHES`] batches; `list`:
    /// the listed grains). Grains do not see each other unless a collision model is selected.
    /// Range [1, 10⁶] ([`limits::GRAINS_COUNT_MAX`]); with a collision model the world's memory
    /// estimate (count × [`limits::WORLD_BYTES_PER_GRAIN`], measured) must stay below
    /// [`limits::WORLD_BYTES_MAX`] (1 GiB, about 3.6·10⁵ grains).
    pub count: Option<usize>,
    /// `[grains.release]`.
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
///   `height` (in D), optional `u`, `w`, `diameter`, `density`; or the same columns in a CSV
///   file, `file = "grains.csv"` (a long list: the TOML parse takes about 50 × its text in
///   memory, the CSV reader a row at a time).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReleaseSection {
    /// `uniform` (default), `paper` or `list`.
    pub schedule: Option<String>,
    /// Bottom heights of a batch, in D (schedule `paper`). Default
    /// [`super::PAPER_RELEASE_HEIGHTS`]. Each in [0, 10⁴] ([`limits::RELEASE_HEIGHT`]); with a
    /// collision model, two heights of a batch at least 1 D apart (the grains must not
    /// overlap).
    pub heights: Option<Vec<f64>>,
    /// Jitter of x, in D (schedule `paper`). Default 0.1 ([`super::PAPER_RELEASE_JITTER`]).
    /// Range [0, 10] ([`limits::RELEASE_JITTER`]).
    pub jitter: Option<f64>,
    /// The grains (schedule `list`).
    pub grain: Option<Vec<ReleaseEntry>>,
    /// The grains of a `list` schedule as a CSV file instead of `[[grains.release.grain]]`
    /// tables: a header row naming the columns `t`, `x`, `height` (required) and `u`, `w`,
    /// `diameter`, `density` (optional; an empty cell takes the default), in any order, then
    /// one row per grain, with the meaning, units and ranges of [`ReleaseEntry`]'s fields
    /// (no comment lines: a message names the line of a bad row). A relative path is relative to the scene file's
    /// directory when the scene is read from a file ([`SceneFile::resolve_paths`]: `saltation
    /// run`, the base of a sweep), else to the working directory. The file is read when the
    /// scene is validated; the scene echoed in `summary.json` names it (the path as resolved)
    /// instead of listing its grains. (Not written when absent, so that the echo, and a sweep's
    /// run ids, of every scene without it are the bytes they were before it.)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// Streamwise position (m). Default 0. Range |x| ≤ 10⁶ D
    /// ([`limits::RELEASE_X_MAX_IN_D`]: f64 keeps 1e-9 of a hop).
    pub x: Option<f64>,
    /// Bottom height above the crest level, in grain diameters: the centre starts at
    /// Δ + D/2 + height·D. Default 0.5 ([`super::DEFAULT_RELEASE_HEIGHT`]). Range [0, 10⁴]
    /// ([`limits::RELEASE_HEIGHT`]); with a water surface the grain's top, Δ + D + height·D,
    /// must be below `flow.depth`.
    pub height: Option<f64>,
    /// Streamwise velocity (m/s), every grain (schedules `uniform` and `paper`). Default the
    /// flow velocity at the grain centre (the paper's `u = u_f(z)`). Range ±100 m/s
    /// ([`limits::RELEASE_SPEED`]). `u = 0` with `w = 0` releases at rest.
    pub u: Option<f64>,
    /// Vertical velocity (m/s). Default 0. Range ±100 m/s ([`limits::RELEASE_SPEED`]).
    pub w: Option<f64>,
    /// Release interval between grains (s). Default 0 (`paper`: 0.1 s,
    /// [`super::PAPER_RELEASE_INTERVAL`]). Range [0, 1e6] s ([`limits::RELEASE_TIME`]); the last
    /// release + duration ≤ 1e6 s ([`limits::TIME_MAX`]). With a collision model and grains at
    /// one place, 0 makes them overlap and is refused.
    pub interval: Option<f64>,
}

/// One grain of a `list` release.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReleaseEntry {
    /// Release time (s). Required. Range [0, 1e6 s − duration] ([`limits::RELEASE_TIME`],
    /// [`limits::TIME_MAX`]).
    pub t: f64,
    /// Streamwise position (m). Required. Range |x| ≤ 10⁶ D of this grain
    /// ([`limits::RELEASE_X_MAX_IN_D`]).
    pub x: f64,
    /// Bottom height above the crest level, in D; as `grains.release.height`. Required. Range
    /// [0, 10⁴] ([`limits::RELEASE_HEIGHT`]). With a collision model, grains listed at one time
    /// must be at least (D_a + D_b)/2 apart.
    pub height: f64,
    /// Streamwise velocity (m/s). Default the flow velocity at the centre. Range ±100 m/s
    /// ([`limits::RELEASE_SPEED`]).
    pub u: Option<f64>,
    /// Vertical velocity (m/s). Default 0. Range ±100 m/s ([`limits::RELEASE_SPEED`]).
    pub w: Option<f64>,
    /// This grain's diameter (m). Default `grains.diameter`. Range [1e-5, 0.5] m
    /// ([`limits::DIAMETER`]).
    pub diameter: Option<f64>,
    /// This grain's density (kg/m³). Default `grains.density`. Range (fluid.density, 2.5e4]
    /// ([`limits::GRAIN_DENSITY`]).
    pub density: Option<f64>,
}

/// `[bed]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BedSection {
    /// `stochastic` (default, [`BedModel::default`]) or `geometric`.
    pub model: Option<BedModel>,
    /// D_bed (m). Default the grain diameter. Range [1e-5, 0.5] m ([`limits::DIAMETER`]).
    pub diameter: Option<f64>,
    /// Crest level Δ (m). Default 0.2 D_bed ([`bed::DEFAULT_CREST_LEVEL_IN_D_BED`]). Range
    /// [0, D_bed] ([`limits::CREST_LEVEL_IN_D_BED`]).
    pub crest_level: Option<f64>,
    /// e. Default 0.65 ([`ReboundLaw::default`]). Range [0, 1] ([`limits::RESTITUTION`]: a
    /// rebound cannot gain energy).
    pub restitution: Option<f64>,
    /// f. Default 0.1 ([`ReboundLaw::default`]). Range [0, 10] ([`limits::FRICTION`]).
    pub friction: Option<f64>,
    /// Stokes-number damping of e. Default false ([`ReboundLaw::default`]).
    pub stokes_damping: Option<bool>,
    /// A rebound whose predicted apex is below this fraction of D means the grain stopped.
    /// Default 0.01 ([`bed::DEFAULT_STOP_APEX_FRACTION`]). Range (0, 10]
    /// ([`limits::STOP_APEX_FRACTION`]: with 0 a grain in a valley never stops).
    pub stop_apex_fraction: Option<f64>,
    /// Stochastic bed: contact draws per impact, the first included: a rebound still pointing
    /// into the bed meets the next bed grain, so at most 9 repeated impacts follow the first
    /// before the grain counts as stopped. Default 10
    /// ([`bed::DEFAULT_MAX_REPEATED_IMPACTS`]). Range [1, 1000]
    /// ([`limits::MAX_REPEATED_IMPACTS`]). Unused on the geometric bed, where every contact is
    /// a located event.
    pub max_repeated_impacts: Option<u32>,
    /// `relaunch` (default, [`OnStop::default`]: (u, w) = (2u*, 2u*) from the crest, van Rijn
    /// 1984) or `rest`.
    pub on_stop: Option<OnStop>,
}

/// `[collision]` (grain–grain).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CollisionSection {
    /// `none` (default), `paper` (Eqs. 11–14, random Φ) or `geometric` (line of centres).
    pub model: Option<String>,
    /// `lognormal` (default) or `constant`.
    pub beta: Option<String>,
    /// μ of ln β. Default −0.354, Eq. 10 ([`pair::PAPER_MU_LN`]). Range [−20, 20]
    /// ([`limits::BETA_MU_LN`]).
    pub beta_mu_ln: Option<f64>,
    /// σ of ln β. Default 1.761, Eq. 10 ([`pair::PAPER_SIGMA_LN`]). Range [1e-6, 10]
    /// ([`limits::BETA_SIGMA_LN`]).
    pub beta_sigma_ln: Option<f64>,
    /// Upper bound of β. Default none. Range [1e-6, 1e6] ([`limits::BETA_MAX`]), or `inf`
    /// (no cap, the same as leaving it out).
    pub beta_max: Option<f64>,
    /// β for `beta = "constant"`. No default. Range [0, 100] ([`limits::BETA_CONSTANT`]).
    pub beta_constant: Option<f64>,
    /// Longest synchronisation window (s). Default 5e-3 s ([`super::DEFAULT_WINDOW_MAX`]).
    /// Range [1e-6, 1] s ([`limits::WINDOW_MAX`]).
    pub window_max: Option<f64>,
    /// How the collision angle of Eq. 12 is drawn (model `paper` only; [`pair::AngleLaw`]):
    /// `sin2_cdf` (default: Eq. 9's F = sin²φ as the distribution function of |φ| on
    /// [0, π/2], random sign), `sin2_density` (Eq. 9 read as the density (2/π) sin²φ on
    /// [0, π]) or `uniform` (a control, on [−π/2, π/2]).
    pub angle: Option<String>,
    /// How contacts are found: `located` (default: the time the gap reaches zero, located on
    /// the trajectories) or `fixed_step` (overlap tested every `check_interval`, as an explicit
    /// scheme would; contacts between two checks are missed).
    pub contact: Option<String>,
    /// Time between checks of `contact = "fixed_step"` (s). Default 1e-3 s
    /// ([`super::DEFAULT_CHECK_INTERVAL`]). Range [1e-6, 1] s ([`limits::CHECK_INTERVAL`]).
    pub check_interval: Option<f64>,
    /// `until_separated` (default: a pair that has collided counts again only once its gap
    /// has been positive) or `none` (only with `contact = "fixed_step"`: a pair still
    /// overlapping at the next check collides again).
    pub exclusion: Option<String>,
    /// Most grain–grain contacts a run may resolve (its collisions, and the touches of pairs
    /// already moving apart that the geometric response leaves alone: they cost a collision's
    /// work); past it the run stops with [`crate::sim::SimError::CollisionBudget`] rather than
    /// run on without end (settled grains with `exclusion = "none"` collide at every check; a
    /// lasting contact chatters). Default 10⁷
    /// ([`super::DEFAULT_MAX_COLLISIONS`]). Range [1, 10⁹] ([`limits::MAX_COLLISIONS`]).
    pub max_collisions: Option<u64>,
}

/// `[forces]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForcesSection {
    /// `clift_gauvin` (default), `schiller_naumann`, `constant`.
    pub drag: Option<String>,
    /// C_D for `drag = "constant"`. No default. Range [1e-3, 100]
    /// ([`limits::DRAG_COEFFICIENT`]).
    pub drag_coefficient: Option<f64>,
    /// `wiberg_smith` (default), `saffman`, `none`.
    pub lift: Option<String>,
    /// C_L for `wiberg_smith`. Default 0.2 ([`forces::DEFAULT_LIFT_COEFFICIENT`]). Range
    /// [0, 10] ([`limits::LIFT_COEFFICIENT`]).
    pub lift_coefficient: Option<f64>,
    /// α_L for `saffman`. Default 20 ([`forces::DEFAULT_SAFFMAN_ALPHA`]). Range [0, 1000]
    /// ([`limits::SAFFMAN_ALPHA`]).
    pub saffman_alpha: Option<f64>,
    /// C_m (0 switches added mass off). Default 0.5
    /// ([`forces::DEFAULT_ADDED_MASS_COEFFICIENT`]). Range [0, 10]
    /// ([`limits::ADDED_MASS_COEFFICIENT`]).
    pub added_mass_coefficient: Option<f64>,
}

/// `[integrator]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorSection {
    /// `dopri5` (default), `dop853`, `rodas`, `auto`, `rk4`, `verlet` ([`crate::integrators::Method::NAMES`]).
    pub method: Option<String>,
    /// Fixed step (s) for rk4/verlet. Default 1e-4 s ([`DEFAULT_DT`]). Range [1e-9, 0.1] s
    /// ([`limits::DT`]), and duration/dt ≤ 10⁸ steps per grain (the solver's step budget),
    /// grains × duration/dt ≤ [`limits::FIXED_STEPS_MAX`] = 10⁹ steps in all (work bound).
    pub dt: Option<f64>,
    /// rtol for the adaptive methods (dopri5, dop853). Default 1e-6 ([`DEFAULT_RTOL`]). Range [1e-14, 0.1] ([`limits::RTOL`]:
    /// 1e-14 ≈ 45 ulp).
    pub rtol: Option<f64>,
    /// atol for the adaptive methods (dopri5, dop853). Default rtol·1e-3 ([`ATOL_PER_RTOL`]). Range [1e-100, 1]
    /// ([`limits::ATOL`]): below ~1e-154 the scaled norms of Hairer's initial-step heuristic
    /// overflow for a component that starts at 0.
    pub atol: Option<f64>,
    /// verlet only: how the implicit velocity half kick is solved, `fixed_point` (default) or
    /// `newton` (stable for stiff drag, e.g. tiny grains, at any dt).
    pub implicit: Option<String>,
}

/// `[output]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Write `trajectories.csv`. Default false.
    pub trajectories: Option<bool>,
    /// Sampling interval of the trajectories (s). Default 1e-3 s ([`super::DEFAULT_DT_OUT`]).
    /// Range [1e-7 s ([`limits::DT_OUT_MIN`]), duration], and grains × duration / dt_out ≤
    /// [`limits::TRAJECTORY_SAMPLES_MAX`] = 2·10⁷ samples.
    pub dt_out: Option<f64>,
}

impl SceneFile {
    /// Makes the scene's relative paths (`grains.release.file`) relative to `dir`, the
    /// directory of the scene file it was read from, and absolute (a relative `dir` is taken
    /// from the working directory).
    pub fn resolve_paths(&mut self, dir: &std::path::Path) {
        if let Some(f) = &mut self.grains.release.file {
            // Absolute, so that the scene echoed in `summary.json` names the file wherever it
            // is read.
            *f = absolute_in(dir, f);
        }
    }

    /// Parses TOML text. A value of the wrong type (a negative or fractional integer, a string
    /// for a number, an unknown choice) is refused by the TOML deserialiser; its message is
    /// given with the field's dotted name and the value as written, and, for the integer,
    /// boolean and choice keys, what is allowed (`typed_field_error`).
    pub fn parse(text: &str) -> Result<Self, SceneError> {
        toml::from_str(text).map_err(|e| {
            if let Some(err) = e
                .span()
                .and_then(|span| typed_field_error(text, span, e.message()))
            {
                return err;
            }
            // Cut before flattening: a parser message can quote the whole offending input.
            let msg = e.to_string();
            let head: String = msg.trim().chars().take(4 * MAX_PART_CHARS).collect();
            SceneError::Parse(clip(&head.replace('\n', " "), MAX_PART_CHARS))
        })
    }

    /// The parsed [`TEMPLATE`](super::TEMPLATE): the paper's run C-3 for one grain, every
    /// default written out. The usual base of a scene built in code.
    pub fn template() -> Self {
        Self::parse(super::TEMPLATE).expect("the template parses (tests/scene_defaults.rs)")
    }

    /// With this seed.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = Some(seed);
        self
    }

    /// With this duration (s).
    pub fn with_duration(mut self, duration: f64) -> Self {
        self.duration = Some(duration);
        self
    }

    /// With this `[fluid]` section (replacing the whole section).
    pub fn with_fluid(mut self, fluid: FluidSection) -> Self {
        self.fluid = fluid;
        self
    }

    /// With this `[flow]` section (replacing the whole section).
    pub fn with_flow(mut self, flow: FlowSection) -> Self {
        self.flow = flow;
        self
    }

    /// With this `[grains]` section (replacing the whole section, its release too).
    pub fn with_grains(mut self, grains: GrainsSection) -> Self {
        self.grains = grains;
        self
    }

    /// With this `[grains.release]` section (replacing the whole release section).
    pub fn with_release(mut self, release: ReleaseSection) -> Self {
        self.grains.release = release;
        self
    }

    /// With this `[bed]` section (replacing the whole section).
    pub fn with_bed(mut self, bed: BedSection) -> Self {
        self.bed = bed;
        self
    }

    /// With this `[collision]` section (replacing the whole section).
    pub fn with_collision(mut self, collision: CollisionSection) -> Self {
        self.collision = collision;
        self
    }

    /// With this `[forces]` section (replacing the whole section).
    pub fn with_forces(mut self, forces: ForcesSection) -> Self {
        self.forces = forces;
        self
    }

    /// With this `[integrator]` section (replacing the whole section: keys of the old method,
    /// such as the template's `rtol`, do not carry over).
    pub fn with_integrator(mut self, integrator: IntegratorSection) -> Self {
        self.integrator = integrator;
        self
    }

    /// With this `[output]` section (replacing the whole section).
    pub fn with_output(mut self, output: OutputSection) -> Self {
        self.output = output;
        self
    }
}

impl IntegratorSection {
    /// RK4 with fixed step `dt` (s).
    pub fn rk4(dt: f64) -> Self {
        Self {
            method: Some("rk4".into()),
            dt: Some(dt),
            ..Self::default()
        }
    }

    /// Störmer–Verlet with fixed step `dt` (s) (the implicit half kick by its default,
    /// fixed-point iteration).
    pub fn verlet(dt: f64) -> Self {
        Self {
            method: Some("verlet".into()),
            dt: Some(dt),
            ..Self::default()
        }
    }

    /// Dopri5 with relative tolerance `rtol` and, if given, absolute tolerance `atol` (else
    /// its default, rtol·1e-3).
    pub fn dopri5(rtol: f64, atol: Option<f64>) -> Self {
        Self {
            method: Some("dopri5".into()),
            rtol: Some(rtol),
            atol,
            ..Self::default()
        }
    }

    /// The section that validates to `method`, every setting written out (name, tolerances
    /// or step, Verlet's implicit solver).
    pub fn from_method(method: &crate::integrators::Method) -> Self {
        let (rtol, atol) = method.tolerances().unzip();
        let implicit = match *method {
            crate::integrators::Method::Verlet { newton, .. } => {
                Some(if newton { "newton" } else { "fixed_point" }.to_string())
            }
            _ => None,
        };
        Self {
            method: Some(method.name().into()),
            dt: method.fixed_step(),
            rtol,
            atol,
            implicit,
        }
    }
}

/// `f` if it is absolute, else `dir/f` made absolute (from the working directory, without
/// touching the file system): a scene's relative path read from `dir`.
pub(crate) fn absolute_in(dir: &std::path::Path, f: &str) -> String {
    if std::path::Path::new(f).is_absolute() {
        return f.to_string();
    }
    let joined = dir.join(f);
    std::path::absolute(&joined)
        .unwrap_or(joined)
        .to_string_lossy()
        .into_owned()
}

/// A key whose value the TOML deserialiser checks by type (not the validator by range), and
/// what is allowed (the ranges from [`super::limits`]): its refusal names the field and the
/// range as the validator's do
/// (found by a new user's trial: `count = -1` got the parser's "invalid value: integer `-1`,
/// expected usize", `on_stop = "bogus"` its "unknown variant").
fn typed_key(field: &str) -> Option<(&'static str, String)> {
    let int = |(lo, hi): (u64, u64)| format!("must be an integer in [{lo}, {hi}]");
    use super::limits;
    let (lo, hi) = limits::MAX_REPEATED_IMPACTS;
    Some(match field {
        "seed" => ("seed", int((0, u64::MAX))),
        "grains.count" => ("grains.count", int((1, limits::GRAINS_COUNT_MAX as u64))),
        "bed.model" => ("bed.model", "must be one of stochastic, geometric".into()),
        "bed.stokes_damping" => ("bed.stokes_damping", "must be true or false".into()),
        "bed.max_repeated_impacts" => ("bed.max_repeated_impacts", int((lo.into(), hi.into()))),
        "bed.on_stop" => ("bed.on_stop", "must be one of relaunch, rest".into()),
        "collision.max_collisions" => ("collision.max_collisions", int(limits::MAX_COLLISIONS)),
        "output.trajectories" => ("output.trajectories", "must be true or false".into()),
        _ => return None,
    })
}

/// The deserialiser's refusal at `span` of `text` as a field error, for a value of the wrong
/// type (`invalid type`, `invalid value`, `unknown variant`, an enum's `wanted string or
/// table`; any other refusal, an unknown key
/// among them, keeps the parser's message: `None`). The field is the key before the value:
/// the last table header above its line, the keys of the inline tables it is inside, then its
/// own key, each dotted key split into its segments, quotes and spaces around them removed (a
/// quoted segment may hold a dot: one segment). A key of [`typed_key`] becomes
/// [`SceneError::Invalid`] with its range; any other a [`SceneError::Parse`] naming the
/// field and the value before the parser's `message`. `None` inside an array.
fn typed_field_error(
    text: &str,
    span: std::ops::Range<usize>,
    message: &str,
) -> Option<SceneError> {
    let m = message.trim();
    if ![
        "invalid type",
        "invalid value",
        "unknown variant",
        "wanted string or table",
    ]
    .iter()
    .any(|p| m.starts_with(p))
    {
        return None;
    }
    let start = span.start.min(text.len());
    let end = span.end.clamp(start, text.len());
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let (table, key) = key_before(&text[line_start..start])?;
    let header = text[..line_start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|h| {
            let h = h.trim_start_matches('[');
            let close = h.rfind(']').unwrap_or(h.len());
            let h = h[..close].trim_end_matches(']');
            key_segments(h)
        })
        .unwrap_or_default();
    let field = header
        .into_iter()
        .chain(table)
        .chain(key)
        .collect::<Vec<_>>()
        .join(".");
    if field.is_empty() {
        return None;
    }
    let value = clip(text[start..end].trim(), super::error::MAX_ECHO_CHARS);
    let why = clip(&m.replace('\n', " "), MAX_PART_CHARS);
    if let Some((k, allowed)) = typed_key(&field) {
        if allowed.starts_with("must be one of") {
            // A choice: a string is echoed as every other choice key echoes it (quoted and
            // escaped, `Quoted`), and the allowed names are the whole answer; another type
            // says what it got. (Trial 17: `on_stop = 'papr'` echoed the file's raw text and
            // the deserialiser's "(unknown variant `papr`, expected …)", unclipped, and
            // `bed.model = 3` "(wanted string or table)".)
            let raw = text[start..end].trim();
            let given = toml::from_str::<toml::Table>(&format!("v = {raw}"))
                .ok()
                .and_then(|t| t.get("v").and_then(|v| v.as_str().map(str::to_string)));
            return Some(match given {
                Some(name) => SceneError::Invalid {
                    field: k,
                    value: super::error::Echo::echo(&super::error::Quoted(&name)),
                    allowed,
                },
                None => SceneError::Invalid {
                    field: k,
                    allowed: format!("{allowed} (got {})", kind_of(&value)),
                    value,
                },
            });
        }
        return Some(SceneError::Invalid {
            field: k,
            value,
            allowed: format!("{allowed} ({why})"),
        });
    }
    if let Some((k, allowed)) = allowed_by_validator(text, start..end, &field, m) {
        let got = kind_of(&value);
        return Some(SceneError::Invalid {
            field: k,
            value,
            allowed: format!("{allowed} (got {got})"),
        });
    }
    // The deserialiser's words for the two commonest types, in the scene's terms.
    let why = if m.contains("expected f64") {
        format!("must be a number (got {})", kind_of(&value))
    } else if m.contains("expected a string") {
        format!("must be a string (got {})", kind_of(&value))
    } else {
        why
    };
    Some(SceneError::Parse(clip(
        &format!("scene field `{field}` = {value}: {why}"),
        MAX_PART_CHARS,
    )))
}

/// What the validator allows for `field`, a number or a choice the deserialiser refused for
/// its type (`message`: "expected f64", "expected a string"): the scene is parsed and
/// validated again with a value of the right type that no range or choice admits (`1e300`,
/// then `nan`; an unnamed choice) at `span`, and the validator's refusal of `field` says what
/// is allowed (trial 13: `grains.diameter = "0.006"` got "expected f64" and no range). Other
/// assignments the deserialiser refuses for their type are left out of the probe (their
/// defaults stand in: trial 14, a second wrong-typed key hid the first one's range). `None`
/// when the validator refuses something else first, accepts every probe, or refuses a probe
/// for another reason than a range or a choice (a file that cannot be read).
fn allowed_by_validator(
    text: &str,
    span: std::ops::Range<usize>,
    field: &str,
    message: &str,
) -> Option<(&'static str, String)> {
    let probes: &[&str] = if message.contains("expected f64") {
        &["1e300", "nan"]
    } else if message.contains("expected a string") {
        &["\"?\""]
    } else {
        return None;
    };
    for probe in probes {
        let mut t = String::with_capacity(text.len());
        t.push_str(&text[..span.start]);
        t.push_str(probe);
        t.push_str(&text[span.end..]);
        // Up to 8 other wrong-typed assignments, each on a line of its own, left out.
        let mut parsed = None;
        for _ in 0..8 {
            match toml::from_str::<SceneFile>(&t) {
                Ok(f) => {
                    parsed = Some(f);
                    break;
                }
                Err(e) => {
                    let Some(other) = e.span() else { break };
                    let line_start = t[..other.start].rfind('\n').map_or(0, |i| i + 1);
                    let line_end = t[other.end..].find('\n').map_or(t.len(), |i| other.end + i);
                    let line = &t[line_start..line_end];
                    if line.contains(['{', '[']) || !line.contains('=') {
                        break;
                    }
                    t.replace_range(line_start..line_end, "");
                }
            }
        }
        let Some(file) = parsed else { continue };
        if let Err(SceneError::Invalid {
            field: f, allowed, ..
        }) = file.validate()
        {
            if f == field && allowed.contains("must") {
                return Some((f, allowed));
            }
        }
    }
    None
}

/// What a TOML value as written is, for a refusal ("a string", "a boolean", …).
fn kind_of(value: &str) -> &'static str {
    match value.chars().next() {
        Some('"' | '\'') => "a string",
        Some('[') => "an array",
        Some('{') => "a table",
        _ if value == "true" || value == "false" => "a boolean",
        _ if value.contains(['.', 'e', 'E']) || value.contains("inf") || value.contains("nan") => {
            "a number"
        }
        _ => "an integer",
    }
}

/// The key segments of a line's text before a value (`a.b = { c = `): those of the inline
/// tables still open, then those of the value's own key. `None` inside an array, or without
/// a key.
fn key_before(prefix: &str) -> Option<(Vec<String>, Vec<String>)> {
    let (mut open, mut key_start, mut last_key) = (Vec::<Vec<String>>::new(), 0, None);
    let mut quote = None;
    for (i, c) in prefix.char_indices() {
        if let Some(q) = quote {
            if c == q {
                quote = None;
            }
            continue;
        }
        match c {
            '"' | '\'' => quote = Some(c),
            '=' => last_key = Some(key_segments(&prefix[key_start..i])),
            '{' => {
                open.push(last_key.take()?);
                key_start = i + 1;
            }
            '}' => {
                open.pop();
                key_start = i + 1;
            }
            ',' => {
                key_start = i + 1;
                last_key = None;
            }
            '[' if last_key.is_some() => return None,
            '#' => return None,
            _ => {}
        }
    }
    let key = last_key?;
    if key.is_empty() {
        return None;
    }
    Some((open.into_iter().flatten().collect(), key))
}

/// The segments of a (dotted) key as TOML reads them: split at the dots outside quotes,
/// spaces around each segment removed, and a segment's quotes (`"…"` or `'…'`) too.
fn key_segments(key: &str) -> Vec<String> {
    let (mut segs, mut cur, mut quote) = (Vec::new(), String::new(), None);
    for c in key.chars() {
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => cur.push(c),
            None if c == '"' || c == '\'' => quote = Some(c),
            None if c == '.' => segs.push(std::mem::take(&mut cur)),
            None if c.is_whitespace() => {}
            None => cur.push(c),
        }
    }
    segs.push(cur);
    segs.retain(|s| !s.is_empty());
    segs
}
