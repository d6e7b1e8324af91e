//! The flight of one grain between contacts: the equations of motion with the force terms a
//! scene selected. State `y = [x, z, u, w]` (m, m, m/s, m/s): `x` streamwise along the bed,
//! `z` height of the grain centre above the theoretical bed level (the log law's origin).
//!
//! ```text
//! m_eff du/dt = F_D,x + W sin α
//! m_eff dw/dt = F_D,z + F_L − W cos α
//! m_eff = (ρs + C_m ρ) V,  W = (ρs − ρ) V g,  tan α = S0
//! F_D = ½ ρ A (C_D|v_r|) (u_r, w_r),  (u_r, w_r) = (u_f(z) − u, −w)
//! ```
//! Lift as selected ([`LiftModel`]). With `C_L = 0.2`, `C_m = 0.5`, Clift–Gauvin drag and the
//! rough log law this is exactly the reference model "ref-2002" (tested).

use super::flow::LogLaw;
use super::forces::{DragLaw, LiftModel};
use super::{Fluid, Grain};

/// The force terms of a flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceSet {
    /// Drag law (default Clift–Gauvin).
    pub drag: DragLaw,
    /// Lift (default Wiberg–Smith, C_L = 0.2).
    pub lift: LiftModel,
    /// Added-mass coefficient C_m (default 0.5, a sphere; 0 switches added mass off).
    pub added_mass_coefficient: f64,
}

impl Default for ForceSet {
    fn default() -> Self {
        Self {
            drag: DragLaw::CliftGauvin,
            lift: LiftModel::WibergSmith {
                coefficient: super::forces::DEFAULT_LIFT_COEFFICIENT,
            },
            added_mass_coefficient: super::forces::DEFAULT_ADDED_MASS_COEFFICIENT,
        }
    }
}

/// The flight model of one grain, with its constants derived once.
#[derive(Debug, Clone, PartialEq)]
pub struct Flight {
    /// The grain.
    pub grain: Grain,
    /// The fluid.
    pub fluid: Fluid,
    /// The flow.
    pub flow: LogLaw,
    /// The force terms.
    pub forces: ForceSet,
    /// Bed slope S0.
    pub slope: f64,
    half_d: f64,
    drag_k: f64,
    lift_k: f64,
    inv_meff: f64,
    w_sin: f64,
    w_cos: f64,
    /// Submerged gravity along the bed normal, `W cos α / m_eff` (m/s²).
    pub effective_gravity: f64,
}

impl Flight {
    /// Derives the constants.
    pub fn new(grain: Grain, fluid: Fluid, flow: LogLaw, forces: ForceSet, slope: f64) -> Self {
        let volume = grain.volume();
        let area = grain.area();
        let m_eff = (grain.density + forces.added_mass_coefficient * fluid.density) * volume;
        let weight = (grain.density - fluid.density) * volume * fluid.gravity;
        let norm = (1.0 + slope * slope).sqrt();
        let lift_k = match forces.lift {
            LiftModel::None => 0.0,
            LiftModel::WibergSmith { coefficient } => 0.5 * fluid.density * coefficient * area,
            LiftModel::Saffman { alpha } => {
                alpha * fluid.density * fluid.kinematic_viscosity.sqrt() * grain.diameter.powi(2)
            }
        };
        Self {
            grain,
            fluid,
            flow,
            forces,
            slope,
            half_d: 0.5 * grain.diameter,
            drag_k: 0.5 * fluid.density * area,
            lift_k,
            inv_meff: 1.0 / m_eff,
            w_sin: weight * slope / norm,
            w_cos: weight / norm,
            effective_gravity: weight / norm / m_eff,
        }
    }

    /// Acceleration `(du/dt, dw/dt)` at height `z` with velocity `(u, w)`.
    #[inline]
    pub fn acceleration(&self, z: f64, u: f64, w: f64) -> (f64, f64) {
        let uf = self.flow.velocity(z);
        let ur = uf - u;
        let wr = -w;
        // Not `hypot`: its overflow guard is expensive and velocities are far from 1e154 m/s.
        let speed = (ur * ur + wr * wr).sqrt();
        let k = self.drag_k
            * self.forces.drag.cd_times_speed(
                speed,
                self.grain.diameter,
                self.fluid.kinematic_viscosity,
            );
        let lift = match self.forces.lift {
            LiftModel::None => 0.0,
            LiftModel::WibergSmith { .. } => {
                let u_top = self.flow.velocity(z + self.half_d) - u;
                let u_bot = self.flow.velocity(z - self.half_d) - u;
                self.lift_k * (u_top * u_top - u_bot * u_bot)
            }
            LiftModel::Saffman { .. } => self.lift_k * ur * self.flow.gradient(z).sqrt(),
        };
        (
            (k * ur + self.w_sin) * self.inv_meff,
            (k * wr + lift - self.w_cos) * self.inv_meff,
        )
    }

    /// `dy/dt` for `y = [x, z, u, w]`.
    #[inline]
    pub fn rhs(&self, y: &[f64], dydt: &mut [f64]) {
        let (du, dw) = self.acceleration(y[1], y[2], y[3]);
        dydt[0] = y[2];
        dydt[1] = y[3];
        dydt[2] = du;
        dydt[3] = dw;
    }
}
