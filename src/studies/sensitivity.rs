//! `saltation study sensitivity`: global sensitivity of run C-3's hop statistics to the
//! single-grain and bed choices the paper only cites (Lee & Hsu 1994; Lee et al. 2000), by
//! Morris's elementary effects (Morris 1991, Technometrics 33(2); the μ* of Campolongo,
//! Cariboni & Saltelli 2007, Environ. Model. Softw. 22), docs/model.md §7.2.
//!
//! Design: `r` trajectories (default 20) on a 4-level grid of the unit cube, step Δ = 2/3
//! (p/(2(p−1)) for p = 4, Morris's recommendation): each trajectory starts at a random grid
//! point and moves one factor at a time, in random order, by +Δ from levels {0, 1/3} and by
//! −Δ from {2/3, 1}. The elementary effect of factor i is `(y(x ± Δ e_i) − y(x)) / (±Δ)`, in
//! units of the output per unit of the factor's range. μ* = mean |EE|, σ = std EE over the
//! trajectories, each with a 95 % bootstrap interval resampling the trajectories. Every point
//! runs the paper scene at C-3 with collisions (β capped at 1 by default: with the uncapped
//! lognormal a third to a half of the multi runs run away, and an output would then be a mean
//! over the surviving seeds, a selection) and without, over `seeds` seeds with common random
//! numbers (the same seeds at every point), and the outputs are means over the seeds.
//!
//! Factors and ranges (each with its source):
//! - `bed.restitution` e ∈ [0.5, 0.9] (the range; Niño & García 1998 measured
//!   0.5–0.8 for gravel in water);
//! - `bed.friction` f ∈ [0, 0.3] (the range);
//! - the lift law: Wiberg & Smith (1985)'s `C_L` or Saffman's with van Rijn (1984)'s α_L (a
//!   two-level factor: levels {0, 1/3} → Wiberg–Smith, {2/3, 1} → Saffman);
//! - its strength, x ∈ [0, 1]: C_L = 0.4 x (Wiberg–Smith; 0.2 is their value) or α_L = 20 x
//!   (Saffman; 20 is van Rijn's);
//! - crest level Δ/D_bed ∈ [0, 0.5] (the range; the default 0.2);
//! - roughness k_s/D_bed ∈ [1, 3] (the range: k_s from one to three grain diameters,
//!   as in the log-law literature van Rijn 1984 cites);
//! - bed grain size D_bed/D ∈ [0.5, 2] (log scale; a chosen range, no source: a factor of two
//!   either way);
//! - the relaunch rule: `bed.on_stop` `relaunch` (van Rijn 1984's 2u*, 2u*) or `rest` (two
//!   levels as for the lift law).

use std::path::PathBuf;

use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::reproduce::PAPER_SCENE;
use super::sweep::{run_in_memory, RunResult, RunSpec, Sweep, SweepError};
use super::ProgressSink;
use crate::analysis::bootstrap::{Bootstrap, Interval};
use crate::analysis::figures::{self, MorrisPoint};
use crate::io::{write_atomic, write_json_atomic, OutputError};
use crate::sim::Progress;

/// Default number of Morris trajectories (the issue asks for at least 20).
pub const DEFAULT_TRAJECTORIES: usize = 20;
/// Default seeds per point.
pub const DEFAULT_SEEDS: usize = 4;
/// Grid levels p and step Δ = p / (2 (p − 1)).
pub const LEVELS: usize = 4;
/// Morris's step for [`LEVELS`].
pub const DELTA: f64 = 2.0 / 3.0;

/// One factor: its name and how a unit-cube coordinate sets the scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Factor {
    /// Bed restitution e ∈ [0.5, 0.9].
    Restitution,
    /// Bed friction f ∈ [0, 0.3].
    Friction,
    /// Lift law: Wiberg–Smith (x < 1/2) or Saffman.
    LiftLaw,
    /// Lift strength: C_L = 0.4 x or α_L = 20 x.
    LiftStrength,
    /// Crest level Δ/D_bed ∈ [0, 0.5].
    CrestLevel,
    /// Roughness k_s/D_bed ∈ [1, 3].
    Roughness,
    /// Bed grain size D_bed/D ∈ [0.5, 2] (log scale).
    BedGrainRatio,
    /// Relaunch rule: relaunch (x < 1/2) or rest.
    OnStop,
}

impl Factor {
    /// Every factor, in table order.
    pub const ALL: [Factor; 8] = [
        Factor::Restitution,
        Factor::Friction,
        Factor::LiftLaw,
        Factor::LiftStrength,
        Factor::CrestLevel,
        Factor::Roughness,
        Factor::BedGrainRatio,
        Factor::OnStop,
    ];

    /// Its label.
    pub fn label(self) -> &'static str {
        match self {
            Factor::Restitution => "e",
            Factor::Friction => "f",
            Factor::LiftLaw => "lift law",
            Factor::LiftStrength => "lift strength",
            Factor::CrestLevel => "crest level",
            Factor::Roughness => "ks/D_bed",
            Factor::BedGrainRatio => "D_bed/D",
            Factor::OnStop => "relaunch rule",
        }
    }

    /// Its range, in words.
    pub fn range(self) -> &'static str {
        match self {
            Factor::Restitution => "0.5-0.9",
            Factor::Friction => "0-0.3",
            Factor::LiftLaw => "wiberg_smith or saffman",
            Factor::LiftStrength => "C_L 0-0.4 or alpha_L 0-20",
            Factor::CrestLevel => "0-0.5 D_bed",
            Factor::Roughness => "1-3",
            Factor::BedGrainRatio => "0.5-2 (log)",
            Factor::OnStop => "relaunch or rest",
        }
    }
}

/// The scene keys of unit-cube point `x` (in [`Factor::ALL`] order), for grain diameter `d`.
fn keys_of(x: &[f64], d: f64) -> Vec<(String, toml::Value)> {
    use toml::Value::{Float, String as S};
    let saffman = x[2] >= 0.5;
    let d_bed = d * 0.5 * 4f64.powf(x[6]);
    let mut k = vec![
        ("bed.restitution".to_string(), Float(0.5 + 0.4 * x[0])),
        ("bed.friction".to_string(), Float(0.3 * x[1])),
        (
            "forces.lift".to_string(),
            S(if saffman { "saffman" } else { "wiberg_smith" }.into()),
        ),
        ("bed.crest_level".to_string(), Float(0.5 * x[4] * d_bed)),
        (
            "flow.roughness_height".to_string(),
            Float((1.0 + 2.0 * x[5]) * d_bed),
        ),
        ("bed.diameter".to_string(), Float(d_bed)),
        (
            "bed.on_stop".to_string(),
            S(if x[7] >= 0.5 { "rest" } else { "relaunch" }.into()),
        ),
    ];
    k.push(if saffman {
        ("forces.saffman_alpha".to_string(), Float(20.0 * x[3]))
    } else {
        ("forces.lift_coefficient".to_string(), Float(0.4 * x[3]))
    });
    k
}

/// The outputs, at C-3.
const OUTPUTS: [&str; 5] = [
    "SH/D mean (multi)",
    "SH/D p95 (multi)",
    "SV/u* mean (multi)",
    "SH mean multi/single",
    "SV mean multi/single",
];

/// Settings of the study.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Output directory.
    pub out: PathBuf,
    /// Seed of the design and first seed of the runs.
    pub seed: u64,
    /// Seeds per point.
    pub seeds: usize,
    /// Morris trajectories.
    pub trajectories: usize,
    /// 3 s runs instead of 10 s.
    pub quick: bool,
    /// Cap of β in the multi runs (`None`: uncapped).
    pub beta_max: Option<f64>,
    /// The bootstrap of the intervals.
    pub bootstrap: Bootstrap,
}

impl Options {
    /// The defaults, into `out`: 20 trajectories, 4 seeds, β capped at 1, 10 s runs.
    pub fn new(out: impl Into<PathBuf>) -> Self {
        Self {
            out: out.into(),
            seed: 1,
            seeds: DEFAULT_SEEDS,
            trajectories: DEFAULT_TRAJECTORIES,
            quick: false,
            beta_max: Some(1.0),
            bootstrap: Bootstrap::default(),
        }
    }
}

/// Why the study failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SensitivityError {
    /// Too few trajectories or seeds.
    #[error("{0}")]
    Size(&'static str),
    /// The design's scenes could not be built (a point outside a scene range).
    #[error("the design as a sweep")]
    Sweep(#[from] SweepError),
    /// Writing an output failed.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// Drawing the figure failed.
    #[error(transparent)]
    Figure(#[from] figures::FigureError),
}

/// One factor's indices for one output.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Index {
    /// The factor.
    pub factor: Factor,
    /// μ*: mean |elementary effect|.
    pub mu_star: f64,
    /// Its 95 % interval.
    pub mu_star_ci: Option<Interval>,
    /// μ: mean elementary effect (its sign: the direction of the effect).
    pub mu: f64,
    /// σ: standard deviation of the elementary effects.
    pub sigma: f64,
    /// Its 95 % interval.
    pub sigma_ci: Option<Interval>,
    /// Elementary effects used (trajectories where both points had a result).
    pub n: usize,
    /// μ* over the largest μ* of this output.
    pub relative: f64,
}

/// `sensitivity.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Study {
    /// Crate version.
    pub version: &'static str,
    /// Settings.
    pub seed: u64,
    /// Seeds per point.
    pub seeds: usize,
    /// Trajectories.
    pub trajectories: usize,
    /// Simulated time per run (s).
    pub duration: f64,
    /// Cap of β in the multi runs.
    pub beta_max: Option<f64>,
    /// Distinct points run.
    pub points: usize,
    /// Runs that failed (counted over seeds).
    pub failed_runs: usize,
    /// Per output, per factor.
    pub outputs: Vec<(String, Vec<Index>)>,
    /// Maldonado & Borthwick (2015) find friction and the collision-line level nearly inert:
    /// does our model agree (both below 10 % of the largest μ* for every output)?
    pub agrees_with_maldonado_borthwick: bool,
    /// Wall time (s).
    pub wall_seconds: f64,
}

/// Runs the study and writes `sensitivity.json`, `sensitivity.csv`, `report.md` and
/// `morris.png` into `opts.out`.
pub fn study(opts: &Options, progress: &dyn ProgressSink) -> Result<Study, SensitivityError> {
    let start = std::time::Instant::now();
    if opts.trajectories < 2 {
        return Err(SensitivityError::Size("--trajectories must be at least 2"));
    }
    if opts.seeds == 0 {
        return Err(SensitivityError::Size("--seeds must be at least 1"));
    }
    let k = Factor::ALL.len();
    let duration = if opts.quick { 3.0 } else { 10.0 };
    let trajectories = design(opts.trajectories, k, opts.seed);
    let step = 1.0 / (LEVELS - 1) as f64;
    // Distinct points, each run multi and single.
    let key = |x: &[f64]| -> Vec<u8> { x.iter().map(|v| (v / step).round() as u8).collect() };
    let mut unique: Vec<Vec<f64>> = Vec::new();
    let mut index_of = std::collections::HashMap::new();
    for (pts, _) in &trajectories {
        for p in pts {
            index_of.entry(key(p)).or_insert_with(|| {
                unique.push(p.clone());
                unique.len() - 1
            });
        }
    }
    let base: toml::Table = PAPER_SCENE.parse().expect("the paper scene parses");
    let d = base["grains"]["diameter"].as_float().unwrap_or(0.006);
    let f = toml::Value::Float;
    let mut points = Vec::with_capacity(2 * unique.len());
    for x in &unique {
        let mut common = keys_of(x, d);
        common.push(("duration".to_string(), f(duration)));
        let mut multi = common.clone();
        if let Some(b) = opts.beta_max {
            multi.push(("collision.beta_max".to_string(), f(b)));
        }
        let mut single = common;
        single.push((
            "collision".to_string(),
            toml::Value::Table(toml::Table::new()),
        ));
        points.push(multi);
        points.push(single);
    }
    let seeds: Vec<u64> = (0..opts.seeds as u64)
        .map(|j| opts.seed.wrapping_add(j))
        .collect();
    let sweep = Sweep::from_points(&base, points, seeds)?;
    let runs: Vec<&RunSpec> = sweep.runs.iter().collect();
    progress.start(runs.len() as u64, "runs");
    let results = run_in_memory(&sweep, &runs, progress, &Progress::new());
    progress.finish();
    let failed_runs = results.iter().filter(|r| r.is_err()).count();
    let n_seeds = opts.seeds;
    // Outputs per unique point: means over the successful seeds.
    let mean_of = |p: usize, pick: fn(&RunResult) -> Option<f64>| -> Option<f64> {
        let v: Vec<f64> = (0..n_seeds)
            .filter_map(|j| pick(&results[p * n_seeds + j]))
            .collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    };
    let sh_mean = |r: &RunResult| r.as_ref().ok().map(|s| s.stats.sh_over_d.mean);
    let sh_p95 = |r: &RunResult| r.as_ref().ok().map(|s| s.stats.sh_over_d.p95);
    let sv_mean = |r: &RunResult| r.as_ref().ok().map(|s| s.stats.sv_over_ustar.mean);
    let y: Vec<[Option<f64>; 5]> = (0..unique.len())
        .map(|u| {
            let (m, s) = (2 * u, 2 * u + 1);
            let ratio = |a: Option<f64>, b: Option<f64>| Some(a? / b?).filter(|v| v.is_finite());
            [
                mean_of(m, sh_mean),
                mean_of(m, sh_p95),
                mean_of(m, sv_mean),
                ratio(mean_of(m, sh_mean), mean_of(s, sh_mean)),
                ratio(mean_of(m, sv_mean), mean_of(s, sv_mean)),
            ]
        })
        .collect();
    // Elementary effects: ee[output][factor] = one per trajectory (None if a point failed).
    let mut ee = vec![vec![Vec::<Option<f64>>::new(); k]; OUTPUTS.len()];
    for (pts, order) in &trajectories {
        for (s, &i) in order.iter().enumerate() {
            let (a, b) = (index_of[&key(&pts[s])], index_of[&key(&pts[s + 1])]);
            let dx = pts[s + 1][i] - pts[s][i];
            for o in 0..OUTPUTS.len() {
                ee[o][i].push(match (y[a][o], y[b][o]) {
                    (Some(ya), Some(yb)) => Some((yb - ya) / dx),
                    _ => None,
                });
            }
        }
    }
    let boot = &opts.bootstrap;
    let r = opts.trajectories;
    let mut outputs = Vec::new();
    for (o, name) in OUTPUTS.iter().enumerate() {
        let mut idx: Vec<Index> = Factor::ALL
            .iter()
            .enumerate()
            .map(|(i, &factor)| {
                let all = &ee[o][i];
                let ok: Vec<f64> = all.iter().flatten().copied().collect();
                let (mu_star, mu, sigma) = morris_stats(&ok);
                let (mut rs, mut rsig) = (Vec::new(), Vec::new());
                boot.for_each_resample(r, |ix| {
                    let v: Vec<f64> = ix.iter().filter_map(|&t| all[t]).collect();
                    let (a, _, c) = morris_stats(&v);
                    rs.push(a);
                    rsig.push(c);
                });
                Index {
                    factor,
                    mu_star,
                    mu_star_ci: boot.interval(mu_star, &mut rs, ok.len()),
                    mu,
                    sigma,
                    sigma_ci: boot.interval(sigma, &mut rsig, ok.len()),
                    n: ok.len(),
                    relative: f64::NAN,
                }
            })
            .collect();
        let top = idx
            .iter()
            .map(|x| x.mu_star)
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        for x in &mut idx {
            x.relative = if top > 0.0 { x.mu_star / top } else { f64::NAN };
        }
        outputs.push((name.to_string(), idx));
    }
    let agrees = outputs.iter().all(|(_, idx)| {
        idx.iter()
            .filter(|x| matches!(x.factor, Factor::Friction | Factor::CrestLevel))
            .all(|x| x.relative < 0.1)
    });
    let study = Study {
        version: env!("CARGO_PKG_VERSION"),
        seed: opts.seed,
        seeds: opts.seeds,
        trajectories: opts.trajectories,
        duration,
        beta_max: opts.beta_max,
        points: unique.len(),
        failed_runs,
        outputs,
        agrees_with_maldonado_borthwick: agrees,
        wall_seconds: start.elapsed().as_secs_f64(),
    };
    std::fs::create_dir_all(&opts.out).map_err(|source| OutputError::Io {
        path: opts.out.clone(),
        source,
    })?;
    write_json_atomic(&opts.out.join("sensitivity.json"), &study)?;
    write_atomic(&opts.out.join("sensitivity.csv"), csv_of(&study).as_bytes())?;
    write_atomic(&opts.out.join("report.md"), markdown(&study).as_bytes())?;
    let panels: Vec<(&str, Vec<MorrisPoint>)> = study
        .outputs
        .iter()
        .map(|(name, idx)| {
            (
                name.as_str(),
                idx.iter()
                    .map(|x| MorrisPoint {
                        label: x.factor.label().to_string(),
                        mu_star: x.mu_star,
                        sigma: x.sigma,
                        interval: x.mu_star_ci.map(|i| (i.lo, i.hi)),
                    })
                    .collect(),
            )
        })
        .collect();
    figures::morris(
        &opts.out.join("morris.png"),
        "Morris screening at run C-3: μ* (bars: 95 % interval) against σ",
        &panels,
    )?;
    Ok(study)
}

/// Morris trajectories: `r` of them in `k` factors, each `k + 1` points on the `LEVELS` grid
/// and the order in which the factors move, from `seed`.
pub fn design(r: usize, k: usize, seed: u64) -> Vec<(Vec<Vec<f64>>, Vec<usize>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let step = 1.0 / (LEVELS - 1) as f64;
    let mut trajectories = Vec::with_capacity(r);
    for _ in 0..r {
        let mut x: Vec<f64> = (0..k)
            .map(|_| rng.random_range(0..LEVELS) as f64 * step)
            .collect();
        let mut order: Vec<usize> = (0..k).collect();
        order.shuffle(&mut rng);
        let mut pts = vec![x.clone()];
        for &i in &order {
            x[i] = if x[i] + DELTA <= 1.0 + 1e-12 {
                x[i] + DELTA
            } else {
                x[i] - DELTA
            };
            // Snap to the grid (no drift from repeated ± 2/3).
            x[i] = (x[i] / step).round() * step;
            pts.push(x.clone());
        }
        trajectories.push((pts, order));
    }
    trajectories
}

/// μ* (mean |x|), μ (mean) and σ (sample standard deviation) of elementary effects; NaN
/// where undefined.
pub fn morris_stats(ee: &[f64]) -> (f64, f64, f64) {
    let n = ee.len() as f64;
    if ee.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let mu_star = ee.iter().map(|v| v.abs()).sum::<f64>() / n;
    let mu = ee.iter().sum::<f64>() / n;
    let sigma = if ee.len() < 2 {
        f64::NAN
    } else {
        (ee.iter().map(|v| (v - mu).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    };
    (mu_star, mu, sigma)
}

fn csv_of(st: &Study) -> String {
    let mut s =
        String::from("output,factor,range,mu_star,mu_star_lo,mu_star_hi,mu,sigma,n,relative\n");
    for (name, idx) in &st.outputs {
        for x in idx {
            let (lo, hi) = x.mu_star_ci.map_or((String::new(), String::new()), |i| {
                (i.lo.to_string(), i.hi.to_string())
            });
            s.push_str(&format!(
                "{name},{},{},{},{lo},{hi},{},{},{},{}\n",
                x.factor.label(),
                x.factor.range(),
                x.mu_star,
                x.mu,
                x.sigma,
                x.n,
                x.relative
            ));
        }
    }
    s
}

fn markdown(st: &Study) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Sensitivity of run C-3 to the cited single-grain and bed choices (Morris screening)\n\n\
         saltation {}. Generated by `saltation study sensitivity`; every number is in \
         `sensitivity.json`. {} trajectories × {} factors ({} distinct points), {} per \
         point (common random numbers), {} s runs of the paper scene at C-3, β {} in the multi \
         runs; {} runs failed. Elementary effects are in output units per unit of the factor's \
         range; μ* = mean |EE| with a 95 % bootstrap interval over trajectories; σ its spread \
         (interactions or non-linearity). docs/model.md §7.2 gives each range's source.\n",
        st.version,
        st.trajectories,
        Factor::ALL.len(),
        st.points,
        if st.seeds == 1 {
            "1 seed".to_string()
        } else {
            format!("{} seeds", st.seeds)
        },
        st.duration,
        st.beta_max
            .map_or("uncapped".to_string(), |b| format!("capped at {b}")),
        st.failed_runs
    );
    for (name, idx) in &st.outputs {
        let _ = writeln!(
            s,
            "## {name}\n\n| factor | range | μ* | 95 % | μ | σ | μ*/max |\n|---|---|---|---|---|---|---|"
        );
        let mut sorted: Vec<&Index> = idx.iter().collect();
        sorted.sort_by(|a, b| b.mu_star.total_cmp(&a.mu_star));
        for x in sorted {
            let _ = writeln!(
                s,
                "| {} | {} | {:.3} | {} | {:+.3} | {:.3} | {:.2} |",
                x.factor.label(),
                x.factor.range(),
                x.mu_star,
                x.mu_star_ci
                    .map_or("–".into(), |i| format!("[{:.3}, {:.3}]", i.lo, i.hi)),
                x.mu,
                x.sigma,
                x.relative
            );
        }
        let _ = writeln!(s);
    }
    let rel = |f: Factor| -> String {
        st.outputs
            .iter()
            .map(|(name, idx)| {
                let x = idx
                    .iter()
                    .find(|x| x.factor == f)
                    .map_or(f64::NAN, |x| x.relative);
                format!("{name} {x:.2}")
            })
            .collect::<Vec<_>>()
            .join("; ")
    };
    let _ = writeln!(
        s,
        "## Against Maldonado & Borthwick (2015)\n\nThey report bed friction and the level of \
         the collision line as nearly inert in their saltation model. Ours: friction μ*/max = {}; \
         crest level μ*/max = {}. {}\n",
        rel(Factor::Friction),
        rel(Factor::CrestLevel),
        if st.agrees_with_maldonado_borthwick {
            "Both stay below 0.1 for every output: we agree."
        } else {
            "At least one reaches 0.1 of the largest effect for some output: we do not fully \
             agree (the table says where)."
        }
    );
    let _ = writeln!(s, "Wall time: {:.1} s.", st.wall_seconds);
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-computed: effects 1, −3, 2 give μ* = 2, μ = 0, σ = √((1 + 9 + 4)/2) = √7.
    #[test]
    fn morris_statistics_by_hand() {
        let (a, m, s) = morris_stats(&[1.0, -3.0, 2.0]);
        assert!((a - 2.0).abs() < 1e-15 && m.abs() < 1e-15);
        assert!((s - 7f64.sqrt()).abs() < 1e-15);
        assert!(morris_stats(&[]).0.is_nan());
    }

    /// On a linear function y = Σ c_i x_i every elementary effect of factor i is exactly c_i
    /// (analytic), so μ* = |c_i| and σ = 0; each step moves exactly one factor by ±Δ and every
    /// point stays in the unit cube.
    #[test]
    fn design_recovers_a_linear_function() {
        let c = [3.0, -1.0, 0.0, 0.5, 2.0, -4.0, 1.0, 0.25];
        let y = |x: &[f64]| x.iter().zip(c).map(|(a, b)| a * b).sum::<f64>();
        let traj = design(20, c.len(), 7);
        let mut ee = vec![Vec::new(); c.len()];
        for (pts, order) in &traj {
            assert_eq!(pts.len(), c.len() + 1);
            for (s, &i) in order.iter().enumerate() {
                let moved: Vec<usize> = (0..c.len())
                    .filter(|&j| pts[s][j] != pts[s + 1][j])
                    .collect();
                assert_eq!(moved, vec![i]);
                let dx = pts[s + 1][i] - pts[s][i];
                assert!((dx.abs() - DELTA).abs() < 1e-12);
                assert!(pts[s + 1].iter().all(|v| (0.0..=1.0 + 1e-12).contains(v)));
                ee[i].push((y(&pts[s + 1]) - y(&pts[s])) / dx);
            }
        }
        for (i, e) in ee.iter().enumerate() {
            let (mu_star, mu, sigma) = morris_stats(e);
            assert!((mu_star - c[i].abs()).abs() < 1e-9, "factor {i}: {mu_star}");
            assert!((mu - c[i]).abs() < 1e-9 && sigma < 1e-9);
        }
    }
}
