//! For programs that embed the library (the Python bindings in `python/`): the pieces of the
//! command line that are not files or exit codes, so that an embedding computes exactly what
//! `saltation` prints. `saltation numbers` is [`numbers`], `calibrate --json` prints
//! [`calibration_json`], and [`with_keys`] sets dotted scene keys as a sweep's points do.
//!
//! Runs need nothing here: [`crate::sim::simulate_scene_with_progress`] runs a scene and stops
//! with [`crate::sim::SimError::Cancelled`] soon after its [`crate::sim::Progress`] is
//! cancelled (checked between the many-grain world's windows, and every step of a lone
//! grain), and [`crate::io::write_run_into`] writes the files of `saltation run`.

use crate::analysis::calibration::Calibration;
use crate::physics::{flume_shear_velocity, numbers as nd, DragLaw, Fluid, Grain};
use crate::scene::{limits, SceneError, SceneFile};
use crate::studies::sweep::{Sweep, SweepError, T_STAR_KEY};

/// An argument of [`numbers`] outside what is allowed. The messages are the command line's,
/// with its flags (`--diameter`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ArgumentError {
    /// One argument is out of range.
    #[error("--{flag} = {value}: {allowed}")]
    Invalid {
        /// The flag, e.g. `diameter` or `flume-width`.
        flag: &'static str,
        /// The value as echoed.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// Arguments that do not go together.
    #[error("{0}")]
    Conflict(String),
}

/// The dimensionless numbers of a grain and a flow: what `saltation numbers` prints (`d_star`,
/// `theta`, `theta_c`, `critical_shear_velocity`, `t_star`, `settling_velocity`,
/// `shear_velocity`; van Rijn 1984, water at 20 °C, Clift–Gauvin drag). SI: D (m), ρs (kg/m³),
/// u* and u*c (m/s), B and H (m), S0 (-). u* is given directly or from the flume
/// (`flume_width`, `depth` and `slope` together); without either, `theta` and `t_star` are
/// null. Each value must lie in the range of the scene field it stands for.
pub fn numbers(
    diameter: f64,
    density: f64,
    shear_velocity: Option<f64>,
    critical: Option<f64>,
    flume_width: Option<f64>,
    depth: Option<f64>,
    slope: Option<f64>,
) -> Result<serde_json::Value, ArgumentError> {
    // The ranges of the scene fields these flags stand for (`saltation::scene::limits`); a
    // lower bound of 0 is exclusive.
    let check = |flag: &'static str, v: f64| -> Result<f64, ArgumentError> {
        let (lo, hi) = match flag {
            "diameter" => limits::DIAMETER,
            "density" => limits::GRAIN_DENSITY,
            "shear-velocity" | "critical-shear-velocity" => limits::SHEAR_VELOCITY,
            "flume-width" => limits::FLUME_WIDTH,
            "depth" => limits::DEPTH,
            _ => limits::SLOPE,
        };
        let ok = v.is_finite() && v <= hi && if lo == 0.0 { v > 0.0 } else { v >= lo };
        let allowed = if lo == 0.0 {
            format!(
                "must be in (0, {}] (the scene's range)",
                crate::scene::num(hi)
            )
        } else {
            format!(
                "must be in [{}, {}] (the scene's range)",
                crate::scene::num(lo),
                crate::scene::num(hi)
            )
        };
        if ok {
            Ok(v)
        } else {
            Err(ArgumentError::Invalid {
                flag,
                value: crate::scene::num(v),
                allowed,
            })
        }
    };
    let fluid = Fluid::default();
    let grain = Grain {
        diameter: check("diameter", diameter)?,
        density: check("density", density)?,
    };
    if grain.density <= fluid.density {
        return Err(ArgumentError::Invalid {
            flag: "density",
            value: grain.density.to_string(),
            allowed: format!(
                "must exceed the water density {} kg/m³ (s > 1)",
                fluid.density
            ),
        });
    }
    let flume = match (flume_width, depth, slope) {
        (Some(b), Some(h), Some(s)) => Some(flume_shear_velocity(
            fluid.gravity,
            check("flume-width", b)?,
            check("depth", h)?,
            check("slope", s)?,
        )),
        (None, None, None) => None,
        _ => {
            return Err(ArgumentError::Conflict(
                "--flume-width, --depth and --slope go together".into(),
            ))
        }
    };
    let ustar =
        match (shear_velocity, flume) {
            (Some(_), Some(_)) => return Err(ArgumentError::Conflict(
                "--shear-velocity and --flume-width/--depth/--slope both give u*: give one of them"
                    .into(),
            )),
            (Some(u), None) => Some(check("shear-velocity", u)?),
            (None, flume) => flume,
        };
    let d_star = nd::d_star(&grain, &fluid);
    let theta_c_van_rijn = nd::critical_shields_van_rijn(d_star);
    let (ucrit, source) = match critical {
        Some(u) => (check("critical-shear-velocity", u)?, "given"),
        None => (
            nd::critical_shear_velocity_van_rijn(&grain, &fluid),
            "van_rijn_1984",
        ),
    };
    Ok(serde_json::json!({
        "d_star": d_star,
        "theta": ustar.map(|u| nd::shields(&grain, &fluid, u)),
        // The Shields number of the u*c used, so that `t_star = theta/theta_c − 1` holds in
        // the record (trial 18: with a given u*c it was van Rijn's); van Rijn's beside it, as
        // `summary.json` names it.
        "theta_c": nd::shields(&grain, &fluid, ucrit),
        "theta_c_van_rijn": theta_c_van_rijn,
        "critical_shear_velocity": ucrit,
        "critical_shear_velocity_source": source,
        "t_star": ustar.map(|u| nd::transport_stage(u, ucrit)),
        "settling_velocity": nd::settling_velocity(&grain, &fluid, DragLaw::CliftGauvin).ok(),
        "shear_velocity": ustar,
    }))
}

/// What `saltation calibrate --json` prints for a calibration: counts, the noise estimate,
/// β's lognormal (corrected and naive, with their 95 % intervals when bootstrapped) and the
/// χ² test of the angles.
pub fn calibration_json(c: &Calibration) -> serde_json::Value {
    use crate::analysis::bootstrap::Interval;
    use crate::analysis::calibration::Intervals;
    let iv = |f: fn(&Intervals) -> Option<Interval>| {
        c.intervals
            .as_ref()
            .and_then(f)
            .map(|i| serde_json::json!([i.lo, i.hi]))
    };
    serde_json::json!({
        "n_rows": c.n_rows, "n_kept": c.n_kept,
        "k_share_05": c.k_share_05, "k_share_1": c.k_share_1,
        "method": c.method,
        "noise": {"sigma": c.noise.sigma, "n": c.noise.n, "given": c.noise.given},
        "beta": {"mu_ln": c.beta.mu_ln, "sigma_ln": c.beta.sigma_ln,
                 "se_mu": c.beta.se_mu, "se_sigma": c.beta.se_sigma,
                 "n_censored": c.beta.n_censored,
                 "mu_ln_ci": iv(|i| i.mu_ln), "sigma_ln_ci": iv(|i| i.sigma_ln),
                 "censored_share": c.censored_share,
                 "censored_share_ci": iv(|i| i.censored_share)},
        "beta_naive": {"mu_ln": c.beta_naive.mu_ln, "sigma_ln": c.beta_naive.sigma_ln,
                 "se_mu": c.beta_naive.se_mu, "se_sigma": c.beta_naive.se_sigma,
                 "n_censored": c.beta_naive.n_censored,
                 "mu_ln_ci": iv(|i| i.naive_mu_ln), "sigma_ln_ci": iv(|i| i.naive_sigma_ln)},
        "angle": {"chi2": c.angle.chi2, "dof": c.angle.dof, "p_value": c.angle.p_value,
                  "p_value_resampled": iv(|i| i.angle_p_value)},
    })
}

/// `file` with dotted keys set (`grains.diameter`, `collision.beta_max`, a whole section such
/// as `collision = {}`, or the derived `t_star`, which sets `flow.shear_velocity` from the
/// grain's u*c and drops `flow.flume_width`), exactly as a sweep's point sets them, and
/// validated. The result is `file` as written plus the keys (defaults are not filled in, so a
/// later key can change a method or a model). An error names the scene field, as the sweep's
/// own message does; two keys that set the same value are refused.
pub fn with_keys(
    file: &SceneFile,
    values: &[(String, toml::Value)],
) -> Result<SceneFile, SceneError> {
    let table = toml::Table::try_from(file)
        .map_err(|e| SceneError::Parse(crate::scene::clip(&e.to_string(), 400)))?;
    // The sweep's own point: validation, `t_star`, overlaps and their messages.
    let sweep =
        Sweep::from_points(&table, vec![values.to_vec()], vec![0]).map_err(|e| match e {
            SweepError::Point { source, .. } => source,
            SweepError::Overlap { keys, why, .. } => SceneError::Contradiction {
                fields: "the keys set together",
                reason: format!("{keys} overlap ({why}): give one of them"),
            },
            other => SceneError::Parse(other.to_string()),
        })?;
    let filled = &sweep.points[0].scene;
    let mut raw = table;
    for (k, v) in values {
        if k == T_STAR_KEY {
            let flow = raw
                .entry("flow")
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if let toml::Value::Table(flow) = flow {
                flow.remove("flume_width");
                if let Some(u) = filled.flow.shear_velocity {
                    flow.insert("shear_velocity".into(), toml::Value::Float(u));
                }
            }
        } else {
            crate::studies::sweep::set_dotted(&mut raw, k, v.clone())?;
        }
    }
    let out: SceneFile = toml::Value::Table(raw)
        .try_into()
        .map_err(|e: toml::de::Error| SceneError::Parse(crate::scene::clip(&e.to_string(), 400)))?;
    out.validate()?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c3() -> SceneFile {
        SceneFile::parse(&std::fs::read_to_string("scenes/C-3.toml").unwrap()).unwrap()
    }

    /// Keys land in the file as written (no defaults filled in), `t_star` sets u* from the
    /// grain's u*c (u* = u*c √(1 + T*)), and bad values or overlapping keys name the fields.
    #[test]
    fn with_keys_sets_dotted_keys_as_a_sweep_point() {
        let f = with_keys(
            &c3(),
            &[("grains.diameter".into(), toml::Value::Float(0.004))],
        )
        .unwrap();
        assert_eq!(f.grains.diameter, Some(0.004));
        assert_eq!(f.bed, c3().bed, "no defaults filled in");
        let f = with_keys(&c3(), &[("t_star".into(), toml::Value::Integer(4))]).unwrap();
        let u = f.flow.shear_velocity.unwrap();
        assert!((u - 0.0168 * 5f64.sqrt()).abs() < 1e-15, "{u}");
        match with_keys(
            &c3(),
            &[("grains.diameter".into(), toml::Value::Float(-1.0))],
        ) {
            Err(SceneError::Invalid { field, .. }) => assert_eq!(field, "grains.diameter"),
            other => panic!("{other:?}"),
        }
        let both = [
            ("t_star".into(), toml::Value::Float(4.0)),
            ("flow.shear_velocity".into(), toml::Value::Float(0.05)),
        ];
        match with_keys(&c3(), &both) {
            Err(e @ SceneError::Contradiction { .. }) => {
                assert!(
                    e.to_string().contains("`t_star` and `flow.shear_velocity`"),
                    "{e}"
                )
            }
            other => panic!("{other:?}"),
        }
    }

    /// `numbers` refuses out-of-range values naming the flag, and u* given twice.
    #[test]
    fn numbers_names_the_bad_argument() {
        match numbers(-0.001, 1080.0, None, None, None, None, None) {
            Err(ArgumentError::Invalid { flag, .. }) => assert_eq!(flag, "diameter"),
            other => panic!("{other:?}"),
        }
        let v = numbers(0.006, 1080.0, Some(0.0429), Some(0.0168), None, None, None).unwrap();
        let t = v["t_star"].as_f64().unwrap();
        assert!(
            (t - (0.0429f64.powi(2) / 0.0168f64.powi(2) - 1.0)).abs() < 1e-12,
            "{t}"
        );
        assert!(numbers(
            0.006,
            1080.0,
            Some(0.04),
            None,
            Some(0.3),
            Some(0.05),
            Some(0.005)
        )
        .is_err());
    }
}
