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

pub mod csv;
pub mod parquet;
pub mod rows;
pub mod source;

use crate::error::Result;
use rows::Rows;
use std::path::Path;

/// The table's file name in a job's directory.
pub const EVALUATIONS: &str = "evaluations.parquet";

/// Rows per row group (the last one holds the rest): 2¹⁷, about 41
/// replications of 401 evaluations × 8 tasks, so the paper matrix's
/// 1,668,160 rows are 13 groups and a group's buffers stay near 20 MB.
pub const ROW_GROUP_ROWS: usize = 1 << 17;

/// The table's columns, in file order: name, Parquet type, meaning.
pub const COLUMNS: [(&str, &str, &str); 15] = [
    ("variant", "string", "the model variant (empty when the experiment has none)"),
    ("condition", "string", "the condition: tp, tp-pi, sp, sap, sp-td, sap-td, random"),
    ("predictor_lr", "double", "the predictor learning rate η_p (0 for random)"),
    ("replication", "int64", "the replication's index within its cell"),
    ("seed", "uint64", "the replication's seed (docs/model.md §7)"),
    ("evaluation", "int64", "the evaluation's index within the replication (0: before training)"),
    ("trial", "int64", "training trials done at the evaluation"),
    ("moves", "int64", "training moves done at the evaluation"),
    ("task", "uint8", "the task (object) index"),
    ("task_class", "string", "the task's class in the configuration: easy, difficult, impossible"),
    ("performance", "double", "touches / evaluation trials of the task's expert"),
    ("probability", "double", "the selector's probability of choosing the task"),
    ("k", "double", "the selector unit K of the task"),
    ("share", "double", "the task's share of the training trials since the previous evaluation"),
    (
        "predictor",
        "double",
        "tp, tp-pi: u; sp, sap, sp-td, sap-td: mean p of the task's trials since the previous evaluation",
    ),
];

/// A file format of the table.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Apache Parquet, zstd-compressed (default).
    #[default]
    Parquet,
    /// CSV with a header line, floats in shortest round-trip form.
    Csv,
}

/// Where one format's rows go, one row group at a time.
pub trait Table {
    /// Writes `rows` as the next row group.
    fn write(&mut self, rows: &Rows) -> Result<()>;
    /// Completes the file (footer, sync, rename into place).
    fn finish(self: Box<Self>) -> Result<()>;
}

/// Writes the table of the job whose output directory is `dir` to `path`
/// in `format`, from the job's logs (see the module docs); returns the rows
/// written. A log that is missing, damaged or not the one its
/// `replications.csv` row names is a one-line [`Error::Input`](crate::error::Error::Input), and
/// `path` is left as it was.
pub fn write(dir: &Path, format: Format, path: &Path) -> Result<u64> {
    let entries = source::entries(dir)?;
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
    write(dir, Format::Parquet, &dir.join(EVALUATIONS))
}

/// The temporary file a table is written to before it is renamed to `path`.
fn tmp_path(path: &Path) -> std::path::PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".tmp");
    path.with_file_name(name)
}

/// A file written through a buffer into [`tmp_path`], then synced and
/// renamed to its path, like [`write_atomic`](crate::outdir::write_atomic).
struct Staged {
    path: std::path::PathBuf,
    file: std::io::BufWriter<std::fs::File>,
}

impl Staged {
    fn create(path: &Path) -> Result<Self> {
        let tmp = tmp_path(path);
        let file = std::fs::File::create(&tmp).map_err(|e| crate::error::Error::io("write", path, e))?;
        Ok(Self { path: path.to_path_buf(), file: std::io::BufWriter::with_capacity(1 << 20, file) })
    }

    fn commit(self) -> Result<()> {
        let fail = |e: std::io::Error| crate::error::Error::io("write", &self.path, e);
        let file = self.file.into_inner().map_err(|e| fail(e.into_error()))?;
        file.sync_all().map_err(fail)?;
        std::fs::rename(tmp_path(&self.path), &self.path).map_err(fail)
    }
}

impl std::io::Write for Staged {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.file.write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}
