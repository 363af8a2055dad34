//! The `experiment` job: every cell of an experiment (under each of its
//! variants, each into its own sub-directory), then the summaries and
//! figures of `crate::experiment::report`.

use super::Execution;
use crate::checkpoint;
use crate::error::{Error, Result};
use crate::experiment::cells::{CELLS_CSV, CellSummary, read_cells, table};
use crate::experiment::{self, Experiment, FIG45_TRIALS, Progress, open_logs};
use crate::results::{ReplicationResult, fault_error};
use crate::{outdir, progress, report};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// A resolved `imsim experiment`, as the checkpoint manifest stores it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExperimentJob {
    /// The experiment, every override applied.
    pub experiment: Experiment,
    /// Replications per group (a checkpoint holds whole groups).
    pub group_size: usize,
    /// `--checkpoint-every`.
    pub checkpoint_every: u64,
}

impl ExperimentJob {
    /// The file whose presence marks the experiment's directory finished.
    pub(super) fn marker(&self) -> &'static str {
        if self.experiment.variants.is_empty() { CELLS_CSV } else { report::VARIANTS }
    }

    /// With `--force`: every variant's checkpoints and finished marker go.
    pub(super) fn clear(&self, out: &Path) -> Result<()> {
        for (name, _) in self.experiment.variant_runs() {
            let dir = name.map_or_else(|| out.to_path_buf(), |n| out.join(n));
            checkpoint::remove(&checkpoint::dir_of(&dir))?;
            outdir::remove_file(&dir.join(CELLS_CSV), "old results")?;
        }
        Ok(())
    }

    /// Runs (or resumes) every variant; a variant whose `cells.csv` is
    /// written is done and is not run again on resume. Returns the error to
    /// report for replications that stopped on a non-finite value.
    pub(super) fn execute(&self, exec: &Execution) -> Result<Option<Error>> {
        let experiment = &self.experiment;
        let out = &exec.out;
        if experiment.variants.is_empty() {
            return self.run_one(experiment, out, exec).map(|(_, fault)| fault);
        }
        report::write_experiment_json(out, experiment)?;
        let mut summaries = Vec::new();
        let mut first_fault = None;
        for (name, run) in experiment.variant_runs() {
            let name = name.unwrap_or_default();
            let dir = out.join(&name);
            if exec.resume && dir.join(CELLS_CSV).exists() && !checkpoint::dir_of(&dir).exists() {
                println!("variant {name}: done before the interruption");
                summaries.push((name, read_cells(&dir.join(CELLS_CSV))?));
                continue;
            }
            println!("variant {name}:");
            outdir::prepare(&dir, CELLS_CSV, true)?;
            let (cells, fault) = self.run_one(&run, &dir, exec)?;
            checkpoint::remove(&checkpoint::dir_of(&dir))?;
            first_fault = first_fault.or(fault);
            summaries.push((name, cells));
        }
        report::write_variants(out, &summaries)?;
        println!("variants summarised in {}", out.join(report::VARIANTS).display());
        Ok(first_fault)
    }

    /// Runs one experiment without variants into `dir` and writes its
    /// report. Returns the cells and the fault error, if any.
    fn run_one(
        &self,
        experiment: &Experiment,
        dir: &Path,
        exec: &Execution,
    ) -> Result<(Vec<CellSummary>, Option<Error>)> {
        report::write_experiment_json(dir, experiment)?;
        let total = experiment.total_replications();
        let bar = progress::trials_bar(experiment.total_trials(), "experiment");
        bar.set_message(format!("0/{total} replications"));
        let start = Instant::now();
        let logs = open_logs(dir, experiment)?;
        let checkpoints = exec.checkpoints(dir, self.checkpoint_every);
        let ran = experiment::run(
            experiment,
            self.group_size,
            exec.threads,
            FIG45_TRIALS,
            Some(&*logs),
            Some(&checkpoints),
            &|p: Progress| {
                bar.set_position(p.trials);
                bar.set_message(format!("{}/{total} replications", p.replications));
            },
        );
        bar.finish_and_clear();
        let finished = exec.completed(ran)?;
        let wall = start.elapsed().as_secs_f64();

        let cells = report::write(dir, experiment, &finished.rows, &finished.evals)?;
        print!("{}", table(&cells));
        let moves = finished.rows.iter().map(|r: &ReplicationResult| r.moves).sum();
        let what = format!("{total} replications in {} cells", cells.len());
        println!("{}", exec.throughput(&what, moves, wall));
        println!("results written to {}", dir.display());
        Ok((cells, fault_error(&finished.rows, dir)))
    }
}
