//! [`check_mcap_chunks`]: a log's MCAP chunk indexes must let a viewer find the
//! recording's start (issue 13).
//!
//! Lichtblick and Foxglove take a recording's start as the smallest
//! `message_start_time` over the MCAP chunk indexes, not the Statistics record. An
//! MCAP chunk holding no message has start and end time 0 by the MCAP spec, so a
//! single empty MCAP chunk puts the start on 1970-01-01 and the viewer cannot
//! preload the file ("Time range is too long to be supported"), while the
//! MCAP libraries' readers read it without a word. Hence every MCAP chunk must
//! hold messages and none may start before the first message.

use super::read::{read_file, read_log_evals};
use super::{LogContents, LogIdentity};
use crate::error::{Error, Result};
use imsim_systems::Params;
use mcap::Summary;
use mcap::records::ChunkIndex;
use std::path::Path;

/// What is wrong with `chunks`, the MCAP chunk indexes of a file whose first
/// message is at `first` (ns), if anything: an MCAP chunk without messages, or one
/// whose index starts before the first message.
pub fn mcap_chunk_problem(chunks: &[ChunkIndex], first: Option<u64>) -> Option<String> {
    let n = chunks.len();
    for (i, c) in chunks.iter().enumerate() {
        let at = c.chunk_start_offset;
        if c.message_index_offsets.is_empty() {
            return Some(format!(
                "MCAP chunk {i} of {n} (at byte {at}) holds no message, so its index starts at {} ns",
                c.message_start_time
            ));
        }
        if let Some(first) = first
            && c.message_start_time < first
        {
            return Some(format!(
                "MCAP chunk {i} of {n} (at byte {at}) starts at {} ns, before the first message ({first} ns)",
                c.message_start_time
            ));
        }
    }
    None
}

/// Checks that the MCAP chunk indexes of the log `bytes` (read from `path` and
/// already read as `log`) all hold messages and start no earlier than its
/// first message; an [`Error::Input`] of one line says which MCAP chunk does
/// not, and what a viewer makes of it.
pub fn check_mcap_chunks(path: &Path, bytes: &[u8], log: &LogContents) -> Result<()> {
    let summary = Summary::read(bytes)
        .ok()
        .flatten()
        .ok_or_else(|| Error::Input(format!("{}: no readable summary section", path.display())))?;
    let first = log.channels.iter().filter_map(|c| c.first_time).min();
    match mcap_chunk_problem(&summary.chunk_indexes, first) {
        None => Ok(()),
        Some(why) => Err(Error::Input(format!(
            "{}: {why}: Lichtblick and Foxglove would start the recording on 1970-01-01 and fail to preload it (an older imsim wrote such logs; run it again to get one they open)",
            path.display()
        ))),
    }
}

/// What a job says one replication's log holds: whose it is, under which
/// configuration, how long the replication ran and how it ended (its row).
#[derive(Clone, Copy, Debug)]
pub struct Expected<'a> {
    /// The replication's cell, index and seed.
    pub identity: LogIdentity,
    /// The job's configuration for it.
    pub params: &'a Params,
    /// The job's run length, in training trials.
    pub trials: u64,
    /// Its row's final performance per task.
    pub final_performance: &'a [f64],
    /// Whether its row says it stopped early (a `fault`): its last
    /// evaluation is then before `trials`.
    pub stopped: bool,
    /// The job's file that says all this, for messages.
    pub said_by: &'a Path,
}

/// Reads the log at `path` as `imsim inspect` checks it (every CRC, the
/// summary, the MCAP chunk indexes; `/trial` left undecoded) and that it is the
/// log of the replication `expected` describes: its identity, the job's
/// configuration, run length and final row. What `imsim merge`, `imsim
/// export` and every job's table take from a log. Every refusal is one
/// line naming the file.
pub fn read_checked(path: &Path, expected: &Expected) -> Result<LogContents> {
    let bytes = read_file(path)?;
    let log = read_log_evals(path, &bytes)?;
    check_mcap_chunks(path, &bytes, &log)?;
    let (id, want) = (&log.identity, &expected.identity);
    if (id.condition, id.predictor_lr.to_bits(), id.replication, id.seed)
        != (want.condition, want.predictor_lr.to_bits(), want.replication, want.seed)
    {
        return Err(Error::Input(format!(
            "{}: the log of {} η_p={} #{} seed {}, not of {} η_p={} #{} seed {}",
            path.display(),
            id.condition,
            id.predictor_lr,
            id.replication,
            id.seed,
            want.condition,
            want.predictor_lr,
            want.replication,
            want.seed
        )));
    }
    let other = |why: String| {
        Error::Input(format!(
            "{}: the log of another run than the job's ({why}, {} says otherwise): restore the job's own log",
            path.display(),
            expected.said_by.display()
        ))
    };
    if log.params != *expected.params {
        return Err(other(format!(
            "another configuration: {}",
            first_difference(&log.params, expected.params)
        )));
    }
    let last = log.evals.last();
    let trial = last.map_or(0, |e| e.trial);
    if trial > expected.trials || (!expected.stopped && trial != expected.trials) {
        return Err(other(format!("a run of {trial} trials, not {}", expected.trials)));
    }
    let n = expected.final_performance.len();
    let perf = last.map(|e| &e.performance[..usize::from(e.n_tasks).min(n)]).unwrap_or_default();
    if perf.len() != n || perf.iter().zip(expected.final_performance).any(|(a, b)| a.to_bits() != b.to_bits())
    {
        return Err(other(format!(
            "final performance {perf:?}, not the row's {:?}",
            expected.final_performance
        )));
    }
    Ok(log)
}

/// The first configuration key whose value differs between `a` (a log's)
/// and `b` (the job's), said as `key = a, not b`.
fn first_difference(a: &Params, b: &Params) -> String {
    let (a, b) = (serde_json::to_value(a).unwrap_or_default(), serde_json::to_value(b).unwrap_or_default());
    fn walk(a: &serde_json::Value, b: &serde_json::Value, at: &str) -> Option<String> {
        match (a, b) {
            (serde_json::Value::Object(x), serde_json::Value::Object(y)) => {
                let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
                keys.into_iter().find_map(|k| {
                    let null = serde_json::Value::Null;
                    let here = if at.is_empty() { k.clone() } else { format!("{at}.{k}") };
                    walk(x.get(k).unwrap_or(&null), y.get(k).unwrap_or(&null), &here)
                })
            }
            _ if a == b => None,
            _ => Some(format!("{at} = {a}, not {b}")),
        }
    }
    walk(&a, &b, "").unwrap_or_else(|| "a key differs".into())
}
