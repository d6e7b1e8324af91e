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

    /// The Jacobian `∂f/∂y` of [`Flight::rhs`] at `y = [x, z, u, w]` (length 4) into `jac`
    /// (length 16, row-major: `jac[4i + j] = ∂f_i/∂y_j`), term by term as the right-hand side:
    /// drag through `C_D·|v_r|` and its derivative in `|v_r|` (the chain rule through `Re`),
    /// the lift model, and the log law's gradient `du_f/dz`. `f` does not depend on `x`, and
    /// `(dx/dt, dz/dt) = (u, w)`.
    ///
    /// Where the right-hand side has kinks the Jacobian is one-sided, as
    /// [`LogLaw::gradient`]: at the log law's floor (`z = z0` for drag and Saffman lift,
    /// `z − D/2 = z0` for the bottom velocity of Wiberg–Smith lift) it is the side below
    /// (`du_f/dz = 0`), at the free surface (`z = H`, or `z + D/2 = H` for the top velocity)
    /// the side above (`du_f/dz = 0`); Schiller–Naumann at `Re = 1000` takes the branch
    /// the right-hand side takes (`C_D = 0.44` at and above). At zero relative speed, where
    /// `d(C_D|v_r|)/d|v_r|` is infinite for the viscous laws, the drag's speed derivative is
    /// dropped (the Jacobian of linear Stokes drag).
    pub fn jacobian(&self, y: &[f64], jac: &mut [f64]) {
        let (z, u, w) = (y[1], y[2], y[3]);
        let uf = self.flow.velocity(z);
        let gz = self.flow.gradient(z);
        let ur = uf - u;
        let wr = -w;
        let speed = (ur * ur + wr * wr).sqrt();
        let (g, dg) = cd_times_speed_and_derivative(
            self.forces.drag,
            speed,
            self.grain.diameter,
            self.fluid.kinematic_viscosity,
        );
        // ∂(G ur, G wr)/∂(ur, wr), with G = C_D|v_r| and ∂|v_r|/∂(ur, wr) = (ur, wr)/|v_r|.
        let (mut a_uu, mut a_uw, mut a_wu, mut a_ww) = (g, 0.0, 0.0, g);
        if speed > 0.0 {
            let q = dg / speed;
            a_uu += q * ur * ur;
            a_uw = q * ur * wr;
            a_wu = a_uw;
            a_ww += q * wr * wr;
        }
        let k = self.drag_k * self.inv_meff;
        // ∂ur/∂z = du_f/dz, ∂ur/∂u = −1, ∂wr/∂w = −1.
        let (mut l_z, mut l_u) = (0.0, 0.0);
        match self.forces.lift {
            LiftModel::None => {}
            LiftModel::WibergSmith { .. } => {
                let u_top = self.flow.velocity(z + self.half_d) - u;
                let u_bot = self.flow.velocity(z - self.half_d) - u;
                l_z = 2.0
                    * self.lift_k
                    * (u_top * self.flow.gradient(z + self.half_d)
                        - u_bot * self.flow.gradient(z - self.half_d));
                l_u = 2.0 * self.lift_k * (u_bot - u_top);
            }
            LiftModel::Saffman { .. } => {
                // d√(g)/dz = −√g/(2z) where g = (u*/κ)/z, 0 where g = 0.
                let sg = gz.sqrt();
                let dsg = if gz > 0.0 { -0.5 * sg / z } else { 0.0 };
                l_z = self.lift_k * (gz * sg + ur * dsg);
                l_u = -self.lift_k * sg;
            }
        }
        jac[..16].fill(0.0);
        jac[2] = 1.0;
        jac[7] = 1.0;
        jac[9] = k * a_uu * gz;
        jac[10] = -k * a_uu;
        jac[11] = -k * a_uw;
        jac[13] = k * a_wu * gz + l_z * self.inv_meff;
        jac[14] = -k * a_wu + l_u * self.inv_meff;
        jac[15] = -k * a_ww;
    }
}

/// `C_D·|v_r|` and its derivative in `|v_r|`, branch for branch as
/// [`DragLaw::cd_times_speed`] (same expressions, so the value is bit-identical).
/// The viscous term's derivative is `visc·0.15·0.687·Re^0.687/|v_r|` (infinite at rest: the
/// caller drops it there); Clift–Gauvin's Newton term `0.42|v_r|q`, `q = Re^1.16/(Re^1.16 +
/// 42500)`, has the derivative `0.42 q (1 + 1.16·42500/(Re^1.16 + 42500))`.
fn cd_times_speed_and_derivative(drag: DragLaw, speed: f64, d: f64, nu: f64) -> (f64, f64) {
    let re = speed * d / nu;
    let visc = 24.0 * nu / d;
    match drag {
        DragLaw::CliftGauvin => {
            if re > 0.0 {
                let ln_re = re.ln();
                let re687 = (0.687 * ln_re).exp();
                let re116 = (1.16 * ln_re).exp();
                let den = re116 + 42500.0;
                let q = re116 / den;
                (
                    visc * (1.0 + 0.15 * re687) + 0.42 * speed * re116 / den,
                    visc * 0.15 * 0.687 * re687 / speed + 0.42 * q * (1.0 + 1.16 * 42500.0 / den),
                )
            } else {
                (visc, 0.0)
            }
        }
        DragLaw::SchillerNaumann => {
            if re < 1000.0 {
                let re687 = re.powf(0.687);
                let dg = if speed > 0.0 {
                    visc * 0.15 * 0.687 * re687 / speed
                } else {
                    0.0
                };
                (visc * (1.0 + 0.15 * re687), dg)
            } else {
                (0.44 * speed, 0.44)
            }
        }
        DragLaw::Constant(cd) => (cd * speed, cd),
    }
}
