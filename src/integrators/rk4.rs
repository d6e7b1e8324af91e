//! Classic fixed-step fourth-order Runge–Kutta (Kutta 1901), with a cubic Hermite continuous
//! output built from the values and derivatives at both ends of each step.

use super::error::check_finite;
use super::method::{
    dispatch_dim, hermite, hermite_nested, DenseBasis, FixedClock, Integrator, DENSE_TERMS,
};
use super::{Counters, IntegrationError, System};

// Rows of the work array, each of length n, in one allocation: Y, F, K2, K3, K4, TMP, Y0, F0,
// Y1, F1 (the stages and the stage argument are only reached through `rows`).
const Y: usize = 0; // current state
const F: usize = 1; // f at the current state (reused as the first stage of the next step)
const Y0: usize = 6; // start of the last step and its derivative
const F0: usize = 7;
const Y1: usize = 8; // end of the last step, kept only once a restart moved the current point
const F1: usize = 9;
const ROWS: usize = 10;

#[inline(always)]
fn rows(w: &mut [f64], n: usize) -> [&mut [f64]; ROWS] {
    let (r0, w) = w.split_at_mut(n);
    let (r1, w) = w.split_at_mut(n);
    let (r2, w) = w.split_at_mut(n);
    let (r3, w) = w.split_at_mut(n);
    let (r4, w) = w.split_at_mut(n);
    let (r5, w) = w.split_at_mut(n);
    let (r6, w) = w.split_at_mut(n);
    let (r7, w) = w.split_at_mut(n);
    let (r8, w) = w.split_at_mut(n);
    let (r9, _) = w.split_at_mut(n);
    [r0, r1, r2, r3, r4, r5, r6, r7, r8, r9]
}

/// Classic RK4 with fixed step `dt`; the last step before `t_limit` lands on it exactly.
///
/// Costs 4 right-hand-side evaluations per step: the derivative at the end of a step is
/// computed for the Hermite interpolant and reused as the first stage of the next (FSAL-like).
#[derive(Debug)]
pub struct Rk4 {
    dt: f64,
    n: usize,
    t: f64,
    t0: f64,
    h: f64,
    /// Whether the end of the last step is still the current point (rows `Y`, `F`).
    end_is_current: bool,
    w: Vec<f64>,
    clock: FixedClock,
}

crate::clone_reusing!(impl for Rk4 {
    dt,
    n,
    t,
    t0,
    h,
    end_is_current,
    w,
    clock,
});

impl Rk4 {
    /// RK4 with step `dt` (s). `dt` must be finite and positive (checked at `start`).
    pub fn new(dt: f64) -> Self {
        Self {
            dt,
            n: 0,
            t: 0.0,
            t0: 0.0,
            h: 0.0,
            end_is_current: true,
            w: Vec::new(),
            clock: FixedClock::default(),
        }
    }

    /// The fixed step size.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    fn row(&self, r: usize) -> &[f64] {
        &self.w[r * self.n..(r + 1) * self.n]
    }

    /// The step for dimension `N` (`N = 0`: the runtime dimension); see `Dopri5::step`.
    #[inline(always)]
    fn step_n<const N: usize, S: System + ?Sized>(
        &mut self,
        sys: &S,
        t_limit: f64,
        ctr: &mut Counters,
    ) -> Result<(), IntegrationError> {
        let n = if N == 0 { self.n } else { N };
        let t0 = self.t;
        let t1 = self.clock.next(self.dt, t_limit);
        let h = t1 - t0;
        let [y, f, k2, k3, k4, tmp, y0, f0, ..] = rows(&mut self.w, n);
        let hh = 0.5 * h;
        for i in 0..n {
            y0[i] = y[i];
            f0[i] = f[i];
            tmp[i] = y[i] + hh * f[i];
        }
        sys.rhs(t0 + hh, tmp, k2);
        for i in 0..n {
            tmp[i] = y[i] + hh * k2[i];
        }
        sys.rhs(t0 + hh, tmp, k3);
        for i in 0..n {
            tmp[i] = y[i] + h * k3[i];
        }
        sys.rhs(t1, tmp, k4);
        let h6 = h / 6.0;
        for i in 0..n {
            y[i] += h6 * (f[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        }
        ctr.rhs_evals += 3;
        check_finite(t1, y)?;
        sys.rhs(t1, y, f);
        ctr.rhs_evals += 1;
        ctr.steps_accepted += 1;
        check_finite(t1, f)?;
        self.t = t1;
        self.t0 = t0;
        self.h = h;
        self.end_is_current = true;
        Ok(())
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
        self.n = y.len();
        self.w.clear();
        self.w.resize(ROWS * self.n, 0.0);
        self.end_is_current = true;
        self.t0 = t;
        self.h = 0.0;
        self.restart(sys, t, y, ctr)?;
        let n = self.n;
        self.w.copy_within(Y * n..(Y + 1) * n, Y0 * n);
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
        let n = self.n;
        if self.end_is_current {
            // Keep the end of the last step for its continuous output.
            self.w.copy_within(Y * n..(F + 1) * n, Y1 * n);
            self.end_is_current = false;
        }
        self.t = t;
        self.clock.reset(t);
        let [yr, f, ..] = rows(&mut self.w, n);
        yr.copy_from_slice(y);
        sys.rhs(t, yr, f);
        ctr.rhs_evals += 1;
        check_finite(t, f)
    }

    fn step(&mut self, sys: &S, t_limit: f64, ctr: &mut Counters) -> Result<(), IntegrationError> {
        dispatch_dim!(self, step_n, S, sys, t_limit, ctr)
    }

    fn t(&self) -> f64 {
        self.t
    }
    fn y(&self) -> &[f64] {
        self.row(Y)
    }
    fn t_prev(&self) -> f64 {
        self.t0
    }
    fn dense(&self, t: f64, out: &mut [f64]) {
        let (y1, f1) = if self.end_is_current {
            (Y, F)
        } else {
            (Y1, F1)
        };
        let ends = [self.row(Y0), self.row(F0), self.row(y1), self.row(f1)];
        hermite(self.t0, self.h, ends, t, out)
    }
    /// The cubic Hermite [`Integrator::dense`] evaluates.
    fn export_dense(&self, out: &mut [[f64; DENSE_TERMS]]) -> DenseBasis {
        let (y1, f1) = if self.end_is_current {
            (Y, F)
        } else {
            (Y1, F1)
        };
        if self.h == 0.0 {
            for (i, o) in out.iter_mut().enumerate() {
                o[0] = self.row(Y0)[i];
            }
            return DenseBasis {
                t0: self.t0,
                h: 0.0,
                terms: 1,
            };
        }
        let ends = [self.row(Y0), self.row(F0), self.row(y1), self.row(f1)];
        hermite_nested(self.h, ends, out);
        DenseBasis {
            t0: self.t0,
            h: self.h,
            terms: 4,
        }
    }
    fn next_step_size(&self) -> f64 {
        self.dt
    }
    fn is_fixed_step(&self) -> bool {
        true
    }
}
