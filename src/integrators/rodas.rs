//! Rodas4: the stiffly accurate, L-stable Rosenbrock method of order 4(3) with six stages and
//! an order-3 continuous output, following Hairer's `RODAS` (Hairer & Wanner, *Solving ODEs
//! II*, 2nd ed., §IV.7, and the Fortran code `rodas.f`, subroutine `ROCOEF`
//! with `METH = 1`, from which the coefficients below are transcribed).
//!
//! One step solves six linear systems with the one matrix `E = I/(hγ) − J`, `J = ∂f/∂y` at
//! the step's start (the system's [`System::jacobian`], or forward differences of its
//! right-hand side when it has none):
//!
//! ```text
//! E k_i = f(t + c_i h, y + Σ_{j<i} a_ij k_j) + Σ_{j<i} (c_ij/h) k_j + h d_i ∂f/∂t
//! y_new = y + Σ_{j≤4} a_5j k_j + k_5 + k_6        (stiffly accurate: the last stage)
//! err   = k_6                                       (the embedded solution is y_new − k_6)
//! ```
//!
//! The continuous output is `rodas.f`'s `CONTRO`:
//! `y(s) = (1 − s) y0 + s (y1 + (1 − s)(Σ h_2j k_j + s Σ h_3j k_j))`, `s = (t − t_prev)/h`.
//! Step control is `rodas.f`'s: the mixed RMS error norm of [`super::Dopri5`] (`atol +
//! rtol·max(|y0|, |y1|)`), `h_new = h / max(1/fac_max, min(1/fac_min, err^¼/safety))` and
//! Gustafsson's predictive controller on accepted steps. The Jacobian (and `∂f/∂t`) is formed
//! once per step and kept over its rejected attempts.

use super::adaptive::{HinitRows, StepControl};
use super::error::{check_finite, non_finite_attempt};
use super::method::{dispatch_dim, DenseBasis, Integrator, DENSE_TERMS, LANDING_SLACK};
use super::{Counters, IntegrationError, System, Tolerance};

// Coefficients of RODAS (rodas.f, ROCOEF, METH = 1), in the transformed form of HNW II
// (7.17'): `a_ij` multiply the stage increments in the stage arguments, `c_ij` enter the
// right-hand sides of the linear systems, `d_i` multiply `h ∂f/∂t`.
const GAMMA: f64 = 0.25;
const C2: f64 = 0.386;
const C3: f64 = 0.21;
const C4: f64 = 0.63;
const D1: f64 = 0.25;
const D2: f64 = -0.1043;
const D3: f64 = 0.1035;
const D4: f64 = -0.362_000_000_000_002_3e-1;
const A21: f64 = 1.544;
const A31: f64 = 0.946_678_528_081_582_6;
const A32: f64 = 0.255_701_169_898_328_4;
const A41: f64 = 0.331_482_518_706_852_1e1;
const A42: f64 = 0.289_612_401_597_220_1e1;
const A43: f64 = 0.998_641_913_997_781_7;
const A51: f64 = 0.122_122_450_922_664_1e1;
const A52: f64 = 0.601_913_448_128_862_9e1;
const A53: f64 = 0.125_370_833_293_208_7e2;
const A54: f64 = -0.687_886_036_105_895;
const C21: f64 = -5.6688;
const C31: f64 = -0.243_009_335_683_387_5e1;
const C32: f64 = -0.206_359_915_709_191_5;
const C41: f64 = -0.107_352_905_815_137_5;
const C42: f64 = -0.959_456_225_102_335_5e1;
const C43: f64 = -0.204_702_861_480_961_6e2;
const C51: f64 = 0.749_644_331_396_764_7e1;
const C52: f64 = -0.102_468_043_146_435_2e2;
const C53: f64 = -0.339_999_035_281_990_5e2;
const C54: f64 = 0.117_089_089_320_616e2;
const C61: f64 = 0.808_324_679_592_152_2e1;
const C62: f64 = -0.798_113_298_806_489_3e1;
const C63: f64 = -0.315_215_943_287_437_1e2;
const C64: f64 = 0.163_193_054_312_313_6e2;
const C65: f64 = -0.605_881_823_883_405_4e1;
// Dense output (rodas.f, D21…D35).
const H21: f64 = 0.101_262_350_834_458_6e2;
const H22: f64 = -0.748_799_587_761_016_7e1;
const H23: f64 = -0.348_009_186_155_574_7e2;
const H24: f64 = -0.799_277_170_756_882_3e1;
const H25: f64 = 0.102_513_772_329_566_2e1;
const H31: f64 = -0.676_280_339_280_125_3;
const H32: f64 = 0.608_771_465_168_001_5e1;
const H33: f64 = 0.164_308_432_089_247_8e2;
const H34: f64 = 0.247_672_251_141_838_6e2;
const H35: f64 = -0.659_438_912_571_687_2e1;

/// Settings of [`Rodas`]. Defaults are Hairer's (`rodas.f`) unless stated.
#[derive(Debug, Clone, PartialEq)]
pub struct RodasOptions {
    /// Relative tolerance (default [`super::DEFAULT_RTOL`], `1e-6`, as [`super::Dopri5Options`]).
    pub rtol: Tolerance,
    /// Absolute tolerance (default `rtol · ATOL_PER_RTOL` = `1e-9`, the project's convention).
    pub atol: Tolerance,
    /// First step (s); `None` selects it by Hairer's `HINIT` heuristic of Dopri5 with the
    /// exponent of an order-3 error estimate (`rodas.f` itself starts from `1e-6`).
    pub h0: Option<f64>,
    /// Largest step (s; default unbounded).
    pub h_max: f64,
    /// Smallest step (s) before [`IntegrationError::StepSizeTooSmall`] (default 0).
    pub h_min: f64,
    /// Safety factor of the controller (0.9, `WORK(4)`).
    pub safety: f64,
    /// Smallest step-size ratio `h_new/h` (0.2, `WORK(3)`).
    pub fac_min: f64,
    /// Largest step-size ratio `h_new/h` (6.0, `WORK(3)`).
    pub fac_max: f64,
    /// Gustafsson's predictive step-size controller on accepted steps (default on,
    /// `IWORK(2) = 1`); off: the classical controller.
    pub predictive: bool,
    /// The system does not depend on `t` explicitly: skip the forward difference of `∂f/∂t`
    /// (one right-hand side evaluation per step). Default `false`; a system that says it is
    /// autonomous ([`System::is_autonomous`], e.g. the grain's equations of motion) is
    /// treated so whatever this says.
    pub autonomous: bool,
    /// Fixed-step mode (no error control; every step accepted), as
    /// [`super::Dopri5Options::fixed_step`]: for convergence studies of the fourth-order
    /// solution; `None` (default) is the adaptive method.
    pub fixed_step: Option<f64>,
}

impl Default for RodasOptions {
    fn default() -> Self {
        Self {
            rtol: Tolerance::Scalar(super::DEFAULT_RTOL),
            atol: Tolerance::Scalar(super::DEFAULT_RTOL * super::ATOL_PER_RTOL),
            h0: None,
            h_max: f64::INFINITY,
            h_min: 0.0,
            safety: 0.9,
            fac_min: 0.2,
            fac_max: 6.0,
            predictive: true,
            autonomous: false,
            fixed_step: None,
        }
    }
}

impl RodasOptions {
    /// `rtol` with the project's default `atol = rtol · ATOL_PER_RTOL`.
    pub fn with_rtol(rtol: f64) -> Self {
        Self::with_tolerances(rtol, rtol * super::ATOL_PER_RTOL)
    }
    /// Scalar `rtol` and `atol`.
    pub fn with_tolerances(rtol: f64, atol: f64) -> Self {
        Self {
            rtol: Tolerance::Scalar(rtol),
            atol: Tolerance::Scalar(atol),
            ..Self::default()
        }
    }
    /// Fixed steps of `h` seconds (no error control).
    pub fn fixed(h: f64) -> Self {
        Self {
            fixed_step: Some(h),
            ..Self::default()
        }
    }
}

// Rows of the work array, each of length n, in one allocation. The continuous output has rows
// of its own (Y0, Y1, H2, H3), written only when a step is accepted, so a restart (which
// rewrites Y and F) leaves the last step's interpolant valid on [t_prev, t].
//   row 0        Y     the current state
//   row 1        F     f(t, y) at the current state
//   row 2        Y0    dense output: the start of the last accepted step
//   row 3        Y1    dense output: its end
//   rows 4, 5    H2,H3 dense output: Σ h_2j k_j and Σ h_3j k_j
//   rows 6..=11  K1…K6 the stages
//   row 12       YS    the stage argument, then the new state
//   row 13       FT    ∂f/∂t (forward difference), zero when autonomous
//   rows 14, 15  RTOL, ATOL
const Y: usize = 0;
const Y0: usize = 2;
const Y1: usize = 3;
const H2: usize = 4;
const H3: usize = 5;
const RTOL: usize = 14;
const ATOL: usize = 15;
const ROWS: usize = 16;

/// Splits the work array into its rows.
#[inline(always)]
fn rows(w: &mut [f64], n: usize) -> [&mut [f64]; ROWS] {
    let mut it = w.chunks_exact_mut(n);
    std::array::from_fn(|_| it.next().expect("work array sized at start"))
}

/// Hairer's Rodas4 with its continuous output. See the module docs.
///
/// Jacobians formed are counted in [`Counters::jacobian_evals`] (the finite differences'
/// right-hand side evaluations in [`Counters::rhs_evals`]); work beyond [`Counters`]:
/// [`Rodas::finite_difference_jacobians`] and [`Rodas::decompositions`] (LU factorisations of
/// `I/(hγ) − J`). Nothing is allocated after [`Integrator::start`].
#[derive(Debug)]
pub struct Rodas {
    opts: RodasOptions,
    n: usize,
    t: f64,
    t_prev: f64,
    h: f64,
    h_used: f64,
    reject: bool,
    first: bool,
    n_accepted: u64,
    h_acc: f64,
    err_acc: f64,
    fd_jacobians: u64,
    decompositions: u64,
    w: Vec<f64>,
    jac: Vec<f64>,
    lu: Vec<f64>,
    piv: Vec<usize>,
}

crate::clone_reusing!(impl for Rodas {
    opts,
    n,
    t,
    t_prev,
    h,
    h_used,
    reject,
    first,
    n_accepted,
    h_acc,
    err_acc,
    fd_jacobians,
    decompositions,
    w,
    jac,
    lu,
    piv,
});

impl Rodas {
    /// A Rodas with the given settings (checked at `start`).
    pub fn new(opts: RodasOptions) -> Self {
        Self {
            opts,
            n: 0,
            t: 0.0,
            t_prev: 0.0,
            h: 0.0,
            h_used: 0.0,
            reject: false,
            first: true,
            n_accepted: 0,
            h_acc: 0.0,
            err_acc: 1e-2,
            fd_jacobians: 0,
            decompositions: 0,
            w: Vec::new(),
            jac: Vec::new(),
            lu: Vec::new(),
            piv: Vec::new(),
        }
    }

    /// The settings.
    pub fn options(&self) -> &RodasOptions {
        &self.opts
    }

    /// The step size of the last accepted step.
    pub fn last_step_size(&self) -> f64 {
        self.h_used
    }

    /// Of the Jacobians formed ([`Counters::jacobian_evals`]), those formed by forward differences because the system's
    /// [`System::jacobian`] returned `false`.
    pub fn finite_difference_jacobians(&self) -> u64 {
        self.fd_jacobians
    }

    /// LU factorisations of `I/(hγ) − J` since construction (one per step attempt).
    pub fn decompositions(&self) -> u64 {
        self.decompositions
    }

    /// Takes over at `(t, y)` from another method ([`super::Auto`]'s switch): the state, its
    /// derivative, a fresh controller and a zero-length last step at `(t, y)`; the first step
    /// is `min(HINIT, h_hint)`. Requires [`Integrator::start`] to have sized the buffers (no
    /// allocation here).
    pub(crate) fn switch_in<S: System + ?Sized>(
        &mut self,
        sys: &S,
        t: f64,
        y: &[f64],
        h_hint: Option<f64>,
        ctr: &mut Counters,
    ) -> Result<(), IntegrationError> {
        self.reinit(sys, t, y, ctr)?;
        let n = self.n;
        self.w[Y0 * n..(Y0 + 1) * n].copy_from_slice(y);
        self.w[Y1 * n..(Y1 + 1) * n].copy_from_slice(y);
        self.t_prev = t;
        self.h_used = 0.0;
        let h = self.initial_step(sys, ctr);
        self.h = h_hint.map_or(h, |hh| h.min(hh));
        Ok(())
    }

    /// An estimate of the spectral radius of the Jacobian of the last step (formed at its
    /// start): power iteration `ρ ≈ (‖J¹⁶v‖/‖J⁴v‖)^(1/12)` from the fixed vector
    /// `v_i = 1/(i + 1)` (deterministic; the first four products let the dominant eigenvalues
    /// emerge, the geometric mean of the twelve after them averages out the rotation of a
    /// complex pair). `a`, `b`: scratch of length `dim`. 0 before the first step.
    pub(crate) fn spectral_radius(&self, a: &mut [f64], b: &mut [f64]) -> f64 {
        let n = self.n;
        for (i, v) in a.iter_mut().enumerate() {
            *v = 1.0 / (i + 1) as f64;
        }
        let mut log_growth = 0.0;
        for it in 0..16 {
            let mut norm = 0.0;
            for i in 0..n {
                let row = &self.jac[i * n..(i + 1) * n];
                let s: f64 = row.iter().zip(a.iter()).map(|(j, v)| j * v).sum();
                b[i] = s;
                norm += s * s;
            }
            let norm = norm.sqrt();
            if !(norm > 0.0 && norm.is_finite()) {
                return if norm == 0.0 { 0.0 } else { f64::INFINITY };
            }
            let norm_a = a.iter().map(|v| v * v).sum::<f64>().sqrt();
            if it >= 4 {
                log_growth += (norm / norm_a).ln();
            }
            for i in 0..n {
                a[i] = b[i] / norm;
            }
        }
        (log_growth / 12.0).exp()
    }

    fn row(&self, r: usize) -> &[f64] {
        &self.w[r * self.n..(r + 1) * self.n]
    }

    fn validate(&self) -> Result<(), IntegrationError> {
        let o = &self.opts;
        super::adaptive::check_step_control(StepControl {
            h_max: o.h_max,
            h_min: o.h_min,
            h0: o.h0,
            fixed_step: o.fixed_step,
            safety: o.safety,
            fac_min: o.fac_min,
            fac_max: o.fac_max,
        })
    }

    /// Hairer's initial step (`HINIT` of dopri5.f) with the exponent of an error estimate of
    /// order 3 (local error `O(h⁴)`), from the current state and `F`; uses `YS` and `K1` as
    /// scratch (the continuous output does not read them).
    fn initial_step<S: System + ?Sized>(&mut self, sys: &S, ctr: &mut Counters) -> f64 {
        let n = self.n;
        let t = self.t;
        let h_max = self.opts.h_max;
        let r = rows(&mut self.w, n);
        let [y, f, _, _, _, _, k1, _, _, _, _, _, ys, _, rtol, atol] = r;
        super::adaptive::initial_step(
            sys,
            t,
            HinitRows {
                y,
                f,
                rtol,
                atol,
                y1: ys,
                f1: k1,
            },
            4,
            h_max,
            ctr,
        )
    }

    /// Moves to `(t, y)`: state, derivative, controller memory. Leaves the continuous output's
    /// rows alone.
    fn reinit<S: System + ?Sized>(
        &mut self,
        sys: &S,
        t: f64,
        y: &[f64],
        ctr: &mut Counters,
    ) -> Result<(), IntegrationError> {
        check_finite(t, y)?;
        let n = self.n;
        self.t = t;
        let [yr, f, ..] = rows(&mut self.w, n);
        yr.copy_from_slice(y);
        sys.rhs(t, yr, f);
        ctr.rhs_evals += 1;
        self.reject = false;
        self.first = true;
        self.n_accepted = 0;
        check_finite(t, f)
    }

    /// The Jacobian at the current point into `jac` (analytic, or forward differences with
    /// `rodas.f`'s increment `√(eps·max(1e-5, |y_j|))`), and `∂f/∂t` into `FT` (forward
    /// difference with `√(eps·max(1e-5, |t|))`, or zero when autonomous).
    fn form_jacobian<S: System + ?Sized>(&mut self, sys: &S, ctr: &mut Counters) {
        let n = self.n;
        let t = self.t;
        let [y, f, _, _, _, _, k1, _, _, _, _, _, ys, ft, ..] = rows(&mut self.w, n);
        ctr.jacobian_evals += 1;
        if !sys.jacobian(t, y, &mut self.jac) {
            self.fd_jacobians += 1;
            ys.copy_from_slice(y);
            for j in 0..n {
                let delta = (f64::EPSILON * y[j].abs().max(1e-5)).sqrt();
                ys[j] = y[j] + delta;
                let delta = ys[j] - y[j]; // the increment actually represented
                sys.rhs(t, ys, k1);
                for i in 0..n {
                    self.jac[i * n + j] = (k1[i] - f[i]) / delta;
                }
                ys[j] = y[j];
            }
            ctr.rhs_evals += n as u64;
        }
        if self.opts.autonomous || sys.is_autonomous() {
            ft.fill(0.0);
        } else {
            let delta = (f64::EPSILON * t.abs().max(1e-5)).sqrt();
            sys.rhs(t + delta, y, ft);
            ctr.rhs_evals += 1;
            let delta = (t + delta) - t;
            for i in 0..n {
                ft[i] = (ft[i] - f[i]) / delta;
            }
        }
    }
}

/// LU factorisation with partial pivoting of the row-major `n × n` matrix `a`, in place
/// (unit lower factor below the diagonal); `false` if a pivot is zero (singular).
#[inline(always)]
fn lu_factor(a: &mut [f64], piv: &mut [usize], n: usize) -> bool {
    for k in 0..n {
        let mut p = k;
        let mut best = a[k * n + k].abs();
        for i in k + 1..n {
            let v = a[i * n + k].abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        piv[k] = p;
        if !(best > 0.0) {
            return false;
        }
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
        }
        let inv = 1.0 / a[k * n + k];
        for i in k + 1..n {
            let l = a[i * n + k] * inv;
            a[i * n + k] = l;
            if l != 0.0 {
                for j in k + 1..n {
                    a[i * n + j] -= l * a[k * n + j];
                }
            }
        }
    }
    true
}

/// Solves `A x = b` in place from [`lu_factor`]'s output.
#[inline(always)]
fn lu_solve(a: &[f64], piv: &[usize], b: &mut [f64], n: usize) {
    for k in 0..n {
        b.swap(k, piv[k]);
    }
    for i in 1..n {
        let mut s = b[i];
        for j in 0..i {
            s -= a[i * n + j] * b[j];
        }
        b[i] = s;
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for j in i + 1..n {
            s -= a[i * n + j] * b[j];
        }
        b[i] = s / a[i * n + i];
    }
}

impl<S: System + ?Sized> Integrator<S> for Rodas {
    fn name(&self) -> &'static str {
        "rodas"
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
        self.validate()?;
        let n = y.len();
        if n == 0 {
            return Err(IntegrationError::InvalidSetting {
                field: "dim",
                value: "0".into(),
                reason: "rodas needs a state of at least one component",
            });
        }
        let (mut rtol, mut atol) = (Vec::new(), Vec::new());
        self.opts.rtol.expand(n, "rtol", &mut rtol)?;
        self.opts.atol.expand(n, "atol", &mut atol)?;
        if rtol.iter().zip(&atol).any(|(r, a)| *r == 0.0 && *a == 0.0) {
            return Err(IntegrationError::InvalidSetting {
                field: "rtol/atol",
                value: "0/0".into(),
                reason: "rtol and atol cannot both be zero for a component",
            });
        }
        self.n = n;
        self.w.clear();
        self.w.resize(ROWS * n, 0.0);
        self.w[RTOL * n..(RTOL + 1) * n].copy_from_slice(&rtol);
        self.w[ATOL * n..(ATOL + 1) * n].copy_from_slice(&atol);
        self.jac.clear();
        self.jac.resize(n * n, 0.0);
        self.lu.clear();
        self.lu.resize(n * n, 0.0);
        self.piv.clear();
        self.piv.resize(n, 0);
        self.reinit(sys, t, y, ctr)?;
        // A zero-length "last step" at the start point.
        self.w[Y0 * n..(Y0 + 1) * n].copy_from_slice(y);
        self.w[Y1 * n..(Y1 + 1) * n].copy_from_slice(y);
        self.t_prev = t;
        self.h_used = 0.0;
        self.h = match (self.opts.fixed_step, self.opts.h0) {
            (Some(h), _) => h,
            (None, Some(h0)) => h0.min(self.opts.h_max),
            (None, None) => self.initial_step(sys, ctr),
        };
        Ok(())
    }

    /// As [`super::Dopri5`]: after a reset the derivative jumps, so the next step is
    /// `min(h_previous, HINIT at the new state)`; the predictive controller's memory is
    /// cleared and the Jacobian is formed afresh (as on every step).
    fn restart(
        &mut self,
        sys: &S,
        t: f64,
        y: &[f64],
        ctr: &mut Counters,
    ) -> Result<(), IntegrationError> {
        self.reinit(sys, t, y, ctr)?;
        if self.opts.fixed_step.is_none() {
            let h = self.initial_step(sys, ctr);
            self.h = self.h.min(h);
        }
        Ok(())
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
        self.t_prev
    }

    /// `CONTRO` of rodas.f: `y(s) = (1 − s) y0 + s (y1 + (1 − s)(h2 + s h3))`.
    fn dense(&self, t: f64, out: &mut [f64]) {
        let n = self.n;
        if self.h_used == 0.0 {
            out.copy_from_slice(self.row(Y));
            return;
        }
        let s = (t - self.t_prev) / self.h_used;
        let s1 = 1.0 - s;
        let w = &self.w;
        let r = |row: usize, i: usize| w[row * n + i];
        for i in 0..n {
            out[i] = s1 * r(Y0, i) + s * (r(Y1, i) + s1 * (r(H2, i) + s * r(H3, i)));
        }
    }

    /// `CONTRO` rewritten in the nested form: `(1 − s) y0 + s (y1 + …)` is
    /// `y0 + s ((y1 − y0) + (1 − s)(h2 + s h3))`.
    fn export_dense(&self, out: &mut [[f64; DENSE_TERMS]]) -> DenseBasis {
        let n = self.n;
        let w = &self.w;
        let r = |row: usize, i: usize| w[row * n + i];
        if self.h_used == 0.0 {
            for (i, o) in out.iter_mut().enumerate() {
                o[0] = r(Y, i);
            }
            return DenseBasis {
                t0: self.t,
                h: 0.0,
                terms: 1,
            };
        }
        for (i, o) in out.iter_mut().enumerate() {
            o[0] = r(Y0, i);
            o[1] = r(Y1, i) - r(Y0, i);
            o[2] = r(H2, i);
            o[3] = r(H3, i);
        }
        DenseBasis {
            t0: self.t_prev,
            h: self.h_used,
            terms: 4,
        }
    }

    fn next_step_size(&self) -> f64 {
        self.h
    }
    fn is_fixed_step(&self) -> bool {
        self.opts.fixed_step.is_some()
    }
}

impl Rodas {
    /// The step for dimension `N` (`N = 0`: the runtime dimension).
    #[inline(always)]
    fn step_n<const N: usize, S: System + ?Sized>(
        &mut self,
        sys: &S,
        t_limit: f64,
        ctr: &mut Counters,
    ) -> Result<(), IntegrationError> {
        let n = if N == 0 { self.n } else { N };
        let fac1 = 1.0 / self.opts.fac_min;
        let fac2 = 1.0 / self.opts.fac_max;
        let safe = self.opts.safety;
        self.form_jacobian(sys, ctr);
        let mut non_finite = None;
        loop {
            let mut h = self.h;
            let t = self.t;
            if 0.1 * h.abs() <= t.abs() * f64::EPSILON || h < self.opts.h_min {
                if let Some(e) = non_finite {
                    return Err(e);
                }
                return Err(IntegrationError::StepSizeTooSmall {
                    t,
                    h,
                    h_min: self.opts.h_min,
                });
            }
            let last = t + LANDING_SLACK * h >= t_limit;
            if last {
                h = t_limit - t;
            }
            let t1 = if last { t_limit } else { t + h };

            // E = I/(hγ) − J.
            let fac = 1.0 / (h * GAMMA);
            let lu = &mut self.lu[..n * n];
            for (e, j) in lu.iter_mut().zip(&self.jac[..n * n]) {
                *e = -j;
            }
            for i in 0..n {
                lu[i * n + i] += fac;
            }
            self.decompositions += 1;
            if !lu_factor(lu, &mut self.piv[..n], n) {
                if self.opts.fixed_step.is_some() {
                    return Err(IntegrationError::InvalidSetting {
                        field: "fixed_step",
                        value: h.to_string(),
                        reason: "I/(hγ) − J is singular at this step: choose another step",
                    });
                }
                // rodas.f, label 80: a singular matrix halves the step.
                self.h = 0.5 * h;
                self.reject = true;
                ctr.steps_rejected += 1;
                continue;
            }
            let lu = &self.lu[..n * n];
            let piv = &self.piv[..n];
            let [y, f, _, _, _, _, k1, k2, k3, k4, k5, k6, ys, ft, rtol, atol] =
                rows(&mut self.w, n);
            let (hd1, hd2, hd3, hd4) = (h * D1, h * D2, h * D3, h * D4);
            let (hc21, hc31, hc32) = (C21 / h, C31 / h, C32 / h);
            let (hc41, hc42, hc43) = (C41 / h, C42 / h, C43 / h);
            let (hc51, hc52, hc53, hc54) = (C51 / h, C52 / h, C53 / h, C54 / h);
            let (hc61, hc62, hc63, hc64, hc65) = (C61 / h, C62 / h, C63 / h, C64 / h, C65 / h);
            // Stage 1.
            for i in 0..n {
                k1[i] = f[i] + hd1 * ft[i];
            }
            lu_solve(lu, piv, k1, n);
            // Stage 2.
            for i in 0..n {
                ys[i] = y[i] + A21 * k1[i];
            }
            sys.rhs(t + C2 * h, ys, k2);
            for i in 0..n {
                k2[i] += hc21 * k1[i] + hd2 * ft[i];
            }
            lu_solve(lu, piv, k2, n);
            // Stage 3.
            for i in 0..n {
                ys[i] = y[i] + A31 * k1[i] + A32 * k2[i];
            }
            sys.rhs(t + C3 * h, ys, k3);
            for i in 0..n {
                k3[i] += hc31 * k1[i] + hc32 * k2[i] + hd3 * ft[i];
            }
            lu_solve(lu, piv, k3, n);
            // Stage 4.
            for i in 0..n {
                ys[i] = y[i] + A41 * k1[i] + A42 * k2[i] + A43 * k3[i];
            }
            sys.rhs(t + C4 * h, ys, k4);
            for i in 0..n {
                k4[i] += hc41 * k1[i] + hc42 * k2[i] + hc43 * k3[i] + hd4 * ft[i];
            }
            lu_solve(lu, piv, k4, n);
            // Stage 5 (c5 = 1, d5 = 0).
            for i in 0..n {
                ys[i] = y[i] + A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i];
            }
            sys.rhs(t1, ys, k5);
            for i in 0..n {
                k5[i] += hc51 * k1[i] + hc52 * k2[i] + hc53 * k3[i] + hc54 * k4[i];
            }
            lu_solve(lu, piv, k5, n);
            // Stage 6, the embedded solution's correction (c6 = 1, d6 = 0).
            for i in 0..n {
                ys[i] += k5[i];
            }
            sys.rhs(t1, ys, k6);
            for i in 0..n {
                k6[i] += hc61 * k1[i] + hc62 * k2[i] + hc63 * k3[i] + hc64 * k4[i] + hc65 * k5[i];
            }
            lu_solve(lu, piv, k6, n);
            ctr.rhs_evals += 5;
            // The new state and the error estimate (its last increment).
            let mut err = 0.0;
            for i in 0..n {
                ys[i] += k6[i];
                let sk = atol[i] + rtol[i] * y[i].abs().max(ys[i].abs());
                err += (k6[i] / sk) * (k6[i] / sk);
            }
            let err = (err / n as f64).sqrt();

            if let Some(dt) = self.opts.fixed_step {
                check_finite(t1, ys)?;
                self.accept::<N, S>(sys, t, t1, h, ctr)?;
                self.h = dt;
                return Ok(());
            }

            non_finite = non_finite_attempt(t1, err, &[ys]);
            // rodas.f's controller.
            let fac = fac2.max(fac1.min(err.powf(0.25) / safe));
            let mut h_new = h / fac;
            if err <= 1.0 {
                check_finite(t1, ys)?;
                if self.opts.predictive {
                    if self.n_accepted >= 1 {
                        let facgus =
                            (self.h_acc / h) * (err * err / self.err_acc).powf(0.25) / safe;
                        let facgus = fac2.max(fac1.min(facgus));
                        h_new = h / fac.max(facgus);
                    }
                    self.h_acc = h;
                    self.err_acc = err.max(1e-2);
                }
                self.accept::<N, S>(sys, t, t1, h, ctr)?;
                h_new = h_new.min(self.opts.h_max);
                if self.reject {
                    h_new = h_new.min(h);
                }
                self.reject = false;
                self.first = false;
                self.h = h_new;
                return Ok(());
            }
            // Rejected (also when err is NaN: f64::min drops the NaN, so h shrinks by fac_min).
            self.h = if self.first { 0.1 * h } else { h_new };
            self.reject = true;
            ctr.steps_rejected += 1;
        }
    }

    /// Accepts the step just computed: the continuous output's rows, the new state and its
    /// derivative.
    #[inline(always)]
    fn accept<const N: usize, S: System + ?Sized>(
        &mut self,
        sys: &S,
        t: f64,
        t1: f64,
        h: f64,
        ctr: &mut Counters,
    ) -> Result<(), IntegrationError> {
        let n = if N == 0 { self.n } else { N };
        let [y, f, y0, y1, h2, h3, k1, k2, k3, k4, k5, _, ys, ..] = rows(&mut self.w, n);
        for i in 0..n {
            y0[i] = y[i];
            y1[i] = ys[i];
            h2[i] = H21 * k1[i] + H22 * k2[i] + H23 * k3[i] + H24 * k4[i] + H25 * k5[i];
            h3[i] = H31 * k1[i] + H32 * k2[i] + H33 * k3[i] + H34 * k4[i] + H35 * k5[i];
            y[i] = ys[i];
        }
        sys.rhs(t1, y, f);
        ctr.rhs_evals += 1;
        self.t_prev = t;
        self.t = t1;
        self.h_used = h;
        self.n_accepted += 1;
        ctr.steps_accepted += 1;
        check_finite(t1, f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The transformed coefficients `(a_ij, c_ij, m_i)` of rodas.f back in the original form
    /// of HNW II (7.4): `Γ = (I/γ − C)⁻¹`, `α = A Γ`, `b = m Γ` (HNW II (7.17')).
    /// Returns (α, β = α + Γ, b) as 6×6 arrays.
    #[allow(clippy::type_complexity)]
    fn original_form() -> ([[f64; 6]; 6], [[f64; 6]; 6], [f64; 6]) {
        let a: [[f64; 6]; 6] = [
            [0.0; 6],
            [A21, 0.0, 0.0, 0.0, 0.0, 0.0],
            [A31, A32, 0.0, 0.0, 0.0, 0.0],
            [A41, A42, A43, 0.0, 0.0, 0.0],
            [A51, A52, A53, A54, 0.0, 0.0],
            [A51, A52, A53, A54, 1.0, 0.0],
        ];
        let c: [[f64; 6]; 6] = [
            [0.0; 6],
            [C21, 0.0, 0.0, 0.0, 0.0, 0.0],
            [C31, C32, 0.0, 0.0, 0.0, 0.0],
            [C41, C42, C43, 0.0, 0.0, 0.0],
            [C51, C52, C53, C54, 0.0, 0.0],
            [C61, C62, C63, C64, C65, 0.0],
        ];
        let m = [A51, A52, A53, A54, 1.0, 1.0];
        // Γ⁻¹ = I/γ − C is lower triangular: invert it column by column.
        let mut ginv = [[0.0; 6]; 6];
        for i in 0..6 {
            for j in 0..6 {
                ginv[i][j] = if i == j { 1.0 / GAMMA } else { -c[i][j] };
            }
        }
        let mut g = [[0.0; 6]; 6];
        for j in 0..6 {
            for i in j..6 {
                let mut s = if i == j { 1.0 } else { 0.0 };
                for k in j..i {
                    s -= ginv[i][k] * g[k][j];
                }
                g[i][j] = s / ginv[i][i];
            }
        }
        let mut alpha = [[0.0; 6]; 6];
        let mut beta = [[0.0; 6]; 6];
        let mut b = [0.0; 6];
        for i in 0..6 {
            for j in 0..6 {
                alpha[i][j] = (0..6).map(|k| a[i][k] * g[k][j]).sum();
            }
        }
        for j in 0..6 {
            b[j] = (0..6).map(|k| m[k] * g[k][j]).sum();
        }
        for i in 0..6 {
            for j in 0..i {
                beta[i][j] = alpha[i][j] + g[i][j];
            }
        }
        (alpha, beta, b)
    }

    /// The coefficients satisfy the order conditions of a Rosenbrock method up to order 4
    /// (HNW II §IV.7, Table 7.1), the nodes `c_i = Σ_j α_ij` are rodas.f's
    /// `C2, C3, C4, 1, 1`, and `d_i = Σ_j γ_ij` (diagonal included) are its `D1…D4, 0, 0`.
    #[test]
    fn coefficients_satisfy_the_order_conditions() {
        let (alpha, beta, b) = original_form();
        let g = GAMMA;
        let ai: Vec<f64> = (0..6).map(|i| alpha[i].iter().sum()).collect();
        let bi: Vec<f64> = (0..6).map(|i| beta[i].iter().sum()).collect();
        let close = |x: f64, y: f64, what: &str| {
            assert!((x - y).abs() < 1e-12, "{what}: {x} vs {y}");
        };
        for (i, c) in [0.0, C2, C3, C4, 1.0, 1.0].iter().enumerate() {
            close(ai[i], *c, &format!("c_{}", i + 1));
        }
        // γ_i = β_i − α_i + γ (the diagonal γ_ii = γ).
        for (i, d) in [D1, D2, D3, D4, 0.0, 0.0].iter().enumerate() {
            close(bi[i] - ai[i] + g, *d, &format!("d_{}", i + 1));
        }
        let sum1 = |f: &dyn Fn(usize) -> f64| (0..6).map(f).sum::<f64>();
        close(sum1(&|j| b[j]), 1.0, "order 1");
        close(sum1(&|j| b[j] * bi[j]), 0.5 - g, "order 2");
        close(sum1(&|j| b[j] * ai[j] * ai[j]), 1.0 / 3.0, "order 3a");
        let bb = |j: usize| sum1(&|k| beta[j][k] * bi[k]);
        close(sum1(&|j| b[j] * bb(j)), 1.0 / 6.0 - g + g * g, "order 3b");
        close(sum1(&|j| b[j] * ai[j].powi(3)), 0.25, "order 4a");
        close(
            sum1(&|j| b[j] * ai[j] * sum1(&|k| alpha[j][k] * bi[k])),
            1.0 / 8.0 - g / 3.0,
            "order 4b",
        );
        close(
            sum1(&|j| b[j] * sum1(&|k| beta[j][k] * ai[k] * ai[k])),
            1.0 / 12.0 - g / 3.0,
            "order 4c",
        );
        close(
            sum1(&|j| b[j] * sum1(&|k| beta[j][k] * bb(k))),
            1.0 / 24.0 - g / 2.0 + 1.5 * g * g - g * g * g,
            "order 4d",
        );
    }

    /// The hand-written LU with partial pivoting solves a system that needs a row swap.
    #[test]
    fn lu_solves_with_pivoting() {
        let mut a = [0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0];
        let x = [1.0, -2.0, 3.0];
        let a0 = a;
        let mut b: Vec<f64> = (0..3)
            .map(|i| (0..3).map(|j| a0[i * 3 + j] * x[j]).sum())
            .collect();
        let mut piv = [0; 3];
        assert!(lu_factor(&mut a, &mut piv, 3));
        lu_solve(&a, &piv, &mut b, 3);
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-14, "{b:?}");
        }
        let mut s = [1.0, 2.0, 2.0, 4.0];
        assert!(!lu_factor(&mut s, &mut piv[..2], 2));
    }
}
