//! How measurement noise biases the calibrated β law, naive against corrected (docs/model.md
//! §8; issue 16). For each noise level, seeds 1–50 of n = 360 synthetic collisions (the paper's
//! sample size; `saltation::studies::synth::synthesize`, the generator of
//! `saltation synth-collisions`) are calibrated as `saltation calibrate` does (|k| ≤ 0.5,
//! censored lognormal fit, the noise estimated from the k factors, the corrected fit by
//! indirect inference, 1 000 bootstrap resamples), and the fits of μ_ln and σ_ln are tabulated
//! against the true −0.354 and 1.761 of Eq. 10.
//!
//! `cargo run --release --example noise_bias` writes `figures/studies/noise_bias.md` (or the
//! path given as the first argument) and prints it. About two minutes on one core.

use std::fmt::Write as _;

use saltation::analysis::calibration::{calibrate_with, Options};
use saltation::collision::pair::{PAPER_MU_LN, PAPER_SIGMA_LN};
use saltation::studies::synth::synthesize;

const N: usize = 360;
const SEEDS: u64 = 50;
const NOISES: [f64; 5] = [0.0, 0.001, 0.01, 0.05, 0.1];
const K_THRESHOLD: f64 = 0.5;
const GRAVITY: f64 = 9.81;

/// Mean and sample standard deviation.
fn describe(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    (mean, sd)
}

fn main() {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "figures/studies/noise_bias.md".into());
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Measurement noise against the calibrated β law: naive and corrected fits\n\n\
         Written by `cargo run --release --example noise_bias` (`examples/noise_bias.rs`).\n\n\
         Per noise level s: seeds 1–{SEEDS}, n = {N} synthetic collisions each \
         (`synthesize(n = {N}, seed, s, g = {GRAVITY})`, as `saltation synth-collisions`), \
         calibrated as `saltation calibrate` does (|k| ≤ {K_THRESHOLD}; the noise ŝ estimated from \
         the k factors; the naive censored lognormal fit; the corrected fit by indirect inference, \
         20 replicates; 1 000 bootstrap resamples). True values (Eq. 10): μ_ln = {PAPER_MU_LN}, \
         σ_ln = {PAPER_SIGMA_LN}. \"mean ± 2 SD\" is over the {SEEDS} seeds (the interval that holds \
         one seed's fit with about 95 % probability); \"bias\" is the mean minus the truth; \
         \"≤ 3 SE\" is the share of seeds whose |σ_ln − {PAPER_SIGMA_LN}| is at most 3 of the fit's \
         own standard errors; \"cover\" is the share whose bootstrap 95 % interval holds the truth.\n"
    );
    let _ = writeln!(
        md,
        "| noise s | ŝ mean | σ_ln naive, mean ± 2 SD | bias | ≤ 3 SE | cover | σ_ln corrected, mean ± 2 SD | bias | ≤ 3 SE | cover | μ_ln naive bias | μ_ln corrected bias | μ cover (corr.) |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let t0 = std::time::Instant::now();
    for &noise in &NOISES {
        let (mut sn, mut sc, mut mn, mut mc, mut shat) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let (mut z3n, mut z3c, mut covn, mut covc, mut covmu) = (0, 0, 0, 0, 0);
        for seed in 1..=SEEDS {
            let rows = synthesize(N, seed, noise, GRAVITY);
            let c = calibrate_with(&rows, Vec::new(), &Options::new(K_THRESHOLD, GRAVITY))
                .expect("synthetic data calibrates");
            let i = c.intervals.expect("intervals asked for");
            sn.push(c.beta_naive.sigma_ln);
            sc.push(c.beta.sigma_ln);
            mn.push(c.beta_naive.mu_ln);
            mc.push(c.beta.mu_ln);
            shat.push(c.noise.sigma);
            let z = |f: &saltation::analysis::calibration::LogNormalFit| {
                ((f.sigma_ln - PAPER_SIGMA_LN).abs() <= 3.0 * f.se_sigma) as usize
            };
            z3n += z(&c.beta_naive);
            z3c += z(&c.beta);
            let has = |v: Option<saltation::analysis::bootstrap::Interval>, t: f64| {
                v.is_some_and(|v| v.contains(t)) as usize
            };
            covn += has(i.naive_sigma_ln, PAPER_SIGMA_LN);
            covc += has(i.sigma_ln, PAPER_SIGMA_LN);
            covmu += has(i.mu_ln, PAPER_MU_LN);
        }
        let (snm, sns) = describe(&sn);
        let (scm, scs) = describe(&sc);
        let pct = |k: usize| 100.0 * k as f64 / SEEDS as f64;
        let _ = writeln!(
            md,
            "| {:.1} % | {:.4} | {snm:.3} ± {:.3} | {:+.3} | {:.0} % | {:.0} % | {scm:.3} ± {:.3} | {:+.3} | {:.0} % | {:.0} % | {:+.3} | {:+.3} | {:.0} % |",
            noise * 100.0,
            describe(&shat).0,
            2.0 * sns,
            snm - PAPER_SIGMA_LN,
            pct(z3n),
            pct(covn),
            2.0 * scs,
            scm - PAPER_SIGMA_LN,
            pct(z3c),
            pct(covc),
            describe(&mn).0 - PAPER_MU_LN,
            describe(&mc).0 - PAPER_MU_LN,
            pct(covmu),
        );
        eprintln!("noise {noise}: {:.0} s", t0.elapsed().as_secs_f64());
    }
    if let Some(dir) = std::path::Path::new(&out).parent() {
        std::fs::create_dir_all(dir).expect("create the output directory");
    }
    std::fs::write(&out, &md).expect("write the table");
    print!("{md}");
    eprintln!("wrote {out}");
}
