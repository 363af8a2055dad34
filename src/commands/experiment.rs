//! `imsim experiment`: every cell of an experiment file (default: the
//! paper's matrix), its per-replication and per-cell results, and Figures 3–5.

use crate::cli::ExperimentArgs;
use crate::error::Result;
use crate::experiment::file::{self, Overriding};
use crate::job::{ExperimentJob, Job};
use crate::outdir::layout;

/// Loads the experiment with the command line's overrides and starts it.
pub fn experiment(args: &ExperimentArgs) -> Result<()> {
    let overriding = Overriding {
        seed: args.seed,
        trials: args.trials,
        replications: args.replications,
        sets: args.sets.clone(),
    };
    let experiment = match (&args.file, &args.source) {
        (Some(path), Some(source)) => file::load_as(path, source, &overriding)?,
        _ => file::load(args.file.as_deref(), &overriding)?,
    };
    let out = (args.out.clone()).unwrap_or_else(|| {
        layout::default_experiment_dir(&experiment.name, experiment.seed, args.shard.map(|s| (s.k, s.n)))
    });
    let job = Job::Experiment(ExperimentJob {
        experiment,
        shard: args.shard,
        group_size: args.group_size,
        checkpoint_every: args.checkpoints.checkpoint_every,
    });
    job.start(&out, args.force, args.threads, args.checkpoints.halt_after, args.live.options().as_ref())
}
