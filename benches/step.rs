//! Arm-moves per second of one burst (`Batch::advance(BURST)`: 256 moves of
//! every replication of one warm world, chunk by chunk), per condition and
//! world size, and the per-move cost against the world size (the cache curve).
//!
//!     cargo bench --bench step                         # in-world pool: all cores
//!     IMSIM_BENCH_THREADS=1 cargo bench --bench step   # in-world pool: 1 thread
//!
//! Names: `step-<t>t/<condition>/<replications>` (every condition at 1, 64,
//! 1,024, 16,384 and 100,000 replications) and `scale-<t>t/tp/<replications>`
//! (`tp` from 1 to 100,000 replications, every world warmed by the same 50
//! schedule runs, so only the size differs). `<t>` is the size of bevy's
//! `ComputeTaskPool`, which is process-wide and set once: a world of several
//! chunks (64 replications each) steps groups of chunks side by side on it.
//! Criterion reports elements (= arm moves) per second.
//!
//! `IMSIM_BENCH_CLOCK=cpu` measures the process's CPU time instead of wall
//! time (groups `step-<t>t-cpu`, `scale-<t>t-cpu`): the cost per core on a
//! machine shared with other work.
//!
//! A world is built and warmed only when its bench runs (a filter such as
//! `-- tp/100000` skips the others' warm-up).
// `unsafe` is an error in the benches but for the one libc call of
// `common::process_cpu_ns` (tests/architecture.rs checks it).
#![deny(unsafe_code)]

mod common;

use common::{Discard, burst, clock_suffix, main_with_clock, pool_threads, warm_batch};
use criterion::measurement::Measurement;
use criterion::{BenchmarkGroup, BenchmarkId, Criterion, Throughput};
use imsim::runner::batch::Batch;
use imsim_systems::Condition;
use std::time::Duration;

/// The world sizes of the per-condition table.
const SIZES: [u32; 5] = [1, 64, 1024, 16_384, 100_000];

/// The world sizes of the cache curve (`tp` only).
const CURVE: [u32; 9] = [1, 16, 64, 256, 1024, 4096, 16_384, 32_768, 100_000];

/// Schedule runs a world of `replications` makes before it is measured:
/// 3,000, fewer for big worlds (at most 5 M moves of warm-up; at least 50
/// runs, past the first trials of every replication).
fn warm_moves(replications: u32) -> usize {
    (5_000_000 / replications as usize).clamp(50, 3000)
}

/// Schedule runs before a world of the cache curve is measured (the same at
/// every size).
const CURVE_WARM: usize = 50;

/// Sets the group's sampling for worlds of `replications`: a schedule run of
/// 100,000 replications takes tens of milliseconds, one of a single
/// replication about a microsecond.
fn configure<M: Measurement>(group: &mut BenchmarkGroup<'_, M>, replications: u32) {
    let (samples, warm_up, measure) = match replications {
        0..=1024 => (20, 0.5, 2.0),
        1025..=16_384 => (10, 0.5, 3.0),
        _ => (10, 0.5, 3.0),
    };
    group.sample_size(samples);
    group.warm_up_time(Duration::from_secs_f64(warm_up));
    group.measurement_time(Duration::from_secs_f64(measure));
    group.throughput(Throughput::Elements(u64::from(replications) * imsim::runner::batch::BURST));
}

/// Benches one burst of moves of a world built on first use.
fn bench_world<M: Measurement>(
    group: &mut BenchmarkGroup<'_, M>,
    condition: Condition,
    replications: u32,
    warm: usize,
) {
    configure(group, replications);
    let mut batch: Option<Batch> = None;
    group.bench_function(BenchmarkId::new(condition.name(), replications), |b| {
        let batch = batch.get_or_insert_with(|| warm_batch(condition, replications, warm));
        b.iter(|| burst(batch, &mut Discard));
    });
}

fn per_condition<M: Measurement>(c: &mut Criterion<M>) {
    let threads = pool_threads();
    let mut group = c.benchmark_group(format!("step-{threads}t{}", clock_suffix()));
    for replications in SIZES {
        for condition in Condition::ALL {
            bench_world(&mut group, condition, replications, warm_moves(replications));
        }
    }
    group.finish();
}

fn curve<M: Measurement>(c: &mut Criterion<M>) {
    let threads = pool_threads();
    let mut group = c.benchmark_group(format!("scale-{threads}t{}", clock_suffix()));
    for replications in CURVE {
        bench_world(&mut group, Condition::Tp, replications, CURVE_WARM);
    }
    group.finish();
}

fn main() {
    main_with_clock(
        |c| {
            per_condition(c);
            curve(c);
        },
        |c| {
            per_condition(c);
            curve(c);
        },
    );
}
