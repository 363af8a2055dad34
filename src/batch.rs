//! A batch: one bevy world holding many replications, stepped in lockstep by
//! the step schedule until every replication has finished its run.

use bevy_ecs::entity::Entity;
use bevy_ecs::schedule::Schedule;
use bevy_ecs::world::World;
use imsim_systems::build_step_schedule;
use imsim_systems::components::{Competence, Model, Outbox, Parallelism, Signals, TrialPhase, TrialState};
use imsim_systems::digest::replication_digest;
use imsim_systems::model::MAX_TASKS;
use imsim_systems::records::{EvalRecord, MoveRecord, Record, TrialRecord};
use imsim_systems::snapshot::{
    Decoded, Decoder, Encoder, SnapshotError, restore_replication, save_replication,
};
use imsim_systems::spawn::{ReplicationInit, spawn_replication};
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
}

/// Which records beyond the evaluations a batch collects.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Recording {
    /// Every training trial.
    pub trials: bool,
    /// The moves of one training trial in this many (0: none).
    pub moves_every: u64,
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

/// Many replications in one world.
pub struct Batch {
    world: World,
    schedule: Schedule,
    entities: Vec<Entity>,
    /// Each replication's (id, seed), in batch order.
    names: Vec<(u32, u64)>,
    n_tasks: usize,
}

/// How many schedule runs pass between two progress reports.
const PROGRESS_EVERY: u64 = 256;

impl Batch {
    /// Spawns the replications, in the order given, into a new world.
    pub fn new(model: Model, inits: &[ReplicationInit], recording: Recording) -> Self {
        let mut world = World::new();
        let n_tasks = model.n_tasks;
        world.insert_resource(model);
        world.insert_resource(Signals {
            record_trials: recording.trials,
            record_moves_every: recording.moves_every,
            ..Default::default()
        });
        let threads = bevy_tasks::ComputeTaskPool::try_get().map_or(1, |p| p.thread_num());
        world.insert_resource(Parallelism::for_batch(inits.len(), threads));
        let entities = inits.iter().map(|init| spawn_replication(&mut world, init)).collect();
        let names = inits.iter().map(|i| (i.id, i.seed)).collect();
        Self { world, schedule: build_step_schedule(), entities, names, n_tasks }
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
                "the snapshot holds {n} replications, the world {}",
                inits.len()
            )));
        }
        let mut finished = 0;
        for (init, &entity) in inits.iter().zip(&batch.entities) {
            let (id, seed) = (d.u32()?, d.u64()?);
            if (id, seed) != (init.id, init.seed) {
                return Err(SnapshotError(format!(
                    "the snapshot holds replication {id} (seed {seed}) where the run has {} (seed {})",
                    init.id, init.seed
                )));
            }
            restore_replication(&mut batch.world, entity, d)?;
            let phase = batch.world.get::<TrialState>(entity).map(|t| t.phase);
            finished += u32::from(phase == Some(TrialPhase::Finished));
        }
        batch.world.resource::<Signals>().finished.store(finished, Ordering::Relaxed);
        Ok(batch)
    }

    /// Writes the state of every replication, in batch order, for
    /// [`Batch::restore`]. Call it between steps, after [`Batch::drain`].
    pub fn snapshot(&self, e: &mut Encoder) {
        e.u64(self.entities.len() as u64);
        for (&entity, &(id, seed)) in self.entities.iter().zip(&self.names) {
            e.u32(id);
            e.u64(seed);
            save_replication(self.world.entity(entity), e);
        }
    }

    /// Number of replications.
    pub fn len(&self) -> usize {
        self.entities.len()
    }

    /// Whether the batch holds no replication.
    pub fn is_empty(&self) -> bool {
        self.entities.is_empty()
    }

    /// Whether every replication has finished its run.
    pub fn is_finished(&self) -> bool {
        self.world.resource::<Signals>().finished.load(Ordering::Relaxed) as usize >= self.entities.len()
    }

    /// One schedule run: every unfinished replication makes one move.
    pub fn step(&mut self) {
        self.schedule.run(&mut self.world);
    }

    /// Moves every pending record to `sink`, replication by replication in
    /// batch order, each replication's records in the order they were made
    /// (non-decreasing simulated time).
    pub fn drain(&mut self, sink: &mut dyn RecordSink) {
        let pending = &self.world.resource::<Signals>().outbox_pending;
        if !pending.swap(false, Ordering::Relaxed) {
            return;
        }
        for (index, &entity) in self.entities.iter().enumerate() {
            let mut outbox = self.world.get_mut::<Outbox>(entity).expect("replications have an outbox");
            for r in outbox.0.drain(..) {
                match r {
                    Record::Eval(r) => sink.eval(index, &r),
                    Record::Trial(r) => sink.trial(index, &r),
                    Record::Move(r) => sink.movement(index, &r),
                }
            }
        }
    }

    /// Training trials done, summed over the batch.
    pub fn trials_done(&self) -> u64 {
        self.entities.iter().map(|&e| self.competence(e).trials_done).sum()
    }

    /// Steps until every replication has finished, draining records after
    /// every step and reporting the batch's trials done now and then.
    pub fn run(&mut self, sink: &mut dyn RecordSink, progress: &mut dyn FnMut(u64)) {
        let mut runs = 0u64;
        while !self.is_finished() {
            self.step();
            self.drain(sink);
            runs += 1;
            if runs.is_multiple_of(PROGRESS_EVERY) {
                progress(self.trials_done());
            }
        }
        progress(self.trials_done());
    }

    /// The final state of replication `index`.
    pub fn outcome(&self, index: usize) -> Outcome {
        let entity = self.entities[index];
        let c = self.competence(entity);
        let n = self.n_tasks.min(MAX_TASKS);
        debug_assert_eq!(self.world.get::<TrialState>(entity).map(|t| t.phase), Some(TrialPhase::Finished));
        Outcome {
            trials_to_criterion: c.trials_to_criterion,
            performance: c.performance[..n].to_vec(),
            trials: c.trials_done,
            moves: c.moves_done,
            evaluations: c.evaluations,
            first_touch: c.first_touch[..n].to_vec(),
            digest: replication_digest(self.world.entity(entity)),
            fault: c.fault,
        }
    }

    fn competence(&self, entity: Entity) -> &Competence {
        self.world.get::<Competence>(entity).expect("replications have a competence record")
    }

    /// The world, for tests and inspection.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The step schedule, for tests and inspection.
    pub fn schedule(&self) -> &Schedule {
        &self.schedule
    }
}
