//! An experiment's replications, made on demand (see [`crate::runner::inits`]).

use super::cell::Cell;
use crate::runner::inits::{CellInits, Inits};
use imsim_systems::spawn::ReplicationInit;
use std::ops::Range;

/// The replications of an experiment's cells, or a contiguous part of
/// that list: cells in order and replications by index within each; the
/// init's `id` is its index within its cell, as in `imsim run`.
#[derive(Clone, Debug)]
pub struct ExperimentInits {
    cells: Vec<Cell>,
    /// Position of each cell's first replication in the whole list.
    starts: Vec<usize>,
    master: u64,
    /// The range of the whole list held.
    range: Range<usize>,
}

impl ExperimentInits {
    /// Every replication of `cells` under master seed `master`.
    pub fn new(cells: &[Cell], master: u64) -> Self {
        let mut starts = Vec::with_capacity(cells.len());
        let mut count = 0usize;
        for c in cells {
            starts.push(count);
            count += c.replications as usize;
        }
        Self { cells: cells.to_vec(), starts, master, range: 0..count }
    }

    /// Only the replications `range` of the whole list (positions beyond
    /// its end are left out).
    pub fn within(self, range: Range<usize>) -> Self {
        let end = range.end.min(self.range.end);
        Self { range: range.start.min(end)..end, ..self }
    }

    /// The cell (its index) of the replication at `position` of the part,
    /// and the replication's init.
    pub fn cell_of(&self, position: usize) -> (usize, ReplicationInit) {
        let position = self.range.start + position;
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

    /// The indices of the cells the part has replications of.
    pub fn cells(&self) -> Range<usize> {
        if self.range.is_empty() {
            return 0..0;
        }
        let first = self.cell_of(0).0;
        first..self.cell_of(self.range.len() - 1).0 + 1
    }

    /// The part's replications in order, each with its cell's index.
    pub fn iter(&self) -> impl Iterator<Item = (usize, ReplicationInit)> + '_ {
        (0..self.count()).map(|i| self.cell_of(i))
    }
}

impl Inits for ExperimentInits {
    fn count(&self) -> usize {
        self.range.len()
    }

    fn init(&self, position: usize) -> ReplicationInit {
        self.cell_of(position).1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use imsim_systems::Condition;
    use imsim_systems::model::random::replication_seed;

    #[test]
    fn the_inits_of_a_part_are_those_of_the_whole_list() {
        let cells = [
            Cell { condition: Condition::Tp, predictor_lr: 0.05, replications: 2, trials: 10 },
            Cell { condition: Condition::Random, predictor_lr: 0.0, replications: 3, trials: 20 },
        ];
        let all = ExperimentInits::new(&cells, 3);
        assert_eq!(all.count(), 5);
        let (c, init) = all.cell_of(3);
        assert_eq!((c, init.id, init.trials), (1, 1, 20));
        assert_eq!(init.seed, replication_seed(3, "random", 0.0, 1));
        assert_eq!(all.init(3).id, 1, "index within the cell");
        assert_eq!(all.cell_of(1).0, 0);
        let some = all.clone().within(1..4);
        assert_eq!(some.count(), 3);
        assert_eq!(some.iter().collect::<Vec<_>>(), (1..4).map(|i| all.cell_of(i)).collect::<Vec<_>>());
        assert_eq!(some.cells(), 0..2);
        assert_eq!(all.clone().within(2..5).cells(), 1..2);
        assert_eq!(all.clone().within(3..3).cells(), 0..0);
        assert_eq!(all.within(4..9).count(), 1, "cut at the end of the list");
    }
}
