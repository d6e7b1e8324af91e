//! Trial 4 (17 Dec): a new user's trial of the many-grain world after the rollback replay.
//!
//! Every hop row counts its grain–grain collisions (`pair_collisions`), and the README says
//! that twice the collision count can exceed the sum over the rows only by the collisions of
//! each grain's last hop, still in flight at the end. On the geometric bed a rebound that
//! still points down (into the next bed grain) closes the hop but opens none until the grain
//! takes off (`GrainSystem::awaiting_takeoff`). A grain–grain collision in that interval is
//! counted into the hop already closed (`note_pair_collision` adds to `self.hop`, which
//! `open_hop` then overwrites), so it is in no row of `hops.csv`; so is a surface hit there,
//! and the heights reached (SH) in it. In the scene below (12 grains of 36 mm on bed grains
//! twice their size, found by a random scene) grain 11 hits the bed at 8.1837 s, descends
//! into the valley between two bed grains for 0.15 s, is hit by grain 8 at 8.2169 s, and
//! takes off at 8.3304 s: the collision is in `collisions.csv` but in no hop.

use saltation::scene::Scene;
use saltation::sim::simulate_scene;

const GAP_SCENE: &str = r#"seed = 14760
duration = 9.489504354680847
[flow]
shear_velocity = 0.04199716972509755
depth = 0.36706870340542597
slope = 0.02
[grains]
diameter = 0.03632942638650097
density = 1080.0
count = 12
[grains.release]
schedule = "uniform"
interval = 0.23269331939669702
height = 4.906372081861205
[bed]
model = "geometric"
diameter = 0.07265885277300194
crest_level = 0.0
restitution = 1.0
friction = 0.1
[collision]
model = "paper"
beta_max = 0.5
[integrator]
method = "rodas"
rtol = 1e-06
"#;

/// For each grain: (collisions it takes part in, sum of its hops' `pair_collisions`,
/// collisions after its last hop's impact, i.e. in its last hop still in flight).
fn collision_books(src: &str) -> Vec<(usize, usize, u64, usize)> {
    let scene = Scene::from_toml(src).unwrap();
    let out = simulate_scene(&scene).unwrap();
    let mut books = Vec::new();
    for (g, run) in out.run.grains.iter().enumerate() {
        let mine: Vec<f64> = out
            .collisions
            .iter()
            .filter(|c| c.a == g || c.b == g)
            .map(|c| c.t)
            .collect();
        let rows: u64 = run.hops.iter().map(|h| h.pair_collisions as u64).sum();
        let last = run.hops.last().map_or(f64::NEG_INFINITY, |h| h.t_impact);
        let after = mine.iter().filter(|&&t| t > last).count();
        books.push((g, mine.len(), rows, after));
    }
    books
}

#[test]
#[ignore = "trial 4: a collision while a geometric-bed rebound heads into the next bed grain (awaiting take-off) is counted in no hop"]
fn every_collision_of_a_grain_is_in_one_of_its_hops_or_its_last_flight() {
    let bad: Vec<_> = collision_books(GAP_SCENE)
        .into_iter()
        .filter(|&(_, n, rows, after)| rows + after as u64 != n as u64)
        .collect();
    assert!(
        bad.is_empty(),
        "(grain, collisions, sum of pair_collisions over its hops, collisions after its last impact): {bad:?}"
    );
}

#[test]
fn the_gap_scene_is_valid_and_collides() {
    let books = collision_books(GAP_SCENE);
    assert_eq!(books.len(), 12);
    assert!(books.iter().map(|b| b.1).sum::<usize>() > 0);
}

/// A single grain (no collisions) on the geometric bed with a low restitution and high
/// friction: after its first bed-to-bed hop it lands at 0.0367 s, takes six repeated impacts
/// (each rebound still heading into the next bed grain) and then sinks through the bed: at
/// 0.052 s its centre is 0.40 mm inside bed grain 2 (centre (4.92 mm, -1.23 mm)), at 0.067 s
/// below the bed grains' tops, and it falls on at its settling velocity to z = -0.90 m by 2 s,
/// with no further bed impact. The deepest a grain can sit is the valley between two bed
/// grains, where it touches both. Not a step passing over the bed grain: RK4 at dt = 1e-5 s,
/// DOP853 at rtol 1e-8 and Rodas sink the same way (Dopri5 at rtol 1e-10 happens to stop the
/// grain first). Likely cause: the bed guard is the smallest gap over the nearest bed grains;
/// a repeated impact in the valley rebounds the grain off one bed grain while it already
/// touches or overlaps the other, so the guard is at or below zero at the restart, its sign
/// after the grace interval is taken as the starting sign, and it never crosses again.
const SINK_SCENE: &str = r#"duration = 2.0
[flow]
shear_velocity = 0.0166
depth = 0.08
[grains]
diameter = 0.0042
density = 2650.0
[bed]
model = "geometric"
diameter = 0.00246
crest_level = 0.0
restitution = 0.1
friction = 0.5
on_stop = "rest"
[output]
trajectories = true
dt_out = 0.001
"#;

#[test]
#[ignore = "trial 4: a grain sinks through the geometric bed after repeated impacts (restitution 0.1, friction 0.5)"]
fn a_grain_never_sinks_through_the_geometric_bed() {
    let scene = Scene::from_toml(SINK_SCENE).unwrap();
    let out = simulate_scene(&scene).unwrap();
    let (d, db) = (0.0042_f64, 0.00246_f64);
    // Bed grains centred at (k·Db, crest − Db/2) = (k·Db, −Db/2); the lowest centre that
    // touches two neighbours is at the valley.
    let valley = -db / 2.0 + (((d + db) / 2.0).powi(2) - (db / 2.0).powi(2)).sqrt();
    let below: Vec<(f64, f64)> = out.run.grains[0]
        .trajectory
        .iter()
        .filter(|s| s.z < valley - 1e-6)
        .map(|s| (s.t, s.z))
        .take(5)
        .collect();
    assert!(
        below.is_empty(),
        "centre below the deepest valley z = {valley:.6} m: (t, z) {below:?}"
    );
}
