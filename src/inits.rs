//! The replications of a run, made on demand: the runner asks for the inits
//! of one world at a time, so a run of millions of replications never holds
//! all their inits at once (4,294,967,295 of them would be 172 GB).

use crate::experiment::Cell;
use imsim_systems::Condition;
use imsim_systems::model::random::replication_seed;
use imsim_systems::spawn::{ReplicationInit, Role};
use std::ops::Range;

/// An ordered set of replications, by position in the run.
pub trait Inits: Sync {
    /// How many replications.
    fn count(&self) -> usize;
    /// The init of the replication at `position` (< [`Inits::count`]).
    fn init(&self, position: usize) -> ReplicationInit;
    /// The inits of the replications at `positions`, in order.
    fn range(&self, positions: Range<usize>) -> Vec<ReplicationInit> {
        positions.map(|i| self.init(i)).collect()
    }
}

impl Inits for [ReplicationInit] {
    fn count(&self) -> usize {
        self.len()
    }

    fn init(&self, position: usize) -> ReplicationInit {
        self[position]
    }
}

impl Inits for Vec<ReplicationInit> {
    fn count(&self) -> usize {
        self.len()
    }

    fn init(&self, position: usize) -> ReplicationInit {
        self[position]
    }
}

/// Replications `indices` of one cell (condition, η_p) under a master
/// seed, each seeded by its index as `imsim run` seeds it (SPEC §7); the
/// init's `id` is its index within the cell.
#[derive(Clone, Debug, PartialEq)]
pub struct CellInits {
    /// The condition.
    pub condition: Condition,
    /// η_p (0 for a condition without predictor).
    pub predictor_lr: f64,
    /// Training trials per replication.
    pub trials: u64,
    /// The master seed.
    pub master: u64,
    /// The replication indices, e.g. one shard of the cell.
    pub indices: Range<u32>,
}

impl Inits for CellInits {
    fn count(&self) -> usize {
        self.indices.len()
    }

    fn init(&self, position: usize) -> ReplicationInit {
        let k = self.indices.start + position as u32;
        ReplicationInit {
            id: k,
            seed: replication_seed(self.master, self.condition.name(), self.predictor_lr, k),
            role: Role::Condition(self.condition, self.predictor_lr),
            trials: self.trials,
            stop_at_criterion: false,
        }
    }
}

/// Every replication of an experiment's cells, cells in order and
/// replications by index within each; the init's `id` is its
/// experiment-wide position (see [`ExperimentInits::cell_of`] for the cell and index).
#[derive(Clone, Debug)]
pub struct ExperimentInits {
    cells: Vec<Cell>,
    /// Position of each cell's first replication.
    starts: Vec<usize>,
    master: u64,
    count: usize,
}

impl ExperimentInits {
    /// The replications of `cells` under master seed `master`.
    pub fn new(cells: &[Cell], master: u64) -> Self {
        let mut starts = Vec::with_capacity(cells.len());
        let mut count = 0usize;
        for c in cells {
            starts.push(count);
            count += c.replications as usize;
        }
        Self { cells: cells.to_vec(), starts, master, count }
    }

    /// The cell (its index) of the replication at `position`, and the
    /// replication's init with its index within the cell as `id`.
    pub fn cell_of(&self, position: usize) -> (usize, ReplicationInit) {
        let c = self.starts.partition_point(|&s| s <= position) - 1;
        let cell = &self.cells[c];
        let one = CellInits {
            condition: cell.condition,
            predictor_lr: cell.predictor_lr,
            trials: cell.trials,
            master: self.master,
            indices: 0..cell.replications,
        };
        (c, one.init(position - self.starts[c]))
    }
}

impl Inits for ExperimentInits {
    fn count(&self) -> usize {
        self.count
    }

    fn init(&self, position: usize) -> ReplicationInit {
        ReplicationInit { id: position as u32, ..self.cell_of(position).1 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn made_on_demand_they_are_the_inits_of_a_whole_list() {
        let cell =
            CellInits { condition: Condition::Tp, predictor_lr: 0.05, trials: 7, master: 3, indices: 2..5 };
        let made = cell.range(0..3);
        assert_eq!(made.iter().map(|i| i.id).collect::<Vec<_>>(), [2, 3, 4]);
        assert_eq!(made[1].seed, replication_seed(3, "tp", 0.05, 3));
        let cells = [
            Cell { condition: Condition::Tp, predictor_lr: 0.05, replications: 2, trials: 10 },
            Cell { condition: Condition::Random, predictor_lr: 0.0, replications: 3, trials: 20 },
        ];
        let all = ExperimentInits::new(&cells, 3);
        assert_eq!(all.count(), 5);
        let (c, init) = all.cell_of(3);
        assert_eq!((c, init.id, init.trials), (1, 1, 20));
        assert_eq!(init.seed, replication_seed(3, "random", 0.0, 1));
        assert_eq!(all.init(3).id, 3, "experiment-wide position");
        assert_eq!(all.cell_of(1).0, 0);
    }
}
