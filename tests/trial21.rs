//! Trial 21 (18 Dec): a sediment-transport researcher's hands-on trial of today's lasting
//! contacts (README.md:192-197; docs/model.md:810-821, §3.5 "Counted hops"; docs/model.md:1308-1337,
//! §5.2 "Lasting contacts in a run that completes") over random valid colliding scenes, every
//! record of every run checked against the run's other files. Branch base: main at 2996917
//! (f7a33cd: 100 contacts make a lasting contact, `LASTING_CONTACT`; the first 1 000 listed).
//!
//! What was done. Two generators: `random_case` (log-uniform sizes 0.1 mm–5 cm, densities
//! 1 050–8 000, u* from 1.02 × to 15 × each size's u*c, depths or none, 2–200 grains in columns
//! of 1–3 so that they meet, one size or mixed per-grain `diameter`/`density` down to 0.03 ×,
//! staggered releases, both responses, β lognormal (default, uncapped), capped at 1 or 10, or
//! constant, `window_max` 1e-6 s … 1 s, every integrator, both beds, `on_stop = "rest"`,
//! trajectories on or off), and `random_pinned_case` (a 1–5 cm grain descending on a
//! 0.1–0.5 mm grain near the bed, 0–6 more grains, 2–20 ms: chatters). `check_run` checks each
//! run: hop rows = `counters.hops`; counted rows = `counters.hops_counted` =
//! `stats.sh_over_d.n` = `stats_physical.sh.n`; each row's `counted` = `counted_by_rule`
//! (docs/model.md:810-821, :1316-1319); `hops_in_lasting_contacts` = rows the hop rule counts
//! that are not counted (docs/model.md:1313), and each entry's `hops_not_counted` (a row
//! overlapping two entries given to the first); the list's length = min(count, 1 000); each
//! entry's `collisions` = the pair's collisions.csv rows in its span, `contacts` ≥ that and
//! ≥ 100; every collisions.csv streak (each within 1 ms of the one before) of 100 or more
//! inside a listed entry; the stderr note iff a lasting contact; `stats.sh_over_d` mean and max
//! from the counted rows; every collision row's momentum (m·u, m·w before = after) and
//! `ke_before`, φ against Eq. 12 (paper response); each hop's `pair_collisions` against
//! collisions.csv and Σ ≤ 2 × count (README.md:166-170); `per_grain_second` = 2·count/(n·T)
//! (README.md:188-191; ≥ with grains at rest); collisions.csv in non-decreasing t and each
//! grain's hops 0, 1, 2, … in order (docs/model.md:846-848); SH against the trajectory samples.
//!
//! By hand (outside the suite): 578 scenes run and checked by `check_run` (random_case: 311
//! ran, 17 with lasting contacts, one with 185 of them and 1 042 317 collisions; 70 stopped with exit 1,
//! all either a grain released onto one in flight or the documented β > 1 runaway; 41 still
//! running after 10-30 s and skipped (those looked at: 24-200 grains over 2 s under fixed steps
//! of 1e-5 s or Rodas, or `window_max` 1 s); random_pinned_case: 267 ran, 19 with
//! lasting contacts, up to 494 136 contacts; seeds 100-146 again with the entries'
//! `hops_not_counted` check), no inconsistency in any of them. Threads: 12
//! scenes of 64, 100 and 200 grains (`mixed`, seeds 1 and 7, default windows and 2e-6 s, 1-8
//! lasting contacts, up to 116 530 hops taken out) under 1 and 4 threads: byte-identical
//! hops.csv, collisions.csv and summary.json (but `wall_seconds`), 24 runs; and pinned seeds
//! 17, 74, 139, 144 and 162 (1-4 lasting contacts) alone (serial) and with 64 grains 10 m away
//! (parallel), 1 and 4 threads: the same bytes for their own grains, 20 runs. Bad input: window_max
//! −1e-3, 0, 1e-7, 2, NaN, "5ms"; beta_max NaN, −1; beta_constant NaN; beta_mu_ln NaN;
//! beta_sigma_ln −1; max_collisions 0, 10⁹ + 1; a misspelt key: one line naming field, value
//! and range, exit 1, nothing written.
//!
//! Held (the tests below that run): the fixed-seed samples of both generators; 1, 2 and 4
//! threads on 66 grains; 63 (serial) and 64 grains (parallel path, the 64th 50 m away) the
//! same bytes for the 63; `window_max` 1e-6, 2e-4, 5e-3 and 1 s each self-consistent with the
//! same lasting pairs and the first collision within the locator's 1e-13 (|t| + 1) s
//! (docs/model.md:989); grains that never meet the same bytes under every window; a lasting
//! contact that becomes one in the run's last nanosecond reported; grains released inside a
//! chatter keep their rows (1, 2 threads, 2 µs windows); `max_collisions` 99 / 100 / 500
//! mid-chatter: the budget error, with "in a lasting contact: grains 0 and 1 collided N
//! times" from 100 on (docs/model.md:1291-1300), the previous output set untouched; resting
//! grains take no collision after they rest (docs/model.md:1427).
//!
//! Findings (ignored tests that failed; fixed the same day, session 19, and their tests run:
//! a hop with a collision in it shorter than 1e-4 √(D/g) is a contact hop, not counted,
//! `HopRecord::is_contact_hop`; the docs' numbers were already fixed in a0d3362):
//! - `a_short_pinned_chatter_is_not_in_the_statistics`: an 11.2 mm grain pins a 0.32 mm grain
//!   (2 grains, 2 ms): 15 contacts, no lasting contact, and the fine grain's 10 bounces of
//!   0.04 ps to 68 ns are all 10 counted hops (median SH/D 1.5e-9), against §3.5's reason for
//!   leaving a pinned grain's bounces out (docs/model.md:816-820) and §5.2's (:1320-1322). In
//!   the pinned sweep (seeds 150-300) 5 more of 132 runs without a lasting contact counted such
//!   bounces (1-11 each, after 7-16 contacts).
//! - `a_chatter_cut_short_by_the_runs_end_is_not_in_the_statistics`: trial 19's pinned pair
//!   ended at 7.457048e-4 s, 0.6 ns into its chatter: 53 contacts, no lasting contact, 45
//!   counted hops, 40 under 1 ns; at 7.4570485e-4 s (115 contacts) none is counted. The
//!   statistics depend on where the run ends within a nanosecond.
//! - `the_docs_state_the_lasting_threshold_the_code_uses`: README.md:193, docs/model.md:818,
//!   :1291, :1309, :1333 and python/saltation/__init__.py:246 say 1 000 contacts and
//!   docs/model.md:1314 "the first 20"; the code makes a lasting contact at 100 (a run shows
//!   one of 115) and lists 1 000. Fixed on main meanwhile (a0d3362, after this branch's base):
//!   main's files have none of these phrases, so the test passes once merged.
//!
//! main's a0d3362 also adds to docs/model.md:1318-1319 "A chatter shorter than 100 contacts is
//! not caught (none was seen that made hops)": the first two findings are such chatters that
//! made hops, and the counted ones at that.
//!
//! Noted, not findings (no doc line promises otherwise): the bytes depend on `window_max`
//! (the first contact of `mixed(66)` moves 3.8e-14 s, within the locator's tolerance, and the
//! chatter amplifies it: 24 838 to 25 867 collisions, 3 or 4 lasting contacts at 64 grains,
//! seed 7), and on `duration` (the pinned pair's first contact at 4.874892027e-4 s for 0.746 ms,
//! 4.874892156e-4 s for 1 ms: 1.3e-11 s, velocities 2.6e-8 apart; the steps before it differ).
//! `window_max` at its maximum, 1 s, cost 80 × the time and 38 × the memory of the default on
//! `random_case(4, true)` (70 grains, Verlet dt 1e-5, 0.8 s: 139 s and 686 MB against 1.75 s and 18 MB,
//! the same hops.csv), 53 × on 20 C-3 grains (22.3 s against 0.42 s); docs/model.md:1419-1425
//! warns only that a long window can miss a grazing contact, and src/scene/limits.rs:140 calls
//! the range "one Zeno window to a few hops".

use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::cli::{
    bin, counted_by_rule, f, in_lasting_contact, is_contact_hop, rows, s, stderr, summary, write,
    Row,
};

/// The lasting-contact threshold of the code (src/sim/records.rs `LASTING_CONTACT`).
const LASTING: usize = saltation::sim::LASTING_CONTACT as usize;

fn uz(r: &Row, k: &str) -> usize {
    r[k].parse().unwrap()
}

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn pick<T: Copy>(&mut self, v: &[T]) -> T {
        v[(self.next() * v.len() as f64) as usize % v.len()]
    }
}

/// One random scene and what its checks need.
struct Case {
    text: String,
    diameters: Vec<f64>,
    traj: bool,
    dt_out: f64,
    coarse: bool,
}

/// A random valid colliding scene over the documented ranges (what trial 11's generator does
/// not draw: log-uniform sizes 0.1 mm–5 cm, u* from 1.02 × to 15 × the grain's u*c, per-grain
/// densities, 2–200 grains packed in columns so that they meet, staggered releases, the
/// lognormal β default, `window_max` from 1e-6 s to its maximum 1 s, `on_stop = "rest"`,
/// trajectories on or off).
fn random_case(seed: u64, big: bool) -> Case {
    let mut r = Lcg(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x2121);
    let d = 10f64.powf(-4.0 + r.next() * (0.05f64.log10() + 4.0));
    let rho = r.pick(&[1050.0, 1080.0, 1500.0, 2650.0, 8000.0]);
    let us = (common::ucrit(d, rho) * r.pick(&[1.02, 1.3, 2.0, 5.0, 15.0])).min(10.0);
    let n = if big {
        r.pick(&[2usize, 3, 6, 12, 24, 70, 200])
    } else {
        r.pick(&[2usize, 3, 6, 12])
    };
    let mixed = r.next() < 0.5;
    let mut grains = Vec::new();
    for _ in 0..n {
        if mixed {
            let gd = (d * r.pick(&[0.03, 0.3, 1.0, 1.0, 2.5])).clamp(1e-4, 0.05);
            grains.push((gd, r.pick(&[1080.0, rho, 2650.0])));
        } else {
            grains.push((d, rho));
        }
    }
    let dmax = grains.iter().map(|g| g.0).fold(0.0, f64::max);
    let crest = 0.2 * d;
    let depth = if r.next() < 0.6 {
        Some(dmax * r.pick(&[8.0, 20.0, 50.0]) + crest)
    } else {
        None
    };
    let duration = r.pick(&[0.3, 0.8, 2.0]);
    let mut t = format!("seed = {}\nduration = {duration:?}\n", 1 + seed % 97);
    t += &format!("[flow]\nshear_velocity = {us:?}\n");
    if let Some(h) = depth {
        t += &format!("depth = {h:?}\n");
    }
    t += &format!(
        "[grains]\ndiameter = {d:?}\ndensity = {rho:?}\n[grains.release]\nschedule = \"list\"\n"
    );
    let stagger = r.pick(&[0.0, 0.0, 1e-3, 0.01]);
    let per_col = r.pick(&[1usize, 2, 3]);
    let gap = r.pick(&[1.2, 2.0, 4.0]);
    let mut diameters = Vec::new();
    for (i, &(gd, gr)) in grains.iter().enumerate() {
        let (col, lev) = (i / per_col, i % per_col);
        // heights 1.5 dmax apart within a column, in this grain's D, under the surface
        let h = (0.3 + lev as f64 * 1.6 * dmax / gd + r.next() * 0.2)
            .min(depth.map_or(f64::INFINITY, |h| ((h - crest - gd) / gd - 0.05).max(0.0)));
        t += &format!(
            "[[grains.release.grain]]\nt = {:?}\nx = {:?}\nheight = {h:?}\n",
            i as f64 * stagger,
            col as f64 * gap * dmax + r.next() * 0.1 * dmax
        );
        if mixed {
            t += &format!("diameter = {gd:?}\ndensity = {gr:?}\n");
        }
        diameters.push(gd);
    }
    let bed = r.pick(&["stochastic", "geometric"]);
    t += &format!("[bed]\nmodel = \"{bed}\"\n");
    if r.next() < 0.2 {
        t += "on_stop = \"rest\"\n";
    }
    let cm = r.pick(&["paper", "geometric"]);
    t += &format!("[collision]\nmodel = \"{cm}\"\n");
    match (r.next() * 4.0) as u32 {
        0 => t += "beta_max = 1.0\n",
        1 => t += "beta = \"constant\"\nbeta_constant = 0.9\n",
        2 => t += "beta_max = 10.0\n",
        _ => {} // the lognormal default, uncapped
    }
    let wm = r.pick(&[0.0, 1e-6, 1e-4, 1e-3, 0.05, 1.0]);
    if wm > 0.0 {
        t += &format!("window_max = {wm:?}\n");
    }
    let m = r.pick(&["dopri5", "dop853", "rodas", "auto", "rk4", "verlet"]);
    t += &format!("[integrator]\nmethod = \"{m}\"\n");
    let coarse = if m == "rk4" || m == "verlet" {
        t += "dt = 1e-5\n";
        if m == "verlet" && d < 5e-4 {
            t += "implicit = \"newton\"\n";
        }
        false
    } else {
        let rtol = r.pick(&[1e-8, 1e-6, 1e-4]);
        t += &format!("rtol = {rtol:?}\n");
        rtol > 1e-6
    };
    let traj = r.next() < 0.5 && n <= 24;
    let dt_out = r.pick(&[2e-4, 1e-3]);
    if traj {
        t += &format!("[output]\ntrajectories = true\ndt_out = {dt_out:?}\n");
    }
    Case {
        text: t,
        diameters,
        traj,
        dt_out,
        coarse,
    }
}

/// A random pinned scene: a coarse grain (1–5 cm) released just above a fine one (0.1–0.5 mm)
/// resting near the bed, descending on it, with 0–6 more grains of either size beside them;
/// every integrator, both responses and both beds, `window_max` from 1e-6 s to 1 s, 1–20 ms.
/// Such scenes make the chatters of docs/model.md:1320-1322 in most draws.
fn random_pinned_case(seed: u64) -> Case {
    let mut r = Lcg(seed.wrapping_mul(0xD134_2543_DE82_EF95) ^ 0x5151);
    let (d1, d2) = (
        10f64.powf(-2.0 + r.next() * 0.7),
        10f64.powf(-4.0 + r.next() * 0.7),
    );
    let (r1, r2) = (
        r.pick(&[1500.0, 2650.0, 8000.0]),
        r.pick(&[1050.0, 1080.0, 2650.0]),
    );
    let base = 0.006;
    let crest = 0.2 * base;
    let us = r.pick(&[0.05, 0.15, 0.4]);
    let h2 = r.next() * 0.1;
    // the coarse grain's bottom 0.5–3 fine diameters above the fine grain's top
    let gap = d2 * (0.5 + r.next() * 2.5);
    let h1 = (h2 * d2 + d2 + gap) / d1;
    let w1 = -r.pick(&[0.1, 0.3, 0.6]);
    let w2 = r.pick(&[0.0, 0.1, 0.3]);
    let u0 = r.pick(&[0.3, 1.0, 1.5]);
    let mut g = format!(
        "[[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = {h1:?}\nu = {u0:?}\nw = {w1:?}\ndiameter = {d1:?}\ndensity = {r1:?}\n\
         [[grains.release.grain]]\nt = 0.0\nx = {:?}\nheight = {h2:?}\nu = {u0:?}\nw = {w2:?}\ndiameter = {d2:?}\ndensity = {r2:?}\n",
        (r.next() - 0.5) * 0.4 * d1
    );
    let mut diameters = vec![d1, d2];
    let extra = r.pick(&[0usize, 2, 6]);
    for k in 0..extra {
        let (dd, rr) = if k % 2 == 0 { (d1, r1) } else { (d2, r2) };
        g += &format!(
            "[[grains.release.grain]]\nt = {:?}\nx = {:?}\nheight = {:?}\ndiameter = {dd:?}\ndensity = {rr:?}\n",
            r.pick(&[0.0, 1e-3]),
            (k + 1) as f64 * 1.2 * d1,
            r.next() * 0.3
        );
        diameters.push(dd);
    }
    let duration = r.pick(&[2e-3, 5e-3, 0.02]);
    let mut t = format!(
        "seed = {}\nduration = {duration:?}\n[flow]\nshear_velocity = {us:?}\ndepth = 0.3\n\
         [grains]\ndiameter = {base:?}\ndensity = 1080.0\n[grains.release]\nschedule = \"list\"\n{g}\
         [bed]\nmodel = \"{}\"\n[collision]\nmodel = \"{}\"\n",
        1 + seed % 31,
        r.pick(&["stochastic", "stochastic", "geometric"]),
        r.pick(&["geometric", "geometric", "paper"])
    );
    let _ = crest;
    match (r.next() * 3.0) as u32 {
        0 => t += "beta_max = 1.0\n",
        1 => t += "beta = \"constant\"\nbeta_constant = 0.8\n",
        _ => {}
    }
    let wm = r.pick(&[0.0, 1e-6, 2e-5, 1e-3, 1.0]);
    if wm > 0.0 {
        t += &format!("window_max = {wm:?}\n");
    }
    let m = r.pick(&["dopri5", "dop853", "rodas", "auto", "rk4", "verlet"]);
    t += &format!("[integrator]\nmethod = \"{m}\"\n");
    if m == "rk4" || m == "verlet" {
        t += "dt = 1e-5\n";
        if m == "verlet" {
            t += "implicit = \"newton\"\n";
        }
    }
    let traj = r.next() < 0.3;
    if traj {
        t += "[output]\ntrajectories = true\ndt_out = 1e-4\n";
    }
    Case {
        text: t,
        diameters,
        traj,
        dt_out: 1e-4,
        coarse: false,
    }
}

/// Runs `saltation run scene --out out` with `threads`, killed after `secs`; `None` if it did
/// not finish.
fn run_for(scene: &Path, out: &Path, threads: &str, secs: f64) -> Option<Output> {
    let mut child = bin()
        .args(["run", s(scene), "--out", s(out)])
        .env("RAYON_NUM_THREADS", threads)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let end = Instant::now() + Duration::from_secs_f64(secs);
    while child.try_wait().unwrap().is_none() && Instant::now() < end {
        std::thread::sleep(Duration::from_millis(20));
    }
    let done = child.try_wait().unwrap().is_some();
    if !done {
        child.kill().unwrap();
    }
    let o = child.wait_with_output().unwrap();
    done.then_some(o)
}

/// Streaks of collisions.csv: per pair, runs of collisions each within 1 ms of the one before,
/// of `LASTING` or more: `(a, b, t_first, t_last, n)`.
fn csv_streaks(cols: &[Row]) -> Vec<(usize, usize, f64, f64, usize)> {
    let mut by: BTreeMap<(usize, usize), Vec<f64>> = BTreeMap::new();
    for c in cols {
        let (a, b) = (uz(c, "a"), uz(c, "b"));
        by.entry((a.min(b), a.max(b))).or_default().push(f(c, "t"));
    }
    let mut out = Vec::new();
    for ((a, b), mut ts) in by {
        ts.sort_by(f64::total_cmp);
        let mut st = 0;
        for i in 1..=ts.len() {
            if i == ts.len() || ts[i] - ts[i - 1] > 1e-3 {
                if i - st >= LASTING {
                    out.push((a, b, ts[st], ts[i - 1], i - st));
                }
                st = i;
            }
        }
    }
    out
}

/// Checks one finished run's files against each other; returns the problems found.
fn check_run(out: &Path, case: &Case, err: &str) -> Vec<String> {
    let mut bad = Vec::new();
    let sm = summary(out);
    let hops = rows(&out.join("hops.csv"));
    let cols = rows(&out.join("collisions.csv"));
    let c = &sm["collisions"];
    let crest = sm["scene"]["bed"]["crest_level"].as_f64().unwrap();
    let paper = sm["scene"]["collision"]["model"] == "paper";
    if cols.len() as u64 != c["count"].as_u64().unwrap() {
        bad.push(format!(
            "{} collision rows, count {}",
            cols.len(),
            c["count"]
        ));
    }
    if hops.len() as u64 != sm["counters"]["hops"].as_u64().unwrap() {
        bad.push(format!(
            "{} hop rows, counters.hops {}",
            hops.len(),
            sm["counters"]["hops"]
        ));
    }
    // collisions.csv in the order resolved (docs/model.md:846-848; resolved in (t, a, b)
    // order, docs/model.md:1025): t never decreases. hops.csv grain by grain
    // (docs/model.md:1334-1335): each grain's rows hop 0, 1, 2, … in order.
    for w in cols.windows(2) {
        if f(&w[1], "t") < f(&w[0], "t") {
            bad.push(format!(
                "collisions.csv goes back from t = {} to {}",
                w[0]["t"], w[1]["t"]
            ));
            break;
        }
    }
    let mut next_hop: HashMap<usize, usize> = HashMap::new();
    for h in &hops {
        let e = next_hop.entry(uz(h, "particle")).or_insert(0);
        if uz(h, "hop") != *e {
            bad.push(format!(
                "grain {} hop {} where {} was next",
                h["particle"], h["hop"], e
            ));
            break;
        }
        *e += 1;
    }
    // per_grain_second = 2 · count / Σ lifetimes (README.md:188-191); each grain runs
    // `duration` s from its release (the template's `duration`), less any time at rest.
    let dur = sm["scene"]["duration"].as_f64().unwrap();
    let n = case.diameters.len() as f64;
    let pgs = c["per_grain_second"].as_f64().unwrap_or(0.0);
    let expect = 2.0 * cols.len() as f64 / (n * dur);
    let resting = sm["counters"]["grains_resting"].as_u64().unwrap_or(0);
    if (resting == 0 && (pgs - expect).abs() > 1e-9 * expect.max(1e-300))
        || (resting > 0 && pgs < expect * (1.0 - 1e-9))
    {
        bad.push(format!(
            "per_grain_second {pgs}, 2·count/(n·duration) {expect} ({resting} resting)"
        ));
    }
    // Lasting contacts: listed = counted (≤ 1 000), each entry's collisions = the pair's rows in
    // its span, contacts ≥ max(collisions, threshold); every collisions.csv streak of the
    // threshold or more lies inside a listed entry of its pair.
    let list = c["lasting_contact_list"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    let n_lasting = c["lasting_contacts"].as_u64().unwrap_or(0) as usize;
    if list.len() != n_lasting.min(1000) {
        bad.push(format!("{} listed of {n_lasting}", list.len()));
    }
    for l in &list {
        let (a, b) = (
            l["a"].as_u64().unwrap() as usize,
            l["b"].as_u64().unwrap() as usize,
        );
        let (tf, tl) = (
            l["t_first"].as_f64().unwrap(),
            l["t_last"].as_f64().unwrap(),
        );
        let in_span = cols
            .iter()
            .filter(|r| {
                let (x, y) = (uz(r, "a"), uz(r, "b"));
                (x.min(y), x.max(y)) == (a.min(b), a.max(b)) && (tf..=tl).contains(&f(r, "t"))
            })
            .count() as u64;
        let (nc, nk) = (
            l["collisions"].as_u64().unwrap(),
            l["contacts"].as_u64().unwrap(),
        );
        if nc != in_span || nk < nc || (nk as usize) < LASTING {
            bad.push(format!("entry {l}: {in_span} rows in its span"));
        }
    }
    for st in csv_streaks(&cols) {
        let inside = list.iter().any(|l| {
            let (a, b) = (
                l["a"].as_u64().unwrap() as usize,
                l["b"].as_u64().unwrap() as usize,
            );
            (a.min(b), a.max(b)) == (st.0, st.1)
                && l["t_first"].as_f64().unwrap() <= st.2
                && l["t_last"].as_f64().unwrap() >= st.3
        });
        if !inside && list.len() == n_lasting {
            bad.push(format!(
                "collisions.csv streak {st:?} not a listed lasting contact"
            ));
        }
    }
    if n_lasting > 0 && !err.contains("lasting contact") {
        bad.push("no lasting-contact note on stderr".into());
    }
    if n_lasting == 0 && err.contains("lasting contact") {
        bad.push(format!("a lasting-contact note without one: {err}"));
    }
    // The counted rule row by row, the counts, the statistics.
    let complete = list.len() == n_lasting;
    let mut taken = 0u64;
    for h in &hops {
        let hop_rule = uz(h, "hop") >= 3
            && h["relaunched"] == "false"
            && h["cut"] == "false"
            && !is_contact_hop(h, &sm);
        let overlaps = complete
            && in_lasting_contact(&sm, uz(h, "particle"), f(h, "t_takeoff"), f(h, "t_impact"));
        taken += u64::from(hop_rule && h["counted"] == "false");
        if complete && counted_by_rule(h, &sm) != (h["counted"] == "true") {
            bad.push(format!(
                "counted rule, grain {} hop {} (overlaps {overlaps})",
                h["particle"], h["hop"]
            ));
        }
    }
    // each entry's `hops_not_counted`: the rows the hop rule counts that overlap it (a row
    // that overlaps two entries given to the first, as trial 20 found it)
    if complete {
        let mut per = vec![0u64; list.len()];
        for h in &hops {
            let hop_rule = uz(h, "hop") >= 3
                && h["relaunched"] == "false"
                && h["cut"] == "false"
                && !is_contact_hop(h, &sm);
            let (p, t0, t1) = (
                uz(h, "particle") as u64,
                f(h, "t_takeoff"),
                f(h, "t_impact"),
            );
            if let Some(k) = list.iter().position(|l| {
                (l["a"] == p || l["b"] == p)
                    && t1 > l["t_first"].as_f64().unwrap()
                    && t0 <= l["t_last"].as_f64().unwrap() + 1e-3
            }) {
                per[k] += u64::from(hop_rule);
            }
        }
        for (k, l) in list.iter().enumerate() {
            if l["hops_not_counted"].as_u64() != Some(per[k]) {
                bad.push(format!(
                    "entry {k}: hops_not_counted {}, rows {}",
                    l["hops_not_counted"], per[k]
                ));
            }
        }
    }
    if c["hops_in_lasting_contacts"].as_u64().unwrap_or(0) != taken {
        bad.push(format!(
            "hops_in_lasting_contacts {}, recomputed {taken}",
            c["hops_in_lasting_contacts"]
        ));
    }
    let counted: Vec<&Row> = hops.iter().filter(|h| h["counted"] == "true").collect();
    for k in [
        &sm["counters"]["hops_counted"],
        &sm["stats"]["sh_over_d"]["n"],
        &sm["stats_physical"]["sh"]["n"],
    ] {
        if k.as_u64() != Some(counted.len() as u64) {
            bad.push(format!("{k} counted, {} rows", counted.len()));
        }
    }
    if !counted.is_empty() {
        let v: Vec<f64> = counted
            .iter()
            .map(|h| f(h, "sh") / case.diameters[uz(h, "particle")])
            .collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let max = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let st = &sm["stats"]["sh_over_d"];
        if (st["mean"].as_f64().unwrap() - mean).abs() > 1e-9 * mean.abs().max(1e-12)
            || st["max"].as_f64().unwrap() != max
        {
            bad.push(format!("stats.sh_over_d {st} vs mean {mean}, max {max}"));
        }
    }
    // Collision rows: momentum, kinetic energy before, φ of Eq. 12.
    for r in &cols {
        let (ma, mb) = (f(r, "m_a"), f(r, "m_b"));
        for k in ["u", "w"] {
            let g = |s: &str| f(r, &format!("{k}{s}"));
            let pb = ma * g("a_before") + mb * g("b_before");
            let pa = ma * g("a_after") + mb * g("b_after");
            let scale = ma * g("a_before").abs() + mb * g("b_before").abs();
            if (pb - pa).abs() > 1e-9 * scale + 1e-300 {
                bad.push(format!("momentum {k} at t = {}", r["t"]));
            }
        }
        let ke = 0.5 * ma * (f(r, "ua_before").powi(2) + f(r, "wa_before").powi(2))
            + 0.5 * mb * (f(r, "ub_before").powi(2) + f(r, "wb_before").powi(2));
        if (ke - f(r, "ke_before")).abs() > 1e-9 * ke {
            bad.push(format!("ke_before at t = {}", r["t"]));
        }
        if paper {
            let phi = f(r, "Phi") * std::f64::consts::PI
                + (f(r, "wa_before") - f(r, "wb_before"))
                    .atan2(f(r, "ua_before") - f(r, "ub_before"));
            let dd = (phi - f(r, "phi")).rem_euclid(2.0 * std::f64::consts::PI);
            if dd.min(2.0 * std::f64::consts::PI - dd) > 1e-9 {
                bad.push(format!("phi at t = {} is not Eq. 12's", r["t"]));
            }
        }
    }
    // Each hop's pair_collisions against collisions.csv (a collision at a hop's end or start may
    // be counted by either hop).
    let mut coll_t: HashMap<usize, Vec<f64>> = HashMap::new();
    for r in &cols {
        coll_t.entry(uz(r, "a")).or_default().push(f(r, "t"));
        coll_t.entry(uz(r, "b")).or_default().push(f(r, "t"));
    }
    for v in coll_t.values_mut() {
        v.sort_by(f64::total_cmp);
    }
    let count_in = |g: usize, lo: f64, hi: f64, closed: bool| {
        coll_t.get(&g).map_or(0, |v| {
            let a = v.partition_point(|&t| if closed { t < lo } else { t <= lo });
            let b = v.partition_point(|&t| if closed { t <= hi } else { t < hi });
            b.saturating_sub(a)
        })
    };
    let mut sum_pc = 0usize;
    for h in &hops {
        let g = uz(h, "particle");
        let (t0, t1) = (f(h, "t_takeoff"), f(h, "t_impact"));
        let pc = uz(h, "pair_collisions");
        sum_pc += pc;
        if pc < count_in(g, t0, t1, false) || pc > count_in(g, t0, t1, true) {
            bad.push(format!(
                "grain {g} hop {}: pair_collisions {pc}, collisions.csv {}..{}",
                h["hop"],
                count_in(g, t0, t1, false),
                count_in(g, t0, t1, true)
            ));
        }
    }
    // Twice the collision count bounds the rows' sum from above (README.md:166-170: the last hop
    // in flight has no row).
    if sum_pc > 2 * cols.len() {
        bad.push(format!("Σ pair_collisions {sum_pc} > 2 × {}", cols.len()));
    }
    // SH against the trajectory samples (none above it beyond the interpolant difference).
    if case.traj {
        let mut tr: HashMap<usize, Vec<(f64, f64)>> = HashMap::new();
        for r in rows(&out.join("trajectories.csv")) {
            tr.entry(uz(&r, "particle"))
                .or_default()
                .push((f(&r, "t"), f(&r, "z")));
        }
        for h in &hops {
            let g = uz(h, "particle");
            let d = case.diameters[g];
            let (t0, t1, sh) = (f(h, "t_takeoff"), f(h, "t_impact"), f(h, "sh"));
            let top = tr.get(&g).map_or(f64::NEG_INFINITY, |v| {
                v.iter()
                    .filter(|p| p.0 >= t0 && p.0 <= t1)
                    .map(|p| p.1 - crest - d / 2.0)
                    .fold(f64::NEG_INFINITY, f64::max)
            });
            if (top - sh) / d > if case.coarse { 1e-3 } else { 1e-5 } {
                bad.push(format!(
                    "grain {g} hop {}: a sample {:.2e} D above SH",
                    h["hop"],
                    (top - sh) / d
                ));
            }
        }
        let _ = case.dt_out;
    }
    bad
}

/// The files of a run with `wall_seconds` taken out of summary.json.
fn files(out: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v = Vec::new();
    for name in ["hops.csv", "collisions.csv", "trajectories.csv"] {
        if let Ok(b) = std::fs::read(out.join(name)) {
            v.push((name.to_string(), b));
        }
    }
    let mut sm = summary(out);
    sm["counters"]
        .as_object_mut()
        .unwrap()
        .remove("wall_seconds");
    v.push(("summary.json".into(), sm.to_string().into_bytes()));
    v
}

/// Seeds `a..b` of the generator (environment `TRIAL21_SEEDS=a-b`, `TRIAL21_BIG=1` for up to
/// 200 grains; the suite's default is a fixed sample): ran, refused, timed out, problems.
fn sweep(
    dir: &Path,
    seeds: Vec<u64>,
    big: bool,
    secs: f64,
    pinned: bool,
) -> (usize, usize, usize, Vec<String>) {
    let (mut ran, mut refusedn, mut slow, mut report) = (0, 0, 0, Vec::new());
    for seed in seeds {
        let case = if pinned {
            random_pinned_case(seed)
        } else {
            random_case(seed, big)
        };
        let scene = write(dir, &format!("s{seed}.toml"), &case.text);
        if let Some(d) = std::env::var_os("TRIAL21_DUMP") {
            std::fs::write(Path::new(&d).join(format!("s{seed}.toml")), &case.text).unwrap();
        }
        let out = dir.join(format!("o{seed}"));
        let Some(o) = run_for(&scene, &out, "2", secs) else {
            slow += 1;
            eprintln!("seed {seed}: still running after {secs} s");
            continue;
        };
        let err = stderr(&o);
        if err.contains("panicked") || o.status.code() != Some(0) && o.status.code() != Some(1) {
            report.push(format!("seed {seed}: status {:?}: {err}", o.status));
            continue;
        }
        if !o.status.success() {
            refusedn += 1;
            if std::env::var_os("TRIAL21_VERBOSE").is_some() {
                eprintln!("seed {seed}: refused: {}", err.trim());
            }
            // a run-time refusal may follow the sub-threshold note (README.md:205-208)
            let lines: Vec<&str> = err.trim_end().lines().collect();
            let notes_then_error = lines
                .last()
                .is_some_and(|l| l.starts_with("saltation: error:"))
                && lines[..lines.len() - 1]
                    .iter()
                    .all(|l| l.starts_with("saltation: note:"));
            if !notes_then_error || out.exists() {
                report.push(format!(
                    "seed {seed}: refusal not one line / wrote output: {err}"
                ));
            }
            continue;
        }
        ran += 1;
        for b in check_run(&out, &case, &err).into_iter().take(4) {
            report.push(format!("seed {seed}: {b}"));
        }
        if std::env::var_os("TRIAL21_VERBOSE").is_some() {
            let sm = summary(&out);
            let tiny = rows(&out.join("hops.csv"))
                .iter()
                .filter(|h| h["counted"] == "true" && f(h, "duration") < 1e-6)
                .count();
            eprintln!(
                "seed {seed}: ok, {} hops, {} counted, {} collisions, {} lasting, {} taken, {tiny} counted < 1 us",
                sm["counters"]["hops"],
                sm["counters"]["hops_counted"],
                sm["collisions"]["count"],
                sm["collisions"]["lasting_contacts"],
                sm["collisions"]["hops_in_lasting_contacts"]
            );
        }
        std::fs::remove_dir_all(&out).ok();
    }
    (ran, refusedn, slow, report)
}

/// README.md:160-197 (summary.json's counters and stats, hops.csv's columns and the counted
/// rule, collisions.csv's rows, `pair_collisions`), docs/model.md:810-821 (§3.5) and
/// docs/model.md:1308-1337 (§5.2, lasting contacts). A fixed-seed sample of `random_case`
/// (seeds 1-21 but 9, which takes over 10 s; up to 12 grains; the trial ran more by hand,
/// module doc): each run's files checked against each other by `check_run`.
#[test]
fn random_colliding_scenes_keep_their_records_consistent() {
    sample(false, (1..22).filter(|&s| s != 9).collect(), 17);
}

/// The same checks (`check_run`) on a fixed sample of `random_pinned_case` (seeds 1-21 but the
/// 40 s seeds 3 and 4, and 125, 139, 142 and 144, which meet 1, 1, 1 and 4 lasting contacts):
/// docs/model.md:1308-1337 (lasting contacts, the counted rule with their spans, the counts in
/// summary.json) under every integrator, both responses and `window_max` 1e-6 … 1 s.
#[test]
fn random_pinned_scenes_keep_their_records_consistent() {
    let mut seeds: Vec<u64> = (1..22).filter(|&s| s != 3 && s != 4).collect();
    seeds.extend([125, 139, 142, 144]);
    sample(true, seeds, 20);
}

/// Runs a sample of one of the generators (or `TRIAL21_SEEDS=a-b`, `TRIAL21_BIG=1`,
/// `TRIAL21_SECS`, by hand) and asserts every run's records consistent.
fn sample(pinned: bool, seeds: Vec<u64>, min_ran: usize) {
    let tmp = tempfile::tempdir().unwrap();
    let by_hand = std::env::var("TRIAL21_SEEDS").ok().map(|v| {
        let (a, b) = v.split_once('-').unwrap();
        (a.parse::<u64>().unwrap()..b.parse().unwrap()).collect::<Vec<u64>>()
    });
    let big = std::env::var_os("TRIAL21_BIG").is_some();
    let secs = std::env::var("TRIAL21_SECS").map_or(10.0, |v| v.parse().unwrap());
    let hand = by_hand.is_some();
    let (ran, refusedn, slow, report) =
        sweep(tmp.path(), by_hand.unwrap_or(seeds), big, secs, pinned);
    eprintln!("ran {ran}, refused {refusedn}, slow {slow}");
    assert!(report.is_empty(), "{}", report.join("\n"));
    if !hand {
        assert!(ran >= min_ran && slow == 0, "ran {ran}, slow {slow}");
    }
}

// ---------------------------------------------------------------------------------------------
// Scenes built to make lasting contacts
// ---------------------------------------------------------------------------------------------

/// Trial 19's pinned pair (a 2 cm grain descending on a 0.5 mm grain near the bed) at `x`; its
/// first contact is at 0.4875 ms and its chatter starts at 0.74570 ms.
fn pinned_pair(x: f64) -> String {
    format!(
        "[[grains.release.grain]]\nt = 0.0\nx = {x:?}\nheight = 0.0435\nu = 1.554497\n\
         w = -0.496535\ndiameter = 0.02\ndensity = 2650.0\n[[grains.release.grain]]\n\
         t = 0.0\nx = {:?}\nheight = 0.018\nu = 0.899758\nw = 0.260493\n\
         diameter = 0.0005\ndensity = 1080.0\n",
        x + 0.000368
    )
}

/// A scene of listed grains `grains` (u* = 0.15 m/s, 0.2 m deep, 6 mm bed grains, geometric
/// response, β ≤ 1), `duration` s, with `extra` lines in `[collision]`.
fn scene(grains: &str, duration: f64, extra: &str) -> String {
    format!(
        "seed = 5\nduration = {duration:?}\n[flow]\nshear_velocity = 0.15\ndepth = 0.2\n\
         [grains]\ndiameter = 0.006\ndensity = 1080.0\n[grains.release]\nschedule = \"list\"\n\
         {grains}[bed]\ndiameter = 0.006\n[collision]\nmodel = \"geometric\"\nbeta_max = 1.0\n{extra}"
    )
}

/// `n` grains of 2 cm (s = 2.65) and 0.5 mm (s = 1.08) alternating, three heights, columns
/// 2 cm apart (trial 20's 66-grain scene): with 66 grains the parallel path, and at 65 ms two
/// lasting contacts.
fn mixed(n: usize) -> String {
    (0..n)
        .map(|i| {
            let (d, r) = if i % 2 == 0 {
                (0.02, 2650.0)
            } else {
                (0.0005, 1080.0)
            };
            format!(
                "[[grains.release.grain]]\nt = 0.0\nx = {:?}\nheight = {:?}\ndiameter = {d:?}\ndensity = {r:?}\n",
                (i / 3) as f64 * 0.02,
                [0.5, 2.0, 3.5][i % 3]
            )
        })
        .collect()
}

/// The diameters of `mixed(n)`'s grains.
fn mixed_d(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| if i % 2 == 0 { 0.02 } else { 0.0005 })
        .collect()
}

fn case_of(text: String, diameters: Vec<f64>) -> Case {
    Case {
        text,
        diameters,
        traj: false,
        dt_out: 1e-3,
        coarse: false,
    }
}

/// Runs `case` into `dir/name` with `threads` (it must succeed within `secs`), checks it with
/// `check_run` and returns the stderr.
fn run_checked(dir: &Path, name: &str, case: &Case, threads: &str, secs: f64) -> String {
    let sc = write(dir, &format!("{name}.toml"), &case.text);
    let out = dir.join(name);
    let o = run_for(&sc, &out, threads, secs).unwrap_or_else(|| panic!("{name}: over {secs} s"));
    let err = stderr(&o);
    assert!(o.status.success(), "{name}: {err}");
    let bad = check_run(&out, case, &err);
    assert!(bad.is_empty(), "{name}: {}", bad.join("\n"));
    err
}

/// README.md:209-210 ("The same scene and seed give the same bytes whatever the thread count,
/// apart from `wall_seconds`") and the brief's promise for today's held-back hops
/// (docs/model.md:1330-1337: held across windows, "hops.csv, written grain by grain, is
/// unchanged by the delay"). Done: 66 grains of `mixed` (the parallel path starts at 64) for
/// 65 ms, two lasting contacts, under 1, 2 and 4 threads. Expected and seen: every record
/// consistent (`check_run`), hops.csv, collisions.csv and summary.json (without
/// `wall_seconds`) byte-identical.
#[test]
fn lasting_contacts_are_the_same_bytes_under_one_two_and_four_threads() {
    let tmp = tempfile::tempdir().unwrap();
    let case = case_of(scene(&mixed(66), 0.065, ""), mixed_d(66));
    let mut base = None;
    for th in ["1", "2", "4"] {
        run_checked(tmp.path(), &format!("t{th}"), &case, th, 20.0);
        let sm = summary(&tmp.path().join(format!("t{th}")));
        assert!(
            sm["collisions"]["lasting_contacts"].as_u64().unwrap() >= 2,
            "{sm}"
        );
        let fl = files(&tmp.path().join(format!("t{th}")));
        match &base {
            None => base = Some(fl),
            Some(b) => {
                for (x, y) in b.iter().zip(&fl) {
                    assert!(x.1 == y.1, "{} differs at {th} threads", x.0);
                }
            }
        }
    }
}

/// docs/model.md:1330-1337 ("Whether a hop is counted depends on the run, not on the windows")
/// and docs/model.md:1015-1031 (windows of `window_max`; "a solver's steps do not depend on the
/// windows"; contacts located to `1e-13 (|t| + 1)`, docs/model.md:989). Done: the 66-grain
/// scene above under `window_max` = 1e-6, 2e-4, 5e-3 (default) and 1 s. Expected: each run's
/// records consistent, the same lasting pairs, and the run's first collision (before which
/// every path is the same) at the same instant within the root tolerance. Seen: all of that;
/// the bytes differ (first collision 0.059664460979169415 s at 5 ms, ...207176 at 1 s, 3.8e-14
/// s apart, within the tolerance; the chatter then amplifies it: 24 838 to 25 867 collisions),
/// which no doc line promises against.
#[test]
fn window_lengths_change_no_rule_and_the_first_contact_only_within_its_tolerance() {
    let tmp = tempfile::tempdir().unwrap();
    let mut firsts = Vec::new();
    let mut pairs = Vec::new();
    for (k, wm) in ["1e-6", "2e-4", "5e-3", "1.0"].iter().enumerate() {
        let case = case_of(
            scene(&mixed(66), 0.065, &format!("window_max = {wm}\n")),
            mixed_d(66),
        );
        run_checked(tmp.path(), &format!("w{k}"), &case, "2", 25.0);
        let out = tmp.path().join(format!("w{k}"));
        let cols = rows(&out.join("collisions.csv"));
        let t0 = cols.iter().map(|r| f(r, "t")).fold(f64::INFINITY, f64::min);
        firsts.push(t0);
        let sm = summary(&out);
        let mut p: Vec<(u64, u64)> = sm["collisions"]["lasting_contact_list"]
            .as_array()
            .unwrap()
            .iter()
            .map(|l| (l["a"].as_u64().unwrap(), l["b"].as_u64().unwrap()))
            .collect();
        p.sort();
        pairs.push(p);
    }
    for t in &firsts {
        assert!(
            (t - firsts[0]).abs() <= 1e-13 * (firsts[0] + 1.0),
            "{firsts:?}"
        );
    }
    assert!(pairs.iter().all(|p| p == &pairs[0]), "{pairs:?}");
}

/// docs/model.md:1015-1031 ("Each grain steps freely across windows ... a solver's steps do not
/// depend on the windows"): grains with collisions on that never meet (1 m apart) write the
/// same bytes under every `window_max`. Done: 4 grains of C-3, 1 s, window_max 1e-6 … 1 s.
/// Seen: the same bytes.
#[test]
fn grains_that_never_meet_are_the_same_bytes_under_every_window() {
    let tmp = tempfile::tempdir().unwrap();
    let g: String = (0..4)
        .map(|i| {
            format!(
                "[[grains.release.grain]]\nt = 0.0\nx = {:?}\nheight = 0.5\n",
                i as f64
            )
        })
        .collect();
    let mut base = None;
    for (k, wm) in ["1e-6", "1e-3", "5e-3", "1.0"].iter().enumerate() {
        let text = format!(
            "seed = 3\nduration = 1.0\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n\
             [grains]\ndiameter = 0.006\ndensity = 1080.0\n[grains.release]\nschedule = \"list\"\n\
             {g}[collision]\nmodel = \"paper\"\nwindow_max = {wm}\n[output]\ntrajectories = true\n"
        );
        let case = Case {
            traj: true,
            ..case_of(text, vec![0.006; 4])
        };
        run_checked(tmp.path(), &format!("n{k}"), &case, "2", 20.0);
        let mut fl = files(&tmp.path().join(format!("n{k}")));
        // summary.json echoes window_max
        fl.pop();
        match &base {
            None => base = Some(fl),
            Some(b) => {
                for (x, y) in b.iter().zip(&fl) {
                    assert!(x.1 == y.1, "{} differs at window_max {wm}", x.0);
                }
            }
        }
    }
}

/// docs/model.md:1308-1312 (a streak of 100 contacts — the code's `LASTING_CONTACT` — is a
/// lasting contact, reported also when "the run's end comes first"). Done: four pinned pairs
/// 0.1 m apart, so that every grain chatters, ended at 7.4575e-4 s. Expected: four lasting
/// contacts. Seen: two (pairs 0-1 and 4-5; the other fine grains draw other bed impacts from
/// their own streams and do not get pinned), each listed with its own pair; no hop of their
/// grains counted after the pair's first contact; every record consistent (`check_run`).
#[test]
fn every_grain_chatters() {
    let tmp = tempfile::tempdir().unwrap();
    let g: String = (0..4).map(|k| pinned_pair(k as f64 * 0.1)).collect();
    let d: Vec<f64> = (0..8)
        .map(|i| if i % 2 == 0 { 0.02 } else { 0.0005 })
        .collect();
    let case = case_of(scene(&g, 7.4575e-4, ""), d);
    run_checked(tmp.path(), "all", &case, "2", 25.0);
    let out = tmp.path().join("all");
    let sm = summary(&out);
    let mut pairs: Vec<(u64, u64)> = sm["collisions"]["lasting_contact_list"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| (l["a"].as_u64().unwrap(), l["b"].as_u64().unwrap()))
        .collect();
    pairs.sort();
    // Each pair's fine grain meets its own bed draws (a stream per grain), so not every pair
    // chatters; those that do are listed as their own pair.
    assert!(
        pairs.len() >= 2 && pairs.iter().all(|p| p.0 % 2 == 0 && p.1 == p.0 + 1),
        "{pairs:?}"
    );
    let list = sm["collisions"]["lasting_contact_list"]
        .as_array()
        .unwrap()
        .clone();
    for h in rows(&out.join("hops.csv")) {
        let p: u64 = h["particle"].parse().unwrap();
        if let Some(l) = list.iter().find(|l| l["a"] == p || l["b"] == p) {
            if f(&h, "t_impact") > l["t_first"].as_f64().unwrap() {
                assert_eq!(h["counted"], "false", "{h:?}");
            }
        }
    }
}

/// docs/model.md:1308-1312 and §3.5 (docs/model.md:810-821: the counted hops leave out a
/// pinned grain's bounces, "a grain pinned between another and the bed ... bounces without end
/// because the model has no resting contact"). Done: the pinned pair ended 0.6 ns after its
/// chatter began (`duration = 7.457048e-4` s), when the pair has met 53 times in a streak that
/// is still going. Expected: the chatter's picosecond bounces kept out of the statistics (or
/// at least a note). Seen: `lasting_contacts` 0, no note, and 45 hops counted, all of them the
/// 0.5 mm grain's, 40 shorter than 1 ns (median 8.2e-13 s); `stats.sh_over_d.median` 5.7e-10.
/// At `duration = 7.4570485e-4` s (115 contacts) the same chatter is a lasting contact and no
/// hop is counted: whether a researcher's statistics are a chatter's depends on where the run
/// ends within a nanosecond. (A streak still going at the run's end is not yet over, so the
/// 100-contact threshold cannot tell it from a short one.)
#[test]
fn a_chatter_cut_short_by_the_runs_end_is_not_in_the_statistics() {
    let tmp = tempfile::tempdir().unwrap();
    let d = vec![0.02, 0.0005];
    let case = case_of(scene(&pinned_pair(0.0), 7.457048e-4, ""), d);
    let err = run_checked(tmp.path(), "cut", &case, "1", 20.0);
    let hops = rows(&tmp.path().join("cut").join("hops.csv"));
    let short: Vec<&Row> = hops
        .iter()
        .filter(|h| h["counted"] == "true" && f(h, "duration") < 1e-9)
        .collect();
    assert!(
        short.is_empty(),
        "{} counted hops shorter than 1 ns (of {} counted); stderr: {err}",
        short.len(),
        hops.iter().filter(|h| h["counted"] == "true").count()
    );
}

/// The held side of the same edge (docs/model.md:1308-1312, "or the run's end comes first"):
/// the pinned pair ended at 7.4570485e-4 s, 1 ns into its chatter (115 contacts), and at
/// 7.45705e-4 s (290). Expected and seen: one lasting contact of grains 0 and 1 listed with as
/// many contacts as collisions.csv's rows in its span, no counted hop, the note on stderr.
#[test]
fn a_lasting_contact_that_starts_in_the_runs_last_nanosecond_is_reported() {
    let tmp = tempfile::tempdir().unwrap();
    for (k, dur) in [7.4570485e-4, 7.45705e-4].iter().enumerate() {
        let case = case_of(scene(&pinned_pair(0.0), *dur, ""), vec![0.02, 0.0005]);
        let err = run_checked(tmp.path(), &format!("e{k}"), &case, "1", 20.0);
        let sm = summary(&tmp.path().join(format!("e{k}")));
        let c = &sm["collisions"];
        assert_eq!(c["lasting_contacts"], 1, "{c}");
        assert_eq!(sm["counters"]["hops_counted"], 0, "{c}");
        assert!(
            err.contains("1 lasting contact (the first: grains 0 and 1"),
            "{err}"
        );
    }
}

/// docs/model.md:1330-1337 (a grain's hops overlapping a streak that may still become lasting
/// are held back until it is decided; the others' hops go on). Done: the pinned pair, and two
/// 0.5 mm grains released 1 mm beside it into its chatter (t = 7.45705e-4 and 7.4571e-4 s, just
/// above the bed, falling), ended at 7.4575e-4 s, under 1 and 2 threads and window_max 2e-6 s.
/// Expected and seen: the records consistent; the released grains' rows present with their own
/// counted rule (hop 0: not counted) and not attributed to the lasting contact of 0-1; the
/// same bytes under 1 and 2 threads.
#[test]
fn grains_released_inside_a_chatter_keep_their_own_records() {
    let tmp = tempfile::tempdir().unwrap();
    let g = pinned_pair(0.0)
        + "[[grains.release.grain]]\nt = 7.45705e-4\nx = 0.0125\nheight = 0.001\nw = -0.3\n\
           diameter = 0.0005\ndensity = 1080.0\n[[grains.release.grain]]\nt = 7.4571e-4\n\
           x = -0.0112\nheight = 0.001\nw = -0.3\ndiameter = 0.0005\ndensity = 1080.0\n";
    let d = vec![0.02, 0.0005, 0.0005, 0.0005];
    let mut base = None;
    for (k, (th, wm)) in [("1", ""), ("2", ""), ("1", "window_max = 2e-6\n")]
        .iter()
        .enumerate()
    {
        let case = case_of(scene(&g, 7.4575e-4, wm), d.clone());
        run_checked(tmp.path(), &format!("r{k}"), &case, th, 25.0);
        let out = tmp.path().join(format!("r{k}"));
        let hops = rows(&out.join("hops.csv"));
        for p in ["2", "3"] {
            assert!(
                hops.iter().any(|h| h["particle"] == p),
                "grain {p} has no row"
            );
        }
        let sm = summary(&out);
        assert_eq!(sm["collisions"]["lasting_contacts"], 1);
        if k < 2 {
            let fl = files(&out);
            match &base {
                None => base = Some(fl),
                Some(b) => assert!(b == &fl, "1 and 2 threads differ"),
            }
        }
    }
}

/// docs/model.md:1291-1300 (a run that spends its collision budget, `collision.max_collisions`,
/// while a pair is in a streak of 100 or more is reported as a lasting contact naming the pair
/// and the count) and docs/model.md:1587-1589 (otherwise `CollisionBudget`, naming the key);
/// README.md:146-149 (a failed run leaves DIR as it was). Done: the pinned pair for 1 ms with
/// budgets 99, 100 and 500, into a folder holding a previous run. Expected and seen: exit 1,
/// one line; at 99 "99 grain-grain collisions resolved ... (collision.max_collisions)" without
/// a lasting contact; at 100 and 500 "in a lasting contact: grains 0 and 1 collided N times";
/// the previous set left byte for byte.
#[test]
fn a_collision_budget_spent_mid_chatter_says_so_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let prev = tmp.path().join("prev");
    let ok_case = case_of(scene(&pinned_pair(0.0), 7.457e-4, ""), vec![0.02, 0.0005]);
    let sc = write(tmp.path(), "ok.toml", &ok_case.text);
    assert!(run_for(&sc, &prev, "1", 20.0).unwrap().status.success());
    let before = files(&prev);
    for mc in [99u64, 100, 500] {
        let text = scene(&pinned_pair(0.0), 1e-3, &format!("max_collisions = {mc}\n"));
        let sc = write(tmp.path(), &format!("mc{mc}.toml"), &text);
        let o = run_for(&sc, &prev, "1", 20.0).unwrap();
        let err = common::cli::refused(&o);
        assert!(
            err.contains(&format!("{mc} grain-grain collisions resolved"))
                && err.contains("collision.max_collisions"),
            "{err}"
        );
        assert_eq!(
            err.contains(&format!(
                "in a lasting contact: grains 0 and 1 collided {mc} times"
            )),
            mc as usize >= LASTING,
            "{err}"
        );
        assert!(
            files(&prev) == before,
            "budget {mc}: the previous set changed"
        );
    }
}

/// README.md:200-202 ("A bad scene gets one line naming the field, its value and what is
/// allowed, and exit status 1. Nothing is written") and src/scene/limits.rs:140 (`window_max`
/// in [1e-6, 1]), docs/model.md:1587 (`max_collisions` in [1, 10⁹]). Done: window_max −1e-3,
/// 0, 1e-7, 2, NaN and a string, beta_max NaN and −1, beta_constant NaN, beta_mu_ln NaN,
/// beta_sigma_ln −1, max_collisions 0 and 10⁹ + 1, a misspelt key, and
/// window_max with `model = "none"`. Seen: all refused as documented, no output folder.
#[test]
fn bad_collision_options_are_refused_naming_field_value_and_range() {
    let tmp = tempfile::tempdir().unwrap();
    let cases = [
        (
            "window_max = -1e-3",
            "collision.window_max",
            "-0.001",
            "[1e-6, 1]",
        ),
        (
            "window_max = 0.0",
            "collision.window_max",
            "= 0",
            "[1e-6, 1]",
        ),
        (
            "window_max = 2.0",
            "collision.window_max",
            "= 2",
            "[1e-6, 1]",
        ),
        (
            "window_max = nan",
            "collision.window_max",
            "NaN",
            "[1e-6, 1]",
        ),
        (
            "window_max = \"5ms\"",
            "collision.window_max",
            "5ms",
            "[1e-6, 1]",
        ),
        (
            "beta_max = nan",
            "collision.beta_max",
            "NaN",
            "[1e-6, 1000000]",
        ),
        (
            "beta_max = -1.0",
            "collision.beta_max",
            "-1",
            "[1e-6, 1000000]",
        ),
        (
            "max_collisions = 0",
            "collision.max_collisions",
            "= 0",
            "[1, 1000000000]",
        ),
        (
            "window_max = 1e-7",
            "collision.window_max",
            "1e-7",
            "[1e-6, 1]",
        ),
        (
            "beta = \"constant\"\nbeta_constant = nan",
            "collision.beta_constant",
            "NaN",
            "[0, 100]",
        ),
        (
            "beta_mu_ln = nan",
            "collision.beta_mu_ln",
            "NaN",
            "[-20, 20]",
        ),
        (
            "beta_sigma_ln = -1.0",
            "collision.beta_sigma_ln",
            "-1",
            "[1e-6, 10]",
        ),
        (
            "max_collisions = 1000000001",
            "collision.max_collisions",
            "1000000001",
            "[1, 1000000000]",
        ),
        ("windw_max = 1e-3", "windw_max", "windw_max", "window_max"),
    ];
    for (k, (line, field, value, range)) in cases.iter().enumerate() {
        let text = format!(
            "duration = 0.1\n[flow]\nshear_velocity = 0.0429\n[grains]\ndiameter = 0.006\n\
             count = 3\n[grains.release]\ninterval = 0.1\n[collision]\nmodel = \"geometric\"\n{line}\n"
        );
        let sc = write(tmp.path(), &format!("b{k}.toml"), &text);
        let out = tmp.path().join(format!("b{k}"));
        let err = common::cli::refused(&run_for(&sc, &out, "1", 10.0).unwrap());
        for w in [field, value, range] {
            assert!(err.contains(w), "{line}: {w} not in {err}");
        }
        assert!(!out.exists(), "{line}: wrote {}", out.display());
    }
    let text = "duration = 0.1\n[flow]\nshear_velocity = 0.0429\n[collision]\nwindow_max = 1e-3\n";
    let sc = write(tmp.path(), "none.toml", text);
    let err = common::cli::refused(&run_for(&sc, &tmp.path().join("n"), "1", 10.0).unwrap());
    assert!(
        err.contains("collision.") && err.contains("collision.model"),
        "{err}"
    );
}

/// docs/model.md:1427 ("a grain at rest (`on_stop = "rest"`) is not an obstacle for
/// others"), README.md:188-191 (`per_grain_second` leaves a grain's time at rest out). Done:
/// six C-3 grains below threshold (u* = 0.012 m/s) resting on the bed, and six dropped among
/// them at t = 0.3 s, geometric response, trajectories on. Expected and seen: the records
/// consistent (`check_run`, with `per_grain_second` ≥ 2 · count / (n · duration)); every grain
/// at rest (its samples end at its last landing, well before its end: 3 of 12) in no collision
/// after it.
#[test]
fn resting_grains_take_no_collisions() {
    let tmp = tempfile::tempdir().unwrap();
    let mut g = String::new();
    for i in 0..6 {
        g += &format!(
            "[[grains.release.grain]]\nt = 0.0\nx = {:?}\nheight = 0.5\n",
            i as f64 * 0.02
        );
    }
    for i in 0..6 {
        g += &format!(
            "[[grains.release.grain]]\nt = 0.3\nx = {:?}\nheight = 3.0\nu = 0.0\n",
            i as f64 * 0.02 + 0.001
        );
    }
    let text = format!(
        "seed = 2\nduration = 1.0\n[flow]\nshear_velocity = 0.012\ndepth = 0.1\n[grains]\n\
         diameter = 0.006\ndensity = 1080.0\n[grains.release]\nschedule = \"list\"\n{g}\
         [bed]\non_stop = \"rest\"\n[collision]\nmodel = \"geometric\"\nbeta_max = 1.0\n\
         [output]\ntrajectories = true\n"
    );
    let case = Case {
        traj: true,
        ..case_of(text, vec![0.006; 12])
    };
    run_checked(tmp.path(), "rest", &case, "2", 20.0);
    let out = tmp.path().join("rest");
    let sm = summary(&out);
    assert!(
        sm["counters"]["grains_resting"].as_u64().unwrap() >= 1,
        "{sm}"
    );
    let mut last: HashMap<usize, f64> = HashMap::new();
    for h in rows(&out.join("hops.csv")) {
        last.insert(uz(&h, "particle"), f(&h, "t_impact"));
    }
    let mut tr: HashMap<usize, Vec<(f64, f64, f64)>> = HashMap::new();
    for r in rows(&out.join("trajectories.csv")) {
        tr.entry(uz(&r, "particle"))
            .or_default()
            .push((f(&r, "t"), f(&r, "x"), f(&r, "z")));
    }
    let cols = rows(&out.join("collisions.csv"));
    let mut rested = 0;
    for (g, &t) in &last {
        // at rest: no sample after its last landing, well before its own end
        let end = if *g < 6 { 1.0 } else { 1.3 };
        if t < end - 0.01 && !tr[g].iter().any(|p| p.0 > t + 1e-3) {
            rested += 1;
            for c in &cols {
                if (uz(c, "a") == *g || uz(c, "b") == *g) && f(c, "t") > t {
                    panic!("grain {g} at rest from {t} s collides at {} s", c["t"]);
                }
            }
        }
    }
    assert!(rested >= 1);
}

/// README.md:193 ("a pair that meets 1 000 times in a row ... is a *lasting contact*"),
/// docs/model.md:818, 1291, 1309, 1333 ("a streak of 1 000 contacts"), docs/model.md:1314
/// (`lasting_contact_list`, "the first 20") and python/saltation/__init__.py:246 ("pairs that
/// met 1 000 times in a row"), against the code at this branch's base (f7a33cd: 100 contacts,
/// `LASTING_CONTACT`; the first 1 000 listed, `LASTING_LISTED`). Done: the pinned pair ended
/// 1 ns into its chatter (7.4570485e-4 s). Seen: a lasting contact of 115 contacts, which the
/// documented threshold would not make one; the docs still state 1 000 and 20. Fixed on main
/// by a0d3362 (after this branch's base, 2996917): passes there.
#[test]
fn the_docs_state_the_lasting_threshold_the_code_uses() {
    let tmp = tempfile::tempdir().unwrap();
    let case = case_of(
        scene(&pinned_pair(0.0), 7.4570485e-4, ""),
        vec![0.02, 0.0005],
    );
    run_checked(tmp.path(), "th", &case, "1", 20.0);
    let sm = summary(&tmp.path().join("th"));
    let contacts = sm["collisions"]["lasting_contact_list"][0]["contacts"]
        .as_u64()
        .unwrap();
    assert!(contacts < 1000, "{contacts}");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut stale = Vec::new();
    for file in ["README.md", "docs/model.md", "python/saltation/__init__.py"] {
        let text = std::fs::read_to_string(root.join(file)).unwrap();
        for (i, line) in text.lines().enumerate() {
            for phrase in [
                "meets 1 000 times",
                "met 1 000 times",
                "streak of 1 000",
                "shorter than 1 000",
                "(the first 20",
            ] {
                if line.contains(phrase) {
                    stale.push(format!("{file}:{}: {phrase}", i + 1));
                }
            }
        }
    }
    assert!(
        stale.is_empty(),
        "a lasting contact of {contacts} contacts (LASTING_CONTACT = {LASTING}), but:\n{}",
        stale.join("\n")
    );
}

/// docs/model.md:810-821 (§3.5: a hop "whose flight overlaps a *lasting contact* of its grain
/// (... a grain pinned between another and the bed ... bounces without end because the model
/// has no resting contact) is not counted") and docs/model.md:1308-1322 (§5.2, why: "a grain
/// pinned between a larger grain and the bed makes a hop of every bounce"). Done: seed 11 of
/// `random_pinned_case`, simplified (default window, dopri5): an 11.2 mm grain (s = 1.5)
/// descending on a 0.32 mm grain (s = 2.65) at u* = 0.15 m/s, 2 ms. Seen: the pair meets 15
/// times from 1.12710 to 1.13453 ms (14 of them within 0.4 µs) and parts; no lasting contact
/// (15 < 100), no note, and the fine grain's 10 bounces between the coarse grain and the bed
/// (3.9e-14 to 6.8e-8 s long, SH/D down to 5e-11) are the run's 10 counted hops
/// (`stats.sh_over_d.median` 1.5e-9). The same with rodas and window_max 2e-5 (the draw).
#[test]
fn a_short_pinned_chatter_is_not_in_the_statistics() {
    let tmp = tempfile::tempdir().unwrap();
    let g = "[[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 0.06959663066135145\nu = 1.0\n\
             w = -0.6\ndiameter = 0.011240889110536393\ndensity = 1500.0\n\
             [[grains.release.grain]]\nt = 0.0\nx = 0.001612638233846451\n\
             height = 0.03618988279049697\nu = 1.0\nw = 0.0\ndiameter = 0.00032177132900312535\n\
             density = 2650.0\n";
    let text = format!(
        "seed = 12\nduration = 0.002\n[flow]\nshear_velocity = 0.15\ndepth = 0.3\n[grains]\n\
         diameter = 0.006\ndensity = 1080.0\n[grains.release]\nschedule = \"list\"\n{g}\
         [collision]\nmodel = \"geometric\"\n"
    );
    let case = case_of(text, vec![0.011240889110536393, 0.00032177132900312535]);
    run_checked(tmp.path(), "short", &case, "1", 20.0);
    let hops = rows(&tmp.path().join("short").join("hops.csv"));
    let counted: Vec<&Row> = hops.iter().filter(|h| h["counted"] == "true").collect();
    let bounces: Vec<f64> = counted
        .iter()
        .filter(|h| uz(h, "pair_collisions") > 0 && f(h, "duration") < 1e-6)
        .map(|h| f(h, "duration"))
        .collect();
    assert!(
        bounces.is_empty(),
        "{} of the {} counted hops are the pinned grain's sub-µs bounces: {bounces:?}",
        bounces.len(),
        counted.len()
    );
}

/// The brief's promise for today's change (hops held back across windows must not depend on
/// the path taken; docs/model.md:1330-1337) at the parallel path's start (64 grains,
/// README.md:209-210 "the same bytes whatever the thread count"). Done: `mixed(63)` (serial
/// path) against the same 63 grains and a 64th released 50 m downstream (parallel path), 65
/// ms, two lasting contacts. Expected and seen: collisions.csv byte-identical, hops.csv the
/// same bytes without grain 63's rows, the same lasting-contact counts; both consistent.
#[test]
fn the_parallel_path_from_64_grains_changes_no_record_of_the_others() {
    let tmp = tempfile::tempdir().unwrap();
    let far = "[[grains.release.grain]]\nt = 0.0\nx = 50.0\nheight = 0.5\ndiameter = 0.02\n\
               density = 2650.0\n";
    let a = case_of(scene(&mixed(63), 0.065, ""), mixed_d(63));
    let mut d64 = mixed_d(63);
    d64.push(0.02);
    let b = case_of(scene(&(mixed(63) + far), 0.065, ""), d64);
    run_checked(tmp.path(), "g63", &a, "2", 20.0);
    run_checked(tmp.path(), "g64", &b, "2", 20.0);
    let (o63, o64) = (tmp.path().join("g63"), tmp.path().join("g64"));
    assert!(
        std::fs::read(o63.join("collisions.csv")).unwrap()
            == std::fs::read(o64.join("collisions.csv")).unwrap()
    );
    let h63 = std::fs::read_to_string(o63.join("hops.csv")).unwrap();
    let h64: String = std::fs::read_to_string(o64.join("hops.csv"))
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with("63,"))
        .map(|l| format!("{l}\n"))
        .collect();
    assert!(h63 == h64, "hops.csv of grains 0-62 differ");
    let (s63, s64) = (summary(&o63), summary(&o64));
    for k in ["lasting_contacts", "hops_in_lasting_contacts", "count"] {
        assert_eq!(s63["collisions"][k], s64["collisions"][k], "{k}");
    }
    assert!(s63["collisions"]["lasting_contacts"].as_u64().unwrap() >= 2);
}
