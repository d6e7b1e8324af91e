//! Adaptive Dormand–Prince 8(5,3) with seventh-order dense output, following Hairer's `DOP853`
//! (Hairer, Nørsett & Wanner, *Solving Ordinary Differential Equations I*, 2nd ed., Springer
//! 1993, §II.10 for the method, §II.6 for the dense output; the Fortran code `dop853.f`,
//! subroutines `DP86CO`, `HINIT` and `CONTD8`, whose statement labels are cited below).
//!
//! * The 12-stage explicit Runge–Kutta method of order 8 of Prince & Dormand ("High order
//!   embedded Runge–Kutta formulae", *J. Comput. Appl. Math.* 7, 1981, 67–75) with Hairer's
//!   embedded fifth- and third-order estimators (HNW I §II.10), FSAL: the derivative at the
//!   new point is a 13th evaluation that the next step reuses.
//! * The error estimate combines the embedded fifth- and third-order solutions,
//!   `err = h · err5² / √(n (err5² + 0.01 · err3²))` (`dop853.f`, label 41 ff.; HNW I, §II.10),
//!   which behaves like an eighth-order estimate for small `h`.
//! * The error norm over `sk = atol + rtol · max(|y0|, |y1|)` and the step-size control
//!   `h_new = h / max(1/fac_max, min(1/fac_min, err^(1/8 − 0.2β) / (safety · facold^β)))`
//!   (HNW I §II.4, eqs. (4.10)–(4.13); β is the PI stabilisation of HNW II §IV.2) with
//!   Hairer's defaults safety 0.9, fac_min 0.333, fac_max 6, β = 0 (`dop853.f`, WORK(2…5)),
//!   and by default Gustafsson's predictive term on accepted steps (as `rodas.f` and
//!   [`super::Dopri5`]; not in dop853.f): `h_new = h / max(fac, (h_old/h)·(err²/err_old)^{1/8}
//!   / safety)`. `Dop853Options::hairer_controller()` is dop853.f's controller alone.
//! * The first step by `HINIT` with order 8 (HNW I, §II.4, "Starting step size").
//! * The dense output of order 7 (`CONTD8`): three extra stages (c = 0.1, 0.2, 7/9) per
//!   accepted step, computed at acceptance (the output needs `f`, and [`Integrator::dense`]
//!   has no access to the system); with `Dop853Options::dense_on_crossings` only on the steps
//!   across which a guard changes sign (the cubic Hermite on the others).
//! * The stiffness test of `dop853.f` (label 64 ff.): `hλ ≈ h‖f(y1) − k12‖/‖y1 − y12‖ > 6.1`
//!   on fifteen tested steps without six non-stiff ones in between counts one flag in
//!   [`Counters::stiffness_flags`] (as [`super::Dopri5`] counts its own test).
//!
//! The coefficients are the 30-digit literals of `dop853.f` (distributed by E. Hairer at
//! <http://www.unige.ch/~hairer/software.html>), transcribed from a faithful C port of it
//! (`dopri_853.c`, which keeps the Fortran's names and statement labels) and checked value for
//! value (as parsed `f64`) against a second port, the `ode_solvers` crate's
//! `butcher_tableau.rs`; the unit test below checks the row sums `Σ_j a_ij = c_i`, `Σ b_i = 1`,
//! `Σ ER_i = 0`, `Σ BHH_i = 1` and `Σ_j d_ij = 0`, and `tests/dop853.rs` measures the orders.

// The coefficients keep the 30 digits of dop853.f so that they can be compared with it digit
// for digit; the literals round to the nearest f64 all the same.
#![allow(clippy::excessive_precision)]

use super::adaptive::{
    pi_control, HinitRows, PiGains, PiMemory, StepControl, LN_ERR_ACC_MIN, LN_FACOLD_MIN,
};
use super::error::{check_finite, non_finite_attempt};
use super::method::{dispatch_dim, DenseBasis, Integrator, DENSE_TERMS, LANDING_SLACK};
use super::{Counters, IntegrationError, System, Tolerance};

// Nodes c_i (dop853.f, CDOP853; c1 = 0, c12 = c13 = 1).
const C2: f64 = 0.526001519587677318785587544488e-01;
const C3: f64 = 0.789002279381515978178381316732e-01;
const C4: f64 = 0.118350341907227396726757197510;
const C5: f64 = 0.281649658092772603273242802490;
const C6: f64 = 0.333333333333333333333333333333;
const C7: f64 = 0.25;
const C8: f64 = 0.307692307692307692307692307692;
const C9: f64 = 0.651282051282051282051282051282;
const C10: f64 = 0.6;
const C11: f64 = 0.857142857142857142857142857142;
// Nodes of the three extra stages of the dense output.
const C14: f64 = 0.1;
const C15: f64 = 0.2;
const C16: f64 = 0.777777777777777777777777777778;
// Weights b_i of the eighth-order solution (b2 … b5 = 0).
const B1: f64 = 5.42937341165687622380535766363e-02;
const B6: f64 = 4.45031289275240888144113950566;
const B7: f64 = 1.89151789931450038304281599044;
const B8: f64 = -5.8012039600105847814672114227;
const B9: f64 = 3.1116436695781989440891606237e-01;
const B10: f64 = -1.52160949662516078556178806805e-01;
const B11: f64 = 2.01365400804030348374776537501e-01;
const B12: f64 = 4.47106157277725905176885569043e-02;
// Third-order embedded weights: err3 = b − (BHH1 k1 + BHH2 k9 + BHH3 k12).
const BHH1: f64 = 0.244094488188976377952755905512;
const BHH2: f64 = 0.733846688281611857341361741547;
const BHH3: f64 = 0.220588235294117647058823529412e-01;
// Fifth-order error coefficients ER_i (eighth-order minus fifth-order weights).
const ER1: f64 = 0.1312004499419488073250102996e-01;
const ER6: f64 = -0.1225156446376204440720569753e+01;
const ER7: f64 = -0.4957589496572501915214079952;
const ER8: f64 = 0.1664377182454986536961530415e+01;
const ER9: f64 = -0.3503288487499736816886487290;
const ER10: f64 = 0.3341791187130174790297318841;
const ER11: f64 = 0.8192320648511571246570742613e-01;
const ER12: f64 = -0.2235530786388629525884427845e-01;
// Runge–Kutta matrix a_ij (zero entries omitted).
const A21: f64 = 5.26001519587677318785587544488e-02;
const A31: f64 = 1.97250569845378994544595329183e-02;
const A32: f64 = 5.91751709536136983633785987549e-02;
const A41: f64 = 2.95875854768068491816892993775e-02;
const A43: f64 = 8.87627564304205475450678981324e-02;
const A51: f64 = 2.41365134159266685502369798665e-01;
const A53: f64 = -8.84549479328286085344864962717e-01;
const A54: f64 = 9.24834003261792003115737966543e-01;
const A61: f64 = 3.7037037037037037037037037037e-02;
const A64: f64 = 1.70828608729473871279604482173e-01;
const A65: f64 = 1.25467687566822425016691814123e-01;
const A71: f64 = 3.7109375e-02;
const A74: f64 = 1.70252211019544039314978060272e-01;
const A75: f64 = 6.02165389804559606850219397283e-02;
const A76: f64 = -1.7578125e-02;
const A81: f64 = 3.70920001185047927108779319836e-02;
const A84: f64 = 1.70383925712239993810214054705e-01;
const A85: f64 = 1.07262030446373284651809199168e-01;
const A86: f64 = -1.53194377486244017527936158236e-02;
const A87: f64 = 8.27378916381402288758473766002e-03;
const A91: f64 = 6.24110958716075717114429577812e-01;
const A94: f64 = -3.36089262944694129406857109825;
const A95: f64 = -8.68219346841726006818189891453e-01;
const A96: f64 = 2.75920996994467083049415600797e+01;
const A97: f64 = 2.01540675504778934086186788979e+01;
const A98: f64 = -4.34898841810699588477366255144e+01;
const A101: f64 = 4.77662536438264365890433908527e-01;
const A104: f64 = -2.48811461997166764192642586468;
const A105: f64 = -5.90290826836842996371446475743e-01;
const A106: f64 = 2.12300514481811942347288949897e+01;
const A107: f64 = 1.52792336328824235832596922938e+01;
const A108: f64 = -3.32882109689848629194453265587e+01;
const A109: f64 = -2.03312017085086261358222928593e-02;
const A111: f64 = -9.3714243008598732571704021658e-01;
const A114: f64 = 5.18637242884406370830023853209;
const A115: f64 = 1.09143734899672957818500254654;
const A116: f64 = -8.14978701074692612513997267357;
const A117: f64 = -1.85200656599969598641566180701e+01;
const A118: f64 = 2.27394870993505042818970056734e+01;
const A119: f64 = 2.49360555267965238987089396762;
const A1110: f64 = -3.0467644718982195003823669022;
const A121: f64 = 2.27331014751653820792359768449;
const A124: f64 = -1.05344954667372501984066689879e+01;
const A125: f64 = -2.00087205822486249909675718444;
const A126: f64 = -1.79589318631187989172765950534e+01;
const A127: f64 = 2.79488845294199600508499808837e+01;
const A128: f64 = -2.85899827713502369474065508674;
const A129: f64 = -8.87285693353062954433549289258;
const A1210: f64 = 1.23605671757943030647266201528e+01;
const A1211: f64 = 6.43392746015763530355970484046e-01;
// The three extra stages of the dense output (stage 13 is the FSAL stage f(t + h, y1)).
const A141: f64 = 5.61675022830479523392909219681e-02;
const A147: f64 = 2.53500210216624811088794765333e-01;
const A148: f64 = -2.46239037470802489917441475441e-01;
const A149: f64 = -1.24191423263816360469010140626e-01;
const A1410: f64 = 1.5329179827876569731206322685e-01;
const A1411: f64 = 8.20105229563468988491666602057e-03;
const A1412: f64 = 7.56789766054569976138603589584e-03;
const A1413: f64 = -8.298e-03;
const A151: f64 = 3.18346481635021405060768473261e-02;
const A156: f64 = 2.83009096723667755288322961402e-02;
const A157: f64 = 5.35419883074385676223797384372e-02;
const A158: f64 = -5.49237485713909884646569340306e-02;
const A1511: f64 = -1.08347328697249322858509316994e-04;
const A1512: f64 = 3.82571090835658412954920192323e-04;
const A1513: f64 = -3.40465008687404560802977114492e-04;
const A1514: f64 = 1.41312443674632500278074618366e-01;
const A161: f64 = -4.28896301583791923408573538692e-01;
const A166: f64 = -4.69762141536116384314449447206;
const A167: f64 = 7.68342119606259904184240953878;
const A168: f64 = 4.06898981839711007970213554331;
const A169: f64 = 3.56727187455281109270669543021e-01;
const A1613: f64 = -1.39902416515901462129418009734e-03;
const A1614: f64 = 2.9475147891527723389556272149;
const A1615: f64 = -9.15095847217987001081870187138;
// Dense-output coefficients d_ij of CONTD8 (rows 4–7 of the interpolant).
const D41: f64 = -0.84289382761090128651353491142e+01;
const D46: f64 = 0.56671495351937776962531783590;
const D47: f64 = -0.30689499459498916912797304727e+01;
const D48: f64 = 0.23846676565120698287728149680e+01;
const D49: f64 = 0.21170345824450282767155149946e+01;
const D410: f64 = -0.87139158377797299206789907490;
const D411: f64 = 0.22404374302607882758541771650e+01;
const D412: f64 = 0.63157877876946881815570249290;
const D413: f64 = -0.88990336451333310820698117400e-01;
const D414: f64 = 0.18148505520854727256656404962e+02;
const D415: f64 = -0.91946323924783554000451984436e+01;
const D416: f64 = -0.44360363875948939664310572000e+01;
const D51: f64 = 0.10427508642579134603413151009e+02;
const D56: f64 = 0.24228349177525818288430175319e+03;
const D57: f64 = 0.16520045171727028198505394887e+03;
const D58: f64 = -0.37454675472269020279518312152e+03;
const D59: f64 = -0.22113666853125306036270938578e+02;
const D510: f64 = 0.77334326684722638389603898808e+01;
const D511: f64 = -0.30674084731089398182061213626e+02;
const D512: f64 = -0.93321305264302278729567221706e+01;
const D513: f64 = 0.15697238121770843886131091075e+02;
const D514: f64 = -0.31139403219565177677282850411e+02;
const D515: f64 = -0.93529243588444783865713862664e+01;
const D516: f64 = 0.35816841486394083752465898540e+02;
const D61: f64 = 0.19985053242002433820987653617e+02;
const D66: f64 = -0.38703730874935176555105901742e+03;
const D67: f64 = -0.18917813819516756882830838328e+03;
const D68: f64 = 0.52780815920542364900561016686e+03;
const D69: f64 = -0.11573902539959630126141871134e+02;
const D610: f64 = 0.68812326946963000169666922661e+01;
const D611: f64 = -0.10006050966910838403183860980e+01;
const D612: f64 = 0.77771377980534432092869265740;
const D613: f64 = -0.27782057523535084065932004339e+01;
const D614: f64 = -0.60196695231264120758267380846e+02;
const D615: f64 = 0.84320405506677161018159903784e+02;
const D616: f64 = 0.11992291136182789328035130030e+02;
const D71: f64 = -0.25693933462703749003312586129e+02;
const D76: f64 = -0.15418974869023643374053993627e+03;
const D77: f64 = -0.23152937917604549567536039109e+03;
const D78: f64 = 0.35763911791061412378285349910e+03;
const D79: f64 = 0.93405324183624310003907691704e+02;
const D710: f64 = -0.37458323136451633156875139351e+02;
const D711: f64 = 0.10409964950896230045147246184e+03;
const D712: f64 = 0.29840293426660503123344363579e+02;
const D713: f64 = -0.43533456590011143754432175058e+02;
const D714: f64 = 0.96324553959188282948394950600e+02;
const D715: f64 = -0.39177261675615439165231486172e+02;
const D716: f64 = -0.14972683625798562581422125276e+03;

/// Settings of [`Dop853`]. Defaults are Hairer's (`dop853.f`) unless stated.
#[derive(Debug, Clone, PartialEq)]
pub struct Dop853Options {
    /// Relative tolerance (default [`super::DEFAULT_RTOL`], `1e-6`, as [`super::Dopri5Options`]).
    pub rtol: Tolerance,
    /// Absolute tolerance (default `rtol · ATOL_PER_RTOL` = `1e-9`, the project's convention,
    /// [`super::ATOL_PER_RTOL`]).
    pub atol: Tolerance,
    /// First step (s); `None` selects it by Hairer's heuristic (`HINIT`, order 8).
    pub h0: Option<f64>,
    /// Largest step (s; default: unbounded; Hairer's default is `xend − x`).
    pub h_max: f64,
    /// Smallest step (s) before [`IntegrationError::StepSizeTooSmall`] (default 0: only the
    /// resolution of `t` limits it).
    pub h_min: f64,
    /// Safety factor of the controller (0.9, `WORK(2)`).
    pub safety: f64,
    /// Smallest step-size ratio `h_new/h` (0.333, `WORK(3)`).
    pub fac_min: f64,
    /// Largest step-size ratio `h_new/h` (6.0, `WORK(4)`).
    pub fac_max: f64,
    /// PI-controller exponent β (0.0, `WORK(5)`: the classical controller; must be < 0.2).
    pub beta: f64,
    /// Gustafsson's predictive step-size controller on accepted steps, as
    /// [`super::Dopri5Options::predictive`]: `h_new = h / max(fac, facgus)`, `facgus =
    /// (h_old/h)·(err²/err_old)^{1/8}/safety`, which shrinks the step ahead of an error that
    /// grows from step to step (default on since issue 15; dop853.f has none, see
    /// [`Dop853Options::hairer_controller`]). On the canonical hop at rtol 1e-9 Hairer's
    /// controller rejects 11 of 33 attempts on the approach to the bed, this one 3 of 25
    /// (`docs/model.md` §1.6).
    pub predictive: bool,
    /// Stiffness test every `nstiff`-th accepted step, and on every step while the last tests
    /// flagged (1000, `IWORK(4)`); `None` switches it off. Flags are counted in
    /// [`Counters::stiffness_flags`].
    pub nstiff: Option<u64>,
    /// Compute the three extra stages of the seventh-order dense output on every accepted
    /// step (default `true`; Hairer computes them only when `IOUT ≥ 2`). With `false` a step
    /// costs 12 evaluations instead of 15 and [`Integrator::dense`] is the cubic Hermite
    /// interpolant of the step ends (order 3) — enough for systems without events whose
    /// output is only read at step ends.
    pub dense_output: bool,
    /// With [`Dop853Options::dense_output`]: compute the three extra stages only on the
    /// accepted steps across which one of the system's guards changes sign, is zero at an end
    /// or is not finite, and on the first accepted step after every start or restart (the
    /// driver reads that step's output at the end of its settle grace, and a guard that fired
    /// at the reset can cross again with one sign at both ends) (default `false`). Those are
    /// the only steps whose continuous output
    /// [`super::Solver`] reads when it locates events with `EventOptions::samples = 0` and the
    /// caller neither interpolates nor exports the output — a solve read only at its events and
    /// its end, such as the canonical problems ([`crate::studies::canonical`]). On the other
    /// steps the continuous output is the cubic Hermite of the step ends (order 3), and a step
    /// costs 12 evaluations instead of 15. This is what SciPy's `solve_ivp` does for events
    /// without `dense_output=True`. Costs one guard evaluation per accepted step (counted in
    /// [`Counters::guard_evals`]). Not for sampled guards, trajectory output or the many-grain
    /// world, which read the output of every step.
    pub dense_on_crossings: bool,
    /// Fixed-step mode (no error control; every step accepted), as
    /// [`super::Dopri5Options::fixed_step`]: for convergence studies of the eighth-order
    /// solution; `None` (default) is the adaptive method.
    pub fixed_step: Option<f64>,
}

impl Default for Dop853Options {
    fn default() -> Self {
        Self {
            rtol: Tolerance::Scalar(super::DEFAULT_RTOL),
            atol: Tolerance::Scalar(super::DEFAULT_RTOL * super::ATOL_PER_RTOL),
            h0: None,
            h_max: f64::INFINITY,
            h_min: 0.0,
            safety: 0.9,
            fac_min: 0.333,
            fac_max: 6.0,
            beta: 0.0,
            predictive: true,
            nstiff: Some(1000),
            dense_output: true,
            dense_on_crossings: false,
            fixed_step: None,
        }
    }
}

impl Dop853Options {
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
    /// The same settings with the step-size controller of `dop853.f` (classical, β = 0,
    /// safety 0.9, no predictive term): the default before issue 15's controller change,
    /// which reproduces the Fortran code's (and SciPy's `DOP853`'s) step sequence.
    pub fn hairer_controller(self) -> Self {
        Self {
            safety: 0.9,
            beta: 0.0,
            predictive: false,
            ..self
        }
    }
}

// Rows of the work array, each of length n, in one allocation. The stage rows follow the
// Fortran's reuse of K1…K10: K2 and K3 hold stages 2 and 3, then 11 and 12; K4 holds stage 4,
// then the eighth-order increment, then f at the new point; K5 holds stage 5, then the new
// state. The dense output has rows of its own (CONT), so a restart, which rewrites Y and K1
// and uses K2/K3 as scratch for HINIT, leaves the last step's interpolant valid.
//   row 0        Y     the current state
//   row 1        K1    f(t, y) at the current state (FSAL), stage 1 of the next step
//   rows 2..=10  K2…K10
//   row 11       Y1    stage argument (after a step: the twelfth stage's, for the stiffness test)
//   rows 12..=19 CONT  the eight coefficient rows of CONTD8
//   rows 20, 21  RTOL, ATOL
const Y: usize = 0;
const CONT: usize = 12;
const RTOL: usize = 20;
const ATOL: usize = 21;
const ROWS: usize = 22;

/// Splits the work array into its rows (exact-length slices, so the loops over them need no
/// bounds checks). Written out (not `array::from_fn`) so that with `n = N` known every row's
/// length is a constant after inlining.
#[inline(always)]
fn rows(w: &mut [f64], n: usize) -> [&mut [f64]; ROWS] {
    macro_rules! split {
        ($w:ident; $($r:ident),*) => {{
            $(let ($r, $w) = $w.split_at_mut(n);)*
            let _ = $w;
            [$($r),*]
        }};
    }
    split!(w; r0, r1, r2, r3, r4, r5, r6, r7, r8, r9, r10, r11, r12, r13, r14, r15, r16, r17,
        r18, r19, r20, r21)
}

/// Hairer's DOP853: adaptive explicit Runge–Kutta 8(5,3) with dense output of order 7. See the
/// module docs for the method and its sources, [`Dop853Options`] for the settings.
///
/// Work per accepted step: 12 evaluations of `f` (11 stages and the FSAL derivative), plus 3
/// for the dense output when [`Dop853Options::dense_output`] is on; a rejected attempt costs
/// 11. The coefficients of the interpolant are computed at acceptance into rows of their own,
/// so the continuous output of the last step survives a restart.
#[derive(Debug)]
pub struct Dop853 {
    opts: Dop853Options,
    n: usize,
    t: f64,
    t_prev: f64,
    h: f64,
    h_used: f64,
    ln_facold: f64,
    reject: bool,
    /// Predictive controller memory: accepted steps since the last (re)start, and the size
    /// and error of the last accepted step.
    n_acc: u64,
    h_acc: f64,
    ln_err_acc: f64,
    naccpt: u64,
    hlamb: f64,
    iasti: u32,
    nonsti: u32,
    w: Vec<f64>,
    /// Guards at the current point (`dense_on_crossings`), then scratch for the new point.
    g: Vec<f64>,
    /// Whether the last step's continuous output is `CONTD8` (else the cubic Hermite).
    full_dense: bool,
}

// A clone is a checkpoint; `clone_from` reuses the work array (no allocation once sized).
crate::clone_reusing!(impl for Dop853 {
    opts,
    n,
    t,
    t_prev,
    h,
    h_used,
    ln_facold,
    reject,
    n_acc,
    h_acc,
    ln_err_acc,
    naccpt,
    hlamb,
    iasti,
    nonsti,
    w,
    g,
    full_dense,
});

impl Dop853 {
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

    /// A Dop853 with the given settings (checked at `start`).
    pub fn new(opts: Dop853Options) -> Self {
        Self {
            opts,
            n: 0,
            t: 0.0,
            t_prev: 0.0,
            h: 0.0,
            h_used: 0.0,
            ln_facold: LN_FACOLD_MIN,
            reject: false,
            n_acc: 0,
            h_acc: 0.0,
            ln_err_acc: LN_ERR_ACC_MIN,
            naccpt: 0,
            hlamb: 0.0,
            iasti: 0,
            nonsti: 0,
            w: Vec::new(),
            g: Vec::new(),
            full_dense: false,
        }
    }

    /// The settings.
    pub fn options(&self) -> &Dop853Options {
        &self.opts
    }

    /// The step size (s) of the last accepted step.
    pub fn last_step_size(&self) -> f64 {
        self.h_used
    }

    fn row(&self, r: usize) -> &[f64] {
        &self.w[r * self.n..(r + 1) * self.n]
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
        if o.nstiff == Some(0) {
            return bad("nstiff", 0.0, "must be >= 1 (None switches the test off)");
        }
        Ok(())
    }

    /// Hairer's initial step (`HINIT` in dop853.f, `IORD = 8`), from the current state and
    /// `K1`: `h` such that `h⁸ · max(‖f‖, ‖f'‖) = 0.01`, at most `100 h_Euler` and `h_max`.
    /// Uses K2 and K3 as scratch, never the dense-output rows.
    fn initial_step<S: System + ?Sized>(&mut self, sys: &S, ctr: &mut Counters) -> f64 {
        let n = self.n;
        let t = self.t;
        let h_max = self.opts.h_max;
        let [y, f, f1, y1, .., rtol, atol] = rows(&mut self.w, n);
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
            8,
            h_max,
            ctr,
        )
    }

    /// Moves to `(t, y)`: state, FSAL derivative, controller memory. Leaves the dense-output
    /// rows alone, so the last step's continuous output stays valid.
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
        self.ln_facold = LN_FACOLD_MIN;
        self.n_acc = 0;
        if !self.g.is_empty() {
            // The first step after a (re)start always gets the dense stages: the driver reads
            // its output at `t + τ` (the settle grace) and takes the starting sign of a guard
            // that fired (or is zero) there, not at `t`. A reset leaves such a guard a
            // rounding error on either side of zero, so the sign at `t` says nothing: a
            // geometric-bed rebound into the next bed grain crosses the bed guard on that step
            // with the same sign at both ends. NaN reads as a crossing.
            let m = self.g.len() / 2;
            self.g[..m].fill(f64::NAN);
        }
        check_finite(t, f)
    }
}

impl<S: System + ?Sized> Integrator<S> for Dop853 {
    fn name(&self) -> &'static str {
        "dop853"
    }
    fn order(&self) -> u32 {
        8
    }
    /// 7 with [`Dop853Options::dense_output`] (`CONTD8`), 3 without (cubic Hermite). With
    /// [`Dop853Options::dense_on_crossings`], 7 on the steps across which a guard changes
    /// sign (the steps the driver locates events on) and 3 on the others.
    fn dense_order(&self) -> u32 {
        if self.opts.dense_output {
            7
        } else {
            3
        }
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
        self.g.clear();
        if self.opts.dense_output && self.opts.dense_on_crossings {
            self.g.resize(2 * sys.n_events(), 0.0);
        }
        self.full_dense = false;
        self.naccpt = 0;
        self.hlamb = 0.0;
        self.iasti = 0;
        self.nonsti = 0;
        self.reinit(sys, t, y, ctr)?;
        // A zero-length "last step" at the start point.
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
    /// `min(h_previous, HINIT at the new state)`.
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

    /// `CONTD8` of dop853.f: with `s = (t − t_prev)/h`, `s₁ = 1 − s`,
    /// `y(s) = r0 + s(r1 + s₁(r2 + s(r3 + s₁(r4 + s(r5 + s₁(r6 + s r7))))))`.
    fn dense(&self, t: f64, out: &mut [f64]) {
        let n = self.n;
        if self.h_used == 0.0 {
            out.copy_from_slice(self.row(Y));
            return;
        }
        let s = (t - self.t_prev) / self.h_used;
        let s1 = 1.0 - s;
        let c = &self.w[CONT * n..(CONT + 8) * n];
        let r = |k: usize, i: usize| c[k * n + i];
        for i in 0..n {
            let cona = r(4, i) + s * (r(5, i) + s1 * (r(6, i) + s * r(7, i)));
            out[i] = r(0, i) + s * (r(1, i) + s1 * (r(2, i) + s * (r(3, i) + s1 * cona)));
        }
    }

    /// The `CONTD8` rows (8 terms; 4 without dense output: its cubic Hermite).
    fn export_dense(&self, out: &mut [[f64; DENSE_TERMS]]) -> DenseBasis {
        let n = self.n;
        if self.h_used == 0.0 {
            for (i, o) in out.iter_mut().enumerate() {
                o[0] = self.w[Y * n + i];
            }
            return DenseBasis {
                t0: self.t,
                h: 0.0,
                terms: 1,
            };
        }
        let terms = if self.full_dense { 8 } else { 4 };
        let c = &self.w[CONT * n..(CONT + 8) * n];
        for (i, o) in out.iter_mut().enumerate() {
            for k in 0..terms {
                o[k] = c[k * n + i];
            }
        }
        DenseBasis {
            t0: self.t_prev,
            h: self.h_used,
            terms,
        }
    }

    fn next_step_size(&self) -> f64 {
        self.h
    }
    fn is_fixed_step(&self) -> bool {
        self.opts.fixed_step.is_some()
    }
}

impl Dop853 {
    /// One accepted step for dimension `N` (`N = 0`: the runtime dimension), retrying rejected
    /// attempts (dop853.f, `DP86CO` labels 1–67).
    #[inline(always)]
    fn step_n<const N: usize, S: System + ?Sized>(
        &mut self,
        sys: &S,
        t_limit: f64,
        ctr: &mut Counters,
    ) -> Result<(), IntegrationError> {
        let n = if N == 0 { self.n } else { N };
        let gains = PiGains {
            expo1: 1.0 / 8.0 - self.opts.beta * 0.2,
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
            let [y, k1, k2, k3, k4, k5, k6, k7, k8, k9, k10, y1, .., rtol, atol] =
                rows(&mut self.w, n);
            // The twelve stages (labels 22–35); the first is the FSAL derivative in K1.
            for i in 0..n {
                y1[i] = y[i] + h * A21 * k1[i];
            }
            sys.rhs(t + C2 * h, y1, k2);
            for i in 0..n {
                y1[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
            }
            sys.rhs(t + C3 * h, y1, k3);
            for i in 0..n {
                y1[i] = y[i] + h * (A41 * k1[i] + A43 * k3[i]);
            }
            sys.rhs(t + C4 * h, y1, k4);
            for i in 0..n {
                y1[i] = y[i] + h * (A51 * k1[i] + A53 * k3[i] + A54 * k4[i]);
            }
            sys.rhs(t + C5 * h, y1, k5);
            for i in 0..n {
                y1[i] = y[i] + h * (A61 * k1[i] + A64 * k4[i] + A65 * k5[i]);
            }
            sys.rhs(t + C6 * h, y1, k6);
            for i in 0..n {
                y1[i] = y[i] + h * (A71 * k1[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
            }
            sys.rhs(t + C7 * h, y1, k7);
            for i in 0..n {
                y1[i] = y[i]
                    + h * (A81 * k1[i] + A84 * k4[i] + A85 * k5[i] + A86 * k6[i] + A87 * k7[i]);
            }
            sys.rhs(t + C8 * h, y1, k8);
            for i in 0..n {
                y1[i] = y[i]
                    + h * (A91 * k1[i]
                        + A94 * k4[i]
                        + A95 * k5[i]
                        + A96 * k6[i]
                        + A97 * k7[i]
                        + A98 * k8[i]);
            }
            sys.rhs(t + C9 * h, y1, k9);
            for i in 0..n {
                y1[i] = y[i]
                    + h * (A101 * k1[i]
                        + A104 * k4[i]
                        + A105 * k5[i]
                        + A106 * k6[i]
                        + A107 * k7[i]
                        + A108 * k8[i]
                        + A109 * k9[i]);
            }
            sys.rhs(t + C10 * h, y1, k10);
            for i in 0..n {
                y1[i] = y[i]
                    + h * (A111 * k1[i]
                        + A114 * k4[i]
                        + A115 * k5[i]
                        + A116 * k6[i]
                        + A117 * k7[i]
                        + A118 * k8[i]
                        + A119 * k9[i]
                        + A1110 * k10[i]);
            }
            // Stage 11 into K2.
            sys.rhs(t + C11 * h, y1, k2);
            for i in 0..n {
                y1[i] = y[i]
                    + h * (A121 * k1[i]
                        + A124 * k4[i]
                        + A125 * k5[i]
                        + A126 * k6[i]
                        + A127 * k7[i]
                        + A128 * k8[i]
                        + A129 * k9[i]
                        + A1210 * k10[i]
                        + A1211 * k2[i]);
            }
            // Stage 12 into K3.
            sys.rhs(t1, y1, k3);
            ctr.rhs_evals += 11;
            // The eighth-order increment into K4, the new state into K5.
            for i in 0..n {
                k4[i] = B1 * k1[i]
                    + B6 * k6[i]
                    + B7 * k7[i]
                    + B8 * k8[i]
                    + B9 * k9[i]
                    + B10 * k10[i]
                    + B11 * k2[i]
                    + B12 * k3[i];
                k5[i] = y[i] + h * k4[i];
            }

            if let Some(dt) = self.opts.fixed_step {
                check_finite(t1, k5)?;
                self.accept::<N, S>(sys, t, t1, h, ctr);
                self.h = dt;
                return Ok(());
            }

            // Error estimate (labels 41–42): the fifth-order one corrected by the third-order
            // one, err = h·err5² / √(n·(err5² + 0.01·err3²)).
            let (mut err5, mut err3) = (0.0, 0.0);
            for i in 0..n {
                let sk = atol[i] + rtol[i] * y[i].abs().max(k5[i].abs());
                let e3 = k4[i] - BHH1 * k1[i] - BHH2 * k9[i] - BHH3 * k3[i];
                err3 += (e3 / sk) * (e3 / sk);
                let e5 = ER1 * k1[i]
                    + ER6 * k6[i]
                    + ER7 * k7[i]
                    + ER8 * k8[i]
                    + ER9 * k9[i]
                    + ER10 * k10[i]
                    + ER11 * k2[i]
                    + ER12 * k3[i];
                err5 += (e5 / sk) * (e5 / sk);
            }
            let mut deno = err5 + 0.01 * err3;
            if deno <= 0.0 {
                deno = 1.0;
            }
            let err = h.abs() * err5 * (1.0 / (n as f64 * deno)).sqrt();

            // Step-size control (label 42 ff.).
            if err <= 1.0 {
                check_finite(t1, k5)?;
            }
            non_finite = non_finite_attempt(t1, err, &[k5, k4, k3]);
            let mut m = self.memory();
            let verdict = pi_control(err, h, &mut m, &gains);
            self.set_memory(m);
            match verdict {
                Ok(h_new) => {
                    self.accept::<N, S>(sys, t, t1, h, ctr);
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

    /// Accepts the step just computed (labels 58–67): the FSAL derivative at the new point,
    /// the stiffness test, the dense-output coefficients (with the three extra stages), then
    /// the new state and derivative become the current point.
    #[allow(clippy::manual_memcpy)] // element loops: see `Dopri5::accept`
    #[inline(always)]
    fn accept<const N: usize, S: System + ?Sized>(
        &mut self,
        sys: &S,
        t: f64,
        t1: f64,
        h: f64,
        ctr: &mut Counters,
    ) {
        let n = if N == 0 { self.n } else { N };
        let [y, k1, k2, k3, k4, k5, k6, k7, k8, k9, k10, y1, c0, c1, c2, c3, c4, c5, c6, c7, ..] =
            rows(&mut self.w, n);
        // Stage 13 (FSAL): f at the new point into K4.
        sys.rhs(t1, k5, k4);
        ctr.rhs_evals += 1;
        self.naccpt += 1;

        // Stiffness test (label 64): hλ ≈ h‖f(y1) − k12‖ / ‖y1 − y12‖ with the twelfth
        // stage's argument and value (both at t + h).
        if let Some(nstiff) = self.opts.nstiff {
            if self.naccpt.is_multiple_of(nstiff) || self.iasti > 0 {
                let (mut stnum, mut stden) = (0.0, 0.0);
                for i in 0..n {
                    stnum += (k4[i] - k3[i]) * (k4[i] - k3[i]);
                    stden += (k5[i] - y1[i]) * (k5[i] - y1[i]);
                }
                if stden > 0.0 {
                    self.hlamb = h.abs() * (stnum / stden).sqrt();
                }
                if self.hlamb > 6.1 {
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

        // Dense output (label 62): the Hermite part, then the seventh-order correction.
        for i in 0..n {
            let ydiff = k5[i] - y[i];
            let bspl = h * k1[i] - ydiff;
            c0[i] = y[i];
            c1[i] = ydiff;
            c2[i] = bspl;
            c3[i] = ydiff - h * k4[i] - bspl;
        }
        // With `dense_on_crossings`, the extra stages only where a guard changes sign over the
        // step (the only steps whose output the driver reads, see the option).
        let full = self.opts.dense_output
            && (!self.opts.dense_on_crossings
                || !self.g.is_empty() && {
                    // (A system without events is read only at step ends: no stages.)
                    let m = self.g.len() / 2;
                    let (g0, g1) = self.g.split_at_mut(m);
                    sys.guards(t1, k5, g1);
                    ctr.guard_evals += 1;
                    // `!(a·b > 0)`: a sign change, a zero or a NaN at either end.
                    let crossed = g0.iter().zip(g1.iter()).any(|(a, b)| !(a * b > 0.0));
                    g0.copy_from_slice(g1);
                    crossed
                });
        self.full_dense = full;
        if !full {
            // The cubic Hermite: the correction rows of an earlier CONTD8 step are cleared.
            for i in 0..n {
                c4[i] = 0.0;
                c5[i] = 0.0;
                c6[i] = 0.0;
                c7[i] = 0.0;
            }
        } else {
            for i in 0..n {
                let (k1, k6, k7, k8, k9, k10, k11, k12) =
                    (k1[i], k6[i], k7[i], k8[i], k9[i], k10[i], k2[i], k3[i]);
                c4[i] = D41 * k1
                    + D46 * k6
                    + D47 * k7
                    + D48 * k8
                    + D49 * k9
                    + D410 * k10
                    + D411 * k11
                    + D412 * k12;
                c5[i] = D51 * k1
                    + D56 * k6
                    + D57 * k7
                    + D58 * k8
                    + D59 * k9
                    + D510 * k10
                    + D511 * k11
                    + D512 * k12;
                c6[i] = D61 * k1
                    + D66 * k6
                    + D67 * k7
                    + D68 * k8
                    + D69 * k9
                    + D610 * k10
                    + D611 * k11
                    + D612 * k12;
                c7[i] = D71 * k1
                    + D76 * k6
                    + D77 * k7
                    + D78 * k8
                    + D79 * k9
                    + D710 * k10
                    + D711 * k11
                    + D712 * k12;
            }
            // The three extra stages (labels 51–53): stage 14 into K10, 15 into K2, 16 into K3.
            for i in 0..n {
                y1[i] = y[i]
                    + h * (A141 * k1[i]
                        + A147 * k7[i]
                        + A148 * k8[i]
                        + A149 * k9[i]
                        + A1410 * k10[i]
                        + A1411 * k2[i]
                        + A1412 * k3[i]
                        + A1413 * k4[i]);
            }
            sys.rhs(t + C14 * h, y1, k10);
            for i in 0..n {
                y1[i] = y[i]
                    + h * (A151 * k1[i]
                        + A156 * k6[i]
                        + A157 * k7[i]
                        + A158 * k8[i]
                        + A1511 * k2[i]
                        + A1512 * k3[i]
                        + A1513 * k4[i]
                        + A1514 * k10[i]);
            }
            sys.rhs(t + C15 * h, y1, k2);
            for i in 0..n {
                y1[i] = y[i]
                    + h * (A161 * k1[i]
                        + A166 * k6[i]
                        + A167 * k7[i]
                        + A168 * k8[i]
                        + A169 * k9[i]
                        + A1613 * k4[i]
                        + A1614 * k10[i]
                        + A1615 * k2[i]);
            }
            sys.rhs(t + C16 * h, y1, k3);
            ctr.rhs_evals += 3;
            // Final preparation (label 63).
            for i in 0..n {
                let (k13, k14, k15, k16) = (k4[i], k10[i], k2[i], k3[i]);
                c4[i] = h * (c4[i] + D413 * k13 + D414 * k14 + D415 * k15 + D416 * k16);
                c5[i] = h * (c5[i] + D513 * k13 + D514 * k14 + D515 * k15 + D516 * k16);
                c6[i] = h * (c6[i] + D613 * k13 + D614 * k14 + D615 * k15 + D616 * k16);
                c7[i] = h * (c7[i] + D713 * k13 + D714 * k14 + D715 * k15 + D716 * k16);
            }
        }

        // The new point (label 67).
        for i in 0..n {
            k1[i] = k4[i];
            y[i] = k5[i];
        }
        self.t_prev = t;
        self.t = t1;
        self.h_used = h;
        ctr.steps_accepted += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-14 * (1.0 + b.abs())
    }

    /// Row sums of the tableau equal the nodes (`Σ_j a_ij = c_i`), the weights sum to 1 and
    /// the error coefficients to 0: catches a mistyped or misplaced coefficient.
    #[test]
    fn tableau_is_consistent() {
        let rows: [(f64, &[f64]); 15] = [
            (C2, &[A21]),
            (C3, &[A31, A32]),
            (C4, &[A41, A43]),
            (C5, &[A51, A53, A54]),
            (C6, &[A61, A64, A65]),
            (C7, &[A71, A74, A75, A76]),
            (C8, &[A81, A84, A85, A86, A87]),
            (C9, &[A91, A94, A95, A96, A97, A98]),
            (C10, &[A101, A104, A105, A106, A107, A108, A109]),
            (C11, &[A111, A114, A115, A116, A117, A118, A119, A1110]),
            (
                1.0,
                &[A121, A124, A125, A126, A127, A128, A129, A1210, A1211],
            ),
            (C14, &[A141, A147, A148, A149, A1410, A1411, A1412, A1413]),
            (C15, &[A151, A156, A157, A158, A1511, A1512, A1513, A1514]),
            (C16, &[A161, A166, A167, A168, A169, A1613, A1614, A1615]),
            (1.0, &[B1, B6, B7, B8, B9, B10, B11, B12]),
        ];
        for (k, (c, a)) in rows.iter().enumerate() {
            let s: f64 = a.iter().sum();
            assert!(close(s, *c), "row {k}: Σa = {s}, c = {c}");
        }
        let er = [ER1, ER6, ER7, ER8, ER9, ER10, ER11, ER12];
        assert!(er.iter().sum::<f64>().abs() < 1e-14);
        assert!(close(BHH1 + BHH2 + BHH3, 1.0));
        // The interpolant's correction rows vanish on constants (Σ_j d_ij = 0).
        for d in [
            [
                D41, D46, D47, D48, D49, D410, D411, D412, D413, D414, D415, D416,
            ],
            [
                D51, D56, D57, D58, D59, D510, D511, D512, D513, D514, D515, D516,
            ],
            [
                D61, D66, D67, D68, D69, D610, D611, D612, D613, D614, D615, D616,
            ],
            [
                D71, D76, D77, D78, D79, D710, D711, D712, D713, D714, D715, D716,
            ],
        ] {
            let s: f64 = d.iter().sum();
            assert!(s.abs() < 1e-12, "Σd = {s}");
        }
    }
}
