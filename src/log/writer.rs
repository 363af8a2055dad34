//! [`LogSink`]: writes each replication's records into its own MCAP file as
//! the batch drains them.
//!
//! Every file of a sink stays open until [`LogSink::finish`] (one file
//! descriptor, one zstd context and the open MCAP chunk's messages, under
//! [`MCAP_CHUNK_SIZE`] bytes, each), so one sink can log as many replications as
//! the process may open files (`ulimit -n`; a file that cannot be created
//! says so).
//! `imsim run` makes one sink per group (`--group-size`, default 64), so at
//! most group size × threads files are open at once. What is written never
//! depends on it. What a checkpoint keeps of a log, and a log rebuilt
//! from it on resume, are in [`super::resume`].

use super::channels::{self, ChannelDef};
use super::evaluation::EvalTrack;
use super::foxglove::{
    EVENTS_TOPIC, JOINTS_TOPIC, SCENE_TOPIC, event, joints, run_start_text, scene, start_scene,
};
use super::messages::{EVAL_TOPIC, EVAL_TRIAL_TOPIC, TRIAL_TOPIC, Trial};
use super::{LogIdentity, LogLevel, METADATA_NAME, log_path, sim_time};
use crate::error::{Error, Result};
use crate::runner::batch::RecordSink;
use ::foxglove::Encode;
use imsim_systems::records::{EvalRecord, MoveRecord, TrialRecord};
use imsim_systems::{Condition, Params};
use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// Uncompressed bytes of messages per MCAP chunk: 256 KiB (the `mcap` default is
/// 1 MiB; a quarter of it holds less memory per open log and compresses as
/// well). imsim ends an MCAP chunk itself, right after the message that brings
/// the MCAP records of the MCAP chunk's messages to this many bytes or more (the
/// writer's own cut is off, and nothing else ends an MCAP chunk), so where MCAP chunks
/// end, and hence every byte of a log, depends on its messages alone: not
/// on checkpoints, groups, threads, shards or interruptions.
pub const MCAP_CHUNK_SIZE: u64 = 256 * 1024;

/// zstd level of the MCAP chunks (0: the library default, 3). Part of a
/// log's bytes, as [`MCAP_CHUNK_SIZE`] is.
pub const ZSTD_LEVEL: u32 = 1;

/// The library string every log carries.
pub fn library() -> String {
    format!("imsim/{}", env!("CARGO_PKG_VERSION"))
}

/// A channel of one file: its id and the next sequence number.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Channel {
    pub(super) id: u16,
    pub(super) sequence: u32,
}

/// Appends the MCAP message record of `header` and `data` (opcode, length,
/// header fields, payload, little-endian) to `buf`, as an MCAP chunk holds it.
pub(super) fn push_record(buf: &mut Vec<u8>, header: &MessageHeader, data: &[u8]) {
    // Channel id, sequence, log time and publish time: 2 + 4 + 8 + 8 bytes.
    let len = 22 + data.len() as u64;
    buf.push(mcap::records::op::MESSAGE);
    buf.extend_from_slice(&len.to_le_bytes());
    buf.extend_from_slice(&header.channel_id.to_le_bytes());
    buf.extend_from_slice(&header.sequence.to_le_bytes());
    buf.extend_from_slice(&header.log_time.to_le_bytes());
    buf.extend_from_slice(&header.publish_time.to_le_bytes());
    buf.extend_from_slice(data);
}

/// The open log of one replication.
pub(super) struct ReplicationLog {
    pub(super) path: PathBuf,
    pub(super) identity: LogIdentity,
    pub(super) writer: Writer<BufWriter<File>>,
    /// The same file, to sync it at checkpoints.
    file: File,
    /// Messages written.
    pub(super) messages: u64,
    /// Messages in the MCAP chunks ended so far, all in the file (the others are
    /// in `pending`).
    pub(super) completed: u64,
    /// The messages of the open MCAP chunk, each as the MCAP message record the
    /// MCAP chunk holds (uncompressed): what a checkpoint keeps of them, as the
    /// file does not hold them readably until the MCAP chunk ends.
    pub(super) pending: Vec<u8>,
    /// `completed` when the file was last synced.
    synced: u64,
    pub(super) channels: Channels,
    /// Simulated time of the last message written.
    pub(super) last_time: u64,
    /// What its evaluations carry from one to the next.
    pub(super) evals: EvalTrack,
    /// The arm's final posture, once the run has ended (for its end scene).
    end: Option<MoveRecord>,
    buf: Vec<u8>,
}

/// Writes one MCAP file per replication of a batch (index = position in the
/// batch), at `log_path(dir, identity)`. Call [`LogSink::finish`] at the end:
/// it writes every file's summary and reports the first error of the run.
pub struct LogSink {
    pub(super) logs: Vec<ReplicationLog>,
    pub(super) params: Params,
    pub(super) error: Option<Error>,
    /// The files are closed (the group's run is over or was interrupted).
    pub(super) closed: bool,
    /// Once closed: each file's identity and the messages it holds (what a
    /// checkpoint of a finished group counts, for the resume to check).
    pub(super) finished: Vec<(LogIdentity, u64)>,
}

pub(super) fn mcap_error(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Output(format!("cannot write log {}: {e}", path.display()))
}

/// What an MCAP error says, with the operating system's words for an I/O
/// error (e.g. "No space left on device").
pub(super) fn disk(e: mcap::McapError) -> String {
    match e {
        mcap::McapError::Io(io) => io.to_string(),
        other => other.to_string(),
    }
}

fn add_channel(w: &mut Writer<BufWriter<File>>, def: &ChannelDef) -> mcap::McapResult<Channel> {
    let s = &def.schema;
    let sid = w.add_schema(&s.name, &s.encoding, &s.data)?;
    let id = w.add_channel(sid, def.topic, &def.message_encoding, &BTreeMap::new())?;
    Ok(Channel { id, sequence: 1 })
}

/// A log's channels (id and next sequence number), by topic; a level
/// without trials or steps has no `/trial` or `/arm/*` channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Channels {
    pub(super) eval: Channel,
    /// The `/eval/trial` channel: each message follows its `/eval` message
    /// with the same sequence number, so only its id is kept.
    pub(super) eval_trial: u16,
    pub(super) events: Channel,
    pub(super) trial: Option<Channel>,
    pub(super) joints: Option<Channel>,
    pub(super) scene: Option<Channel>,
}

impl Channels {
    /// Every channel's id and topic.
    pub(super) fn topics(&self) -> Vec<(u16, &'static str)> {
        let optional = [(self.trial, TRIAL_TOPIC), (self.joints, JOINTS_TOPIC), (self.scene, SCENE_TOPIC)];
        let mut topics = vec![
            (self.eval.id, EVAL_TOPIC),
            (self.eval_trial, EVAL_TRIAL_TOPIC),
            (self.events.id, EVENTS_TOPIC),
        ];
        topics.extend(optional.iter().filter_map(|(c, t)| c.map(|c| (c.id, *t))));
        topics
    }
}

impl ReplicationLog {
    fn create(
        dir: &Path,
        params: &Params,
        level: LogLevel,
        log_every: u64,
        identity: LogIdentity,
        config_json: &str,
    ) -> Result<Self> {
        let path = log_path(dir, &identity);
        let mut log = Self::open(path.clone(), &path, level, log_every, identity, config_json)?;
        log.write_event(sim_time(0), run_start_text(&identity, params.objects.len(), level))?;
        if let Some(s) = log.channels.scene {
            let rest = start_scene(params);
            log.channels.scene = Some(log.write_proto(s, sim_time(0), &rest)?);
        }
        Ok(log)
    }

    /// Makes the MCAP chunks ended so far durable (each was handed to the
    /// operating system when it ended), if one ended since the last sync.
    /// The open MCAP chunk is left open: its messages are in `pending`, which a
    /// checkpoint keeps.
    pub(super) fn sync(&mut self) -> Result<()> {
        if self.completed == self.synced {
            return Ok(());
        }
        self.file.sync_data().map_err(|e| mcap_error(&self.path, e))?;
        self.synced = self.completed;
        Ok(())
    }

    /// Writes one message into the open MCAP chunk and keeps its record in
    /// `pending`; ends the MCAP chunk once its messages' records take
    /// [`MCAP_CHUNK_SIZE`] bytes or more. Every message of a log, new, copied or
    /// replayed on resume, goes through here, so its MCAP chunks end at the same
    /// messages however the log was made.
    pub(super) fn put(&mut self, header: &MessageHeader, data: &[u8]) -> Result<()> {
        let fail = |e| mcap_error(&self.path, disk(e));
        self.writer.write_to_known_channel(header, data).map_err(fail)?;
        push_record(&mut self.pending, header, data);
        self.messages += 1;
        if self.pending.len() as u64 >= MCAP_CHUNK_SIZE {
            // Ends the MCAP chunk, writes its message indexes and flushes the
            // buffer: every ended MCAP chunk is in the file.
            self.writer.flush().map_err(|e| mcap_error(&self.path, disk(e)))?;
            self.completed = self.messages;
            self.pending.clear();
        }
        Ok(())
    }

    /// Opens a new file at `at` for the log of `identity` (whose final path
    /// is `path`) and writes the metadata, schemas and channels.
    pub(super) fn open(
        path: PathBuf,
        at: &Path,
        level: LogLevel,
        log_every: u64,
        identity: LogIdentity,
        config_json: &str,
    ) -> Result<Self> {
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|e| Error::io("create log directory", parent, e))?;
        }
        let file = File::create(at).map_err(|e| {
            let hint = if e.raw_os_error() == Some(24) {
                " (too many open files: one log per replication stays open; raise `ulimit -n` or run fewer replications per batch)"
            } else {
                ""
            };
            Error::Output(format!("cannot create log {}: {e}{hint}", at.display()))
        })?;
        let fail = |e: mcap::McapError| mcap_error(&path, disk(e));
        let handle = file.try_clone().map_err(|e| mcap_error(&path, e))?;
        let mut writer = WriteOptions::new()
            .library(library())
            .compression(Some(Compression::Zstd))
            .compression_threads(0)
            .compression_level(ZSTD_LEVEL)
            // imsim ends MCAP chunks itself (`put`).
            .chunk_size(None)
            .create(BufWriter::new(file))
            .map_err(fail)?;
        // The metadata record first: it lives outside MCAP chunks, so the writer ends
        // the open MCAP chunk before writing it. Written after the schemas and
        // channels (which open an MCAP chunk), it left an MCAP chunk holding no message,
        // whose index starts at 0 ns: Lichtblick and Foxglove take the
        // recording's start from the MCAP chunk indexes and put it in 1970 (issue 13).
        let metadata = BTreeMap::from([
            ("imsim_version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
            ("condition".to_string(), identity.condition.name().to_string()),
            ("predictor_lr".to_string(), identity.predictor_lr.to_string()),
            ("replication".to_string(), identity.replication.to_string()),
            ("seed".to_string(), identity.seed.to_string()),
            ("level".to_string(), level.name().to_string()),
            ("log_every".to_string(), log_every.to_string()),
            ("epoch_ns".to_string(), super::EPOCH_NS.to_string()),
            ("move_ns".to_string(), super::MOVE_NS.to_string()),
            ("config".to_string(), config_json.to_string()),
        ]);
        writer.write_metadata(&Metadata { name: METADATA_NAME.to_string(), metadata }).map_err(fail)?;
        let mut add = |def: ChannelDef| add_channel(&mut writer, &def).map_err(fail);
        let eval = add(channels::eval())?;
        let eval_trial = add(channels::eval_trial())?.id;
        let events = add(channels::events())?;
        let trial = if level >= LogLevel::Trials { Some(add(channels::trial())?) } else { None };
        // The scene at every level (its run-start message draws the objects
        // and the start posture, so the 3D panel is never empty); the joints
        // of sampled trials at `steps` only.
        let joints = if level >= LogLevel::Steps { Some(add(channels::joints())?) } else { None };
        let scene = Some(add(channels::scene())?);
        Ok(Self {
            path,
            identity,
            writer,
            file: handle,
            messages: 0,
            completed: 0,
            pending: Vec::new(),
            synced: 0,
            channels: Channels { eval, eval_trial, events, trial, joints, scene },
            last_time: sim_time(0),
            evals: EvalTrack::default(),
            end: None,
            buf: Vec::new(),
        })
    }

    /// Writes the payload in `self.buf` on `channel` at simulated time `t`.
    fn write(&mut self, channel: Channel, t: u64) -> Result<Channel> {
        if t < self.last_time {
            return Err(Error::Output(format!(
                "log {}: a record at {t} ns comes after one at {} ns (records must be in time order)",
                self.path.display(),
                self.last_time
            )));
        }
        self.last_time = t;
        let header = MessageHeader {
            channel_id: channel.id,
            sequence: channel.sequence,
            log_time: t,
            publish_time: t,
        };
        let buf = std::mem::take(&mut self.buf);
        let put = self.put(&header, &buf);
        self.buf = buf;
        put?;
        Ok(Channel { sequence: channel.sequence.wrapping_add(1), ..channel })
    }

    fn write_json<T: serde::Serialize>(&mut self, channel: Channel, t: u64, msg: &T) -> Result<Channel> {
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, msg).map_err(|e| mcap_error(&self.path, e))?;
        self.write(channel, t)
    }

    fn write_proto<T: Encode>(&mut self, channel: Channel, t: u64, msg: &T) -> Result<Channel> {
        self.buf.clear();
        msg.encode(&mut self.buf).map_err(|e| mcap_error(&self.path, e))?;
        self.write(channel, t)
    }

    fn write_event(&mut self, t: u64, message: String) -> Result<()> {
        self.channels.events = self.write_proto(self.channels.events, t, &event(t, message))?;
        Ok(())
    }

    fn eval(&mut self, params: &Params, r: &EvalRecord) -> Result<()> {
        let t = sim_time(r.moves);
        let m = self.evals.messages(params, r);
        let at = Channel { id: self.channels.eval_trial, ..self.channels.eval };
        self.channels.eval = self.write_json(self.channels.eval, t, &m.eval)?;
        self.write_json(at, t, &m.eval_trial)?;
        if let Some(criterion) = m.criterion {
            self.write_event(t, criterion)?;
        }
        Ok(())
    }

    fn trial(&mut self, r: &TrialRecord) -> Result<()> {
        if let Some(ch) = self.channels.trial {
            // Sequence 0 ("not set" to the MCAP libraries): the `trial` field numbers
            // the messages, and a counter costs 3.5 B a message after zstd (docs/logs.md).
            self.write_json(Channel { sequence: 0, ..ch }, sim_time(r.moves_total), &Trial::from(r))?;
        }
        Ok(())
    }

    fn movement(&mut self, params: &Params, r: &MoveRecord) -> Result<()> {
        let t = sim_time(r.moves_total);
        if let (Some(j), Some(s)) = (self.channels.joints, self.channels.scene) {
            self.channels.joints = Some(self.write_proto(j, t, &joints(r))?);
            self.channels.scene =
                Some(self.write_proto(s, t, &scene(params, r, Some(usize::from(r.task))))?);
        }
        Ok(())
    }

    /// Writes the run-end scene (the arm's final posture, where its last
    /// trial left it, that trial's object selected) and event (or, when `interrupted` says why, an
    /// interruption event), the summary and the footer, and syncs the file.
    /// Returns the messages the file holds.
    fn finish(mut self, params: &Params, interrupted: Option<&str>) -> Result<u64> {
        let t = self.last_time;
        let end = match interrupted {
            Some(why) => Ok(format!("run interrupted: {why}")),
            None => match (self.end, self.channels.scene) {
                (Some(posture), Some(s)) => self
                    .write_proto(s, t, &scene(params, &posture, Some(usize::from(posture.task))))
                    .map(|s| {
                        self.channels.scene = Some(s);
                        self.evals.end()
                    }),
                _ => Ok(self.evals.end()),
            },
        };
        let written = end.and_then(|end| self.write_event(t, end));
        let messages = self.messages;
        written.and(self.close_file()).map(|()| messages)
    }

    /// Writes the summary and the footer and syncs the file.
    pub(super) fn close_file(self) -> Result<()> {
        let mut writer = self.writer;
        let finished = writer.finish().map_err(|e| mcap_error(&self.path, disk(e)));
        let flushed = writer
            .into_inner()
            .into_inner()
            .map_err(|e| mcap_error(&self.path, e.into_error()))
            .and_then(|f| f.sync_all().map_err(|e| mcap_error(&self.path, e)));
        finished.map(|_| ()).and(flushed)
    }
}

impl LogSink {
    /// Creates one log per identity (the batch's replications, in batch
    /// order) under `dir`, writing the schemas, channels, the `imsim`
    /// metadata record and the run-start event. `log_every` is the sampling
    /// of `steps` (one trial in `log_every`, at least 1); other levels record
    /// it only.
    pub fn create(
        dir: &Path,
        params: &Params,
        level: LogLevel,
        log_every: u64,
        identities: Vec<LogIdentity>,
    ) -> Result<Self> {
        if level == LogLevel::Steps && log_every == 0 {
            return Err(Error::Input("--log-every must be >= 1 with --log steps".to_string()));
        }
        let config_json = serde_json::to_string(params)
            .map_err(|e| Error::Output(format!("cannot encode the configuration: {e}")))?;
        let logs = identities
            .into_iter()
            .map(|id| ReplicationLog::create(dir, params, level, log_every, id, &config_json))
            .collect::<Result<Vec<_>>>()?;
        Ok(Self { logs, params: params.clone(), error: None, closed: false, finished: Vec::new() })
    }

    /// Closes every file (summary, indexes, footer; after an interruption
    /// event when `interrupted` says why) and returns the first error met
    /// while writing or closing. Closing a closed sink does nothing.
    pub fn close(&mut self, interrupted: Option<&str>) -> Result<()> {
        let mut first = self.error.take();
        self.closed = true;
        for log in std::mem::take(&mut self.logs) {
            let identity = log.identity;
            match log.finish(&self.params, interrupted) {
                Ok(messages) => self.finished.push((identity, messages)),
                Err(e) => first = first.or(Some(e)),
            }
        }
        first.map_or(Ok(()), Err)
    }

    /// Checks, before a run, what [`LogSink::create`] will need: valid
    /// options and a writable log directory for each cell (condition, η_p),
    /// created once per cell however many replications it holds.
    pub fn check(dir: &Path, level: LogLevel, log_every: u64, cells: &[(Condition, f64)]) -> Result<()> {
        if level == LogLevel::Steps && log_every == 0 {
            return Err(Error::Input("--log-every must be >= 1 with --log steps".to_string()));
        }
        for &(condition, lr) in cells {
            if let Some(parent) = super::replication_log_path(dir, condition, lr, 0).parent() {
                std::fs::create_dir_all(parent).map_err(|e| Error::io("create log directory", parent, e))?;
            }
        }
        Ok(())
    }

    /// The path of each replication's log, in batch order.
    pub fn paths(&self) -> Vec<PathBuf> {
        self.logs.iter().map(|l| l.path.clone()).collect()
    }

    /// The identity of each replication's log, in batch order.
    pub fn identities(&self) -> Vec<LogIdentity> {
        self.logs.iter().map(|l| l.identity).collect()
    }

    fn keep(&mut self, r: Result<()>) {
        if let Err(e) = r
            && self.error.is_none()
        {
            self.error = Some(e);
        }
    }

    /// Closes every file (summary, indexes, footer) and returns the first
    /// error met while writing or closing, if any.
    pub fn finish(mut self) -> Result<()> {
        self.close(None)
    }
}

impl RecordSink for LogSink {
    fn eval(&mut self, index: usize, record: &EvalRecord) {
        if let Some(log) = self.logs.get_mut(index) {
            let r = log.eval(&self.params, record);
            self.keep(r);
        }
    }

    fn trial(&mut self, index: usize, record: &TrialRecord) {
        if let Some(log) = self.logs.get_mut(index) {
            let r = log.trial(record);
            self.keep(r);
        }
    }

    fn movement(&mut self, index: usize, record: &MoveRecord) {
        if let Some(log) = self.logs.get_mut(index) {
            let r = log.movement(&self.params, record);
            self.keep(r);
        }
    }

    fn end(&mut self, index: usize, posture: &MoveRecord) {
        if let Some(log) = self.logs.get_mut(index) {
            log.end = Some(*posture);
        }
    }
}
