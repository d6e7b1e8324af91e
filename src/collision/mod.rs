//! Collisions as discrete maps: the grain–bed contact geometry (stochastic or geometric bed)
//! and the rebound law; grain–grain contact (Eq. 11), the responses (Eqs. 12–14) and the
//! broad phase. Which map applies when is decided by the simulation layer; contacts
//! themselves are located as events on the integrators' continuous output.

pub mod bed;
pub mod broad;
pub mod narrow;
pub mod pair;

pub use bed::{BedConfig, BedGeometry, BedModel, OnStop, ReboundLaw};
pub use pair::{BetaLaw, PairModel};
