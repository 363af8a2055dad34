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
    let (ca, ta) = a.as_chunks::<LANES>();
    let (cb, tb) = b.as_chunks::<LANES>();
    let mut acc = [0.0f64; LANES];
    for (x, y) in ca.iter().zip(cb) {
        for k in 0..LANES {
            acc[k] += x[k] * y[k];
        }
    }
    let mut tail = 0.0;
    for (x, y) in ta.iter().zip(tb) {
        tail += x * y;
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

/// Whether every element is finite (neither NaN nor ±∞).
#[inline]
pub fn all_finite(xs: &[f64]) -> bool {
    xs.iter().fold(true, |ok, x| ok & x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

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
