//! Trial 12 (18 Dec): a new user's trial of the behaviours changed after trial 10/11:
//! `reproduce --quick --preset NAME` (every preset, and `--beta-max` with each), the Table 1
//! "collisions per seed" column, the total-error pick of `accuracy --quick`, `calibrate
//! --resamples` (CLI and Python), an interrupted `reproduce --out`, geometric grain–grain
//! collisions of very light fine grains (10–100 µm, s = 1.01–1.10, slow flows, β = 1 and the
//! lognormal, equal and mixed sizes), and the three scene refusals (world memory, trajectory
//! samples, release height). Each test says what was done, what was expected and from which
//! independent reference, and what was seen. One finding: with any β < 1 (constant 0.9, 0.5,
//! 0.1, the lognormal capped at 1) and with the paper's uncapped lognormal, the geometric
//! response still lets light fine grains pass through each other (a burst of 7–108
//! collisions ending at picometre-per-second separation speeds, then the pair stays excluded
//! and interpenetrates by 0.19–1.14 D); trial 11's fix holds only for β = 1 (and β = 2). The
//! tests of it were `#[ignore]`d; fixed the same evening (under the geometric response an
//! excluded pair still in contact that turns to closing collides again, docs/model.md §5.2),
//! and they now assert the fixed behaviour. The two minor findings (a failed `run` and an interrupted `accuracy` / `study` left
//! the missing parents of `--out` they created, which `reproduce` no longer did; a Python
//! message named the CLI flag and the wrong range) were fixed the same day and their tests
//! assert the fixed behaviour. The others held up.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

mod common;
use common::cli::{
    bin, f, json, ok, peak_rss, refused, rows, run_threads, s, saltation, sigint, stderr, write,
    Row,
};

const PRESETS: [&str; 12] = [
    "default",
    "angle-density",
    "angle-uniform",
    "fixed-step",
    "fixed-step-no-exclusion",
    "beta-cap-1",
    "beta-constant",
    "release-at-rest",
    "no-surface",
    "explicit-capped",
    "density-capped",
    "deep-capped",
];

/// The presets whose collision keys set β (docs/model.md §5.4, and each report's "Reading"
/// line): a cap at 1, or the constant median.
const SETS_BETA: [&str; 5] = [
    "beta-cap-1",
    "beta-constant",
    "explicit-capped",
    "density-capped",
    "deep-capped",
];

fn reproduce_quick(dir: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["reproduce", "--quick", "--out", s(dir)];
    args.extend_from_slice(extra);
    saltation(&args)
}

// ---------------------------------------------------------------------------------------------
// Finding: light fine grains pass through each other under the lognormal β
// ---------------------------------------------------------------------------------------------

/// Writes a geometric-collision scene of listed grains `(x, height in D, diameter, density)`,
/// all released at t = 0, sampled every 10 µs for 20 ms.
fn light_scene(
    dir: &Path,
    name: &str,
    grains: &[(&str, &str, &str, &str)],
    ustar: f64,
    beta1: bool,
) -> PathBuf {
    let mut csv = String::from("t,x,height,u,w,diameter,density\n");
    for (x, h, d, rho) in grains {
        csv += &format!("0,{x},{h},,,{d},{rho}\n");
    }
    write(dir, &format!("{name}.csv"), &csv);
    let beta = if beta1 {
        "beta = \"constant\"\nbeta_constant = 1.0\n"
    } else {
        ""
    };
    write(
        dir,
        &format!("{name}.toml"),
        &format!(
            "seed = 3\nduration = 0.02\n[flow]\nshear_velocity = {ustar:?}\n\
             [grains]\ndiameter = 3e-5\ndensity = 1050.0\n\
             [grains.release]\nschedule = \"list\"\nfile = \"{name}.csv\"\n\
             [collision]\nmodel = \"geometric\"\n{beta}\
             [output]\ntrajectories = true\ndt_out = 1e-5\n"
        ),
    )
}

/// The deepest overlap, over every pair at every common sample time, in units of the pair's
/// smaller diameter (negative: apart), with (t, a, b).
fn deepest_overlap(out: &Path, diam: &[f64]) -> (f64, f64, usize, usize) {
    let mut at: BTreeMap<i64, Vec<(usize, f64, f64)>> = BTreeMap::new();
    for r in rows(&out.join("trajectories.csv")) {
        at.entry((f(&r, "t") * 1e9).round() as i64)
            .or_default()
            .push((r["particle"].parse().unwrap(), f(&r, "x"), f(&r, "z")));
    }
    let mut worst = (f64::NEG_INFINITY, f64::NAN, 0, 0);
    for (t, v) in &at {
        for i in 0..v.len() {
            for j in i + 1..v.len() {
                let (a, b) = (v[i], v[j]);
                let sum = (diam[a.0] + diam[b.0]) / 2.0;
                let depth = (sum - (a.1 - b.1).hypot(a.2 - b.2)) / diam[a.0].min(diam[b.0]);
                if depth > worst.0 {
                    worst = (depth, *t as f64 * 1e-9, a.0, b.0);
                }
            }
        }
    }
    worst
}

const SAME_SIZE: [(&str, &str, &str, &str); 2] = [
    (
        "-4.6945447064788366e-05",
        "0.7710616070826046",
        "3e-05",
        "1063.2824504197163",
    ),
    ("0.0", "0.2", "3e-05", "1048.1372667411465"),
];

const MIXED: [(&str, &str, &str, &str); 2] = [
    (
        "6.316544932542978e-06",
        "0.6524084614358039",
        "3.04035273442944e-05",
        "1096.6065532250946",
    ),
    (
        "0.00029995642695812894",
        "0.4046988159444564",
        "1.7666674124567742e-05",
        "1032.2696886436177",
    ),
];

/// Two equal light fine grains (D = 30 µm, ρs = 1063 and 1048 kg/m³), the upper one released
/// 1.6 D behind the lower one with its centre 0.57 D higher, in a slow flow (u* = 2 mm/s),
/// `[collision] model = "geometric"` with the paper's lognormal β (the default). Expected: no
/// interpenetration beyond 1e-3 D at any 10 µs sample (docs/model.md §5.2: an excluded pair
/// is looked at where it stops parting, so that such pairs no longer pass through each other,
/// trial 11; the "known limitation" for weak contacts is stated as small overlaps, 4.2e-5 D).
/// Reference: the grains' own trajectory samples against the contact distance D. Seen: 31
/// collisions between 9.28 and 9.89 ms (β from 0.04 to 20.6), the last ones with relative
/// normal velocities of 1e-9 … 1e-12 m/s before and 3.5e-13 m/s after; then no more
/// collisions while the drag closes the pair: at t = 19.48 ms the centres are 0.59 D apart,
/// 0.41 D inside each other. The same scene with constant β = 1 chatters (thousands of
/// collisions) without overlap. In a 40-scene sweep of such pairs every lognormal scene that
/// collided interpenetrated (0.18–1.14 D, several of them after 30 or 31 collisions; grains
/// of 3 pairs overlapping by 1.14 D, i.e. through each other), every β = 1 scene stayed within 1e-6 D.
#[test]
fn light_equal_grains_with_lognormal_beta_do_not_pass_through_each_other() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = light_scene(tmp.path(), "same", &SAME_SIZE, 0.002, false);
    let out = tmp.path().join("out");
    ok(&run_threads(&scene, &out, "1"));
    let n = rows(&out.join("collisions.csv")).len();
    assert!(n >= 1, "the pair collides");
    let (depth, t, a, b) = deepest_overlap(&out, &[3e-5, 3e-5]);
    assert!(
        depth < 1e-3,
        "after {n} collisions grains {a} and {b} overlap by {depth:.3} D at t = {t} s"
    );
}

/// Mixed sizes: a 30.4 µm grain (ρs = 1097) released 0.65 D above the crests behind and above
/// a 17.7 µm grain (ρs = 1032) 0.3 mm ahead, u* = 1 cm/s, geometric response, lognormal β.
/// Expected as above (no overlap beyond 1e-3 of the smaller D; the contact distance is the
/// mean diameter, docs/model.md §5.1). Seen: 31 collisions between 18.46 and 18.71 ms (the
/// last ones changing the velocities in their 9th digit), then the larger grain overtakes the
/// smaller one through it: the centres' vertical offset stays 2.04e-5 m while the contact
/// distance is 2.39e-5 m, deepest at t = 19.51 ms, 0.21 of the smaller D. With β = 1: 10 435
/// collisions and no overlap (`light_grain_runs_hold_their_invariants`).
#[test]
fn light_mixed_grains_with_lognormal_beta_do_not_pass_through_each_other() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = light_scene(tmp.path(), "mixed", &MIXED, 0.01, false);
    let out = tmp.path().join("out");
    ok(&run_threads(&scene, &out, "1"));
    let n = rows(&out.join("collisions.csv")).len();
    assert!(n >= 1, "the pair collides");
    let diam = [3.04035273442944e-05, 1.7666674124567742e-05];
    let (depth, t, a, b) = deepest_overlap(&out, &diam);
    assert!(
        depth < 1e-3,
        "after {n} collisions grains {a} and {b} overlap by {depth:.3} of the smaller D at t = {t} s"
    );
}

/// Trial 11's own scene (`tests/trial11.rs`, `elastic_geometric_pair_of_light_fine_grains_
/// does_not_interpenetrate`: two 10 µm grains of s = 1.01, released 3 D apart at bottom
/// heights 1.0 and 0.2 D, u* = 2.3 mm/s, geometric response) with a constant β below 1.
/// Trial 11 reported 0.19 D at β = 0.9 and 0.20 D at β = 0.5 besides β = 1; docs/model.md
/// §5.2 describes the fix ("an excluded pair is looked at where it stops parting") as ending
/// such pass-throughs. Expected: no overlap beyond 1e-3 D at any 10 µs sample. Seen: β = 1
/// holds (184 943 collisions in 20 ms, chatter, gap ≥ −2e-12 D), but β = 0.9 gives 108
/// collisions and then 0.189 D of overlap at t = 8.4 ms, β = 0.5 20 collisions and 0.195 D:
/// unchanged from trial 11. The same on the 30 µm pair of
/// `light_equal_grains_with_lognormal_beta_do_not_pass_through_each_other`: constant β 0.5 →
/// 0.42 D, 0.1 → 0.43 D, the lognormal capped at 1 → 0.42 D; constant β = 2 → none.
#[test]
fn trial11_pair_with_inelastic_beta_does_not_interpenetrate() {
    let tmp = tempfile::tempdir().unwrap();
    let mut seen = Vec::new();
    for beta in ["0.9", "0.5"] {
        let scene = write(
            tmp.path(),
            &format!("b{beta}.toml"),
            &format!(
                "seed = 1\nduration = 0.02\n[flow]\nshear_velocity = 0.0023\n\
                 [grains]\ndiameter = 1e-5\ndensity = 1010.0\ncount = 2\n\
                 [grains.release]\nschedule = \"list\"\n\
                 [[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 1.0\n\
                 [[grains.release.grain]]\nt = 0.0\nx = 3e-5\nheight = 0.2\n\
                 [collision]\nmodel = \"geometric\"\nbeta = \"constant\"\nbeta_constant = {beta}\n\
                 [output]\ntrajectories = true\ndt_out = 1e-5\n"
            ),
        );
        let out = tmp.path().join(format!("o{beta}"));
        ok(&run_threads(&scene, &out, "1"));
        let n = rows(&out.join("collisions.csv")).len();
        let (depth, t, ..) = deepest_overlap(&out, &[1e-5, 1e-5]);
        if depth >= 1e-3 {
            seen.push(format!(
                "beta {beta}: {n} collisions, then {depth:.3} D at t = {t} s"
            ));
        }
    }
    assert!(seen.is_empty(), "{seen:#?}");
}

/// What held up in the same light-grain scenes: the summary's collision count equals the
/// rows of `collisions.csv`; 1 and 2 threads (`RAYON_NUM_THREADS`) give identical bytes in
/// every output file (summary.json apart from `wall_seconds`); with constant β = 1 the mixed
/// pair collides thousands of times (10 435) and never overlaps beyond 1e-6 of the smaller D
/// (seen: 1.7e-7); every collision row conserves momentum and has a relative normal velocity
/// after of −β times the one before along its `phi`.
#[test]
fn light_grain_runs_hold_their_invariants() {
    let tmp = tempfile::tempdir().unwrap();
    let cases = [
        ("same_logn", &SAME_SIZE, 0.002, false, [3e-5, 3e-5]),
        (
            "mixed_logn",
            &MIXED,
            0.01,
            false,
            [3.04035273442944e-05, 1.7666674124567742e-05],
        ),
        (
            "mixed_b1",
            &MIXED,
            0.01,
            true,
            [3.04035273442944e-05, 1.7666674124567742e-05],
        ),
    ];
    for (name, grains, ustar, beta1, diam) in cases {
        let scene = light_scene(tmp.path(), name, grains, ustar, beta1);
        let (o1, o2) = (
            tmp.path().join(format!("{name}1")),
            tmp.path().join(format!("{name}2")),
        );
        ok(&run_threads(&scene, &o1, "1"));
        ok(&run_threads(&scene, &o2, "2"));
        for file in ["collisions.csv", "hops.csv", "trajectories.csv"] {
            assert!(
                std::fs::read(o1.join(file)).unwrap() == std::fs::read(o2.join(file)).unwrap(),
                "{name}: {file} differs between 1 and 2 threads"
            );
        }
        let strip = |p: &Path| {
            let mut v = json(&p.join("summary.json"));
            v["counters"]
                .as_object_mut()
                .unwrap()
                .remove("wall_seconds");
            v
        };
        assert_eq!(strip(&o1), strip(&o2), "{name}: summary.json");
        let col = rows(&o1.join("collisions.csv"));
        assert_eq!(
            json(&o1.join("summary.json"))["collisions"]["count"].as_u64(),
            Some(col.len() as u64),
            "{name}"
        );
        assert!(col.len() >= 20, "{name}: {} collisions", col.len());
        for c in &col {
            let (ma, mb) = (f(c, "m_a"), f(c, "m_b"));
            for k in ["u", "w"] {
                let before =
                    ma * f(c, &format!("{k}a_before")) + mb * f(c, &format!("{k}b_before"));
                let after = ma * f(c, &format!("{k}a_after")) + mb * f(c, &format!("{k}b_after"));
                let scale = ma * f(c, &format!("{k}a_before")).abs()
                    + mb * f(c, &format!("{k}b_before")).abs();
                assert!(
                    (before - after).abs() <= 1e-12 * scale + 1e-300,
                    "{name}: momentum {k}: {before} -> {after}"
                );
            }
            let phi = f(c, "phi");
            let vn = |w: &str| {
                (f(c, &format!("ua_{w}")) - f(c, &format!("ub_{w}"))) * phi.cos()
                    + (f(c, &format!("wa_{w}")) - f(c, &format!("wb_{w}"))) * phi.sin()
            };
            let (b, a) = (vn("before"), vn("after"));
            assert!(b > 0.0, "{name}: an approaching pair at t = {}", c["t"]);
            assert!(
                (a + f(c, "beta") * b).abs() <= 1e-6 * b.abs() + 1e-15,
                "{name}: v_n {b} -> {a} with beta {}",
                c["beta"]
            );
        }
        if beta1 {
            let (depth, t, ..) = deepest_overlap(&o1, &diam);
            assert!(depth < 1e-6, "{name}: overlap {depth} at {t}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// reproduce --preset
// ---------------------------------------------------------------------------------------------

/// `reproduce --quick --preset NAME` for every one of the 12 presets. Expected (brief, and the
/// reading's own keys quoted on report.md's "Reading" line, docs/model.md §5.4): the first
/// paragraph says "β capped at 1" for the four capped readings (`beta-cap-1`,
/// `explicit-capped`, `density-capped`, `deep-capped`) and report.json has `beta_max` = 1;
/// "β constant at 0.7019" for `beta-constant` (the paper's median, exp(−0.354)), `beta_max`
/// null; "β from the paper's lognormal, uncapped" for the others, `beta_max` null; `reading`
/// the preset's name; no "large-β draws" and no "β > 1 draws (about 42 %" where no collision
/// of any run drew β > 1 (report.json's `beta_gt_1_fraction`); no "reaches the water surface"
/// under the two readings without a surface (`no-surface`, `deep-capped`); and report.md's
/// surface count ("in k of n multi runs") equal to the count of report.json's multi runs
/// whose largest hop is at H/D − 1.2 (within 3 %), or above it without a surface. Held up for
/// all 12.
#[test]
fn every_preset_reports_the_model_that_ran() {
    let tmp = tempfile::tempdir().unwrap();
    let mut wrong = Vec::new();
    for preset in PRESETS {
        let dir = tmp.path().join(preset);
        ok(&reproduce_quick(&dir, &["--preset", preset]));
        let r = json(&dir.join("report.json"));
        let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
        let head = md.lines().nth(2).unwrap();
        let capped = [
            "beta-cap-1",
            "explicit-capped",
            "density-capped",
            "deep-capped",
        ]
        .contains(&preset);
        let surfaceless = ["no-surface", "deep-capped"].contains(&preset);
        let (want_head, want_cap) = if capped {
            ("β capped at 1.", Some(1.0))
        } else if preset == "beta-constant" {
            ("β constant at 0.7019.", None)
        } else {
            ("β from the paper's lognormal, uncapped.", None)
        };
        if !head.contains(want_head) {
            wrong.push(format!("{preset}: first paragraph {head:?}"));
        }
        if r["beta_max"].as_f64() != want_cap {
            wrong.push(format!("{preset}: beta_max {}", r["beta_max"]));
        }
        if r["reading"] != preset {
            wrong.push(format!("{preset}: reading {}", r["reading"]));
        }
        let runs = r["runs"].as_array().unwrap();
        let any_above_1 = runs
            .iter()
            .any(|x| x["multi"]["beta_gt_1_fraction"].as_f64().unwrap_or(0.0) > 0.0);
        if !any_above_1 && (md.contains("large-β draws") || md.contains("β > 1 draws (about")) {
            wrong.push(format!("{preset}: blames β > 1 draws that no run drew"));
        }
        if surfaceless && md.contains("reaches the water surface") {
            wrong.push(format!("{preset}: blames the surface"));
        }
        // The surface count against the runs.
        let (mut k, mut n) = (0, 0);
        for x in runs
            .iter()
            .filter(|x| x["in_matrix"] == true && x["multi"].is_object())
        {
            n += 1;
            let top = 0.05 / x["d"].as_f64().unwrap() - 1.2;
            let sh = x["multi"]["sh_max"].as_f64().unwrap();
            if (surfaceless && sh > top) || (!surfaceless && sh >= 0.97 * top) {
                k += 1;
            }
        }
        let phrase = format!("{k} of {n} multi runs");
        if md.contains("multi runs") && !md.contains(&phrase) {
            wrong.push(format!("{preset}: report.json gives {phrase}"));
        }
    }
    assert!(wrong.is_empty(), "{wrong:#?}");
}

/// `--beta-max` with a preset. Expected: refused (exit 1, one line, naming the preset and
/// `--beta-max`) for the five presets that set β themselves (each report's "Reading" line
/// lists `collision.beta_max` or `collision.beta`); accepted for the others, and then the
/// report says "β capped at X" and report.json's `beta_max` is X; the cap really ran (no
/// run's `beta_gt_1_fraction` above 0 at X = 1, some above 0 at X = 2, with "(β capped at 2)"
/// in the discussion). Out-of-range caps (0, −1, NaN, 1e-9) are refused naming the flag, the
/// value and the range [1e-6, 1e6]. Held up (the message: "--preset beta-cap-1 sets β itself;
/// leave out --beta-max (or choose a preset that does not set β)").
#[test]
fn beta_max_with_presets_is_refused_exactly_where_the_preset_sets_beta() {
    let tmp = tempfile::tempdir().unwrap();
    for preset in SETS_BETA {
        for cap in ["1", "2"] {
            let dir = tmp.path().join(format!("{preset}-{cap}"));
            let msg = refused(&reproduce_quick(
                &dir,
                &["--preset", preset, "--beta-max", cap],
            ));
            assert!(
                msg.contains(preset) && msg.contains("--beta-max") && msg.contains("sets β"),
                "{msg}"
            );
            assert!(
                !dir.exists(),
                "{preset}: a refused run made {}",
                dir.display()
            );
        }
    }
    for (preset, cap) in [
        ("no-surface", "1"),
        ("angle-uniform", "2"),
        ("default", "0.5"),
    ] {
        let dir = tmp.path().join(format!("{preset}-{cap}"));
        ok(&reproduce_quick(
            &dir,
            &["--preset", preset, "--beta-max", cap],
        ));
        let r = json(&dir.join("report.json"));
        let x: f64 = cap.parse().unwrap();
        assert_eq!(r["beta_max"].as_f64(), Some(x), "{preset}");
        assert_eq!(r["reading"], preset);
        let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
        assert!(
            md.lines()
                .nth(2)
                .unwrap()
                .contains(&format!("β capped at {cap}.")),
            "{preset}"
        );
        let above: usize = r["runs"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|x| x["multi"]["beta_gt_1_fraction"].as_f64().unwrap_or(0.0) > 0.0)
            .count();
        if x <= 1.0 {
            assert_eq!(above, 0, "{preset} --beta-max {cap}");
            assert!(!md.contains("large-β draws"), "{preset} --beta-max {cap}");
        } else {
            assert!(above > 0, "{preset} --beta-max {cap}");
            assert!(md.contains("(β capped at 2)"), "{preset} --beta-max {cap}");
        }
    }
    for bad in ["0", "-1", "NaN", "1e-9"] {
        let msg = refused(&saltation(&[
            "reproduce",
            "--quick",
            &format!("--beta-max={bad}"),
            "--out",
            s(&tmp.path().join("bad")),
        ]));
        assert!(
            msg.contains("--beta-max") && msg.contains("[1e-6, 1e6]"),
            "{msg}"
        );
    }
}

/// report.md's Table 1 column "collisions per seed" against report.json (`runs[].multi
/// .collisions`, the sum over the seeds that succeeded, divided by `seeds_ok[0]`) and against
/// single `saltation run`s: under `--preset fixed-step-no-exclusion` C-3 succeeds at 2 of 6
/// seeds (report.md: 2/6), and `scenes/paper-multi.toml` for 3 s with `collision.contact =
/// "fixed_step"`, `exclusion = "none"` (the reading's keys) at seeds 1–6 fails at 2, 3, 4, 6
/// with the report's reasons and gives 820 and 615 collisions at seeds 1 and 5: mean 717.5,
/// the report's cell. Also the default reading (602 / 6 = 100.3). Held up.
#[test]
fn table1_collisions_per_seed_is_the_mean_over_the_seeds_that_ran() {
    let tmp = tempfile::tempdir().unwrap();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    for preset in ["default", "fixed-step-no-exclusion"] {
        let dir = tmp.path().join(preset);
        ok(&reproduce_quick(&dir, &["--preset", preset]));
        let r = json(&dir.join("report.json"));
        let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
        assert!(md.contains("| collisions per seed |"), "{preset}");
        let c3 = r["runs"]
            .as_array()
            .unwrap()
            .iter()
            .find(|x| x["label"] == "C-3")
            .unwrap()
            .clone();
        let ok_seeds = c3["seeds_ok"][0].as_f64().unwrap();
        let mean = c3["multi"]["collisions"].as_f64().unwrap() / ok_seeds;
        let line = md
            .lines()
            .find(|l| l.starts_with("| C-3 |") && l.matches('|').count() == 12)
            .unwrap();
        let cell: f64 = line
            .trim_end_matches('|')
            .rsplit('|')
            .next()
            .unwrap()
            .trim()
            .parse()
            .unwrap();
        assert!(
            (cell - mean).abs() <= 0.05 + 1e-9,
            "{preset}: cell {cell}, report.json {mean}"
        );
        if preset == "fixed-step-no-exclusion" {
            let scene = std::fs::read_to_string(root.join("scenes/paper-multi.toml"))
                .unwrap()
                .replace("duration = 10.0", "duration = 3.0")
                .replace(
                    "model = \"paper\"",
                    "model = \"paper\"\ncontact = \"fixed_step\"\nexclusion = \"none\"",
                );
            let scene = write(tmp.path(), "fsne.toml", &scene);
            let mut counts = Vec::new();
            for seed in 1..=6 {
                let out = tmp.path().join(format!("s{seed}"));
                let o = saltation(&[
                    "run",
                    s(&scene),
                    "--seed",
                    &seed.to_string(),
                    "--out",
                    s(&out),
                ]);
                if o.status.success() {
                    counts.push(
                        json(&out.join("summary.json"))["collisions"]["count"]
                            .as_f64()
                            .unwrap(),
                    );
                }
            }
            assert_eq!(counts.len() as f64, ok_seeds, "{counts:?}");
            let single = counts.iter().sum::<f64>() / counts.len() as f64;
            assert!(
                (single - cell).abs() <= 0.05 + 1e-9,
                "single runs {counts:?}, cell {cell}"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// accuracy --quick
// ---------------------------------------------------------------------------------------------

/// `accuracy --quick`: both tables' picks against `work_precision.csv` of the same run and the
/// README's rule ("Speed and accuracy": cheapest by time, times within 15 % of the fastest a
/// tie broken by the fewer RHS evaluations; for a total error the same over all hops, hops
/// n = ⌈cv² / (target² − e²)⌉ with cv = accuracy.json's `sh_cv`). Checked: the per-hop table
/// (`case = scene` rows with error < target, time per hop) and the total-error table (setting,
/// and hops within 1 of the recomputed n). Run three times (timings vary). Held up (seen:
/// dopri5 rtol 1e-3 / 1e-3 / 1e-4 with 3348, 342006, 33755109 hops, as recomputed).
#[test]
fn accuracy_quick_picks_follow_the_readme_rule() {
    let tmp = tempfile::tempdir().unwrap();
    for attempt in 0..3 {
        let out = tmp.path().join(format!("a{attempt}"));
        ok(&saltation(&["accuracy", "--quick", "--out", s(&out)]));
        let cv = json(&out.join("accuracy.json"))["sh_cv"].as_f64().unwrap();
        let csv: Vec<Row> = rows(&out.join("work_precision.csv"))
            .into_iter()
            .filter(|r| r["case"] == "scene")
            .collect();
        let md = std::fs::read_to_string(out.join("accuracy.md")).unwrap();
        let table = |head: &str| -> Vec<String> {
            md.lines()
                .skip_while(|l| !l.starts_with(head))
                .skip(2)
                .take_while(|l| l.starts_with('|'))
                .map(str::to_string)
                .collect()
        };
        let label = |r: &Row| {
            let setting = f(r, "setting");
            match r["integrator"].as_str() {
                "rk4" | "verlet" => format!("{}, dt {setting:.0e} s", r["integrator"]),
                m => format!("{m}, rtol {setting:.0e}"),
            }
        };
        let pick = |c: &[(String, f64, f64, f64)]| -> (String, f64) {
            let fastest = c.iter().map(|x| x.1).fold(f64::INFINITY, f64::min);
            let p = c
                .iter()
                .filter(|x| x.1 <= 1.15 * fastest)
                .min_by(|a, b| a.2.total_cmp(&b.2).then(a.1.total_cmp(&b.1)))
                .unwrap();
            (p.0.clone(), p.3)
        };
        let per_hop = table("| target error on mean SH/D");
        let total = table("| total error on mean SH/D");
        assert_eq!((per_hop.len(), total.len()), (3, 3), "{md}");
        for (i, target) in [1e-2, 1e-3, 1e-4].into_iter().enumerate() {
            let c: Vec<_> = csv
                .iter()
                .filter(|r| f(r, "error") < target)
                .map(|r| (label(r), f(r, "seconds"), f(r, "rhs_evals"), 1.0))
                .collect();
            let named = per_hop[i].split('|').nth(2).unwrap().trim().to_string();
            assert_eq!(
                named,
                pick(&c).0,
                "run {attempt}, per hop, target {target}: {c:?}"
            );
            let c: Vec<_> = csv
                .iter()
                .filter(|r| f(r, "error") < target)
                .map(|r| {
                    let e = f(r, "error");
                    let n = (cv * cv / (target * target - e * e)).ceil().max(1.0);
                    (label(r), n * f(r, "seconds"), n * f(r, "rhs_evals"), n)
                })
                .collect();
            let cells: Vec<&str> = total[i].split('|').map(str::trim).collect();
            let (want, n) = pick(&c);
            assert_eq!(
                cells[2], want,
                "run {attempt}, total, target {target}: {c:?}"
            );
            let hops: f64 = cells[3].parse().unwrap();
            assert!(
                (hops - n).abs() <= 1.0,
                "run {attempt}: {hops} hops, recomputed {n}"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// calibrate --resamples
// ---------------------------------------------------------------------------------------------

/// `calibrate FILE --resamples N` with FILE from `synth-collisions --n 200 --seed 4`.
/// Expected (`--help`: "0 (none) or 100 … 100 000"): 0, 100 and 100000 accepted (0 gives no
/// intervals: `mu_ln_ci` null; 100 and 100000 give intervals around the estimate), 1, 99,
/// 100001 refused with exit 1 naming `--resamples`, the value and the range; non-integers and
/// negatives refused by the parser naming the flag. Held up (100000 resamples: 0.9 s).
#[test]
fn calibrate_resamples_accepts_exactly_its_documented_range() {
    let tmp = tempfile::tempdir().unwrap();
    let synth = saltation(&["synth-collisions", "--n", "200", "--seed", "4"]);
    ok(&synth);
    let file = tmp.path().join("c.csv");
    std::fs::write(&file, &synth.stdout).unwrap();
    for n in ["0", "100", "100000"] {
        let o = saltation(&["calibrate", s(&file), "--resamples", n, "--json"]);
        ok(&o);
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let mu = v["beta"]["mu_ln"].as_f64().unwrap();
        if n == "0" {
            assert!(v["beta"]["mu_ln_ci"].is_null(), "{}", v["beta"]);
        } else {
            let ci = &v["beta"]["mu_ln_ci"];
            let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
            assert!(lo < mu && mu < hi, "N = {n}: {lo} {mu} {hi}");
        }
    }
    for n in ["1", "99", "100001"] {
        let msg = refused(&saltation(&["calibrate", s(&file), "--resamples", n]));
        assert!(
            msg.contains(&format!("--resamples = {n}"))
                && msg.contains("0 (no intervals)")
                && msg.contains("[100, 100000]"),
            "{msg}"
        );
    }
    // Not a whole number: one line, exit 1, as every refused value (since 18 Dec, trial 13;
    // clap's usage error and exit 2 before).
    for n in ["-1", "1e3", "abc", "18446744073709551616"] {
        let msg = refused(&saltation(&[
            "calibrate",
            s(&file),
            &format!("--resamples={n}"),
        ]));
        assert!(
            msg.contains(&format!(
                "--resamples = {n}: must be 0 (no intervals) or a whole number in [100, 100000]"
            )),
            "{msg}"
        );
    }
}

const VENV_PY: &str = "/tmp/t12-venv/bin/python3";

fn python(code: &str) -> Option<String> {
    if !Path::new(VENV_PY).exists() {
        return None;
    }
    let o = Command::new(VENV_PY).args(["-c", code]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    Some(String::from_utf8_lossy(&o.stdout).into_owned())
}

/// Python (only where the trial's venv `/tmp/t12-venv` exists): `saltation.calibrate(file,
/// resamples=N)`. Held up: 0, 100, 100000 accepted (0: `mu_ln_ci` None); 1, 99, 100001 raise
/// `ArgumentError` with the value and the range "0 (no intervals) or in [100, 100000]".
#[test]
fn python_calibrate_resamples_range() {
    let tmp = tempfile::tempdir().unwrap();
    let synth = saltation(&["synth-collisions", "--n", "200", "--seed", "4"]);
    let file = tmp.path().join("c.csv");
    std::fs::write(&file, &synth.stdout).unwrap();
    let code = format!(
        "import saltation\nf = {:?}\n\
         print(saltation.calibrate(f, resamples=0)['beta']['mu_ln_ci'] is None)\n\
         for n in (100, 100000):\n    print(saltation.calibrate(f, resamples=n)['beta']['mu_ln_ci'] is not None)\n\
         for n in (1, 99, 100001):\n    try:\n        saltation.calibrate(f, resamples=n); print('accepted', n)\n    \
         except saltation.ArgumentError as e:\n        print(str(n) in str(e) and '[100, 100000]' in str(e))\n",
        s(&file)
    );
    let Some(out) = python(&code) else { return };
    assert!(
        out.lines().all(|l| l == "True") && out.lines().count() == 6,
        "{out}"
    );
}

/// Python (minor): `saltation.calibrate(f, resamples=1)` raises `ArgumentError("--resamples
/// = 1: must be 0 (no intervals) or in [100, 100000]")`, naming the command-line flag, not
/// the keyword `resamples` that the Python user passed (for `resamples=-1` the message does
/// say `resamples = -1`, but with the range "must be an integer in [0, 2^64)", which is not
/// the range that is accepted). Reference: the Python bindings' own convention since trial 10
/// ("integer arguments ... are ArgumentError naming them") and the other message. Expected:
/// both name `resamples` and the range 0 or [100, 100000].
#[test]
fn python_calibrate_resamples_messages_name_the_keyword_and_the_range() {
    let tmp = tempfile::tempdir().unwrap();
    let synth = saltation(&["synth-collisions", "--n", "200", "--seed", "4"]);
    let file = tmp.path().join("c.csv");
    std::fs::write(&file, &synth.stdout).unwrap();
    let code = format!(
        "import saltation\nfor n in (1, -1):\n    try:\n        saltation.calibrate({:?}, resamples=n)\n    \
         except saltation.ArgumentError as e:\n        print(e)\n",
        s(&file)
    );
    let Some(out) = python(&code) else { return };
    for l in out.lines() {
        assert!(!l.starts_with("--") && l.contains("[100, 100000]"), "{out}");
    }
}

// ---------------------------------------------------------------------------------------------
// Interrupted reproduce
// ---------------------------------------------------------------------------------------------

/// `reproduce --out DIR` (the full matrix) interrupted by SIGINT after 0.7 s, twice: DIR =
/// `new/a/b` under an empty temp dir (none of `new`, `a`, `b` existed), and DIR an existing
/// directory holding `notes.txt`, an old `report.md` and `sub/y`. Expected (`reproduce
/// --help`: "an interrupted or failed run replaces none"; brief: what it created is removed):
/// exit 130, "left as it was", `new` absent, the existing directory's files byte-identical and
/// no new entry in either. Also with `--quick` interrupted at 0.02–1.1 s (in the trial: every
/// delay up to its 1.2 s finish left nothing). Held up.
#[test]
fn an_interrupted_reproduce_leaves_nothing_and_touches_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let keep = tmp.path().join("keep");
    std::fs::create_dir_all(keep.join("sub")).unwrap();
    std::fs::write(keep.join("notes.txt"), "hello\n").unwrap();
    std::fs::write(keep.join("report.md"), "old report\n").unwrap();
    std::fs::write(keep.join("sub/y"), "x").unwrap();
    let listing = |d: &Path| {
        let mut v: Vec<(String, Vec<u8>)> = walk(d);
        v.sort();
        v
    };
    fn walk(d: &Path) -> Vec<(String, Vec<u8>)> {
        let mut v = Vec::new();
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                v.push((p.display().to_string(), Vec::new()));
                v.extend(walk(&p));
            } else {
                v.push((p.display().to_string(), std::fs::read(&p).unwrap()));
            }
        }
        v
    }
    let before = listing(tmp.path());
    for (out, quick) in [
        (tmp.path().join("new/a/b"), false),
        (keep.clone(), false),
        (tmp.path().join("new/q"), true),
        (keep.clone(), true),
    ] {
        let mut args = vec!["reproduce", "--out", s(&out)];
        if quick {
            args.push("--quick");
        }
        let child = bin()
            .args(&args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(if quick { 300 } else { 700 }));
        sigint(&child);
        let o = child.wait_with_output().unwrap();
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(130), "{err}");
        assert!(err.contains("left as it was"), "{err}");
        assert!(
            !tmp.path().join("new").exists(),
            "{err}: new/ was created and left"
        );
        assert_eq!(listing(tmp.path()), before, "{}: changed", out.display());
    }
}

/// The neighbours of the interrupted reproduce: `--out new/a/b` under an empty directory
/// for (1) a `run` that fails in flight (`scenes/paper-multi.toml` with
/// `collision.max_collisions = 1`, exit 1), (2) `accuracy` interrupted by SIGINT after 0.7 s,
/// (3) `study readings --quick` and (4) `study sensitivity` interrupted the same way. Expected
/// (README "Run a scene": "A failed or interrupted run ... leaves DIR as it was", the same
/// rules for `accuracy --out`; trial 10's fix made `reproduce` remove the `--out` directories
/// it created, which `an_interrupted_reproduce_leaves_nothing_and_touches_nothing` confirms):
/// nothing left where nothing was. Seen: `b` is absent, but the parents the command created,
/// `new/` and `new/a/`, are left behind (empty) by all four, each while printing
/// "interrupted; the output directory was left as it was" (or the run's error).
#[test]
fn failed_or_interrupted_commands_leave_no_created_parents() {
    let tmp = tempfile::tempdir().unwrap();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let scene = std::fs::read_to_string(root.join("scenes/paper-multi.toml"))
        .unwrap()
        .replace("model = \"paper\"", "model = \"paper\"\nmax_collisions = 1");
    let scene = write(tmp.path(), "f.toml", &scene);
    let mut left = Vec::new();
    let top = tmp.path().join("run");
    let o = saltation(&["run", s(&scene), "--out", s(&top.join("a/b"))]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    if top.exists() {
        left.push(format!("run (failed): {} left", top.display()));
    }
    for (name, args) in [
        ("accuracy", vec!["accuracy"]),
        ("readings", vec!["study", "readings", "--quick"]),
        ("sensitivity", vec!["study", "sensitivity"]),
    ] {
        let top = tmp.path().join(name);
        let out = top.join("a/b");
        let mut a = args.clone();
        a.extend_from_slice(&["--out", s(&out)]);
        let child = bin()
            .args(&a)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(700));
        sigint(&child);
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(130), "{name}: {}", stderr(&o));
        assert!(!out.exists(), "{name}");
        if top.exists() {
            left.push(format!("{name} (interrupted): {} left", top.display()));
        }
    }
    assert!(left.is_empty(), "{left:#?}");
}

// ---------------------------------------------------------------------------------------------
// Scene refusals
// ---------------------------------------------------------------------------------------------

/// The world-memory refusal: 360 000 and 400 000 colliding grains refused with "the world
/// needs about 1.08 GB (3000 B a grain, measured), more than the limit 1.07 GB: at most 357913
/// grains". Checked: the figure against the measured growth of peak memory between 10 000 and
/// 40 000 grains of C-3 for 0.05 s (`/usr/bin/time -v` in the trial: 33.8 MB and 113.0 MB,
/// 2.70 kB a grain: the figure is 11 % above, within a factor 1.5); the stated need =
/// count × figure; the bound exact: 357 914 refused by the same message, 357 913 not (it
/// passes the memory check and is refused for its overlapping releases instead, a different
/// field), as 2³⁰ / 3000 = 357 913.9. Held up. (Cosmetic: at 357 914 the message reads "needs
/// about 1.07 GB ... more than the limit 1.07 GB".)
#[test]
fn the_world_memory_refusal_figure_and_bound_hold() {
    let tmp = tempfile::tempdir().unwrap();
    let listed = |n: usize| {
        let mut csv = String::from("t,x,height\n");
        for i in 0..n {
            csv += &format!(
                "0.0,{:?},{:?}\n",
                i as f64 * 0.02,
                0.5 + (i % 3) as f64 * 1.5
            );
        }
        write(tmp.path(), &format!("g{n}.csv"), &csv);
        write(
            tmp.path(),
            &format!("w{n}.toml"),
            &format!(
                "duration = 0.05\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n[grains]\ncount = {n}\n\
                 [grains.release]\nschedule = \"list\"\nfile = \"g{n}.csv\"\n[collision]\nmodel = \"paper\"\n"
            ),
        )
    };
    let (a, b) = (listed(10_000), listed(40_000));
    let ra = peak_rss(&a, &tmp.path().join("oa"));
    let rb = peak_rss(&b, &tmp.path().join("ob"));
    let measured = (rb as f64 - ra as f64) / 30_000.0;
    let big = |n: usize| {
        write(
            tmp.path(),
            &format!("big{n}.toml"),
            &format!(
                "duration = 0.01\n[flow]\nshear_velocity = 0.0429\n[grains]\ncount = {n}\n\
                 [grains.release]\ninterval = 1e-3\n[collision]\nmodel = \"paper\"\n"
            ),
        )
    };
    let msg = refused(&run_threads(&big(400_000), &tmp.path().join("o4"), "1"));
    let claimed: f64 = msg
        .split(" B a grain")
        .next()
        .and_then(|h| h.rsplit('(').next())
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or_else(|| panic!("{msg}"));
    assert!(
        claimed < 1.5 * measured && claimed > measured / 1.5,
        "measured {measured:.0} B a grain, the refusal: {msg}"
    );
    assert!(
        msg.contains(&format!(
            "about {} GB",
            saltation::scene::apart(400_000.0 * claimed / 1e9, 1.073741824).0
        )),
        "{msg}"
    );
    let most: usize = msg
        .split("at most ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap();
    let over = refused(&run_threads(&big(most + 1), &tmp.path().join("o5"), "1"));
    assert!(over.contains("B a grain"), "{over}");
    let at = run_threads(&big(most), &tmp.path().join("o6"), "1");
    assert!(
        !stderr(&at).contains("B a grain"),
        "{most} grains: {}",
        stderr(&at)
    );
}

/// The trajectory-sample refusal: 30 grains × 1 s at `dt_out` = 1e-6 s (3·10⁷ samples) and
/// 1.4999e-6 s (2.0001·10⁷) refused naming `output.dt_out`, the count, the limit 2e7 and the
/// file size ("about 3 GB of trajectories.csv"), not memory. Checked: the stated size against
/// the bytes per sample of a real `trajectories.csv` of the same scene at `dt_out` = 1e-3
/// (91.3 B a sample in the trial: 2.7 GB at 3·10⁷, 1.8 GB at 2·10⁷): within 25 %. Held up.
#[test]
fn the_trajectory_refusal_states_the_file_size_it_protects() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = |dt: &str| {
        write(
            tmp.path(),
            &format!("t{dt}.toml"),
            &format!(
                "duration = 1.0\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n[grains]\ncount = 30\n\
                 [output]\ntrajectories = true\ndt_out = {dt}\n"
            ),
        )
    };
    let small = tmp.path().join("small");
    ok(&run_threads(&scene("1e-3"), &small, "1"));
    let p = small.join("trajectories.csv");
    let bytes = std::fs::metadata(&p).unwrap().len() as f64;
    let n = std::fs::read_to_string(&p).unwrap().lines().count() as f64 - 1.0;
    let per = bytes / n;
    for (dt, samples) in [("1e-6", 3e7), ("1.4999e-6", 30.0 / 1.4999e-6)] {
        let msg = refused(&run_threads(&scene(dt), &tmp.path().join("big"), "1"));
        assert!(
            msg.contains("output.dt_out") && msg.contains("exceeds 2e7"),
            "{msg}"
        );
        assert!(!msg.contains("memory"), "{msg}");
        let gb: f64 = msg
            .split("about ")
            .nth(1)
            .and_then(|r| r.split(" GB of trajectories.csv").next())
            .and_then(|v| v.trim().parse().ok())
            .unwrap_or_else(|| panic!("{msg}"));
        let real = samples * per / 1e9;
        assert!(
            gb / real < 1.25 && real / gb < 1.25,
            "{msg}: at {per:.1} B a sample that is {real:.2} GB"
        );
    }
}

/// The release-height refusal near the surface: for depths 3.2 mm, 3.199999999 mm, 1 cm,
/// 3 cm and 5 cm (D = 1 mm, crests 0.2 D), a height far above the surface is refused with
/// "height < b (in D = 0.001 m)". Expected (brief: "an exact bound"): b itself refused, and
/// the next double below b accepted, so that the printed bound is the exact edge (e.g. 3 cm:
/// b = 28.799999999999997, and 28.8 refused; 5 cm: b = 48.800000000000004, and 48.8
/// accepted). Held up at every depth.
#[test]
fn the_release_height_bound_is_the_exact_edge() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = |depth: &str, h: f64| {
        write(
            tmp.path(),
            "h.toml",
            &format!(
                "duration = 0.01\n[flow]\nshear_velocity = 0.0429\ndepth = {depth}\n\
                 [grains]\ndiameter = 0.001\ndensity = 2650.0\n[grains.release]\nheight = {h:?}\n"
            ),
        )
    };
    for depth in ["0.0032", "0.003199999999", "0.01", "0.03", "0.05"] {
        let msg = refused(&run_threads(
            &scene(depth, 1000.0),
            &tmp.path().join("o"),
            "1",
        ));
        assert!(msg.contains("grains.release.height"), "{msg}");
        let b: f64 = msg
            .split("height < ")
            .nth(1)
            .and_then(|r| r.split_whitespace().next())
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("{msg}"));
        let at = refused(&run_threads(&scene(depth, b), &tmp.path().join("o"), "1"));
        let b2: Option<f64> = at
            .split("height < ")
            .nth(1)
            .and_then(|r| r.split_whitespace().next())
            .and_then(|v| v.parse().ok());
        assert_eq!(b2, Some(b), "{at}");
        let below = f64::from_bits(b.to_bits() - 1);
        let out = tmp.path().join(format!("ok{depth}"));
        let o = run_threads(&scene(depth, below), &out, "1");
        assert!(
            o.status.success(),
            "depth {depth}: height {below:?} (< {b:?}) refused: {}",
            stderr(&o)
        );
        std::fs::remove_dir_all(&out).unwrap();
    }
}
