//! Rebound-law invariants (issue 3), as property tests over random incoming velocities,
//! contact normals, restitution and friction.

use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use saltation::collision::{BedGeometry, ReboundLaw};
use saltation::integrators::{Direction, FiredEvent, ResetAction, System};
use saltation::scene::{Scene, TEMPLATE};
use saltation::sim::{guard, GrainSystem};

fn normal(angle: f64) -> [f64; 2] {
    // Contact normals within 60° of the vertical, pointing up.
    [angle.sin(), angle.cos()]
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// e = 1, f = 0: speed is conserved in the contact frame (elastic, frictionless).
    #[test]
    fn elastic_frictionless_rebound_conserves_speed(u in -2.0f64..2.0, w in -2.0f64..-1e-3, a in -1.0f64..1.0) {
        let law = ReboundLaw { restitution: 1.0, friction: 0.0, stokes_damping: false };
        let n = normal(a);
        let v = [u, w];
        prop_assume!(dot(v, n) < 0.0);
        let out = law.rebound(v, n, 1.0);
        let (s0, s1) = (dot(v, v).sqrt(), dot(out, out).sqrt());
        prop_assert!((s0 - s1).abs() <= 1e-14 * s0, "{} vs {}", s0, s1);
        // The normal component is reversed, the tangential kept.
        prop_assert!((dot(out, n) + dot(v, n)).abs() <= 1e-14 * s0);
    }

    /// Friction reduces the tangential velocity but never reverses it, and the normal
    /// component after is −e times before.
    #[test]
    fn friction_never_reverses_the_tangential_velocity(
        u in -2.0f64..2.0, w in -2.0f64..-1e-3, a in -1.0f64..1.0, e in 0.0f64..1.0, f in 0.0f64..2.0
    ) {
        let law = ReboundLaw { restitution: e, friction: f, stokes_damping: false };
        let n = normal(a);
        let t = [n[1], -n[0]];
        let v = [u, w];
        prop_assume!(dot(v, n) < 0.0);
        let out = law.rebound(v, n, e);
        let (vt, vt_out) = (dot(v, t), dot(out, t));
        // (Up to roundoff: a clamped 0 projects back as ~1e-17.)
        prop_assert!(vt_out * vt >= 0.0 || vt_out.abs() < 1e-14, "reversed: {} -> {}", vt, vt_out);
        prop_assert!(vt_out.abs() <= vt.abs() + 1e-15);
        prop_assert!((dot(out, n) + e * dot(v, n)).abs() <= 1e-13);
    }

    /// The stochastic bed never returns a contact facing away from the incoming velocity
    /// (shadowing rule), for any downward velocity and seed.
    #[test]
    fn shadowing_never_accepts_a_contact_facing_away(
        u in -2.0f64..2.0, w in -2.0f64..-1e-3, seed in 0u64..1000, ratio in 0.2f64..5.0
    ) {
        let bed = BedGeometry { diameter: 0.006, crest_level: 0.0012 };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let d = 0.006 * ratio;
        let n = bed.stochastic_normal(d, [u, w], &mut rng, 100);
        prop_assert!(dot([u, w], n) < 0.0, "n = {:?}", n);
        prop_assert!((dot(n, n) - 1.0).abs() < 1e-14);
        // The bed grain hit lies within ±D_bed/2 horizontally: |sin γ| ≤ D_bed/(D + D_bed).
        prop_assert!(n[0].abs() <= 0.006 / (d + 0.006) + 1e-15);
    }

    /// After the repeated-impact rule the grain leaves the bed (w > 0), or it stopped (then it
    /// is relaunched upward, or rests and the integration stops).
    #[test]
    fn after_a_bed_impact_the_grain_never_heads_into_the_bed(
        u in 0.0f64..1.5, w in -1.5f64..-1e-4, seed in 0u64..10_000, e in 0.0f64..1.0, rest in any::<bool>()
    ) {
        let on_stop = if rest { "rest" } else { "relaunch" };
        let text = TEMPLATE
            .replace("restitution = 0.65", &format!("restitution = {e}"))
            .replace("on_stop = \"relaunch\"", &format!("on_stop = \"{on_stop}\""))
            .replace("seed = 1 ", &format!("seed = {seed} "));
        let scene = Scene::from_toml(&text).unwrap();
        let y0 = [0.0, 0.0042, u, w];
        let mut sys = GrainSystem::new(&scene, 0, 0.0, &y0);
        let mut y = y0;
        let action = sys.reset(0.1, &mut y, &[FiredEvent { index: guard::BED, direction: Direction::Falling }]);
        match action {
            ResetAction::Restart => prop_assert!(y[3] > 0.0, "w after = {}", y[3]),
            ResetAction::Stop => prop_assert!(rest && sys.resting),
            ResetAction::Observe => prop_assert!(false, "a bed impact is not observed"),
        }
    }
}

/// The gap of a grain of diameter `d` at `(x, z)` to the nearest bed grain, brute force over
/// the bed grains near `x` (an independent view of `BedGeometry::gap`).
fn brute_gap(geo: &BedGeometry, d: f64, x: f64, z: f64) -> f64 {
    let k0 = (x / geo.diameter).round() as i64;
    (k0 - 3..=k0 + 3)
        .map(|k| {
            let c = geo.grain_centre(k);
            (x - c[0]).hypot(z - c[1]) - 0.5 * (d + geo.diameter)
        })
        .fold(f64::INFINITY, f64::min)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// `BedGeometry::hidden_dip` against a brute-force scan of the same path (a parabola
    /// under constant acceleration over one step, both ends clear of the bed): where 20 000
    /// evenly spaced points find the grain more than 1e-6 D inside a bed grain, it reports a
    /// time at which the grain is inside; where they find it more than 1e-6 D clear
    /// throughout, it reports nothing. (The fast grain of trial 4 crossed a crest unseen.)
    #[test]
    fn a_dip_inside_one_step_is_found_and_no_other(
        d_bed_in_d in 0.5f64..3.0,
        x0_in_d in -2.0f64..2.0,
        z0_in_d in 0.0f64..0.5,
        u in 0.05f64..5.0,
        w in -1.0f64..1.0,
        az in -20.0f64..80.0,
        h in 1e-4f64..1e-2,
    ) {
        let d = 0.005;
        let geo = BedGeometry { diameter: d_bed_in_d * d, crest_level: 0.6 * d_bed_in_d * d };
        let top = geo.takeoff_height(d);
        let p = |t: f64| -> [f64; 4] {
            [x0_in_d * d + u * t, top + z0_in_d * d + w * t + 0.5 * az * t * t, u, w + az * t]
        };
        let gap_at = |t: f64| { let y = p(t); brute_gap(&geo, d, y[0], y[1]) };
        prop_assume!(gap_at(0.0) > 1e-6 * d && gap_at(h) > 1e-6 * d);
        let n = 20_000;
        let least = (0..=n).map(|i| gap_at(h * i as f64 / n as f64)).fold(f64::INFINITY, f64::min);
        let mut path = |t: f64, y: &mut [f64]| y.copy_from_slice(&p(t));
        let found = geo.hidden_dip(d, 0.0, h, &mut path);
        if least < -1e-6 * d {
            let t = found.expect("a dip the scan sees is found");
            prop_assert!(t > 0.0 && t < h);
            prop_assert!(gap_at(t) < 0.0, "reported t = {t}: gap {}", gap_at(t));
        } else if least > 1e-6 * d {
            prop_assert!(found.is_none(), "no dip, yet t = {found:?}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, max_global_rejects: 20_000, ..ProptestConfig::default() })]

    /// Paths built to graze bed grain 0: closest approach `δ` inside its contact distance at
    /// a time inside the step (1.5 to 10 D of travel in it), heading within 40° of horizontal,
/// slightly curved. Wherever
    /// the brute-force scan sees the dip (ends clear), `hidden_dip` finds a time inside.
    #[test]
    fn a_grazing_path_is_caught(
        d_bed_in_d in 0.5f64..3.0,
        depth_in_d in 1e-5f64..0.3,
        theta in -0.7f64..0.7,
        speed in 0.3f64..5.0,
        tc_frac in 0.2f64..0.8,
        az in -20.0f64..20.0,
        travel_in_d in 1.5f64..10.0,
    ) {
        let d = 0.005;
        // A step long enough to carry the grain out of the bed grain on both sides.
        let h = (travel_in_d * d / speed).min(0.02);
        let geo = BedGeometry { diameter: d_bed_in_d * d, crest_level: 0.6 * d_bed_in_d * d };
        let c = geo.grain_centre(0);
        let r = 0.5 * (d + geo.diameter) - depth_in_d * d;
        let (q, v) = ([c[0] - r * theta.sin(), c[1] + r * theta.cos()], [speed * theta.cos(), speed * theta.sin()]);
        let tc = tc_frac * h;
        let p = |t: f64| -> [f64; 4] {
            let s = t - tc;
            [q[0] + v[0] * s, q[1] + v[1] * s + 0.5 * az * s * s, v[0], v[1] + az * s]
        };
        let gap_at = |t: f64| { let y = p(t); brute_gap(&geo, d, y[0], y[1]) };
        prop_assume!(gap_at(0.0) > 1e-6 * d && gap_at(h) > 1e-6 * d);
        let n = 20_000;
        let least = (0..=n).map(|i| gap_at(h * i as f64 / n as f64)).fold(f64::INFINITY, f64::min);
        prop_assume!(least < -1e-6 * d);
        let mut path = |t: f64, y: &mut [f64]| y.copy_from_slice(&p(t));
        let t = geo.hidden_dip(d, 0.0, h, &mut path).expect("a dip the scan sees is found");
        prop_assert!(t > 0.0 && t < h);
        prop_assert!(gap_at(t) < 0.0, "reported t = {t}: gap {}", gap_at(t));
    }
}
