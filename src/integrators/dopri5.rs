//! Adaptive Dormand–Prince 5(4) (Dormand & Prince 1980), following Hairer's `DOPRI5`
//! (Hairer, Nørsett & Wanner, *Solving ODEs I*, 2nd ed., §II.4–II.6 and the Fortran code):
//! FSAL, the mixed error norm, the PI step-size controller (by default with Gustafsson's
//! predictive term and safety 0.85, see [`Dopri5Options`]), the initial-step heuristic,
//! Shampine's fourth-order dense output and the stiffness test as a diagnostic.

use std::sync::Arc;

use super::adaptive::{
    pi_control, HinitRows, PiGains, PiMemory, StepControl, LN_ERR_ACC_MIN, LN_FACOLD_MIN,
};
use super::error::{check_finite, non_finite_attempt};
use super::method::{dispatch_dim, DenseBasis, Integrator, DENSE_TERMS, LANDING_SLACK};
use super::{Counters, IntegrationError, System};

// Butcher tableau of DOPRI5 (Hairer's dopri5.f, CDOPRI).
const C2: f64 = 0.2;
const C3: f64 = 0.3;
const C4: f64 = 0.8;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 0.2;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Error coefficients: 5th-order weights minus the embedded 4th-order ones.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Shampine's dense output (Hairer's dopri5.f, D1..D7).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// A tolerance: one value for every component, or one per component.
#[derive(Debug, Clone, PartialEq)]
pub enum Tolerance {
    /// The same value for every component.
    Scalar(f64),
    /// One value per component (length must equal the system's dimension).
    PerComponent(Vec<f64>),
}

impl From<f64> for Tolerance {
    fn from(v: f64) -> Self {
        Tolerance::Scalar(v)
    }
}

impl Tolerance {
    /// One value per component, checked finite and `>= 0`, into `out` (its buffer reused);
    /// `field` names the setting in the error. Shared by every adaptive method.
    pub(crate) fn expand(
        &self,
        n: usize,
        field: &'static str,
        out: &mut Vec<f64>,
    ) -> Result<(), IntegrationError> {
        out.clear();
        match self {
            Tolerance::Scalar(v) => out.resize(n, *v),
            Tolerance::PerComponent(v) => {
                if v.len() != n {
                    return Err(IntegrationError::InvalidSetting {
                        field,
                        value: format!("{} components", v.len()),
                        reason: "a per-component tolerance needs one value per state component",
                    });
                }
                out.extend_from_slice(v)
            }
        }
        if out.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(IntegrationError::InvalidSetting {
                field,
                value: format!("{self:?}"),
                reason: "tolerances must be finite and >= 0",
            });
        }
        Ok(())
    }
}

/// Settings of [`Dopri5`]. Defaults are Hairer's (`dopri5.f`) unless stated; the step-size
/// controller is not: it is Gustafsson's predictive controller with safety 0.85 (Hairer's PI
/// controller alone, [`Dopri5Options::hairer_controller`], rejected 20 % of the attempts on a
/// grain's approach to the bed; `tests/kinks.rs`, `docs/model.md` §1.5).
#[derive(Debug, Clone, PartialEq)]
pub struct Dopri5Options {
    /// Relative tolerance (default `1e-6`).
    pub rtol: Tolerance,
    /// Absolute tolerance (default `1e-9`, i.e. `rtol · 1e-3`, the project's convention).
    pub atol: Tolerance,
    /// First step; `None` selects it by Hairer's heuristic (`HINIT`).
    pub h0: Option<f64>,
    /// Largest step (default: unbounded).
    pub h_max: f64,
    /// Smallest step before [`IntegrationError::StepSizeTooSmall`] (default 0: only the
    /// resolution of `t` limits it).
    pub h_min: f64,
    /// Safety factor of the controller (0.85; Hairer's dopri5.f has 0.9). Measured on one C-3
    /// grain over 200 s at rtol 1e-6 with the predictive controller: 0.9 rejects 6.6 % of the
    /// attempts (131.7 RHS per hop), 0.85 4.6 % (136.5), 0.8 3.9 % (144.7); Hairer's PI
    /// controller at 0.9: 20.0 % (150.0).
    pub safety: f64,
    /// Smallest step-size ratio `h_new/h` (0.2).
    pub fac_min: f64,
    /// Largest step-size ratio `h_new/h` (10).
    pub fac_max: f64,
    /// PI-controller exponent β (0.04; 0 gives the classical controller).
    pub beta: f64,
    /// Gustafsson's predictive step-size controller on accepted steps (as `rodas.f`'s,
    /// `IWORK(2) = 1` there): `h_new = h / max(fac, facgus)`, `facgus = (h_old/h)·(err²/
    /// err_old)^{1/5}/safety`, which shrinks the step ahead of an error that grows from step
    /// to step (a grain's approach to the bed). Default on (Hairer's dopri5.f has none; see
    /// [`Dopri5Options::hairer_controller`]).
    pub predictive: bool,
    /// Run Hairer's stiffness test on every accepted step and count flags (default on).
    pub stiffness_test: bool,
    /// Fixed-step mode (no error control; every step accepted). For convergence studies of
    /// the fifth-order solution; `None` (default) is the adaptive method.
    pub fixed_step: Option<f64>,
}

impl Default for Dopri5Options {
    fn default() -> Self {
        Self {
            rtol: Tolerance::Scalar(super::DEFAULT_RTOL),
            atol: Tolerance::Scalar(super::DEFAULT_RTOL * super::ATOL_PER_RTOL),
            h0: None,
            h_max: f64::INFINITY,
            h_min: 0.0,
            safety: 0.85,
            fac_min: 0.2,
            fac_max: 10.0,
            beta: 0.04,
            predictive: true,
            stiffness_test: true,
            fixed_step: None,
        }
    }
}

impl Dopri5Options {
    /// `rtol` with the project's default `atol = rtol · 1e-3`.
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
    /// The same settings with Hairer's step-size controller of `dopri5.f` (PI, β = 0.04,
    /// safety 0.9, no predictive term): the default before issue 15, which reproduces the
    /// Fortran code's step sequence.
    pub fn hairer_controller(self) -> Self {
        Self {
            safety: 0.9,
            beta: 0.04,
            predictive: false,
            ..self
        }
    }
}

// Rows of the work array, each of length n, in one allocation. The first `LEAN_ROWS` are what
// continuing from the current point needs (a checkpoint between steps copies only those: the
// state; `F` is recomputed from it, `Dopri5::f_stale`), the next ones through `Y1` the
// continuous output of the last step. The stage `K2` and the sixth stage's argument `YSTI`
// (stiffness test) are read only within a step, and live outside the method: on the stack for
// a dimension known at compile time, in a per-thread buffer otherwise (`STAGE_SCRATCH`).
// Memory (issue 12): 64 B less in each grain's live solver of a many-grain world. (The
// tolerances, per component, are shared: `Dopri5::tol`.)
const Y: usize = 0; // current state
                    // Row 1, F: f(t, y) at the current state (FSAL).
const Y0: usize = 2; // state at the start of the last accepted step
const K1: usize = 3; // first stage of the last step; K3..K7 are rows 4..=8 (`K1 + j - 2`)
const Y1: usize = 9; // stage argument, then the new state of the last step
const ROWS: usize = 10;
/// Rows a checkpoint between steps keeps: the state (its derivative `F = f(t, y)` is
/// recomputed before the next step, `Dopri5::f_stale`).
const LEAN_ROWS: usize = 1;

thread_local! {
    /// `K2` and `YSTI` of a step of runtime dimension (and `HINIT`'s scratch), taken out for
    /// the step and put back after it (a nested solve on the same thread takes an empty one).
    static STAGE_SCRATCH: std::cell::Cell<Vec<f64>> = const { std::cell::Cell::new(Vec::new()) };
}

/// `f` on two scratch rows of length `n` (`K2`, `YSTI`): [`STAGE_SCRATCH`]'s buffer. Their
/// values on entry are whatever an earlier step left: every use writes before it reads.
fn with_stage_scratch<R>(n: usize, f: impl FnOnce(&mut [f64], &mut [f64]) -> R) -> R {
    let mut v = STAGE_SCRATCH.take();
    if v.len() < 2 * n {
        v.resize(2 * n, 0.0);
    }
    let (a, b) = v[..2 * n].split_at_mut(n);
    let r = f(a, b);
    STAGE_SCRATCH.set(v);
    r
}

thread_local! {
    /// The tolerances expanded last on this thread (the grains of a world have the same, and
    /// so do the solves of a benchmark one after the other). Held, not weak: one vector of
    /// `2n` values per thread, and a solve that follows a dropped one allocates none.
    static LAST_TOL: std::cell::RefCell<Option<Arc<Vec<f64>>>> =
        const { std::cell::RefCell::new(None) };
    /// The settings of the Dopri5 made last on this thread, shared with the next one made
    /// with the same bits (as the tolerances are).
    static LAST_OPTS: std::cell::RefCell<Option<Arc<Dopri5Options>>> =
        const { std::cell::RefCell::new(None) };
}

/// The tolerances `rtol` then `atol`, one value per component of `n`, checked
/// ([`Tolerance::expand`], both zero refused), behind an `Arc`: the one expanded last on this
/// thread if it has the same bits. Scalar tolerances that the last one holds are compared,
/// not expanded (it passed the same checks).
fn shared_tolerances(
    rtol: &Tolerance,
    atol: &Tolerance,
    n: usize,
) -> Result<Arc<Vec<f64>>, IntegrationError> {
    if let (Tolerance::Scalar(r), Tolerance::Scalar(a)) = (rtol, atol) {
        let same = |v: &[f64], x: f64| v.iter().all(|y| y.to_bits() == x.to_bits());
        let hit = LAST_TOL.with_borrow(|last| {
            last.as_ref()
                .filter(|v| v.len() == 2 * n && same(&v[..n], *r) && same(&v[n..], *a))
                .cloned()
        });
        if let Some(v) = hit {
            return Ok(v);
        }
    }
    let (mut tol, mut atol_v) = (Vec::with_capacity(2 * n), Vec::new());
    rtol.expand(n, "rtol", &mut tol)?;
    atol.expand(n, "atol", &mut atol_v)?;
    if tol.iter().zip(&atol_v).any(|(r, a)| *r == 0.0 && *a == 0.0) {
        return Err(IntegrationError::InvalidSetting {
            field: "rtol/atol",
            value: "0/0".into(),
            reason: "rtol and atol cannot both be zero for a component",
        });
    }
    tol.extend_from_slice(&atol_v);
    Ok(LAST_TOL.with_borrow_mut(|last| {
        if let Some(a) = last.as_ref() {
            if a.len() == tol.len() && a.iter().zip(&tol).all(|(x, y)| x.to_bits() == y.to_bits()) {
                return Arc::clone(a);
            }
        }
        let a = Arc::new(tol);
        *last = Some(Arc::clone(&a));
        a
    }))
}

/// The empty tolerances of a Dopri5 before its start (one shared allocation).
fn no_tolerances() -> Arc<Vec<f64>> {
    static EMPTY: std::sync::OnceLock<Arc<Vec<f64>>> = std::sync::OnceLock::new();
    Arc::clone(EMPTY.get_or_init(|| Arc::new(Vec::new())))
}

/// `opts` behind an `Arc`: the one made last on this thread if every setting has the same bits.
fn shared_options(opts: Dopri5Options) -> Arc<Dopri5Options> {
    LAST_OPTS.with_borrow_mut(|last| {
        if let Some(a) = last.as_ref() {
            if same_bits(a, &opts) {
                return Arc::clone(a);
            }
        }
        let a = Arc::new(opts);
        *last = Some(Arc::clone(&a));
        a
    })
}

/// Whether two settings are the same bit for bit (not `==`: `-0.0` and `0.0` are equal there,
/// NaN is not equal to itself).
fn same_bits(a: &Dopri5Options, b: &Dopri5Options) -> bool {
    let Dopri5Options {
        rtol,
        atol,
        h0,
        h_max,
        h_min,
        safety,
        fac_min,
        fac_max,
        beta,
        predictive,
        stiffness_test,
        fixed_step,
    } = a;
    let f = |x: f64, y: f64| x.to_bits() == y.to_bits();
    let opt = |x: Option<f64>, y: Option<f64>| match (x, y) {
        (Some(x), Some(y)) => f(x, y),
        (None, None) => true,
        _ => false,
    };
    let tol = |x: &Tolerance, y: &Tolerance| match (x, y) {
        (Tolerance::Scalar(x), Tolerance::Scalar(y)) => f(*x, *y),
        (Tolerance::PerComponent(x), Tolerance::PerComponent(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(x, y)| f(*x, *y))
        }
        _ => false,
    };
    tol(rtol, &b.rtol)
        && tol(atol, &b.atol)
        && opt(*h0, b.h0)
        && f(*h_max, b.h_max)
        && f(*h_min, b.h_min)
        && f(*safety, b.safety)
        && f(*fac_min, b.fac_min)
        && f(*fac_max, b.fac_max)
        && f(*beta, b.beta)
        && *predictive == b.predictive
        && *stiffness_test == b.stiffness_test
        && opt(*fixed_step, b.fixed_step)
}

/// Splits the work array into its rows (exact-length slices, so the loops over them need no
/// bounds checks).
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

/// Adaptive Dormand–Prince 5(4) with dense output. See the module docs.
///
/// The stages, start and end state of the last accepted step stay in place until the next
/// step begins, so the continuous output is evaluated from them on demand (nothing is computed
/// for it on steps nobody interpolates) and survives a restart, which writes only the current
/// state and its derivative.
///
/// The settings are shared (`Arc`) by the clones of a method, the per-component tolerances
/// by the clones and by methods started with the same, and a checkpoint taken between steps
/// ([`Integrator::checkpoint`]) keeps only the state and the controller's memory: 1 of the
/// 10 rows of the work array (the derivative at the state is recomputed before its next step,
/// the same bits: `F` is always `f(t, y)` of the current point, computed by the same code).
#[derive(Debug)]
pub struct Dopri5 {
    opts: Arc<Dopri5Options>,
    /// `rtol` then `atol`, one value per component (empty before `start`). A thin pointer (an
    /// `Arc<[f64]>` is two words): every grain of a world holds three methods.
    tol: Arc<Vec<f64>>,
    /// The dimension (`u32`: it packs with the stiffness counters).
    n: u32,
    t: f64,
    t_prev: f64,
    h: f64,
    h_used: f64,
    ln_facold: f64,
    reject: bool,
    iasti: u32,
    nonsti: u32,
    hlamb: f64,
    n_acc: u64,
    h_acc: f64,
    ln_err_acc: f64,
    /// The row `F` is to be recomputed from `Y` before the next step: a checkpoint taken
    /// between steps (and a method restored from one) copies the state only. Memory (issue
    /// 12): 32 B less in each of a grain's two checkpoints, for one right-hand side evaluation
    /// per restore. That evaluation repeats one the original made and counted (at the end of
    /// its last step, or at its restart), so it is not counted again: the counters stay those
    /// of the run without the checkpoint.
    f_stale: bool,
    w: Vec<f64>,
}

crate::clone_reusing!(impl for Dopri5 {
    opts,
    tol,
    n,
    t,
    t_prev,
    h,
    h_used,
    ln_facold,
    reject,
    iasti,
    nonsti,
    hlamb,
    n_acc,
    h_acc,
    ln_err_acc,
    f_stale,
    w,
});

impl Dopri5 {
    /// The step-size controller's memory ([`pi_control`]).
    fn memory(&self) -> PiMemory {
        PiMemory {
            ln_facold: self.ln_facold,
            reject: self.reject,
            n_acc: self.n_acc,
            h_acc: self.h_acc,
            ln_err_acc: self.ln_err_acc,
        }
    }

    fn set_memory(&mut self, m: PiMemory) {
        (self.ln_facold, self.reject, self.n_acc) = (m.ln_facold, m.reject, m.n_acc);
        (self.h_acc, self.ln_err_acc) = (m.h_acc, m.ln_err_acc);
    }

    /// A Dopri5 with the given settings (checked at `start`).
    pub fn new(opts: Dopri5Options) -> Self {
        Self {
            opts: shared_options(opts),
            tol: no_tolerances(),
            n: 0,
            t: 0.0,
            t_prev: 0.0,
            h: 0.0,
            h_used: 0.0,
            ln_facold: LN_FACOLD_MIN,
            reject: false,
            iasti: 0,
            nonsti: 0,
            hlamb: 0.0,
            n_acc: 0,
            h_acc: 0.0,
            ln_err_acc: LN_ERR_ACC_MIN,
            f_stale: false,
            w: Vec::new(),
        }
    }

    /// The settings.
    pub fn options(&self) -> &Dopri5Options {
        &self.opts
    }

    /// The step size of the last accepted step.
    pub fn last_step_size(&self) -> f64 {
        self.h_used
    }

    /// Takes over at `(t, y)` from another method ([`super::Auto`]'s switch): the state, its
    /// derivative, a fresh controller and stiffness test, a zero-length last step at `(t, y)`;
    /// the first step is `min(HINIT, h_hint)`. Requires [`Integrator::start`] to have sized
    /// the buffers (no allocation here).
    /// The stiffness test's `h·|λ|` estimate of the last accepted step (0 before the first,
    /// or when the test could not be evaluated).
    pub(crate) fn stiffness_estimate(&self) -> f64 {
        self.hlamb
    }

    pub(crate) fn switch_in<S: System + ?Sized>(
        &mut self,
        sys: &S,
        t: f64,
        y: &[f64],
        h_hint: Option<f64>,
        ctr: &mut Counters,
    ) -> Result<(), IntegrationError> {
        self.size_work();
        self.reinit(sys, t, y, ctr)?;
        let n = self.n as usize;
        self.w[Y0 * n..(Y0 + 1) * n].copy_from_slice(y);
        self.t_prev = t;
        self.h_used = 0.0;
        self.iasti = 0;
        self.nonsti = 0;
        self.hlamb = 0.0;
        let h = self.initial_step(sys, ctr);
        self.h = h_hint.map_or(h, |hh| h.min(hh));
        Ok(())
    }

    fn row(&self, r: usize) -> &[f64] {
        &self.w[r * self.n as usize..(r + 1) * self.n as usize]
    }

    /// Gives a checkpoint's short work array all its rows again before it steps (a no-op for
    /// a method that has them).
    #[inline]
    fn size_work(&mut self) {
        if self.w.len() < ROWS * self.n as usize {
            self.w.resize(ROWS * self.n as usize, 0.0);
        }
    }

    /// `src`'s point and memory, without its last step (which becomes a point at `t`).
    fn copy_point(&mut self, src: &Self) {
        let Self {
            opts,
            tol,
            n,
            t,
            t_prev: _,
            h,
            h_used: _,
            ln_facold,
            reject,
            iasti,
            nonsti,
            hlamb,
            n_acc,
            h_acc,
            ln_err_acc,
            f_stale: _,
            w,
        } = src;
        if !Arc::ptr_eq(&self.opts, opts) {
            self.opts = Arc::clone(opts);
        }
        if !Arc::ptr_eq(&self.tol, tol) {
            self.tol = Arc::clone(tol);
        }
        let keep = LEAN_ROWS * *n as usize;
        if self.n != *n || self.w.len() < keep {
            self.w.clear();
            self.w.resize(keep.min(w.len()), 0.0);
        }
        self.n = *n;
        let keep = keep.min(w.len());
        self.w[..keep].copy_from_slice(&w[..keep]);
        self.t = *t;
        self.t_prev = *t;
        self.h = *h;
        self.h_used = 0.0;
        self.ln_facold = *ln_facold;
        self.reject = *reject;
        self.iasti = *iasti;
        self.nonsti = *nonsti;
        self.hlamb = *hlamb;
        self.n_acc = *n_acc;
        self.h_acc = *h_acc;
        self.ln_err_acc = *ln_err_acc;
        self.f_stale = true;
    }

    fn validate(&self) -> Result<(), IntegrationError> {
        let o = &self.opts;
        let bad = |field, value: f64, reason| {
            Err(IntegrationError::InvalidSetting {
                field,
                value: value.to_string(),
                reason,
            })
        };
        super::adaptive::check_step_control(StepControl {
            h_max: o.h_max,
            h_min: o.h_min,
            h0: o.h0,
            fixed_step: o.fixed_step,
            safety: o.safety,
            fac_min: o.fac_min,
            fac_max: o.fac_max,
        })?;
        if !(0.0..0.2).contains(&o.beta) {
            return bad("beta", o.beta, "must be in [0, 0.2)");
        }
        Ok(())
    }

    /// Hairer's initial step (`HINIT` in dopri5.f), order 5, from the current state and `F`.
    fn initial_step<S: System + ?Sized>(&mut self, sys: &S, ctr: &mut Counters) -> f64 {
        let n = self.n as usize;
        let t = self.t;
        let h_max = self.opts.h_max;
        // Scratch rows that the continuous output does not read (K2, YSTI): after a restart
        // the last step's interpolant must stay valid (it used Y1 here and was clobbered, so
        // trajectory samples between a step's start and a reset inside it were wrong).
        let [y, f, ..] = rows(&mut self.w, n);
        let (rtol, atol) = (&self.tol[..n], &self.tol[n..2 * n]);
        with_stage_scratch(n, |y1, f1| {
            super::adaptive::initial_step(
                sys,
                t,
                HinitRows {
                    y,
                    f,
                    rtol,
                    atol,
                    y1,
                    f1,
                },
                5,
                h_max,
                ctr,
            )
        })
    }
}

impl<S: System + ?Sized> Integrator<S> for Dopri5 {
    fn name(&self) -> &'static str {
        "dopri5"
    }
    fn order(&self) -> u32 {
        5
    }
    fn dense_order(&self) -> u32 {
        4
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
        let tol = shared_tolerances(&self.opts.rtol, &self.opts.atol, n)?;
        self.n = u32::try_from(n).expect("a dimension below 2^32");
        self.w.clear();
        self.w.resize(ROWS * n, 0.0);
        self.tol = tol;
        self.reinit(sys, t, y, ctr)?;
        // A zero-length "last step" at the start point.
        self.w[Y0 * n..(Y0 + 1) * n].copy_from_slice(y);
        self.t_prev = t;
        self.h_used = 0.0;
        self.h = match (self.opts.fixed_step, self.opts.h0) {
            (Some(h), _) => h,
            (None, Some(h0)) => h0.min(self.opts.h_max),
            (None, None) => self.initial_step(sys, ctr),
        };
        Ok(())
    }

    /// After a reset the derivative jumps, so the step size carried over from before is not
    /// informed by the new state: the next step is `min(h_previous, HINIT at the new state)`.
    /// (Keeping `h` alone fails on problems the embedded estimate sees as trivially smooth,
    /// e.g. a bouncing ball, whose steps then grow without bound across ever shorter flights.)
    fn restart(
        &mut self,
        sys: &S,
        t: f64,
        y: &[f64],
        ctr: &mut Counters,
    ) -> Result<(), IntegrationError> {
        self.size_work();
        self.reinit(sys, t, y, ctr)?;
        if self.opts.fixed_step.is_none() {
            let h = self.initial_step(sys, ctr);
            self.h = self.h.min(h);
        }
        Ok(())
    }

    /// The state only, marked stale (`f_stale`: a step would recompute the derivative; none
    /// follows before a restart), and the controller memory reset as a restart resets it. The
    /// step size is left as it is: a later restart takes the smaller of it and the initial
    /// step there.
    fn stop_at(
        &mut self,
        _sys: &S,
        t: f64,
        y: &[f64],
        _ctr: &mut Counters,
    ) -> Result<(), IntegrationError> {
        check_finite(t, y)?;
        self.size_work();
        let n = self.n as usize;
        self.t = t;
        let [yr, ..] = rows(&mut self.w, n);
        yr.copy_from_slice(y);
        self.f_stale = true;
        self.reset_controller();
        Ok(())
    }

    fn step(&mut self, sys: &S, t_limit: f64, ctr: &mut Counters) -> Result<(), IntegrationError> {
        self.size_work();
        if self.f_stale {
            // Not counted: see `f_stale`.
            let n = self.n as usize;
            let [y, f, ..] = rows(&mut self.w, n);
            sys.rhs(self.t, y, f);
            self.f_stale = false;
        }
        dispatch_dim!(self, step_n, S, sys, t_limit, ctr)
    }

    /// Between steps (`!last_step`): the tolerances, state, derivative and controller memory
    /// only, the last step a point at `t` (its stages are not read again before the next
    /// step overwrites them).
    fn checkpoint(&self, last_step: bool) -> Self {
        if last_step {
            return self.clone();
        }
        let mut c = Dopri5 {
            opts: Arc::clone(&self.opts),
            tol: Arc::clone(&self.tol),
            n: 0,
            w: Vec::new(),
            ..*self
        };
        c.copy_point(self);
        c
    }

    fn checkpoint_from(&mut self, src: &Self, last_step: bool) {
        if last_step {
            self.clone_from(src);
        } else {
            self.copy_point(src);
        }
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

    fn dense(&self, t: f64, out: &mut [f64]) {
        // Shampine's interpolant in Hairer's form (dopri5.f, RCONT and CONTD5):
        // y(θ) = r1 + θ(r2 + θ₁(r3 + θ(r4 + θ₁ r5))), θ₁ = 1 − θ, from the last step's stages.
        if self.h_used == 0.0 {
            out.copy_from_slice(self.row(Y));
            return;
        }
        // The event location evaluates it some ten times per located event: with the
        // dimension known, the rows are taken once and the loop has no bounds checks.
        match self.n {
            4 => self.dense_n::<4>(t, out),
            2 => self.dense_n::<2>(t, out),
            1 => self.dense_n::<1>(t, out),
            _ => self.dense_n::<0>(t, out),
        }
    }

    /// The coefficients [`Integrator::dense`] evaluates: `[y0, Δ, bspl, r4, r5]`.
    fn export_dense(&self, out: &mut [[f64; DENSE_TERMS]]) -> DenseBasis {
        let n = self.n as usize;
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
        let h = self.h_used;
        for (i, o) in out.iter_mut().enumerate() {
            o[..5].copy_from_slice(&self.contd5(i, h));
        }
        DenseBasis {
            t0: self.t_prev,
            h,
            terms: 5,
        }
    }

    fn next_step_size(&self) -> f64 {
        self.h
    }
    fn is_fixed_step(&self) -> bool {
        self.opts.fixed_step.is_some()
    }
}

impl Dopri5 {
    /// The step for dimension `N` (`N = 0`: the runtime dimension), with its two scratch
    /// rows `K2` and `YSTI` on the stack (`N > 0`) or in the thread's buffer.
    #[inline(always)]
    fn step_n<const N: usize, S: System + ?Sized>(
        &mut self,
        sys: &S,
        t_limit: f64,
        ctr: &mut Counters,
    ) -> Result<(), IntegrationError> {
        if N == 0 {
            let n = self.n as usize;
            with_stage_scratch(n, |k2, ysti| {
                self.step_stages::<N, S>(sys, t_limit, ctr, k2, ysti)
            })
        } else {
            let [mut k2, mut ysti] = [[0.0; N]; 2];
            self.step_stages::<N, S>(sys, t_limit, ctr, &mut k2, &mut ysti)
        }
    }

    /// [`Dopri5::step_n`]'s attempts until one is accepted.
    #[allow(clippy::manual_memcpy)] // see `accept`
    #[inline(always)]
    fn step_stages<const N: usize, S: System + ?Sized>(
        &mut self,
        sys: &S,
        t_limit: f64,
        ctr: &mut Counters,
        k2: &mut [f64],
        ysti: &mut [f64],
    ) -> Result<(), IntegrationError> {
        let n = if N == 0 { self.n as usize } else { N };
        let (k2, ysti) = (&mut k2[..n], &mut ysti[..n]);
        let gains = PiGains {
            expo1: 0.2 - self.opts.beta * 0.75,
            beta: self.opts.beta,
            safety: self.opts.safety,
            facc1: 1.0 / self.opts.fac_min,
            facc2: 1.0 / self.opts.fac_max,
            predictive: self.opts.predictive,
            h_max: self.opts.h_max,
        };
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
            let [y, f, _, k1, k3, k4, k5, k6, k7, y1] = rows(&mut self.w, n);
            let (rtol, atol) = (&self.tol[..n], &self.tol[n..2 * n]);
            // The six new stages; the first is the FSAL derivative.
            for i in 0..n {
                k1[i] = f[i];
            }
            for i in 0..n {
                y1[i] = y[i] + h * A21 * k1[i];
            }
            sys.rhs(t + C2 * h, y1, k2);
            for i in 0..n {
                y1[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
            }
            sys.rhs(t + C3 * h, y1, k3);
            for i in 0..n {
                y1[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
            }
            sys.rhs(t + C4 * h, y1, k4);
            for i in 0..n {
                y1[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
            }
            sys.rhs(t + C5 * h, y1, k5);
            for i in 0..n {
                ysti[i] = y[i]
                    + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
            }
            sys.rhs(t1, ysti, k6);
            for i in 0..n {
                y1[i] = y[i]
                    + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
            }
            sys.rhs(t1, y1, k7);
            ctr.rhs_evals += 6;

            // Hairer's error norm: RMS of the embedded error over atol + rtol·max(|y0|, |y1|).
            let mut err = 0.0;
            for i in 0..n {
                let e = h
                    * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
                let sk = atol[i] + rtol[i] * y[i].abs().max(y1[i].abs());
                err += (e / sk) * (e / sk);
            }
            let err = (err / n as f64).sqrt();

            if let Some(dt) = self.opts.fixed_step {
                check_finite(t1, y1)?;
                self.accept::<N>(t, t1, h, ctr);
                self.h = dt;
                return Ok(());
            }

            // PI controller (Hairer's dopri5.f, labels 12 ff.).
            if err <= 1.0 {
                check_finite(t1, y1)?;
            }
            non_finite = non_finite_attempt(t1, err, &[y1, k7]);
            let mut m = self.memory();
            let verdict = pi_control(err, h, &mut m, &gains);
            self.set_memory(m);
            match verdict {
                Ok(h_new) => {
                    if self.opts.stiffness_test {
                        self.stiffness_test::<N>(h, ysti, ctr);
                    }
                    self.accept::<N>(t, t1, h, ctr);
                    self.h = h_new;
                    return Ok(());
                }
                Err(h_retry) => {
                    self.h = h_retry;
                    ctr.steps_rejected += 1;
                }
            }
        }
    }
}

impl Dopri5 {
    /// Moves to `(t, y)`: state, FSAL derivative, controller memory. Leaves the last step's
    /// rows (`Y0`, stages, `Y1`) alone, so its continuous output stays valid.
    fn reinit<S: System + ?Sized>(
        &mut self,
        sys: &S,
        t: f64,
        y: &[f64],
        ctr: &mut Counters,
    ) -> Result<(), IntegrationError> {
        check_finite(t, y)?;
        let n = self.n as usize;
        self.t = t;
        self.reset_controller();
        let [yr, f, ..] = rows(&mut self.w, n);
        yr.copy_from_slice(y);
        sys.rhs(t, yr, f);
        self.f_stale = false;
        ctr.rhs_evals += 1;
        check_finite(t, f)
    }

    /// The controller memory a (re)start or a stop begins from (the step size is kept).
    fn reset_controller(&mut self) {
        self.reject = false;
        self.ln_facold = LN_FACOLD_MIN;
        self.n_acc = 0;
    }

    /// Accepts the step just computed: the old state becomes the step's start, the new state
    /// and its derivative (the seventh stage, FSAL) the current point.
    // Element loops, not `copy_from_slice`: for N = 4 the latter still calls memcpy and cost
    // 0.7 µs of a 10.3 µs solve (flight, rtol 1e-6; criterion, same run).
    #[allow(clippy::manual_memcpy)]
    #[inline(always)]
    fn accept<const N: usize>(&mut self, t: f64, t1: f64, h: f64, ctr: &mut Counters) {
        let n = if N == 0 { self.n as usize } else { N };
        let [y, f, y0, _, _, _, _, _, k7, y1] = rows(&mut self.w, n);
        for i in 0..n {
            y0[i] = y[i];
            y[i] = y1[i];
            f[i] = k7[i];
        }
        self.t_prev = t;
        self.t = t1;
        self.h_used = h;
        ctr.steps_accepted += 1;
    }

    /// Hairer's stiffness test: `h·|λ| ≈ h‖k7 − k6‖/‖y1 − y_sti‖ > 3.25` fifteen times without
    /// six non-stiff steps in between counts one flag.
    #[inline(always)]
    fn stiffness_test<const N: usize>(&mut self, h: f64, ysti: &[f64], ctr: &mut Counters) {
        let (mut stnum, mut stden) = (0.0, 0.0);
        self.hlamb = 0.0;
        let n = if N == 0 { self.n as usize } else { N };
        let [_, _, _, _, _, _, _, k6, k7, y1] = rows(&mut self.w, n);
        for i in 0..n {
            stnum += (k7[i] - k6[i]).powi(2);
            stden += (y1[i] - ysti[i]).powi(2);
        }
        if stden > 0.0 {
            let hlamb = h.abs() * (stnum / stden).sqrt();
            self.hlamb = hlamb;
            if hlamb > 3.25 {
                self.nonsti = 0;
                self.iasti += 1;
                if self.iasti == 15 {
                    ctr.stiffness_flags += 1;
                    self.iasti = 0;
                }
            } else {
                self.nonsti += 1;
                if self.nonsti == 6 {
                    self.iasti = 0;
                }
            }
        }
    }
}

impl Dopri5 {
    /// Component `i`'s coefficients of Shampine's interpolant over the last step of size `h`
    /// (dopri5.f, CONTD5): `[y0, Δ, bspl, r4, r5]`, evaluated by [`Integrator::dense`] and
    /// exported by [`Integrator::export_dense`].
    fn contd5(&self, i: usize, h: f64) -> [f64; 5] {
        let (n, w) = (self.n as usize, &self.w);
        let r = |row: usize| w[row * n + i];
        contd5_terms(
            h,
            [
                r(Y0),
                r(Y1),
                r(K1),
                r(K1 + 1),
                r(K1 + 2),
                r(K1 + 3),
                r(K1 + 4),
                r(K1 + 5),
            ],
        )
    }

    /// [`Integrator::dense`] of a step of nonzero length, for dimension `N` (`N = 0`: the
    /// runtime dimension): [`contd5_terms`] per component, in Hairer's nested form.
    #[inline(always)]
    fn dense_n<const N: usize>(&self, t: f64, out: &mut [f64]) {
        let n = if N == 0 { self.n as usize } else { N };
        let h = self.h_used;
        let th = (t - self.t_prev) / h;
        let th1 = 1.0 - th;
        let w = &self.w[..(Y1 + 1) * n];
        let r = |row: usize| &w[row * n..(row + 1) * n];
        let (y0, y1, k1, k3) = (r(Y0), r(Y1), r(K1), r(K1 + 1));
        let (k4, k5, k6, k7) = (r(K1 + 2), r(K1 + 3), r(K1 + 4), r(K1 + 5));
        let out = &mut out[..n];
        for i in 0..n {
            let [y0, ydiff, bspl, r4, r5] =
                contd5_terms(h, [y0[i], y1[i], k1[i], k3[i], k4[i], k5[i], k6[i], k7[i]]);
            out[i] = y0 + th * (ydiff + th1 * (bspl + th * (r4 + th1 * r5)));
        }
    }
}

/// One component's coefficients `[y0, Δ, bspl, r4, r5]` of Shampine's interpolant (dopri5.f,
/// CONTD5) over a step of size `h`, from that component's `[y0, y1, k1, k3, k4, k5, k6, k7]`.
#[inline(always)]
fn contd5_terms(h: f64, [y0, y1, k1, k3, k4, k5, k6, k7]: [f64; 8]) -> [f64; 5] {
    let ydiff = y1 - y0;
    let bspl = h * k1 - ydiff;
    [
        y0,
        ydiff,
        bspl,
        ydiff - h * k7 - bspl,
        h * (D1 * k1 + D3 * k3 + D4 * k4 + D5 * k5 + D6 * k6 + D7 * k7),
    ]
}
