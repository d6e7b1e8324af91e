//! The files of one run: `summary.json` ([`RunSummary`]), `hops.csv`, `collisions.csv` and
//! `trajectories.csv`, written as one set ([`write_run`]).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::spill::{csv_header, GrainSpill};
use super::{OutputError, OutputSet, RUN_FILES};
use crate::analysis::sketch::{StreamingSummary, EXACT_UP_TO};
use crate::analysis::Summary;
use crate::physics::{numbers, DragLaw};
use crate::scene::{IntegratorChoice, Scene, SceneFile};
use crate::sim::{
    replay, CollisionRecord, CollisionStats, GrainEnd, HopRecord, RecordSink, RunCounters,
    RunOutput, TrajectorySample, WorldOutput,
};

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
        // Each counted hop with its own grain's diameter: SH/D and SL/D of a mixed-size scene
        // normalise every grain by its own D.
        let mut b = HopStatsBuilder::new(scene.flow.shear_velocity, EXACT_UP_TO);
        for g in &out.grains {
            for h in g.hops.iter().filter(|h| h.counted) {
                b.push(g.diameter, h.sh, h.sl, h.sv, h.duration);
            }
        }
        Self::with(scene, &b, out.counters(), wall_seconds)
    }

    /// The summary of a scene's run from its hop statistics and counters.
    /// The summary a run of `scene` has before it has run: no hops, zero counters (and, with a
    /// collision model, zero collisions). Its fields are those of every summary of the scene's
    /// runs, which is what a sweep's merge reads as columns
    /// ([`crate::studies::merge::check_fits`]).
    pub fn before_running(scene: &Scene) -> Self {
        let b = HopStatsBuilder::new(scene.flow.shear_velocity, EXACT_UP_TO);
        let mut s = Self::with(scene, &b, RunCounters::default(), 0.0);
        if scene.collision.is_some() {
            s.collisions = Some(CollisionStats::default());
        }
        s
    }

    fn with(
        scene: &Scene,
        stats: &HopStatsBuilder,
        counters: RunCounters,
        wall_seconds: f64,
    ) -> Self {
        let (stats, stats_physical) = stats.finish();
        Self {
            version: env!("CARGO_PKG_VERSION"),
            scene: scene.file.clone(),
            seed: scene.seed,
            integrator: scene.integrator,
            numbers: Numbers::of(scene),
            stats,
            stats_physical,
            counters: SummaryCounters {
                run: counters,
                wall_seconds,
            },
            collisions: None,
        }
    }
}

/// The statistics of `summary.json`, one counted hop at a time, in grain order (each grain's
/// hops in time order), in bounded memory ([`StreamingSummary`]): bit-identical to the
/// statistics of all the values up to the exact limit, sketched beyond it.
#[derive(Debug, Clone)]
pub struct HopStatsBuilder {
    ustar: f64,
    /// SH/D, SL/D, SV/u*, SH, SL, SV, duration.
    cols: [StreamingSummary; 7],
}

impl HopStatsBuilder {
    /// For a scene of shear velocity `ustar` (m/s), quantiles exact up to `exact_up_to`
    /// counted hops.
    pub fn new(ustar: f64, exact_up_to: usize) -> Self {
        Self {
            ustar,
            cols: std::array::from_fn(|_| StreamingSummary::with_exact_limit(exact_up_to)),
        }
    }

    /// Adds a counted hop of a grain of diameter `d` (m): SH, SL (m), SV (m/s), duration (s).
    pub fn push(&mut self, d: f64, sh: f64, sl: f64, sv: f64, duration: f64) {
        let v = [sh / d, sl / d, sv / self.ustar, sh, sl, sv, duration];
        for (c, x) in self.cols.iter_mut().zip(v) {
            c.push(x);
        }
    }

    /// The dimensionless and the physical statistics.
    pub fn finish(&self) -> (HopStats, HopStatsPhysical) {
        let s: Vec<Summary> = self.cols.iter().map(StreamingSummary::finish).collect();
        (
            HopStats {
                sh_over_d: s[0],
                sl_over_d: s[1],
                sv_over_ustar: s[2],
            },
            HopStatsPhysical {
                sh: s[3],
                sl: s[4],
                sv: s[5],
                duration: s[6],
            },
        )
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
    let mut w = RunWriter::new(set, scene)?;
    replay(world, &mut w);
    w.finish(world.stats.clone(), wall_seconds).map(|_| ())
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

/// Bytes of each grain-ordered file's rows held in memory before they spill to disk.
const SPILL_BUDGET: usize = 8 << 20;

/// Bytes of a hop's payload in the spill: counted (1), D, SH, SL, SV, duration (5 × 8).
const HOP_PAYLOAD: usize = 41;

/// The files of a run, written while it runs: a [`RecordSink`] that streams `collisions.csv`
/// as collisions are resolved and `hops.csv` and `trajectories.csv` through bounded buffers
/// (rows held up to 8 MB per file, then spilled to hidden files of the set's staging directory
/// and merged into grain order at the end), and computes the summary's statistics on the way
/// ([`HopStatsBuilder`]). [`RunWriter::finish`] writes the rest; the files are the same bytes
/// as [`write_run_into`] of the run held in memory. The caller commits the set.
///
/// A write error is kept and returned by [`RunWriter::finish`] (the sink's calls cannot fail);
/// the records after it are dropped.
pub struct RunWriter<'a> {
    set: &'a OutputSet,
    scene: &'a Scene,
    hops: GrainSpill,
    trajectories: Option<GrainSpill>,
    collisions: Option<(PathBuf, csv::Writer<BufWriter<File>>)>,
    collision_rows: u64,
    counters: RunCounters,
    exact_up_to: usize,
    error: Option<OutputError>,
}

impl<'a> RunWriter<'a> {
    /// A writer into `set` for a run of `scene`. The set must declare the files the run
    /// writes (`summary.json`, `hops.csv`, and `collisions.csv` with a collision model,
    /// `trajectories.csv` when the scene asks), as [`RUN_FILES`] does.
    pub fn new(set: &'a OutputSet, scene: &'a Scene) -> Result<Self, OutputError> {
        // Only the files this run writes need be declared (as `write_run_into` always did).
        set.check_declared("hops.csv")?;
        set.check_declared("summary.json")?;
        if scene.trajectories_dt.is_some() {
            set.check_declared("trajectories.csv")?;
        }
        let collisions = match scene.collision {
            Some(_) => {
                let p = set.dir().join("collisions.csv");
                let f = set.create("collisions.csv")?;
                Some((p, csv::Writer::from_writer(BufWriter::new(f))))
            }
            None => None,
        };
        Ok(Self {
            set,
            scene,
            hops: GrainSpill::new(set.dir().join("hops.csv"), HOP_PAYLOAD, SPILL_BUDGET),
            trajectories: scene
                .trajectories_dt
                .map(|_| GrainSpill::new(set.dir().join("trajectories.csv"), 0, SPILL_BUDGET)),
            collisions,
            collision_rows: 0,
            counters: RunCounters::default(),
            exact_up_to: EXACT_UP_TO,
            error: None,
        })
    }

    /// Quantiles exact up to `n` counted hops instead of [`EXACT_UP_TO`] (to test the sketched
    /// regime, and memory past it, on short runs).
    pub fn with_exact_limit(mut self, n: usize) -> Self {
        self.exact_up_to = n;
        self
    }

    /// Holds at most about `bytes` of each grain-ordered file's rows in memory (8 MB by
    /// default) before spilling them; call before the run (rows taken are dropped).
    pub fn with_spill_budget(mut self, bytes: usize) -> Self {
        self.hops = GrainSpill::new(self.set.dir().join("hops.csv"), HOP_PAYLOAD, bytes);
        if self.trajectories.is_some() {
            self.trajectories = Some(GrainSpill::new(
                self.set.dir().join("trajectories.csv"),
                0,
                bytes,
            ));
        }
        self
    }

    /// Spill files made so far for `hops.csv` (0 while its rows fit the in-memory budget).
    pub fn hop_spills(&self) -> usize {
        self.hops.spilled()
    }

    /// Hop rows taken so far.
    pub fn hop_rows(&self) -> u64 {
        self.hops.rows()
    }

    /// Writes `hops.csv`, `trajectories.csv` and `summary.json` (with `stats` when the scene
    /// has a collision model) and returns the summary.
    pub fn finish(
        self,
        stats: CollisionStats,
        wall_seconds: f64,
    ) -> Result<RunSummary, OutputError> {
        if let Some(e) = self.error {
            return Err(e);
        }
        if let Some((p, w)) = self.collisions {
            let mut f = w
                .into_inner()
                .map_err(|e| OutputError::encode(&p, e.into_error()))?;
            if self.collision_rows == 0 {
                // No collision: the header alone (the encoder writes it with the first row).
                let header = csv_header(&p, &CollisionRecord::default())?;
                f.write_all(&header).map_err(|source| OutputError::Io {
                    path: p.clone(),
                    source,
                })?;
            }
            f.flush()
                .map_err(|source| OutputError::Io { path: p, source })?;
        }
        // A grain-ordered file with no rows still gets its header.
        let mut hops = self.hops;
        hops.header_from(&HopRecord::default())?;
        let mut trajectories = self.trajectories;
        if let Some(t) = &mut trajectories {
            t.header_from(&TrajectorySample::default())?;
        }
        let mut b = HopStatsBuilder::new(self.scene.flow.shear_velocity, self.exact_up_to);
        hops.finish(|_, p| {
            if p[0] != 0 {
                let f = |k: usize| {
                    f64::from_le_bytes(p[1 + 8 * k..9 + 8 * k].try_into().expect("8 bytes"))
                };
                b.push(f(0), f(1), f(2), f(3), f(4));
            }
        })?;
        if let Some(t) = trajectories {
            t.finish(|_, _| {})?;
        }
        let mut summary = RunSummary::with(self.scene, &b, self.counters, wall_seconds);
        if self.scene.collision.is_some() {
            summary.collisions = Some(stats);
        }
        self.set.write_json("summary.json", &summary)?;
        Ok(summary)
    }
}

impl RecordSink for RunWriter<'_> {
    fn hops(&mut self, grain: usize, diameter: f64, hops: &[HopRecord]) {
        self.counters.add_hops(hops);
        let mut payload = [0u8; HOP_PAYLOAD];
        for h in hops {
            if self.error.is_some() {
                return;
            }
            payload[0] = u8::from(h.counted);
            for (k, v) in [diameter, h.sh, h.sl, h.sv, h.duration].iter().enumerate() {
                payload[1 + 8 * k..9 + 8 * k].copy_from_slice(&v.to_le_bytes());
            }
            if let Err(e) = self.hops.push(grain, &payload, h) {
                self.error = Some(e);
            }
        }
    }

    fn samples(&mut self, grain: usize, samples: &[TrajectorySample]) {
        let Some(t) = &mut self.trajectories else {
            return;
        };
        for s in samples {
            if self.error.is_some() {
                return;
            }
            if let Err(e) = t.push(grain, &[], s) {
                self.error = Some(e);
            }
        }
    }

    fn collision(&mut self, c: &CollisionRecord) {
        if self.error.is_some() {
            return;
        }
        if let Some((p, w)) = &mut self.collisions {
            if let Err(e) = w.serialize(c) {
                self.error = Some(OutputError::encode(p, e));
            }
            self.collision_rows += 1;
        }
    }

    fn grain_done(&mut self, _grain: usize, end: &GrainEnd) {
        self.counters.add_grain(end);
    }
}
