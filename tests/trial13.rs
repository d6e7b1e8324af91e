//! Trial 13 (18 Dec): a new user's trial (a hydraulic engineer who just cloned the
//! repository) of the README walk-through, the refusal messages changed today, a `run` and a
//! `sweep` killed mid-write (SIGKILL, SIGINT, SIGTERM), and the consistency of one colliding
//! run's outputs. Each test says what was done, what was expected and from which doc line,
//! and what was seen.
//!
//! Findings (all fixed the same day, session 15; each test asserts the fixed behaviour):
//! - a run without collisions holds every hop of a grain in memory for the grain's whole
//!   life, and clones them at its end: peak RSS 13.7 MB at 21 550 hops, 54 MB at 172 609,
//!   191 MB at 690 681 (one grain of C-3; 1000 grains × 200 s: 93 MB for 432 442 hops, as a
//!   batch of 1024 grains holds them all), where README.md:635-638 says "`saltation run` holds
//!   no hops ... `hops.csv` ... pass[es] through bounded buffers" (the collision world does
//!   stream: 11.4 → 15.0 MB from 21 575 to 86 428 hops);
//! - integer command-line flags given a negative, fractional or out-of-u64 value (`--seed -1`,
//!   `--seeds 99999999999999999999`, `--resamples 1e300`, `--repeat 1e12`, `--threads -1`,
//!   `--bootstrap-seed -1`) get clap's three-line usage error with exit status 2 and no
//!   allowed range, where every other bad value gets one line with the range and status 1;
//!   `synth-collisions --n -1` does not even name `--n` ("unexpected argument '-1' found");
//! - a sweep axis (and Python's `with_`, the same path) of a wrong-typed integer, boolean or
//!   choice key gets serde's message, not the scene's own: `sweep point 1 (grains.count =
//!   -1): scene does not parse: invalid value: integer `-1`, expected usize in
//!   `grains.count` ` (no range; README.md:244 promises "the scene's own one-line message with
//!   the point in front", which for the same key in a file is "scene field `grains.count` =
//!   -1: must be an integer in [1, 1000000] ..."), and `bed.model = 5` reads "invalid type:
//!   unit variant, expected string only" instead of "must be one of stochastic, geometric";
//! - a wrong-typed float key gets serde's "invalid type: string \"0.006\", expected f64" with
//!   no range, and `integrator.method = 5` "expected a string" with no choices (README.md:869
//!   "wrong-typed scene keys get one line naming the field and its range");
//! - `synth-collisions | head -1` ends "saltation: error: Broken pipe (os error 32)", exit 1;
//!   `--from-run` of a run without collisions says only "collisions.csv: No such file";
//! - `sweep --shard 3/2` does not name `--shard`; python/README.md:120 states the runaway
//!   threshold without the error's "10 × the fastest release speed";
//! - `numbers --diameter -1` echoes `-1e0` and "must be in [1e-5, 5e-1] (the scene's range)",
//!   where the scene itself says `= -1: must be in [1e-5, 0.5]` (and `bench-problem --rtol
//!   0.5`: "--rtol = 5e-1: must be in [1e-14, 1e-1]").
//!
//! What held up: the README's commands (template, C-3's 23 hops, numbers, reproduce --quick's
//! six files, calibrate's files, sweep --check), the defaults of the template equal to a
//! scene's own, the numbers README.md quotes from figures/report.md (26 runaways, 5 release
//! overlaps, at most 4 seeds lost per condition), today's refusals of scene fields (one line,
//! field, value, range; NaN, inf, 1e300, huge integers), the estimate/limit wording ("about
//! 1.073742 GB ... the limit 1.0737418 GB"), the preset/β conflict, SIGKILL/SIGINT/SIGTERM
//! of `run` and SIGKILL of `sweep` (staging left hidden, removed by the next run, the same
//! bytes on rerun; an interrupted swap put back), and every count of a colliding dozen (paper and geometric, stochastic and
//! geometric bed, with surface hits) against its CSV rows and samples.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::cli::{
    bin, f, json, ok, peak_rss, refused, rows, s, saltation, stderr, summary, write,
};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scene_path(name: &str) -> String {
    root()
        .join("scenes")
        .join(name)
        .to_str()
        .unwrap()
        .to_string()
}

/// The C-3 flow every small scene below uses.
const FLOW: &str = "[flow]\nshear_velocity = 0.0429\ncritical_shear_velocity = 0.0168\n\
                    depth = 0.05\nslope = 0.005\n";

// ---------------------------------------------------------------------------------------------
// Finding: a run without collisions holds every hop of a grain in memory
// ---------------------------------------------------------------------------------------------

/// README.md:635-638: "`saltation run` holds no hops, collisions or trajectory samples:
/// `collisions.csv` is written as collisions are resolved, and `hops.csv` and
/// `trajectories.csv` pass through bounded buffers (1 MB of hop rows in `saltation run` ...)";
/// docs/model.md §3.6 "Memory: one chunk per file ... whatever the number of records" (the
/// summary keeps up to 10⁶ counted values: 3 f64 = 24 B a hop, twice with the physical
/// statistics). Done: one grain of C-3 for 10 000 s and for 80 000 s (21 550 and 172 609
/// hops). Expected: the peak RSS grows by well under 100 B a hop (the collision world,
/// measured the same way with two grains, grows by 55 B a hop: 11.4 → 15.0 MB from 21 575 to
/// 86 428 hops). Seen: 13.7 → 54.0 MB, 267 B a hop (191 MB at 690 681 hops): `simulate` in
/// src/sim/run.rs keeps the grain's `hops` for its whole life and clones them into its
/// `GrainRun` at the end; only its trajectory is emitted in chunks.
#[test]
fn a_long_single_grain_run_holds_its_hops_in_bounded_memory() {
    let dir = tempfile::tempdir().unwrap();
    let short = write(
        dir.path(),
        "short.toml",
        &format!("duration = 10000.0\n{FLOW}"),
    );
    let long = write(
        dir.path(),
        "long.toml",
        &format!("duration = 80000.0\n{FLOW}"),
    );
    let (o1, o2) = (dir.path().join("o1"), dir.path().join("o2"));
    let m1 = peak_rss(&short, &o1);
    let m2 = peak_rss(&long, &o2);
    let (h1, h2) = (
        summary(&o1)["counters"]["hops"].as_f64().unwrap(),
        summary(&o2)["counters"]["hops"].as_f64().unwrap(),
    );
    let per_hop = (m2 as f64 - m1 as f64) / (h2 - h1);
    assert!(
        per_hop < 100.0,
        "peak RSS {:.1} MB at {h1} hops, {:.1} MB at {h2} hops: {per_hop:.0} B a hop",
        m1 as f64 / 1e6,
        m2 as f64 / 1e6
    );
}

/// The same measure for the collision world (two grains released 1 s apart, far enough not to
/// overlap; paper response, β ≤ 1): the hops stream. Held: about 55 B a hop, the summary's
/// exact values.
#[test]
fn the_collision_world_streams_its_hops() {
    let dir = tempfile::tempdir().unwrap();
    let sc = |d: &str| {
        format!(
            "duration = {d}\n{FLOW}[grains]\ncount = 2\n[grains.release]\ninterval = 1.0\n\
             [collision]\nmodel = \"paper\"\nbeta_max = 1.0\n"
        )
    };
    let a = write(dir.path(), "a.toml", &sc("3000.0"));
    let b = write(dir.path(), "b.toml", &sc("12000.0"));
    let (o1, o2) = (dir.path().join("o1"), dir.path().join("o2"));
    let m1 = peak_rss(&a, &o1);
    let m2 = peak_rss(&b, &o2);
    let (h1, h2) = (
        summary(&o1)["counters"]["hops"].as_f64().unwrap(),
        summary(&o2)["counters"]["hops"].as_f64().unwrap(),
    );
    let per_hop = (m2 as f64 - m1 as f64) / (h2 - h1);
    assert!(per_hop < 100.0, "{per_hop:.0} B a hop ({m1} → {m2} B)");
}

// ---------------------------------------------------------------------------------------------
// Finding: integer flags outside their type get clap's usage error, without the range
// ---------------------------------------------------------------------------------------------

/// Every other bad flag value is one line `--flag = value: must be ...` with exit status 1
/// (e.g. `--seeds = 0: must be in [1, 1000]`, `--threads = 0: must be in [1, 1024]`,
/// `--resamples = 50: must be 0 (no intervals) or in [100, 100000]`), and README.md:866-867
/// says absurd `--resamples`, `--n` and `--repeat` "get one line naming the field and its
/// range". Done: a negative, fractional or beyond-u64 value for each integer flag. Seen:
/// `error: invalid value '-1' for '--seed <SEED>': invalid digit found in string`, a blank
/// line, `For more information, try '--help'.`, exit status 2, no range.
#[test]
fn integer_flags_out_of_their_type_get_one_line_with_the_range() {
    let c3 = scene_path("C-3.toml");
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().join("o");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["run", &c3, "--out", s(&o), "--seed", "-1"], "--seed"),
        (
            vec!["run", &c3, "--out", s(&o), "--seed", "99999999999999999999"],
            "--seed",
        ),
        (
            vec![
                "reproduce",
                "--quick",
                "--out",
                s(&o),
                "--seeds",
                "99999999999999999999",
            ],
            "--seeds",
        ),
        (
            vec!["calibrate", "m.csv", "--resamples", "1e300"],
            "--resamples",
        ),
        (
            vec![
                "bench-problem",
                "--problem",
                "hop",
                "--integrator",
                "dopri5",
                "--repeat",
                "1e12",
            ],
            "--repeat",
        ),
        (
            vec!["sweep", "t.toml", "--check", "--threads", "-1"],
            "--threads",
        ),
        (
            vec!["merge", "x", "--bootstrap-seed", "-1"],
            "--bootstrap-seed",
        ),
    ];
    let mut bad = Vec::new();
    for (args, flag) in &cases {
        let r = saltation(args);
        let err = stderr(&r);
        let one_line = err.trim_end().lines().count() == 1;
        if r.status.code() != Some(1)
            || !one_line
            || !err.contains(flag)
            || !err.contains("must be")
        {
            bad.push(format!(
                "{}: status {:?}: {err}",
                args.join(" "),
                r.status.code()
            ));
        }
    }
    assert!(!o.exists(), "nothing may be written");
    assert!(bad.is_empty(), "{}", bad.join("\n---\n"));
}

/// `synth-collisions --n -1`: clap reads `-1` as another flag and says "unexpected argument
/// '-1' found", naming neither `--n` nor its range [1, 10000000] (`--n 100000000000` gets
/// `--n = 100000000000: must be in [1, 10000000]`).
#[test]
fn a_negative_n_is_refused_naming_n() {
    let r = saltation(&["synth-collisions", "--n", "-1"]);
    let err = refused(&r);
    assert!(
        err.contains("--n") && err.contains("[1, 10000000]"),
        "{err}"
    );
}

/// The brief of today's refusals: a bad flag value names the flag. `sweep --shard 3/2` (and
/// `--shard x`) says "shard 3/2: must be K/N with 0 <= K < N (e.g. 0/4), N >= 1": the value
/// and the rule, but not `--shard` (every other flag's refusal starts `--flag = value`).
#[test]
fn a_bad_shard_names_the_flag() {
    let sweep = scene_path("sweeps/t-star.toml");
    for v in ["3/2", "x"] {
        let err = refused(&saltation(&["sweep", &sweep, "--check", "--shard", v]));
        assert!(
            err.contains(&format!("--shard {v}")) || err.contains(&format!("--shard = {v}")),
            "{err}"
        );
    }
}

/// python/README.md:119-120: "`RunawayError` ...: collisions with β > 1 pumped a grain past
/// max(1000 u*, 10 m/s)"; the error itself (src/sim/run.rs:35), docs/model.md:888 and every
/// runaway in figures/report.md say "max(1000 u*, 10 m/s, 10 × the fastest release speed)".
#[test]
fn the_python_readme_states_the_runaway_threshold_of_the_error() {
    let readme = std::fs::read_to_string(root().join("python/README.md")).unwrap();
    let line = readme
        .lines()
        .skip_while(|l| !l.contains("`RunawayError`"))
        .take(3)
        .collect::<Vec<_>>()
        .join(" ");
    assert!(line.contains("10 × the fastest release speed"), "{line}");
    let report = std::fs::read_to_string(root().join("figures/report.md")).unwrap();
    assert!(report.contains("max(1000 u*, 10 m/s, 10 × the fastest release speed)"));
}

/// README.md "Calibrate": `synth-collisions --n 2000 ... > m.csv` "or your own films": the
/// films go to stdout. Piped into `head -1` (a user looking at the header), `synth-collisions
/// --n 100000` ends with "saltation: error: Broken pipe (os error 32)" and exit status 1;
/// `scene --template | head -1` ends quietly with 0. Expected: a closed stdout ends the
/// command quietly, as for `scene --template`.
#[test]
fn synth_collisions_into_a_closed_pipe_ends_quietly() {
    use std::io::{BufRead, BufReader};
    let mut child = bin()
        .args(["synth-collisions", "--n", "100000"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    assert!(line.starts_with("id,dt,"), "{line}");
    // the reader is dropped here: the pipe is closed
    let out = child.wait_with_output().unwrap();
    let err = stderr(&out);
    assert!(
        !err.contains("error"),
        "status {:?}: {err}",
        out.status.code()
    );
}

/// `synth-collisions --from-run DIR` of a run without a collision model (README.md's own
/// `run scenes/C-3.toml --out out/c3`): "out/c3/collisions.csv: No such file or directory (os
/// error 2)". The flag's help says "a `saltation run --out` directory ... of a scene with a
/// collision model"; the message names a missing file instead of the reason.
#[test]
fn films_of_a_run_without_collisions_say_why() {
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().join("c3");
    ok(&saltation(&[
        "run",
        &scene_path("C-3.toml"),
        "--out",
        s(&o),
    ]));
    let err = refused(&saltation(&["synth-collisions", "--from-run", s(&o)]));
    assert!(err.contains("collision model"), "{err}");
}

/// Held: the in-type bad values of the same flags get one line with the range, exit 1.
#[test]
fn in_type_bad_flag_values_get_one_line_with_the_range() {
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().join("o");
    let sweep = scene_path("sweeps/t-star.toml");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["reproduce", "--quick", "--out", s(&o), "--seeds", "0"],
            "--seeds = 0: must be in [1, 1000]",
        ),
        (
            vec!["reproduce", "--quick", "--out", s(&o), "--beta-max", "nan"],
            "--beta-max = NaN: must be in [1e-6, 1e6], or inf",
        ),
        (
            vec![
                "reproduce",
                "--quick",
                "--out",
                s(&o),
                "--beta-max",
                "1e300",
            ],
            "--beta-max = 1e300: must be in",
        ),
        (
            vec![
                "reproduce",
                "--quick",
                "--out",
                s(&o),
                "--seed",
                "18446744073709551615",
            ],
            "--seed must be at most 18446744073709551610",
        ),
        (
            vec!["calibrate", "m.csv", "--k-threshold", "-1"],
            "--k-threshold = -1: must be a finite number > 0",
        ),
        (
            vec!["calibrate", "m.csv", "--noise", "inf"],
            "--noise = inf: must be a number in [0, 0.5]",
        ),
        (
            vec!["calibrate", "m.csv", "--resamples", "50"],
            "--resamples = 50: must be 0 (no intervals) or in [100, 100000]",
        ),
        (
            vec!["synth-collisions", "--n", "100000000000"],
            "--n = 100000000000: must be in [1, 10000000]",
        ),
        (
            vec![
                "bench-problem",
                "--problem",
                "hop",
                "--integrator",
                "dopri5",
                "--repeat",
                "99999999999999",
            ],
            "--repeat = 99999999999999: must be in [1, 100000000]",
        ),
        (
            vec![
                "bench-problem",
                "--problem",
                "hop",
                "--integrator",
                "rk4",
                "--dt",
                "1e300",
            ],
            "--dt = 1e300: must be in [1e-7, 0.1]",
        ),
        (
            vec!["sweep", &sweep, "--check", "--threads", "100000"],
            "--threads = 100000: must be in [1, 1024]",
        ),
        (
            vec![
                "study",
                "sensitivity",
                "--quick",
                "--out",
                s(&o),
                "--trajectories",
                "1",
            ],
            "--trajectories = 1: must be in [2, 1000]",
        ),
        (
            vec![
                "study",
                "readings",
                "--quick",
                "--out",
                s(&o),
                "--seeds",
                "0",
            ],
            "--seeds = 0: must be in [4, 1000]",
        ),
    ];
    for (args, want) in &cases {
        let r = saltation(args);
        let err = refused(&r);
        assert!(err.contains(want), "{}: {err}", args.join(" "));
    }
    assert!(!o.exists(), "nothing may be written");
}

/// Held: `reproduce --preset beta-cap-1 --beta-max 2` is refused before anything runs (the
/// preset sets β), one line naming both flags.
#[test]
fn a_preset_that_sets_beta_refuses_beta_max() {
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().join("o");
    for p in [
        "beta-cap-1",
        "beta-constant",
        "explicit-capped",
        "density-capped",
        "deep-capped",
    ] {
        let r = saltation(&[
            "reproduce",
            "--quick",
            "--out",
            s(&o),
            "--preset",
            p,
            "--beta-max",
            "2",
        ]);
        let err = refused(&r);
        assert!(
            err.contains(&format!("--preset {p}")) && err.contains("--beta-max"),
            "{err}"
        );
    }
    assert!(!o.exists());
}

// ---------------------------------------------------------------------------------------------
// Finding: a sweep axis of a wrong-typed key gets serde's message, not the scene's
// ---------------------------------------------------------------------------------------------

fn sweep_check(dir: &Path, axis: &str) -> String {
    let base = scene_path("C-3.toml");
    let p = write(
        dir,
        "s.toml",
        &format!("base = {base:?}\nseeds = 2\n[axes]\n{axis}\n"),
    );
    let r = saltation(&["sweep", s(&p), "--check"]);
    refused(&r)
}

/// README.md:243-245: "a bad one gets the scene's own one-line message with the point in
/// front (``sweep point 1 (grains.diameter = -0.001): scene field `grains.diameter` = -0.001:
/// must be in [1e-5, 0.5]``)". Held for a float key. For an integer key the scene's own
/// message, in a file, is "scene field `grains.count` = -1: must be an integer in [1, 1000000]
/// (...)"; from an axis it is "scene does not parse: invalid value: integer `-1`, expected
/// usize in `grains.count` " (no range, a trailing blank).
#[test]
fn a_sweep_axis_of_a_bad_integer_gets_the_scenes_own_message() {
    let dir = tempfile::tempdir().unwrap();
    let err = sweep_check(dir.path(), "\"grains.count\" = [1, -1]");
    assert!(
        err.contains("sweep point 1 (grains.count = -1): scene field `grains.count` = -1: must be an integer in [1, 1000000]"),
        "{err}"
    );
}

/// The same for a choice key: the scene file says "scene field `bed.model` = 5: must be one of
/// stochastic, geometric (wanted string or table)"; the axis "invalid type: unit variant,
/// expected string only in `bed.model`" (a "unit variant" is serde's, not the user's).
#[test]
fn a_sweep_axis_of_a_bad_choice_names_the_choices() {
    let dir = tempfile::tempdir().unwrap();
    let err = sweep_check(dir.path(), "\"bed.model\" = [5]");
    assert!(
        err.contains("must be one of stochastic, geometric"),
        "{err}"
    );
}

/// Held: the README's own example, and a scene file's integer key.
#[test]
fn a_sweep_axis_of_a_bad_float_and_a_file_integer_get_the_scenes_message() {
    let dir = tempfile::tempdir().unwrap();
    let err = sweep_check(dir.path(), "\"grains.diameter\" = [0.004, -0.001]");
    assert!(
        err.contains("sweep point 1 (grains.diameter = -0.001): scene field `grains.diameter` = -0.001: must be in [1e-5, 0.5]"),
        "{err}"
    );
    let p = write(
        dir.path(),
        "c.toml",
        &format!("{FLOW}[grains]\ncount = -1\n"),
    );
    let err = refused(&saltation(&["scene", "--check", s(&p)]));
    assert!(
        err.contains("scene field `grains.count` = -1: must be an integer in [1, 1000000]"),
        "{err}"
    );
}

// ---------------------------------------------------------------------------------------------
// Finding (minor): a wrong-typed float or `integrator.method` key gets no range or choices
// ---------------------------------------------------------------------------------------------

/// README.md:869-870: "wrong-typed scene keys get one line naming the field and its range";
/// README.md:196 "what is allowed". Held for integer, boolean and most choice keys
/// (`grains.count = "3"`: "must be an integer in [1, 1000000]"; `bed.model = 5`: "must be one
/// of stochastic, geometric"). Seen for a float key: "scene does not parse: scene field
/// `grains.diameter` = "0.006": invalid type: string "0.006", expected f64" (no range; "f64"
/// is Rust's), and for `integrator.method = 5`: "invalid type: integer `5`, expected a
/// string" (no choices). (tests/trial7.rs accepted "f64" for `flow.slope = "0.005"`.)
#[test]
fn wrong_typed_float_and_method_keys_name_what_is_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let mut bad = Vec::new();
    for (body, want) in [
        ("[grains]\ndiameter = \"0.006\"", "[1e-5, 0.5]"),
        ("[grains]\ndiameter = true", "[1e-5, 0.5]"),
        ("[bed]\nfriction = \"0.1\"", "[0, 10]"),
        (
            "[integrator]\nmethod = 5",
            "dopri5, dop853, rodas, auto, rk4, verlet",
        ),
    ] {
        let p = write(
            dir.path(),
            "s.toml",
            &format!("duration = 0.5\n{FLOW}{body}\n"),
        );
        let err = refused(&saltation(&["scene", "--check", s(&p)]));
        if !err.contains(want) {
            bad.push(format!("{body:?}: {err}"));
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

// ---------------------------------------------------------------------------------------------
// Finding (minor): `numbers` echoes -1 as -1e0 and the scene's range in another notation
// ---------------------------------------------------------------------------------------------

/// `numbers --diameter -1 ...`: "--diameter = -1e0: must be in [1e-5, 5e-1] (the scene's
/// range)"; the scene says "`grains.diameter` = -1: must be in [1e-5, 0.5]" and every other
/// flag echoes what was typed (`--seeds = 0`, `--beta-max = 1e300`). Python's `numbers(
/// diameter=-1, ...)` says the same ("diameter = -1e0").
#[test]
fn numbers_echoes_the_value_and_the_scenes_range_as_the_scene_does() {
    let r = saltation(&[
        "numbers",
        "--diameter",
        "-1",
        "--density",
        "1080",
        "--shear-velocity",
        "0.04",
    ]);
    let err = refused(&r);
    assert!(
        err.contains("--diameter = -1:") && err.contains("[1e-5, 0.5]"),
        "{err}"
    );
    // The same notation in bench-problem: "--rtol = 5e-1: must be in [1e-14, 1e-1]" (the
    // scene: "`integrator.rtol` = ...: must be in [1e-14, 0.1]").
    let r = saltation(&[
        "bench-problem",
        "--problem",
        "hop",
        "--integrator",
        "dopri5",
        "--rtol",
        "0.5",
    ]);
    let err = refused(&r);
    assert!(
        err.contains("--rtol = 0.5:") && err.contains("[1e-14, 0.1]"),
        "{err}"
    );
}

// ---------------------------------------------------------------------------------------------
// Held: today's scene refusals
// ---------------------------------------------------------------------------------------------

/// docs/model.md §4: "One `validate()` names the field, the value and the allowed range for
/// every bad input"; README.md:196: "one line naming the field, its value and what is
/// allowed, and exit status 1. Nothing is written."
#[test]
fn bad_scene_fields_get_one_line_with_field_value_and_range() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&str, &str)] = &[
        ("[grains]\ndiameter = nan", "scene field `grains.diameter` = NaN: must be in [1e-5, 0.5]"),
        ("[grains]\ndiameter = inf", "scene field `grains.diameter` = inf: must be in [1e-5, 0.5]"),
        ("[grains]\ndiameter = 1e300", "scene field `grains.diameter` = 1e300: must be in [1e-5, 0.5]"),
        ("[grains]\ndiameter = 0.5000000000000001", "= 0.5000000000000001: must be in [1e-5, 0.5]"),
        ("[grains]\ncount = 99999999999999999999", "scene field `grains.count` = 99999999999999999999: must be an integer in [1, 1000000]"),
        ("[grains]\ncount = 1000001", "scene field `grains.count` = 1000001: must be in [1, 1000000]"),
        ("[grains]\ncount = \"3\"", "scene field `grains.count` = \"3\": must be an integer in [1, 1000000]"),
        ("seed = 18446744073709551616", "scene field `seed` = 18446744073709551616: must be an integer in [0, 18446744073709551615]"),
        ("duration = -1", "scene field `duration` = -1: must be in [1e-6, 1000000]"),
        ("[bed]\nfriction = -1.0", "scene field `bed.friction` = -1: must be in [0, 10]"),
        ("[bed]\nrestitution = 1.0000000000000002", "= 1.0000000000000002: must be in [0, 1]"),
        ("[bed]\nstop_apex_fraction = 0", "scene field `bed.stop_apex_fraction` = 0: must be in (0, 10]"),
        ("[bed]\nmax_repeated_impacts = 4294967296", "scene field `bed.max_repeated_impacts` = 4294967296: must be an integer in [1, 1000]"),
        ("[integrator]\nrtol = 1e300", "scene field `integrator.rtol` = 1e300: must be in [1e-14, 0.1]"),
        ("[integrator]\nmethod = \"rk4\"\ndt = 1e-12", "scene field `integrator.dt` = 1e-12: must be in [1e-9, 0.1]"),
        ("[output]\ntrajectories = 3", "scene field `output.trajectories` = 3: must be true or false"),
        ("[collision]\nmodel = \"paper\"\nbeta_max = -1", "scene field `collision.beta_max` = -1: must be in [1e-6, 1000000], or inf (no cap)"),
        ("[collision]\nmodel = \"paper\"\nmax_collisions = 1000000001", "must be in [1, 1000000000]"),
        ("[collision]\nmodel = \"paper\"\ncontact = \"fixed_step\"\ncheck_interval = 2", "scene field `collision.check_interval` = 2: must be in [1e-6, 1]"),
        ("[collision]\nmodel = \"geometric\"\nangle = \"uniform\"", "scene fields collision.angle, collision.model"),
        ("[collision]\nmodel = \"paper\"\nexclusion = \"none\"", "scene fields collision.exclusion, collision.contact"),
        ("[integrator]\nmethod = \"rk4\"\nrtol = 1e-3", "scene fields integrator.rtol/atol, integrator.method"),
        ("[output]\ndt_out = 1e-3", "scene fields output.dt_out, output.trajectories"),
        ("[bogus]\nx = 1", "unknown field `bogus`"),
    ];
    for (i, (body, want)) in cases.iter().enumerate() {
        let text = if body.starts_with('[') {
            format!("duration = 0.5\n{FLOW}{body}\n")
        } else {
            format!("{body}\n{FLOW}")
        };
        let p = write(dir.path(), &format!("s{i}.toml"), &text);
        let o = dir.path().join(format!("o{i}"));
        let err = refused(&saltation(&["run", s(&p), "--out", s(&o)]));
        assert!(err.contains(want), "{body:?}: {err}");
        assert!(!o.exists(), "{body:?}: nothing may be written");
    }
}

/// Held: an estimate and its limit read differently when they differ (src/scene/error.rs
/// `apart`): 357 914 colliding grains need "about 1.073742 GB", "more than the limit
/// 1.0737418 GB", and the bound they pass is named ("at most 357913 grains"); 10⁶ grains,
/// "about 3 GB" against "1.07 GB". The work bound: "1.0000001e6 grain·s exceeds the work bound
/// 1e6 grain·s".
#[test]
fn estimates_and_limits_read_differently() {
    let dir = tempfile::tempdir().unwrap();
    let sc = |n: u64| {
        format!(
            "duration = 0.5\n{FLOW}[grains]\ncount = {n}\n[grains.release]\ninterval = 1.0\n\
             [collision]\nmodel = \"paper\"\n"
        )
    };
    let p = write(dir.path(), "a.toml", &sc(357_914));
    let err = refused(&saltation(&["scene", "--check", s(&p)]));
    assert!(
        err.contains("about 1.073742 GB")
            && err.contains("the limit 1.0737418 GB")
            && err.contains("at most 357913 grains"),
        "{err}"
    );
    let p = write(dir.path(), "b.toml", &sc(1_000_000));
    let err = refused(&saltation(&["scene", "--check", s(&p)]));
    assert!(
        err.contains("about 3 GB") && err.contains("the limit 1.07 GB"),
        "{err}"
    );
    let p = write(
        dir.path(),
        "c.toml",
        &format!("duration = 1.0000001\n{FLOW}[grains]\ncount = 1000000\n"),
    );
    let err = refused(&saltation(&["scene", "--check", s(&p)]));
    assert!(
        err.contains("= 1.0000001e6 grain·s exceeds the work bound 1e6 grain·s"),
        "{err}"
    );
}

// ---------------------------------------------------------------------------------------------
// Held: the README walk-through
// ---------------------------------------------------------------------------------------------

/// README "Run a scene": `scene --template` prints a scene that parses and whose defaults are
/// a scene's own (the filled template equals the filled minimal C-3 scene); `run
/// scenes/C-3.toml` makes 23 hops (README.md: "10 s of one grain of C-3 is 23 hops") and writes
/// exactly summary.json and hops.csv (0644), with the columns and keys the README lists.
#[test]
fn the_readme_run_walkthrough() {
    let dir = tempfile::tempdir().unwrap();
    let t = saltation(&["scene", "--template"]);
    ok(&t);
    let template = write(dir.path(), "my.toml", &String::from_utf8(t.stdout).unwrap());
    let minimal = write(
        dir.path(),
        "min.toml",
        &format!("{FLOW}[grains]\ndiameter = 0.006\ndensity = 1080.0\n"),
    );
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    ok(&saltation(&["run", s(&template), "--out", s(&a)]));
    ok(&saltation(&["run", s(&minimal), "--out", s(&b)]));
    assert_eq!(summary(&a)["scene"], summary(&b)["scene"]);

    let out = dir.path().join("c3");
    ok(&saltation(&[
        "run",
        &scene_path("C-3.toml"),
        "--out",
        s(&out),
    ]));
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, ["hops.csv", "summary.json"]);
    use std::os::unix::fs::PermissionsExt;
    let mode = std::fs::metadata(out.join("hops.csv"))
        .unwrap()
        .permissions()
        .mode()
        & 0o777;
    assert_eq!(mode & 0o600, 0o600);
    let sm = summary(&out);
    assert_eq!(sm["counters"]["hops"], 23);
    for k in [
        "d_star",
        "theta",
        "t_star",
        "re_star",
        "settling_velocity",
        "critical_shear_velocity",
        "critical_shear_velocity_source",
        "z0",
    ] {
        assert!(sm["numbers"].get(k).is_some(), "numbers.{k}");
    }
    for st in ["sh_over_d", "sl_over_d", "sv_over_ustar"] {
        for k in ["mean", "std", "median", "p95", "max", "n"] {
            assert!(sm["stats"][st].get(k).is_some(), "stats.{st}.{k}");
        }
    }
    for k in [
        "hops",
        "hops_counted",
        "relaunches",
        "surface_hits",
        "rhs_evals",
        "wall_seconds",
    ] {
        assert!(sm["counters"].get(k).is_some(), "counters.{k}");
    }
    let hops = rows(&out.join("hops.csv"));
    assert_eq!(hops.len(), 23);
    for k in [
        "particle",
        "hop",
        "t_takeoff",
        "t_impact",
        "duration",
        "sl",
        "sh",
        "sv",
        "relaunched",
        "cut",
        "pair_collisions",
        "surface_hits",
        "counted",
    ] {
        assert!(hops[0].contains_key(k), "hops.csv column {k}");
    }
}

/// README "reproduce": `--quick --out DIR` writes its six files and prints its wall time
/// ("9 conditions in … s"); the numbers README.md:75-80 quotes from figures/report.md: 26
/// runaways and 5 release overlaps, and no condition loses more than four of its six seeds.
#[test]
fn reproduce_quick_and_the_committed_report() {
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().join("fresh/rq");
    let r = saltation(&["reproduce", "--quick", "--out", s(&o)]);
    ok(&r);
    let err = stderr(&r);
    assert!(
        err.trim_end()
            .lines()
            .last()
            .unwrap()
            .contains("9 conditions in "),
        "{err}"
    );
    for f in [
        "fig11.png",
        "fig12.png",
        "fig13.png",
        "fig_published.png",
        "report.json",
        "report.md",
    ] {
        assert!(o.join(f).is_file(), "{f}");
    }
    let report = std::fs::read_to_string(root().join("figures/report.md")).unwrap();
    let failed: Vec<&str> = report
        .lines()
        .filter(|l| l.starts_with("- ") && l.contains("(seed "))
        .collect();
    assert_eq!(
        failed.iter().filter(|l| l.contains(" reached ")).count(),
        26
    );
    assert_eq!(
        failed
            .iter()
            .filter(|l| l.contains(" is released at "))
            .count(),
        5
    );
    let mut lost: HashMap<&str, usize> = HashMap::new();
    for l in &failed {
        *lost
            .entry(l[2..].split(" (seed").next().unwrap())
            .or_default() += 1;
    }
    assert!(lost.values().all(|&n| n <= 4), "{lost:?}");
    assert!(report.contains("in 16 of 24 multi runs"));
}

// ---------------------------------------------------------------------------------------------
// Held: killed mid-write
// ---------------------------------------------------------------------------------------------

/// 30 grains of the paper's scene for 1000 s each (β ≤ 1, no trajectories): a few seconds.
fn long_scene(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(scene_path("paper-multi.toml"))
        .unwrap()
        .replace("duration = 10.0", "duration = 1000.0")
        .replace("model = \"paper\"", "model = \"paper\"\nbeta_max = 1.0");
    write(dir, "long.toml", &text)
}

/// The names in `dir` (hidden ones included).
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    v.sort();
    v
}

/// Starts `saltation ARGS`, waits until a hidden staging folder appears in `parent` (the run
/// is writing), then 0.5 s more, and sends `sig`; returns the exit status. The process must
/// still be running when the signal is sent.
fn kill_mid_write(args: &[&str], staging_in: &Path, sig: &str) -> Option<i32> {
    let mut child: Child = bin()
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !names(staging_in)
        .iter()
        .any(|n| n.contains(".saltation-staging."))
    {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "no staging folder appeared"
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it was killed"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(500));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the run ended before it was killed"
    );
    let st = Command::new("kill")
        .args(["-s", sig, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    child.wait().unwrap().code()
}

fn same_set(a: &Path, b: &Path) {
    assert_eq!(names(a), names(b));
    for n in names(a) {
        let (x, y) = (
            std::fs::read(a.join(&n)).unwrap(),
            std::fs::read(b.join(&n)).unwrap(),
        );
        if n == "summary.json" {
            let (mut x, mut y): (serde_json::Value, serde_json::Value) = (
                serde_json::from_slice(&x).unwrap(),
                serde_json::from_slice(&y).unwrap(),
            );
            x["counters"]["wall_seconds"] = 0.into();
            y["counters"]["wall_seconds"] = 0.into();
            assert_eq!(x, y, "summary.json");
        } else {
            assert!(x == y, "{n} differs");
        }
    }
}

/// README.md:170-185: a run writes into a hidden `.DIR.saltation-staging.*` folder beside
/// DIR; SIGKILL can leave it, "it is never an output, and the next run into the same DIR
/// removes it"; Ctrl-C or SIGTERM: exit status 130, DIR left as it was. Held: SIGKILL left
/// only the staging folder (DIR not created); the rerun removed it and wrote the bytes of an
/// uninterrupted run; SIGINT and SIGTERM of a rerun with another seed exited 130 and left the
/// first set byte for byte, with no staging folder.
#[test]
fn a_run_killed_mid_write_leaves_only_hidden_staging_and_reruns_whole() {
    let dir = tempfile::tempdir().unwrap();
    let scene = long_scene(dir.path());
    let work = dir.path().join("work");
    std::fs::create_dir(&work).unwrap();
    let (reference, out) = (dir.path().join("ref"), work.join("o"));
    ok(&saltation(&["run", s(&scene), "--out", s(&reference)]));

    let code = kill_mid_write(&["run", s(&scene), "--out", s(&out)], &work, "KILL");
    assert_eq!(code, None, "SIGKILL");
    let left = names(&work);
    assert_eq!(left.len(), 1, "{left:?}");
    assert!(left[0].starts_with(".o.saltation-staging."), "{left:?}");

    ok(&saltation(&["run", s(&scene), "--out", s(&out)]));
    assert_eq!(names(&work), ["o"]);
    same_set(&reference, &out);

    for sig in ["INT", "TERM"] {
        let code = kill_mid_write(
            &["run", s(&scene), "--out", s(&out), "--seed", "7"],
            &work,
            sig,
        );
        assert_eq!(code, Some(130), "SIG{sig}");
        assert_eq!(names(&work), ["o"], "SIG{sig}");
        same_set(&reference, &out);
    }
}

/// README.md:183-185: "killed in the instant its new set is swapped in, it leaves the
/// previous set hidden beside `DIR`, and the next run puts it back first". Simulated: a set
/// renamed to `.o.saltation-old.<dead pid>.0` with no `o`. Held: a refused run (bad scene)
/// leaves it alone; the next good run puts it back and replaces it, leaving only `o` with the
/// new run's files (a previous set's `collisions.csv` and `trajectories.csv` are gone with it:
/// "`DIR` then holds exactly this run's files").
#[test]
fn an_interrupted_swap_is_put_back_and_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let work = dir.path().join("work");
    std::fs::create_dir(&work).unwrap();
    let dozen_scene = write(
        dir.path(),
        "d.toml",
        &dozen("paper", "", "0.0429", "0.05", "1.0"),
    );
    let o = work.join("o");
    ok(&saltation(&["run", s(&dozen_scene), "--out", s(&o)]));
    assert_eq!(
        names(&o),
        [
            "collisions.csv",
            "hops.csv",
            "summary.json",
            "trajectories.csv"
        ]
    );
    let mut pid = 4_000_000u32;
    while Path::new(&format!("/proc/{pid}")).exists() {
        pid += 1;
    }
    let old = work.join(format!(".o.saltation-old.{pid}.0"));
    std::fs::rename(&o, &old).unwrap();
    let bad = write(dir.path(), "bad.toml", "bogus = 1\n");
    refused(&saltation(&["run", s(&bad), "--out", s(&o)]));
    assert!(old.is_dir() && !o.exists());
    ok(&saltation(&[
        "run",
        &scene_path("C-3.toml"),
        "--out",
        s(&o),
        "--seed",
        "5",
    ]));
    assert_eq!(names(&work), ["o"]);
    assert_eq!(names(&o), ["hops.csv", "summary.json"]);
    assert_eq!(summary(&o)["seed"], 5);
}

/// README.md:251-253: "a killed sweep (even by SIGKILL) resumes where it stopped, recomputing
/// nothing". Held: after a SIGKILL partway, `sweep --check --out` counts the complete runs, the
/// rerun completes the rest, leaves no staging folder, and merges to the bytes of a sweep run
/// whole.
#[test]
fn a_sweep_killed_mid_write_resumes_to_the_same_merge() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(scene_path("sweeps/t-star.toml"))
        .unwrap()
        .replace("duration = 3.0", "duration = 100.0");
    let sweep = write(dir.path(), "long.toml", &text);
    let (whole, part) = (dir.path().join("whole"), dir.path().join("part"));
    ok(&saltation(&["sweep", s(&sweep), "--out", s(&whole)]));

    let mut child = bin()
        .args(["sweep", s(&sweep), "--out", s(&part)])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    loop {
        let done = part.join("runs").is_dir()
            && names(&part.join("runs"))
                .iter()
                .filter(|n| !n.starts_with('.'))
                .count()
                >= 3;
        if done {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(30));
        assert!(
            child.try_wait().unwrap().is_none(),
            "the sweep ended before it was killed"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let complete = names(&part.join("runs"))
        .iter()
        .filter(|n| !n.starts_with('.'))
        .count();
    assert!(complete < 24, "killed too late");
    let check = saltation(&["sweep", s(&sweep), "--check", "--out", s(&part)]);
    ok(&check);
    let text = String::from_utf8_lossy(&check.stdout).to_string() + &stderr(&check);
    assert!(text.contains("holds this sweep"), "{text}");

    ok(&saltation(&["sweep", s(&sweep), "--out", s(&part)]));
    assert!(names(&part.join("runs"))
        .iter()
        .all(|n| !n.starts_with('.')));
    ok(&saltation(&["merge", s(&whole)]));
    ok(&saltation(&["merge", s(&part)]));
    for f in ["runs.csv", "points.csv"] {
        assert!(
            std::fs::read(whole.join(f)).unwrap() == std::fs::read(part.join(f)).unwrap(),
            "{f}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Held: one colliding run's outputs agree with each other
// ---------------------------------------------------------------------------------------------

fn dozen(model: &str, extra: &str, ustar: &str, depth: &str, beta_max: &str) -> String {
    format!(
        "seed = 3\nduration = 4.0\n[flow]\nshear_velocity = {ustar}\ncritical_shear_velocity = 0.0168\n\
         depth = {depth}\nslope = 0.005\n[grains]\ndiameter = 0.006\ndensity = 1080.0\ncount = 12\n\
         [grains.release]\nschedule = \"paper\"\nheights = [0.5, 2.0, 3.5]\ninterval = 0.1\njitter = 0.1\n\
         [collision]\nmodel = \"{model}\"\nbeta_max = {beta_max}\n[output]\ntrajectories = true\ndt_out = 1e-4\n{extra}"
    )
}

/// README.md:187-195, 148-162: `summary.json`'s `hops`/`hops_counted` count the rows; the
/// collision count is `collisions.csv`'s rows; `per_grain_second` = 2·count/Σ lifetimes;
/// every hop counts its `pair_collisions`; `relaunches` and `surface_hits` may exceed the rows'
/// sums only by the last hop in flight; SH is the highest point of the grain's bottom above the
/// crests over the hop; `Phi` is NaN with `model = "geometric"`. Held for a dozen grains under
/// the paper and the geometric response, on the stochastic and the geometric bed, and with
/// β ≤ 20 in a 3 cm flow (surface hits): each hop's `pair_collisions` equals the collisions of
/// its grain in (t_takeoff, t_impact]; the samples never rise above SH (1e-12 D) and reach it
/// within 2e-3 D at dt_out = 1e-4 s; the statistics are those of the counted rows.
#[test]
fn a_colliding_dozen_agrees_with_its_own_files() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("paper", dozen("paper", "", "0.0429", "0.05", "1.0")),
        ("geometric", dozen("geometric", "", "0.0429", "0.05", "1.0")),
        (
            "geometric-bed",
            dozen(
                "geometric",
                "[bed]\nmodel = \"geometric\"\n",
                "0.07",
                "0.05",
                "1.0",
            ),
        ),
        ("surface", dozen("paper", "", "0.0429", "0.03", "20.0")),
    ];
    for (name, text) in &cases {
        let p = write(dir.path(), &format!("{name}.toml"), text);
        let o = dir.path().join(name);
        ok(&saltation(&["run", s(&p), "--out", s(&o)]));
        let sm = json(&o.join("summary.json"));
        let hops = rows(&o.join("hops.csv"));
        let cols = rows(&o.join("collisions.csv"));
        let traj = rows(&o.join("trajectories.csv"));
        let c = &sm["counters"];
        assert_eq!(c["hops"].as_u64().unwrap() as usize, hops.len(), "{name}");
        let counted: Vec<_> = hops.iter().filter(|h| h["counted"] == "true").collect();
        assert_eq!(
            c["hops_counted"].as_u64().unwrap() as usize,
            counted.len(),
            "{name}"
        );
        let count = sm["collisions"]["count"].as_u64().unwrap() as usize;
        assert_eq!(count, cols.len(), "{name}");
        assert!(count > 10, "{name}: {count} collisions");
        let life = 12.0 * 4.0;
        let pgs = sm["collisions"]["per_grain_second"].as_f64().unwrap();
        assert!(
            (pgs - 2.0 * count as f64 / life).abs() < 1e-12,
            "{name}: {pgs}"
        );
        let relaunched = hops.iter().filter(|h| h["relaunched"] == "true").count() as u64;
        let surface: u64 = hops
            .iter()
            .map(|h| h["surface_hits"].parse::<u64>().unwrap())
            .sum();
        assert!(c["relaunches"].as_u64().unwrap() >= relaunched, "{name}");
        assert!(c["surface_hits"].as_u64().unwrap() >= surface, "{name}");
        if *name == "surface" {
            assert!(surface > 0, "the 3 cm flow must have surface hits");
        }
        if name.starts_with("geometric") {
            assert!(cols.iter().all(|r| r["Phi"] == "NaN"), "{name}: Phi");
        }

        let d = sm["scene"]["grains"]["diameter"].as_f64().unwrap();
        let crest = sm["scene"]["bed"]["crest_level"].as_f64().unwrap();
        let mut samples: HashMap<usize, Vec<(f64, f64)>> = HashMap::new();
        for r in &traj {
            samples
                .entry(r["particle"].parse().unwrap())
                .or_default()
                .push((f(r, "t"), f(r, "z")));
        }
        for h in &hops {
            let p: usize = h["particle"].parse().unwrap();
            let (t0, t1) = (f(h, "t_takeoff"), f(h, "t_impact"));
            let n = cols
                .iter()
                .filter(|r| {
                    (r["a"].parse::<usize>().unwrap() == p || r["b"].parse::<usize>().unwrap() == p)
                        && f(r, "t") > t0
                        && f(r, "t") <= t1
                })
                .count();
            assert_eq!(
                n,
                h["pair_collisions"].parse::<usize>().unwrap(),
                "{name}: grain {p} hop {}",
                h["hop"]
            );
            let top = samples[&p]
                .iter()
                .filter(|(t, _)| *t >= t0 && *t <= t1)
                .map(|(_, z)| z - d / 2.0 - crest)
                .fold(f64::NEG_INFINITY, f64::max);
            if top.is_finite() {
                let sh = f(h, "sh");
                assert!(
                    top <= sh + 1e-12 * d,
                    "{name}: grain {p} hop {}: sample {top} above sh {sh}",
                    h["hop"]
                );
                assert!(
                    sh - top < 2e-3 * d,
                    "{name}: grain {p} hop {}: sh {sh}, samples reach {top}",
                    h["hop"]
                );
            }
        }
        let sh: Vec<f64> = counted.iter().map(|h| f(h, "sh") / d).collect();
        let st = &sm["stats"]["sh_over_d"];
        assert_eq!(st["n"].as_u64().unwrap() as usize, sh.len(), "{name}");
        let mean = sh.iter().sum::<f64>() / sh.len() as f64;
        assert!(
            (st["mean"].as_f64().unwrap() - mean).abs() < 1e-12 * mean,
            "{name}"
        );
        let max = sh.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(st["max"].as_f64().unwrap(), max, "{name}");
    }
}

/// README.md:160-162: "`per_grain_second` is `2 · count / Σ lifetimes`, where a grain's
/// lifetime runs from its release to the end of the run or to the time it came to rest for
/// good". Held with `on_stop = "rest"` in a slow flow (u* = 0.025 m/s: 6 of 12 grains rest):
/// a resting grain's samples end at its rest, its lifetime ends at its last impact, and the
/// reported rate equals 2·27/Σ to the last bit's order.
#[test]
fn per_grain_second_stops_counting_at_rest() {
    let dir = tempfile::tempdir().unwrap();
    let text = dozen(
        "paper",
        "[bed]\non_stop = \"rest\"\n",
        "0.025",
        "0.05",
        "1.0",
    );
    let p = write(dir.path(), "rest.toml", &text);
    let o = dir.path().join("o");
    ok(&saltation(&["run", s(&p), "--out", s(&o)]));
    let sm = summary(&o);
    let hops = rows(&o.join("hops.csv"));
    let traj = rows(&o.join("trajectories.csv"));
    let mut span: HashMap<usize, (f64, f64)> = HashMap::new();
    for r in &traj {
        let e = span
            .entry(r["particle"].parse().unwrap())
            .or_insert((f64::INFINITY, f64::NEG_INFINITY));
        e.0 = e.0.min(f(r, "t"));
        e.1 = e.1.max(f(r, "t"));
    }
    let mut last_impact: HashMap<usize, f64> = HashMap::new();
    for h in &hops {
        let e = last_impact
            .entry(h["particle"].parse().unwrap())
            .or_insert(0.0);
        *e = e.max(f(h, "t_impact"));
    }
    let (mut life, mut resting) = (0.0, 0);
    for g in 0..12 {
        let (t0, t_last) = span[&g];
        if t_last < t0 + 4.0 - 2e-4 {
            resting += 1;
            life += last_impact[&g] - t0;
        } else {
            life += 4.0;
        }
    }
    assert_eq!(resting, sm["counters"]["grains_resting"].as_u64().unwrap());
    assert!(resting > 0);
    let count = sm["collisions"]["count"].as_f64().unwrap();
    let pgs = sm["collisions"]["per_grain_second"].as_f64().unwrap();
    assert!(
        (pgs - 2.0 * count / life).abs() < 1e-12 * pgs,
        "{pgs} against {}",
        2.0 * count / life
    );
}
