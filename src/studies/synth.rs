//! Synthetic collision measurements from the forward model (`saltation synth-collisions`):
//! the input of [`crate::analysis::calibration`] with known truth, for its tests and for
//! `examples/noise_bias.rs`. It lives among the studies because it draws on the collision law
//! ([`crate::collision`]) while the analysis stays pure.

use crate::analysis::calibration::Measurement;
use crate::collision::{pair, BetaLaw};

/// Synthetic measurements from the forward model: equal grains (D = 6 mm, ρs = 1080 kg/m³,
/// water), `dt = 1/30 s`, velocities before from U(0.2, 0.6) (u) and U(−0.2, 0.2) (w) m/s,
/// the paper's response with its Φ and β laws, gravity drift over ±dt/2, and multiplicative
/// velocity noise: each measured velocity *vector* is scaled by `(1 + noise·N(0, 1))`, the
/// error model the paper's adjustment factors `(1 + k)` are built for (Eq. 4).
pub fn synthesize(n: usize, seed: u64, noise: f64, gravity: f64) -> Vec<Measurement> {
    synthesize_with_truth(n, seed, noise, gravity)
        .into_iter()
        .map(|s| s.0)
        .collect()
}

/// [`synthesize`], with the true `(Φ, β)` of every collision.
pub fn synthesize_with_truth(
    n: usize,
    seed: u64,
    noise: f64,
    gravity: f64,
) -> Vec<(Measurement, f64, f64)> {
    use rand::{RngExt, SeedableRng};
    use rand_distr::{Distribution, StandardNormal};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (d, rho_s, rho_f, dt) = (0.006, 1080.0, 1000.0, 1.0 / 30.0);
    let half = (1.0 - rho_f / rho_s) * gravity * dt / 2.0;
    let law = BetaLaw::default();
    let mut out = Vec::with_capacity(n);
    for id in 0..n as u64 {
        let va = [rng.random_range(0.2..0.6), rng.random_range(-0.2..0.2)];
        let vb = [rng.random_range(0.2..0.6), rng.random_range(-0.2..0.2)];
        let big_phi = pair::sample_phi(&mut rng);
        let beta = law.sample(&mut rng);
        let (a2, b2, phi) = pair::paper_response(va, vb, 1.0, 1.0, big_phi, beta);
        let (xa, za) = (rng.random_range(0.0..0.1), rng.random_range(0.005..0.03));
        let mut factor = || {
            let e: f64 = StandardNormal.sample(&mut rng);
            1.0 + noise * e
        };
        let (fa, fb, fc, fd) = (factor(), factor(), factor(), factor());
        out.push((
            Measurement {
                id,
                dt,
                m: None,
                d,
                rho_s,
                rho_f,
                xa,
                za,
                xb: xa + d * phi.cos(),
                zb: za + d * phi.sin(),
                uai: fa * va[0],
                wai: fa * (va[1] + half),
                ubi: fb * vb[0],
                wbi: fb * (vb[1] + half),
                uaf: fc * a2[0],
                waf: fc * (a2[1] - half),
                ubf: fd * b2[0],
                wbf: fd * (b2[1] - half),
            },
            big_phi,
            beta,
        ));
    }
    out
}
