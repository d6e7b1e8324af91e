//! The files of one run: `summary.json` ([`RunSummary`]), `hops.csv`, `collisions.csv` and
//! `trajectories.csv`, written as one set ([`write_run`]).

use std::path::Path;

use serde::Serialize;

use super::{to_csv, OutputError, OutputSet, RUN_FILES};
use crate::analysis::Summary;
use crate::physics::{numbers, DragLaw};
use crate::scene::{IntegratorChoice, Scene, SceneFile};
use crate::sim::{CollisionStats, RunCounters, RunOutput, WorldOutput};

/// Dimensionless numbers of a scene (van Rijn 1984), SI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Numbers {
    /// D* = D [(s − 1) g/ν²]^(1/3).
    pub d_star: f64,
    /// θ = u*²/((s − 1) g D).
    pub theta: f64,
    /// θc from van Rijn's Shields curve.
    pub theta_c_van_rijn: f64,
    /// u*c used for T* (m/s).
    pub critical_shear_velocity: f64,
    /// Where u*c came from: `scene` or `van_rijn_1984`.
    pub critical_shear_velocity_source: &'static str,
    /// T* = (u*² − u*c²)/u*c².
    pub t_star: f64,
    /// Re* = u* D/ν.
    pub re_star: f64,
    /// u* (m/s).
    pub shear_velocity: f64,
    /// z0 of the flow profile (m).
    pub z0: f64,
    /// Settling velocity with the scene's drag law (m/s).
    pub settling_velocity: Option<f64>,
    /// Depth-averaged velocity of the log law over the depth (m/s), with a depth.
    pub mean_velocity: Option<f64>,
}

impl Numbers {
    /// The numbers of a scene.
    pub fn of(scene: &Scene) -> Self {
        let (g, f) = (&scene.grain, &scene.fluid);
        let ustar = scene.flow.shear_velocity;
        let d_star = numbers::d_star(g, f);
        let drag: DragLaw = scene.forces.drag;
        Self {
            d_star,
            theta: numbers::shields(g, f, ustar),
            theta_c_van_rijn: numbers::critical_shields_van_rijn(d_star),
            critical_shear_velocity: scene.critical_shear_velocity,
            critical_shear_velocity_source: scene.critical_shear_velocity_source,
            t_star: numbers::transport_stage(ustar, scene.critical_shear_velocity),
            re_star: numbers::shear_reynolds(g, f, ustar),
            shear_velocity: ustar,
            z0: scene.flow.z0,
            settling_velocity: numbers::settling_velocity(g, f, drag).ok(),
            mean_velocity: scene.flow.mean_velocity(),
        }
    }
}

/// Statistics of the counted hops, dimensionless.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HopStats {
    /// SH/D.
    pub sh_over_d: Summary,
    /// SL/D.
    pub sl_over_d: Summary,
    /// SV/u*.
    pub sv_over_ustar: Summary,
}

/// Statistics of the counted hops, physical (m, m, m/s, s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HopStatsPhysical {
    /// SH (m).
    pub sh: Summary,
    /// SL (m).
    pub sl: Summary,
    /// SV (m/s).
    pub sv: Summary,
    /// Hop duration (s).
    pub duration: Summary,
}

/// The counters of `summary.json`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SummaryCounters {
    /// Run counters.
    #[serde(flatten)]
    pub run: RunCounters,
    /// Wall time of the simulation (s). The only field that differs between two runs of the
    /// same scene and seed.
    pub wall_seconds: f64,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// The crate version that produced it.
    pub version: &'static str,
    /// The scene with every applicable default filled in (`Scene::file`): validating it gives
    /// the same scene, so the file reruns the run; a `--seed` override is written into it.
    pub scene: SceneFile,
    /// The seed used.
    pub seed: u64,
    /// The integrator used.
    pub integrator: IntegratorChoice,
    /// Dimensionless numbers.
    pub numbers: Numbers,
    /// Statistics of the counted hops.
    pub stats: HopStats,
    /// The same, physical.
    pub stats_physical: HopStatsPhysical,
    /// Counters.
    pub counters: SummaryCounters,
    /// Grain–grain collisions (present when the scene has a collision model).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub collisions: Option<CollisionStats>,
}

impl RunSummary {
    /// Summarises a run.
    pub fn of(scene: &Scene, out: &RunOutput, wall_seconds: f64) -> Self {
        let ustar = scene.flow.shear_velocity;
        // Each counted hop with its own grain's diameter: SH/D and SL/D of a mixed-size scene
        // normalise every grain by its own D.
        let counted: Vec<_> = out
            .grains
            .iter()
            .flat_map(|g| g.hops.iter().map(move |h| (g.diameter, h)))
            .filter(|(_, h)| h.counted)
            .collect();
        let col = |f: &dyn Fn(f64, &crate::sim::HopRecord) -> f64| {
            Summary::of(&counted.iter().map(|&(d, h)| f(d, h)).collect::<Vec<_>>())
        };
        Self {
            version: env!("CARGO_PKG_VERSION"),
            scene: scene.file.clone(),
            seed: scene.seed,
            integrator: scene.integrator,
            numbers: Numbers::of(scene),
            stats: HopStats {
                sh_over_d: col(&|d, h| h.sh / d),
                sl_over_d: col(&|d, h| h.sl / d),
                sv_over_ustar: col(&|_, h| h.sv / ustar),
            },
            stats_physical: HopStatsPhysical {
                sh: col(&|_, h| h.sh),
                sl: col(&|_, h| h.sl),
                sv: col(&|_, h| h.sv),
                duration: col(&|_, h| h.duration),
            },
            counters: SummaryCounters {
                run: out.counters(),
                wall_seconds,
            },
            collisions: None,
        }
    }
}

/// Writes `summary.json`, `hops.csv`, `collisions.csv` (with a collision model) and (if the
/// scene asks) `trajectories.csv` into the set (which must declare [`RUN_FILES`]); the caller
/// commits it.
pub fn write_run_into(
    set: &OutputSet,
    scene: &Scene,
    world: &WorldOutput,
    wall_seconds: f64,
) -> Result<(), OutputError> {
    let out = &world.run;
    let mut summary = RunSummary::of(scene, out, wall_seconds);
    if scene.collision.is_some() {
        summary.collisions = Some(world.stats);
    }
    set.write_json("summary.json", &summary)?;
    let p = set.dir().join("hops.csv");
    set.write("hops.csv", &to_csv(&p, out.hops())?)?;
    if scene.collision.is_some() {
        let p = set.dir().join("collisions.csv");
        set.write("collisions.csv", &to_csv(&p, world.collisions.iter())?)?;
    }
    if scene.trajectories_dt.is_some() {
        let p = set.dir().join("trajectories.csv");
        let rows = out.grains.iter().flat_map(|g| g.trajectory.iter());
        set.write("trajectories.csv", &to_csv(&p, rows)?)?;
    }
    Ok(())
}

/// Writes a run's files ([`write_run_into`]) into `dir` as one set that replaces `dir`
/// ([`OutputSet::replace`]): afterwards `dir` holds exactly this run's files, or, on an error,
/// what it held before.
pub fn write_run(
    dir: &Path,
    scene: &Scene,
    world: &WorldOutput,
    wall_seconds: f64,
) -> Result<(), OutputError> {
    let set = OutputSet::replace(dir, RUN_FILES)?;
    write_run_into(&set, scene, world, wall_seconds)?;
    set.commit()
}
