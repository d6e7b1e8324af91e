//! Trial 20 (18 Dec): a hydraulic engineer tries today's change, *lasting contacts*
//! (README.md:192-197; docs/model.md:810-821, §3.5 "Counted hops"; docs/model.md:1308-1348,
//! §5.2 "Lasting contacts in a run that completes" and "The chatter's cost"), as a user would:
//! scenes built to make them on purpose, under every integrator, and every record of each run
//! checked against the run's other files.
//!
//! Scenes (all `[collision] model = "geometric"`):
//! - *pinned*: trial 19's 2 cm grain descending on a 0.5 mm grain near the bed
//!   (`tests/trial19.rs::pinned`), u* = 0.15 m/s; its chatter (about 125 000 contacts in
//!   0.7 µs from t = 0.74570 ms) ended mid-way at `duration = 7.4575e-4` s (the run's end comes
//!   first: docs/model.md:1311 "or the run's end comes first"), or in full;
//! - *light*: trial 11's two 10 µm grains of s = 1.01 pressed together by the flow, β = 1
//!   (`tests/trial11.rs`), which chatter 184 943 times from 6.724 to 8.373 ms and part;
//! - *mixed*: trial 19's 24 grains of 2 cm and 0.5 mm alternating, 0.6 s
//!   (docs/model.md:1321-1328 gives its numbers);
//! - *many*: 32 light pairs 1 mm apart plus one pinned pair released at t = 6.2 ms (66 grains:
//!   the parallel path; 33 lasting contacts, the pinned one the last to become lasting).
//!
//! What was checked in every run (`check_run`): each hops.csv row's `counted` recomputed from
//! the documented rule (docs/model.md:810-821; README.md:175-178) and the listed spans ("a hop
//! that ends after the streak's first contact and takes off no later than 1 ms ... after its
//! last", docs/model.md:1317-1319); `collisions.hops_in_lasting_contacts` and each entry's
//! `hops_not_counted` recomputed from the rows; each entry's `collisions` against the pair's
//! collisions.csv rows in its span; the lasting contacts themselves recomputed from
//! collisions.csv alone (streaks of a pair, each collision within 1 ms of the one before, of
//! 1 000 or more: docs/model.md:1309, README.md:192-194), in the order they became lasting
//! (src/sim/records.rs `lasting_contact_list`: "in the order they became lasting");
//! `stats.sh_over_d.n`, `stats_physical.sh.n` and `counters.hops_counted` against the counted
//! rows; `counters.hops` and `collisions.count` against the row counts; the stderr note's count,
//! first pair, its contacts, span and hops (README.md:195: "says so on stderr").
//!
//! Held (all tests below run and pass):
//! - pinned, mid-chatter, under dopri5, dop853, rodas, auto, rk4 (dt 1e-5) and verlet
//!   (dt 1e-5): one lasting contact of 0-1, about 37 000 contacts, 33 000 hops not counted,
//!   every record above consistent (`mid_chatter_records_agree_under_every_integrator`);
//! - mixed, dopri5: 2 lasting contacts (0-23, 125 948 contacts, 0.42699-0.42724 s; 0-21, 5 569,
//!   one hop), 112 448 hops taken out and 19 counted, as
//!   docs/model.md:1326-1328 says; the summary's SH/D mean, median and max recomputed from the
//!   19 counted rows; rodas the same checks (`mixed_scene_counts_as_documented`);
//! - many (> 20 lasting contacts): the note says 33, the list holds the first 20
//!   (docs/model.md:1313 "the first 20"), the count and `hops_in_lasting_contacts` (117 862, all
//!   of them the unlisted pinned pair's) equal the rows' (every row the rule counts and the
//!   file does not); with 1, 2 and 4 threads hops.csv and collisions.csv are byte-identical
//!   and summary.json equal apart from `wall_seconds`
//!   (`more_than_twenty_lasting_contacts_under_three_thread_counts`). What a user sees there:
//!   117 862 hops taken out and none attributed in the 20 entries, with nothing in the files
//!   naming the pair that took them; the list's truncation is documented, so this is noted, not
//!   a finding;
//! - a sweep over the pinned scene (2 durations × seeds 5, 6): runs.csv has
//!   `collisions.lasting_contacts` and `collisions.hops_in_lasting_contacts` (not the list),
//!   equal to each run's summary.json, and points.csv their means; each run's `scene.toml`
//!   rerun by `saltation run` gives the same counts (`sweep_over_lasting_contacts_merges_their_counts`);
//! - light, killed by SIGKILL and by SIGINT 2 s into its chatter: the output folder's previous
//!   set is left byte for byte, SIGINT exits 130 with "interrupted; the output directory was
//!   left as it was", and a rerun into the same folder works and leaves no staging folder
//!   (README.md:155-159) (`a_run_killed_in_a_chatter_leaves_the_previous_set`);
//! - light in full: the lasting contact listed with 184 943 contacts and 0 hops (the pair never
//!   lands), parted before the end (`light_pair_parts_and_is_reported`, 26 s, `#[ignore]`d only
//!   for its time, not a finding).
//! - Python (`python/tests/test_trial20.py`): `saltation.run` of the pinned scene gives the
//!   three new summary keys and the list, equal to the command line's summary.json apart from
//!   `wall_seconds`, and `hops.counted` equal to hops.csv's.
//!
//! Both findings below were ignored tests that failed; fixed the same day (session 19), their
//! tests run: the threshold is 100 contacts (measured between the longest streak of pairs that
//! part, 6 contacts, and the shortest chatters, 31; `LASTING_CONTACT` in src/sim/records.rs),
//! up to 1 000 lasting contacts are listed (20 left the 66-grain scene's pinned pair unlisted),
//! and the note says "the N hops that overlap it and would otherwise be counted".
//!
//! Finding (`lasting_note_counts_the_hops_that_overlap`): the stderr note
//! says "so the N hops that overlap it are in hops.csv with counted = false" (src/main.rs:1196),
//! but N is `hops_in_lasting_contacts`, the hops the rule would have counted that the contact
//! took out (33 204 in the pinned scene at 7.4575e-4 s), while 40 671 rows overlap it (the
//! chatter's relaunched hops, 3 778, and the first hops too; at 1 ms: 109 636 said, 135 009
//! overlapping, every row of the run); a user who checks the note against hops.csv finds 7 467
//! more. At this branch's base src/sim/records.rs:253 documented the counter the same way
//! ("Hops whose flight overlaps a lasting contact of their grain"); main corrected that doc and
//! docs/model.md:1313 meanwhile (fb3276b, "hops the hop rule would count that it took out"),
//! but not the note, and README.md:194-197 still reads the same way.
//!
//! Finding (`sub_threshold_pinned_chatter_is_not_in_the_statistics`): the
//! 1 000-contact threshold misses shorter pinned chatters, whose bounces are again the run's
//! statistics with no note, trial 19's symptom (docs/model.md:1320-1325). Trial 19's mixed
//! scene at `seed = 4`: grain 21 (0.5 mm) pinned under grain 6 (2 cm), 769 contacts, the last
//! ~700 within 1 ns; `lasting_contacts` 0, no note; 683 of the 708 counted hops are its hops of
//! 1e-14 to 1e-9 s and `stats.sh_over_d.median` is 5.75e-10. Seeds 1-3 and 5-19 of the same
//! scene: no counted hop under 1 ns (0 to 4 lasting contacts each, 12 to 29 counted hops). Also 66 grains (the same two sizes, 2 cm apart, 0.3 s, seed 5): 493 of
//! the 522 counted hops from a 549-contact streak of grains 42 and 61 (median 6.0e-10), beside
//! 14 lasting contacts; 1 and 4 threads the same bytes there.
//!
//! Noted, not findings: the light pair's chatter costs about
//! 140 µs of wall time a contact (26 s for 184 943), ten times the pinned scene's 13 µs
//! (docs/model.md:1345 states 13 µs for the pinned scene only): 218 dopri5 steps a contact, the
//! integrator's work (40 million steps), not the bookkeeping that was fixed today. Before
//! reinstalling the bindings from this worktree, the venv's older bindings gave the pinned
//! scene's 33 204 chatter hops as `counted` and took 18 s: a stale install, not the code.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

mod common;
use common::cli::{
    bin, f, is_contact_hop, ok, rows, run_threads, run_within, s, saltation, stderr, summary,
    write, Row,
};

/// The pinned pair of trial 19 (a 2 cm grain descending on a 0.5 mm grain) at `x`, released at
/// `t0`.
fn pinned_pair(x: f64, t0: f64) -> String {
    format!(
        "[[grains.release.grain]]\nt = {t0:?}\nx = {x:?}\nheight = 0.0435\nu = 1.554497\n\
         w = -0.496535\ndiameter = 0.02\ndensity = 2650.0\n[[grains.release.grain]]\n\
         t = {t0:?}\nx = {:?}\nheight = 0.018\nu = 0.899758\nw = 0.260493\n\
         diameter = 0.0005\ndensity = 1080.0\n",
        x + 0.000368
    )
}

/// Trial 11's light pair (10 µm, s = 1.01, the scene's grains) at `x`.
fn light_pair(x: f64) -> String {
    format!(
        "[[grains.release.grain]]\nt = 0.0\nx = {x:?}\nheight = 1.0\n\
         [[grains.release.grain]]\nt = 0.0\nx = {:?}\nheight = 0.2\n",
        x + 3e-5
    )
}

/// `[integrator]` of a method name (fixed steps of 1e-5 s for rk4 and verlet).
fn integrator(method: &str) -> String {
    match method {
        "rk4" | "verlet" => format!("[integrator]\nmethod = \"{method}\"\ndt = 1e-5\n"),
        m => format!("[integrator]\nmethod = \"{m}\"\n"),
    }
}

/// The pinned scene: its pair alone, `duration` s, under `method`.
fn pinned_scene(duration: f64, method: &str) -> String {
    format!(
        "seed = 5\nduration = {duration:?}\n[flow]\nshear_velocity = 0.15\ndepth = 0.2\n\
         [grains]\ndiameter = 0.006\ndensity = 1080.0\n[grains.release]\nschedule = \"list\"\n\
         {}[bed]\ndiameter = 0.006\n[collision]\nmodel = \"geometric\"\nbeta_max = 1.0\n{}",
        pinned_pair(0.0, 0.0),
        integrator(method)
    )
}

/// The light scene: `pairs` light pairs 1 mm apart (and, with `pinned`, a pinned pair at
/// x = 1 m released at t = 6.2 ms), `duration` s.
fn light_scene(pairs: usize, pinned: bool, duration: f64) -> String {
    let mut g: String = (0..pairs).map(|k| light_pair(k as f64 * 1e-3)).collect();
    if pinned {
        g += &pinned_pair(1.0, 0.0062);
    }
    format!(
        "seed = 1\nduration = {duration:?}\n[flow]\nshear_velocity = 0.0023\n[grains]\n\
         diameter = 1e-5\ndensity = 1010.0\n[grains.release]\nschedule = \"list\"\n{g}\
         [collision]\nmodel = \"geometric\"\nbeta = \"constant\"\nbeta_constant = 1.0\n"
    )
}

/// Trial 19's mixed scene (24 grains, 2 cm of s = 2.65 and 0.5 mm of s = 1.08 alternating,
/// three heights, columns 3.6 cm apart, 0.6 s, geometric, β ≤ 1).
fn mixed_scene(method: &str) -> String {
    let mut g = String::new();
    for i in 0..24 {
        let (d, r) = if i % 2 == 0 {
            (0.02, 2650.0)
        } else {
            (0.0005, 1080.0)
        };
        g += &format!(
            "[[grains.release.grain]]\nt = 0.0\nx = {:?}\nheight = {:?}\ndiameter = {d:?}\ndensity = {r:?}\n",
            (i / 3) as f64 * 0.036,
            [0.5, 2.0, 3.5][i % 3]
        );
    }
    let integ = match method {
        "rk4" | "verlet" => format!("[integrator]\nmethod = \"{method}\"\ndt = 1e-4\n"),
        m => format!("[integrator]\nmethod = \"{m}\"\nrtol = 1e-6\n"),
    };
    format!(
        "seed = 5\nduration = 0.6\n[flow]\nshear_velocity = 0.15\ndepth = 0.2\n[grains]\n\
         diameter = 0.006\ndensity = 1080.0\n[grains.release]\nschedule = \"list\"\n{g}\
         [bed]\nmodel = \"stochastic\"\ndiameter = 0.006\n[collision]\nmodel = \"geometric\"\n\
         beta_max = 1.0\n{integ}"
    )
}

fn is_true(r: &Row, k: &str) -> bool {
    r[k] == "true"
}

fn u(v: &serde_json::Value) -> u64 {
    v.as_u64().unwrap_or_else(|| panic!("not a count: {v}"))
}

fn fl(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// The streaks of 100 or more collisions of one pair (`LASTING_CONTACT`; 1 000 until this
/// trial's finding), each within 1 ms of the one before, from collisions.csv alone: `(a, b,
/// t_first, t_last, collisions, t_100th)`.
fn streaks_from_csv(colls: &[Row]) -> Vec<(u64, u64, f64, f64, u64, f64)> {
    let mut by_pair: BTreeMap<(u64, u64), Vec<f64>> = BTreeMap::new();
    for r in colls {
        let (a, b): (u64, u64) = (r["a"].parse().unwrap(), r["b"].parse().unwrap());
        by_pair
            .entry((a.min(b), a.max(b)))
            .or_default()
            .push(f(r, "t"));
    }
    let mut out = Vec::new();
    for ((a, b), mut ts) in by_pair {
        ts.sort_by(f64::total_cmp);
        let mut start = 0;
        for i in 1..=ts.len() {
            if i == ts.len() || ts[i] - ts[i - 1] > 1e-3 {
                let n = (i - start) as u64;
                if n >= 100 {
                    out.push((a, b, ts[start], ts[i - 1], n, ts[start + 99]));
                }
                start = i;
            }
        }
    }
    // In the order they became lasting (their 100th contact).
    out.sort_by(|x, y| x.5.total_cmp(&y.5));
    out
}

/// What `check_run` found, for the callers' own checks.
struct Checked {
    sum: serde_json::Value,
    hops: Vec<Row>,
    counted: u64,
    /// Rows the hop rule counts and the file does not.
    taken: u64,
}

/// Runs `scene` into `out` (it must succeed within `secs`) and checks its records against each
/// other (the module doc's list); returns them.
fn run_and_check(dir: &Path, name: &str, text: &str, secs: u64) -> Checked {
    let scene = write(dir, &format!("{name}.toml"), text);
    let out = dir.join(name);
    let o = run_within(&scene, &out, secs)
        .unwrap_or_else(|| panic!("{name}: still running after {secs} s"));
    ok(&o);
    check_out(name, &out, &stderr(&o))
}

/// The checks of `run_and_check` on a finished run's folder and stderr.
fn check_out(name: &str, out: &Path, err: &str) -> Checked {
    let sum = summary(out);
    let c = &sum["collisions"];
    let list = c["lasting_contact_list"].as_array().unwrap().clone();
    let n_lasting = u(&c["lasting_contacts"]);
    assert_eq!(
        list.len() as u64,
        n_lasting.min(1000),
        "{name}: the first 1 000 listed"
    );
    let complete = list.len() as u64 == n_lasting;
    let hops = rows(&out.join("hops.csv"));
    let colls = rows(&out.join("collisions.csv"));
    assert_eq!(u(&sum["counters"]["hops"]), hops.len() as u64, "{name}");
    assert_eq!(u(&c["count"]), colls.len() as u64, "{name}");
    // Each row: the hop rule and the listed spans (only decidable when all are listed).
    let (mut counted, mut taken) = (0u64, 0u64);
    let mut per = vec![0u64; list.len()];
    for r in &hops {
        let rule = f(r, "hop") >= 3.0
            && !is_true(r, "relaunched")
            && !is_true(r, "cut")
            && !is_contact_hop(r, &sum);
        let p: u64 = r["particle"].parse().unwrap();
        let (t0, t1) = (f(r, "t_takeoff"), f(r, "t_impact"));
        let hit = list.iter().position(|l| {
            (u(&l["a"]) == p || u(&l["b"]) == p)
                && t1 > fl(&l["t_first"])
                && t0 <= fl(&l["t_last"]) + 1e-3
        });
        if complete {
            assert_eq!(
                is_true(r, "counted"),
                rule && hit.is_none(),
                "{name}: {r:?}"
            );
        } else if hit.is_some() {
            assert!(!is_true(r, "counted"), "{name}: {r:?}");
        }
        if let (true, Some(k)) = (rule, hit) {
            per[k] += 1;
        }
        if rule && !is_true(r, "counted") {
            assert!(
                n_lasting > 0,
                "{name}: not counted, no lasting contact: {r:?}"
            );
        }
        counted += u64::from(is_true(r, "counted"));
        taken += u64::from(rule && !is_true(r, "counted"));
    }
    assert_eq!(u(&c["hops_in_lasting_contacts"]), taken, "{name}");
    for (k, l) in list.iter().enumerate() {
        assert_eq!(u(&l["hops_not_counted"]), per[k], "{name}: entry {k} {l}");
    }
    assert_eq!(u(&sum["counters"]["hops_counted"]), counted, "{name}");
    assert_eq!(u(&sum["stats"]["sh_over_d"]["n"]), counted, "{name}");
    assert_eq!(u(&sum["stats_physical"]["sh"]["n"]), counted, "{name}");
    // Each entry's collisions against collisions.csv, and the lasting contacts recomputed from
    // collisions.csv alone (all contacts here are collisions: touches would not be rows).
    let streaks = streaks_from_csv(&colls);
    assert_eq!(
        streaks.len() as u64,
        n_lasting,
        "{name}: streaks of 100 in collisions.csv"
    );
    for (k, l) in list.iter().enumerate() {
        let (a, b) = (u(&l["a"]), u(&l["b"]));
        let (tf, tl) = (fl(&l["t_first"]), fl(&l["t_last"]));
        let in_span = colls
            .iter()
            .filter(|r| {
                let (x, y): (u64, u64) = (r["a"].parse().unwrap(), r["b"].parse().unwrap());
                (x.min(y), x.max(y)) == (a, b) && (tf..=tl).contains(&f(r, "t"))
            })
            .count() as u64;
        assert_eq!(u(&l["collisions"]), in_span, "{name}: entry {k} {l}");
        assert_eq!(
            u(&l["contacts"]),
            in_span,
            "{name}: entry {k} (no touches here)"
        );
        let st = streaks[k];
        assert_eq!(
            (st.0, st.1, st.2, st.3, st.4),
            (a, b, tf, tl, in_span),
            "{name}: entry {k} against collisions.csv's streaks (in the order they became lasting)"
        );
    }
    // The note on stderr.
    if n_lasting > 0 {
        let l = &list[0];
        let head = format!(
            "note: {n_lasting} lasting contact{} (the first: grains {} and {}, {} contacts from t = {:.7} to {:.7} s)",
            if n_lasting == 1 { "" } else { "s" },
            u(&l["a"]),
            u(&l["b"]),
            u(&l["contacts"]),
            fl(&l["t_first"]),
            fl(&l["t_last"])
        );
        assert!(err.contains(&head), "{name}: {head}\n{err}");
        // (the number the note gives, whatever its wording: `lasting_note_counts_the_hops_that_overlap`)
        assert!(err.contains(&format!(" {taken} hops ")), "{name}: {err}");
    } else {
        assert!(!err.contains("lasting"), "{name}: {err}");
    }
    Checked {
        sum,
        hops,
        counted,
        taken,
    }
}

/// docs/model.md:1308-1319 (a streak of 1 000 contacts is a lasting contact, reported also
/// when "the run's end comes first"; its grains' overlapping hops `counted = false`) and
/// README.md:192-197, under every method of README.md "The integrators". Done: the pinned
/// scene ended mid-chatter (7.4575e-4 s) under dopri5, dop853, rodas, auto, rk4 and verlet
/// (dt 1e-5). Expected and seen: one lasting contact of grains 0 and 1, the records
/// consistent (`check_out`), more than 30 000 hops taken out, none counted shorter than 1 ns.
#[test]
fn mid_chatter_records_agree_under_every_integrator() {
    let tmp = tempfile::tempdir().unwrap();
    for m in ["dopri5", "dop853", "rodas", "auto", "rk4", "verlet"] {
        let c = run_and_check(tmp.path(), m, &pinned_scene(7.4575e-4, m), 20);
        let col = &c.sum["collisions"];
        assert_eq!(u(&col["lasting_contacts"]), 1, "{m}");
        let l = &col["lasting_contact_list"][0];
        assert_eq!((u(&l["a"]), u(&l["b"])), (0, 1), "{m}");
        // (Since trial 21 most of the chatter's bounces are contact hops, not counted before the
        // lasting contact takes any: the bounces themselves are counted here.)
        let bounces = c
            .hops
            .iter()
            .filter(|r| !is_true(r, "counted") && f(r, "duration") < 1e-9)
            .count();
        assert!(bounces > 30_000, "{m}: {bounces} bounces not counted");
        assert_eq!(c.sum["integrator"]["method"], m, "{m}");
        for r in c.hops.iter().filter(|r| is_true(r, "counted")) {
            assert!(f(r, "duration") > 1e-9, "{m}: {r:?}");
        }
    }
}

/// docs/model.md:1321-1328 ("125 948 times from t = 0.42699 to 0.42724 s"; "Now the run counts
/// 19 hops ..., reports 2 lasting contacts (the second a pair 0–21, 5 569 contacts, whose only
/// overlapping counted hop is that same one) and 112 448 hops taken out") and README.md:160-163 (`stats` "of the
/// counted hops"). Done: trial 19's mixed scene under dopri5 (the documented one) and rodas.
/// Expected and seen: dopri5's numbers as documented; the records consistent; the summary's
/// SH/D mean, median and maximum recomputed from the counted rows (each hop over its own
/// grain's D).
#[test]
fn mixed_scene_counts_as_documented() {
    let tmp = tempfile::tempdir().unwrap();
    for m in ["dopri5", "rodas"] {
        let c = run_and_check(tmp.path(), &format!("mixed-{m}"), &mixed_scene(m), 20);
        let col = &c.sum["collisions"];
        if m == "dopri5" {
            assert_eq!(c.counted, 19);
            // 112 448 until trial 21's contact hops, which take out all but 6 before the
            // lasting contacts do (docs/model.md §5.2).
            assert_eq!(c.taken, 6);
            assert_eq!(u(&col["lasting_contacts"]), 2);
            let first = &col["lasting_contact_list"][0];
            assert_eq!((u(&first["a"]), u(&first["b"])), (0, 23), "{first}");
            // docs/model.md:1322-1323: "125 948 times from t = 0.42699 to 0.42724 s".
            assert_eq!(u(&first["contacts"]), 125_948, "{first}");
            assert!((fl(&first["t_first"]) - 0.42699).abs() < 5e-6, "{first}");
            assert!((fl(&first["t_last"]) - 0.42724).abs() < 5e-6, "{first}");
            let second = &col["lasting_contact_list"][1];
            assert_eq!((u(&second["a"]), u(&second["b"])), (0, 21), "{second}");
            // docs/model.md:1327: "5 569 contacts, whose only overlapping counted hop is that
            // same one".
            assert_eq!(u(&second["contacts"]), 5569, "{second}");
            assert_eq!(u(&second["hops_not_counted"]), 1, "{second}");
        }
        assert!(u(&col["lasting_contacts"]) >= 1, "{m}");
        let mut x: Vec<f64> = c
            .hops
            .iter()
            .filter(|r| is_true(r, "counted"))
            .map(|r| {
                let d = if r["particle"].parse::<u64>().unwrap() % 2 == 0 {
                    0.02
                } else {
                    0.0005
                };
                f(r, "sh") / d
            })
            .collect();
        x.sort_by(f64::total_cmp);
        let st = &c.sum["stats"]["sh_over_d"];
        let mean = x.iter().sum::<f64>() / x.len() as f64;
        let n = x.len();
        let median = if n % 2 == 1 {
            x[n / 2]
        } else {
            (x[n / 2 - 1] + x[n / 2]) / 2.0
        };
        assert!((fl(&st["mean"]) - mean).abs() <= 1e-12 * mean, "{m}: {st}");
        assert!(
            (fl(&st["median"]) - median).abs() <= 1e-12 * median,
            "{m}: {st}"
        );
        assert_eq!(fl(&st["max"]), x[n - 1], "{m}: {st}");
    }
}

/// docs/model.md §5.2 (`lasting_contact_list`: the first 1 000; 20 in the trial, when this
/// scene listed none of the pair that took its hops: the limit was raised), src/sim/records.rs
/// (`lasting_contacts`: "all are counted"), README.md:195 (the stderr note), and
/// determinism over threads (README.md "no choice of either changes a byte"; the parallel
/// path from 64 grains). Done: 32 light pairs 1 mm apart plus one pinned pair released at
/// 6.2 ms (66 grains), 6.92 ms a grain, with 1, 2 and 4 threads. Expected and seen: 33 lasting
/// contacts, all listed (32 light pairs with no hops, and the pinned pair, the last, with
/// them all), `hops_in_lasting_contacts` = the rows the rule counts and the file does not
/// (> 100 000); the same bytes
/// of hops.csv and collisions.csv, and the same summary.json apart from `wall_seconds`.
#[test]
fn more_than_twenty_lasting_contacts_under_three_thread_counts() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = write(tmp.path(), "many.toml", &light_scene(32, true, 0.00692));
    let mut outs: Vec<PathBuf> = Vec::new();
    for th in ["1", "2", "4"] {
        let out = tmp.path().join(format!("out{th}"));
        let o = run_threads(&scene, &out, th);
        ok(&o);
        let c = check_out(&format!("threads {th}"), &out, &stderr(&o));
        let col = &c.sum["collisions"];
        assert_eq!(u(&col["lasting_contacts"]), 33, "{th}");
        let list = col["lasting_contact_list"].as_array().unwrap();
        assert_eq!(list.len(), 33);
        let light: u64 = list[..32].iter().map(|l| u(&l["hops_not_counted"])).sum();
        assert_eq!(light, 0, "the light pairs never land");
        assert_eq!(
            u(&list[32]["hops_not_counted"]),
            c.taken,
            "the pinned pair's"
        );
        let bounces = c
            .hops
            .iter()
            .filter(|r| !is_true(r, "counted") && f(r, "duration") < 1e-9)
            .count();
        assert!(bounces > 100_000, "{th}: {bounces} bounces not counted");
        assert_eq!(c.counted, u(&c.sum["counters"]["hops_counted"]));
        outs.push(out);
    }
    let bytes = |o: &Path, f: &str| std::fs::read(o.join(f)).unwrap();
    let sum_no_wall = |o: &Path| {
        let mut v = summary(o);
        v["counters"]
            .as_object_mut()
            .unwrap()
            .remove("wall_seconds");
        v
    };
    for o in &outs[1..] {
        for f in ["hops.csv", "collisions.csv"] {
            assert!(
                bytes(&outs[0], f) == bytes(o, f),
                "{f} differs: {}",
                o.display()
            );
        }
        assert_eq!(sum_no_wall(&outs[0]), sum_no_wall(o), "{}", o.display());
    }
}

/// README.md:266-282 (`merge`'s runs.csv: "every number of its summary by dotted name") and
/// docs/model.md:1313-1316 (the list "an array, which a sweep's merge leaves out of
/// `runs.csv`, whose columns get the two counts"). Done: a sweep of the pinned scene over
/// `duration = [7.4575e-4, 7.0e-4]` × seeds 5, 6, merged; each run's `scene.toml` rerun.
/// Expected and seen: runs.csv's `collisions.lasting_contacts` and
/// `collisions.hops_in_lasting_contacts` equal each run's summary.json, no column of the list,
/// points.csv has their means; the rerun gives the same counts; at 7.0e-4 s no lasting contact.
#[test]
fn sweep_over_lasting_contacts_merges_their_counts() {
    let tmp = tempfile::tempdir().unwrap();
    write(tmp.path(), "pin.toml", &pinned_scene(7.4575e-4, "dopri5"));
    let sw = write(
        tmp.path(),
        "sw.toml",
        "base = \"pin.toml\"\nseeds = [5, 6]\n[axes]\nduration = [7.4575e-4, 7.0e-4]\n",
    );
    let dir = tmp.path().join("sw");
    ok(&saltation(&["sweep", s(&sw), "--out", s(&dir)]));
    ok(&saltation(&["merge", s(&dir)]));
    let head = std::fs::read_to_string(dir.join("runs.csv")).unwrap();
    let head = head.lines().next().unwrap();
    assert!(!head.contains("lasting_contact_list"), "{head}");
    let pts = std::fs::read_to_string(dir.join("points.csv")).unwrap();
    assert!(
        pts.lines()
            .next()
            .unwrap()
            .split(',')
            .any(|c| c == "collisions.lasting_contacts"),
        "points.csv"
    );
    let runs = rows(&dir.join("runs.csv"));
    assert_eq!(runs.len(), 4);
    let mut with = 0;
    for r in &runs {
        assert_eq!(r["status"], "ok", "{r:?}");
        let rd = dir.join("runs").join(&r["id"]);
        let sum = summary(&rd);
        let c = &sum["collisions"];
        for k in ["lasting_contacts", "hops_in_lasting_contacts", "count"] {
            assert_eq!(
                r[&format!("collisions.{k}")].parse::<u64>().unwrap(),
                u(&c[k]),
                "{k}: {r:?}"
            );
        }
        assert_eq!(
            r["counters.hops_counted"].parse::<u64>().unwrap(),
            u(&sum["counters"]["hops_counted"])
        );
        with += u64::from(u(&c["lasting_contacts"]) > 0);
        if f(r, "duration") == 7.0e-4 {
            assert_eq!(u(&c["lasting_contacts"]), 0, "{r:?}");
        }
        let again = tmp.path().join(format!("again-{}", r["id"]));
        ok(&saltation(&[
            "run",
            s(&rd.join("scene.toml")),
            "--out",
            s(&again),
        ]));
        assert_eq!(summary(&again)["collisions"], *c, "{}", r["id"]);
    }
    assert_eq!(with, 2, "both seeds meet the chatter at 7.4575e-4 s");
}

/// README.md:152-159 ("Ctrl-C stops it cleanly"; "A process killed with SIGKILL can leave a
/// hidden staging folder; it is never an output, and the next run into the same `DIR`
/// removes it"). Done: the light pair run into a folder that holds an earlier run's set
/// (the same pair, 6.9 ms: one lasting contact), killed 2 s into its chatter (its
/// 184 943 contacts take 26 s) with SIGKILL, then again with SIGINT, then the short scene
/// rerun into the folder. Expected and seen: the earlier set byte for byte after each kill;
/// SIGINT exits 130 saying the folder was left as it was; the rerun succeeds, its records
/// consistent, and no staging folder is left beside the folder.
#[test]
fn a_run_killed_in_a_chatter_leaves_the_previous_set() {
    let tmp = tempfile::tempdir().unwrap();
    let short = write(tmp.path(), "short.toml", &light_scene(1, false, 0.0069));
    let long = write(tmp.path(), "long.toml", &light_scene(1, false, 0.02));
    let out = tmp.path().join("out");
    ok(&saltation(&["run", s(&short), "--out", s(&out)]));
    let files = ["summary.json", "hops.csv", "collisions.csv"];
    let before: Vec<Vec<u8>> = files
        .iter()
        .map(|f| std::fs::read(out.join(f)).unwrap())
        .collect();
    assert_eq!(u(&summary(&out)["collisions"]["lasting_contacts"]), 1);
    for sig in ["KILL", "INT"] {
        let child = bin()
            .args(["run", s(&long), "--out", s(&out)])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_secs(2));
        let st = std::process::Command::new("kill")
            .args(["-s", sig, &child.id().to_string()])
            .status()
            .unwrap();
        assert!(st.success());
        let t = Instant::now();
        let o = child.wait_with_output().unwrap();
        assert!(t.elapsed() < Duration::from_secs(3), "{sig}: slow to stop");
        if sig == "INT" {
            assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
            assert!(stderr(&o).contains("interrupted"), "{}", stderr(&o));
        }
        for (f, b) in files.iter().zip(&before) {
            assert!(
                std::fs::read(out.join(f)).unwrap() == *b,
                "{sig}: {f} changed"
            );
        }
    }
    let o = saltation(&["run", s(&short), "--out", s(&out)]);
    ok(&o);
    check_out("rerun", &out, &stderr(&o));
    let left: Vec<String> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("staging"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

/// docs/model.md:1310-1311 ("the pair parts, as trial 11's light pair does") and
/// docs/model.md:1299-1301 (it "chatters 184 943 times in 1.6 ms and then comes apart").
/// Done: the light pair, 20 ms. Expected and seen: one lasting contact of 184 943 contacts
/// and collisions, its span 6.724-8.373 ms, ended before the run (so parted), 0 hops.
/// Ignored for its 26 s of wall time only (not a finding).
#[test]
#[ignore = "26 s of wall time only; passes (run with --ignored)"]
fn light_pair_parts_and_is_reported() {
    let tmp = tempfile::tempdir().unwrap();
    let c = run_and_check(tmp.path(), "light", &light_scene(1, false, 0.02), 120);
    let l = &c.sum["collisions"]["lasting_contact_list"][0];
    assert_eq!(u(&l["contacts"]), 184_943, "{l}");
    assert!((fl(&l["t_first"]) - 6.7242e-3).abs() < 1e-7, "{l}");
    assert!((fl(&l["t_last"]) - 8.3730e-3).abs() < 1e-7, "{l}");
    assert!(fl(&l["t_last"]) + 1e-3 < 0.02);
}

/// Finding. The note of src/main.rs:1196 ("so the N hops that overlap it are in hops.csv with
/// counted = false"), README.md:194-197 ("says so on stderr and in ...
/// `hops_in_lasting_contacts` ..., and its grains' hops that overlap it are not counted"); at
/// this branch's base also src/sim/records.rs:253 (since corrected on main, fb3276b). Done: the pinned
/// scene, dopri5, 7.4575e-4 s (and by hand 1 ms: the note says 109 636, all 135 009 rows
/// overlap). Expected: N (and `hops_in_lasting_contacts`) the number of rows whose flight
/// overlaps the listed span. Seen: N = 33 204 of the 40 671 rows that overlap it: N counts only
/// the hops the rule would have counted (docs/model.md:1328 "112 448 hops taken out" says
/// so); the relaunched hops (3 778) and the first hops, also in the chatter, are left out of
/// the number the note calls the hops that overlap it. Passes when the note's number is the
/// overlapping rows, or the note no longer calls its number "the hops that overlap" it.
#[test]
fn lasting_note_counts_the_hops_that_overlap() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = write(tmp.path(), "pin.toml", &pinned_scene(7.4575e-4, "dopri5"));
    let out = tmp.path().join("out");
    let o = saltation(&["run", s(&scene), "--out", s(&out)]);
    ok(&o);
    let err = stderr(&o);
    let sum = summary(&out);
    let list = sum["collisions"]["lasting_contact_list"]
        .as_array()
        .unwrap()
        .clone();
    assert_eq!(list.len(), 1);
    let overlapping = rows(&out.join("hops.csv"))
        .iter()
        .filter(|r| {
            let p: u64 = r["particle"].parse().unwrap();
            list.iter().any(|l| {
                (u(&l["a"]) == p || u(&l["b"]) == p)
                    && f(r, "t_impact") > fl(&l["t_first"])
                    && f(r, "t_takeoff") <= fl(&l["t_last"]) + 1e-3
            })
        })
        .count();
    // (Since the fix the note says "the N hops that overlap it and would otherwise be
    // counted": N is then the overlapping rows that the hop rule counts.)
    let qualified = err.contains("hops that overlap it and would otherwise be counted");
    let overlapping = if qualified {
        rows(&out.join("hops.csv"))
            .iter()
            .filter(|r| {
                let p: u64 = r["particle"].parse().unwrap();
                f(r, "hop") >= 3.0
                    && !is_true(r, "relaunched")
                    && !is_true(r, "cut")
                    && !is_contact_hop(r, &sum)
                    && list.iter().any(|l| {
                        (u(&l["a"]) == p || u(&l["b"]) == p)
                            && f(r, "t_impact") > fl(&l["t_first"])
                            && f(r, "t_takeoff") <= fl(&l["t_last"]) + 1e-3
                    })
            })
            .count()
    } else {
        overlapping
    };
    assert!(err.contains(" hops that overlap"), "{err}");
    if let Some(i) = err.find(" hops that overlap") {
        let n: usize = err[..i]
            .rsplit(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap_or_else(|_| panic!("{err}"));
        assert_eq!(
            n, overlapping,
            "the note's hops that overlap the lasting contact, against hops.csv's rows that do"
        );
    }
}

/// Finding. docs/model.md:1320-1325 (why hops in a lasting contact are not counted: "a grain
/// pinned between a larger grain and the bed makes a hop of every bounce" ... "the summary's
/// `stats.sh_over_d` was the chatter's (median 5.9e-10) with no note"), README.md:192-197, and
/// the criterion of `tests/trial19.rs::pinned` ("no counted hop shorter than 1 ns"). Done:
/// trial 19's mixed scene (`mixed_scene`) with `seed = 4` instead of 5, dopri5 (0.03 s of wall
/// time). Expected: the pinned grain's bounces not in the statistics, or at least a note.
/// Seen: the 0.5 mm grain 21 pinned under the 2 cm grain 6 collides with it 769 times from
/// t = 0.246133 to 0.246239 s (the last ~700 within 1 ns), under the 1 000 of a lasting
/// contact, so `lasting_contacts` = 0 and no note; its 683 hops of 1e-14 to 1e-9 s are 683
/// of the run's 708 counted hops, and `stats.sh_over_d.median` = 5.75e-10: trial 19's symptom
/// again. (Also at seed 5 with 66 grains, 0.3 s, 2 cm/0.5 mm 2 cm apart: 493 of 522 counted
/// hops from a 549-contact streak of grains 42 and 61, median 6.0e-10, beside 14 lasting
/// contacts.)
#[test]
fn sub_threshold_pinned_chatter_is_not_in_the_statistics() {
    let tmp = tempfile::tempdir().unwrap();
    let text = mixed_scene("dopri5").replacen("seed = 5", "seed = 4", 1);
    let c = run_and_check(tmp.path(), "seed4", &text, 20);
    let short = c
        .hops
        .iter()
        .filter(|r| is_true(r, "counted") && f(r, "duration") <= 1e-9)
        .count();
    let median = fl(&c.sum["stats"]["sh_over_d"]["median"]);
    assert_eq!(
        short, 0,
        "{short} of {} counted hops shorter than 1 ns; lasting contacts {}; median SH/D {median:e}",
        c.counted, c.sum["collisions"]["lasting_contacts"]
    );
    assert!(median > 1e-3, "median SH/D {median:e}");
}
