//! Helpers shared by the integration tests, one kit: the command under
//! test and its verbs (`command`), a test's files (`files`), small jobs
//! to stop, damage or overwrite (`jobs`), and here
//! small batches run in-process, scratch directories and a layout's panels.

mod command;
mod files;
mod jobs;

pub use command::{Imsim, assert_interrupted, assert_refused, imsim, merge, send_signal, stderr};
pub use files::{
    assert_same_bytes, assert_same_files, column, every_file, experiment_file, files_under, log_digests,
    results, rewrite_log,
};
pub use jobs::{
    ONE_CELL, SMALL_RUN, TWO_VARIANTS, halves, listing, paired_experiment, quick_run, small_run, snapshot,
};

use imsim::runner::batch::{Batch, History, Outcome, Recording};
use imsim_systems::components::Model;
use imsim_systems::model::random::replication_seed;
use imsim_systems::spawn::{ReplicationInit, Role};
use imsim_systems::{Condition, Params};
use std::path::PathBuf;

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

/// The code of a source file: no line comments, no doc comments, nothing
/// from the first `#[cfg(test)]` on.
pub fn code_of(text: &str) -> String {
    let text = text.split("#[cfg(test)]").next().unwrap_or_default();
    let mut code = String::new();
    for line in text.lines() {
        if line.trim_start().starts_with("//") {
            continue;
        }
        // A trailing comment (not `://` inside a string such as a URL).
        let line = match line.find(" // ") {
            Some(i) if !line[..i].contains('"') => &line[..i],
            _ => line,
        };
        code.push_str(line);
        code.push('\n');
    }
    code
}
