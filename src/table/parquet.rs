//! [`ParquetTable`]: the table as Apache Parquet, through the `parquet`
//! crate's column writer (no Arrow): every column required, zstd pages,
//! dictionaries for the repeated values, page statistics. The writer's
//! `created_by` and key-value metadata name imsim's version and the table
//! only, never the machine or the run, so equal rows give equal bytes.

use super::columns::{COLUMNS, ROW_GROUP_ROWS};
use super::rows::{Rows, Table};
use crate::error::{Error, Result};
use crate::outdir::files::Staged;
use parquet::basic::{Compression, ZstdLevel};
use parquet::data_type::{ByteArrayType, DataType, DoubleType, Int32Type, Int64Type};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::{EnabledStatistics, WriterProperties, WriterVersion};
use parquet::file::writer::{SerializedFileWriter, SerializedRowGroupWriter};
use parquet::schema::parser::parse_message_type;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The zstd level of the pages (zstd's default).
pub const ZSTD_LEVEL: i32 = 3;

/// The Parquet schema of [`COLUMNS`].
pub const SCHEMA: &str = "message evaluations {
  REQUIRED BYTE_ARRAY variant (STRING);
  REQUIRED BYTE_ARRAY condition (STRING);
  REQUIRED DOUBLE predictor_lr;
  REQUIRED INT64 replication;
  REQUIRED INT64 seed (INTEGER(64, false));
  REQUIRED INT64 evaluation;
  REQUIRED INT64 trial;
  REQUIRED INT64 moves;
  REQUIRED INT32 task (INTEGER(8, false));
  REQUIRED BYTE_ARRAY task_class (STRING);
  REQUIRED DOUBLE performance;
  REQUIRED DOUBLE probability;
  REQUIRED DOUBLE k;
  REQUIRED DOUBLE share;
  REQUIRED DOUBLE predictor;
}";

/// The key-value metadata of every file: what it is, nothing of the run.
fn metadata() -> Vec<KeyValue> {
    let columns: Vec<&str> = COLUMNS.iter().map(|c| c.0).collect();
    vec![
        KeyValue::new("imsim.table".into(), "evaluations".to_string()),
        KeyValue::new(
            "imsim.rows".into(),
            format!("one per (replication, evaluation, task): {}", columns.join(", ")).to_string(),
        ),
        KeyValue::new(
            "imsim.order".into(),
            "the job's replication order (variants, cells, replications), then evaluation, then task"
                .to_string(),
        ),
    ]
}

/// The writer's settings, every one that shapes the bytes pinned.
fn properties() -> Result<WriterProperties> {
    let level = ZstdLevel::try_new(ZSTD_LEVEL).map_err(|e| Error::Output(format!("zstd level: {e}")))?;
    Ok(WriterProperties::builder()
        .set_created_by(format!("imsim {}", env!("CARGO_PKG_VERSION")))
        .set_key_value_metadata(Some(metadata()))
        .set_writer_version(WriterVersion::PARQUET_1_0)
        .set_compression(Compression::ZSTD(level))
        .set_dictionary_enabled(true)
        .set_statistics_enabled(EnabledStatistics::Page)
        .set_max_row_group_row_count(Some(ROW_GROUP_ROWS))
        .set_data_page_row_count_limit(20_000)
        .set_data_page_size_limit(1 << 20)
        .set_dictionary_page_size_limit(1 << 20)
        .set_write_batch_size(1024)
        .build())
}

/// A Parquet file being written, row group by row group.
pub struct ParquetTable {
    path: PathBuf,
    writer: SerializedFileWriter<Staged>,
    /// Scratch: the seeds as Parquet stores an unsigned 64-bit integer.
    seeds: Vec<i64>,
}

impl ParquetTable {
    /// Starts the file at `path` (written beside it, renamed at the end).
    pub fn create(path: &Path) -> Result<Self> {
        let schema = Arc::new(parse_message_type(SCHEMA).map_err(|e| Error::Output(format!("schema: {e}")))?);
        let writer = SerializedFileWriter::new(Staged::create(path)?, schema, Arc::new(properties()?))
            .map_err(|e| fail(path, e))?;
        Ok(Self { path: path.to_path_buf(), writer, seeds: Vec::new() })
    }
}

fn fail(path: &Path, e: parquet::errors::ParquetError) -> Error {
    Error::Output(format!("cannot write {}: {e}", path.display()))
}

/// Writes the next column of `group`: `values`, all of them.
fn column<T: DataType>(
    group: &mut SerializedRowGroupWriter<'_, Staged>,
    values: &[T::T],
) -> parquet::errors::Result<()> {
    let mut c = group
        .next_column()?
        .ok_or_else(|| parquet::errors::ParquetError::General("more columns than the schema".into()))?;
    c.typed::<T>().write_batch(values, None, None)?;
    c.close()
}

impl Table for ParquetTable {
    fn write(&mut self, rows: &Rows) -> Result<()> {
        // Bit for bit: Parquet's UINT64 is an INT64 read as unsigned.
        self.seeds.clear();
        self.seeds.extend(rows.seed.iter().map(|&s| s as i64));
        let mut g = self.writer.next_row_group().map_err(|e| fail(&self.path, e))?;
        let written = (|| {
            column::<ByteArrayType>(&mut g, &rows.variant)?;
            column::<ByteArrayType>(&mut g, &rows.condition)?;
            column::<DoubleType>(&mut g, &rows.predictor_lr)?;
            column::<Int64Type>(&mut g, &rows.replication)?;
            column::<Int64Type>(&mut g, &self.seeds)?;
            column::<Int64Type>(&mut g, &rows.evaluation)?;
            column::<Int64Type>(&mut g, &rows.trial)?;
            column::<Int64Type>(&mut g, &rows.moves)?;
            column::<Int32Type>(&mut g, &rows.task)?;
            column::<ByteArrayType>(&mut g, &rows.task_class)?;
            column::<DoubleType>(&mut g, &rows.performance)?;
            column::<DoubleType>(&mut g, &rows.probability)?;
            column::<DoubleType>(&mut g, &rows.k)?;
            column::<DoubleType>(&mut g, &rows.share)?;
            column::<DoubleType>(&mut g, &rows.predictor)?;
            g.close().map(|_| ())
        })();
        written.map_err(|e| fail(&self.path, e))
    }

    fn finish(self: Box<Self>) -> Result<()> {
        let Self { path, writer, .. } = *self;
        let staged = writer.into_inner().map_err(|e| fail(&path, e))?;
        staged.commit()
    }
}
