//! Lane-wise `exp`, bit-identical to `libm::exp` of libm 0.2.16 (FreeBSD's
//! `e_exp.c`) in every lane.
//!
//! libm branches on the high 32 bits of |x|; each of its thresholds is
//! compared here as |x| against the first double with that high word, so the
//! lanes take libm's branches exactly. Its three reductions (k from
//! `INVLN2·x ± ½` truncated, k = ±1, k = 0) are one formula with a per-lane
//! k (k = 0 gives hi = x, lo = 0, as libm's own branch), and `scalbn(y, k)`
//! is one multiplication by 2^k for the |k| ≤ 1022 these lanes reach, as in
//! libm. Lanes with |x| ≤ 2⁻²⁸ give 1 + x. Lanes with |x| ≥ 708.39 or NaN
//! (overflow, underflow, subnormal results) are rare in the model and are
//! recomputed with `libm::exp` itself.

// The constants are libm's, digit for digit as in its source (the same doubles).
#![allow(clippy::excessive_precision, clippy::approx_constant)]

use super::{L, Lane, from_high};

const LN2HI: f64 = 6.93147180369123816490e-01;
const LN2LO: f64 = 1.90821492927058770002e-10;
const INVLN2: f64 = 1.44269504088896338700e+00;
const P1: f64 = 1.66666666666666019037e-01;
const P2: f64 = -2.77777777770155933842e-03;
const P3: f64 = 6.61375632143793436117e-05;
const P4: f64 = -1.65339022054652515390e-06;
const P5: f64 = 4.13813679705723846039e-08;

/// |x| ≥ this (high word ≥ 0x4086232b): special cases, done by libm.
const SPECIAL: f64 = from_high(0x4086232b);
/// |x| ≥ this (high word > 0x3fd62e42): |x| > ½ ln 2, k ≠ 0.
const HALF_LN2: f64 = from_high(0x3fd62e43);
/// |x| ≥ this (high word ≥ 0x3ff0a2b2): |x| ≥ 1.5 ln 2, k from the product.
const THREE_HALVES_LN2: f64 = from_high(0x3ff0a2b2);
/// |x| ≥ this (high word > 0x3e300000): |x| > 2⁻²⁸, the polynomial.
const TINY: f64 = from_high(0x3e300001);
/// 1.5 · 2⁵² + 1023: an integer-valued k added to it leaves k + 1023 in the
/// low mantissa bits.
const BIAS_MAGIC: f64 = 6755399441055744.0 + 1023.0;

/// `libm::exp` in every lane.
#[inline(always)]
pub fn exp<V: Lane>(x: V) -> V {
    let ax = x.abs();
    let special = !ax.lt(V::splat(SPECIAL));
    let negative = x.lt(V::splat(0.0));
    let big = V::splat(THREE_HALVES_LN2).le(ax);
    let reduced = V::splat(HALF_LN2).le(ax);
    let half = V::select(negative, V::splat(-0.5), V::splat(0.5));
    let from_product = (V::splat(INVLN2) * x + half).trunc_small();
    let one = V::select(negative, V::splat(-1.0), V::splat(1.0));
    let k = V::select(big, from_product, V::select(reduced, one, V::splat(0.0)));
    let hi = x - k * V::splat(LN2HI);
    let lo = k * V::splat(LN2LO);
    let r = hi - lo;
    let xx = r * r;
    let p =
        V::splat(P1) + xx * (V::splat(P2) + xx * (V::splat(P3) + xx * (V::splat(P4) + xx * V::splat(P5))));
    let c = r - xx * p;
    let y = V::splat(1.0) + (r * c / (V::splat(2.0) - c) - lo + hi);
    let scale = (k + V::splat(BIAS_MAGIC)).shl52();
    let y = y * scale;
    let y = V::select(V::splat(TINY).le(ax), y, V::splat(1.0) + x);
    let special = V::bits(special);
    if special == 0 {
        return y;
    }
    let (xs, mut ys) = (x.to_array(), y.to_array());
    for i in 0..L {
        if special >> i & 1 == 1 {
            ys[i] = libm::exp(xs[i]);
        }
    }
    V::load(&super::F8(ys))
}
