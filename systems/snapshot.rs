//! Snapshots of replications: every component of a replication entity as
//! bytes, in a fixed order, so a run can stop at a move boundary and go on
//! bit-identically (checkpoint and resume, SPEC §7). Floats are stored as
//! their bits; nothing is rounded, NaN payloads included.

use crate::components::{
    Arm, Competence, Experts, Fault, Outbox, SapPredictor, SapTdPredictor, Selector, SpPredictor,
    SpTdPredictor, Streams, TpPiPredictor, TpPredictor, TrialPhase, TrialState,
};
use crate::model::improvement::ErrorWindow;
use crate::records::EvalRecord;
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

    /// The bits of a float.
    pub fn f64(&mut self, x: f64) {
        self.u64(x.to_bits());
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

fn save_fault(e: &mut Encoder, f: Option<Fault>) {
    let (tag, task) = match f {
        None => (0, 0),
        Some(Fault::Expert(t)) => (1, t),
        Some(Fault::Selector(t)) => (2, t),
        Some(Fault::Predictor(t)) => (3, t),
    };
    e.u8(tag);
    e.u8(task);
}

fn load_fault(d: &mut Decoder) -> Decoded<Option<Fault>> {
    let (tag, task) = (d.u8()?, d.u8()?);
    match tag {
        0 => Ok(None),
        1 => Ok(Some(Fault::Expert(task))),
        2 => Ok(Some(Fault::Selector(task))),
        3 => Ok(Some(Fault::Predictor(task))),
        _ => Err(SnapshotError(format!("bad fault tag {tag}"))),
    }
}

/// Which predictor component a replication carries (one at most).
const PREDICTORS: [&str; 7] = ["none", "tp", "tp-pi", "sp", "sap", "sp-td", "sap-td"];

fn predictor_kind(entity: &EntityRef<'_>) -> u8 {
    let has = [
        entity.contains::<TpPredictor>(),
        entity.contains::<TpPiPredictor>(),
        entity.contains::<SpPredictor>(),
        entity.contains::<SapPredictor>(),
        entity.contains::<SpTdPredictor>(),
        entity.contains::<SapTdPredictor>(),
    ];
    has.iter().position(|&h| h).map_or(0, |i| i as u8 + 1)
}

fn save_window(e: &mut Encoder, w: &ErrorWindow) {
    let (slots, head) = w.slots();
    e.f64s(slots);
    e.u32(w.len() as u32);
    e.u32(head as u32);
}

fn load_window(d: &mut Decoder) -> Decoded<ErrorWindow> {
    let mut slots = [0.0; 2 * crate::model::improvement::MAX_WINDOW];
    d.f64s(&mut slots)?;
    let (len, head) = (d.u32()? as usize, d.u32()? as usize);
    ErrorWindow::from_parts(slots, len, head)
        .ok_or_else(|| SnapshotError(format!("bad error window ({len}, {head})")))
}

/// Writes every component of a replication entity. Its outbox must be empty
/// (drained): a snapshot is taken between schedule runs.
pub fn save_replication(entity: EntityRef<'_>, e: &mut Encoder) {
    debug_assert!(entity.get::<Outbox>().is_none_or(|o| o.0.is_empty()), "snapshot of an undrained outbox");
    let arm = entity.get::<Arm>().expect("replications have an arm");
    e.f64s(&arm.angles);
    e.f64s(&arm.elbow);
    e.f64s(&arm.hand);
    for x in &entity.get::<Experts>().expect("replications have experts").0 {
        e.f64s(&x.critic);
        e.f64s(x.actor.as_flattened());
        e.f64s(&x.bias);
    }
    e.f64s(&entity.get::<Selector>().expect("replications have a selector").k);
    let kind = predictor_kind(&entity);
    e.u8(kind);
    if let Some(p) = entity.get::<TpPredictor>() {
        e.f64(p.lr);
        e.f64s(&p.u);
    }
    if let Some(p) = entity.get::<TpPiPredictor>() {
        e.f64(p.lr);
        e.f64s(&p.u);
        p.windows.iter().for_each(|w| save_window(e, w));
    }
    if let Some(p) = entity.get::<SpPredictor>() {
        e.f64(p.lr);
        e.f64s(p.w.as_flattened());
    }
    if let Some(p) = entity.get::<SapPredictor>() {
        e.f64(p.lr);
        e.f64s(p.w.as_flattened());
    }
    if let Some(p) = entity.get::<SpTdPredictor>() {
        e.f64(p.lr);
        e.f64s(p.w.as_flattened());
        e.f64(p.y);
    }
    if let Some(p) = entity.get::<SapTdPredictor>() {
        e.f64(p.lr);
        e.f64s(p.w.as_flattened());
        e.f64s(&p.pending);
        e.f64(p.pending_y);
        e.bool(p.has_pending);
    }
    let s = entity.get::<Streams>().expect("replications have streams");
    save_stream(e, &s.train);
    save_stream(e, &s.eval);
    save_trial(e, entity.get::<TrialState>().expect("replications have a trial state"));
    save_competence(e, entity.get::<Competence>().expect("replications have a competence record"));
}

fn save_trial(e: &mut Encoder, t: &TrialState) {
    e.u8(match t.phase {
        TrialPhase::Between => 0,
        TrialPhase::Moving => 1,
        TrialPhase::Finished => 2,
    });
    e.u8(t.task);
    e.u32(t.moves);
    e.f64s(&t.phi);
    e.f64s(&t.phi_next);
    e.f64(t.value);
    e.f64s(&t.action.out);
    e.f64s(&t.action.noisy);
    e.f64s(&t.step);
    e.bool(t.contact);
    e.bool(t.touched);
    e.bool(t.ended);
    e.f64(t.prediction);
    save_fault(e, t.fault);
}

fn load_trial(d: &mut Decoder, t: &mut TrialState) -> Decoded<()> {
    t.phase = match d.u8()? {
        0 => TrialPhase::Between,
        1 => TrialPhase::Moving,
        2 => TrialPhase::Finished,
        b => return Err(SnapshotError(format!("bad trial phase {b}"))),
    };
    t.task = d.u8()?;
    t.moves = d.u32()?;
    d.f64s(&mut t.phi)?;
    d.f64s(&mut t.phi_next)?;
    t.value = d.f64()?;
    d.f64s(&mut t.action.out)?;
    d.f64s(&mut t.action.noisy)?;
    d.f64s(&mut t.step)?;
    t.contact = d.bool()?;
    t.touched = d.bool()?;
    t.ended = d.bool()?;
    t.prediction = d.f64()?;
    t.fault = load_fault(d)?;
    Ok(())
}

fn save_competence(e: &mut Encoder, c: &Competence) {
    e.u64(c.trials_done);
    e.u64(c.trials_target);
    e.u64(c.moves_done);
    e.bool(c.eval_due);
    e.bool(c.stop_at_criterion);
    e.u32(c.evaluations);
    e.f64s(&c.performance);
    e.opt_u64(c.trials_to_criterion);
    c.first_touch.iter().for_each(|&t| e.opt_u64(t));
    c.window_trials.iter().for_each(|&n| e.u32(n));
    e.f64s(&c.window_prediction);
    e.u64(c.record_digest);
    e.opt_u64(c.fault.map(|(trial, _)| trial));
    save_fault(e, c.fault.map(|(_, f)| f));
}

fn load_competence(d: &mut Decoder, c: &mut Competence) -> Decoded<()> {
    c.trials_done = d.u64()?;
    c.trials_target = d.u64()?;
    c.moves_done = d.u64()?;
    c.eval_due = d.bool()?;
    c.stop_at_criterion = d.bool()?;
    c.evaluations = d.u32()?;
    d.f64s(&mut c.performance)?;
    c.trials_to_criterion = d.opt_u64()?;
    for t in &mut c.first_touch {
        *t = d.opt_u64()?;
    }
    for n in &mut c.window_trials {
        *n = d.u32()?;
    }
    d.f64s(&mut c.window_prediction)?;
    c.record_digest = d.u64()?;
    let trial = d.opt_u64()?;
    let fault = load_fault(d)?;
    c.fault = match (trial, fault) {
        (Some(t), Some(f)) => Some((t, f)),
        (None, None) => None,
        _ => return Err(SnapshotError("a fault without its trial".into())),
    };
    Ok(())
}

/// Overwrites the components of `entity` (spawned from the same
/// replication's init, so it has the right predictor type) with a snapshot
/// written by [`save_replication`].
pub fn restore_replication(world: &mut World, entity: Entity, d: &mut Decoder) -> Decoded<()> {
    let mut e = world.entity_mut(entity);
    let mismatch = |what: &str| SnapshotError(format!("the snapshot does not match the replication: {what}"));
    {
        let mut arm = e.get_mut::<Arm>().ok_or_else(|| mismatch("no arm"))?;
        d.f64s(&mut arm.angles)?;
        d.f64s(&mut arm.elbow)?;
        d.f64s(&mut arm.hand)?;
    }
    {
        let mut experts = e.get_mut::<Experts>().ok_or_else(|| mismatch("no experts"))?;
        for x in &mut experts.0 {
            d.f64s(&mut x.critic)?;
            d.f64s(x.actor.as_flattened_mut())?;
            d.f64s(&mut x.bias)?;
        }
    }
    d.f64s(&mut e.get_mut::<Selector>().ok_or_else(|| mismatch("no selector"))?.k)?;
    let kind = d.u8()?;
    let own = predictor_kind(&e.as_readonly());
    if kind != own {
        let name = |k: u8| PREDICTORS.get(usize::from(k)).copied().unwrap_or("unknown");
        return Err(mismatch(&format!("predictor {} in the snapshot, {} in the run", name(kind), name(own))));
    }
    let lr_matches = |lr: f64, stored: f64| {
        if lr.to_bits() == stored.to_bits() { Ok(()) } else { Err(mismatch("predictor learning rate")) }
    };
    if let Some(mut p) = e.get_mut::<TpPredictor>() {
        lr_matches(p.lr, d.f64()?)?;
        d.f64s(&mut p.u)?;
    }
    if let Some(mut p) = e.get_mut::<TpPiPredictor>() {
        lr_matches(p.lr, d.f64()?)?;
        d.f64s(&mut p.u)?;
        for w in &mut p.windows {
            *w = load_window(d)?;
        }
    }
    if let Some(mut p) = e.get_mut::<SpPredictor>() {
        lr_matches(p.lr, d.f64()?)?;
        d.f64s(p.w.as_flattened_mut())?;
    }
    if let Some(mut p) = e.get_mut::<SapPredictor>() {
        lr_matches(p.lr, d.f64()?)?;
        d.f64s(p.w.as_flattened_mut())?;
    }
    if let Some(mut p) = e.get_mut::<SpTdPredictor>() {
        lr_matches(p.lr, d.f64()?)?;
        d.f64s(p.w.as_flattened_mut())?;
        p.y = d.f64()?;
    }
    if let Some(mut p) = e.get_mut::<SapTdPredictor>() {
        lr_matches(p.lr, d.f64()?)?;
        d.f64s(p.w.as_flattened_mut())?;
        d.f64s(&mut p.pending)?;
        p.pending_y = d.f64()?;
        p.has_pending = d.bool()?;
    }
    let (train, eval) = (load_stream(d)?, load_stream(d)?);
    *e.get_mut::<Streams>().ok_or_else(|| mismatch("no streams"))? = Streams { train, eval };
    load_trial(d, &mut *e.get_mut::<TrialState>().ok_or_else(|| mismatch("no trial state"))?)?;
    let mut c = e.get_mut::<Competence>().ok_or_else(|| mismatch("no competence record"))?;
    let target = c.trials_target;
    load_competence(d, &mut c)?;
    if c.trials_target != target {
        return Err(mismatch(&format!(
            "run length {} in the snapshot, {target} in the run",
            c.trials_target
        )));
    }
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
}
