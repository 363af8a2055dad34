//! Arm-moves per second of one schedule run (one move of every replication),
//! per condition and batch size, on a warm world.
//!
//!     cargo bench --bench step
//!
//! Names follow `step/<condition>/<replications>`; criterion reports the
//! throughput in elements (= arm moves) per second.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use imsim::batch::Batch;
use imsim_systems::components::Model;
use imsim_systems::model::random::replication_seed;
use imsim_systems::spawn::{ReplicationInit, Role};
use imsim_systems::{Condition, Params};

/// Moves each world makes before it is measured, so weights and trial
/// lengths are those of a run under way.
const WARM_STEPS: usize = 3000;

fn warm_batch(condition: Condition, replications: u32) -> Batch {
    let inits: Vec<ReplicationInit> = (0..replications)
        .map(|k| ReplicationInit {
            id: k,
            seed: replication_seed(7, condition.name(), 0.05, k),
            role: Role::Condition(condition, 0.05),
            trials: u64::MAX,
            stop_at_criterion: false,
        })
        .collect();
    let mut batch = Batch::new(Model::new(&Params::default()), &inits, Default::default());
    let mut sink = imsim::batch::History::new(batch.len());
    for _ in 0..WARM_STEPS {
        batch.step();
        batch.drain(&mut sink);
    }
    batch
}

fn step(c: &mut Criterion) {
    let threads = imsim::threads::init(None);
    let mut group = c.benchmark_group(format!("step-{threads}t"));
    group.sample_size(20);
    for condition in Condition::ALL {
        for replications in [1u32, 64, 1024] {
            let mut batch = warm_batch(condition, replications);
            let mut sink = imsim::batch::History::new(batch.len());
            group.throughput(Throughput::Elements(u64::from(replications)));
            group.bench_function(BenchmarkId::new(condition.name(), replications), |b| {
                b.iter(|| {
                    batch.step();
                    batch.drain(&mut sink);
                    if sink.evals.iter().any(|e| e.len() > 64) {
                        sink = imsim::batch::History::new(batch.len());
                    }
                });
            });
        }
    }
    group.finish();
}

criterion_group!(benches, step);
criterion_main!(benches);
