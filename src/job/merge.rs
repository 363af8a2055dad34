//! `imsim merge`: the shards of one experiment (`experiment --shard K/N`)
//! put back together. Everything is checked before anything is written
//! (same experiment and imsim version, every shard finished, every
//! replication exactly once, every row and log present); then the merged
//! directory gets the files one machine's `imsim experiment` writes, byte
//! for byte: `replications.csv` (the shards' rows in list order), the logs
//! (hard-linked from the shards, copied where a link is impossible), and
//! `crate::report`'s figures, `cells.csv` and `variants.csv`, with the
//! representatives' evaluations read back from their logs.

use super::shard::{self, Share, experiment_hash};
use crate::error::{Error, Result};
use crate::experiment::Experiment;
use crate::log::{Expected, LogIdentity, read_checked, replication_log_path};
use crate::outdir::holds::{Holds, holds};
use crate::outdir::layout::{EXPERIMENT_JSON, REPLICATIONS_CSV, SHARD_JSON, VARIANTS_CSV};
use crate::outdir::shard::ShardManifest;
use crate::outdir::{self, write_atomic};
use crate::report;
use crate::report::cells::table;
use crate::report::representatives::read_rep_keys;
use crate::report::results::csv_header;
use crate::table::write_job_table;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// One shard directory, read and checked.
struct ShardDir {
    dir: PathBuf,
    manifest: ShardManifest,
    /// Finished, and not interrupted since ([`crate::outdir::holds`]).
    finished: bool,
}

impl ShardDir {
    /// "shard K/N (DIR)".
    fn name(&self) -> String {
        format!("shard {}/{} ({})", self.manifest.shard.k, self.manifest.shard.n, self.dir.display())
    }
}

/// How the logs reached the merged directory.
#[derive(Debug, Default, PartialEq, Eq)]
pub struct Gathered {
    /// Logs hard-linked from a shard.
    pub linked: usize,
    /// Logs copied (the shard is on another file system, or links are refused).
    pub copied: usize,
}

/// Checks the shard directories `dirs` and everything in them (every row
/// parsed, every log read and its CRCs checked as `inspect` does), then
/// builds the merged experiment beside `out` and moves it into `out`
/// (refused if `out` holds finished results, unless `force`). A refusal or
/// a failed write leaves `out` as it was. Returns how the logs were
/// gathered, and the error to report for replications that stopped on a
/// non-finite value (every file written).
pub fn merge(dirs: &[PathBuf], out: &Path, force: bool) -> Result<(Gathered, Option<Error>)> {
    let (experiment, shards) = check(dirs, out)?;
    let _lock = outdir::claim(out, force)?;
    let staged = outdir::staging(out)?;
    match write(&experiment, &shards, &staged, out) {
        Ok(done) => {
            outdir::install(&staged, out)?;
            Ok(done)
        }
        Err(e) => {
            let _ = outdir::remove_dir(&staged, "the staging directory");
            Err(e)
        }
    }
}

/// Reads and checks every shard; returns the experiment and the shards in
/// list order (empty shards left out).
fn check(dirs: &[PathBuf], out: &Path) -> Result<(Experiment, Vec<ShardDir>)> {
    if dirs.is_empty() {
        return Err(Error::Input("no shard directories given: imsim merge SHARD_DIR... --out DIR".into()));
    }
    let out_id = std::fs::canonicalize(out).ok();
    let mut shards = Vec::new();
    for dir in dirs {
        if out_id.is_some() && std::fs::canonicalize(dir).ok() == out_id {
            return Err(Error::Input(format!(
                "{} is both a shard and --out: give the merged experiment another directory",
                dir.display()
            )));
        }
        let holds = holds(dir)?;
        let manifest = holds.shard().cloned().ok_or_else(|| not_a_shard(dir, &holds))?;
        shards.push(ShardDir { dir: dir.clone(), manifest, finished: holds.is_finished() });
    }
    if holds(out)?.shard().is_some() {
        return Err(Error::Input(format!(
            "--out {} is a shard directory: give the merged experiment another directory",
            out.display()
        )));
    }
    let version = env!("CARGO_PKG_VERSION");
    if let Some(s) = shards.iter().find(|s| s.manifest.imsim_version != version) {
        return Err(Error::Input(format!(
            "{} was run by imsim {}, this is imsim {version}: merge shards with the imsim that ran them",
            s.name(),
            s.manifest.imsim_version
        )));
    }
    let first = &shards[0];
    let experiment = read_experiment(&first.dir)?;
    for s in &shards {
        if s.manifest.experiment != first.manifest.experiment {
            return Err(Error::Input(format!(
                "{} is a shard of another experiment (hash {}; {} is of {})",
                s.name(),
                s.manifest.experiment,
                first.name(),
                first.manifest.experiment
            )));
        }
        let hash = experiment_hash(&read_experiment(&s.dir)?)?;
        if hash != s.manifest.experiment {
            return Err(Error::Input(format!(
                "{}: {EXPERIMENT_JSON} (hash {hash}) is not the experiment its {SHARD_JSON} names ({})",
                s.dir.display(),
                s.manifest.experiment
            )));
        }
    }
    let unfinished: Vec<&ShardDir> = shards.iter().filter(|s| !s.finished).collect();
    if !unfinished.is_empty() {
        let names: Vec<String> = unfinished.iter().map(|s| s.name()).collect();
        return Err(Error::Input(format!(
            "unfinished: {}; finish each with `imsim resume {}`, then merge again",
            names.join(", "),
            unfinished[0].dir.display()
        )));
    }
    shards.retain(|s| !s.manifest.replications.is_empty());
    shards.sort_by_key(|s| (s.manifest.replications.start, s.manifest.replications.end));
    coverage(&experiment, &shards, dirs)?;
    for s in &shards {
        check_files(&experiment, s)?;
    }
    Ok((experiment, shards))
}

/// Why `dir`, which holds `holds` and no shard, cannot be merged.
fn not_a_shard(dir: &Path, holds: &Holds) -> Error {
    Error::Input(match holds {
        Holds::Finished { by, .. } => format!(
            "{} holds the finished results of {by}, not a shard: give the --out directories of `imsim experiment --shard K/N`",
            dir.display()
        ),
        _ => format!(
            "{} is not a shard directory (no {SHARD_JSON}): give the --out directories of `imsim experiment --shard K/N`",
            dir.display()
        ),
    })
}

/// The resolved experiment a shard's `experiment.json` holds.
fn read_experiment(dir: &Path) -> Result<Experiment> {
    let path = dir.join(EXPERIMENT_JSON);
    let bytes = std::fs::read(&path).map_err(|e| Error::unreadable("", &path, e))?;
    serde_json::from_slice(&bytes)
        .map_err(|e| Error::Input(format!("{}: not an experiment of this imsim: {e}", path.display())))
}

/// Every replication of the whole list in exactly one shard (`shards` in
/// list order): names the first duplicated or missing range.
fn coverage(experiment: &Experiment, shards: &[ShardDir], dirs: &[PathBuf]) -> Result<()> {
    let total = shard::total(experiment);
    let mut next = 0;
    let mut previous: Option<&ShardDir> = None;
    for s in shards {
        let r = &s.manifest.replications;
        if r.start < next {
            let both = r.start..next.min(r.end);
            return Err(Error::Input(format!(
                "replications {} are in both {} and {}: give each shard once",
                describe(experiment, both),
                previous.map_or_else(String::new, ShardDir::name),
                s.name()
            )));
        }
        if r.start > next {
            return Err(missing(experiment, next..r.start, dirs));
        }
        next = r.end;
        previous = Some(s);
    }
    if next < total {
        return Err(missing(experiment, next..total, dirs));
    }
    Ok(())
}

fn missing(experiment: &Experiment, gap: Range<usize>, dirs: &[PathBuf]) -> Error {
    Error::Input(format!(
        "replications {} are missing: no shard among the {} given holds them (was a shard's directory left out?)",
        describe(experiment, gap),
        dirs.len()
    ))
}

/// "a..b of T (from <variant> <condition> η_p=<lr> #k)".
fn describe(experiment: &Experiment, r: Range<usize>) -> String {
    let total = shard::total(experiment);
    let first = shard::shares(experiment, r.start..r.start + 1).into_iter().next().map(|s| {
        let (c, init) = s.inits().cell_of(0);
        let cell = &s.run.cells[c];
        let variant = s.variant.map_or(String::new(), |v| format!("variant {v}, "));
        format!(" (from {variant}{} η_p={} #{})", cell.condition, cell.predictor_lr, init.id)
    });
    format!("{}..{} of {total}{}", r.start, r.end, first.unwrap_or_default())
}

/// A shard's rows (the right replications, in order) and logs are there.
fn check_files(experiment: &Experiment, s: &ShardDir) -> Result<()> {
    for share in shard::shares(experiment, s.manifest.replications.clone()) {
        let dir = share.dir(&s.dir)?;
        let rows = shard_rows(&share, &dir)?;
        for ((line, row), (c, init)) in rows.iter().enumerate().zip(share.inits().iter()) {
            let cell = &share.run.cells[c];
            let id = format!("{},{},{},{},", cell.condition, cell.predictor_lr, init.id, init.seed);
            if !row.starts_with(&id) {
                return Err(Error::Input(format!(
                    "{}: line {} is not replication {} #{} of the shard ({})",
                    dir.join(REPLICATIONS_CSV).display(),
                    line + 2,
                    cell.condition,
                    init.id,
                    s.name()
                )));
            }
            let log = replication_log_path(&dir, cell.condition, cell.predictor_lr, init.id);
            let identity = LogIdentity {
                condition: cell.condition,
                predictor_lr: cell.predictor_lr,
                replication: init.id,
                seed: init.seed,
            };
            // The row's fields: the identity, trials to criterion, then one
            // performance per task, …, and the fault last.
            let fields: Vec<&str> = row.split(',').collect();
            let n = share.run.params.objects.len();
            let final_performance = fields[5..5 + n]
                .iter()
                .map(|f| f.parse::<f64>())
                .collect::<std::result::Result<Vec<_>, _>>()
                .map_err(|_| {
                    Error::Input(format!(
                        "{}: line {}: a performance is not a number",
                        dir.join(REPLICATIONS_CSV).display(),
                        line + 2
                    ))
                })?;
            let expected = Expected {
                identity,
                params: &share.run.params,
                trials: cell.trials,
                final_performance: &final_performance,
                stopped: fields.last().is_some_and(|f| !f.is_empty()),
                said_by: &dir.join(EXPERIMENT_JSON),
            };
            read_checked(&log, &expected).map_err(|e| {
                Error::Input(format!("{e} ({}); finish that shard again or restore the file", s.name()))
            })?;
        }
    }
    Ok(())
}

/// A share's rows from its `replications.csv`, checked for header, count,
/// and whole rows (every field, the last line ended).
fn shard_rows(share: &Share, dir: &Path) -> Result<Vec<String>> {
    let path = dir.join(REPLICATIONS_CSV);
    let text = std::fs::read_to_string(&path).map_err(|e| Error::unreadable("", &path, e))?;
    let mut lines = text.lines();
    if lines.next() != Some(csv_header(share.run.params.objects.len()).as_str()) {
        return Err(Error::Input(format!("{}: not a {REPLICATIONS_CSV} of this imsim", path.display())));
    }
    let rows: Vec<String> = lines.map(String::from).collect();
    let fields = csv_header(share.run.params.objects.len()).split(',').count();
    if let Some((i, _)) = rows.iter().enumerate().find(|(_, r)| r.split(',').count() != fields) {
        return Err(Error::Input(format!(
            "{}: line {} is cut short or damaged (not {fields} fields)",
            path.display(),
            i + 2
        )));
    }
    if !text.ends_with('\n') {
        return Err(Error::Input(format!("{}: cut short (its last line is not ended)", path.display())));
    }
    if rows.len() != share.replications.len() {
        return Err(Error::Input(format!(
            "{}: {} rows, the shard has {} replications here",
            path.display(),
            rows.len(),
            share.replications.len()
        )));
    }
    Ok(rows)
}

/// Writes the merged experiment (everything checked) into `out`, which
/// will be moved to `shown` (the paths the messages name).
fn write(
    experiment: &Experiment,
    shards: &[ShardDir],
    out: &Path,
    shown: &Path,
) -> Result<(Gathered, Option<Error>)> {
    report::write_experiment_json(out, experiment)?;
    let mut gathered = Gathered::default();
    let mut summaries = Vec::new();
    let mut faults = Vec::new();
    for whole in shard::shares(experiment, 0..shard::total(experiment)) {
        let dir = whole.dir(out)?;
        if whole.variant.is_some() {
            outdir::create_dir(&dir)?;
            report::write_experiment_json(&dir, &whole.run)?;
        }
        let mut csv = csv_header(whole.run.params.objects.len());
        csv.push('\n');
        for s in shards {
            let Some(share) = shard::shares(experiment, s.manifest.replications.clone())
                .into_iter()
                .find(|share| share.offset == whole.offset)
            else {
                continue;
            };
            let from = share.dir(&s.dir)?;
            for row in shard_rows(&share, &from)? {
                csv.push_str(&row);
                csv.push('\n');
            }
            gather_logs(&share, &from, &dir, &mut gathered)?;
        }
        write_atomic(&dir.join(REPLICATIONS_CSV), csv.as_bytes())?;
        if whole.variant.is_none() {
            write_job_table(out)?;
        }
        let keys = read_rep_keys(&dir.join(REPLICATIONS_CSV))?;
        let dir_shown = whole.dir(shown)?;
        faults.extend(csv.lines().skip(1).filter_map(|l| fault_of(l, &dir_shown)));
        let cells = report::write(&dir, &whole.run, &keys)?;
        crate::out!("{}", table(&cells));
        crate::outln!("results written to {}", dir_shown.display());
        if let Some(name) = whole.variant {
            summaries.push((name, cells));
        }
    }
    if !experiment.variants.is_empty() {
        write_job_table(out)?;
        report::write_variants(out, &summaries)?;
        crate::outln!("variants summarised in {}", shown.join(VARIANTS_CSV).display());
    }
    let fault = faults.first().map(|first| {
        Error::Check(format!(
            "{} of {} replications stopped early (first: {first})",
            faults.len(),
            shard::total(experiment),
        ))
    });
    Ok((gathered, fault))
}

/// The fault of a `replications.csv` row (its last column), described as
/// `imsim experiment` does, if the replication stopped early.
fn fault_of(row: &str, dir: &Path) -> Option<String> {
    let f: Vec<&str> = row.split(',').collect();
    let fault = f.last().filter(|x| !x.is_empty())?;
    Some(format!(
        "{} replication {} with seed {}: {fault}; every row, finished or stopped, is in {}",
        f[0],
        f.get(2).unwrap_or(&"?"),
        f.get(3).unwrap_or(&"?"),
        dir.join(REPLICATIONS_CSV).display()
    ))
}

/// Hard-links (or, where that fails, copies) the logs of a share from the
/// shard's directory `from` into the merged directory `to`.
fn gather_logs(share: &Share, from: &Path, to: &Path, gathered: &mut Gathered) -> Result<()> {
    for (c, init) in share.inits().iter() {
        let cell = &share.run.cells[c];
        let src = replication_log_path(from, cell.condition, cell.predictor_lr, init.id);
        let dst = replication_log_path(to, cell.condition, cell.predictor_lr, init.id);
        let fail = |e: std::io::Error| {
            Error::Output(format!("cannot gather {} into {}: {e}", src.display(), dst.display()))
        };
        if let Some(parent) = dst.parent() {
            std::fs::create_dir_all(parent).map_err(fail)?;
        }
        outdir::remove_file(&dst, "an old log")?;
        if std::fs::hard_link(&src, &dst).is_ok() {
            gathered.linked += 1;
        } else {
            std::fs::copy(&src, &dst).map_err(fail)?;
            gathered.copied += 1;
        }
    }
    Ok(())
}
