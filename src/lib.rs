//! # saltation
//!
//! Simulates sediment grains saltating (hopping) along a river bed in a log-law flow, one grain
//! or many, colliding with the bed and with each other — a reproduction of, and a framework
//! beyond, Lee, You & Lin (2002), *Continuous Saltating Process of Multiple Sediment
//! Particles*, J. Hydraul. Eng. 128(4).
//!
//! ## Task map
//! - **Define a scene**: [`scene::SceneFile`] (TOML; [`scene::TEMPLATE`] lists every option)
//!   and its [`scene::SceneFile::validate`], which names every bad field.
//! - **Run** it: [`sim::run_scene`] → [`sim::RunOutput`] (hop records per grain), then
//!   [`io::write_run`] for `summary.json`, `hops.csv`, `trajectories.csv`.
//! - **Physics** of one grain: flow profiles, force laws and dimensionless numbers in
//!   [`physics`]; the bed and the rebound law in [`collision`]; the grain as a system with
//!   events in [`sim::GrainSystem`].
//! - **Statistics** of hops: [`analysis::Summary`].
//! - **Fit** the paper's regressions (Eqs. 15–16): [`analysis::fit_power_law`].
//! - **Plot** the paper's figures: [`analysis::figures`].
//! - **Reproduce** the paper in one call: [`studies::reproduce::reproduce`] (with a progress
//!   report: [`studies::reproduce::reproduce_with_progress`] and a [`studies::ProgressSink`]).
//! - **Calibrate** the collision law from measurements (Eqs. 4–10):
//!   [`analysis::calibration`] (pure), its files with [`io::write_calibration`], synthetic
//!   measurements with [`studies::synth::synthesize`].
//! - **Measure** the speed/accuracy trade: [`studies::accuracy::study`].
//! - **Integrate** a state-space system: implement [`integrators::System`] (and
//!   [`integrators::SecondOrder`] for Störmer–Verlet), pick [`integrators::Rk4`],
//!   [`integrators::Dopri5`] or [`integrators::StormerVerlet`], and drive it with
//!   [`integrators::Solver`]: `step()` in your own loop, or `solve_until`.
//! - **Events** (bed contact, apex): guards, directions and reset maps on the `System`;
//!   the solver locates them on the continuous output ([`integrators::EventRecord`]).
//! - **The canonical problems** of the project (`flight`, `hop`, force model "ref-2002"):
//!   [`physics::reference`] and [`studies::canonical`].
//!
//! - **Errors**: each layer has its own error type; [`Error`] gathers them all.
//!
//! The model as implemented, with every default and its source, is in `docs/model.md`.

#![warn(missing_docs)]

/// Implements `Clone` for a struct from the list of all its fields, with a `clone_from` that
/// calls `clone_from` field by field, so the buffers (`Vec`s) of the destination are reused:
/// checkpointing a solver (the many-grain world does it at every window) then allocates
/// nothing once the buffers are sized. The list is checked to be complete: both methods
/// destructure `Self` exhaustively, so a field added to the struct and not to the list is a
/// compile error.
///
/// `clone_reusing!(impl for Rk4 { dt, n, t })`, or with generics
/// `clone_reusing!(impl [S: System + Clone] for Solver<S> { system, t })`.
macro_rules! clone_reusing {
    (impl for $ty:ty { $($f:ident),* $(,)? }) => {
        $crate::clone_reusing!(impl [] for $ty { $($f),* });
    };
    (impl [$($g:tt)*] for $ty:ty { $($f:ident),* $(,)? }) => {
        impl<$($g)*> Clone for $ty {
            fn clone(&self) -> Self {
                let Self { $($f),* } = self;
                Self { $($f: Clone::clone($f)),* }
            }
            fn clone_from(&mut self, src: &Self) {
                let Self { $($f),* } = src;
                $( self.$f.clone_from($f); )*
            }
        }
    };
}
pub(crate) use clone_reusing;

pub mod analysis;
pub mod collision;
pub mod embed;
pub mod integrators;
pub mod io;
pub mod physics;
pub mod scene;
pub mod sim;
pub mod studies;

/// Any error of the library, for a caller that handles them all alike (the layers' own error
/// types carry the details; match on them to act). Each layer's error converts into it with
/// `?`; [`error_chain`] prints it with its sources.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A scene could not be parsed or validated.
    #[error(transparent)]
    Scene(#[from] scene::SceneError),
    /// A simulation stopped.
    #[error(transparent)]
    Sim(#[from] sim::SimError),
    /// An integration failed.
    #[error(transparent)]
    Integration(#[from] integrators::IntegrationError),
    /// A physical quantity has no value for the inputs.
    #[error(transparent)]
    Physics(#[from] physics::PhysicsError),
    /// Writing outputs failed.
    #[error(transparent)]
    Output(#[from] io::OutputError),
    /// A figure could not be drawn or written.
    #[error(transparent)]
    Figure(#[from] analysis::figures::FigureError),
    /// A power-law fit was refused.
    #[error(transparent)]
    Fit(#[from] analysis::FitError),
    /// A calibration failed.
    #[error(transparent)]
    Calibration(#[from] analysis::calibration::CalibrationError),
    /// A canonical solve (`bench-problem`) failed.
    #[error(transparent)]
    Bench(#[from] studies::canonical::BenchError),
    /// `reproduce` failed.
    #[error(transparent)]
    Reproduce(#[from] studies::reproduce::ReproduceError),
    /// `accuracy` failed.
    #[error(transparent)]
    Accuracy(#[from] studies::accuracy::AccuracyError),
}

/// An error with its chain of sources, one line: `outer: inner: innermost`.
pub fn error_chain(e: &(dyn std::error::Error + 'static)) -> String {
    let mut s = e.to_string();
    let mut src = e.source();
    while let Some(x) = src {
        s.push_str(": ");
        s.push_str(&x.to_string());
        src = x.source();
    }
    s
}

/// The README's Rust examples, compiled and run as doctests so they cannot rot.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

#[cfg(test)]
mod tests {
    use super::*;

    /// Every layer's error converts into [`Error`] with `?`, keeping its text and sources.
    #[test]
    fn layer_errors_convert_keeping_text_and_chain() {
        let fit = analysis::FitError::TooFewPoints { n: 3 };
        let e: Error = fit.clone().into();
        assert_eq!(e.to_string(), fit.to_string());
        let failing = || -> Result<(), Error> {
            Err(io::OutputError::Io {
                path: "x".into(),
                source: std::io::Error::other("disk full"),
            })?
        };
        let e = failing().unwrap_err();
        assert!(matches!(e, Error::Output(_)));
        assert_eq!(error_chain(&e), "cannot write x: disk full");
    }
}
