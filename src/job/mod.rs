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
pub mod merge;
pub mod run;
pub mod shard;

pub use experiment::ExperimentJob;
pub use run::RunJob;

use crate::checkpoint::{self, Checkpointing};
use crate::error::{Error, Result};
use crate::runner::Ran;
use crate::{interrupt, outdir, threads};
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
}

impl Job {
    /// Starts the job in `out`: refuses a directory holding finished results
    /// or an interrupted job (unless `force`, which clears them), writes the
    /// manifest, then executes it.
    pub fn start(
        &self,
        out: &Path,
        force: bool,
        threads: Option<u32>,
        halt_after: Option<u64>,
    ) -> Result<()> {
        outdir::refuse_interrupted(out, force)?;
        outdir::prepare(out, self.marker(), force)?;
        if force {
            self.clear(out)?;
        }
        checkpoint::write_manifest(&checkpoint::dir_of(out), self)?;
        self.execute(&Execution::new(out, threads, false, halt_after))
    }

    /// Continues the job whose checkpoints are in `out`, from where each of
    /// its groups stopped.
    pub fn resume(out: &Path, threads: Option<u32>, halt_after: Option<u64>) -> Result<()> {
        let job: Job = checkpoint::read_manifest(out)?;
        job.execute(&Execution::new(out, threads, true, halt_after))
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
    fn new(out: &Path, threads: Option<u32>, resume: bool, halt_after: Option<u64>) -> Self {
        Self { out: out.to_path_buf(), threads: threads::init(threads), resume, halt_after }
    }

    /// How the replications written into `dir` checkpoint (`dir` is the
    /// job's directory, or a variant's inside it), every `every` trials.
    pub fn checkpoints(&self, dir: &Path, every: u64) -> Checkpointing {
        Checkpointing {
            dir: checkpoint::dir_of(dir),
            every,
            resume: self.resume,
            halt_after: self.halt_after,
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
            Err(Error::Output(m)) => Err(Error::Output(format!(
                "{m}; the work up to each group's last checkpoint is kept: fix the cause, then {resume}"
            ))),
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
