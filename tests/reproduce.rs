//! `saltation reproduce` (issue 5): the regression against exact power laws and an
//! independent normal-equations solve, and the quick reproduction end to end.

mod common;

use saltation::analysis::{fit_power_law, FitError};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use saltation::studies::reproduce::{reproduce, reproduce_with_progress, Options, RunKind};
use saltation::studies::ProgressSink;

/// Records what a study reports: `start`'s arguments, the steps, the `finish` calls.
#[derive(Default)]
struct Counting {
    started: Mutex<Vec<(u64, String)>>,
    steps: AtomicU64,
    finished: AtomicU64,
}

impl ProgressSink for Counting {
    fn start(&self, total: u64, what: &str) {
        self.started.lock().unwrap().push((total, what.to_string()));
    }
    fn inc(&self, n: u64) {
        self.steps.fetch_add(n, Ordering::Relaxed);
    }
    fn finish(&self) {
        self.finished.fetch_add(1, Ordering::Relaxed);
    }
}

fn grid(n_per_axis: usize) -> (Vec<f64>, Vec<f64>) {
    let mut d = Vec::new();
    let mut t = Vec::new();
    for i in 0..n_per_axis {
        for j in 0..n_per_axis {
            d.push(15.0 * 1.4f64.powi(i as i32));
            t.push(0.8 * 1.7f64.powi(j as i32));
        }
    }
    (d, t)
}

/// Data from an exact power law Y = 1.112 D*^0.325 T*^0.511 (the paper's Eq. 15): the fit
/// recovers the coefficients to roundoff, with R' = 1 and zero standard errors.
#[test]
fn exact_power_law_is_recovered() {
    let (d, t) = grid(5);
    let y: Vec<f64> = d
        .iter()
        .zip(&t)
        .map(|(d, t)| 1.112 * d.powf(0.325) * t.powf(0.511))
        .collect();
    let f = fit_power_law(&d, &t, &y).unwrap();
    assert!(
        (f.a - 1.112).abs() < 1e-12 && (f.b - 0.325).abs() < 1e-12 && (f.c - 0.511).abs() < 1e-12,
        "{f:?}"
    );
    assert!((f.r - 1.0).abs() < 1e-12);
    assert!(f.se_b < 1e-10 && f.se_c < 1e-10);
    assert_eq!(f.n, 25);
}

/// Seeded multiplicative noise: the coefficients are recovered within 3 standard errors, the
/// standard errors shrink as n grows (about as 1/√n), and the fit matches an independent
/// solve of the normal equations XᵀX β = Xᵀy (Cramer's rule) to 1e-10.
#[test]
fn noisy_power_law_and_normal_equations() {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(15);
    let mut se_prev = f64::INFINITY;
    for n_axis in [4usize, 8, 16] {
        let (d, t) = grid(n_axis);
        let y: Vec<f64> = d
            .iter()
            .zip(&t)
            .map(|(d, t)| {
                3.019 * d.powf(0.163) * t.powf(0.193) * (0.05 * (rng.random::<f64>() - 0.5)).exp()
            })
            .collect();
        let f = fit_power_law(&d, &t, &y).unwrap();
        assert!(
            (f.b - 0.163).abs() < 3.0 * f.se_b + 1e-3,
            "b {} ± {}",
            f.b,
            f.se_b
        );
        assert!(
            (f.c - 0.193).abs() < 3.0 * f.se_c + 1e-3,
            "c {} ± {}",
            f.c,
            f.se_c
        );
        assert!(f.se_b < se_prev, "standard errors shrink with n");
        se_prev = f.se_b;
        // Normal equations, solved independently.
        let rows: Vec<[f64; 3]> = d
            .iter()
            .zip(&t)
            .map(|(d, t)| [1.0, d.ln(), t.ln()])
            .collect();
        let mut m = [[0.0; 3]; 3];
        let mut v = [0.0; 3];
        for (r, yi) in rows.iter().zip(&y) {
            for i in 0..3 {
                v[i] += r[i] * yi.ln();
                for j in 0..3 {
                    m[i][j] += r[i] * r[j];
                }
            }
        }
        let det = |m: &[[f64; 3]; 3]| {
            m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
        };
        let d0 = det(&m);
        let mut beta = [0.0; 3];
        for k in 0..3 {
            let mut mk = m;
            for i in 0..3 {
                mk[i][k] = v[i];
            }
            beta[k] = det(&mk) / d0;
        }
        assert!(
            (f.a.ln() - beta[0]).abs() < 1e-10
                && (f.b - beta[1]).abs() < 1e-10
                && (f.c - beta[2]).abs() < 1e-10
        );
    }
}

#[test]
fn degenerate_inputs_are_refused() {
    // T* constant: rank-deficient.
    let d = [10.0, 20.0, 30.0, 40.0, 50.0];
    let t = [2.0; 5];
    let y = [1.0, 2.0, 3.0, 4.0, 5.0];
    assert!(matches!(
        fit_power_law(&d, &t, &y),
        Err(FitError::RankDeficient { .. })
    ));
    // A non-positive Y.
    let t2 = [1.0, 2.0, 3.0, 4.0, 5.0];
    let y2 = [1.0, 2.0, 0.0, 4.0, 5.0];
    assert!(matches!(
        fit_power_law(&d, &t2, &y2),
        Err(FitError::NotPositive {
            what: "Y",
            index: 2,
            ..
        })
    ));
    assert!(matches!(
        fit_power_law(&d[..3], &t2[..3], &y[..3]),
        Err(FitError::TooFewPoints { n: 3 })
    ));
}

fn decode(path: &std::path::Path) -> image::RgbImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8()
}

/// `reproduce --quick` writes three valid PNGs (decoded back: the right size, and far from
/// blank) and a report whose numbers equal the committed seed-1 reference
/// (`tests/reference/reproduce_quick.json`, every fit, run and ratio to 1e-9 relative: the run
/// is deterministic, so a change in them is a change of the model and must be explained;
/// regenerate as described in `tests/common/mod.rs`); the same seed gives the same
/// report.json (wall time excluded), and reports its progress (one step per run and one for
/// the figures) without changing the report.
#[test]
fn quick_reproduction_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let opts = |sub: &str| Options {
        quick: true,
        seeds: 1,
        ..Options::new(dir.path().join(sub))
    };
    let r = reproduce(&opts("a")).unwrap();
    for name in ["fig11.png", "fig12.png", "fig13.png"] {
        let img = decode(&dir.path().join("a").join(name));
        assert_eq!(img.dimensions(), saltation::analysis::figures::SIZE);
        let non_white = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
        let coloured = img
            .pixels()
            .filter(|p| p.0[0] != p.0[1] || p.0[1] != p.0[2])
            .count();
        let total = (img.width() * img.height()) as usize;
        assert!(non_white > total / 50, "{name}: {non_white} drawn pixels");
        assert!(coloured > 500, "{name}: {coloured} coloured pixels");
    }
    for f in [r.fits.sh_mean, r.fits.sh_p95, r.fits.sh_max, r.fits.sv_mean] {
        assert!(
            f.a.is_finite() && f.b.is_finite() && f.c.is_finite() && f.n >= 4,
            "{f:?}"
        );
    }
    let load = |sub: &str| {
        let mut v: serde_json::Value = serde_json::from_slice(
            &std::fs::read(dir.path().join(sub).join("report.json")).unwrap(),
        )
        .unwrap();
        v["wall_seconds"] = serde_json::Value::Null;
        v
    };
    let a = load("a");
    for key in ["sh_mean", "sh_p95", "sh_max", "sv_mean"] {
        for c in ["a", "b", "c", "se_a", "se_b", "se_c", "r", "n"] {
            assert!(a["fits"][key][c].is_number(), "fits.{key}.{c}");
        }
        for c in ["mean", "min", "max"] {
            assert!(
                a["single_vs_multi"][key][c].is_number(),
                "single_vs_multi.{key}.{c}"
            );
        }
    }
    assert!(a["runs"].as_array().unwrap().len() >= 4);
    assert!(
        std::fs::read_to_string(dir.path().join("a").join("report.md"))
            .unwrap()
            .contains("Where we agree")
    );
    common::golden::check("reproduce_quick", &a, 1e-9, 1e-12);
    let progress = Counting::default();
    let rb = reproduce_with_progress(&opts("b"), &progress).unwrap();
    assert_eq!(a, load("b"), "same seed, same report");
    let total = 2 * rb.runs.len() as u64 + 1;
    assert_eq!(
        *progress.started.lock().unwrap(),
        [(total, "runs".to_string())]
    );
    assert_eq!(progress.steps.load(Ordering::Relaxed), total);
    assert_eq!(progress.finished.load(Ordering::Relaxed), 1);
}

/// The README's main command through the binary, in quick form with one seed (the committed
/// reference's): `saltation reproduce --quick --seeds 1 --out DIR` exits 0, writes its five files, and its report.json equals the library's, that
/// is the committed reference (`tests/reference/reproduce_quick.json`, wall time left out).
#[test]
fn quick_reproduction_through_the_binary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_saltation"))
        .args([
            "reproduce",
            "--quick",
            "--seeds",
            "1",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "fig11.png",
        "fig12.png",
        "fig13.png",
        "report.json",
        "report.md",
    ] {
        assert!(std::fs::metadata(out.join(f)).unwrap().len() > 0, "{f}");
    }
    let mut v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    v["wall_seconds"] = serde_json::Value::Null;
    if !common::golden::updating() {
        common::golden::check("reproduce_quick", &v, 1e-9, 1e-12);
    }
}

/// `reproduce --quick --seeds 4`: each condition is the mean over its four seeds, and the
/// fits, the condition means and the multi/single ratios carry 95 % bootstrap intervals over
/// seeds that bracket their estimates; the seed-1 condition of the 4-seed report is the mean
/// of seeds 1..4, so with one seed (the test above) the numbers are the committed reference.
#[test]
fn quick_reproduction_with_seeds_has_intervals() {
    let dir = tempfile::tempdir().unwrap();
    let r = reproduce(&Options {
        quick: true,
        seeds: 4,
        ..Options::new(dir.path())
    })
    .unwrap();
    assert_eq!(r.seeds, 4);
    for f in [
        r.fits_ci.sh_mean,
        r.fits_ci.sv_mean,
        r.fits_single_ci.sh_mean,
    ] {
        assert_eq!(f.seeds, 4);
        for (est, ci) in [(f.fit.a, f.a), (f.fit.b, f.b), (f.fit.c, f.c)] {
            let ci = ci.expect("an interval at 4 seeds");
            assert!(ci.lo <= est && est <= ci.hi, "{est} not in {ci:?}");
        }
    }
    let ratio = r.single_vs_multi.sh_mean;
    let ci = ratio.ci.expect("a ratio interval at 4 seeds");
    assert!(ci.lo <= ratio.mean && ratio.mean <= ci.hi, "{ratio:?}");
    // Every seed is either successful or listed as a failure; a condition has an interval
    // exactly when at least 4 of its seeds succeeded, and it brackets the mean.
    let mut with_interval = 0;
    for row in &r.runs {
        for (k, kind) in [(0, RunKind::Multi), (1, RunKind::Single)] {
            let failed = row.failures.iter().filter(|f| f.kind == kind).count();
            assert_eq!(row.seeds_ok[k] + failed, 4, "{}", row.condition.label);
        }
        let (mean, ci) = (row.multi.map(|m| m.sh_mean), row.multi_ci.sh_mean);
        match (row.seeds_ok[0] >= 4, ci) {
            (true, Some(i)) => {
                assert!(
                    i.lo <= mean.unwrap() && mean.unwrap() <= i.hi,
                    "{}",
                    row.condition.label
                );
                with_interval += 1;
            }
            (false, None) => {}
            other => panic!("{}: {other:?}", row.condition.label),
        }
    }
    assert!(
        with_interval >= 4,
        "{with_interval} conditions with all seeds"
    );
    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(
        md.contains("4 seeds from 1") && md.contains("95 % bootstrap interval"),
        "{md}"
    );
}
