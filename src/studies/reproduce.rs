//! `saltation reproduce`: the paper's Figs. 11–13 and regressions (Eqs. 15–16), single- versus
//! multi-particle, from one command.
//!
//! The matrix (the paper simulates "six different particles under four different flow
//! conditions" without listing them; the project's choice, `docs/model.md` §7): particles
//! `D ∈ {2, 4, 6} mm × s ∈ {1.08, 1.78}`, flows `T* ∈ {1, 2, 4, 8}` with
//! `u* = u*c √(1 + T*)` (u*c from van Rijn's Shields curve), H = 0.05 m and the slope from
//! `u* = √(g R_h S0)`, B = 0.30 m. Each condition runs the paper's scene (30 grains, 10 s)
//! with grain–grain collisions on (multi) and off (single); the Table 1 runs C-1..C-6 run
//! the same way with their printed u*, u*c and slope. Runs go in parallel (rayon); each run's
//! random streams depend only on the seed, so the report does not depend on the thread count.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use super::readings::Reading;
use super::sweep::{run_in_memory, RunSpec, Sweep, SweepError};
use super::{NoProgress, ProgressSink};
use crate::analysis::bootstrap::{self, Bootstrap, Interval, PowerLawIntervals};
use crate::analysis::figures::{self, Point, Series};
use crate::analysis::published::{self, Published};
use crate::analysis::{FitError, PowerLawFit};
use crate::io::{write_atomic, write_json_atomic, OutputError, RunSummary};
use crate::physics::{numbers, Fluid, Grain};
use crate::scene::{CollisionSection, Scene, SceneError, SceneFile};
use crate::sim::{simulate_scene, Progress, SimError};

/// The paper's scene, the template of every run.
pub const PAPER_SCENE: &str = include_str!("../../scenes/paper-multi.toml");

/// The paper's coefficients: Eq. 15 (SH/D) and Eq. 16 (SV/u*), as `(a, b, c)`.
pub const PAPER_EQ15: (f64, f64, f64) = (1.112, 0.325, 0.511);
/// See [`PAPER_EQ15`].
pub const PAPER_EQ16: (f64, f64, f64) = (3.019, 0.163, 0.193);

/// Flume of the paper (m): width and depth.
const FLUME_WIDTH: f64 = 0.30;
const FLUME_DEPTH: f64 = 0.05;

/// Why `reproduce` failed. A run of the matrix that fails is not an error of the
/// reproduction: it is reported in [`RunRow::error`] and left out of the fits.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReproduceError {
    /// A generated scene was invalid (a bug: the matrix is fixed).
    #[error("generated scene for {label}")]
    Scene {
        /// The condition.
        label: String,
        /// Why the scene was refused.
        #[source]
        source: SceneError,
    },
    /// A regression could not be fitted.
    #[error("fit of {what}")]
    Fit {
        /// The statistic fitted, e.g. `SH/D (mean)`.
        what: &'static str,
        /// Why the fit was refused.
        #[source]
        source: FitError,
    },
    /// The run drawn as Fig. 11 (the paper scene under run C-3, collisions on) failed.
    #[error("the run {label} of Fig. 11")]
    Fig11 {
        /// The condition.
        label: String,
        /// Why the run stopped.
        #[source]
        source: SimError,
    },
    /// Writing an output failed.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// Drawing a figure failed.
    #[error(transparent)]
    Figure(#[from] figures::FigureError),
    /// Every run of the matrix failed (or no seed was asked for).
    #[error("no run of the matrix succeeded")]
    NoRuns,
    /// The matrix could not be built as a sweep (a bug: the matrix is fixed).
    #[error("the matrix as a sweep")]
    Sweep(#[from] SweepError),
}

/// Default number of seeds of `reproduce` (`--seeds`): see [`Options::seeds`]. Six: the
/// bootstrap's 95 % interval of a mean covers at 0.934 with six normal replicates (0.876 at
/// four, 0.920 at five, 0.943 at eight; `tests/sweep.rs`), and the README's first command
/// stays within 10 s on two cores (one seed of the matrix costs about 2.5 s of CPU: 7.6 s of
/// wall time for six, 10.2 s for eight, measured 13 Dec 2026). The report quotes the coverage
/// it measures at its own number of seeds, so its intervals are read at their real level.
pub const DEFAULT_SEEDS: usize = 6;

/// Settings of a reproduction.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Output directory.
    pub out: PathBuf,
    /// Seed of every run.
    pub seed: u64,
    /// A reduced matrix for smoke tests: 8 conditions of the matrix (D = 4, 6 mm, s = 1.78,
    /// T* = 1, 2, 4, 8) and run C-3, 3 s each. With 4 conditions one runaway (uncapped β) left
    /// 3 points for a 3-coefficient fit and the whole reproduction failed (session 3).
    pub quick: bool,
    /// Cap of β (`None`: the paper's lognormal, uncapped).
    pub beta_max: Option<f64>,
    /// Number of seeds: every run is repeated with seeds `seed, seed + 1, …`; each condition's
    /// statistics are means over its seeds, and the fits and ratios get bootstrap intervals
    /// over seeds (none below [`bootstrap::MIN_REPLICATES`]). Default [`DEFAULT_SEEDS`].
    pub seeds: usize,
    /// The bootstrap of the intervals.
    pub bootstrap: Bootstrap,
    /// A reading of the paper's text to run instead of the default model
    /// ([`super::readings`]; `None`: the default). Its `collision.*` keys apply to the multi
    /// runs only.
    pub reading: Option<Reading>,
    /// Where `saltation study readings` wrote its `readings.json`, quoted in the report's
    /// section "Why our heights differ from the paper" (`None`: `out/readings`).
    pub readings_dir: Option<PathBuf>,
}

impl Options {
    /// The defaults, writing into `out`: seed 1, [`DEFAULT_SEEDS`] seeds, the full matrix, β
    /// uncapped.
    pub fn new(out: impl Into<PathBuf>) -> Self {
        Self {
            out: out.into(),
            seed: 1,
            quick: false,
            beta_max: None,
            seeds: DEFAULT_SEEDS,
            bootstrap: Bootstrap::default(),
            reading: None,
            readings_dir: None,
        }
    }
}

/// One condition of the matrix.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Condition {
    /// `D2-s1.08-T1` or a Table 1 run name.
    pub label: String,
    /// Grain diameter (m).
    pub d: f64,
    /// Specific gravity.
    pub s: f64,
    /// Shear velocity (m/s).
    pub u_star: f64,
    /// Critical shear velocity (m/s).
    pub u_star_c: f64,
    /// Bed slope.
    pub slope: f64,
    /// Whether it belongs to the regression matrix (Table 1 runs do not).
    pub in_matrix: bool,
}

/// The matrix of conditions (and the Table 1 runs).
pub fn conditions(quick: bool) -> Vec<Condition> {
    let fluid = Fluid::default();
    let rh = FLUME_WIDTH * FLUME_DEPTH / (FLUME_WIDTH + 2.0 * FLUME_DEPTH);
    let (ds, ss, ts): (&[f64], &[f64], &[f64]) = if quick {
        (&[0.004, 0.006], &[1.78], &[1.0, 2.0, 4.0, 8.0])
    } else {
        (&[0.002, 0.004, 0.006], &[1.08, 1.78], &[1.0, 2.0, 4.0, 8.0])
    };
    let mut out = Vec::new();
    for &d in ds {
        for &s in ss {
            let grain = Grain {
                diameter: d,
                density: s * fluid.density,
            };
            let ucrit = numbers::critical_shear_velocity_van_rijn(&grain, &fluid);
            for &t in ts {
                let u = ucrit * (1.0 + t).sqrt();
                out.push(Condition {
                    label: format!("D{}-s{s}-T{t}", d * 1000.0),
                    d,
                    s,
                    u_star: u,
                    u_star_c: ucrit,
                    slope: u * u / (fluid.gravity * rh),
                    in_matrix: true,
                });
            }
        }
    }
    // Table 1, as printed (u* and u*c in cm/s).
    let table1: &[(&str, f64, f64, f64, f64)] = &[
        ("C-1", 1.08, 0.003, 3.32, 1.68),
        ("C-2", 1.08, 0.004, 3.84, 1.68),
        ("C-3", 1.08, 0.005, 4.29, 1.68),
        ("C-4", 1.78, 0.006, 4.70, 4.41),
        ("C-5", 1.08, 0.007, 5.07, 1.68),
        ("C-6", 1.78, 0.008, 5.42, 4.41),
    ];
    for &(run, s, slope, u, uc) in table1 {
        if quick && run != "C-3" {
            continue;
        }
        out.push(Condition {
            label: run.to_string(),
            d: 0.006,
            s,
            u_star: u / 100.0,
            u_star_c: uc / 100.0,
            slope,
            in_matrix: false,
        });
    }
    out
}

/// The scene of a condition: the paper scene with its grain and flow, collisions on or off.
pub fn scene_for(
    c: &Condition,
    seed: u64,
    collisions: bool,
    duration: f64,
    trajectories: bool,
    beta_max: Option<f64>,
) -> Result<Scene, ReproduceError> {
    let mut f = SceneFile::parse(PAPER_SCENE).map_err(|source| ReproduceError::Scene {
        label: c.label.clone(),
        source,
    })?;
    f.seed = Some(seed);
    f.duration = Some(duration);
    f.grains.diameter = Some(c.d);
    f.grains.density = Some(c.s * 1000.0);
    f.flow.shear_velocity = Some(c.u_star);
    f.flow.critical_shear_velocity = Some(c.u_star_c);
    f.flow.slope = Some(c.slope);
    f.flow.depth = Some(FLUME_DEPTH);
    if !collisions {
        f.collision = CollisionSection::default();
    } else {
        f.collision.beta_max = beta_max;
    }
    if trajectories {
        f.output.trajectories = Some(true);
        f.output.dt_out = Some(2e-3);
    }
    f.validate().map_err(|source| ReproduceError::Scene {
        label: c.label.clone(),
        source,
    })
}

/// The statistics of one run (dimensionless). In a row of [`RunRow`] with several seeds:
/// the means over the successful seeds, and `hops` and `collisions` their sums.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RunStats {
    /// SH/D: mean over the counted hops of all grains.
    pub sh_mean: f64,
    /// SH/D: 95th percentile.
    pub sh_p95: f64,
    /// SH/D: largest hop.
    pub sh_max: f64,
    /// SV/u*: mean.
    pub sv_mean: f64,
    /// Counted hops (in a mean over seeds, [`mean_stats`]: their total over the seeds).
    pub hops: usize,
    /// Grain–grain collisions (in a mean over seeds: their total over the seeds; report.md
    /// shows the mean per seed).
    pub collisions: u64,
    /// Share of collisions with β > 1; `None` (`null`) without a collision (in a mean over
    /// seeds: the mean over the seeds that had collisions; `None` if none had).
    pub beta_gt_1_fraction: Option<f64>,
}

/// The statistics of a run from its summary (what `summary.json` holds).
fn stats_of_summary(s: &RunSummary, _ustar: f64) -> RunStats {
    let (sh, sv) = (&s.stats.sh_over_d, &s.stats.sv_over_ustar);
    RunStats {
        sh_mean: sh.mean,
        sh_p95: sh.p95,
        sh_max: sh.max,
        sv_mean: sv.mean,
        hops: sh.n,
        collisions: s.collisions.as_ref().map_or(0, |c| c.count),
        beta_gt_1_fraction: s.collisions.as_ref().and_then(|c| c.beta_gt_1_fraction),
    }
}

/// The means over the successful seeds (`None` if every seed failed).
fn mean_stats(v: &[Option<RunStats>]) -> Option<RunStats> {
    let ok: Vec<&RunStats> = v.iter().flatten().collect();
    if ok.is_empty() {
        return None;
    }
    let n = ok.len() as f64;
    let m = |f: fn(&RunStats) -> f64| ok.iter().map(|s| f(s)).sum::<f64>() / n;
    Some(RunStats {
        sh_mean: m(|s| s.sh_mean),
        sh_p95: m(|s| s.sh_p95),
        sh_max: m(|s| s.sh_max),
        sv_mean: m(|s| s.sv_mean),
        hops: ok.iter().map(|s| s.hops).sum(),
        collisions: ok.iter().map(|s| s.collisions).sum(),
        beta_gt_1_fraction: {
            let with: Vec<f64> = ok.iter().filter_map(|s| s.beta_gt_1_fraction).collect();
            (!with.is_empty()).then(|| with.iter().sum::<f64>() / with.len() as f64)
        },
    })
}

/// 95 % bootstrap intervals (over seeds) of a condition's mean statistics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StatIntervals {
    /// SH/D mean.
    pub sh_mean: Option<Interval>,
    /// SH/D 95th percentile.
    pub sh_p95: Option<Interval>,
    /// SH/D largest hop.
    pub sh_max: Option<Interval>,
    /// SV/u* mean.
    pub sv_mean: Option<Interval>,
}

impl StatIntervals {
    fn of(v: &[Option<RunStats>], boot: &Bootstrap) -> Self {
        let ok: Vec<&RunStats> = v.iter().flatten().collect();
        let iv = |f: fn(&RunStats) -> f64| boot.mean(&ok.iter().map(|s| f(s)).collect::<Vec<_>>());
        Self {
            sh_mean: iv(|s| s.sh_mean),
            sh_p95: iv(|s| s.sh_p95),
            sh_max: iv(|s| s.sh_max),
            sv_mean: iv(|s| s.sv_mean),
        }
    }
}

/// The paper's matrix as a sweep: per condition a multi point (2i) and a single point
/// (2i + 1, `collision = {}`), over `seeds`.
fn matrix_sweep(
    conds: &[Condition],
    duration: f64,
    beta_max: Option<f64>,
    seeds: Vec<u64>,
    reading: Option<&Reading>,
) -> Result<Sweep, ReproduceError> {
    let base: toml::Table = PAPER_SCENE.parse().expect("the paper scene parses");
    let f = toml::Value::Float;
    let mut points = Vec::with_capacity(2 * conds.len());
    for c in conds {
        let common = vec![
            ("duration".to_string(), f(duration)),
            ("grains.diameter".to_string(), f(c.d)),
            ("grains.density".to_string(), f(c.s * 1000.0)),
            ("flow.shear_velocity".to_string(), f(c.u_star)),
            ("flow.critical_shear_velocity".to_string(), f(c.u_star_c)),
            ("flow.slope".to_string(), f(c.slope)),
            ("flow.depth".to_string(), f(FLUME_DEPTH)),
        ];
        let mut multi = common.clone();
        if let Some(b) = beta_max {
            multi.push(("collision.beta_max".to_string(), f(b)));
        }
        let mut single = common;
        for (key, value) in reading.map_or(&[][..], |r| &r.overrides[..]) {
            multi.push((key.clone(), value.clone()));
            if !key.starts_with("collision.") {
                single.push((key.clone(), value.clone()));
            }
        }
        single.push((
            "collision".to_string(),
            toml::Value::Table(toml::Table::new()),
        ));
        points.push(multi);
        points.push(single);
    }
    Ok(Sweep::from_points(&base, points, seeds)?)
}

/// The multi/single ratio of `pick` over the matrix: per condition the ratio of its means over
/// seeds, summarised over the conditions, with a bootstrap interval of the mean that resamples
/// the seeds (the same seeds for both runs of a condition: they share their releases).
fn ratio_summary(
    matrix: &[&[Vec<Option<RunStats>>; 2]],
    pick: fn(&RunStats) -> f64,
    pick_single: fn(&RunStats) -> f64,
    n_seeds: usize,
    boot: &Bootstrap,
) -> RatioSummary {
    let values: Vec<[Vec<Option<f64>>; 2]> = matrix
        .iter()
        .map(|[m, s]| {
            [
                m.iter().map(|x| x.map(|st| pick(&st))).collect(),
                s.iter().map(|x| x.map(|st| pick_single(&st))).collect(),
            ]
        })
        .collect();
    let ratios_at = |idx: &[usize]| -> Vec<f64> {
        values
            .iter()
            .filter_map(|[m, s]| {
                Some(bootstrap::resampled_mean(m, idx)? / bootstrap::resampled_mean(s, idx)?)
            })
            .collect()
    };
    let all: Vec<usize> = (0..n_seeds).collect();
    let v = ratios_at(&all);
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let mut reps = Vec::with_capacity(boot.resamples);
    if n_seeds < bootstrap::MIN_REPLICATES {
        return RatioSummary {
            mean,
            min: v.iter().copied().fold(f64::INFINITY, f64::min),
            max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            ci: None,
        };
    }
    boot.for_each_resample(n_seeds, |idx| {
        let r = ratios_at(idx);
        reps.push(if r.is_empty() {
            f64::NAN
        } else {
            r.iter().sum::<f64>() / r.len() as f64
        });
    });
    RatioSummary {
        mean,
        min: v.iter().copied().fold(f64::INFINITY, f64::min),
        max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ci: boot.interval(mean, &mut reps, n_seeds),
    }
}

/// One row of `report.json`'s `runs`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunRow {
    /// The condition.
    #[serde(flatten)]
    pub condition: Condition,
    /// D*.
    pub d_star: f64,
    /// T*.
    pub t_star: f64,
    /// With grain–grain collisions: means over the successful seeds; `None` if every seed
    /// failed (see `failures`).
    pub multi: Option<RunStats>,
    /// Without.
    pub single: Option<RunStats>,
    /// 95 % intervals of `multi`'s means, over seeds (`None` below 4 seeds).
    pub multi_ci: StatIntervals,
    /// The same for `single`.
    pub single_ci: StatIntervals,
    /// Successful seeds: `[multi, single]`.
    pub seeds_ok: [usize; 2],
    /// The first failed run, if one failed (multi before single, then by seed); in
    /// `report.json` its text, `multi: <error>` or `single: <error>`.
    pub error: Option<RunFailure>,
    /// Every failed run of the condition.
    pub failures: Vec<RunFailure>,
}

/// Which of a condition's two runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RunKind {
    /// Grain–grain collisions on.
    Multi,
    /// Grain–grain collisions off.
    Single,
}

impl RunKind {
    /// `multi` or `single`.
    pub fn name(self) -> &'static str {
        match self {
            RunKind::Multi => "multi",
            RunKind::Single => "single",
        }
    }
}

impl std::fmt::Display for RunKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A run of the matrix that stopped with an error: left out of the fits and listed in the
/// report. Its text (`Display`, and its form in `report.json`) is `<kind>: <error chain>`.
#[derive(Debug, Clone, PartialEq)]
pub struct RunFailure {
    /// The condition.
    pub label: String,
    /// Which of its runs.
    pub kind: RunKind,
    /// Its seed.
    pub seed: u64,
    /// Why it stopped.
    pub error: SimError,
}

impl std::fmt::Display for RunFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.kind, crate::error_chain(&self.error))
    }
}

impl Serialize for RunFailure {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// A ratio multi/single summarised over the conditions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RatioSummary {
    /// Mean over the conditions.
    pub mean: f64,
    /// Smallest.
    pub min: f64,
    /// Largest.
    pub max: f64,
    /// 95 % bootstrap interval of `mean`, resampling seeds (`None` below 4 seeds).
    pub ci: Option<Interval>,
}

/// `report.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Crate version.
    pub version: &'static str,
    /// First seed.
    pub seed: u64,
    /// Number of seeds (`seed`, `seed + 1`, …).
    pub seeds: usize,
    /// The bootstrap of the intervals.
    pub bootstrap: Bootstrap,
    /// The measured coverage of that bootstrap's interval of a mean at `seeds` replicates
    /// (1 000 synthetic normal ensembles; `None` below 4 seeds, where no interval is given).
    pub bootstrap_coverage: Option<f64>,
    /// Reduced matrix?
    pub quick: bool,
    /// Cap of β the multi runs had, if one was set (`--beta-max`, or the reading's
    /// `collision.beta_max`, which overrides it; `null`: none).
    pub beta_max: Option<f64>,
    /// Fits of the multi-particle runs of the matrix.
    pub fits: Fits,
    /// The same fits of the single-particle runs.
    pub fits_single: Fits,
    /// `fits` with 95 % bootstrap intervals of a, b and c over seeds.
    pub fits_ci: FitsCi,
    /// `fits_single` with its intervals.
    pub fits_single_ci: FitsCi,
    /// The paper's coefficients.
    pub paper: serde_json::Value,
    /// Multi/single ratios of each statistic over the matrix.
    pub single_vs_multi: Ratios,
    /// The SH statistic whose fit lies closest to Eq. 15 (RMS of ln(ours/paper) over the
    /// matrix), with that distance for each statistic.
    pub closest_to_paper: serde_json::Value,
    /// The reading of the paper's text run (`null`: the default model; [`super::readings`]).
    pub reading: Option<String>,
    /// Distance of our statistics from each published regression.
    pub published: Vec<PublishedDistance>,
    /// The paper's regressions over our single-particle statistics, run by run.
    pub lead: Lead,
    /// Per condition.
    pub runs: Vec<RunRow>,
    /// Wall time of the whole reproduction (s); the only field that varies between runs.
    pub wall_seconds: f64,
}

/// The four fits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Fits {
    /// SH/D mean over hops.
    pub sh_mean: PowerLawFit,
    /// SH/D 95th percentile.
    pub sh_p95: PowerLawFit,
    /// SH/D largest hop.
    pub sh_max: PowerLawFit,
    /// SV/u* mean.
    pub sv_mean: PowerLawFit,
}

/// The four fits with their bootstrap intervals.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FitsCi {
    /// SH/D mean over hops.
    pub sh_mean: PowerLawIntervals,
    /// SH/D 95th percentile.
    pub sh_p95: PowerLawIntervals,
    /// SH/D largest hop.
    pub sh_max: PowerLawIntervals,
    /// SV/u* mean.
    pub sv_mean: PowerLawIntervals,
}

impl FitsCi {
    /// The fits alone.
    pub fn plain(&self) -> Fits {
        Fits {
            sh_mean: self.sh_mean.fit,
            sh_p95: self.sh_p95.fit,
            sh_max: self.sh_max.fit,
            sv_mean: self.sv_mean.fit,
        }
    }
}

/// The four ratios.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ratios {
    /// SH mean.
    pub sh_mean: RatioSummary,
    /// SH p95.
    pub sh_p95: RatioSummary,
    /// SH max.
    pub sh_max: RatioSummary,
    /// SV mean.
    pub sv_mean: RatioSummary,
    /// Multi mean SH over single 95th percentile: the comparison the paper's sentence may
    /// make (issue 14's lead).
    pub sh_mean_over_single_p95: RatioSummary,
    /// Multi mean SH over the single run's largest hop.
    pub sh_mean_over_single_max: RatioSummary,
}

/// Runs the reproduction and writes `fig11.png`, `fig12.png`, `fig13.png`, `report.json`
/// and `report.md` into `opts.out`.
pub fn reproduce(opts: &Options) -> Result<Report, ReproduceError> {
    reproduce_with_progress(opts, &NoProgress)
}

/// [`reproduce`], reporting to `progress`: `2 × conditions × seeds + 1` steps of `"runs"`
/// (each simulation, then the figures).
pub fn reproduce_with_progress(
    opts: &Options,
    progress: &dyn ProgressSink,
) -> Result<Report, ReproduceError> {
    let start = Instant::now();
    let mut report = compute(opts, progress)?;
    std::fs::create_dir_all(&opts.out).map_err(|source| OutputError::Io {
        path: opts.out.clone(),
        source,
    })?;
    draw(opts, &report)?;
    progress.inc(1);
    progress.finish();
    report.wall_seconds = start.elapsed().as_secs_f64();
    let readings = read_readings_summary(
        &opts
            .readings_dir
            .clone()
            .unwrap_or_else(|| opts.out.join("readings")),
    );
    write_json_atomic(&opts.out.join("report.json"), &report)?;
    write_atomic(
        &opts.out.join("report.md"),
        markdown(&report, readings.as_ref()).as_bytes(),
    )?;
    Ok(report)
}

/// The reproduction's numbers, without writing anything (the figures need [`reproduce`]):
/// what [`super::readings`] runs once per reading. `progress` gets `2 × conditions × seeds`
/// steps of runs (its `start`, not its `finish`).
pub fn compute(opts: &Options, progress: &dyn ProgressSink) -> Result<Report, ReproduceError> {
    let start = Instant::now();
    let duration = if opts.quick { 3.0 } else { 10.0 };
    let conds = conditions(opts.quick);
    let fluid = Fluid::default();
    if opts.seeds == 0 {
        return Err(ReproduceError::NoRuns);
    }
    let seeds: Vec<u64> = (0..opts.seeds as u64)
        .map(|k| opts.seed.wrapping_add(k))
        .collect();
    // The matrix as a sweep: every condition's two points, multi (2i) then single (2i + 1),
    // each with every seed; the same scenes `saltation sweep` would run.
    let sweep = matrix_sweep(
        &conds,
        duration,
        opts.beta_max,
        seeds.clone(),
        opts.reading.as_ref(),
    )?;
    let runs: Vec<&RunSpec> = sweep.runs.iter().collect();
    progress.start(runs.len() as u64 + 1, "runs");
    let results = run_in_memory(&sweep, &runs, progress, &Progress::new());
    let n_seeds = seeds.len();
    // results[(2i + kind)·n_seeds + j]: condition i, kind (0 multi, 1 single), seed j.
    let per_seed = |i: usize, kind: usize| -> Vec<Result<RunStats, SimError>> {
        (0..n_seeds)
            .map(|j| {
                results[(2 * i + kind) * n_seeds + j]
                    .as_ref()
                    .map(|sum| stats_of_summary(sum, conds[i].u_star))
                    .map_err(Clone::clone)
            })
            .collect()
    };
    let mut rows = Vec::with_capacity(conds.len());
    let mut samples = Vec::with_capacity(conds.len());
    for (i, c) in conds.iter().enumerate() {
        let grain = Grain {
            diameter: c.d,
            density: c.s * fluid.density,
        };
        let (m, s) = (per_seed(i, 0), per_seed(i, 1));
        let mut failures = Vec::new();
        for (kind, runs) in [(RunKind::Multi, &m), (RunKind::Single, &s)] {
            for (j, r) in runs.iter().enumerate() {
                if let Err(e) = r {
                    failures.push(RunFailure {
                        label: c.label.clone(),
                        kind,
                        seed: seeds[j],
                        error: e.clone(),
                    });
                }
            }
        }
        let ok = |v: &[Result<RunStats, SimError>]| -> Vec<Option<RunStats>> {
            v.iter().map(|r| r.as_ref().ok().copied()).collect()
        };
        let (m, s) = (ok(&m), ok(&s));
        rows.push(RunRow {
            condition: c.clone(),
            d_star: numbers::d_star(&grain, &fluid),
            t_star: numbers::transport_stage(c.u_star, c.u_star_c),
            multi: mean_stats(&m),
            single: mean_stats(&s),
            multi_ci: StatIntervals::of(&m, &opts.bootstrap),
            single_ci: StatIntervals::of(&s, &opts.bootstrap),
            seeds_ok: [m.iter().flatten().count(), s.iter().flatten().count()],
            error: failures.first().cloned(),
            failures,
        });
        samples.push([m, s]);
    }
    let boot = &opts.bootstrap;
    let fit = |pick: fn(&RunStats) -> f64,
               multi: bool,
               what: &'static str|
     -> Result<PowerLawIntervals, ReproduceError> {
        let (mut d, mut t, mut y) = (Vec::new(), Vec::new(), Vec::new());
        for (r, smp) in rows.iter().zip(&samples) {
            if !r.condition.in_matrix {
                continue;
            }
            let row: Vec<Option<f64>> = smp[usize::from(!multi)]
                .iter()
                .map(|x| x.map(|st| pick(&st)))
                .collect();
            if row.iter().all(Option::is_none) {
                continue;
            }
            d.push(r.d_star);
            t.push(r.t_star);
            y.push(row);
        }
        if y.is_empty() {
            return Err(ReproduceError::NoRuns);
        }
        bootstrap::power_law(&d, &t, &y, boot)
            .map_err(|source| ReproduceError::Fit { what, source })
    };
    let fits_for = |multi: bool| -> Result<FitsCi, ReproduceError> {
        Ok(FitsCi {
            sh_mean: fit(|s| s.sh_mean, multi, "SH/D (mean)")?,
            sh_p95: fit(|s| s.sh_p95, multi, "SH/D (95th percentile)")?,
            sh_max: fit(|s| s.sh_max, multi, "SH/D (max)")?,
            sv_mean: fit(|s| s.sv_mean, multi, "SV/u* (mean)")?,
        })
    };
    let fits_ci = fits_for(true)?;
    let fits_single_ci = fits_for(false)?;
    let (fits, fits_single) = (fits_ci.plain(), fits_single_ci.plain());
    let matrix: Vec<&[Vec<Option<RunStats>>; 2]> = rows
        .iter()
        .zip(&samples)
        .filter(|(r, _)| r.condition.in_matrix)
        .map(|(_, s)| s)
        .collect();
    let ratio = |pick: fn(&RunStats) -> f64| ratio_summary(&matrix, pick, pick, n_seeds, boot);
    let ratios = Ratios {
        sh_mean: ratio(|s| s.sh_mean),
        sh_p95: ratio(|s| s.sh_p95),
        sh_max: ratio(|s| s.sh_max),
        sv_mean: ratio(|s| s.sv_mean),
        sh_mean_over_single_p95: ratio_summary(&matrix, |s| s.sh_mean, |s| s.sh_p95, n_seeds, boot),
        sh_mean_over_single_max: ratio_summary(&matrix, |s| s.sh_mean, |s| s.sh_max, n_seeds, boot),
    };
    // Distance of each SH fit from Eq. 15 over the matrix points.
    let matrix_pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.condition.in_matrix)
        .map(|r| (r.d_star, r.t_star))
        .collect();
    let distance = |f: &PowerLawFit| {
        let (a, b, c) = PAPER_EQ15;
        (matrix_pts
            .iter()
            .map(|&(d, t)| (f.predict(d, t) / (a * d.powf(b) * t.powf(c))).ln().powi(2))
            .sum::<f64>()
            / matrix_pts.len() as f64)
            .sqrt()
    };
    let dists = [
        ("sh_mean", distance(&fits.sh_mean)),
        ("sh_p95", distance(&fits.sh_p95)),
        ("sh_max", distance(&fits.sh_max)),
    ];
    let closest = dists
        .iter()
        .min_by(|x, y| x.1.total_cmp(&y.1))
        .expect("three")
        .0;
    let published = published_distances(&rows);
    let lead = lead_of(&rows);
    Ok(Report {
        version: env!("CARGO_PKG_VERSION"),
        seed: opts.seed,
        seeds: opts.seeds,
        bootstrap: opts.bootstrap,
        bootstrap_coverage: (opts.seeds >= bootstrap::MIN_REPLICATES)
            .then(|| bootstrap::measured_coverage(&opts.bootstrap, opts.seeds, 1000, 7)),
        quick: opts.quick,
        // The cap the multi runs had: the reading's key overrides `--beta-max`
        // ([`matrix_sweep`]; trial 10: `beta-cap-1` reported `null`).
        beta_max: opts
            .reading
            .as_ref()
            .and_then(|rd| {
                rd.overrides
                    .iter()
                    .rev()
                    .find(|(k, _)| k == "collision.beta_max")
                    .and_then(|(_, v)| v.as_float())
            })
            .or(opts.beta_max),
        reading: opts.reading.as_ref().map(|r| r.name.clone()),
        fits,
        fits_single,
        fits_ci,
        fits_single_ci,
        paper: serde_json::json!({
            "sh": {"a": PAPER_EQ15.0, "b": PAPER_EQ15.1, "c": PAPER_EQ15.2, "equation": 15},
            "sv": {"a": PAPER_EQ16.0, "b": PAPER_EQ16.1, "c": PAPER_EQ16.2, "equation": 16},
            "sh_multi_over_single": [2.0, 2.5],
            "sv_multi_below_single": true,
        }),
        single_vs_multi: ratios,
        closest_to_paper: serde_json::json!({
            "statistic": closest,
            "rms_log_distance": {"sh_mean": dists[0].1, "sh_p95": dists[1].1, "sh_max": dists[2].1},
        }),
        published,
        lead,
        runs: rows,
        wall_seconds: start.elapsed().as_secs_f64(),
    })
}

/// Figs. 11–13 and the published-regressions figure of a computed report.
fn draw(opts: &Options, report: &Report) -> Result<(), ReproduceError> {
    let rows = &report.runs;
    let fits = &report.fits;
    let closest = report.closest_to_paper["statistic"]
        .as_str()
        .unwrap_or("sh_mean");
    let duration = if opts.quick { 3.0 } else { 10.0 };
    // Figures.
    let pick_sh: (Pick, PickCi) = match closest {
        "sh_p95" => (|s| s.sh_p95, |c| c.sh_p95),
        "sh_max" => (|s| s.sh_max, |c| c.sh_max),
        _ => (|s| s.sh_mean, |c| c.sh_mean),
    };
    let sh_fit = match closest {
        "sh_p95" => fits.sh_p95,
        "sh_max" => fits.sh_max,
        _ => fits.sh_mean,
    };
    let sh_name = match closest {
        "sh_p95" => "95th percentile of the hops",
        "sh_max" => "largest hop",
        _ => "mean over the hops",
    };
    type Pick = fn(&RunStats) -> f64;
    type PickCi = fn(&StatIntervals) -> Option<Interval>;
    let points = |(pick, pick_ci): (Pick, PickCi), multi: bool| -> Vec<Point> {
        rows.iter()
            .filter(|r| r.condition.in_matrix)
            .filter_map(|r| {
                let (st, ci) = if multi {
                    (r.multi?, &r.multi_ci)
                } else {
                    (r.single?, &r.single_ci)
                };
                Some(Point {
                    d_star: r.d_star,
                    t_star: r.t_star,
                    value: pick(&st),
                    interval: pick_ci(ci).map(|i| (i.lo, i.hi)),
                })
            })
            .collect()
    };
    figures::regression(
        &opts.out.join("fig12.png"),
        "Fig. 12: saltation height against flow transport parameter",
        &format!("SH/D ({sh_name})"),
        &points(pick_sh, true),
        &points(pick_sh, false),
        &sh_fit,
        PAPER_EQ15,
        "paper Eq. 15",
    )?;
    figures::regression(
        &opts.out.join("fig13.png"),
        "Fig. 13: saltation velocity against flow transport parameter",
        "SV/u* (mean over the hops)",
        &points((|s| s.sv_mean, |c| c.sv_mean), true),
        &points((|s| s.sv_mean, |c| c.sv_mean), false),
        &fits.sv_mean,
        PAPER_EQ16,
        "paper Eq. 16",
    )?;
    published_figure(&opts.out.join("fig_published.png"), rows)?;
    fig11(opts, duration)?;
    Ok(())
}

/// How far our statistics lie from a published regression: RMS of `ln(ours/theirs)` over the
/// matrix conditions (`None`: no condition had the statistic).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PublishedDistance {
    /// The regression's key.
    pub regression: &'static str,
    /// Its citation.
    pub name: &'static str,
    /// Where it was fitted.
    pub validity: &'static str,
    /// Mean SH/D of the multi-particle runs.
    pub sh_multi: Option<f64>,
    /// Mean SH/D of the single-particle runs.
    pub sh_single: Option<f64>,
    /// Mean SV/u* of the multi-particle runs.
    pub sv_multi: Option<f64>,
    /// Mean SV/u* of the single-particle runs.
    pub sv_single: Option<f64>,
}

/// The regression's prediction at a row's condition.
fn at_of(r: &RunRow) -> published::At {
    published::At {
        d_star: r.d_star,
        t_star: r.t_star,
        s: r.condition.s,
        d: r.condition.d,
        u_star: r.condition.u_star,
        g: Fluid::default().gravity,
    }
}

fn published_distances(rows: &[RunRow]) -> Vec<PublishedDistance> {
    let matrix: Vec<&RunRow> = rows.iter().filter(|r| r.condition.in_matrix).collect();
    Published::ALL
        .iter()
        .map(|&p| {
            let d = |multi: bool, sh: bool| {
                published::rms_log_distance(matrix.iter().filter_map(|r| {
                    let st = if multi { r.multi? } else { r.single? };
                    let at = at_of(r);
                    Some(if sh {
                        (st.sh_mean, p.sh_over_d(&at))
                    } else {
                        (st.sv_mean, p.sv_over_ustar(&at))
                    })
                }))
            };
            PublishedDistance {
                regression: p.key(),
                name: p.name(),
                validity: p.validity(),
                sh_multi: d(true, true),
                sh_single: d(false, true),
                sv_multi: d(true, false),
                sv_single: d(false, false),
            }
        })
        .collect()
}

/// A quotient of the paper's regression over one of our statistics, with its 95 % interval
/// (from the statistic's interval over seeds: the quotient is monotone in it).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LeadRow {
    /// The condition.
    pub label: String,
    /// Eq. 15 over our single-particle 95th percentile of SH/D.
    pub eq15_over_single_p95: Option<f64>,
    /// Its interval.
    pub eq15_over_single_p95_ci: Option<Interval>,
    /// Eq. 15 over our single-particle largest hop.
    pub eq15_over_single_max: Option<f64>,
    /// Eq. 16 over our single-particle mean SV/u*.
    pub eq16_over_single_sv: Option<f64>,
    /// Its interval.
    pub eq16_over_single_sv_ci: Option<Interval>,
}

/// The lead of issue 14, recomputed: is the paper's "2–2.5 times the single-particle model"
/// the ratio of its multi-particle regression to a single-particle model's highest hops?
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Lead {
    /// The Table 1 runs (C-1…C-6).
    pub table1: Vec<LeadRow>,
    /// Eq. 15 / single p95 over the regression matrix: smallest and largest.
    pub matrix_eq15_over_single_p95: Option<(f64, f64)>,
}

fn lead_of(rows: &[RunRow]) -> Lead {
    let row = |r: &RunRow| {
        let at = at_of(r);
        let eq15 = Published::LeeYouLin2002.sh_over_d(&at);
        let eq16 = Published::LeeYouLin2002.sv_over_ustar(&at);
        let inv = |num: f64, ci: Option<Interval>| {
            ci.filter(|i| i.lo > 0.0).map(|i| Interval {
                estimate: num / i.estimate,
                lo: num / i.hi,
                hi: num / i.lo,
            })
        };
        LeadRow {
            label: r.condition.label.clone(),
            eq15_over_single_p95: r.single.map(|s| eq15 / s.sh_p95),
            eq15_over_single_p95_ci: inv(eq15, r.single_ci.sh_p95),
            eq15_over_single_max: r.single.map(|s| eq15 / s.sh_max),
            eq16_over_single_sv: r.single.map(|s| eq16 / s.sv_mean),
            eq16_over_single_sv_ci: inv(eq16, r.single_ci.sv_mean),
        }
    };
    let table1 = rows
        .iter()
        .filter(|r| !r.condition.in_matrix)
        .map(row)
        .collect();
    let m: Vec<f64> = rows
        .iter()
        .filter(|r| r.condition.in_matrix)
        .filter_map(|r| row(r).eq15_over_single_p95)
        .collect();
    Lead {
        table1,
        matrix_eq15_over_single_p95: (!m.is_empty()).then(|| {
            (
                m.iter().copied().fold(f64::INFINITY, f64::min),
                m.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            )
        }),
    }
}

/// Our mean SH/D and SV/u* against each published regression's prediction.
fn published_figure(path: &Path, rows: &[RunRow]) -> Result<(), ReproduceError> {
    let matrix: Vec<&RunRow> = rows.iter().filter(|r| r.condition.in_matrix).collect();
    let panel = |sh: bool| -> Vec<Series> {
        let mut out = Vec::new();
        for (k, p) in Published::ALL.iter().enumerate() {
            for multi in [true, false] {
                let points = matrix
                    .iter()
                    .filter_map(|r| {
                        let st = if multi { r.multi? } else { r.single? };
                        let at = at_of(r);
                        Some(if sh {
                            (p.sh_over_d(&at), st.sh_mean)
                        } else {
                            (p.sv_over_ustar(&at), st.sv_mean)
                        })
                    })
                    .collect();
                out.push(Series {
                    label: format!("{}: {}", p.name(), if multi { "multi" } else { "single" }),
                    color: k,
                    filled: multi,
                    points,
                });
            }
        }
        out
    };
    figures::ours_vs_predicted(
        path,
        "Our means against published regressions (matrix conditions)",
        &[
            ("predicted SH/D", "our mean SH/D", panel(true)),
            ("predicted SV/u*", "our mean SV/u*", panel(false)),
        ],
    )?;
    Ok(())
}

/// Fig. 11: the paper scene under run C-3, its first 2 s.
fn fig11(opts: &Options, duration: f64) -> Result<(), ReproduceError> {
    let c3 = conditions(true)
        .into_iter()
        .find(|c| c.label == "C-3")
        .expect("C-3 is in every matrix");
    let scene = scene_for(
        &c3,
        opts.seed,
        true,
        duration.min(10.0),
        true,
        opts.beta_max,
    )?;
    let out = simulate_scene(&scene).map_err(|source| ReproduceError::Fig11 {
        label: c3.label.clone(),
        source,
    })?;
    let (d, crest) = (
        scene.grain.diameter,
        scene.bed.geometry.takeoff_height(scene.grain.diameter),
    );
    let t_max = 2.0;
    let grains: Vec<Vec<(f64, f64)>> = out
        .run
        .grains
        .iter()
        .map(|g| {
            g.trajectory
                .iter()
                .filter(|p| p.t <= t_max)
                .map(|p| (p.x, (p.z - crest) * 1000.0))
                .collect()
        })
        .collect();
    let at = |g: usize, t: f64| -> Option<(f64, f64)> {
        let tr = &out.run.grains[g].trajectory;
        let k = tr.partition_point(|p| p.t < t);
        let p = tr.get(k.min(tr.len().saturating_sub(1)))?;
        Some((p.x, (p.z - crest) * 1000.0))
    };
    let hits: Vec<(f64, f64)> = out
        .collisions
        .iter()
        .filter(|c| c.t <= t_max)
        .filter_map(|c| {
            let (a, b) = (at(c.a, c.t)?, at(c.b, c.t)?);
            Some((0.5 * (a.0 + b.0), 0.5 * (a.1 + b.1)))
        })
        .collect();
    let _ = d;
    figures::trajectories(
        &opts.out.join("fig11.png"),
        "Fig. 11: 30 grains, multi-particle model (run C-3), first 2 s",
        &grains,
        &hits,
    )?;
    Ok(())
}

fn markdown(r: &Report, readings: Option<&serde_json::Value>) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let iv = |i: Option<Interval>| {
        i.map_or_else(
            || "–".to_string(),
            |i| format!("[{:.3}, {:.3}]", i.lo, i.hi),
        )
    };
    let f = |x: &PowerLawIntervals| {
        let p = &x.fit;
        format!(
            "{:.3} ± {:.3} | {} | {:.3} ± {:.3} | {} | {:.3} ± {:.3} | {} | {:.3} | {}",
            p.a,
            p.se_a,
            iv(x.a),
            p.b,
            p.se_b,
            iv(x.b),
            p.c,
            p.se_c,
            iv(x.c),
            p.r,
            p.n
        )
    };
    let _ = writeln!(
        s,
        "# Reproduction of Lee, You & Lin (2002): regressions and single vs multi\n"
    );
    let _ = writeln!(
        s,
        "saltation {}, {} seed{} from {}{}, β {}. Generated by `saltation reproduce`; every number here is in `report.json`.\n",
        r.version,
        r.seeds,
        if r.seeds == 1 { "" } else { "s" },
        r.seed,
        if r.quick { ", **quick (reduced) matrix**" } else { "" },
        beta_ran(r).text()
    );
    if let Some(name) = &r.reading {
        let keys = super::readings::preset(name).map_or(String::new(), |rd| {
            rd.overrides
                .iter()
                .map(|(k, v)| format!("`{k} = {v}`"))
                .collect::<Vec<_>>()
                .join(", ")
        });
        let _ = writeln!(
            s,
            "**Reading `{name}`** of the paper's text, not the default model (docs/model.md §5.4): {}. Where this report speaks of the paper's β, the reading's keys override it.\n",
            if keys.is_empty() { "no keys".to_string() } else { keys }
        );
    }
    let _ = writeln!(
        s,
        "## Eq. 15 and Eq. 16: `Y = a D*^b T*^c` fitted to the multi-particle runs\n"
    );
    let _ = writeln!(
        s,
        "Each condition's statistic is its mean over the seeds. `±`: the regression's standard \
         error; `[lo, hi]`: a 95 % bootstrap interval over seeds ({} resamples, expanded \
         percentile; none below 4 seeds; docs/model.md §11). {}\n",
        r.bootstrap.resamples,
        r.bootstrap_coverage.map_or_else(
            || "With fewer than 4 seeds there are no intervals.".to_string(),
            |c| format!(
                "Measured now, the coverage of this interval of a mean at {} seeds is {:.3} \
                 (1 000 synthetic normal ensembles): read the intervals as {:.0} % ones.",
                r.seeds,
                c,
                100.0 * c
            )
        )
    );
    let _ = writeln!(
        s,
        "| Y | a | 95 % | b | 95 % | c | 95 % | R' | n |\n|---|---|---|---|---|---|---|---|---|"
    );
    let (p15, p16) = (PAPER_EQ15, PAPER_EQ16);
    let _ = writeln!(
        s,
        "| **paper Eq. 15**, SH/D | {} | | {} | | {} | | | |",
        p15.0, p15.1, p15.2
    );
    let _ = writeln!(s, "| SH/D, mean over hops | {} |", f(&r.fits_ci.sh_mean));
    let _ = writeln!(s, "| SH/D, 95th percentile | {} |", f(&r.fits_ci.sh_p95));
    let _ = writeln!(s, "| SH/D, largest hop | {} |", f(&r.fits_ci.sh_max));
    let _ = writeln!(
        s,
        "| **paper Eq. 16**, SV/u* | {} | | {} | | {} | | | |",
        p16.0, p16.1, p16.2
    );
    let _ = writeln!(s, "| SV/u*, mean | {} |\n", f(&r.fits_ci.sv_mean));
    let _ = writeln!(s, "Single-particle runs, the same fits:\n\n| Y | a | 95 % | b | 95 % | c | 95 % | R' | n |\n|---|---|---|---|---|---|---|---|---|");
    let _ = writeln!(s, "| SH/D, mean | {} |", f(&r.fits_single_ci.sh_mean));
    let _ = writeln!(
        s,
        "| SH/D, 95th percentile | {} |",
        f(&r.fits_single_ci.sh_p95)
    );
    let _ = writeln!(s, "| SH/D, largest hop | {} |", f(&r.fits_single_ci.sh_max));
    let _ = writeln!(s, "| SV/u*, mean | {} |\n", f(&r.fits_single_ci.sv_mean));
    let d = &r.closest_to_paper["rms_log_distance"];
    let _ = writeln!(
        s,
        "Closest to Eq. 15 (RMS of ln(ours/paper) over the matrix): **{}** (mean {:.3}, p95 {:.3}, max {:.3}).\n",
        r.closest_to_paper["statistic"].as_str().unwrap_or("?"),
        d["sh_mean"].as_f64().unwrap_or(f64::NAN),
        d["sh_p95"].as_f64().unwrap_or(f64::NAN),
        d["sh_max"].as_f64().unwrap_or(f64::NAN)
    );
    let _ = writeln!(s, "## Multi / single (the paper: SH 2–2.5 ×, SV lower)\n\nPer condition the ratio of its means over seeds; the mean over the matrix with a 95 % bootstrap interval (resampling seeds, the same seeds for a condition's two runs), and the smallest and largest condition.\n\n| statistic | mean | 95 % | min | max |\n|---|---|---|---|---|");
    for (name, x) in [
        ("SH mean", r.single_vs_multi.sh_mean),
        ("SH p95", r.single_vs_multi.sh_p95),
        ("SH max", r.single_vs_multi.sh_max),
        ("SV mean", r.single_vs_multi.sv_mean),
        (
            "SH mean multi / SH p95 single",
            r.single_vs_multi.sh_mean_over_single_p95,
        ),
        (
            "SH mean multi / SH max single",
            r.single_vs_multi.sh_mean_over_single_max,
        ),
    ] {
        let _ = writeln!(
            s,
            "| {name} | {:.3} | {} | {:.3} | {:.3} |",
            x.mean,
            iv(x.ci),
            x.min,
            x.max
        );
    }
    let _ = writeln!(s, "\n## The Table 1 runs (paper scene, 30 grains)\n\nMeans over the seeds that succeeded (their number in the fourth column; the others are listed below).\n\n| run | D* | T* | seeds multi/single | SH/D mean multi | single | SH/D max multi | single | SV/u* multi | single | collisions per seed |\n|---|---|---|---|---|---|---|---|---|---|---|");
    for row in r.runs.iter().filter(|x| !x.condition.in_matrix) {
        let g = |x: Option<RunStats>, p: fn(&RunStats) -> f64| {
            x.map_or("failed".to_string(), |v| format!("{:.2}", p(&v)))
        };
        let _ = writeln!(
            s,
            "| {} | {:.1} | {:.2} | {}/{} | {} | {} | {} | {} | {} | {} | {} |",
            row.condition.label,
            row.d_star,
            row.t_star,
            row.seeds_ok[0],
            row.seeds_ok[1],
            g(row.multi, |v| v.sh_mean),
            g(row.single, |v| v.sh_mean),
            g(row.multi, |v| v.sh_max),
            g(row.single, |v| v.sh_max),
            g(row.multi, |v| v.sv_mean),
            g(row.single, |v| v.sv_mean),
            // `collisions` of a mean is the total over its seeds (trial 10: the column showed
            // that total under a header that says means).
            row.multi.map_or("failed".to_string(), |v| format!(
                "{:.1}",
                v.collisions as f64 / row.seeds_ok[0].max(1) as f64
            ))
        );
    }
    let failed: Vec<_> = r
        .runs
        .iter()
        .flat_map(|x| {
            x.failures
                .iter()
                .map(|e| format!("- {} (seed {}): {e}", x.condition.label, e.seed))
        })
        .collect();
    if !failed.is_empty() {
        let _ = writeln!(
            s,
            "\n## Failed runs (left out of the fits)\n\nEach run below stopped with the error \
             it names. A runaway: with the paper's uncapped lognormal β (σ_ln = 1.761), about \
             3.5 % of collisions draw β > 17; one such draw multiplies the pair's normal relative \
             velocity by β and can launch a grain at tens of m/s, and a run stops when a grain \
             passes max(1000 u*, 10 m/s, 10 × the fastest release speed), far beyond anything a grain reaches in water (rerun \
             with `--beta-max 1` to cap β). A release overlap: in a weak flow a grain of an \
             earlier batch can still sit at the inlet when the next batch is released onto it; \
             such a pair would never be seen to collide, so the run is refused.\n\n{}",
            failed.join("\n")
        );
    }
    let _ = writeln!(
        s,
        "\n## Where we agree and where we do not\n\n{}",
        discussion(r)
    );
    let _ = writeln!(
        s,
        "\n## Why our heights differ from the paper\n\n{}",
        why_section(r, readings)
    );
    let _ = writeln!(s, "\nWall time: {:.1} s.", r.wall_seconds);
    s
}

/// `dir/readings.json`, if `saltation study readings` has written one there.
fn read_readings_summary(dir: &Path) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(dir.join("readings.json")).ok()?;
    // A file that is there but unreadable is reported as such (an empty object).
    Some(serde_json::from_str(&text).unwrap_or_else(|_| serde_json::json!({})))
}

/// The section "Why our heights differ from the paper": the lead (the paper's regressions
/// over our single-particle statistics), the published regressions, and the readings study's
/// findings when its report sits beside this one.
fn why_section(r: &Report, readings: Option<&serde_json::Value>) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let iv = |i: Option<Interval>| {
        i.map_or_else(|| "–".into(), |i| format!("[{:.2}, {:.2}]", i.lo, i.hi))
    };
    let num = |x: Option<f64>| x.map_or_else(|| "–".into(), |v| format!("{v:.2}"));
    let _ = writeln!(
        s,
        "**The paper's comparison.** \"The saltation heights obtained in this model were about \
         2–2.5 times the values calculated by a single particle saltation model\" may compare \
         its multi-particle regression with a single-particle model's highest hops. Eq. 15 over \
         our single-particle statistics, run by run (95 % intervals over seeds):\n\n\
         | run | Eq. 15 / single p95 SH | 95 % | Eq. 15 / single max SH | Eq. 16 / single mean SV | 95 % |\n\
         |---|---|---|---|---|---|"
    );
    for row in &r.lead.table1 {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} |",
            row.label,
            num(row.eq15_over_single_p95),
            iv(row.eq15_over_single_p95_ci),
            num(row.eq15_over_single_max),
            num(row.eq16_over_single_sv),
            iv(row.eq16_over_single_sv_ci)
        );
    }
    let p95: Vec<f64> = r
        .lead
        .table1
        .iter()
        .filter_map(|x| x.eq15_over_single_p95)
        .collect();
    let sv: Vec<f64> = r
        .lead
        .table1
        .iter()
        .filter_map(|x| x.eq16_over_single_sv)
        .collect();
    let range = |v: &[f64]| {
        (
            v.iter().copied().fold(f64::INFINITY, f64::min),
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    };
    if !p95.is_empty() {
        let (lo, hi) = range(&p95);
        let (slo, shi) = range(&sv);
        let holds = lo >= 1.8 && hi <= 2.7;
        // One run (the quick reproduction has C-3 only) is a value, not a range.
        let span = |lo: f64, hi: f64| {
            if format!("{lo:.2}") == format!("{hi:.2}") {
                format!("{lo:.2}")
            } else {
                format!("{lo:.2}–{hi:.2}")
            }
        };
        let runs = if p95.len() == 1 {
            "Over the one Table 1 run"
        } else {
            "Over the Table 1 runs"
        };
        let _ = writeln!(
            s,
            "\n{runs} Eq. 15 is {} × our single-particle 95th \
             percentile{}, and Eq. 16 is {} × our single-particle mean SV. {}",
            span(lo, hi),
            r.lead
                .matrix_eq15_over_single_p95
                .map_or(String::new(), |(a, b)| format!(
                    " ({} over the matrix)",
                    span(a, b)
                )),
            span(slo, shi),
            if holds {
                "So the lead holds: the paper's multi-particle heights are about 2–2.5 times a \
                 single-particle model's high hops, and our single-grain velocities are close to \
                 theirs. Read this way, the paper's factor says little about collisions."
            } else {
                "So the lead does not hold in the 2–2.5 band at every run; see the readings \
                 below for what else moves the ratio."
            }
        );
    }
    let _ = writeln!(
        s,
        "\n**Published regressions** (`fig_published.png`): RMS of ln(ours/theirs) of the mean \
         SH/D and SV/u* over the matrix.\n\n\
         | regression | fitted to | SH multi | SH single | SV multi | SV single |\n|---|---|---|---|---|---|"
    );
    for p in &r.published {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} |",
            p.name,
            p.validity,
            num(p.sh_multi),
            num(p.sh_single),
            num(p.sv_multi),
            num(p.sv_single)
        );
    }
    let _ = writeln!(
        s,
        "\nNone of these was fitted to grains as light as s = 1.08; van Rijn's height grows as \
         D*^0.7 and lies far above every model at our D* = 18–118, outside its sand range."
    );
    if readings.is_some_and(|v| v.get("summary_md").is_none()) {
        let _ = writeln!(
            s,
            "\n**Readings of the paper's text**: `readings/readings.json` exists but could not be \
             read (corrupt, or from another version); run `saltation study readings` again."
        );
        return s;
    }
    match readings
        .and_then(|v| v.get("summary_md"))
        .and_then(|v| v.as_str())
    {
        Some(md) => {
            let _ = writeln!(
                s,
                "\n**Readings of the paper's text** (from `readings/readings.json`, written by \
                 `saltation study readings`; its own settings are in that file):\n\n{md}"
            );
        }
        None => {
            let _ = writeln!(
                s,
                "\n**Readings of the paper's text**: run `saltation study readings --out \
                 <this directory>/readings`, then this command again, to have its findings here."
            );
        }
    }
    s
}

/// The honest paragraph, written from the numbers.
fn discussion(r: &Report) -> String {
    let sh = r.single_vs_multi.sh_mean;
    let sv = r.single_vs_multi.sv_mean;
    let f = &r.fits.sh_mean;
    let mut out = format!(
        "Our multi-particle fit of mean SH/D has b = {:.2} and c = {:.2} (paper 0.325 and 0.511). \
         SV/u* has b = {:.2} and c = {:.2} (paper 0.163 and 0.193). ",
        f.b, f.c, r.fits.sv_mean.b, r.fits.sv_mean.c
    );
    // What β can do in this run: the paper's uncapped lognormal adds energy in about 42 % of
    // draws; a cap at or below 1 never does.
    let beta = beta_ran(r);
    let capped = !beta.adds_energy();
    let energy = match beta {
        _ if capped => format!("With β {}, no collision adds kinetic energy.", beta.text()),
        BetaRan::Lognormal { cap: None } => {
            "Its β > 1 draws (about 42 % under the paper's lognormal) do add energy.".to_string()
        }
        BetaRan::Lognormal { cap: Some(_) } => {
            format!("Its β > 1 draws (β {}) do add energy.", beta.text())
        }
        BetaRan::Constant { .. } => format!("With β {}, every collision adds energy.", beta.text()),
    };
    if sh.mean < 1.5 {
        out += &format!(
            "Grain–grain collisions change the mean saltation height by a factor of {:.2}{} \
             (range over the conditions {:.2}–{:.2}), far from the paper's 2–2.5. In this model a collision \
             redistributes momentum between two hopping grains. It does not by itself lift \
             grains higher on average. {energy} ",
            sh.mean,
            ci_text(sh.ci),
            sh.min,
            sh.max
        );
    } else {
        out += &format!(
            "Collisions raise the mean saltation height by {:.2} ×{} (range over the conditions \
             {:.2}–{:.2}); the paper reports 2–2.5 ×. ",
            sh.mean,
            ci_text(sh.ci),
            sh.min,
            sh.max
        );
    }
    let smax = r.single_vs_multi.sh_max;
    // Multi runs of the matrix whose largest hop is at least `frac` × the highest a grain's
    // bottom can be above the crests under the surface: H − Δ − D = H/D − 1.2 (in D).
    let reaching = |frac: f64, strictly: bool| {
        r.runs
            .iter()
            .filter(|x| x.condition.in_matrix)
            .filter(|x| {
                let limit = frac * (FLUME_DEPTH / x.condition.d - 1.2);
                x.multi
                    .is_some_and(|m| m.sh_max > limit || !strictly && m.sh_max == limit)
            })
            .count()
    };
    let at_surface = reaching(0.97, false);
    let n_matrix = r
        .runs
        .iter()
        .filter(|x| x.condition.in_matrix && x.multi.is_some())
        .count();
    // Under a reading without a surface nothing bounds the largest hop at the flume's depth
    // (trial 10: the report said it "reaches the water surface" there too).
    let where_it_goes = if surface_absent(r) {
        let above = reaching(1.0, true);
        format!(
            "with no water surface in this reading, the largest hop of {above} of {n_matrix} \
             multi runs rises above the flume's depth (SH/D > H/D − 1.2), so the ratio measures \
             a few far flights, not the saltation"
        )
    } else {
        format!(
            "in {at_surface} of {n_matrix} multi runs the largest hop reaches the water surface \
             (SH/D = H/D − 1.2), so the ratio measures the depth, not the saltation"
        )
    };
    out +=
        &format!(
        "The abstract speaks of the *maximum* saltation height. The largest hop of a multi run is \
         {:.2} × the single run's on average (range {:.2}–{:.2}), but that statistic is dominated \
         by a few grains {} by collisions: {where_it_goes}. Of our three SH statistics, {} comes \
         closest to Eq. 15's coefficients. ",
        smax.mean,
        smax.min,
        smax.max,
        if capped { "sent up" } else { "flung up by large-β draws" },
        match r.closest_to_paper["statistic"].as_str() {
            Some("sh_p95") => "the 95th percentile",
            Some("sh_max") => "the largest hop",
            _ => "the mean",
        }
    );
    out += &format!(
        "The saltation velocity ratio multi/single is {:.2}{} on average ({}: the paper says \
         multi < single). The paper's single-particle and bed models are only cited (Lee & Hsu \
         1994; Lee et al. 2000), and so are its six particles and four flows. We reconstructed \
         them from the literature (`docs/model.md`), so the magnitudes can differ for reasons \
         outside the collision model: bed restitution and friction, lift, and the flows chosen. \
         Nothing here was tuned towards the paper's numbers.",
        sv.mean,
        ci_text(sv.ci),
        if sv.mean < 1.0 {
            "agreeing"
        } else {
            "disagreeing"
        }
    );
    out
}

/// What β was in a report's multi runs: the reading's `collision` keys over `--beta-max`
/// over the paper's lognormal (the reading's keys come last in [`matrix_sweep`]).
#[derive(Debug, Clone, Copy, PartialEq)]
enum BetaRan {
    /// Eq. 10's lognormal, capped at `cap` if one was set.
    Lognormal { cap: Option<f64> },
    /// `collision.beta = "constant"` at `beta`, capped at `cap` if one was set.
    Constant { beta: f64, cap: Option<f64> },
}

impl BetaRan {
    /// The largest β a collision can have.
    fn largest(self) -> f64 {
        match self {
            BetaRan::Lognormal { cap } => cap.unwrap_or(f64::INFINITY),
            BetaRan::Constant { beta, cap } => cap.map_or(beta, |c| beta.min(c)),
        }
    }

    /// Whether a collision can add kinetic energy (β > 1).
    fn adds_energy(self) -> bool {
        self.largest() > 1.0
    }

    /// As report.md's first line says it: "from the paper's lognormal, uncapped", "capped at
    /// 1", "constant at 0.7019".
    fn text(self) -> String {
        match self {
            BetaRan::Lognormal { cap: None } => "from the paper's lognormal, uncapped".to_string(),
            BetaRan::Lognormal { cap: Some(b) } => format!("capped at {b}"),
            BetaRan::Constant { .. } => format!("constant at {}", self.largest()),
        }
    }
}

/// The value of `key` in the report's reading, if it sets it.
fn reading_key(r: &Report, key: &str) -> Option<toml::Value> {
    let reading = super::readings::preset(r.reading.as_deref()?)?;
    let (_, v) = reading.overrides.iter().rev().find(|(k, _)| k == key)?;
    Some(v.clone())
}

/// [`BetaRan`] of a report. `r.beta_max` is already the cap that ran ([`compute`]).
fn beta_ran(r: &Report) -> BetaRan {
    let constant = reading_key(r, "collision.beta").and_then(|v| v.as_str().map(str::to_string));
    match (
        constant.as_deref(),
        reading_key(r, "collision.beta_constant"),
    ) {
        (Some("constant"), Some(b)) => BetaRan::Constant {
            beta: b.as_float().unwrap_or(f64::NAN),
            cap: r.beta_max,
        },
        _ => BetaRan::Lognormal { cap: r.beta_max },
    }
}

/// Whether the report's reading has no water surface (`flow.surface = "absent"`).
fn surface_absent(r: &Report) -> bool {
    reading_key(r, "flow.surface").is_some_and(|v| v.as_str() == Some("absent"))
}

/// ` (95 % interval lo–hi)`, or nothing without an interval.
fn ci_text(ci: Option<Interval>) -> String {
    ci.map_or_else(String::new, |i| {
        format!(" (95 % interval {:.2}–{:.2})", i.lo, i.hi)
    })
}

/// Output directory default of the command.
pub fn default_out() -> &'static Path {
    Path::new("figures")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A failed run reads `<kind>: <error chain>` in report.md and report.json, as the
    /// string it was before failures became values.
    #[test]
    fn a_run_failure_reads_kind_then_error_chain() {
        let error = SimError::Runaway {
            particle: 3,
            t: 1.5,
            speed: 12.0,
            beta: 20.0,
        };
        let f = RunFailure {
            label: "C-1".into(),
            kind: RunKind::Single,
            seed: 1,
            error: error.clone(),
        };
        let text = format!("single: {}", crate::error_chain(&error));
        assert_eq!(f.to_string(), text);
        assert_eq!(
            serde_json::to_value(&f).unwrap(),
            serde_json::Value::String(text)
        );
        assert_eq!(RunKind::Multi.to_string(), "multi");
    }
}
