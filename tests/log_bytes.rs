//! Log bytes (issue 23, item 8): a log's bytes depend only on its
//! replication (seed, parameters, log settings), never on how the run was
//! made. Runs of 30,000 trials, longer than a checkpoint interval (the
//! default 10,000 and 1,000), with groups of 1, 2, 5 and 64, 1 and 2
//! threads, in shards (and merged), stopped by the `--halt-after` SIGINT
//! and by a real `kill -9`, then resumed: every log is the reference's,
//! byte for byte. `run --log trials` makes logs of a dozen chunks (the
//! resume copies ended chunks and replays the open one); an experiment's
//! logs (level summary) are one chunk each.

use crate::common::{
    Imsim, assert_same_bytes, column, every_file, experiment_file, imsim, merge, scratch, send_signal, stderr,
};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

const TRIALS: &str = "30000";

/// Every log under `dir/logs`, by path relative to it, with its bytes.
fn logs(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    every_file(&dir.join("logs"))
}

/// Asserts that the logs of `got` are `reference`, byte for byte.
fn assert_same_logs(reference: &[(PathBuf, Vec<u8>)], got: &Path, how: &str) {
    assert_same_bytes(reference, &logs(got), how);
}

/// The chunk indexes of a finished log.
fn chunks(bytes: &[u8]) -> Vec<mcap::records::ChunkIndex> {
    mcap::Summary::read(bytes).unwrap().unwrap().chunk_indexes
}

/// The most training moves of any replication of `dir` (a group of all of
/// them makes as many moves).
fn most_moves(dir: &Path) -> u64 {
    let csv = std::fs::read_to_string(dir.join("replications.csv")).unwrap();
    column(&csv, "moves").iter().map(|v| v.parse::<u64>().unwrap()).max().unwrap()
}

/// `imsim run` of 6 `sp` replications at `--log trials`, into `out`.
fn run_into(out: &Path, extra: &[&str]) -> Imsim {
    imsim(["run", "--condition", "sp", "--replications", "6", "--trials", TRIALS])
        .args(["--log", "trials", "--force", "--out", out.to_str().unwrap()])
        .args(extra)
}

#[test]
fn issue_23_log_bytes_do_not_depend_on_groups_threads_shards_or_checkpoints() {
    let dir = scratch("issue-23-log-bytes-run");
    let reference = dir.join("reference");
    run_into(&reference, &["--threads", "1", "--checkpoint-every", "0"]).ok();
    let expected = logs(&reference);
    assert_eq!(expected.len(), 6);
    for (path, bytes) in &expected {
        assert!(chunks(bytes).len() >= 4, "{}: a log of several chunks", path.display());
    }
    for (name, extra) in [
        ("g1-t2-every-1000", &["--group-size", "1", "--threads", "2", "--checkpoint-every", "1000"][..]),
        ("g2-t1-every-default", &["--group-size", "2", "--threads", "1"]),
        ("g5-t2-every-1000", &["--group-size", "5", "--threads", "2", "--checkpoint-every", "1000"]),
        ("g64-t2-every-default", &["--threads", "2"]),
    ] {
        let out = dir.join(name);
        run_into(&out, extra).ok();
        assert_same_logs(&expected, &out, name);
    }
    // Each shard's logs are the whole run's.
    let sharded = dir.join("sharded");
    for k in ["1/2", "2/2"] {
        let out = sharded.join(k.replace('/', "-of-"));
        run_into(&out, &["--shard", k, "--group-size", "2", "--checkpoint-every", "1000"]).ok();
        let mine: Vec<_> = logs(&out).into_iter().map(|(p, _)| p).collect();
        assert_eq!(mine.len(), 3, "{k}");
        let part: Vec<_> = expected.iter().filter(|(p, _)| mine.contains(p)).cloned().collect();
        assert_same_logs(&part, &out, k);
    }
    // Stopped twice mid-run (the open chunk of every log holds messages,
    // earlier chunks have ended), resumed at another thread count.
    let moves = most_moves(&reference);
    let out = dir.join("halted");
    let every = ["--group-size", "2", "--checkpoint-every", "1000"];
    let first = (moves * 2 / 5).to_string();
    run_into(&out, &every).args(["--threads", "2", "--halt-after", &first]).interrupted(130);
    let o = out.to_str().unwrap();
    imsim(["resume", o, "--threads", "1", "--halt-after", &(moves / 5).to_string()]).interrupted(130);
    imsim(["resume", o, "--threads", "2"]).ok();
    assert_same_logs(&expected, &out, "halted twice and resumed");
}

#[test]
fn issue_23_log_bytes_survive_kill_9_and_resume() {
    let dir = scratch("issue-23-log-bytes-kill");
    let reference = dir.join("reference");
    run_into(&reference, &["--threads", "2"]).ok();
    let expected = logs(&reference);
    // Killed once the first replication's log has ended three chunks (so its
    // group's checkpoints count ended chunks and keep an open one), while
    // later groups still have their whole run to go.
    let first = &expected[0];
    let third = &chunks(&first.1)[2];
    let size = third.chunk_start_offset + third.chunk_length;
    let out = dir.join("killed");
    let extra = ["--group-size", "1", "--threads", "1", "--checkpoint-every", "1000"];
    let child = run_into(&out, &extra).spawn(Stdio::null());
    let (log, checkpoint) = (out.join("logs").join(&first.0), out.join("checkpoint/group-00000.ckpt"));
    let start = Instant::now();
    while !(checkpoint.exists() && std::fs::metadata(&log).is_ok_and(|m| m.len() >= size)) {
        assert!(start.elapsed() < Duration::from_secs(120), "the run never got that far");
        std::thread::sleep(Duration::from_millis(1));
    }
    send_signal(child.id(), "KILL");
    let ended = child.wait_with_output().unwrap();
    assert_eq!(ended.status.code(), None, "killed mid-run: {}", stderr(&ended));
    imsim(["resume", out.to_str().unwrap(), "--threads", "2"]).ok();
    assert_same_logs(&expected, &out, "killed and resumed");
}

/// 2 cells × 3 replications of 30,000 trials, logs at level summary.
const EXPERIMENT: &str = "seed = 11\ntrials = 30000\nreplications = 3\n\
    [[cells]]\ncondition = \"sp\"\npredictor_lrs = [0.05, 0.02]\n";

#[test]
fn issue_23_experiment_log_bytes_do_not_depend_on_groups_shards_or_interruptions() {
    let dir = scratch("issue-23-log-bytes-experiment");
    let file = experiment_file(&dir, "e.toml", EXPERIMENT);
    let experiment = |out: &Path, extra: &[&str]| {
        imsim(["experiment", file.to_str().unwrap(), "--force", "--out", out.to_str().unwrap()]).args(extra)
    };
    let reference = dir.join("reference");
    experiment(&reference, &["--threads", "1"]).ok();
    let expected = logs(&reference);
    assert_eq!(expected.len(), 6);
    for (name, extra) in [
        ("g1-t2-every-1000", &["--group-size", "1", "--threads", "2", "--checkpoint-every", "1000"][..]),
        ("g5-t1-every-default", &["--group-size", "5", "--threads", "1"]),
    ] {
        let out = dir.join(name);
        experiment(&out, extra).ok();
        assert_same_logs(&expected, &out, name);
    }
    // Two shards (groups of 2, a checkpoint every 1,000 trials), merged.
    let parts: Vec<PathBuf> = ["1/2", "2/2"]
        .iter()
        .map(|k| {
            let out = dir.join(format!("shard-{}", k.replace('/', "-of-")));
            let extra = ["--shard", k, "--group-size", "2", "--threads", "2", "--checkpoint-every", "1000"];
            experiment(&out, &extra).ok();
            out
        })
        .collect();
    let merged = dir.join("merged");
    merge(&parts, &merged).ok();
    assert_same_logs(&expected, &merged, "two shards merged");
    // Stopped mid-run, resumed.
    let out = dir.join("halted");
    let halt = (most_moves(&reference) / 2).to_string();
    let extra = ["--group-size", "2", "--threads", "2", "--checkpoint-every", "1000", "--halt-after", &halt];
    experiment(&out, &extra).interrupted(130);
    imsim(["resume", out.to_str().unwrap(), "--threads", "1"]).ok();
    assert_same_logs(&expected, &out, "halted and resumed");
}
