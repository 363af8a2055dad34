//! The selector's softmax choice (docs/model.md §3).

use crate::model::MAX_TASKS;
use crate::simd::{F8, Isa, L, exp_f8};

const _: () = assert!(MAX_TASKS <= L, "the softmax takes one lane per task");

/// Softmax of `k / tau` with the maximum subtracted, written into `p`
/// (only the first `k.len()` ≤ [`L`] entries); sums run in task order. The
/// exponentials are one lane-wise `exp` (the bits of `libm::exp`).
#[inline]
pub fn probabilities(k: &[f64], tau: f64, p: &mut [f64]) {
    let max = k.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut x = F8::default();
    for (xi, ki) in x.0.iter_mut().zip(k) {
        *xi = (ki - max) / tau;
    }
    let e = exp_f8(Isa::current(), &x);
    let mut sum = 0.0;
    for (pi, ei) in p.iter_mut().zip(&e.0[..k.len()]) {
        *pi = *ei;
        sum += *pi;
    }
    for pi in p.iter_mut().take(k.len()) {
        *pi /= sum;
    }
}

/// The first index whose cumulative probability exceeds `u`; the last index if
/// rounding leaves the total at or below `u`.
#[inline]
pub fn choose(p: &[f64], u: f64) -> usize {
    let mut cum = 0.0;
    for (i, pi) in p.iter().enumerate() {
        cum += pi;
        if cum > u {
            return i;
        }
    }
    p.len() - 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_when_all_units_are_equal() {
        let mut p = [0.0; 4];
        probabilities(&[0.0; 4], 0.01, &mut p);
        assert_eq!(p, [0.25; 4]);
    }

    #[test]
    fn temperature_sharpens() {
        let mut p = [0.0; 2];
        probabilities(&[0.01, 0.0], 0.01, &mut p);
        let e = libm::exp(1.0);
        assert!((p[0] - e / (e + 1.0)).abs() < 1e-15);
        assert!((p[1] - 1.0 / (e + 1.0)).abs() < 1e-15);
        // Large K stays finite thanks to the max subtraction.
        probabilities(&[1000.0, 999.99], 0.01, &mut p);
        assert!((p[0] - e / (e + 1.0)).abs() < 1e-12);
    }

    #[test]
    fn choice_is_the_first_cumulative_above_u() {
        let p = [0.25, 0.25, 0.5];
        assert_eq!(choose(&p, 0.0), 0);
        assert_eq!(choose(&p, 0.2499), 0);
        assert_eq!(choose(&p, 0.25), 1);
        assert_eq!(choose(&p, 0.5), 2);
        assert_eq!(choose(&p, 0.999), 2);
        assert_eq!(choose(&[0.5, 0.4999999], 0.9999999), 1);
    }
}
