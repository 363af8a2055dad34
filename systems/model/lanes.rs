//! Fixed-order vector arithmetic.
//!
//! Every sum in the model has one order, written here once (docs/model.md §7): a dot
//! product accumulates into [`LANES`] partial sums, element `i` into lane
//! `i % LANES`, then combines the lanes pairwise in a fixed tree and adds the
//! tail last. The per-lane loop is elementwise, so the compiler may vectorise
//! it at any SIMD width without changing a bit.

/// Number of partial sums a dot product keeps.
pub const LANES: usize = 8;

/// Dot product of two equally long arrays in the fixed order described in the
/// module documentation.
#[inline]
pub fn dot<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
    dot_by(|f| a[f], b)
}

/// [`dot`] of the array whose element `f` is `a(f)` with `b`: the same
/// operations in the same order, for an array read where it lies (one lane
/// of a packet, `lockstep::packet`) instead of copied out first.
#[inline(always)]
pub fn dot_by<const N: usize>(a: impl Fn(usize) -> f64, b: &[f64; N]) -> f64 {
    let (cb, tb) = b.as_chunks::<LANES>();
    let mut acc = [0.0f64; LANES];
    for (c, y) in cb.iter().enumerate() {
        for k in 0..LANES {
            acc[k] += a(c * LANES + k) * y[k];
        }
    }
    let mut tail = 0.0;
    for (t, y) in tb.iter().enumerate() {
        tail += a(cb.len() * LANES + t) * y;
    }
    (((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]))) + tail
}

/// `y += c * x`, elementwise (one multiplication and one addition each, never fused).
#[inline]
pub fn axpy<const N: usize>(y: &mut [f64; N], c: f64, x: &[f64; N]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += c * xi;
    }
}

/// Whether every element is finite (neither NaN nor ±∞): x · 0 is ±0 for a
/// finite x and NaN otherwise, and a NaN stays in a sum (four independent
/// sums, one multiplication and one addition an element).
#[inline]
pub fn all_finite(xs: &[f64]) -> bool {
    let mut acc = [0.0; 4];
    let (body, tail) = xs.as_chunks::<4>();
    for c in body {
        for k in 0..4 {
            acc[k] += c[k] * 0.0;
        }
    }
    for x in tail {
        acc[0] += x * 0.0;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) == 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_finite_finds_a_nan_or_infinity_anywhere() {
        let mut xs = [1.5, -0.0, f64::MAX, -f64::MAX, f64::MIN_POSITIVE / 4.0, 0.0, -3.0];
        assert!(all_finite(&xs) && all_finite(&[]));
        for i in 0..xs.len() {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let keep = xs[i];
                xs[i] = bad;
                assert!(!all_finite(&xs), "{bad} at {i}");
                xs[i] = keep;
            }
        }
    }

    #[test]
    fn dot_sums_lanes_in_the_documented_order() {
        // 10 elements: lanes 0..8 hold one product each, the tail holds two.
        let a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0];
        let b = [1.0; 10];
        assert_eq!(dot(&a, &b), 55.0);
        // An order-sensitive case: 1e16 + 1 - 1e16 differs with the grouping.
        let mut x = [0.0; 9];
        x[0] = 1e16;
        x[1] = 1.0;
        x[2] = -1e16;
        x[8] = 1.0;
        let ones = [1.0; 9];
        // ((1e16 + 1) + (-1e16 + 0)) + ... + tail 1 = (1e16 - 1e16) + 1 = 1 exactly,
        // because 1e16 + 1 rounds to 1e16 in lane pair (0, 1).
        assert_eq!(dot(&x, &ones), 1.0);
    }

    #[test]
    fn axpy_is_elementwise() {
        let mut y = [1.0, 2.0, 3.0];
        axpy(&mut y, 0.5, &[2.0, 4.0, 6.0]);
        assert_eq!(y, [2.0, 4.0, 6.0]);
    }
}
