//! The project's studies, each one command: [`reproduce`] (the paper's figures and fits),
//! [`accuracy`] (work–precision of every integrator) and [`canonical`] (the canonical problems
//! `flight` and `hop` of `bench-problem`). They sit on top of everything else: nothing in the
//! library imports them.

pub mod accuracy;
pub mod canonical;
pub mod reproduce;
