//! The lockstep form (issue 16): a chunk runs a burst of moves with its
//! replications in packets of [`L`] lanes of one predictor kind, and one
//! fused pass per packet makes the move of all of them (`kernel.rs`), on the
//! instruction set chosen at start ([`Isa::current`]).
//!
//! The packets are a resource of the chunk's world, [`Packets`], present
//! only during a burst: `begin` lays the replications out in packets, the
//! `burst` system (one schedule run) makes every packet's moves, packet by
//! packet, copying a replication into its lane when its trial starts (or, at
//! the burst's first move, when it is inside one) and back when it ends, and
//! `end` copies every lane still inside a trial back before removing the
//! resource. Between bursts the components are the whole state, exactly as
//! the per-replication systems leave it, so snapshots, digests, outcomes and
//! checkpoints see today's state; during a burst the packet is the state of
//! a trial under way.

mod evaluation;
mod kernel;
mod packet;
#[cfg(test)]
mod tests;

use crate::components::{
    Arm, Competence, Experts, Model, Outbox, SapPredictor, SapTdPredictor, Selector, Signals, SpPredictor,
    SpTdPredictor, Streams, TpPiPredictor, TpPredictor, TrialPhase, TrialState,
};
use crate::evaluate::evaluate_one;
use crate::records::MoveRecord;
use crate::select::select_one;
use crate::simd::{Isa, L};
use crate::trial_end::close;
use bevy_ecs::prelude::*;
use packet::{MovePredictor, Packet, Replica, bit};
use std::cell::RefCell;

/// The packets of a chunk during a burst and the burst's length.
#[derive(Resource)]
pub struct Packets {
    packets: Vec<Box<Packet>>,
    /// Moves every replication makes in the burst (fewer once its run is over).
    moves: u64,
    isa: Isa,
}

thread_local! {
    /// One set of packet buffers per thread, reused by every chunk burst the
    /// thread runs (so a batch's memory does not grow by a packet copy per
    /// replication).
    static SPARE: RefCell<Option<Packets>> = const { RefCell::new(None) };
}

/// Every component of a replication a lane reads or writes.
type ReplicaData = (
    &'static mut TrialState,
    &'static mut Arm,
    &'static mut Experts,
    &'static mut Streams,
    &'static mut Competence,
    &'static mut Outbox,
    &'static mut Selector,
    Option<&'static mut SpPredictor>,
    Option<&'static mut SapPredictor>,
    Option<&'static mut SpTdPredictor>,
    Option<&'static mut SapTdPredictor>,
    Option<&'static mut TpPredictor>,
    Option<&'static mut TpPiPredictor>,
);

fn replica<'a>(q: &'a mut Query<'_, '_, ReplicaData>, e: Entity) -> Option<Replica<'a>> {
    let (trial, arm, experts, streams, competence, outbox, selector, sp, sap, sp_td, sap_td, tp, pi) =
        q.get_mut(e).ok()?;
    Some(Replica {
        trial,
        arm,
        experts,
        streams,
        competence,
        sp,
        sap,
        sp_td,
        sap_td,
        outbox,
        selector,
        tp,
        pi,
    })
}

/// One burst of `moves` moves of every replication of `world` (fewer for
/// those whose run ends): the replications laid out in packets (`begin`),
/// one run of `schedule` (a [`crate::build_burst_schedule`]), every lane
/// written back (`end`). Outside a burst the components are the whole state.
pub fn run_burst(world: &mut World, schedule: &mut Schedule, moves: u64) {
    begin(world, moves);
    schedule.run(world);
    end(world);
}

/// Lays the chunk's replications out in packets (by predictor kind, then
/// position) and inserts them as the [`Packets`] resource of a burst of
/// `moves` moves, every lane waiting for its first move.
fn begin(world: &mut World, moves: u64) {
    let mut rows: Vec<(MovePredictor, u32, Entity)> = world
        .query::<(
            Entity,
            &crate::components::ReplicaId,
            Has<SpPredictor>,
            Has<SapPredictor>,
            Has<SpTdPredictor>,
            Has<SapTdPredictor>,
        )>()
        .iter(world)
        .map(|(e, id, sp, sap, sp_td, sap_td)| {
            let kind = match (sp, sap, sp_td, sap_td) {
                (true, ..) => MovePredictor::Sp,
                (_, true, ..) => MovePredictor::Sap,
                (_, _, true, _) => MovePredictor::SpTd,
                (.., true) => MovePredictor::SapTd,
                _ => MovePredictor::None,
            };
            (kind, id.0, e)
        })
        .collect();
    rows.sort_unstable();
    let mut packets = SPARE.with(|s| s.borrow_mut().take()).unwrap_or_else(|| Packets {
        packets: Vec::new(),
        moves,
        isa: Isa::current(),
    });
    packets.isa = Isa::current();
    packets.moves = moves;
    let mut used = 0;
    for group in rows.chunk_by(|a, b| a.0 == b.0) {
        for lanes in group.chunks(L) {
            if used == packets.packets.len() {
                packets.packets.push(Packet::new(lanes[0].0));
            }
            let p = &mut packets.packets[used];
            p.reset(lanes[0].0);
            for (i, &(_, _, e)) in lanes.iter().enumerate() {
                p.assign(i, e);
            }
            used += 1;
        }
    }
    packets.packets.truncate(used);
    world.insert_resource(packets);
}

/// Copies every lane inside a trial back to its components and removes the
/// [`Packets`] resource.
fn end(world: &mut World) {
    let Some(mut packets) = world.remove_resource::<Packets>() else {
        return;
    };
    let mut state = bevy_ecs::system::SystemState::<Query<ReplicaData>>::new(world);
    let mut q = state.get_mut(world).expect("the replication components are never borrowed here");
    for p in &mut packets.packets {
        let (active, resident) = (p.active, p.resident);
        for i in (0..L).filter(|&i| bit(active | resident, i)) {
            let mut r = replica(&mut q, p.entity[i]).expect("a packet's lane is a replication");
            if bit(active, i) {
                p.store(i, &mut r, false);
            } else {
                p.write_back(i, &mut r);
            }
        }
    }
    SPARE.with(|s| *s.borrow_mut() = Some(packets));
}

/// The burst: every packet in turn makes all the burst's moves, each move
/// the phases of the model in their order, lane by lane where they are per
/// trial: for a lane between trials, the evaluation that is due
/// (`evaluate`) and the next trial's start (`select`), then its copy into
/// the lane; the fused move of every lane inside a trial (act, sense,
/// reward, TD update, predict: `kernel.rs`); for a lane whose trial ended,
/// the copy back and the trial's end (`trial_end`). A replication goes
/// through exactly the operations of as many runs of the per-replication
/// schedule ([`crate::build_reference_schedule`]), in the same order; a
/// packet makes all its moves in a row so that its working set stays in the
/// first-level cache.
pub(crate) fn burst(
    model: Res<Model>,
    signals: Res<Signals>,
    packets: Option<ResMut<Packets>>,
    mut q: Query<ReplicaData>,
) {
    let Some(mut packets) = packets else { return };
    let Packets { packets, moves, isa } = &mut *packets;
    for p in packets.iter_mut() {
        start_trials(p, &model, &signals, &mut q, *isa);
        for m in 1..=*moves {
            if p.active == 0 {
                break;
            }
            kernel::advance_on(*isa, p, &model);
            end_trials(p, &model, &signals, &mut q, m < *moves, *isa);
        }
    }
}

/// At a burst's first move: every lane not done starts (see [`start`]).
fn start_trials(p: &mut Packet, model: &Model, signals: &Signals, q: &mut Query<ReplicaData>, isa: Isa) {
    let idle = !(p.active | p.done);
    for i in (0..L).filter(|&i| bit(idle, i)) {
        match replica(q, p.entity[i]) {
            Some(mut r) => start(p, i, &mut r, model, signals, isa),
            None => p.done |= 1 << i,
        }
    }
}

/// The start of a move for lane `i`, not inside a trial in the packet: the
/// evaluation that is due, the next trial's start when the replication is
/// between trials, and the copy of its trial into the lane; a finished run
/// makes the lane done.
fn start(p: &mut Packet, i: usize, r: &mut Replica<'_>, model: &Model, signals: &Signals, isa: Isa) {
    if r.competence.eval_due {
        // The evaluation reads every expert from the components.
        p.write_back(i, r);
        let task_u = r.tp.as_ref().map(|t| &t.u).or(r.pi.as_ref().map(|t| &t.u));
        let (key, index) = (r.streams.eval_key, r.competence.evaluations);
        let performance = evaluation::performances(isa, model, key, index, &r.experts, &r.selector);
        evaluate_one(
            model,
            signals,
            &mut r.trial,
            &mut r.competence,
            &mut r.outbox,
            &r.selector,
            task_u,
            performance,
        );
    }
    if r.trial.phase == TrialPhase::Between {
        select_one(
            model,
            signals,
            &mut r.trial,
            &mut r.arm,
            &mut r.competence,
            &mut r.outbox,
            &r.selector,
            &mut r.streams,
        );
        let task = r.trial.task as usize;
        r.trial.value = if bit(p.resident, i) && p.task[i] == task {
            // The resident expert, newer than its component.
            p.value_of(i, &r.trial.phi)
        } else {
            r.experts.0[task].value(&r.trial.phi)
        };
    }
    match r.trial.phase {
        TrialPhase::Moving => p.load(i, r, model, signals),
        _ => {
            p.write_back(i, r);
            p.done |= 1 << i;
        }
    }
}

/// After a move: the move records of the lanes whose trial is sampled, and,
/// for each lane whose trial ended, the copy back, the trial's end and, when
/// the burst goes `on`, the start of the next move (what the next move
/// would do first; at the burst's end the replication stays between trials,
/// as after the same schedule runs of the reference).
fn end_trials(
    p: &mut Packet,
    model: &Model,
    signals: &Signals,
    q: &mut Query<ReplicaData>,
    on: bool,
    isa: Isa,
) {
    let due = p.active & (p.record | p.ended);
    // Every ended lane's expert as the move left it, checked in one pass.
    let finite = if p.active & p.ended != 0 { kernel::finite_on(isa, p) } else { 0 };
    for i in (0..L).filter(|&i| bit(due, i)) {
        let Some(mut r) = replica(q, p.entity[i]) else { continue };
        if bit(p.record, i) {
            let record = MoveRecord {
                trial: p.trial[i],
                moves_total: p.moves_done[i],
                move_in_trial: p.moves[i],
                task: p.task[i] as u8,
                angles: [p.angles[0].0[i], p.angles[1].0[i]],
                elbow: [p.elbow[0].0[i], p.elbow[1].0[i]],
                hand: [p.hand[0].0[i], p.hand[1].0[i]],
            };
            signals.record_move(&mut r.outbox, record);
        }
        if bit(p.ended, i) {
            let expert_finite = bit(finite, i);
            p.store(i, &mut r, on);
            close(
                model,
                signals,
                &mut r.trial,
                &mut r.selector,
                &mut r.competence,
                &mut r.outbox,
                expert_finite,
                r.tp.as_deref_mut(),
                r.pi.as_deref_mut(),
            );
            p.active &= !(1 << i);
            if on {
                start(p, i, &mut r, model, signals, isa);
                if bit(p.done, i) {
                    // The run is over: its last φ is part of its final state.
                    p.store_phi(i, &mut r.trial);
                }
            }
        }
    }
}
