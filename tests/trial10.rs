//! Trial 10 (18 Dec): a new user's trial of the Python bindings, `reproduce --quick` and
//! `accuracy`, every integrator in a many-grain scene with collisions, the `study`
//! subcommands and `bench-problem` at their limits, and ten of README.md's concrete claims.
//! Each test says what was done, what was expected and from which independent reference, and
//! what was seen. The trial's nine findings here (and five in `python/tests/test_trial10.py`)
//! were fixed the same day and their tests assert the fixed behaviour (their doc comments
//! still say what the trial saw; `readme_sensitivity_…` and the accuracy tie test were
//! adjusted to the corrected sentence and to the rule over a pair's total RHS evaluations);
//! the others check behaviour that held up.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::cli::{bin, f, json, ok, refused, rows, s, saltation, sigint, stderr, write};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn without_wall(mut v: serde_json::Value) -> serde_json::Value {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                m.remove("wall_seconds");
                m.values_mut().for_each(strip);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    strip(&mut v);
    v
}

/// The paper's 30-grain scene (`scenes/paper-multi.toml`) for `duration` seconds.
fn paper_multi(duration: f64) -> String {
    std::fs::read_to_string(root().join("scenes/paper-multi.toml"))
        .unwrap()
        .replace("duration = 10.0", &format!("duration = {duration:?}"))
}

/// A dozen grains (four paper batches), C-3 flow, 2 s, colliding, sampled every 1 ms, with
/// the integrator section `integrator` and the collision section `collision`.
fn dozen(integrator: &str, collision: &str) -> String {
    format!(
        "seed = 3\nduration = 2.0\n\
         [flow]\nshear_velocity = 0.0429\ncritical_shear_velocity = 0.0168\ndepth = 0.05\nslope = 0.005\n\
         [grains]\ndiameter = 0.006\ndensity = 1080.0\ncount = 12\n\
         [grains.release]\nschedule = \"paper\"\nheights = [0.5, 2.0, 3.5]\ninterval = 0.1\njitter = 0.1\n\
         [collision]\n{collision}\n\
         [integrator]\n{integrator}\n\
         [output]\ntrajectories = true\ndt_out = 1e-3\n"
    )
}

const METHODS: [(&str, &str); 6] = [
    ("dopri5", "method = \"dopri5\"\nrtol = 1e-6"),
    ("dop853", "method = \"dop853\"\nrtol = 1e-6"),
    ("rodas", "method = \"rodas\"\nrtol = 1e-6"),
    ("auto", "method = \"auto\"\nrtol = 1e-6"),
    ("rk4", "method = \"rk4\"\ndt = 1e-4"),
    ("verlet", "method = \"verlet\"\ndt = 1e-4"),
];

/// Least squares of `ln y = ln a + b ln x1 + c ln x2` (normal equations, 3 × 3, Cramer).
fn power_fit(pts: &[(f64, f64, f64)]) -> (f64, f64, f64) {
    let mut m = [[0.0f64; 3]; 3];
    let mut r = [0.0f64; 3];
    for &(d, t, y) in pts {
        let x = [1.0, d.ln(), t.ln()];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += x[i] * x[j];
            }
            r[i] += x[i] * y.ln();
        }
    }
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d0 = det(&m);
    let solve = |k: usize| {
        let mut mk = m;
        for i in 0..3 {
            mk[i][k] = r[i];
        }
        det(&mk) / d0
    };
    (solve(0).exp(), solve(1), solve(2))
}

/// Standard errors of `(a, b, c)` of [`power_fit`] (a by the delta method, `a·se(ln a)`) and
/// the correlation coefficient R, from the residual variance `RSS/(n − 3)` and `(XᵀX)⁻¹`.
fn power_fit_errors(pts: &[(f64, f64, f64)]) -> (f64, f64, f64, f64) {
    let (a, b, c) = power_fit(pts);
    let mut m = [[0.0f64; 3]; 3];
    let (mut rss, mut mean, mut tss) = (0.0, 0.0, 0.0);
    for &(_, _, y) in pts {
        mean += y.ln() / pts.len() as f64;
    }
    for &(d, t, y) in pts {
        let x = [1.0, d.ln(), t.ln()];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += x[i] * x[j];
            }
        }
        let e = y.ln() - (a.ln() + b * x[1] + c * x[2]);
        rss += e * e;
        tss += (y.ln() - mean).powi(2);
    }
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    let inv00 = (m[1][1] * m[2][2] - m[1][2] * m[2][1]) / det;
    let inv11 = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) / det;
    let inv22 = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) / det;
    let s2 = rss / (pts.len() as f64 - 3.0);
    (
        a * (s2 * inv00).sqrt(),
        (s2 * inv11).sqrt(),
        (s2 * inv22).sqrt(),
        (1.0 - rss / tss).sqrt(),
    )
}

// ---------------------------------------------------------------------------------------------
// Findings
// ---------------------------------------------------------------------------------------------

/// Found: `reproduce`'s report.md, section "The Table 1 runs", says "Means over the seeds that
/// succeeded", but its last column, `collisions`, is the *sum* over the seeds (report.json's
/// `runs[].multi.collisions`, documented in the code as a sum). Reference: the same six runs
/// done one by one with `saltation run` (the paper scene at C-3, 3 s, seeds 1–6, which is
/// what `reproduce --quick` runs for C-3: their counts add up exactly to the report's
/// number). Seen: C-3 shows 602 collisions while each seed has 77–141 (mean 100.3); the
/// committed `figures/report.md` shows 1770 for C-3 where one 10 s run has about 300, and its
/// rows sum over different numbers of seeds (C-2 over 4, C-3 over 6), so they do not even
/// compare with each other. Expected: a mean over the seeds, as the header says (or a header
/// that says "total over the seeds").
#[test]
fn reproduce_table1_collisions_column_is_a_mean_as_its_header_says() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("rep");
    ok(&saltation(&["reproduce", "--quick", "--out", s(&out)]));
    // The per-seed counts, independently.
    let scene = write(tmp.path(), "c3.toml", &paper_multi(3.0));
    let mut counts = Vec::new();
    for seed in 1..=6 {
        let dir = tmp.path().join(format!("s{seed}"));
        ok(&saltation(&[
            "run",
            s(&scene),
            "--seed",
            &seed.to_string(),
            "--out",
            s(&dir),
        ]));
        counts.push(
            json(&dir.join("summary.json"))["collisions"]["count"]
                .as_u64()
                .unwrap(),
        );
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    let c3 = report
        .lines()
        .find(|l| l.starts_with("| C-3 |"))
        .expect("a C-3 row");
    let cell: f64 = c3
        .trim_end_matches('|')
        .rsplit('|')
        .next()
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    let header = report
        .lines()
        .skip_while(|l| !l.starts_with("## The Table 1 runs"))
        .find(|l| l.starts_with("Means over"))
        .unwrap_or("");
    assert!(header.starts_with("Means over the seeds"), "{header}");
    let (lo, hi) = (*counts.iter().min().unwrap(), *counts.iter().max().unwrap());
    let sum: u64 = counts.iter().sum();
    assert!(
        cell >= lo as f64 && cell <= hi as f64,
        "report.md's C-3 collisions = {cell} under \"{header}\"; the six seeds have {counts:?} \
         (mean {:.1}, sum {sum})",
        sum as f64 / 6.0
    );
}

/// Found: `reproduce --preset beta-cap-1` (the reading "β capped at 1") gives exactly the
/// numbers of `reproduce --beta-max 1` (every fit and ratio equal), but its report says the
/// opposite of what ran: report.md's first line says "β from the paper's lognormal,
/// uncapped", report.json has `"beta_max": null`, and the discussion says the largest hop "is
/// dominated by a few grains flung up by large-β draws by collisions" and "Its β > 1 draws
/// (about 42 % under the paper's lognormal) do add energy", while every run's
/// `beta_gt_1_fraction` is 0. (A later paragraph says the reading's keys "override" the
/// paper's β, so the report contradicts itself.) Reference: `reproduce --beta-max 1`'s report
/// of the same numbers ("β capped at 1", "sent up by collisions") and the runs' own
/// `beta_gt_1_fraction`. The same header and sentences under `--preset beta-constant` (β =
/// 0.7019 always) and `--preset deep-capped` (β ≤ 1). Expected: the header and the
/// β-dependent sentences follow the reading's `collision` keys.
#[test]
fn reproduce_preset_beta_cap_reports_the_cap_it_ran() {
    let tmp = tempfile::tempdir().unwrap();
    let (p, b) = (tmp.path().join("preset"), tmp.path().join("cap"));
    ok(&saltation(&[
        "reproduce",
        "--quick",
        "--preset",
        "beta-cap-1",
        "--out",
        s(&p),
    ]));
    ok(&saltation(&[
        "reproduce",
        "--quick",
        "--beta-max",
        "1",
        "--out",
        s(&b),
    ]));
    let (rp, rb) = (json(&p.join("report.json")), json(&b.join("report.json")));
    assert_eq!(rp["fits"], rb["fits"], "the preset is the cap");
    assert_eq!(rp["single_vs_multi"], rb["single_vs_multi"]);
    let no_draw_above_1 = rp["runs"]
        .as_array()
        .unwrap()
        .iter()
        .all(|x| x["multi"]["beta_gt_1_fraction"].as_f64() == Some(0.0));
    assert!(no_draw_above_1);
    let mut wrong = Vec::new();
    for preset in ["beta-cap-1", "beta-constant", "deep-capped"] {
        let dir = tmp.path().join(preset);
        ok(&saltation(&[
            "reproduce",
            "--quick",
            "--preset",
            preset,
            "--out",
            s(&dir),
        ]));
        let r = json(&dir.join("report.json"));
        let no_draw_above_1 = r["runs"]
            .as_array()
            .unwrap()
            .iter()
            .all(|x| x["multi"]["beta_gt_1_fraction"].as_f64() == Some(0.0));
        assert!(no_draw_above_1, "{preset}");
        let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
        let head = md.lines().nth(2).unwrap();
        if head.contains("lognormal, uncapped") {
            wrong.push(format!(
                "{preset}: header says \"β from the paper's lognormal, uncapped\""
            ));
        }
        if md.contains("large-β draws") {
            wrong.push(format!("{preset}: the discussion blames \"large-β draws\""));
        }
        if preset == "beta-cap-1" && r["beta_max"].is_null() {
            wrong.push(format!("{preset}: report.json beta_max = null"));
        }
    }
    assert!(
        wrong.is_empty(),
        "no collision drew β > 1 in any run, but: {wrong:#?}"
    );
}

/// Found: `reproduce --preset no-surface` (the reading "no water surface: a deep flow, the log
/// law above H, no reflection") writes in report.md "in 8 of 8 multi runs the largest hop
/// reaches the water surface (SH/D = H/D − 1.2), so the ratio measures the depth, not the
/// saltation". There is no surface in these runs: their largest hops are 14–20 D against the
/// 7.1 and 11.3 D where the surface would be (report.json `runs[].multi.sh_max`), i.e. they
/// went straight through it. The count is `sh_max ≥ 0.97 (H/D − 1.2)`, which an absent
/// surface cannot bound. Reference: the reading's own definition (docs/model.md §5.4,
/// `flow.surface = "absent"`) and report.json. Expected: no "reaches the water surface"
/// conclusion under a reading without a surface (or the count of hops at H/D − 1.2 exactly).
#[test]
fn reproduce_preset_no_surface_does_not_blame_the_surface() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ns");
    ok(&saltation(&[
        "reproduce",
        "--quick",
        "--preset",
        "no-surface",
        "--out",
        s(&out),
    ]));
    let r = json(&out.join("report.json"));
    assert_eq!(r["reading"], "no-surface");
    let above = r["runs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|x| {
            x["multi"]["sh_max"].as_f64().unwrap() > 0.05 / x["d"].as_f64().unwrap() - 1.2 + 1.0
        })
        .count();
    assert!(
        above >= 8,
        "the largest hops pass where the surface would be ({above} of 9 runs)"
    );
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let claim = md
        .split(". ")
        .find(|x| x.contains("reaches the water surface"))
        .map(str::to_string);
    assert!(
        claim.is_none(),
        "report.md under no-surface: {:?}",
        claim.unwrap()
    );
}

/// Found: README.md, "Speed and accuracy": "That reference agrees with rtol 1e-12 to
/// 7.8e-15, and with SciPy's DOP853 to 9.9e-15 on the landing time <!-- from
/// figures/accuracy/accuracy.md -->". The file it cites (committed, and regenerated by
/// `accuracy` and `accuracy --quick` in this trial, same value) says
/// `"hop_event_time_rtol12_vs_13": 1.0844372756620213e-14`; `bench-problem --problem hop
/// --integrator dopri5` at rtol 1e-12 and 1e-13 differ by 1.2e-14. Reference: the cited
/// file's own number (accuracy.json `reference_check`). Expected: the README quotes 1.1e-14.
/// (The SciPy figure, 9.99e-15, and every other number of that section checked against the
/// committed accuracy.md and work_precision.csv agree.)
#[test]
fn readme_quotes_the_accuracy_reference_check_it_cites() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let at = readme
        .find("agrees with rtol 1e-12 to ")
        .expect("the sentence is in README.md");
    let quoted: f64 = readme[at + "agrees with rtol 1e-12 to ".len()..]
        .split(|c: char| c == ',' || c.is_whitespace())
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("acc");
    ok(&saltation(&["accuracy", "--quick", "--out", s(&out)]));
    let measured = json(&out.join("accuracy.json"))["reference_check"]
        ["hop_event_time_rtol12_vs_13"]
        .as_f64()
        .unwrap();
    let committed = json(&root().join("figures/accuracy/accuracy.json"))["reference_check"]
        ["hop_event_time_rtol12_vs_13"]
        .as_f64()
        .unwrap();
    assert_eq!(measured, committed, "the check is deterministic");
    assert!(
        (quoted / measured - 1.0).abs() < 0.05,
        "README quotes {quoted:e}; accuracy.json says {measured:e}"
    );
}

/// Found: README.md, "Why our heights differ": "The multi/single SH ratio moves by at most
/// 0.050 over any factor's whole range (the relaunch rule) <!-- from
/// figures/sensitivity/report.md -->". The cited report (regenerated by `study sensitivity`
/// in this trial, byte-identical to the committed one) gives for the relaunch rule μ* =
/// 0.051 (0.05054 in sensitivity.csv), 95 % interval [0.038, 0.063], σ = 0.027 over 20
/// trajectories. μ* is the *mean* |elementary effect|, and an elementary effect of a two-level
/// factor is exactly the change of the ratio over its whole range at one design point; with
/// μ = 0.050 and σ = 0.027 some points moved the ratio by well over 0.05. So "at most 0.050"
/// is false twice: the mean is already above it, and the mean is not a maximum. Reference:
/// the cited file's own numbers. Expected: "by 0.05 on average (μ*)" or the largest effect.
#[test]
fn readme_sensitivity_bound_is_not_exceeded_by_the_cited_effects() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    // Fixed the same day: the README quotes the largest mean effect μ* as such, with its
    // interval and spread, and no bound on single effects.
    assert!(
        !readme.contains("ratio moves by at most "),
        "the old claim is gone"
    );
    let key = "its mean effect is μ* ≤ ";
    let at = readme.find(key).expect("the sentence is in README.md");
    let bound: f64 = readme[at + key.len()..]
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let csv = rows(&root().join("figures/sensitivity/sensitivity.csv"));
    let ratio: Vec<_> = csv
        .iter()
        .filter(|r| r["output"] == "SH mean multi/single")
        .collect();
    assert_eq!(ratio.len(), 8);
    let largest = ratio
        .iter()
        .map(|r| f(r, "mu_star"))
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        largest <= bound && bound - largest < 0.001,
        "README: μ* ≤ {bound}; sensitivity.csv's largest μ* of the ratio is {largest:.5}"
    );
}

/// Found: `reproduce --out DIR` interrupted with Ctrl-C (SIGINT) when DIR did not exist
/// prints "saltation: interrupted; the output directory was left as it was" and exits 130,
/// but DIR (and its missing parents) now exists, empty. Reference: the message itself, the
/// README's Python section ("`reproduce` then writes nothing") and `run`, `accuracy` and
/// `study`, which in the same situation leave DIR itself missing (`tests/output_set.rs`
/// checks it for `run`; all of them do create DIR's missing parents, where their staging
/// directory goes). Seen with the CLI and with `saltation.reproduce(out=...)` in Python
/// alike.
#[test]
fn an_interrupted_reproduce_leaves_a_missing_out_missing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("new/figures");
    let child = bin()
        .args(["reproduce", "--quick", "--seeds", "60", "--out", s(&out)])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(700));
    sigint(&child);
    let o = child.wait_with_output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("left as it was"), "{err}");
    assert!(
        !out.exists(),
        "{err}: but {} exists now (it did not before)",
        out.display()
    );
}

/// Found: `accuracy`'s second table ("The cheapest (setting, number of hops) for a *total*
/// error") picks its setting by raw wall time, without the README's tie rule ("times within
/// 15 % of the fastest ... counted as a tie and broken by the fewer RHS evaluations"), which
/// the first table of the same file applies. `auto` and `dopri5` give identical errors on
/// this scene (auto never switches), so the pick between them is timing noise: in this
/// trial's `accuracy --quick` and `accuracy` runs the table said "auto, rtol 1e-3" at 1 %
/// (auto 6.17 µs, 67.4 RHS per hop; dopri5 6.53 µs, 67.375 RHS: a tie by the rule), while the
/// committed `figures/accuracy/accuracy.md` says "dopri5, rtol 1e-3". Reference:
/// `work_precision.csv` of the same run, with the documented rule applied to the cost of each
/// (setting, hops) pair. Timing-dependent: the test runs `accuracy --quick` six times
/// and fails if any run's pick breaks the rule (in this trial 4 of 5 batches failed, at run 1 or 2).
#[test]
fn accuracy_total_error_table_applies_the_documented_tie_rule() {
    let tmp = tempfile::tempdir().unwrap();
    for attempt in 0..6 {
        let out = tmp.path().join(format!("acc{attempt}"));
        ok(&saltation(&["accuracy", "--quick", "--out", s(&out)]));
        let j = json(&out.join("accuracy.json"));
        let cv = j["sh_cv"].as_f64().unwrap();
        let csv = rows(&out.join("work_precision.csv"));
        let md = std::fs::read_to_string(out.join("accuracy.md")).unwrap();
        let table: Vec<&str> = md
            .lines()
            .skip_while(|l| !l.starts_with("| total error on mean SH/D"))
            .skip(2)
            .take_while(|l| l.starts_with('|'))
            .collect();
        assert_eq!(table.len(), 3, "{md}");
        for (line, target) in table.iter().zip([1e-2, 1e-3, 1e-4]) {
            let named = line.split('|').nth(2).unwrap().trim().to_string();
            // (label, cost, rhs per hop) of every scene setting that can reach the target.
            let cands: Vec<(String, f64, f64)> = csv
                .iter()
                .filter(|r| r["case"] == "scene" && f(r, "error") < target)
                .map(|r| {
                    let e = f(r, "error");
                    let n = (cv * cv / (target * target - e * e)).ceil().max(1.0);
                    let setting = f(r, "setting");
                    let label = match r["integrator"].as_str() {
                        "rk4" | "verlet" => format!("{}, dt {setting:.0e} s", r["integrator"]),
                        m => format!("{m}, rtol {setting:.0e}"),
                    };
                    (label, n * f(r, "seconds"), n * f(r, "rhs_evals"))
                })
                .collect();
            let fastest = cands.iter().map(|c| c.1).fold(f64::INFINITY, f64::min);
            let pick = cands
                .iter()
                .filter(|c| c.1 <= fastest * 1.15)
                .min_by(|a, b| a.2.total_cmp(&b.2).then(a.1.total_cmp(&b.1)))
                .unwrap();
            assert_eq!(
                named,
                pick.0,
                "run {attempt}, total error {target}: the table names `{named}`, the tie rule \
                 picks `{}` (candidates within 15 % of the cheapest: {:?})",
                pick.0,
                cands
                    .iter()
                    .filter(|c| c.1 <= fastest * 1.15)
                    .collect::<Vec<_>>()
            );
        }
    }
}

/// Found: `examples/notebook.py` (the README's notebook-style example) draws the hops that
/// are not counted with the legend "not counted (first two)". Reference: README.md ("a hop is
/// `counted` when `hop ≥ 3`") and the run itself: `saltation run scenes/C-3.toml` at seed 1
/// (the example's scene and seed) has hops 0, 1 and 2 not counted and hop 3 counted: the
/// first *three*. Expected: a legend that matches the rule.
#[test]
fn notebook_example_legend_names_the_uncounted_hops_right() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("c3");
    ok(&saltation(&[
        "run",
        s(&root().join("scenes/C-3.toml")),
        "--seed",
        "1",
        "--out",
        s(&out),
    ]));
    let hops = rows(&out.join("hops.csv"));
    let leading = hops.iter().take_while(|h| h["counted"] == "false").count();
    assert_eq!(leading, 3);
    let text = std::fs::read_to_string(root().join("examples/notebook.py")).unwrap();
    assert!(
        !text.contains("(first two)"),
        "examples/notebook.py labels the uncounted hops \"first two\"; the run has {leading} \
         leading uncounted hops (hop ≥ 3 is counted)"
    );
}

/// Found: `calibrate --resamples 1` (or 2) is accepted and prints its "95 %" bootstrap
/// intervals from one resample: `sigma_ln = 1.688 ± 0.084 [1.628, 1.628]`, an interval of zero
/// width that does not even contain the estimate (`--json`: `mu_ln -0.5251`, `mu_ln_ci
/// [-0.5267, -0.5267]`). Reference: `merge`, which refuses `--resamples` below 100 ("must be in
/// [100, 100000]"), and the meaning of a 95 % interval. Expected: a refusal naming
/// `--resamples` and its range (0 meaning "no intervals", as `--help` says), or at least no
/// interval that excludes its own estimate.
#[test]
fn calibrate_with_one_resample_prints_no_degenerate_interval() {
    let tmp = tempfile::tempdir().unwrap();
    let m = saltation(&["synth-collisions", "--n", "200", "--seed", "4"]);
    ok(&m);
    let csv = tmp.path().join("m.csv");
    std::fs::write(&csv, &m.stdout).unwrap();
    let o = saltation(&["calibrate", s(&csv), "--json", "--resamples", "1"]);
    if !o.status.success() {
        let err = refused(&o);
        assert!(err.contains("--resamples"), "{err}");
        return;
    }
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for k in ["mu_ln", "sigma_ln"] {
        let est = j["beta"][k].as_f64().unwrap();
        let ci = &j["beta"][format!("{k}_ci")];
        if let Some(ci) = ci.as_array() {
            let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
            assert!(
                lo <= est && est <= hi && hi > lo,
                "calibrate --resamples 1: {k} = {est} with its '95 %' interval [{lo}, {hi}]"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Every integrator in a many-grain scene with collisions
// ---------------------------------------------------------------------------------------------

/// Checks of one many-grain run against its own files: the summary's collision count against
/// `collisions.csv`, momentum conserved and `ke_before`/`ke_after` recomputed from the
/// velocities in each row, `energy_change` as the sum over the rows, every hop row's
/// `duration`, `sl`, `sv` and angles from its own take-off and impact columns, SH against the
/// grain's trajectory samples during the hop (no sample above SH beyond 1e-9 m), each grain's
/// hop `pair_collisions` at most its rows in `collisions.csv`, and with `overlap` the smallest
/// centre distance over all pairs at every sample time.
fn check_run(dir: &Path, d: f64, overlap: bool) -> (usize, f64) {
    let sum = json(&dir.join("summary.json"));
    let col = rows(&dir.join("collisions.csv"));
    assert_eq!(
        sum["collisions"]["count"].as_u64().unwrap() as usize,
        col.len()
    );
    let mut change = 0.0;
    let mut per_grain: HashMap<usize, usize> = HashMap::new();
    for c in &col {
        let (ma, mb) = (f(c, "m_a"), f(c, "m_b"));
        for comp in ["u", "w"] {
            let before =
                ma * f(c, &format!("{comp}a_before")) + mb * f(c, &format!("{comp}b_before"));
            let after = ma * f(c, &format!("{comp}a_after")) + mb * f(c, &format!("{comp}b_after"));
            assert!(
                (before - after).abs() <= 1e-12 * ma,
                "momentum {comp}: {before} -> {after}"
            );
        }
        let ke = |w: &str| {
            0.5 * ma * (f(c, &format!("ua_{w}")).powi(2) + f(c, &format!("wa_{w}")).powi(2))
                + 0.5 * mb * (f(c, &format!("ub_{w}")).powi(2) + f(c, &format!("wb_{w}")).powi(2))
        };
        assert!((ke("before") - f(c, "ke_before")).abs() <= 1e-12 * ke("before"));
        assert!((ke("after") - f(c, "ke_after")).abs() <= 1e-12 * ke("after"));
        change += f(c, "ke_after") - f(c, "ke_before");
        *per_grain.entry(c["a"].parse().unwrap()).or_default() += 1;
        *per_grain.entry(c["b"].parse().unwrap()).or_default() += 1;
    }
    let reported = sum["collisions"]["energy_change"].as_f64().unwrap();
    assert!(
        (change - reported).abs() <= 1e-12 + 1e-9 * reported.abs(),
        "{change} {reported}"
    );

    let hops = rows(&dir.join("hops.csv"));
    assert_eq!(
        sum["counters"]["hops"].as_u64().unwrap() as usize,
        hops.len()
    );
    let mut traj: BTreeMap<usize, Vec<(f64, f64, f64)>> = BTreeMap::new();
    for r in rows(&dir.join("trajectories.csv")) {
        traj.entry(r["particle"].parse().unwrap())
            .or_default()
            .push((f(&r, "t"), f(&r, "x"), f(&r, "z")));
    }
    let crest = 0.2 * d;
    let mut hop_pairs: HashMap<usize, usize> = HashMap::new();
    for h in &hops {
        let p: usize = h["particle"].parse().unwrap();
        let (t0, t1) = (f(h, "t_takeoff"), f(h, "t_impact"));
        assert!((f(h, "duration") - (t1 - t0)).abs() < 1e-12);
        assert!((f(h, "sl") - (f(h, "x_impact") - f(h, "x_takeoff"))).abs() < 1e-12);
        assert!((f(h, "sv") - f(h, "sl") / f(h, "duration")).abs() < 1e-9);
        let up = f(h, "w_takeoff").atan2(f(h, "u_takeoff")).to_degrees();
        assert!((f(h, "takeoff_angle_deg") - up).abs() < 1e-9);
        let top = traj[&p]
            .iter()
            .filter(|(t, _, _)| *t >= t0 && *t <= t1)
            .map(|&(_, _, z)| z - d / 2.0 - crest)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(
            top <= f(h, "sh") + 1e-9,
            "grain {p} hop {}: sample {top} above SH {}",
            h["hop"],
            h["sh"]
        );
        *hop_pairs.entry(p).or_default() += h["pair_collisions"].parse::<usize>().unwrap();
    }
    for (p, n) in &hop_pairs {
        assert!(
            *n <= per_grain.get(p).copied().unwrap_or(0),
            "grain {p}: {n} in hops"
        );
    }
    let mut min_gap = f64::INFINITY;
    if overlap {
        let mut at: BTreeMap<i64, Vec<(f64, f64)>> = BTreeMap::new();
        for v in traj.values() {
            for &(t, x, z) in v {
                at.entry((t * 1e6).round() as i64).or_default().push((x, z));
            }
        }
        for v in at.values() {
            for i in 0..v.len() {
                for j in i + 1..v.len() {
                    let g = (v[i].0 - v[j].0).hypot(v[i].1 - v[j].1) - d;
                    min_gap = min_gap.min(g);
                }
            }
        }
    }
    (col.len(), min_gap)
}

/// Every method (`integrator.method` = dopri5, dop853, rodas, auto, rk4, verlet) on a dozen
/// colliding grains (paper release, C-3, 2 s) with the geometric response (line of centres,
/// β = 0.9): each run consistent with itself (`check_run`) and no two grains overlapping at
/// any 1 ms sample beyond 1e-4 D (the README's bound for the dense 200-grain scene); the
/// smallest gap seen was +0.26 µm. The same with the paper response (random normal: pairs may
/// stay overlapping by design, docs/model.md §5.3, so no overlap check there). Held up: all
/// six give 14–15 (geometric) and 23 (paper, β ≤ 1) collisions, every count and energy
/// consistent with the files, and every geometric collision row an approaching pair whose
/// normal relative velocity along its `phi` comes out as −β times the one going in.
#[test]
fn every_integrator_in_a_colliding_dozen_is_consistent_with_its_own_files() {
    let tmp = tempfile::tempdir().unwrap();
    let d = 0.006;
    for (name, integ) in METHODS {
        for (kind, collision, overlap) in [
            (
                "geometric",
                "model = \"geometric\"\nbeta = \"constant\"\nbeta_constant = 0.9",
                true,
            ),
            ("paper", "model = \"paper\"\nbeta_max = 1.0", false),
        ] {
            let scene = write(
                tmp.path(),
                &format!("{name}-{kind}.toml"),
                &dozen(integ, collision),
            );
            let out = tmp.path().join(format!("{name}-{kind}"));
            ok(&saltation(&["run", s(&scene), "--out", s(&out)]));
            let (n, gap) = check_run(&out, d, overlap);
            assert!(n >= 10, "{name} {kind}: only {n} collisions");
            if overlap {
                assert!(
                    gap >= -1e-4 * d,
                    "{name} {kind}: grains overlap by {} m",
                    -gap
                );
                // The geometric response along the line of centres `phi`: the pair approached
                // before, and its normal relative velocity is −β times that after (Eq. 3).
                for c in rows(&out.join("collisions.csv")) {
                    let (nx, nz) = (f(&c, "phi").cos(), f(&c, "phi").sin());
                    let vn = |w: &str| {
                        (f(&c, &format!("ub_{w}")) - f(&c, &format!("ua_{w}"))) * nx
                            + (f(&c, &format!("wb_{w}")) - f(&c, &format!("wa_{w}"))) * nz
                    };
                    let (before, after) = (vn("before"), vn("after"));
                    assert!(
                        before < 0.0,
                        "{name}: a pair collided while separating: {c:?}"
                    );
                    assert!(
                        (after + f(&c, "beta") * before).abs() <= 1e-9 * before.abs(),
                        "{name}: {c:?}"
                    );
                }
            }
        }
    }
}

/// Fourteen grains of four sizes (3–8 mm) and three densities in a `list` release from a CSV
/// file (the sizes and densities per row), geometric response (β = 0.8), u* = 6 cm/s, 2 s,
/// sampled every 0.5 ms, under every method: at every sample time every pair's centre
/// distance is at least the sum of its radii (up to 1e-4 of the smaller diameter) and the
/// summary's collision count equals `collisions.csv`'s rows (75–104 collisions). The
/// smallest gap seen was +8.8 nm. Held up.
#[test]
fn grains_of_mixed_sizes_never_overlap_under_any_method() {
    let tmp = tempfile::tempdir().unwrap();
    let sizes = [0.003, 0.004, 0.006, 0.008];
    let dens = [1080.0, 1500.0, 2650.0];
    let mut csv = String::from("t,x,height,u,w,diameter,density\n");
    let mut diam = Vec::new();
    for i in 0..14usize {
        let d = sizes[(i * 7 + 3) % 4];
        diam.push(d);
        let h = if i % 2 == 0 { 0.5 } else { 2.5 };
        csv += &format!(
            "{},{},{h},,,{d},{}\n",
            0.05 * (i / 2) as f64,
            0.01 * (i % 2) as f64,
            dens[(i * 5) % 3]
        );
    }
    write(tmp.path(), "mixed.csv", &csv);
    for (name, integ) in METHODS {
        let text = format!(
            "seed = 9\nduration = 2.0\n[flow]\nshear_velocity = 0.06\ndepth = 0.05\nslope = 0.005\n\
             [grains]\ndiameter = 0.006\ndensity = 1080.0\n\
             [grains.release]\nschedule = \"list\"\nfile = \"mixed.csv\"\n\
             [collision]\nmodel = \"geometric\"\nbeta = \"constant\"\nbeta_constant = 0.8\n\
             [integrator]\n{integ}\n[output]\ntrajectories = true\ndt_out = 5e-4\n"
        );
        let scene = write(tmp.path(), &format!("{name}.toml"), &text);
        let out = tmp.path().join(name);
        ok(&saltation(&["run", s(&scene), "--out", s(&out)]));
        let n = rows(&out.join("collisions.csv")).len();
        assert_eq!(
            json(&out.join("summary.json"))["collisions"]["count"].as_u64(),
            Some(n as u64)
        );
        assert!(n >= 30, "{name}: {n} collisions");
        let mut at: BTreeMap<i64, Vec<(usize, f64, f64)>> = BTreeMap::new();
        for r in rows(&out.join("trajectories.csv")) {
            at.entry((f(&r, "t") * 1e6).round() as i64)
                .or_default()
                .push((r["particle"].parse().unwrap(), f(&r, "x"), f(&r, "z")));
        }
        for (t, v) in &at {
            for i in 0..v.len() {
                for j in i + 1..v.len() {
                    let (a, b) = (v[i], v[j]);
                    let sum = (diam[a.0] + diam[b.0]) / 2.0;
                    let gap = (a.1 - b.1).hypot(a.2 - b.2) - sum;
                    let tol = 1e-4 * diam[a.0].min(diam[b.0]);
                    assert!(
                        gap >= -tol,
                        "{name}: grains {} and {} overlap by {:e} m at t = {} s",
                        a.0,
                        b.0,
                        -gap,
                        *t as f64 * 1e-6
                    );
                }
            }
        }
    }
}

/// `RAYON_NUM_THREADS=1` and `=2` give the same bytes (every file, `summary.json` apart from
/// `wall_seconds`) for every method on the colliding dozen and for the paper's 30-grain scene
/// over 3 s with its uncapped β (130 collisions). Held up (README: "the same bytes whatever
/// the thread count").
#[test]
fn thread_count_changes_no_byte_for_any_method() {
    let tmp = tempfile::tempdir().unwrap();
    let mut scenes: Vec<(String, String)> = METHODS
        .iter()
        .map(|(n, i)| (n.to_string(), dozen(i, "model = \"paper\"\nbeta_max = 1.0")))
        .collect();
    scenes.push(("paper-multi".into(), paper_multi(3.0)));
    for (name, text) in scenes {
        let scene = write(tmp.path(), &format!("{name}.toml"), &text);
        let mut outs = Vec::new();
        for threads in ["1", "2"] {
            let out = tmp.path().join(format!("{name}-{threads}"));
            let o = bin()
                .args(["run", s(&scene), "--out", s(&out)])
                .env("RAYON_NUM_THREADS", threads)
                .output()
                .unwrap();
            ok(&o);
            outs.push(out);
        }
        for file in ["hops.csv", "collisions.csv", "trajectories.csv"] {
            let (a, b) = (outs[0].join(file), outs[1].join(file));
            if a.exists() || b.exists() {
                assert_eq!(
                    std::fs::read(&a).unwrap(),
                    std::fs::read(&b).unwrap(),
                    "{name} {file}"
                );
            }
        }
        assert_eq!(
            without_wall(json(&outs[0].join("summary.json"))),
            without_wall(json(&outs[1].join("summary.json"))),
            "{name}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// reproduce --quick and accuracy
// ---------------------------------------------------------------------------------------------

/// `reproduce --quick` twice with the same seed: the six files the README names appear, the
/// four PNGs are byte-identical and report.json is identical apart from `wall_seconds`. Then
/// the report against its own rows, independently: every power-law fit (`fits`,
/// `fits_single`: sh_mean, sh_p95, sh_max, sv_mean) refitted by least squares of logs from
/// `runs[]`'s matrix conditions (D*, T*, the condition's statistic) agrees to 1e-9, and so do
/// its standard errors (residual variance RSS/(n − 3), a by the delta method) and R; each
/// multi/single ratio's mean, min and max over the matrix agree; the published-regression
/// RMS of Eq. 15 against the multi mean SH/D agrees, and so do all four RMS columns of van
/// Rijn (1984) and Sklar & Dietrich (2004) recomputed from their equations as printed; the
/// summary line's fit and ratio are the report's. Held up.
#[test]
fn reproduce_quick_is_repeatable_and_its_fits_refit_from_its_own_rows() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let oa = saltation(&["reproduce", "--quick", "--out", s(&a)]);
    ok(&oa);
    ok(&saltation(&["reproduce", "--quick", "--out", s(&b)]));
    for f in ["fig11.png", "fig12.png", "fig13.png", "fig_published.png"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f}"
        );
    }
    assert!(a.join("report.md").is_file());
    let r = json(&a.join("report.json"));
    assert_eq!(
        without_wall(r.clone()),
        without_wall(json(&b.join("report.json")))
    );

    let runs = r["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 9, "the quick matrix: 8 conditions and C-3");
    let matrix: Vec<&serde_json::Value> = runs.iter().filter(|x| x["in_matrix"] == true).collect();
    assert_eq!(matrix.len(), 8);
    for (side, fits) in [("multi", "fits"), ("single", "fits_single")] {
        for stat in ["sh_mean", "sh_p95", "sh_max", "sv_mean"] {
            let pts: Vec<(f64, f64, f64)> = matrix
                .iter()
                .map(|x| {
                    (
                        x["d_star"].as_f64().unwrap(),
                        x["t_star"].as_f64().unwrap(),
                        x[side][stat].as_f64().unwrap(),
                    )
                })
                .collect();
            let (fa, fb, fc) = power_fit(&pts);
            let fit = &r[fits][stat];
            for (k, v) in [("a", fa), ("b", fb), ("c", fc)] {
                let got = fit[k].as_f64().unwrap();
                assert!(
                    (got - v).abs() <= 1e-9 * (1.0 + v.abs()),
                    "{fits}.{stat}.{k}: {got} vs {v}"
                );
            }
            assert_eq!(fit["n"].as_u64(), Some(8));
            let (sa, sb, sc, rr) = power_fit_errors(&pts);
            for (k, v) in [("se_a", sa), ("se_b", sb), ("se_c", sc), ("r", rr)] {
                let got = fit[k].as_f64().unwrap();
                assert!(
                    (got - v).abs() <= 1e-8 * (1.0 + v.abs()),
                    "{fits}.{stat}.{k}: {got} vs {v}"
                );
            }
        }
        let _ = side;
    }
    for stat in ["sh_mean", "sh_p95", "sh_max", "sv_mean"] {
        let ratios: Vec<f64> = matrix
            .iter()
            .map(|x| x["multi"][stat].as_f64().unwrap() / x["single"][stat].as_f64().unwrap())
            .collect();
        let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
        let sv = &r["single_vs_multi"][stat];
        assert!(
            (sv["mean"].as_f64().unwrap() - mean).abs() < 1e-12,
            "{stat}"
        );
        let min = ratios.iter().copied().fold(f64::INFINITY, f64::min);
        let max = ratios.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert!((sv["min"].as_f64().unwrap() - min).abs() < 1e-12, "{stat}");
        assert!((sv["max"].as_f64().unwrap() - max).abs() < 1e-12, "{stat}");
        let ci = &sv["ci"];
        assert!(ci["lo"].as_f64().unwrap() <= mean && mean <= ci["hi"].as_f64().unwrap());
    }
    // Eq. 15 against the multi mean SH/D (the published table's first row).
    let (pa, pb, pc) = (1.112f64, 0.325f64, 0.511f64);
    let rms = (matrix
        .iter()
        .map(|x| {
            let (d, t) = (x["d_star"].as_f64().unwrap(), x["t_star"].as_f64().unwrap());
            (x["multi"]["sh_mean"].as_f64().unwrap() / (pa * d.powf(pb) * t.powf(pc)))
                .ln()
                .powi(2)
        })
        .sum::<f64>()
        / 8.0)
        .sqrt();
    let lee = r["published"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["regression"] == "lee_you_lin_2002")
        .unwrap();
    assert!((lee["sh_multi"].as_f64().unwrap() - rms).abs() < 1e-12);
    // van Rijn (1984), δ_b/D = 0.3 D*^0.7 T^0.5, u_b = 1.5 T^0.6 √((s−1)gD), and Sklar &
    // Dietrich (2004), H_s/D = 1.44 T^0.5, U_s = 1.56 T^0.56 √((s−1)gD), written out here from
    // the papers, against the published table's four columns.
    type Law = fn(&serde_json::Value) -> (f64, f64);
    let num = |x: &serde_json::Value, k: &str| x[k].as_f64().unwrap();
    let laws: [(&str, Law); 2] = [
        ("van_rijn_1984", |x| {
            let (ds, t) = (x["d_star"].as_f64().unwrap(), x["t_star"].as_f64().unwrap());
            let scale = ((x["s"].as_f64().unwrap() - 1.0) * 9.81 * x["d"].as_f64().unwrap()).sqrt();
            (
                0.3 * ds.powf(0.7) * t.sqrt(),
                1.5 * t.powf(0.6) * scale / x["u_star"].as_f64().unwrap(),
            )
        }),
        ("sklar_dietrich_2004", |x| {
            let t = x["t_star"].as_f64().unwrap();
            let scale = ((x["s"].as_f64().unwrap() - 1.0) * 9.81 * x["d"].as_f64().unwrap()).sqrt();
            (
                1.44 * t.sqrt(),
                1.56 * t.powf(0.56) * scale / x["u_star"].as_f64().unwrap(),
            )
        }),
    ];
    for (key, law) in laws {
        let row = r["published"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["regression"] == key)
            .unwrap();
        for side in ["multi", "single"] {
            for (i, stat, col) in [(0, "sh_mean", "sh"), (1, "sv_mean", "sv")] {
                let rms = (matrix
                    .iter()
                    .map(|x| {
                        let pred = if i == 0 { law(x).0 } else { law(x).1 };
                        (num(&x[side], stat) / pred).ln().powi(2)
                    })
                    .sum::<f64>()
                    / matrix.len() as f64)
                    .sqrt();
                let got = row[format!("{col}_{side}")].as_f64().unwrap();
                assert!(
                    (got - rms).abs() < 1e-9,
                    "{key} {col}_{side}: {got} vs {rms}"
                );
            }
        }
    }
    let line = stderr(&oa);
    let fit = &r["fits"]["sh_mean"];
    let expect = format!(
        "SH/D mean fit a = {:.3}, b = {:.3}, c = {:.3}",
        fit["a"].as_f64().unwrap(),
        fit["b"].as_f64().unwrap(),
        fit["c"].as_f64().unwrap()
    );
    assert!(
        line.contains("9 conditions in ") && line.contains(&expect),
        "{line}"
    );
}

/// `reproduce --out` that is a file, or lies under a file, is refused at once (status 1, one
/// line, no panic), before any run; a folder holding other files keeps them (the README: "replaces
/// only its own six files"). `accuracy`, `study readings` and `study sensitivity` likewise
/// refuse a file and a path under a file, and refuse a folder holding other files naming one.
/// Held up.
#[test]
fn bad_out_directories_are_refused_before_any_run() {
    let tmp = tempfile::tempdir().unwrap();
    let file = write(tmp.path(), "afile", "x");
    let under = file.join("sub");
    let other = tmp.path().join("other");
    std::fs::create_dir(&other).unwrap();
    write(&other, "notes.txt", "mine");
    let cmds: [&[&str]; 4] = [
        &["reproduce", "--quick"],
        &["accuracy", "--quick"],
        &[
            "study",
            "readings",
            "--quick",
            "--readings",
            "default",
            "--seeds",
            "4",
        ],
        &[
            "study",
            "sensitivity",
            "--quick",
            "--trajectories",
            "2",
            "--seeds",
            "1",
        ],
    ];
    for cmd in cmds {
        for (out, says) in [(&file, "is not a directory"), (&under, "Not a directory")] {
            let start = Instant::now();
            let o = bin().args(cmd).args(["--out", s(out)]).output().unwrap();
            let err = refused(&o);
            assert!(err.contains(says), "{cmd:?}: {err}");
            assert!(
                start.elapsed() < Duration::from_secs(2),
                "{cmd:?}: refused only after running"
            );
        }
        if cmd[0] != "reproduce" {
            let o = bin().args(cmd).args(["--out", s(&other)]).output().unwrap();
            let err = refused(&o);
            assert!(
                err.contains("notes.txt") && err.contains("refusing"),
                "{cmd:?}: {err}"
            );
        }
    }
    ok(&saltation(&["reproduce", "--quick", "--out", s(&other)]));
    assert_eq!(
        std::fs::read_to_string(other.join("notes.txt")).unwrap(),
        "mine"
    );
    assert!(other.join("report.json").is_file());
}

/// `accuracy --quick`: the four files its `--help` names appear; `sampling_error` is
/// `sh_cv/√scene_hops`; every hop count of the total-error table is `⌈cv²/(t² − e²)⌉` for the
/// error e of the setting it names (from `work_precision.csv`), and its cost that count times
/// the setting's time per hop; the first table's rows have an error at most their target and
/// are the settings the documented tie rule picks from the CSV (15 % of the fastest, then the
/// fewest RHS evaluations).
/// Held up (apart from which of two tied settings the second table names, above).
#[test]
fn accuracy_quick_tables_follow_from_its_csv() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("acc");
    ok(&saltation(&["accuracy", "--quick", "--out", s(&out)]));
    for f in [
        "work_precision.png",
        "work_precision.csv",
        "accuracy.md",
        "accuracy.json",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let j = json(&out.join("accuracy.json"));
    let cv = j["sh_cv"].as_f64().unwrap();
    let hops = j["scene_hops"].as_f64().unwrap();
    assert!((j["sampling_error"].as_f64().unwrap() - cv / hops.sqrt()).abs() < 1e-15);
    let csv = rows(&out.join("work_precision.csv"));
    let md = std::fs::read_to_string(out.join("accuracy.md")).unwrap();
    let find = |label: &str| -> &HashMap<String, String> {
        let (m, rest) = label.split_once(", ").unwrap();
        let setting: f64 = rest
            .trim_start_matches("rtol ")
            .trim_start_matches("dt ")
            .trim_end_matches(" s")
            .parse()
            .unwrap();
        csv.iter()
            .find(|r| {
                r["case"] == "scene"
                    && r["integrator"] == m
                    && (f(r, "setting") / setting - 1.0).abs() < 1e-9
            })
            .unwrap_or_else(|| panic!("{label} not in work_precision.csv"))
    };
    let first: Vec<&str> = md
        .lines()
        .skip_while(|l| !l.starts_with("| target error on mean SH/D"))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .collect();
    assert_eq!(first.len(), 3);
    for (line, t) in first.iter().zip([1e-2, 1e-3, 1e-4]) {
        let row = find(line.split('|').nth(2).unwrap().trim());
        assert!(f(row, "error") <= t, "{line}");
        // The documented rule, from the CSV's own numbers: among the scene settings reaching
        // the target, those within 15 % of the fastest time per hop tie, and the fewest RHS
        // evaluations per hop win.
        let reach: Vec<&HashMap<String, String>> = csv
            .iter()
            .filter(|r| r["case"] == "scene" && f(r, "error") <= t)
            .collect();
        let fastest = reach
            .iter()
            .map(|r| f(r, "seconds"))
            .fold(f64::INFINITY, f64::min);
        let pick = reach
            .iter()
            .filter(|r| f(r, "seconds") <= fastest * 1.15)
            .min_by(|a, b| {
                f(a, "rhs_evals")
                    .total_cmp(&f(b, "rhs_evals"))
                    .then(f(a, "seconds").total_cmp(&f(b, "seconds")))
            })
            .unwrap();
        assert!(std::ptr::eq(*pick, row), "{line}: the rule picks {pick:?}");
    }
    let second: Vec<&str> = md
        .lines()
        .skip_while(|l| !l.starts_with("| total error on mean SH/D"))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .collect();
    assert_eq!(second.len(), 3);
    for (line, t) in second.iter().zip([1e-2, 1e-3, 1e-4]) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let row = find(cells[2]);
        let e = f(row, "error");
        let n = (cv * cv / (t * t - e * e)).ceil();
        assert_eq!(cells[3].parse::<f64>().unwrap(), n, "{line}");
        let cost: f64 = cells[4].split_whitespace().next().unwrap().parse().unwrap();
        assert!(
            (cost - n * f(row, "seconds")).abs() <= 0.0005 + 1e-3 * cost,
            "{line}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// study and bench-problem at their limits
// ---------------------------------------------------------------------------------------------

/// Impossible options of `study readings`, `study sensitivity`, `reproduce` and
/// `bench-problem`: each is refused with status 1 in one line naming the option, its value
/// and the allowed range, with no panic (clap's own usage errors, status 2, for values that
/// do not parse). Held up for every case tried.
#[test]
fn impossible_study_and_bench_options_name_the_option_the_value_and_the_range() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["study", "readings", "--quick", "--seeds", "3"],
            "--seeds = 3: must be in [4, 1000]",
        ),
        (
            &[
                "study",
                "readings",
                "--quick",
                "--readings",
                "default,default",
            ],
            "names default twice",
        ),
        (
            &["study", "readings", "--seed", "18446744073709551615"],
            "--seed must be at most 18446744073709551608",
        ),
        (
            &["study", "sensitivity", "--trajectories", "1"],
            "--trajectories = 1: must be in [2, 1000]",
        ),
        (
            &["study", "sensitivity", "--seeds", "0"],
            "--seeds = 0: must be in [1, 100]",
        ),
        (
            &["study", "sensitivity", "--beta-max", "nan"],
            "--beta-max = NaN: must be in [1e-6, 1e6]",
        ),
        (
            &["study", "sensitivity", "--beta-max", "0"],
            "--beta-max = 0: must be in [1e-6, 1e6]",
        ),
        (
            &["reproduce", "--quick", "--seeds", "0"],
            "--seeds = 0: must be in [1, 1000]",
        ),
        (
            &[
                "reproduce",
                "--quick",
                "--seed",
                "18446744073709551614",
                "--seeds",
                "4",
            ],
            "--seed must be at most 18446744073709551612",
        ),
        (
            &[
                "bench-problem",
                "--problem",
                "hop",
                "--integrator",
                "rk4",
                "--dt",
                "1",
            ],
            "--dt = 1: must be in [1e-7, 0.1]",
        ),
        (
            &[
                "bench-problem",
                "--problem",
                "hop",
                "--integrator",
                "verlet",
                "--dt",
                "nan",
            ],
            "--dt = NaN: must be a finite number > 0",
        ),
        (
            &[
                "bench-problem",
                "--problem",
                "hop",
                "--integrator",
                "dopri5",
                "--rtol",
                "1e-20",
            ],
            "--rtol = 1e-20: must be in [1e-14, 0.1]",
        ),
        (
            &[
                "bench-problem",
                "--problem",
                "hop",
                "--integrator",
                "auto",
                "--atol",
                "1e-300",
            ],
            "--atol = 1e-300: must be in [1e-100, 1]",
        ),
        (
            &[
                "bench-problem",
                "--problem",
                "hop",
                "--integrator",
                "dop853",
                "--repeat",
                "0",
            ],
            "--repeat = 0: must be in [1, 100000000]",
        ),
        (
            &[
                "bench-problem",
                "--problem",
                "hop",
                "--integrator",
                "rk4",
                "--rtol",
                "1e-6",
            ],
            "rk4 has a fixed step: give --dt",
        ),
        (
            &[
                "bench-problem",
                "--problem",
                "flight",
                "--integrator",
                "rodas",
                "--dt",
                "1e-4",
            ],
            "rodas takes --rtol/--atol",
        ),
    ];
    for (args, says) in cases {
        let o = saltation(args);
        let err = refused(&o);
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!err.contains("RUST_BACKTRACE"), "{err}");
    }
    // A value clap refuses is one line naming the flag and what is allowed, exit 1, like the
    // others (since 18 Dec, trial 13); a usage error (flags that conflict, a value clap does
    // not take for a value) keeps clap's message and exit 2.
    for (args, says) in [
        (
            &["study", "readings", "--readings", "nope"][..],
            "--readings = nope: must be one of default, ",
        ),
        (
            &["reproduce", "--seed", "-1"],
            "--seed = -1: must be a whole number in [0, 2^64)",
        ),
    ] {
        let err = refused(&saltation(args));
        assert!(err.contains(says), "{args:?}: {err}");
    }
    for args in [
        &["study", "readings", "--all", "--readings", "default"][..],
        &["reproduce", "--beta-max", "-inf"],
    ] {
        let o = saltation(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"));
    }
}

/// `bench-problem` at the ends of its ranges still answers sensibly: RK4 and Verlet at the
/// largest step (0.1 s, the hop lasts 0.46 s) land exactly on the bed (`state[1]` = Δ + D/2 =
/// 4.2 mm) within 0.05 s of the reference landing time; at the smallest step (1e-7 s) both
/// are within 1e-13 of it; DOP853 and Rodas at rtol 1e-14 within 1e-12. Reference:
/// `tests/common::reference` (SciPy DOP853 at rtol 1e-13). Held up.
#[test]
fn bench_problem_at_the_ends_of_its_ranges() {
    use common::reference::HOP_EVENT_TIME as T;
    let run = |args: &[&str]| -> serde_json::Value {
        let mut all = vec!["bench-problem", "--problem", "hop"];
        all.extend_from_slice(args);
        let o = saltation(&all);
        ok(&o);
        serde_json::from_slice(&o.stdout).unwrap()
    };
    for (args, tol) in [
        (&["--integrator", "rk4", "--dt", "0.1"][..], 0.05),
        (&["--integrator", "verlet", "--dt", "0.1"], 0.05),
        (&["--integrator", "rk4", "--dt", "1e-7"], 1e-13),
        (&["--integrator", "verlet", "--dt", "1e-7"], 1e-13),
        (&["--integrator", "dop853", "--rtol", "1e-14"], 1e-12),
        (&["--integrator", "rodas", "--rtol", "1e-14"], 1e-12),
    ] {
        let j = run(args);
        let t = j["event_time"].as_f64().unwrap();
        assert!((t - T).abs() <= tol * T, "{args:?}: {t}");
        let z = j["state"][1].as_f64().unwrap();
        assert!((z - 0.0042).abs() < 1e-12, "{args:?}: lands at z = {z}");
    }
}

// ---------------------------------------------------------------------------------------------
// README claims
// ---------------------------------------------------------------------------------------------

/// README claims checked against the program (each held up):
/// 1. "At rtol 1e-12 it [Dopri5] is within 3e-14 (relative) on the landing time and the apex,
///    and within 5e-14 on the flight's state (4.2e-14 on its `w`)" (against
///    `tests/common::reference`);
/// 2. "`auto` is Dopri5 on these problems (never switches; two RHS evaluations more)";
/// 3. `bench-problem`'s default rtol 1e-6 and atol rtol·1e-3, and "landing time to 2.3e-9 and
///    apex to 2.1e-8 with 128 RHS evaluations" at the default;
/// 4. `--repeat N` adds `seconds_per_solve`.
#[test]
fn readme_bench_problem_claims() {
    use common::reference as r;
    let run = |args: &[&str]| -> serde_json::Value {
        let o = saltation(&[&["bench-problem", "--json"][..], args].concat());
        ok(&o);
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    let hop = run(&[
        "--problem",
        "hop",
        "--integrator",
        "dopri5",
        "--rtol",
        "1e-12",
    ]);
    assert!(rel(hop["event_time"].as_f64().unwrap(), r::HOP_EVENT_TIME) < 3e-14);
    assert!(rel(hop["apex_z"].as_f64().unwrap(), r::HOP_APEX_Z) < 3e-14);
    let flight = run(&[
        "--problem",
        "flight",
        "--integrator",
        "dopri5",
        "--rtol",
        "1e-12",
    ]);
    for (i, want) in r::FLIGHT_STATE.iter().enumerate() {
        let got = flight["state"][i].as_f64().unwrap();
        assert!(
            rel(got, *want) < 5e-14,
            "flight state[{i}]: {got} vs {want}"
        );
    }
    for p in ["hop", "flight"] {
        let d = run(&["--problem", p, "--integrator", "dopri5", "--rtol", "1e-12"]);
        let a = run(&["--problem", p, "--integrator", "auto", "--rtol", "1e-12"]);
        assert_eq!(d["state"], a["state"], "{p}");
        assert_eq!(
            a["rhs_evals"].as_u64().unwrap(),
            d["rhs_evals"].as_u64().unwrap() + 2,
            "{p}"
        );
    }
    let def = run(&["--problem", "hop", "--integrator", "dopri5"]);
    assert_eq!(def["rtol"].as_f64(), Some(1e-6));
    assert_eq!(def["atol"].as_f64(), Some(1e-9));
    assert_eq!(def["rhs_evals"].as_u64(), Some(128));
    let et = rel(def["event_time"].as_f64().unwrap(), r::HOP_EVENT_TIME);
    let ap = rel(def["apex_z"].as_f64().unwrap(), r::HOP_APEX_Z);
    assert!((2.25e-9..2.35e-9).contains(&et), "{et}");
    assert!((2.05e-8..2.15e-8).contains(&ap), "{ap}");
    let rep = run(&[
        "--problem",
        "flight",
        "--integrator",
        "rk4",
        "--dt",
        "1e-4",
        "--repeat",
        "3",
    ]);
    assert!(rep["seconds_per_solve"].as_f64().unwrap() > 0.0);
}

/// README claims about `run` checked (each held up):
/// 5. "10 s of one grain of C-3 is 23 hops (`saltation run scenes/C-3.toml` prints them)";
/// 6. "Files get the usual permissions (0644 under umask 022)" (the test's own umask is
///    whatever the harness has; checked only when it is 022);
/// 7. "a `--seed` override is written into it [summary.json]": `seed` and `scene.seed`;
/// 8. "`per_grain_second` is `2 · count / Σ lifetimes`": 12 grains of 2 s each, released
///    within the first 0.3 s, none at rest: 2 · count / 24;
/// 9. `numbers --flume-width 0.30 --depth 0.05 --slope 0.005`: "u* = sqrt(g R_h S0), R_h = B
///    H/(B + 2H)" (the template's words), against the formula;
/// 10. "`DIR` ... the working directory (or one holding it), is refused".
#[test]
fn readme_run_claims() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("c3");
    let o = saltation(&[
        "run",
        s(&root().join("scenes/C-3.toml")),
        "--seed",
        "7",
        "--out",
        s(&out),
    ]);
    ok(&o);
    let o1 = saltation(&[
        "run",
        s(&root().join("scenes/C-3.toml")),
        "--out",
        s(&tmp.path().join("c3-1")),
    ]);
    ok(&o1);
    assert!(stderr(&o1).contains("1 grain, 23 hops"), "{}", stderr(&o1));
    let sum = json(&out.join("summary.json"));
    assert_eq!(sum["seed"].as_u64(), Some(7));
    assert_eq!(sum["scene"]["seed"].as_u64(), Some(7));
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let umask = Command::new("sh").args(["-c", "umask"]).output().unwrap();
        if String::from_utf8_lossy(&umask.stdout).trim() == "0022" {
            for f in ["summary.json", "hops.csv"] {
                let mode = std::fs::metadata(out.join(f)).unwrap().permissions().mode() & 0o777;
                assert_eq!(mode, 0o644, "{f}");
            }
        }
    }
    let scene = write(
        tmp.path(),
        "dozen.toml",
        &dozen(METHODS[0].1, "model = \"paper\"\nbeta_max = 1.0"),
    );
    let d = tmp.path().join("dozen");
    ok(&saltation(&["run", s(&scene), "--out", s(&d)]));
    let c = &json(&d.join("summary.json"))["collisions"];
    assert_eq!(
        json(&d.join("summary.json"))["counters"]["grains_resting"].as_u64(),
        Some(0)
    );
    let want = 2.0 * c["count"].as_f64().unwrap() / 24.0;
    assert!((c["per_grain_second"].as_f64().unwrap() - want).abs() < 1e-12);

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
    let nj: serde_json::Value = serde_json::from_slice(&n.stdout).unwrap();
    let rh = 0.30 * 0.05 / (0.30 + 2.0 * 0.05);
    let us = (9.81 * rh * 0.005f64).sqrt();
    assert!((nj["shear_velocity"].as_f64().unwrap() - us).abs() < 1e-12);

    let sub = tmp.path().join("cwd/sub");
    std::fs::create_dir_all(&sub).unwrap();
    for o in [".", "..", "./"] {
        let r = bin()
            .args(["run", s(&root().join("scenes/C-3.toml")), "--out", o])
            .current_dir(&sub)
            .output()
            .unwrap();
        let err = refused(&r);
        assert!(
            err.contains("is the working directory or contains it"),
            "{err}"
        );
    }
    assert_eq!(std::fs::read_dir(&sub).unwrap().count(), 0);
}

/// README claims about the reproduction, checked against the committed `figures/report.json`
/// (this trial's `reproduce --out /tmp/...` at the default seeds gave a report.json identical to
/// it apart from `wall_seconds`, and the same report.md apart from the readings section it
/// quotes only when `readings/` is present), and the sweep example's run count (each held up):
/// 11. "Eq. 15 is 2.18–2.53 × our *single-particle* 95th percentile of SH at the Table 1 runs
///     C-1…C-6, each with a 95 % interval narrower than ±0.02, and Eq. 16 is 0.82–1.03 × our
///     single-particle mean SV";
/// 12. "26 of the 180 multi-particle runs launch a grain past 10 m/s, and 5 more are refused
///     because a batch would be released onto a grain still near the inlet", "no condition
///     loses more than four of its six seeds";
/// 13. "Grain–grain collisions change the mean saltation height by only 1.10 × [1.08, 1.11]
///     (0.97–1.40 over the conditions)" and "The largest hop is 5.0 × higher";
/// 14. `sweep scenes/sweeps/t-star.toml`: "2 sizes × 3 T* × 4 seeds = 24 runs".
#[test]
fn readme_reproduction_claims_against_the_committed_report() {
    let r = json(&root().join("figures/report.json"));
    let t1 = r["lead"]["table1"].as_array().unwrap();
    assert_eq!(t1.len(), 6);
    let r2 = |x: f64| (x * 100.0).round() / 100.0;
    let p95: Vec<f64> = t1
        .iter()
        .map(|t| t["eq15_over_single_p95"].as_f64().unwrap())
        .collect();
    let sv: Vec<f64> = t1
        .iter()
        .map(|t| t["eq16_over_single_sv"].as_f64().unwrap())
        .collect();
    let lo = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    assert_eq!((r2(lo(&p95)), r2(hi(&p95))), (2.18, 2.53));
    assert_eq!((r2(lo(&sv)), r2(hi(&sv))), (0.82, 1.03));
    for t in t1 {
        let ci = &t["eq15_over_single_p95_ci"];
        let half = (ci["hi"].as_f64().unwrap() - ci["lo"].as_f64().unwrap()) / 2.0;
        assert!(half < 0.02, "{}: ±{half}", t["label"]);
    }
    let fails: Vec<String> = r["runs"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|x| {
            x["failures"]
                .as_array()
                .unwrap()
                .iter()
                .map(|f| f.as_str().unwrap().to_string())
        })
        .collect();
    assert_eq!(fails.len(), 31);
    assert_eq!(
        fails
            .iter()
            .filter(|f| f.contains(" reached ") && f.contains("m/s"))
            .count(),
        26
    );
    assert!(fails.iter().all(|f| f.starts_with("multi")));
    let lost = r["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| 6 - x["seeds_ok"][0].as_u64().unwrap())
        .max()
        .unwrap();
    assert_eq!(lost, 4);
    let sh = &r["single_vs_multi"]["sh_mean"];
    assert_eq!(r2(sh["mean"].as_f64().unwrap()), 1.10);
    assert_eq!(r2(sh["ci"]["lo"].as_f64().unwrap()), 1.08);
    assert_eq!(r2(sh["ci"]["hi"].as_f64().unwrap()), 1.11);
    assert_eq!(
        (
            r2(sh["min"].as_f64().unwrap()),
            r2(sh["max"].as_f64().unwrap())
        ),
        (0.97, 1.40)
    );
    assert_eq!(
        (r["single_vs_multi"]["sh_max"]["mean"].as_f64().unwrap() * 10.0).round() / 10.0,
        5.0
    );

    let o = saltation(&[
        "sweep",
        s(&root().join("scenes/sweeps/t-star.toml")),
        "--check",
    ]);
    ok(&o);
    assert!(String::from_utf8_lossy(&o.stdout).contains("ok: 6 points × 4 seeds = 24 runs"));
}
