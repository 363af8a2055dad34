//! Lane-wise `sincos`, bit-identical to `libm::sincos` of libm 0.2.16
//! (FreeBSD's `s_sin.c`/`k_sin.c`/`k_cos.c`/`e_rem_pio2.c`) in every lane.
//!
//! Vectorised: the lanes with |x| ≤ π/4 (the kernels directly) and those
//! with |x| ≤ 5π/4 that libm reduces by one or two multiples of π/2 in
//! `rem_pio2`'s fast path. libm's thresholds are on the high word of |x|
//! and are compared as |x| against the first double of that high word, as
//! in [`super::exp`]. Every other lane (tiny, the "medium" reduction libm
//! uses near ±π/2 and ±π, |x| > 5π/4, NaN and ±∞) is recomputed with
//! `libm::sincos` itself.

// The constants are libm's, digit for digit as in its source (the same doubles).
#![allow(clippy::excessive_precision, clippy::approx_constant)]

use super::{L, Lane, from_high};

const PIO2_1: f64 = 1.57079632673412561417e+00;
const PIO2_1T: f64 = 6.07710050650619224932e-11;
const S1: f64 = -1.66666666666666324348e-01;
const S2: f64 = 8.33333333332248946124e-03;
const S3: f64 = -1.98412698298579493134e-04;
const S4: f64 = 2.75573137070700676789e-06;
const S5: f64 = -2.50507602534068634195e-08;
const S6: f64 = 1.58969099521155010221e-10;
const C1: f64 = 4.16666666666666019037e-02;
const C2: f64 = -1.38888888888741095749e-03;
const C3: f64 = 2.48015872894767294178e-05;
const C4: f64 = -2.75573143513906633035e-07;
const C5: f64 = 2.08757232129817482790e-09;
const C6: f64 = -1.13596475577881948265e-11;

/// |x| below this (high word < 0x3e46a09e): sincos = (x, 1), done by libm.
const TINY: f64 = from_high(0x3e46a09e);
/// |x| below this (high word ≤ 0x3fe921fb): no reduction.
const PIO4: f64 = from_high(0x3fe921fc);
/// |x| below this (high word ≤ 0x4002d97c): n = ±1.
const PIO3_4: f64 = from_high(0x4002d97d);
/// |x| below this (high word ≤ 0x400f6a7a): n = ±2.
const PIO5_4: f64 = from_high(0x400f6a7b);

/// `k_sin(x, y, iy)` with `iy` per lane (`tail`: iy = 1).
#[inline(always)]
fn k_sin<V: Lane>(x: V, y: V, tail: V::Mask) -> V {
    let z = x * x;
    let w = z * z;
    let r = V::splat(S2) + z * (V::splat(S3) + z * V::splat(S4)) + z * w * (V::splat(S5) + z * V::splat(S6));
    let v = z * x;
    let plain = x + v * (V::splat(S1) + z * r);
    let with_tail = x - ((z * (V::splat(0.5) * y - v * r) - y) - v * V::splat(S1));
    V::select(tail, with_tail, plain)
}

/// `k_cos(x, y)`.
#[inline(always)]
fn k_cos<V: Lane>(x: V, y: V) -> V {
    let z = x * x;
    let w = z * z;
    let r = z * (V::splat(C1) + z * (V::splat(C2) + z * V::splat(C3)))
        + w * w * (V::splat(C4) + z * (V::splat(C5) + z * V::splat(C6)));
    let hz = V::splat(0.5) * z;
    let w = V::splat(1.0) - hz;
    w + (((V::splat(1.0) - w) - hz) + (z * r - x * y))
}

/// Whether |x| has the high word `hi` (`|x|` in [first, next first)).
#[inline(always)]
fn high_word_is<V: Lane>(ax: V, hi: u64) -> V::Mask {
    V::splat(from_high(hi)).le(ax) & ax.lt(V::splat(from_high(hi + 1)))
}

/// `libm::sincos` in every lane: (sin x, cos x).
#[inline(always)]
pub fn sincos<V: Lane>(x: V) -> (V, V) {
    let ax = x.abs();
    let zero = V::splat(0.0);
    let negative = x.lt(zero);
    let direct = ax.lt(V::splat(PIO4));
    let one_quadrant = ax.lt(V::splat(PIO3_4));
    let fast = V::splat(TINY).le(ax) & ax.lt(V::splat(PIO5_4));
    // libm's "medium" reduction: |x| ≈ π/2 or π (high word & 0xfffff == 0x921fb).
    let medium = high_word_is(ax, 0x3ff921fb) | high_word_is(ax, 0x400921fb);
    let vector = fast & !medium;
    // rem_pio2's fast path: n = ±1 or ±2, x ∓ n·PIO2_1 in two parts.
    let (p1, p1t) = (V::splat(PIO2_1), V::splat(PIO2_1T));
    let (p2, p2t) = (V::splat(2.0 * PIO2_1), V::splat(2.0 * PIO2_1T));
    let (m, mt) = (V::select(one_quadrant, p1, p2), V::select(one_quadrant, p1t, p2t));
    let z_pos = x - m;
    let y0_pos = z_pos - mt;
    let y1_pos = (z_pos - y0_pos) - mt;
    let z_neg = x + m;
    let y0_neg = z_neg + mt;
    let y1_neg = (z_neg - y0_neg) + mt;
    let y0 = V::select(direct, x, V::select(negative, y0_neg, y0_pos));
    let y1 = V::select(direct, zero, V::select(negative, y1_neg, y1_pos));
    let s = k_sin(y0, y1, !direct);
    let c = k_cos(y0, y1);
    // n & 3: 0 (direct) → (s, c); 1 → (c, −s); 3 (n = −1) → (−c, s); 2 (n = ±2) → (−s, −c).
    let q1 = !direct & one_quadrant & !negative;
    let q3 = !direct & one_quadrant & negative;
    let sin = V::select(direct, s, V::select(q1, c, V::select(q3, -c, -s)));
    let cos = V::select(direct, c, V::select(q1, -s, V::select(q3, s, -c)));
    let scalar = !V::bits(vector);
    if scalar == 0 {
        return (sin, cos);
    }
    let (xs, mut ss, mut cs) = (x.to_array(), sin.to_array(), cos.to_array());
    for i in 0..L {
        if scalar >> i & 1 == 1 {
            (ss[i], cs[i]) = libm::sincos(xs[i]);
        }
    }
    (V::load(&super::F8(ss)), V::load(&super::F8(cs)))
}
