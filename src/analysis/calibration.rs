//! The paper's experimental analysis (Eqs. 4–10): measured grain–grain collisions →
//! momentum-adjusted velocities → collision angle Φ and coefficient β → the fitted laws.
//!
//! **Convention.** Each collision is measured on two frames `dt` apart, the contact halfway:
//! the "before" velocities are taken `dt/2` before contact, the "after" velocities `dt/2`
//! after. Between them each grain's submerged weight acts for `dt`. Per grain mass, and for
//! the pair of equal grains together, that is the impulse `J/m = −2 (1 − ρ_f/ρ_s) g dt` in
//! z, 0 in x. Eqs. 7–8 read
//! `(1+k_A)V_Ai + (1+k_B)V_Bi + J/m = (1+k_C)V_Af + (1+k_D)V_Bf` (x and z); the adjustment
//! `k` is the minimum-norm solution of this 2×4 linear system (what Eqs. 5–6 intend; as
//! printed they are garbled). After the adjustment, each grain's velocity is moved to the
//! contact instant (`± (1 − ρ_f/ρ_s) g dt/2` in z). The contact normal comes from the
//! positions, `φ = atan2(z_B − z_A, x_B − x_A)`; `Φ` follows from Eq. 12, and β from Eq. 3
//! with its misprint `m_Ai` read as `m_A`.

use std::path::Path;

use faer::Mat;

use super::bootstrap::{Bootstrap, Interval};
use super::eiv::{corrected_fit, estimate_noise, predictive, EivOptions, NoiseEstimate};

/// One measured collision (a CSV row). SI units.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Measurement {
    /// Identifier.
    pub id: u64,
    /// Time between the two frames (s).
    pub dt: f64,
    /// Grain mass (kg); optional (the analysis assumes equal grains).
    pub m: Option<f64>,
    /// Diameter (m).
    pub d: f64,
    /// Grain density (kg/m³).
    pub rho_s: f64,
    /// Fluid density (kg/m³).
    pub rho_f: f64,
    /// Positions at contact (m).
    pub xa: f64,
    /// See `xa`.
    pub za: f64,
    /// See `xa`.
    pub xb: f64,
    /// See `xa`.
    pub zb: f64,
    /// Velocities before (m/s).
    pub uai: f64,
    /// See `uai`.
    pub wai: f64,
    /// See `uai`.
    pub ubi: f64,
    /// See `uai`.
    pub wbi: f64,
    /// Velocities after (m/s).
    pub uaf: f64,
    /// See `uaf`.
    pub waf: f64,
    /// See `uaf`.
    pub ubf: f64,
    /// See `uaf`.
    pub wbf: f64,
}

/// The analysis of one collision.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Analysed {
    /// Identifier.
    pub id: u64,
    /// The adjustment `(k_A, k_B, k_C, k_D)`.
    pub k: [f64; 4],
    /// Kept (all |k| within the threshold).
    pub kept: bool,
    /// Angle of the contact normal to the x axis (rad).
    pub phi: f64,
    /// Dimensionless angle Φ ∈ [−½, ½] (Eq. 12).
    #[serde(rename = "Phi")]
    pub big_phi: f64,
    /// β (Eq. 3).
    pub beta: f64,
    /// Tangential-invariance residual: `|Δv_A,t| + |Δv_B,t|` (m/s).
    pub tangential_residual: f64,
}

/// A row that could not be used, with its line number in the file: the physical line where
/// the row starts (header = line 1; blank lines and quoted line breaks count).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BadRow {
    /// Line number.
    pub line: usize,
    /// Why.
    pub reason: String,
}

/// Why a calibration failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationError {
    /// The file could not be read.
    #[error("cannot read {path}")]
    Io {
        /// The file (or the name given to [`parse_csv`]).
        path: String,
        /// What the system (or the CSV reader) said.
        #[source]
        source: std::io::Error,
    },
    /// The header lacks a required column.
    #[error("{path}: missing column `{column}` (required: id, dt, d, rho_s, rho_f, xa, za, xb, zb, uai, wai, ubi, wbi, uaf, waf, ubf, wbf; optional: m)")]
    MissingColumn {
        /// The file.
        path: String,
        /// The first required column missing.
        column: &'static str,
    },
    /// The header names a column that is read twice (which of the two is meant is not clear).
    #[error("{path}: line 1: column `{column}` twice; remove or rename one")]
    DuplicateColumn {
        /// The file.
        path: String,
        /// The column named twice.
        column: String,
    },
    /// No usable row (the bad ones are listed).
    #[error("{}", no_usable_message(path, bad))]
    NoUsableRows {
        /// The file.
        path: String,
        /// Every row, with why it could not be used.
        bad: Vec<BadRow>,
    },
    /// Fewer kept collisions than a fit needs.
    #[error("only {kept} collisions kept (|k| ≤ {threshold}); the fits need at least 5")]
    TooFewKept {
        /// Collisions kept.
        kept: usize,
        /// The |k| threshold used.
        threshold: f64,
    },
    /// Every row has the same velocities before and after: nothing collided, and a fit would
    /// report β with standard errors of 0.
    #[error("no collision in the data: on all {rows} rows the velocities after equal those before (uaf = uai, waf = wai, ubf = ubi, wbf = wbi); give measured collisions")]
    NoVelocityChange {
        /// Rows read.
        rows: usize,
    },
    /// The fit of β could not be made; `reason` says why (e.g. overflow).
    #[error("the fit of β failed: {reason}")]
    FitFailed {
        /// Why, with the numbers.
        reason: String,
    },
}

/// Largest speed accepted in a row (m/s): a thousand times the ~1 m/s of the flume grains;
/// above about 1e150 m/s the products of Eqs. 3–8 overflow.
pub const MAX_SPEED: f64 = 1e3;
/// Largest |position| accepted in a row (m).
pub const MAX_POSITION: f64 = 1e3;

const REQUIRED: [&str; 17] = [
    "id", "dt", "d", "rho_s", "rho_f", "xa", "za", "xb", "zb", "uai", "wai", "ubi", "wbi", "uaf",
    "waf", "ubf", "wbf",
];

/// Reads measurements; bad rows are returned with their line numbers, never dropped silently.
pub fn read_csv(path: &Path) -> Result<(Vec<Measurement>, Vec<BadRow>), CalibrationError> {
    let p = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| CalibrationError::Io {
        path: p.clone(),
        source,
    })?;
    parse_csv(&text, &p)
}

/// Parses measurements from CSV text (see [`read_csv`]).
pub fn parse_csv(
    text: &str,
    name: &str,
) -> Result<(Vec<Measurement>, Vec<BadRow>), CalibrationError> {
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(text.as_bytes());
    let headers = rdr
        .headers()
        .map_err(|e| CalibrationError::Io {
            path: name.into(),
            source: std::io::Error::other(e),
        })?
        .clone();
    let col = |c: &str| headers.iter().position(|h| h == c);
    // A column that is read, named twice: refused as the release-file reader refuses it
    // (trial 18: the first was used silently). Extra columns that are not read may repeat.
    if let Some(c) = REQUIRED
        .iter()
        .chain(&["m"])
        .find(|c| headers.iter().filter(|h| h == *c).count() > 1)
    {
        return Err(CalibrationError::DuplicateColumn {
            path: name.into(),
            column: (*c).into(),
        });
    }
    let mut idx = [0usize; 17];
    for (k, c) in REQUIRED.iter().enumerate() {
        idx[k] = col(c).ok_or(CalibrationError::MissingColumn {
            path: name.into(),
            column: c,
        })?;
    }
    let m_col = col("m");
    let mut good = Vec::new();
    let mut bad = Vec::new();
    // Line numbers are physical lines of the file (blank lines and line breaks inside quoted
    // fields count), as an editor shows them: from the byte offset where the csv reader says
    // a record starts, skipping the blank lines it skipped, counting line breaks before it.
    let mut lines = LineCounter::new(text);
    for rec in rdr.records() {
        let rec = match rec {
            Ok(r) => r,
            Err(e) => {
                let line = lines.line_at(e.position().map(|p| p.byte()));
                bad.push(BadRow {
                    line,
                    reason: e.to_string(),
                });
                continue;
            }
        };
        let line = lines.line_at(rec.position().map(|p| p.byte()));
        let get = |k: usize| -> Result<f64, String> {
            let c = REQUIRED[k];
            let cell = rec
                .get(idx[k])
                .ok_or_else(|| format!("column `{c}` is missing on this row"))?;
            let v: f64 = cell
                .parse()
                .map_err(|_| format!("column `{c}` = `{cell}` is not a number"))?;
            if !v.is_finite() {
                return Err(format!("column `{c}` = {v} is not finite"));
            }
            Ok(v)
        };
        let row = (|| -> Result<Measurement, String> {
            let id = rec.get(idx[0]).unwrap_or("").parse::<u64>().map_err(|_| {
                format!(
                    "column `id` = `{}` is not a whole number",
                    rec.get(idx[0]).unwrap_or("")
                )
            })?;
            let v: Vec<f64> = (1..17).map(get).collect::<Result<_, _>>()?;
            let m = match m_col.and_then(|c| rec.get(c)).filter(|s| !s.is_empty()) {
                Some(s) => Some(
                    s.parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite() && *x > 0.0)
                        .ok_or(format!("column `m` = `{s}` must be a number > 0"))?,
                ),
                None => None,
            };
            let r = Measurement {
                id,
                dt: v[0],
                m,
                d: v[1],
                rho_s: v[2],
                rho_f: v[3],
                xa: v[4],
                za: v[5],
                xb: v[6],
                zb: v[7],
                uai: v[8],
                wai: v[9],
                ubi: v[10],
                wbi: v[11],
                uaf: v[12],
                waf: v[13],
                ubf: v[14],
                wbf: v[15],
            };
            if !(r.dt > 0.0) {
                return Err(format!(
                    "dt = {} must be > 0 (the time between the two frames)",
                    r.dt
                ));
            }
            if !(r.d > 0.0) {
                return Err(format!("d = {} must be > 0", r.d));
            }
            if !(r.rho_s > 0.0 && r.rho_f > 0.0) {
                return Err(format!(
                    "rho_s = {}, rho_f = {}: densities must be > 0",
                    r.rho_s, r.rho_f
                ));
            }
            for (name, v) in [
                ("uai", r.uai),
                ("wai", r.wai),
                ("ubi", r.ubi),
                ("wbi", r.wbi),
                ("uaf", r.uaf),
                ("waf", r.waf),
                ("ubf", r.ubf),
                ("wbf", r.wbf),
            ] {
                if v.abs() > MAX_SPEED {
                    return Err(format!(
                        "{name} = {v:e} m/s: a velocity must be within ±{MAX_SPEED:e} m/s"
                    ));
                }
            }
            for (name, v) in [("xa", r.xa), ("za", r.za), ("xb", r.xb), ("zb", r.zb)] {
                if v.abs() > MAX_POSITION {
                    return Err(format!(
                        "{name} = {v:e} m: a position must be within ±{MAX_POSITION:e} m"
                    ));
                }
            }
            if r.xa == r.xb && r.za == r.zb {
                return Err(
                    "identical positions of A and B: the contact normal is undefined".into(),
                );
            }
            Ok(r)
        })();
        match row {
            Ok(r) => good.push(r),
            Err(reason) => bad.push(BadRow { line, reason }),
        }
    }
    if good.is_empty() {
        return Err(CalibrationError::NoUsableRows {
            path: name.into(),
            bad,
        });
    }
    Ok((good, bad))
}

/// The message of [`CalibrationError::NoUsableRows`]: the first bad row and why, or, for a
/// file with a header and no data rows, that (it used to read "0 bad rows; first: line 0: ").
fn no_usable_message(path: &str, bad: &[BadRow]) -> String {
    match bad.first() {
        Some(b) => format!(
            "{path}: no usable collision ({} bad rows; first: line {}: {})",
            bad.len(),
            b.line,
            b.reason
        ),
        None => format!("{path}: no usable collision: the file has a header but no data rows"),
    }
}

/// Physical line numbers from byte offsets, counted incrementally (offsets only grow).
struct LineCounter<'a> {
    text: &'a [u8],
    byte: usize,
    line: usize,
}

impl<'a> LineCounter<'a> {
    fn new(text: &'a str) -> Self {
        Self {
            text: text.as_bytes(),
            byte: 0,
            line: 1,
        }
    }

    /// The line of the first non-blank character at or after `byte` (the record start); with
    /// no offset, the line after the last one.
    fn line_at(&mut self, byte: Option<u64>) -> usize {
        let Some(b) = byte else {
            return self.line + 1;
        };
        let mut b = (b as usize).min(self.text.len());
        while b < self.text.len() && matches!(self.text[b], b'\n' | b'\r') {
            b += 1;
        }
        if b >= self.byte {
            self.line += self.text[self.byte..b]
                .iter()
                .filter(|c| **c == b'\n')
                .count();
            self.byte = b;
        }
        self.line
    }
}

/// The 2×4 system of Eqs. 7–8, `M k = r`.
pub fn momentum_system(c: &Measurement, gravity: f64) -> ([[f64; 4]; 2], [f64; 2]) {
    let jm = -2.0 * (1.0 - c.rho_f / c.rho_s) * gravity * c.dt;
    let m = [
        [c.uai, c.ubi, -c.uaf, -c.ubf],
        [c.wai, c.wbi, -c.waf, -c.wbf],
    ];
    let r = [
        c.uaf + c.ubf - c.uai - c.ubi,
        c.waf + c.wbf - c.wai - c.wbi - jm,
    ];
    (m, r)
}

/// The minimum-norm solution of `M k = r` (2×4, full row rank) by the QR factorisation of Mᵀ
/// (faer): `Mᵀ = QR ⇒ k = Q R⁻ᵀ r`.
pub fn min_norm_k(m: &[[f64; 4]; 2], r: &[f64; 2]) -> [f64; 4] {
    let mt = Mat::from_fn(4, 2, |i, j| m[j][i]);
    let qr = mt.qr();
    let q = qr.compute_thin_Q();
    let rr = qr.thin_R();
    // Rᵀ z = r (lower triangular).
    let z0 = r[0] / rr[(0, 0)];
    let z1 = (r[1] - rr[(0, 1)] * z0) / rr[(1, 1)];
    let mut k = [0.0; 4];
    for (i, ki) in k.iter_mut().enumerate() {
        *ki = q[(i, 0)] * z0 + q[(i, 1)] * z1;
    }
    k
}

/// Analyses one collision with the |k| threshold.
pub fn analyse(c: &Measurement, threshold: f64, gravity: f64) -> Analysed {
    let (m, r) = momentum_system(c, gravity);
    let k = min_norm_k(&m, &r);
    let kept = k.iter().all(|x| x.abs() <= threshold);
    let half_drift = (1.0 - c.rho_f / c.rho_s) * gravity * c.dt / 2.0;
    // Adjusted, then moved to the contact instant.
    let va = [(1.0 + k[0]) * c.uai, (1.0 + k[0]) * c.wai - half_drift];
    let vb = [(1.0 + k[1]) * c.ubi, (1.0 + k[1]) * c.wbi - half_drift];
    let wa = [(1.0 + k[2]) * c.uaf, (1.0 + k[2]) * c.waf + half_drift];
    let wb = [(1.0 + k[3]) * c.ubf, (1.0 + k[3]) * c.wbf + half_drift];
    let phi = (c.zb - c.za).atan2(c.xb - c.xa);
    let rel = (va[1] - vb[1]).atan2(va[0] - vb[0]);
    // Eq. 12: φ = Φπ + atan2(Δw, Δu), Φ wrapped to [−½, ½).
    let mut big_phi = (phi - rel) / std::f64::consts::PI;
    big_phi -= (big_phi + 0.5).floor();
    let n = [phi.cos(), phi.sin()];
    let t = [-n[1], n[0]];
    let dot = |a: [f64; 2], b: [f64; 2]| a[0] * b[0] + a[1] * b[1];
    let ma = c.m.unwrap_or(1.0);
    let mb = ma;
    // Eq. 3 (m_Ai read as m_A).
    let beta = -(mb * dot(wb, n) - ma * dot(wa, n)) / (mb * dot(vb, n) - ma * dot(va, n));
    let tangential_residual = (dot(wa, t) - dot(va, t)).abs() + (dot(wb, t) - dot(vb, t)).abs();
    Analysed {
        id: c.id,
        k,
        kept,
        phi,
        big_phi,
        beta,
        tangential_residual,
    }
}

/// A lognormal fitted by maximum likelihood.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LogNormalFit {
    /// μ of ln β.
    pub mu_ln: f64,
    /// σ of ln β.
    pub sigma_ln: f64,
    /// Standard error of μ.
    pub se_mu: f64,
    /// Standard error of σ.
    pub se_sigma: f64,
    /// Covariance of the estimates of μ and σ.
    pub cov_mu_sigma: f64,
    /// Estimates above the censoring point (used as observed).
    pub n_observed: usize,
    /// Estimates at or below it, treated as left-censored.
    pub n_censored: usize,
    /// The censoring point: the smallest positive estimate.
    pub censor_at: f64,
}

/// Standard normal distribution function (erfc by the Numerical Recipes rational
/// approximation, relative error < 1.2e-7).
pub fn normal_cdf(x: f64) -> f64 {
    let z = -x / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.5 * z.abs());
    let y = t
        * (-z * z - 1.26551223
            + t * (1.00002368
                + t * (0.37409196
                    + t * (0.09678418
                        + t * (-0.18628806
                            + t * (0.27886807
                                + t * (-1.13520398
                                    + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277)))))))))
            .exp();
    let erfc = if z >= 0.0 { y } else { 2.0 - y };
    0.5 * erfc
}

/// Lognormal fit of `beta` by maximum likelihood. Estimates ≤ 0 (measurement noise on small
/// β) are not dropped, which would bias μ upward: they enter as left-censored at the smallest
/// positive estimate, `P(β ≤ c) = Φ((ln c − μ)/σ)`. Newton's method on `(μ, ln σ)` from the
/// uncensored estimates; standard errors from the inverse observed information.
pub fn fit_lognormal(beta: &[f64]) -> Option<LogNormalFit> {
    fit_lognormal_at(beta, None)
}

/// [`fit_lognormal`] with a given censoring point `ln_censor` (of ln β): estimates with
/// `ln β ≥ ln_censor` are observed, the others (and β ≤ 0) left-censored at it. `None`: the
/// smallest positive estimate, as [`fit_lognormal`]. With the censoring point of a sample's
/// own fit it gives that fit exactly (the corrected fit, [`super::eiv`], fits simulated data
/// with the data's censoring point so that its binding function is continuous).
pub fn fit_lognormal_at(beta: &[f64], ln_censor: Option<f64>) -> Option<LogNormalFit> {
    let pos = beta.iter().filter(|b| **b > 0.0).map(|b| b.ln());
    let obs: Vec<f64> = match ln_censor {
        Some(c) => pos.filter(|x| *x >= c).collect(),
        None => pos.collect(),
    };
    let n_cens = beta.len() - obs.len();
    if obs.len() < 2 {
        return None;
    }
    // The smallest positive estimate is the censoring point; it counts as observed.
    let c = ln_censor.unwrap_or_else(|| obs.iter().copied().fold(f64::INFINITY, f64::min));
    let loglik = |mu: f64, ls: f64| {
        let s = ls.exp();
        let mut l = 0.0;
        for x in &obs {
            l += -ls - 0.5 * ((x - mu) / s).powi(2);
        }
        if n_cens > 0 {
            l += n_cens as f64 * normal_cdf((c - mu) / s).max(1e-300).ln();
        }
        l
    };
    let n = obs.len() as f64;
    let mut mu = obs.iter().sum::<f64>() / n;
    let mut ls = (obs.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / n)
        .sqrt()
        .ln();
    let hess = |mu: f64, ls: f64| {
        let h = 1e-4;
        let f = |a: f64, b: f64| loglik(a, b);
        let g = [
            (f(mu + h, ls) - f(mu - h, ls)) / (2.0 * h),
            (f(mu, ls + h) - f(mu, ls - h)) / (2.0 * h),
        ];
        let hmm = (f(mu + h, ls) - 2.0 * f(mu, ls) + f(mu - h, ls)) / (h * h);
        let hss = (f(mu, ls + h) - 2.0 * f(mu, ls) + f(mu, ls - h)) / (h * h);
        let hms = (f(mu + h, ls + h) - f(mu + h, ls - h) - f(mu - h, ls + h) + f(mu - h, ls - h))
            / (4.0 * h * h);
        (g, [[hmm, hms], [hms, hss]])
    };
    if n_cens > 0 {
        for _ in 0..100 {
            let (g, hm) = hess(mu, ls);
            let det = hm[0][0] * hm[1][1] - hm[0][1] * hm[1][0];
            if !(det > 0.0) || !(hm[0][0] < 0.0) {
                break;
            }
            let dmu = -(hm[1][1] * g[0] - hm[0][1] * g[1]) / det;
            let dls = -(-hm[1][0] * g[0] + hm[0][0] * g[1]) / det;
            // Backtracking: never decrease the likelihood.
            let mut step = 1.0;
            let l0 = loglik(mu, ls);
            while step > 1e-6 && loglik(mu + step * dmu, ls + step * dls) < l0 {
                step *= 0.5;
            }
            mu += step * dmu;
            ls += step * dls;
            if (step * dmu).abs() < 1e-12 && (step * dls).abs() < 1e-12 {
                break;
            }
        }
    }
    let (_, hm) = hess(mu, ls);
    let det = hm[0][0] * hm[1][1] - hm[0][1] * hm[1][0];
    // Covariance of (μ, ln σ) = −H⁻¹; σ's standard error by the delta method.
    let var_mu = -hm[1][1] / det;
    let var_ls = -hm[0][0] / det;
    let cov_mls = hm[0][1] / det;
    let sigma = ls.exp();
    Some(LogNormalFit {
        mu_ln: mu,
        sigma_ln: sigma,
        se_mu: var_mu.max(0.0).sqrt(),
        se_sigma: sigma * var_ls.max(0.0).sqrt(),
        cov_mu_sigma: sigma * cov_mls,
        n_observed: obs.len(),
        n_censored: n_cens,
        censor_at: c.exp(),
    })
}

/// χ² goodness of fit of `|Φ|π` against `F(φ) = sin²φ` on [0, π/2].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ChiSquare {
    /// The statistic.
    pub chi2: f64,
    /// Degrees of freedom (bins − 1; no parameter is estimated).
    pub dof: usize,
    /// P(χ²_dof ≥ chi2).
    pub p_value: f64,
    /// Bins used.
    pub bins: usize,
}

/// Binning rule: `k = clamp(⌊n/10⌋, 5, 20)` bins equiprobable under F (edges
/// `asin √(j/k)`), so each expects at least 10 counts when `n ≥ 50`.
pub fn chi_square_angles(big_phi: &[f64]) -> ChiSquare {
    let n = big_phi.len();
    let k = (n / 10).clamp(5, 20);
    let mut counts = vec![0usize; k];
    for p in big_phi {
        let x = (p.abs() * std::f64::consts::PI).min(std::f64::consts::FRAC_PI_2);
        let u = x.sin().powi(2); // F(x), uniform on [0, 1] under the hypothesis
        counts[((u * k as f64) as usize).min(k - 1)] += 1;
    }
    let e = n as f64 / k as f64;
    let chi2 = counts
        .iter()
        .map(|&o| (o as f64 - e).powi(2) / e)
        .sum::<f64>();
    let dof = k - 1;
    ChiSquare {
        chi2,
        dof,
        p_value: gamma_q(dof as f64 / 2.0, chi2 / 2.0),
        bins: k,
    }
}

/// The regularised upper incomplete gamma function Q(a, x) (Numerical Recipes: series for
/// x < a + 1, continued fraction otherwise).
pub fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let gln = ln_gamma(a);
    if x < a + 1.0 {
        let (mut sum, mut del, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..1000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        1.0 - sum * (-x + a * x.ln() - gln).exp()
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (-x + a * x.ln() - gln).exp() * h
    }
}

/// ln Γ(x) by Lanczos (g = 7, n = 9), x > 0.
pub fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.5203681218851,
        -1259.1392167224028,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507343278686905,
        -0.13857109526572012,
        9.984_369_578_019_572e-6,
        1.5056327351493116e-7,
    ];
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Which fit of β is reported as `beta`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Corrected for measurement noise by indirect inference ([`super::eiv`]); the default.
    #[default]
    Corrected,
    /// The lognormal fit of the measured β as they are ([`fit_lognormal`]).
    Naive,
}

/// How to calibrate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Keep collisions with every |k| at most this (the paper: 0.5).
    pub k_threshold: f64,
    /// Gravity (m/s²).
    pub gravity: f64,
    /// The fit reported as `beta`.
    pub method: Method,
    /// The measurement noise, if known; `None`: estimated from the k factors.
    pub noise: Option<f64>,
    /// Settings of the corrected fit.
    pub eiv: EivOptions,
    /// Bootstrap over the kept collisions; `None`: no intervals.
    pub bootstrap: Option<Bootstrap>,
}

impl Options {
    /// The defaults (corrected fit, noise estimated, 1 000 bootstrap resamples, seed 1) with
    /// the given threshold and gravity.
    pub fn new(k_threshold: f64, gravity: f64) -> Self {
        Self {
            k_threshold,
            gravity,
            method: Method::Corrected,
            noise: None,
            eiv: EivOptions::default(),
            bootstrap: Some(Bootstrap {
                resamples: DEFAULT_RESAMPLES,
                ..Bootstrap::default()
            }),
        }
    }
}

/// Default number of bootstrap resamples of a calibration.
pub const DEFAULT_RESAMPLES: usize = 1000;

/// Bootstrap 95 % intervals (expanded percentile, [`Bootstrap::interval`]) over the kept
/// collisions, resampled with replacement.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Intervals {
    /// How they were computed.
    pub bootstrap: Bootstrap,
    /// μ_ln of the reported fit (`beta`).
    pub mu_ln: Option<Interval>,
    /// σ_ln of the reported fit.
    pub sigma_ln: Option<Interval>,
    /// μ_ln of the naive fit.
    pub naive_mu_ln: Option<Interval>,
    /// σ_ln of the naive fit.
    pub naive_sigma_ln: Option<Interval>,
    /// The spread (2.5–97.5 %) of the angle law's χ² p-value over the resamples. Not a
    /// confidence interval: resampling adds a second sampling, so χ²* ≈ χ² + dof and the
    /// spread lies below the observed p, often excluding it (`--json`: `p_value_resampled`;
    /// not printed in the one-line summary).
    pub angle_p_value: Option<Interval>,
    /// The share of kept β that are censored (≤ 0).
    pub censored_share: Option<Interval>,
}

/// What the corrected fit used and how it converged.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Correction {
    /// Its settings.
    pub options: EivOptions,
    /// `∂b/∂θ` at the solution (rows: naive μ, σ; columns: true μ, σ).
    pub jacobian: [[f64; 2]; 2],
    /// Evaluations of the binding function.
    pub evaluations: usize,
    /// `|b(θ̂) − θ_naive|` at the end.
    pub residual: f64,
}

/// Predictive distributions of measured β ([`super::eiv::predictive`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Predictive {
    /// Under the naive fit.
    pub naive: Vec<f64>,
    /// Under the reported fit (`beta`).
    pub reported: Vec<f64>,
}

/// The result of a calibration.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Calibration {
    /// Rows read (good and bad).
    pub n_rows: usize,
    /// Collisions kept.
    pub n_kept: usize,
    /// Share of all adjustment factors within ±0.5 (the paper: 80 %).
    pub k_share_05: f64,
    /// Within ±1 (the paper: 90 %).
    pub k_share_1: f64,
    /// The |k| threshold used.
    pub k_threshold: f64,
    /// The fit reported as `beta`.
    pub method: Method,
    /// The measurement-noise estimate.
    pub noise: NoiseEstimate,
    /// The β law: the corrected fit, or the naive one with `--method naive`.
    pub beta: LogNormalFit,
    /// The naive fit of the measured β.
    pub beta_naive: LogNormalFit,
    /// The corrected fit's convergence (`None` with the naive method).
    pub correction: Option<Correction>,
    /// The angle law's test.
    pub angle: ChiSquare,
    /// The share of kept β censored (≤ 0).
    pub censored_share: f64,
    /// Bootstrap intervals (`None` when not asked for).
    pub intervals: Option<Intervals>,
    /// Simulated measured β under the naive and the reported fits, with the estimated noise
    /// (the predictive distributions of the figure `beta_fits.png`; not serialised).
    #[serde(skip)]
    pub predictive: Predictive,
    /// Bad rows.
    pub bad_rows: Vec<BadRow>,
    /// Per collision.
    pub collisions: Vec<Analysed>,
}

/// Runs the analysis on measurements with the default [`Options`] (corrected fit, intervals).
pub fn calibrate(
    rows: &[Measurement],
    bad: Vec<BadRow>,
    threshold: f64,
    gravity: f64,
) -> Result<Calibration, CalibrationError> {
    calibrate_with(rows, bad, &Options::new(threshold, gravity))
}

/// Runs the analysis on measurements.
pub fn calibrate_with(
    rows: &[Measurement],
    bad: Vec<BadRow>,
    opts: &Options,
) -> Result<Calibration, CalibrationError> {
    let (threshold, gravity) = (opts.k_threshold, opts.gravity);
    if !rows.is_empty()
        && rows
            .iter()
            .all(|r| r.uai == r.uaf && r.wai == r.waf && r.ubi == r.ubf && r.wbi == r.wbf)
    {
        return Err(CalibrationError::NoVelocityChange { rows: rows.len() });
    }
    let all: Vec<Analysed> = rows
        .iter()
        .map(|r| analyse(r, threshold, gravity))
        .collect();
    if let Some(a) = all.iter().find(|a| !a.k.iter().all(|k| k.is_finite())) {
        return Err(CalibrationError::FitFailed {
            reason: format!(
                "the adjustment k (Eqs. 5–8) of collision id {} is not finite ({:?}): its momentum sums overflow or the system is degenerate (|v| up to {:e} m/s over the rows)",
                a.id,
                a.k,
                max_speed(rows)
            ),
        });
    }
    let ks: Vec<f64> = all.iter().flat_map(|a| a.k).collect();
    let share = |lim: f64| ks.iter().filter(|k| k.abs() <= lim).count() as f64 / ks.len() as f64;
    let kept_rows: Vec<Measurement> = rows
        .iter()
        .zip(&all)
        .filter(|(_, a)| a.kept)
        .map(|(r, _)| *r)
        .collect();
    let kept: Vec<&Analysed> = all.iter().filter(|a| a.kept).collect();
    if kept.len() < 5 {
        return Err(CalibrationError::TooFewKept {
            kept: kept.len(),
            threshold,
        });
    }
    let betas: Vec<f64> = kept.iter().map(|a| a.beta).collect();
    let non_finite = betas.iter().filter(|b| !b.is_finite()).count();
    if non_finite > 0 {
        return Err(CalibrationError::FitFailed {
            reason: format!(
                "β (Eq. 3) is not finite for {non_finite} of the {} kept collisions (the normal relative velocity before is 0, or the products overflow: |v| up to {:e} m/s)",
                kept.len(),
                max_speed(rows)
            ),
        });
    }
    let positive = betas.iter().filter(|b| **b > 0.0).count();
    let naive = fit_lognormal(&betas).ok_or_else(|| CalibrationError::FitFailed {
        reason: format!(
            "only {positive} of the {} kept collisions have β > 0; the lognormal fit needs at least 2",
            kept.len()
        ),
    })?;
    if !(naive.sigma_ln > 0.0
        && naive.sigma_ln.is_finite()
        && naive.mu_ln.is_finite()
        && naive.se_mu > 0.0
        && naive.se_sigma > 0.0)
    {
        // Which condition failed: a zero spread is equal values; a spread with no standard
        // errors is a likelihood without a maximum's curvature there (a trial's 5 films: 2 of
        // β > 0, 3 censored, σ_ln = 0.175 and standard errors 0).
        let why = if !(naive.sigma_ln > 0.0) {
            format!("every kept β > 0 is the same value ({positive} of them)")
        } else {
            format!(
                "its standard errors cannot be estimated: {positive} of the {} kept collisions have β > 0 and the others are censored, too few to fit two parameters; film more collisions",
                kept.len()
            )
        };
        return Err(CalibrationError::FitFailed {
            reason: format!(
                "the fitted lognormal is degenerate (μ_ln = {}, σ_ln = {}, standard errors {} and {}): {why}",
                naive.mu_ln, naive.sigma_ln, naive.se_mu, naive.se_sigma
            ),
        });
    }
    let mut noise = estimate_noise(&kept);
    if let Some(s) = opts.noise {
        noise.sigma = s;
        noise.given = true;
    }
    let corrected = match opts.method {
        Method::Naive => None,
        Method::Corrected => Some(
            corrected_fit(
                &kept_rows,
                &kept,
                &naive,
                noise.sigma,
                threshold,
                gravity,
                &opts.eiv,
            )
            .map_err(|e| CalibrationError::FitFailed {
                // The noise correction needs more collisions than the naive fit (a trial's
                // 10 films at 10 % noise: the corrected fit wandered to μ_ln = −17).
                reason: format!(
                    "{e}; with {} kept collisions ({} with β > 0) the naive fit, without the noise correction (`--method naive`; `method=\"naive\"` in Python), may still fit",
                    kept.len(),
                    positive
                ),
            })?,
        ),
    };
    let beta = corrected.map_or(naive, |c| c.fit);
    let phis: Vec<f64> = kept.iter().map(|a| a.big_phi).collect();
    let angle = chi_square_angles(&phis);
    let censored_share = naive.n_censored as f64 / kept.len() as f64;
    let intervals = opts.bootstrap.map(|boot| {
        let n = kept.len();
        let mut reps: [Vec<f64>; 6] = Default::default();
        let (mut bb, mut pp) = (Vec::with_capacity(n), Vec::with_capacity(n));
        boot.for_each_resample(n, |idx| {
            bb.clear();
            pp.clear();
            bb.extend(idx.iter().map(|&i| betas[i]));
            pp.extend(idx.iter().map(|&i| phis[i]));
            reps[4].push(chi_square_angles(&pp).p_value);
            reps[5].push(bb.iter().filter(|b| **b <= 0.0).count() as f64 / n as f64);
            let (m, s) = match fit_lognormal(&bb) {
                Some(f) => (f.mu_ln, f.sigma_ln),
                None => (f64::NAN, f64::NAN),
            };
            reps[2].push(m);
            reps[3].push(s);
            let c = corrected.map_or([m, s], |c| c.map(&naive, [m, s]));
            reps[0].push(c[0]);
            reps[1].push(c[1]);
        });
        let [r0, r1, r2, r3, r4, r5] = &mut reps;
        Intervals {
            bootstrap: boot,
            mu_ln: boot.interval(beta.mu_ln, r0, n),
            sigma_ln: boot.interval(beta.sigma_ln, r1, n),
            naive_mu_ln: boot.interval(naive.mu_ln, r2, n),
            naive_sigma_ln: boot.interval(naive.sigma_ln, r3, n),
            angle_p_value: boot.interval(angle.p_value, r4, n),
            censored_share: boot.interval(censored_share, r5, n),
        }
    });
    let pred = |f: &LogNormalFit| {
        predictive(
            &kept_rows,
            &kept,
            [f.mu_ln, f.sigma_ln],
            noise.sigma,
            threshold,
            gravity,
            &opts.eiv,
        )
    };
    let predictive = Predictive {
        naive: pred(&naive),
        reported: pred(&beta),
    };
    Ok(Calibration {
        n_rows: rows.len() + bad.len(),
        n_kept: kept.len(),
        k_share_05: share(0.5),
        k_share_1: share(1.0),
        k_threshold: threshold,
        method: opts.method,
        noise,
        beta,
        beta_naive: naive,
        correction: corrected.map(|c| Correction {
            options: opts.eiv,
            jacobian: c.jacobian,
            evaluations: c.evaluations,
            residual: c.residual,
        }),
        angle,
        censored_share,
        intervals,
        predictive,
        bad_rows: bad,
        collisions: all,
    })
}

/// The largest |velocity| of the rows (m/s).
fn max_speed(rows: &[Measurement]) -> f64 {
    rows.iter()
        .flat_map(|r| [r.uai, r.wai, r.ubi, r.wbi, r.uaf, r.waf, r.ubf, r.wbf])
        .map(f64::abs)
        .fold(0.0, f64::max)
}
