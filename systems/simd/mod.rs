//! Lockstep lanes: one SIMD value holds the same quantity for [`L`]
//! replications, and every lane executes exactly the IEEE operations of the
//! scalar code, in the same order (docs/model.md §7). A replication's bits therefore do
//! not depend on the instruction set, on the register width or on its
//! neighbours in the packet.
//!
//! The packet width is [`L`] = 8 on every instruction set; the instruction set
//! only decides how one 8-lane operation is lowered: one 512-bit operation
//! (AVX-512), two 256-bit ones (AVX2), four 128-bit ones (SSE2) or eight
//! scalar ones (portable: targets other than x86-64, where the compiler may
//! vectorise them). Storage is [`F8`], whatever the instruction set, so
//! the packed state does not depend on it either.
//!
//! Kernels are written once, generic over [`Lane`], `#[inline(always)]`, and
//! instantiated by `lanes_entry!` inside a `#[target_feature]` function per
//! instruction set, chosen at run time ([`Isa::active`]).
//!
//! # Safety
//! This is the crate's only `unsafe` code (`#![deny(unsafe_code)]` holds
//! everywhere else), of two kinds. The `std::arch` intrinsics of `x86`'s
//! lane types run only inside the `#[target_feature]` functions
//! `lanes_entry!` defines, and the kernels are generic over [`Lane`] and
//! reached only through those entries, so an AVX2 or AVX-512 instruction
//! never runs where it was not enabled. `lanes_entry!` calls such a
//! function only for an instruction set [`Isa::usable`] returned, which it
//! does only when the CPU reports it (`is_x86_feature_detected!`).

mod exp;
mod isa;
#[cfg(not(target_arch = "x86_64"))]
mod portable;
mod sincos;
#[cfg(test)]
mod tests;
#[cfg(target_arch = "x86_64")]
mod x86;

pub use exp::exp;
pub use isa::Isa;
#[cfg(not(target_arch = "x86_64"))]
pub use portable::Portable;
pub use sincos::sincos;
#[cfg(target_arch = "x86_64")]
pub(crate) use x86::{Avx2, Avx512, Sse2};

use core::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// The first double whose high word is `hi` (libm states its branch
/// thresholds as high words; `exp` and `sincos` compare with these doubles).
const fn from_high(hi: u64) -> f64 {
    f64::from_bits(hi << 32)
}

/// Replications per packet (lanes of one [`Lane`] value).
pub const L: usize = 8;

/// Eight f64, one per lane, aligned for a 512-bit load.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(64))]
pub struct F8(pub [f64; L]);

impl F8 {
    /// The same value in every lane.
    pub const fn splat(x: f64) -> Self {
        Self([x; L])
    }
}

/// Eight f64 lanes in registers, and the IEEE operations the model uses, each
/// lane-wise and exactly as the scalar operation (no fused multiply-add).
pub trait Lane:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    /// A lane mask (true lanes selected).
    type Mask: Copy + BitAnd<Output = Self::Mask> + BitOr<Output = Self::Mask> + Not<Output = Self::Mask>;

    /// How many lane values fill half the vector registers (the other half
    /// holding the operands): the partial sums a kernel keeps live at once,
    /// `lanes::dot`'s 8 at most. A type wider than one register (AVX2's two,
    /// SSE2's four) keeps fewer; more spill to the stack.
    const ACCS: usize;

    /// The instruction set this type's operations are: a kernel generic
    /// over the lane type calls another entry point on it.
    const ISA: Isa;

    /// `x` in every lane.
    fn splat(x: f64) -> Self;
    /// Loads eight lanes.
    fn load(x: &F8) -> Self;
    /// Stores eight lanes.
    fn store(self, to: &mut F8);
    /// Lane-wise `self < other` (false when either is NaN).
    fn lt(self, other: Self) -> Self::Mask;
    /// Lane-wise `self <= other` (false when either is NaN).
    fn le(self, other: Self) -> Self::Mask;
    /// Lane-wise `self == other` (false when either is NaN).
    fn eq(self, other: Self) -> Self::Mask;
    /// `a` where `m` holds, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// |x|: the sign bit cleared.
    fn abs(self) -> Self;
    /// Truncation toward zero (`x as i32 as f64`) of lanes with |x| < 2³¹;
    /// other lanes are unspecified.
    fn trunc_small(self) -> Self;
    /// The bits of each lane shifted left by 52 (as u64).
    fn shl52(self) -> Self;
    /// Bit `i` set when lane `i` of `m` holds.
    fn bits(m: Self::Mask) -> u8;
    /// The mask of lanes whose bit is set in `bits`.
    fn mask(bits: u8) -> Self::Mask;

    /// Stores `a` into the lanes of `m` of `to`, the others keeping their
    /// bits: a blend with the old value and a full store, never a masked
    /// store (AVX2's `vmaskmovpd` store is microcoded on AMD Zen 1–3, tens
    /// of cycles; see the AVX2 implementation).
    #[inline(always)]
    fn blend_store(m: Self::Mask, a: Self, to: &mut F8) {
        Self::select(m, a, Self::load(to)).store(to);
    }

    /// Every lane as an array.
    #[inline(always)]
    fn to_array(self) -> [f64; L] {
        let mut f = F8::default();
        self.store(&mut f);
        f.0
    }

    /// `f64::clamp(lo, hi)` lane-wise: `lo` below, `hi` above, NaN kept.
    #[inline(always)]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        let x = Self::select(self.lt(lo), lo, self);
        Self::select(hi.lt(x), hi, x)
    }

    /// `a.min(b)` for the non-NaN lanes the model feeds it: `b` where `b < a`.
    #[inline(always)]
    fn min_of(self, b: Self) -> Self {
        Self::select(b.lt(self), b, self)
    }
}

/// Defines `$vis fn $name(isa: Isa, args…)`, which runs the generic kernel
/// `$generic::<I>(args…)` for the instruction set `isa` (degraded to the best
/// one the CPU has, [`Isa::usable`]), each inside a function compiled with
/// that instruction set's target features so that the `#[inline(always)]`
/// lane operations become its instructions.
macro_rules! lanes_entry {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($a:ident : $t:ty),* $(,)?) $(-> $r:ty)? = $generic:ident;) => {
        $(#[$m])*
        // The dispatch below is `simd`'s `unsafe`, wherever the macro is used.
        #[allow(unsafe_code)]
        $vis fn $name(isa: $crate::simd::Isa, $($a: $t),*) $(-> $r)? {
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx512f")]
            #[inline(never)]
            fn avx512($($a: $t),*) $(-> $r)? {
                $generic::<$crate::simd::Avx512>($($a),*)
            }
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            #[inline(never)]
            fn avx2($($a: $t),*) $(-> $r)? {
                $generic::<$crate::simd::Avx2>($($a),*)
            }
            match isa.usable() {
                // SAFETY: `usable` returns AVX-512 only on a CPU that has it.
                #[cfg(target_arch = "x86_64")]
                $crate::simd::Isa::Avx512 => unsafe { avx512($($a),*) },
                // SAFETY: `usable` returns AVX2 only on a CPU that has it.
                #[cfg(target_arch = "x86_64")]
                $crate::simd::Isa::Avx2 => unsafe { avx2($($a),*) },
                #[cfg(target_arch = "x86_64")]
                _ => $generic::<$crate::simd::Sse2>($($a),*),
                #[cfg(not(target_arch = "x86_64"))]
                _ => $generic::<$crate::simd::Portable>($($a),*),
            }
        }
    };
}
pub(crate) use lanes_entry;

lanes_entry! {
    /// `libm::exp` of every lane of `x`, on `isa` (for tests and benches).
    pub fn exp_f8(x: &F8) -> F8 = exp_kernel;
}

lanes_entry! {
    /// `libm::sincos` of every lane of `x`, on `isa` (for tests and benches).
    pub fn sincos_f8(x: &F8) -> (F8, F8) = sincos_kernel;
}

#[inline(always)]
fn exp_kernel<V: Lane>(x: &F8) -> F8 {
    let mut out = F8::default();
    exp(V::load(x)).store(&mut out);
    out
}

#[inline(always)]
fn sincos_kernel<V: Lane>(x: &F8) -> (F8, F8) {
    let (s, c) = sincos(V::load(x));
    let (mut so, mut co) = (F8::default(), F8::default());
    s.store(&mut so);
    c.store(&mut co);
    (so, co)
}
