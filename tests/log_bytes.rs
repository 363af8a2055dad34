//! Log bytes (issue 23, item 8): a log's bytes depend only on its
//! replication (seed, parameters, log settings), never on how the run was
//! made. Runs of 30,000 trials, longer than a checkpoint interval (the
//! default 10,000 and 1,000), with groups of 1, 2, 5 and 64, 1 and 2
//! threads, in shards (and merged), stopped by the `--halt-after` SIGINT
//! and by a real `kill -9`, then resumed: every log is the reference's,
//! byte for byte. `run --log trials` makes logs of a dozen chunks (the
//! resume copies ended chunks and replays the open one); an experiment's
//! logs (level summary) are one chunk each.

use crate::common::{files_under, imsim, scratch, stderr};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const TRIALS: &str = "30000";

fn ok(args: &[&str]) {
    expect(args, Some(0));
}

fn halted(args: &[&str]) {
    expect(args, Some(130));
}

fn expect(args: &[&str], code: Option<i32>) {
    let out = imsim(args);
    assert_eq!(out.status.code(), code, "{args:?}: {}", stderr(&out));
}

/// Every log under `dir/logs` by path relative to `dir`, with its bytes.
fn logs(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    files_under(&dir.join("logs"))
        .into_iter()
        .map(|p| (p.strip_prefix(dir).unwrap().to_path_buf(), std::fs::read(&p).unwrap()))
        .collect()
}

/// `cmp` of every log of `got` with the same log of `reference`.
fn assert_same_bytes(reference: &[(PathBuf, Vec<u8>)], got: &Path, how: &str) {
    let got = logs(got);
    let names = |l: &[(PathBuf, Vec<u8>)]| l.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>();
    assert_eq!(names(&got), names(reference), "{how}: the same logs");
    for ((path, bytes), (_, want)) in got.iter().zip(reference) {
        let first = bytes.iter().zip(want).position(|(a, b)| a != b);
        assert!(
            bytes == want,
            "{how}: {} differs from the reference ({} bytes, reference {}; first difference at byte {first:?})",
            path.display(),
            bytes.len(),
            want.len()
        );
    }
}

/// The chunk indexes of a finished log.
fn chunks(bytes: &[u8]) -> Vec<mcap::records::ChunkIndex> {
    mcap::Summary::read(bytes).unwrap().unwrap().chunk_indexes
}

/// The most training moves of any replication of `dir` (a group of all of
/// them makes as many moves).
fn most_moves(dir: &Path) -> u64 {
    let csv = std::fs::read_to_string(dir.join("replications.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "moves").unwrap();
    csv.lines().skip(1).map(|l| l.split(',').nth(col).unwrap().parse::<u64>().unwrap()).max().unwrap()
}

/// `imsim run` of 6 `sp` replications at `--log trials`, into `out`.
fn run_args<'a>(out: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["run", "--condition", "sp", "--replications", "6", "--trials", TRIALS];
    args.extend(["--log", "trials", "--force", "--out", out.to_str().unwrap()]);
    args.extend(extra);
    args
}

#[test]
fn issue_23_log_bytes_do_not_depend_on_groups_threads_shards_or_checkpoints() {
    let dir = scratch("issue-23-log-bytes-run");
    let reference = dir.join("reference");
    ok(&run_args(&reference, &["--threads", "1", "--checkpoint-every", "0"]));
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
        ok(&run_args(&out, extra));
        assert_same_bytes(&expected, &out, name);
    }
    // Each shard's logs are the whole run's.
    let sharded = dir.join("sharded");
    for k in ["1/2", "2/2"] {
        let out = sharded.join(k.replace('/', "-of-"));
        ok(&run_args(&out, &["--shard", k, "--group-size", "2", "--checkpoint-every", "1000"]));
        let mine: Vec<_> = logs(&out).into_iter().map(|(p, _)| p).collect();
        assert_eq!(mine.len(), 3, "{k}");
        let part: Vec<_> = expected.iter().filter(|(p, _)| mine.contains(p)).cloned().collect();
        assert_same_bytes(&part, &out, k);
    }
    // Stopped twice mid-run (the open chunk of every log holds messages,
    // earlier chunks have ended), resumed at another thread count.
    let moves = most_moves(&reference);
    let out = dir.join("halted");
    let every = ["--group-size", "2", "--checkpoint-every", "1000"];
    let first = (moves * 2 / 5).to_string();
    halted(&run_args(&out, &[&every[..], &["--threads", "2", "--halt-after", &first]].concat()));
    let o = out.to_str().unwrap();
    halted(&["resume", o, "--threads", "1", "--halt-after", &(moves / 5).to_string()]);
    ok(&["resume", o, "--threads", "2"]);
    assert_same_bytes(&expected, &out, "halted twice and resumed");
}

#[test]
fn issue_23_log_bytes_survive_kill_9_and_resume() {
    let dir = scratch("issue-23-log-bytes-kill");
    let reference = dir.join("reference");
    ok(&run_args(&reference, &["--threads", "2"]));
    let expected = logs(&reference);
    // Killed once the first replication's log has ended three chunks (so its
    // group's checkpoints count ended chunks and keep an open one), while
    // later groups still have their whole run to go.
    let first = &expected[0];
    let third = &chunks(&first.1)[2];
    let size = third.chunk_start_offset + third.chunk_length;
    let out = dir.join("killed");
    let extra = ["--group-size", "1", "--threads", "1", "--checkpoint-every", "1000"];
    let child = Command::new(env!("CARGO_BIN_EXE_imsim"))
        .args(run_args(&out, &extra))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn imsim");
    let (log, checkpoint) = (out.join(&first.0), out.join("checkpoint/group-00000.ckpt"));
    let start = Instant::now();
    while !(checkpoint.exists() && std::fs::metadata(&log).is_ok_and(|m| m.len() >= size)) {
        assert!(start.elapsed() < Duration::from_secs(120), "the run never got that far");
        std::thread::sleep(Duration::from_millis(1));
    }
    let kill = format!("kill -KILL {}", child.id());
    assert!(Command::new("sh").args(["-c", &kill]).status().unwrap().success());
    let ended = child.wait_with_output().unwrap();
    assert_eq!(ended.status.code(), None, "killed mid-run: {}", stderr(&ended));
    ok(&["resume", out.to_str().unwrap(), "--threads", "2"]);
    assert_same_bytes(&expected, &out, "killed and resumed");
}

/// 2 cells × 3 replications of 30,000 trials, logs at level summary.
const EXPERIMENT: &str = "seed = 11\ntrials = 30000\nreplications = 3\n\
    [[cells]]\ncondition = \"sp\"\npredictor_lrs = [0.05, 0.02]\n";

#[test]
fn issue_23_experiment_log_bytes_do_not_depend_on_groups_shards_or_interruptions() {
    let dir = scratch("issue-23-log-bytes-experiment");
    let file = dir.join("e.toml");
    std::fs::write(&file, EXPERIMENT).unwrap();
    let experiment = |out: &Path, extra: &[&str], code: i32| {
        let mut args = vec!["experiment", file.to_str().unwrap(), "--force", "--out", out.to_str().unwrap()];
        args.extend(extra);
        expect(&args, Some(code));
    };
    let reference = dir.join("reference");
    experiment(&reference, &["--threads", "1"], 0);
    let expected = logs(&reference);
    assert_eq!(expected.len(), 6);
    for (name, extra) in [
        ("g1-t2-every-1000", &["--group-size", "1", "--threads", "2", "--checkpoint-every", "1000"][..]),
        ("g5-t1-every-default", &["--group-size", "5", "--threads", "1"]),
    ] {
        let out = dir.join(name);
        experiment(&out, extra, 0);
        assert_same_bytes(&expected, &out, name);
    }
    // Two shards (groups of 2, a checkpoint every 1,000 trials), merged.
    let parts: Vec<PathBuf> = ["1/2", "2/2"]
        .iter()
        .map(|k| {
            let out = dir.join(format!("shard-{}", k.replace('/', "-of-")));
            let extra = ["--shard", k, "--group-size", "2", "--threads", "2", "--checkpoint-every", "1000"];
            experiment(&out, &extra, 0);
            out
        })
        .collect();
    let merged = dir.join("merged");
    ok(&["merge", parts[0].to_str().unwrap(), parts[1].to_str().unwrap(), "--out", merged.to_str().unwrap()]);
    assert_same_bytes(&expected, &merged, "two shards merged");
    // Stopped mid-run, resumed.
    let out = dir.join("halted");
    let halt = (most_moves(&reference) / 2).to_string();
    let extra = ["--group-size", "2", "--threads", "2", "--checkpoint-every", "1000", "--halt-after", &halt];
    experiment(&out, &extra, 130);
    ok(&["resume", out.to_str().unwrap(), "--threads", "1"]);
    assert_same_bytes(&expected, &out, "halted and resumed");
}
