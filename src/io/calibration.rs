//! The files of a calibration (`saltation calibrate --out`): `calibration.json`,
//! `collisions_analysed.csv`, `collision.toml` (the fitted law as a scene's `[collision]`
//! section) and the figures `k.png`, `phi.png`, `beta.png`, `beta_fits.png`, written as one set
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
    beta_fits(&dir.join("beta_fits.png"), cal)?;
    Ok(())
}

/// `beta_fits.png`: the histogram of measured ln β (kept, β > 0) as a density over all kept
/// collisions, with the naive and the reported (corrected) lognormal laws and their predictive
/// distributions of *measured* β (the law's β filmed with the estimated noise through the same
/// pipeline, [`crate::analysis::eiv::predictive`]).
fn beta_fits(path: &Path, cal: &Calibration) -> Result<(), OutputError> {
    use plotters::prelude::*;
    figures::ensure_font();
    let kept: Vec<f64> = cal
        .collisions
        .iter()
        .filter(|a| a.kept)
        .map(|a| a.beta)
        .collect();
    let (lo, hi, bins) = (-10.0, 6.0, 40usize);
    let w = (hi - lo) / bins as f64;
    let density = |v: &[f64]| -> Vec<f64> {
        let mut c = vec![0usize; bins];
        for x in v.iter().filter(|b| **b > 0.0).map(|b| b.ln()) {
            if (lo..hi).contains(&x) {
                c[(((x - lo) / w) as usize).min(bins - 1)] += 1;
            }
        }
        let n = v.len().max(1) as f64;
        c.iter().map(|k| *k as f64 / (n * w)).collect()
    };
    let measured = density(&kept);
    let pred_naive = density(&cal.predictive.naive);
    let pred_rep = density(&cal.predictive.reported);
    let normal = |mu: f64, s: f64| {
        move |x: f64| {
            (-(x - mu).powi(2) / (2.0 * s * s)).exp() / (s * (2.0 * std::f64::consts::PI).sqrt())
        }
    };
    let f_naive = normal(cal.beta_naive.mu_ln, cal.beta_naive.sigma_ln);
    let f_rep = normal(cal.beta.mu_ln, cal.beta.sigma_ln);
    let y_max = measured
        .iter()
        .chain(&pred_naive)
        .chain(&pred_rep)
        .copied()
        .chain([f_rep(cal.beta.mu_ln), f_naive(cal.beta_naive.mu_ln)])
        .fold(0.0, f64::max)
        * 1.2
        + 1e-12;
    let reported = match cal.method {
        crate::analysis::calibration::Method::Corrected => "corrected",
        crate::analysis::calibration::Method::Naive => "naive (--method naive)",
    };
    let tmp = path.with_file_name(format!(".beta_fits.tmp{}.png", std::process::id()));
    let draw = || -> Result<(), crate::analysis::figures::DrawError> {
        let root = BitMapBackend::new(&tmp, figures::SIZE).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "Measured β and the fitted laws (noise ŝ = {:.4}{})",
                    cal.noise.sigma,
                    if cal.noise.given {
                        ", given"
                    } else {
                        ", from k"
                    }
                ),
                ("sans-serif", 28),
            )
            .margin(20)
            .x_label_area_size(60)
            .y_label_area_size(80)
            .build_cartesian_2d(lo..hi, 0.0..y_max)?;
        chart
            .configure_mesh()
            .x_desc("ln β")
            .y_desc("probability density")
            .label_style(("sans-serif", 20))
            .axis_desc_style(("sans-serif", 22))
            .draw()?;
        let blue = RGBColor(0, 114, 178);
        let orange = RGBColor(213, 94, 0);
        let green = RGBColor(0, 158, 115);
        chart
            .draw_series(measured.iter().enumerate().map(|(i, d)| {
                let x0 = lo + i as f64 * w;
                Rectangle::new([(x0, 0.0), (x0 + w, *d)], blue.mix(0.45).filled())
            }))?
            .label(format!(
                "measured (n = {}, {} with β ≤ 0 not shown)",
                kept.len(),
                kept.iter().filter(|b| **b <= 0.0).count()
            ))
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 6), (x + 20, y + 6)], blue.mix(0.45).filled())
            });
        let xs: Vec<f64> = (0..=400)
            .map(|i| lo + (hi - lo) * i as f64 / 400.0)
            .collect();
        let steps = |d: &[f64]| -> Vec<(f64, f64)> {
            d.iter()
                .enumerate()
                .flat_map(|(i, v)| [(lo + i as f64 * w, *v), (lo + (i + 1) as f64 * w, *v)])
                .collect()
        };
        chart
            .draw_series(LineSeries::new(
                xs.iter().map(|&x| (x, f_naive(x))),
                orange.stroke_width(3),
            ))?
            .label(format!(
                "naive law: μ_ln = {:.3}, σ_ln = {:.3}",
                cal.beta_naive.mu_ln, cal.beta_naive.sigma_ln
            ))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 30, y)], orange.stroke_width(3))
            });
        chart
            .draw_series(LineSeries::new(steps(&pred_naive), orange.stroke_width(1)))?
            .label("naive law, predicted measurement")
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 30, y)], orange.stroke_width(1))
            });
        chart
            .draw_series(LineSeries::new(
                xs.iter().map(|&x| (x, f_rep(x))),
                green.stroke_width(3),
            ))?
            .label(format!(
                "{reported} law: μ_ln = {:.3}, σ_ln = {:.3}",
                cal.beta.mu_ln, cal.beta.sigma_ln
            ))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 30, y)], green.stroke_width(3))
            });
        chart
            .draw_series(LineSeries::new(steps(&pred_rep), green.stroke_width(1)))?
            .label(format!("{reported} law, predicted measurement"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 30, y)], green.stroke_width(1))
            });
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 18))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| crate::analysis::figures::FigureError::draw(path, e))?;
    std::fs::rename(&tmp, path).map_err(|source| crate::analysis::figures::FigureError::Io {
        path: path.to_path_buf(),
        source,
    })?;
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
         # beta: the {} fit (measurement noise {:.4}{}).\n\
         [collision]\nmodel = \"paper\"\nbeta = \"lognormal\"\nbeta_mu_ln = {}\nbeta_sigma_ln = {}\n",
        cal.n_rows,
        cal.n_kept,
        cal.k_threshold,
        match cal.method {
            crate::analysis::calibration::Method::Corrected => "corrected",
            crate::analysis::calibration::Method::Naive => "naive",
        },
        cal.noise.sigma,
        if cal.noise.given { ", given" } else { ", estimated from k" },
        cal.beta.mu_ln,
        cal.beta.sigma_ln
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
