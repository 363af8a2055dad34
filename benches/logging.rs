//! The cost of logging: the runner with one MCAP [`LogSink`] per world at
//! each level, against the same run into a sink that drops every record.
//!
//!     cargo bench --bench logging
//!
//! Names: `log/<condition>/<level>`, levels
//! - `none`: evaluation records only, dropped (no logging at all);
//! - `summary`, `trials`, `steps`: `LogSink` at that level (`steps` with the
//!   default `--log-every 1000`), into a directory under the system's temp
//!   dir, files created, written and finished inside the timed run;
//! - `trials-discard`: trial records collected but dropped (what collecting
//!   the records costs without MCAP).
//!
//! One iteration runs 128 replications × 1,000 training trials
//! (`IMSIM_BENCH_TRIALS`) in worlds of
//! 64 on 2 worker threads (what `imsim run --threads 2` does); the
//! throughput is the training moves of the run. The overhead of a level is
//! its time over `none`'s. `IMSIM_BENCH_CLOCK=cpu` measures CPU time
//! instead (group `log-cpu`; it leaves out time blocked on the disk).
// `unsafe` is an error in the benches but for the one libc call of
// `common::process_cpu_ns` (tests/architecture.rs checks it).
#![deny(unsafe_code)]

mod common;

use common::{Discard, clock_suffix, inits, main_with_clock, model, run_worlds};
use criterion::measurement::Measurement;
use criterion::{BenchmarkId, Criterion, Throughput};
use imsim::log::{LogIdentity, LogLevel, LogSink, recording};
use imsim::runner::batch::RecordSink;
use imsim::runner::{DEFAULT_GROUP_SIZE, GroupSink, Plan};
use imsim_systems::spawn::{ReplicationInit, Role};
use imsim_systems::{Condition, Params};
use std::path::Path;
use std::time::Duration;

/// Replications per iteration: two worlds of 64.
const REPLICATIONS: u32 = 128;

/// Training trials per replication (`IMSIM_BENCH_TRIALS` overrides it, e.g.
/// to see the fixed cost per log file amortised over a longer run).
fn trials() -> u64 {
    std::env::var("IMSIM_BENCH_TRIALS").ok().and_then(|s| s.parse().ok()).unwrap_or(1000)
}

/// The sampling of `--log steps` (the command line's default).
const LOG_EVERY: u64 = 1000;

/// What a bench does with the records.
#[derive(Clone, Copy)]
enum Mode {
    /// Drop the records collected at `level`.
    Discard(LogLevel),
    /// Write them with a `LogSink` at `level`.
    Log(LogLevel),
}

/// Either sink, so one runner call serves every mode (the log sink boxed:
/// it is much larger than the discarding one).
enum Sink {
    Discard(Discard),
    Log(Box<LogSink>),
}

impl RecordSink for Sink {
    fn eval(&mut self, index: usize, record: &imsim_systems::records::EvalRecord) {
        match self {
            Sink::Discard(s) => s.eval(index, record),
            Sink::Log(s) => s.eval(index, record),
        }
    }

    fn trial(&mut self, index: usize, record: &imsim_systems::records::TrialRecord) {
        match self {
            Sink::Discard(s) => s.trial(index, record),
            Sink::Log(s) => s.trial(index, record),
        }
    }

    fn movement(&mut self, index: usize, record: &imsim_systems::records::MoveRecord) {
        match self {
            Sink::Discard(s) => s.movement(index, record),
            Sink::Log(s) => s.movement(index, record),
        }
    }
}

impl GroupSink for Sink {
    fn save(&mut self, e: &mut imsim_systems::snapshot::Encoder) -> imsim::error::Result<()> {
        match self {
            Sink::Discard(s) => s.save(e),
            Sink::Log(s) => GroupSink::save(s.as_mut(), e),
        }
    }

    fn close(&mut self, interrupted: Option<&str>) -> imsim::error::Result<()> {
        match self {
            Sink::Discard(s) => s.close(interrupted),
            Sink::Log(s) => GroupSink::close(s.as_mut(), interrupted),
        }
    }
}

fn identities(inits: &[ReplicationInit]) -> Vec<LogIdentity> {
    inits
        .iter()
        .map(|i| {
            let Role::Condition(condition, predictor_lr) = i.role else { unreachable!("bench inits") };
            LogIdentity { condition, predictor_lr, replication: i.id, seed: i.seed }
        })
        .collect()
}

/// One run in `mode`, logs under `dir`; returns the training moves done.
fn run_mode(inits: &[ReplicationInit], ids: &[LogIdentity], params: &Params, dir: &Path, mode: Mode) -> u64 {
    let level = match mode {
        Mode::Discard(l) | Mode::Log(l) => l,
    };
    let plan = Plan { group_size: DEFAULT_GROUP_SIZE, threads: 2, recording: recording(level, LOG_EVERY) };
    let make_sink = |r: std::ops::Range<usize>| match mode {
        Mode::Discard(_) => Sink::Discard(Discard),
        Mode::Log(level) => Sink::Log(Box::new(
            LogSink::create(dir, params, level, LOG_EVERY, ids[r].to_vec())
                .expect("the bench can write logs"),
        )),
    };
    let (outcomes, _) = run_worlds(&model(), inits, plan, make_sink);
    outcomes.iter().map(|o| o.moves).sum()
}

fn logging<M: Measurement>(c: &mut Criterion<M>) {
    let params = Params::default();
    let dir = std::env::temp_dir().join(format!("imsim-bench-logging-{}", std::process::id()));
    let mut group = c.benchmark_group(format!("log{}", clock_suffix()));
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(5));
    let modes = [
        ("none", Mode::Discard(LogLevel::Summary)),
        ("summary", Mode::Log(LogLevel::Summary)),
        ("trials-discard", Mode::Discard(LogLevel::Trials)),
        ("trials", Mode::Log(LogLevel::Trials)),
        ("steps", Mode::Log(LogLevel::Steps)),
    ];
    for condition in [Condition::Tp, Condition::Sap] {
        let inits = inits(condition, REPLICATIONS, trials());
        let ids = identities(&inits);
        let moves = run_mode(&inits, &ids, &params, &dir, modes[0].1);
        group.throughput(Throughput::Elements(moves));
        for (name, mode) in modes {
            group.bench_function(BenchmarkId::new(condition.name(), name), |b| {
                b.iter(|| run_mode(&inits, &ids, &params, &dir, mode));
            });
        }
    }
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

fn main() {
    main_with_clock(logging, logging);
}
