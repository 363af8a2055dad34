//! Training arm-moves per second through the runner (`imsim::runner::run`,
//! what `imsim run` and `imsim experiment` use), per condition, on 1 and 2
//! worker threads.
//!
//!     cargo bench --bench runner
//!
//! Names: `runner/<condition>/<threads>t`. One iteration runs 128
//! replications × 1,000 training trials from scratch in worlds of 64 (the
//! default world size; each world iterates sequentially, the worker threads
//! run worlds side by side). The throughput is the training moves of the run
//! (`Outcome::moves`, the figure `imsim run` prints), under
//! `common::training_model` (no evaluation after a one-trial-per-task one at
//! trial 0), so the figure is the cost of a training move, trial
//! bookkeeping included. `runner/tp+eval/<threads>t` runs the default model:
//! its two evaluations (trials 0 and 1,000: 8 tasks × 20 trials each, up to
//! 20 moves a trial) take time but add no training moves; at 1,000 trials
//! they weigh far more than in a full run (one per 1,000 trials).
//!
//! `IMSIM_BENCH_CLOCK=cpu` measures the process's CPU time (all threads)
//! instead of wall time (group `runner-cpu`): moves per CPU-second, the cost
//! per core on a machine shared with other work (it cannot show scaling).
// `unsafe` is an error in the benches but for the one libc call of
// `common::process_cpu_ns` (tests/architecture.rs checks it).
#![deny(unsafe_code)]

mod common;

use common::{Discard, clock_suffix, inits, main_with_clock, model, run_worlds, training_model};
use criterion::measurement::Measurement;
use criterion::{BenchmarkId, Criterion, Throughput};
use imsim::runner::{DEFAULT_GROUP_SIZE, Plan};
use imsim_systems::Condition;
use imsim_systems::components::Model;
use imsim_systems::spawn::ReplicationInit;
use std::time::Duration;

/// Replications per iteration: two worlds of 64.
const REPLICATIONS: u32 = 128;

/// Training trials per replication.
const TRIALS: u64 = 1000;

/// Runs `inits` of `model` on `threads` workers; returns the training moves done.
fn run_all(model: &Model, inits: &[ReplicationInit], threads: usize) -> u64 {
    let plan = Plan { group_size: DEFAULT_GROUP_SIZE, threads, recording: Default::default() };
    let (outcomes, _) = run_worlds(model, inits, plan, |_| Discard);
    outcomes.iter().map(|o| o.moves).sum()
}

fn runner<M: Measurement>(c: &mut Criterion<M>) {
    let mut group = c.benchmark_group(format!("runner{}", clock_suffix()));
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(5));
    let cases = Condition::ALL.into_iter().map(|c| (c.name().to_string(), c, training_model())).chain([(
        "tp+eval".to_string(),
        Condition::Tp,
        model(),
    )]);
    for (name, condition, model) in cases {
        let inits = inits(condition, REPLICATIONS, TRIALS);
        // The run is deterministic: its move count is that of every iteration.
        let moves = run_all(&model, &inits, 2);
        group.throughput(Throughput::Elements(moves));
        for threads in [1, 2] {
            group.bench_function(BenchmarkId::new(&name, format!("{threads}t")), |b| {
                b.iter(|| run_all(&model, &inits, threads));
            });
        }
    }
    group.finish();
}

fn main() {
    main_with_clock(runner, runner);
}
