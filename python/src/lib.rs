//! `saltation._native`: the extension module behind the Python package `saltation`
//! (`python/saltation/`), which wraps it. Scenes cross the boundary as TOML text; results as
//! JSON text (parsed by the package) and columns as numpy arrays. Every call that simulates
//! runs on a worker thread with the GIL released, and the calling thread checks for signals
//! every [`POLL`]: Ctrl-C cancels the simulation through its [`Progress`] (it stops between
//! windows) and raises `KeyboardInterrupt`, leaving no output. Errors become the package's
//! exceptions (`saltation._errors`); a panic becomes a `SaltationError`, never a crash.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use numpy::IntoPyArray;
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use saltation::embed::ArgumentError;
use saltation::io::{OutputError, OutputSet, CALIBRATE_FILES, REPRODUCE_FILES, RUN_FILES};
use saltation::scene::{num, SceneError, SceneFile, TEMPLATE};
use saltation::sim::{Progress, SimError};

/// How often the waiting thread checks for signals.
const POLL: Duration = Duration::from_millis(50);

/// An error of the library, to become a Python exception of `saltation._errors`.
enum Failure {
    Scene(SceneError),
    Sim(SimError),
    Argument(ArgumentError),
    Output(String),
    Other(String),
    /// A signal's exception (KeyboardInterrupt), already a Python error.
    Py(PyErr),
}

impl From<SceneError> for Failure {
    fn from(e: SceneError) -> Self {
        Failure::Scene(e)
    }
}
impl From<SimError> for Failure {
    fn from(e: SimError) -> Self {
        match e {
            SimError::Cancelled => Failure::Py(PyKeyboardInterrupt::new_err("interrupted")),
            e => Failure::Sim(e),
        }
    }
}
impl From<ArgumentError> for Failure {
    fn from(e: ArgumentError) -> Self {
        Failure::Argument(e)
    }
}
impl From<OutputError> for Failure {
    fn from(e: OutputError) -> Self {
        Failure::Output(saltation::error_chain(&e))
    }
}
impl From<PyErr> for Failure {
    fn from(e: PyErr) -> Self {
        Failure::Py(e)
    }
}

fn other(e: &(dyn std::error::Error + 'static)) -> Failure {
    Failure::Other(saltation::error_chain(e))
}

/// Builds `saltation._errors.<class>(message, **attrs)`.
fn raise(py: Python<'_>, class: &str, message: String, attrs: &[(&str, Py<PyAny>)]) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let cls = py.import("saltation._errors")?.getattr(class)?;
        let kw = PyDict::new(py);
        for (k, v) in attrs {
            kw.set_item(k, v)?;
        }
        let obj = cls.call((message.clone(),), Some(&kw))?;
        Ok(PyErr::from_value(obj))
    };
    build().unwrap_or_else(|e| e)
}

impl Failure {
    fn into_py(self, py: Python<'_>) -> PyErr {
        let s = |v: &str| v.into_pyobject(py).unwrap().into_any().unbind();
        let none = || py.None();
        match self {
            Failure::Py(e) => e,
            Failure::Scene(e) => {
                let msg = saltation::error_chain(&e);
                let (field, value, allowed) = match &e {
                    SceneError::Invalid {
                        field,
                        value,
                        allowed,
                    } => (s(field), s(value), s(allowed)),
                    SceneError::Contradiction { fields, reason } => (s(fields), none(), s(reason)),
                    _ => (none(), none(), none()),
                };
                raise(
                    py,
                    "SceneError",
                    msg,
                    &[("field", field), ("value", value), ("allowed", allowed)],
                )
            }
            Failure::Sim(e) => {
                let msg = saltation::error_chain(&e);
                let f = |v: f64| v.into_pyobject(py).unwrap().into_any().unbind();
                let u = |v: usize| v.into_pyobject(py).unwrap().into_any().unbind();
                match e {
                    SimError::Integration { particle, .. }
                    | SimError::LastingContact {
                        particle: Some(particle),
                        ..
                    } => raise(py, "IntegrationError", msg, &[("particle", u(particle))]),
                    SimError::Runaway {
                        particle,
                        t,
                        speed,
                        beta,
                    } => raise(
                        py,
                        "RunawayError",
                        msg,
                        &[
                            ("particle", u(particle)),
                            ("t", f(t)),
                            ("speed", f(speed)),
                            ("beta", f(beta)),
                        ],
                    ),
                    SimError::ReleaseOverlap { .. } => raise(
                        py,
                        "SceneError",
                        msg,
                        &[
                            ("field", s("grains.release.interval")),
                            ("value", none()),
                            ("allowed", none()),
                        ],
                    ),
                    _ => raise(py, "SaltationError", msg, &[]),
                }
            }
            Failure::Argument(e) => {
                // Named as the Python keyword (`k_threshold = -1: …`), not as the command
                // line's flag (`--k-threshold`), which the library's message gives.
                let msg = match &e {
                    ArgumentError::Invalid {
                        flag,
                        value,
                        allowed,
                    } => format!("{} = {value}: {allowed}", flag.replace('-', "_")),
                    ArgumentError::Conflict(m) => keywords(m),
                    e => e.to_string(),
                };
                let (field, value, allowed) = match &e {
                    ArgumentError::Invalid {
                        flag,
                        value,
                        allowed,
                    } => (s(&flag.replace('-', "_")), s(value), s(allowed)),
                    _ => (none(), none(), none()),
                };
                raise(
                    py,
                    "ArgumentError",
                    msg,
                    &[("field", field), ("value", value), ("allowed", allowed)],
                )
            }
            Failure::Output(msg) => raise(py, "OutputError", msg, &[]),
            Failure::Other(msg) => raise(py, "SaltationError", msg, &[]),
        }
    }
}

/// A library message's command-line flags as the Python keywords they stand for:
/// `--flume-width` → `flume_width` (trial 13: `numbers()`'s conflicts named the flags).
fn keywords(msg: &str) -> String {
    let mut out = String::with_capacity(msg.len());
    let mut rest = msg;
    while let Some(i) = rest.find("--") {
        let after = &rest[i + 2..];
        let n = after
            .find(|c: char| !(c.is_ascii_lowercase() || c == '-'))
            .unwrap_or(after.len());
        let starts_word = rest[..i]
            .chars()
            .next_back()
            .is_none_or(|c| !c.is_alphanumeric());
        if n == 0 || !starts_word {
            out.push_str(&rest[..i + 2]);
            rest = after;
            continue;
        }
        out.push_str(&rest[..i]);
        out.push_str(&after[..n].replace('-', "_"));
        rest = &after[n..];
    }
    out.push_str(rest);
    out
}

type Res<T> = Result<T, Failure>;

/// Runs `f` on a worker thread with the GIL released, checking for signals every [`POLL`].
/// On a signal, `cancel` (if any) is cancelled and the worker awaited; the signal's exception
/// (KeyboardInterrupt) is returned and `f`'s result dropped. Without `cancel` the worker runs
/// to its end first. A panic of the worker becomes a `SaltationError`.
fn detached<T: Send>(
    py: Python<'_>,
    cancel: Option<&Progress>,
    f: impl FnOnce() -> T + Send,
) -> Res<T> {
    std::thread::scope(|s| {
        let (done, mut wait) = std::sync::mpsc::channel::<()>();
        let worker = s.spawn(move || {
            let r = f();
            let _ = done.send(());
            r
        });
        let mut signal: Option<PyErr> = None;
        loop {
            // The receiver goes to the GIL-free closure and back (it is Send, not Sync).
            let (w, r) = py.detach(move || {
                let r = wait.recv_timeout(POLL);
                (wait, r)
            });
            wait = w;
            let finished = !matches!(r, Err(std::sync::mpsc::RecvTimeoutError::Timeout));
            if finished {
                break;
            }
            if signal.is_none() {
                if let Err(e) = py.check_signals() {
                    if let Some(c) = cancel {
                        c.cancel();
                    }
                    signal = Some(e);
                }
            }
        }
        let joined = py.detach(|| worker.join());
        match (signal, joined) {
            (Some(e), _) => Err(Failure::Py(e)),
            (None, Ok(r)) => Ok(r),
            (None, Err(p)) => {
                let what = p
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                Err(Failure::Other(format!(
                    "internal error (a panic in the library, please report it): {what}"
                )))
            }
        }
    })
}

fn parse_file(text: &str) -> Res<SceneFile> {
    Ok(SceneFile::parse(text)?)
}

fn file_text(file: &SceneFile) -> Res<String> {
    toml::to_string(file).map_err(|e| Failure::Other(format!("cannot write the scene: {e}")))
}

/// The scene in `text` as written (parsed, then validated), re-serialised as TOML; with
/// `base_dir` (the directory of the file it was read from), its relative paths
/// (`grains.release.file`) made relative to that directory, as `saltation run` does.
#[pyfunction]
#[pyo3(signature = (text, base_dir=None))]
fn scene_normalize(py: Python<'_>, text: &str, base_dir: Option<PathBuf>) -> PyResult<String> {
    let r = || -> Res<String> {
        let mut file = parse_file(text)?;
        if let Some(dir) = &base_dir {
            file.resolve_paths(dir);
        }
        file.validate()?;
        file_text(&file)
    };
    r().map_err(|e| e.into_py(py))
}

/// The scene with every default filled in, as `summary.json` echoes it, as TOML.
#[pyfunction]
fn scene_filled(py: Python<'_>, text: &str) -> PyResult<String> {
    let r = || -> Res<String> { file_text(&parse_file(text)?.validate()?.file) };
    r().map_err(|e| e.into_py(py))
}

/// The commented template (`saltation scene --template`).
#[pyfunction]
fn template() -> &'static str {
    TEMPLATE
}

/// Converts a Python value to TOML.
fn to_toml(v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    use pyo3::types::{PyBool, PyFloat, PyInt, PyString, PyTuple};
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(v.extract()?));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, x) in d.iter() {
            t.insert(k.extract::<String>()?, to_toml(&x)?);
        }
        return Ok(toml::Value::Table(t));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut a = Vec::new();
        for x in v.try_iter()? {
            a.push(to_toml(&x?)?);
        }
        return Ok(toml::Value::Array(a));
    }
    // numpy scalars and anything else that converts to a float.
    if let Ok(f) = v.extract::<f64>() {
        return Ok(toml::Value::Float(f));
    }
    Err(pyo3::exceptions::PyTypeError::new_err(format!(
        "cannot use {} as a scene value: give a number, string, bool, list or dict",
        v.get_type().name()?
    )))
}

/// `text` with the dotted keys of `items` (`[(key, value), ...]`) set, validated.
#[pyfunction]
fn scene_with(
    py: Python<'_>,
    text: &str,
    items: Vec<(String, Bound<'_, PyAny>)>,
) -> PyResult<String> {
    let mut values = Vec::with_capacity(items.len());
    // The seed is a u64, which TOML's (i64) integers cannot all hold: set on the scene itself
    // (trial 13: `with_(seed=2**63)` was refused, though the scene file takes that seed).
    let mut seed = None;
    for (k, v) in &items {
        match (k.as_str(), v.extract::<u64>()) {
            ("seed", Ok(u)) if !v.is_instance_of::<pyo3::types::PyBool>() => seed = Some(u),
            _ => values.push((k.clone(), to_toml(v)?)),
        }
    }
    let r = || -> Res<String> {
        let mut file = parse_file(text)?;
        // Set aside while the keys are set through a TOML table, whose integers are i64.
        let kept = file.seed.take();
        let mut out = saltation::embed::with_keys(&file, &values)?;
        out.seed = seed.or(kept);
        file_text(&out)
    };
    r().map_err(|e| e.into_py(py))
}

/// The dimensionless numbers of a scene (`summary.json`'s `numbers`), as JSON.
#[pyfunction]
fn scene_numbers(py: Python<'_>, text: &str) -> PyResult<String> {
    let r = || -> Res<String> {
        let scene = parse_file(text)?.validate()?;
        Ok(serde_json::to_string(&saltation::io::Numbers::of(&scene)).expect("numbers encode"))
    };
    r().map_err(|e| e.into_py(py))
}

/// One column while a CSV file is read: the narrowest type its cells so far fit, widened
/// (integers to numbers, anything to strings) when a cell does not.
enum Column {
    Int(Vec<i64>),
    Float(Vec<f64>),
    Bool(Vec<bool>),
    Str(Vec<String>),
}

impl Column {
    fn push(&mut self, cell: &str) {
        let float = |c: &str| {
            if c.is_empty() {
                Some(f64::NAN)
            } else {
                c.parse::<f64>().ok()
            }
        };
        match self {
            Column::Int(v) => match cell.parse::<i64>() {
                Ok(x) => v.push(x),
                Err(_) => {
                    *self = match float(cell) {
                        Some(x) if !v.is_empty() || !matches!(cell, "true" | "false") => {
                            let mut f: Vec<f64> = v.iter().map(|&i| i as f64).collect();
                            f.push(x);
                            Column::Float(f)
                        }
                        _ if v.is_empty() && matches!(cell, "true" | "false") => {
                            Column::Bool(vec![cell == "true"])
                        }
                        _ => {
                            let mut s: Vec<String> = v.iter().map(|i| i.to_string()).collect();
                            s.push(cell.to_string());
                            Column::Str(s)
                        }
                    }
                }
            },
            Column::Float(v) => match float(cell) {
                Some(x) => v.push(x),
                None => {
                    // Not reached by the crate's files; keep the cells as written.
                    let mut s: Vec<String> = v.iter().map(|x| x.to_string()).collect();
                    s.push(cell.to_string());
                    *self = Column::Str(s);
                }
            },
            Column::Bool(v) => match cell {
                "true" => v.push(true),
                "false" => v.push(false),
                _ => {
                    let mut s: Vec<String> = v.iter().map(|b| b.to_string()).collect();
                    s.push(cell.to_string());
                    *self = Column::Str(s);
                }
            },
            Column::Str(v) => v.push(cell.to_string()),
        }
    }
}

/// A CSV file's columns: integers as int64, numbers as float64 (empty fields NaN), `true`/
/// `false` as bool, anything else as a list of strings; in the file's column order.
fn columns<'py>(py: Python<'py>, bytes: &[u8]) -> Res<Bound<'py, PyList>> {
    let mut rdr = csv::Reader::from_reader(bytes);
    let headers = rdr.headers().map_err(|e| other(&e))?.clone();
    let mut cols: Vec<Column> = (0..headers.len())
        .map(|_| Column::Int(Vec::new()))
        .collect();
    let mut rec = csv::StringRecord::new();
    while rdr.read_record(&mut rec).map_err(|e| other(&e))? {
        for (c, f) in cols.iter_mut().zip(rec.iter()) {
            c.push(f);
        }
    }
    let out = PyList::empty(py);
    for (name, c) in headers.iter().zip(cols) {
        let arr: Py<PyAny> = match c {
            Column::Int(v) => v.into_pyarray(py).into_any().unbind(),
            Column::Float(v) => v.into_pyarray(py).into_any().unbind(),
            Column::Bool(v) => v.into_pyarray(py).into_any().unbind(),
            Column::Str(v) => PyList::new(py, v)?.into_any().unbind(),
        };
        out.append((name, arr))?;
    }
    Ok(out)
}

static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// A directory name under the system's temporary directory that does not exist yet.
fn temp_target() -> PathBuf {
    let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    std::env::temp_dir().join(format!("saltation-py-{}-{n}", std::process::id()))
}

/// Runs a scene (TOML text) as `saltation run` does; with `out`, writes its files there as one
/// set. Returns `(summary.json text, wall seconds, [(table, [(column, array)])])`.
#[pyfunction]
#[pyo3(signature = (text, seed=None, out=None))]
fn run<'py>(
    py: Python<'py>,
    text: &str,
    seed: Option<u64>,
    out: Option<PathBuf>,
) -> PyResult<(String, Bound<'py, PyList>)> {
    let r = || -> Res<(String, Bound<'py, PyList>)> {
        // As the CLI's `load_scene`: parse, override the seed, validate.
        let mut file = parse_file(text)?;
        if let Some(s) = seed {
            file.seed = Some(s);
        }
        let scene = file.validate()?;
        // As `saltation run`: the output directory is checked before simulating.
        let set = match &out {
            Some(dir) => OutputSet::replace(dir, RUN_FILES)?,
            None => OutputSet::replace(&temp_target(), RUN_FILES)?,
        };
        let progress = Progress::new();
        let (world, wall) = detached(py, Some(&progress), || {
            let start = Instant::now();
            let r = saltation::sim::simulate_scene_with_progress(&scene, &progress);
            (r, start.elapsed().as_secs_f64())
        })?;
        let world = world?;
        saltation::io::write_run_into(&set, &scene, &world, wall)?;
        let read = |name: &str| -> Res<Option<Vec<u8>>> {
            let p = set.dir().join(name);
            match std::fs::read(&p) {
                Ok(b) => Ok(Some(b)),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
                Err(e) => Err(Failure::Output(format!("cannot read {}: {e}", p.display()))),
            }
        };
        let summary = read("summary.json")?
            .ok_or_else(|| Failure::Other("summary.json was not written".into()))?;
        let summary = String::from_utf8(summary).map_err(|e| other(&e))?;
        let tables = PyList::empty(py);
        for name in ["hops", "collisions", "trajectories"] {
            if let Some(b) = read(&format!("{name}.csv"))? {
                tables.append((name, columns(py, &b)?))?;
            }
        }
        if out.is_some() {
            set.commit()?;
        }
        Ok((summary, tables))
    };
    r().map_err(|e| e.into_py(py))
}

/// `saltation numbers` as JSON text.
#[pyfunction]
#[pyo3(signature = (diameter, density, shear_velocity=None, critical_shear_velocity=None, flume_width=None, depth=None, slope=None))]
#[allow(clippy::too_many_arguments)]
fn numbers(
    py: Python<'_>,
    diameter: f64,
    density: f64,
    shear_velocity: Option<f64>,
    critical_shear_velocity: Option<f64>,
    flume_width: Option<f64>,
    depth: Option<f64>,
    slope: Option<f64>,
) -> PyResult<String> {
    saltation::embed::numbers(
        diameter,
        density,
        shear_velocity,
        critical_shear_velocity,
        flume_width,
        depth,
        slope,
    )
    .map(|v| v.to_string())
    .map_err(|e| Failure::from(e).into_py(py))
}

fn invalid(flag: &'static str, value: impl ToString, allowed: &str) -> Failure {
    Failure::Argument(ArgumentError::Invalid {
        flag,
        value: value.to_string(),
        allowed: allowed.to_string(),
    })
}

/// `saltation calibrate FILE [--out DIR] --json`: the JSON text it prints.
#[pyfunction]
#[pyo3(signature = (path, out=None, k_threshold=0.5, method="corrected", noise=None, resamples=1000, seed=1))]
#[allow(clippy::too_many_arguments)]
fn calibrate(
    py: Python<'_>,
    path: PathBuf,
    out: Option<PathBuf>,
    k_threshold: f64,
    method: &str,
    noise: Option<f64>,
    resamples: usize,
    seed: u64,
) -> PyResult<(String, Vec<(usize, String)>)> {
    use saltation::analysis::calibration as cal;
    let r = || -> Res<(String, Vec<(usize, String)>)> {
        // The command line's checks of its flags.
        if !(k_threshold.is_finite() && k_threshold > 0.0) {
            return Err(invalid(
                "k-threshold",
                num(k_threshold),
                "must be a finite number > 0",
            ));
        }
        if let Some(x) = noise {
            if !(x.is_finite() && (0.0..=0.5).contains(&x)) {
                return Err(invalid("noise", num(x), "must be a number in [0, 0.5]"));
            }
        }
        {
            use saltation::analysis::bootstrap::{RESAMPLES_MAX, RESAMPLES_MIN};
            if resamples != 0 && !(RESAMPLES_MIN..=RESAMPLES_MAX).contains(&resamples) {
                return Err(invalid(
                    "resamples",
                    resamples,
                    &format!("must be 0 (no intervals) or in [{RESAMPLES_MIN}, {RESAMPLES_MAX}]"),
                ));
            }
        }
        let mut opts = cal::Options::new(k_threshold, 9.81);
        opts.method = match method {
            "naive" => cal::Method::Naive,
            "corrected" => cal::Method::Corrected,
            m => return Err(invalid("method", m, "must be \"corrected\" or \"naive\"")),
        };
        opts.noise = noise;
        opts.eiv.seed = seed;
        opts.bootstrap = (resamples > 0).then_some(saltation::analysis::bootstrap::Bootstrap {
            resamples,
            seed,
            level: 0.95,
        });
        let set = out
            .as_deref()
            .map(|d| OutputSet::replace(d, CALIBRATE_FILES))
            .transpose()?;
        let (rows, bad) = cal::read_csv(&path).map_err(|e| other(&e))?;
        let bad_rows: Vec<(usize, String)> =
            bad.iter().map(|b| (b.line, b.reason.to_string())).collect();
        let c = detached(py, None, || cal::calibrate_with(&rows, bad, &opts))?
            .map_err(|e| other(&e))?;
        if let Some(set) = set {
            saltation::io::write_calibration_into(&set, &c)?;
            set.commit()?;
        }
        Ok((saltation::embed::calibration_json(&c).to_string(), bad_rows))
    };
    r().map_err(|e| e.into_py(py))
}

/// `saltation reproduce --out OUT [--preset NAME]`: writes its six files into `out` (merged, as the CLI) and
/// returns `report.json`'s text.
#[pyfunction]
#[pyo3(signature = (out, seed=1, quick=false, beta_max=None, seeds=6, preset=None))]
fn reproduce(
    py: Python<'_>,
    out: PathBuf,
    seed: u64,
    quick: bool,
    beta_max: Option<f64>,
    seeds: usize,
    preset: Option<String>,
) -> PyResult<String> {
    let r = || -> Res<String> {
        let reading = match preset.as_deref() {
            None => None,
            Some(name) => Some(saltation::studies::readings::preset(name).ok_or_else(|| {
                invalid(
                    "preset",
                    name,
                    &format!(
                        "must be one of {}",
                        saltation::studies::readings::NAMES.join(", ")
                    ),
                )
            })?),
        };
        if !(1..=1000).contains(&seeds) {
            return Err(invalid("seeds", seeds, "must be in [1, 1000]"));
        }
        let beta_max = beta_max.filter(|b| *b != f64::INFINITY);
        if let Some(b) = beta_max {
            let (lo, hi) = saltation::scene::limits::BETA_MAX;
            if !(b.is_finite() && (lo..=hi).contains(&b)) {
                return Err(invalid(
                    "beta-max",
                    num(b),
                    &format!("must be in [{lo:e}, {hi:e}], or inf (no cap), as collision.beta_max"),
                ));
            }
        }
        if let (Some(name), Some(r), Some(_)) = (preset.as_deref(), reading.as_ref(), beta_max) {
            if r.overrides
                .iter()
                .any(|(k, _)| k.starts_with("collision.beta"))
            {
                return Err(Failure::Argument(ArgumentError::Conflict(format!(
                    "preset = {name:?} sets β itself; leave out beta_max (or choose a preset that does not set β)"
                ))));
            }
        }
        let set = OutputSet::merge(&out, REPRODUCE_FILES)?;
        let opts = saltation::studies::reproduce::Options {
            out: set.dir().to_path_buf(),
            seed,
            quick,
            beta_max,
            seeds,
            bootstrap: Default::default(),
            reading,
            readings_dir: Some(out.join("readings")),
        };
        detached(py, None, || saltation::studies::reproduce::reproduce(&opts))?
            .map_err(|e| other(&e))?;
        let report = std::fs::read_to_string(set.dir().join("report.json"))
            .map_err(|e| Failure::Output(format!("cannot read report.json: {e}")))?;
        set.commit()?;
        Ok(report)
    };
    r().map_err(|e| e.into_py(py))
}

/// `saltation sweep FILE --out DIR [--shard K/N] [--threads J]`: the report as JSON text.
#[pyfunction]
#[pyo3(signature = (file, out, shard=None, threads=None))]
fn sweep(
    py: Python<'_>,
    file: PathBuf,
    out: PathBuf,
    shard: Option<String>,
    threads: Option<usize>,
) -> PyResult<String> {
    use saltation::studies::sweep::{execute, Shard, Sweep, SweepError};
    let sweep_err = |e: SweepError| {
        match e {
        SweepError::Point { .. } => {
            let msg = saltation::error_chain(&e);
            match e {
                SweepError::Point { source, .. } => match source {
                    SceneError::Invalid {
                        field,
                        value,
                        allowed,
                    } => Failure::Scene(SceneError::Invalid {
                        field,
                        value,
                        allowed: format!("{allowed} ({msg})"),
                    }),
                    s => Failure::Scene(s),
                },
                _ => unreachable!(),
            }
        }
        SweepError::Cancelled => Failure::Py(PyKeyboardInterrupt::new_err("interrupted")),
        SweepError::Output(e) => Failure::from(e),
        // The library's messages name the command line's `--out`.
        SweepError::Foreign { dir, entry } => Failure::Other(format!(
            "{}: holds `{entry}`, which is not a sweep's (no sweep.json): give an empty or new out directory",
            dir.display()
        )),
        SweepError::OtherSweep { dir } => Failure::Other(format!(
            "{}: holds a different sweep (its sweep.json differs from this sweep's); give another out directory, or remove it",
            dir.display()
        )),
        e => other(&e),
    }
    };
    let r = || -> Res<String> {
        let sw = Sweep::from_path(&file).map_err(sweep_err)?;
        let shard = match shard.as_deref() {
            Some(s) => Shard::parse(s).map_err(|_| {
                invalid(
                    "shard",
                    s,
                    "must be \"K/N\" with 0 <= K < N (e.g. \"0/4\"), N >= 1",
                )
            })?,
            None => Shard::ALL,
        };
        if let Some(j) = threads {
            if !(1..=1024).contains(&j) {
                return Err(invalid("threads", j, "must be in [1, 1024]"));
            }
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.unwrap_or(0))
            .build()
            .map_err(|e| other(&e))?;
        let progress = Progress::new();
        let report = detached(py, Some(&progress), || {
            pool.install(|| execute(&sw, &out, shard, &saltation::studies::NoProgress, &progress))
        })?
        .map_err(sweep_err)?;
        Ok(serde_json::to_string(&report).expect("a report encodes"))
    };
    r().map_err(|e| e.into_py(py))
}

/// `saltation merge DIR [--fit STAT]...`: what it merged, as JSON text.
#[pyfunction]
#[pyo3(signature = (dir, fit=Vec::new(), resamples=None, bootstrap_seed=None))]
fn merge(
    py: Python<'_>,
    dir: PathBuf,
    fit: Vec<String>,
    resamples: Option<usize>,
    bootstrap_seed: Option<u64>,
) -> PyResult<String> {
    use saltation::analysis::bootstrap::{
        Bootstrap, DEFAULT_RESAMPLES, DEFAULT_SEED, RESAMPLES_MAX, RESAMPLES_MIN,
    };
    let r = || -> Res<String> {
        let resamples = resamples.unwrap_or(DEFAULT_RESAMPLES);
        if !(RESAMPLES_MIN..=RESAMPLES_MAX).contains(&resamples) {
            return Err(invalid(
                "resamples",
                resamples,
                &format!("must be in [{RESAMPLES_MIN}, {RESAMPLES_MAX}]"),
            ));
        }
        let boot = Bootstrap {
            resamples,
            seed: bootstrap_seed.unwrap_or(DEFAULT_SEED),
            ..Default::default()
        };
        let m = detached(py, None, || {
            saltation::studies::merge::merge(&dir, &fit, &boot)
        })?
        .map_err(merge_failure)?;
        Ok(serde_json::to_string(&m).expect("a merge encodes"))
    };
    r().map_err(|e| e.into_py(py))
}

/// A merge's refusal in the terms of the Python call (`fit=[...]`, `saltation.sweep`), not
/// of the command line's flags, which the library's messages name.
fn merge_failure(e: saltation::studies::merge::MergeError) -> Failure {
    use saltation::studies::merge::MergeError as M;
    let msg = match &e {
        M::NoManifest(dir) => format!(
            "{}: no sweep.json (not a sweep's output directory; saltation.sweep(file, out) makes one)",
            dir.display()
        ),
        M::UnknownStatistic(what) => format!(
            "fit {what:?}: not a statistic of the runs (a column of runs.csv, e.g. \"stats.sh_over_d.mean\")"
        ),
        M::NoRunWith {
            what,
            failed,
            total,
        } => format!(
            "fit {what:?}: no successful run has this statistic ({failed} of the {total} runs failed: see their failure.json)"
        ),
        M::Fit { what, source } => format!(
            "fit {what:?}: {}",
            saltation::error_chain(source)
        ),
        M::Output(o) => return Failure::Output(saltation::error_chain(o)),
        e => saltation::error_chain(e),
    };
    Failure::Other(msg)
}

/// The extension module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(scene_normalize, m)?)?;
    m.add_function(wrap_pyfunction!(scene_filled, m)?)?;
    m.add_function(wrap_pyfunction!(scene_with, m)?)?;
    m.add_function(wrap_pyfunction!(scene_numbers, m)?)?;
    m.add_function(wrap_pyfunction!(template, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(numbers, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(reproduce, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(merge, m)?)?;
    Ok(())
}
