//! Physics of a saltating grain: fluid and grain properties, flow profiles, force laws,
//! dimensionless numbers and the flight equations of one grain. Continuous dynamics only:
//! contacts belong to [`crate::collision`].

pub mod flight;
pub mod flow;
mod fluid;
pub mod forces;
pub mod numbers;
pub mod reference;

pub use flight::{Flight, ForceSet};
pub use flow::{flume_shear_velocity, LogLaw, Roughness};
pub use fluid::{Fluid, Grain};
pub use forces::{DragLaw, LiftModel};

/// Errors of physical computations with no solution for the given inputs.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PhysicsError {
    /// A quantity needs the flow depth.
    #[error("{what} needs the flow depth (flow.depth)")]
    NeedsDepth {
        /// The quantity.
        what: &'static str,
    },
    /// A root solve had no solution.
    #[error("{what} has no solution: {detail}")]
    NoSolution {
        /// The quantity solved for.
        what: &'static str,
        /// Why there is none (the bracket and its values).
        detail: String,
    },
}
