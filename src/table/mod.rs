//! The evaluations table (issue 24): one row per (replication, evaluation,
//! task) of a job, every `/eval` record of its MCAP logs at full precision
//! (docs/model.md §5), as `evaluations.parquet` beside `replications.csv`
//! (or as CSV, `imsim export --format csv`). Columns: [`COLUMNS`]; the long
//! form is `docs/tables.md`.
//!
//! The table is always made the same way, from the logs: every job writes a
//! log per replication (level `summary` or richer), and at its end, before
//! its finished marker, [`write()`] reads them back in the job's replication
//! order (the rows of each `replications.csv`, variants in file order) and
//! streams row groups of [`ROW_GROUP_ROWS`] rows to the file. `imsim merge`
//! and `imsim export` call the same function on the same logs, so the bytes
//! cannot depend on threads, group sizes, shards or a resume: those change
//! neither the logs' records nor the order they are read in.
//!
//! - [`source`]: the job's replications, found from its directory, and their
//!   logs, read and checked as `imsim inspect` checks them;
//! - [`rows`]: a row group's worth of rows, column by column;
//! - [`parquet`] and [`csv`]: the two ways to write them.

pub mod columns;
pub mod csv;
pub mod parquet;
pub mod rows;
pub mod source;

pub use columns::{COLUMNS, Format, ROW_GROUP_ROWS};

use crate::error::Result;
use crate::outdir::files::tmp_path;
use crate::outdir::layout::EVALUATIONS_PARQUET;
use rows::{Rows, Table};
use std::path::Path;

/// Writes the table of the job whose output directory is `dir` to `path`
/// in `format`, from the job's logs (see the module docs); returns the rows
/// written. A log that is missing, damaged or not the one its
/// `replications.csv` row names is a one-line [`Error::Input`](crate::error::Error::Input), and
/// `path` is left as it was.
pub fn write(dir: &Path, format: Format, path: &Path) -> Result<u64> {
    write_of(dir, format, path, None)
}

/// [`write()`], with the run job's own description for a run's table
/// (written before its `results.json`).
fn write_of(dir: &Path, format: Format, path: &Path, run: Option<&source::RunSpec>) -> Result<u64> {
    let entries = source::entries(dir, run)?;
    let mut table: Box<dyn Table> = match format {
        Format::Parquet => Box::new(parquet::ParquetTable::create(path)?),
        Format::Csv => Box::new(csv::CsvTable::create(path)?),
    };
    let mut rows = Rows::default();
    let mut total = 0u64;
    let filled = entries.iter().try_for_each(|entry| {
        let log = source::read(entry)?;
        rows.push_log(entry, &log, &mut |full| {
            total += full.len() as u64;
            table.write(full)
        })
    });
    let done = filled.and_then(|()| {
        if !rows.is_empty() {
            total += rows.len() as u64;
            table.write(&rows)?;
        }
        table.finish()
    });
    if done.is_err() {
        let _ = std::fs::remove_file(tmp_path(path));
    }
    done.map(|()| total)
}

/// Writes `dir/evaluations.parquet`: the end of every job, before its
/// finished marker.
pub fn write_job_table(dir: &Path) -> Result<u64> {
    write(dir, Format::Parquet, &dir.join(EVALUATIONS_PARQUET))
}

/// [`write_job_table`] of a run, described by `run` (its `results.json`,
/// the finished marker, is written after).
pub fn write_run_table(dir: &Path, run: &source::RunSpec) -> Result<u64> {
    write_of(dir, Format::Parquet, &dir.join(EVALUATIONS_PARQUET), Some(run))
}
