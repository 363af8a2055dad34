//! [`Live`]: what the live view watches of a run (the runner's
//! [`Watch`]): one replication's records, published as the log writes
//! them, with the same encoders, and every replication's evaluations for
//! `/experiment/cells`.
//!
//! Costs and bounds:
//! - nothing is encoded for a channel no client subscribes to
//!   (`RawChannel::has_sinks`, an atomic load), but for the shown
//!   replication's `/eval`, `/eval/trial` and `/events`, which are kept
//!   (the latest 500 of each) for clients that connect later;
//! - the shown replication's chunk collects move records only while a
//!   client subscribes to `/arm/scene` or `/arm/joints` (one sampled trial
//!   in [`MOVES_EVERY`], on top of its log's), and trial records only
//!   while one subscribes to `/trial`;
//! - `/arm/scene`, `/arm/joints` and `/trial` go out at most [`RATE_HZ`]
//!   times a second of wall time each, however fast the batch runs and
//!   whatever `--log` says; `/eval` and `/events` go out whole;
//! - publishing never waits: each client's queue drops its oldest message
//!   when full. Only `--live-pace` waits: the shown replication then runs
//!   in a group of its own on a thread of its own (`crate::runner::layout`),
//!   which sleeps so that its simulated time runs at the pace, while every
//!   other replication runs at full speed.

use super::Server;
use super::board::Board;
use crate::log::evaluation::EvalTrack;
use crate::log::foxglove::{event, joints, run_start_text, scene, start_scene};
use crate::log::messages::Trial;
use crate::log::{LogIdentity, LogLevel, MOVE_NS};
use crate::runner::batch::Recording;
use crate::runner::interrupt;
use crate::runner::watch::{Watch, WatchSink};
use ::foxglove::{Encode, RawChannel};
use imsim_systems::Params;
use imsim_systems::records::{EvalRecord, MoveRecord, TrialRecord};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// At most this many `/arm/scene` (and `/arm/joints`, and `/trial`)
/// messages a second of wall time.
pub const RATE_HZ: u32 = 30;

/// While a client watches the arm at full speed, the shown replication's
/// chunk records the moves of one training trial in this many (or in the
/// greatest common divisor of it and `--log-every`, so the log keeps its
/// own); paced, every trial.
pub const MOVES_EVERY: u64 = 16;

/// The replication the live view shows.
#[derive(Clone, Debug, PartialEq)]
pub struct Subject {
    /// Its position among the run's inits.
    pub position: usize,
    /// Who it is.
    pub identity: LogIdentity,
    /// Its run length in training trials.
    pub trials: u64,
    /// The run's log level (named in its run-start event).
    pub level: LogLevel,
}

/// What the live view watches of one run (a `run`, or one variant's share
/// of an experiment): [`Watch`] for [`crate::runner::run`].
pub struct Live<'a> {
    server: &'a Server,
    params: Params,
    /// The shown replication, if this run holds it (a variant's share in a
    /// shard may not).
    subject: Option<Subject>,
    /// The cells of an experiment, with every replication's latest evaluation.
    board: Option<Mutex<Board>>,
}

impl<'a> Live<'a> {
    /// Watches `subject` under `params`, and, with a `board`, every
    /// replication's evaluations for `/experiment/cells`.
    pub fn new(server: &'a Server, params: &Params, subject: Option<Subject>, board: Option<Board>) -> Self {
        Self { server, params: params.clone(), subject, board: board.map(Mutex::new) }
    }
}

impl Watch for Live<'_> {
    fn watched(&self) -> Option<usize> {
        self.subject.as_ref().map(|s| s.position)
    }

    fn paced(&self) -> bool {
        self.server.options().pace.is_some()
    }

    fn eval(&self, position: usize, record: &EvalRecord) {
        let (Some(board), cells) = (&self.board, &self.server.channels().cells) else { return };
        let Ok(mut board) = board.lock() else { return };
        board.eval(&self.params, position, record);
        // Kept for a client that subscribes later: where evaluations are
        // minutes apart (one paced replication) its Table would wait as long.
        if board.due(Instant::now()) {
            self.server.publish_kept(cells, &board.message());
        }
    }

    fn sink(&self) -> Box<dyn WatchSink + '_> {
        let mut sink = Replication {
            live: self,
            pace: self.server.options().pace.map(|factor| Pace { factor, anchor: None }),
            trials: Rate::new(),
            moves: Rate::new(),
            evals: EvalTrack::default(),
            buf: Vec::new(),
        };
        let c = self.server.channels();
        if let Some(s) = &self.subject {
            let start = run_start_text(&s.identity, self.params.objects.len(), s.level);
            sink.publish_event(&c.events, start);
        }
        if c.scene.has_sinks() {
            sink.publish_proto(&c.scene, &start_scene(&self.params));
        }
        Box::new(sink)
    }
}

/// At most [`RATE_HZ`] admissions a second.
struct Rate {
    next: Instant,
}

impl Rate {
    fn new() -> Self {
        Self { next: Instant::now() }
    }

    /// Whether a message may go now (and if so, the next one waits).
    fn admit(&mut self) -> bool {
        let now = Instant::now();
        let go = now >= self.next;
        if go {
            self.next = now + Duration::from_secs(1) / RATE_HZ;
        }
        go
    }
}

/// `--live-pace`: the shown replication's simulated time against the wall clock.
struct Pace {
    factor: f64,
    /// Training moves and the instant they were reached.
    anchor: Option<(u64, Instant)>,
}

impl Pace {
    /// Sleeps until simulated time at `moves` training moves is due
    /// (`factor` × real time since the anchor); a group that has fallen
    /// more than a second behind takes a new anchor rather than rush. A
    /// stop request (SIGINT, SIGTERM) ends the pacing at once, so the group
    /// checkpoints without delay.
    fn wait(&mut self, moves: u64) {
        if interrupt::requested().is_some() {
            return;
        }
        let now = Instant::now();
        let Some((start, at)) = self.anchor else {
            self.anchor = Some((moves, now));
            return;
        };
        let sim = moves.saturating_sub(start) as f64 * MOVE_NS as f64 / 1e9;
        let due = at + Duration::from_secs_f64((sim / self.factor).min(1e9));
        if now > due + Duration::from_secs(1) {
            self.anchor = Some((moves, now));
            return;
        }
        while let Some(left) = due.checked_duration_since(Instant::now()) {
            if interrupt::requested().is_some() {
                return;
            }
            std::thread::sleep(left.min(Duration::from_millis(100)));
        }
    }
}

/// The shown replication's sink ([`WatchSink`]), on its group's thread.
struct Replication<'a> {
    live: &'a Live<'a>,
    pace: Option<Pace>,
    trials: Rate,
    moves: Rate,
    /// What the shown replication's evaluations carry from one to the next.
    evals: EvalTrack,
    buf: Vec<u8>,
}

impl Replication<'_> {
    fn publish_json<T: serde::Serialize>(&mut self, channel: &RawChannel, msg: &T) {
        self.buf.clear();
        if serde_json::to_writer(&mut self.buf, msg).is_ok() {
            channel.log(&self.buf);
        }
    }

    fn publish_proto<T: Encode>(&mut self, channel: &RawChannel, msg: &T) {
        self.buf.clear();
        if msg.encode(&mut self.buf).is_ok() {
            channel.log(&self.buf);
        }
    }

    /// `/eval` and `/eval/trial`: encoded whether or not a client
    /// subscribes, and kept for the ones that come later.
    fn publish_kept_json<T: serde::Serialize>(&mut self, channel: &RawChannel, msg: &T) {
        self.buf.clear();
        if serde_json::to_writer(&mut self.buf, msg).is_ok() {
            self.live.server.publish_kept(channel, &self.buf);
        }
    }

    /// An `/events` message, kept as `/eval` is, stamped with the wall
    /// clock (the viewer's clock, live; a log stamps it with simulated time).
    fn publish_event(&mut self, channel: &RawChannel, text: String) {
        self.buf.clear();
        let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH);
        let ns = now.map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX));
        if event(ns, text).encode(&mut self.buf).is_ok() {
            self.live.server.publish_kept(channel, &self.buf);
        }
    }

    fn wait(&mut self, moves: u64) {
        if let Some(p) = &mut self.pace {
            p.wait(moves);
        }
    }
}

impl WatchSink for Replication<'_> {
    fn recording(&self) -> Recording {
        let c = self.live.server.channels();
        let paced = self.pace.is_some();
        let arm = c.scene.has_sinks() || c.joints.has_sinks();
        Recording {
            trials: c.trial.has_sinks(),
            moves_every: if paced {
                1
            } else if arm {
                MOVES_EVERY
            } else {
                0
            },
        }
    }

    fn eval(&mut self, r: &EvalRecord) {
        self.wait(r.moves);
        let c = self.live.server.channels();
        let m = self.evals.messages(&self.live.params, r);
        self.publish_kept_json(&c.eval, &m.eval);
        self.publish_kept_json(&c.eval_trial, &m.eval_trial);
        if let Some(criterion) = m.criterion {
            self.publish_event(&c.events, criterion);
        }
        // A log ends the run once it closes; the view, at the last evaluation.
        if self.live.subject.as_ref().is_some_and(|s| r.trial >= s.trials) {
            let end = self.evals.end();
            self.publish_event(&c.events, end);
        }
    }

    fn trial(&mut self, r: &TrialRecord) {
        self.wait(r.moves_total);
        let c = self.live.server.channels();
        if c.trial.has_sinks() && self.trials.admit() {
            self.publish_json(&c.trial, &Trial::from(r));
        }
    }

    fn movement(&mut self, r: &MoveRecord) {
        self.wait(r.moves_total);
        let c = self.live.server.channels();
        if (c.scene.has_sinks() || c.joints.has_sinks()) && self.moves.admit() {
            self.publish_proto(&c.joints, &joints(r));
            self.publish_proto(&c.scene, &scene(&self.live.params, r, Some(usize::from(r.task))));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rate_admits_at_most_thirty_a_second() {
        let mut rate = Rate::new();
        let start = Instant::now();
        let mut admitted = 0;
        while start.elapsed() < Duration::from_millis(200) {
            admitted += u32::from(rate.admit());
        }
        // 200 ms at 30 Hz: the first at once, then one every 33 ms.
        assert!((6..=8).contains(&admitted), "{admitted}");
    }

    #[test]
    fn the_pace_runs_simulated_time_at_its_factor() {
        // 20 moves are 1 s of simulated time: 0.1 s at 10x.
        let mut pace = Pace { factor: 10.0, anchor: None };
        let start = Instant::now();
        pace.wait(100);
        assert!(start.elapsed() < Duration::from_millis(20), "the first record anchors");
        pace.wait(120);
        let took = start.elapsed();
        assert!(took >= Duration::from_millis(100) && took < Duration::from_millis(300), "{took:?}");
        // Far behind: a new anchor, no rush.
        std::thread::sleep(Duration::from_millis(1200));
        let again = Instant::now();
        pace.wait(121);
        assert!(again.elapsed() < Duration::from_millis(20));
    }
}
