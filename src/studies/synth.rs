//! Synthetic collision measurements from the forward model (`saltation synth-collisions`):
//! the input of [`crate::analysis::calibration`] with known truth, for its tests and for
//! `examples/noise_bias.rs`. It lives among the studies because it draws on the collision law
//! ([`crate::collision`]) while the analysis stays pure.

use crate::analysis::calibration::Measurement;
use crate::collision::{pair, BetaLaw};

/// Most films `synth-collisions --n` writes: 10⁷ (about 1 GB of CSV; 10¹¹ asked the allocator
/// for 17 TB, found by a new user's trial).
pub const SYNTH_MAX: usize = 10_000_000;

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

/// The film parameters of [`from_run`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Film {
    /// Time between the two frames (s); the contact is halfway.
    pub dt: f64,
    /// Multiplicative velocity noise (standard deviation of `e` in `1 + noise·e`).
    pub noise: f64,
    /// Seed of the noise.
    pub seed: u64,
    /// Gravity (m/s²).
    pub gravity: f64,
}

/// Why a run's collisions could not be turned into films.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FromRunError {
    /// A file could not be read or parsed.
    #[error("{path}: {reason}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
    /// The run has no collision of two equal grains (the analysis needs equal grains).
    #[error("{path}: {}", no_collisions_reason(*rows, *unequal))]
    NoCollisions {
        /// The file.
        path: String,
        /// Rows read.
        rows: usize,
        /// Rows of unequal masses (not filmed).
        unequal: usize,
    },
}

/// Why a run's collisions.csv gave no film: it has no row (the run resolved no collision:
/// trial 17 was told to switch on a collision model and use one grain size, which its scene
/// had), or only collisions of unequal grains.
fn no_collisions_reason(rows: usize, unequal: usize) -> String {
    if rows == 0 {
        "the run resolved no grain–grain collision (no row): nothing to film; a longer run, or more grains released closer together, collides more".to_string()
    } else {
        format!("no collision of two equal grains to film ({rows} rows, {unequal} of unequal masses); run a scene with `[collision] model = \"paper\"` and one grain size")
    }
}

/// One row of a run's `collisions.csv` (the columns [`from_run`] uses).
#[derive(Debug, Clone, Copy, serde::Deserialize)]
struct RunCollision {
    a: usize,
    b: usize,
    m_a: f64,
    m_b: f64,
    ua_before: f64,
    wa_before: f64,
    ub_before: f64,
    wb_before: f64,
    ua_after: f64,
    wa_after: f64,
    ub_after: f64,
    wb_after: f64,
    phi: f64,
}

/// Films the grain–grain collisions of a simulated run (`saltation run --out DIR` of a scene
/// with a collision model): for every collision of two equal grains in `DIR/collisions.csv`,
/// the velocities before and after contact are moved to frames `dt/2` before and after it by
/// the submerged weight (the convention of [`crate::analysis::calibration`]), each vector is
/// scaled by `1 + noise·N(0, 1)`, and the positions put B at one diameter from A along the
/// recorded normal. Diameter and densities come from `DIR/summary.json` (its scene, validated
/// again): each pair's own, a listed grain's own size and density included (until 17 Dec the
/// scene's `grains` for every pair, found by a new user's trial; a pair of equal masses but
/// different sizes is not filmed). Returns the measurements and the number of collisions of
/// unequal grains left out.
pub fn from_run(
    dir: &std::path::Path,
    film: &Film,
) -> Result<(Vec<Measurement>, usize), FromRunError> {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let read = |name: &str| {
        let p = dir.join(name);
        std::fs::read_to_string(&p).map_err(|e| FromRunError::Read {
            path: p.display().to_string(),
            reason: e.to_string(),
        })
    };
    let summary_path = dir.join("summary.json").display().to_string();
    let summary: serde_json::Value =
        serde_json::from_str(&read("summary.json")?).map_err(|e| FromRunError::Read {
            path: summary_path.clone(),
            reason: e.to_string(),
        })?;
    // The run's scene, as it echoed it: each grain's own size and density.
    let scene = summary
        .get("scene")
        .cloned()
        .ok_or_else(|| "no scene".to_string())
        .and_then(|v| {
            serde_json::from_value::<crate::scene::SceneFile>(v).map_err(|e| e.to_string())
        })
        .and_then(|f| f.validate().map_err(|e| e.to_string()))
        .map_err(|reason| FromRunError::Read {
            path: summary_path.clone(),
            reason: format!("its scene does not validate again: {reason}"),
        })?;
    let rho_f = scene.fluid.density;
    let csv_path = dir.join("collisions.csv").display().to_string();
    if scene.collision.is_none() || scene.count < 2 {
        // A run without grain–grain collisions writes no collisions.csv (trial 13: the
        // message named the missing file, not the reason).
        return Err(FromRunError::Read {
            path: summary_path,
            reason: if scene.collision.is_none() {
                "the run's scene has no collision model: it wrote no collisions.csv to film; run a scene with `[collision] model = \"paper\"`, more than one grain and one grain size".to_string()
            } else {
                // A single grain with a collision model writes a collisions.csv of its header
                // only (trial 17: the message said it wrote none).
                "the run's scene has a single grain: it has no grain–grain collision to film; run a scene with more than one grain of one size".to_string()
            },
        });
    }
    let text = read("collisions.csv")?;
    let mut rdr = csv::Reader::from_reader(text.as_bytes());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(film.seed);
    let (mut out, mut rows, mut unequal) = (Vec::new(), 0usize, 0usize);
    for (i, rec) in rdr.deserialize::<RunCollision>().enumerate() {
        let c = rec.map_err(|e| FromRunError::Read {
            path: csv_path.clone(),
            reason: format!("row {}: {e}", i + 1),
        })?;
        rows += 1;
        if c.a >= scene.count || c.b >= scene.count {
            return Err(FromRunError::Read {
                path: csv_path.clone(),
                reason: format!(
                    "row {}: grain {} or {} is not one of the scene's {} grains",
                    i + 1,
                    c.a,
                    c.b,
                    scene.count
                ),
            });
        }
        let (ga, gb) = (scene.grain_of(c.a), scene.grain_of(c.b));
        if ga != gb || (c.m_a - c.m_b).abs() > 1e-9 * c.m_a.abs().max(c.m_b.abs()) {
            unequal += 1;
            continue;
        }
        let (d, rho_s) = (ga.diameter, ga.density);
        let half = (1.0 - rho_f / rho_s) * film.gravity * film.dt / 2.0;
        let mut factor = || {
            let e: f64 = StandardNormal.sample(&mut rng);
            1.0 + film.noise * e
        };
        let (fa, fb, fc, fd) = (factor(), factor(), factor(), factor());
        out.push(Measurement {
            id: i as u64,
            dt: film.dt,
            m: None,
            d,
            rho_s,
            rho_f,
            xa: 0.0,
            za: 0.0,
            xb: d * c.phi.cos(),
            zb: d * c.phi.sin(),
            uai: fa * c.ua_before,
            wai: fa * (c.wa_before + half),
            ubi: fb * c.ub_before,
            wbi: fb * (c.wb_before + half),
            uaf: fc * c.ua_after,
            waf: fc * (c.wa_after - half),
            ubf: fd * c.ub_after,
            wbf: fd * (c.wb_after - half),
        });
    }
    if out.is_empty() {
        return Err(FromRunError::NoCollisions {
            path: csv_path,
            rows,
            unequal,
        });
    }
    Ok((out, unequal))
}
