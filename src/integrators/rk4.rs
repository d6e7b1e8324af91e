//! Classic fixed-step fourth-order Runge–Kutta (Kutta 1901), with a cubic Hermite continuous
//! output built from the values and derivatives at both ends of each step.

use super::error::check_finite;
use super::method::{FixedClock, Hermite, Integrator};
use super::{Counters, IntegrationError, System};

/// Classic RK4 with fixed step `dt`; the last step before `t_limit` lands on it exactly.
///
/// Costs 4 right-hand-side evaluations per step: the derivative at the end of a step is
/// computed for the Hermite interpolant and reused as the first stage of the next (FSAL-like).
#[derive(Debug, Clone)]
pub struct Rk4 {
    dt: f64,
    t: f64,
    y: Vec<f64>,
    f: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    tmp: Vec<f64>,
    herm: Hermite,
    clock: FixedClock,
}

impl Rk4 {
    /// RK4 with step `dt` (s). `dt` must be finite and positive (checked at `start`).
    pub fn new(dt: f64) -> Self {
        Self {
            dt,
            t: 0.0,
            y: Vec::new(),
            f: Vec::new(),
            k2: Vec::new(),
            k3: Vec::new(),
            k4: Vec::new(),
            tmp: Vec::new(),
            herm: Hermite::default(),
            clock: FixedClock::default(),
        }
    }

    /// The fixed step size.
    pub fn dt(&self) -> f64 {
        self.dt
    }
}

impl<S: System + ?Sized> Integrator<S> for Rk4 {
    fn name(&self) -> &'static str {
        "rk4"
    }
    fn order(&self) -> u32 {
        4
    }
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
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(IntegrationError::InvalidSetting {
                field: "dt",
                value: self.dt.to_string(),
                reason: "the step must be finite and > 0",
            });
        }
        let n = y.len();
        for v in [
            &mut self.y,
            &mut self.f,
            &mut self.k2,
            &mut self.k3,
            &mut self.k4,
            &mut self.tmp,
        ] {
            v.resize(n, 0.0);
        }
        self.herm.resize(n);
        self.restart(sys, t, y, ctr)?;
        self.herm.set_point(t, &self.y, &self.f);
        Ok(())
    }

    fn restart(
        &mut self,
        sys: &S,
        t: f64,
        y: &[f64],
        ctr: &mut Counters,
    ) -> Result<(), IntegrationError> {
        check_finite(t, y)?;
        self.t = t;
        self.clock.reset(t);
        self.y.copy_from_slice(y);
        sys.rhs(t, &self.y, &mut self.f);
        ctr.rhs_evals += 1;
        check_finite(t, &self.f)
    }

    fn step(&mut self, sys: &S, t_limit: f64, ctr: &mut Counters) -> Result<(), IntegrationError> {
        let t0 = self.t;
        let t1 = self.clock.next(self.dt, t_limit);
        let h = t1 - t0;
        let n = self.y.len();
        self.herm.t0 = t0;
        self.herm.h = h;
        self.herm.y0.copy_from_slice(&self.y);
        self.herm.f0.copy_from_slice(&self.f);
        let hh = 0.5 * h;
        for i in 0..n {
            self.tmp[i] = self.y[i] + hh * self.f[i];
        }
        sys.rhs(t0 + hh, &self.tmp, &mut self.k2);
        for i in 0..n {
            self.tmp[i] = self.y[i] + hh * self.k2[i];
        }
        sys.rhs(t0 + hh, &self.tmp, &mut self.k3);
        for i in 0..n {
            self.tmp[i] = self.y[i] + h * self.k3[i];
        }
        sys.rhs(t1, &self.tmp, &mut self.k4);
        let h6 = h / 6.0;
        for i in 0..n {
            self.y[i] += h6 * (self.f[i] + 2.0 * (self.k2[i] + self.k3[i]) + self.k4[i]);
        }
        check_finite(t1, &self.y)?;
        self.t = t1;
        sys.rhs(t1, &self.y, &mut self.f);
        ctr.rhs_evals += 4;
        ctr.steps_accepted += 1;
        check_finite(t1, &self.f)?;
        self.herm.y1.copy_from_slice(&self.y);
        self.herm.f1.copy_from_slice(&self.f);
        Ok(())
    }

    fn t(&self) -> f64 {
        self.t
    }
    fn y(&self) -> &[f64] {
        &self.y
    }
    fn t_prev(&self) -> f64 {
        self.herm.t0
    }
    fn dense(&self, t: f64, out: &mut [f64]) {
        self.herm.eval(t, out)
    }
    fn next_step_size(&self) -> f64 {
        self.dt
    }
}
