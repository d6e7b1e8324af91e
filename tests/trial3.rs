//! Trial 3 (17 Dec): what a new user's trial of the many-grain world found.
//!
//! A grain's trajectory must be continuous in position: a bed rebound, a surface reflection
//! or a grain–grain collision changes its velocity, never where it is (a relaunch after a stop
//! lifts it to the crests, which this scene has none of). In the scene below (8 grains at the
//! inlet, 87 more parked 50 m downstream so that grain 94 keeps its random stream), grain 94
//! lands at 0.1958 s on the geometric bed; its samples then descend (w = -0.062 m/s) to 0.2 s,
//! the start of the collision window in which it meets grain 90 (0.2008 s, fixed-step
//! contact). From 0.2001 s on, its samples come from the path re-integrated from its
//! checkpoint to the contact time, which took off at 0.1958 s (w = +0.031 m/s): z jumps by
//! 0.40 mm and x moves back by 2.8 um while u = +0.35 m/s. At the collision the position is
//! reset to the first pass's (`World::resolve` takes it from the record), so z jumps back by
//! 0.46 mm. Hops, samples and the collision's position come from two different paths.
//! Present before 17 Dec's memory changes (the same bytes at 4b78726); fixed 17 Dec by the replay
//! of the first pass's steps (`Slot::replay_to`): hops, samples and the contact now come from
//! one path.

use saltation::scene::Scene;
use saltation::sim::simulate_scene;

/// A grain's release in the scene: index, x, height and (u, w) if written.
type Near = (usize, f64, f64, Option<(f64, f64)>);

/// The eight grains that meet.
const NEAR: [Near; 8] = [
    (87, 0.378, 0.5, Some((0.336, 0.029))),
    (88, 0.381, 2.1, None),
    (89, 0.387, 0.5, None),
    (90, 0.39, 2.1, None),
    (91, 0.396, 0.5, None),
    (92, 0.405, 0.5, Some((0.117, -0.173))),
    (93, 0.408, 2.1, None),
    (94, 0.423, 0.5, None),
];

fn jump_scene() -> String {
    let mut s = String::from(
        r#"seed = 17
duration = 0.21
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
[bed]
model = "geometric"
[collision]
model = "paper"
contact = "fixed_step"
check_interval = 0.0001
beta_max = 2
[integrator]
method = "dop853"
[output]
trajectories = true
dt_out = 1e-4
"#,
    );
    for i in 0..95 {
        s.push_str("[[grains.release.grain]]\nt = 0.0\n");
        match NEAR.iter().find(|g| g.0 == i) {
            Some(&(_, x, h, uw)) => {
                s.push_str(&format!("x = {x:?}\nheight = {h:?}\n"));
                if let Some((u, w)) = uw {
                    s.push_str(&format!("u = {u:?}\nw = {w:?}\n"));
                }
            }
            None => s.push_str(&format!("x = {:?}\nheight = 0.5\n", 50.0 + 0.5 * i as f64)),
        }
    }
    s
}

/// Fixed 17 Dec: a rolled-back grain now replays its first pass's steps to the contact
/// (`Slot::replay_to`) instead of a re-run cut to land on it.
#[test]
fn a_grains_samples_do_not_jump_at_a_rollback() {
    let scene = Scene::from_toml(&jump_scene()).unwrap();
    let out = simulate_scene(&scene).unwrap();
    let dt = scene.trajectories_dt.unwrap();
    let mut jumps = Vec::new();
    for g in &out.run.grains {
        for p in g.trajectory.windows(2) {
            let (a, b) = (&p[0], &p[1]);
            // Between two samples a grain moves at most its speed times dt; 0.05 m/s of slack
            // covers the velocity changing within the interval (a collision, a rebound).
            let ux = (a.u.abs().max(b.u.abs()) + 0.05) * dt * 1.2 + 1e-7;
            let uz = (a.w.abs().max(b.w.abs()) + 0.05) * dt * 1.2 + 1e-7;
            if (b.x - a.x).abs() > ux || (b.z - a.z).abs() > uz {
                jumps.push((a.particle, a.t, b.x - a.x, b.z - a.z));
            }
        }
    }
    assert!(
        jumps.is_empty(),
        "position jumps (grain, t, dx, dz): {jumps:?}"
    );
}

#[test]
fn the_jump_scene_is_valid_and_runs() {
    let scene = Scene::from_toml(&jump_scene()).unwrap();
    assert_eq!(scene.count, 95);
    assert_eq!(scene.release(94).x, 0.423);
    assert_eq!(scene.release(0).x, 50.0);
    let out = simulate_scene(&scene).unwrap();
    assert_eq!(out.run.grains.len(), 95);
}
