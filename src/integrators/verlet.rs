//! Störmer–Verlet (velocity form) for second-order systems `q'' = a(t, q, v)`.
//!
//! One step of size `h` from `(q0, v0)` with `a0 = a(t0, q0, v0)`:
//! ```text
//! v½ = v0 + h/2 · a0                       (explicit half kick)
//! q1 = q0 + h · v½                          (drift)
//! v1 = v½ + h/2 · a(t1, q1, v1)             (implicit half kick)
//! ```
//! For forces that depend on position only the last line is explicit and the method is the
//! classical symplectic, time-reversible Störmer–Verlet (Hairer, Lubich & Wanner, *Geometric
//! Numerical Integration*, §I.1.4): one acceleration per step, energy error bounded over
//! exponentially long times. For velocity-dependent forces (drag) the implicit half kick is
//! solved by fixed-point iteration to [`VerletOptions::iteration_tol`]; the scheme stays
//! second order and symmetric (time-reversible), but the flow it approximates is dissipative,
//! so there is no symplectic structure left to preserve. For a linear drag `a = −v/τ` it is the
//! trapezoidal rule in `v` (A-stable), but the fixed-point iteration converges only while
//! `h < 2τ`: beyond it the step fails with [`IntegrationError::NoConvergence`] rather than
//! returning garbage.
//!
//! The end-of-step acceleration is reused as `a0` of the next step, and the continuous output
//! is the cubic Hermite interpolant of `(q, v)` with derivatives `(v, a)` at both ends.

use super::error::check_finite;
use super::method::{hermite_nested, DenseBasis, FixedClock, Hermite, Integrator, DENSE_TERMS};
use super::{Counters, IntegrationError, SecondOrder};

/// How the implicit velocity half kick is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ImplicitSolve {
    /// Fixed-point iteration: cheap, converges only while `h·|∂a/∂v|/2 < 1` (for drag,
    /// `h < 2τ`, τ the drag relaxation time). The default.
    FixedPoint,
    /// Newton's method with a finite-difference Jacobian `∂a/∂v`: converges for stiff drag at
    /// any step (for a linear drag the velocity update is the A-stable trapezoidal rule).
    /// Costs `n_q` extra evaluations per iteration. The stable choice for tiny grains.
    Newton,
}

/// Settings of [`StormerVerlet`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerletOptions {
    /// Step size `dt` (s).
    pub dt: f64,
    /// Convergence test of the implicit half kick: `max |Δv_i| ≤ tol · (1 + |v_i|)`
    /// (default `1e-13`).
    pub iteration_tol: f64,
    /// Iteration cap of the implicit half kick (default 50).
    pub max_iterations: u32,
    /// Whether the acceleration depends on velocity. `false` skips the iteration (one
    /// evaluation per step, the symplectic method). Default `true`.
    pub velocity_dependent: bool,
    /// How the implicit half kick is solved (default fixed point).
    pub implicit: ImplicitSolve,
}

impl VerletOptions {
    /// Defaults with the given step.
    pub fn new(dt: f64) -> Self {
        Self {
            dt,
            iteration_tol: 1e-13,
            max_iterations: 50,
            velocity_dependent: true,
            implicit: ImplicitSolve::FixedPoint,
        }
    }
}

/// Störmer–Verlet, velocity form; see the module docs for the variant and its properties.
#[derive(Debug)]
pub struct StormerVerlet {
    opts: VerletOptions,
    t: f64,
    y: Vec<f64>,
    a: Vec<f64>,
    a_new: Vec<f64>,
    v_half: Vec<f64>,
    v_iter: Vec<f64>,
    herm: Hermite,
    clock: FixedClock,
}

crate::clone_reusing!(impl for StormerVerlet {
    opts,
    t,
    y,
    a,
    a_new,
    v_half,
    v_iter,
    herm,
    clock,
});

impl StormerVerlet {
    /// Verlet with the given settings (checked at `start`).
    pub fn new(opts: VerletOptions) -> Self {
        Self {
            opts,
            t: 0.0,
            y: Vec::new(),
            a: Vec::new(),
            a_new: Vec::new(),
            v_half: Vec::new(),
            v_iter: Vec::new(),
            herm: Hermite::default(),
            clock: FixedClock::default(),
        }
    }

    /// Verlet with step `dt` and default settings.
    pub fn with_dt(dt: f64) -> Self {
        Self::new(VerletOptions::new(dt))
    }

    fn eval_accel<S: SecondOrder + ?Sized>(
        sys: &S,
        t: f64,
        y: &[f64],
        a: &mut [f64],
        ctr: &mut Counters,
    ) {
        let n = y.len() / 2;
        sys.accel(t, &y[..n], &y[n..], a);
        ctr.rhs_evals += 1;
    }

    fn fill_derivative(y: &[f64], a: &[f64], f: &mut [f64]) {
        let n = a.len();
        f[..n].copy_from_slice(&y[n..]);
        f[n..].copy_from_slice(a);
    }
}

impl<S: SecondOrder + ?Sized> Integrator<S> for StormerVerlet {
    fn name(&self) -> &'static str {
        "verlet"
    }
    fn order(&self) -> u32 {
        2
    }
    fn dense_order(&self) -> u32 {
        2
    }

    fn start(
        &mut self,
        sys: &S,
        t: f64,
        y: &[f64],
        ctr: &mut Counters,
    ) -> Result<(), IntegrationError> {
        let o = &self.opts;
        if !(o.dt.is_finite() && o.dt > 0.0) {
            return Err(IntegrationError::InvalidSetting {
                field: "dt",
                value: o.dt.to_string(),
                reason: "the step must be finite and > 0",
            });
        }
        if !(o.iteration_tol > 0.0) || o.max_iterations == 0 {
            return Err(IntegrationError::InvalidSetting {
                field: "iteration_tol/max_iterations",
                value: format!("{}/{}", o.iteration_tol, o.max_iterations),
                reason: "need a positive tolerance and at least one iteration",
            });
        }
        if !y.len().is_multiple_of(2) {
            return Err(IntegrationError::InvalidSetting {
                field: "dim",
                value: y.len().to_string(),
                reason: "a second-order system has an even state length [q, v]",
            });
        }
        let n = y.len();
        self.y.resize(n, 0.0);
        for v in [
            &mut self.a,
            &mut self.a_new,
            &mut self.v_half,
            &mut self.v_iter,
        ] {
            v.resize(n / 2, 0.0);
        }
        self.herm.resize(n);
        self.restart(sys, t, y, ctr)?;
        let mut f = vec![0.0; n];
        Self::fill_derivative(&self.y, &self.a, &mut f);
        self.herm.set_point(t, &self.y, &f);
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
        Self::eval_accel(sys, t, &self.y, &mut self.a, ctr);
        check_finite(t, &self.a)
    }

    fn step(&mut self, sys: &S, t_limit: f64, ctr: &mut Counters) -> Result<(), IntegrationError> {
        let t0 = self.t;
        let t1 = self.clock.next(self.opts.dt, t_limit);
        let h = t1 - t0;
        let n = self.a.len();
        self.herm.t0 = t0;
        self.herm.h = h;
        self.herm.y0.copy_from_slice(&self.y);
        Self::fill_derivative(&self.y, &self.a, &mut self.herm.f0);

        let hh = 0.5 * h;
        let (q, v) = self.y.split_at_mut(n);
        for i in 0..n {
            self.v_half[i] = v[i] + hh * self.a[i];
            q[i] += h * self.v_half[i];
            // Predictor: explicit Euler half kick with a0.
            v[i] = self.v_half[i] + hh * self.a[i];
        }
        if self.opts.velocity_dependent && self.opts.implicit == ImplicitSolve::Newton {
            let converged = newton_half_kick(
                sys,
                t1,
                q,
                v,
                &self.v_half,
                hh,
                &mut self.a_new,
                &mut self.v_iter,
                self.opts,
                ctr,
            );
            if !converged {
                check_finite(t1, &self.y)?;
                return Err(IntegrationError::NoConvergence {
                    t: t1,
                    iterations: self.opts.max_iterations,
                });
            }
        } else if self.opts.velocity_dependent {
            let mut converged = false;
            for _ in 0..self.opts.max_iterations {
                sys.accel(t1, q, v, &mut self.a_new);
                ctr.rhs_evals += 1;
                let mut done = true;
                for i in 0..n {
                    let v_next = self.v_half[i] + hh * self.a_new[i];
                    if !((v_next - v[i]).abs() <= self.opts.iteration_tol * (1.0 + v_next.abs())) {
                        done = false;
                    }
                    v[i] = v_next;
                }
                if done {
                    converged = true;
                    break;
                }
            }
            if !converged {
                check_finite(t1, &self.y)?;
                return Err(IntegrationError::NoConvergence {
                    t: t1,
                    iterations: self.opts.max_iterations,
                });
            }
        } else {
            sys.accel(t1, q, v, &mut self.a_new);
            ctr.rhs_evals += 1;
            for i in 0..n {
                v[i] = self.v_half[i] + hh * self.a_new[i];
            }
        }
        check_finite(t1, &self.y)?;
        std::mem::swap(&mut self.a, &mut self.a_new);
        self.t = t1;
        ctr.steps_accepted += 1;
        self.herm.y1.copy_from_slice(&self.y);
        Self::fill_derivative(&self.y, &self.a, &mut self.herm.f1);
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
    /// The cubic Hermite [`Integrator::dense`] evaluates.
    fn export_dense(&self, out: &mut [[f64; DENSE_TERMS]]) -> DenseBasis {
        let hm = &self.herm;
        if hm.h == 0.0 {
            for (i, o) in out.iter_mut().enumerate() {
                o[0] = hm.y0[i];
            }
            return DenseBasis {
                t0: hm.t0,
                h: 0.0,
                terms: 1,
            };
        }
        hermite_nested(hm.h, [&hm.y0, &hm.f0, &hm.y1, &hm.f1], out);
        DenseBasis {
            t0: hm.t0,
            h: hm.h,
            terms: 4,
        }
    }
    fn next_step_size(&self) -> f64 {
        self.opts.dt
    }
    fn is_fixed_step(&self) -> bool {
        true
    }
}

/// Solves `v = v½ + h/2·a(t1, q1, v)` by Newton's method, `J = I − h/2 ∂a/∂v` by forward
/// differences, for `n_q ≤ 4`. On return `v` holds the solution and `a_new` the acceleration
/// there. `scratch` needs `n_q` entries.
#[allow(clippy::too_many_arguments)]
fn newton_half_kick<S: SecondOrder + ?Sized>(
    sys: &S,
    t1: f64,
    q: &[f64],
    v: &mut [f64],
    v_half: &[f64],
    hh: f64,
    a_new: &mut [f64],
    scratch: &mut [f64],
    opts: VerletOptions,
    ctr: &mut Counters,
) -> bool {
    let n = v.len();
    assert!(
        n <= 4,
        "the Newton half kick handles up to 4 velocity components"
    );
    let mut jac = [[0.0f64; 4]; 4];
    let mut res = [0.0f64; 4];
    let mut a_pert = [0.0f64; 4];
    for _ in 0..opts.max_iterations {
        sys.accel(t1, q, v, a_new);
        ctr.rhs_evals += 1;
        let mut small = true;
        for i in 0..n {
            res[i] = v[i] - v_half[i] - hh * a_new[i];
            if !(res[i].abs() <= opts.iteration_tol * (1.0 + v[i].abs())) {
                small = false;
            }
        }
        if small {
            return true;
        }
        // J = I − h/2 ∂a/∂v by forward differences.
        for j in 0..n {
            let dv = 1e-7 * (1.0 + v[j].abs());
            scratch[..n].copy_from_slice(v);
            scratch[j] += dv;
            sys.accel(t1, q, &scratch[..n], &mut a_pert[..n]);
            ctr.rhs_evals += 1;
            for i in 0..n {
                jac[i][j] = f64::from(u8::from(i == j)) - hh * (a_pert[i] - a_new[i]) / dv;
            }
        }
        // Solve J δ = −res by Gaussian elimination with partial pivoting.
        let mut b = [0.0f64; 4];
        for i in 0..n {
            b[i] = -res[i];
        }
        for col in 0..n {
            let piv = (col..n)
                .max_by(|&x, &y| jac[x][col].abs().total_cmp(&jac[y][col].abs()))
                .unwrap_or(col);
            if jac[piv][col] == 0.0 {
                return false;
            }
            jac.swap(col, piv);
            b.swap(col, piv);
            for r in col + 1..n {
                let f = jac[r][col] / jac[col][col];
                for c in col..n {
                    jac[r][c] -= f * jac[col][c];
                }
                b[r] -= f * b[col];
            }
        }
        for col in (0..n).rev() {
            let mut x = b[col];
            for c in col + 1..n {
                x -= jac[col][c] * b[c];
            }
            b[col] = x / jac[col][col];
        }
        for i in 0..n {
            v[i] += b[i];
        }
        if v.iter().any(|x| !x.is_finite()) {
            return false;
        }
    }
    false
}
