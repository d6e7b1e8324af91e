//! Trial 8 (18 Dec): a new user's trial of the many-grain engine after its two latest
//! changes (a grain's path record inline in its slot; boxes and the last window's commit done
//! in the same pass as the grains' steps, so hops reach the output one window after their
//! window's collisions). Each test says what was found and the independent reference it checks
//! against. The trial's three findings (releases under 1 ns apart not checked for overlap; a
//! weak geometric stack colliding without end at one instant; SIGTERM not honoured inside a
//! window) were fixed the same day, and their tests assert the fixed behaviour; the others
//! check behaviour that held up.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn run_with(scene: &Path, out: &Path, threads: Option<&str>) -> Output {
    let mut c = bin();
    c.args([
        "run",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    if let Some(n) = threads {
        c.env("RAYON_NUM_THREADS", n);
    }
    c.output().unwrap()
}

fn run(scene: &Path, out: &Path) -> Output {
    run_with(scene, out, None)
}

mod common;
use common::cli::{bin, f, ok, refused, rows, stderr, summary, write};

fn u(r: &HashMap<String, String>, k: &str) -> usize {
    r[k].parse().unwrap()
}

/// summary.json without its one wall-clock line.
fn summary_without_wall(out: &Path) -> String {
    std::fs::read_to_string(out.join("summary.json"))
        .unwrap()
        .lines()
        .filter(|l| !l.contains("wall_seconds"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// A tiny deterministic generator (the scenes must not depend on a crate's random streams).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// One listed grain: (t, x, height in D, u, w).
type Release = (f64, f64, f64, f64, f64);

/// `batches` batches of `per` grains in a row (8 mm apart, three heights), released at
/// `times[k]`, each batch upstream of the previous one by its length and 0.1 m, so that no
/// release lands on a grain in flight; plus, at `pair_at`, pairs released 1.02 D apart with the rear one 0.3 m/s
/// faster, which meet in the first window after their release.
fn releases(per: usize, times: &[f64], pair_at: Option<f64>, seed: u64) -> Vec<Release> {
    let mut g = Lcg(seed);
    let mut out = Vec::new();
    for (k, &t) in times.iter().enumerate() {
        for j in 0..per {
            let x = -(0.008 * per as f64 + 0.1) * k as f64 + 0.008 * j as f64;
            let h = [0.5, 2.0, 3.5][j % 3];
            out.push((t, x, h, 0.1 + 0.4 * g.next(), 0.2 * (g.next() - 0.5)));
        }
    }
    if let Some(t) = pair_at {
        for j in 0..4 {
            let x = 5.0 + 0.1 * j as f64;
            out.push((t, x, 2.0, 0.5, 0.0));
            out.push((t, x + 1.02 * 0.006, 2.0, 0.2, 0.0));
        }
    }
    out
}

fn scene_text(rel: &[Release], body: &str, duration: f64) -> String {
    let mut s = format!(
        "seed = 1\nduration = {duration}\n[flow]\nshear_velocity = 0.0429\n\
         critical_shear_velocity = 0.0168\ndepth = 0.05\nslope = 0.005\n\
         [grains]\ndiameter = 0.006\ndensity = 1080.0\n[grains.release]\nschedule = \"list\"\n"
    );
    for (t, x, h, uu, w) in rel {
        s += &format!(
            "[[grains.release.grain]]\nt = {t:?}\nx = {x:?}\nheight = {h:?}\nu = {uu:?}\nw = {w:?}\n"
        );
    }
    s + body
}

/// Every record of a colliding run against the others and against each grain's own samples:
/// the summary's counts against the rows; each grain's hops numbered from 0, chained (take-off
/// at the previous impact) and in time order, no hop twice; each hop's SH at or above every
/// sample of the hop and reached by them (within the distance the grain can rise between two
/// samples); samples every `dt_out` from the grain's release to its end, none twice; every
/// collision inside both grains' lives, in time order, none twice; each grain's
/// `pair_collisions` over its hops equal to its collisions up to its last impact; the share
/// with β > 1 and the energy change recomputed from the rows, and momentum conserved in each.
/// Returns (hops, collisions, samples).
fn check_records(out: &Path, rel: &[Release], duration: f64, dt_out: f64) -> (usize, usize, usize) {
    let s = summary(out);
    let hops = rows(&out.join("hops.csv"));
    let cols = rows(&out.join("collisions.csv"));
    let traj = rows(&out.join("trajectories.csv"));
    let d = 0.006;
    let crest = s["scene"]["bed"]["crest_level"].as_f64().unwrap();
    assert_eq!(s["counters"]["hops"].as_u64().unwrap() as usize, hops.len());
    let counted = hops.iter().filter(|h| h["counted"] == "true").count();
    assert_eq!(
        s["counters"]["hops_counted"].as_u64().unwrap() as usize,
        counted
    );
    assert_eq!(
        s["collisions"]["count"].as_u64().unwrap() as usize,
        cols.len()
    );

    let mut by_grain: BTreeMap<usize, Vec<&HashMap<String, String>>> = BTreeMap::new();
    for h in &hops {
        by_grain.entry(u(h, "particle")).or_default().push(h);
    }
    let mut samples: BTreeMap<usize, Vec<&HashMap<String, String>>> = BTreeMap::new();
    for r in &traj {
        samples.entry(u(r, "particle")).or_default().push(r);
    }
    // Samples: every dt_out from the release to the end of each grain's life.
    for (i, &(t0, x0, ..)) in rel.iter().enumerate() {
        let sm = &samples[&i];
        let n = (duration / dt_out + 1e-9).floor() as usize + 1;
        assert_eq!(sm.len(), n, "grain {i}: samples");
        for (k, r) in sm.iter().enumerate() {
            let t = f(r, "t");
            assert!(
                (t - (t0 + k as f64 * dt_out)).abs() < 1e-12,
                "grain {i} sample {k} at {t}"
            );
        }
        assert_eq!(
            f(sm[0], "x"),
            x0,
            "grain {i}: first sample is not the release"
        );
    }
    // Hops: numbered, chained, in order, SH against the samples.
    for (&i, hs) in &by_grain {
        for (k, h) in hs.iter().enumerate() {
            assert_eq!(u(h, "hop"), k, "grain {i}: hop numbers");
            let (ta, tb) = (f(h, "t_takeoff"), f(h, "t_impact"));
            assert!(ta <= tb, "grain {i} hop {k}");
            if k > 0 {
                assert_eq!(
                    ta,
                    f(hs[k - 1], "t_impact"),
                    "grain {i} hop {k}: not chained"
                );
            }
            let inside: Vec<_> = samples[&i]
                .iter()
                .filter(|r| (ta..=tb).contains(&f(r, "t")))
                .collect();
            if inside.is_empty() {
                continue;
            }
            let top = inside
                .iter()
                .map(|r| f(r, "z") - 0.5 * d - crest)
                .fold(f64::NEG_INFINITY, f64::max);
            let wmax = inside.iter().map(|r| f(r, "w").abs()).fold(0.0, f64::max);
            let sh = f(h, "sh");
            assert!(
                top <= sh + 1e-9,
                "grain {i} hop {k}: a sample at {top} above SH {sh}"
            );
            assert!(
                sh <= top + wmax * dt_out + 1e-6,
                "grain {i} hop {k}: SH {sh} not reached by the samples (highest {top})"
            );
        }
    }
    // Collisions.
    let mut seen = std::collections::HashSet::new();
    let mut last_t = f64::NEG_INFINITY;
    let (mut gt1, mut de) = (0usize, 0.0);
    for c in &cols {
        let (t, a, b) = (f(c, "t"), u(c, "a"), u(c, "b"));
        assert!(a < b);
        assert!(t >= last_t, "collisions out of order at {t}");
        last_t = t;
        assert!(
            seen.insert((c["t"].clone(), a, b)),
            "collision {t} {a} {b} twice"
        );
        for g in [a, b] {
            let t0 = rel[g].0;
            assert!(
                t >= t0 && t <= t0 + duration,
                "collision at {t} outside grain {g}'s life"
            );
        }
        if f(c, "beta") > 1.0 {
            gt1 += 1;
        }
        de += f(c, "ke_after") - f(c, "ke_before");
        let (ma, mb) = (f(c, "m_a"), f(c, "m_b"));
        for v in ["u", "w"] {
            let before = ma * f(c, &format!("{v}a_before")) + mb * f(c, &format!("{v}b_before"));
            let after = ma * f(c, &format!("{v}a_after")) + mb * f(c, &format!("{v}b_after"));
            assert!((before - after).abs() <= 1e-12 * ma, "momentum {v} at {t}");
        }
    }
    if !cols.is_empty() {
        let frac = s["collisions"]["beta_gt_1_fraction"].as_f64().unwrap();
        assert!((frac - gt1 as f64 / cols.len() as f64).abs() < 1e-12);
        let change = s["collisions"]["energy_change"].as_f64().unwrap();
        assert!(
            (change - de).abs() <= 1e-9 * de.abs().max(1e-12),
            "{change} vs {de}"
        );
    }
    for (&i, hs) in &by_grain {
        let last = f(hs.last().unwrap(), "t_impact");
        let in_rows: usize = hs.iter().map(|h| u(h, "pair_collisions")).sum();
        let listed = cols
            .iter()
            .filter(|c| (u(c, "a") == i || u(c, "b") == i) && f(c, "t") <= last)
            .count();
        assert_eq!(in_rows, listed, "grain {i}: pair_collisions in its hops");
    }
    (hops.len(), cols.len(), traj.len())
}

/// Found: releases less than a nanosecond apart are never checked for overlap. The world's
/// window that ends at a release is at least 1e-9 s long (`World::run`: `hi = ...
/// next_release.max(t + 1e-9)`), so a window steps over a release closer than that to the
/// previous one, and `check_releases` runs only at a window's start. Six grains of a
/// `uniform` schedule with `interval = 9e-10` are all released at the inlet on top of each
/// other (centres 0.34 nm apart: they overlap by a whole diameter), and the run goes ahead
/// (exit 0, 14 "collisions" of grains that start inside each other; listed grains 2 mm apart
/// released 5e-10 s apart likewise). Reference: the same scene with `interval = 1e-9`, or 0,
/// is refused ("grains must not start overlapping"; README, docs/model.md §5.3: "the world
/// refuses a grain released onto a grain already in flight").
#[test]
fn releases_closer_than_a_nanosecond_are_checked_for_overlap() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let uniform = |interval: &str| {
        format!(
            "duration = 0.2\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n[grains]\ncount = 6\n\
             [grains.release]\nschedule = \"uniform\"\ninterval = {interval}\n\
             [collision]\nmodel = \"paper\"\nbeta_max = 1.0\n"
        )
    };
    // The references: refused, nothing written.
    for interval in ["0.0", "1e-9", "1e-6"] {
        let p = write(d, "ref.toml", &uniform(interval));
        let out = d.join(format!("ref{interval}"));
        let err = refused(&run(&p, &out));
        assert!(err.contains("overlapping"), "{interval}: {err}");
        assert!(!out.exists());
    }
    for interval in ["9e-10", "1e-10", "1e-15"] {
        let p = write(d, "close.toml", &uniform(interval));
        let out = d.join(format!("close{interval}"));
        let err = refused(&run(&p, &out));
        assert!(err.contains("overlapping"), "{interval}: {err}");
        assert!(!out.exists(), "{interval}: written");
    }
    // Listed grains: centres 2 mm apart (contact distance 6 mm), released 5e-10 s apart.
    let listed = "duration = 0.2\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n\
        [grains.release]\nschedule = \"list\"\n\
        [[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 0.5\n\
        [[grains.release.grain]]\nt = 5e-10\nx = 0.002\nheight = 0.5\n\
        [collision]\nmodel = \"paper\"\n";
    let p = write(d, "listed.toml", listed);
    let err = refused(&run(&p, &d.join("listed")));
    assert!(err.contains("overlapping"), "{err}");
}

/// Held up: a colliding run's records against each other and against the grains' own samples
/// (`check_records`), with three release times (0, 0.05 s and 0.1237 s, the last not on a
/// window boundary), pairs released at 0.3 s that meet in the first window after their
/// release, a run end that is not on a window boundary, and both collision models. The
/// first-window pairs must collide (each pair once at least, within 1 ms of its release).
#[test]
fn colliding_records_agree_with_each_other_and_the_samples() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let rel = releases(20, &[0.0, 0.05, 0.1237], Some(0.3), 7);
    let duration = 0.6123;
    let mut total = (0, 0, 0);
    for model in ["paper", "geometric"] {
        let body = format!(
            "[collision]\nmodel = \"{model}\"\nbeta_max = 1.0\n[output]\ntrajectories = true\n"
        );
        let p = write(
            d,
            &format!("{model}.toml"),
            &scene_text(&rel, &body, duration),
        );
        let out = d.join(model);
        ok(&run(&p, &out));
        let (h, c, s) = check_records(&out, &rel, duration, 1e-3);
        assert!(
            h > 50 && c > 20,
            "{model}: {h} hops, {c} collisions: too few to test"
        );
        let cols = rows(&out.join("collisions.csv"));
        for j in 0..4 {
            let a = 60 + 2 * j;
            let first = cols
                .iter()
                .find(|c| u(c, "a") == a && u(c, "b") == a + 1)
                .map(|c| f(c, "t"));
            let t = first.unwrap_or_else(|| panic!("{model}: pair {a} never collided"));
            assert!(t > 0.3 && t < 0.301, "{model}: pair {a} at {t}");
        }
        total = (total.0 + h, total.1 + c, total.2 + s);
    }
    eprintln!(
        "checked {} hops, {} collisions, {} samples",
        total.0, total.1, total.2
    );
}

/// Held up: the same scene and seed give the same bytes on 1, 2 and 4 threads (hops,
/// collisions, trajectories, and summary.json apart from `wall_seconds`) with 96 listed grains
/// (past the world's 64-grain threshold for its parallel passes), later releases and
/// trajectory samples; and the samples do not change the physics: the run without
/// trajectories has the same hops and collisions, byte for byte.
#[test]
fn thread_counts_and_samples_leave_the_bytes_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let rel = releases(32, &[0.0, 0.1, 0.2037], None, 3);
    let with = "[collision]\nmodel = \"paper\"\nbeta_max = 1.0\n[output]\ntrajectories = true\n";
    let p = write(d, "s.toml", &scene_text(&rel, with, 0.8));
    let outs: Vec<PathBuf> = ["1", "2", "4"]
        .iter()
        .map(|n| {
            let out = d.join(format!("t{n}"));
            ok(&run_with(&p, &out, Some(n)));
            out
        })
        .collect();
    let n = rows(&outs[0].join("collisions.csv")).len();
    assert!(n > 50, "{n} collisions: too few to test");
    for o in &outs[1..] {
        for file in ["hops.csv", "collisions.csv", "trajectories.csv"] {
            assert!(
                std::fs::read(outs[0].join(file)).unwrap() == std::fs::read(o.join(file)).unwrap(),
                "{file} differs between 1 thread and {o:?}"
            );
        }
        assert_eq!(summary_without_wall(&outs[0]), summary_without_wall(o));
    }
    let without = "[collision]\nmodel = \"paper\"\nbeta_max = 1.0\n";
    let q = write(d, "n.toml", &scene_text(&rel, without, 0.8));
    let out = d.join("plain");
    ok(&run_with(&q, &out, Some("2")));
    for file in ["hops.csv", "collisions.csv"] {
        assert!(
            std::fs::read(outs[0].join(file)).unwrap() == std::fs::read(out.join(file)).unwrap(),
            "{file} differs without trajectories"
        );
    }
}

/// Held up: under every integrator (dopri5, dop853, rk4, verlet, rodas, auto) a colliding
/// run's hops and collisions are the same bytes with and without trajectory output, and its
/// records pass `check_records`; the methods agree with each other on the number of hops and
/// collisions (tolerances tight enough that the sequence of contacts is the same).
#[test]
fn every_method_gives_the_same_records_with_and_without_samples() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let rel = releases(10, &[0.0, 0.05, 0.1], None, 11);
    let duration = 0.5;
    let mut counts = Vec::new();
    for method in ["dopri5", "dop853", "rk4", "verlet", "rodas", "auto"] {
        let step = if matches!(method, "rk4" | "verlet") {
            "dt = 1e-4\n"
        } else {
            ""
        };
        let body = |traj: bool| {
            format!(
                "[collision]\nmodel = \"paper\"\nbeta_max = 1.0\n[integrator]\nmethod = \"{method}\"\n\
                 {step}[output]\ntrajectories = {traj}\n"
            )
        };
        let a = write(d, "a.toml", &scene_text(&rel, &body(true), duration));
        let b = write(d, "b.toml", &scene_text(&rel, &body(false), duration));
        let (oa, ob) = (d.join(format!("{method}_a")), d.join(format!("{method}_b")));
        ok(&run(&a, &oa));
        ok(&run(&b, &ob));
        for file in ["hops.csv", "collisions.csv"] {
            assert!(
                std::fs::read(oa.join(file)).unwrap() == std::fs::read(ob.join(file)).unwrap(),
                "{method}: {file} differs with trajectories"
            );
        }
        let (h, c, _) = check_records(&oa, &rel, duration, 1e-3);
        counts.push((method, h, c));
    }
    assert!(counts[0].2 > 10, "{counts:?}");
    assert!(
        counts
            .iter()
            .all(|&(_, h, c)| (h, c) == (counts[0].1, counts[0].2)),
        "{counts:?}"
    );
}

/// Held up: summary.json's scene reruns as it ran. The scene echoed in summary.json (every
/// default filled in), written back as TOML, gives the same bytes: hops, collisions,
/// trajectories and the summary apart from `wall_seconds`.
#[test]
fn the_summary_scene_reruns_to_the_same_bytes() {
    fn strip_nulls(v: &serde_json::Value) -> Option<serde_json::Value> {
        use serde_json::Value;
        match v {
            Value::Null => None,
            Value::Object(m) => Some(Value::Object(
                m.iter()
                    .filter_map(|(k, v)| strip_nulls(v).map(|v| (k.clone(), v)))
                    .collect(),
            )),
            Value::Array(a) => Some(Value::Array(a.iter().filter_map(strip_nulls).collect())),
            other => Some(other.clone()),
        }
    }
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let rel = releases(12, &[0.0, 0.07], None, 5);
    let body = "[bed]\nmodel = \"geometric\"\n[collision]\nmodel = \"geometric\"\nbeta_max = 1.0\n\
                [integrator]\nmethod = \"dop853\"\n[output]\ntrajectories = true\ndt_out = 0.002\n";
    let p = write(d, "s.toml", &scene_text(&rel, body, 0.5));
    let first = d.join("first");
    ok(&run(&p, &first));
    let scene = strip_nulls(&summary(&first)["scene"]).unwrap();
    let text = toml::to_string(&scene).unwrap();
    let q = write(d, "again.toml", &text);
    let again = d.join("again");
    ok(&run(&q, &again));
    for file in ["hops.csv", "collisions.csv", "trajectories.csv"] {
        assert!(
            std::fs::read(first.join(file)).unwrap() == std::fs::read(again.join(file)).unwrap(),
            "{file} differs on the rerun"
        );
    }
    assert_eq!(summary_without_wall(&first), summary_without_wall(&again));
}

/// Held up: a colliding run killed mid-run (SIGKILL, and SIGTERM) into a directory holding a
/// previous complete set leaves that set byte for byte (SIGTERM: exit status 130); the staging
/// folder a SIGKILL leaves is never an output and the next run into the directory removes it.
#[test]
fn a_killed_colliding_run_leaves_the_previous_set() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let rel = releases(100, &[0.0, 0.1, 0.2, 0.3], None, 9);
    let body = "[collision]\nmodel = \"paper\"\nbeta_max = 1.0\n[output]\ntrajectories = true\n";
    let long = write(d, "long.toml", &scene_text(&rel, body, 8.0));
    let short = write(d, "short.toml", &scene_text(&rel[..30], body, 0.2));
    let out = d.join("out");
    ok(&run(&short, &out));
    let before: Vec<(String, Vec<u8>)> = [
        "summary.json",
        "hops.csv",
        "collisions.csv",
        "trajectories.csv",
    ]
    .iter()
    .map(|f| (f.to_string(), std::fs::read(out.join(f)).unwrap()))
    .collect();
    let staging = || {
        std::fs::read_dir(d)
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .contains("saltation-staging")
            })
            .count()
    };
    for signal in ["-KILL", "-TERM"] {
        let mut child = bin()
            .args([
                "run",
                long.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(700));
        assert!(
            child.try_wait().unwrap().is_none(),
            "{signal}: the run ended early"
        );
        let st = Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status()
            .unwrap();
        assert!(st.success());
        let status = child.wait().unwrap();
        assert!(
            !status.success(),
            "{signal}: the run finished before the signal"
        );
        if signal == "-TERM" {
            assert_eq!(status.code(), Some(130));
            assert_eq!(staging(), 0, "SIGTERM left a staging folder");
        }
        for (name, bytes) in &before {
            assert!(
                std::fs::read(out.join(name)).unwrap() == *bytes,
                "{signal}: {name} changed"
            );
        }
        let listed: Vec<_> = std::fs::read_dir(&out).unwrap().collect();
        assert_eq!(listed.len(), before.len(), "{signal}: files added");
    }
    // The next run removes what the SIGKILL left.
    ok(&run(&short, &out));
    assert_eq!(staging(), 0);
}

/// Two columns of five quartz grains (D = 6 mm, s = 2.65) stacked 1.02 D apart on the
/// geometric bed, released at rest in a flow below their threshold, with the geometric
/// response and a constant β = 0.1: the grains fall onto each other and the bed.
fn stack_scene(max_collisions: Option<u64>) -> String {
    let mut s = String::from(
        "seed = 1\nduration = 0.1\n[flow]\nshear_velocity = 0.02\ndepth = 0.1\n[grains]\n\
         diameter = 0.006\ndensity = 2650.0\n[grains.release]\nschedule = \"list\"\n",
    );
    for c in 0..2 {
        for k in 0..5 {
            s += &format!(
                "[[grains.release.grain]]\nt = 0.0\nx = {:?}\nheight = {:?}\nu = 0.0\nw = 0.0\n",
                c as f64 * 0.02,
                k as f64 * 1.02
            );
        }
    }
    s += "[bed]\nmodel = \"geometric\"\n[collision]\nmodel = \"geometric\"\nbeta = \"constant\"\n\
          beta_constant = 0.1\n";
    if let Some(m) = max_collisions {
        s += &format!("max_collisions = {m}\n");
    }
    s
}

/// Found: a stack of weakly restituting grains collides for ever at one instant, and the run
/// never ends. In `stack_scene` the world resolves thousands of collisions at the same time
/// t = 0.022794210142731034 s: with `max_collisions = 1000` and with `= 10000` the run stops
/// at that same instant (so at least 9 000 of them are at it, among 10 grains), the second
/// taking 0.48 s; with 100 000 it ran past 30 s (the cost grows faster than the count), and
/// with the default 10⁷ the trial's first scene (ten such columns, 1 s) was still running
/// after 10 minutes of CPU, at 74 MB and growing, and did not stop on `timeout`'s SIGTERM
/// (`sigterm_stops_a_run_stuck_in_one_window`). The binary before this wave's two changes (6e0645a) hangs the same
/// way, so it is not from them. Reference: the physics. Ten grains falling 6 mm onto each
/// other make a handful of contacts each; docs/model.md §5.3 names lasting geometric
/// contacts a known limitation (pairs left overlapping), not an endless cascade at one time,
/// and §5.1's runaway guard and `max_collisions` are meant to stop a run, not to be reached
/// at a single instant. Expected: the run finishes (or stops with a typed error naming the
/// instant and the grains) without exhausting a generous `max_collisions`.
#[test]
fn a_weak_geometric_stack_does_not_collide_for_ever_at_one_instant() {
    // Fixed 18 Dec: a grain in more than `CASCADE_MAX` collisions at one instant stops the
    // run with a typed error naming the grains, the instant and what to change, instead of
    // hanging (and no output set is written: one complete set or none).
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    for max in [Some(2000), None] {
        let p = write(d, "stack.toml", &stack_scene(max));
        let out = d.join("out");
        let o = run(&p, &out);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(
            err.contains("times at t = ")
                && err.contains("more than 100 collisions of one grain at one instant")
                && err.contains("inelastic collapse")
                && err.contains("collision.model = \"paper\"")
                && !err.contains("panicked"),
            "{err}"
        );
        assert!(!out.exists(), "a failed run writes no set");
    }
    // The stochastic β of the same stack resolves (the trial: β = 0.5 or 0.9 finish).
    let text = stack_scene(None).replace("beta = \"constant\"\nbeta_constant = 0.1\n", "");
    let p = write(d, "stack-lognormal.toml", &text);
    ok(&run(&p, &d.join("ln")));
}

// Found (trial 8): SIGTERM did not stop a run whose window did not end. The README
// ("Ctrl-C or SIGTERM: exit status 130") held for a run that goes from window to window
// (`a_killed_colliding_run_leaves_the_previous_set`), but the cancellation was looked at only
// between windows (`World::run`), so the stack of `stack_scene`, resolving collisions at one
// instant, ignored SIGTERM until a SIGKILL. Fixed 18 Dec: the resolution loop looks at the
// cancellation every 64 collisions. The stack no longer stays in one window (the cascade
// guard above ends it at once), so the test is a unit test of the world instead:
// `sim::world::tests::a_cancelled_run_stops_inside_a_window`.
