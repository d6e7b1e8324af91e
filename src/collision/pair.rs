//! Grain–grain collisions: contact (Eq. 11) and the responses (Eqs. 12–14).
//!
//! Contact: `|p_A − p_B| < (D_A + D_B)/2` (Eq. 11, with the mean diameter for unequal grains).
//!
//! **paper** response. The collision normal makes the angle
//! `φ = Φπ + atan2(w_A − w_B, u_A − u_B)` with the x axis (Eq. 12): the direction of the
//! relative velocity turned by `Φπ`. `atan2` replaces the printed `tan⁻¹`, which is defined
//! only up to π, so the normal points from A towards B. `|Φ|π` has the distribution function
//! `F(φ) = sin²φ` on `[0, π/2]` (Eq. 9 normalised), with a random sign. Normal components:
//! ```text
//! v_Af,n = v_Ai,n − (1+β) m_B/(m_A+m_B) (v_Ai,n − v_Bi,n)
//! v_Bf,n = v_Bi,n + (1+β) m_A/(m_A+m_B) (v_Ai,n − v_Bi,n)
//! ```
//! which conserves momentum (Eq. 1) and, for equal masses, is Eq. 14. Tangential components
//! are unchanged (Eq. 2); Eq. 14 as printed repeats `(v_Bi)_t` for both grains, a misprint.
//! β here is the ratio of the relative normal velocities after and before,
//! `β = −(v_Bf,n − v_Af,n)/(v_Bi,n − v_Ai,n)`, which is the paper's Eq. 3 for equal masses (for
//! unequal masses Eq. 3, a ratio of momenta, depends on the frame of reference). It is drawn
//! from LogNormal(μ_ln = −0.354, σ_ln = 1.761) (Eq. 10), optionally capped or constant. For
//! mixed sizes this applies the law measured on equal grains (the paper's Table 1 flume) to
//! unequal ones: an extrapolation (docs/model.md §5.1).
//!
//! **geometric** response: the same normal-component law along the line of centres at contact.

use rand::RngExt;
use rand_distr::{Distribution, LogNormal};

/// The paper's lognormal parameters of β (Eq. 10).
pub const PAPER_MU_LN: f64 = -0.354;
/// The paper's lognormal parameters of β (Eq. 10).
pub const PAPER_SIGMA_LN: f64 = 1.761;

/// How the collision normal is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PairModel {
    /// Eq. 12 with a random Φ (the default).
    Paper,
    /// The line of centres at contact.
    Geometric,
}

/// The law of β.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BetaLaw {
    /// LogNormal(μ_ln, σ_ln), optionally capped at `max`.
    LogNormal {
        /// μ of ln β.
        mu_ln: f64,
        /// σ of ln β.
        sigma_ln: f64,
        /// Upper bound (`f64::INFINITY`: none).
        max: f64,
    },
    /// A constant β.
    Constant(f64),
}

impl Default for BetaLaw {
    fn default() -> Self {
        BetaLaw::LogNormal {
            mu_ln: PAPER_MU_LN,
            sigma_ln: PAPER_SIGMA_LN,
            max: f64::INFINITY,
        }
    }
}

impl BetaLaw {
    /// Draws β.
    pub fn sample<R: rand::Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        match *self {
            BetaLaw::LogNormal {
                mu_ln,
                sigma_ln,
                max,
            } => {
                let d = LogNormal::new(mu_ln, sigma_ln).expect("validated lognormal parameters");
                d.sample(rng).min(max)
            }
            BetaLaw::Constant(b) => b,
        }
    }
}

/// Draws the dimensionless collision angle Φ: `|Φ|π` from `F(φ) = sin²φ` on `[0, π/2]` by
/// inversion (`φ = asin √U`), with a random sign. The default reading of Eq. 9
/// ([`AngleLaw::Sin2Cdf`]).
pub fn sample_phi<R: rand::Rng + ?Sized>(rng: &mut R) -> f64 {
    let u: f64 = rng.random();
    let phi = u.sqrt().asin();
    let sign = if rng.random::<bool>() { 1.0 } else { -1.0 };
    sign * phi / std::f64::consts::PI
}

/// How the collision angle `φ' = Φπ` of Eq. 12 is drawn: the readings of Eq. 9 (docs/model.md
/// §5.4). The paper derives "the distribution function of the collision angles" as
/// `F(φ) = 2 sin²φ / π` (Eq. 9) from a collidable area, with φ measured on 0–90° in its
/// experiment (Fig. 5), and does not say whether F is a distribution function or a density,
/// on which interval, nor how the sign of the angle is chosen.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AngleLaw {
    /// `F(φ) = sin²φ` as the distribution function of `|φ'|` on `[0, π/2]` (density
    /// `sin 2φ`, mean π/4), with a random sign (the default; [`sample_phi`]).
    #[default]
    Sin2Cdf,
    /// Eq. 9 read literally as a density, `p(φ') = (2/π) sin²φ'` on `[0, π]` (mean |φ'| of the
    /// equivalent angle in `[−π/2, π/2]`: π/4 + 1/π ≈ 1.10 rad, more oblique than the default).
    /// Drawn by rejection: φ' uniform on `[0, π]`, kept with probability sin²φ'.
    Sin2Density,
    /// A control: `φ'` uniform on `[−π/2, π/2]`.
    Uniform,
}

impl AngleLaw {
    /// The names a scene uses (`collision.angle`).
    pub const NAMES: [&'static str; 3] = ["sin2_cdf", "sin2_density", "uniform"];

    /// From a scene name.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "sin2_cdf" => Some(Self::Sin2Cdf),
            "sin2_density" => Some(Self::Sin2Density),
            "uniform" => Some(Self::Uniform),
            _ => None,
        }
    }

    /// The scene name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Sin2Cdf => "sin2_cdf",
            Self::Sin2Density => "sin2_density",
            Self::Uniform => "uniform",
        }
    }

    /// Draws Φ (the angle in units of π).
    pub fn sample<R: rand::Rng + ?Sized>(self, rng: &mut R) -> f64 {
        match self {
            Self::Sin2Cdf => sample_phi(rng),
            Self::Sin2Density => loop {
                let phi = std::f64::consts::PI * rng.random::<f64>();
                let s = phi.sin();
                if rng.random::<f64>() < s * s {
                    break phi / std::f64::consts::PI;
                }
            },
            Self::Uniform => rng.random::<f64>() - 0.5,
        }
    }
}

/// The signed gap between two grains (negative = overlap), Eq. 11.
#[inline]
pub fn gap(pa: [f64; 2], pb: [f64; 2], da: f64, db: f64) -> f64 {
    let (dx, dz) = (pb[0] - pa[0], pb[1] - pa[1]);
    (dx * dx + dz * dz).sqrt() - 0.5 * (da + db)
}

/// The normal-component exchange along unit normal `n` (A → B): returns the velocities after.
/// Tangential components are untouched; momentum `m_A v_A + m_B v_B` is conserved.
#[inline]
pub fn exchange(
    va: [f64; 2],
    vb: [f64; 2],
    ma: f64,
    mb: f64,
    n: [f64; 2],
    beta: f64,
) -> ([f64; 2], [f64; 2]) {
    let van = va[0] * n[0] + va[1] * n[1];
    let vbn = vb[0] * n[0] + vb[1] * n[1];
    let rel = van - vbn;
    let m = ma + mb;
    let da = -(1.0 + beta) * mb / m * rel;
    let db = (1.0 + beta) * ma / m * rel;
    (
        [va[0] + da * n[0], va[1] + da * n[1]],
        [vb[0] + db * n[0], vb[1] + db * n[1]],
    )
}

/// The paper's response (Eqs. 12–14) for dimensionless angle `Φ` and coefficient β. Returns
/// the velocities after and the normal's angle φ to the x axis. With no relative velocity the
/// direction is undefined; the x axis is used (and nothing changes: `rel = 0`).
pub fn paper_response(
    va: [f64; 2],
    vb: [f64; 2],
    ma: f64,
    mb: f64,
    big_phi: f64,
    beta: f64,
) -> ([f64; 2], [f64; 2], f64) {
    let phi = big_phi * std::f64::consts::PI + (va[1] - vb[1]).atan2(va[0] - vb[0]); // Eq. 12
    let n = [phi.cos(), phi.sin()];
    let (a, b) = exchange(va, vb, ma, mb, n, beta);
    (a, b, phi)
}

/// The geometric response: normal along the line of centres from A to B. `None` if the pair
/// is not approaching along it (nothing to resolve).
pub fn geometric_response(
    pa: [f64; 2],
    pb: [f64; 2],
    va: [f64; 2],
    vb: [f64; 2],
    ma: f64,
    mb: f64,
    beta: f64,
) -> Option<([f64; 2], [f64; 2], f64)> {
    let (dx, dz) = (pb[0] - pa[0], pb[1] - pa[1]);
    let r = (dx * dx + dz * dz).sqrt();
    if r == 0.0 {
        return None;
    }
    let n = [dx / r, dz / r];
    let approach = (va[0] - vb[0]) * n[0] + (va[1] - vb[1]) * n[1];
    if approach <= 0.0 {
        return None;
    }
    let (a, b) = exchange(va, vb, ma, mb, n, beta);
    Some((a, b, dz.atan2(dx)))
}

/// Kinetic energy `½ m_A |v_A|² + ½ m_B |v_B|²` (J).
pub fn kinetic_energy(va: [f64; 2], vb: [f64; 2], ma: f64, mb: f64) -> f64 {
    0.5 * ma * (va[0] * va[0] + va[1] * va[1]) + 0.5 * mb * (vb[0] * vb[0] + vb[1] * vb[1])
}
