//! The portable lane type: eight f64 in an array, every operation a loop of
//! scalar IEEE operations (for targets without a hand-written instruction set).

use super::{F8, Isa, L, Lane};
use core::ops::{Add, Div, Mul, Neg, Sub};

/// Eight lanes as a plain array.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Portable([f64; L]);

/// A lane mask as bits (bit `i`: lane `i`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Bits(u8);

impl core::ops::BitAnd for Bits {
    type Output = Bits;
    #[inline(always)]
    fn bitand(self, o: Bits) -> Bits {
        Bits(self.0 & o.0)
    }
}

impl core::ops::BitOr for Bits {
    type Output = Bits;
    #[inline(always)]
    fn bitor(self, o: Bits) -> Bits {
        Bits(self.0 | o.0)
    }
}

impl core::ops::Not for Bits {
    type Output = Bits;
    #[inline(always)]
    fn not(self) -> Bits {
        Bits(!self.0)
    }
}

#[inline(always)]
fn map2(a: [f64; L], b: [f64; L], f: impl Fn(f64, f64) -> f64) -> Portable {
    Portable(core::array::from_fn(|i| f(a[i], b[i])))
}

#[inline(always)]
fn test(a: [f64; L], b: [f64; L], f: impl Fn(f64, f64) -> bool) -> Bits {
    Bits((0..L).fold(0, |m, i| m | (u8::from(f(a[i], b[i])) << i)))
}

impl Add for Portable {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        map2(self.0, o.0, |a, b| a + b)
    }
}

impl Sub for Portable {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        map2(self.0, o.0, |a, b| a - b)
    }
}

impl Mul for Portable {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        map2(self.0, o.0, |a, b| a * b)
    }
}

impl Div for Portable {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        map2(self.0, o.0, |a, b| a / b)
    }
}

impl Neg for Portable {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Portable(self.0.map(|a| -a))
    }
}

impl Lane for Portable {
    type Mask = Bits;
    // 4 × 4 of aarch64's 32 128-bit registers.
    const ACCS: usize = 4;
    const ISA: Isa = Isa::Portable;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        Portable([x; L])
    }
    #[inline(always)]
    fn load(x: &F8) -> Self {
        Portable(x.0)
    }
    #[inline(always)]
    fn store(self, to: &mut F8) {
        to.0 = self.0;
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Bits {
        test(self.0, o.0, |a, b| a < b)
    }
    #[inline(always)]
    fn le(self, o: Self) -> Bits {
        test(self.0, o.0, |a, b| a <= b)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> Bits {
        test(self.0, o.0, |a, b| a == b)
    }
    #[inline(always)]
    fn select(m: Bits, a: Self, b: Self) -> Self {
        Portable(core::array::from_fn(|i| if m.0 >> i & 1 == 1 { a.0[i] } else { b.0[i] }))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Portable(self.0.map(f64::abs))
    }
    #[inline(always)]
    fn trunc_small(self) -> Self {
        Portable(self.0.map(|a| f64::from(a as i32)))
    }
    #[inline(always)]
    fn shl52(self) -> Self {
        Portable(self.0.map(|a| f64::from_bits(a.to_bits() << 52)))
    }
    #[inline(always)]
    fn bits(m: Bits) -> u8 {
        m.0
    }
    #[inline(always)]
    fn mask(bits: u8) -> Bits {
        Bits(bits)
    }
}
