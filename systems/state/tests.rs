//! Tests of the one state walk: every field in the snapshot, exactly the
//! covered ones in the digest, a restore that gives the same bits, and the
//! snapshots a replication refuses.

use super::*;
use crate::components::{Exchange, Model, Outbox};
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
    stepped_under(condition, moves, &Params::default())
}

/// [`stepped`] under `params`.
fn stepped_under(condition: Condition, moves: u32, params: &Params) -> (World, Entity) {
    let mut world = World::new();
    world.insert_resource(Model::new(params));
    world.insert_resource(Exchange::default());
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

/// Params with `predictor.target = "trial"`, under which `sp` and `sap`
/// replications carry a [`TrialTrace`].
fn trial_target() -> Params {
    let mut params = Params::default();
    params.predictor.target = crate::params::PredictorTarget::Trial;
    params
}

/// Every condition under the default params, and the two that carry a
/// trace under `predictor.target = "trial"`.
fn cases() -> Vec<(Condition, Params)> {
    let traced = [Condition::Sp, Condition::Sap].map(|c| (c, trial_target()));
    Condition::ALL.map(|c| (c, Params::default())).into_iter().chain(traced).collect()
}

#[test]
fn every_field_is_in_the_snapshot_and_exactly_the_covered_ones_in_the_digest() {
    for (condition, params) in cases() {
        let (mut world, entity) = stepped_under(condition, 37, &params);
        let traced = world.get::<TrialTrace>(entity).is_some();
        let (bytes, digest) = (snapshot(&world, entity), replication_digest(world.entity(entity)));
        let (mut fields, mut skipped) = (0, 0);
        loop {
            let mut state = ReplicationState::of(world.entity(entity));
            let mut flip = Flip { target: fields, seen: 0, cover: None, invalid: false };
            describe(&mut state, &mut flip);
            let Some(cover) = flip.cover else { break };
            if flip.invalid {
                // Half of a pair that must change together (a fault's
                // trial and kind), or the trace of a replication without one.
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
        let alone = 2 + usize::from(!traced);
        assert!(
            skipped <= alone,
            "{condition} (traced {traced}): {skipped} fields could not be flipped alone"
        );
        assert!(snapshot(&world, entity) == bytes, "{condition}: the state is back as it was");
    }
}

#[test]
fn a_restored_replication_has_the_same_snapshot_and_digest() {
    for (condition, params) in cases() {
        for moves in [0, 1, 5, 203] {
            let (world, entity) = stepped_under(condition, moves, &params);
            let bytes = snapshot(&world, entity);
            let (mut fresh, other) = stepped_under(condition, 0, &params);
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

#[test]
fn a_trace_is_saved_restored_and_refused_by_a_replication_without_one() {
    let (world, entity) = stepped_under(Condition::Sap, 5, &trial_target());
    let trace = &world.get::<TrialTrace>(entity).expect("sap under the trial target has a trace").0;
    assert!(trace.iter().any(|&x| x != 0.0), "five moves in, the trace holds their inputs");
    let bytes = snapshot(&world, entity);
    let (mut traced, t) = stepped_under(Condition::Sap, 0, &trial_target());
    restore_replication(&mut traced, t, &mut Decoder::new(&bytes)).expect("a traced snapshot reads back");
    assert_eq!(traced.get::<TrialTrace>(t).map(|x| x.0), Some(*trace));
    let (mut other, target) = stepped(Condition::Sap, 3);
    let before = snapshot(&other, target);
    let err = restore_replication(&mut other, target, &mut Decoder::new(&bytes)).unwrap_err();
    assert!(err.0.contains("trial trace of a replication that has none"), "{err}");
    assert_eq!(snapshot(&other, target), before, "a refused snapshot changes nothing");
    assert!(other.get::<TrialTrace>(target).is_none());
}
