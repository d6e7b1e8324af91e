//! Integrators: the [`System`] trait, the methods ([`Rk4`], [`Dopri5`], [`Dop853`], the stiff
//! [`Rodas`], [`StormerVerlet`], and [`Auto`] switching between Dopri5 and Rodas) behind one stepping interface ([`Integrator`]), the one choice
//! of method with its settings ([`Method`]), and the caller-owned driver ([`Solver`]) that
//! finds events on the continuous output (with [`roots`]) and applies resets.
//!
//! This module knows nothing of sediment: it is tested and benchmarked on the exact problems
//! of [`catalogue`] alone.

mod adaptive;
mod auto;
pub mod catalogue;
mod choice;
mod dop853;
mod dopri5;
mod driver;
mod error;
mod method;
mod rk4;
mod rodas;
pub mod roots;
mod system;
mod verlet;

pub use auto::{Active, Auto, AutoOptions};
pub use choice::{Method, MethodSettingError, MethodSettings, MethodVisitor, Reading, Setting};
pub use dop853::{Dop853, Dop853Options};
pub use dopri5::{Dopri5, Dopri5Options, Tolerance};
pub use driver::{
    EventOptions, EventRecord, Solver, SolverOptions, StepOutcome, ZenoGuard, SETTLE_FACTOR,
};
pub use error::{Counters, IntegrationError};
pub use method::{hermite, hermite_derivative, DenseBasis, DenseStep, Integrator, DENSE_TERMS};
pub use rk4::Rk4;
pub use rodas::{Rodas, RodasOptions};
pub use system::{Direction, FiredEvent, ResetAction, SecondOrder, System, ZenoAction};
pub use verlet::{ImplicitSolve, StormerVerlet, VerletOptions};

/// Default relative tolerance of the adaptive methods (Hairer's DOPRI5 code uses 1e-6 in its
/// examples; `docs/model.md` §4 measures that it resolves mean SH far below its sampling error).
/// The one home of this default: scenes, `bench-problem`, `accuracy` and [`Dopri5Options`]
/// read it from here.
pub const DEFAULT_RTOL: f64 = 1e-6;
/// Default absolute tolerance per unit of relative tolerance: `atol = rtol · ATOL_PER_RTOL`
/// (positions of millimetres and speeds of decimetres per second are resolved to about three
/// digits below `rtol`). The one home of this rule.
pub const ATOL_PER_RTOL: f64 = 1e-3;
/// Default step (s) of the fixed-step methods (RK4, Störmer–Verlet): 1e-4 s resolves a C-3
/// hop (~0.4 s) in ~4000 steps. The one home of this default.
pub const DEFAULT_DT: f64 = 1e-4;
