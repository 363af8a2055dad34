//! The replications of a run, made on demand: the runner asks for the inits
//! of one group at a time, so a run of millions of replications never holds
//! all their inits at once (4,294,967,295 of them would be 172 GB). An
//! experiment's are `crate::experiment::inits::ExperimentInits`.

use imsim_systems::Condition;
use imsim_systems::spawn::{ReplicationInit, cell_init};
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
/// seed, each seeded by its index ([`cell_init`]); the init's `id` is its
/// index within the cell.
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
        cell_init(self.condition, self.predictor_lr, k, self.trials, self.master)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use imsim_systems::model::random::replication_seed;

    #[test]
    fn made_on_demand_they_are_the_inits_of_a_whole_list() {
        let cell =
            CellInits { condition: Condition::Tp, predictor_lr: 0.05, trials: 7, master: 3, indices: 2..5 };
        let made = cell.range(0..3);
        assert_eq!(made.iter().map(|i| i.id).collect::<Vec<_>>(), [2, 3, 4]);
        assert_eq!(made[1].seed, replication_seed(3, "tp", 0.05, 3));
        assert_eq!(cell.count(), 3);
    }
}
