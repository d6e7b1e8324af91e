//! What the adaptive methods (Dopri5, DOP853, Rodas) share: the check of their step-control
//! settings and Hairer's initial step.

use super::{Counters, IntegrationError, System};

/// The step-control settings every adaptive method shares, for [`check_step_control`].
pub(crate) struct StepControl {
    pub h_max: f64,
    pub h_min: f64,
    pub h0: Option<f64>,
    pub fixed_step: Option<f64>,
    pub safety: f64,
    pub fac_min: f64,
    pub fac_max: f64,
}

/// Checks the shared step-control settings (Dopri5, DOP853, Rodas): the first bad one is
/// reported, naming it.
pub(crate) fn check_step_control(o: StepControl) -> Result<(), IntegrationError> {
    let bad = |field, value: f64, reason| {
        Err(IntegrationError::InvalidSetting {
            field,
            value: value.to_string(),
            reason,
        })
    };
    if !(o.h_max > 0.0) {
        return bad("h_max", o.h_max, "must be > 0");
    }
    if !(o.h_min >= 0.0 && o.h_min.is_finite()) {
        return bad("h_min", o.h_min, "must be finite and >= 0");
    }
    if let Some(h0) = o.h0 {
        if !(h0.is_finite() && h0 > 0.0) {
            return bad("h0", h0, "must be finite and > 0");
        }
    }
    if let Some(h) = o.fixed_step {
        if !(h.is_finite() && h > 0.0) {
            return bad("fixed_step", h, "must be finite and > 0");
        }
    }
    if !(o.safety > 0.0 && o.safety < 1.0) {
        return bad("safety", o.safety, "must be in (0, 1)");
    }
    if !(o.fac_min > 0.0 && o.fac_min < 1.0) {
        return bad("fac_min", o.fac_min, "must be in (0, 1)");
    }
    if !(o.fac_max > 1.0) {
        return bad("fac_max", o.fac_max, "must be > 1");
    }
    Ok(())
}

/// The rows Hairer's initial step reads (`y`, `f = f(t, y)`, the tolerances) and the two
/// scratch rows it writes (an Euler step and its derivative), which must not be rows the
/// method's continuous output reads (a restart keeps the last step's interpolant).
pub(crate) struct HinitRows<'a> {
    pub y: &'a [f64],
    pub f: &'a [f64],
    pub rtol: &'a [f64],
    pub atol: &'a [f64],
    pub y1: &'a mut [f64],
    pub f1: &'a mut [f64],
}

/// Hairer's initial step (`HINIT` of dopri5.f and dop853.f) for a method whose error estimate
/// has order `order` (`IORD`): `h` with `h^order · max(‖f‖, ‖f'‖) = 0.01` in the scaled norm,
/// at most 100 times the Euler-based guess and `h_max`, at least `100 ε |t|` (not in HINIT:
/// a smaller step does not move t). One RHS evaluation.
pub(crate) fn initial_step<S: System + ?Sized>(
    sys: &S,
    t: f64,
    r: HinitRows<'_>,
    order: u32,
    h_max: f64,
    ctr: &mut Counters,
) -> f64 {
    let HinitRows {
        y,
        f,
        rtol,
        atol,
        y1,
        f1,
    } = r;
    let n = y.len();
    let (mut dnf, mut dny) = (0.0, 0.0);
    for i in 0..n {
        let sk = atol[i] + rtol[i] * y[i].abs();
        dnf += (f[i] / sk).powi(2);
        dny += (y[i] / sk).powi(2);
    }
    let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
        1e-6
    } else {
        (dny / dnf).sqrt() * 0.01
    };
    h = h.min(h_max);
    // Explicit Euler step, then an estimate of the second derivative.
    for i in 0..n {
        y1[i] = y[i] + h * f[i];
    }
    sys.rhs(t + h, y1, f1);
    ctr.rhs_evals += 1;
    let mut der2 = 0.0;
    for i in 0..n {
        let sk = atol[i] + rtol[i] * y[i].abs();
        der2 += ((f1[i] - f[i]) / sk).powi(2);
    }
    let der2 = der2.sqrt() / h;
    let der12 = der2.abs().max(dnf.sqrt());
    let h1 = if der12 <= 1e-15 || !der12.is_finite() {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / der12).powf(1.0 / order as f64)
    };
    // At least 100 ulp of t: a component that starts at 0 (a grain's w at its release) is
    // scaled by atol alone, and a tiny atol (the documented range goes to 1e-100) gives an h
    // below the resolution of t (h ≈ 2e-86 s at t = 0.3 s), which every method refuses at
    // once as too small (`0.1 h ≤ ε t`). Such a step is accepted: that component's scale
    // grows with it (rtol times its new value).
    (100.0 * h)
        .min(h1)
        .max(100.0 * f64::EPSILON * t.abs())
        .min(h_max)
}

/// The constants of Hairer's PI step-size controller with Gustafsson's predictive term, as
/// Dopri5 and DOP853 use it (dopri5.f labels 12 ff., dop853.f label 42 ff., the predictive
/// term as rodas.f's): `expo1 = 1/q − 0.75·β/…` of the method's order, `facc1 = 1/fac_min`,
/// `facc2 = 1/fac_max`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PiGains {
    pub expo1: f64,
    pub beta: f64,
    pub safety: f64,
    pub facc1: f64,
    pub facc2: f64,
    pub predictive: bool,
    pub h_max: f64,
}

/// `ln 1e-4`: the floor of the PI term's last accepted error (Hairer's `FACOLD ≥ 1e-4`), as
/// glibc's `log` gives it (`ln` is monotone, so `max(ln err, LN_FACOLD_MIN)` is
/// `ln max(err, 1e-4)`).
pub(crate) const LN_FACOLD_MIN: f64 = -9.210340371976182;
/// `ln 1e-2`: the floor of the predictive term's last accepted error (rodas.f's `ERRACC ≥
/// 1e-2`).
pub(crate) const LN_ERR_ACC_MIN: f64 = -4.605170185988091;

/// What the controller remembers between steps (each method keeps these in its own fields,
/// which its checkpoints copy). The errors are kept as their logarithms: the controller's
/// powers are then `exp` of sums of them, one `ln` and two `exp` per accepted step instead of
/// three `powf` (8 % of the instructions of a Dopri5 hop solve, callgrind).
#[derive(Debug, Clone, Copy)]
pub(crate) struct PiMemory {
    /// `ln` of the last accepted error (≥ 1e-4), for the PI term.
    pub ln_facold: f64,
    /// Whether the last attempt was rejected (no growth right after one).
    pub reject: bool,
    /// Accepted steps since the start (the predictive term needs one before it).
    pub n_acc: u64,
    /// The last accepted step, and `ln` of its error (≥ 1e-2), for the predictive term.
    pub h_acc: f64,
    pub ln_err_acc: f64,
}

/// The step after an attempt of size `h` with scaled error `err`: `Ok(h_new)` when it is
/// accepted (`err ≤ 1`), `Err(h_retry)` when it is rejected (also when `err` is NaN:
/// `f64::min` drops the NaN, so `h` shrinks by `fac_min`). Updates `m` as Hairer's codes do:
/// `fac = err^expo1 / facold^β` (dopri5.f label 12 ff.), Gustafsson's `facgus = (h_acc/h)·
/// (err²/err_acc)^expo1 / safety`, each power computed as `exp` of the logarithms (`err = 0`
/// gives `ln = −∞` and a factor 0, as `powf` does; `+∞` and NaN pass through alike).
pub(crate) fn pi_control(err: f64, h: f64, m: &mut PiMemory, g: &PiGains) -> Result<f64, f64> {
    let ln_err = err.ln();
    if err <= 1.0 {
        // fac = err^expo1 / facold^β.
        let fac = (g.expo1 * ln_err - g.beta * m.ln_facold).exp();
        let fac = g.facc2.max(g.facc1.min(fac / g.safety));
        let mut h_new = h / fac;
        m.ln_facold = ln_err.max(LN_FACOLD_MIN);
        if g.predictive {
            // Gustafsson's predictive controller: extrapolates the trend of the error over
            // the last two accepted steps.
            if m.n_acc >= 1 {
                let facgus =
                    (m.h_acc / h) * (g.expo1 * (2.0 * ln_err - m.ln_err_acc)).exp() / g.safety;
                let facgus = g.facc2.max(g.facc1.min(facgus));
                h_new = h / fac.max(facgus);
            }
            m.h_acc = h;
            m.ln_err_acc = ln_err.max(LN_ERR_ACC_MIN);
            m.n_acc += 1;
        }
        h_new = h_new.min(g.h_max);
        if m.reject {
            // No growth right after a rejection.
            h_new = h_new.min(h);
        }
        m.reject = false;
        return Ok(h_new);
    }
    m.reject = true;
    // fac11 = err^expo1.
    let fac11 = (g.expo1 * ln_err).exp();
    Err(h / g.facc1.min(fac11 / g.safety))
}
