//! Lane-wise `exp` and `sincos` against libm 0.2.16, bit for bit, on every
//! instruction set this CPU has: a sample here, ≥ 10⁸ inputs each in the
//! ignored `*_long` tests (`cargo test --workspace --release -- --ignored long`).

use super::{F8, Isa, L, exp_f8, sincos_f8};
use crate::model::kinematics::DEG;
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::{Rng, SeedableRng};

/// The high-word thresholds of `exp`, and points where its k changes.
// The decimal thresholds are libm's, digit for digit.
#[allow(clippy::excessive_precision)]
fn exp_edges() -> Vec<f64> {
    let mut v: Vec<f64> = [0x4086232b, 0x3fd62e43, 0x3fd62e42, 0x3ff0a2b2, 0x3e300001, 0x3e300000]
        .iter()
        .map(|&h: &u64| f64::from_bits(h << 32))
        .collect();
    v.extend([709.782712893383973096, 708.39641853226410622, 745.13321910194110842, 0.0, 1.0]);
    v.extend((1..1100).map(|n| (n as f64 + 0.5) * core::f64::consts::LN_2));
    v
}

/// The high-word thresholds of `sincos` and the arm's exact angles.
fn sincos_edges() -> Vec<f64> {
    let mut v: Vec<f64> =
        [0x3e46a09e, 0x3fe921fc, 0x4002d97d, 0x400f6a7b, 0x3ff921fb, 0x3ff921fc, 0x400921fb, 0x400921fc]
            .iter()
            .map(|&h: &u64| f64::from_bits(h << 32))
            .collect();
    v.extend([core::f64::consts::FRAC_PI_2, core::f64::consts::PI, core::f64::consts::FRAC_PI_4, 0.0]);
    v.extend((-450..=450).map(|d| d as f64 * DEG));
    v
}

/// `n` inputs: for each edge, ±`ulps` neighbours of both signs, then uniform
/// draws from each range, then random bit patterns.
fn inputs(n: usize, edges: &[f64], ulps: u64, ranges: &[(f64, f64)], seed: u64) -> Vec<f64> {
    let mut v = Vec::with_capacity(n);
    for &e in edges {
        for k in 0..=ulps {
            for s in [1.0, -1.0] {
                v.push(s * f64::from_bits(e.to_bits() + k));
                v.push(s * f64::from_bits(e.to_bits().saturating_sub(k)));
            }
        }
    }
    v.extend([f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -0.0, f64::MIN_POSITIVE, 5e-324, f64::MAX]);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let rest = n.saturating_sub(v.len());
    for i in 0..rest {
        let x = if i % (ranges.len() + 1) == ranges.len() {
            f64::from_bits(rng.next_u64())
        } else {
            let (lo, hi) = ranges[i % (ranges.len() + 1)];
            lo + (hi - lo) * ((rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64))
        };
        v.push(x);
    }
    v
}

/// Runs `check` on every lane packet of `xs` (lanes rotated so each input
/// meets every lane position over the run) and returns the mismatches.
fn mismatches(xs: &[f64], isa: Isa, check: impl Fn(Isa, &F8) -> Vec<(f64, String)>) -> Vec<(f64, String)> {
    let mut bad = Vec::new();
    for (c, chunk) in xs.chunks(L).enumerate() {
        let mut f = F8::splat(0.5);
        for (i, &x) in chunk.iter().enumerate() {
            f.0[(i + c) % L] = x;
        }
        bad.extend(check(isa, &f));
        if bad.len() > 10 {
            break;
        }
    }
    bad
}

fn check_exp(isa: Isa, f: &F8) -> Vec<(f64, String)> {
    let y = exp_f8(isa, f);
    (0..L)
        .filter(|&i| y.0[i].to_bits() != libm::exp(f.0[i]).to_bits())
        .map(|i| (f.0[i], format!("{} vs libm {}", y.0[i], libm::exp(f.0[i]))))
        .collect()
}

fn check_sincos(isa: Isa, f: &F8) -> Vec<(f64, String)> {
    let (s, c) = sincos_f8(isa, f);
    (0..L)
        .filter(|&i| {
            let (ls, lc) = libm::sincos(f.0[i]);
            (s.0[i].to_bits(), c.0[i].to_bits()) != (ls.to_bits(), lc.to_bits())
        })
        .map(|i| (f.0[i], format!("({}, {}) vs libm {:?}", s.0[i], c.0[i], libm::sincos(f.0[i]))))
        .collect()
}

const EXP_RANGES: [(f64, f64); 5] =
    [(-60.0, 0.0), (-5.0, 5.0), (-40.0, 40.0), (-760.0, 760.0), (-1e-6, 1e-6)];
const SINCOS_RANGES: [(f64, f64); 3] = [(-4.0, 4.0), (0.0, core::f64::consts::PI), (-20.0, 20.0)];

fn run_exp(n: usize, ulps: u64) {
    let xs = inputs(n, &exp_edges(), ulps, &EXP_RANGES, 1);
    for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
        let bad = mismatches(&xs, isa, check_exp);
        assert!(bad.is_empty(), "{isa}: {bad:?}");
    }
}

fn run_sincos(n: usize, ulps: u64) {
    let xs = inputs(n, &sincos_edges(), ulps, &SINCOS_RANGES, 2);
    for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
        let bad = mismatches(&xs, isa, check_sincos);
        assert!(bad.is_empty(), "{isa}: {bad:?}");
    }
}

#[test]
fn lane_exp_equals_libm_on_a_sample() {
    run_exp(400_000, 40);
}

#[test]
fn lane_sincos_equals_libm_on_a_sample() {
    run_sincos(400_000, 40);
}

#[test]
#[ignore = "10^8 inputs per instruction set; run with --release --ignored"]
fn lane_exp_equals_libm_long() {
    run_exp(100_000_000, 200_000);
}

#[test]
#[ignore = "10^8 inputs per instruction set; run with --release --ignored"]
fn lane_sincos_equals_libm_long() {
    run_sincos(100_000_000, 200_000);
}

#[test]
fn masks_round_trip_through_bits_on_every_isa() {
    // exp of 0 is 1 and of NaN is NaN: the special lanes mix with the vector ones.
    for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
        for bits in 0..=255u8 {
            let f = F8(core::array::from_fn(|i| if bits >> i & 1 == 1 { f64::NAN } else { 0.0 }));
            let y = exp_f8(isa, &f);
            let got = (0..L).fold(0u8, |m, i| m | (u8::from(y.0[i].is_nan()) << i));
            assert_eq!(got, bits, "{isa}");
        }
    }
}
