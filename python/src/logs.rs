//! `read_log`: a replication's MCAP log, checked as `imsim inspect` checks
//! it, as a table of its messages: one channel's (a JSON channel's fields
//! as columns), or every channel's (the raw payloads).

use crate::errors::{self, guard};
use arrow_array::builder::{
    BinaryBuilder, BooleanBuilder, Float64Builder, Int64Builder, ListBuilder, StringBuilder, UInt64Builder,
};
use arrow_array::{ArrayRef, RecordBatch};
use arrow_schema::{Field, Schema};
use imsim::error::{Error, Result};
use imsim::log::{check_mcap_chunks, read_file, read_log_bytes};
use pyo3::prelude::*;
use pyo3_arrow::PyTable;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One message of the log.
struct Message {
    topic: String,
    encoding: String,
    log_time: u64,
    sequence: u32,
    data: Vec<u8>,
}

/// The messages of `channel` (e.g. `/eval`) in the log at `path`, or of
/// every channel when `None`, after the checks of `imsim inspect`.
#[pyfunction]
#[pyo3(signature = (path, channel=None))]
pub fn read_log(py: Python<'_>, path: PathBuf, channel: Option<String>) -> PyResult<PyTable> {
    let batch = py.detach(|| guard(|| batch(&path, channel.as_deref())));
    let batch = batch.map_err(|e| errors::raise(py, &e))?;
    let schema = batch.schema();
    PyTable::try_new(vec![batch], schema)
}

/// The table of [`read_log`].
fn batch(path: &Path, channel: Option<&str>) -> Result<RecordBatch> {
    let bytes = read_file(path)?;
    let log = read_log_bytes(path, &bytes)?;
    check_mcap_chunks(path, &bytes, &log)?;
    if let Some(topic) = channel
        && !log.channels.iter().any(|c| c.topic == topic)
    {
        let topics: Vec<&str> = log.channels.iter().map(|c| c.topic.as_str()).collect();
        return Err(Error::Input(format!(
            "{}: no channel {topic} (it has {})",
            path.display(),
            topics.join(", ")
        )));
    }
    let stream = mcap::MessageStream::new(&bytes)
        .map_err(|e| Error::Input(format!("{}: cannot read its messages: {e}", path.display())))?;
    let mut messages = Vec::new();
    for m in stream {
        let m = m.map_err(|e| Error::Input(format!("{}: cannot read its messages: {e}", path.display())))?;
        if channel.is_none_or(|t| t == m.channel.topic) {
            messages.push(Message {
                topic: m.channel.topic.clone(),
                encoding: m.channel.message_encoding.clone(),
                log_time: m.log_time,
                sequence: m.sequence,
                data: m.data.into_owned(),
            });
        }
    }
    let mut fields = vec![("log_time", u64s(messages.iter().map(|m| m.log_time)))];
    fields.push(("sequence", u64s(messages.iter().map(|m| u64::from(m.sequence)))));
    let json = channel.is_some() && messages.first().is_some_and(|m| m.encoding == "json");
    let mut columns: Vec<(String, ArrayRef)> = fields.into_iter().map(|(n, a)| (n.to_string(), a)).collect();
    if json {
        let values = messages
            .iter()
            .map(|m| serde_json::from_slice::<serde_json::Map<String, Value>>(&m.data))
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(|e| {
                Error::Input(format!("{}: a message that is not a JSON object: {e}", path.display()))
            })?;
        let mut keys: Vec<&String> = Vec::new();
        for v in &values {
            for k in v.keys() {
                if !keys.contains(&k) {
                    keys.push(k);
                }
            }
        }
        for k in keys {
            let column: Vec<&Value> = values.iter().map(|v| v.get(k).unwrap_or(&Value::Null)).collect();
            columns.push((k.clone(), json_column(&column)));
        }
    } else {
        if channel.is_none() {
            let mut b = StringBuilder::new();
            messages.iter().for_each(|m| b.append_value(&m.topic));
            columns.insert(0, ("topic".into(), Arc::new(b.finish())));
        }
        let mut b = BinaryBuilder::new();
        messages.iter().for_each(|m| b.append_value(&m.data));
        columns.push(("data".into(), Arc::new(b.finish())));
    }
    let schema = Schema::new(
        columns
            .iter()
            .map(|(n, a)| Field::new(n, a.data_type().clone(), a.null_count() > 0))
            .collect::<Vec<_>>(),
    );
    RecordBatch::try_new(Arc::new(schema), columns.into_iter().map(|(_, a)| a).collect())
        .map_err(|e| Error::Input(format!("{}: cannot make a table of it: {e}", path.display())))
}

/// A `uint64` column.
fn u64s(values: impl Iterator<Item = u64>) -> ArrayRef {
    let mut b = UInt64Builder::new();
    values.for_each(|v| b.append_value(v));
    Arc::new(b.finish())
}

/// One field of a JSON channel as a column: `int64` when every value is a
/// whole number, `float64` when every one is a number, `bool`, `utf8`, a
/// list of `float64` for arrays of numbers, else the JSON text; null where
/// the field is null or absent (a value that was not finite).
fn json_column(values: &[&Value]) -> ArrayRef {
    let present = || values.iter().filter(|v| !v.is_null());
    let all = |f: fn(&Value) -> bool| present().all(|v| f(v));
    let numbers = |v: &Value| v.as_array().is_some_and(|a| a.iter().all(|x| x.is_number() || x.is_null()));
    if all(|v| v.is_i64()) {
        let mut b = Int64Builder::new();
        values.iter().for_each(|v| b.append_option(v.as_i64()));
        Arc::new(b.finish())
    } else if all(Value::is_number) {
        let mut b = Float64Builder::new();
        values.iter().for_each(|v| b.append_option(v.as_f64()));
        Arc::new(b.finish())
    } else if all(Value::is_boolean) {
        let mut b = BooleanBuilder::new();
        values.iter().for_each(|v| b.append_option(v.as_bool()));
        Arc::new(b.finish())
    } else if all(Value::is_string) {
        let mut b = StringBuilder::new();
        values.iter().for_each(|v| b.append_option(v.as_str()));
        Arc::new(b.finish())
    } else if all(numbers) {
        let mut b = ListBuilder::new(Float64Builder::new());
        for v in values {
            match v.as_array() {
                Some(a) => {
                    a.iter().for_each(|x| b.values().append_option(x.as_f64()));
                    b.append(true);
                }
                None => b.append(false),
            }
        }
        Arc::new(b.finish())
    } else {
        let mut b = StringBuilder::new();
        values.iter().for_each(|v| b.append_option((!v.is_null()).then(|| v.to_string())));
        Arc::new(b.finish())
    }
}
