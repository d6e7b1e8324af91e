//! Physics of a saltating grain. For now the reference force model of the project's
//! canonical problems ([`reference`]); the full, configurable model of flow, forces and
//! dimensionless numbers follows (issue "Physics of one saltating grain").

pub mod reference;
