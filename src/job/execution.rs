//! How this process executes a job: its output directory, threads, fresh or
//! resumed, and what the runner's end means for it. Nothing here changes a
//! result.

use crate::error::{Error, Result};
use crate::live;
use crate::outdir::layout;
use crate::runner::checkpoint::Checkpointing;
use crate::runner::{Ran, interrupt, threads};
use std::path::{Path, PathBuf};
use std::sync::Arc;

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
    /// The job's [`crate::runner::checkpoint::job_hash`], which every group file carries.
    pub job_hash: u64,
    /// The live view (`--live`), serving while the job runs.
    pub live: Option<Arc<live::Server>>,
}

impl Execution {
    /// How this process executes a job whose [`crate::runner::checkpoint::job_hash`] is
    /// `job_hash` in `out`.
    pub fn new(
        job_hash: u64,
        out: &Path,
        threads: Option<u32>,
        resume: bool,
        halt_after: Option<u64>,
        live: Option<Arc<live::Server>>,
    ) -> Self {
        Self { out: out.to_path_buf(), threads: threads::init(threads), resume, halt_after, job_hash, live }
    }

    /// How the replications written into `dir` checkpoint (`dir` is the
    /// job's directory, or a variant's inside it), every `every` trials.
    pub fn checkpoints(&self, dir: &Path, every: u64) -> Checkpointing {
        Checkpointing {
            dir: layout::checkpoint_dir(dir),
            every,
            resume: self.resume,
            halt_after: self.halt_after,
            job: self.job_hash,
        }
    }

    /// What the runner's end means for the job: what it ran, or the error
    /// that says what was kept and how to go on.
    /// `dir` is where the run wrote (the job's directory, or a variant's),
    /// whose checkpoints the message names.
    pub fn completed<T>(&self, ran: Result<Ran<T>>, dir: &Path) -> Result<T> {
        let resume = format!("`imsim resume {}`", self.out.display());
        match ran {
            Ok(Ran::Done(done)) => Ok(done),
            Ok(Ran::Interrupted(signal)) => Err(Error::Interrupted {
                message: format!(
                    "interrupted by {}: every group's state is saved in {}; continue with {resume}",
                    interrupt::name(signal),
                    layout::checkpoint_dir(dir).display(),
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
