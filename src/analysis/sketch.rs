//! Statistics of a stream of values without holding the stream: [`StreamingSummary`] gives the
//! same [`Summary`] as [`Summary::of`] (bit for bit) up to [`EXACT_UP_TO`] values, and beyond
//! that exact count and maximum, mean and standard deviation by Welford's update, and the
//! median and 95th percentile from a [`LogHistogram`], a mergeable quantile sketch with a
//! proven relative-error bound ([`LOG_HISTOGRAM_ALPHA`]).
//!
//! ## The sketch and its bound
//! [`LogHistogram`] is a fixed-bin logarithmic histogram (the store of DDSketch: Masson, Rim &
//! Lee 2019, *DDSketch: a fast and fully-mergeable quantile sketch with relative-error
//! guarantees*, PVLDB 12(12)). With `γ = (1 + α)/(1 − α)`, a value `x > 0` is counted in bin
//! `i = ⌈log_γ x⌉`, which holds `(γ^(i−1), γ^i]`; negative values in the mirrored bins of
//! `|x|`, zeros apart. A bin is represented by `x̂ = 2γ^i/(γ + 1)`, and for every `x` of the
//! bin `|x̂ − x| ≤ α |x|` (the worst cases are the bin's two ends, where the error is exactly
//! `(γ − 1)/(γ + 1) = α`). The k-th order statistic of the stream lies in the bin where the
//! cumulative count passes k, so the sketch returns it within relative error α. A type-7
//! quantile interpolates two neighbouring order statistics `x_(j)`, `x_(j+1)` with weights
//! `1 − f`, `f`; each is within α of its own magnitude, so the sketch's quantile `q̂` obeys
//!
//! `|q̂ − q| ≤ α ((1 − f)|x_(j)| + f |x_(j+1)|)`, which is `≤ α |q|` when the two have one sign.
//!
//! The bin index is computed in floating point (`ln x / ln γ`); a value within a few ulps of
//! a bin edge can land in the neighbouring bin, which adds at most a few ulps of relative
//! error to the bound (tested with `α (1 + 10⁻⁹)`). Counts merge by adding bins
//! ([`LogHistogram::merge`]), in any order, with the same result: the sketch of a
//! concatenation is the merge of the sketches, exactly.
//!
//! Memory is one count per occupied bin: about `ln(10)/(2α)` = 1 151 bins per decade the
//! values span, whatever their number.

use std::collections::BTreeMap;

use super::stats::{quantile, Summary};

/// Relative accuracy α of [`LogHistogram`]'s quantiles (see the module's bound): 0.1 %.
pub const LOG_HISTOGRAM_ALPHA: f64 = 1e-3;

/// Up to this many values [`StreamingSummary`] keeps them all and its quantiles are exact
/// (bit-identical to [`Summary::of`]); beyond, they come from a [`LogHistogram`].
pub const EXACT_UP_TO: usize = 1_000_000;

/// A fixed-bin logarithmic histogram: quantiles within relative error α, mergeable.
#[derive(Debug, Clone, PartialEq)]
pub struct LogHistogram {
    gamma: f64,
    ln_gamma: f64,
    /// Counts of `x > 0` by bin index.
    positive: BTreeMap<i32, u64>,
    /// Counts of `x < 0` by the bin index of `|x|`.
    negative: BTreeMap<i32, u64>,
    zeros: u64,
    n: u64,
}

impl LogHistogram {
    /// An empty histogram of relative accuracy `alpha` (`0 < alpha < 1`; values outside are
    /// clamped to `[1e-12, 0.5]`).
    pub fn new(alpha: f64) -> Self {
        let a = if alpha.is_finite() {
            alpha.clamp(1e-12, 0.5)
        } else {
            LOG_HISTOGRAM_ALPHA
        };
        let gamma = (1.0 + a) / (1.0 - a);
        Self {
            gamma,
            ln_gamma: gamma.ln(),
            positive: BTreeMap::new(),
            negative: BTreeMap::new(),
            zeros: 0,
            n: 0,
        }
    }

    /// The relative accuracy α = (γ − 1)/(γ + 1).
    pub fn alpha(&self) -> f64 {
        (self.gamma - 1.0) / (self.gamma + 1.0)
    }

    /// Values counted.
    pub fn count(&self) -> u64 {
        self.n
    }

    /// Occupied bins (the memory the histogram holds).
    pub fn bins(&self) -> usize {
        self.positive.len() + self.negative.len() + usize::from(self.zeros > 0)
    }

    fn index(&self, m: f64) -> i32 {
        // Clamped so that subnormal and huge magnitudes keep a finite index.
        (m.ln() / self.ln_gamma).ceil().clamp(-1e9, 1e9) as i32
    }

    fn value(&self, i: i32) -> f64 {
        2.0 * self.gamma.powi(i) / (self.gamma + 1.0)
    }

    /// Counts `x` (a NaN is ignored).
    pub fn add(&mut self, x: f64) {
        if x.is_nan() {
            return;
        }
        self.n += 1;
        if x > 0.0 {
            *self.positive.entry(self.index(x)).or_insert(0) += 1;
        } else if x < 0.0 {
            *self.negative.entry(self.index(-x)).or_insert(0) += 1;
        } else {
            self.zeros += 1;
        }
    }

    /// Adds `other`'s counts (same α; a different α is refused with `false`).
    pub fn merge(&mut self, other: &Self) -> bool {
        if other.gamma != self.gamma {
            return false;
        }
        for (&i, &c) in &other.positive {
            *self.positive.entry(i).or_insert(0) += c;
        }
        for (&i, &c) in &other.negative {
            *self.negative.entry(i).or_insert(0) += c;
        }
        self.zeros += other.zeros;
        self.n += other.n;
        true
    }

    /// The `k`-th smallest value counted (0-based), within relative error α; NaN when
    /// `k ≥ count`.
    pub fn order_statistic(&self, k: u64) -> f64 {
        if k >= self.n {
            return f64::NAN;
        }
        let mut seen = 0u64;
        // Negative values, most negative (largest |x| bin) first.
        for (&i, &c) in self.negative.iter().rev() {
            seen += c;
            if k < seen {
                return -self.value(i);
            }
        }
        seen += self.zeros;
        if k < seen {
            return 0.0;
        }
        for (&i, &c) in &self.positive {
            seen += c;
            if k < seen {
                return self.value(i);
            }
        }
        f64::NAN
    }

    /// Quantile `p` (type 7, as [`quantile`]), interpolated between the sketch's order
    /// statistics; within the module's bound of the exact one.
    pub fn quantile(&self, p: f64) -> f64 {
        if self.n == 0 {
            return f64::NAN;
        }
        if self.n == 1 {
            return self.order_statistic(0);
        }
        let h = (self.n - 1) as f64 * p;
        let lo = h.floor() as u64;
        let hi = (lo + 1).min(self.n - 1);
        let (a, b) = (self.order_statistic(lo), self.order_statistic(hi));
        a + (h - lo as f64) * (b - a)
    }
}

/// Accumulates a [`Summary`] one value at a time in bounded memory. Up to its exact limit
/// ([`EXACT_UP_TO`] by default) it keeps the values and [`StreamingSummary::finish`] is
/// [`Summary::of`] of them, bit for bit. Past the limit it drops them: count and maximum stay
/// exact, mean and standard deviation come from Welford's update over the values in the order
/// they were pushed (so the same order gives the same bits), median and p95 from a
/// [`LogHistogram`] of relative accuracy [`LOG_HISTOGRAM_ALPHA`].
#[derive(Debug, Clone)]
pub struct StreamingSummary {
    limit: usize,
    values: Vec<f64>,
    sketch: Option<LogHistogram>,
    n: usize,
    mean: f64,
    m2: f64,
    max: f64,
}

impl Default for StreamingSummary {
    fn default() -> Self {
        Self::with_exact_limit(EXACT_UP_TO)
    }
}

impl StreamingSummary {
    /// Exact up to [`EXACT_UP_TO`] values.
    pub fn new() -> Self {
        Self::default()
    }

    /// Exact up to `limit` values (for tests of the sketched regime on small streams).
    pub fn with_exact_limit(limit: usize) -> Self {
        Self {
            limit,
            values: Vec::new(),
            sketch: None,
            n: 0,
            mean: 0.0,
            m2: 0.0,
            max: f64::NEG_INFINITY,
        }
    }

    /// Whether the quantiles are still exact.
    pub fn is_exact(&self) -> bool {
        self.sketch.is_none()
    }

    /// Values pushed.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether nothing was pushed.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Adds a value (non-finite values must not be pushed, as for [`Summary::of`]).
    pub fn push(&mut self, x: f64) {
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
        self.max = self.max.max(x);
        match &mut self.sketch {
            Some(s) => s.add(x),
            None => {
                self.values.push(x);
                if self.values.len() > self.limit {
                    let mut s = LogHistogram::new(LOG_HISTOGRAM_ALPHA);
                    for &v in &self.values {
                        s.add(v);
                    }
                    self.values = Vec::new();
                    self.sketch = Some(s);
                }
            }
        }
    }

    /// The summary of the values pushed.
    pub fn finish(&self) -> Summary {
        match &self.sketch {
            None => Summary::of(&self.values),
            Some(s) => Summary {
                mean: self.mean,
                std: if self.n > 1 {
                    (self.m2 / (self.n - 1) as f64).sqrt()
                } else {
                    f64::NAN
                },
                median: s.quantile(0.5),
                p95: s.quantile(0.95),
                max: self.max,
                n: self.n,
            },
        }
    }
}

/// Exact type-7 quantile of unsorted values (a sorted copy): the reference the sketch is
/// tested against.
pub fn exact_quantile(values: &[f64], p: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    quantile(&v, p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn lognormal(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                // Box–Muller, spread over ~4 decades.
                let (u1, u2): (f64, f64) = (rng.random_range(1e-12..1.0), rng.random());
                let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
                (2.0 * z).exp()
            })
            .collect()
    }

    #[test]
    fn order_statistics_within_alpha() {
        let v = lognormal(20_000, 1);
        let mut h = LogHistogram::new(LOG_HISTOGRAM_ALPHA);
        v.iter().for_each(|&x| h.add(x));
        let mut s = v.clone();
        s.sort_by(f64::total_cmp);
        let bound = LOG_HISTOGRAM_ALPHA * (1.0 + 1e-9);
        for (k, &x) in s.iter().enumerate() {
            let e = h.order_statistic(k as u64);
            assert!((e - x).abs() <= bound * x.abs(), "k {k}: {e} vs {x}");
        }
    }

    #[test]
    fn signs_and_zeros() {
        let v = [-3.0, -0.5, 0.0, 0.0, 2.0, 7.5];
        let mut h = LogHistogram::new(1e-3);
        v.iter().for_each(|&x| h.add(x));
        for (k, &x) in v.iter().enumerate() {
            let e = h.order_statistic(k as u64);
            assert!((e - x).abs() <= 1.000_001e-3 * x.abs(), "{e} vs {x}");
        }
        assert!(h.order_statistic(6).is_nan());
    }

    #[test]
    fn merge_is_the_sketch_of_the_concatenation() {
        let (a, b) = (lognormal(5000, 2), lognormal(7000, 3));
        let (mut ha, mut hb, mut hab) = (
            LogHistogram::new(1e-3),
            LogHistogram::new(1e-3),
            LogHistogram::new(1e-3),
        );
        a.iter().for_each(|&x| ha.add(x));
        b.iter().for_each(|&x| hb.add(x));
        a.iter().chain(&b).for_each(|&x| hab.add(x));
        let mut ba = hb.clone();
        assert!(ba.merge(&ha));
        assert!(ha.merge(&hb));
        assert_eq!(ha, hab);
        assert_eq!(ba, hab);
        assert!(!ha.merge(&LogHistogram::new(1e-2)));
    }

    #[test]
    fn exact_below_the_limit_bitwise() {
        let v = lognormal(3001, 4);
        let mut s = StreamingSummary::new();
        v.iter().for_each(|&x| s.push(x));
        assert!(s.is_exact());
        let (a, b) = (s.finish(), Summary::of(&v));
        assert_eq!(a.mean.to_bits(), b.mean.to_bits());
        assert_eq!(a.std.to_bits(), b.std.to_bits());
        assert_eq!(a.median.to_bits(), b.median.to_bits());
        assert_eq!(a.p95.to_bits(), b.p95.to_bits());
        assert_eq!((a.max, a.n), (b.max, b.n));
    }

    #[test]
    fn sketched_beyond_the_limit_within_the_bound() {
        let v = lognormal(50_000, 5);
        let mut s = StreamingSummary::with_exact_limit(1000);
        v.iter().for_each(|&x| s.push(x));
        assert!(!s.is_exact());
        let (a, b) = (s.finish(), Summary::of(&v));
        assert_eq!((a.n, a.max), (b.n, b.max));
        assert!((a.mean - b.mean).abs() <= 1e-12 * b.mean.abs());
        assert!((a.std - b.std).abs() <= 1e-10 * b.std);
        for (q, e) in [(a.median, b.median), (a.p95, b.p95)] {
            assert!(
                (q - e).abs() <= LOG_HISTOGRAM_ALPHA * (1.0 + 1e-9) * e,
                "{q} vs {e}"
            );
        }
    }
}
