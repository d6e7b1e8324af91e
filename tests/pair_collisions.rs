//! Grain–grain collisions (issue 4): the responses' invariants (property tests), Eq. 14, the
//! Φ and β laws (Kolmogorov–Smirnov), and whole runs.

mod common;

use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use saltation::collision::pair::{
    exchange, geometric_response, kinetic_energy, paper_response, sample_phi, PAPER_MU_LN,
    PAPER_SIGMA_LN,
};
use saltation::collision::BetaLaw;
use saltation::scene::{Scene, TEMPLATE};
use saltation::sim::{simulate_scene, WorldOutput};

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1024))]

    /// Momentum conserved to 1e-12 relative; tangential components unchanged; the relative
    /// normal velocity after is −β times before, i.e. separating along the normal used; β ≤ 1
    /// never adds kinetic energy.
    #[test]
    fn paper_response_invariants(
        ua in -1.0f64..1.0, wa in -1.0f64..1.0, ub in -1.0f64..1.0, wb in -1.0f64..1.0,
        ma in 1e-6f64..1e-2, mb in 1e-6f64..1e-2, big_phi in -0.5f64..0.5, beta in 0.0f64..20.0
    ) {
        let (va, vb) = ([ua, wa], [ub, wb]);
        prop_assume!((ua - ub).hypot(wa - wb) > 1e-9);
        let (a, b, phi) = paper_response(va, vb, ma, mb, big_phi, beta);
        let n = [phi.cos(), phi.sin()];
        let t = [-n[1], n[0]];
        let p0 = [ma * ua + mb * ub, ma * wa + mb * wb];
        let p1 = [ma * a[0] + mb * b[0], ma * a[1] + mb * b[1]];
        let scale = ma * dot(va, va).sqrt() + mb * dot(vb, vb).sqrt();
        prop_assert!((p0[0] - p1[0]).abs() <= 1e-12 * scale && (p0[1] - p1[1]).abs() <= 1e-12 * scale);
        prop_assert!((dot(a, t) - dot(va, t)).abs() <= 1e-12 && (dot(b, t) - dot(vb, t)).abs() <= 1e-12);
        let (rel0, rel1) = (dot(va, n) - dot(vb, n), dot(a, n) - dot(b, n));
        // Approaching along n before (|Φπ| ≤ π/2 from the relative velocity), separating after.
        prop_assert!(rel0 >= -1e-12);
        prop_assert!((rel1 + beta * rel0).abs() <= 1e-12 * (1.0 + beta));
        prop_assert!(rel1 <= 1e-12);
        if beta <= 1.0 {
            prop_assert!(kinetic_energy(a, b, ma, mb) <= kinetic_energy(va, vb, ma, mb) * (1.0 + 1e-12));
        }
    }

    /// Swapping A and B gives the mirrored result (the normal turns by π, velocities swap).
    #[test]
    fn swapping_the_grains_mirrors_the_result(
        ua in -1.0f64..1.0, wa in -1.0f64..1.0, ub in -1.0f64..1.0, wb in -1.0f64..1.0,
        ma in 1e-6f64..1e-2, mb in 1e-6f64..1e-2, big_phi in -0.5f64..0.5, beta in 0.0f64..5.0
    ) {
        prop_assume!((ua - ub).hypot(wa - wb) > 1e-9);
        let (a, b, _) = paper_response([ua, wa], [ub, wb], ma, mb, big_phi, beta);
        let (b2, a2, _) = paper_response([ub, wb], [ua, wa], mb, ma, big_phi, beta);
        for k in 0..2 {
            prop_assert!((a[k] - a2[k]).abs() < 1e-12 && (b[k] - b2[k]).abs() < 1e-12);
        }
    }

    /// The geometric response: along the line of centres, the same invariants.
    #[test]
    fn geometric_response_invariants(
        ang in -3.1f64..3.1, ua in -1.0f64..1.0, wa in -1.0f64..1.0, ub in -1.0f64..1.0, wb in -1.0f64..1.0,
        ma in 1e-6f64..1e-2, mb in 1e-6f64..1e-2, beta in 0.0f64..1.0
    ) {
        let pa = [0.0, 0.0];
        let pb = [0.006 * ang.cos(), 0.006 * ang.sin()];
        match geometric_response(pa, pb, [ua, wa], [ub, wb], ma, mb, beta) {
            None => prop_assert!(dot([ua - ub, wa - wb], [ang.cos(), ang.sin()]) <= 0.0),
            Some((a, b, phi)) => {
                prop_assert!((phi - ang).abs() < 1e-9);
                let n = [ang.cos(), ang.sin()];
                prop_assert!(dot([a[0] - b[0], a[1] - b[1]], n) <= 1e-12);
                prop_assert!((ma * ua + mb * ub - ma * a[0] - mb * b[0]).abs() < 1e-14);
                prop_assert!((ma * wa + mb * wb - ma * a[1] - mb * b[1]).abs() < 1e-14);
                prop_assert!(kinetic_energy(a, b, ma, mb) <= kinetic_energy([ua, wa], [ub, wb], ma, mb) * (1.0 + 1e-12));
            }
        }
    }
}

/// β = 1, head-on, equal masses: the normal velocities are exchanged (elastic exchange).
#[test]
fn elastic_head_on_equal_masses_exchange_velocities() {
    let (a, b) = exchange([0.3, 0.0], [-0.1, 0.0], 1.0, 1.0, [1.0, 0.0], 1.0);
    assert!((a[0] + 0.1).abs() < 1e-15 && (b[0] - 0.3).abs() < 1e-15);
}

/// Eq. 14 as printed, with its tangential misprint corrected (each grain keeps its own
/// tangential component): `(v_Af)_n = ½{β[−(v_Ai)_n + (v_Bi)_n] + [(v_Ai)_n + (v_Bi)_n]}`,
/// `(v_Bf)_n = ½{β[(v_Ai)_n − (v_Bi)_n] + [(v_Ai)_n + (v_Bi)_n]}`, reproduced exactly for equal
/// masses.
#[test]
fn equal_masses_reproduce_eq_14() {
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    use rand::RngExt;
    for _ in 0..1000 {
        let va = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        let vb = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        let big_phi: f64 = rng.random_range(-0.5..0.5);
        let beta: f64 = rng.random_range(0.0..5.0);
        let (a, b, phi) = paper_response(va, vb, 2e-4, 2e-4, big_phi, beta);
        let n = [phi.cos(), phi.sin()];
        let t = [-n[1], n[0]];
        let (an, bn) = (dot(va, n), dot(vb, n));
        let an_f = 0.5 * (beta * (-an + bn) + (an + bn));
        let bn_f = 0.5 * (beta * (an - bn) + (an + bn));
        assert!((dot(a, n) - an_f).abs() < 1e-14 && (dot(b, n) - bn_f).abs() < 1e-14);
        assert!((dot(a, t) - dot(va, t)).abs() < 1e-14 && (dot(b, t) - dot(vb, t)).abs() < 1e-14);
        // Eq. 12: φ = Φπ + atan2(w_A − w_B, u_A − u_B).
        let expected = big_phi * std::f64::consts::PI + (va[1] - vb[1]).atan2(va[0] - vb[0]);
        assert!((phi - expected).abs() < 1e-15);
    }
}

/// |Φ|π follows `F(φ) = sin²φ` on [0, π/2] and the sign is fair: with n = 20 000 at seed 9 the
/// KS statistic is below the 1 % critical value 1.63/√n = 0.0115.
#[test]
fn phi_sampling_follows_sin_squared() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let n = 20_000;
    let draws: Vec<f64> = (0..n).map(|_| sample_phi(&mut rng)).collect();
    let d = common::ks(
        draws
            .iter()
            .map(|p| p.abs() * std::f64::consts::PI)
            .collect(),
        |x| x.sin().powi(2),
    );
    assert!(d < 1.63 / (n as f64).sqrt(), "KS D = {d}");
    let positive = draws.iter().filter(|p| **p > 0.0).count() as f64 / n as f64;
    assert!((positive - 0.5).abs() < 0.015, "{positive}");
    // And the uniform law is rejected by the same test.
    let d_uniform = common::ks(
        draws
            .iter()
            .map(|p| p.abs() * std::f64::consts::PI)
            .collect(),
        |x| x / std::f64::consts::FRAC_PI_2,
    );
    assert!(d_uniform > 0.1, "{d_uniform}");
}

/// β follows LogNormal(−0.354, 1.761) (Eq. 10): KS against its distribution function (via the
/// standard normal's, by the Abramowitz–Stegun 7.1.26 erf); about 42 % of draws exceed 1.
#[test]
fn beta_sampling_follows_the_lognormal() {
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    let law = BetaLaw::default();
    let n = 20_000;
    let draws: Vec<f64> = (0..n).map(|_| law.sample(&mut rng)).collect();
    let erf = |x: f64| {
        let t = 1.0 / (1.0 + 0.3275911 * x.abs());
        let y = 1.0
            - (((((1.061405429 * t - 1.453152027) * t) + 1.421413741) * t - 0.284496736) * t
                + 0.254829592)
                * t
                * (-x * x).exp();
        y.copysign(x)
    };
    let cdf = |b: f64| {
        0.5 * (1.0 + erf((b.ln() - PAPER_MU_LN) / (PAPER_SIGMA_LN * std::f64::consts::SQRT_2)))
    };
    let d = common::ks(draws.clone(), cdf);
    assert!(d < 1.63 / (n as f64).sqrt(), "KS D = {d}");
    let above = draws.iter().filter(|b| **b > 1.0).count() as f64 / n as f64;
    // P(β > 1) = Φ(−0.354/1.761)… = 1 − Φ(0.201) = 0.4203.
    assert!((above - 0.4203).abs() < 0.012, "{above}");
    // A cap is honoured.
    let capped = BetaLaw::LogNormal {
        mu_ln: PAPER_MU_LN,
        sigma_ln: PAPER_SIGMA_LN,
        max: 1.0,
    };
    assert!((0..1000).all(|_| capped.sample(&mut rng) <= 1.0));
}

fn scene(text: &str) -> Scene {
    Scene::from_toml(text).unwrap_or_else(|e| panic!("{e}"))
}

fn run(text: &str) -> WorldOutput {
    simulate_scene(&scene(text)).unwrap()
}

/// A scene of 6 mm grains (s = 2.65) listed at `t = 0`, each `(x, height in D, u)`, in a flow
/// of shear velocity `ustar`; `top` goes before the first table, `collision` into
/// `[collision]`.
fn listed(top: &str, ustar: f64, grains: &[(f64, f64, f64)], collision: &str) -> String {
    let list: String = grains
        .iter()
        .map(|(x, h, u)| {
            format!("[[grains.release.grain]]\nt = 0.0\nx = {x}\nheight = {h}\nu = {u}\n")
        })
        .collect();
    format!(
        "{top}\n[flow]\nshear_velocity = {ustar}\n[grains]\ndiameter = 0.006\ndensity = 2650.0\n[grains.release]\nschedule = \"list\"\n{list}[collision]\n{collision}\n"
    )
}

/// The cradle's scene: still water (u* = 1 µm/s), three 6 mm grains in a row 0.2 D apart at
/// 3 D, the outer two moving towards the middle one at ±0.2 m/s.
fn cradle(top: &str, collision: &str) -> String {
    let (d, gap) = (0.006, 0.2 * 0.006);
    listed(
        &format!("duration = 0.05\n{top}"),
        1e-6,
        &[
            (-(d + gap), 3.0, 0.2),
            (0.0, 3.0, 0.0),
            (d + gap, 3.0, -0.2),
        ],
        collision,
    )
}

/// Still water (u* = 1 µm/s), three equal grains in a row, released together at one height:
/// the outer two move towards the middle one at ±0.2 m/s and reach it at the same instant
/// (mirror symmetry). With the geometric response and β = 1 this is Newton's cradle: the
/// contacts are resolved one after another in a defined order, and the end state is the
/// symmetric one — the outer grains leave at about ±0.2 m/s, the middle one stays.
#[test]
fn three_grains_meeting_at_one_instant() {
    let text = cradle(
        "seed = 1",
        "model = \"geometric\"\nbeta = \"constant\"\nbeta_constant = 1.0",
    );
    let out = run(&text);
    assert!(out.collisions.len() >= 2, "{:?}", out.collisions);
    let (c0, c1) = (&out.collisions[0], &out.collisions[1]);
    assert!(
        (c0.t - c1.t).abs() < 1e-6,
        "simultaneous: {} vs {}",
        c0.t,
        c1.t
    );
    assert!(
        c0.t < c1.t || (c0.t == c1.t && (c0.a, c0.b) < (c1.a, c1.b)),
        "defined order"
    );
    // Kinetic energy and momentum over the whole sequence (β = 1: elastic).
    let total_ke_change: f64 = out
        .collisions
        .iter()
        .map(|c| c.ke_after - c.ke_before)
        .sum();
    assert!(total_ke_change.abs() < 1e-12, "{total_ke_change}");
    // Grains are still in flight at t = 0.05 (3 D up), so read the final velocities from the
    // collision records: the last velocity each grain was given.
    let mut u = [0.2, 0.0, -0.2];
    for c in &out.collisions {
        u[c.a] = c.ua_after;
        u[c.b] = c.ub_after;
    }
    assert!(
        (u[0] + 0.2).abs() < 0.01 && (u[2] - 0.2).abs() < 0.01 && u[1].abs() < 0.01,
        "{u:?}"
    );
}

/// A grain that hits the bed and, right after its rebound, the grain falling just above it:
/// both events are resolved in time order (bed impact first), and the pair collision
/// conserves momentum.
#[test]
fn bed_impact_and_pair_contact_in_quick_succession() {
    let d = 0.006;
    let text = format!(
        r#"duration = 0.5
[flow]
shear_velocity = 1e-6
[grains]
diameter = {d}
density = 2650.0
[grains.release]
schedule = "list"
[[grains.release.grain]]
t = 0.0
x = 0.0
height = 0.02
u = 0.0
w = -0.3
[[grains.release.grain]]
t = 0.0
x = 0.0
height = 1.05
u = 0.0
w = -0.3
[collision]
model = "geometric"
beta = "constant"
beta_constant = 0.8
"#
    );
    let out = run(&text);
    let first_impact = out.run.grains[0].hops[0].t_impact;
    assert!(!out.collisions.is_empty());
    let c = &out.collisions[0];
    assert!(
        c.t > first_impact,
        "collision at {} before the bed impact at {first_impact}",
        c.t
    );
    assert!(c.t - first_impact < 0.05);
    let p0 = c.m_a * c.wa_before + c.m_b * c.wb_before;
    let p1 = c.m_a * c.wa_after + c.m_b * c.wb_after;
    assert!((p0 - p1).abs() < 1e-15);
    assert!(
        c.wa_before > 0.0 && c.wb_before < 0.0,
        "A going up after its rebound, B coming down"
    );
}

/// The paper scene runs: 30 grains, collisions counted, about 42 % of β above 1, and the hop
/// rows carry their collision counts.
#[test]
fn paper_multi_scene_runs() {
    let text = std::fs::read_to_string("scenes/paper-multi.toml").unwrap();
    let out = run(&text);
    assert_eq!(out.run.grains.len(), 30);
    assert!(out.stats.count > 100, "{:?}", out.stats);
    // P(β > 1) = 0.4203 under Eq. 10 (see beta_sampling_follows_the_lognormal); over n
    // collisions the share is binomial, within 4 standard errors √(p(1 − p)/n).
    let n = out.stats.count as f64;
    let se = (0.4203f64 * (1.0 - 0.4203) / n).sqrt();
    let share = out
        .stats
        .beta_gt_1_fraction
        .expect("collisions were resolved");
    assert!(
        (share - 0.4203).abs() < 4.0 * se,
        "{share} vs 0.4203 ± {}",
        4.0 * se
    );
    let per_hop: u64 = out.run.hops().map(|h| h.pair_collisions as u64).sum();
    // Each collision is counted in both grains' hops (the last, unfinished hops excepted).
    assert!(
        per_hop <= 2 * out.stats.count && per_hop + 60 >= 2 * out.stats.count,
        "{per_hop} vs {}",
        out.stats.count
    );
    for c in &out.collisions {
        assert!(c.a < c.b && c.t >= 0.0 && c.beta > 0.0);
    }
    // Time order.
    assert!(out.collisions.windows(2).all(|w| w[0].t <= w[1].t));
}

/// The flicker re-collisions found by a new-user trial (docs/model.md §5.3): the pair was
/// reset where the solvers landed on the contact time, up to 1e-8 m short of the located
/// contact, so it counted as separated at once and collided again 1e-10–1e-7 s later: 76 of
/// the 362 collisions of seed 1 before the fix. A genuine second collision needs the pair to
/// separate and come back; at the paper's relative speeds (≥ 1e-2 m/s) and accelerations
/// (≤ 10² m/s²) that takes far longer than a microsecond. Reference: the records' own times.
#[test]
fn paper_multi_has_no_flicker_recollisions() {
    let text = std::fs::read_to_string("scenes/paper-multi.toml").unwrap();
    for seed in 1..=3 {
        let mut sc = scene(&text);
        sc.seed = seed;
        let out = simulate_scene(&sc).unwrap();
        let mut last = std::collections::HashMap::new();
        for c in &out.collisions {
            if let Some(t0) = last.insert((c.a, c.b), c.t) {
                assert!(
                    c.t - t0 > 1e-6,
                    "seed {seed}: pair ({}, {}) again {:e} s after its collision at {t0}",
                    c.a,
                    c.b,
                    c.t - t0
                );
            }
        }
        assert!(out.collisions.len() > 100, "seed {seed}");
    }
}

/// The cradle with the paper's response (random normal, lognormal β): the contacts at one
/// instant end (no endless exchange among three touching grains) and every one conserves
/// momentum (Eq. 1).
#[test]
fn three_grains_meeting_at_one_instant_paper_response() {
    for seed in 1..=8 {
        let text = cradle(
            &format!("seed = {seed}"),
            "model = \"paper\"\nbeta_max = 1.0",
        );
        let out = run(&text);
        assert!(
            !out.collisions.is_empty() && out.collisions.len() < 20,
            "seed {seed}: {} collisions",
            out.collisions.len()
        );
        for c in &out.collisions {
            let p0 = c.m_a * c.ua_before + c.m_b * c.ub_before;
            let p1 = c.m_a * c.ua_after + c.m_b * c.ub_after;
            let q0 = c.m_a * c.wa_before + c.m_b * c.wb_before;
            let q1 = c.m_a * c.wa_after + c.m_b * c.wb_after;
            let scale = c.m_a * 0.4;
            assert!((p0 - p1).abs() < 1e-12 * scale && (q0 - q1).abs() < 1e-12 * scale);
        }
    }
}

fn dense_geometric(beta: &str) -> String {
    TEMPLATE
        .replace("count = 1 ", "count = 200 ")
        .replace("schedule = \"uniform\"", "schedule = \"paper\"")
        .replace(
            "height = 0.5              # bottom",
            "heights = [0.5, 2.0, 3.5, 5.0]  # bottom",
        )
        .replace("interval = 0.0 ", "interval = 0.04 ")
        .replace("w = 0.0                   # m/s", "")
        .replace(
            "model = \"none\"",
            &format!("model = \"geometric\"\n{beta}"),
        )
        .replace("duration = 10.0", "duration = 1.5")
        .replace("trajectories = false", "trajectories = true")
        .replace("# dt_out = 1e-3", "dt_out = 2e-3")
}

/// Geometric response in a dense 200-grain scene (β = 0.9), seeds 1–4: no pair ever overlaps
/// by more than 1e-4 D at the trajectory samples (a pair that collides separates along the
/// line of centres). The bound: pairs in lasting contact (a grain resting on one below while
/// both fall) can pass into each other by a hair under the geometric response
/// (`docs/model.md` §5.1); a scan of seeds 1–8 (session 3, with bisection and with the
/// Anderson–Björck contact locator alike) found overlaps up to 4.2e-5 D (0.25 µm), at seed 1
/// with bisection none beyond 1e-6 D, which the test used to assert and which held by luck.
/// A wrong sample is of order a diameter: at main's 296e9d5 the deepest "overlap" was 5.0 mm,
/// grains 136 and 155 at t = 2.408 s (see `dense_scene_samples_are_continuous`).
#[test]
fn geometric_mode_dense_scene_has_no_overlaps() {
    let d = 0.006;
    for seed in 1..=4 {
        let text = dense_geometric("beta = \"constant\"\nbeta_constant = 0.9")
            .replace("seed = 1 ", &format!("seed = {seed} "));
        let out = run(&text);
        assert!(
            out.stats.count > 50,
            "dense enough to collide: {:?}",
            out.stats
        );
        // Group samples by time.
        let mut by_t: std::collections::BTreeMap<u64, Vec<(f64, f64)>> = Default::default();
        for g in &out.run.grains {
            for p in &g.trajectory {
                by_t.entry((p.t * 1e6).round() as u64)
                    .or_default()
                    .push((p.x, p.z));
            }
        }
        let mut worst = f64::INFINITY;
        for pts in by_t.values() {
            for i in 0..pts.len() {
                for j in i + 1..pts.len() {
                    let gap = (pts[i].0 - pts[j].0).hypot(pts[i].1 - pts[j].1) - d;
                    worst = worst.min(gap);
                }
            }
        }
        assert!(
            worst > -1e-4 * d,
            "seed {seed}: deepest overlap {worst:e} m"
        );
    }
}

/// The dense scene's trajectory samples are those of a moving grain: successive samples of a
/// grain (2 ms apart, speeds below 1 m/s in a C-3 flow) move it by less than 4 mm, and never
/// repeat the same state exactly. A regression: at main's 296e9d5 33 steps jumped by more than 4 mm and
/// 227 successive samples repeated the previous one bit for bit (grain 155 jumped from x =
/// 0.38675 m at t = 2.404 s to 0.40599 m at 2.406 s and stayed frozen there while its records
/// showed it flying); fixed on main by 211e8de.
#[test]
fn dense_scene_samples_are_continuous() {
    let out = run(&dense_geometric("beta = \"constant\"\nbeta_constant = 0.9"));
    let (mut jumps, mut frozen) = (Vec::new(), 0);
    for g in &out.run.grains {
        for p in g.trajectory.windows(2) {
            assert!((p[1].t - p[0].t - 2e-3).abs() < 1e-9, "{:?}", p);
            if (p[1].x - p[0].x).hypot(p[1].z - p[0].z) > 4e-3 {
                jumps.push((p[0].particle, p[0].t));
            }
            frozen +=
                usize::from((p[0].x, p[0].z, p[0].u, p[0].w) == (p[1].x, p[1].z, p[1].u, p[1].w));
        }
    }
    assert!(
        jumps.is_empty() && frozen == 0,
        "{} jumps (first {:?}), {frozen} frozen",
        jumps.len(),
        jumps.first()
    );
}

/// The same dense scene with the paper's lognormal β: repeated collisions with β ≫ 1 pump
/// energy without bound. At seed 1 the run must stop with a typed error naming the grain and
/// the remedy, rather than integrating nonsense; with the remedy (`beta_max = 1`) the same
/// scene runs and no collision adds kinetic energy.
#[test]
fn runaway_energy_is_a_clear_error() {
    let s = scene(&dense_geometric(""));
    assert_eq!(s.seed, 1);
    match simulate_scene(&s) {
        Err(e @ saltation::sim::SimError::Runaway { .. }) => {
            assert!(e.to_string().contains("beta_max"), "{e}");
            if let saltation::sim::SimError::Runaway { speed, beta, .. } = e {
                // Over max(1000 u*, 10 m/s) = 42.9 m/s, after a β > 1.
                assert!(speed > 42.9 && beta > 1.0, "{speed} {beta}");
            }
        }
        other => panic!("seed 1 must run away, got {:?}", other.map(|o| o.stats)),
    }
    let capped = scene(&dense_geometric("beta_max = 1.0"));
    let out = simulate_scene(&capped).unwrap();
    assert!(out.stats.count > 50, "{:?}", out.stats);
    for c in &out.collisions {
        assert!(c.beta <= 1.0);
        assert!(c.ke_after <= c.ke_before * (1.0 + 1e-12), "{c:?}");
    }
    assert!(out.stats.energy_added == 0.0 && out.stats.energy_change <= 0.0);
}

/// Same scene and seed → byte-identical hops.csv and collisions.csv, with 1 or 2 threads
/// (99 grains: enough that the grains are advanced in parallel); summary.json identical but
/// for `wall_seconds`.
#[test]
fn determinism_through_the_binary() {
    let dir = tempfile::tempdir().unwrap();
    let scene_path = dir.path().join("many.toml");
    let text = std::fs::read_to_string("scenes/paper-multi.toml")
        .unwrap()
        .replace("count = 30", "count = 99")
        .replace("duration = 10.0", "duration = 2.0")
        .replace("model = \"paper\"", "model = \"paper\"\nbeta_max = 1.0");
    std::fs::write(&scene_path, text).unwrap();
    let run = |name: &str, threads: &str| {
        let out = dir.path().join(name);
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_saltation"))
            .env("RAYON_NUM_THREADS", threads)
            .args([
                "run",
                scene_path.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let mut summary: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        summary["counters"]["wall_seconds"] = serde_json::Value::Null;
        (
            std::fs::read(out.join("hops.csv")).unwrap(),
            std::fs::read(out.join("collisions.csv")).unwrap(),
            summary,
        )
    };
    let (h1, c1, s1) = run("one", "1");
    let (h2, c2, s2) = run("two", "2");
    let rows = String::from_utf8_lossy(&c1).lines().count() as u64 - 1;
    assert!(rows > 50, "collisions happened: {rows}");
    assert_eq!(Some(rows), s1["collisions"]["count"].as_u64());
    assert_eq!(h1, h2);
    assert_eq!(c1, c2);
    assert_eq!(s1, s2);
    let header = String::from_utf8_lossy(&c1)
        .lines()
        .next()
        .unwrap()
        .to_string();
    assert_eq!(
        header,
        "t,a,b,m_a,m_b,ua_before,wa_before,ub_before,wb_before,ua_after,wa_after,ub_after,wb_after,phi,Phi,beta,ke_before,ke_after"
    );
    for key in [
        "count",
        "per_grain_second",
        "beta_gt_1_fraction",
        "energy_added",
    ] {
        assert!(s1["collisions"][key].is_number(), "collisions.{key}");
    }
}

/// Grains of different sizes and densities: a 4 mm quartz grain (2650 kg/m³) meets an 8 mm
/// light grain (1080 kg/m³) head-on in still water. Contact happens at the mean diameter
/// (Eq. 11 with (D_A + D_B)/2), the masses are ρs V of each, momentum is conserved with them,
/// and β = 1 conserves kinetic energy.
#[test]
fn grains_of_different_sizes_and_densities_collide() {
    let text = r#"duration = 0.03
[flow]
shear_velocity = 1e-6
[grains]
diameter = 0.006
density = 1500.0
[grains.release]
schedule = "list"
[[grains.release.grain]]
t = 0.0
x = -0.0075
height = 4.5
u = 0.3
diameter = 0.004
density = 2650.0
[[grains.release.grain]]
t = 0.0
x = 0.0075
height = 2.0
u = -0.3
diameter = 0.008
density = 1080.0
[collision]
model = "geometric"
beta = "constant"
beta_constant = 1.0
"#;
    // Centres start 15 mm apart at the same height: crest 1.2 mm + radius + bottom height,
    // 1.2 + 2 + 4.5 × 4 = 21.2 mm and 1.2 + 4 + 2 × 8 = 21.2 mm; they meet about 15 ms later.
    let out = run(text);
    assert!(!out.collisions.is_empty(), "they must meet");
    let c = &out.collisions[0];
    // Closing 9 mm at ≤ 0.6 m/s: about 15 ms (8 mm contact would be ~12 ms, 4 mm ~19 ms).
    assert!(c.t > 0.0145 && c.t < 0.0175, "contact at t = {}", c.t);
    let (ma, mb) = (c.m_a, c.m_b);
    let vol = |d: f64| std::f64::consts::PI * d * d * d / 6.0;
    assert!((ma - 2650.0 * vol(0.004)).abs() < 1e-15, "m_a = {ma}");
    assert!((mb - 1080.0 * vol(0.008)).abs() < 1e-15, "m_b = {mb}");
    let p0 = [
        ma * c.ua_before + mb * c.ub_before,
        ma * c.wa_before + mb * c.wb_before,
    ];
    let p1 = [
        ma * c.ua_after + mb * c.ub_after,
        ma * c.wa_after + mb * c.wb_after,
    ];
    assert!((p0[0] - p1[0]).abs() < 1e-15 && (p0[1] - p1[1]).abs() < 1e-15);
    assert!((c.ke_after - c.ke_before).abs() < 1e-15 * c.ke_before.max(1e-9) + 1e-18);
}

/// Grains released at the fastest speeds a scene allows (±50 m/s here, within ±100) meet at
/// once: the collision (β ≤ 1) gives them no more speed than they had, so it is not a
/// runaway, though both are past 10 m/s (the runaway limit is at least ten times the fastest
/// release, docs/model.md §5.1). Reference: momentum conservation (Eq. 1).
#[test]
fn fast_releases_that_collide_are_not_runaways() {
    let d = 0.006;
    let text = listed(
        "duration = 0.01",
        1e-3,
        &[(-1.2 * d, 3.0, 50.0), (0.0, 3.0, -50.0)],
        "model = \"paper\"\nbeta_max = 1.0",
    );
    let out = run(&text);
    let c = &out.collisions[0];
    assert!(c.ua_before > 10.0 && c.ub_before < -10.0, "{c:?}");
    let p0 = c.m_a * c.ua_before + c.m_b * c.ub_before;
    let p1 = c.m_a * c.ua_after + c.m_b * c.ub_after;
    assert!((p0 - p1).abs() < 1e-12 * c.m_a * 100.0);
}

/// A run that would collide without end stops at `collision.max_collisions` with a typed
/// error naming the key, after exactly that many collisions: the paper's scene without
/// exclusion and with fixed-step checks every 0.1 ms, where settled grains collide at every
/// check (docs/model.md §5.4). Out-of-range budgets are refused naming the field.
#[test]
fn endless_collisions_stop_at_the_budget() {
    let text = std::fs::read_to_string("scenes/paper-multi.toml")
        .unwrap()
        .replace(
            "[collision]\nmodel = \"paper\"\n",
            "[collision]\nmodel = \"paper\"\nbeta_max = 1.0\ncontact = \"fixed_step\"\ncheck_interval = 1e-4\nexclusion = \"none\"\nmax_collisions = 2000\n",
        );
    let err = simulate_scene(&scene(&text)).unwrap_err();
    match &err {
        saltation::sim::SimError::CollisionBudget {
            limit,
            t,
            no_exclusion,
            touches,
        } => {
            // The paper's response has no touches.
            assert_eq!(*touches, 0);
            assert_eq!(*limit, 2000);
            assert!(*t > 0.0 && *t < 10.0);
            assert!(*no_exclusion);
        }
        other => panic!("{other}"),
    }
    assert!(
        err.to_string().contains("collision.max_collisions"),
        "{err}"
    );
    for bad in ["0", "1000000001"] {
        let e = Scene::from_toml(
            &text.replace("max_collisions = 2000", &format!("max_collisions = {bad}")),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("collision.max_collisions") && e.contains(bad),
            "{e}"
        );
    }
    // Within the budget, the same scene runs: the budget changes nothing below it.
    let fine = text.replace("max_collisions = 2000", "max_collisions = 10000000");
    let short = fine.replace("duration = 10.0", "duration = 1.0");
    assert!(simulate_scene(&scene(&short)).is_ok());
}

/// With β capped at 1 no collision adds energy, so `energy_added` is an empty sum: it must be
/// written as 0, not -0 (Rust's empty `f64` sum is -0.0; found by a trial: every capped run of
/// `scenes/sweeps/t-star.toml` had `"energy_added": -0.0` in summary.json and `-0` in the
/// merged runs.csv). The same for `energy_change` of a run without any collision.
#[test]
fn empty_energy_sums_are_positive_zero() {
    let none = saltation::sim::CollisionStats::of(&[], 1.0, 0);
    assert!(none.energy_added == 0.0 && none.energy_added.is_sign_positive());
    assert!(none.energy_change == 0.0 && none.energy_change.is_sign_positive());
    let capped = scene(&dense_geometric("beta_max = 1.0"));
    let out = simulate_scene(&capped).unwrap();
    assert!(out.stats.count > 50, "{:?}", out.stats);
    assert!(out.collisions.iter().all(|c| c.beta <= 1.0));
    assert!(
        out.stats.energy_added == 0.0 && out.stats.energy_added.is_sign_positive(),
        "{:?}",
        out.stats
    );
    let json = serde_json::to_string(&out.stats).unwrap();
    assert!(json.contains("\"energy_added\":0.0"), "{json}");
}

/// A scene with located contacts (the default) that has more collisions than its budget stops
/// naming the key, without blaming `exclusion = "none"` and `check_interval`, which it does not
/// use (found by a trial: `scenes/paper-multi.toml` has 321 collisions at seed 1; with
/// `max_collisions = 320` the message said its pairs collided "without end" because of
/// settled grains without exclusion). With as many as it has it runs (301 at seed 1 since the
/// rollback replays the first pass's steps, 17 Dec; 321 before).
#[test]
fn collision_budget_message_fits_the_scene() {
    let text = std::fs::read_to_string("scenes/paper-multi.toml").unwrap();
    let with = |n: u64| {
        text.replace(
            "[collision]\nmodel = \"paper\"\n",
            &format!("[collision]\nmodel = \"paper\"\nmax_collisions = {n}\n"),
        )
    };
    let n = simulate_scene(&scene(&with(1_000_000)))
        .unwrap()
        .stats
        .count;
    assert!(n > 100, "{n} collisions");
    let out = simulate_scene(&scene(&with(n))).unwrap();
    assert_eq!(out.stats.count, n);
    let err = simulate_scene(&scene(&with(n - 1))).unwrap_err();
    assert!(
        matches!(
            err,
            saltation::sim::SimError::CollisionBudget {
                limit,
                no_exclusion: false,
                ..
            } if limit == n - 1
        ),
        "{err}"
    );
    let msg = err.to_string();
    assert!(
        msg.starts_with(&format!(
            "{} grain-grain collisions resolved by t = ",
            n - 1
        )) && msg.contains("(collision.max_collisions)")
            && !msg.contains("exclusion")
            && !msg.contains("check_interval"),
        "{msg}"
    );
}

/// A run with grain–grain collisions on that resolves none has no share of collisions with
/// β > 1: `collisions.beta_gt_1_fraction` is `null` in summary.json, as every other statistic
/// of an empty set, not 0.0 (until 18 Dec it was 0.0, and a merged mean over seeds counted
/// those runs as collisions that never drew β > 1; noticed by trial 16). Two 6 mm grains 20 D
/// apart, released at rest in still water, never meet.
#[test]
fn share_of_beta_above_one_is_null_without_collisions() {
    let none = saltation::sim::CollisionStats::of(&[], 1.0, 0);
    assert_eq!(none.beta_gt_1_fraction, None);
    let text = listed(
        "duration = 0.2\nseed = 1",
        1e-6,
        &[(0.0, 2.0, 0.0), (0.12, 2.0, 0.0)],
        "model = \"paper\"",
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("apart.toml");
    std::fs::write(&path, text).unwrap();
    let out = dir.path().join("out");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_saltation"))
        .args([
            "run",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["collisions"]["count"].as_u64(), Some(0), "{s}");
    assert!(s["collisions"]["beta_gt_1_fraction"].is_null(), "{s}");
    // The independent view: collisions.csv has its header and no row.
    let rows = std::fs::read_to_string(out.join("collisions.csv")).unwrap();
    assert_eq!(rows.lines().count(), 1, "{rows}");
}

/// Twelve 43.5 µm grains released 1.2 D apart near the bed of a violent shallow flow (u* =
/// 0.79 m/s, depth 2.2 mm; geometric bed and response, rodas at rtol 1e-3) fall into a lasting
/// contact in which most contacts are *touches*: located where the pair is already moving
/// apart along the line of centres, so the response changes nothing. They cost a collision's
/// work, so the budget (`collision.max_collisions`) counts them, and the lasting-contact
/// message counts a streak's collisions apart from its contacts. Until 18 Dec neither did: a
/// budget of 5 000 "collisions" let one pair make 13 594 contacts, and the message said it
/// "collided 13594 times" beside a run of 5 000 collisions. The independent view: the pair's
/// contacts cannot exceed the run's, and the run's collisions plus touches are the budget.
#[test]
fn touches_count_in_the_budget_and_the_streak() {
    let d = 4.35e-5;
    let grains: String = (0..12)
        .map(|i| {
            format!(
                "[[grains.release.grain]]\nt = 0.0\nx = {}\nheight = {}\n",
                i as f64 * 1.2 * d,
                0.6 + 0.3 * (i % 2) as f64
            )
        })
        .collect();
    let budget = 2000u64;
    let text = format!(
        "duration = 0.05\nseed = 3\n[flow]\nshear_velocity = 0.79\ndepth = 0.0022\n\
         [grains]\ndiameter = {d}\n[grains.release]\nschedule = \"list\"\n{grains}\
         [bed]\nmodel = \"geometric\"\n[collision]\nmodel = \"geometric\"\nmax_collisions = {budget}\n\
         [integrator]\nmethod = \"rodas\"\nrtol = 1e-3\n"
    );
    let err = simulate_scene(&scene(&text)).unwrap_err();
    let saltation::sim::SimError::LastingContact {
        count,
        collisions,
        ref ended,
        particle: None,
        ..
    } = err
    else {
        panic!("{err}");
    };
    assert!(u64::from(count) <= budget, "{err}");
    assert!(collisions < count, "touches among the contacts: {err}");
    let msg = err.to_string();
    assert!(
        msg.contains(&format!(
            "met {count} times ({collisions} collisions, the others touches"
        )),
        "{msg}"
    );
    // "2000 grain-grain contacts resolved by t = … s (C collisions and T touches …)".
    let numbers: Vec<u64> = ended
        .split(|c: char| !c.is_ascii_digit())
        .filter_map(|w| w.parse().ok())
        .collect();
    let head = format!("{budget} grain-grain contacts resolved by t = ");
    assert!(ended.starts_with(&head), "{ended}");
    let tail = &ended[ended.find(" s (").expect("the counts") + 4..];
    let counts: Vec<u64> = tail
        .split(|c: char| !c.is_ascii_digit())
        .filter_map(|w| w.parse().ok())
        .collect();
    assert_eq!(counts[0] + counts[1], budget, "{ended} ({numbers:?})");
    assert!(counts[0] >= u64::from(collisions), "{ended}");
}
