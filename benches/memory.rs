//! Memory per replication: the size of every component
//! (`std::mem::size_of`), their sum per condition, and the resident memory a
//! world of many replications really takes (VmRSS of this process before and
//! after building and stepping it).
//!
//!     cargo bench --bench memory
//!     IMSIM_BENCH_REPLICATIONS=100000 IMSIM_BENCH_CONDITIONS=sap-td cargo bench --bench memory
//!
//! Not a criterion bench: it prints one table. The world holds
//! `IMSIM_BENCH_REPLICATIONS` replications (default 100,000) of each
//! condition in `IMSIM_BENCH_CONDITIONS` (comma-separated, default all),
//! built one after the other, then run to its end: `IMSIM_BENCH_TRIALS`
//! trials each (default 20; training moves only, `common::training_model`);
//! run it under `/usr/bin/time -v` with one condition for the peak RSS of
//! that world (issue 35 compares 100,000 `sap-td` replications × 20 trials
//! with `aeba1c7`).
// `unsafe` is an error in the benches but for the one libc call of
// `common::process_cpu_ns` (tests/architecture.rs checks it).
#![deny(unsafe_code)]

mod common;

use common::{Discard, burst, inits, training_model};
use imsim::runner::batch::Batch;
use imsim_systems::Condition;
use imsim_systems::components::{
    Arm, Competence, Experts, Outbox, ReplicaId, SapPredictor, SapTdPredictor, Selector, SpPredictor,
    SpTdPredictor, Streams, TpPiPredictor, TpPredictor, TrialState, TrialTrace,
};
use std::mem::size_of;
use std::time::Instant;

/// bevy's per-component, per-entity overhead in table storage: the added and
/// changed ticks (two `u32`).
const TICKS: usize = 8;

/// The components every replication has, by name and size.
fn common_components() -> Vec<(&'static str, usize)> {
    vec![
        ("ReplicaId", size_of::<ReplicaId>()),
        ("Arm", size_of::<Arm>()),
        ("Experts", size_of::<Experts>()),
        ("Selector", size_of::<Selector>()),
        ("Streams", size_of::<Streams>()),
        ("TrialState", size_of::<TrialState>()),
        ("Competence", size_of::<Competence>()),
        ("Outbox (Vec header)", size_of::<Outbox>()),
    ]
}

/// The predictor component of `condition`, if it has one.
fn predictor(condition: Condition) -> Option<(&'static str, usize)> {
    match condition {
        Condition::Tp => Some(("TpPredictor", size_of::<TpPredictor>())),
        Condition::TpPi => Some(("TpPiPredictor", size_of::<TpPiPredictor>())),
        Condition::Sp => Some(("SpPredictor", size_of::<SpPredictor>())),
        Condition::SpTd => Some(("SpTdPredictor", size_of::<SpTdPredictor>())),
        Condition::Sap => Some(("SapPredictor", size_of::<SapPredictor>())),
        Condition::SapTd => Some(("SapTdPredictor", size_of::<SapTdPredictor>())),
        Condition::Random => None,
    }
}

/// This process's resident set size in bytes (Linux `/proc/self/status`).
fn rss() -> usize {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<usize>().ok())
        .map_or(0, |kb| kb * 1024)
}

fn main() {
    let replications: u32 =
        std::env::var("IMSIM_BENCH_REPLICATIONS").ok().and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let trials: u64 = std::env::var("IMSIM_BENCH_TRIALS").ok().and_then(|s| s.parse().ok()).unwrap_or(20);
    let wanted = std::env::var("IMSIM_BENCH_CONDITIONS").unwrap_or_default();
    let conditions: Vec<Condition> = Condition::ALL
        .into_iter()
        .filter(|c| wanted.is_empty() || wanted.split(',').any(|w| w == c.name()))
        .collect();
    common::pool_threads();

    println!("component sizes (bytes):");
    for (name, size) in common_components() {
        println!("  {name:<22} {size:>7}");
    }
    for condition in Condition::ALL {
        if let Some((name, size)) = predictor(condition) {
            println!("  {name:<22} {size:>7}");
        }
    }
    println!(
        "  {:<22} {:>7}  (sp, sap with predictor.target = \"trial\" only)",
        "TrialTrace",
        size_of::<TrialTrace>()
    );
    println!();
    println!(
        "{:<8} {:>12} {:>14} {:>16} {:>12} {:>10}",
        "cond", "components", "+bevy ticks", "RSS/rep built", "after run", "build s"
    );
    let base: usize = common_components().iter().map(|(_, s)| s).sum();
    for condition in conditions {
        let (n_comp, pred) = match predictor(condition) {
            Some((_, s)) => (9, s),
            None => (8, 0),
        };
        let bytes = base + pred;
        let before = rss();
        let start = Instant::now();
        let mut batch =
            Batch::new(training_model(), &inits(condition, replications, trials), Default::default());
        let built_s = start.elapsed().as_secs_f64();
        let built = rss().saturating_sub(before);
        while !batch.is_finished() {
            burst(&mut batch, &mut Discard);
        }
        let stepped = rss().saturating_sub(before);
        drop(batch);
        let per = |b: usize| b as f64 / f64::from(replications);
        println!(
            "{:<8} {:>12} {:>14} {:>16.0} {:>12.0} {:>10.2}",
            condition.name(),
            bytes,
            bytes + n_comp * TICKS,
            per(built),
            per(stepped),
            built_s
        );
    }
    println!(
        "({replications} replications per world, {trials} trials each; RSS deltas of this process, bytes per replication)"
    );
}
