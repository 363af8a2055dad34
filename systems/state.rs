//! One description of a replication's state: every field of every
//! component, in one fixed order, each marked with whether the replication
//! digest covers it. Saving a snapshot, restoring one and computing the
//! digest are three [`Visitor`]s over this one walk ([`describe`]), so a new
//! field is one edit here; [`describe`] destructures every component without
//! `..`, so a field that is not described does not compile.

use crate::components::{
    Arm, Competence, Experts, Fault, SapPredictor, SapTdPredictor, Selector, SpPredictor, SpTdPredictor,
    Streams, TpPiPredictor, TpPredictor, TrialPhase, TrialState,
};
use crate::model::expert::{Action, Expert};
use crate::model::improvement::ErrorWindow;
use bevy_ecs::world::{EntityRef, EntityWorldMut};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Whether a field enters the replication digest. Every field is in a snapshot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cover {
    /// In the snapshot and the digest.
    Digest,
    /// In the snapshot only (bookkeeping the digest's fields already imply,
    /// or flags of the move in progress).
    Snapshot,
}

/// What walks the fields of a replication's state, in [`describe`]'s order.
/// A writer or a digest leaves the fields as they are; a reader overwrites
/// them (and records the first bad value, see [`Visitor::invalid`]).
pub trait Visitor {
    /// A byte.
    fn u8(&mut self, x: &mut u8, cover: Cover);
    /// A 32-bit integer.
    fn u32(&mut self, x: &mut u32, cover: Cover);
    /// A 64-bit integer.
    fn u64(&mut self, x: &mut u64, cover: Cover);
    /// A boolean.
    fn bool(&mut self, x: &mut bool, cover: Cover);
    /// Floats, by their bits.
    fn f64s(&mut self, xs: &mut [f64], cover: Cover);
    /// An optional integer (the digest mixes `None` as `u64::MAX`).
    fn opt_u64(&mut self, x: &mut Option<u64>, cover: Cover);
    /// Two small integers the digest mixes as one word, `lo | hi << shift`.
    fn packed(&mut self, lo: &mut u32, hi: &mut u32, shift: u32, cover: Cover);
    /// A random stream (the digest mixes its next draw, which pins its position).
    fn stream(&mut self, rng: &mut Xoshiro256PlusPlus, cover: Cover);
    /// A value the replication already has from its init (`what`): a
    /// writer stores it, a reader checks that the stored value is the same,
    /// the digest skips it.
    fn agree(&mut self, x: u64, what: Given);
    /// A reader met a value that is out of range for `what`.
    fn invalid(&mut self, what: &str);
}

/// What a replication has from its init that a snapshot must agree with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Given {
    /// The run length, in training trials.
    RunLength,
    /// The predictor kind, as [`Predictor::kind`].
    Predictor,
    /// The bits of the predictor learning rate η_p.
    LearningRate,
}

impl Given {
    /// `x` as a person reads it, e.g. "run length 1000" or "predictor sap".
    pub fn show(self, x: u64) -> String {
        match self {
            Given::RunLength => format!("run length {x}"),
            Given::Predictor => {
                let name = Predictor::NAMES.get(x as usize).copied().unwrap_or("unknown");
                format!("predictor {name}")
            }
            Given::LearningRate => format!("predictor learning rate {}", f64::from_bits(x)),
        }
    }
}

/// The predictor component of a replication (one at most; `random` has none).
// Held by value in one transient copy of a replication (for a snapshot or a
// digest), so the size of the largest predictor costs nothing per move.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum Predictor {
    /// No predictor (`random`, lone experts).
    None,
    /// `tp`.
    Tp(TpPredictor),
    /// `tp-pi`.
    TpPi(TpPiPredictor),
    /// `sp`.
    Sp(SpPredictor),
    /// `sap`.
    Sap(SapPredictor),
    /// `sp-td`.
    SpTd(SpTdPredictor),
    /// `sap-td`.
    SapTd(SapTdPredictor),
}

impl Predictor {
    /// The names of the kinds, by [`Predictor::kind`].
    pub const NAMES: [&str; 7] = ["none", "tp", "tp-pi", "sp", "sap", "sp-td", "sap-td"];

    /// The kind's index into [`Predictor::NAMES`].
    pub fn kind(&self) -> u8 {
        match self {
            Predictor::None => 0,
            Predictor::Tp(_) => 1,
            Predictor::TpPi(_) => 2,
            Predictor::Sp(_) => 3,
            Predictor::Sap(_) => 4,
            Predictor::SpTd(_) => 5,
            Predictor::SapTd(_) => 6,
        }
    }
}

/// Every component of a replication that changes while it runs, by value
/// (its identity, selection rule and outbox come from its init and are not
/// state).
#[derive(Clone, Debug)]
pub struct ReplicationState {
    /// The arm.
    pub arm: Arm,
    /// The eight experts.
    pub experts: Experts,
    /// The selector.
    pub selector: Selector,
    /// The predictor.
    pub predictor: Predictor,
    /// The trial in progress.
    pub trial: TrialState,
    /// The competence record.
    pub competence: Competence,
    /// Both random streams.
    pub streams: Streams,
}

impl ReplicationState {
    /// A copy of the state of a replication entity.
    pub fn of(entity: EntityRef<'_>) -> Self {
        let predictor = if let Some(p) = entity.get::<TpPredictor>() {
            Predictor::Tp(p.clone())
        } else if let Some(p) = entity.get::<TpPiPredictor>() {
            Predictor::TpPi(p.clone())
        } else if let Some(p) = entity.get::<SpPredictor>() {
            Predictor::Sp(p.clone())
        } else if let Some(p) = entity.get::<SapPredictor>() {
            Predictor::Sap(p.clone())
        } else if let Some(p) = entity.get::<SpTdPredictor>() {
            Predictor::SpTd(p.clone())
        } else if let Some(p) = entity.get::<SapTdPredictor>() {
            Predictor::SapTd(p.clone())
        } else {
            Predictor::None
        };
        Self {
            arm: *entity.get::<Arm>().expect("replications have an arm"),
            experts: entity.get::<Experts>().expect("replications have experts").clone(),
            selector: *entity.get::<Selector>().expect("replications have a selector"),
            predictor,
            trial: entity.get::<TrialState>().expect("replications have a trial state").clone(),
            competence: entity.get::<Competence>().expect("replications have a competence record").clone(),
            streams: entity.get::<Streams>().expect("replications have streams").clone(),
        }
    }

    /// Writes this state into the components of `entity` (a replication
    /// spawned from the same init, so it carries the same predictor kind).
    pub fn apply(self, entity: &mut EntityWorldMut<'_>) {
        match self.predictor {
            Predictor::None => {}
            Predictor::Tp(p) => {
                entity.insert(p);
            }
            Predictor::TpPi(p) => {
                entity.insert(p);
            }
            Predictor::Sp(p) => {
                entity.insert(p);
            }
            Predictor::Sap(p) => {
                entity.insert(p);
            }
            Predictor::SpTd(p) => {
                entity.insert(p);
            }
            Predictor::SapTd(p) => {
                entity.insert(p);
            }
        }
        entity.insert((self.arm, self.experts, self.selector, self.trial, self.competence, self.streams));
    }
}

/// Walks every field of `state` in the one fixed order of snapshots and
/// digests: arm, experts, selector, predictor, trial, competence, streams.
pub fn describe<V: Visitor>(state: &mut ReplicationState, v: &mut V) {
    use Cover::{Digest as D, Snapshot as S};
    let ReplicationState { arm, experts, selector, predictor, trial, competence, streams } = state;

    let Arm { angles, elbow, hand } = arm;
    v.f64s(angles, D);
    v.f64s(elbow, D);
    v.f64s(hand, D);

    for expert in &mut experts.0 {
        let Expert { critic, actor, bias } = expert;
        v.f64s(critic, D);
        v.f64s(actor.as_flattened_mut(), D);
        v.f64s(bias, D);
    }

    // The rule comes from the init (the condition), not from the run.
    let Selector { k, rule: _ } = selector;
    v.f64s(k, D);

    describe_predictor(predictor, v);

    let TrialState {
        phase,
        task,
        moves,
        phi,
        phi_next,
        value,
        action: Action { out, noisy },
        delta,
        contact,
        touched,
        ended,
        prediction,
        error,
        trace,
        fault,
    } = trial;
    let mut code = match phase {
        TrialPhase::Between => 0,
        TrialPhase::Moving => 1,
        TrialPhase::Finished => 2,
    };
    v.u8(&mut code, S);
    *phase = match code {
        0 => TrialPhase::Between,
        1 => TrialPhase::Moving,
        2 => TrialPhase::Finished,
        _ => {
            v.invalid("trial phase");
            TrialPhase::Finished
        }
    };
    let mut task32 = u32::from(*task);
    v.packed(&mut task32, moves, 8, D);
    *task = u8::try_from(task32).unwrap_or_else(|_| {
        v.invalid("selected task");
        0
    });
    v.f64s(phi, D);
    v.f64s(phi_next, D);
    v.f64s(std::slice::from_mut(value), D);
    v.f64s(out, D);
    v.f64s(noisy, D);
    v.f64s(delta, D);
    v.bool(contact, S);
    v.bool(touched, S);
    v.bool(ended, S);
    v.f64s(std::slice::from_mut(prediction), D);
    // The readings' per-trial sums (docs/model.md §4): 0 unless a reading
    // uses them, and consumed at the trial's end, where their effect is in
    // the weights and K the digest covers.
    v.f64s(std::slice::from_mut(error), S);
    v.f64s(trace, S);
    describe_fault(fault, v);

    let Competence {
        trials_done,
        trials_target,
        moves_done,
        eval_due,
        stop_at_criterion,
        evaluations,
        performance,
        trials_to_criterion,
        first_touch,
        window_trials,
        window_prediction,
        record_digest,
        fault,
    } = competence;
    v.u64(trials_done, D);
    v.agree(*trials_target, Given::RunLength);
    v.u64(moves_done, D);
    v.bool(eval_due, S);
    v.bool(stop_at_criterion, S);
    v.u32(evaluations, S);
    v.f64s(performance, S);
    v.opt_u64(trials_to_criterion, D);
    first_touch.iter_mut().for_each(|t| v.opt_u64(t, S));
    window_trials.iter_mut().for_each(|n| v.u32(n, S));
    v.f64s(window_prediction, S);
    v.u64(record_digest, D);
    let mut at = fault.map(|(trial, _)| trial);
    let mut what = fault.map(|(_, f)| f);
    v.opt_u64(&mut at, S);
    describe_fault(&mut what, v);
    *fault = match (at, what) {
        (Some(t), Some(f)) => Some((t, f)),
        (None, None) => None,
        _ => {
            v.invalid("fault (a fault without its trial)");
            None
        }
    };

    let Streams { train, eval_key } = streams;
    v.stream(train, D);
    v.u64(eval_key, D);
}

fn describe_predictor<V: Visitor>(predictor: &mut Predictor, v: &mut V) {
    use Cover::Digest as D;
    v.agree(u64::from(predictor.kind()), Given::Predictor);
    let lr = |v: &mut V, lr: f64| v.agree(lr.to_bits(), Given::LearningRate);
    match predictor {
        Predictor::None => {}
        Predictor::Tp(TpPredictor { lr: rate, u }) => {
            lr(v, *rate);
            v.f64s(u, D);
        }
        Predictor::TpPi(TpPiPredictor { lr: rate, u, windows }) => {
            lr(v, *rate);
            v.f64s(u, D);
            windows.iter_mut().for_each(|w| describe_window(w, v));
        }
        Predictor::Sp(SpPredictor { lr: rate, w }) => {
            lr(v, *rate);
            v.f64s(w.as_flattened_mut(), D);
        }
        Predictor::Sap(SapPredictor { lr: rate, w }) => {
            lr(v, *rate);
            v.f64s(w.as_flattened_mut(), D);
        }
        Predictor::SpTd(SpTdPredictor { lr: rate, w, y }) => {
            lr(v, *rate);
            v.f64s(w.as_flattened_mut(), D);
            v.f64s(std::slice::from_mut(y), D);
        }
        Predictor::SapTd(SapTdPredictor { lr: rate, w, pending, pending_y, has_pending }) => {
            lr(v, *rate);
            v.f64s(w.as_flattened_mut(), D);
            v.f64s(pending, D);
            v.f64s(std::slice::from_mut(pending_y), D);
            v.bool(has_pending, D);
        }
    }
}

fn describe_window<V: Visitor>(w: &mut ErrorWindow, v: &mut V) {
    let (slots, head) = w.slots();
    let (mut slots, mut len, mut head) = (*slots, w.len() as u32, head as u32);
    v.f64s(&mut slots, Cover::Digest);
    v.packed(&mut len, &mut head, 32, Cover::Digest);
    match ErrorWindow::from_parts(slots, len as usize, head as usize) {
        Some(back) => *w = back,
        None => v.invalid("error window"),
    }
}

fn describe_fault<V: Visitor>(fault: &mut Option<Fault>, v: &mut V) {
    let (mut tag, mut task) = match *fault {
        None => (0, 0),
        Some(Fault::Expert(t)) => (1, t),
        Some(Fault::Selector(t)) => (2, t),
        Some(Fault::Predictor(t)) => (3, t),
    };
    v.u8(&mut tag, Cover::Snapshot);
    if tag != 0 {
        v.u8(&mut task, Cover::Snapshot);
    }
    *fault = match tag {
        0 => None,
        1 => Some(Fault::Expert(task)),
        2 => Some(Fault::Selector(task)),
        3 => Some(Fault::Predictor(task)),
        _ => {
            v.invalid("fault kind");
            None
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::components::{Model, Outbox, Signals};
    use crate::condition::Condition;
    use crate::model::random::replication_seed;
    use crate::params::Params;
    use crate::snapshot::{Decoder, Encoder, restore_replication, save_replication};
    use crate::spawn::{ReplicationInit, Role, spawn_replication};
    use crate::state_digest::replication_digest;
    use bevy_ecs::entity::Entity;
    use bevy_ecs::world::World;

    /// A world of one replication of `condition`, stepped `moves` moves
    /// (mid-trial for most counts), its outbox drained.
    fn stepped(condition: Condition, moves: u32) -> (World, Entity) {
        let mut world = World::new();
        world.insert_resource(Model::new(&Params::default()));
        world.insert_resource(Signals::default());
        let init = ReplicationInit {
            id: 0,
            seed: replication_seed(3, condition.name(), 0.05, 0),
            role: Role::Condition(condition, condition.predictor_lr(0.05)),
            trials: 100_000,
            stop_at_criterion: false,
        };
        let entity = spawn_replication(&mut world, &init);
        crate::lockstep::run_burst(&mut world, &mut crate::build_burst_schedule(), u64::from(moves));
        world.get_mut::<Outbox>(entity).expect("an outbox").0.clear();
        (world, entity)
    }

    fn snapshot(world: &World, entity: Entity) -> Vec<u8> {
        let mut e = Encoder::default();
        save_replication(world.entity(entity), &mut e);
        e.into_bytes()
    }

    /// Changes the `target`-th field [`describe`] visits and remembers
    /// whether the digest covers it.
    struct Flip {
        target: usize,
        seen: usize,
        cover: Option<Cover>,
        /// The flip made the state invalid (a fault's kind without its trial).
        invalid: bool,
    }

    impl Flip {
        fn hit(&mut self, cover: Cover) -> bool {
            let hit = self.seen == self.target;
            self.seen += 1;
            if hit {
                self.cover = Some(cover);
            }
            hit
        }
    }

    impl Visitor for Flip {
        fn u8(&mut self, x: &mut u8, cover: Cover) {
            if self.hit(cover) {
                *x ^= 1;
            }
        }
        fn u32(&mut self, x: &mut u32, cover: Cover) {
            if self.hit(cover) {
                *x ^= 1;
            }
        }
        fn u64(&mut self, x: &mut u64, cover: Cover) {
            if self.hit(cover) {
                *x ^= 1;
            }
        }
        fn bool(&mut self, x: &mut bool, cover: Cover) {
            if self.hit(cover) {
                *x = !*x;
            }
        }
        fn f64s(&mut self, xs: &mut [f64], cover: Cover) {
            if self.hit(cover) {
                let last = xs.len() - 1;
                xs[last] = f64::from_bits(xs[last].to_bits() ^ 1);
            }
        }
        fn opt_u64(&mut self, x: &mut Option<u64>, cover: Cover) {
            if self.hit(cover) {
                *x = match *x {
                    Some(_) => None,
                    None => Some(7),
                };
            }
        }
        fn packed(&mut self, lo: &mut u32, hi: &mut u32, _: u32, cover: Cover) {
            if self.hit(cover) {
                *hi ^= 1;
            }
            let _ = lo;
        }
        fn stream(&mut self, rng: &mut Xoshiro256PlusPlus, cover: Cover) {
            if self.hit(cover) {
                rand_xoshiro::rand_core::Rng::next_u64(rng);
            }
        }
        fn agree(&mut self, _: u64, _: Given) {}
        fn invalid(&mut self, _: &str) {
            self.invalid = true;
        }
    }

    #[test]
    fn every_field_is_in_the_snapshot_and_exactly_the_covered_ones_in_the_digest() {
        for condition in Condition::ALL {
            let (mut world, entity) = stepped(condition, 37);
            let (bytes, digest) = (snapshot(&world, entity), replication_digest(world.entity(entity)));
            let (mut fields, mut skipped) = (0, 0);
            loop {
                let mut state = ReplicationState::of(world.entity(entity));
                let mut flip = Flip { target: fields, seen: 0, cover: None, invalid: false };
                describe(&mut state, &mut flip);
                let Some(cover) = flip.cover else { break };
                if flip.invalid {
                    // Half of a pair that must change together (a fault's trial and kind).
                    (fields, skipped) = (fields + 1, skipped + 1);
                    continue;
                }
                let original = ReplicationState::of(world.entity(entity));
                state.apply(&mut world.entity_mut(entity));
                let changed = (snapshot(&world, entity), replication_digest(world.entity(entity)));
                assert!(changed.0 != bytes, "{condition}: field {fields} is not in the snapshot");
                assert_eq!(
                    changed.1 != digest,
                    cover == Cover::Digest,
                    "{condition}: field {fields} ({cover:?}) and the digest disagree"
                );
                original.apply(&mut world.entity_mut(entity));
                fields += 1;
            }
            assert!(fields > 40, "{condition}: only {fields} fields described");
            assert!(skipped <= 2, "{condition}: {skipped} fields could not be flipped alone");
            assert!(snapshot(&world, entity) == bytes, "{condition}: the state is back as it was");
        }
    }

    #[test]
    fn a_restored_replication_has_the_same_snapshot_and_digest() {
        for condition in Condition::ALL {
            for moves in [0, 1, 5, 203] {
                let (world, entity) = stepped(condition, moves);
                let bytes = snapshot(&world, entity);
                let (mut fresh, other) = stepped(condition, 0);
                let mut d = Decoder::new(&bytes);
                restore_replication(&mut fresh, other, &mut d).expect("a snapshot reads back");
                d.finish().expect("every byte read");
                assert!(snapshot(&fresh, other) == bytes, "{condition} after {moves} moves");
                assert_eq!(
                    replication_digest(fresh.entity(other)),
                    replication_digest(world.entity(entity)),
                    "{condition} after {moves} moves"
                );
            }
        }
    }

    #[test]
    fn a_snapshot_of_another_predictor_or_run_length_is_refused_unchanged() {
        let (world, entity) = stepped(Condition::Sap, 50);
        let bytes = snapshot(&world, entity);
        let (mut other, target) = stepped(Condition::Sp, 3);
        let before = snapshot(&other, target);
        let err = restore_replication(&mut other, target, &mut Decoder::new(&bytes)).unwrap_err();
        assert!(err.0.contains("predictor sap in the snapshot, predictor sp in the run"), "{err}");
        assert_eq!(snapshot(&other, target), before, "a refused snapshot changes nothing");
    }
}
