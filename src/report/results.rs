//! A run's results: one row per replication, written as `results.json` and
//! `replications.csv`, and printed as a table.

use crate::error::{Error, Result};
use crate::experiment::Experiment;
use crate::outdir::layout::REPLICATIONS_CSV;
use crate::outdir::write_atomic;
use crate::runner::batch::Outcome;
use imsim_systems::{Condition, Params};
use serde::Serialize;
use std::ops::Range;
use std::path::Path;

/// One replication's identity and final state.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReplicationResult {
    /// Condition name.
    pub condition: Condition,
    /// Predictor learning rate η_p.
    pub predictor_lr: f64,
    /// Replication index within its cell.
    pub replication: u32,
    /// The replication's seed (docs/model.md §7).
    pub seed: u64,
    /// Training trials at the first evaluation meeting the criterion, if any.
    pub trials_to_criterion: Option<u64>,
    /// Mean final performance of the learnable tasks.
    pub final_learnable_mean: f64,
    /// Final performance per task.
    pub final_performance: Vec<f64>,
    /// 1-based trial of the first touch per task.
    pub first_touch: Vec<Option<u64>>,
    /// Training trials done.
    pub trials: u64,
    /// Training moves simulated.
    pub moves: u64,
    /// Digest of the final state and evaluation record, hex.
    pub digest: String,
    /// Why the replication stopped early, if a learned quantity became non-finite.
    pub fault: Option<String>,
}

/// The rows of the replications `replications` of `experiment` (indices
/// into its inits) from their `outcomes`, in that order.
pub fn experiment_rows(
    experiment: &Experiment,
    replications: Range<usize>,
    outcomes: &[Outcome],
) -> Result<Vec<ReplicationResult>> {
    let inits = experiment.inits_within(replications)?;
    Ok(inits
        .iter()
        .zip(outcomes)
        .map(|((c, init), o)| {
            let cell = &experiment.cells[c];
            ReplicationResult::new(
                cell.condition,
                cell.predictor_lr,
                init.id,
                init.seed,
                &experiment.params,
                o,
            )
        })
        .collect())
}

impl ReplicationResult {
    /// The result of a finished replication.
    pub fn new(
        condition: Condition,
        predictor_lr: f64,
        replication: u32,
        seed: u64,
        params: &Params,
        o: &Outcome,
    ) -> Self {
        let learnable: Vec<f64> = o
            .performance
            .iter()
            .zip(&params.objects)
            .filter(|(_, obj)| obj.class.learnable())
            .map(|(p, _)| *p)
            .collect();
        Self {
            condition,
            predictor_lr,
            replication,
            seed,
            trials_to_criterion: o.trials_to_criterion,
            final_learnable_mean: learnable.iter().sum::<f64>() / learnable.len().max(1) as f64,
            final_performance: o.performance.clone(),
            first_touch: o.first_touch.clone(),
            trials: o.trials,
            moves: o.moves,
            digest: format!("{:016x}", o.digest),
            fault: o.fault.map(|(trial, what)| format!("{what} became non-finite at trial {trial}")),
        }
    }
}

/// The header of `replications.csv` for `n_tasks` tasks.
pub fn csv_header(n_tasks: usize) -> String {
    let mut cols = vec!["condition", "predictor_lr", "replication", "seed", "trials_to_criterion"]
        .into_iter()
        .map(String::from)
        .collect::<Vec<_>>();
    cols.extend((0..n_tasks).map(|t| format!("perf_{t}")));
    cols.push("final_learnable_mean".into());
    cols.push("moves".into());
    cols.push("digest".into());
    cols.push("fault".into());
    cols.join(",")
}

/// One `replications.csv` row.
pub fn csv_row(r: &ReplicationResult) -> String {
    let mut cols = vec![
        r.condition.name().to_string(),
        r.predictor_lr.to_string(),
        r.replication.to_string(),
        r.seed.to_string(),
        r.trials_to_criterion.map_or(String::new(), |t| t.to_string()),
    ];
    cols.extend(r.final_performance.iter().map(|p| p.to_string()));
    cols.push(r.final_learnable_mean.to_string());
    cols.push(r.moves.to_string());
    cols.push(r.digest.clone());
    cols.push(r.fault.clone().unwrap_or_default());
    cols.join(",")
}

/// Writes `replications.csv` for `rows` into `dir`.
pub fn write_csv(dir: &Path, rows: &[ReplicationResult], n_tasks: usize) -> Result<()> {
    let mut text = csv_header(n_tasks);
    text.push('\n');
    for r in rows {
        text.push_str(&csv_row(r));
        text.push('\n');
    }
    write_atomic(&dir.join(REPLICATIONS_CSV), text.as_bytes())
}

/// The error for replications that stopped on a non-finite value, naming
/// the first; `None` when every replication ran to its end.
pub fn fault_error(rows: &[ReplicationResult], dir: &Path) -> Option<Error> {
    let faulty: Vec<&ReplicationResult> = rows.iter().filter(|r| r.fault.is_some()).collect();
    let first = faulty.first()?;
    Some(Error::Check(format!(
        "{} of {} replications stopped early (first: {} replication {} with seed {}: {}); every row, finished or stopped, is in {}",
        faulty.len(),
        rows.len(),
        first.condition,
        first.replication,
        first.seed,
        first.fault.as_deref().unwrap_or_default(),
        dir.join(REPLICATIONS_CSV).display()
    )))
}

/// The per-replication table printed at the end of a run.
pub fn table(rows: &[ReplicationResult]) -> String {
    let n = rows.first().map_or(0, |r| r.final_performance.len());
    let mut s = format!("{:>4}  {:>20}  {:>14}", "rep", "seed", "trials to 95%");
    for t in 0..n {
        s.push_str(&format!("  {:>5}", format!("T{t}")));
    }
    s.push('\n');
    for r in rows {
        let ttc = match (&r.fault, r.trials_to_criterion) {
            (Some(_), _) => "stopped".to_string(),
            (None, Some(t)) => t.to_string(),
            (None, None) => "not reached".to_string(),
        };
        s.push_str(&format!("{:>4}  {:>20}  {:>14}", r.replication, r.seed, ttc));
        for p in &r.final_performance {
            s.push_str(&format!("  {p:>5.2}"));
        }
        s.push('\n');
    }
    let reached: Vec<u64> = rows.iter().filter_map(|r| r.trials_to_criterion).collect();
    s.push_str(&format!("reached the criterion: {} of {}", reached.len(), rows.len()));
    if !reached.is_empty() {
        let mean = reached.iter().sum::<u64>() as f64 / reached.len() as f64;
        s.push_str(&format!(" (mean {mean:.0} trials among those)"));
    }
    s.push('\n');
    s
}
