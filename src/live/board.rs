//! `/experiment/cells`: the live view's batch-wide summary of an
//! experiment (schema `schemas/imsim.ExperimentCells.json`): per cell, the
//! replications finished, the share that has reached the criterion so far
//! and the mean learnable performance at each one's latest evaluation. It
//! is kept from every group's evaluations (one in `evaluation.every`
//! trials, so a few a second per thread), and published at most
//! [`CELLS_HZ`] times a second; the latest is kept for a client that
//! subscribes later.

use crate::log::channels::{self, ChannelDef};
use crate::log::meets_criterion;
use imsim_systems::records::EvalRecord;
use imsim_systems::{Condition, Params};
use serde::{Deserialize, Serialize};
use std::ops::Range;
use std::time::{Duration, Instant};

/// The topic.
pub const CELLS_TOPIC: &str = "/experiment/cells";
/// Its schema name.
pub const CELLS_SCHEMA_NAME: &str = "imsim.ExperimentCells";
/// Its JSON schema (`schemas/imsim.ExperimentCells.json`).
pub const CELLS_SCHEMA: &str = include_str!("../../schemas/imsim.ExperimentCells.json");
/// At most this many `/experiment/cells` messages a second (and one when
/// the last replication finishes).
pub const CELLS_HZ: u32 = 4;

/// The channel's definition.
pub fn channel() -> ChannelDef {
    channels::json(CELLS_TOPIC, CELLS_SCHEMA_NAME, CELLS_SCHEMA)
}

/// One `/experiment/cells` message.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentCells {
    /// The variant running (empty without variants).
    pub variant: String,
    /// Replications run here.
    pub replications: u64,
    /// Of them, finished.
    pub done: u64,
    /// One entry per cell with replications here, in file order.
    pub cells: Vec<CellState>,
}

/// One cell of an [`ExperimentCells`] message.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellState {
    /// The condition.
    pub condition: Condition,
    /// η_p.
    pub predictor_lr: f64,
    /// Replications run here.
    pub replications: u64,
    /// Of them, evaluated at least once.
    pub evaluated: u64,
    /// Of them, finished.
    pub done: u64,
    /// Of them, at the criterion at some evaluation so far.
    pub reached: u64,
    /// `reached / replications`.
    pub reach_share: f64,
    /// Mean over the evaluated of the learnable tasks' mean performance at
    /// each one's latest evaluation.
    pub learnable_mean: f64,
    /// Mean training trials at those evaluations.
    pub trials: f64,
}

/// A cell as the board is told of it.
#[derive(Clone, Debug, PartialEq)]
pub struct BoardCell {
    /// The condition.
    pub condition: Condition,
    /// η_p.
    pub predictor_lr: f64,
    /// Its replications' positions among the run's inits (contiguous).
    pub positions: Range<usize>,
    /// Its run length in training trials.
    pub trials: u64,
}

/// What the board keeps of one replication.
#[derive(Clone, Copy, Debug, Default)]
struct Latest {
    evaluated: bool,
    learnable: f64,
    trial: u64,
    reached: bool,
    done: bool,
}

/// The cells of a variant's run and the latest evaluation of each replication.
#[derive(Debug)]
pub struct Board {
    variant: String,
    cells: Vec<BoardCell>,
    latest: Vec<Latest>,
    /// When the next message is due.
    next: Instant,
    /// Whether the message with every replication finished went out.
    final_sent: bool,
}

impl Board {
    /// An empty board for `cells` (in position order) of `variant`.
    pub fn new(variant: Option<String>, cells: Vec<BoardCell>) -> Self {
        let n = cells.iter().map(|c| c.positions.end).max().unwrap_or(0);
        Self {
            variant: variant.unwrap_or_default(),
            cells,
            latest: vec![Latest::default(); n],
            next: Instant::now(),
            final_sent: false,
        }
    }

    /// Takes the evaluation `r` of the replication at `position`.
    pub fn eval(&mut self, params: &Params, position: usize, r: &EvalRecord) {
        let c = self.cells.partition_point(|c| c.positions.end <= position);
        let (Some(cell), Some(l)) = (self.cells.get(c), self.latest.get_mut(position)) else { return };
        let n = usize::from(r.n_tasks).min(params.objects.len());
        let learnable: Vec<f64> = params.objects[..n]
            .iter()
            .zip(&r.performance[..n])
            .filter(|(o, _)| o.class.learnable())
            .map(|(_, p)| *p)
            .collect();
        l.evaluated = true;
        l.learnable = learnable.iter().sum::<f64>() / learnable.len().max(1) as f64;
        l.trial = r.trial;
        l.reached |= meets_criterion(params, r);
        l.done |= r.trial >= cell.trials;
    }

    fn all_done(&self) -> bool {
        self.latest.iter().all(|l| l.done)
    }

    /// Whether a message is due at `now`: at most [`CELLS_HZ`] a second,
    /// and once when every replication has finished.
    pub fn due(&mut self, now: Instant) -> bool {
        let last = !self.final_sent && self.all_done();
        if now < self.next && !last {
            return false;
        }
        self.final_sent |= last;
        self.next = now + Duration::from_secs(1) / CELLS_HZ;
        true
    }

    /// The summary now.
    pub fn summary(&self) -> ExperimentCells {
        let cells: Vec<CellState> = self
            .cells
            .iter()
            .map(|c| {
                let of = &self.latest[c.positions.clone()];
                let count = |f: fn(&Latest) -> bool| of.iter().filter(|l| f(l)).count() as u64;
                let evaluated = count(|l| l.evaluated);
                let mean = |f: fn(&Latest) -> f64| {
                    of.iter().filter(|l| l.evaluated).map(f).sum::<f64>() / evaluated.max(1) as f64
                };
                let reached = count(|l| l.reached);
                let replications = of.len() as u64;
                CellState {
                    condition: c.condition,
                    predictor_lr: c.predictor_lr,
                    replications,
                    evaluated,
                    done: count(|l| l.done),
                    reached,
                    reach_share: reached as f64 / replications.max(1) as f64,
                    learnable_mean: mean(|l| l.learnable),
                    trials: mean(|l| l.trial as f64),
                }
            })
            .collect();
        ExperimentCells {
            variant: self.variant.clone(),
            replications: cells.iter().map(|c| c.replications).sum(),
            done: cells.iter().map(|c| c.done).sum(),
            cells,
        }
    }

    /// The summary as the message's JSON.
    pub fn message(&self) -> Vec<u8> {
        serde_json::to_vec(&self.summary()).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use imsim_systems::model::MAX_TASKS;

    fn eval(trial: u64, performance: f64) -> EvalRecord {
        EvalRecord {
            trial,
            moves: trial * 10,
            n_tasks: 8,
            performance: [performance, performance, performance, performance, 0.0, 0.0, 0.0, 0.0],
            probability: [0.125; MAX_TASKS],
            k: [0.0; MAX_TASKS],
            share: [0.125; MAX_TASKS],
            predictor: [0.0; MAX_TASKS],
        }
    }

    #[test]
    fn the_board_counts_done_reached_and_the_latest_learnable_mean() {
        let params = Params::default();
        let cell =
            |condition, positions, trials| BoardCell { condition, predictor_lr: 0.05, positions, trials };
        let mut board =
            Board::new(None, vec![cell(Condition::Tp, 0..2, 2000), cell(Condition::SapTd, 2..5, 1000)]);
        board.eval(&params, 0, &eval(0, 0.0));
        board.eval(&params, 0, &eval(1000, 0.5));
        board.eval(&params, 1, &eval(1000, 1.0));
        board.eval(&params, 1, &eval(2000, 0.2));
        board.eval(&params, 3, &eval(1000, 0.96));
        let s = board.summary();
        assert_eq!((s.variant.as_str(), s.replications, s.done), ("", 5, 2));
        let tp = &s.cells[0];
        assert_eq!((tp.evaluated, tp.done, tp.reached), (2, 1, 1), "the criterion met once stays met");
        assert_eq!(tp.reach_share, 0.5);
        assert!((tp.learnable_mean - 0.35).abs() < 1e-12, "{}", tp.learnable_mean);
        assert_eq!(tp.trials, 1500.0);
        let td = &s.cells[1];
        assert_eq!((td.condition, td.evaluated, td.done, td.reached), (Condition::SapTd, 1, 1, 1));
        assert!((td.reach_share - 1.0 / 3.0).abs() < 1e-12);
        // At most CELLS_HZ a second, plus the one with every replication done.
        let now = Instant::now();
        assert!(board.due(now) && !board.due(now));
        for p in [0, 2, 4] {
            board.eval(&params, p, &eval(2000, 1.0));
        }
        assert!(board.due(now), "every replication finished");
        assert!(!board.due(now));
    }

    #[test]
    fn the_message_matches_its_schema() {
        let params = Params::default();
        let cell = BoardCell { condition: Condition::Random, predictor_lr: 0.0, positions: 0..3, trials: 10 };
        let mut board = Board::new(Some("rho-0.5".into()), vec![cell]);
        board.eval(&params, 1, &eval(10, 1.0));
        let msg: serde_json::Value = serde_json::from_slice(&board.message()).unwrap();
        let schema: serde_json::Value = serde_json::from_str(CELLS_SCHEMA).unwrap();
        assert_eq!(schema["title"], CELLS_SCHEMA_NAME);
        let validator = jsonschema::validator_for(&schema).unwrap();
        assert!(validator.is_valid(&msg), "{msg}");
        // Every field is required: a message without one fails.
        let mut short = msg.clone();
        short["cells"][0].as_object_mut().unwrap().remove("reach_share");
        assert!(!validator.is_valid(&short));
        let back: ExperimentCells = serde_json::from_value(msg).unwrap();
        assert_eq!(back.cells[0].done, 1);
    }
}
