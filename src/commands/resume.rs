//! `imsim resume DIR`: continues an interrupted `run` or `experiment` from
//! the checkpoints in `DIR/checkpoint/`, with the job its manifest holds.

use crate::cli::ResumeArgs;
use crate::commands::experiment::ExperimentJob;
use crate::commands::run::RunJob;
use crate::error::Result;
use crate::lock::OutputLock;
use serde::{Deserialize, Serialize};

/// What a checkpoint manifest says to run again.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "command", rename_all = "lowercase")]
pub enum Job {
    /// An `imsim run`.
    Run(RunJob),
    /// An `imsim experiment`.
    Experiment(ExperimentJob),
}

/// Reads the manifest and continues the job where its worlds stopped.
pub fn resume(args: &ResumeArgs) -> Result<()> {
    // Locked before anything is read: a second resume of the same directory is refused.
    let _lock = if args.dir.is_dir() { Some(OutputLock::acquire(&args.dir)?) } else { None };
    let job = crate::manifest::read(&args.dir)?;
    crate::memory::check_job(&job, args.threads)?;
    match job {
        Job::Run(job) => crate::commands::run::execute(&job, &args.dir, args.threads, true, args.halt_after),
        Job::Experiment(job) => {
            crate::commands::experiment::execute(&job, &args.dir, args.threads, true, args.halt_after)
        }
    }
}
