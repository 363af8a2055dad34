//! Jobs: the two computations imsim runs, `run` (one cell's replications)
//! and `experiment` (a matrix of cells, optionally under several model
//! variants), in the form the checkpoint manifest stores, and the one
//! lifecycle both go through: prepare the output directory, write the
//! manifest, run the replications through the runner (fresh, or from the
//! checkpoints on resume), turn an interruption or a write error into the
//! message that says how to go on, write the results, then remove the
//! checkpoints. The commands (`crate::commands`) only turn arguments into
//! a job.

pub mod experiment;
pub mod manifest;
pub mod merge;
pub mod run;
pub mod shard;

pub use experiment::ExperimentJob;
pub use run::RunJob;

use crate::checkpoint::{self, Checkpointing};
use crate::error::{Error, Result};
use crate::experiment::FIG45_TRIALS;
use crate::lock::OutputLock;
use crate::runner::Ran;
use crate::{interrupt, memory, outdir, threads};
use imsim_systems::records::EvalRecord;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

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

/// How this process executes a job. Nothing in it changes a result.
#[derive(Clone, Debug)]
pub struct Execution {
    /// The job's output directory (what `imsim resume` takes).
    pub out: PathBuf,
    /// Worker threads in use.
    pub threads: usize,
    /// Go on from the checkpoints instead of starting afresh.
    pub resume: bool,
    /// Testing: act as if SIGINT arrived once a group has made this many moves.
    pub halt_after: Option<u64>,
    /// The job's [`checkpoint::job_hash`], which every group file carries.
    pub job_hash: u64,
}

impl Job {
    /// Starts the job in `out`: refuses a job that cannot fit this
    /// machine's memory, locks `out` for this process's life (a second
    /// process gets an error naming the holder), refuses a directory holding
    /// finished results or an interrupted job (unless `force`, which clears
    /// them), writes the manifest, then executes it.
    pub fn start(
        &self,
        out: &Path,
        force: bool,
        threads: Option<u32>,
        halt_after: Option<u64>,
    ) -> Result<()> {
        self.check_memory(threads)?;
        let _lock = OutputLock::acquire(out)?;
        checkpoint::refuse_interrupted(out, force)?;
        outdir::prepare(out, self.marker(), force)?;
        if force {
            self.clear(out)?;
        }
        checkpoint::write_manifest(&checkpoint::dir_of(out), self)?;
        self.execute(&Execution::new(self, out, threads, false, halt_after))
    }

    /// Continues the job whose checkpoints are in `out`, from where each of
    /// its groups stopped: locks `out` before reading anything, validates
    /// the manifest's job as its command would have ([`manifest::read`]),
    /// and refuses one that cannot fit this machine's memory.
    pub fn resume(out: &Path, threads: Option<u32>, halt_after: Option<u64>) -> Result<()> {
        let _lock = if out.is_dir() { Some(OutputLock::acquire(out)?) } else { None };
        let job = manifest::read(out)?;
        job.check_memory(threads)?;
        job.execute(&Execution::new(&job, out, threads, true, halt_after))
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
        checkpoint::remove(&checkpoint::dir_of(&exec.out))?;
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
                memory::check(u64::from(count), 0, run.group_size, threads)
            }
            Job::Experiment(e) => {
                let experiment = &e.experiment;
                // Each replication also keeps its evaluations up to the figures' horizon.
                let every = experiment.params.evaluation.every.max(1);
                let kept = experiment
                    .cells
                    .iter()
                    .map(|c| c.trials.min(FIG45_TRIALS) / every + 1)
                    .max()
                    .unwrap_or(0);
                let kept = kept.saturating_mul(std::mem::size_of::<EvalRecord>() as u64);
                // Variants run one after the other: at most one variant's
                // replications are held at once.
                let total = shard::total(experiment);
                let count = e.shard.map_or(total, |s| s.range(total as u32).len());
                let count = count.min(experiment.total_replications());
                memory::check(count as u64, kept, e.group_size, threads)
            }
        }
    }

    /// The file whose presence marks the output directory finished.
    fn marker(&self) -> &'static str {
        match self {
            Job::Run(_) => run::MARKER,
            Job::Experiment(job) => job.marker(),
        }
    }

    /// With `--force`: removes what an earlier job left in `out` that this
    /// one would not overwrite (old logs, checkpoints, finished markers).
    fn clear(&self, out: &Path) -> Result<()> {
        checkpoint::remove(&checkpoint::dir_of(out))?;
        match self {
            Job::Run(_) => outdir::remove_dir(&out.join("logs"), "old logs"),
            Job::Experiment(job) => job.clear(out),
        }
    }
}

impl Execution {
    fn new(job: &Job, out: &Path, threads: Option<u32>, resume: bool, halt_after: Option<u64>) -> Self {
        Self {
            out: out.to_path_buf(),
            threads: threads::init(threads),
            resume,
            halt_after,
            job_hash: checkpoint::job_hash(job),
        }
    }

    /// How the replications written into `dir` checkpoint (`dir` is the
    /// job's directory, or a variant's inside it), every `every` trials.
    pub fn checkpoints(&self, dir: &Path, every: u64) -> Checkpointing {
        Checkpointing {
            dir: checkpoint::dir_of(dir),
            every,
            resume: self.resume,
            halt_after: self.halt_after,
            job: self.job_hash,
        }
    }

    /// What the runner's end means for the job: what it ran, or the error
    /// that says what was kept and how to go on.
    pub fn completed<T>(&self, ran: Result<Ran<T>>) -> Result<T> {
        let resume = format!("`imsim resume {}`", self.out.display());
        match ran {
            Ok(Ran::Done(done)) => Ok(done),
            Ok(Ran::Interrupted(signal)) => Err(Error::Interrupted {
                message: format!(
                    "interrupted by {}: every group's state is saved in {}; continue with {resume}",
                    interrupt::name(signal),
                    checkpoint::dir_of(&self.out).display(),
                ),
                signal,
            }),
            Err(e @ (Error::Output(_) | Error::Io { .. })) => Err(Error::Kept { cause: Box::new(e), resume }),
            Err(e) => Err(e),
        }
    }

    /// The closing line of a job: how much was simulated, how fast.
    pub fn throughput(&self, what: &str, moves: u64, wall: f64) -> String {
        format!(
            "{what} in {wall:.1} s on {} threads: {:.2} M training moves/s",
            self.threads,
            moves as f64 / wall.max(1e-9) / 1e6
        )
    }
}
