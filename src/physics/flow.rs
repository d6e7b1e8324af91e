//! Flow profiles: the rough log law `u_f(z) = (u*/κ) ln(z/z0)` with its choices of `z0`, a free
//! surface at `H`, and the shear velocity of a flume.

use super::PhysicsError;

/// Default von Kármán constant κ (measured values are 0.40–0.41). The one home
/// of the scene's `flow.kappa` default.
pub const DEFAULT_KAPPA: f64 = 0.41;

/// How the log-law origin `z0` is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Roughness {
    /// Hydraulically rough: `z0 = k_s/30` (Nikuradse; the default).
    Rough,
    /// van Rijn's blend of smooth and rough: `z0 = 0.11 ν/u* + 0.033 k_s` (van Rijn 1984).
    VanRijn,
    /// `z0` such that the depth-averaged log-law velocity equals this mean velocity (m/s).
    FittedToMeanVelocity(f64),
    /// `z0` given directly (m).
    Given(f64),
}

/// A log-law flow profile with an optional free surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogLaw {
    /// Shear velocity u* (m/s).
    pub shear_velocity: f64,
    /// von Kármán constant κ (default 0.41, [`DEFAULT_KAPPA`]).
    pub kappa: f64,
    /// Log-law origin offset z0 (m): `u_f(z0) = 0`.
    pub z0: f64,
    /// Flow depth H (m): above it the velocity is capped at `u_f(H)`. `None`: unbounded.
    pub depth: Option<f64>,
    ustar_over_kappa: f64,
    ln_z0: f64,
    z_cap: f64,
}

impl LogLaw {
    /// The profile with the given `z0`.
    pub fn new(shear_velocity: f64, kappa: f64, z0: f64, depth: Option<f64>) -> Self {
        Self {
            shear_velocity,
            kappa,
            z0,
            depth,
            ustar_over_kappa: shear_velocity / kappa,
            ln_z0: z0.ln(),
            z_cap: depth.unwrap_or(f64::INFINITY),
        }
    }

    /// The profile with `z0` from a [`Roughness`] rule, roughness height `ks` (m) and
    /// kinematic viscosity `nu` (m²/s).
    pub fn with_roughness(
        shear_velocity: f64,
        kappa: f64,
        roughness: Roughness,
        ks: f64,
        nu: f64,
        depth: Option<f64>,
    ) -> Result<Self, PhysicsError> {
        let z0 = match roughness {
            Roughness::Rough => ks / 30.0,
            Roughness::VanRijn => 0.11 * nu / shear_velocity + 0.033 * ks,
            Roughness::Given(z0) => z0,
            Roughness::FittedToMeanVelocity(u_mean) => {
                let h = depth.ok_or(PhysicsError::NeedsDepth {
                    what: "z0 fitted to a mean velocity",
                })?;
                fit_z0(shear_velocity, kappa, h, u_mean)?
            }
        };
        Ok(Self::new(shear_velocity, kappa, z0, depth))
    }

    /// Flow velocity at height `z` (m/s): 0 at and below `z0`, capped at the surface.
    #[inline]
    pub fn velocity(&self, z: f64) -> f64 {
        if z > self.z0 {
            self.ustar_over_kappa * (z.min(self.z_cap).ln() - self.ln_z0)
        } else {
            0.0
        }
    }

    /// Vertical gradient `du_f/dz` (1/s); 0 below `z0` and above the surface.
    #[inline]
    pub fn gradient(&self, z: f64) -> f64 {
        if z > self.z0 && z < self.z_cap {
            self.ustar_over_kappa / z
        } else {
            0.0
        }
    }

    /// Depth-averaged velocity over `[0, H]` (m/s): `(u*/κ)(ln(H/z0) − 1 + z0/H)`.
    pub fn mean_velocity(&self) -> Option<f64> {
        self.depth
            .map(|h| depth_averaged(self.shear_velocity, self.kappa, self.z0, h))
    }
}

fn depth_averaged(ustar: f64, kappa: f64, z0: f64, h: f64) -> f64 {
    ustar / kappa * ((h / z0).ln() - 1.0 + z0 / h)
}

/// Solves `depth_averaged(z0) = u_mean` for `z0 ∈ (0, H/e)` by bisection on `ln z0` (the
/// average decreases monotonically in z0 there).
fn fit_z0(ustar: f64, kappa: f64, h: f64, u_mean: f64) -> Result<f64, PhysicsError> {
    let (mut lo, mut hi) = ((h * 1e-12).ln(), (h / std::f64::consts::E).ln());
    let f = |lnz: f64| depth_averaged(ustar, kappa, lnz.exp(), h) - u_mean;
    if !(f(lo) > 0.0 && f(hi) < 0.0) {
        return Err(PhysicsError::NoSolution {
            what: "z0 fitted to the mean velocity",
            detail: format!(
                "a mean velocity of {u_mean} m/s is not reachable by a log law with u* = {ustar} m/s over H = {h} m"
            ),
        });
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok((0.5 * (lo + hi)).exp())
}

/// Shear velocity of a uniform flow in a rectangular flume, `u* = √(g R_h S0)` with the
/// hydraulic radius `R_h = B H / (B + 2H)` (m/s). Reproduces the u* column of the paper's
/// Table 1 with B = 0.30 m and H = 0.05 m.
pub fn flume_shear_velocity(gravity: f64, width: f64, depth: f64, slope: f64) -> f64 {
    let rh = width * depth / (width + 2.0 * depth);
    (gravity * rh * slope).sqrt()
}
