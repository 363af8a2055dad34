//! Where a job's table comes from: [`entries`] lists its replications in
//! the job's order from its directory alone (each `replications.csv`, the
//! variants in `experiment.json`'s order), and [`read`] reads one's log,
//! checked as `imsim inspect` checks it (every CRC, the summary, the chunk
//! indexes) and against the row that names it. Directories written before
//! the table existed read the same way: nothing here needs more than a
//! finished job of any earlier imsim left.

use crate::error::{Error, Result};
use crate::log::{LogContents, LogIdentity, read_checked, replication_log_path};
use crate::outdir::layout::{
    CELLS_CSV, EXPERIMENT_JSON, REPLICATIONS_CSV, RESULTS_JSON, SHARD_JSON, VARIANTS_CSV, checkpoint_dir,
};
use crate::outdir::shard::ShardManifest;
use imsim_systems::Condition;
use std::path::{Path, PathBuf};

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
}

/// The replications of the job in `dir` (a run's, an experiment's, a
/// shard's or a merge's output directory), in the job's order: the variants
/// in file order, within each the rows of its `replications.csv`. A shard
/// lists the variants it holds a part of.
pub fn entries(dir: &Path) -> Result<Vec<Entry>> {
    let shard = dir.join(SHARD_JSON).exists();
    let mut entries = Vec::new();
    match variants(dir)? {
        Some(names) if !names.is_empty() => {
            for name in names {
                let sub = crate::outdir::paths::child(dir, &name)?;
                if !shard || sub.join(REPLICATIONS_CSV).exists() {
                    rows(&sub, &name, &mut entries)?;
                }
            }
        }
        _ if shard && !dir.join(REPLICATIONS_CSV).exists() => {}
        _ => rows(dir, "", &mut entries)?,
    }
    Ok(entries)
}

/// Refuses (bad input, one line) a directory that holds no finished job:
/// what [`entries`] reads must be complete before `imsim export` reads it.
pub fn check_finished(dir: &Path) -> Result<()> {
    let resume = format!("finish it with `imsim resume {}`", dir.display());
    if checkpoint_dir(dir).exists() {
        return Err(Error::Input(format!("{} holds an interrupted job: {resume}", dir.display())));
    }
    let marker = if dir.join(SHARD_JSON).exists() {
        // A shard is finished when its manifest says so (written last).
        if !ShardManifest::read(dir)?.is_some_and(|m| m.finished) {
            return Err(Error::Input(format!("{} holds an unfinished shard: {resume}", dir.display())));
        }
        return Ok(());
    } else {
        match variants(dir)? {
            None => RESULTS_JSON,
            Some(names) if names.is_empty() => CELLS_CSV,
            Some(_) => VARIANTS_CSV,
        }
    };
    if dir.join(marker).exists() {
        Ok(())
    } else {
        Err(Error::Input(format!("{} holds an unfinished job (no {marker}): {resume}", dir.display())))
    }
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
                    "{} is not the output directory of an imsim run or experiment (no experiment.json or replications.csv)",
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

/// Appends the entries of `dir/replications.csv` (columns found by name),
/// of variant `variant`.
fn rows(dir: &Path, variant: &str, entries: &mut Vec<Entry>) -> Result<()> {
    let path = dir.join(REPLICATIONS_CSV);
    let text = std::fs::read_to_string(&path).map_err(|e| Error::unreadable("", &path, e))?;
    let name = path.display();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |c: &str| {
        header.iter().position(|h| *h == c).ok_or_else(|| Error::Input(format!("{name}: no column `{c}`")))
    };
    let cols = [col("condition")?, col("predictor_lr")?, col("replication")?, col("seed")?];
    for (i, line) in lines.enumerate().filter(|(_, l)| !l.is_empty()) {
        let f: Vec<&str> = line.split(',').collect();
        let bad = |what: &str| Error::Input(format!("{name}: line {}: bad {what}", i + 2));
        let get = |c: usize| f.get(cols[c]).copied().unwrap_or("");
        let condition: Condition = get(0).parse().map_err(|_| bad("condition"))?;
        let predictor_lr: f64 = get(1).parse().map_err(|_| bad("predictor_lr"))?;
        let replication: u32 = get(2).parse().map_err(|_| bad("replication"))?;
        entries.push(Entry {
            variant: variant.to_string(),
            condition,
            predictor_lr,
            replication,
            seed: get(3).parse().map_err(|_| bad("seed"))?,
            log: replication_log_path(dir, condition, predictor_lr, replication),
        });
    }
    Ok(())
}

/// Reads the log of `entry`, checked as `imsim inspect` checks a log, and
/// that it is the log of the replication its row names.
pub fn read(entry: &Entry) -> Result<LogContents> {
    let expected = LogIdentity {
        condition: entry.condition,
        predictor_lr: entry.predictor_lr,
        replication: entry.replication,
        seed: entry.seed,
    };
    read_checked(&entry.log, &expected)
}
