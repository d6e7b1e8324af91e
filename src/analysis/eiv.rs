//! Errors in variables for the β law (issue 16): the measurement noise estimated from the
//! adjustment factors, and a fit of `(μ_ln, σ_ln)` corrected for it by indirect inference
//! through the same pipeline ([`super::calibration`]).
//!
//! **Noise model.** Each measured velocity vector is the true one times `1 + s·e`, `e ~ N(0, 1)`
//! independent per vector (four per collision), the model the adjustment factors `(1 + k)` of
//! Eq. 4 are built for and the one `synth-collisions` draws from.
//!
//! **Noise estimate.** The exact factors `k*_j = 1/(1 + s e_j) − 1 ≈ −s e_j` satisfy Eqs. 7–8,
//! `M k* = r`; the minimum-norm solution is `k = M⁺ r = P k*` with `P` the orthogonal projector
//! on the 2-dimensional row space of `M`. To first order in `s`, and with `e` independent of
//! `M`, `E |k|² = s² tr P = 2 s²`. So `ŝ = √(Σ_i |k_i|² / (2 n))` over the `n` kept collisions
//! (error `O(s³)`: `E k*² = s² + 3 s⁴ + …`). Measured by simulation in `tests/calibration.rs`.
//!
//! **Corrected fit (indirect inference).** The naive fit of noisy data estimates a *binding
//! function* `b(θ)` of the true `θ = (μ_ln, σ_ln)`, not `θ`. `b` is computed by simulation,
//! conditional on the data's own design: for every kept collision its adjusted velocities
//! before contact and its measured normal are kept; β is drawn as `exp(μ + σ z)`, the
//! velocities after follow from the paper's normal exchange (equal grains, tangential parts
//! unchanged), the frames are moved `∓dt/2` with the submerged weight, every vector gets the
//! noise `1 + ŝ e`, and the result goes through the naive pipeline (minimum-norm `k`, the
//! `|k|` threshold, Eq. 3, the censored lognormal fit). `b(θ)` is the mean of the naive fits
//! over `R` replicates; the corrected estimate solves `b(θ) = θ_naive` (Newton with a
//! finite-difference Jacobian, then Broyden updates). The draws `z` and `e` are fixed
//! (common random numbers from a seeded ChaCha8 stream), so `b` is a deterministic, nearly
//! smooth function of θ. Each replicate's `z` is standardised to mean 0 and standard deviation
//! 1 (divisor n): without noise, the naive fit of a replicate is then exactly θ, so `b` is the
//! identity and the corrected fit equals the naive one (to roundoff).
//!
//! **Standard errors and intervals.** By the delta method through the inverse binding function,
//! `Cov θ̂ = J⁻¹ Cov θ_naive J⁻ᵀ` with `J = ∂b/∂θ` at the solution; the bootstrap maps each
//! resample's naive fit through the same linearisation, `θ* = θ̂ + J⁻¹ (θ*_naive − θ_naive)`.
//! Neither counts the sampling error of `ŝ` or of the design.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::calibration::{analyse, fit_lognormal_at, Analysed, LogNormalFit, Measurement};

/// The measurement-noise estimate from the adjustment factors.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct NoiseEstimate {
    /// Estimated multiplicative noise `ŝ` (standard deviation of `e` in `1 + ŝ e`).
    pub sigma: f64,
    /// Collisions it is estimated from (the kept ones).
    pub n: usize,
    /// Whether `sigma` was given (`--noise`) rather than estimated.
    pub given: bool,
}

/// `ŝ = √(Σ |k|² / (2 n))` over `kept` (see the module docs); 0 for no collision.
pub fn estimate_noise(kept: &[&Analysed]) -> NoiseEstimate {
    let n = kept.len();
    let ss: f64 = kept.iter().flat_map(|a| a.k).map(|k| k * k).sum::<f64>();
    NoiseEstimate {
        sigma: if n == 0 {
            0.0
        } else {
            (ss / (2.0 * n as f64)).sqrt()
        },
        n,
        given: false,
    }
}

/// Settings of the indirect-inference fit.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct EivOptions {
    /// Simulated replicates of the data per evaluation of the binding function.
    pub replicates: usize,
    /// Seed of the simulation's ChaCha8 stream.
    pub seed: u64,
    /// Largest number of evaluations of the binding function.
    pub max_evaluations: usize,
}

impl Default for EivOptions {
    fn default() -> Self {
        Self {
            replicates: 20,
            seed: 1,
            max_evaluations: 20,
        }
    }
}

/// The corrected fit and what it was computed with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CorrectedFit {
    /// The corrected law (`n_observed`, `n_censored`, `censor_at` are the data's).
    pub fit: LogNormalFit,
    /// `J = ∂b/∂θ` at the solution, rows (μ, σ) of b, columns (μ, σ) of θ.
    pub jacobian: [[f64; 2]; 2],
    /// Evaluations of the binding function used.
    pub evaluations: usize,
    /// `|b(θ̂) − θ_naive|` (max norm) at the end.
    pub residual: f64,
}

/// Why the corrected fit failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EivError {
    /// The simulated data could not be fitted at some θ.
    #[error("the corrected fit failed: the naive fit of simulated data at μ_ln = {mu}, σ_ln = {sigma} (noise {noise}) failed")]
    Simulation {
        /// μ_ln tried.
        mu: f64,
        /// σ_ln tried.
        sigma: f64,
        /// The noise used.
        noise: f64,
    },
    /// The binding function's Jacobian is singular: the naive fit does not respond to θ.
    #[error("the corrected fit failed: the naive fit does not depend on (μ_ln, σ_ln) at noise {noise} (Jacobian determinant {det:e}); the noise is too large for the data")]
    Singular {
        /// The determinant.
        det: f64,
        /// The noise used.
        noise: f64,
    },
}

/// One kept collision's design: adjusted velocities at contact, the normal, the frame data.
#[derive(Debug, Clone, Copy)]
struct Design {
    va: [f64; 2],
    vb: [f64; 2],
    n: [f64; 2],
    half: f64,
    row: Measurement,
}

/// The binding function's simulator with its fixed draws.
struct Binding {
    design: Vec<Design>,
    /// `z[r][i]`, standardised per replicate.
    z: Vec<Vec<f64>>,
    /// `e[r][i]`: the four noise draws.
    e: Vec<Vec<[f64; 4]>>,
    noise: f64,
    threshold: f64,
    gravity: f64,
    /// The data's censoring point (ln β) when the data have censored estimates.
    ln_censor: Option<f64>,
    buf: Vec<f64>,
}

impl Binding {
    fn new(
        rows: &[Measurement],
        kept: &[&Analysed],
        ln_censor: Option<f64>,
        noise: f64,
        threshold: f64,
        gravity: f64,
        opts: &EivOptions,
    ) -> Self {
        let design: Vec<Design> = kept
            .iter()
            .zip(rows)
            .map(|(a, c)| {
                let half = (1.0 - c.rho_f / c.rho_s) * gravity * c.dt / 2.0;
                let k = a.k;
                Design {
                    va: [(1.0 + k[0]) * c.uai, (1.0 + k[0]) * c.wai - half],
                    vb: [(1.0 + k[1]) * c.ubi, (1.0 + k[1]) * c.wbi - half],
                    n: [a.phi.cos(), a.phi.sin()],
                    half,
                    row: *c,
                }
            })
            .collect();
        let n = design.len();
        let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
        let mut z = Vec::with_capacity(opts.replicates);
        let mut e = Vec::with_capacity(opts.replicates);
        for _ in 0..opts.replicates {
            let mut zr: Vec<f64> = (0..n).map(|_| StandardNormal.sample(&mut rng)).collect();
            let m = zr.iter().sum::<f64>() / n as f64;
            let sd = (zr.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n as f64).sqrt();
            for x in zr.iter_mut() {
                *x = (*x - m) / sd;
            }
            z.push(zr);
            e.push(
                (0..n)
                    .map(|_| {
                        let mut d = [0.0; 4];
                        for x in d.iter_mut() {
                            *x = StandardNormal.sample(&mut rng);
                        }
                        d
                    })
                    .collect(),
            );
        }
        Self {
            design,
            z,
            e,
            noise,
            threshold,
            gravity,
            ln_censor,
            buf: Vec::with_capacity(n),
        }
    }

    /// `b(θ)`: the mean naive fit over the replicates; `None` if one fails.
    fn eval(&mut self, mu: f64, sigma: f64) -> Option<[f64; 2]> {
        let mut acc = [0.0; 2];
        for r in 0..self.z.len() {
            self.buf.clear();
            for (i, d) in self.design.iter().enumerate() {
                let beta = (mu + sigma * self.z[r][i]).exp();
                let m = simulate(d, beta, self.noise, &self.e[r][i]);
                let a = analyse(&m, self.threshold, self.gravity);
                if a.kept {
                    self.buf.push(a.beta);
                }
            }
            if self.buf.len() < 5 || self.buf.iter().any(|b| !b.is_finite()) {
                return None;
            }
            let f = fit_lognormal_at(&self.buf, self.ln_censor)?;
            acc[0] += f.mu_ln;
            acc[1] += f.sigma_ln;
        }
        let r = self.z.len() as f64;
        Some([acc[0] / r, acc[1] / r])
    }
}

/// The predictive distribution of measured β under the law `theta`: the β of the data's
/// design simulated, filmed with the noise and analysed as in the binding function (all
/// replicates pooled; the kept collisions only). `rows` and `kept` as in [`corrected_fit`].
pub fn predictive(
    rows: &[Measurement],
    kept: &[&Analysed],
    theta: [f64; 2],
    noise: f64,
    threshold: f64,
    gravity: f64,
    opts: &EivOptions,
) -> Vec<f64> {
    let b = Binding::new(rows, kept, None, noise, threshold, gravity, opts);
    let mut out = Vec::with_capacity(b.z.len() * b.design.len());
    for r in 0..b.z.len() {
        for (i, d) in b.design.iter().enumerate() {
            let m = simulate(
                d,
                (theta[0] + theta[1] * b.z[r][i]).exp(),
                noise,
                &b.e[r][i],
            );
            let a = analyse(&m, threshold, gravity);
            if a.kept {
                out.push(a.beta);
            }
        }
    }
    out
}

/// The filmed measurement of a design collision with coefficient `beta` and noise draws `e`.
fn simulate(d: &Design, beta: f64, noise: f64, e: &[f64; 4]) -> Measurement {
    let rel = (d.va[0] - d.vb[0]) * d.n[0] + (d.va[1] - d.vb[1]) * d.n[1];
    let da = -(1.0 + beta) * 0.5 * rel;
    let a2 = [d.va[0] + da * d.n[0], d.va[1] + da * d.n[1]];
    let b2 = [d.vb[0] - da * d.n[0], d.vb[1] - da * d.n[1]];
    let f = |j: usize| 1.0 + noise * e[j];
    let (fa, fb, fc, fd) = (f(0), f(1), f(2), f(3));
    Measurement {
        xa: 0.0,
        za: 0.0,
        xb: d.row.d * d.n[0],
        zb: d.row.d * d.n[1],
        uai: fa * d.va[0],
        wai: fa * (d.va[1] + d.half),
        ubi: fb * d.vb[0],
        wbi: fb * (d.vb[1] + d.half),
        uaf: fc * a2[0],
        waf: fc * (a2[1] - d.half),
        ubf: fd * b2[0],
        wbf: fd * (b2[1] - d.half),
        ..d.row
    }
}

fn solve2(j: &[[f64; 2]; 2], r: [f64; 2]) -> Option<[f64; 2]> {
    let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
    if !(det.abs() > 1e-12) || !det.is_finite() {
        return None;
    }
    Some([
        (j[1][1] * r[0] - j[0][1] * r[1]) / det,
        (-j[1][0] * r[0] + j[0][0] * r[1]) / det,
    ])
}

/// The corrected fit of β: solves `b(θ) = θ_naive` (module docs). `rows` and `kept` are the
/// kept collisions' measurements and analyses, in the same order; `naive` their naive fit.
pub fn corrected_fit(
    rows: &[Measurement],
    kept: &[&Analysed],
    naive: &LogNormalFit,
    noise: f64,
    threshold: f64,
    gravity: f64,
    opts: &EivOptions,
) -> Result<CorrectedFit, EivError> {
    let ln_censor = (naive.n_censored > 0).then(|| {
        kept.iter()
            .filter(|a| a.beta > 0.0)
            .map(|a| a.beta.ln())
            .fold(f64::INFINITY, f64::min)
    });
    let mut b = Binding::new(rows, kept, ln_censor, noise, threshold, gravity, opts);
    let target = [naive.mu_ln, naive.sigma_ln];
    let fail = |t: [f64; 2]| EivError::Simulation {
        mu: t[0],
        sigma: t[1],
        noise,
    };
    let evals = std::cell::Cell::new(0usize);
    let eval = |b: &mut Binding, t: [f64; 2]| {
        evals.set(evals.get() + 1);
        b.eval(t[0], t[1]).ok_or_else(|| fail(t))
    };
    let res = |bt: [f64; 2]| [bt[0] - target[0], bt[1] - target[1]];
    let norm = |r: [f64; 2]| r[0].abs().max(r[1].abs());
    // θ₀ = θ_naive, then one bias-correction step, σ kept at half the naive one or more (the
    // step can overshoot below 0). Until 18 Dec σ was kept at 0.05 or more, and at 1e-3 or more
    // in the Newton steps below: a naive σ under 0.05 was then never its own corrected fit
    // without noise, and one under 1e-3 never reached (trial 15: naive 8.5e-4 gave 0.0015625,
    // 0.05 halved five times before the evaluations ran out).
    let b0 = eval(&mut b, target)?;
    let mut theta = [
        2.0 * target[0] - b0[0],
        (2.0 * target[1] - b0[1]).max(0.5 * target[1]),
    ];
    let mut bt = eval(&mut b, theta)?;
    let tol = 1e-9 * (1.0 + naive.se_mu.max(naive.se_sigma));
    // The Jacobian by forward differences (common random numbers make b nearly smooth).
    let h = [0.1 * naive.se_mu.max(0.01), 0.1 * naive.se_sigma.max(0.01)];
    let jacobian = |b: &mut Binding, theta: [f64; 2], bt: [f64; 2]| -> Result<_, EivError> {
        let bm = eval(b, [theta[0] + h[0], theta[1]])?;
        let bs = eval(b, [theta[0], theta[1] + h[1]])?;
        Ok([
            [(bm[0] - bt[0]) / h[0], (bs[0] - bt[0]) / h[1]],
            [(bm[1] - bt[1]) / h[0], (bs[1] - bt[1]) / h[1]],
        ])
    };
    if norm(res(bt)) <= tol {
        // Without noise b is the identity: θ̂ = θ_naive, J = I.
        return Ok(finish(
            naive,
            theta,
            [[1.0, 0.0], [0.0, 1.0]],
            evals.get(),
            norm(res(bt)),
        ));
    }
    let mut jac = jacobian(&mut b, theta, bt)?;
    let (mut best, mut best_r, mut best_b) = (theta, norm(res(bt)), bt);
    // Newton steps, J re-estimated at each new point.
    // Beyond a thousandth of a standard error the simulation's own error dominates.
    let stop = 1e-3 * naive.se_mu.min(naive.se_sigma);
    while best_r > stop && evals.get() + 3 <= opts.max_evaluations.max(6) {
        let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
        let step = solve2(&jac, res(bt)).ok_or(EivError::Singular { det, noise })?;
        let mut next = [theta[0] - step[0], theta[1] - step[1]];
        next[1] = next[1].max(0.5 * theta[1]);
        let bn = eval(&mut b, next)?;
        theta = next;
        bt = bn;
        if norm(res(bt)) < best_r {
            (best, best_r, best_b) = (theta, norm(res(bt)), bt);
        }
        if best_r > stop {
            jac = jacobian(&mut b, theta, bt)?;
        }
    }
    if best != theta {
        jac = jacobian(&mut b, best, best_b)?;
    }
    let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
    if !(det.abs() > 1e-12) {
        return Err(EivError::Singular { det, noise });
    }
    Ok(finish(naive, best, jac, evals.get(), best_r))
}

/// The corrected fit at `theta` with its delta-method covariance.
fn finish(
    naive: &LogNormalFit,
    theta: [f64; 2],
    jac: [[f64; 2]; 2],
    evaluations: usize,
    residual: f64,
) -> CorrectedFit {
    let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
    // Cov θ̂ = J⁻¹ C J⁻ᵀ with C the naive covariance in (μ, σ).
    let inv = [
        [jac[1][1] / det, -jac[0][1] / det],
        [-jac[1][0] / det, jac[0][0] / det],
    ];
    let c = [
        [naive.se_mu * naive.se_mu, naive.cov_mu_sigma],
        [naive.cov_mu_sigma, naive.se_sigma * naive.se_sigma],
    ];
    let mut cov = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            for k in 0..2 {
                for l in 0..2 {
                    cov[i][j] += inv[i][k] * c[k][l] * inv[j][l];
                }
            }
        }
    }
    CorrectedFit {
        fit: LogNormalFit {
            mu_ln: theta[0],
            sigma_ln: theta[1],
            se_mu: cov[0][0].max(0.0).sqrt(),
            se_sigma: cov[1][1].max(0.0).sqrt(),
            cov_mu_sigma: cov[0][1],
            ..*naive
        },
        jacobian: jac,
        evaluations,
        residual,
    }
}

impl CorrectedFit {
    /// Maps a naive fit (e.g. of a bootstrap resample) to the corrected scale by the
    /// linearised inverse binding function: `θ̂ + J⁻¹ (θ*_naive − θ_naive)`, σ clamped at 0.
    pub fn map(&self, naive: &LogNormalFit, resample: [f64; 2]) -> [f64; 2] {
        let d = [resample[0] - naive.mu_ln, resample[1] - naive.sigma_ln];
        let s = solve2(&self.jacobian, d).unwrap_or([f64::NAN; 2]);
        // σ ≥ 0: the linearisation can step past it for small samples.
        [self.fit.mu_ln + s[0], (self.fit.sigma_ln + s[1]).max(0.0)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn design() -> Design {
        let row = Measurement {
            id: 1,
            dt: 0.02,
            m: None,
            d: 0.006,
            rho_s: 2000.0,
            rho_f: 1000.0,
            xa: 0.0,
            za: 0.0,
            xb: 0.006,
            zb: 0.0,
            uai: 0.0,
            wai: 0.0,
            ubi: 0.0,
            wbi: 0.0,
            uaf: 0.0,
            waf: 0.0,
            ubf: 0.0,
            wbf: 0.0,
        };
        Design {
            va: [1.0, 0.1],
            vb: [0.2, -0.1],
            n: [0.6, 0.8],
            half: 0.05,
            row,
        }
    }

    /// A simulated film without noise analyses back to its β with k = 0, at any β.
    #[test]
    fn a_noise_free_simulated_film_gives_back_its_beta() {
        for beta in [1e-3, 0.3, 1.0, 7.0] {
            let m = simulate(&design(), beta, 0.0, &[0.3, -1.0, 2.0, 0.5]);
            let a = analyse(&m, 0.5, 10.0);
            assert!(a.k.iter().all(|k| k.abs() < 1e-13), "{:?}", a.k);
            assert!(
                ((a.beta - beta) / beta).abs() < 1e-10,
                "{} vs {beta}",
                a.beta
            );
            assert!((a.phi - 0.8f64.atan2(0.6)).abs() < 1e-14);
        }
    }

    /// The exact factors of one film with noise: `k* = 1/(1 + s e) − 1` solve Eqs. 7–8; the
    /// minimum-norm `k` is their projection, so `|k| ≤ |k*|`.
    #[test]
    fn the_minimum_norm_k_is_a_projection_of_the_exact_factors() {
        let (s, e) = (0.01, [0.3, -1.0, 2.0, 0.5]);
        let m = simulate(&design(), 0.4, s, &e);
        let a = analyse(&m, 0.5, 10.0);
        let exact: f64 = e.iter().map(|x| (1.0 / (1.0 + s * x) - 1.0).powi(2)).sum();
        let got: f64 = a.k.iter().map(|k| k * k).sum();
        assert!(got <= exact * (1.0 + 1e-12), "{got} vs {exact}");
        assert!(got > 0.0);
        let est = estimate_noise(&[&a]);
        assert_eq!(est.n, 1);
        assert!((est.sigma - (got / 2.0).sqrt()).abs() < 1e-15);
    }
}
