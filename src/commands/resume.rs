//! `imsim resume DIR`: continues an interrupted `run` or `experiment` from
//! the checkpoints in `DIR/checkpoint/`, with the job its manifest holds.

use crate::cli::ResumeArgs;
use crate::error::Result;
use crate::job::Job;

/// Continues the job in `args.dir` where its groups stopped, with the live
/// view if asked for.
pub fn resume(args: &ResumeArgs) -> Result<()> {
    super::must_exist(&args.dir)?;
    Job::resume(&args.dir, args.threads, args.halt_after, args.live.options().as_ref())
}
