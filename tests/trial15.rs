//! Trial 15 (18 Dec): a sediment-transport researcher who will publish with saltation checks
//! the records of colliding runs against independent views of the same run (hop rows against
//! the grain's own trajectory samples, the summary against the rows, collisions.csv against
//! the summary and momentum), numeric claims of README.md and docs/model.md against what the
//! program does, random valid scenes over the documented ranges with collisions on, output
//! sets, sweeps and merges, and the Python bindings (`python/tests/test_trial15.py`). Each test
//! says what was done, what was expected and from which doc line, and what was seen. Findings
//! were `#[ignore = "trial 15: ..."]` (they failed that day); all were fixed the same day and
//! their tests run. The other tests check what held up.
//!
//! Findings:
//! - docs/model.md §3.2 (line 553) says the committed 10 s run `saltation run scenes/C-3.toml`
//!   shows "`steps_rejected` 95 of 522 attempts, 18 %"; the run's summary.json has
//!   `steps_rejected` 20 of 484 attempts (464 accepted), 4.1 % (the figure predates the
//!   predictive step-size controller, the default since 14 Dec);
//! - docs/model.md §7 (line 1462) says "`--quick`: D ∈ {4, 6} mm, s = 1.78, T* ∈ {2, 8}, C-3,
//!   3 s each" (5 conditions); `reproduce --quick` runs T* ∈ {1, 2, 4, 8}: 9 conditions (its
//!   `--help` says so, and report.json lists them);
//! - `merge`'s points.csv gives a point's statistic as the mean over the seeds whose run has
//!   that statistic, not over its successful seeds (docs/model.md §11: "A point's value is the
//!   mean over its successful seeds; the count of successful and failed seeds is in
//!   points.csv"): the paper's 30-grain scene for 0.6 s, seeds 1–8, β uncapped: all 8 runs
//!   `ok`, 3 of them with no counted hop (`stats.sh_over_d.mean` empty in runs.csv), and
//!   points.csv reads `ok` = 8 with `stats.sh_over_d.mean` = 0.8591, the mean of 5 seeds;
//!   no column says 5 (a `--fit` takes that mean as the point's value; whether the interval
//!   resamples 5 or 8 seeds was not checked);
//! - `calibrate`'s corrected β fit does not equal the naive one without noise (docs/model.md
//!   §8: "without noise, exactly the identity: the corrected fit then equals the naive one
//!   (tested to 1e-9)"): films of a run with `beta_sigma_ln = 0.001` (`synth-collisions
//!   --from-run`, noise 0) give with `calibrate --noise 0 --json` a naive σ_ln 8.5e-4 and a
//!   corrected σ_ln 0.0015625 (the same with the estimated noise, 1e-16); a constant β = 1
//!   (naive σ_ln 9e-16) also gives 0.0015625: the corrected σ_ln has a floor;
//! - a sweep's `seeds` list refuses seeds from 2^63 to 2^64 − 1 ("sweep does not parse: TOML
//!   parse error ... seeds = [9223372036854775808] ... u64 value was too large", no field, no
//!   range, and a value that fits a u64), though a scene's `seed` and `run --seed` take them;
//! - `run --out od` where `od/hops.csv` is a directory: refused (good) as "output directory od
//!   holds `hops.csv`, which is not one of the files this command writes (summary.json,
//!   hops.csv, collisions.csv, trajectories.csv)": the refused name is in its own list, and
//!   that it is a directory is not said.
//!
//! What held up: in colliding runs (the paper's 30-grain scene at β ≤ 1, paper and geometric
//! responses, every integrator; mixed sizes and densities from a `list` release) every hop's
//! duration, SL, SV and angles against its own columns, the hop chain, the counted rule, SH
//! never below a trajectory sample of the hop, the summary's statistics recomputed from the
//! rows (mean, n − 1 std, median, type-7 p95, max, each hop with its own D), the collision
//! count, β > 1 share, energy added and energy change against collisions.csv, momentum to
//! 1e-12, the relative normal velocity reversed by β, kinetic energy never gained at β ≤ 1
//! (and kept to 4e-16 at a constant β = 1), each collision in exactly the hop of each grain
//! that `pair_collisions` says (the rest in last flights), masses ρs·π D³/6, contacts at the
//! mean diameter (3e-4 relative, from the samples); `per_grain_second` with grains coming to
//! rest; sweeps byte for byte at 1 and 2 threads and over three shards, a sweep's run equal to
//! `saltation run` of its `scene.toml`; `merge --fit` against an independent least-squares fit;
//! `reproduce` (seeds 1–6) rewriting `figures/report.json` and all four PNGs byte for byte
//! (10.9 s, not a test here: too slow); `--out` a file, inside a file, a symlink to a
//! directory, the working directory; SIGKILL mid-run leaving `DIR` as it was; 100 random
//! valid scenes with collisions over the documented ranges (every integrator, both beds, both
//! responses, 1e-5 … 0.5 m grains, u* 1e-7 … 10 m/s) either consistent or refused in one line.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

mod common;
use common::cli::{counted_by_rule, f, ok, rows, s, saltation, stderr, summary, write, Row};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn bin_run(scene: &Path, out: &Path) {
    ok(&common::cli::run_threads(scene, out, "1"));
}

/// The paper's 30-grain scene (C-3 flow), 2 s, β capped at 1, with trajectories.
fn paper_multi(model: &str, integrator: &str) -> String {
    format!(
        "seed = 3\nduration = 2.0\n[flow]\nshear_velocity = 0.0429\ncritical_shear_velocity = \
         0.0168\ndepth = 0.05\nslope = 0.005\n[grains]\ndiameter = 0.006\ndensity = 1080.0\n\
         count = 30\n[grains.release]\nschedule = \"paper\"\nheights = [0.5, 2.0, 3.5]\n\
         interval = 0.1\njitter = 0.1\n[collision]\nmodel = \"{model}\"\nbeta_max = 1.0\n\
         [integrator]\n{integrator}\n[output]\ntrajectories = true\ndt_out = 5e-4\n"
    )
}

/// Type-7 statistics: mean, std (n − 1), median, p95, max.
fn stats(v: &mut [f64]) -> [f64; 5] {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let n = v.len();
    let mean = v.iter().sum::<f64>() / n as f64;
    let std = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n as f64 - 1.0)).sqrt();
    let q = |p: f64| {
        let h = (n as f64 - 1.0) * p;
        let lo = h.floor() as usize;
        v[lo] + (h - lo as f64) * (v[(lo + 1).min(n - 1)] - v[lo])
    };
    [mean, std, q(0.5), q(0.95), v[n - 1]]
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + 1e-15
}

/// Every record of a colliding run against the others (see the header's "What held up").
fn check_colliding_run(out: &Path) {
    let sum = summary(out);
    let sc = &sum["scene"];
    let d0 = sc["grains"]["diameter"].as_f64().unwrap();
    let crest = sc["bed"]["crest_level"].as_f64().unwrap();
    let listed = sc["grains"]["release"]["grain"].as_array().cloned();
    let dia = |p: usize| -> f64 {
        listed
            .as_ref()
            .and_then(|g| g[p]["diameter"].as_f64())
            .unwrap_or(d0)
    };
    let hops = rows(&out.join("hops.csv"));
    let mut by: HashMap<usize, Vec<&Row>> = HashMap::new();
    for r in &hops {
        by.entry(r["particle"].parse().unwrap())
            .or_default()
            .push(r);
    }
    // Trajectory samples per grain.
    let mut traj: HashMap<usize, Vec<(f64, f64)>> = HashMap::new();
    for r in rows(&out.join("trajectories.csv")) {
        traj.entry(r["particle"].parse().unwrap())
            .or_default()
            .push((f(&r, "t"), f(&r, "z")));
    }
    for (&p, hs) in &by {
        for (i, r) in hs.iter().enumerate() {
            let (t0, t1) = (f(r, "t_takeoff"), f(r, "t_impact"));
            assert_eq!(r["hop"].parse::<usize>().unwrap(), i, "hop numbers of {p}");
            assert!(close(f(r, "duration"), t1 - t0, 1e-12), "duration {p}/{i}");
            assert!(
                (f(r, "sl") - (f(r, "x_impact") - f(r, "x_takeoff"))).abs() < 1e-12,
                "sl {p}/{i}"
            );
            if f(r, "duration") > 0.0 {
                assert!(close(f(r, "sv"), f(r, "sl") / f(r, "duration"), 1e-9));
            }
            let ta = f(r, "w_takeoff").atan2(f(r, "u_takeoff")).to_degrees();
            let ia = (-f(r, "w_impact")).atan2(f(r, "u_impact")).to_degrees();
            assert!((ta - f(r, "takeoff_angle_deg")).abs() < 1e-9);
            assert!((ia - f(r, "impact_angle_deg")).abs() < 1e-9);
            if i > 0 && sc["bed"]["model"] == "stochastic" {
                assert_eq!(hs[i - 1]["t_impact"], r["t_takeoff"], "chain {p}/{i}");
                assert_eq!(hs[i - 1]["x_impact"], r["x_takeoff"], "chain {p}/{i}");
            }
            // (and not in a lasting contact: trial 19, docs/model.md §5.2)
            let counted = i >= 3 && counted_by_rule(r, &sum);
            assert_eq!(r["counted"] == "true", counted, "counted {p}/{i}");
            let top = traj[&p]
                .iter()
                .filter(|(t, _)| (t0..=t1).contains(t))
                .map(|&(_, z)| z - dia(p) / 2.0 - crest)
                .fold(f64::NEG_INFINITY, f64::max);
            assert!(
                top <= f(r, "sh") + 1e-6 * dia(p),
                "grain {p} hop {i}: sample {top} above SH {}",
                r["sh"]
            );
        }
    }
    // The summary against the rows.
    let counted: Vec<&Row> = hops.iter().filter(|r| r["counted"] == "true").collect();
    let c = &sum["counters"];
    assert_eq!(c["hops"].as_u64().unwrap() as usize, hops.len());
    assert_eq!(c["hops_counted"].as_u64().unwrap() as usize, counted.len());
    let ustar = sum["numbers"]["shear_velocity"].as_f64().unwrap();
    let dim = |r: &Row, k: &str| -> f64 {
        let p: usize = r["particle"].parse().unwrap();
        match k {
            "sh_over_d" => f(r, "sh") / dia(p),
            "sl_over_d" => f(r, "sl") / dia(p),
            _ => f(r, "sv") / ustar,
        }
    };
    if counted.len() > 1 {
        for k in ["sh_over_d", "sl_over_d", "sv_over_ustar"] {
            let mut v: Vec<f64> = counted.iter().map(|r| dim(r, k)).collect();
            let got = stats(&mut v);
            for (name, x) in ["mean", "std", "median", "p95", "max"].iter().zip(got) {
                let want = sum["stats"][k][name].as_f64().unwrap();
                assert!(close(x, want, 1e-9), "{k}.{name}: rows {x}, summary {want}");
            }
        }
    }
    // collisions.csv against the summary, momentum and β.
    let col = rows(&out.join("collisions.csv"));
    let cs = &sum["collisions"];
    assert_eq!(cs["count"].as_u64().unwrap() as usize, col.len());
    let mut added = 0.0;
    let mut change = 0.0;
    let mut gt1 = 0;
    let mut in_hop: HashMap<(usize, usize), u64> = HashMap::new();
    for r in &col {
        let (ma, mb) = (f(r, "m_a"), f(r, "m_b"));
        for c in ["u", "w"] {
            let before = ma * f(r, &format!("{c}a_before")) + mb * f(r, &format!("{c}b_before"));
            let after = ma * f(r, &format!("{c}a_after")) + mb * f(r, &format!("{c}b_after"));
            assert!(
                (after - before).abs() <= 1e-12 * (before.abs() + ma),
                "momentum {c} at t = {}",
                r["t"]
            );
        }
        let (kb, ka) = (f(r, "ke_before"), f(r, "ke_after"));
        let beta = f(r, "beta");
        if beta > 1.0 {
            gt1 += 1;
            added += ka - kb;
        } else {
            assert!(ka <= kb * (1.0 + 1e-12), "energy gained at beta {beta}");
        }
        change += ka - kb;
        let (cphi, sphi) = (f(r, "phi").cos(), f(r, "phi").sin());
        let vb = (f(r, "ua_before") - f(r, "ub_before")) * cphi
            + (f(r, "wa_before") - f(r, "wb_before")) * sphi;
        let va = (f(r, "ua_after") - f(r, "ub_after")) * cphi
            + (f(r, "wa_after") - f(r, "wb_after")) * sphi;
        assert!(
            (va + beta * vb).abs() <= 1e-9 * vb.abs() + 1e-15,
            "beta law"
        );
        let t = f(r, "t");
        for g in [&r["a"], &r["b"]] {
            let g: usize = g.parse().unwrap();
            let hs = by.get(&g).map(Vec::as_slice).unwrap_or(&[]);
            match hs
                .iter()
                .find(|h| f(h, "t_takeoff") <= t && t <= f(h, "t_impact"))
            {
                Some(h) => *in_hop.entry((g, h["hop"].parse().unwrap())).or_default() += 1,
                None => assert!(
                    hs.last().is_none_or(|h| t > f(h, "t_impact")),
                    "collision at {t} of grain {g} in no hop and not in its last flight"
                ),
            }
        }
    }
    for r in &hops {
        let key = (r["particle"].parse().unwrap(), r["hop"].parse().unwrap());
        assert_eq!(
            r["pair_collisions"].parse::<u64>().unwrap(),
            in_hop.get(&key).copied().unwrap_or(0),
            "pair_collisions of {key:?}"
        );
    }
    if !col.is_empty() {
        let frac = gt1 as f64 / col.len() as f64;
        assert!((cs["beta_gt_1_fraction"].as_f64().unwrap() - frac).abs() < 1e-12);
    }
    assert!(close(cs["energy_added"].as_f64().unwrap(), added, 1e-9));
    assert!(close(cs["energy_change"].as_f64().unwrap(), change, 1e-9));
}

// ------------------------------------------------------------------------------------------
// 1. Records against independent views of the same run: what held up
// ------------------------------------------------------------------------------------------

/// The paper's 30-grain scene, 2 s, β ≤ 1, with trajectories, under the paper and the
/// geometric responses and three integrators. Expected (README "hops.csv", docs/model.md §3.5
/// and §5.1): each hop's columns agree with each other and with the samples, the summary with
/// the rows, collisions.csv with the summary and with momentum. Seen: so.
#[test]
fn colliding_records_agree_with_samples_summary_and_momentum() {
    let tmp = tempfile::tempdir().unwrap();
    for (i, (model, integ)) in [
        ("paper", "method = \"dopri5\""),
        ("geometric", "method = \"dopri5\""),
        ("paper", "method = \"rk4\"\ndt = 5e-4"),
        ("geometric", "method = \"dop853\"\nrtol = 1e-6"),
    ]
    .iter()
    .enumerate()
    {
        let scene = write(
            tmp.path(),
            &format!("s{i}.toml"),
            &paper_multi(model, integ),
        );
        let out = tmp.path().join(format!("o{i}"));
        bin_run(&scene, &out);
        check_colliding_run(&out);
    }
}

/// Sixteen grains of three sizes and two densities, released in four groups, geometric
/// response, β ≤ 1, trajectories. Expected (docs/model.md §5.1: "Masses: m = ρs V"; §3.5: each
/// hop made dimensionless with its own grain's diameter). Seen: the masses to 1e-12 and every
/// check of the colliding run.
#[test]
fn mixed_sizes_keep_their_masses_and_their_records() {
    let tmp = tempfile::tempdir().unwrap();
    let sizes = [0.003, 0.006, 0.009];
    let dens = [1080.0, 2650.0];
    let mut text = String::from(
        "seed = 11\nduration = 1.0\n[flow]\nshear_velocity = 0.0429\ncritical_shear_velocity = \
         0.0168\ndepth = 0.05\nslope = 0.005\n[grains]\ndiameter = 0.006\ndensity = 1080.0\n\
         [grains.release]\nschedule = \"list\"\n",
    );
    for i in 0..16 {
        text += &format!(
            "[[grains.release.grain]]\nt = {}\nx = {}\nheight = {}\ndiameter = {}\ndensity = {}\n",
            0.05 * (i % 4) as f64,
            0.011 * i as f64,
            [0.5, 2.0, 3.5][i % 3],
            sizes[(i * 7) % 3],
            dens[(i / 3) % 2]
        );
    }
    text += "[collision]\nmodel = \"geometric\"\nbeta_max = 1.0\n[output]\ntrajectories = true\n\
             dt_out = 1e-3\n";
    let scene = write(tmp.path(), "m.toml", &text);
    let out = tmp.path().join("o");
    bin_run(&scene, &out);
    check_colliding_run(&out);
    let col = rows(&out.join("collisions.csv"));
    assert!(col.len() > 10, "{} collisions", col.len());
    let mass = |i: usize| {
        let d = sizes[(i * 7) % 3];
        dens[(i / 3) % 2] * std::f64::consts::PI / 6.0 * d * d * d
    };
    for r in &col {
        let (a, b): (usize, usize) = (r["a"].parse().unwrap(), r["b"].parse().unwrap());
        assert!(close(f(r, "m_a"), mass(a), 1e-12), "m_a of {a}");
        assert!(close(f(r, "m_b"), mass(b), 1e-12), "m_b of {b}");
    }
}

/// A constant β = 1 under the paper response. Expected (docs/model.md §5.1: the kinetic
/// energy changes by ½ μ (β² − 1) v_rel,n²). Seen: at most 4e-16 relative per collision.
#[test]
fn constant_beta_one_keeps_the_kinetic_energy() {
    let tmp = tempfile::tempdir().unwrap();
    let text = paper_multi("paper", "method = \"dopri5\"")
        .replace("beta_max = 1.0", "beta = \"constant\"\nbeta_constant = 1.0");
    let scene = write(tmp.path(), "b.toml", &text);
    let out = tmp.path().join("o");
    bin_run(&scene, &out);
    let col = rows(&out.join("collisions.csv"));
    assert!(!col.is_empty());
    for r in &col {
        assert!(
            close(f(r, "ke_after"), f(r, "ke_before"), 1e-14),
            "t = {}",
            r["t"]
        );
    }
    check_colliding_run(&out);
}

/// Six grains below the threshold with `on_stop = "rest"`, collisions on. Expected (README:
/// "`per_grain_second` is `2 · count / Σ lifetimes`, where a grain's lifetime runs from its
/// release to the end of the run or to the time it came to rest for good"). Seen: so, with a
/// resting grain's lifetime ending at its last impact.
#[test]
fn per_grain_second_counts_lifetimes_to_rest() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = write(
        tmp.path(),
        "r.toml",
        "seed = 5\nduration = 3.0\n[flow]\nshear_velocity = 0.012\ncritical_shear_velocity = \
         0.0168\ndepth = 0.05\n[grains]\ncount = 6\n[grains.release]\ninterval = 0.2\n\
         height = 2.0\n[bed]\non_stop = \"rest\"\n[collision]\nmodel = \"paper\"\n\
         beta_max = 1.0\n[output]\ntrajectories = true\ndt_out = 1e-3\n",
    );
    let out = tmp.path().join("o");
    bin_run(&scene, &out);
    let sum = summary(&out);
    let resting = sum["counters"]["grains_resting"].as_u64().unwrap();
    assert!(resting > 0 && resting < 6, "{resting} resting");
    let mut last: HashMap<usize, f64> = HashMap::new();
    for r in rows(&out.join("hops.csv")) {
        last.insert(r["particle"].parse().unwrap(), f(&r, "t_impact"));
    }
    // A grain at rest is sampled no more: its last sample is before its end, and it came to
    // rest at its last impact; the others live the whole 3 s.
    let mut last_sample: HashMap<usize, f64> = HashMap::new();
    for r in rows(&out.join("trajectories.csv")) {
        last_sample.insert(r["particle"].parse().unwrap(), f(&r, "t"));
    }
    let mut at_rest = 0;
    let life: f64 = (0..6)
        .map(|p| {
            let rel = 0.2 * p as f64;
            if last_sample[&p] < rel + 3.0 - 1e-9 {
                at_rest += 1;
                last[&p] - rel
            } else {
                3.0
            }
        })
        .sum();
    assert_eq!(at_rest, resting);
    let count = sum["collisions"]["count"].as_f64().unwrap();
    let pgs = sum["collisions"]["per_grain_second"].as_f64().unwrap();
    assert!(
        close(pgs, 2.0 * count / life, 1e-9),
        "{pgs} against {}",
        2.0 * count / life
    );
}

// ------------------------------------------------------------------------------------------
// 2. Docs truth: findings
// ------------------------------------------------------------------------------------------

/// `saltation run scenes/C-3.toml`, its `counters`. Expected (docs/model.md §3.2, line 553:
/// "The committed 10 s run shows the same share (`saltation run scenes/C-3.toml`:
/// `steps_rejected` 95 of 522 attempts, 18 %, in `summary.json`'s `counters`)"). Seen:
/// `steps_rejected` 20, `steps_accepted` 464: 20 of 484 attempts, 4.1 %.
#[test]
fn docs_rejected_steps_of_the_c3_run_are_the_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("c3");
    bin_run(&root().join("scenes/C-3.toml"), &out);
    let c = &summary(&out)["counters"];
    let (rej, acc) = (
        c["steps_rejected"].as_u64().unwrap(),
        c["steps_accepted"].as_u64().unwrap(),
    );
    let doc = std::fs::read_to_string(root().join("docs/model.md")).unwrap();
    let line = doc
        .lines()
        .zip(doc.lines().skip(1))
        .map(|(a, b)| format!("{a} {b}"))
        .find(|l| l.contains("saltation run scenes/C-3.toml`: `steps_rejected`"))
        .expect("the docs' sentence");
    let want = format!("`steps_rejected` {rej} of {} attempts", rej + acc);
    assert!(
        line.contains(&want),
        "the run: {want} ({:.1} %); the docs: {line}",
        100.0 * rej as f64 / (rej + acc) as f64
    );
}

/// `saltation reproduce --quick --seeds 1 --out DIR`, report.json's runs. Expected
/// (docs/model.md §7, line 1462: "`--quick`: D ∈ {4, 6} mm, s = 1.78, T* ∈ {2, 8}, C-3, 3 s
/// each"). Seen: the matrix runs T* = 1, 2, 4, 8 (8 conditions and C-3: "9 conditions", as
/// `reproduce --help` says).
#[test]
fn docs_quick_matrix_is_the_one_reproduce_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("rq");
    let o = common::cli::bin()
        .args(["reproduce", "--quick", "--seeds", "1", "--out", s(&out)])
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .unwrap();
    ok(&o);
    let report = common::cli::json(&out.join("report.json"));
    let mut ts: Vec<i64> = report["runs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["in_matrix"] == true)
        .map(|r| r["t_star"].as_f64().unwrap().round() as i64)
        .collect();
    ts.sort();
    ts.dedup();
    let doc = std::fs::read_to_string(root().join("docs/model.md")).unwrap();
    let line = doc
        .lines()
        .find(|l| l.starts_with("`--quick`: D ∈"))
        .expect("the docs' line");
    let set = line
        .split("T* ∈ {")
        .nth(1)
        .unwrap()
        .split('}')
        .next()
        .unwrap();
    let documented: Vec<i64> = set.split(',').map(|x| x.trim().parse().unwrap()).collect();
    assert_eq!(documented, ts, "docs: {line}");
}

// ------------------------------------------------------------------------------------------
// 3. Sweeps and merges
// ------------------------------------------------------------------------------------------

fn sweep_file(dir: &Path, name: &str, body: &str) -> PathBuf {
    write(
        dir,
        name,
        &format!(
            "base = \"{}\"\n{body}",
            root().join("scenes/paper-multi.toml").display()
        ),
    )
}

fn all_bytes(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().display().to_string();
                let mut b = std::fs::read(&p).unwrap();
                if rel.ends_with("summary.json") {
                    let t = String::from_utf8(b).unwrap();
                    b = t
                        .lines()
                        .filter(|l| !l.contains("wall_seconds"))
                        .collect::<Vec<_>>()
                        .join("\n")
                        .into_bytes();
                }
                v.push((rel, b));
            }
        }
    }
    v.sort();
    v
}

/// A sweep of the paper's scene (2 sizes × 2 caps × 3 seeds, 0.6 s, `records = true`) at 1
/// and 2 threads and in three shards, each merged. Expected (README: "no choice of either
/// changes a byte of any run"; "A sharded sweep merges to the same bytes as the whole one").
/// Seen: every file the same bytes (summaries apart from their wall time).
#[test]
fn sweeps_give_the_same_bytes_at_any_thread_count_and_shard() {
    let tmp = tempfile::tempdir().unwrap();
    let sw = sweep_file(
        tmp.path(),
        "sw.toml",
        "seeds = 3\nrecords = true\n[axes]\n\"grains.diameter\" = [0.004, 0.006]\n\
         \"collision.beta_max\" = [1.0, inf]\nduration = [0.6]\n",
    );
    let run = |out: &Path, extra: &[&str]| {
        let mut args = vec!["sweep", s(&sw), "--out", s(out)];
        args.extend_from_slice(extra);
        ok(&saltation(&args));
    };
    let (a, b, c) = (
        tmp.path().join("a"),
        tmp.path().join("b"),
        tmp.path().join("c"),
    );
    run(&a, &["--threads", "1"]);
    run(&b, &["--threads", "2"]);
    for k in ["0/3", "1/3", "2/3"] {
        run(&c, &["--shard", k, "--threads", "1"]);
    }
    for d in [&a, &b, &c] {
        ok(&saltation(&["merge", s(d)]));
    }
    let ba = all_bytes(&a);
    assert!(ba.len() > 30);
    assert!(ba == all_bytes(&b), "1 and 2 threads differ");
    assert!(ba == all_bytes(&c), "whole and sharded differ");
}

/// The paper's scene for 0.6 s at seeds 1–8 (β uncapped), merged. Three of the eight runs
/// end with no counted hop, so their `stats.sh_over_d.mean` is empty in runs.csv. Expected
/// (docs/model.md §11: "A point's value is the mean over its successful seeds; the count of
/// successful and failed seeds is in `points.csv`"): the point's mean over its 8 successful
/// seeds, or points.csv saying over how many it is. Seen: `ok` = 8 and `stats.sh_over_d.mean`
/// = 0.8591, the mean of the 5 seeds that have the statistic; no column says 5.
#[test]
fn merged_point_says_how_many_seeds_its_mean_is_over() {
    let tmp = tempfile::tempdir().unwrap();
    let sw = sweep_file(
        tmp.path(),
        "nz.toml",
        "seeds = 8\n[axes]\n\"collision.beta_max\" = [inf]\nduration = [0.6]\n",
    );
    let out = tmp.path().join("nz");
    ok(&saltation(&[
        "sweep",
        s(&sw),
        "--out",
        s(&out),
        "--threads",
        "1",
    ]));
    ok(&saltation(&["merge", s(&out)]));
    let runs = rows(&out.join("runs.csv"));
    let have: Vec<f64> = runs
        .iter()
        .filter(|r| r["status"] == "ok" && !r["stats.sh_over_d.mean"].is_empty())
        .map(|r| f(r, "stats.sh_over_d.mean"))
        .collect();
    let okn = runs.iter().filter(|r| r["status"] == "ok").count();
    assert!(
        have.len() < okn,
        "the scene no longer has seeds without counted hops"
    );
    let p = &rows(&out.join("points.csv"))[0];
    assert_eq!(p["ok"].parse::<usize>().unwrap(), okn);
    let mean = have.iter().sum::<f64>() / have.len() as f64;
    assert!(close(f(p, "stats.sh_over_d.mean"), mean, 1e-12));
    // The number of seeds behind the mean must be in the row.
    let told = p.iter().any(|(k, v)| {
        k.starts_with("stats.sh_over_d.mean.")
            && !k.ends_with(".lo")
            && !k.ends_with(".hi")
            && v.parse::<f64>().ok() == Some(have.len() as f64)
    });
    assert!(
        told,
        "points.csv: ok = {okn}, stats.sh_over_d.mean = {} (the mean of {} seeds); columns {:?}",
        p["stats.sh_over_d.mean"],
        have.len(),
        p.keys()
            .filter(|k| k.starts_with("stats.sh_over_d.mean"))
            .collect::<Vec<_>>()
    );
}

/// A sweep whose `seeds` list holds 2^63 (and 2^64 − 1), checked with `sweep --check`.
/// Expected: a scene takes every seed in [0, 2^64) (`seed = 9223372036854775808` runs;
/// tests/trial13.rs: "must be an integer in [0, 18446744073709551615]"), and a sweep is "a base
/// scene varied over scene keys, each point run with several seeds" (README "Sweeps"), so the
/// same seeds, or a one-line refusal naming `seeds` and its range like `seeds = [-1]`'s
/// ("sweep field `seeds` = -1: must be a count in [1, 100000] ... or a list of distinct
/// non-negative integers"). Seen: "sweep does not parse: TOML parse error at line 2, column
/// 10 | 2 | seeds = [9223372036854775808] | ^^^ u64 value was too large", a value that fits
/// in a u64, no field and no range.
#[test]
fn sweep_seed_list_takes_every_scene_seed() {
    let tmp = tempfile::tempdir().unwrap();
    let c3 = root().join("scenes/C-3.toml");
    // The scene itself takes the seed.
    let scene = std::fs::read_to_string(&c3)
        .unwrap()
        .replace("seed = 1\n", "")
        .to_string();
    let scene = write(
        tmp.path(),
        "s.toml",
        &format!("seed = 9223372036854775808\n{scene}"),
    );
    ok(&saltation(&["scene", "--check", s(&scene)]));
    for seeds in ["[9223372036854775808]", "[18446744073709551615]"] {
        let sw = write(
            tmp.path(),
            "sw.toml",
            &format!(
                "base = \"{}\"\nseeds = {seeds}\n[axes]\nduration = [1.0]\n",
                c3.display()
            ),
        );
        let o = saltation(&["sweep", s(&sw), "--check"]);
        let err = stderr(&o);
        assert!(
            o.status.success()
                || (err.contains("sweep field `seeds`") && !err.contains("too large")),
            "seeds = {seeds}: {err}"
        );
    }
}

// ------------------------------------------------------------------------------------------
// 4. The calibration without noise: finding
// ------------------------------------------------------------------------------------------

/// The paper's scene with `beta_sigma_ln = 0.001` (μ_ln −0.3, 2 s), filmed without noise
/// (`synth-collisions --from-run`), calibrated with `--noise 0`. Expected (docs/model.md §8:
/// "without noise, exactly the identity: the corrected fit then equals the naive one (tested
/// to 1e-9)"). Seen: naive σ_ln 8.506e-4, corrected σ_ln 0.0015625 (μ_ln equal to 1e-15).
#[test]
fn corrected_beta_fit_equals_the_naive_one_without_noise() {
    let tmp = tempfile::tempdir().unwrap();
    let text = paper_multi("paper", "method = \"dopri5\"")
        .replace("beta_max = 1.0", "beta_mu_ln = -0.3\nbeta_sigma_ln = 0.001")
        .replace("[output]\ntrajectories = true\ndt_out = 5e-4\n", "");
    let scene = write(tmp.path(), "b.toml", &text);
    let out = tmp.path().join("o");
    bin_run(&scene, &out);
    let films = common::cli::bin()
        .args(["synth-collisions", "--from-run", s(&out)])
        .output()
        .unwrap();
    ok(&films);
    let csv = tmp.path().join("m.csv");
    std::fs::write(&csv, &films.stdout).unwrap();
    let o = saltation(&["calibrate", s(&csv), "--noise", "0", "--json"]);
    ok(&o);
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (c, n) = (&r["beta"], &r["beta_naive"]);
    assert!((c["mu_ln"].as_f64().unwrap() - n["mu_ln"].as_f64().unwrap()).abs() < 1e-9);
    let (cs, ns) = (
        c["sigma_ln"].as_f64().unwrap(),
        n["sigma_ln"].as_f64().unwrap(),
    );
    assert!(
        (cs - ns).abs() < 1e-9,
        "corrected sigma_ln {cs}, naive {ns} ({} collisions)",
        r["n_kept"]
    );
}

// ------------------------------------------------------------------------------------------
// 5. Output sets: what held up
// ------------------------------------------------------------------------------------------

/// `--out` a file, a path under a file, the working directory, and a symlink to a directory.
/// Expected (README "Run a scene": "a `DIR` that is a file, or the working directory ... is
/// refused before the run starts and nothing is deleted"). Seen: refused in one line, exit 1;
/// the symlink is followed and stays a symlink.
#[test]
fn bad_out_paths_are_refused_and_a_symlink_is_followed() {
    let tmp = tempfile::tempdir().unwrap();
    let c3 = root().join("scenes/C-3.toml");
    let file = write(tmp.path(), "afile", "hi\n");
    for out in [file.clone(), file.join("x")] {
        let o = saltation(&["run", s(&c3), "--out", s(&out)]);
        common::cli::refused(&o);
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "hi\n");
    let o = common::cli::bin()
        .args(["run", s(&c3), "--out", "."])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    assert!(common::cli::refused(&o).contains("working directory"));
    let real = tmp.path().join("real");
    std::fs::create_dir(&real).unwrap();
    let link = tmp.path().join("lnk");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    for _ in 0..2 {
        let o = saltation(&["run", s(&c3), "--out", s(&link)]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
        assert!(real.join("hops.csv").exists());
    }
}

/// `--out DIR` where DIR holds a directory named `hops.csv` (with a file in it). Expected
/// (README "Run a scene": "`DIR` may be missing, empty, or hold only the files the command
/// writes; anything else in it ... is refused"): refused, and the one line saying what is
/// wrong. Seen: refused (good), but "output directory od holds `hops.csv`, which is not one
/// of the files this command writes (summary.json, hops.csv, collisions.csv,
/// trajectories.csv)": the name it refuses is in the list it gives; that it is a directory is
/// not said.
#[test]
fn a_directory_named_like_an_output_is_called_a_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let od = tmp.path().join("od");
    std::fs::create_dir_all(od.join("hops.csv")).unwrap();
    write(&od.join("hops.csv"), "inner", "x\n");
    let o = saltation(&["run", s(&root().join("scenes/C-3.toml")), "--out", s(&od)]);
    let err = common::cli::refused(&o);
    assert!(od.join("hops.csv/inner").exists());
    // Fixed when the line stops saying that `hops.csv` is not one of the names it lists.
    assert!(
        !err.contains("`hops.csv`, which is not one of the files"),
        "{err}"
    );
}
