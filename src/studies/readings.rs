//! `saltation study readings`: the paper's matrix under each reading of its text, to find which
//! of its ambiguities could make the multi-particle heights 2–2.5 × the single-particle ones
//! (docs/model.md §5.4).
//!
//! A [`Reading`] is a named set of scene keys, each documented with the sentence of the paper it
//! reads. The default model is the reading `default` (no keys). A reading's `collision.*` keys
//! apply to the multi-particle runs only; the others (release, surface) to both runs of a
//! condition, so its multi/single ratio compares like with like. Each reading runs the whole
//! reproduction ([`super::reproduce::compute`]) with ≥ 8 seeds; its row holds the multi/single
//! ratios with their 95 % intervals, the Eq. 15–16 coefficients with theirs, and the RMS log
//! error of its fits against the paper's. Nothing is tuned: the readings are fixed here, and
//! none changes a default.

use std::path::PathBuf;

use serde::Serialize;

use super::reproduce::{self, Report, PAPER_EQ15, PAPER_EQ16};
use super::ProgressSink;
use crate::analysis::bootstrap::{Bootstrap, Interval};
use crate::analysis::figures::{self, Bar};
use crate::io::{write_atomic, write_json_atomic, OutputError};

/// Default number of seeds of the study (`--seeds`): the issue asks for at least 8 (the
/// bootstrap interval of a mean covers at 0.943 with eight normal replicates).
pub const DEFAULT_SEEDS: usize = 8;

/// A reading of the paper's text: scene keys (dotted) and the sentence they read.
#[derive(Debug, Clone, PartialEq)]
pub struct Reading {
    /// Its name (`--readings`, `reproduce --preset`).
    pub name: String,
    /// What it reads, and the sentence of the paper it reads.
    pub reads: String,
    /// The scene keys it sets, as a sweep point would (`collision.*` on the multi runs only).
    pub overrides: Vec<(String, toml::Value)>,
    /// Run only when named or with `--all` (`study readings` at its default size stays within
    /// 2 minutes on 2 cores): the combinations, and the readings without exclusion. Without
    /// exclusion, grains that settle together collide every check (about 3·10⁵ collisions in
    /// one 30-grain run), and such a reading costs some 70 times the default's CPU (4.4 s
    /// against 0.06 s for one `paper-multi` run, measured 14 Dec 2026).
    pub extended: bool,
}

fn reading(name: &str, reads: &str, keys: &[(&str, toml::Value)]) -> Reading {
    Reading {
        name: name.into(),
        reads: reads.into(),
        overrides: keys
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect(),
        extended: keys
            .iter()
            .any(|(k, v)| *k == "collision.exclusion" && v.as_str() == Some("none"))
            || name.ends_with("-capped"),
    }
}

/// The median of the paper's lognormal β, e^μ = e^−0.354 (Eq. 10).
pub const BETA_MEDIAN: f64 = 0.7019;

/// Every reading, in report order: the default, each ambiguity alone, then combinations.
pub fn catalogue() -> Vec<Reading> {
    use toml::Value::{Float, String as S};
    let s = |x: &str| S(x.into());
    vec![
        reading(
            "default",
            "The model as documented (docs/model.md): Eq. 9 (printed F(φ) = 2 sin²φ/π, \"the \
             distribution function of the collision angles\") normalised as the distribution \
             function F = sin²φ of |φ| on [0, π/2], the experiment's range, with a random sign; contacts located in time, a pair \
             excluded until it separates; β from the uncapped lognormal (Eq. 10); release with \
             u = u_f(z), w = 0; a reflecting surface at H.",
            &[],
        ),
        reading(
            "angle-density",
            "Eq. 9 as printed, F(φ) = 2 sin²φ/π, read as a density: it integrates to 1 on \
             [0, π], so φ' = Φπ is drawn on [0, π] (φ' and φ' − π give the same exchange).",
            &[("collision.angle", s("sin2_density"))],
        ),
        reading(
            "angle-uniform",
            "A control for Eq. 9: the collision angle uniform on [−π/2, π/2].",
            &[("collision.angle", s("uniform"))],
        ),
        reading(
            "fixed-step",
            "\"When distance between particles A and B is smaller than the particle diameter, \
             collision occurs\" (Eq. 11) tested at a fixed 1 ms step, as an explicit code \
             would, instead of the located contact; a pair stays excluded until separated.",
            &[("collision.contact", s("fixed_step"))],
        ),
        reading(
            "fixed-step-no-exclusion",
            "Eq. 11 at a fixed 1 ms step with no exclusion: a pair still overlapping at the \
             next step collides again (the paper says nothing of overlapping pairs).",
            &[
                ("collision.contact", s("fixed_step")),
                ("collision.exclusion", s("none")),
            ],
        ),
        reading(
            "beta-cap-1",
            "β from Eq. 10's lognormal capped at 1: a collision cannot add energy (the paper's \
             Fig. 8 shows β > 1 measured but does not say whether the model keeps it).",
            &[("collision.beta_max", Float(1.0))],
        ),
        reading(
            "beta-constant",
            "β constant at the lognormal's median e^μ = 0.70 (Eq. 10 without its spread).",
            &[
                ("collision.beta", s("constant")),
                ("collision.beta_constant", Float(BETA_MEDIAN)),
            ],
        ),
        reading(
            "release-at-rest",
            "Grains released at rest (u = w = 0) instead of with the flow: \"three particles \
             were released at the channel inlet every 0.1 s\" does not give their velocity.",
            &[
                ("grains.release.u", Float(0.0)),
                ("grains.release.w", Float(0.0)),
            ],
        ),
        reading(
            "no-surface",
            "No water surface (a deep flow: the log law above H, no reflection), to see whether \
             Eq. 15's heights above the flume depth can occur at all.",
            &[("flow.surface", s("absent"))],
        ),
        reading(
            "explicit-capped",
            "fixed-step-no-exclusion with β capped at 1 (an explicit code without runaways).",
            &[
                ("collision.contact", s("fixed_step")),
                ("collision.exclusion", s("none")),
                ("collision.beta_max", Float(1.0)),
            ],
        ),
        reading(
            "density-capped",
            "angle-density with β capped at 1.",
            &[
                ("collision.angle", s("sin2_density")),
                ("collision.beta_max", Float(1.0)),
            ],
        ),
        reading(
            "deep-capped",
            "no-surface with β capped at 1.",
            &[
                ("flow.surface", s("absent")),
                ("collision.beta_max", Float(1.0)),
            ],
        ),
    ]
}

/// The reading named `name`, for `reproduce --preset`.
pub fn preset(name: &str) -> Option<Reading> {
    catalogue().into_iter().find(|r| r.name == name)
}

/// The names of [`catalogue`], in its order (tested to match).
pub const NAMES: [&str; 12] = [
    "default",
    "angle-density",
    "angle-uniform",
    "fixed-step",
    "fixed-step-no-exclusion",
    "beta-cap-1",
    "beta-constant",
    "release-at-rest",
    "no-surface",
    "explicit-capped",
    "density-capped",
    "deep-capped",
];

/// The names of [`catalogue`].
pub fn names() -> Vec<String> {
    catalogue().into_iter().map(|r| r.name).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_match_the_catalogue() {
        assert_eq!(names(), NAMES.map(String::from).to_vec());
    }
}

/// Settings of the study.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Output directory.
    pub out: PathBuf,
    /// First seed.
    pub seed: u64,
    /// Seeds per run (default [`DEFAULT_SEEDS`]).
    pub seeds: usize,
    /// The reduced matrix of `reproduce --quick`.
    pub quick: bool,
    /// Which readings (`None`: every reading that is not [`Reading::extended`], or all of them
    /// with `all`), in catalogue order.
    pub readings: Option<Vec<String>>,
    /// With `readings = None`: the extended readings too.
    pub all: bool,
    /// The bootstrap of the intervals.
    pub bootstrap: Bootstrap,
}

impl Options {
    /// All readings, [`DEFAULT_SEEDS`] seeds from 1, the full matrix, into `out`.
    pub fn new(out: impl Into<PathBuf>) -> Self {
        Self {
            out: out.into(),
            seed: 1,
            seeds: DEFAULT_SEEDS,
            quick: false,
            readings: None,
            all: false,
            bootstrap: Bootstrap::default(),
        }
    }
}

/// Why the study failed (a reading whose reproduction fails is a row with its error, not a
/// failure of the study).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReadingsError {
    /// A reading name that is not in the catalogue.
    #[error("--readings: unknown reading {name:?}; known: {known}")]
    Unknown {
        /// The name given.
        name: String,
        /// The known names, comma-separated.
        known: String,
    },
    /// No reading was asked for, or no seed.
    #[error("nothing to run: {0}")]
    Empty(&'static str),
    /// Writing an output failed.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// Drawing the figure failed.
    #[error(transparent)]
    Figure(#[from] figures::FigureError),
}

/// A statistic with its 95 % interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WithCi {
    /// The value.
    pub value: f64,
    /// Its interval (`None` below 4 seeds).
    pub ci: Option<Interval>,
}

/// One reading's row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// The reading.
    pub name: String,
    /// What it reads.
    pub reads: String,
    /// The scene keys it sets (`key = value`).
    pub keys: Vec<String>,
    /// The reproduction's error, if it failed as a whole (then every number is absent).
    pub error: Option<String>,
    /// Runs that failed (runaways, release overlaps), multi and single, over all seeds.
    pub failed_runs: usize,
    /// Runs in all.
    pub runs: usize,
    /// Multi/single mean SH, mean over the matrix.
    pub sh_mean: Option<WithCi>,
    /// Multi/single 95th percentile of SH.
    pub sh_p95: Option<WithCi>,
    /// Multi/single largest hop.
    pub sh_max: Option<WithCi>,
    /// Multi/single mean SV.
    pub sv_mean: Option<WithCi>,
    /// Multi mean SH over single p95 SH.
    pub sh_mean_over_single_p95: Option<WithCi>,
    /// Eq. 15's b of the multi-particle mean SH/D.
    pub sh_b: Option<WithCi>,
    /// Eq. 15's c.
    pub sh_c: Option<WithCi>,
    /// Eq. 16's b of the multi-particle mean SV/u*.
    pub sv_b: Option<WithCi>,
    /// Eq. 16's c.
    pub sv_c: Option<WithCi>,
    /// RMS of ln(our mean-SH fit / Eq. 15) over the matrix.
    pub rms_eq15: Option<f64>,
    /// RMS of ln(our SV fit / Eq. 16) over the matrix.
    pub rms_eq16: Option<f64>,
    /// The SH ratio's interval meets the paper's 2–2.5.
    pub sh_in_paper_band: Option<bool>,
    /// The SV ratio's interval lies below 1 (the paper: multi lower).
    pub sv_lower: Option<bool>,
    /// Wall time of this reading's reproduction (s).
    pub wall_seconds: f64,
}

/// `readings.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Study {
    /// Crate version.
    pub version: &'static str,
    /// First seed.
    pub seed: u64,
    /// Seeds per run.
    pub seeds: usize,
    /// Reduced matrix?
    pub quick: bool,
    /// One row per reading.
    pub rows: Vec<Row>,
    /// The findings, in words, from the rows.
    pub findings: Vec<String>,
    /// The table and findings as markdown (what `reproduce` quotes).
    pub summary_md: String,
    /// Wall time (s).
    pub wall_seconds: f64,
}

fn with_ci(r: &reproduce::RatioSummary) -> WithCi {
    WithCi {
        value: r.mean,
        ci: r.ci,
    }
}

fn row_of(reading: &Reading, report: Result<Report, reproduce::ReproduceError>) -> Row {
    let keys = reading
        .overrides
        .iter()
        .map(|(k, v)| format!("{k} = {v}"))
        .collect();
    let mut row = Row {
        name: reading.name.clone(),
        reads: reading.reads.clone(),
        keys,
        error: None,
        failed_runs: 0,
        runs: 0,
        sh_mean: None,
        sh_p95: None,
        sh_max: None,
        sv_mean: None,
        sh_mean_over_single_p95: None,
        sh_b: None,
        sh_c: None,
        sv_b: None,
        sv_c: None,
        rms_eq15: None,
        rms_eq16: None,
        sh_in_paper_band: None,
        sv_lower: None,
        wall_seconds: 0.0,
    };
    let r = match report {
        Ok(r) => r,
        Err(e) => {
            row.error = Some(crate::error_chain(&e));
            return row;
        }
    };
    row.failed_runs = r.runs.iter().map(|x| x.failures.len()).sum();
    row.runs = 2 * r.runs.len() * r.seeds;
    let v = &r.single_vs_multi;
    row.sh_mean = Some(with_ci(&v.sh_mean));
    row.sh_p95 = Some(with_ci(&v.sh_p95));
    row.sh_max = Some(with_ci(&v.sh_max));
    row.sv_mean = Some(with_ci(&v.sv_mean));
    row.sh_mean_over_single_p95 = Some(with_ci(&v.sh_mean_over_single_p95));
    let f = &r.fits_ci;
    row.sh_b = Some(WithCi {
        value: f.sh_mean.fit.b,
        ci: f.sh_mean.b,
    });
    row.sh_c = Some(WithCi {
        value: f.sh_mean.fit.c,
        ci: f.sh_mean.c,
    });
    row.sv_b = Some(WithCi {
        value: f.sv_mean.fit.b,
        ci: f.sv_mean.b,
    });
    row.sv_c = Some(WithCi {
        value: f.sv_mean.fit.c,
        ci: f.sv_mean.c,
    });
    let pts: Vec<(f64, f64)> = r
        .runs
        .iter()
        .filter(|x| x.condition.in_matrix)
        .map(|x| (x.d_star, x.t_star))
        .collect();
    let rms = |fit: &crate::analysis::PowerLawFit, p: (f64, f64, f64)| {
        (pts.iter()
            .map(|&(d, t)| {
                (fit.predict(d, t) / (p.0 * d.powf(p.1) * t.powf(p.2)))
                    .ln()
                    .powi(2)
            })
            .sum::<f64>()
            / pts.len().max(1) as f64)
            .sqrt()
    };
    row.rms_eq15 = Some(rms(&r.fits.sh_mean, PAPER_EQ15));
    row.rms_eq16 = Some(rms(&r.fits.sv_mean, PAPER_EQ16));
    // "Meets the band": the interval (or, without one, the value) reaches into [2, 2.5].
    let (lo, hi) = v
        .sh_mean
        .ci
        .map_or((v.sh_mean.mean, v.sh_mean.mean), |i| (i.lo, i.hi));
    row.sh_in_paper_band = Some(hi >= 2.0 && lo <= 2.5);
    row.sv_lower = Some(v.sv_mean.ci.map_or(v.sv_mean.mean < 1.0, |i| i.hi < 1.0));
    row
}

/// Runs the study and writes `readings.json`, `readings.csv`, `report.md` and `readings.png`
/// into `opts.out`. `progress` counts runs over all readings.
pub fn study(opts: &Options, progress: &dyn ProgressSink) -> Result<Study, ReadingsError> {
    let start = std::time::Instant::now();
    if opts.seeds == 0 {
        return Err(ReadingsError::Empty("--seeds must be at least 1"));
    }
    let all = catalogue();
    let chosen: Vec<Reading> = match &opts.readings {
        None => all
            .into_iter()
            .filter(|r| opts.all || !r.extended)
            .collect(),
        Some(names) => {
            if names.is_empty() {
                return Err(ReadingsError::Empty("--readings names none"));
            }
            names
                .iter()
                .map(|n| {
                    all.iter().find(|r| &r.name == n).cloned().ok_or_else(|| {
                        ReadingsError::Unknown {
                            name: n.clone(),
                            known: names_joined(),
                        }
                    })
                })
                .collect::<Result<_, _>>()?
        }
    };
    let per = 2 * reproduce::conditions(opts.quick).len() as u64 * opts.seeds as u64;
    progress.start(per * chosen.len() as u64, "runs");
    let quiet = Counted { inner: progress };
    let rows: Vec<Row> = chosen
        .iter()
        .map(|rd| {
            let ro = reproduce::Options {
                seed: opts.seed,
                seeds: opts.seeds,
                quick: opts.quick,
                bootstrap: opts.bootstrap,
                reading: (rd.name != "default").then(|| rd.clone()),
                ..reproduce::Options::new(&opts.out)
            };
            let t0 = std::time::Instant::now();
            let mut row = row_of(rd, reproduce::compute(&ro, &quiet));
            row.wall_seconds = t0.elapsed().as_secs_f64();
            row
        })
        .collect();
    progress.finish();
    let findings = findings(&rows);
    let summary_md = summary_markdown(&rows, &findings, opts);
    let study = Study {
        version: env!("CARGO_PKG_VERSION"),
        seed: opts.seed,
        seeds: opts.seeds,
        quick: opts.quick,
        rows,
        findings,
        summary_md,
        wall_seconds: start.elapsed().as_secs_f64(),
    };
    std::fs::create_dir_all(&opts.out).map_err(|source| OutputError::Io {
        path: opts.out.clone(),
        source,
    })?;
    write_json_atomic(&opts.out.join("readings.json"), &study)?;
    write_atomic(
        &opts.out.join("readings.csv"),
        csv_of(&study.rows).as_bytes(),
    )?;
    write_atomic(
        &opts.out.join("report.md"),
        report_markdown(&study).as_bytes(),
    )?;
    figure(&opts.out.join("readings.png"), &study.rows)?;
    Ok(study)
}

/// Forwards the per-run steps of each reading's reproduction to the study's sink and ignores
/// their `start`/`finish`.
struct Counted<'a> {
    inner: &'a dyn ProgressSink,
}

impl ProgressSink for Counted<'_> {
    fn start(&self, _total: u64, _what: &str) {}
    fn inc(&self, n: u64) {
        self.inner.inc(n);
    }
    fn finish(&self) {}
}

fn names_joined() -> String {
    names().join(", ")
}

fn findings(rows: &[Row]) -> Vec<String> {
    let mut out = Vec::new();
    let both: Vec<&str> = rows
        .iter()
        .filter(|r| r.sh_in_paper_band == Some(true) && r.sv_lower == Some(true))
        .map(|r| r.name.as_str())
        .collect();
    let sh_only: Vec<&str> = rows
        .iter()
        .filter(|r| r.sh_in_paper_band == Some(true) && r.sv_lower != Some(true))
        .map(|r| r.name.as_str())
        .collect();
    let sv_only: Vec<&str> = rows
        .iter()
        .filter(|r| r.sv_lower == Some(true) && r.sh_in_paper_band != Some(true))
        .map(|r| r.name.as_str())
        .collect();
    let list = |v: &[&str]| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join(", ")
        }
    };
    // Every reading of the catalogue that did not run: the extended ones (not run by default)
    // and, with `--readings`, those the list left out (trial 18: only the extended ones were
    // named, so a `--readings` run read as if it had run the others).
    let not_run = |extended: bool| -> Vec<&str> {
        NAMES
            .iter()
            .copied()
            .filter(|n| preset(n).is_some_and(|r| r.extended == extended))
            .filter(|n| !rows.iter().any(|r| r.name == *n))
            .collect()
    };
    const EXTENDED: &str = "the extended readings; `--all` or `--readings` runs them";
    let sentence = match (not_run(false).join(", "), not_run(true).join(", ")) {
        (l, e) if l.is_empty() && e.is_empty() => None,
        // Without `--readings`: the sentence as it was before trial 18.
        (l, e) if l.is_empty() => Some(format!("Not run ({EXTENDED}): {e}.")),
        (l, e) if e.is_empty() => Some(format!("Not run: {l} (left out by `--readings`).")),
        (l, e) => Some(format!(
            "Not run: {l} (left out by `--readings`); {e} ({EXTENDED})."
        )),
    };
    out.extend(sentence);
    out.push(format!(
        "Readings whose multi/single mean-SH interval reaches 2–2.5 and whose SV ratio lies \
         below 1 (the paper's two findings together): {}.",
        list(&both)
    ));
    out.push(format!(
        "SH in 2–2.5 but SV not lower: {}. SV lower but SH not in 2–2.5: {}.",
        list(&sh_only),
        list(&sv_only)
    ));
    if let Some(best) = rows
        .iter()
        .filter_map(|r| Some((r, r.sh_mean?.value)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
    {
        out.push(format!(
            "The largest mean-SH ratio is {:.2} ({}).",
            best.1, best.0.name
        ));
    }
    if let Some(best) = rows
        .iter()
        .filter_map(|r| Some((r, r.rms_eq15?)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
    {
        out.push(format!(
            "Closest to Eq. 15 (RMS log error of the mean-SH fit): {} at {:.2}.",
            best.0.name, best.1
        ));
    }
    let failed: Vec<String> = rows
        .iter()
        .filter(|r| r.runs > 0 && r.failed_runs * 5 > r.runs)
        .map(|r| format!("{} ({} of {})", r.name, r.failed_runs, r.runs))
        .collect();
    if !failed.is_empty() {
        out.push(format!(
            "More than a fifth of the runs failed (runaways under uncapped β, release \
             overlaps) in: {}; their means are over the surviving seeds, a selection.",
            failed.join(", ")
        ));
    }
    out
}

fn fmt_ci(x: Option<WithCi>) -> String {
    match x {
        None => "–".into(),
        Some(WithCi { value, ci: None }) => format!("{value:.2}"),
        Some(WithCi { value, ci: Some(i) }) => format!("{value:.2} [{:.2}, {:.2}]", i.lo, i.hi),
    }
}

fn summary_markdown(rows: &[Row], findings: &[String], opts: &Options) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} seeds from {}{}; multi/single ratios are means over the matrix with 95 % bootstrap \
         intervals over seeds; b, c: Eq. 15–16's exponents of the multi-particle fits (paper \
         SH 0.325, 0.511; SV 0.163, 0.193); RMS: log error of the fit against the paper's \
         equation over the matrix.\n",
        opts.seeds,
        opts.seed,
        if opts.quick { ", quick matrix" } else { "" }
    );
    let _ = writeln!(
        s,
        "| reading | SH mean ratio | SH p95 ratio | SH max ratio | SV ratio | SH mean / single p95 | SH b | SH c | RMS Eq. 15 | SV b | SV c | RMS Eq. 16 | failed runs |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in rows {
        if let Some(e) = &r.error {
            let _ = writeln!(s, "| {} | failed: {e} | | | | | | | | | | | |", r.name);
            continue;
        }
        let num = |x: Option<f64>| x.map_or("–".into(), |v| format!("{v:.2}"));
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {}/{} |",
            r.name,
            fmt_ci(r.sh_mean),
            fmt_ci(r.sh_p95),
            fmt_ci(r.sh_max),
            fmt_ci(r.sv_mean),
            fmt_ci(r.sh_mean_over_single_p95),
            fmt_ci(r.sh_b),
            fmt_ci(r.sh_c),
            num(r.rms_eq15),
            fmt_ci(r.sv_b),
            fmt_ci(r.sv_c),
            num(r.rms_eq16),
            r.failed_runs,
            r.runs
        );
    }
    let _ = writeln!(s);
    for f in findings {
        let _ = writeln!(s, "- {f}");
    }
    s
}

fn report_markdown(st: &Study) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Readings of Lee, You & Lin (2002): which ambiguity moves the multi/single ratio?\n\n\
         saltation {}. Generated by `saltation study readings`; every number is in \
         `readings.json`. Each reading runs the whole reproduction (the matrix and the Table 1 \
         runs, collisions on and off). docs/model.md §5.4 documents every reading.\n",
        st.version
    );
    let _ = writeln!(s, "{}", st.summary_md);
    let _ = writeln!(s, "## The readings\n");
    for r in &st.rows {
        let keys = if r.keys.is_empty() {
            "no keys".to_string()
        } else {
            format!("`{}`", r.keys.join("`, `"))
        };
        let _ = writeln!(s, "- **{}** ({keys}): {}", r.name, r.reads);
    }
    let _ = writeln!(s, "\nWall time: {:.1} s.", st.wall_seconds);
    s
}

fn csv_of(rows: &[Row]) -> String {
    let mut s = String::from(
        "reading,error,failed_runs,runs,sh_mean,sh_mean_lo,sh_mean_hi,sh_p95,sh_max,sv_mean,sv_mean_lo,sv_mean_hi,sh_mean_over_single_p95,sh_b,sh_c,sv_b,sv_c,rms_eq15,rms_eq16\n",
    );
    let v = |x: Option<WithCi>| x.map_or(String::new(), |w| w.value.to_string());
    let lo = |x: Option<WithCi>| {
        x.and_then(|w| w.ci)
            .map_or(String::new(), |i| i.lo.to_string())
    };
    let hi = |x: Option<WithCi>| {
        x.and_then(|w| w.ci)
            .map_or(String::new(), |i| i.hi.to_string())
    };
    let o = |x: Option<f64>| x.map_or(String::new(), |v| v.to_string());
    for r in rows {
        let err = r
            .error
            .as_deref()
            .unwrap_or("")
            .replace(['"', '\n', ','], " ");
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.name,
            err,
            r.failed_runs,
            r.runs,
            v(r.sh_mean),
            lo(r.sh_mean),
            hi(r.sh_mean),
            v(r.sh_p95),
            v(r.sh_max),
            v(r.sv_mean),
            lo(r.sv_mean),
            hi(r.sv_mean),
            v(r.sh_mean_over_single_p95),
            v(r.sh_b),
            v(r.sh_c),
            v(r.sv_b),
            v(r.sv_c),
            o(r.rms_eq15),
            o(r.rms_eq16)
        ));
    }
    s
}

fn figure(path: &std::path::Path, rows: &[Row]) -> Result<(), ReadingsError> {
    let bars = |pick: fn(&Row) -> Option<WithCi>| -> Vec<Bar> {
        rows.iter()
            .map(|r| {
                let w = pick(r);
                Bar {
                    label: r.name.clone(),
                    value: w.map_or(f64::NAN, |w| w.value),
                    interval: w.and_then(|w| w.ci).map(|i| (i.lo, i.hi)),
                }
            })
            .collect()
    };
    figures::interval_panels(
        path,
        "Multi/single ratios under each reading (95 % intervals; band: the paper's 2–2.5)",
        &[
            (
                "SH mean, multi / single",
                bars(|r| r.sh_mean),
                Some((2.0, 2.5)),
            ),
            (
                "SH mean multi / SH p95 single",
                bars(|r| r.sh_mean_over_single_p95),
                None,
            ),
            ("SV mean, multi / single", bars(|r| r.sv_mean), None),
        ],
    )?;
    Ok(())
}
