//! Helpers shared by the integration tests.

use imsim::runner::batch::{Batch, History, Outcome, Recording};
use imsim_systems::components::Model;
use imsim_systems::model::random::replication_seed;
use imsim_systems::spawn::{ReplicationInit, Role};
use imsim_systems::{Condition, Params};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The init of replication `k` of cell (`condition`, `lr`) under master seed 1,
/// named `id` (the index its row and log carry; it does not enter the seed).
pub fn init(id: u32, condition: Condition, lr: f64, k: u32, trials: u64) -> ReplicationInit {
    ReplicationInit {
        id,
        seed: replication_seed(1, condition.name(), lr, k),
        role: Role::Condition(condition, lr),
        trials,
        stop_at_criterion: false,
    }
}

/// Every condition, one after the other, `per` replications each.
pub fn mixed(per: u32, trials: u64) -> Vec<ReplicationInit> {
    let mut inits = Vec::new();
    for c in Condition::ALL {
        for k in 0..per {
            inits.push(init(inits.len() as u32, c, 0.05, k, trials));
        }
    }
    inits
}

/// Runs the inits in one batch; returns every outcome and the drained records.
pub fn run(
    params: &Params,
    inits: &[ReplicationInit],
    record_trials: bool,
) -> (Vec<Outcome>, History, Batch) {
    let recording = Recording { trials: record_trials, moves_every: if record_trials { 97 } else { 0 } };
    let mut batch = Batch::new(Model::new(params), inits, recording);
    let mut history = History::new(batch.len());
    batch.run(&mut history, &mut |_| {});
    let outcomes = (0..batch.len()).map(|i| batch.outcome(i)).collect();
    (outcomes, history, batch)
}

/// Default parameters with evaluations every `every` trials.
pub fn params_every(every: u64) -> Params {
    let mut p = Params::default();
    p.evaluation.every = every;
    p
}

/// A fresh, empty directory under the target directory.
pub fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch dir");
    dir
}

/// A command that runs the `imsim` binary; through the runner prefix in
/// `IMSIM_TEST_RUNNER` when set (e.g. `qemu-aarch64 -L /usr/aarch64-linux-gnu`
/// for a cross-built binary, where binfmt_misc is not mounted).
pub fn imsim_command() -> Command {
    let bin = env!("CARGO_BIN_EXE_imsim");
    let runner = std::env::var("IMSIM_TEST_RUNNER").unwrap_or_default();
    let mut words = runner.split_whitespace();
    match words.next() {
        Some(program) => {
            let mut c = Command::new(program);
            c.args(words).arg(bin);
            c
        }
        None => Command::new(bin),
    }
}

/// Runs the `imsim` binary with `args`.
pub fn imsim(args: &[&str]) -> Output {
    imsim_command().args(args).output().expect("spawn imsim")
}

/// The binary's stderr, as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Every file under `dir` (recursively), sorted by path.
pub fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                files.push(p);
            }
        }
    }
    files.sort();
    files
}

/// Every file of a finished job but its lock (which holds the pid), by
/// path relative to `dir`, with its bytes, sorted by path.
pub fn job_files(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    files_under(dir)
        .into_iter()
        .filter(|p| p.file_name().is_some_and(|n| n != "imsim.lock"))
        .map(|p| (p.strip_prefix(dir).unwrap().to_path_buf(), std::fs::read(&p).unwrap()))
        .collect()
}

/// Asserts that the job in `got` holds the same files with the same bytes as
/// the one in `reference` (the lock aside), naming the first that differs
/// and how (`how`, e.g. "with --live").
pub fn assert_same_files(reference: &Path, got: &Path, how: &str) {
    let (want, got) = (job_files(reference), job_files(got));
    let names = |l: &[(PathBuf, Vec<u8>)]| l.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>();
    assert_eq!(names(&got), names(&want));
    for ((path, bytes), (_, reference)) in got.iter().zip(&want) {
        assert!(
            bytes == reference,
            "{} differs {how} ({} bytes, without {})",
            path.display(),
            bytes.len(),
            reference.len()
        );
    }
}

/// Every log under `dir/logs`, by path relative to `dir`, with its message
/// count and decoded digest, sorted by path.
pub fn log_digests(dir: &Path) -> Vec<(PathBuf, u64, u64)> {
    files_under(&dir.join("logs"))
        .iter()
        .map(|p| {
            let log = imsim::log::read_log(p).unwrap_or_else(|e| panic!("{e}"));
            (p.strip_prefix(dir).unwrap().to_path_buf(), log.messages, log.digest)
        })
        .collect()
}

/// What a finished run produced: its rows and every log's decoded digest.
pub fn results(dir: &Path) -> (String, Vec<(PathBuf, u64, u64)>) {
    (std::fs::read_to_string(dir.join("replications.csv")).unwrap(), log_digests(dir))
}

/// The panel ids a Foxglove layout's tree places, sorted (the leaves of its
/// `first`/`second` splits).
pub fn layout_panel_ids(layout: &serde_json::Value) -> Vec<String> {
    fn leaves(v: &serde_json::Value, out: &mut Vec<String>) {
        match v {
            serde_json::Value::String(s) => out.push(s.clone()),
            v => ["first", "second"].iter().for_each(|k| leaves(&v[k], out)),
        }
    }
    let mut ids = Vec::new();
    leaves(&layout["layout"], &mut ids);
    ids.sort();
    ids
}
