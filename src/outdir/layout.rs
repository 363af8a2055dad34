//! The names of what a job leaves in its output directory, and which of
//! them mark it as holding finished results (and whose).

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

/// A job's MCAP logs, one per replication.
pub const LOGS: &str = "logs";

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
/// `--group-size` replications) in the checkpoint directory `dir`.
pub fn group_file(dir: &Path, group: usize) -> PathBuf {
    dir.join(format!("group-{group:05}.ckpt"))
}

/// The file of a checkpoint directory `dir` naming the replication that
/// runs in a group of its own (`crate::runner::layout`), when one does.
pub fn alone_file(dir: &Path) -> PathBuf {
    dir.join(ALONE)
}

/// The files whose presence marks finished results, each with the job that
/// writes it, in the order they are looked for.
const FINISHED: [(&str, &str); 4] = [
    (RESULTS_JSON, "`imsim run`"),
    (VARIANTS_CSV, "`imsim experiment` (with variants)"),
    (CELLS_CSV, "`imsim experiment` or `imsim merge`"),
    (SHARD_JSON, "`imsim experiment --shard`"),
];

/// Whether imsim writes an entry of this name into an output directory (or
/// a variant's): the results, summaries, figures, logs and checkpoints, and
/// the temporary files of atomic writes; not the lock, which stays.
pub fn is_written(name: &str) -> bool {
    let name = name.strip_suffix(".tmp").unwrap_or(name);
    [RESULTS_JSON, REPLICATIONS_CSV, CELLS_CSV, VARIANTS_CSV, EXPERIMENT_JSON, SHARD_JSON, LOGS, CHECKPOINT]
        .contains(&name)
        || ["fig3.png", "fig-variants.png", CURVES_PNG, "evaluations.parquet"].contains(&name)
        || name.starts_with("fig4-5-") && name.ends_with(".png")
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

/// Whether a file of this name marks the results of its directory finished.
pub fn is_marker(name: &str) -> bool {
    FINISHED.iter().any(|(file, _)| *file == name)
}

/// The file that marks the finished results `dir` holds and what wrote
/// them (e.g. "`imsim run`"); `None` when it holds none.
pub fn finished_by(dir: &Path) -> Option<(&'static str, &'static str)> {
    FINISHED.into_iter().find(|(file, _)| dir.join(file).exists())
}
