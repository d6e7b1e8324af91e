//! Seeded bootstrap intervals over replicates (seeds): the intervals of `saltation merge` and of
//! `reproduce --seeds`.
//!
//! A saltation statistic is a random variable of the seed. With `n` seeds, the replicates are
//! resampled with replacement `B` times (a ChaCha8 stream from a fixed seed, so the same inputs
//! give the same interval, bit for bit); the statistic is recomputed on each resample and the
//! interval is read off the resamples' quantiles.
//!
//! The plain percentile interval is too narrow for few replicates (its coverage of a mean at
//! n = 4 is about 80 % rather than 95 %). We use Hesterberg's *expanded percentile* interval
//! (Hesterberg 2015, "What teachers should know about the bootstrap", Am. Stat. 69(4), §4.4):
//! the percentile interval at the level `1 − α'` with `Φ⁻¹(1 − α'/2) = √(n/(n−1)) t_{n−1,
//! 1−α/2}`, which corrects both the `n − 1` divisor and the t quantile the bootstrap leaves
//! out. Its coverage of the mean over 1 000 synthetic ensembles is measured in
//! `tests/sweep.rs` (the numbers are in `docs/model.md` §11). At n = 2 and 3 the resamples
//! have too few distinct values for any bootstrap interval to be honest: [`Bootstrap::interval`] gives
//! none below [`MIN_REPLICATES`].

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use statrs::distribution::{ContinuousCDF, Normal, StudentsT};

/// Default number of resamples.
pub const DEFAULT_RESAMPLES: usize = 2000;
/// Fewest resamples `merge` takes (fewer give no usable 95 % interval).
pub const RESAMPLES_MIN: usize = 100;
/// Most resamples `merge` and `reproduce` take: 50 × the default, a few seconds a point;
/// 10¹¹ asked the allocator for 800 GB (found by a new user's trial).
pub const RESAMPLES_MAX: usize = 100_000;
/// Default seed of the resampling stream.
pub const DEFAULT_SEED: u64 = 1;
/// Default confidence level.
pub const DEFAULT_LEVEL: f64 = 0.95;
/// Fewest replicates for which an interval is given (below it: `None`).
pub const MIN_REPLICATES: usize = 4;

/// How to bootstrap.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Bootstrap {
    /// Number of resamples B.
    pub resamples: usize,
    /// Seed of the resampling stream.
    pub seed: u64,
    /// Confidence level, in (0, 1).
    pub level: f64,
}

impl Default for Bootstrap {
    fn default() -> Self {
        Self {
            resamples: DEFAULT_RESAMPLES,
            seed: DEFAULT_SEED,
            level: DEFAULT_LEVEL,
        }
    }
}

/// An estimate with its confidence interval.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Interval {
    /// The statistic on the replicates as they are.
    pub estimate: f64,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

impl Interval {
    /// Whether `v` lies in `[lo, hi]`.
    pub fn contains(&self, v: f64) -> bool {
        self.lo <= v && v <= self.hi
    }
}

impl Bootstrap {
    /// The `B` resamples of `n` replicates: each a list of `n` indices drawn with replacement.
    /// The same `(n, seed, resamples)` give the same resamples. `f` is called once per
    /// resample, in order, with a buffer it must not keep.
    pub fn for_each_resample(&self, n: usize, mut f: impl FnMut(&[usize])) {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut idx = vec![0usize; n];
        for _ in 0..self.resamples {
            for i in idx.iter_mut() {
                *i = rng.random_range(0..n);
            }
            f(&idx);
        }
    }

    /// The expanded-percentile level `1 − α'` for `n` replicates (see the module docs).
    pub fn expanded_level(&self, n: usize) -> f64 {
        let alpha = 1.0 - self.level;
        let df = (n.max(2) - 1) as f64;
        let t = StudentsT::new(0.0, 1.0, df)
            .expect("df ≥ 1")
            .inverse_cdf(1.0 - alpha / 2.0);
        let z = (n as f64 / df).sqrt() * t;
        let std = Normal::standard();
        1.0 - 2.0 * (1.0 - std.cdf(z))
    }

    /// The interval of a statistic from its value on the replicates (`estimate`) and on the
    /// resamples (`replicates`, non-finite values dropped), for `n` replicates. `None` below
    /// [`MIN_REPLICATES`] or when fewer than half the resamples gave a finite value.
    pub fn interval(&self, estimate: f64, replicates: &mut Vec<f64>, n: usize) -> Option<Interval> {
        replicates.retain(|v| v.is_finite());
        if n < MIN_REPLICATES || replicates.len() * 2 < self.resamples || !estimate.is_finite() {
            return None;
        }
        replicates.sort_by(f64::total_cmp);
        let level = self.expanded_level(n);
        let q = |p: f64| crate::analysis::stats::quantile(replicates, p);
        Some(Interval {
            estimate,
            lo: q((1.0 - level) / 2.0),
            hi: q((1.0 + level) / 2.0),
        })
    }

    /// The interval of the mean of `values` (one per replicate).
    pub fn mean(&self, values: &[f64]) -> Option<Interval> {
        let n = values.len();
        if n < MIN_REPLICATES {
            return None;
        }
        let estimate = values.iter().sum::<f64>() / n as f64;
        let mut reps = Vec::with_capacity(self.resamples);
        self.for_each_resample(n, |idx| {
            reps.push(idx.iter().map(|&i| values[i]).sum::<f64>() / n as f64)
        });
        self.interval(estimate, &mut reps, n)
    }
}

/// The coverage of [`Bootstrap::mean`]'s interval for `n` replicates, measured: the share of
/// `ensembles` synthetic ensembles of `n` standard normal replicates (a ChaCha8 stream from
/// `seed`) whose interval contains the true mean 0. What a report quotes beside its intervals.
pub fn measured_coverage(boot: &Bootstrap, n: usize, ensembles: usize, seed: u64) -> f64 {
    use rand_distr::{Distribution, StandardNormal};
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let data: Vec<Vec<f64>> = (0..ensembles)
        .map(|_| (0..n).map(|_| StandardNormal.sample(&mut rng)).collect())
        .collect();
    let hits = data
        .par_iter()
        .filter(|v| boot.mean(v).is_some_and(|i| i.contains(0.0)))
        .count();
    hits as f64 / ensembles.max(1) as f64
}

/// A power-law fit `Y = a D*^b T*^c` over points whose `Y` is a mean over replicates, with
/// bootstrap intervals that resample the replicates (seeds): the same seeds for every point,
/// since one seed's runs share nothing but their seed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PowerLawIntervals {
    /// The fit of the points' means (with the regression's own standard errors).
    pub fit: crate::analysis::PowerLawFit,
    /// Interval of a (`None` below [`MIN_REPLICATES`] seeds).
    pub a: Option<Interval>,
    /// Interval of b.
    pub b: Option<Interval>,
    /// Interval of c.
    pub c: Option<Interval>,
    /// Seeds (replicates).
    pub seeds: usize,
}

/// The mean of `row`'s values at `idx` (skipping failed runs, `None`); `None` if all failed.
pub fn resampled_mean(row: &[Option<f64>], idx: &[usize]) -> Option<f64> {
    let (mut s, mut k) = (0.0, 0usize);
    for &i in idx {
        if let Some(v) = row[i] {
            s += v;
            k += 1;
        }
    }
    (k > 0).then(|| s / k as f64)
}

/// Fits `y = a D*^b T*^c` to the means over replicates of `y[point][seed]` (`None`: that run
/// failed; a point with no successful run is left out) and bootstraps the seeds. Every row of
/// `y` has one entry per seed.
pub fn power_law(
    d_star: &[f64],
    t_star: &[f64],
    y: &[Vec<Option<f64>>],
    boot: &Bootstrap,
) -> Result<PowerLawIntervals, crate::analysis::FitError> {
    let seeds = y.first().map_or(0, Vec::len);
    let all: Vec<usize> = (0..seeds).collect();
    let fit_at = |idx: &[usize]| {
        let (mut d, mut t, mut v) = (Vec::new(), Vec::new(), Vec::new());
        for (p, row) in y.iter().enumerate() {
            if let Some(m) = resampled_mean(row, idx) {
                d.push(d_star[p]);
                t.push(t_star[p]);
                v.push(m);
            }
        }
        crate::analysis::fit_power_law(&d, &t, &v)
    };
    let fit = fit_at(&all)?;
    if seeds < MIN_REPLICATES {
        return Ok(PowerLawIntervals {
            fit,
            a: None,
            b: None,
            c: None,
            seeds,
        });
    }
    // The resamples are drawn in order (one stream), then refitted in parallel and collected
    // in order: the same intervals whatever the thread count.
    let mut resamples = Vec::with_capacity(boot.resamples);
    boot.for_each_resample(seeds, |idx| resamples.push(idx.to_vec()));
    let fits: Vec<[f64; 3]> = resamples
        .par_iter()
        .map(|idx| match fit_at(idx) {
            Ok(f) => [f.a, f.b, f.c],
            Err(_) => [f64::NAN; 3],
        })
        .collect();
    let (mut ra, mut rb, mut rc): (Vec<f64>, Vec<f64>, Vec<f64>) = (
        fits.iter().map(|f| f[0]).collect(),
        fits.iter().map(|f| f[1]).collect(),
        fits.iter().map(|f| f[2]).collect(),
    );
    Ok(PowerLawIntervals {
        fit,
        a: boot.interval(fit.a, &mut ra, seeds),
        b: boot.interval(fit.b, &mut rb, seeds),
        c: boot.interval(fit.c, &mut rc, seeds),
        seeds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expanded_level_widens_for_few_replicates_and_tends_to_the_level() {
        let b = Bootstrap::default();
        // n = 4: √(4/3)·t_{3,0.975} = 1.1547·3.1824 = 3.6747 → 1 − α' = 0.999762.
        assert!(
            (b.expanded_level(4) - 0.999762).abs() < 2e-6,
            "{}",
            b.expanded_level(4)
        );
        assert!((b.expanded_level(100_000) - 0.95).abs() < 1e-4);
    }

    #[test]
    fn the_same_inputs_give_the_same_interval() {
        let v = [1.0, 2.0, 4.0, 3.0, 7.0];
        let b = Bootstrap::default();
        assert_eq!(b.mean(&v), b.mean(&v));
        let i = b.mean(&v).unwrap();
        assert_eq!(i.estimate, 3.4);
        assert!(i.lo < 3.4 && 3.4 < i.hi && i.lo >= 1.0 && i.hi <= 7.0);
    }

    #[test]
    fn too_few_replicates_give_no_interval() {
        assert_eq!(Bootstrap::default().mean(&[1.0, 2.0, 3.0]), None);
        assert_eq!(Bootstrap::default().mean(&[]), None);
    }
}
