//! The `run` job: the replications of one cell (condition × η_p), or one
//! `--shard` part of them, with their MCAP logs; writes `replications.csv`
//! and `results.json`.

use super::execution::Execution;
use crate::console::progress::{self, Feed};
use crate::error::{Error, Result};
use crate::live::board::{Board, BoardCell};
use crate::live::{Live, Subject};
use crate::log::{self, LogIdentity, LogLevel};
use crate::outdir::layout::{LOGS, RESULTS_JSON};
use crate::outdir::shard::Shard;
use crate::outdir::write_atomic;
use crate::report::results::{ReplicationResult, fault_error, table, write_csv};
use crate::runner::inits::{CellInits, Inits};
use crate::runner::watch::Watch;
use crate::runner::{self, Plan};
use imsim_systems::components::Model;
use imsim_systems::{Condition, Params};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// A resolved `imsim run`: everything its results depend on, and how it
/// logs and checkpoints.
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
    /// Replications per group (a checkpoint holds whole groups).
    pub group_size: usize,
    /// `--checkpoint-every`.
    pub checkpoint_every: u64,
}

/// What `results.json` holds: the resolved run and its replications.
#[derive(Serialize)]
struct RunFile<'a> {
    imsim_version: &'static str,
    /// The instruction set the lockstep kernels ran on (not in any digest).
    isa: &'static str,
    command: &'static str,
    condition: Condition,
    predictor_lr: f64,
    master_seed: u64,
    trials: u64,
    params: &'a Params,
    replications: &'a [ReplicationResult],
}

impl RunJob {
    /// Runs (or resumes) the replications and writes the results; returns
    /// the error to report for replications that stopped on a non-finite value.
    pub(super) fn execute(&self, exec: &Execution) -> Result<Option<Error>> {
        let (condition, lr, params, out) = (self.condition, self.predictor_lr, &self.params, &exec.out);
        let indices = self.shard.map_or(0..self.replications, |s| s.range(self.replications));
        let inits =
            CellInits { condition, predictor_lr: lr, trials: self.trials, master: self.master_seed, indices };
        // Each group opens the logs of its own replications (so at most
        // group size × threads files are open at once) and closes them when done.
        let of = inits.clone();
        let identity = move |i: usize| LogIdentity::of(condition, lr, &of.init(i));
        let open =
            log::opener(out.clone(), params.clone(), self.log, self.log_every, &[(condition, lr)], identity)?;
        let plan = Plan {
            group_size: self.group_size,
            threads: exec.threads,
            recording: log::recording(self.log, self.log_every),
        };
        let checkpoints = exec.checkpoints(out, self.checkpoint_every);
        // The live view's replication (`Job::start` checked it is in `inits`).
        let live = exec.live.as_deref().map(|server| {
            let n = server.options().replication as u32;
            let position = (n - inits.indices.start) as usize;
            let subject = Subject {
                position,
                identity: LogIdentity::of(condition, lr, &inits.init(position)),
                trials: self.trials,
                level: self.log,
            };
            // The table of cells: the run's one cell.
            let cell =
                BoardCell { condition, predictor_lr: lr, positions: 0..inits.count(), trials: self.trials };
            Live::new(server, params, Some(subject), Some(Board::new(None, vec![cell])))
        });
        let watch = live.as_ref().map(|l| l as &dyn Watch);
        let total = self.trials.saturating_mul(inits.count() as u64);
        let feed = Feed::new(inits.count() as u64, total, progress::stderr(condition.name())?);
        let start = Instant::now();
        let ran = runner::run(&Model::new(params), &inits, plan, Some(&checkpoints), open, &feed, watch);
        feed.finish();
        let outcomes = exec.completed(ran, &exec.out)?.outcomes;
        let wall = start.elapsed().as_secs_f64();

        let rows: Vec<ReplicationResult> = (0..inits.count())
            .zip(&outcomes)
            .map(|(i, o)| {
                let init = inits.init(i);
                ReplicationResult::new(condition, lr, init.id, init.seed, params, o)
            })
            .collect();
        let file = RunFile {
            imsim_version: env!("CARGO_PKG_VERSION"),
            isa: imsim_systems::simd::Isa::active().name(),
            command: "run",
            condition,
            predictor_lr: lr,
            master_seed: self.master_seed,
            trials: self.trials,
            params,
            replications: &rows,
        };
        let json = serde_json::to_vec_pretty(&file)
            .map_err(|e| Error::Output(format!("cannot encode results: {e}")))?;
        write_csv(out, &rows, params.objects.len())?;
        let spec = crate::table::source::RunSpec {
            condition,
            predictor_lr: lr,
            trials: self.trials,
            params: params.clone(),
        };
        crate::table::write_run_table(out, &spec)?;
        let ids: Vec<LogIdentity> =
            (0..inits.count()).map(|i| LogIdentity::of(condition, lr, &inits.init(i))).collect();
        crate::report::curves::write_run(out, params, &ids)?;
        write_atomic(&out.join(RESULTS_JSON), &json)?;

        crate::out!("{}", table(&rows));
        let what =
            format!("{} replications × {} trials of {condition} (η_p = {lr})", rows.len(), self.trials);
        crate::outln!("{}", exec.throughput(&what, rows.iter().map(|r| r.moves).sum(), wall));
        crate::outln!(
            "results written to {} (logs at level {} under {})",
            out.display(),
            self.log,
            out.join(LOGS).display()
        );
        Ok(fault_error(&rows, out))
    }
}
