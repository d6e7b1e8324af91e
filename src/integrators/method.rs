//! The stepping interface shared by every method, and the cubic Hermite continuous output
//! used by the methods that have no interpolant of their own.

use super::{Counters, IntegrationError, System};

/// One integration method behind one stepping interface.
///
/// The method owns the current point `(t, y)`, the derivative there and the continuous output
/// of its last accepted step `[t_prev, t]`. The driver ([`super::Solver`]) owns everything
/// else: the end time, events, the Zeno guard and the step budget.
pub trait Integrator<S: System + ?Sized> {
    /// The literature's name of the method (`"rk4"`, `"dopri5"`, `"verlet"`).
    fn name(&self) -> &'static str;
    /// Classical order of the method (of the propagated solution).
    fn order(&self) -> u32;
    /// Order of the continuous output (local error `O(h^(p+1))`).
    fn dense_order(&self) -> u32;

    /// Starts at `(t, y)`: sizes the buffers (the only place a method may allocate), evaluates
    /// `f(t, y)` and, for adaptive methods, chooses the first step.
    fn start(
        &mut self,
        sys: &S,
        t: f64,
        y: &[f64],
        ctr: &mut Counters,
    ) -> Result<(), IntegrationError>;

    /// Restarts at `(t, y)` after a reset: `t` lies in the last step `[t_prev, t_old]`, the
    /// derivative is recomputed (FSAL), the step-size memory is kept and the continuous output
    /// of the last step stays valid on `[t_prev, t]` (the step is cut back to the event).
    fn restart(
        &mut self,
        sys: &S,
        t: f64,
        y: &[f64],
        ctr: &mut Counters,
    ) -> Result<(), IntegrationError>;

    /// Takes one accepted step, never past `t_limit`, landing exactly on `t_limit` when the
    /// next step would reach it (within 1 %). Adaptive methods retry rejected attempts inside.
    fn step(&mut self, sys: &S, t_limit: f64, ctr: &mut Counters) -> Result<(), IntegrationError>;

    /// Current time.
    fn t(&self) -> f64;
    /// Current state.
    fn y(&self) -> &[f64];
    /// Start of the last accepted step (equal to `t` right after `start`).
    fn t_prev(&self) -> f64;
    /// Evaluates the continuous output of the last step at `t ∈ [t_prev, t]`.
    fn dense(&self, t: f64, out: &mut [f64]);
    /// The step size the method would try next.
    fn next_step_size(&self) -> f64;
    /// Whether every step has the size [`Integrator::next_step_size`] (RK4, Verlet, Dopri5 in
    /// fixed-step mode): the driver then knows up front how many steps reaching `t_end` takes
    /// and refuses a run its step budget cannot finish (default `false`: adaptive).
    fn is_fixed_step(&self) -> bool {
        false
    }
}

/// Calls `$self.$kernel::<N, S>(args…)` with the dimension as a compile-time constant for the
/// common small dimensions (N = 1, 2, 4; a grain's state has N = 4) and `N = 0` (the runtime
/// dimension) otherwise. With N known, the kernels' loops unroll and need no bounds checks.
/// One list of specialised dimensions for every method.
macro_rules! dispatch_dim {
    ($self:ident, $kernel:ident, $S:ty, $($arg:expr),*) => {
        match $self.n {
            4 => $self.$kernel::<4, $S>($($arg),*),
            2 => $self.$kernel::<2, $S>($($arg),*),
            1 => $self.$kernel::<1, $S>($($arg),*),
            _ => $self.$kernel::<0, $S>($($arg),*),
        }
    };
}
pub(crate) use dispatch_dim;

/// Fraction of a step within which the last step is stretched to land exactly on `t_limit`
/// instead of leaving a sliver (Hairer's `1.01`).
pub(crate) const LANDING_SLACK: f64 = 1.01;

/// Cubic Hermite interpolant from values and derivatives at both ends of a step.
/// Local error `O(h^4)`: a continuous output of order 3.
#[derive(Debug, Default)]
pub(crate) struct Hermite {
    pub t0: f64,
    pub h: f64,
    pub y0: Vec<f64>,
    pub f0: Vec<f64>,
    pub y1: Vec<f64>,
    pub f1: Vec<f64>,
}

crate::clone_reusing!(impl for Hermite {
    t0,
    h,
    y0,
    f0,
    y1,
    f1,
});

impl Hermite {
    pub fn resize(&mut self, n: usize) {
        for v in [&mut self.y0, &mut self.f0, &mut self.y1, &mut self.f1] {
            v.resize(n, 0.0);
        }
    }

    /// A zero-length step at `(t, y)`: the interpolant is the point itself.
    pub fn set_point(&mut self, t: f64, y: &[f64], f: &[f64]) {
        self.t0 = t;
        self.h = 0.0;
        self.y0.copy_from_slice(y);
        self.y1.copy_from_slice(y);
        self.f0.copy_from_slice(f);
        self.f1.copy_from_slice(f);
    }

    pub fn eval(&self, t: f64, out: &mut [f64]) {
        hermite(
            self.t0,
            self.h,
            [&self.y0, &self.f0, &self.y1, &self.f1],
            t,
            out,
        )
    }
}

/// Evaluates the cubic Hermite interpolant of a step `[t0, t0 + h]` from `[y0, f0, y1, f1]`
/// (values and derivatives at both ends) at `t`; a zero-length step gives `y0`. The one
/// Hermite of the crate: the fixed-step methods' continuous output and the many-grain world's
/// step-end records use it.
#[inline]
pub fn hermite(t0: f64, h: f64, ends: [&[f64]; 4], t: f64, out: &mut [f64]) {
    let [y0, f0, y1, f1] = ends;
    if h == 0.0 {
        out.copy_from_slice(y0);
        return;
    }
    let th = (t - t0) / h;
    let th1 = 1.0 - th;
    let h00 = (1.0 + 2.0 * th) * th1 * th1;
    let h10 = th * th1 * th1 * h;
    let h01 = th * th * (3.0 - 2.0 * th);
    let h11 = -th * th * th1 * h;
    for i in 0..out.len() {
        out[i] = h00 * y0[i] + h10 * f0[i] + h01 * y1[i] + h11 * f1[i];
    }
}

/// The time derivative of [`hermite`] at `t` (a zero-length step gives `f0`).
#[inline]
pub fn hermite_derivative(t0: f64, h: f64, ends: [&[f64]; 4], t: f64, out: &mut [f64]) {
    let [y0, f0, y1, f1] = ends;
    if h == 0.0 {
        out.copy_from_slice(f0);
        return;
    }
    let th = (t - t0) / h;
    let th1 = 1.0 - th;
    // d/dt of the basis above: (d/dθ)/h for the value weights, d/dθ for the slope weights.
    let d00 = -6.0 * th * th1 / h;
    let d10 = th1 * (1.0 - 3.0 * th);
    let d01 = 6.0 * th * th1 / h;
    let d11 = th * (3.0 * th - 2.0);
    for i in 0..out.len() {
        out[i] = d00 * y0[i] + d10 * f0[i] + d01 * y1[i] + d11 * f1[i];
    }
}

/// The clock of a fixed-step method: times are `t_base + n·dt` from the last (re)start, not a
/// running sum (summing `dt = 0.1` a million times is off by 1.3e-6 s).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct FixedClock {
    t_base: f64,
    n: u64,
}

impl FixedClock {
    /// Restart the count at `t`.
    pub fn reset(&mut self, t: f64) {
        self.t_base = t;
        self.n = 0;
    }

    /// The end time of the next step towards `t_limit`: `t_base + (n+1)·dt`, or exactly
    /// `t_limit` when that is within [`LANDING_SLACK`] of a step (no sliver step is left).
    /// Advances the count.
    #[inline]
    pub fn next(&mut self, dt: f64, t_limit: f64) -> f64 {
        let t_slack = self.t_base + (self.n as f64 + LANDING_SLACK) * dt;
        self.n += 1;
        if t_slack >= t_limit {
            t_limit
        } else {
            self.t_base + self.n as f64 * dt
        }
    }
}

#[cfg(test)]
mod hermite_tests {
    use super::{hermite, hermite_derivative};

    /// A cubic is its own Hermite interpolant: y = t³ − 2t on [0.5, 2] is reproduced, and so is
    /// its derivative 3t² − 2, to roundoff (analytic reference).
    #[test]
    fn reproduces_a_cubic_and_its_derivative() {
        let y = |t: f64| t * t * t - 2.0 * t;
        let f = |t: f64| 3.0 * t * t - 2.0;
        let (t0, t1) = (0.5, 2.0);
        let ends = [&[y(t0)][..], &[f(t0)][..], &[y(t1)][..], &[f(t1)][..]];
        for k in 0..=10 {
            let t = t0 + (t1 - t0) * k as f64 / 10.0;
            let (mut p, mut v) = ([0.0], [0.0]);
            hermite(t0, t1 - t0, ends, t, &mut p);
            hermite_derivative(t0, t1 - t0, ends, t, &mut v);
            assert!((p[0] - y(t)).abs() < 1e-14, "y({t}): {} vs {}", p[0], y(t));
            assert!((v[0] - f(t)).abs() < 1e-13, "f({t}): {} vs {}", v[0], f(t));
        }
    }
}
