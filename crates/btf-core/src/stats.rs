//! Streaming statistics (Welford's algorithm, mergeable for parallel reductions).

/// Count, mean, population variance, minimum and maximum of a stream of numbers, in one pass
/// and O(1) memory. Two accumulators combine with [`RunningStats::merge`] (Chan, Golub and
/// LeVeque's pairwise update), so it works as a rayon `fold`/`reduce` accumulator.
///
/// An empty accumulator reports count 0, mean 0, variance 0, min +∞ and max −∞ (the identity
/// of `merge`). NaN pushed in propagates to the mean and variance (min/max ignore it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunningStats {
    count: u64,
    mean: f64,
    m2: f64,
    min: f64,
    max: f64,
}

impl Default for RunningStats {
    fn default() -> Self {
        Self::new()
    }
}

impl RunningStats {
    /// An empty accumulator.
    pub fn new() -> Self {
        RunningStats {
            count: 0,
            mean: 0.0,
            m2: 0.0,
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
        }
    }

    /// Adds one value.
    pub fn push(&mut self, x: f64) {
        self.count += 1;
        let delta = x - self.mean;
        self.mean += delta / self.count as f64;
        self.m2 += delta * (x - self.mean);
        self.min = self.min.min(x);
        self.max = self.max.max(x);
    }

    /// The statistics of a slice, in two passes (sum, then centred squares): the same
    /// numbers as pushing the values one by one up to rounding, without a division per value.
    pub fn from_values(values: &[f64]) -> Self {
        if values.is_empty() {
            return Self::new();
        }
        let (mut sum, mut min, mut max) = (0.0f64, f64::INFINITY, f64::NEG_INFINITY);
        for &x in values {
            sum += x;
            min = min.min(x);
            max = max.max(x);
        }
        let mean = sum / values.len() as f64;
        let m2 = values.iter().map(|&x| (x - mean) * (x - mean)).sum();
        RunningStats {
            count: values.len() as u64,
            mean,
            m2,
            min,
            max,
        }
    }

    /// Combines `other` into `self`: the result equals pushing all of `other`'s values.
    pub fn merge(&mut self, other: &RunningStats) {
        if other.count == 0 {
            return;
        }
        if self.count == 0 {
            *self = *other;
            return;
        }
        let n_a = self.count as f64;
        let n_b = other.count as f64;
        let n = n_a + n_b;
        let delta = other.mean - self.mean;
        self.mean += delta * n_b / n;
        self.m2 += other.m2 + delta * delta * n_a * n_b / n;
        self.count += other.count;
        self.min = self.min.min(other.min);
        self.max = self.max.max(other.max);
    }

    /// `self` merged with `other` (for `reduce`).
    pub fn merged(mut self, other: RunningStats) -> RunningStats {
        self.merge(&other);
        self
    }

    /// Number of values pushed.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Whether no value was pushed.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// Mean (0 when empty).
    pub fn mean(&self) -> f64 {
        self.mean
    }

    /// Population variance `Σ(x − mean)² / n` (0 when empty).
    pub fn variance(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            (self.m2 / self.count as f64).max(0.0)
        }
    }

    /// Population standard deviation.
    pub fn std_dev(&self) -> f64 {
        self.variance().sqrt()
    }

    /// Smallest value (+∞ when empty).
    pub fn min(&self) -> f64 {
        self.min
    }

    /// Largest value (−∞ when empty).
    pub fn max(&self) -> f64 {
        self.max
    }
}

impl Extend<f64> for RunningStats {
    fn extend<I: IntoIterator<Item = f64>>(&mut self, iter: I) {
        for x in iter {
            self.push(x);
        }
    }
}

impl FromIterator<f64> for RunningStats {
    fn from_iter<I: IntoIterator<Item = f64>>(iter: I) -> Self {
        let mut s = RunningStats::new();
        s.extend(iter);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                // large offset to stress the numerics of a naive one-pass formula
                1e6 + ((s >> 11) as f64 / (1u64 << 53) as f64) * 10.0
            })
            .collect()
    }

    fn two_pass(x: &[f64]) -> (f64, f64) {
        let n = x.len() as f64;
        let mean = x.iter().sum::<f64>() / n;
        let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
        (mean, var)
    }

    #[test]
    fn from_values_matches_pushing() {
        let x = data(5000, 7);
        let pushed: RunningStats = x.iter().copied().collect();
        let batch = RunningStats::from_values(&x);
        assert_eq!(batch.count(), 5000);
        assert!((batch.mean() - pushed.mean()).abs() < 1e-9 * pushed.mean());
        assert!((batch.variance() - pushed.variance()).abs() < 1e-9 * pushed.variance());
        assert_eq!(batch.min(), pushed.min());
        assert_eq!(batch.max(), pushed.max());
        assert!(RunningStats::from_values(&[]).is_empty());
    }

    #[test]
    fn matches_two_pass() {
        let x = data(10_000, 7);
        let s: RunningStats = x.iter().copied().collect();
        let (mean, var) = two_pass(&x);
        assert_eq!(s.count(), 10_000);
        assert!((s.mean() - mean).abs() < 1e-8, "{} vs {mean}", s.mean());
        assert!(
            (s.variance() - var).abs() / var < 1e-9,
            "{} vs {var}",
            s.variance()
        );
        assert_eq!(s.min(), x.iter().copied().fold(f64::INFINITY, f64::min));
        assert_eq!(s.max(), x.iter().copied().fold(f64::NEG_INFINITY, f64::max));
        // closed form: 1..=n has mean (n+1)/2 and variance (n²−1)/12
        let s: RunningStats = (1..=100).map(f64::from).collect();
        assert!((s.mean() - 50.5).abs() < 1e-12);
        assert!((s.variance() - (100.0 * 100.0 - 1.0) / 12.0).abs() < 1e-9);
    }

    #[test]
    fn merge_is_associative_and_exact() {
        let x = data(3000, 11);
        let (a, rest) = x.split_at(700);
        let (b, c) = rest.split_at(1500);
        let sa: RunningStats = a.iter().copied().collect();
        let sb: RunningStats = b.iter().copied().collect();
        let sc: RunningStats = c.iter().copied().collect();
        let left = sa.merged(sb).merged(sc);
        let right = sa.merged(sb.merged(sc));
        let all: RunningStats = x.iter().copied().collect();
        for s in [left, right] {
            assert_eq!(s.count(), all.count());
            assert!((s.mean() - all.mean()).abs() < 1e-8);
            assert!((s.variance() - all.variance()).abs() / all.variance() < 1e-9);
            assert_eq!((s.min(), s.max()), (all.min(), all.max()));
        }
        assert!((left.variance() - right.variance()).abs() / all.variance() < 1e-10);
        // empty is the identity
        assert_eq!(RunningStats::new().merged(sa), sa);
        assert_eq!(sa.merged(RunningStats::new()), sa);
        let e = RunningStats::new();
        assert_eq!((e.count(), e.mean(), e.variance()), (0, 0.0, 0.0));
    }

    #[test]
    fn rayon_reduction() {
        use rayon::prelude::*;
        let x = data(20_000, 3);
        let par = x
            .par_iter()
            .fold(RunningStats::new, |mut s, &v| {
                s.push(v);
                s
            })
            .reduce(RunningStats::new, RunningStats::merged);
        let (mean, var) = two_pass(&x);
        assert_eq!(par.count(), 20_000);
        assert!((par.mean() - mean).abs() < 1e-8);
        assert!((par.variance() - var).abs() / var < 1e-9);
    }
}
