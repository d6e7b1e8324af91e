//! Fluid and grain properties.

/// The carrier fluid (water by default).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Fluid {
    /// Density ρ (kg/m³). Default 1000 (water; the project's model specification). Range > 0.
    pub density: f64,
    /// Kinematic viscosity ν (m²/s). Default 1.0e-6 (water near 20 °C). Range > 0.
    pub kinematic_viscosity: f64,
    /// Gravitational acceleration g (m/s²). Default 9.81. Range > 0.
    pub gravity: f64,
}

impl Default for Fluid {
    /// Water near 20 °C under Earth's gravity: the one home of the scene's `[fluid]` defaults.
    fn default() -> Self {
        Self {
            density: 1000.0,
            kinematic_viscosity: 1.0e-6,
            gravity: 9.81,
        }
    }
}

impl Fluid {
    /// Dynamic viscosity μ = ρν (Pa·s).
    pub fn dynamic_viscosity(&self) -> f64 {
        self.density * self.kinematic_viscosity
    }
}

/// A spherical grain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grain {
    /// Diameter D (m). Default 0.006 (the paper's flume grains, Table 1).
    pub diameter: f64,
    /// Density ρs (kg/m³). Default 1080 (s = 1.08, the paper's Table 1).
    pub density: f64,
}

impl Default for Grain {
    /// The paper's flume grain (Lee, You & Lin 2002, Table 1): D = 6 mm, s = 1.08 in water.
    /// The one home of the scene's `grains.diameter` and `grains.density` defaults.
    fn default() -> Self {
        Self {
            diameter: 0.006,
            density: 1080.0,
        }
    }
}

impl Grain {
    /// Volume V = πD³/6 (m³).
    pub fn volume(&self) -> f64 {
        std::f64::consts::PI * self.diameter.powi(3) / 6.0
    }
    /// Cross-section A = πD²/4 (m²).
    pub fn area(&self) -> f64 {
        std::f64::consts::PI * self.diameter.powi(2) / 4.0
    }
    /// Mass m = ρs V (kg): the mass used in collision momentum balances (paper, Eqs. 1–3).
    pub fn mass(&self) -> f64 {
        self.density * self.volume()
    }
    /// Specific gravity s = ρs/ρ.
    pub fn specific_gravity(&self, fluid: &Fluid) -> f64 {
        self.density / fluid.density
    }
}
