//! A cell of an experiment's matrix: a condition × η_p with its
//! replications and run length.

use imsim_systems::Condition;
use serde::{Deserialize, Serialize};

/// One cell of the matrix.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// The condition.
    pub condition: Condition,
    /// Predictor learning rate η_p (0 for `random`).
    pub predictor_lr: f64,
    /// Replications.
    pub replications: u32,
    /// Training trials per replication.
    pub trials: u64,
}
