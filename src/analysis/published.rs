//! Published saltation regressions beside the paper's Eqs. 15–16, for the report's comparison
//! (docs/model.md §7.1). Each gives the saltation height over D and the saltation velocity
//! over u* at a condition `(D*, T*, s, D, u*, g)`.
//!
//! - **Lee, You & Lin (2002)**, Eqs. 15–16: `SH/D = 1.112 D*^0.325 T*^0.511`,
//!   `SV/u* = 3.019 D*^0.163 T*^0.193` (fitted to their multi-particle model).
//! - **van Rijn (1984)**, J. Hydraul. Eng. 110(10), Eqs. 9–10 of "Sediment transport, part I:
//!   bed load transport": `δ_b/D = 0.3 D*^0.7 T^0.5` and `u_b/√((s−1)gD) = 1.5 T^0.6`,
//!   fitted to his saltation model's computations for sand in water (D from 0.2 to 2 mm,
//!   s = 2.65).
//! - **Sklar & Dietrich (2004)**, Water Resour. Res. 40, W06301, Eqs. 5–6:
//!   `H_s/D = 1.44 (τ*/τ*c − 1)^0.50` and `U_s/√((s−1)gD) = 1.56 (τ*/τ*c − 1)^0.56`,
//!   fitted to compiled flume measurements of saltating sand and gravel (mostly quartz,
//!   s ≈ 2.65).
//!
//! With the transport stage `T = (u*/u*c)² − 1 = τ*/τ*c − 1` ([`crate::physics::numbers`]'s
//! T*). None of these was fitted to grains as light as s = 1.08 or as coarse as D* ≈ 118.

use serde::Serialize;

/// A regression of saltation height and velocity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Published {
    /// The paper, Eqs. 15–16.
    LeeYouLin2002,
    /// van Rijn (1984).
    VanRijn1984,
    /// Sklar & Dietrich (2004).
    SklarDietrich2004,
}

/// A condition, as the regressions read it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct At {
    /// D* (dimensionless grain size).
    pub d_star: f64,
    /// T* = (u*/u*c)² − 1.
    pub t_star: f64,
    /// Specific gravity s = ρs/ρ.
    pub s: f64,
    /// Grain diameter D (m).
    pub d: f64,
    /// Shear velocity u* (m/s).
    pub u_star: f64,
    /// Gravity g (m/s²).
    pub g: f64,
}

impl Published {
    /// All three, in report order.
    pub const ALL: [Published; 3] = [
        Published::LeeYouLin2002,
        Published::VanRijn1984,
        Published::SklarDietrich2004,
    ];

    /// The citation.
    pub fn name(self) -> &'static str {
        match self {
            Published::LeeYouLin2002 => "Lee, You & Lin (2002) Eqs. 15-16",
            Published::VanRijn1984 => "van Rijn (1984)",
            Published::SklarDietrich2004 => "Sklar & Dietrich (2004)",
        }
    }

    /// A short key (`report.json`).
    pub fn key(self) -> &'static str {
        match self {
            Published::LeeYouLin2002 => "lee_you_lin_2002",
            Published::VanRijn1984 => "van_rijn_1984",
            Published::SklarDietrich2004 => "sklar_dietrich_2004",
        }
    }

    /// Where it was fitted, for the report.
    pub fn validity(self) -> &'static str {
        match self {
            Published::LeeYouLin2002 => "their multi-particle model (particles and flows unlisted)",
            Published::VanRijn1984 => "his single-grain model, sand (D 0.2-2 mm, s = 2.65)",
            Published::SklarDietrich2004 => {
                "compiled flume data, sand and gravel, mostly quartz (s ~ 2.65)"
            }
        }
    }

    /// Predicted SH/D.
    pub fn sh_over_d(self, c: &At) -> f64 {
        match self {
            Published::LeeYouLin2002 => 1.112 * c.d_star.powf(0.325) * c.t_star.powf(0.511),
            Published::VanRijn1984 => 0.3 * c.d_star.powf(0.7) * c.t_star.powf(0.5),
            Published::SklarDietrich2004 => 1.44 * c.t_star.powf(0.5),
        }
    }

    /// Predicted SV/u*.
    pub fn sv_over_ustar(self, c: &At) -> f64 {
        let scale = ((c.s - 1.0) * c.g * c.d).sqrt() / c.u_star;
        match self {
            Published::LeeYouLin2002 => 3.019 * c.d_star.powf(0.163) * c.t_star.powf(0.193),
            Published::VanRijn1984 => 1.5 * c.t_star.powf(0.6) * scale,
            Published::SklarDietrich2004 => 1.56 * c.t_star.powf(0.56) * scale,
        }
    }
}

/// RMS of `ln(ours/theirs)` over pairs, skipping non-positive values; `None` if none is left.
pub fn rms_log_distance(pairs: impl IntoIterator<Item = (f64, f64)>) -> Option<f64> {
    let (mut sum, mut n) = (0.0, 0usize);
    for (ours, theirs) in pairs {
        if ours > 0.0 && theirs > 0.0 {
            sum += (ours / theirs).ln().powi(2);
            n += 1;
        }
    }
    (n > 0).then(|| (sum / n as f64).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values computed independently (Python, by hand from the printed formulas): at D* =
    /// 55.3, T* = 5.52 (run C-3), van Rijn's δ_b/D = 0.3 · 55.3^0.7 · 5.52^0.5 = 11.695 and
    /// Sklar–Dietrich's 1.44 · 5.52^0.5 = 3.383; the velocities, with √(0.08 · 9.81 · 0.006) /
    /// 0.0429 = 1.5996: 1.5 · 5.52^0.6 · 1.5996 = 6.687 and 1.56 · 5.52^0.56 · 1.5996 = 6.495.
    #[test]
    fn regressions_at_run_c3() {
        let c = At {
            d_star: 55.3,
            t_star: 5.52,
            s: 1.08,
            d: 0.006,
            u_star: 0.0429,
            g: 9.81,
        };
        let close = |a: f64, b: f64| (a - b).abs() < 2e-3 * b;
        assert!(close(Published::VanRijn1984.sh_over_d(&c), 11.695));
        assert!(close(Published::SklarDietrich2004.sh_over_d(&c), 3.383));
        assert!(close(Published::VanRijn1984.sv_over_ustar(&c), 6.687));
        assert!(close(Published::SklarDietrich2004.sv_over_ustar(&c), 6.495));
        assert_eq!(rms_log_distance([(2.0, 1.0), (0.5, 1.0)]), Some(2f64.ln()));
        assert_eq!(rms_log_distance([(0.0, 1.0)]), None);
    }
}
