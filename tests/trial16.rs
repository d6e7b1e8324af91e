//! Trial 16 (18 Dec): a sediment-transport researcher uses today's changes hard: `merge`'s
//! per-statistic seed counts (`<stat>.n`) with runs that have no counted hop and runs that run
//! away, `--fit`, shards and threads; `calibrate`'s noise-corrected β fit at tiny σ_ln and
//! small noise; sweep `seeds` over the whole u64 range and their refusals; sweep point labels;
//! output directories holding same-named entries that are not regular files (`run`, `merge`,
//! `sweep`); numpy scalars in the Python bindings (`python/tests/test_trial16.py`). Each test
//! says what was done, what was expected and from which doc line, and what was seen. Findings
//! were `#[ignore = "trial 16: ..."]` (they failed that day); all were fixed the same day and
//! their tests run. The other tests check what held up.
//!
//! Findings:
//! - `merge --fit`'s `fits.json` says `points_used` 6 (and stderr "(6 points, 6 seeds)") where
//!   the fit used 4 points (`fit.n` = 4): two points have no run with a counted hop (their
//!   `stats.sh_over_d.mean.n` is 0 in points.csv) and are counted as used (src/studies/merge.rs:
//!   "Points used (a point with no successful run, or non-positive values, is left out)");
//! - a sweep's `seeds = 18446744073709551616` (2^64) or `seeds = [18446744073709551616]` or
//!   `seeds = -9223372036854775809` is refused as "sweep does not parse: TOML parse error ...
//!   invalid type: integer `18446744073709551616` as i128, expected any value": no field, no
//!   range (a scene's `seed` = 2^64 says "scene field `seed` = 18446744073709551616: must be an
//!   integer in [0, 18446744073709551615]");
//! - a sweep's `seeds` list of 100 001 distinct seeds is refused as "`seeds` = a list of 100001
//!   seeds: must be a count in [1, 100000] (seeds 1..=count) or a list of distinct integers in
//!   [0, 2^64)": the list's own limit (100 000, which a list of that length passes) is not said;
//! - a float axis value that is a whole number is labelled as an integer: `"grains.count" =
//!   [6.0]` is refused as "sweep point 0 (grains.count = 6): scene field `grains.count` = 6.0:
//!   must be an integer": the label and the field disagree (`duration = [1.0]` lists as
//!   `duration = 1`), while inside a table (`density = 2650.0`) and an array (`[1.0, 2]`) the
//!   float is kept;
//! - `seed` as an axis or a point key is refused as "sweep field `axes."seed"` = seed: the seed
//!   is not an axis": the value shown is the key's name, not the value given (`[7]`);
//! - `merge DIR` where `DIR/points.csv` (or `runs.csv`, `fits.json`) is a directory, a symlink
//!   or a FIFO is refused (good, nothing touched) as "DIR/points.csv exists and is not a regular
//!   file; refusing to replace it": what it is is not said (`run` says "a directory", "a
//!   symbolic link");
//! - `sweep FILE --out X` where `X/sweep.json` is a directory: "cannot write X/sweep.json: Is a
//!   directory (os error 21)" (an OS error; `sweep --check --out X` says "cannot write" too,
//!   though `--check` writes nothing);
//! - `sweep FILE --out X` where `X/sweep.json` is a FIFO blocks for ever (opening it for
//!   reading); `sweep --check --out X` too;
//! - `sweep FILE --out X` where `X/runs` is a symbolic link to a directory elsewhere runs the
//!   sweep and writes every run into the link's target (outside X); a `sweep.json` that is a
//!   symbolic link to a file is read through the link ("its sweep.json is damaged");
//! - `run --out od` where `od/hops.csv` is a FIFO: refused (good) as "holds `hops.csv`, not a
//!   regular file": a directory and a symbolic link are named, a FIFO is not.
//!
//! What held up: points.csv's `ok`, `failed`, every `<stat>` and `<stat>.n` against runs.csv
//! (runs with no counted hop, runaways at `beta_mu_ln = 1.5`, mixed in one point); a point's
//! interval equals that of a sweep of only its seeds that have the statistic; the fit's
//! estimate equals an independent least-squares fit of points.csv's means; points.csv,
//! runs.csv and fits.json byte for byte at 1 and 2 threads and over 3 shards; `calibrate`'s
//! corrected fit equals the naive one to 1e-16 without noise for σ_ln 1e-4 … 1.761 and a
//! constant β (given noise 0, or estimated), and with noise 1e-5 … 5 % it is finite, ≥ 0 and
//! moves with the data; sweep seeds 2^63 … 2^64 − 1 run, and the run of seed 2^64 − 1 equals
//! `saltation run --seed 18446744073709551615`; seeds refusals (negative, float, empty,
//! duplicate, string, nested array, boolean, table, 0, 100 001) in one line naming `seeds` and
//! the value; labels quote strings (`grains.count = "3"`, `collision.model = "geometric"`) and
//! show booleans, nested tables and arrays as TOML; `run --out` with a same-named directory or
//! symlink refused naming what it is and leaving the directory as it was, stray files refused.

use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

mod common;
use common::cli::{bin, f, ok, refused, rows, s, saltation, stderr, summary, write, Row};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn paper_multi() -> String {
    s(&root().join("scenes/paper-multi.toml")).to_string()
}

/// A sweep file over the paper's 30-grain scene.
fn sweep_file(dir: &Path, name: &str, body: &str) -> PathBuf {
    write(dir, name, &format!("base = \"{}\"\n{body}", paper_multi()))
}

fn sweep(file: &Path, out: &Path, extra: &[&str]) {
    let o = bin()
        .args(["sweep", s(file), "--out", s(out), "--threads", "1"])
        .args(extra)
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .unwrap();
    ok(&o);
}

fn merge(out: &Path, extra: &[&str]) {
    let o = bin()
        .args(["merge", s(out)])
        .args(extra)
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .unwrap();
    ok(&o);
}

fn check(file: &Path) -> std::process::Output {
    saltation(&["sweep", s(file), "--check"])
}

/// points.csv against runs.csv: `ok`, `failed`, and for every statistic its mean and `.n`
/// over the point's successful runs that have it. Returns the number of (point, statistic)
/// pairs with `.n` below `ok`.
fn check_points(out: &Path) -> usize {
    let runs = rows(&out.join("runs.csv"));
    let pts = rows(&out.join("points.csv"));
    let mut below = 0;
    for p in &pts {
        let mine: Vec<&Row> = runs.iter().filter(|r| r["point"] == p["point"]).collect();
        let good: Vec<&&Row> = mine.iter().filter(|r| r["status"] == "ok").collect();
        assert_eq!(p["ok"], good.len().to_string());
        assert_eq!(p["failed"], (mine.len() - good.len()).to_string());
        for (c, _) in p.iter() {
            if !runs[0].contains_key(c) || !p.contains_key(&format!("{c}.n")) {
                continue;
            }
            let v: Vec<f64> = good
                .iter()
                .filter(|r| !r[c].is_empty())
                .map(|r| f(r, c))
                .collect();
            assert_eq!(p[&format!("{c}.n")], v.len().to_string(), "{c}.n");
            if v.len() < good.len() {
                below += 1;
            }
            if v.is_empty() {
                assert_eq!(p[c], "", "{c}");
            } else {
                let m = v.iter().sum::<f64>() / v.len() as f64;
                assert!((f(p, c) - m).abs() <= 1e-12 * m.abs().max(1.0), "{c}");
            }
        }
    }
    below
}

// ------------------------------------------------------------------------------------------
// 1. merge: points.csv's `.n`
// ------------------------------------------------------------------------------------------

/// Paper-multi for 0.6 s at seeds 1–8, β uncapped (3 runs with no counted hop) and at
/// `beta_mu_ln = 1.5` (4 of 8 runs away, 2 of the rest with no counted hop). Expected (README
/// "points.csv": "its mean over the successful seeds that have it ... (`.n`...)"; docs/model.md
/// §11). Seen: so, for every statistic.
#[test]
fn points_n_and_means_follow_runs_csv_with_hopless_and_failed_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let sw = sweep_file(
        tmp.path(),
        "sw.toml",
        "seeds = 8\n[[points]]\nduration = 0.6\n\"collision.beta_max\" = inf\n[[points]]\n\
         duration = 0.6\n\"collision.beta_mu_ln\" = 1.5\n",
    );
    let out = tmp.path().join("out");
    sweep(&sw, &out, &[]);
    merge(&out, &[]);
    assert!(check_points(&out) > 0);
    let pts = rows(&out.join("points.csv"));
    assert_eq!(pts[0]["stats.sh_over_d.mean.n"], "5");
    assert_eq!(pts[1]["ok"], "4");
    assert_eq!(pts[1]["failed"], "4");
    assert_eq!(pts[1]["stats.sh_over_d.mean.n"], "2");
    assert_eq!(
        pts[1]["stats.sh_over_d.mean.lo"], "",
        "fewer than 4 seeds: no interval"
    );
}

/// Seeds 1–24 at `beta_mu_ln = 1.5`, 0.7 s: 16 run away, 8 succeed, 6 of them with a counted
/// hop (2, 5, 15, 16, 19, 21). Expected (README: the interval "resamples those seeds and their
/// number"): the point's mean, `.lo`, `.hi` equal those of a sweep of seeds [2, 5, 15, 16,
/// 19, 21] alone. Seen: equal to the last digit.
#[test]
fn interval_resamples_only_the_seeds_that_have_the_statistic() {
    let tmp = tempfile::tempdir().unwrap();
    let body = |seeds: &str| {
        format!("seeds = {seeds}\n[axes]\nduration = [0.7]\n\"collision.beta_mu_ln\" = [1.5]\n")
    };
    let a = sweep_file(tmp.path(), "a.toml", &body("24"));
    let b = sweep_file(tmp.path(), "b.toml", &body("[2, 5, 15, 16, 19, 21]"));
    let (oa, ob) = (tmp.path().join("a"), tmp.path().join("b"));
    sweep(&a, &oa, &[]);
    sweep(&b, &ob, &[]);
    merge(&oa, &[]);
    merge(&ob, &[]);
    check_points(&oa);
    let (pa, pb) = (
        &rows(&oa.join("points.csv"))[0],
        &rows(&ob.join("points.csv"))[0],
    );
    assert_eq!(pa["failed"], "16");
    assert_eq!(pa["ok"], "8");
    for k in ["", ".lo", ".hi", ".n"] {
        let c = format!("stats.sh_over_d.mean{k}");
        assert_eq!(pa[&c], pb[&c], "{c}");
        assert!(!pa[&c].is_empty());
    }
}

fn fit_design(dir: &Path) -> PathBuf {
    sweep_file(
        dir,
        "fit.toml",
        "seeds = 6\n[axes]\n\"grains.diameter\" = [0.004, 0.006]\nt_star = [2, 4, 8]\n\
         duration = [0.5]\n\"collision.beta_max\" = [inf]\n",
    )
}

/// Least squares of ln y on (1, ln D*, ln T*): returns (ln a, b, c).
fn ols(x: &[(f64, f64)], y: &[f64]) -> [f64; 3] {
    let mut m = [[0.0; 4]; 3];
    for (&(d, t), &v) in x.iter().zip(y) {
        let r = [1.0, d.ln(), t.ln()];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += r[i] * r[j];
            }
            m[i][3] += r[i] * v.ln();
        }
    }
    for i in 0..3 {
        let p = m[i][i];
        for j in 0..4 {
            m[i][j] /= p;
        }
        for k in 0..3 {
            if k != i {
                let q = m[k][i];
                for j in 0..4 {
                    m[k][j] -= q * m[i][j];
                }
            }
        }
    }
    [m[0][3], m[1][3], m[2][3]]
}

/// 2 sizes × 3 T* × 6 seeds, 0.5 s, β uncapped: two points have no run with a counted hop.
/// Expected (docs/model.md §11: "a `--fit` uses the same means"): the fit equals a
/// least-squares fit of points.csv's means over the points that have one. Seen: to 1e-12.
#[test]
fn fit_uses_the_points_csv_means() {
    let tmp = tempfile::tempdir().unwrap();
    let sw = fit_design(tmp.path());
    let out = tmp.path().join("out");
    sweep(&sw, &out, &[]);
    merge(&out, &["--fit", "stats.sh_over_d.mean"]);
    check_points(&out);
    let runs = rows(&out.join("runs.csv"));
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for p in rows(&out.join("points.csv")) {
        if p["stats.sh_over_d.mean"].is_empty() {
            continue;
        }
        let r = runs.iter().find(|r| r["point"] == p["point"]).unwrap();
        x.push((f(r, "numbers.d_star"), f(r, "numbers.t_star")));
        y.push(f(&p, "stats.sh_over_d.mean"));
    }
    assert_eq!(y.len(), 4);
    let [la, b, c] = ols(&x, &y);
    let fit = &common::cli::json(&out.join("fits.json"))["fits"][0]["fit"];
    assert!((fit["a"].as_f64().unwrap().ln() - la).abs() < 1e-9);
    assert!((fit["b"].as_f64().unwrap() - b).abs() < 1e-9);
    assert!((fit["c"].as_f64().unwrap() - c).abs() < 1e-9);
    assert_eq!(fit["n"], 4);
}

/// The same design. Expected: `points_used` is the number of points the fit used (the field's
/// doc: "a point with no successful run, or non-positive values, is left out"; stderr prints it
/// as "(N points, ...)"). Seen: `points_used` 6, `fit.n` 4, stderr "(6 points, 6 seeds)".
#[test]
fn fit_points_used_is_the_points_fitted() {
    let tmp = tempfile::tempdir().unwrap();
    let sw = fit_design(tmp.path());
    let out = tmp.path().join("out");
    sweep(&sw, &out, &[]);
    let o = saltation(&["merge", s(&out), "--fit", "stats.sh_over_d.mean"]);
    ok(&o);
    let fits = common::cli::json(&out.join("fits.json"));
    let row = &fits["fits"][0];
    assert_eq!(row["fit"]["n"], 4);
    assert_eq!(row["points_used"], 4, "{row}");
    assert!(stderr(&o).contains("(4 points"), "{}", stderr(&o));
    // Session 17: `seeds_per_point` is the fewest and most seeds that have the statistic at a
    // used point, the same counts as points.csv's `.n` column of those points.
    let ns: Vec<u64> = rows(&out.join("points.csv"))
        .iter()
        .filter(|p| !p["stats.sh_over_d.mean"].is_empty())
        .map(|p| p["stats.sh_over_d.mean.n"].parse().unwrap())
        .collect();
    assert_eq!(ns.len(), 4);
    let (lo, hi) = (*ns.iter().min().unwrap(), *ns.iter().max().unwrap());
    assert_eq!(row["seeds_per_point"]["min"], lo, "{row}");
    assert_eq!(row["seeds_per_point"]["max"], hi, "{row}");
    if lo != hi {
        let said = format!("{lo}–{hi} with the statistic at a point");
        assert!(stderr(&o).contains(&said), "{}", stderr(&o));
    }
}

/// The fit design and the β runaway design at 1 and 2 threads and over 3 shards. Expected
/// (README: "no choice of either changes a byte of any run"; "A sharded sweep merges to the
/// same bytes"). Seen: points.csv, runs.csv and fits.json byte for byte.
#[test]
fn merged_files_are_the_same_bytes_at_any_threads_and_shards() {
    let tmp = tempfile::tempdir().unwrap();
    let sw = fit_design(tmp.path());
    let one = tmp.path().join("one");
    sweep(&sw, &one, &[]);
    merge(&one, &["--fit", "stats.sh_over_d.mean"]);
    let two = tmp.path().join("two");
    ok(&bin()
        .args(["sweep", s(&sw), "--out", s(&two), "--threads", "2"])
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .unwrap());
    ok(&bin()
        .args(["merge", s(&two), "--fit", "stats.sh_over_d.mean"])
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .unwrap());
    let sh = tmp.path().join("sh");
    for k in ["0/3", "1/3", "2/3"] {
        sweep(&sw, &sh, &["--shard", k]);
    }
    merge(&sh, &["--fit", "stats.sh_over_d.mean"]);
    for d in [&two, &sh] {
        for n in ["points.csv", "runs.csv", "fits.json"] {
            assert_eq!(
                std::fs::read(one.join(n)).unwrap(),
                std::fs::read(d.join(n)).unwrap(),
                "{n} of {}",
                d.display()
            );
        }
    }
}

// ------------------------------------------------------------------------------------------
// 2. calibrate: the corrected β fit
// ------------------------------------------------------------------------------------------

/// Films of a 3 s colliding paper-multi run with the given `[collision]` lines.
fn films(dir: &Path, name: &str, collision: &str, noise: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join("scenes/paper-multi.toml"))
        .unwrap()
        .replace("duration = 10.0", "duration = 3.0")
        .replace(
            "model = \"paper\"",
            &format!("model = \"paper\"\n{collision}"),
        );
    let scene = write(dir, &format!("{name}.toml"), &text);
    let out = dir.join(name);
    ok(&common::cli::run_threads(&scene, &out, "1"));
    let o = saltation(&[
        "synth-collisions",
        "--from-run",
        s(&out),
        "--noise",
        noise,
        "--seed",
        "2",
    ]);
    ok(&o);
    write(
        dir,
        &format!("{name}-{noise}.csv"),
        &String::from_utf8(o.stdout).unwrap(),
    )
}

fn calibrate(file: &Path, extra: &[&str]) -> serde_json::Value {
    let o = bin()
        .args(["calibrate", s(file), "--json", "--resamples", "200"])
        .args(extra)
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .unwrap();
    ok(&o);
    serde_json::from_slice(&o.stdout).unwrap()
}

/// σ_ln 1e-4, 1e-3, 1e-2 and a constant β = 0.8, no noise. Expected (docs/model.md §8:
/// "without noise ... the corrected fit then equals the naive one (tested to 1e-9)"), with
/// `--noise 0` and with the estimated noise. Seen: equal to 1e-15.
#[test]
fn corrected_fit_equals_naive_without_noise_at_tiny_sigma() {
    let tmp = tempfile::tempdir().unwrap();
    for (i, c) in [
        "beta_max = 1.0\nbeta_sigma_ln = 1e-4",
        "beta_max = 1.0\nbeta_sigma_ln = 1e-3",
        "beta_max = 1.0\nbeta_sigma_ln = 1e-2",
        "beta = \"constant\"\nbeta_constant = 0.8",
    ]
    .iter()
    .enumerate()
    {
        let file = films(tmp.path(), &format!("r{i}"), c, "0");
        for extra in [&["--noise", "0"][..], &[][..]] {
            let j = calibrate(&file, extra);
            for k in ["mu_ln", "sigma_ln"] {
                let (a, b) = (
                    j["beta"][k].as_f64().unwrap(),
                    j["beta_naive"][k].as_f64().unwrap(),
                );
                assert!((a - b).abs() < 1e-9, "{c} {extra:?} {k}: {a} vs {b}");
            }
        }
    }
}

/// σ_ln 1e-2 and a constant β, with film noise 1e-5, 1e-3, 1e-2. Expected (brief; README
/// "Calibrating β from noisy films"): the corrected σ_ln finite, ≥ 0, below the naive one, not
/// one floor value. Seen: so (e.g. 0.00933, 0.00434, 0.00174 for σ_ln 1e-2).
#[test]
fn corrected_fit_with_small_noise_is_sane() {
    let tmp = tempfile::tempdir().unwrap();
    for (i, c) in [
        "beta_sigma_ln = 1e-2",
        "beta = \"constant\"\nbeta_constant = 0.8",
    ]
    .iter()
    .enumerate()
    {
        let mut seen = Vec::new();
        for nz in ["1e-5", "1e-3", "1e-2"] {
            let file = films(tmp.path(), &format!("n{i}"), c, nz);
            let j = calibrate(&file, &[]);
            let sc = j["beta"]["sigma_ln"].as_f64().unwrap();
            let sn = j["beta_naive"]["sigma_ln"].as_f64().unwrap();
            assert!(sc.is_finite() && sc >= 0.0, "{c} {nz}: {sc}");
            assert!(sc <= sn * 1.01, "{c} {nz}: corrected {sc} naive {sn}");
            seen.push(sc);
        }
        seen.dedup();
        assert_eq!(seen.len(), 3, "{c}: {seen:?}");
    }
}

// ------------------------------------------------------------------------------------------
// 3. sweep seeds over u64
// ------------------------------------------------------------------------------------------

fn seeds_file(dir: &Path, seeds: &str) -> PathBuf {
    write(
        dir,
        "x.toml",
        &format!(
            "base = \"{}\"\nseeds = {seeds}\n[axes]\nduration = [0.2]\n",
            s(&root().join("scenes/C-3.toml"))
        ),
    )
}

/// Expected (README "`seeds` (a count, seeds 1..N, or a list)"; brief: refusals one line
/// naming `seeds`, the value and the range). Seen: so for each.
#[test]
fn seeds_refusals_name_seeds_the_value_and_the_range() {
    let tmp = tempfile::tempdir().unwrap();
    for (v, shown) in [
        ("-1", "-1"),
        ("[-1]", "-1"),
        ("1.5", "1.5"),
        ("[1, 2.0]", "2.0"),
        ("[]", "[]"),
        ("\"4\"", "\"4\""),
        ("[[1]]", "[1]"),
        ("true", "true"),
        ("0", "0"),
        ("100001", "100001"),
        ("{ a = 1 }", "{ a = 1 }"),
    ] {
        let m = refused(&check(&seeds_file(tmp.path(), v)));
        assert!(
            m.contains(&format!("`seeds` = {shown}:")) && m.contains("[0, 2^64)"),
            "{v}: {m}"
        );
    }
    let m = refused(&check(&seeds_file(tmp.path(), "[3, 3]")));
    assert!(m.contains("`seeds` = 3: each seed at most once"), "{m}");
    let ok_ = check(&seeds_file(
        tmp.path(),
        "[18446744073709551615, 9223372036854775808, 0]",
    ));
    ok(&ok_);
    assert!(String::from_utf8_lossy(&ok_.stdout).contains("1 points × 3 seeds = 3 runs"));
}

/// Expected: as for any out-of-range seed, "`seeds` = 18446744073709551616: must be ... in
/// [0, 2^64)". Seen: "sweep does not parse: TOML parse error at line 2, column 9 ... invalid
/// type: integer `18446744073709551616` as i128, expected any value".
#[test]
fn seeds_past_u64_name_seeds_and_the_range() {
    let tmp = tempfile::tempdir().unwrap();
    for v in [
        "18446744073709551616",
        "[18446744073709551616]",
        "-9223372036854775809",
    ] {
        let m = refused(&check(&seeds_file(tmp.path(), v)));
        assert!(m.contains("`seeds`") && m.contains("2^64"), "{v}: {m}");
    }
}

/// 100 001 distinct seeds (100 000 pass). Expected: the refusal says the list's limit. Seen:
/// "`seeds` = a list of 100001 seeds: must be a count in [1, 100000] (seeds 1..=count) or a
/// list of distinct integers in [0, 2^64)".
#[test]
fn seeds_list_too_long_says_the_limit() {
    let tmp = tempfile::tempdir().unwrap();
    let list = |n: u64| {
        format!(
            "[{}]",
            (1..=n).map(|i| i.to_string()).collect::<Vec<_>>().join(",")
        )
    };
    ok(&check(&seeds_file(tmp.path(), &list(100_000))));
    let m = refused(&check(&seeds_file(tmp.path(), &list(100_001))));
    let after = m.split("list of distinct").nth(1).unwrap_or("");
    assert!(after.contains("100000") || after.contains("100 000"), "{m}");
}

/// Seeds 2^64 − 1, 2^63, 0 of paper-multi for 0.5 s. Expected (README: a run's `scene.toml`
/// "`saltation run` of it gives the same summary"; brief): the run of seed 2^64 − 1 equals
/// `saltation run --seed 18446744073709551615`. Seen: summaries equal but for wall time.
#[test]
fn seed_u64_max_in_a_sweep_is_run_seed_u64_max() {
    let tmp = tempfile::tempdir().unwrap();
    let sw = sweep_file(
        tmp.path(),
        "big.toml",
        "seeds = [18446744073709551615, 9223372036854775808, 0]\n[axes]\nduration = [0.5]\n",
    );
    let out = tmp.path().join("o");
    sweep(&sw, &out, &[]);
    merge(&out, &[]);
    let runs = rows(&out.join("runs.csv"));
    assert_eq!(runs[0]["seed"], "18446744073709551615");
    assert_eq!(runs[1]["seed"], "9223372036854775808");
    let text = std::fs::read_to_string(root().join("scenes/paper-multi.toml"))
        .unwrap()
        .replace("duration = 10.0", "duration = 0.5");
    let scene = write(tmp.path(), "pm.toml", &text);
    let r = tmp.path().join("r");
    ok(&bin()
        .args([
            "run",
            s(&scene),
            "--seed",
            "18446744073709551615",
            "--out",
            s(&r),
        ])
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .unwrap());
    let strip = |mut v: serde_json::Value| {
        v.as_object_mut().unwrap().remove("wall_seconds");
        if let Some(c) = v["counters"].as_object_mut() {
            c.remove("wall_seconds");
        }
        v
    };
    let a = strip(summary(&out.join("runs").join(&runs[0]["id"])));
    let b = strip(summary(&r));
    assert_eq!(a["seed"].as_u64(), Some(u64::MAX));
    assert_eq!(a, b);
}

// ------------------------------------------------------------------------------------------
// 4. point labels
// ------------------------------------------------------------------------------------------

/// Expected (README: "a bad one gets the scene's own one-line message with the point in
/// front"; brief: strings in quotes). Seen: strings quoted, booleans, tables, arrays as TOML.
#[test]
fn labels_quote_strings_and_show_tables_arrays_booleans() {
    let tmp = tempfile::tempdir().unwrap();
    let a = sweep_file(
        tmp.path(),
        "a.toml",
        "seeds = 2\n[axes]\n\"grains.count\" = [\"3\"]\n",
    );
    let m = refused(&check(&a));
    assert!(
        m.contains("sweep point 0 (grains.count = \"3\"): scene field `grains.count` = \"3\""),
        "{m}"
    );
    let c = sweep_file(
        tmp.path(),
        "c.toml",
        "seeds = 2\n[axes]\n\"grains.count\" = [6]\n\"output.trajectories\" = [true]\n\
         \"collision.model\" = [\"geometric\"]\nintegrator = [{ method = \"rk4\", dt = 1e-4 }]\n\
         \"grains.release.heights\" = [[0.5, 2.0]]\n",
    );
    let o = check(&c);
    ok(&o);
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        out.contains(
            "point 0: grains.count = 6, output.trajectories = true, collision.model = \
             \"geometric\", integrator = { method = \"rk4\", dt = 0.0001 }, \
             grains.release.heights = [0.5, 2.0]"
        ),
        "{out}"
    );
    let d = sweep_file(
        tmp.path(),
        "d.toml",
        "seeds = 2\n[[points]]\ncollision = {}\n[[points]]\ngrains = { diameter = 0.004, \
         density = 2650.0, count = 6, release = { schedule = \"paper\" } }\n",
    );
    let o = check(&d);
    ok(&o);
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(out.contains("point 0: collision = {}"), "{out}");
    assert!(
        out.contains(
            "point 1: grains = { diameter = 0.004, density = 2650.0, count = 6, release = { \
             schedule = \"paper\" } }"
        ),
        "{out}"
    );
    let e = sweep_file(
        tmp.path(),
        "e.toml",
        "seeds = 2\n[axes]\n\"output.trajectories\" = [\"true\"]\n",
    );
    let m = refused(&check(&e));
    assert!(m.contains("(output.trajectories = \"true\")"), "{m}");
}

/// `"grains.count" = [6.0]` and `duration = [1.0]`. Expected: the label shows the value as
/// given, as the field's message does (`= 6.0`). Seen: "sweep point 0 (grains.count = 6):
/// scene field `grains.count` = 6.0: must be an integer ..."; `point 0: duration = 1`.
#[test]
fn labels_keep_a_float_a_float() {
    let tmp = tempfile::tempdir().unwrap();
    let a = sweep_file(
        tmp.path(),
        "a.toml",
        "seeds = 2\n[axes]\n\"grains.count\" = [6.0]\n",
    );
    let m = refused(&check(&a));
    assert!(m.contains("(grains.count = 6.0)"), "{m}");
    let b = sweep_file(
        tmp.path(),
        "b.toml",
        "seeds = 2\n[axes]\nduration = [1.0]\n",
    );
    let o = check(&b);
    ok(&o);
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(out.contains("point 0: duration = 1.0\n"), "{out}");
}

/// `seed = [7]` as an axis and `seed = 7` in a point. Expected: the refusal shows the value
/// given. Seen: "sweep field `axes."seed"` = seed: the seed is not an axis" (the key's name).
#[test]
fn seed_as_an_axis_echoes_its_value() {
    let tmp = tempfile::tempdir().unwrap();
    let a = sweep_file(tmp.path(), "a.toml", "seeds = 2\n[axes]\nseed = [7]\n");
    let m = refused(&check(&a));
    assert!(m.contains("= [7]"), "{m}");
    let b = sweep_file(tmp.path(), "b.toml", "seeds = 2\n[[points]]\nseed = 7\n");
    let m = refused(&check(&b));
    assert!(m.contains("= 7"), "{m}");
}

// ------------------------------------------------------------------------------------------
// 5. output directories with same-named entries that are not regular files
// ------------------------------------------------------------------------------------------

fn listing(dir: &Path) -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let t = std::fs::symlink_metadata(e.path()).unwrap().file_type();
            (
                e.file_name().to_string_lossy().into_owned(),
                format!("{t:?}"),
            )
        })
        .collect();
    v.sort();
    v
}

fn mkfifo(p: &Path) {
    assert!(std::process::Command::new("mkfifo")
        .arg(p)
        .status()
        .unwrap()
        .success());
}

fn short_scene(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("scenes/paper-multi.toml"))
        .unwrap()
        .replace("duration = 10.0", "duration = 0.2");
    write(dir, "s.toml", &text)
}

/// Expected (brief; src/io/set.rs: "refuses the set before the work starts, naming the
/// entry"). Seen: `hops.csv` a directory: "holds `hops.csv`, a directory"; `summary.json` a
/// symlink: "a symbolic link"; a stray file: "holds `stray.txt`"; the directory unchanged.
/// A case: the entry's name, how it is made in the output directory, what the refusal says.
type EntryCase<'a> = (&'a str, &'a dyn Fn(&Path), &'a str);

#[test]
fn run_out_refuses_directories_and_symlinks_by_what_they_are() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = short_scene(tmp.path());
    let cases: [EntryCase; 4] = [
        (
            "hops.csv",
            &|d: &Path| std::fs::create_dir(d.join("hops.csv")).unwrap(),
            "holds `hops.csv`, a directory",
        ),
        (
            "summary.json",
            &|d: &Path| std::os::unix::fs::symlink("/nonexistent", d.join("summary.json")).unwrap(),
            "holds `summary.json`, a symbolic link",
        ),
        (
            "collisions.csv",
            &|d: &Path| {
                std::os::unix::fs::symlink(d.parent().unwrap(), d.join("collisions.csv")).unwrap()
            },
            "holds `collisions.csv`, a symbolic link",
        ),
        (
            "stray.txt",
            &|d: &Path| std::fs::write(d.join("stray.txt"), "x").unwrap(),
            "holds `stray.txt`, and this command writes only",
        ),
    ];
    for (i, (_, make, want)) in cases.iter().enumerate() {
        let od = tmp.path().join(format!("od{i}"));
        std::fs::create_dir(&od).unwrap();
        make(&od);
        let before = listing(&od);
        let m = refused(&saltation(&["run", s(&scene), "--out", s(&od)]));
        assert!(m.contains(want), "{m}");
        assert_eq!(listing(&od), before);
    }
}

/// Expected: as a directory and a symlink are named, a FIFO is ("a FIFO", "a named pipe").
/// Seen: "holds `hops.csv`, not a regular file".
#[test]
fn run_out_names_a_fifo() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = short_scene(tmp.path());
    let od = tmp.path().join("od");
    std::fs::create_dir(&od).unwrap();
    mkfifo(&od.join("hops.csv"));
    let m = refused(&saltation(&["run", s(&scene), "--out", s(&od)]));
    assert!(
        m.to_lowercase().contains("fifo") || m.contains("pipe"),
        "{m}"
    );
}

fn small_sweep(dir: &Path) -> (PathBuf, PathBuf) {
    let sw = sweep_file(dir, "sw.toml", "seeds = 2\n[axes]\nduration = [0.2]\n");
    let out = dir.join("so");
    sweep(&sw, &out, &[]);
    (sw, out)
}

/// `DIR/points.csv` a directory, `DIR/runs.csv` a symlink, `DIR/fits.json` a FIFO. Seen held
/// up: refused, the directory unchanged.
#[test]
fn merge_refuses_non_regular_entries_and_touches_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let (_, out) = small_sweep(tmp.path());
    std::fs::create_dir(out.join("points.csv")).unwrap();
    let before = listing(&out);
    let m = refused(&saltation(&["merge", s(&out)]));
    assert!(m.contains("points.csv"), "{m}");
    assert_eq!(listing(&out), before);
    std::fs::remove_dir(out.join("points.csv")).unwrap();
    mkfifo(&out.join("fits.json"));
    let before = listing(&out);
    let m = refused(&saltation(&["merge", s(&out)]));
    assert!(m.contains("fits.json"), "{m}");
    assert_eq!(listing(&out), before);
}

/// Expected: as `run` does, what the entry is ("a directory", "a symbolic link"). Seen:
/// "DIR/points.csv exists and is not a regular file; refusing to replace it".
#[test]
fn merge_names_what_the_entry_is() {
    let tmp = tempfile::tempdir().unwrap();
    let (_, out) = small_sweep(tmp.path());
    std::fs::create_dir(out.join("points.csv")).unwrap();
    let m = refused(&saltation(&["merge", s(&out)]));
    assert!(m.contains("a directory"), "{m}");
    std::fs::remove_dir(out.join("points.csv")).unwrap();
    std::os::unix::fs::symlink("/nonexistent", out.join("runs.csv")).unwrap();
    let m = refused(&saltation(&["merge", s(&out)]));
    assert!(m.contains("a symbolic link"), "{m}");
}

/// Expected: refused naming `sweep.json` as a directory, as `run` would, and `--check` not
/// claiming to write. Seen: "cannot write X/sweep.json: Is a directory (os error 21)", for
/// `sweep --check --out X` too.
#[test]
fn sweep_out_with_a_sweep_json_directory_is_refused_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let sw = sweep_file(
        tmp.path(),
        "sw.toml",
        "seeds = 2\n[axes]\nduration = [0.2]\n",
    );
    let x = tmp.path().join("x");
    std::fs::create_dir_all(x.join("sweep.json")).unwrap();
    for extra in [&["--threads", "1"][..], &["--check"][..]] {
        let o = bin()
            .args(["sweep", s(&sw), "--out", s(&x)])
            .args(extra)
            .output()
            .unwrap();
        let m = refused(&o);
        assert!(
            !m.contains("os error") && !m.contains("cannot write"),
            "{m}"
        );
        assert!(
            m.contains("`sweep.json`") && m.contains("a directory"),
            "{m}"
        );
        assert_eq!(
            listing(&x),
            vec![("sweep.json".into(), listing(&x)[0].1.clone())]
        );
    }
}

/// Expected: refused at once (brief: a FIFO named like one of the command's files). Seen: the
/// sweep blocks opening the FIFO (killed after 5 s), with and without `--check`.
#[test]
fn sweep_out_with_a_sweep_json_fifo_is_refused_at_once() {
    let tmp = tempfile::tempdir().unwrap();
    let sw = sweep_file(
        tmp.path(),
        "sw.toml",
        "seeds = 2\n[axes]\nduration = [0.2]\n",
    );
    let x = tmp.path().join("x");
    std::fs::create_dir(&x).unwrap();
    mkfifo(&x.join("sweep.json"));
    for extra in [&["--threads", "1"][..], &["--check"][..]] {
        let mut child = bin()
            .args(["sweep", s(&sw), "--out", s(&x)])
            .args(extra)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let t0 = Instant::now();
        let status = loop {
            if let Some(st) = child.try_wait().unwrap() {
                break Some(st);
            }
            if t0.elapsed() > Duration::from_secs(5) {
                child.kill().unwrap();
                child.wait().unwrap();
                break None;
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        assert_eq!(
            status.and_then(|s| s.code()),
            Some(1),
            "{extra:?}: still running after 5 s"
        );
    }
}

/// `X/runs` a symbolic link to a directory outside X. Expected (brief: a symlink named like
/// one of the command's entries is refused naming what it is; nothing touched). Seen: the
/// sweep runs and writes both runs into the link's target.
#[test]
fn sweep_out_with_a_runs_symlink_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let sw = sweep_file(
        tmp.path(),
        "sw.toml",
        "seeds = 2\n[axes]\nduration = [0.2]\n",
    );
    let x = tmp.path().join("x");
    let elsewhere = tmp.path().join("elsewhere");
    std::fs::create_dir(&x).unwrap();
    std::fs::create_dir(&elsewhere).unwrap();
    std::os::unix::fs::symlink(&elsewhere, x.join("runs")).unwrap();
    let o = bin()
        .args(["sweep", s(&sw), "--out", s(&x), "--threads", "1"])
        .output()
        .unwrap();
    let written = std::fs::read_dir(&elsewhere).unwrap().count();
    assert_eq!(
        written, 0,
        "the sweep wrote {written} entries into the link's target"
    );
    let m = refused(&o);
    assert!(m.contains("`runs`") && m.contains("symbolic link"), "{m}");
}
