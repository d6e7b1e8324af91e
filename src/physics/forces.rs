//! Force laws on a grain. Each is a separate term a scene switches on; a term switched off is
//! a match arm that returns at once (measured as no cost in the benches).

/// Default lift coefficient C_L of [`LiftModel::WibergSmith`] (0.2, the project's reference
/// model). The one home of the scene's `forces.lift_coefficient` default.
pub const DEFAULT_LIFT_COEFFICIENT: f64 = 0.2;
/// Default coefficient α_L of [`LiftModel::Saffman`] (20, the project's reference model). The one home of
/// the scene's `forces.saffman_alpha` default.
pub const DEFAULT_SAFFMAN_ALPHA: f64 = 20.0;
/// Default added-mass coefficient C_m: 0.5, the potential-flow value of a sphere. The one home
/// of the scene's `forces.added_mass_coefficient` default.
pub const DEFAULT_ADDED_MASS_COEFFICIENT: f64 = 0.5;

/// Drag law: `C_D(Re)`, evaluated as `C_D·|v_r|` so that it stays finite at `Re = 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DragLaw {
    /// Clift & Gauvin (1971): `C_D = 24/Re (1 + 0.15 Re^0.687) + 0.42/(1 + 42500 Re^−1.16)`.
    /// The default (the project's reference model).
    CliftGauvin,
    /// Schiller & Naumann (1933): `C_D = 24/Re (1 + 0.15 Re^0.687)` (Re < 1000), 0.44 above.
    SchillerNaumann,
    /// A constant `C_D` (no viscous limit: zero drag at zero relative velocity).
    Constant(f64),
}

impl DragLaw {
    /// `C_D · |v_r|` (m/s) for relative speed `speed` (m/s), diameter `d` (m), viscosity `nu`.
    #[inline]
    pub fn cd_times_speed(&self, speed: f64, d: f64, nu: f64) -> f64 {
        let re = speed * d / nu;
        let visc = 24.0 * nu / d;
        match *self {
            DragLaw::CliftGauvin => {
                if re > 0.0 {
                    let ln_re = re.ln();
                    let re687 = (0.687 * ln_re).exp();
                    let re116 = (1.16 * ln_re).exp();
                    visc * (1.0 + 0.15 * re687) + 0.42 * speed * re116 / (re116 + 42500.0)
                } else {
                    visc
                }
            }
            DragLaw::SchillerNaumann => {
                if re < 1000.0 {
                    visc * (1.0 + 0.15 * re.powf(0.687))
                } else {
                    0.44 * speed
                }
            }
            DragLaw::Constant(cd) => cd * speed,
        }
    }

    /// `C_D(Re)` itself (for reports and the settling-velocity balance).
    pub fn coefficient(&self, re: f64) -> f64 {
        // C_D = (C_D |v_r|) / |v_r| with |v_r| = Re ν/D; any (d, ν) pair gives the same ratio.
        if re > 0.0 {
            self.cd_times_speed(re, 1.0, 1.0) / re
        } else {
            f64::INFINITY
        }
    }
}

/// Lift model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LiftModel {
    /// No lift.
    None,
    /// Wiberg & Smith (1985): `F_L = ½ρ C_L A (u_T² − u_B²)`, `u_T`, `u_B` the relative
    /// streamwise velocities at the grain's top and bottom. Default `C_L = 0.2`
    /// ([`DEFAULT_LIFT_COEFFICIENT`]).
    WibergSmith {
        /// Lift coefficient C_L.
        coefficient: f64,
    },
    /// Saffman-type shear lift (van Rijn 1984): `F_L = α_L ρ ν^½ D² u_r |du_f/dz|^½`.
    /// Default `α_L = 20` ([`DEFAULT_SAFFMAN_ALPHA`]).
    Saffman {
        /// Coefficient α_L.
        alpha: f64,
    },
}
