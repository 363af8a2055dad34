//! A group's logs across checkpoints: what a checkpoint keeps of each log
//! ([`LogSink::save`]), how [`LogSink::resume`] rebuilds an interrupted
//! log from the messages its checkpoint counts (or checks a finished one),
//! and [`opener`], which opens a group's logs, new or resumed.
//!
//! A checkpoint never ends an MCAP chunk: it syncs the MCAP chunks ended so far and
//! keeps the open MCAP chunk's messages itself (under [`MCAP_CHUNK_SIZE`](super::writer::MCAP_CHUNK_SIZE) bytes per
//! log). A resume copies the ended MCAP chunks' messages from the file (CRCs
//! checked) and writes the kept ones after them, through the one path every
//! message takes, so the rebuilt file is byte for byte the file of a run
//! that was never stopped.

use super::evaluation::EvalTrack;
use super::read::{read_log, scan};
use super::writer::{Channel, Channels, LogSink, ReplicationLog, mcap_error};
use super::{LogIdentity, LogLevel, log_path};
use crate::error::{Error, Result};
use crate::outdir::layout::PART_EXT;
use crate::runner::GroupSink;
use imsim_systems::Condition;
use imsim_systems::Params;
use imsim_systems::snapshot::{Decoded, Decoder, Encoder, SnapshotError, load_eval, save_eval};
use mcap::records::Record;
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

impl Channels {
    /// Takes the sequence numbers of `saved` (a checkpoint's), if it has
    /// the same channels with the same ids as this freshly opened file;
    /// false (nothing taken) if not.
    fn take_counters(&mut self, saved: &Channels) -> bool {
        let fits = self.topics() == saved.topics();
        if fits {
            *self = *saved;
        }
        fits
    }

    fn save(&self, e: &mut Encoder) {
        let channel = |e: &mut Encoder, c: Option<Channel>| {
            e.bool(c.is_some());
            let c = c.unwrap_or(Channel { id: 0, sequence: 0 });
            e.u32(u32::from(c.id));
            e.u32(c.sequence);
        };
        channel(e, Some(self.eval));
        e.u32(u32::from(self.eval_trial));
        channel(e, Some(self.events));
        channel(e, self.trial);
        channel(e, self.joints);
        channel(e, self.scene);
    }

    fn load(d: &mut Decoder) -> Decoded<Self> {
        let id =
            |d: &mut Decoder| u16::try_from(d.u32()?).map_err(|_| SnapshotError("bad channel id".into()));
        let channel = |d: &mut Decoder| -> Decoded<Option<Channel>> {
            let some = d.bool()?;
            let id = id(d)?;
            let sequence = d.u32()?;
            Ok(some.then_some(Channel { id, sequence }))
        };
        let missing = || SnapshotError("a log without its /eval or /events channel".into());
        let eval = channel(d)?.ok_or_else(missing)?;
        let eval_trial = id(d)?;
        let events = channel(d)?.ok_or_else(missing)?;
        Ok(Self { eval, eval_trial, events, trial: channel(d)?, joints: channel(d)?, scene: channel(d)? })
    }
}

/// Where a replication's log stood at a checkpoint, so [`LogSink::resume`]
/// can rebuild the file and go on: the messages written, those of them in
/// ended MCAP chunks (in the file), the open MCAP chunk's messages (MCAP message
/// records) and the writer's counters. [`ReplicationLog::save_state`]
/// writes it.
#[derive(Clone, Debug, PartialEq)]
struct LogState {
    messages: u64,
    completed: u64,
    pending: Vec<u8>,
    channels: Channels,
    last_time: u64,
    evals: EvalTrack,
}

impl LogState {
    fn load(d: &mut Decoder) -> Decoded<Self> {
        let messages = d.u64()?;
        let completed = d.u64()?;
        let pending = d.bytes()?.to_vec();
        let channels = Channels::load(d)?;
        let last_time = d.u64()?;
        let last_eval = if d.bool()? { Some(load_eval(d)?) } else { None };
        let evals = EvalTrack { last: last_eval, criterion: d.opt_u64()? };
        Ok(Self { messages, completed, pending, channels, last_time, evals })
    }
}

impl ReplicationLog {
    /// Rebuilds the log of `identity` as its checkpoint `state` saw it: the
    /// messages of its ended MCAP chunks, copied from the file an interrupted run
    /// left (complete or not), then the open MCAP chunk's messages the
    /// checkpoint kept. They go into a new file beside it, which then
    /// replaces it.
    fn resume(
        dir: &Path,
        level: LogLevel,
        log_every: u64,
        identity: LogIdentity,
        config_json: &str,
        state: &LogState,
    ) -> Result<Self> {
        let path = log_path(dir, &identity);
        let part = path.with_extension(PART_EXT);
        let mut log = Self::open(path.clone(), &part, level, log_every, identity, config_json)?;
        // A log whose first MCAP chunk had not ended holds nothing the checkpoint lacks.
        if state.completed > 0 {
            let old = std::fs::read(&path).map_err(|e| {
                Error::Input(format!(
                    "cannot resume: cannot read the interrupted log {}: {e}",
                    path.display()
                ))
            })?;
            let short = |read: u64| {
                Error::Input(format!(
                    "cannot resume: {} holds {read} readable messages in ended chunks, its checkpoint counts {}",
                    path.display(),
                    state.completed
                ))
            };
            log.copy_from(&old, state.completed, short)?;
        }
        let mismatch = |what: &str| {
            Error::Input(format!("cannot resume: {} does not match its checkpoint's {what}", path.display()))
        };
        if log.completed != state.completed || !log.pending.is_empty() {
            return Err(mismatch("chunks"));
        }
        log.replay(&state.pending)?;
        if log.messages != state.messages {
            return Err(mismatch("message count"));
        }
        if !log.channels.take_counters(&state.channels) {
            return Err(mismatch("channels"));
        }
        log.last_time = state.last_time;
        log.evals = state.evals;
        log.sync()?;
        std::fs::rename(&part, &path).map_err(|e| mcap_error(&path, e))?;
        Ok(log)
    }

    /// Checks the log of a replication whose run had finished at the
    /// checkpoint, which counted its `messages`: a complete, undamaged file
    /// holding them is kept; a file that lost only its end (summary,
    /// footer) or has a damaged summary is rebuilt from its first
    /// `messages` messages; one that lost messages (missing, emptied,
    /// truncated, an MCAP chunk damaged) cannot be rebuilt and is refused, named.
    fn check_finished(
        dir: &Path,
        level: LogLevel,
        log_every: u64,
        identity: LogIdentity,
        config_json: &str,
        messages: u64,
    ) -> Result<()> {
        let path = log_path(dir, &identity);
        if let Ok(log) = read_log(&path)
            && log.messages == messages
            && log.identity == identity
        {
            return Ok(());
        }
        let lost = |what: String| {
            Error::Input(format!(
                "cannot resume: {}, the log of a replication that had finished, {what}; it cannot be rebuilt: restore it, or start over with --force",
                path.display()
            ))
        };
        let old = std::fs::read(&path).map_err(|e| lost(format!("cannot be read ({e})")))?;
        let part = path.with_extension(PART_EXT);
        let mut log = Self::open(path.clone(), &part, level, log_every, identity, config_json)?;
        let copied = log
            .copy_from(&old, messages, |read| {
                lost(format!("holds {read} readable messages of the {messages} its checkpoint counts"))
            })
            .and_then(|()| log.close_file());
        if let Err(e) = copied {
            let _ = std::fs::remove_file(&part);
            return Err(e);
        }
        std::fs::rename(&part, &path).map_err(|e| mcap_error(&path, e))
    }

    /// Copies the first `n` messages of `old` (an MCAP file's bytes, MCAP chunk
    /// CRCs checked) into this new log. Fewer readable messages are the
    /// error `short(read)`; a message on a channel this log does not have
    /// is an error too.
    fn copy_from(&mut self, old: &[u8], n: u64, short: impl Fn(u64) -> Error) -> Result<()> {
        let ours = self.channels.topics();
        let mut theirs: BTreeMap<u16, String> = BTreeMap::new();
        let (mut read, mut failed) = (0u64, None);
        // MCAP chunk CRCs are checked before an MCAP chunk's messages are passed on.
        let _ = scan(old, |op, body| {
            if read == n {
                return false;
            }
            match mcap::parse_record(op, body) {
                Ok(Record::Channel(c)) => {
                    theirs.insert(c.id, c.topic);
                }
                Ok(Record::Message { header, data }) => {
                    let topic = theirs.get(&header.channel_id).map(String::as_str);
                    if topic.is_none()
                        || topic != ours.iter().find(|(id, _)| *id == header.channel_id).map(|(_, t)| *t)
                    {
                        failed = Some(Error::Input(format!(
                            "cannot resume: {} does not match its checkpoint (message {read} is on an unknown channel)",
                            self.path.display()
                        )));
                        return false;
                    }
                    if let Err(e) = self.put(&header, &data) {
                        failed = Some(e);
                        return false;
                    }
                    read += 1;
                }
                Ok(_) => {}
                Err(_) => return false,
            }
            true
        });
        match failed {
            Some(e) => Err(e),
            None if read < n => Err(short(read)),
            None => Ok(()),
        }
    }

    /// Writes the open MCAP chunk's messages of a checkpoint (`pending`, the
    /// records [`ReplicationLog::put`] kept) after the copied ones. A
    /// record that does not parse is a damaged checkpoint.
    fn replay(&mut self, pending: &[u8]) -> Result<()> {
        let mut rest = pending;
        while !rest.is_empty() {
            let Some((op, body, next)) = split_record(rest) else {
                return Err(Error::Input(format!(
                    "cannot resume: the checkpoint of {} holds a damaged message",
                    self.path.display()
                )));
            };
            let Ok(Record::Message { header, data }) = mcap::parse_record(op, body) else {
                return Err(Error::Input(format!(
                    "cannot resume: the checkpoint of {} holds a record that is not a message",
                    self.path.display()
                )));
            };
            self.put(&header, &data)?;
            rest = next;
        }
        Ok(())
    }

    /// Writes what [`LogState::load`] reads.
    fn save_state(&self, e: &mut Encoder) {
        e.u64(self.messages);
        e.u64(self.completed);
        e.bytes(&self.pending);
        self.channels.save(e);
        e.u64(self.last_time);
        e.bool(self.evals.last.is_some());
        if let Some(r) = &self.evals.last {
            save_eval(e, r);
        }
        e.opt_u64(self.evals.criterion);
    }
}

impl LogSink {
    /// Goes on with the logs of an interrupted run from the state a
    /// [`LogSink::save`] wrote: each file is rebuilt from its first messages
    /// (those the checkpoint counts; later ones are dropped, as the run
    /// makes them again). If the sink had closed (its group had finished),
    /// nothing is opened: each file is checked to hold the messages the
    /// checkpoint counts, and rebuilt from them or refused when it does not.
    pub fn resume(
        dir: &Path,
        params: &Params,
        level: LogLevel,
        log_every: u64,
        identities: Vec<LogIdentity>,
        d: &mut Decoder,
    ) -> Result<Self> {
        let bad = |e: SnapshotError| Error::Input(format!("cannot resume the logs: bad checkpoint ({e})"));
        let mut sink = Self {
            logs: Vec::new(),
            params: params.clone(),
            error: None,
            closed: d.bool().map_err(bad)?,
            finished: Vec::new(),
        };
        let n = d.u64().map_err(bad)?;
        if n != identities.len() as u64 {
            return Err(bad(SnapshotError(format!("{n} logs saved for {} replications", identities.len()))));
        }
        let config_json = serde_json::to_string(params)
            .map_err(|e| Error::Output(format!("cannot encode the configuration: {e}")))?;
        if sink.closed {
            for id in identities {
                let messages = d.u64().map_err(bad)?;
                ReplicationLog::check_finished(dir, level, log_every, id, &config_json, messages)?;
                sink.finished.push((id, messages));
            }
            return Ok(sink);
        }
        for id in identities {
            let state = LogState::load(d).map_err(bad)?;
            sink.logs.push(ReplicationLog::resume(dir, level, log_every, id, &config_json, &state)?);
        }
        Ok(sink)
    }

    /// For a checkpoint: makes every message written so far durable (each
    /// file's ended MCAP chunks synced, its open MCAP chunk's messages, under
    /// [`MCAP_CHUNK_SIZE`](super::writer::MCAP_CHUNK_SIZE) bytes, in the state) and writes the state
    /// [`LogSink::resume`] needs. Returns the first error met while writing.
    pub fn save(&mut self, e: &mut Encoder) -> Result<()> {
        if let Some(err) = self.error.take() {
            return Err(err);
        }
        e.bool(self.closed);
        if self.closed {
            e.u64(self.finished.len() as u64);
            self.finished.iter().for_each(|(_, messages)| e.u64(*messages));
            return Ok(());
        }
        e.u64(self.logs.len() as u64);
        for log in &mut self.logs {
            log.sync()?;
            log.save_state(e);
        }
        Ok(())
    }
}

/// The first record of `bytes` (MCAP records one after the other: opcode,
/// little-endian length, body): its opcode, its body and the bytes after
/// it; `None` if it is cut short.
fn split_record(bytes: &[u8]) -> Option<(u8, &[u8], &[u8])> {
    let (&op, rest) = bytes.split_first()?;
    let (len, rest) = rest.split_first_chunk::<8>()?;
    let len = usize::try_from(u64::from_le_bytes(*len)).ok().filter(|&n| n <= rest.len())?;
    let (body, next) = rest.split_at(len);
    Some((op, body, next))
}

impl GroupSink for LogSink {
    fn save(&mut self, e: &mut Encoder) -> Result<()> {
        LogSink::save(self, e)
    }

    fn close(&mut self, interrupted: Option<&str>) -> Result<()> {
        LogSink::close(self, interrupted)
    }
}

/// Checks, before a run, that the logs of the replications of `cells`
/// (condition, η_p) can be written under `dir` (valid options, writable
/// directories, created once per cell), then returns what opens the logs
/// of each group of a run: `open(range, saved)` creates the logs of the
/// replications at positions `range` of the run, `identity(position)`
/// naming each, or, given a checkpoint's state, rebuilds them and goes on.
/// Identities are made per group, never for the whole run at once.
pub fn opener<F>(
    dir: PathBuf,
    params: Params,
    level: LogLevel,
    log_every: u64,
    cells: &[(Condition, f64)],
    identity: F,
) -> Result<impl Fn(Range<usize>, Option<&mut Decoder>) -> Result<LogSink> + Send + Sync + 'static>
where
    F: Fn(usize) -> LogIdentity + Send + Sync + 'static,
{
    LogSink::check(&dir, level, log_every, cells)?;
    Ok(move |range: Range<usize>, saved: Option<&mut Decoder>| {
        let ids = range.map(&identity).collect();
        match saved {
            None => LogSink::create(&dir, &params, level, log_every, ids),
            Some(d) => LogSink::resume(&dir, &params, level, log_every, ids, d),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::split_record;
    use crate::log::writer::push_record;
    use mcap::records::{MessageHeader, Record};

    #[test]
    fn kept_records_parse_back_into_the_messages_and_a_cut_one_is_refused() {
        let header = |sequence| MessageHeader { channel_id: 3, sequence, log_time: 7, publish_time: 7 };
        let mut kept = Vec::new();
        push_record(&mut kept, &header(1), b"{\"a\":1}");
        push_record(&mut kept, &header(2), b"");
        let mut rest = &kept[..];
        let mut got = Vec::new();
        while let Some((op, body, next)) = split_record(rest) {
            let Ok(Record::Message { header, data }) = mcap::parse_record(op, body) else {
                panic!("not a message")
            };
            got.push((header, data.into_owned()));
            rest = next;
        }
        assert!(rest.is_empty());
        assert_eq!(got, vec![(header(1), b"{\"a\":1}".to_vec()), (header(2), Vec::new())]);
        assert!(split_record(&kept[..kept.len() - 1]).is_some(), "the first record is whole");
        assert!(split_record(&kept[..20]).is_none());
        assert!(split_record(&kept[..5]).is_none());
    }
}
