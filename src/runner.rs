//! Running many replications fast: shard them into small worlds (a few dozen
//! replications each, so a world's working set stays cache-resident) and run
//! the worlds on worker threads, each world to completion. Replications are
//! independent (SPEC §7), so neither the world size nor the thread count
//! changes a bit of any result; only the speed.

use crate::batch::{Batch, Outcome, RecordSink, Recording};
use imsim_systems::components::Model;
use imsim_systems::spawn::ReplicationInit;
use std::ops::Range;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Replications per world when the caller does not choose: measured fastest
/// on the 2-core machine (`cargo bench --bench step`: 64 replications per
/// world ran 45% more moves per second per thread than 1,024).
pub const DEFAULT_WORLD_SIZE: usize = 64;

/// How a set of replications is split and run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Plan {
    /// Replications per world (the last world may hold fewer).
    pub world_size: usize,
    /// Worker threads running worlds side by side.
    pub threads: usize,
    /// Which records beyond evaluations the worlds collect.
    pub recording: Recording,
}

/// The result of running one world: its replications' outcomes and its sink.
struct Done<S> {
    shard: usize,
    outcomes: Vec<Outcome>,
    sink: S,
}

/// Runs `inits` as `plan` says. `make_sink(range)` creates the record sink of
/// the world holding `inits[range]`; it receives indices local to that world
/// (0..range.len()). `progress(delta)` is called from the workers with the
/// training trials done since their previous call. Returns the outcomes in
/// the order of `inits` and the sinks in shard order with their ranges.
pub fn run<S, F>(
    model: &Model,
    inits: &[ReplicationInit],
    plan: Plan,
    make_sink: F,
    progress: &(dyn Fn(u64) + Sync),
) -> (Vec<Outcome>, Vec<(Range<usize>, S)>)
where
    S: RecordSink + Send,
    F: Fn(Range<usize>) -> S + Sync,
{
    let size = plan.world_size.max(1);
    let shards: Vec<Range<usize>> =
        (0..inits.len()).step_by(size).map(|start| start..(start + size).min(inits.len())).collect();
    let next = AtomicUsize::new(0);
    let done: Mutex<Vec<Done<S>>> = Mutex::new(Vec::with_capacity(shards.len()));
    let workers = plan.threads.clamp(1, shards.len().max(1));
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                loop {
                    let shard = next.fetch_add(1, Ordering::Relaxed);
                    let Some(range) = shards.get(shard) else { break };
                    let mut batch = Batch::new(model.clone(), &inits[range.clone()], plan.recording);
                    let mut sink = make_sink(range.clone());
                    let mut reported = 0;
                    batch.run(&mut sink, &mut |trials| {
                        progress(trials - reported);
                        reported = trials;
                    });
                    let outcomes = (0..batch.len()).map(|i| batch.outcome(i)).collect();
                    done.lock().expect("a worker panicked").push(Done { shard, outcomes, sink });
                }
            });
        }
    });
    let mut done = done.into_inner().expect("a worker panicked");
    done.sort_by_key(|d| d.shard);
    let mut outcomes = Vec::with_capacity(inits.len());
    let mut sinks = Vec::with_capacity(done.len());
    for d in done {
        outcomes.extend(d.outcomes);
        sinks.push((shards[d.shard].clone(), d.sink));
    }
    (outcomes, sinks)
}
