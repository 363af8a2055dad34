//! Watching a run while it goes (the live view of `--live`, `crate::live`):
//! a [`Watch`] sees a copy of every evaluation of every group and every
//! record of one chosen replication, and only reads.
//!
//! The watched replication may need records its log does not (moves and
//! trials at `--log summary`). The chunk holding it then collects the union
//! of both ([`Recording::union`]; records are what a replication reports,
//! never its state), and [`Tee`] hands the group's own sink exactly the
//! records the run's plan asks for, in the same order, so every file the
//! run writes is the same with a watch or without one.

use crate::runner::batch::{RecordSink, Recording};
use imsim_systems::records::{EvalRecord, MoveRecord, TrialRecord};

/// What watches a run: called from the worker threads, so it is shared.
pub trait Watch: Sync {
    /// The watched replication, if the run holds it: its position among
    /// the run's inits.
    fn watched(&self) -> Option<usize>;
    /// Whether the watched replication's sink waits for the wall clock
    /// (`--live-pace`): the runner then gives it a group and a thread of
    /// its own, so that no other replication waits with it.
    fn paced(&self) -> bool;
    /// An evaluation of the replication at `position` among the run's
    /// inits, from the thread of its group.
    fn eval(&self, position: usize, record: &EvalRecord);
    /// The sink of the watched replication's own records, made by its group
    /// when the group starts and used by that group's thread alone.
    fn sink(&self) -> Box<dyn WatchSink + '_>;
}

/// The records of the watched replication.
pub trait WatchSink {
    /// The records the watched replication's chunk must collect now on top
    /// of the plan's (asked between bursts of moves).
    fn recording(&self) -> Recording;
    /// One evaluation.
    fn eval(&mut self, record: &EvalRecord);
    /// One training trial.
    fn trial(&mut self, record: &TrialRecord);
    /// One move of a sampled training trial.
    fn movement(&mut self, record: &MoveRecord);
}

/// A group's drain with a watch: the group's sink gets the records of
/// `plan` (and no record a wider recording of the watched chunk adds); the
/// watch gets every evaluation, and the watched replication's sink every
/// record of it.
pub struct Tee<'a> {
    /// The group's own sink (its logs).
    pub sink: &'a mut dyn RecordSink,
    /// The records the run collects for `sink`.
    pub plan: Recording,
    /// The group's first position among the run's inits.
    pub base: usize,
    /// The watch.
    pub watch: &'a dyn Watch,
    /// The watched replication's index in the group and its sink, when the
    /// group holds it.
    pub watched: Option<(usize, &'a mut dyn WatchSink)>,
}

impl Tee<'_> {
    fn of(&mut self, index: usize) -> Option<&mut dyn WatchSink> {
        match &mut self.watched {
            Some((i, sink)) if *i == index => Some(&mut **sink),
            _ => None,
        }
    }
}

impl RecordSink for Tee<'_> {
    fn eval(&mut self, index: usize, record: &EvalRecord) {
        self.sink.eval(index, record);
        self.watch.eval(self.base + index, record);
        if let Some(w) = self.of(index) {
            w.eval(record);
        }
    }

    fn trial(&mut self, index: usize, record: &TrialRecord) {
        if self.plan.trials {
            self.sink.trial(index, record);
        }
        if let Some(w) = self.of(index) {
            w.trial(record);
        }
    }

    fn movement(&mut self, index: usize, record: &MoveRecord) {
        if self.plan.moves_of(record.trial) {
            self.sink.movement(index, record);
        }
        if let Some(w) = self.of(index) {
            w.movement(record);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runner::batch::History;
    use std::sync::Mutex;

    /// Remembers what it was handed.
    #[derive(Default)]
    struct Seen {
        evals: Mutex<Vec<(usize, u64)>>,
    }

    impl Watch for Seen {
        fn watched(&self) -> Option<usize> {
            Some(5)
        }
        fn paced(&self) -> bool {
            false
        }
        fn eval(&self, position: usize, record: &EvalRecord) {
            self.evals.lock().unwrap().push((position, record.trial));
        }
        fn sink(&self) -> Box<dyn WatchSink + '_> {
            Box::new(Moves::default())
        }
    }

    #[derive(Default)]
    struct Moves(Vec<u64>, Vec<u64>);

    impl WatchSink for Moves {
        fn recording(&self) -> Recording {
            Recording { trials: true, moves_every: 1 }
        }
        fn eval(&mut self, _: &EvalRecord) {}
        fn trial(&mut self, r: &TrialRecord) {
            self.0.push(r.trial);
        }
        fn movement(&mut self, r: &MoveRecord) {
            self.1.push(r.trial);
        }
    }

    #[test]
    fn the_groups_sink_gets_the_plans_records_and_the_watch_the_rest() {
        let watch = Seen::default();
        let mut history = History::new(2);
        let mut moves = Moves::default();
        let plan = Recording { trials: false, moves_every: 4 };
        let mut tee =
            Tee { sink: &mut history, plan, base: 4, watch: &watch, watched: Some((1, &mut moves)) };
        let eval = EvalRecord {
            trial: 10,
            moves: 0,
            n_tasks: 1,
            performance: [0.0; 8],
            probability: [0.0; 8],
            k: [0.0; 8],
            share: [0.0; 8],
            predictor: [0.0; 8],
        };
        let trial = |t| TrialRecord {
            trial: t,
            moves_total: 0,
            task: 0,
            touched: false,
            moves: 1,
            prediction: 0.0,
            reinforcement: 0.0,
        };
        let movement = |t| MoveRecord {
            trial: t,
            moves_total: 0,
            move_in_trial: 0,
            task: 0,
            angles: [0.0; 2],
            elbow: [0.0; 2],
            hand: [0.0; 2],
        };
        for index in 0..2 {
            tee.eval(index, &eval);
            for t in 1..=8 {
                tee.trial(index, &trial(t));
                tee.movement(index, &movement(t));
            }
        }
        assert_eq!(history.evals.iter().map(Vec::len).collect::<Vec<_>>(), [1, 1]);
        assert!(history.trials.iter().all(Vec::is_empty), "the plan has no trials");
        let sampled: Vec<Vec<u64>> =
            history.moves.iter().map(|m| m.iter().map(|r| r.trial).collect()).collect();
        assert_eq!(sampled, [vec![4, 8], vec![4, 8]], "the plan's sampling, nothing more");
        assert_eq!(moves.0, (1..=8).collect::<Vec<_>>(), "the watched replication's every trial");
        assert_eq!(moves.1, (1..=8).collect::<Vec<_>>());
        assert_eq!(*watch.evals.lock().unwrap(), [(4, 10), (5, 10)], "positions in the run");
    }
}
