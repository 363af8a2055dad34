//! [`Rows`]: up to a row group of the evaluations table, one vector per
//! column ([`super::COLUMNS`]), filled from one replication's log at a time.

use super::columns::ROW_GROUP_ROWS;
use super::source::Entry;
use crate::error::{Error, Result};
use crate::log::LogContents;
use parquet::data_type::ByteArray;

/// Rows of the table, column by column (strings as the bytes Parquet
/// writes; a replication's are shared, not copied, between its rows).
#[derive(Debug, Default)]
pub struct Rows {
    /// `variant`.
    pub variant: Vec<ByteArray>,
    /// `condition`.
    pub condition: Vec<ByteArray>,
    /// `predictor_lr`.
    pub predictor_lr: Vec<f64>,
    /// `replication`.
    pub replication: Vec<i64>,
    /// `seed`.
    pub seed: Vec<u64>,
    /// `evaluation`.
    pub evaluation: Vec<i64>,
    /// `trial`.
    pub trial: Vec<i64>,
    /// `moves`.
    pub moves: Vec<i64>,
    /// `task`.
    pub task: Vec<i32>,
    /// `task_class`.
    pub task_class: Vec<ByteArray>,
    /// `performance`.
    pub performance: Vec<f64>,
    /// `probability`.
    pub probability: Vec<f64>,
    /// `k`.
    pub k: Vec<f64>,
    /// `share`.
    pub share: Vec<f64>,
    /// `predictor`.
    pub predictor: Vec<f64>,
}

impl Rows {
    /// Rows held.
    pub fn len(&self) -> usize {
        self.performance.len()
    }

    /// Whether it holds no row.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Empties every column, keeping their capacity.
    fn clear(&mut self) {
        self.variant.clear();
        self.condition.clear();
        self.predictor_lr.clear();
        self.replication.clear();
        self.seed.clear();
        self.evaluation.clear();
        self.trial.clear();
        self.moves.clear();
        self.task.clear();
        self.task_class.clear();
        self.performance.clear();
        self.probability.clear();
        self.k.clear();
        self.share.clear();
        self.predictor.clear();
    }

    /// Appends the rows of `log`, the log of `entry`: every evaluation in
    /// order, every task in order within it. Each time a row group is full,
    /// `full` gets it and it is emptied. A count beyond what the table's
    /// integer columns hold, or a task the configuration does not have, is
    /// an [`Error::Input`] naming the log (imsim never writes either).
    pub fn push_log(
        &mut self,
        entry: &Entry,
        log: &LogContents,
        full: &mut dyn FnMut(&Rows) -> Result<()>,
    ) -> Result<()> {
        let bad = |what: String| Error::Input(format!("{}: {what}", entry.log.display()));
        let variant = ByteArray::from(entry.variant.as_bytes());
        let condition = ByteArray::from(entry.condition.name());
        let classes: Vec<ByteArray> =
            log.params.objects.iter().map(|o| ByteArray::from(o.class.name())).collect();
        let count = |what: &str, n: u64| {
            i64::try_from(n).map_err(|_| bad(format!("{what} {n} is beyond the table's int64 columns")))
        };
        for (index, e) in log.evals.iter().enumerate() {
            let n = usize::from(e.n_tasks);
            if n > classes.len() {
                return Err(bad(format!(
                    "evaluation {index} has {n} tasks, the log's configuration {} objects",
                    classes.len()
                )));
            }
            let (evaluation, trial, moves) =
                (count("evaluation", index as u64)?, count("trial", e.trial)?, count("moves", e.moves)?);
            for (t, class) in classes.iter().enumerate().take(n) {
                self.variant.push(variant.clone());
                self.condition.push(condition.clone());
                self.predictor_lr.push(entry.predictor_lr);
                self.replication.push(i64::from(entry.replication));
                self.seed.push(entry.seed);
                self.evaluation.push(evaluation);
                self.trial.push(trial);
                self.moves.push(moves);
                self.task.push(t as i32);
                self.task_class.push(class.clone());
                self.performance.push(e.performance[t]);
                self.probability.push(e.probability[t]);
                self.k.push(e.k[t]);
                self.share.push(e.share[t]);
                self.predictor.push(e.predictor[t]);
                if self.len() == ROW_GROUP_ROWS {
                    full(self)?;
                    self.clear();
                }
            }
        }
        Ok(())
    }
}

/// Where one format's rows go, one row group at a time.
pub trait Table {
    /// Writes `rows` as the next row group.
    fn write(&mut self, rows: &Rows) -> Result<()>;
    /// Completes the file (footer, sync, rename into place).
    fn finish(self: Box<Self>) -> Result<()>;
}
