//! Collisions as discrete maps: the grain–bed contact geometry (stochastic or geometric bed)
//! and the rebound law. Which map applies when is decided by the simulation layer; the
//! contacts themselves are located as events by the integrators.

pub mod bed;

pub use bed::{BedGeometry, BedModel, ReboundLaw};
