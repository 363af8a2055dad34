//! Running many replications fast: split them into groups of
//! `--group-size` consecutive replications (each group one [`Batch`], whose
//! chunks stay cache-resident) and run the groups on worker threads, each
//! group to completion, with its own checkpoint file and record sink.
//! Replications are independent (docs/model.md §7), so neither the group size nor the
//! thread count changes a bit of any result; only the speed.

pub mod batch;
pub mod checkpoint;
pub mod inits;
pub mod interrupt;
pub mod isa;
pub mod memory;
pub mod threads;
pub mod watch;

use crate::console::progress::Feed;
use crate::error::{Error, Result};
use crate::runner::batch::{BURST, Batch, History, Outcome, RecordSink, Recording};
use crate::runner::inits::Inits;
use checkpoint::Checkpointing;
use imsim_systems::components::Model;
use imsim_systems::snapshot::{Decoder, Encoder, SnapshotError};
use imsim_systems::spawn::ReplicationInit;
use std::ops::Range;
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use watch::{Tee, Watch, WatchSink};

/// How many moves of a group pass between two progress reports.
const PROGRESS_EVERY: u64 = 256;

/// Replications per group when the caller does not choose: measured fastest
/// on the 2-core machine (`cargo bench --bench step`: 64 replications per
/// group ran 45% more moves per second per thread than 1,024).
pub const DEFAULT_GROUP_SIZE: usize = 64;

/// How a set of replications is split and run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Plan {
    /// Replications per group (the last group may hold fewer).
    pub group_size: usize,
    /// Worker threads running groups side by side.
    pub threads: usize,
    /// Which records beyond evaluations the groups collect.
    pub recording: Recording,
}

/// A group's record sink, as the runner needs it for checkpoints.
pub trait GroupSink: RecordSink + Send {
    /// For a checkpoint: makes every record received so far durable and
    /// writes what the sink needs to go on from here (the runner passes it
    /// back to the sink factory on resume). Returns the first error the sink
    /// met since the previous call, if any.
    fn save(&mut self, e: &mut Encoder) -> Result<()>;
    /// The group's run is over, or was interrupted (`interrupted` says why):
    /// closes what the sink holds open, e.g. finishes its log files.
    fn close(&mut self, interrupted: Option<&str>) -> Result<()>;
}

impl GroupSink for History {
    /// A history lives in memory only: it is not carried across a
    /// checkpoint (commands that checkpoint use sinks that are).
    fn save(&mut self, _: &mut Encoder) -> Result<()> {
        Ok(())
    }

    fn close(&mut self, _: Option<&str>) -> Result<()> {
        Ok(())
    }
}

/// How a run ended.
pub enum Ran<T> {
    /// Every group finished.
    Done(T),
    /// A signal stopped the run; every group that had started wrote a
    /// checkpoint and closed its sink.
    Interrupted(i32),
}

impl<T> Ran<T> {
    /// What the run returned, if it was not interrupted.
    pub fn done(self) -> Option<T> {
        match self {
            Ran::Done(t) => Some(t),
            Ran::Interrupted(_) => None,
        }
    }
}

/// What a finished run returns.
pub struct RunOutput<S> {
    /// Every replication's outcome, in the order of the inits.
    pub outcomes: Vec<Outcome>,
    /// Each group's (closed) sink with the range of inits it held, in order.
    pub sinks: Vec<(Range<usize>, S)>,
}

/// The result of running one group: its replications' outcomes and its sink.
struct Done<S> {
    group: usize,
    outcomes: Vec<Outcome>,
    sink: S,
}

/// How one group's run ended.
enum GroupEnd<S> {
    Finished(Done<S>),
    Interrupted(i32),
}

/// Runs `inits` as `plan` says, in the groups of [`layout`]: a watched
/// replication that is paced ([`Watch::paced`]) runs alone in its group,
/// on a thread of its own beside the `plan.threads` workers (a resume
/// keeps the layout its checkpoints were written in: [`checkpoint::alone`]). `make_sink(range, saved)` creates the record
/// sink of the group holding `inits[range]`; it receives indices local to
/// that group (0..range.len()) and, when the group resumes from a
/// checkpoint, the state its [`GroupSink::save`] wrote. With `checkpoints`,
/// each group writes its state as [`Checkpointing`] says and stops at the
/// next move boundary after SIGINT/SIGTERM (see [`crate::runner::interrupt`]).
/// The workers feed `progress` the training trials done and the
/// replications finished (a resumed group first what its checkpoint had). A `watch` (the live view) sees copies of
/// the records as [`watch`] says, and changes no file. The first error of any group (a sink
/// that cannot write, a checkpoint that cannot be read or written) stops the
/// other groups at their next move, with a checkpoint, and is returned.
pub fn run<S, F, I>(
    model: &Model,
    inits: &I,
    plan: Plan,
    checkpoints: Option<&Checkpointing>,
    make_sink: F,
    progress: &Feed,
    watch: Option<&dyn Watch>,
) -> Result<Ran<RunOutput<S>>>
where
    S: GroupSink,
    F: Fn(Range<usize>, Option<&mut Decoder>) -> Result<S> + Sync,
    I: Inits + ?Sized,
{
    // A paced replication waits for the wall clock: alone in its group, on
    // a thread of its own, it holds up no other replication.
    let paced = watch.filter(|w| w.paced()).and_then(|w| w.watched()).filter(|&p| p < inits.count());
    let alone = match checkpoints {
        Some(c) => checkpoint::alone(c, paced)?,
        None => paced,
    };
    let groups = layout(inits.count(), plan.group_size.max(1), alone);
    if let Some(c) = checkpoints.filter(|c| c.resume) {
        checkpoint::check_groups(&c.dir, groups.len())?;
    }
    let alone = alone.and_then(|p| groups.iter().position(|g| *g == (p..p + 1)));
    let shared: Vec<usize> = (0..groups.len()).filter(|&g| Some(g) != alone).collect();
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let ends: Mutex<Vec<Result<GroupEnd<S>>>> = Mutex::new(Vec::with_capacity(groups.len()));
    let run_group = |index: usize| {
        let range = groups[index].clone();
        // A group's inits are made when it starts, never all at once.
        let inits = inits.range(range.clone());
        let group = Group { index, range, model, inits: &inits, plan, watch };
        let end = group.run(checkpoints, &make_sink, progress, &failed);
        if end.is_err() {
            failed.store(true, Ordering::Relaxed);
        }
        ends.lock().expect("a worker panicked").push(end);
    };
    let run_group = &run_group;
    let workers = plan.threads.clamp(1, shared.len().max(1));
    std::thread::scope(|scope| {
        if let Some(index) = alone {
            threads::spawn_scoped(scope, move || run_group(index));
        }
        for _ in 0..workers {
            threads::spawn_scoped(scope, || {
                loop {
                    if failed.load(Ordering::Relaxed)
                        || (checkpoints.is_some() && interrupt::requested().is_some())
                    {
                        break;
                    }
                    let Some(&index) = shared.get(next.fetch_add(1, Ordering::Relaxed)) else { break };
                    run_group(index);
                }
            });
        }
    });
    let mut done = Vec::with_capacity(groups.len());
    let (mut first_error, mut signal) = (None, None);
    for end in ends.into_inner().expect("a worker panicked") {
        match end {
            Ok(GroupEnd::Finished(d)) => done.push(d),
            Ok(GroupEnd::Interrupted(s)) => signal = Some(s),
            Err(e) => first_error = first_error.or(Some(e)),
        }
    }
    if let Some(e) = first_error {
        return Err(e);
    }
    if let Some(s) = signal.or_else(|| (done.len() < groups.len()).then(interrupt::requested).flatten()) {
        return Ok(Ran::Interrupted(s));
    }
    done.sort_by_key(|d| d.group);
    let mut outcomes = Vec::with_capacity(inits.count());
    let mut sinks = Vec::with_capacity(done.len());
    for d in done {
        outcomes.extend(d.outcomes);
        sinks.push((groups[d.group].clone(), d.sink));
    }
    Ok(Ran::Done(RunOutput { outcomes, sinks }))
}

/// The groups of `count` replications: runs of `size` consecutive ones,
/// except that replication `alone` is a group of its own (the group that
/// would hold it is split around it). Replications are independent, so the
/// layout changes no bit of any result.
pub fn layout(count: usize, size: usize, alone: Option<usize>) -> Vec<Range<usize>> {
    let mut groups = Vec::new();
    for start in (0..count).step_by(size.max(1)) {
        let group = start..(start + size.max(1)).min(count);
        match alone.filter(|p| group.contains(p)) {
            None => groups.push(group),
            Some(p) => groups
                .extend([group.start..p, p..p + 1, p + 1..group.end].into_iter().filter(|g| !g.is_empty())),
        }
    }
    groups
}

/// One group of a run: which replications it holds and under what.
struct Group<'a> {
    index: usize,
    range: Range<usize>,
    model: &'a Model,
    inits: &'a [ReplicationInit],
    plan: Plan,
    watch: Option<&'a dyn Watch>,
}

impl Group<'_> {
    /// Builds the group's batch (from its checkpoint when resuming) and steps
    /// it to the end of its run or to an interruption.
    fn run<S, F>(
        &self,
        checkpoints: Option<&Checkpointing>,
        make_sink: &F,
        progress: &Feed,
        failed: &AtomicBool,
    ) -> Result<GroupEnd<S>>
    where
        S: GroupSink,
        F: Fn(Range<usize>, Option<&mut Decoder>) -> Result<S>,
    {
        let file = checkpoints.map(|c| crate::outdir::layout::group_file(&c.dir, self.index));
        let saved = match (&file, checkpoints) {
            (Some(f), Some(c)) if c.resume => checkpoint::read_group(f, c.job)?,
            _ => None,
        };
        let (mut batch, mut sink) = match &saved {
            Some(payload) => {
                let bad = |e: SnapshotError| {
                    let f = file.as_deref().unwrap_or(Path::new("?"));
                    Error::Input(format!("checkpoint {}: {e}", f.display()))
                };
                let mut d = Decoder::new(payload);
                let batch_bytes = d.bytes().map_err(bad)?;
                let mut wd = Decoder::new(batch_bytes);
                let batch = Batch::restore(self.model.clone(), self.inits, self.plan.recording, &mut wd)
                    .map_err(bad)?;
                wd.finish().map_err(bad)?;
                let sink_state = d.bytes().map_err(bad)?;
                let mut sd = Decoder::new(sink_state);
                let sink = make_sink(self.range.clone(), Some(&mut sd))?;
                sd.finish().map_err(bad)?;
                d.finish().map_err(bad)?;
                (batch, sink)
            }
            None => (
                Batch::new(self.model.clone(), self.inits, self.plan.recording),
                make_sink(self.range.clone(), None)?,
            ),
        };
        let was_finished = batch.is_finished();
        let len = batch.len().max(1) as u64;
        let every = checkpoints.map_or(0, |c| c.every);
        let halt_after = checkpoints.and_then(|c| c.halt_after);
        // The next multiple of `every` trials per replication (never, for 0).
        let next_after =
            |trials: u64| trials.checked_div(every).map_or(u64::MAX, |k| (k + 1).saturating_mul(every));
        let mut next_checkpoint = next_after(batch.trials_done() / len);
        // The watched replication's index in the group and its sink, if here.
        let watch = self.watch;
        let mut watched = watch.and_then(|w| {
            let p = w.watched().filter(|p| self.range.contains(p))?;
            Some((p - self.range.start, w.sink()))
        });
        let mut recording = self.plan.recording;
        let mut reported = (batch.trials_done(), batch.finished());
        progress.resumed(reported.0, reported.1 as u64);
        let mut report = |batch: &Batch| {
            let now = (batch.trials_done(), batch.finished());
            progress.add(now.0 - reported.0, (now.1 - reported.1) as u64);
            reported = now;
        };
        let (mut moves, mut since_report) = (0u64, 0u64);
        while !batch.is_finished() {
            if let Some(c) = checkpoints {
                if halt_after == Some(moves) {
                    interrupt::simulate(signal_hook::consts::SIGINT);
                }
                let stop = interrupt::requested().or_else(|| failed.load(Ordering::Relaxed).then_some(0));
                if let Some(signal) = stop {
                    self.save(c, &batch, &mut sink)?;
                    let why = match signal {
                        0 => "another group of the run failed".to_string(),
                        s => format!(
                            "{} at trial {} (of the group's replications, on average)",
                            interrupt::name(s),
                            batch.trials_done() / len
                        ),
                    };
                    sink.close(Some(&format!("{why}; continue with `imsim resume`")))?;
                    return Ok(GroupEnd::Interrupted(signal));
                }
            }
            // A burst of moves, cut short to stop exactly at `halt_after`.
            let burst = halt_after.map_or(BURST, |h| h.saturating_sub(moves).clamp(1, BURST));
            if let Some((i, w)) = &watched {
                let wanted = self.plan.recording.union(w.recording());
                if wanted != recording {
                    batch.set_recording(*i, wanted);
                    recording = wanted;
                }
            }
            batch.advance(burst);
            match watch {
                None => batch.drain(&mut sink),
                Some(watch) => batch.drain(&mut Tee {
                    sink: &mut sink,
                    plan: self.plan.recording,
                    base: self.range.start,
                    watch,
                    watched: watched.as_mut().map(|(i, w)| (*i, &mut **w as &mut dyn WatchSink)),
                }),
            }
            moves += burst;
            since_report += burst;
            if since_report >= PROGRESS_EVERY {
                since_report = 0;
                report(&batch);
            }
            if batch.trials_done() / len >= next_checkpoint
                && let Some(c) = checkpoints
            {
                self.save(c, &batch, &mut sink)?;
                next_checkpoint = next_after(batch.trials_done() / len);
            }
        }
        report(&batch);
        batch.end(&mut sink);
        sink.close(None)?;
        if let Some(c) = checkpoints
            && !was_finished
        {
            self.save(c, &batch, &mut sink)?;
        }
        let outcomes = (0..batch.len()).map(|i| batch.outcome(i)).collect();
        Ok(GroupEnd::Finished(Done { group: self.index, outcomes, sink }))
    }

    /// Writes the group's checkpoint file: the batch, then the sink's state.
    fn save<S: GroupSink>(&self, c: &Checkpointing, batch: &Batch, sink: &mut S) -> Result<()> {
        let mut replications = Encoder::default();
        batch.snapshot(&mut replications);
        let mut state = Encoder::default();
        sink.save(&mut state)?;
        let mut e = Encoder::default();
        e.bytes(&replications.into_bytes());
        e.bytes(&state.into_bytes());
        checkpoint::write_group(
            &crate::outdir::layout::group_file(&c.dir, self.index),
            c.job,
            &e.into_bytes(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runner::batch::History;
    use crate::runner::inits::CellInits;
    use crate::runner::watch::WatchSink;
    use imsim_systems::records::{EvalRecord, MoveRecord, TrialRecord};
    use imsim_systems::{Condition, Params};
    use std::time::{Duration, Instant};

    #[test]
    fn the_alone_replication_is_a_group_of_its_own() {
        assert_eq!(layout(10, 4, None), [0..4, 4..8, 8..10]);
        assert_eq!(layout(10, 4, Some(5)), [0..4, 4..5, 5..6, 6..8, 8..10]);
        assert_eq!(layout(10, 4, Some(0)), [0..1, 1..4, 4..8, 8..10]);
        assert_eq!(layout(10, usize::MAX, Some(9)), [0..9, 9..10]);
        assert_eq!((layout(1, 4, Some(0)).len(), layout(1, 4, Some(0)).first()), (1, Some(&(0..1))));
        assert_eq!(layout(3, 1, Some(1)), [0..1, 1..2, 2..3]);
    }

    /// A paced watch of replication 2 whose sink holds, at the
    /// replication's first evaluation, until the feed says every other
    /// replication has finished (at most a minute).
    struct Held<'a> {
        feed: &'a Feed,
        others: u64,
        saw_them_finish: AtomicBool,
    }

    impl Watch for Held<'_> {
        fn watched(&self) -> Option<usize> {
            Some(2)
        }
        fn paced(&self) -> bool {
            true
        }
        fn eval(&self, _: usize, _: &EvalRecord) {}
        fn sink(&self) -> Box<dyn WatchSink + '_> {
            Box::new(Holding { held: self, waited: false })
        }
    }

    struct Holding<'a> {
        held: &'a Held<'a>,
        waited: bool,
    }

    impl WatchSink for Holding<'_> {
        fn recording(&self) -> Recording {
            Recording::default()
        }
        fn eval(&mut self, _: &EvalRecord) {
            if std::mem::replace(&mut self.waited, true) {
                return;
            }
            let until = Instant::now() + Duration::from_secs(60);
            while Instant::now() < until {
                if self.held.feed.status().replications >= self.held.others {
                    self.held.saw_them_finish.store(true, Ordering::Relaxed);
                    return;
                }
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        fn trial(&mut self, _: &TrialRecord) {}
        fn movement(&mut self, _: &MoveRecord) {}
    }

    #[test]
    fn a_paced_replication_holds_up_no_other_replication_even_on_one_thread() {
        let params = Params::default();
        let inits =
            CellInits { condition: Condition::Tp, predictor_lr: 0.05, trials: 300, master: 7, indices: 0..5 };
        let model = Model::new(&params);
        let plan = Plan { group_size: 64, threads: 1, recording: Recording::default() };
        let sink = |r: Range<usize>, _: Option<&mut Decoder>| Ok(History::new(r.len()));
        let digests = |ran: Ran<RunOutput<History>>| {
            let done = ran.done().expect("no checkpoints, no interruption");
            (done.outcomes.iter().map(|o| o.digest).collect::<Vec<_>>(), done.sinks.len())
        };
        let feed = Feed::quiet();
        let held = Held { feed: &feed, others: 4, saw_them_finish: AtomicBool::new(false) };
        let watched = run(&model, &inits, plan, None, sink, &feed, Some(&held)).unwrap();
        assert!(
            held.saw_them_finish.load(Ordering::Relaxed),
            "the 4 other replications (one group of 64, one thread) finished while the paced one waited"
        );
        let (watched, groups) = digests(watched);
        assert_eq!(groups, 3, "0..2, 2..3 alone, 3..5");
        let (plain, groups) = digests(run(&model, &inits, plan, None, sink, &Feed::quiet(), None).unwrap());
        assert_eq!(groups, 1);
        assert_eq!(watched, plain, "the same bits in any layout");
    }
}
