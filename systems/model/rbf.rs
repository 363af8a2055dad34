//! Gaussian radial basis features (docs/model.md §2).
//!
//! A 10×10 grid of unnormalised Gaussians over two inputs, computed separably:
//! ten Gaussians per input, then an outer product,
//! φ[i·10 + j] = g_i(x) · g_j(y), g_i(x) = exp(−(x−c_i)²/(2σ²)).
//!
//! The ten Gaussians of one input come from two `libm::exp` calls instead
//! of ten, by the exact identity for evenly spaced centres (spacing h): with
//! k the centre nearest to x and d = x − c_k,
//! g_{k±m} = g_k · r^{±m} · exp(−m²h²/(2σ²)), r = exp(d h/σ²),
//! the last factor a per-grid constant and r⁻¹ one IEEE division. Every operation is an IEEE
//! multiplication in a fixed order, so the result is as portable as libm's;
//! it agrees with ten direct exponentials to a few ulps (tested below).

use crate::simd::{F8, Lane, exp};

/// Centres per input dimension.
pub const GRID: usize = 10;
/// Features of one 2-D grid.
pub const NF: usize = GRID * GRID;

/// Ten Gaussians over one input, with evenly spaced centres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rbf1 {
    centres: [f64; GRID],
    /// First centre.
    lo: f64,
    /// Centre spacing h.
    step: f64,
    /// 1 / (2σ²).
    inv_two_var: f64,
    /// h / σ².
    ratio_rate: f64,
    /// exp(−m²h²/(2σ²)) for m = 0..GRID.
    falloff: [f64; GRID],
}

impl Rbf1 {
    /// Centres `lo, lo + (hi−lo)/9, …, hi` and width `sigma` (same units).
    pub fn new(lo: f64, hi: f64, sigma: f64) -> Self {
        let step = (hi - lo) / (GRID - 1) as f64;
        let centres = core::array::from_fn(|i| lo + step * i as f64);
        let inv_two_var = 1.0 / (2.0 * sigma * sigma);
        let falloff = core::array::from_fn(|m| {
            let mh = m as f64 * step;
            libm::exp(-(mh * mh) * inv_two_var)
        });
        Self { centres, lo, step, inv_two_var, ratio_rate: step / (sigma * sigma), falloff }
    }

    /// The ten activations g_i(x) = exp(−(x−c_i)²/(2σ²)), by the recurrence
    /// from the nearest centre described in the module documentation.
    #[inline]
    pub fn eval(&self, x: f64) -> [f64; GRID] {
        // Nearest centre: ⌊y + ½⌋ for y ≥ 0 (a truncating cast), clamped to the grid.
        let y = ((x - self.lo) / self.step).clamp(0.0, (GRID - 1) as f64);
        let k = (y + 0.5) as usize;
        let k = k.min(GRID - 1);
        let d = x - self.centres[k];
        let gk = libm::exp(-(d * d) * self.inv_two_var);
        let up = libm::exp(d * self.ratio_rate);
        let down = 1.0 / up;
        let mut g = [0.0; GRID];
        g[k] = gk;
        let mut acc = gk;
        for m in 1..GRID - k {
            acc *= up;
            g[k + m] = acc * self.falloff[m];
        }
        let mut acc = gk;
        for m in 1..=k {
            acc *= down;
            g[k - m] = acc * self.falloff[m];
        }
        g
    }
}

impl Rbf1 {
    /// [`Rbf1::eval`] in every lane, into `out`: the same IEEE operations
    /// per lane. The nearest centre k differs per lane, so both recurrences
    /// run the whole grid from g_k, into a window w[9 + t] = g_{k+t},
    /// t = −9..9; output i is w[9 + i − k], the window shifted down by k in
    /// each lane: one stage of selects per bit of k (8, 4, 2, 1), 45 selects
    /// (picking each output by a select per candidate k took 90). Selects
    /// only move bits, so this is exact.
    #[inline(always)]
    pub(crate) fn eval_lanes_into<V: Lane>(&self, x: V, out: &mut [F8; GRID]) {
        let top = V::splat((GRID - 1) as f64);
        let y = ((x - V::splat(self.lo)) / V::splat(self.step)).clamp(V::splat(0.0), top);
        // y ≤ 9, so ⌊y + ½⌋ ≤ 9: the scalar code's `min` never binds.
        let k = (y + V::splat(0.5)).trunc_small();
        // centres[k] = lo + step · k, computed as `new` computes it.
        let d = x - (V::splat(self.lo) + V::splat(self.step) * k);
        let gk = exp(-(d * d) * V::splat(self.inv_two_var));
        let up = exp(d * V::splat(self.ratio_rate));
        let down = V::splat(1.0) / up;
        let mut w = [gk; 2 * GRID - 1];
        let (mut acc_up, mut acc_down) = (gk, gk);
        for m in 1..GRID {
            acc_up = acc_up * up;
            w[GRID - 1 + m] = acc_up * V::splat(self.falloff[m]);
            acc_down = acc_down * down;
            w[GRID - 1 - m] = acc_down * V::splat(self.falloff[m]);
        }
        // Stage s moves w[j − s] to w[j] in the lanes whose k has bit s, for
        // the j read later: 10 − s..18, the outputs' 9..18 less the shifts
        // still to come (at most s − 1). A lane with bit s set reads j ≥ s
        // only: no k ≤ 9 reads before the window. A NaN input's k has no bit
        // set (`le` is false), so it reads as centre 0, as the scalar code's
        // truncating cast of NaN does.
        let mut rest = k;
        for s in [8, 4, 2, 1] {
            let bit = V::splat(s as f64).le(rest);
            rest = V::select(bit, rest - V::splat(s as f64), rest);
            for j in (s.max(GRID - s)..2 * GRID - 1).rev() {
                w[j] = V::select(bit, w[j - s], w[j]);
            }
        }
        for (i, o) in out.iter_mut().enumerate() {
            w[GRID - 1 + i].store(o);
        }
    }
}

/// A 10×10 grid of Gaussians over two inputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rbf2 {
    /// The Gaussians of the first input (row index i).
    pub first: Rbf1,
    /// The Gaussians of the second input (column index j).
    pub second: Rbf1,
}

impl Rbf2 {
    /// The same centres and width on both inputs.
    pub fn square(lo: f64, hi: f64, sigma: f64) -> Self {
        let r = Rbf1::new(lo, hi, sigma);
        Self { first: r, second: r }
    }

    /// Writes the 100 features of (x, y) into `out`.
    #[inline]
    pub fn features_into(&self, x: f64, y: f64, out: &mut [f64; NF]) {
        let a = self.first.eval(x);
        let b = self.second.eval(y);
        for (row, ai) in out.as_chunks_mut::<GRID>().0.iter_mut().zip(a) {
            for (o, bj) in row.iter_mut().zip(b) {
                *o = ai * bj;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simd::{Isa, L};

    #[inline(always)]
    fn eval_f8<V: Lane>(r: &Rbf1, x: &F8) -> [F8; GRID] {
        let mut out = [F8::default(); GRID];
        r.eval_lanes_into(V::load(x), &mut out);
        out
    }

    crate::simd::lanes_entry! {
        /// `Rbf1::eval_lanes_into` on `isa`.
        fn eval_on(r: &Rbf1, x: &F8) -> [F8; GRID] = eval_f8;
    }

    /// Every lane of the lane form is the scalar `eval`'s bits (a NaN
    /// input: NaN outputs), under every instruction set, for inputs at and
    /// between every centre, beyond both ends, infinite and NaN: each lane
    /// of a call its own nearest centre.
    #[test]
    fn the_lane_form_is_the_scalar_one_in_every_lane() {
        let r = Rbf1::new(0.0, 180.0, 7.0);
        let mut xs: Vec<f64> = (-40..=440).map(|s| s as f64 * 0.5 - 5.0).collect();
        xs.extend(r.centres);
        xs.extend([f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1e300, 1e300, 89.99999999999999]);
        for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
            for (c, chunk) in xs.chunks(L).enumerate() {
                // Lanes in a different order each call.
                let x = F8(core::array::from_fn(|l| chunk[(l * 3 + c) % chunk.len()]));
                let lanes = eval_on(isa, &r, &x);
                for l in 0..L {
                    let scalar = r.eval(x.0[l]);
                    for i in 0..GRID {
                        let (a, b) = (lanes[i].0[l], scalar[i]);
                        assert!(
                            a.to_bits() == b.to_bits() || a.is_nan() && b.is_nan(),
                            "{isa:?} x = {} g{i}: {a} vs {b}",
                            x.0[l]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn centres_span_the_range() {
        let r = Rbf1::new(0.0, 180.0, 7.0);
        assert_eq!(r.centres[0], 0.0);
        assert_eq!(r.centres[1], 20.0);
        assert_eq!(r.centres[9], 180.0);
        let m = Rbf1::new(-25.0, 25.0, 25.0 / 9.0);
        assert!((m.centres[1] - (-25.0 + 50.0 / 9.0)).abs() < 1e-12);
    }

    #[test]
    fn the_recurrence_agrees_with_direct_exponentials() {
        for (lo, hi, sigma) in
            [(0.0, 180.0, 7.0), (0.0, 180.0, 5.0), (0.0, 180.0, 10.0), (-25.0, 25.0, 25.0 / 9.0)]
        {
            let r = Rbf1::new(lo, hi, sigma);
            for s in 0..=2000 {
                let x = lo + (hi - lo) * s as f64 / 2000.0;
                let g = r.eval(x);
                for (i, gi) in g.iter().enumerate() {
                    let d = x - r.centres[i];
                    let direct = libm::exp(-(d * d) / (2.0 * sigma * sigma));
                    let rel = ((gi - direct) / direct).abs();
                    assert!(rel < 1e-12, "x = {x}, centre {i}: {gi} vs {direct} (rel {rel:e})");
                }
            }
        }
    }

    #[test]
    fn features_match_hand_computed_values() {
        let r = Rbf2::square(0.0, 180.0, 7.0);
        let mut phi = [0.0; NF];
        r.features_into(90.0, 90.0, &mut phi);
        // Nearest centres to 90° are 80° and 100°: exp(−100/98) each.
        let e = libm::exp(-100.0 / 98.0);
        assert!((phi[4 * GRID + 4] - e * e).abs() < 1e-15);
        assert!((phi[4 * GRID + 5] - e * e).abs() < 1e-15);
        // A posture on a centre gives 1 there.
        r.features_into(20.0, 160.0, &mut phi);
        assert_eq!(phi[GRID + 8], 1.0);
        let e20 = libm::exp(-400.0 / 98.0);
        assert!((phi[GRID + 9] - e20).abs() < 1e-15);
        assert!((phi[2 * GRID + 7] - e20 * e20).abs() < 1e-15);
    }
}
