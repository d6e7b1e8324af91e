//! Trial 14 (18 Dec): a sediment-transport researcher's trial of the behaviours changed today:
//! the time slices of runs without collisions (the same bytes, flat memory), the lasting-contact
//! report, the command line's one-line refusals of flag values, and the scene's messages for
//! wrong-typed keys. Each test says what was done, what was expected and from which doc line,
//! and what was seen. Findings are `#[ignore = "trial 14: ..."]` (they fail today); the other
//! tests check what held up.
//!
//! Findings:
//! - a value-taking flag given no value (`run C-3.toml --out r --seed`, `sweep F --threads`,
//!   `run C-3.toml --out`) is refused "saltation: error: --seed = : must be one of " (an
//!   empty list), exit 1, where a missing argument keeps clap's usage message and exit 2;
//! - an integer flag given a negative, fractional or huge value names the type's range, not
//!   the flag's: `reproduce --seeds -1` "must be a whole number in [0, 2^64)" where
//!   `--seeds 0` says "must be in [1, 1000]" (also `--repeat`, `merge --resamples`,
//!   `study sensitivity --trajectories`, `study readings --seeds`);
//! - a lasting contact that ends the run through `collision.max_collisions` (the boulder
//!   of trial 11 with `max_collisions = 20000`) is reported only as "20000 grain-grain
//!   collisions resolved by t = 1.1088786557953409e-1 s (collision.max_collisions): raise
//!   collision.max_collisions if the run needs more collisions": no pair, no lasting
//!   contact, and advice that cannot help (the pair never parts); and with the default cap
//!   but `window_max = 1e-6` the same boulder ends after 50 s with "10000000 grain-grain
//!   collisions resolved by t = 1.782535440923111e-1 s (collision.max_collisions): raise
//!   collision.max_collisions if the run needs more collisions" (with the default window:
//!   "grain 1: step budget exhausted ..., in a lasting contact: grains 0 and 1 collided
//!   252932 times ...", 56 s);
//! - two wrong-typed keys in one scene (`duration = "10"` and `grains.count = "3"`): the
//!   first gets serde's "scene does not parse: ... invalid type: string \"10\", expected f64",
//!   no range (alone it gets "must be in [1e-6, 1000000] (got a string)");
//! - `grains.release.file = 3` reads "cannot be read: No such file or directory (os error 2)
//!   (got an integer)": the probe's file, not "must be a path";
//! - `grains.release.x = "0"` says "must be a finite number (got a string)" where the
//!   validator's range is "|x| must be <= 6e3 m";
//! - releases spread in time cost wall time in proportion to the span: 1000 grains × 1 s
//!   released 999 s apart take 3.5 s against 0.03 s at the commit before the slices
//!   (1866009) and 0.14 s released together; every slice of 8 s of the batch's span is
//!   visited for every grain, though none has work in it;
//! - `synth-collisions --n 10 --dt -1` (or `--dt 0`) exits 0 and drops `--dt` (with
//!   `--from-run` it is refused "--dt = -1: must be a number in (0, 1] s");
//! - a float flag given a word: "--rtol = abc: invalid float literal", no range;
//! - `synth-collisions --n 1.5` (and `--n 1e3`) reads "--n = 1.5: must be in [1, 10000000]",
//!   a range the value is in (no "whole number").
//!
//! What held up: the same bytes at 1, 2 and 3 threads and against the commit before the
//! slices (1866009, built in /tmp) for durations just below, at and above 8 s and 16 s, the
//! `paper` and `list` schedules (releases at 7.99, 8.0, 23.5 s), `on_stop = "rest"`, the
//! geometric bed, each integrator, 1 and 1500 grains; hops.csv against summary.json's counts
//! and each hop's SH against its trajectory samples; Ctrl-C (exit 130, the directory as it
//! was, no staging left); peak RSS 9.6 MB at 4 264 hops and 11.4 MB at 34 573 (16.3 MB
//! before); every type refusal of the flags one line, exit 1; unknown flags exit 2; `| head
//! -1` quiet; wrong-typed keys of every table of the template name field and the validator's
//! range (checked against an out-of-range value of the right type), also from sweep axes.

use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

mod common;
use common::cli::{
    bin, f, ok, peak_rss, refused, rows, run_threads, s, saltation, stderr, summary, write, Row,
};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn c3() -> String {
    root().join("scenes/C-3.toml").to_str().unwrap().to_string()
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// summary.json without its wall time.
fn summary_text(out: &Path) -> String {
    String::from_utf8(bytes(&out.join("summary.json")))
        .unwrap()
        .lines()
        .filter(|l| !l.contains("wall_seconds"))
        .collect::<Vec<_>>()
        .join("\n")
}

const FLOW: &str = "[flow]\nshear_velocity = 0.0429\ndepth = 0.05\nslope = 0.005\n";
const TRAJ: &str = "[output]\ntrajectories = true\ndt_out = 0.005\n";

/// Every check of a run's files against each other: rows against counters, hop numbers per
/// grain, and (with trajectories) SH of each hop against the samples inside it.
fn consistent(out: &Path) {
    let sum = summary(out);
    let hops: Vec<Row> = rows(&out.join("hops.csv"));
    let c = &sum["counters"];
    assert_eq!(
        hops.len() as u64,
        c["hops"].as_u64().unwrap(),
        "{}",
        out.display()
    );
    let counted = hops.iter().filter(|r| r["counted"] == "true").count() as u64;
    assert_eq!(counted, c["hops_counted"].as_u64().unwrap());
    assert_eq!(counted, sum["stats"]["sh_over_d"]["n"].as_u64().unwrap());
    let mut next = std::collections::HashMap::<String, usize>::new();
    for r in &hops {
        let k = next.entry(r["particle"].clone()).or_default();
        assert_eq!(
            r["hop"].parse::<usize>().unwrap(),
            *k,
            "hop numbers of grain {}",
            r["particle"]
        );
        *k += 1;
    }
    let traj = out.join("trajectories.csv");
    if traj.exists() {
        let d = sum["scene"]["grains"]["diameter"].as_f64().unwrap();
        let crest = sum["scene"]["bed"]["crest_level"].as_f64().unwrap();
        let mut by = std::collections::HashMap::<String, Vec<(f64, f64)>>::new();
        for r in rows(&traj) {
            by.entry(r["particle"].clone())
                .or_default()
                .push((f(&r, "t"), f(&r, "z")));
        }
        for v in by.values() {
            assert!(
                v.windows(2).all(|w| w[1].0 > w[0].0),
                "samples in time order"
            );
        }
        for r in &hops {
            let (a, b, sh) = (f(r, "t_takeoff"), f(r, "t_impact"), f(r, "sh"));
            let top = by[&r["particle"]]
                .iter()
                .filter(|(t, _)| (a..=b).contains(t))
                .map(|&(_, z)| z - d / 2.0 - crest)
                .fold(f64::NEG_INFINITY, f64::max);
            assert!(
                top <= sh + 1e-12,
                "hop {} of {}: a sample {top} above SH {sh}",
                r["hop"],
                r["particle"]
            );
        }
    }
}

/// Runs `text` at 1, 2 and 3 threads; the files must be the same bytes (summary.json but
/// its wall time) and consistent.
fn same_bytes_at_any_thread_count(text: &str) {
    let tmp = tempfile::tempdir().unwrap();
    let scene = write(tmp.path(), "s.toml", text);
    let outs: Vec<PathBuf> = ["1", "2", "3"]
        .iter()
        .map(|t| {
            let o = tmp.path().join(format!("o{t}"));
            ok(&run_threads(&scene, &o, t));
            o
        })
        .collect();
    for o in &outs[1..] {
        for name in ["hops.csv", "trajectories.csv"] {
            if outs[0].join(name).exists() {
                assert!(
                    bytes(&outs[0].join(name)) == bytes(&o.join(name)),
                    "{name} differs at {}",
                    o.display()
                );
            }
        }
        assert_eq!(summary_text(&outs[0]), summary_text(o));
    }
    consistent(&outs[0]);
}

// ------------------------------------------------------------------------------------------
// 1. Slices of 8 s: what held up
// ------------------------------------------------------------------------------------------

/// Durations just below, at and above one and two slices (8 s, 16 s), three grains released
/// together, with trajectories. Expected (commit bdfce32: "every file is byte-identical"):
/// the same bytes at any thread count and consistent files. Seen: so (and the same bytes as
/// 1866009, before the slices).
#[test]
fn durations_around_slice_ends_give_the_same_bytes() {
    for dur in ["7.999999", "8.0", "8.000001", "15.9999", "16.0001"] {
        same_bytes_at_any_thread_count(&format!(
            "seed = 3\nduration = {dur}\n{FLOW}[grains]\ncount = 3\n{TRAJ}"
        ));
    }
}

/// Grains released at different times: a `list` schedule with releases at 0, 7.99, 8.0 and
/// 23.5 s (one of its own diameter), the `paper` schedule, and a uniform one whose interval
/// (2.9 s) does not divide 8 s. Seen: the same bytes, consistent files.
#[test]
fn staggered_releases_give_the_same_bytes() {
    let g = |t: &str, x: &str, extra: &str| {
        format!(
            "[[grains.release.grain]]\nt = {t}\nx = {x}\nheight = 1.0\nu = 0.3\nw = 0.0\n{extra}"
        )
    };
    same_bytes_at_any_thread_count(&format!(
        "seed = 3\nduration = 9\n{FLOW}{TRAJ}[grains.release]\nschedule = \"list\"\n{}{}{}{}",
        g("0", "0", ""),
        g("7.99", "0.1", ""),
        g("8.0", "0.2", ""),
        g("23.5", "0.3", "diameter = 0.004\n")
    ));
    same_bytes_at_any_thread_count(&format!(
        "seed = 3\nduration = 17\n{FLOW}{TRAJ}[grains]\ncount = 30\n[grains.release]\nschedule = \"paper\"\n"
    ));
    same_bytes_at_any_thread_count(&format!(
        "seed = 3\nduration = 20\n{FLOW}{TRAJ}[grains]\ncount = 5\n[grains.release]\ninterval = 2.9\n"
    ));
}

/// Grains that come to rest (`bed.on_stop = "rest"`), at a weak flow where all five stop,
/// released 7.9 s apart; and the geometric bed. Seen: the same bytes, consistent files,
/// `grains_resting` 5.
#[test]
fn resting_grains_and_the_geometric_bed_give_the_same_bytes() {
    let text = "seed = 3\nduration = 30\n[flow]\nshear_velocity = 0.02\ndepth = 0.05\n\
                [output]\ntrajectories = true\n[grains]\ncount = 5\n[bed]\non_stop = \"rest\"\n\
                [grains.release]\ninterval = 7.9\n";
    same_bytes_at_any_thread_count(text);
    let tmp = tempfile::tempdir().unwrap();
    let o = tmp.path().join("o");
    ok(&run_threads(&write(tmp.path(), "r.toml", text), &o, "2"));
    assert_eq!(summary(&o)["counters"]["grains_resting"], 5);
    same_bytes_at_any_thread_count(&format!(
        "seed = 3\nduration = 17\n{FLOW}{TRAJ}[grains]\ncount = 6\n[bed]\nmodel = \"geometric\"\n\
         [grains.release]\ninterval = 1.3\n"
    ));
}

/// Every integrator over a slice's end (9 s, two grains). Seen: the same bytes.
#[test]
fn every_integrator_gives_the_same_bytes_over_a_slice_end() {
    for (m, extra) in [
        ("dop853", ""),
        ("rodas", ""),
        ("auto", ""),
        ("rk4", "dt = 1e-4\n"),
        ("verlet", "dt = 1e-4\n"),
    ] {
        same_bytes_at_any_thread_count(&format!(
            "seed = 3\nduration = 9\n{FLOW}{TRAJ}[grains]\ncount = 2\n[integrator]\nmethod = \"{m}\"\n{extra}"
        ));
    }
}

/// 1500 grains (two batches of 1024) over 8.5 s, no trajectories. Seen: the same bytes.
#[test]
fn two_batches_give_the_same_bytes() {
    same_bytes_at_any_thread_count(
        "seed = 5\nduration = 8.5\n[flow]\nshear_velocity = 0.0429\n[grains]\ncount = 1500\n\
         [grains.release]\ninterval = 0.004\n",
    );
}

/// Peak memory against hop count: one C-3 grain for 2 000 s (4 264 hops) and 16 000 s
/// (34 573 hops). Expected (README.md:637 "`saltation run` holds no hops"): flat. Seen: 9.6
/// and 11.4 MB (the exact statistics' values, 8 B a value); 16.3 MB at 16 000 s before.
#[test]
fn peak_memory_stays_flat_in_the_number_of_hops() {
    let tmp = tempfile::tempdir().unwrap();
    let rss = |dur: u32| {
        let scene = write(
            tmp.path(),
            &format!("m{dur}.toml"),
            &format!("duration = {dur}\n[flow]\nshear_velocity = 0.0429\n"),
        );
        let out = tmp.path().join(format!("o{dur}"));
        let p = peak_rss(&scene, &out);
        (p, rows(&out.join("hops.csv")).len())
    };
    let (small, n_small) = rss(2000);
    let (big, n_big) = rss(16000);
    assert!(n_big > 7 * n_small, "{n_small} {n_big}");
    assert!(
        big < small + 4 * 1024 * 1024,
        "peak {small} B at {n_small} hops, {big} B at {n_big}"
    );
}

/// SIGINT mid-run (40 grains × 2 000 s with trajectories) into a directory holding a previous
/// run. Expected (`saltation help run`): exit 130, DIR as it was. Seen: so, in 0.4 s, no
/// staging left.
#[test]
fn ctrl_c_mid_slice_leaves_the_directory_as_it_was() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    ok(&saltation(&["run", &c3(), "--out", s(&out)]));
    let before = bytes(&out.join("hops.csv"));
    let scene = write(
        tmp.path(),
        "long.toml",
        "duration = 2000\n[flow]\nshear_velocity = 0.0429\n[grains]\ncount = 40\n\
         [output]\ntrajectories = true\ndt_out = 0.01\n",
    );
    let child = bin()
        .args(["run", s(&scene), "--out", s(&out)])
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    common::cli::sigint(&child);
    let t = Instant::now();
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(t.elapsed() < Duration::from_secs(5));
    assert_eq!(bytes(&out.join("hops.csv")), before);
    let mut left: Vec<_> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    left.sort();
    assert_eq!(left, ["long.toml", "o"], "no staging directory left");
}

// ------------------------------------------------------------------------------------------
// 1. Finding: wall time grows with the span of the releases
// ------------------------------------------------------------------------------------------

/// 1000 grains × 1 s released 999 s apart. Expected: the cost of the grains' own work (the
/// same 2 547 hops as released together, 0.14 s; 0.03 s at 1866009, before the slices).
/// Seen: 3.5 s, every 8 s slice of the batch's 10⁶ s span visited for every grain.
#[test]
fn releases_spread_in_time_cost_no_more_than_their_work() {
    let tmp = tempfile::tempdir().unwrap();
    let spread = write(tmp.path(), "a.toml", "duration = 1\n[flow]\nshear_velocity = 0.0429\n[grains]\ncount = 1000\n[grains.release]\ninterval = 999\n");
    let together = write(
        tmp.path(),
        "b.toml",
        "duration = 1\n[flow]\nshear_velocity = 0.0429\n[grains]\ncount = 1000\n",
    );
    let time = |p: &Path, o: &str| {
        let t = Instant::now();
        ok(&saltation(&["run", s(p), "--out", s(&tmp.path().join(o))]));
        t.elapsed().as_secs_f64()
    };
    let (a, b) = (time(&spread, "a"), time(&together, "b"));
    assert_eq!(
        summary(&tmp.path().join("a"))["counters"]["hops"],
        summary(&tmp.path().join("b"))["counters"]["hops"]
    );
    assert!(
        a < 1.0 && a < 4.0 * b + 0.2,
        "spread {a:.2} s, together {b:.2} s"
    );
}

// ------------------------------------------------------------------------------------------
// 2. Lasting contact
// ------------------------------------------------------------------------------------------

const BOULDER: &str = r#"seed = 1
duration = 0.3
[flow]
shear_velocity = 1.0
[grains]
diameter = 0.5
density = 2650.0
count = 2
[grains.release]
schedule = "list"
[[grains.release.grain]]
t = 0.0
x = 0.0
height = 0.01
u = 3.0
w = 0.0
[[grains.release.grain]]
t = 0.0
x = -0.5
height = 9999
diameter = 1e-5
[collision]
model = "geometric"
beta = "constant"
beta_constant = 1.0
max_collisions = 20000
"#;

/// Trial 11's boulder (docs/model.md §5.2: a 10 µm grain pressed onto a 0.5 m grain
/// chatters; "reported as in a lasting contact ... naming the pair") with `max_collisions =
/// 20000`, so the collision cap ends it first (1.5 s). Expected: the same diagnosis, the pair
/// named. Seen: "20000 grain-grain collisions resolved by t = 1.1088786557953409e-1 s
/// (collision.max_collisions): raise collision.max_collisions if the run needs more
/// collisions": no pair, and advice that cannot help (the default cap ends in the step budget).
#[test]
fn a_lasting_contact_ended_by_the_collision_cap_names_the_pair() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = write(tmp.path(), "b.toml", BOULDER);
    let msg = refused(&saltation(&[
        "run",
        s(&scene),
        "--out",
        s(&tmp.path().join("o")),
    ]));
    assert!(msg.contains("collision.max_collisions"), "{msg}");
    assert!(
        msg.contains("lasting contact") && msg.contains("grains 0 and 1"),
        "{msg}"
    );
}

// ------------------------------------------------------------------------------------------
// 3. Command-line refusals
// ------------------------------------------------------------------------------------------

/// A flag that takes a value given none, at the end of the line or before another flag.
/// Expected (today's change keeps clap's message for missing arguments): clap's "error: a
/// value is required for '--seed <SEED>' but none was supplied", exit 2, as at 1866009 (the
/// commit before today's refusals, built in /tmp). Seen: "saltation: error: --seed = : must
/// be one of " (an empty list), exit 1, for every flag (also `scene --check`): a regression.
#[test]
fn a_flag_without_its_value_keeps_clap_usage() {
    let c3 = c3();
    let cases: Vec<Vec<&str>> = vec![
        vec!["run", &c3, "--out", "/tmp/trial14-none", "--seed"],
        vec!["run", &c3, "--out"],
        vec!["synth-collisions", "--n"],
        vec!["sweep", "x.toml", "--threads", "--out", "r"],
        vec!["merge", "r", "--fit"],
        vec!["numbers", "--diameter"],
    ];
    for args in cases {
        let o = saltation(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("a value is required for '--"),
            "{args:?}: {err}"
        );
    }
}

/// An integer flag given a value outside its type. Expected: the one line names the range
/// the flag is then checked against (as `--n -1` does, "must be in [1, 10000000]", and as the
/// same flag's in-type refusal does). Seen: "must be a whole number in [0, 2^64)" for flags
/// whose range is narrower: `reproduce --seeds` [1, 1000], `bench-problem --repeat` [1,
/// 100000000], `merge --resamples` [100, 100000], `study sensitivity --trajectories` [2,
/// 1000], `study readings --seeds` [4, 1000].
#[test]
fn an_integer_flag_out_of_its_type_names_the_flags_range() {
    let cases: [(&[&str], &str, &str); 5] = [
        (
            &["reproduce", "--quick", "--out", "/tmp/trial14-none"],
            "--seeds",
            "[1, 1000]",
        ),
        (
            &[
                "bench-problem",
                "--problem",
                "hop",
                "--integrator",
                "dopri5",
            ],
            "--repeat",
            "[1, 100000000]",
        ),
        (
            &["merge", "/tmp/trial14-none"],
            "--resamples",
            "[100, 100000]",
        ),
        (
            &["study", "sensitivity", "--out", "/tmp/trial14-none"],
            "--trajectories",
            "[2, 1000]",
        ),
        (
            &["study", "readings", "--out", "/tmp/trial14-none"],
            "--seeds",
            "[4, 1000]",
        ),
    ];
    for (pre, flag, range) in cases {
        for v in ["0", "-1", "1.5", "99999999999999999999"] {
            let mut args = pre.to_vec();
            args.extend([flag, v]);
            let msg = refused(&saltation(&args));
            assert!(msg.contains(&format!("{flag} = {v}: must be")), "{msg}");
            assert!(msg.contains(range), "{args:?}: {msg}");
        }
    }
}

/// What held up: out-of-type integers and unknown choices are one line naming the flag
/// (exit 1); unknown flags and missing arguments keep clap's usage (exit 2); `| head -1`
/// ends quietly.
#[test]
fn flag_refusals_that_held_up() {
    for (args, want) in [
        (
            vec!["run", "x.toml", "--out", "r", "--seed", "-1"],
            "--seed = -1: must be a whole number in [0, 2^64)",
        ),
        (
            vec!["calibrate", "x.csv", "--method", "nope"],
            "--method = nope: must be one of corrected, naive",
        ),
        (
            vec![
                "bench-problem",
                "--problem",
                "nope",
                "--integrator",
                "dopri5",
            ],
            "--problem = nope: must be one of flight, hop",
        ),
        (
            vec!["bench-problem", "--problem", "hop", "--integrator", "euler"],
            "--integrator = euler: must be one of dopri5, dop853, rodas, auto, rk4, verlet",
        ),
        (
            vec!["reproduce", "--quick", "--out", "r", "--preset", "nope"],
            "--preset = nope: must be one of default,",
        ),
        (
            vec!["sweep", "x.toml", "--out", "r", "--threads", "1.5"],
            "--threads = 1.5: must be a whole number",
        ),
        (
            vec!["merge", "r", "--bootstrap-seed", "-1"],
            "--bootstrap-seed = -1: must be a whole number",
        ),
    ] {
        let msg = refused(&saltation(&args));
        assert!(msg.contains(want), "{args:?}: {msg}");
    }
    for args in [
        vec!["run", "x.toml", "--out", "r", "--bogus"],
        vec!["run"],
        vec!["study", "sensitivity", "--out", "r", "--method", "x"],
    ] {
        let o = saltation(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("Usage:"));
    }
    for args in [
        ["scene", "--template"].as_slice(),
        &["synth-collisions", "--n", "100000"],
        &["help", "run"],
    ] {
        let mut child = bin()
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut first = [0u8; 1];
        use std::io::Read;
        child.stdout.take().unwrap().read_exact(&mut first).unwrap();
        let o = child.wait_with_output().unwrap();
        assert!(stderr(&o).is_empty(), "{args:?}: {}", stderr(&o));
        assert!(o.status.code() != Some(1), "{args:?}");
    }
}

// ------------------------------------------------------------------------------------------
// 4. Wrong-typed scene keys
// ------------------------------------------------------------------------------------------

fn check_scene(dir: &Path, text: &str) -> String {
    let p = write(dir, "s.toml", text);
    refused(&saltation(&["scene", "--check", s(&p)]))
}

const U: &str = "[flow]\nshear_velocity = 0.0429\n";

/// What held up: a string or boolean in a number key, a number in a choice key, names the
/// field and the range the validator itself states for an out-of-range value of the right
/// type, in a file and from a sweep axis.
#[test]
fn wrong_typed_keys_name_the_validators_range() {
    let tmp = tempfile::tempdir().unwrap();
    for (table, key, bad, right) in [
        ("fluid", "density", "\"1000\"", "1e9"),
        ("flow", "kappa", "true", "1e9"),
        ("flow", "depth", "\"s\"", "1e9"),
        ("flow", "critical_shear_velocity", "\"s\"", "1e9"),
        ("grains", "diameter", "\"0.006\"", "1e9"),
        ("grains.release", "interval", "\"0.1\"", "1e9"),
        ("bed", "restitution", "\"0.6\"", "2.0"),
        ("bed", "stop_apex_fraction", "\"x\"", "1e9"),
        ("forces", "lift_coefficient", "\"0.2\"", "1e9"),
        ("integrator", "rtol", "\"1e-6\"", "1.0"),
    ] {
        let pre = if table == "flow" {
            U.to_string()
        } else {
            format!("{U}[{table}]\n")
        };
        let a = check_scene(tmp.path(), &format!("{pre}{key} = {bad}\n"));
        let b = check_scene(tmp.path(), &format!("{pre}{key} = {right}\n"));
        let range = b
            .split(": must be")
            .nth(1)
            .unwrap_or_else(|| panic!("{b}"))
            .trim()
            .to_string();
        assert!(
            a.contains(&format!("scene field `{table}.{key}` = {bad}: must be")),
            "{a}"
        );
        assert!(a.contains(&range), "{a} / {b}");
    }
    for (key, bad, want) in [
        (
            "flow.roughness",
            "5",
            "must be one of rough, van_rijn, fitted, given",
        ),
        ("bed.model", "5", "must be one of stochastic, geometric"),
        (
            "integrator.method",
            "5",
            "must be one of dopri5, dop853, rodas, auto, rk4, verlet",
        ),
        (
            "grains.count",
            "\"3\"",
            "must be an integer in [1, 1000000]",
        ),
    ] {
        let (t, k) = key.rsplit_once('.').unwrap();
        let text = if t == "flow" {
            format!("{U}{k} = {bad}\n")
        } else {
            format!("{U}[{t}]\n{k} = {bad}\n")
        };
        let a = check_scene(tmp.path(), &text);
        assert!(
            a.contains(&format!("`{key}` = {bad}")) && a.contains(want),
            "{a}"
        );
        let c3 = c3();
        let sw = write(
            tmp.path(),
            "sw.toml",
            &format!("base = \"{c3}\"\nseeds = 1\n[axes]\n\"{key}\" = [{bad}]\n"),
        );
        let m = refused(&saltation(&[
            "sweep",
            s(&sw),
            "--out",
            s(&tmp.path().join("swo")),
            "--check",
        ]));
        assert!(m.contains("sweep point 0") && m.contains(want), "{m}");
    }
}

/// Two wrong-typed keys in one scene, as a table written from strings gives. Expected
/// (README.md:869, "wrong-typed scene keys get one line naming the field and its range"):
/// the first named with its range, as alone. Seen: "scene does not parse: scene field
/// `duration` = \"10\": invalid type: string \"10\", expected f64" (also in a sweep point of
/// two axes, and from Python's with_).
#[test]
fn two_wrong_typed_keys_still_name_a_range() {
    let tmp = tempfile::tempdir().unwrap();
    let a = check_scene(
        tmp.path(),
        &format!("duration = \"10\"\n{U}[grains]\ncount = \"3\"\n"),
    );
    assert!(
        a.contains("scene field `duration` = \"10\": must be in [1e-6, 1000000]"),
        "{a}"
    );
}

/// `grains.release.file = 3`. Expected: "must be" a path (a string) naming the field. Seen:
/// "scene field `grains.release.file` = 3: cannot be read: No such file or directory (os
/// error 2) (got an integer)": the error of the probe's own file.
#[test]
fn a_release_file_of_the_wrong_type_asks_for_a_path() {
    let tmp = tempfile::tempdir().unwrap();
    let a = check_scene(
        tmp.path(),
        &format!("{U}[grains.release]\nschedule = \"list\"\nfile = 3\n"),
    );
    assert!(a.contains("`grains.release.file` = 3: must be"), "{a}");
    assert!(!a.contains("No such file"), "{a}");
}

/// `grains.release.x = "0"`. Expected: the validator's range ("|x| must be <= 6e3 m", what
/// `x = 1e9` gets). Seen: "must be a finite number (got a string)".
#[test]
fn a_wrong_typed_release_x_names_its_range() {
    let tmp = tempfile::tempdir().unwrap();
    let b = check_scene(tmp.path(), &format!("{U}[grains.release]\nx = 1e9\n"));
    assert!(b.contains("6e3"), "{b}");
    let a = check_scene(tmp.path(), &format!("{U}[grains.release]\nx = \"0\"\n"));
    assert!(a.contains("6e3"), "{a}");
}

/// `synth-collisions --n 10 --dt -1` (and `--dt 0`). Expected: refused as with `--from-run`
/// ("--dt = -1: must be a number in (0, 1] s"), or refused as not going with `--n` (as
/// `--from-run` with `--n` is, exit 2), since the help says "Time between the two frames
/// with --from-run". Seen: exit 0, the rows written with the default dt 0.0333…: the value
/// is silently dropped.
#[test]
fn synth_collisions_dt_with_n_is_not_silently_dropped() {
    for v in ["-1", "0", "0.5"] {
        let o = saltation(&["synth-collisions", "--n", "10", "--dt", v]);
        let text = String::from_utf8_lossy(&o.stdout).to_string();
        let used = text
            .lines()
            .nth(1)
            .is_some_and(|l| l.split(',').nth(1) == Some(v));
        assert!(
            !o.status.success() || used,
            "--dt {v}: exit {:?}, first row {:?}",
            o.status.code(),
            text.lines().nth(1)
        );
    }
}

/// A float flag given a non-number. Expected (today's change: bad flag values get "--flag =
/// value: must be ..."; the same flag's out-of-range value names its range): the range.
/// Seen: "--rtol = abc: invalid float literal", "--noise = abc: invalid float literal",
/// "--beta-max = abc: invalid float literal", "--diameter = abc: invalid float literal".
#[test]
fn a_float_flag_given_a_word_names_what_is_allowed() {
    let cases: [&[&str]; 4] = [
        &[
            "bench-problem",
            "--problem",
            "hop",
            "--integrator",
            "dopri5",
            "--rtol",
            "abc",
        ],
        &["calibrate", "x.csv", "--noise", "abc"],
        &[
            "reproduce",
            "--quick",
            "--out",
            "/tmp/trial14-none",
            "--beta-max",
            "abc",
        ],
        &[
            "numbers",
            "--diameter",
            "abc",
            "--density",
            "1080",
            "--shear-velocity",
            "0.04",
        ],
    ];
    for args in cases {
        let msg = refused(&saltation(args));
        assert!(msg.contains("= abc: must be"), "{msg}");
    }
}

/// `synth-collisions --n 1.5` and `--n 1e3`. Expected: a message the value does not meet
/// (as "--seed = 1.5: must be a whole number in [0, 2^64)"). Seen: "--n = 1.5: must be in [1,
/// 10000000]" and "--n = 1e3: must be in [1, 10000000]": both values lie in that range.
#[test]
fn synth_collisions_n_fractional_says_whole_number() {
    for v in ["1.5", "1e3"] {
        let msg = refused(&saltation(&["synth-collisions", "--n", v]));
        assert!(
            msg.contains(&format!("--n = {v}: must be a whole number")),
            "{msg}"
        );
    }
}

/// One grain against many: grain 0, 5 and 39 of a 40-grain run (with trajectories, 0.37 s
/// apart, 24 s: three slices) against the same grains of a 2 000-grain run without
/// trajectories (two batches) and grain 0 against a one-grain run. Expected: a grain's hops
/// do not depend on its batch (commit bdfce32). Seen: the same rows.
#[test]
fn a_grains_hops_do_not_depend_on_the_others() {
    let tmp = tempfile::tempdir().unwrap();
    let base =
        "seed = 7\nduration = 24.0\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\nslope = 0.005\n";
    let go = |name: &str, text: String| {
        let o = tmp.path().join(name);
        ok(&run_threads(
            &write(tmp.path(), &format!("{name}.toml"), &text),
            &o,
            "2",
        ));
        std::fs::read_to_string(o.join("hops.csv")).unwrap()
    };
    let forty = go("forty", format!("{base}[grains]\ncount = 40\n[grains.release]\ninterval = 0.37\n[output]\ntrajectories = true\ndt_out = 0.01\n"));
    let many = go(
        "many",
        format!("{base}[grains]\ncount = 2000\n[grains.release]\ninterval = 0.37\n"),
    );
    let one = go("one", format!("{base}[grains]\ncount = 1\n"));
    let of = |text: &str, i: usize| -> Vec<String> {
        text.lines()
            .filter(|l| l.starts_with(&format!("{i},")))
            .map(str::to_string)
            .collect()
    };
    for i in [0, 5, 39] {
        assert!(!of(&forty, i).is_empty());
        assert_eq!(of(&forty, i), of(&many, i), "grain {i}");
    }
    assert_eq!(of(&forty, 0), of(&one, 0));
}

/// The same boulder at the default cap (10⁷ collisions) but with `window_max = 1e-6` (the
/// smallest window the scene allows). Expected (docs/model.md §5.2): the run ends reported as
/// a lasting contact of grains 0 and 1, as it does with the default window (56 s: "grain 1:
/// step budget exhausted at t = 1.1646496453182671e-1 s after 100000000 steps, in a lasting
/// contact: grains 0 and 1 collided 252932 times ..."). Seen after 50 s: "10000000
/// grain-grain collisions resolved by t = 1.782535440923111e-1 s (collision.max_collisions):
/// raise collision.max_collisions if the run needs more collisions": no pair, no contact, and
/// advice that only lengthens the run.
#[test]
fn a_lasting_contact_with_small_windows_is_reported_as_one() {
    let tmp = tempfile::tempdir().unwrap();
    let text = BOULDER.replace("max_collisions = 20000", "window_max = 1e-6");
    let scene = write(tmp.path(), "b.toml", &text);
    let msg = refused(&saltation(&[
        "run",
        s(&scene),
        "--out",
        s(&tmp.path().join("o")),
    ]));
    assert!(
        msg.contains("lasting contact") && msg.contains("grains 0 and 1"),
        "{msg}"
    );
}
