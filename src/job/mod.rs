//! Jobs: the two computations imsim runs, `run` (one cell's replications)
//! and `experiment` (a matrix of cells, optionally under several model
//! variants), in the form the checkpoint manifest stores, and the one
//! lifecycle both go through: prepare the output directory, write the
//! manifest, run the replications through the runner (fresh, or from the
//! checkpoints on resume), turn an interruption or a write error into the
//! message that says how to go on, write the results, then remove the
//! checkpoints. The commands (`crate::commands`) only turn arguments into
//! a job.

pub mod execution;
pub mod experiment;
pub mod manifest;
pub mod merge;
pub mod run;
pub mod shard;

pub use execution::Execution;
pub use experiment::ExperimentJob;
use experiment::{Interrupted, Rerun};
pub use run::RunJob;

use crate::error::{Error, Result};
use crate::live;
use crate::outdir;
use crate::outdir::holds::Holds;
use crate::outdir::layout::{self, SHARD_JSON};
use crate::runner::checkpoint;
use crate::runner::{interrupt, memory};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Arc;

/// A resolved job: everything its results depend on, as the checkpoint
/// manifest stores it for `imsim resume`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "command", rename_all = "lowercase")]
pub enum Job {
    /// An `imsim run`.
    Run(RunJob),
    /// An `imsim experiment`.
    Experiment(ExperimentJob),
}

impl Job {
    /// Starts the job in `out`: refuses a job that cannot fit this
    /// machine's memory, locks `out` for this process's life (a second
    /// process gets an error naming the holder), refuses a directory holding
    /// finished results or an interrupted job (unless `force`, which clears
    /// them), writes the manifest, then executes it.
    ///
    /// A shard (`experiment --shard K/N`) run again is idempotent, so that
    /// any scheduler can simply re-run a task: it resumes its own
    /// interrupted checkpoint, does nothing when `out` holds it finished
    /// (the same experiment hash, K/N and imsim), and refuses anything else
    /// in `out` (another experiment's shard, another K/N) unless `force`
    /// (`ExperimentJob::rerun`).
    ///
    /// With `live`, the live view starts first, before anything is
    /// written: a replication the job does not run, an address that cannot
    /// be served, are one line of error with the directory untouched.
    pub fn start(
        &self,
        out: &Path,
        force: bool,
        threads: Option<u32>,
        halt_after: Option<u64>,
        live: Option<&live::Options>,
    ) -> Result<()> {
        let live = self.start_live(live)?;
        let mut locked = None;
        if let Job::Experiment(job) = self
            && let Some(shard) = job.shard
            && !force
        {
            let there = outdir::Locked::acquire(out)?;
            let manifest = match there.holds() {
                Holds::Interrupted { .. } => Some(Job::from_manifest(out)?),
                _ => None,
            };
            let interrupted = manifest.as_ref().map(|m| match m {
                Job::Run(_) => Interrupted::Run,
                Job::Experiment(e) => Interrupted::Experiment(e),
            });
            match (job.rerun(out, shard, interrupted, there.holds().shard())?, manifest) {
                (Rerun::Finished, _) => {
                    crate::outln!(
                        "{}: shard {shard} of this experiment is already finished ({SHARD_JSON}): nothing to do",
                        out.display()
                    );
                    return Ok(());
                }
                (Rerun::Resume, Some(interrupted)) => {
                    crate::outln!("{}: shard {shard} was interrupted: resuming it", out.display());
                    let _lock = there.into_lock();
                    return interrupted.resume_locked(out, threads, halt_after, |_| Ok(live));
                }
                // Claimed below, as for any job: what is not a shard is refused.
                _ => locked = Some(there),
            }
        }
        self.check_memory(threads)?;
        let _lock = match locked {
            Some(there) => there.claim()?,
            None => outdir::claim(out, force)?,
        };
        if force {
            outdir::clear(out)?;
        }
        checkpoint::write_manifest(&layout::checkpoint_dir(out), self)?;
        self.execute(&Execution::new(checkpoint::job_hash(self), out, threads, false, halt_after, live))
    }

    /// Checks that the job runs the replication `options` shows, then
    /// starts the live view's server.
    fn start_live(&self, options: Option<&live::Options>) -> Result<Option<Arc<live::Server>>> {
        let Some(o) = options else { return Ok(None) };
        let n = o.replication;
        let runs = match self {
            Job::Run(run) => {
                let range = run.shard.map_or(0..run.replications, |s| s.range(run.replications));
                let what = match run.shard {
                    Some(s) => format!("shard {s} runs replications {}..{}", range.start, range.end),
                    None => format!("the run has replications 0..{}", range.end),
                };
                u32::try_from(n).is_ok_and(|n| range.contains(&n)).then_some(()).ok_or(what)
            }
            Job::Experiment(e) => {
                let per = e.experiment.total_replications();
                let global = match e.shard {
                    Some(s) => shard::range(&e.experiment, s)?,
                    None => 0..shard::total(&e.experiment),
                };
                let shares = shard::shares(&e.experiment, global);
                let here =
                    usize::try_from(n).is_ok_and(|n| shares.iter().any(|s| s.replications.contains(&n)));
                let what = match e.shard {
                    Some(s) => format!(
                        "shard {s} runs {}",
                        shares
                            .iter()
                            .map(|s| format!("replications {}..{}", s.replications.start, s.replications.end))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                    None => format!("the experiment lists replications 0..{per} (cells in file order)"),
                };
                here.then_some(()).ok_or(what)
            }
        };
        runs.map_err(|what| Error::Input(format!("--live-replication {n}: out of range: {what}")))?;
        live::Server::start(o).map(|s| Some(Arc::new(s)))
    }

    /// Continues the job whose checkpoints are in `out`, from where each of
    /// its groups stopped: locks `out` before reading anything, validates
    /// the manifest's job as its command would have (`Job::from_manifest`),
    /// and refuses one that cannot fit this machine's memory; with `live`,
    /// serves the live view of the job's replication it names.
    pub fn resume(
        out: &Path,
        threads: Option<u32>,
        halt_after: Option<u64>,
        live: Option<&live::Options>,
    ) -> Result<()> {
        let _lock = if out.is_dir() { Some(outdir::lock::OutputLock::acquire(out)?) } else { None };
        Job::from_manifest(out)?.resume_locked(out, threads, halt_after, |job| job.start_live(live))
    }

    /// [`Job::resume`] of the manifest's job once the caller holds `out`'s
    /// lock; `live` starts its live view (a shard's passes the one it started).
    fn resume_locked(
        self,
        out: &Path,
        threads: Option<u32>,
        halt_after: Option<u64>,
        live: impl FnOnce(&Job) -> Result<Option<Arc<live::Server>>>,
    ) -> Result<()> {
        let hash = checkpoint::job_hash(&self);
        checkpoint::check_job_files(out, hash)?;
        self.check_memory(threads)?;
        let live = live(&self)?;
        self.execute(&Execution::new(hash, out, threads, true, halt_after, live))
    }

    /// Reads the manifest of `out`'s checkpoints and checks its job as its
    /// command would have (the parameters as a config file's, the counts and
    /// ranges as the command line's options: [`manifest`]).
    fn from_manifest(out: &Path) -> Result<Job> {
        let job: Job = checkpoint::read_manifest(out)?;
        let checked = match &job {
            Job::Run(run) => manifest::check_run(run),
            Job::Experiment(e) => manifest::check_experiment(e),
        };
        checked.map_err(|why| {
            Error::Input(format!(
                "checkpoint manifest {}: {why}; imsim never writes such a job (was the file edited?): restore it, or start over with --force",
                layout::manifest_file(&layout::checkpoint_dir(out)).display()
            ))
        })?;
        Ok(job)
    }

    /// Runs the job to its end; its checkpoints go once its results are
    /// written. Replications that stopped on a non-finite value are reported
    /// last, as the error, with every result already written.
    fn execute(&self, exec: &Execution) -> Result<()> {
        interrupt::install();
        let fault = match self {
            Job::Run(job) => job.execute(exec)?,
            Job::Experiment(job) => job.execute(exec)?,
        };
        checkpoint::remove(&layout::checkpoint_dir(&exec.out))?;
        fault.map_or(Ok(()), Err)
    }

    /// Refuses (bad input) a job that cannot fit this machine's memory on
    /// `threads` (default: all cores), before anything is written: see
    /// [`memory::check`].
    fn check_memory(&self, threads: Option<u32>) -> Result<()> {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let threads = threads.map_or(cores, |t| t as usize);
        match self {
            Job::Run(run) => {
                let count = run.shard.map_or(run.replications, |s| s.range(run.replications).len() as u32);
                memory::check(u64::from(count), run.group_size, threads)
            }
            Job::Experiment(e) => {
                let experiment = &e.experiment;
                // Variants run one after the other: at most one variant's
                // replications are held at once.
                let total = shard::total(experiment);
                let count = e.shard.map_or(total, |s| s.range(total as u32).len());
                let count = count.min(experiment.total_replications());
                memory::check(count as u64, e.group_size, threads)
            }
        }
    }
}
