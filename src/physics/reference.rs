//! The reference force model "ref-2002" of the canonical problems, written exactly as
//! specified for them (`docs/model.md` §2), as a plain [`System`].
//!
//! State `y = [x, z, u, w]` (m, m, m/s, m/s): `x` streamwise along the bed, `z` height of the
//! grain centre above the theoretical bed level (the origin of the log law).
//!
//! ```text
//! u_f(z) = (u*/κ) ln(z/z0)  for z > z0, else 0                  (rough log law)
//! (u_r, w_r) = (u_f(z) − u, −w),  Re = |v_r| D/ν
//! C_D|v_r| = (24ν/D)(1 + 0.15 Re^0.687) + 0.42 |v_r| / (1 + 42500 Re^−1.16)   (Clift–Gauvin)
//! F_D = ½ ρ A (C_D|v_r|) (u_r, w_r)
//! F_L = ½ ρ C_L A (u_T² − u_B²),  u_T = u_f(z + D/2) − u,  u_B = u_f(z − D/2) − u   (Wiberg–Smith)
//! m_eff du/dt = F_D,x + W sin α
//! m_eff dw/dt = F_D,z + F_L − W cos α,   m_eff = (ρs + C_m ρ) V,  W = (ρs − ρ) V g
//! ```
//! The Clift–Gauvin second term is written `0.42 |v_r| Re^1.16 / (Re^1.16 + 42500)`, which is
//! the same expression and finite (zero) at `Re = 0`.

use crate::integrators::{Direction, FiredEvent, ResetAction, SecondOrder, System};

/// Parameters of the reference model. `Ref2002Params::default()` is the table of the benchmark
/// specification.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ref2002Params {
    /// Gravity g (m/s²). Default 9.81.
    pub g: f64,
    /// Water density ρ (kg/m³). Default 1000.
    pub rho: f64,
    /// Kinematic viscosity ν (m²/s). Default 1.0e-6.
    pub nu: f64,
    /// von Kármán constant κ. Default 0.41.
    pub kappa: f64,
    /// Grain diameter D (m). Default 0.006 (Table 1 of the paper).
    pub diameter: f64,
    /// Specific gravity s = ρs/ρ. Default 1.08 (Table 1, runs C-1..C-3, C-5).
    pub s: f64,
    /// Shear velocity u* (m/s). Default 0.0429 (Table 1, run C-3).
    pub shear_velocity: f64,
    /// Bed slope S0. Default 0.005 (C-3).
    pub slope: f64,
    /// Lift coefficient C_L. Default 0.2.
    pub lift_coefficient: f64,
    /// Added-mass coefficient C_m. Default 0.5.
    pub added_mass_coefficient: f64,
}

impl Default for Ref2002Params {
    fn default() -> Self {
        Self {
            g: 9.81,
            rho: 1000.0,
            nu: 1.0e-6,
            kappa: 0.41,
            diameter: 0.006,
            s: 1.08,
            shear_velocity: 0.0429,
            slope: 0.005,
            lift_coefficient: 0.2,
            added_mass_coefficient: 0.5,
        }
    }
}

/// Guard indices of [`Ref2002`] when its events are on.
pub mod guard {
    /// Bed contact: `z − (Δ + D/2)`, falling (the grain's bottom reaches the crest level).
    pub const BED: usize = 0;
    /// Apex: `w`, falling.
    pub const APEX: usize = 1;
}

/// The "ref-2002" right-hand side, with optional hop events (bed contact stops, apex is
/// observed and its height kept in [`Ref2002::apex_z`]).
#[derive(Debug, Clone)]
pub struct Ref2002 {
    /// The parameters the constants below were derived from.
    pub params: Ref2002Params,
    /// Roughness height k_s = D (m).
    pub ks: f64,
    /// z0 = k_s/30 (m).
    pub z0: f64,
    /// Crest level Δ = 0.2 D (m).
    pub delta: f64,
    with_events: bool,
    /// Largest `z` of an observed apex (m), NaN before the first.
    pub apex_z: f64,
    // Derived constants.
    ustar_over_kappa: f64,
    half_d: f64,
    drag_k: f64,
    lift_k: f64,
    inv_meff: f64,
    w_sin: f64,
    w_cos: f64,
    visc_term: f64,
    re_per_speed: f64,
}

impl Ref2002 {
    /// The model with the given parameters; `hop_events` switches on the bed and apex guards.
    pub fn new(params: Ref2002Params, hop_events: bool) -> Self {
        let p = params;
        let d = p.diameter;
        let volume = std::f64::consts::PI * d.powi(3) / 6.0;
        let area = std::f64::consts::PI * d * d / 4.0;
        let rho_s = p.s * p.rho;
        let m_eff = (rho_s + p.added_mass_coefficient * p.rho) * volume;
        let weight = (rho_s - p.rho) * volume * p.g;
        let norm = (1.0 + p.slope * p.slope).sqrt();
        let ks = d;
        Self {
            params,
            ks,
            z0: ks / 30.0,
            delta: 0.2 * d,
            with_events: hop_events,
            apex_z: f64::NAN,
            ustar_over_kappa: p.shear_velocity / p.kappa,
            half_d: 0.5 * d,
            drag_k: 0.5 * p.rho * area,
            lift_k: 0.5 * p.rho * p.lift_coefficient * area,
            inv_meff: 1.0 / m_eff,
            w_sin: weight * (p.slope / norm),
            w_cos: weight * (1.0 / norm),
            visc_term: 24.0 * p.nu / d,
            re_per_speed: d / p.nu,
        }
    }

    /// Flow velocity `u_f(z)` of the rough log law (m/s), 0 at and below `z0`.
    #[inline]
    pub fn flow_velocity(&self, z: f64) -> f64 {
        if z > self.z0 {
            self.ustar_over_kappa * (z / self.z0).ln()
        } else {
            0.0
        }
    }

    /// Height of the grain centre when its bottom sits on the crest level: `Δ + D/2` (m).
    pub fn takeoff_height(&self) -> f64 {
        self.delta + self.half_d
    }

    /// `C_D |v_r|` of Clift–Gauvin (m/s), finite at `Re = 0`.
    #[inline]
    pub fn cd_times_speed(&self, speed: f64) -> f64 {
        let re = speed * self.re_per_speed;
        if re > 0.0 {
            let ln_re = re.ln();
            let re687 = (0.687 * ln_re).exp();
            let re116 = (1.16 * ln_re).exp();
            self.visc_term * (1.0 + 0.15 * re687) + 0.42 * speed * re116 / (re116 + 42500.0)
        } else {
            self.visc_term
        }
    }

    #[inline]
    fn acceleration(&self, z: f64, u: f64, w: f64) -> (f64, f64) {
        let ur = self.flow_velocity(z) - u;
        let wr = -w;
        // Not `hypot`: its overflow guard costs 17 % of this function and velocities here
        // are far from 1e154 m/s.
        let speed = (ur * ur + wr * wr).sqrt();
        let k = self.drag_k * self.cd_times_speed(speed);
        let u_top = self.flow_velocity(z + self.half_d) - u;
        let u_bot = self.flow_velocity(z - self.half_d) - u;
        let lift = self.lift_k * (u_top * u_top - u_bot * u_bot);
        (
            (k * ur + self.w_sin) * self.inv_meff,
            (k * wr + lift - self.w_cos) * self.inv_meff,
        )
    }
}

impl System for Ref2002 {
    fn dim(&self) -> usize {
        4
    }

    #[inline]
    fn rhs(&self, _t: f64, y: &[f64], dydt: &mut [f64]) {
        let (du, dw) = self.acceleration(y[1], y[2], y[3]);
        dydt[0] = y[2];
        dydt[1] = y[3];
        dydt[2] = du;
        dydt[3] = dw;
    }

    /// Steady flow: the model does not depend on time.
    fn is_autonomous(&self) -> bool {
        true
    }

    fn n_events(&self) -> usize {
        if self.with_events {
            2
        } else {
            0
        }
    }

    fn event_direction(&self, _k: usize) -> Direction {
        Direction::Falling
    }

    fn guards(&self, _t: f64, y: &[f64], g: &mut [f64]) {
        g[guard::BED] = y[1] - self.takeoff_height();
        g[guard::APEX] = y[3];
    }

    fn reset(&mut self, _t: f64, y: &mut [f64], fired: &[FiredEvent]) -> ResetAction {
        if fired.iter().any(|f| f.index == guard::BED) {
            return ResetAction::Stop;
        }
        if !(self.apex_z >= y[1]) {
            self.apex_z = y[1];
        }
        ResetAction::Observe
    }
}

impl SecondOrder for Ref2002 {
    #[inline]
    fn accel(&self, _t: f64, q: &[f64], v: &[f64], a: &mut [f64]) {
        let (du, dw) = self.acceleration(q[1], v[0], v[1]);
        a[0] = du;
        a[1] = dw;
    }
}
