//! A batch: many replications in chunks of [`CHUNK`] (one bevy world and
//! step schedule each), stepped until every replication has finished its
//! run, with its records drained in replication order and its state
//! snapshotted for checkpoints.

use bevy_ecs::entity::Entity;
use bevy_ecs::schedule::Schedule;
use bevy_ecs::world::World;
use imsim_systems::components::{Arm, Competence, Exchange, Model, Outbox, TrialPhase, TrialState};
use imsim_systems::model::MAX_TASKS;
use imsim_systems::records::{EvalRecord, MoveRecord, Record, TrialRecord};
use imsim_systems::snapshot::{
    Decoded, Decoder, Encoder, SnapshotError, restore_replication, save_replication,
};
use imsim_systems::spawn::{ReplicationInit, spawn_replication};
use imsim_systems::state_digest::replication_digest;
use imsim_systems::{build_burst_schedule, lockstep};
use std::sync::atomic::Ordering;

/// Where drained records go, by the replication's index in the batch.
pub trait RecordSink {
    /// One evaluation of replication `index`.
    fn eval(&mut self, index: usize, record: &EvalRecord);
    /// One trial of replication `index` (only when trial records are on).
    fn trial(&mut self, index: usize, record: &TrialRecord);
    /// One move of a sampled trial of replication `index` (only when move records are on).
    fn movement(&mut self, index: usize, record: &MoveRecord) {
        let _ = (index, record);
    }
    /// The end of replication `index`'s run, once every record of it is
    /// in: the arm's final posture, after its last training move.
    fn end(&mut self, index: usize, posture: &MoveRecord) {
        let _ = (index, posture);
    }
}

/// Which records beyond the evaluations a batch collects.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Recording {
    /// Every training trial.
    pub trials: bool,
    /// The moves of one training trial in this many (0: none).
    pub moves_every: u64,
}

impl Recording {
    /// Whether the moves of 1-based trial `trial` are collected: the rule
    /// of the model's `Exchange::records_moves_of`, so a sink can tell the
    /// records a wider recording adds from those this one asks for.
    pub fn moves_of(&self, trial: u64) -> bool {
        self.moves_every > 0 && trial.is_multiple_of(self.moves_every)
    }

    /// The smallest recording holding every record of `self` and of
    /// `other`: trials if either has them, and the moves of every trial in
    /// the greatest common divisor of the two samplings (a multiple of
    /// either is a multiple of it).
    pub fn union(self, other: Recording) -> Recording {
        let (mut a, mut b) = (self.moves_every, other.moves_every);
        while b > 0 {
            (a, b) = (b, a % b);
        }
        Recording { trials: self.trials || other.trials, moves_every: a }
    }
}

/// Keeps every drained record in memory, per replication.
#[derive(Debug, Default)]
pub struct History {
    /// Evaluations per replication, in order.
    pub evals: Vec<Vec<EvalRecord>>,
    /// Trials per replication, in order.
    pub trials: Vec<Vec<TrialRecord>>,
    /// Moves of sampled trials per replication, in order.
    pub moves: Vec<Vec<MoveRecord>>,
}

impl History {
    /// An empty history for `n` replications.
    pub fn new(n: usize) -> Self {
        Self { evals: vec![Vec::new(); n], trials: vec![Vec::new(); n], moves: vec![Vec::new(); n] }
    }
}

impl RecordSink for History {
    fn eval(&mut self, index: usize, record: &EvalRecord) {
        self.evals[index].push(*record);
    }

    fn trial(&mut self, index: usize, record: &TrialRecord) {
        self.trials[index].push(*record);
    }

    fn movement(&mut self, index: usize, record: &MoveRecord) {
        self.moves[index].push(*record);
    }
}

/// The final state of one replication.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// Training trials done at the first evaluation meeting the criterion.
    pub trials_to_criterion: Option<u64>,
    /// Performance per task at the last evaluation (`n_tasks` entries).
    pub performance: Vec<f64>,
    /// Training trials done.
    pub trials: u64,
    /// Training moves simulated.
    pub moves: u64,
    /// Evaluations done.
    pub evaluations: u32,
    /// 1-based trial of the first training touch per task.
    pub first_touch: Vec<Option<u64>>,
    /// Digest of the whole final state and evaluation record.
    pub digest: u64,
    /// The 1-based trial at whose end a learned quantity was non-finite, and
    /// which (the run stopped there).
    pub fault: Option<(u64, imsim_systems::components::Fault)>,
}

/// Replications per chunk: one bevy world of this many replications is
/// about 2 MB for the largest predictor (`sap-td`), so it stays in a core's
/// L2 while every system of a move runs over it (measured fastest, see
/// docs/history.md).
pub const CHUNK: usize = 64;

/// Moves a chunk makes in a row before the next chunk's turn in
/// [`Batch::advance`] (its working set stays in cache across them). The
/// copies of each replication into and out of the lanes at a burst's edges,
/// and the lanes left idle as a packet's queue runs dry, come once a burst:
/// 256 moves took 6% less CPU than 64 in the experiment (issue 22,
/// docs/history.md). Records wait in the outboxes for a burst's end, so
/// a recording replication holds up to a burst's trials' records.
pub const BURST: u64 = 256;

/// Many replications stepped in lockstep. They live in chunks of
/// [`CHUNK`] replications, one bevy world each, so that the working set of
/// every system pass stays cache-resident whatever the batch size; on a
/// pool of several threads, chunks step side by side. A replication's bits
/// do not depend on its chunk (docs/model.md §7).
pub struct Batch {
    chunks: Vec<Chunk>,
    len: usize,
    n_tasks: usize,
}

/// One world of a batch: up to [`CHUNK`] replications and their schedule.
struct Chunk {
    world: World,
    schedule: Schedule,
    entities: Vec<Entity>,
    /// Each replication's (id, seed), in batch order.
    names: Vec<(u32, u64)>,
}

impl Chunk {
    fn new(model: Model, inits: &[ReplicationInit], recording: Recording) -> Self {
        let mut world = World::new();
        world.insert_resource(model);
        world.insert_resource(Exchange {
            record_trials: recording.trials,
            record_moves_every: recording.moves_every,
            ..Default::default()
        });
        let entities = inits.iter().map(|init| spawn_replication(&mut world, init)).collect();
        let names = inits.iter().map(|i| (i.id, i.seed)).collect();
        Self { world, schedule: build_burst_schedule(), entities, names }
    }

    fn is_finished(&self) -> bool {
        self.world.resource::<Exchange>().finished.load(Ordering::Relaxed) as usize >= self.entities.len()
    }

    /// A burst of `moves` moves (fewer for replications whose run ends):
    /// one run of the lockstep schedule, the replications inside a trial in
    /// packets (the components are the whole state outside a burst).
    fn advance(&mut self, moves: u64) {
        if self.is_finished() {
            return;
        }
        lockstep::run_burst(&mut self.world, &mut self.schedule, moves);
    }

    fn drain(&mut self, base: usize, sink: &mut dyn RecordSink) {
        let pending = &self.world.resource::<Exchange>().outbox_pending;
        if !pending.swap(false, Ordering::Relaxed) {
            return;
        }
        for (index, &entity) in self.entities.iter().enumerate() {
            let mut outbox = self.world.get_mut::<Outbox>(entity).expect("replications have an outbox");
            for r in outbox.0.drain(..) {
                match r {
                    Record::Eval(r) => sink.eval(base + index, &r),
                    Record::Trial(r) => sink.trial(base + index, &r),
                    Record::Move(r) => sink.movement(base + index, &r),
                }
            }
        }
    }
}

/// How many moves pass between two progress reports of [`Batch::run`].
const PROGRESS_EVERY: u64 = 256;

impl Batch {
    /// Spawns the replications, in the order given, into new chunks.
    pub fn new(model: Model, inits: &[ReplicationInit], recording: Recording) -> Self {
        let n_tasks = model.n_tasks;
        let chunks = inits.chunks(CHUNK).map(|c| Chunk::new(model.clone(), c, recording)).collect();
        Self { chunks, len: inits.len(), n_tasks }
    }

    /// Rebuilds a batch from a [`Batch::snapshot`] of the same replications
    /// (the same `inits`, in the same order) under the same model.
    pub fn restore(
        model: Model,
        inits: &[ReplicationInit],
        recording: Recording,
        d: &mut Decoder,
    ) -> Decoded<Self> {
        let mut batch = Self::new(model, inits, recording);
        let n = d.u64()?;
        if n != inits.len() as u64 {
            return Err(SnapshotError(format!(
                "the snapshot holds {n} replications, the batch {}",
                inits.len()
            )));
        }
        for chunk in &mut batch.chunks {
            let mut finished = 0;
            for i in 0..chunk.entities.len() {
                let ((id, seed), entity) = (chunk.names[i], chunk.entities[i]);
                let (saved_id, saved_seed) = (d.u32()?, d.u64()?);
                if (saved_id, saved_seed) != (id, seed) {
                    return Err(SnapshotError(format!(
                        "the snapshot holds replication {saved_id} (seed {saved_seed}) where the run has {id} (seed {seed})"
                    )));
                }
                restore_replication(&mut chunk.world, entity, d)?;
                let phase = chunk.world.get::<TrialState>(entity).map(|t| t.phase);
                finished += u32::from(phase == Some(TrialPhase::Finished));
            }
            chunk.world.resource::<Exchange>().finished.store(finished, Ordering::Relaxed);
        }
        Ok(batch)
    }

    /// Writes the state of every replication, in batch order, for
    /// [`Batch::restore`]. Call it between steps, after [`Batch::drain`].
    pub fn snapshot(&self, e: &mut Encoder) {
        e.u64(self.len as u64);
        for chunk in &self.chunks {
            for (&entity, &(id, seed)) in chunk.entities.iter().zip(&chunk.names) {
                e.u32(id);
                e.u64(seed);
                save_replication(chunk.world.entity(entity), e);
            }
        }
    }

    /// Sets which records the chunk holding replication `index` collects
    /// from the next move on (the others keep theirs). Records are what a
    /// replication reports, never its state: no bit of any replication
    /// depends on them.
    pub fn set_recording(&mut self, index: usize, recording: Recording) {
        if let Some(chunk) = self.chunks.get_mut(index / CHUNK) {
            let mut exchange = chunk.world.resource_mut::<Exchange>();
            exchange.record_trials = recording.trials;
            exchange.record_moves_every = recording.moves_every;
        }
    }

    /// Number of replications.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the batch holds no replication.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether every replication has finished its run.
    pub fn is_finished(&self) -> bool {
        self.chunks.iter().all(Chunk::is_finished)
    }

    /// `moves` moves of every unfinished replication (fewer for those that
    /// finish): each chunk makes up to [`BURST`] moves in a row, so its
    /// working set stays in cache; chunks step side by side on the compute
    /// pool's threads, one task each. Records wait in the outboxes for
    /// [`Batch::drain`].
    pub fn advance(&mut self, moves: u64) {
        let threads = bevy_tasks::ComputeTaskPool::try_get().map_or(1, |p| p.thread_num());
        let mut left = moves;
        while left > 0 {
            let burst = left.min(BURST);
            if threads > 1 && self.chunks.len() > 1 {
                // One task per chunk: a burst of a chunk is long (≈ 1 ms), so
                // the pool's work stealing balances chunks that evaluate.
                bevy_tasks::ComputeTaskPool::get().scope(|scope| {
                    for chunk in &mut self.chunks {
                        scope.spawn(async move { chunk.advance(burst) });
                    }
                });
            } else {
                self.chunks.iter_mut().for_each(|c| c.advance(burst));
            }
            left -= burst;
        }
    }

    /// Moves every pending record to `sink`, replication by replication in
    /// batch order, each replication's records in the order they were made
    /// (non-decreasing simulated time).
    pub fn drain(&mut self, sink: &mut dyn RecordSink) {
        for (c, chunk) in self.chunks.iter_mut().enumerate() {
            chunk.drain(c * CHUNK, sink);
        }
    }

    /// Replications that have finished their run.
    pub fn finished(&self) -> usize {
        self.chunks
            .iter()
            .map(|c| c.world.resource::<Exchange>().finished.load(Ordering::Relaxed) as usize)
            .sum()
    }

    /// Training trials done, summed over the batch.
    pub fn trials_done(&self) -> u64 {
        self.chunks.iter().flat_map(|c| c.entities.iter().map(|&e| competence(&c.world, e).trials_done)).sum()
    }

    /// Steps until every replication has finished, draining records after
    /// every burst of moves and reporting the batch's trials done now and
    /// then; at the end, [`Batch::end`].
    pub fn run(&mut self, sink: &mut dyn RecordSink, progress: &mut dyn FnMut(u64)) {
        let mut moves = 0u64;
        while !self.is_finished() {
            self.advance(BURST);
            self.drain(sink);
            moves += BURST;
            if moves.is_multiple_of(PROGRESS_EVERY) {
                progress(self.trials_done());
            }
        }
        progress(self.trials_done());
        self.end(sink);
    }

    /// Hands `sink` every replication's final [`Batch::posture`]
    /// ([`RecordSink::end`]), in batch order: call it once, when the batch
    /// has finished and its records are drained.
    pub fn end(&self, sink: &mut dyn RecordSink) {
        for i in 0..self.len {
            sink.end(i, &self.posture(i));
        }
    }

    /// The final state of replication `index`.
    pub fn outcome(&self, index: usize) -> Outcome {
        let chunk = &self.chunks[index / CHUNK];
        let (world, entity) = (&chunk.world, chunk.entities[index % CHUNK]);
        let c = competence(world, entity);
        let n = self.n_tasks.min(MAX_TASKS);
        debug_assert_eq!(world.get::<TrialState>(entity).map(|t| t.phase), Some(TrialPhase::Finished));
        Outcome {
            trials_to_criterion: c.trials_to_criterion,
            performance: c.performance[..n].to_vec(),
            trials: c.trials_done,
            moves: c.moves_done,
            evaluations: c.evaluations,
            first_touch: c.first_touch[..n].to_vec(),
            digest: replication_digest(world.entity(entity)),
            fault: c.fault,
        }
    }

    /// The arm of replication `index` after its last move so far (its last
    /// training move once it has finished: evaluations leave the arm
    /// alone), at its training trials and moves done, with its last trial's
    /// task.
    pub fn posture(&self, index: usize) -> MoveRecord {
        let chunk = &self.chunks[index / CHUNK];
        let (world, entity) = (&chunk.world, chunk.entities[index % CHUNK]);
        let c = competence(world, entity);
        let arm = world.get::<Arm>(entity).expect("replications have an arm");
        let task = world.get::<TrialState>(entity).map_or(0, |t| t.task);
        MoveRecord {
            trial: c.trials_done,
            moves_total: c.moves_done,
            move_in_trial: 0,
            task,
            angles: arm.angles,
            elbow: arm.elbow,
            hand: arm.hand,
        }
    }

    /// The world of each chunk, in batch order (for tests and inspection).
    pub fn worlds(&self) -> impl Iterator<Item = &World> {
        self.chunks.iter().map(|c| &c.world)
    }
}

fn competence(world: &World, entity: Entity) -> &Competence {
    world.get::<Competence>(entity).expect("replications have a competence record")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_union_of_recordings_holds_every_record_of_both() {
        let log = Recording { trials: false, moves_every: 1000 };
        let live = Recording { trials: true, moves_every: 16 };
        let both = log.union(live);
        assert_eq!(both, Recording { trials: true, moves_every: 8 });
        for trial in 1..5000 {
            if log.moves_of(trial) || live.moves_of(trial) {
                assert!(both.moves_of(trial), "trial {trial}");
            }
        }
        let none = Recording::default();
        assert_eq!(none.union(live), live);
        assert_eq!(log.union(none), log);
        assert_eq!(none.union(none), none);
        assert!(!none.moves_of(0) && !none.moves_of(7));
    }
}
