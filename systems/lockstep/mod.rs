//! The lockstep form (issue 16): a chunk runs a burst of moves with its
//! replications in lanes of a packet of [`L`] lanes, one packet per
//! predictor kind, and one fused pass per packet makes the move of all of
//! them (`kernel.rs`), on the instruction set chosen at start
//! ([`Isa::current`]).
//!
//! The packets are a resource of the chunk's world, [`Packets`], present
//! only during a burst: `begin` queues the replications by kind, the
//! `burst` system (one schedule run) makes every packet's moves, packet by
//! packet, copying a replication into its lane when its trial starts (or, at
//! the burst's first move, when it is inside one) and back when it ends; a
//! lane whose replication has made the burst's moves takes the next one from
//! the queue (and stops, copied back, when the queue is empty), and a
//! frozen trial (`frozen.rs`) is made without a lane; `end` removes the
//! resource. Between bursts the components are the whole state, exactly as
//! the per-replication systems leave it, so snapshots, digests, outcomes and
//! checkpoints see today's state; during a burst the packet is the state of
//! a trial under way.

mod evaluation;
mod frozen;
mod grid;
mod kernel;
mod packet;
#[cfg(test)]
mod tests;

use crate::components::{
    Arm, Competence, Exchange, Experts, Model, Outbox, SapPredictor, SapTdPredictor, Selector, SpPredictor,
    SpTdPredictor, Streams, TpPiPredictor, TpPredictor, TrialPhase, TrialState, TrialTrace,
};
use crate::evaluate::evaluate_one;
use crate::params::StartPosture;
use crate::records::MoveRecord;
use crate::select::select_one;
use crate::simd::{Isa, L};
use crate::trial_end::close;
use bevy_ecs::prelude::*;
use packet::{MovePredictor, Packet, Replica, bit};
use std::cell::RefCell;

/// The packets of a chunk during a burst: one per predictor kind, whose
/// lanes take the kind's replications in turn from its queue.
#[derive(Resource)]
pub struct Packets {
    packets: Vec<Box<Packet>>,
    /// The replications in burst order, each packet's a contiguous range.
    queue: Vec<Entity>,
    /// Each packet's range of `queue`.
    ranges: Vec<std::ops::Range<usize>>,
    /// Moves every replication makes in the burst (fewer once its run is over).
    moves: u64,
    isa: Isa,
}

/// The replications of one packet not yet in a lane.
struct Queue<'a> {
    entities: &'a [Entity],
    moves: u64,
}

impl Queue<'_> {
    /// Puts the next replications into lane `i` (free) and starts each until
    /// one is inside a trial in the lane or none is left.
    fn fill(
        &mut self,
        p: &mut Packet,
        i: usize,
        q: &mut Query<ReplicaData>,
        model: &Model,
        exchange: &Exchange,
        isa: Isa,
    ) {
        while !bit(p.active, i) && self.moves > 0 {
            let Some((&e, rest)) = self.entities.split_first() else { return };
            self.entities = rest;
            p.assign(i, e, self.moves);
            if let Some(mut r) = replica(q, e) {
                start(p, i, &mut r, model, exchange, isa);
            }
        }
    }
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
    Option<&'static mut TrialTrace>,
);

#[inline]
fn replica<'a>(q: &'a mut Query<'_, '_, ReplicaData>, e: Entity) -> Option<Replica<'a>> {
    let (trial, arm, experts, streams, competence, outbox, selector, sp, sap, sp_td, sap_td, tp, pi, trace) =
        q.get_mut(e).ok()?;
    Some(Replica {
        trial: trial.into_inner(),
        arm: arm.into_inner(),
        experts: experts.into_inner(),
        streams: streams.into_inner(),
        competence: competence.into_inner(),
        sp: sp.map(Mut::into_inner),
        sap: sap.map(Mut::into_inner),
        sp_td: sp_td.map(Mut::into_inner),
        sap_td: sap_td.map(Mut::into_inner),
        outbox: outbox.into_inner(),
        selector: selector.into_inner(),
        tp: tp.map(Mut::into_inner),
        pi: pi.map(Mut::into_inner),
        trace: trace.map(Mut::into_inner),
    })
}

/// One burst of `moves` moves of every replication of `world` (fewer for
/// those whose run ends): the replications queued by kind (`begin`), one
/// run of `schedule` (a [`crate::build_burst_schedule`]), the packets put
/// away (`end`). Outside a burst the components are the whole state.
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
        queue: Vec::new(),
        ranges: Vec::new(),
        moves,
        isa: Isa::current(),
    });
    packets.isa = Isa::current();
    packets.moves = moves;
    packets.queue.clear();
    packets.ranges.clear();
    for group in rows.chunk_by(|a, b| a.0 == b.0) {
        let used = packets.ranges.len();
        if used == packets.packets.len() {
            packets.packets.push(Packet::new(group[0].0));
        }
        packets.packets[used].reset(group[0].0);
        let start = packets.queue.len();
        packets.queue.extend(group.iter().map(|&(_, _, e)| e));
        packets.ranges.push(start..packets.queue.len());
    }
    packets.packets.truncate(packets.ranges.len());
    world.insert_resource(packets);
}

/// Removes the [`Packets`] resource, every lane already copied back (a lane
/// stops, copied back, when its replication has made the burst's moves).
fn end(world: &mut World) {
    let Some(packets) = world.remove_resource::<Packets>() else {
        return;
    };
    debug_assert!(packets.packets.iter().all(|p| p.active | p.resident == 0), "a lane was left in a packet");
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
    exchange: Res<Exchange>,
    packets: Option<ResMut<Packets>>,
    mut q: Query<ReplicaData>,
) {
    let Some(mut packets) = packets else { return };
    let Packets { packets, queue, ranges, moves, isa } = &mut *packets;
    for (p, range) in packets.iter_mut().zip(ranges.iter()) {
        let mut queue = Queue { entities: &queue[range.clone()], moves: *moves };
        for i in 0..L {
            queue.fill(p, i, &mut q, &model, &exchange, *isa);
        }
        while p.active != 0 {
            kernel::advance_on(*isa, p, &model);
            for i in (0..L).filter(|&i| bit(p.active, i)) {
                p.left[i] -= 1;
            }
            end_trials(p, &model, &exchange, &mut q, &mut queue, *isa);
        }
    }
}

/// The start of a move for lane `i`, not inside a trial in the packet: the
/// evaluation that is due, the next trial's start when the replication is
/// between trials, and the copy of its trial into the lane (a finished run
/// leaves the lane free, its expert written back). A frozen trial (`frozen.rs`) is made on the
/// components instead, as far as the lane's moves left allow, and the next
/// one started; returns whether one was (the components' φ is then newer
/// than the lane's).
fn start(
    p: &mut Packet,
    i: usize,
    r: &mut Replica<'_>,
    model: &Model,
    exchange: &Exchange,
    isa: Isa,
) -> bool {
    let mut forwarded = false;
    loop {
        between(p, i, r, model, exchange, isa);
        if r.trial.phase != TrialPhase::Moving {
            p.write_back(i, r);
            return forwarded;
        }
        if model.unreachable[r.trial.task as usize] {
            // The test reads the expert and predictor row from the components.
            p.write_back(i, r);
            if frozen::frozen(model, exchange, r) {
                let made = frozen::fast_forward(model, r, p.left[i]);
                p.left[i] -= made;
                exchange.frozen_moves.fetch_add(made, std::sync::atomic::Ordering::Relaxed);
                forwarded = true;
                if r.trial.ended {
                    let (tp, pi) = (r.tp.as_deref_mut(), r.pi.as_deref_mut());
                    let (trial, selector) = (&mut *r.trial, &mut *r.selector);
                    close(model, exchange, trial, selector, r.competence, r.outbox, true, tp, pi);
                }
                if p.left[i] == 0 {
                    return forwarded;
                }
                continue;
            }
        }
        p.load(i, r, model, exchange);
        return forwarded;
    }
}

/// The part of [`start`] before a trial moves: the evaluation that is due
/// and, between trials, the next trial's start.
fn between(p: &mut Packet, i: usize, r: &mut Replica<'_>, model: &Model, exchange: &Exchange, isa: Isa) {
    if r.competence.eval_due {
        // The evaluation reads every expert from the components.
        p.write_back(i, r);
        let task_u = r.tp.as_ref().map(|t| &t.u).or(r.pi.as_ref().map(|t| &t.u));
        let (key, index) = (r.streams.eval_key, r.competence.evaluations);
        let performance = evaluation::performances(isa, model, key, index, r.experts, r.selector);
        evaluate_one(model, exchange, r.trial, r.competence, r.outbox, r.selector, task_u, performance);
    }
    if r.trial.phase == TrialPhase::Between {
        select_one(model, exchange, r.trial, r.arm, r.competence, r.outbox, r.selector, r.streams, false);
        // A fixed start's φ(s₀) is the model's; the component's is written
        // when the lane is copied back (`Packet::store_phi`) or by a frozen
        // trial's end.
        let phi = if model.start == StartPosture::Fixed { &model.start_state.phi } else { &r.trial.phi };
        let task = r.trial.task as usize;
        r.trial.value = if bit(p.resident, i) && p.task[i] == task {
            // The resident expert, newer than its component: V(s₀) of the
            // fixed start made by the last move's walk, or its dot.
            if bit(p.start_ready, i) { p.start_value.0[i] } else { p.value_of(i, phi) }
        } else {
            r.experts.0[task].value(phi)
        };
    }
}

/// After a move: the move records of the lanes whose trial is sampled, and,
/// for each lane whose trial ended, the copy back, the trial's end and, when
/// the lane has moves left in the burst, the start of the next move (what
/// the next move would do first; at the burst's end the replication stays
/// between trials, as after the same schedule runs of the reference); a
/// lane inside a trial with no moves left is copied back and stops.
fn end_trials(
    p: &mut Packet,
    model: &Model,
    exchange: &Exchange,
    q: &mut Query<ReplicaData>,
    queue: &mut Queue<'_>,
    isa: Isa,
) {
    let due = p.active & (p.record | p.ended | !p.moves_left());
    // Every ended lane's expert as the move left it.
    let ended = p.active & p.ended;
    let finite = if ended != 0 { kernel::expert_finite(isa, p, ended) } else { 0 };
    for i in (0..L).filter(|&i| bit(due, i)) {
        end_lane(p, i, q, model, exchange, bit(finite, i), isa);
        if !bit(p.active, i) {
            queue.fill(p, i, q, model, exchange, isa);
        }
    }
}

/// [`end_trials`] for lane `i`, `expert_finite` whether its expert is.
fn end_lane(
    p: &mut Packet,
    i: usize,
    q: &mut Query<ReplicaData>,
    model: &Model,
    exchange: &Exchange,
    expert_finite: bool,
    isa: Isa,
) {
    let Some(mut r) = replica(q, p.entity[i]) else { return };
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
        exchange.record_move(r.outbox, record);
    }
    let on = p.left[i] > 0;
    if bit(p.ended, i) {
        p.store(i, &mut r, on);
        close(
            model,
            exchange,
            r.trial,
            r.selector,
            r.competence,
            r.outbox,
            expert_finite,
            r.tp.as_deref_mut(),
            r.pi.as_deref_mut(),
        );
        p.active &= !(1 << i);
        if on && !start(p, i, &mut r, model, exchange, isa) && r.trial.phase == TrialPhase::Finished {
            // The run is over: its last φ is part of its final state.
            p.store_phi(i, r.trial);
        }
    } else if !on {
        p.store(i, &mut r, false);
        p.active &= !(1 << i);
    }
}
