//! The names of everything imsim writes or reads in an output directory,
//! each spelled once, here: files and directories as constants, patterned
//! names (a replication's log, a group's checkpoint, a condition's figure,
//! the default output directories) as functions. Which of them mark a
//! directory finished, and whose, is [`super::holds`]'s.

use imsim_systems::Condition;
use std::path::{Path, PathBuf};

/// `imsim run`'s summary, written last: a run's directory holding it is finished.
pub const RESULTS_JSON: &str = "results.json";

/// An experiment's (or a variant's) per-cell summary, written last: its
/// directory holding it is finished.
pub const CELLS_CSV: &str = "cells.csv";

/// The summary over an experiment's variants, written last: an experiment
/// with variants holding it is finished.
pub const VARIANTS_CSV: &str = "variants.csv";

/// The shard manifest: a directory holding it is a shard's
/// (`imsim experiment --shard K/N`).
pub const SHARD_JSON: &str = "shard.json";

/// Every run's and experiment's rows, one per replication.
pub const REPLICATIONS_CSV: &str = "replications.csv";

/// The resolved experiment (and each variant's).
pub const EXPERIMENT_JSON: &str = "experiment.json";

/// A run's learning curves (`crate::report::curves`).
pub const CURVES_PNG: &str = "curves.png";

/// An experiment's (or a variant's) Figure 3: every cell's statistics.
pub const FIG3_PNG: &str = "fig3.png";

/// An experiment's figure over its variants' cells.
pub const FIG_VARIANTS_PNG: &str = "fig-variants.png";

/// A job's evaluations table (`crate::table`).
pub const EVALUATIONS_PARQUET: &str = "evaluations.parquet";

/// The evaluations table as `imsim export --format csv` writes it.
pub const EVALUATIONS_CSV: &str = "evaluations.csv";

/// The lock file of an output directory (`super::lock`); it stays.
pub const LOCK_FILE: &str = "imsim.lock";

/// A job's MCAP logs, one per replication.
pub const LOGS: &str = "logs";

/// The extension of an MCAP log.
pub const MCAP_EXT: &str = "mcap";

/// The extension of a log being rebuilt on resume, renamed to its log
/// once whole.
pub const PART_EXT: &str = "mcap.part";

/// The extension of the figures (a log's Figures 4-5 beside it among them).
pub const PNG_EXT: &str = "png";

/// The suffix of the temporary file an atomic write renames into place.
pub const TMP_SUFFIX: &str = ".tmp";

/// A job's checkpoints (while it runs, or after an interruption).
pub const CHECKPOINT: &str = "checkpoint";

/// A checkpoint directory's record of the replication that runs alone.
pub const ALONE: &str = "alone";

/// A checkpoint directory's manifest: the job `imsim resume` runs again.
pub const MANIFEST_JSON: &str = "manifest.json";

/// The checkpoint directory of the output directory `out` (`out/checkpoint`).
pub fn checkpoint_dir(out: &Path) -> PathBuf {
    out.join(CHECKPOINT)
}

/// The manifest of the checkpoint directory `dir`.
pub fn manifest_file(dir: &Path) -> PathBuf {
    dir.join(MANIFEST_JSON)
}

/// The checkpoint file of group `group` (the runner's groups of
/// `--group-size` replications) in the checkpoint directory `dir`:
/// `group-NNNNN.ckpt`.
pub fn group_file(dir: &Path, group: usize) -> PathBuf {
    dir.join(format!("{GROUP_PREFIX}{group:05}{GROUP_SUFFIX}"))
}

/// What every group file's name starts with.
const GROUP_PREFIX: &str = "group-";

/// What every group file's name ends with.
const GROUP_SUFFIX: &str = ".ckpt";

/// Whether `name` is a group file's ([`group_file`]), its index aside.
pub fn is_group_file(name: &str) -> bool {
    name.starts_with(GROUP_PREFIX) && name.ends_with(GROUP_SUFFIX)
}

/// The group whose checkpoint file is named `name`, if it is one's.
pub fn group_index(name: &str) -> Option<usize> {
    name.strip_prefix(GROUP_PREFIX)?.strip_suffix(GROUP_SUFFIX)?.parse().ok()
}

/// Where replication `k` of cell (`condition`, η_p `lr`) writes its log
/// under the output directory `dir`: `dir/logs/<condition>/lr-<η_p>/rep-<k>.mcap`
/// (η_p in [`super::paths::number`]'s form).
pub fn log_file(dir: &Path, condition: Condition, lr: f64, k: u32) -> PathBuf {
    let lr = super::paths::number(lr);
    dir.join(LOGS).join(condition.name()).join(format!("lr-{lr}")).join(format!("rep-{k}.{MCAP_EXT}"))
}

/// The name of the Figures 4-5 of a condition's representative
/// replication in an experiment's directory: `fig4-5-<condition>.png`.
pub fn fig45_file(condition: Condition) -> String {
    format!("{FIG45_PREFIX}{}.{PNG_EXT}", condition.name())
}

/// What every [`fig45_file`] starts with.
const FIG45_PREFIX: &str = "fig4-5-";

/// The directory beside `dir` (same file system) in which this process
/// stages what it installs into `dir`: `.<name>.imsim-<pid>`.
pub fn staging_dir(dir: &Path) -> PathBuf {
    let name = dir.file_name().map_or_else(|| "out".into(), |n| n.to_string_lossy().to_string());
    dir.with_file_name(format!(".{name}.imsim-{}", std::process::id()))
}

/// Where `imsim run` writes without `--out`:
/// `out/run-<condition>-lr-<η_p>-seed-<seed>`, and `-shard-K-of-N` for a shard.
pub fn default_run_dir(condition: Condition, lr: f64, seed: u64, shard: Option<(u32, u32)>) -> PathBuf {
    let lr = super::paths::number(lr);
    PathBuf::from(format!("out/run-{condition}-lr-{lr}-seed-{seed}{}", shard_suffix(shard)))
}

/// Where `imsim experiment` writes without `--out`:
/// `out/experiment-<name>-seed-<seed>`, and `-shard-K-of-N` for a shard.
pub fn default_experiment_dir(name: &str, seed: u64, shard: Option<(u32, u32)>) -> PathBuf {
    PathBuf::from(format!("out/experiment-{name}-seed-{seed}{}", shard_suffix(shard)))
}

/// A default output directory's part for shard K of N (`-shard-K-of-N`), or
/// nothing.
fn shard_suffix(shard: Option<(u32, u32)>) -> String {
    shard.map_or(String::new(), |(k, n)| format!("-shard-{k}-of-{n}"))
}

/// The file of a checkpoint directory `dir` naming the replication that
/// runs in a group of its own (`crate::runner::layout`), when one does.
pub fn alone_file(dir: &Path) -> PathBuf {
    dir.join(ALONE)
}

/// Whether imsim writes an entry of this name into an output directory (or
/// a variant's): the results, summaries, figures, logs and checkpoints, the
/// evaluations table in either format (a job writes `evaluations.parquet`,
/// `imsim export` either), and the temporary files of atomic writes; not
/// the lock, which stays.
pub fn is_written(name: &str) -> bool {
    let name = name.strip_suffix(TMP_SUFFIX).unwrap_or(name);
    [RESULTS_JSON, REPLICATIONS_CSV, CELLS_CSV, VARIANTS_CSV, EXPERIMENT_JSON, SHARD_JSON, LOGS, CHECKPOINT]
        .contains(&name)
        || [FIG3_PNG, FIG_VARIANTS_PNG, CURVES_PNG, EVALUATIONS_PARQUET, EVALUATIONS_CSV].contains(&name)
        || name.starts_with(FIG45_PREFIX) && Path::new(name).extension().is_some_and(|e| e == PNG_EXT)
}

/// The variant directories an earlier job left in `dir`: the names its
/// `experiment.json` lists (none when there is none, or it has no variants).
/// Only these sub-directories are imsim's; any other is the user's.
pub fn variant_dirs(dir: &Path) -> Vec<String> {
    let Ok(bytes) = std::fs::read(dir.join(EXPERIMENT_JSON)) else { return Vec::new() };
    let Ok(json) = serde_json::from_slice::<serde_json::Value>(&bytes) else { return Vec::new() };
    json["variants"]
        .as_array()
        .map(|vs| vs.iter().filter_map(|v| v["name"].as_str().map(str::to_string)).collect())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The patterned names, spelled out as the docs and users see them.
    #[test]
    fn patterned_names_read_back_and_are_imsims() {
        let ckpt = Path::new("out/checkpoint");
        assert_eq!(group_file(ckpt, 3), Path::new("out/checkpoint/group-00003.ckpt"));
        for group in [0, 3, 99_999, 123_456] {
            let name = group_file(ckpt, group).file_name().unwrap().to_str().unwrap().to_string();
            assert!(is_group_file(&name));
            assert_eq!(group_index(&name), Some(group));
        }
        assert_eq!((group_index("group-x.ckpt"), is_group_file("group-x.ckpt")), (None, true));
        assert!(!is_group_file("manifest.json") && group_index("alone").is_none());
        assert_eq!(
            log_file(Path::new("d"), Condition::SapTd, 0.05, 7),
            Path::new("d/logs/sap-td/lr-0.05/rep-7.mcap")
        );
        assert_eq!(fig45_file(Condition::Tp), "fig4-5-tp.png");
        assert!(is_written(&fig45_file(Condition::Tp)) && is_written("fig4-5-tp.png.tmp"));
        assert!(!is_written("fig4-5-tp.txt") && !is_written(LOCK_FILE) && !is_written("notes.png"));
        let shard = Some((2, 4));
        assert_eq!(default_run_dir(Condition::Tp, 0.05, 1, None), Path::new("out/run-tp-lr-0.05-seed-1"));
        assert_eq!(
            default_experiment_dir("paper", 7, shard),
            Path::new("out/experiment-paper-seed-7-shard-2-of-4")
        );
        let staged = staging_dir(Path::new("a/b"));
        assert_eq!(staged, Path::new(&format!("a/.b.imsim-{}", std::process::id())));
    }
}
