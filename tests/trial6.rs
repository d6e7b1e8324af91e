//! Trial 6 (17–18 Dec): a new user's trial away from the geometric bed: listed releases of
//! grains of different sizes and densities under every integrator, sweeps and merge,
//! `calibrate` with good and bad inputs, output directories and interrupted runs, and invalid
//! scenes. Tests of bugs still present are `#[ignore = "trial 6: …"]`. Nine of the ten
//! findings were fixed the same evening, the tenth (`submit.sh` checked a merge option,
//! `--fit`, only when the merge job ran) on 18 Dec; their tests now assert the fixed
//! behaviour, and their doc comments still describe what the trial saw before the fix.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;
use common::cli::{bin, saltation};

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "status {:?}: {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn c3() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/C-3.toml")
}

/// A CSV file as its header and rows of fields.
fn read_csv(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    (header, rows)
}

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

/// Every number of a JSON text by its dotted path, parsed from its own digits with Rust's
/// correctly rounded `str::parse` (not through serde_json's default number parser, which is
/// not correctly rounded).
fn json_numbers(text: &str) -> HashMap<String, f64> {
    struct P<'a> {
        s: &'a [u8],
        i: usize,
        out: HashMap<String, f64>,
    }
    impl P<'_> {
        fn ws(&mut self) {
            while self.i < self.s.len() && (self.s[self.i] as char).is_whitespace() {
                self.i += 1;
            }
        }
        fn string(&mut self) -> String {
            assert_eq!(self.s[self.i], b'"');
            self.i += 1;
            let start = self.i;
            while self.s[self.i] != b'"' {
                if self.s[self.i] == b'\\' {
                    self.i += 1;
                }
                self.i += 1;
            }
            let v = String::from_utf8_lossy(&self.s[start..self.i]).into_owned();
            self.i += 1;
            v
        }
        fn value(&mut self, path: &str) {
            self.ws();
            match self.s[self.i] {
                b'{' => {
                    self.i += 1;
                    loop {
                        self.ws();
                        if self.s[self.i] == b'}' {
                            self.i += 1;
                            break;
                        }
                        let k = self.string();
                        self.ws();
                        assert_eq!(self.s[self.i], b':');
                        self.i += 1;
                        let p = if path.is_empty() {
                            k
                        } else {
                            format!("{path}.{k}")
                        };
                        self.value(&p);
                        self.ws();
                        if self.s[self.i] == b',' {
                            self.i += 1;
                        }
                    }
                }
                b'[' => {
                    self.i += 1;
                    let mut n = 0;
                    loop {
                        self.ws();
                        if self.s[self.i] == b']' {
                            self.i += 1;
                            break;
                        }
                        self.value(&format!("{path}.{n}"));
                        n += 1;
                        self.ws();
                        if self.s[self.i] == b',' {
                            self.i += 1;
                        }
                    }
                }
                b'"' => {
                    self.string();
                }
                _ => {
                    let start = self.i;
                    while self.i < self.s.len() && !b",}] \n\r\t".contains(&self.s[self.i]) {
                        self.i += 1;
                    }
                    let tok = std::str::from_utf8(&self.s[start..self.i]).unwrap();
                    if let Ok(v) = tok.parse::<f64>() {
                        self.out.insert(path.to_owned(), v);
                    }
                }
            }
        }
    }
    let mut p = P {
        s: text.as_bytes(),
        i: 0,
        out: HashMap::new(),
    };
    p.value("");
    p.out
}

// ---------------------------------------------------------------------------------------------
// Sweeps and merge
// ---------------------------------------------------------------------------------------------

/// `merge` reads each run's `summary.json` and writes its numbers into `runs.csv` (and their
/// means into `points.csv`); README: "`runs.csv`: one row per run: … every number of its
/// summary by dotted name". Some numbers come out one unit in the last place away from the
/// summary's: the point below (C-3, D = 4 mm, restitution 0.5, 5 s, seed 1) has
/// `stats.sh_over_d.std` = 1.7740462396680783 in `summary.json` and 1.7740462396680785 in
/// `runs.csv`, and two more such numbers (`stats_physical.sl.median`, `stats_physical.sv.max`).
/// Over the trial's 2 × 2 × 2 sweep, 30 of the runs' numbers and 11 of the points' means
/// differed by 1 ulp from those computed from the summaries. `src/studies/merge.rs` parses the
/// summaries with `serde_json::from_str`, and serde_json is built without its
/// `float_roundtrip` feature (Cargo.toml: `serde_json = "1"`), whose default parser is not
/// correctly rounded.
#[test]
fn merged_numbers_equal_the_run_summaries_bit_for_bit() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("s.toml");
    std::fs::write(
        &sweep,
        format!(
            "base = {:?}\nseeds = [1]\n[axes]\n\"grains.diameter\" = [0.004]\n\"bed.restitution\" = [0.5]\nduration = [5.0]\n",
            c3().to_str().unwrap()
        ),
    )
    .unwrap();
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    ok(&saltation(&["sweep", sweep.to_str().unwrap(), "--out", o]));
    ok(&saltation(&["merge", o]));
    let (header, rows) = read_csv(&out.join("runs.csv"));
    assert_eq!(rows.len(), 1);
    let id = &rows[0][col(&header, "id")];
    let summary = json_numbers(
        &std::fs::read_to_string(out.join("runs").join(id).join("summary.json")).unwrap(),
    );
    let mut differ = Vec::new();
    let mut compared = 0;
    for (j, name) in header.iter().enumerate() {
        let Some(&want) = summary.get(name) else {
            continue;
        };
        let got: f64 = rows[0][j].parse().unwrap();
        compared += 1;
        if got.to_bits() != want.to_bits() {
            differ.push(format!("{name}: summary.json {want:?}, runs.csv {got:?}"));
        }
    }
    assert!(compared > 50, "only {compared} columns compared");
    assert!(
        differ.is_empty(),
        "{} of {compared} numbers differ:\n{}",
        differ.len(),
        differ.join("\n")
    );
}

/// `merge --resamples` has a lower bound (100) but no upper one: 10^11 resamples abort the
/// process with "memory allocation of 800000000000 bytes failed" (SIGABRT, exit status 134,
/// a stack trace on stderr) instead of a one-line refusal naming the flag and its range, as
/// `--resamples = 0: must be at least 100` does. It needs a point with at least 4 seeds (below
/// 4 no interval is computed, and the same flag passes). (10^7 resamples ran for more than a
/// minute before the trial stopped it.)
#[test]
fn merge_refuses_an_absurd_resample_count() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("s.toml");
    std::fs::write(
        &sweep,
        format!(
            "base = {:?}\nseeds = 4\n[axes]\nduration = [1.0]\n",
            c3().to_str().unwrap()
        ),
    )
    .unwrap();
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    ok(&saltation(&["sweep", sweep.to_str().unwrap(), "--out", o]));
    let r = saltation(&["merge", o, "--resamples", "100000000000"]);
    let err = stderr(&r);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(err.contains("--resamples = 100000000000"), "{err}");
    assert!(
        !err.contains("memory allocation") && !err.contains("panicked"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}

/// Bad sweep files the existing tests do not cover, each refused in one line naming the field,
/// exit status 1, nothing written (held up in the trial).
#[test]
fn more_bad_sweep_files_are_refused_naming_the_field() {
    let tmp = tempfile::tempdir().unwrap();
    let base = format!("base = {:?}\n", c3().to_str().unwrap());
    let cases: &[(&str, &str)] = &[
        ("seeds = 2\naxes = 3\n", "sweep field `axes` = 3"),
        (
            "seeds = 2\n[axes]\n\"grains.diameter\" = 0.004\n",
            "sweep field `axes.\"grains.diameter\"` = 0.004: must be a non-empty list",
        ),
        (
            "seeds = 2\n[axes]\n\"grains.release.foo\" = [1]\n",
            "unknown field `foo`",
        ),
        (
            "seeds = 2\n[axes]\n\"nosuch.key\" = [1]\n",
            "unknown field `nosuch`",
        ),
        (
            "seeds = 2\n[axes]\n\"bed.restitution\" = [nan]\n",
            "scene field `bed.restitution` = NaN: must be in [0, 1]",
        ),
        (
            "seeds = 2\n[axes]\n\"flow.depth\" = [nan]\n",
            "scene field `flow.depth` = NaN",
        ),
        (
            "seeds = 2\n[axes]\nt_star = [nan]\n",
            "scene field `t_star` = NaN",
        ),
        ("seeds = nan\n", "sweep field `seeds` = nan"),
        ("seeds = 1.5\n", "sweep field `seeds` = 1.5"),
        ("seeds = []\n", "sweep field `seeds` = []"),
        ("seeds = 2\nrecords = \"yes\"\n", "sweep field `records`"),
        (
            "seeds = 2\n[axes]\n\"grains..diameter\" = [0.004]\n",
            "must be a dotted scene key",
        ),
        (
            "seeds = 2\n[axes]\n\"integrator.method\" = [\"bogus\"]\n",
            "scene field `integrator.method` = \"bogus\": must be one of",
        ),
        ("seeds = 2\npoints = []\n", "sweep field `points` = 0"),
        (
            "seeds = 2\n[scene]\nduration = 1.0\n",
            "sweep field `base` = with [scene]",
        ),
    ];
    for (i, (body, want)) in cases.iter().enumerate() {
        let p = tmp.path().join(format!("bad{i}.toml"));
        std::fs::write(&p, format!("{base}{body}")).unwrap();
        let out = tmp.path().join(format!("out{i}"));
        let o = saltation(&["sweep", p.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        let msg = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{body}: {msg}");
        assert!(msg.contains(want), "{body}:\n{msg}\nwants: {want}");
        assert!(!msg.contains("panicked"), "{body}: {msg}");
        assert_eq!(msg.trim().lines().count(), 1, "{msg}");
        assert!(!out.exists(), "{body}: wrote {}", out.display());
    }
}

// ---------------------------------------------------------------------------------------------
// Scenes
// ---------------------------------------------------------------------------------------------

fn check_scene(text: &str) -> Output {
    let tmp = tempfile::NamedTempFile::new().unwrap();
    std::fs::write(tmp.path(), text).unwrap();
    saltation(&["scene", "--check", tmp.path().to_str().unwrap()])
}

/// README: "A bad scene gets one line naming the field, its value and what is allowed, and
/// exit status 1." For the integer keys a negative value (or a float) is refused by the TOML
/// deserialiser, and the message is its: `scene does not parse: TOML parse error at line 3,
/// column 9 | 3 | count = -1 | ^^ invalid value: integer `-1`, expected usize`. It names the
/// key's last segment and its line, not the field (`grains.count`) or what is allowed ([1,
/// 1000000], which `count = 0` gets: "scene field `grains.count` = 0: must be in [1,
/// 1000000]"). The same for `bed.max_repeated_impacts = -1` (`expected u32`),
/// `collision.max_collisions = -1` (`expected u64`), `seed = -1`, and `count = 1.0`.
#[test]
fn a_negative_integer_key_names_the_field_and_its_range() {
    let head = "[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n";
    for (body, field, range) in [
        ("[grains]\ncount = -1\n", "grains.count", "[1, 1000000]"),
        (
            "[bed]\nmax_repeated_impacts = -1\n",
            "bed.max_repeated_impacts",
            "[1, 1000]",
        ),
    ] {
        let o = check_scene(&format!("{head}{body}"));
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(
            err.contains(field) && err.contains("-1") && err.contains(range),
            "{body}: {err}"
        );
    }
}

/// An unknown choice of an enumerated key is refused inconsistently: `grains.release.schedule
/// = "bogus"` gets "scene field `grains.release.schedule` = bogus: must be one of uniform,
/// paper, list", but `bed.on_stop = "bogus"` gets the TOML parser's "TOML parse error at line
/// 4, column 11 | 4 | on_stop = \"bogus\" | ^^^^^^^ unknown variant `bogus`, expected
/// `relaunch` or `rest`", which does not name `bed.on_stop`.
#[test]
fn an_unknown_on_stop_names_the_field() {
    let o =
        check_scene("[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n[bed]\non_stop = \"bogus\"\n");
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("bed.on_stop") && err.contains("bogus") && err.contains("relaunch"),
        "{err}"
    );
}

/// Out-of-range, NaN and infinite values of the float keys are refused with the field, the
/// value and the range, in one line, no panic (held up: 8 values × 33 keys in the trial; a
/// sample here).
#[test]
fn bad_float_values_are_refused_with_field_value_and_range() {
    let head = "[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n";
    for (body, want) in [
        ("[bed]\nrestitution = nan\n", "scene field `bed.restitution` = NaN: must be in [0, 1]"),
        ("[bed]\nfriction = -1.0\n", "scene field `bed.friction` = -1"),
        ("[fluid]\ngravity = -9.81\n", "scene field `fluid.gravity` = -9.81: must be in [0.1, 100]"),
        ("[integrator]\nrtol = 2.0\n", "scene field `integrator.rtol` = 2: must be in [1e-14, 0.1]"),
        ("[collision]\nmodel = \"paper\"\nbeta_sigma_ln = -1.0\n", "scene field `collision.beta_sigma_ln` = -1"),
        ("[output]\ntrajectories = true\ndt_out = 1e9\n", "scene field `output.dt_out` = 1000000000"),
        (
            "[grains.release]\nschedule = \"list\"\n[[grains.release.grain]]\nt = nan\nx = 0.0\nheight = 0.5\n",
            "scene field `grains.release.grain.t` = NaN: grain 0: must be in [0, 1000000]",
        ),
        (
            "[grains.release]\nschedule = \"list\"\n[[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 0.5\ndensity = 1000.0\n",
            "scene field `grains.release.grain.density` = 1000: grain 0: must exceed fluid.density",
        ),
    ] {
        let o = check_scene(&format!("{head}{body}"));
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{body}: {err}");
        assert!(err.contains(want), "{body}: {err}\nwants: {want}");
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
    }
}

// ---------------------------------------------------------------------------------------------
// Listed releases of mixed grains
// ---------------------------------------------------------------------------------------------

/// Four listed grains: the scene's own (6 mm, s = 1.08) and three with their own diameter and
/// density (3 mm quartz, 10 mm s = 1.2 thrown upwards, 1.5 mm s = 1.5), released at different
/// times, 2 s each, trajectories every 0.5 ms.
const MIXED: &str = r#"seed = 3
duration = 2.0
[flow]
shear_velocity = 0.0429
critical_shear_velocity = 0.0168
depth = 0.05
slope = 0.005
[grains]
diameter = 0.006
density = 1080.0
[grains.release]
schedule = "list"
[[grains.release.grain]]
t = 0.0
x = 0.0
height = 0.5
[[grains.release.grain]]
t = 0.0
x = 0.05
height = 1.0
diameter = 0.003
density = 2650.0
[[grains.release.grain]]
t = 0.1
x = 0.1
height = 2.0
diameter = 0.010
density = 1200.0
u = 0.3
w = 0.1
[[grains.release.grain]]
t = 0.05
x = -0.05
height = 0.2
diameter = 0.0015
density = 1500.0
[output]
trajectories = true
dt_out = 0.0005
"#;

const MIXED_D: [f64; 4] = [0.006, 0.003, 0.010, 0.0015];
const MIXED_RHO: [f64; 4] = [1080.0, 2650.0, 1200.0, 1500.0];
const CREST: f64 = 0.0012;

fn run_scene(dir: &Path, name: &str, text: &str, threads: Option<&str>) -> PathBuf {
    let scene = dir.join(format!("{name}.toml"));
    std::fs::write(&scene, text).unwrap();
    let out = dir.join(name);
    let mut c = bin();
    c.args([
        "run",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    if let Some(t) = threads {
        c.env("RAYON_NUM_THREADS", t);
    }
    ok(&c.output().unwrap());
    out
}

fn with_method(method: &str, collisions: bool) -> String {
    let mut s = MIXED.to_owned();
    if method == "rk4" || method == "verlet" {
        s.push_str(&format!("[integrator]\nmethod = \"{method}\"\ndt = 1e-4\n"));
    } else {
        s.push_str(&format!("[integrator]\nmethod = \"{method}\"\n"));
    }
    if collisions {
        s.push_str("[collision]\nmodel = \"paper\"\nbeta_max = 1.0\n");
    }
    s
}

/// Each listed grain's hops against its own trajectory and its own size, under every method,
/// with and without collisions (held up in the trial, also on a 24-grain mixed list with 127
/// collisions): SH is at least every sample's height of the grain's bottom above the crests
/// (its own D), SL, duration and SV follow from the row, hops chain, the counted rule holds,
/// `counters.hops`/`hops_counted` equal the rows, the collision count equals the rows of
/// collisions.csv, every collision is in one of its grains' hops (or the last flight) and in
/// that hop's `pair_collisions`, and its masses are each grain's own ρs π D³/6.
#[test]
fn listed_mixed_grains_hops_agree_with_their_own_paths_under_every_method() {
    let tmp = tempfile::tempdir().unwrap();
    for method in ["dopri5", "dop853", "rodas", "auto", "rk4", "verlet"] {
        for collisions in [false, true] {
            let name = format!("{method}-{collisions}");
            let out = run_scene(tmp.path(), &name, &with_method(method, collisions), None);
            let summary = json_numbers(&std::fs::read_to_string(out.join("summary.json")).unwrap());
            let (h, hops) = read_csv(&out.join("hops.csv"));
            let f = |r: &Vec<String>, c: &str| -> f64 { r[col(&h, c)].parse().unwrap() };
            let b = |r: &Vec<String>, c: &str| -> bool { r[col(&h, c)] == "true" };
            assert_eq!(summary["counters.hops"] as usize, hops.len(), "{name}");
            let counted = hops.iter().filter(|r| b(r, "counted")).count();
            assert_eq!(summary["counters.hops_counted"] as usize, counted, "{name}");
            let (th, traj) = read_csv(&out.join("trajectories.csv"));
            let mut paths: HashMap<usize, Vec<(f64, f64)>> = HashMap::new();
            for r in &traj {
                let p: usize = r[col(&th, "particle")].parse().unwrap();
                paths.entry(p).or_default().push((
                    r[col(&th, "t")].parse().unwrap(),
                    r[col(&th, "z")].parse().unwrap(),
                ));
            }
            assert_eq!(paths.len(), 4, "{name}");
            let mut prev: Option<(usize, usize, f64, f64)> = None;
            for r in &hops {
                let p = f(r, "particle") as usize;
                let hop = f(r, "hop") as usize;
                let (t0, t1) = (f(r, "t_takeoff"), f(r, "t_impact"));
                assert_eq!(
                    b(r, "counted"),
                    hop >= 3 && !b(r, "relaunched") && !b(r, "cut"),
                    "{name}: p{p} h{hop}"
                );
                assert!((f(r, "duration") - (t1 - t0)).abs() < 1e-12, "{name}");
                assert!((f(r, "sl") - (f(r, "x_impact") - f(r, "x_takeoff"))).abs() < 1e-12);
                if let Some((pp, ph, pt, px)) = prev {
                    if pp == p {
                        assert_eq!(hop, ph + 1, "{name}: p{p}");
                        assert_eq!(t0, pt, "{name}: p{p} h{hop} chain");
                        assert_eq!(f(r, "x_takeoff"), px, "{name}: p{p} h{hop} chain");
                    }
                }
                prev = Some((p, hop, t1, f(r, "x_impact")));
                let d = MIXED_D[p];
                let sh = f(r, "sh");
                let top = paths[&p]
                    .iter()
                    .filter(|(t, _)| *t >= t0 && *t <= t1)
                    .map(|(_, z)| z - (CREST + d / 2.0))
                    .fold(f64::NEG_INFINITY, f64::max);
                assert!(
                    top <= sh + 1e-9 + 1e-6 * sh.abs(),
                    "{name}: p{p} h{hop}: a sample {top} above SH {sh}"
                );
            }
            if collisions {
                let (ch, cols) = read_csv(&out.join("collisions.csv"));
                assert_eq!(summary["collisions.count"] as usize, cols.len(), "{name}");
                for r in &cols {
                    let t: f64 = r[col(&ch, "t")].parse().unwrap();
                    for (g, m) in [("a", "m_a"), ("b", "m_b")] {
                        let g: usize = r[col(&ch, g)].parse().unwrap();
                        let m: f64 = r[col(&ch, m)].parse().unwrap();
                        let want = MIXED_RHO[g] * std::f64::consts::PI / 6.0 * MIXED_D[g].powi(3);
                        assert!((m - want).abs() <= 1e-12 * want, "{name}: mass of {g}");
                        let last = hops
                            .iter()
                            .filter(|h| f(h, "particle") as usize == g)
                            .map(|h| f(h, "t_impact"))
                            .fold(0.0, f64::max);
                        let inside = hops.iter().any(|h| {
                            f(h, "particle") as usize == g
                                && f(h, "t_takeoff") <= t
                                && t <= f(h, "t_impact")
                                && f(h, "pair_collisions") >= 1.0
                        });
                        assert!(inside || t >= last, "{name}: collision at {t} of {g}");
                    }
                }
                let pc: f64 = hops.iter().map(|r| f(r, "pair_collisions")).sum();
                assert!(pc <= 2.0 * cols.len() as f64, "{name}");
            }
        }
    }
}

/// The mixed list with collisions gives the same bytes on one and on two threads (README:
/// "The same scene and seed give the same bytes whatever the thread count, apart from
/// `wall_seconds`"); held up for Dopri5, Rodas and Verlet in the trial, and for a 2 100-grain
/// uniform release without collisions.
#[test]
fn the_mixed_list_gives_the_same_bytes_on_one_and_two_threads() {
    let tmp = tempfile::tempdir().unwrap();
    let text = with_method("rodas", true);
    let one = run_scene(tmp.path(), "one", &text, Some("1"));
    let two = run_scene(tmp.path(), "two", &text, Some("2"));
    for f in ["hops.csv", "collisions.csv", "trajectories.csv"] {
        assert!(
            std::fs::read(one.join(f)).unwrap() == std::fs::read(two.join(f)).unwrap(),
            "{f} differs"
        );
    }
    let strip = |p: &Path| -> String {
        std::fs::read_to_string(p.join("summary.json"))
            .unwrap()
            .lines()
            .filter(|l| !l.contains("wall_seconds"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(strip(&one), strip(&two));
}

// ---------------------------------------------------------------------------------------------
// calibrate
// ---------------------------------------------------------------------------------------------

fn synth(dir: &Path, n: &str, seed: &str, noise: &str) -> PathBuf {
    let o = saltation(&[
        "synth-collisions",
        "--n",
        n,
        "--seed",
        seed,
        "--noise",
        noise,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let p = dir.join(format!("m-{n}-{seed}-{noise}.csv"));
    std::fs::write(&p, &o.stdout).unwrap();
    p
}

/// Five films at 5 % noise (`synth-collisions --n 5 --seed 2 --noise 0.05`): all five are
/// kept, three give β ≤ 0 (-0.047, -0.061, -0.019: censored) and two β > 0 (0.632, 0.445).
/// `calibrate` (also with `--method naive`) fails with "the fit of β failed: the fitted
/// lognormal is degenerate (μ_ln = -0.634, σ_ln = 0.175, standard errors 0 and 0): every kept
/// β is the same value". The kept β are not the same value (σ_ln itself is 0.175); the message
/// blames the data for something it does not show. (The β per row: the same five rows
/// calibrated together with 30 noise-free ones, `collisions_analysed.csv`.)
#[test]
fn a_degenerate_fit_does_not_claim_the_betas_are_equal() {
    let tmp = tempfile::tempdir().unwrap();
    let m = synth(tmp.path(), "5", "2", "0.05");
    let o = saltation(&[
        "calibrate",
        m.to_str().unwrap(),
        "--method",
        "naive",
        "--json",
    ]);
    let err = stderr(&o);
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        o.status.success() || !err.contains("every kept β is the same value"),
        "{err}"
    );
}

/// Ten films at 10 % noise (`synth-collisions --n 10 --seed 3 --noise 0.1`): the default
/// (corrected) fit fails with "the fit of β failed: the corrected fit failed: the naive fit of
/// simulated data at μ_ln = -17.048123607960473, σ_ln = 12.445066535402606 (noise
/// 0.0877) failed", while `--method naive` fits (μ_ln = -2.09, σ_ln = 3.59, half the β
/// censored). The message does not say what to do; the indirect inference wandered to
/// μ_ln = -17. Of 15 small synthetic sets (n = 5 and 10 at 1–10 % noise, 5 seeds each) 5
/// failed like this or as in the test above; from n = 20 none did.
#[test]
fn a_failed_corrected_fit_points_to_the_naive_one() {
    let tmp = tempfile::tempdir().unwrap();
    let m = synth(tmp.path(), "10", "3", "0.1");
    let naive = saltation(&[
        "calibrate",
        m.to_str().unwrap(),
        "--method",
        "naive",
        "--json",
    ]);
    ok(&naive);
    let o = saltation(&["calibrate", m.to_str().unwrap(), "--json"]);
    let err = stderr(&o);
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        o.status.success() || err.contains("--method naive"),
        "{err}"
    );
}

/// Bad calibration CSVs held up in the trial: each refused with a reason (line numbers for
/// bad rows), exit status 1, no panic, nothing written.
#[test]
fn garbage_calibration_files_are_refused_with_a_reason() {
    let tmp = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(synth(tmp.path(), "20", "4", "0.001")).unwrap();
    let header = good.lines().next().unwrap().to_owned();
    let rows: Vec<&str> = good.lines().skip(1).collect();
    let cases: Vec<(&str, String, &str)> = vec![
        ("empty", String::new(), "missing column `id`"),
        ("header", format!("{header}\n"), "no usable collision"),
        (
            "words",
            "hello world\nfoo,bar\n".into(),
            "missing column `id`",
        ),
        (
            "three",
            format!("{header}\n{}\n", rows[..3].join("\n")),
            "the fits need at least 5",
        ),
        (
            "negd",
            format!(
                "{header}\n{}\n",
                rows.join("\n").replace(",0.006,", ",-0.006,")
            ),
            "d = -0.006 must be > 0",
        ),
        (
            "semicolons",
            format!("{header}\n{}\n", rows.join("\n").replace(',', ";")),
            "no usable collision",
        ),
    ];
    for (name, text, want) in cases {
        let p = tmp.path().join(format!("{name}.csv"));
        std::fs::write(&p, text).unwrap();
        let out = tmp.path().join(format!("o-{name}"));
        let o = saltation(&[
            "calibrate",
            p.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{name}: {err}");
        assert!(err.contains(want), "{name}: {err}\nwants: {want}");
        assert!(!err.contains("panicked"), "{name}: {err}");
        assert!(!out.exists(), "{name}: wrote {}", out.display());
    }
    // Bad rows among good ones: named by line, the rest used.
    let mut mixed: Vec<String> = rows.iter().map(|s| s.to_string()).collect();
    mixed[2] = mixed[2].replacen(",0.006,", ",abc,", 1);
    let p = tmp.path().join("mixed.csv");
    std::fs::write(&p, format!("{header}\n{}\n", mixed.join("\n"))).unwrap();
    let o = saltation(&["calibrate", p.to_str().unwrap(), "--json"]);
    let err = ok(&o);
    assert!(
        err.contains("line 4: column `d` = `abc` is not a number"),
        "{err}"
    );
}

// ---------------------------------------------------------------------------------------------
// Memory of trajectory output
// ---------------------------------------------------------------------------------------------

/// Runs `saltation run SCENE --out OUT` and returns its peak resident set (VmHWM, kB), read
/// from /proc while it runs.
fn peak_rss_kb(scene: &Path, out: &Path) -> u64 {
    let mut child = bin()
        .args([
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let status = format!("/proc/{}/status", child.id());
    let mut peak = 0;
    loop {
        if let Ok(s) = std::fs::read_to_string(&status) {
            if let Some(l) = s.lines().find(|l| l.starts_with("VmHWM:")) {
                let kb: u64 = l.split_whitespace().nth(1).unwrap().parse().unwrap();
                peak = peak.max(kb);
            }
        }
        if let Some(st) = child.try_wait().unwrap() {
            assert!(st.success(), "run failed: {st:?}");
            return peak;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

/// README (Performance): "`saltation run` holds no hops, collisions or trajectory samples:
/// … `hops.csv` and `trajectories.csv` pass through bounded buffers"; docs/model.md §3.6:
/// "Memory: one chunk per file, … whatever the number of records". Without a collision model
/// a grain's whole trajectory is held until the grain ends (and those of up to 1024 grains
/// at once: `src/sim/run.rs`, `run_scene_into` collects a batch's `GrainRun`s, trajectories
/// included, before handing them to the sink). One grain of C-3 for 100 s sampled every 50 µs
/// (2·10⁶ samples, a 178 MB trajectories.csv) peaks at 103 MB resident; 100 grains × 1 s at
/// the same dt_out also 103 MB, 200 grains × 2 s at 100 µs 197 MB, 40 grains × 2 s at 100 µs
/// 46 MB, while the same 40 grains with `[collision] model = "paper"` (the world, which hands
/// samples on window by window) peak at 11 MB. At 1024 grains × 10 s × dt_out 1e-4 that is
/// some 4 GB.
#[test]
fn trajectory_output_without_collisions_is_held_in_bounded_memory() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("long.toml");
    std::fs::write(
        &scene,
        format!(
            "{}\n[output]\ntrajectories = true\ndt_out = 0.00005\n",
            std::fs::read_to_string(c3())
                .unwrap()
                .replace("duration = 10.0", "duration = 100.0")
        ),
    )
    .unwrap();
    let peak = peak_rss_kb(&scene, &tmp.path().join("out"));
    assert!(peak < 40_000, "peak resident set {peak} kB");
}

/// `synth-collisions --n` has a lower bound (1) but no upper one: `--n 100000000000` aborts
/// with "memory allocation of 16800000000000 bytes failed" (SIGABRT, exit status 134, a stack
/// trace) instead of a one-line refusal naming `--n` and its range.
#[test]
fn synth_collisions_refuses_an_absurd_count() {
    let r = saltation(&["synth-collisions", "--n", "100000000000"]);
    let err = stderr(&r);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(err.contains("--n = 100000000000"), "{err}");
    assert!(!err.contains("memory allocation"), "{err}");
}

/// `synth-collisions --from-run DIR` "films its collisions of equal grains" (its help), but
/// writes every film with the scene's `grains.diameter` and `grains.density`, not the pair's
/// own. Two listed grains of 6 mm and ρs = 2650 (the scene's `grains.density` is 1080) collide
/// once at t = 0.0304 s; collisions.csv has their masses right (m_a = m_b = 2.997e-4 kg = 2650
/// π D³/6), and the film's row has `rho_s = 1080.0`. `calibrate` takes the submerged weight's
/// impulse from rho_s (docs/model.md §8: `J/m = −2 (1 − ρ_f/ρ_s) g dt`), so the round trip
/// (README: "`synth-collisions --from-run DIR` films a simulated run's collisions, for the round
/// trip calibrate → collision.toml → run → films → calibrate") adjusts these collisions with
/// 1 − 1000/1080 = 0.074 instead of 1 − 1000/2650 = 0.62 of gravity. In the trial's 24-grain
/// mixed list, all 5 equal pairs filmed (3 of 0.008 m / 1080, 2 of 0.006 m / 2650) were
/// written as 0.006 m / 1080.
#[test]
fn films_of_listed_grains_carry_their_own_density() {
    let tmp = tempfile::tempdir().unwrap();
    let text = r#"duration = 0.5
[flow]
shear_velocity = 0.0429
depth = 0.05
slope = 0.005
[grains]
diameter = 0.006
density = 1080.0
[grains.release]
schedule = "list"
[[grains.release.grain]]
t = 0.0
x = 0.0
height = 1.0
u = 0.5
w = 0.0
density = 2650.0
[[grains.release.grain]]
t = 0.0
x = 0.02
height = 1.0
u = 0.0
w = 0.0
density = 2650.0
[collision]
model = "geometric"
"#;
    let out = run_scene(tmp.path(), "two", text, None);
    let (_, cols) = read_csv(&out.join("collisions.csv"));
    assert!(!cols.is_empty(), "no collision");
    let o = saltation(&["synth-collisions", "--from-run", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let films = String::from_utf8(o.stdout).unwrap();
    let mut lines = films.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    assert_eq!(rows.len(), cols.len());
    for r in &rows {
        let rho: f64 = r[col(&header, "rho_s")].parse().unwrap();
        assert_eq!(rho, 2650.0, "film row {r:?}");
    }
}

/// `examples/slurm/submit.sh` checks the sweep before queueing anything (README: "It checks
/// the sweep (and that `OUT_DIR` holds no other sweep) before queueing anything"), but not the
/// merge options it passes on: `submit.sh sweep.toml OUT 2 --fit stats.nosuch` queues the
/// array and the merge job, and the typo shows only in `OUT/logs/merge-<id>.out` after every
/// task has run ("--fit stats.nosuch: not a statistic of the runs"). Shown here with a stub
/// `sbatch` that records its calls (no cluster needed); a usability finding. Fixed 18 Dec:
/// `submit.sh` checks the merge options by `saltation merge OUT --check SWEEP ...` first.
#[test]
fn submit_refuses_a_bad_merge_option_before_queueing() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = tempfile::tempdir().unwrap();
    let stub_dir = tmp.path().join("bin");
    std::fs::create_dir(&stub_dir).unwrap();
    let calls = tmp.path().join("calls.txt");
    let stub = stub_dir.join("sbatch");
    std::fs::write(
        &stub,
        format!(
            "#!/bin/sh\necho \"$@\" >> {:?}\necho 1234\n",
            calls.to_str().unwrap()
        ),
    )
    .unwrap();
    std::fs::set_permissions(&stub, std::fs::Permissions::from_mode(0o755)).unwrap();
    let sweep = tmp.path().join("s.toml");
    std::fs::write(
        &sweep,
        format!(
            "base = {:?}\nseeds = 4\n[axes]\nduration = [1.0]\n",
            c3().to_str().unwrap()
        ),
    )
    .unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let o = Command::new("bash")
        .arg(root.join("examples/slurm/submit.sh"))
        .args([
            sweep.to_str().unwrap(),
            tmp.path().join("out").to_str().unwrap(),
            "2",
            "--fit",
            "stats.nosuch",
        ])
        .env("SALTATION", env!("CARGO_BIN_EXE_saltation"))
        .env(
            "PATH",
            format!("{}:{}", stub_dir.display(), std::env::var("PATH").unwrap()),
        )
        .output()
        .unwrap();
    let queued = std::fs::read_to_string(&calls).unwrap_or_default();
    assert!(
        !o.status.success() && queued.is_empty(),
        "status {:?}, sbatch called with:\n{queued}\n{}",
        o.status,
        stderr(&o)
    );
}

/// Smaller findings of trial 6, fixed: an absurd `bench-problem --repeat` (10^14 ran until
/// interrupted) and an empty `[axes]` table (a one-point sweep by accident) are refused in
/// one line naming the flag or the key and what is allowed.
#[test]
fn an_absurd_repeat_and_an_empty_axes_table_are_refused() {
    let r = saltation(&[
        "bench-problem",
        "--problem",
        "hop",
        "--integrator",
        "dopri5",
        "--repeat",
        "100000000000000",
    ]);
    let err = stderr(&r);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(
        err.contains("--repeat = 100000000000000: must be in [1, 100000000]"),
        "{err}"
    );
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("s.toml");
    std::fs::write(
        &sweep,
        format!("base = {:?}\nseeds = 1\n[axes]\n", c3().to_str().unwrap()),
    )
    .unwrap();
    let out = tmp.path().join("out");
    let r = saltation(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = stderr(&r);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(err.contains("`axes`") && err.contains("is empty"), "{err}");
    assert!(!out.join("runs").exists());
}
