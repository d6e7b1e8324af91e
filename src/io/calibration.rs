//! The files of a calibration (`saltation calibrate --out`): `calibration.json`,
//! `collisions_analysed.csv`, `collision.toml` (the fitted law as a scene's `[collision]`
//! section) and the figures `k.png`, `phi.png`, `beta.png`, written as one set
//! ([`write_calibration`]).

use std::path::Path;

use super::{OutputError, OutputSet, CALIBRATE_FILES};
use crate::analysis::calibration::{Analysed, Calibration};
use crate::analysis::figures;

/// The header of `collisions_analysed.csv`.
const ANALYSED_HEADER: [&str; 10] = [
    "id",
    "k_a",
    "k_b",
    "k_c",
    "k_d",
    "kept",
    "phi",
    "Phi",
    "beta",
    "tangential_residual",
];

/// Writes the calibration's files ([`CALIBRATE_FILES`]) into the set (which must declare
/// them); the caller commits it.
pub fn write_calibration_into(set: &OutputSet, cal: &Calibration) -> Result<(), OutputError> {
    let dir = set.dir();
    set.write_json("calibration.json", cal)?;
    let name = "collisions_analysed.csv";
    set.write(name, &analysed_csv(&dir.join(name), &cal.collisions)?)?;
    set.write("collision.toml", collision_toml(cal).as_bytes())?;
    let ks: Vec<f64> = cal.collisions.iter().flat_map(|a| a.k).collect();
    figures::histogram(
        &dir.join("k.png"),
        "Adjustment factors k (Eqs. 4–8; paper Fig. 4)",
        "k",
        &ks,
        40,
        (-2.0, 2.0),
        None,
    )?;
    let kept: Vec<&Analysed> = cal.collisions.iter().filter(|a| a.kept).collect();
    let phis: Vec<f64> = kept.iter().map(|a| a.big_phi.abs()).collect();
    let sin2_density = |x: f64| {
        // |Φ| = φ/π with F(φ) = sin²φ: density π sin(2πx) on [0, ½].
        std::f64::consts::PI * (2.0 * std::f64::consts::PI * x).sin()
    };
    figures::histogram(
        &dir.join("phi.png"),
        "Dimensionless collision angle |Φ| (Eq. 12; paper Fig. 5)",
        "|Φ|",
        &phis,
        20,
        (0.0, 0.5),
        Some(("F(φ) = sin²φ (Eq. 9, normalised)", &sin2_density)),
    )?;
    let (mu, s) = (cal.beta.mu_ln, cal.beta.sigma_ln);
    let lognormal = move |x: f64| {
        if x <= 0.0 {
            0.0
        } else {
            (-(x.ln() - mu).powi(2) / (2.0 * s * s)).exp()
                / (x * s * (2.0 * std::f64::consts::PI).sqrt())
        }
    };
    let betas: Vec<f64> = kept.iter().map(|a| a.beta).collect();
    figures::histogram(
        &dir.join("beta.png"),
        "Coefficient β (Eq. 3; paper Figs. 6, 8)",
        "β",
        &betas,
        40,
        (0.0, 4.0),
        Some(("fitted lognormal (Eq. 10)", &lognormal)),
    )?;
    Ok(())
}

/// Writes the calibration's files ([`write_calibration_into`]) into `dir` as one set that
/// replaces `dir` ([`OutputSet::replace`]): afterwards `dir` holds exactly these files, or, on
/// an error, what it held before.
pub fn write_calibration(dir: &Path, cal: &Calibration) -> Result<(), OutputError> {
    let set = OutputSet::replace(dir, CALIBRATE_FILES)?;
    write_calibration_into(&set, cal)?;
    set.commit()
}

/// `collisions_analysed.csv`: one row per collision, `k` spread over four columns.
fn analysed_csv(path: &Path, rows: &[Analysed]) -> Result<Vec<u8>, OutputError> {
    let encode = |e: csv::Error| OutputError::encode(path, e);
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(ANALYSED_HEADER).map_err(encode)?;
    for a in rows {
        w.serialize((
            a.id,
            a.k[0],
            a.k[1],
            a.k[2],
            a.k[3],
            a.kept,
            a.phi,
            a.big_phi,
            a.beta,
            a.tangential_residual,
        ))
        .map_err(encode)?;
    }
    w.into_inner()
        .map_err(|e| OutputError::encode(path, e.into_error()))
}

/// `collision.toml`: the fitted β law as a scene's `[collision]` section.
fn collision_toml(cal: &Calibration) -> String {
    format!(
        "# Fitted by `saltation calibrate` from {} collisions ({} kept, |k| <= {}).\n\
         # Paste into a scene to simulate with the measured collision law.\n\
         [collision]\nmodel = \"paper\"\nbeta = \"lognormal\"\nbeta_mu_ln = {}\nbeta_sigma_ln = {}\n",
        cal.n_rows, cal.n_kept, cal.k_threshold, cal.beta.mu_ln, cal.beta.sigma_ln
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn analysed_csv_has_its_header_and_one_row_per_collision() {
        let a = Analysed {
            id: 7,
            k: [0.1, -0.2, 0.3, -0.4],
            kept: true,
            phi: 1.0,
            big_phi: 0.25,
            beta: 0.5,
            tangential_residual: 0.0,
        };
        let bytes = analysed_csv(Path::new("x.csv"), &[a, a]).unwrap();
        let text = String::from_utf8(bytes).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], ANALYSED_HEADER.join(","));
        assert_eq!(lines[1], "7,0.1,-0.2,0.3,-0.4,true,1.0,0.25,0.5,0.0");
        assert_eq!(lines.len(), 3);
    }
}
