//! Snapshots of replications: every field of a replication's state as
//! bytes, in the one order of [`crate::state::describe`], so a run can stop
//! at a move boundary and go on bit-identically (checkpoint and resume,
//! docs/model.md §7). Floats are stored as their bits; nothing is rounded.
//! Every NaN is stored as one NaN (a faulted replication's state holds NaNs
//! whose bits depend on the CPU), so a snapshot is the same bytes wherever
//! it was made.

use crate::components::Outbox;
use crate::digest::CANONICAL_NAN;
use crate::records::EvalRecord;
use crate::state::{Cover, Given, ReplicationState, Visitor, describe};
use bevy_ecs::entity::Entity;
use bevy_ecs::world::{EntityRef, World};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// Why bytes could not be read back as a snapshot.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SnapshotError(pub String);

impl std::fmt::Display for SnapshotError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for SnapshotError {}

/// Appends values as little-endian bytes.
#[derive(Debug, Default)]
pub struct Encoder(Vec<u8>);

impl Encoder {
    /// One byte.
    pub fn u8(&mut self, x: u8) {
        self.0.push(x);
    }

    /// A 32-bit integer.
    pub fn u32(&mut self, x: u32) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }

    /// A 64-bit integer.
    pub fn u64(&mut self, x: u64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }

    /// A boolean, as one byte.
    pub fn bool(&mut self, x: bool) {
        self.u8(u8::from(x));
    }

    /// The bits of a float; every NaN as [`CANONICAL_NAN`], as the digest
    /// reads it (a NaN's sign and payload differ between instruction sets
    /// and between the lockstep and reference forms of the same
    /// operations, and nothing imsim computes depends on them).
    pub fn f64(&mut self, x: f64) {
        self.u64(if x.is_nan() { CANONICAL_NAN } else { x.to_bits() });
    }

    /// The bits of every float of `xs`, in order (the length is not stored).
    pub fn f64s(&mut self, xs: &[f64]) {
        for &x in xs {
            self.f64(x);
        }
    }

    /// An optional integer: a presence byte, then the value.
    pub fn opt_u64(&mut self, x: Option<u64>) {
        self.bool(x.is_some());
        self.u64(x.unwrap_or(0));
    }

    /// A byte string, length first.
    pub fn bytes(&mut self, xs: &[u8]) {
        self.u64(xs.len() as u64);
        self.0.extend_from_slice(xs);
    }

    /// The bytes written so far.
    pub fn into_bytes(self) -> Vec<u8> {
        self.0
    }
}

/// Reads back what an [`Encoder`] wrote, in the same order.
#[derive(Debug)]
pub struct Decoder<'a> {
    bytes: &'a [u8],
    at: usize,
}

/// What decoding returns.
pub type Decoded<T> = Result<T, SnapshotError>;

impl<'a> Decoder<'a> {
    /// A decoder at the start of `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, at: 0 }
    }

    fn take<const N: usize>(&mut self) -> Decoded<[u8; N]> {
        let end = self.at + N;
        let slice = self.bytes.get(self.at..end).ok_or_else(|| {
            SnapshotError(format!("snapshot ends early (byte {} of {})", self.at, self.bytes.len()))
        })?;
        self.at = end;
        Ok(slice.try_into().expect("the slice has N bytes"))
    }

    /// One byte.
    pub fn u8(&mut self) -> Decoded<u8> {
        Ok(self.take::<1>()?[0])
    }

    /// A 32-bit integer.
    pub fn u32(&mut self) -> Decoded<u32> {
        Ok(u32::from_le_bytes(self.take()?))
    }

    /// A 64-bit integer.
    pub fn u64(&mut self) -> Decoded<u64> {
        Ok(u64::from_le_bytes(self.take()?))
    }

    /// A boolean (only 0 and 1 are valid).
    pub fn bool(&mut self) -> Decoded<bool> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(SnapshotError(format!("bad boolean byte {b} at byte {}", self.at - 1))),
        }
    }

    /// A float from its bits.
    pub fn f64(&mut self) -> Decoded<f64> {
        Ok(f64::from_bits(self.u64()?))
    }

    /// Fills `xs` with floats, in order.
    pub fn f64s(&mut self, xs: &mut [f64]) -> Decoded<()> {
        for x in xs {
            *x = self.f64()?;
        }
        Ok(())
    }

    /// An optional integer.
    pub fn opt_u64(&mut self) -> Decoded<Option<u64>> {
        let some = self.bool()?;
        let x = self.u64()?;
        Ok(some.then_some(x))
    }

    /// A byte string, length first.
    pub fn bytes(&mut self) -> Decoded<&'a [u8]> {
        let n = usize::try_from(self.u64()?).map_err(|_| SnapshotError("byte string too long".into()))?;
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        let end = end.ok_or_else(|| SnapshotError(format!("byte string of {n} bytes runs past the end")))?;
        let slice = &self.bytes[self.at..end];
        self.at = end;
        Ok(slice)
    }

    /// Checks that every byte was read.
    pub fn finish(self) -> Decoded<()> {
        if self.at == self.bytes.len() {
            Ok(())
        } else {
            Err(SnapshotError(format!("{} unexpected bytes after the snapshot", self.bytes.len() - self.at)))
        }
    }
}

/// The raw state of a random stream (what `rand_xoshiro`'s serde support
/// exposes; the crate has no other accessor).
#[derive(Serialize, Deserialize)]
struct StreamState {
    s: [u64; 4],
}

fn save_stream(e: &mut Encoder, rng: &Xoshiro256PlusPlus) {
    let value = serde_json::to_value(rng).expect("a stream state serialises");
    let state: StreamState = serde_json::from_value(value).expect("a stream state is four words");
    for w in state.s {
        e.u64(w);
    }
}

fn load_stream(d: &mut Decoder) -> Decoded<Xoshiro256PlusPlus> {
    let s = [d.u64()?, d.u64()?, d.u64()?, d.u64()?];
    if s == [0; 4] {
        return Err(SnapshotError("a random stream's state is all zero".into()));
    }
    let value = serde_json::to_value(StreamState { s }).expect("four words serialise");
    serde_json::from_value(value).map_err(|e| SnapshotError(format!("bad random stream state: {e}")))
}

/// Writes every field of a replication's state, in [`describe`]'s order.
impl Visitor for Encoder {
    fn u8(&mut self, x: &mut u8, _: Cover) {
        Encoder::u8(self, *x);
    }

    fn u32(&mut self, x: &mut u32, _: Cover) {
        Encoder::u32(self, *x);
    }

    fn u64(&mut self, x: &mut u64, _: Cover) {
        Encoder::u64(self, *x);
    }

    fn bool(&mut self, x: &mut bool, _: Cover) {
        Encoder::bool(self, *x);
    }

    fn f64s(&mut self, xs: &mut [f64], _: Cover) {
        Encoder::f64s(self, xs);
    }

    fn opt_u64(&mut self, x: &mut Option<u64>, _: Cover) {
        Encoder::opt_u64(self, *x);
    }

    fn packed(&mut self, lo: &mut u32, hi: &mut u32, _: u32, _: Cover) {
        Encoder::u32(self, *lo);
        Encoder::u32(self, *hi);
    }

    fn stream(&mut self, rng: &mut Xoshiro256PlusPlus, _: Cover) {
        save_stream(self, rng);
    }

    fn agree(&mut self, x: u64, _: Given) {
        Encoder::u64(self, x);
    }

    fn invalid(&mut self, _: &str) {}
}

/// Reads a replication's state back into its fields, in [`describe`]'s
/// order, keeping the first error (after which it reads nothing more).
struct Reader<'d, 'a> {
    d: &'d mut Decoder<'a>,
    error: Option<SnapshotError>,
}

impl<'a> Reader<'_, 'a> {
    fn read<T>(&mut self, read: impl FnOnce(&mut Decoder<'a>) -> Decoded<T>, into: impl FnOnce(T)) {
        if self.error.is_none() {
            match read(self.d) {
                Ok(x) => into(x),
                Err(e) => self.error = Some(e),
            }
        }
    }
}

impl Visitor for Reader<'_, '_> {
    fn u8(&mut self, x: &mut u8, _: Cover) {
        self.read(Decoder::u8, |v| *x = v);
    }

    fn u32(&mut self, x: &mut u32, _: Cover) {
        self.read(Decoder::u32, |v| *x = v);
    }

    fn u64(&mut self, x: &mut u64, _: Cover) {
        self.read(Decoder::u64, |v| *x = v);
    }

    fn bool(&mut self, x: &mut bool, _: Cover) {
        self.read(Decoder::bool, |v| *x = v);
    }

    fn f64s(&mut self, xs: &mut [f64], _: Cover) {
        self.read(|d| d.f64s(xs), |()| ());
    }

    fn opt_u64(&mut self, x: &mut Option<u64>, _: Cover) {
        self.read(Decoder::opt_u64, |v| *x = v);
    }

    fn packed(&mut self, lo: &mut u32, hi: &mut u32, _: u32, _: Cover) {
        self.read(Decoder::u32, |v| *lo = v);
        self.read(Decoder::u32, |v| *hi = v);
    }

    fn stream(&mut self, rng: &mut Xoshiro256PlusPlus, _: Cover) {
        self.read(load_stream, |v| *rng = v);
    }

    fn agree(&mut self, x: u64, what: Given) {
        let mut stored = x;
        self.read(Decoder::u64, |v| stored = v);
        if stored != x {
            self.invalid(&format!("{} in the snapshot, {} in the run", what.show(stored), what.show(x)));
        }
    }

    fn invalid(&mut self, what: &str) {
        if self.error.is_none() {
            self.error = Some(SnapshotError(format!("the snapshot does not match the replication: {what}")));
        }
    }
}

/// Writes every component of a replication entity. Its outbox must be empty
/// (drained): a snapshot is taken between schedule runs.
pub fn save_replication(entity: EntityRef<'_>, e: &mut Encoder) {
    debug_assert!(entity.get::<Outbox>().is_none_or(|o| o.0.is_empty()), "snapshot of an undrained outbox");
    describe(&mut ReplicationState::of(entity), e);
}

/// Overwrites the components of `entity` (spawned from the same
/// replication's init, so it has the right predictor type and run length)
/// with a snapshot written by [`save_replication`]; nothing is changed if
/// the snapshot does not read back whole.
pub fn restore_replication(world: &mut World, entity: Entity, d: &mut Decoder) -> Decoded<()> {
    let mut state = ReplicationState::of(world.entity(entity));
    let mut reader = Reader { d, error: None };
    describe(&mut state, &mut reader);
    if let Some(e) = reader.error {
        return Err(e);
    }
    state.apply(&mut world.entity_mut(entity));
    Ok(())
}

/// Writes an evaluation record (for sinks that keep evaluations across a checkpoint).
pub fn save_eval(e: &mut Encoder, r: &EvalRecord) {
    e.u64(r.trial);
    e.u64(r.moves);
    e.u8(r.n_tasks);
    e.f64s(&r.performance);
    e.f64s(&r.probability);
    e.f64s(&r.k);
    e.f64s(&r.share);
    e.f64s(&r.predictor);
}

/// Reads an evaluation record written by [`save_eval`].
pub fn load_eval(d: &mut Decoder) -> Decoded<EvalRecord> {
    let mut r = EvalRecord {
        trial: d.u64()?,
        moves: d.u64()?,
        n_tasks: d.u8()?,
        performance: Default::default(),
        probability: Default::default(),
        k: Default::default(),
        share: Default::default(),
        predictor: Default::default(),
    };
    d.f64s(&mut r.performance)?;
    d.f64s(&mut r.probability)?;
    d.f64s(&mut r.k)?;
    d.f64s(&mut r.share)?;
    d.f64s(&mut r.predictor)?;
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::random::streams;
    use rand_xoshiro::rand_core::Rng;

    #[test]
    fn a_stream_goes_on_where_it_was_saved() {
        let (mut train, _) = streams(42);
        train.next_u64();
        let mut e = Encoder::default();
        save_stream(&mut e, &train);
        let bytes = e.into_bytes();
        let mut d = Decoder::new(&bytes);
        let mut back = load_stream(&mut d).unwrap();
        d.finish().unwrap();
        for _ in 0..100 {
            assert_eq!(back.next_u64(), train.next_u64());
        }
    }

    #[test]
    fn floats_keep_their_bits_and_short_input_is_an_error() {
        let xs = [0.1, -0.0, f64::NAN, f64::INFINITY, f64::MIN_POSITIVE / 4.0];
        let mut e = Encoder::default();
        e.f64s(&xs);
        e.opt_u64(Some(7));
        e.opt_u64(None);
        let bytes = e.into_bytes();
        let mut d = Decoder::new(&bytes);
        let mut back = [0.0; 5];
        d.f64s(&mut back).unwrap();
        assert_eq!(back.map(f64::to_bits), xs.map(f64::to_bits));
        assert_eq!(d.opt_u64().unwrap(), Some(7));
        assert_eq!(d.opt_u64().unwrap(), None);
        d.finish().unwrap();
        let mut short = Decoder::new(&bytes[..bytes.len() - 1]);
        short.f64s(&mut back).unwrap();
        short.opt_u64().unwrap();
        assert!(short.opt_u64().unwrap_err().0.contains("ends early"));
    }

    /// x86's `inf - inf` (sign bit set), aarch64's (clear), a payload and a
    /// signalling NaN are the same bytes: one NaN, read back as a NaN.
    #[test]
    fn every_nan_is_stored_as_one() {
        let nans =
            [0xfff8_0000_0000_0000, 0x7ff8_0000_0000_0000, 0x7ff8_dead_beef_0000, 0x7ff0_0000_0000_0001];
        let bytes = |bits: u64| {
            let mut e = Encoder::default();
            e.f64(f64::from_bits(bits));
            e.into_bytes()
        };
        for bits in nans {
            assert_eq!(bytes(bits), CANONICAL_NAN.to_le_bytes(), "{bits:#x}");
        }
        assert!(Decoder::new(&bytes(nans[0])).f64().unwrap().is_nan());
        assert_eq!(bytes((-0.0f64).to_bits()), (-0.0f64).to_bits().to_le_bytes());
    }
}
