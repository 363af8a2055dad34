//! `imsim run`: one condition, many replications, in one batch.

use crate::cli::RunArgs;
use crate::error::{Error, Result};
use crate::log::{LogIdentity, LogSink, recording};
use crate::results::{ReplicationResult, fault_error, prepare_out_dir, table, write_atomic, write_csv};
use crate::runner::{self, Plan};
use crate::{config, progress, threads};
use imsim_systems::components::Model;
use imsim_systems::model::random::replication_seed;
use imsim_systems::spawn::{ReplicationInit, Role};
use imsim_systems::{Condition, Params};
use serde::Serialize;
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

/// Runs the batch, prints the table and writes `results.json` and `replications.csv`.
pub fn run(args: &RunArgs) -> Result<()> {
    let params = config::load(args.model.config.as_deref(), &args.model.sets)?;
    let condition = args.condition;
    let lr = predictor_lr(condition, args.predictor_lr.unwrap_or(params.predictor.lr))?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("out/run-{condition}-lr-{lr}-seed-{}", args.model.seed)));
    prepare_out_dir(&out, "results.json", args.force)?;
    let threads = threads::init(args.model.threads);

    let inits = cell_inits(condition, lr, args.replications, args.trials, args.model.seed);
    if args.force {
        remove_old_logs(&out)?;
    }
    // Each world opens the logs of its own replications (so at most
    // world size × threads files are open at once) and closes them below.
    let ids = identities(condition, lr, &inits);
    LogSink::check(&out, &params, args.log, args.log_every, &ids)?;
    let plan =
        Plan { world_size: args.model.world_size, threads, recording: recording(args.log, args.log_every) };
    let bar = progress::trials_bar(args.trials * u64::from(args.replications), condition.name());
    let start = Instant::now();
    let make_sink = |r: std::ops::Range<usize>| {
        LogSink::create(&out, &params, args.log, args.log_every, ids[r].to_vec())
            .unwrap_or_else(LogSink::failed)
    };
    let (outcomes, sinks) = runner::run(&Model::new(&params), &inits, plan, make_sink, &|d| bar.inc(d));
    bar.finish_and_clear();
    for (_, logs) in sinks {
        logs.finish()?;
    }
    let wall = start.elapsed().as_secs_f64();

    let rows: Vec<ReplicationResult> = inits
        .iter()
        .zip(&outcomes)
        .map(|(init, o)| ReplicationResult::new(condition, lr, init.id, init.seed, &params, o))
        .collect();
    print!("{}", table(&rows));
    let steps: u64 = rows.iter().map(|r| r.steps).sum();
    println!(
        "{} replications × {} trials of {condition} (η_p = {lr}) in {wall:.1} s on {threads} threads: {:.2} M training moves/s",
        rows.len(),
        args.trials,
        steps as f64 / wall.max(1e-9) / 1e6
    );
    let file = RunFile {
        imsim_version: env!("CARGO_PKG_VERSION"),
        command: "run",
        condition,
        predictor_lr: lr,
        master_seed: args.model.seed,
        trials: args.trials,
        params: &params,
        replications: &rows,
    };
    let json =
        serde_json::to_vec_pretty(&file).map_err(|e| Error::Output(format!("cannot encode results: {e}")))?;
    write_atomic(&out.join("results.json"), &json)?;
    write_csv(&out, &rows, params.objects.len())?;
    println!(
        "results written to {} (logs at level {} under {})",
        out.display(),
        args.log,
        out.join("logs").display()
    );
    fault_error(&rows, &out).map_or(Ok(()), Err)
}

/// The log identities of a cell's replications, in batch order.
pub fn identities(condition: Condition, lr: f64, inits: &[ReplicationInit]) -> Vec<LogIdentity> {
    inits
        .iter()
        .map(|i| LogIdentity { condition, predictor_lr: lr, replication: i.id, seed: i.seed })
        .collect()
}

/// With `--force`, the logs of an earlier run in `dir` go first, so no stale
/// replication's log survives next to the new ones.
fn remove_old_logs(dir: &Path) -> Result<()> {
    let logs = dir.join("logs");
    match std::fs::remove_dir_all(&logs) {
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
    (0..replications)
        .map(|k| ReplicationInit {
            id: k,
            seed: replication_seed(master, condition.name(), lr, k),
            role: Role::Condition(condition, lr),
            trials,
            stop_at_criterion: false,
        })
        .collect()
}

/// η_p as the run uses it: validated, and 0 for a condition without predictor.
fn predictor_lr(condition: Condition, lr: f64) -> Result<f64> {
    if !lr.is_finite() || lr < 0.0 {
        return Err(Error::Input(format!("--predictor-lr must be a finite number >= 0, got {lr}")));
    }
    Ok(if condition.has_predictor() { lr } else { 0.0 })
}
