//! Dimensionless numbers of sediment transport (van Rijn 1984) and the settling velocity.

use super::forces::DragLaw;
use super::{Fluid, Grain, PhysicsError};

/// Particle parameter `D* = D [(s − 1) g/ν²]^(1/3)` (van Rijn 1984, Eq. 1).
pub fn d_star(grain: &Grain, fluid: &Fluid) -> f64 {
    let s = grain.specific_gravity(fluid);
    grain.diameter * ((s - 1.0) * fluid.gravity / fluid.kinematic_viscosity.powi(2)).cbrt()
}

/// Shields parameter `θ = u*²/((s − 1) g D)`.
pub fn shields(grain: &Grain, fluid: &Fluid, shear_velocity: f64) -> f64 {
    let s = grain.specific_gravity(fluid);
    shear_velocity.powi(2) / ((s - 1.0) * fluid.gravity * grain.diameter)
}

/// Critical Shields parameter from van Rijn's (1984) fit of the Shields curve:
/// `0.24/D*` (D* ≤ 4), `0.14 D*^−0.64` (≤ 10), `0.04 D*^−0.1` (≤ 20), `0.013 D*^0.29` (≤ 150),
/// `0.055` (> 150).
pub fn critical_shields_van_rijn(d_star: f64) -> f64 {
    if d_star <= 4.0 {
        0.24 / d_star
    } else if d_star <= 10.0 {
        0.14 * d_star.powf(-0.64)
    } else if d_star <= 20.0 {
        0.04 * d_star.powf(-0.1)
    } else if d_star <= 150.0 {
        0.013 * d_star.powf(0.29)
    } else {
        0.055
    }
}

/// Critical shear velocity from a critical Shields parameter: `u*c = √(θc (s − 1) g D)` (m/s).
pub fn critical_shear_velocity(grain: &Grain, fluid: &Fluid, theta_c: f64) -> f64 {
    let s = grain.specific_gravity(fluid);
    (theta_c * (s - 1.0) * fluid.gravity * grain.diameter).sqrt()
}

/// Critical shear velocity by van Rijn's (1984) chain: `D*` ([`d_star`]) → `θc`
/// ([`critical_shields_van_rijn`]) → `u*c = √(θc (s − 1) g D)` ([`critical_shear_velocity`])
/// (m/s). The scene's default `flow.critical_shear_velocity`.
pub fn critical_shear_velocity_van_rijn(grain: &Grain, fluid: &Fluid) -> f64 {
    let theta_c = critical_shields_van_rijn(d_star(grain, fluid));
    critical_shear_velocity(grain, fluid, theta_c)
}

/// Transport-stage parameter `T* = (u*² − u*c²)/u*c²` (van Rijn 1984).
pub fn transport_stage(shear_velocity: f64, critical_shear_velocity: f64) -> f64 {
    (shear_velocity.powi(2) - critical_shear_velocity.powi(2)) / critical_shear_velocity.powi(2)
}

/// Particle (shear) Reynolds number `Re* = u* D/ν`.
pub fn shear_reynolds(grain: &Grain, fluid: &Fluid, shear_velocity: f64) -> f64 {
    shear_velocity * grain.diameter / fluid.kinematic_viscosity
}

/// Terminal settling velocity in still fluid (m/s): the root of the drag balance
/// `½ ρ A C_D(Re) w² = (ρs − ρ) V g`, found by bisection (the drag force grows monotonically
/// with `w` for the drag laws offered). In the Stokes limit it is `(s − 1) g D²/(18ν)`.
pub fn settling_velocity(grain: &Grain, fluid: &Fluid, drag: DragLaw) -> Result<f64, PhysicsError> {
    let weight = (grain.density - fluid.density) * grain.volume() * fluid.gravity;
    if !(weight > 0.0) {
        return Err(PhysicsError::NoSolution {
            what: "settling velocity",
            detail: "the grain is not denser than the fluid".into(),
        });
    }
    let k = 0.5 * fluid.density * grain.area();
    let excess =
        |w: f64| k * drag.cd_times_speed(w, grain.diameter, fluid.kinematic_viscosity) * w - weight;
    let mut hi = 1e-3;
    while excess(hi) < 0.0 {
        hi *= 2.0;
        if hi > 1e6 {
            return Err(PhysicsError::NoSolution {
                what: "settling velocity",
                detail: "no balance below 1e6 m/s".into(),
            });
        }
    }
    let mut lo = 0.0;
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if excess(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-15 * hi {
            break;
        }
    }
    Ok(0.5 * (lo + hi))
}
