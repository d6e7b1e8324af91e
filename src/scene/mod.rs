//! Scenes: a TOML file that says what to simulate and switches on only what it needs.
//!
//! [`SceneFile`] is the file as written (serde, unknown keys refused; `file.rs`), with typed
//! setters to build one in code ([`SceneFile::template`] is the usual base);
//! [`SceneFile::validate`] (`validate.rs`) checks every field against its allowed range
//! ([`limits`]), refuses contradictory options, and builds the [`Scene`] the simulation runs
//! (this file: the scene and its validated parts). Errors: [`SceneError`] (`error.rs`). All
//! units SI. `saltation scene --template` prints a commented default scene ([`TEMPLATE`],
//! `template.rs`).
//!
//! Every default has one home, in the type it belongs to: [`Fluid::default`],
//! [`Grain::default`], [`crate::physics::flow::DEFAULT_KAPPA`], the `DEFAULT_*` constants of
//! [`crate::physics::forces`] and [`crate::collision::bed`], [`ReboundLaw::default`],
//! [`crate::collision::pair::PAPER_MU_LN`], the integrators' [`crate::integrators::DEFAULT_RTOL`]
//! and the `DEFAULT_*` constants below; the validator reads them from there.

#![warn(missing_docs)]

mod error;
mod file;
pub mod limits;
mod template;
mod validate;

use serde::Serialize;

pub use crate::collision::bed::{BedConfig, OnStop};
pub use error::{apart, clip, num, sig, SceneError, MAX_ECHO_CHARS, MAX_PART_CHARS};
pub(crate) use file::absolute_in;
pub use file::{
    BedSection, CollisionSection, FlowSection, FluidSection, ForcesSection, GrainsSection,
    IntegratorSection, OutputSection, ReleaseEntry, ReleaseSection, SceneFile,
};
pub use template::TEMPLATE;

#[cfg(doc)]
use crate::collision::ReboundLaw;
use crate::collision::{BetaLaw, PairModel};
use crate::physics::{Fluid, ForceSet, Grain, LogLaw};

/// Default seed of all random streams.
pub const DEFAULT_SEED: u64 = 1;
/// Default simulated time per grain (s): 10 s, the paper's runs (about 23 C-3 hops a grain).
pub const DEFAULT_DURATION: f64 = 10.0;
/// Default bottom height of a release above the crests, in D (`uniform` schedule).
pub const DEFAULT_RELEASE_HEIGHT: f64 = 0.5;
/// The paper's release heights of a batch, in D (`paper` schedule).
pub const PAPER_RELEASE_HEIGHTS: [f64; 3] = [0.5, 2.0, 3.5];
/// The paper's interval between batches (s) (`paper` schedule; `uniform` defaults to 0).
pub const PAPER_RELEASE_INTERVAL: f64 = 0.1;
/// The paper's number of batches: the default `grains.count` of the `paper` schedule is this
/// times the batch size.
pub const PAPER_BATCHES: usize = 10;
/// Default seeded jitter of the release x, in D (`paper` schedule).
pub const PAPER_RELEASE_JITTER: f64 = 0.1;
/// Default sampling interval of the trajectories (s): 1 ms, about 400 samples a C-3 hop.
pub const DEFAULT_DT_OUT: f64 = 1e-3;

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

/// A `list` release entry as validated: every value as written (validation refuses what is
/// out of range, it changes none), `w` defaulted to 0, and the grain's own size and density
/// when either is written (the other the scene's).
pub(crate) fn list_release(e: &ReleaseEntry, grain: Grain) -> Release {
    Release {
        t: e.t,
        x: e.x,
        height: e.height,
        u: e.u,
        w: e.w.unwrap_or(0.0),
        grain: (e.diameter.is_some() || e.density.is_some()).then(|| Grain {
            diameter: e.diameter.unwrap_or(grain.diameter),
            density: e.density.unwrap_or(grain.density),
        }),
    }
}

/// The grain–grain collision model as validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CollisionConfig {
    /// How the normal is chosen.
    pub model: PairModel,
    /// The law of β.
    pub beta: BetaLaw,
    /// Longest synchronisation window (s), default [`DEFAULT_WINDOW_MAX`].
    pub window_max: f64,
    /// How the paper model's collision angle is drawn (Eq. 9's readings); default
    /// [`AngleLaw::Sin2Cdf`](crate::collision::pair::AngleLaw::Sin2Cdf).
    pub angle: crate::collision::pair::AngleLaw,
    /// How contacts are found; default
    /// [`ContactRule::Located`](crate::collision::narrow::ContactRule::Located).
    pub contact: crate::collision::narrow::ContactRule,
    /// A pair that has collided is excluded until it has separated (default `true`); `false`
    /// only with fixed-step contacts (each check time can collide a still-overlapping pair
    /// again).
    pub exclude_until_separated: bool,
    /// Most collisions a run may resolve (default [`DEFAULT_MAX_COLLISIONS`]).
    pub max_collisions: u64,
}

/// Default most grain–grain collisions of a run: 10⁷, some 30 × the 30 000-grain dense strip's
/// collisions in 1 s (147 845, README) and minutes of work; a scene that needs more says so.
/// The one home of the scene's `collision.max_collisions` default.
pub const DEFAULT_MAX_COLLISIONS: u64 = 10_000_000;

/// Default time between contact checks of `collision.contact = "fixed_step"` (s): 1 ms, the
/// order of an explicit scheme's step for these grains (a C-3 hop lasts ~0.4 s). The one home
/// of the scene's `collision.check_interval` default.
pub const DEFAULT_CHECK_INTERVAL: f64 = 1e-3;

/// Default longest synchronisation window of the many-grain world (s): 5 ms, a fraction of a
/// C-3 hop (~0.4 s). The one home of the scene's `collision.window_max` default.
pub const DEFAULT_WINDOW_MAX: f64 = 5e-3;

/// A validated scene: everything the simulation needs, defaults filled in.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// The file it came from, with every default filled in (echoed in `summary.json`): each key
    /// the validator defaulted is set to its default, for the keys that apply to the chosen
    /// options (keys that do not apply stay absent, since validation refuses them, e.g. `dt`
    /// under dopri5). Values derived from other keys stay as written: `flow.shear_velocity`
    /// (from the flume), `flow.critical_shear_velocity` (van Rijn; its source is
    /// [`Scene::critical_shear_velocity_source`]), release `u` (the flow velocity), a listed
    /// grain's own diameter and density, and `collision.beta_max` (none). `file.validate()`
    /// gives this same scene. A `list` schedule's releases are read from this file's list
    /// ([`Scene::release`]), with [`Scene::grain`] for a listed grain's unwritten size or
    /// density: to change a scene, change its file and validate it again (editing the fields
    /// of a validated scene is not checked).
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
    /// Release of each grain of the `uniform` and `paper` schedules (jitter not yet applied:
    /// see [`crate::sim::release_state`]); empty for a `list`, whose releases are read from
    /// [`Scene::file`]'s list ([`Scene::release`]): one copy of a long list, not two (issue 12:
    /// 2.6 MB of the 30 000-grain strip).
    releases: Vec<Release>,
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

impl Scene {
    /// Grain `i` (its own size and density with a `list` release, else the scene's).
    pub fn grain_of(&self, i: usize) -> Grain {
        self.release(i).grain.unwrap_or(self.grain)
    }

    /// The release of grain `i` (`i < count`), as validated.
    pub fn release(&self, i: usize) -> Release {
        match (&self.file.grains.release.grain, self.releases.is_empty()) {
            (Some(list), true) => list_release(&list[i], self.grain),
            _ => self.releases[i],
        }
    }

    /// Every grain's release, in grain order ([`Scene::release`]).
    pub fn releases(&self) -> impl ExactSizeIterator<Item = Release> + '_ {
        (0..self.count).map(|i| self.release(i))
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
