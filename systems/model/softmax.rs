//! The selector's softmax choice (docs/model.md §3).

use crate::model::MAX_TASKS;
use crate::simd::{F8, Isa, L, Lane, exp, lanes_entry};

const _: () = assert!(MAX_TASKS == L, "the softmax takes one lane per task");

/// Softmax of `k / tau` over the first `n` units of `k` with their maximum
/// subtracted; the other entries are 0. The sum runs in task order; the
/// subtraction, the division by `tau`, the exponentials (the bits of
/// `libm::exp`) and the division by the sum are lane-wise, one lane per
/// task, on [`Isa::current`].
#[inline]
pub fn probabilities(k: &[f64; MAX_TASKS], n: usize, tau: f64) -> [f64; MAX_TASKS] {
    let max = k[..n].iter().copied().fold(f64::NEG_INFINITY, f64::max);
    softmax_on(Isa::current(), &F8(*k), n, max, tau).0
}

lanes_entry! {
    /// [`probabilities`] on `isa`, `max` the maximum of the first `n` units.
    fn softmax_on(k: &F8, n: usize, max: f64, tau: f64) -> F8 = softmax;
}

#[inline(always)]
fn softmax<V: Lane>(k: &F8, n: usize, max: f64, tau: f64) -> F8 {
    let used = V::mask(((1u16 << n) - 1) as u8);
    // The unused lanes take x = 0 (not whatever their units hold, which could
    // send them to `exp`'s slow path).
    let x = V::select(used, (V::load(k) - V::splat(max)) / V::splat(tau), V::splat(0.0));
    let e = exp(x);
    let mut sum = 0.0;
    for &v in &e.to_array()[..n] {
        sum += v;
    }
    let mut p = F8::default();
    V::select(used, e / V::splat(sum), V::splat(0.0)).store(&mut p);
    p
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
        let p = probabilities(&[0.0; MAX_TASKS], 4, 0.01);
        assert_eq!(p, [0.25, 0.25, 0.25, 0.25, 0.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn temperature_sharpens() {
        let k = |a: f64, b: f64| [a, b, 7.0, -3.0, 0.0, 0.0, 0.0, 0.0];
        let p = probabilities(&k(0.01, 0.0), 2, 0.01);
        let e = libm::exp(1.0);
        assert!((p[0] - e / (e + 1.0)).abs() < 1e-15);
        assert!((p[1] - 1.0 / (e + 1.0)).abs() < 1e-15);
        // Large K stays finite thanks to the max subtraction.
        let p = probabilities(&k(1000.0, 999.99), 2, 0.01);
        assert!((p[0] - e / (e + 1.0)).abs() < 1e-12);
        assert_eq!(p[2..], [0.0; 6]);
    }

    /// The scalar softmax the lanes replace: one `libm::exp` per task.
    fn scalar(k: &[f64], tau: f64) -> Vec<f64> {
        let max = k.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let e: Vec<f64> = k.iter().map(|ki| libm::exp((ki - max) / tau)).collect();
        let mut sum = 0.0;
        for ei in &e {
            sum += ei;
        }
        e.iter().map(|ei| ei / sum).collect()
    }

    #[test]
    fn lanes_give_the_scalar_bits_on_every_isa() {
        use rand_xoshiro::Xoshiro256PlusPlus;
        use rand_xoshiro::rand_core::{Rng, SeedableRng};
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(35);
        let mut draw = |scale: f64| (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * scale - scale / 2.0;
        for round in 0..4000 {
            let n = 1 + round % MAX_TASKS;
            // Units near each other, far apart (exp's slow path below -708),
            // and with a NaN, which f64::max skips and the sum then carries.
            let scale = [0.02, 1.0, 20.0][round % 3];
            let mut k = [0.0; MAX_TASKS];
            k.iter_mut().for_each(|x| *x = draw(scale));
            if round % 97 == 0 {
                k[round % n] = f64::NAN;
            }
            let tau = [0.01, 0.1, 1.0][round / 3 % 3];
            let want = scalar(&k[..n], tau);
            for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
                let p = isa.with(|| probabilities(&k, n, tau));
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&p[..n]), bits(&want), "{isa:?} n {n} tau {tau} k {k:?}");
                assert_eq!(p[n..], [0.0; MAX_TASKS][n..], "{isa:?}");
            }
        }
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
