//! The names of what a job leaves in its output directory, and which of
//! them mark it as holding finished results (and whose).

use std::path::Path;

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

/// The files whose presence marks finished results, each with the job that
/// writes it, in the order they are looked for.
const FINISHED: [(&str, &str); 4] = [
    (RESULTS_JSON, "`imsim run`"),
    (VARIANTS_CSV, "`imsim experiment` (with variants)"),
    (CELLS_CSV, "`imsim experiment` or `imsim merge`"),
    (SHARD_JSON, "`imsim experiment --shard`"),
];

/// The file that marks the finished results `dir` holds and what wrote
/// them (e.g. "`imsim run`"); `None` when it holds none.
pub fn finished_by(dir: &Path) -> Option<(&'static str, &'static str)> {
    FINISHED.into_iter().find(|(file, _)| dir.join(file).exists())
}
