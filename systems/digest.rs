//! A 64-bit digest over floats and integers in a fixed order, for the golden
//! and determinism tests: any change of a bit changes the digest.

use crate::model::random::splitmix64;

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

    /// Mixes in the bits of a float.
    #[inline]
    pub fn float(&mut self, x: f64) {
        self.word(x.to_bits());
    }

    /// Mixes in the bits of every float of `xs`, in order.
    #[inline]
    pub fn floats(&mut self, xs: &[f64]) {
        for &x in xs {
            self.float(x);
        }
    }

    /// The digest so far.
    pub fn value(self) -> u64 {
        self.0
    }
}

/// The digest of one replication's whole state, in a fixed order: every float
/// of every component (arm, experts, selector, predictor, trial state), the
/// counters and the running digest of its evaluation records, and the next
/// draw of each random stream (which pins the streams' positions).
pub fn replication_digest(entity: bevy_ecs::world::EntityRef<'_>) -> u64 {
    use crate::components::*;
    use rand_xoshiro::rand_core::Rng;
    let mut d = Digest::default();
    if let Some(arm) = entity.get::<Arm>() {
        d.floats(&arm.angles);
        d.floats(&arm.elbow);
        d.floats(&arm.hand);
    }
    if let Some(experts) = entity.get::<Experts>() {
        for e in &experts.0 {
            d.floats(&e.critic);
            d.floats(e.actor.as_flattened());
            d.floats(&e.bias);
        }
    }
    if let Some(s) = entity.get::<Selector>() {
        d.floats(&s.k);
    }
    if let Some(p) = entity.get::<TpPredictor>() {
        d.floats(&p.u);
    }
    if let Some(p) = entity.get::<TpPiPredictor>() {
        d.floats(&p.u);
        for w in &p.windows {
            let (slots, head) = w.slots();
            d.floats(slots);
            d.word(w.len() as u64 | (head as u64) << 32);
        }
    }
    if let Some(p) = entity.get::<SpPredictor>() {
        d.floats(p.w.as_flattened());
    }
    if let Some(p) = entity.get::<SapPredictor>() {
        d.floats(p.w.as_flattened());
    }
    if let Some(p) = entity.get::<SpTdPredictor>() {
        d.floats(p.w.as_flattened());
        d.float(p.y);
    }
    if let Some(p) = entity.get::<SapTdPredictor>() {
        d.floats(p.w.as_flattened());
        d.floats(&p.pending);
        d.float(p.pending_y);
        d.word(u64::from(p.has_pending));
    }
    if let Some(t) = entity.get::<TrialState>() {
        d.word(u64::from(t.task) | (u64::from(t.moves) << 8));
        d.floats(&t.phi);
        d.floats(&t.phi_next);
        d.float(t.value);
        d.floats(&t.action.out);
        d.floats(&t.action.noisy);
        d.floats(&t.step);
        d.float(t.prediction);
    }
    if let Some(c) = entity.get::<Competence>() {
        d.word(c.trials_done);
        d.word(c.moves_done);
        d.word(c.trials_to_criterion.map_or(u64::MAX, |t| t));
        d.word(c.record_digest);
    }
    if let Some(s) = entity.get::<Streams>() {
        d.word(s.train.clone().next_u64());
        d.word(s.eval.clone().next_u64());
    }
    d.value()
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
}
