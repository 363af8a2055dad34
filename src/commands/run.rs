//! `imsim run`: one cell's replications (or one `--shard` part of them).

use crate::cli::RunArgs;
use crate::config;
use crate::error::{Error, Result};
use crate::job::{Job, RunJob};
use crate::outdir::layout;
use imsim_systems::params::check_predictor_lr;

/// Resolves the arguments into a [`RunJob`] and starts it.
pub fn run(args: &RunArgs) -> Result<()> {
    let params = config::load(args.model.config.as_deref(), &args.model.sets)?;
    let condition = args.condition;
    let lr = args.predictor_lr.unwrap_or(params.predictor.lr);
    check_predictor_lr("--predictor-lr", lr).map_err(Error::Input)?;
    // −0 is 0: the same seeds, results and directory.
    let lr = if lr == 0.0 { 0.0 } else { condition.predictor_lr(lr) };
    if let Some(s) = args.shard {
        s.check("--shard", Some(u64::from(args.replications))).map_err(Error::Input)?;
    }
    let out = (args.out.clone()).unwrap_or_else(|| {
        layout::default_run_dir(condition, lr, args.model.seed, args.shard.map(|s| (s.k, s.n)))
    });
    let job = Job::Run(RunJob {
        condition,
        predictor_lr: lr,
        replications: args.replications,
        trials: args.trials,
        shard: args.shard,
        master_seed: args.model.seed,
        params,
        log: args.log,
        log_every: args.log_every,
        group_size: args.model.group_size,
        checkpoint_every: args.checkpoints.checkpoint_every,
    });
    job.start(&out, args.force, args.model.threads, args.checkpoints.halt_after, args.live.options().as_ref())
}
