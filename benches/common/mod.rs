//! Helpers shared by the benches: seeded inits, warm worlds, a sink that
//! drops every record, and the thread count of the in-world pool.

#![allow(dead_code)]

use imsim::runner::batch::{Batch, RecordSink};
use imsim_systems::components::Model;
use imsim_systems::records::{EvalRecord, TrialRecord};
use imsim_systems::spawn::ReplicationInit;
use imsim_systems::{Condition, Params};

/// η_p of every bench (the paper's middle value, the default).
pub const LR: f64 = 0.05;

/// Master seed of every bench.
pub const SEED: u64 = 7;

/// `replications` inits of `condition`, seeded as `imsim run --seed 7` seeds them.
pub fn inits(condition: Condition, replications: u32, trials: u64) -> Vec<ReplicationInit> {
    let lr = condition.predictor_lr(LR);
    (0..replications).map(|k| imsim_systems::spawn::cell_init(condition, lr, k, trials, SEED)).collect()
}

/// The default model.
pub fn model() -> Model {
    Model::new(&Params::default())
}

/// The default model without evaluations after trial 0, which is cut to
/// one trial per task: the moves of a world are then training moves
/// only. (An evaluation is 8 tasks × 20 trials of up to 20 moves, all within
/// one move of the replication: at trial 0 of a world of 100,000 replications that is 320 M
/// moves, minutes of warm-up, and later evaluations would land in some
/// measured runs and not in others.)
pub fn training_model() -> Model {
    let mut params = Params::default();
    params.evaluation.every = 1 << 40;
    params.evaluation.trials = 1;
    Model::new(&params)
}

/// A world of `replications` of `condition` ([`training_model`], never
/// finishing) after `warm_moves` moves (bursts of one), so weights and trial lengths
/// are those of a run under way.
pub fn warm_batch(condition: Condition, replications: u32, warm_moves: usize) -> Batch {
    let mut batch =
        Batch::new(training_model(), &inits(condition, replications, u64::MAX), Default::default());
    let mut sink = Discard;
    for _ in 0..warm_moves {
        batch.advance(1);
        batch.drain(&mut sink);
    }
    batch
}

/// A burst of [`imsim::runner::batch::BURST`] moves of every replication and the
/// drain of its records (what `Batch::run` and the runner do).
#[inline]
pub fn burst(batch: &mut Batch, sink: &mut dyn RecordSink) {
    batch.advance(imsim::runner::batch::BURST);
    batch.drain(sink);
}

/// A record sink that drops everything (no logging).
#[derive(Clone, Copy, Debug, Default)]
pub struct Discard;

impl RecordSink for Discard {
    fn eval(&mut self, _: usize, _: &EvalRecord) {}
    fn trial(&mut self, _: usize, _: &TrialRecord) {}
}

impl imsim::runner::GroupSink for Discard {
    fn save(&mut self, _: &mut imsim_systems::snapshot::Encoder) -> imsim::error::Result<()> {
        Ok(())
    }

    fn close(&mut self, _: Option<&str>) -> imsim::error::Result<()> {
        Ok(())
    }
}

/// Runs `inits` through the runner without checkpoints, one `make_sink`
/// sink per world; returns the outcomes and the sinks (closed).
pub fn run_worlds<S: imsim::runner::GroupSink>(
    model: &imsim_systems::components::Model,
    inits: &[imsim_systems::spawn::ReplicationInit],
    plan: imsim::runner::Plan,
    make_sink: impl Fn(std::ops::Range<usize>) -> S + Sync,
) -> (Vec<imsim::runner::batch::Outcome>, Vec<S>) {
    let sink = |r: std::ops::Range<usize>, _: Option<&mut imsim_systems::snapshot::Decoder>| Ok(make_sink(r));
    match imsim::runner::run(model, inits, plan, None, sink, &imsim::console::progress::Feed::quiet(), None)
        .expect("the bench's run writes")
    {
        imsim::runner::Ran::Done(done) => (done.outcomes, done.sinks.into_iter().map(|(_, s)| s).collect()),
        imsim::runner::Ran::Interrupted(_) => unreachable!("a run without checkpoints is never interrupted"),
    }
}

/// Threads of the in-world pool (`ComputeTaskPool`): `IMSIM_BENCH_THREADS`
/// if set, else all cores. The pool is process-wide and set once, so 1 vs 2
/// threads inside a world need two processes.
pub fn pool_threads() -> usize {
    let wanted = std::env::var("IMSIM_BENCH_THREADS").ok().and_then(|s| s.parse().ok());
    imsim::runner::threads::init(wanted)
}

/// Whether the benches measure process CPU time instead of wall time
/// (`IMSIM_BENCH_CLOCK=cpu`): on a machine shared with other work, CPU time
/// is the cost per core, wall time is not.
pub fn cpu_clock() -> bool {
    std::env::var("IMSIM_BENCH_CLOCK").is_ok_and(|v| v == "cpu")
}

/// The suffix of a group name under the chosen clock (`""` or `"-cpu"`).
pub fn clock_suffix() -> &'static str {
    if cpu_clock() { "-cpu" } else { "" }
}

/// CPU time used by this process so far (every thread), in nanoseconds:
/// Linux `CLOCK_PROCESS_CPUTIME_ID`.
#[allow(unsafe_code)]
fn process_cpu_ns() -> u64 {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `t` is a valid, writable timespec for the duration of the call.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_PROCESS_CPUTIME_ID) failed");
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

/// A criterion measurement of the process's CPU time (all threads), in ns.
pub struct CpuTime;

/// Formats CPU nanoseconds like criterion's wall time (ns … s, elements/s).
pub struct CpuFormatter;

impl criterion::measurement::ValueFormatter for CpuFormatter {
    fn scale_values(&self, typical: f64, values: &mut [f64]) -> &'static str {
        let (factor, unit) = if typical < 1e3 {
            (1.0, "ns")
        } else if typical < 1e6 {
            (1e-3, "µs")
        } else if typical < 1e9 {
            (1e-6, "ms")
        } else {
            (1e-9, "s")
        };
        values.iter_mut().for_each(|v| *v *= factor);
        unit
    }

    fn scale_throughputs(
        &self,
        typical: f64,
        throughput: &criterion::Throughput,
        values: &mut [f64],
    ) -> &'static str {
        let per_iteration = match *throughput {
            criterion::Throughput::Elements(n)
            | criterion::Throughput::Bytes(n)
            | criterion::Throughput::BytesDecimal(n)
            | criterion::Throughput::Bits(n) => n as f64,
        };
        let rate = per_iteration * 1e9 / typical;
        let (factor, unit) = if rate < 1e3 {
            (1.0, "elem/cpu-s")
        } else if rate < 1e6 {
            (1e-3, "Kelem/cpu-s")
        } else {
            (1e-6, "Melem/cpu-s")
        };
        values.iter_mut().for_each(|v| *v = per_iteration * 1e9 / *v * factor);
        unit
    }

    fn scale_for_machines(&self, _: &mut [f64]) -> &'static str {
        "ns"
    }
}

impl criterion::measurement::Measurement for CpuTime {
    type Intermediate = u64;
    type Value = u64;

    fn start(&self) -> u64 {
        process_cpu_ns()
    }

    fn end(&self, start: u64) -> u64 {
        process_cpu_ns().saturating_sub(start)
    }

    fn add(&self, a: &u64, b: &u64) -> u64 {
        a + b
    }

    fn zero(&self) -> u64 {
        0
    }

    fn to_f64(&self, v: &u64) -> f64 {
        *v as f64
    }

    fn formatter(&self) -> &dyn criterion::measurement::ValueFormatter {
        &CpuFormatter
    }
}

/// Runs `bench` under the clock `IMSIM_BENCH_CLOCK` chooses, with criterion's
/// command-line options, then prints criterion's summary (a bench's `main`).
pub fn main_with_clock(
    wall: impl FnOnce(&mut criterion::Criterion),
    cpu: impl FnOnce(&mut criterion::Criterion<CpuTime>),
) {
    imsim::runner::isa::choose_from_env().expect("IMSIM_ISA names an instruction set this CPU has");
    if cpu_clock() {
        let mut c = criterion::Criterion::default().with_measurement(CpuTime).configure_from_args();
        cpu(&mut c);
        c.final_summary();
    } else {
        let mut c = criterion::Criterion::default().configure_from_args();
        wall(&mut c);
        c.final_summary();
    }
}
