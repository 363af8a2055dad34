//! Summary statistics over replications: the mean and its seeded percentile
//! bootstrap confidence interval. Every sum runs in one fixed order and the
//! resampling stream is seeded, so a summary depends on its inputs alone.

use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::{Rng, SeedableRng};

/// Bootstrap resamples per interval (default of every summary).
pub const RESAMPLES: usize = 10_000;

/// Coverage of the intervals: 95%.
pub const LEVEL: f64 = 0.95;

/// A mean with its percentile bootstrap confidence interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeanCi {
    /// Mean of the sample.
    pub mean: f64,
    /// Lower end of the interval.
    pub low: f64,
    /// Upper end of the interval.
    pub high: f64,
}

/// Mean of `xs`, summed in index order (NaN for an empty slice).
pub fn mean(xs: &[f64]) -> f64 {
    xs.iter().fold(0.0, |acc, &x| acc + x) / xs.len() as f64
}

/// The mean of `xs` and its `LEVEL` percentile bootstrap interval over
/// `resamples` resamples drawn from Xoshiro256++ seeded with `seed`; `None`
/// for an empty sample.
///
/// Each resample draws `n` indices uniformly with replacement (Lemire's
/// widening multiply of one `next_u64`), and its mean is summed in draw
/// order. The interval ends are the 2.5% and 97.5% quantiles of the sorted
/// resample means, interpolated linearly between order statistics.
pub fn bootstrap_mean(xs: &[f64], resamples: usize, seed: u64) -> Option<MeanCi> {
    if xs.is_empty() || resamples == 0 {
        return None;
    }
    let n = xs.len();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut means: Vec<f64> = (0..resamples)
        .map(|_| {
            let mut sum = 0.0;
            for _ in 0..n {
                let i = ((u128::from(rng.next_u64()) * n as u128) >> 64) as usize;
                sum += xs[i];
            }
            sum / n as f64
        })
        .collect();
    means.sort_by(f64::total_cmp);
    let tail = (1.0 - LEVEL) / 2.0;
    Some(MeanCi { mean: mean(xs), low: quantile(&means, tail), high: quantile(&means, 1.0 - tail) })
}

/// The `q` quantile of sorted `xs`, interpolating linearly between order
/// statistics (Hyndman & Fan type 7).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * q;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

#[cfg(test)]
mod tests {
    use super::*;

    mod bootstrap {
        use super::*;

        #[test]
        fn all_equal_values_collapse_the_interval() {
            let ci = bootstrap_mean(&[3.5; 7], RESAMPLES, 1).unwrap();
            assert_eq!(ci, MeanCi { mean: 3.5, low: 3.5, high: 3.5 });
            let one = bootstrap_mean(&[120_000.0], RESAMPLES, 9).unwrap();
            assert_eq!(one, MeanCi { mean: 120_000.0, low: 120_000.0, high: 120_000.0 });
        }

        #[test]
        fn an_empty_sample_has_no_summary() {
            assert_eq!(bootstrap_mean(&[], RESAMPLES, 1), None);
        }

        #[test]
        fn two_values_span_the_whole_range() {
            // Resample means of {0, 1}: 0, ½, 1 with probabilities ¼, ½, ¼, so
            // the 2.5% and 97.5% quantiles are 0 and 1.
            let ci = bootstrap_mean(&[0.0, 1.0], RESAMPLES, 5).unwrap();
            assert_eq!(ci, MeanCi { mean: 0.5, low: 0.0, high: 1.0 });
        }

        #[test]
        fn one_success_in_four_gives_the_binomial_quantiles() {
            // Resample means of {0, 0, 0, 1} are k/4, k ~ Binomial(4, ¼):
            // P(0) = 0.316 > 2.5%, P(k ≥ 3) = 0.051 > 2.5% > P(4) = 0.004,
            // so the interval is [0, 0.75].
            let ci = bootstrap_mean(&[0.0, 0.0, 0.0, 1.0], RESAMPLES, 11).unwrap();
            assert_eq!(ci, MeanCi { mean: 0.25, low: 0.0, high: 0.75 });
        }

        #[test]
        fn the_seed_alone_decides_the_interval() {
            let xs = [100.0, 250.0, 180.0, 90.0, 400.0, 120.0];
            let a = bootstrap_mean(&xs, RESAMPLES, 42).unwrap();
            assert_eq!(a, bootstrap_mean(&xs, RESAMPLES, 42).unwrap());
            assert_eq!(a.mean, 190.0);
            assert!(a.low < a.mean && a.mean < a.high, "{a:?}");
            assert!(a.low >= 90.0 && a.high <= 400.0, "{a:?}");
        }
    }

    #[test]
    fn quantiles_interpolate_between_order_statistics() {
        let xs = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile(&xs, 0.0), 1.0);
        assert_eq!(quantile(&xs, 0.5), 3.0);
        assert_eq!(quantile(&xs, 1.0), 5.0);
        assert_eq!(quantile(&xs, 0.125), 1.5);
        assert_eq!(mean(&xs), 3.0);
    }
}
