//! MCAP logs (docs/model.md §8): one file per replication, written while the batch
//! runs and readable without the run that made them.
//!
//! - [`channels`]: every channel's definition (topic, schema, encoding),
//!   shared by the files and the live view;
//! - [`messages`]: imsim's own channels (`/eval`, `/trial`) as serde types,
//!   with their JSON schemas from `schemas/`;
//! - [`foxglove`]: the Foxglove well-known messages (`/arm/joints`,
//!   `/arm/scene`, `/events`), protobuf;
//! - [`writer`]: [`LogSink`], the [`RecordSink`](crate::runner::batch::RecordSink)
//!   that writes the files;
//! - [`resume`]: what a checkpoint keeps of each log, rebuilding logs on
//!   resume, and [`opener`], which opens a group's logs;
//! - [`read`]: [`read_log`], which reads one back (and refuses files that are
//!   not imsim logs with one line);
//! - [`mcap_chunks`]: [`check_mcap_chunks`], whether viewers can find the recording's
//!   start in its MCAP chunk indexes.
//!
//! Time in a log is simulated time: [`EPOCH_NS`] plus 50 ms per training move.

pub mod channels;
pub mod evaluation;
pub mod foxglove;
pub mod mcap_chunks;
pub mod messages;
pub mod read;
pub mod resume;
pub mod writer;

pub use mcap_chunks::{Expected, check_mcap_chunks, read_checked};
pub use read::{ChannelSummary, LogContents, read_file, read_log, read_log_bytes, read_log_evals};
pub use resume::opener;
pub use writer::LogSink;

use crate::runner::batch::Recording;
use imsim_systems::records::EvalRecord;
use imsim_systems::spawn::ReplicationInit;
use imsim_systems::{Condition, Params};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Name of the metadata record that marks a file as an imsim log.
pub const METADATA_NAME: &str = "imsim";

/// How much a run logs.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, clap::ValueEnum, Serialize, Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum LogLevel {
    /// `/eval` and `/events` only (default).
    #[default]
    Summary,
    /// Also `/trial`: every training trial.
    Trials,
    /// Also `/arm/joints` and `/arm/scene`: every move of one trial in `--log-every`.
    Steps,
}

impl LogLevel {
    /// The level's name as the command line writes it.
    pub fn name(self) -> &'static str {
        match self {
            LogLevel::Summary => "summary",
            LogLevel::Trials => "trials",
            LogLevel::Steps => "steps",
        }
    }
}

impl std::fmt::Display for LogLevel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The records a batch must collect for a log of `level`; at `steps`, the
/// moves of one training trial in `log_every` (0 means none).
pub fn recording(level: LogLevel, log_every: u64) -> Recording {
    match level {
        LogLevel::Summary => Recording { trials: false, moves_every: 0 },
        LogLevel::Trials => Recording { trials: true, moves_every: 0 },
        LogLevel::Steps => Recording { trials: true, moves_every: log_every },
    }
}

/// Who a log belongs to: the replication's cell, index and seed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LogIdentity {
    /// The condition.
    pub condition: Condition,
    /// Predictor learning rate η_p (0 for `random`).
    pub predictor_lr: f64,
    /// Replication index within its cell.
    pub replication: u32,
    /// The replication's seed (docs/model.md §7).
    pub seed: u64,
}

impl LogIdentity {
    /// The identity of replication `init` of cell (`condition`, `lr`).
    pub fn of(condition: Condition, lr: f64, init: &ReplicationInit) -> Self {
        Self { condition, predictor_lr: lr, replication: init.id, seed: init.seed }
    }
}

/// Where the log of `id` lives under the output directory `dir`:
/// `dir/logs/<condition>/lr-<η_p>/rep-<k>.mcap`.
pub fn log_path(dir: &Path, id: &LogIdentity) -> PathBuf {
    replication_log_path(dir, id.condition, id.predictor_lr, id.replication)
}

/// Where replication `k` of cell (`condition`, `lr`) writes its log under
/// `dir` (the seed does not enter the path).
pub fn replication_log_path(dir: &Path, condition: Condition, lr: f64, k: u32) -> PathBuf {
    crate::outdir::layout::log_file(dir, condition, lr, k)
}

/// Simulated time of move 0, in ns since the Unix epoch (2023-11-14): a
/// fixed, non-zero start, since readers take `log_time` 0 for "no messages".
pub const EPOCH_NS: u64 = 1_700_000_000_000_000_000;

/// Simulated time per arm move: 50 ms.
pub const MOVE_NS: u64 = 50_000_000;

/// The simulated time after `moves` training moves, in ns since the Unix epoch.
pub fn sim_time(moves: u64) -> u64 {
    EPOCH_NS.saturating_add(moves.saturating_mul(MOVE_NS))
}

/// The training moves done at simulated time `ns` (the inverse of [`sim_time`]).
pub fn moves_at(ns: u64) -> u64 {
    ns.saturating_sub(EPOCH_NS) / MOVE_NS
}

/// Whether evaluation `e` meets the competence criterion of `params` (docs/model.md
/// §5): every learnable task at or above `evaluation.criterion`. The same
/// rule as the model's, so a log alone gives the run's trials to criterion.
pub fn meets_criterion(params: &Params, e: &EvalRecord) -> bool {
    let n = usize::from(e.n_tasks).min(params.objects.len());
    params.objects[..n]
        .iter()
        .zip(&e.performance[..n])
        .filter(|(o, _)| o.class.learnable())
        .all(|(_, &p)| p >= params.evaluation.criterion)
}

/// Trials to criterion recomputed from a replication's evaluations: the
/// trials done at the first evaluation meeting the criterion.
pub fn trials_to_criterion(params: &Params, evals: &[EvalRecord]) -> Option<u64> {
    evals.iter().find(|e| meets_criterion(params, e)).map(|e| e.trial)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_follow_condition_rate_and_index() {
        let id = LogIdentity { condition: Condition::SapTd, predictor_lr: 0.05, replication: 7, seed: 1 };
        assert_eq!(log_path(Path::new("out"), &id), PathBuf::from("out/logs/sap-td/lr-0.05/rep-7.mcap"));
        let id = LogIdentity { condition: Condition::Random, predictor_lr: 0.0, replication: 0, seed: 1 };
        assert_eq!(log_path(Path::new("d"), &id), PathBuf::from("d/logs/random/lr-0/rep-0.mcap"));
    }

    #[test]
    fn levels_ask_for_the_records_they_log() {
        assert_eq!(recording(LogLevel::Summary, 10), Recording { trials: false, moves_every: 0 });
        assert_eq!(recording(LogLevel::Trials, 10), Recording { trials: true, moves_every: 0 });
        assert_eq!(recording(LogLevel::Steps, 10), Recording { trials: true, moves_every: 10 });
    }

    #[test]
    fn sim_time_starts_above_zero_at_50_ms_per_move() {
        assert_eq!(sim_time(0), EPOCH_NS);
        assert_eq!(sim_time(3) - sim_time(1), 100_000_000);
        assert_eq!(moves_at(sim_time(123_456_789)), 123_456_789);
    }
}
