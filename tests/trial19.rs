//! Trial 19 (18 Dec): a hydraulic engineer who will publish a comparison of single- and
//! multi-particle saltation made with saltation runs its sweeps on a one-node Slurm cluster as
//! README.md "Sweeps on a Slurm cluster" (README.md:290-306) and examples/slurm/README.md
//! describe, recomputes `reproduce --quick`'s numbers from independent runs, and checks the
//! records of colliding multi-grain scenes at the extremes of their options against each other.
//!
//! What was tried, by hand, on a one-node cluster started as `tools/slurm-smoke.sh` and
//! /work/shared/SLURM.md do (Debian's slurm-wlm 22.05 and munge, `SLURM_CONF` in a temp dir,
//! `NodeName=<host> NodeAddr=127.0.0.1 CPUs=4`, `slurmctld -D`, `slurmd -D`; stopped by pid):
//! - a sweep of the paper scene (`base = scenes/paper-multi.toml`, `grains.diameter = [0.004,
//!   0.006]`, `duration = [800.0]`, 4 seeds: 8 runs, 2 of them runaways) by
//!   `SALTATION=$PWD/target/release/saltation examples/slurm/submit.sh sweep.toml OUT 4`; after
//!   4 s `scancel <array>_1` (its log: "CANCELLED ... interrupted; the runs completed so far are
//!   kept"; the merge job CANCELLED with "DependencyNeverSatisfied"; no hidden staging
//!   directory left in `OUT/runs/`), then the same command again ("6 of the shard's 8 runs
//!   complete (skipped), 2 to run"): `runs.csv` and `points.csv` equal, byte for byte, those of
//!   `saltation sweep sweep.toml --out whole --threads 2; saltation merge whole`;
//! - `sweep-array.sh` submitted by hand with `--array=1-4`, `3-3`, `5-7%1` and `2-8:3`
//!   (shards 0/3, 1/3, 2/3): each merges to the whole sweep's bytes;
//! - `CPUS_PER_TASK=2 ARRAY_LIMIT=1 examples/slurm/submit.sh examples/slurm/smoke.toml OUT 3`
//!   (log: "2 threads"; one task at a time): the same bytes as the sweep run whole;
//! - two `saltation sweep` processes into the same `--out` at once (a user resubmitting while
//!   the first array still runs): both exit 0, the merge equals the whole sweep's bytes;
//! - a changed sweep file into the finished directory: refused by submit.sh before any sbatch
//!   ("holds a different sweep"); an `OUT_DIR` that is a file, `.` or `/`: refused before any
//!   sbatch; TASKS ` 4`, `4.0`, `-1`, `0`: refused ("must be a positive integer");
//! - `saltation reproduce --quick --out rq`: the C-3 row's means over seeds (mean, p95, largest
//!   SH/D; mean SV/u*; counted hops; collisions) recomputed from `hops.csv` of `saltation run`
//!   of the paper scene at 3 s with seeds 1-6, with and without `[collision]`; the fits of
//!   Eqs. 15-16 refitted by least squares from the report's rows; the multi/single ratios and
//!   their range from the rows; report.md's tables against report.json;
//! - colliding scenes checked against their own files (counts in summary.json against the rows
//!   of hops.csv and collisions.csv, each hop's SH, SL and duration against its trajectory
//!   samples, the hop chain, each hop's `pair_collisions` against collisions.csv, momentum and
//!   kinetic energy of every collision): 45 grains released at one instant under every
//!   integrator; 0.2 mm sand (dopri5, rodas, auto, Verlet with the Newton kick); 5 cm gravel at
//!   u* = 0.5 m/s; u* = 1.02 u*c with the uncapped β; u* = 18 u*c under both responses; the
//!   geometric bed; 2 cm and 0.5 mm grains of different densities mixed, both responses, four
//!   integrators;
//! - thirty bad scene values (duration 0, 1e300, NaN; counts 0 and 1e11; dt_out 1e-300 and -1;
//!   window_max 0 and 1e300; max_collisions 0; a seed of 2^64; empty heights; negative
//!   interval; jitter 1e10; max_repeated_impacts 0; check_interval 0; beta_sigma_ln 0; a
//!   negative beta_constant; repeated or empty seeds, duplicate sweep points): each one line
//!   naming the field, the value and the range, exit status 1.
//!
//! Findings (the two of submit.sh fixed the same day, session 18, and their tests run; the
//! third open, its test ignored: see docs/model.md §5.2, "No resting contact between grains"):
//! - `examples/slurm/submit.sh examples/slurm/smoke.toml '/tmp/t19/sl/pct%jx' 2` (an OUT_DIR
//!   with a `%`) checks, queues and prints "13 14", exit 0; every array task then fails at
//!   launch (`scontrol show job 13`: "JobState=FAILED Reason=JobLaunchFailure",
//!   "StdOut=/tmp/t19/sl/pct13x/logs/sweep-13_1.out"; slurmd.log: "Could not open stdout file
//!   /tmp/t19/sl/pct16x/logs/sweep-13_0.out: No such file or directory") and the merge is
//!   cancelled: sbatch expands `%j` inside the directory part of `--output=$out/logs/...`.
//!   README.md:296-298 says submit.sh checks "before queueing anything", and the script refuses
//!   a binary path with a comma for the same kind of reason (submit.sh:40-42); expected: the
//!   `%` escaped as `%%` or the OUT_DIR refused before queueing (test
//!   `submit_sh_out_dir_with_a_percent_sign`, with a stand-in sbatch);
//! - `examples/slurm/submit.sh SWEEP OUT 99999999999999999999` prints "submit.sh: line 51: [:
//!   99999999999999999999: integer expression expected", passes `--array=0-7766279631452241918`
//!   to sbatch (bash's arithmetic wraps) and reports "array job … (99999999999999999999
//!   tasks…)", exit 0; 18446744073709551620 wraps to a 4-task array `0-3`. submit.sh:29-31
//!   refuses every other TASKS that is not a positive integer with "TASKS = '…': must be a
//!   positive integer" before anything is queued (test
//!   `submit_sh_tasks_beyond_bash_integers_refused`, with a stand-in sbatch).
//! - 24 grains, 2 cm of s = 2.65 and 0.5 mm of s = 1.08 alternating, released at t = 0 (the
//!   scene of `mixed_sizes_collide_consistently`) under `[collision] model = "geometric"`,
//!   `beta_max = 1.0`, dopri5, 0.6 s: `saltation run` exits 0 after 433 s of wall time with
//!   "138621 hops (112467 counted), 131561 grain-grain collisions"; 138 545 of the hops are the
//!   0.5 mm grain 23 bouncing between the bed and the 2 cm grain 0 in 1.0e-6 s from t = 0.42724
//!   s (125 949 collisions of that pair, median counted-hop duration 3.1e-12 s, median SH/D
//!   5.9e-10), so `stats.sh_over_d` (n 112 467, median 5.9e-10) is the chatter's, with no note
//!   or error; docs/model.md:1276-1293 says such a lasting contact is "reported as having met
//!   a lasting contact (`SimError::LastingContact` ...)". The two grains alone (their states at
//!   0.4265 s as a `list` release) finish at duration 7.455e-4 s (5 hops, 5 collisions) and do
//!   not finish within 8 s at 7.46e-4 s nor within 25 s at 1e-3 s (test
//!   `pinned_fine_grain_chatter_is_reported`, which was ignored; fixed in the next session, 18 Dec
//!   session 19: the run takes 2.8 s, reports two lasting contacts and counts 19 hops, none
//!   of the chatter; docs/model.md §5.2, "Lasting contacts in a run that completes").
//!
//! Held up: everything else above: the merges after `scancel` and resubmission, offset,
//! single, throttled and stepped arrays and concurrent sweeps byte for byte; submit.sh's checks
//! before queueing; the reproduction's C-3 row, fits, ratios and report.md tables recomputed;
//! every record of every colliding scene above (the paper response lets a pair pass through
//! each other after a collision, 98 % of the contact distance for two 2 cm grains, which
//! docs/model.md:962-964 documents: "the two may still approach geometrically"); the bad values'
//! one-line refusals. The tests that need Slurm
//! (`slurm_cancel_and_resubmit_merges_to_the_whole_sweep`,
//! `slurm_hand_submitted_ranges_merge_to_the_whole_sweep`) pass with a printed note when
//! `sbatch` or a running cluster is not there (CI's test command runs without one).

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::cli::{
    bin, f, is_contact_hop, ok, refused, rows, run_within, s, saltation, stderr, summary, write,
    Row,
};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn root(p: &str) -> PathBuf {
    Path::new(ROOT).join(p)
}

fn is_true(r: &Row, k: &str) -> bool {
    r[k] == "true"
}

// ---------------------------------------------------------------------------------------
// Slurm: a running cluster, or a stand-in sbatch that records its arguments
// ---------------------------------------------------------------------------------------

/// Whether `sbatch` is on PATH and a cluster answers with an idle (or busy) node.
fn cluster_up() -> bool {
    let has = |c: &str, a: &[&str]| {
        Command::new(c)
            .args(a)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
    };
    if has("sbatch", &["--version"]).is_none() {
        println!("trial19: `sbatch --version` failed (no sbatch, or no Slurm configuration): skipped (needs a Slurm cluster)");
        return false;
    }
    let ping = has("scontrol", &["ping"]).unwrap_or_default();
    let state = has("sinfo", &["-h", "-o", "%T"]).unwrap_or_default();
    let up = ping.contains("is UP") && ["idle", "mix", "alloc"].iter().any(|w| state.contains(w));
    if !up {
        println!("trial19: no running Slurm cluster (scontrol ping / sinfo): skipped");
    }
    up
}

/// Waits until none of the jobs is in the queue (or the deadline passes: then panics).
fn wait_jobs(ids: &[String], secs: u64) {
    let end = Instant::now() + Duration::from_secs(secs);
    loop {
        let o = Command::new("squeue")
            .args(["-h", "-o", "%i", "-j", &ids.join(",")])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        if text.trim().is_empty() {
            return;
        }
        assert!(Instant::now() < end, "jobs still queued: {text}");
        std::thread::sleep(Duration::from_millis(300));
    }
}

fn submit(args: &[&str], path: Option<&str>) -> Output {
    let mut c = Command::new("bash");
    c.arg(root("examples/slurm/submit.sh"))
        .args(args)
        .env("SALTATION", env!("CARGO_BIN_EXE_saltation"));
    if let Some(p) = path {
        c.env("PATH", p);
    }
    c.output().unwrap()
}

/// A directory holding a stand-in `sbatch` that appends its arguments (one per line, then a
/// `--` line) to `log` and prints a job id; returns the PATH to use and the log.
fn fake_sbatch(dir: &Path) -> (String, PathBuf) {
    let d = dir.join("fakebin");
    std::fs::create_dir_all(&d).unwrap();
    let log = dir.join("sbatch.log");
    let script = format!(
        "#!/bin/bash\nfor a in \"$@\"; do printf '%s\\n' \"$a\" >> '{}'; done\necho -- >> '{}'\necho 4242\n",
        log.display(),
        log.display()
    );
    let p = d.join("sbatch");
    std::fs::write(&p, script).unwrap();
    Command::new("chmod").arg("+x").arg(&p).status().unwrap();
    let path = format!(
        "{}:{}",
        d.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    (path, log)
}

fn sbatch_args(log: &Path) -> Vec<String> {
    std::fs::read_to_string(log)
        .unwrap_or_default()
        .lines()
        .map(str::to_string)
        .collect()
}

/// A sweep of the paper scene over two grain sizes × `seeds`, `duration` s a grain.
fn paper_sweep(dir: &Path, duration: f64, seeds: u32) -> PathBuf {
    write(
        dir,
        "sweep.toml",
        &format!(
            "base = \"{}\"\nseeds = {seeds}\n[axes]\n\"grains.diameter\" = [0.004, 0.006]\nduration = [{duration:?}]\n",
            root("scenes/paper-multi.toml").display()
        ),
    )
}

fn whole(sweep: &Path, out: &Path) {
    ok(&saltation(&[
        "sweep",
        s(sweep),
        "--out",
        s(out),
        "--shard",
        "0/1",
    ]));
    ok(&saltation(&["merge", s(out)]));
}

fn same_merge(a: &Path, b: &Path) {
    for f in ["runs.csv", "points.csv"] {
        let x = std::fs::read(a.join(f)).unwrap_or_else(|e| panic!("{}: {e}", a.join(f).display()));
        let y = std::fs::read(b.join(f)).unwrap();
        assert!(
            x == y,
            "{f} of {} differs from {}",
            a.display(),
            b.display()
        );
    }
}

/// README.md:299-303 ("the merged `runs.csv` and `points.csv` are byte for byte those of the
/// sweep run whole. To resume after a failure, ... submit the same command again") and
/// examples/slurm/README.md:48 ("A killed task (time limit, `scancel`) loses only the runs
/// it had in progress"). Done: submit.sh of a 6-run sweep in 3 tasks, `scancel` of task 1 after
/// 1 s, wait, the same submit.sh again, wait; compared with the sweep run whole. Seen by hand
/// (8 runs, 4 tasks, 800 s a grain): equal bytes, no staging directory left. Needs a cluster:
/// passes with a note without one.
#[test]
fn slurm_cancel_and_resubmit_merges_to_the_whole_sweep() {
    if !cluster_up() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let sweep = paper_sweep(tmp.path(), 150.0, 3);
    let out = tmp.path().join("slurm");
    let o = submit(&[s(&sweep), s(&out), "3"], None);
    ok(&o);
    let ids: Vec<String> = String::from_utf8_lossy(&o.stdout)
        .split_whitespace()
        .map(str::to_string)
        .collect();
    assert_eq!(ids.len(), 2, "{}", stderr(&o));
    std::thread::sleep(Duration::from_millis(1000));
    Command::new("scancel")
        .arg(format!("{}_1", ids[0]))
        .status()
        .unwrap();
    wait_jobs(&ids, 60);
    // No hidden staging directory is left among the runs, and nothing was merged.
    for e in std::fs::read_dir(out.join("runs")).unwrap() {
        let n = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!n.starts_with('.'), "left behind: {n}");
    }
    let o = submit(&[s(&sweep), s(&out), "3"], None);
    ok(&o);
    let ids2: Vec<String> = String::from_utf8_lossy(&o.stdout)
        .split_whitespace()
        .map(str::to_string)
        .collect();
    wait_jobs(&ids2, 60);
    let w = tmp.path().join("whole");
    whole(&sweep, &w);
    same_merge(&out, &w);
}

/// examples/slurm/README.md:38-40 ("The array must be a range (`0-7`, `1-8`, or with a step,
/// `0-14:2`): a task's shard is its place in the range") and the hand submission in
/// sweep-array.sh:3-4. Done: `sbatch --array=R sweep-array.sh SWEEP OUT` for R = 1-4, 3-3,
/// 5-7%1 and 2-8:3, then `saltation merge OUT`; each equals the sweep run whole (seen by hand
/// the same). Needs a cluster: passes with a note without one.
#[test]
fn slurm_hand_submitted_ranges_merge_to_the_whole_sweep() {
    if !cluster_up() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let sweep = paper_sweep(tmp.path(), 2.0, 4);
    let w = tmp.path().join("whole");
    whole(&sweep, &w);
    let mut ids = Vec::new();
    let mut outs = Vec::new();
    for (k, arr) in ["1-4", "3-3", "5-7%1", "2-8:3"].iter().enumerate() {
        let o = tmp.path().join(format!("a{k}"));
        std::fs::create_dir_all(o.join("logs")).unwrap();
        let r = Command::new("sbatch")
            .args([
                "--parsable",
                &format!("--array={arr}"),
                &format!("--export=ALL,SALTATION={}", env!("CARGO_BIN_EXE_saltation")),
                &format!("--output={}/logs/s-%A_%a.out", o.display()),
            ])
            .arg(root("examples/slurm/sweep-array.sh"))
            .arg(&sweep)
            .arg(&o)
            .output()
            .unwrap();
        ok(&r);
        let id = String::from_utf8_lossy(&r.stdout).trim().to_string();
        ids.push(id.split(';').next().unwrap().to_string());
        outs.push(o);
    }
    wait_jobs(&ids, 60);
    for o in &outs {
        ok(&saltation(&["merge", s(o)]));
        same_merge(o, &w);
    }
}

/// README.md:296-298 ("It checks the sweep (and that `OUT_DIR` holds no other sweep) and the
/// merge options ... before queueing anything") and submit.sh:29-31. Done with a stand-in
/// sbatch: a changed sweep into a finished directory, an OUT_DIR that is a file, `.`, a
/// misspelt `--fit`, TASKS ` 4`, `4.0`, `-1`, `0`, `07`. Expected and seen: a non-zero exit
/// and no sbatch call for each; then a good submission calls sbatch twice (array, merge) with
/// the array `0-2`, `--cpus-per-task=1` and the merge `--dependency=afterok:4242`.
#[test]
fn submit_sh_checks_before_queueing() {
    let tmp = tempfile::tempdir().unwrap();
    let (path, log) = fake_sbatch(tmp.path());
    let sweep = paper_sweep(tmp.path(), 1.0, 2);
    let done = tmp.path().join("done");
    whole(&sweep, &done);
    let other = write(
        tmp.path(),
        "other.toml",
        &std::fs::read_to_string(&sweep)
            .unwrap()
            .replace("seeds = 2", "seeds = 3"),
    );
    let file = write(tmp.path(), "afile", "x");
    let cases: Vec<Vec<String>> = vec![
        vec![s(&other).into(), s(&done).into(), "2".into()],
        vec![s(&sweep).into(), s(&file).into(), "2".into()],
        vec![s(&sweep).into(), s(tmp.path()).into(), "2".into()],
        vec![
            s(&sweep).into(),
            s(&tmp.path().join("n1")).into(),
            "2".into(),
            "--fit".into(),
            "stats.sh_over_d.meen".into(),
        ],
        vec![
            s(&sweep).into(),
            s(&tmp.path().join("n2")).into(),
            " 4".into(),
        ],
        vec![
            s(&sweep).into(),
            s(&tmp.path().join("n3")).into(),
            "4.0".into(),
        ],
        vec![
            s(&sweep).into(),
            s(&tmp.path().join("n4")).into(),
            "-1".into(),
        ],
        vec![
            s(&sweep).into(),
            s(&tmp.path().join("n5")).into(),
            "0".into(),
        ],
        vec![
            s(&sweep).into(),
            s(&tmp.path().join("n6")).into(),
            "07".into(),
        ],
    ];
    for c in &cases {
        let a: Vec<&str> = c.iter().map(String::as_str).collect();
        let o = submit(&a, Some(&path));
        assert!(!o.status.success(), "{a:?} accepted: {}", stderr(&o));
        assert!(sbatch_args(&log).is_empty(), "{a:?}: sbatch was called");
        assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    }
    let out = tmp.path().join("good");
    let o = submit(&[s(&sweep), s(&out), "3"], Some(&path));
    ok(&o);
    assert_eq!(String::from_utf8_lossy(&o.stdout).trim(), "4242 4242");
    let args = sbatch_args(&log);
    assert_eq!(args.iter().filter(|a| *a == "--").count(), 2, "{args:?}");
    assert!(args.contains(&"--array=0-2".to_string()), "{args:?}");
    assert!(args.contains(&"--cpus-per-task=1".to_string()), "{args:?}");
    assert!(
        args.contains(&"--dependency=afterok:4242".to_string()),
        "{args:?}"
    );
    assert!(out.join("logs").is_dir());
}

/// Finding. Done: `submit.sh SWEEP '<tmp>/pct%jx' 2` with a stand-in sbatch (by hand with the
/// real cluster: "13 14", exit 0, then every task "JobState=FAILED Reason=JobLaunchFailure",
/// slurmd.log "Could not open stdout file /tmp/t19/sl/pct16x/logs/sweep-13_0.out: No such file
/// or directory", the merge cancelled). Expected (README.md:296-298, "checks ... before
/// queueing anything"; examples/slurm/README.md:17-18 "Logs are in `DIR/logs/`"): the OUT_DIR
/// refused before queueing, or its `%` escaped as `%%` in `--output` so that the logs land in
/// `OUT_DIR/logs/`. Seen: `--output=<tmp>/pct%jx/logs/sweep-%A_%a.out` passed as is.
#[test]
fn submit_sh_out_dir_with_a_percent_sign() {
    let tmp = tempfile::tempdir().unwrap();
    let (path, log) = fake_sbatch(tmp.path());
    let sweep = paper_sweep(tmp.path(), 1.0, 2);
    let out = tmp.path().join("pct%jx");
    let o = submit(&[s(&sweep), s(&out), "2"], Some(&path));
    let args = sbatch_args(&log);
    if o.status.success() {
        let escaped = format!("{}/logs/", out.display()).replace('%', "%%");
        let outputs: Vec<&String> = args.iter().filter(|a| a.starts_with("--output=")).collect();
        assert_eq!(outputs.len(), 2, "{args:?}");
        for a in outputs {
            assert!(
                a["--output=".len()..].starts_with(&escaped),
                "{a}: sbatch expands the % in the directory (expected it as {escaped})"
            );
        }
    } else {
        assert!(args.is_empty(), "refused after calling sbatch: {args:?}");
    }
}

/// Found while fixing the `%` case (session 18): sbatch processes no replacement symbol at all
/// in an `--output` path holding a backslash (man sbatch: "\\ Do not process any of the
/// replacement symbols"), so every task of the array would write one `sweep-%A_%a.out`.
/// Expected: such an OUT_DIR refused with exit 2 before sbatch is called or anything is made.
#[test]
fn submit_sh_out_dir_with_a_backslash_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let (path, log) = fake_sbatch(tmp.path());
    let sweep = paper_sweep(tmp.path(), 1.0, 2);
    let out = tmp.path().join("back\\slash");
    let o = submit(&[s(&sweep), s(&out), "2"], Some(&path));
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("has a backslash"), "{err}");
    assert!(sbatch_args(&log).is_empty(), "sbatch called");
    assert!(!out.exists(), "OUT_DIR made");
}

/// Finding. Done: `submit.sh SWEEP OUT 99999999999999999999` (and 18446744073709551620) with a
/// stand-in sbatch. Expected (submit.sh:29-31: TASKS "must be a positive integer", refused with
/// exit 2 before anything is queued; README.md:292): a TASKS no array can have refused the
/// same way, without calling sbatch. Seen: "line 51: [: 99999999999999999999: integer
/// expression expected", `--array=0-7766279631452241918` given to sbatch, exit 0; and
/// `--array=0-3` for 18446744073709551620 "tasks".
#[test]
fn submit_sh_tasks_beyond_bash_integers_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let (path, log) = fake_sbatch(tmp.path());
    let sweep = paper_sweep(tmp.path(), 1.0, 2);
    for (k, t) in ["99999999999999999999", "18446744073709551620"]
        .iter()
        .enumerate()
    {
        let out = tmp.path().join(format!("o{k}"));
        let o = submit(&[s(&sweep), s(&out), t], Some(&path));
        let err = stderr(&o);
        assert!(!err.contains("integer expression expected"), "{err}");
        assert!(!o.status.success(), "TASKS = {t} accepted: {err}");
        assert!(
            sbatch_args(&log).is_empty(),
            "TASKS = {t}: {:?}",
            sbatch_args(&log)
        );
        assert!(err.contains("TASKS"), "{err}");
    }
}

/// README.md:302-303 ("submit the same command again: complete runs are skipped"): a user
/// resubmitting while the first array still runs has two processes on the same runs. Done: two
/// `saltation sweep SWEEP --out DIR --threads 1` started 0.3 s apart. Expected and seen: both
/// exit 0, no hidden staging directory left, and the merge equals the sweep run whole.
#[test]
fn two_sweeps_into_one_directory_at_once() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = paper_sweep(tmp.path(), 60.0, 3);
    let out = tmp.path().join("conc");
    let spawn = || {
        bin()
            .args(["sweep", s(&sweep), "--out", s(&out), "--threads", "1"])
            .args(["--shard", "0/1"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let a = spawn();
    std::thread::sleep(Duration::from_millis(300));
    let b = spawn();
    for c in [a, b] {
        let o = c.wait_with_output().unwrap();
        ok(&o);
    }
    for e in std::fs::read_dir(out.join("runs")).unwrap() {
        let n = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!n.starts_with('.'), "left behind: {n}");
    }
    ok(&saltation(&["merge", s(&out)]));
    let w = tmp.path().join("whole");
    whole(&sweep, &w);
    same_merge(&out, &w);
}

// ---------------------------------------------------------------------------------------
// The reproduction, recomputed
// ---------------------------------------------------------------------------------------

fn p95(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let pos = 0.95 * (v.len() - 1) as f64;
    let i = pos.floor() as usize;
    let fr = pos - i as f64;
    if i + 1 < v.len() {
        v[i] + fr * (v[i + 1] - v[i])
    } else {
        v[i]
    }
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + 1e-300
}

fn quick_report(dir: &Path) -> serde_json::Value {
    let out = dir.join("rq");
    ok(&saltation(&["reproduce", "--quick", "--out", s(&out)]));
    common::cli::json(&out.join("report.json"))
}

/// docs/model.md:1570-1576 (the matrix is a sweep of the paper scene, multi and single, "seeds
/// 1–6 by default"; `--quick`: "3 s each"), 1581-1583 (per run over the counted hops of all
/// 30 grains: SH/D mean, 95th percentile and largest hop, SV/u* mean; per condition the mean
/// over its successful seeds). Done: `reproduce --quick`, and `saltation run` of
/// scenes/paper-multi.toml at duration 3 with `--seed 1..6`, with its `[collision]` and
/// without it; the statistics from hops.csv. Expected and seen: the report's C-3 row equal to
/// 1e-9 (its `hops` the counted hops summed, its `collisions` the collisions.csv rows summed).
#[test]
fn reproduce_quick_c3_row_from_independent_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let rep = quick_report(tmp.path());
    let c3 = rep["runs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["label"] == "C-3")
        .unwrap()
        .clone();
    let base = std::fs::read_to_string(root("scenes/paper-multi.toml"))
        .unwrap()
        .replace("duration = 10.0", "duration = 3.0");
    assert!(base.contains("duration = 3.0"));
    let single = base.split("[collision]").next().unwrap().to_string()
        + "[integrator]\nmethod = \"dopri5\"\nrtol = 1e-6\n";
    let multi = write(tmp.path(), "m.toml", &base);
    let single = write(tmp.path(), "s.toml", &single);
    let (d, us) = (0.006, 0.0429);
    for (kind, scene) in [("multi", &multi), ("single", &single)] {
        let (mut mean, mut q, mut mx, mut sv, mut hops, mut coll) = (0.0, 0.0, 0.0, 0.0, 0, 0);
        for seed in 1..=6 {
            let out = tmp.path().join(format!("{kind}{seed}"));
            ok(&saltation(&[
                "run",
                s(scene),
                "--seed",
                &seed.to_string(),
                "--out",
                s(&out),
            ]));
            let h: Vec<Row> = rows(&out.join("hops.csv"))
                .into_iter()
                .filter(|r| is_true(r, "counted"))
                .collect();
            let sh: Vec<f64> = h.iter().map(|r| f(r, "sh") / d).collect();
            mean += sh.iter().sum::<f64>() / sh.len() as f64 / 6.0;
            mx += sh.iter().cloned().fold(f64::MIN, f64::max) / 6.0;
            q += p95(sh.clone()) / 6.0;
            sv += h.iter().map(|r| f(r, "sv") / us).sum::<f64>() / h.len() as f64 / 6.0;
            hops += h.len() as u64;
            if kind == "multi" {
                coll += rows(&out.join("collisions.csv")).len() as u64;
            }
        }
        let r = &c3[kind];
        for (k, v) in [
            ("sh_mean", mean),
            ("sh_p95", q),
            ("sh_max", mx),
            ("sv_mean", sv),
        ] {
            let got = r[k].as_f64().unwrap();
            assert!(
                close(got, v, 1e-9),
                "C-3 {kind} {k}: report {got}, recomputed {v}"
            );
        }
        assert_eq!(r["hops"].as_u64().unwrap(), hops, "{kind} hops");
        assert_eq!(r["collisions"].as_u64().unwrap(), coll, "{kind} collisions");
    }
}

/// Least squares of ln y = ln a + b ln D* + c ln T* by the normal equations (Gauss-Jordan).
fn fit(xs: &[(f64, f64, f64)]) -> [f64; 3] {
    let mut m = [[0.0f64; 4]; 3];
    for &(ds, ts, y) in xs {
        let r = [1.0, ds.ln(), ts.ln()];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += r[i] * r[j];
            }
            m[i][3] += r[i] * y.ln();
        }
    }
    for c in 0..3 {
        let p = (c..3)
            .max_by(|&a, &b| m[a][c].abs().total_cmp(&m[b][c].abs()))
            .unwrap();
        m.swap(c, p);
        for r in 0..3 {
            if r != c {
                let k = m[r][c] / m[c][c];
                for j in 0..4 {
                    m[r][j] -= k * m[c][j];
                }
            }
        }
    }
    [
        (m[0][3] / m[0][0]).exp(),
        m[1][3] / m[1][1],
        m[2][3] / m[2][2],
    ]
}

/// docs/model.md:1585-1587 ("the multi/single ratios are per condition the ratio of its two
/// means, averaged over the matrix"), 1594-1596 (the fits of the conditions' means), 1632-1640
/// (`lead`: Eq. 15 over the single p95); report.md: "every number here is in `report.json`".
/// Done: from `reproduce --quick`'s report.json rows, the fits of all four statistics, multi and
/// single, by an independent least squares; the ratios' mean, min and max; the range of Eq. 15
/// over the single p95 over the matrix; report.md's rows against report.json. Expected and seen:
/// equal to 1e-9 (fits 1e-8), and the rows printed as report.md prints them.
#[test]
fn reproduce_quick_report_recomputed_from_its_rows() {
    let tmp = tempfile::tempdir().unwrap();
    let rep = quick_report(tmp.path());
    let md = std::fs::read_to_string(tmp.path().join("rq/report.md")).unwrap();
    let m: Vec<&serde_json::Value> = rep["runs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["in_matrix"] == true)
        .collect();
    assert_eq!(m.len(), 8);
    let g = |r: &serde_json::Value, side: &str, k: &str| r[side][k].as_f64().unwrap();
    for (fk, side) in [("fits", "multi"), ("fits_single", "single")] {
        for k in ["sh_mean", "sh_p95", "sh_max", "sv_mean"] {
            let pts: Vec<(f64, f64, f64)> = m
                .iter()
                .map(|r| {
                    (
                        r["d_star"].as_f64().unwrap(),
                        r["t_star"].as_f64().unwrap(),
                        g(r, side, k),
                    )
                })
                .collect();
            let ours = fit(&pts);
            let theirs = &rep[fk][k];
            for (i, c) in ["a", "b", "c"].iter().enumerate() {
                let t = theirs[c].as_f64().unwrap();
                assert!(
                    (ours[i] - t).abs() <= 1e-8 * t.abs().max(1.0),
                    "{fk}.{k}.{c}: report {t}, refitted {}",
                    ours[i]
                );
            }
        }
    }
    let labels = [
        ("sh_mean", "SH mean"),
        ("sh_p95", "SH p95"),
        ("sh_max", "SH max"),
        ("sv_mean", "SV mean"),
    ];
    for (k, label) in labels {
        let rat: Vec<f64> = m
            .iter()
            .map(|r| g(r, "multi", k) / g(r, "single", k))
            .collect();
        let mean = rat.iter().sum::<f64>() / rat.len() as f64;
        let lo = rat.iter().cloned().fold(f64::MAX, f64::min);
        let hi = rat.iter().cloned().fold(f64::MIN, f64::max);
        let sv = &rep["single_vs_multi"][k];
        assert!(close(sv["mean"].as_f64().unwrap(), mean, 1e-9), "{k} mean");
        assert!(close(sv["min"].as_f64().unwrap(), lo, 1e-9), "{k} min");
        assert!(close(sv["max"].as_f64().unwrap(), hi, 1e-9), "{k} max");
        let ci = &sv["ci"];
        let row = format!(
            "| {label} | {:.3} | [{:.3}, {:.3}] | {:.3} | {:.3} |",
            mean,
            ci["lo"].as_f64().unwrap(),
            ci["hi"].as_f64().unwrap(),
            lo,
            hi
        );
        assert!(md.contains(&row), "report.md lacks {row}");
    }
    let e15: Vec<f64> = m
        .iter()
        .map(|r| {
            1.112
                * r["d_star"].as_f64().unwrap().powf(0.325)
                * r["t_star"].as_f64().unwrap().powf(0.511)
                / g(r, "single", "sh_p95")
        })
        .collect();
    let lead = rep["lead"]["matrix_eq15_over_single_p95"]
        .as_array()
        .unwrap();
    let lo = e15.iter().cloned().fold(f64::MAX, f64::min);
    let hi = e15.iter().cloned().fold(f64::MIN, f64::max);
    assert!(close(lead[0].as_f64().unwrap(), lo, 1e-9));
    assert!(close(lead[1].as_f64().unwrap(), hi, 1e-9));
    assert!(
        md.contains(&format!("({lo:.2}–{hi:.2} over the matrix)")),
        "lead range"
    );
    let f = &rep["fits"]["sh_mean"];
    let row = format!(
        "| SH/D, mean over hops | {:.3} ± {:.3} |",
        f["a"].as_f64().unwrap(),
        f["se_a"].as_f64().unwrap()
    );
    assert!(md.contains(&row), "report.md lacks {row}");
}

// ---------------------------------------------------------------------------------------
// Records of colliding runs against each other, at the extremes
// ---------------------------------------------------------------------------------------

/// Checks one run's files against each other; returns what disagrees.
fn check_run(out: &Path, diam: &dyn Fn(usize) -> f64, crest: f64, dt_out: f64) -> Vec<String> {
    let mut bad = Vec::new();
    let sm = summary(out);
    let h = rows(&out.join("hops.csv"));
    let counted: Vec<&Row> = h.iter().filter(|r| is_true(r, "counted")).collect();
    let c = &sm["counters"];
    if c["hops"].as_u64().unwrap() as usize != h.len() {
        bad.push(format!("hops {} vs {} rows", c["hops"], h.len()));
    }
    if c["hops_counted"].as_u64().unwrap() as usize != counted.len() {
        bad.push(format!(
            "hops_counted {} vs {}",
            c["hops_counted"],
            counted.len()
        ));
    }
    if !counted.is_empty() {
        let st = &sm["stats"]["sh_over_d"];
        let mean = counted
            .iter()
            .map(|r| f(r, "sh") / diam(f(r, "particle") as usize))
            .sum::<f64>()
            / counted.len() as f64;
        if st["n"].as_u64().unwrap() as usize != counted.len()
            || !close(st["mean"].as_f64().unwrap(), mean, 1e-9)
        {
            bad.push(format!(
                "stats.sh_over_d {st} vs mean {mean} n {}",
                counted.len()
            ));
        }
    }
    for r in &h {
        if (f(r, "duration") - (f(r, "t_impact") - f(r, "t_takeoff"))).abs() > 1e-12 {
            bad.push(format!("duration of {:?}", (&r["particle"], &r["hop"])));
        }
        if (f(r, "sl") - (f(r, "x_impact") - f(r, "x_takeoff"))).abs() > 1e-12 {
            bad.push(format!("sl of {:?}", (&r["particle"], &r["hop"])));
        }
    }
    let n = h
        .iter()
        .map(|r| f(r, "particle") as usize)
        .max()
        .unwrap_or(0)
        + 1;
    let mut by: Vec<Vec<&Row>> = vec![Vec::new(); n];
    for r in &h {
        by[f(r, "particle") as usize].push(r);
    }
    for (g, hs) in by.iter_mut().enumerate() {
        hs.sort_by(|a, b| f(a, "hop").total_cmp(&f(b, "hop")));
        for w in hs.windows(2) {
            if (f(w[1], "t_takeoff") - f(w[0], "t_impact")).abs() > 1e-12 {
                bad.push(format!(
                    "grain {g}: hop chain broken at hop {}",
                    w[1]["hop"]
                ));
            }
        }
    }
    let cp = out.join("collisions.csv");
    if cp.exists() {
        let cs = rows(&cp);
        if sm["collisions"]["count"].as_u64().unwrap() as usize != cs.len() {
            bad.push(format!(
                "collisions {} vs {} rows",
                sm["collisions"]["count"],
                cs.len()
            ));
        }
        for r in &cs {
            let (ma, mb) = (f(r, "m_a"), f(r, "m_b"));
            for (a, b) in [("ua", "ub"), ("wa", "wb")] {
                let before = ma * f(r, &format!("{a}_before")) + mb * f(r, &format!("{b}_before"));
                let after = ma * f(r, &format!("{a}_after")) + mb * f(r, &format!("{b}_after"));
                let scale = ma * f(r, "ua_before").hypot(f(r, "wa_before"))
                    + mb * f(r, "ub_before").hypot(f(r, "wb_before"));
                if (after - before).abs() > 1e-9 * scale {
                    bad.push(format!("momentum {a}/{b} at t = {}", r["t"]));
                }
            }
            let ke = 0.5 * ma * (f(r, "ua_before").powi(2) + f(r, "wa_before").powi(2))
                + 0.5 * mb * (f(r, "ub_before").powi(2) + f(r, "wb_before").powi(2));
            if !close(ke, f(r, "ke_before"), 1e-9) {
                bad.push(format!("ke_before at t = {}", r["t"]));
            }
        }
        for (g, hs) in by.iter().enumerate() {
            let mine: Vec<f64> = cs
                .iter()
                .filter(|r| f(r, "a") as usize == g || f(r, "b") as usize == g)
                .map(|r| f(r, "t"))
                .collect();
            for r in hs {
                let (t0, t1) = (f(r, "t_takeoff"), f(r, "t_impact"));
                let tol = (1e-12f64).min(1e-3 * (t1 - t0));
                let k = mine
                    .iter()
                    .filter(|&&t| t >= t0 - tol && t <= t1 + tol)
                    .count();
                if k as f64 != f(r, "pair_collisions") {
                    bad.push(format!(
                        "grain {g} hop {}: pair_collisions {} vs {k}",
                        r["hop"], r["pair_collisions"]
                    ));
                }
            }
        }
    }
    let tp = out.join("trajectories.csv");
    if tp.exists() {
        let mut samples: Vec<Vec<(f64, f64, f64)>> = vec![Vec::new(); n];
        let mut rdr = csv::Reader::from_path(&tp).unwrap();
        for rec in rdr.records() {
            let rec = rec.unwrap();
            let p: usize = rec[0].parse().unwrap();
            if p < n {
                let v: Vec<f64> = (1..6).map(|i| rec[i].parse().unwrap()).collect();
                samples[p].push((v[0], v[2], v[3].hypot(v[4])));
            }
        }
        for (g, hs) in by.iter().enumerate() {
            let sg = &samples[g];
            let vmax = sg.iter().map(|s| s.2).fold(0.0, f64::max);
            for r in hs {
                let (t0, t1, sh) = (f(r, "t_takeoff"), f(r, "t_impact"), f(r, "sh"));
                let zs: Vec<f64> = sg
                    .iter()
                    .filter(|s| s.0 >= t0 && s.0 <= t1)
                    .map(|s| s.1 - diam(g) / 2.0 - crest)
                    .collect();
                if zs.is_empty() {
                    continue;
                }
                let mx = zs.iter().cloned().fold(f64::MIN, f64::max);
                if mx > sh + 1e-9 || sh - mx > 2.0 * vmax * dt_out + 1e-9 {
                    bad.push(format!(
                        "grain {g} hop {}: sh {sh}, samples' max {mx}",
                        r["hop"]
                    ));
                }
            }
        }
    }
    bad
}

struct Scene<'a> {
    d: f64,
    rho: f64,
    u_star: f64,
    depth: f64,
    n: usize,
    method: &'a str,
    model: &'a str,
    beta_max: Option<f64>,
    duration: f64,
    dt_out: f64,
    u_crit: Option<f64>,
    bed: &'a str,
    /// (diameter, density) of grain i, when the grains differ.
    own: Option<fn(usize) -> (f64, f64)>,
    dx: f64,
}

impl Default for Scene<'_> {
    fn default() -> Self {
        Scene {
            d: 0.006,
            rho: 1080.0,
            u_star: 0.0429,
            depth: 0.05,
            n: 30,
            method: "dopri5",
            model: "paper",
            beta_max: Some(1.0),
            duration: 0.4,
            dt_out: 1e-4,
            u_crit: None,
            bed: "stochastic",
            own: None,
            dx: 1.3 * 0.006,
        }
    }
}

/// Writes and runs the scene (every grain released at t = 0, three heights, `dx` apart in
/// columns) and checks its files; panics with what disagrees.
fn run_and_check(dir: &Path, name: &str, sc: &Scene) {
    let mut g = String::new();
    for i in 0..sc.n {
        let x = (i / 3) as f64 * sc.dx;
        g += &format!(
            "[[grains.release.grain]]\nt = 0.0\nx = {x:?}\nheight = {:?}\n",
            [0.5, 2.0, 3.5][i % 3]
        );
        if let Some(own) = sc.own {
            let (d, r) = own(i);
            g += &format!("diameter = {d:?}\ndensity = {r:?}\n");
        }
    }
    let integ = match sc.method {
        "rk4" => "method = \"rk4\"\ndt = 1e-4".to_string(),
        "verlet" => "method = \"verlet\"\ndt = 1e-4".to_string(),
        "verlet-newton" => "method = \"verlet\"\ndt = 1e-4\nimplicit = \"newton\"".to_string(),
        m => format!("method = \"{m}\"\nrtol = 1e-6"),
    };
    let text = format!(
        "seed = 5\nduration = {:?}\n[flow]\nshear_velocity = {:?}\ndepth = {:?}\n{}\n[grains]\ndiameter = {:?}\ndensity = {:?}\n[grains.release]\nschedule = \"list\"\n{g}\n[bed]\nmodel = \"{}\"\ndiameter = {:?}\n[collision]\nmodel = \"{}\"\n{}\n[integrator]\n{integ}\n[output]\ntrajectories = true\ndt_out = {:?}\n",
        sc.duration,
        sc.u_star,
        sc.depth,
        sc.u_crit
            .map(|u| format!("critical_shear_velocity = {u:?}"))
            .unwrap_or_default(),
        sc.d,
        sc.rho,
        sc.bed,
        sc.d,
        sc.model,
        sc.beta_max
            .map(|b| format!("beta_max = {b:?}"))
            .unwrap_or_default(),
        sc.dt_out
    );
    let scene = write(dir, &format!("{name}.toml"), &text);
    let out = dir.join(name);
    let o = saltation(&["run", s(&scene), "--out", s(&out)]);
    ok(&o);
    let crest = 0.2 * sc.d;
    let diam = |i: usize| sc.own.map(|o| o(i).0).unwrap_or(sc.d);
    let bad = check_run(&out, &diam, crest, sc.dt_out);
    let colls = rows(&out.join("collisions.csv")).len();
    assert!(
        colls > 10,
        "{name}: only {colls} collisions: not a colliding scene"
    );
    assert!(bad.is_empty(), "{name}: {:?}", &bad[..bad.len().min(8)]);
}

/// README.md:160-187 (summary.json's `hops`, `hops_counted` "count the rows"; hops.csv's SH "the
/// highest point of the grain's bottom above the crests over the hop, also when a surface
/// reflection or a collision ends its rise"; collisions.csv one row per collision, every hop
/// row counts its `pair_collisions`), docs/model.md:938-940 (momentum conserved). Done: 45
/// grains released at one instant, 1.3 D apart, under every integrator. Expected and seen: every
/// record agrees with the others, SH within 2·v·dt_out of the samples' highest point and never
/// below it, momentum to 1e-9.
#[test]
fn many_grains_released_at_once_every_integrator() {
    let tmp = tempfile::tempdir().unwrap();
    for m in ["dopri5", "dop853", "rodas", "auto", "rk4", "verlet"] {
        let sc = Scene {
            n: 45,
            method: m,
            ..Default::default()
        };
        run_and_check(tmp.path(), &format!("many-{m}"), &sc);
    }
}

/// As above, at the extremes of the options: 0.2 mm sand (s = 2.65, u* = 0.03, dt_out 1e-5)
/// under dopri5, rodas, auto and Verlet's Newton kick; 5 cm gravel at u* = 0.5 m/s in 0.5 m of
/// water (dopri5, dop853); u* = 1.02 u*c with the paper's uncapped β; u* = 18 u*c under both
/// responses; the geometric bed. Expected and seen: every record agrees with the others.
#[test]
fn extreme_colliding_scenes_agree_with_their_records() {
    let tmp = tempfile::tempdir().unwrap();
    for m in ["dopri5", "rodas", "auto", "verlet-newton"] {
        let sc = Scene {
            d: 0.0002,
            rho: 2650.0,
            u_star: 0.03,
            method: m,
            duration: 0.2,
            dt_out: 1e-5,
            dx: 1.3 * 0.0002,
            ..Default::default()
        };
        run_and_check(tmp.path(), &format!("tiny-{m}"), &sc);
    }
    for m in ["dopri5", "dop853"] {
        let sc = Scene {
            d: 0.05,
            rho: 2650.0,
            u_star: 0.5,
            depth: 0.5,
            method: m,
            duration: 1.0,
            dx: 1.3 * 0.05,
            ..Default::default()
        };
        run_and_check(tmp.path(), &format!("huge-{m}"), &sc);
    }
    let near = Scene {
        u_star: 0.0172,
        u_crit: Some(0.0168),
        beta_max: None,
        duration: 1.0,
        ..Default::default()
    };
    run_and_check(tmp.path(), "near-threshold", &near);
    for model in ["paper", "geometric"] {
        let sc = Scene {
            u_star: 0.3,
            u_crit: Some(0.0168),
            model,
            beta_max: if model == "paper" { Some(1.0) } else { None },
            duration: 0.5,
            ..Default::default()
        };
        run_and_check(tmp.path(), &format!("violent-{model}"), &sc);
    }
    let geo = Scene {
        bed: "geometric",
        duration: 0.5,
        ..Default::default()
    };
    run_and_check(tmp.path(), "geometric-bed", &geo);
}

/// README.md:205-207 (a `list` release gives each grain its own diameter and density),
/// docs/model.md:929-930 (contact at the mean diameter), 938-940 (momentum). Done: 24 grains,
/// 2 cm of s = 2.65 and 0.5 mm of s = 1.08 alternating, u* = 0.15 m/s, 0.2 m of water, the
/// paper response (β ≤ 1), under dopri5, rodas, rk4 and Verlet (Newton kick). Expected and
/// seen: every record agrees with the others (the mass ratio is 4.9e4). (The same scene under
/// the geometric response is the finding `pinned_fine_grain_chatter_is_reported`.)
#[test]
fn mixed_sizes_collide_consistently() {
    fn own(i: usize) -> (f64, f64) {
        if i.is_multiple_of(2) {
            (0.02, 2650.0)
        } else {
            (0.0005, 1080.0)
        }
    }
    let tmp = tempfile::tempdir().unwrap();
    for model in ["paper"] {
        for m in ["dopri5", "rodas", "rk4", "verlet-newton"] {
            let sc = Scene {
                u_star: 0.15,
                depth: 0.2,
                n: 24,
                method: m,
                model,
                duration: 0.6,
                own: Some(own),
                dx: 0.036,
                ..Default::default()
            };
            run_and_check(tmp.path(), &format!("mixed-{model}-{m}"), &sc);
        }
    }
}

/// README.md:197-198 ("A bad scene gets one line naming the field, its value and what is
/// allowed, and exit status 1. Nothing is written."). Done: a dozen values at and past the
/// edges. Expected and seen: one line with the field and the value, exit 1, no `--out`.
#[test]
fn bad_scene_values_name_their_field() {
    let tmp = tempfile::tempdir().unwrap();
    let base = "[flow]\nshear_velocity = 0.0429\n";
    let cases = [
        ("duration", "duration = nan\n".to_string() + base),
        ("duration", "duration = 1e300\n".to_string() + base),
        (
            "grains.count",
            base.to_string() + "[grains]\ncount = 100000000000\n",
        ),
        (
            "output.dt_out",
            base.to_string() + "[output]\ntrajectories = true\ndt_out = 1e-300\n",
        ),
        (
            "collision.window_max",
            base.to_string() + "[collision]\nmodel = \"paper\"\nwindow_max = 1e300\n",
        ),
        (
            "grains.release.heights",
            base.to_string() + "[grains.release]\nschedule = \"paper\"\nheights = []\n",
        ),
        (
            "grains.release.jitter",
            base.to_string() + "[grains.release]\nschedule = \"paper\"\njitter = 1e10\n",
        ),
        (
            "collision.check_interval",
            base.to_string()
                + "[collision]\nmodel = \"paper\"\ncontact = \"fixed_step\"\ncheck_interval = 0\n",
        ),
        (
            "collision.beta_constant",
            base.to_string()
                + "[collision]\nmodel = \"paper\"\nbeta = \"constant\"\nbeta_constant = -1\n",
        ),
        ("seed", "seed = 18446744073709551616\n".to_string() + base),
    ];
    for (k, (field, text)) in cases.iter().enumerate() {
        let scene = write(tmp.path(), &format!("bad{k}.toml"), text);
        let out = tmp.path().join(format!("out{k}"));
        let err = refused(&saltation(&["run", s(&scene), "--out", s(&out)]));
        assert!(err.contains(&format!("`{field}`")), "{err}");
        assert!(err.contains("must") || err.contains("needs"), "{err}");
        assert!(!out.exists(), "{} written", out.display());
    }
}

/// Finding (fixed 18 Dec, session 19). Done by hand: the scene of
/// `mixed_sizes_collide_consistently` (24 grains, 2 cm of s = 2.65 and 0.5 mm of s = 1.08
/// alternating, all released at t = 0, u* = 0.15 m/s, depth 0.2 m, 0.6 s) under `[collision]
/// model = "geometric"`, `beta_max = 1.0`, dopri5: `saltation run` exited 0 after 433 s of wall
/// time; from t = 0.427 s the 0.5 mm grain 23 bounced between the bed and the 2 cm grain 0:
/// 138 545 of the run's 138 621 hops, 125 949 collisions of the pair 0-23, 13 643 stops and
/// relaunches; 112 447 of those hops were `counted` (median duration 3.1e-12 s, median SH/D
/// 5.9e-10), so the summary's `stats.sh_over_d` was the chatter's, with no note or error. The
/// same two grains alone (their states at t = 0.4265 s as a `list` release, this test, 1 ms)
/// did not finish within 25 s. Two causes, both fixed: every contact's checkpoint copied all
/// the hops completed in the window (quadratic: the run now takes 3 s, these two grains 1.5 s);
/// and the model has no resting contact, so a pinned grain's bounces were counted as hops (a
/// streak of 1 000 contacts (100 since trial 20) of one pair is now a lasting contact, reported in summary.json
/// and on stderr, and the hops that overlap it are not counted: docs/model.md §5.2).
/// Checked here against the run's own files: every hop's `counted` recomputed from its row
/// (the hop rule) and the listed lasting contacts' spans, the summary's counts against the
/// rows, and no counted hop shorter than 1 ns.
/// The same with windows of 2 µs (`collision.window_max`), so that the chatter spans many
/// windows and its hops are held back from window to window until the streak is lasting.
#[test]
fn pinned_fine_grain_chatter_is_reported() {
    pinned(1, "");
    pinned(2, "window_max = 2e-6\n");
}

fn pinned(k: usize, extra: &str) {
    let tmp = tempfile::tempdir().unwrap();
    let scene = write(
        tmp.path(),
        &format!("pin{k}.toml"),
        ("seed = 5\nduration = 1e-3\n[flow]\nshear_velocity = 0.15\ndepth = 0.2\n[grains]\n\
         diameter = 0.006\ndensity = 1080.0\n[grains.release]\nschedule = \"list\"\n\
         [[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 0.0435\nu = 1.554497\n\
         w = -0.496535\ndiameter = 0.02\ndensity = 2650.0\n[[grains.release.grain]]\n\
         t = 0.0\nx = 0.000368\nheight = 0.018\nu = 0.899758\nw = 0.260493\n\
         diameter = 0.0005\ndensity = 1080.0\n[bed]\ndiameter = 0.006\n[collision]\n\
         model = \"geometric\"\nbeta_max = 1.0\n"
            .to_string()
            + extra)
            .as_str(),
    );
    let out = tmp.path().join(format!("out{k}"));
    let o = run_within(&scene, &out, 60).expect("still chattering after 60 s (1.5 s when fixed)");
    ok(&o);
    let err = stderr(&o);
    assert!(
        err.contains("1 lasting contact (the first: grains 0 and 1"),
        "{err}"
    );
    let sum = summary(&out);
    let c = &sum["collisions"];
    assert_eq!(c["lasting_contacts"], 1, "{c}");
    let list = c["lasting_contact_list"].as_array().unwrap();
    assert_eq!(list.len(), 1);
    let l = &list[0];
    let (t_first, t_last) = (
        l["t_first"].as_f64().unwrap(),
        l["t_last"].as_f64().unwrap(),
    );
    assert!(l["contacts"].as_u64().unwrap() >= 1000, "{l}");
    assert!(t_first < t_last, "{l}");
    // The collisions of the pair within the span: the listed contacts (all collisions here).
    let in_span = rows(&out.join("collisions.csv"))
        .iter()
        .filter(|r| (t_first..=t_last).contains(&f(r, "t")))
        .count() as u64;
    assert_eq!(in_span, l["collisions"].as_u64().unwrap());
    // Each hop: the hop rule, and not counted if its flight overlaps the span (1 ms reach).
    let hops = rows(&out.join("hops.csv"));
    let (mut counted, mut taken, mut chatter) = (0u64, 0u64, 0u64);
    for r in &hops {
        // (the span computed here, not with `common::cli::counted_by_rule`, which reads it
        // from the same list)
        let rule = f(r, "hop") >= 3.0
            && !is_true(r, "relaunched")
            && !is_true(r, "cut")
            && !is_contact_hop(r, &sum);
        let overlaps = f(r, "t_impact") > t_first && f(r, "t_takeoff") <= t_last + 1e-3;
        assert_eq!(is_true(r, "counted"), rule && !overlaps, "{r:?}");
        counted += u64::from(is_true(r, "counted"));
        taken += u64::from(rule && overlaps);
        chatter += u64::from(overlaps && f(r, "duration") < 1e-9);
        if is_true(r, "counted") {
            assert!(
                f(r, "duration") > 1e-9,
                "a counted hop of {} s",
                r["duration"]
            );
        }
    }
    // The chatter's bounces, none counted: most are contact hops (a collision in a hop of
    // under 1e-4 √(D/g), 0.7 µs here), the rest taken out by the lasting contact.
    assert!(chatter > 100_000, "{chatter} hops of the chatter");
    assert_eq!(c["hops_in_lasting_contacts"].as_u64().unwrap(), taken);
    assert_eq!(l["hops_not_counted"].as_u64().unwrap(), taken);
    assert_eq!(sum["counters"]["hops_counted"].as_u64().unwrap(), counted);
    assert_eq!(sum["stats"]["sh_over_d"]["n"].as_u64().unwrap(), counted);
}
