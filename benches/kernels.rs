//! The cost of each kernel an arm move runs, one call at a time, outside the
//! ECS: the pieces the compute bound of `docs/performance.md` adds up.
//!
//!     cargo bench --bench kernels
//!
//! Names: `kernel/<what>`. Inputs go through `black_box`, so each figure is
//! the latency-bound cost of one call on warm caches (L1-resident data).
// `unsafe` is an error in the benches but for the one libc call of
// `common::process_cpu_ns` (tests/architecture.rs checks it).
#![deny(unsafe_code)]

use criterion::{Criterion, criterion_group, criterion_main};
use imsim_systems::Params;
use imsim_systems::components::Model;
use imsim_systems::model::expert::{Action, Expert, logistic};
use imsim_systems::model::lanes::{axpy, dot};
use imsim_systems::model::random::{replication_seed, streams};
use imsim_systems::model::rbf::NF;
use std::hint::black_box;
use std::time::Duration;

/// A deterministic, non-trivial vector (weights within ±0.3).
fn vector<const N: usize>(salt: f64) -> [f64; N] {
    core::array::from_fn(|i| (((i as f64 + salt) * 0.37) % 1.0 - 0.5) * 0.6)
}

fn kernels(c: &mut Criterion) {
    let model = Model::new(&Params::default());
    let mut group = c.benchmark_group("kernel");
    group.sample_size(20);
    group.warm_up_time(Duration::from_millis(300));
    group.measurement_time(Duration::from_secs(1));

    // libm's exp (scalar) behind one addition and one division; `libm` is
    // not a dependency of this package, so its calls are timed through the
    // model's own functions (forward kinematics: 2 sin + 2 cos).
    group.bench_function("logistic", |b| b.iter(|| logistic(black_box(0.3))));

    // Fixed-order vector arithmetic.
    let a100: [f64; NF] = vector(0.0);
    let b100: [f64; NF] = vector(1.0);
    let a200: [f64; 2 * NF] = vector(2.0);
    let b200: [f64; 2 * NF] = vector(3.0);
    group.bench_function("dot-100", |b| b.iter(|| dot(black_box(&a100), black_box(&b100))));
    group.bench_function("dot-200", |b| b.iter(|| dot(black_box(&a200), black_box(&b200))));
    let mut y100 = a100;
    group.bench_function("axpy-100", |b| {
        b.iter(|| {
            axpy(black_box(&mut y100), black_box(1e-9), black_box(&b100));
        })
    });
    let mut y200 = a200;
    group.bench_function("axpy-200", |b| {
        b.iter(|| {
            axpy(black_box(&mut y200), black_box(1e-9), black_box(&b200));
        })
    });

    // The model's pieces.
    let mut phi = [0.0; NF];
    group.bench_function("rbf-features", |b| {
        b.iter(|| {
            model.state_rbf.features_into(black_box(73.0), black_box(101.0), &mut phi);
            black_box(&phi);
        })
    });
    group.bench_function("forward-kinematics", |b| {
        b.iter(|| model.geometry.forward(black_box([73.0, 101.0])))
    });
    let mut expert = Expert { critic: vector(4.0), actor: [vector(5.0), vector(6.0)], bias: [0.1, -0.1] };
    group.bench_function("actor-output", |b| b.iter(|| expert.output(black_box(&a100))));
    let (mut rng, _) = streams(replication_seed(7, "tp", 0.05, 0));
    group.bench_function("explore", |b| b.iter(|| model.explore(&expert, black_box(&a100), &mut rng)));
    let action = Action { out: [0.5, 0.5], noisy: [0.55, 0.45] };
    group.bench_function("expert-learn", |b| {
        b.iter(|| expert.learn(black_box(&a100), black_box(1e-9), &action, &model.rates))
    });
    group.bench_function("critic-value", |b| b.iter(|| expert.value(black_box(&b100))));
    group.finish();
}

criterion_group!(benches, kernels);
criterion_main!(benches);
