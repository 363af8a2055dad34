//! `imsim run`: one condition, many replications, in one batch.

use crate::checkpoint::{self, Checkpointing};
use crate::cli::{RunArgs, Shard};
use crate::commands::resume::Job;
use crate::error::{Error, Result};
use crate::inits::{CellInits, Inits};
use crate::lock::OutputLock;
use crate::log::{LogIdentity, LogLevel, LogSink, recording};
use crate::results::{ReplicationResult, fault_error, prepare_out_dir, table, write_atomic, write_csv};
use crate::runner::{self, Plan, Ran};
use crate::{config, interrupt, memory, progress, threads};
use imsim_systems::components::Model;
use imsim_systems::params::{MAX_PREDICTOR_LR, short_number};
use imsim_systems::snapshot::Decoder;
use imsim_systems::spawn::ReplicationInit;
use imsim_systems::{Condition, Params};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What `results.json` holds: the resolved run and its replications.
#[derive(Serialize)]
struct RunFile<'a> {
    imsim_version: &'static str,
    command: &'static str,
    condition: Condition,
    predictor_lr: f64,
    master_seed: u64,
    trials: u64,
    params: &'a Params,
    replications: &'a [ReplicationResult],
}

/// A resolved `imsim run`: everything its results depend on, and how it
/// logs and checkpoints. Stored in the checkpoint manifest for `imsim resume`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunJob {
    /// The condition.
    pub condition: Condition,
    /// Predictor learning rate η_p (0 for a condition without predictor).
    pub predictor_lr: f64,
    /// Replications.
    pub replications: u32,
    /// Training trials per replication.
    pub trials: u64,
    /// The part of the replications this run does (all when `None`).
    pub shard: Option<Shard>,
    /// Master seed.
    pub master_seed: u64,
    /// The resolved model configuration.
    pub params: Params,
    /// Log level.
    pub log: LogLevel,
    /// `--log-every`.
    pub log_every: u64,
    /// Replications per world (a checkpoint holds whole worlds).
    pub world_size: usize,
    /// `--checkpoint-every`.
    pub checkpoint_every: u64,
}

/// Runs the batch, prints the table and writes `results.json` and `replications.csv`.
pub fn run(args: &RunArgs) -> Result<()> {
    let params = config::load(args.model.config.as_deref(), &args.model.sets)?;
    let condition = args.condition;
    let lr = predictor_lr(condition, args.predictor_lr.unwrap_or(params.predictor.lr))?;
    if let Some(s) = args.shard
        && s.n > args.replications
    {
        return Err(Error::Input(format!(
            "--shard {}/{}: {} parts of {} replications would leave some empty; use at most {} parts",
            s.k, s.n, s.n, args.replications, args.replications
        )));
    }
    let part = args.shard.map_or(String::new(), |s| format!("-shard-{}-of-{}", s.k, s.n));
    let out = args.out.clone().unwrap_or_else(|| {
        let lr = crate::paths::number(lr);
        PathBuf::from(format!("out/run-{condition}-lr-{lr}-seed-{}{part}", args.model.seed))
    });
    let job = RunJob {
        condition,
        predictor_lr: lr,
        replications: args.replications,
        trials: args.trials,
        shard: args.shard,
        master_seed: args.model.seed,
        params,
        log: args.log,
        log_every: args.log_every,
        world_size: args.model.world_size,
        checkpoint_every: args.checkpoints.checkpoint_every,
    };
    memory::check_job(&Job::Run(job.clone()), args.model.threads)?;
    let _lock = OutputLock::acquire(&out)?;
    prepare_out_dir(&out, "results.json", args.force)?;
    refuse_interrupted(&out, args.force)?;
    if args.force {
        remove_old(&out.join("logs"))?;
        checkpoint::remove(&checkpoint::dir_of(&out))?;
    }
    checkpoint::write_manifest(&checkpoint::dir_of(&out), &Job::Run(job.clone()))?;
    execute(&job, &out, args.model.threads, false, args.checkpoints.halt_after)
}

/// A directory holding an interrupted run is refused without `--force`:
/// the user probably wants `imsim resume`.
pub fn refuse_interrupted(out: &Path, force: bool) -> Result<()> {
    if !force && checkpoint::manifest_file(&checkpoint::dir_of(out)).exists() {
        return Err(Error::Input(format!(
            "{} holds an interrupted run; continue it with `imsim resume {}`, or pass --force to start over",
            out.display(),
            out.display()
        )));
    }
    Ok(())
}

/// Runs (or, with `resume`, continues from the checkpoints in `out`) a
/// resolved run and writes its results; the checkpoints go once the results
/// are written.
pub fn execute(
    job: &RunJob,
    out: &Path,
    threads: Option<u32>,
    resume: bool,
    halt_after: Option<u64>,
) -> Result<()> {
    let threads = threads::init(threads);
    let (condition, lr, params) = (job.condition, job.predictor_lr, &job.params);
    let indices = job.shard.map_or(0..job.replications, |s| s.range(job.replications));
    let inits =
        CellInits { condition, predictor_lr: lr, trials: job.trials, master: job.master_seed, indices };
    // Each world opens the logs of its own replications (so at most
    // world size × threads files are open at once) and closes them when done.
    LogSink::check(out, job.log, job.log_every, &[(condition, lr)])?;
    let plan = Plan { world_size: job.world_size, threads, recording: recording(job.log, job.log_every) };
    let checkpoints = Checkpointing {
        dir: checkpoint::dir_of(out),
        every: job.checkpoint_every,
        resume,
        halt_after,
        job: checkpoint::job_hash(&Job::Run(job.clone())),
    };
    let bar = progress::trials_bar(job.trials.saturating_mul(inits.count() as u64), condition.name());
    let start = Instant::now();
    let make_sink = |r: std::ops::Range<usize>, saved: Option<&mut Decoder>| {
        let ids = identities(condition, lr, &inits.range(r));
        match saved {
            None => LogSink::create(out, params, job.log, job.log_every, ids),
            Some(d) => LogSink::resume(out, params, job.log, job.log_every, ids, d),
        }
    };
    interrupt::install();
    let ran = runner::run(&Model::new(params), &inits, plan, Some(&checkpoints), make_sink, &|d| bar.inc(d));
    bar.finish_and_clear();
    let outcomes = match ran.map_err(|e| kept(e, out))? {
        Ran::Done(outcomes, _) => outcomes,
        Ran::Interrupted(signal) => return Err(interrupted(signal, out)),
    };
    let wall = start.elapsed().as_secs_f64();

    let rows: Vec<ReplicationResult> = (0..inits.count())
        .zip(&outcomes)
        .map(|(i, o)| {
            let init = inits.init(i);
            ReplicationResult::new(condition, lr, init.id, init.seed, params, o)
        })
        .collect();
    // The results are written before anything is printed (stdout may be closed).
    let file = RunFile {
        imsim_version: env!("CARGO_PKG_VERSION"),
        command: "run",
        condition,
        predictor_lr: lr,
        master_seed: job.master_seed,
        trials: job.trials,
        params,
        replications: &rows,
    };
    let json =
        serde_json::to_vec_pretty(&file).map_err(|e| Error::Output(format!("cannot encode results: {e}")))?;
    write_csv(out, &rows, params.objects.len())?;
    write_atomic(&out.join("results.json"), &json)?;
    checkpoint::remove(&checkpoint::dir_of(out))?;
    crate::out!("{}", table(&rows));
    let steps: u64 = rows.iter().map(|r| r.steps).sum();
    crate::outln!(
        "{} replications × {} trials of {condition} (η_p = {lr}) in {wall:.1} s on {threads} threads: {:.2} M training moves/s",
        rows.len(),
        job.trials,
        steps as f64 / wall.max(1e-9) / 1e6
    );
    crate::outln!(
        "results written to {} (logs at level {} under {})",
        out.display(),
        job.log,
        out.join("logs").display()
    );
    fault_error(&rows, out).map_or(Ok(()), Err)
}

/// The error of an interrupted run: what happened and how to go on.
pub fn interrupted(signal: i32, out: &Path) -> Error {
    Error::Interrupted {
        message: format!(
            "interrupted by {}: every world's state is saved in {}; continue with `imsim resume {}`",
            interrupt::name(signal),
            checkpoint::dir_of(out).display(),
            out.display()
        ),
        signal,
    }
}

/// A write error during a run, with what was kept and how to go on.
pub fn kept(e: Error, out: &Path) -> Error {
    match e {
        Error::Output(m) => Error::Output(format!(
            "{m}; the work up to each world's last checkpoint is kept: fix the cause, then `imsim resume {}`",
            out.display()
        )),
        e => e,
    }
}

/// The log identities of a cell's replications, in batch order.
pub fn identities(condition: Condition, lr: f64, inits: &[ReplicationInit]) -> Vec<LogIdentity> {
    inits
        .iter()
        .map(|i| LogIdentity { condition, predictor_lr: lr, replication: i.id, seed: i.seed })
        .collect()
}

/// With `--force`, the logs of an earlier run go first, so no stale
/// replication's log survives next to the new ones.
fn remove_old(logs: &Path) -> Result<()> {
    match std::fs::remove_dir_all(logs) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(Error::Output(format!("cannot remove old logs {}: {e}", logs.display()))),
    }
}

/// The inits of one cell's replications, seeded by (condition, η_p, index, master).
pub fn cell_inits(
    condition: Condition,
    lr: f64,
    replications: u32,
    trials: u64,
    master: u64,
) -> Vec<ReplicationInit> {
    CellInits { condition, predictor_lr: lr, trials, master, indices: 0..replications }
        .range(0..replications as usize)
}

/// η_p as the run uses it: validated, and 0 for a condition without predictor.
fn predictor_lr(condition: Condition, lr: f64) -> Result<f64> {
    if !lr.is_finite() || lr < 0.0 {
        return Err(Error::Input(format!("--predictor-lr must be a finite number >= 0, got {lr}")));
    }
    if lr > MAX_PREDICTOR_LR {
        return Err(Error::Input(format!(
            "--predictor-lr must be in [0, {MAX_PREDICTOR_LR}], got {}",
            short_number(lr)
        )));
    }
    // −0 is 0: the same seeds, results and directory.
    Ok(if condition.has_predictor() && lr != 0.0 { lr } else { 0.0 })
}
