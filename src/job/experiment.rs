//! The `experiment` job: every cell of an experiment (under each of its
//! variants, each into its own sub-directory), then the summaries and
//! figures of `crate::report`; or, with `--shard K/N`, one part of its
//! whole replication list (`super::shard`) and no summary (that needs every
//! replication: `imsim merge` writes it).

use super::execution::Execution;
use super::shard::{self, Share};
use crate::console::progress::{self, Feed};
use crate::error::{Error, Result};
use crate::experiment::{self, Experiment, ExperimentOutput, Hooks, open_logs};
use crate::live::board::{Board, BoardCell};
use crate::live::{Live, Server, Subject};
use crate::log::{LogIdentity, LogLevel};
use crate::outdir::holds::{Holds, holds};
use crate::outdir::layout::{self, CELLS_CSV, REPLICATIONS_CSV, VARIANTS_CSV};
use crate::outdir::shard::{Shard, ShardManifest};
use crate::report::cells::{read_cells, table};
use crate::report::representatives::RepKey;
use crate::report::results::{ReplicationResult, experiment_rows, fault_error, write_csv};
use crate::runner::checkpoint;
use crate::runner::inits::Inits;
use crate::runner::watch::Watch;
use crate::table::write_job_table;
use crate::{outdir, report};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// A resolved `imsim experiment`, as the checkpoint manifest stores it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExperimentJob {
    /// The experiment, every override applied.
    pub experiment: Experiment,
    /// The part of the whole replication list this job runs (all when `None`).
    pub shard: Option<Shard>,
    /// Replications per group (a checkpoint holds whole groups).
    pub group_size: usize,
    /// `--checkpoint-every`.
    pub checkpoint_every: u64,
}

/// The interrupted job whose checkpoint manifest an output directory holds,
/// for [`ExperimentJob::rerun`].
#[derive(Clone, Copy, Debug)]
pub(super) enum Interrupted<'a> {
    /// An `imsim run`.
    Run,
    /// An `imsim experiment` (a shard or a whole one).
    Experiment(&'a ExperimentJob),
}

/// What a shard (`imsim experiment --shard K/N`) finds in its output
/// directory when it is started: see [`ExperimentJob::rerun`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Rerun {
    /// No shard there: start it (the directory is claimed as for any job).
    Start,
    /// Its own interrupted checkpoint: resume it.
    Resume,
    /// Itself, finished: nothing to do.
    Finished,
}

impl ExperimentJob {
    /// What to do when this job, shard `shard`, is started in `out` without
    /// `--force`, its lock held, `interrupted` the job of the checkpoint
    /// manifest `out` holds (checked as `imsim resume` checks it), if any,
    /// and `there` the shard manifest it holds, if any
    /// ([`crate::outdir::holds`]):
    /// resume the interrupted checkpoint of the
    /// same shard of the same experiment (its [`shard::experiment_hash`]:
    /// content and overrides, never the file's path; the manifest's job is
    /// the one resumed); nothing to
    /// do when `shard.json` says the same shard of the same experiment, by
    /// this imsim, is finished; start when there is no shard. Anything else
    /// (another experiment's shard or checkpoint, another K/N, another
    /// imsim's shard, an unfinished shard whose checkpoint is gone) is
    /// refused, one line, nothing touched.
    pub(super) fn rerun(
        &self,
        out: &Path,
        shard: Shard,
        interrupted: Option<Interrupted>,
        there: Option<&ShardManifest>,
    ) -> Result<Rerun> {
        let hash = shard::experiment_hash(&self.experiment)?;
        let dir = out.display();
        let refuse =
            |holds: String, remedy: &str| Err(Error::Input(format!("{dir} holds {holds}: {remedy}")));
        // Another shard's description, against this one's.
        let other = |s: Shard, theirs: &str| {
            if theirs == hash {
                format!("shard {s} of this experiment, not shard {shard}")
            } else {
                format!(
                    "shard {s} of another experiment (hash {theirs}), not shard {shard} of this one (hash {hash})"
                )
            }
        };
        if let Some(interrupted) = interrupted {
            let what = match interrupted {
                Interrupted::Experiment(e) => match e.shard {
                    Some(s) => {
                        let theirs = shard::experiment_hash(&e.experiment)?;
                        if s == shard && theirs == hash {
                            return Ok(Rerun::Resume);
                        }
                        format!("an interrupted {}", other(s, &theirs))
                    }
                    None => "an interrupted `imsim experiment`".to_string(),
                },
                Interrupted::Run => "an interrupted `imsim run`".to_string(),
            };
            return refuse(
                what,
                &format!("continue it with `imsim resume {dir}`, or pass --force to start over"),
            );
        }
        let Some(there) = there else { return Ok(Rerun::Start) };
        let version = env!("CARGO_PKG_VERSION");
        let replace = "pass --force to replace it, or choose another --out";
        if there.experiment != hash || there.shard != shard {
            refuse(other(there.shard, &there.experiment), replace)
        } else if there.imsim_version != version {
            let what = format!(
                "shard {shard} of this experiment as imsim {} ran it (this is {version})",
                there.imsim_version
            );
            refuse(what, "pass --force to run it again with this imsim, or choose another --out")
        } else if !there.finished {
            let what = format!("shard {shard} of this experiment unfinished, and its checkpoint is gone");
            refuse(what, "pass --force to start it over")
        } else {
            Ok(Rerun::Finished)
        }
    }

    /// Runs (or resumes) every variant, or the shard's share of them; a
    /// variant whose results are written is done and is not run again on
    /// resume. Returns the error to report for replications that stopped
    /// on a non-finite value.
    pub(super) fn execute(&self, exec: &Execution) -> Result<Option<Error>> {
        match self.shard {
            Some(s) => self.execute_shard(exec, s),
            None => self.execute_whole(exec),
        }
    }

    fn execute_whole(&self, exec: &Execution) -> Result<Option<Error>> {
        let experiment = &self.experiment;
        let out = &exec.out;
        report::write_experiment_json(out, experiment)?;
        let mut summaries = Vec::new();
        let mut first_fault = None;
        for share in shard::shares(experiment, 0..shard::total(experiment)) {
            let dir = share.dir(out)?;
            if let Some(name) = &share.variant {
                if exec.resume && done(&dir, CELLS_CSV)? {
                    crate::outln!("variant {name}: done before the interruption");
                    summaries.push((name.clone(), read_cells(&dir.join(CELLS_CSV))?));
                    continue;
                }
                crate::outln!("variant {name}:");
                outdir::create_dir(&dir)?;
            }
            let (finished, ran) = self.run_share(&share, &dir, exec)?;
            if share.variant.is_none() {
                write_job_table(out)?;
            }
            let keys: Vec<RepKey> = finished.rows.iter().map(RepKey::from).collect();
            let cells = report::write(&dir, &share.run, &keys)?;
            crate::out!("{}", table(&cells));
            crate::outln!("{ran}");
            crate::outln!("results written to {}", dir.display());
            first_fault = first_fault.or(fault_error(&finished.rows, &dir));
            if let Some(name) = share.variant {
                checkpoint::remove(&layout::checkpoint_dir(&dir))?;
                summaries.push((name, cells));
            }
        }
        if !experiment.variants.is_empty() {
            write_job_table(out)?;
            report::write_variants(out, &summaries)?;
            crate::outln!("variants summarised in {}", out.join(VARIANTS_CSV).display());
        }
        Ok(first_fault)
    }

    /// A shard: its manifest (unfinished), each variant's share of its
    /// replications (rows and logs, no summary), then the manifest finished.
    /// A replication that stopped on a non-finite value is reported as a
    /// warning: the shard is complete, and `imsim merge` reports it.
    fn execute_shard(&self, exec: &Execution, shard: Shard) -> Result<Option<Error>> {
        let experiment = &self.experiment;
        let out = &exec.out;
        let mut manifest = shard::manifest(experiment, shard)?;
        report::write_experiment_json(out, experiment)?;
        manifest.write(out)?;
        let r = &manifest.replications;
        crate::outln!(
            "shard {}/{}: replications {}..{} of the experiment's {}",
            shard.k,
            shard.n,
            r.start,
            r.end,
            manifest.total
        );
        for share in shard::shares(experiment, r.clone()) {
            let dir = share.dir(out)?;
            if let Some(name) = &share.variant {
                if exec.resume && done(&dir, REPLICATIONS_CSV)? {
                    crate::outln!("variant {name}: done before the interruption");
                    continue;
                }
                crate::outln!("variant {name}:");
                outdir::create_dir(&dir)?;
            }
            let (finished, ran) = self.run_share(&share, &dir, exec)?;
            crate::out!("{}", crate::report::results::table(&finished.rows));
            crate::outln!("{ran}");
            if let Some(fault) = fault_error(&finished.rows, &dir) {
                crate::console::notice::warn(&fault.to_string());
            }
            if share.variant.is_some() {
                checkpoint::remove(&layout::checkpoint_dir(&dir))?;
            }
        }
        write_job_table(out)?;
        manifest.finished = true;
        manifest.write(out)?;
        crate::outln!("shard written to {} (put the shards together with `imsim merge`)", out.display());
        Ok(None)
    }

    /// Runs (or resumes) one variant's share of the replications into `dir`
    /// (logs, checkpoints) and writes its `replications.csv` (and, for a
    /// variant, the variant's `experiment.json`; the job's own is written
    /// once, into the job's directory). Returns what ran and the throughput line.
    fn run_share(&self, share: &Share, dir: &Path, exec: &Execution) -> Result<(Finished, String)> {
        let experiment = &share.run;
        if share.variant.is_some() {
            report::write_experiment_json(dir, experiment)?;
        }
        let inits = share.inits();
        let total = inits.count();
        let trials = inits.iter().map(|(_, i)| i.trials).sum();
        let feed = Feed::new(total as u64, trials, progress::stderr("experiment")?);
        let start = Instant::now();
        let logs = open_logs(dir, experiment, share.replications.clone())?;
        let checkpoints = exec.checkpoints(dir, self.checkpoint_every);
        let live = exec.live.as_deref().map(|server| live_view(server, share));
        let hooks = Hooks {
            logs: Some(&*logs),
            checkpoints: Some(&checkpoints),
            watch: live.as_ref().map(|l| l as &dyn Watch),
        };
        let ran = experiment::run(
            experiment,
            share.replications.clone(),
            self.group_size,
            exec.threads,
            hooks,
            &feed,
        );
        feed.finish();
        let ExperimentOutput { outcomes, .. } = exec.completed(ran, dir)?;
        let finished = Finished { rows: experiment_rows(experiment, share.replications.clone(), &outcomes)? };
        let wall = start.elapsed().as_secs_f64();
        write_csv(dir, &finished.rows, experiment.params.objects.len())?;
        let moves = finished.rows.iter().map(|r: &ReplicationResult| r.moves).sum();
        let what = format!("{total} replications in {} cells", inits.cells().len());
        Ok((finished, exec.throughput(&what, moves, wall)))
    }
}

/// Whether the variant directory `dir` of a job being resumed holds its
/// share finished, as the job finishes it (`marker`: a whole experiment's
/// variant its `cells.csv`, a shard's its `replications.csv`); the
/// checkpoints a stop after its marker left go.
fn done(dir: &Path, marker: &str) -> Result<bool> {
    let done = matches!(holds(dir)?, Holds::Finished { file, .. } if file == marker);
    if done {
        checkpoint::remove(&layout::checkpoint_dir(dir))?;
    }
    Ok(done)
}

/// What a share's run leaves: one row per replication, in the share's order.
struct Finished {
    rows: Vec<ReplicationResult>,
}

/// The live view of one variant's share: the shown replication if the
/// share holds it (its position in the experiment's list, `--live-replication`),
/// and the board of the share's cells.
fn live_view<'a>(server: &'a Server, share: &Share) -> Live<'a> {
    let experiment = &share.run;
    let inits = share.inits();
    let n = usize::try_from(server.options().replication).unwrap_or(usize::MAX);
    let subject = share.replications.contains(&n).then(|| {
        let position = n - share.replications.start;
        let (c, init) = inits.cell_of(position);
        let cell = &experiment.cells[c];
        Subject {
            position,
            identity: LogIdentity::of(cell.condition, cell.predictor_lr, &init),
            trials: cell.trials,
            level: LogLevel::Summary,
        }
    });
    let mut cells: Vec<BoardCell> = Vec::new();
    for (position, (c, _)) in inits.iter().enumerate() {
        let cell = &experiment.cells[c];
        match cells.last_mut() {
            Some(last) if last.condition == cell.condition && last.predictor_lr == cell.predictor_lr => {
                last.positions.end = position + 1;
            }
            _ => cells.push(BoardCell {
                condition: cell.condition,
                predictor_lr: cell.predictor_lr,
                positions: position..position + 1,
                trials: cell.trials,
            }),
        }
    }
    Live::new(server, &experiment.params, subject, Some(Board::new(share.variant.clone(), cells)))
}
