//! Where a job's table comes from: [`entries`] lists its replications in
//! the job's order from its directory alone (each `replications.csv`, the
//! variants in `experiment.json`'s order), and [`read`] reads one's log,
//! checked as `imsim inspect` checks it (every CRC, the summary, the chunk
//! indexes) and against the job as `imsim merge` checks it: the row that
//! names it (identity, seed, final performance), and the configuration and
//! run length of `results.json` or `experiment.json`. Directories written
//! before the table existed read the same way: nothing here needs more
//! than a finished job of any earlier imsim left.

use crate::error::{Error, Result};
use crate::log::{Expected, LogContents, LogIdentity, read_checked, replication_log_path};
use crate::outdir::holds::{Holds, holds};
use crate::outdir::layout::{CELLS_CSV, EXPERIMENT_JSON, REPLICATIONS_CSV, RESULTS_JSON, VARIANTS_CSV};
use imsim_systems::{Condition, Params};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One replication of the table: who it is (its `replications.csv` row)
/// and where its log is.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// The variant's name (empty when the experiment has none, and for a run).
    pub variant: String,
    /// The condition.
    pub condition: Condition,
    /// η_p.
    pub predictor_lr: f64,
    /// Index within its cell.
    pub replication: u32,
    /// Its seed.
    pub seed: u64,
    /// Its log.
    pub log: PathBuf,
    /// What the job says its log holds besides who it is.
    pub job: JobRun,
}

/// What a job says of one replication's run: its configuration and run
/// length (from `results.json` or `experiment.json`) and how its row says
/// it ended.
#[derive(Clone, Debug, PartialEq)]
pub struct JobRun {
    /// The configuration.
    pub params: Arc<Params>,
    /// Training trials.
    pub trials: u64,
    /// The row's final performance per task.
    pub final_performance: Vec<f64>,
    /// Whether the row says it stopped early.
    pub stopped: bool,
    /// The file that gives the configuration and run length.
    pub said_by: PathBuf,
}

/// The replications of the job in `dir` (a run's, an experiment's, a
/// shard's or a merge's output directory), in the job's order: the variants
/// in file order, within each the rows of its `replications.csv`. A shard
/// lists the variants it holds a part of.
/// `run`: the run job's own description, for the table a run writes
/// before its `results.json` (for any other job, or after, none).
pub fn entries(dir: &Path, run: Option<&RunSpec>) -> Result<Vec<Entry>> {
    let shard = holds(dir)?.shard().is_some();
    let mut entries = Vec::new();
    match variants(dir)? {
        Some(names) if !names.is_empty() => {
            for name in names {
                let sub = crate::outdir::paths::child(dir, &name)?;
                // A shard holds the variants of its replications, each finished.
                if !shard || holds(&sub)?.is_finished() {
                    rows(&sub, &name, None, &mut entries)?;
                }
            }
        }
        // A shard of no replications.
        _ if shard && !dir.join(REPLICATIONS_CSV).exists() => {}
        _ => rows(dir, "", run, &mut entries)?,
    }
    Ok(entries)
}

/// Refuses (bad input, one line) a directory that holds no finished job
/// ([`holds`]): what [`entries`] reads must be complete before `imsim
/// export` reads it.
pub fn check_finished(dir: &Path) -> Result<()> {
    let resume = format!("finish it with `imsim resume {}`", dir.display());
    let holds = holds(dir)?;
    if holds.is_finished() {
        return Ok(());
    }
    let what = match holds {
        Holds::Interrupted { .. } => "an interrupted job".to_string(),
        Holds::Shard(_) => "an unfinished shard".to_string(),
        _ => {
            let marker = match variants(dir)? {
                None => RESULTS_JSON,
                Some(names) if names.is_empty() => CELLS_CSV,
                Some(_) => VARIANTS_CSV,
            };
            format!("an unfinished job (no {marker})")
        }
    };
    Err(Error::Input(format!("{} holds {what}: {resume}", dir.display())))
}

/// The variant names of the experiment in `dir`, in file order (`None` for
/// a run's directory). A directory that is neither is bad input.
fn variants(dir: &Path) -> Result<Option<Vec<String>>> {
    let path = dir.join(EXPERIMENT_JSON);
    let bytes = match std::fs::read(&path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return if dir.join(REPLICATIONS_CSV).exists() || dir.join(RESULTS_JSON).exists() {
                Ok(None)
            } else {
                Err(Error::Input(format!(
                    "{} is not the output directory of an imsim run or experiment (no {EXPERIMENT_JSON} or {REPLICATIONS_CSV})",
                    dir.display()
                )))
            };
        }
        Err(e) => return Err(Error::unreadable("", &path, e)),
    };
    let bad = |why: &str| Error::Input(format!("{}: not an experiment of imsim ({why})", path.display()));
    let json: serde_json::Value = serde_json::from_slice(&bytes).map_err(|e| bad(&e.to_string()))?;
    let list = match json.get("variants") {
        None => return Ok(Some(Vec::new())),
        Some(v) => v.as_array().ok_or_else(|| bad("`variants` is not a list"))?,
    };
    list.iter()
        .map(|v| {
            v.get("name")
                .and_then(|n| n.as_str())
                .map(String::from)
                .ok_or_else(|| bad("a variant without a name"))
        })
        .collect::<Result<Vec<_>>>()
        .map(Some)
}

/// What `results.json` says of a run: its cell, run length and configuration.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
pub struct RunSpec {
    /// The condition.
    pub condition: Condition,
    /// η_p.
    pub predictor_lr: f64,
    /// Training trials per replication.
    pub trials: u64,
    /// The configuration.
    pub params: Params,
}

/// The configuration and run lengths of the job (or variant) in `dir`:
/// its `experiment.json`'s (each cell's trials), else its `results.json`'s.
struct Runs {
    params: Arc<Params>,
    /// Trials by cell (condition, η_p bits); a run's one cell.
    trials: Vec<(Condition, u64, u64)>,
    said_by: PathBuf,
}

impl Runs {
    fn read(dir: &Path, run: Option<&RunSpec>) -> Result<Runs> {
        let experiment = dir.join(EXPERIMENT_JSON);
        let of_run = |r: &RunSpec, path: PathBuf| Runs {
            params: Arc::new(r.params.clone()),
            trials: vec![(r.condition, r.predictor_lr.to_bits(), r.trials)],
            said_by: path,
        };
        if let Some(r) = run {
            return Ok(of_run(r, dir.join(RESULTS_JSON)));
        }
        let (path, bytes) = match std::fs::read(&experiment) {
            Ok(b) => (experiment, b),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                let results = dir.join(RESULTS_JSON);
                let b = std::fs::read(&results).map_err(|e| Error::unreadable("", &results, e))?;
                (results, b)
            }
            Err(e) => return Err(Error::unreadable("", &experiment, e)),
        };
        let bad =
            |e: serde_json::Error| Error::Input(format!("{}: not a job of this imsim: {e}", path.display()));
        if path.ends_with(EXPERIMENT_JSON) {
            // What the table needs of `experiment.json`: its configuration
            // and its cells' run lengths.
            #[derive(serde::Deserialize)]
            struct Cell {
                condition: Condition,
                predictor_lr: f64,
                trials: u64,
            }
            #[derive(serde::Deserialize)]
            struct ExperimentFile {
                params: Params,
                cells: Vec<Cell>,
            }
            let e: ExperimentFile = serde_json::from_slice(&bytes).map_err(bad)?;
            let trials = e.cells.iter().map(|c| (c.condition, c.predictor_lr.to_bits(), c.trials)).collect();
            Ok(Runs { params: Arc::new(e.params), trials, said_by: path })
        } else {
            let r: RunSpec = serde_json::from_slice(&bytes).map_err(bad)?;
            Ok(of_run(&r, path))
        }
    }
}

/// Appends the entries of `dir/replications.csv` (columns found by name),
/// of variant `variant`.
fn rows(dir: &Path, variant: &str, run: Option<&RunSpec>, entries: &mut Vec<Entry>) -> Result<()> {
    let runs = Runs::read(dir, run)?;
    let path = dir.join(REPLICATIONS_CSV);
    let text = std::fs::read_to_string(&path).map_err(|e| Error::unreadable("", &path, e))?;
    let name = path.display();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |c: &str| {
        header.iter().position(|h| *h == c).ok_or_else(|| Error::Input(format!("{name}: no column `{c}`")))
    };
    let cols = [col("condition")?, col("predictor_lr")?, col("replication")?, col("seed")?];
    let fault = col("fault").ok();
    let perf: Vec<usize> =
        (0..runs.params.objects.len()).map(|t| col(&format!("perf_{t}"))).collect::<Result<_>>()?;
    for (i, line) in lines.enumerate().filter(|(_, l)| !l.is_empty()) {
        let f: Vec<&str> = line.split(',').collect();
        let bad = |what: &str| Error::Input(format!("{name}: line {}: bad {what}", i + 2));
        let at = |c: usize| f.get(c).copied().unwrap_or("");
        let get = |c: usize| at(cols[c]);
        let condition: Condition = get(0).parse().map_err(|_| bad("condition"))?;
        let predictor_lr: f64 = get(1).parse().map_err(|_| bad("predictor_lr"))?;
        let replication: u32 = get(2).parse().map_err(|_| bad("replication"))?;
        let final_performance = perf
            .iter()
            .map(|&c| at(c).parse::<f64>().map_err(|_| bad("perf")))
            .collect::<Result<Vec<_>>>()?;
        let trials = runs
            .trials
            .iter()
            .find(|(c, lr, _)| (*c, *lr) == (condition, predictor_lr.to_bits()))
            .map(|t| t.2)
            .ok_or_else(|| {
                Error::Input(format!(
                    "{name}: line {}: the cell ({condition}, η_p = {predictor_lr}) is not one of {}'s",
                    i + 2,
                    runs.said_by.display()
                ))
            })?;
        entries.push(Entry {
            variant: variant.to_string(),
            condition,
            predictor_lr,
            replication,
            seed: get(3).parse().map_err(|_| bad("seed"))?,
            log: replication_log_path(dir, condition, predictor_lr, replication),
            job: JobRun {
                params: runs.params.clone(),
                trials,
                final_performance,
                stopped: fault.is_some_and(|c| !at(c).is_empty()),
                said_by: runs.said_by.clone(),
            },
        });
    }
    Ok(())
}

/// Reads the log of `entry`, checked as `imsim inspect` checks a log, and
/// that it is the log of the replication its row names, as the job ran it.
pub fn read(entry: &Entry) -> Result<LogContents> {
    let identity = LogIdentity {
        condition: entry.condition,
        predictor_lr: entry.predictor_lr,
        replication: entry.replication,
        seed: entry.seed,
    };
    let job = &entry.job;
    read_checked(
        &entry.log,
        &Expected {
            identity,
            params: &job.params,
            trials: job.trials,
            final_performance: &job.final_performance,
            stopped: job.stopped,
            said_by: &job.said_by,
        },
    )
}
