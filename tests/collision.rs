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
