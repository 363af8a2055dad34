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

/// Reads the log at `path` as `imsim inspect` checks it (every CRC, the
/// summary, the MCAP chunk indexes; `/trial` left undecoded) and that it is the
/// log of `expected`: what `imsim merge` and the evaluations table take
/// from a log. Every refusal is one line naming the file.
pub fn read_checked(path: &Path, expected: &LogIdentity) -> Result<LogContents> {
    let bytes = read_file(path)?;
    let log = read_log_evals(path, &bytes)?;
    check_mcap_chunks(path, &bytes, &log)?;
    let id = &log.identity;
    if (id.condition, id.predictor_lr.to_bits(), id.replication, id.seed)
        != (expected.condition, expected.predictor_lr.to_bits(), expected.replication, expected.seed)
    {
        return Err(Error::Input(format!(
            "{}: the log of {} η_p={} #{} seed {}, not of {} η_p={} #{} seed {}",
            path.display(),
            id.condition,
            id.predictor_lr,
            id.replication,
            id.seed,
            expected.condition,
            expected.predictor_lr,
            expected.replication,
            expected.seed
        )));
    }
    Ok(log)
}
