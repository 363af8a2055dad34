//! Walks over a 10×10 RBF grid given by its two factor vectors (φ is never
//! written out, see [`Grid`]): the fixed-order dot products of `lanes::dot`
//! and the learning walk of a move, which updates weight arrays over φ(s)
//! and dots them, as updated, with the features of the next state, the
//! element order of every sum the scalar code's.

use crate::components::NXI;
use crate::model::rbf::{GRID, NF};
use crate::simd::{F8, Lane};

/// How many of `lanes::dot`'s 8 partial sums of each of `dots` dot products
/// a pass keeps live when `accs` values fit ([`Lane::ACCS`]): the largest
/// power of two at most `accs / dots`, at least 1 and at most 8.
const fn sums(accs: usize, dots: usize) -> usize {
    let fit = accs / dots;
    if fit >= 8 {
        8
    } else if fit >= 4 {
        4
    } else if fit >= 2 {
        2
    } else {
        1
    }
}

/// The end of a dot's 8-wide body over NF elements: elements at or past it
/// go into the tail (`lanes::dot`).
const BODY: usize = NF / 8 * 8;

/// The features of a 10×10 RBF grid from its two 1-D Gaussians: element
/// f = i·GRID + j is x_i · y_j, the one multiplication of
/// `Rbf2::features_into`, so every element has its bits. The grid is never
/// written out (a packet's working set stays in the first-level cache); the
/// loops below walk it row by row, so no element index is divided.
#[derive(Clone, Copy)]
pub(super) struct Grid<'a> {
    /// The Gaussians of the first input.
    pub(super) x: &'a [F8; GRID],
    /// The Gaussians of the second input.
    pub(super) y: &'a [F8; GRID],
}

/// Adds a[f] · g[f], in order, for every element f of the grid whose
/// partial sum of `lanes::dot` over a vector whose element `B + f` it is,
/// (B + f) mod 8, is one of `K`..`K + N`, into that sum; an element at or
/// past `E` (the end of the dot's 8-wide body) goes into the tail instead,
/// in the pass with `K` = 0. A pass keeps `N` sums live ([`sums`]):
/// every element is in exactly one pass, so the passes together make the
/// dot's operations, each sum's in its order.
#[inline(always)]
fn grid_pass<V: Lane, const B: usize, const E: usize, const K: usize, const N: usize>(
    acc: &mut [V; 8],
    tail: &mut V,
    a: &[F8],
    g: Grid,
) {
    for i in 0..GRID {
        let x = V::load(&g.x[i]);
        let row = &a[i * GRID..][..GRID];
        // (B + 10 i) mod 8 = (B + 2 i) mod 8, the sum of the row's first element.
        match (B + 2 * i) % 8 {
            0 => row_pass::<V, 0, B, E, K, N>(acc, tail, row, x, g.y, i),
            2 => row_pass::<V, 2, B, E, K, N>(acc, tail, row, x, g.y, i),
            4 => row_pass::<V, 4, B, E, K, N>(acc, tail, row, x, g.y, i),
            _ => row_pass::<V, 6, B, E, K, N>(acc, tail, row, x, g.y, i),
        }
    }
}

/// Row `i` of [`grid_pass`], whose first element goes into partial sum `S`.
#[inline(always)]
fn row_pass<V: Lane, const S: usize, const B: usize, const E: usize, const K: usize, const N: usize>(
    acc: &mut [V; 8],
    tail: &mut V,
    row: &[F8],
    x: V,
    y: &[F8; GRID],
    i: usize,
) {
    for j in 0..GRID {
        let s = (S + j) % 8;
        if B + i * GRID + j < E {
            if (K..K + N).contains(&s) {
                acc[s] = acc[s] + V::load(&row[j]) * (x * V::load(&y[j]));
            }
        } else if K == 0 {
            *tail = *tail + V::load(&row[j]) * (x * V::load(&y[j]));
        }
    }
}

/// The partial sums `K`..`K + N` of `lanes::dot(a, ξ)` (and the tail when
/// `K` = 0) for ξ = φ, or [φ; ψ] when `psi` is given, both by factors.
#[inline(always)]
fn pass<V: Lane, const E: usize, const K: usize, const N: usize>(
    acc: &mut [V; 8],
    tail: &mut V,
    a: &[F8],
    phi: Grid,
    psi: Option<Grid>,
) {
    grid_pass::<V, 0, E, K, N>(acc, tail, &a[..NF], phi);
    if let Some(psi) = psi {
        grid_pass::<V, NF, E, K, N>(acc, tail, &a[NF..NXI], psi);
    }
}

/// `lanes::dot(a, ξ)` in every lane, ξ = φ or [φ; ψ] (`psi` given), in
/// passes of [`sums`] partial sums each; the sums combined pairwise,
/// the tail last, as `lanes::dot` does.
#[inline(always)]
fn dot_of<V: Lane, const E: usize>(a: &[F8], phi: Grid, psi: Option<Grid>) -> V {
    let (mut acc, mut tail) = ([V::splat(0.0); 8], V::splat(0.0));
    match sums(V::ACCS, 1) {
        8 => pass::<V, E, 0, 8>(&mut acc, &mut tail, a, phi, psi),
        4 => {
            pass::<V, E, 0, 4>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 4, 4>(&mut acc, &mut tail, a, phi, psi);
        }
        2 => {
            pass::<V, E, 0, 2>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 2, 2>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 4, 2>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 6, 2>(&mut acc, &mut tail, a, phi, psi);
        }
        _ => {
            pass::<V, E, 0, 1>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 1, 1>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 2, 1>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 3, 1>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 4, 1>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 5, 1>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 6, 1>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 7, 1>(&mut acc, &mut tail, a, phi, psi);
        }
    }
    combine(&acc, tail)
}

/// `lanes::dot`'s end: its 8 partial sums combined pairwise, the tail last.
#[inline(always)]
fn combine<V: Lane>(acc: &[V; 8], tail: V) -> V {
    (((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]))) + tail
}

/// `lanes::dot(a, φ)` in every lane, φ given by its factors: a call of
/// [`dot_on`], so the unrolled passes are one copy in the instruction
/// cache however many dots a move makes (inlined, the path of one `tp`
/// move was ≈ 24 KB of code).
#[inline(always)]
pub(super) fn dot<V: Lane>(a: &[F8], phi: Grid) -> V {
    V::load(&dot_on(V::ISA, a, phi))
}

/// `lanes::dot(a, ξ)` in every lane for ξ = [φ; ψ], both given by factors,
/// a call of [`dot_xi_on`] as [`dot`] is.
#[inline(always)]
pub(super) fn dot_xi<V: Lane>(a: &[F8], phi: Grid, psi: Grid) -> V {
    V::load(&dot_xi_on(V::ISA, a, phi, psi))
}

/// [`dot`]'s passes.
#[inline(always)]
fn dot_phi<V: Lane>(a: &[F8], phi: Grid) -> F8 {
    let mut out = F8::default();
    dot_of::<V, BODY>(a, phi, None).store(&mut out);
    out
}

/// [`dot_xi`]'s passes.
#[inline(always)]
fn dot_phi_psi<V: Lane>(a: &[F8], phi: Grid, psi: Grid) -> F8 {
    let mut out = F8::default();
    dot_of::<V, { NXI / 8 * 8 }>(a, phi, Some(psi)).store(&mut out);
    out
}

crate::simd::lanes_entry! {
    /// `lanes::dot(a, φ)` in every lane on the instruction set `isa`.
    fn dot_on(a: &[F8], phi: Grid) -> F8 = dot_phi;
}

crate::simd::lanes_entry! {
    /// `lanes::dot(a, [φ; ψ])` in every lane on the instruction set `isa`.
    fn dot_xi_on(a: &[F8], phi: Grid, psi: Grid) -> F8 = dot_phi_psi;
}

/// Whether [`learn`] is one walk that makes every dot on the lane type `V`:
/// where the registers hold the partial sums of up to 4 dots in two passes
/// (AVX-512), not with AVX2's and SSE2's 16 registers.
pub(super) const fn walks<V: Lane>() -> bool {
    sums(V::ACCS, 4) >= 4
}

/// The learning walk: each of the `M` weight arrays `w[k]` gains
/// `c[k] · φ(s)[f]` at every element (`lanes::axpy`: one multiplication
/// and one addition, φ(s) by the factors of `g`). Returns for each array a
/// witness of its finiteness (finite only if every weight stored is): when
/// [`walks`], the dot of the updated array with the features of `h`
/// (`lanes::dot`, every partial sum in its element order; h ≥ 0 is finite,
/// so a weight that is not makes the dot not finite either), made in the
/// same walk (every weight loaded and stored once, its dot a multiplication
/// and an addition more); else the sum of the weights stored.
#[inline(always)]
pub(super) fn learn<V: Lane, const M: usize>(
    w: &mut [&mut [F8; NF]; M],
    c: [V; M],
    g: Grid,
    h: Grid,
) -> [V; M] {
    if !walks::<V>() {
        return update(w, c, g);
    }
    let walk = Walk { c, g, h };
    let mut dots = Sums { acc: [[V::splat(0.0); 8]; M], tail: [V::splat(0.0); M] };
    match sums(V::ACCS, M) {
        8 => walk.pass::<0, 8>(w, &mut dots),
        _ => {
            walk.pass::<0, 4>(w, &mut dots);
            walk.pass::<4, 4>(w, &mut dots);
        }
    }
    let mut out = dots.tail;
    for (o, a) in out.iter_mut().zip(&dots.acc) {
        *o = combine(a, *o);
    }
    out
}

/// [`learn`]'s update alone, `w[k] += c[k] · φ(s)`, three arrays a walk
/// over φ(s) (more would spill AVX2's registers); returns the sum of each
/// array's weights stored.
#[inline(always)]
fn update<V: Lane, const M: usize>(w: &mut [&mut [F8; NF]; M], c: [V; M], g: Grid) -> [V; M] {
    let mut sums = [V::splat(0.0); M];
    for first in (0..M).step_by(3) {
        for i in 0..GRID {
            let x = V::load(&g.x[i]);
            for j in 0..GRID {
                let (f, phi) = (i * GRID + j, x * V::load(&g.y[j]));
                for k in first..M.min(first + 3) {
                    let v = V::load(&w[k][f]) + c[k] * phi;
                    v.store(&mut w[k][f]);
                    sums[k] = sums[k] + v;
                }
            }
        }
    }
    sums
}

/// The operands of [`learn`]'s passes.
struct Walk<'a, V: Lane, const M: usize> {
    c: [V; M],
    g: Grid<'a>,
    h: Grid<'a>,
}

/// The dots of [`learn`]'s passes.
struct Sums<V, const M: usize> {
    /// `lanes::dot`'s 8 partial sums of each array's dot.
    acc: [[V; 8]; M],
    /// The tail of each dot.
    tail: [V; M],
}

/// A row of the grid in a pass: its index and its factors of g and h.
#[derive(Clone, Copy)]
struct Row<V> {
    i: usize,
    x: V,
    hx: V,
}

impl<V: Lane, const M: usize> Walk<'_, V, M> {
    /// The elements whose partial sum is one of `K`..`K + N` (and the tail
    /// when `K` = 0), row by row: every element is in exactly one pass.
    #[inline(always)]
    fn pass<const K: usize, const N: usize>(&self, w: &mut [&mut [F8; NF]; M], sums: &mut Sums<V, M>) {
        for i in 0..GRID {
            let r = Row { i, x: V::load(&self.g.x[i]), hx: V::load(&self.h.x[i]) };
            // The sum of row i's first element, (10 i) mod 8 = (2 i) mod 8.
            match (2 * i) % 8 {
                0 => self.row::<0, K, N>(w, sums, r),
                2 => self.row::<2, K, N>(w, sums, r),
                4 => self.row::<4, K, N>(w, sums, r),
                _ => self.row::<6, K, N>(w, sums, r),
            }
        }
    }

    /// Row `r` of [`Walk::pass`], whose first element goes into sum `S`:
    /// its elements one by one, each with its partial sum a constant (a
    /// loop here is not unrolled, and its sums would live in memory).
    #[inline(always)]
    fn row<const S: usize, const K: usize, const N: usize>(
        &self,
        w: &mut [&mut [F8; NF]; M],
        sums: &mut Sums<V, M>,
        r: Row<V>,
    ) {
        macro_rules! elements {
            ($($j:literal)*) => { $(self.element::<S, K, N, $j>(w, sums, r);)* };
        }
        elements!(0 1 2 3 4 5 6 7 8 9);
    }

    /// Element `J` of row `r` (of [`Walk::row`]), if it is in this pass.
    // Indexed: the same loop as a chain of zipped iterators measured 0.95× (`sp`).
    #[allow(clippy::needless_range_loop)]
    #[inline(always)]
    fn element<const S: usize, const K: usize, const N: usize, const J: usize>(
        &self,
        w: &mut [&mut [F8; NF]; M],
        sums: &mut Sums<V, M>,
        r: Row<V>,
    ) {
        let (s, f) = ((S + J) % 8, r.i * GRID + J);
        // Only the last row reaches the tail.
        let body = f < BODY;
        if !(body && (K..K + N).contains(&s) || !body && K == 0) {
            return;
        }
        let g = r.x * V::load(&self.g.y[J]);
        let h = r.hx * V::load(&self.h.y[J]);
        for k in 0..M {
            let v = V::load(&w[k][f]) + self.c[k] * g;
            v.store(&mut w[k][f]);
            if body {
                sums.acc[k][s] = sums.acc[k][s] + v * h;
            } else {
                sums.tail[k] = sums.tail[k] + v * h;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::lanes;
    use crate::model::random::uniform_in;
    use crate::simd::{Isa, L};
    use rand_xoshiro::Xoshiro256PlusPlus;
    use rand_xoshiro::rand_core::SeedableRng;

    /// [`learn`] of four arrays, on the lane type of an instruction set.
    #[inline(always)]
    fn learn4<V: Lane>(w: &mut [[F8; NF]; 4], c: &[F8; 4], f: &[[F8; GRID]; 4]) -> [F8; 4] {
        let [a, b, x, y] = w;
        let (g, h) = (Grid { x: &f[0], y: &f[1] }, Grid { x: &f[2], y: &f[3] });
        let out = learn::<V, 4>(&mut [a, b, x, y], c.map(|c| V::load(&c)), g, h);
        out.map(|v| {
            let mut o = F8::default();
            v.store(&mut o);
            o
        })
    }

    crate::simd::lanes_entry! {
        /// [`learn4`] on the instruction set `isa`.
        fn learn4_on(w: &mut [[F8; NF]; 4], c: &[F8; 4], f: &[[F8; GRID]; 4]) -> [F8; 4] = learn4;
    }

    /// Every lane of the walk gives the bits of `lanes::axpy` and then
    /// `lanes::dot` of its arrays with φ made by `Rbf2::features_into`'s
    /// multiplication where it makes the dots, and a witness of each
    /// array's finiteness (not finite exactly when one of its weights is
    /// not), on every instruction set this CPU has.
    #[test]
    fn the_walk_is_axpy_then_dot_in_every_lane() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(35);
        let mut draw = |lo: f64, hi: f64| F8(std::array::from_fn(|_| uniform_in(&mut rng, lo, hi)));
        for round in 0..6 {
            let w0: [[F8; NF]; 4] = std::array::from_fn(|_| std::array::from_fn(|_| draw(-3.0, 3.0)));
            let c: [F8; 4] = std::array::from_fn(|_| draw(-1.0, 1.0));
            let f: [[F8; GRID]; 4] = std::array::from_fn(|_| std::array::from_fn(|_| draw(0.0, 1.0)));
            let features = |x: &[F8; GRID], y: &[F8; GRID], i: usize| -> [f64; NF] {
                std::array::from_fn(|e| x[e / GRID].0[i] * y[e % GRID].0[i])
            };
            let mut bad = w0;
            bad[3][round * 13 % NF].0[round] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][round % 3];
            for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
                for start in [w0, bad] {
                    let mut w = start;
                    let out = learn4_on(isa, &mut w, &c, &f);
                    for i in 0..L {
                        let (phi, psi) = (features(&f[0], &f[1], i), features(&f[2], &f[3], i));
                        for k in 0..4 {
                            let mut want: [f64; NF] = std::array::from_fn(|e| start[k][e].0[i]);
                            lanes::axpy(&mut want, c[k].0[i], &phi);
                            let got: [f64; NF] = std::array::from_fn(|e| w[k][e].0[i]);
                            assert_eq!(
                                got.map(f64::to_bits),
                                want.map(f64::to_bits),
                                "{isa:?} array {k} lane {i}"
                            );
                            let finite = want.iter().all(|x| x.is_finite());
                            assert_eq!(out[k].0[i].is_finite(), finite, "{isa:?} witness {k} lane {i}");
                            if walks_on(isa) {
                                let dot = lanes::dot(&want, &psi);
                                assert_eq!(out[k].0[i].to_bits(), dot.to_bits(), "{isa:?} dot {k} lane {i}");
                            }
                        }
                    }
                }
            }
        }
    }

    /// [`walks`] for the lane type of `isa`.
    fn walks_on(isa: Isa) -> bool {
        match isa.usable() {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => walks::<crate::simd::Avx512>(),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => walks::<crate::simd::Avx2>(),
            #[cfg(target_arch = "x86_64")]
            _ => walks::<crate::simd::Sse2>(),
            #[cfg(not(target_arch = "x86_64"))]
            _ => walks::<crate::simd::Portable>(),
        }
    }
}
