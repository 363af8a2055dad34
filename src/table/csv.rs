//! [`CsvTable`]: the table as CSV, for readers without Arrow: a header line
//! of [`COLUMNS`], then one line per row; floats in shortest
//! round-trip form (Rust's `Display`, as `replications.csv`), so parsing a
//! field gives back the very `f64`. No field needs quoting: names are plain.

use super::columns::COLUMNS;
use super::rows::{Rows, Table};
use crate::error::{Error, Result};
use crate::outdir::files::Staged;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A CSV file being written.
pub struct CsvTable {
    path: PathBuf,
    file: Staged,
    line: String,
}

impl CsvTable {
    /// Starts the file at `path` with its header (written beside it,
    /// renamed at the end).
    pub fn create(path: &Path) -> Result<Self> {
        let mut table = Self { path: path.to_path_buf(), file: Staged::create(path)?, line: String::new() };
        let header: Vec<&str> = COLUMNS.iter().map(|c| c.0).collect();
        table.line = header.join(",");
        table.line.push('\n');
        table.flush_line()?;
        Ok(table)
    }

    fn flush_line(&mut self) -> Result<()> {
        let r = self.file.write_all(self.line.as_bytes());
        self.line.clear();
        r.map_err(|e| Error::io("write", &self.path, e))
    }
}

/// A string column's value as text.
fn text(b: &parquet::data_type::ByteArray) -> &str {
    b.as_utf8().unwrap_or_default()
}

impl Table for CsvTable {
    fn write(&mut self, rows: &Rows) -> Result<()> {
        use std::fmt::Write as _;
        for i in 0..rows.len() {
            let _ = writeln!(
                self.line,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                text(&rows.variant[i]),
                text(&rows.condition[i]),
                rows.predictor_lr[i],
                rows.replication[i],
                rows.seed[i],
                rows.evaluation[i],
                rows.trial[i],
                rows.moves[i],
                rows.task[i],
                text(&rows.task_class[i]),
                rows.performance[i],
                rows.probability[i],
                rows.k[i],
                rows.share[i],
                rows.predictor[i],
            );
            if self.line.len() > 1 << 16 {
                self.flush_line()?;
            }
        }
        self.flush_line()
    }

    fn finish(self: Box<Self>) -> Result<()> {
        self.file.commit()
    }
}
