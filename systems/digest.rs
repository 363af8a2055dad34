//! A 64-bit digest over floats and integers in a fixed order, for the golden
//! and determinism tests and the record digests: any change of a bit
//! changes the digest. A replication's whole state is digested by
//! [`crate::state_digest`].

use crate::model::random::splitmix64;

/// The bits every NaN is digested as: the quiet NaN with the sign bit clear.
pub const CANONICAL_NAN: u64 = 0x7ff8_0000_0000_0000;

/// A running digest: each word is mixed in with SplitMix64.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Digest(u64);

impl Default for Digest {
    fn default() -> Self {
        Digest(0x1D5E_ED00_0000_0001)
    }
}

impl Digest {
    /// Mixes in one 64-bit word.
    #[inline]
    pub fn word(&mut self, x: u64) {
        self.0 = splitmix64(self.0 ^ x);
    }

    /// Mixes in the bits of a float; every NaN as [`CANONICAL_NAN`], since
    /// the sign and payload of a NaN differ between instruction sets (x86
    /// SSE makes `inf - inf` with the sign bit set, aarch64 without), while
    /// every other value's bits are the same everywhere (docs/model.md §7).
    #[inline]
    pub fn float(&mut self, x: f64) {
        self.word(if x.is_nan() { CANONICAL_NAN } else { x.to_bits() });
    }

    /// Mixes in the bits of every float of `xs`, in order.
    #[inline]
    pub fn floats(&mut self, xs: &[f64]) {
        for &x in xs {
            self.float(x);
        }
    }

    /// Mixes in a byte string: its length, then 8 bytes a word (little
    /// endian, the last word padded with zeros).
    pub fn bytes(&mut self, bytes: &[u8]) {
        self.word(bytes.len() as u64);
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.word(u64::from_le_bytes(word));
        }
    }

    /// The digest so far.
    pub fn value(self) -> u64 {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn order_and_sign_matter() {
        let mut a = Digest::default();
        a.floats(&[1.0, 2.0]);
        let mut b = Digest::default();
        b.floats(&[2.0, 1.0]);
        assert_ne!(a.value(), b.value());
        let mut z = Digest::default();
        z.float(0.0);
        let mut nz = Digest::default();
        nz.float(-0.0);
        assert_ne!(z.value(), nz.value());
    }

    #[test]
    fn every_nan_digests_alike() {
        let digest = |bits: u64| {
            let mut d = Digest::default();
            d.float(f64::from_bits(bits));
            d.value()
        };
        let canonical = digest(CANONICAL_NAN);
        // x86's `inf - inf`, a signalling NaN, a payload, both signs.
        for bits in
            [0xfff8_0000_0000_0000, 0x7ff0_0000_0000_0001, 0x7ff8_dead_beef_0000, 0xffff_ffff_ffff_ffff]
        {
            assert!(f64::from_bits(bits).is_nan());
            assert_eq!(digest(bits), canonical, "{bits:#x}");
        }
        assert_ne!(digest(f64::INFINITY.to_bits()), canonical);
        assert_ne!(digest(f64::NEG_INFINITY.to_bits()), digest(f64::INFINITY.to_bits()));
    }
}
