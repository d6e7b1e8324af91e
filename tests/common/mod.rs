//! Helpers shared by the integration tests.
#![allow(dead_code)]

use saltation::integrators::{Integrator, Solver, SolverOptions, StepOutcome, System};
use saltation::physics::{numbers, Fluid, Grain};

/// Least-squares slope of `ln(err)` against `ln(h)`.
pub fn loglog_slope(h: &[f64], err: &[f64]) -> f64 {
    assert_eq!(h.len(), err.len());
    let x: Vec<f64> = h.iter().map(|v| v.ln()).collect();
    let y: Vec<f64> = err.iter().map(|v| v.ln()).collect();
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// Integrates from `(0, y0)` to `t_end` with no events and returns the final state.
pub fn integrate<S: System, I: Integrator<S>>(
    sys: S,
    method: I,
    y0: &[f64],
    t_end: f64,
) -> Vec<f64> {
    let mut s = Solver::new(sys, method, 0.0, y0, t_end, SolverOptions::default()).unwrap();
    assert_eq!(s.solve_until(|_| {}).unwrap(), StepOutcome::ReachedEnd);
    assert_eq!(s.t(), t_end, "the last step must land exactly on t_end");
    s.y().to_vec()
}

/// Largest absolute difference between two vectors.
pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Independent high-accuracy reference of the canonical problems: SciPy 1.17.1's DOP853 at
/// rtol 1e-13, atol 1e-16 (`tools/reference_ref2002.py`; its rtol 1e-12 vs 1e-13 difference,
/// 2.4e-13 relative at most, bounds the reference's own error).
pub mod reference {
    /// `flight`: state `[x, z, u, w]` at `t = 0.25` s.
    pub const FLIGHT_STATE: [f64; 4] = [
        0.07511354691344369,
        0.017886871169994184,
        0.3907277769107804,
        -0.02694916163520223,
    ];
    /// `hop`: landing time (s).
    pub const HOP_EVENT_TIME: f64 = 0.4555812097629946;
    /// `hop`: state at the landing.
    pub const HOP_STATE: [f64; 4] = [
        0.1464101600559532,
        0.004200000000000002,
        0.3773270472525803,
        -0.0825692265081362,
    ];
    /// `hop`: apex height of the grain centre (m).
    pub const HOP_APEX_Z: f64 = 0.01386429949882281;
}

/// Committed reference outputs (`tests/reference/<name>.json`), seed-fixed, so that a change in
/// a run's numbers is seen and must be explained.
///
/// Regenerate them all after an intended change of the numbers with
///
/// ```sh
/// SALTATION_UPDATE_REFERENCE=1 cargo test --release --test run --test reproduce --test accuracy
/// ```
///
/// (then `git diff tests/reference/` shows what moved, and the commit says why). Without the
/// variable the current output is compared with the committed one: the same keys and array
/// lengths, strings and booleans equal, every number within `rel` relative (or `abs`
/// absolute, for numbers near zero) of the reference. Numbers are compared as numbers, never
/// as printed bytes.
pub mod golden {
    use serde_json::Value;
    use std::path::PathBuf;

    /// Where the reference of `name` lives.
    pub fn path(name: &str) -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("tests/reference")
            .join(format!("{name}.json"))
    }

    /// Whether this run rewrites the references instead of comparing with them.
    pub fn updating() -> bool {
        std::env::var_os("SALTATION_UPDATE_REFERENCE").is_some_and(|v| v == "1")
    }

    /// Compares `value` with the reference `name` (or writes it when updating).
    pub fn check(name: &str, value: &Value, rel: f64, abs: f64) {
        let p = path(name);
        if updating() {
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            let mut text = serde_json::to_string_pretty(value).unwrap();
            text.push('\n');
            std::fs::write(&p, text).unwrap();
            eprintln!("updated {}", p.display());
            return;
        }
        let text = std::fs::read_to_string(&p).unwrap_or_else(|e| {
            panic!(
                "{}: {e}; generate it with SALTATION_UPDATE_REFERENCE=1 (tests/common/mod.rs)",
                p.display()
            )
        });
        let reference: Value = serde_json::from_str(&text).unwrap();
        let mut diffs = Vec::new();
        compare("", &reference, value, rel, abs, &mut diffs);
        assert!(
            diffs.is_empty(),
            "{} differs from the committed reference in {} place(s) (rel {rel:e}, abs {abs:e}); \
             if the change is intended, regenerate with SALTATION_UPDATE_REFERENCE=1 and explain it:\n{}",
            p.display(),
            diffs.len(),
            diffs.iter().take(20).cloned().collect::<Vec<_>>().join("\n")
        );
    }

    fn compare(at: &str, r: &Value, v: &Value, rel: f64, abs: f64, out: &mut Vec<String>) {
        match (r, v) {
            (Value::Number(a), Value::Number(b)) => {
                let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
                if (a - b).abs() > abs.max(rel * a.abs()) {
                    out.push(format!("{at}: reference {a:e}, now {b:e}"));
                }
            }
            (Value::Object(a), Value::Object(b)) => {
                for (k, x) in a {
                    match b.get(k) {
                        Some(y) => compare(&format!("{at}.{k}"), x, y, rel, abs, out),
                        None => out.push(format!("{at}.{k}: missing now")),
                    }
                }
                for k in b.keys().filter(|k| !a.contains_key(*k)) {
                    out.push(format!("{at}.{k}: new (not in the reference)"));
                }
            }
            (Value::Array(a), Value::Array(b)) => {
                if a.len() != b.len() {
                    out.push(format!(
                        "{at}: {} entries in the reference, {} now",
                        a.len(),
                        b.len()
                    ));
                }
                for (i, (x, y)) in a.iter().zip(b).enumerate() {
                    compare(&format!("{at}[{i}]"), x, y, rel, abs, out);
                }
            }
            (a, b) if a == b => {}
            (a, b) => out.push(format!("{at}: reference {a}, now {b}")),
        }
    }

    /// A CSV file as JSON: its header and its rows, each field a number where it parses as
    /// one (so it is compared as a number), else a string.
    pub fn csv(text: &str) -> Value {
        let mut lines = text.lines();
        let header: Vec<Value> = lines
            .next()
            .unwrap_or("")
            .split(',')
            .map(|s| Value::String(s.to_string()))
            .collect();
        let rows: Vec<Value> = lines
            .map(|l| {
                Value::Array(
                    l.split(',')
                        .map(|f| match f.parse::<f64>() {
                            Ok(x) if x.is_finite() => serde_json::json!(x),
                            _ => Value::String(f.to_string()),
                        })
                        .collect(),
                )
            })
            .collect();
        serde_json::json!({ "header": header, "rows": rows })
    }
}

/// u*c of a grain of diameter `d` (m) and density `rho` (kg/m³) in water, by van Rijn's (1984)
/// Shields curve (m/s).
pub fn ucrit(d: f64, rho: f64) -> f64 {
    let (g, f) = (
        Grain {
            diameter: d,
            density: rho,
        },
        Fluid::default(),
    );
    numbers::critical_shear_velocity(
        &g,
        &f,
        numbers::critical_shields_van_rijn(numbers::d_star(&g, &f)),
    )
}

/// Kolmogorov–Smirnov statistic of a sample against a distribution function.
pub fn ks(mut xs: Vec<f64>, cdf: impl Fn(f64) -> f64) -> f64 {
    xs.sort_by(f64::total_cmp);
    let n = xs.len() as f64;
    xs.iter()
        .enumerate()
        .map(|(i, &x)| {
            let f = cdf(x);
            (f - i as f64 / n).abs().max(((i + 1) as f64 / n - f).abs())
        })
        .fold(0.0, f64::max)
}

/// The geometric bed seen from its geometry alone (an independent view of
/// `BedGeometry::gap`), for checks of trajectory samples.
pub mod bed {
    use saltation::scene::Scene;
    use saltation::sim::simulate_scene;

    /// The smallest gap of a sample `(x, z)` of a grain of diameter `d` to the bed grains of
    /// diameter `db` centred at `(k·db, crest − db/2)`, in D; below the bed grains' centres it
    /// is −∞ (the grain went through).
    pub fn gap_over_d(x: f64, z: f64, d: f64, db: f64, crest: f64) -> f64 {
        let (zc, r) = (crest - db / 2.0, (d + db) / 2.0);
        if z < zc {
            return f64::NEG_INFINITY;
        }
        let k0 = (x / db).round();
        (-2..=2)
            .map(|k| (x - (k0 + k as f64) * db).hypot(z - zc) - r)
            .fold(f64::INFINITY, f64::min)
            / d
    }

    /// Runs the scene and returns, for each grain deeper than `tol` D inside a bed grain at
    /// one of its trajectory samples, `(grain, t, gap/D)` of its deepest sample.
    pub fn deepest_inside(
        src: &str,
        d: f64,
        db: f64,
        crest: f64,
        tol: f64,
    ) -> Vec<(usize, f64, f64)> {
        let scene = Scene::from_toml(src).unwrap();
        let out = simulate_scene(&scene).unwrap();
        let mut inside = Vec::new();
        for (g, run) in out.run.grains.iter().enumerate() {
            assert!(run.trajectory.len() > 100, "too few samples");
            let deepest = run
                .trajectory
                .iter()
                .map(|s| (s.t, gap_over_d(s.x, s.z, d, db, crest)))
                .fold(
                    (f64::NAN, f64::INFINITY),
                    |a, b| if b.1 < a.1 { b } else { a },
                );
            if deepest.1 < -tol {
                inside.push((g, deepest.0, deepest.1));
            }
        }
        inside
    }
}

/// The command-line outputs of the trials' tests (`tests/trial7.rs`, `tests/trial8.rs`).
pub mod cli {
    use std::collections::HashMap;
    use std::path::{Path, PathBuf};
    use std::process::{Child, Command, Output, Stdio};
    use std::time::Duration;

    /// A CSV row: column → cell.
    pub type Row = HashMap<String, String>;

    /// `saltation run SCENE --out OUT` given `secs` of wall time: its output, or `None` if it
    /// was still running then (it is killed).
    pub fn run_within(scene: &Path, out: &Path, secs: u64) -> Option<Output> {
        let mut child = bin()
            .args(["run", s(scene), "--out", s(out)])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let end = std::time::Instant::now() + Duration::from_secs(secs);
        while child.try_wait().unwrap().is_none() && std::time::Instant::now() < end {
            std::thread::sleep(Duration::from_millis(50));
        }
        let finished = child.try_wait().unwrap().is_some();
        if !finished {
            child.kill().unwrap();
        }
        let o = child.wait_with_output().unwrap();
        finished.then_some(o)
    }

    /// Whether a hop of grain `particle` flying from `t_takeoff` to `t_impact` overlaps a
    /// lasting contact of its grain listed in the run's `summary.json` (docs/model.md §5.2:
    /// it ends after the contact's first collision and takes off no later than 1 ms after its
    /// last), which takes it out of the counted hops. Panics if the summary lists fewer
    /// lasting contacts than it counts (the check would not be complete).
    pub fn in_lasting_contact(
        summary: &serde_json::Value,
        particle: usize,
        t_takeoff: f64,
        t_impact: f64,
    ) -> bool {
        let c = &summary["collisions"];
        let list = c["lasting_contact_list"]
            .as_array()
            .cloned()
            .unwrap_or_default();
        assert_eq!(
            list.len() as u64,
            c["lasting_contacts"].as_u64().unwrap_or(0),
            "lasting contacts not all listed"
        );
        list.iter().any(|l| {
            (l["a"] == particle || l["b"] == particle)
                && t_impact > l["t_first"].as_f64().unwrap()
                && t_takeoff <= l["t_last"].as_f64().unwrap() + 1e-3
        })
    }

    /// Grain `particle`'s diameter (m) from a run's summary.json: its own in a `list` release
    /// that gives one, else the scene's.
    pub fn diameter_of(summary: &serde_json::Value, particle: usize) -> f64 {
        let g = &summary["scene"]["grains"];
        g["release"]["grain"]
            .as_array()
            .and_then(|l| l.get(particle))
            .and_then(|x| x["diameter"].as_f64())
            .unwrap_or_else(|| g["diameter"].as_f64().unwrap())
    }

    /// Whether a `hops.csv` row is a contact hop (docs/model.md §3.5): a grain–grain
    /// collision in it and a duration under 1e-4 · √(D/g).
    pub fn is_contact_hop(r: &Row, summary: &serde_json::Value) -> bool {
        let d = diameter_of(summary, r["particle"].parse().unwrap());
        let g = summary["scene"]["fluid"]["gravity"].as_f64().unwrap();
        r["pair_collisions"] != "0" && f(r, "duration") < 1e-4 * (d / g).sqrt()
    }

    /// The counted-hop rule of a `hops.csv` row (docs/model.md §3.5): `hop ≥ 3`, not relaunched,
    /// not cut, not a contact hop ([`is_contact_hop`]), and not in a lasting contact of its
    /// grain ([`in_lasting_contact`]).
    pub fn counted_by_rule(r: &Row, summary: &serde_json::Value) -> bool {
        r["hop"].parse::<u64>().unwrap() >= 3
            && r["relaunched"] == "false"
            && r["cut"] == "false"
            && !is_contact_hop(r, summary)
            && !in_lasting_contact(
                summary,
                r["particle"].parse().unwrap(),
                f(r, "t_takeoff"),
                f(r, "t_impact"),
            )
    }

    /// The `saltation` binary of this build.
    pub fn bin() -> Command {
        Command::new(env!("CARGO_BIN_EXE_saltation"))
    }

    /// `saltation ARGS...`, run to its end.
    pub fn saltation(args: &[&str]) -> Output {
        bin().args(args).output().unwrap()
    }

    /// `saltation run SCENE --out OUT` with `RAYON_NUM_THREADS=threads`.
    pub fn run_threads(scene: &Path, out: &Path, threads: &str) -> Output {
        bin()
            .args(["run", s(scene), "--out", s(out)])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap()
    }

    /// A path as a command-line argument.
    pub fn s(p: &Path) -> &str {
        p.to_str().unwrap()
    }

    /// Writes `text` to `dir/name` and returns the path.
    pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    /// A JSON file, parsed.
    pub fn json(p: &Path) -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    }

    /// A run's `summary.json`, parsed.
    pub fn summary(out: &Path) -> serde_json::Value {
        json(&out.join("summary.json"))
    }

    /// A numeric cell of a CSV row.
    pub fn f(r: &Row, k: &str) -> f64 {
        r[k].parse().unwrap_or_else(|_| panic!("{k} = {:?}", r[k]))
    }

    /// Sends SIGINT to a child process (as Ctrl-C would).
    pub fn sigint(child: &Child) {
        let st = Command::new("kill")
            .args(["-s", "INT", &child.id().to_string()])
            .status()
            .unwrap();
        assert!(st.success());
    }

    /// The peak resident memory (bytes; `VmHWM` of `/proc/PID/status`, polled every 2 ms) of
    /// `saltation run SCENE --out OUT`, which must succeed.
    pub fn peak_rss(scene: &Path, out: &Path) -> u64 {
        let mut child = bin()
            .args(["run", s(scene), "--out", s(out)])
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let status = format!("/proc/{}/status", child.id());
        let mut peak = 0;
        loop {
            if let Ok(text) = std::fs::read_to_string(&status) {
                if let Some(l) = text.lines().find(|l| l.starts_with("VmHWM:")) {
                    let kb: u64 = l.split_whitespace().nth(1).unwrap().parse().unwrap();
                    peak = peak.max(kb * 1024);
                }
            }
            if child.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        assert!(child.wait().unwrap().success());
        peak
    }

    /// A CSV file as rows of (column → cell).
    pub fn rows(path: &Path) -> Vec<Row> {
        let mut r = csv::Reader::from_path(path).unwrap();
        let head: Vec<String> = r.headers().unwrap().iter().map(str::to_string).collect();
        r.records()
            .map(|rec| {
                let rec = rec.unwrap();
                head.iter()
                    .cloned()
                    .zip(rec.iter().map(str::to_string))
                    .collect()
            })
            .collect()
    }

    /// The output's stderr as text.
    pub fn stderr(o: &Output) -> String {
        String::from_utf8_lossy(&o.stderr).into_owned()
    }

    /// Asserts a success.
    pub fn ok(o: &Output) {
        assert!(o.status.success(), "status {:?}: {}", o.status, stderr(o));
    }

    /// Asserts a refusal (exit status 1, one line, no panic) and returns its message.
    pub fn refused(o: &Output) -> String {
        let err = stderr(o);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        err
    }
}
