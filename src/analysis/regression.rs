//! The paper's regressions (Eqs. 15–16): `ln Y = ln a + b ln D* + c ln T*`, least squares by
//! column-pivoted QR (faer), with standard errors and the correlation coefficient R'.

use faer::prelude::*;
use faer::Mat;

/// Why a fit was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FitError {
    /// Fewer points than coefficients + 1 (no residual degree of freedom).
    #[error("a power-law fit needs at least 4 points (3 coefficients + 1), got {n}")]
    TooFewPoints {
        /// Points given.
        n: usize,
    },
    /// A value whose logarithm is needed is not positive (or not finite).
    #[error("{what}[{index}] = {value}: a power-law fit needs finite values > 0")]
    NotPositive {
        /// The column: `D*`, `T*` or `Y`.
        what: &'static str,
        /// The point's index.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The design matrix is rank-deficient: D* or T* does not vary enough.
    #[error(
        "rank-deficient design (pivot ratio {ratio:e}): D* and T* must each take at least two \
         values and not be proportional"
    )]
    RankDeficient {
        /// Smallest over largest pivot of the QR factorisation.
        ratio: f64,
    },
}

/// A fitted `Y = a D*^b T*^c`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PowerLawFit {
    /// Prefactor a.
    pub a: f64,
    /// Exponent of D*.
    pub b: f64,
    /// Exponent of T*.
    pub c: f64,
    /// Standard error of a (delta method: `a · se(ln a)`).
    pub se_a: f64,
    /// Standard error of b.
    pub se_b: f64,
    /// Standard error of c.
    pub se_c: f64,
    /// Correlation coefficient R' = √(1 − RSS/TSS) of the fit of ln Y.
    pub r: f64,
    /// Number of points.
    pub n: usize,
}

impl PowerLawFit {
    /// The fitted value at `(D*, T*)`.
    pub fn predict(&self, d_star: f64, t_star: f64) -> f64 {
        self.a * d_star.powf(self.b) * t_star.powf(self.c)
    }
}

/// Relative pivot below which the design counts as rank-deficient.
const RANK_TOL: f64 = 1e-10;

/// Fits `ln y = ln a + b ln d_star + c ln t_star`.
pub fn fit_power_law(d_star: &[f64], t_star: &[f64], y: &[f64]) -> Result<PowerLawFit, FitError> {
    let n = y.len();
    assert!(
        d_star.len() == n && t_star.len() == n,
        "columns of different lengths"
    );
    if n < 4 {
        return Err(FitError::TooFewPoints { n });
    }
    for (what, v) in [("D*", d_star), ("T*", t_star), ("Y", y)] {
        if let Some(i) = v.iter().position(|x| !(x.is_finite() && *x > 0.0)) {
            return Err(FitError::NotPositive {
                what,
                index: i,
                value: v[i],
            });
        }
    }
    let x = Mat::from_fn(n, 3, |i, j| match j {
        0 => 1.0,
        1 => d_star[i].ln(),
        _ => t_star[i].ln(),
    });
    let rhs = Mat::from_fn(n, 1, |i, _| y[i].ln());
    let qr = x.col_piv_qr();
    let r = qr.thin_R();
    let (r00, r22) = (r[(0, 0)].abs(), r[(2, 2)].abs());
    let ratio = if r00 > 0.0 { r22 / r00 } else { 0.0 };
    if !(ratio > RANK_TOL) {
        return Err(FitError::RankDeficient { ratio });
    }
    let sol = qr.solve_lstsq(&rhs);
    let beta = [sol[(0, 0)], sol[(1, 0)], sol[(2, 0)]];
    // Residuals, RSS, TSS.
    let mean = (0..n).map(|i| rhs[(i, 0)]).sum::<f64>() / n as f64;
    let (mut rss, mut tss) = (0.0, 0.0);
    for i in 0..n {
        let fit = beta[0] + beta[1] * x[(i, 1)] + beta[2] * x[(i, 2)];
        rss += (rhs[(i, 0)] - fit).powi(2);
        tss += (rhs[(i, 0)] - mean).powi(2);
    }
    // (XᵀX)⁻¹ = R⁻¹R⁻ᵀ from the unpivoted QR (natural column order).
    let r = x.qr().thin_R().to_owned();
    let rinv = upper_inverse3(&r);
    let s2 = rss / (n - 3) as f64;
    let var = |k: usize| s2 * (0..3).map(|j| rinv[k][j] * rinv[k][j]).sum::<f64>();
    let a = beta[0].exp();
    Ok(PowerLawFit {
        a,
        b: beta[1],
        c: beta[2],
        se_a: a * var(0).sqrt(),
        se_b: var(1).sqrt(),
        se_c: var(2).sqrt(),
        r: if tss > 0.0 {
            (1.0 - rss / tss).max(0.0).sqrt()
        } else {
            1.0
        },
        n,
    })
}

/// Inverse of a 3×3 upper-triangular matrix by back substitution.
fn upper_inverse3(r: &Mat<f64>) -> [[f64; 3]; 3] {
    let mut inv = [[0.0; 3]; 3];
    for j in 0..3 {
        for i in (0..=j).rev() {
            let mut s = if i == j { 1.0 } else { 0.0 };
            for k in i + 1..=j {
                s -= r[(i, k)] * inv[k][j];
            }
            inv[i][j] = s / r[(i, i)];
        }
    }
    inv
}
