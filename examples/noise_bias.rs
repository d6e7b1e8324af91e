//! How measurement noise biases the calibrated β law (docs/model.md §8, "measurement noise
//! inflates σ_ln"). For each noise level, 20 seeds of 2000 synthetic collisions
//! (`saltation::studies::synth::synthesize`, the same generator as
//! `saltation synth-collisions`) are calibrated exactly as `saltation calibrate` does
//! (|k| ≤ 0.5, censored lognormal fit), and the fitted μ_ln and σ_ln are tabulated against the
//! true −0.354 and 1.761 of Eq. 10.
//!
//! `cargo run --release --example noise_bias` writes `figures/studies/noise_bias.md` (or the
//! path given as the first argument) and prints it. A few seconds.

use std::fmt::Write as _;

use saltation::analysis::calibration::calibrate;
use saltation::collision::pair::{PAPER_MU_LN, PAPER_SIGMA_LN};
use saltation::studies::synth::synthesize;

const N: usize = 2000;
const SEEDS: u64 = 20;
const NOISES: [f64; 5] = [0.0, 0.001, 0.01, 0.05, 0.1];
const K_THRESHOLD: f64 = 0.5;
const GRAVITY: f64 = 9.81;

/// Mean, sample standard deviation, minimum, maximum.
fn describe(v: &[f64]) -> (f64, f64, f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (mean, sd, lo, hi)
}

fn main() {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "figures/studies/noise_bias.md".into());
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Measurement noise against the calibrated β law\n\n\
         Written by `cargo run --release --example noise_bias` (`examples/noise_bias.rs`).\n\n\
         Per noise level: seeds 1–{SEEDS}, {N} synthetic collisions each \
         (`synthesize(n = {N}, seed, noise, g = {GRAVITY})`, as `saltation synth-collisions`), \
         calibrated as `saltation calibrate` does (|k| ≤ {K_THRESHOLD}, lognormal fit by maximum \
         likelihood with β ≤ 0 censored). True values (Eq. 10): μ_ln = {PAPER_MU_LN}, \
         σ_ln = {PAPER_SIGMA_LN}. \"Mean ± 2 SD\" is the interval that holds one seed's fit \
         with about 95 % probability; \"range\" is the smallest and largest of the {SEEDS} fits; \
         \"|z| max\" is the largest |σ_ln − {PAPER_SIGMA_LN}| / SE over the seeds, with the \
         fit's own standard error SE.\n"
    );
    let _ = writeln!(
        md,
        "| noise | kept (mean of {SEEDS}) | σ_ln mean ± 2 SD | σ_ln range | σ_ln \\|z\\| max | μ_ln mean ± 2 SD | μ_ln range |\n\
         |---|---|---|---|---|---|---|"
    );
    for &noise in &NOISES {
        let mut sigma = Vec::new();
        let mut mu = Vec::new();
        let mut z_max: f64 = 0.0;
        let mut kept = 0usize;
        for seed in 1..=SEEDS {
            let rows = synthesize(N, seed, noise, GRAVITY);
            let c = calibrate(&rows, Vec::new(), K_THRESHOLD, GRAVITY)
                .expect("synthetic data calibrates");
            sigma.push(c.beta.sigma_ln);
            mu.push(c.beta.mu_ln);
            kept += c.n_kept;
            z_max = z_max.max((c.beta.sigma_ln - PAPER_SIGMA_LN).abs() / c.beta.se_sigma);
        }
        let (sm, ss, slo, shi) = describe(&sigma);
        let (mm, ms, mlo, mhi) = describe(&mu);
        let _ = writeln!(
            md,
            "| {:.1} % | {:.0} | {sm:.3} ± {:.3} | {slo:.3} to {shi:.3} | {z_max:.1} | {mm:.3} ± {:.3} | {mlo:.3} to {mhi:.3} |",
            noise * 100.0,
            kept as f64 / SEEDS as f64,
            2.0 * ss,
            2.0 * ms,
        );
    }
    if let Some(dir) = std::path::Path::new(&out).parent() {
        std::fs::create_dir_all(dir).expect("create the output directory");
    }
    std::fs::write(&out, &md).expect("write the table");
    print!("{md}");
    eprintln!("wrote {out}");
}
