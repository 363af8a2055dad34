//! Random draws and seed derivation (docs/model.md §2 "Random draws", docs/model.md §7).
//!
//! A replication's seed is a SplitMix64 chain over the master seed, the
//! condition's name, the bits of η_p and the replication index. It owns one
//! Xoshiro256++ training stream and an evaluation key; every evaluation
//! trial draws from a stream of its own, keyed by (key, evaluation index,
//! task, evaluation trial), so evaluation never moves the training stream
//! and the trials of an evaluation are independent of each other.

use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::{Rng, SeedableRng};

/// One step of SplitMix64 applied to `x` (the finaliser of Steele et al.).
#[inline]
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// FNV-1a over the bytes of `s`: a stable 64-bit code for a condition name.
pub fn fnv1a(s: &str) -> u64 {
    s.bytes().fold(0xCBF2_9CE4_8422_2325, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01B3))
}

/// The seed of replication `index` of the cell (`condition`, `predictor_lr`)
/// under `master` (docs/model.md §7): it depends on those four values alone.
pub fn replication_seed(master: u64, condition: &str, predictor_lr: f64, index: u32) -> u64 {
    let mut h = splitmix64(master);
    h = splitmix64(h ^ fnv1a(condition));
    h = splitmix64(h ^ predictor_lr.to_bits());
    splitmix64(h ^ u64::from(index))
}

/// The training stream and the evaluation key of a seed: training is
/// `Xoshiro256PlusPlus::seed_from_u64(seed)`, the key is
/// SplitMix64(seed ⊕ [`EVAL_DOMAIN`]).
pub fn streams(seed: u64) -> (Xoshiro256PlusPlus, u64) {
    (Xoshiro256PlusPlus::seed_from_u64(seed), splitmix64(seed ^ EVAL_DOMAIN))
}

/// The constant that separates a seed's evaluation key from its training
/// seed (the bytes of "eval" in ASCII, then zeros).
pub const EVAL_DOMAIN: u64 = 0x6576_616C_0000_0000;

/// The stream of one evaluation trial (docs/model.md §2 "Random draws"):
/// `Xoshiro256PlusPlus::seed_from_u64` of the SplitMix64 chain
/// key → evaluation (0 at trial 0) → task → trial, each step
/// `h = splitmix64(h ⊕ x)`, as the replication seeds are made.
#[inline]
pub fn eval_stream(key: u64, evaluation: u32, task: usize, trial: u32) -> Xoshiro256PlusPlus {
    let mut h = splitmix64(key ^ u64::from(evaluation));
    h = splitmix64(h ^ task as u64);
    Xoshiro256PlusPlus::seed_from_u64(splitmix64(h ^ u64::from(trial)))
}

/// A uniform draw in [0, 1): `(next_u64 >> 11) · 2⁻⁵³` (docs/model.md §2).
#[inline]
pub fn uniform(rng: &mut Xoshiro256PlusPlus) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A uniform draw in [lo, hi): `lo + (hi − lo) · u`.
#[inline]
pub fn uniform_in(rng: &mut Xoshiro256PlusPlus, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * uniform(rng)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_the_reference_sequence() {
        // Reference: SplitMix64 seeded with 0 yields 0xE220A8397B1DCDAF first
        // (state advanced once by the golden gamma, then mixed).
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
    }

    #[test]
    fn fnv1a_matches_the_reference() {
        assert_eq!(fnv1a(""), 0xCBF2_9CE4_8422_2325);
        assert_eq!(fnv1a("a"), 0xAF63_DC4C_8601_EC8C);
    }

    #[test]
    fn seeds_separate_every_coordinate() {
        let base = replication_seed(1, "tp", 0.05, 0);
        assert_ne!(base, replication_seed(2, "tp", 0.05, 0));
        assert_ne!(base, replication_seed(1, "sp", 0.05, 0));
        assert_ne!(base, replication_seed(1, "tp", 0.1, 0));
        assert_ne!(base, replication_seed(1, "tp", 0.05, 1));
        assert_eq!(base, replication_seed(1, "tp", 0.05, 0));
    }

    #[test]
    fn uniform_is_in_unit_interval_and_uses_the_top_53_bits() {
        let (mut train, key) = streams(42);
        let mut copy = train.clone();
        let raw = copy.next_u64();
        let u = uniform(&mut train);
        assert_eq!(u, (raw >> 11) as f64 / 9_007_199_254_740_992.0);
        assert!((0.0..1.0).contains(&u));
        // An evaluation stream is a different sequence.
        assert_ne!(uniform(&mut eval_stream(key, 0, 0, 0)), uniform(&mut streams(42).0));
    }

    /// The first draw of the stream keyed (0, 0, 0, 0).
    const EVAL_STREAM_ZERO: u64 = 13_455_478_169_099_370_058;

    #[test]
    fn evaluation_streams_separate_every_coordinate() {
        let first = |s: &mut Xoshiro256PlusPlus| s.next_u64();
        let key = streams(7).1;
        let base = first(&mut eval_stream(key, 3, 2, 5));
        assert_eq!(base, first(&mut eval_stream(key, 3, 2, 5)));
        assert_ne!(base, first(&mut eval_stream(streams(8).1, 3, 2, 5)));
        assert_ne!(base, first(&mut eval_stream(key, 4, 2, 5)));
        assert_ne!(base, first(&mut eval_stream(key, 3, 1, 5)));
        assert_ne!(base, first(&mut eval_stream(key, 3, 2, 6)));
        // Pinned: a change of the keying would change every evaluation.
        assert_eq!(first(&mut eval_stream(0, 0, 0, 0)), EVAL_STREAM_ZERO);
    }

    #[test]
    fn xoshiro_seed_from_u64_is_pinned() {
        // Pinned: a change of rand_xoshiro's seeding would change every result.
        let (mut train, _) = streams(42);
        assert_eq!(train.next_u64(), 15_021_278_609_987_233_951);
    }
}
