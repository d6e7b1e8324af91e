//! `saltation merge DIR`: a sweep's runs gathered into `runs.csv` (one row per run),
//! `points.csv` (per point: the mean over seeds with a 95 % bootstrap interval, resampling
//! seeds) and, with `--fit`, `fits.json` (power laws `a D*^b T*^c` of chosen statistics with
//! bootstrap intervals over seeds).
//!
//! Merge reads the manifest `DIR/sweep.json` and every run it lists. It refuses a directory in
//! which a listed run is missing, or holds a summary whose scene or seed is not the manifest's
//! (naming them), so a half-finished or mixed-up sweep is never averaged. A failed run
//! (`failure.json`) is a complete run: its row says `failed` and why, and the points' means
//! are over their successful seeds (with the count of each).
//!
//! The statistics are every number of a run's `summary.json` under `stats`, `stats_physical`,
//! `collisions`, `counters` (less `wall_seconds`, the one field that varies between two runs of
//! the same scene) and `numbers`, by dotted name (`stats.sh_over_d.mean`). The bytes of
//! `runs.csv` depend only on the runs: a sweep run in shards and merged gives the same file as
//! the same sweep run whole. The bootstrap is seeded ([`Bootstrap`]): merging twice gives the
//! same bytes.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde_json::Value;

use super::sweep::{run_dir, Failure, Sweep};
use crate::analysis::bootstrap::{self, Bootstrap, PowerLawIntervals};
use crate::analysis::FitError;
use crate::io::{OutputError, OutputSet};
use crate::scene::SceneFile;

/// The files `saltation merge` writes (merged into the sweep's directory).
pub const MERGE_FILES: &[&str] = &["runs.csv", "points.csv", "fits.json"];

/// The sections of `summary.json` whose numbers are statistics, in column order.
const SECTIONS: &[&str] = &[
    "stats",
    "stats_physical",
    "collisions",
    "counters",
    "numbers",
];
/// Left out: varies between runs of the same scene.
const EXCLUDED: &[&str] = &["counters.wall_seconds"];

/// Why a merge was refused.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MergeError {
    /// No manifest: not a sweep directory.
    #[error("{}: no sweep.json (not a sweep's output directory; `saltation sweep FILE --out DIR` makes one)", .0.display())]
    NoManifest(PathBuf),
    /// A file could not be read or parsed.
    #[error("cannot read {}: {reason}", .path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// Runs listed in the manifest are missing.
    #[error("{missing} of {total} runs are missing: {} (run the sweep again to complete them; it skips what is done)", .ids)]
    Missing {
        /// How many.
        missing: usize,
        /// Of how many.
        total: usize,
        /// The first few ids.
        ids: String,
    },
    /// Runs whose files do not match the manifest.
    #[error("{count} runs do not match sweep.json: {ids} (their scene or seed differs: remove them and run the sweep again)")]
    Inconsistent {
        /// How many.
        count: usize,
        /// The first few, with what differs.
        ids: String,
    },
    /// `--fit` names no statistic of the runs.
    #[error(
        "--fit {0}: not a statistic of the runs (a column of runs.csv, e.g. stats.sh_over_d.mean)"
    )]
    UnknownStatistic(String),
    /// `--fit` names a statistic of the sweep's runs that none of its successful runs has:
    /// the runs that would have it all failed.
    #[error("--fit {what}: no successful run has this statistic ({failed} of the {total} runs failed: see their failure.json)")]
    NoRunWith {
        /// The statistic.
        what: String,
        /// Failed runs.
        failed: usize,
        /// All runs.
        total: usize,
    },
    /// `--fit` names a statistic that no point has a value of: it is `null` in every
    /// successful run (e.g. `collisions.beta_gt_1_fraction` of runs that resolved no
    /// collision). Until 18 Dec this said "a power-law fit needs at least 4 points …, got 0"
    /// (trial 17).
    #[error("--fit {what}: no point has a value of it (it is null in every successful run{why}); nothing to fit")]
    NoValue {
        /// The statistic.
        what: String,
        /// Why it must be null, where that is known (", every point's scene having a single
        /// grain: no grain–grain collision").
        why: String,
    },
    /// A fit could not be made.
    #[error("--fit {what}")]
    Fit {
        /// The statistic.
        what: String,
        /// Why.
        #[source]
        source: FitError,
    },
    /// Writing failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// One run as merge reads it.
#[derive(Debug, Clone)]
struct Row {
    index: usize,
    id: String,
    point: usize,
    seed: u64,
    /// `None`: the run failed (with its error).
    stats: Result<Vec<(String, Value)>, String>,
}

/// What merge produced.
#[derive(Debug, Clone, Serialize)]
pub struct Merged {
    /// Runs.
    pub runs: usize,
    /// Failed runs.
    pub failed: usize,
    /// Points.
    pub points: usize,
    /// The fits asked for.
    pub fits: Vec<FitRow>,
}

/// One `--fit` of `fits.json`.
#[derive(Debug, Clone, Serialize)]
pub struct FitRow {
    /// The statistic fitted (a column of `runs.csv`).
    pub statistic: String,
    /// The fit and its intervals.
    #[serde(flatten)]
    pub fit: PowerLawIntervals,
    /// Points used (a point with no seed that has the statistic, or with non-positive values,
    /// is left out).
    pub points_used: usize,
    /// The fewest and most seeds that have the statistic at a point used: the fit's mean at a
    /// point is over those, and a point backed by one seed widens the bootstrap intervals
    /// (`fit.seeds` is the sweep's seeds, resampled jointly; trial 16).
    pub seeds_per_point: SeedsPerPoint,
}

/// [`FitRow::seeds_per_point`]: `0, 0` when no point was used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct SeedsPerPoint {
    /// Fewest seeds with the statistic at a used point.
    pub min: usize,
    /// Most.
    pub max: usize,
}

fn read_json(path: &Path) -> Result<Value, MergeError> {
    let text = std::fs::read_to_string(path).map_err(|e| MergeError::Read {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    serde_json::from_str(&text).map_err(|e| MergeError::Read {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
}

/// Flattens the numbers of `v` under `prefix` into `out` (JSON order: sorted keys).
fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, Value)>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                flatten(&format!("{prefix}.{k}"), x, out);
            }
        }
        Value::Number(_) | Value::Null if !EXCLUDED.contains(&prefix) => {
            out.push((prefix.to_string(), v.clone()));
        }
        _ => {}
    }
}

fn cell(v: &Value) -> String {
    match v {
        Value::Number(n) => match (n.as_u64(), n.as_i64(), n.as_f64()) {
            (Some(u), _, _) => u.to_string(),
            (_, Some(i), _) => i.to_string(),
            (_, _, Some(f)) => format!("{f}"),
            _ => n.to_string(),
        },
        _ => String::new(),
    }
}

fn list(ids: &[String]) -> String {
    let mut s = ids.iter().take(5).cloned().collect::<Vec<_>>().join(", ");
    if ids.len() > 5 {
        s.push_str(&format!(" and {} more", ids.len() - 5));
    }
    s
}

/// The columns of the statistics a merge of `sweep`'s runs will read (`runs.csv`'s, after its
/// point and run columns), known before any run exists: each point's summary as it is before
/// running ([`crate::io::RunSummary::before_running`]) has the fields of every summary of
/// that point's runs. By section, sorted within it, the union over the points (as `merge`).
pub fn prospective_columns(sweep: &Sweep) -> Result<Vec<String>, MergeError> {
    let scenes: Vec<SceneFile> = sweep.points.iter().map(|p| p.scene.clone()).collect();
    Ok(prospective(&scenes)?.0)
}

/// The statistic columns and each point's `(D*, T*)` of runs of `scenes` (one a point), known
/// before running ([`prospective_columns`]).
/// The statistic columns, and each point's `(D*, T*)`.
type Prospective = (Vec<String>, Vec<(f64, f64)>);

fn prospective(scenes: &[SceneFile]) -> Result<Prospective, MergeError> {
    let mut names: Vec<BTreeSet<String>> = vec![BTreeSet::new(); SECTIONS.len()];
    let mut design = Vec::new();
    for (i, file) in scenes.iter().enumerate() {
        let at = |e: String| MergeError::Read {
            path: PathBuf::from(format!("sweep point {i}")),
            reason: e,
        };
        let scene = file.clone().validate().map_err(|e| at(e.to_string()))?;
        let summary = crate::io::RunSummary::before_running(&scene);
        design.push((summary.numbers.d_star, summary.numbers.t_star));
        let v = serde_json::to_value(&summary).map_err(|e| at(e.to_string()))?;
        for (k, sec) in SECTIONS.iter().enumerate() {
            let mut out = Vec::new();
            flatten(sec, &v[*sec], &mut out);
            let within = format!("{sec}.");
            names[k].extend(
                out.into_iter()
                    .map(|(n, _)| n)
                    .filter(|n| n.starts_with(&within)),
            );
        }
    }
    Ok((names.into_iter().flatten().collect(), design))
}

/// Checks `fits` against the statistics `sweep`'s runs will have ([`prospective_columns`]),
/// before they exist: a job script checks its merge options so before it queues the runs,
/// instead of finding a misspelt `--fit` in the merge job's log after every run (trial 6).
///
/// The fit's design is checked too: its points' D* and T* are known before running, so a sweep
/// of fewer than 4 points, or whose D* and T* do not each take two values independently (one
/// grain size, say), is refused here as the merge would refuse it after every run (trial 9).
/// What only the runs can tell (a statistic that is zero, or not positive, at some point; runs
/// that fail) is not.
pub fn check_fits(sweep: &Sweep, fits: &[String]) -> Result<(), MergeError> {
    let scenes: Vec<SceneFile> = sweep.points.iter().map(|p| p.scene.clone()).collect();
    let (columns, design) = prospective(&scenes)?;
    if let Some(f) = fits.iter().find(|f| !columns.contains(f)) {
        return Err(MergeError::UnknownStatistic(f.clone()));
    }
    // A grain alone never collides: its share of collisions with β > 1 is null in every run
    // (trial 17: the check said ok, and the merge after every run refused the fit).
    let single = scenes
        .iter()
        .all(|f| f.clone().validate().is_ok_and(|s| s.count == 1));
    if let Some(f) = fits
        .iter()
        .find(|f| single && f.as_str() == "collisions.beta_gt_1_fraction")
    {
        return Err(MergeError::NoValue {
            what: f.clone(),
            why: SINGLE_GRAIN.to_string(),
        });
    }
    if let Some(f) = fits.first() {
        let (d, t): (Vec<f64>, Vec<f64>) = design.into_iter().unzip();
        crate::analysis::fit_power_law(&d, &t, &vec![1.0; d.len()]).map_err(|source| {
            MergeError::Fit {
                what: f.clone(),
                source,
            }
        })?;
    }
    Ok(())
}

/// Why a statistic of collisions is null in every run of single-grain scenes.
const SINGLE_GRAIN: &str = ", every point's scene having a single grain: no grain–grain collision";

/// Merges the sweep in `dir`: writes `runs.csv`, `points.csv` and (with `fits`) `fits.json`
/// into `dir` as one set.
pub fn merge(dir: &Path, fits: &[String], boot: &Bootstrap) -> Result<Merged, MergeError> {
    let manifest_path = dir.join("sweep.json");
    if !manifest_path.is_file() {
        return Err(MergeError::NoManifest(dir.to_path_buf()));
    }
    let set = OutputSet::merge(dir, MERGE_FILES)?;
    let manifest = read_json(&manifest_path)?;
    let bad_manifest = |what: &str| MergeError::Read {
        path: manifest_path.clone(),
        reason: format!("not a sweep manifest ({what})"),
    };
    let keys: Vec<String> = manifest["keys"]
        .as_array()
        .ok_or_else(|| bad_manifest("keys"))?
        .iter()
        .map(|k| k.as_str().unwrap_or_default().to_string())
        .collect();
    let points = manifest["points"]
        .as_array()
        .ok_or_else(|| bad_manifest("points"))?;
    let runs = manifest["runs"]
        .as_array()
        .ok_or_else(|| bad_manifest("runs"))?;
    let n_seeds = manifest["seeds"]
        .as_array()
        .ok_or_else(|| bad_manifest("seeds"))?
        .len();

    // Read every run, collecting the missing and the inconsistent.
    let (mut rows, mut missing, mut inconsistent) = (Vec::new(), Vec::new(), Vec::new());
    for r in runs {
        let (Some(index), Some(id), Some(point), Some(seed)) = (
            r["index"].as_u64(),
            r["id"].as_str(),
            r["point"].as_u64(),
            r["seed"].as_u64(),
        ) else {
            return Err(bad_manifest("a run"));
        };
        let d = run_dir(dir, id);
        let (summary, failure) = (d.join("summary.json"), d.join("failure.json"));
        let stats = if summary.is_file() {
            let s = read_json(&summary)?;
            let mut expected = points
                .get(point as usize)
                .map(|p| p["scene"].clone())
                .ok_or_else(|| bad_manifest("a run's point"))?;
            expected["seed"] = Value::from(seed);
            if s["scene"] != expected || s["seed"].as_u64() != Some(seed) {
                inconsistent.push(id.to_string());
                continue;
            }
            let mut out = Vec::new();
            for sec in SECTIONS {
                flatten(sec, &s[*sec], &mut out);
            }
            Ok(out)
        } else if failure.is_file() {
            let f: Failure =
                serde_json::from_value(read_json(&failure)?).map_err(|e| MergeError::Read {
                    path: failure.clone(),
                    reason: e.to_string(),
                })?;
            if f.id != id || f.seed != seed {
                inconsistent.push(id.to_string());
                continue;
            }
            Err(f.error)
        } else {
            missing.push(id.to_string());
            continue;
        };
        rows.push(Row {
            index: index as usize,
            id: id.to_string(),
            point: point as usize,
            seed,
            stats,
        });
    }
    if !missing.is_empty() {
        return Err(MergeError::Missing {
            missing: missing.len(),
            total: runs.len(),
            ids: list(&missing),
        });
    }
    if !inconsistent.is_empty() {
        return Err(MergeError::Inconsistent {
            count: inconsistent.len(),
            ids: list(&inconsistent),
        });
    }

    // Columns: by section, then sorted within it; the union over all runs.
    let mut columns: Vec<String> = Vec::new();
    for sec in SECTIONS {
        let mut names = BTreeSet::new();
        for r in &rows {
            if let Ok(s) = &r.stats {
                for (k, _) in s {
                    if k.starts_with(&format!("{sec}.")) {
                        names.insert(k.clone());
                    }
                }
            }
        }
        columns.extend(names);
    }
    let value_of = |r: &Row, c: &str| -> Option<f64> {
        r.stats
            .as_ref()
            .ok()
            .and_then(|s| s.iter().find(|(k, _)| k == c))
            .and_then(|(_, v)| v.as_f64())
    };
    let point_value = |p: usize, k: &str| -> String {
        points[p]["values"][k]
            .as_str()
            .unwrap_or_default()
            .to_string()
    };

    // runs.csv
    let runs_path = set.target().join("runs.csv");
    let mut w = csv::Writer::from_writer(Vec::new());
    let enc = |e: csv::Error| OutputError::encode(&runs_path, e);
    let mut header: Vec<String> = vec!["index".into(), "id".into(), "point".into(), "seed".into()];
    header.extend(keys.iter().cloned());
    header.extend(["status".into(), "error".into()]);
    header.extend(columns.iter().cloned());
    w.write_record(&header).map_err(enc)?;
    for r in &rows {
        let mut rec = vec![
            r.index.to_string(),
            r.id.clone(),
            r.point.to_string(),
            r.seed.to_string(),
        ];
        rec.extend(keys.iter().map(|k| point_value(r.point, k)));
        match &r.stats {
            Ok(s) => {
                rec.extend(["ok".to_string(), String::new()]);
                rec.extend(columns.iter().map(|c| {
                    s.iter()
                        .find(|(k, _)| k == c)
                        .map_or_else(String::new, |(_, v)| cell(v))
                }));
            }
            Err(e) => {
                rec.extend(["failed".to_string(), e.clone()]);
                rec.extend(columns.iter().map(|_| String::new()));
            }
        }
        w.write_record(&rec).map_err(enc)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| OutputError::encode(&runs_path, e.into_error()))?;
    set.write("runs.csv", &bytes)?;

    // Per point: the runs in seed order (the manifest's order).
    let mut by_point: Vec<Vec<&Row>> = vec![Vec::new(); points.len()];
    for r in &rows {
        by_point[r.point].push(r);
    }
    for v in &mut by_point {
        v.sort_by_key(|r| r.index);
    }

    // points.csv: mean and interval of each statistic over the point's successful seeds that
    // have it, and their number (`.n`: a run with no counted hop has no hop statistics; until
    // 18 Dec the mean of the seeds that had one stood beside the count of all successful
    // seeds, with nothing to say it was fewer: trial 15).
    let points_path = set.target().join("points.csv");
    let mut w = csv::Writer::from_writer(Vec::new());
    let enc = |e: csv::Error| OutputError::encode(&points_path, e);
    let mut header: Vec<String> = vec!["point".into()];
    header.extend(keys.iter().cloned());
    header.extend(["runs".into(), "ok".into(), "failed".into()]);
    for c in &columns {
        header.extend([
            c.clone(),
            format!("{c}.lo"),
            format!("{c}.hi"),
            format!("{c}.n"),
        ]);
    }
    w.write_record(&header).map_err(enc)?;
    let f = |v: f64| {
        if v.is_finite() {
            format!("{v}")
        } else {
            String::new()
        }
    };
    for (p, prs) in by_point.iter().enumerate() {
        let ok: Vec<&&Row> = prs.iter().filter(|r| r.stats.is_ok()).collect();
        let mut rec = vec![p.to_string()];
        rec.extend(keys.iter().map(|k| point_value(p, k)));
        rec.extend([
            prs.len().to_string(),
            ok.len().to_string(),
            (prs.len() - ok.len()).to_string(),
        ]);
        for c in &columns {
            let vals: Vec<f64> = ok.iter().filter_map(|r| value_of(r, c)).collect();
            match boot.mean(&vals) {
                Some(i) => rec.extend([f(i.estimate), f(i.lo), f(i.hi)]),
                None => {
                    let m = if vals.is_empty() {
                        f64::NAN
                    } else {
                        vals.iter().sum::<f64>() / vals.len() as f64
                    };
                    rec.extend([f(m), String::new(), String::new()]);
                }
            }
            rec.push(vals.len().to_string());
        }
        w.write_record(&rec).map_err(enc)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| OutputError::encode(&points_path, e.into_error()))?;
    set.write("points.csv", &bytes)?;

    // fits.json
    let mut fit_rows = Vec::new();
    for stat in fits {
        if !columns.contains(stat) {
            // A statistic of these points' runs that no successful run has (every run that
            // would have it failed) is named as such, not as unknown (trial 9).
            let scenes: Option<Vec<SceneFile>> = points
                .iter()
                .map(|p| serde_json::from_value(p["scene"].clone()).ok())
                .collect();
            let known = scenes
                .and_then(|s| prospective(&s).ok())
                .is_some_and(|(c, _)| c.contains(stat));
            if known {
                let failed = rows.iter().filter(|r| r.stats.is_err()).count();
                return Err(MergeError::NoRunWith {
                    what: stat.clone(),
                    failed,
                    total: rows.len(),
                });
            }
            return Err(MergeError::UnknownStatistic(stat.clone()));
        }
        let (mut d, mut t, mut y) = (Vec::new(), Vec::new(), Vec::new());
        // Whether any successful run has a value of the statistic (not null).
        let has_value = by_point
            .iter()
            .flat_map(|prs| prs.iter())
            .any(|r| value_of(r, stat).is_some());
        for prs in &by_point {
            let ok: Vec<&&Row> = prs.iter().filter(|r| r.stats.is_ok()).collect();
            let (Some(ds), Some(ts)) = (
                ok.first().and_then(|r| value_of(r, "numbers.d_star")),
                ok.first().and_then(|r| value_of(r, "numbers.t_star")),
            ) else {
                continue;
            };
            let row: Vec<Option<f64>> = prs.iter().map(|r| value_of(r, stat)).collect();
            // A point none of whose seeds has the statistic is not fitted, nor counted in
            // `points_used` (trial 16: 6 used beside a fit of 4 points).
            if row.len() != n_seeds
                || !(ds > 0.0 && ts > 0.0)
                || row.iter().all(Option::is_none)
                || row.iter().flatten().any(|v| !(*v > 0.0))
            {
                continue;
            }
            d.push(ds);
            t.push(ts);
            y.push(row);
        }
        let used = y.len();
        if used == 0 && !has_value {
            return Err(MergeError::NoValue {
                what: stat.clone(),
                why: String::new(),
            });
        }
        let with = |r: &Vec<Option<f64>>| r.iter().flatten().count();
        let seeds_per_point = SeedsPerPoint {
            min: y.iter().map(with).min().unwrap_or(0),
            max: y.iter().map(with).max().unwrap_or(0),
        };
        let fit = bootstrap::power_law(&d, &t, &y, boot).map_err(|source| MergeError::Fit {
            what: stat.clone(),
            source,
        })?;
        fit_rows.push(FitRow {
            statistic: stat.clone(),
            fit,
            points_used: used,
            seeds_per_point,
        });
    }
    if !fits.is_empty() {
        set.write_json(
            "fits.json",
            &serde_json::json!({"bootstrap": boot, "fits": fit_rows}),
        )?;
    }
    set.commit()?;
    Ok(Merged {
        runs: rows.len(),
        failed: rows.iter().filter(|r| r.stats.is_err()).count(),
        points: points.len(),
        fits: fit_rows,
    })
}
