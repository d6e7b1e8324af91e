//! Trial 9 (18 Dec): a new user's trial of the day's changes: `sweep --check` without
//! `--out`, `merge DIR --check SWEEP` (and `examples/slurm/submit.sh` calling it), windows that
//! end exactly at each release, the inelastic-collapse guard, and cancellation inside a long
//! window. Each test says what was found and the independent reference it checks against. The
//! trial's two findings (both in `merge --check`) were fixed the same day and their tests
//! assert the fixed behaviour; the others check behaviour that held up.

use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;
use common::cli::{bin, ok, refused, rows, s, saltation, stderr, write};

fn run(scene: &Path, out: &Path) -> Output {
    saltation(&["run", s(scene), "--out", s(out)])
}

/// The statistic columns of a merged sweep's `runs.csv` (after `error`).
fn statistic_columns(dir: &Path) -> Vec<String> {
    let mut r = csv::Reader::from_path(dir.join("runs.csv")).unwrap();
    let head: Vec<String> = r.headers().unwrap().iter().map(str::to_string).collect();
    let at = head.iter().position(|h| h == "error").unwrap();
    head[at + 1..].to_vec()
}

/// `merge --check SWEEP --fit stat` and `merge DIR --fit stat` for one statistic.
fn check_and_merge(sweep: &Path, dir: &Path, stat: &str) -> (Output, Output) {
    let nowhere = dir.with_extension("nowhere");
    let chk = saltation(&["merge", s(&nowhere), "--check", s(sweep), "--fit", stat]);
    let m = saltation(&["merge", s(dir), "--fit", stat]);
    (chk, m)
}

const NOT_A_STATISTIC: &str = "not a statistic of the runs";

// ---------------------------------------------------------------------------------------------
// merge --check
// ---------------------------------------------------------------------------------------------

/// Found: `merge --check` accepts a `--fit` that the merge is certain to refuse, because the
/// sweep's points cannot make a power-law fit at all: a one-point sweep (C-3, `duration =
/// [3.0]`, 4 seeds) and a sweep whose points all have the same grain (`t_star = [2, 4, 8, 16]`,
/// so D* takes one value). `merge --check --fit stats.sh_over_d.mean` (and `--fit
/// numbers.theta`) says `ok`, and `examples/slurm/submit.sh` queues the array and the merge
/// job (the stub `sbatch` is called twice); after every run, `merge --fit` fails with "a
/// power-law fit needs at least 4 points (3 coefficients + 1), got 1" and "rank-deficient
/// design ...: D* and T* must each take at least two values and not be proportional". This is
/// trial 6's F10 failure mode (the error only in the merge job's log, after every task) for a
/// different mistake. Reference: the fit's own requirements, as merge states them; the points'
/// D* and T* are known before any run (`numbers.d_star`, `numbers.t_star` of each point's
/// summary before running, which `prospective_columns` already computes), so the check can
/// apply them. Expected: whenever `merge --check` accepts a `--fit`, the merge after the sweep
/// does not fail for a reason the check could know (here: the design). Fixed 18 Dec:
/// `merge::check_fits` fits the points' design before any run.
#[test]
fn merge_check_refuses_a_fit_the_sweeps_design_cannot_make() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let c3 = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/C-3.toml");
    let mut failures = Vec::new();
    for (name, axes) in [
        ("one-point", "duration = [3.0]\n"),
        (
            "one-grain-size",
            "duration = [3.0]\nt_star = [2, 4, 8, 16]\n",
        ),
    ] {
        let sweep = write(
            d,
            &format!("{name}.toml"),
            &format!("base = {:?}\nseeds = 4\n[axes]\n{axes}", s(&c3)),
        );
        let out = d.join(name);
        ok(&saltation(&["sweep", s(&sweep), "--out", s(&out)]));
        for stat in ["stats.sh_over_d.mean", "numbers.theta"] {
            let (chk, m) = check_and_merge(&sweep, &out, stat);
            if chk.status.success() && !m.status.success() {
                failures.push(format!(
                    "{name}, --fit {stat}: check said ok, merge said {}",
                    stderr(&m).trim()
                ));
            }
        }
    }
    // And submit.sh queues the one-point sweep with that --fit (a stub sbatch records calls).
    {
        use std::os::unix::fs::PermissionsExt;
        let stub_dir = d.join("bin");
        std::fs::create_dir(&stub_dir).unwrap();
        let calls = d.join("calls.txt");
        let stub = stub_dir.join("sbatch");
        std::fs::write(
            &stub,
            format!("#!/bin/sh\necho \"$@\" >> {:?}\necho 1234\n", s(&calls)),
        )
        .unwrap();
        std::fs::set_permissions(&stub, std::fs::Permissions::from_mode(0o755)).unwrap();
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let o = Command::new("bash")
            .arg(root.join("examples/slurm/submit.sh"))
            .args([
                s(&d.join("one-point.toml")),
                s(&d.join("queued")),
                "2",
                "--fit",
                "stats.sh_over_d.mean",
            ])
            .env("SALTATION", env!("CARGO_BIN_EXE_saltation"))
            .env(
                "PATH",
                format!("{}:{}", stub_dir.display(), std::env::var("PATH").unwrap()),
            )
            .output()
            .unwrap();
        let queued = std::fs::read_to_string(&calls).unwrap_or_default();
        if o.status.success() || !queued.is_empty() {
            failures.push(format!(
                "submit.sh queued a one-point sweep with --fit (status {:?}):\n{queued}",
                o.status
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Held up: for sweeps of one grain (integrators rk4, dopri5, dop853, rodas, auto, verlet ×
/// stochastic and geometric beds × 2 sizes × 2 T*) and of 30 colliding grains (`collision =
/// [{}, paper, geometric]` × both beds × paper and uniform release schedules × 2 sizes × 2
/// T*), every statistic column of the merged `runs.csv` is accepted by `merge --check` before
/// the sweep, and every name that is not a column (sections, scene keys, `wall_seconds`, a
/// string field, a misspelling, `collisions.*` for the one-grain sweep) is refused by both with
/// the same message; so the check and the merge agree on what a statistic is (the reference is
/// the merge's own `runs.csv` after the real sweep). 4 of these many-grain runs fail (releases
/// onto grains in flight, a runaway), and the columns still agree.
#[test]
fn merge_check_and_merge_agree_on_what_a_statistic_is() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let one = "seeds = 2\n[scene]\nduration = 1.0\n[scene.flow]\ndepth = 0.05\n\
        [scene.grains]\ndiameter = 0.006\ndensity = 1080.0\n[axes]\n\
        integrator = [{ method = \"rk4\", dt = 1e-4 }, { method = \"dopri5\" }, { method = \"dop853\" }, \
        { method = \"rodas\" }, { method = \"auto\" }, { method = \"verlet\", dt = 1e-4 }]\n\
        \"bed.model\" = [\"stochastic\", \"geometric\"]\n\
        \"grains.diameter\" = [0.004, 0.006]\nt_star = [2, 6]\n";
    let many = "seeds = 2\n[scene]\nduration = 0.5\n[scene.flow]\ndepth = 0.05\n\
        [scene.grains]\ndiameter = 0.006\ndensity = 1080.0\ncount = 30\n\
        [scene.grains.release]\nschedule = \"paper\"\n[axes]\n\
        collision = [{}, { model = \"paper\", beta_max = 1.0 }, { model = \"geometric\" }]\n\
        \"bed.model\" = [\"stochastic\", \"geometric\"]\n\
        \"grains.release\" = [{ schedule = \"paper\" }, { schedule = \"uniform\", interval = 0.1 }]\n\
        \"grains.diameter\" = [0.004, 0.006]\nt_star = [2, 6]\n";
    let mut all = BTreeSet::new();
    let mut per = Vec::new();
    for (name, text) in [("one", one), ("many", many)] {
        let sweep = write(d, &format!("{name}.toml"), text);
        let out = d.join(name);
        ok(&saltation(&["sweep", s(&sweep), "--out", s(&out)]));
        ok(&saltation(&["merge", s(&out)]));
        let cols = statistic_columns(&out);
        all.extend(cols.iter().cloned());
        per.push((sweep, out, cols));
    }
    for extra in [
        "counters.wall_seconds",
        "numbers.critical_shear_velocity_source",
        "stats.sh_over_d.nosuch",
        "stats",
        "seed",
        "duration",
        "integrator.rtol",
        "collision.beta_max",
        "",
    ] {
        all.insert(extra.to_string());
    }
    let (mut agreed, mut disagreed) = (0, Vec::new());
    for (sweep, out, cols) in &per {
        for stat in &all {
            let (chk, m) = check_and_merge(sweep, out, stat);
            let merge_knows = !stderr(&m).contains(NOT_A_STATISTIC);
            assert_eq!(merge_knows, cols.contains(stat), "{stat}: {}", stderr(&m));
            if chk.status.success() == merge_knows {
                agreed += 1;
            } else {
                disagreed.push(format!(
                    "{}: {stat}: check {:?} {}, merge {}",
                    sweep.display(),
                    chk.status.code(),
                    stderr(&chk).trim(),
                    stderr(&m).trim()
                ));
            }
        }
    }
    assert!(disagreed.is_empty(), "{}", disagreed.join("\n"));
    assert!(agreed > 140, "{agreed}");
}

/// Found: when every run that would have a statistic fails, `merge --check` accepts the
/// statistic and the merge calls it "not a statistic of the runs". A sweep of two listed grains
/// at one spot released 1 ms apart over `collision = [{}, { model = "geometric" }]` (× 2 sizes
/// × 2 T*, 4 seeds): every geometric run fails, as it should (`grains must not start
/// overlapping`, recorded in `failure.json`), so no summary has a `collisions` section; `merge
/// --check --fit collisions.count` says `ok`, and `merge --fit collisions.count` says
/// "--fit collisions.count: not a statistic of the runs (a column of runs.csv, e.g.
/// stats.sh_over_d.mean)". Reference: the check's own promise (`--fit` "against the
/// statistics the sweep's runs will have") and README "a `--fit` the check accepts": the name
/// is one of the sweep's statistics; the merge should then fail for what it is (no point has a
/// successful run with that statistic), not call a valid name unknown, and `runs.csv` should
/// have the column the check promised (empty cells for failed runs). Fixed 18 Dec: the merge
/// says "no successful run has this statistic (16 of the 32 runs failed ...)"; `runs.csv`
/// still has only the successful runs' columns.
#[test]
fn a_statistic_of_failed_runs_is_not_called_unknown_at_merge() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let sweep = write(
        d,
        "mixed.toml",
        "seeds = 4\n[scene]\nduration = 0.3\n[scene.flow]\ndepth = 0.05\n\
         [scene.grains]\ndiameter = 0.006\ndensity = 1080.0\n\
         [scene.grains.release]\nschedule = \"list\"\n\
         [[scene.grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 0.5\n\
         [[scene.grains.release.grain]]\nt = 0.001\nx = 0.0\nheight = 0.5\n\
         [axes]\ncollision = [{}, { model = \"geometric\" }]\n\
         \"grains.diameter\" = [0.004, 0.006]\nt_star = [2, 6]\n",
    );
    let out = d.join("mixed");
    ok(&saltation(&["sweep", s(&sweep), "--out", s(&out)]));
    ok(&saltation(&["merge", s(&out)]));
    let failed = rows(&out.join("runs.csv"))
        .iter()
        .filter(|r| r["status"] == "failed")
        .inspect(|r| assert!(r["error"].contains("overlapping"), "{}", r["error"]))
        .count();
    assert_eq!(failed, 16, "the geometric runs fail, the others run");
    let mut bad = Vec::new();
    for stat in ["collisions.count", "collisions.per_grain_second"] {
        let (chk, m) = check_and_merge(&sweep, &out, stat);
        if chk.status.success() && stderr(&m).contains(NOT_A_STATISTIC) {
            bad.push(format!("{stat}: check ok, merge: {}", stderr(&m).trim()));
        }
        // Fixed 18 Dec: the merge names the cause.
        let msg = stderr(&m);
        assert!(
            !m.status.success()
                && msg.contains(&format!(
                    "--fit {stat}: no successful run has this statistic"
                ))
                && msg.contains("16 of the 32 runs failed"),
            "{msg}"
        );
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// Held up: `sweep FILE --check` without `--out` lists the points and runs from any working
/// directory (a base relative to the sweep file), with `--out` of a directory holding another
/// sweep it refuses naming it, and `merge --check` writes nothing into DIR, refuses an absurd
/// `--resamples` and a missing sweep file in one line.
#[test]
fn sweep_check_and_merge_check_write_nothing_and_refuse_in_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let c3 = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/C-3.toml");
    let sweep = write(
        d,
        "s.toml",
        &format!(
            "base = {:?}\nseeds = 4\n[axes]\n\"grains.diameter\" = [0.004, 0.006]\nt_star = [2, 6]\n",
            s(&c3)
        ),
    );
    let o = bin()
        .current_dir("/")
        .args(["sweep", s(&sweep), "--check"])
        .output()
        .unwrap();
    ok(&o);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("4 points × 4 seeds = 16 runs"), "{text}");
    let dir = d.join("never");
    ok(&saltation(&[
        "merge",
        s(&dir),
        "--check",
        s(&sweep),
        "--fit",
        "stats.sh_over_d.mean",
    ]));
    assert!(!dir.exists(), "merge --check wrote into DIR");
    let err = refused(&saltation(&[
        "merge",
        s(&dir),
        "--check",
        s(&sweep),
        "--resamples",
        "0",
    ]));
    assert!(err.contains("--resamples"), "{err}");
    let err = refused(&saltation(&[
        "merge",
        s(&dir),
        "--check",
        s(&d.join("nosuch.toml")),
    ]));
    assert!(err.contains("nosuch.toml"), "{err}");
    // Another sweep in --out is named.
    let other = write(
        d,
        "o.toml",
        &format!(
            "base = {:?}\nseeds = 4\n[axes]\nduration = [0.2, 0.3]\n",
            s(&c3)
        ),
    );
    let od = d.join("other");
    ok(&saltation(&["sweep", s(&other), "--out", s(&od)]));
    let err = refused(&saltation(&[
        "sweep",
        s(&sweep),
        "--check",
        "--out",
        s(&od),
    ]));
    assert!(err.contains("different sweep"), "{err}");
    assert!(!dir.exists());
}

// ---------------------------------------------------------------------------------------------
// Releases on and off the window grid
// ---------------------------------------------------------------------------------------------

const D: f64 = 0.006;

/// A scene of listed grains `(t, x, height in D)` under `collision` (empty: no collisions).
fn listed(grains: &[(f64, f64, f64)], collision: &str, trajectories: bool) -> String {
    let mut s = String::from(
        "seed = 1\nduration = 0.3\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n\
         [grains]\ndiameter = 0.006\ndensity = 1080.0\n[grains.release]\nschedule = \"list\"\n",
    );
    for (t, x, h) in grains {
        s += &format!("[[grains.release.grain]]\nt = {t:?}\nx = {x:?}\nheight = {h:?}\n");
    }
    if !collision.is_empty() {
        s += &format!("[collision]\n{collision}\n");
    }
    if trajectories {
        s += "[output]\ntrajectories = true\ndt_out = 1e-4\n";
    }
    s
}

/// Grain `g`'s position at `t` from `trajectories.csv`, linearly between samples.
fn position(traj: &[HashMap<String, String>], g: usize, t: f64) -> Option<(f64, f64)> {
    let pts: Vec<(f64, f64, f64)> = traj
        .iter()
        .filter(|r| r["particle"].parse::<usize>().unwrap() == g)
        .map(|r| {
            (
                r["t"].parse().unwrap(),
                r["x"].parse().unwrap(),
                r["z"].parse().unwrap(),
            )
        })
        .collect();
    pts.windows(2).find_map(|w| {
        let ((t0, x0, z0), (t1, x1, z1)) = (w[0], w[1]);
        (t0 <= t && t <= t1).then(|| {
            let a = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
            (x0 + a * (x1 - x0), z0 + a * (z1 - z0))
        })
    })
}

/// Held up: a grain released at the spot of an earlier grain at times T on the window grid
/// (k · 5 ms, k = 1…8, also as summed window ends), 1e-13 s, 1e-10 s and 1e-9 s either side of
/// it, between grid points, and 1e-12 s … 1.5e-9 s after the first release, under both
/// collision models, is refused naming both grains exactly when the independent reference
/// says the two overlap: the first grain's position at T in a run without collisions (its
/// samples every 0.1 ms, interpolated) against the second grain's release point, cases
/// within 2 % of the contact distance left out. The window grid is that of
/// `collision.window_max = 5e-3` and also of 2.5e-3 and 1e-3.
#[test]
fn a_release_is_refused_exactly_when_it_lands_on_a_grain_in_flight() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let wm = 5e-3;
    let mut times = vec![1e-12, 5e-10, 1e-9, 1.5e-9];
    for k in 1..=8 {
        for dt in [0.0, 1e-13, -1e-13, 1e-10, -1e-10, 1e-9, 2.5e-3] {
            times.push(k as f64 * wm + dt);
        }
        times.push((0..k).map(|_| wm).sum());
    }
    let (mut checked, mut refusals, mut bad) = (0, 0, Vec::new());
    for (i, &t) in times.iter().enumerate() {
        let grains = [(0.0, 0.0, 0.5), (t, 0.0, 0.5)];
        let p = write(d, "ref.toml", &listed(&grains, "", true));
        let rout = d.join(format!("ref{i}"));
        ok(&run(&p, &rout));
        let traj = rows(&rout.join("trajectories.csv"));
        let (Some(a), Some(b)) = (position(&traj, 0, t), position(&traj, 1, t)) else {
            panic!("T = {t}: no reference position")
        };
        let dist = (a.0 - b.0).hypot(a.1 - b.1);
        if (dist - D).abs() < 0.02 * D {
            continue;
        }
        let overlapping = dist <= D;
        for wm in ["5e-3", "2.5e-3", "1e-3"] {
            for model in ["model = \"geometric\"", "model = \"paper\"\nbeta_max = 1.0"] {
                let coll = format!("{model}\nwindow_max = {wm}");
                let p = write(d, "col.toml", &listed(&grains, &coll, false));
                let out = d.join(format!("col{i}-{checked}"));
                let o = run(&p, &out);
                checked += 1;
                let err = stderr(&o);
                let good = if overlapping {
                    refusals += 1;
                    o.status.code() == Some(1)
                        && err.contains("grain 1 ")
                        && err.contains("grain 0 ")
                        && err.contains("grains must not start overlapping")
                        && !out.exists()
                } else {
                    o.status.success()
                };
                if !good {
                    bad.push(format!(
                        "T = {t:?}, {coll}: reference distance {:.3} D, got {:?}: {}",
                        dist / D,
                        o.status.code(),
                        err.trim()
                    ));
                }
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
    assert!(
        checked > 200 && refusals > 30 && refusals < checked,
        "{checked} {refusals}"
    );
}

/// Held up: releases 1, 2 and 1000 ulps apart (after 0, 0.1, 0.105 s, 21 × 5 ms, 0.25 and
/// 0.29 s): a third grain released 3 mm from a second grain that left 1–1000 ulps earlier is
/// refused naming grains 2 and 1; 6.1 mm away (beyond the contact distance) it runs. Both
/// collision models. Reference: the geometry at the release (the second grain cannot move
/// 2.9 mm in 1000 ulps of 0.3 s, 5.6e-14 s).
#[test]
fn releases_a_few_ulps_apart_are_checked_against_each_other() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let next_up = |x: f64| {
        if x == 0.0 {
            f64::from_bits(1)
        } else {
            f64::from_bits(x.to_bits() + 1)
        }
    };
    let mut n = 0;
    for t in [0.0, 0.1, 0.105, 21.0 * 5e-3, 0.25, 0.29] {
        for ulps in [1, 2, 1000] {
            let t2 = (0..ulps).fold(t, |x, _| next_up(x));
            assert!(t2 > t);
            for (dx, apart) in [(0.003, false), (0.0061, true)] {
                for model in ["model = \"geometric\"", "model = \"paper\""] {
                    let g = [(0.0, -0.5, 0.5), (t, 0.5, 0.5), (t2, 0.5 + dx, 0.5)];
                    let p = write(d, "u.toml", &listed(&g, model, false));
                    let out = d.join(format!("u{n}"));
                    n += 1;
                    let o = run(&p, &out);
                    if apart {
                        ok(&o);
                    } else {
                        let err = refused(&o);
                        assert!(
                            err.contains("grain 2 ")
                                && err.contains("grain 1 ")
                                && err.contains("overlapping"),
                            "t = {t:?}, t2 = {t2:?}: {err}"
                        );
                        assert!(!out.exists());
                    }
                }
            }
        }
    }
    assert_eq!(n, 72);
}

/// Held up: `uniform` schedules of 4 grains at one spot with intervals 9e-10 s … 0.1 s (on the
/// 5 ms grid, just off it, and between), under window_max 5, 2.5 and 1 ms and both collision
/// models: refused naming the first release that lands on a grain in flight and that grain
/// exactly when the reference (the same schedule without collisions, its samples) says so, and
/// run otherwise. And a release from a CSV file that lands on a grain in flight is refused the
/// same way.
#[test]
fn uniform_and_csv_schedules_are_refused_exactly_when_they_overlap() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let uscene = |interval: f64, coll: &str, traj: bool| {
        let mut s = format!(
            "seed = 1\nduration = 0.2\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n\
             [grains]\ndiameter = 0.006\ndensity = 1080.0\ncount = 4\n\
             [grains.release]\nschedule = \"uniform\"\ninterval = {interval:?}\n"
        );
        if !coll.is_empty() {
            s += &format!("[collision]\n{coll}\n");
        }
        if traj {
            s += "[output]\ntrajectories = true\ndt_out = 1e-4\n";
        }
        s
    };
    let (mut checked, mut refusals, mut bad) = (0, 0, Vec::new());
    for (i, interval) in [
        9e-10,
        1e-9,
        5e-3,
        0.005000000001,
        0.01,
        0.015 - 1e-15,
        0.02,
        0.025,
        0.03,
        1.0 / 30.0,
        0.035,
        0.04,
        0.05,
        0.1,
    ]
    .into_iter()
    .enumerate()
    {
        let p = write(d, "uref.toml", &uscene(interval, "", true));
        let rout = d.join(format!("uref{i}"));
        ok(&run(&p, &rout));
        let traj = rows(&rout.join("trajectories.csv"));
        let (mut first, mut near) = (None, false);
        'k: for k in 1..4 {
            let t = k as f64 * interval;
            let pk = position(&traj, k, t).unwrap();
            for j in 0..k {
                if let Some(pj) = position(&traj, j, t) {
                    let dist = (pj.0 - pk.0).hypot(pj.1 - pk.1);
                    near |= (dist - D).abs() < 0.02 * D;
                    if dist <= D {
                        first = Some((k, j));
                        break 'k;
                    }
                }
            }
        }
        if near {
            continue;
        }
        for wm in ["5e-3", "2.5e-3", "1e-3"] {
            for model in ["model = \"geometric\"", "model = \"paper\"\nbeta_max = 1.0"] {
                let coll = format!("{model}\nwindow_max = {wm}");
                let p = write(d, "ucol.toml", &uscene(interval, &coll, false));
                let out = d.join(format!("ucol{checked}"));
                let o = run(&p, &out);
                checked += 1;
                let err = stderr(&o);
                let good = match first {
                    Some((k, j)) => {
                        refusals += 1;
                        o.status.code() == Some(1)
                            && err.contains(&format!("grain {k} "))
                            && err.contains(&format!("grain {j} "))
                            && err.contains("overlapping")
                    }
                    None => o.status.success(),
                };
                if !good {
                    bad.push(format!(
                        "interval {interval:?}, {coll}: expected {first:?}, got {:?}: {}",
                        o.status.code(),
                        err.trim()
                    ));
                }
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
    assert!(
        checked > 60 && refusals > 10 && refusals < checked,
        "{checked} {refusals}"
    );
    // A CSV release onto a grain in flight (0.4 ms later, 1 mm downstream).
    write(
        d,
        "g.csv",
        "t,x,height\n0.0,0.0,0.5\n0.005,0.5,0.5\n0.0054,0.501,0.5\n",
    );
    let text = listed(&[], "model = \"geometric\"", false).replace(
        "schedule = \"list\"\n",
        "schedule = \"list\"\nfile = \"g.csv\"\n",
    );
    let p = write(d, "csv.toml", &text);
    let err = refused(&run(&p, &d.join("csv")));
    assert!(
        err.contains("grain 2 ") && err.contains("grain 1 ") && err.contains("overlapping"),
        "{err}"
    );
}

// ---------------------------------------------------------------------------------------------
// The inelastic-collapse guard
// ---------------------------------------------------------------------------------------------

/// Listed 6 mm quartz grains `(t, x, height in D, u, w)` in a flow of `ustar`.
fn quartz(top: &str, ustar: f64, grains: &[(f64, f64, f64, f64, f64)], rest: &str) -> String {
    let mut s = format!(
        "{top}\n[flow]\nshear_velocity = {ustar}\ndepth = 0.1\n[grains]\ndiameter = 0.006\n\
         density = 2650.0\n[grains.release]\nschedule = \"list\"\n"
    );
    for (t, x, h, u, w) in grains {
        s += &format!(
            "[[grains.release.grain]]\nt = {t:?}\nx = {x:?}\nheight = {h:?}\nu = {u:?}\nw = {w:?}\n"
        );
    }
    s + rest
}

/// Held up: the guard does not fire on legitimate scenes, all in still water (u* = 1 µm/s):
/// Newton's cradles (a striker at 0.3 m/s into rows of 10 and 40 grains 1e-3 D and 1e-6 D
/// apart, geometric β = 1: one collision per grain, N in all), 150 symmetric pairs meeting at
/// one instant (geometric β = 0.1 and 1, and the paper response: at least one collision per
/// pair) and 100 three-grain symmetric cradles (β = 1: 3 collisions each). Reference: the
/// counts of an elastic cradle and of separate pairs (each grain in one or two collisions).
/// Remark, not a bug: the same cradle rows with β ≤ 0.5 (N = 10) or β = 0.7 (N = 40) do stop
/// as an inelastic collapse; for a row of N grains with restitution r hard-sphere theory
/// (McNamara & Young 1992) predicts a collapse from N of about ln(4/(1−r))/(1−r) on (about 2
/// at r = 0.1, 9 at 0.7, 37 at 0.9), which these thresholds are consistent with.
#[test]
fn the_collapse_guard_spares_cradles_and_simultaneous_pairs() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let geo = |b: &str| {
        format!("[collision]\nmodel = \"geometric\"\nbeta = \"constant\"\nbeta_constant = {b}\n")
    };
    let mut cases: Vec<(String, String, usize)> = Vec::new();
    for n in [10, 40] {
        for gap in [1e-3, 1e-6] {
            let mut g = vec![(0.0, -(D * (1.0 + gap)) - 0.002, 3.0, 0.3, 0.0)];
            g.extend((0..n).map(|k| (0.0, k as f64 * D * (1.0 + gap), 3.0, 0.0, 0.0)));
            cases.push((
                format!("cradle of {n}, gap {gap} D"),
                quartz("duration = 0.05\nseed = 1", 1e-6, &g, &geo("1.0")),
                n,
            ));
        }
    }
    let mut pairs = Vec::new();
    for k in 0..150 {
        let x0 = k as f64 * 0.05;
        pairs.push((0.0, x0 - 0.6 * D, 3.0, 0.2, 0.0));
        pairs.push((0.0, x0 + 0.6 * D, 3.0, -0.2, 0.0));
    }
    for rest in [
        geo("0.1"),
        geo("1.0"),
        "[collision]\nmodel = \"paper\"\n".to_string(),
    ] {
        cases.push((
            format!("150 pairs, {}", rest.replace('\n', " ")),
            quartz("duration = 0.05\nseed = 1", 1e-6, &pairs, &rest),
            150,
        ));
    }
    let mut triples = Vec::new();
    for k in 0..100 {
        let x0 = k as f64 * 0.05;
        triples.push((0.0, x0 - 1.2 * D, 3.0, 0.2, 0.0));
        triples.push((0.0, x0, 3.0, 0.0, 0.0));
        triples.push((0.0, x0 + 1.2 * D, 3.0, -0.2, 0.0));
    }
    cases.push((
        "100 three-grain cradles".into(),
        quartz("duration = 0.05\nseed = 1", 1e-6, &triples, &geo("1.0")),
        300,
    ));
    for (i, (name, text, at_least)) in cases.iter().enumerate() {
        let p = write(d, "c.toml", text);
        let out = d.join(format!("c{i}"));
        let o = run(&p, &out);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let n = rows(&out.join("collisions.csv")).len();
        assert!(
            n >= *at_least && n <= 2 * at_least + 4,
            "{name}: {n} collisions"
        );
    }
}

/// Held up: stacks of grains in lasting contact (columns of 5 and of 10 quartz grains 1.02 D
/// apart, one and two columns, on both beds, released at rest below threshold) under the
/// geometric response with a constant β = 0.1 stop with exit status 1 and one line naming two
/// grains, the instant and "inelastic collapse"; a previous set in the output directory is
/// left byte for byte, and no staging folder is left. The same stacks with the paper response
/// (β = 0.1) and the geometric one with β = 0.9 run. In a sweep the collapse is a failed run
/// (`failure.json`, `status = failed` in `runs.csv`), not a crash of the sweep.
#[test]
fn weak_geometric_stacks_stop_as_a_collapse_and_leave_the_previous_set() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let stack = |cols: usize, n: usize, rest: &str| {
        let g: Vec<_> = (0..cols)
            .flat_map(|c| (0..n).map(move |k| (0.0, c as f64 * 0.02, k as f64 * 1.02, 0.0, 0.0)))
            .collect();
        quartz("seed = 1\nduration = 0.1", 0.02, &g, rest)
    };
    let coll = |m: &str, b: &str| {
        format!("[collision]\nmodel = \"{m}\"\nbeta = \"constant\"\nbeta_constant = {b}\n")
    };
    let mut fired = 0;
    for (cols, n) in [(1, 5), (2, 5), (1, 10)] {
        for bed in [
            "[bed]\nmodel = \"geometric\"\n",
            "[bed]\nmodel = \"stochastic\"\n",
        ] {
            let out = d.join(format!("s{cols}-{n}-{}", bed.len()));
            // A previous set in the output directory.
            let p = write(
                d,
                "good.toml",
                &stack(cols, n, &format!("{bed}{}", coll("geometric", "0.9"))),
            );
            ok(&run(&p, &out));
            let before: Vec<(PathBuf, Vec<u8>)> = std::fs::read_dir(&out)
                .unwrap()
                .map(|e| {
                    let p = e.unwrap().path();
                    let b = std::fs::read(&p).unwrap();
                    (p, b)
                })
                .collect();
            let p = write(
                d,
                "weak.toml",
                &stack(cols, n, &format!("{bed}{}", coll("geometric", "0.1"))),
            );
            let o = run(&p, &out);
            let err = stderr(&o);
            assert_eq!(o.status.code(), Some(1), "{err}");
            assert_eq!(
                err.trim_end()
                    .lines()
                    .last()
                    .map(|l| l.starts_with("saltation: error: grains ")),
                Some(true),
                "{err}"
            );
            assert!(
                err.contains("inelastic collapse")
                    && err.contains("collided 101 times at t = ")
                    && !err.contains("panicked"),
                "{err}"
            );
            fired += 1;
            assert_left_as_it_was(&out, d, &before);
            // The paper response of the same stack runs.
            let p = write(
                d,
                "paper.toml",
                &stack(cols, n, &format!("{bed}{}", coll("paper", "0.1"))),
            );
            ok(&run(&p, &d.join(format!("p{cols}-{n}-{}", bed.len()))));
        }
    }
    assert_eq!(fired, 6);
    // In a sweep: a failed run.
    let base = write(
        d,
        "base.toml",
        &stack(
            1,
            5,
            &format!("[bed]\nmodel = \"geometric\"\n{}", coll("geometric", "0.1")),
        ),
    );
    let sweep = write(
        d,
        "sw.toml",
        &format!(
            "base = {:?}\nseeds = 2\n[axes]\n\"collision.beta_constant\" = [0.1, 0.9]\n",
            s(&base)
        ),
    );
    let out = d.join("sw");
    ok(&saltation(&["sweep", s(&sweep), "--out", s(&out)]));
    ok(&saltation(&["merge", s(&out)]));
    let r = rows(&out.join("runs.csv"));
    let failed: Vec<_> = r.iter().filter(|r| r["status"] == "failed").collect();
    assert_eq!(failed.len(), 2);
    assert!(failed
        .iter()
        .all(|r| r["error"].contains("inelastic collapse")));
}

// ---------------------------------------------------------------------------------------------
// Cancellation inside a long window
// ---------------------------------------------------------------------------------------------

/// Held up: 3 000 colliding grains (paper response, β ≤ 1) released at once from a CSV file,
/// 13 mm apart at three heights, for 2 s with `collision.window_max = 1`, take about 12 s on
/// the trial's machine in two windows; SIGTERM 2 s in (inside the first window) stops the run
/// within a second, with exit status 130, "interrupted" on standard error, the previous set
/// in the output directory byte for byte, and no staging folder left.
#[test]
fn sigterm_inside_a_one_second_window_leaves_the_previous_set() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let mut csv = String::from("t,x,height\n");
    for k in 0..3000 {
        csv += &format!(
            "0.0,{:?},{:?}\n",
            k as f64 * 0.013,
            0.5 + (k % 3) as f64 * 1.5
        );
    }
    write(d, "many.csv", &csv);
    let scene = |file: &str, duration: f64| {
        format!(
            "seed = 1\nduration = {duration:?}\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n\
             [grains]\ndiameter = 0.006\ndensity = 1080.0\n[grains.release]\nschedule = \"list\"\n\
             file = \"{file}\"\n[collision]\nmodel = \"paper\"\nbeta_max = 1.0\nwindow_max = 1.0\n"
        )
    };
    write(d, "few.csv", "t,x,height\n0.0,0.0,0.5\n0.0,0.1,0.5\n");
    let out = d.join("out");
    ok(&run(&write(d, "few.toml", &scene("few.csv", 0.2)), &out));
    let before: Vec<(PathBuf, Vec<u8>)> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect();
    let p = write(d, "many.toml", &scene("many.csv", 2.0));
    let mut child = bin()
        .args(["run", s(&p), "--out", s(&out)])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_secs(2));
    assert!(
        child.try_wait().unwrap().is_none(),
        "finished before the signal"
    );
    let t0 = std::time::Instant::now();
    sigterm(child.id());
    let o = child.wait_with_output().unwrap();
    let waited = t0.elapsed().as_secs_f64();
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(stderr(&o).contains("interrupted"), "{}", stderr(&o));
    assert!(waited < 3.0, "stopped {waited} s after SIGTERM");
    assert_left_as_it_was(&out, d, &before);
}

/// SIGTERM to one process by its id (the `kill` command, as the trials do not link libc).
/// `out` holds exactly the files of `before`, byte for byte, and no staging folder is left in
/// `parent` (a failed or interrupted run leaves the previous set as it was).
fn assert_left_as_it_was(out: &Path, parent: &Path, before: &[(PathBuf, Vec<u8>)]) {
    for (p, b) in before {
        assert_eq!(&std::fs::read(p).unwrap(), b, "{} changed", p.display());
    }
    assert_eq!(std::fs::read_dir(out).unwrap().count(), before.len());
    let staging = std::fs::read_dir(parent)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .contains("staging")
        })
        .count();
    assert_eq!(staging, 0);
}

/// Sends SIGTERM to `pid` (by `kill`).
fn sigterm(pid: u32) {
    let st = Command::new("kill")
        .args(["-TERM", &pid.to_string()])
        .status()
        .unwrap();
    assert!(st.success());
}
