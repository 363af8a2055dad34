//! Checkpoint and resume (docs/model.md §7): a run stopped at any move (a simulated
//! SIGINT at exact points, real SIGINT/SIGTERM, kill -9, a full disk) and
//! resumed gives the results and decoded logs of the run that was never
//! stopped, at any thread count.

use crate::common::{
    Imsim, assert_interrupted, assert_refused, column, experiment_file, imsim, log_digests, mixed,
    params_every, results, run, scratch, send_signal, stderr,
};
use imsim::log::read_log;
use imsim::runner::batch::{Batch, History};
use imsim_systems::components::Model;
use imsim_systems::snapshot::{Decoder, Encoder};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn a_restored_batch_goes_on_bit_identically_for_every_condition() {
    let params = params_every(100);
    let inits = mixed(2, 400);
    let (reference, _, _) = run(&params, &inits, false);
    // Stop at a few moves, including inside trials and after some
    // replications finished; each stop is restored into a new batch.
    for stop in [1usize, 37, 1500, 3999] {
        let mut batch = Batch::new(Model::new(&params), &inits, Default::default());
        let mut sink = History::new(batch.len());
        for _ in 0..stop {
            batch.advance(1);
            batch.drain(&mut sink);
        }
        let mut e = Encoder::default();
        batch.snapshot(&mut e);
        let bytes = e.into_bytes();
        let mut d = Decoder::new(&bytes);
        let mut resumed = Batch::restore(Model::new(&params), &inits, Default::default(), &mut d).unwrap();
        d.finish().unwrap();
        resumed.run(&mut sink, &mut |_| {});
        let outcomes: Vec<_> = (0..resumed.len()).map(|i| resumed.outcome(i)).collect();
        assert_eq!(outcomes, reference, "restored after {stop} moves");
    }
    // A snapshot of other replications is refused, not silently used.
    let batch = Batch::new(Model::new(&params), &inits, Default::default());
    let mut e = Encoder::default();
    batch.snapshot(&mut e);
    let bytes = e.into_bytes();
    let mut other = inits.clone();
    other.swap(0, 1);
    let err = Batch::restore(Model::new(&params), &other, Default::default(), &mut Decoder::new(&bytes));
    assert!(err.err().unwrap().0.contains("holds replication 0"));
}

/// A small run: two groups of sap-td (the largest state), logs at `trials`.
const RUN: [&str; 14] = [
    "run",
    "--condition",
    "sap-td",
    "--replications",
    "6",
    "--trials",
    "2500",
    "--group-size",
    "4",
    "--log",
    "trials",
    "--checkpoint-every",
    "400",
    "--force",
];

/// [`RUN`] into `out`, with `extra` arguments.
fn run_into(out: &Path, extra: &[&str]) -> Imsim {
    imsim(RUN).args(["--out", out.to_str().unwrap()]).args(extra)
}

/// [`RUN`] into `out` without its `--force`.
fn run_unforced(out: &Path) -> Imsim {
    imsim(&RUN[..RUN.len() - 1]).args(["--out", out.to_str().unwrap()])
}

#[test]
fn a_run_interrupted_anywhere_resumes_to_the_same_results_and_logs() {
    let dir = scratch("resume-run");
    let reference = dir.join("reference");
    run_into(&reference, &[]).ok();
    let expected = results(&reference);
    assert!(!reference.join("checkpoint").exists(), "a finished run leaves no checkpoint");

    // Stops at a move boundary inside the first trial, inside later trials
    // (between checkpoints) and twice in a row; resumed at 1 and 2 threads.
    for (i, stops) in [vec![1u64], vec![5003], vec![6000, 7777], vec![16_000]].into_iter().enumerate() {
        let out = dir.join(format!("stopped-{i}"));
        let halt = stops[0].to_string();
        run_into(&out, &["--halt-after", &halt, "--threads", "2"]).interrupted(130);
        // Every log is a complete MCAP file after the interruption.
        assert!(!log_digests(&out).is_empty());
        let dir_arg = out.to_str().unwrap();
        for (k, stop) in stops.iter().enumerate().skip(1) {
            let threads = if k % 2 == 0 { "2" } else { "1" };
            imsim(["resume", dir_arg, "--threads", threads, "--halt-after", &stop.to_string()])
                .interrupted(130);
        }
        let threads = if i % 2 == 0 { "1" } else { "2" };
        imsim(["resume", dir_arg, "--threads", threads]).ok();
        assert_eq!(results(&out), expected, "stopped at {stops:?}");
        assert!(!out.join("checkpoint").exists());
        imsim(["resume", dir_arg]).refused(2, "nothing to resume");
    }
}

#[test]
fn a_started_run_is_not_overwritten_by_accident() {
    let dir = scratch("resume-refuse");
    let out = dir.join("run");
    run_into(&out, &["--halt-after", "100"]).interrupted(130);
    run_unforced(&out).refused(2, "holds an interrupted run");
    // Damaged checkpoints are refused with the file's name.
    let group = out.join("checkpoint/group-00000.ckpt");
    let mut bytes = std::fs::read(&group).unwrap();
    let n = bytes.len();
    bytes[n - 3] ^= 0xff;
    std::fs::write(&group, &bytes).unwrap();
    imsim(["resume", out.to_str().unwrap()]).refused(2, "group-00000.ckpt: damaged");
}

/// A small experiment with two cells sharing groups and two variants.
const EXPERIMENT: &str = "seed = 3\ntrials = 1500\nreplications = 3\npredictor_lrs = [0.05]\n\
     [[cells]]\ncondition = \"tp-pi\"\n[[cells]]\ncondition = \"sp-td\"\n\
     [[variants]]\nname = \"a\"\nparams = { selector.tau = 0.05 }\n\
     [[variants]]\nname = \"b\"\nparams = { environment.touch_probability = 0.7 }\n";

#[test]
fn an_interrupted_experiment_resumes_to_the_same_results() {
    let dir = scratch("resume-experiment");
    let file = experiment_file(&dir, "e.toml", EXPERIMENT);
    let experiment = |out: &Path, extra: &[&str]| {
        imsim(["experiment", file.to_str().unwrap(), "--out", out.to_str().unwrap()])
            .args(["--group-size", "4", "--checkpoint-every", "300"])
            .args(extra)
    };
    let reference = dir.join("reference");
    experiment(&reference, &[]).ok();
    let read = |d: &Path| {
        let mut all = Vec::new();
        for v in ["a", "b"] {
            for f in ["replications.csv", "cells.csv"] {
                all.push(std::fs::read_to_string(d.join(v).join(f)).unwrap());
            }
            all.push(format!("{:?}", log_digests(&d.join(v))));
        }
        all.push(std::fs::read_to_string(d.join("variants.csv")).unwrap());
        all
    };
    let expected = read(&reference);
    // A group makes as many moves as its longest replication's training
    // moves (evaluations run inside one move). At 1 thread the first stop
    // is in variant a's first group (the second has not started); choose
    // the second stop so that variant a's groups finish and variant b's
    // first group stops, whichever thread runs what.
    let group_moves = |v: &str| -> Vec<u64> {
        let csv = std::fs::read_to_string(reference.join(v).join("replications.csv")).unwrap();
        let moves: Vec<u64> = column(&csv, "moves").iter().map(|v| v.parse().unwrap()).collect();
        moves.chunks(4).map(|w| *w.iter().max().unwrap()).collect()
    };
    let first_stop = 2000;
    let a = group_moves("a");
    let need_a = (a[0] - first_stop).max(a[1..].iter().copied().max().unwrap());
    let b0 = group_moves("b")[0];
    assert!(need_a + 100 < b0, "the second stop must fall inside variant b ({need_a}, {b0})");
    let second_stop = ((need_a + b0) / 2).to_string();

    let out = dir.join("stopped");
    experiment(&out, &["--halt-after", &first_stop.to_string(), "--threads", "1"]).interrupted(130);
    let dir_arg = out.to_str().unwrap();
    imsim(["resume", dir_arg, "--threads", "2", "--halt-after", &second_stop]).interrupted(130);
    assert!(out.join("a/cells.csv").exists() && !out.join("b/cells.csv").exists());
    imsim(["resume", dir_arg]).ok();
    assert_eq!(read(&out), expected);
}

/// A run long enough to be signalled while it runs (a few seconds).
fn spawn_long(out: &Path) -> Child {
    imsim(["run", "--condition", "sap-td", "--replications", "4", "--trials", "60000", "--threads", "1"])
        .args(["--group-size", "2", "--checkpoint-every", "1000", "--force", "--out", out.to_str().unwrap()])
        .spawn(Stdio::null())
}

fn long_reference(dir: &Path) -> (String, Vec<(PathBuf, u64, u64)>) {
    let reference = dir.join("reference");
    let out = spawn_long(&reference).wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    results(&reference)
}

/// Waits until the first world has written a checkpoint.
fn wait_for_checkpoint(out: &Path) {
    let start = Instant::now();
    let file = out.join("checkpoint/group-00000.ckpt");
    while !file.exists() {
        assert!(start.elapsed() < Duration::from_secs(120), "no checkpoint appeared");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn sigint_sigterm_and_kill_9_lose_nothing_that_resume_cannot_redo() {
    let dir = scratch("resume-signals");
    let expected = long_reference(&dir);
    for (signal, code) in [("INT", Some(130)), ("TERM", Some(143)), ("KILL", None)] {
        let out = dir.join(format!("signal-{signal}"));
        let child = spawn_long(&out);
        wait_for_checkpoint(&out);
        send_signal(child.id(), signal);
        let ended = child.wait_with_output().unwrap();
        match code {
            Some(c) => {
                assert_interrupted(&ended, c, signal);
                assert!(!log_digests(&out).is_empty(), "the logs are complete files");
            }
            None => {
                assert_eq!(ended.status.code(), None, "killed by the signal");
                // Each log is complete or readable up to a synced chunk, and says so.
                for entry in std::fs::read_dir(out.join("logs/sap-td/lr-0.05")).unwrap() {
                    if let Err(e) = read_log(&entry.unwrap().path()) {
                        let e = e.to_string();
                        assert!(e.contains("messages could be read") && e.contains("mcap recover"), "{e}");
                    }
                }
            }
        }
        imsim(["resume", out.to_str().unwrap()]).ok();
        assert_eq!(results(&out), expected, "after kill -{signal}");
    }
}

#[test]
fn a_full_disk_is_one_line_naming_the_file_and_resume_finishes_the_run() {
    let dir = scratch("resume-disk-full");
    let reference = dir.join("reference");
    run_into(&reference, &[]).ok();
    let expected = results(&reference);

    // A log that cannot be written (/dev/full).
    let out = dir.join("dev-full");
    let log = out.join("logs/sap-td/lr-0.05/rep-5.mcap");
    std::fs::create_dir_all(log.parent().unwrap()).unwrap();
    std::os::unix::fs::symlink("/dev/full", &log).unwrap();
    let err = run_unforced(&out).refused(1, "No space left on device");
    assert!(err.contains("rep-5.mcap") && err.contains("imsim resume"), "{err}");
    std::fs::remove_file(&log).unwrap();
    imsim(["resume", out.to_str().unwrap()]).ok();
    assert_eq!(results(&out), expected);

    // A file-size limit (ulimit -f, 512-byte blocks): whichever file hits it
    // first (a log or a checkpoint) is named; resume without it finishes.
    let out = dir.join("ulimit");
    let mut cmd = format!("ulimit -f 100; exec '{}'", env!("CARGO_BIN_EXE_imsim"));
    for a in RUN.iter().chain(&["--out", out.to_str().unwrap()]) {
        cmd.push_str(&format!(" '{a}'"));
    }
    let limited = Command::new("sh").args(["-c", &cmd]).output().unwrap();
    let err = assert_refused(&limited, 1, "File too large", "ulimit -f 100");
    assert!(err.contains(out.to_str().unwrap()), "{err}");
    imsim(["resume", out.to_str().unwrap()]).ok();
    assert_eq!(results(&out), expected);
}
