//! `saltation sweep` inside a Slurm job array, through the CLI: without `--shard`, the shard
//! comes from `SLURM_ARRAY_TASK_ID` with `_MIN`/`_MAX` (or `_COUNT`), as the job scripts of
//! `examples/slurm/` rely on. (`tools/slurm-smoke.sh` runs the same on a real cluster.)

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const VARS: &[&str] = &[
    "SLURM_ARRAY_JOB_ID",
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_MAX",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_STEP",
];

/// A sweep of 2 points × 3 seeds = 6 short runs, written into `dir`.
fn sweep_file(dir: &Path) -> PathBuf {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper-multi.toml");
    let text = format!(
        "base = {:?}\nseeds = 3\n\n[axes]\n\"grains.diameter\" = [0.004, 0.006]\nduration = [0.5]\n",
        base.to_str().unwrap()
    );
    let path = dir.join("sweep.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// `saltation ARGS` with exactly the Slurm array variables given (none of the caller's).
fn saltation(args: &[&str], env: &[(&str, String)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_saltation"));
    c.args(args);
    for v in VARS {
        c.env_remove(v);
    }
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

/// The environment of task `id` of the array `min-max` (what Slurm sets).
fn task(id: usize, min: usize, max: usize) -> Vec<(&'static str, String)> {
    vec![
        ("SLURM_ARRAY_JOB_ID", "77".into()),
        ("SLURM_ARRAY_TASK_ID", id.to_string()),
        ("SLURM_ARRAY_TASK_MIN", min.to_string()),
        ("SLURM_ARRAY_TASK_MAX", max.to_string()),
        ("SLURM_ARRAY_TASK_COUNT", (max - min + 1).to_string()),
        ("SLURM_ARRAY_TASK_STEP", "1".into()),
    ]
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(o: Output) -> Output {
    assert!(o.status.success(), "failed: {}", stderr(&o));
    o
}

/// Runs the sweep as every task of `min-max` would, then merges; returns the tasks' summary
/// lines (`shard K/N: R runs, C complete before, ...`).
fn run_array(file: &Path, out: &Path, min: usize, max: usize) -> Vec<String> {
    let f = file.to_str().unwrap();
    let o = out.to_str().unwrap();
    (min..=max)
        .map(|id| {
            let e = stderr(&ok(saltation(
                &["sweep", f, "--out", o],
                &task(id, min, max),
            )));
            let line = e
                .lines()
                .find(|l| l.contains("complete before"))
                .unwrap_or("");
            line.split_once("shard ")
                .map(|(_, rest)| rest.split(" run now").next().unwrap().to_string())
                .unwrap_or_else(|| panic!("no summary line in: {e}"))
        })
        .collect()
}

#[test]
fn array_tasks_run_every_run_once_and_merge_to_the_bytes_of_the_whole_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let file = sweep_file(dir.path());
    let f = file.to_str().unwrap();
    let whole = dir.path().join("whole");
    ok(saltation(
        &["sweep", f, "--out", whole.to_str().unwrap()],
        &[],
    ));
    ok(saltation(&["merge", whole.to_str().unwrap()], &[]));
    let runs = std::fs::read(whole.join("runs.csv")).unwrap();
    let points = std::fs::read(whole.join("points.csv")).unwrap();

    // 0-3 and 1-4 (Slurm arrays need not start at 0) give the same four shards.
    for (min, max) in [(0, 3), (1, 4)] {
        let out = dir.path().join(format!("array-{min}-{max}"));
        let lines = run_array(&file, &out, min, max);
        assert_eq!(
            lines,
            [
                "0/4: 2 runs, 0 complete before, 2",
                "1/4: 2 runs, 0 complete before, 2",
                "2/4: 1 runs, 0 complete before, 1",
                "3/4: 1 runs, 0 complete before, 1",
            ],
            "array {min}-{max}"
        );
        ok(saltation(&["merge", out.to_str().unwrap()], &[]));
        assert_eq!(std::fs::read(out.join("runs.csv")).unwrap(), runs);
        assert_eq!(std::fs::read(out.join("points.csv")).unwrap(), points);
        // The array submitted again: every run is skipped.
        let again = run_array(&file, &out, min, max);
        assert_eq!(
            again,
            [
                "0/4: 2 runs, 2 complete before, 0",
                "1/4: 2 runs, 2 complete before, 0",
                "2/4: 1 runs, 1 complete before, 0",
                "3/4: 1 runs, 1 complete before, 0",
            ]
        );
    }
}

#[test]
fn a_task_with_no_runs_succeeds() {
    let dir = tempfile::tempdir().unwrap();
    let file = sweep_file(dir.path());
    let out = dir.path().join("out");
    let lines = run_array(&file, &out, 0, 7);
    assert_eq!(lines[6], "6/8: 0 runs, 0 complete before, 0");
    assert_eq!(lines[7], "7/8: 0 runs, 0 complete before, 0");
    ok(saltation(&["merge", out.to_str().unwrap()], &[]));
}

fn check_line(env: &[(&str, String)], extra: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let file = sweep_file(dir.path());
    let out = dir.path().join("out");
    let mut args = vec![
        "sweep",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--check",
    ];
    args.extend_from_slice(extra);
    let o = ok(saltation(&args, env));
    let s = String::from_utf8_lossy(&o.stdout).into_owned();
    // `ok: … shard K/N: R runs; DIR is new`: the part up to the shard's run count.
    let last = s.lines().last().unwrap().to_string();
    last.split(';').take(2).collect::<Vec<_>>().join(";")
}

#[test]
fn the_shard_flag_wins_over_the_array_and_outside_an_array_the_sweep_is_whole() {
    assert!(check_line(&task(2, 0, 3), &[]).ends_with("shard 2/4: 1 runs"));
    assert!(check_line(&task(2, 0, 3), &["--shard", "0/1"]).ends_with("shard 0/1: 6 runs"));
    assert!(check_line(&[], &[]).ends_with("shard 0/1: 6 runs"));
    // Only _COUNT (no _MIN/_MAX): task 1 of 3.
    let count_only = [
        ("SLURM_ARRAY_TASK_ID", "1".to_string()),
        ("SLURM_ARRAY_TASK_COUNT", "3".to_string()),
    ];
    assert!(check_line(&count_only, &[]).ends_with("shard 1/3: 2 runs"));
}

#[test]
fn a_broken_array_environment_is_refused_with_the_variable() {
    let dir = tempfile::tempdir().unwrap();
    let file = sweep_file(dir.path());
    let out = dir.path().join("out");
    let args = [
        "sweep",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    let cases: [(&[(&str, &str)], &str); 3] = [
        (
            &[("SLURM_ARRAY_TASK_ID", "2")],
            "SLURM_ARRAY_TASK_ID without SLURM_ARRAY_TASK_MAX or _COUNT",
        ),
        (
            &[("SLURM_ARRAY_TASK_ID", "x"), ("SLURM_ARRAY_TASK_MAX", "3")],
            "SLURM_ARRAY_TASK_ID=x",
        ),
        (
            &[
                ("SLURM_ARRAY_TASK_ID", "1"),
                ("SLURM_ARRAY_TASK_MIN", "2"),
                ("SLURM_ARRAY_TASK_MAX", "3"),
            ],
            "SLURM_ARRAY_TASK_ID=1 < _MIN=2",
        ),
    ];
    for (env, message) in cases {
        let env: Vec<(&str, String)> = env.iter().map(|&(k, v)| (k, v.to_string())).collect();
        let o = saltation(&args, &env);
        assert!(!o.status.success(), "{env:?} accepted");
        assert!(stderr(&o).contains(message), "{env:?}: {}", stderr(&o));
        assert!(
            !out.join("sweep.json").exists(),
            "{env:?} wrote the manifest"
        );
    }
}
