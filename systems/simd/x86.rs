//! The x86-64 lane types: AVX-512 (one register of 8 lanes), AVX2 (two of 4)
//! and SSE2 (four of 2), over `std::arch` intrinsics.
//!
//! Their operations are `#[inline(always)]` and only ever run inside a
//! function compiled with the instruction set's target features, entered
//! after run-time detection (`lanes_entry!` in the parent module); that is
//! the safety argument of every `unsafe` block here. The module is private
//! to the crate so nothing else can construct these types.

//!
//! No closure appears in these operations (no `array::from_fn`, `map` or
//! `fold`): a closure is a function of its own, compiled without the
//! caller's target features, so LLVM cannot inline an intrinsic into it and
//! every lane operation would become a call. `each!` spells the registers
//! out instead.

use super::{F8, Isa, Lane};
use core::arch::x86_64::*;
use core::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// `[e(0), e(1), …]`: the expression `$e` once per register index, with
/// `$r` bound to the index (a literal, so no closure).
macro_rules! each {
    ([$($i:literal),*], $r:ident => $e:expr) => {
        [$({
            let $r: usize = $i;
            $e
        }),*]
    };
}

/// Implements an arithmetic operator lane-wise over the registers of a type.
macro_rules! binop {
    ($ty:ident, $regs:tt, $trait:ident, $method:ident, $intr:ident) => {
        impl $trait for $ty {
            type Output = Self;
            #[inline(always)]
            fn $method(self, o: Self) -> Self {
                // SAFETY: see the module documentation.
                $ty(each!($regs, i => unsafe { $intr(self.0[i], o.0[i]) }))
            }
        }
    };
}

/// Implements the mask operators over the registers of a mask type.
macro_rules! maskops {
    ($ty:ident, $regs:tt, $and:ident, $or:ident, $xor:ident, $ones:expr) => {
        impl BitAnd for $ty {
            type Output = Self;
            #[inline(always)]
            fn bitand(self, o: Self) -> Self {
                // SAFETY: see the module documentation.
                $ty(each!($regs, i => unsafe { $and(self.0[i], o.0[i]) }))
            }
        }
        impl BitOr for $ty {
            type Output = Self;
            #[inline(always)]
            fn bitor(self, o: Self) -> Self {
                // SAFETY: see the module documentation.
                $ty(each!($regs, i => unsafe { $or(self.0[i], o.0[i]) }))
            }
        }
        impl Not for $ty {
            type Output = Self;
            #[inline(always)]
            fn not(self) -> Self {
                // SAFETY: see the module documentation.
                $ty(each!($regs, i => unsafe { $xor(self.0[i], $ones) }))
            }
        }
    };
}

// ---------------------------------------------------------------- AVX-512

/// Eight lanes in one 512-bit register.
#[derive(Clone, Copy, Debug)]
pub struct Avx512([__m512d; 1]);

binop!(Avx512, [0], Add, add, _mm512_add_pd);
binop!(Avx512, [0], Sub, sub, _mm512_sub_pd);
binop!(Avx512, [0], Mul, mul, _mm512_mul_pd);
binop!(Avx512, [0], Div, div, _mm512_div_pd);

impl Neg for Avx512 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        // SAFETY: see the module documentation.
        unsafe {
            let sign = _mm512_set1_epi64(i64::MIN);
            Avx512([_mm512_castsi512_pd(_mm512_xor_si512(_mm512_castpd_si512(self.0[0]), sign))])
        }
    }
}

impl Lane for Avx512 {
    type Mask = u8;
    // 16 of 32 zmm registers.
    const ACCS: usize = 16;
    const ISA: Isa = Isa::Avx512;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        // SAFETY: see the module documentation.
        Avx512([unsafe { _mm512_set1_pd(x) }])
    }
    #[inline(always)]
    fn load(x: &F8) -> Self {
        // SAFETY: `F8` is 64 f64-aligned bytes; see the module documentation.
        Avx512([unsafe { _mm512_load_pd(x.0.as_ptr()) }])
    }
    #[inline(always)]
    fn store(self, to: &mut F8) {
        // SAFETY: `F8` is 64 f64-aligned bytes; see the module documentation.
        unsafe { _mm512_store_pd(to.0.as_mut_ptr(), self.0[0]) }
    }
    #[inline(always)]
    fn lt(self, o: Self) -> u8 {
        // SAFETY: see the module documentation.
        unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0[0], o.0[0]) }
    }
    #[inline(always)]
    fn le(self, o: Self) -> u8 {
        // SAFETY: see the module documentation.
        unsafe { _mm512_cmp_pd_mask::<_CMP_LE_OQ>(self.0[0], o.0[0]) }
    }
    #[inline(always)]
    fn eq(self, o: Self) -> u8 {
        // SAFETY: see the module documentation.
        unsafe { _mm512_cmp_pd_mask::<_CMP_EQ_OQ>(self.0[0], o.0[0]) }
    }
    #[inline(always)]
    fn select(m: u8, a: Self, b: Self) -> Self {
        // SAFETY: see the module documentation.
        Avx512([unsafe { _mm512_mask_blend_pd(m, b.0[0], a.0[0]) }])
    }
    #[inline(always)]
    fn abs(self) -> Self {
        // SAFETY: see the module documentation.
        Avx512([unsafe { _mm512_abs_pd(self.0[0]) }])
    }
    #[inline(always)]
    fn trunc_small(self) -> Self {
        // SAFETY: see the module documentation.
        Avx512([unsafe { _mm512_cvtepi32_pd(_mm512_cvttpd_epi32(self.0[0])) }])
    }
    #[inline(always)]
    fn shl52(self) -> Self {
        // SAFETY: see the module documentation.
        Avx512([unsafe { _mm512_castsi512_pd(_mm512_slli_epi64::<52>(_mm512_castpd_si512(self.0[0]))) }])
    }
    #[inline(always)]
    fn bits(m: u8) -> u8 {
        m
    }
    #[inline(always)]
    fn mask(bits: u8) -> u8 {
        bits
    }
}

// ---------------------------------------------------------------- AVX2

/// `x` itself, through an empty `asm!` the optimiser must treat as an
/// unknown pure function of `x` (no instruction is emitted).
///
/// # Safety
/// The CPU must have AVX (every caller runs under AVX2).
#[target_feature(enable = "avx")]
#[inline]
unsafe fn opaque(mut x: __m256d) -> __m256d {
    // SAFETY: the template is empty; it reads and writes only `x`'s register.
    unsafe {
        core::arch::asm!("/* {0} */", inout(ymm_reg) x, options(pure, nomem, nostack, preserves_flags))
    };
    x
}

/// Eight lanes in two 256-bit registers.
#[derive(Clone, Copy, Debug)]
pub struct Avx2([__m256d; 2]);

/// A lane mask of [`Avx2`]: all-ones or all-zeros lanes.
#[derive(Clone, Copy, Debug)]
pub struct Mask256([__m256d; 2]);

binop!(Avx2, [0, 1], Add, add, _mm256_add_pd);
binop!(Avx2, [0, 1], Sub, sub, _mm256_sub_pd);
binop!(Avx2, [0, 1], Mul, mul, _mm256_mul_pd);
binop!(Avx2, [0, 1], Div, div, _mm256_div_pd);
maskops!(
    Mask256,
    [0, 1],
    _mm256_and_pd,
    _mm256_or_pd,
    _mm256_xor_pd,
    _mm256_castsi256_pd(_mm256_set1_epi64x(-1))
);

impl Neg for Avx2 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        // SAFETY: see the module documentation.
        Avx2(each!([0, 1], i => unsafe { _mm256_xor_pd(self.0[i], _mm256_set1_pd(-0.0)) }))
    }
}

impl Lane for Avx2 {
    type Mask = Mask256;
    // 4 × 2 of 16 ymm registers.
    const ACCS: usize = 4;
    const ISA: Isa = Isa::Avx2;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        // SAFETY: see the module documentation.
        Avx2([unsafe { _mm256_set1_pd(x) }; 2])
    }
    #[inline(always)]
    fn load(x: &F8) -> Self {
        let p = x.0.as_ptr();
        // SAFETY: `F8` is 64 f64-aligned bytes; see the module documentation.
        unsafe { Avx2([_mm256_load_pd(p), _mm256_load_pd(p.add(4))]) }
    }
    #[inline(always)]
    fn store(self, to: &mut F8) {
        let p = to.0.as_mut_ptr();
        // SAFETY: `F8` is 64 f64-aligned bytes; see the module documentation.
        unsafe {
            _mm256_store_pd(p, self.0[0]);
            _mm256_store_pd(p.add(4), self.0[1]);
        }
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Mask256 {
        // SAFETY: see the module documentation.
        Mask256(each!([0, 1], i => unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(self.0[i], o.0[i]) }))
    }
    #[inline(always)]
    fn le(self, o: Self) -> Mask256 {
        // SAFETY: see the module documentation.
        Mask256(each!([0, 1], i => unsafe { _mm256_cmp_pd::<_CMP_LE_OQ>(self.0[i], o.0[i]) }))
    }
    #[inline(always)]
    fn eq(self, o: Self) -> Mask256 {
        // SAFETY: see the module documentation.
        Mask256(each!([0, 1], i => unsafe { _mm256_cmp_pd::<_CMP_EQ_OQ>(self.0[i], o.0[i]) }))
    }
    #[inline(always)]
    fn select(m: Mask256, a: Self, b: Self) -> Self {
        // SAFETY: see the module documentation.
        Avx2(each!([0, 1], i => unsafe { _mm256_blendv_pd(b.0[i], a.0[i], m.0[i]) }))
    }
    #[inline(always)]
    fn blend_store(m: Mask256, a: Self, to: &mut F8) {
        // LLVM folds load–blend–store of one address into `vmaskmovpd`, a
        // microcoded store on AMD Zen 1–3; an empty `asm!` it cannot see
        // through keeps the blend, and the store is a plain full one.
        let v = Self::select(m, a, Self::load(to));
        // SAFETY: see the module documentation (AVX is enabled wherever
        // this runs, so `opaque` inlines into its caller).
        Avx2(each!([0, 1], i => unsafe { opaque(v.0[i]) })).store(to);
    }
    #[inline(always)]
    fn abs(self) -> Self {
        // SAFETY: see the module documentation.
        Avx2(each!([0, 1], i => unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0[i]) }))
    }
    #[inline(always)]
    fn trunc_small(self) -> Self {
        // SAFETY: see the module documentation.
        Avx2(each!([0, 1], i => unsafe { _mm256_cvtepi32_pd(_mm256_cvttpd_epi32(self.0[i])) }))
    }
    #[inline(always)]
    fn shl52(self) -> Self {
        // SAFETY: see the module documentation.
        Avx2(each!([0, 1], i => unsafe {
            _mm256_castsi256_pd(_mm256_slli_epi64::<52>(_mm256_castpd_si256(self.0[i])))
        }))
    }
    #[inline(always)]
    fn bits(m: Mask256) -> u8 {
        // SAFETY: see the module documentation.
        unsafe { (_mm256_movemask_pd(m.0[0]) | (_mm256_movemask_pd(m.0[1]) << 4)) as u8 }
    }
    #[inline(always)]
    fn mask(bits: u8) -> Mask256 {
        // SAFETY: see the module documentation.
        unsafe {
            let b = _mm256_set1_epi64x(i64::from(bits));
            let sel = [_mm256_set_epi64x(8, 4, 2, 1), _mm256_set_epi64x(128, 64, 32, 16)];
            Mask256(
                each!([0, 1], i => _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(b, sel[i]), sel[i]))),
            )
        }
    }
}

// ---------------------------------------------------------------- SSE2

/// Eight lanes in four 128-bit registers.
#[derive(Clone, Copy, Debug)]
pub struct Sse2([__m128d; 4]);

/// A lane mask of [`Sse2`]: all-ones or all-zeros lanes.
#[derive(Clone, Copy, Debug)]
pub struct Mask128([__m128d; 4]);

binop!(Sse2, [0, 1, 2, 3], Add, add, _mm_add_pd);
binop!(Sse2, [0, 1, 2, 3], Sub, sub, _mm_sub_pd);
binop!(Sse2, [0, 1, 2, 3], Mul, mul, _mm_mul_pd);
binop!(Sse2, [0, 1, 2, 3], Div, div, _mm_div_pd);
maskops!(Mask128, [0, 1, 2, 3], _mm_and_pd, _mm_or_pd, _mm_xor_pd, _mm_castsi128_pd(_mm_set1_epi64x(-1)));

impl Neg for Sse2 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        // SAFETY: SSE2 is the x86-64 baseline.
        Sse2(each!([0, 1, 2, 3], i => unsafe { _mm_xor_pd(self.0[i], _mm_set1_pd(-0.0)) }))
    }
}

impl Lane for Sse2 {
    type Mask = Mask128;
    // 2 × 4 of 16 xmm registers.
    const ACCS: usize = 2;
    const ISA: Isa = Isa::Sse2;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        // SAFETY: SSE2 is the x86-64 baseline.
        Sse2([unsafe { _mm_set1_pd(x) }; 4])
    }
    #[inline(always)]
    fn load(x: &F8) -> Self {
        let p = x.0.as_ptr();
        // SAFETY: `F8` is 64 f64-aligned bytes.
        Sse2(each!([0, 1, 2, 3], i => unsafe { _mm_load_pd(p.add(2 * i)) }))
    }
    #[inline(always)]
    fn store(self, to: &mut F8) {
        let p = to.0.as_mut_ptr();
        // SAFETY: `F8` is 64 f64-aligned bytes.
        unsafe {
            _mm_store_pd(p, self.0[0]);
            _mm_store_pd(p.add(2), self.0[1]);
            _mm_store_pd(p.add(4), self.0[2]);
            _mm_store_pd(p.add(6), self.0[3]);
        }
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Mask128 {
        // SAFETY: SSE2 is the x86-64 baseline.
        Mask128(each!([0, 1, 2, 3], i => unsafe { _mm_cmplt_pd(self.0[i], o.0[i]) }))
    }
    #[inline(always)]
    fn le(self, o: Self) -> Mask128 {
        // SAFETY: SSE2 is the x86-64 baseline.
        Mask128(each!([0, 1, 2, 3], i => unsafe { _mm_cmple_pd(self.0[i], o.0[i]) }))
    }
    #[inline(always)]
    fn eq(self, o: Self) -> Mask128 {
        // SAFETY: SSE2 is the x86-64 baseline.
        Mask128(each!([0, 1, 2, 3], i => unsafe { _mm_cmpeq_pd(self.0[i], o.0[i]) }))
    }
    #[inline(always)]
    fn select(m: Mask128, a: Self, b: Self) -> Self {
        // SAFETY: SSE2 is the x86-64 baseline.
        Sse2(each!([0, 1, 2, 3], i => unsafe {
            _mm_or_pd(_mm_and_pd(m.0[i], a.0[i]), _mm_andnot_pd(m.0[i], b.0[i]))
        }))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        // SAFETY: SSE2 is the x86-64 baseline.
        Sse2(each!([0, 1, 2, 3], i => unsafe { _mm_andnot_pd(_mm_set1_pd(-0.0), self.0[i]) }))
    }
    #[inline(always)]
    fn trunc_small(self) -> Self {
        // SAFETY: SSE2 is the x86-64 baseline.
        Sse2(each!([0, 1, 2, 3], i => unsafe { _mm_cvtepi32_pd(_mm_cvttpd_epi32(self.0[i])) }))
    }
    #[inline(always)]
    fn shl52(self) -> Self {
        // SAFETY: SSE2 is the x86-64 baseline.
        Sse2(
            each!([0, 1, 2, 3], i => unsafe { _mm_castsi128_pd(_mm_slli_epi64::<52>(_mm_castpd_si128(self.0[i]))) }),
        )
    }
    #[inline(always)]
    fn bits(m: Mask128) -> u8 {
        // SAFETY: SSE2 is the x86-64 baseline.
        let b = each!([0, 1, 2, 3], i => (unsafe { _mm_movemask_pd(m.0[i]) } as u8) << (2 * i));
        b[0] | b[1] | b[2] | b[3]
    }
    #[inline(always)]
    fn mask(bits: u8) -> Mask128 {
        // SAFETY: SSE2 is the x86-64 baseline.
        unsafe {
            let b = _mm_set1_epi32(i32::from(bits));
            Mask128(each!([0, 1, 2, 3], i => {
                let (lo, hi) = (1 << (2 * i), 2 << (2 * i));
                let sel = _mm_set_epi32(hi, hi, lo, lo);
                _mm_castsi128_pd(_mm_cmpeq_epi32(_mm_and_si128(b, sel), sel))
            }))
        }
    }
}
