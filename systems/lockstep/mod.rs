//! The lockstep form of a move (issue 16): while a chunk runs a burst of
//! moves, its replications inside a trial live in packets of [`L`] lanes of
//! one predictor kind, and one fused pass per packet makes the move of all
//! of them (`kernel.rs`), on the instruction set chosen at start
//! ([`Isa::current`]).
//!
//! The packets are a resource of the chunk's world, [`Packets`], present
//! only during a burst: [`begin`] lays the replications out in packets,
//! the `load` system copies a replication into its lane when its trial
//! starts (or, at a burst's first move, when it is inside one), the `step`
//! system moves every packet and copies the lanes whose trial ended back to
//! the components, and [`end`] copies every lane still inside a trial back
//! before removing the resource. Between bursts the components are the
//! whole state, exactly as the per-replication systems leave it, so
//! snapshots, digests, outcomes and checkpoints see today's state; during a
//! burst the packet is the state of a trial under way.

mod kernel;
mod packet;
#[cfg(test)]
mod tests;

use crate::components::{
    Arm, Competence, Experts, Model, Outbox, SapPredictor, SapTdPredictor, Signals, SpPredictor,
    SpTdPredictor, Streams, TrialPhase, TrialState,
};
use crate::records::MoveRecord;
use crate::simd::{Isa, L};
use bevy_ecs::prelude::*;
use packet::{Kind, Packet, Replica, bit};
use std::cell::RefCell;

/// The packets of a chunk during a burst, and the replications whose trial
/// ended in the current move (for `trial_end`).
#[derive(Resource)]
pub struct Packets {
    packets: Vec<Box<Packet>>,
    /// Replications whose trial ended with this move.
    pub(crate) ended: Vec<Entity>,
    isa: Isa,
}

thread_local! {
    /// One set of packet buffers per thread, reused by every chunk burst the
    /// thread runs (so a batch's memory does not grow by a packet copy per
    /// replication).
    static SPARE: RefCell<Option<Packets>> = const { RefCell::new(None) };
}

type ReplicaQuery<'w, 's> = Query<
    'w,
    's,
    (
        &'static mut TrialState,
        &'static mut Arm,
        &'static mut Experts,
        &'static mut Streams,
        &'static mut Competence,
        Option<&'static mut SpPredictor>,
        Option<&'static mut SapPredictor>,
        Option<&'static mut SpTdPredictor>,
        Option<&'static mut SapTdPredictor>,
    ),
>;

fn replica<'a>(q: &'a mut ReplicaQuery<'_, '_>, e: Entity) -> Option<Replica<'a>> {
    let (trial, arm, experts, streams, competence, sp, sap, sp_td, sap_td) = q.get_mut(e).ok()?;
    Some(Replica { trial, arm, experts, streams, competence, sp, sap, sp_td, sap_td })
}

/// Lays the chunk's replications out in packets (by predictor kind, then
/// position) and inserts them as the [`Packets`] resource, every lane
/// waiting for the `load` system. Call before a burst's first schedule run.
pub fn begin(world: &mut World) {
    let mut rows: Vec<(Kind, u32, Entity)> = world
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
                (true, ..) => Kind::Sp,
                (_, true, ..) => Kind::Sap,
                (_, _, true, _) => Kind::SpTd,
                (.., true) => Kind::SapTd,
                _ => Kind::None,
            };
            (kind, id.0, e)
        })
        .collect();
    rows.sort_unstable();
    let mut packets = SPARE.with(|s| s.borrow_mut().take()).unwrap_or_else(|| Packets {
        packets: Vec::new(),
        ended: Vec::new(),
        isa: Isa::current(),
    });
    packets.isa = Isa::current();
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
    packets.ended.clear();
    world.insert_resource(packets);
}

/// Copies every lane inside a trial back to its components and removes the
/// [`Packets`] resource. Call after a burst's last schedule run.
pub fn end(world: &mut World) {
    let Some(packets) = world.remove_resource::<Packets>() else {
        return;
    };
    let mut q = world.query::<(
        &mut TrialState,
        &mut Arm,
        &mut Experts,
        &mut Streams,
        &mut Competence,
        Option<&mut SpPredictor>,
        Option<&mut SapPredictor>,
        Option<&mut SpTdPredictor>,
        Option<&mut SapTdPredictor>,
    )>();
    for p in &packets.packets {
        for i in (0..L).filter(|&i| bit(p.active, i)) {
            let (trial, arm, experts, streams, competence, sp, sap, sp_td, sap_td) =
                q.get_mut(world, p.entity[i]).expect("a packet's lane is a replication");
            p.store(i, &mut Replica { trial, arm, experts, streams, competence, sp, sap, sp_td, sap_td });
        }
    }
    SPARE.with(|s| *s.borrow_mut() = Some(packets));
}

/// Copies the replications whose trial just started (or is under way at a
/// burst's start) into their lanes; marks finished ones done.
pub(crate) fn load(
    model: Res<Model>,
    signals: Res<Signals>,
    packets: Option<ResMut<Packets>>,
    mut q: ReplicaQuery,
) {
    let Some(mut packets) = packets else { return };
    for p in &mut packets.packets {
        let idle = !(p.active | p.done);
        if idle == 0 {
            continue;
        }
        for i in (0..L).filter(|&i| bit(idle, i)) {
            let Some(r) = replica(&mut q, p.entity[i]) else { continue };
            match r.trial.phase {
                TrialPhase::Moving => p.load(i, &r, &model, &signals),
                TrialPhase::Finished => p.done |= 1 << i,
                TrialPhase::Between => {}
            }
        }
    }
}

/// One move of every replication inside a trial: the fused kernel per
/// packet, then per lane the move record (when its trial is sampled) and,
/// for a trial that ended, the copy back to its components.
pub(crate) fn step(
    model: Res<Model>,
    signals: Res<Signals>,
    packets: Option<ResMut<Packets>>,
    mut q: ReplicaQuery,
    mut outboxes: Query<&mut Outbox>,
) {
    let Some(mut packets) = packets else { return };
    let Packets { packets, ended, isa } = &mut *packets;
    ended.clear();
    for p in packets.iter_mut() {
        if p.active == 0 {
            continue;
        }
        kernel::advance_on(*isa, p, &model);
        for i in (0..L).filter(|&i| bit(p.active & p.record, i)) {
            if let Ok(mut outbox) = outboxes.get_mut(p.entity[i]) {
                let record = MoveRecord {
                    trial: p.trial[i],
                    moves_total: p.moves_done[i],
                    move_in_trial: p.moves[i],
                    task: p.task[i] as u8,
                    angles: [p.angles[0].0[i], p.angles[1].0[i]],
                    elbow: [p.elbow[0].0[i], p.elbow[1].0[i]],
                    hand: [p.hand[0].0[i], p.hand[1].0[i]],
                };
                signals.record_move(&mut outbox, record);
            }
        }
        for i in (0..L).filter(|&i| bit(p.ended, i)) {
            if let Some(mut r) = replica(&mut q, p.entity[i]) {
                p.store(i, &mut r);
                ended.push(p.entity[i]);
            }
            p.active &= !(1 << i);
        }
    }
}
