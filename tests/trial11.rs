//! Trial 11 (18 Dec): a new user's trial of `saltation run` over random valid scenes (grain
//! sizes 10 µm … 0.5 m, fluids over their documented ranges (air to mercury, ν 1e-7 … 1e-2,
//! g 0.1 … 100), u* from still water (1e-7) to 10 m/s, every integrator at ordinary and
//! extreme settings, both beds, both collision responses with their options (β caps, constant
//! β, the three angle readings, fixed-step contacts without exclusion, window lengths),
//! Stokes damping, 1–40 grains released close together), each output checked against an
//! independent view of the same run: the rows of the other files, the trajectory samples, the
//! docs' closed forms (D*, θ, van Rijn's θc, T*, Re*: the last 131 runs), a rerun of the scene
//! echoed in `summary.json` (the last 445), and a rerun with two threads. A script outside the
//! suite generated 928 scenes: 550 ran and were checked, 377 were refused (correctly: exit 1,
//! the field or grains named, no panic; 154 of them as grains released onto or touching
//! others), and one was still running after
//! 90 s (Rodas at rtol 1e-10 on 10 µm grains at u* = 10 m/s: 2e-8 s steps, slow, not hung).
//! `random_scenes_keep_their_invariants` is a fixed-seed sample of that generator. The
//! findings: geometric collisions of drag-dominated grains interpenetrate even at β = 1, and
//! three refusals whose stated reason or bound is wrong. Fixed the same day (an excluded pair
//! is looked at where it stops parting, `collision::narrow`; the world's memory estimate, the
//! trajectory bound's reason and the release-height bound's digits), and their tests assert
//! the fixed behaviour. The fine grain no longer passes through the boulder, but chatters
//! against it (the model has no resting contact) until the step budget ends the run, after
//! some 54 s; its test was ignored until 18 Dec, when the refusal came to say why (a lasting
//! contact, naming the pair). The others check behaviour that held up.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Output;

mod common;
use common::cli::{
    bin, f, in_lasting_contact, is_contact_hop, ok, peak_rss, refused, rows, run_threads, s,
    stderr, summary, write, Row,
};

fn run(scene: &Path, out: &Path) -> Output {
    run_threads(scene, out, "1")
}

fn u(r: &Row, k: &str) -> usize {
    r[k].parse().unwrap()
}

fn summary_without_wall(out: &Path) -> serde_json::Value {
    let mut v = summary(out);
    v["counters"]
        .as_object_mut()
        .unwrap()
        .remove("wall_seconds");
    v
}

/// Trajectory samples per grain: (t, x, z, u, w).
fn samples(out: &Path) -> HashMap<usize, Vec<[f64; 5]>> {
    let mut m: HashMap<usize, Vec<[f64; 5]>> = HashMap::new();
    for r in rows(&out.join("trajectories.csv")) {
        m.entry(u(&r, "particle")).or_default().push([
            f(&r, "t"),
            f(&r, "x"),
            f(&r, "z"),
            f(&r, "u"),
            f(&r, "w"),
        ]);
    }
    m
}

/// The smallest gap, in units of the contact distance, of grains `a` and `b` of diameters
/// `da`, `db` over their common sample times, with its time.
fn min_gap(tr: &HashMap<usize, Vec<[f64; 5]>>, a: usize, b: usize, da: f64, db: f64) -> (f64, f64) {
    let key = |t: f64| (t * 1e9).round() as i64;
    let bm: HashMap<i64, &[f64; 5]> = tr[&b].iter().map(|p| (key(p[0]), p)).collect();
    let r = (da + db) / 2.0;
    tr[&a]
        .iter()
        .filter_map(|p| {
            bm.get(&key(p[0]))
                .map(|q| (((p[1] - q[1]).hypot(p[2] - q[2]) - r) / r, p[0]))
        })
        .fold(
            (f64::INFINITY, f64::NAN),
            |m, x| if x.0 < m.0 { x } else { m },
        )
}

// ---------------------------------------------------------------------------------------------
// Findings
// ---------------------------------------------------------------------------------------------

/// Two light fine grains (D = 10 µm, ρs = 1010 kg/m³: s = 1.01) released one behind the other
/// at bottom heights 1.0 D and 0.2 D, so the upper, faster one overtakes the lower one in the
/// log-law shear (u* = 2.3 mm/s), with `[collision] model = "geometric"` and a constant
/// β = 1: an elastic response along the line of centres. Expected: the pair never
/// interpenetrates by more than the documented location and lasting-contact tolerances
/// (docs/model.md §5.1 and §5.3: "at most 4.2e-5 D" for β = 0.9; the known limitation there
/// is stated for "weak contacts (small β)"), here 1e-3 D. Reference: the grains' own
/// trajectory samples (`trajectories.csv`, every 10 µs) against the contact distance D.
/// Seen: 11 collisions within 52 µs (each one's separation undone by the drag within a few
/// relaxation times, τ ≈ 6 µs), then no more, while the grains go on approaching: at
/// t = 8.4 ms their centres are 0.81 D apart (gap −0.19 D) and they pass through each other.
/// Also 0.14 D at D = 50 µm and 0.08 D at 100 µm (s = 1.01); none at s = 2.65. The same with
/// β = 0.9 (0.19 D), with Rodas (0.19 D) and with β = 0.5 (0.20 D). The exclusion "until its
/// gap is positive again" seems never lifted once the drag closes the pair again before the
/// gap opens.
#[test]
fn elastic_geometric_pair_of_light_fine_grains_does_not_interpenetrate() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = write(
        tmp.path(),
        "fine.toml",
        r#"seed = 1
duration = 0.02
[flow]
shear_velocity = 0.0023
[grains]
diameter = 1e-5
density = 1010.0
count = 2
[grains.release]
schedule = "list"
[[grains.release.grain]]
t = 0.0
x = 0.0
height = 1.0
[[grains.release.grain]]
t = 0.0
x = 3e-5
height = 0.2
[collision]
model = "geometric"
beta = "constant"
beta_constant = 1.0
[output]
trajectories = true
dt_out = 1e-5
"#,
    );
    let out = tmp.path().join("out");
    ok(&run(&scene, &out));
    let n = rows(&out.join("collisions.csv")).len();
    assert!(n >= 1, "the pair collides");
    let (gap, t) = min_gap(&samples(&out), 0, 1, 1e-5, 1e-5);
    assert!(
        gap > -1e-3,
        "after {n} elastic collisions the pair overlaps by {:.3} D at t = {t} s",
        -gap
    );
}

/// The extremes of the documented diameter range in one scene, colliding: a 0.5 m boulder
/// (ρs = 2650, released at 0.01 D with u = 3 m/s) and a 10 µm grain of the same density
/// released at 9 999 of its diameters above the crests, 0.5 m behind, in a u* = 1 m/s flow that
/// carries it into the boulder's lower flank; `model = "geometric"`, constant β = 1.
/// Expected: as above, no interpenetration beyond 1e-3 of the contact distance (the boulder's
/// samples against the grain's, every ms). Seen: 34 collisions within about 0.1 ms, then the
/// grain travels on into the boulder: at t = 0.17 s the centres are 0.198 m apart for a
/// contact distance of 0.250 m (the grain 5.2 cm inside it), and it comes out the other side
/// at 0.24 s. With the paper's lognormal β (uncapped) the same: 5.2 cm. The mechanism is the
/// one of `elastic_geometric_pair_of_light_fine_grains_does_not_interpenetrate`: the small
/// grain's drag (relaxation time 15 µs) closes the pair again after each rebound.
///
/// Since 18 Dec the grain no longer passes through (the exclusion's `hard` rule) but chatters
/// against the boulder, one collision every 6 ns, which the model (no resting contact between
/// grains) cannot end: the step budget stops it after some 54 s of wall time, and since 18 Dec
/// the refusal says why (a lasting contact, naming the pair and its collisions: docs/model.md
/// §5.2) instead of only "step budget exhausted"; nothing is written.
#[test]
fn a_fine_grain_pressed_on_a_boulder_ends_with_a_lasting_contact_error() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = write(
        tmp.path(),
        "boulder.toml",
        r#"seed = 1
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
[output]
trajectories = true
dt_out = 1e-3
"#,
    );
    let out = tmp.path().join("out");
    let msg = refused(&run(&scene, &out));
    assert!(
        msg.contains("grain 1: step budget exhausted at t = ")
            && msg.contains("in a lasting contact: grains 0 and 1 collided ")
            && msg.contains("no resting contact between grains"),
        "{msg}"
    );
    // The first contact is at 0.1106 s and the budget runs out within 10 ms of it; the streak
    // starts there or at a later window end where the pair read apart for a moment (0.115 s),
    // and holds 10⁵ collisions or more (401 653 from 0.1106 to 0.113 s).
    let after = |key: &str| -> f64 {
        msg.split(key)
            .nth(1)
            .and_then(|r| r.split_whitespace().next())
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no {key:?} in {msg}"))
    };
    let (t_first, count) = (after("from t = "), after("collided "));
    let t_out = after("exhausted at t = ");
    assert!((0.110..0.12).contains(&t_first) && t_first < t_out, "{msg}");
    assert!(t_out - 0.1106 < 0.01 && count > 1e5, "{msg}");
    assert!(!out.exists(), "a failed run writes nothing");
}

/// A release height just below its limit: D = 1 mm, crests at 0.2 mm, depth 3.2 mm − 1e-12 m,
/// so the grain's top is below the surface for `height` < 1.999999999 D, and `height =
/// 1.9999999995` is (rightly) refused. Expected (README "A bad scene gets one line naming the
/// field, its value and what is allowed"): the allowed range printed so that it excludes the
/// refused value. Seen: "`grains.release.height` = 1.9999999995: the grain's top (crest level +
/// D + height·D = 0.003200 m) must be below the water surface (flow.depth = 0.003199999999 m):
/// height < 2.000000": the bound is rounded to 6 decimals, so the message says a value below 2
/// must be below 2, and the top is printed as 0.003200 m, which reads as above the depth only
/// by rounding. One of the 58 height refusals of the random scenes was of this kind
/// (`height = 1.9999999999999998` refused with "height < 2.000000"; the generator set the
/// depth to crest + k·D in floating point). A minor finding: the user cannot tell from the
/// message which value would pass.
#[test]
fn a_refused_release_height_names_a_bound_that_excludes_it() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = write(
        tmp.path(),
        "h.toml",
        "duration = 0.1\n[flow]\nshear_velocity = 0.0429\ndepth = 0.003199999999\n\
         [grains]\ndiameter = 0.001\ndensity = 2650.0\n[grains.release]\nheight = 1.9999999995\n",
    );
    let msg = refused(&run(&scene, &tmp.path().join("out")));
    assert!(
        msg.contains("grains.release.height") && msg.contains("1.9999999995"),
        "{msg}"
    );
    let bound: f64 = msg
        .split("height < ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no bound in {msg}"));
    assert!(
        1.9999999995 >= bound,
        "the value 1.9999999995 is refused against the printed bound {bound}: {msg}"
    );
}

// ---------------------------------------------------------------------------------------------
// The random-scene batch (behaviour that held up)
// ---------------------------------------------------------------------------------------------

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn pick<'a, T>(&mut self, v: &'a [T]) -> &'a T {
        &v[(self.next() * v.len() as f64) as usize % v.len()]
    }
}

struct Case {
    text: String,
    diameters: Vec<f64>,
    dt_out: f64,
    coarse: bool,
}

/// One random valid scene of the trial's generator: listed grains spaced 2 D apart in x at
/// random heights (so that they collide), sizes ×0.5…×2 of a base size, and every option drawn
/// from its documented values.
fn random_case(seed: u64) -> Case {
    let mut r = Lcg(seed.wrapping_mul(0x9E3779B97F4A7C15) ^ 0x1234);
    let d: f64 = *r.pick(&[2e-4, 6e-4, 2e-3, 6e-3, 0.02]);
    let rho = *r.pick(&[1080.0, 1500.0, 2650.0, 8000.0]);
    let us = *r.pick(&[0.02, 0.05, 0.1, 0.3]) * (d / 6e-3).sqrt().max(0.3);
    let n = *r.pick(&[2usize, 3, 5, 8, 12]);
    let depth = if r.next() < 0.6 {
        Some(d * *r.pick(&[4.0, 8.0, 20.0]))
    } else {
        None
    };
    let mut t = format!(
        "seed = {}\nduration = {}\n",
        1 + (r.next() * 100.0) as u64,
        r.pick(&[0.2, 0.4])
    );
    t += &format!("[flow]\nshear_velocity = {us:?}\n");
    if let Some(h) = depth {
        t += &format!("depth = {h:?}\n");
    }
    t += &format!("[grains]\ndiameter = {d:?}\ndensity = {rho:?}\ncount = {n}\n[grains.release]\nschedule = \"list\"\n");
    let mut diameters = Vec::new();
    for i in 0..n {
        let gd = d * *r.pick(&[1.0, 1.0, 0.5, 1.5]);
        let maxh = depth
            .map_or(4.0, |h| ((h - 0.2 * d - gd) / gd - 0.05).min(4.0))
            .max(0.0);
        t += &format!(
            "[[grains.release.grain]]\nt = 0.0\nx = {:?}\nheight = {:?}\ndiameter = {gd:?}\n",
            i as f64 * 2.0 * 1.5 * d,
            r.next() * maxh
        );
        diameters.push(gd);
    }
    let bed = *r.pick(&["stochastic", "geometric"]);
    t += &format!("[bed]\nmodel = \"{bed}\"\n");
    let cm = *r.pick(&["paper", "geometric"]);
    t += &format!("[collision]\nmodel = \"{cm}\"\n");
    match (r.next() * 4.0) as u32 {
        0 => t += "beta_max = 1.0\n",
        1 => t += "beta = \"constant\"\nbeta_constant = 0.8\n",
        _ => t += "beta_max = 10.0\n",
    }
    if cm == "paper" && r.next() < 0.5 {
        t += &format!(
            "angle = \"{}\"\n",
            r.pick(&["sin2_density", "uniform", "sin2_cdf"])
        );
    }
    let m = *r.pick(&["dopri5", "dop853", "rodas", "auto", "rk4", "verlet"]);
    t += &format!("[integrator]\nmethod = \"{m}\"\n");
    let coarse = if m == "rk4" || m == "verlet" {
        t += "dt = 1e-5\n";
        false
    } else {
        let rtol = *r.pick(&[1e-8, 1e-6, 1e-4]);
        t += &format!("rtol = {rtol:?}\n");
        rtol > 1e-6
    };
    let dt_out = *r.pick(&[2e-4, 5e-4]);
    t += &format!("[output]\ntrajectories = true\ndt_out = {dt_out:?}\n");
    Case {
        text: t,
        diameters,
        dt_out,
        coarse,
    }
}

/// Checks one run's files against each other; returns the problems found.
fn check_run(out: &Path, case: &Case) -> Vec<String> {
    let mut bad = Vec::new();
    let sm = summary(out);
    let hops = rows(&out.join("hops.csv"));
    let cols = rows(&out.join("collisions.csv"));
    let crest = sm["scene"]["bed"]["crest_level"].as_f64().unwrap();
    let geometric_bed = sm["scene"]["bed"]["model"] == "geometric";
    let paper = sm["scene"]["collision"]["model"] == "paper";
    let base_d = sm["scene"]["grains"]["diameter"].as_f64().unwrap();
    if cols.len() as u64 != sm["collisions"]["count"].as_u64().unwrap() {
        bad.push(format!(
            "{} collision rows, count {}",
            cols.len(),
            sm["collisions"]["count"]
        ));
    }
    if hops.len() as u64 != sm["counters"]["hops"].as_u64().unwrap() {
        bad.push(format!(
            "{} hop rows, counters.hops {}",
            hops.len(),
            sm["counters"]["hops"]
        ));
    }
    let counted: Vec<&Row> = hops.iter().filter(|h| h["counted"] == "true").collect();
    if counted.len() as u64 != sm["counters"]["hops_counted"].as_u64().unwrap() {
        bad.push("hops_counted".into());
    }
    // The counted rule and the mean and maximum of SH/D over the counted rows. Since 18 Dec
    // (trial 19) a hop that overlaps a lasting contact of its grain (summary.json's
    // `lasting_contact_list`: its span and a reach of 1 ms) is not counted either
    // (docs/model.md §5.2); seeds 16 and 27 meet such elastic chatters (6 208 and 5 295
    // contacts of one pair in under 4 ms).
    let mut taken = 0u64;
    for h in &hops {
        let overlaps =
            in_lasting_contact(&sm, u(h, "particle"), f(h, "t_takeoff"), f(h, "t_impact"));
        // (and not a contact hop, which the hop rule leaves out before any lasting contact)
        let hop_rule = u(h, "hop") >= 3
            && h["relaunched"] == "false"
            && h["cut"] == "false"
            && !is_contact_hop(h, &sm);
        taken += u64::from(hop_rule && overlaps);
        let rule = hop_rule && !overlaps;
        if rule != (h["counted"] == "true") {
            bad.push(format!(
                "counted rule, grain {} hop {}",
                h["particle"], h["hop"]
            ));
        }
    }
    if sm["collisions"]["hops_in_lasting_contacts"]
        .as_u64()
        .unwrap_or(0)
        != taken
    {
        bad.push(format!("hops_in_lasting_contacts, {taken} recomputed"));
    }
    if !counted.is_empty() {
        let v: Vec<f64> = counted
            .iter()
            .map(|h| f(h, "sh") / case.diameters[u(h, "particle")])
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
    // Collision rows: momentum, kinetic energies, the β > 1 share.
    let mut gt1 = 0;
    for c in &cols {
        let (ma, mb) = (f(c, "m_a"), f(c, "m_b"));
        for k in ["u", "w"] {
            let pb = ma * f(c, &format!("{k}a_before")) + mb * f(c, &format!("{k}b_before"));
            let pa = ma * f(c, &format!("{k}a_after")) + mb * f(c, &format!("{k}b_after"));
            let scale =
                ma * f(c, &format!("{k}a_before")).abs() + mb * f(c, &format!("{k}b_before")).abs();
            if (pb - pa).abs() > 1e-9 * scale + 1e-300 {
                bad.push(format!("momentum {k} at t = {}", c["t"]));
            }
        }
        let ke = |a: &str| {
            0.5 * ma * (f(c, &format!("ua_{a}")).powi(2) + f(c, &format!("wa_{a}")).powi(2))
                + 0.5 * mb * (f(c, &format!("ub_{a}")).powi(2) + f(c, &format!("wb_{a}")).powi(2))
        };
        if (ke("before") - f(c, "ke_before")).abs() > 1e-9 * ke("before") {
            bad.push(format!("ke_before at t = {}", c["t"]));
        }
        if paper {
            // Eq. 12: φ = Φπ + atan2(w_A − w_B, u_A − u_B).
            let phi = f(c, "Phi") * std::f64::consts::PI
                + (f(c, "wa_before") - f(c, "wb_before"))
                    .atan2(f(c, "ua_before") - f(c, "ub_before"));
            let d = (phi - f(c, "phi")).rem_euclid(2.0 * std::f64::consts::PI);
            if d.min(2.0 * std::f64::consts::PI - d) > 1e-9 {
                bad.push(format!("phi at t = {} is not Eq. 12's", c["t"]));
            }
        }
        gt1 += (f(c, "beta") > 1.0) as usize;
    }
    if !cols.is_empty() {
        let share = sm["collisions"]["beta_gt_1_fraction"].as_f64().unwrap();
        if (share - gt1 as f64 / cols.len() as f64).abs() > 1e-12 {
            bad.push("beta_gt_1_fraction".into());
        }
    }
    // Per grain: each hop's pair_collisions against collisions.csv, and SH against the samples.
    let tr = samples(out);
    let mut coll_t: HashMap<usize, Vec<f64>> = HashMap::new();
    for c in &cols {
        coll_t.entry(u(c, "a")).or_default().push(f(c, "t"));
        coll_t.entry(u(c, "b")).or_default().push(f(c, "t"));
    }
    let mut prev_impact: HashMap<usize, f64> = HashMap::new();
    for h in &hops {
        let g = u(h, "particle");
        let (t0, t1, sh) = (f(h, "t_takeoff"), f(h, "t_impact"), f(h, "sh"));
        let d = case.diameters[g];
        if !geometric_bed {
            if let Some(&p) = prev_impact.get(&g) {
                if p != t0 {
                    bad.push(format!(
                        "grain {g} hop {} takes off at {t0}, not at the last impact {p}",
                        h["hop"]
                    ));
                }
            }
        }
        prev_impact.insert(g, t1);
        // A hop that a collision opens (geometric bed) counts that collision: [t0, t1].
        // A collision at a hop's end or start (a collision at the impact instant, or one that
        // opens a hop on the geometric bed) may be counted by either hop.
        let n_in = |lo: bool, hi: bool| {
            coll_t.get(&g).map_or(0, |v| {
                v.iter()
                    .filter(|&&t| {
                        (if lo { t >= t0 } else { t > t0 }) && (if hi { t <= t1 } else { t < t1 })
                    })
                    .count()
            })
        };
        let pc = u(h, "pair_collisions");
        if pc < n_in(false, false) || pc > n_in(true, true) {
            bad.push(format!(
                "grain {g} hop {}: pair_collisions {pc}, collisions.csv {}",
                h["hop"],
                n_in(true, true)
            ));
        }
        let inside: Vec<&[f64; 5]> = tr[&g].iter().filter(|p| p[0] >= t0 && p[0] <= t1).collect();
        if inside.is_empty() {
            continue;
        }
        let top = inside
            .iter()
            .map(|p| p[2] - crest - d / 2.0)
            .fold(f64::NEG_INFINITY, f64::max);
        let above = (top - sh) / d;
        if above > if case.coarse { 1e-3 } else { 1e-5 } {
            bad.push(format!(
                "grain {g} hop {}: a sample {above:.2e} D above SH",
                h["hop"]
            ));
        }
        let wmax = inside.iter().map(|p| p[4].abs()).fold(0.0, f64::max);
        if u(h, "surface_hits") == 0
            && t1 - t0 > 2.0 * case.dt_out
            && sh - top > 2.0 * wmax * case.dt_out + 1e-9
        {
            bad.push(format!(
                "grain {g} hop {}: SH {:.3e} D above every sample",
                h["hop"],
                (sh - top) / d
            ));
        }
    }
    // No pair overlaps at a common sample time before its first collision (a missed contact).
    let mut first: HashMap<(usize, usize), f64> = HashMap::new();
    for c in &cols {
        let (a, b) = (u(c, "a").min(u(c, "b")), u(c, "a").max(u(c, "b")));
        first.entry((a, b)).or_insert(f(c, "t"));
    }
    let n = case.diameters.len();
    for a in 0..n {
        for b in a + 1..n {
            let (da, db) = (case.diameters[a], case.diameters[b]);
            let key = |t: f64| (t * 1e9).round() as i64;
            let bm: HashMap<i64, &[f64; 5]> = tr[&b].iter().map(|p| (key(p[0]), p)).collect();
            for p in &tr[&a] {
                if let Some(q) = bm.get(&key(p[0])) {
                    let gap = (p[1] - q[1]).hypot(p[2] - q[2]) - (da + db) / 2.0;
                    let collided = first.get(&(a, b)).is_some_and(|&t| t <= p[0]);
                    if gap < -1e-9 && !collided {
                        bad.push(format!(
                            "grains {a}, {b} overlap by {gap:.2e} m at t = {} before any collision",
                            p[0]
                        ));
                        break;
                    }
                }
            }
        }
    }
    // Continuity: no sample moves farther than twice the faster of its two speeds allows.
    for (g, v) in &tr {
        for w in v.windows(2) {
            let dp = (w[1][1] - w[0][1]).hypot(w[1][2] - w[0][2]);
            let sp = w[0][3].hypot(w[0][4]).max(w[1][3].hypot(w[1][4]));
            // a relaunch on the geometric bed lifts the grain to the crest level (documented)
            let lift = if geometric_bed {
                0.2 * case.diameters[*g].max(base_d)
            } else {
                0.0
            };
            if dp > 2.0 * sp * (w[1][0] - w[0][0]) + lift + 1e-9 {
                bad.push(format!("grain {g} jumps {dp:.2e} m at t = {}", w[1][0]));
                break;
            }
        }
    }
    bad
}

/// Forty scenes of the trial's random generator (fixed seeds), each run with one and with two
/// threads. Checked for each: collision rows = `collisions.count`; hop rows = `counters.hops`
/// and counted rows = `hops_counted`, the counted rule (README: `hop ≥ 3`, not relaunched, not
/// cut); `stats.sh_over_d` mean and max recomputed from the rows; every collision row's
/// momentum and kinetic energy, φ against Eq. 12 (paper response), the β > 1 share; every
/// hop's `pair_collisions` against `collisions.csv` and its SH against the grain's samples
/// between take-off and landing (none above SH, beyond the documented interpolant difference;
/// none far below it, within the sampling resolution), also in hops with collisions and
/// surface hits; the hop chain on the stochastic bed; no pair overlapping before it ever
/// collided; no jump in any grain's samples; and the same bytes with 1 and 2 threads (apart
/// from `wall_seconds`). All held in the trial (and in its 550 runs outside the suite, apart
/// from the findings above and the documented overlaps that the paper response and fixed-step
/// contacts leave after a collision).
#[test]
fn random_scenes_keep_their_invariants() {
    let tmp = tempfile::tempdir().unwrap();
    let mut report = Vec::new();
    let mut ran = 0;
    for seed in 1..=40u64 {
        let case = random_case(seed);
        let scene = write(tmp.path(), &format!("s{seed}.toml"), &case.text);
        let (o1, o2) = (
            tmp.path().join(format!("o{seed}-1")),
            tmp.path().join(format!("o{seed}-2")),
        );
        let r1 = run_threads(&scene, &o1, "1");
        let err = stderr(&r1);
        assert!(
            !err.contains("panicked"),
            "seed {seed}: {err}\n{}",
            case.text
        );
        if !r1.status.success() {
            // refusals must be one clean line naming what to change
            assert_eq!(r1.status.code(), Some(1), "seed {seed}: {err}");
            continue;
        }
        ran += 1;
        let found = check_run(&o1, &case);
        if std::env::var_os("TRIAL11_DUMP").is_some() && !found.is_empty() {
            std::fs::write(format!("/tmp/t11-x/seed{seed}.toml"), &case.text).unwrap();
        }
        for b in found.into_iter().take(5) {
            report.push(format!("seed {seed}: {b}"));
        }
        ok(&run_threads(&scene, &o2, "2"));
        for name in ["hops.csv", "collisions.csv", "trajectories.csv"] {
            if std::fs::read(o1.join(name)).unwrap() != std::fs::read(o2.join(name)).unwrap() {
                report.push(format!(
                    "seed {seed}: {name} differs between 1 and 2 threads"
                ));
            }
        }
        if summary_without_wall(&o1) != summary_without_wall(&o2) {
            report.push(format!(
                "seed {seed}: summary.json differs between 1 and 2 threads"
            ));
        }
        std::fs::remove_dir_all(&o1).ok();
        std::fs::remove_dir_all(&o2).ok();
    }
    assert!(ran >= 30, "only {ran} of 40 random scenes ran");
    assert!(report.is_empty(), "{}", report.join("\n"));
}

// ---------------------------------------------------------------------------------------------
// Refusals (behaviour that held up)
// ---------------------------------------------------------------------------------------------

const BASE: &str = "duration = 0.1\n[flow]\nshear_velocity = 0.0429\n[grains]\ndiameter = 0.006\ndensity = 1080.0\ncount = 3\n";

/// Invalid scenes: a negative, NaN or infinite diameter, an unknown key, integrator options
/// that do not apply to the chosen method, collision options without a collision model or with
/// the wrong one, a β cap out of range or NaN, grains released on one point with collisions on,
/// two grains released exactly touching (centres D apart), a release height whose top is at the
/// surface. Expected (README "A bad scene gets one line naming the field, its value and what is
/// allowed, and exit status 1. Nothing is written"): exit 1, one line, no panic, the field(s)
/// named, the value where there is one, and no output directory. Seen: all as documented.
#[test]
fn invalid_scenes_are_refused_naming_field_value_and_range() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: Vec<(String, Vec<&str>)> = vec![
        (BASE.replace("0.006", "-0.006"), vec!["`grains.diameter`", "-0.006", "[1e-5, 0.5]"]),
        (BASE.replace("0.006", "nan"), vec!["`grains.diameter`", "NaN", "[1e-5, 0.5]"]),
        (BASE.replace("0.006", "inf"), vec!["`grains.diameter`", "inf", "[1e-5, 0.5]"]),
        (BASE.replace("0.006", "1e-6"), vec!["`grains.diameter`", "1e-6", "[1e-5, 0.5]"]),
        (BASE.replace("0.006", "0.6"), vec!["`grains.diameter`", "0.6", "[1e-5, 0.5]"]),
        (format!("{BASE}bogus = 1\n"), vec!["bogus"]),
        (format!("{BASE}[integrator]\nmethod = \"dopri5\"\ndt = 1e-4\n"), vec!["integrator.dt", "dopri5"]),
        (format!("{BASE}[integrator]\nmethod = \"rk4\"\nrtol = 1e-4\n"), vec!["integrator.rtol", "rk4"]),
        (format!("{BASE}[integrator]\nmethod = \"dop853\"\nimplicit = \"newton\"\n"), vec!["integrator.implicit", "verlet"]),
        (format!("{BASE}[integrator]\nmethod = \"rodas\"\nrtol = 1e-15\n"), vec!["integrator.rtol", "1e-15"]),
        (format!("{BASE}[integrator]\nmethod = \"verlet\"\ndt = 1.0\n"), vec!["integrator.dt", "1"]),
        (format!("{BASE}[collision]\nmodel = \"geometric\"\nangle = \"uniform\"\n"), vec!["collision.angle", "paper"]),
        (format!("{BASE}[collision]\nmodel = \"paper\"\nexclusion = \"none\"\n"), vec!["collision.exclusion", "fixed_step"]),
        (format!("{BASE}[collision]\nmodel = \"paper\"\ncheck_interval = 1e-3\n"), vec!["collision.check_interval", "fixed_step"]),
        (format!("{BASE}[collision]\nmodel = \"none\"\nbeta_max = 1.0\n"), vec!["collision", "model"]),
        (format!("{BASE}[collision]\nmodel = \"paper\"\nbeta = \"constant\"\n"), vec!["collision.beta_constant"]),
        (format!("{BASE}[collision]\nmodel = \"paper\"\nbeta_max = -1\n"), vec!["`collision.beta_max`", "-1", "[1e-6, 1000000]"]),
        (format!("{BASE}[collision]\nmodel = \"paper\"\nbeta_max = nan\n"), vec!["`collision.beta_max`", "NaN"]),
        (format!("{BASE}[collision]\nmodel = \"paper\"\nbeta = \"constant\"\nbeta_constant = 101.0\n"), vec!["collision.beta_constant", "101", "[0, 100]"]),
        (format!("{BASE}[collision]\nmodel = \"paper\"\n"), vec!["grains.release", "collision.model", "0 m apart"]),
        (
            "duration = 0.1\n[flow]\nshear_velocity = 0.0429\n[grains]\ndiameter = 0.006\ndensity = 1080.0\ncount = 2\n\
             [grains.release]\nschedule = \"list\"\n[[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 0.5\n\
             [[grains.release.grain]]\nt = 0.0\nx = 0.006\nheight = 0.5\n[collision]\nmodel = \"paper\"\n"
                .to_string(),
            vec!["grains.release.grain", "collision.model", "touching"],
        ),
        (
            "duration = 0.1\n[flow]\nshear_velocity = 0.0429\ndepth = 0.0102\n[grains]\ndiameter = 0.006\n\
             density = 1080.0\n[grains.release]\nheight = 0.5\n"
                .to_string(),
            vec!["`grains.release.height`", "0.5", "flow.depth"],
        ),
    ];
    let mut bad = Vec::new();
    for (i, (text, want)) in cases.iter().enumerate() {
        let scene = write(tmp.path(), &format!("bad{i}.toml"), text);
        let out = tmp.path().join(format!("out{i}"));
        let o = run(&scene, &out);
        let err = stderr(&o);
        if o.status.code() != Some(1)
            || err.contains("panicked")
            || err.trim_end().lines().count() != 1
        {
            bad.push(format!("case {i}: status {:?}, {err}", o.status));
            continue;
        }
        for w in want {
            if !err.contains(w) {
                bad.push(format!("case {i}: {w:?} not in {err}"));
            }
        }
        if out.exists() {
            bad.push(format!("case {i}: {} was written", out.display()));
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// `--out` that is an existing file, a path under a file, `/` and the working directory, and a
/// run that fails in flight (a β runaway at β = e^20, and `max_collisions = 1`) into a directory holding a
/// previous run. Expected (README "Run a scene"): exit 1 with one line and no panic; the file
/// untouched; no hidden staging folder left beside the target; the previous run's files
/// byte for byte. Seen: as documented.
#[test]
fn bad_out_paths_and_failed_runs_leave_everything_as_it_was() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let good = write(
        d,
        "good.toml",
        "duration = 0.2\n[flow]\nshear_velocity = 0.0429\n",
    );
    let file = write(d, "afile", "keep me\n");
    for out in [file.clone(), file.join("sub"), PathBuf::from("/")] {
        let msg = refused(&run(&good, &out));
        assert!(msg.contains(s(&out)) || out == Path::new("/"), "{msg}");
    }
    let msg = refused(
        &bin()
            .args(["run", s(&good), "--out", "."])
            .current_dir(d)
            .output()
            .unwrap(),
    );
    assert!(msg.contains("working directory"), "{msg}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep me\n");
    // failures in flight into a previous run's directory
    let prev = d.join("prev");
    ok(&run(&good, &prev));
    let before: Vec<(String, Vec<u8>)> = ["summary.json", "hops.csv"]
        .iter()
        .map(|n| (n.to_string(), std::fs::read(prev.join(n)).unwrap()))
        .collect();
    let pair = "seed = 2\nduration = 0.5\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n[grains]\n\
                diameter = 0.006\ndensity = 1080.0\ncount = 2\n[grains.release]\nschedule = \"list\"\n\
                [[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 0.5\nu = 0.6\n\
                [[grains.release.grain]]\nt = 0.0\nx = 0.02\nheight = 0.5\nu = 0.0\n[collision]\nmodel = \"paper\"\n";
    let runaway = write(
        d,
        "runaway.toml",
        &format!("{pair}beta_mu_ln = 20.0\nbeta_sigma_ln = 1e-6\n"),
    );
    // the side-by-side pair of `touching_releases_and_late_releases_run_cleanly` (3 collisions)
    let capped = write(
        d,
        "capped.toml",
        &pair
            .replace("x = 0.02\n", "x = 0.006000000000000001\n")
            .replace("u = 0.6\n", "")
            .replace("u = 0.0\n", "")
            .replace(
                "model = \"paper\"\n",
                "model = \"paper\"\nmax_collisions = 1\n",
            ),
    );
    for (scene, word) in [(&runaway, "beta"), (&capped, "collision.max_collisions")] {
        let o = run(scene, &prev);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(!err.contains("panicked") && err.contains(word), "{err}");
        for (n, bytes) in &before {
            assert_eq!(
                &std::fs::read(prev.join(n)).unwrap(),
                bytes,
                "{n} changed: {err}"
            );
        }
        assert!(!prev.join("collisions.csv").exists());
    }
    let hidden: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("staging"))
        .collect();
    assert!(hidden.is_empty(), "{hidden:?}");
}

// ---------------------------------------------------------------------------------------------
// Extremes with collisions (behaviour that held up)
// ---------------------------------------------------------------------------------------------

/// Two 6 mm grains released side by side one ulp more than their contact distance apart
/// (x = 0 and 0.006000000000000001, same height, same velocity), two stacked one ulp above
/// touching, and the pair released at t = 999 998 s (near the documented time limit 1e6 s).
/// Expected: each runs (the scene refuses only touching or overlapping releases), every
/// collision row conserves momentum, the per-grain hop rows count the collisions
/// (`pair_collisions`) and no pair overlaps at a sample before its first collision; the same
/// bytes with 1 and 2 threads. Seen: as expected (the side-by-side pair collides three times
/// at roundoff-level relative velocities, 1e-10 m/s, which changes their velocities by less
/// than 1e-9 m/s).
#[test]
fn touching_releases_and_late_releases_run_cleanly() {
    let tmp = tempfile::tempdir().unwrap();
    let pair = |x: &str, h: &str, t: &str| {
        format!(
            "seed = 2\nduration = 0.5\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n[grains]\n\
             diameter = 0.006\ndensity = 1080.0\ncount = 2\n[grains.release]\nschedule = \"list\"\n\
             [[grains.release.grain]]\nt = {t}\nx = 0.0\nheight = 0.5\n\
             [[grains.release.grain]]\nt = {t}\nx = {x}\nheight = {h}\n[collision]\nmodel = \"paper\"\n\
             [output]\ntrajectories = true\ndt_out = 1e-4\n"
        )
    };
    for (i, text) in [
        pair("0.006000000000000001", "0.5", "0.0"),
        pair("0.0", "1.5000000000000002", "0.0"),
        pair("0.006000000000000001", "0.5", "999998.0"),
    ]
    .iter()
    .enumerate()
    {
        let scene = write(tmp.path(), &format!("p{i}.toml"), text);
        let (o1, o2) = (
            tmp.path().join(format!("p{i}-1")),
            tmp.path().join(format!("p{i}-2")),
        );
        ok(&run_threads(&scene, &o1, "1"));
        ok(&run_threads(&scene, &o2, "2"));
        let case = Case {
            text: text.clone(),
            diameters: vec![0.006, 0.006],
            dt_out: 1e-4,
            coarse: false,
        };
        let bad = check_run(&o1, &case);
        assert!(bad.is_empty(), "case {i}: {}", bad.join("\n"));
        for n in ["hops.csv", "collisions.csv", "trajectories.csv"] {
            assert_eq!(
                std::fs::read(o1.join(n)).unwrap(),
                std::fs::read(o2.join(n)).unwrap(),
                "case {i}: {n}"
            );
        }
    }
}

/// A grain released with its top 1e-9 m below the water surface and rising (w = 0.3 m/s),
/// beside a second grain released at the same height at rest, with collisions on. Expected
/// (docs/model.md §3.4–3.5): a surface reflection at once, counted in the hop's
/// `surface_hits` and in `counters.surface_hits`, and SH of that hop = the surface level for
/// the grain's bottom, H − D − Δ = 20 − 6 − 1.2 mm = 12.8 mm (to 1e-9 m); the other grain's
/// first hop SH = its release height above the crests. Seen: as expected.
#[test]
fn a_grain_released_at_the_surface_reflects_at_once() {
    let tmp = tempfile::tempdir().unwrap();
    let h = (0.02 - 0.0012 - 0.006 - 1e-9) / 0.006;
    let scene = write(
        tmp.path(),
        "surf.toml",
        &format!(
            "seed = 1\nduration = 0.3\n[flow]\nshear_velocity = 0.0429\ndepth = 0.02\n[grains]\n\
             diameter = 0.006\ndensity = 1080.0\ncount = 2\n[grains.release]\nschedule = \"list\"\n\
             [[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = {h:?}\nw = 0.3\n\
             [[grains.release.grain]]\nt = 0.0\nx = 0.0065\nheight = {h:?}\nw = 0.0\n\
             [collision]\nmodel = \"paper\"\n[output]\ntrajectories = true\ndt_out = 1e-4\n"
        ),
    );
    let out = tmp.path().join("out");
    ok(&run(&scene, &out));
    let hops = rows(&out.join("hops.csv"));
    let first = |g: &str| {
        hops.iter()
            .find(|r| r["particle"] == g && r["hop"] == "0")
            .unwrap()
            .clone()
    };
    let (a, b) = (first("0"), first("1"));
    assert_eq!(u(&a, "surface_hits"), 1, "{a:?}");
    assert!((f(&a, "sh") - 0.0128).abs() < 1e-9, "{a:?}");
    assert!((f(&b, "sh") - h * 0.006).abs() < 1e-9, "{b:?}");
    assert!(summary(&out)["counters"]["surface_hits"].as_u64().unwrap() >= 1);
    let case = Case {
        text: String::new(),
        diameters: vec![0.006, 0.006],
        dt_out: 1e-4,
        coarse: false,
    };
    let bad = check_run(&out, &case);
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

// ---------------------------------------------------------------------------------------------
// A limit refused for a reason that no longer holds
// ---------------------------------------------------------------------------------------------

/// A fine trajectory sampling: 30 C-3 grains for 1 s at `dt_out` = 1 µs, 3·10⁷ samples.
/// Refused: "grains.count × duration / dt_out = 3.000e7 trajectory samples exceeds 2e7 (~1 GB
/// in memory)" (`scene::limits::TRAJECTORY_SAMPLES_MAX`: "2·10⁷ samples of 48 B are about
/// 1 GB"). But trajectories are streamed to disk since 17 Dec (docs/model.md §3.6: batches of
/// at most 2¹⁹ samples, a grain's own long trajectory handed on in chunks of 2¹⁴; README:
/// "records streamed to disk"). Measured here: the peak resident memory of 20 grains × 1 s
/// grows by far less than 48 B a sample between 6·10⁵ and 1.2·10⁶ samples (both past one batch) (in the trial:
/// 32.1 MB at 5·10⁵, 34.5 MB at 2·10⁶, 44.4 MB at 4·10⁶ samples, about 3 B a sample), so a run
/// at the limit holds some 0.1 GB, not 1 GB, and the stated reason for refusing 3·10⁷ does not
/// hold (what grows is the file, ~95 B a sample on disk). Expected: a refusal's reason is true
/// (README: the message says "what is allowed"; here it says why), i.e. a memory limit that
/// the run's memory follows, or a limit stated as the file size it protects. The part that
/// measures the memory passes; the last assertion, on the message, fails.
#[test]
fn the_trajectory_sample_limit_gives_a_reason_that_holds() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = |dt_out: f64, count: usize| {
        format!(
            "duration = 1.0\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n[grains]\ncount = {count}\n\
             [output]\ntrajectories = true\ndt_out = {dt_out:?}\n"
        )
    };
    let (lo, hi) = (6.0e5, 1.2e6);
    let a = write(tmp.path(), "lo.toml", &scene(20.0 / lo, 20));
    let b = write(tmp.path(), "hi.toml", &scene(20.0 / hi, 20));
    let (oa, ob) = (tmp.path().join("lo"), tmp.path().join("hi"));
    let ra = peak_rss(&a, &oa);
    std::fs::remove_dir_all(&oa).unwrap();
    let rb = peak_rss(&b, &ob);
    let rows_hi = std::fs::read_to_string(ob.join("trajectories.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    std::fs::remove_dir_all(&ob).unwrap();
    assert!((rows_hi as f64 - hi).abs() < 100.0, "{rows_hi} samples");
    let per_sample = (rb as f64 - ra as f64) / (hi - lo);
    assert!(
        per_sample < 16.0,
        "memory grows by {per_sample:.1} B a sample"
    );
    let msg = refused(&run(
        &write(tmp.path(), "fine.toml", &scene(1e-6, 30)),
        &tmp.path().join("fine"),
    ));
    assert!(
        !msg.contains("in memory"),
        "memory grows by {per_sample:.1} B a sample ({ra} B at 6e5 samples, {rb} B at 1.2e6), yet: {msg}"
    );
}

/// 200 000 grains with collisions on are refused: "with a collision model the world needs
/// about 1.68 GB (8400 B a grain, measured), more than the limit 1.07 GB: at most 127826
/// grains" (`scene::limits::WORLD_BYTES_PER_GRAIN` = 8.4 kB, measured on 999 and 9 999 grains
/// before the memory work of 17–18 Dec). The README's status line now says many colliding grains
/// "take about 3 kB each (91 MB at 30 000)". Measured here (peak resident memory, 10 000 and
/// 40 000 grains of C-3 listed 2 cm apart from a CSV file, 0.05 s, paper collisions): about
/// 2.6 kB a grain (33.8 MB and 113 MB in the trial). So the message overstates the need 3.2-fold:
/// 200 000 grains would take about 0.55 GB, under the 1 GiB limit, and the limit's "at most
/// 127826 grains" is about 390 000 by the program's own measure. Expected: the refusal's
/// estimate within a factor 1.5 of the run's measured memory per grain.
#[test]
fn the_world_memory_limit_uses_the_measured_memory_per_grain() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = |n: usize| {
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
    let (a, b) = (scene(10_000), scene(40_000));
    let ra = peak_rss(&a, &tmp.path().join("oa"));
    let rb = peak_rss(&b, &tmp.path().join("ob"));
    let per_grain = (rb as f64 - ra as f64) / 30_000.0;
    let big = write(
        tmp.path(),
        "big.toml",
        "duration = 0.01\n[flow]\nshear_velocity = 0.0429\n[grains]\ncount = 400000\n\
         [grains.release]\ninterval = 1e-3\n[collision]\nmodel = \"paper\"\n",
    );
    let msg = refused(&run(&big, &tmp.path().join("obig")));
    let claimed: f64 = msg
        .split(" B a grain")
        .next()
        .and_then(|h| h.rsplit('(').next())
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or_else(|| panic!("no per-grain figure in {msg}"));
    assert!(
        claimed < 1.5 * per_grain,
        "measured {per_grain:.0} B a grain ({ra} B at 10 000 grains, {rb} B at 40 000); the refusal says: {msg}"
    );
}

/// The smallest and the largest documented diameter in one scene with the paper's collision
/// model (lognormal β, random angle): the 10 µm grain of
/// `a_fine_grain_pressed_on_a_boulder_ends_with_a_lasting_contact_error` carried into the 0.5 m grain. Expected: the
/// collision rows conserve momentum (masses 1.4e-12 and 173 kg: a ratio of 1e14), φ is Eq. 12's,
/// the hop rows count the collisions, no sample jumps, and the same bytes with 1 and 2 threads.
/// Seen: two collisions 15 µs apart (the small grain's drag turns it back onto the boulder
/// within a few relaxation times), all checks hold.
#[test]
fn the_smallest_and_the_largest_grain_collide_consistently() {
    let tmp = tempfile::tempdir().unwrap();
    let text = "seed = 1\nduration = 0.3\n[flow]\nshear_velocity = 1.0\n[grains]\ndiameter = 0.5\n\
                density = 2650.0\ncount = 2\n[grains.release]\nschedule = \"list\"\n\
                [[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 0.01\nu = 3.0\nw = 0.0\n\
                [[grains.release.grain]]\nt = 0.0\nx = -0.5\nheight = 9999\ndiameter = 1e-5\n\
                [collision]\nmodel = \"paper\"\n[output]\ntrajectories = true\ndt_out = 1e-3\n";
    let scene = write(tmp.path(), "ends.toml", text);
    let (o1, o2) = (tmp.path().join("o1"), tmp.path().join("o2"));
    ok(&run_threads(&scene, &o1, "1"));
    ok(&run_threads(&scene, &o2, "2"));
    assert!(
        !rows(&o1.join("collisions.csv")).is_empty(),
        "the grains collide"
    );
    let case = Case {
        text: text.into(),
        diameters: vec![0.5, 1e-5],
        dt_out: 1e-3,
        coarse: false,
    };
    let bad = check_run(&o1, &case);
    assert!(bad.is_empty(), "{}", bad.join("\n"));
    for n in ["hops.csv", "collisions.csv", "trajectories.csv"] {
        assert_eq!(
            std::fs::read(o1.join(n)).unwrap(),
            std::fs::read(o2.join(n)).unwrap(),
            "{n}"
        );
    }
}
