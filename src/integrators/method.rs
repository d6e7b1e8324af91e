//! The stepping interface shared by every method, and the cubic Hermite continuous output
//! used by the methods that have no interpolant of their own.

use super::{Counters, IntegrationError, System};

/// One integration method behind one stepping interface.
///
/// The method owns the current point `(t, y)`, the derivative there and the continuous output
/// of its last accepted step `[t_prev, t]`. The driver ([`super::Solver`]) owns everything
/// else: the end time, events, the Zeno guard and the step budget.
///
/// Methods are `Send + Sync` (plain numbers and buffers): the many-grain world reads many
/// grains' solvers from several threads at once.
pub trait Integrator<S: System + ?Sized>: Send + Sync {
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

    /// Moves to `(t, y)` where a reset stops the solve ([`super::ResetAction::Stop`], the Zeno
    /// guard's stop): afterwards [`Integrator::t`], [`Integrator::y`] and the last step's
    /// continuous output on `[t_prev, t]` are as after [`Integrator::restart`], but the work
    /// that only a further step needs (the derivative at `(t, y)`, an adaptive method's next
    /// step size) may be left out: a stopped solve takes no step before a restart. Default:
    /// [`Integrator::restart`]. Dopri5 leaves it out (two RHS evaluations per stopped solve:
    /// a canonical hop at rtol 1e-6 takes 128 instead of 130).
    fn stop_at(
        &mut self,
        sys: &S,
        t: f64,
        y: &[f64],
        ctr: &mut Counters,
    ) -> Result<(), IntegrationError> {
        self.restart(sys, t, y, ctr)
    }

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
    /// Exports the continuous output of the last step (the one [`Integrator::dense`]
    /// evaluates) for components `0..out.len()`, in Hairer's nested form ([`DenseBasis`]),
    /// so that a caller can keep it and evaluate it after the method has moved on. The
    /// coefficients beyond the returned [`DenseBasis::terms`] are not written. A zero-length
    /// step (right after `start`) exports the current point: `h = 0`, one term.
    fn export_dense(&self, out: &mut [[f64; DENSE_TERMS]]) -> DenseBasis;
    /// The step size the method would try next.
    fn next_step_size(&self) -> f64;
    /// Whether every step has the size [`Integrator::next_step_size`] (RK4, Verlet, Dopri5 in
    /// fixed-step mode): the driver then knows up front how many steps reaching `t_end` takes
    /// and refuses a run its step budget cannot finish (default `false`: adaptive).
    fn is_fixed_step(&self) -> bool {
        false
    }

    /// A copy for a checkpoint ([`super::Solver`]'s clone): continuing from it takes exactly the
    /// steps the original would. With `last_step`, the continuous output of the last step is
    /// copied too; without, a method may leave it out and report a zero-length last step at
    /// its point (as after [`Integrator::start`]). The default is a full [`Clone::clone`].
    fn checkpoint(&self, last_step: bool) -> Self
    where
        Self: Clone,
    {
        let _ = last_step;
        self.clone()
    }

    /// [`Integrator::checkpoint`] into `self`, reusing its buffers (no allocation once sized).
    /// The default is [`Clone::clone_from`].
    fn checkpoint_from(&mut self, src: &Self, last_step: bool)
    where
        Self: Clone,
    {
        let _ = last_step;
        self.clone_from(src);
    }
}

/// Coefficients of the longest exported continuous output (DOP853's, degree 7).
pub const DENSE_TERMS: usize = 8;

/// The time basis of an exported continuous output ([`Integrator::export_dense`]): with
/// `θ = (t − t0)/h` and `θ₁ = 1 − θ`, component `i` is Hairer's nested form
/// `c0 + θ(c1 + θ₁(c2 + θ(c3 + θ₁(c4 + θ(c5 + θ₁(c6 + θ c7))))))` of its coefficients
/// `c = out[i]`, truncated after `terms` coefficients. Every method of the crate has this form:
/// DOP853's `CONTD8` (8 terms), Dopri5's `CONTD5` (5), Rodas' `CONTRO` and the cubic Hermite
/// of RK4, Störmer–Verlet and DOP853 without dense output (4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DenseBasis {
    /// Start of the step (s).
    pub t0: f64,
    /// Length of the step the interpolant was built on (s); 0: a point.
    pub h: f64,
    /// Coefficients in use (1 ..= [`DENSE_TERMS`]).
    pub terms: usize,
}

/// One step's continuous output for the first `M` components, kept by value (no allocation):
/// what [`Integrator::export_dense`] wrote. Evaluates the value exactly as the nested form
/// reads and its time derivative.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DenseStep<const M: usize> {
    /// The time basis.
    pub basis: DenseBasis,
    /// The coefficients, per component.
    pub c: [[f64; DENSE_TERMS]; M],
}

impl<const M: usize> DenseStep<M> {
    /// The constant interpolant `y` (a point, `h = 0`) at `t`.
    pub fn point(t: f64, y: [f64; M]) -> Self {
        let mut c = [[0.0; DENSE_TERMS]; M];
        for i in 0..M {
            c[i][0] = y[i];
        }
        Self {
            basis: DenseBasis {
                t0: t,
                h: 0.0,
                terms: 1,
            },
            c,
        }
    }

    /// Exports `method`'s last step.
    pub fn of<S: System + ?Sized>(method: &impl Integrator<S>) -> Self {
        let mut c = [[0.0; DENSE_TERMS]; M];
        let basis = method.export_dense(&mut c);
        Self { basis, c }
    }

    /// The value at `t`.
    #[inline]
    pub fn eval(&self, t: f64) -> [f64; M] {
        let b = self.basis;
        let mut out = [0.0; M];
        if b.h == 0.0 {
            for i in 0..M {
                out[i] = self.c[i][0];
            }
            return out;
        }
        let th = (t - b.t0) / b.h;
        let th1 = 1.0 - th;
        for i in 0..M {
            let c = &self.c[i];
            let mut v = c[b.terms - 1];
            for k in (0..b.terms - 1).rev() {
                v = c[k] + if k % 2 == 0 { th } else { th1 } * v;
            }
            out[i] = v;
        }
        out
    }

    /// The value and its time derivative at `t` (a point: derivative 0).
    #[inline]
    pub fn eval_with_derivative(&self, t: f64) -> ([f64; M], [f64; M]) {
        let b = self.basis;
        let mut val = [0.0; M];
        let mut der = [0.0; M];
        if b.h == 0.0 {
            for i in 0..M {
                val[i] = self.c[i][0];
            }
            return (val, der);
        }
        let th = (t - b.t0) / b.h;
        let th1 = 1.0 - th;
        for i in 0..M {
            let c = &self.c[i];
            let mut v = c[b.terms - 1];
            let mut dv = 0.0;
            for k in (0..b.terms - 1).rev() {
                // v_k = c_k + m v_{k+1}, m = θ (k even) or θ₁ (k odd), dm/dθ = ±1.
                let (m, dm) = if k % 2 == 0 { (th, 1.0) } else { (th1, -1.0) };
                dv = m * dv + dm * v;
                v = c[k] + m * v;
            }
            val[i] = v;
            der[i] = dv / b.h;
        }
        (val, der)
    }
}

/// Writes the cubic Hermite of `[y0, f0, y1, f1]` over a step of length `h` in the nested
/// form of [`DenseBasis`] (4 terms): `c0 = y0`, `c1 = Δ = y1 − y0`, `c2 = h f0 − Δ`,
/// `c3 = Δ − h f1 − c2` (Hairer's `CONTD5` without its fifth-order term).
pub(crate) fn hermite_nested(h: f64, ends: [&[f64]; 4], out: &mut [[f64; DENSE_TERMS]]) {
    let [y0, f0, y1, f1] = ends;
    for i in 0..out.len() {
        let ydiff = y1[i] - y0[i];
        let bspl = h * f0[i] - ydiff;
        out[i][0] = y0[i];
        out[i][1] = ydiff;
        out[i][2] = bspl;
        out[i][3] = ydiff - h * f1[i] - bspl;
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

#[cfg(test)]
mod export_tests {
    use super::{DenseStep, Integrator};
    use crate::integrators::catalogue::HarmonicOscillator;
    use crate::integrators::{
        Counters, Dop853, Dop853Options, Dopri5, Dopri5Options, Rk4, Rodas, RodasOptions,
        StormerVerlet, VerletOptions,
    };

    /// The exported continuous output is the one `dense` evaluates, to roundoff (Rodas'
    /// `CONTRO` is rewritten in the nested form: a few ulps), at the start point, after steps
    /// and after a restart inside a step (the step's output stays valid up to the restart).
    fn check(mut m: impl Integrator<HarmonicOscillator>) {
        let sys = HarmonicOscillator { omega: 3.0 };
        let mut ctr = Counters::default();
        m.start(&sys, 0.0, &[1.0, 0.5], &mut ctr).unwrap();
        let p = DenseStep::<2>::of(&m);
        assert_eq!(p.eval(0.0), [1.0, 0.5], "{}", m.name());
        let compare = |m: &dyn Fn(f64, &mut [f64]), p: &DenseStep<2>, a: f64, b: f64, name| {
            for k in 0..=8 {
                let t = a + (b - a) * k as f64 / 8.0;
                let mut out = [0.0; 2];
                m(t, &mut out);
                let e = p.eval(t);
                for i in 0..2 {
                    assert!(
                        (out[i] - e[i]).abs() < 1e-14,
                        "{name} t = {t}: {out:?} vs {e:?}"
                    );
                }
                // The derivative against a central difference of the value.
                let (_, d) = p.eval_with_derivative(t);
                let eps = 1e-6 * (b - a);
                let fd = |i: usize| (p.eval(t + eps)[i] - p.eval(t - eps)[i]) / (2.0 * eps);
                assert!((d[0] - fd(0)).abs() < 1e-6, "{name}: {} vs {}", d[0], fd(0));
            }
        };
        for _ in 0..3 {
            m.step(&sys, 10.0, &mut ctr).unwrap();
            let (a, b) = (m.t_prev(), m.t());
            compare(&|t, o| m.dense(t, o), &DenseStep::of(&m), a, b, m.name());
        }
        let (a, b) = (m.t_prev(), m.t());
        let mid = 0.5 * (a + b);
        let mut y = [0.0; 2];
        m.dense(mid, &mut y);
        m.restart(&sys, mid, &[y[0], -y[1]], &mut ctr).unwrap();
        compare(&|t, o| m.dense(t, o), &DenseStep::of(&m), a, mid, m.name());
    }

    #[test]
    fn export_matches_dense_for_every_method() {
        check(Dopri5::new(Dopri5Options::with_tolerances(1e-6, 1e-9)));
        check(Dop853::new(Dop853Options::with_tolerances(1e-6, 1e-9)));
        check(Dop853::new(Dop853Options {
            dense_output: false,
            ..Dop853Options::with_tolerances(1e-6, 1e-9)
        }));
        check(Rodas::new(RodasOptions::with_tolerances(1e-6, 1e-9)));
        check(Rk4::new(0.01));
        check(StormerVerlet::new(VerletOptions::new(0.01)));
    }
}
