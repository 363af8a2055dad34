//! Reading a log back: [`read_log`] checks that a file is a complete imsim
//! log and returns its identity, configuration, channels and records.

use super::METADATA_NAME;
use super::messages::{EVAL_TOPIC, EVALUATION_SCHEMA_NAME, Evaluation, TRIAL_TOPIC, Trial};
use super::{EPOCH_NS, LogIdentity, LogLevel, moves_at};
use crate::error::{Error, Result};
use imsim_systems::Params;
use imsim_systems::digest::Digest;
use imsim_systems::records::{EvalRecord, TrialRecord};
use mcap::read::Options;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::{MAGIC, MessageStream, Summary};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// One channel of a log: what it carries and how much.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct ChannelSummary {
    /// Topic, e.g. `/eval`.
    pub topic: String,
    /// Schema name, e.g. `imsim.Evaluation`.
    pub schema: String,
    /// Schema encoding (`jsonschema`, `protobuf`).
    pub schema_encoding: String,
    /// Message encoding (`json`, `protobuf`).
    pub message_encoding: String,
    /// Messages on the channel.
    pub messages: u64,
    /// `log_time` of its first message (ns since the Unix epoch).
    pub first_time: Option<u64>,
    /// `log_time` of its last message.
    pub last_time: Option<u64>,
}

/// What a log holds, decoded.
#[derive(Clone, Debug, PartialEq)]
pub struct LogContents {
    /// The replication the log belongs to.
    pub identity: LogIdentity,
    /// The full resolved configuration of the run.
    pub params: Params,
    /// Version of imsim that wrote the log.
    pub imsim_version: String,
    /// The log level it was written at.
    pub level: LogLevel,
    /// `--log-every` of the run (the sampling of `steps`).
    pub log_every: u64,
    /// Every channel, by channel id.
    pub channels: Vec<ChannelSummary>,
    /// Every evaluation, rebuilt from `/eval`, in order.
    pub evals: Vec<EvalRecord>,
    /// Every training trial, rebuilt from `/trial` (empty below level
    /// `trials`), p and R_s as the log stores them: to six decimals (see
    /// [`trial_precision`](super::messages::trial_precision)).
    pub trials: Vec<TrialRecord>,
    /// Messages in the file.
    pub messages: u64,
    /// Digest of every message in file order (topic, times, sequence,
    /// payload): equal for equal decoded content, whatever wrote the bytes
    /// around them.
    pub digest: u64,
}

fn input(path: &Path, what: impl std::fmt::Display) -> Error {
    Error::Input(format!("{}: {what}", path.display()))
}

/// How many messages a damaged file still yields (MCAP chunks whose CRC
/// matches), for the error message.
fn readable_messages(bytes: &[u8]) -> u64 {
    let mut n = 0u64;
    let _ = scan(bytes, |op, _| {
        n += u64::from(op == mcap::records::op::MESSAGE);
        true
    });
    n
}

fn truncated(path: &Path, bytes: &[u8], why: impl std::fmt::Display) -> Error {
    input(
        path,
        format!(
            "truncated or damaged MCAP file ({why}): {} messages could be read; `mcap recover` (the mcap CLI) can rebuild a readable file from what is left",
            readable_messages(bytes)
        ),
    )
}

/// Checks every CRC of an MCAP file: each MCAP chunk's (of its uncompressed
/// records), the data section's and the summary section's. A single changed
/// byte anywhere in an imsim log fails one of them (or the structure).
pub fn verify_crcs(bytes: &[u8]) -> mcap::McapResult<()> {
    scan(bytes, |_, _| true)
}

/// The largest record [`scan`] accepts: the file's length, or 16 MiB if
/// more (an MCAP chunk decompresses to more than its file length; no imsim record
/// comes near), so a damaged length is an error, never a huge allocation.
fn record_limit(bytes: &[u8]) -> usize {
    bytes.len().max(16 << 20)
}

/// Reads an MCAP file's records from start to end, those inside MCAP chunks
/// included, every CRC checked (an MCAP chunk's before any of its records is
/// passed on) and record lengths bounded; calls `on(opcode, body)` for each
/// until it returns false. Never panics on damaged bytes.
pub fn scan(bytes: &[u8], mut on: impl FnMut(u8, &[u8]) -> bool) -> mcap::McapResult<()> {
    let options = LinearReaderOptions::default()
        .with_prevalidate_chunk_crcs(true)
        .with_validate_data_section_crc(true)
        .with_validate_summary_section_crc(true)
        .with_record_length_limit(record_limit(bytes));
    let mut reader = LinearReader::new_with_options(options);
    let mut rest = bytes;
    while let Some(event) = reader.next_event() {
        match event? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            LinearReadEvent::Record { opcode, data } => {
                if !on(opcode, data) {
                    return Ok(());
                }
            }
        }
    }
    Ok(())
}

/// Reads the imsim log at `path`. A file that is empty, not MCAP, truncated
/// or damaged, or an MCAP file imsim did not write, gives a one-line
/// [`Error::Input`] saying which.
pub fn read_log(path: &Path) -> Result<LogContents> {
    read_log_bytes(path, &read_file(path)?)
}

/// The bytes of the file at `path` (read once: `path` may be a pipe), or a
/// one-line [`Error::Input`].
pub fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => input(path, "missing (no such file)"),
        _ => input(path, format!("cannot read: {e}")),
    })
}

/// [`read_log`] of a log's `bytes`, read from `path` (which errors name).
pub fn read_log_bytes(path: &Path, bytes: &[u8]) -> Result<LogContents> {
    read_bytes(path, bytes, true)
}

/// [`read_log_bytes`] with every check, but `/trial` left undecoded
/// (`trials` empty): what the evaluations table needs of a log at any level.
pub fn read_log_evals(path: &Path, bytes: &[u8]) -> Result<LogContents> {
    read_bytes(path, bytes, false)
}

fn read_bytes(path: &Path, bytes: &[u8], decode_trials: bool) -> Result<LogContents> {
    if bytes.is_empty() {
        return Err(input(path, "empty file, not an MCAP file"));
    }
    if bytes.len() < MAGIC.len() && MAGIC.starts_with(bytes) {
        return Err(truncated(path, bytes, format!("only {} bytes", bytes.len())));
    }
    if !bytes.starts_with(MAGIC) {
        return Err(input(path, "not an MCAP file (it does not start with the MCAP magic bytes)"));
    }
    // Every CRC first: no other parser sees damaged bytes.
    verify_crcs(bytes).map_err(|e| truncated(path, bytes, format!("{e}")))?;
    let summary = match Summary::read(bytes) {
        Ok(Some(s)) => s,
        Ok(None) => return Err(truncated(path, bytes, "no summary section")),
        Err(e) => return Err(truncated(path, bytes, format!("no valid footer: {e}"))),
    };
    let mut by_id: Vec<_> = summary.channels.values().cloned().collect();
    by_id.sort_by_key(|c| c.id);
    let topics: Vec<&str> = by_id.iter().map(|c| c.topic.as_str()).collect();
    let foreign = |why: &str| {
        input(path, format!("an MCAP file not written by imsim ({why}; channels: {})", topics.join(", ")))
    };
    let index = summary
        .metadata_indexes
        .iter()
        .find(|m| m.name == METADATA_NAME)
        .ok_or_else(|| foreign("no `imsim` metadata record"))?;
    let metadata = mcap::read::metadata(bytes, index)
        .map_err(|e| truncated(path, bytes, format!("unreadable metadata: {e}")))?
        .metadata;
    let eval_channel = by_id
        .iter()
        .find(|c| {
            c.topic == EVAL_TOPIC && c.schema.as_ref().is_some_and(|s| s.name == EVALUATION_SCHEMA_NAME)
        })
        .ok_or_else(|| foreign("no /eval channel of schema imsim.Evaluation"))?
        .id;
    let field = |key: &str| {
        metadata
            .get(key)
            .map(String::as_str)
            .ok_or_else(|| input(path, format!("imsim metadata lacks `{key}`")))
    };
    fn parse<T: std::str::FromStr>(path: &Path, key: &str, v: &str) -> Result<T> {
        v.parse().map_err(|_| input(path, format!("imsim metadata `{key}` = {v:?} is not valid")))
    }
    let identity = LogIdentity {
        condition: field("condition")?
            .parse()
            .map_err(|e: String| input(path, format!("imsim metadata `condition`: {e}")))?,
        predictor_lr: parse(path, "predictor_lr", field("predictor_lr")?)?,
        replication: parse(path, "replication", field("replication")?)?,
        seed: parse(path, "seed", field("seed")?)?,
    };
    let params = config_of(field("config")?)
        .map_err(|e| input(path, format!("imsim metadata `config` is not a valid configuration: {e}")))?;
    params.validate().map_err(|e| input(path, format!("imsim metadata `config`: {e}")))?;
    let level = <LogLevel as clap::ValueEnum>::from_str(field("level")?, false)
        .map_err(|e| input(path, format!("imsim metadata `level`: {e}")))?;
    let log_every = parse(path, "log_every", field("log_every")?)?;

    let mut counts: BTreeMap<u16, (u64, Option<u64>, Option<u64>)> = BTreeMap::new();
    let (mut evals, mut trials) = (Vec::new(), Vec::new());
    let mut digest = Digest::default();
    let mut messages = 0u64;
    let stream = MessageStream::new_with_options(bytes, Options::ValidateChunkCrcs.into())
        .map_err(|e| truncated(path, bytes, e))?;
    for m in stream {
        let m = m.map_err(|e| truncated(path, bytes, e))?;
        if m.log_time < EPOCH_NS {
            return Err(input(
                path,
                format!(
                    "{} message {} is stamped {} ns, before imsim's epoch ({EPOCH_NS} ns): not a log imsim wrote (was it rewritten?)",
                    m.channel.topic,
                    counts.get(&m.channel.id).map_or(0, |c| c.0) + 1,
                    m.log_time
                ),
            ));
        }
        messages += 1;
        let entry = counts.entry(m.channel.id).or_default();
        entry.0 += 1;
        entry.1.get_or_insert(m.log_time);
        entry.2 = Some(m.log_time);
        // The message's place on its channel: `/trial` messages carry sequence 0.
        let nth = entry.0;
        digest.bytes(m.channel.topic.as_bytes());
        digest.word(m.log_time);
        digest.word(m.publish_time);
        digest.word(u64::from(m.sequence));
        digest.bytes(&m.data);
        let bad = |e: &dyn std::fmt::Display| {
            input(path, format!("{} message {nth} does not decode: {e}", m.channel.topic))
        };
        if m.channel.id == eval_channel {
            let e: Evaluation = serde_json::from_slice(&m.data).map_err(|e| bad(&e))?;
            evals.push(e.to_record().map_err(|e| bad(&e))?);
        } else if decode_trials && m.channel.topic == TRIAL_TOPIC {
            let t: Trial = serde_json::from_slice(&m.data).map_err(|e| bad(&e))?;
            trials.push(t.to_record(moves_at(m.log_time)));
        }
    }
    if let Some(stats) = &summary.stats
        && stats.message_count != messages
    {
        return Err(truncated(
            path,
            bytes,
            format!("the summary counts {} messages, the data section holds {messages}", stats.message_count),
        ));
    }
    let channels = by_id
        .iter()
        .map(|c| {
            let (n, first, last) = counts.get(&c.id).copied().unwrap_or_default();
            let (schema, schema_encoding) = c
                .schema
                .as_ref()
                .map_or((String::new(), String::new()), |s| (s.name.clone(), s.encoding.clone()));
            ChannelSummary {
                topic: c.topic.clone(),
                schema,
                schema_encoding,
                message_encoding: c.message_encoding.clone(),
                messages: n,
                first_time: first,
                last_time: last,
            }
        })
        .collect();
    Ok(LogContents {
        identity,
        params,
        imsim_version: field("imsim_version")?.to_string(),
        level,
        log_every,
        channels,
        evals,
        trials,
        messages,
        digest: digest.value(),
    })
}

/// The configuration stored in a log's metadata, merged onto the embedded
/// default like a `--config` file: a log written before a configuration key
/// existed reads with that key's default (which is what the run used, since
/// every new key defaults to the earlier behaviour).
fn config_of(json: &str) -> std::result::Result<Params, String> {
    let value: serde_json::Value = serde_json::from_str(json).map_err(|e| e.to_string())?;
    let table = <toml::Table as serde::Deserialize>::deserialize(value).map_err(|e| e.to_string())?;
    let layer = crate::config::Overrides { table, source: "the log's config".into(), prefix: String::new() };
    crate::config::load_with(&[layer], &[]).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_config_from_before_a_key_existed_reads_with_that_keys_default() {
        let mut json: serde_json::Value = serde_json::to_value(Params::default()).unwrap();
        json["expert"].as_object_mut().unwrap().remove("init_half_width");
        json["selector"]["tau"] = serde_json::json!(0.02);
        let params = config_of(&json.to_string()).unwrap();
        assert_eq!(params.expert.init_half_width, 0.0);
        assert_eq!(params.selector.tau, 0.02);
        json["selector"]["tau"] = serde_json::json!(-1.0);
        assert!(config_of(&json.to_string()).unwrap_err().contains("selector.tau must be > 0"));
    }
}
