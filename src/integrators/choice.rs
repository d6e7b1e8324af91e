//! The one choice of integration method used everywhere: scenes (`[integrator]`),
//! `bench-problem`, `accuracy` and the benches all name a method with its settings as a
//! [`Method`], and run it through [`Method::visit`], the only place where a method's name
//! becomes its type.
//!
//! Adding a method takes its own file (an [`Integrator`]) plus its registration here: a
//! variant of [`Method`], its name in [`Method::NAMES`] and [`Method::name`], and one arm of
//! [`Method::visit`] (and of [`Method::from_settings`] if its settings differ from the
//! existing groups). Scenes, the CLI and the studies reach it from there.

use serde::Serialize;

use super::{
    Auto, AutoOptions, Dop853, Dop853Options, Dopri5, Dopri5Options, ImplicitSolve, Integrator,
    Rk4, Rodas, RodasOptions, SecondOrder, StormerVerlet, VerletOptions, ATOL_PER_RTOL, DEFAULT_DT,
    DEFAULT_RTOL,
};

/// An integration method with its settings.
///
/// Serialised (in `summary.json`) as `{"method": "dopri5", "rtol": …, "atol": …}` (also
/// `"dop853"`, `"rodas"`, `"auto"`), `{"method": "rk4", "dt": …}` or `{"method": "verlet", "dt": …, "newton": …}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "method", rename_all = "snake_case")]
#[non_exhaustive]
pub enum Method {
    /// Classical fixed-step RK4 ([`Rk4`]) with step `dt` (s).
    Rk4 {
        /// Fixed step (s).
        dt: f64,
    },
    /// Adaptive Dormand–Prince 5(4) ([`Dopri5`]) with scalar tolerances.
    Dopri5 {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance (units of the state: m, m/s).
        atol: f64,
    },
    /// Adaptive Dormand–Prince 8(5,3) ([`Dop853`], Hairer's DOP853) with scalar tolerances
    /// and its 7th-order dense output.
    Dop853 {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance (units of the state: m, m/s).
        atol: f64,
    },
    /// The stiff method: Rosenbrock Rodas4 ([`Rodas`], Hairer's RODAS, order 4(3) with an
    /// order-3 dense output), with the system's Jacobian (analytic for a grain, forward
    /// differences otherwise). Pays off on long flights of tiny grains, where the explicit
    /// methods are held at their stability limit (`examples/stiff_grain.rs`).
    Rodas {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance (units of the state: m, m/s).
        atol: f64,
    },
    /// Automatic switching ([`Auto`]): Dopri5, switching to Rodas when Hairer's stiffness
    /// test flags the problem and back when Rodas' step is well inside Dopri5's stability
    /// region (the rule with its hysteresis: [`AutoOptions`], `docs/model.md` §1).
    Auto {
        /// Relative tolerance (both methods).
        rtol: f64,
        /// Absolute tolerance (units of the state: m, m/s).
        atol: f64,
    },
    /// Störmer–Verlet ([`StormerVerlet`]) with step `dt` (s); `newton`: the implicit velocity
    /// half kick solved by Newton's method instead of fixed-point iteration.
    Verlet {
        /// Fixed step (s).
        dt: f64,
        /// Newton's method for the implicit half kick.
        newton: bool,
    },
}

/// A caller that wants to run "the chosen method" with its concrete type (static dispatch):
/// [`Method::visit`] builds the integrator and hands it to [`MethodVisitor::visit`].
pub trait MethodVisitor<S: SecondOrder> {
    /// What the visit returns.
    type Output;
    /// Runs with the integrator `method` (a fresh, unstarted one).
    fn visit<I: Integrator<S> + Clone + Send>(self, method: I) -> Self::Output;
}

/// Which setting a [`MethodSettingError`] is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Setting {
    /// The method's name.
    Method,
    /// Relative tolerance.
    Rtol,
    /// Absolute tolerance.
    Atol,
    /// Fixed step.
    Dt,
    /// Verlet's implicit solver.
    Implicit,
}

/// A method choice that cannot be built: an unknown name, or a setting the method does not
/// take. Range checks are the caller's (a scene and `bench-problem` have their own ranges,
/// each stated next to its field).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MethodSettingError {
    /// No method of that name.
    #[error("no method `{name}`: must be one of {}", Method::NAMES.join(", "))]
    Unknown {
        /// The name given.
        name: String,
    },
    /// A setting given to a method that does not take it.
    #[error("`{method}` does not take {setting:?}")]
    NotApplicable {
        /// The method.
        method: &'static str,
        /// The setting.
        setting: Setting,
    },
    /// Verlet's implicit solver is neither `fixed_point` nor `newton`.
    #[error("implicit = `{value}`: must be one of fixed_point, newton")]
    UnknownImplicit {
        /// The value given.
        value: String,
    },
}

/// The settings of a method as a user gives them (scene file or command line); `None` takes
/// the default ([`DEFAULT_RTOL`], `atol = rtol ·` [`ATOL_PER_RTOL`], [`DEFAULT_DT`],
/// fixed-point iteration).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MethodSettings<'a> {
    /// Relative tolerance (adaptive methods).
    pub rtol: Option<f64>,
    /// Absolute tolerance (adaptive methods).
    pub atol: Option<f64>,
    /// Fixed step in seconds (fixed-step methods).
    pub dt: Option<f64>,
    /// Verlet's implicit solver: `fixed_point` or `newton`.
    pub implicit: Option<&'a str>,
}

impl Method {
    /// The names of every method, as scenes and the command line spell them.
    pub const NAMES: &'static [&'static str] =
        &["dopri5", "dop853", "rodas", "auto", "rk4", "verlet"];

    /// The name of the method (`"rk4"`, `"dopri5"`, `"verlet"`).
    pub fn name(&self) -> &'static str {
        match self {
            Method::Rk4 { .. } => "rk4",
            Method::Dopri5 { .. } => "dopri5",
            Method::Dop853 { .. } => "dop853",
            Method::Rodas { .. } => "rodas",
            Method::Auto { .. } => "auto",
            Method::Verlet { .. } => "verlet",
        }
    }

    /// Whether the method chooses its own steps (and takes `rtol`/`atol`, not `dt`).
    pub fn is_adaptive(&self) -> bool {
        self.tolerances().is_some()
    }

    /// The fixed step (s) of a fixed-step method.
    pub fn fixed_step(&self) -> Option<f64> {
        match *self {
            Method::Rk4 { dt } | Method::Verlet { dt, .. } => Some(dt),
            Method::Dopri5 { .. }
            | Method::Dop853 { .. }
            | Method::Rodas { .. }
            | Method::Auto { .. } => None,
        }
    }

    /// `(rtol, atol)` of an adaptive method.
    pub fn tolerances(&self) -> Option<(f64, f64)> {
        match *self {
            Method::Dopri5 { rtol, atol }
            | Method::Dop853 { rtol, atol }
            | Method::Rodas { rtol, atol }
            | Method::Auto { rtol, atol } => Some((rtol, atol)),
            _ => None,
        }
    }

    /// Builds the method `name` from the settings given, defaults filled in. Settings are
    /// checked in this order: a setting the method does not take (`implicit` first, then
    /// `dt` for an adaptive method, `rtol`/`atol` for a fixed-step one), then the implicit
    /// solver's name. Values are not range-checked here.
    pub fn from_settings(name: &str, s: MethodSettings<'_>) -> Result<Method, MethodSettingError> {
        let not = |method, setting| MethodSettingError::NotApplicable { method, setting };
        let adaptive = match name {
            "dopri5" => Some("dopri5"),
            "dop853" => Some("dop853"),
            "rodas" => Some("rodas"),
            "auto" => Some("auto"),
            _ => None,
        };
        match name {
            "dopri5" | "dop853" | "rodas" | "auto" | "rk4" if s.implicit.is_some() => {
                Err(not(adaptive.unwrap_or("rk4"), Setting::Implicit))
            }
            "dopri5" | "dop853" | "rodas" | "auto" => {
                let method = adaptive.expect("an adaptive name");
                if s.dt.is_some() {
                    return Err(not(method, Setting::Dt));
                }
                let rtol = s.rtol.unwrap_or(DEFAULT_RTOL);
                let atol = s.atol.unwrap_or(rtol * ATOL_PER_RTOL);
                Ok(match method {
                    "dopri5" => Method::Dopri5 { rtol, atol },
                    "dop853" => Method::Dop853 { rtol, atol },
                    "auto" => Method::Auto { rtol, atol },
                    _ => Method::Rodas { rtol, atol },
                })
            }
            "rk4" | "verlet" => {
                let method = if name == "rk4" { "rk4" } else { "verlet" };
                if s.rtol.is_some() {
                    return Err(not(method, Setting::Rtol));
                }
                if s.atol.is_some() {
                    return Err(not(method, Setting::Atol));
                }
                let dt = s.dt.unwrap_or(DEFAULT_DT);
                if name == "rk4" {
                    return Ok(Method::Rk4 { dt });
                }
                let newton = match s.implicit.unwrap_or("fixed_point") {
                    "fixed_point" => false,
                    "newton" => true,
                    other => {
                        return Err(MethodSettingError::UnknownImplicit {
                            value: other.to_string(),
                        })
                    }
                };
                Ok(Method::Verlet { dt, newton })
            }
            other => Err(MethodSettingError::Unknown {
                name: other.to_string(),
            }),
        }
    }

    /// Builds the integrator and runs `visitor` with it: the one place a method's name becomes
    /// its type.
    pub fn visit<S: SecondOrder, V: MethodVisitor<S>>(&self, visitor: V) -> V::Output {
        self.visit_reading(Reading::EveryStep, visitor)
    }

    /// [`Method::visit`] for a solve whose continuous output is read as `reading` says: with
    /// [`Reading::AtEvents`], DOP853 computes its three dense-output stages only on the steps
    /// across which a guard changes sign ([`Dop853Options::dense_on_crossings`]: the same
    /// steps, events and end states bit for bit, 12 evaluations a step instead of 15 on the
    /// others). The other methods are built alike either way.
    pub fn visit_reading<S: SecondOrder, V: MethodVisitor<S>>(
        &self,
        reading: Reading,
        visitor: V,
    ) -> V::Output {
        match *self {
            Method::Rk4 { dt } => visitor.visit(Rk4::new(dt)),
            Method::Dopri5 { rtol, atol } => {
                visitor.visit(Dopri5::new(Dopri5Options::with_tolerances(rtol, atol)))
            }
            Method::Dop853 { rtol, atol } => visitor.visit(Dop853::new(Dop853Options {
                dense_on_crossings: reading == Reading::AtEvents,
                ..Dop853Options::with_tolerances(rtol, atol)
            })),
            Method::Rodas { rtol, atol } => {
                visitor.visit(Rodas::new(RodasOptions::with_tolerances(rtol, atol)))
            }
            Method::Auto { rtol, atol } => {
                visitor.visit(Auto::new(AutoOptions::with_tolerances(rtol, atol)))
            }
            Method::Verlet { dt, newton } => visitor.visit(StormerVerlet::new(VerletOptions {
                implicit: if newton {
                    ImplicitSolve::Newton
                } else {
                    ImplicitSolve::FixedPoint
                },
                ..VerletOptions::new(dt)
            })),
        }
    }
}

/// Where a solve's continuous output is read ([`Method::visit_reading`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reading {
    /// On every step: trajectory samples, sampled guards, the many-grain world's contacts.
    EveryStep,
    /// Only where events are located (guards without interior samples) and at the end: a
    /// lone grain's run without trajectory output.
    AtEvents,
}
