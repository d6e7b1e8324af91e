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

use rayon::prelude::*;
use serde::Serialize;

use super::{NoProgress, ProgressSink};
use crate::analysis::figures::{self, Point};
use crate::analysis::{fit_power_law, FitError, PowerLawFit, Summary};
use crate::io::{write_atomic, write_json_atomic, OutputError};
use crate::physics::{numbers, Fluid, Grain};
use crate::scene::{CollisionSection, Scene, SceneError, SceneFile};
use crate::sim::{simulate_scene, SimError, WorldOutput};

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
    /// Every run of the matrix failed.
    #[error("no run of the matrix succeeded")]
    NoRuns,
}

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

/// The statistics of one run (dimensionless).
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
    /// Counted hops.
    pub hops: usize,
    /// Grain–grain collisions.
    pub collisions: u64,
    /// Share of collisions with β > 1.
    pub beta_gt_1_fraction: f64,
}

fn stats_of(out: &WorldOutput, ustar: f64) -> RunStats {
    let (sh, sv) = out.run.counted_sh_sv(ustar);
    let s = Summary::of(&sh);
    RunStats {
        sh_mean: s.mean,
        sh_p95: s.p95,
        sh_max: s.max,
        sv_mean: Summary::of(&sv).mean,
        hops: sh.len(),
        collisions: out.stats.count,
        beta_gt_1_fraction: out.stats.beta_gt_1_fraction,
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
    /// With grain–grain collisions; `None` if the run failed (see `error`).
    pub multi: Option<RunStats>,
    /// Without.
    pub single: Option<RunStats>,
    /// Why a run failed, if one did (the multi run's failure if both did); in `report.json`
    /// its text, `multi: <error>` or `single: <error>`.
    pub error: Option<RunFailure>,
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
}

/// `report.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Crate version.
    pub version: &'static str,
    /// Seed.
    pub seed: u64,
    /// Reduced matrix?
    pub quick: bool,
    /// Cap of β, if one was set (`null`: the paper's lognormal, uncapped).
    pub beta_max: Option<f64>,
    /// Fits of the multi-particle runs of the matrix.
    pub fits: Fits,
    /// The same fits of the single-particle runs.
    pub fits_single: Fits,
    /// The paper's coefficients.
    pub paper: serde_json::Value,
    /// Multi/single ratios of each statistic over the matrix.
    pub single_vs_multi: Ratios,
    /// The SH statistic whose fit lies closest to Eq. 15 (RMS of ln(ours/paper) over the
    /// matrix), with that distance for each statistic.
    pub closest_to_paper: serde_json::Value,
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
}

/// Runs the reproduction and writes `fig11.png`, `fig12.png`, `fig13.png`, `report.json`
/// and `report.md` into `opts.out`.
pub fn reproduce(opts: &Options) -> Result<Report, ReproduceError> {
    reproduce_with_progress(opts, &NoProgress)
}

/// [`reproduce`], reporting to `progress`: `2 × conditions + 1` steps of `"runs"` (each
/// simulation, then the figures).
pub fn reproduce_with_progress(
    opts: &Options,
    progress: &dyn ProgressSink,
) -> Result<Report, ReproduceError> {
    let start = Instant::now();
    let duration = if opts.quick { 3.0 } else { 10.0 };
    let conds = conditions(opts.quick);
    let fluid = Fluid::default();
    // Every condition's two runs: multi (index 2i), then single (2i + 1).
    let scenes: Vec<Scene> = conds
        .iter()
        .flat_map(|c| [(c, true), (c, false)])
        .map(|(c, multi)| scene_for(c, opts.seed, multi, duration, false, opts.beta_max))
        .collect::<Result<_, _>>()?;
    progress.start(2 * conds.len() as u64 + 1, "runs");
    let results: Vec<Result<RunStats, SimError>> = scenes
        .par_iter()
        .enumerate()
        .map(|(k, scene)| {
            let r = simulate_scene(scene).map(|o| stats_of(&o, conds[k / 2].u_star));
            progress.inc(1);
            r
        })
        .collect();
    let mut rows = Vec::with_capacity(conds.len());
    let mut results = results.into_iter();
    for c in &conds {
        let grain = Grain {
            diameter: c.d,
            density: c.s * fluid.density,
        };
        let (m, s) = (
            results.next().expect("a multi run per condition"),
            results.next().expect("a single run per condition"),
        );
        let failure = |kind, error: &SimError| RunFailure {
            label: c.label.clone(),
            kind,
            error: error.clone(),
        };
        let error = match (&m, &s) {
            (Err(e), _) => Some(failure(RunKind::Multi, e)),
            (_, Err(e)) => Some(failure(RunKind::Single, e)),
            _ => None,
        };
        rows.push(RunRow {
            condition: c.clone(),
            d_star: numbers::d_star(&grain, &fluid),
            t_star: numbers::transport_stage(c.u_star, c.u_star_c),
            multi: m.ok(),
            single: s.ok(),
            error,
        });
    }
    let fit = |pick: fn(&RunStats) -> f64,
               multi: bool,
               what: &'static str|
     -> Result<PowerLawFit, ReproduceError> {
        let pts: Vec<_> = rows
            .iter()
            .filter(|r| r.condition.in_matrix)
            .filter_map(|r| {
                let st = if multi { r.multi } else { r.single }?;
                Some((r.d_star, r.t_star, pick(&st)))
            })
            .collect();
        if pts.is_empty() {
            return Err(ReproduceError::NoRuns);
        }
        let (d, (t, y)): (Vec<f64>, (Vec<f64>, Vec<f64>)) =
            pts.into_iter().map(|(a, b, c)| (a, (b, c))).unzip();
        fit_power_law(&d, &t, &y).map_err(|source| ReproduceError::Fit { what, source })
    };
    let fits_for = |multi: bool| -> Result<Fits, ReproduceError> {
        Ok(Fits {
            sh_mean: fit(|s| s.sh_mean, multi, "SH/D (mean)")?,
            sh_p95: fit(|s| s.sh_p95, multi, "SH/D (95th percentile)")?,
            sh_max: fit(|s| s.sh_max, multi, "SH/D (max)")?,
            sv_mean: fit(|s| s.sv_mean, multi, "SV/u* (mean)")?,
        })
    };
    let fits = fits_for(true)?;
    let fits_single = fits_for(false)?;
    let ratio = |pick: fn(&RunStats) -> f64| {
        let v: Vec<f64> = rows
            .iter()
            .filter(|r| r.condition.in_matrix)
            .filter_map(|r| Some(pick(&r.multi?) / pick(&r.single?)))
            .collect();
        RatioSummary {
            mean: v.iter().sum::<f64>() / v.len() as f64,
            min: v.iter().copied().fold(f64::INFINITY, f64::min),
            max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
    };
    let ratios = Ratios {
        sh_mean: ratio(|s| s.sh_mean),
        sh_p95: ratio(|s| s.sh_p95),
        sh_max: ratio(|s| s.sh_max),
        sv_mean: ratio(|s| s.sv_mean),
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
    std::fs::create_dir_all(&opts.out).map_err(|source| OutputError::Io {
        path: opts.out.clone(),
        source,
    })?;

    // Figures.
    let pick_sh: fn(&RunStats) -> f64 = match closest {
        "sh_p95" => |s| s.sh_p95,
        "sh_max" => |s| s.sh_max,
        _ => |s| s.sh_mean,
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
    let points = |pick: fn(&RunStats) -> f64, multi: bool| -> Vec<Point> {
        rows.iter()
            .filter(|r| r.condition.in_matrix)
            .filter_map(|r| {
                let st = if multi { r.multi } else { r.single }?;
                Some(Point {
                    d_star: r.d_star,
                    t_star: r.t_star,
                    value: pick(&st),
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
        &points(|s| s.sv_mean, true),
        &points(|s| s.sv_mean, false),
        &fits.sv_mean,
        PAPER_EQ16,
        "paper Eq. 16",
    )?;
    fig11(opts, duration)?;
    progress.inc(1);
    progress.finish();

    let report = Report {
        version: env!("CARGO_PKG_VERSION"),
        seed: opts.seed,
        quick: opts.quick,
        beta_max: opts.beta_max,
        fits,
        fits_single,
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
        runs: rows,
        wall_seconds: start.elapsed().as_secs_f64(),
    };
    write_json_atomic(&opts.out.join("report.json"), &report)?;
    write_atomic(&opts.out.join("report.md"), markdown(&report).as_bytes())?;
    Ok(report)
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

fn markdown(r: &Report) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let f = |x: &PowerLawFit| {
        format!(
            "{:.3} ± {:.3} | {:.3} ± {:.3} | {:.3} ± {:.3} | {:.3} | {}",
            x.a, x.se_a, x.b, x.se_b, x.c, x.se_c, x.r, x.n
        )
    };
    let _ = writeln!(
        s,
        "# Reproduction of Lee, You & Lin (2002): regressions and single vs multi\n"
    );
    let _ = writeln!(
        s,
        "saltation {}, seed {}{}, β {}. Generated by `saltation reproduce`; every number here is in `report.json`.\n",
        r.version,
        r.seed,
        if r.quick { ", **quick (reduced) matrix**" } else { "" },
        r.beta_max.map_or("from the paper's lognormal, uncapped".to_string(), |b| format!("capped at {b}"))
    );
    let _ = writeln!(
        s,
        "## Eq. 15 and Eq. 16: `Y = a D*^b T*^c` fitted to the multi-particle runs\n"
    );
    let _ = writeln!(s, "| Y | a | b | c | R' | n |\n|---|---|---|---|---|---|");
    let (p15, p16) = (PAPER_EQ15, PAPER_EQ16);
    let _ = writeln!(
        s,
        "| **paper Eq. 15**, SH/D | {} | {} | {} | | |",
        p15.0, p15.1, p15.2
    );
    let _ = writeln!(s, "| SH/D, mean over hops | {} |", f(&r.fits.sh_mean));
    let _ = writeln!(s, "| SH/D, 95th percentile | {} |", f(&r.fits.sh_p95));
    let _ = writeln!(s, "| SH/D, largest hop | {} |", f(&r.fits.sh_max));
    let _ = writeln!(
        s,
        "| **paper Eq. 16**, SV/u* | {} | {} | {} | | |",
        p16.0, p16.1, p16.2
    );
    let _ = writeln!(s, "| SV/u*, mean | {} |\n", f(&r.fits.sv_mean));
    let _ = writeln!(s, "Single-particle runs, the same fits:\n\n| Y | a | b | c | R' | n |\n|---|---|---|---|---|---|");
    let _ = writeln!(s, "| SH/D, mean | {} |", f(&r.fits_single.sh_mean));
    let _ = writeln!(
        s,
        "| SH/D, 95th percentile | {} |",
        f(&r.fits_single.sh_p95)
    );
    let _ = writeln!(s, "| SH/D, largest hop | {} |", f(&r.fits_single.sh_max));
    let _ = writeln!(s, "| SV/u*, mean | {} |\n", f(&r.fits_single.sv_mean));
    let d = &r.closest_to_paper["rms_log_distance"];
    let _ = writeln!(
        s,
        "Closest to Eq. 15 (RMS of ln(ours/paper) over the matrix): **{}** (mean {:.3}, p95 {:.3}, max {:.3}).\n",
        r.closest_to_paper["statistic"].as_str().unwrap_or("?"),
        d["sh_mean"].as_f64().unwrap_or(f64::NAN),
        d["sh_p95"].as_f64().unwrap_or(f64::NAN),
        d["sh_max"].as_f64().unwrap_or(f64::NAN)
    );
    let _ = writeln!(s, "## Multi / single (the paper: SH 2–2.5 ×, SV lower)\n\n| statistic | mean | min | max |\n|---|---|---|---|");
    for (name, x) in [
        ("SH mean", r.single_vs_multi.sh_mean),
        ("SH p95", r.single_vs_multi.sh_p95),
        ("SH max", r.single_vs_multi.sh_max),
        ("SV mean", r.single_vs_multi.sv_mean),
    ] {
        let _ = writeln!(
            s,
            "| {name} | {:.3} | {:.3} | {:.3} |",
            x.mean, x.min, x.max
        );
    }
    let _ = writeln!(s, "\n## The Table 1 runs (paper scene, 30 grains)\n\n| run | D* | T* | SH/D mean multi | single | SH/D max multi | single | SV/u* multi | single | collisions |\n|---|---|---|---|---|---|---|---|---|---|");
    for row in r.runs.iter().filter(|x| !x.condition.in_matrix) {
        let g = |x: Option<RunStats>, p: fn(&RunStats) -> f64| {
            x.map_or("failed".to_string(), |v| format!("{:.2}", p(&v)))
        };
        let _ = writeln!(
            s,
            "| {} | {:.1} | {:.2} | {} | {} | {} | {} | {} | {} | {} |",
            row.condition.label,
            row.d_star,
            row.t_star,
            g(row.multi, |v| v.sh_mean),
            g(row.single, |v| v.sh_mean),
            g(row.multi, |v| v.sh_max),
            g(row.single, |v| v.sh_max),
            g(row.multi, |v| v.sv_mean),
            g(row.single, |v| v.sv_mean),
            row.multi.map_or(0, |v| v.collisions)
        );
    }
    let failed: Vec<_> = r
        .runs
        .iter()
        .filter_map(|x| {
            x.error
                .as_ref()
                .map(|e| format!("- {}: {e}", x.condition.label))
        })
        .collect();
    if !failed.is_empty() {
        let _ = writeln!(
            s,
            "\n## Failed runs (left out of the fits)\n\nEach run below stopped with the error \
             it names. A runaway: with the paper's uncapped lognormal β (σ_ln = 1.761), about \
             3.5 % of collisions draw β > 17; one such draw multiplies the pair's normal relative \
             velocity by β and can launch a grain at tens of m/s, and a run stops when a grain \
             passes max(1000 u*, 10 m/s), far beyond anything a grain reaches in water (rerun \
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
    let _ = writeln!(s, "\nWall time: {:.1} s.", r.wall_seconds);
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
    let capped = r.beta_max.is_some_and(|b| b <= 1.0);
    let energy = if capped {
        format!(
            "With β capped at {}, no collision adds kinetic energy.",
            r.beta_max.unwrap_or(1.0)
        )
    } else {
        "Its β > 1 draws (about 42 % under the paper's lognormal) do add energy.".to_string()
    };
    if sh.mean < 1.5 {
        out += &format!(
            "Grain–grain collisions change the mean saltation height by a factor of {:.2} \
             (range {:.2}–{:.2}), far from the paper's 2–2.5. In this model a collision \
             redistributes momentum between two hopping grains. It does not by itself lift \
             grains higher on average. {energy} ",
            sh.mean, sh.min, sh.max
        );
    } else {
        out += &format!(
            "Collisions raise the mean saltation height by {:.2} × (range {:.2}–{:.2}); the paper \
             reports 2–2.5 ×. ",
            sh.mean, sh.min, sh.max
        );
    }
    let smax = r.single_vs_multi.sh_max;
    let at_surface = r
        .runs
        .iter()
        .filter(|x| x.condition.in_matrix)
        .filter(|x| {
            // The highest a grain's bottom can be above the crests: H − Δ − D = H/D − 1.2 (in D).
            let limit = FLUME_DEPTH / x.condition.d - 1.2;
            x.multi.is_some_and(|m| m.sh_max >= 0.97 * limit)
        })
        .count();
    let n_matrix = r
        .runs
        .iter()
        .filter(|x| x.condition.in_matrix && x.multi.is_some())
        .count();
    out +=
        &format!(
        "The abstract speaks of the *maximum* saltation height. The largest hop of a multi run is \
         {:.2} × the single run's on average (range {:.2}–{:.2}), but that statistic is dominated \
         by a few grains {} by collisions: in {at_surface} of {n_matrix} multi runs \
         the largest hop reaches the water surface (SH/D = H/D − 1.2), so the ratio measures \
         the depth, not the saltation. Of our three SH statistics, {} comes \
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
        "The saltation velocity ratio multi/single is {:.2} on average ({}: the paper says \
         multi < single). The paper's single-particle and bed models are only cited (Lee & Hsu \
         1994; Lee et al. 2000), and so are its six particles and four flows. We reconstructed \
         them from the literature (`docs/model.md`), so the magnitudes can differ for reasons \
         outside the collision model: bed restitution and friction, lift, and the flows chosen. \
         Nothing here was tuned towards the paper's numbers.",
        sv.mean,
        if sv.mean < 1.0 {
            "agreeing"
        } else {
            "disagreeing"
        }
    );
    out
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
