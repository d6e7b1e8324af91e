//! Integrators: the [`System`] trait, the methods ([`Rk4`], [`Dopri5`], [`StormerVerlet`])
//! behind one stepping interface ([`Integrator`]), and the caller-owned driver ([`Solver`])
//! that finds events on the continuous output and applies resets.
//!
//! This module knows nothing of sediment: it is tested and benchmarked on the exact problems
//! of [`catalogue`] alone.

pub mod catalogue;
mod dopri5;
mod driver;
mod error;
mod method;
mod rk4;
mod system;
mod verlet;

pub use dopri5::{Dopri5, Dopri5Options, Tolerance};
pub use driver::{
    EventOptions, EventRecord, Solver, SolverOptions, StepOutcome, ZenoGuard, SETTLE_FACTOR,
};
pub use error::{Counters, IntegrationError};
pub use method::Integrator;
pub use rk4::Rk4;
pub use system::{Direction, FiredEvent, ResetAction, SecondOrder, System, ZenoAction};
pub use verlet::{ImplicitSolve, StormerVerlet, VerletOptions};
