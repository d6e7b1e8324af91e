//! `saltation sweep`: a base scene varied over axes of scene keys and seeds, each run written
//! as its own atomic set, in shards for Slurm job arrays.
//!
//! A sweep file (TOML):
//!
//! ```toml
//! base = "scenes/C-3.toml"      # relative to the sweep file; or an inline [scene] table
//! seeds = 8                     # seeds 1..=8; or a list: [1, 5, 9]
//! records = false               # also write each run's hops.csv/collisions.csv (default false)
//!
//! [axes]                        # the product of the axes; the last axis varies fastest
//! "grains.diameter" = [0.004, 0.006]
//! "collision.beta_max" = [1.0, inf]   # inf: no cap
//! t_star = [1, 4]               # derived: flow.shear_velocity = u*c √(1 + T*)
//! ```
//!
//! or, instead of `[axes]`, a list of points: `[[points]]` tables of the same keys. A key is a
//! dotted path into the scene file (any key `saltation scene --template` shows; a whole section
//! too, e.g. `collision = {}` switches grain–grain collisions off). The derived key `t_star`
//! sets `flow.shear_velocity` to `u*c √(1 + T*)` with the point's `u*c` (its
//! `flow.critical_shear_velocity`, else van Rijn's for its grain), and drops
//! `flow.flume_width`, whose `u*` it replaces. Every point's scene is built and validated
//! before anything runs; a bad one is refused with the scene's own message, prefixed with the
//! point.
//!
//! The runs are the points × the seeds, point-major: run `i` is point `i / seeds`, seed
//! `seeds[i % seeds]`. A run's id is `p<hash>-s<seed>`, `<hash>` the 64-bit FNV-1a of the
//! point's scene (every default filled in, the seed left out) as canonical JSON: it depends on
//! what the run simulates, not on where the point sits in the sweep. Each run writes
//! `DIR/runs/<id>/` as one set ([`crate::io::OutputSet`]): `scene.toml` (the scene with its
//! seed: `saltation run` of it gives the same `summary.json`, apart from `wall_seconds`),
//! `summary.json`, and with `records = true` the run's records; a run that stops with an error
//! (e.g. a runaway) writes `failure.json` instead of `summary.json`. A run whose directory
//! exists is complete and is skipped, so a killed sweep resumes where it stopped.
//! `DIR/sweep.json` is the manifest (the points, the seeds, the runs and their ids), written
//! by whichever shard starts first; a directory whose manifest differs is refused.
//!
//! Shards: `--shard K/N` runs the runs whose index is K modulo N. Runs are independent, so a
//! run's files do not depend on the shard, the order, or the number of threads.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;

use super::ProgressSink;
use crate::io::{to_json, write_json_atomic, OutputError, OutputSet, RunSummary};
use crate::scene::{clip, num, Scene, SceneError, SceneFile, MAX_ECHO_CHARS, MAX_PART_CHARS};
use crate::sim::{simulate_scene_with_progress, Progress, SimError};

/// The files of one run's directory.
pub const SWEEP_RUN_FILES: &[&str] = &[
    "scene.toml",
    "summary.json",
    "failure.json",
    "hops.csv",
    "collisions.csv",
    "trajectories.csv",
];

/// The derived axis key: T*, setting `flow.shear_velocity`.
pub const T_STAR_KEY: &str = "t_star";
/// Allowed range of a `t_star` value: above −1 (u* > 0) and at most 10⁴.
pub const T_STAR_RANGE: (f64, f64) = (-1.0, 1.0e4);
/// Most seeds a sweep may have.
pub const MAX_SEEDS: usize = 100_000;
/// Most runs a sweep may have (points × seeds).
pub const MAX_RUNS: usize = 1_000_000;

/// What is wrong with a sweep, or why it could not run. Every message is one line naming the
/// field or the run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// The file could not be read.
    #[error("cannot read sweep file {path}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The TOML does not parse.
    #[error("sweep does not parse: {}", clip(.0, MAX_PART_CHARS))]
    Parse(String),
    /// A field of the sweep file has a value outside what is allowed.
    #[error("sweep field `{field}` = {}: {}", clip(.value, MAX_ECHO_CHARS), clip(.allowed, MAX_PART_CHARS))]
    Invalid {
        /// The field, e.g. `seeds` or `axes."grains.diameter"`.
        field: String,
        /// The value as echoed.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// The base scene could not be read.
    #[error("sweep field `base` = {}: cannot read it", .path.display())]
    Base {
        /// The path, resolved against the sweep file's directory.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A point's scene is not a valid scene.
    #[error("sweep point {index} ({})", clip(.label, MAX_PART_CHARS))]
    Point {
        /// The point's index (from 0).
        index: usize,
        /// Its key = value pairs.
        label: String,
        /// The scene's own message.
        #[source]
        source: SceneError,
    },
    /// Two points give the same scene.
    #[error("sweep points {first} and {second} give the same scene ({}): a run would be done twice", clip(.label, MAX_PART_CHARS))]
    Duplicate {
        /// The first point.
        first: usize,
        /// The second.
        second: usize,
        /// The second's key = value pairs.
        label: String,
    },
    /// Two keys of a point set the same value.
    #[error("sweep point {index}: keys {keys} overlap ({why}): give one of them")]
    Overlap {
        /// The point.
        index: usize,
        /// The two keys.
        keys: String,
        /// Why they overlap.
        why: String,
    },
    /// The output directory holds files that are not a sweep's.
    #[error("{}: holds `{entry}`, which is not a sweep's (no sweep.json): use an empty or new --out", .dir.display())]
    Foreign {
        /// The directory.
        dir: PathBuf,
        /// One foreign entry.
        entry: String,
    },
    /// The shard is not `K/N` with `0 ≤ K < N`.
    #[error("shard {0}: must be K/N with 0 <= K < N (e.g. 0/4), N >= 1")]
    Shard(String),
    /// The output directory holds another sweep.
    #[error("{}: holds a different sweep (its sweep.json differs from this sweep's); use another --out, or remove it", .dir.display())]
    OtherSweep {
        /// The directory.
        dir: PathBuf,
    },
    /// The output directory's `sweep.json` does not read as JSON: damaged after it was written
    /// (it is written atomically), so it cannot tell which sweep the runs are of.
    #[error("{}: its sweep.json is damaged (does not read as JSON), so which sweep the directory holds is unknown; if it holds this sweep, delete only sweep.json and run the sweep again: complete runs are kept (their ids name their scenes, and merge checks each against the manifest)", .dir.display())]
    DamagedManifest {
        /// The directory.
        dir: PathBuf,
    },
    /// Writing failed.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The sweep was cancelled (Ctrl-C); the runs completed so far are kept.
    #[error("cancelled")]
    Cancelled,
}

/// A shard: the runs whose index is `k` modulo `n`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Shard {
    /// This shard, `0 ≤ k < n`.
    pub k: usize,
    /// Number of shards.
    pub n: usize,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { k: 0, n: 1 };

    /// Parses `K/N`.
    pub fn parse(s: &str) -> Result<Self, SweepError> {
        let bad = || SweepError::Shard(clip(s, MAX_ECHO_CHARS));
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n): (usize, usize) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        Self::new(k, n).ok_or_else(bad)
    }

    /// `Some` if `k < n`.
    pub fn new(k: usize, n: usize) -> Option<Self> {
        (n >= 1 && k < n).then_some(Self { k, n })
    }

    /// The shard of a Slurm array task, from `SLURM_ARRAY_TASK_ID` with `SLURM_ARRAY_TASK_MIN`,
    /// `_MAX`, `_STEP` and `_COUNT`: task `id` of the range `min..=max` with step `step` is
    /// shard `(id − min)/step` of `(max − min)/step + 1`. An array given as a list
    /// (`--array=1,3`), whose `_COUNT` is not its range's, is refused: its task ids do not say
    /// which shard they are (use `--shard`). `None` outside an array job. `var` reads a
    /// variable (`std::env::var` in the CLI).
    pub fn from_slurm(var: impl Fn(&str) -> Option<String>) -> Result<Option<Self>, SweepError> {
        let Some(id) = var("SLURM_ARRAY_TASK_ID") else {
            return Ok(None);
        };
        let get = |name: &str| -> Result<Option<usize>, SweepError> {
            var(name)
                .map(|v| {
                    v.trim()
                        .parse()
                        .map_err(|_| SweepError::Shard(format!("{name}={}", clip(&v, 40))))
                })
                .transpose()
        };
        let id = get("SLURM_ARRAY_TASK_ID")?.ok_or_else(|| SweepError::Shard(id.clone()))?;
        let min = get("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        let step = get("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
        let count = get("SLURM_ARRAY_TASK_COUNT")?;
        let n = match (get("SLURM_ARRAY_TASK_MAX")?, count) {
            (Some(max), count) if max >= min => {
                let n = (max - min) / step + 1;
                if count.is_some_and(|c| c != n) {
                    return Err(SweepError::Shard(format!(
                        "SLURM_ARRAY_TASK_COUNT={} but _MIN={min} _MAX={max} _STEP={step} span {n} tasks \
                         (an array given as a list?): submit a range such as --array=0-{}, or pass --shard",
                        count.unwrap_or(0),
                        n.saturating_sub(1)
                    )));
                }
                n
            }
            (_, Some(count)) => count,
            _ => {
                return Err(SweepError::Shard(
                    "SLURM_ARRAY_TASK_ID without SLURM_ARRAY_TASK_MAX or _COUNT".into(),
                ))
            }
        };
        let off = id
            .checked_sub(min)
            .ok_or_else(|| SweepError::Shard(format!("SLURM_ARRAY_TASK_ID={id} < _MIN={min}")))?;
        if off % step != 0 {
            return Err(SweepError::Shard(format!(
                "SLURM_ARRAY_TASK_ID={id} is not on the array's step {step} from _MIN={min}"
            )));
        }
        let k = off / step;
        Self::new(k, n)
            .map(Some)
            .ok_or_else(|| SweepError::Shard(format!("{k}/{n} (from SLURM_ARRAY_TASK_*)")))
    }

    /// Whether run `index` belongs to this shard.
    pub fn contains(&self, index: usize) -> bool {
        index % self.n == self.k
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// One point of a sweep: its key = value assignments and its validated scene (seed aside).
#[derive(Debug, Clone, Serialize)]
pub struct Point {
    /// Index from 0, in sweep order.
    pub index: usize,
    /// The assignments, in the sweep file's order: `(key, value)`.
    #[serde(serialize_with = "serialize_values")]
    pub values: Vec<(String, toml::Value)>,
    /// The point's scene file, every default filled in, no seed.
    pub scene: SceneFile,
    /// The hash of [`Point::scene`] in run ids (16 hex digits).
    pub hash: String,
}

fn serialize_values<S: serde::Serializer>(
    v: &[(String, toml::Value)],
    s: S,
) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeMap;
    let mut m = s.serialize_map(Some(v.len()))?;
    for (k, val) in v {
        m.serialize_entry(k, &value_text(val))?;
    }
    m.end()
}

impl Point {
    /// `key = value, …`.
    pub fn label(&self) -> String {
        label_of(&self.values)
    }

    /// The scene of this point with `seed`, as TOML text (what `scene.toml` holds).
    pub fn scene_toml(&self, seed: u64) -> String {
        let mut f = self.scene.clone();
        f.seed = Some(seed);
        toml::to_string(&f).expect("a scene file serialises")
    }

    /// The validated scene of this point with `seed`, parsed from [`Point::scene_toml`], so
    /// that it is the scene `saltation run` of that file runs.
    pub fn scene_with_seed(&self, seed: u64) -> Result<Scene, SceneError> {
        Scene::from_toml(&self.scene_toml(seed))
    }
}

/// `key = value, …`, each value as in a scene file: a string in quotes (`grains.count = "3"`,
/// where the scene's refusal is of a string: trial 14 found it shown bare, as the number it
/// is not), numbers as [`value_text`] writes them.
fn label_of(values: &[(String, toml::Value)]) -> String {
    if values.is_empty() {
        return "the base scene".into();
    }
    values
        .iter()
        .map(|(k, v)| match v {
            // Quoted and escaped as a scene's refusal echoes it (`Debug`: a newline as `\n`;
            // TOML's own form wrote a multi-line string, its newlines then shown as spaces:
            // trial 17).
            toml::Value::String(s) => format!("{k} = {s:?}"),
            // A whole float keeps its point (trial 16: `grains.count = [6.0]` was labelled
            // `grains.count = 6` beside the scene's refusal of the float 6.0).
            toml::Value::Float(_) => {
                let t = value_text(v);
                if t.contains(['.', 'e', 'E', 'i', 'n']) {
                    format!("{k} = {t}")
                } else {
                    format!("{k} = {t}.0")
                }
            }
            _ => format!("{k} = {}", value_text(v)),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// A value as it appears in `runs.csv` and labels: strings bare, numbers as Rust prints them
/// (`inf` for infinity), anything else as TOML.
pub fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Float(f) => num(*f),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Boolean(b) => b.to_string(),
        other => other.to_string(),
    }
}

/// One run of a sweep.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct RunSpec {
    /// Index from 0: `point · seeds + j`.
    pub index: usize,
    /// Stable id: `p<hash>-s<seed>`.
    pub id: String,
    /// Its point.
    pub point: usize,
    /// Its seed.
    pub seed: u64,
}

/// A validated sweep.
#[derive(Debug, Clone, Serialize)]
pub struct Sweep {
    /// The axes' keys, in order (for `[[points]]`: the union of the points' keys).
    pub keys: Vec<String>,
    /// The points.
    pub points: Vec<Point>,
    /// The seeds.
    pub seeds: Vec<u64>,
    /// Whether each run also writes its records.
    pub records: bool,
    /// The runs, in order.
    pub runs: Vec<RunSpec>,
}

fn invalid(field: impl Into<String>, value: impl std::fmt::Display, allowed: &str) -> SweepError {
    SweepError::Invalid {
        field: field.into(),
        value: clip(&value.to_string(), MAX_ECHO_CHARS),
        allowed: allowed.into(),
    }
}

/// Keys of a sweep file.
const SWEEP_KEYS: &[&str] = &["base", "scene", "seeds", "records", "axes", "points"];

impl Sweep {
    /// Reads and validates a sweep file (`base` is resolved against its directory).
    pub fn from_path(path: &Path) -> Result<Self, SweepError> {
        let text = std::fs::read_to_string(path).map_err(|source| SweepError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Self::parse(&text, dir)
    }

    /// Parses and validates a sweep file's text; a relative `base` is read from `dir`.
    pub fn parse(text: &str, dir: &Path) -> Result<Self, SweepError> {
        let parse_error = |e: toml::de::Error| {
            let msg = e.to_string();
            let head: String = msg.trim().chars().take(4 * MAX_PART_CHARS).collect();
            SweepError::Parse(clip(&head.replace('\n', " "), MAX_PART_CHARS))
        };
        // `seeds` read on its own, as unsigned 64-bit integers: a TOML table holds integers
        // as i64, and seeds from 2^63 up (which a scene's `seed` takes) made the whole file
        // "not parse" (trial 15). The rest is read as a table.
        let raw: RawSweep = toml::from_str(text).map_err(|e| {
            // An integer past u64 (or below i64) under `seeds` is the seeds' refusal, named
            // (trial 16: "does not parse … as i128, expected any value").
            let line = e.span().map(|sp| {
                let start = text[..sp.start].rfind('\n').map_or(0, |i| i + 1);
                (&text[start..], &text[sp.clone()])
            });
            match line {
                Some((line, value))
                    if line.trim_start().starts_with("seeds") && e.message().contains("i128") =>
                {
                    invalid("seeds", value.trim(), &seeds_allowed())
                }
                _ => parse_error(e),
            }
        })?;
        let table = raw.rest;
        for k in table.keys() {
            if !SWEEP_KEYS.contains(&k.as_str()) {
                return Err(invalid(
                    k.clone(),
                    table[k].to_string(),
                    "unknown key: a sweep file has base or [scene], seeds, records, and [axes] or [[points]]",
                ));
            }
        }
        let mut base_dir = dir.to_path_buf();
        let mut base = match (table.get("base"), table.get("scene")) {
            (Some(_), Some(_)) => {
                return Err(invalid(
                    "base",
                    "with [scene]",
                    "give one of base (a scene file) and [scene] (an inline scene)",
                ))
            }
            (None, None) => {
                return Err(invalid(
                    "base",
                    "missing",
                    "give base = \"scene.toml\" (relative to the sweep file) or an inline [scene] table",
                ))
            }
            (Some(toml::Value::String(p)), None) => {
                let path = dir.join(p);
                base_dir = path.parent().map_or(base_dir, Path::to_path_buf);
                let text = std::fs::read_to_string(&path)
                    .map_err(|source| SweepError::Base { path, source })?;
                text.parse::<toml::Table>().map_err(|e| SweepError::Point {
                    index: 0,
                    label: format!("base = {p}"),
                    source: SceneError::Parse(clip(&e.to_string().replace('\n', " "), 400)),
                })?
            }
            (Some(v), None) => return Err(invalid("base", v, "must be a path (a string)")),
            (None, Some(toml::Value::Table(t))) => t.clone(),
            (None, Some(v)) => return Err(invalid("scene", v, "must be a table ([scene])")),
        };
        let seeds = parse_seeds(raw.seeds)?;
        let records = match table.get("records") {
            None => false,
            Some(toml::Value::Boolean(b)) => *b,
            Some(v) => return Err(invalid("records", v, "must be true or false")),
        };
        let (keys, assignments) = match (table.get("axes"), table.get("points")) {
            (Some(_), Some(_)) => {
                return Err(invalid(
                    "points",
                    "with [axes]",
                    "give one of [axes] (a product) and [[points]] (a list)",
                ))
            }
            (Some(toml::Value::Table(axes)), None) => product(axes)?,
            (Some(v), None) => return Err(invalid("axes", v, "must be a table of key = [values]")),
            (None, Some(toml::Value::Array(points))) => listed(points)?,
            (None, Some(v)) => return Err(invalid("points", v, "must be [[points]] tables")),
            (None, None) => (Vec::new(), vec![Vec::new()]),
        };
        // Relative paths in the scene: the base's relative to its own directory, a point's
        // relative to the sweep file's.
        resolve_release_file(&mut base, &base_dir);
        let mut assignments = assignments;
        for values in &mut assignments {
            for (k, v) in values.iter_mut() {
                if k == RELEASE_FILE_KEY {
                    if let toml::Value::String(f) = v {
                        *f = crate::scene::absolute_in(dir, f);
                    }
                }
            }
        }
        if assignments.len().saturating_mul(seeds.len()) > MAX_RUNS {
            return Err(invalid(
                "axes",
                format!("{} points × {} seeds", assignments.len(), seeds.len()),
                &format!("at most {MAX_RUNS} runs"),
            ));
        }
        Self::build(&base, keys, assignments, seeds, records)
    }

    /// A sweep from a base scene table and listed points (each a list of key = value
    /// assignments), as `[[points]]` gives them: how `reproduce --seeds` builds its matrix.
    pub fn from_points(
        base: &toml::Table,
        points: Vec<Vec<(String, toml::Value)>>,
        seeds: Vec<u64>,
    ) -> Result<Self, SweepError> {
        let mut keys: Vec<String> = Vec::new();
        for p in &points {
            for (k, _) in p {
                if !keys.contains(k) {
                    keys.push(k.clone());
                }
            }
        }
        Self::build(base, keys, points, seeds, false)
    }

    fn build(
        base: &toml::Table,
        keys: Vec<String>,
        assignments: Vec<Vec<(String, toml::Value)>>,
        seeds: Vec<u64>,
        records: bool,
    ) -> Result<Self, SweepError> {
        let mut points: Vec<Point> = Vec::with_capacity(assignments.len());
        let mut seen = std::collections::HashMap::new();
        for (index, values) in assignments.into_iter().enumerate() {
            check_overlaps(index, &values)?;
            let point_err = |source| SweepError::Point {
                index,
                label: label_of(&values),
                source,
            };
            let scene = point_scene(base, &values).map_err(point_err)?;
            let json = serde_json::to_string(&scene).expect("a scene file serialises");
            let hash = format!("{:016x}", fnv1a(json.as_bytes()));
            if let Some(&first) = seen.get(&hash) {
                return Err(SweepError::Duplicate {
                    first,
                    second: index,
                    label: label_of(&values),
                });
            }
            seen.insert(hash.clone(), index);
            points.push(Point {
                index,
                values,
                scene,
                hash,
            });
        }
        let runs = points
            .iter()
            .flat_map(|p| seeds.iter().map(move |&s| (p, s)))
            .enumerate()
            .map(|(index, (p, seed))| RunSpec {
                index,
                id: format!("p{}-s{seed}", p.hash),
                point: p.index,
                seed,
            })
            .collect();
        Ok(Self {
            keys,
            points,
            seeds,
            records,
            runs,
        })
    }

    /// The runs of a shard.
    pub fn shard(&self, shard: Shard) -> impl Iterator<Item = &RunSpec> {
        self.runs.iter().filter(move |r| shard.contains(r.index))
    }

    /// The manifest `sweep.json`: the points (assignments and filled-in scenes), the seeds and
    /// the runs. The same sweep gives the same bytes.
    pub fn manifest(&self) -> serde_json::Value {
        serde_json::json!({
            "format": "saltation-sweep-1",
            "keys": self.keys,
            "seeds": self.seeds,
            "records": self.records,
            "points": self.points,
            "runs": self.runs,
        })
    }
}

/// A sweep file as read: `seeds` typed (unsigned 64-bit), the rest as TOML values.
#[derive(serde::Deserialize)]
struct RawSweep {
    seeds: Option<SeedsField>,
    /// Every other key, in the file's order.
    #[serde(flatten)]
    rest: toml::Table,
}

/// A sweep's `seeds` as written.
#[derive(serde::Deserialize)]
#[serde(untagged)]
enum SeedsField {
    /// `seeds = N`.
    Count(u64),
    /// `seeds = [s, …]`, each in [0, 2^64).
    List(Vec<u64>),
    /// Anything else (refused, echoed).
    Other(toml::Value),
}

/// What a sweep's `seeds` may be.
fn seeds_allowed() -> String {
    format!(
        "must be a count in [1, {MAX_SEEDS}] (seeds 1..=count) or a list of distinct integers in [0, 2^64)"
    )
}

fn parse_seeds(v: Option<SeedsField>) -> Result<Vec<u64>, SweepError> {
    let allowed = seeds_allowed();
    let seeds: Vec<u64> = match v {
        None => {
            return Err(invalid(
                "seeds",
                "missing",
                "give seeds = N (seeds 1..=N) or a list: a sweep is an ensemble over seeds",
            ))
        }
        Some(SeedsField::Count(n)) if (1..=MAX_SEEDS as u64).contains(&n) => (1..=n).collect(),
        Some(SeedsField::Count(n)) => return Err(invalid("seeds", n, &allowed)),
        Some(SeedsField::List(a)) if !a.is_empty() && a.len() <= MAX_SEEDS => a,
        Some(SeedsField::List(a)) if a.is_empty() => return Err(invalid("seeds", "[]", &allowed)),
        Some(SeedsField::List(a)) => {
            return Err(invalid(
                "seeds",
                format!("a list of {} seeds", a.len()),
                &format!("{allowed}, at most {MAX_SEEDS} of them"),
            ))
        }
        Some(SeedsField::Other(toml::Value::Array(a))) => {
            // The first entry that is not a seed.
            let bad = a
                .iter()
                .find(|s| !matches!(s, toml::Value::Integer(i) if *i >= 0))
                .cloned()
                .unwrap_or(toml::Value::Array(a));
            return Err(invalid("seeds", bad, &allowed));
        }
        Some(SeedsField::Other(other)) => return Err(invalid("seeds", other, &allowed)),
    };
    let mut sorted = seeds.clone();
    sorted.sort_unstable();
    if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
        return Err(invalid("seeds", w[0], "each seed at most once"));
    }
    Ok(seeds)
}

/// Two keys of one point that set the same value: a section and one of its own keys
/// (`grains` and `grains.diameter`), or `t_star` with the u* it replaces. The run would use
/// one of them while `runs.csv` shows both.
fn check_overlaps(index: usize, values: &[(String, toml::Value)]) -> Result<(), SweepError> {
    let within =
        |outer: &str, inner: &str| inner == outer || inner.starts_with(&format!("{outer}."));
    for (i, (a, _)) in values.iter().enumerate() {
        for (b, _) in &values[i + 1..] {
            if within(a, b) || within(b, a) {
                return Err(SweepError::Overlap {
                    index,
                    keys: format!("`{a}` and `{b}`"),
                    why: "both set the same value".into(),
                });
            }
        }
        if a == T_STAR_KEY {
            for (b, _) in values {
                if ["flow", "flow.shear_velocity", "flow.flume_width"].contains(&b.as_str()) {
                    return Err(SweepError::Overlap {
                        index,
                        keys: format!("`{T_STAR_KEY}` and `{b}`"),
                        why: "t_star sets flow.shear_velocity (and drops flow.flume_width)".into(),
                    });
                }
            }
        }
    }
    Ok(())
}

/// `key` (at `field`, whose value is `value`) can be an axis or a point's key. The seed's
/// refusal echoes the value given (trial 16: it echoed the key's name, "= seed").
fn check_key(field: &str, key: &str, value: &toml::Value) -> Result<(), SweepError> {
    if key == "seed" {
        return Err(invalid(
            field,
            value,
            "the seed is not an axis: use seeds = N or seeds = [..]",
        ));
    }
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(invalid(
            field,
            key,
            "must be a dotted scene key, e.g. grains.diameter",
        ));
    }
    Ok(())
}

/// `[axes]`: the product, last axis fastest.
#[allow(clippy::type_complexity)]
fn product(
    axes: &toml::Table,
) -> Result<(Vec<String>, Vec<Vec<(String, toml::Value)>>), SweepError> {
    if axes.is_empty() {
        // A one-point sweep of the base by accident (a trial's empty table): say so.
        return Err(invalid(
            "axes",
            "{}",
            "is empty: give at least one key = [values], or leave [axes] out for the base scene alone",
        ));
    }
    let mut keys = Vec::new();
    let mut points: Vec<Vec<(String, toml::Value)>> = vec![Vec::new()];
    for (key, values) in axes {
        let field = format!("axes.\"{key}\"");
        check_key(&field, key, values)?;
        let values = match values {
            toml::Value::Array(a) if !a.is_empty() => a,
            other => return Err(invalid(field, other, "must be a non-empty list of values")),
        };
        if points.len().saturating_mul(values.len()) > MAX_RUNS {
            return Err(invalid(
                field,
                values.len(),
                &format!("at most {MAX_RUNS} points"),
            ));
        }
        points = points
            .into_iter()
            .flat_map(|p| {
                values.iter().map(move |v| {
                    let mut q = p.clone();
                    q.push((key.clone(), v.clone()));
                    q
                })
            })
            .collect();
        keys.push(key.clone());
    }
    Ok((keys, points))
}

/// `[[points]]`.
#[allow(clippy::type_complexity)]
fn listed(
    points: &[toml::Value],
) -> Result<(Vec<String>, Vec<Vec<(String, toml::Value)>>), SweepError> {
    if points.is_empty() || points.len() > MAX_RUNS {
        return Err(invalid(
            "points",
            points.len(),
            &format!("must list 1 to {MAX_RUNS} points"),
        ));
    }
    let mut keys: Vec<String> = Vec::new();
    let mut out = Vec::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        let toml::Value::Table(t) = p else {
            return Err(invalid(
                format!("points[{i}]"),
                p,
                "must be a table of key = value",
            ));
        };
        let mut values = Vec::new();
        for (k, v) in t {
            check_key(&format!("points[{i}].\"{k}\""), k, v)?;
            if !keys.contains(k) {
                keys.push(k.clone());
            }
            values.push((k.clone(), v.clone()));
        }
        out.push(values);
    }
    Ok((keys, out))
}

/// Sets the dotted `key` of `table` to `value`, creating tables on the way.
pub fn set_dotted(
    table: &mut toml::Table,
    key: &str,
    value: toml::Value,
) -> Result<(), SceneError> {
    let mut parts: Vec<&str> = key.split('.').collect();
    let last = parts.pop().expect("a non-empty key");
    let mut t = table;
    let mut path = String::new();
    for p in parts {
        if !path.is_empty() {
            path.push('.');
        }
        path.push_str(p);
        let entry = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match entry {
            toml::Value::Table(t) => t,
            _ => {
                return Err(SceneError::Parse(format!(
                    "`{key}`: `{path}` is a value, not a section"
                )))
            }
        };
    }
    t.insert(last.to_string(), value);
    Ok(())
}

/// The dotted key of a `list` release's CSV file, a path.
const RELEASE_FILE_KEY: &str = "grains.release.file";

/// A relative `grains.release.file` of the scene table `t` made relative to `dir`
/// ([`SceneFile::resolve_paths`] on a table).
fn resolve_release_file(t: &mut toml::Table, dir: &Path) {
    let f = t
        .get_mut("grains")
        .and_then(|g| g.get_mut("release"))
        .and_then(|r| r.get_mut("file"));
    if let Some(toml::Value::String(f)) = f {
        *f = crate::scene::absolute_in(dir, f);
    }
}

/// The point's scene: the base with its assignments (then `t_star`), validated; returned with
/// every default filled in and no seed.
fn point_scene(
    base: &toml::Table,
    values: &[(String, toml::Value)],
) -> Result<SceneFile, SceneError> {
    let mut t = base.clone();
    let mut t_star = None;
    for (k, v) in values {
        if k == T_STAR_KEY {
            let x = match v {
                toml::Value::Float(f) => *f,
                toml::Value::Integer(i) => *i as f64,
                other => {
                    let (lo, hi) = T_STAR_RANGE;
                    return Err(SceneError::Invalid {
                        field: T_STAR_KEY,
                        value: clip(&other.to_string(), MAX_ECHO_CHARS),
                        allowed: format!("must be a number in ({}, {}]", num(lo), num(hi)),
                    });
                }
            };
            let (lo, hi) = T_STAR_RANGE;
            if !(x.is_finite() && x > lo && x <= hi) {
                return Err(SceneError::Invalid {
                    field: T_STAR_KEY,
                    value: num(x),
                    allowed: format!("must be in ({}, {}]", num(lo), num(hi)),
                });
            }
            t_star = Some(x);
        } else {
            set_dotted(&mut t, k, v.clone())?;
        }
    }
    let mut file: SceneFile = match toml::Value::Table(t.clone()).try_into() {
        Ok(f) => f,
        // Refused for a value's type: the scene as text says which field and what is
        // allowed, as a scene file's refusal does (`SceneFile::parse`; trial 13: an axis
        // `grains.count = [-1]` got the deserialiser's "expected usize" and no range).
        Err(e) => {
            let e: toml::de::Error = e;
            // (Only a field's refusal: any other, an unknown key among them, keeps the
            // deserialiser's message, which names no line of a text the user never wrote.)
            return Err(toml::to_string(&t)
                .ok()
                .and_then(|text| SceneFile::parse(&text).err())
                .filter(|e| match e {
                    SceneError::Invalid { .. } => true,
                    SceneError::Parse(m) => m.starts_with("scene field"),
                    _ => false,
                })
                .unwrap_or_else(|| {
                    SceneError::Parse(clip(&e.to_string().replace('\n', " "), MAX_PART_CHARS))
                }));
        }
    };
    if let Some(ts) = t_star {
        // u*c does not depend on u*; a base that leaves u* to t_star gets a placeholder only
        // to validate the rest and read u*c (u* enters validation only through finiteness).
        let mut probe = file.clone();
        if probe.flow.shear_velocity.is_none() && probe.flow.flume_width.is_none() {
            probe.flow.shear_velocity = Some(0.05);
        }
        let scene = probe.validate()?;
        file.flow.shear_velocity = Some(scene.critical_shear_velocity * (1.0 + ts).sqrt());
        file.flow.flume_width = None;
    }
    let mut filled = file.validate()?.file;
    filled.seed = None;
    Ok(filled)
}

/// 64-bit FNV-1a (stable across platforms and versions, unlike `std`'s hasher).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// What a sweep (or a shard of it) did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct SweepReport {
    /// Runs of the shard.
    pub runs: usize,
    /// Already complete, skipped.
    pub skipped: usize,
    /// Run now and succeeded.
    pub done: usize,
    /// Run now and stopped with an error (written as `failure.json`).
    pub failed: usize,
}

/// `failure.json`: a run that stopped with an error.
#[derive(Debug, Clone, Serialize, serde::Deserialize, PartialEq)]
pub struct Failure {
    /// The run's id.
    pub id: String,
    /// The seed.
    pub seed: u64,
    /// The error chain.
    pub error: String,
}

/// The result of one run in memory: its summary, or why it failed.
pub type RunResult = Result<RunSummary, SimError>;

/// Runs one point with one seed and summarises it (no files), reporting to `progress` (and
/// stopping when it is cancelled). What `saltation run` computes for the same scene.
pub fn run_one(point: &Point, seed: u64, progress: &Progress) -> RunResult {
    let scene = point
        .scene_with_seed(seed)
        .expect("a point's scene was validated when the sweep was built");
    run_scene_summary(&scene, progress).map(|(s, _)| s)
}

fn run_scene_summary(
    scene: &Scene,
    progress: &Progress,
) -> Result<(RunSummary, crate::sim::WorldOutput), SimError> {
    let start = Instant::now();
    let world = simulate_scene_with_progress(scene, progress)?;
    let wall = start.elapsed().as_secs_f64();
    let mut summary = RunSummary::of(scene, &world.run, wall);
    if scene.collision.is_some() {
        summary.collisions = Some(world.stats.clone());
    }
    Ok((summary, world))
}

/// Runs a set of runs in memory, in parallel (rayon), results in the order given. How
/// `reproduce --seeds` uses the sweep: the same scenes and summaries as `saltation sweep`
/// writes.
pub fn run_in_memory(
    sweep: &Sweep,
    runs: &[&RunSpec],
    progress: &dyn ProgressSink,
    cancel: &Progress,
) -> Vec<RunResult> {
    runs.par_iter()
        .map(|r| {
            let res = run_one(&sweep.points[r.point], r.seed, cancel);
            progress.inc(1);
            res
        })
        .collect()
}

/// The directory of run `id` in a sweep's output directory.
pub fn run_dir(dir: &Path, id: &str) -> PathBuf {
    dir.join("runs").join(id)
}

/// Whether a run's directory holds a complete run: a summary (a JSON object with `scene`,
/// `seed`, `stats` and `counters`) or this run's failure (its id). Sets are written whole (staged, then renamed), so a file that does not parse was
/// damaged afterwards (a full disk, an editor, a copy cut short): that run is not complete and
/// a resumed sweep runs it again, replacing the set, rather than leaving it for `merge` to
/// trip over.
pub fn is_complete(dir: &Path, id: &str) -> bool {
    let d = run_dir(dir, id);
    let read = |name: &str| std::fs::read(d.join(name)).ok();
    // A summary: an object with the parts `merge` reads (a `{}` or another file's JSON is
    // not a run's summary).
    let summary = read("summary.json").is_some_and(|b| {
        serde_json::from_slice::<serde_json::Value>(&b).is_ok_and(|v| {
            ["scene", "seed", "stats", "counters"]
                .iter()
                .all(|k| v.get(k).is_some())
        })
    });
    // A failure: this run's own (its id).
    let failure = || {
        read("failure.json")
            .is_some_and(|b| serde_json::from_slice::<Failure>(&b).is_ok_and(|f| f.id == id))
    };
    summary || failure()
}

/// How many of the shard's runs are already complete in `dir` ([`is_complete`]).
pub fn complete_count(sweep: &Sweep, dir: &Path, shard: Shard) -> usize {
    sweep
        .shard(shard)
        .filter(|r| is_complete(dir, &r.id))
        .count()
}

/// Checks that `dir` can take `sweep`: missing, or a directory without a manifest, or one
/// whose `sweep.json` is this sweep's. What `sweep --check --out DIR` tells before a job is
/// queued. Returns whether `dir` already holds this sweep.
pub fn check_dir(sweep: &Sweep, dir: &Path) -> Result<bool, SweepError> {
    let manifest_path = dir.join("sweep.json");
    let manifest = to_json(&manifest_path, &sweep.manifest())?;
    if dir.exists() && !dir.is_dir() {
        return Err(OutputError::NotADirectory {
            path: dir.to_path_buf(),
        }
        .into());
    }
    // The manifest is read only as a regular file, and the runs are written only into a
    // directory of `dir`'s own (trial 16: a FIFO `sweep.json` hung the sweep, and under
    // `--check`; a directory `sweep.json` gave "cannot write … Is a directory"; a symbolic
    // link `runs` had the runs written outside `--out`).
    if let Ok(m) = std::fs::symlink_metadata(&manifest_path) {
        if !m.is_file() {
            return Err(OutputError::NotAFile {
                dir: dir.to_path_buf(),
                name: "sweep.json".into(),
                what: crate::io::entry_kind(&m.file_type()),
            }
            .into());
        }
    }
    if let Ok(m) = std::fs::symlink_metadata(dir.join("runs")) {
        if !m.is_dir() {
            return Err(OutputError::NotARealDirectory {
                dir: dir.to_path_buf(),
                name: "runs".into(),
                what: crate::io::entry_kind(&m.file_type()),
            }
            .into());
        }
    }
    match std::fs::read(&manifest_path) {
        // A manifest that does not parse was damaged (it is written atomically): "holds a
        // different sweep ... or remove it" would have the user delete complete runs.
        Ok(old) if serde_json::from_slice::<serde_json::Value>(&old).is_err() => {
            Err(SweepError::DamagedManifest {
                dir: dir.to_path_buf(),
            })
        }
        Ok(old) if old != manifest => Err(SweepError::OtherSweep {
            dir: dir.to_path_buf(),
        }),
        Ok(_) => Ok(true),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            // A new sweep goes into a missing or empty directory, never among other files
            // (nor into the working directory, which holds the user's own). `runs/` (a sweep
            // killed before its manifest), `logs/` (the Slurm scripts' job logs, made before
            // the tasks start) and hidden entries are allowed.
            if let Ok(entries) = std::fs::read_dir(dir) {
                let mut names: Vec<String> = entries
                    .filter_map(Result::ok)
                    .filter(|e| {
                        let n = e.file_name();
                        // Hidden entries are the atomic writes in flight of a shard starting
                        // at the same moment (`.sweep.json.tmp.*`, staging directories).
                        !(n.to_string_lossy().starts_with('.')
                            || e.path().is_dir() && (n == "runs" || n == "logs"))
                    })
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .collect();
                names.sort();
                if let Some(entry) = names.into_iter().next() {
                    return Err(SweepError::Foreign {
                        dir: dir.to_path_buf(),
                        entry,
                    });
                }
            }
            Ok(false)
        }
        Err(source) => Err(OutputError::Io {
            path: manifest_path,
            source,
        }
        .into()),
    }
}

/// Runs the shard's runs of `sweep` that are not yet complete in `dir`, each written as its own
/// set in `dir/runs/<id>/`, in parallel on the current rayon pool. Writes (or checks) the
/// manifest first. Cancelling `cancel` stops the runs in progress (they leave nothing) and
/// returns [`SweepError::Cancelled`]; completed runs stay.
pub fn execute(
    sweep: &Sweep,
    dir: &Path,
    shard: Shard,
    progress: &dyn ProgressSink,
    cancel: &Progress,
) -> Result<SweepReport, SweepError> {
    if !check_dir(sweep, dir)? {
        let manifest_path = dir.join("sweep.json");
        let manifest = to_json(&manifest_path, &sweep.manifest())?;
        std::fs::create_dir_all(dir.join("runs")).map_err(|source| OutputError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        crate::io::write_atomic(&manifest_path, &manifest)?;
    }
    std::fs::create_dir_all(dir.join("runs")).map_err(|source| OutputError::Io {
        path: dir.join("runs"),
        source,
    })?;
    let mine: Vec<&RunSpec> = sweep.shard(shard).collect();
    let todo: Vec<&RunSpec> = mine
        .iter()
        .copied()
        .filter(|r| !is_complete(dir, &r.id))
        .collect();
    let mut report = SweepReport {
        runs: mine.len(),
        skipped: mine.len() - todo.len(),
        ..Default::default()
    };
    progress.start(todo.len() as u64, "runs");
    let outcomes: Vec<Result<bool, SweepError>> = todo
        .par_iter()
        .map(|r| {
            let out = write_one(sweep, dir, r, cancel);
            progress.inc(1);
            out
        })
        .collect();
    progress.finish();
    for o in outcomes {
        match o {
            Ok(true) => report.done += 1,
            Ok(false) => report.failed += 1,
            Err(SweepError::Cancelled) => return Err(SweepError::Cancelled),
            Err(e) => return Err(e),
        }
    }
    Ok(report)
}

/// Runs and writes one run; `Ok(false)` if the run failed (its `failure.json` written).
fn write_one(
    sweep: &Sweep,
    dir: &Path,
    r: &RunSpec,
    cancel: &Progress,
) -> Result<bool, SweepError> {
    if cancel.is_cancelled() {
        return Err(SweepError::Cancelled);
    }
    let point = &sweep.points[r.point];
    let text = point.scene_toml(r.seed);
    let scene = Scene::from_toml(&text).map_err(|source| SweepError::Point {
        index: point.index,
        label: point.label(),
        source,
    })?;
    let set = OutputSet::replace(&run_dir(dir, &r.id), SWEEP_RUN_FILES)?;
    set.write("scene.toml", text.as_bytes())?;
    let ok = match run_scene_summary(&scene, cancel) {
        Err(SimError::Cancelled) => return Err(SweepError::Cancelled),
        Err(e) => {
            set.write_json(
                "failure.json",
                &Failure {
                    id: r.id.clone(),
                    seed: r.seed,
                    error: crate::error_chain(&e),
                },
            )?;
            false
        }
        Ok((summary, world)) => {
            if sweep.records {
                // The summary and the records, as `saltation run` writes them.
                crate::io::write_run_into(&set, &scene, &world, summary.counters.wall_seconds)?;
            } else {
                set.write_json("summary.json", &summary)?;
            }
            true
        }
    };
    set.commit()?;
    Ok(ok)
}

/// Writes the manifest of `sweep` to `path` (for tests and tools).
pub fn write_manifest(sweep: &Sweep, path: &Path) -> Result<(), OutputError> {
    write_json_atomic(path, &sweep.manifest())
}
