//! Trial 17 (18 Dec): a sediment-transport researcher checks the README against the product
//! (its first screens and the Performance section's work–precision tables, recomputed from
//! `figures/work_precision_peers.csv` by an independent least squares), and uses today's
//! changes hard: `collisions.beta_gt_1_fraction` = `null` through `run`, `sweep` + `merge`
//! and `reproduce --quick`; the quoted echo of a misspelt choice in every enumerated scene key
//! with odd strings; a replaced output directory's permissions; the below-threshold note's
//! speeds; random valid scenes over the documented ranges with collisions, each checked
//! against its own files; runs killed mid-write; bad `--out` and bad scene values. The Python
//! bindings are in `python/tests/test_trial17.py`. Each test says what was done, what was
//! expected and from which doc line, and what was seen. Findings were `#[ignore = "trial 17:
//! ..."]` (they failed that day); all were fixed the same day (the release-height bound by
//! adding its rounded reading beside the exact edge trial 12 asked for) and their tests run.
//! The other tests check what held up.
//!
//! Findings:
//! - `merge DIR --check SWEEP --fit collisions.beta_gt_1_fraction` says "ok" for a sweep of
//!   single-grain scenes with collisions on, whose runs all have `null` there; `merge --fit`
//!   after the sweep refuses ("a power-law fit needs at least 4 points (3 coefficients + 1),
//!   got 0") and writes neither runs.csv nor points.csv (README, Slurm: the check tests "each
//!   `--fit` against the statistics the sweep's runs will have ... before queueing anything");
//! - a replaced output directory keeps its mode but not its group: `chgrp users od; chmod 750
//!   od; saltation run … --out od` leaves od 750 with the user's primary group (root here;
//!   `nogroup` for `nobody` with `users` as a supplementary group), so the group that could
//!   read the results no longer can (commit 82df249: "A replaced output directory keeps its
//!   permissions");
//! - an empty output directory the user owns and may write, inside a parent the user may not
//!   write (`/scratch/$USER` under a root-owned `/scratch`), is refused: "cannot prepare output
//!   directory P/od: cannot create a directory in P: Permission denied (os error 13)" (README:
//!   "`DIR` may be missing, empty, or hold only the files the command writes"; that its parent
//!   must be writable for the staging directory beside it is not said);
//! - `bed.model` and `bed.on_stop` refuse a misspelt choice unlike the twelve other choice keys
//!   (`collision.model`, `forces.drag`, …): the value is echoed as the file's raw text, not
//!   quoted and escaped (`on_stop = 'papr'` → `= 'papr'`; a multi-line `"""pa⏎pr"""` →
//!   `= """pa pr"""`, the newline shown as a space: a value nobody wrote; `"h\u00e9llo"` →
//!   `"h\u00e9llo"` where the others show `"héllo"`), and the line carries the deserialiser's
//!   parenthesis `(unknown variant `papr`, expected `relaunch` or `rest`)`, which repeats the
//!   value unclipped (a raw tab included): a 500-character value gives a 537-character line
//!   with 424 of its characters, against ≤ 200 for the other keys (commit 0dbe4ea: "Every 'must
//!   be one of' refusal of a string value now echoes it through Quoted: Debug-escaped, and a
//!   value past the echo limit keeps its opening quote and ends in …"); a wrong type there
//!   (`bed.model = 3`) says "(wanted string or table)" where `collision.model = 3` says "(got
//!   an integer)";
//! - a sweep point's label shows a string axis value holding a newline as `""" pa pr"""` (the
//!   TOML multi-line form with its newlines turned into spaces): ``sweep point 0
//!   (collision.model = """ pa pr"""): scene field `collision.model` = "pa\npr": …`` — the label
//!   and the field's echo disagree, and the label's value is not the one given;
//! - `synth-collisions --from-run DIR` of a run with collisions on that resolved none gives a
//!   wrong reason: one grain → "the run's scene has a single grain: it wrote no collisions.csv
//!   to film" (DIR holds a header-only collisions.csv); three grains → "no collision of two
//!   equal grains to film (0 rows, 0 of unequal masses); run a scene with `[collision] model =
//!   "paper"` and one grain size" (the scene has both);
//! - the release-height refusal prints its bound with float noise: ``scene field
//!   `grains.release.height` = 2: ... must be below the water surface (flow.depth = 0.06 m):
//!   height < 1.7999999999999998 (in D = 0.02 m)`` (also for `heights`);
//! - just below the threshold the note's numbers contradict it: "u* = 0.014 m/s is below the
//!   grain's critical shear velocity u*c = 0.014 m/s (T* = -0.00, van_rijn_1984)" (u*c =
//!   0.0140014; 4 significant digits, commit db9f206, and T* to two decimals);
//! - the below-threshold note of one grain among several prints a degenerate range: "below the
//!   critical shear velocity of 1 of the 2 grains (their u*c 0.1048–0.1048 m/s, each grain's
//!   own)".
//!
//! What held up: `python3 tools/peer_table.py figures/work_precision_peers.csv` and `--rule
//! threshold` print the README's two tables row for row; every cell of both equals an
//! independent computation from the CSV (least squares of ln work and ln time on ln error over
//! the points within a decade of the goal, at least five, both sides; the loosest rtol from
//! which every tighter one reaches the goal), and the ratios the README quotes (1.25 ×, 1.34 ×,
//! 204 ×, 180 ×; threshold 165 ×, 188 ×) follow from them; the README's non-monotone errors
//! (6.8e-9 at rtol 3e-6, 1.5e-7 at 2.5e-6, 3.6e-8 at 1.5e-6) are what `bench-problem` gives;
//! `accuracy`'s work_precision.csv equals the committed one in every column but the time;
//! the t-star sweep is 24 runs and merges with two fits over 6 points;
//! C-3 gives 23 hops, the template runs, `numbers --json` has its fields; the flag refusals
//! the README quotes. `beta_gt_1_fraction` is `null` with collisions on and none resolved, and
//! the share of `collisions.csv` rows with β > 1 otherwise; `merge` leaves the null runs out of
//! the mean and its `.n`; `reproduce --quick`'s single-grain runs say `null`. Every choice key
//! but the two bed ones echoes quoted, escaped, one line, bounded. A 750, 700, 2750 or 555
//! output directory keeps its mode and nothing is left beside it. The below-threshold note
//! prints `1e-7`, `1.235e-7`, `0.001235`. Random valid scenes (20 µm to 0.2 m grains, s 1.01
//! to 20, T* from −0.5 to 100, up to 40 grains, every integrator, both beds, both collision
//! models, fixed-step contacts, grazing listed releases): each ends, is refused in one line
//! with nothing written, or writes one complete set whose counts, counted rule, β share,
//! momentum, per-hop `pair_collisions` (against collisions.csv), event counters (≥ the rows'
//! sums), SH (against the samples), SL, duration and mean SH/D agree. SIGKILL and SIGINT
//! mid-write leave the previous set byte for byte (SIGKILL also a hidden staging directory, or
//! the swap's old set, which the next run removes). Bad `--out` and bad values get one line
//! naming the field and range, exit 1, nothing written.
//!
//! Also seen by hand, not in a test: a 555 or 750 directory of a non-root user keeps its mode
//! and a read-only file inside is replaced; `calibrate --out` and `reproduce --out` keep a 750
//! directory's mode; 1 259 more random scenes (a Python harness; 929 ran, the rest were refused
//! in one line) agree with their files, SH within the interpolant/atol margin docs/model.md
//! §3.5 states (a 20 µm grain at rtol 1e-3, atol 1e-6 m: a sample 16 % above SH); 200 grains
//! at T* ≈ 100 and three 0.5 m grains of s = 20 run clean. A known limit (docs/model.md §5.2,
//! "No resting contact between grains") shows in the random sample: three or twelve 20 µm
//! grains released 1.5 D apart with the geometric response and `beta_max = 1` chatter (89 605
//! collisions in 5 ms, 8 s of wall time; twelve grains: 68 455 collisions, 161 s for 5 ms), and
//! a collision budget spent in such a streak says "in a lasting contact" as the docs say (with
//! a budget of 1 000, below the streak length the docs name, only "raise
//! collision.max_collisions").

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::cli::{
    bin, counted_by_rule, f, ok, refused, rows, s, saltation, stderr, summary, write, Row,
};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn readme() -> String {
    std::fs::read_to_string(root().join("README.md")).unwrap()
}

fn python_ok() -> bool {
    Command::new("python3")
        .arg("--version")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

/// `saltation ARGS` with a time limit: `None` if it had to be killed.
fn run_limited(args: &[&str], limit: Duration) -> Option<Output> {
    let mut child = bin()
        .args(args)
        .env("RAYON_NUM_THREADS", "2")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return Some(child.wait_with_output().unwrap());
        }
        if t0.elapsed() > limit {
            child.kill().unwrap();
            child.wait().unwrap();
            return None;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

// ------------------------------------------------------------------------------------------
// 1. The README against the product
// ------------------------------------------------------------------------------------------

fn peer_table(rule: Option<&str>) -> String {
    let mut c = Command::new("python3");
    c.current_dir(root())
        .arg("tools/peer_table.py")
        .arg("figures/work_precision_peers.csv");
    if let Some(r) = rule {
        c.args(["--rule", r]);
    }
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    String::from_utf8(o.stdout).unwrap()
}

/// Done: `python3 tools/peer_table.py figures/work_precision_peers.csv` and `--rule
/// threshold`, as README "Performance" says ("the tables from it by `python3
/// tools/peer_table.py figures/work_precision_peers.csv [--rule threshold]`"). Expected: every
/// table row printed is a line of the README. Seen: all ten.
#[test]
fn peer_table_prints_the_readme_tables() {
    if !python_ok() {
        eprintln!("no python3: skipped");
        return;
    }
    let md = readme();
    let lines: Vec<&str> = md.lines().collect();
    for rule in [None, Some("threshold")] {
        let out = peer_table(rule);
        let table: Vec<&str> = out.lines().filter(|l| l.starts_with("| ")).collect();
        assert_eq!(table.len(), 5, "{out}");
        for l in table {
            assert!(lines.contains(&l), "{rule:?}: not in README: {l}");
        }
    }
}

/// One point of the peers' CSV: (rtol, error, rhs_evals, seconds).
type Pt = (f64, f64, f64, f64);

/// `figures/work_precision_peers.csv` by (problem, solver), loose to tight, read here without
/// the tool.
fn peer_points() -> BTreeMap<(String, String), Vec<Pt>> {
    let text = std::fs::read_to_string(root().join("figures/work_precision_peers.csv")).unwrap();
    let mut m: BTreeMap<(String, String), Vec<Pt>> = BTreeMap::new();
    for l in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let c: Vec<&str> = l.split(',').collect();
        assert_eq!(c.len(), 6, "{l}");
        let p = |i: usize| c[i].parse::<f64>().unwrap();
        m.entry((c[0].into(), c[1].into()))
            .or_default()
            .push((p(2), p(3), p(4), p(5)));
    }
    for v in m.values_mut() {
        v.sort_by(|a, b| b.0.partial_cmp(&a.0).unwrap());
    }
    m
}

/// Least squares of ln y on ln error over the points with error in [goal/10, 10 goal], at
/// least five with some on each side of the goal, evaluated at the goal.
fn fit_at(pts: &[Pt], goal: f64) -> Option<(f64, f64)> {
    let near: Vec<&Pt> = pts
        .iter()
        .filter(|p| p.1 > 0.0 && p.1 >= goal / 10.0 && p.1 <= goal * 10.0)
        .collect();
    if near.len() < 5 || near.iter().all(|p| p.1 > goal) || near.iter().all(|p| p.1 <= goal) {
        return None;
    }
    let line = |y: &dyn Fn(&Pt) -> f64| {
        // normal equations of y = a + b x, x = ln error
        let n = near.len() as f64;
        let (mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0);
        for p in &near {
            let (x, v) = (p.1.ln(), y(p));
            sx += x;
            sy += v;
            sxx += x * x;
            sxy += x * v;
        }
        let b = (n * sxy - sx * sy) / (n * sxx - sx * sx);
        let a = (sy - b * sx) / n;
        (a + b * goal.ln()).exp()
    };
    Some((line(&|p| p.2.ln()), line(&|p| p.3.ln())))
}

/// The loosest point from which on every tighter one has error ≤ goal.
fn threshold_at(pts: &[Pt], goal: f64) -> Option<Pt> {
    let mut chosen = None;
    for p in pts {
        if p.1 > goal {
            chosen = None;
        } else if chosen.is_none() {
            chosen = Some(*p);
        }
    }
    chosen
}

fn us(sec: f64) -> String {
    let u = sec * 1e6;
    if u < 1000.0 {
        format!("{u:.1}")
    } else {
        let w = format!("{u:.0}");
        let mut out = String::new();
        for (i, ch) in w.chars().enumerate() {
            if i > 0 && (w.len() - i) % 3 == 0 {
                out.push(' ');
            }
            out.push(ch);
        }
        out
    }
}

fn rtol_text(r: f64) -> String {
    let t = format!("{r:.2e}");
    let (m, e) = t.split_once('e').unwrap();
    let m = m.trim_end_matches('0').trim_end_matches('.');
    format!("{m}e{e}")
}

/// The README row of `problem, goal` in the table that follows `heading`.
fn readme_row(md: &str, heading: &str, problem: &str, goal: &str) -> String {
    let start = md.find(heading).unwrap_or_else(|| panic!("{heading}"));
    md[start..]
        .lines()
        .find(|l| l.starts_with(&format!("| {problem}, {goal} |")))
        .unwrap()
        .to_string()
}

/// A solver's cell from its points: (seconds, text), or none.
type CellFn<'a> = dyn Fn(&str, &[Pt]) -> Option<(f64, String)> + 'a;

/// The row the README should show, built from the CSV with `cell` per solver family.
fn built_row(
    pts: &BTreeMap<(String, String), Vec<Pt>>,
    problem: &str,
    goal: f64,
    cell: &CellFn<'_>,
) -> (String, BTreeMap<&'static str, f64>) {
    let mut cells = Vec::new();
    let mut best = BTreeMap::new();
    for fam in ["saltation", "ode_solvers", "scipy"] {
        let mut v: Vec<(f64, String)> = pts
            .iter()
            .filter(|((p, sv), _)| p == problem && sv.starts_with(&format!("{fam} ")))
            .filter_map(|((_, sv), ps)| cell(&sv[fam.len() + 1..], ps))
            .collect();
        v.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
        if let Some(b) = v.first() {
            best.insert(fam, b.0);
        }
        cells.push(if v.is_empty() {
            "—".to_string()
        } else {
            v.into_iter().map(|c| c.1).collect::<Vec<_>>().join("; ")
        });
    }
    (
        format!("| {problem}, {} | {} |", rtol_text(goal), cells.join(" | ")),
        best,
    )
}

/// Done: each cell of the README's "Fitted" table recomputed from the CSV here, by the rule
/// `tools/peer_table.py`'s docstring states ("least-squares lines of ln(RHS evaluations) and
/// ln(seconds) against ln(error) through the solver's points within a decade of the goal (at
/// least five, with points on both sides of it), evaluated at the goal"), and the ratios the
/// README quotes. Expected: the README's rows and "1.25 ×", "1.34 ×", "204 ×", "180 ×". Seen:
/// equal, row for row.
#[test]
fn fitted_peer_cells_equal_an_independent_least_squares() {
    let pts = peer_points();
    let md = readme();
    let mut ratio = BTreeMap::new();
    for problem in ["hop", "flight"] {
        for goal in [1e-8, 1e-10] {
            let (row, best) = built_row(&pts, problem, goal, &|m, ps| {
                fit_at(ps, goal).map(|(n, t)| (t, format!("{m}: {n:.0}, {}", us(t))))
            });
            let want = readme_row(&md, "Fitted, cells", problem, &rtol_text(goal));
            assert_eq!(row, want);
            for fam in ["ode_solvers", "scipy"] {
                if let Some(b) = best.get(fam) {
                    ratio.insert((problem, rtol_text(goal), fam), b / best["saltation"]);
                }
            }
        }
    }
    let r = |p, g: &str, f| ratio[&(p, g.to_string(), f)];
    assert_eq!(format!("{:.2}", r("hop", "1e-8", "ode_solvers")), "1.25");
    assert_eq!(format!("{:.2}", r("hop", "1e-10", "ode_solvers")), "1.34");
    assert_eq!(format!("{:.0}", r("hop", "1e-8", "scipy")), "204");
    assert_eq!(format!("{:.0}", r("hop", "1e-10", "scipy")), "180");
    assert!(md.contains("**1.25 ×**") && md.contains("**1.34 ×**"));
    assert!(md.contains("**204 ×** at 1e-8") && md.contains("**180 ×** at 1e-10"));
}

/// Done: the README's "Threshold" table recomputed from the CSV by the docstring's rule ("the
/// point at the loosest tolerance of the ladder from which on every tighter one reaches the
/// goal"), and its ratios ("threshold: 165 × and 188 ×"). Seen: equal.
#[test]
fn threshold_peer_cells_follow_their_rule() {
    let pts = peer_points();
    let md = readme();
    let mut sc = Vec::new();
    for problem in ["hop", "flight"] {
        for goal in [1e-8, 1e-10] {
            let (row, best) = built_row(&pts, problem, goal, &|m, ps| {
                threshold_at(ps, goal)
                    .map(|p| (p.3, format!("{m} {}: {}, {}", rtol_text(p.0), p.2, us(p.3))))
            });
            let want = readme_row(&md, "Threshold, cells", problem, &rtol_text(goal));
            assert_eq!(row, want);
            if problem == "hop" {
                sc.push(format!("{:.0}", best["scipy"] / best["saltation"]));
            }
        }
    }
    assert_eq!(sc, ["165", "188"]);
    assert!(
        md.contains("threshold: 165 ×\n  and 188 ×") || md.contains("threshold: 165 × and 188 ×")
    );
}

/// Done: `bench-problem --problem hop --integrator dopri5 --rtol R --json` at the three rtols
/// the README names, error against the reference landing time docs/model.md §2 gives
/// (0.4555812097629946 s). Expected (README: "our dopri5 lands at 6.8e-9 at rtol 3e-6, at
/// 1.5e-7 at 2.5e-6 and at 3.6e-8 at 1.5e-6"). Seen: 6.85e-9, 1.51e-7, 3.62e-8.
#[test]
fn the_readmes_non_monotone_errors_are_bench_problems() {
    for (rtol, want) in [
        ("3e-6", "6.8e-9"),
        ("2.5e-6", "1.5e-7"),
        ("1.5e-6", "3.6e-8"),
    ] {
        let o = saltation(&[
            "bench-problem",
            "--problem",
            "hop",
            "--integrator",
            "dopri5",
            "--rtol",
            rtol,
            "--json",
        ]);
        ok(&o);
        let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let t = j["event_time"].as_f64().unwrap();
        let e = (t - 0.4555812097629946).abs() / 0.4555812097629946;
        assert_eq!(format!("{e:.1e}").replace("e-0", "e-"), want, "rtol {rtol}");
    }
}

/// Done: the README's "Run a scene" commands. Expected: "10 s of one grain of C-3 is 23 hops
/// (`saltation run scenes/C-3.toml` prints them)"; the template runs; `numbers --json` prints
/// the dimensionless numbers; `--seed -1` gets "--seed = -1: must be a whole number in [0,
/// 2^64)"; `--integrator bogus` "must be one of dopri5, …"; an unknown flag exit status 2.
/// Seen: so.
#[test]
fn the_readmes_run_commands() {
    let tmp = tempfile::tempdir().unwrap();
    let c3 = tmp.path().join("c3");
    let o = saltation(&["run", s(&root().join("scenes/C-3.toml")), "--out", s(&c3)]);
    ok(&o);
    assert!(stderr(&o).contains("1 grain, 23 hops"), "{}", stderr(&o));
    assert_eq!(rows(&c3.join("hops.csv")).len(), 23);
    assert_eq!(names(&c3), ["hops.csv", "summary.json"]);
    let tpl = saltation(&["scene", "--template"]);
    ok(&tpl);
    let my = write(
        tmp.path(),
        "my.toml",
        &String::from_utf8(tpl.stdout).unwrap(),
    );
    ok(&saltation(&[
        "run",
        s(&my),
        "--out",
        s(&tmp.path().join("my")),
    ]));
    let n = saltation(&[
        "numbers",
        "--diameter",
        "0.006",
        "--density",
        "1080",
        "--flume-width",
        "0.30",
        "--depth",
        "0.05",
        "--slope",
        "0.005",
        "--json",
    ]);
    ok(&n);
    let j: serde_json::Value = serde_json::from_slice(&n.stdout).unwrap();
    for k in [
        "d_star",
        "t_star",
        "theta",
        "settling_velocity",
        "critical_shear_velocity",
    ] {
        assert!(j[k].as_f64().unwrap().is_finite(), "{k}");
    }
    // u* = sqrt(g R_h S0), R_h = B H / (B + 2H)
    let rh = 0.30 * 0.05 / (0.30 + 2.0 * 0.05);
    assert!((j["shear_velocity"].as_f64().unwrap() - (9.81 * rh * 0.005f64).sqrt()).abs() < 1e-12);
    let e = refused(&saltation(&[
        "run",
        s(&my),
        "--seed",
        "-1",
        "--out",
        s(&tmp.path().join("x")),
    ]));
    assert!(
        e.contains("--seed = -1: must be a whole number in [0, 2^64)"),
        "{e}"
    );
    let e = refused(&saltation(&[
        "bench-problem",
        "--problem",
        "hop",
        "--integrator",
        "bogus",
    ]));
    assert!(e.contains("must be one of dopri5, "), "{e}");
    let o = saltation(&["run", s(&my), "--bogus"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!tmp.path().join("x").exists());
}

/// Done: `saltation accuracy --out DIR` (README: "8–18 s on the 2-core machine"; "Every number
/// in this section is from those committed files"). Expected: its `work_precision.csv` equals
/// the committed `figures/accuracy/work_precision.csv` in every column but the timing
/// (`seconds`). Seen: all 110 rows, errors and RHS counts to the last digit.
#[test]
fn accuracy_reproduces_the_committed_work_and_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("acc");
    ok(&saltation(&["accuracy", "--out", s(&out)]));
    let a = rows(&out.join("work_precision.csv"));
    let b = rows(&root().join("figures/accuracy/work_precision.csv"));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        for k in [
            "case",
            "integrator",
            "setting",
            "error",
            "error_2",
            "error_3",
            "rhs_evals",
        ] {
            assert_eq!(
                x[k],
                y[k],
                "{k} of {:?}",
                (&y["case"], &y["integrator"], &y["setting"])
            );
        }
    }
}

/// Done: README "Sweeps"' two commands. Expected: "2 sizes × 3 T* × 4 seeds = 24 runs"; merge
/// with two `--fit`s writes fits.json with both over the 6 points. Seen: so.
#[test]
fn the_readmes_sweep_commands() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("t-star");
    let o = saltation(&[
        "sweep",
        s(&root().join("scenes/sweeps/t-star.toml")),
        "--out",
        s(&out),
    ]);
    ok(&o);
    assert!(stderr(&o).contains("24 runs"), "{}", stderr(&o));
    ok(&saltation(&[
        "merge",
        s(&out),
        "--fit",
        "stats.sh_over_d.mean",
        "--fit",
        "stats.sv_over_ustar.mean",
    ]));
    assert_eq!(rows(&out.join("runs.csv")).len(), 24);
    assert_eq!(rows(&out.join("points.csv")).len(), 6);
    let fits = common::cli::json(&out.join("fits.json"));
    let fits = fits["fits"].as_array().unwrap();
    assert_eq!(fits.len(), 2);
    for x in fits {
        assert_eq!(x["fit"]["n"], 6);
        assert_eq!(x["points_used"], 6);
    }
}

// ------------------------------------------------------------------------------------------
// 2. beta_gt_1_fraction = null
// ------------------------------------------------------------------------------------------

const ONE_COLLIDING: &str = "duration = 0.5\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n\
    [grains]\ndiameter = 0.006\ndensity = 1080.0\ncount = 1\n[collision]\nmodel = \"paper\"\n";

/// Done: one grain with `collision.model = "paper"`, and the paper's 30-grain scene for 1 s.
/// Expected (README: "`beta_gt_1_fraction`, the share of collisions with β > 1, is `null`
/// when no collision was resolved"): `null` with no rows in collisions.csv; the share of rows
/// with β > 1 otherwise. Seen: so.
#[test]
fn beta_fraction_is_null_without_collisions_and_the_share_otherwise() {
    let tmp = tempfile::tempdir().unwrap();
    let one = write(tmp.path(), "one.toml", ONE_COLLIDING);
    let o1 = tmp.path().join("o1");
    ok(&saltation(&["run", s(&one), "--out", s(&o1)]));
    let c = &summary(&o1)["collisions"];
    assert_eq!(c["count"], 0);
    assert!(c["beta_gt_1_fraction"].is_null(), "{c}");
    assert!(rows(&o1.join("collisions.csv")).is_empty());
    let text = std::fs::read_to_string(root().join("scenes/paper-multi.toml"))
        .unwrap()
        .replace("duration = 10.0", "duration = 1.0");
    let pm = write(tmp.path(), "pm.toml", &text);
    let o2 = tmp.path().join("o2");
    ok(&saltation(&["run", s(&pm), "--out", s(&o2)]));
    let c = &summary(&o2)["collisions"];
    let r = rows(&o2.join("collisions.csv"));
    assert!(!r.is_empty());
    assert_eq!(c["count"], r.len());
    let share = r.iter().filter(|x| f(x, "beta") > 1.0).count() as f64 / r.len() as f64;
    assert_eq!(c["beta_gt_1_fraction"].as_f64().unwrap(), share);
}

/// Done: a sweep of the 30-grain scene (3 and 6 grains, 0.12 and 0.3 s, β uncapped, seeds
/// 1–8; only 3 runs of the last point resolve collisions), then `merge`. Expected (README:
/// "`merge` leaves such runs out of its mean"; "`.n`: ... can be below `ok`"): runs.csv's cell
/// empty for the null runs; points.csv's mean over the runs that have it and `.n` their
/// number. Seen: so (0.1667 over 3 runs at the last point, empty with `.n` 0 elsewhere).
#[test]
fn merge_leaves_null_fraction_runs_out_of_its_mean() {
    let tmp = tempfile::tempdir().unwrap();
    let sw = write(
        tmp.path(),
        "sw.toml",
        &format!(
            "base = \"{}\"\nseeds = 8\n[axes]\nduration = [0.12, 0.3]\n\"grains.count\" = [3, 6]\n\
             \"collision.beta_max\" = [inf]\n",
            s(&root().join("scenes/paper-multi.toml"))
        ),
    );
    let out = tmp.path().join("out");
    ok(&saltation(&["sweep", s(&sw), "--out", s(&out)]));
    ok(&saltation(&["merge", s(&out)]));
    let runs = rows(&out.join("runs.csv"));
    let key = "collisions.beta_gt_1_fraction";
    let mut some_null_some_not = false;
    for p in rows(&out.join("points.csv")) {
        let mine: Vec<&Row> = runs.iter().filter(|r| r["point"] == p["point"]).collect();
        for r in &mine {
            assert_eq!(r[key].is_empty(), r["collisions.count"] == "0", "{r:?}");
        }
        let v: Vec<f64> = mine
            .iter()
            .filter(|r| !r[key].is_empty())
            .map(|r| f(r, key))
            .collect();
        assert_eq!(p[&format!("{key}.n")], v.len().to_string());
        if v.is_empty() {
            assert_eq!(p[key], "");
        } else {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            assert!((f(&p, key) - m).abs() < 1e-15, "{} vs {m}", p[key]);
            some_null_some_not |= v.len() < mine.len();
        }
    }
    assert!(
        some_null_some_not,
        "the design must mix null and non-null runs in a point"
    );
}

/// Done: a sweep of one grain with `collision.model = "paper"` (so `collisions.*` are columns
/// of runs.csv, and `beta_gt_1_fraction` is `null` in every run) over 2 sizes × 2 T* × 4 seeds;
/// `merge DIR --check SWEEP --fit collisions.beta_gt_1_fraction` before, `merge DIR --fit …`
/// after. Expected (README, Slurm: the check tests "each `--fit` against the statistics the
/// sweep's runs will have and the points' D* and T* against what a fit needs ... before
/// queueing anything"): the check and the merge agree (both refuse, or both go through).
/// Seen: the check says "ok: merge options for sw.toml (1 fits, 2000 resamples)"; the merge
/// after the sweep refuses "a power-law fit needs at least 4 points (3 coefficients + 1), got
/// 0" and writes neither runs.csv nor points.csv.
#[test]
fn merge_check_and_merge_agree_on_a_fit_of_an_always_null_statistic() {
    let tmp = tempfile::tempdir().unwrap();
    let one = write(tmp.path(), "one.toml", ONE_COLLIDING);
    let sw = write(
        tmp.path(),
        "sw.toml",
        &format!(
            "base = \"{}\"\nseeds = 4\n[axes]\n\"grains.diameter\" = [0.004, 0.006]\nt_star = [2, 8]\n",
            s(&one)
        ),
    );
    let out = tmp.path().join("out");
    let fit = "collisions.beta_gt_1_fraction";
    let check = saltation(&["merge", s(&out), "--check", s(&sw), "--fit", fit]);
    ok(&saltation(&["sweep", s(&sw), "--out", s(&out)]));
    let merged = saltation(&["merge", s(&out), "--fit", fit]);
    assert_eq!(
        check.status.success(),
        merged.status.success(),
        "check: {} merge: {}",
        stderr(&check),
        stderr(&merged)
    );
}

/// Done: `reproduce --quick --out DIR`. Expected (README, the same line; commit f5e906a: "only
/// the single-grain runs' beta_gt_1_fraction (now null)"): every single-grain run's
/// `beta_gt_1_fraction` `null` in report.json, every multi run's a share in (0, 1); the
/// report.md mentions no `null`/`NaN`. Seen: so.
#[test]
fn reproduce_quick_says_null_for_the_single_grain_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("rq");
    ok(&saltation(&["reproduce", "--quick", "--out", s(&out)]));
    let rep = common::cli::json(&out.join("report.json"));
    let runs = rep["runs"].as_array().unwrap();
    assert!(!runs.is_empty());
    for r in runs {
        assert!(
            r["single"]["beta_gt_1_fraction"].is_null(),
            "{}",
            r["label"]
        );
        assert_eq!(r["single"]["collisions"], 0);
        let m = r["multi"]["beta_gt_1_fraction"].as_f64().unwrap();
        assert!(m > 0.0 && m < 1.0, "{m}");
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(!md.contains("null") && !md.contains("NaN"));
}

// ------------------------------------------------------------------------------------------
// 3. The quoted echo of a misspelt choice
// ------------------------------------------------------------------------------------------

/// Every enumerated key of `scene --template` and docs/model.md, with its allowed list, and
/// the keys it needs beside it.
const CHOICES: &[(&str, &str, &str, &str)] = &[
    (
        "forces",
        "drag",
        "clift_gauvin, schiller_naumann, constant",
        "",
    ),
    ("forces", "lift", "wiberg_smith, saffman, none", ""),
    ("flow", "roughness", "rough, van_rijn, fitted, given", ""),
    ("flow", "surface", "reflecting, absent", ""),
    ("bed", "model", "stochastic, geometric", ""),
    ("bed", "on_stop", "relaunch, rest", ""),
    ("collision", "model", "none, paper, geometric", ""),
    (
        "collision",
        "beta",
        "lognormal, constant",
        "model = \"paper\"\n",
    ),
    (
        "collision",
        "angle",
        "sin2_cdf, sin2_density, uniform",
        "model = \"paper\"\n",
    ),
    (
        "collision",
        "contact",
        "located, fixed_step",
        "model = \"paper\"\n",
    ),
    (
        "collision",
        "exclusion",
        "until_separated, none",
        "model = \"paper\"\n",
    ),
    (
        "integrator",
        "method",
        "dopri5, dop853, rodas, auto, rk4, verlet",
        "",
    ),
    (
        "integrator",
        "implicit",
        "fixed_point, newton",
        "method = \"verlet\"\n",
    ),
    ("grains.release", "schedule", "uniform, paper, list", ""),
];

fn choice_scene(sec: &str, key: &str, extra: &str, toml_value: &str) -> String {
    let flow = "[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n";
    if sec == "flow" {
        format!("duration = 0.1\n{flow}{key} = {toml_value}\n")
    } else {
        format!("duration = 0.1\n{flow}[{sec}]\n{extra}{key} = {toml_value}\n")
    }
}

/// (TOML as written, the echo expected: Rust's `{:?}` of the decoded string, or its clipped
/// form for the long one).
fn odd_values() -> Vec<(String, String)> {
    let long = "x".repeat(500);
    vec![
        ("\"papr\"".into(), "\"papr\"".into()),
        ("'papr'".into(), "\"papr\"".into()),
        ("\"\"".into(), "\"\"".into()),
        ("\"a\\\"b\"".into(), "\"a\\\"b\"".into()),
        ("'a\\b'".into(), "\"a\\\\b\"".into()),
        ("\"a\\nb\"".into(), "\"a\\nb\"".into()),
        ("\"\"\"pa\npr\"\"\"".into(), "\"pa\\npr\"".into()),
        ("\"\\t\"".into(), "\"\\t\"".into()),
        ("\"h\\u00e9llo\u{2192}\"".into(), "\"héllo→\"".into()),
        ("\"PAPER\"".into(), "\"PAPER\"".into()),
        (format!("\"{long}\""), format!("\"{}…", "x".repeat(78))),
    ]
}

fn check_choice_refusals(keys: &[(&str, &str, &str, &str)]) {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let mut bad = Vec::new();
    for (sec, key, allowed, extra) in keys {
        let field = format!("{sec}.{key}");
        for (toml, echo) in odd_values() {
            let p = write(tmp.path(), "e.toml", &choice_scene(sec, key, extra, &toml));
            let e = refused(&saltation(&["run", s(&p), "--out", s(&out)]));
            assert!(!out.exists());
            let line = e.trim_end();
            let want_start = format!("scene field `{field}` = ");
            let want_end = format!(": must be one of {allowed}");
            let at = line.find(&want_start).map(|i| i + want_start.len());
            let got_echo = at.and_then(|i| line[i..].strip_suffix(&want_end));
            let long = toml.len() > 400;
            let good = match got_echo {
                Some(g) if long => {
                    g.starts_with(&format!("\"{}", "x".repeat(40)))
                        && g.ends_with('…')
                        && g.chars().count() < 100
                }
                Some(g) => g == echo,
                None => false,
            };
            if !good || line.chars().count() > 250 {
                bad.push(format!(
                    "{field} = {toml:.40}: {line:.300} ({} chars)",
                    line.chars().count()
                ));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "{} refusals not in the common form:\n{}",
        bad.len(),
        bad.join("\n")
    );
}

/// Done: each of twelve choice keys set to eleven odd strings (misspelt, literal 'papr',
/// empty, with a quote, a backslash, an escaped and a real newline, a tab, non-ASCII written
/// as an escape, upper case, 500 characters). Expected (commit 0dbe4ea: "Every 'must be one
/// of' refusal of a string value now echoes it through Quoted: Debug-escaped, and a value past
/// the echo limit keeps its opening quote and ends in …"; README: "one line naming the field,
/// its value and what is allowed"): ``scene field `K` = "<escaped>": must be one of …``, one
/// line, ≤ 250 characters, exit 1, nothing written. Seen: so.
#[test]
fn choice_keys_echo_the_value_quoted_and_escaped() {
    let keys: Vec<_> = CHOICES.iter().copied().filter(|c| c.0 != "bed").collect();
    assert_eq!(keys.len(), 12);
    check_choice_refusals(&keys);
}

/// Done: `bed.model` and `bed.on_stop` with the same eleven strings. Expected: the same form
/// as the other twelve keys (above). Seen: the file's raw text (`'papr'`, `"""pa pr"""` with
/// the newline as a space, `"h\u00e9llo→"`), followed by the deserialiser's "(unknown variant
/// `papr`, expected `relaunch` or `rest`)", which repeats the value unclipped (537 characters
/// for the 500-character value).
#[test]
fn bed_choice_keys_echo_the_value_as_the_others_do() {
    let keys: Vec<_> = CHOICES.iter().copied().filter(|c| c.0 == "bed").collect();
    check_choice_refusals(&keys);
}

/// Done: `sweep FILE --check` with an axis `"collision.model" = ["pa\npr"]`. Expected (trial
/// 16's fix: "labels quote strings"; the label shows the value the point sets): the label's
/// value as the field's echo, `"pa\npr"`. Seen: ``sweep point 0 (collision.model = """ pa
/// pr"""): scene field `collision.model` = "pa\npr": …``.
#[test]
fn a_sweep_label_shows_a_string_with_a_newline_as_given() {
    let tmp = tempfile::tempdir().unwrap();
    let sw = write(
        tmp.path(),
        "sw.toml",
        &format!(
            "base = \"{}\"\nseeds = 1\n[axes]\n\"collision.model\" = [\"pa\\npr\"]\n",
            s(&root().join("scenes/C-3.toml"))
        ),
    );
    let e = refused(&saltation(&["sweep", s(&sw), "--check"]));
    assert!(
        e.contains("sweep point 0 (collision.model = \"pa\\npr\"): scene field `collision.model` = \"pa\\npr\""),
        "{e}"
    );
}

/// Done: `bed.model = 3`, `bed.on_stop = true` against `collision.model = 3`. Expected (the
/// other choice keys: "must be one of none, paper, geometric (got an integer)"). Seen: "must
/// be one of stochastic, geometric (wanted string or table)": a table is not allowed either.
#[test]
fn bed_choice_keys_of_a_wrong_type_say_what_they_got() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let mut seen = Vec::new();
    for (sec, body, want) in [
        (
            "collision",
            "model = 3",
            "must be one of none, paper, geometric (got an integer)",
        ),
        (
            "bed",
            "model = 3",
            "must be one of stochastic, geometric (got an integer)",
        ),
        (
            "bed",
            "on_stop = true",
            "must be one of relaunch, rest (got a boolean)",
        ),
    ] {
        let text = format!(
            "duration = 0.1\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n[{sec}]\n{body}\n"
        );
        let p = write(tmp.path(), "t.toml", &text);
        let e = refused(&saltation(&["run", s(&p), "--out", s(&out)]));
        if !e.trim_end().ends_with(want) {
            seen.push(e);
        }
    }
    assert!(seen.is_empty(), "{}", seen.join(""));
}

/// Done: `synth-collisions --from-run DIR` of two runs with `collision.model = "paper"` that
/// resolved no collision: one grain (its DIR holds a header-only collisions.csv) and the
/// 30-grain scene cut to 3 grains × 0.12 s. Expected (README: "`synth-collisions --from-run
/// DIR` films a simulated run's collisions"; trial 13: "films of a run without collisions say
/// why"): a refusal that says the run resolved no collision. Seen: "the run's scene has a
/// single grain: it wrote no collisions.csv to film" (it wrote one) and "no collision of two
/// equal grains to film (0 rows, 0 of unequal masses); run a scene with `[collision] model =
/// "paper"` and one grain size" (the scene has both).
#[test]
fn films_of_a_colliding_run_with_no_collision_say_so() {
    let tmp = tempfile::tempdir().unwrap();
    let one = write(tmp.path(), "one.toml", ONE_COLLIDING);
    let o1 = tmp.path().join("o1");
    ok(&saltation(&["run", s(&one), "--out", s(&o1)]));
    assert!(o1.join("collisions.csv").is_file());
    let text = std::fs::read_to_string(root().join("scenes/paper-multi.toml"))
        .unwrap()
        .replace("duration = 10.0", "duration = 0.12")
        .replace("count = 30", "count = 3");
    let three = write(tmp.path(), "three.toml", &text);
    let o3 = tmp.path().join("o3");
    ok(&saltation(&["run", s(&three), "--out", s(&o3)]));
    assert_eq!(summary(&o3)["collisions"]["count"], 0);
    let mut seen = Vec::new();
    for o in [&o1, &o3] {
        let e = refused(&saltation(&["synth-collisions", "--from-run", s(o)]));
        if e.contains("wrote no collisions.csv")
            || e.contains("run a scene with `[collision] model = \"paper\"`")
        {
            seen.push(e);
        }
    }
    assert!(seen.is_empty(), "{}", seen.join(""));
}

/// Done: a 2 cm grain released 2 D above the crests in 6 cm of water (`height = 2.0`, and the
/// paper schedule's `heights = [0.5, 2.0, 3.5]`). Expected (README: "one line naming the field,
/// its value and what is allowed"; the allowed bound in the digits the scene would write,
/// (0.06 − 0.004 − 0.02)/0.02 = 1.8). Seen: "height < 1.7999999999999998 (in D = 0.02 m)".
/// Fixed the same day by adding the rounded reading beside the exact edge, which trial 12
/// asked for (the bound itself refused, the next double below it accepted): "height <
/// 1.7999999999999998 (about 1.8; in D = 0.02 m)".
#[test]
fn the_release_height_bound_is_printed_cleanly() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    for rel in [
        "height = 2.0\n",
        "schedule = \"paper\"\nheights = [0.5, 2.0, 3.5]\n",
    ] {
        let count = if rel.contains("paper") { 3 } else { 1 };
        let p = write(
            tmp.path(),
            "rh.toml",
            &format!(
                "duration = 0.1\n[flow]\nshear_velocity = 0.1\ndepth = 0.06\n[grains]\n\
                 diameter = 0.02\ndensity = 2650.0\ncount = {count}\n[grains.release]\n{rel}"
            ),
        );
        let e = refused(&saltation(&["run", s(&p), "--out", s(&out)]));
        assert!(e.contains("must be below the water surface"), "{e}");
        assert!(
            e.contains("height < 1.7999999999999998 (about 1.8; in D = 0.02 m)"),
            "{e}"
        );
    }
}

// ------------------------------------------------------------------------------------------
// 4. Permissions of a replaced directory; the below-threshold note
// ------------------------------------------------------------------------------------------

/// Done: `run … --out od` into an existing empty directory and again over its own set, with
/// od at modes 750, 700, 2750 and 555. Expected (commit 82df249: "A replaced output directory
/// keeps its permissions"; README: "`DIR` then holds exactly this run's files"): the mode kept,
/// the files there, nothing else beside od. Seen: so.
#[test]
fn a_replaced_output_directory_keeps_its_mode_and_leaves_nothing_beside() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = tempfile::tempdir().unwrap();
    let one = write(tmp.path(), "one.toml", ONE_COLLIDING);
    for mode in [0o750, 0o700, 0o2750, 0o555] {
        let par = tmp.path().join(format!("p{mode:o}"));
        std::fs::create_dir(&par).unwrap();
        let od = par.join("od");
        std::fs::create_dir(&od).unwrap();
        std::fs::set_permissions(&od, std::fs::Permissions::from_mode(mode)).unwrap();
        for _ in 0..2 {
            ok(&saltation(&["run", s(&one), "--out", s(&od)]));
            let m = std::fs::metadata(&od).unwrap().permissions().mode() & 0o7777;
            assert_eq!(m, mode, "mode {mode:o} became {m:o}");
            assert_eq!(names(&od), ["collisions.csv", "hops.csv", "summary.json"]);
            assert_eq!(names(&par), ["od"]);
        }
        std::fs::set_permissions(&od, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
}

/// Done: an output directory given another group than the user's own (`chgrp users od`, as
/// on a shared project directory) and mode 750, then `run … --out od`. Expected (commit
/// 82df249: "A replaced output directory keeps its permissions"; the brief's reading: `chmod
/// 750 out` stays 750, for the same people): the group kept with the mode, so the group's
/// members can still read it. Seen: mode 750 kept, group replaced by the user's primary group
/// (users → root here; users → nogroup for `nobody` with `users` as a supplementary group):
/// the group that could read the results no longer can. Skipped where the user cannot chgrp.
#[test]
fn a_replaced_output_directory_keeps_its_group() {
    use std::os::unix::fs::MetadataExt;
    let tmp = tempfile::tempdir().unwrap();
    let one = write(tmp.path(), "one.toml", ONE_COLLIDING);
    let od = tmp.path().join("od");
    std::fs::create_dir(&od).unwrap();
    let mine = std::fs::metadata(&od).unwrap().gid();
    let other = [100u32, 1, 2, 4, 10, 1000]
        .into_iter()
        .find(|&g| g != mine && std::os::unix::fs::chown(&od, None, Some(g)).is_ok());
    let Some(g) = other else {
        eprintln!("cannot give od another group: skipped");
        return;
    };
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&od, std::fs::Permissions::from_mode(0o750)).unwrap();
    ok(&saltation(&["run", s(&one), "--out", s(&od)]));
    let m = std::fs::metadata(&od).unwrap();
    assert_eq!(m.permissions().mode() & 0o7777, 0o750);
    assert_eq!(m.gid(), g, "group {g} became {}", m.gid());
}

/// Done: as user `nobody` (setpriv; skipped unless run as root with setpriv), `run … --out
/// P/od` where `od` is an empty directory `nobody` owns and may write, inside a parent `P` it
/// may not (as `/scratch/$USER` under a root-owned `/scratch`). Expected (README: "`DIR` may
/// be missing, empty, or hold only the files the command writes"; no word of its parent): the
/// run writes its set into od. Seen: "cannot prepare output directory P/od: cannot create a
/// directory in P: Permission denied (os error 13)", exit 1: the staging directory must go
/// beside od.
#[test]
fn an_empty_writable_out_in_a_read_only_parent_is_used() {
    use std::os::unix::fs::PermissionsExt;
    let is_root = Command::new("id")
        .arg("-u")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
        .unwrap_or(false);
    if !is_root || Command::new("setpriv").arg("--version").output().is_err() {
        eprintln!("needs root and setpriv: skipped");
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    std::fs::set_permissions(tmp.path(), std::fs::Permissions::from_mode(0o755)).unwrap();
    let one = write(tmp.path(), "one.toml", ONE_COLLIDING);
    let par = tmp.path().join("P");
    std::fs::create_dir(&par).unwrap();
    let od = par.join("od");
    std::fs::create_dir(&od).unwrap();
    std::os::unix::fs::chown(&od, Some(65534), None).unwrap();
    let o = Command::new("setpriv")
        .args(["--reuid=65534", "--regid=65534", "--clear-groups"])
        .arg(env!("CARGO_BIN_EXE_saltation"))
        .args(["run", s(&one), "--out", s(&od)])
        .output()
        .unwrap();
    ok(&o);
    assert_eq!(names(&od), ["collisions.csv", "hops.csv", "summary.json"]);
    // Fixed the same day (the set is staged inside od and replaces its files one by one).
    // Again over the set, with a stale file of the command's that this run does not write:
    // the new set alone, nothing hidden left, the same bytes as a run into a fresh directory.
    std::fs::write(od.join("trajectories.csv"), "stale\n").unwrap();
    let first = std::fs::read(od.join("hops.csv")).unwrap();
    let o = Command::new("setpriv")
        .args(["--reuid=65534", "--regid=65534", "--clear-groups"])
        .arg(env!("CARGO_BIN_EXE_saltation"))
        .args(["run", s(&one), "--out", s(&od)])
        .output()
        .unwrap();
    ok(&o);
    assert_eq!(names(&od), ["collisions.csv", "hops.csv", "summary.json"]);
    assert_eq!(std::fs::read(od.join("hops.csv")).unwrap(), first);
    assert_eq!(names(&par), ["od"]);
}

/// Done: flows below the threshold, u* = 1e-7, 1.234567e-7 m/s and 0.001 m/s with u*c =
/// 0.0012345678. Expected (commit db9f206: "the note now uses scene::sig, so 0.01 reads 0.01
/// and 1e-7 reads 1e-7"; README: "A flow below the grain's threshold ... runs, with a note on
/// standard error"): `u* = 1e-7 m/s`, `u* = 1.235e-7 m/s`, `u*c = 0.001235 m/s`, a run that
/// ends. Seen: so.
#[test]
fn the_below_threshold_note_prints_four_significant_digits() {
    let tmp = tempfile::tempdir().unwrap();
    for (us, ucrit, want) in [
        ("1e-7", "", "u* = 1e-7 m/s is below"),
        ("1.234567e-7", "", "u* = 1.235e-7 m/s is below"),
        (
            "0.001",
            "critical_shear_velocity = 0.0012345678\n",
            "u*c = 0.001235 m/s",
        ),
    ] {
        let p = write(
            tmp.path(),
            "lo.toml",
            &format!("duration = 0.05\n[flow]\nshear_velocity = {us}\n{ucrit}depth = 0.05\n"),
        );
        let o = saltation(&["run", s(&p), "--out", s(&tmp.path().join("lo"))]);
        ok(&o);
        let e = stderr(&o);
        assert!(e.contains(want), "{e}");
        assert!(e.lines().next().unwrap().starts_with("saltation: note: "));
    }
}

/// Done: u* = 0.014 m/s on the default grain (u*c = 0.0140014 m/s from van Rijn's curve),
/// and u* = 0.0168 with a given u*c = 0.01680004. Expected (commit db9f206: the note prints
/// speeds to 4 significant digits; README: "A flow below the grain's threshold of motion (u* <
/// u*c, T* < 0) runs, with a note"): a note whose numbers show u* < u*c and T* < 0. Seen: "u* =
/// 0.014 m/s is below the grain's critical shear velocity u*c = 0.014 m/s (T* = -0.00, …)" and
/// "u* = 0.0168 m/s is below … u*c = 0.0168 m/s (T* = -0.00, scene)": equal speeds, a zero T*.
#[test]
fn the_note_just_below_the_threshold_shows_the_difference() {
    let tmp = tempfile::tempdir().unwrap();
    let mut seen = Vec::new();
    for flow in [
        "shear_velocity = 0.014\n",
        "shear_velocity = 0.0168\ncritical_shear_velocity = 0.01680004\n",
    ] {
        let p = write(
            tmp.path(),
            "eq.toml",
            &format!("duration = 0.05\n[flow]\n{flow}depth = 0.05\n"),
        );
        let o = saltation(&["run", s(&p), "--out", s(&tmp.path().join("o"))]);
        ok(&o);
        let note = stderr(&o).lines().next().unwrap().to_string();
        assert!(note.starts_with("saltation: note: u* = "), "{note}");
        let num = |after: &str| -> String {
            let i = note.find(after).unwrap() + after.len();
            note[i..]
                .split(' ')
                .next()
                .unwrap()
                .trim_end_matches(',')
                .to_string()
        };
        let (us, uc, ts) = (num("u* = "), num("u*c = "), num("T* = "));
        if us == uc || ts == "-0.00" {
            seen.push(note);
        }
    }
    assert!(seen.is_empty(), "{}", seen.join("\n"));
}

/// Done: two listed grains in u* = 0.02 m/s, a 6 mm grain of s = 1.08 (u*c 0.014 m/s: moves)
/// and a 12.3 mm grain of s = 2.65 (u*c 0.1048 m/s: below). Expected (README: the note "judges
/// each grain by its own size"; commit db9f206: 4 significant digits): the one grain's u*c,
/// 0.1048 m/s. Seen: "below the critical shear velocity of 1 of the 2 grains (their u*c
/// 0.1048–0.1048 m/s, each grain's own)": a range of one value.
#[test]
fn the_note_for_one_grain_below_prints_its_value_not_a_range() {
    let tmp = tempfile::tempdir().unwrap();
    let p = write(
        tmp.path(),
        "mix.toml",
        "duration = 0.05\n[flow]\nshear_velocity = 0.02\ndepth = 0.05\n[grains]\ndiameter = 0.006\n\
         density = 1080.0\n[grains.release]\nschedule = \"list\"\n[[grains.release.grain]]\nt = 0.0\n\
         x = 0.0\nheight = 0.5\n[[grains.release.grain]]\nt = 0.0\nx = 0.1\nheight = 0.5\n\
         diameter = 0.0123456\ndensity = 2650.0\n",
    );
    let o = saltation(&["run", s(&p), "--out", s(&tmp.path().join("o"))]);
    ok(&o);
    let e = stderr(&o);
    assert!(e.contains("1 of the 2 grains"), "{e}");
    assert!(
        e.contains("0.1048 m/s") && !e.contains("0.1048–0.1048"),
        "{e}"
    );
}

// ------------------------------------------------------------------------------------------
// 5. Random valid scenes over the documented ranges, with collisions
// ------------------------------------------------------------------------------------------

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }
    fn pick<'a, T>(&mut self, v: &'a [T]) -> &'a T {
        &v[(self.next() % v.len() as u64) as usize]
    }
}

fn critical_ustar(d: f64, rho: f64) -> f64 {
    let o = saltation(&[
        "numbers",
        "--diameter",
        &d.to_string(),
        "--density",
        &rho.to_string(),
        "--shear-velocity",
        "0.01",
        "--json",
    ]);
    ok(&o);
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    j["critical_shear_velocity"].as_f64().unwrap()
}

/// A random scene over the template's and docs/model.md's ranges: (text, D, rtol or None, with
/// collisions).
fn random_scene(r: &mut Lcg) -> (String, f64, Option<f64>, bool) {
    let d = *r.pick(&[2e-5, 1e-4, 5e-4, 0.002, 0.006, 0.02, 0.05, 0.2]);
    let sg = *r.pick(&[1.01, 1.08, 1.5, 2.65, 8.0, 20.0]);
    let t_star = *r.pick(&[-0.5, 0.05, 0.5, 2.0, 8.0, 30.0, 100.0]);
    let n = *r.pick(&[1usize, 2, 5, 12, 40]);
    let model = *r.pick(&["paper", "geometric", "paper", "none"]);
    let method = *r.pick(&["dopri5", "dop853", "rodas", "auto", "rk4", "verlet"]);
    let sched = *r.pick(&["uniform", "paper", "list"]);
    let ustar = (critical_ustar(d, sg * 1000.0) * (1.0f64 + t_star).sqrt()).clamp(1e-7, 10.0);
    let depth = (*r.pick(&[20.0 * d, 0.05, 1.0])).max(4.0 * d);
    let mut t = format!(
        "seed = {}\nduration = {}\n[flow]\nshear_velocity = {ustar}\ndepth = {depth}\n\
         surface = \"{}\"\n[grains]\ndiameter = {d}\ndensity = {}\n",
        r.next(),
        r.pick(&[0.05, 0.2, 0.4]),
        r.pick(&["reflecting", "absent"]),
        sg * 1000.0
    );
    match sched {
        "uniform" => {
            t += &format!(
            "count = {n}\n[grains.release]\nschedule = \"uniform\"\nheight = {}\ninterval = {}\n\
                 w = {}\n",
            r.pick(&[0.0, 0.5, 3.0]),
            if model == "none" {
                *r.pick(&[0.0, 0.01])
            } else {
                *r.pick(&[0.05, 0.2])
            },
            r.pick(&[0.0, -0.05, 0.1])
        )
        }
        "paper" => {
            t += &format!(
                "count = {}\n[grains.release]\nschedule = \"paper\"\nheights = [0.5, 2.0, 3.5]\n\
                 interval = 0.02\njitter = {}\n",
                3 * (n / 3).max(1),
                r.pick(&[0.0, 0.1])
            )
        }
        _ => {
            t += "[grains.release]\nschedule = \"list\"\n";
            for i in 0..n {
                // grazing: low, close, fast along the bed
                t += &format!(
                    "[[grains.release.grain]]\nt = {}\nx = {}\nheight = {}\nu = {}\nw = {}\n",
                    if r.next().is_multiple_of(2) {
                        0.0
                    } else {
                        0.001 * i as f64
                    },
                    i as f64 * 1.5 * d,
                    r.pick(&[0.0, 0.01, 0.5, 1.2]),
                    r.pick(&[0.0, 0.5, 2.0]),
                    r.pick(&[0.0, -0.01, 0.3])
                );
            }
        }
    }
    t += &format!(
        "[bed]\nmodel = \"{}\"\nrestitution = {}\nfriction = {}\non_stop = \"{}\"\n\
         [collision]\nmodel = \"{model}\"\n",
        r.pick(&["stochastic", "geometric"]),
        r.pick(&[0.0, 0.3, 0.65, 1.0]),
        r.pick(&[0.0, 0.1, 1.0]),
        r.pick(&["relaunch", "rest"])
    );
    if model != "none" {
        if r.next().is_multiple_of(2) {
            t += &format!("beta_max = {}\n", r.pick(&[1.0, 3.0, 0.5]));
        }
        if model == "paper" && r.next().is_multiple_of(3) {
            t += &format!(
                "angle = \"{}\"\n",
                r.pick(&["sin2_cdf", "sin2_density", "uniform"])
            );
        }
        if r.next().is_multiple_of(5) {
            t += "contact = \"fixed_step\"\ncheck_interval = 1e-3\n";
        }
    }
    t += &format!("[integrator]\nmethod = \"{method}\"\n");
    let rtol = if matches!(method, "rk4" | "verlet") {
        t += &format!("dt = {}\n", r.pick(&[1e-5, 1e-4]));
        None
    } else {
        let v = *r.pick(&[1e-3, 1e-6, 1e-9]);
        t += &format!("rtol = {v}\n");
        Some(v)
    };
    t += "[output]\ntrajectories = true\ndt_out = 1e-4\n";
    (t, d, rtol, model != "none")
}

/// One finished run's files against each other; returns the problems found.
fn check_run(out: &Path, d: f64, rtol: Option<f64>, collide: bool) -> Vec<String> {
    let mut p = Vec::new();
    let mut want = vec!["hops.csv", "summary.json", "trajectories.csv"];
    if collide {
        want.push("collisions.csv");
    }
    want.sort();
    if names(out) != want {
        return vec![format!("files {:?}", names(out))];
    }
    let sm = summary(out);
    let hops = rows(&out.join("hops.csv"));
    let traj = rows(&out.join("trajectories.csv"));
    let c = &sm["counters"];
    if c["hops"] != hops.len() {
        p.push(format!(
            "counters.hops {} vs {} rows",
            c["hops"],
            hops.len()
        ));
    }
    // README: the event counters "can exceed the sums over the rows by up to one hop per grain"
    let surf: u64 = hops
        .iter()
        .map(|h| h["surface_hits"].parse::<u64>().unwrap())
        .sum();
    let rel = hops.iter().filter(|h| h["relaunched"] == "true").count() as u64;
    if surf > c["surface_hits"].as_u64().unwrap() || rel > c["relaunches"].as_u64().unwrap() {
        p.push(format!(
            "surface hits {surf} / relaunches {rel} over the counters {c}"
        ));
    }
    let counted: Vec<&Row> = hops.iter().filter(|h| h["counted"] == "true").collect();
    if c["hops_counted"] != counted.len() || sm["stats"]["sh_over_d"]["n"] != counted.len() {
        p.push(format!(
            "hops_counted {} / n {} vs {}",
            c["hops_counted"],
            sm["stats"]["sh_over_d"]["n"],
            counted.len()
        ));
    }
    for h in &hops {
        // (not in a lasting contact either: trial 19, docs/model.md §5.2)
        let rule = counted_by_rule(h, &sm);
        if rule != (h["counted"] == "true") {
            p.push(format!("counted rule at {}/{}", h["particle"], h["hop"]));
        }
        let (t0, t1) = (f(h, "t_takeoff"), f(h, "t_impact"));
        if (f(h, "duration") - (t1 - t0)).abs() > 1e-12 * t1.max(1.0)
            || (f(h, "sl") - (f(h, "x_impact") - f(h, "x_takeoff"))).abs() > 1e-12
        {
            p.push(format!("duration/sl at {}/{}", h["particle"], h["hop"]));
        }
    }
    if !counted.is_empty() {
        let m = counted.iter().map(|h| f(h, "sh") / d).sum::<f64>() / counted.len() as f64;
        let got = sm["stats"]["sh_over_d"]["mean"].as_f64().unwrap();
        if (m - got).abs() > 1e-9 * m.abs() + 1e-12 {
            p.push(format!("mean SH/D {got} vs {m}"));
        }
    }
    if collide {
        let col = rows(&out.join("collisions.csv"));
        let cs = &sm["collisions"];
        if cs["count"] != col.len() {
            p.push(format!("collisions.count {} vs {}", cs["count"], col.len()));
        }
        let frac = &cs["beta_gt_1_fraction"];
        if col.is_empty() {
            if !frac.is_null() {
                p.push(format!("beta_gt_1_fraction {frac} with no collision"));
            }
        } else {
            let share = col.iter().filter(|r| f(r, "beta") > 1.0).count() as f64 / col.len() as f64;
            if frac.as_f64() != Some(share) {
                p.push(format!("beta_gt_1_fraction {frac} vs {share}"));
            }
        }
        for h in &hops {
            let (t0, t1) = (f(h, "t_takeoff"), f(h, "t_impact"));
            let mine = col
                .iter()
                .filter(|c| {
                    (c["a"] == h["particle"] || c["b"] == h["particle"])
                        && f(c, "t") >= t0
                        && f(c, "t") <= t1
                })
                .count();
            if h["pair_collisions"] != mine.to_string() {
                p.push(format!(
                    "pair_collisions {} vs {mine} rows at {}/{}",
                    h["pair_collisions"], h["particle"], h["hop"]
                ));
            }
        }
        let pairs: u64 = hops
            .iter()
            .map(|h| h["pair_collisions"].parse::<u64>().unwrap())
            .sum();
        if pairs > 2 * col.len() as u64 {
            p.push(format!("pair_collisions {pairs} > 2 × {}", col.len()));
        }
        for r in &col {
            let (ma, mb) = (f(r, "m_a"), f(r, "m_b"));
            for ax in ["u", "w"] {
                let b = ma * f(r, &format!("{ax}a_before")) + mb * f(r, &format!("{ax}b_before"));
                let a = ma * f(r, &format!("{ax}a_after")) + mb * f(r, &format!("{ax}b_after"));
                let sc = ma * f(r, &format!("{ax}a_before")).abs()
                    + mb * f(r, &format!("{ax}b_before")).abs();
                if (a - b).abs() > 1e-9 * sc + 1e-30 {
                    p.push(format!("momentum {ax} at t = {}", r["t"]));
                }
            }
        }
    }
    // SH against the grain's samples inside the hop (docs/model.md §3.5: a sample may lie
    // above SH by the interpolant's error, set by atol = rtol·1e-3 m at coarse tolerances).
    let mut by: BTreeMap<u64, Vec<(f64, f64, f64)>> = BTreeMap::new();
    for r in &traj {
        by.entry(r["particle"].parse().unwrap()).or_default().push((
            f(r, "t"),
            f(r, "z"),
            f(r, "w"),
        ));
    }
    let crest = 0.2 * d;
    // (a grain released on the crests starts 1e-9 D above them, with SH = 0)
    let slack = rtol.map_or(1e-3 * d, |r| 2.0 * r * 1e-3) + 1e-8 * d;
    for h in &hops {
        let (t0, t1, sh) = (f(h, "t_takeoff"), f(h, "t_impact"), f(h, "sh"));
        let Some(mine) = by.get(&h["particle"].parse().unwrap()) else {
            continue;
        };
        let smp: Vec<&(f64, f64, f64)> = mine
            .iter()
            .filter(|q| q.0 >= t0 - 1e-12 && q.0 <= t1 + 1e-12)
            .collect();
        if smp.is_empty() {
            continue;
        }
        let zmax = smp.iter().map(|q| q.1).fold(f64::MIN, f64::max) - d / 2.0 - crest;
        if zmax > sh + 3e-3 * sh.abs() + slack {
            p.push(format!(
                "sample {zmax} above SH {sh} at {}/{}",
                h["particle"], h["hop"]
            ));
        }
    }
    p
}

/// Done: 28 random valid scenes (fixed seed) over the documented ranges: D from 20 µm to
/// 0.2 m, s from 1.01 to 20, T* from −0.5 to 100, 1–40 grains, every integrator, both beds and
/// collision models, β capped or not, fixed-step contacts, listed grazing releases, 0.05–0.4
/// s, trajectories at 1e-4 s; each run with a 60 s limit. Expected (README: "A bad scene gets
/// one line naming the field ... and exit status 1. Nothing is written"; "`hops` and
/// `hops_counted` count the rows"; "a hop is `counted` when `hop ≥ 3` and it neither took off
/// from a relaunch nor was cut"; "`beta_gt_1_fraction`, the share of collisions with β > 1";
/// docs/model.md §3.5's SH; momentum kept by Eqs. 11–14): every run ends, is refused in one
/// line with nothing written or finishes with one set whose files agree. Seen: so.
#[test]
fn random_valid_scenes_end_and_agree_with_their_own_files() {
    let tmp = tempfile::tempdir().unwrap();
    let mut r = Lcg(17);
    let (mut ran, mut refusedn) = (0, 0);
    let mut probs = Vec::new();
    for i in 0..28 {
        let (text, d, rtol, collide) = random_scene(&mut r);
        let sc = write(tmp.path(), &format!("s{i}.toml"), &text);
        let out = tmp.path().join(format!("o{i}"));
        let Some(o) = run_limited(&["run", s(&sc), "--out", s(&out)], Duration::from_secs(60))
        else {
            probs.push(format!("scene {i}: did not end in 60 s\n{text}"));
            continue;
        };
        if o.status.success() {
            ran += 1;
            for q in check_run(&out, d, rtol, collide) {
                probs.push(format!("scene {i}: {q}"));
            }
        } else {
            refusedn += 1;
            let e = stderr(&o);
            let last = e.trim_end().lines().last().unwrap_or("").to_string();
            let notes = e
                .trim_end()
                .lines()
                .filter(|l| !l.starts_with("saltation: note:"))
                .count();
            if o.status.code() != Some(1)
                || e.contains("panicked")
                || notes != 1
                || !last.starts_with("saltation: error: ")
            {
                probs.push(format!("scene {i}: {:?}: {e}", o.status));
            }
            if out.exists() {
                probs.push(format!("scene {i}: refused but wrote {:?}", names(&out)));
            }
        }
    }
    assert!(probs.is_empty(), "{}", probs.join("\n"));
    assert!(ran >= 14, "only {ran} of 28 ran ({refusedn} refused)");
}

// ------------------------------------------------------------------------------------------
// 6. Misuse: killed runs, bad --out, bad values
// ------------------------------------------------------------------------------------------

fn hidden_beside(dir: &Path) -> Vec<String> {
    names(dir.parent().unwrap())
        .into_iter()
        .filter(|n| n.contains("saltation-"))
        .collect()
}

fn files_bytes(dir: &Path) -> Vec<(String, Vec<u8>)> {
    names(dir)
        .into_iter()
        .filter(|n| n != "summary.json")
        .map(|n| {
            let b = std::fs::read(dir.join(&n)).unwrap();
            (n, b)
        })
        .collect()
}

/// Done: the 30-grain scene for 10 s with trajectories every 0.2 ms (about 140 MB), run once
/// (seed 1), then again into the same `--out` with seed 7, killed with SIGKILL or SIGINT 5, 60
/// or 200 ms after its hidden staging directory appears (mid-write). Expected (README: "A
/// failed or interrupted run (Ctrl-C or SIGTERM: exit status 130) leaves `DIR` as it was"; "A
/// process killed with SIGKILL can leave a hidden staging folder ... the next run into the
/// same `DIR` removes it (killed in the instant its new set is swapped in, it leaves the
/// previous set hidden beside `DIR`, and the next run puts it back first)"): a killed run
/// leaves the first set byte for byte (SIGINT: exit 130, nothing beside; SIGKILL: at most a
/// hidden staging directory, or the swap's hidden old set), a run that finished first leaves
/// the new set whole; the next run leaves nothing beside. Seen: so.
#[test]
fn a_run_killed_mid_write_leaves_the_previous_set() {
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("scenes/paper-multi.toml")).unwrap()
        + "\n[output]\ntrajectories = true\ndt_out = 2e-4\n";
    let sc = write(tmp.path(), "pm.toml", &text);
    let par = tmp.path().join("p");
    std::fs::create_dir(&par).unwrap();
    let out = par.join("k");
    ok(&saltation(&["run", s(&sc), "--out", s(&out)]));
    let before = files_bytes(&out);
    let mut killed = BTreeMap::new();
    for sig in ["KILL", "INT"] {
        for delay in [5u64, 60, 200] {
            let mut child = bin()
                .args(["run", s(&sc), "--seed", "7", "--out", s(&out)])
                .stderr(Stdio::null())
                .spawn()
                .unwrap();
            let t0 = Instant::now();
            while !hidden_beside(&out).iter().any(|n| n.contains("staging"))
                && child.try_wait().unwrap().is_none()
                && t0.elapsed() < Duration::from_secs(30)
            {
                std::thread::sleep(Duration::from_millis(1));
            }
            std::thread::sleep(Duration::from_millis(delay));
            let _ = Command::new("kill")
                .args([&format!("-{sig}"), &child.id().to_string()])
                .status();
            let st = child.wait().unwrap();
            let hidden = hidden_beside(&out);
            if st.success() {
                // finished before the signal: the new set, whole
                assert_eq!(summary(&out)["seed"], 7);
                assert!(hidden.is_empty(), "{hidden:?}");
            } else {
                *killed.entry(sig).or_insert(0) += 1;
                if sig == "INT" {
                    assert_eq!(st.code(), Some(130));
                    assert!(hidden.is_empty(), "{hidden:?}");
                    assert!(
                        files_bytes(&out) == before,
                        "INT after {delay} ms: the set changed"
                    );
                } else {
                    assert!(
                        hidden.iter().all(|n| n.starts_with(".k.saltation-staging.")
                            || n.starts_with(".k.saltation-old.")),
                        "{hidden:?}"
                    );
                    let old_aside = hidden.iter().any(|n| n.starts_with(".k.saltation-old."));
                    if !old_aside {
                        assert!(
                            files_bytes(&out) == before,
                            "KILL after {delay} ms: the set changed"
                        );
                    } else if out.exists() {
                        // killed while the old set was being removed: the new set is whole
                        assert_eq!(summary(&out)["seed"], 7);
                    }
                }
            }
            // back to the first set for the next round; nothing left beside
            ok(&saltation(&["run", s(&sc), "--out", s(&out)]));
            assert!(hidden_beside(&out).is_empty(), "{:?}", hidden_beside(&out));
            assert!(files_bytes(&out) == before);
        }
    }
    eprintln!("killed mid-write: {killed:?} of 3 each");
    assert!(
        killed.get("KILL").copied().unwrap_or(0) >= 1
            && killed.get("INT").copied().unwrap_or(0) >= 1,
        "no run was caught mid-write: {killed:?}"
    );
}

/// Done: `run --out X` with X a file, a path under a file, a directory holding `notes.txt`,
/// the working directory, `/`. Expected (README: "anything else in it, a `DIR` that is a file,
/// or the working directory (or one holding it), is refused before the run starts and nothing
/// is deleted"): one line, exit 1, naming X, nothing touched. Seen: so.
#[test]
fn bad_out_directories_are_refused_in_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let one = write(tmp.path(), "one.toml", ONE_COLLIDING);
    let file = write(tmp.path(), "afile", "keep");
    let other = tmp.path().join("other");
    std::fs::create_dir(&other).unwrap();
    write(&other, "notes.txt", "mine");
    let under = file.join("sub");
    for (out, want) in [
        (s(&file).to_string(), "exists and is not a directory"),
        (s(&under).to_string(), "afile/sub"),
        (s(&other).to_string(), "holds `notes.txt`"),
        ("/".to_string(), "cannot be an output directory"),
    ] {
        let e = refused(&saltation(&["run", s(&one), "--out", &out]));
        assert!(e.contains(want), "{out}: {e}");
    }
    let o = bin()
        .current_dir(tmp.path())
        .args(["run", s(&one), "--out", "."])
        .output()
        .unwrap();
    let e = refused(&o);
    assert!(e.contains("is the working directory"), "{e}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep");
    assert_eq!(names(&other), ["notes.txt"]);
    assert_eq!(names(tmp.path()), ["afile", "one.toml", "other"]);
}

/// Done: scenes with a negative, NaN, infinite and too small diameter, a grain lighter than
/// water, a misspelt key, and impossible combinations (dt with dopri5, rtol with rk4,
/// implicit with dopri5, check_interval with located contacts, jitter with uniform releases,
/// drag = "constant" without its coefficient, angle with geometric collisions, exclusion =
/// "none" with located contacts, dt_out without trajectories). Expected (README: "A bad scene
/// gets one line naming the field, its value and what is allowed, and exit status 1. Nothing
/// is written"). Seen: so, each naming its field(s).
#[test]
fn bad_values_and_impossible_combinations_are_refused_naming_the_field() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    for (body, want) in [
        (
            "[grains]\ndiameter = -0.001",
            "`grains.diameter` = -0.001: must be in [1e-5, 0.5]",
        ),
        (
            "[grains]\ndiameter = nan",
            "`grains.diameter` = NaN: must be in [1e-5, 0.5]",
        ),
        (
            "[grains]\ndiameter = inf",
            "`grains.diameter` = inf: must be in [1e-5, 0.5]",
        ),
        (
            "[grains]\ndiameter = 1e-6",
            "`grains.diameter` = 1e-6: must be in [1e-5, 0.5]",
        ),
        (
            "[grains]\ndensity = 999.0",
            "`grains.density` = 999: must exceed fluid.density",
        ),
        ("[grains]\ndiametr = 0.006", "unknown field `diametr`"),
        (
            "[integrator]\nmethod = \"dopri5\"\ndt = 1e-4",
            "integrator.dt, integrator.method",
        ),
        (
            "[integrator]\nmethod = \"rk4\"\nrtol = 1e-4",
            "integrator.rtol/atol, integrator.method",
        ),
        (
            "[integrator]\nimplicit = \"newton\"",
            "integrator.implicit, integrator.method",
        ),
        (
            "[collision]\nmodel = \"paper\"\ncheck_interval = 1e-3",
            "collision.check_interval, collision.contact",
        ),
        (
            "[grains.release]\njitter = 0.1",
            "grains.release.jitter, grains.release.schedule",
        ),
        (
            "[forces]\ndrag = \"constant\"",
            "forces.drag, forces.drag_coefficient",
        ),
        (
            "[collision]\nmodel = \"geometric\"\nangle = \"uniform\"",
            "collision.angle, collision.model",
        ),
        (
            "[collision]\nmodel = \"paper\"\nexclusion = \"none\"",
            "collision.exclusion, collision.contact",
        ),
        (
            "[output]\ndt_out = 1e-3",
            "output.dt_out, output.trajectories",
        ),
        (
            "[grains]\ncount = 0",
            "`grains.count` = 0: must be in [1, 1000000]",
        ),
        (
            "[integrator]\nrtol = 0.0",
            "`integrator.rtol` = 0: must be in [1e-14, 0.1]",
        ),
    ] {
        let p = write(
            tmp.path(),
            "bad.toml",
            &format!("duration = 0.1\n[flow]\nshear_velocity = 0.04\ndepth = 0.05\n{body}\n"),
        );
        let e = refused(&saltation(&["run", s(&p), "--out", s(&out)]));
        assert!(e.contains(want), "{body}: {e}");
        assert!(!out.exists());
    }
}
