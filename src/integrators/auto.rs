//! `method = "auto"`: automatic switching between the non-stiff [`Dopri5`] and the stiff
//! [`Rodas`], in the manner of LSODA (Petzold 1983) and DifferentialEquations.jl's
//! `AutoSwitch`: start explicit, go implicit when the explicit method's step is held at its
//! stability limit, come back when the stiff method's step is well inside the explicit
//! method's stability region.
//!
//! The switching rule (with hysteresis: the two thresholds are a factor 2 apart and each side
//! needs a run of steps before it switches):
//!
//! - **Dopri5 → Rodas** when the estimate of Hairer's stiffness test ([`Dopri5`]: `h·|λ| ≈
//!   h‖k7 − k6‖/‖y1 − y_sti‖`, exact for a linear problem) exceeds
//!   [`AutoOptions::stiff_bound`] (default 2.97, 0.9 of Dopri5's stability limit 3.3 on the
//!   negative real axis, DifferentialEquations.jl's `stifftol`) on
//!   [`AutoOptions::stiff_steps`] accepted steps (default 15) without 6 non-stiff ones in a
//!   row in between — Hairer's counting, with a bound below his 3.25: a controller held at the
//!   stability limit keeps `h·|λ|` a little under 3.3, and with 3.25 his flag can fail to
//!   fire for thousands of such steps (measured on a Prothero–Robinson problem with fading
//!   stiffness at rtol 1e-7: 1500 steps at the limit, no flag).
//! - **Rodas → Dopri5** when the step Rodas chooses for accuracy, times an estimate `ρ̂` of the
//!   spectral radius of `∂f/∂y` (power iteration on the Jacobian Rodas formed anyway), is
//!   below [`AutoOptions::nonstiff_bound`] (default 1.65: half Dopri5's stability limit 3.3 on
//!   the negative real axis) on [`AutoOptions::nonstiff_steps`] (default 20) accepted steps in
//!   a row.
//!
//! A switch takes effect at the start of the next step: the continuous output of the step
//! that triggered it stays the one its method built (the driver scans it for events and may
//! cut it back by a reset first). The method switched to starts at the current point with a
//! fresh controller and the step `min(HINIT, the other method's next step)` (going back to
//! Dopri5) or `HINIT` (going stiff). Resets restart the method in use; switches are counted in
//! [`Counters::method_switches`]. Both methods are sized at [`Integrator::start`]: a switch
//! allocates nothing.

use super::{Counters, Dopri5, Dopri5Options, IntegrationError, Integrator, Rodas, RodasOptions};
use super::{DenseBasis, System, DENSE_TERMS};

/// Settings of [`Auto`].
#[derive(Debug, Clone, PartialEq)]
pub struct AutoOptions {
    /// The non-stiff method's settings (its stiffness test must be on: it is forced on).
    pub explicit: Dopri5Options,
    /// The stiff method's settings.
    pub stiff: RodasOptions,
    /// The bound on Dopri5's `h·|λ|` estimate above which a step counts as stiff (default
    /// 2.97).
    pub stiff_bound: f64,
    /// Stiff steps (without 6 non-stiff ones in a row in between) that switch to Rodas (≥ 1;
    /// default 15, Hairer's count).
    pub stiff_steps: u32,
    /// Accepted Rodas steps in a row with `h·ρ̂ ≤ nonstiff_bound` that switch back (≥ 1;
    /// default 20).
    pub nonstiff_steps: u32,
    /// The bound on `h·ρ̂` of the switch back (default 1.65, half of Dopri5's real-axis
    /// stability limit ≈ 3.3).
    pub nonstiff_bound: f64,
}

impl AutoOptions {
    /// Scalar `rtol` and `atol` for both methods, the default switching rule.
    pub fn with_tolerances(rtol: f64, atol: f64) -> Self {
        Self {
            explicit: Dopri5Options::with_tolerances(rtol, atol),
            stiff: RodasOptions::with_tolerances(rtol, atol),
            stiff_bound: 2.97,
            stiff_steps: 15,
            nonstiff_steps: 20,
            nonstiff_bound: 1.65,
        }
    }
    /// `rtol` with the project's default `atol = rtol · ATOL_PER_RTOL`.
    pub fn with_rtol(rtol: f64) -> Self {
        Self::with_tolerances(rtol, rtol * super::ATOL_PER_RTOL)
    }
}

impl Default for AutoOptions {
    fn default() -> Self {
        Self::with_rtol(super::DEFAULT_RTOL)
    }
}

/// Which of the two methods.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Active {
    /// Dopri5.
    Explicit,
    /// Rodas.
    Stiff,
}

/// Dopri5 and Rodas with automatic switching; see the module docs for the rule.
#[derive(Debug)]
pub struct Auto {
    opts: AutoOptions,
    explicit: Dopri5,
    stiff: Rodas,
    /// The method that took the last step (owns `t`, `y` and the continuous output).
    cur: Active,
    /// A switch decided at the last step, done at the start of the next.
    pending: bool,
    /// Dopri5's stiff steps since the last switch (or the last run of 6 non-stiff ones).
    stiff_run: u32,
    /// Dopri5's non-stiff steps in a row.
    nonstiff_run: u32,
    /// Rodas' accepted steps in a row with `h·ρ̂ ≤ nonstiff_bound`.
    calm: u32,
    scratch_a: Vec<f64>,
    scratch_b: Vec<f64>,
}

crate::clone_reusing!(impl for Auto {
    opts,
    explicit,
    stiff,
    cur,
    pending,
    stiff_run,
    nonstiff_run,
    calm,
    scratch_a,
    scratch_b,
});

impl Auto {
    /// An Auto with the given settings (checked at `start`).
    pub fn new(mut opts: AutoOptions) -> Self {
        opts.explicit.stiffness_test = true;
        opts.explicit.fixed_step = None;
        opts.stiff.fixed_step = None;
        Self {
            explicit: Dopri5::new(opts.explicit.clone()),
            stiff: Rodas::new(opts.stiff.clone()),
            opts,
            cur: Active::Explicit,
            pending: false,
            stiff_run: 0,
            nonstiff_run: 0,
            calm: 0,
            scratch_a: Vec::new(),
            scratch_b: Vec::new(),
        }
    }

    /// The settings.
    pub fn options(&self) -> &AutoOptions {
        &self.opts
    }

    /// The method in use (that took the last step).
    pub fn active(&self) -> Active {
        self.cur
    }

    fn validate(&self) -> Result<(), IntegrationError> {
        let o = &self.opts;
        let bad = |field, value: String, reason| {
            Err(IntegrationError::InvalidSetting {
                field,
                value,
                reason,
            })
        };
        if o.stiff_steps == 0 {
            return bad("stiff_steps", "0".into(), "must be >= 1");
        }
        if !(o.stiff_bound > 0.0 && o.stiff_bound.is_finite()) {
            return bad(
                "stiff_bound",
                o.stiff_bound.to_string(),
                "must be finite and > 0",
            );
        }
        if o.nonstiff_steps == 0 {
            return bad("nonstiff_steps", "0".into(), "must be >= 1");
        }
        if !(o.nonstiff_bound > 0.0 && o.nonstiff_bound.is_finite()) {
            return bad(
                "nonstiff_bound",
                o.nonstiff_bound.to_string(),
                "must be finite and > 0",
            );
        }
        Ok(())
    }

    fn switch<S: System + ?Sized>(
        &mut self,
        sys: &S,
        ctr: &mut Counters,
    ) -> Result<(), IntegrationError> {
        match self.cur {
            Active::Explicit => {
                let t = Integrator::<S>::t(&self.explicit);
                let y = Integrator::<S>::y(&self.explicit);
                self.stiff.switch_in(sys, t, y, None, ctr)?;
                self.cur = Active::Stiff;
            }
            Active::Stiff => {
                let t = Integrator::<S>::t(&self.stiff);
                let h = Integrator::<S>::next_step_size(&self.stiff);
                let y = Integrator::<S>::y(&self.stiff);
                self.explicit.switch_in(sys, t, y, Some(h), ctr)?;
                self.cur = Active::Explicit;
            }
        }
        self.stiff_run = 0;
        self.nonstiff_run = 0;
        self.calm = 0;
        ctr.method_switches += 1;
        Ok(())
    }
}

/// Forwards a read-only call to the method in use.
macro_rules! cur {
    ($self:ident, $S:ty, $m:ident ( $($a:expr),* )) => {
        match $self.cur {
            Active::Explicit => Integrator::<$S>::$m(&$self.explicit $(, $a)*),
            Active::Stiff => Integrator::<$S>::$m(&$self.stiff $(, $a)*),
        }
    };
}

impl<S: System + ?Sized> Integrator<S> for Auto {
    fn name(&self) -> &'static str {
        "auto"
    }
    /// The lower of the two methods' orders (Rodas: 4).
    fn order(&self) -> u32 {
        4
    }
    /// The lower of the two continuous outputs' orders (Rodas: 3).
    fn dense_order(&self) -> u32 {
        3
    }

    fn start(
        &mut self,
        sys: &S,
        t: f64,
        y: &[f64],
        ctr: &mut Counters,
    ) -> Result<(), IntegrationError> {
        self.validate()?;
        // Both methods are started (sized) here: the stiff one's start (two RHS evaluations)
        // is the price of a switch that allocates nothing.
        self.stiff.start(sys, t, y, ctr)?;
        self.explicit.start(sys, t, y, ctr)?;
        self.scratch_a.clear();
        self.scratch_a.resize(y.len(), 0.0);
        self.scratch_b.clear();
        self.scratch_b.resize(y.len(), 0.0);
        self.cur = Active::Explicit;
        self.pending = false;
        self.stiff_run = 0;
        self.nonstiff_run = 0;
        self.calm = 0;
        Ok(())
    }

    /// Restarts the method in use; a pending switch stays pending.
    fn restart(
        &mut self,
        sys: &S,
        t: f64,
        y: &[f64],
        ctr: &mut Counters,
    ) -> Result<(), IntegrationError> {
        match self.cur {
            Active::Explicit => self.explicit.restart(sys, t, y, ctr),
            Active::Stiff => self.stiff.restart(sys, t, y, ctr),
        }
    }

    fn stop_at(
        &mut self,
        sys: &S,
        t: f64,
        y: &[f64],
        ctr: &mut Counters,
    ) -> Result<(), IntegrationError> {
        match self.cur {
            Active::Explicit => self.explicit.stop_at(sys, t, y, ctr),
            Active::Stiff => self.stiff.stop_at(sys, t, y, ctr),
        }
    }

    fn step(&mut self, sys: &S, t_limit: f64, ctr: &mut Counters) -> Result<(), IntegrationError> {
        if self.pending {
            self.pending = false;
            self.switch(sys, ctr)?;
        }
        match self.cur {
            Active::Explicit => {
                self.explicit.step(sys, t_limit, ctr)?;
                if self.explicit.stiffness_estimate() > self.opts.stiff_bound {
                    self.nonstiff_run = 0;
                    self.stiff_run += 1;
                    if self.stiff_run >= self.opts.stiff_steps {
                        self.pending = true;
                    }
                } else {
                    self.nonstiff_run += 1;
                    if self.nonstiff_run >= 6 {
                        self.stiff_run = 0;
                    }
                }
            }
            Active::Stiff => {
                self.stiff.step(sys, t_limit, ctr)?;
                let rho = self
                    .stiff
                    .spectral_radius(&mut self.scratch_a, &mut self.scratch_b);
                let h = Integrator::<S>::next_step_size(&self.stiff);
                if h * rho <= self.opts.nonstiff_bound {
                    self.calm += 1;
                    if self.calm >= self.opts.nonstiff_steps {
                        self.pending = true;
                    }
                } else {
                    self.calm = 0;
                }
            }
        }
        Ok(())
    }

    fn t(&self) -> f64 {
        cur!(self, S, t())
    }
    fn y(&self) -> &[f64] {
        cur!(self, S, y())
    }
    fn t_prev(&self) -> f64 {
        cur!(self, S, t_prev())
    }
    fn dense(&self, t: f64, out: &mut [f64]) {
        cur!(self, S, dense(t, out))
    }
    fn export_dense(&self, out: &mut [[f64; DENSE_TERMS]]) -> DenseBasis {
        cur!(self, S, export_dense(out))
    }
    fn next_step_size(&self) -> f64 {
        cur!(self, S, next_step_size())
    }
}
