//! A job's tables as Arrow, read from what the job wrote: the
//! replications and cells (its CSV files, typed column by column as
//! [`csv`] says) and the evaluations table, built from the logs by the
//! library's own code (`imsim::table`), row group by row group, exactly as
//! `evaluations.parquet` is written: the same rows in the same order.

use crate::errors::{self, guard};
use arrow_array::builder::{Float64Builder, Int64Builder, StringBuilder, UInt64Builder};
use arrow_array::{ArrayRef, Float64Array, Int64Array, RecordBatch, StringArray, UInt8Array, UInt64Array};
use arrow_schema::{DataType, Field, Schema, SchemaRef};
use imsim::error::{Error, Result};
use imsim::outdir::layout::{CELLS_CSV, REPLICATIONS_CSV, VARIANTS_CSV, variant_dirs};
use imsim::report::cells as run_cells;
use imsim::table::rows::Rows;
use imsim::table::{COLUMNS, source};
use parquet::data_type::ByteArray;
use pyo3::prelude::*;
use pyo3_arrow::PyTable;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// `replications.csv` of the job in `dir`; for an experiment with variants,
/// every variant's, in file order, after a `variant` column (as
/// `variants.csv` has).
#[pyfunction]
pub fn replications(py: Python<'_>, dir: PathBuf) -> PyResult<PyTable> {
    let batch = py.detach(|| guard(|| replications_batch(&dir)));
    table(py, batch)
}

/// `cells.csv` of the experiment in `dir` (`variants.csv` for one with
/// variants); for a finished run, which writes no cells file, its one cell
/// as `cells.csv` would hold it (`report::cells::of_run`); `None` for
/// anything else (a shard).
#[pyfunction]
pub fn cells(py: Python<'_>, dir: PathBuf) -> PyResult<Option<PyTable>> {
    let file = [VARIANTS_CSV, CELLS_CSV].into_iter().map(|f| dir.join(f)).find(|p| p.exists());
    let batch = py.detach(|| {
        guard(|| match &file {
            Some(file) => csv::read(file, None).map(Some),
            None => match run_cells::of_run(&dir)? {
                Some(cell) => csv::read(&dir.join(CELLS_CSV), Some(&run_cells::cells_csv(&[cell]))).map(Some),
                None => Ok(None),
            },
        })
    });
    match batch {
        Ok(Some(b)) => table(py, Ok(b)).map(Some),
        Ok(None) => Ok(None),
        Err(e) => Err(errors::raise(py, &e)),
    }
}

/// The evaluations table of the finished job in `dir`: the rows
/// `evaluations.parquet` holds, from the same logs, checked the same way.
#[pyfunction]
pub fn evaluations(py: Python<'_>, dir: PathBuf) -> PyResult<PyTable> {
    let schema = evaluations_schema();
    let batches = py.detach(|| {
        guard(|| {
            source::check_finished(&dir)?;
            let mut batches = Vec::new();
            let mut rows = Rows::default();
            for entry in source::entries(&dir, None)? {
                let log = source::read(&entry)?;
                rows.push_log(&entry, &log, &mut |full| {
                    batches.push(evaluations_batch(&schema, full)?);
                    Ok(())
                })?;
            }
            if !rows.is_empty() {
                batches.push(evaluations_batch(&schema, &rows)?);
            }
            Ok(batches)
        })
    });
    let batches = batches.map_err(|e| errors::raise(py, &e))?;
    PyTable::try_new(batches, evaluations_schema())
}

/// The table of one batch, or the error raised.
fn table(py: Python<'_>, batch: Result<RecordBatch>) -> PyResult<PyTable> {
    let batch = batch.map_err(|e| errors::raise(py, &e))?;
    let schema = batch.schema();
    PyTable::try_new(vec![batch], schema)
}

/// The replications of `dir` as one batch (see [`replications`]).
fn replications_batch(dir: &Path) -> Result<RecordBatch> {
    let variants = variant_dirs(dir);
    if variants.is_empty() {
        return csv::read(&dir.join(REPLICATIONS_CSV), None);
    }
    let mut text = String::new();
    for (i, name) in variants.iter().enumerate() {
        let path = imsim::outdir::paths::child(dir, name)?.join(REPLICATIONS_CSV);
        let part = std::fs::read_to_string(&path).map_err(|e| Error::unreadable("", &path, e))?;
        for (j, line) in part.lines().enumerate() {
            match (i, j) {
                (0, 0) => text.push_str(&format!("variant,{line}\n")),
                (_, 0) => {}
                _ => text.push_str(&format!("{name},{line}\n")),
            }
        }
    }
    csv::read(&dir.join(REPLICATIONS_CSV), Some(&text))
}

/// The evaluations table's Arrow schema: [`COLUMNS`] with the types a
/// Parquet reader gives them (every column required).
fn evaluations_schema() -> SchemaRef {
    let fields = COLUMNS.iter().map(|(name, kind)| {
        let t = match *kind {
            "string" => DataType::Utf8,
            "double" => DataType::Float64,
            "int64" => DataType::Int64,
            "uint64" => DataType::UInt64,
            "uint8" => DataType::UInt8,
            other => unreachable!("a column type the table does not use: {other}"),
        };
        Field::new(*name, t, false)
    });
    Arc::new(Schema::new(fields.collect::<Vec<_>>()))
}

/// One row group of the evaluations table as a record batch.
fn evaluations_batch(schema: &SchemaRef, r: &Rows) -> Result<RecordBatch> {
    let text = |v: &[ByteArray]| -> ArrayRef {
        Arc::new(v.iter().map(|b| std::str::from_utf8(b.data()).ok()).collect::<StringArray>())
    };
    let f = |v: &[f64]| -> ArrayRef { Arc::new(Float64Array::from(v.to_vec())) };
    let i = |v: &[i64]| -> ArrayRef { Arc::new(Int64Array::from(v.to_vec())) };
    let task: UInt8Array = r.task.iter().map(|&t| u8::try_from(t).ok()).collect();
    let columns: Vec<ArrayRef> = vec![
        text(&r.variant),
        text(&r.condition),
        f(&r.predictor_lr),
        i(&r.replication),
        Arc::new(UInt64Array::from(r.seed.clone())),
        i(&r.evaluation),
        i(&r.trial),
        i(&r.moves),
        Arc::new(task),
        text(&r.task_class),
        f(&r.performance),
        f(&r.probability),
        f(&r.k),
        f(&r.share),
        f(&r.predictor),
    ];
    RecordBatch::try_new(schema.clone(), columns)
        .map_err(|e| Error::Output(format!("cannot build the evaluations table: {e}")))
}

/// CSV files as record batches: a column is `int64` when every value is
/// a whole number (`uint64` when one is beyond `int64`), else `float64`
/// when every value is a number, else `utf8`; an empty field is null (as
/// `pandas.read_csv` types them). Numbers parse exactly: Rust writes each
/// float in its shortest round-trip form, and reads it back to the same bits.
pub mod csv {
    use super::*;

    /// Reads `path` (or `text`, said to come from `path`) as one batch.
    pub fn read(path: &Path, text: Option<&str>) -> Result<RecordBatch> {
        let owned;
        let text = match text {
            Some(t) => t,
            None => {
                owned = std::fs::read_to_string(path).map_err(|e| Error::unreadable("", path, e))?;
                &owned
            }
        };
        let mut lines = text.lines().filter(|l| !l.is_empty());
        let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        if let Some((i, _)) = rows.iter().enumerate().find(|(_, r)| r.len() != header.len()) {
            return Err(Error::Input(format!(
                "{}: line {}: {} fields, the header {}",
                path.display(),
                i + 2,
                rows[i].len(),
                header.len()
            )));
        }
        let mut fields = Vec::new();
        let mut columns: Vec<ArrayRef> = Vec::new();
        for (c, name) in header.iter().enumerate() {
            let values: Vec<&str> = rows.iter().map(|r| r[c]).collect();
            let column = column(&values);
            fields.push(Field::new(*name, column.data_type().clone(), true));
            columns.push(column);
        }
        let schema = Arc::new(Schema::new(fields));
        RecordBatch::try_new(schema, columns)
            .map_err(|e| Error::Input(format!("{}: cannot make a table of it: {e}", path.display())))
    }

    /// One column, typed by its values.
    fn column(values: &[&str]) -> ArrayRef {
        let present = || values.iter().filter(|v| !v.is_empty());
        if present().all(|v| v.parse::<i64>().is_ok()) && present().next().is_some() {
            let mut b = Int64Builder::new();
            values.iter().for_each(|v| b.append_option(v.parse().ok()));
            Arc::new(b.finish())
        } else if present().all(|v| v.parse::<u64>().is_ok()) && present().next().is_some() {
            let mut b = UInt64Builder::new();
            values.iter().for_each(|v| b.append_option(v.parse().ok()));
            Arc::new(b.finish())
        } else if present().all(|v| v.parse::<f64>().is_ok()) && present().next().is_some() {
            let mut b = Float64Builder::new();
            values.iter().for_each(|v| b.append_option(v.parse().ok()));
            Arc::new(b.finish())
        } else {
            let mut b = StringBuilder::new();
            values.iter().for_each(|v| b.append_option((!v.is_empty()).then_some(*v)));
            Arc::new(b.finish())
        }
    }
}
